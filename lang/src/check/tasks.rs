//! The tasks: their statements (one motion, points of the operational space, the constraints
//! they use or ignore, pushes), their transitions, and blends that fit in them.

use super::{
    constraints::surface_needs_scene,
    ctx::Ctx,
    guards::{compare, shadows},
    quantities::{expect_dim, non_negative, positive},
};
use std::collections::{BTreeMap, BTreeSet};

use crate::{
    ast::{self, Cmp, Guard, Statement, Task},
    diag::Diagnostic,
    ir::{self},
    span::Span,
    units::{Dim, si_value},
};

pub(crate) fn task(t: &Task, ctx: &Ctx<'_>, out: &mut Vec<Diagnostic>) {
    let motions: Vec<&Statement> = t.body.iter().filter(|s| s.is_motion()).collect();
    if let Some((first, again)) = motions.split_first() {
        for again in again {
            out.push(crate::codes::check::duplicate_motion(
                again.span(),
                first.span(),
            ));
        }
    }
    let motion = motions.first().copied();
    let mut pushes = Vec::new();
    let mut used: BTreeMap<&str, Span> = BTreeMap::new();
    let mut ignored: BTreeMap<&str, Span> = BTreeMap::new();
    let mut carried: Option<Span> = None;
    for s in &t.body {
        match s {
            Statement::Move(mv) => move_stmt(mv, ctx, out),
            Statement::Teleop(tp) => {
                if tp.source.node.trim().is_empty() {
                    out.push(crate::codes::check::empty_path(true, tp.source.span));
                }
                positive(&tp.limits.vmax, Dim::VELOCITY, "`vmax`", out);
                positive(&tp.limits.amax, Dim::ACCELERATION, "`amax`", out);
                angular(&tp.limits, ctx, out);
            }
            Statement::Push(p) => {
                pushes.push(p);
                positive(&p.force, Dim::FORCE, "the force set-point", out);
                surface_needs_scene(&p.surface, ctx, out);
                if let Some(g) = &p.gains {
                    positive(&g.kp, Dim::NONE, "`kp`", out);
                    non_negative(&g.ki, Dim::NONE, "`ki`", out);
                }
            }
            Statement::Use(u) => {
                known_constraint(&u.constraint, ctx, out);
                duplicate_in_task(&mut used, &u.constraint, "used", out);
                if let Some((d, surface)) = &u.within {
                    let inner = positive(d, Dim::LENGTH, "the `within` distance", out);
                    surface_needs_scene(surface, ctx, out);
                    if let Some(r) = &u.release
                        && let Some(outer) = positive(r, Dim::LENGTH, "the `release` distance", out)
                        && inner.is_some_and(|inner| outer < inner)
                    {
                        out.push(crate::codes::check::use_release_inside(r.span, d.span));
                    }
                }
            }
            Statement::Ignore(c) => {
                known_constraint(c, ctx, out);
                duplicate_in_task(&mut ignored, c, "ignored", out);
            }
            Statement::Carry(c) => {
                if let Some(first) = carried {
                    out.push(crate::codes::check::duplicate_item(
                        crate::codes::check::Twice::Item { what: "carry" },
                        c.span,
                        first,
                    ));
                }
                carried.get_or_insert(c.span);
                if let Some(m) = &c.mass {
                    non_negative(m, Dim::MASS, "the payload's mass", out);
                }
                if let Some(p) = &c.at {
                    if p.coords.len() != 3 {
                        out.push(crate::codes::check::payload_point(p.coords.len(), p.span));
                    }
                    for q in &p.coords {
                        expect_dim(q, Dim::LENGTH, "the payload's centre of mass", out);
                    }
                }
            }
            Statement::Hold(_) | Statement::Transition(_) => {}
        }
    }
    for (name, &span) in &ignored {
        if let Some(&u) = used.get(name) {
            out.push(crate::codes::check::use_and_ignore(name, span, u));
        }
    }
    if let Some((first, again)) = pushes.split_first() {
        for again in again {
            out.push(crate::codes::check::duplicate_push(again.span, first.span));
        }
    }
    if let Some(p) = pushes.first() {
        match motion {
            Some(Statement::Move(mv)) if matches!(mv.path, ast::Path::Tangent { .. }) => {
                if let ast::Path::Tangent { surface, .. } = &mv.path
                    && surface.node != p.surface.node
                {
                    out.push(crate::codes::check::surface_mismatch(
                        surface.span,
                        p.surface.span,
                    ));
                }
            }
            Some(Statement::Hold(_)) | None => {}
            Some(other) => out.push(crate::codes::check::push_with_free_motion(
                other.span(),
                p.span,
            )),
        }
    }
    let has_done_motion = matches!(motion, Some(Statement::Move(_) | Statement::Teleop(_)));
    let mut transitions = 0;
    let mut earlier: Vec<(&ast::Transition, usize)> = Vec::new();
    let mut shadow_budget = super::guards::SHADOW_BUDGET;
    let mut waits_for_force: Option<Span> = None;
    let mut has_timeout = false;
    for s in &t.body {
        let Statement::Transition(tr) = s else {
            continue;
        };
        transitions += 1;
        let atoms = tr.guard.atoms();
        let size = atoms.len();
        for atom in atoms {
            match atom {
                // After a line of the task failed to parse, its motion may be the lost line.
                Guard::Done(span) if !has_done_motion && t.errors == 0 => out.push(
                    crate::codes::check::done_without_motion(&t.name.node, *span),
                ),
                Guard::Contact(span) => {
                    waits_for_force.get_or_insert(*span);
                }
                Guard::Compare(c) => {
                    compare(c, ctx, out);
                    match c.sensor.node.as_str() {
                        "force" => {
                            waits_for_force.get_or_insert(c.span);
                        }
                        "elapsed" => has_timeout = true,
                        _ => {}
                    }
                }
                Guard::Signal(c) if c.value.unit.is_some() => {
                    expect_dim(&c.value, Dim::NONE, "a signal's value", out);
                }
                _ => {}
            }
        }
        if let Some(hold) = &tr.hold {
            positive(hold, Dim::TIME, "the `for` duration", out);
        }
        if shadow_budget > 0 {
            let first = earlier.iter().find(|(e, e_size)| {
                shadow_budget =
                    shadow_budget.saturating_sub(super::guards::shadow_cost(*e_size, size));
                shadow_budget > 0 && shadows(e, tr, (*e_size, size))
            });
            if let Some((first, _)) = first {
                out.push(crate::codes::check::shadowed_guard(
                    tr.guard.span(),
                    first.guard.span(),
                ));
            }
            earlier.push((tr, size));
        }
        let target = tr.target.node.as_str();
        if !ctx.states.contains_key(target) {
            out.push(crate::codes::check::unknown_task(
                target,
                ctx.searches.allow(ctx.state_names()),
                tr.target.span,
            ));
        }
    }
    if let Some(span) = waits_for_force
        && !has_timeout
    {
        out.push(crate::codes::check::force_wait_without_timeout(
            &t.name.node,
            span,
        ));
    }
    blend_fits(t, ctx, &used, out);
    // A task whose lines did not all parse may have lost its transitions: the syntax error says
    // enough.
    if transitions == 0 && t.errors == 0 {
        out.push(crate::codes::check::no_way_out(&t.name.node, t.name.span));
    }
}

