//! The kinematic model of a wheeled mobile manipulator (docs/conventions.md §2–3): configuration layout,
//! forward kinematics, the Jacobian of the operational coordinates, the wheel constraints
//! D(q) q̇ = 0 and the mobility matrix S(q) with q̇ = S(q) u.
//!
//! Models are data, algorithms are functions of (model, q). Configuration
//! q = [q_m ; x, y, ϑ ; φ ; β_oc ; β_c] (arm joints, platform pose in the world, wheel spin
//! angles, castor and steering angles); control inputs u = [u_m ; η ; ζ] (arm joint rates,
//! platform mobility inputs, steering rates).
//!
//! Any wheel set of Campion's five types: fixed, centred steerable, off-centred (castor) and
//! Swedish wheels.

use std::fmt;

use nalgebra::{DMatrix, Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};

pub mod coordinates;
pub mod kin;
pub mod orientation;

/// The operational coordinates a mission controls: the language's own type, whose
/// [`Operational::rows`] pick the rows of the 6 × n Jacobian.
pub use wmm_lang::ir::{Operational, YAW_RATE_ROW};

/// The platform's outline on the ground, in its frame, for obstacle distances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Footprint {
    /// A circle of `radius` (m) centred at `centre` (m, in the platform frame; optional,
    /// default the origin: a differential drive's body is often centred ahead of its axle).
    Circle { radius: f64, centre: (f64, f64) },
}

impl Footprint {
    pub fn radius(&self) -> f64 {
        let Footprint::Circle { radius, .. } = *self;
        radius
    }

    /// The centre in the platform frame.
    pub fn centre(&self) -> [f64; 2] {
        let Footprint::Circle { centre, .. } = *self;
        [centre.0, centre.1]
    }

    /// The centre in the world for the platform at (x, y, ϑ), and its rotated offset R(ϑ)c.
    pub fn centre_in_world(&self, x: f64, y: f64, theta: f64) -> ([f64; 2], [f64; 2]) {
        let [cx, cy] = self.centre();
        let (s, c) = theta.sin_cos();
        let off = [c * cx - s * cy, s * cx + c * cy];
        ([x + off[0], y + off[1]], off)
    }
}

/// Rigid-body inertial parameters, SI units, about the centre of mass. Plain data.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    pub mass: f64,
    pub com: Vector3<f64>,
    pub inertia: Matrix3<f64>,
}

impl Body {
    /// No body: no mass, no inertia.
    pub fn none() -> Body {
        Body {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }
    }

    /// This body and `other` rigidly joined, `other`'s frame at `at` in this one's: the mass
    /// sum, the mass-weighted centre, the inertias about it (parallel axes).
    pub fn joined(&self, other: &Body, at: &Isometry3<f64>) -> Body {
        let mass = self.mass + other.mass;
        if mass <= 0.0 {
            return self.clone();
        }
        let c2 = at * nalgebra::Point3::from(other.com);
        let com = (self.com * self.mass + c2.coords * other.mass) / mass;
        let r2 = at.rotation.to_rotation_matrix();
        let shift =
            |m: f64, d: Vector3<f64>| (Matrix3::identity() * d.dot(&d) - d * d.transpose()) * m;
        let inertia = self.inertia
            + shift(self.mass, self.com - com)
            + r2.matrix() * other.inertia * r2.matrix().transpose()
            + shift(other.mass, c2.coords - com);
        Body { mass, com, inertia }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    Revolute,
    Prismatic,
}

/// Position (rad or m), velocity and effort limits of an axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    pub lower: f64,
    pub upper: f64,
    pub velocity: f64,
    pub effort: f64,
}

/// An arm joint as a placement (from the previous frame at zero joint value) and an axis in the
/// joint's own frame; modified DH parameters and URDF joints both map to this.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    pub placement: Isometry3<f64>,
    pub axis: Unit<Vector3<f64>>,
    pub limits: Limits,
    /// The link this joint moves, in the joint's frame.
    pub link: Body,
    /// A joint that follows another one of the chain (a URDF `<mimic>`) instead of being a
    /// degree of freedom of its own.
    pub mimic: Option<Mimic>,
    /// The reflected inertia of its drive (rotor inertia times the gear ratio squared), kg·m²
    /// (kg for a prismatic joint): added to the joint's own diagonal of the inertia matrix,
    /// as Pinocchio's and MuJoCo's `armature`. 0 for a direct drive.
    pub armature: f64,
}

/// θ_j = multiplier · θ_i + offset: joint j follows chain joint i (an index into
/// [`Arm::joints`] of a joint that is not itself a mimic).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mimic {
    pub joint: usize,
    pub multiplier: f64,
    pub offset: f64,
}

/// How a chain joint's value follows the arm's coordinates: θ_j = scale · q[coord] + offset
/// (scale 1, offset 0 for the joint that is the coordinate).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coupling {
    pub coord: usize,
    pub scale: f64,
    pub offset: f64,
}

/// One arm coordinate: the chain joint that is it, and the limits left to it by that joint's
/// and its followers' limits.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmAxis {
    pub joint: usize,
    pub limits: Limits,
}

impl Joint {
    /// placement · motion(q): the joint's frame in its parent's at value `q`, composed directly
    /// (the motion has no translation for a revolute joint, no rotation for a prismatic one).
    pub fn transform(&self, q: f64) -> Isometry3<f64> {
        match self.kind {
            JointKind::Revolute => Isometry3::from_parts(
                self.placement.translation,
                self.placement.rotation * UnitQuaternion::from_axis_angle(&self.axis, q),
            ),
            JointKind::Prismatic => Isometry3::from_parts(
                (self.placement.translation.vector
                    + self.placement.rotation * (self.axis.into_inner() * q))
                    .into(),
                self.placement.rotation,
            ),
        }
    }

    /// The joint's motion at value `q`: a rotation about, or a translation along, its axis.
    pub fn motion(&self, q: f64) -> Isometry3<f64> {
        match self.kind {
            JointKind::Revolute => Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&self.axis, q),
            ),
            JointKind::Prismatic => Isometry3::from_parts(
                (self.axis.into_inner() * q).into(),
                UnitQuaternion::identity(),
            ),
        }
    }
}

/// A serial arm on the platform.
#[derive(Debug, Clone, PartialEq)]
pub struct Arm {
    /// Arm base frame in the platform frame.
    pub mount: Isometry3<f64>,
    pub joints: Vec<Joint>,
    /// Tool frame in the last joint's frame.
    pub tool: Isometry3<f64>,
    /// Joints of the arm's description that are not in the chain (a URDF's head, gripper,
    /// rockers): locked at zero, their links' mass carried by the chain's.
    pub locked: Vec<LockedJoint>,
}

impl Arm {
    /// The coupling of each chain joint and the arm's coordinates (one per joint that is not a
    /// mimic, in chain order), with the limits each coordinate is left: the intersection of its
    /// joint's and of every follower's, mapped through θ = m q + o (velocity ÷ |m|). Err when a
    /// mimic follows a mimic or a missing joint, has a zero or non-finite multiplier, or the
    /// intersection is empty, with the index of the mimic joint at fault.
    pub fn axes(&self) -> Result<(Vec<Coupling>, Vec<ArmAxis>), (usize, String)> {
        chain_axes(&self.joints)
    }
}

/// [`Arm::axes`] of a chain of joints.
pub fn chain_axes(joints: &[Joint]) -> Result<(Vec<Coupling>, Vec<ArmAxis>), (usize, String)> {
    let mut coord_of = vec![usize::MAX; joints.len()];
    let mut axes: Vec<ArmAxis> = Vec::new();
    for (j, joint) in joints.iter().enumerate() {
        if joint.mimic.is_none() {
            coord_of[j] = axes.len();
            axes.push(ArmAxis {
                joint: j,
                limits: joint.limits,
            });
        }
    }
    let mut coupling = Vec::with_capacity(joints.len());
    for (j, joint) in joints.iter().enumerate() {
        let Some(m) = joint.mimic else {
            coupling.push(Coupling {
                coord: coord_of[j],
                scale: 1.0,
                offset: 0.0,
            });
            continue;
        };
        let Some(master) = joints.get(m.joint) else {
            return Err((
                j,
                format!(
                    "`{}` mimics joint {} of a chain of {}",
                    joint.name,
                    m.joint,
                    joints.len()
                ),
            ));
        };
        if master.mimic.is_some() {
            return Err((
                j,
                format!("`{}` mimics `{}`, itself a mimic", joint.name, master.name),
            ));
        }
        if !(m.multiplier != 0.0 && m.multiplier.is_finite() && m.offset.is_finite()) {
            return Err((
                j,
                format!(
                    "`{}` mimics `{}` with multiplier {} and offset {}: the multiplier must be \
                     finite and non-zero",
                    joint.name, master.name, m.multiplier, m.offset
                ),
            ));
        }
        let c = coord_of[m.joint];
        coupling.push(Coupling {
            coord: c,
            scale: m.multiplier,
            offset: m.offset,
        });
        let l = &joint.limits;
        let (a, b) = (
            (l.lower - m.offset) / m.multiplier,
            (l.upper - m.offset) / m.multiplier,
        );
        let (lo, hi) = if m.multiplier > 0.0 { (a, b) } else { (b, a) };
        let axis = &mut axes[c].limits;
        // A continuous follower (infinite limits) leaves its coordinate unbounded: the NaN
        // of ∞ − o is not a bound.
        if lo.is_finite() {
            axis.lower = axis.lower.max(lo);
        }
        if hi.is_finite() {
            axis.upper = axis.upper.min(hi);
        }
        axis.velocity = axis.velocity.min(l.velocity / m.multiplier.abs());
        if axis.lower >= axis.upper {
            return Err((
                j,
                format!(
                    "`{}` follows `{}` as {} q + {}: with both joints' limits, `{}` has no range \
                     left ({} … {})",
                    joint.name,
                    master.name,
                    m.multiplier,
                    m.offset,
                    master.name,
                    axis.lower,
                    axis.upper
                ),
            ));
        }
    }
    Ok((coupling, axes))
}

/// A joint off the arm's chain, locked, and the mass that hangs below it (kg).
#[derive(Debug, Clone, PartialEq)]
pub struct LockedJoint {
    pub name: String,
    pub mass: f64,
}

/// The four wheel types of Campion, Bastin & d'Andréa-Novel (1996).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WheelKind {
    /// Plane fixed on the platform.
    Fixed,
    /// Centred steerable: the plane turns about a vertical axis through the wheel centre;
    /// its angle β_c is part of q.
    Steerable,
    /// Off-centred orientable (castor): the vertical axis is at distance `d` (m) from the wheel
    /// centre; its angle β_oc is part of q and follows the platform's motion.
    Castor { d: f64 },
    /// Rollers at angle `gamma` (rad) to the wheel plane: no no-skid constraint.
    Swedish { gamma: f64 },
}

/// A wheel in Campion's notation: centre at polar (l, α) in the platform frame, plane at β from
/// OpA (for steerable and castor wheels, β in the robot file is the starting angle), radius r.
#[derive(Debug, Clone, PartialEq)]
pub struct Wheel {
    pub name: String,
    pub kind: WheelKind,
    pub l: f64,
    pub alpha: f64,
    pub beta: f64,
    pub r: f64,
    /// About the spin axis, kg·m².
    pub spin_inertia: f64,
    /// About the steering axis, kg·m² (0 for fixed and Swedish wheels).
    pub steer_inertia: f64,
    /// The spin is driven by a motor.
    pub actuated: bool,
    /// The steering is driven by a motor (steerable wheels).
    pub steer_actuated: bool,
}

