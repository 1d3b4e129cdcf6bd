//! `wmm lsp` spoken to as an editor does: the real server process, JSON-RPC messages with
//! their `Content-Length` headers over its standard input and output.

#[path = "common/lsp_client.rs"]
mod lsp_client;

use std::{
    io::Write as _,
    process::{Command, Stdio},
};

use lsp_client::{Client, file_uri, root};
use serde_json::{Value, json};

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

/// The offset of a 0-based line and column (ASCII text: columns are bytes).
fn offset(text: &str, line: u64, column: u64) -> usize {
    text.split_inclusive('\n')
        .take(line as usize)
        .map(str::len)
        .sum::<usize>()
        + column as usize
}

fn position_of(text: &str, needle: &str, nth: usize, plus: usize) -> Value {
    let at = text.match_indices(needle).nth(nth).expect("in the text").0 + plus;
    let line = text[..at].matches('\n').count();
    let column = at - text[..at].rfind('\n').map_or(0, |k| k + 1);
    json!({"line": line, "character": column})
}

/// `text` with an LSP workspace edit's changes of `uri` applied.
fn apply(text: &str, edit: &Value, uri: &str) -> String {
    let mut edits: Vec<(usize, usize, String)> = edit["changes"][uri]
        .as_array()
        .expect("edits of the document")
        .iter()
        .map(|e| {
            let p = |k: &str| {
                offset(
                    text,
                    e["range"][k]["line"].as_u64().expect("a line"),
                    e["range"][k]["character"].as_u64().expect("a column"),
                )
            };
            (
                p("start"),
                p("end"),
                e["newText"].as_str().expect("text").to_string(),
            )
        })
        .collect();
    edits.sort_by_key(|e| std::cmp::Reverse(e.0));
    let mut out = text.to_string();
    for (start, end, new) in edits {
        out.replace_range(start..end, &new);
    }
    out
}

fn labels(items: &Value) -> Vec<&str> {
    items
        .as_array()
        .expect("items")
        .iter()
        .map(|i| i["label"].as_str().expect("a label"))
        .collect()
}