/// A motion's points have the operational space's coordinates; its profile is positive.
pub(crate) fn move_stmt(mv: &ast::Move, ctx: &Ctx<'_>, out: &mut Vec<Diagnostic>) {
    match &mv.path {
        ast::Path::To { via, target } => {
            for p in via.iter().chain(std::iter::once(target)) {
                point(p, ctx.operational, out);
            }
        }
        ast::Path::Tangent { surface, distance } => {
            surface_needs_scene(surface, ctx, out);
            if let Some(0.0) = expect_dim(distance, Dim::LENGTH, "the distance", out) {
                out.push(crate::codes::check::not_positive(None, distance.span));
            }
        }
    }
    positive(&mv.profile.vmax, Dim::VELOCITY, "`vmax`", out);
    positive(&mv.profile.amax, Dim::ACCELERATION, "`amax`", out);
    angular(&mv.profile, ctx, out);
}

/// The angular bounds of a profile: positive angular rates, in a space with an orientation.
fn angular(t: &ast::Trapezoid, ctx: &Ctx<'_>, out: &mut Vec<Diagnostic>) {
    let Some((wmax, wamax)) = t.angular.as_deref() else {
        return;
    };
    if !ctx.operational.has_orientation() {
        out.push(crate::codes::check::no_orientation(
            crate::codes::check::Orientation::Bound,
            ctx.operational.name(),
            wmax.span.to(wamax.span),
        ));
    }
    positive(wmax, Dim::ANGULAR_VELOCITY, "`wmax`", out);
    positive(wamax, Dim::ANGULAR_ACCELERATION, "`wamax`", out);
}

/// A point of the operational space: its lengths, then its angles.
pub(crate) fn point(p: &ast::Point, op: ir::Operational, out: &mut Vec<Diagnostic>) {
    if p.coords.len() != op.dim() {
        let example = match op {
            ir::Operational::Planar => "(X, Y)",
            ir::Operational::Position => "(X, Y, Z)",
            ir::Operational::PositionYaw => "(X, Y, Z, YAW)",
            ir::Operational::Pose => "(X, Y, Z, ROLL, PITCH, YAW)",
        };
        out.push(crate::codes::check::wrong_arity(
            crate::codes::check::Arity::Point {
                space: op.name(),
                dim: op.dim(),
                given: p.coords.len(),
                example,
            },
            p.span,
        ));
        return;
    }
    for (k, q) in p.coords.iter().enumerate() {
        if k < op.lengths() {
            expect_dim(q, Dim::LENGTH, "a position coordinate", out);
            continue;
        }
        let Some(v) = expect_dim(q, Dim::ANGLE, "an orientation coordinate", out) else {
            continue;
        };
        let (name, limit_deg) = match (op, k) {
            (ir::Operational::Pose, 3) => ("roll", 180.0),
            (ir::Operational::Pose, 4) => ("pitch", 90.0),
            _ => ("yaw", 180.0),
        };
        if v.abs() > f64::to_radians(limit_deg) + 1e-9 {
            out.push(crate::codes::check::out_of_range(
                crate::codes::check::Range::Angle { name, limit_deg },
                q.span,
            ));
        }
    }
}

