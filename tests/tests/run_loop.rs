//! The run loop's endings: a control fault stops the robot and ends the run as a fault with the
//! trace complete, and every run ends in one last sample with no command.

use nalgebra::Matrix3;
use wmm_runtime::{
    RunConfig, World,
    backend::{Backend, BackendError, Kinematic},
    trace::{EventKind, RunOutcome},
};
use wmm_tests::{Recorder, compile, robot_for, root};

/// The ideal robot behind a probe that records the torques it is sent and whether it was
/// stopped; it reports zero input velocities.
struct Probe<'m> {
    inner: Kinematic<'m>,
    ndof: usize,
    torques: Vec<Vec<f64>>,
    stopped: bool,
}

impl Backend for Probe<'_> {
    fn name(&self) -> String {
        "probe".into()
    }
    fn observe(&mut self, q: &mut [f64]) -> Result<(), BackendError> {
        self.inner.observe(q)
    }
    fn apply(&mut self, u: &[f64], dt: f64) -> Result<(), BackendError> {
        self.inner.apply(u, dt)
    }
    fn observe_velocity(&mut self, u: &mut [f64]) -> Result<(), BackendError> {
        u[..self.ndof].fill(0.0);
        Ok(())
    }
    fn apply_torque(&mut self, gamma: &[f64], _dt: f64) -> Result<(), BackendError> {
        self.torques.push(gamma.to_vec());
        Ok(())
    }
    fn stop(&mut self) -> Result<(), BackendError> {
        self.stopped = true;
        Ok(())
    }
}

/// Runs `missions/torque_reach.wmm` with its robot changed by `spoil`, on the probe.
fn torque_reach_with(
    spoil: impl Fn(&mut wmm_runtime::Wmm),
) -> (wmm_runtime::RunSummary, Recorder, Vec<Vec<f64>>, bool) {
    let path = root().join("missions/torque_reach.wmm");
    let (_, c) = compile(&path);
    let mission = c.mission.expect("lowered");
    let mut model = robot_for(&path, &mission.robot);
    spoil(&mut model);
    let mut probe = Probe {
        inner: Kinematic::new(&model),
        ndof: model.ndof(),
        torques: Vec::new(),
        stopped: false,
    };
    let mut rec = Recorder::default();
    let summary = wmm_runtime::run_in(
        &mission,
        &model,
        &World::default(),
        &mut probe,
        &mut rec,
        &RunConfig::default(),
    )
    .expect("the run ends with an outcome");
    (summary, rec, probe.torques, probe.stopped)
}

#[track_caller]
fn assert_faults_stopped(
    (summary, rec, torques, stopped): (wmm_runtime::RunSummary, Recorder, Vec<Vec<f64>>, bool),
    why: &str,
) {
    assert_eq!(summary.outcome, RunOutcome::Fault, "{:?}", summary.events);
    assert!(stopped, "the robot was not stopped");
    assert!(torques.is_empty(), "torques were sent: {torques:?}");
    let fault = wmm_tests::fault_of(&rec.events).expect("a fault event");
    assert!(fault.0.contains(why), "{}", fault.0);
    assert!(fault.1, "the fault event says the robot was not stopped");
    assert!(matches!(
        rec.events.last().map(|e| &e.kind),
        Some(EventKind::Ended {
            outcome: RunOutcome::Fault,
            ..
        })
    ));
    // The trace is whole: the last sample commands nothing.
    let last = rec.samples.last().expect("a sample");
    assert!(last.u.iter().all(|&u| u == 0.0), "{:?}", last.u);
}

#[test]
fn a_singular_inertia_matrix_stops_the_robot_as_a_fault() {
    // Arm links without mass or inertia: Ā is singular, computed torque is not defined.
    let out = torque_reach_with(|m| {
        for j in &mut m.arm.joints {
            j.link.mass = 0.0;
            j.link.inertia = Matrix3::zeros();
        }
    });
    assert_faults_stopped(out, "not positive definite");
}

#[test]
fn a_non_finite_inertia_matrix_stops_the_robot_as_a_fault() {
    let out = torque_reach_with(|m| m.arm.joints[1].link.mass = f64::NAN);
    assert_faults_stopped(out, "not finite");
}

#[test]
fn the_same_robot_runs_to_its_end_unspoilt() {
    // The probe itself is no cause of a fault: with the robot as shipped the torque command is
    // sent every tick (the robot does not move, so the mission ends on its time limit).
    let (summary, _, torques, stopped) = torque_reach_with(|_| {});
    assert_ne!(summary.outcome, RunOutcome::Fault, "{:?}", summary.events);
    assert!(stopped);
    assert_eq!(torques.len() as u64, summary.ticks);
    assert!(torques.iter().flatten().all(|g| g.is_finite()));
}
