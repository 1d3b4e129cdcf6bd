//! `wmm lsp` spoken to as an editor does: the real server process, JSON-RPC messages with
//! their `Content-Length` headers over its standard input and output.

use std::{
    io::{BufRead as _, BufReader, Read as _, Write as _},
    path::{Path, PathBuf},
    process::{Child, ChildStdin, ChildStdout, Command, Stdio},
};

use serde_json::{Value, json};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

struct Client {
    child: Child,
    input: ChildStdin,
    output: BufReader<ChildStdout>,
    next_id: u64,
}

impl Client {
    fn start(capabilities: Value) -> (Client, Value) {
        let mut child = Command::new(env!("CARGO_BIN_EXE_wmm"))
            .arg("lsp")
            .current_dir(root())
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .expect("wmm lsp starts");
        let input = child.stdin.take().expect("stdin");
        let output = BufReader::new(child.stdout.take().expect("stdout"));
        let mut c = Client {
            child,
            input,
            output,
            next_id: 0,
        };
        let init = c.request(
            "initialize",
            json!({"processId": null, "rootUri": null, "capabilities": capabilities}),
        );
        c.notify("initialized", json!({}));
        (c, init)
    }

    fn send(&mut self, message: &Value) {
        let body = message.to_string();
        write!(self.input, "Content-Length: {}\r\n\r\n{body}", body.len()).expect("written");
        self.input.flush().expect("flushed");
    }

    fn receive(&mut self) -> Value {
        let mut length = None;
        loop {
            let mut line = String::new();
            assert!(
                self.output.read_line(&mut line).expect("a header") > 0,
                "EOF"
            );
            if line == "\r\n" {
                break;
            }
            if let Some(n) = line.strip_prefix("Content-Length: ") {
                length = Some(n.trim().parse::<usize>().expect("a length"));
            }
        }
        let mut body = vec![0; length.expect("Content-Length")];
        self.output.read_exact(&mut body).expect("the body");
        serde_json::from_slice(&body).expect("JSON")
    }

    fn notify(&mut self, method: &str, params: Value) {
        self.send(&json!({"jsonrpc": "2.0", "method": method, "params": params}));
    }

    /// Sends a request and returns its result (notifications before it are skipped).
    fn request(&mut self, method: &str, params: Value) -> Value {
        self.next_id += 1;
        let id = self.next_id;
        self.send(&json!({"jsonrpc": "2.0", "id": id, "method": method, "params": params}));
        loop {
            let m = self.receive();
            if m["id"] == id {
                assert!(m.get("error").is_none(), "{m}");
                return m["result"].clone();
            }
        }
    }

    /// The next diagnostics published for `uri`.
    fn diagnostics(&mut self, uri: &str) -> Vec<Value> {
        loop {
            let m = self.receive();
            if m["method"] == "textDocument/publishDiagnostics" && m["params"]["uri"] == uri {
                return m["params"]["diagnostics"]
                    .as_array()
                    .expect("an array")
                    .clone();
            }
        }
    }

    fn stop(mut self) {
        assert_eq!(self.request("shutdown", Value::Null), Value::Null);
        self.notify("exit", Value::Null);
        let status = self.child.wait().expect("it exits");
        assert!(status.success(), "{status}");
    }
}

fn file_uri(path: &Path) -> String {
    format!("file://{}", path.display())
}

