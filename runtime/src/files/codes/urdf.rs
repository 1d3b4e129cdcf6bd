//! The diagnostics of URDF files a robot file imports: one constructor per code.

use wmm_lang::{Diagnostic, Span};

/// `wmm::urdf::syntax`
pub fn syntax(e: impl std::fmt::Display, at: Span) -> Diagnostic {
    Diagnostic::error("wmm::urdf::syntax", format!("not well-formed XML: {e}"))
        .label(at, "here")
        .help("a URDF file is XML: <robot> with <link> and <joint> elements")
}

/// `wmm::urdf::unknown_link`: `joint` None for the chain's base or tip (`what`), Some for a
/// joint's parent or child link (`what`) that the file does not declare.
pub fn unknown_link(
    name: &str,
    what: &str,
    joint: Option<&str>,
    links: &[&str],
    at: Span,
) -> Diagnostic {
    let (message, label) = match joint {
        None => (
            format!("no link named `{name}` (the chain's {what}) in this URDF"),
            "in this robot",
        ),
        Some(j) => (
            format!(
                "the joint `{j}` names the {what} link `{name}`, which this URDF does not declare"
            ),
            "this joint",
        ),
    };
    Diagnostic::error("wmm::urdf::unknown_link", message)
        .label(at, label)
        .help(link_help(name, links))
}

fn link_help(name: &str, links: &[&str]) -> String {
    match wmm_lang::closest(name, links.iter().copied()) {
        Some(near) => format!("did you mean `{near}`?"),
        None => {
            let shown: Vec<String> = links.iter().take(12).map(|l| format!("`{l}`")).collect();
            let more = links.len().saturating_sub(12);
            let tail = if more > 0 {
                format!(" and {more} more")
            } else {
                String::new()
            };
            format!("the file's links include {}{tail}", shown.join(", "))
        }
    }
}

/// `wmm::urdf::virtual_base`
pub fn virtual_base(what: impl std::fmt::Display, label: &str, at: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::urdf::virtual_base",
        format!("{what}: the platform's motion is written as joints"),
    )
    .label(at, label)
    .help("wmm models the platform from the robot file's wheels: start the chain at the link the arm is mounted on (`base_link`), and place it with `mount`")
}

/// `wmm::urdf::mimic`
pub fn mimic(message: impl Into<String>, at: Span, help: impl Into<String>) -> Diagnostic {
    Diagnostic::error("wmm::urdf::mimic", message)
        .label(at, "this coupling")
        .help(help)
}

/// `wmm::urdf::xacro`
pub fn xacro(at: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::urdf::xacro",
        "this is an unexpanded xacro file, not a URDF",
    )
    .label(at, "xacro macros")
    .help("expand it first: `xacro robot.urdf.xacro > robot.urdf` (ROS), and point `file` at the result")
}

/// `wmm::urdf::value`
pub fn value(message: impl Into<String>, at: Span, help: impl Into<String>) -> Diagnostic {
    Diagnostic::error("wmm::urdf::value", message)
        .label(at, "here")
        .help(help)
}
