//! The canonical layout of a mission file: one item or statement per line, four spaces per
//! brace level, single spaces between tokens (none inside parentheses, one after a comma),
//! quantities as `NUMBER UNIT`, at most one blank line in a row, comments kept where they
//! were (on their own line, or after the code of their line).
//!
//! Formatting works on tokens, so it keeps everything the user wrote; it refuses a file with
//! syntax errors (the layout of a broken file is not knowable). `format(format(s)) ==
//! format(s)`.

use crate::{diag::Diagnostic, parse};

#[derive(Debug, Clone, PartialEq)]
enum Tok<'s> {
    Word(&'s str),
    /// A number and its unit, as `NUMBER UNIT`.
    Quantity(String),
    Str(&'s str),
    Punct(&'static str),
    Comment(&'s str),
    /// Line breaks in the source before the next token (1: a new line, 2+: blank lines).
    Breaks(usize),
}

/// Words after which `(` is spaced: `move to (1 m, 2 m)`, `on (a or b)`; after any other word
/// it is tight: `trapezoid(`, `normal(`, `joint_limits(`.
const SPACED_BEFORE_PAREN: &[&str] = &["to", "via", "on", "not", "and", "or", "when"];

/// `s[from..to]`, or empty where that is not a range of `s` on character boundaries.
fn part(s: &str, from: usize, to: usize) -> &str {
    s.get(from..to).unwrap_or_default()
}

/// Splits a source into tokens; `Err(offset)` where something is not a token of the language.
fn lex(src: &str) -> Result<Vec<Tok<'_>>, usize> {
    let b = src.as_bytes();
    let mut out = Vec::new();
    // The byte order mark the parser skips.
    let mut k = if src.starts_with(parse::BOM) {
        parse::BOM.len_utf8()
    } else {
        0
    };
    // Slices below are on ASCII bytes the lexer has just read, so on character boundaries; `get`
    // keeps it so should that ever change.
    while let Some(&c) = b.get(k) {
        if c == b'\n' {
            let mut n = 0;
            while let Some(&d) = b
                .get(k)
                .filter(|d| matches!(d, b'\n' | b' ' | b'\t' | b'\r'))
            {
                n += usize::from(d == b'\n');
                k += 1;
            }
            out.push(Tok::Breaks(n));
            continue;
        }
        if parse::is_blank(char::from(c)) {
            k += 1;
            continue;
        }
        let rest = src.get(k..).unwrap_or_default();
        if rest.starts_with("//") {
            let end = rest.find('\n').unwrap_or(rest.len());
            out.push(Tok::Comment(part(rest, 0, end).trim_end()));
            k += end;
            continue;
        }
        if c == b'"' {
            let end = part(rest, 1, rest.len()).find('"').ok_or(k)? + 2;
            out.push(Tok::Str(part(rest, 0, end)));
            k += end;
            continue;
        }
        if let Some(p) = ["->", "<=", ">=", "{", "}", "(", ")", ",", "<", ">", "="]
            .iter()
            .find(|p| rest.starts_with(**p))
        {
            out.push(Tok::Punct(p));
            k += p.len();
            continue;
        }
        if c.is_ascii_digit()
            || ((c == b'-' || c == b'+') && b.get(k + 1).is_some_and(u8::is_ascii_digit))
        {
            let n = parse::number_len(rest);
            let after = part(rest, n, rest.len());
            let blanks = after.len() - after.trim_start_matches([' ', '\t']).len();
            let unit_len = parse::unit_len(part(after, blanks, after.len()));
            if unit_len > 0 {
                out.push(Tok::Quantity(format!(
                    "{} {}",
                    part(rest, 0, n),
                    part(after, blanks, blanks + unit_len)
                )));
                k += n + blanks + unit_len;
            } else {
                out.push(Tok::Quantity(part(rest, 0, n).to_string()));
                k += n;
            }
            continue;
        }
        if c.is_ascii_alphabetic() || c == b'_' {
            let n = rest
                .bytes()
                .take_while(|x| x.is_ascii_alphanumeric() || *x == b'_')
                .count();
            out.push(Tok::Word(part(rest, 0, n)));
            k += n;
            continue;
        }
        return Err(k);
    }
    Ok(out)
}

/// The canonical layout of `src`, or the syntax diagnostics that prevent it.
pub fn format(src: &str) -> Result<String, Vec<Diagnostic>> {
    let (_, diags) = parse::parse(src);
    if !diags.is_empty() {
        return Err(diags);
    }
    let toks = match lex(src) {
        Ok(toks) => toks,
        Err(at) => {
            // The parser and the lexer share their tokens and their white space
            // (`parse::is_blank`): what the one passed the other reads. Should they ever
            // disagree, the file is left as it is, with the place.
            let c = src.get(at..).and_then(|r| r.chars().next()).unwrap_or(' ');
            let found = format!("`{c}`");
            return Err(vec![crate::codes::parse::syntax(
                &found,
                "a token of the language",
                None,
                crate::span::Span::new(at, at + c.len_utf8()),
            )]);
        }
    };
    // A byte order mark stays where it was.
    let mut out = if src.starts_with(parse::BOM) {
        parse::BOM.to_string()
    } else {
        String::new()
    };
    let mut depth = 0usize;
    let mut parens = 0usize;
    // At the start of a line: nothing written on it yet.
    let mut fresh = true;
    let mut pending_breaks = 0usize;
    let mut prev: Option<&Tok<'_>> = None;
    let mut prev2: Option<&Tok<'_>> = None;
    let newline = |out: &mut String, blank: bool| {
        while out.ends_with(' ') {
            out.pop();
        }
        if !out.is_empty() {
            out.push('\n');
            if blank {
                out.push('\n');
            }
        }
    };
    for tok in &toks {
        if let Tok::Breaks(n) = tok {
            pending_breaks += n;
            continue;
        }
        let closes = matches!(tok, Tok::Punct("}"));
        // Words that start a line but for where they continue one: `actuator period`, the
        // `contact` guard (`on contact`, `and contact`), `use C within D of S release D2`.
        let continues = match (tok, prev) {
            (Tok::Word(_), Some(Tok::Word("actuator"))) => true,
            (Tok::Word("contact"), Some(Tok::Word("on" | "and" | "or" | "not"))) => true,
            (Tok::Word("release"), Some(Tok::Word(_))) => matches!(prev2, Some(Tok::Word("of"))),
            _ => false,
        };
        let starts_statement = parens == 0
            && matches!(tok, Tok::Word(w) if crate::keywords::starts_line(w))
            && !continues;
        let own_line_comment =
            matches!(tok, Tok::Comment(_)) && (pending_breaks > 0 || prev.is_none());
        let after_open = matches!(prev, Some(Tok::Punct("{")));
        if !fresh && (closes || starts_statement || own_line_comment || after_open) {
            // A blank line survives between statements, not right after `{` or before `}`.
            newline(&mut out, pending_breaks >= 2 && !closes && !after_open);
            fresh = true;
        } else if fresh && pending_breaks >= 2 && !out.is_empty() && !closes && !after_open {
            out.push('\n');
        }
        pending_breaks = 0;
        if closes {
            depth = depth.saturating_sub(1);
        }
        if fresh {
            out.push_str(&"    ".repeat(depth));
        } else {
            let tight = matches!(tok, Tok::Punct(")" | ","))
                || matches!(prev, Some(Tok::Punct("(")))
                || (matches!(tok, Tok::Punct("("))
                    && matches!(prev, Some(Tok::Word(w)) if !SPACED_BEFORE_PAREN.contains(w)));
            if !tight {
                out.push(' ');
            }
        }
        match tok {
            Tok::Word(w) | Tok::Str(w) | Tok::Comment(w) => out.push_str(w),
            Tok::Quantity(q) => out.push_str(q),
            Tok::Punct(p) => out.push_str(p),
            Tok::Breaks(_) => {}
        }
        fresh = false;
        match tok {
            Tok::Punct("{") => depth += 1,
            Tok::Punct("(") => parens += 1,
            Tok::Punct(")") => parens = parens.saturating_sub(1),
            Tok::Comment(_) => {
                newline(&mut out, false);
                fresh = true;
            }
            _ => {}
        }
        if closes {
            newline(&mut out, false);
            fresh = true;
        }
        prev2 = prev;
        prev = Some(tok);
    }
    while out.ends_with('\n') || out.ends_with(' ') {
        out.pop();
    }
    out.push('\n');
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lays_out_a_squeezed_mission() {
        let src = "mission \"m\" {robot \"r.ron\"   period 10ms\n\n\n\n task a { move to ( 1 m ,2m) trapezoid (vmax 1 m/s,amax 1m/s2) on done->b // go on\n on elapsed>3 s->b }\n// the end\nfinal b failure}";
        let want = "mission \"m\" {\n    robot \"r.ron\"\n    period 10 ms\n\n    task a {\n        move to (1 m, 2 m) trapezoid(vmax 1 m/s, amax 1 m/s2)\n        on done -> b // go on\n        on elapsed > 3 s -> b\n    }\n    // the end\n    final b failure\n}\n";
        let got = format(src).expect("formats");
        assert_eq!(got, want);
        assert_eq!(format(&got).expect("formats"), got, "idempotent");
        // The formatted file means the same.
        assert_eq!(crate::compile(src).mission, crate::compile(&got).mission);
    }

    #[test]
    fn refuses_a_file_with_syntax_errors() {
        assert!(format("mission \"m\" { robt }").is_err());
    }
}
