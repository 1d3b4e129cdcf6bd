//! The guards and items of missions/watchdog.wmm, each doing what docs/language.md says: a
//! signal scripted in the scene, `tracking_error` against `error`, `contact at`, and `use …
//! within … release` with its hysteresis. Variants are written beside a scratch copy of the
//! mission and its scene.

use wmm_runtime::trace::{EventKind, NoTrace};
use wmm_tests::{Recorder, root, run_sim};

/// missions/watchdog.wmm with `edit` applied to it and `scene_edit` to its scene, written into
/// a scratch folder (the robot's path made absolute): the path to run.
fn variant(
    tag: &str,
    edit: &dyn Fn(String) -> String,
    scene_edit: &dyn Fn(String) -> String,
) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("wmm-guards-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch");
    let scene =
        std::fs::read_to_string(root().join("examples/scenes/lab_signals.ron")).expect("scene");
    std::fs::write(dir.join("scene.ron"), scene_edit(scene)).expect("written");
    let src = std::fs::read_to_string(root().join("missions/watchdog.wmm"))
        .expect("mission")
        .replace("\"../examples/scenes/lab_signals.ron\"", "\"scene.ron\"")
        .replace("\"../", &format!("\"{}/", root().display()));
    let path = dir.join("watchdog.wmm");
    std::fs::write(&path, edit(src)).expect("written");
    path
}

/// When the run entered `state` first, s.
fn entered(summary: &wmm_runtime::trace::RunSummary, state: &str) -> Option<f64> {
    summary.events.iter().find_map(|e| match &e.kind {
        EventKind::Entered { state: s, .. } if s == state => Some(e.t),
        _ => None,
    })
}

#[test]
fn the_watchdog_mission_waits_for_its_signal_presses_and_releases_impact_reduction_late() {
    let mut rec = Recorder::default();
    let (_, summary) = run_sim(&root().join("missions/watchdog.wmm"), &mut rec, |c| c);
    assert_eq!(summary.final_state, "finish");
    // The scene's script presses the dead-man at 1.5 s: the approach starts then.
    assert_eq!(entered(&summary, "approach"), Some(1.5));
    // Contact at 2 N: the last approach tick read 2 N or less, the first press tick more.
    let last = rec
        .samples
        .iter()
        .rfind(|s| s.state == "approach")
        .expect("approach");
    let first = rec
        .samples
        .iter()
        .find(|s| s.state == "press")
        .expect("press");
    let norm = |f: &[f64; 3]| f.iter().map(|x| x * x).sum::<f64>().sqrt();
    assert!(norm(&last.force) <= 2.0 && norm(&first.force) > 2.0);
    // Used within 0.5 m of the board, released beyond 0.6 m: in retreat `leave` stays on
    // through the band and gives way just past 0.6 m.
    let board_x = 2.3;
    let retreat: Vec<_> = rec
        .samples
        .iter()
        .filter(|s| s.state == "retreat")
        .collect();
    let band: Vec<_> = retreat
        .iter()
        .filter(|s| (0.5..0.6).contains(&(board_x - s.xi[0])))
        .collect();
    assert!(band.len() > 20, "{} ticks in the band", band.len());
    assert!(band.iter().all(|s| s.constraint == "leave"));
    let off = retreat
        .iter()
        .find(|s| s.constraint != "leave" && board_x - s.xi[0] > 0.3)
        .expect("released");
    let at = board_x - off.xi[0];
    assert!((0.6..0.61).contains(&at), "released at {at} m");
}

#[test]
fn a_tracking_watchdog_on_error_would_fire_at_once_and_on_tracking_error_does_not() {
    // `error` is the distance to the target: 2.4 m away as the approach starts.
    let path = variant(
        "error",
        &|s| {
            s.replace(
                "on tracking_error > 5 cm -> lost",
                "on error > 5 cm -> lost",
            )
        },
        &|s| s,
    );
    let (_, summary) = run_sim(&path, &mut NoTrace, |c| c);
    assert_eq!(summary.final_state, "lost");
    // On the approach's first tick after the one that entered it (20 ms).
    assert_eq!(entered(&summary, "lost"), Some(1.52));
    // `tracking_error` fires when the tool falls behind its set-point: at a 0.2 mm threshold,
    // during the profile.
    let path = variant(
        "tight",
        &|s| {
            s.replacen(
                "on tracking_error > 5 cm -> lost",
                "on tracking_error > 0.2 mm -> lost",
                1,
            )
        },
        &|s| s,
    );
    let (_, summary) = run_sim(&path, &mut NoTrace, |c| c);
    assert_eq!(summary.final_state, "lost");
    let t = entered(&summary, "lost").expect("lost");
    assert!(t > 1.5, "fired at {t} s, in the approach");
}

#[test]
fn the_dead_man_let_go_stops_the_mission() {
    // The script lets it go at 8 s (into the approach) instead of 30 s.
    let path = variant("deadman", &|s| s, &|s| {
        s.replace("(\"deadman\", 0.0, 30.0)", "(\"deadman\", 0.0, 8.0)")
    });
    let (_, summary) = run_sim(&path, &mut NoTrace, |c| c);
    assert_eq!(summary.final_state, "stop");
    assert_eq!(entered(&summary, "stop"), Some(8.0));
}

