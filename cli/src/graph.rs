//! `wmm graph FILE [--mermaid]`: the mission's state machine as Graphviz DOT (default) or
//! Mermaid, edges labelled with their guards in the order they are tried.

use std::{fmt::Write as _, path::Path};

use wmm_lang::ir::{Mission, Outcome, StateKind};

use crate::{exit::Exit, load};

/// DOT or Mermaid text of the mission's states and transitions.
pub fn render(m: &Mission, mermaid: bool) -> String {
    let mut out = String::new();
    let quote = |s: &str| s.replace('\\', "\\\\").replace('"', "\\\"");
    if mermaid {
        out.push_str("stateDiagram-v2\n");
        let _ = writeln!(out, "    [*] --> {}", m.states[m.initial].name);
    } else {
        let _ = writeln!(out, "digraph \"{}\" {{", quote(&m.name));
        out.push_str("    rankdir=LR;\n    node [shape=box, style=rounded];\n");
        out.push_str("    start [shape=point];\n");
        let _ = writeln!(
            out,
            "    start -> \"{}\";",
            quote(&m.states[m.initial].name)
        );
    }
    for state in &m.states {
        match &state.kind {
            StateKind::Final { outcome } => {
                let ok = *outcome == Outcome::Success;
                if mermaid {
                    let _ = writeln!(out, "    {} --> [*]", state.name);
                    let _ = writeln!(
                        out,
                        "    note right of {}: {}",
                        state.name,
                        if ok { "success" } else { "failure" }
                    );
                } else {
                    let _ = writeln!(
                        out,
                        "    \"{}\" [shape=doublecircle, color={}];",
                        quote(&state.name),
                        if ok { "darkgreen" } else { "red" }
                    );
                }
            }
            StateKind::Task(task) => {
                for (k, tr) in task.transitions.iter().enumerate() {
                    let target = &m.states[tr.target].name;
                    let label = format!("{}. {}", k + 1, tr.text);
                    if mermaid {
                        let _ = writeln!(
                            out,
                            "    {} --> {}: {}",
                            state.name,
                            target,
                            label.replace(':', "∶")
                        );
                    } else {
                        let _ = writeln!(
                            out,
                            "    \"{}\" -> \"{}\" [label=\"{}\"];",
                            quote(&state.name),
                            quote(target),
                            quote(&label)
                        );
                    }
                }
            }
        }
    }
    if !mermaid {
        out.push_str("}\n");
    }
    out
}

pub fn graph(file: &Path, mermaid: bool) -> Exit {
    match load::load(file, &[]) {
        Ok(l) => crate::exit::write_stdout(&render(&l.mission, mermaid)),
        Err(e) => e,
    }
}
