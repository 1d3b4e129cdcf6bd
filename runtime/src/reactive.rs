//! The reactive control core (paper §4, DESIGN.md §5): secondary constraints as potentials with
//! analytic gradients and criticality indicators, their arbitration (one active at a time,
//! activation and release thresholds, a default, blended switches), the redundancy term
//! u₀ = −K(∇PᵀS N)ᵀ, and the actuator-limit scaling c = c_op + α_s N u₀ with |c| ≤ c_max.
//!
//! Kinematic form: c = u over the mobility inputs [u_m; η] (the steering rates are held at 0 by
//! the operational controller), E = B̄ restricted to them, I − E⋆E the null projector of
//! [`Workspace`]. Nothing here reads a clock or allocates per tick: buffers are sized once.

use nalgebra::{DMatrix, Vector3};
use wmm_lang::ir::{self, Cmp, Potential};

use crate::{
    kin::Workspace,
    model::{JointKind, Wmm},
    scene::{Detect, Scene},
};

/// Distances below this (m) count as this, so that potentials 1/d stay finite on contact.
pub const MIN_DISTANCE_M: f64 = 1e-3;

/// The obstacles the controller knows of, and when it learnt of each.
#[derive(Debug, Clone, Default)]
pub struct Obstacles {
    /// (x, y, radius, height) of each scene obstacle, in scene order.
    all: Vec<[f64; 4]>,
    detect: Vec<Detect>,
    names: Vec<String>,
    /// Known so far (detection is never undone).
    pub known: Vec<bool>,
}

impl Obstacles {
    pub fn new(scene: Option<&Scene>) -> Self {
        let obs = scene.map_or(&[][..], |s| &s.obstacles[..]);
        Obstacles {
            all: obs
                .iter()
                .map(|o| [o.position.0, o.position.1, o.radius, o.height])
                .collect(),
            detect: obs.iter().map(|o| o.detect).collect(),
            names: obs.iter().map(|o| o.name.clone()).collect(),
            known: vec![false; obs.len()],
        }
    }

    /// Updates detection at time `t` with the platform at `platform` (x, y) and its footprint
    /// radius; calls `found` with the name and distance of each obstacle detected now.
    pub fn update(
        &mut self,
        t: f64,
        platform: [f64; 2],
        footprint: f64,
        mut found: impl FnMut(&str, f64),
    ) {
        for k in 0..self.all.len() {
            if self.known[k] {
                continue;
            }
            let [x, y, r, _] = self.all[k];
            let d = (platform[0] - x).hypot(platform[1] - y) - footprint - r;
            let now = match self.detect[k] {
                Detect::Always => true,
                Detect::InRange(range) => d <= range,
                Detect::After(t0) => t >= t0,
            };
            if now {
                self.known[k] = true;
                found(&self.names[k], d);
            }
        }
    }

    fn iter_known(&self) -> impl Iterator<Item = &[f64; 4]> {
        self.all
            .iter()
            .zip(&self.known)
            .filter_map(|(o, &k)| k.then_some(o))
    }
}

/// What a potential needs besides the model and the workspace.
#[derive(Debug, Clone, Copy)]
pub struct Env<'a> {
    pub obstacles: &'a Obstacles,
    pub scene: Option<&'a Scene>,
}

/// A constraint resolved against the model: joint names to indices.
#[derive(Debug, Clone, PartialEq)]
enum Kind {
    ObstaclePlatform,
    ObstacleArm,
    /// Arm joint indices (revolute ones count for the margin).
    JointLimits(Vec<usize>),
    Manipulability,
    /// Not executed by this core (refused by [`crate::support`]).
    ImpactReduction,
}

/// The constraint a task can name, resolved.
#[derive(Debug, Clone, PartialEq)]
struct Resolved {
    kind: Kind,
    gain: f64,
    activate: Option<ir::Threshold>,
    release: Option<ir::Threshold>,
    blend_s: Option<f64>,
    default: bool,
}

/// A constraint's joint name the robot does not have.
#[derive(Debug, Clone, PartialEq)]
pub struct UnknownJoint(pub String);

