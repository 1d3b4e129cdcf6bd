//! Reading a mission and its robot from disk, printing every diagnostic on the way.

use std::path::{Path, PathBuf};

use wmm_lang::{Diagnostic, Span, ast::Item, ir};
use wmm_runtime::{Wmm, robot::LoadError};

use crate::Exit;

/// A mission that compiled, with the robot it names.
pub struct Loaded {
    pub mission: ir::Mission,
    pub model: Wmm,
    pub robot_path: PathBuf,
    pub source: String,
    pub warnings: usize,
}

/// Reads a text file: I/O failures exit 4, bytes that are not UTF-8 text are bad input (1).
pub fn read(path: &Path) -> Result<String, Exit> {
    let bytes = std::fs::read(path).map_err(|e| {
        eprintln!("error: cannot read `{}`: {e}", path.display());
        Exit::Io
    })?;
    String::from_utf8(bytes).map_err(|e| not_utf8(path, &e))
}

fn not_utf8(path: &Path, e: &std::string::FromUtf8Error) -> Exit {
    let at = e.utf8_error().valid_up_to();
    eprintln!(
        "error: `{}` is not UTF-8 text (invalid byte at offset {at})\n  help: save the file as UTF-8",
        path.display()
    );
    Exit::InvalidInput
}

/// Reads, compiles and checks `file` with the parameter `overrides` (name, value) and loads
/// its robot; prints diagnostics (warnings too).
pub fn load(file: &Path, overrides: &[(String, String)]) -> Result<Loaded, Exit> {
    let source = read(file)?;
    let name = file.display().to_string();
    let compiled = wmm_lang::compile_with(&source, overrides);
    if !compiled.diagnostics.is_empty() {
        eprint!(
            "{}",
            wmm_lang::render(&compiled.diagnostics, &name, &source)
        );
    }
    let warnings = compiled
        .diagnostics
        .iter()
        .filter(|d| !d.is_error())
        .count();
    let Some(mission) = compiled.mission else {
        let errors = compiled.diagnostics.len() - warnings;
        eprintln!(
            "error: `{name}` has {errors} error{}",
            if errors == 1 { "" } else { "s" }
        );
        return Err(Exit::InvalidInput);
    };
    let robot_span = compiled
        .ast
        .mission
        .iter()
        .flat_map(|m| &m.items)
        .find_map(|i| match i {
            Item::Robot(r) => Some(r.span),
            _ => None,
        })
        .unwrap_or(Span::new(0, 0));
    let robot_path = file.parent().unwrap_or(Path::new(".")).join(&mission.robot);
    let robot_src = match std::fs::read(&robot_path) {
        Ok(bytes) => String::from_utf8(bytes).map_err(|e| not_utf8(&robot_path, &e))?,
        Err(e) => {
            let d = Diagnostic::error(
                "wmm::check::robot_not_found",
                format!("cannot read the robot file `{}`: {e}", robot_path.display()),
            )
            .label(robot_span, "this file")
            .help("the path is relative to the mission file's folder");
            eprint!("{}", wmm_lang::render(&[d], &name, &source));
            return Err(Exit::InvalidInput);
        }
    };
    let model = robot(&robot_path, &robot_src)?;
    Ok(Loaded {
        mission,
        model,
        robot_path,
        source,
        warnings,
    })
}

/// Validates a robot file's text into a model, reading the files it refers to (a URDF arm)
/// relative to its folder; prints the diagnostics of a bad one, in the file they are about.
pub fn robot(path: &Path, src: &str) -> Result<Wmm, Exit> {
    let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let mut read = |rel: &str| {
        let p = dir.join(rel);
        std::fs::read_to_string(&p).map_err(|e| format!("`{}`: {e}", p.display()))
    };
    wmm_runtime::robot::load_with(src, &mut read).map_err(|e| {
        let name = path.display().to_string();
        match &e {
            LoadError::Robot(diags) => eprint!("{}", wmm_lang::render(diags, &name, src)),
            LoadError::Urdf {
                path: rel,
                src: urdf,
                diagnostics,
            } => {
                let urdf_name = dir.join(rel).display().to_string();
                eprint!("{}", wmm_lang::render(diagnostics, &urdf_name, urdf));
            }
        }
        eprintln!("error: the robot file `{name}` is not valid");
        Exit::InvalidInput
    })
}
