//! The header items: each at most once, required ones present, values in range; the
//! velocity-adaptation rule and the named choices (operational space, control, weighting).

use super::quantities::{expect_dim, non_negative_time, positive};
use std::collections::BTreeMap;

use crate::{
    ast::{self, Cmp, Item, Mission, Quantity},
    diag::Diagnostic,
    ir::{self},
    span::Span,
    units::Dim,
};

/// The header items: each at most once, required ones present, values in range.
pub(crate) fn header(m: &Mission, out: &mut Vec<Diagnostic>) {
    let mut seen: BTreeMap<&str, Span> = BTreeMap::new();
    for item in &m.items {
        let what = match item {
            Item::Robot(_) => "robot",
            Item::Scene(_) => "scene",
            Item::Period(_) => "period",
            Item::ActuatorPeriod(_) => "actuator period",
            Item::Control(_) => "control",
            Item::Weight(_) => "weight",
            Item::Operational(_) => "operational",
            Item::Blend(_) => "blend",
            Item::SlowDown(_) => "slow_down",
            Item::AlphaMax(_) => "alpha_max",
            Item::Takeover(_) => "takeover",
            Item::ContactAt(_) => "contact at",
            _ => continue,
        };
        match seen.get(what) {
            Some(&first) => out.push(crate::codes::check::duplicate_item(
                crate::codes::check::Twice::Item { what },
                item.span(),
                first,
            )),
            None => {
                seen.insert(what, item.span());
            }
        }
    }
    // A line that failed to parse may have been the `robot` or `period` line: say nothing of
    // them missing until the file parses.
    if !seen.contains_key("robot") && !m.recovered {
        out.push(crate::codes::check::missing_robot(m.name.span));
    }
    for item in &m.items {
        if let Item::Robot(f) | Item::Scene(f) = item
            && f.node.trim().is_empty()
        {
            out.push(crate::codes::check::empty_path(false, f.span));
        }
    }
    choice(m, "control", &["kinematic", "torque"], out);
    choice(m, "weight", &["identity", "inertia"], out);
    let spaces: Vec<&str> = ir::Operational::ALL.iter().map(|o| o.name()).collect();
    choice(m, "operational", &spaces, out);
    let first = |f: fn(&Item) -> Option<&Quantity>| m.items.iter().find_map(f);
    let period = first(|i| match i {
        Item::Period(q) => Some(q),
        _ => None,
    });
    let actuator = first(|i| match i {
        Item::ActuatorPeriod(q) => Some(q),
        _ => None,
    });
    let period_s = match period {
        None if m.recovered => None,
        None => {
            out.push(crate::codes::check::missing_period(m.name.span));
            None
        }
        Some(q) => positive(q, Dim::TIME, "the operational period", out),
    };
    if let Some(a) = actuator
        && let Some(a_s) = positive(a, Dim::TIME, "the actuator period", out)
        && let (Some(p_s), Some(p)) = (period_s, period)
    {
        if a_s > p_s {
            out.push(crate::codes::check::actuator_slower(a.span, p.span));
        } else {
            let ratio = p_s / a_s;
            if (ratio - ratio.round()).abs() > 1e-6 {
                out.push(crate::codes::check::period_ratio(p.span, ratio, a.span));
            }
        }
    }
    for item in &m.items {
        match item {
            Item::Blend(q) => {
                non_negative_time(q, "the blend time", out);
            }
            Item::SlowDown(c) => slow_down(c, out),
            Item::Takeover(t) => takeover(t, out),
            Item::ContactAt(q) => {
                positive(q, Dim::FORCE, "the contact threshold", out);
            }
            Item::AlphaMax(ast::AlphaMax::Value(q)) => {
                if let Some(v) = positive(q, Dim::NONE, "`alpha_max`", out)
                    && v > 1.0
                {
                    out.push(crate::codes::check::out_of_range(
                        crate::codes::check::Range::AlphaMax,
                        q.span,
                    ));
                }
            }
            _ => {}
        }
    }
}

/// A takeover rule: its margin (hysteresis bands, dimensionless) and dwell time are zero or
/// more.
pub(crate) fn takeover(t: &ast::Takeover, out: &mut Vec<Diagnostic>) {
    if let Some(m) = &t.margin {
        super::quantities::non_negative(m, Dim::NONE, "the takeover margin", out);
    }
    if let Some(d) = &t.dwell {
        non_negative_time(d, "the takeover dwell", out);
    }
}

/// `slow_down when alpha < A` or `slow_down when redundancy < R`: the indicator is α_s or the
/// redundancy ratio ‖c_red‖/‖c₀‖, the threshold in (0, 1].
pub(crate) fn slow_down(c: &ast::Comparison, out: &mut Vec<Diagnostic>) {
    if c.sensor.node != "alpha" && c.sensor.node != "redundancy" {
        out.push(crate::codes::check::wrong_indicator(
            crate::codes::check::Indicator::SlowDown {
                sensor: &c.sensor.node,
            },
            c.sensor.span,
        ));
        return;
    }
    if matches!(c.cmp.node, Cmp::Gt | Cmp::Ge) {
        out.push(crate::codes::check::wrong_direction(c.cmp.span));
    }
    if let Some(v) = expect_dim(&c.value, Dim::NONE, "the indicator", out)
        && !(v > 0.0 && v <= 1.0)
    {
        out.push(crate::codes::check::out_of_range(
            crate::codes::check::Range::AlphaThreshold,
            c.value.span,
        ));
    }
}

/// A header item that names one of `allowed` (at most once).
pub(crate) fn choice(m: &Mission, what: &str, allowed: &[&str], out: &mut Vec<Diagnostic>) {
    let given = m.items.iter().filter_map(|i| match (i, what) {
        (Item::Control(n), "control")
        | (Item::Weight(n), "weight")
        | (Item::Operational(n), "operational") => Some(n),
        _ => None,
    });
    let _options = allowed
        .iter()
        .map(|a| format!("`{a}`"))
        .collect::<Vec<_>>()
        .join(", ");
    for n in given {
        let name = n.node.as_str();
        if allowed.contains(&name) {
            continue;
        }
        out.push(crate::codes::check::unknown_choice(
            what, name, allowed, n.span,
        ));
    }
}
