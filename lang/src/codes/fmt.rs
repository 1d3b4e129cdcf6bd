//! The diagnostics of the formatter, for a source it cannot lay out: one constructor per code.

use crate::{diag::Diagnostic, span::Span};

/// `wmm::fmt::token`: a character the parser passed over (as white space) is no token.
pub fn token(at: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::fmt::token",
        "the file holds text the formatter cannot place",
    )
    .label(at, "not a token of the language")
    .help(
        "replace it by a plain space or delete it: outside strings and comments a mission holds \
         ASCII words, numbers and punctuation",
    )
}
