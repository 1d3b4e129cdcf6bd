//! Arbitrary input never panics and always terminates: random bytes, random edits of a real
//! mission, and pathological nesting.

use wmm_tests::{Lcg, root};

const PIECES: &[&str] = &[
    "mission",
    "task",
    "final",
    "robot",
    "period",
    "move",
    "to",
    "on",
    "done",
    "elapsed",
    "->",
    "{",
    "}",
    "(",
    ")",
    ",",
    "\"",
    "\n",
    " ",
    "1.5",
    "m",
    "ms",
    "m/s",
    "//",
    "é",
    "\u{0}",
    "-",
    ">",
    "trapezoid",
    "vmax",
    "amax",
    "1e999",
    "failure",
    "x",
    "constraint",
    "=",
    "obstacle_distance",
    "joint_limits",
    "manipulability",
    "impact_reduction",
    "normal",
    "default",
    "activate",
    "release",
    "when",
    "distance",
    "margin",
    "<",
    "blend",
    "slow_down",
    "alpha",
    "alpha_max",
    "armijo",
    "via",
    "along",
    "tangent",
    "by",
    "hold",
    "push",
    "gains",
    "kp",
    "teleop",
    "limits",
    "use",
    "ignore",
    "within",
    "of",
    "contact",
    "signal",
    "force",
    "N",
    "deg",
    "and",
    "or",
    "not",
    "for",
    "scene",
    "actuator",
    "operational",
    "pose",
];

fn compile_all(src: &str) {
    let c = wmm_lang::compile(src);
    // Checked a task at a time, the same diagnostics in the same order.
    let mut exists = |_: &str| false;
    let by_tasks = wmm_lang::check_by_tasks(src, &[]).finish(&mut wmm_lang::facts::Facts {
        robot: None,
        scene: None,
        exists: &mut exists,
    });
    assert_eq!(
        format!("{:?}", by_tasks.diagnostics),
        format!("{:?}", c.diagnostics),
        "{src:?}"
    );
    assert_eq!(
        by_tasks.outline,
        c.outline().map(|(n, t, f)| (n.to_string(), t, f)),
        "{src:?}"
    );
    // The formatter either refuses or gives a layout that formats to itself.
    if let Ok(once) = wmm_lang::fmt::format(src) {
        assert_eq!(
            wmm_lang::fmt::format(&once).ok().as_ref(),
            Some(&once),
            "{src:?}"
        );
    }
    // Rendering must not panic either, whatever the spans.
    let _ = wmm_lang::render(&c.diagnostics, "fuzz.wmm", src);
    for d in &c.diagnostics {
        for l in &d.labels {
            assert!(
                l.span.start <= l.span.end && l.span.end <= src.len(),
                "{d:?} in {src:?}"
            );
        }
    }
}

#[test]
fn random_token_soup() {
    let mut rng = Lcg(1);
    for _ in 0..4000 {
        let n = rng.below(60);
        let src: String = (0..n).map(|_| PIECES[rng.below(PIECES.len())]).collect();
        compile_all(&src);
    }
}

#[test]
fn random_edits_of_a_real_mission() {
    let hello = std::fs::read_to_string(root().join("missions/hello.wmm")).expect("readable");
    let mut rng = Lcg(2);
    for _ in 0..3000 {
        let mut s: Vec<char> = hello.chars().collect();
        for _ in 0..1 + rng.below(4) {
            let at = rng.below(s.len() + 1);
            match rng.below(3) {
                0 if at < s.len() => {
                    s.remove(at);
                }
                1 => {
                    let piece = PIECES[rng.below(PIECES.len())];
                    for (k, c) in piece.chars().enumerate() {
                        s.insert(at + k, c);
                    }
                }
                _ => s.truncate(at),
            }
        }
        compile_all(&s.into_iter().collect::<String>());
    }
}

#[test]
fn random_edits_of_the_full_language_examples() {
    let mut rng = Lcg(4);
    for name in ["contact_transition.wmm", "teleop.wmm"] {
        let src =
            std::fs::read_to_string(root().join("examples/language").join(name)).expect("readable");
        for _ in 0..1500 {
            let mut s: Vec<char> = src.chars().collect();
            for _ in 0..1 + rng.below(4) {
                let at = rng.below(s.len() + 1);
                match rng.below(3) {
                    0 if at < s.len() => {
                        s.remove(at);
                    }
                    1 => {
                        let piece = PIECES[rng.below(PIECES.len())];
                        for (k, c) in piece.chars().enumerate() {
                            s.insert(at + k, c);
                        }
                    }
                    _ => {
                        let end = (at + rng.below(40)).min(s.len());
                        s.drain(at..end);
                    }
                }
            }
            compile_all(&s.into_iter().collect::<String>());
        }
    }
}

