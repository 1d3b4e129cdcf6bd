//! The states: unique names, and every state reachable from the first task.

use std::collections::HashMap;

use crate::{
    ast::{Ident, Item, Mission, Statement, Task},
    diag::Diagnostic,
    name::FxBuild,
};

/// Every task's and final state's name in the file's order, and whether it is a task.
pub(crate) fn declared(m: &Mission) -> impl Iterator<Item = (&Ident, bool)> + Clone {
    m.items.iter().filter_map(|i| match i {
        Item::Task(t) => Some((&t.name, true)),
        Item::Final(f) => Some((&f.name, false)),
        _ => None,
    })
}

/// The states' numbers by name ([`declare`]).
pub(crate) type StateIndex<'m> = HashMap<&'m str, u32, FxBuild>;

/// No state of that name, in [`Graph`]'s targets.
const NONE: u32 = u32::MAX;

/// The mission's states by number, so that the graph's passes compare numbers, not names:
/// each state name (task or final, numbered in the order of first definition), the tasks in the
/// file's order with their transitions' targets. Built from the names first ([`declare`]), then
/// each task's transitions in turn ([`Graph::add_task`]): the tasks themselves need not be kept.
pub(crate) struct Graph<'m> {
    /// Each task's name, and whether it has a timeout (once added).
    tasks: Vec<&'m Ident>,
    timeout: Vec<bool>,
    /// Each task's state.
    state: Vec<u32>,
    /// Each task's targets (a state, or [`NONE`]): `targets[start[k]..start[k + 1]]` for task
    /// `k`.
    targets: Vec<u32>,
    start: Vec<u32>,
    /// Per state: the last task of that name (the one a transition to it runs, or [`NONE`]),
    /// whether a final state defines it; its name where first defined.
    last_task: Vec<u32>,
    is_final: Vec<bool>,
    names: Vec<&'m Ident>,
    /// Each task and final item in the file's order, with its state.
    items: Vec<(&'m Ident, u32)>,
}

fn number(k: usize) -> u32 {
    u32::try_from(k).unwrap_or(NONE)
}

/// The states of `decls` (every task's and final state's name in the file's order, and
/// whether it is a task): their numbers by name, and the graph without transitions yet. A
/// name defined twice is reported (`duplicate_name`).
pub(crate) fn declare<'m>(
    decls: impl Iterator<Item = (&'m Ident, bool)>,
    out: &mut Vec<Diagnostic>,
) -> (StateIndex<'m>, Graph<'m>) {
    let mut index: StateIndex<'m> = HashMap::default();
    let mut g = Graph {
        tasks: Vec::new(),
        timeout: Vec::new(),
        state: Vec::new(),
        targets: Vec::new(),
        start: vec![0],
        last_task: Vec::new(),
        is_final: Vec::new(),
        names: Vec::new(),
        items: Vec::new(),
    };
    for (name, task) in decls {
        let next = number(g.names.len());
        let k = *index.entry(name.node.as_str()).or_insert(next);
        if k == next {
            g.last_task.push(NONE);
            g.is_final.push(false);
            g.names.push(name);
        } else if let Some(first) = g.names.get(k as usize) {
            out.push(crate::codes::check::duplicate_name(
                crate::codes::check::Defined::State,
                &name.node,
                name.span,
                first.span,
            ));
        }
        g.items.push((name, k));
        if task {
            if let Some(l) = g.last_task.get_mut(k as usize) {
                *l = number(g.tasks.len());
            }
            g.tasks.push(name);
            g.state.push(k);
        } else if let Some(f) = g.is_final.get_mut(k as usize) {
            *f = true;
        }
    }
    (index, g)
}