/// A wheel's constraint rows at one angle β (see [`Wheel::rolling`] and [`Wheel::no_skid`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelRows {
    pub rolling: [f64; 3],
    pub j2: f64,
    pub no_skid: Option<[f64; 3]>,
}

impl Wheel {
    /// Both rows at angle `beta`, sharing the trigonometry.
    pub fn rows(&self, beta: f64) -> WheelRows {
        match self.kind {
            WheelKind::Swedish { .. } => {
                let (rolling, j2) = self.rolling(beta);
                WheelRows {
                    rolling,
                    j2,
                    no_skid: None,
                }
            }
            WheelKind::Fixed | WheelKind::Steerable | WheelKind::Castor { .. } => {
                let offset = match self.kind {
                    WheelKind::Castor { d } => d,
                    _ => 0.0,
                };
                let (sab, cab) = (self.alpha + beta).sin_cos();
                let (sb, cb) = beta.sin_cos();
                WheelRows {
                    rolling: [-sab, cab, self.l * cb],
                    j2: self.r,
                    no_skid: Some([cab, sab, offset + self.l * sb]),
                }
            }
        }
    }

    /// The rolling row and J2 at wheel angle `beta`: `rolling · R(ϑ)ᵀ ξ̇_p + J2 φ̇ = 0`.
    pub fn rolling(&self, beta: f64) -> ([f64; 3], f64) {
        let gamma = match self.kind {
            WheelKind::Swedish { gamma } => gamma,
            _ => 0.0,
        };
        let ab = self.alpha + beta + gamma;
        (
            [-ab.sin(), ab.cos(), self.l * (beta + gamma).cos()],
            self.r * gamma.cos(),
        )
    }

    /// The no-skid row at wheel angle `beta` (none for Swedish wheels):
    /// `no_skid · R(ϑ)ᵀ ξ̇_p + d β̇ = 0`, the `d β̇` term for castors only.
    pub fn no_skid(&self, beta: f64) -> Option<[f64; 3]> {
        let ab = self.alpha + beta;
        let offset = match self.kind {
            WheelKind::Swedish { .. } => return None,
            WheelKind::Castor { d } => d,
            WheelKind::Fixed | WheelKind::Steerable => 0.0,
        };
        Some([ab.cos(), ab.sin(), offset + self.l * beta.sin()])
    }
}

/// Campion's feasible platform types, by (δ_mob, δ_st).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Campion {
    /// (3, 0): omnidirectional.
    Omnidirectional,
    /// (2, 0): unicycle / differential drive.
    Unicycle,
    /// (2, 1): one centred steerable wheel, no fixed wheel.
    TwoOne,
    /// (1, 1): car-like.
    CarLike,
    /// (1, 2): two centred steerable wheels, no fixed wheel.
    OneTwo,
}

impl Campion {
    pub fn degrees(self) -> (usize, usize) {
        match self {
            Campion::Omnidirectional => (3, 0),
            Campion::Unicycle => (2, 0),
            Campion::TwoOne => (2, 1),
            Campion::CarLike => (1, 1),
            Campion::OneTwo => (1, 2),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Campion::Omnidirectional => "omnidirectional (3,0)",
            Campion::Unicycle => "unicycle (2,0)",
            Campion::TwoOne => "type (2,1)",
            Campion::CarLike => "car-like (1,1)",
            Campion::OneTwo => "type (1,2)",
        }
    }
}

/// How Σ(β_c) is built: a fixed analytic construction per type, so that it is continuous in
/// β_c and never flips sign between ticks.
#[derive(Debug, Clone, Copy, PartialEq)]
enum SigmaRule {
    /// δ_mob = 3: Σ = I.
    Identity,
    /// δ_mob = 2: ker of the one independent row c = (a, b, e) of wheel `row` (a² + b² = 1):
    /// Σ = [(b, −a, 0), (−a e, −b e, 1)].
    Orthogonal { row: usize },
    /// δ_mob = 1: Σ = c_a × c_b, the rows of wheels `a` and `b`.
    Cross { a: usize, b: usize },
}

/// What the platform's grip and stability margins need beyond the dynamics
/// ([`crate::dynamics::stability`]): each wheel's friction with the ground, and the platform's
/// other points of support.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Ground {
    /// Each wheel's friction coefficient μ (file order; `None` where the file gives none: that
    /// wheel has no slip margin).
    pub mu: Vec<Option<f64>>,
    /// Points of the platform resting on the ground besides the wheels, (x, y) in R_p, m.
    pub support: Vec<[f64; 2]>,
}

/// What a model is assembled from (see [`crate::files::robot::load`]).
#[derive(Debug, Clone)]
pub struct Parts {
    pub name: String,
    pub platform: Body,
    pub footprint: Footprint,
    pub platform_limits: Option<PlatformLimits>,
    pub sensors: Sensors,
    pub actuation: Actuation,
    pub collision: CollisionGeometry,
    pub wheels: Vec<Wheel>,
    pub ground: Ground,
    pub arm: Arm,
    /// The payload the tool carries at the start (the robot file's), in the tool frame.
    pub payload: Option<Body>,
    pub home_platform: [f64; 3],
    pub home_arm: Vec<f64>,
    /// Where a URDF-armed robot's arm came from (None for a DH arm).
    pub urdf: Option<std::sync::Arc<UrdfArm>>,
}

/// A URDF-armed robot's arm as its file has it, for the robot's description
/// ([`crate::files::description`]): the trace's `/robot_description` shows its own links, meshes
/// and all.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfArm {
    /// The URDF's path as the robot file writes it, and its text.
    pub file: String,
    pub text: String,
    pub base_link: String,
    pub tip_link: String,
    /// The platform's own body, before the URDF's base link was merged into it.
    pub platform: Body,
    /// The robot file's tool pose in the tip link's frame.
    pub tool: Isometry3<f64>,
}

/// The robot's bodies for collision checks besides the footprint: each arm link a capsule of
/// this radius around the segment between consecutive joint origins (m); and the clearance the
/// safety layer keeps from the obstacles the controller knows of (m).
#[derive(Debug, Clone, PartialEq)]
pub struct CollisionGeometry {
    pub link_radius: f64,
    pub clearance: f64,
    /// Per segment of the chain (k from node k to node k + 1: the arm's base, each chain
    /// joint's origin, the tool) where they differ: a URDF's collision shapes; empty when every
    /// link has `link_radius`.
    pub link_radii: Vec<f64>,
}

impl CollisionGeometry {
    /// Segment k's radius.
    pub fn radius(&self, k: usize) -> f64 {
        self.link_radii.get(k).copied().unwrap_or(self.link_radius)
    }

    /// The largest link radius.
    pub fn max_radius(&self) -> f64 {
        self.link_radii
            .iter()
            .copied()
            .fold(self.link_radius, f64::max)
    }
}

/// Velocity limits of the platform, in the world: the speed of its reference point and its
/// yaw rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlatformLimits {
    /// m/s
    pub speed: f64,
    /// rad/s
    pub yaw_rate: f64,
}

/// The low-level drive of the actuators (the simulator's velocity loops).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuation {
    /// Bandwidth of each axis' velocity loop, 1/s: the gain is this times the axis' inertia.
    pub bandwidth: f64,
    /// Torque limit of the wheel motors, N·m.
    pub wheel_effort: f64,
    /// How the drives close their velocity loops.
    pub drives: Drives,
}

/// The drives' velocity loops.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Drives {
    /// A PI loop per axis, each on its own axis' inertia (decentralised): the other axes'
    /// motion reaches it as a disturbance through the dynamic coupling.
    #[default]
    Independent,
    /// The loops together through the robot's dynamic model (a computed-torque velocity
    /// controller): every input follows its command at the bandwidth, decoupled.
    Model,
}

impl Default for Actuation {
    fn default() -> Self {
        Actuation {
            bandwidth: 50.0,
            wheel_effort: 50.0,
            drives: Drives::Independent,
        }
    }
}

/// What the robot measures besides its joints and odometry.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Sensors {
    /// An end-effector force sensor.
    pub force: bool,
    /// Its noise: standard deviation on each axis, N (0: none).
    pub force_noise: f64,
    /// Its first-order filter's cut-off, Hz (`None`: unfiltered).
    pub force_filter_hz: Option<f64>,
    /// Its sampling rate, Hz (`None`: the simulator samples it at every integration step).
    pub force_rate_hz: Option<f64>,
    /// Counts per revolution of the joint and wheel encoders (`None`: exact readings and exact
    /// platform pose); with them the platform's pose is dead-reckoned from the wheels.
    pub encoder_counts: Option<u32>,
    /// Named signals its driver publishes (a gripper state, a button).
    pub signals: Vec<String>,
    /// The force above which the tool is in contact, N (`None`: the mission's, or 1 N).
    pub contact_threshold_n: Option<f64>,
}

/// A wheel set the model cannot use, with what makes it so.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelError {
    /// rank C1fc = 3: the no-skid constraints forbid every platform motion; `why` names the
    /// wheels and the cause.
    Immobile { rank: usize, why: String },
    /// The arm's mimic joints cannot be resolved into coordinates.
    Mimic(String),
    /// (δ_mob, δ_st) is not one of Campion's five types.
    NotCampion {
        delta_mob: usize,
        delta_st: usize,
        why: String,
    },
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelError::Immobile { rank, why } => write!(
                f,
                "the no-skid constraints of the fixed and steerable wheels have rank {rank}: the \
                 platform cannot move: {why}"
            ),
            ModelError::NotCampion {
                delta_mob,
                delta_st,
                why,
            } => write!(
                f,
                "the wheels give (δ_mob, δ_st) = ({delta_mob}, {delta_st}), not one of Campion's \
                 types (3,0), (2,0), (2,1), (1,1), (1,2): {why}"
            ),
            ModelError::Mimic(why) => write!(f, "{why}"),
        }
    }
}

impl std::error::Error for ModelError {}

/// Where a wheel's angle β comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
enum BetaSource {
    Constant(f64),
    /// Index in q.
    State(usize),
}

/// The wheeled mobile manipulator: its parts plus what is derived from them once.
///
/// q = [q_m (n_m) ; x, y, ϑ ; φ (N, file order) ; β_oc (castors, file order) ; β_c (steerable
/// wheels, file order)], u = [u_m (n_m) ; η (δ_mob) ; ζ = β̇_c (δ_st)].
#[derive(Debug, Clone)]
pub struct Wmm {
    pub name: String,
    pub platform: Body,
    pub footprint: Footprint,
    pub platform_limits: Option<PlatformLimits>,
    pub sensors: Sensors,
    pub actuation: Actuation,
    pub collision: CollisionGeometry,
    pub wheels: Vec<Wheel>,
    pub ground: Ground,
    pub arm: Arm,
    /// The payload the tool carries at the start (the robot file's `payload`), in the tool
    /// frame; a mission's `carry` changes the one the run works with.
    pub payload: Option<Body>,
    /// The configuration the robot starts in, full q.
    pub home: Vec<f64>,
    pub campion: Campion,
    /// How each chain joint follows the arm's coordinates, and those coordinates.
    coupling: Vec<Coupling>,
    axes: Vec<ArmAxis>,
    sigma_rule: SigmaRule,
    beta: Vec<BetaSource>,
    /// Rows of the wheels whose angle is constant (fixed and Swedish), computed once.
    const_rows: Vec<Option<WheelRows>>,
    /// Wheel indices of the castors and of the steerable wheels, in q order.
    castors: Vec<usize>,
    steerable: Vec<usize>,
    /// Where a URDF-armed robot's arm came from (None for a DH arm).
    pub urdf: Option<std::sync::Arc<UrdfArm>>,
}

