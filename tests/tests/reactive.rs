//! The reactive control core in shipped missions: constraints switch as they become critical,
//! keep the robot clear of obstacles and joint limits, and every command respects the
//! actuator limits.

use std::path::Path;

use wmm_runtime::trace::{EventKind, Sample};
use wmm_tests::{
    Recorder, assert_within_input_limits, min_clearance, rel, rho_entering, robot_for, root, run,
    shipped_missions,
};

/// A copy of a shipped mission with `edit` applied, beside it (so relative paths hold).
fn variant(path: &Path, name: &str, edit: impl Fn(&str) -> String) -> std::path::PathBuf {
    let src = std::fs::read_to_string(path).expect("readable");
    let out = path.with_file_name(format!(".{name}-{}.wmm", std::process::id()));
    std::fs::write(&out, edit(&src)).expect("writable");
    out
}

#[test]
fn the_obstacle_potential_holds_the_platform_back() {
    let path = root().join("missions/avoid_obstacle.wmm");
    let mut with = Recorder::default();
    let (_, summary) = run(&path, &mut with);
    assert_eq!(summary.final_state, "finish");
    let switched = with
        .events
        .iter()
        .any(|e| matches!(&e.kind, EventKind::Constraint { to: Some(c), .. } if c == "avoid"));
    assert!(switched, "the avoidance became active");
    let free = variant(&path, "ignore-avoid", |s| {
        s.replace(
            "    task reach {\n",
            "    task reach {\n        ignore avoid\n",
        )
    });
    let mut without = Recorder::default();
    let (_, free_summary) = run(&free, &mut without);
    std::fs::remove_file(&free).expect("removable");
    assert_eq!(free_summary.final_state, "finish");
    let (a, b) = (
        min_clearance(&path, &with.samples),
        min_clearance(&path, &without.samples),
    );
    assert!(a > 0.0, "the crate is never touched");
    assert!(a > b + 0.05, "avoidance keeps {a} m, without it {b} m");
}

#[test]
fn every_command_of_every_shipped_mission_is_within_the_actuator_limits() {
    for path in shipped_missions() {
        let mut rec = Recorder::default();
        let (mission, _) = run(&path, &mut rec);
        let model = robot_for(&path, &mission.robot);
        if mission.control == wmm_lang::ir::Control::Torque {
            // The commands are actuator torques: within the effort limits.
            let tw = wmm_runtime::control::torque::TorqueWorkspace::new(&model, 2).expect("torque");
            for s in &rec.samples {
                for (i, (g, max)) in s.torque.iter().zip(&tw.effort).enumerate() {
                    assert!(
                        g.abs() <= max * (1.0 + 1e-9),
                        "{}: t = {} s, actuator {i}: |{g}| > {max}",
                        rel(&path),
                        s.t
                    );
                }
            }
            continue;
        }
        assert_within_input_limits(&path, &mission.robot, &rec.samples);
    }
}

#[test]
fn the_teleoperated_set_point_keeps_its_bounds() {
    let path = root().join("missions/teleop.wmm");
    let mut rec = Recorder::default();
    let (mission, summary) = run(&path, &mut rec);
    assert_eq!(summary.final_state, "finish");
    let wmm_lang::ir::StateKind::Task(task) = &mission.states[0].kind else {
        panic!("a task first")
    };
    let Some(wmm_lang::ir::Motion::Teleop { limits, .. }) = &task.motion else {
        panic!("a teleop task")
    };
    let dt = mission.period_s;
    let drive: Vec<&Sample> = rec.samples.iter().filter(|s| s.state == "drive").collect();
    assert!(drive.len() > 1000);
    // The filter acts on the norm (the operator's direction kept): the speed within vmax and
    // its rate within amax; the direction turns with the operator's.
    let mut peak_v: f64 = 0.0;
    for w in drive.windows(2) {
        let speed = |x: &Sample| x.xi_dot_ref[0].hypot(x.xi_dot_ref[1]);
        let v = speed(w[1]);
        let a = (v - speed(w[0])).abs() / dt;
        assert!(v <= limits.vmax_mps * (1.0 + 1e-9), "t {}: {v} m/s", w[1].t);
        assert!(
            a <= limits.amax_mps2 * (1.0 + 1e-6),
            "t {}: {a} m/s²",
            w[1].t
        );
        peak_v = peak_v.max(v);
    }
    // The joystick asks for 0.15 m/s: the bound is reached, not merely respected.
    assert!(peak_v > 0.99 * limits.vmax_mps, "peak {peak_v}");
    assert!(min_clearance(&path, &rec.samples) > 0.0);
}

