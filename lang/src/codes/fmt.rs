//! The diagnostics of the formatter: a source it cannot lay out: one constructor per code.

use crate::diag::Diagnostic;

/// `wmm::fmt::token`
pub fn token() -> Diagnostic {
    Diagnostic::error(
        "wmm::fmt::token",
        "the file holds text the formatter cannot place",
    )
}
