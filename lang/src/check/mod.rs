//! Semantic checks on a parsed mission: required header items, name resolution,
//! reachability, units. One file per thing checked: the header, the constraints, the states,
//! the tasks, the guards, the quantities.
//!
//! Checks never stop at the first problem; each pushes into the diagnostics list, in source
//! order of the first label.

mod constraints;
mod ctx;
mod guards;
mod header;
mod quantities;
mod states;
mod tasks;

use crate::{
    ast::{Item, Mission},
    diag::Diagnostic,
    units::si_value,
};
use constraints::{constraint, constraints, unused_constraints};
use ctx::Ctx;
use header::header;
use states::{reachability, state_names, way_out};
use tasks::task;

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
    for t in m.tasks() {
        task(t, &ctx, out);
    }
    unused_constraints(m, out);
    // After a syntax error, a missing transition would make every state after it unreachable:
    // report reachability only for a mission that parsed whole.
    if !m.recovered {
        let graph = states::Graph::new(m);
        let reached = reachability(&graph, out);
        way_out(&graph, &reached, out);
    }
}