/// T = RotX(α) · TransX(a) · RotZ(θ) · TransZ(d) (modified Denavit–Hartenberg).
pub fn mdh(alpha: f64, a: f64, theta: f64, d: f64) -> Isometry3<f64> {
    let rx = Isometry3::rotation(Vector3::x() * alpha);
    let tx = Isometry3::translation(a, 0.0, 0.0);
    let rz = Isometry3::rotation(Vector3::z() * theta);
    let tz = Isometry3::translation(0.0, 0.0, d);
    rx * tx * rz * tz
}

/// R(ϑ): rotation by ϑ about z, platform to world.
fn rot_z(theta: f64) -> Matrix3<f64> {
    let (s, c) = theta.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

fn v3(r: [f64; 3]) -> Vector3<f64> {
    Vector3::new(r[0], r[1], r[2])
}

/// The generic rank of rows that depend on steering angles: the largest rank over a few
/// angles (a particular angle may be singular).
fn generic_rank(rows: impl Fn(f64) -> Vec<[f64; 3]>) -> usize {
    [0.0, 0.37, 1.1, 2.3]
        .iter()
        .map(|&t| {
            let r = rows(t);
            if r.is_empty() {
                return 0;
            }
            DMatrix::from_fn(r.len(), 3, |i, j| r[i][j])
                .svd(false, false)
                .rank(1e-9)
        })
        .max()
        .unwrap_or(0)
}

/// Decides Campion's type and the Σ construction from the wheel set.
fn classify(wheels: &[Wheel]) -> Result<(Campion, SigmaRule), ModelError> {
    let fixed: Vec<usize> = (0..wheels.len())
        .filter(|&i| wheels[i].kind == WheelKind::Fixed)
        .collect();
    let steer: Vec<usize> = (0..wheels.len())
        .filter(|&i| wheels[i].kind == WheelKind::Steerable)
        .collect();
    // Steering angles perturbed together, each by its own amount, to find generic ranks.
    let rows = |ids: &[usize], t: f64| -> Vec<[f64; 3]> {
        ids.iter()
            .enumerate()
            .filter_map(|(k, &i)| {
                let w = &wheels[i];
                let beta = match w.kind {
                    WheelKind::Steerable => w.beta + t * (1.0 + k as f64),
                    _ => w.beta,
                };
                w.no_skid(beta)
            })
            .collect()
    };
    let all: Vec<usize> = fixed.iter().chain(&steer).copied().collect();
    let rank = generic_rank(|t| rows(&all, t));
    let rank_f = generic_rank(|t| rows(&fixed, t));
    let rank_c = generic_rank(|t| rows(&steer, t));
    let names = |ids: &[usize]| {
        ids.iter()
            .map(|&i| format!("`{}`", wheels[i].name))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let (n_f, n_s) = (names(&fixed), names(&steer));
    if rank == 3 {
        let why = if steer.len() > 2 && rank_c >= 3 {
            format!(
                "{} steerable wheels ({n_s}) steer independently, and a platform takes at most \
                 two: model the others as castors (`Castor`), or coordinated steering as one \
                 steerable wheel",
                steer.len()
            )
        } else if rank_f == 3 {
            format!("the fixed wheels' axles ({n_f}) do not all pass through one point")
        } else {
            format!(
                "the axles of the fixed wheels ({n_f}; rank {rank_f}) and of the steerable ones \
                 ({n_s}; rank {rank_c}) leave no common centre of rotation; check each wheel's \
                 `alpha` and `beta`"
            )
        };
        return Err(ModelError::Immobile { rank, why });
    }
    let delta_mob = 3 - rank;
    let delta_st = steer.len();
    let not = |why: String| ModelError::NotCampion {
        delta_mob,
        delta_st,
        why,
    };
    if rank_c < steer.len() {
        return Err(not(format!(
            "the steerable wheels ({n_s}) are not independent; coordinated steering (e.g. \
             Ackermann) is modelled as one steerable wheel"
        )));
    }
    match (fixed.len(), rank_f, steer.len()) {
        (0, _, 0) => Ok((Campion::Omnidirectional, SigmaRule::Identity)),
        (_, 1, 0) => Ok((Campion::Unicycle, SigmaRule::Orthogonal { row: fixed[0] })),
        (0, _, 1) => Ok((Campion::TwoOne, SigmaRule::Orthogonal { row: steer[0] })),
        (_, 1, 1) => Ok((
            Campion::CarLike,
            SigmaRule::Cross {
                a: fixed[0],
                b: steer[0],
            },
        )),
        (0, _, 2) => Ok((
            Campion::OneTwo,
            SigmaRule::Cross {
                a: steer[0],
                b: steer[1],
            },
        )),
        (_, 2, 0) => Err(not(format!(
            "the fixed wheels' axles ({n_f}) are not all on one line: the platform could only \
             turn about the point where they meet, or, if they are parallel, only roll along them"
        ))),
        (_, 2, _) => Err(not(format!(
            "the fixed wheels' axles ({n_f}) already leave one motion, and the steerable wheels \
             ({n_s}) take more than it allows"
        ))),
        _ => Err(not(format!(
            "the steerable wheels ({n_s}) are more than the mobility of the fixed ones ({n_f}) \
             allows: at most two without fixed wheels, one with a fixed axle"
        ))),
    }
}

impl Wmm {
    pub fn new(parts: Parts) -> Result<Self, ModelError> {
        let (campion, sigma_rule) = classify(&parts.wheels)?;
        let (coupling, axes) = parts
            .arm
            .axes()
            .map_err(|(_, why)| ModelError::Mimic(why))?;
        let nm = axes.len();
        let nw = parts.wheels.len();
        let castors: Vec<usize> = (0..nw)
            .filter(|&i| matches!(parts.wheels[i].kind, WheelKind::Castor { .. }))
            .collect();
        let steerable: Vec<usize> = (0..nw)
            .filter(|&i| parts.wheels[i].kind == WheelKind::Steerable)
            .collect();
        let oc0 = nm + 3 + nw;
        let c0 = oc0 + castors.len();
        let beta: Vec<BetaSource> = (0..nw)
            .map(|i| {
                if let Some(k) = castors.iter().position(|&c| c == i) {
                    BetaSource::State(oc0 + k)
                } else if let Some(k) = steerable.iter().position(|&c| c == i) {
                    BetaSource::State(c0 + k)
                } else {
                    BetaSource::Constant(parts.wheels[i].beta)
                }
            })
            .collect();
        let const_rows = (0..nw)
            .map(|i| match beta[i] {
                BetaSource::Constant(b) => Some(parts.wheels[i].rows(b)),
                BetaSource::State(_) => None,
            })
            .collect();
        let mut home = parts.home_arm.clone();
        home.extend(parts.home_platform);
        home.extend(std::iter::repeat_n(0.0, nw));
        home.extend(castors.iter().map(|&i| parts.wheels[i].beta));
        home.extend(steerable.iter().map(|&i| parts.wheels[i].beta));
        Ok(Wmm {
            name: parts.name,
            platform: parts.platform,
            footprint: parts.footprint,
            platform_limits: parts.platform_limits,
            sensors: parts.sensors,
            actuation: parts.actuation,
            collision: parts.collision,
            wheels: parts.wheels,
            ground: parts.ground,
            arm: parts.arm,
            payload: parts.payload,
            urdf: parts.urdf,
            home,
            campion,
            coupling,
            axes,
            sigma_rule,
            const_rows,
            beta,
            castors,
            steerable,
        })
    }

    /// The smallest distance of a revolute arm joint to one of its limits at `q`, rad (∞ for
    /// an arm without revolute joints).
    pub fn joint_margin(&self, q: &[f64]) -> f64 {
        (0..self.n_arm())
            .filter(|&k| self.arm_joint(k).kind == JointKind::Revolute)
            .map(|k| {
                let l = self.arm_limits(k);
                (q[k] - l.lower).min(l.upper - q[k])
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// An upper bound of the tool point's speed over every configuration, m/s, from the
    /// velocity limits: ‖v‖ ≤ v_p + |ω| R_0 + Σ_k |q̇_k| R_k, where R_k bounds the distance
    /// from joint k's axis to the tool (the lengths of the placements after it) and R_0 that
    /// from the platform's reference point. ∞ when the platform has no limits.
    pub fn max_tool_speed(&self) -> f64 {
        let Some(p) = self.platform_limits else {
            return f64::INFINITY;
        };
        let joints = &self.arm.joints;
        let tool = self.arm.tool.translation.vector.norm();
        // tail[k]: the lengths from joint k's frame to the tool.
        let mut tail = vec![tool; joints.len() + 1];
        for k in (0..joints.len()).rev() {
            let next = joints
                .get(k + 1)
                .map_or(0.0, |j| j.placement.translation.vector.norm());
            tail[k] = tail[k + 1] + next;
        }
        let first = joints
            .first()
            .map_or(0.0, |j| j.placement.translation.vector.norm());
        let r0 = self.arm.mount.translation.vector.norm() + first + tail[0];
        let arm: f64 = joints
            .iter()
            .enumerate()
            .map(|(k, j)| {
                let c = self.coupling[k];
                let rate = self.axes[c.coord].limits.velocity * c.scale.abs();
                match j.kind {
                    JointKind::Revolute => rate * tail[k],
                    JointKind::Prismatic => rate,
                }
            })
            .sum();
        p.speed + p.yaw_rate * r0 + arm
    }

    /// What coordinate k of q is, for a person: `j2`, `x`, `heading`, `spin of left`, ...
    pub fn coordinate_name(&self, k: usize) -> String {
        let (p, spin, oc, st) = (
            self.platform_index(),
            self.spin_index(),
            self.castor_index(),
            self.steer_index(),
        );
        match k {
            _ if k < p => self.arm_joint(k).name.clone(),
            _ if k < spin => ["x", "y", "heading"][k - p].to_string(),
            _ if k < oc => format!("spin of {}", self.wheels[k - spin].name),
            _ if k < st => format!("castor angle of {}", self.wheels[self.castors[k - oc]].name),
            _ if k < self.n() => {
                format!(
                    "steering angle of {}",
                    self.wheels[self.steerable[k - st]].name
                )
            }
            _ => format!("coordinate {k}"),
        }
    }

    /// What control input k of u is, for a person: `j2 rate`, `eta1 (platform mobility)`,
    /// `front steering rate`.
    pub fn input_name(&self, k: usize) -> String {
        let (nm, dm) = (self.n_arm(), self.delta_mob());
        match k {
            _ if k < nm => format!("{} rate", self.arm_joint(k).name),
            _ if k < nm + dm => format!("eta{} (platform mobility)", k - nm + 1),
            _ if k < self.ndof() => {
                format!(
                    "{} steering rate",
                    self.wheels[self.steerable[k - nm - dm]].name
                )
            }
            _ => format!("input {k}"),
        }
    }

    /// n_m: number of arm coordinates (the chain's joints less its mimic joints).
    pub fn n_arm(&self) -> usize {
        self.axes.len()
    }

    /// The number of joints of the arm's chain (n_m plus the mimic joints).
    pub fn n_chain(&self) -> usize {
        self.arm.joints.len()
    }

    /// The number of frames of [`Wmm::frames`]: platform, arm base, each chain joint, tool.
    pub fn n_frames(&self) -> usize {
        self.n_chain() + 3
    }

    /// The chain joint that is arm coordinate k (its name, kind and axis).
    pub fn arm_joint(&self, k: usize) -> &Joint {
        &self.arm.joints[self.axes[k].joint]
    }

    /// The limits of arm coordinate k: its joint's, narrowed by its mimic followers'.
    pub fn arm_limits(&self, k: usize) -> &Limits {
        &self.axes[k].limits
    }

    /// How chain joint j follows the arm's coordinates.
    pub fn coupling(&self, j: usize) -> Coupling {
        self.coupling[j]
    }

    /// The value of chain joint j at q.
    pub fn chain_value(&self, j: usize, q: &[f64]) -> f64 {
        let c = self.coupling[j];
        c.scale * q[c.coord] + c.offset
    }

    /// Index of x in q; y and ϑ follow.
    pub fn platform_index(&self) -> usize {
        self.n_arm()
    }

    /// Index of the heading ϑ in q (and of its row or column in the model's matrices).
    pub fn heading_index(&self) -> usize {
        self.platform_index() + 2
    }

    /// The indices of x, y, ϑ in q.
    pub fn platform_range(&self) -> std::ops::Range<usize> {
        self.platform_index()..self.platform_index() + 3
    }

    /// The platform's pose (x, y, ϑ) in the world, from a configuration.
    pub fn planar_pose(&self, q: &[f64]) -> [f64; 3] {
        let p = self.platform_index();
        [q[p], q[p + 1], q[p + 2]]
    }

    /// Writes the platform's pose (x, y, ϑ) into a configuration.
    pub fn set_planar_pose(&self, q: &mut [f64], pose: [f64; 3]) {
        let p = self.platform_index();
        q[p..p + 3].copy_from_slice(&pose);
    }

    /// The arm's joint values q_m of a configuration.
    pub fn arm_joints<'q>(&self, q: &'q [f64]) -> &'q [f64] {
        &q[..self.n_arm()]
    }

    /// The wheels' spin angles φ of a configuration (one per wheel, in the robot file's order).
    pub fn wheel_angles<'q>(&self, q: &'q [f64]) -> &'q [f64] {
        &q[self.spin_index()..self.castor_index()]
    }

    /// The castors' orientation angles β_oc of a configuration.
    pub fn castor_angles<'q>(&self, q: &'q [f64]) -> &'q [f64] {
        &q[self.castor_index()..self.steer_index()]
    }

    /// The steerable wheels' steering angles β_c of a configuration.
    pub fn steering_angles<'q>(&self, q: &'q [f64]) -> &'q [f64] {
        &q[self.steer_index()..self.n()]
    }

    /// q's joint coordinates with their names, in q's order: the arm joints (their names),
    /// the wheels' spins (the wheel's name), the castors' swivels (`NAME_swivel`) and the
    /// steering angles (`NAME_steering`) — all but the platform's pose (x, y, ϑ). The names of
    /// a `JointState` (the trace's `/joint_states`, a ROS 2 robot's).
    pub fn joint_coordinates(&self) -> Vec<(usize, String)> {
        let (p, spin, oc, st) = (
            self.platform_index(),
            self.spin_index(),
            self.castor_index(),
            self.steer_index(),
        );
        (0..self.n())
            .filter_map(|k| {
                Some((
                    k,
                    match k {
                        _ if k < p => self.arm_joint(k).name.clone(),
                        _ if k < spin => return None,
                        _ if k < oc => self.wheels.get(k - spin)?.name.clone(),
                        _ if k < st => {
                            let w = self.wheels.get(*self.castors().get(k - oc)?)?;
                            format!("{}_swivel", w.name)
                        }
                        _ => {
                            let w = self.wheels.get(*self.steerable().get(k - st)?)?;
                            format!("{}_steering", w.name)
                        }
                    },
                ))
            })
            .collect()
    }

    /// Index of the first wheel spin angle in q.
    pub fn spin_index(&self) -> usize {
        self.n_arm() + 3
    }

    /// Index of the first castor angle β_oc in q.
    pub fn castor_index(&self) -> usize {
        self.spin_index() + self.wheels.len()
    }

    /// Index of the first steering angle β_c in q.
    pub fn steer_index(&self) -> usize {
        self.castor_index() + self.castors.len()
    }

    /// n = n_m + 3 + N + N_oc + N_c.
    pub fn n(&self) -> usize {
        self.steer_index() + self.steerable.len()
    }

    /// δ_mob: the platform's degree of mobility.
    pub fn delta_mob(&self) -> usize {
        self.campion.degrees().0
    }

    /// δ_st: the degree of steerability.
    pub fn delta_st(&self) -> usize {
        self.campion.degrees().1
    }

    /// δ_man = δ_mob + δ_st: the degree of manoeuvrability.
    pub fn delta_man(&self) -> usize {
        self.delta_mob() + self.delta_st()
    }

    /// ndof = n_m + δ_mob + δ_st: the number of control inputs.
    pub fn ndof(&self) -> usize {
        self.n_arm() + self.delta_man()
    }

    /// Wheel indices of the castors (in β_oc order) and of the steerable wheels (β_c order).
    pub fn castors(&self) -> &[usize] {
        &self.castors
    }

    pub fn steerable(&self) -> &[usize] {
        &self.steerable
    }

    /// The angle β of wheel `i` at q.
    pub fn wheel_beta(&self, i: usize, q: &[f64]) -> f64 {
        match self.beta[i] {
            BetaSource::Constant(b) => b,
            BetaSource::State(k) => q[k],
        }
    }

    /// C1fc(β_c): the no-skid rows of the fixed wheels, then of the steerable wheels.
    pub fn c1fc(&self, q: &[f64]) -> DMatrix<f64> {
        let ids: Vec<usize> = (0..self.wheels.len())
            .filter(|&i| self.wheels[i].kind == WheelKind::Fixed)
            .chain(self.steerable.iter().copied())
            .collect();
        let mut c = DMatrix::zeros(ids.len(), 3);
        for (row, &i) in ids.iter().enumerate() {
            if let Some(r) = self.wheels[i].no_skid(self.wheel_beta(i, q)) {
                c.row_mut(row).copy_from_slice(&r);
            }
        }
        c
    }

    /// Wheel `i`'s constraint rows at q (cached for constant angles).
    pub fn wheel_rows(&self, i: usize, q: &[f64]) -> WheelRows {
        match self.const_rows[i] {
            Some(rows) => rows,
            None => self.wheels[i].rows(self.wheel_beta(i, q)),
        }
    }

    fn row(&self, i: usize, q: &[f64]) -> [f64; 3] {
        self.wheel_rows(i, q).no_skid.unwrap_or([0.0; 3])
    }

    /// Σ(β_c): the basis of admissible platform velocities in the platform frame
    /// (3 × δ_mob), continuous in β_c.
    pub fn sigma(&self, q: &[f64]) -> DMatrix<f64> {
        let mut out = DMatrix::zeros(3, self.delta_mob());
        self.sigma_into(q, &mut out);
        out
    }

    /// [`Wmm::sigma`] into a 3 × δ_mob matrix, allocating nothing.
    pub fn sigma_into(&self, q: &[f64], out: &mut DMatrix<f64>) {
        match self.sigma_rule {
            SigmaRule::Identity => out.fill_with_identity(),
            SigmaRule::Orthogonal { row } => {
                let [a, b, e] = self.row(row, q);
                out.copy_from_slice(&[b, -a, 0.0, -a * e, -b * e, 1.0]);
            }
            SigmaRule::Cross { a, b } => {
                let k = v3(self.row(a, q)).cross(&v3(self.row(b, q)));
                out.copy_from_slice(k.as_slice());
            }
        }
    }

    /// With one degree of mobility from two steering rows (Σ(β_c) = c_a × c_b of a (1,2)
    /// platform): the sine of the rows' angle, |c_a × c_b| / (|c_a| |c_b|), 0 where the two
    /// axle lines coincide (Σ(β_c)'s singular configuration). `None` for the other types (a
    /// car-like's rows come from a fixed and a steerable wheel, whose axle lines never
    /// coincide: the steerable wheel is off the fixed axle).
    pub fn sigma_sine(&self, q: &[f64]) -> Option<f64> {
        let SigmaRule::Cross { a, b } = self.sigma_rule else {
            return None;
        };
        if self.wheels[a].kind != WheelKind::Steerable
            || self.wheels[b].kind != WheelKind::Steerable
        {
            return None;
        }
        let (ca, cb) = (v3(self.row(a, q)), v3(self.row(b, q)));
        Some(ca.cross(&cb).norm() / (ca.norm() * cb.norm()))
    }

    /// Platform frame in the world at q.
    pub fn platform_pose(&self, q: &[f64]) -> Isometry3<f64> {
        let [x, y, theta] = self.planar_pose(q);
        Isometry3::new(Vector3::new(x, y, 0.0), Vector3::z() * theta)
    }

    /// World frames at q: `out[0]` the platform, `out[1]` the arm base, `out[2 + j]` chain
    /// joint j (moved by its value), the last one the tool. `out` has [`Wmm::n_frames`]
    /// entries.
    pub fn frames(&self, q: &[f64], out: &mut [Isometry3<f64>]) {
        debug_assert_eq!(out.len(), self.n_frames());
        out[0] = self.platform_pose(q);
        out[1] = out[0] * self.arm.mount;
        for (j, joint) in self.arm.joints.iter().enumerate() {
            out[2 + j] = out[1 + j] * joint.transform(self.chain_value(j, q));
        }
        let last = out.len() - 1;
        out[last] = out[last - 1] * self.arm.tool;
    }

    /// End-effector (tool) frame in the world at q.
    pub fn ee_pose(&self, q: &[f64]) -> Isometry3<f64> {
        let mut frames = vec![Isometry3::identity(); self.n_frames()];
        self.frames(q, &mut frames);
        frames[frames.len() - 1]
    }

    /// Planar end-effector position [x, y] in the world.
    pub fn ee_planar(&self, q: &[f64]) -> [f64; 2] {
        let p = self.ee_pose(q).translation.vector;
        [p.x, p.y]
    }

    /// The geometric Jacobian of the tool frame in the world frame (6 × n: linear velocity of
    /// the tool point, then angular velocity), with respect to q̇. Wheel columns are zero.
    pub fn jacobian(&self, q: &[f64]) -> DMatrix<f64> {
        let mut frames = vec![Isometry3::identity(); self.n_frames()];
        self.frames(q, &mut frames);
        let mut jac = DMatrix::zeros(6, self.n());
        self.jacobian_into(&frames, Operational::Pose.rows(), &mut jac);
        jac
    }

    /// The rows `rows` (of the 6 of [`Wmm::jacobian`]) into `j` (rows.len() × n), from the
    /// frames of [`Wmm::frames`]. Writes the arm and platform columns only: the wheel columns
    /// of `j` must be zero. Allocates nothing.
    pub fn jacobian_into(&self, frames: &[Isometry3<f64>], rows: &[usize], j: &mut DMatrix<f64>) {
        let m = rows.len();
        let tool = frames[frames.len() - 1].translation.vector;
        let yaw = if rows.contains(&YAW_RATE_ROW) {
            let r = frames[frames.len() - 1].rotation.to_rotation_matrix();
            orientation::yaw_rate_row(r.matrix())
        } else {
            Vector3::z()
        };
        let j = j.as_mut_slice();
        // Column `col` += scale · (lin; ang): a mimic joint adds its motion, times its
        // multiplier, to the column of the coordinate it follows.
        let add =
            |j: &mut [f64], col: usize, scale: f64, lin: &Vector3<f64>, ang: &Vector3<f64>| {
                for (o, &r) in j[col * m..(col + 1) * m].iter_mut().zip(rows) {
                    *o += scale
                        * match r {
                            0..3 => lin[r],
                            YAW_RATE_ROW => yaw.dot(ang),
                            _ => ang[r - 3],
                        };
                }
            };
        let nm = self.n_arm();
        j[..nm * m].fill(0.0);
        for (k, joint) in self.arm.joints.iter().enumerate() {
            let f = &frames[2 + k];
            let z = f.rotation * joint.axis.into_inner();
            let c = self.coupling[k];
            let (lin, ang) = match joint.kind {
                JointKind::Revolute => (z.cross(&(tool - f.translation.vector)), z),
                JointKind::Prismatic => (z, Vector3::zeros()),
            };
            add(j, c.coord, c.scale, &lin, &ang);
        }
        let mut put = |col: usize, lin: &Vector3<f64>, ang: &Vector3<f64>| {
            j[col * m..(col + 1) * m].fill(0.0);
            add(j, col, 1.0, lin, ang);
        };
        let p = self.platform_index();
        let r = tool - frames[0].translation.vector;
        let zero = Vector3::zeros();
        put(p, &Vector3::x(), &zero);
        put(p + 1, &Vector3::y(), &zero);
        put(p + 2, &Vector3::new(-r.y, r.x, 0.0), &Vector3::z());
    }

    /// J(q) of the operational coordinates `op` (m × n).
    pub fn op_jacobian(&self, q: &[f64], op: Operational) -> DMatrix<f64> {
        let mut frames = vec![Isometry3::identity(); self.n_frames()];
        self.frames(q, &mut frames);
        let mut jac = DMatrix::zeros(op.rows().len(), self.n());
        self.jacobian_into(&frames, op.rows(), &mut jac);
        jac
    }

    /// J(q) of the planar end-effector position (2 × n).
    pub fn planar_jacobian(&self, q: &[f64]) -> DMatrix<f64> {
        self.op_jacobian(q, Operational::Planar)
    }

    /// S(q) (n × ndof) with q̇ = S(q) u.
    pub fn s(&self, q: &[f64]) -> DMatrix<f64> {
        let mut s = DMatrix::zeros(self.n(), self.ndof());
        self.s_into(q, &self.sigma(q), &mut s);
        s
    }

    /// S(q) into an n × ndof matrix, given Σ(β_c) at q; allocates nothing.
    pub fn s_into(&self, q: &[f64], sigma: &DMatrix<f64>, s: &mut DMatrix<f64>) {
        let (nm, dm) = (self.n_arm(), self.delta_mob());
        let (n, spin, oc) = (self.n(), self.spin_index(), self.castor_index());
        let k = self.platform_index();
        let sg = sigma.as_slice();
        let out = s.as_mut_slice();
        out.fill(0.0);
        // Column-major: entry (r, c) at r + c n.
        for j in 0..nm {
            out[j + j * n] = 1.0;
        }
        let (sin, cos) = q[k + 2].sin_cos();
        for c in 0..dm {
            let (a, b, e) = (sg[3 * c], sg[3 * c + 1], sg[3 * c + 2]);
            let col = &mut out[(nm + c) * n..(nm + c + 1) * n];
            col[k] = cos * a - sin * b;
            col[k + 1] = sin * a + cos * b;
            col[k + 2] = e;
        }
        let dot = |row: &[f64; 3], c: usize| {
            row[0] * sg[3 * c] + row[1] * sg[3 * c + 1] + row[2] * sg[3 * c + 2]
        };
        let mut k_oc = 0;
        for (i, w) in self.wheels.iter().enumerate() {
            let rows = self.wheel_rows(i, q);
            let inv = 1.0 / rows.j2;
            for c in 0..dm {
                out[spin + i + (nm + c) * n] = -dot(&rows.rolling, c) * inv;
            }
            if let (WheelKind::Castor { d }, Some(row)) = (w.kind, rows.no_skid) {
                for c in 0..dm {
                    out[oc + k_oc + (nm + c) * n] = -dot(&row, c) / d;
                }
                k_oc += 1;
            }
        }
        let st = self.steer_index();
        for k_c in 0..self.steerable.len() {
            out[st + k_c + (nm + dm + k_c) * n] = 1.0;
        }
    }

    /// Ṡ u, the time derivative of S along q̇ = S(q) u, times u (n values): S changes with the
    /// heading ϑ (R(ϑ)), the steering angles (Σ(β_c), the steerable wheels' rows) and the
    /// castor angles (their rows).
    pub fn s_dot_u(&self, q: &[f64], u: &[f64]) -> nalgebra::DVector<f64> {
        let qd = self.s(q) * nalgebra::DVector::from_column_slice(u);
        let mut out = vec![0.0; self.n()];
        self.s_dot_u_into(q, u, qd.as_slice(), &self.sigma(q), &mut out);
        nalgebra::DVector::from_vec(out)
    }

    /// [`Wmm::s_dot_u`] given q̇ = S u and Σ at q, into `out` (n values); allocates nothing.
    pub fn s_dot_u_into(
        &self,
        q: &[f64],
        u: &[f64],
        qd: &[f64],
        sigma: &DMatrix<f64>,
        out: &mut [f64],
    ) {
        let (nm, dm) = (self.n_arm(), self.delta_mob());
        let mut sigma_dot = Matrix3::zeros();
        for (k, &i) in self.steerable.iter().enumerate() {
            sigma_dot += self.sigma_derivative3(q, i) * qd[self.steer_index() + k];
        }
        let (mut v, mut vdot) = (Vector3::zeros(), Vector3::zeros());
        for c in 0..dm {
            for a in 0..3 {
                v[a] += sigma[(a, c)] * u[nm + c];
                vdot[a] += sigma_dot[(a, c)] * u[nm + c];
            }
        }
        let th = self.planar_pose(q)[2];
        let (s, c) = th.sin_cos();
        let r_dot = Matrix3::new(-s, -c, 0.0, c, -s, 0.0, 0.0, 0.0, 0.0) * self.planar_pose(qd)[2];
        out.fill(0.0);
        let plat = r_dot * v + rot_z(th) * vdot;
        out[self.platform_range()].copy_from_slice(plat.as_slice());
        let dot3 = |a: [f64; 3], b: &Vector3<f64>| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let mut k_oc = 0;
        for (i, w) in self.wheels.iter().enumerate() {
            let rows = self.wheel_rows(i, q);
            let rate = match self.beta[i] {
                BetaSource::Constant(_) => 0.0,
                BetaSource::State(k) => qd[k],
            };
            // d/dβ of the rolling and no-skid rows (zero rate for constant angles).
            let (roll_dot, skid_dot) = if rate == 0.0 {
                (0.0, 0.0)
            } else {
                let beta = self.wheel_beta(i, q);
                let (sab, cab) = (w.alpha + beta).sin_cos();
                let (sb, cb) = beta.sin_cos();
                (
                    dot3([-cab, -sab, -w.l * sb], &v) * rate,
                    dot3([-sab, cab, w.l * cb], &v) * rate,
                )
            };
            out[self.spin_index() + i] = -(roll_dot + dot3(rows.rolling, &vdot)) / rows.j2;
            if let (WheelKind::Castor { d }, Some(row)) = (w.kind, rows.no_skid) {
                out[self.castor_index() + k_oc] = -(skid_dot + dot3(row, &vdot)) / d;
                k_oc += 1;
            }
        }
    }

    /// D(q) with D(q) q̇ = 0: a rolling row per wheel, then a no-skid row per fixed, steerable
    /// and castor wheel (file order).
    pub fn d(&self, q: &[f64]) -> DMatrix<f64> {
        let nw = self.wheels.len();
        let k = self.platform_index();
        let r = rot_z(self.planar_pose(q)[2]);
        let no_skid: Vec<usize> = (0..nw)
            .filter(|&i| !matches!(self.wheels[i].kind, WheelKind::Swedish { .. }))
            .collect();
        let mut d = DMatrix::zeros(nw + no_skid.len(), self.n());
        // c · R(ϑ)ᵀ ξ̇_p = (R(ϑ) c) · ξ̇_p
        let put = |d: &mut DMatrix<f64>, row: usize, c: [f64; 3]| {
            let v = r * v3(c);
            for a in 0..3 {
                d[(row, k + a)] = v[a];
            }
        };
        for (i, w) in self.wheels.iter().enumerate() {
            let (roll, j2) = w.rolling(self.wheel_beta(i, q));
            put(&mut d, i, roll);
            d[(i, self.spin_index() + i)] = j2;
        }
        for (row, &i) in no_skid.iter().enumerate() {
            put(&mut d, nw + row, self.row(i, q));
            if let WheelKind::Castor { d: offset } = self.wheels[i].kind {
                let k_oc = self.castors.iter().position(|&c| c == i).unwrap_or(0);
                d[(nw + row, self.castor_index() + k_oc)] = offset;
            }
        }
        d
    }

    /// J̄ = J S restricted to the mobility inputs [u_m ; η], for the planar end-effector
    /// position (2 × (n_m + δ_mob)). The steering inputs do not move the end-effector.
    pub fn jbar(&self, q: &[f64]) -> DMatrix<f64> {
        self.op_jbar(q, Operational::Planar)
    }

    /// J̄ = (J S) restricted to the mobility inputs, for the operational coordinates `op`.
    pub fn op_jbar(&self, q: &[f64], op: Operational) -> DMatrix<f64> {
        let js = self.op_jacobian(q, op) * self.s(q);
        js.columns(0, self.n_arm() + self.delta_mob()).into_owned()
    }
}