#[test]
fn hybrid_control_holds_the_force_while_sliding() {
    let path = root().join("missions/push_slide.wmm");
    let mut rec = Recorder::default();
    let (_, summary) = run(&path, &mut rec);
    assert_eq!(summary.final_state, "finish");
    let force = |s: &Sample| s.force[0].hypot(s.force[1]).hypot(s.force[2]);
    let slide: Vec<&Sample> = rec.samples.iter().filter(|s| s.state == "slide").collect();
    let (start, end) = (slide[0], slide[slide.len() - 1]);
    // Along the board (its tangent is +y): the 0.4 m the task asks for.
    assert!(((end.xi[1] - start.xi[1]) - 0.4).abs() < 1e-3);
    // Along the normal the force stays at its 10 N set-point within 2 %, every tick.
    for s in &slide {
        assert!((force(s) - 10.0).abs() < 0.2, "t {}: {} N", s.t, force(s));
    }
    // Pressing, it settled there first (the transition waited for it).
    let press: Vec<&Sample> = rec.samples.iter().filter(|s| s.state == "press").collect();
    let peak = press.iter().map(|s| force(s)).fold(0.0, f64::max);
    assert!(peak < 12.0, "overshoot to {peak} N");
    // Before contact no force is measured.
    let approach_end = rec
        .samples
        .iter()
        .filter(|s| s.state == "approach")
        .map(force)
        .fold(0.0, f64::max);
    assert!(approach_end < 2.0);
}

#[test]
fn impact_reduction_raises_the_inverse_inertia_seen_by_the_impact() {
    let path = root().join("missions/push_slide.wmm");
    let mut with = Recorder::default();
    let (_, summary) = run(&path, &mut with);
    assert_eq!(summary.final_state, "finish");
    let off = variant(&path, "no-impact-reduction", |s| {
        s.replace("        use soft within 0.5 m of board\n", "")
    });
    let mut without = Recorder::default();
    let (_, off_summary) = run(&off, &mut without);
    let (a, b) = (
        rho_entering(&path, &with.samples, "press"),
        rho_entering(&off, &without.samples, "press"),
    );
    std::fs::remove_file(&off).expect("removable");
    assert_eq!(off_summary.final_state, "finish");
    // F̂ = (1 + e) vᵀn / ρ: a larger ρ, a smaller impact force at the same velocity.
    assert!(a > 1.2 * b, "ρ with impact reduction {a}, without {b}");
}

#[test]
fn torque_control_tracks_the_trajectory_on_the_dynamic_model() {
    let path = root().join("missions/torque_reach.wmm");
    let mut rec = Recorder::default();
    let (_, summary) = run(&path, &mut rec);
    assert_eq!(summary.backend, "sim");
    assert_eq!(summary.final_state, "finish");
    let worst = rec
        .samples
        .iter()
        .filter(|s| s.state == "reach")
        .map(|s| (s.xi[0] - s.xi_ref[0]).hypot(s.xi[1] - s.xi_ref[1]))
        .fold(0.0, f64::max);
    assert!(worst < 1e-3, "tracking error up to {worst} m");
    let [x, y] = summary.final_xi[..] else {
        panic!("planar coordinates: {:?}", summary.final_xi)
    };
    assert!((x - 1.3).hypot(y - 0.6) < 1e-4);
    assert!(rec.samples.iter().all(|s| s.torque.len() == 4));
}
