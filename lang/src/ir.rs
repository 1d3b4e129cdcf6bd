//! The mission as plain data (serde), in SI units: what the runtime executes. No spans, no
//! syntax: the runtime never sees the AST.

use serde::{Deserialize, Serialize};

/// Index of a state in [`Mission::states`].
pub type StateId = usize;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mission {
    pub name: String,
    /// The robot file as written in the mission (relative to the mission file).
    pub robot: String,
    /// Operational control period, s.
    pub period_s: f64,
    /// The state the mission starts in: the first task.
    pub initial: StateId,
    pub states: Vec<State>,
    /// The mission's parameters as resolved (defaults and `--set` overrides), in order.
    pub params: Vec<Param>,
    /// How redundancy is resolved: the weighting W of the pseudo-inverse.
    pub weight: Weight,
    /// The scene file as written (relative to the mission file), if any.
    pub scene: Option<String>,
    pub control: Control,
    pub operational: Operational,
    /// Low-level velocity loop period, s (`None`: the backend's default).
    pub actuator_period_s: Option<f64>,
    /// Default blend time of a constraint switch, s.
    pub blend_s: f64,
    /// The velocity-adaptation rule: slow the operational trajectory down while α_s is below
    /// this threshold (`None`: never).
    pub slow_down_alpha: Option<f64>,
    /// Or while the redundancy ratio ‖c_red‖/‖c₀‖ (the share of the constraint's motion the
    /// task leaves it) is below this threshold: `slow_down when redundancy < R`.
    #[serde(default)]
    pub slow_down_redundancy: Option<f64>,
    pub alpha_max: AlphaMax,
    /// The arbitration's hysteresis between candidates (`takeover`): a candidate takes over
    /// from the active constraint when its criticality exceeds the active one's by this margin
    /// (in hysteresis bands)...
    #[serde(default = "default_takeover_margin")]
    pub takeover_margin: f64,
    /// ... or has exceeded it for this long, s (`None`: the blend time of the newcomer).
    #[serde(default)]
    pub takeover_dwell_s: Option<f64>,
    /// The force above which the tool is in contact (`contact at F`), N (`None`: the robot
    /// file's `contact_threshold`, else [`DEFAULT_CONTACT_THRESHOLD_N`]).
    #[serde(default)]
    pub contact_threshold_n: Option<f64>,
    /// The secondary constraints, in the order written.
    pub constraints: Vec<Constraint>,
}

/// The contact threshold when neither the mission nor the robot file gives one, N.
pub const DEFAULT_CONTACT_THRESHOLD_N: f64 = 1.0;

/// When a run has no other limit: ten minutes of mission time.
pub const DEFAULT_MAX_TIME_S: f64 = 600.0;

impl Mission {
    /// Whether some guard compares `sensor`.
    pub fn reads(&self, sensor: Sensor) -> bool {
        self.states.iter().any(|s| {
            let StateKind::Task(t) = &s.kind else {
                return false;
            };
            t.transitions.iter().any(|tr| {
                let mut stack = vec![&tr.guard];
                while let Some(g) = stack.pop() {
                    match g {
                        Guard::Compare { sensor: s, .. } if *s == sensor => return true,
                        Guard::Not(inner) => stack.push(inner),
                        Guard::And(v) | Guard::Or(v) => stack.extend(v),
                        _ => {}
                    }
                }
                false
            })
        })
    }

    /// Whether the mission is about the robot's stability or grip: a guard reads a margin, a
    /// constraint is `tip_over`, or a task carries a payload. The simulator then stops a run
    /// whose robot tips over or slips (a mission that says nothing of them runs as before).
    pub fn watches_ground(&self) -> bool {
        self.reads(Sensor::TipMargin)
            || self.reads(Sensor::SlipMargin)
            || self
                .constraints
                .iter()
                .any(|c| matches!(c.potential, Potential::TipOver | Potential::Slip))
            || self.states.iter().any(|s| {
                matches!(&s.kind, StateKind::Task(t) if t.carry.is_some_and(|p| p.mass_kg > 0.0))
            })
    }