#[test]
fn long_guard_chains_do_not_deepen_the_tree() {
    // 100 000 terms joined by `and`/`or` are one node each: checks, lowering, the shadowing
    // test and the executor's evaluation stay shallow.
    for op in ["and", "or"] {
        let chain = vec!["elapsed > 1 s"; 100_000].join(&format!(" {op} "));
        let src = format!(
            "mission \"m\" {{ robot \"r\" period 1 s task a {{ on {chain} -> z on {chain} -> z \
             on {chain} {op} error < 1 m -> z }} final z }}"
        );
        let c = wmm_lang::compile(&src);
        assert!(
            c.diagnostics
                .iter()
                .any(|d| d.code == "wmm::check::shadowed_guard"),
            "{:?}",
            c.diagnostics.first()
        );
        let m = c.mission.expect("lowered");
        let wmm_lang::ir::StateKind::Task(t) = &m.states[0].kind else {
            panic!("a task first")
        };
        let (wmm_lang::ir::Guard::And(v) | wmm_lang::ir::Guard::Or(v)) = &t.transitions[0].guard
        else {
            panic!("a chain")
        };
        assert_eq!(v.len(), 100_000);
    }
}

#[test]
fn random_bytes() {
    let mut rng = Lcg(3);
    for _ in 0..2000 {
        let bytes: Vec<u8> = (0..rng.below(200)).map(|_| rng.next_u64() as u8).collect();
        compile_all(&String::from_utf8_lossy(&bytes));
    }
}

#[test]
fn deep_nesting_gives_a_diagnostic_not_a_stack_overflow() {
    for open in ["(", "{"] {
        let src = format!(
            "mission \"m\" {{ task a {{ move to {} }} }}",
            open.repeat(10_000)
        );
        let c = wmm_lang::compile(&src);
        assert!(c.has_errors());
    }
    // In a guard: the depth limit answers, with a diagnostic.
    for open in ["(", "not "] {
        let src = format!(
            "mission \"m\" {{ robot \"r\" period 1 s task a {{ on {}done -> z }} final z }}",
            open.repeat(10_000)
        );
        let c = wmm_lang::compile(&src);
        assert!(
            c.diagnostics
                .iter()
                .any(|d| d.message.contains("nested at most")),
            "{:?}",
            c.diagnostics
        );
    }
}

#[test]
fn many_unknown_names_get_short_helps_in_linear_time() {
    // 3,000 tasks each sending to a state that does not exist. Before, every help listed all
    // 3,001 states (9 M names in all) and searched all of them for a near one: quadratic in
    // the file. Now a help lists at most 12 names, and once the file's allowance of searches
    // (names compared) is spent the rest say what to do without a search.
    let n = 3000;
    let mut src = String::from("mission \"m\" {\n    robot \"r\"\n    period 1 s\n");
    for k in 0..n {
        let missing = if k == 0 {
            "tt0".to_string()
        } else {
            format!("nowhere_{k}")
        };
        src.push_str(&format!(
            "    task t{k} {{\n        hold\n        on elapsed > 1 s -> t{}\n        \
             on error < 1 mm -> {missing}\n    }}\n",
            k + 1
        ));
    }
    src.push_str(&format!("    final t{n}\n}}\n"));
    let c = wmm_lang::compile(&src);
    let helps: Vec<&str> = c
        .diagnostics
        .iter()
        .filter(|d| d.code == "wmm::check::unknown_task")
        .map(|d| d.help.as_deref().expect("a help"))
        .collect();
    assert_eq!(helps.len(), n);
    assert_eq!(helps[0], "did you mean `t0`?");
    assert!(
        helps[1].ends_with("`t1006`, `t1007` and 2989 more"),
        "{}",
        helps[1]
    );
    assert!(helps.iter().all(|h| h.len() < 300), "a help is long");
    let searched = helps
        .iter()
        .filter(|h| h.contains('`') && h.contains("more"))
        .count();
    assert!(
        (300..400).contains(&searched),
        "{searched} helps searched the 3,001 names (an allowance of 2^20 names)"
    );
    assert_eq!(
        helps[n - 1],
        format!(
            "define `task nowhere_{} {{ ... }}` or `final nowhere_{}`, or name an existing state",
            n - 1,
            n - 1
        )
    );
}
