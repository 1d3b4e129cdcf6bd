//! The reactive control core (paper §4, docs/conventions.md §5): secondary constraints as potentials with
//! analytic gradients and criticality indicators, their arbitration (one active at a time,
//! activation and release thresholds, a default, blended switches), the redundancy term
//! u₀ = −K(∇PᵀS N)ᵀ, and the actuator-limit scaling c = c_op + α_s N u₀ with |c| ≤ c_max.
//!
//! Kinematic form: c = u over the mobility inputs [u_m; η] (the steering rates come from
//! `control::steering`, which reads [`Core::q_gradient`]: they do not move the end-effector), E = B̄ restricted to them, I − E⋆E the null projector of
//! [`Workspace`]. Nothing here reads a clock or allocates per tick: buffers are sized once.

use wmm_lang::ir::{self, Cmp, Potential};

mod adaptation;
pub(crate) mod potentials;

pub use adaptation::{MIN_TIME_SCALE, TIME_SCALE_RATE, time_scale};
pub use potentials::{
    Env, MIN_DISTANCE_M, Obstacles, obstacle_platform, obstacle_platform_potential,
    surface_distance,
};

use crate::{
    control::limits::{alpha, alpha_max, input_limits, scale_into_limits},
    dynamics::ImpactWorkspace,
    model::{Wmm, kin::Workspace},
};
use potentials::{
    GripBuffers, ManipBuffers, TipBuffers, impact_normal, joint_limits, manipulability,
    obstacle_arm, slip, tip_over,
};

/// What the core reads this tick: the time, the model, the kinematic workspace evaluated at
/// the configuration q, and the environment. Built once per tick by the run loop.
#[derive(Debug, Clone, Copy)]
pub struct Now<'a> {
    pub t: f64,
    pub model: &'a Wmm,
    pub ws: &'a Workspace,
    pub q: &'a [f64],
    pub env: &'a Env<'a>,
}

/// A constraint resolved against the model: joint names to indices.
#[derive(Debug, Clone, PartialEq)]
enum Kind {
    ObstaclePlatform,
    ObstacleArm,
    /// Arm joint indices (revolute ones count for the margin).
    JointLimits(Vec<usize>),
    Manipulability,
    /// Along a written normal, or a scene surface's.
    ImpactReduction(ir::Direction),
    TipOver,
    Slip,
}

/// The constraint a task can name, resolved.
#[derive(Debug, Clone, PartialEq)]
struct Resolved {
    kind: Kind,
    gain: f64,
    activate: Option<ir::Threshold>,
    release: Option<ir::Threshold>,
    /// Its blend time, s (the mission's unless it gives one).
    blend_s: f64,
    /// Its takeover margin (hysteresis bands) and dwell (s; its blend time unless given) as
    /// the newcomer.
    margin: f64,
    dwell_s: f64,
    filter_gain: f64,
    default: bool,
    always: bool,
}

/// A constraint's joint name the robot does not have.
#[derive(Debug, Clone, PartialEq)]
pub struct UnknownJoint(pub String);

/// A switch of the active constraint.
#[derive(Debug, Clone, PartialEq)]
pub struct Switch {
    pub from: Option<usize>,
    pub to: Option<usize>,
    /// The new constraint's indicator (NaN for none).
    pub indicator: f64,
    pub blend_s: f64,
}

/// What the core did this tick (for traces and guards).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tick {
    pub active: Option<usize>,
    /// β of the blend in progress (1: none).
    pub beta: f64,
    pub alpha: f64,
    /// The factor the operational command was scaled by to fit the actuator limits (1: none).
    pub scale: f64,
    /// The potential's rate along the command, Ṗ = ∇Pᵀ S c (0 without a constraint).
    pub p_dot: f64,
    /// The redundancy ratio ‖c_red‖/‖c₀‖, c₀ = −Sᵀ∇P (with the gain) and c_red its part in the
    /// task's null space: the share of the constraint's motion the task leaves it (1 without a
    /// constraint).
    pub redundancy: f64,
}

/// The arbitration and the redundancy term over a mission's constraints.
#[derive(Debug, Clone)]
pub struct Core {
    constraints: Vec<Resolved>,
    names: Vec<String>,
    mission_blend_s: f64,
    alpha_max: f64,
    /// Hysteresis memory: each constraint is a candidate between crossing its activation
    /// threshold and crossing its release threshold.
    candidate: Vec<bool>,
    /// Per constraint, whether this task's `use … within` holds it in (the same hysteresis,
    /// between the `within` and the `release` distances).
    use_on: Vec<bool>,
    active: Option<usize>,
    /// The blend in progress: the weights of the potential applied when it started (the mix
    /// of every constraint then blending, so that blends chain), since when, for how long.
    blend_from: Vec<f64>,
    blend_start: f64,
    blend_s: f64,
    /// This tick's weights of the arbitration's constraints in P (β² for the active one, the
    /// rest from `blend_from`).
    weights: Vec<f64>,
    /// The candidate more critical than the active constraint, but not by its margin: since
    /// when (it takes over after its dwell).
    challenger: Option<(usize, f64)>,
    /// This tick's indicator of each constraint.
    pub indicators: Vec<f64>,
    grad: Vec<f64>,
    grad_old: Vec<f64>,
    /// Sᵀ∇P on the mobility inputs.
    g: Vec<f64>,
    /// The redundancy command c_red = N u₀, u₀ = −K Nᵀ Sᵀ∇P.
    pub c_red: Vec<f64>,
    /// Under torque control, c_red before [`Core::redundancy_velocity`]'s α_v: its rate is
    /// what torque control feeds forward (α_v, a function of the measured velocity, is not
    /// differentiated).
    pub c_direction: Vec<f64>,
    u0: Vec<f64>,
    /// The task's part (I − N) u of the inputs' velocity (torque control's redundancy
    /// velocity).
    base: Vec<f64>,
    pub c_max: Vec<f64>,
    manip: ManipBuffers,
    tip: TipBuffers,
    grip: GripBuffers,
    /// The impact-reduction criterion's workspace, when a constraint needs it.
    impact: Option<Box<ImpactWorkspace>>,
    /// `alpha_max armijo`: the line search's step and trial workspace.
    armijo: Option<Armijo>,
    /// The `always` constraints: whether each acts (within its thresholds), since when (its
    /// weight blends in and out over its blend time), and the changes of this tick.
    always_on: Vec<bool>,
    always_since: Vec<f64>,
    pub always_changes: Vec<(usize, bool)>,
    /// Their blended gradient over q, Sᵀ of it, and their redundancy direction N u₀.
    grad_always: Vec<f64>,
    g_always: Vec<f64>,
    c_always: Vec<f64>,
    /// This tick's ∇P over q: the arbitration's blended gradient plus the `always`
    /// constraints' (with the gains), for the steering (`control::steering`).
    grad_q: Vec<f64>,
}

/// Armijo's rule for α_s,max: the largest α in {1, ½, ¼, …} for which one period of the
/// redundancy motion decreases the potential enough. Under velocity control the period's
/// motion is dt S α c_red: P(q + dt S α c_red) ≤ P(q) + σ α dt ∇Pᵀ S c_red. Under torque
/// control ([`Core::armijo_under_torque`]) it is the semi-implicit Euler step of the inputs'
/// velocity u and the redundancy torque's acceleration u̇_red, q⁺(α) = q + dt S (u + α dt
/// u̇_red): P(q⁺(α)) ≤ P(q⁺(0)) + σ α dt² ∇Pᵀ S u̇_red.
#[derive(Debug, Clone)]
struct Armijo {
    dt: f64,
    ws: Box<Workspace>,
    q: Vec<f64>,
    /// The trial's fixed input displacement (zero under velocity control) and its direction,
    /// scaled by α (n_mob values each).
    base: Vec<f64>,
    dir: Vec<f64>,
}

/// The sufficient-decrease fraction σ of Armijo's rule.
pub const ARMIJO_SIGMA: f64 = 1e-4;
/// Halvings tried before α_s,max is left at its last value.
pub const ARMIJO_HALVINGS: usize = 10;