    /// The run's default time limit, s: the sum of its tasks' timeouts (each task's largest
    /// `on elapsed > T`, alone or as an alternative of an `or`), or [`DEFAULT_MAX_TIME_S`] when a task has
    /// none. A mission that visits each task once ends within it; one that cycles is stopped.
    pub fn default_max_time_s(&self) -> f64 {
        let mut sum = 0.0;
        for s in &self.states {
            let StateKind::Task(t) = &s.kind else {
                continue;
            };
            fn elapsed(g: &Guard) -> Option<f64> {
                match g {
                    Guard::Compare {
                        sensor: Sensor::Elapsed,
                        cmp: Cmp::Gt | Cmp::Ge,
                        value,
                    } => Some(*value),
                    Guard::Or(v) => v.iter().filter_map(elapsed).reduce(f64::min),
                    _ => None,
                }
            }
            let timeout = t
                .transitions
                .iter()
                .filter_map(|tr| elapsed(&tr.guard).map(|v| v + tr.hold_s.unwrap_or(0.0)))
                .fold(None, |a: Option<f64>, v| Some(a.map_or(v, |a| a.max(v))));
            match timeout {
                Some(v) => sum += v,
                None => return DEFAULT_MAX_TIME_S,
            }
        }
        // A tick past the last timeout, so that the mission's own abort fires first.
        sum + 1.0
    }
}

/// Default blend time, s, when the mission gives none.
pub const DEFAULT_BLEND_S: f64 = 0.5;
/// Default takeover margin between candidates, in hysteresis bands (`takeover margin`).
pub const DEFAULT_TAKEOVER_MARGIN: f64 = 0.5;

fn default_takeover_margin() -> f64 {
    DEFAULT_TAKEOVER_MARGIN
}

fn one() -> f64 {
    1.0
}
/// Default gain of a constraint's potential.
pub const DEFAULT_GAIN: f64 = 1.0;
/// Default PI gains of the force loop: m/s per N, m/s per N·s.
pub const DEFAULT_FORCE_KP: f64 = 0.004;
pub const DEFAULT_FORCE_KI: f64 = 0.02;

/// What the control computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Control {
    /// Velocities u (c = u, E = B̄).
    #[default]
    Kinematic,
    /// Torques Γ̄ by computed torque (E = B̄ᵀ⋆).
    Torque,
}

/// The operational coordinates ξ of the end-effector.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Operational {
    /// (x, y) in the world frame.
    #[default]
    Planar,
    /// (x, y, z).
    Position,
    /// (x, y, z, yaw).
    PositionYaw,
    /// (x, y, z, roll, pitch, yaw).
    Pose,
}

/// The row of `position_yaw`'s yaw ψ = atan2(R₁₀, R₀₀): not a row of the twist but its rate
/// ψ̇ = c(R) · ω, the tool's angular velocity converted (`runtime::model::orientation`).
pub const YAW_RATE_ROW: usize = 6;

impl Operational {
    pub const ALL: [Operational; 4] = [
        Operational::Planar,
        Operational::Position,
        Operational::PositionYaw,
        Operational::Pose,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Operational::Planar => "planar",
            Operational::Position => "position",
            Operational::PositionYaw => "position_yaw",
            Operational::Pose => "pose",
        }
    }

    /// The rows of the 6-row twist (linear velocity, then angular velocity of the tool, world
    /// frame) that these coordinates keep: the rows of the geometric Jacobian they use;
    /// [`YAW_RATE_ROW`] is the yaw's rate, a combination of the angular rows.
    pub fn rows(self) -> &'static [usize] {
        match self {
            Operational::Planar => &[0, 1],
            Operational::Position => &[0, 1, 2],
            Operational::PositionYaw => &[0, 1, 2, YAW_RATE_ROW],
            Operational::Pose => &[0, 1, 2, 3, 4, 5],
        }
    }

    /// The number of coordinates m.
    pub fn dim(self) -> usize {
        match self {
            Operational::Planar => 2,
            Operational::Position => 3,
            Operational::PositionYaw => 4,
            Operational::Pose => 6,
        }
    }

    /// Whether the orientation (or its yaw) is controlled.
    pub fn has_orientation(self) -> bool {
        self.dim() > self.lengths()
    }

    /// How many of the coordinates are lengths (the rest are angles).
    pub fn lengths(self) -> usize {
        match self {
            Operational::Planar => 2,
            _ => 3,
        }
    }
}

