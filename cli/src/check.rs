//! `wmm check FILE`: every static problem of a mission and of the robot it names, as text for
//! a person (`--format human`, the default) or for a pipeline: `--format json` (every
//! diagnostic with its code, severity, file, line/column range, message, labels and help) or
//! `--format sarif` (SARIF 2.1.0, what code-scanning services read).

use std::path::Path;

use serde_json::{Value, json};
use wmm_lang::{Diagnostic, Severity};
use wmm_runtime::files::project::{FileReport, Loaded};

use crate::{
    exit::Exit,
    lines::{Lines, Unit},
    load,
};

/// How `wmm check` reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Rendered diagnostics on standard error, a summary line on standard output.
    Human,
    /// One JSON document on standard output.
    Json,
    /// A SARIF 2.1.0 log on standard output.
    Sarif,
}

pub fn check(file: &Path, overrides: &[(String, String)], format: Format) -> Exit {
    if format != Format::Human {
        return match load::check_quietly(file, overrides) {
            Ok(loaded) => {
                let doc = match format {
                    Format::Sarif => sarif(&loaded),
                    _ => report(file, &loaded),
                };
                let exit = crate::exit::write_stdout(&format!("{doc:#}\n"));
                match (exit, loaded.outline.is_some()) {
                    (Exit::Success, false) => Exit::InvalidInput,
                    (exit, _) => exit,
                }
            }
            Err(exit) => exit,
        };
    }
    match load::check(file, overrides) {
        Ok((o, warnings)) => crate::exit::write_stdout(&format!(
            "ok: mission \"{}\": {} task{}, {} final state{}, robot {} (n {}, ndof {}){}\n",
            o.mission,
            o.tasks,
            if o.tasks == 1 { "" } else { "s" },
            o.finals,
            if o.finals == 1 { "" } else { "s" },
            o.robot,
            o.n,
            o.ndof,
            match warnings {
                0 => String::new(),
                1 => ", 1 warning".to_string(),
                w => format!(", {w} warnings"),
            }
        )),
        Err(exit) => exit,
    }
}

/// 1-based (line, column in characters) of byte `at`.
fn position(lines: &Lines<'_>, at: usize) -> (usize, usize) {
    let (line, column) = lines.position(at);
    (line + 1, column + 1)
}

/// A range of bytes as the JSON report gives it: 1-based lines and columns, byte offsets.
fn range(lines: &Lines<'_>, start: usize, end: usize) -> Value {
    let end = end.max(start);
    let ((l0, c0), (l1, c1)) = (position(lines, start), position(lines, end));
    json!({
        "start": {"line": l0, "column": c0, "offset": lines.clamp(start)},
        "end": {"line": l1, "column": c1, "offset": lines.clamp(end)},
    })
}

fn severity(d: &Diagnostic) -> &'static str {
    match d.severity {
        Severity::Error => "error",
        Severity::Warning => "warning",
    }
}

/// The `--format json` document.
fn report(file: &Path, loaded: &Loaded) -> Value {
    let mut diagnostics = Vec::new();
    for r in &loaded.reports {
        let lines = Lines::new(&r.src, Unit::Chars);
        for d in &r.diagnostics {
            let labels: Vec<Value> = d
                .labels
                .iter()
                .enumerate()
                .map(|(k, l)| {
                    json!({
                        "text": l.text,
                        "primary": k == 0,
                        "range": range(&lines, l.span.start, l.span.end),
                    })
                })
                .collect();
            diagnostics.push(json!({
                "code": d.code,
                "severity": severity(d),
                "file": r.name,
                "message": d.message,
                "range": labels.first().map_or(Value::Null, |l| l["range"].clone()),
                "labels": labels,
                "help": d.help,
            }));
        }
    }
    json!({
        "file": file.display().to_string(),
        "ok": loaded.outline.is_some(),
        "errors": loaded.errors(),
        "warnings": loaded.warnings(),
        "outline": loaded.outline.as_ref().map(|o| json!({
            "mission": o.mission,
            "tasks": o.tasks,
            "finals": o.finals,
            "robot": o.robot,
            "n": o.n,
            "ndof": o.ndof,
        })),
        "diagnostics": diagnostics,
    })
}

/// A SARIF region of bytes `start..end` of a file.
fn region(lines: &Lines<'_>, start: usize, end: usize) -> Value {
    let ((l0, c0), (l1, c1)) = (position(lines, start), position(lines, end.max(start)));
    json!({"startLine": l0, "startColumn": c0, "endLine": l1, "endColumn": c1})
}

fn location(r: &FileReport, lines: &Lines<'_>, start: usize, end: usize, text: &str) -> Value {
    let mut loc = json!({
        "physicalLocation": {
            "artifactLocation": {"uri": uri(&r.name)},
            "region": region(lines, start, end),
        }
    });
    if !text.is_empty() {
        loc["message"] = json!({ "text": text });
    }
    loc
}

/// A relative path as a relative URI reference (`/` separators, spaces and the like escaped).
fn uri(path: &str) -> String {
    wmm_runtime::files::meshes::percent_encoded(&path.replace('\\', "/"), b"-._~/:")
}

/// The `--format sarif` log: one run of the tool `wmm`, a rule per diagnostic code met, a
/// result per diagnostic (its primary label the location, the others related locations; the
/// help after the message).
fn sarif(loaded: &Loaded) -> Value {
    let mut rules: Vec<&str> = loaded
        .reports
        .iter()
        .flat_map(|r| r.diagnostics.iter().map(|d| d.code))
        .collect();
    rules.sort_unstable();
    rules.dedup();
    let mut results = Vec::new();
    for r in &loaded.reports {
        let lines = Lines::new(&r.src, Unit::Chars);
        for d in &r.diagnostics {
            let text = match &d.help {
                Some(h) => format!("{}\nhelp: {h}", d.message),
                None => d.message.clone(),
            };
            let (first, rest) = match d.labels.split_first() {
                Some((f, rest)) => (Some(f), rest),
                None => (None, &[][..]),
            };
            let locations: Vec<Value> = match first {
                Some(l) => vec![location(r, &lines, l.span.start, l.span.end, &l.text)],
                None => {
                    vec![json!({"physicalLocation": {"artifactLocation": {"uri": uri(&r.name)}}})]
                }
            };
            let related: Vec<Value> = rest
                .iter()
                .enumerate()
                .map(|(k, l)| {
                    let mut loc = location(r, &lines, l.span.start, l.span.end, &l.text);
                    loc["id"] = json!(k + 1);
                    loc
                })
                .collect();
            let mut result = json!({
                "ruleId": d.code,
                "ruleIndex": rules.binary_search(&d.code).unwrap_or(0),
                "level": severity(d),
                "message": {"text": text},
                "locations": locations,
            });
            if !related.is_empty() {
                result["relatedLocations"] = json!(related);
            }
            results.push(result);
        }
    }
    json!({
        "$schema": "https://json.schemastore.org/sarif-2.1.0.json",
        "version": "2.1.0",
        "runs": [{
            "tool": {"driver": {
                "name": "wmm",
                "version": env!("CARGO_PKG_VERSION"),
                "rules": rules.iter().map(|c| json!({"id": c})).collect::<Vec<_>>(),
            }},
            "columnKind": "unicodeCodePoints",
            "results": results,
        }],
    })
}