impl Core {
    /// The core for `mission`'s constraints on `model` (`ws` sized for it).
    pub fn new(mission: &ir::Mission, model: &Wmm, ws: &Workspace) -> Result<Self, UnknownJoint> {
        let mut constraints = Vec::with_capacity(mission.constraints.len());
        for c in &mission.constraints {
            let kind = match &c.potential {
                Potential::ObstacleDistance { body } => match body {
                    ir::Body::Platform => Kind::ObstaclePlatform,
                    ir::Body::Arm => Kind::ObstacleArm,
                },
                Potential::JointLimits { joints } if joints.is_empty() => {
                    Kind::JointLimits((0..model.n_arm()).collect())
                }
                Potential::JointLimits { joints } => Kind::JointLimits(
                    joints
                        .iter()
                        .map(|name| {
                            model
                                .arm
                                .joints
                                .iter()
                                .position(|j| j.name == *name)
                                .ok_or_else(|| UnknownJoint(name.clone()))
                        })
                        .collect::<Result<_, _>>()?,
                ),
                Potential::Manipulability => Kind::Manipulability,
                Potential::ImpactReduction { normal } => Kind::ImpactReduction(normal.clone()),
                Potential::TipOver => Kind::TipOver,
                Potential::Slip => Kind::Slip,
            };
            constraints.push(Resolved {
                kind,
                gain: c.gain,
                activate: c.activate,
                release: c.release,
                blend_s: c.blend_s.unwrap_or(mission.blend_s),
                margin: c.takeover_margin.unwrap_or(mission.takeover_margin),
                dwell_s: c
                    .takeover_dwell_s
                    .or(mission.takeover_dwell_s)
                    .unwrap_or(c.blend_s.unwrap_or(mission.blend_s)),
                filter_gain: c.filter_gain,
                default: c.default,
                always: c.always,
            });
        }
        let (nmob, n) = (ws.jbar.ncols(), model.n());
        let k = constraints.len();
        let impact = constraints
            .iter()
            .any(|c| matches!(c.kind, Kind::ImpactReduction(_)))
            .then(|| Box::new(ImpactWorkspace::new(model)));
        Ok(Core {
            impact,
            names: mission.constraints.iter().map(|c| c.name.clone()).collect(),
            constraints,
            mission_blend_s: mission.blend_s,
            alpha_max: alpha_max(mission.alpha_max),
            armijo: (mission.alpha_max == ir::AlphaMax::Armijo).then(|| Armijo {
                dt: mission.period_s,
                ws: Box::new(ws.clone()),
                q: vec![0.0; n],
                base: vec![0.0; nmob],
                dir: vec![0.0; nmob],
            }),
            candidate: vec![false; k],
            use_on: vec![false; k],
            always_on: vec![false; k],
            always_since: vec![f64::NEG_INFINITY; k],
            always_changes: Vec::with_capacity(k),
            grad_always: vec![0.0; n],
            grad_q: vec![0.0; n],
            g_always: vec![0.0; nmob],
            c_always: vec![0.0; nmob],
            active: None,
            blend_from: vec![0.0; k],
            blend_start: 0.0,
            blend_s: 0.0,
            weights: vec![0.0; k],
            challenger: None,
            indicators: vec![f64::NAN; k],
            grad: vec![0.0; n],
            grad_old: vec![0.0; n],
            g: vec![0.0; nmob],
            c_red: vec![0.0; nmob],
            c_direction: vec![0.0; nmob],
            u0: vec![0.0; nmob],
            base: vec![0.0; nmob],
            c_max: vec![f64::INFINITY; model.ndof()],
            manip: ManipBuffers::new(ws),
            tip: TipBuffers::new(model),
            grip: GripBuffers::new(model),
        })
    }

    pub fn name(&self, k: usize) -> &str {
        &self.names[k]
    }

    /// What the slip potential holds of the margins measured at q (`ws` evaluated there): each
    /// wheel's tangential force and each contact point's load (N), as
    /// [`crate::dynamics::stability::margins`] gives them.
    pub fn hold_grip(
        &mut self,
        model: &Wmm,
        ws: &Workspace,
        q: &[f64],
        tangential: &[nalgebra::Vector2<f64>],
        normal: &[f64],
    ) {
        // Only the slip potential reads it.
        if !self.constraints.iter().any(|c| c.kind == Kind::Slip) {
            return;
        }
        potentials::hold_grip(
            model,
            ws,
            q,
            &mut self.tip,
            &mut self.grip,
            tangential,
            normal,
        );
    }

    /// The payload the tool carries from now on (the tip-over potential's centre of mass
    /// counts it), in the tool frame; `None`: nothing.
    pub fn set_payload(&mut self, payload: Option<&crate::model::Body>) {
        self.tip.payload = payload.cloned().unwrap_or_else(crate::model::Body::none);
    }

    /// The bound α_s,max of the redundancy scale (Armijo's first step under `alpha_max armijo`).
    pub fn alpha_max(&self) -> f64 {
        self.alpha_max
    }

    pub fn active(&self) -> Option<usize> {
        self.active
    }

    /// A constraint's potential (with its gain) into `grad` when given, and its indicator.
    fn evaluate(&mut self, k: usize, now: &Now<'_>, which: Option<bool>) -> f64 {
        let Now {
            model, ws, q, env, ..
        } = *now;
        // `which`: Some(false) → self.grad, Some(true) → self.grad_old, None → no gradient.
        let (grad, grad_old, manip, tip, grip) = (
            &mut self.grad,
            &mut self.grad_old,
            &mut self.manip,
            &mut self.tip,
            &mut self.grip,
        );
        let impact = &mut self.impact;
        let g = match which {
            Some(false) => Some(&mut grad[..]),
            Some(true) => Some(&mut grad_old[..]),
            None => None,
        };
        let c = &self.constraints[k];
        let gain = c.gain;
        let (indicator, scale) = match &c.kind {
            Kind::ObstaclePlatform => {
                // Indicator: the nearest obstacle's distance; P = Σ 1/d_k.
                let mut g = g;
                let (_, d) = obstacle_platform_potential(model, ws, env, g.as_deref_mut());
                (d, g.map(|g| (g, 1.0)))
            }
            Kind::ObstacleArm => {
                let mut g = g;
                let d = obstacle_arm(model, ws, env, g.as_deref_mut());
                // P = 1/d: ∇P = −∇d / d².
                let de = d.max(MIN_DISTANCE_M);
                (d, g.map(|g| (g, -1.0 / (de * de))))
            }
            Kind::JointLimits(joints) => {
                let mut g = g;
                let (_, margin) = joint_limits(model, joints, q, g.as_deref_mut());
                (margin, g.map(|g| (g, 1.0)))
            }
            Kind::Manipulability => {
                let mut g = g;
                let w = manipulability(model, ws, q, manip, g.as_deref_mut());
                (w, g.map(|g| (g, 1.0)))
            }
            Kind::TipOver => {
                // Indicator: the margin at rest; P the smoothed minus-the-margin (scale-free
                // in the gain like the manipulability's −ln w: a unit gradient).
                let mut g = g;
                let (_, margin) = tip_over(model, ws, q, tip, g.as_deref_mut());
                (margin, g.map(|g| (g, 1.0)))
            }
            Kind::Slip => {
                // Indicator: the least slip margin, the tangential forces of the last
                // measurement held; P its smoothed opposite.
                let mut g = g;
                let (_, margin) = slip(model, ws, q, tip, grip, g.as_deref_mut());
                (margin, g.map(|g| (g, 1.0)))
            }
            Kind::ImpactReduction(direction) => {
                let name = match direction {
                    ir::Direction::Surface(name) => Some(name.as_str()),
                    ir::Direction::Vector(_) => None,
                };
                let (d, n) = (
                    surface_distance(ws, env.scene, name),
                    impact_normal(direction, env),
                );
                match (g, impact.as_deref_mut()) {
                    (Some(g), Some(iw)) => {
                        // P = −ln ρ: ∇P = −∇ρ / ρ (scale-free, like the manipulability's).
                        let rho = iw.evaluate(model, &ws.frames, &ws.s, q, &n, Some(g));
                        let s = if rho > 0.0 { -1.0 / rho } else { 0.0 };
                        (d, Some((g, s)))
                    }
                    (g, _) => (
                        d,
                        g.map(|g| {
                            g.fill(0.0);
                            (g, 0.0)
                        }),
                    ),
                }
            }
        };
        if let Some((g, s)) = scale {
            for x in g.iter_mut() {
                *x *= s * gain;
            }
        }
        indicator
    }

    /// Evaluates every indicator, runs the arbitration for `task` now, and returns the switch it
    /// made, if any.
    pub fn arbitrate(&mut self, now: &Now<'_>, task: &ir::Task) -> Option<Switch> {
        let Now { t, ws, env, .. } = *now;
        for k in 0..self.constraints.len() {
            self.indicators[k] = self.evaluate(k, now, None);
        }
        // Off in this task: ignored, or switched off by a zero gain.
        let off = |k: usize| task.ignores.contains(&k) || self.constraints[k].gain == 0.0;
        let mut best: Option<(usize, f64)> = None;
        // The active constraint's criticality, while it is still a candidate.
        let mut held: Option<f64> = None;
        self.always_changes.clear();
        for k in 0..self.constraints.len() {
            let c = &self.constraints[k];
            let v = self.indicators[k];
            if off(k) {
                self.candidate[k] = false;
                if self.always_on[k] {
                    self.always_on[k] = false;
                    self.always_since[k] = t;
                    self.always_changes.push((k, false));
                }
                continue;
            }
            // Hysteresis: candidate from the activation threshold to the release threshold.
            if let Some(a) = c.activate {
                if !self.candidate[k] && a.cmp.holds(v, a.value) {
                    self.candidate[k] = true;
                }
                if self.candidate[k]
                    && let Some(r) = c.release
                    && r.cmp.holds(v, r.value)
                {
                    self.candidate[k] = false;
                }
            }
            // A task's `use`: always, or from within its distance of the surface until beyond
            // its release distance (hysteresis).
            let forced = match task.uses.iter().find(|u| u.constraint == k) {
                None => false,
                Some(ir::Use { within: None, .. }) => true,
                Some(ir::Use {
                    within: Some((d, surface)),
                    release_m,
                    ..
                }) => {
                    let at = surface_distance(ws, env.scene, Some(surface)).abs();
                    at <= *d || (self.use_on[k] && at <= release_m.unwrap_or(*d))
                }
            };
            self.use_on[k] = forced;
            if c.always {
                // Above the arbitration: on while a candidate, whatever else is critical.
                let on = self.candidate[k] || forced;
                if on != self.always_on[k] {
                    self.always_on[k] = on;
                    self.always_since[k] = t;
                    self.always_changes.push((k, on));
                }
                continue;
            }
            if !(self.candidate[k] || forced) {
                continue;
            }
            let kappa = criticality(c, v).max(0.0);
            if self.active == Some(k) {
                held = Some(kappa);
            }
            if best.is_none_or(|(_, b)| kappa > b) {
                best = Some((k, kappa));
            }
        }
        let chosen = match (held, best) {
            // The active constraint is still a candidate: a more critical one takes over
            // by its margin (with no margin, a tie is enough: ties go to the constraint
            // written first), or once it has been strictly more critical for its dwell.
            (Some(kappa_a), Some((j, kappa_j))) if Some(j) != self.active => {
                let c = &self.constraints[j];
                let since = match self.challenger {
                    Some((k, since)) if k == j => since,
                    _ => t,
                };
                if kappa_j >= kappa_a + c.margin {
                    self.challenger = None;
                    Some(j)
                } else if kappa_j <= kappa_a {
                    // A tie, short of a zero margin: not more critical.
                    self.challenger = None;
                    self.active
                } else if t - since >= c.dwell_s - 1e-9 {
                    self.challenger = None;
                    Some(j)
                } else {
                    self.challenger = Some((j, since));
                    self.active
                }
            }
            (Some(_), _) => {
                self.challenger = None;
                self.active
            }
            (None, best) => {
                self.challenger = None;
                best.map(|(k, _)| k).or_else(|| {
                    (0..self.constraints.len()).find(|&k| {
                        let c = &self.constraints[k];
                        c.default && !c.always && !off(k)
                    })
                })
            }
        };
        if chosen == self.active {
            return None;
        }
        Some(self.switch_to(chosen, t))
    }

