//! The dynamic simulator: the robot's reduced dynamics (paper eq. 27) with q̇ = S(q)u
//! (constraint-consistent by construction), integrated by RK4 — in contact by its exponential
//! form, exact for the contact's stiff damping ([`stiff`]) — with the end-effector's contact on
//! the scene's boards and the sensors a robot has. Velocity commands go through a low-level
//! velocity loop per actuated axis at the actuator period; torque commands are applied as they
//! are. Deterministic for a given seed; allocation-free per step.
//!
//! Contact: a board pushes the tool point back along its normal with
//! f_n = max(0, k p + c ṗ) (penetration p, within the board's extent), c from the board's
//! damping, or when it gives none from its restitution e and the effective mass along the
//! normal, m = 1/(nᵀR(q)n): c = 2ζ√(k m) with ζ such that this clamped spring-damper
//! rebounds with e ([`damping_ratio`]). Coulomb friction μ f_n opposes the tangential
//! velocity (regularised below [`SLIP_SPEED`]). The force enters as J̄ᵀf.
//!
//! Steps: [`SimConfig::step_s`] while the tool approaches a board, hits it or rebounds;
//! [`SimConfig::free_step_s`] away from the boards and settled on one ([`SETTLED_SPEED`]); near
//! a board never more than 1/ω of its spring on the tool's effective mass ([`STEP_PER_PERIOD`]).

use nalgebra::{DMatrix, Isometry3, Matrix3, Vector3};

use crate::{
    backend::{
        Backend, BackendError,
        stiff::{self, Stiff},
    },
    dynamics::{DynWorkspace, Tree, actuators, stability},
    files::scene::{Scene, ScriptedSignal, Surface, scripted_value},
    linalg::{cholesky_in_place, cholesky_solve},
    model::Wmm,
};

/// What the simulator is asked to do besides the robot and the scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimConfig {
    /// Integration step near a board and not settled on it, s: the tool within
    /// [`NEAR_CONTACT_M`] of a board, plus twice what it closes on it before the next choice of
    /// the step, and moving along its normal ([`SETTLED_SPEED`]): the approach, the impact and
    /// the rebounds.
    pub step_s: f64,
    /// Integration step away from the boards and settled on one, s (at most the actuator
    /// period: the torques are held between two loop updates, the dynamics smooth there). RK4
    /// at 5 ms leaves the 2R's tool within 3e-5 m of a 0.25 ms integration over
    /// missions/hello.wmm; pressing on a board, within 4e-5 (tests/tests/sim.rs).
    pub free_step_s: f64,
    /// Period of the low-level velocity loops, s.
    pub actuator_period_s: f64,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Standard deviation of the force sensor's noise on each axis, N.
    pub force_noise_n: f64,
    /// Cut-off of the force sensor's first-order filter, Hz (`None`: unfiltered).
    pub force_filter_hz: Option<f64>,
    /// The force sensor's sampling rate, Hz (`None`: every integration step).
    pub force_rate_hz: Option<f64>,
    /// Whether a collision stops the simulation ([`super::collision`]); off only for tests of
    /// the free dynamics.
    pub collisions: bool,
    /// Whether leaving the ground's validity stops the simulation, under gravity: the robot
    /// tipping over, checked at the end of each advance (each control period), or a wheel whose
    /// friction coefficient the robot file gives sliding, checked at each integration step
    /// ([`crate::dynamics::stability`]). Rolling without slipping holds until then. A
    /// zero-moment point out of the support polygon rocks the robot about the polygon's edge
    /// ([`stability::Rocking`]): a tip-over is the far wheels lifting by more than
    /// `lift_tolerance_m`, not one instant's ZMP outside (which an impact or a velocity step's
    /// transient also gives, rocking a real robot for milliseconds). Likewise a wheel past its
    /// friction cone slides ([`stability::Sliding`]), and a slip is a slide of more than
    /// `slide_tolerance_m`. On by default; off only for tests of the free dynamics.
    pub ground: bool,
    /// How far the far wheels may lift while the robot rocks before the simulation calls it a
    /// tip-over, m: a few millimetres, the unevenness of a workshop floor that the rolling model
    /// already ignores.
    pub lift_tolerance_m: f64,
    /// How far a wheel may slide past its friction cone, in one episode, before the simulator
    /// calls it a wheel slip, m ([`stability::Sliding`]).
    pub slide_tolerance_m: f64,
}

impl SimConfig {
    /// The defaults with the robot's force-sensor noise and filter (robot file `sensors`).
    pub fn for_robot(model: &Wmm) -> Self {
        SimConfig {
            force_noise_n: model.sensors.force_noise,
            force_filter_hz: model.sensors.force_filter_hz,
            force_rate_hz: model.sensors.force_rate_hz,
            ..SimConfig::default()
        }
    }

    /// [`SimConfig::for_robot`] with the mission's actuator period (`actuator period`), as
    /// `wmm run` simulates it.
    pub fn for_mission(model: &Wmm, mission: &wmm_lang::ir::Mission) -> Self {
        let base = SimConfig::for_robot(model);
        SimConfig {
            actuator_period_s: mission.actuator_period_s.unwrap_or(base.actuator_period_s),
            ..base
        }
    }
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            step_s: 1e-3,
            free_step_s: 5e-3,
            actuator_period_s: 5e-3,
            seed: 1,
            force_noise_n: 0.0,
            force_filter_hz: None,
            force_rate_hz: None,
            collisions: true,
            ground: true,
            lift_tolerance_m: 5e-3,
            slide_tolerance_m: 5e-3,
        }
    }
}

/// How the actuators are driven between two commands.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Drive {
    /// Velocity loops tracking the commanded inputs.
    Velocity,
    /// The commanded torques, held.
    Torque,
}

/// A small deterministic generator (xorshift64*) for the sensor noise.
#[derive(Debug, Clone)]
struct Noise(u64);