impl Wmm {
    /// B(q) = [J ; 0 I] ((m + δ_st) × n): ż = B q̇ for the extended coordinates z = [ξ ; β_c].
    pub fn b(&self, q: &[f64], op: Operational) -> DMatrix<f64> {
        let j = self.op_jacobian(q, op);
        let m = j.nrows();
        let mut b = DMatrix::zeros(m + self.delta_st(), self.n());
        b.view_mut((0, 0), (m, self.n())).copy_from(&j);
        for k in 0..self.delta_st() {
            b[(m + k, self.steer_index() + k)] = 1.0;
        }
        b
    }

    /// B̄ = [J̄ 0 ; 0 I] (m + δ_st) × ndof, for the extended coordinates z = [ξ ; β_c].
    pub fn bbar(&self, q: &[f64], op: Operational) -> DMatrix<f64> {
        let jbar = self.op_jbar(q, op);
        let (m, nmob, dst) = (jbar.nrows(), jbar.ncols(), self.delta_st());
        let mut b = DMatrix::zeros(m + dst, self.ndof());
        b.view_mut((0, 0), (m, nmob)).copy_from(&jbar);
        for k in 0..dst {
            b[(m + k, nmob + k)] = 1.0;
        }
        b
    }

    /// The largest rank of J̄ of `op` over the home configuration and 16 others drawn
    /// deterministically within the joint limits (heading and steering angles over a turn):
    /// the number of operational coordinates the robot can move independently. A singular
    /// value counts when it is above 10⁻⁶ of the largest.
    pub fn operational_rank(&self, op: Operational) -> usize {
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut best = 0;
        for k in 0..17 {
            let mut q = self.home.clone();
            if k > 0 {
                for (j, x) in q[..self.n_arm()].iter_mut().enumerate() {
                    let l = self.arm_limits(j);
                    let (lo, hi) = (l.lower.max(-3.0), l.upper.min(3.0));
                    *x = lo + (hi - lo) * next();
                }
                q[self.heading_index()] = std::f64::consts::TAU * next();
                let steer = self.steer_index();
                for b in &mut q[steer..] {
                    *b = std::f64::consts::TAU * next();
                }
            }
            let sv = self.op_jbar(&q, op).singular_values();
            let top = sv.max();
            let rank = sv.iter().filter(|&&s| s > 1e-6 * top && top > 0.0).count();
            best = best.max(rank);
        }
        best
    }