    /// Makes `chosen` the active constraint at t, its blend starting from the potential applied
    /// at t (blends chain).
    fn switch_to(&mut self, chosen: Option<usize>, t: f64) -> Switch {
        let from = self.active;
        self.update_weights(t);
        self.blend_from.copy_from_slice(&self.weights);
        self.active = chosen;
        self.blend_start = t;
        self.blend_s = chosen.map_or(self.mission_blend_s, |k| self.constraints[k].blend_s);
        Switch {
            from,
            to: chosen,
            indicator: chosen.map_or(f64::NAN, |k| self.indicators[k]),
            blend_s: self.blend_s,
        }
    }

    /// β(t) of the blend in progress: 0 → 1 over the blend time.
    pub fn beta(&self, t: f64) -> f64 {
        if self.blend_s <= 0.0 {
            1.0
        } else {
            ((t - self.blend_start) / self.blend_s).clamp(0.0, 1.0)
        }
    }

    /// The blend rule, P = β² P_new + (1 − β²) P_from, P_from the potential applied when the
    /// blend started (itself a mix when a switch came during a blend): each arbitration
    /// constraint's weight in P at t into `weights`. The one definition that the potential's
    /// value and its gradient share; P is continuous in time across any sequence of switches.
    fn update_weights(&mut self, t: f64) {
        let beta = self.beta(t);
        let (b2, rest) = if beta < 1.0 {
            (beta * beta, 1.0 - beta * beta)
        } else {
            (1.0, 0.0)
        };
        for (k, w) in self.weights.iter_mut().enumerate() {
            *w = rest * self.blend_from[k] + if self.active == Some(k) { b2 } else { 0.0 };
        }
    }

    /// The arbitration's weights in P at t (after [`Core::arbitrate`]), in the mission's order.
    #[cfg(test)]
    fn weights(&mut self, t: f64) -> &[f64] {
        self.update_weights(t);
        &self.weights
    }

    /// The on-line set-point filter's static gain K_f at t: the constraints' `filter_gain`s
    /// by their weights in P (1 for the share of no constraint).
    pub fn filter_gain(&mut self, t: f64) -> f64 {
        self.update_weights(t);
        let (mut sum, mut total) = (0.0, 0.0);
        for (w, c) in self.weights.iter().zip(&self.constraints) {
            sum += w * c.filter_gain;
            total += w;
        }
        sum + (1.0 - total).max(0.0)
    }

    /// The redundancy command for this tick into `c_red` (after [`Core::arbitrate`]), and the
    /// total command: `u[..n_mob]` holds c_op on entry and c = s c_op + α_s c_red on return.
    pub fn command(&mut self, now: &Now<'_>, u: &mut [f64]) -> Tick {
        let Now { t, model, ws, .. } = *now;
        let nmob = ws.jbar.ncols();
        input_limits(model, ws, &mut self.c_max);
        let scale = scale_into_limits(&mut u[..nmob], &self.c_max[..nmob]);
        let beta = self.beta(t);
        // The `always` constraints first, the arbitration's one in their null space.
        let first = self.always_gradient(now);
        let mut alpha_first = 0.0;
        if first {
            input_gradient_of(ws, &self.grad_always, &mut self.g_always);
            null_motion(ws, &self.g_always, &mut self.u0, &mut self.c_always);
            alpha_first = alpha(
                &u[..nmob],
                &self.c_always,
                &self.c_max[..nmob],
                self.alpha_max,
            );
            for (uc, &red) in u.iter_mut().zip(&self.c_always) {
                *uc += alpha_first * red;
            }
        }
        let blended = self.blended_gradient(now);
        self.collect_q_gradient(first, blended);
        if !blended {
            self.c_red.fill(0.0);
            self.g.fill(0.0);
            return Tick {
                active: None,
                beta,
                alpha: alpha_first,
                scale,
                p_dot: 0.0,
                redundancy: 1.0,
            };
        }
        input_gradient_of(ws, &self.grad, &mut self.g);
        null_motion(ws, &self.g, &mut self.u0, &mut self.c_red);
        if first {
            self.below_always();
        }
        let alpha_max = match self.armijo.take() {
            Some(mut a) => {
                a.base.fill(0.0);
                for (d, c) in a.dir.iter_mut().zip(&self.c_red) {
                    *d = a.dt * c;
                }
                let p0 = self.potential_value(now);
                let max = self.armijo_alpha_max(now, &mut a, p0);
                self.armijo = Some(a);
                max
            }
            None => self.alpha_max,
        };
        self.apply_alpha(u, nmob, alpha_max, scale, beta)
    }

    /// The potential's value (blended, with the gains) at the configuration of `ws`.
    fn potential_value(&mut self, now: &Now<'_>) -> f64 {
        self.update_weights(now.t);
        let mut p = 0.0;
        for k in 0..self.weights.len() {
            let w = self.weights[k];
            if w > 0.0 {
                p += w * self.value(k, now);
            }
        }
        p
    }

    /// One constraint's potential P (with its gain).
    fn value(&mut self, k: usize, now: &Now<'_>) -> f64 {
        let Now {
            model, ws, q, env, ..
        } = *now;
        let c = &self.constraints[k];
        let p = match &c.kind {
            Kind::ObstaclePlatform => obstacle_platform_potential(model, ws, env, None).0,
            Kind::ObstacleArm => 1.0 / obstacle_arm(model, ws, env, None).max(MIN_DISTANCE_M),
            Kind::JointLimits(joints) => joint_limits(model, joints, q, None).0,
            Kind::Manipulability => -manipulability(model, ws, q, &mut self.manip, None).ln(),
            Kind::TipOver => tip_over(model, ws, q, &mut self.tip, None).0,
            Kind::Slip => slip(model, ws, q, &mut self.tip, &mut self.grip, None).0,
            Kind::ImpactReduction(direction) => {
                let n = impact_normal(direction, env);
                match self.impact.as_deref_mut() {
                    Some(iw) => -iw.evaluate(model, &ws.frames, &ws.s, q, &n, None).ln(),
                    None => 0.0,
                }
            }
        };
        c.gain * p
    }

    /// Armijo's rule along the trial of `a` (see [`Armijo`]): P(q + S (base + α dir)) ≤ p0 +
    /// σ α ∇Pᵀ S dir, `p0` the potential at α = 0; `self.g` holds Sᵀ∇P.
    fn armijo_alpha_max(&mut self, now: &Now<'_>, a: &mut Armijo, p0: f64) -> f64 {
        let slope: f64 = self.g.iter().zip(&a.dir).map(|(g, d)| g * d).sum();
        if slope >= 0.0 {
            return self.alpha_max;
        }
        let mut alpha = self.alpha_max;
        for _ in 0..ARMIJO_HALVINGS {
            self.armijo_trial(now, a, alpha);
            let p = self.potential_value(&Now {
                ws: &a.ws,
                q: &a.q,
                ..*now
            });
            if p <= p0 + ARMIJO_SIGMA * alpha * slope {
                return alpha;
            }
            alpha *= 0.5;
        }
        alpha
    }

    /// The trial configuration q + S (base + α dir) of `a`, evaluated into its workspace.
    fn armijo_trial(&self, now: &Now<'_>, a: &mut Armijo, alpha: f64) {
        let Now { model, ws, q, .. } = *now;
        let nmob = ws.jbar.ncols();
        for (r, out) in a.q.iter_mut().enumerate() {
            let qd: f64 = (0..nmob)
                .map(|c| ws.s[(r, c)] * (a.base[c] + alpha * a.dir[c]))
                .sum();
            *out = q[r] + qd;
        }
        a.ws.evaluate(model, &a.q);
    }

    /// Whether α_s,max comes from Armijo's rule (`alpha_max armijo`).
    pub fn uses_armijo(&self) -> bool {
        self.armijo.is_some()
    }

    /// Armijo's rule under torque control: α_s,max for the redundancy torque whose input
    /// accelerations (at α = 1) are `udot_red`, the inputs' velocity being `u` (n_mob values
    /// each; see [`Armijo`]). After [`Core::input_gradient`] of this tick; `alpha_max()`
    /// without `alpha_max armijo`.
    pub fn armijo_under_torque(&mut self, now: &Now<'_>, u: &[f64], udot_red: &[f64]) -> f64 {
        let Some(mut a) = self.armijo.take() else {
            return self.alpha_max;
        };
        let dt = a.dt;
        for (b, v) in a.base.iter_mut().zip(u) {
            *b = dt * v;
        }
        for (d, x) in a.dir.iter_mut().zip(udot_red) {
            *d = dt * dt * x;
        }
        self.armijo_trial(now, &mut a, 0.0);
        let p0 = self.potential_value(&Now {
            ws: &a.ws,
            q: &a.q,
            ..*now
        });
        let max = self.armijo_alpha_max(now, &mut a, p0);
        self.armijo = Some(a);
        max
    }

