//! `wmm lsp`: a Language Server Protocol server over standard input and output, for editors.
//!
//! What it does so far: every check of `wmm check` (the mission's, and against its robot and
//! scene, read from disk relative to the document) published as diagnostics when a document
//! is opened or changed (each file's on its own URI: a bad robot file's problems on the robot
//! file), cleared when it is closed; formatting (`wmm fmt`); the document's symbols (tasks,
//! final states, constraints, parameters); go to definition of a task, final state,
//! constraint or parameter by name. Positions are in UTF-16 code units unless the client
//! offers UTF-8. Documents are synchronised whole.

use std::{
    collections::{BTreeMap, BTreeSet},
    path::{Path, PathBuf},
};

use lsp_server::{Connection, Message, Notification, Request, Response};
use serde_json::{Value, json};
use wmm_lang::{Diagnostic, Severity, SymbolKind};
use wmm_runtime::files::{meshes, project};

use crate::{
    exit::Exit,
    lines::{self, Unit},
    load,
};

pub fn serve() -> Exit {
    let (connection, io) = Connection::stdio();
    let served = run(&connection);
    drop(connection);
    let joined = io.join();
    match (served, joined) {
        (Ok(()), Ok(())) => Exit::Success,
        (Err(e), _) => {
            eprintln!("error: wmm lsp: {e}");
            Exit::Io
        }
        (_, Err(e)) => {
            eprintln!("error: wmm lsp: {e}");
            Exit::Io
        }
    }
}

struct Server<'c> {
    connection: &'c Connection,
    encoding: Unit,
    /// Open documents' texts, by URI.
    documents: BTreeMap<String, String>,
    /// The URIs each document's check published diagnostics on (its own, its robot's, ...).
    published: BTreeMap<String, BTreeSet<String>>,
}

fn run(connection: &Connection) -> Result<(), String> {
    let (id, params) = connection.initialize_start().map_err(|e| e.to_string())?;
    let utf8 = params["capabilities"]["general"]["positionEncodings"]
        .as_array()
        .is_some_and(|e| e.iter().any(|e| e == "utf-8"));
    let encoding = if utf8 { Unit::Utf8 } else { Unit::Utf16 };
    connection
        .initialize_finish(
            id,
            json!({
                "capabilities": {
                    "positionEncoding": if utf8 { "utf-8" } else { "utf-16" },
                    "textDocumentSync": {"openClose": true, "change": 1},
                    "documentFormattingProvider": true,
                    "documentSymbolProvider": true,
                    "definitionProvider": true,
                },
                "serverInfo": {"name": "wmm", "version": env!("CARGO_PKG_VERSION")},
            }),
        )
        .map_err(|e| e.to_string())?;
    let mut server = Server {
        connection,
        encoding,
        documents: BTreeMap::new(),
        published: BTreeMap::new(),
    };
    for message in &connection.receiver {
        match message {
            Message::Request(request) => {
                if connection
                    .handle_shutdown(&request)
                    .map_err(|e| e.to_string())?
                {
                    return Ok(());
                }
                let response = server.request(&request);
                server.send(response.into())?;
            }
            Message::Notification(n) => server.notification(&n)?,
            Message::Response(_) => {}
        }
    }
    Ok(())
}

/// Byte offsets and LSP positions of one text.
struct Lines<'s>(lines::Lines<'s>);

impl<'s> Lines<'s> {
    fn new(src: &'s str, unit: Unit) -> Self {
        Lines(lines::Lines::new(src, unit))
    }

    fn position(&self, at: usize) -> Value {
        let (line, character) = self.0.position(at);
        json!({"line": line, "character": character})
    }

    fn range(&self, start: usize, end: usize) -> Value {
        json!({"start": self.position(start), "end": self.position(end.max(start))})
    }

    /// The byte offset of an LSP position (clamped to its line and the text).
    fn offset(&self, position: &Value) -> usize {
        let number = |key: &str| position[key].as_u64().unwrap_or(0) as usize;
        self.0.offset(number("line"), number("character"))
    }
}

