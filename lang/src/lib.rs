//! The wmm mission language: parse a `*.wmm` source into an AST, check it, lower it to the
//! plain-data [`ir::Mission`] the runtime executes.
//!
//! `lang` knows nothing of the runtime. Parsing never fails: it returns what it could build plus
//! every problem it found. Checks never stop at the first problem either.

pub mod ast;
pub mod check;
pub mod diag;
pub mod facts;
pub mod fmt;
pub mod ir;
pub mod lower;
pub mod params;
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
    compile_with(src, &[])
}

/// [`compile`] with parameter overrides (name, value as written: `("speed", "0.2 m/s")`).
pub fn compile_with(src: &str, overrides: &[(String, String)]) -> Compiled {
    let (mut ast, mut diagnostics) = parse::parse(src);
    let (param_diags, params) = params::resolve(&mut ast, overrides);
    diagnostics.extend(param_diags);
    diagnostics.extend(check::check(&ast));
    diagnostics.sort_by_key(|d| d.labels.first().map_or(0, |l| l.span.start));
    let mission = if diag::has_errors(&diagnostics) {
        None
    } else {
        let mut m = lower::lower(&ast);
        m.params = params;
        Some(m)
    };
    Compiled {
        ast,
        diagnostics,
        mission,
    }
}
