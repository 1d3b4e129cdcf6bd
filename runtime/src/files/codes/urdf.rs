//! The diagnostics of URDF files a robot file imports: one constructor per code.

use wmm_lang::{Diagnostic, Span};

/// `wmm::urdf::syntax`
pub fn syntax(e: impl std::fmt::Display, at: Span) -> Diagnostic {
    Diagnostic::error("wmm::urdf::syntax", format!("not well-formed XML: {e}"))
        .label(at, "here")
        .help("a URDF file is XML: <robot> with <link> and <joint> elements")
}

/// `wmm::urdf::value`
pub fn value(message: impl Into<String>, at: Span, help: impl Into<String>) -> Diagnostic {
    Diagnostic::error("wmm::urdf::value", message)
        .label(at, "here")
        .help(help)
}