impl Noise {
    fn uniform(&mut self) -> f64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        ((x.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// A standard normal sample (Box–Muller).
    fn normal(&mut self) -> f64 {
        let (a, b) = (self.uniform(), self.uniform());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }
}

/// The simulated robot.
#[derive(Debug, Clone)]
pub struct Sim<'m> {
    model: &'m Wmm,
    pub config: SimConfig,
    tree: Tree,
    dynamics: DynWorkspace,
    /// State: configuration and input velocities.
    q: Vec<f64>,
    u: Vec<f64>,
    time: f64,
    drive: Drive,
    /// The commanded inputs (velocity drive) or torques (torque drive).
    command: Vec<f64>,
    /// The torques the actuators apply now.
    torque: Vec<f64>,
    /// The q coordinate of each actuator, its effort limit and velocity-loop gain.
    coord: Vec<usize>,
    effort: Vec<f64>,
    /// Each velocity loop's gain at its last update ([`Sim::loop_gains`]), N·m·s/rad or N·s/m.
    gain: Vec<f64>,
    /// The wheel and steering loops' locked-axis inertia at home.
    home_locked: Vec<f64>,
    /// Each velocity loop's integral of its error, rad.
    integral: Vec<f64>,
    surfaces: Vec<Surface>,
    /// Each board's damping ratio for its restitution ([`damping_ratio`]).
    zeta: Vec<f64>,
    /// The contact force on the tool (world) at the current state, its filtered measure, the
    /// largest true force over the last `advance` (peak-hold), the force at the start of the
    /// last integration step, and the time since the sensor's last sample.
    contact: Vector3<f64>,
    measured: Vector3<f64>,
    peak: Vector3<f64>,
    f_start: Vector3<f64>,
    since_sample: f64,
    sensor: bool,
    noise: Noise,
    /// Encoder quantum, rad (`None`: exact), the quantised readings of the last odometry
    /// update and the dead-reckoned platform pose.
    quantum: Option<f64>,
    last_read: Vec<f64>,
    odometry: [f64; 3],
    // Buffers of one step.
    k_q: [Vec<f64>; 4],
    k_u: [Vec<f64>; 4],
    q_t: Vec<f64>,
    u_t: Vec<f64>,
    /// The odometry's configuration halfway through a step.
    q_mid: Vec<f64>,
    s: DMatrix<f64>,
    sigma: DMatrix<f64>,
    frames: Vec<Isometry3<f64>>,
    j3: DMatrix<f64>,
    jbar3: DMatrix<f64>,
    l: DMatrix<f64>,
    rhs: Vec<f64>,
    work: Vec<f64>,
    /// K = −∂f/∂v of the last contact evaluation (the boards' damping and friction on the
    /// tool's velocity), the step's frozen stiff part built from it at the step's start
    /// ([`stiff`]), and the exponential RK4's first stage and L u.
    k_contact: Matrix3<f64>,
    stiff: Stiff,
    u_a: Vec<f64>,
    lu: Vec<f64>,
    checker: super::collision::Checker,
    /// The collision that stopped the simulation, if one did.
    collided: Option<super::collision::Collision>,
    /// The tip-over or slip that stopped it, if one did; and whether the robot has a support
    /// polygon (a tip-over margin) and a wheel with a friction coefficient (a slip margin).
    ground_fault: Option<String>,
    /// The robot rocking about an edge of its support polygon, if it is; the inputs' rates at
    /// the start of the last advance (its mean acceleration rocks the robot).
    rocking: stability::Rocking,
    u_before: Vec<f64>,
    /// The wheels sliding past their friction cones, if any does.
    sliding: stability::Sliding,
    support_polygon: bool,
    friction: bool,
    /// The scene's scripted signals (`Scene::signals`).
    scene_signals: Vec<ScriptedSignal>,
    /// Ā⁻¹M̄ (ndof × n_act), X = M̄ᵀĀ⁻¹M̄ (n_act × n_act), G = dt·K^½XK^½ and two vectors of
    /// the loops' mode bound ([`Sim::loop_gains`]).
    ainv_m: DMatrix<f64>,
    x_act: DMatrix<f64>,
    g_mode: DMatrix<f64>,
    mode: [Vec<f64>; 2],
    /// `drives: Model`: each input's integral of its velocity error, and M̄ᵀM̄ (ndof × ndof)
    /// with its factor ([`Sim::model_loops`]).
    input_integral: Vec<f64>,
    mtm: DMatrix<f64>,
    /// Whether the last contact evaluation found the tool near a board ([`NEAR_CONTACT_M`]):
    /// the next steps are of [`SimConfig::step_s`].
    near: bool,
    /// The step's bound from the boards' stiffness at the last contact evaluation
    /// ([`STEP_PER_PERIOD`]; ∞ far from every board), s.
    step_bound: f64,
    /// Whether `l` holds Ā's Cholesky factor at the state last evaluated ([`Sim::factor`]).
    factored: bool,
    /// How long the step size chosen holds, s (a slice of the period: the actuator period, or
    /// under torque the whole command's), at least a free step: what the tool may close on
    /// a board before the next choice.
    horizon: f64,
}

/// Below this tangential speed (m/s) the boards' Coulomb friction is regularised: a viscous
/// damper of μ f_n / `SLIP_SPEED` (stiff: its time constant on the tool's mass is a fraction
/// of a millisecond, integrated exactly by [`stiff`]).
pub const SLIP_SPEED: f64 = 1e-3;

/// In contact, the tool moving along the board's normal slower than this (m/s) is settled on
/// it — pressing, sliding: the free step serves there ([`SimConfig::free_step_s`]; the stiff
/// friction integrated exactly, [`stiff`]), the fine one approaching, hitting, rebounding.
/// (5 mm/s: the contact missions' timelines stay within a tick of a 0.25 ms integration.)
pub const SETTLED_SPEED: f64 = 5e-3;

/// The step in contact is at most this many times 1/ω of the board's spring on the tool's
/// effective mass, ω = √(k/m) (RK4 there damps an undamped spring by 0.6 % a step); and never
/// below 10 µs.
pub const STEP_PER_PERIOD: f64 = 1.0;

/// The smallest step the stiffness bound makes, s.
const MIN_STEP_S: f64 = 1e-5;

/// How near a board the tool is integrated at [`SimConfig::step_s`] (m from its plane, on
/// either side, plus twice what the tool closes on it before the step size is chosen again:
/// a slice of the period, at least a free step).
pub const NEAR_CONTACT_M: f64 = 0.02;

/// Beyond this distance from every board's plane (m) the contact evaluation stops at the tool's
/// position: no force, not near ([`NEAR_CONTACT_M`]); it is what the tool would cover in one
/// free step at 50 m/s.
const FAR_FROM_BOARD_M: f64 = 0.25;

/// The largest fraction of its error a velocity loop may take off its axis' rate in one
/// actuator period, on the axis' free inertia ([`Sim::loop_gains`]). Below 1 (no overshoot
/// on one axis); two fully coupled axes both at the bound leave their common mode a factor
/// 1 − 2·0.9 = −0.8 per period: still decaying (more coupled axes: [`LOOP_MODE_BOUND`]).
/// (Measured on the paper's contact mission: at 0.6 the shoulder's loop at contact is soft
/// enough to undo impact reduction — 19 N with, 14 N without; at 0.9, 10.2 N and 14.2 N.)
pub const LOOP_STEP_FRACTION: f64 = 0.9;

/// The largest eigenvalue the loops' coupled modes may have (their error times 1 − λ per
/// period: −0.6 at the bound, decaying), [`Sim::loop_gains`].
pub const LOOP_MODE_BOUND: f64 = 1.6;

/// How far above [`LOOP_MODE_BOUND`] a mode is taken as at it (relative): the error stays
/// decaying (1 − 1.6 × 1.005 = −0.608 per period).
const MODE_TOLERANCE: f64 = 5e-3;

impl<'m> Sim<'m> {
    /// The robot at rest at home, among the scene's boards.
    pub fn new(model: &'m Wmm, scene: Option<&Scene>, config: SimConfig) -> Self {
        let tree = Tree::whole(model);
        let support_polygon = crate::dynamics::stability::has_support_polygon(model, &tree);
        let dynamics = DynWorkspace::new(model, &tree);
        let (n, ndof) = (model.n(), model.ndof());
        let acts = actuators(model);
        let coord: Vec<usize> = acts.iter().map(|a| a.coord).collect();
        let effort = coord
            .iter()
            .map(|&c| {
                if c < model.n_arm() {
                    model.arm_limits(c).effort
                } else {
                    model.actuation.wheel_effort
                }
            })
            .collect();
        // The wheel and steering loops' locked-axis inertia: the diagonal of the actuator-space
        // inertia (M̄ᵀĀ⁻¹M̄)⁻¹ at home (the platform's mass reflected on the wheels, which the
        // arm's configuration changes little); over-actuated platforms (Swedish wheels) make
        // M̄ᵀĀ⁻¹M̄ singular: its pseudo-inverse. The arm's are read at every loop update.
        let n_act = coord.len();
        let home_locked = {
            let zero = vec![0.0; ndof];
            let a_bar = crate::dynamics::reduced(model, &tree, &model.home, &zero).a_bar;
            let mbar = crate::dynamics::mbar(model, &model.home);
            let seen = a_bar
                .cholesky()
                .map(|c| mbar.transpose() * c.solve(&mbar))
                .and_then(|m| m.pseudo_inverse(1e-9).ok());
            (0..coord.len())
                .map(|k| seen.as_ref().map_or(1.0, |s| s[(k, k)]).max(1e-6))
                .collect::<Vec<f64>>()
        };
        let zeros = |k: usize| vec![0.0; k];
        let mut sim = Sim {
            model,
            config,
            tree,
            dynamics,
            q: model.home.clone(),
            u: zeros(ndof),
            time: 0.0,
            drive: Drive::Velocity,
            command: zeros(coord.len().max(ndof)),
            torque: zeros(coord.len()),
            integral: zeros(coord.len()),
            coord,
            effort,
            gain: zeros(n_act),
            home_locked,
            surfaces: scene.map_or(Vec::new(), |s| s.surfaces.clone()),
            scene_signals: scene.map_or(Vec::new(), |s| s.signals.clone()),
            zeta: scene.map_or(Vec::new(), |s| {
                s.surfaces
                    .iter()
                    .map(|b| damping_ratio(b.restitution))
                    .collect()
            }),
            contact: Vector3::zeros(),
            measured: Vector3::zeros(),
            peak: Vector3::zeros(),
            f_start: Vector3::zeros(),
            since_sample: 0.0,
            sensor: model.sensors.force,
            noise: Noise(config.seed.max(1)),
            quantum: model
                .sensors
                .encoder_counts
                .map(|c| std::f64::consts::TAU / f64::from(c)),
            last_read: zeros(n),
            odometry: [0.0; 3],
            k_q: [zeros(n), zeros(n), zeros(n), zeros(n)],
            k_u: [zeros(ndof), zeros(ndof), zeros(ndof), zeros(ndof)],
            q_t: zeros(n),
            u_t: zeros(ndof),
            q_mid: zeros(n),
            s: DMatrix::zeros(n, ndof),
            sigma: DMatrix::zeros(3, model.delta_mob()),
            frames: vec![Isometry3::identity(); model.n_frames()],
            j3: DMatrix::zeros(3, n),
            jbar3: DMatrix::zeros(3, ndof),
            l: DMatrix::zeros(ndof, ndof),
            rhs: zeros(ndof),
            work: zeros(ndof),
            k_contact: Matrix3::zeros(),
            stiff: Stiff::new(ndof),
            u_a: zeros(ndof),
            lu: zeros(ndof),
            checker: super::collision::Checker::new(model, scene),
            collided: None,
            ground_fault: None,
            rocking: stability::Rocking::default(),
            u_before: zeros(ndof),
            sliding: stability::Sliding::default(),
            support_polygon,
            friction: model.ground.mu.iter().any(Option::is_some),
            ainv_m: DMatrix::zeros(ndof, n_act),
            x_act: DMatrix::zeros(n_act, n_act),
            g_mode: DMatrix::zeros(n_act, n_act),
            mode: [zeros(n_act), zeros(n_act)],
            input_integral: zeros(ndof),
            mtm: DMatrix::zeros(ndof, ndof),
            near: false,
            step_bound: f64::INFINITY,
            factored: false,
            horizon: config.free_step_s,
        };
        let (q, u) = (sim.q.clone(), sim.u.clone());
        sim.reset_odometry();
        sim.dynamics.reduced(model, &sim.tree, &q, &u);
        model.sigma_into(&q, &mut sim.sigma);
        model.s_into(&q, &sim.sigma, &mut sim.s);
        sim.factor();
        sim.contact = sim.contact_force(&q, &u);
        sim.measured = sim.contact;
        sim.peak = sim.contact;
        sim
    }

    /// Mission time inside the simulator, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Kinetic energy ½ uᵀĀu at the current state, J.
    pub fn kinetic_energy(&mut self) -> f64 {
        self.dynamics
            .reduced(self.model, &self.tree, &self.q, &self.u);
        let a = &self.dynamics.a_bar;
        let n = self.u.len();
        let mut e = 0.0;
        for i in 0..n {
            for k in 0..n {
                e += self.u[i] * a[(i, k)] * self.u[k];
            }
        }
        0.5 * e
    }

    /// Sets the state (for tests): configuration and input velocities (the odometry restarts
    /// there, the robot stands on all its wheels).
    pub fn set_state(&mut self, q: &[f64], u: &[f64]) {
        self.q.copy_from_slice(q);
        self.u.copy_from_slice(u);
        self.rocking = stability::Rocking::default();
        self.sliding = stability::Sliding::default();
        self.reset_odometry();
        self.evaluate_contact();
    }

    /// The contact force at the current state into `contact` (and whether the tool is near a
    /// board, [`NEAR_CONTACT_M`]).
    fn evaluate_contact(&mut self) {
        let (q, u) = (std::mem::take(&mut self.q), std::mem::take(&mut self.u));
        if !self.surfaces.is_empty() {
            self.dynamics.reduced(self.model, &self.tree, &q, &u);
            self.model.sigma_into(&q, &mut self.sigma);
            self.model.s_into(&q, &self.sigma, &mut self.s);
            self.factor();
        }
        self.contact = self.contact_force(&q, &u);
        self.q = q;
        self.u = u;
    }

    /// The encoder reading of an angle.
    fn read(&self, x: f64) -> f64 {
        match self.quantum {
            Some(r) => (x / r).round() * r,
            None => x,
        }
    }

    fn reset_odometry(&mut self) {
        self.odometry = self.model.planar_pose(&self.q);
        for i in 0..self.q.len() {
            self.last_read[i] = self.read(self.q[i]);
        }
    }