impl Graph<'_> {
    /// The next task's transitions (tasks are added in the file's order); `index`: the states'
    /// numbers ([`declare`]).
    pub(crate) fn add_task(&mut self, t: &Task, index: &StateIndex<'_>) {
        for s in &t.body {
            if let Statement::Transition(tr) = s {
                self.targets
                    .push(index.get(tr.target.node.as_str()).copied().unwrap_or(NONE));
            }
        }
        self.start.push(number(self.targets.len()));
        self.timeout.push(timeout_of(t).is_some());
    }

    /// Task `k`'s targets (states; `None`: no state of that name).
    fn targets_of(&self, k: usize) -> impl Iterator<Item = Option<usize>> + '_ {
        let (a, b) = (
            self.start.get(k).copied().unwrap_or_default() as usize,
            self.start.get(k + 1).copied().unwrap_or_default() as usize,
        );
        self.targets
            .get(a..b)
            .unwrap_or_default()
            .iter()
            .map(|&t| (t != NONE).then_some(t as usize))
    }

    /// The last task of state `k`.
    fn last_task(&self, k: usize) -> Option<usize> {
        self.last_task
            .get(k)
            .filter(|&&t| t != NONE)
            .map(|&t| t as usize)
    }
}

/// States no transition leads to, starting from the first task; returns, per state of `g`,
/// whether the mission can enter it.
pub(crate) fn reachability(g: &Graph<'_>, out: &mut Vec<Diagnostic>) -> Vec<bool> {
    let mut reached = vec![false; g.is_final.len()];
    let (Some(&first), Some(&first_state)) = (g.tasks.first(), g.state.first()) else {
        return reached;
    };
    if let Some(r) = reached.get_mut(first_state as usize) {
        *r = true;
    }
    // From the first task, through the last task of each name reached.
    let mut stack = vec![0];
    while let Some(k) = stack.pop() {
        for to in g.targets_of(k).flatten() {
            if let Some(r) = reached.get_mut(to)
                && !*r
            {
                *r = true;
                if let Some(next) = g.last_task(to) {
                    stack.push(next);
                }
            }
        }
    }
    let mut reported = vec![false; reached.len()];
    for &(name, k) in &g.items {
        let k = k as usize;
        if reached.get(k) == Some(&false)
            && let Some(r) = reported.get_mut(k)
            && !*r
        {
            *r = true;
            out.push(crate::codes::check::unreachable(
                &name.node,
                name.span,
                &first.node,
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
    let is_task = |k: usize| g.last_task(k).is_some();
    let is_final = |k: usize| g.is_final.get(k) == Some(&true);
    // Backwards from the final states: the tasks that can end. A transition to a state that
    // does not exist counts as one that ends (`unknown_task` reports it). One pass over the
    // transitions reversed (a fixed point by sweeps took one sweep per task of a long chain).
    // A task is known by its name (the tasks of one name are one state).
    let mut ends = vec![false; g.is_final.len()];
    // The transitions between tasks, reversed: (target, source), grouped by target.
    let mut edges: Vec<(usize, usize)> = Vec::new();
    for (k, &from) in g.state.iter().enumerate() {
        let from = from as usize;
        for to in g.targets_of(k) {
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
        && let Some((k, name)) = g.tasks.iter().enumerate().find(|&(k, _)| {
            let s = g.state.get(k).copied().unwrap_or_default() as usize;
            reached.get(s) == Some(&true)
                && ends.get(s) != Some(&true)
                && g.targets_of(k).next().is_some()
        })
    {
        // A trapped task's targets are all states (a target that is none would end it): its
        // transitions' targets as written are those states' names.
        let mut others: Vec<String> = g
            .targets_of(k)
            .flatten()
            .filter_map(|to| g.names.get(to))
            .filter(|n| n.node != name.node)
            .map(|n| format!("`{}`", n.node))
            .collect();
        others.dedup();
        out.push(crate::codes::check::no_final(
            &name.node, name.span, &others,
        ));
    }
    for (name, timeout) in g.tasks.iter().zip(&g.timeout) {
        if !timeout {
            out.push(crate::codes::check::no_timeout(&name.node, name.span));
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
