//! Semantic checks on a parsed mission: required header items, name resolution,
//! reachability, units.
//!
//! Checks never stop at the first problem; each pushes into the diagnostics list, in source
//! order of the first label.

use std::collections::{BTreeMap, BTreeSet};

use crate::{
    ast::{Guard, Item, Mission, Quantity, Statement, Task},
    diag::Diagnostic,
    ir::Sensor,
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
    if m.tasks().next().is_none() {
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
    for t in m.tasks() {
        task(t, &states, out);
    }
    // After a syntax error, a missing transition would make every state after it unreachable:
    // report reachability only for a mission that parsed whole.
    if !m.recovered {
        reachability(m, out);
    }
}

/// Exactly one `robot` and one `period`, with sensible values.
fn header(m: &Mission, out: &mut Vec<Diagnostic>) {
    let robots: Vec<Span> = m
        .items
        .iter()
        .filter_map(|i| match i {
            Item::Robot(r) => Some(r.span),
            _ => None,
        })
        .collect();
    let periods: Vec<&Quantity> = m
        .items
        .iter()
        .filter_map(|i| match i {
            Item::Period(q) => Some(q),
            _ => None,
        })
        .collect();
    for (what, spans) in [
        ("robot", &robots),
        ("period", &periods.iter().map(|q| q.span).collect()),
    ] {
        for &again in spans.iter().skip(1) {
            out.push(
                Diagnostic::error(
                    "wmm::check::duplicate_item",
                    format!("`{what}` is given twice"),
                )
                .label(again, "given again here")
                .label(spans[0], "first given here")
                .help(format!("keep one `{what}` line")),
            );
        }
    }
    // A line that failed to parse may have been the `robot` or `period` line: say nothing of
    // them missing until the file parses.
    if robots.is_empty() && !m.recovered {
        out.push(
            Diagnostic::error("wmm::check::missing_robot", "the mission names no robot")
                .label(m.name.span, "which robot runs this mission?")
                .help("add `robot \"../examples/robots/unicycle_2r.ron\"` (a path relative to the mission file)"),
        );
    }
    choice(m, "control", &["kinematic"], &["torque"], out);
    choice(m, "weight", &["identity", "inertia"], &[], out);
    match periods.first() {
        None if m.recovered => {}
        None => out.push(
            Diagnostic::error(
                "wmm::check::missing_period",
                "the mission has no operational period",
            )
            .label(m.name.span, "how often does the controller run?")
            .help("add `period 10 ms` (the paper's operational loop runs every 10 to 20 ms)"),
        ),
        Some(q) => {
            positive(q, Dim::TIME, "the operational period", out);
        }
    }
}

/// A header item that names one of `allowed` (at most once); `planned` names are known to the
/// design but not available yet.
fn choice(m: &Mission, what: &str, allowed: &[&str], planned: &[&str], out: &mut Vec<Diagnostic>) {
    let given: Vec<&crate::ast::Ident> = m
        .items
        .iter()
        .filter_map(|i| match (i, what) {
            (Item::Control(n), "control") | (Item::Weight(n), "weight") => Some(n),
            _ => None,
        })
        .collect();
    for again in given.iter().skip(1) {
        out.push(
            Diagnostic::error(
                "wmm::check::duplicate_item",
                format!("`{what}` is given twice"),
            )
            .label(again.span, "given again here")
            .label(given[0].span, "first given here")
            .help(format!("keep one `{what}` line")),
        );
    }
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

fn task(t: &Task, states: &BTreeMap<&str, Span>, out: &mut Vec<Diagnostic>) {
    let moves: Vec<_> = t
        .body
        .iter()
        .filter_map(|s| match s {
            Statement::Move(m) => Some(m),
            _ => None,
        })
        .collect();
    for again in moves.iter().skip(1) {
        out.push(
            Diagnostic::error("wmm::check::duplicate_motion", "a task has one motion")
                .label(again.span, "second motion")
                .label(moves[0].span, "first motion")
                .help("split the motions into tasks chained by `on done -> NEXT`"),
        );
    }
    for mv in &moves {
        expect_dim(&mv.target.x, Dim::LENGTH, "a coordinate", out);
        expect_dim(&mv.target.y, Dim::LENGTH, "a coordinate", out);
        positive(&mv.profile.vmax, Dim::VELOCITY, "`vmax`", out);
        positive(&mv.profile.amax, Dim::ACCELERATION, "`amax`", out);
    }
    let mut transitions = 0;
    let mut guards_seen: Vec<(String, Span)> = Vec::new();
    for s in &t.body {
        let Statement::Transition(tr) = s else {
            continue;
        };
        transitions += 1;
        for atom in tr.guard.atoms() {
            match atom {
                // After a line of the task failed to parse, its motion may be the lost line.
                Guard::Done(span) if moves.is_empty() && t.errors == 0 => out.push(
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
                Guard::Compare { sensor, value, .. } => compare(sensor, value, out),
                _ => {}
            }
        }
        if let Some(hold) = &tr.hold {
            positive(hold, Dim::TIME, "the `for` duration", out);
        }
        let key = guard_key(&tr.guard);
        if let Some((_, first)) = guards_seen.iter().find(|(k, _)| *k == key) {
            out.push(
                Diagnostic::warning(
                    "wmm::check::shadowed_guard",
                    "this transition can never fire",
                )
                .label(tr.guard.span(), "same guard as an earlier transition")
                .label(*first, "this one is tried first")
                .help("transitions are tried in order; remove or change one of the two"),
            );
        } else {
            guards_seen.push((key, tr.guard.span()));
        }
        let target = tr.target.node.as_str();
        if !states.contains_key(target) {
            let mut d = Diagnostic::error(
                "wmm::check::unknown_task",
                format!("transition to an unknown state `{target}`"),
            )
            .label(tr.target.span, "no task or final state has this name");
            d = match closest(target, states.keys().copied()) {
                Some(near) => d.help(format!("did you mean `{near}`?")),
                None => d.help(format!(
                    "define `task {target} {{ ... }}` or `final {target}`, or name one of: {}",
                    states
                        .keys()
                        .map(|k| format!("`{k}`"))
                        .collect::<Vec<_>>()
                        .join(", ")
                )),
            };
            out.push(d);
        }
    }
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

/// A comparison's sensor exists and its value has the sensor's dimension.
fn compare(sensor: &crate::ast::Ident, value: &Quantity, out: &mut Vec<Diagnostic>) {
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
                "guards read: {}",
                names
                    .map(|n| format!("`{n}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )),
        });
        return;
    };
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
        Sensor::Error => Dim::LENGTH,
        Sensor::Manipulability => Dim::NONE,
    }
}

/// The guard in canonical text (single spaces, values in SI), to compare guards.
fn guard_key(g: &Guard) -> String {
    crate::lower::guard_text(g, true)
}

/// States no transition leads to, starting from the first task.
fn reachability(m: &Mission, out: &mut Vec<Diagnostic>) {
    let tasks: BTreeMap<&str, &Task> = m.tasks().map(|t| (t.name.node.as_str(), t)).collect();
    let Some(first) = m.tasks().next() else {
        return;
    };
    let mut reached = BTreeSet::from([first.name.node.as_str()]);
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
    let mut reported = BTreeSet::new();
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
