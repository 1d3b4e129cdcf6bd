//! The diagnostics of recorded tele-operation inputs: one constructor per code.

use wmm_lang::{Diagnostic, Span};

/// `wmm::input::empty`
pub fn empty(at: Span) -> Diagnostic {
    Diagnostic::error("wmm::input::empty", "the input file holds no sample")
        .label(at, "no `t, vx, vy` line")
        .help("record at least one sample: `0.0, 0.1, 0.0`")
}

/// `wmm::input::value`
pub fn value(
    message: impl Into<String>,
    at: Span,
    n: impl std::fmt::Display,
    help: impl Into<String>,
) -> Diagnostic {
    Diagnostic::error("wmm::input::value", message)
        .label(at, format!("line {n}"))
        .help(help)
}
