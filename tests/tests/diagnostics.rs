//! Bad inputs: every mission in `tests/bad/` and every robot file in `tests/bad_robots/` is
//! rendered as the user sees it and snapshotted; none may panic or pass without a diagnostic.

use std::path::Path;

use wmm_tests::{diagnostics, rel};

#[test]
fn bad_missions() {
    insta::glob!("../bad", "*.wmm", |path: &Path| {
        let (_, compiled) = wmm_tests::compile(path);
        assert_eq!(
            compiled.mission.is_none(),
            compiled.has_errors(),
            "{}",
            rel(path)
        );
        // Every file has a problem, in the mission or against its robot or scene: an error,
        // or a warning a user should see.
        let shown = diagnostics(path);
        assert!(!shown.is_empty(), "{} has no diagnostic", rel(path));
        insta::assert_snapshot!(shown);
    });
}

#[test]
fn bad_robots() {
    insta::glob!("../bad_robots", "*.ron", |path: &Path| {
        let src = std::fs::read_to_string(path).expect("readable");
        // The files it refers to are read beside it, as `wmm check` does.
        let mut read = wmm_tests::read_beside(path);
        let diags = match wmm_runtime::files::robot::load_with(&src, &mut read)
            .map_err(|e| e.diagnostics().to_vec())
        {
            Ok(_) => panic!("{} loads", rel(path)),
            Err(d) => d,
        };
        assert!(!diags.is_empty());
        insta::assert_snapshot!(wmm_lang::render(&diags, &rel(path), &src));
    });
}

#[test]
fn bad_scenes() {
    insta::glob!("../bad_scenes", "*.ron", |path: &Path| {
        let src = std::fs::read_to_string(path).expect("readable");
        let diags = match wmm_runtime::files::scene::load(&src) {
            Ok(_) => panic!("{} loads", rel(path)),
            Err(d) => d,
        };
        assert!(!diags.is_empty());
        insta::assert_snapshot!(wmm_lang::render(&diags, &rel(path), &src));
    });
}

/// Every mission file under `dir` (recursively).
fn missions_under(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).expect("a folder").flatten() {
        let p = e.path();
        if p.is_dir() {
            missions_under(&p, out);
        } else if p.extension().is_some_and(|x| x == "wmm") {
            out.push(p);
        }
    }
}

#[test]
fn a_mission_checked_a_task_at_a_time_gets_the_whole_trees_diagnostics() {
    // `wmm check` of a large mission parses it without its tasks, then checks each task
    // against the mission, the robot and the scene in turn: every mission of the repository
    // (the bad ones, the shipped ones, the examples, the test cases), with and without
    // parameter overrides (good and bad), gives the same reports — the same diagnostics in
    // the same order, in every file — and the same outline either way.
    let root = wmm_tests::root();
    let mut files = Vec::new();
    for dir in ["tests", "missions", "examples"] {
        missions_under(&root.join(dir), &mut files);
    }
    files.sort();
    assert!(files.len() > 120, "{} missions", files.len());
    let sets: [&[(String, String)]; 3] = [
        &[],
        &[("speed".into(), "0.25 m/s".into())],
        &[
            ("speed".into(), "3 s".into()),
            ("nothing".into(), "1".into()),
        ],
    ];
    let mut read = |p: &Path| std::fs::read_to_string(root.join(p)).map_err(|e| e.to_string());
    let show = |l: &wmm_runtime::files::project::Loaded| {
        l.reports
            .iter()
            .map(|r| format!("{}: {:?}", r.name, r.diagnostics))
            .collect::<Vec<_>>()
    };
    let mut compared = 0;
    for path in &files {
        let src = std::fs::read_to_string(path).expect("readable");
        let name = Path::new(&rel(path)).to_path_buf();
        for overrides in sets {
            let whole =
                wmm_runtime::files::project::check(&name, src.clone(), overrides, &mut read);
            let by_tasks = wmm_runtime::files::project::check_by_tasks(
                &name,
                src.clone(),
                overrides,
                &mut read,
            );
            assert_eq!(show(&by_tasks), show(&whole), "{}", rel(path));
            assert_eq!(by_tasks.outline, whole.outline, "{}", rel(path));
            compared += whole
                .reports
                .iter()
                .map(|r| r.diagnostics.len())
                .sum::<usize>();
        }
    }
    assert!(compared > 500, "{compared} diagnostics compared");
}

#[test]
fn the_bad_corpus_is_large() {
    let n = std::fs::read_dir(wmm_tests::root().join("tests/bad"))
        .expect("tests/bad")
        .count();
    assert!(n >= 40, "{n} bad missions");
}

