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
    suggest::closest,
    units::{Dim, si_value},
};

pub(crate) fn task(t: &Task, ctx: &Ctx<'_>, out: &mut Vec<Diagnostic>) {
    let motions: Vec<&Statement> = t.body.iter().filter(|s| s.is_motion()).collect();
    for again in motions.iter().skip(1) {
        out.push(
            Diagnostic::error("wmm::check::duplicate_motion", "a task has one motion")
                .label(again.span(), "second motion")
                .label(motions[0].span(), "first motion")
                .help("split the motions into tasks chained by `on done -> NEXT`"),
        );
    }
    let motion = motions.first().copied();
    let mut pushes = Vec::new();
    let mut used: BTreeMap<&str, Span> = BTreeMap::new();
    let mut ignored: BTreeMap<&str, Span> = BTreeMap::new();
    for s in &t.body {
        match s {
            Statement::Move(mv) => move_stmt(mv, ctx, out),
            Statement::Teleop(tp) => {
                if tp.source.node.trim().is_empty() {
                    out.push(
                        Diagnostic::error("wmm::check::empty_path", "the input's path is empty")
                            .label(tp.source.span, "no file named")
                            .help("name the recorded input, relative to the mission file"),
                    );
                }
                positive(&tp.limits.vmax, Dim::VELOCITY, "`vmax`", out);
                positive(&tp.limits.amax, Dim::ACCELERATION, "`amax`", out);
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
                    positive(d, Dim::LENGTH, "the `within` distance", out);
                    surface_needs_scene(surface, ctx, out);
                }
            }
            Statement::Ignore(c) => {
                known_constraint(c, ctx, out);
                duplicate_in_task(&mut ignored, c, "ignored", out);
            }
            Statement::Hold(_) | Statement::Transition(_) => {}
        }
    }
    for (name, &span) in &ignored {
        if let Some(&u) = used.get(name) {
            out.push(
                Diagnostic::error(
                    "wmm::check::use_and_ignore",
                    format!("the constraint `{name}` is both used and ignored"),
                )
                .label(span, "ignored here")
                .label(u, "used here")
                .help("keep one of the two lines"),
            );
        }
    }
    for again in pushes.iter().skip(1) {
        out.push(
            Diagnostic::error(
                "wmm::check::duplicate_push",
                "a task has one force set-point",
            )
            .label(again.span, "second `push`")
            .label(pushes[0].span, "first `push`")
            .help("keep one `push` line"),
        );
    }
    if let Some(p) = pushes.first() {
        match motion {
            Some(Statement::Move(ast::Move {
                path: ast::Path::Tangent { surface, .. },
                ..
            })) if surface.node != p.surface.node => out.push(
                Diagnostic::error(
                    "wmm::check::surface_mismatch",
                    "the force and the tangential motion are on different surfaces",
                )
                .label(surface.span, "moves along this surface")
                .label(p.surface.span, "pushes on this one")
                .help("hybrid force/velocity control pushes on the surface it slides along"),
            ),
            Some(Statement::Move(ast::Move {
                path: ast::Path::Tangent { .. },
                ..
            }))
            | Some(Statement::Hold(_))
            | None => {}
            Some(other) => out.push(
                Diagnostic::error(
                    "wmm::check::push_with_free_motion",
                    "a `push` combines with a motion along the surface only",
                )
                .label(
                    other.span(),
                    "this motion would fight the force along the normal",
                )
                .label(p.span, "the force set-point")
                .help("write `move along tangent(SURFACE) by DISTANCE trapezoid(...)`, or `hold`"),
            ),
        }
    }
    let has_done_motion = matches!(motion, Some(Statement::Move(_) | Statement::Teleop(_)));
    let mut transitions = 0;
    let mut earlier: Vec<&ast::Transition> = Vec::new();
    let mut waits_for_force: Option<Span> = None;
    let mut has_timeout = false;
    for s in &t.body {
        let Statement::Transition(tr) = s else {
            continue;
        };
        transitions += 1;
        for atom in tr.guard.atoms() {
            match atom {
                // After a line of the task failed to parse, its motion may be the lost line.
                Guard::Done(span) if !has_done_motion && t.errors == 0 => out.push(
                    Diagnostic::error(
                        "wmm::check::done_without_motion",
                        format!(
                            "`done` in the task `{}`, which has no motion to finish",
                            t.name.node
                        ),
                    )
                    .label(*span, "never becomes true")
                    .help("add a `move to ...` line, or use `on elapsed > DURATION`"),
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
        if let Some(first) = earlier.iter().find(|e| shadows(e, tr)) {
            out.push(
                Diagnostic::warning(
                    "wmm::check::shadowed_guard",
                    "this transition can never fire",
                )
                .label(tr.guard.span(), "whenever this holds, the earlier guard holds")
                .label(first.guard.span(), "this one is tried first")
                .help("transitions are tried in the order written; put the narrower one first, or remove one"),
            );
        }
        earlier.push(tr);
        let target = tr.target.node.as_str();
        if !ctx.states.contains_key(target) {
            let mut d = Diagnostic::error(
                "wmm::check::unknown_task",
                format!("transition to an unknown state `{target}`"),
            )
            .label(tr.target.span, "no task or final state has this name");
            d = match closest(target, ctx.states.keys().copied()) {
                Some(near) => d.help(format!("did you mean `{near}`?")),
                None => d.help(format!(
                    "define `task {target} {{ ... }}` or `final {target}`, or name one of: {}",
                    ctx.states
                        .keys()
                        .map(|k| format!("`{k}`"))
                        .collect::<Vec<_>>()
                        .join(", ")
                )),
            };
            out.push(d);
        }
    }
    if let Some(span) = waits_for_force
        && !has_timeout
    {
        out.push(
            Diagnostic::warning(
                "wmm::check::force_wait_without_timeout",
                format!("the task `{}` waits for a force with no timeout", t.name.node),
            )
            .label(span, "if the contact never comes, the mission waits forever")
            .help("add `on elapsed > DURATION -> STATE` to leave the task if the contact does not come"),
        );
    }
    blend_fits(t, ctx, &used, out);
    // A task whose lines did not all parse may have lost its transitions: the syntax error says
    // enough.
    if transitions == 0 && t.errors == 0 {
        out.push(
            Diagnostic::error(
                "wmm::check::no_way_out",
                format!(
                    "the task `{}` has no transition: the mission would stay in it forever",
                    t.name.node
                ),
            )
            .label(t.name.span, "no way out of this task")
            .help("add `on done -> NEXT` or `on elapsed > DURATION -> NEXT`"),
        );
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
                out.push(
                    Diagnostic::error("wmm::check::not_positive", "the distance is zero")
                        .label(distance.span, "no motion")
                        .help("give a distance (negative to go the other way), or write `hold`"),
                );
            }
        }
    }
    positive(&mv.profile.vmax, Dim::VELOCITY, "`vmax`", out);
    positive(&mv.profile.amax, Dim::ACCELERATION, "`amax`", out);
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
        out.push(
            Diagnostic::error(
                "wmm::check::wrong_arity",
                format!(
                    "a point has {} coordinates in the `{}` operational space, not {}",
                    op.dim(),
                    op.name(),
                    p.coords.len()
                ),
            )
            .label(p.span, format!("{} coordinates", p.coords.len()))
            .help(format!(
                "write {example}, or change `operational` in the mission's header"
            )),
        );
        return;
    }
    for (k, q) in p.coords.iter().enumerate() {
        if k < op.lengths() {
            expect_dim(q, Dim::LENGTH, "a position coordinate", out);
        } else {
            expect_dim(q, Dim::ANGLE, "an orientation coordinate", out);
        }
    }
}

