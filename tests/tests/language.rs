//! The whole language: the examples in `examples/language/` use every construct of
//! docs/language.md; they check clean against their robot and scene, are formatted, and lower to the IR the
//! control core executes (snapshotted). A shipped mission with via-points runs through them.

use std::path::PathBuf;

use wmm_lang::ir::{
    self, AlphaMax, Cmp, Control, Direction, Motion, Operational, Potential, StateKind, Threshold,
};
use wmm_runtime::{
    backend::Kinematic,
    trace::{Event, Sample, TraceError, TraceSink},
};
use wmm_tests::{compile, diagnostics, rel, root};

fn examples() -> Vec<PathBuf> {
    wmm_tests::missions_in("examples/language")
}

fn lowered(path: &std::path::Path) -> ir::Mission {
    let (_, c) = compile(path);
    c.mission.unwrap_or_else(|| panic!("{}", diagnostics(path)))
}

#[test]
fn the_language_examples_check_clean_and_are_formatted() {
    let paths = examples();
    assert!(paths.len() >= 2);
    for path in paths {
        assert_eq!(diagnostics(&path), "", "{} is not clean", rel(&path));
        let src = std::fs::read_to_string(&path).expect("readable");
        assert_eq!(
            wmm_lang::fmt::format(&src).expect("formats"),
            src,
            "{} is not formatted",
            rel(&path)
        );
        let stem = path
            .file_stem()
            .expect("named")
            .to_string_lossy()
            .to_string();
        insta::assert_debug_snapshot!(format!("ir@{stem}"), lowered(&path));
    }
}

#[test]
fn the_contact_transition_lowers_to_si_with_its_hysteresis() {
    let m = lowered(&root().join("examples/language/contact_transition.wmm"));
    assert_eq!(m.control, Control::Kinematic);
    assert_eq!(m.operational, Operational::Planar);
    assert_eq!(m.actuator_period_s, Some(0.005));
    assert_eq!(m.blend_s, 0.4);
    assert_eq!(m.slow_down_alpha, Some(0.2));
    assert_eq!(m.alpha_max, AlphaMax::Value(1.0));
    assert_eq!(m.scene.as_deref(), Some("../scenes/board.ron"));
    let limits = &m.constraints[1];
    assert_eq!(
        limits.potential,
        Potential::JointLimits {
            joints: vec!["shoulder".into(), "elbow".into()]
        }
    );
    let deg = std::f64::consts::PI / 180.0;
    let (a, r) = (limits.activate.expect("a"), limits.release.expect("r"));
    assert_eq!(a.cmp, Cmp::Lt);
    assert!((a.value - 10.0 * deg).abs() < 1e-15 && (r.value - 20.0 * deg).abs() < 1e-15);
    assert_eq!(
        m.constraints[0].release,
        Some(Threshold {
            cmp: Cmp::Gt,
            value: 0.8
        })
    );
    assert_eq!(m.constraints[0].gain, 2.0);
    assert_eq!(m.constraints[0].blend_s, Some(0.3));
    assert!(m.constraints[2].default);
    assert_eq!(
        m.constraints[3].potential,
        Potential::ImpactReduction {
            normal: Direction::Surface("board".into())
        }
    );
    let StateKind::Task(approach) = &m.states[0].kind else {
        panic!("approach first")
    };
    assert_eq!(
        approach.motion,
        Some(Motion::MoveTo {
            via: vec![vec![1.2, 0.8]],
            target: vec![2.302, 1.2],
            profile: ir::Trapezoid {
                vmax_mps: 0.15,
                amax_mps2: 0.1,
                angular: None
            }
        })
    );
    assert_eq!(approach.uses[0].constraint, 3);
    assert_eq!(approach.uses[0].within, Some((0.2, "board".into())));
    let StateKind::Task(slide) = &m.states[1].kind else {
        panic!("slide second")
    };
    let push = slide.push.as_ref().expect("push");
    assert_eq!((push.force_n, push.kp, push.ki), (10.0, 0.002, 0.02));
    assert_eq!(slide.ignores, [0]);
    assert_eq!(slide.transitions[1].hold_s, Some(0.2));
}

#[test]
fn a_written_normal_is_normalised() {
    let src = "mission \"m\" { robot \"r\" period 10 ms
        constraint soft = impact_reduction(normal(3, 4)) default
        task a { hold on elapsed > 1 s -> z } final z }";
    let c = wmm_lang::compile(src);
    let m = c.mission.expect("lowered");
    assert_eq!(
        m.constraints[0].potential,
        Potential::ImpactReduction {
            normal: Direction::Vector([0.6, 0.8, 0.0])
        }
    );
}

#[test]
fn the_contact_transition_runs_to_its_success_state() {
    let path = root().join("examples/language/contact_transition.wmm");
    let (_, summary) = wmm_tests::run(&path, &mut wmm_runtime::trace::NoTrace);
    assert_eq!(summary.final_state, "finish");
}

#[test]
fn armijo_runs_under_torque_control() {
    // Refused until the line search had a torque form: it runs on the simulator, torques
    // commanded on every tick, α_s within its bound.
    let path = root().join("tests/cases/torque_armijo.wmm");
    let mut rec = wmm_tests::Recorder::default();
    let (_, summary) = wmm_tests::run_sim(&path, &mut rec, |c| c);
    assert_eq!(summary.final_state, "finish");
    assert!(rec.samples.len() > 90);
    assert!(rec.samples.iter().all(|s| !s.torque.is_empty()));
    assert!(rec.samples.iter().all(|s| s.alpha > 0.0 && s.alpha <= 1.0));
}

