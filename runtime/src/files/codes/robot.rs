//! The diagnostics of robot files: one constructor per code.

use wmm_lang::{Diagnostic, Span};

/// `wmm::robot::urdf_not_found`
pub fn urdf_not_found(e: impl std::fmt::Display, at: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::robot::urdf_not_found",
        format!("cannot read the URDF file: {e}"),
    )
    .label(at, "this file")
    .help("the path is relative to the robot file's folder")
}

/// `wmm::robot::value`
pub fn value(message: impl Into<String>, at: Span, help: impl Into<String>) -> Diagnostic {
    Diagnostic::error("wmm::robot::value", message)
        .label(at, "in this entry")
        .help(help)
}

/// `wmm::robot::wheels`
pub fn wheels(message: impl Into<String>, at: Span) -> Diagnostic {
    Diagnostic::error("wmm::robot::wheels", message)
        .label(at, "these wheels")
        .help("a platform needs wheels that let it move: check each wheel's beta")
}

/// `wmm::robot::syntax`: the file is not RON of a robot file's shape.
pub fn syntax(src: &str, e: &ron::error::SpannedError) -> Diagnostic {
    crate::files::ron::ron_diagnostic(src, e, "wmm::robot::syntax", "docs/robot-format.md")
}
