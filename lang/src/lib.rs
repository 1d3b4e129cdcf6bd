//! The wmm mission language: parse a `*.wmm` source into an AST, check it, lower it to the
//! plain-data [`ir::Mission`] the runtime executes.
//!
//! `lang` knows nothing of the runtime. Parsing never fails: it returns what it could build plus
//! every problem it found. Checks never stop at the first problem either.

pub mod ast;
pub mod check;
pub mod diag;
pub mod fmt;
pub mod ir;
pub mod lower;
pub mod parse;
pub mod span;
pub mod units;

pub use diag::{Diagnostic, Label, Severity, render};
pub use span::Span;

/// Everything a compilation produced: the AST, every diagnostic, and the lowered mission when
/// there was no error.
#[derive(Debug, Clone)]
pub struct Compiled {
    pub ast: ast::File,
    pub diagnostics: Vec<Diagnostic>,
    pub mission: Option<ir::Mission>,
}

impl Compiled {
    pub fn has_errors(&self) -> bool {
        diag::has_errors(&self.diagnostics)
    }
}

/// Parses, checks and (when there is no error) lowers a mission source.
pub fn compile(src: &str) -> Compiled {
    let (ast, mut diagnostics) = parse::parse(src);
    diagnostics.extend(check::check(&ast));
    let mission = if diag::has_errors(&diagnostics) {
        None
    } else {
        Some(lower::lower(&ast))
    };
    Compiled {
        ast,
        diagnostics,
        mission,
    }
}