/// Indicator of the obstacle distance of the platform's footprint, m, and its gradient over q.
pub fn obstacle_platform(
    model: &Wmm,
    ws: &Workspace,
    env: &Env<'_>,
    grad: Option<&mut [f64]>,
) -> f64 {
    let p = ws.frames[0].translation.vector;
    let crate::robot::Footprint::Circle { radius } = model.footprint;
    let mut best = (f64::INFINITY, [0.0, 0.0]);
    for &[x, y, r, _] in env.obstacles.iter_known() {
        let (dx, dy) = (p.x - x, p.y - y);
        let rho = dx.hypot(dy);
        let d = rho - radius - r;
        if d < best.0 {
            let dir = if rho > 0.0 {
                [dx / rho, dy / rho]
            } else {
                [1.0, 0.0]
            };
            best = (d, dir);
        }
    }
    if let Some(g) = grad {
        g.fill(0.0);
        if best.0.is_finite() {
            let k = model.platform_index();
            g[k] = best.1[0];
            g[k + 1] = best.1[1];
        }
    }
    best.0
}

/// The distance from a point to a vertical cylinder (radius r, height h, on the ground) and the
/// unit direction from the cylinder to the point (negative inside).
fn cylinder_distance(p: &Vector3<f64>, [x, y, r, h]: [f64; 4]) -> (f64, Vector3<f64>) {
    let (dx, dy) = (p.x - x, p.y - y);
    let rho = dx.hypot(dy);
    let radial = if rho > 0.0 {
        Vector3::new(dx / rho, dy / rho, 0.0)
    } else {
        Vector3::x()
    };
    let (dr, dz) = (rho - r, p.z - h);
    if dr > 0.0 && dz > 0.0 {
        let d = dr.hypot(dz);
        (d, (radial * dr + Vector3::z() * dz) / d)
    } else if dr > 0.0 {
        (dr, radial)
    } else if dz > 0.0 {
        (dz, Vector3::z())
    } else if dr > dz {
        (dr, radial)
    } else {
        (dz, Vector3::z())
    }
}

/// Indicator of the obstacle distance of the arm (its joint origins and tool point, to the
/// obstacles' cylinders), m, and its gradient over q.
fn obstacle_arm(model: &Wmm, ws: &Workspace, env: &Env<'_>, grad: Option<&mut [f64]>) -> f64 {
    let nm = model.n_arm();
    // Point j: joint j's origin (j < n_m) or the tool (j = n_m).
    let point = |j: usize| ws.frames[2 + j].translation.vector;
    let mut best = (f64::INFINITY, 0usize, Vector3::zeros());
    for &o in env.obstacles.iter_known() {
        for j in 0..=nm {
            let (d, dir) = cylinder_distance(&point(j), o);
            if d < best.0 {
                best = (d, j, dir);
            }
        }
    }
    if let Some(g) = grad {
        g.fill(0.0);
        let (d, j, dir) = best;
        if d.is_finite() {
            let p = point(j);
            // ∂p/∂q: the joints before the point, and the platform.
            for (i, joint) in model.arm.joints.iter().enumerate().take(j + 1) {
                let f = &ws.frames[2 + i];
                let z = f.rotation * joint.axis.into_inner();
                let col = match joint.kind {
                    JointKind::Revolute if i < j => z.cross(&(p - f.translation.vector)),
                    JointKind::Prismatic if i <= j => z,
                    _ => Vector3::zeros(),
                };
                g[i] = dir.dot(&col);
            }
            let k = model.platform_index();
            let r = p - ws.frames[0].translation.vector;
            g[k] = dir.x;
            g[k + 1] = dir.y;
            g[k + 2] = dir.dot(&Vector3::new(-r.y, r.x, 0.0));
        }
    }
    best.0
}

/// The joint-limit potential Σ ((2q − q⁺ − q⁻)/(q⁺ − q⁻))² (0 mid-range, 1 at a limit) with its
/// gradient; returns (P, margin) where the margin is the smallest distance of a listed revolute
/// joint to a limit, rad.
fn joint_limits(model: &Wmm, joints: &[usize], q: &[f64], grad: Option<&mut [f64]>) -> (f64, f64) {
    let mut p = 0.0;
    let mut margin = f64::INFINITY;
    let mut g = grad;
    if let Some(g) = g.as_deref_mut() {
        g.fill(0.0);
    }
    for &j in joints {
        let l = &model.arm.joints[j].limits;
        let range = l.upper - l.lower;
        let x = (2.0 * q[j] - l.upper - l.lower) / range;
        p += x * x;
        if let Some(g) = g.as_deref_mut() {
            g[j] = 4.0 * x / range;
        }
        if model.arm.joints[j].kind == JointKind::Revolute {
            margin = margin.min((q[j] - l.lower).min(l.upper - q[j]));
        }
    }
    (p, margin)
}