#[test]
fn the_run_loop_refuses_what_it_does_not_execute_yet() {
    for (path, what) in [
        (
            "tests/cases/torque.wmm",
            "torque control of a robot with 3 actuators for 4 control inputs",
        ),
        (
            "tests/cases/signal_guard.wmm",
            "the guard on `signal deadman`: the kinematic backend publishes no signal `deadman`",
        ),
    ] {
        let path = root().join(path);
        let m = lowered(&path);
        let model = wmm_tests::robot_for(&path, &m.robot);
        let mut backend = Kinematic::new(&model);
        let err = wmm_runtime::run(
            &m,
            &model,
            &mut backend,
            &mut wmm_runtime::trace::NoTrace,
            &wmm_runtime::RunConfig::default(),
        )
        .expect_err("refused");
        assert!(err.to_string().contains(what), "{err}");
    }
}

/// One tick: time, position, set-point and set-point velocity.
type Tick = (f64, [f64; 2], [f64; 2], [f64; 2]);

/// Keeps every sample's position and set-point.
#[derive(Default)]
struct Samples(Vec<Tick>);

/// The plane's two coordinates of a sample's vector.
fn xy(v: &[f64]) -> [f64; 2] {
    [v[0], v[1]]
}

impl TraceSink for Samples {
    fn event(&mut self, _: &Event) -> Result<(), TraceError> {
        Ok(())
    }
    fn sample(&mut self, s: &Sample) -> Result<(), TraceError> {
        self.0
            .push((s.t, xy(&s.xi), xy(&s.xi_ref), xy(&s.xi_dot_ref)));
        Ok(())
    }
}

#[test]
fn via_points_are_visited_in_order_at_rest() {
    let path = root().join("missions/via_points.wmm");
    let mut samples = Samples::default();
    let (_, summary) = wmm_tests::run(&path, &mut samples);
    assert_eq!(summary.final_state, "finish");
    let points = [[0.9, 0.7], [1.4, 0.9], [1.0, 0.0]];
    // Within one 10 ms tick of a rest at a point, a 0.3 m/s² profile moves at most
    // ½ a dt² = 15 µm and at a·dt = 3 mm/s.
    let (amax, dt) = (0.3, 0.01);
    let mut from = 0;
    for p in points {
        // The set-point comes to rest at the point, after the previous one.
        let k = samples.0[from..]
            .iter()
            .position(|(_, _, r, v)| {
                (r[0] - p[0]).hypot(r[1] - p[1]) <= 0.5 * amax * dt * dt + 1e-12
                    && v[0].hypot(v[1]) <= amax * dt + 1e-12
            })
            .unwrap_or_else(|| panic!("the set-point never rests at {p:?}"))
            + from;
        let (_, xi, _, _) = samples.0[k];
        let err = (xi[0] - p[0]).hypot(xi[1] - p[1]);
        assert!(err < 2e-3, "{err} m from {p:?}");
        from = k;
    }
}

#[test]
fn the_formatter_lays_out_every_construct() {
    for path in examples() {
        let src = std::fs::read_to_string(&path).expect("readable");
        // The canonical layout without comments and blank lines...
        let want: String = src
            .lines()
            .filter(|l| !l.trim().is_empty() && !l.trim_start().starts_with("//"))
            .map(|l| format!("{l}\n"))
            .collect();
        // ... is what the formatter makes of the same tokens squeezed onto one line, with
        // irregular spacing.
        let squeezed = want
            .lines()
            .map(str::trim)
            .collect::<Vec<_>>()
            .join("   ")
            .replace(", ", ",")
            .replace("( ", "(");
        let got = wmm_lang::fmt::format(&squeezed).expect("formats");
        assert_eq!(got, want, "{}", rel(&path));
        assert_eq!(
            wmm_lang::compile(&squeezed).mission,
            Some(lowered(&path)),
            "same meaning"
        );
    }
}

#[test]
fn the_parser_and_fmt_share_one_whitespace_and_skip_a_byte_order_mark() {
    // Before: the parser took any Unicode whitespace and `wmm fmt` then refused the file
    // with an unlocated "has syntax errors"; a BOM was "found `\u{feff}`".
    let src = "mission \"m\" {\n    period 10 ms\n\tfinal f\r\n}\n";
    let bom = format!("\u{FEFF}{src}");
    let once = wmm_lang::fmt::format(&bom).expect("a BOM is skipped");
    assert!(once.starts_with('\u{FEFF}'), "and kept by fmt");
    assert_eq!(wmm_lang::fmt::format(&once).expect("again"), once);
    for (c, name) in [
        ('\u{A0}', "a non-breaking space"),
        ('\u{3000}', "an ideographic space"),
        ('\u{2028}', "a line separator"),
        ('\u{85}', "a next-line control (NEL)"),
        ('\u{B}', "a vertical tab"),
        ('\u{FEFF}', "a byte order mark not at the start"),
    ] {
        let bad = src.replace("period 10", &format!("period{c}10"));
        let diags = wmm_lang::fmt::format(&bad).expect_err("refused");
        let d = diags.first().expect("a diagnostic");
        assert_eq!(d.code, "wmm::parse::syntax");
        let code = format!("U+{:04X}", u32::from(c));
        assert!(
            d.message.contains(name) && d.message.contains(&code),
            "{}",
            d.message
        );
        let at = bad.find(c).expect("there");
        assert_eq!(d.labels[0].span, wmm_lang::Span::new(at, at + c.len_utf8()));
    }
}
