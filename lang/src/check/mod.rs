//! Semantic checks on a parsed mission: required header items, name resolution,
//! reachability, units. One file per thing checked: the header, the constraints, the states,
//! the tasks, the guards, the quantities.
//!
//! Checks never stop at the first problem; each pushes into the diagnostics list, in source
//! order of the first label.

mod constraints;
pub(crate) use constraints::{POTENTIALS, indicator_of};
mod ctx;
mod guards;
mod header;
mod quantities;
mod states;
mod tasks;

use crate::{
    ast::{Item, Mission, Statement, Task},
    diag::Diagnostic,
    units::si_value,
};
use constraints::{constraint, constraints, unused_constraints};
use ctx::Ctx;
use header::header;
use states::{reachability, way_out};
use tasks::task;

/// Every diagnostic for `file` (none when the mission did not parse: the parser said why).
pub fn check(file: &crate::ast::File) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    if let Some(m) = &file.mission {
        let mut c = MissionCheck::begin(m, states::declared(m), &mut out);
        for t in m.tasks() {
            c.task(t, &mut out);
        }
        c.end(m, &mut out);
    }
    out.sort_by_key(|d| d.labels.first().map_or(0, |l| l.span.start));
    out
}

/// The checks of a mission, its tasks taken one at a time: [`MissionCheck::begin`] with the
/// mission's other items and its states' names, [`MissionCheck::task`] for each task in the
/// file's order, [`MissionCheck::end`]. The tasks need not be kept between (a large mission is
/// checked a task at a time, crate::lean).
pub(crate) struct MissionCheck<'m> {
    ctx: Ctx<'m>,
    /// The constraints some task uses.
    used: std::collections::HashSet<crate::name::Name, crate::name::FxBuild>,
    graph: states::Graph<'m>,
}

impl<'m> MissionCheck<'m> {
    /// The checks of the header, the states' names and the constraints. `decls`: every task's
    /// and final state's name in the file's order, and whether it is a task.
    pub(crate) fn begin(
        m: &'m Mission,
        decls: impl Iterator<Item = (&'m crate::ast::Ident, bool)> + Clone,
        out: &mut Vec<Diagnostic>,
    ) -> Self {
        header(m, out);
        let (states, graph) = states::declare(decls.clone(), out);
        if !decls.clone().any(|(_, task)| task) && !m.recovered {
            out.push(crate::codes::check::no_task(m.name.span));
        }
        if m.finals().next().is_none() {
            out.push(crate::codes::check::no_final_state(m.name.span));
        }
        let constraints = constraints(m, out);
        let ctx = Ctx {
            state_names: std::cell::OnceCell::new(),
            constraint_names: constraints.keys().copied().collect(),
            searches: crate::suggest::Searches::new(),
            states,
            constraints,
            operational: m.operational(),
            scene: m.items.iter().any(|i| matches!(i, Item::Scene(_))),
            blend: m.items.iter().find_map(|i| match i {
                Item::Blend(q) => si_value(q).map(|(v, _)| (v, q.span)),
                _ => None,
            }),
            dwell: m.items.iter().find_map(|i| match i {
                Item::Takeover(crate::ast::Takeover { dwell: Some(q), .. }) => {
                    si_value(q).map(|(v, _)| (v, q.span))
                }
                _ => None,
            }),
        };
        for c in m.constraints() {
            constraint(c, &ctx, out);
        }
        MissionCheck {
            ctx,
            used: Default::default(),
            graph,
        }
    }

    /// The checks of the next task.
    pub(crate) fn task(&mut self, t: &Task, out: &mut Vec<Diagnostic>) {
        task(t, &self.ctx, out);
        for s in &t.body {
            if let Statement::Use(u) = s {
                self.used.insert(u.constraint.node.clone());
            }
        }
        self.graph.add_task(t, &self.ctx.states);
    }

    /// The checks across tasks: unused constraints, reachability, a way out.
    pub(crate) fn end(self, m: &Mission, out: &mut Vec<Diagnostic>) {
        unused_constraints(m, &self.used, out);
        // After a syntax error, a missing transition would make every state after it
        // unreachable: report reachability only for a mission that parsed whole.
        if !m.recovered {
            let reached = reachability(&self.graph, out);
            way_out(&self.graph, &reached, out);
        }
    }
}