    /// Dead reckoning from the wheel encoders: the mobility inputs η·dt that best explain the
    /// wheels' measured turns (least squares over their rolling rows of S), mapped to the
    /// platform's pose through R(ϑ̂)Σ, each at the step's midpoint (the measured angles
    /// halfway between the two readings, the estimated heading halfway through the turn).
    fn update_odometry(&mut self) {
        if self.quantum.is_none() {
            return;
        }
        let model = self.model;
        let (nm, dm) = (model.n_arm(), model.delta_mob());
        let (p, spin, nw) = (
            model.platform_index(),
            model.spin_index(),
            model.wheels.len(),
        );
        // The estimated configuration: measured joints and wheel angles, estimated pose; S
        // at the readings halfway through the step (the midpoint rule: a castor's rows turn
        // with its swivel within the step, and at the step's start they made the heading
        // drift in proportion to the step, 3.6 mrad in 6 s at 5 ms).
        for i in 0..self.q.len() {
            self.q_t[i] = self.read(self.q[i]);
            self.q_mid[i] = 0.5 * (self.q_t[i] + self.last_read[i]);
        }
        self.q_t[p..p + 3].copy_from_slice(&self.odometry);
        self.q_mid[p..p + 3].copy_from_slice(&self.odometry);
        model.sigma_into(&self.q_mid, &mut self.sigma);
        model.s_into(&self.q_mid, &self.sigma, &mut self.s);
        // Normal equations (S_φᵀ S_φ) η = S_φᵀ Δφ, δ_mob ≤ 3.
        let mut ata = [[0.0; 3]; 3];
        let mut atb = [0.0; 3];
        for w in 0..nw {
            let d_phi = self.q_t[spin + w] - self.last_read[spin + w];
            for (a, (row, rhs)) in ata.iter_mut().zip(&mut atb).enumerate().take(dm) {
                let sa = self.s[(spin + w, nm + a)];
                *rhs += sa * d_phi;
                for (b, x) in row.iter_mut().enumerate().take(dm) {
                    *x += sa * self.s[(spin + w, nm + b)];
                }
            }
        }
        let mut eta = [0.0; 3];
        if solve_small(&mut ata, &mut atb, dm) {
            eta[..dm].copy_from_slice(&atb[..dm]);
        }
        // The platform's motion over the step at the heading halfway through it too (the
        // chord of the arc).
        let turn: f64 = (0..dm).map(|c| self.s[(p + 2, nm + c)] * eta[c]).sum();
        if turn != 0.0 {
            self.q_mid[p + 2] += 0.5 * turn;
            model.sigma_into(&self.q_mid, &mut self.sigma);
            model.s_into(&self.q_mid, &self.sigma, &mut self.s);
        }
        for r in 0..3 {
            self.odometry[r] += (0..dm)
                .map(|c| self.s[(p + r, nm + c)] * eta[c])
                .sum::<f64>();
        }
        self.last_read.copy_from_slice(&self.q_t);
    }

    /// The platform pose the odometry estimates (x, y, ϑ).
    pub fn odometry(&self) -> [f64; 3] {
        self.odometry
    }

    /// The state's input velocities.
    pub fn velocities(&self) -> &[f64] {
        &self.u
    }

    /// Gravity on or off (for tests of energy conservation).
    pub fn set_gravity(&mut self, on: bool) {
        self.tree.gravity = if on {
            Vector3::new(0.0, 0.0, -9.81)
        } else {
            Vector3::zeros()
        };
    }

    /// The contact force of the boards on the tool at (q, u), world frame; the dynamics
    /// workspace must hold Ā at q, and `s` S(q).
    fn contact_force(&mut self, q: &[f64], u: &[f64]) -> Vector3<f64> {
        self.k_contact = Matrix3::zeros();
        self.step_bound = f64::INFINITY;
        if self.surfaces.is_empty() {
            return Vector3::zeros();
        }
        self.model.frames(q, &mut self.frames);
        // Far from every board (farther than the tool moves in a step at 50 m/s): no force,
        // not near, and no Jacobian to form.
        let tool = self.frames[self.frames.len() - 1].translation.vector;
        if self.surfaces.iter().all(|s| {
            s.signed_distance(&tool).abs() > FAR_FROM_BOARD_M && s.penetration(&tool).is_none()
        }) {
            self.near = false;
            return Vector3::zeros();
        }
        self.model
            .jacobian_into(&self.frames, &[0, 1, 2], &mut self.j3);
        self.j3.mul_to(&self.s, &mut self.jbar3);
        let ndof = u.len();
        let mut v = Vector3::zeros();
        for r in 0..3 {
            v[r] = (0..ndof).map(|c| self.jbar3[(r, c)] * u[c]).sum();
        }
        let mut f = Vector3::zeros();
        self.near = false;
        for k in 0..self.surfaces.len() {
            let s = &self.surfaces[k];
            // Near: in front within the margin, or behind the plane within it or on the
            // board (in contact however deep).
            let closing = (-v.dot(&s.unit_normal())).max(0.0);
            let margin = NEAR_CONTACT_M + 2.0 * closing * self.horizon;
            let (d, penetration) = (s.signed_distance(&tool), s.penetration(&tool));
            // In contact and settled (the tool still along the normal: pressing, sliding) the
            // free step serves (the stiff friction integrated exactly); approaching, hitting
            // and rebounding, the fine one.
            let n = s.unit_normal();
            let near = d < margin && (d > -margin || penetration.is_some());
            let settled = penetration.is_some() && v.dot(&n).abs() < SETTLED_SPEED;
            self.near |= near && !settled;
            if !near && penetration.is_none() {
                continue;
            }
            let (stiffness, friction, damping) = (s.stiffness, s.friction, s.damping);
            // The tool's effective mass along the normal, and the board's spring on it: the
            // step's bound.
            let m_eff = self.effective_mass(&n);
            if m_eff > 0.0 {
                let bound = STEP_PER_PERIOD * (m_eff / stiffness).sqrt();
                self.step_bound = self.step_bound.min(bound.max(MIN_STEP_S));
            }
            let Some(p) = penetration else {
                continue;
            };
            let p_dot = -v.dot(&n);
            let c = if damping > 0.0 {
                damping
            } else {
                2.0 * self.zeta[k] * (stiffness * m_eff).sqrt()
            };
            let fn_ = (stiffness * p + c * p_dot).max(0.0);
            let vt = v - n * v.dot(&n);
            let speed = vt.norm();
            let ft = if speed > 0.0 {
                -vt * (friction * fn_ / speed.max(SLIP_SPEED))
            } else {
                Vector3::zeros()
            };
            f += n * fn_ + ft;
            // K = −∂f/∂v (its symmetric part): the normal damping while the board pushes, and
            // the friction's — a damper μ f_n / v_s across the normal below the slip speed v_s,
            // beyond it μ f_n / |v_t| across the sliding direction only.
            if fn_ > 0.0 {
                let across = Matrix3::identity() - n * n.transpose();
                self.k_contact += n * n.transpose() * c;
                self.k_contact += if speed < SLIP_SPEED {
                    across * (friction * fn_ / SLIP_SPEED)
                } else {
                    let t = vt / speed;
                    (across - t * t.transpose()) * (friction * fn_ / speed)
                };
            }
        }
        f
    }

    /// Ā's Cholesky factor into `l` (Ā evaluated), whether it is positive definite.
    fn factor(&mut self) {
        self.l.copy_from(&self.dynamics.a_bar);
        self.factored = cholesky_in_place(&mut self.l);
    }

    /// m = 1/(nᵀ J̄ Ā⁻¹ J̄ᵀ n) (J̄ evaluated at the configuration, Ā factored: [`Sim::factor`]).
    fn effective_mass(&mut self, n: &Vector3<f64>) -> f64 {
        let ndof = self.work.len();
        if !self.factored {
            return 0.0;
        }
        for c in 0..ndof {
            self.work[c] = (0..3).map(|r| self.jbar3[(r, c)] * n[r]).sum();
        }
        let mut rho = 0.0;
        // ρ = bᵀĀ⁻¹b = ‖L⁻¹b‖².
        for i in 0..ndof {
            let mut s = self.work[i];
            for k in 0..i {
                s -= self.l[(i, k)] * self.work[k];
            }
            self.work[i] = s / self.l[(i, i)];
            rho += self.work[i] * self.work[i];
        }
        if rho > 0.0 { 1.0 / rho } else { 0.0 }
    }

    /// The gains of [`Sim::loop_gains`] at the current state (Ā and S evaluated here), for
    /// tests of the loops' stability.
    pub fn velocity_loop_gains(&mut self) -> &[f64] {
        self.evaluate_state();
        self.loop_gains();
        &self.gain
    }

    /// Ā, C̄u, ḡ (the dynamics workspace), Σ and S at the current state.
    fn evaluate_state(&mut self) {
        let (q, u) = (std::mem::take(&mut self.q), std::mem::take(&mut self.u));
        self.dynamics.reduced(self.model, &self.tree, &q, &u);
        self.model.sigma_into(&q, &mut self.sigma);
        self.model.s_into(&q, &self.sigma, &mut self.s);
        self.q = q;
        self.u = u;
    }

    /// Each velocity loop's gain at the current configuration: the bandwidth times the inertia
    /// its axis sees with the other axes held (an arm joint's: Ā_kk at q, not at home; a
    /// wheel's: its home value, or its free inertia here if that is larger), so that it
    /// answers in about 1/bandwidth; but at most
    /// [`LOOP_STEP_FRACTION`] of its free-axis inertia (every other axis free: 1/(M̄ᵀĀ⁻¹M̄)_kk)
    /// per actuator period. The bound keeps a held torque from overshooting within one period
    /// where axes are strongly coupled (a light link between two near-collinear joints sees
    /// a small free inertia under a large locked one: independent loops then counter-
    /// oscillate); it never undercuts the bandwidth on the free inertia while
    /// bandwidth × period ≤ that fraction. Needs Ā at q in the dynamics workspace and S(q);
    /// allocates nothing.
    fn loop_gains(&mut self) {
        let dt = self.config.actuator_period_s;
        let bw = self.model.actuation.bandwidth;
        let ndof = self.u.len();
        let nm = self.model.n_arm();
        let na = self.coord.len();
        self.l.copy_from(&self.dynamics.a_bar);
        if !cholesky_in_place(&mut self.l) {
            for k in 0..na {
                self.gain[k] = bw * self.home_locked[k];
            }
            return;
        }
        // Ā⁻¹M̄ column by column (M̄_k = S[coord_k, ·]ᵀ), then X = M̄ᵀĀ⁻¹M̄.
        for (k, &c) in self.coord.iter().enumerate() {
            for i in 0..ndof {
                self.work[i] = self.s[(c, i)];
            }
            cholesky_solve(&self.l, &mut self.work);
            self.ainv_m.column_mut(k).copy_from_slice(&self.work);
        }
        for (j, &cj) in self.coord.iter().enumerate() {
            for i in 0..na {
                self.x_act[(i, j)] = (0..ndof)
                    .map(|r| self.s[(cj, r)] * self.ainv_m[(r, i)])
                    .sum();
            }
        }
        for (k, &c) in self.coord.iter().enumerate() {
            let locked = if c < nm {
                self.dynamics.a_bar[(c, c)]
            } else {
                self.home_locked[k]
            };
            // X_kk: the inverse of the free-axis inertia.
            let free_inverse = self.x_act[(k, k)];
            let mut gain = bw * locked.max(1e-6);
            if free_inverse > 0.0 {
                // Never below the bandwidth on the free inertia (a wheel's home value may be
                // below what it sees here), never above the bound.
                gain = gain
                    .max(bw / free_inverse)
                    .min(LOOP_STEP_FRACTION / (free_inverse * dt));
            }
            self.gain[k] = gain;
        }
        self.bound_coupled_modes(dt);
    }

