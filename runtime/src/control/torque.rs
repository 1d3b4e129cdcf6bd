//! Torque control (docs/conventions.md §5, torque form): computed torque in the reduced coordinates with
//! the dynamically consistent inverse, c = c_op + α_s (I − E⋆E) c₀ with c the actuator torques,
//! E = B̄ᵀ⋆ and the redundancy term projected by the torque null-space projector.
//!
//! With Ā, C̄u, ḡ at (q, u), the extended task of docs/conventions.md §3, z = [ξ ; β_c], B̄ = [J̄ 0 ; 0 I]
//! (the steering rates ζ rows of their own), Λ = (B̄Ā⁻¹B̄ᵀ)⁻¹ and X = Ā⁻¹B̄ᵀ: u̇_op = X Λ
//! (z̈_d − B̄̇u) with ξ̈_d = ξ̈* + k_d(ξ̇* − ξ̇) + k_p(ξ* − ξ) and ζ̇_d = k_d(ζ_ref − ζ) (ζ_ref: the
//! steering law's rates), Γ̄_op = Ā u̇_op + C̄u + ḡ; the redundancy generalized force Γ̄₀ =
//! Ā u̇_ref (u̇_ref: velocity control's resolution of the task, its self-motion following the
//! kinematic redundancy velocity c_red, [`TorqueGains::null_rate`]) is projected by N_τ = I −
//! B̄ᵀΛXᵀ; the actuator torques meet Γ̄ = M̄Γ (M̄ = SᵀM): Γ = M̄⁻¹Γ̄ when square, the least
//! weighted ones Γ = W⁻¹M̄ᵀ(M̄W⁻¹M̄ᵀ)⁻¹Γ̄ when over-actuated (W⁻¹ = diag(w_k²), w_k an arm
//! joint's effort limit or the wheel motors' `wheel_effort`: each actuator's share in
//! proportion to its size). Allocation-free.
//!
//! In contact ([`TorqueContact`], a task that pushes), eq. 28's contact term: the position rows
//! act in the surface's tangent plane only (with an integral of the tangential error,
//! [`CONTACT_INTEGRAL_GAIN`], against the board's friction); along the outward normal n the tool is to move at
//! the force loop's velocity into the surface, v_n = −into (the loop on the measured force, as
//! under velocity control), tracked as k_n (v_n − nᵀξ̇); and the force set-point is the contact
//! force of eq. 28, Γ̄_op += B̄ᵀ f_c with f_c = −n f_d (the force the tool is to apply). The set-
//! point, not the measured force: fed forward, the board's reaction at the impact would be
//! cancelled instead of stopping the tool, and a tangential one (friction while the tool
//! sticks) would push back on itself.

use nalgebra::{DMatrix, Isometry3, Vector3};

use crate::{
    control::{
        limits::{alpha, scale_into_limits},
        setpoint::{Setpoint, op_error, op_rates},
    },
    dynamics::{DynWorkspace, Tree, actuators},
    linalg::{cholesky_in_place, cholesky_solve},
    model::{Wmm, YAW_RATE_ROW, kin::Workspace, orientation},
};

/// Gains of the torque controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueGains {
    /// Position feedback, 1/s².
    pub kp: f64,
    /// Velocity feedback, 1/s.
    pub kd: f64,
    /// The rate at which the self-motion (the kinematic null space's part N u of the inputs'
    /// velocity) follows velocity control's redundancy velocity c_red, 1/s (Γ̄₀ = Ā u̇_ref,
    /// u̇_ref = [J̄⋆ a_op + N ċ_red + k_n (c_red − N u) ; a_ζ], ċ_red fed forward). 16: k_n T =
    /// 0.32 at a 20 ms period. With ċ_red fed forward the tele-operation ends 0.5 mm from its
    /// velocity-controlled run at 10 ms; without it 11.8 mm at 16, 61 mm at 4.
    pub null_rate: f64,
}

impl Default for TorqueGains {
    fn default() -> Self {
        TorqueGains {
            kp: 36.0,
            kd: 12.0,
            null_rate: 16.0,
        }
    }
}

/// Hybrid force/velocity under torque control, for one tick: the surface's outward normal (the
/// operational position rows' frame), the velocity into the surface the force loop asks for
/// from the measured force (m/s, [`crate::control::kinematic::ForceLoop`]), the gain that
/// tracks it along the normal (1/s, [`contact_gain`]) and the force set-point (N).
///
/// `into: None` is a contact being released (the tick after a push ended, for
/// [`CONTACT_RELEASE_S`]): the position rows keep their whole feedback, and only the contact
/// term B̄ᵀf_c acts, with the force the run loop ramps down.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueContact {
    pub normal: [f64; 3],
    pub into: Option<f64>,
    pub gain: f64,
    pub force_n: f64,
    /// The measured force's part in the surface's tangent plane (the surface's friction on the
    /// tool, world, N), met by the contact term as well: f_c = −n F − f_t. Left to the
    /// position loop, its push through the light arm's inertia moved the self-motion (the
    /// 2R's forearm folded against the board along the slide).
    pub friction: [f64; 3],
    /// The operational period, s (the tangential error's integral).
    pub period_s: f64,
}

/// How long the contact term outlives a push under torque control, s: the force it applies
/// ramps from the push's set-point to zero over this time, and never beyond the force the
/// sensor measures. Cut at once, the board's reaction (the pressed force, on a light arm)
/// threw the tool off at 8.5 cm/s as the 6R's `retreat` began, 2.4 times the speed asked.
pub const CONTACT_RELEASE_S: f64 = 0.2;

