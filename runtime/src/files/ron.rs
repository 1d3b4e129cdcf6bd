//! What the RON files (robot, scene) share: how they are read, and their syntax and shape
//! errors as located diagnostics.

// Reads what a user or a robot wrote: no index or slice that could be out of range or off a
// character boundary.
#![cfg_attr(not(test), deny(clippy::indexing_slicing, clippy::string_slice))]

use wmm_lang::{Diagnostic, Span};

/// RON as robot and scene files are read: optional fields written without `Some(...)`.
pub fn ron_options() -> ron::Options {
    ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
}

/// The text RON reads: a leading UTF-8 byte order mark as one space (one character, so that
/// the parser's line and column still locate the original text).
pub fn without_bom(src: &str) -> std::borrow::Cow<'_, str> {
    match src.strip_prefix('\u{FEFF}') {
        Some(rest) => format!(" {rest}").into(),
        None => src.into(),
    }
}

/// A RON syntax or shape error as a located diagnostic with `code`, pointing at `doc`.
pub fn ron_diagnostic(
    src: &str,
    e: &ron::error::SpannedError,
    code: &'static str,
    doc: &str,
) -> Diagnostic {
    let start = offset_of(src, e.span.start.line, e.span.start.col);
    let end = offset_of(src, e.span.end.line, e.span.end.col).max(start);
    let message = e.code.to_string();
    let help = match &e.code {
        ron::Error::NoSuchStructField { expected, .. } => format!(
            "the fields allowed here are: {}",
            expected
                .iter()
                .map(|f| format!("`{f}`"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        ron::Error::MissingStructField { field, .. } => format!("add `{field}: ...`"),
        ron::Error::NoSuchEnumVariant { expected, .. } => format!(
            "write one of: {}",
            expected
                .iter()
                .map(|f| format!("`{f}`"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        _ => format!("see {doc} for the file format"),
    };
    Diagnostic::error(code, first_lower(&message))
        .label(
            Span::new(start, end.max(start + 1).min(src.len().max(start))),
            "here",
        )
        .help(help)
}

fn first_lower(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f
            .to_lowercase()
            .chain(c)
            .collect::<String>()
            .trim_end_matches('.')
            .to_string(),
        None => String::new(),
    }
}

/// Byte offset of a 1-based line and column (in characters).
pub fn offset_of(src: &str, line: usize, col: usize) -> usize {
    let mut offset = 0;
    for (k, l) in src.split_inclusive('\n').enumerate() {
        if k + 1 == line {
            return offset
                + l.char_indices()
                    .nth(col.saturating_sub(1))
                    .map_or(l.len(), |(b, _)| b);
        }
        offset += l.len();
    }
    src.len()
}

/// The span of the first `needle` in the file, or of its start: serde gives no spans for
/// values, so value checks point at the entry they concern by its name.
pub fn locate(src: &str, needle: &str) -> Span {
    src.find(needle)
        .map_or(Span::new(0, 0), |k| Span::new(k, k + needle.len()))
}