/// The path a document's URI names (`file://`), or a path in the current folder named as the
/// URI's last part (an unsaved document: its robot then relative to the current folder).
fn path_of(uri: &str) -> PathBuf {
    match meshes::target(uri, Path::new(".")) {
        meshes::Target::Local(path) => path,
        meshes::Target::Remote => {
            PathBuf::from(uri.rsplit(['/', ':']).next().unwrap_or("untitled.wmm"))
        }
    }
}

fn uri_of(name: &str) -> String {
    let path = Path::new(name);
    let absolute = path
        .canonicalize()
        .unwrap_or_else(|_| std::env::current_dir().map_or(path.to_path_buf(), |d| d.join(path)));
    meshes::file_url(&absolute)
}

fn lsp_diagnostic(d: &Diagnostic, uri: &str, lines: &Lines<'_>) -> Value {
    let (first, rest) = match d.labels.split_first() {
        Some((f, rest)) => (Some(f), rest),
        None => (None, &[][..]),
    };
    let range = first.map_or_else(
        || lines.range(0, 0),
        |l| lines.range(l.span.start, l.span.end),
    );
    let mut message = d.message.clone();
    if let Some(first) = first.filter(|f| !f.text.is_empty()) {
        message.push_str(": ");
        message.push_str(&first.text);
    }
    if let Some(help) = &d.help {
        message.push_str("\nhelp: ");
        message.push_str(help);
    }
    let related: Vec<Value> = rest
        .iter()
        .map(|l| {
            json!({
                "location": {"uri": uri, "range": lines.range(l.span.start, l.span.end)},
                "message": if l.text.is_empty() { d.message.clone() } else { l.text.clone() },
            })
        })
        .collect();
    json!({
        "range": range,
        "severity": match d.severity { Severity::Error => 1, Severity::Warning => 2 },
        "code": d.code,
        "source": "wmm",
        "message": message,
        "relatedInformation": related,
    })
}

