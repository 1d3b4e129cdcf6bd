//! What a run records: events (with their causes) and per-tick samples, the [`TraceSink`] they
//! go to, the MCAP writer, and the text timeline that snapshot tests compare.

pub mod foxglove;
pub mod metadata;
pub mod named;
pub mod proto;
pub mod read;
pub mod timeline;
pub mod wire;

pub use timeline::{RunSummary, event_line, timeline};
pub mod mcap;

use serde::{Deserialize, Serialize};

pub use wmm_lang::ir::Outcome;

/// Something that happened, at mission time `t` (s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Event {
    #[serde(deserialize_with = "nullable_f64")]
    pub t: f64,
    #[serde(flatten)]
    pub kind: EventKind,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum EventKind {
    /// The executor entered a state (a task or a final state).
    Entered {
        state: String,
        from: Option<String>,
        reason: Reason,
    },
    /// The pseudo-inverse started (λ > 0) or stopped damping near a singularity.
    Damping {
        active: bool,
        #[serde(deserialize_with = "nullable_f64")]
        lambda: f64,
        task: String,
    },
    /// The run ended: in a final state, or at the time limit.
    Ended { outcome: RunOutcome, state: String },
    /// The arbitration switched the active constraint (`None`: no constraint), with the new
    /// constraint's indicator and the blend time over which the potentials are blended.
    Constraint {
        from: Option<String>,
        to: Option<String>,
        #[serde(deserialize_with = "nullable_f64")]
        indicator: f64,
        #[serde(deserialize_with = "nullable_f64")]
        blend_s: f64,
        task: String,
        /// What the new constraint's indicator measures, as guard values are named
        /// (`ir::Sensor::key`: `distance_m`, `margin_rad`, …); empty for none (and in traces
        /// written before it was recorded).
        #[serde(default)]
        measure: String,
        /// An `always` constraint turning on (`to`) or off (`from`), above the arbitration.
        #[serde(default)]
        always: bool,
    },
    /// The operational command started (or stopped) being scaled to fit the actuator limits:
    /// `scale` is the scale at the start, and at the stop the least one of the episode.
    Saturation {
        active: bool,
        #[serde(deserialize_with = "nullable_f64")]
        scale: f64,
        task: String,
    },
    /// The safety layer started (or stopped) bounding the command: what bounded it (a joint's
    /// position or velocity limit, the platform's or the arm's clearance from an obstacle) and
    /// how far it held the command back (the allowed rate over the commanded one along the
    /// bound): at the start this tick's, at the stop the least of the episode with what
    /// bounded it then.
    Safety {
        active: bool,
        bound: String,
        #[serde(deserialize_with = "nullable_f64")]
        scale: f64,
        task: String,
    },
    /// The trajectory started (or stopped) being slowed in time because α_s is below the
    /// `slow_down` threshold.
    SlowDown {
        active: bool,
        #[serde(deserialize_with = "nullable_f64")]
        alpha: f64,
        task: String,
        /// The redundancy ratio, when the mission slows down on it
        /// (`slow_down when redundancy < R`).
        #[serde(default)]
        redundancy: Option<f64>,
    },
    /// A steering singularity started (or ended): the wanted motion's centre of rotation
    /// within reach of steerable wheel `wheel`'s steering axis (`value` its distance, m), or,
    /// `wheel` empty, Σ(β_c) near its singular configuration, the two steering axles nearly in
    /// line (`value` the sine of their rows' angle). The steering holds the wheel, or stops
    /// turning towards the configuration, meanwhile.
    Steering {
        active: bool,
        wheel: String,
        #[serde(deserialize_with = "nullable_f64")]
        value: f64,
        task: String,
    },
    /// An obstacle became known to the controller, at this distance from the footprint (m).
    Obstacle {
        name: String,
        #[serde(deserialize_with = "nullable_f64")]
        distance: f64,
    },
    /// Two bodies overlapped (the robot's with the scene's or its own): which, where (world,
    /// m), how deep (m). The run then ends as a fault with the robot stopped.
    Collision {
        a: String,
        b: String,
        at: [f64; 3],
        depth: f64,
        task: String,
    },
    /// The robot's backend failed (a lost link, a stale, non-finite or out-of-range
    /// observation, a late cycle): the robot was stopped.
    Fault {
        reason: String,
        task: String,
        /// Whether the robot confirmed the stop (a lost link cannot; the robot's watchdog
        /// stops it then).
        stopped: bool,
    },
}

