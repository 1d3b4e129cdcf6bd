//! `wmm lsp`: a Language Server Protocol server over standard input and output, for editors.
//!
//! Every check of `wmm check` (the mission's, and against its robot and scene, read from disk
//! relative to the document) is published as diagnostics when a document is opened, and after
//! changes once no other change has come for the debounce time (each file's on its own URI: a
//! bad robot file's problems on the robot file), cleared when it is closed. Then: formatting
//! (`wmm fmt`), hover (a keyword's documentation from docs/language.md, a quantity in SI, a
//! constraint's definition, a parameter's value, a joint's limits from the robot), go to
//! definition (states, constraints, parameters; the robot and scene files; a joint in the robot
//! file, a surface in the scene), find references, completion, rename, document symbols, and
//! the quick fixes of the diagnostics that carry one. Positions are in UTF-16 code units
//! unless the client offers UTF-8. Changes are applied incrementally (ranges), or whole.

use std::{
    collections::{BTreeMap, BTreeSet},
    path::{Path, PathBuf},
    time::Duration,
};

use lsp_server::{Connection, Message, Notification, Request, Response};
use serde_json::{Value, json};
use wmm_lang::{
    Diagnostic, Severity, SymbolKind,
    facts::{RobotFacts, SceneFacts},
    ide::{self, CompletionKind, Index, Role},
};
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

/// How long after a change the document is checked when no other change comes first.
const DEBOUNCE: Duration = Duration::from_millis(20);

struct Server<'c> {
    connection: &'c Connection,
    encoding: Unit,
    debounce: Duration,
    /// Open documents, by URI.
    documents: BTreeMap<String, Document>,
    /// Documents changed since their last check.
    dirty: BTreeSet<String>,
    /// The URIs each document's check published diagnostics on (its own, its robot's, ...).
    published: BTreeMap<String, BTreeSet<String>>,
}

/// An open document and what its last check found.
#[derive(Default)]
struct Document {
    text: String,
    /// The mission's own diagnostics (their fixes for code actions).
    diagnostics: Vec<Diagnostic>,
    robot: Option<RobotFacts>,
    scene: Option<SceneFacts>,
}