/// The integral gain of the tangential position error in contact, 1/s³: the board's
/// friction (μ times the pressed force) would otherwise leave a steady error that the position
/// loop alone holds at F_t / (Λ k_p) (3.7 mm on the 2R slide). The shipped 2R contact
/// missions under torque control end within 0.5 mm with 5, 10 and 40 (at 20 push_slide's
/// integral overshoots the end of its slide); with 10 the two end soonest together.
pub const CONTACT_INTEGRAL_GAIN: f64 = 10.0;

/// The normal row's velocity gain in contact, 1/s: 50 (the simulator's velocity loops'
/// bandwidth: the tool's speed into the board is killed as fast as under velocity control),
/// but at most half the rate the operational period allows (k T ≤ 0.5: at 20 ms a gain of 50
/// makes the discrete loop ring).
pub fn contact_gain(period_s: f64) -> f64 {
    CONTACT_GAIN.min(0.5 / period_s)
}

/// See [`contact_gain`].
pub const CONTACT_GAIN: f64 = 50.0;

/// The rate of change of the kinematic redundancy velocity between two ticks, (c_k − c_k−1)/T,
/// into `out` ([`TorqueWorkspace::reference_rate`]): each value within k_n times its input's
/// velocity limit `c_max` (the acceleration the self-motion's feedback asks for at an error of
/// the whole limit), so that a jump of c_red (the first tick, a new task's null space) is met
/// by the feedback at k_n, not by one period's impulse.
pub fn reference_rate(
    now: &[f64],
    last: &[f64],
    period_s: f64,
    c_max: &[f64],
    null_rate: f64,
    out: &mut [f64],
) {
    for (((o, &c), &l), &v) in out.iter_mut().zip(now).zip(last).zip(c_max) {
        let bound = null_rate * v;
        *o = ((c - l) / period_s).clamp(-bound, bound);
    }
}

/// Why a robot cannot be torque-controlled by this controller.
#[derive(Debug, Clone, PartialEq)]
pub enum NotTorqueControllable {
    /// Fewer actuators than inputs: `actuators` for `ndof`.
    Actuation { actuators: usize, ndof: usize },
}

impl std::fmt::Display for NotTorqueControllable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NotTorqueControllable::Actuation { actuators, ndof } => write!(
                f,
                "torque control of a robot with {actuators} actuators for {ndof} control inputs"
            ),
        }
    }
}

/// Why no torque command could be computed this tick: the robot must be stopped, not sent zero
/// torques (an arm left without torque sags under gravity).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TorqueFault {
    /// Ā is not positive definite, or not finite: the dynamically consistent inverse is not
    /// defined (a link without mass or inertia, a model gone non-finite).
    SingularInertia,
    /// M̄ = SᵀM is singular: the actuators do not reach every input at this configuration.
    SingularActuation,
}

impl std::fmt::Display for TorqueFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            TorqueFault::SingularInertia => {
                "computed torque: the reduced inertia matrix is not positive definite or not finite"
            }
            TorqueFault::SingularActuation => {
                "computed torque: the actuation matrix is singular at this configuration"
            }
        })
    }
}

impl std::error::Error for TorqueFault {}

/// What one torque command did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueTick {
    pub alpha: f64,
    /// The factor the operational torques were scaled by to fit the effort limits (1: none).
    pub scale: f64,
}

/// Buffers of the torque controller, sized once.
#[derive(Debug, Clone)]
pub struct TorqueWorkspace {
    tree: Tree,
    pub dynamics: DynWorkspace,
    map: ActuatorMap,
    /// Effort limits per actuator.
    pub effort: Vec<f64>,
    /// The tree node carrying the tool, and the tool point in its frame.
    tool_node: usize,
    tool_point: Vector3<f64>,
    l: DMatrix<f64>,
    x: DMatrix<f64>,
    lam: DMatrix<f64>,
    gbar: Vec<f64>,
    /// The task's accelerations (operational rows, then steering rows).
    acc: Vec<f64>,
    /// In contact, the integral of the tangential position error (world, m·s).
    tangential: [f64; 3],
    /// The steering rates ζ the steerable wheels are to turn at (δ_st values; the run loop's
    /// steering law), followed at the velocity gain through the inputs' null directions of
    /// the task.
    pub zeta_ref: Vec<f64>,
    /// The rate of change of the kinematic redundancy velocity c_red (n_mob values, 1/s²:
    /// the run loop's difference of two ticks, [`reference_rate`]), fed forward through the
    /// kinematic null space: the self-motion follows c_red without the lag 1/k_n.
    pub reference_rate: Vec<f64>,
    /// N ċ_red.
    rate_null: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    udot: Vec<f64>,
    g_op: Vec<f64>,
    g_red: Vec<f64>,
    /// u̇_ref = [J̄⋆ a_op + N ċ_red + k_n (c_red − N u) ; a_ζ], the inputs' accelerations
    /// velocity control's redundancy resolution asks for.
    self_motion: Vec<f64>,
    pub c_op: Vec<f64>,
    pub c_red: Vec<f64>,
}

/// From the reduced generalized forces to the actuators' torques: Γ̄ = M̄Γ, M̄ = SᵀM (ndof ×
/// n_act), the actuated coordinates' rows of S.
#[derive(Debug, Clone)]
struct ActuatorMap {
    /// The actuated coordinates of q.
    actuated: Vec<usize>,
    /// Each actuator's weight w_k² (the diagonal of W⁻¹).
    weight: Vec<f64>,
    /// M̄, LU-factored in place when square (with its pivots); over-actuated, M̄W⁻¹M̄ᵀ and
    /// its Cholesky factor.
    mbar: DMatrix<f64>,
    perm: Vec<usize>,
    mwm: DMatrix<f64>,
    tmp: Vec<f64>,
}