/// Why a state was entered, with the values that made it so.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "cause", rename_all = "snake_case")]
pub enum Reason {
    Start,
    /// A transition's guard held: as written, with the values it read.
    Guard {
        guard: String,
        #[serde(deserialize_with = "nullable_pairs")]
        values: Vec<(String, f64)>,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunOutcome {
    Success,
    Failure,
    /// No final state was reached within the run's time limit.
    TimedOut,
    /// The run was interrupted (Ctrl-C): the robot was stopped, the trace finished.
    Interrupted,
    /// The robot's link or its readings failed (see the `fault` event): the robot was
    /// stopped, the trace finished.
    Fault,
}

impl From<Outcome> for RunOutcome {
    fn from(o: Outcome) -> Self {
        match o {
            Outcome::Success => RunOutcome::Success,
            Outcome::Failure => RunOutcome::Failure,
        }
    }
}

/// The state of one control tick. The run loop reuses one value: no allocation per tick.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Mission time, s.
    #[serde(deserialize_with = "nullable_f64")]
    pub t: f64,
    /// The current state's name.
    pub state: String,
    /// Full configuration [q_m, x, y, ϑ, φ].
    #[serde(deserialize_with = "nullable_vec")]
    pub q: Vec<f64>,
    /// Control inputs [u_m, η] commanded this tick.
    #[serde(deserialize_with = "nullable_vec")]
    pub u: Vec<f64>,
    /// The tool's operational coordinates, as the mission writes them: x, y (, z (, yaw | ,
    /// roll, pitch, yaw)), m and rad.
    #[serde(deserialize_with = "nullable_vec")]
    pub xi: Vec<f64>,
    /// The set-point in the same coordinates.
    #[serde(deserialize_with = "nullable_vec")]
    pub xi_ref: Vec<f64>,
    /// The set-point's operational rates: velocity, m/s, then angular velocity (world frame,
    /// rad/s) under `pose` or the yaw rate under `position_yaw`.
    #[serde(deserialize_with = "nullable_vec")]
    pub xi_dot_ref: Vec<f64>,
    /// The operational error the controller acts on: position (m), then the orientation's
    /// rotation vector (world frame, rad) or the yaw's (wrapped).
    #[serde(default, deserialize_with = "nullable_vec")]
    pub error: Vec<f64>,
    /// Damping of the pseudo-inverse (0: exact).
    #[serde(deserialize_with = "nullable_f64")]
    pub lambda: f64,
    /// The active constraint ("" for none).
    pub constraint: String,
    /// β of the constraint blend in progress (1: none).
    #[serde(deserialize_with = "nullable_f64")]
    pub blend: f64,
    /// The scale α_s of the redundancy term.
    #[serde(deserialize_with = "nullable_f64")]
    pub alpha: f64,
    /// The factor the operational command was scaled by to fit the actuator limits (1: none).
    #[serde(deserialize_with = "nullable_f64")]
    pub scale: f64,
    /// The rate of the trajectory's time (1: as planned; < 1: slowed down).
    #[serde(deserialize_with = "nullable_f64")]
    pub time_scale: f64,
    /// The force the environment applies to the end-effector, world frame, N (0 without a
    /// sensor).
    #[serde(deserialize_with = "nullable_3")]
    pub force: [f64; 3],
    /// Under `control torque`: the actuator torques commanded (N·m), `u` being the measured
    /// input velocities; empty otherwise.
    #[serde(deserialize_with = "nullable_vec")]
    pub torque: Vec<f64>,
    /// Each constraint's indicator this tick, in the mission's order (SI units; ∞ or NaN,
    /// written as JSON `null`, where there is nothing to measure).
    #[serde(deserialize_with = "nullable_vec")]
    pub indicators: Vec<f64>,
    /// A remote robot's link: from the command to its observation, s (NaN, written `null`,
    /// on a local backend).
    #[serde(default = "nan", deserialize_with = "nullable_f64")]
    pub latency_s: f64,
    /// A remote robot's cycle: between two observations' arrivals, s (NaN on a local backend).
    #[serde(default = "nan", deserialize_with = "nullable_f64")]
    pub cycle_s: f64,
    /// On the simulator, the ground truth beside the estimate: the platform's true pose (x, y,
    /// ϑ; `q` holds the odometry's) and the largest true contact force over the period,
    /// sampled at every integration step (world, N; `force` is what the sensor gave the
    /// controller). Empty on a real robot.
    #[serde(default, deserialize_with = "nullable_vec")]
    pub true_pose: Vec<f64>,
    #[serde(default, deserialize_with = "nullable_vec")]
    pub force_peak: Vec<f64>,
    /// The tip-over margin (the ZMP's signed distance to the support polygon's edges, m) and
    /// the platform's slip margin this tick, where the run measured them (a guard reads them:
    /// [`crate::dynamics::stability`]); absent otherwise, and in traces before them. A slip
    /// margin the robot cannot have (no wheel's μ) is written `null` and read back as absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tip_margin_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slip_margin: Option<f64>,
}

fn nan() -> f64 {
    f64::NAN
}

/// JSON has no ∞ or NaN: serde_json writes them as `null`; read `null` back as NaN, in every
/// number of a sample and of an event (traces of every version: a NaN could reach any of them).
fn nullable_f64<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

fn nullable_3<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
    Ok(<[Option<f64>; 3]>::deserialize(d)?.map(|x| x.unwrap_or(f64::NAN)))
}

fn nullable_pairs<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<(String, f64)>, D::Error> {
    Ok(Vec::<(String, Option<f64>)>::deserialize(d)?
        .into_iter()
        .map(|(k, x)| (k, x.unwrap_or(f64::NAN)))
        .collect())
}

fn nullable_vec<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    Ok(Vec::<Option<f64>>::deserialize(d)?
        .into_iter()
        .map(|x| x.unwrap_or(f64::NAN))
        .collect())
}

/// Where a run's trace goes. Implementations write a file, keep a summary, or both.
pub trait TraceSink {
    fn event(&mut self, event: &Event) -> Result<(), TraceError>;
    fn sample(&mut self, sample: &Sample) -> Result<(), TraceError>;
}

/// A sink that records nothing.
#[derive(Debug, Default)]
pub struct NoTrace;

impl TraceSink for NoTrace {
    fn event(&mut self, _: &Event) -> Result<(), TraceError> {
        Ok(())
    }
    fn sample(&mut self, _: &Sample) -> Result<(), TraceError> {
        Ok(())
    }
}

/// Writing a trace failed.
#[derive(Debug)]
pub struct TraceError(pub String);

impl std::fmt::Display for TraceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "cannot write the trace: {}", self.0)
    }
}

impl std::error::Error for TraceError {}
