//! The dynamic simulator `wmm run` uses: every shipped mission ends in its success state on it,
//! and a run is reproducible from its seed, byte for byte.

use std::io::Cursor;

use wmm_runtime::{
    backend::sim::SimConfig,
    trace::{NoTrace, RunOutcome, mcap::McapTrace},
};
use wmm_tests::{rel, root, run_sim, shipped_missions};

#[test]
fn every_shipped_mission_succeeds_on_the_simulator() {
    let paths = shipped_missions();
    assert!(paths.len() >= 8);
    for path in paths {
        let (_, summary) = run_sim(&path, &mut NoTrace, |c| c);
        assert_eq!(summary.backend, "sim");
        assert_eq!(
            summary.outcome,
            RunOutcome::Success,
            "{} ends in `{}`",
            rel(&path),
            summary.final_state
        );
    }
}

/// The MCAP bytes of a run of push_slide on the simulator with a noisy, filtered force
/// sensor seeded by `seed`.
fn trace(seed: u64) -> Vec<u8> {
    let path = root().join("missions/push_slide.wmm");
    let mut buf = Cursor::new(Vec::new());
    let mut sink = McapTrace::new(&mut buf, &Default::default()).expect("writer");
    let (_, summary) = run_sim(&path, &mut sink, |c| SimConfig {
        seed,
        force_noise_n: c.force_noise_n.max(0.05),
        ..c
    });
    assert_eq!(summary.outcome, RunOutcome::Success);
    sink.finish().expect("finished");
    buf.into_inner()
}

#[test]
fn the_same_seed_gives_byte_identical_traces() {
    let a = trace(3);
    assert_eq!(a, trace(3));
    assert_ne!(a, trace(4), "the seed drives the sensor noise");
}