    /// Manipulability √det(J̄ J̄ᵀ) of the operational coordinates `op`.
    pub fn manipulability(&self, q: &[f64], op: Operational) -> f64 {
        let jbar = self.op_jbar(q, op);
        let m = jbar.nrows();
        crate::linalg::manipulability(&jbar, &mut DMatrix::zeros(m, m))
    }

    /// The analytic gradient ∂w/∂q (n values) of the manipulability w = √det(J̄J̄ᵀ):
    /// ∂w/∂q_k = w ⟨(J̄J̄ᵀ)⁻¹J̄, ∂J̄/∂q_k⟩ (Frobenius), with ∂J̄/∂q_k from
    /// [`Wmm::jbar_derivative`]. Zero where w = 0 (the gradient is not defined there).
    pub fn manipulability_gradient(&self, q: &[f64], op: Operational) -> Vec<f64> {
        let jbar = self.op_jbar(q, op);
        let mm = &jbar * jbar.transpose();
        let w = crate::linalg::manipulability(&jbar, &mut DMatrix::zeros(mm.nrows(), mm.nrows()));
        let Some(minv) = mm.cholesky().map(|c| c.inverse()) else {
            return vec![0.0; self.n()];
        };
        let g = minv * &jbar;
        let rows = op.rows();
        let mut frames = vec![Isometry3::identity(); self.n_frames()];
        self.frames(q, &mut frames);
        let s = self.s(q);
        let mut d = DMatrix::zeros(YAW_RATE_ROW + 1, jbar.ncols());
        (0..self.n())
            .map(|k| {
                self.jbar_derivative_into(&frames, &s, q, k, &mut d);
                let mut dot = 0.0;
                for (i, &r) in rows.iter().enumerate() {
                    for c in 0..jbar.ncols() {
                        dot += g[(i, c)] * d[(r, c)];
                    }
                }
                w * dot
            })
            .collect()
    }