#[test]
fn unknown_task_has_code_span_and_hint() {
    let src = std::fs::read_to_string(wmm_tests::root().join("tests/bad/unknown_task.wmm"))
        .expect("readable");
    let compiled = wmm_lang::compile(&src);
    let d = compiled
        .diagnostics
        .iter()
        .find(|d| d.code == "wmm::check::unknown_task")
        .expect("reported");
    assert_eq!(&src[d.labels[0].span.start..d.labels[0].span.end], "finsh");
    assert_eq!(d.help.as_deref(), Some("did you mean `finish`?"));
}

#[test]
fn bad_urdf_arm() {
    let path = wmm_tests::root().join("tests/bad_urdf/robot.ron");
    let src = std::fs::read_to_string(&path).expect("readable");
    let mut read = wmm_tests::read_beside(path.as_ref());
    match wmm_runtime::files::robot::load_with(&src, &mut read) {
        Err(wmm_runtime::files::robot::LoadError::Urdf {
            path,
            src,
            diagnostics,
        }) => {
            assert_eq!(path, "broken.urdf");
            assert_eq!(diagnostics.len(), 2, "{diagnostics:?}");
            insta::assert_snapshot!(wmm_lang::render(
                &diagnostics,
                "tests/bad_urdf/broken.urdf",
                &src
            ));
        }
        other => panic!("expected URDF diagnostics, got {other:?}"),
    }
}

#[test]
fn bad_urdf_files() {
    // A robot file in `tests/bad_urdf/` with the URDF it names; `robot.ron` has its own test.
    insta::glob!("../bad_urdf", "malformed*.ron", |path: &Path| {
        let src = std::fs::read_to_string(path).expect("readable");
        let mut read = wmm_tests::read_beside(path);
        match wmm_runtime::files::robot::load_with(&src, &mut read) {
            Err(wmm_runtime::files::robot::LoadError::Urdf {
                path: urdf,
                src,
                diagnostics,
            }) => insta::assert_snapshot!(wmm_lang::render(
                &diagnostics,
                &format!("tests/bad_urdf/{urdf}"),
                &src
            )),
            other => panic!("{}: expected URDF diagnostics, got {other:?}", rel(path)),
        }
    });
}

#[test]
fn bad_inputs() {
    insta::glob!("../bad_inputs", "*.csv", |path: &Path| {
        let src = std::fs::read_to_string(path).expect("readable");
        let diags = match wmm_runtime::files::input::load(&src) {
            Ok(_) => panic!("{} loads", rel(path)),
            Err(d) => d,
        };
        assert!(!diags.is_empty());
        insta::assert_snapshot!(wmm_lang::render(&diags, &rel(path), &src));
    });
}

/// Missions compiled with the overrides their first line gives (`// set: NAME=VALUE`), as
/// `wmm check --set NAME=VALUE` does.
#[test]
fn bad_overrides() {
    insta::glob!("../bad_overrides", "*.wmm", |path: &Path| {
        let src = std::fs::read_to_string(path).expect("readable");
        let set = src
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("// set: "))
            .expect("a first line `// set: NAME=VALUE`");
        let (name, value) = set.split_once('=').expect("NAME=VALUE");
        let compiled = wmm_lang::compile_with(&src, &[(name.to_string(), value.to_string())]);
        assert!(compiled.has_errors(), "{}", rel(path));
        insta::assert_snapshot!(wmm_lang::render(&compiled.diagnostics, &rel(path), &src));
    });
}

