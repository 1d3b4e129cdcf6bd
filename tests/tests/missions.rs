//! Every shipped mission: it checks clean, runs to its success state on the simulator (as
//! `wmm run` does), and its timeline matches the snapshot.

use wmm_runtime::trace::{EventKind, NoTrace, RunOutcome, timeline};
use wmm_tests::{
    Recorder, compile, rel, root, run, run_sim, shipped_missions as shipped, speed_over_asked,
    windowed_speeds,
};

#[test]
fn shipped_missions_timelines() {
    let paths = shipped();
    assert!(!paths.is_empty());
    for path in paths {
        let (_, compiled) = compile(&path);
        assert!(
            compiled.diagnostics.is_empty(),
            "{} is not clean",
            rel(&path)
        );
        let (_, summary) = run_sim(&path, &mut NoTrace, |c| c);
        assert_eq!(summary.outcome, RunOutcome::Success, "{}", rel(&path));
        let stem = path
            .file_stem()
            .expect("named")
            .to_string_lossy()
            .to_string();
        insta::assert_snapshot!(format!("timeline@{stem}"), timeline(&summary));
    }
}

#[test]
fn shipped_missions_succeed_on_the_ideal_robot_too() {
    // `wmm dry-run`'s backend: the ideal kinematic robot (torque missions run on the simulator).
    for path in shipped() {
        let (_, summary) = run(&path, &mut NoTrace);
        assert_eq!(summary.outcome, RunOutcome::Success, "{}", rel(&path));
    }
}

#[test]
fn hello_ends_within_a_millimetre_of_its_target() {
    let (_, summary) = run(&root().join("missions/hello.wmm"), &mut NoTrace);
    let [x, y] = summary.final_xi[..] else {
        panic!("planar coordinates: {:?}", summary.final_xi)
    };
    let err = ((x - 1.2).powi(2) + (y - 0.8).powi(2)).sqrt();
    assert!(err < 1e-3, "final error {err} m");
    assert_eq!(summary.last_target, Some(vec![1.2, 0.8]));
    assert_eq!(summary.final_state, "finish");
}

#[test]
fn a_mission_that_runs_out_of_time_ends_in_its_failure_state() {
    let (_, summary) = run(&root().join("tests/cases/times_out.wmm"), &mut NoTrace);
    assert_eq!(summary.outcome, RunOutcome::Failure);
    assert_eq!(summary.final_state, "abort");
    // 2 s at 10 ms, the guard `elapsed > 2 s` first holds on tick 201.
    assert_eq!(summary.ticks, 201);
}

#[test]
fn the_same_mission_gives_the_same_timeline() {
    let path = root().join("missions/hello.wmm");
    let a = timeline(&run(&path, &mut NoTrace).1);
    let b = timeline(&run(&path, &mut NoTrace).1);
    assert_eq!(a, b);
}

#[test]
fn shipped_missions_are_formatted() {
    for path in shipped() {
        let src = std::fs::read_to_string(&path).expect("readable");
        let formatted = wmm_lang::fmt::format(&src).expect("formats");
        assert_eq!(
            formatted,
            src,
            "{} is not formatted: run `wmm fmt {}`",
            rel(&path),
            rel(&path)
        );
    }
}

#[test]
fn formatting_is_idempotent_and_keeps_the_meaning() {
    let mut files: Vec<_> = std::fs::read_dir(root().join("tests/bad"))
        .expect("tests/bad")
        .chain(std::fs::read_dir(root().join("tests/cases")).expect("tests/cases"))
        .map(|e| e.expect("entry").path())
        .collect();
    files.sort();
    let mut formatted_some = 0;
    for path in files {
        let src = std::fs::read_to_string(&path).expect("readable");
        let Ok(once) = wmm_lang::fmt::format(&src) else {
            continue;
        };
        formatted_some += 1;
        let twice = wmm_lang::fmt::format(&once).expect("formats again");
        assert_eq!(once, twice, "{}", rel(&path));
        let (a, b) = (wmm_lang::compile(&src), wmm_lang::compile(&once));
        assert_eq!(a.mission, b.mission, "{}", rel(&path));
        assert_eq!(a.diagnostics.len(), b.diagnostics.len(), "{}", rel(&path));
    }
    assert!(formatted_some >= 5, "{formatted_some}");
}

