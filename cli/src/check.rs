//! `wmm check FILE`: every static problem of a mission and of the robot it names, as text for
//! a person (`--format human`, the default) or for a pipeline: `--format json` (every
//! diagnostic with its code, severity, file, line/column range, message, labels and help) or
//! `--format sarif` (SARIF 2.1.0, what code-scanning services read).

use std::path::Path;

use serde_json::{Value, json};
use wmm_lang::{Diagnostic, Severity};
use wmm_runtime::files::project::{FileReport, Loaded};

use crate::{exit::Exit, load};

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

/// Lines and columns of a file's byte offsets: 1-based lines, 1-based columns counted in
/// Unicode scalar values (characters).
struct Lines<'s> {
    src: &'s str,
    starts: Vec<usize>,
}

impl<'s> Lines<'s> {
    fn new(src: &'s str) -> Self {
        let mut starts = vec![0];
        starts.extend(src.match_indices('\n').map(|(k, _)| k + 1));
        Lines { src, starts }
    }

    /// (line, column) of byte `at` (clamped into the file, and back to a character boundary).
    fn position(&self, at: usize) -> (usize, usize) {
        let mut at = at.min(self.src.len());
        while !self.src.is_char_boundary(at) {
            at -= 1;
        }
        let line = self.starts.partition_point(|&s| s <= at);
        let start = self.starts[line - 1];
        (line, self.src[start..at].chars().count() + 1)
    }

    fn range(&self, start: usize, end: usize) -> Value {
        let (l0, c0) = self.position(start);
        let (l1, c1) = self.position(end.max(start));
        json!({
            "start": {"line": l0, "column": c0, "offset": start.min(self.src.len())},
            "end": {"line": l1, "column": c1, "offset": end.max(start).min(self.src.len())},
        })
    }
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
        let lines = Lines::new(&r.src);
        for d in &r.diagnostics {
            let labels: Vec<Value> = d
                .labels
                .iter()
                .enumerate()
                .map(|(k, l)| {
                    json!({
                        "text": l.text,
                        "primary": k == 0,
                        "range": lines.range(l.span.start, l.span.end),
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
    let (l0, c0) = lines.position(start);
    let (l1, c1) = lines.position(end.max(start));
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
        let lines = Lines::new(&r.src);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_count_lines_and_characters() {
        let l = Lines::new("ab\nçd\n\nx");
        assert_eq!(l.position(0), (1, 1));
        assert_eq!(l.position(2), (1, 3));
        assert_eq!(l.position(3), (2, 1));
        // `ç` is two bytes: `d` is the second character.
        assert_eq!(l.position(5), (2, 2));
        // Inside a character: its start.
        assert_eq!(l.position(4), (2, 1));
        assert_eq!(l.position(7), (3, 1));
        assert_eq!(l.position(8), (4, 1));
        assert_eq!(l.position(99), (4, 2));
    }
}