#[test]
fn a_label_past_column_65535_and_thousands_of_errors_render_without_panic_in_bounded_output() {
    // miette pads to a label's column and panicked past 65 535 ("Formatting argument out of
    // range"): a label on a long line is shown on an excerpt of it. And however many
    // diagnostics a file has, 50 are rendered, then a count of the rest.
    let far = 70_000;
    let src = format!("{}bogus", " ".repeat(far));
    let d = wmm_lang::diag::Diagnostic::error("wmm::test::far", "far away")
        .label(wmm_lang::span::Span::new(far, far + 5), "here");
    let shown = wmm_lang::render(std::slice::from_ref(&d), "far.wmm", &src);
    assert!(
        shown.contains("far.wmm, line 1 from column 69941"),
        "{shown}"
    );
    assert!(
        shown.contains("…") && shown.contains("bogus") && shown.len() < 2_000,
        "{shown}"
    );
    // A long line beside the label's: the excerpt too, not the 70 kB line.
    let src = format!("a\n{}\nbogus", " ".repeat(far));
    let at = src.len() - 5;
    let d = wmm_lang::diag::Diagnostic::error("wmm::test::near", "near a long line")
        .label(wmm_lang::span::Span::new(at, at + 5), "here");
    let shown = wmm_lang::render(std::slice::from_ref(&d), "near.wmm", &src);
    assert!(
        shown.contains("near.wmm, line 3 from column 1") && shown.len() < 2_000,
        "{shown}"
    );
    let many: Vec<_> = (0..10_000)
        .map(|k| {
            wmm_lang::diag::Diagnostic::error("wmm::test::many", format!("problem {k}"))
                .label(wmm_lang::span::Span::new(0, 1), "")
        })
        .collect();
    let shown = wmm_lang::render(&many, "many.wmm", "x");
    assert_eq!(
        shown.matches("problem ").count(),
        wmm_lang::diag::MAX_RENDERED
    );
    assert!(
        shown.ends_with("… and 9950 more in `many.wmm` (9950 errors, 0 warnings)\n"),
        "{}",
        &shown[shown.len() - 200..]
    );
}

#[test]
fn a_robot_or_scene_file_may_start_with_a_byte_order_mark() {
    // Before: "expected opening `(` for struct `Robot`" at the BOM.
    for (file, scene) in [
        ("examples/robots/unicycle_2r.ron", false),
        ("examples/scenes/board.ron", true),
    ] {
        let src = std::fs::read_to_string(wmm_tests::root().join(file)).expect("readable");
        let bom = format!("\u{FEFF}{src}");
        if scene {
            wmm_runtime::files::scene::load(&bom).expect("loads");
        } else {
            wmm_runtime::files::robot::load(&bom).expect("loads");
        }
        // And a later problem is still located in the original text.
        let head = if scene { "Scene(" } else { "Robot(" };
        let bad = bom.replacen(head, &head.replace('(', "["), 1);
        let diags = if scene {
            wmm_runtime::files::scene::load(&bad).expect_err("refused")
        } else {
            wmm_runtime::files::robot::load(&bad).expect_err("refused")
        };
        let at = diags[0].labels[0].span.start;
        assert!(
            bad[at..].starts_with('['),
            "{file}: at {at}: {:?}",
            &bad[at..at + 10]
        );
    }
}

/// Every fix a diagnostic offers (an editor's quick fix: "did you mean", the hysteresis the
/// right way round), applied to its file, removes that diagnostic and adds no error.
#[test]
fn every_offered_fix_mends_its_diagnostic() {
    let root = wmm_tests::root();
    let mut files = Vec::new();
    missions_under(&root.join("tests/bad"), &mut files);
    let mut read = |p: &Path| std::fs::read_to_string(root.join(p)).map_err(|e| e.to_string());
    let mut fixed = std::collections::BTreeMap::<&str, usize>::new();
    for path in &files {
        let src = std::fs::read_to_string(path).expect("readable");
        let name = Path::new(&rel(path)).to_path_buf();
        let before = wmm_runtime::files::project::check(&name, src.clone(), &[], &mut read);
        let Some(report) = before.reports.first() else {
            continue;
        };
        let count = |l: &wmm_runtime::files::project::Loaded, code: &str| {
            l.reports.first().map_or(0, |r| {
                r.diagnostics.iter().filter(|d| d.code == code).count()
            })
        };
        for d in &report.diagnostics {
            let Some(fix) = &d.fix else { continue };
            let mended = fix.apply(&src).expect("the fix's spans are in its file");
            assert_ne!(mended, src, "{}: {} changes nothing", rel(path), fix.title);
            let after = wmm_runtime::files::project::check(&name, mended.clone(), &[], &mut read);
            assert!(
                count(&after, d.code) < count(&before, d.code),
                "{}: `{}` still reports {} after the fix:\n{mended}",
                rel(path),
                fix.title,
                d.code
            );
            assert!(
                after.errors() < before.errors(),
                "{}: `{}` did not lower the errors ({} → {})",
                rel(path),
                fix.title,
                before.errors(),
                after.errors()
            );
            *fixed.entry(d.code).or_default() += 1;
        }
    }
    for code in [
        "wmm::check::unknown_task",
        "wmm::check::unknown_unit",
        "wmm::check::unknown_constraint",
        "wmm::check::release_wrong_side",
    ] {
        assert!(
            fixed.contains_key(code),
            "no fix of {code} tried: {fixed:?}"
        );
    }
    assert!(fixed.values().sum::<usize>() >= 10, "{fixed:?}");
}