pub(crate) fn known_constraint(c: &ast::Ident, ctx: &Ctx<'_>, out: &mut Vec<Diagnostic>) {
    if ctx.constraints.contains_key(c.node.as_str()) {
        return;
    }
    out.push(crate::codes::check::unknown_constraint(
        &c.node,
        ctx.searches.allow(&ctx.constraint_names[..]),
        c.span,
    ));
}

pub(crate) fn duplicate_in_task<'t>(
    seen: &mut BTreeMap<&'t str, Span>,
    c: &'t ast::Ident,
    what: &str,
    out: &mut Vec<Diagnostic>,
) {
    if let Some(&first) = seen.get(c.node.as_str()) {
        out.push(crate::codes::check::duplicate_item(
            crate::codes::check::Twice::InTask {
                what,
                constraint: &c.node,
            },
            c.span,
            first,
        ));
    } else {
        seen.insert(&c.node, c.span);
    }
}

/// The longest a task can last, if an unconditional timeout bounds it: the smallest `elapsed >
/// T` (plus its `for`) among its transitions, and where it is written.
pub(crate) fn task_bound(t: &Task) -> Option<(f64, Span)> {
    t.body
        .iter()
        .filter_map(|s| match s {
            Statement::Transition(tr) => match &tr.guard {
                Guard::Compare(c)
                    if c.sensor.node == "elapsed" && matches!(c.cmp.node, Cmp::Gt | Cmp::Ge) =>
                {
                    let hold = tr.hold.as_deref().and_then(si_value).map_or(0.0, |h| h.0);
                    si_value(&c.value).map(|(v, _)| (v + hold, c.span))
                }
                _ => None,
            },
            _ => None,
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

/// A blend that can start in the task (the mission's, or that of a constraint the task uses or
/// that can activate in it) is no longer than the task can last; nor is a takeover dwell.
pub(crate) fn blend_fits(
    t: &Task,
    ctx: &Ctx<'_>,
    used: &BTreeMap<&str, Span>,
    out: &mut Vec<Diagnostic>,
) {
    let Some((bound, bound_span)) = task_bound(t) else {
        return;
    };
    let ignored: BTreeSet<&str> = t
        .body
        .iter()
        .filter_map(|s| match s {
            Statement::Ignore(c) => Some(c.node.as_str()),
            _ => None,
        })
        .collect();
    let mut blends: Vec<(f64, Span)> = Vec::new();
    let mut dwells: Vec<(f64, Span)> = Vec::new();
    let mut any_constraint = false;
    for (name, c) in &ctx.constraints {
        if ignored.contains(name) {
            continue;
        }
        let can_activate = c.default.is_some()
            || used.contains_key(name)
            || c.body
                .iter()
                .any(|s| matches!(s, ast::ConstraintStmt::Activate(_)));
        if !can_activate {
            continue;
        }
        any_constraint = true;
        blends.extend(timed(c, |s| match s {
            ast::ConstraintStmt::Blend(q) => Some(q),
            _ => None,
        }));
        dwells.extend(timed(c, |s| match s {
            ast::ConstraintStmt::Takeover(ast::Takeover { dwell: Some(q), .. }) => Some(q),
            _ => None,
        }));
    }
    if any_constraint {
        blends.extend(ctx.blend);
        dwells.extend(ctx.dwell);
    }
    let task = &t.name.node;
    if let Some((d, span)) = longest_beyond(&dwells, bound) {
        out.push(crate::codes::check::dwell_too_long(
            d, bound, task, span, bound_span,
        ));
    }
    if let Some((b, span)) = longest_beyond(&blends, bound) {
        out.push(crate::codes::check::blend_too_long(
            b, bound, task, span, bound_span,
        ));
    }
}

/// The time (s) and place of the constraint's statement that `pick` finds, if any.
fn timed(
    c: &ast::Constraint,
    pick: impl Fn(&ast::ConstraintStmt) -> Option<&ast::Quantity>,
) -> Option<(f64, Span)> {
    c.body
        .iter()
        .find_map(pick)
        .and_then(|q| si_value(q).map(|(v, _)| (v, q.span)))
}

/// The longest of `times` beyond `bound`, if one is.
fn longest_beyond(times: &[(f64, Span)], bound: f64) -> Option<(f64, Span)> {
    times
        .iter()
        .filter(|(v, _)| *v > bound)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .copied()
}