/// Scratch space of the manipulability gradient, sized once.
#[derive(Debug, Clone)]
struct ManipBuffers {
    /// ∂J̄/∂q_k, 6 × n_mob.
    dj: DMatrix<f64>,
    /// M = J̄J̄ᵀ, then its Cholesky factor (lower).
    l: DMatrix<f64>,
    /// G = M⁻¹J̄, m × n_mob.
    g: DMatrix<f64>,
}

/// The manipulability w = √det(J̄J̄ᵀ) and, with `grad`, the gradient of P = −ln w:
/// ∂P/∂q_k = −Σ_ic (M⁻¹J̄)_ic ∂J̄_ic/∂q_k (analytic ∂J̄, [`Wmm::jbar_derivative_into`]).
fn manipulability(
    model: &Wmm,
    ws: &Workspace,
    q: &[f64],
    b: &mut ManipBuffers,
    grad: Option<&mut [f64]>,
) -> f64 {
    let (m, nmob) = (ws.jbar.nrows(), ws.jbar.ncols());
    for i in 0..m {
        for k in 0..m {
            let mut s = 0.0;
            for c in 0..nmob {
                s += ws.jbar[(i, c)] * ws.jbar[(k, c)];
            }
            b.l[(i, k)] = s;
        }
    }
    // In-place Cholesky of the m × m (m ≤ 6) Gram matrix.
    let mut w = 1.0;
    for j in 0..m {
        let mut d = b.l[(j, j)];
        for k in 0..j {
            d -= b.l[(j, k)] * b.l[(j, k)];
        }
        if d <= 0.0 {
            if let Some(g) = grad {
                g.fill(0.0);
            }
            return 0.0;
        }
        let d = d.sqrt();
        b.l[(j, j)] = d;
        w *= d;
        for i in j + 1..m {
            let mut s = b.l[(i, j)];
            for k in 0..j {
                s -= b.l[(i, k)] * b.l[(j, k)];
            }
            b.l[(i, j)] = s / d;
        }
    }
    let Some(grad) = grad else {
        return w;
    };
    // G = M⁻¹ J̄, column by column: L y = J̄_c, Lᵀ g = y.
    for c in 0..nmob {
        for i in 0..m {
            let mut s = ws.jbar[(i, c)];
            for k in 0..i {
                s -= b.l[(i, k)] * b.g[(k, c)];
            }
            b.g[(i, c)] = s / b.l[(i, i)];
        }
        for i in (0..m).rev() {
            let mut s = b.g[(i, c)];
            for k in i + 1..m {
                s -= b.l[(k, i)] * b.g[(k, c)];
            }
            b.g[(i, c)] = s / b.l[(i, i)];
        }
    }
    grad.fill(0.0);
    let rows = ws.op.rows();
    let nm = model.n_arm();
    let heading = model.platform_index() + 2;
    let steer = model.steer_index()..model.n();
    for k in (0..nm).chain([heading]).chain(steer) {
        model.jbar_derivative_into(&ws.frames, &ws.s, q, k, &mut b.dj);
        let mut dot = 0.0;
        for (i, &r) in rows.iter().enumerate() {
            for c in 0..nmob {
                dot += b.g[(i, c)] * b.dj[(r, c)];
            }
        }
        grad[k] = -dot;
    }
    w
}

/// Signed distance from the tool to a scene surface's plane, m (positive on the normal's side);
/// the nearest surface when `name` is `None`. ∞ without a scene or surface.
pub fn surface_distance(ws: &Workspace, scene: Option<&Scene>, name: Option<&str>) -> f64 {
    let Some(scene) = scene else {
        return f64::INFINITY;
    };
    let p = ws.frames[ws.frames.len() - 1].translation.vector;
    let mut best = f64::INFINITY;
    for s in &scene.surfaces {
        if name.is_some_and(|n| n != s.name) {
            continue;
        }
        let n = Vector3::new(s.normal.0, s.normal.1, s.normal.2).normalize();
        let d = (p - Vector3::new(s.point.0, s.point.1, s.point.2)).dot(&n);
        if d.abs() < best.abs() {
            best = d;
        }
    }
    best
}

