//! Parts of the syntax tree as canonical text: quantities as written and guards with single
//! spaces (the IR's guard text, the messages, and the checks' comparison of guards in SI).

use crate::{
    ast::{self, Guard},
    units::si_value,
};

/// A quantity as written: `30 s`.
pub fn quantity_text(q: &ast::Quantity) -> String {
    match &q.unit {
        Some(u) => format!("{} {}", q.value, u.node),
        None => q.value.to_string(),
    }
}

/// A guard as text with single spaces and parentheses where precedence needs them; with
/// `si`, values in SI units (to compare guards whatever their units).
pub fn guard_text(g: &Guard, si: bool) -> String {
    let mut out = String::new();
    write_guard(&mut out, g, si);
    out
}

/// [`guard_text`] appended to `out` (one buffer for the whole guard, not one per node).
pub fn write_guard(out: &mut String, g: &Guard, si: bool) {
    use std::fmt::Write as _;
    let q = |out: &mut String, v: &ast::Quantity| {
        // Writing into a `String` cannot fail.
        let _ = if si {
            write!(out, "{}", si_value(v).map_or(f64::NAN, |(x, _)| x))
        } else {
            match &v.unit {
                Some(u) => write!(out, "{} {}", v.value, u.node),
                None => write!(out, "{}", v.value),
            }
        };
    };
    let join = |out: &mut String, v: &[Guard], op: &str, paren_or: bool| {
        for (k, x) in v.iter().enumerate() {
            if k > 0 {
                out.push_str(op);
            }
            let paren = paren_or && matches!(x, Guard::Or(..));
            if paren {
                out.push('(');
            }
            write_guard(out, x, si);
            if paren {
                out.push(')');
            }
        }
    };
    match g {
        Guard::Done(_) => out.push_str("done"),
        Guard::Contact(_) => out.push_str("contact"),
        Guard::Compare(c) | Guard::Signal(c) => {
            if matches!(g, Guard::Signal(_)) {
                out.push_str("signal ");
            }
            out.push_str(&c.sensor.node);
            out.push(' ');
            out.push_str(c.cmp.node.as_str());
            out.push(' ');
            q(out, &c.value);
        }
        Guard::Not(inner, _) => match **inner {
            Guard::And(..) | Guard::Or(..) => {
                out.push_str("not (");
                write_guard(out, inner, si);
                out.push(')');
            }
            _ => {
                out.push_str("not ");
                write_guard(out, inner, si);
            }
        },
        Guard::And(v) => join(out, v, " and ", true),
        Guard::Or(v) => join(out, v, " or ", false),
    }
}
