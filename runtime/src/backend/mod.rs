//! Robot backends: what the runtime commands and observes. One trait for the ideal kinematic
//! robot (`kinematic`), the dynamic simulator (`sim`) and remote robots (`remote`).

use std::fmt;

pub mod collision;
pub mod guard;
pub mod kinematic;
pub mod remote;
pub mod ros2;
pub mod sim;
pub mod stiff;

pub use kinematic::Kinematic;

/// A robot the runtime can drive: it reports its configuration and takes control inputs u
/// (`ndof` values) held for a period. Time is the caller's: a backend never reads a clock.
pub trait Backend {
    /// A short name for traces: `kinematic`, `sim`, `tcp://...`.
    fn name(&self) -> String;
    /// Writes the current full configuration q (n values) into `q`.
    fn observe(&mut self, q: &mut [f64]) -> Result<(), BackendError>;
    /// Applies the control inputs `u` for `dt` seconds.
    fn apply(&mut self, u: &[f64], dt: f64) -> Result<(), BackendError>;
    /// Stops the robot: every control input to zero.
    fn stop(&mut self) -> Result<(), BackendError>;
    /// The force the environment applies to the end-effector (world frame, N), if the robot
    /// measures it.
    fn force(&self) -> Option<[f64; 3]> {
        None
    }
    /// Writes the current control-input velocities u (ndof values) into `u`.
    fn observe_velocity(&mut self, u: &mut [f64]) -> Result<(), BackendError> {
        let _ = u;
        Err(BackendError(format!(
            "the {} backend does not report its velocities",
            self.name()
        )))
    }
    /// Applies the actuator torques `gamma` (one per actuator, [`crate::dynamics::actuators`]
    /// order) for `dt` seconds.
    fn apply_torque(&mut self, gamma: &[f64], dt: f64) -> Result<(), BackendError> {
        let _ = (gamma, dt);
        Err(BackendError(format!(
            "the {} backend takes velocities, not torques",
            self.name()
        )))
    }
    /// The link's timing over the last cycle, for a remote robot.
    fn link_timing(&self) -> Option<LinkTiming> {
        None
    }
    /// The collision that stopped the robot, for backends that check them (the simulator and
    /// the ideal robot, [`collision::Checker`]): once it happened, `apply` fails.
    fn collision(&self) -> Option<&collision::Collision> {
        None
    }
    /// What only a simulator knows, beside what the sensors measured: the true configuration
    /// into `q` (what the encoders and the odometry estimate); false if the backend does not
    /// know it.
    fn true_configuration(&self, q: &mut [f64]) -> bool {
        let _ = q;
        false
    }
    /// Also a simulator's: the largest true contact force on the tool over the last period,
    /// sampled at every integration step (world, N).
    fn force_peak(&self) -> Option<[f64; 3]> {
        None
    }
    /// The latest value of the named signal, if the robot publishes it.
    fn signal(&self, name: &str) -> Option<f64> {
        let _ = name;
        None
    }
    /// The tool carries `payload` from now on (its frame; `None`: nothing), as a mission's
    /// `carry` says: a simulator adds it to its dynamics; a real robot carries what it holds,
    /// and ignores this.
    fn set_payload(&mut self, payload: Option<&crate::model::Body>) {
        let _ = payload;
    }
}

/// A remote link's timing over the last cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkTiming {
    /// From sending the command to its observation's arrival, s.
    pub latency_s: f64,
    /// Between this observation's arrival and the previous one's, s (NaN for the first).
    pub cycle_s: f64,
}

/// The backend failed; the run stops.
#[derive(Debug, Clone, PartialEq)]
pub struct BackendError(pub String);

impl fmt::Display for BackendError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "backend: {}", self.0)
    }
}

impl std::error::Error for BackendError {}