/// Per-input bounds |c_i| ≤ c_max,i of the kinematic command over [u_m; η; ζ]: the joints'
/// velocity limits; for η_k, the platform's speed and yaw-rate limits divided by what a unit
/// η_k gives (its column of R(ϑ)Σ in S); ζ unbounded (held at 0). ∞ where the robot states no
/// limit.
pub fn input_limits(model: &Wmm, ws: &Workspace, c_max: &mut [f64]) {
    c_max.fill(f64::INFINITY);
    let nm = model.n_arm();
    for (c, j) in c_max.iter_mut().zip(&model.arm.joints) {
        *c = j.limits.velocity;
    }
    if let Some(l) = model.platform_limits {
        let p = model.platform_index();
        for k in 0..model.delta_mob() {
            let (rx, ry, e) = (ws.s[(p, nm + k)], ws.s[(p + 1, nm + k)], ws.s[(p + 2, nm + k)]);
            let v = rx.hypot(ry);
            let mut lim = f64::INFINITY;
            if v > 1e-12 {
                lim = lim.min(l.speed / v);
            }
            if e.abs() > 1e-12 {
                lim = lim.min(l.yaw_rate / e.abs());
            }
            c_max[nm + k] = lim;
        }
    }
}

/// The scale α_s of the redundancy term so that c_op + α_s c_red stays within the bounds
/// (DESIGN.md §5), at most `alpha_max`; components with c_red,i = 0 are excluded. `c_op` must
/// already be within its bounds.
pub fn alpha(c_op: &[f64], c_red: &[f64], c_max: &[f64], alpha_max: f64) -> f64 {
    let mut a = alpha_max;
    for ((&op, &red), &max) in c_op.iter().zip(c_red).zip(c_max) {
        if red != 0.0 && max.is_finite() {
            a = a.min((max * red.signum() - op).abs() / red.abs());
        }
    }
    a.max(0.0)
}