fn run(connection: &Connection) -> Result<(), String> {
    let (id, params) = connection.initialize_start().map_err(|e| e.to_string())?;
    let utf8 = params["capabilities"]["general"]["positionEncodings"]
        .as_array()
        .is_some_and(|e| e.iter().any(|e| e == "utf-8"));
    let encoding = if utf8 { Unit::Utf8 } else { Unit::Utf16 };
    let debounce = params["initializationOptions"]["debounce_ms"]
        .as_u64()
        .map_or(DEBOUNCE, Duration::from_millis);
    connection
        .initialize_finish(
            id,
            json!({
                "capabilities": {
                    "positionEncoding": if utf8 { "utf-8" } else { "utf-16" },
                    "textDocumentSync": {"openClose": true, "change": 2},
                    "documentFormattingProvider": true,
                    "documentSymbolProvider": true,
                    "definitionProvider": true,
                    "referencesProvider": true,
                    "hoverProvider": true,
                    "completionProvider": {"triggerCharacters": [" ", "(", ">"]},
                    "renameProvider": {"prepareProvider": true},
                    "codeActionProvider": {"codeActionKinds": ["quickfix"]},
                },
                "serverInfo": {"name": "wmm", "version": env!("CARGO_PKG_VERSION")},
            }),
        )
        .map_err(|e| e.to_string())?;
    let mut server = Server {
        connection,
        encoding,
        debounce,
        documents: BTreeMap::new(),
        dirty: BTreeSet::new(),
        published: BTreeMap::new(),
    };
    loop {
        let message = if server.dirty.is_empty() {
            match connection.receiver.recv() {
                Ok(m) => m,
                Err(_) => return Ok(()),
            }
        } else {
            match connection.receiver.recv_timeout(server.debounce) {
                Ok(m) => m,
                Err(e) if e.is_timeout() => {
                    server.check_dirty()?;
                    continue;
                }
                Err(_) => return Ok(()),
            }
        };
        match message {
            Message::Request(request) => {
                if connection
                    .handle_shutdown(&request)
                    .map_err(|e| e.to_string())?
                {
                    return Ok(());
                }
                // An answer reads the document as it is now.
                let uri = request.params["textDocument"]["uri"]
                    .as_str()
                    .unwrap_or_default();
                if server.dirty.remove(uri) {
                    server.check(uri)?;
                }
                let response = server.request(&request);
                server.send(response.into())?;
            }
            Message::Notification(n) => server.notification(&n)?,
            Message::Response(_) => {}
        }
    }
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
                self.documents.insert(
                    uri.clone(),
                    Document {
                        text: text.to_string(),
                        ..Document::default()
                    },
                );
                self.dirty.remove(&uri);
                self.check(&uri)
            }
            "textDocument/didChange" => {
                let encoding = self.encoding;
                let Some(doc) = self.documents.get_mut(&uri) else {
                    return Ok(());
                };
                for change in n.params["contentChanges"].as_array().into_iter().flatten() {
                    let Some(text) = change["text"].as_str() else {
                        continue;
                    };
                    match change.get("range") {
                        Some(range) => {
                            let lines = Lines::new(&doc.text, encoding);
                            let start = lines.offset(&range["start"]);
                            let end = lines.offset(&range["end"]).max(start);
                            doc.text.replace_range(start..end, text);
                        }
                        None => doc.text = text.to_string(),
                    }
                }
                self.dirty.insert(uri);
                Ok(())
            }
            "textDocument/didSave" => {
                self.dirty.remove(&uri);
                self.check(&uri)
            }
            "textDocument/didClose" => {
                self.documents.remove(&uri);
                self.dirty.remove(&uri);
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

    fn check_dirty(&mut self) -> Result<(), String> {
        for uri in std::mem::take(&mut self.dirty) {
            self.check(&uri)?;
        }
        Ok(())
    }

    /// Checks the document at `uri` as `wmm check` would, with its robot and scene from disk,
    /// and publishes every file's diagnostics (and none where there were some before).
    fn check(&mut self, uri: &str) -> Result<(), String> {
        let Some(text) = self.documents.get(uri).map(|d| d.text.clone()) else {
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
        if let Some(doc) = self.documents.get_mut(uri) {
            doc.diagnostics = loaded
                .reports
                .into_iter()
                .next()
                .map(|r| r.diagnostics)
                .unwrap_or_default();
            doc.robot = loaded.robot;
            doc.scene = loaded.scene;
        }
        Ok(())
    }

    fn request(&self, r: &Request) -> Response {
        let uri = r.params["textDocument"]["uri"].as_str().unwrap_or_default();
        let Some(doc) = self.documents.get(uri) else {
            return match r.method.as_str() {
                m if m.starts_with("textDocument/") => Response::new_err(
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
        let text = &doc.text;
        let lines = Lines::new(text, self.encoding);
        let at = || lines.offset(&r.params["position"]);
        let location =
            |span: wmm_lang::Span| json!({"uri": uri, "range": lines.range(span.start, span.end)});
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
                let ix = Index::of(text);
                match ix.at(at()) {
                    None => Value::Null,
                    Some(o) if o.role.renamable() => {
                        ix.definition(o).map_or(Value::Null, |d| location(d.span))
                    }
                    Some(o) => self.outside_definition(uri, &ix, o),
                }
            }
            "textDocument/references" => {
                let ix = Index::of(text);
                let declaration = r.params["context"]["includeDeclaration"]
                    .as_bool()
                    .unwrap_or(true);
                match ix.at(at()) {
                    None => Value::Null,
                    Some(o) => Value::Array(
                        ix.references(o)
                            .iter()
                            .filter(|x| declaration || !x.definition)
                            .map(|x| location(x.span))
                            .collect(),
                    ),
                }
            }
            "textDocument/hover" => {
                match ide::hover(text, at(), doc.robot.as_ref(), doc.scene.as_ref()) {
                    Some((span, markdown)) => json!({
                        "contents": {"kind": "markdown", "value": markdown},
                        "range": lines.range(span.start, span.end),
                    }),
                    None => Value::Null,
                }
            }
            "textDocument/completion" => Value::Array(
                ide::complete(text, at(), doc.robot.as_ref(), doc.scene.as_ref())
                    .into_iter()
                    .map(|c| {
                        json!({
                            "label": c.label,
                            "kind": completion_kind(c.kind),
                            "detail": c.detail,
                        })
                    })
                    .collect(),
            ),
            "textDocument/prepareRename" => {
                let ix = Index::of(text);
                match ix.at(at()) {
                    Some(o) if o.role.renamable() => json!({
                        "range": lines.range(o.span.start, o.span.end),
                        "placeholder": o.name,
                    }),
                    _ => Value::Null,
                }
            }
            "textDocument/rename" => {
                let name = r.params["newName"].as_str().unwrap_or_default();
                match ide::rename(text, at(), name) {
                    Ok(spans) => json!({"changes": {uri: spans
                        .iter()
                        .map(|s| json!({"range": lines.range(s.start, s.end), "newText": name}))
                        .collect::<Vec<_>>()}}),
                    Err(e) => {
                        return Response::new_err(
                            r.id.clone(),
                            lsp_server::ErrorCode::RequestFailed as i32,
                            e.0,
                        );
                    }
                }
            }
            "textDocument/codeAction" => {
                let start = lines.offset(&r.params["range"]["start"]);
                let end = lines.offset(&r.params["range"]["end"]).max(start);
                Value::Array(
                    doc.diagnostics
                        .iter()
                        .filter_map(|d| {
                            let fix = d.fix.as_ref()?;
                            let span = d.labels.first()?.span;
                            if span.end < start || span.start > end {
                                return None;
                            }
                            let edits: Vec<Value> = fix
                                .resolve(text)?
                                .iter()
                                .map(|(s, t)| json!({"range": lines.range(s.start, s.end), "newText": t}))
                                .collect();
                            Some(json!({
                                "title": fix.title,
                                "kind": "quickfix",
                                "isPreferred": true,
                                "diagnostics": [lsp_diagnostic(d, uri, &lines)],
                                "edit": {"changes": {uri: edits}},
                            }))
                        })
                        .collect(),
                )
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

    /// Where a name defined outside the mission is: the robot or scene file a path names, a
    /// joint in the robot's file (its URDF for a URDF arm), a surface in the scene's.
    fn outside_definition(&self, uri: &str, ix: &Index, o: &ide::Occurrence) -> Value {
        let dir = path_of(uri)
            .parent()
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
        let robot = ix.robot.as_ref().map(|p| dir.join(p));
        let scene = ix.scene.as_ref().map(|p| dir.join(p));
        let at_name = |path: &Path, name: &str| -> Option<Value> {
            let text = load::read_referenced(path).ok()?;
            let quoted = format!("\"{name}\"");
            let k = text.find(&quoted)? + 1;
            let lines = Lines::new(&text, self.encoding);
            Some(json!({
                "uri": uri_of(&path.display().to_string()),
                "range": lines.range(k, k + name.len()),
            }))
        };
        match o.role {
            Role::File => {
                let path = dir.join(&o.name);
                if !path.exists() {
                    return Value::Null;
                }
                json!({"uri": uri_of(&path.display().to_string()),
                       "range": {"start": {"line": 0, "character": 0}, "end": {"line": 0, "character": 0}}})
            }
            Role::Argument => robot
                .and_then(|robot| {
                    at_name(&robot, &o.name).or_else(|| {
                        // A URDF arm: the joint is in the URDF the robot file names.
                        let text = load::read_referenced(&robot).ok()?;
                        let urdf = text.split('"').find(|p| p.ends_with(".urdf"))?;
                        at_name(&robot.parent()?.join(urdf), &o.name)
                    })
                })
                .unwrap_or(Value::Null),
            Role::Surface => scene
                .and_then(|scene| at_name(&scene, &o.name))
                .unwrap_or(Value::Null),
            _ => Value::Null,
        }
    }
}

fn completion_kind(kind: CompletionKind) -> u32 {
    match kind {
        CompletionKind::Keyword => 14,
        CompletionKind::State => 7,
        CompletionKind::Constraint => 22,
        CompletionKind::Param => 6,
        CompletionKind::Unit => 11,
        CompletionKind::Sensor => 10,
        CompletionKind::Potential => 3,
        CompletionKind::Joint | CompletionKind::Surface => 5,
        CompletionKind::Signal => 23,
        CompletionKind::Choice => 20,
    }
}