#[test]
fn the_server_checks_formats_outlines_and_finds_definitions_over_stdio() {
    let dir = std::env::temp_dir().join(format!("wmm-lsp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let dir = dir.canonicalize().expect("canonical");
    let robots = root()
        .join("examples/robots")
        .canonicalize()
        .expect("robots");
    let mission = dir.join("m.wmm");
    let uri = file_uri(&mission);
    let text = format!(
        "mission \"m\" {{\n    robot \"{}/unicycle_2r.ron\"\n    period 10 ms\n    task reach {{\n        \
         move to (1.5 m, 0.5 m) trapezoid(vmax 0.3 m/s, amax 0.2 m/s2)\n        on done -> finsh\n        \
         on elapsed > 30 s -> finish\n    }}\n    \
         final finish\n}}\n",
        robots.display()
    );
    let (mut c, init) = Client::start(json!({}));
    let caps = &init["capabilities"];
    assert_eq!(caps["positionEncoding"], "utf-16");
    assert_eq!(caps["documentFormattingProvider"], true);
    c.notify(
        "textDocument/didOpen",
        json!({"textDocument": {"uri": uri, "languageId": "wmm", "version": 1, "text": text}}),
    );
    // The unknown target, where `wmm check` puts it (line 6, column 20: 0-based 5, 19).
    let d = c.diagnostics(&uri);
    let unknown = d
        .iter()
        .find(|d| d["code"] == "wmm::check::unknown_task")
        .expect("the unknown target");
    assert_eq!(
        unknown["range"],
        json!({"start": {"line": 5, "character": 19}, "end": {"line": 5, "character": 24}})
    );
    assert_eq!(unknown["severity"], 1);
    assert!(
        unknown["message"]
            .as_str()
            .expect("text")
            .contains("help: did you mean `finish`?")
    );
    // Fixed in the editor: no diagnostic left.
    let fixed = text.replace("finsh", "finish");
    c.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": uri, "version": 2}, "contentChanges": [{"text": fixed}]}),
    );
    assert_eq!(c.diagnostics(&uri), Vec::<Value>::new());
    // Go to definition from the transition's target to the final state's name.
    let def = c.request(
        "textDocument/definition",
        json!({"textDocument": {"uri": uri}, "position": {"line": 5, "character": 21}}),
    );
    assert_eq!(def["uri"], uri);
    assert_eq!(
        def["range"],
        json!({"start": {"line": 8, "character": 10}, "end": {"line": 8, "character": 16}})
    );
    // The outline.
    let symbols = c.request(
        "textDocument/documentSymbol",
        json!({"textDocument": {"uri": uri}}),
    );
    let names: Vec<(&str, u64)> = symbols
        .as_array()
        .expect("symbols")
        .iter()
        .map(|s| {
            (
                s["name"].as_str().expect("a name"),
                s["kind"].as_u64().expect("a kind"),
            )
        })
        .collect();
    assert_eq!(names, [("reach", 12), ("finish", 24)]);
    // Formatting gives `wmm fmt`'s text.
    let edits = c.request(
        "textDocument/formatting",
        json!({"textDocument": {"uri": uri}, "options": {"tabSize": 4, "insertSpaces": true}}),
    );
    let want = wmm_fmt(&fixed);
    match edits.as_array().map(Vec::as_slice) {
        Some([]) => assert_eq!(want, fixed),
        Some([edit]) => assert_eq!(edit["newText"], want.as_str()),
        other => panic!("{other:?}"),
    }
    // A robot file with a mistake: its diagnostics on its own URI, cleared when the mission
    // no longer names it.
    let bad_robot = dir.join("bad.ron");
    std::fs::write(&bad_robot, "Robot(name: \"x\", wheels: oops)").expect("write");
    let on_bad = fixed.replace(&format!("{}/unicycle_2r.ron", robots.display()), "bad.ron");
    c.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": uri, "version": 3}, "contentChanges": [{"text": on_bad}]}),
    );
    let robot_uri = file_uri(&bad_robot);
    assert!(!c.diagnostics(&robot_uri).is_empty());
    c.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": uri, "version": 4}, "contentChanges": [{"text": fixed}]}),
    );
    assert_eq!(c.diagnostics(&uri), Vec::<Value>::new());
    assert_eq!(c.diagnostics(&robot_uri), Vec::<Value>::new());
    c.stop();
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn positions_are_in_utf8_when_the_client_offers_it() {
    let (mut c, init) =
        Client::start(json!({"general": {"positionEncodings": ["utf-8", "utf-16"]}}));
    assert_eq!(init["capabilities"]["positionEncoding"], "utf-8");
    let uri = "untitled:Untitled-1";
    // `é` is two bytes, one UTF-16 unit: the target after it starts at byte 35 of its line.
    c.notify(
        "textDocument/didOpen",
        json!({"textDocument": {"uri": uri, "languageId": "wmm", "version": 1,
               "text": "mission \"é\" { task a { on done -> nowhere } final z }\n"}}),
    );
    let d = c.diagnostics(uri);
    let unknown = d
        .iter()
        .find(|d| d["code"] == "wmm::check::unknown_task")
        .expect("the unknown target");
    assert_eq!(
        unknown["range"]["start"],
        json!({"line": 0, "character": 35})
    );
    assert_eq!(unknown["range"]["end"], json!({"line": 0, "character": 42}));
    c.stop();
}

fn wmm_fmt(text: &str) -> String {
    let mut child = Command::new(env!("CARGO_BIN_EXE_wmm"))
        .args(["fmt", "-"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("wmm fmt runs");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(text.as_bytes())
        .expect("written");
    let out = child.wait_with_output().expect("done");
    String::from_utf8(out.stdout).expect("UTF-8")
}