    /// The (blended) potential's gradient over the inputs, Sᵀ∇P with the gain (n_mob values;
    /// zeros when no constraint acts), for torque control: after [`Core::arbitrate`]. With
    /// `always` constraints acting, their gradient plus the arbitration's without its part
    /// along theirs (the torque form of the two levels: the second does not push against the
    /// first).
    pub fn input_gradient(&mut self, now: &Now<'_>) -> &[f64] {
        let Now { ws, .. } = *now;
        // The `always` constraints first: their evaluation passes through `grad`.
        let first = self.always_gradient(now);
        let blended = self.blended_gradient(now);
        if blended {
            input_gradient_of(ws, &self.grad, &mut self.g);
        } else {
            self.g.fill(0.0);
        }
        self.collect_q_gradient(first, blended);
        if first {
            input_gradient_of(ws, &self.grad_always, &mut self.g_always);
            let (a, b) = (
                dot(&self.g_always, &self.g),
                dot(&self.g_always, &self.g_always),
            );
            let along = if b > 0.0 { a / b } else { 0.0 };
            for (g, &f) in self.g.iter_mut().zip(&self.g_always) {
                *g += f - along * f;
            }
        }
        &self.g
    }

    /// ∇P over q of the last [`Core::command`] or [`Core::input_gradient`]: the arbitration's
    /// blended gradient plus the `always` constraints' (zeros when none acts).
    pub fn q_gradient(&self) -> &[f64] {
        &self.grad_q
    }

    fn collect_q_gradient(&mut self, always: bool, blended: bool) {
        self.grad_q.fill(0.0);
        for (k, q) in self.grad_q.iter_mut().enumerate() {
            if blended {
                *q += self.grad[k];
            }
            if always {
                *q += self.grad_always[k];
            }
        }
    }

    /// The weight of `always` constraint k at t: β² of its blend in since it turned on,
    /// 1 − β² of its blend out since it turned off.
    fn always_weight(&self, k: usize, t: f64) -> f64 {
        let blend = self.constraints[k].blend_s;
        let beta = if blend <= 0.0 {
            1.0
        } else {
            ((t - self.always_since[k]) / blend).clamp(0.0, 1.0)
        };
        if self.always_on[k] {
            beta * beta
        } else {
            1.0 - beta * beta
        }
    }

    /// The `always` constraints' weighted gradient over q into `grad_always`; false when none
    /// acts.
    fn always_gradient(&mut self, now: &Now<'_>) -> bool {
        let mut any = false;
        for k in 0..self.constraints.len() {
            if !self.constraints[k].always {
                continue;
            }
            let w = self.always_weight(k, now.t);
            if w <= 0.0 {
                continue;
            }
            self.evaluate(k, now, Some(false));
            if !any {
                self.grad_always.fill(0.0);
                any = true;
            }
            for (a, g) in self.grad_always.iter_mut().zip(&self.grad) {
                *a += w * g;
            }
        }
        any
    }

    /// The second level in the null space of the first: c_red less its part that changes P₁
    /// (along the first level's direction, so that it stays in the task's null space):
    /// g₁ · c_red = 0.
    fn below_always(&mut self) {
        let (a, b) = (
            dot(&self.g_always, &self.c_red),
            dot(&self.g_always, &self.c_always),
        );
        if b < -1e-12 * dot(&self.g_always, &self.g_always) {
            let f = a / b;
            for (r, &p) in self.c_red.iter_mut().zip(&self.c_always) {
                *r -= f * p;
            }
        }
    }

    /// ∇P into `grad`: the weighted sum of the arbitration's constraints' gradients (the
    /// active one's alone outside blends); false when none acts.
    fn blended_gradient(&mut self, now: &Now<'_>) -> bool {
        if self.beta(now.t) >= 1.0 {
            // Outside a blend: the active constraint's gradient straight into `grad`.
            let Some(k) = self.active else {
                return false;
            };
            self.evaluate(k, now, Some(false));
            return true;
        }
        self.update_weights(now.t);
        let mut any = false;
        for k in 0..self.weights.len() {
            let w = self.weights[k];
            if w <= 0.0 {
                continue;
            }
            self.evaluate(k, now, Some(true));
            if !any {
                self.grad.fill(0.0);
                any = true;
            }
            for (g, o) in self.grad.iter_mut().zip(&self.grad_old) {
                *g += w * o;
            }
        }
        any
    }

    /// α_s within the bounds and at most `alpha_max`, and c = c_op + α_s c_red.
    fn apply_alpha(
        &mut self,
        u: &mut [f64],
        nmob: usize,
        alpha_max: f64,
        scale: f64,
        beta: f64,
    ) -> Tick {
        let active = self.active;
        let a = alpha(&u[..nmob], &self.c_red, &self.c_max[..nmob], alpha_max);
        let mut p_dot = 0.0;
        for ((uc, &red), &g) in u.iter_mut().zip(&self.c_red).zip(&self.g) {
            *uc += a * red;
            p_dot += g * *uc;
        }
        Tick {
            active,
            beta,
            alpha: a,
            scale,
            p_dot,
            redundancy: ratio(&self.c_red, &self.g),
        }
    }

    /// The kinematic redundancy velocity of the last input gradient ([`Core::input_gradient`]),
    /// α_v c_red, c_red = N u₀, u₀ = −Nᵀ g (n_mob values; zeros when no constraint acts): what
    /// the self-motion follows under torque control. α_v ≤ 1 keeps the task's part of the
    /// measured velocity `u`, (I − N) u, plus α_v c_red within the inputs' velocity limits,
    /// as velocity control's α_s does; returns α_v with the velocity.
    pub fn redundancy_velocity(&mut self, now: &Now<'_>, u: &[f64]) -> (f64, &[f64]) {
        let Now { model, ws, .. } = *now;
        let nmob = ws.jbar.ncols();
        null_motion(ws, &self.g, &mut self.u0, &mut self.c_red);
        input_limits(model, ws, &mut self.c_max);
        ws.null_times(&u[..nmob], &mut self.u0);
        for ((b, &v), &n) in self.base.iter_mut().zip(u).zip(&self.u0) {
            *b = v - n;
        }
        let a = alpha(&self.base, &self.c_red, &self.c_max[..nmob], 1.0);
        self.c_direction.copy_from_slice(&self.c_red);
        for c in &mut self.c_red {
            *c *= a;
        }
        (a, &self.c_red)
    }

    /// The redundancy ratio of the last input gradient ([`Core::input_gradient`]) in the
    /// kinematic null space of `ws`, for torque control: ‖N g‖/‖g‖.
    pub fn redundancy_ratio(&mut self, ws: &Workspace) -> f64 {
        ws.null_times(&self.g, &mut self.u0);
        ratio(&self.u0, &self.g)
    }
}

/// g = S_mobᵀ ∇P: a gradient over q as one over the mobility inputs.
fn input_gradient_of(ws: &Workspace, grad: &[f64], g: &mut [f64]) {
    for (c, gc) in g.iter_mut().enumerate().take(ws.jbar.ncols()) {
        *gc = grad
            .iter()
            .enumerate()
            .map(|(r, &gr)| ws.s[(r, c)] * gr)
            .sum();
    }
}

/// u₀ = −Nᵀ g (the gain in g) and the redundancy direction c = N u₀ (N applied to vectors:
/// O(m n_mob) each).
fn null_motion(ws: &Workspace, g: &[f64], u0: &mut [f64], c: &mut [f64]) {
    ws.null_transpose_times(g, u0);
    for u in &mut u0[..ws.jbar.ncols()] {
        *u = -*u;
    }
    ws.null_times(u0, c);
}

