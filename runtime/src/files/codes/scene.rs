//! The diagnostics of scene files: one constructor per code.

use wmm_lang::{Diagnostic, Span};

/// `wmm::scene::value`
pub fn value(message: impl Into<String>, at: Span, help: impl Into<String>) -> Diagnostic {
    Diagnostic::error("wmm::scene::value", message)
        .label(at, "in this entry")
        .help(help)
}

/// `wmm::scene::syntax`: the file is not RON of a scene file's shape.
pub fn syntax(src: &str, e: &ron::error::SpannedError) -> Diagnostic {
    crate::files::ron::ron_diagnostic(src, e, "wmm::scene::syntax", "docs/scene-format.md")
}
