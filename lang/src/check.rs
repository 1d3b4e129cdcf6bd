//! Semantic checks on a parsed mission: required header items, name resolution,
//! reachability, units.
//!
//! Checks never stop at the first problem; each pushes into the diagnostics list, in source
//! order of the first label.

use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet};

use crate::{
    ast::{self, Cmp, Constraint, Guard, Item, Mission, Quantity, Statement, Task},
    diag::Diagnostic,
    ir::{self, Sensor},
    span::Span,
    units::{self, Dim},
};

/// Every diagnostic for `file` (none when the mission did not parse: the parser said why).
pub fn check(file: &crate::ast::File) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    if let Some(m) = &file.mission {
        check_mission(m, &mut out);
    }
    out.sort_by_key(|d| d.labels.first().map_or(0, |l| l.span.start));
    out
}

fn check_mission(m: &Mission, out: &mut Vec<Diagnostic>) {
    header(m, out);
    let states = state_names(m, out);
    if m.tasks().next().is_none() && !m.recovered {
        out.push(
            Diagnostic::error("wmm::check::no_task", "the mission has no task")
                .label(m.name.span, "this mission")
                .help("add `task NAME { ... }`; the first task is where the mission starts"),
        );
    }
    if m.finals().next().is_none() {
        out.push(
            Diagnostic::error(
                "wmm::check::no_final_state",
                "the mission has no final state",
            )
            .label(m.name.span, "this mission never ends")
            .help("add `final finish` (success) or `final abort failure`, and transitions to it"),
        );
    }
    let ctx = Ctx {
        states,
        constraints: constraints(m, out),
        operational: operational(m),
        scene: m.items.iter().any(|i| matches!(i, Item::Scene(_))),
        blend: m.items.iter().find_map(|i| match i {
            Item::Blend(q) => si_value(q).map(|(v, _)| (v, q.span)),
            _ => None,
        }),
    };
    for c in m.constraints() {
        constraint(c, &ctx, out);
    }
    for t in m.tasks() {
        task(t, &ctx, out);
    }
    unused_constraints(m, out);
    // After a syntax error, a missing transition would make every state after it unreachable:
    // report reachability only for a mission that parsed whole.
    if !m.recovered {
        reachability(m, out);
    }
}

/// What the checks of one task need to know of the mission.
struct Ctx<'m> {
    states: BTreeMap<&'m str, Span>,
    constraints: BTreeMap<&'m str, &'m Constraint>,
    operational: ir::Operational,
    scene: bool,
    /// The mission's `blend`, s, and where it is written.
    blend: Option<(f64, Span)>,
}

/// The operational space the mission declares (planar when absent or unknown: reported by
/// [`choice`]).
pub fn operational(m: &Mission) -> ir::Operational {
    m.items
        .iter()
        .find_map(|i| match i {
            Item::Operational(n) => ir::Operational::ALL
                .iter()
                .find(|o| o.name() == n.node)
                .copied(),
            _ => None,
        })
        .unwrap_or_default()
}

