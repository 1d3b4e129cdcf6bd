//! The module graph of a crate, read from its sources: which file names which, through `use`
//! declarations and paths written in the code (`crate::…`, `super::…`, a child module's name).
//! ARCHITECTURE.md's invariants are checked on it (`tests/tests/architecture.rs`).
//!
//! A reading of the text, not of the compiler's resolution: comments, string literals and
//! `#[cfg(test)]` modules are left out; a `pub use` is a re-export, followed to the file that
//! defines the item rather than counted as a dependency of the file that re-exports it.

use std::{
    collections::{BTreeMap, BTreeSet},
    path::{Path, PathBuf},
};

/// A crate's files by module path (`[]` is the crate root) and what each depends on.
#[derive(Debug, Clone, Default)]
pub struct ModGraph {
    /// Module path → file (relative to the crate's `src/`).
    pub files: BTreeMap<Vec<String>, PathBuf>,
    /// File → the files it depends on, each with one path that names it.
    pub edges: BTreeMap<PathBuf, BTreeMap<PathBuf, String>>,
    /// Module path → re-exported name → the full path it stands for.
    reexports: BTreeMap<Vec<String>, BTreeMap<String, Vec<String>>>,
}

/// One path a file names, absolute from the crate root where it is local.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Named {
    path: Vec<String>,
    /// From a `pub use` (a re-export).
    reexport: bool,
}

/// The sources of the crate at `src` (its `src/` folder), with the code kept and the rest
/// blanked: comments, string and char literals, and `#[cfg(test)]` modules.
fn sources(src: &Path) -> BTreeMap<Vec<String>, (PathBuf, String)> {
    let mut out = BTreeMap::new();
    let mut stack = vec![src.to_path_buf()];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                let rel = p.strip_prefix(src).expect("below src").to_path_buf();
                let text = std::fs::read_to_string(&p).expect("source readable");
                out.insert(module_path(&rel), (rel, code_only(&text)));
            }
        }
    }
    out
}

/// `lib.rs`/`main.rs` → `[]`, `a/mod.rs` → `[a]`, `a/b.rs` → `[a, b]`.
fn module_path(rel: &Path) -> Vec<String> {
    let mut parts: Vec<String> = rel
        .iter()
        .map(|s| s.to_string_lossy().trim_end_matches(".rs").to_string())
        .collect();
    if matches!(
        parts.last().map(String::as_str),
        Some("mod" | "lib" | "main")
    ) {
        parts.pop();
    }
    parts
}

/// The text with comments, literals and test modules replaced by spaces (lines kept).
pub fn code_only(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut k = 0;
    let blank = |s: &[u8], out: &mut String| {
        for &c in s {
            out.push(if c == b'\n' { '\n' } else { ' ' });
        }
    };
    while k < b.len() {
        let rest = &b[k..];
        if rest.starts_with(b"//") {
            let end = rest.iter().position(|&c| c == b'\n').unwrap_or(rest.len());
            blank(&rest[..end], &mut out);
            k += end;
        } else if rest.starts_with(b"/*") {
            let end = text[k + 2..].find("*/").map_or(rest.len(), |e| e + 4);
            blank(&rest[..end], &mut out);
            k += end;
        } else if rest.starts_with(b"r#\"") || rest.starts_with(b"r\"") {
            let hashes = rest[1..].iter().take_while(|&&c| c == b'#').count();
            let close = format!("\"{}", "#".repeat(hashes));
            let start = 2 + hashes;
            let end = text[k + start..]
                .find(&close)
                .map_or(rest.len(), |e| start + e + close.len());
            blank(&rest[..end], &mut out);
            k += end;
        } else if rest[0] == b'"' {
            let mut e = 1;
            while e < rest.len() && rest[e] != b'"' {
                e += if rest[e] == b'\\' { 2 } else { 1 };
            }
            let end = (e + 1).min(rest.len());
            blank(&rest[..end], &mut out);
            k += end;
        } else if rest[0] == b'\''
            && (rest.get(2) == Some(&b'\'') || rest.get(1) == Some(&b'\\'))
            && !(k > 0 && (b[k - 1].is_ascii_alphanumeric() || b[k - 1] == b'&'))
        {
            // A char literal ('x', '\n', '\''), not a lifetime.
            let end = rest[1..]
                .iter()
                .enumerate()
                .skip(1)
                .find(|&(i, &c)| c == b'\'' && rest[i] != b'\\')
                .map_or(rest.len(), |(i, _)| i + 2);
            blank(&rest[..end], &mut out);
            k += end;
        } else if rest.starts_with(b"#[cfg(test)]") {
            // A test module: to the end of its braces.
            let open = rest.iter().position(|&c| c == b'{');
            let semi = rest.iter().position(|&c| c == b';');
            let end = match (open, semi) {
                (Some(o), Some(s)) if s < o => s + 1,
                (Some(o), _) => matching_brace(rest, o).map_or(rest.len(), |c| c + 1),
                _ => rest.len(),
            };
            blank(&rest[..end], &mut out);
            k += end;
        } else {
            let c = text[k..].chars().next().expect("in the text");
            out.push(c);
            k += c.len_utf8();
        }
    }
    out
}

