//! Diagnostics: one value per problem, with a stable code, labels on spans and a hint, rendered
//! through one deterministic renderer (no colour, fixed width) so tests can snapshot them.
//!
//! The runtime reuses this type for problems in robot files, so every input file a user writes
//! gets the same kind of message.

use std::fmt;

use miette::{GraphicalReportHandler, GraphicalTheme, LabeledSpan, NamedSource, SourceSpan};

use crate::span::Span;

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    Warning,
    Error,
}

/// A span with a short text saying what is there.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Label {
    pub span: Span,
    pub text: String,
}

/// One problem in one input file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Diagnostic {
    /// Stable code, e.g. `wmm::check::unknown_task`.
    pub code: &'static str,
    pub severity: Severity,
    /// What is wrong: lowercase, no final period.
    pub message: String,
    /// Where; the first label is the primary one.
    pub labels: Vec<Label>,
    /// What to do about it.
    pub help: Option<String>,
}

impl Diagnostic {
    pub fn error(code: &'static str, message: impl Into<String>) -> Self {
        Diagnostic {
            code,
            severity: Severity::Error,
            message: message.into(),
            labels: Vec::new(),
            help: None,
        }
    }

    pub fn warning(code: &'static str, message: impl Into<String>) -> Self {
        Diagnostic {
            severity: Severity::Warning,
            ..Diagnostic::error(code, message)
        }
    }

    pub fn label(mut self, span: Span, text: impl Into<String>) -> Self {
        self.labels.push(Label {
            span,
            text: text.into(),
        });
        self
    }

    pub fn help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }

    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }
}

pub fn has_errors(diagnostics: &[Diagnostic]) -> bool {
    diagnostics.iter().any(Diagnostic::is_error)
}

/// A diagnostic together with the source it points into, as miette wants it.
struct Report<'a> {
    diagnostic: &'a Diagnostic,
    source: &'a NamedSource<String>,
}

impl fmt::Debug for Report<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self.diagnostic, f)
    }
}

impl fmt::Display for Report<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.diagnostic.message)
    }
}

impl std::error::Error for Report<'_> {}

impl miette::Diagnostic for Report<'_> {
    fn code<'b>(&'b self) -> Option<Box<dyn fmt::Display + 'b>> {
        Some(Box::new(self.diagnostic.code))
    }

    fn severity(&self) -> Option<miette::Severity> {
        Some(match self.diagnostic.severity {
            Severity::Warning => miette::Severity::Warning,
            Severity::Error => miette::Severity::Error,
        })
    }

    fn help<'b>(&'b self) -> Option<Box<dyn fmt::Display + 'b>> {
        self.diagnostic
            .help
            .as_ref()
            .map(|h| Box::new(h) as Box<dyn fmt::Display>)
    }

    fn source_code(&self) -> Option<&dyn miette::SourceCode> {
        Some(self.source)
    }

    fn labels(&self) -> Option<Box<dyn Iterator<Item = LabeledSpan> + '_>> {
        let len = self.source.inner().len();
        Some(Box::new(self.diagnostic.labels.iter().enumerate().map(
            move |(i, label)| {
                // Clamp so that a label at end of input still renders.
                let start = label.span.start.min(len);
                let end = label.span.end.clamp(start, len);
                let span = SourceSpan::new(start.into(), end - start);
                let text = Some(label.text.clone()).filter(|t| !t.is_empty());
                if i == 0 {
                    LabeledSpan::new_primary_with_span(text, span)
                } else {
                    LabeledSpan::new_with_span(text, span)
                }
            },
        )))
    }
}

/// At most this many diagnostics of one file are rendered; a line says how many more there are.
pub const MAX_RENDERED: usize = 50;

/// A label on a line longer than this (or next to one), bytes, is shown on an excerpt of its
/// line: miette pads to the column, and cannot past 65 535; nor would anyone read it.
const LONG_LINE: usize = 400;

/// How much of a long line is shown either side of its labels, bytes.
const EXCERPT_MARGIN: usize = 60;

