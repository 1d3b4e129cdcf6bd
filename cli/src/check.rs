//! `wmm check FILE`: every static problem of a mission and of the robot it names.

use std::path::Path;

use wmm_lang::ir::StateKind;

use crate::{exit::Exit, load};

pub fn check(file: &Path, overrides: &[(String, String)]) -> Exit {
    match load::load(file, overrides) {
        Ok(l) => {
            let tasks = l
                .mission
                .states
                .iter()
                .filter(|s| matches!(s.kind, StateKind::Task(_)))
                .count();
            let finals = l.mission.states.len() - tasks;
            crate::exit::write_stdout(&format!(
                "ok: mission \"{}\": {tasks} task{}, {finals} final state{}, robot {} (n {}, ndof {}){}\n",
                l.mission.name,
                if tasks == 1 { "" } else { "s" },
                if finals == 1 { "" } else { "s" },
                l.model.name,
                l.model.n(),
                l.model.ndof(),
                match l.warnings {
                    0 => String::new(),
                    1 => ", 1 warning".to_string(),
                    w => format!(", {w} warnings"),
                }
            ))
        }
        Err(exit) => exit,
    }
}