fn matching_brace(b: &[u8], open: usize) -> Option<usize> {
    let mut depth = 0usize;
    for (i, &c) in b.iter().enumerate().skip(open) {
        match c {
            b'{' => depth += 1,
            b'}' => {
                depth -= 1;
                if depth == 0 {
                    return Some(i);
                }
            }
            _ => {}
        }
    }
    None
}

/// Expands a use tree (`a::{b, c::{d, self}}`, `x as y`, `*`) into its paths.
fn expand(tree: &str) -> Vec<Vec<String>> {
    let tree: String = tree.split_whitespace().collect::<Vec<_>>().join(" ");
    let mut out = Vec::new();
    expand_into(&tree, &mut Vec::new(), &mut out);
    out
}

fn expand_into(tree: &str, prefix: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    let tree = tree.trim();
    if tree.is_empty() {
        return;
    }
    if let Some(inner) = tree.strip_prefix('{').and_then(|t| t.strip_suffix('}')) {
        for part in split_top(inner) {
            expand_into(part, prefix, out);
        }
        return;
    }
    match tree.find("::") {
        Some(i) if !tree[..i].contains('{') => {
            prefix.push(tree[..i].trim().to_string());
            expand_into(&tree[i + 2..], prefix, out);
            prefix.pop();
        }
        _ => {
            let name = tree.split(" as ").next().unwrap_or("").trim();
            let mut p = prefix.clone();
            if name != "self" && name != "*" {
                p.push(name.to_string());
            }
            out.push(p);
        }
    }
}

