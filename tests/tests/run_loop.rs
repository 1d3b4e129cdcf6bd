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

/// The ideal robot, whose observation turns non-finite at coordinate `coord` from tick
/// `after` on, or (with `velocity`) whose measured input velocities do.
struct Breaks<'m> {
    inner: Kinematic<'m>,
    ticks: usize,
    after: usize,
    coord: usize,
    velocity: bool,
    stopped: bool,
    commands: usize,
}

impl Backend for Breaks<'_> {
    fn name(&self) -> String {
        "breaks".into()
    }
    fn observe(&mut self, q: &mut [f64]) -> Result<(), BackendError> {
        self.inner.observe(q)?;
        if !self.velocity && self.ticks >= self.after {
            q[self.coord] = f64::NAN;
        }
        Ok(())
    }
    fn apply(&mut self, u: &[f64], dt: f64) -> Result<(), BackendError> {
        assert!(
            u.iter().all(|x| x.is_finite()),
            "a non-finite command was sent"
        );
        self.ticks += 1;
        self.commands += 1;
        self.inner.apply(u, dt)
    }
    fn observe_velocity(&mut self, u: &mut [f64]) -> Result<(), BackendError> {
        u.fill(0.0);
        if self.ticks >= self.after {
            u[self.coord] = f64::INFINITY;
        }
        Ok(())
    }
    fn apply_torque(&mut self, gamma: &[f64], _dt: f64) -> Result<(), BackendError> {
        assert!(
            gamma.iter().all(|x| x.is_finite()),
            "a non-finite torque was sent"
        );
        self.ticks += 1;
        self.commands += 1;
        Ok(())
    }
    fn stop(&mut self) -> Result<(), BackendError> {
        self.stopped = true;
        Ok(())
    }
}

/// Runs `mission` (a file under missions/) on a robot that breaks as [`Breaks`] says.
fn broken_run(
    mission: &str,
    coord: usize,
    velocity: bool,
) -> (wmm_runtime::RunSummary, Recorder, Sent) {
    let path = root().join("missions").join(mission);
    let (_, c) = compile(&path);
    let mission = c.mission.expect("lowered");
    let model = robot_for(&path, &mission.robot);
    let mut backend = Breaks {
        inner: Kinematic::new(&model),
        ticks: 0,
        after: 5,
        coord,
        velocity,
        stopped: false,
        commands: 0,
    };
    let mut rec = Recorder::default();
    let summary = wmm_runtime::run_in(
        &mission,
        &model,
        &World::default(),
        &mut backend,
        &mut rec,
        &RunConfig::default(),
    )
    .expect("the run ends with an outcome");
    let sent = Sent {
        commands: backend.commands,
        stopped: backend.stopped,
    };
    (summary, rec, sent)
}

/// What a [`Breaks`] robot was sent: how many commands, and whether it was stopped.
struct Sent {
    commands: usize,
    stopped: bool,
}

#[track_caller]
fn assert_finite_trace(rec: &Recorder) {
    for s in &rec.samples {
        let values =
            s.q.iter()
                .chain(&s.u)
                .chain(&s.xi)
                .chain(&s.xi_ref)
                .chain(&s.xi_dot_ref)
                .chain(&s.error)
                .chain(&s.torque)
                .chain([&s.t, &s.alpha, &s.scale, &s.time_scale, &s.blend, &s.lambda]);
        for v in values {
            assert!(
                v.is_finite(),
                "a non-finite value in the trace at t = {}: {s:?}",
                s.t
            );
        }
    }
}

#[test]
fn a_configuration_gone_non_finite_is_a_fault_that_names_the_coordinate() {
    // hello's robot (unicycle_2r): q = [shoulder, elbow, x, y, heading, ...]; its elbow's
    // reading turns NaN on the sixth tick.
    let (summary, rec, backend) = broken_run("hello.wmm", 1, false);
    assert_eq!(summary.outcome, RunOutcome::Fault);
    let (reason, stopped) = wmm_tests::fault_of(&rec.events).expect("a fault event");
    assert!(
        reason.contains("the robot's configuration is not finite: elbow = NaN"),
        "{reason}"
    );
    assert!(stopped && backend.stopped);
    assert_eq!(backend.commands, 5, "no command after the bad observation");
    assert_finite_trace(&rec);
    // And the platform's heading, by name.
    let (_, rec, _) = broken_run("hello.wmm", 4, false);
    let (reason, _) = wmm_tests::fault_of(&rec.events).expect("a fault event");
    assert!(reason.contains("heading = NaN"), "{reason}");
}

#[test]
fn a_measured_velocity_gone_non_finite_is_a_fault_under_torque_control() {
    let (summary, rec, backend) = broken_run("torque_reach.wmm", 0, true);
    assert_eq!(summary.outcome, RunOutcome::Fault);
    let (reason, _) = wmm_tests::fault_of(&rec.events).expect("a fault event");
    assert!(
        reason.contains("the robot's velocity is not finite: shoulder rate = inf"),
        "{reason}"
    );
    assert!(backend.stopped);
    assert_eq!(backend.commands, 5);
    assert_finite_trace(&rec);
}

#[test]
fn a_continuous_joint_under_a_joint_limit_potential_runs_without_nan() {
    // The URDF arm with its j4 continuous (tests/fixtures/continuous_6r.ron), a joint-limit
    // potential over all the joints as the default, and one naming j4 (`wmm check` warns it
    // has no limits).
    let dir = std::env::temp_dir().join(format!("wmm-continuous-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    let fixtures = root().join("tests/fixtures");
    let mission = "mission \"continuous\" {
    robot \"{robot}\"
    operational position
    period 10 ms
    constraint limits = joint_limits default
    constraint wrist = joint_limits(j4, j5) {
        activate when margin < 10 deg
        release when margin > 20 deg
    }
    task reach {
        move to (0.6 m, 0.3 m, 0.7 m) trapezoid(vmax 0.2 m/s, amax 0.3 m/s2)
        on done -> finish
        on elapsed > 30 s -> abort
    }
    final finish
    final abort failure
}
"
    .replace(
        "{robot}",
        &fixtures.join("continuous_6r.ron").display().to_string(),
    );
    let path = dir.join("continuous.wmm");
    std::fs::write(&path, mission).expect("written");
    // `wmm check`: j4 has no limits (a warning), and the mission is otherwise clean.
    let shown = wmm_tests::diagnostics(&path);
    assert!(shown.contains("wmm::check::unlimited_joint"), "{shown}");
    assert!(!shown.contains('×'), "{shown}");
    let model = wmm_tests::load_robot(&fixtures.join("continuous_6r.ron"));
    assert!(model.arm.joints[3].limits.upper.is_infinite());
    let mut rec = Recorder::default();
    let (_, ideal) = wmm_tests::run(&path, &mut rec);
    assert_eq!(ideal.outcome, RunOutcome::Success, "{}", ideal.final_state);
    assert_finite_trace(&rec);
    assert!(
        rec.samples
            .iter()
            .all(|s| s.indicators.iter().all(|i| !i.is_nan()))
    );
    let mut rec = Recorder::default();
    let (_, sim) = wmm_tests::run_sim(&path, &mut rec, |c| c);
    assert_eq!(
        sim.outcome,
        RunOutcome::Success,
        "{}: {:?}",
        sim.final_state,
        sim.events.iter().rev().take(3).collect::<Vec<_>>()
    );
    assert_finite_trace(&rec);
}
