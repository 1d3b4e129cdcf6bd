//! Quantities: the dimension a value must have, and its sign.

use crate::{
    ast::Quantity,
    diag::Diagnostic,
    units::{self, Dim},
};

/// Checks that `q` has dimension `dim`; returns its SI value when it does.
pub(crate) fn expect_dim(
    q: &Quantity,
    dim: Dim,
    what: &str,
    out: &mut Vec<Diagnostic>,
) -> Option<f64> {
    // A name that is no parameter has been reported already.
    if q.param.is_some() && q.value.is_nan() {
        return None;
    }
    let example = dim.example_unit().unwrap_or("");
    match &q.unit {
        None if dim == Dim::NONE => Some(q.value),
        None => {
            out.push(
                Diagnostic::error("wmm::check::missing_unit", format!("{what} needs a unit"))
                    .label(q.span, format!("{dim} without a unit"))
                    .help(format!(
                        "write it with a unit, e.g. `{} {example}`",
                        q.value
                    )),
            );
            None
        }
        Some(u) => match units::lookup(&u.node) {
            None => {
                let d = Diagnostic::error(
                    "wmm::check::unknown_unit",
                    format!("unknown unit `{}`", u.node),
                )
                .label(u.span, "not a unit wmm knows");
                out.push(match units::closest(&u.node) {
                    Some(near) => d.help(format!("did you mean `{near}`?")),
                    None => d.help(format!("{what} is {dim}, e.g. `{example}`")),
                });
                None
            }
            Some(unit) if unit.dim != dim => {
                out.push(
                    Diagnostic::error(
                        "wmm::check::unit_mismatch",
                        format!("{what} must be {dim}, not {}", unit.dim),
                    )
                    .label(u.span, format!("`{}` is {}", unit.name, unit.dim))
                    .help(format!("use a unit of {dim}, e.g. `{example}`")),
                );
                None
            }
            Some(unit) => Some(q.value * unit.to_si),
        },
    }
}

/// A time of zero or more.
pub(crate) fn non_negative_time(
    q: &Quantity,
    what: &str,
    out: &mut Vec<Diagnostic>,
) -> Option<f64> {
    let v = expect_dim(q, Dim::TIME, what, out)?;
    if v < 0.0 {
        out.push(
            Diagnostic::error("wmm::check::negative_time", format!("{what} is negative"))
                .label(q.span, "a negative duration")
                .help("give a duration of zero or more"),
        );
        return None;
    }
    Some(v)
}

/// Checks dimension and that the value is zero or more.
pub(crate) fn non_negative(
    q: &Quantity,
    dim: Dim,
    what: &str,
    out: &mut Vec<Diagnostic>,
) -> Option<f64> {
    let v = expect_dim(q, dim, what, out)?;
    if v < 0.0 {
        out.push(
            Diagnostic::error("wmm::check::negative", format!("{what} is negative"))
                .label(q.span, "below zero")
                .help(format!("give {what} a value of zero or more")),
        );
        return None;
    }
    Some(v)
}

/// Checks dimension and that the value is strictly positive.
pub(crate) fn positive(
    q: &Quantity,
    dim: Dim,
    what: &str,
    out: &mut Vec<Diagnostic>,
) -> Option<f64> {
    let v = expect_dim(q, dim, what, out)?;
    if v > 0.0 {
        Some(v)
    } else {
        out.push(
            Diagnostic::error(
                "wmm::check::not_positive",
                format!("{what} must be positive"),
            )
            .label(q.span, "zero or negative")
            .help(format!("give {what} a value greater than zero")),
        );
        None
    }
}