/// The bound α_s,max of the redundancy term's scale.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum AlphaMax {
    Value(f64),
    /// Chosen each tick by Armijo's rule on the potential.
    Armijo,
}

impl Default for AlphaMax {
    fn default() -> Self {
        AlphaMax::Value(1.0)
    }
}

/// A secondary constraint: a potential with its gain and arbitration thresholds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Constraint {
    pub name: String,
    pub potential: Potential,
    pub gain: f64,
    /// Becomes a candidate when its indicator crosses this.
    pub activate: Option<Threshold>,
    /// Stops being one when its indicator crosses this (the other side: hysteresis).
    pub release: Option<Threshold>,
    /// Blend time when switching to this constraint, s (`None`: the mission's).
    pub blend_s: Option<f64>,
    /// Its takeover margin and dwell as the newcomer (`None`: the mission's).
    #[serde(default)]
    pub takeover_margin: Option<f64>,
    #[serde(default)]
    pub takeover_dwell_s: Option<f64>,
    /// The on-line set-point filter's static gain K_f while it is active (1: the operator's
    /// speed, bounded).
    #[serde(default = "one")]
    pub filter_gain: f64,
    /// Active when no other constraint is.
    pub default: bool,
    /// Never preempted: acts whenever it is a candidate (within its thresholds), above the
    /// one active constraint of the arbitration, which acts in its null space.
    #[serde(default)]
    pub always: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Potential {
    /// Distance from the obstacles to the platform's footprint or to the arm's links.
    ObstacleDistance { body: Body },
    /// Bowl-shaped, maximal at the limits, over the named joints (all arm joints if empty).
    JointLimits { joints: Vec<String> },
    /// Singularity avoidance by √det(J̄J̄ᵀ).
    Manipulability,
    /// Maximise nᵀR(q)n for the normal n.
    ImpactReduction { normal: Direction },
    /// Keep the whole robot's centre of mass (the payload's with it) away from the edges of the
    /// support polygon: the tip-over margin at rest.
    TipOver,
    /// Keep the wheels' loads where their tangential forces need them: the slip margins with
    /// the last measured forces held.
    Slip,
}

