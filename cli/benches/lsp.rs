//! `wmm lsp`'s re-check latency: a 2 000-line mission open in the real server process, one
//! character changed (an incremental change, as an editor sends a keystroke), timed until the
//! diagnostics of the new text are published: the debounce (the default, 20 ms) plus the
//! check against the robot, as a user waits for it.

#[path = "../../lang/benches/common/mod.rs"]
mod common;
#[path = "../tests/common/lsp_client.rs"]
mod lsp_client;

use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use serde_json::json;

fn bench(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("wmm-bench-lsp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    let dir = dir.canonicalize().expect("canonical");
    std::fs::copy(
        lsp_client::root().join("examples/robots/unicycle_2r.ron"),
        dir.join("robot.ron"),
    )
    .expect("the robot copied");
    let text = common::mission(2000);
    assert!(
        text.lines().count() >= 1990,
        "{} lines",
        text.lines().count()
    );
    let uri = lsp_client::file_uri(&dir.join("m.wmm"));
    let (mut client, _) = lsp_client::Client::start(json!({}));
    client.notify(
        "textDocument/didOpen",
        json!({"textDocument": {"uri": uri, "languageId": "wmm", "version": 1, "text": text}}),
    );
    assert_eq!(client.diagnostics(&uri), Vec::<serde_json::Value>::new());
    // The digit of the last task's first coordinate, typed over and over: a valid mission each
    // time, so that each check goes all the way.
    let line = text
        .lines()
        .position(|l| l.contains("move to"))
        .expect("a motion") as u64;
    let column = text
        .lines()
        .nth(line as usize)
        .and_then(|l| l.find("to (").map(|k| k as u64 + 4))
        .expect("a coordinate");
    let mut version = 1;
    let mut group = c.benchmark_group("lsp");
    group.sample_size(30);
    group.bench_function("recheck_2000_lines_after_one_character", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                version += 1;
                let digit = if version % 2 == 0 { "1" } else { "0" };
                let start = Instant::now();
                client.notify(
                    "textDocument/didChange",
                    json!({"textDocument": {"uri": uri, "version": version},
                           "contentChanges": [{"text": digit, "range": {
                               "start": {"line": line, "character": column},
                               "end": {"line": line, "character": column + 1}}}]}),
                );
                let d = client.diagnostics(&uri);
                total += start.elapsed();
                assert!(d.is_empty(), "{d:?}");
            }
            total
        })
    });
    group.finish();
    client.stop();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench);
criterion_main!(benches);
