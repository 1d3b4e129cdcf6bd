//! The constraints: their potentials, thresholds on the right side of each other, directions
//! and surfaces, and the constraints no task uses.

use super::{
    ctx::Ctx,
    quantities::{expect_dim, non_negative, non_negative_time},
};
use std::collections::BTreeMap;

use crate::{
    ast::{self, Cmp, Constraint, Mission},
    diag::Diagnostic,
    ir::Sensor,
    span::Span,
    units::{Dim, sensor_dim},
};

/// The constraints by name, each defined once; at most one `default`.
pub(crate) fn constraints<'m>(
    m: &'m Mission,
    out: &mut Vec<Diagnostic>,
) -> BTreeMap<&'m str, &'m Constraint> {
    let mut seen: BTreeMap<&str, &Constraint> = BTreeMap::new();
    let mut default: Option<Span> = None;
    for c in m.constraints() {
        if let Some(first) = seen.get(c.name.node.as_str()) {
            out.push(crate::codes::check::duplicate_name(
                crate::codes::check::Defined::Constraint,
                &c.name.node,
                c.name.span,
                first.name.span,
            ));
        } else {
            seen.insert(&c.name.node, c);
        }
        if let Some(d) = c.default {
            match default {
                Some(first) => out.push(crate::codes::check::duplicate_default(d, first)),
                None => default = Some(d),
            }
        }
        // `always` acts within its thresholds: it needs an activation threshold, and it is
        // not the one that acts when no other does.
        if let Some(a) = c.always {
            let activates = c
                .body
                .iter()
                .any(|s| matches!(s, ast::ConstraintStmt::Activate(_)));
            if !activates {
                out.push(crate::codes::check::always_without_threshold(
                    &c.name.node,
                    a,
                ));
            }
            if let Some(d) = c.default {
                out.push(crate::codes::check::always_default(&c.name.node, a, d));
            }
        }
    }
    seen
}

pub(crate) const POTENTIALS: [&str; 6] = [
    "obstacle_distance",
    "joint_limits",
    "manipulability",
    "impact_reduction",
    "tip_over",
    "slip",
];

/// The indicator a potential's thresholds compare (`None` for a name that is not one).
pub(crate) fn indicator_of(kind: &str) -> Option<Sensor> {
    Some(match kind {
        "obstacle_distance" => Sensor::Distance,
        "joint_limits" => Sensor::Margin,
        "manipulability" => Sensor::Manipulability,
        "impact_reduction" => Sensor::SurfaceDistance,
        "tip_over" => Sensor::TipMargin,
        "slip" => Sensor::SlipMargin,
        _ => return None,
    })
}