pub(crate) fn known_constraint(c: &ast::Ident, ctx: &Ctx<'_>, out: &mut Vec<Diagnostic>) {
    if ctx.constraints.contains_key(c.node.as_str()) {
        return;
    }
    let d = Diagnostic::error(
        "wmm::check::unknown_constraint",
        format!("unknown constraint `{}`", c.node),
    )
    .label(c.span, "no constraint has this name");
    out.push(match closest(&c.node, ctx.constraints.keys().copied()) {
        Some(near) => d.help(format!("did you mean `{near}`?")),
        None => d.help(format!(
            "declare it in the header: `constraint {} = manipulability`",
            c.node
        )),
    });
}

pub(crate) fn duplicate_in_task<'t>(
    seen: &mut BTreeMap<&'t str, Span>,
    c: &'t ast::Ident,
    what: &str,
    out: &mut Vec<Diagnostic>,
) {
    if let Some(&first) = seen.get(c.node.as_str()) {
        out.push(
            Diagnostic::warning(
                "wmm::check::duplicate_item",
                format!("the constraint `{}` is {what} twice", c.node),
            )
            .label(c.span, "again here")
            .label(first, "first here")
            .help("keep one line"),
        );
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
                    let hold = tr.hold.as_ref().and_then(si_value).map_or(0.0, |h| h.0);
                    si_value(&c.value).map(|(v, _)| (v + hold, c.span))
                }
                _ => None,
            },
            _ => None,
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

/// A blend that can start in the task (the mission's, or that of a constraint the task uses or
/// that can activate in it) is no longer than the task can last.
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
        if let Some(b) = c.body.iter().find_map(|s| match s {
            ast::ConstraintStmt::Blend(q) => si_value(q).map(|(v, _)| (v, q.span)),
            _ => None,
        }) {
            blends.push(b);
        }
    }
    if any_constraint && let Some(b) = ctx.blend {
        blends.push(b);
    }
    if let Some(&(b, span)) = blends
        .iter()
        .filter(|(b, _)| *b > bound)
        .max_by(|a, b| a.0.total_cmp(&b.0))
    {
        out.push(
            Diagnostic::warning(
                "wmm::check::blend_too_long",
                format!(
                    "a {b} s blend is longer than the task `{}` can last ({bound} s)",
                    t.name.node
                ),
            )
            .label(span, "blend time")
            .label(bound_span, "the task ends by this timeout")
            .help("shorten the blend, or give the task more time: a switch would never finish blending"),
        );
    }
}
