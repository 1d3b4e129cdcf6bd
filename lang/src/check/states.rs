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

/// States no transition leads to, starting from the first task.
pub(crate) fn reachability(m: &Mission, out: &mut Vec<Diagnostic>) {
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
            out.push(crate::codes::check::unreachable(
                &name.node,
                name.span,
                &first.name.node,
            ));
        }
    }
}