    /// ∂J̄/∂q_k of the full 6-row J̄ (linear, then angular velocity of the tool), analytic:
    /// a revolute arm joint or the platform heading rotates every vector downstream of it, a
    /// prismatic joint translates, a steering angle changes Σ(β_c); x, y, spins and castor
    /// angles leave J̄ unchanged.
    pub fn jbar_derivative(&self, q: &[f64], k: usize) -> DMatrix<f64> {
        let (nm, dm) = (self.n_arm(), self.delta_mob());
        let mut frames = vec![Isometry3::identity(); self.n_frames()];
        self.frames(q, &mut frames);
        let s = self.s(q);
        let mut d = DMatrix::zeros(6, nm + dm);
        self.jbar_derivative_into(&frames, &s, q, k, &mut d);
        d
    }

    /// [`Wmm::jbar_derivative`] from the frames and S(q) already computed at `q`, into `d`
    /// (6 × (n_m + δ_mob), overwritten; with a 7th row, that of [`YAW_RATE_ROW`] too).
    /// Allocates nothing.
    pub fn jbar_derivative_into(
        &self,
        frames: &[Isometry3<f64>],
        s: &DMatrix<f64>,
        q: &[f64],
        k: usize,
        d: &mut DMatrix<f64>,
    ) {
        let (nm, dm, nc) = (self.n_arm(), self.delta_mob(), self.n_chain());
        d.fill(0.0);
        let p = frames[nc + 2].translation.vector;
        let p0 = frames[0].translation.vector;
        let joints = &self.arm.joints;
        let axis = |j: usize| chain_axis(frames, joints, j);
        let origin = |j: usize| chain_origin(frames, j);
        let ez = Vector3::z();
        let pk = self.platform_index();
        // R(ϑ)Σ is the platform block of S.
        let rsigma = |i: usize, c: usize| s[(pk + i, nm + c)];
        // Chain joint j's twist column adds to its coordinate's column, times its multiplier.
        let set = |d: &mut DMatrix<f64>, j: usize, f: f64, lin: Vector3<f64>, ang: Vector3<f64>| {
            let c = self.coupling[j];
            add_twist(d, c.coord, lin * (f * c.scale), ang * (f * c.scale));
        };
        // The θ-column of J_p is [e_z × (p − p0); e_z]: a change ∂p of the tool point changes
        // each platform column c of J̄ by e_z × ∂p times (RΣ)_θc.
        let platform_from_dp = |d: &mut DMatrix<f64>, dp: Vector3<f64>| {
            for c in 0..dm {
                add_twist(d, nm + c, ez.cross(&dp) * rsigma(2, c), Vector3::zeros());
            }
        };
        if k < nm {
            // ∂/∂q_k = Σ over the chain joints a that q_k moves of scale_a ∂/∂θ_a.
            let mut dp_all = Vector3::zeros();
            for a in (0..nc).filter(|&a| self.coupling[a].coord == k) {
                let sa = self.coupling[a].scale;
                let za = axis(a);
                let kind_a = joints[a].kind;
                let dp = match kind_a {
                    JointKind::Revolute => za.cross(&(p - origin(a))),
                    JointKind::Prismatic => za,
                };
                for (j, joint) in joints.iter().enumerate() {
                    let zj = axis(j);
                    let rj = p - origin(j);
                    let (lin, ang) = match (joint.kind, kind_a, j > a) {
                        // Downstream of a revolute joint: z_j and r_j rotate about z_a.
                        (JointKind::Revolute, JointKind::Revolute, true) => {
                            let dz = za.cross(&zj);
                            (dz.cross(&rj) + zj.cross(&za.cross(&rj)), dz)
                        }
                        (JointKind::Prismatic, JointKind::Revolute, true) => {
                            (za.cross(&zj), Vector3::zeros())
                        }
                        // Downstream of a prismatic joint: everything translates, r_j unchanged.
                        (_, JointKind::Prismatic, true) => (Vector3::zeros(), Vector3::zeros()),
                        // Upstream (or the joint itself): only the tool point moves.
                        (JointKind::Revolute, _, false)
                            if j != a || kind_a == JointKind::Revolute =>
                        {
                            (zj.cross(&dp), Vector3::zeros())
                        }
                        _ => (Vector3::zeros(), Vector3::zeros()),
                    };
                    set(d, j, sa, lin, ang);
                }
                dp_all += dp * sa;
            }
            platform_from_dp(d, dp_all);
        } else if k == pk + 2 {
            // The heading rotates every world vector about e_z.
            for (j, joint) in joints.iter().enumerate() {
                let zj = axis(j);
                let rj = p - origin(j);
                let dz = ez.cross(&zj);
                let (lin, ang) = match joint.kind {
                    JointKind::Revolute => (dz.cross(&rj) + zj.cross(&ez.cross(&rj)), dz),
                    JointKind::Prismatic => (dz, Vector3::zeros()),
                };
                set(d, j, 1.0, lin, ang);
            }
            // ∂(R(ϑ)Σ)/∂ϑ: the rotation's derivative takes (x, y) to (−y, x); no z row.
            let r = p - p0;
            for col in 0..dm {
                let (dx, dy) = (-rsigma(1, col), rsigma(0, col));
                let lin = Vector3::x() * dx
                    + Vector3::y() * dy
                    + ez.cross(&ez.cross(&r)) * rsigma(2, col);
                add_twist(d, nm + col, lin, Vector3::zeros());
            }
        } else if let Some(ks) = (k >= self.steer_index()).then(|| k - self.steer_index()) {
            let dsigma = rot_z(q[pk + 2]) * self.sigma_derivative3(q, self.steerable[ks]);
            let jp_theta = ez.cross(&(p - p0));
            for col in 0..dm {
                let lin = Vector3::x() * dsigma[(0, col)]
                    + Vector3::y() * dsigma[(1, col)]
                    + jp_theta * dsigma[(2, col)];
                add_twist(d, nm + col, lin, ez * dsigma[(2, col)]);
            }
        }
        if d.nrows() > YAW_RATE_ROW {
            // ψ̇ = c(R)·ω: ∂(c·ω_col)/∂q_k = c·∂ω_col + ∂c·ω_col, the tool's x axis turning
            // about the axis of q_k (its revolute joints', or e_z for the heading).
            let r = frames[nc + 2].rotation.to_rotation_matrix();
            let r = r.matrix();
            let c = orientation::yaw_rate_row(r);
            let turn = if k < nm {
                (0..nc)
                    .filter(|&a| {
                        self.coupling[a].coord == k && joints[a].kind == JointKind::Revolute
                    })
                    .map(|a| axis(a) * self.coupling[a].scale)
                    .sum()
            } else if k == pk + 2 {
                ez
            } else {
                Vector3::zeros()
            };
            let dc = orientation::yaw_rate_row_derivative(r, &turn.cross(&r.column(0)));
            for col in 0..nm + dm {
                let dang = Vector3::new(d[(3, col)], d[(4, col)], d[(5, col)]);
                let own = if col >= nm {
                    dc.dot(&(ez * rsigma(2, col - nm)))
                } else {
                    0.0
                };
                d[(YAW_RATE_ROW, col)] = c.dot(&dang) + own;
            }
            // ω of an arm column: Σ scale_b z_b over its revolute chain joints.
            for b in (0..nc).filter(|&b| joints[b].kind == JointKind::Revolute) {
                let cb = self.coupling[b];
                d[(YAW_RATE_ROW, cb.coord)] += cb.scale * dc.dot(&axis(b));
            }
        }
    }

