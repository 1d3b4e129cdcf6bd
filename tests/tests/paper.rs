//! The paper's missions (docs/results.md), on the simulator as `wmm run` runs them: each ends
//! in its expected final state, impact reduction lowers the force overshoot at contact, the
//! final positioning error is within the paper's bound, and on every tick no actuator limit is
//! exceeded and no obstacle is penetrated.

use wmm_runtime::trace::{EventKind, RunOutcome, Sample};
use wmm_tests::{
    Recorder, assert_within_input_limits, min_clearance, rel, rho_entering, root, run_sim_with,
};

/// Runs `mission` (under missions/) with `overrides` on the simulator; checks the end state,
/// the actuator limits and the obstacles on every tick.
fn run_checked(mission: &str, overrides: &[(&str, &str)], end: &str) -> (Recorder, f64) {
    let path = root().join("missions").join(mission);
    let mut rec = Recorder::default();
    let (m, summary) = run_sim_with(&path, overrides, &mut rec, |c| c);
    assert_eq!(summary.final_state, end, "{}", rel(&path));
    assert_eq!(summary.outcome, RunOutcome::Success, "{}", rel(&path));
    assert_within_input_limits(&path, &m.robot, &rec.samples);
    if m.scene.is_some() {
        let clearance = min_clearance(&path, &rec.samples);
        assert!(
            clearance > 0.0,
            "{}: an obstacle is penetrated ({clearance} m)",
            rel(&path)
        );
    }
    let error = match summary.last_target.as_deref() {
        Some([x, y]) => (summary.final_xi[0] - x).hypot(summary.final_xi[1] - y),
        _ => f64::NAN,
    };
    (rec, error)
}

/// The impact force's overshoot over the 10 N set-point of the shipped contact missions.
fn overshoot(peak: f64) -> f64 {
    (peak - 10.0) / 10.0
}

/// The largest contact force within `window` seconds of entering `state` (the impact).
fn impact_peak(samples: &[Sample], state: &str, window: f64) -> f64 {
    let t0 = samples
        .iter()
        .find(|s| s.state == state)
        .expect("entered")
        .t;
    samples
        .iter()
        .filter(|s| s.t >= t0 - 1e-9 && s.t <= t0 + window)
        .map(|s| s.force[0].hypot(s.force[1]).hypot(s.force[2]))
        .fold(0.0, f64::max)
}

#[test]
fn contact_transition_impact_reduction_lowers_the_overshoot() {
    let mission = "contact_transition.wmm";
    let (with, _) = run_checked(mission, &[], "finish");
    let (without, _) = run_checked(mission, &[("impact_gain", "0")], "finish");
    let path = root().join("missions").join(mission);
    // The configuration at contact: impact reduction raises ρ = nᵀRn.
    let (rho_on, rho_off) = (
        rho_entering(&path, &with.samples, "press"),
        rho_entering(&path, &without.samples, "press"),
    );
    assert!(rho_on > 1.2 * rho_off, "ρ {rho_on} with, {rho_off} without");
    // The impact force over the 10 N set-point: markedly lower with impact reduction.
    // (Measured: 10.2 N with, 14.2 N without: overshoots of 2 % and 42 %.)
    let (on, off) = (
        impact_peak(&with.samples, "press", 0.3),
        impact_peak(&without.samples, "press", 0.3),
    );
    assert!(overshoot(off) > 0.3, "without: peak {off} N");
    assert!(
        overshoot(on) < 0.5 * overshoot(off),
        "peak {on} N with, {off} N without"
    );
    // The unknown obstacles were avoided through the redundancy, slowing the trajectory
    // while the avoidance was active.
    let slowed_while_avoiding = with.events.iter().any(|e| {
        matches!(e.kind, EventKind::SlowDown { active: true, .. })
            && with
                .samples
                .iter()
                .find(|s| s.t >= e.t)
                .is_some_and(|s| s.constraint == "avoid")
    });
    assert!(slowed_while_avoiding);
    let detected = |name: &str| {
        with.events
            .iter()
            .any(|e| matches!(&e.kind, EventKind::Obstacle { name: n, .. } if n == name))
    };
    assert!(detected("crate") && detected("cart"));
    // Impact reduction is the active constraint when the contact comes.
    let before = with
        .samples
        .iter()
        .rev()
        .find(|s| s.state == "approach")
        .expect("approach");
    assert_eq!(before.constraint, "soft");
}

#[test]
fn the_experimental_robot_ends_within_the_papers_positioning_error() {
    // The operational loop at 20 ms (the mission's default) and at 10 ms, actuators at 5 ms;
    // each with and without impact reduction.
    for (period, ticks_per_s) in [("20 ms", 50.0), ("10 ms", 100.0)] {
        let (rec, error) = run_checked(
            "experimental_contact.wmm",
            &[("op_period", period)],
            "finish",
        );
        assert!(error < 5e-3, "{period}: final error {error} m");
        let dt = rec.samples[1].t - rec.samples[0].t;
        assert!(
            (dt * ticks_per_s - 1.0).abs() < 1e-9,
            "{period}: tick {dt} s"
        );
        // The contact was made and the force held in the press task.
        let pressed = rec
            .samples
            .iter()
            .rfind(|s| s.state == "press")
            .expect("pressed");
        assert!((pressed.force[0].hypot(pressed.force[1]) - 10.0).abs() < 0.5);
        // The 6R arm reconfigures without bringing the platform to the board: the impact is
        // several times softer with impact reduction (measured at 20 ms: 1.6 N against 20.0 N;
        // at 10 ms: 3.4 N against 16.4 N).
        let (without, _) = run_checked(
            "experimental_contact.wmm",
            &[("op_period", period), ("impact_gain", "0")],
            "finish",
        );
        let (on, off) = (
            impact_peak(&rec.samples, "press", 0.3),
            impact_peak(&without.samples, "press", 0.3),
        );
        assert!(overshoot(off) > 0.5, "{period}: without: peak {off} N");
        assert!(
            on < 0.35 * off,
            "{period}: peak {on} N with, {off} N without"
        );
    }
}

#[test]
fn teleoperation_switches_three_potentials() {
    let (rec, _) = run_checked("teleop.wmm", &[], "finish");
    let active: std::collections::BTreeSet<&str> =
        rec.samples.iter().map(|s| s.constraint.as_str()).collect();
    for c in ["avoid", "limits", "dexterity"] {
        assert!(active.contains(c), "{c} never active: {active:?}");
    }
}

#[test]
fn the_omnidirectional_and_car_like_missions_reach_their_targets() {
    for mission in ["via_points.wmm", "car_like.wmm"] {
        let (_, error) = run_checked(mission, &[], "finish");
        assert!(error < 1e-3, "{mission}: final error {error} m");
    }
}
