//! The header items: each at most once, required ones present, values in range; the
//! velocity-adaptation rule and the named choices (operational space, control, weighting).

use super::quantities::{expect_dim, non_negative_time, positive};
use std::collections::BTreeMap;

use crate::{
    ast::{self, Cmp, Item, Mission, Quantity},
    diag::Diagnostic,
    ir::{self},
    span::Span,
    suggest::closest,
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
            _ => continue,
        };
        match seen.get(what) {
            Some(&first) => out.push(
                Diagnostic::error(
                    "wmm::check::duplicate_item",
                    format!("`{what}` is given twice"),
                )
                .label(item.span(), "given again here")
                .label(first, "first given here")
                .help(format!("keep one `{what}` line")),
            ),
            None => {
                seen.insert(what, item.span());
            }
        }
    }
    // A line that failed to parse may have been the `robot` or `period` line: say nothing of
    // them missing until the file parses.
    if !seen.contains_key("robot") && !m.recovered {
        out.push(
            Diagnostic::error("wmm::check::missing_robot", "the mission names no robot")
                .label(m.name.span, "which robot runs this mission?")
                .help("add `robot \"../examples/robots/unicycle_2r.ron\"` (a path relative to the mission file)"),
        );
    }
    for item in &m.items {
        if let Item::Robot(f) | Item::Scene(f) = item
            && f.node.trim().is_empty()
        {
            out.push(
                Diagnostic::error("wmm::check::empty_path", "the file's path is empty")
                    .label(f.span, "no file named")
                    .help("write the path of the file, relative to the mission file"),
            );
        }
    }
    choice(m, "control", &["kinematic", "torque"], &[], out);
    choice(m, "weight", &["identity", "inertia"], &[], out);
    let spaces: Vec<&str> = ir::Operational::ALL.iter().map(|o| o.name()).collect();
    choice(m, "operational", &spaces, &[], out);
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
            out.push(
                Diagnostic::error(
                    "wmm::check::missing_period",
                    "the mission has no operational period",
                )
                .label(m.name.span, "how often does the controller run?")
                .help("add `period 10 ms` (the paper's operational loop runs every 10 to 20 ms)"),
            );
            None
        }
        Some(q) => positive(q, Dim::TIME, "the operational period", out),
    };
    if let Some(a) = actuator
        && let Some(a_s) = positive(a, Dim::TIME, "the actuator period", out)
        && let (Some(p_s), Some(p)) = (period_s, period)
    {
        if a_s > p_s {
            out.push(
                Diagnostic::error(
                    "wmm::check::actuator_slower",
                    "the actuator loop is slower than the operational loop",
                )
                .label(a.span, "actuator period")
                .label(p.span, "operational period")
                .help("the low-level velocity loop runs faster: e.g. `actuator period 5 ms` under `period 10 ms`"),
            );
        } else {
            let ratio = p_s / a_s;
            if (ratio - ratio.round()).abs() > 1e-6 {
                out.push(
                    Diagnostic::error(
                        "wmm::check::period_ratio",
                        "the operational period is not a whole number of actuator periods",
                    )
                    .label(p.span, format!("{ratio:.3} actuator periods"))
                    .label(a.span, "actuator period")
                    .help("choose periods whose ratio is a whole number, e.g. 10 ms and 5 ms"),
                );
            }
        }
    }
    for item in &m.items {
        match item {
            Item::Blend(q) => {
                non_negative_time(q, "the blend time", out);
            }
            Item::SlowDown(c) => slow_down(c, out),
            Item::AlphaMax(ast::AlphaMax::Value(q)) => {
                if let Some(v) = positive(q, Dim::NONE, "`alpha_max`", out)
                    && v > 1.0
                {
                    out.push(
                        Diagnostic::warning(
                            "wmm::check::out_of_range",
                            "`alpha_max` above 1 amplifies the redundancy term",
                        )
                        .label(q.span, "greater than 1")
                        .help("α_s scales the redundancy term; 1 applies it in full"),
                    );
                }
            }
            _ => {}
        }
    }
}

/// `slow_down when alpha < A`: the indicator is α_s, the threshold in (0, 1].
pub(crate) fn slow_down(c: &ast::Comparison, out: &mut Vec<Diagnostic>) {
    if c.sensor.node != "alpha" {
        out.push(
            Diagnostic::error(
                "wmm::check::wrong_indicator",
                format!("`slow_down` is decided by `alpha`, not `{}`", c.sensor.node),
            )
            .label(c.sensor.span, "not the redundancy scale")
            .help("write `slow_down when alpha < 0.2`"),
        );
        return;
    }
    if matches!(c.cmp.node, Cmp::Gt | Cmp::Ge) {
        out.push(
            Diagnostic::error(
                "wmm::check::wrong_direction",
                "the trajectory slows down when `alpha` is small, not large",
            )
            .label(c.cmp.span, "compare with `<`")
            .help("write `slow_down when alpha < 0.2`"),
        );
    }
    if let Some(v) = expect_dim(&c.value, Dim::NONE, "`alpha`", out)
        && !(v > 0.0 && v <= 1.0)
    {
        out.push(
            Diagnostic::error(
                "wmm::check::out_of_range",
                "the `alpha` threshold must be in (0, 1]",
            )
            .label(c.value.span, "out of range")
            .help("α_s lies in [0, α_s,max]; a threshold such as 0.2 is usual"),
        );
    }
}

/// A header item that names one of `allowed` (at most once); `planned` names are known to the
/// design but not available yet.
pub(crate) fn choice(
    m: &Mission,
    what: &str,
    allowed: &[&str],
    planned: &[&str],
    out: &mut Vec<Diagnostic>,
) {
    let given = m.items.iter().filter_map(|i| match (i, what) {
        (Item::Control(n), "control")
        | (Item::Weight(n), "weight")
        | (Item::Operational(n), "operational") => Some(n),
        _ => None,
    });
    let options = allowed
        .iter()
        .map(|a| format!("`{a}`"))
        .collect::<Vec<_>>()
        .join(", ");
    for n in given {
        let name = n.node.as_str();
        if allowed.contains(&name) {
            continue;
        }
        let d = if planned.contains(&name) {
            Diagnostic::error(
                "wmm::check::unsupported",
                format!("`{what} {name}` is not available in this version of wmm"),
            )
            .label(n.span, "not available yet")
            .help(format!("use {options}"))
        } else {
            let d = Diagnostic::error(
                "wmm::check::unknown_choice",
                format!("unknown {what} `{name}`"),
            )
            .label(n.span, format!("not a {what}"));
            match closest(name, allowed.iter().chain(planned).copied()) {
                Some(near) => d.help(format!("did you mean `{near}`?")),
                None => d.help(format!("write one of {options}")),
            }
        };
        out.push(d);
    }
}