/// The header items: each at most once, required ones present, values in range.
fn header(m: &Mission, out: &mut Vec<Diagnostic>) {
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
fn slow_down(c: &ast::Comparison, out: &mut Vec<Diagnostic>) {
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

/// The constraints by name, each defined once; at most one `default`.
fn constraints<'m>(m: &'m Mission, out: &mut Vec<Diagnostic>) -> BTreeMap<&'m str, &'m Constraint> {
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

const POTENTIALS: [&str; 4] = [
    "obstacle_distance",
    "joint_limits",
    "manipulability",
    "impact_reduction",
];

/// A constraint's potential, arguments, gain, thresholds (hysteresis) and blend time.
fn constraint(c: &Constraint, ctx: &Ctx<'_>, out: &mut Vec<Diagnostic>) {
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

fn arg_span(a: &ast::Arg) -> Span {
    match a {
        ast::Arg::Name(n) => n.span,
        ast::Arg::Normal(d) => d.span(),
    }
}

fn opposite(c: Cmp) -> Cmp {
    match c {
        Cmp::Lt | Cmp::Le => Cmp::Gt,
        Cmp::Gt | Cmp::Ge => Cmp::Lt,
    }
}

/// A threshold compares the potential's own indicator; returns its SI value.
fn threshold(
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
fn direction(d: &ast::Direction, ctx: &Ctx<'_>, out: &mut Vec<Diagnostic>) {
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

fn surface_needs_scene(s: &ast::Ident, ctx: &Ctx<'_>, out: &mut Vec<Diagnostic>) {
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
fn unused_constraints(m: &Mission, out: &mut Vec<Diagnostic>) {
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

/// A header item that names one of `allowed` (at most once); `planned` names are known to the
/// design but not available yet.
fn choice(m: &Mission, what: &str, allowed: &[&str], planned: &[&str], out: &mut Vec<Diagnostic>) {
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

/// Task and final state names, each defined once.
fn state_names<'m>(m: &'m Mission, out: &mut Vec<Diagnostic>) -> BTreeMap<&'m str, Span> {
    let mut seen: BTreeMap<&str, Span> = BTreeMap::new();
    let names = m.items.iter().filter_map(|i| match i {
        Item::Task(t) => Some(&t.name),
        Item::Final(f) => Some(&f.name),
        _ => None,
    });
    for name in names {
        if let Some(&first) = seen.get(name.node.as_str()) {
            out.push(
                Diagnostic::error(
                    "wmm::check::duplicate_name",
                    format!("the state `{}` is defined twice", name.node),
                )
                .label(name.span, "defined again here")
                .label(first, "first defined here")
                .help("rename one of them; transitions name states, so names must be unique"),
            );
        } else {
            seen.insert(&name.node, name.span);
        }
    }
    seen
}

fn task(t: &Task, ctx: &Ctx<'_>, out: &mut Vec<Diagnostic>) {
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
fn move_stmt(mv: &ast::Move, ctx: &Ctx<'_>, out: &mut Vec<Diagnostic>) {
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
fn point(p: &ast::Point, op: ir::Operational, out: &mut Vec<Diagnostic>) {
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

fn known_constraint(c: &ast::Ident, ctx: &Ctx<'_>, out: &mut Vec<Diagnostic>) {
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

fn duplicate_in_task<'t>(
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
fn task_bound(t: &Task) -> Option<(f64, Span)> {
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
fn blend_fits(t: &Task, ctx: &Ctx<'_>, used: &BTreeMap<&str, Span>, out: &mut Vec<Diagnostic>) {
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

/// Pairs of atoms beyond which [`shadows`] only recognises identical guards.
const IMPLIES_LIMIT: usize = 1024;

/// Whether the later transition can never fire because the earlier one always fires first:
/// its guard implies the earlier one's and it waits at least as long.
fn shadows(earlier: &ast::Transition, later: &ast::Transition) -> bool {
    let hold = |t: &ast::Transition| t.hold.as_ref().and_then(si_value).map_or(0.0, |h| h.0);
    if hold(later) < hold(earlier) {
        return false;
    }
    // The structural test compares sub-guards pairwise: keep it to guards of a sensible size
    // (beyond, only identical guards are recognised), so that no input makes it quadratic.
    if later.guard.atoms().len() * earlier.guard.atoms().len() > IMPLIES_LIMIT {
        return guard_key(&later.guard) == guard_key(&earlier.guard);
    }
    implies(&later.guard, &earlier.guard)
}

/// A sufficient test that `a` implies `b` (whenever `a` holds, `b` does), by structure: an
/// atom implies itself or a wider comparison of the same sensor; `not x` implies `not y` when
/// `y` implies `x`. Depth is bounded by the parser's nesting limit.
fn implies(a: &Guard, b: &Guard) -> bool {
    match (a, b) {
        (_, Guard::Or(v)) if v.iter().any(|x| implies(a, x)) => true,
        (Guard::And(v), _) if v.iter().any(|x| implies(x, b)) => true,
        (_, Guard::And(v)) => v.iter().all(|x| implies(a, x)),
        (Guard::Or(v), _) => v.iter().all(|x| implies(x, b)),
        (Guard::Not(x, _), Guard::Not(y, _)) => implies(y, x),
        (Guard::Done(_), Guard::Done(_)) | (Guard::Contact(_), Guard::Contact(_)) => true,
        (Guard::Compare(x), Guard::Compare(y)) | (Guard::Signal(x), Guard::Signal(y))
            if x.sensor.node == y.sensor.node =>
        {
            let (Some((xv, _)), Some((yv, _))) = (si_value(&x.value), si_value(&y.value)) else {
                return false;
            };
            // x's set within y's set.
            match (x.cmp.node, y.cmp.node) {
                (Cmp::Gt, Cmp::Gt) | (Cmp::Ge, Cmp::Ge) | (Cmp::Gt, Cmp::Ge) => xv >= yv,
                (Cmp::Ge, Cmp::Gt) => xv > yv,
                (Cmp::Lt, Cmp::Lt) | (Cmp::Le, Cmp::Le) | (Cmp::Lt, Cmp::Le) => xv <= yv,
                (Cmp::Le, Cmp::Lt) => xv < yv,
                _ => false,
            }
        }
        _ => false,
    }
}

/// A comparison's sensor exists and its value has the sensor's dimension.
fn compare(c: &ast::Comparison, ctx: &Ctx<'_>, out: &mut Vec<Diagnostic>) {
    let (sensor, value) = (&c.sensor, &c.value);
    let Some(s) = Sensor::ALL.iter().find(|s| s.name() == sensor.node) else {
        let names = Sensor::ALL.iter().map(|s| s.name());
        let d = Diagnostic::error(
            "wmm::check::unknown_sensor",
            format!("unknown sensor `{}`", sensor.node),
        )
        .label(sensor.span, "no such sensor");
        out.push(match closest(&sensor.node, names.clone()) {
            Some(near) => d.help(format!("did you mean `{near}`?")),
            None => d.help(format!(
                "guards read: {}, `done`, `contact` and `signal NAME`",
                names
                    .map(|n| format!("`{n}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )),
        });
        return;
    };
    if matches!(s, Sensor::Distance | Sensor::SurfaceDistance) && !ctx.scene {
        out.push(
            Diagnostic::error(
                "wmm::check::no_scene",
                format!(
                    "`{}` is measured in a scene, and the mission has none",
                    s.name()
                ),
            )
            .label(sensor.span, "nothing to measure")
            .help("add `scene \"FILE\"` to the mission's header"),
        );
    }
    let dim = sensor_dim(*s);
    if dim == Dim::NONE && value.unit.is_none() {
        return;
    }
    let what = format!("`{}`", s.name());
    if let Some(v) = expect_dim(value, dim, &what, out)
        && *s == Sensor::Elapsed
        && v < 0.0
    {
        out.push(
            Diagnostic::error(
                "wmm::check::negative_time",
                "elapsed time is never negative",
            )
            .label(value.span, "a negative duration")
            .help("compare against a duration of zero or more"),
        );
    }
}

/// The dimension of a sensor's values.
pub fn sensor_dim(s: Sensor) -> Dim {
    match s {
        Sensor::Elapsed => Dim::TIME,
        Sensor::Error | Sensor::Distance | Sensor::SurfaceDistance => Dim::LENGTH,
        Sensor::Manipulability | Sensor::Alpha => Dim::NONE,
        Sensor::Force => Dim::FORCE,
        Sensor::Margin => Dim::ANGLE,
    }
}

/// The guard in canonical text (single spaces, values in SI), to compare guards.
fn guard_key(g: &Guard) -> String {
    crate::lower::guard_text(g, true)
}

/// States no transition leads to, starting from the first task.
fn reachability(m: &Mission, out: &mut Vec<Diagnostic>) {
    // Hashed: the order of these sets never reaches the output.
    let tasks: HashMap<&str, &Task> = m.tasks().map(|t| (t.name.node.as_str(), t)).collect();
    let Some(first) = m.tasks().next() else {
        return;
    };
    let mut reached = HashSet::from([first.name.node.as_str()]);
    let mut stack = vec![first];
    while let Some(t) = stack.pop() {
        for s in &t.body {
            if let Statement::Transition(tr) = s
                && reached.insert(tr.target.node.as_str())
                && let Some(next) = tasks.get(tr.target.node.as_str())
            {
                stack.push(next);
            }
        }
    }
    let all = m.items.iter().filter_map(|i| match i {
        Item::Task(t) => Some(&t.name),
        Item::Final(f) => Some(&f.name),
        _ => None,
    });
    let mut reported = HashSet::new();
    for name in all {
        if !reached.contains(name.node.as_str()) && reported.insert(name.node.as_str()) {
            out.push(
                Diagnostic::warning(
                    "wmm::check::unreachable",
                    format!("the state `{}` is never reached", name.node),
                )
                .label(name.span, "no transition leads here")
                .help(format!(
                    "the mission starts at `{}`; add a transition `-> {}` or remove this state",
                    first.name.node, name.node
                )),
            );
        }
    }
}

/// The value in SI units and its dimension; `None` if the unit is unknown.
pub fn si_value(q: &Quantity) -> Option<(f64, Dim)> {
    match &q.unit {
        None => Some((q.value, Dim::NONE)),
        Some(u) => units::lookup(&u.node).map(|u| (q.value * u.to_si, u.dim)),
    }
}

/// Checks that `q` has dimension `dim`; returns its SI value when it does.
fn expect_dim(q: &Quantity, dim: Dim, what: &str, out: &mut Vec<Diagnostic>) -> Option<f64> {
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
fn non_negative_time(q: &Quantity, what: &str, out: &mut Vec<Diagnostic>) -> Option<f64> {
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
fn non_negative(q: &Quantity, dim: Dim, what: &str, out: &mut Vec<Diagnostic>) -> Option<f64> {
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
fn positive(q: &Quantity, dim: Dim, what: &str, out: &mut Vec<Diagnostic>) -> Option<f64> {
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

/// The candidate nearest to `name` by edit distance, if it is near enough to be a typo.
pub fn closest<'c>(name: &str, candidates: impl Iterator<Item = &'c str>) -> Option<&'c str> {
    let limit = (name.chars().count() / 3).max(1);
    candidates
        .map(|c| (edit_distance(name, c), c))
        .filter(|&(d, _)| d <= limit)
        .min_by_key(|&(d, _)| d)
        .map(|(_, c)| c)
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diag = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let next = (diag + usize::from(ca != *cb))
                .min(row[j] + 1)
                .min(row[j + 1] + 1);
            diag = row[j + 1];
            row[j + 1] = next;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The guard of the `k`-th transition of the first task of a one-task mission.
    fn guards(lines: &str) -> Vec<Guard> {
        let src = format!("mission \"m\" {{ task a {{ {lines} }} final z }}");
        let (file, diags) = crate::parse::parse(&src);
        assert!(diags.is_empty(), "{diags:?}");
        let m = file.mission.expect("parsed");
        let t = m.tasks().next().expect("a task");
        t.body
            .iter()
            .filter_map(|s| match s {
                Statement::Transition(tr) => Some(tr.guard.clone()),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn implication_between_guards() {
        let g = guards(
            "on force > 2 N -> z on force > 5 N -> z on force >= 2 N -> z on force > 2 N and done -> z \
             on not force > 5 N -> z on not force > 2 N -> z on error < 2 mm or done -> z \
             on error < 1 mm -> z on signal s > 1 -> z on signal t > 2 -> z",
        );
        let yes = [(1, 0), (0, 2), (3, 0), (5, 4), (7, 6), (3, 3)];
        for (a, b) in yes {
            assert!(implies(&g[a], &g[b]), "{a} ⇒ {b}");
        }
        let no = [(0, 1), (2, 0), (4, 5), (6, 7), (9, 8), (0, 4)];
        for (a, b) in no {
            assert!(!implies(&g[a], &g[b]), "not {a} ⇒ {b}");
        }
    }

    #[test]
    fn edit_distances() {
        assert_eq!(edit_distance("approach", "aproach"), 1);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(
            closest("finsh", ["finish", "abort"].into_iter()),
            Some("finish")
        );
        assert_eq!(closest("xyz", ["finish", "abort"].into_iter()), None);
    }
}
