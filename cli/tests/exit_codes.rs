//! The `wmm` process seen from outside: exit codes and what it prints.

use std::{
    path::{Path, PathBuf},
    process::{Command, Output},
};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("cli/ is in the workspace")
        .to_path_buf()
}

fn wmm(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_wmm"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("wmm runs")
}

/// Runs `wmm check` on a copy of `missions/hello.wmm` in a fresh temporary folder whose robot
/// line names `robot`, with `files` (name, contents) written beside it.
fn check_hello_variant(tag: &str, robot: &str, files: &[(&str, &[u8])]) -> Output {
    let dir = std::env::temp_dir().join(format!("wmm-cli-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    for (name, contents) in files {
        std::fs::write(dir.join(name), contents).expect("write");
    }
    let mission = std::fs::read_to_string(root().join("missions/hello.wmm"))
        .expect("readable")
        .replace("../examples/robots/unicycle_2r.ron", robot);
    std::fs::write(dir.join("m.wmm"), mission).expect("write");
    let out = wmm(&["check", dir.join("m.wmm").to_str().expect("utf-8")]);
    std::fs::remove_dir_all(&dir).ok();
    out
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

#[test]
fn check_of_a_good_mission_exits_0() {
    let out = wmm(&["check", "missions/hello.wmm"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(text(&out.stdout).starts_with("ok: mission \"hello\": 2 tasks, 2 final states"));
}

#[test]
fn check_of_an_unknown_transition_target_exits_1_with_code_span_and_hint() {
    let out = wmm(&["check", "tests/bad/unknown_task.wmm"]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(err.contains("wmm::check::unknown_task"), "{err}");
    assert!(err.contains("tests/bad/unknown_task.wmm:6:20"), "{err}");
    assert!(err.contains("on done -> finsh"), "{err}");
    assert!(err.contains("help: did you mean `finish`?"), "{err}");
    assert!(
        err.contains("error: `tests/bad/unknown_task.wmm` has 2 errors"),
        "{err}"
    );
}

#[test]
fn a_bad_robot_file_exits_1_naming_the_robot_file() {
    let robot = std::fs::read(root().join("tests/bad_robots/unknown_field.ron")).expect("readable");
    let out = check_hello_variant("badrobot", "robot.ron", &[("robot.ron", &robot)]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(
        err.contains("wmm::robot::syntax") && err.contains("robot.ron:10:9"),
        "{err}"
    );
}

#[test]
fn check_reports_as_json_and_sarif_with_lines_columns_and_exit_codes() {
    // The same diagnostics as the rendered report: code, line:column of the primary label,
    // help; every one of them (not the 50 the renderer shows at most).
    let out = wmm(&["check", "tests/bad/unknown_task.wmm", "--format", "json"]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    assert!(out.stderr.is_empty(), "{}", text(&out.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON document");
    assert_eq!(doc["ok"], false);
    assert_eq!(
        (doc["errors"].clone(), doc["warnings"].clone()),
        (2.into(), 1.into())
    );
    let d = &doc["diagnostics"];
    assert_eq!(d.as_array().map(Vec::len), Some(3));
    let unknown = d
        .as_array()
        .expect("diagnostics")
        .iter()
        .find(|d| d["code"] == "wmm::check::unknown_task")
        .expect("the unknown task");
    assert_eq!(unknown["severity"], "error");
    assert_eq!(unknown["file"], "tests/bad/unknown_task.wmm");
    assert_eq!(unknown["range"]["start"]["line"], 6);
    assert_eq!(unknown["range"]["start"]["column"], 20);
    assert_eq!(unknown["help"], "did you mean `finish`?");
    assert_eq!(unknown["labels"][0]["primary"], true);
    // The range is the label's text.
    let src = std::fs::read_to_string(root().join("tests/bad/unknown_task.wmm")).expect("src");
    let (a, b) = (
        unknown["range"]["start"]["offset"]
            .as_u64()
            .expect("offset") as usize,
        unknown["range"]["end"]["offset"].as_u64().expect("offset") as usize,
    );
    assert_eq!(&src[a..b], "finsh");
    assert_eq!(unknown["range"]["end"]["column"], 25);
    // A good mission: ok, its outline, exit 0.
    let out = wmm(&["check", "missions/hello.wmm", "--format", "json"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(
        (doc["ok"].clone(), doc["errors"].clone()),
        (true.into(), 0.into())
    );
    assert_eq!(doc["outline"]["mission"], "hello");
    assert_eq!(doc["outline"]["tasks"], 2);
    // SARIF: a result per diagnostic, its rule, level and region.
    let out = wmm(&["check", "tests/bad/unknown_task.wmm", "--format", "sarif"]);
    assert_eq!(out.status.code(), Some(1));
    let log: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(log["version"], "2.1.0");
    let run = &log["runs"][0];
    assert_eq!(run["tool"]["driver"]["name"], "wmm");
    let results = run["results"].as_array().expect("results");
    assert_eq!(results.len(), 3);
    assert_eq!(
        results.iter().filter(|r| r["level"] == "warning").count(),
        1
    );
    let r = results
        .iter()
        .find(|r| r["ruleId"] == "wmm::check::unknown_task")
        .expect("the unknown task");
    let rules = run["tool"]["driver"]["rules"].as_array().expect("rules");
    let index = r["ruleIndex"].as_u64().expect("index") as usize;
    assert_eq!(rules[index]["id"], "wmm::check::unknown_task");
    assert_eq!(r["level"], "error");
    let region = &r["locations"][0]["physicalLocation"]["region"];
    assert_eq!(
        (region["startLine"].clone(), region["startColumn"].clone()),
        (6.into(), 20.into())
    );
    assert_eq!(
        r["locations"][0]["physicalLocation"]["artifactLocation"]["uri"],
        "tests/bad/unknown_task.wmm"
    );
    assert!(
        r["message"]["text"]
            .as_str()
            .expect("text")
            .ends_with("help: did you mean `finish`?")
    );
    // An unreadable mission is still an I/O error, said on standard error.
    let out = wmm(&["check", "no/such.wmm", "--format", "json"]);
    assert_eq!(out.status.code(), Some(4));
    assert!(out.stdout.is_empty());
}

#[test]
fn a_dash_reads_the_mission_from_standard_input() {
    use std::io::Write as _;
    let src = std::fs::read(root().join("missions/hello.wmm")).expect("mission");
    // Its relative paths then relative to the current folder: the robot line rewritten so.
    let mission = String::from_utf8(src)
        .expect("utf-8")
        .replace("\"../examples/", "\"examples/");
    let piped = |args: &[&str], input: &[u8]| {
        let mut child = Command::new(env!("CARGO_BIN_EXE_wmm"))
            .args(args)
            .current_dir(root())
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("wmm runs");
        child
            .stdin
            .take()
            .expect("stdin")
            .write_all(input)
            .expect("written");
        child.wait_with_output().expect("finished")
    };
    let out = piped(&["check", "-"], mission.as_bytes());
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(text(&out.stdout).starts_with("ok: mission \"hello\""));
    let out = piped(&["check", "-", "--format", "json"], b"mission \"x\" {");
    assert_eq!(out.status.code(), Some(1));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(doc["diagnostics"][0]["file"], "-");
    // `wmm fmt -` writes the formatted mission to standard output.
    let out = piped(&["fmt", "-"], mission.as_bytes());
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert_eq!(text(&out.stdout), mission);
    let out = piped(
        &["fmt", "-", "--check"],
        b"mission \"x\"{robot \"r\" task a{hold for 1 s on done->z} final z}",
    );
    assert_eq!(out.status.code(), Some(1));
    // A dry run from standard input.
    let out = piped(&["dry-run", "-"], mission.as_bytes());
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("result: success"));
}

#[test]
fn shell_completions_and_manual_pages_come_from_the_parser() {
    // bash itself loads the script and completes a subcommand, a flag and the flag's values.
    let out = wmm(&["completions", "bash"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let dir = std::env::temp_dir().join(format!("wmm-cli-completions-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let script = dir.join("wmm.bash");
    std::fs::write(&script, &out.stdout).expect("write");
    let complete = |words: &str, cword: usize| {
        let shell = format!(
            "source {}; COMP_WORDS=({words}); COMP_CWORD={cword}; \
             _wmm wmm \"${{COMP_WORDS[$COMP_CWORD]}}\" \"${{COMP_WORDS[$COMP_CWORD-1]}}\"; \
             echo \"${{COMPREPLY[*]}}\"",
            script.display()
        );
        let out = Command::new("bash")
            .args(["--norc", "-c", &shell])
            .output()
            .expect("bash runs");
        assert!(out.status.success(), "{}", text(&out.stderr));
        text(&out.stdout).trim().to_string()
    };
    assert_eq!(complete("wmm ch", 1), "check");
    assert_eq!(complete("wmm check --fo", 2), "--format");
    assert_eq!(complete("wmm check --format ''", 3), "human json sarif");
    assert_eq!(complete("wmm run x.wmm --encoding ''", 4), "protobuf json");
    for shell in ["zsh", "fish", "elvish", "powershell"] {
        let out = wmm(&["completions", shell]);
        assert_eq!(out.status.code(), Some(0), "{shell}");
        assert!(text(&out.stdout).contains("dry-run"), "{shell}");
    }
    assert_eq!(wmm(&["completions", "tcsh"]).status.code(), Some(2));
    // A page for wmm and one per subcommand, each a roff page with its title.
    let pages = dir.join("man");
    let out = wmm(&["man", "--out", pages.to_str().expect("utf-8")]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    for page in [
        "wmm",
        "wmm-check",
        "wmm-fmt",
        "wmm-graph",
        "wmm-dry-run",
        "wmm-robot",
        "wmm-plot",
        "wmm-trace",
        "wmm-trace-summary",
        "wmm-run",
        "wmm-sim-serve",
        "wmm-completions",
        "wmm-man",
    ] {
        let roff = std::fs::read_to_string(pages.join(format!("{page}.1"))).expect(page);
        assert!(roff.contains(&format!(".TH {page} 1")), "{page}: {roff}");
    }
    let check = std::fs::read_to_string(pages.join("wmm-check.1")).expect("page");
    assert!(
        check.contains("sarif") && check.contains("standard input"),
        "{check}"
    );
    let out = wmm(&["man"]);
    assert!(
        text(&out.stdout).starts_with(".ie \\n(.g .ds Aq"),
        "{}",
        text(&out.stdout)
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// `s` without its ANSI control sequences (ESC [ … final byte).
fn plain(s: &str) -> String {
    let mut out = String::new();
    let mut chars = s.chars();
    while let Some(c) = chars.next() {
        if c == '\u{1b}' && chars.clone().next() == Some('[') {
            chars.next();
            for c in chars.by_ref() {
                if ('@'..='~').contains(&c) {
                    break;
                }
            }
        } else {
            out.push(c);
        }
    }
    out
}

#[test]
fn diagnostics_are_in_colour_on_a_terminal_unless_no_color_or_never() {
    let bad = "tests/bad/unknown_task.wmm";
    let never = text(&wmm(&["check", bad, "--color", "never"]).stderr);
    let piped = text(&wmm(&["check", bad]).stderr);
    let always = text(&wmm(&["--color", "always", "check", bad]).stderr);
    assert!(!never.contains('\u{1b}') && !piped.contains('\u{1b}'));
    assert!(always.contains("\u{1b}["), "{always}");
    // The same text under the colours.
    assert_eq!(plain(&always), never);
    assert_eq!(piped, never);
    // On a terminal (util-linux's `script` gives the command a pseudo-terminal): colour by
    // default, none with NO_COLOR.
    let on_a_terminal = |no_color: Option<&str>| {
        let mut c = Command::new("script");
        c.args([
            "-qec",
            &format!("{} check {bad}", env!("CARGO_BIN_EXE_wmm")),
            "/dev/null",
        ])
        .current_dir(root())
        .env_remove("NO_COLOR");
        if let Some(v) = no_color {
            c.env("NO_COLOR", v);
        }
        let out = c.output().expect("script runs");
        assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
        text(&out.stdout)
    };
    assert!(on_a_terminal(None).contains("\u{1b}["));
    assert!(!on_a_terminal(Some("1")).contains('\u{1b}'));
    // An empty NO_COLOR does not count (no-color.org).
    assert!(on_a_terminal(Some("")).contains("\u{1b}["));
}

#[test]
fn a_missing_robot_file_is_a_diagnostic_on_the_mission() {
    let out = check_hello_variant("norobot", "nowhere.ron", &[]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(err.contains("wmm::check::robot_not_found"), "{err}");
    assert!(err.contains("robot \"nowhere.ron\""), "{err}");
}

#[test]
fn out_of_range_numbers_on_the_command_line_exit_2() {
    // Each panicked (Duration::from_secs_f64 on 1e300) or removed the limit (NaN) before.
    let hello = root().join("missions/hello.wmm");
    let hello = hello.to_str().expect("utf-8");
    for args in [
        &["run", hello, "--max-time", "nan"][..],
        &["run", hello, "--max-time", "1e300"],
        &["run", hello, "--max-time", "0"],
        &[
            "run",
            hello,
            "--backend",
            "tcp://127.0.0.1:9",
            "--timeout",
            "1e300",
        ],
        &[
            "run",
            hello,
            "--backend",
            "tcp://127.0.0.1:9",
            "--timeout",
            "inf",
        ],
        &[
            "sim",
            "serve",
            hello,
            "--once",
            "--port",
            "0",
            "--watchdog",
            "1e300",
        ],
    ] {
        let out = wmm(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {out:?}");
        assert!(text(&out.stderr).contains("is not in (0, "), "{args:?}");
    }
}

#[test]
fn a_reader_that_goes_away_is_not_an_error() {
    // `wmm … | head -c 100`: every command that prints exits 0 quietly when the pipe closes.
    use std::io::Read as _;
    let hello = root().join("missions/hello.wmm");
    let robot = root().join("examples/robots/unicycle_castor_6r.ron");
    for args in [
        vec!["robot".to_string(), robot.display().to_string()],
        vec!["graph".to_string(), hello.display().to_string()],
        vec!["check".to_string(), hello.display().to_string()],
    ] {
        for _ in 0..5 {
            let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_wmm"))
                .args(&args)
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .expect("runs");
            // Read one byte, then close the pipe.
            let mut stdout = child.stdout.take().expect("piped");
            let mut one = [0u8; 1];
            let _ = stdout.read(&mut one);
            drop(stdout);
            let mut stderr = String::new();
            child
                .stderr
                .take()
                .expect("piped")
                .read_to_string(&mut stderr)
                .expect("stderr");
            let status = child.wait().expect("exits");
            assert_eq!(status.code(), Some(0), "{args:?}: {stderr}");
            assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        }
    }
}

#[test]
fn a_fifo_or_a_directory_is_refused_at_once() {
    // Before: a FIFO as the robot file blocked `wmm check` forever.
    let dir = std::env::temp_dir().join(format!("wmm-cli-fifo-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch");
    let fifo = dir.join("robot.ron");
    let _ = std::fs::remove_file(&fifo);
    let made = Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("mkfifo runs");
    assert!(made.success());
    let src = std::fs::read_to_string(root().join("missions/hello.wmm"))
        .expect("hello")
        .replace("\"../examples/robots/unicycle_2r.ron\"", "\"robot.ron\"");
    let mission = dir.join("m.wmm");
    std::fs::write(&mission, src).expect("written");
    for (args, code) in [
        (vec![mission.to_str().expect("utf-8")], 1),
        (vec![fifo.to_str().expect("utf-8")], 4),
        (vec![dir.to_str().expect("utf-8")], 4),
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_wmm"))
            .arg("check")
            .args(&args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("runs");
        let start = std::time::Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().expect("waits") {
                break s;
            }
            if start.elapsed() > std::time::Duration::from_secs(20) {
                let _ = child.kill();
                panic!("{args:?}: still running after 20 s");
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        };
        let out = child.wait_with_output().expect("output");
        assert_eq!(status.code(), Some(code), "{args:?}: {out:?}");
        assert!(
            text(&out.stderr).contains("not a regular file"),
            "{args:?}: {}",
            text(&out.stderr)
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn usage_errors_exit_2() {
    assert_eq!(wmm(&["frobnicate"]).status.code(), Some(2));
    assert_eq!(wmm(&["check"]).status.code(), Some(2));
    let help = wmm(&["--help"]);
    assert_eq!(help.status.code(), Some(0));
    assert!(text(&help.stdout).contains("dry-run"));
}

#[test]
fn runs_report_as_one_json_document_with_the_timelines_lines() {
    let doc = |out: &Output| -> serde_json::Value {
        serde_json::from_slice(&out.stdout).expect("one JSON document")
    };
    let plain = wmm(&["dry-run", "missions/hello.wmm"]);
    let out = wmm(&["dry-run", "missions/hello.wmm", "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let d = doc(&out);
    assert_eq!(
        (
            d["mission"].clone(),
            d["outcome"].clone(),
            d["final_state"].clone()
        ),
        ("hello".into(), "success".into(), "finish".into())
    );
    assert_eq!(d["backend"], "kinematic");
    let timeline: Vec<String> = d["timeline"]
        .as_array()
        .expect("lines")
        .iter()
        .map(|l| l.as_str().expect("a line").to_string())
        .collect();
    assert_eq!(timeline.join("\n") + "\n", text(&plain.stdout));
    let events = d["events"].as_array().expect("events");
    assert_eq!(
        (events[0]["event"].clone(), events[0]["state"].clone()),
        ("entered".into(), "reach".into())
    );
    assert_eq!(events.last().expect("one")["event"], "ended");
    let target = d["last_target"].as_array().expect("a target");
    let end = d["final_xi"].as_array().expect("the end");
    let miss = ((target[0].as_f64().expect("x") - end[0].as_f64().expect("x")).powi(2)
        + (target[1].as_f64().expect("y") - end[1].as_f64().expect("y")).powi(2))
    .sqrt();
    assert!(miss < 1e-3, "{miss}");
    // A run with its trace: the trace's path and the real-time factor beside.
    let trace = std::env::temp_dir().join(format!("wmm-cli-json-{}.mcap", std::process::id()));
    let t = trace.to_str().expect("utf-8");
    let out = wmm(&["run", "missions/hello.wmm", "--trace", t, "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let d = doc(&out);
    std::fs::remove_file(&trace).ok();
    assert_eq!(
        (d["trace"].clone(), d["backend"].clone()),
        (t.into(), "sim".into())
    );
    assert!(d["real_time_factor"].as_f64().expect("a factor") > 1.0);
    // A failure: exit 3 all the same.
    let out = wmm(&["dry-run", "tests/cases/times_out.wmm", "--json"]);
    assert_eq!(out.status.code(), Some(3));
    assert_eq!(doc(&out)["outcome"], "failure");
}

#[test]
fn a_mission_ending_in_failure_exits_3() {
    let out = wmm(&["dry-run", "tests/cases/times_out.wmm"]);
    assert_eq!(out.status.code(), Some(3));
    assert!(text(&out.stdout).contains("result: failure in `abort`"));
}

#[test]
fn a_time_limit_exits_3() {
    let out = wmm(&["dry-run", "missions/hello.wmm", "--max-time", "1"]);
    assert_eq!(out.status.code(), Some(3));
    assert!(
        text(&out.stdout).contains("result: timed out in `reach`"),
        "{}",
        text(&out.stdout)
    );
}

#[test]
fn an_unreadable_file_exits_4() {
    let out = wmm(&["check", "missions/does_not_exist.wmm"]);
    assert_eq!(out.status.code(), Some(4));
    assert!(text(&out.stderr).contains("cannot read `missions/does_not_exist.wmm`"));
    let out = wmm(&[
        "run",
        "missions/hello.wmm",
        "--trace",
        "/nonexistent-dir/x.mcap",
    ]);
    assert_eq!(out.status.code(), Some(4));
}

#[test]
fn garbage_input_is_a_diagnostic_not_a_panic() {
    let garbage: Vec<u8> = (0..4096u32)
        .map(|k| (k.wrapping_mul(2654435761) >> 13) as u8)
        .collect();
    // The robot file is garbage: not UTF-8, so a located error and exit 1, never a panic.
    let out = check_hello_variant("garbage", "g.ron", &[("g.ron", &garbage)]);
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    assert!(text(&out.stderr).contains("is not UTF-8 text"));
    assert!(!text(&out.stderr).contains("panicked"));
}

#[test]
fn a_traces_log_times_are_the_runs_wall_clock_with_the_mission_time_beside() {
    let trace = std::env::temp_dir().join(format!("wmm-cli-clock-{}.mcap", std::process::id()));
    let run = |epoch: Option<&str>| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_wmm"));
        c.args(["run", "missions/hello.wmm", "--trace"])
            .arg(&trace)
            .current_dir(root())
            .env_remove("SOURCE_DATE_EPOCH");
        if let Some(e) = epoch {
            c.env("SOURCE_DATE_EPOCH", e);
        }
        let out = c.output().expect("wmm runs");
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        let bytes = std::fs::read(&trace).expect("trace written");
        let mut start = None;
        for r in mcap::read::LinearReader::new(&bytes).expect("mcap") {
            if let Ok(mcap::records::Record::Metadata(m)) = r
                && m.name == "wmm.mission"
            {
                start = m.metadata.get("start_unix_ns").cloned();
            }
        }
        let start: u64 = start.expect("recorded").parse().expect("a number");
        // Each state's log time is the start plus its mission time.
        let mut states = 0;
        for m in mcap::MessageStream::new(&bytes).expect("stream") {
            let m = m.expect("message");
            if m.channel.topic == "/wmm/state" {
                let t = wmm_runtime::trace::read::state(&m.channel.message_encoding, &m.data)
                    .expect("a state")
                    .t;
                assert_eq!(m.log_time, start + (t * 1e9).round() as u64);
                states += 1;
            }
        }
        assert!(states > 100);
        start
    };
    let now = || {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .expect("after 1970")
            .as_nanos() as u64
    };
    let before = now();
    let start = run(None);
    assert!((before..=now()).contains(&start), "{before} {start}");
    // SOURCE_DATE_EPOCH fixes it, for reproducible traces.
    assert_eq!(run(Some("1766361600")), 1_766_361_600_000_000_000);
    std::fs::remove_file(&trace).ok();
}

#[test]
fn run_writes_a_readable_trace_and_prints_the_timeline() {
    let trace = std::env::temp_dir().join(format!("wmm-cli-run-{}.mcap", std::process::id()));
    let out = wmm(&[
        "run",
        "missions/hello.wmm",
        "--trace",
        trace.to_str().expect("utf-8"),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("result: success in `finish`"));
    let bytes = std::fs::read(&trace).expect("trace written");
    std::fs::remove_file(&trace).ok();
    let summary = mcap::Summary::read(&bytes)
        .expect("readable")
        .expect("summary");
    let stats = summary.stats.expect("statistics");
    // The state, the events (and as logs), Foxglove's transforms and 3D scene, the joints.
    let mut topics: Vec<&str> = summary
        .channels
        .values()
        .map(|c| c.topic.as_str())
        .collect();
    topics.sort_unstable();
    assert_eq!(
        topics,
        [
            "/joint_states",
            "/robot_description",
            "/scene",
            "/tf",
            "/tf_static",
            "/wmm/events",
            "/wmm/log",
            "/wmm/plot",
            "/wmm/state"
        ]
    );
    assert!(stats.message_count > 900, "{}", stats.message_count);
}

#[test]
fn robot_urdf_writes_the_robot_as_a_urdf_tree() {
    for (file, root_link, arm_link) in [
        (
            "examples/robots/unicycle_castor_6r.ron",
            "base_link",
            "j6_link",
        ),
        // The arm's URDF has its own `base_link`: the platform keeps clear of it.
        (
            "examples/robots/mecanum_gripper_7dof.ron",
            "base_footprint",
            "left_outer_knuckle",
        ),
    ] {
        let out = wmm(&["robot", file, "--urdf"]);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        let urdf = text(&out.stdout);
        let doc = roxmltree::Document::parse(&urdf).expect("XML");
        let robot = doc.root_element();
        assert!(robot.has_tag_name("robot"));
        let links: Vec<&str> = robot
            .children()
            .filter(|n| n.has_tag_name("link"))
            .filter_map(|n| n.attribute("name"))
            .collect();
        let joints: Vec<(&str, &str)> = robot
            .children()
            .filter(|n| n.has_tag_name("joint"))
            .map(|j| {
                let link = |tag: &str| {
                    j.children()
                        .find(|c| c.has_tag_name(tag))
                        .and_then(|c| c.attribute("link"))
                        .expect("parent and child")
                };
                (link("parent"), link("child"))
            })
            .collect();
        assert!(
            links.contains(&root_link) && links.contains(&arm_link),
            "{file}: {links:?}"
        );
        // A tree from the platform's link: every other link is one joint's child.
        assert_eq!(joints.len() + 1, links.len(), "{file}");
        for l in links.iter().filter(|l| **l != root_link) {
            assert_eq!(
                joints.iter().filter(|(_, c)| c == l).count(),
                1,
                "{file}: {l}"
            );
        }
        assert!(joints.iter().all(|(_, c)| *c != root_link));
    }
    // A robot file with errors: its diagnostics, exit 1; with --json: a usage error.
    let out = wmm(&["robot", "tests/bad_robots/urdf_missing.ron", "--urdf"]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("urdf_missing.ron"),
        "{}",
        text(&out.stderr)
    );
    let out = wmm(&[
        "robot",
        "examples/robots/unicycle_2r.ron",
        "--urdf",
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(2));
}

/// The URDF `/robot_description` holds in the trace `bytes`: a `std_msgs/String` in CDR (a
/// 4-byte encapsulation header, the length with its NUL, the text), or JSON.
fn trace_urdf(bytes: &[u8]) -> String {
    for m in mcap::MessageStream::new(bytes).expect("readable") {
        let m = m.expect("a message");
        if m.channel.topic == "/robot_description" {
            if m.channel.message_encoding == "cdr" {
                let n = u32::from_le_bytes(m.data[4..8].try_into().expect("4 bytes")) as usize;
                return std::str::from_utf8(&m.data[8..8 + n - 1])
                    .expect("UTF-8")
                    .to_string();
            }
            let v: serde_json::Value = serde_json::from_slice(&m.data).expect("json");
            return v["data"].as_str().expect("a string").to_string();
        }
    }
    panic!("no /robot_description")
}

/// Every `<mesh filename>` of `urdf`.
fn mesh_filenames(urdf: &str) -> Vec<String> {
    let doc = roxmltree::Document::parse(urdf).expect("the URDF parses");
    doc.descendants()
        .filter(|n| n.has_tag_name("mesh"))
        .map(|n| n.attribute("filename").expect("a filename").to_string())
        .collect()
}

#[test]
fn a_urdf_arms_local_meshes_are_packaged_beside_the_trace_and_in_it() {
    let dir = std::env::temp_dir().join(format!("wmm-cli-meshes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let trace = dir.join("reach.mcap");
    let out = wmm(&[
        "run",
        "missions/gripper_reach.wmm",
        "--trace",
        trace.to_str().expect("utf-8"),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let assets = dir
        .join("reach.assets")
        .canonicalize()
        .expect("the assets' folder");
    assert!(
        text(&out.stderr).contains(&format!("meshes: 3 copied into {}", assets.display())),
        "{}",
        text(&out.stderr)
    );
    let meshes = root().join("examples/robots/meshes");
    let names = ["gripper_finger.stl", "gripper_hand.stl", "gripper_pad.stl"];
    let mut copied: Vec<String> = std::fs::read_dir(&assets)
        .expect("listed")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    copied.sort();
    assert_eq!(copied, names);
    for name in names {
        assert_eq!(
            std::fs::read(assets.join(name)).expect("copy"),
            std::fs::read(meshes.join(name)).expect("original"),
            "{name}"
        );
    }
    // The URDF refers to the copies by their absolute URLs: the hand, three links a finger,
    // a pad, on each side.
    let bytes = std::fs::read(&trace).expect("trace written");
    let refs = mesh_filenames(&trace_urdf(&bytes));
    assert_eq!(refs.len(), 9, "{refs:?}");
    for r in &refs {
        let path = r.strip_prefix("file://").expect("a file URL");
        assert!(
            std::path::Path::new(path).starts_with(&assets) && std::path::Path::new(path).is_file(),
            "{r}"
        );
    }
    // And the file carries them as attachments, named by those URLs.
    let summary = mcap::Summary::read(&bytes)
        .expect("readable")
        .expect("summary");
    let mut attached: Vec<(String, String, Vec<u8>)> = summary
        .attachment_indexes
        .iter()
        .map(|i| {
            let a = mcap::read::attachment(&bytes, i).expect("an attachment");
            (a.name, a.media_type, a.data.into_owned())
        })
        .collect();
    attached.sort();
    assert_eq!(attached.len(), 3);
    for ((url, media, data), name) in attached.iter().zip(names) {
        assert_eq!(url, &format!("file://{}", assets.join(name).display()));
        assert_eq!(media, "model/stl");
        assert_eq!(data, &std::fs::read(meshes.join(name)).expect("original"));
        assert!(refs.contains(url), "{url}");
    }
    // The same robot with its meshes' folder gone: a warning for each, the line of the URDF
    // that names it, the run as before, the trace referring to them as written.
    let robot = dir.join("robot");
    std::fs::create_dir_all(&robot).expect("robot dir");
    for f in ["mecanum_gripper_7dof.ron", "mecanum_gripper_7dof.urdf"] {
        std::fs::copy(root().join("examples/robots").join(f), robot.join(f)).expect("copy");
    }
    let mission = std::fs::read_to_string(root().join("missions/gripper_reach.wmm"))
        .expect("mission")
        .replace(
            "../examples/robots/mecanum_gripper_7dof.ron",
            "robot/mecanum_gripper_7dof.ron",
        );
    std::fs::write(dir.join("reach.wmm"), mission).expect("write");
    let lost = dir.join("lost.mcap");
    let out = wmm(&[
        "run",
        dir.join("reach.wmm").to_str().expect("utf-8"),
        "--trace",
        lost.to_str().expect("utf-8"),
        "--encoding",
        "json",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let urdf = std::fs::read_to_string(robot.join("mecanum_gripper_7dof.urdf")).expect("urdf");
    let line = urdf
        .lines()
        .position(|l| l.contains("meshes/gripper_hand.stl"))
        .expect("the hand's mesh")
        + 1;
    let stderr = text(&out.stderr);
    assert!(
        stderr.contains(&format!(
            "warning: the mesh `meshes/gripper_hand.stl` of {}:{line} is not there",
            robot.join("mecanum_gripper_7dof.urdf").display()
        )),
        "{stderr}"
    );
    assert_eq!(stderr.matches("warning: the mesh").count(), 3, "{stderr}");
    assert!(!dir.join("lost.assets").exists());
    let refs = mesh_filenames(&trace_urdf(&std::fs::read(&lost).expect("trace")));
    assert!(
        refs.iter().all(|r| r.starts_with("meshes/gripper_")),
        "{refs:?}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn run_takes_a_traces_encoding_by_name() {
    let trace = std::env::temp_dir().join(format!("wmm-cli-pb-{}.mcap", std::process::id()));
    let t = trace.to_str().expect("utf-8");
    // Protobuf and CDR by default; JSON throughout when asked; wmm's per-tick channels in the
    // trace's encoding, its events JSON always.
    for (flags, viewers, ros) in [
        (&[][..], "protobuf", "cdr"),
        (&["--encoding", "protobuf"][..], "protobuf", "cdr"),
        (&["--encoding", "json"][..], "json", "json"),
    ] {
        let mut args = vec!["run", "missions/hello.wmm", "--trace", t];
        args.extend(flags);
        let out = wmm(&args);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        let bytes = std::fs::read(&trace).expect("trace written");
        std::fs::remove_file(&trace).ok();
        let summary = mcap::Summary::read(&bytes)
            .expect("readable")
            .expect("summary");
        let encoding = |topic: &str| {
            summary
                .channels
                .values()
                .find(|c| c.topic == topic)
                .map(|c| c.message_encoding.clone())
        };
        for topic in ["/tf", "/tf_static", "/scene", "/wmm/log"] {
            assert_eq!(
                encoding(topic).as_deref(),
                Some(viewers),
                "{flags:?} {topic}"
            );
        }
        for topic in ["/joint_states", "/robot_description"] {
            assert_eq!(encoding(topic).as_deref(), Some(ros), "{flags:?} {topic}");
        }
        for topic in ["/wmm/state", "/wmm/plot"] {
            assert_eq!(
                encoding(topic).as_deref(),
                Some(viewers),
                "{flags:?} {topic}"
            );
        }
        assert_eq!(
            encoding("/wmm/events").as_deref(),
            Some("json"),
            "{flags:?}"
        );
    }
    let out = wmm(&[
        "run",
        "missions/hello.wmm",
        "--trace",
        t,
        "--encoding",
        "cbor",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("invalid value 'cbor'")
            && text(&out.stderr).contains("[possible values: protobuf, json]"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn robot_describes_every_example_as_json() {
    let expect = [
        ("unicycle_2r", 7, 4, 2, 0),
        ("unicycle_castor_6r", 13, 8, 2, 0),
        ("omni_mecanum_2r", 9, 5, 3, 0),
        ("tricycle_2_1_2r", 11, 5, 2, 1),
        ("car_like_2r", 9, 4, 1, 1),
        ("two_steer_1_2_2r", 13, 5, 1, 2),
    ];
    for (name, n, ndof, dmob, dst) in expect {
        let file = format!("examples/robots/{name}.ron");
        let out = wmm(&["robot", &file, "--json"]);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
        assert_eq!(v["n"], n, "{name}");
        assert_eq!(v["ndof"], ndof, "{name}");
        assert_eq!(v["delta_mob"], dmob, "{name}");
        assert_eq!(v["delta_st"], dst, "{name}");
        assert_eq!(v["delta_man"], dmob + dst, "{name}");
        assert_eq!(v["arm"]["mount"].as_array().map(Vec::len), Some(4));
        let joints = v["arm"]["joints"].as_array().expect("joints");
        assert!(
            joints
                .iter()
                .all(|j| j["placement"].as_array().map(Vec::len) == Some(4))
        );
        assert_eq!(v["control_inputs"].as_array().map(Vec::len), Some(ndof));
    }
}

#[test]
fn robot_at_a_state_gives_the_kinematics_there() {
    let dir = std::env::temp_dir().join(format!("wmm-cli-at-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let state = dir.join("state.json");
    std::fs::write(
        &state,
        r#"{"q": [0.3, 1.2, 0.5, -0.2, 0.7, 0, 0], "u": [0, 0, 0, 0]}"#,
    )
    .expect("write");
    let bad = dir.join("bad.json");
    std::fs::write(&bad, r#"{"q": [0.3]}"#).expect("write");
    let robot = "examples/robots/unicycle_2r.ron";
    let out = wmm(&[
        "robot",
        robot,
        "--json",
        "--at",
        state.to_str().expect("utf-8"),
        "--op",
        "planar",
    ]);
    let wrong = wmm(&["robot", robot, "--at", bad.to_str().expect("utf-8")]);
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let at = &v["at"];
    // The planar 2R by hand: base 0.1 m ahead of the platform centre, links 0.5 m and 0.4 m.
    let (q1, q2, x, y, th) = (0.3f64, 1.2f64, 0.5f64, -0.2f64, 0.7f64);
    let lx = 0.1 + 0.5 * q1.cos() + 0.4 * (q1 + q2).cos();
    let ly = 0.5 * q1.sin() + 0.4 * (q1 + q2).sin();
    let fk_x = at["fk"][0][3].as_f64().expect("number");
    let fk_y = at["fk"][1][3].as_f64().expect("number");
    assert!((fk_x - (x + th.cos() * lx - th.sin() * ly)).abs() < 1e-12);
    assert!((fk_y - (y + th.sin() * lx + th.cos() * ly)).abs() < 1e-12);
    assert_eq!(at["J"].as_array().map(Vec::len), Some(2));
    assert_eq!(at["S"].as_array().map(Vec::len), Some(7));
    assert_eq!(at["B_bar"][0].as_array().map(Vec::len), Some(4));
    assert!(at["manipulability"].as_f64().expect("number") > 0.0);
    assert_eq!(
        at["manipulability_gradient"].as_array().map(Vec::len),
        Some(7)
    );
    assert_eq!(wrong.status.code(), Some(1));
    assert!(text(&wrong.stderr).contains("`q` has 1 values, the robot has n = 7"));
}

#[test]
fn graph_prints_the_state_machine() {
    let dot = wmm(&["graph", "missions/hello.wmm"]);
    assert_eq!(dot.status.code(), Some(0));
    let dot = text(&dot.stdout);
    assert!(dot.starts_with("digraph \"hello\" {"), "{dot}");
    assert!(
        dot.contains("\"reach\" -> \"back\" [label=\"1. done\"];"),
        "{dot}"
    );
    assert!(
        dot.contains("\"reach\" -> \"abort\" [label=\"2. elapsed > 30 s\"];"),
        "{dot}"
    );
    assert!(
        dot.contains("\"abort\" [shape=doublecircle, color=red];"),
        "{dot}"
    );
    let mermaid = text(&wmm(&["graph", "missions/hello.wmm", "--mermaid"]).stdout);
    assert!(
        mermaid.starts_with("stateDiagram-v2\n    [*] --> reach\n"),
        "{mermaid}"
    );
    assert!(
        mermaid.contains("    back --> finish: 1. done\n"),
        "{mermaid}"
    );
    assert_eq!(
        wmm(&["graph", "tests/bad/unknown_task.wmm"]).status.code(),
        Some(1)
    );
}

#[test]
fn fmt_rewrites_and_check_reports() {
    let dir = std::env::temp_dir().join(format!("wmm-cli-fmt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let messy = dir.join("messy.wmm");
    std::fs::write(
        &messy,
        "mission \"m\" {robot \"r\" period 10ms task a { on elapsed>1 s->z } final z}",
    )
    .expect("write");
    let path = messy.to_str().expect("utf-8");
    let check = wmm(&["fmt", "--check", path]);
    assert_eq!(check.status.code(), Some(1));
    assert!(text(&check.stdout).contains("is not formatted"));
    assert_eq!(wmm(&["fmt", path]).status.code(), Some(0));
    let formatted = std::fs::read_to_string(&messy).expect("readable");
    assert!(
        formatted.contains("    task a {\n        on elapsed > 1 s -> z\n    }\n"),
        "{formatted}"
    );
    assert_eq!(wmm(&["fmt", "--check", path]).status.code(), Some(0));
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(
        wmm(&["fmt", "--check", "missions/hello.wmm"]).status.code(),
        Some(0)
    );
    assert_eq!(
        wmm(&["fmt", "--check", "tests/bad/syntax_errors.wmm"])
            .status
            .code(),
        Some(1)
    );
}

#[test]
fn set_overrides_a_parameter() {
    let slow = wmm(&[
        "dry-run",
        "missions/reach_and_check.wmm",
        "--set",
        "speed=0.1 m/s",
    ]);
    let fast = wmm(&["dry-run", "missions/reach_and_check.wmm"]);
    assert_eq!(slow.status.code(), Some(0), "{}", text(&slow.stderr));
    assert_eq!(fast.status.code(), Some(0));
    // The slower approach enters `settle` later.
    let settle_time = |out: &Output| -> f64 {
        let t = text(&out.stdout);
        let line = t
            .lines()
            .find(|l| l.contains("enter settle"))
            .expect("settle entered")
            .to_string();
        line.split_whitespace()
            .next()
            .expect("time")
            .parse()
            .expect("number")
    };
    assert!(settle_time(&slow) > settle_time(&fast) + 1.0);
    let unknown = wmm(&[
        "dry-run",
        "missions/reach_and_check.wmm",
        "--set",
        "sped=1 m/s",
    ]);
    assert_eq!(unknown.status.code(), Some(1));
    assert!(text(&unknown.stderr).contains("did you mean `speed`?"));
    let wrong_unit = wmm(&[
        "check",
        "missions/reach_and_check.wmm",
        "--set",
        "speed=2 s",
    ]);
    let _ = wrong_unit;
    let bad = wmm(&["dry-run", "missions/reach_and_check.wmm", "--set", "speed"]);
    assert_eq!(bad.status.code(), Some(2));
}

#[test]
fn the_trace_records_the_parameters() {
    let trace = std::env::temp_dir().join(format!("wmm-cli-params-{}.mcap", std::process::id()));
    let out = wmm(&[
        "run",
        "missions/reach_and_check.wmm",
        "--set",
        "speed=0.1m/s",
        "--trace",
        trace.to_str().expect("utf-8"),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let bytes = std::fs::read(&trace).expect("trace written");
    std::fs::remove_file(&trace).ok();
    let back = wmm_runtime::trace::read::read(&bytes).expect("a trace");
    assert_eq!(
        back.metadata.parameters,
        "speed=0.1 m/s (--set), patience=20 s"
    );
}

#[test]
fn a_mission_the_run_loop_does_not_execute_exits_1() {
    // Torque control of a robot with a wheel unpowered: checked clean, refused by the run.
    let out = wmm(&["check", "tests/cases/torque.wmm"]);
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let trace = std::env::temp_dir().join(format!("wmm-cli-refused-{}.mcap", std::process::id()));
    let trace = trace.to_str().expect("utf-8");
    for args in [
        vec!["dry-run", "tests/cases/torque.wmm"],
        vec!["run", "tests/cases/torque.wmm", "--trace", trace],
    ] {
        let out = wmm(&args);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {out:?}");
        assert!(
            text(&out.stderr)
                .contains("torque control of a robot with 3 actuators for 4 control inputs")
        );
    }
    // Refused before anything runs: no trace is written.
    assert!(!std::path::Path::new(trace).exists());
}

/// `wmm run missions/push_slide.wmm` into a fresh temporary folder (named after `tag`): the
/// folder, the trace and the run's output (checked to have succeeded).
fn push_slide_trace(tag: &str) -> (std::path::PathBuf, std::path::PathBuf, Output) {
    push_slide_trace_with(tag, &[])
}

/// [`push_slide_trace`] with more flags to `wmm run`.
fn push_slide_trace_with(
    tag: &str,
    flags: &[&str],
) -> (std::path::PathBuf, std::path::PathBuf, Output) {
    let dir = std::env::temp_dir().join(format!("wmm-cli-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let trace = dir.join("push.mcap");
    let mut args = vec![
        "run",
        "missions/push_slide.wmm",
        "--trace",
        trace.to_str().expect("utf-8"),
    ];
    args.extend(flags);
    let out = wmm(&args);
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    (dir, trace, out)
}

#[test]
fn traces_read_back_summary_events_and_csv() {
    let (dir, trace, out) = push_slide_trace("trace");
    let trace_s = trace.to_str().expect("utf-8");
    let timeline = text(&out.stdout);
    let summary = wmm(&["trace", "summary", trace_s]);
    assert_eq!(summary.status.code(), Some(0));
    let summary = text(&summary.stdout);
    assert!(summary.contains("mission \"push and slide\" · robot unicycle_2r · backend sim"));
    assert!(summary.contains("result: Success in `finish`"), "{summary}");
    // The same facts as JSON.
    let out = wmm(&["trace", "summary", trace_s, "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(doc["metadata"]["mission"], "push and slide");
    assert_eq!(doc["metadata"]["backend"], "sim");
    assert_eq!(doc["result"]["outcome"], "success");
    assert_eq!(doc["result"]["state"], "finish");
    let states = doc["messages"]["/wmm/state"].as_u64().expect("a count");
    assert_eq!(doc["ticks"].as_u64(), Some(states));
    assert!(
        summary.contains(&format!("/wmm/state: {states} messages")),
        "{summary}"
    );
    assert!(doc["run"]["real_time_factor"].as_f64().expect("a factor") > 1.0);
    assert!(doc["events"]["state changes"].as_u64().expect("a count") >= 3);
    // The events are the timeline's lines.
    let events = text(&wmm(&["trace", "events", trace_s]).stdout);
    let lines: Vec<&str> = events.lines().collect();
    assert!(lines.len() >= 5);
    for line in &lines {
        assert!(timeline.contains(line), "{line}");
    }
    // One CSV row per tick, every row as wide as the header.
    let csv_path = dir.join("push.csv");
    let out = wmm(&[
        "trace",
        "export",
        trace_s,
        "--csv",
        "--out",
        csv_path.to_str().expect("utf-8"),
    ]);
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let csv = std::fs::read_to_string(&csv_path).expect("written");
    let mut rows = csv.lines();
    let header: Vec<&str> = rows.next().expect("a header").split(',').collect();
    assert_eq!(&header[..3], ["t", "state", "q0"]);
    let ticks = summary
        .lines()
        .find_map(|l| l.strip_prefix("/wmm/state: "))
        .and_then(|l| l.split(' ').next())
        .and_then(|n| n.parse::<usize>().ok())
        .expect("a message count");
    let rows: Vec<&str> = rows.collect();
    assert_eq!(rows.len(), ticks);
    assert!(rows.iter().all(|r| r.split(',').count() == header.len()));
    // Not a trace: exit 1 with a reason.
    let bad = dir.join("bad.mcap");
    std::fs::write(&bad, "not mcap").expect("written");
    let out = wmm(&["trace", "summary", bad.to_str().expect("utf-8")]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("does not start with the MCAP magic"));
    std::fs::remove_dir_all(&dir).ok();
}

/// `src`'s trace written again to `dst` with `null`s where it has numbers (as serde_json writes
/// a NaN or an infinity): in the samples' scalars, arrays and force, and the events' numbers.
fn with_nulls(src: &std::path::Path, dst: &std::path::Path) {
    let bytes = std::fs::read(src).expect("readable");
    let mut out = mcap::Writer::new(std::io::BufWriter::new(
        std::fs::File::create(dst).expect("created"),
    ))
    .expect("a writer");
    for (k, m) in mcap::MessageStream::new(&bytes)
        .expect("a stream")
        .enumerate()
    {
        let mut m = m.expect("a message");
        if m.channel.message_encoding == "json" {
            let mut v: serde_json::Value = serde_json::from_slice(&m.data).expect("JSON");
            if k % 7 == 0 {
                for key in ["lambda", "alpha", "blend", "blend_s", "scale", "distance"] {
                    if v.get(key).is_some() {
                        v[key] = serde_json::Value::Null;
                    }
                }
                for key in ["q", "u", "xi_ref", "force", "error"] {
                    if let Some(a) = v.get_mut(key).and_then(|a| a.as_array_mut())
                        && let Some(x) = a.first_mut()
                    {
                        *x = serde_json::Value::Null;
                    }
                }
            }
            m.data = std::borrow::Cow::Owned(serde_json::to_vec(&v).expect("JSON"));
        }
        out.write(&m).expect("written");
    }
    for r in mcap::read::LinearReader::new(&bytes).expect("records") {
        if let mcap::records::Record::Metadata(md) = r.expect("a record") {
            out.write_metadata(&md).expect("written");
        }
    }
    out.finish().expect("finished");
}

#[test]
fn a_trace_with_nulls_where_numbers_were_is_read() {
    // Older traces (and any NaN a run met) hold `null` where the schema says number:
    // `wmm trace` and `wmm plot` read them, the nulls as NaN (a gap in a plot). The JSON
    // trace's: a Protobuf one holds NaN as NaN.
    let (dir, trace, _) = push_slide_trace_with("nulls", &["--encoding", "json"]);
    let nulls = dir.join("nulls.mcap");
    with_nulls(&trace, &nulls);
    let nulls_s = nulls.to_str().expect("utf-8");
    let summary = wmm(&["trace", "summary", nulls_s]);
    assert_eq!(summary.status.code(), Some(0), "{summary:?}");
    assert!(text(&summary.stdout).contains("result: Success in `finish`"));
    for args in [
        vec!["trace", "events", nulls_s],
        vec!["trace", "export", nulls_s, "--csv", "--out", "/dev/null"],
    ] {
        let out = wmm(&args);
        assert_eq!(out.status.code(), Some(0), "{args:?}: {out:?}");
    }
    let plots = dir.join("plots");
    let out = wmm(&["plot", nulls_s, "--out", plots.to_str().expect("utf-8")]);
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn ctrl_c_and_sigterm_stop_the_run_and_finish_the_trace() {
    // SIGTERM killed the run before, its trace unfinished (no summary section).
    for (signal, code) in [("INT", 130), ("TERM", 143)] {
        let trace =
            std::env::temp_dir().join(format!("wmm-cli-sig{signal}-{}.mcap", std::process::id()));
        let trace_s = trace.to_str().expect("utf-8");
        let child = Command::new(env!("CARGO_BIN_EXE_wmm"))
            .args([
                "run",
                "tests/cases/long_hold.wmm",
                "--trace",
                trace_s,
                "--max-time",
                "100000",
            ])
            .current_dir(root())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("wmm starts");
        // Two hours of mission time take tens of seconds: interrupt it well before.
        std::thread::sleep(std::time::Duration::from_millis(1500));
        let kill = Command::new("kill")
            .args([&format!("-{signal}"), &child.id().to_string()])
            .status()
            .expect("kill runs");
        assert!(kill.success());
        let out = child.wait_with_output().expect("wmm ends");
        assert_eq!(out.status.code(), Some(code), "{signal}: {out:?}");
        assert!(text(&out.stdout).contains("result: interrupted in `wait`"));
        let summary = wmm(&["trace", "summary", trace_s]);
        assert_eq!(summary.status.code(), Some(0), "{summary:?}");
        let summary = text(&summary.stdout);
        assert!(
            summary.contains("result: Interrupted in `wait`"),
            "{summary}"
        );
        assert!(!text(&summary_stderr(trace_s)).contains("ends early"));
        std::fs::remove_file(&trace).ok();
    }
}

/// What `wmm trace summary` says on standard error (a warning for a file cut short).
fn summary_stderr(trace: &str) -> Vec<u8> {
    wmm(&["trace", "summary", trace]).stderr
}

#[test]
fn plots_render_with_the_expected_series() {
    let (dir, trace, _) = push_slide_trace("plot");
    let trace_s = trace.to_str().expect("utf-8");
    let plots = dir.join("plots");
    let out = wmm(&["plot", trace_s, "--out", plots.to_str().expect("utf-8")]);
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let series = |file: &str| -> (Vec<(String, usize)>, usize) {
        let svg = std::fs::read_to_string(plots.join(file)).expect("written");
        let doc = roxmltree::Document::parse(&svg).expect("well-formed SVG");
        // A series is a group of polylines, one per run of finite points.
        let lines = doc
            .descendants()
            .filter(|n| n.has_tag_name("g") && n.attribute("class") == Some("series"))
            .map(|g| {
                let points = g
                    .children()
                    .filter(|n| n.has_tag_name("polyline"))
                    .map(|n| {
                        n.attribute("points")
                            .unwrap_or("")
                            .split_whitespace()
                            .count()
                    })
                    .sum();
                (g.attribute("data-name").unwrap_or("").to_string(), points)
            })
            .collect();
        let circles = doc
            .descendants()
            .filter(|n| n.has_tag_name("circle"))
            .count();
        (lines, circles)
    };
    let names = |v: &[(String, usize)]| v.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
    let (velocity, _) = series("velocity.svg");
    assert_eq!(names(&velocity), ["planned", "adapted", "real"]);
    assert!(velocity[0].1 > 2000, "a point per tick: {}", velocity[0].1);
    let (indicators, _) = series("indicators.svg");
    assert_eq!(
        names(&indicators),
        ["soft", "soft (active)", "dexterity", "dexterity (active)"]
    );
    let (force, _) = series("force.svg");
    // The whole force, then the impact zoomed below it.
    assert_eq!(
        names(&force),
        ["|f|", "set-point", "contact", "|f|", "set-point", "contact"]
    );
    let (path, obstacles) = series("path.svg");
    assert_eq!(
        names(&path),
        ["boards", "end-effector", "platform", "footprint"]
    );
    assert_eq!(obstacles, 2, "the board scene's two obstacles");
    // The active indicator is drawn only while its constraint is active: "soft" is active in
    // one stretch (impact reduction before contact), so its bold series is one polyline.
    let svg = std::fs::read_to_string(plots.join("indicators.svg")).expect("written");
    let doc = roxmltree::Document::parse(&svg).expect("well-formed SVG");
    let soft = doc
        .descendants()
        .find(|n| n.attribute("data-name") == Some("soft (active)"))
        .expect("series");
    assert_eq!(
        soft.children()
            .filter(|n| n.has_tag_name("polyline"))
            .count(),
        1
    );
    // The PNGs: twice the SVG's size; in the velocity figure the adapted (red) and real
    // (green) series are inked beyond their legend's 160 pixels (the planned one lies under
    // the adapted one where the trajectory is not slowed: its legend at least), the
    // obstacles' translucent red in the path figure.
    let png = |file: &str| tiny_skia::Pixmap::load_png(plots.join(file)).expect("a PNG");
    let count = |pix: &tiny_skia::Pixmap, f: &dyn Fn(u8, u8, u8) -> bool| {
        pix.pixels()
            .iter()
            .filter(|p| f(p.red(), p.green(), p.blue()))
            .count()
    };
    // One 840-pixel panel each, but two for the indicators (distances, then the plain
    // manipulability) and the force (the whole run, then the impact).
    for (name, panels) in [
        ("velocity", 1),
        ("indicators", 2),
        ("force", 2),
        ("path", 1),
    ] {
        let pix = png(&format!("{name}.png"));
        assert_eq!((pix.width(), pix.height()), (1520, 840 * panels), "{name}");
    }
    let velocity = png("velocity.png");
    for ((r, g, b), min) in [
        ((0x1f, 0x77, 0xb4), 160),
        ((0xd6, 0x27, 0x28), 300),
        ((0x2c, 0xa0, 0x2c), 300),
    ] {
        let n = count(&velocity, &|pr, pg, pb| (pr, pg, pb) == (r, g, b));
        assert!(
            n >= min,
            "velocity.png: {n} pixels of #{r:02x}{g:02x}{b:02x}"
        );
    }
    let path = png("path.png");
    let tinted = count(&path, &|r, g, b| {
        r > 230 && (180..215).contains(&g) && b < 215 && b > 180
    });
    assert!(tinted > 5000, "path.png: {tinted} obstacle pixels");
    std::fs::remove_dir_all(&dir).ok();
}

/// `wmm sim serve MISSION --port 0 --once ARGS…` in the background; its address.
fn sim_serve(mission: &str, args: &[&str]) -> (std::process::Child, String) {
    use std::io::BufRead as _;
    let mut child = Command::new(env!("CARGO_BIN_EXE_wmm"))
        .args(["sim", "serve", mission, "--port", "0", "--once"])
        .args(args)
        .current_dir(root())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("wmm sim serve starts");
    let mut line = String::new();
    std::io::BufReader::new(child.stdout.take().expect("stdout"))
        .read_line(&mut line)
        .expect("the address");
    (child, line.trim().to_string())
}

#[test]
fn a_mission_runs_end_to_end_over_loopback_and_a_fault_ends_it_with_a_readable_trace() {
    let dir = std::env::temp_dir().join(format!("wmm-cli-remote-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    // The whole path: `wmm sim serve` and `wmm run --backend`.
    let (server, address) = sim_serve("missions/hello.wmm", &[]);
    assert!(address.starts_with("tcp://127.0.0.1:"), "{address}");
    let trace = dir.join("remote.mcap");
    let out = wmm(&[
        "run",
        "missions/hello.wmm",
        "--backend",
        &address,
        "--trace",
        trace.to_str().expect("utf-8"),
    ]);
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains(&format!("backend {address}")), "{text}");
    assert!(text.contains("result: success in `finish` at 9.740 s after 974 ticks"));
    let served = server.wait_with_output().expect("server exits");
    assert_eq!(served.status.code(), Some(0));
    let log = String::from_utf8_lossy(&served.stderr).to_string();
    assert!(
        log.contains(
            "974 cycles; the client stopped the robot and closed the session; robot stopped"
        ),
        "{log}"
    );
    // A NaN in an observation: exit 4 (the backend failed), the fault and its reason in the
    // timeline, and a trace that reads back with every sample up to the fault.
    let (server, address) = sim_serve("missions/hello.wmm", &["--fault", "nan@50"]);
    let trace = dir.join("fault.mcap");
    let trace_s = trace.to_str().expect("utf-8");
    let out = wmm(&[
        "run",
        "missions/hello.wmm",
        "--backend",
        &address,
        "--trace",
        trace_s,
    ]);
    assert_eq!(out.status.code(), Some(4), "{out:?}");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains(
            "0.500 s  fault in reach: bad observation 50: the robot's configuration is not finite: shoulder = NaN; robot stopped"
        ),
        "{text}"
    );
    server.wait_with_output().expect("server exits");
    let summary = wmm(&["trace", "summary", trace_s]);
    assert_eq!(summary.status.code(), Some(0), "{summary:?}");
    let s = String::from_utf8_lossy(&summary.stdout);
    assert!(s.contains("51 ticks from 0.000 s to 0.500 s"), "{s}");
    assert!(s.contains("result: Fault in `reach` at 0.500 s"), "{s}");
    // A robot that is not there: exit 4 with the address, no trace left behind.
    let gone = dir.join("none.mcap");
    let out = wmm(&[
        "run",
        "missions/hello.wmm",
        "--backend",
        "tcp://127.0.0.1:9",
        "--trace",
        gone.to_str().expect("utf-8"),
    ]);
    assert_eq!(out.status.code(), Some(4), "{out:?}");
    assert!(String::from_utf8_lossy(&out.stderr).contains("tcp://127.0.0.1:9: cannot connect"));
    assert!(!gone.exists());
    // Not a robot address: a usage error with the form to write.
    let out = wmm(&["run", "missions/hello.wmm", "--backend", "127.0.0.1:9"]);
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    assert!(String::from_utf8_lossy(&out.stderr).contains("write `tcp://HOST:PORT`"));
    let out = wmm(&["run", "missions/hello.wmm", "--backend", "tcp://nowhere"]);
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    assert!(String::from_utf8_lossy(&out.stderr).contains("is not HOST:PORT"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn runs_cannot_run_away_in_time_or_in_trace_size() {
    let dir = std::env::temp_dir().join(format!("wmm-cli-runaway-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    // Two holds handing over to each other every 0.5 s; the way to `finish` (a 1 kN force)
    // never opens. `wmm check` accepts it (a final state can be reached), and without
    // `--max-time` the run stops at the sum of its timeouts plus a tick's second: 2 s.
    let mission = dir.join("cycle.wmm");
    std::fs::write(
        &mission,
        format!(
            "mission \"cycle\" {{
    robot \"{}\"
    period 10 ms
    task a {{
        hold
        on force > 1000 N -> finish
        on elapsed > 0.5 s -> b
    }}
    task b {{
        hold
        on elapsed > 0.5 s -> a
    }}
    final finish
}}
",
            root().join("examples/robots/unicycle_2r.ron").display()
        ),
    )
    .expect("written");
    let m = mission.to_str().expect("utf-8");
    let out = wmm(&["check", m]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let trace = dir.join("cycle.mcap");
    let out = wmm(&["run", m, "--trace", trace.to_str().expect("utf-8")]);
    assert_eq!(
        out.status.code(),
        Some(3),
        "timed out: {}",
        text(&out.stderr)
    );
    let timeline = text(&out.stdout);
    assert!(timeline.contains("timed out"), "{timeline}");
    assert!(timeline.contains("at 2.000 s"), "{timeline}");
    // A trace cap: the run stops there with a message that says so, the trace readable.
    let capped = dir.join("capped.mcap");
    let out = wmm(&[
        "run",
        "missions/contact_transition.wmm",
        "--trace",
        capped.to_str().expect("utf-8"),
        "--max-trace-mb",
        "1",
    ]);
    assert_eq!(out.status.code(), Some(4));
    let err = text(&out.stderr);
    assert!(
        err.contains("size cap of 1 MB") && err.contains("--max-trace-mb"),
        "{err}"
    );
    let size = std::fs::metadata(&capped).expect("written").len();
    assert!(size < 1_200_000, "{size} bytes");
    let out = wmm(&["trace", "summary", capped.to_str().expect("utf-8")]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_readmes_main_command_prints_what_the_readme_shows() {
    // The README's set-up block's first command, `wmm run missions/hello.wmm --trace
    // hello.mcap` (its trace written elsewhere here), against the README's `text` block after
    // it: the timeline on standard output, then the `trace:` line on standard error.
    let readme = std::fs::read_to_string(root().join("README.md")).expect("README.md");
    let setup = readme.find("```sh\n").expect("a sh block") + "```sh\n".len();
    let first = readme[setup..].lines().next().expect("a command");
    assert!(
        first.starts_with(
            "cargo run --release -p wmm-cli -- run missions/hello.wmm --trace hello.mcap"
        ),
        "{first}"
    );
    let start = readme.find("```text\n").expect("a text block") + "```text\n".len();
    let shown = &readme[start..start + readme[start..].find("```").expect("closed")];
    let dir = std::env::temp_dir().join(format!("wmm-cli-readme-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let trace = dir.join("hello.mcap");
    let out = wmm(&[
        "run",
        "missions/hello.wmm",
        "--trace",
        trace.to_str().expect("utf-8"),
    ]);
    assert_eq!(out.status.code(), Some(0));
    let printed = format!("{}{}", text(&out.stdout), text(&out.stderr))
        .replace(trace.to_str().expect("utf-8"), "hello.mcap");
    assert!(trace.exists(), "the trace was written");
    // The real-time line's wall time and factor are this machine's: the README's must have
    // the same form and mission time, the printed one a factor that is its times' ratio.
    let real_time = |block: &str| {
        let line = block
            .lines()
            .find(|l| l.starts_with("real time: "))
            .unwrap_or_else(|| panic!("a real-time line in\n{block}"))
            .to_string();
        let words: Vec<&str> = line.split(' ').collect();
        assert_eq!(words.len(), 10, "{line}");
        assert_eq!(
            (words[3], words[4], words[6], words[8], words[9]),
            ("s", "in", "s,", "real", "time"),
            "{line}"
        );
        let number = |w: &str| w.parse::<f64>().unwrap_or_else(|_| panic!("{line}"));
        let (mission, wall) = (number(words[2]), number(words[5]));
        let factor = number(words[7].trim_end_matches('×'));
        (line, mission, wall, factor)
    };
    let (shown_line, shown_mission, ..) = real_time(shown);
    let (printed_line, mission, wall, factor) = real_time(&printed);
    assert_eq!(mission, shown_mission, "{printed_line}");
    // The wall time is printed to the millisecond: the factor lies between the mission time
    // over the wall time's bounds (a 29 ms run printed `0.029 s` may have taken 28.6 ms:
    // 340×), and is printed to the unit.
    let (low, high) = (mission / (wall + 5e-4), mission / (wall - 5e-4).max(1e-9));
    assert!(
        wall > 0.0 && factor >= low - 0.5 && factor <= high + 0.5,
        "{printed_line}: the factor outside {low:.1}-{high:.1}"
    );
    let printed = printed.replace(&printed_line, &shown_line);
    // The trace records it too.
    let back = wmm(&["trace", "summary", trace.to_str().expect("utf-8")]);
    assert!(
        text(&back.stdout).contains(&format!("real time: {mission:.3} s in ")),
        "{}",
        text(&back.stdout)
    );
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(shown, printed);
}

#[test]
fn dry_run_writes_a_trace_when_asked_and_export_needs_no_flag() {
    let dir = std::env::temp_dir().join(format!("wmm-cli-dry-trace-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let trace = dir.join("dry.mcap");
    let path = trace.to_str().expect("utf-8");
    let out = wmm(&["dry-run", "missions/hello.wmm", "--trace", path]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let stderr = text(&out.stderr);
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 2, "{stderr}");
    assert_eq!(lines[0], format!("trace: {path}"));
    assert!(lines[1].starts_with("real time: 9.740 s in "), "{stderr}");
    let summary = wmm(&["trace", "summary", path]);
    assert!(
        text(&summary.stdout).contains("backend kinematic"),
        "{}",
        text(&summary.stdout)
    );
    // `--csv` is the default format now.
    let (plain, flagged) = (
        wmm(&["trace", "export", path]),
        wmm(&["trace", "export", path, "--csv"]),
    );
    assert_eq!(plain.status.code(), Some(0));
    assert!(text(&plain.stdout).starts_with("t,state,"));
    assert_eq!(plain.stdout, flagged.stdout);
    // Without `--trace` it says of no trace.
    let out = wmm(&["dry-run", "missions/hello.wmm"]);
    assert_eq!(out.status.code(), Some(0));
    assert!(
        !text(&out.stderr).contains("trace:"),
        "{}",
        text(&out.stderr)
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn plots_draw_the_boards_the_footprint_the_thresholds_and_the_force_set_point() {
    let dir = std::env::temp_dir().join(format!("wmm-cli-plot-marks-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let trace = dir.join("ct.mcap");
    let path = trace.to_str().expect("utf-8");
    let out = wmm(&[
        "dry-run",
        "missions/contact_transition.wmm",
        "--trace",
        path,
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let plots = dir.join("plots");
    let out = wmm(&["plot", path, "--out", plots.to_str().expect("utf-8")]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let svg = |name: &str| std::fs::read_to_string(plots.join(name)).expect("a figure");
    // The series group named `name` and its polylines.
    let group = |doc: &str, name: &str| -> Option<usize> {
        let start = doc.find(&format!("data-name=\"{name}\""))?;
        let end = start + doc[start..].find("</g>")?;
        Some(doc[start..end].matches("<polyline").count())
    };
    let path_svg = svg("path.svg");
    // board.ron's one board; the footprint at six times.
    assert_eq!(group(&path_svg, "boards"), Some(1), "{path_svg}");
    assert_eq!(group(&path_svg, "footprint"), Some(6));
    let indicators = svg("indicators.svg");
    for line in [
        "avoid activate 0.3",
        "avoid release 0.45",
        "soft activate 0.4",
        "soft release 0.7",
        "dexterity activate 0.08",
        "dexterity release 0.12",
    ] {
        assert_eq!(group(&indicators, line), Some(1), "{line}");
    }
    // The legend lists each constraint once, not its active part nor its thresholds.
    assert!(indicators.contains(">avoid<"));
    // One panel per unit: the distances (avoid, soft) above the plain manipulability.
    assert_eq!(
        indicators.matches("fill=\"none\" stroke=\"black\"").count(),
        2
    );
    assert!(indicators.contains(">distance (m)<") && indicators.contains(">indicator<"));
    assert!(!indicators.contains(">avoid (active)<") && !indicators.contains(">avoid activate"));
    let force = svg("force.svg");
    assert!(group(&force, "set-point").is_some_and(|n| n >= 1));
    assert_eq!(group(&force, "contact"), Some(1));
    assert!(force.contains(">The impact at 9.3"), "the impact's zoom");
    // `--compare`: a second run (here the same mission without impact reduction) over it.
    let other = dir.join("ct_off.mcap");
    let out = wmm(&[
        "dry-run",
        "missions/contact_transition.wmm",
        "--set",
        "impact_gain=0",
        "--trace",
        other.to_str().expect("utf-8"),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let both = dir.join("both");
    let out = wmm(&[
        "plot",
        path,
        "--compare",
        other.to_str().expect("utf-8"),
        "--out",
        both.to_str().expect("utf-8"),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let read = |name: &str| std::fs::read_to_string(both.join(name)).expect("a figure");
    assert!(group(&read("force.svg"), "|f| (ct_off)").is_some());
    assert!(group(&read("velocity.svg"), "real (ct_off)").is_some());
    assert!(group(&read("path.svg"), "end-effector (ct_off)").is_some());
    std::fs::remove_dir_all(&dir).ok();
}

/// Reads one protocol frame (4-byte big-endian length, JSON) within 5 s.
fn read_frame(s: &mut std::net::TcpStream) -> serde_json::Value {
    use std::io::Read as _;
    s.set_read_timeout(Some(std::time::Duration::from_secs(5)))
        .expect("timeout");
    let mut len = [0u8; 4];
    s.read_exact(&mut len).expect("a frame's length");
    let mut body = vec![0u8; u32::from_be_bytes(len) as usize];
    s.read_exact(&mut body).expect("a frame");
    serde_json::from_slice(&body).expect("JSON")
}

#[test]
fn sim_serve_tells_a_second_client_it_is_busy_and_drops_a_silent_one_after_its_handshake() {
    // Before: each silent connection held the server 5 s, and clients queued behind it.
    use std::io::Write as _;
    let (server, address) = sim_serve("missions/hello.wmm", &[]);
    let address = address.trim_start_matches("tcp://").to_string();
    let start = std::time::Instant::now();
    let mut silent = std::net::TcpStream::connect(&address).expect("connects");
    std::thread::sleep(std::time::Duration::from_millis(100));
    let mut second = std::net::TcpStream::connect(&address).expect("connects");
    let hello = serde_json::to_vec(&serde_json::json!({
        "type": "hello", "protocol": 1, "client": "test"
    }))
    .expect("JSON");
    let mut frame = (hello.len() as u32).to_be_bytes().to_vec();
    frame.extend_from_slice(&hello);
    second.write_all(&frame).expect("hello");
    let busy = read_frame(&mut second);
    assert_eq!(busy["type"], "error", "{busy}");
    assert!(
        busy["reason"]
            .as_str()
            .is_some_and(|r| r.starts_with("busy")),
        "{busy}"
    );
    assert!(
        start.elapsed() < std::time::Duration::from_millis(900),
        "{:?}",
        start.elapsed()
    );
    // The silent one is told why and dropped after the handshake deadline (1 s).
    let dropped = read_frame(&mut silent);
    let after = start.elapsed();
    assert_eq!(dropped["type"], "error", "{dropped}");
    assert!(
        after >= std::time::Duration::from_millis(900) && after < std::time::Duration::from_secs(3),
        "{after:?}"
    );
    let out = server.wait_with_output().expect("serve ends (--once)");
    assert_eq!(out.status.code(), Some(0), "{out:?}");
}

/// A mission whose guards read the tip-over margin records it each tick, and `wmm plot` draws
/// it (`margins.svg`, beside the paper's figures); a mission that reads neither margin has no
/// such figure.
#[test]
fn plots_draw_the_margins_a_run_measured() {
    let dir = std::env::temp_dir().join(format!("wmm-cli-margins-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let src = std::fs::read_to_string(root().join("missions/hello.wmm"))
        .expect("hello")
        .replace("\"../", &format!("\"{}/", root().display()))
        .replacen(
            "on elapsed > 30 s -> abort",
            "on elapsed > 30 s -> abort\n        on tip_margin < -1 m -> abort",
            1,
        );
    assert!(src.contains("tip_margin"));
    let mission = dir.join("tip.wmm");
    std::fs::write(&mission, src).expect("written");
    for (file, margins) in [(mission, true), (root().join("missions/hello.wmm"), false)] {
        let trace = dir.join("t.mcap");
        let plots = dir.join(format!("plots-{margins}"));
        let out = wmm(&[
            "run",
            file.to_str().expect("utf-8"),
            "--trace",
            trace.to_str().expect("utf-8"),
        ]);
        assert_eq!(out.status.code(), Some(0), "{out:?}");
        let out = wmm(&[
            "plot",
            trace.to_str().expect("utf-8"),
            "--out",
            plots.to_str().expect("utf-8"),
        ]);
        assert_eq!(out.status.code(), Some(0), "{out:?}");
        let svg = plots.join("margins.svg");
        assert_eq!(svg.exists(), margins, "{}", svg.display());
        if margins {
            let svg = std::fs::read_to_string(svg).expect("written");
            let doc = roxmltree::Document::parse(&svg).expect("well-formed SVG");
            let tip_points: usize = doc
                .descendants()
                .filter(|n| n.attribute("data-name") == Some("tip-over (m)"))
                .flat_map(|g| g.children().filter(|n| n.has_tag_name("polyline")))
                .map(|n| {
                    n.attribute("points")
                        .unwrap_or("")
                        .split_whitespace()
                        .count()
                })
                .sum();
            assert!(tip_points > 500, "{tip_points} points");
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}
