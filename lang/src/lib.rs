//! The wmm mission language: parse a `*.wmm` source into an AST, check it, lower it to the
//! plain-data [`ir::Mission`] the runtime executes.
//!
//! `lang` knows nothing of the runtime. Parsing never fails: it returns what it could build plus
//! every problem it found. Checks never stop at the first problem either.
//!
//! All of it reads what a user wrote: no index or slice that could be out of range or off a
//! character boundary (`get`, iterators, or an `allow` with the reason it cannot be).
#![cfg_attr(not(test), deny(clippy::indexing_slicing, clippy::string_slice))]

mod ast;
mod check;
mod codes;
pub mod diag;
pub mod facts;
pub mod fmt;
pub mod ide;
pub mod ir;
mod keywords;
mod lean;
mod lower;
mod name;
mod params;
mod parse;
pub mod span;
mod suggest;
mod text;
mod units;

pub use diag::{Diagnostic, Edit, EditText, Fix, Label, Severity, render, render_coloured};
pub use lean::{ByTasks, CheckedByTasks, check_by_tasks};
pub use span::Span;
pub use suggest::closest;

/// Everything a compilation produced: every diagnostic, the files the mission refers to, and
/// the lowered mission when there was no error. The syntax tree stays inside the crate: the
/// checks against the robot and the scene take the whole `Compiled` ([`facts::check`]).
#[derive(Debug, Clone)]
pub struct Compiled {
    ast: ast::File,
    pub diagnostics: Vec<Diagnostic>,
    pub references: References,
    /// The lowered mission: [`compile`] lowers a mission without error, [`check`] leaves it to
    /// [`Compiled::lower`].
    pub mission: Option<ir::Mission>,
    params: Vec<ir::Param>,
}

impl Compiled {
    pub fn has_errors(&self) -> bool {
        diag::has_errors(&self.diagnostics)
    }

    /// The mission lowered to the IR (the caller has found no error in it: a mission in error
    /// lowers to something the runtime must not run).
    pub fn lower(&self) -> ir::Mission {
        let mut m = lower::lower(&self.ast);
        m.params = self.params.clone();
        m
    }

    /// The mission's name and its numbers of tasks and final states (`None` when the header did
    /// not parse).
    pub fn outline(&self) -> Option<(&str, usize, usize)> {
        let m = self.ast.mission.as_ref()?;
        Some((&m.name.node, m.tasks().count(), m.finals().count()))
    }
}

/// A file a mission names, as written (relative to the mission's folder), and where.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileRef {
    pub path: String,
    pub span: Span,
}

/// The files a mission refers to: its robot, its scene, the recorded inputs of its `teleop`
/// tasks (each use, in the order written). A path written empty is left out.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct References {
    pub robot: Option<FileRef>,
    pub scene: Option<FileRef>,
    pub inputs: Vec<FileRef>,
}

impl References {
    fn of(file: &ast::File) -> Self {
        let mut refs = References::default();
        let named = |s: &span::Spanned<String>| {
            (!s.node.trim().is_empty()).then(|| FileRef {
                path: s.node.clone(),
                span: s.span,
            })
        };
        if let Some(m) = &file.mission {
            // The first of each is the one that counts (a second is a diagnostic of its own).
            let first = |robot: bool| {
                m.items.iter().find_map(|i| match i {
                    ast::Item::Robot(r) if robot => Some(r),
                    ast::Item::Scene(s) if !robot => Some(s),
                    _ => None,
                })
            };
            refs.robot = first(true).and_then(named);
            refs.scene = first(false).and_then(named);
            for t in m.tasks() {
                task_inputs(t, &mut refs.inputs);
            }
        }
        refs
    }
}

/// The recorded inputs a task's `teleop` names (a path written empty is left out).
fn task_inputs(t: &ast::Task, out: &mut Vec<FileRef>) {
    for st in &t.body {
        if let ast::Statement::Teleop(tp) = st
            && !tp.source.node.trim().is_empty()
        {
            out.push(FileRef {
                path: tp.source.node.clone(),
                span: tp.source.span,
            });
        }
    }
}

/// A name a mission defines, for an editor's outline and its "go to definition".
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Symbol {
    pub kind: SymbolKind,
    pub name: String,
    /// The name where it is defined, and the whole definition.
    pub name_span: Span,
    pub span: Span,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SymbolKind {
    Task,
    Final,
    Constraint,
    Param,
}

/// Every task, final state, constraint and parameter `src` defines, in the file's order (what
/// the parser could read of a file with errors).
pub fn symbols(src: &str) -> Vec<Symbol> {
    let (file, _) = parse::parse(src);
    let Some(mission) = file.mission else {
        return Vec::new();
    };
    let symbol = |kind, name: &ast::Ident, span| Symbol {
        kind,
        name: name.node.to_string(),
        name_span: name.span,
        span,
    };
    mission
        .items
        .iter()
        .filter_map(|item| match item {
            ast::Item::Task(t) => Some(symbol(SymbolKind::Task, &t.name, t.span)),
            ast::Item::Final(f) => Some(symbol(SymbolKind::Final, &f.name, f.span)),
            ast::Item::Constraint(c) => Some(symbol(SymbolKind::Constraint, &c.name, c.span)),
            ast::Item::Param(p) => Some(symbol(SymbolKind::Param, &p.name, p.span)),
            _ => None,
        })
        .collect()
}

/// Parses, checks and (when there is no error) lowers a mission source.
pub fn compile(src: &str) -> Compiled {
    compile_with(src, &[])
}

/// [`compile`] with parameter overrides (name, value as written: `("speed", "0.2 m/s")`).
pub fn compile_with(src: &str, overrides: &[(String, String)]) -> Compiled {
    let mut compiled = check(src, overrides);
    if !compiled.has_errors() {
        compiled.mission = Some(compiled.lower());
    }
    compiled
}

/// Parses and checks a mission with parameter overrides, without lowering it (`wmm check`
/// needs only the diagnostics; the IR of a large mission is as large again as its syntax
/// tree).
pub fn check(src: &str, overrides: &[(String, String)]) -> Compiled {
    let (mut ast, mut diagnostics) = parse::parse(src);
    let (param_diags, params) = params::resolve(&mut ast, overrides);
    diagnostics.extend(param_diags);
    diagnostics.extend(check::check(&ast));
    diagnostics.sort_by_key(|d| d.labels.first().map_or(0, |l| l.span.start));
    Compiled {
        references: References::of(&ast),
        ast,
        diagnostics,
        mission: None,
        params,
    }
}
