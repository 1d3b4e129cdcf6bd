//! Diagnostics: one value per problem, with a stable code, labels on spans and a hint, rendered
//! through one deterministic renderer (no colour, fixed width) so tests can snapshot them.
//!
//! The runtime reuses this type for problems in robot files, so every input file a user writes
//! gets the same kind of message.

use std::fmt;

use miette::{
    GraphicalReportHandler, GraphicalTheme, LabeledSpan, MietteError, MietteSpanContents,
    NamedSource, SourceCode, SourceSpan, SpanContents,
};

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
    /// The edit that does it, when it is certain enough to offer (an editor's quick fix;
    /// boxed: most diagnostics have none, and a `Result`'s error stays small).
    pub fix: Option<Box<Fix>>,
}

/// An edit of the file that mends a diagnostic: "did you mean" the near name, the hysteresis
/// thresholds the right way round.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Fix {
    /// What it does, for an editor's menu: "replace with `finish`".
    pub title: String,
    pub edits: Vec<Edit>,
}

/// One replacement of a fix.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Edit {
    pub span: Span,
    pub text: EditText,
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub enum EditText {
    New(String),
    /// The source's text at that span (two edits that swap two values).
    Copy(Span),
}

impl Fix {
    /// The fix's replacements as texts of `src`, in the order written (`None` when a span is
    /// not in `src`: a fix from another version of the file).
    pub fn resolve(&self, src: &str) -> Option<Vec<(Span, String)>> {
        self.edits
            .iter()
            .map(|e| {
                src.get(e.span.start..e.span.end)?;
                let text = match &e.text {
                    EditText::New(t) => t.clone(),
                    EditText::Copy(from) => src.get(from.start..from.end)?.to_string(),
                };
                Some((e.span, text))
            })
            .collect()
    }

    /// `src` with the fix applied (`None` as for [`Fix::resolve`], or when edits overlap).
    pub fn apply(&self, src: &str) -> Option<String> {
        let mut edits = self.resolve(src)?;
        edits.sort_by_key(|(s, _)| s.start);
        let mut out = String::with_capacity(src.len());
        let mut at = 0;
        for (span, text) in edits {
            out.push_str(src.get(at..span.start)?);
            out.push_str(&text);
            at = span.end;
        }
        out.push_str(src.get(at..)?);
        Some(out)
    }
}

impl Diagnostic {
    pub fn error(code: &'static str, message: impl Into<String>) -> Self {
        Diagnostic {
            code,
            severity: Severity::Error,
            message: message.into(),
            labels: Vec::new(),
            help: None,
            fix: None,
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

    /// One edit offered as the fix.
    pub fn fix(mut self, title: impl Into<String>, span: Span, text: EditText) -> Self {
        self.fix = Some(Box::new(Fix {
            title: title.into(),
            edits: vec![Edit { span, text }],
        }));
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
    source: &'a dyn SourceCode,
    /// The source's length, bytes.
    len: usize,
}

/// A source with the offsets at which its lines start, read around a span in time independent
/// of where the span is: miette's own reading scans from the start of the source, so that 50
/// diagnostics near the end of a 40 MB mission would read 2 GB.
struct Indexed<'s> {
    name: &'s str,
    src: &'s str,
    starts: Vec<usize>,
}

impl<'s> Indexed<'s> {
    fn new(name: &'s str, src: &'s str) -> Self {
        let starts = std::iter::once(0)
            .chain(src.match_indices('\n').map(|(k, _)| k + 1))
            .collect();
        Indexed { name, src, starts }
    }

    /// The 0-based line holding byte `at`.
    fn line(&self, at: usize) -> usize {
        self.starts.partition_point(|&s| s <= at).saturating_sub(1)
    }

    /// The byte range of line `k` (without its newline).
    fn range(&self, k: usize) -> (usize, usize) {
        let start = self.starts.get(k).copied().unwrap_or(self.src.len());
        let end = self
            .starts
            .get(k + 1)
            .map_or(self.src.len(), |&next| next - 1);
        (start, end)
    }
}

impl fmt::Debug for Indexed<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Indexed({}, {} lines)", self.name, self.starts.len())
    }
}

impl SourceCode for Indexed<'_> {
    fn read_span<'a>(
        &'a self,
        span: &SourceSpan,
        before: usize,
        after: usize,
    ) -> Result<Box<dyn SpanContents<'a> + 'a>, MietteError> {
        let (start, end) = (span.offset(), span.offset() + span.len());
        if end > self.src.len() {
            return Err(MietteError::OutOfBounds);
        }
        // miette's reading, on the lines the span and its context can reach (one spare line
        // after), its lines and offsets then moved back to the whole source's.
        let first = self.line(start).saturating_sub(before);
        let last = self.line(end.saturating_sub(1).max(start));
        let window_start = self.starts.get(first).copied().unwrap_or(0);
        let window_end = self
            .starts
            .get(last + after + 2)
            .map_or(self.src.len(), |&k| k);
        let window = self
            .src
            .as_bytes()
            .get(window_start..window_end)
            .ok_or(MietteError::OutOfBounds)?;
        let local = SourceSpan::new((start - window_start).into(), span.len());
        let inner = window.read_span(&local, before, after)?;
        let (data, at) = (inner.data(), inner.span());
        Ok(Box::new(MietteSpanContents::new_named(
            self.name.to_string(),
            data,
            SourceSpan::new((at.offset() + window_start).into(), at.len()),
            inner.line() + first,
            inner.column(),
            inner.line_count() + first,
        )))
    }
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
        let len = self.len;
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
    render_in(diagnostics, name, src, false)
}