impl ActuatorMap {
    /// M̄ at the configuration of `ws`, factored for [`ActuatorMap::torques`]; false if the
    /// actuators do not reach every input.
    fn factor(&mut self, ws: &Workspace) -> bool {
        let ndof = self.mbar.nrows();
        for (k, &coord) in self.actuated.iter().enumerate() {
            for c in 0..ndof {
                self.mbar[(c, k)] = ws.s[(coord, c)];
            }
        }
        if self.actuated.len() == ndof {
            return lu_in_place(&mut self.mbar, &mut self.perm);
        }
        for i in 0..ndof {
            for j in 0..ndof {
                self.mwm[(i, j)] = (0..self.actuated.len())
                    .map(|k| self.mbar[(i, k)] * self.weight[k] * self.mbar[(j, k)])
                    .sum();
            }
        }
        cholesky_in_place(&mut self.mwm)
    }

    /// The torques Γ with M̄Γ = `gbar` (ndof values, overwritten) into `out` (n_act values):
    /// M̄⁻¹Γ̄ when square; over-actuated, the least weighted ones, Γ = W⁻¹M̄ᵀ(M̄W⁻¹M̄ᵀ)⁻¹Γ̄
    /// (each actuator's share in proportion to its size squared).
    fn torques(&mut self, gbar: &mut [f64], out: &mut [f64]) {
        let ndof = self.mbar.nrows();
        if self.actuated.len() == ndof {
            lu_solve(&self.mbar, &self.perm, gbar, &mut self.tmp);
            out.copy_from_slice(gbar);
            return;
        }
        cholesky_solve(&self.mwm, gbar);
        for (k, o) in out.iter_mut().enumerate() {
            *o = self.weight[k] * (0..ndof).map(|c| self.mbar[(c, k)] * gbar[c]).sum::<f64>();
        }
    }

    /// M̄Γ's row `c`: the generalized force on input c of the torques `gamma`.
    fn generalized(&self, ws: &Workspace, gamma: &[f64], c: usize) -> f64 {
        self.actuated
            .iter()
            .zip(gamma)
            .map(|(&coord, g)| ws.s[(coord, c)] * g)
            .sum()
    }
}

/// J̄ᵀf's row `c`: the generalized force on input c of the force `f` (world) on the tool (zero
/// on the steering rates, which J̄ does not move).
fn jbar_t_force(ws: &Workspace, f: &[f64; 3], c: usize) -> f64 {
    if c >= ws.jbar.ncols() {
        return 0.0;
    }
    (0..ws.op.lengths()).map(|i| ws.jbar[(i, c)] * f[i]).sum()
}

impl TorqueWorkspace {
    /// The payload the tool carries from now on, in the model the torques are computed with.
    pub fn set_payload(&mut self, model: &Wmm, payload: Option<&crate::model::Body>) {
        self.tree.set_payload(model, payload);
        self.dynamics.set_bodies(&self.tree);
    }

    /// For `model` with m operational coordinates.
    pub fn new(model: &Wmm, m: usize) -> Result<Self, NotTorqueControllable> {
        let acts = actuators(model);
        let ndof = model.ndof();
        if acts.len() < ndof {
            return Err(NotTorqueControllable::Actuation {
                actuators: acts.len(),
                ndof,
            });
        }
        // An arm joint's torque is bounded by its effort limit; the wheel and steering motors'
        // are not bounded here. Over-actuated, the torques are shared in proportion to each
        // actuator's size: that effort limit, or the motors' `wheel_effort`.
        let (effort, size): (Vec<f64>, Vec<f64>) = acts
            .iter()
            .map(|a| {
                if a.coord < model.n_arm() {
                    let e = model.arm_limits(a.coord).effort;
                    (e, e)
                } else {
                    (f64::INFINITY, model.actuation.wheel_effort)
                }
            })
            .unzip();
        let n_act = acts.len();
        let tree = Tree::whole(model);
        let dynamics = DynWorkspace::new(model, &tree);
        let (tool_node, tool_point) = match model.n_arm() {
            0 => (
                tree.index_of(model.heading_index()),
                (model.arm.mount * model.arm.tool).translation.vector,
            ),
            _ => (tree.len() - 1, model.arm.tool.translation.vector),
        };
        Ok(TorqueWorkspace {
            tool_node,
            tool_point,
            dynamics,
            tree,
            map: ActuatorMap {
                actuated: acts.iter().map(|a| a.coord).collect(),
                weight: size.iter().map(|w| w * w).collect(),
                mbar: DMatrix::zeros(ndof, n_act),
                perm: vec![0; ndof],
                mwm: DMatrix::zeros(ndof, ndof),
                tmp: vec![0.0; ndof],
            },
            effort,
            l: DMatrix::zeros(ndof, ndof),
            x: DMatrix::zeros(ndof, m + model.delta_st()),
            lam: DMatrix::zeros(m + model.delta_st(), m + model.delta_st()),
            gbar: vec![0.0; ndof],
            zeta_ref: vec![0.0; model.delta_st()],
            reference_rate: vec![0.0; model.n_arm() + model.delta_mob()],
            rate_null: vec![0.0; model.n_arm() + model.delta_mob()],
            y: vec![0.0; m + model.delta_st()],
            z: vec![0.0; m + model.delta_st()],
            acc: vec![0.0; m + model.delta_st()],
            tangential: [0.0; 3],
            udot: vec![0.0; ndof],
            g_op: vec![0.0; ndof],
            g_red: vec![0.0; ndof],
            self_motion: vec![0.0; ndof],
            c_op: vec![0.0; n_act],
            c_red: vec![0.0; n_act],
        })
    }