#[test]
fn any_layout_of_hello_formats_to_hello() {
    let hello = std::fs::read_to_string(root().join("missions/hello.wmm")).expect("readable");
    // Drop the indentation and double every blank between tokens (comments are kept as
    // written): the same mission, laid out badly.
    let squeezed: String = hello
        .lines()
        .map(|l| match l.trim_start() {
            c if c.starts_with("//") => c.to_string(),
            code => code.split_whitespace().collect::<Vec<_>>().join("  "),
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert_eq!(wmm_lang::fmt::format(&squeezed).expect("formats"), hello);
}

#[test]
fn inertia_weighting_moves_the_heavy_platform_less() {
    let path = root().join("missions/inertia_weighted.wmm");
    let src = std::fs::read_to_string(&path).expect("readable");
    let identity_src = src.replace("weight inertia", "weight identity");
    let dir = std::env::temp_dir().join(format!("wmm-weight-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("missions")).expect("dir");
    let identity_path = dir.join("missions/identity.wmm");
    std::fs::write(
        &identity_path,
        identity_src.replace("../examples", &format!("{}/examples", root().display())),
    )
    .expect("write");
    let (_, inertia) = run(&path, &mut NoTrace);
    let (_, identity) = run(&identity_path, &mut NoTrace);
    std::fs::remove_dir_all(&dir).ok();
    let travel = |s: &wmm_runtime::RunSummary| s.final_q[2].hypot(s.final_q[3]);
    assert_eq!(inertia.outcome, RunOutcome::Success);
    assert_eq!(identity.outcome, RunOutcome::Success);
    assert!(
        travel(&inertia) < 0.8 * travel(&identity),
        "platform travel: inertia {} m, identity {} m",
        travel(&inertia),
        travel(&identity)
    );
}

/// Each shipped mission on the simulator, with its compiled form: run once, shared by the tests
/// over every trace.
fn shipped_on_the_simulator() -> &'static [(std::path::PathBuf, wmm_lang::ir::Mission, Recorder)] {
    static RUNS: std::sync::OnceLock<Vec<(std::path::PathBuf, wmm_lang::ir::Mission, Recorder)>> =
        std::sync::OnceLock::new();
    RUNS.get_or_init(|| {
        shipped()
            .into_iter()
            .map(|path| {
                let mut rec = Recorder::default();
                let (mission, _) = run_sim(&path, &mut rec, |c| c);
                (path, mission, rec)
            })
            .collect()
    })
}

#[test]
fn no_two_constraints_switch_back_and_forth_within_one_blend_time() {
    // A → B then B → A sooner than the blend of the switch to B: the fast switching the
    // arbitration's hysteresis (per constraint, and between candidates) exists to prevent.
    let (mut switches, mut fast) = (0, Vec::new());
    for (path, _, rec) in shipped_on_the_simulator() {
        let arbitration: Vec<(f64, &Option<String>, &Option<String>, f64)> = rec
            .events
            .iter()
            .filter_map(|e| match &e.kind {
                EventKind::Constraint {
                    from,
                    to,
                    blend_s,
                    always: false,
                    ..
                } => Some((e.t, from, to, *blend_s)),
                _ => None,
            })
            .collect();
        switches += arbitration.len();
        for w in arbitration.windows(2) {
            let ((t1, a, b, blend), (t2, b2, a2, _)) = (w[0], w[1]);
            let back = a.is_some() && b.is_some() && b2 == b && a2 == a;
            if back && t2 - t1 < blend - 1e-9 {
                fast.push(format!(
                    "{}: {} -> {} at {t1:.3} s, back at {t2:.3} s",
                    rel(path),
                    a.as_deref().unwrap_or(""),
                    b.as_deref().unwrap_or("")
                ));
            }
        }
    }
    assert!(
        switches > 20,
        "only {switches} switches over the shipped missions"
    );
    assert!(fast.is_empty(), "{fast:#?}");
}

#[test]
fn the_end_effector_never_outruns_its_adapted_set_point_by_more_than_a_fifth() {
    // wmm_tests::speed_over_asked over every shipped mission, per tick, where the set-point
    // moves at 5 cm/s or more, the drives' lag of a braking set-point aside (tip_over.wmm
    // brakes at 4 m/s²: 8 cm/s): slower, a tick's finite difference is the odometry's jitter
    // and the drives' lag (the next test measures there, over windows). The worst cases are
    // printed by tests/examples/speed_ratio.rs.
    let (mut ticks, mut worst, mut over) = (0, 0.0f64, Vec::new());
    for (path, mission, rec) in shipped_on_the_simulator() {
        for (ratio, t, state) in speed_over_asked(mission, &rec.samples, 0.05) {
            ticks += 1;
            worst = worst.max(ratio);
            if ratio > 1.2 {
                over.push(format!("{ratio:.3}: {} at {t:.3} s in {state}", rel(path)));
            }
        }
    }
    assert!(ticks > 5000, "only {ticks} ticks measured");
    // The measure sees the drives' lag (a ratio above 1 somewhere), or it measures nothing.
    assert!(worst > 1.0, "worst ratio {worst}");
    assert!(over.is_empty(), "{over:#?}");
}

#[test]
fn at_every_speed_the_end_effector_keeps_to_its_adapted_set_point_but_for_the_drives_lag() {
    // wmm_tests::windowed_speeds (0.1 s windows, which take out the odometry's jitter) over
    // every shipped mission: where the asked speed is 2 cm/s or more the tool's is within a
    // fifth of it, but for the drives' lag of the set-point's changes; at every speed, down to
    // rest, it exceeds a fifth more than asked by no more than that lag and 1 mm/s. (Measured: at 2 cm/s or
    // more at most 1.16, experimental_contact_3d; beyond the lag at most 0.9 mm/s. Before
    // the torque contact's release ramped, the 6R left the board at 2.4 times the asked
    // speed; before the 7-dof arm's drives had their armature its wrist rang at rest,
    // 6.9 mm/s beyond the lag.)
    let (mut windows, mut slow, mut worst_ratio, mut over) = (0, 0, 0.0f64, Vec::new());
    for (path, mission, rec) in shipped_on_the_simulator() {
        for w in windowed_speeds(mission, &rec.samples, 0.1) {
            windows += 1;
            if w.asked >= 0.02 {
                worst_ratio = worst_ratio.max(w.real / w.asked);
                if w.real > 1.2 * w.asked + w.lag {
                    over.push(format!(
                        "{}: {:.3} m/s asked {:.3} at {:.2} s in {}",
                        rel(path),
                        w.real,
                        w.asked,
                        w.t,
                        w.state
                    ));
                }
            } else {
                slow += 1;
            }
            if w.real > 1.2 * w.asked + w.lag + 1e-3 {
                over.push(format!(
                    "{}: {:.4} m/s asked {:.4} (lag {:.4}) at {:.2} s in {}",
                    rel(path),
                    w.real,
                    w.asked,
                    w.lag,
                    w.t,
                    w.state
                ));
            }
        }
    }
    // Both regimes are measured, and the drives' lag shows (a ratio above 1).
    assert!(
        windows > 10_000 && slow > 1000,
        "{windows} windows, {slow} slow"
    );
    assert!(worst_ratio > 1.0, "worst ratio {worst_ratio}");
    assert!(over.is_empty(), "{over:#?}");
}
