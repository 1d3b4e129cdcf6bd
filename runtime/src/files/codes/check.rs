//! The diagnostics of a mission about the files it names, found when the loader reads them:
//! one constructor per code.

use std::path::Path;

use wmm_lang::{Diagnostic, Span};

/// `wmm::check::robot_not_found`
pub fn robot_not_found(path: &Path, why: &str, at: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::check::robot_not_found",
        format!("cannot read the robot file `{}`: {why}", path.display()),
    )
    .label(at, "this file")
    .help("the path is relative to the mission file's folder")
}

/// `wmm::check::scene_not_found`
pub fn scene_not_found(path: &Path, why: &str, at: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::check::scene_not_found",
        format!("cannot read the scene file `{}`: {why}", path.display()),
    )
    .label(at, "this file")
    .help("the path is relative to the mission file's folder")
}