/// A constraint's potential, arguments, gain, thresholds (hysteresis) and blend time.
pub(crate) fn constraint(c: &Constraint, ctx: &Ctx<'_>, out: &mut Vec<Diagnostic>) {
    let p = &c.potential;
    let kind = p.kind.node.as_str();
    let bad_arg = |span: Span, msg: String, help: &str| {
        crate::codes::check::bad_argument(msg, span, help.to_string())
    };
    let Some(indicator) = indicator_of(kind) else {
        out.push(crate::codes::check::unknown_potential(
            kind,
            &POTENTIALS,
            p.kind.span,
        ));
        return;
    };
    match kind {
        "obstacle_distance" => {
            match p.args.as_slice() {
                [] => {}
                [ast::Arg::Name(n)] if n.node == "platform" || n.node == "arm" => {}
                [a, ..] => out.push(bad_arg(
                    arg_span(a),
                    "`obstacle_distance` takes the body to keep clear: `platform` or `arm`".into(),
                    "write `obstacle_distance(platform)`",
                )),
            }
            if !ctx.scene {
                out.push(crate::codes::check::no_scene(
                    crate::codes::check::NeedsScene::Avoidance,
                    p.span,
                ));
            }
        }
        "joint_limits" => {
            for a in &p.args {
                if let ast::Arg::Normal(d) = a {
                    out.push(bad_arg(
                        d.span(),
                        "`joint_limits` takes joint names".into(),
                        "write `joint_limits` (every arm joint) or `joint_limits(shoulder, elbow)`",
                    ));
                }
            }
        }
        "manipulability" => {
            if let Some(a) = p.args.first() {
                out.push(bad_arg(
                    arg_span(a),
                    "`manipulability` takes no argument".into(),
                    "write `manipulability`",
                ));
            }
        }
        "impact_reduction" => match p.args.as_slice() {
            [ast::Arg::Normal(d)] => direction(d, ctx, out),
            _ => out.push(bad_arg(
                p.span,
                "`impact_reduction` takes the surface normal to reduce the impact along".into(),
                "write `impact_reduction(normal(board))` or `impact_reduction(normal(1, 0))`",
            )),
        },
        "tip_over" | "slip" => {
            if let Some(a) = p.args.first() {
                out.push(bad_arg(
                    arg_span(a),
                    format!(
                        "`{kind}` takes no argument: it weighs the whole robot's centre of mass \
                         against the support polygon"
                    ),
                    &format!("write `{kind}`"),
                ));
            }
        }
        _ => {}
    }
    let mut seen: BTreeMap<&str, Span> = BTreeMap::new();
    let mut activate = None;
    let mut release = None;
    for st in &c.body {
        let (what, span) = match st {
            ast::ConstraintStmt::Gain(q) => ("gain", q.span),
            ast::ConstraintStmt::Blend(q) => ("blend", q.span),
            ast::ConstraintStmt::Takeover(t) => ("takeover", t.span),
            ast::ConstraintStmt::FilterGain(q) => ("filter_gain", q.span),
            ast::ConstraintStmt::Activate(t) => ("activate", t.span),
            ast::ConstraintStmt::Release(t) => ("release", t.span),
        };
        if let Some(&first) = seen.get(what) {
            out.push(crate::codes::check::duplicate_item(
                crate::codes::check::Twice::InConstraint {
                    what,
                    constraint: &c.name.node,
                },
                span,
                first,
            ));
            continue;
        }
        seen.insert(what, span);
        match st {
            ast::ConstraintStmt::Gain(q) => {
                // Zero switches the constraint off (e.g. `--set` on a parameter).
                non_negative(q, Dim::NONE, "the gain", out);
            }
            ast::ConstraintStmt::Blend(q) => {
                non_negative_time(q, "the blend time", out);
            }
            ast::ConstraintStmt::Takeover(t) => super::header::takeover(t, out),
            ast::ConstraintStmt::FilterGain(q) => {
                if let Some(v) = super::quantities::expect_dim(q, Dim::NONE, "the filter gain", out)
                    && !(v > 0.0 && v <= 1.0)
                {
                    out.push(crate::codes::check::out_of_range(
                        crate::codes::check::Range::FilterGain,
                        q.span,
                    ));
                }
            }
            ast::ConstraintStmt::Activate(t) | ast::ConstraintStmt::Release(t) => {
                let v = threshold(t, indicator, kind, out);
                if matches!(st, ast::ConstraintStmt::Activate(_)) {
                    activate = Some((t, v));
                } else {
                    release = Some((t, v));
                }
            }
        }
    }
    match (activate, release) {
        (Some((a, _)), None) => out.push(crate::codes::check::missing_release(
            &c.name.node,
            a.span,
            &a.sensor.node,
            opposite(a.cmp.node).as_str(),
        )),
        (None, Some((r, _))) => {
            out.push(crate::codes::check::missing_activate(&c.name.node, r.span))
        }
        (Some((a, Some(av))), Some((r, Some(rv)))) => {
            let a_below = matches!(a.cmp.node, Cmp::Lt | Cmp::Le);
            let r_above = matches!(r.cmp.node, Cmp::Gt | Cmp::Ge);
            if a_below != r_above || (a_below && rv <= av) || (!a_below && rv >= av) {
                let side = if a_below { "above" } else { "below" };
                let d = crate::codes::check::release_wrong_side(
                    r.span,
                    side,
                    a.span,
                    &a.sensor.node,
                    a.cmp.node.as_str(),
                    opposite(a.cmp.node).as_str(),
                    if a_below { ">" } else { "<" },
                );
                out.push(match hysteresis_fix(a, av, r, rv) {
                    Some(fix) => Diagnostic {
                        fix: Some(Box::new(fix)),
                        ..d
                    },
                    None => d,
                });
            }
        }
        _ => {}
    }
}