    /// ⟨W, ∂J̄/∂q_k⟩ (the sum over J̄'s entries of weight times derivative) for every arm
    /// coordinate k < n_m and the heading at once, in O(n_chain) — what the manipulability
    /// gradient needs ([`Wmm::jbar_derivative_into`] builds each ∂J̄/∂q_k whole, O(n_chain)
    /// apiece). The weights of column c: `w_lin[c]` on its linear rows, `w_ang[c]` on its
    /// angular ones, `w_yaw[c]` on the yaw-rate row ([`YAW_RATE_ROW`]) when it is one of the
    /// rows. Frames and S(q) already computed at q; `scratch`: n_chain vectors; writes `out[k]`,
    /// k < n_m, and returns the heading's. Allocates nothing.
    ///
    /// For chain joints a (moved by q_k with its scale) and j: downstream of a revolute a
    /// everything turns about z_a, so J_j changes by z_a × J_j and the weighted sum over all
    /// j > a is z_a · Σ_j (v_j × w_j + z_j × ω_j) (suffix sums); upstream (j ≤ a) only the tool
    /// point moves, by ∂p, and J_j changes by z_j × ∂p: ∂p · Σ_j (w_j × z_j) (prefix sums); the
    /// platform's columns change by e_z × ∂p times (RΣ)_θc; the yaw-rate row's c(R) turns with
    /// the tool's x axis. The heading turns every arm column about e_z (e_z · the whole suffix
    /// sum) and R(ϑ)Σ.
    #[allow(clippy::too_many_arguments)] // frames, S, the three weights, scratch and output
    pub fn jbar_derivative_contract(
        &self,
        frames: &[Isometry3<f64>],
        s: &DMatrix<f64>,
        w_lin: &[Vector3<f64>],
        w_ang: &[Vector3<f64>],
        w_yaw: Option<&[f64]>,
        scratch: &mut [Vector3<f64>],
        out: &mut [f64],
    ) -> f64 {
        let (nm, dm, nc) = (self.n_arm(), self.delta_mob(), self.n_chain());
        let p = frames[nc + 2].translation.vector;
        let joints = &self.arm.joints;
        let axis = |j: usize| chain_axis(frames, joints, j);
        let origin = |j: usize| chain_origin(frames, j);
        let ez = Vector3::z();
        let pk = self.platform_index();
        let rsigma = |i: usize, c: usize| s[(pk + i, nm + c)];
        let r = frames[nc + 2].rotation.to_rotation_matrix();
        let r = r.matrix();
        // The yaw-rate row is c · ω: its weight folds into the angular rows' (for the part
        // through ∂ω), the rest goes through ∂c (`yaw`).
        let c_row = orientation::yaw_rate_row(r);
        let ang = |col: usize| w_ang[col] + w_yaw.map_or(Vector3::zeros(), |y| c_row * y[col]);
        let mut yaw = Vector3::zeros();
        if let Some(wy) = w_yaw {
            for c in 0..dm {
                yaw += ez * (rsigma(2, c) * wy[nm + c]);
            }
            for (b, joint) in joints.iter().enumerate() {
                if joint.kind == JointKind::Revolute {
                    let cb = self.coupling[b];
                    yaw += axis(b) * (cb.scale * wy[cb.coord]);
                }
            }
        }
        let platform: Vector3<f64> = (0..dm)
            .map(|c| w_lin[nm + c].cross(&ez) * rsigma(2, c))
            .sum();
        // Suffix sums: scratch[a] = Σ_{j > a} (v_j × w_j + z_j × ω_j).
        let mut acc = Vector3::zeros();
        for a in (0..nc).rev() {
            scratch[a] = acc;
            let c = self.coupling[a];
            let (wl, za) = (w_lin[c.coord] * c.scale, axis(a));
            acc += match joints[a].kind {
                JointKind::Revolute => {
                    za.cross(&(p - origin(a))).cross(&wl) + za.cross(&(ang(c.coord) * c.scale))
                }
                JointKind::Prismatic => za.cross(&wl),
            };
        }
        out[..nm].fill(0.0);
        let mut prefix = Vector3::zeros();
        for a in 0..nc {
            let c = self.coupling[a];
            let za = axis(a);
            let revolute = joints[a].kind == JointKind::Revolute;
            let dp = if revolute {
                prefix += (w_lin[c.coord] * c.scale).cross(&za);
                za.cross(&(p - origin(a)))
            } else {
                za
            };
            let mut v = dp.dot(&(prefix + platform));
            if revolute {
                v += za.dot(&scratch[a]);
                if w_yaw.is_some() {
                    v += orientation::yaw_rate_row_derivative(r, &za.cross(&r.column(0))).dot(&yaw);
                }
            }
            out[c.coord] += c.scale * v;
        }
        // The heading: every arm column turns about e_z, R(ϑ)Σ turns (x, y) to (−y, x), the
        // θ-column's lever e_z × (p − p0) turns too; the tool's x axis turns about e_z.
        let lever = p - frames[0].translation.vector;
        let mut heading = ez.dot(&acc);
        for c in 0..dm {
            let lin = Vector3::new(-rsigma(1, c), rsigma(0, c), 0.0)
                + ez.cross(&ez.cross(&lever)) * rsigma(2, c);
            heading += w_lin[nm + c].dot(&lin);
        }
        if w_yaw.is_some() {
            heading += orientation::yaw_rate_row_derivative(r, &ez.cross(&r.column(0))).dot(&yaw);
        }
        heading
    }

    /// ∂Σ/∂β of steerable wheel `wheel` in the first δ_mob columns of a 3 × 3 (no allocation).
    fn sigma_derivative3(&self, q: &[f64], wheel: usize) -> Matrix3<f64> {
        let drow = |i: usize| -> [f64; 3] {
            if i != wheel {
                return [0.0; 3];
            }
            let w = &self.wheels[i];
            let beta = self.wheel_beta(i, q);
            let ab = w.alpha + beta;
            [-ab.sin(), ab.cos(), w.l * beta.cos()]
        };
        match self.sigma_rule {
            SigmaRule::Identity => Matrix3::zeros(),
            SigmaRule::Orthogonal { row } => {
                let [a, b, e] = self.row(row, q);
                let [da, db, de] = drow(row);
                Matrix3::new(
                    db,
                    -da * e - a * de,
                    0.0,
                    -da,
                    -db * e - b * de,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                )
            }
            SigmaRule::Cross { a, b } => {
                let (ca, cb) = (v3(self.row(a, q)), v3(self.row(b, q)));
                let k = v3(drow(a)).cross(&cb) + ca.cross(&v3(drow(b)));
                Matrix3::new(k.x, 0.0, 0.0, k.y, 0.0, 0.0, k.z, 0.0, 0.0)
            }
        }
    }
}

/// Adds a (linear, angular) twist to column `c` of a 6-row matrix.
/// Chain joint j's axis in the world, from the frames of [`Wmm::frames`].
fn chain_axis(frames: &[Isometry3<f64>], joints: &[Joint], j: usize) -> Vector3<f64> {
    frames[2 + j].rotation * joints[j].axis.into_inner()
}

/// Chain joint j's origin in the world, from the frames of [`Wmm::frames`].
fn chain_origin(frames: &[Isometry3<f64>], j: usize) -> Vector3<f64> {
    frames[2 + j].translation.vector
}

fn add_twist(d: &mut DMatrix<f64>, c: usize, lin: Vector3<f64>, ang: Vector3<f64>) {
    for a in 0..3 {
        d[(a, c)] += lin[a];
        d[(3 + a, c)] += ang[a];
    }
}

