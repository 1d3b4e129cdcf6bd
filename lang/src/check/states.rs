//! The states: unique names, and every state reachable from the first task.

use std::collections::{HashMap, HashSet};

use crate::{
    ast::{Item, Mission, Statement, Task},
    diag::Diagnostic,
    name::FxBuild,
    span::Span,
};

/// A set of names, hashed (the order of these sets never reaches the output).
type Names<'m> = HashSet<&'m str, FxBuild>;

/// Task and final state names, each defined once.
pub(crate) fn state_names<'m>(
    m: &'m Mission,
    out: &mut Vec<Diagnostic>,
) -> HashMap<&'m str, Span, FxBuild> {
    let mut seen: HashMap<&str, Span, FxBuild> = HashMap::default();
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
pub(crate) fn reachability<'m>(m: &'m Mission, out: &mut Vec<Diagnostic>) -> Names<'m> {
    // Hashed: the order of these sets never reaches the output.
    let tasks: HashMap<&str, &Task, FxBuild> =
        m.tasks().map(|t| (t.name.node.as_str(), t)).collect();
    let Some(first) = m.tasks().next() else {
        return Names::default();
    };
    let mut reached = Names::default();
    reached.insert(first.name.node.as_str());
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
    let mut reported = Names::default();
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
pub(crate) fn way_out(m: &Mission, reached: &Names<'_>, out: &mut Vec<Diagnostic>) {
    let tasks: Vec<&Task> = m.tasks().collect();
    let finals: Names<'_> = m
        .items
        .iter()
        .filter_map(|i| match i {
            Item::Final(f) => Some(f.name.node.as_str()),
            _ => None,
        })
        .collect();
    fn targets(t: &Task) -> impl Iterator<Item = &str> {
        t.body.iter().filter_map(|s| match s {
            Statement::Transition(tr) => Some(tr.target.node.as_str()),
            _ => None,
        })
    }
    // Backwards from the final states: the tasks that can end. A transition to a state that
    // does not exist counts as one that ends (`unknown_task` reports it). One pass over the
    // transitions reversed (a fixed point by sweeps took one sweep per task of a long chain).
    // A task is known by its name (the first task of a name stands for any duplicate).
    let mut id: HashMap<&str, usize, FxBuild> = HashMap::default();
    for t in &tasks {
        let next = id.len();
        id.entry(t.name.node.as_str()).or_insert(next);
    }
    let mut ends = vec![false; id.len()];
    // The transitions between tasks, reversed: (target, source), grouped by target.
    let mut edges: Vec<(usize, usize)> = Vec::new();
    for t in &tasks {
        let from = id.get(t.name.node.as_str()).copied().unwrap_or_default();
        for n in targets(t) {
            match id.get(n) {
                Some(&to) if !finals.contains(n) => edges.push((to, from)),
                _ => {
                    if let Some(e) = ends.get_mut(from) {
                        *e = true;
                    }
                }
            }
        }
    }
    edges.sort_unstable();
    let mut stack: Vec<usize> = (0..ends.len())
        .filter(|&k| ends.get(k) == Some(&true))
        .collect();
    while let Some(to) = stack.pop() {
        let first = edges.partition_point(|&(t, _)| t < to);
        for &(_, from) in edges
            .get(first..)
            .unwrap_or_default()
            .iter()
            .take_while(|&&(t, _)| t == to)
        {
            if let Some(e) = ends.get_mut(from)
                && !*e
            {
                *e = true;
                stack.push(from);
            }
        }
    }
    let ends_at = |n: &str| id.get(n).is_some_and(|&k| ends.get(k) == Some(&true));
    // The first trapped state in the file's order, with where it leads (a mission with no
    // final state at all is `no_final_state`'s, a task with no transition `no_way_out`'s).
    if !finals.is_empty()
        && let Some(t) = tasks.iter().find(|t| {
            let n = t.name.node.as_str();
            reached.contains(n) && !ends_at(n) && targets(t).next().is_some()
        })
    {
        let mut others: Vec<String> = targets(t)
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

#[cfg(test)]
mod tests {
    /// A chain of `n` tasks, each leading only to the next; the last to `end` (a final state
    /// when `end` is `done`), with a timeout to the next task.
    fn chain(n: usize, last: &str) -> String {
        let mut s = String::from("mission \"chain\" {\n    robot \"r.ron\"\n    period 10 ms\n");
        for k in 0..n {
            let next = if k + 1 == n {
                last.to_string()
            } else {
                format!("t{}", k + 1)
            };
            s.push_str(&format!(
                "    task t{k} {{\n        hold\n        on elapsed > 1 s -> {next}\n    }}\n"
            ));
        }
        s.push_str("    final fin\n}\n");
        s
    }

    fn codes(src: &str) -> Vec<&'static str> {
        crate::compile(src)
            .diagnostics
            .iter()
            .map(|d| d.code)
            .collect()
    }

    #[test]
    fn a_long_chain_to_a_final_state_has_a_way_out_and_a_cycle_has_none() {
        // Backwards through 20 000 tasks, none of which reaches a final state directly.
        assert_eq!(codes(&chain(20_000, "fin")), Vec::<&str>::new());
        // The last task leads back to the first: every task is trapped, the first reported.
        let trapped = crate::compile(&chain(20_000, "t0"));
        let no_final: Vec<_> = trapped
            .diagnostics
            .iter()
            .filter(|d| d.code == "wmm::check::no_final")
            .collect();
        assert_eq!(no_final.len(), 1, "{:?}", trapped.diagnostics.first());
        assert!(
            no_final[0].message.contains("`t0`"),
            "{}",
            no_final[0].message
        );
        // Back to the middle: the tasks before the loop are trapped too, the first reported.
        let src = chain(20, "t10");
        let d = crate::compile(&src).diagnostics;
        assert!(
            d.iter()
                .any(|d| d.code == "wmm::check::no_final" && d.message.contains("`t0`"))
        );
        // An unknown target counts as an end (`unknown_task` says what is wrong; `fin` is
        // never entered).
        assert_eq!(
            codes(&chain(50, "nowhere")),
            ["wmm::check::unknown_task", "wmm::check::unreachable"]
        );
    }
}