/// Scales `c_op` into its bounds; returns the factor (1: within them already).
pub fn scale_into_limits(c_op: &mut [f64], c_max: &[f64]) -> f64 {
    let mut s: f64 = 1.0;
    for (&c, &max) in c_op.iter().zip(c_max) {
        if c.abs() > max {
            s = s.min(max / c.abs());
        }
    }
    if s < 1.0 {
        for c in c_op.iter_mut() {
            *c *= s;
        }
    }
    s
}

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
    active: Option<usize>,
    /// The blend in progress: from which constraint, since when, for how long.
    blend_from: Option<usize>,
    blend_start: f64,
    blend_s: f64,
    /// This tick's indicator of each constraint.
    pub indicators: Vec<f64>,
    grad: Vec<f64>,
    grad_old: Vec<f64>,
    /// Sᵀ∇P on the mobility inputs.
    g: Vec<f64>,
    /// The redundancy command c_red = N u₀, u₀ = −K Nᵀ Sᵀ∇P.
    pub c_red: Vec<f64>,
    u0: Vec<f64>,
    pub c_max: Vec<f64>,
    manip: ManipBuffers,
}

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
                Potential::ImpactReduction { .. } => Kind::ImpactReduction,
            };
            constraints.push(Resolved {
                kind,
                gain: c.gain,
                activate: c.activate,
                release: c.release,
                blend_s: c.blend_s,
                default: c.default,
            });
        }
        let (m, nmob, n) = (ws.jbar.nrows(), ws.jbar.ncols(), model.n());
        let k = constraints.len();
        Ok(Core {
            names: mission.constraints.iter().map(|c| c.name.clone()).collect(),
            constraints,
            mission_blend_s: mission.blend_s,
            alpha_max: match mission.alpha_max {
                ir::AlphaMax::Value(a) => a,
                ir::AlphaMax::Armijo => 1.0,
            },
            candidate: vec![false; k],
            active: None,
            blend_from: None,
            blend_start: 0.0,
            blend_s: 0.0,
            indicators: vec![f64::NAN; k],
            grad: vec![0.0; n],
            grad_old: vec![0.0; n],
            g: vec![0.0; nmob],
            c_red: vec![0.0; nmob],
            u0: vec![0.0; nmob],
            c_max: vec![f64::INFINITY; model.ndof()],
            manip: ManipBuffers {
                dj: DMatrix::zeros(6, nmob),
                l: DMatrix::zeros(m, m),
                g: DMatrix::zeros(m, nmob),
            },
        })
    }

    pub fn name(&self, k: usize) -> &str {
        &self.names[k]
    }

    pub fn active(&self) -> Option<usize> {
        self.active
    }

    /// A constraint's potential (with its gain) into `grad` when given, and its indicator.
    fn evaluate(
        &mut self,
        k: usize,
        model: &Wmm,
        ws: &Workspace,
        q: &[f64],
        env: &Env<'_>,
        which: Option<bool>,
    ) -> f64 {
        // `which`: Some(false) → self.grad, Some(true) → self.grad_old, None → no gradient.
        let (grad, grad_old, manip) = (&mut self.grad, &mut self.grad_old, &mut self.manip);
        let g = match which {
            Some(false) => Some(&mut grad[..]),
            Some(true) => Some(&mut grad_old[..]),
            None => None,
        };
        let c = &self.constraints[k];
        let gain = c.gain;
        let (indicator, scale) = match &c.kind {
            Kind::ObstaclePlatform | Kind::ObstacleArm => {
                let mut g = g;
                let d = if c.kind == Kind::ObstaclePlatform {
                    obstacle_platform(model, ws, env, g.as_deref_mut())
                } else {
                    obstacle_arm(model, ws, env, g.as_deref_mut())
                };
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
            Kind::ImpactReduction => {
                let d = surface_distance(ws, env.scene, None);
                (d, g.map(|g| {
                    g.fill(0.0);
                    (g, 0.0)
                }))
            }
        };
        if let Some((g, s)) = scale {
            for x in g.iter_mut() {
                *x *= s * gain;
            }
        }
        indicator
    }

    /// Evaluates every indicator, runs the arbitration for `task` at time `t`, and returns the
    /// switch it made, if any.
    pub fn arbitrate(
        &mut self,
        t: f64,
        task: &ir::Task,
        model: &Wmm,
        ws: &Workspace,
        q: &[f64],
        env: &Env<'_>,
    ) -> Option<Switch> {
        for k in 0..self.constraints.len() {
            self.indicators[k] = self.evaluate(k, model, ws, q, env, None);
        }
        let mut best: Option<(usize, f64)> = None;
        for k in 0..self.constraints.len() {
            let c = &self.constraints[k];
            let v = self.indicators[k];
            if task.ignores.contains(&k) {
                self.candidate[k] = false;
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
            let forced = task.uses.iter().any(|u| {
                u.constraint == k
                    && u.within.as_ref().is_none_or(|(d, surface)| {
                        surface_distance(ws, env.scene, Some(surface)).abs() <= *d
                    })
            });
            if !(self.candidate[k] || forced) {
                continue;
            }
            let kappa = criticality(c, v).max(0.0);
            if best.is_none_or(|(_, b)| kappa > b) {
                best = Some((k, kappa));
            }
        }
        let chosen = best.map(|(k, _)| k).or_else(|| {
            (0..self.constraints.len())
                .find(|&k| self.constraints[k].default && !task.ignores.contains(&k))
        });
        if chosen == self.active {
            return None;
        }
        let from = self.active;
        self.blend_from = from;
        self.active = chosen;
        self.blend_start = t;
        self.blend_s = chosen
            .and_then(|k| self.constraints[k].blend_s)
            .unwrap_or(self.mission_blend_s);
        Some(Switch {
            from,
            to: chosen,
            indicator: chosen.map_or(f64::NAN, |k| self.indicators[k]),
            blend_s: self.blend_s,
        })
    }

    /// β(t) of the blend in progress: 0 → 1 over the blend time.
    pub fn beta(&self, t: f64) -> f64 {
        if self.blend_s <= 0.0 {
            1.0
        } else {
            ((t - self.blend_start) / self.blend_s).clamp(0.0, 1.0)
        }
    }

    /// The redundancy command for this tick into `c_red` (after [`Core::arbitrate`]), and the
    /// total command: `u[..n_mob]` holds c_op on entry and c = s c_op + α_s c_red on return.
    pub fn command(
        &mut self,
        t: f64,
        model: &Wmm,
        ws: &Workspace,
        q: &[f64],
        env: &Env<'_>,
        u: &mut [f64],
    ) -> Tick {
        let nmob = ws.jbar.ncols();
        input_limits(model, ws, &mut self.c_max);
        let scale = scale_into_limits(&mut u[..nmob], &self.c_max[..nmob]);
        let beta = self.beta(t);
        let Some(k) = self.active else {
            self.c_red.fill(0.0);
            let from = self.blend_from;
            // Blending out to no constraint: P = P_old (1 − β²).
            if let Some(old) = from.filter(|_| beta < 1.0) {
                self.evaluate(old, model, ws, q, env, Some(true));
                let w = 1.0 - beta * beta;
                for x in self.grad_old.iter_mut() {
                    *x *= w;
                }
                std::mem::swap(&mut self.grad, &mut self.grad_old);
                return self.redundancy(ws, u, scale, beta, None);
            }
            return Tick {
                active: None,
                beta,
                alpha: 0.0,
                scale,
                p_dot: 0.0,
            };
        };
        self.evaluate(k, model, ws, q, env, Some(false));
        if beta < 1.0 {
            let b2 = beta * beta;
            match self.blend_from {
                Some(old) => {
                    self.evaluate(old, model, ws, q, env, Some(true));
                    for (g, o) in self.grad.iter_mut().zip(&self.grad_old) {
                        *g = b2 * *g + (1.0 - b2) * o;
                    }
                }
                None => {
                    for g in self.grad.iter_mut() {
                        *g *= b2;
                    }
                }
            }
        }
        self.redundancy(ws, u, scale, beta, Some(k))
    }

    /// u₀ = −Nᵀ Sᵀ ∇P (gain in ∇P), c_red = N u₀, α_s, and c = c_op + α_s c_red.
    fn redundancy(
        &mut self,
        ws: &Workspace,
        u: &mut [f64],
        scale: f64,
        beta: f64,
        active: Option<usize>,
    ) -> Tick {
        let nmob = ws.jbar.ncols();
        // g = S_mobᵀ ∇P.
        for c in 0..nmob {
            let mut s = 0.0;
            for (r, &gr) in self.grad.iter().enumerate() {
                s += ws.s[(r, c)] * gr;
            }
            self.g[c] = s;
        }
        let n = &ws.null;
        for c in 0..nmob {
            let mut s = 0.0;
            for r in 0..nmob {
                s += n[(r, c)] * self.g[r];
            }
            self.u0[c] = -s;
        }
        for r in 0..nmob {
            let mut s = 0.0;
            for c in 0..nmob {
                s += n[(r, c)] * self.u0[c];
            }
            self.c_red[r] = s;
        }
        let a = alpha(&u[..nmob], &self.c_red, &self.c_max[..nmob], self.alpha_max);
        let mut p_dot = 0.0;
        for c in 0..nmob {
            u[c] += a * self.c_red[c];
            p_dot += self.g[c] * u[c];
        }
        Tick {
            active,
            beta,
            alpha: a,
            scale,
            p_dot,
        }
    }
}

/// How far past its activation threshold an indicator is, in units of the hysteresis band
/// (≥ 0 past activation, in (−1, 0) between the thresholds): comparable across indicators of
/// different units. A constraint without thresholds (forced by `use`) counts as at its
/// threshold.
fn criticality(c: &Resolved, v: f64) -> f64 {
    let Some(a) = c.activate else {
        return 0.0;
    };
    let band = c
        .release
        .map_or(a.value.abs().max(1e-9), |r| (r.value - a.value).abs().max(1e-12));
    match a.cmp {
        Cmp::Lt | Cmp::Le => (a.value - v) / band,
        Cmp::Gt | Cmp::Ge => (v - a.value) / band,
    }
}

/// The velocity-adaptation rule: the rate at which a pre-planned trajectory's time advances,
/// from α_s and the `slow_down` threshold. Below the threshold the rate falls with α_s/A (down
/// to `MIN_TIME_SCALE`); it moves towards its target at most `TIME_SCALE_RATE` per second, so
/// the set-point's velocity changes smoothly.
pub fn time_scale(previous: f64, alpha: f64, threshold: f64, active: bool, dt: f64) -> f64 {
    let target = if active && alpha < threshold {
        (alpha / threshold).clamp(MIN_TIME_SCALE, 1.0)
    } else {
        1.0
    };
    let step = TIME_SCALE_RATE * dt;
    previous + (target - previous).clamp(-step, step)
}

/// The slowest a trajectory is slowed to (a fraction of its planned rate).
pub const MIN_TIME_SCALE: f64 = 0.05;
/// How fast the time scale may change, 1/s.
pub const TIME_SCALE_RATE: f64 = 2.0;