/// η from the platform's twist ξ = (vx, vy, ω): the least-squares solution of Σ η = ξ (Σ is
/// 3 × δ, δ ≤ 3, of full column rank where the model holds) by the normal equations on the
/// stack; its first δ entries. `None` where Σ has lost its rank.
pub fn eta_from_twist(sigma: &DMatrix<f64>, xi: [f64; 3]) -> Option<[f64; 3]> {
    let d = sigma.ncols().min(3);
    // ΣᵀΣ padded with the identity beyond δ, and Σᵀξ.
    let mut m = nalgebra::Matrix3::<f64>::identity();
    let mut b = nalgebra::Vector3::<f64>::zeros();
    for i in 0..d {
        for j in 0..d {
            m[(i, j)] = (0..3).map(|r| sigma[(r, i)] * sigma[(r, j)]).sum();
        }
        b[i] = (0..3).map(|r| sigma[(r, i)] * xi[r]).sum();
    }
    let eta = m.cholesky()?.solve(&b);
    eta.iter()
        .all(|v| v.is_finite())
        .then(|| [eta[0], eta[1], eta[2]])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unicycle() -> Wmm {
        let src = include_str!("../../../examples/robots/unicycle_2r.ron");
        crate::files::robot::load(src).expect("the example robot loads")
    }

    /// A deterministic pseudo-random sequence (no dependency, reproducible).
    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    fn random_q(m: &Wmm, seed: &mut u64) -> Vec<f64> {
        (0..m.n()).map(|_| 3.0 * lcg(seed)).collect()
    }

    /// The tool frame at q + step q̇.
    fn tool_along(m: &Wmm, q: &[f64], qd: &nalgebra::DVector<f64>, step: f64) -> Isometry3<f64> {
        let moved: Vec<f64> = q.iter().zip(qd.iter()).map(|(a, b)| a + step * b).collect();
        m.ee_pose(&moved)
    }

    #[test]
    fn the_configuration_layout_has_named_parts() {
        for src in [
            include_str!("../../../examples/robots/unicycle_castor_6r.ron"),
            include_str!("../../../examples/robots/two_steer_1_2_2r.ron"),
        ] {
            let m = crate::files::robot::load(src).expect("loads");
            let q: Vec<f64> = (0..m.n()).map(|k| k as f64).collect();
            // q = [q_m; x, y, ϑ; φ; β_oc; β_c], each part where the accessors say.
            let (nm, nw) = (m.n_arm(), m.wheels.len());
            assert_eq!(m.arm_joints(&q), &q[..nm]);
            assert_eq!(
                m.planar_pose(&q),
                [nm as f64, nm as f64 + 1.0, nm as f64 + 2.0]
            );
            assert_eq!(q[m.heading_index()], m.planar_pose(&q)[2]);
            assert_eq!(m.wheel_angles(&q), &q[nm + 3..nm + 3 + nw]);
            assert_eq!(m.castor_angles(&q).len(), m.castors.len());
            assert_eq!(m.steering_angles(&q).len(), m.steerable.len());
            let parts = nm + 3 + nw + m.castors.len() + m.steerable.len();
            assert_eq!(parts, m.n());
            let mut r = q.clone();
            m.set_planar_pose(&mut r, [-1.0, -2.0, -3.0]);
            assert_eq!(m.planar_pose(&r), [-1.0, -2.0, -3.0]);
            assert_eq!(r[m.platform_range()], [-1.0, -2.0, -3.0]);
            assert_eq!(r[..nm], q[..nm]);
            assert_eq!(r[nm + 3..], q[nm + 3..]);
        }
    }

    #[test]
    fn the_platforms_twist_gives_back_eta_on_every_platform_type() {
        // (2,0), (3,0), (2,1), (1,1), (1,2): Σ(β) η solved back from ξ = Σ η, at random β.
        for src in [
            include_str!("../../../examples/robots/unicycle_2r.ron"),
            include_str!("../../../examples/robots/omni_mecanum_2r.ron"),
            include_str!("../../../examples/robots/unicycle_castor_6r.ron"),
            include_str!("../../../examples/robots/tricycle_2_1_2r.ron"),
            include_str!("../../../examples/robots/car_like_2r.ron"),
            include_str!("../../../examples/robots/two_steer_1_2_2r.ron"),
        ] {
            let m = crate::files::robot::load(src).expect("loads");
            let mut seed = 7;
            let mut sigma = DMatrix::zeros(3, m.delta_mob());
            for _ in 0..50 {
                let q = random_q(&m, &mut seed);
                m.sigma_into(&q, &mut sigma);
                let eta: Vec<f64> = (0..m.delta_mob()).map(|_| lcg(&mut seed)).collect();
                let xi = &sigma * nalgebra::DVector::from_column_slice(&eta);
                let back = eta_from_twist(&sigma, [xi[0], xi[1], xi[2]]).expect("full rank");
                for (a, b) in eta.iter().zip(back) {
                    assert!(
                        (a - b).abs() < 1e-12,
                        "{}: {eta:?} against {back:?}",
                        m.name
                    );
                }
            }
        }
        // Σ without its rank: refused, not solved.
        assert_eq!(eta_from_twist(&DMatrix::zeros(3, 2), [1.0, 0.0, 0.0]), None);
    }

    #[test]
    fn unicycle_has_two_mobility_inputs() {
        let m = unicycle();
        assert_eq!((m.n(), m.ndof(), m.delta_mob(), m.delta_st()), (7, 4, 2, 0));
        assert_eq!(m.campion, Campion::Unicycle);
        // Σ = [e_x, e_ϑ]: forward speed and turning rate.
        let sigma = m.sigma(&m.home);
        let expect = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        assert!((&sigma - expect).amax() < 1e-15, "{sigma}");
    }

    #[test]
    fn d_times_s_is_zero() {
        let m = unicycle();
        let mut seed = 7;
        for _ in 0..50 {
            let q = random_q(&m, &mut seed);
            let ds = m.d(&q) * m.s(&q);
            assert!(ds.amax() < 1e-12, "D S = {ds}");
        }
    }

    #[test]
    fn wheel_rates_match_the_worked_example() {
        // docs/conventions.md §2: r φ̇_left = v − lω, r φ̇_right = v + lω.
        let m = unicycle();
        let s = m.s(&m.home);
        let (v, w) = (0.4, 0.3);
        let qd = &s * nalgebra::DVector::from_vec(vec![0.0, 0.0, v, w]);
        let (l, r) = (0.25, 0.1);
        assert!((r * qd[5] - (v - l * w)).abs() < 1e-12);
        assert!((r * qd[6] - (v + l * w)).abs() < 1e-12);
    }

    #[test]
    fn jbar_matches_finite_differences_along_admissible_motions() {
        let m = unicycle();
        let mut seed = 11;
        for _ in 0..20 {
            let q = random_q(&m, &mut seed);
            let u: Vec<f64> = (0..m.ndof()).map(|_| lcg(&mut seed)).collect();
            let qd = m.s(&q) * nalgebra::DVector::from_vec(u.clone());
            let h = 1e-6;
            let (p, n) = (
                tool_along(&m, &q, &qd, h).translation.vector,
                tool_along(&m, &q, &qd, -h).translation.vector,
            );
            let fd = [(p[0] - n[0]) / (2.0 * h), (p[1] - n[1]) / (2.0 * h)];
            let an = m.jbar(&q) * nalgebra::DVector::from_vec(u);
            for k in 0..2 {
                let scale = an[k].abs().max(1.0);
                assert!(
                    (fd[k] - an[k]).abs() / scale < 1e-7,
                    "row {k}: fd {} vs {}",
                    fd[k],
                    an[k]
                );
            }
        }
    }

    #[test]
    fn every_operational_row_matches_finite_differences_of_the_tool_frame() {
        // The 6R robot on a castor platform (the paper's): position rows against the tool
        // point, angular rows against the log map of the tool's rotation, the yaw row against
        // the yaw; along admissible motions q̇ = S u, at random configurations, including ones
        // where the tool is turned by nearly a half turn from where it starts.
        let src = include_str!("../../../examples/robots/unicycle_castor_6r.ron");
        let m = crate::files::robot::load(src).expect("the example robot loads");
        let mut seed = 5;
        let mut yaw_checked = 0;
        for _ in 0..40 {
            let q = random_q(&m, &mut seed);
            let u: Vec<f64> = (0..m.ndof()).map(|_| lcg(&mut seed)).collect();
            let qd = m.s(&q) * nalgebra::DVector::from_vec(u.clone());
            let h = 1e-6;
            let (p, n) = (tool_along(&m, &q, &qd, h), tool_along(&m, &q, &qd, -h));
            let v = (p.translation.vector - n.translation.vector) / (2.0 * h);
            let w = orientation::rotation_error(&p.rotation, &n.rotation) / (2.0 * h);
            let yaw_rate =
                orientation::wrap(orientation::yaw(&p.rotation) - orientation::yaw(&n.rotation))
                    / (2.0 * h);
            let u = nalgebra::DVector::from_vec(u);
            for op in Operational::ALL {
                let an = m.op_jbar(&q, op) * &u;
                for (i, &r) in op.rows().iter().enumerate() {
                    let fd = match r {
                        0..3 => v[r],
                        YAW_RATE_ROW => yaw_rate,
                        _ => w[r - 3],
                    };
                    let x = m.ee_pose(&q).rotation.to_rotation_matrix();
                    // ψ is not differentiable where the tool's x axis is vertical.
                    if r == YAW_RATE_ROW && x.matrix()[(0, 0)].hypot(x.matrix()[(1, 0)]) < 0.2 {
                        continue;
                    }
                    yaw_checked += usize::from(r == YAW_RATE_ROW);
                    let scale = an[i].abs().max(1.0);
                    assert!(
                        (fd - an[i]).abs() / scale < 1e-6,
                        "{} row {r}: fd {fd} vs {}",
                        op.name(),
                        an[i]
                    );
                }
            }
        }
        assert!(yaw_checked > 20, "{yaw_checked}");
    }

    #[test]
    fn planar_2r_forward_kinematics_by_hand() {
        let m = unicycle();
        let (q1, q2) = (0.3_f64, 1.2_f64);
        let (x, y, th) = (0.5_f64, -0.2_f64, 0.7_f64);
        let q = [q1, q2, x, y, th, 0.0, 0.0];
        // Arm base 0.1 m ahead of the platform centre, links 0.5 m and 0.4 m.
        let local = [
            0.1 + 0.5 * q1.cos() + 0.4 * (q1 + q2).cos(),
            0.5 * q1.sin() + 0.4 * (q1 + q2).sin(),
        ];
        let expect = [
            x + th.cos() * local[0] - th.sin() * local[1],
            y + th.sin() * local[0] + th.cos() * local[1],
        ];
        let got = m.ee_planar(&q);
        assert!((got[0] - expect[0]).abs() < 1e-12 && (got[1] - expect[1]).abs() < 1e-12);
        assert!((m.ee_pose(&q).translation.z - 0.3).abs() < 1e-12);
    }

    fn wheel(kind: WheelKind, l: f64, alpha: f64, beta: f64) -> Wheel {
        Wheel {
            name: String::new(),
            kind,
            l,
            alpha,
            beta,
            r: 0.1,
            spin_inertia: 0.0,
            steer_inertia: 0.0,
            actuated: true,
            steer_actuated: true,
        }
    }

    #[test]
    fn joint_transform_is_placement_times_motion() {
        let m = unicycle();
        for joint in &m.arm.joints {
            for kind in [JointKind::Revolute, JointKind::Prismatic] {
                let j = Joint {
                    kind,
                    placement: mdh(0.4, 0.2, -0.3, 0.1),
                    ..joint.clone()
                };
                let (a, b) = (j.transform(0.7), j.placement * j.motion(0.7));
                assert!((a.to_homogeneous() - b.to_homogeneous()).amax() < 1e-15);
            }
        }
    }

    #[test]
    fn rows_share_trigonometry_but_not_results() {
        for kind in [
            WheelKind::Fixed,
            WheelKind::Steerable,
            WheelKind::Castor { d: 0.07 },
            WheelKind::Swedish { gamma: 0.6 },
        ] {
            let w = wheel(kind, 0.3, 0.8, 0.0);
            for beta in [-2.0, 0.0, 0.4, 3.0] {
                let rows = w.rows(beta);
                assert_eq!((rows.rolling, rows.j2), w.rolling(beta));
                assert_eq!(rows.no_skid, w.no_skid(beta));
            }
        }
    }

    #[test]
    fn wheel_sets_that_are_not_campion_types_are_rejected() {
        use std::f64::consts::{FRAC_PI_2, PI};
        let axle = [
            wheel(WheelKind::Fixed, 0.25, FRAC_PI_2, 0.0),
            wheel(WheelKind::Fixed, 0.25, -FRAC_PI_2, PI),
        ];
        // A sideways fixed wheel at the front and a lengthwise one at the rear: nothing moves.
        let mut immobile = axle.to_vec();
        immobile.push(wheel(WheelKind::Fixed, 0.3, 0.0, 0.0));
        immobile.push(wheel(WheelKind::Fixed, 0.3, PI, FRAC_PI_2));
        assert!(matches!(
            classify(&immobile),
            Err(ModelError::Immobile { rank: 3, ref why }) if why.contains("do not all pass through one point")
        ));
        // A sideways fixed wheel at the front: the platform can only spin about its centre.
        let mut pivot = axle.to_vec();
        pivot.push(wheel(WheelKind::Fixed, 0.3, 0.0, 0.0));
        assert!(matches!(
            classify(&pivot),
            Err(ModelError::NotCampion {
                delta_mob: 1,
                delta_st: 0,
                ..
            })
        ));
        // A fixed axle with two steerable wheels: over-constrained.
        let mut two = axle.to_vec();
        two.push(wheel(WheelKind::Steerable, 0.5, 0.3, FRAC_PI_2));
        two.push(wheel(WheelKind::Steerable, 0.5, -0.3, FRAC_PI_2));
        assert!(classify(&two).is_err());
        // Four independently steered wheels at the corners: the cause, by name.
        let corners: Vec<Wheel> = [0.7f64, -0.7, 2.4, -2.4]
            .iter()
            .enumerate()
            .map(|(k, &alpha)| {
                let mut w = wheel(WheelKind::Steerable, 0.4, alpha, 0.3 * k as f64);
                w.name = format!("w{k}");
                w
            })
            .collect();
        let e = classify(&corners).expect_err("four steered wheels");
        let text = e.to_string();
        assert!(
            text.contains("4 steerable wheels (`w0`, `w1`, `w2`, `w3`)")
                && text.contains("at most two"),
            "{text}"
        );
        // Two parallel fixed axles, one behind the other: not 'meeting in one point'.
        let parallel = [
            wheel(WheelKind::Fixed, 0.25, FRAC_PI_2, 0.0),
            wheel(WheelKind::Fixed, 0.25, -FRAC_PI_2, PI),
            {
                // 0.4 m behind: a wheel at (−0.4, 0.25) rolling along x.
                let (x, y) = (-0.4f64, 0.25f64);
                wheel(
                    WheelKind::Fixed,
                    x.hypot(y),
                    y.atan2(x),
                    FRAC_PI_2 - y.atan2(x),
                )
            },
        ];
        let text = classify(&parallel).expect_err("two axles").to_string();
        assert!(text.contains("if they are parallel"), "{text}");
        // Castors and Swedish wheels alone: omnidirectional.
        let omni = [
            wheel(WheelKind::Castor { d: 0.05 }, 0.3, 0.0, 0.0),
            wheel(WheelKind::Swedish { gamma: 0.7 }, 0.3, 2.0, 0.0),
        ];
        assert_eq!(classify(&omni).map(|c| c.0), Ok(Campion::Omnidirectional));
    }
}
