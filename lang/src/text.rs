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
    let q = |v: &ast::Quantity| {
        if si {
            si_value(v).map_or(f64::NAN, |(x, _)| x).to_string()
        } else {
            quantity_text(v)
        }
    };
    let join = |v: &[Guard], op: &str, paren_or: bool| {
        v.iter()
            .map(|x| match x {
                Guard::Or(..) if paren_or => format!("({})", guard_text(x, si)),
                Guard::And(..) | Guard::Or(..) if !paren_or => guard_text(x, si),
                _ => guard_text(x, si),
            })
            .collect::<Vec<_>>()
            .join(op)
    };
    match g {
        Guard::Done(_) => "done".into(),
        Guard::Contact(_) => "contact".into(),
        Guard::Compare(c) => format!("{} {} {}", c.sensor.node, c.cmp.node.as_str(), q(&c.value)),
        Guard::Signal(c) => format!(
            "signal {} {} {}",
            c.sensor.node,
            c.cmp.node.as_str(),
            q(&c.value)
        ),
        Guard::Not(inner, _) => match **inner {
            Guard::And(..) | Guard::Or(..) => format!("not ({})", guard_text(inner, si)),
            _ => format!("not {}", guard_text(inner, si)),
        },
        Guard::And(v) => join(v, " and ", true),
        Guard::Or(v) => join(v, " or ", false),
    }
}