    /// The loops together, torques held over a period, take a coupled mode's error down by
    /// 1 − λ per period, λ an eigenvalue of G = dt·K^½XK^½: the per-axis bound keeps each
    /// diagonal entry below 1, but several axes coupled through one light link can still push
    /// the largest λ past 2 (unstable). While it is above [`LOOP_MODE_BOUND`], the gains of the
    /// axes in that mode (its eigenvector, by power iteration) are lowered, each by
    /// (bound/λ)^(v_k²/max v²). Allocates nothing.
    fn bound_coupled_modes(&mut self, dt: f64) {
        let na = self.coord.len();
        if na == 0 {
            return;
        }
        for _ in 0..8 {
            let lambda = self.largest_mode(dt);
            // Within the power iteration's own tolerance and a little more: each lowering
            // brings λ towards the bound from above without reaching it, and at the bound
            // itself (most updates of a coupled arm) eight rounds went by for a last 0.3 %.
            if lambda <= LOOP_MODE_BOUND * (1.0 + MODE_TOLERANCE) {
                return;
            }
            let v = &self.mode[0];
            let top = v.iter().map(|x| x * x).fold(0.0, f64::max);
            let ratio = LOOP_MODE_BOUND / lambda;
            for (g, x) in self.gain.iter_mut().zip(v) {
                *g *= ratio.powf(x * x / top);
            }
        }
    }

    /// The largest eigenvalue of G = dt·K^½XK^½ (symmetric, positive semi-definite) and its
    /// unit eigenvector, by power iteration (in `mode[0]`).
    fn largest_mode(&mut self, dt: f64) -> f64 {
        let na = self.coord.len();
        // G once (its square roots out of the iterations).
        for i in 0..na {
            for j in 0..na {
                self.g_mode[(i, j)] =
                    dt * (self.gain[i] * self.gain[j]).sqrt() * self.x_act[(i, j)];
            }
        }
        let [v, w] = &mut self.mode;
        v.fill(1.0 / (na as f64).sqrt());
        let mut lambda = 0.0;
        for _ in 0..60 {
            for (i, wi) in w.iter_mut().enumerate() {
                *wi = (0..na).map(|j| self.g_mode[(i, j)] * v[j]).sum();
            }
            let norm = w.iter().map(|x| x * x).sum::<f64>().sqrt();
            if !(norm > 0.0 && norm.is_finite()) {
                return 0.0;
            }
            let converged = (norm - lambda).abs() <= 1e-6 * norm;
            lambda = norm;
            for (vi, wi) in v.iter_mut().zip(w.iter()) {
                *vi = wi / norm;
            }
            if converged {
                break;
            }
        }
        lambda
    }

    /// The velocity loops' torques from the commanded inputs, at the current state: PI with
    /// the gains of [`Sim::loop_gains`], the integral at a quarter of the bandwidth, integrated
    /// only while the torque is within the effort limit (no wind-up); an arm joint's drive
    /// adds its share of gravity ḡ_k(q) from the model (a light link would otherwise sag at the
    /// start of every motion until the integral caught up: a 0.05 kg finger's loop, whose gain
    /// is its small inertia's, would need a rad/s of error to hold it).
    fn velocity_loops(&mut self) {
        if self.model.actuation.drives == crate::model::Drives::Model {
            self.model_loops();
            return;
        }
        let dt = self.config.actuator_period_s;
        let ki = 0.25 * self.model.actuation.bandwidth;
        let ndof = self.u.len();
        let nm = self.model.n_arm();
        // Ā, ḡ and S at the state, and the gains there.
        self.velocity_loop_gains();
        // Each axis' reference and measured rate: (S u_ref)[coord] and (S u)[coord].
        for (k, &c) in self.coord.iter().enumerate() {
            let (mut reference, mut rate) = (0.0, 0.0);
            for i in 0..ndof {
                reference += self.s[(c, i)] * self.command[i];
                rate += self.s[(c, i)] * self.u[i];
            }
            let e = reference - rate;
            // An arm joint's drive holds its share of gravity, ḡ_k(q), from the model.
            let hold = if c < nm { self.dynamics.g_bar[c] } else { 0.0 };
            let trial = self.integral[k] + e * dt;
            let t = hold + self.gain[k] * (e + ki * trial);
            if t.abs() <= self.effort[k] {
                self.integral[k] = trial;
                self.torque[k] = t;
            } else {
                self.torque[k] = (hold + self.gain[k] * (e + ki * self.integral[k]))
                    .clamp(-self.effort[k], self.effort[k]);
            }
        }
    }

    /// `drives: Model`: the velocity loops through the dynamic model. Each input i is to
    /// accelerate as u̇_i = bw (e_i + bw/4 ∫e_i), e = u_ref − u; the reduced forces that do so,
    /// Γ̄ = Ā u̇ + C̄u + ḡ, are met by the least actuator torques, Γ = M̄ (M̄ᵀM̄)⁻¹ Γ̄ (M̄ the
    /// actuated coordinates' rows of S, M̄ᵀΓ = Γ̄), each clamped to its effort limit; the
    /// integrals wind up only while no torque is clamped. Allocates nothing.
    fn model_loops(&mut self) {
        let dt = self.config.actuator_period_s;
        let bw = self.model.actuation.bandwidth;
        let ki = 0.25 * bw;
        self.evaluate_state();
        let ndof = self.u.len();
        // The accelerations the loops ask for (the integral's trial step in `work`).
        for i in 0..ndof {
            let e = self.command[i] - self.u[i];
            self.work[i] = self.input_integral[i] + e * dt;
            self.k_u[0][i] = bw * (e + ki * self.work[i]);
        }
        // Γ̄ = Ā u̇ + C̄u + ḡ into `rhs`.
        for i in 0..ndof {
            self.rhs[i] = (0..ndof)
                .map(|k| self.dynamics.a_bar[(i, k)] * self.k_u[0][k])
                .sum::<f64>()
                + self.dynamics.c_bar_u[i]
                + self.dynamics.g_bar[i];
        }
        // (M̄ᵀM̄) y = Γ̄, Γ = M̄ y; a tiny ridge keeps an unactuated input from making it
        // singular (that input then follows only what the others can give it).
        for i in 0..ndof {
            for j in 0..ndof {
                self.mtm[(i, j)] = self
                    .coord
                    .iter()
                    .map(|&c| self.s[(c, i)] * self.s[(c, j)])
                    .sum();
            }
            self.mtm[(i, i)] += 1e-9;
        }
        if !crate::linalg::cholesky_in_place(&mut self.mtm) {
            self.torque.fill(0.0);
            return;
        }
        crate::linalg::cholesky_solve(&self.mtm, &mut self.rhs);
        let mut clamped = false;
        for (k, &c) in self.coord.iter().enumerate() {
            let t: f64 = (0..ndof).map(|i| self.s[(c, i)] * self.rhs[i]).sum();
            clamped |= t.abs() > self.effort[k];
            self.torque[k] = t.clamp(-self.effort[k], self.effort[k]);
        }
        if !clamped {
            self.input_integral.copy_from_slice(&self.work[..ndof]);
        }
    }

    /// (q̇, u̇) at (q_t, u_t) into slot `k` of the stage buffers.
    fn derivative(&mut self, slot: usize) {
        let (q, u) = (std::mem::take(&mut self.q_t), std::mem::take(&mut self.u_t));
        self.dynamics.reduced(self.model, &self.tree, &q, &u);
        self.model.sigma_into(&q, &mut self.sigma);
        self.model.s_into(&q, &self.sigma, &mut self.s);
        self.factor();
        let f = self.contact_force(&q, &u);
        if slot == 0 {
            self.f_start = f;
        }
        let ndof = u.len();
        // Γ̄ = Sᵀ M Γ + J̄ᵀ f − C̄u − ḡ.
        for c in 0..ndof {
            let mut g = 0.0;
            for (k, &coord) in self.coord.iter().enumerate() {
                g += self.s[(coord, c)] * self.torque[k];
            }
            if f != Vector3::zeros() {
                g += (0..3).map(|r| self.jbar3[(r, c)] * f[r]).sum::<f64>();
            }
            self.rhs[c] = g - self.dynamics.c_bar_u[c] - self.dynamics.g_bar[c];
        }
        let out_u = &mut self.k_u[slot];
        if self.factored {
            out_u.copy_from_slice(&self.rhs);
            cholesky_solve(&self.l, out_u);
        } else {
            out_u.fill(0.0);
        }
        let out_q = &mut self.k_q[slot];
        for (r, o) in out_q.iter_mut().enumerate() {
            *o = (0..ndof).map(|c| self.s[(r, c)] * u[c]).sum();
        }
        self.q_t = q;
        self.u_t = u;
    }

    /// One step of `h` seconds with the actuator torques held: RK4, or in contact the
    /// exponential RK4 of [`stiff`] with the contact's stiff part frozen at the step's start.
    fn step(&mut self, h: f64) {
        self.q_t.copy_from_slice(&self.q);
        self.u_t.copy_from_slice(&self.u);
        self.derivative(0);
        if self.friction
            && self.config.ground
            && self.tree.gravity.z < 0.0
            && self.collided.is_none()
            && self.ground_fault.is_none()
        {
            self.ground_fault = self.slip_check(h);
        }
        let k = self.k_contact;
        if self.stiff.set(&self.l, &self.jbar3, &k, h) {
            self.exponential_step(h);
        } else {
            self.rk4_step(h);
        }
        self.time += h;
    }

