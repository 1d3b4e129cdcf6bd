//! Mission parameters: `param NAME = VALUE` items, `--set NAME=VALUE` overrides, and the
//! substitution of every use of a parameter's name by its value, before the checks run (so
//! units and ranges are checked where the value is used).

use std::collections::BTreeMap;

use crate::{
    ast::{self, Item, Quantity},
    diag::Diagnostic,
    ir,
    parse::parse_quantity,
    span::Span,
    units::si_value,
};

/// Applies `overrides` (name, value as written) to the parameters' defaults and substitutes
/// every use; returns the problems and the parameters as resolved.
pub fn resolve(
    file: &mut ast::File,
    overrides: &[(String, String)],
) -> (Vec<Diagnostic>, Vec<ir::Param>) {
    let mut out = Vec::new();
    let Some(m) = &mut file.mission else {
        return (out, Vec::new());
    };
    let params = Params::declare(m, overrides, &mut out);
    for item in &mut m.items {
        params.substitute(item, &mut out);
    }
    (out, params.resolved())
}

/// The mission's parameters, declared and overridden: what their uses are replaced by.
pub(crate) struct Params {
    params: BTreeMap<String, (Quantity, Span, bool)>,
    order: Vec<String>,
    searches: crate::suggest::Searches,
}

impl Params {
    /// The `param` items of `m` with `overrides` applied (their problems into `out`).
    pub(crate) fn declare(
        m: &ast::Mission,
        overrides: &[(String, String)],
        out: &mut Vec<Diagnostic>,
    ) -> Self {
        let mut params: BTreeMap<String, (Quantity, Span, bool)> = BTreeMap::new();
        let mut order = Vec::new();
        for item in &m.items {
            if let Item::Param(p) = item {
                if let Some((_, first, _)) = params.get(p.name.node.as_str()) {
                    out.push(crate::codes::check::duplicate_param(
                        &p.name.node,
                        p.name.span,
                        *first,
                    ));
                    continue;
                }
                params.insert(
                    p.name.node.to_string(),
                    (p.default.clone(), p.name.span, false),
                );
                order.push(p.name.node.to_string());
            }
        }
        for (name, text) in overrides {
            let Some((value, decl, overridden)) = params.get_mut(name) else {
                out.push(crate::codes::check::unknown_override(
                    name,
                    &order,
                    m.name.span,
                ));
                continue;
            };
            let Some(mut q) = parse_quantity(text) else {
                out.push(crate::codes::check::bad_override(
                    crate::codes::check::BadOverride::NotAQuantity,
                    name,
                    text,
                    *decl,
                ));
                continue;
            };
            let (new_dim, old_dim) = (si_value(&q).map(|x| x.1), si_value(value).map(|x| x.1));
            if let (Some(a), Some(b)) = (new_dim, old_dim)
                && a != b
            {
                out.push(crate::codes::check::bad_override(
                    crate::codes::check::BadOverride::Dimension {
                        given: &a.to_string(),
                        declared: &b.to_string(),
                    },
                    name,
                    text,
                    *decl,
                ));
                continue;
            }
            // Labels of the value point at the declaration.
            q.span = value.span;
            if let Some(u) = &mut q.unit {
                u.span = value.unit.as_ref().map_or(value.span, |v| v.span);
            }
            *value = q;
            *overridden = true;
        }
        Params {
            params,
            order,
            searches: crate::suggest::Searches::new(),
        }
    }

    /// Every use of a parameter in `item` replaced by its value (an unknown one reported).
    pub(crate) fn substitute(&self, item: &mut Item, out: &mut Vec<Diagnostic>) {
        for q in item.quantities_mut() {
            substitute(q, &self.params, (&self.order, &self.searches), out);
        }
    }

    /// The parameters as resolved, in the order declared.
    pub(crate) fn resolved(&self) -> Vec<ir::Param> {
        self.order
            .iter()
            .filter_map(|name| {
                let (q, _, overridden) = self.params.get(name)?;
                Some(ir::Param {
                    name: name.clone(),
                    value: si_value(q).map_or(q.value, |x| x.0),
                    text: match &q.unit {
                        Some(u) => format!("{} {}", q.value, u.node),
                        None => q.value.to_string(),
                    },
                    overridden: *overridden,
                })
            })
            .collect()
    }
}

fn substitute(
    q: &mut Quantity,
    params: &BTreeMap<String, (Quantity, Span, bool)>,
    (order, searches): (&[String], &crate::suggest::Searches),
    out: &mut Vec<Diagnostic>,
) {
    let Some(name) = &q.param else {
        return;
    };
    match params.get(name.node.as_str()) {
        Some((value, _, _)) => {
            q.value = value.value;
            q.unit = value.unit.clone().map(|mut u| {
                u.span = q.span;
                u
            });
        }
        None => {
            out.push(crate::codes::check::unknown_param(
                &name.node,
                searches.allow(order),
                name.span,
            ));
            // Unresolved: the checks skip it (see `check::expect_dim`).
            q.value = f64::NAN;
            q.unit = None;
        }
    }
}