/// Splits at the commas that are not inside braces.
fn split_top(s: &str) -> Vec<&str> {
    let mut parts = Vec::new();
    let (mut depth, mut start) = (0, 0);
    for (i, c) in s.char_indices() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                parts.push(&s[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    parts.push(&s[start..]);
    parts
}

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// The paths a file names: its `use` declarations and the `a::b` paths in its code, made
/// absolute from the crate root (`crate::`, `super::`, `self::` and child modules); paths into
/// other crates are left out.
fn named(module: &[String], code: &str, modules: &BTreeSet<Vec<String>>) -> Vec<Named> {
    let mut out = Vec::new();
    let absolute = |p: &[String]| -> Option<Vec<String>> {
        let first = p.first()?;
        match first.as_str() {
            "crate" => Some(p[1..].to_vec()),
            "super" | "self" => {
                let mut base = module.to_vec();
                let mut rest = p;
                while let Some(s) = rest.first() {
                    match s.as_str() {
                        "super" => {
                            base.pop();
                        }
                        "self" => {}
                        _ => break,
                    }
                    rest = &rest[1..];
                }
                base.extend_from_slice(rest);
                Some(base)
            }
            _ => {
                let mut child = module.to_vec();
                child.push(first.clone());
                modules.contains(&child).then(|| [module, p].concat())
            }
        }
    };
    // `use` declarations (the code of a statement runs to its `;`).
    let mut rest_of_uses = String::with_capacity(code.len());
    let mut k = 0;
    while k < code.len() {
        let at_word = k == 0 || !code[..k].ends_with(is_ident);
        if at_word && code[k..].starts_with("use ") {
            let end = code[k..].find(';').map_or(code.len(), |e| k + e);
            let before = code[..k].trim_end();
            let reexport = before.ends_with("pub") || before.ends_with(')');
            for p in expand(&code[k + 4..end]) {
                if let Some(a) = absolute(&p) {
                    out.push(Named { path: a, reexport });
                }
            }
            rest_of_uses.push_str(&" ".repeat(end - k));
            k = end;
        } else {
            let c = code[k..].chars().next().expect("in the code");
            rest_of_uses.push(c);
            k += c.len_utf8();
        }
    }
    // Paths in the code: runs of `ident::ident::…`.
    let mut path: Vec<String> = Vec::new();
    let mut word = String::new();
    let mut chars = rest_of_uses.chars().peekable();
    let mut prev_colons = false;
    let flush = |path: &mut Vec<String>, word: &mut String, out: &mut Vec<Named>| {
        if !word.is_empty() {
            path.push(std::mem::take(word));
        }
        if path.len() > 1
            && let Some(a) = absolute(path)
        {
            out.push(Named {
                path: a,
                reexport: false,
            });
        }
        path.clear();
    };
    while let Some(c) = chars.next() {
        if is_ident(c) {
            word.push(c);
            prev_colons = false;
        } else if c == ':' && chars.peek() == Some(&':') {
            chars.next();
            if !word.is_empty() {
                path.push(std::mem::take(&mut word));
            }
            prev_colons = true;
        } else if prev_colons && c.is_whitespace() {
            // `a:: b` does not occur in formatted code; end the path.
            flush(&mut path, &mut word, &mut out);
            prev_colons = false;
        } else {
            flush(&mut path, &mut word, &mut out);
            prev_colons = false;
        }
    }
    flush(&mut path, &mut word, &mut out);
    out
}

impl ModGraph {
    /// Reads the crate whose `src/` folder is `src`.
    pub fn read(src: &Path) -> ModGraph {
        let sources = sources(src);
        let modules: BTreeSet<Vec<String>> = sources.keys().cloned().collect();
        let mut g = ModGraph {
            files: sources
                .iter()
                .map(|(m, (f, _))| (m.clone(), f.clone()))
                .collect(),
            ..ModGraph::default()
        };
        let mut all = BTreeMap::new();
        for (m, (_, code)) in &sources {
            let names = named(m, code, &modules);
            for n in names.iter().filter(|n| n.reexport) {
                if let Some(last) = n.path.last() {
                    g.reexports
                        .entry(m.clone())
                        .or_default()
                        .insert(last.clone(), n.path.clone());
                }
            }
            all.insert(m.clone(), names);
        }
        for (m, names) in &all {
            let from = g.files[m].clone();
            let mut edges = BTreeMap::new();
            for n in names.iter().filter(|n| !n.reexport) {
                if let Some(to) = g.resolve(&n.path, 8)
                    && to != from
                {
                    edges.entry(to).or_insert_with(|| n.path.join("::"));
                }
            }
            g.edges.insert(from, edges);
        }
        g
    }

    /// The file that defines what `path` names: the deepest module it goes through, past the
    /// re-exports.
    fn resolve(&self, path: &[String], hops: usize) -> Option<PathBuf> {
        let mut k = path.len();
        while !self.files.contains_key(&path[..k]) {
            k = k.checked_sub(1)?;
        }
        let module = &path[..k];
        if hops > 0
            && let Some(next) = path.get(k)
            && let Some(target) = self.reexports.get(module).and_then(|r| r.get(next))
            && target.as_slice() != path
        {
            let mut full = target.clone();
            full.extend_from_slice(&path[k + 1..]);
            return self.resolve(&full, hops - 1);
        }
        self.files.get(module).cloned()
    }

    /// Every cycle between files, each as the files along it (the first repeated at the end).
    pub fn cycles(&self) -> Vec<Vec<PathBuf>> {
        // Tarjan's strongly connected components, then one cycle through each component.
        let nodes: Vec<&PathBuf> = self.files.values().collect();
        let index_of: BTreeMap<&PathBuf, usize> =
            nodes.iter().enumerate().map(|(i, n)| (*n, i)).collect();
        let succ: Vec<Vec<usize>> = nodes
            .iter()
            .map(|n| {
                self.edges
                    .get(*n)
                    .into_iter()
                    .flat_map(|e| e.keys())
                    .filter_map(|t| index_of.get(t).copied())
                    .collect()
            })
            .collect();
        let mut comps = Vec::new();
        let n = nodes.len();
        let (mut index, mut low, mut on) = (vec![usize::MAX; n], vec![0; n], vec![false; n]);
        let (mut stack, mut next) = (Vec::new(), 0);
        for root in 0..n {
            if index[root] != usize::MAX {
                continue;
            }
            // Iterative DFS: (node, next successor to visit).
            let mut work = vec![(root, 0usize)];
            index[root] = next;
            low[root] = next;
            next += 1;
            stack.push(root);
            on[root] = true;
            while let Some(&mut (v, ref mut i)) = work.last_mut() {
                if let Some(&w) = succ[v].get(*i) {
                    *i += 1;
                    if index[w] == usize::MAX {
                        index[w] = next;
                        low[w] = next;
                        next += 1;
                        stack.push(w);
                        on[w] = true;
                        work.push((w, 0));
                    } else if on[w] {
                        low[v] = low[v].min(index[w]);
                    }
                } else {
                    work.pop();
                    if let Some(&(u, _)) = work.last() {
                        low[u] = low[u].min(low[v]);
                    }
                    if low[v] == index[v] {
                        let mut comp = Vec::new();
                        while let Some(w) = stack.pop() {
                            on[w] = false;
                            comp.push(w);
                            if w == v {
                                break;
                            }
                        }
                        if comp.len() > 1 {
                            comps.push(comp);
                        }
                    }
                }
            }
        }
        comps
            .into_iter()
            .map(|comp| {
                // A cycle inside the component: walk successors in it until one repeats.
                let inside: BTreeSet<usize> = comp.iter().copied().collect();
                let mut path = vec![comp[0]];
                loop {
                    let v = *path.last().expect("non-empty");
                    let w = succ[v]
                        .iter()
                        .copied()
                        .find(|w| inside.contains(w))
                        .expect("a component's node has a successor in it");
                    if let Some(at) = path.iter().position(|&p| p == w) {
                        let mut cycle: Vec<PathBuf> =
                            path[at..].iter().map(|&p| nodes[p].clone()).collect();
                        cycle.push(nodes[w].clone());
                        return cycle;
                    }
                    path.push(w);
                }
            })
            .collect()
    }

    /// A cycle rendered with the path that makes each step.
    pub fn describe(&self, cycle: &[PathBuf]) -> String {
        let mut s = cycle[0].display().to_string();
        for w in cycle.windows(2) {
            let via = &self.edges[&w[0]][&w[1]];
            s.push_str(&format!(" → {} (`{via}`)", w[1].display()));
        }
        s
    }

    /// The files a file depends on.
    pub fn deps(&self, file: &Path) -> Vec<(&PathBuf, &String)> {
        self.edges
            .get(file)
            .map(|e| e.iter().collect())
            .unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn use_trees_expand() {
        assert_eq!(
            expand("crate::{a::{self, B}, c::d as e, f::*}"),
            vec![
                vec!["crate", "a"],
                vec!["crate", "a", "B"],
                vec!["crate", "c", "d"],
                vec!["crate", "f"],
            ]
        );
    }

    #[test]
    fn comments_literals_and_test_modules_are_not_code() {
        let code = code_only(
            "use a::b; // crate::x\nlet s = \"crate::y\"; let c = '\"';\n#[cfg(test)]\nmod tests { use crate::z; }\nfn f<'a>() {}",
        );
        assert!(!code.contains("crate::"), "{code}");
        assert!(
            code.contains("use a::b;") && code.contains("fn f<'a>()"),
            "{code}"
        );
    }

    #[test]
    fn paths_are_made_absolute() {
        let modules: BTreeSet<Vec<String>> = [vec![], vec!["m".to_string()]].into();
        let got = named(
            &["x".to_string(), "y".to_string()],
            "use super::z::W; fn f() { crate::m::g(); self::h::i(); std::mem::take(); }",
            &modules,
        );
        let paths: Vec<String> = got.iter().map(|n| n.path.join("::")).collect();
        assert_eq!(paths, ["x::z::W", "m::g", "x::y::h::i"]);
    }
}
