//! The diagnostics of the parser: syntax errors, unclosed blocks, text after the mission: one constructor per code.

use crate::{diag::Diagnostic, span::Span};

/// `wmm::parse::syntax`
/// The production that failed may say how to write it (`help`).
pub fn syntax(
    found: impl std::fmt::Display,
    expected: impl std::fmt::Display,
    help: Option<&str>,
    at: Span,
) -> Diagnostic {
    let d = Diagnostic::error(
        "wmm::parse::syntax",
        format!("expected {expected}, found {found}"),
    )
    .label(at, format!("expected {expected}"));
    match help {
        Some(h) => d.help(h),
        None => d,
    }
}

/// `wmm::parse::trailing`
pub fn trailing(at: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::parse::trailing",
        "unexpected text after the mission block",
    )
    .label(at, "outside the mission")
    .help("a file holds one mission; move this inside its braces or delete it")
}

/// `wmm::parse::unclosed`
pub fn unclosed(what: impl std::fmt::Display, at: Span, at2: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::parse::unclosed",
        format!("the {what} block is not closed"),
    )
    .label(at, "expected `}` here")
    .label(at2, "block opened here")
    .help("add the missing `}`")
}