#[test]
fn hover_completion_references_rename_and_quick_fixes_over_stdio() {
    let dir = std::env::temp_dir().join(format!("wmm-lsp-ide-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let dir = dir.canonicalize().expect("canonical");
    let examples = root().join("examples").canonicalize().expect("examples");
    let mission = dir.join("m.wmm");
    let uri = file_uri(&mission);
    let text = format!(
        "mission \"m\" {{
    robot \"{e}/robots/unicycle_2r.ron\"
    scene \"{e}/scenes/board.ron\"
    period 10 ms
    param speed = 0.2 m/s
    constraint avoid = obstacle_distance(platform) {{
        activate when distance < 0.6 m
        release when distance > 0.4 m
    }}
    constraint limits = joint_limits(shoulder)
    task reach {{
        move to (1.5 m, 0.5 m) trapezoid(vmax speed, amax 0.2 m/s2)
        use avoid within 0.2 m of board
        use limits
        on done -> finish
        on elapsed > 30 s -> abort
    }}
    final finish
    final abort failure
}}
",
        e = examples.display()
    );
    let (mut c, init) = Client::start(json!({}));
    let caps = &init["capabilities"];
    assert_eq!(caps["textDocumentSync"]["change"], 2, "incremental");
    for p in ["hoverProvider", "referencesProvider", "definitionProvider"] {
        assert_eq!(caps[p], true, "{p}");
    }
    assert_eq!(caps["renameProvider"]["prepareProvider"], true);
    c.notify(
        "textDocument/didOpen",
        json!({"textDocument": {"uri": uri, "languageId": "wmm", "version": 1, "text": text}}),
    );
    let d = c.diagnostics(&uri);
    let codes: Vec<&str> = d
        .iter()
        .map(|d| d["code"].as_str().expect("a code"))
        .collect();
    assert_eq!(codes, ["wmm::check::release_wrong_side"], "{d:?}");
    let doc = json!({"uri": uri});

    // The quick fix swaps the two values; sent back as incremental changes (the later edit
    // first, so that each range holds), the diagnostic goes.
    let actions = c.request(
        "textDocument/codeAction",
        json!({"textDocument": doc, "range": d[0]["range"], "context": {"diagnostics": d}}),
    );
    let action = &actions[0];
    assert_eq!(action["kind"], "quickfix");
    assert_eq!(action["title"], "swap the activation and release values");
    let fixed = apply(&text, &action["edit"], &uri);
    assert!(fixed.contains("distance < 0.4 m") && fixed.contains("distance > 0.6 m"));
    let mut changes: Vec<Value> = action["edit"]["changes"][uri.as_str()]
        .as_array()
        .expect("edits")
        .iter()
        .map(|e| json!({"range": e["range"], "text": e["newText"]}))
        .collect();
    changes.sort_by_key(|c| std::cmp::Reverse(c["range"]["start"]["character"].as_u64()));
    c.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": uri, "version": 2}, "contentChanges": changes}),
    );
    assert_eq!(c.diagnostics(&uri), Vec::<Value>::new());
    let text = fixed;

    // Hover: a parameter's value, a joint's limits from the robot, a keyword's documentation,
    // a quantity in SI.
    let hover = |c: &mut Client, needle: &str, nth: usize, plus: usize| {
        let h = c.request(
            "textDocument/hover",
            json!({"textDocument": doc, "position": position_of(&text, needle, nth, plus)}),
        );
        assert_eq!(h["contents"]["kind"], "markdown");
        h["contents"]["value"]
            .as_str()
            .expect("markdown")
            .to_string()
    };
    let h = hover(&mut c, "speed", 1, 2);
    assert!(h.contains("`0.2 m/s` = 0.2 m/s (a velocity)"), "{h}");
    let h = hover(&mut c, "shoulder", 0, 1);
    assert!(
        h.contains("joint `shoulder` of the robot `unicycle_2r`: position in ["),
        "{h}"
    );
    let h = hover(&mut c, "trapezoid", 0, 1);
    assert!(h.contains("trapezoid     = \"trapezoid\""), "{h}");
    let h = hover(&mut c, "0.2 m/s2", 0, 1);
    assert!(h.contains("= 0.2 m/s2 (an acceleration)"), "{h}");
    let h = hover(&mut c, "of board", 0, 4);
    assert!(h.contains("surface `board` of the scene"), "{h}");
    let h = hover(&mut c, "board.ron", 0, 1);
    assert!(h.contains("surfaces `board`"), "{h}");

    // Completion: the states after `->`, the robot's joints in `joint_limits(`.
    let complete = |c: &mut Client, position: Value| {
        c.request(
            "textDocument/completion",
            json!({"textDocument": doc, "position": position}),
        )
    };
    let states = complete(&mut c, position_of(&text, "-> finish", 0, 3));
    assert_eq!(labels(&states), ["reach", "finish", "abort"]);
    let joints = complete(&mut c, position_of(&text, "shoulder", 0, 0));
    assert_eq!(labels(&joints), ["shoulder", "elbow"]);

    // References of a constraint, with and without its definition.
    let refs = |c: &mut Client, declaration: bool| {
        c.request(
            "textDocument/references",
            json!({"textDocument": doc, "position": position_of(&text, "avoid", 0, 1),
                   "context": {"includeDeclaration": declaration}}),
        )
        .as_array()
        .expect("locations")
        .len()
    };
    assert_eq!((refs(&mut c, true), refs(&mut c, false)), (2, 1));

    // Rename: the parameter everywhere; a clash refused with the reason.
    let at_speed = position_of(&text, "speed", 0, 0);
    let prepared = c.request(
        "textDocument/prepareRename",
        json!({"textDocument": doc, "position": at_speed}),
    );
    assert_eq!(prepared["placeholder"], "speed");
    let edit = c.request(
        "textDocument/rename",
        json!({"textDocument": doc, "position": at_speed, "newName": "pace"}),
    );
    let renamed = apply(&text, &edit, &uri);
    assert_eq!(
        (
            renamed.matches("pace").count(),
            renamed.matches("speed").count()
        ),
        (2, 0)
    );
    let clash = c.respond(
        "textDocument/rename",
        json!({"textDocument": doc, "position": position_of(&text, "abort", 0, 0), "newName": "finish"}),
    );
    assert!(
        clash["error"]["message"]
            .as_str()
            .expect("an error")
            .contains("already defines `finish`"),
        "{clash}"
    );

    // Definition: the robot file from its path, the joint in the robot file.
    let robot_file = examples.join("robots/unicycle_2r.ron");
    let def = c.request(
        "textDocument/definition",
        json!({"textDocument": doc, "position": position_of(&text, "unicycle_2r", 0, 0)}),
    );
    assert_eq!(def["uri"], file_uri(&robot_file));
    let def = c.request(
        "textDocument/definition",
        json!({"textDocument": doc, "position": position_of(&text, "shoulder", 0, 2)}),
    );
    assert_eq!(def["uri"], file_uri(&robot_file));
    let robot_text = std::fs::read_to_string(&robot_file).expect("the robot");
    assert_eq!(
        def["range"]["start"],
        position_of(&robot_text, "\"shoulder\"", 0, 1)
    );
    c.stop();
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn changes_in_quick_succession_are_checked_once_after_the_last() {
    // The debounce is the client's choice (initializationOptions): 500 ms here.
    let (mut c, _) = Client::start_with(json!({}), json!({"debounce_ms": 500}));
    let uri = "untitled:quick";
    let good = "mission \"q\" { task a { on done -> z } final z }\n";
    c.notify(
        "textDocument/didOpen",
        json!({"textDocument": {"uri": uri, "languageId": "wmm", "version": 1, "text": good}}),
    );
    let first = c.diagnostics(uri);
    assert!(
        first
            .iter()
            .all(|d| d["code"] != "wmm::check::unknown_task")
    );
    // Two bad versions then the good one again, back to back: the next diagnostics published
    // are the last version's (the bad ones were never checked).
    for (v, t) in [
        (2, good.replace("-> z", "-> y")),
        (3, good.replace("-> z", "-> x")),
        (4, good.to_string()),
    ] {
        c.notify(
            "textDocument/didChange",
            json!({"textDocument": {"uri": uri, "version": v}, "contentChanges": [{"text": t}]}),
        );
    }
    assert_eq!(c.diagnostics(uri), first);
    c.stop();
}
