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
            out.push(crate::codes::check::missing_unit(
                what, q.span, dim, example, q.value,
            ));
            None
        }
        Some(u) => match units::lookup(&u.node) {
            None => {
                out.push(crate::codes::check::unknown_unit(
                    &u.node, what, dim, example, u.span,
                ));
                None
            }
            Some(unit) if unit.dim != dim => {
                out.push(crate::codes::check::unit_mismatch(
                    what, dim, unit.dim, u.span, unit.name, example,
                ));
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
        out.push(crate::codes::check::negative_time(Some(what), q.span));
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
        out.push(crate::codes::check::negative(what, q.span));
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
        out.push(crate::codes::check::not_positive(Some(what), q.span));
        None
    }
}