    /// The number of actuators (the length of the torque vector).
    pub fn n_actuators(&self) -> usize {
        self.map.actuated.len()
    }

    /// The actuator torques into `gamma` for the set-point, at (q, u) with the tool frame at
    /// `tool`; `reference` is the kinematic redundancy velocity c_red = −N Nᵀ Sᵀ∇P on the inputs
    /// ([`crate::control::reactive::Core::redundancy_velocity`], the gain included; zeros
    /// without a constraint), which the self-motion N u (N the kinematic null projector of
    /// `ws`, with the mission's weighting) follows at the rate `k_n`: the motion is shared
    /// between the arm and the platform as velocity control shares it, and the same
    /// potentials with the same gains move the robot as fast under torque control as under
    /// velocity control, whatever its inertia.
    /// `ws` is the kinematic workspace evaluated at q (identity weighting: only J̄, S, frames
    /// are used).
    /// A configuration where the inertia or the actuation matrix cannot be inverted gives a
    /// [`TorqueFault`] (and zero torques in `gamma`): the run loop stops the robot. `contact`:
    /// the task pushes (the module's hybrid form).
    #[allow(clippy::too_many_arguments)] // the controller's inputs, each named
    pub fn command(
        &mut self,
        model: &Wmm,
        ws: &Workspace,
        q: &[f64],
        u: &[f64],
        setpoint: &Setpoint,
        tool: &Isometry3<f64>,
        gains: &TorqueGains,
        reference: &[f64],
        alpha_max: f64,
        contact: Option<&TorqueContact>,
        gamma: &mut [f64],
    ) -> Result<TorqueTick, TorqueFault> {
        let ndof = model.ndof();
        let m_op = ws.jbar.nrows();
        // The extended task of docs/conventions.md §3, z = [ξ ; β_c]: B̄ = [J̄ 0 ; 0 I], J̄ on the arm and
        // mobility inputs (nb of them), the steering rates ζ their own rows after the m_op
        // operational ones (m in all).
        let b = &ws.jbar;
        let nb = b.ncols();
        let m = m_op + (ndof - nb);
        self.dynamics.reduced(model, &self.tree, q, u);
        // J̄̇u: the tool point's acceleration at u̇ = 0, from the RNEA pass just made.
        let jdot_u =
            self.dynamics
                .point_bias_acceleration(&self.tree, self.tool_node, &self.tool_point);
        let (omega, omega_dot) = self.dynamics.body_bias_rotation(&self.tree, self.tool_node);
        let (e, rate) = (
            op_error(ws.op, setpoint, tool),
            op_rates(ws.op, &setpoint.v),
        );
        let accel = op_rates(ws.op, &setpoint.a);
        // Each row's feedback ξ̈* + k_d(ξ̇* − ξ̇) + k_p e, and the tool's rates ξ̇.
        let (acc, mut fb, mut vel) = (&mut self.acc, [0.0; 6], [0.0; 6]);
        for (i, &row) in ws.op.rows().iter().enumerate() {
            let v: f64 = (0..nb).map(|c| b[(i, c)] * u[c]).sum();
            vel[i] = v;
            fb[i] = accel[i] + gains.kd * (rate[i] - v) + gains.kp * e[i];
            let bias = match row {
                0..3 => jdot_u[row],
                YAW_RATE_ROW => {
                    // ψ̈ at u̇ = 0: d/dt (c(R) · ω) = c · ω̇ + ċ · ω, ẋ = ω × x.
                    let r = tool.rotation.to_rotation_matrix();
                    let r = r.matrix();
                    let c = orientation::yaw_rate_row(r);
                    let dc = orientation::yaw_rate_row_derivative(r, &omega.cross(&r.column(0)));
                    c.dot(&omega_dot) + dc.dot(&omega)
                }
                _ => omega_dot[row - 3],
            };
            acc[i] = fb[i] - bias;
        }
        // The steering rows: ζ̇ = k_d (ζ_ref − ζ) (Ṡ is zero on β_c: no bias).
        for (j, z) in self.zeta_ref.iter().enumerate() {
            acc[m_op + j] = gains.kd * (z - u[nb + j]);
        }
        // In contact: the position rows' feedback in the tangent plane, along n the force
        // loop's velocity (the bias, already in, stays whole).
        let k = ws.op.lengths();
        if let Some((c, into)) = contact.and_then(|c| c.into.map(|into| (c, into))) {
            let n = &c.normal;
            let (mut along, mut vn, mut en) = (0.0, 0.0, 0.0);
            for i in 0..k {
                along += fb[i] * n[i];
                vn += vel[i] * n[i];
                en += e[i] * n[i];
            }
            let a_n = c.gain * (-into - vn);
            for i in 0..k {
                // The tangential error's integral against the friction.
                self.tangential[i] += (e[i] - en * n[i]) * c.period_s;
                acc[i] += (a_n - along) * n[i] + CONTACT_INTEGRAL_GAIN * self.tangential[i];
            }
        } else {
            self.tangential = [0.0; 3];
        }
        // Cholesky of Ā, X = Ā⁻¹B̄ᵀ, Λ⁻¹ = B̄X and its Cholesky.
        self.l.copy_from(&self.dynamics.a_bar);
        if !cholesky_in_place(&mut self.l) {
            gamma.fill(0.0);
            return Err(TorqueFault::SingularInertia);
        }
        // B̄'s row i: J̄'s on the operational rows, the unit vector of input nb + j on the
        // steering row m_op + j.
        for i in 0..m {
            self.udot.fill(0.0);
            if i < m_op {
                for c in 0..nb {
                    self.udot[c] = b[(i, c)];
                }
            } else {
                self.udot[nb + i - m_op] = 1.0;
            }
            cholesky_solve(&self.l, &mut self.udot);
            for c in 0..ndof {
                self.x[(c, i)] = self.udot[c];
            }
        }
        for i in 0..m {
            for k in 0..m {
                self.lam[(i, k)] = if i < m_op {
                    (0..nb).map(|c| b[(i, c)] * self.x[(c, k)]).sum()
                } else {
                    self.x[(nb + i - m_op, k)]
                };
            }
        }
        let lam_ok = cholesky_in_place(&mut self.lam);
        // u̇_op = X Λ a.
        self.y[..m].copy_from_slice(&self.acc[..m]);
        if lam_ok {
            cholesky_solve(&self.lam, &mut self.y);
        } else {
            self.y.fill(0.0);
        }
        for c in 0..ndof {
            self.udot[c] = (0..m).map(|i| self.x[(c, i)] * self.y[i]).sum();
        }
        // Γ̄_op = Ā u̇_op + C̄u + ḡ; Γ̄₀ = Ā u̇_ref, u̇_ref = [J̄⋆ a_op + N ċ_red + k_n (c_red −
        // N u) ; a_ζ] with J̄⋆ and N of `ws` (the mission's weighting). B̄ u̇_ref = a, so
        // through N_τ the inputs' accelerations become u̇_ref at α = 1: velocity control's
        // resolution of the task, its self-motion following c_red (its rate fed forward:
        // without, it lags by 1/k_n); at α = 0 the dynamically consistent X Λ a.
        ws.null_times(&u[..nb], &mut self.self_motion);
        ws.null_times(&self.reference_rate, &mut self.rate_null);
        for (c, d) in self.self_motion.iter_mut().enumerate() {
            *d = if c < nb {
                let op: f64 = (0..m_op).map(|i| ws.pinv[(c, i)] * self.acc[i]).sum();
                op + self.rate_null[c]
                    + gains.null_rate * (reference.get(c).copied().unwrap_or(0.0) - *d)
            } else {
                self.acc[m_op + c - nb]
            };
        }
        let a = &self.dynamics.a_bar;
        for r in 0..ndof {
            let (mut au, mut aud) = (0.0, 0.0);
            for c in 0..ndof {
                aud += a[(r, c)] * self.udot[c];
                au += a[(r, c)] * self.self_motion[c];
            }
            self.g_op[r] = aud + self.dynamics.c_bar_u[r] + self.dynamics.g_bar[r];
            if let Some(c) = contact {
                // B̄ᵀ f_c, f_c = −n F − f_t.
                self.g_op[r] -=
                    jbar_t_force(ws, &c.normal, r) * c.force_n + jbar_t_force(ws, &c.friction, r);
            }
            self.g_red[r] = au;
        }
        // N_τ Γ̄₀ = Γ̄₀ − B̄ᵀ Λ Xᵀ Γ̄₀.
        for i in 0..m {
            self.z[i] = (0..ndof).map(|c| self.x[(c, i)] * self.g_red[c]).sum();
        }
        if lam_ok {
            cholesky_solve(&self.lam, &mut self.z);
            for c in 0..nb {
                self.g_red[c] -= (0..m_op).map(|i| b[(i, c)] * self.z[i]).sum::<f64>();
            }
            for j in 0..m - m_op {
                self.g_red[nb + j] -= self.z[m_op + j];
            }
        }
        // Γ from Γ̄ = M̄Γ, M̄ = SᵀM.
        if !self.map.factor(ws) {
            gamma.fill(0.0);
            return Err(TorqueFault::SingularActuation);
        }
        self.map.torques(&mut self.g_op, &mut self.c_op);
        self.map.torques(&mut self.g_red, &mut self.c_red);
        let scale = scale_into_limits(&mut self.c_op, &self.effort);
        let al = self.rescale(alpha_max, gamma);
        Ok(TorqueTick { alpha: al, scale })
    }
}