    /// RK4's stages 1-3 and its update, stage 0 evaluated.
    fn rk4_step(&mut self, h: f64) {
        for (slot, weight) in [0.5, 0.5, 1.0].into_iter().enumerate() {
            let slot = slot + 1;
            let w = weight * h;
            for i in 0..self.q.len() {
                self.q_t[i] = self.q[i] + w * self.k_q[slot - 1][i];
            }
            for i in 0..self.u.len() {
                self.u_t[i] = self.u[i] + w * self.k_u[slot - 1][i];
            }
            self.derivative(slot);
        }
        self.rk4_q(h);
        for i in 0..self.u.len() {
            self.u[i] += h / 6.0
                * (self.k_u[0][i] + 2.0 * self.k_u[1][i] + 2.0 * self.k_u[2][i] + self.k_u[3][i]);
        }
    }

    /// q's RK4 update (q̇ = S u has no stiff part).
    fn rk4_q(&mut self, h: f64) {
        for i in 0..self.q.len() {
            self.q[i] += h / 6.0
                * (self.k_q[0][i] + 2.0 * self.k_q[1][i] + 2.0 * self.k_q[2][i] + self.k_q[3][i]);
        }
    }

    /// Cox and Matthews' ETDRK4 on u̇ = L u + N (N = F − L u, L frozen in `stiff`), RK4 on q;
    /// stage 0 evaluated. Each stage's F in `k_u` becomes its N.
    fn exponential_step(&mut self, h: f64) {
        let ndof = self.u.len();
        self.make_nonlinear(0);
        // a = e^{Lh/2} u + h/2 φ_1(Lh/2) N_0.
        self.u_a.fill(0.0);
        self.stiff
            .add(stiff::EXP, true, 1.0, &self.u, &mut self.u_a);
        self.stiff
            .add(stiff::PHI1, true, 0.5 * h, &self.k_u[0], &mut self.u_a);
        for slot in 1..4 {
            let (from, w) = match slot {
                1 => (0, 0.5),
                2 => (1, 0.5),
                _ => (2, 1.0),
            };
            for i in 0..self.q.len() {
                self.q_t[i] = self.q[i] + w * h * self.k_q[from][i];
            }
            match slot {
                1 => self.u_t.copy_from_slice(&self.u_a),
                // b = e^{Lh/2} u + h/2 φ_1(Lh/2) N_a.
                2 => {
                    self.u_t.fill(0.0);
                    self.stiff
                        .add(stiff::EXP, true, 1.0, &self.u, &mut self.u_t);
                    self.stiff
                        .add(stiff::PHI1, true, 0.5 * h, &self.k_u[1], &mut self.u_t);
                }
                // c = e^{Lh/2} a + h/2 φ_1(Lh/2) (2 N_b − N_0).
                _ => {
                    self.u_t.fill(0.0);
                    self.stiff
                        .add(stiff::EXP, true, 1.0, &self.u_a, &mut self.u_t);
                    for i in 0..ndof {
                        self.work[i] = 2.0 * self.k_u[2][i] - self.k_u[0][i];
                    }
                    self.stiff
                        .add(stiff::PHI1, true, 0.5 * h, &self.work, &mut self.u_t);
                }
            }
            self.derivative(slot);
            self.make_nonlinear(slot);
        }
        self.rk4_q(h);
        // u ← e^{Lh} u + h (f_1 N_0 + 2 f_2 (N_a + N_b) + f_3 N_c).
        self.rhs.fill(0.0);
        self.stiff
            .add(stiff::EXP, false, 1.0, &self.u, &mut self.rhs);
        self.stiff
            .add(stiff::F1, false, h, &self.k_u[0], &mut self.rhs);
        for i in 0..ndof {
            self.work[i] = self.k_u[1][i] + self.k_u[2][i];
        }
        self.stiff
            .add(stiff::F2, false, 2.0 * h, &self.work, &mut self.rhs);
        self.stiff
            .add(stiff::F3, false, h, &self.k_u[3], &mut self.rhs);
        self.u.copy_from_slice(&self.rhs);
    }

    /// Stage `slot`'s F (in `k_u`, at `u_t`) → N = F − L u_t.
    fn make_nonlinear(&mut self, slot: usize) {
        self.stiff.apply_l(&self.u_t, &mut self.lu);
        for (k, l) in self.k_u[slot].iter_mut().zip(&self.lu) {
            *k -= l;
        }
    }

    /// Advances by `dt`: velocity loops every actuator period, RK4 steps of at most `step_s`;
    /// the sensors at their own rates (the encoders and the odometry at every step, the force
    /// sensor at its rate or at every step), the controller reading their latest values.
    pub fn advance(&mut self, dt: f64) {
        let period = match self.drive {
            Drive::Velocity => self.config.actuator_period_s,
            Drive::Torque => dt,
        };
        let loops = (dt / period).round().max(1.0) as usize;
        let slice = dt / loops as f64;
        self.horizon = slice.max(self.config.free_step_s);
        let mut h = slice;
        self.peak = Vector3::zeros();
        self.u_before.copy_from_slice(&self.u);
        let mut first = true;
        'period: for _ in 0..loops {
            if self.drive == Drive::Velocity {
                self.velocity_loops();
            }
            // Fine steps in and near contact, free ones elsewhere (decided for each slice
            // from the last contact evaluation).
            let step = if self.near {
                self.config.step_s
            } else {
                self.config.free_step_s.max(self.config.step_s)
            }
            .min(self.step_bound);
            let steps = (slice / step).ceil().max(1.0) as usize;
            h = slice / steps as f64;
            for _ in 0..steps {
                self.step(h);
                // The state the step started from was the previous step's end: sense it (the
                // first one's was sensed at the end of the last advance).
                if !first {
                    self.sense(self.f_start, h);
                    self.update_odometry();
                }
                first = false;
                // Every step: a collision stops the robot where it happened.
                if !self.config.collisions {
                    continue;
                }
                if let Some(c) = self.checker.check(self.model, &self.q) {
                    self.u.fill(0.0);
                    self.torque.fill(0.0);
                    self.collided = Some(c);
                    break 'period;
                }
            }
        }
        self.evaluate_contact();
        self.sense(self.contact, h);
        self.update_odometry();
        if self.config.ground
            && self.tree.gravity.z < 0.0
            && self.collided.is_none()
            && self.ground_fault.is_none()
        {
            self.ground_fault = self.ground_check(dt);
        }
    }

    /// Why the robot has tipped over at the end of an advance of `dt`, if it has: the tip-over
    /// margin of its state now under its mean acceleration over the advance, rocking it
    /// ([`stability::Rocking`]). (The wheels' grip is checked at each integration step,
    /// [`Sim::slip_check`].)
    fn ground_check(&mut self, dt: f64) -> Option<String> {
        // The tool pushes the boards with the opposite of their force on it.
        let tool = -self.contact;
        if self.support_polygon {
            // Over the advance, the moment that rocks the robot is the mean of one affine in
            // the acceleration: the one of its mean acceleration, (u − u_before) / dt (at the
            // state now). The acceleration at the end alone would miss the velocity loops'
            // response to each new command, which is at a period's start.
            let mean: Vec<f64> = self
                .u
                .iter()
                .zip(&self.u_before)
                .map(|(u, b)| (u - b) / dt)
                .collect();
            let m = stability::support(self.model, &self.tree, &self.q, &self.u, &mean, &tool);
            let Some(z) = m.zmp else {
                return Some(format!(
                    "tip-over at t = {:.3} s: the ground no longer presses the robot up (its vertical reaction {:.1} N): the model has left its validity",
                    self.time, m.reaction.force.z
                ));
            };
            let lift = self.rocking.advance(&m, &self.tree, &self.q, dt);
            if lift > self.config.lift_tolerance_m {
                let names = self.rocking.edge().map_or_else(String::new, |e| {
                    let name = |i: usize| {
                        self.model.wheels.get(i).map_or_else(
                            || format!("support point {}", i + 1 - self.model.wheels.len()),
                            |w| format!("`{}`", w.name),
                        )
                    };
                    format!(" between {} and {}", name(e[0]), name(e[1]))
                });
                return Some(format!(
                    "tip-over at t = {:.3} s: the zero-moment point went {:.1} mm outside the support polygon (now at ({:.3} m, {:.3} m)); rocking about its edge{names} for {:.0} ms, the far wheels have lifted {:.1} mm (more than {:.1} mm): the model has left its validity",
                    self.time,
                    self.rocking.peak_excursion * 1e3,
                    z.x,
                    z.y,
                    self.rocking.duration * 1e3,
                    lift * 1e3,
                    self.config.lift_tolerance_m * 1e3
                ));
            }
        }
        None
    }

    /// Why a wheel has left the rolling model at the start of an integration step of `h`, if
    /// one has: the slip margins of the state now under the torques it is under and its
    /// acceleration (the step's first stage, in `k_u[0]`), advancing the wheels' sliding
    /// ([`stability::Sliding`]) over the step.
    fn slip_check(&mut self, h: f64) -> Option<String> {
        let m = stability::margins(
            self.model,
            &self.tree,
            &self.q,
            &self.u,
            &self.k_u[0],
            &self.torque,
            &(-self.f_start),
        );
        // A wheel the ground no longer presses: on a robot with a support polygon that is the
        // rocking's to judge; without one the model has no other account of it.
        if let Some(i) = (0..m.slip.len())
            .find(|&i| m.normal[i] <= 0.0 && m.slip[i].is_some() && !self.support_polygon)
        {
            return Some(format!(
                "wheel slip at t = {:.3} s: the wheel `{}` is no longer pressed on the ground (normal load {:.1} N): rolling without slipping no longer holds",
                self.time, self.model.wheels[i].name, m.normal[i]
            ));
        }
        let worst = self.sliding.advance(
            &m.slip,
            m.normal.as_slice(),
            &self.model.ground.mu,
            self.tree.gravity.norm(),
            h,
        );
        if let Some((i, slid)) = worst
            && slid > self.config.slide_tolerance_m
        {
            return Some(format!(
                "wheel slip at t = {:.3} s: the wheel `{}` has slid {:.1} mm in {:.0} ms (more than {:.1} mm); it needs a tangential force of {:.1} N against μN = {:.1} N (slip margin {:.3}): rolling without slipping no longer holds",
                self.time,
                self.model.wheels[i].name,
                slid * 1e3,
                self.sliding.duration[i] * 1e3,
                self.config.slide_tolerance_m * 1e3,
                m.tangential[i].norm(),
                self.model.ground.mu[i].unwrap_or(0.0) * m.normal[i],
                m.slip[i].unwrap_or(f64::NAN)
            ));
        }
        None
    }