/// [`render`] in colour (ANSI escapes: the severity, the code, the labels), for a terminal;
/// the text is the same once the escapes are taken out.
pub fn render_coloured(diagnostics: &[Diagnostic], name: &str, src: &str) -> String {
    render_in(diagnostics, name, src, true)
}

fn render_in(diagnostics: &[Diagnostic], name: &str, src: &str, colour: bool) -> String {
    let source = Indexed::new(name, src);
    let theme = if colour {
        GraphicalTheme::unicode()
    } else {
        GraphicalTheme::unicode_nocolor()
    };
    let handler = GraphicalReportHandler::new_themed(theme)
        .with_width(100)
        .with_links(false);
    let mut out = String::new();
    for diagnostic in diagnostics.iter().take(MAX_RENDERED) {
        let excerpt = excerpt(diagnostic, &source);
        let report = match &excerpt {
            Some((d, s)) => Report {
                diagnostic: d,
                source: s,
                len: s.inner().len(),
            },
            None => Report {
                diagnostic,
                source: &source,
                len: src.len(),
            },
        };
        if handler.render_report(&mut out, &report).is_err() {
            // Rendering into a String cannot fail; keep the message if it ever does.
            out.push_str(&diagnostic.message);
        }
        out.push('\n');
    }
    if diagnostics.len() > MAX_RENDERED {
        let more = diagnostics.len() - MAX_RENDERED;
        let errors = diagnostics
            .iter()
            .skip(MAX_RENDERED)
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

/// For a diagnostic whose primary label is on a long line (or next to one): the diagnostic
/// with its labels on that line moved onto an excerpt of it, and the excerpt as its source,
/// named with the line and the column it starts at. None when the whole file renders well.
fn excerpt(d: &Diagnostic, source: &Indexed<'_>) -> Option<(Diagnostic, NamedSource<String>)> {
    let (name, src) = (source.name, source.src);
    let long = |(a, b): (usize, usize)| b - a > LONG_LINE;
    let near_long = d.labels.iter().any(|l| {
        let k = source.line(l.span.start.min(src.len()));
        let before = k.checked_sub(1).map(|k| source.range(k));
        let after = (k + 1 < source.starts.len()).then(|| source.range(k + 1));
        long(source.range(k)) || before.is_some_and(long) || after.is_some_and(long)
    });
    if !near_long {
        return None;
    }
    let first = d.labels.first()?;
    let line = source.line(first.span.start.min(src.len()));
    let (ls, le) = source.range(line);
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
    let text = format!("{pre}{}{post}", src.get(ws..we).unwrap_or_default());
    let line = line + 1;
    let column = 1 + src.get(ls..ws).unwrap_or_default().chars().count();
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

#[cfg(test)]
mod tests {
    use super::*;

    /// miette's rendering of `d` on the whole source, as `render` did before the line index.
    fn through_miette(d: &Diagnostic, name: &str, src: &str) -> String {
        let source = NamedSource::new(name, src.to_owned());
        let handler = GraphicalReportHandler::new_themed(GraphicalTheme::unicode_nocolor())
            .with_width(100)
            .with_links(false);
        let mut out = String::new();
        let report = Report {
            diagnostic: d,
            source: &source,
            len: src.len(),
        };
        handler.render_report(&mut out, &report).expect("renders");
        out.push('\n');
        out
    }

    #[test]
    fn the_line_index_reads_what_miette_reads() {
        let src = "mission \"m\" {\n    robot \"r.ron\"\r\n\n    task a {\n        hold\n        \
                   on done -> b\n    }\n    final é\n}";
        let len = src.len();
        let spans = [
            (0, 7),
            (14, 19),
            (20, 27),
            (29, 29),
            (31, 49),
            (40, 70),
            (60, 61),
            (len - 4, len - 2),
            (len - 1, len),
            (len, len),
        ];
        for (a, b) in spans {
            for second in [None, Some((3, 9)), Some((len - 1, len))] {
                let mut d = Diagnostic::error("wmm::test", "a problem")
                    .label(Span::new(a, b), "here")
                    .help("do this");
                if let Some((c, e)) = second {
                    d = d.label(Span::new(c, e), "and there");
                }
                assert_eq!(
                    render(std::slice::from_ref(&d), "m.wmm", src),
                    through_miette(&d, "m.wmm", src),
                    "{a}..{b} with {second:?}"
                );
            }
        }
    }
}