impl TorqueWorkspace {
    /// The input accelerations the last [`TorqueWorkspace::command`]'s redundancy torque gives
    /// at α = 1, u̇_red = Ā⁻¹M̄Γ_red, into `udot` (Armijo's rule under torque control,
    /// [`crate::control::reactive::Core::armijo_under_torque`]).
    pub fn redundancy_acceleration(&self, ws: &Workspace, udot: &mut [f64]) {
        for (c, a) in udot.iter_mut().enumerate() {
            *a = self.map.generalized(ws, &self.c_red, c);
        }
        cholesky_solve(&self.l, udot);
    }

    /// The last [`TorqueWorkspace::command`]'s torques again, into `gamma`, with the
    /// redundancy scale bounded by `alpha_max` (lower than the command's): its α.
    pub fn rescale(&self, alpha_max: f64, gamma: &mut [f64]) -> f64 {
        let al = alpha(&self.c_op, &self.c_red, &self.effort, alpha_max);
        for ((g, &op), &red) in gamma.iter_mut().zip(&self.c_op).zip(&self.c_red) {
            *g = op + al * red;
        }
        al
    }

    /// The input accelerations u̇ = Ā⁻¹(M̄Γ + J̄ᵀf − C̄u − ḡ) that the torques `gamma` give at
    /// the state of the last [`TorqueWorkspace::command`], `force` the contact force on the
    /// tool (world, N: what the sensor measures; zero without one), into `udot`.
    pub fn accelerations(&self, ws: &Workspace, gamma: &[f64], force: &[f64; 3], udot: &mut [f64]) {
        for (c, a) in udot.iter_mut().enumerate() {
            *a = self.map.generalized(ws, gamma, c) + jbar_t_force(ws, force, c)
                - self.dynamics.c_bar_u[c]
                - self.dynamics.g_bar[c];
        }
        cholesky_solve(&self.l, udot);
    }