    /// The force sensor over `h` more seconds, the true force now `f`: the peak-hold, and at
    /// the sensor's rate (every call without one) a sample with its noise through the
    /// first-order filter over the time since the last sample.
    fn sense(&mut self, f: Vector3<f64>, h: f64) {
        if f.norm_squared() > self.peak.norm_squared() {
            self.peak = f;
        }
        self.since_sample += h;
        if let Some(rate) = self.config.force_rate_hz
            && self.since_sample < 1.0 / rate - 1e-9
        {
            return;
        }
        let elapsed = std::mem::take(&mut self.since_sample);
        let mut f = f;
        if self.config.force_noise_n > 0.0 {
            for r in 0..3 {
                f[r] += self.config.force_noise_n * self.noise.normal();
            }
        }
        self.measured = match self.config.force_filter_hz {
            Some(hz) => {
                let a = 1.0 - (-std::f64::consts::TAU * hz * elapsed).exp();
                self.measured + (f - self.measured) * a
            }
            None => f,
        };
    }

    /// The true contact force on the tool now (world, N).
    pub fn contact(&self) -> [f64; 3] {
        [self.contact.x, self.contact.y, self.contact.z]
    }

    /// The largest true contact force over the last `advance`, sampled at every integration
    /// step (world, N).
    pub fn contact_peak(&self) -> [f64; 3] {
        [self.peak.x, self.peak.y, self.peak.z]
    }

    /// The state's validity: every value finite.
    fn check(&self) -> Result<(), BackendError> {
        if let Some(c) = &self.collided {
            return Err(BackendError(c.to_string()));
        }
        if let Some(g) = &self.ground_fault {
            return Err(BackendError(g.clone()));
        }
        let what = if let Some(k) = self.q.iter().position(|x| !x.is_finite()) {
            format!("{} = {}", self.model.coordinate_name(k), self.q[k])
        } else if let Some(k) = self.u.iter().position(|x| !x.is_finite()) {
            format!("{} = {}", self.model.input_name(k), self.u[k])
        } else {
            return Ok(());
        };
        Err(BackendError(format!(
            "the simulation diverged at t = {:.3} s: {what} first",
            self.time
        )))
    }
}

/// Solves the `n` × `n` (n ≤ 3) symmetric positive system in place (b → x) by Gaussian
/// elimination; false if it is singular.
fn solve_small(a: &mut [[f64; 3]; 3], b: &mut [f64; 3], n: usize) -> bool {
    for k in 0..n {
        if a[k][k].abs() < 1e-14 {
            return false;
        }
        for i in k + 1..n {
            let f = a[i][k] / a[k][k];
            let pivot = a[k];
            for (x, p) in a[i].iter_mut().zip(pivot).skip(k).take(n - k) {
                *x -= f * p;
            }
            b[i] -= f * b[k];
        }
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for j in i + 1..n {
            s -= a[i][j] * b[j];
        }
        b[i] = s / a[i][i];
    }
    true
}

/// The rebound of a unit-mass, unit-stiffness contact with damping ratio ζ whose force may not
/// pull (it separates when k p + c ṗ reaches 0, before p does): the exit speed over the entry
/// speed. Under-damped (ζ < 1) in closed form: p = e^(−ζt) sin(ω t)/ω, ω = √(1 − ζ²), and the
/// force ∝ e^(−ζt) (A sin ωt + B cos ωt), A = (1 − 2ζ²)/ω, B = 2ζ, vanishes first at
/// ω t = π − atan2(B, A) (p still positive there); otherwise [`rebound_integrated`].
fn rebound(zeta: f64) -> f64 {
    if !(0.0..1.0).contains(&zeta) {
        return rebound_integrated(zeta);
    }
    let w = (1.0 - zeta * zeta).sqrt();
    let t = (std::f64::consts::PI - (2.0 * zeta).atan2((1.0 - 2.0 * zeta * zeta) / w)) / w;
    let (sin, cos) = (w * t).sin_cos();
    -(-zeta * t).exp() * (cos - zeta * sin / w)
}

