//! The states: unique names, and every state reachable from the first task.

use std::collections::{BTreeMap, HashMap, HashSet};

use crate::{
    ast::{Item, Mission, Statement, Task},
    diag::Diagnostic,
    span::Span,
};

/// Task and final state names, each defined once.
pub(crate) fn state_names<'m>(
    m: &'m Mission,
    out: &mut Vec<Diagnostic>,
) -> BTreeMap<&'m str, Span> {
    let mut seen: BTreeMap<&str, Span> = BTreeMap::new();
    let names = m.items.iter().filter_map(|i| match i {
        Item::Task(t) => Some(&t.name),
        Item::Final(f) => Some(&f.name),
        _ => None,
    });
    for name in names {
        if let Some(&first) = seen.get(name.node.as_str()) {
            out.push(crate::codes::check::duplicate_name(
                crate::codes::check::Defined::State,
                &name.node,
                name.span,
                first,
            ));
        } else {
            seen.insert(&name.node, name.span);
        }
    }
    seen
}

/// States no transition leads to, starting from the first task; returns the states the mission
/// can enter.
pub(crate) fn reachability<'m>(m: &'m Mission, out: &mut Vec<Diagnostic>) -> HashSet<&'m str> {
    // Hashed: the order of these sets never reaches the output.
    let tasks: HashMap<&str, &Task> = m.tasks().map(|t| (t.name.node.as_str(), t)).collect();
    let Some(first) = m.tasks().next() else {
        return HashSet::new();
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
            out.push(crate::codes::check::unreachable(
                &name.node,
                name.span,
                &first.name.node,
            ));
        }
    }
    reached
}

/// Missions that cannot run away: every state the mission can enter must lead to a final state
/// (an error otherwise: a cycle with no way out, or no final state at all), and every task
/// should have a timeout (`on elapsed > T`; a warning otherwise).
/// `reached`: the states the mission can enter ([`reachability`]).
pub(crate) fn way_out(m: &Mission, reached: &HashSet<&str>, out: &mut Vec<Diagnostic>) {
    let tasks: Vec<&Task> = m.tasks().collect();
    let finals: HashSet<&str> = m
        .items
        .iter()
        .filter_map(|i| match i {
            Item::Final(f) => Some(f.name.node.as_str()),
            _ => None,
        })
        .collect();
    fn targets(t: &Task) -> Vec<&str> {
        t.body
            .iter()
            .filter_map(|s| match s {
                Statement::Transition(tr) => Some(tr.target.node.as_str()),
                _ => None,
            })
            .collect()
    }
    // Backwards from the final states: the tasks that can end. A transition to a state that
    // does not exist counts as one that ends (`unknown_task` reports it).
    let known: HashSet<&str> = tasks.iter().map(|t| t.name.node.as_str()).collect();
    let mut ends: HashSet<&str> = finals.clone();
    for t in &tasks {
        for n in targets(t) {
            if !known.contains(n) && !finals.contains(n) {
                ends.insert(n);
            }
        }
    }
    loop {
        let before = ends.len();
        for t in &tasks {
            if targets(t).iter().any(|n| ends.contains(n)) {
                ends.insert(t.name.node.as_str());
            }
        }
        if ends.len() == before {
            break;
        }
    }
    // The first trapped state in the file's order, with where it leads (a mission with no
    // final state at all is `no_final_state`'s, a task with no transition `no_way_out`'s).
    if !finals.is_empty()
        && let Some(t) = tasks.iter().find(|t| {
            let n = t.name.node.as_str();
            reached.contains(n) && !ends.contains(n) && !targets(t).is_empty()
        })
    {
        let mut others: Vec<String> = targets(t)
            .into_iter()
            .filter(|n| *n != t.name.node)
            .map(|n| format!("`{n}`"))
            .collect();
        others.dedup();
        out.push(crate::codes::check::no_final(
            &t.name.node,
            t.name.span,
            &others,
        ));
    }
    for t in &tasks {
        if timeout_of(t).is_none() {
            out.push(crate::codes::check::no_timeout(&t.name.node, t.name.span));
        }
    }
}

/// The task's timeout as written: the quantity of its first transition whose guard holds once
/// enough time has passed — `elapsed > T` alone, or as one alternative of an `or`.
pub(crate) fn timeout_of(t: &Task) -> Option<&crate::ast::Quantity> {
    fn elapsed(g: &crate::ast::Guard) -> Option<&crate::ast::Quantity> {
        match g {
            crate::ast::Guard::Compare(c)
                if c.sensor.node == "elapsed"
                    && matches!(c.cmp.node, crate::ast::Cmp::Gt | crate::ast::Cmp::Ge) =>
            {
                Some(&c.value)
            }
            crate::ast::Guard::Or(v) => v.iter().find_map(elapsed),
            _ => None,
        }
    }
    t.body.iter().find_map(|s| match s {
        Statement::Transition(tr) => elapsed(&tr.guard),
        _ => None,
    })
}