impl Potential {
    /// The indicator of criticality the thresholds compare.
    pub fn indicator(&self) -> Sensor {
        match self {
            Potential::ObstacleDistance { .. } => Sensor::Distance,
            Potential::JointLimits { .. } => Sensor::Margin,
            Potential::Manipulability => Sensor::Manipulability,
            Potential::ImpactReduction { .. } => Sensor::SurfaceDistance,
            Potential::TipOver => Sensor::TipMargin,
            Potential::Slip => Sensor::SlipMargin,
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            Potential::ObstacleDistance { .. } => "obstacle_distance",
            Potential::JointLimits { .. } => "joint_limits",
            Potential::Manipulability => "manipulability",
            Potential::ImpactReduction { .. } => "impact_reduction",
            Potential::TipOver => "tip_over",
            Potential::Slip => "slip",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Body {
    Platform,
    Arm,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Direction {
    /// The normal of a scene surface, pointing out of it.
    Surface(String),
    /// A unit vector in the world frame (3 components; z = 0 when written with 2).
    Vector([f64; 3]),
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Threshold {
    pub cmp: Cmp,
    /// SI value.
    pub value: f64,
}

/// The weighting W of J̄⋆ = W⁻¹J̄ᵀ(J̄W⁻¹J̄ᵀ)⁻¹.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Weight {
    /// W = I: the minimum-norm solution (default).
    #[default]
    Identity,
    /// W = Ā(q), the reduced inertia: the kinetic-energy-minimising solution.
    Inertia,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Param {
    pub name: String,
    /// SI value.
    pub value: f64,
    /// As written (the default, or the override).
    pub text: String,
    pub overridden: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct State {
    pub name: String,
    pub kind: StateKind,
}

// A mission has a handful of states, lowered once: a boxed task would buy nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum StateKind {
    Task(Task),
    Final { outcome: Outcome },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Outcome {
    Success,
    Failure,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Task {
    /// `None`: hold the end-effector where the task began.
    pub motion: Option<Motion>,
    /// Hybrid force/velocity: the normal force set-point (with `motion` tangential).
    pub push: Option<Push>,
    /// Constraints this task forces into the arbitration (indices into `Mission::constraints`).
    pub uses: Vec<Use>,
    /// Constraints never active in this task.
    pub ignores: Vec<usize>,
    /// What the tool carries from this task on (`None`: what it carried before).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub carry: Option<Payload>,
    /// Tried in order each tick; the first whose guard holds fires.
    pub transitions: Vec<Transition>,
}

/// A payload at the tool: its mass (0: nothing) and its centre of mass in the tool frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Payload {
    pub mass_kg: f64,
    pub com_m: [f64; 3],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Motion {
    /// Straight segments from where the task begins through `via` to `target` (operational
    /// coordinates, SI), each a rest-to-rest trapezoidal profile.
    MoveTo {
        via: Vec<Vec<f64>>,
        target: Vec<f64>,
        profile: Trapezoid,
    },
    /// Along the tangent of a scene surface by a signed distance, m.
    Tangent {
        surface: String,
        distance_m: f64,
        profile: Trapezoid,
    },
    /// Keep the end-effector where the task began.
    Hold,
    /// An on-line set-point from a recorded input, filtered within the bounds.
    Teleop { source: String, limits: Trapezoid },
}

/// Push along a surface's normal with a force set-point, by a PI loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Push {
    pub force_n: f64,
    pub surface: String,
    pub kp: f64,
    pub ki: f64,
}

/// A constraint a task puts into the arbitration, optionally only near a surface.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Use {
    pub constraint: usize,
    /// (distance, m; surface): from when the end-effector comes within that distance ...
    pub within: Option<(f64, String)>,
    /// ... until it is farther than this, m (`release D`; by default
    /// [`USE_RELEASE_FACTOR`] times the `within` distance).
    #[serde(default)]
    pub release_m: Option<f64>,
}

/// A `use … within D of S` without `release` ends beyond this many times D.
pub const USE_RELEASE_FACTOR: f64 = 1.25;

/// Trapezoidal velocity profile bounds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Trapezoid {
    pub vmax_mps: f64,
    pub amax_mps2: f64,
    /// The tool's angular speed and acceleration bounds, rad/s and rad/s² (`None`: the
    /// runtime's defaults).
    pub angular: Option<(f64, f64)>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Transition {
    pub guard: Guard,
    /// The guard must hold this long without a break before the transition fires, s.
    pub hold_s: Option<f64>,
    pub target: StateId,
    /// The guard as the user wrote it (normalised spacing), for traces.
    pub text: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Guard {
    /// The task's motion has finished and the end-effector is at its target.
    Done,
    /// The end-effector is in contact: the measured force exceeds the contact threshold.
    Contact,
    /// A sensor compared with a value in SI units.
    Compare {
        sensor: Sensor,
        cmp: Cmp,
        value: f64,
    },
    /// A named signal from the backend compared with a plain number.
    Signal {
        name: String,
        cmp: Cmp,
        value: f64,
    },
    Not(Box<Guard>),
    And(Vec<Guard>),
    Or(Vec<Guard>),
}

/// What a guard can read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Sensor {
    /// Time since the task was entered, s.
    Elapsed,
    /// Distance from the end-effector to the current motion's target (or to where the task
    /// began, for a task without motion), m: the position part of the operational error.
    Error,
    /// Distance from the end-effector to its current set-point (the trajectory's point of
    /// this tick; under `push`, along the surface only), m: a tracking watchdog's reading.
    TrackingError,
    /// The angle between the tool's orientation and its set-point's (the rotation vector's
    /// norm under `pose`, the yaw's difference under `position_yaw`), rad.
    OrientationError,
    /// Manipulability √det(J̄J̄ᵀ) of the operational coordinates.
    Manipulability,
    /// Magnitude of the end-effector force, N.
    Force,
    /// Distance from the nearest known obstacle to the platform's footprint, m.
    Distance,
    /// Smallest distance of an arm joint to one of its limits, rad.
    Margin,
    /// The scale α_s of the redundancy term.
    Alpha,
    /// Distance from the end-effector to the nearest scene surface, m (the impact-reduction
    /// indicator; not a guard).
    SurfaceDistance,
    /// The zero-moment point's signed distance to the support polygon's edges, m (positive
    /// inside; the robot tips past 0).
    TipMargin,
    /// The platform's slip margin: its wheels' smallest 1 − |f_t| / (μ N) (a plain number; a
    /// wheel slides past 0).
    SlipMargin,
}

impl Sensor {
    /// The name a mission uses, and the key of the value in traces.
    pub fn name(self) -> &'static str {
        match self {
            Sensor::Elapsed => "elapsed",
            Sensor::Error => "error",
            Sensor::TrackingError => "tracking_error",
            Sensor::OrientationError => "orientation_error",
            Sensor::Manipulability => "manipulability",
            Sensor::Force => "force",
            Sensor::Distance => "distance",
            Sensor::Margin => "margin",
            Sensor::Alpha => "alpha",
            Sensor::SurfaceDistance => "surface_distance",
            Sensor::TipMargin => "tip_margin",
            Sensor::SlipMargin => "slip_margin",
        }
    }

    /// The name of its value with its SI unit, as events and traces record it: `distance_m`,
    /// `margin_rad`, `manipulability`.
    pub fn key(self) -> &'static str {
        match self {
            Sensor::Elapsed => "elapsed_s",
            Sensor::Error => "error_m",
            Sensor::TrackingError => "tracking_error_m",
            Sensor::OrientationError => "orientation_error_rad",
            Sensor::Manipulability => "manipulability",
            Sensor::Margin => "margin_rad",
            Sensor::Force => "force_n",
            Sensor::Distance => "distance_m",
            Sensor::Alpha => "alpha",
            Sensor::SurfaceDistance => "surface_distance_m",
            Sensor::TipMargin => "tip_margin_m",
            Sensor::SlipMargin => "slip_margin",
        }
    }

    /// What guards can read.
    pub const ALL: [Sensor; 12] = [
        Sensor::Elapsed,
        Sensor::Error,
        Sensor::TrackingError,
        Sensor::OrientationError,
        Sensor::Manipulability,
        Sensor::Force,
        Sensor::Distance,
        Sensor::Margin,
        Sensor::Alpha,
        Sensor::SurfaceDistance,
        Sensor::TipMargin,
        Sensor::SlipMargin,
    ];
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Cmp {
    Lt,
    Le,
    Gt,
    Ge,
}

impl Cmp {
    pub fn as_str(self) -> &'static str {
        match self {
            Cmp::Lt => "<",
            Cmp::Le => "<=",
            Cmp::Gt => ">",
            Cmp::Ge => ">=",
        }
    }

    pub fn holds(self, lhs: f64, rhs: f64) -> bool {
        match self {
            Cmp::Lt => lhs < rhs,
            Cmp::Le => lhs <= rhs,
            Cmp::Gt => lhs > rhs,
            Cmp::Ge => lhs >= rhs,
        }
    }
}