#[test]
fn without_contact_at_the_robot_files_threshold_holds_and_the_mission_overrides_it() {
    let l = wmm_tests::load(&root().join("missions/watchdog.wmm"), &[]);
    assert_eq!(
        wmm_runtime::run::support::contact_threshold_n(&l.mission, &l.model),
        2.0
    );
    let mut m = l.mission.clone();
    m.contact_threshold_n = None;
    assert_eq!(
        wmm_runtime::run::support::contact_threshold_n(&m, &l.model),
        1.0
    );
    let mut model = l.model.clone();
    model.sensors.contact_threshold_n = Some(3.0);
    assert_eq!(
        wmm_runtime::run::support::contact_threshold_n(&m, &model),
        3.0
    );
    assert_eq!(
        wmm_runtime::run::support::contact_threshold_n(&l.mission, &model),
        2.0
    );
}

/// `tip_margin` read by a guard: the robot stands 0.156 m inside its support polygon at home
/// (`wmm robot`), so on the approach's first tick a watchdog at 30 cm fires, and so does a guard
/// `tip_margin > 10 cm`: the run loop's margin there is the static one's, between the two.
#[test]
fn a_tip_over_watchdog_reads_the_margin_of_the_zero_moment_point() {
    let with = |guard: &str| {
        let guard = guard.to_string();
        variant(
            &format!("tip{}", guard.len()),
            &move |s| {
                s.replace(
                    "on tracking_error > 5 cm -> lost",
                    &format!("on {guard} -> lost"),
                )
            },
            &|s| s,
        )
    };
    for guard in ["tip_margin < 30 cm", "tip_margin > 10 cm"] {
        let (_, summary) = run_sim(&with(guard), &mut NoTrace, |c| c);
        assert_eq!(summary.final_state, "lost", "{guard}");
        assert_eq!(entered(&summary, "lost"), Some(1.52), "{guard}");
    }
    // At 10 cm the other way it does not fire then.
    let mut rec = Recorder::default();
    let (_, summary) = run_sim(&with("tip_margin < 10 cm"), &mut rec, |c| c);
    assert_ne!(entered(&summary, "lost"), Some(1.52));
    // The trace records the margin it measured, each tick: the static one still.
    let tips: Vec<f64> = rec.samples.iter().filter_map(|s| s.tip_margin_m).collect();
    assert!(
        tips.len() + 1 >= rec.samples.len(),
        "{} of {}",
        tips.len(),
        rec.samples.len()
    );
    assert!((tips[0] - 0.1555).abs() < 5e-4, "{}", tips[0]);
    // The robot has no μ: no slip margin, read back as absent.
    assert!(
        rec.samples
            .iter()
            .all(|s| s.slip_margin.is_none_or(f64::is_nan))
    );
    // A mission whose guards read neither records neither.
    let mut rec = Recorder::default();
    run_sim(&root().join("missions/hello.wmm"), &mut rec, |c| c);
    assert!(
        rec.samples
            .iter()
            .all(|s| s.tip_margin_m.is_none() && s.slip_margin.is_none())
    );
}

/// `carry` on entering a task: the watchdog mission's `wait` carrying 3 kg at 5 cm beyond the
/// tool point. The run watches the ground (it carries a payload), so it measures the margins
/// each tick: while the robot waits, still, the margin is the one of the whole body's
/// dynamics at rest with the payload on the last link (the ZMP below the centre of mass, which
/// the payload moves), not the unloaded one.
#[test]
fn a_carried_payload_moves_the_measured_tip_over_margin() {
    use wmm_runtime::dynamics::{Tree, stability};
    let path = variant(
        "carry",
        &|s| {
            s.replace("        hold\n        on signal deadman > 0.5 -> approach", "        carry 3 kg at (0 m, 0 m, 5 cm)\n        hold\n        on signal deadman > 0.5 -> approach")
                .replace("        use soft within 0.5 m of board release 0.6 m", "        carry none\n        use soft within 0.5 m of board release 0.6 m")
        },
        &|s| s,
    );
    let mut rec = Recorder::default();
    let (m, _) = run_sim(&path, &mut rec, |c| c);
    assert!(m.watches_ground());
    let l = wmm_tests::load(&path, &[]);
    let model = &l.model;
    let at_rest = |payload: Option<&wmm_runtime::model::Body>, q: &[f64]| {
        let mut tree = Tree::whole(model);
        tree.set_payload(model, payload);
        let zero = vec![0.0; model.n()];
        let r = stability::ground_reaction(model, &tree, q, &zero, &zero, &Default::default());
        let z = stability::zmp(&r).expect("on the ground");
        stability::tip_margin(
            &z,
            &stability::support_polygon(&stability::contact_points(model, &tree, q)),
        )
    };
    let payload = wmm_runtime::model::Body {
        mass: 3.0,
        com: nalgebra::Vector3::new(0.0, 0.0, 0.05),
        inertia: nalgebra::Matrix3::zeros(),
    };
    let waiting: Vec<_> = rec.samples.iter().filter(|s| s.state == "wait").collect();
    assert!(waiting.len() > 10, "{} ticks waiting", waiting.len());
    let s = waiting[5];
    let want = at_rest(Some(&payload), &s.q);
    let got = s.tip_margin_m.expect("measured");
    assert!((got - want).abs() < 5e-4, "{got} vs {want}");
    // 3 kg moves it by 2.3 mm: ten times the measurement's difference from the model's.
    let unloaded = at_rest(None, &s.q);
    assert!((want - unloaded).abs() > 2e-3, "{want} vs {unloaded}");
    // `carry none` in `approach` releases it: the tip-over potential's and the margins' model
    // are the robot's own again (the run goes on to the board).
    assert!(rec.samples.iter().any(|s| s.state == "approach"));
}
