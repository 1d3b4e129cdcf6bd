//! `wmm check FILE`: every static problem of a mission and of the robot it names.

use std::path::Path;

use crate::{exit::Exit, load};

pub fn check(file: &Path, overrides: &[(String, String)]) -> Exit {
    match load::check(file, overrides) {
        Ok((o, warnings)) => crate::exit::write_stdout(&format!(
            "ok: mission \"{}\": {} task{}, {} final state{}, robot {} (n {}, ndof {}){}\n",
            o.mission,
            o.tasks,
            if o.tasks == 1 { "" } else { "s" },
            o.finals,
            if o.finals == 1 { "" } else { "s" },
            o.robot,
            o.n,
            o.ndof,
            match warnings {
                0 => String::new(),
                1 => ", 1 warning".to_string(),
                w => format!(", {w} warnings"),
            }
        )),
        Err(exit) => exit,
    }
}
