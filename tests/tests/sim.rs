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

/// The pressing scenario (wmm_tests::pressing): the 6R arm stretched forward, as the MuJoCo
/// comparison has it.
const STRETCHED: [f64; 6] = [0.0, -1.0, 0.6, 0.0, 0.5, 0.0];

fn pressing(
    robot: &str,
    arm: Option<&[f64]>,
    stiffness: Option<f64>,
    steps_s: &[f64],
) -> Vec<(Vec<f64>, f64)> {
    let model = wmm_tests::load_robot(&root().join("examples/robots").join(robot));
    let mut scene = wmm_runtime::files::scene::load(
        &std::fs::read_to_string(root().join("examples/scenes/board_aside.ron")).expect("scene"),
    )
    .expect("a valid scene");
    if let Some(k) = stiffness {
        scene.surfaces[0].stiffness = k;
    }
    let (q0, hold) = wmm_tests::pressing::scenario(&model, &scene, arm);
    steps_s
        .iter()
        .map(|&h| {
            let (state, _, peak) = wmm_tests::pressing::run(&model, &scene, h, &q0, &hold);
            assert!(
                state.iter().all(|x| x.is_finite()),
                "{robot}, step {h}: {state:?}"
            );
            (state, peak)
        })
        .collect()
}

fn largest_difference(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// The tool pressing on a board and sliding on it, integrated at the free step (5 ms) and at
/// 2.5 ms, ends within 1e-4 (rad, m and their rates) of a 0.1 ms integration: the board's
/// friction, a stiff damper below 1 mm/s, is integrated exactly (backend/stiff.rs). With
/// RK4 alone the 6R robots ended 2.7e-2 (omni_mecanum_6r) and 6.3e-3 (omni_plate_6r) away at
/// 5 ms; the 2R robots, on which it is not stiff, within 4e-6 either way.
#[test]
fn a_pressing_tool_is_integrated_at_the_free_step_as_at_a_fine_one() {
    for (robot, arm) in [
        ("omni_mecanum_6r.ron", Some(&STRETCHED[..])),
        ("omni_plate_6r.ron", None),
        ("omni_mecanum_2r.ron", None),
    ] {
        let runs = pressing(robot, arm, None, &[1e-4, 2.5e-3, 5e-3]);
        let (reference, peak) = &runs[0];
        assert!(*peak > 10.0, "{robot}: the tool hits the board ({peak} N)");
        for ((state, _), h) in runs[1..].iter().zip(["2.5 ms", "5 ms"]) {
            let e = largest_difference(state, reference);
            assert!(e < 1e-4, "{robot} at {h}: {e:e} from 0.1 ms");
        }
    }
}

/// A board 200 times stiffer than the shipped ones (10⁶ N/m: ω ≈ 2800 rad/s on the 6R tool's
/// 0.13 kg) bounds the step (1/ω): at the default steps the run stays stable and within 1e-3 of
/// a 0.05 ms integration (RK4 at 1 ms without the bound diverged).
#[test]
fn a_stiff_board_bounds_the_step() {
    let runs = pressing(
        "omni_mecanum_6r.ron",
        Some(&STRETCHED[..]),
        Some(1e6),
        &[5e-5, 1e-3, 5e-3],
    );
    let (reference, peak) = &runs[0];
    assert!(*peak > 100.0, "the tool hits the board ({peak} N)");
    for ((state, _), h) in runs[1..].iter().zip(["1 ms", "5 ms"]) {
        let e = largest_difference(state, reference);
        assert!(e < 1e-3, "at {h}: {e:e} from 0.05 ms");
    }
}
