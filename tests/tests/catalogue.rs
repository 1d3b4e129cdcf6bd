//! The diagnostic catalogues (`lang/src/codes/`, `runtime/src/files/codes/`): every code is
//! built by one constructor there and nowhere else, and every code has a fixture in the
//! bad-input corpora whose rendering shows a label and a help.

use std::collections::{BTreeMap, BTreeSet};

use wmm_tests::{modgraph::code_only, root, rust_files};

const CATALOGUES: &[&str] = &["lang/src/codes", "runtime/src/files/codes"];
const SOURCES: &[&str] = &["lang/src", "runtime/src", "cli/src"];

/// The `wmm::AREA::NAME` strings of a text.
fn codes_in(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(k) = rest.find("\"wmm::") {
        let tail = &rest[k + 1..];
        let end = tail.find('"').unwrap_or(tail.len());
        let code = &tail[..end];
        if code.split("::").count() == 3
            && code
                .chars()
                .all(|c| c.is_ascii_lowercase() || c == '_' || c == ':')
        {
            out.push(code.to_string());
        }
        rest = &tail[end..];
    }
    out
}

/// Each code of the catalogues, with the constructor (file, function) that builds it.
fn catalogue() -> BTreeMap<String, BTreeSet<(String, String)>> {
    let mut by_code: BTreeMap<String, BTreeSet<(String, String)>> = BTreeMap::new();
    for dir in CATALOGUES {
        for path in rust_files(&root().join(dir)) {
            let text = code_only_keep_strings(&std::fs::read_to_string(&path).expect("readable"));
            let mut current = String::new();
            for line in text.lines() {
                if let Some(rest) = line.strip_prefix("pub fn ") {
                    current = rest.split('(').next().unwrap_or("").to_string();
                }
                for code in codes_in(line) {
                    by_code
                        .entry(code)
                        .or_default()
                        .insert((path.display().to_string(), current.clone()));
                }
            }
        }
    }
    by_code
}

/// The code without comments and test modules, string literals kept (they are what we look
/// for): the lines where `code_only` leaves code, taken from the original text.
fn code_only_keep_strings(text: &str) -> String {
    let blanked = code_only(text);
    text.lines()
        .zip(blanked.lines())
        .map(|(orig, code)| if code.trim().is_empty() { "" } else { orig })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn every_code_has_one_constructor_in_a_catalogue() {
    let by_code = catalogue();
    assert!(by_code.len() >= 60, "{} codes", by_code.len());
    for (code, ctors) in &by_code {
        assert_eq!(ctors.len(), 1, "`{code}` is built by {ctors:?}");
        let (file, func) = ctors.iter().next().expect("one");
        let area = code.split("::").nth(1).expect("an area");
        assert!(
            file.ends_with(&format!("codes/{area}.rs")),
            "`{code}` is in {file}, not in its area's catalogue"
        );
        assert!(!func.is_empty(), "`{code}` is outside a constructor");
    }
}

#[test]
fn no_code_is_written_outside_the_catalogues() {
    let mut outside = Vec::new();
    for dir in SOURCES {
        for path in rust_files(&root().join(dir)) {
            let rel = path.strip_prefix(root()).expect("in the repository");
            if CATALOGUES.iter().any(|c| rel.starts_with(c)) {
                continue;
            }
            let text = code_only_keep_strings(&std::fs::read_to_string(&path).expect("readable"));
            for (k, line) in text.lines().enumerate() {
                for code in codes_in(line) {
                    outside.push(format!("{}:{}: {code}", rel.display(), k + 1));
                }
            }
        }
    }
    assert!(
        outside.is_empty(),
        "codes written outside a catalogue:\n{}",
        outside.join("\n")
    );
}

/// The diagnostics of a rendered snapshot, by code: does each show a label and a help?
fn rendered(snapshot: &str) -> Vec<(String, bool, bool)> {
    let mut out: Vec<(String, bool, bool)> = Vec::new();
    for line in snapshot.lines() {
        let t = line.trim();
        if t.starts_with("wmm::") && !t.contains(' ') {
            out.push((t.to_string(), false, false));
        } else if let Some(last) = out.last_mut() {
            last.1 |= t.contains("╰──");
            last.2 |= t.starts_with("help:");
        }
    }
    out
}

#[test]
fn every_code_has_a_fixture_with_a_label_and_a_help() {
    let dir = root().join("tests/tests/snapshots");
    let mut seen: BTreeMap<String, (bool, bool, String)> = BTreeMap::new();
    for e in std::fs::read_dir(&dir).expect("snapshots").flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        // The bad-input corpora: missions, robots, URDFs, scenes, inputs, overrides, formatting.
        if !name.starts_with("diagnostics__") {
            continue;
        }
        let text = std::fs::read_to_string(e.path()).expect("readable");
        for (code, label, help) in rendered(&text) {
            let entry = seen.entry(code).or_insert((false, false, name.clone()));
            entry.0 |= label;
            entry.1 |= help;
        }
    }
    let mut missing = Vec::new();
    for code in catalogue().keys() {
        match seen.get(code) {
            None => missing.push(format!("{code}: no fixture")),
            Some((false, _, f)) => missing.push(format!("{code}: no label in {f}")),
            Some((_, false, f)) => missing.push(format!("{code}: no help in {f}")),
            Some(_) => {}
        }
    }
    assert!(missing.is_empty(), "{}", missing.join("\n"));
}

#[test]
fn the_snapshot_reader_sees_labels_and_helps() {
    let got =
        rendered("wmm::check::a\n\n  × m\n   ·   ╰── here\n  help: do\nwmm::check::b\n\n  × n\n");
    assert_eq!(
        got,
        [
            ("wmm::check::a".to_string(), true, true),
            ("wmm::check::b".to_string(), false, false)
        ]
    );
}