    /// The torques into `gamma` that give the input accelerations `udot` at the state of the
    /// last [`TorqueWorkspace::command`] with the contact force `force` on the tool: Γ =
    /// M̄⁻¹(Ā u̇ + C̄u + ḡ − J̄ᵀf), each within its effort limit.
    pub fn torques_for(
        &mut self,
        ws: &Workspace,
        udot: &[f64],
        force: &[f64; 3],
        gamma: &mut [f64],
    ) {
        let a = &self.dynamics.a_bar;
        for (r, g) in self.gbar.iter_mut().enumerate() {
            *g = (0..udot.len()).map(|c| a[(r, c)] * udot[c]).sum::<f64>()
                + self.dynamics.c_bar_u[r]
                + self.dynamics.g_bar[r]
                - jbar_t_force(ws, force, r);
        }
        self.map.torques(&mut self.gbar, gamma);
        for (g, &e) in gamma.iter_mut().zip(&self.effort) {
            *g = g.clamp(-e, e);
        }
    }
}

/// LU with partial pivoting in place (P A = L U, unit L below the diagonal); false if
/// singular.
fn lu_in_place(a: &mut DMatrix<f64>, perm: &mut [usize]) -> bool {
    let n = a.nrows();
    for (i, p) in perm.iter_mut().enumerate() {
        *p = i;
    }
    let scale = a.amax().max(1e-300);
    for k in 0..n {
        let (mut piv, mut best) = (k, a[(k, k)].abs());
        for i in k + 1..n {
            if a[(i, k)].abs() > best {
                piv = i;
                best = a[(i, k)].abs();
            }
        }
        if best <= 1e-12 * scale {
            return false;
        }
        if piv != k {
            a.swap_rows(piv, k);
            perm.swap(piv, k);
        }
        for i in k + 1..n {
            let f = a[(i, k)] / a[(k, k)];
            a[(i, k)] = f;
            for j in k + 1..n {
                a[(i, j)] -= f * a[(k, j)];
            }
        }
    }
    true
}

