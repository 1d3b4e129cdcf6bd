//! missions/tip_over.wmm: the 6R robot carries 5 kg far out to its side, then hurries. With
//! the `tip_over` potential it stays on its wheels; with it switched off (`stable_gain=0`) the
//! simulator stops it with a tip-over fault. Held at three control periods.

use wmm_runtime::trace::{EventKind, RunOutcome};
use wmm_tests::{Recorder, root, run_sim_with};

const PERIODS: [&str; 3] = ["5ms", "10ms", "20ms"];

/// The tip-over fault of a run, if it had one: its time and reason.
fn tip_fault(summary: &wmm_runtime::trace::RunSummary) -> Option<(f64, String)> {
    summary.events.iter().find_map(|e| match &e.kind {
        EventKind::Fault { reason, .. } if reason.contains("tip-over") => {
            Some((e.t, reason.clone()))
        }
        _ => None,
    })
}

#[test]
fn the_tip_over_potential_keeps_the_loaded_robot_on_its_wheels_at_every_period() {
    let path = root().join("missions/tip_over.wmm");
    for period in PERIODS {
        let mut rec = Recorder::default();
        let (m, summary) = run_sim_with(&path, &[("op_period", period)], &mut rec, |c| c);
        assert!(m.watches_ground(), "the run loop measures the margins");
        assert_eq!(
            summary.outcome,
            RunOutcome::Success,
            "{period}: {summary:?}"
        );
        assert_eq!(summary.final_state, "finish", "{period}");
        assert!(tip_fault(&summary).is_none(), "{period}");
        // The margin of the zero-moment point, measured each tick, stays inside the polygon
        // by 2 cm; the constraint was active (its static margin fell below 0.14 m).
        let least = rec
            .samples
            .iter()
            .filter_map(|s| s.tip_margin_m)
            .fold(f64::INFINITY, f64::min);
        assert!(least > 0.02, "{period}: least tip-over margin {least} m");
        assert!(
            rec.samples.iter().any(|s| s.constraint == "stable"),
            "{period}: the constraint never acted"
        );
    }
}

#[test]
fn without_the_potential_the_loaded_robot_tips_over_in_the_hurry() {
    let path = root().join("missions/tip_over.wmm");
    for period in PERIODS {
        let mut rec = Recorder::default();
        let (_, summary) = run_sim_with(
            &path,
            &[("op_period", period), ("stable_gain", "0")],
            &mut rec,
            |c| c,
        );
        assert_eq!(summary.outcome, RunOutcome::Fault, "{period}: {summary:?}");
        let (t, reason) = tip_fault(&summary).expect("a tip-over fault");
        assert!(reason.contains("outside the support polygon"), "{reason}");
        // In the hurry, after the reach.
        let hurry = summary
            .events
            .iter()
            .find_map(|e| match &e.kind {
                EventKind::Entered { state, .. } if state == "hurry" => Some(e.t),
                _ => None,
            })
            .expect("the reach ended");
        assert!(
            t > hurry,
            "{period}: tipped at {t} s, before the hurry ({hurry} s)"
        );
        // The run loop saw the margin go below zero by then.
        let least = rec
            .samples
            .iter()
            .filter_map(|s| s.tip_margin_m)
            .fold(f64::INFINITY, f64::min);
        assert!(least < 0.0, "{period}: {least}");
    }
}

/// A robot that does not stand at home (tests/cases/leaning_6r.ron: the 6R robot without its
/// front ball castor): `wmm check` refuses a mission for it (`unstable_at_home`,
/// tests/bad/unstable_at_home.wmm), and the simulator, held still, has it rock forward over
/// its wheels' axle and stops it with a tip-over fault within a fifth of a second; with the
/// castor it stands indefinitely.
#[test]
fn a_robot_that_does_not_stand_tips_over_standing_still() {
    use wmm_runtime::backend::{
        Backend,
        sim::{Sim, SimConfig},
    };
    let shown = wmm_tests::diagnostics(&root().join("tests/bad/unstable_at_home.wmm"));
    assert!(shown.contains("wmm::check::unstable_at_home"), "{shown}");
    let leaning = wmm_tests::load_robot(&root().join("tests/cases/leaning_6r.ron"));
    let standing = wmm_tests::load_robot(&root().join("examples/robots/unicycle_castor_6r.ron"));
    for (m, stands) in [(&leaning, false), (&standing, true)] {
        let mut sim = Sim::new(m, None, SimConfig::for_robot(m));
        let still = vec![0.0; m.ndof()];
        let mut fault = None;
        for k in 0..100 {
            if let Err(e) = sim.apply(&still, 0.01) {
                fault = Some((k, e.0));
                break;
            }
        }
        match fault {
            None => assert!(stands, "{}: stood for 1 s", m.name),
            Some((k, why)) => {
                assert!(!stands, "{}: {why}", m.name);
                assert!(why.starts_with("tip-over at t = "), "{why}");
                assert!(
                    why.contains("between `left` and `right`")
                        || why.contains("between `right` and `left`"),
                    "{why}"
                );
                assert!((5..20).contains(&k), "{k}: {why}");
            }
        }
    }
}