/// ‖a‖/‖b‖, 1 when b is zero.
fn ratio(a: &[f64], b: &[f64]) -> f64 {
    let nb = dot(b, b);
    if nb > 0.0 {
        (dot(a, a) / nb).sqrt()
    } else {
        1.0
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

/// How far past its activation threshold an indicator is, in units of the hysteresis band
/// (≥ 0 past activation, in (−1, 0) between the thresholds): comparable across indicators of
/// different units. A constraint without thresholds (forced by `use`) counts as at its
/// threshold.
fn criticality(c: &Resolved, v: f64) -> f64 {
    let Some(a) = c.activate else {
        return 0.0;
    };
    let band = c.release.map_or(a.value.abs().max(1e-9), |r| {
        (r.value - a.value).abs().max(1e-12)
    });
    match a.cmp {
        Cmp::Lt | Cmp::Le => (a.value - v) / band,
        Cmp::Gt | Cmp::Ge => (v - a.value) / band,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{
        files::scene::Scene,
        model::{Operational, kin::Weighting},
    };
    use potentials::*;

    fn robot(src: &str) -> Wmm {
        crate::files::robot::load(src).expect("valid robot")
    }

    fn unicycle_2r() -> Wmm {
        robot(include_str!("../../../../examples/robots/unicycle_2r.ron"))
    }

    fn six_r() -> Wmm {
        robot(include_str!(
            "../../../../examples/robots/unicycle_castor_6r.ron"
        ))
    }

    fn mission(src: &str) -> ir::Mission {
        let c = wmm_lang::compile(src);
        assert!(!c.has_errors(), "{:?}", c.diagnostics);
        c.mission.expect("lowered")
    }

    fn scene() -> Scene {
        crate::files::scene::load(
            r#"Scene(
                surfaces: [
                    // A wall the platform must keep clear of (at an angle, so that both x and
                    // y enter its distance).
                    Surface(name: "wall", point: (1.2, -1.2, 0.5), normal: (-0.6, 0.8, 0.0),
                            width: 1.5, height: 1.0, stiffness: 1000.0, restitution: 0.5),
                ],
                obstacles: [
                    Obstacle(name: "a", position: (0.9, 0.4), radius: 0.1, height: 0.2),
                    Obstacle(name: "b", position: (-0.6, -0.7), radius: 0.2, height: 0.5),
                ])"#,
        )
        .expect("valid scene")
    }

    /// Deterministic pseudo-random numbers in [0, 1).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// A configuration near home: arm joints within their limits, platform moved.
    fn random_q(m: &Wmm, rng: &mut Lcg) -> Vec<f64> {
        let mut q = m.home.clone();
        for (k, j) in m.arm.joints.iter().enumerate() {
            let (lo, hi) = (j.limits.lower, j.limits.upper);
            q[k] = lo + (hi - lo) * (0.1 + 0.8 * rng.next());
        }
        let p = m.platform_index();
        q[p] += rng.next() - 0.5;
        q[p + 1] += rng.next() - 0.5;
        q[p + 2] += 2.0 * rng.next() - 1.0;
        q
    }

    /// Central differences of `f` over q, on the coordinates the model's motion reaches (the
    /// arm, the platform pose).
    fn fd(m: &Wmm, q: &[f64], f: &mut dyn FnMut(&[f64]) -> f64) -> Vec<f64> {
        let h = 1e-6;
        let mut g = vec![0.0; q.len()];
        for k in 0..m.platform_index() + 3 {
            let (mut a, mut b) = (q.to_vec(), q.to_vec());
            a[k] += h;
            b[k] -= h;
            g[k] = (f(&a) - f(&b)) / (2.0 * h);
        }
        g
    }

    fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
        let scale = b.iter().fold(1.0_f64, |s, x| s.max(x.abs()));
        a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol * scale)
    }

    #[test]
    fn potential_gradients_match_finite_differences() {
        let sc = scene();
        let mut obstacles = Obstacles::new(Some(&sc));
        obstacles.known.fill(true);
        let mut rng = Lcg(7);
        for mut m in [unicycle_2r(), six_r()] {
            // A footprint centred off the platform's origin, so that the heading matters.
            m.footprint = crate::model::Footprint::Circle {
                radius: 0.3,
                centre: (0.15, -0.05),
            };
            for op in Operational::ALL {
                let mut ws = Workspace::new(&m, op, Weighting::Identity).expect("weights");
                let mut buf = ManipBuffers::new(&ws);
                let env = Env {
                    obstacles: &obstacles,
                    scene: Some(&sc),
                };
                let joints: Vec<usize> = (0..m.n_arm()).collect();
                let mut checked = 0;
                let mut manip_checked = 0;
                for _ in 0..40 {
                    let q = random_q(&m, &mut rng);
                    ws.evaluate(&m, &q);
                    let mut g = vec![0.0; m.n()];
                    // Obstacle distances (gradient of the indicator d).
                    for arm in [false, true] {
                        let d = if arm {
                            obstacle_arm(&m, &ws, &env, Some(&mut g))
                        } else {
                            obstacle_platform(&m, &ws, &env, Some(&mut g))
                        };
                        let mut w2 = ws.clone();
                        let num = fd(&m, &q, &mut |x| {
                            w2.evaluate(&m, x);
                            if arm {
                                obstacle_arm(&m, &w2, &env, None)
                            } else {
                                obstacle_platform(&m, &w2, &env, None)
                            }
                        });
                        // Skip the rare configurations where the nearest point changes
                        // within the difference step (the distance is not smooth there).
                        if d > 1e-3 {
                            assert!(close(&g, &num, 1e-6), "arm {arm}: {g:?} vs {num:?}");
                            checked += 1;
                        }
                    }
                    // The platform's potential Σ 1/d_k, smooth across a change of the nearest.
                    let (p, nearest) = obstacle_platform_potential(&m, &ws, &env, Some(&mut g));
                    assert_eq!(nearest, obstacle_platform(&m, &ws, &env, None));
                    let mut w2 = ws.clone();
                    let num = fd(&m, &q, &mut |x| {
                        w2.evaluate(&m, x);
                        obstacle_platform_potential(&m, &w2, &env, None).0
                    });
                    if nearest > 1e-2 {
                        assert!(
                            close(&g, &num, 1e-6),
                            "platform potential {p}: {g:?} vs {num:?}"
                        );
                    }
                    joint_limits(&m, &joints, &q, Some(&mut g));
                    let num = fd(&m, &q, &mut |x| joint_limits(&m, &joints, x, None).0);
                    assert!(close(&g, &num, 1e-6), "joint limits");
                    let w = manipulability(&m, &ws, &q, &mut buf, Some(&mut g));
                    // A planar arm has no z motion: its position J̄ is rank-deficient.
                    if w > 1e-6 {
                        let mut w2 = ws.clone();
                        let mut b2 = buf.clone();
                        let num = fd(&m, &q, &mut |x| {
                            w2.evaluate(&m, x);
                            -manipulability(&m, &w2, x, &mut b2, None).ln()
                        });
                        assert!(close(&g, &num, 1e-5), "manipulability {g:?} vs {num:?}");
                        manip_checked += 1;
                    }
                }
                assert!(checked > 40, "{checked} distance gradients checked");
                if op == Operational::Planar || m.n_arm() == 6 {
                    assert_eq!(manip_checked, 40);
                }
            }
        }
    }

    /// A configuration around `q0`: each arm coordinate within `by` of it (and its limits), the
    /// platform moved, every castor and steerable wheel turned.
    fn around(m: &Wmm, q0: &[f64], by: f64, rng: &mut Lcg) -> Vec<f64> {
        let mut q = q0.to_vec();
        for (k, j) in m
            .arm
            .joints
            .iter()
            .enumerate()
            .filter(|(_, j)| j.mimic.is_none())
        {
            let c = m.coupling(k).coord;
            let (lo, hi) = (j.limits.lower.max(q[c] - by), j.limits.upper.min(q[c] + by));
            q[c] = lo + (hi - lo) * (0.1 + 0.8 * rng.next());
        }
        let p = m.platform_index();
        q[p] += rng.next() - 0.5;
        q[p + 1] += rng.next() - 0.5;
        q[p + 2] += 2.0 * rng.next() - 1.0;
        for x in q.iter_mut().skip(m.castor_index()) {
            *x += 2.0 * rng.next() - 1.0;
        }
        q
    }

    /// Central differences of `f` (evaluated on a workspace at its argument) over every
    /// coordinate of q.
    fn fd_all(
        m: &Wmm,
        ws: &Workspace,
        q: &[f64],
        f: &mut dyn FnMut(&Workspace, &[f64]) -> f64,
    ) -> Vec<f64> {
        let h = 1e-6;
        let mut w2 = ws.clone();
        (0..m.n())
            .map(|k| {
                let (mut a, mut b) = (q.to_vec(), q.to_vec());
                a[k] += h;
                b[k] -= h;
                w2.evaluate(m, &a);
                let pa = f(&w2, &a);
                w2.evaluate(m, &b);
                let pb = f(&w2, &b);
                (pa - pb) / (2.0 * h)
            })
            .collect()
    }

    /// The tip-over potential on every example robot that stands on a support polygon, with
    /// and without a payload, at 12 configurations each (arm joints across their range,
    /// castors and steerable wheels turned, the platform moved): its margin is the one of
    /// `dynamics::stability` for the robot standing still (the ZMP at rest, from the whole
    /// tree's RNEA with the payload on its last link), its gradient over every coordinate the
    /// central differences of P (castor and steering angles included), and the platform's
    /// pose has none.
    #[test]
    fn the_tip_over_potential_s_gradient_matches_finite_differences_on_every_robot() {
        use crate::dynamics::{Tree, stability};
        let mut rng = Lcg(11);
        let mut robots = 0;
        for (path, m) in crate::files::robot::example_robots() {
            let name = path.display().to_string();
            let mut tree = Tree::whole(&m);
            if !stability::has_support_polygon(&m, &tree) {
                continue;
            }
            robots += 1;
            let mut ws = Workspace::new(&m, Operational::Planar, Weighting::Identity).expect("ws");
            let mut buf = TipBuffers::new(&m);
            let payload = crate::model::Body {
                mass: 3.0,
                com: nalgebra::Vector3::new(0.02, -0.01, 0.05),
                inertia: nalgebra::Matrix3::from_diagonal_element(0.01),
            };
            for (carry, seed) in [(None, 0), (Some(&payload), 1)] {
                buf.payload = carry.cloned().unwrap_or_else(crate::model::Body::none);
                tree.set_payload(&m, carry);
                for _ in 0..12 {
                    let q = around(&m, &m.home, 1.5, &mut rng);
                    let p = m.platform_index();
                    ws.evaluate(&m, &q);
                    let mut g = vec![f64::NAN; m.n()];
                    let (pot, margin) = tip_over(&m, &ws, &q, &mut buf, Some(&mut g));
                    // The margin at rest from the whole body's dynamics.
                    let zero = vec![0.0; m.n()];
                    let r = stability::ground_reaction(
                        &m,
                        &tree,
                        &q,
                        &zero,
                        &zero,
                        &Default::default(),
                    );
                    let z = stability::zmp(&r).expect("pressed on the ground");
                    let want = stability::tip_margin(
                        &z,
                        &stability::support_polygon(&stability::contact_points(&m, &tree, &q)),
                    );
                    assert!(
                        (margin - want).abs() < 1e-9,
                        "{name} {seed}: margin {margin} vs {want}"
                    );
                    // P is within ℓ ln(edges) above minus the margin where the margin is an
                    // edge's distance (inside).
                    if margin > 0.0 {
                        assert!(
                            pot >= -margin - 1e-12 && pot <= -margin + TIP_SMOOTHING_M * 32f64.ln()
                        );
                    }
                    let mut b2 = buf.clone();
                    let num = fd_all(&m, &ws, &q, &mut |w, x| tip_over(&m, w, x, &mut b2, None).0);
                    assert!(close(&g, &num, 1e-6), "{name} {seed}: {g:?} vs {num:?}");
                    assert!(g[p..p + 3].iter().all(|x| x.abs() < 1e-12), "{name}: {g:?}");
                }
            }
        }
        assert!(robots >= 10, "{robots} robots");
    }

    /// A platform resting on 48 support points around a circle (a skirt): a polygon of many
    /// edges, every one in the gradient (it is sized by the robot, not by a fixed bound).
    #[test]
    fn the_tip_over_gradient_holds_on_a_polygon_of_many_edges() {
        let mut m = six_r();
        m.ground.support = (0..48)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / 48.0;
                [0.05 + 0.3 * a.cos(), 0.3 * a.sin()]
            })
            .collect();
        let mut ws = Workspace::new(&m, Operational::Planar, Weighting::Identity).expect("ws");
        let mut buf = TipBuffers::new(&m);
        let mut rng = Lcg(5);
        for _ in 0..6 {
            let q = around(&m, &m.home, 1.0, &mut rng);
            ws.evaluate(&m, &q);
            let mut g = vec![f64::NAN; m.n()];
            tip_over(&m, &ws, &q, &mut buf, Some(&mut g));
            assert!(buf.polygon.len() > 32, "{} vertices", buf.polygon.len());
            let mut b2 = buf.clone();
            let num = fd_all(&m, &ws, &q, &mut |w, x| tip_over(&m, w, x, &mut b2, None).0);
            assert!(close(&g, &num, 1e-6), "{g:?} vs {num:?}");
        }
    }

    /// The slip potential on every example robot that stands on a support polygon, each wheel
    /// given μ = 0.6, with and without a payload: a measurement held at a configuration q₀
    /// (tangential forces of 10 to 40 N, loads off their static share by up to ±20 N) gives
    /// back its own slip margins there, and at 8 configurations around q₀ the gradient is the
    /// central differences of P over every coordinate (castor and steering angles included).
    #[test]
    fn the_slip_potential_s_gradient_matches_finite_differences_on_every_robot() {
        use crate::dynamics::{Tree, stability};
        let mut rng = Lcg(23);
        let mut robots = 0;
        for (path, mut m) in crate::files::robot::example_robots() {
            let name = path.display().to_string();
            if !stability::has_support_polygon(&m, &Tree::whole(&m)) {
                continue;
            }
            robots += 1;
            m.ground.mu = vec![Some(0.6); m.wheels.len()];
            let mut ws = Workspace::new(&m, Operational::Planar, Weighting::Identity).expect("ws");
            let mut tip = TipBuffers::new(&m);
            let mut grip = GripBuffers::new(&m);
            let k = m.wheels.len() + m.ground.support.len();
            for carry in [0.0, 3.0] {
                tip.payload = crate::model::Body {
                    mass: carry,
                    com: nalgebra::Vector3::new(0.02, -0.01, 0.05),
                    inertia: nalgebra::Matrix3::zeros(),
                };
                let q0 = m.home.clone();
                ws.evaluate(&m, &q0);
                // The static loads at q₀, from `slip`'s own model: a first hold with no force.
                let zeros = vec![nalgebra::Vector2::zeros(); m.wheels.len()];
                hold_grip(&m, &ws, &q0, &mut tip, &mut grip, &zeros, &vec![0.0; k]);
                let (_, still) = slip(&m, &ws, &q0, &mut tip, &mut grip, None);
                assert!(
                    (still - 1.0).abs() < 1e-12,
                    "{name}: no force, margin {still}"
                );
                let statics = grip.loads.clone();
                let tangential: Vec<_> = (0..m.wheels.len())
                    .map(|_| {
                        nalgebra::Vector2::new(10.0 + 30.0 * rng.next(), 20.0 * rng.next() - 10.0)
                    })
                    .collect();
                let normal: Vec<f64> = statics
                    .iter()
                    .map(|n| n + 40.0 * rng.next() - 20.0)
                    .collect();
                hold_grip(&m, &ws, &q0, &mut tip, &mut grip, &tangential, &normal);
                let (_, margin) = slip(&m, &ws, &q0, &mut tip, &mut grip, None);
                let want = (0..m.wheels.len())
                    .map(|i| 1.0 - tangential[i].norm() / (0.6 * normal[i].max(1e-3)))
                    .fold(f64::INFINITY, f64::min);
                if normal.iter().take(m.wheels.len()).all(|&n| n > 1.0) {
                    assert!((margin - want).abs() < 1e-9, "{name}: {margin} vs {want}");
                }
                for _ in 0..8 {
                    let q = around(&m, &q0, 0.3, &mut rng);
                    let p = m.platform_index();
                    ws.evaluate(&m, &q);
                    let mut g = vec![f64::NAN; m.n()];
                    let (pot, least) = slip(&m, &ws, &q, &mut tip, &mut grip, Some(&mut g));
                    assert!(pot.is_finite() && least.is_finite(), "{name}");
                    let (mut t2, mut g2) = (tip.clone(), grip.clone());
                    let num = fd_all(&m, &ws, &q, &mut |w, x| {
                        slip(&m, w, x, &mut t2, &mut g2, None).0
                    });
                    assert!(close(&g, &num, 1e-6), "{name} {carry}: {g:?} vs {num:?}");
                    assert!(g[p..p + 3].iter().all(|x| x.abs() < 1e-9), "{name}: {g:?}");
                }
            }
        }
        assert!(robots >= 10, "{robots} robots");
    }

    /// A core for `src` on `m`, its workspace evaluated at `q`.
    fn core_at(src: &str, m: &Wmm, q: &[f64]) -> (ir::Mission, Core, Workspace) {
        let mission = mission(src);
        let mut ws = Workspace::new(m, Operational::Planar, Weighting::Identity).expect("ws");
        ws.evaluate(m, q);
        let core = Core::new(&mission, m, &ws).expect("joints known");
        (mission, core, ws)
    }

    fn first_task(m: &ir::Mission) -> &ir::Task {
        match &m.states[0].kind {
            ir::StateKind::Task(t) => t,
            ir::StateKind::Final { .. } => panic!("a task first"),
        }
    }

    const LIMITS: &str = "mission \"m\" { robot \"r\" period 10 ms
        constraint limits = joint_limits(elbow) {
            activate when margin < 10 deg
            release when margin > 20 deg
        }
        constraint dex = manipulability default
        blend 0.5 s
        task a { hold on elapsed > 100 s -> z } final z }";

    #[test]
    fn an_obstacle_is_reported_once_when_it_comes_in_range_or_in_time() {
        let sc = crate::files::scene::load(
            r#"Scene(obstacles: [
                Obstacle(name: "near", position: (2.0, 0.0), radius: 0.1, detect: InRange(0.5)),
                Obstacle(name: "late", position: (9.0, 9.0), detect: After(1.0)),
                Obstacle(name: "known", position: (-5.0, 0.0)),
            ])"#,
        )
        .expect("valid");
        let mut obstacles = Obstacles::new(Some(&sc));
        let mut reports = Vec::new();
        // The platform (footprint 0.35 m) drives towards `near` at 1 m/s for 2 s.
        for k in 0..=200 {
            let t = k as f64 * 0.01;
            obstacles.update(t, [t, 0.0], 0.35, |name, d| {
                reports.push((name.to_string(), (t * 100.0).round() / 100.0, d))
            });
        }
        let names: Vec<(&str, f64)> = reports.iter().map(|(n, t, _)| (n.as_str(), *t)).collect();
        // `near` at 2.0 − 0.1 − 0.35 − 0.5 = 1.05 m driven.
        assert_eq!(names, [("known", 0.0), ("late", 1.0), ("near", 1.05)]);
        assert!(reports[2].2 <= 0.5 + 1e-12);
        assert!(obstacles.known.iter().all(|&k| k));
    }

    #[test]
    fn hysteresis_does_not_chatter_between_the_thresholds() {
        let m = unicycle_2r();
        let (mission, mut core, mut ws) = core_at(LIMITS, &m, &m.home);
        let task = first_task(&mission);
        let obstacles = Obstacles::new(None);
        let env = Env {
            obstacles: &obstacles,
            scene: None,
        };
        let upper = m.arm.joints[1].limits.upper;
        let mut q = m.home.clone();
        // Margin (deg) over time: clear, past activation, then oscillating between the
        // thresholds 200 times, then past release.
        let mut margins = vec![30.0, 8.0];
        for k in 0..200 {
            margins.push(if k % 2 == 0 { 12.0 } else { 18.0 });
        }
        margins.push(25.0);
        let mut switches = Vec::new();
        for (tick, deg) in margins.iter().enumerate() {
            q[1] = upper - f64::to_radians(*deg);
            ws.evaluate(&m, &q);
            if let Some(s) = core.arbitrate(
                &Now {
                    t: tick as f64 * 0.01,
                    model: &m,
                    ws: &ws,
                    q: &q,
                    env: &env,
                },
                task,
            ) {
                switches.push((tick, s.to.map(|k| core.name(k).to_string())));
            }
        }
        let names: Vec<(usize, Option<&str>)> =
            switches.iter().map(|(t, n)| (*t, n.as_deref())).collect();
        assert_eq!(
            names,
            [(0, Some("dex")), (1, Some("limits")), (202, Some("dex"))],
            "one activation, one release, no chattering"
        );
    }

    #[test]
    fn the_redundancy_term_causes_no_operational_motion_and_decreases_the_potential() {
        let mut rng = Lcg(11);
        for m in [unicycle_2r(), six_r()] {
            let src = "mission \"m\" { robot \"r\" period 10 ms
                constraint dex = manipulability default blend 0 s
                task a { hold on elapsed > 1 s -> z } final z }";
            let (mission, mut core, mut ws) = core_at(src, &m, &m.home);
            let task = first_task(&mission);
            let obstacles = Obstacles::new(None);
            let env = Env {
                obstacles: &obstacles,
                scene: None,
            };
            for _ in 0..50 {
                let q = random_q(&m, &mut rng);
                ws.evaluate(&m, &q);
                core.arbitrate(
                    &Now {
                        t: 1.0,
                        model: &m,
                        ws: &ws,
                        q: &q,
                        env: &env,
                    },
                    task,
                );
                let mut u = vec![0.0; m.ndof()];
                let tick = core.command(
                    &Now {
                        t: 1.0,
                        model: &m,
                        ws: &ws,
                        q: &q,
                        env: &env,
                    },
                    &mut u,
                );
                assert_eq!(tick.active.map(|k| core.name(k)), Some("dex"));
                let nmob = ws.jbar.ncols();
                let red = nalgebra::DVector::from_column_slice(&core.c_red);
                let v = &ws.jbar * &red;
                if ws.lambda == 0.0 {
                    assert!(
                        v.norm() <= 1e-10 * red.norm().max(1e-12),
                        "‖J̄ N u0‖ = {} for ‖N u0‖ = {}",
                        v.norm(),
                        red.norm()
                    );
                }
                // With no operational motion, Ṗ = −α ‖Nᵀ Sᵀ ∇P‖² ≤ 0.
                assert!(tick.p_dot <= 1e-15, "Ṗ = {}", tick.p_dot);
                for (i, (x, max)) in u.iter().zip(&core.c_max).take(nmob).enumerate() {
                    assert!(x.abs() <= max * (1.0 + 1e-12), "input {i}");
                }
            }
        }
    }

    /// P over 200 ticks of a hold task whose only motion is the redundancy term, stepped by
    /// Euler at the period (the line search's own model of the motion).
    fn potential_history(alpha_max: &str) -> Vec<f64> {
        let m = unicycle_2r();
        let src = format!(
            "mission \"m\" {{ robot \"r\" period 10 ms alpha_max {alpha_max}
               constraint limits = joint_limits default {{ gain 3000 }} blend 0 s
               task a {{ hold on elapsed > 10 s -> z }} final z }}"
        );
        let mut q = m.home.clone();
        q[1] = 2.3;
        let (mission, mut core, mut ws) = core_at(&src, &m, &q);
        let task = first_task(&mission).clone();
        let obstacles = Obstacles::new(None);
        let env = Env {
            obstacles: &obstacles,
            scene: None,
        };
        let mut history = Vec::new();
        let joints: Vec<usize> = (0..m.n_arm()).collect();
        for k in 0..200 {
            let t = k as f64 * 0.01;
            ws.evaluate(&m, &q);
            core.arbitrate(
                &Now {
                    t,
                    model: &m,
                    ws: &ws,
                    q: &q,
                    env: &env,
                },
                &task,
            );
            let mut u = vec![0.0; m.ndof()];
            core.command(
                &Now {
                    t,
                    model: &m,
                    ws: &ws,
                    q: &q,
                    env: &env,
                },
                &mut u,
            );
            history.push(joint_limits(&m, &joints, &q, None).0);
            let qd = &ws.s * nalgebra::DVector::from_column_slice(&u);
            for (x, v) in q.iter_mut().zip(qd.iter()) {
                *x += 0.01 * v;
            }
        }
        history
    }

    #[test]
    fn armijo_makes_the_potential_decrease_where_a_fixed_step_overshoots() {
        let fixed = potential_history("1");
        let armijo = potential_history("armijo");
        // A gain this high overshoots the bowl's bottom with the full step: P goes up again.
        assert!(
            fixed.windows(2).any(|w| w[1] > w[0] + 1e-12),
            "no overshoot"
        );
        // The line search only takes steps that decrease P.
        for w in armijo.windows(2) {
            assert!(w[1] <= w[0] + 1e-12, "{} -> {}", w[0], w[1]);
        }
        assert!(armijo[199] < 0.5 * armijo[0]);
    }

    #[test]
    fn armijo_under_torque_takes_the_largest_halving_that_decreases_the_potential_enough() {
        let m = unicycle_2r();
        let src = "mission \"m\" { robot \"r\" period 10 ms alpha_max armijo
               constraint limits = joint_limits default { gain 3000 } blend 0 s
               task a { hold on elapsed > 10 s -> z } final z }";
        let mut q = m.home.clone();
        q[1] = 2.3;
        let (mission, mut core, ws) = core_at(src, &m, &q);
        assert!(core.uses_armijo());
        let task = first_task(&mission).clone();
        let obstacles = Obstacles::new(None);
        let env = Env {
            obstacles: &obstacles,
            scene: None,
        };
        let now = Now {
            t: 0.0,
            model: &m,
            ws: &ws,
            q: &q,
            env: &env,
        };
        core.arbitrate(&now, &task);
        let g = core.input_gradient(&now).to_vec();
        let nmob = g.len();
        // The potential one period on, from the inputs' velocity u and the redundancy
        // acceleration α a: q + dt S (u + α dt a).
        let dt = 0.01;
        let p_at = |core: &mut Core, u: &[f64], a: &[f64], alpha: f64| {
            let mut qn = q.clone();
            for (r, x) in qn.iter_mut().enumerate() {
                *x += (0..nmob)
                    .map(|c| ws.s[(r, c)] * dt * (u[c] + alpha * dt * a[c]))
                    .sum::<f64>();
            }
            let mut wn = ws.clone();
            wn.evaluate(&m, &qn);
            core.potential_value(&Now {
                ws: &wn,
                q: &qn,
                ..now
            })
        };
        let u: Vec<f64> = (0..nmob).map(|c| 0.01 * (c as f64 - 1.0)).collect();
        for (k, expect_full) in [(1e-3, true), (10.0, true), (100.0, false), (1000.0, false)] {
            // Along −Sᵀ∇P, scaled: gentle (the full step decreases P enough) or past the
            // bowl (measured α: 1, 1, 1/8, 1/64).
            let a: Vec<f64> = g.iter().map(|x| -k * x).collect();
            let alpha = core.armijo_under_torque(&now, &u, &a);
            let slope: f64 = g.iter().zip(&a).map(|(g, a)| g * a * dt * dt).sum();
            let p0 = p_at(&mut core, &u, &a, 0.0);
            let enough =
                |core: &mut Core, al: f64| p_at(core, &u, &a, al) <= p0 + ARMIJO_SIGMA * al * slope;
            assert!(enough(&mut core, alpha), "{k}: α {alpha} not a decrease");
            assert_eq!(alpha == 1.0, expect_full, "{k}: α {alpha}");
            if alpha < 1.0 {
                // The largest such halving: twice it does not decrease P enough.
                assert!(
                    !enough(&mut core, 2.0 * alpha),
                    "{k}: 2α = {} would do",
                    2.0 * alpha
                );
            }
        }
        // Up the slope the rule leaves α_s,max as it is.
        let up: Vec<f64> = g.iter().map(|x| 1e5 * x).collect();
        assert_eq!(core.armijo_under_torque(&now, &u, &up), core.alpha_max());
    }

    #[test]
    fn blends_chain_continuously_through_three_switches_within_one_blend_time() {
        let m = unicycle_2r();
        let src = "mission \"m\" { robot \"r\" period 10 ms blend 0.5 s
            constraint limits = joint_limits
            constraint shoulder = joint_limits(shoulder) { gain 4 }
            constraint dex = manipulability default
            constraint dex2 = manipulability { gain 3 }
            task a { hold on elapsed > 100 s -> z } final z }";
        let mut q = m.home.clone();
        q[0] = 1.9;
        q[1] = 2.2;
        let (_, mut core, ws) = core_at(src, &m, &q);
        let obstacles = Obstacles::new(None);
        let env = Env {
            obstacles: &obstacles,
            scene: None,
        };
        let now = |t: f64| Now {
            t,
            model: &m,
            ws: &ws,
            q: &q,
            env: &env,
        };
        let state = |core: &mut Core, t: f64| {
            let p = core.potential_value(&now(t));
            assert!(core.blended_gradient(&now(t)));
            (p, nalgebra::DVector::from_column_slice(&core.grad))
        };
        // dex from the start; then limits, shoulder, dex2 and limits again, four switches
        // 0.1 s apart within the 0.5 s blend.
        core.switch_to(Some(2), 0.0);
        let switches = [(1.0, 0), (1.1, 1), (1.2, 3), (1.3, 0)];
        let (mut last, mut t, h) = (state(&mut core, 1.0 - 1e-3), 1.0 - 1e-3, 1e-3);
        let values: Vec<f64> = (0..4).map(|k| core.value(k, &now(0.0)).abs()).collect();
        let bound = values.iter().fold(0.0f64, |a, &b| a.max(b));
        let mut biggest_step = 0.0f64;
        while t < 2.0 {
            t += h;
            let before = state(&mut core, t);
            if let Some(&(_, k)) = switches.iter().find(|(ts, _)| (ts - t).abs() < 0.5 * h) {
                core.switch_to(Some(k), t);
                let after = state(&mut core, t);
                // At the switch itself: the same potential and gradient.
                assert!((after.0 - before.0).abs() <= 1e-12 * bound, "P at {t}");
                assert!(
                    (&after.1 - &before.1).norm() <= 1e-12 * before.1.norm().max(1.0),
                    "grad P at {t}"
                );
            }
            // Between ticks: the weights move no faster than β² does (2/blend per second).
            let now_state = state(&mut core, t);
            let step = (now_state.0 - last.0).abs();
            biggest_step = biggest_step.max(step);
            assert!(
                step <= 2.0 * 2.0 / 0.5 * h * bound,
                "P jumps by {step} at {t}"
            );
            last = now_state;
        }
        // The weights at the end: limits alone, after the last blend.
        assert_eq!(core.weights(2.0), &[1.0, 0.0, 0.0, 0.0]);
        assert!(biggest_step > 0.0);
    }

    #[test]
    fn a_more_critical_candidate_takes_over_by_its_margin_or_after_its_dwell() {
        let m = unicycle_2r();
        let src = "mission \"m\" { robot \"r\" period 10 ms blend 0.3 s
            takeover margin 0.5 dwell 0.2 s
            constraint s = joint_limits(shoulder) {
                activate when margin < 30 deg
                release when margin > 40 deg
            }
            constraint e = joint_limits(elbow) {
                activate when margin < 30 deg
                release when margin > 40 deg
            }
            task a { hold on elapsed > 100 s -> z } final z }";
        let deg = |d: f64| d.to_radians();
        let at = |s_margin: f64, e_margin: f64| {
            let mut q = m.home.clone();
            q[0] = m.arm.joints[0].limits.upper - deg(s_margin);
            q[1] = m.arm.joints[1].limits.upper - deg(e_margin);
            q
        };
        let q0 = at(25.0, 50.0);
        let (mission, mut core, _) = core_at(src, &m, &q0);
        let task = first_task(&mission);
        let obstacles = Obstacles::new(None);
        let env = Env {
            obstacles: &obstacles,
            scene: None,
        };
        let arbitrate = |core: &mut Core, t: f64, q: &[f64]| {
            let mut ws = Workspace::new(&m, Operational::Planar, Weighting::Identity).expect("ws");
            ws.evaluate(&m, q);
            core.arbitrate(
                &Now {
                    t,
                    model: &m,
                    ws: &ws,
                    q,
                    env: &env,
                },
                task,
            )
            .map(|s| s.to)
        };
        // The shoulder is critical (κ = 0.5): it becomes active.
        assert_eq!(arbitrate(&mut core, 0.0, &q0), Some(Some(0)));
        // The elbow becomes more critical (κ = 0.6), not by the margin: the shoulder stays
        // until the elbow has been more critical for the 0.2 s dwell (from 1.01 s).
        let q1 = at(25.0, 24.0);
        for k in 1..21 {
            assert_eq!(arbitrate(&mut core, 1.0 + 0.01 * f64::from(k), &q1), None);
        }
        assert_eq!(arbitrate(&mut core, 1.21, &q1), Some(Some(1)));
        // The shoulder comes back more critical (κ 1.6 against 0.6): by the margin, at once.
        let q2 = at(14.0, 24.0);
        assert_eq!(arbitrate(&mut core, 1.22, &q2), Some(Some(0)));
        // A candidate that stops being more critical before its dwell resets it.
        let q3 = at(14.0, 13.5);
        assert_eq!(arbitrate(&mut core, 1.3, &q3), None);
        assert_eq!(arbitrate(&mut core, 1.4, &q2), None);
        assert_eq!(arbitrate(&mut core, 1.45, &q3), None);
        assert_eq!(arbitrate(&mut core, 1.6, &q3), None);
        assert_eq!(arbitrate(&mut core, 1.65, &q3), Some(Some(1)));
        // The shoulder, written first, as critical as the elbow: a tie is not more critical,
        // however long it lasts (the margin is not zero).
        let q4 = at(13.5, 13.5);
        for k in 0..40 {
            assert_eq!(arbitrate(&mut core, 1.7 + 0.01 * f64::from(k), &q4), None);
        }
    }

    #[test]
    fn the_blend_is_continuous() {
        let m = unicycle_2r();
        let src = "mission \"m\" { robot \"r\" period 10 ms
            constraint limits = joint_limits {
                activate when margin < 30 deg
                release when margin > 40 deg
                blend 0.5 s
            }
            constraint dex = manipulability default
            task a { hold on elapsed > 100 s -> z } final z }";
        let mut q = m.home.clone();
        q[1] = m.arm.joints[1].limits.upper - 0.9;
        let (mission, mut core, ws) = core_at(src, &m, &q);
        let task = first_task(&mission);
        let obstacles = Obstacles::new(None);
        let env = Env {
            obstacles: &obstacles,
            scene: None,
        };
        let command = |core: &mut Core, t: f64| {
            let mut u = vec![0.0; m.ndof()];
            core.command(
                &Now {
                    t,
                    model: &m,
                    ws: &ws,
                    q: &q,
                    env: &env,
                },
                &mut u,
            );
            core.c_red.clone()
        };
        // The default first (margin 0.9 rad > 40 deg? no: 51.6 deg, clear).
        core.arbitrate(
            &Now {
                t: 0.0,
                model: &m,
                ws: &ws,
                q: &q,
                env: &env,
            },
            task,
        );
        let dex = command(&mut core, 0.0);
        // The elbow moves close to its limit: `limits` takes over at t = 1 s.
        q[1] = m.arm.joints[1].limits.upper - 0.3;
        let mut ws2 = ws.clone();
        ws2.evaluate(&m, &q);
        let sw = core
            .arbitrate(
                &Now {
                    t: 1.0,
                    model: &m,
                    ws: &ws2,
                    q: &q,
                    env: &env,
                },
                task,
            )
            .expect("a switch");
        assert_eq!(sw.blend_s, 0.5);
        let at = |core: &mut Core, t: f64| {
            let mut u = vec![0.0; m.ndof()];
            core.command(
                &Now {
                    t,
                    model: &m,
                    ws: &ws2,
                    q: &q,
                    env: &env,
                },
                &mut u,
            );
            nalgebra::DVector::from_column_slice(&core.c_red)
        };
        let start = at(&mut core, 1.0);
        let end = at(&mut core, 1.5);
        // At the switch the command is the old constraint's (at the new configuration); the
        // blend then moves it in steps no larger than the slope of β² allows.
        let dex_only = "mission \"m\" { robot \"r\" period 10 ms
            constraint dex = manipulability default
            task a { hold on elapsed > 100 s -> z } final z }";
        let (dex_mission, mut old_core, _) = core_at(dex_only, &m, &q);
        old_core.arbitrate(
            &Now {
                t: 0.0,
                model: &m,
                ws: &ws2,
                q: &q,
                env: &env,
            },
            first_task(&dex_mission),
        );
        let mut u = vec![0.0; m.ndof()];
        old_core.command(
            &Now {
                t: 10.0,
                model: &m,
                ws: &ws2,
                q: &q,
                env: &env,
            },
            &mut u,
        );
        assert!(dex.iter().all(|x| x.is_finite()));
        let old = nalgebra::DVector::from_column_slice(&old_core.c_red);
        assert!((&start - &old).norm() <= 1e-12 * old.norm().max(1.0));
        let dt = 0.01;
        let bound = (start.norm() + end.norm()) * 2.0 * dt / 0.5 + 1e-12;
        let mut prev = start.clone();
        let mut t = 1.0;
        while t < 1.6 {
            t += dt;
            let c = at(&mut core, t);
            assert!((&c - &prev).norm() <= bound, "jump at t = {t}");
            prev = c;
        }
        assert!((&prev - &end).norm() <= 1e-12 * end.norm().max(1.0));
    }

    #[test]
    fn alpha_keeps_every_input_within_its_bound() {
        let mut rng = Lcg(5);
        for _ in 0..2000 {
            let n = 1 + (rng.next() * 8.0) as usize;
            let c_max: Vec<f64> = (0..n).map(|_| 0.1 + rng.next()).collect();
            let mut c_op: Vec<f64> = (0..n).map(|_| 4.0 * rng.next() - 2.0).collect();
            let c_red: Vec<f64> = (0..n)
                .map(|_| {
                    if rng.next() < 0.2 {
                        0.0
                    } else {
                        6.0 * rng.next() - 3.0
                    }
                })
                .collect();
            let s = scale_into_limits(&mut c_op, &c_max);
            assert!(s > 0.0 && s <= 1.0);
            let a = alpha(&c_op, &c_red, &c_max, 1.0);
            assert!((0.0..=1.0).contains(&a));
            for i in 0..n {
                let c = c_op[i] + a * c_red[i];
                assert!(c.abs() <= c_max[i] * (1.0 + 1e-12), "{c} > {}", c_max[i]);
            }
            // α is the largest such scale (up to α_max): one component is at its bound, or
            // α = α_max.
            let tight = (0..n).any(|i| {
                c_red[i] != 0.0 && ((c_op[i] + a * c_red[i]).abs() - c_max[i]).abs() < 1e-9
            });
            assert!(tight || a == 1.0);
        }
    }

    #[test]
    fn the_time_scale_follows_alpha_within_its_rate() {
        let mut r = 1.0;
        let dt = 0.01;
        let mut trace = Vec::new();
        for k in 0..300 {
            let a = if k < 150 { 0.05 } else { 0.9 };
            let next = time_scale(r, a, 0.2, true, dt);
            assert!((next - r).abs() <= TIME_SCALE_RATE * dt + 1e-15);
            r = next;
            trace.push(r);
        }
        assert!((trace[149] - 0.25).abs() < 1e-12, "settles at α/A");
        assert_eq!(trace[299], 1.0, "recovers");
        assert!(trace.iter().all(|&x| (MIN_TIME_SCALE..=1.0).contains(&x)));
    }
}