/// The edit that puts a constraint's thresholds the right way round, when one is certain: the
/// release compared the same way as the activation takes the opposite comparison (if its value
/// then lies on the right side), two values on the wrong sides are swapped. Equal values have
/// no fix (which way the gap should open is the user's choice).
fn hysteresis_fix(
    a: &ast::Comparison,
    av: f64,
    r: &ast::Comparison,
    rv: f64,
) -> Option<crate::diag::Fix> {
    use crate::diag::{Edit, EditText, Fix};
    let a_below = matches!(a.cmp.node, Cmp::Lt | Cmp::Le);
    let r_above = matches!(r.cmp.node, Cmp::Gt | Cmp::Ge);
    let past = |v: f64| if a_below { v > av } else { v < av };
    if a_below != r_above && past(rv) {
        let cmp = opposite(a.cmp.node).as_str();
        Some(Fix {
            title: format!("release when `{} {cmp} ...`", r.sensor.node),
            edits: vec![Edit {
                span: r.cmp.span,
                text: EditText::New(cmp.to_string()),
            }],
        })
    } else if a_below == r_above && rv != av && !past(rv) {
        Some(Fix {
            title: "swap the activation and release values".into(),
            edits: vec![
                Edit {
                    span: a.value.span,
                    text: EditText::Copy(r.value.span),
                },
                Edit {
                    span: r.value.span,
                    text: EditText::Copy(a.value.span),
                },
            ],
        })
    } else {
        None
    }
}

pub(crate) fn arg_span(a: &ast::Arg) -> Span {
    match a {
        ast::Arg::Name(n) => n.span,
        ast::Arg::Normal(d) => d.span(),
    }
}

pub(crate) fn opposite(c: Cmp) -> Cmp {
    match c {
        Cmp::Lt | Cmp::Le => Cmp::Gt,
        Cmp::Gt | Cmp::Ge => Cmp::Lt,
    }
}

/// A threshold compares the potential's own indicator; returns its SI value.
pub(crate) fn threshold(
    t: &ast::Comparison,
    indicator: Sensor,
    kind: &str,
    out: &mut Vec<Diagnostic>,
) -> Option<f64> {
    if t.sensor.node != indicator.name() {
        out.push(crate::codes::check::wrong_indicator(
            crate::codes::check::Indicator::Threshold {
                kind,
                indicator: indicator.name(),
                sensor: &t.sensor.node,
            },
            t.sensor.span,
        ));
        return None;
    }
    let dim = sensor_dim(indicator);
    if dim == Dim::NONE && t.value.unit.is_none() {
        return Some(t.value.value);
    }
    expect_dim(&t.value, dim, &format!("`{}`", indicator.name()), out)
}

/// A direction names a scene surface (which needs a scene) or is a non-zero vector of 2 or 3
/// plain numbers.
pub(crate) fn direction(d: &ast::Direction, ctx: &Ctx<'_>, out: &mut Vec<Diagnostic>) {
    match d {
        ast::Direction::Surface(s) => surface_needs_scene(s, ctx, out),
        ast::Direction::Vector(v, span) => {
            if !(2..=3).contains(&v.len()) {
                out.push(crate::codes::check::wrong_arity(
                    crate::codes::check::Arity::Normal { given: v.len() },
                    *span,
                ));
                return;
            }
            let mut norm = 0.0;
            for q in v {
                if let Some(x) = expect_dim(q, Dim::NONE, "a normal's component", out) {
                    norm += x * x;
                }
            }
            if norm == 0.0 {
                out.push(crate::codes::check::zero_normal(*span));
            }
        }
    }
}

pub(crate) fn surface_needs_scene(s: &ast::Ident, ctx: &Ctx<'_>, out: &mut Vec<Diagnostic>) {
    if !ctx.scene {
        out.push(crate::codes::check::no_scene(
            crate::codes::check::NeedsScene::Surface(&s.node),
            s.span,
        ));
    }
}

/// Constraints that can never be active: no activation threshold, not the default, used by no
/// task.
/// `used`: the constraints the tasks use.
pub(crate) fn unused_constraints(
    m: &Mission,
    used: &std::collections::HashSet<crate::name::Name, crate::name::FxBuild>,
    out: &mut Vec<Diagnostic>,
) {
    for c in m.constraints() {
        let activates = c
            .body
            .iter()
            .any(|s| matches!(s, ast::ConstraintStmt::Activate(_)));
        let used = used.contains(c.name.node.as_str());
        // An `always` constraint without a threshold has its own error.
        if !activates && c.default.is_none() && c.always.is_none() && !used {
            out.push(crate::codes::check::unused_constraint(
                &c.name.node,
                c.name.span,
            ));
        }
    }
}
