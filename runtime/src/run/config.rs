//! How a run is bounded and tuned, what it runs among, and how it reports progress.

use std::{collections::BTreeMap, sync::atomic::AtomicBool};

use crate::{
    control::{kinematic::Gains, torque::TorqueGains},
    files::{input::Input, scene::Scene},
    model::kin::Damping,
};

/// A slow-down is reported when the trajectory's rate falls below this fraction of the planned
/// one (and its end when the rate is back to 1): the per-tick `time_scale` shows every change.
pub const SLOW_DOWN_REPORT: f64 = 0.9;

/// Where a run is, for a progress display.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress<'a> {
    pub t: f64,
    pub max_time_s: f64,
    pub state: &'a str,
}

/// How a run is bounded and tuned.
#[derive(Debug, Clone, Copy)]
pub struct RunConfig {
    /// Raised (by a signal handler) to stop the run: the robot is stopped and the run ends
    /// as interrupted, its trace complete up to there.
    pub interrupt: Option<&'static AtomicBool>,
    /// Called about ten times a second of mission time.
    pub progress: Option<fn(&Progress<'_>)>,
    /// The run stops, timed out, when mission time reaches this, s.
    pub max_time_s: f64,
    pub gains: Gains,
    pub damping: Damping,
    /// Gains of `control torque`.
    pub torque_gains: TorqueGains,
}

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig {
            max_time_s: 3600.0,
            gains: Gains::default(),
            damping: Damping::default(),
            torque_gains: TorqueGains::default(),
            interrupt: None,
            progress: None,
        }
    }
}

/// What a mission runs among besides the robot: the scene and the recorded inputs of its
/// `teleop` tasks (by the file name the mission writes).
#[derive(Debug, Clone, Copy)]
pub struct World<'a> {
    pub scene: Option<&'a Scene>,
    pub inputs: &'a BTreeMap<String, Input>,
}

impl Default for World<'_> {
    fn default() -> Self {
        World {
            scene: None,
            inputs: &crate::mission::exec::NO_INPUTS,
        }
    }
}
