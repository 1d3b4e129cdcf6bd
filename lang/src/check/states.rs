//! The states: unique names, and every state reachable from the first task.

use std::collections::HashMap;

use crate::{
    ast::{Item, Mission, Statement, Task},
    diag::Diagnostic,
    name::FxBuild,
    span::Span,
};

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

/// The mission's states by number, so that the graph's passes compare numbers, not names:
/// each state name (task or final, numbered in the order of first definition), the tasks in the
/// file's order with their transitions' targets (`None`: no state of that name).
pub(crate) struct Graph<'m> {
    tasks: Vec<&'m Task>,
    /// Each task's state.
    state: Vec<usize>,
    /// Each task's targets: `targets[start[k]..start[k + 1]]` for task `k`.
    targets: Vec<Option<usize>>,
    start: Vec<usize>,
    /// Per state: the last task of that name (the one a transition to it runs), whether a task
    /// defines it, whether a final state does.
    last_task: Vec<Option<usize>>,
    is_final: Vec<bool>,
    /// Each task and final item in the file's order, with its state.
    items: Vec<(&'m crate::span::Spanned<crate::name::Name>, usize)>,
}

impl<'m> Graph<'m> {
    pub(crate) fn new(m: &'m Mission) -> Self {
        let mut index: HashMap<&str, usize, FxBuild> = HashMap::default();
        let mut g = Graph {
            tasks: Vec::new(),
            state: Vec::new(),
            targets: Vec::new(),
            start: vec![0],
            last_task: Vec::new(),
            is_final: Vec::new(),
            items: Vec::new(),
        };
        for i in &m.items {
            let (name, task) = match i {
                Item::Task(t) => (&t.name, Some(t)),
                Item::Final(f) => (&f.name, None),
                _ => continue,
            };
            let next = index.len();
            let k = *index.entry(name.node.as_str()).or_insert(next);
            if k == next {
                g.last_task.push(None);
                g.is_final.push(false);
            }
            g.items.push((name, k));
            match task {
                Some(t) => {
                    if let Some(l) = g.last_task.get_mut(k) {
                        *l = Some(g.tasks.len());
                    }
                    g.tasks.push(t);
                    g.state.push(k);
                }
                None => {
                    if let Some(f) = g.is_final.get_mut(k) {
                        *f = true;
                    }
                }
            }
        }
        for t in &g.tasks {
            for s in &t.body {
                if let Statement::Transition(tr) = s {
                    g.targets.push(index.get(tr.target.node.as_str()).copied());
                }
            }
            g.start.push(g.targets.len());
        }
        g
    }

    /// Task `k`'s targets.
    fn targets_of(&self, k: usize) -> &[Option<usize>] {
        let (a, b) = (
            self.start.get(k).copied().unwrap_or_default(),
            self.start.get(k + 1).copied().unwrap_or_default(),
        );
        self.targets.get(a..b).unwrap_or_default()
    }
}

/// States no transition leads to, starting from the first task; returns, per state of `g`,
/// whether the mission can enter it.
pub(crate) fn reachability(g: &Graph<'_>, out: &mut Vec<Diagnostic>) -> Vec<bool> {
    let mut reached = vec![false; g.is_final.len()];
    let (Some(first), Some(&first_state)) = (g.tasks.first(), g.state.first()) else {
        return reached;
    };
    if let Some(r) = reached.get_mut(first_state) {
        *r = true;
    }
    // From the first task, through the last task of each name reached.
    let mut stack = vec![0];
    while let Some(k) = stack.pop() {
        for &to in g.targets_of(k).iter().flatten() {
            if let Some(r) = reached.get_mut(to)
                && !*r
            {
                *r = true;
                if let Some(&Some(next)) = g.last_task.get(to) {
                    stack.push(next);
                }
            }
        }
    }
    let mut reported = vec![false; reached.len()];
    for &(name, k) in &g.items {
        if reached.get(k) == Some(&false)
            && let Some(r) = reported.get_mut(k)
            && !*r
        {
            *r = true;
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
pub(crate) fn way_out(g: &Graph<'_>, reached: &[bool], out: &mut Vec<Diagnostic>) {
    let is_task = |k: usize| g.last_task.get(k).is_some_and(Option::is_some);
    let is_final = |k: usize| g.is_final.get(k) == Some(&true);
    // Backwards from the final states: the tasks that can end. A transition to a state that
    // does not exist counts as one that ends (`unknown_task` reports it). One pass over the
    // transitions reversed (a fixed point by sweeps took one sweep per task of a long chain).
    // A task is known by its name (the tasks of one name are one state).
    let mut ends = vec![false; g.is_final.len()];
    // The transitions between tasks, reversed: (target, source), grouped by target.
    let mut edges: Vec<(usize, usize)> = Vec::new();
    for (k, &from) in g.state.iter().enumerate() {
        for &to in g.targets_of(k) {
            match to {
                Some(to) if is_task(to) && !is_final(to) => edges.push((to, from)),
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
    // The first trapped state in the file's order, with where it leads (a mission with no
    // final state at all is `no_final_state`'s, a task with no transition `no_way_out`'s).
    let any_final = g.is_final.iter().any(|&f| f);
    if any_final
        && let Some((_, t)) = g.tasks.iter().enumerate().find(|&(k, _)| {
            let s = g.state.get(k).copied().unwrap_or_default();
            reached.get(s) == Some(&true)
                && ends.get(s) != Some(&true)
                && !g.targets_of(k).is_empty()
        })
    {
        let mut others: Vec<String> = t
            .body
            .iter()
            .filter_map(|s| match s {
                Statement::Transition(tr) => Some(tr.target.node.as_str()),
                _ => None,
            })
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
    for t in &g.tasks {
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