/// Renders diagnostics for the file `name` with contents `src`: no colour, 100 columns,
/// identical output on every machine. At most [`MAX_RENDERED`] of them (then "… and N more");
/// a label on a long line is shown on an excerpt of that line. In time linear in the source.
pub fn render(diagnostics: &[Diagnostic], name: &str, src: &str) -> String {
    let source = NamedSource::new(name, src.to_owned());
    let handler = GraphicalReportHandler::new_themed(GraphicalTheme::unicode_nocolor())
        .with_width(100)
        .with_links(false);
    let mut out = String::new();
    for diagnostic in diagnostics.iter().take(MAX_RENDERED) {
        let excerpt = excerpt(diagnostic, name, src);
        let (diagnostic, source) = match &excerpt {
            Some((d, s)) => (d, s),
            None => (diagnostic, &source),
        };
        let report = Report { diagnostic, source };
        if handler.render_report(&mut out, &report).is_err() {
            // Rendering into a String cannot fail; keep the message if it ever does.
            out.push_str(&diagnostic.message);
        }
        out.push('\n');
    }
    if diagnostics.len() > MAX_RENDERED {
        let more = diagnostics.len() - MAX_RENDERED;
        let errors = diagnostics[MAX_RENDERED..]
            .iter()
            .filter(|d| d.is_error())
            .count();
        out.push_str(&format!(
            "… and {more} more in `{name}` ({errors} error{}, {} warning{})\n",
            if errors == 1 { "" } else { "s" },
            more - errors,
            if more - errors == 1 { "" } else { "s" },
        ));
    }
    out
}

/// The byte range of the line holding byte `at` (without its newline).
fn line_of(src: &str, at: usize) -> (usize, usize) {
    let at = at.min(src.len());
    let start = src[..at].rfind('\n').map_or(0, |k| k + 1);
    let end = src[at..].find('\n').map_or(src.len(), |k| at + k);
    (start, end)
}

/// For a diagnostic whose primary label is on a long line (or next to one): the diagnostic
/// with its labels on that line moved onto an excerpt of it, and the excerpt as its source,
/// named with the line and the column it starts at. None when the whole file renders well.
fn excerpt(d: &Diagnostic, name: &str, src: &str) -> Option<(Diagnostic, NamedSource<String>)> {
    let long = |(a, b): (usize, usize)| b - a > LONG_LINE;
    let near_long = d.labels.iter().any(|l| {
        let line = line_of(src, l.span.start);
        let before = (line.0 > 0).then(|| line_of(src, line.0 - 1));
        let after = (line.1 < src.len()).then(|| line_of(src, line.1 + 1));
        long(line) || before.is_some_and(long) || after.is_some_and(long)
    });
    if !near_long {
        return None;
    }
    let first = d.labels.first()?;
    let (ls, le) = line_of(src, first.span.start);
    let on_line: Vec<&Label> = d
        .labels
        .iter()
        .filter(|l| l.span.start >= ls && l.span.start <= le)
        .collect();
    let lo = on_line.iter().map(|l| l.span.start).min().unwrap_or(ls);
    let hi = on_line
        .iter()
        .map(|l| l.span.end.min(le))
        .max()
        .unwrap_or(lo)
        .min(lo + LONG_LINE / 2);
    let floor = |mut k: usize| {
        while !src.is_char_boundary(k) {
            k -= 1;
        }
        k
    };
    let ceil = |mut k: usize| {
        while !src.is_char_boundary(k) {
            k += 1;
        }
        k
    };
    let ws = floor(lo.saturating_sub(EXCERPT_MARGIN).max(ls));
    let we = ceil((hi + EXCERPT_MARGIN).min(le));
    let (pre, post) = (
        if ws > ls { "…" } else { "" },
        if we < le { "…" } else { "" },
    );
    let text = format!("{pre}{}{post}", &src[ws..we]);
    let line = 1 + src[..ls].bytes().filter(|&b| b == b'\n').count();
    let column = 1 + src[ls..ws].chars().count();
    let moved = Diagnostic {
        labels: on_line
            .iter()
            .map(|l| Label {
                span: Span::new(
                    l.span.start.clamp(ws, we) - ws + pre.len(),
                    l.span.end.clamp(ws, we) - ws + pre.len(),
                ),
                text: l.text.clone(),
            })
            .collect(),
        ..d.clone()
    };
    let named = format!("{name}, line {line} from column {column}");
    Some((moved, NamedSource::new(named, text)))
}
