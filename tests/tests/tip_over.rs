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