/// Solves A x = b in place (b → x) from [`lu_in_place`]; `tmp` has n values.
fn lu_solve(lu: &DMatrix<f64>, perm: &[usize], b: &mut [f64], tmp: &mut [f64]) {
    let n = lu.nrows();
    for i in 0..n {
        tmp[i] = b[perm[i]];
    }
    for i in 0..n {
        let mut s = tmp[i];
        for k in 0..i {
            s -= lu[(i, k)] * tmp[k];
        }
        tmp[i] = s;
    }
    for i in (0..n).rev() {
        let mut s = tmp[i];
        for k in i + 1..n {
            s -= lu[(i, k)] * tmp[k];
        }
        tmp[i] = s / lu[(i, i)];
    }
    b.copy_from_slice(&tmp[..n]);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::kin::Workspace;

    /// Uniform in [−0.5, 0.5) (an LCG: the same cases on every run).
    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }

    /// A random state near home — the arm's joints within `dq` of it, the inputs within `du`
    /// — `ws` evaluated there, and a set-point within `dp` of the tool on its first `k`
    /// coordinates, moving and accelerating within `dv`.
    fn random_state(
        model: &Wmm,
        ws: &mut Workspace,
        seed: &mut u64,
        k: usize,
        [dq, du, dp, dv]: [f64; 4],
    ) -> (Vec<f64>, Vec<f64>, Isometry3<f64>, Setpoint) {
        let mut q = model.home.clone();
        for x in q.iter_mut().take(model.n_arm()) {
            *x += dq * lcg(seed);
        }
        let u: Vec<f64> = (0..model.ndof()).map(|_| du * lcg(seed)).collect();
        ws.evaluate(model, &q);
        let tool = ws.tool();
        let mut sp = Setpoint::at_rest(&tool);
        for i in 0..k {
            sp.p[i] += dp * lcg(seed);
            sp.v[i] = dv * lcg(seed);
            sp.a[i] = dv * lcg(seed);
        }
        (q, u, tool, sp)
    }

    #[test]
    fn on_every_example_robot_the_torques_realise_the_extended_tasks_accelerations() {
        // Steered (the steering rates a row of the task, z = [ξ ; β_c]), over-actuated (the
        // torques shared by the weighted inverse) and the rest: the torques give the
        // operational rows ξ̈ = ξ̈* + k_d(ξ̇* − ξ̇) + k_p e, the steering rows
        // ζ̇ = k_d(ζ_ref − ζ) and the self-motion N u̇ = N ċ_red + k_n (c_red − N u) through
        // eq. 27, M̄Γ equal to the Γ̄ asked for, to 1e-9.
        use crate::model::kin::{Weighting, Workspace};
        use wmm_lang::ir::Operational;
        let (mut steered, mut over) = (0, 0);
        let mut seed = 11u64;
        for (path, model) in crate::files::robot::example_robots() {
            let mut ws =
                Workspace::new(&model, Operational::Planar, Weighting::Identity).expect("ws");
            let mut tw = TorqueWorkspace::new(&model, 2).expect("torque");
            let (ndof, nb) = (model.ndof(), ws.jbar.ncols());
            steered += usize::from(nb < ndof);
            over += usize::from(tw.n_actuators() > ndof);
            let gains = TorqueGains::default();
            for _ in 0..5 {
                let (q, u, tool, sp) =
                    random_state(&model, &mut ws, &mut seed, 2, [0.2, 0.05, 0.002, 0.02]);
                for z in tw.zeta_ref.iter_mut() {
                    *z = 0.2 * lcg(&mut seed);
                }
                // A redundancy velocity in the kinematic null space, c = N r.
                let r: Vec<f64> = (0..nb).map(|_| 0.2 * lcg(&mut seed)).collect();
                let mut reference = vec![0.0; nb];
                ws.null_times(&r, &mut reference);
                // Its rate, fed forward (any vector: the controller projects it).
                for d in tw.reference_rate.iter_mut() {
                    *d = 0.5 * lcg(&mut seed);
                }
                let mut fed = vec![0.0; nb];
                ws.null_times(&tw.reference_rate, &mut fed);
                let mut gamma = vec![0.0; tw.n_actuators()];
                let tick = tw
                    .command(
                        &model, &ws, &q, &u, &sp, &tool, &gains, &reference, 1.0, None, &mut gamma,
                    )
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                assert_eq!(tick.scale, 1.0, "{}: within the efforts", path.display());
                assert_eq!(tick.alpha, 1.0, "{}: the whole redundancy", path.display());
                // M̄Γ against the Γ̄ asked for (eq. 27 with the accelerations it gives).
                let mut udot = vec![0.0; ndof];
                tw.accelerations(&ws, &gamma, &[0.0; 3], &mut udot);
                let bias =
                    tw.dynamics
                        .point_bias_acceleration(&tw.tree, tw.tool_node, &tw.tool_point);
                let (e, rate) = (op_error(ws.op, &sp, &tool), op_rates(ws.op, &sp.v));
                for i in 0..2 {
                    let v: f64 = (0..nb).map(|c| ws.jbar[(i, c)] * u[c]).sum();
                    let got: f64 =
                        (0..nb).map(|c| ws.jbar[(i, c)] * udot[c]).sum::<f64>() + bias[i];
                    let want = sp.a[i] + gains.kd * (rate[i] - v) + gains.kp * e[i];
                    assert!(
                        (got - want).abs() < 1e-9,
                        "{}: row {i}: {got} vs {want}",
                        path.display()
                    );
                }
                // The self-motion: N u̇ = N ċ + k_n (c − N u), velocity control's null space
                // followed at the rate k_n, its rate fed forward.
                let (mut nu, mut nudot) = (vec![0.0; nb], vec![0.0; nb]);
                ws.null_times(&u[..nb], &mut nu);
                ws.null_times(&udot[..nb], &mut nudot);
                for c in 0..nb {
                    let want = fed[c] + gains.null_rate * (reference[c] - nu[c]);
                    assert!(
                        (nudot[c] - want).abs() < 1e-9,
                        "{}: self-motion {c}: {} vs {want}",
                        path.display(),
                        nudot[c]
                    );
                }
                for (j, z) in tw.zeta_ref.iter().enumerate() {
                    let want = gains.kd * (z - u[nb + j]);
                    assert!(
                        (udot[nb + j] - want).abs() < 1e-9,
                        "{}: steering {j}: {} vs {want}",
                        path.display(),
                        udot[nb + j]
                    );
                }
                // Over-actuated: of the torques that give the same M̄Γ, the least weighted
                // (Σ Γ_k²/w_k²), so that Γ_k/w_k² is in the range of M̄ᵀ.
                if tw.n_actuators() > ndof {
                    let mut mbar = DMatrix::zeros(ndof, tw.n_actuators());
                    for (k, &coord) in tw.map.actuated.iter().enumerate() {
                        for c in 0..ndof {
                            mbar[(c, k)] = ws.s[(coord, c)];
                        }
                    }
                    // Γ/w² in M̄ᵀ's range: its least-squares fit M̄ᵀy leaves nothing.
                    let scaled = nalgebra::DVector::from_iterator(
                        tw.n_actuators(),
                        gamma.iter().zip(&tw.map.weight).map(|(g, w)| g / w),
                    );
                    let y = (&mbar * mbar.transpose())
                        .cholesky()
                        .expect("M̄ full rank")
                        .solve(&(&mbar * &scaled));
                    let residual = (mbar.transpose() * y - &scaled).amax();
                    assert!(
                        residual < 1e-9 * scaled.amax().max(1e-12),
                        "{}: {residual}",
                        path.display()
                    );
                }
            }
        }
        assert!(
            steered >= 3 && over >= 3,
            "{steered} steered, {over} over-actuated"
        );
    }

    #[test]
    fn in_contact_the_normal_row_follows_the_force_loops_velocity_and_the_tangent_its_feedback() {
        // The 6R robot in `position`, moving, pressed by a board along n with exactly the
        // force set-point and rubbing it with a measured friction of 2 N in its plane: the
        // torques' accelerations (the board's push and friction included) give the
        // tool, along n, k_n (v_n − nᵀξ̇) with v_n = −into, and in the tangent plane the
        // position rows' feedback projected plus the tangential error's integral (carried
        // from tick to tick), to 1e-9.
        use crate::model::kin::{Weighting, Workspace};
        use wmm_lang::ir::Operational;
        let path = format!(
            "{}/../examples/robots/unicycle_castor_6r.ron",
            env!("CARGO_MANIFEST_DIR")
        );
        let model = crate::files::robot::load(&std::fs::read_to_string(path).expect("file"))
            .expect("valid");
        let mut ws =
            Workspace::new(&model, Operational::Position, Weighting::Identity).expect("ws");
        let mut tw = TorqueWorkspace::new(&model, 3).expect("torque");
        let gains = TorqueGains::default();
        let n = Vector3::new(-0.8, 0.0, 0.6).normalize();
        let mut seed = 3u64;
        for _ in 0..10 {
            let (q, u, tool, sp) =
                random_state(&model, &mut ws, &mut seed, 3, [0.6, 0.2, 0.01, 0.1]);
            let contact = TorqueContact {
                normal: [n.x, n.y, n.z],
                into: Some(0.02),
                gain: contact_gain(0.01),
                force_n: 10.0,
                friction: [0.0, 2.0, 0.0],
                period_s: 0.01,
            };
            let grad = vec![0.0; model.ndof()];
            let mut gamma = vec![0.0; model.ndof()];
            // The tangential integral from the previous state's tick, carried on.
            let before = Vector3::from(tw.tangential);
            let tick = tw
                .command(
                    &model,
                    &ws,
                    &q,
                    &u,
                    &sp,
                    &tool,
                    &gains,
                    &grad,
                    1.0,
                    Some(&contact),
                    &mut gamma,
                )
                .expect("regular");
            assert_eq!(tick.scale, 1.0, "within the efforts");
            // u̇ with the board pushing n · 10 N and the friction on the tool: Ā u̇ = M̄Γ + J̄ᵀf
            // − C̄u − ḡ.
            let mut udot = vec![0.0; model.ndof()];
            tw.accelerations(&ws, &gamma, &[0.0; 3], &mut udot);
            let f = n * 10.0 + Vector3::from(contact.friction);
            let mut push: Vec<f64> = (0..model.ndof())
                .map(|c| (0..3).map(|i| ws.jbar[(i, c)] * f[i]).sum())
                .collect();
            cholesky_solve(&tw.l, &mut push);
            let bias = tw
                .dynamics
                .point_bias_acceleration(&tw.tree, tw.tool_node, &tw.tool_point);
            let (e, rate) = (op_error(ws.op, &sp, &tool), op_rates(ws.op, &sp.v));
            let mut got = Vector3::zeros();
            let (mut want, mut v) = (Vector3::zeros(), Vector3::zeros());
            for i in 0..3 {
                got[i] = (0..model.ndof())
                    .map(|c| ws.jbar[(i, c)] * (udot[c] + push[c]))
                    .sum::<f64>()
                    + bias[i];
                v[i] = (0..model.ndof()).map(|c| ws.jbar[(i, c)] * u[c]).sum();
                want[i] = sp.a[i] + gains.kd * (rate[i] - v[i]) + gains.kp * e[i];
            }
            // The integral: what it held plus this tick's tangential error over the period.
            let err = Vector3::new(e[0], e[1], e[2]);
            let integral = before + (err - n * err.dot(&n)) * contact.period_s;
            assert!((Vector3::from(tw.tangential) - integral).norm() < 1e-15);
            let want = want - n * want.dot(&n)
                + n * contact.gain * (-0.02 - v.dot(&n))
                + integral * CONTACT_INTEGRAL_GAIN;
            assert!((got - want).norm() < 1e-9, "{got} vs {want}");
        }
    }

    #[test]
    fn the_reference_rate_is_the_difference_of_two_ticks_within_k_n_times_each_limit() {
        // (c_k − c_k−1)/T where that is within k_n c_max; a jump (the first tick, a new
        // task's null space) is cut to k_n c_max with its sign.
        let (now, last, c_max) = ([0.11, -0.5, 0.3], [0.1, 0.5, 0.3], [1.0, 2.0, 0.5]);
        let mut out = [f64::NAN; 3];
        reference_rate(&now, &last, 0.01, &c_max, 16.0, &mut out);
        assert!((out[0] - 1.0).abs() < 1e-12, "{out:?}");
        assert_eq!(out[1], -32.0);
        assert_eq!(out[2], 0.0);
        reference_rate(&last, &now, 0.02, &c_max, 4.0, &mut out);
        assert!((out[0] + 0.5).abs() < 1e-12, "{out:?}");
        assert_eq!(out[1], 8.0);
    }

    #[test]
    fn in_place_factorisations_solve() {
        let a = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0]);
        let b = [1.0, -2.0, 0.5];
        let want = a
            .clone()
            .lu()
            .solve(&nalgebra::DVector::from_column_slice(&b))
            .expect("x");
        let mut l = a.clone();
        assert!(cholesky_in_place(&mut l));
        let mut x = b;
        cholesky_solve(&l, &mut x);
        assert!((nalgebra::DVector::from_column_slice(&x) - &want).norm() < 1e-14);
        // An unsymmetric matrix needing a pivot.
        let m = DMatrix::from_row_slice(3, 3, &[0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0]);
        let want = m
            .clone()
            .lu()
            .solve(&nalgebra::DVector::from_column_slice(&b))
            .expect("x");
        let mut lu = m.clone();
        let mut perm = vec![0; 3];
        assert!(lu_in_place(&mut lu, &mut perm));
        let (mut x, mut tmp) = (b, [0.0; 3]);
        lu_solve(&lu, &perm, &mut x, &mut tmp);
        assert!((nalgebra::DVector::from_column_slice(&x) - &want).norm() < 1e-14);
    }
}
