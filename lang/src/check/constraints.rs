//! The constraints: their potentials, thresholds on the right side of each other, directions
//! and surfaces, and the constraints no task uses.

use super::{
    ctx::Ctx,
    quantities::{expect_dim, non_negative, non_negative_time},
};
use std::collections::BTreeMap;

use crate::{
    ast::{self, Cmp, Constraint, Mission, Statement},
    diag::Diagnostic,
    ir::Sensor,
    span::Span,
    suggest::closest,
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
            out.push(
                Diagnostic::error(
                    "wmm::check::duplicate_name",
                    format!("the constraint `{}` is defined twice", c.name.node),
                )
                .label(c.name.span, "defined again here")
                .label(first.name.span, "first defined here")
                .help("rename one of them"),
            );
        } else {
            seen.insert(&c.name.node, c);
        }
        if let Some(d) = c.default {
            match default {
                Some(first) => out.push(
                    Diagnostic::error(
                        "wmm::check::duplicate_default",
                        "two constraints are marked `default`",
                    )
                    .label(d, "second default")
                    .label(first, "first default")
                    .help("one constraint is active when none is critical: keep one `default`"),
                ),
                None => default = Some(d),
            }
        }
    }
    seen
}

pub(crate) const POTENTIALS: [&str; 4] = [
    "obstacle_distance",
    "joint_limits",
    "manipulability",
    "impact_reduction",
];

/// A constraint's potential, arguments, gain, thresholds (hysteresis) and blend time.
pub(crate) fn constraint(c: &Constraint, ctx: &Ctx<'_>, out: &mut Vec<Diagnostic>) {
    let p = &c.potential;
    let kind = p.kind.node.as_str();
    let bad_arg = |span: Span, msg: String, help: &str| {
        Diagnostic::error("wmm::check::bad_argument", msg)
            .label(span, "here")
            .help(help.to_string())
    };
    let indicator = match kind {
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
                out.push(
                    Diagnostic::warning(
                        "wmm::check::no_scene",
                        "obstacle avoidance without a scene: there are no obstacles to avoid",
                    )
                    .label(p.span, "never critical")
                    .help("add `scene \"FILE\"` naming the obstacles"),
                );
            }
            Sensor::Distance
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
            Sensor::Margin
        }
        "manipulability" => {
            if let Some(a) = p.args.first() {
                out.push(bad_arg(
                    arg_span(a),
                    "`manipulability` takes no argument".into(),
                    "write `manipulability`",
                ));
            }
            Sensor::Manipulability
        }
        "impact_reduction" => {
            match p.args.as_slice() {
                [ast::Arg::Normal(d)] => direction(d, ctx, out),
                _ => out.push(bad_arg(
                    p.span,
                    "`impact_reduction` takes the surface normal to reduce the impact along".into(),
                    "write `impact_reduction(normal(board))` or `impact_reduction(normal(1, 0))`",
                )),
            }
            Sensor::SurfaceDistance
        }
        _ => {
            let d = Diagnostic::error(
                "wmm::check::unknown_potential",
                format!("unknown potential `{kind}`"),
            )
            .label(p.kind.span, "not a potential wmm knows");
            out.push(match closest(kind, POTENTIALS.iter().copied()) {
                Some(near) => d.help(format!("did you mean `{near}`?")),
                None => d.help(format!(
                    "the potentials are {}",
                    POTENTIALS
                        .iter()
                        .map(|p| format!("`{p}`"))
                        .collect::<Vec<_>>()
                        .join(", ")
                )),
            });
            return;
        }
    };
    let mut seen: BTreeMap<&str, Span> = BTreeMap::new();
    let mut activate = None;
    let mut release = None;
    for st in &c.body {
        let (what, span) = match st {
            ast::ConstraintStmt::Gain(q) => ("gain", q.span),
            ast::ConstraintStmt::Blend(q) => ("blend", q.span),
            ast::ConstraintStmt::Activate(t) => ("activate", t.span),
            ast::ConstraintStmt::Release(t) => ("release", t.span),
        };
        if let Some(&first) = seen.get(what) {
            out.push(
                Diagnostic::error(
                    "wmm::check::duplicate_item",
                    format!(
                        "`{what}` is given twice in the constraint `{}`",
                        c.name.node
                    ),
                )
                .label(span, "given again here")
                .label(first, "first given here")
                .help(format!("keep one `{what}` line")),
            );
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
        (Some((a, _)), None) => out.push(
            Diagnostic::error(
                "wmm::check::missing_release",
                format!(
                    "the constraint `{}` activates but never releases",
                    c.name.node
                ),
            )
            .label(a.span, "activation threshold")
            .help(format!(
                "add a release threshold on the other side, e.g. `release when {} {} ...`: the \
                 gap between the two (hysteresis) keeps the arbitration from chattering",
                a.sensor.node,
                opposite(a.cmp.node).as_str()
            )),
        ),
        (None, Some((r, _))) => out.push(
            Diagnostic::error(
                "wmm::check::missing_activate",
                format!(
                    "the constraint `{}` releases but never activates",
                    c.name.node
                ),
            )
            .label(r.span, "release threshold")
            .help("add `activate when ...` on the critical side of the release threshold"),
        ),
        (Some((a, Some(av))), Some((r, Some(rv)))) => {
            let a_below = matches!(a.cmp.node, Cmp::Lt | Cmp::Le);
            let r_above = matches!(r.cmp.node, Cmp::Gt | Cmp::Ge);
            if a_below != r_above || (a_below && rv <= av) || (!a_below && rv >= av) {
                let side = if a_below { "above" } else { "below" };
                out.push(
                    Diagnostic::error(
                        "wmm::check::release_wrong_side",
                        "the release threshold is on the wrong side of the activation threshold",
                    )
                    .label(r.span, format!("must release {side} the activation value"))
                    .label(a.span, "activation")
                    .help(format!(
                        "activating when `{} {} X` needs `release when {} {} Y` with Y {} X \
                         (hysteresis)",
                        a.sensor.node,
                        a.cmp.node.as_str(),
                        a.sensor.node,
                        opposite(a.cmp.node).as_str(),
                        if a_below { ">" } else { "<" }
                    )),
                );
            }
        }
        _ => {}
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
        out.push(
            Diagnostic::error(
                "wmm::check::wrong_indicator",
                format!(
                    "`{kind}` is measured by `{}`, not `{}`",
                    indicator.name(),
                    t.sensor.node
                ),
            )
            .label(t.sensor.span, "not this potential's indicator")
            .help(format!("compare `{}`", indicator.name())),
        );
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
                out.push(
                    Diagnostic::error(
                        "wmm::check::wrong_arity",
                        format!("a normal has 2 or 3 components, not {}", v.len()),
                    )
                    .label(*span, "here")
                    .help("write `normal(1, 0)` or `normal(1, 0, 0)`"),
                );
                return;
            }
            let mut norm = 0.0;
            for q in v {
                if let Some(x) = expect_dim(q, Dim::NONE, "a normal's component", out) {
                    norm += x * x;
                }
            }
            if norm == 0.0 {
                out.push(
                    Diagnostic::error("wmm::check::zero_normal", "the normal is zero")
                        .label(*span, "no direction")
                        .help("give a non-zero direction; it is normalised"),
                );
            }
        }
    }
}