/// [`rebound`] integrated in dimensionless time (RK4 at 1e-4).
fn rebound_integrated(zeta: f64) -> f64 {
    let (mut x, mut v) = (0.0f64, 1.0f64);
    let h = 1e-4;
    let f = |x: f64, v: f64| -(x + 2.0 * zeta * v).max(0.0);
    for _ in 0..200_000 {
        let (k1x, k1v) = (v, f(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, f(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, f(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, f(x + h * k3x, v + h * k3v));
        x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if x <= 0.0 || (v < 0.0 && x + 2.0 * zeta * v <= 0.0) {
            return -v;
        }
    }
    0.0
}

/// The damping ratio whose clamped spring-damper contact rebounds with restitution `e`
/// (bisection on `rebound`, which falls from 1 at ζ = 0).
pub fn damping_ratio(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    while rebound(hi) > e.max(0.0) && hi < 64.0 {
        hi *= 2.0;
    }
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if rebound(mid) > e {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

impl Backend for Sim<'_> {
    fn name(&self) -> String {
        "sim".into()
    }

    /// The scene's scripted signals, at the simulation's time.
    fn signal(&self, name: &str) -> Option<f64> {
        scripted_value(&self.scene_signals, name, self.time)
    }

    /// The encoders' readings; with encoders, the platform pose is the odometry's.
    fn observe(&mut self, q: &mut [f64]) -> Result<(), BackendError> {
        for (o, &x) in q.iter_mut().zip(&self.q) {
            *o = self.read(x);
        }
        if self.quantum.is_some() {
            self.model.set_planar_pose(q, self.odometry);
        }
        Ok(())
    }

    fn collision(&self) -> Option<&super::collision::Collision> {
        self.collided.as_ref()
    }

    fn observe_velocity(&mut self, u: &mut [f64]) -> Result<(), BackendError> {
        u.copy_from_slice(&self.u);
        Ok(())
    }

    fn apply(&mut self, u: &[f64], dt: f64) -> Result<(), BackendError> {
        if u.len() != self.u.len() {
            return Err(BackendError(format!(
                "{} control inputs given, the robot has {}",
                u.len(),
                self.u.len()
            )));
        }
        if let Some(c) = &self.collided {
            return Err(BackendError(c.to_string()));
        }
        if let Some(g) = &self.ground_fault {
            return Err(BackendError(g.clone()));
        }
        self.drive = Drive::Velocity;
        self.command[..u.len()].copy_from_slice(u);
        self.advance(dt);
        self.check()
    }

    fn apply_torque(&mut self, gamma: &[f64], dt: f64) -> Result<(), BackendError> {
        if gamma.len() != self.torque.len() {
            return Err(BackendError(format!(
                "{} torques given, the robot has {} actuators",
                gamma.len(),
                self.torque.len()
            )));
        }
        if let Some(c) = &self.collided {
            return Err(BackendError(c.to_string()));
        }
        if let Some(g) = &self.ground_fault {
            return Err(BackendError(g.clone()));
        }
        self.drive = Drive::Torque;
        self.torque.copy_from_slice(gamma);
        self.advance(dt);
        self.check()
    }

    /// Zero velocity commands: the velocity loops brake the robot.
    fn set_payload(&mut self, payload: Option<&crate::model::Body>) {
        self.tree.set_payload(self.model, payload);
        self.dynamics.set_bodies(&self.tree);
    }

    fn stop(&mut self) -> Result<(), BackendError> {
        self.drive = Drive::Velocity;
        self.command.fill(0.0);
        Ok(())
    }

    fn force(&self) -> Option<[f64; 3]> {
        self.sensor
            .then_some([self.measured.x, self.measured.y, self.measured.z])
    }

    fn true_configuration(&self, q: &mut [f64]) -> bool {
        q.copy_from_slice(&self.q);
        true
    }

    fn force_peak(&self) -> Option<[f64; 3]> {
        Some(self.contact_peak())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot(file: &str) -> Wmm {
        let path = format!("{}/../examples/robots/{file}", env!("CARGO_MANIFEST_DIR"));
        crate::files::robot::load(&std::fs::read_to_string(path).expect("readable")).expect("valid")
    }

    /// A wheel asked for more than μN slides, and a slide beyond the tolerance stops the
    /// simulation with a `wheel slip` fault; a small step of the speed, past the cone for a few
    /// milliseconds, slides less than a millimetre and rolls on.
    #[test]
    fn a_wheel_past_its_friction_cone_stops_the_simulation_as_a_slip() {
        let path = format!(
            "{}/../examples/robots/unicycle_castor_6r.ron",
            env!("CARGO_MANIFEST_DIR")
        );
        let src = std::fs::read_to_string(path)
            .expect("readable")
            .replace("actuated: true)", "actuated: true, mu: 0.05)");
        let m = crate::files::robot::load(&src).expect("valid");
        let tolerance = SimConfig::default().slide_tolerance_m;
        let run = |speed: f64| {
            let mut sim = Sim::new(&m, None, SimConfig::default());
            let mut u = vec![0.0; m.ndof()];
            // At rest, holding the arm: no tangential force, no slide.
            for _ in 0..3 {
                sim.apply(&u, 0.01).expect("at rest");
            }
            assert!(sim.sliding.distance.iter().all(|&d| d == 0.0));
            u[m.n_arm()] = speed;
            let mut most = 0.0f64;
            for k in 0..50 {
                let before = sim.sliding.clone();
                if let Err(e) = sim.apply(&u, 0.01) {
                    return (Some((k, e.0, before)), most);
                }
                most = most.max(sim.sliding.distance.iter().copied().fold(0.0, f64::max));
            }
            (None, most)
        };
        // A step to 1 cm/s: the loops' first acceleration asks for more than 0.05 N per N of
        // load, for milliseconds; it slides far less than the tolerance.
        let (fault, most) = run(0.01);
        assert!(fault.is_none(), "{fault:?}");
        assert!(most > 0.0 && most < 0.2 * tolerance, "slid {most} m");
        // A step to 0.5 m/s needs 0.5 m/s of slide over a few tenths of a second: it slips.
        let (fault, _) = run(0.5);
        let (k, why, before) = fault.expect("slips");
        assert!(why.starts_with("wheel slip at t = "), "{why}");
        assert!(why.contains("has slid"), "{why}");
        assert!(k >= 1, "{k}: {why}");
        // The period before the fault, the wheel was sliding but within the tolerance.
        let slid = before.distance.iter().copied().fold(0.0, f64::max);
        assert!(slid > 0.0 && slid <= tolerance, "{slid}");
        // With a μ of 0.8 the same step rolls on, its brief slide a fraction of the tolerance.
        let grippy = crate::files::robot::load(&src.replace("mu: 0.05", "mu: 0.8")).expect("valid");
        let mut sim = Sim::new(&grippy, None, SimConfig::default());
        let mut u = vec![0.0; m.ndof()];
        for _ in 0..3 {
            sim.apply(&u, 0.01).expect("at rest");
        }
        u[m.n_arm()] = 0.1;
        for _ in 0..50 {
            sim.apply(&u, 0.01).expect("rolls");
        }
    }

    /// The robot tips when the zero-moment point leaves the support polygon: the telescope
    /// robot (1 cm of margin at home) jerked to full speed tips over backwards.
    #[test]
    fn a_zero_moment_point_out_of_the_support_polygon_stops_the_simulation_as_a_tip_over() {
        let dir = format!("{}/../examples/robots", env!("CARGO_MANIFEST_DIR"));
        let src = std::fs::read_to_string(format!("{dir}/telescope_lift.ron")).expect("readable");
        let mut read =
            |rel: &str| std::fs::read_to_string(format!("{dir}/{rel}")).map_err(|e| e.to_string());
        let m = crate::files::robot::load_with(&src, &mut read).expect("valid");
        assert!(m.ground.mu.iter().all(Option::is_none), "tip only");
        let mut sim = Sim::new(
            &m,
            None,
            SimConfig {
                ground: true,
                ..SimConfig::default()
            },
        );
        let mut u = vec![0.0; m.ndof()];
        let mut faults = Vec::new();
        let mut before = stability::Rocking::default();
        // Still for 50 ms, then a step to full speed: the loops' acceleration tips it.
        let speed = |k: usize| if k < 5 { 0.0 } else { 1.0 };
        for k in 0..100 {
            u[m.n_arm()] = speed(k);
            before = sim.rocking.clone();
            if let Err(e) = sim.apply(&u, 0.01) {
                faults.push((k, e.0));
                break;
            }
        }
        let (k, why) = faults.first().expect("it tips");
        assert!(why.starts_with("tip-over at t = "), "{why}");
        assert!(why.contains("outside the support polygon"), "{why}");
        assert!(why.contains("the far wheels have lifted"), "{why}");
        assert!(*k >= 5, "tipped at rest");
        // Not at the first instant the ZMP left: the robot rocked for periods before, its lift
        // under the tolerance, and the fault is the first period past it.
        assert!(
            before.edge().is_some(),
            "rocking before the fault: {before:?}"
        );
        assert!(before.duration >= 0.02, "{before:?}");
        assert!(
            before.lift <= SimConfig::default().lift_tolerance_m,
            "{before:?}"
        );
        assert!(sim.rocking.lift > SimConfig::default().lift_tolerance_m);
        // Disabled, the same motion goes on.
        let mut free = Sim::new(
            &m,
            None,
            SimConfig {
                ground: false,
                ..SimConfig::default()
            },
        );
        for k in 0..=*k {
            u[m.n_arm()] = speed(k);
            free.apply(&u, 0.01).expect("no ground check");
        }
    }

    fn board(restitution: f64) -> Scene {
        crate::files::scene::load(&format!(
            "Scene(surfaces: [Surface(name: \"board\", point: (1.2, 0.0, 0.3), \
             normal: (-1.0, 0.0, 0.0), width: 4.0, height: 2.0, stiffness: 20000.0, \
             restitution: {restitution})])"
        ))
        .expect("valid scene")
    }

    #[test]
    fn energy_is_conserved_without_actuation_or_gravity() {
        for file in [
            "unicycle_2r.ron",
            "unicycle_castor_6r.ron",
            "car_like_2r.ron",
        ] {
            let m = robot(file);
            // The arm swings freely: through the platform too (no collision stops it here).
            let mut sim = Sim::new(
                &m,
                None,
                SimConfig {
                    collisions: false,
                    ..SimConfig::default()
                },
            );
            sim.set_gravity(false);
            let u: Vec<f64> = (0..m.ndof())
                .map(|k| 0.4 * ((k as f64) * 1.3).sin() + 0.1)
                .collect();
            let q = m.home.clone();
            sim.set_state(&q, &u);
            let e0 = sim.kinetic_energy();
            let gamma = vec![0.0; sim.torque.len()];
            for _ in 0..1000 {
                sim.apply_torque(&gamma, 0.01).expect("steps");
            }
            let e1 = sim.kinetic_energy();
            assert!(((e1 - e0) / e0).abs() < 1e-7, "{file}: {e0} -> {e1}");
            assert!((sim.time() - 10.0).abs() < 1e-9);
        }
    }

    /// The tool's velocity along the board's normal at the simulator's state.
    fn normal_speed(sim: &mut Sim<'_>, m: &Wmm) -> f64 {
        let (q, u) = (sim.q.clone(), sim.u.clone());
        let j = m.op_jbar(&q, crate::model::Operational::Position);
        let v = &j * nalgebra::DVector::from_column_slice(&u[..j.ncols()]);
        -v[0]
    }

    /// Without gravity, the tool moving at 0.2 m/s towards the board of [`board`] (+x),
    /// `gap` before it.
    fn toward_board(sim: &mut Sim<'_>, m: &Wmm, gap: f64) {
        sim.set_gravity(false);
        let mut q = m.home.clone();
        let tool = m.ee_pose(&q).translation.vector;
        q[m.platform_index()] += 1.2 - gap - tool.x;
        let j = m.op_jbar(&q, crate::model::Operational::Position);
        let pinv = j.clone().pseudo_inverse(1e-12).expect("pinv");
        let mut u = vec![0.0; m.ndof()];
        let du = &pinv * nalgebra::Vector3::new(0.2, 0.0, 0.0);
        u[..du.len()].copy_from_slice(du.as_slice());
        sim.set_state(&q, &u);
    }

    #[test]
    fn an_impact_rebounds_with_the_restitution_of_the_board() {
        let m = robot("unicycle_2r.ron");
        for e in [0.2, 0.5, 0.8] {
            let scene = board(e);
            let mut sim = Sim::new(&m, Some(&scene), SimConfig::default());
            toward_board(&mut sim, &m, 0.05);
            let before = -normal_speed(&mut sim, &m);
            assert!((before - 0.2).abs() < 1e-9);
            let gamma = vec![0.0; sim.torque.len()];
            let mut touched = false;
            for _ in 0..2000 {
                sim.apply_torque(&gamma, 1e-3).expect("steps");
                let f = sim.contact();
                touched |= f[0] != 0.0;
                if touched && f[0] == 0.0 {
                    break;
                }
            }
            assert!(touched, "the tool reached the board");
            let after = normal_speed(&mut sim, &m);
            let ratio = after / before;
            assert!((ratio - e).abs() < 0.05, "e = {e}: rebound ratio {ratio}");
        }
    }

    #[test]
    fn pushing_at_rest_the_sensor_reads_the_applied_force() {
        let m = robot("unicycle_2r.ron");
        let scene = board(0.3);
        let mut sim = Sim::new(&m, Some(&scene), SimConfig::default());
        sim.set_gravity(false);
        // The tool on the board's surface, at rest.
        let mut q = m.home.clone();
        let tool = m.ee_pose(&q).translation.vector;
        q[m.platform_index()] += 1.2 - tool.x;
        sim.set_state(&q, &vec![0.0; m.ndof()]);
        // Each period, torques whose reduced force is −J̄ᵀ(F n) − d u: at rest they are
        // balanced by a contact force F n only.
        let push = 12.0;
        let n = nalgebra::Vector3::new(-1.0, 0.0, 0.0);
        let tree = Tree::whole(&m);
        for _ in 0..1000 {
            let (q, u) = (sim.q.clone(), sim.u.clone());
            // Damping of every motion through the inertia (5 /s): stable at the 10 ms period.
            let a_bar = crate::dynamics::reduced(&m, &tree, &q, &u).a_bar;
            let gamma_bar = -crate::dynamics::contact_term(&m, &q, &(n * push))
                - a_bar * nalgebra::DVector::from_column_slice(&u) * 5.0;
            let gamma = crate::dynamics::mbar(&m, &q)
                .lu()
                .solve(&gamma_bar)
                .expect("square");
            sim.apply_torque(gamma.as_slice(), 0.01).expect("steps");
        }
        assert!(sim.u.iter().all(|x| x.abs() < 1e-6), "at rest: {:?}", sim.u);
        let f = sim.force().expect("a force sensor");
        assert!((f[0] - n.x * push).abs() < 1e-6 * push, "{f:?}");
        assert!(f[1].abs() < 1e-3 && f[2].abs() < 1e-3);
    }

    #[test]
    fn encoders_quantise_and_odometry_dead_reckons_from_the_wheels() {
        let mut m = robot("unicycle_2r.ron");
        m.sensors.encoder_counts = None;
        let exact = {
            let mut sim = Sim::new(&m, None, SimConfig::default());
            let mut q = vec![0.0; m.n()];
            sim.apply(&[0.2, -0.1, 0.3, 0.4], 0.01).expect("steps");
            sim.observe(&mut q).expect("reads");
            q == sim.q
        };
        assert!(exact, "without encoders the readings are exact");
        m.sensors.encoder_counts = Some(4096);
        let quantum = std::f64::consts::TAU / 4096.0;
        let mut sim = Sim::new(&m, None, SimConfig::default());
        let mut q = vec![0.0; m.n()];
        // An arc: 0.3 m/s forward, 0.4 rad/s turning, arm moving, for 10 s.
        for _ in 0..1000 {
            sim.apply(&[0.2, -0.1, 0.3, 0.4], 0.01).expect("steps");
        }
        sim.observe(&mut q).expect("reads");
        for (read, truth) in q.iter().zip(&sim.q).take(m.n_arm()) {
            assert!((read - truth).abs() <= quantum / 2.0 + 1e-12);
        }
        let p = m.platform_index();
        let travelled = 3.0;
        let drift = (q[p] - sim.q[p]).hypot(q[p + 1] - sim.q[p + 1]);
        assert!(drift > 0.0, "dead reckoning is not the truth");
        assert!(
            drift < 1e-3 * travelled,
            "odometry drift {drift} m over {travelled} m"
        );
        assert!((q[p + 2] - sim.q[p + 2]).abs() < 1e-3);
    }

    #[test]
    fn the_castor_robots_odometry_does_not_drift_with_the_integration_step() {
        // An arc with the castor trailing (it swivels within each step): with encoders of
        // 2^20 counts the dead reckoning, by the midpoint rule, stays on the true pose at 1 ms
        // and at 5 ms steps alike (at the step's start the castor's rows made the heading
        // drift 0.4 mrad in 6 s at 1 ms and 3.6 mrad at 5 ms on experimental_contact.wmm).
        let mut m = robot("unicycle_castor_6r.ron");
        m.sensors.encoder_counts = Some(1 << 20);
        for step in [1e-3, 5e-3] {
            let config = SimConfig {
                step_s: step,
                free_step_s: step,
                ..SimConfig::default()
            };
            let mut sim = Sim::new(&m, None, config);
            sim.set_gravity(false);
            let mut command = vec![0.0; m.ndof()];
            let nm = m.n_arm();
            for k in 0..600 {
                // Forward, then turning one way and the other: the castor swivels.
                command[nm] = 0.2;
                command[nm + 1] = if k < 300 { 0.4 } else { -0.5 };
                sim.apply(&command, 0.01).expect("steps");
            }
            let p = m.platform_index();
            let odo = sim.odometry();
            let drift = (odo[0] - sim.q[p]).hypot(odo[1] - sim.q[p + 1]);
            let heading = (odo[2] - sim.q[p + 2]).abs();
            assert!(drift < 5e-5, "{step} s steps: {drift} m");
            assert!(heading < 5e-5, "{step} s steps: {heading} rad");
        }
    }

    #[test]
    fn free_steps_away_from_the_board_leave_an_impact_as_fine_steps_have_it() {
        // The tool driven at 0.2 m/s into the board from 30 cm: at free steps of 5 ms (the
        // default) the simulator steps at 1 ms within NEAR_CONTACT_M of the board, so that
        // the approach, the impact's peak and the rebound match integration at 1 ms
        // everywhere.
        let m = robot("unicycle_2r.ron");
        let scene = board(0.5);
        let run = |free: f64| {
            let config = SimConfig {
                free_step_s: free,
                ..SimConfig::default()
            };
            let mut sim = Sim::new(&m, Some(&scene), config);
            toward_board(&mut sim, &m, 0.3);
            let gamma = vec![0.0; sim.torque.len()];
            let (mut peak, mut first) = (0.0f64, None);
            for k in 0..200 {
                sim.apply_torque(&gamma, 10e-3).expect("steps");
                let f = nalgebra::Vector3::from(sim.contact_peak()).norm();
                peak = peak.max(f);
                if f > 0.0 && first.is_none() {
                    first = Some(k);
                }
            }
            (peak, first, sim.q.clone(), sim.u.clone())
        };
        let (fine, free) = (run(1e-3), run(5e-3));
        assert!(fine.0 > 1.0, "the tool reached the board: {}", fine.0);
        assert_eq!(fine.1, free.1, "the contact in the same period");
        assert!(
            (fine.0 - free.0).abs() < 1e-3 * fine.0,
            "peaks {} and {} N",
            fine.0,
            free.0
        );
        let apart = fine
            .2
            .iter()
            .zip(&free.2)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(apart < 1e-5, "configurations {apart} apart");
    }

    #[test]
    fn the_force_sensor_samples_at_its_rate_and_the_peak_holds_the_true_maximum() {
        let m = robot("unicycle_2r.ron");
        let scene = board(0.3);
        // The tool 2 mm before the board, the platform rolling into it at 0.2 m/s, no torque.
        let mut q = m.home.clone();
        let tool = m.ee_pose(&q).translation.vector;
        q[m.platform_index()] += 1.2 - tool.x - 2e-3;
        let mut u = vec![0.0; m.ndof()];
        u[m.n_arm()] = 0.2;
        let start = |rate: Option<f64>| {
            let config = SimConfig {
                force_rate_hz: rate,
                ..SimConfig::default()
            };
            let mut sim = Sim::new(&m, Some(&scene), config);
            sim.set_gravity(false);
            sim.set_state(&q, &u);
            sim
        };
        let zero = vec![0.0; m.n_arm() + m.wheels.len()];
        // At every step (the default): the sensor reads the true force after each 1 ms
        // period; at 100 Hz it holds each sample for 10 ms.
        let (mut every, mut slow) = (start(None), start(Some(100.0)));
        let (mut truth, mut held) = (Vec::new(), Vec::new());
        for _ in 0..40 {
            every.apply_torque(&zero, 1e-3).expect("steps");
            slow.apply_torque(&zero, 1e-3).expect("steps");
            assert_eq!(every.force(), Some(every.contact()));
            truth.push(slow.contact()[0]);
            held.push(slow.force().expect("a sensor")[0]);
        }
        assert!(
            truth.iter().any(|f| f.abs() > 1.0),
            "the tool reached the board"
        );
        for k in 0..40 {
            // Sampled at 10, 20, 30 and 40 ms (after calls 9, 19, ...), held in between.
            let sampled = k % 10 == 9;
            let expected = if sampled {
                truth[k]
            } else if k < 9 {
                0.0
            } else {
                held[k - 1]
            };
            assert_eq!(held[k], expected, "call {k}");
        }
        // The peak-hold over one 20 ms period is the largest true force at the 1 ms steps.
        let mut once = start(None);
        for chunk in [0..20, 20..40] {
            once.apply_torque(&zero, 20e-3).expect("steps");
            let peak = nalgebra::Vector3::from(once.contact_peak()).norm();
            let most = truth[chunk].iter().fold(0.0f64, |a, f| a.max(f.abs()));
            assert!(
                (peak - most).abs() <= 1e-9 * most.max(1.0),
                "{peak} against {most}"
            );
            assert!(peak >= nalgebra::Vector3::from(once.contact()).norm());
        }
    }

    /// The tool's largest drift over 1 s of a pure null-space motion that reverses every
    /// 0.25 s (re-projected at every 10 ms period), on `robot` with its `drives`.
    fn null_space_drift(file: &str, drives: crate::model::Drives) -> f64 {
        use crate::model::{
            Operational,
            kin::{Weighting, Workspace},
        };
        let mut m = robot(file);
        m.actuation.drives = drives;
        let mut sim = Sim::new(&m, None, SimConfig::default());
        let mut ws = Workspace::new(&m, Operational::Planar, Weighting::Identity).expect("ws");
        let nmob = ws.jbar.ncols();
        let (mut q, mut u) = (vec![0.0; m.n()], vec![0.0; m.ndof()]);
        let start = m.ee_pose(&sim.q).translation.vector;
        let mut drift = 0.0f64;
        for k in 0..100 {
            sim.observe(&mut q).expect("reads");
            ws.evaluate(&m, &q);
            let sign = if (k / 25) % 2 == 0 { 1.0 } else { -1.0 };
            let raw: Vec<f64> = (0..nmob).map(|i| sign * (0.6 - 0.3 * i as f64)).collect();
            ws.null_times(&raw, &mut u[..nmob]);
            sim.apply(&u, 0.01).expect("steps");
            let tool = m.ee_pose(&sim.q).translation.vector;
            drift = drift.max((tool - start).xy().norm());
        }
        drift
    }

    #[test]
    fn model_drives_keep_a_null_space_motion_off_the_tool() {
        // Reversing a null-space motion fast: the independent loops let the arm's coupling
        // through and the tool drifts; the loops through the model keep it within the
        // period's discretisation. (Measured: see the assertion messages.)
        for file in ["unicycle_2r.ron", "unicycle_castor_6r.ron"] {
            let independent = null_space_drift(file, crate::model::Drives::Independent);
            let model = null_space_drift(file, crate::model::Drives::Model);
            assert!(
                model < 0.5 * independent,
                "{file}: drift {model} m through the model, {independent} m independent"
            );
            assert!(model < 5e-3, "{file}: drift {model} m through the model");
        }
    }

    #[test]
    fn model_drives_follow_a_step_at_their_bandwidth_within_the_efforts() {
        let mut m = robot("unicycle_2r.ron");
        m.actuation.drives = crate::model::Drives::Model;
        let bw = m.actuation.bandwidth;
        let mut sim = Sim::new(&m, None, SimConfig::default());
        // A step of the elbow's rate: after 3/bw it is within 20 % (the PI held over 5 ms
        // periods overshoots by 14 %), the other inputs stay near rest, no torque beyond its
        // limit.
        let mut command = vec![0.0; m.ndof()];
        command[1] = 0.5;
        let (mut t, mut peak) = (0.0, 0.0f64);
        while t < 3.0 / bw - 1e-9 {
            sim.apply(&command, 5e-3).expect("steps");
            for (k, tau) in sim.torque.iter().enumerate() {
                assert!(tau.abs() <= sim.effort[k] + 1e-9);
            }
            peak = peak.max(sim.u[1]);
            t += 5e-3;
        }
        assert!((sim.u[1] - 0.5).abs() < 0.1, "elbow at {} rad/s", sim.u[1]);
        assert!(peak < 0.6, "the elbow overshoots to {peak} rad/s");
        for (k, v) in sim.u.iter().enumerate().filter(|(k, _)| *k != 1) {
            assert!(v.abs() < 0.02, "input {k} at {v}");
        }
        // And at rest after it: the integral holds it without drift.
        for _ in 0..200 {
            sim.apply(&command, 5e-3).expect("steps");
        }
        assert!((sim.u[1] - 0.5).abs() < 1e-3, "elbow at {} rad/s", sim.u[1]);
    }

    #[test]
    fn the_closed_form_rebound_is_the_integrated_one() {
        // Under-damped, the closed form against RK4 at 1e-4 in dimensionless time (whose
        // exit is found to a step: the speed within about 1e-4).
        for k in 0..40 {
            let zeta = 0.999 * f64::from(k) / 39.0;
            let (closed, integrated) = (rebound(zeta), rebound_integrated(zeta));
            assert!(
                (closed - integrated).abs() < 2e-4,
                "ζ = {zeta}: {closed} against {integrated}"
            );
        }
        assert!((rebound(0.0) - 1.0).abs() < 1e-12, "undamped: elastic");
        // And the damping ratio found for a restitution gives it back.
        for e in [0.05, 0.2, 0.5, 0.8, 0.95] {
            assert!((rebound(damping_ratio(e)) - e).abs() < 1e-9, "e = {e}");
        }
    }

    #[test]
    fn the_force_sensor_noise_is_seeded() {
        let m = robot("unicycle_2r.ron");
        let scene = board(0.3);
        let run = |seed: u64| {
            let config = SimConfig {
                seed,
                force_noise_n: 0.5,
                force_filter_hz: Some(20.0),
                ..SimConfig::default()
            };
            let mut sim = Sim::new(&m, Some(&scene), config);
            let mut out = Vec::new();
            for _ in 0..50 {
                sim.apply(&vec![0.0; m.ndof()], 0.01).expect("steps");
                out.push(sim.force().expect("sensor"));
            }
            out
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
    }
}
