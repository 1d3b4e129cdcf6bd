//! ARCHITECTURE.md's invariants, checked on the sources: what `lang` exposes, that the runtime
//! never sees the syntax tree, that no two files of a crate depend on each other (directly or
//! around a cycle), and that the runtime's layers only look down.

use std::path::{Path, PathBuf};

use wmm_tests::{modgraph::ModGraph, root};

fn crate_src(name: &str) -> PathBuf {
    root().join(name).join("src")
}

/// Every `.rs` file below `dir`, with its text.
fn rust_files(dir: &Path) -> Vec<(PathBuf, String)> {
    wmm_tests::rust_files(dir)
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).expect("readable source");
            (p, text)
        })
        .collect()
}

#[test]
fn the_runtime_never_names_the_syntax_tree() {
    let mut found = Vec::new();
    for (path, text) in rust_files(&crate_src("runtime")) {
        let code = wmm_tests::modgraph::code_only(&text);
        for (k, line) in code.lines().enumerate() {
            let squeezed: String = line.split_whitespace().collect();
            if squeezed.contains("wmm_lang::ast")
                || squeezed.contains("wmm_lang::{ast")
                || squeezed.contains("wmm_lang::parse")
            {
                found.push(format!("{}:{}: {}", path.display(), k + 1, line.trim()));
            }
        }
    }
    assert!(
        found.is_empty(),
        "the runtime consumes the IR, never the AST:\n{}",
        found.join("\n")
    );
}

#[test]
fn lang_exposes_a_compiled_mission_not_its_syntax_tree() {
    let lib = std::fs::read_to_string(crate_src("lang").join("lib.rs")).expect("lib.rs");
    let code = wmm_tests::modgraph::code_only(&lib);
    let public: Vec<&str> = code
        .lines()
        .filter_map(|l| l.trim().strip_prefix("pub mod "))
        .map(|m| m.trim_end_matches(';'))
        .collect();
    // `ide` answers an editor (names and their spans, hover, completion, rename) in its own
    // types: no syntax tree crosses it either.
    assert_eq!(public, ["diag", "facts", "fmt", "ide", "ir", "span"]);
    // The compiled mission's public fields: diagnostics, references, the IR.
    let start = code.find("pub struct Compiled").expect("Compiled");
    let body = &code[start..start + code[start..].find('}').expect("closed")];
    let fields: Vec<&str> = body
        .lines()
        .skip(1)
        .filter_map(|l| l.trim().strip_prefix("pub "))
        .filter_map(|l| l.split(':').next())
        .collect();
    assert_eq!(fields, ["diagnostics", "references", "mission"]);
}

#[track_caller]
fn assert_no_cycles(krate: &str) {
    let g = ModGraph::read(&crate_src(krate));
    assert!(g.files.len() > 5, "{krate}: read {} files", g.files.len());
    let cycles: Vec<String> = g.cycles().iter().map(|c| g.describe(c)).collect();
    assert!(
        cycles.is_empty(),
        "{krate}: files that depend on each other:\n{}",
        cycles.join("\n")
    );
}

#[test]
fn no_cycles_between_the_files_of_lang() {
    assert_no_cycles("lang");
}

#[test]
fn no_cycles_between_the_files_of_the_runtime() {
    assert_no_cycles("runtime");
}

#[test]
fn no_cycles_between_the_files_of_the_cli() {
    assert_no_cycles("cli");
}

/// The runtime's layers, lowest first: a file may depend on its own layer's files and on
/// lower layers', never on a higher layer's.
const LAYERS: &[&[&str]] = &[
    &["linalg.rs"],
    &["model"],
    &["dynamics"],
    &["files"],
    &["trace"],
    &["control"],
    &["mission"],
    &["backend"],
    &["run"],
    &["lib.rs"],
];

fn layer(file: &Path) -> usize {
    let top = file
        .iter()
        .next()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    LAYERS
        .iter()
        .position(|l| l.contains(&top.as_str()))
        .unwrap_or_else(|| {
            panic!(
                "{} is in no layer: add its folder to LAYERS",
                file.display()
            )
        })
}

#[test]
fn the_runtime_layers_only_look_down() {
    let g = ModGraph::read(&crate_src("runtime"));
    let mut up = Vec::new();
    for file in g.files.values() {
        for (dep, via) in g.deps(file) {
            if layer(dep) > layer(file) {
                up.push(format!("{} → {} (`{via}`)", file.display(), dep.display()));
            }
        }
    }
    assert!(
        up.is_empty(),
        "files that depend on a higher layer:\n{}",
        up.join("\n")
    );
}

/// The checks above find what they are meant to: a cycle and an upward dependency made on
/// purpose in a copy of a small crate.
#[test]
fn the_graph_finds_a_cycle_and_follows_reexports() {
    let dir = std::env::temp_dir().join(format!("wmm-modgraph-{}", std::process::id()));
    let write = |rel: &str, text: &str| {
        let p = dir.join(rel);
        std::fs::create_dir_all(p.parent().expect("a folder")).expect("folder");
        std::fs::write(p, text).expect("written");
    };
    write("lib.rs", "pub mod a;\npub mod b;\npub use a::Thing;\n");
    write("a/mod.rs", "pub mod inner;\npub use inner::Thing;\n");
    write(
        "a/inner.rs",
        "pub struct Thing;\nfn f() { crate::b::g(); }\n",
    );
    write(
        "b.rs",
        "use crate::a::Thing;\npub fn g() {}\n#[cfg(test)]\nmod tests { use crate::c; }\n",
    );
    let g = ModGraph::read(&dir);
    let cycles = g.cycles();
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(cycles.len(), 1, "{cycles:?}");
    let described = g.describe(&cycles[0]);
    // b names `crate::a::Thing`, which a/mod.rs re-exports from a/inner.rs.
    assert!(
        described.contains("a/inner.rs") && described.contains("b.rs"),
        "{described}"
    );
    assert!(!described.contains("a/mod.rs"), "{described}");
}