pub(crate) fn surface_needs_scene(s: &ast::Ident, ctx: &Ctx<'_>, out: &mut Vec<Diagnostic>) {
    if !ctx.scene {
        out.push(
            Diagnostic::error(
                "wmm::check::no_scene",
                format!("the surface `{}` needs a scene", s.node),
            )
            .label(s.span, "surfaces are defined in the scene file")
            .help("add `scene \"../examples/scenes/board.ron\"` to the mission's header"),
        );
    }
}

/// Constraints that can never be active: no activation threshold, not the default, used by no
/// task.
pub(crate) fn unused_constraints(m: &Mission, out: &mut Vec<Diagnostic>) {
    for c in m.constraints() {
        let activates = c
            .body
            .iter()
            .any(|s| matches!(s, ast::ConstraintStmt::Activate(_)));
        let used = m.tasks().any(|t| {
            t.body
                .iter()
                .any(|s| matches!(s, Statement::Use(u) if u.constraint.node == c.name.node))
        });
        if !activates && c.default.is_none() && !used {
            out.push(
                Diagnostic::warning(
                    "wmm::check::unused_constraint",
                    format!("the constraint `{}` can never be active", c.name.node),
                )
                .label(c.name.span, "no activation threshold, not the default, used by no task")
                .help("add `activate when ...`/`release when ...`, mark it `default`, or `use` it in a task"),
            );
        }
    }
}