impl Server<'_> {
    fn send(&self, message: Message) -> Result<(), String> {
        self.connection
            .sender
            .send(message)
            .map_err(|e| format!("the editor went away: {e}"))
    }

    fn notify(&self, method: &str, params: Value) -> Result<(), String> {
        self.send(Notification::new(method.to_string(), params).into())
    }

    fn notification(&mut self, n: &Notification) -> Result<(), String> {
        let uri = n.params["textDocument"]["uri"]
            .as_str()
            .unwrap_or_default()
            .to_string();
        match n.method.as_str() {
            "textDocument/didOpen" => {
                let text = n.params["textDocument"]["text"]
                    .as_str()
                    .unwrap_or_default();
                self.documents.insert(uri.clone(), text.to_string());
                self.check(&uri)
            }
            "textDocument/didChange" => {
                // Whole-document synchronisation: the last change is the text.
                if let Some(text) = n.params["contentChanges"]
                    .as_array()
                    .and_then(|c| c.last())
                    .and_then(|c| c["text"].as_str())
                {
                    self.documents.insert(uri.clone(), text.to_string());
                }
                self.check(&uri)
            }
            "textDocument/didClose" => {
                self.documents.remove(&uri);
                for other in self.published.remove(&uri).unwrap_or_default() {
                    self.notify(
                        "textDocument/publishDiagnostics",
                        json!({"uri": other, "diagnostics": []}),
                    )?;
                }
                Ok(())
            }
            _ => Ok(()),
        }
    }

    /// Checks the document at `uri` as `wmm check` would, with its robot and scene from disk,
    /// and publishes every file's diagnostics (and none where there were some before).
    fn check(&mut self, uri: &str) -> Result<(), String> {
        let Some(text) = self.documents.get(uri).cloned() else {
            return Ok(());
        };
        let path = path_of(uri);
        let loaded = project::check(&path, text, &[], &mut load::read_referenced);
        let mut now = BTreeSet::new();
        for (k, report) in loaded.reports.iter().enumerate() {
            let file_uri = if k == 0 {
                uri.to_string()
            } else {
                uri_of(&report.name)
            };
            let lines = Lines::new(&report.src, self.encoding);
            let diagnostics: Vec<Value> = report
                .diagnostics
                .iter()
                .map(|d| lsp_diagnostic(d, &file_uri, &lines))
                .collect();
            self.notify(
                "textDocument/publishDiagnostics",
                json!({"uri": file_uri, "diagnostics": diagnostics}),
            )?;
            now.insert(file_uri);
        }
        if !now.contains(uri) {
            self.notify(
                "textDocument/publishDiagnostics",
                json!({"uri": uri, "diagnostics": []}),
            )?;
            now.insert(uri.to_string());
        }
        for gone in self
            .published
            .insert(uri.to_string(), now.clone())
            .unwrap_or_default()
            .difference(&now)
        {
            self.notify(
                "textDocument/publishDiagnostics",
                json!({"uri": gone, "diagnostics": []}),
            )?;
        }
        Ok(())
    }

    fn request(&self, r: &Request) -> Response {
        let uri = r.params["textDocument"]["uri"].as_str().unwrap_or_default();
        let Some(text) = self.documents.get(uri) else {
            return match r.method.as_str() {
                "textDocument/formatting"
                | "textDocument/documentSymbol"
                | "textDocument/definition" => Response::new_err(
                    r.id.clone(),
                    lsp_server::ErrorCode::InvalidParams as i32,
                    format!("`{uri}` is not an open document"),
                ),
                _ => Response::new_err(
                    r.id.clone(),
                    lsp_server::ErrorCode::MethodNotFound as i32,
                    format!("wmm lsp does not answer `{}`", r.method),
                ),
            };
        };
        let lines = Lines::new(text, self.encoding);
        let result = match r.method.as_str() {
            "textDocument/formatting" => match wmm_lang::fmt::format(text) {
                Ok(formatted) if formatted == *text => json!([]),
                Ok(formatted) => json!([{
                    "range": lines.range(0, text.len()),
                    "newText": formatted,
                }]),
                // A file with syntax errors is not formatted (its diagnostics say why).
                Err(_) => Value::Null,
            },
            "textDocument/documentSymbol" => Value::Array(
                wmm_lang::symbols(text)
                    .iter()
                    .map(|s| {
                        let (kind, detail) = match s.kind {
                            SymbolKind::Task => (12, "task"),
                            SymbolKind::Final => (24, "final state"),
                            SymbolKind::Constraint => (19, "constraint"),
                            SymbolKind::Param => (14, "parameter"),
                        };
                        json!({
                            "name": s.name,
                            "detail": detail,
                            "kind": kind,
                            "range": lines.range(s.span.start, s.span.end),
                            "selectionRange": lines.range(s.name_span.start, s.name_span.end),
                        })
                    })
                    .collect(),
            ),
            "textDocument/definition" => {
                let at = lines.offset(&r.params["position"]);
                let word = word_at(text, at);
                wmm_lang::symbols(text)
                    .iter()
                    .find(|s| Some(s.name.as_str()) == word)
                    .map_or(Value::Null, |s| {
                        json!({
                            "uri": uri,
                            "range": lines.range(s.name_span.start, s.name_span.end),
                        })
                    })
            }
            _ => {
                return Response::new_err(
                    r.id.clone(),
                    lsp_server::ErrorCode::MethodNotFound as i32,
                    format!("wmm lsp does not answer `{}`", r.method),
                );
            }
        };
        Response::new_ok(r.id.clone(), result)
    }
}

/// The identifier (letters, digits, `_`) around byte `at` of `text`.
fn word_at(text: &str, at: usize) -> Option<&str> {
    let is_word = |c: char| c.is_alphanumeric() || c == '_';
    let mut at = at.min(text.len());
    while !text.is_char_boundary(at) {
        at -= 1;
    }
    let start = text[..at]
        .char_indices()
        .rev()
        .take_while(|&(_, c)| is_word(c))
        .last()
        .map_or(at, |(k, _)| k);
    let end = text[at..]
        .char_indices()
        .find(|&(_, c)| !is_word(c))
        .map_or(text.len(), |(k, _)| at + k);
    (start < end).then(|| &text[start..end])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_word_under_the_cursor() {
        let t = "on done -> finish_ok }";
        assert_eq!(word_at(t, 12), Some("finish_ok"));
        assert_eq!(word_at(t, 11), Some("finish_ok"));
        assert_eq!(word_at(t, 20), Some("finish_ok"));
        assert_eq!(word_at(t, 21), None);
        // Inside a character: the word it is in.
        assert_eq!(word_at("-> çà", 4), Some("çà"));
    }
}
