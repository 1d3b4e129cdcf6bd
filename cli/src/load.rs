//! Reading a mission and what it refers to from disk, printing every diagnostic on the way.

use std::{
    collections::BTreeMap,
    path::{Path, PathBuf},
};

use wmm_lang::ir;
use wmm_runtime::{
    Wmm,
    files::input::Input,
    files::project::{self, FileReport},
    files::scene::Scene,
    run::support,
};

use crate::exit::Exit;

/// A mission that compiled and checked against its robot and scene.
pub struct Loaded {
    pub mission: ir::Mission,
    pub model: Wmm,
    pub scene: Option<Scene>,
    pub inputs: BTreeMap<String, Input>,
    pub robot_path: PathBuf,
    pub scene_path: Option<PathBuf>,
    pub source: String,
}

/// The largest mission, robot, scene, URDF or input file read, bytes.
const MAX_INPUT_BYTES: u64 = 256 << 20;

/// The bytes of a regular file of at most `max` bytes: a FIFO, a device or a directory is
/// refused at once (reading a FIFO blocked forever), as is a file too large to be an input.
pub fn read_file(path: &Path, max: u64) -> std::io::Result<Vec<u8>> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(std::io::Error::other(
            "it is not a regular file (a directory, a FIFO or a device): give the path of a file",
        ));
    }
    if meta.len() > max {
        return Err(std::io::Error::other(format!(
            "it is {} MB, more than an input file can be ({} MB)",
            meta.len() >> 20,
            max >> 20
        )));
    }
    std::fs::read(path)
}

/// Whether `path` names standard input (`-`).
pub fn is_stdin(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// Standard input, at most `max` bytes.
fn read_stdin(max: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read as _;
    let mut bytes = Vec::new();
    std::io::stdin()
        .lock()
        .take(max + 1)
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max {
        return Err(std::io::Error::other(format!(
            "it is more than an input file can be ({} MB)",
            max >> 20
        )));
    }
    Ok(bytes)
}

/// Reads a text file (`-`: standard input, a mission's relative paths then relative to the
/// current folder): I/O failures exit 4, bytes that are not UTF-8 text are bad input (1).
pub fn read(path: &Path) -> Result<String, Exit> {
    let bytes = if is_stdin(path) {
        read_stdin(MAX_INPUT_BYTES)
    } else {
        read_file(path, MAX_INPUT_BYTES)
    }
    .map_err(|e| {
        eprintln!("error: cannot read `{}`: {e}", path.display());
        Exit::Io
    })?;
    String::from_utf8(bytes).map_err(|e| {
        eprintln!("error: `{}`: {}", path.display(), not_utf8(&e));
        Exit::InvalidInput
    })
}

fn not_utf8(e: &std::string::FromUtf8Error) -> String {
    format!(
        "it is not UTF-8 text (invalid byte at offset {}): save the file as UTF-8",
        e.utf8_error().valid_up_to()
    )
}

/// A file referred to by a mission or a robot: its text, or why it cannot be read.
pub fn read_referenced(path: &Path) -> Result<String, String> {
    let bytes = read_file(path, MAX_INPUT_BYTES).map_err(|e| e.to_string())?;
    String::from_utf8(bytes).map_err(|e| not_utf8(&e))
}

/// When diagnostics are in colour (`--color`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Colour {
    /// On a terminal, unless the `NO_COLOR` environment variable is set (and not empty).
    Auto,
    Always,
    Never,
}

static COLOURED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();

/// Decides, once, whether the diagnostics printed on standard error are in colour.
pub fn set_colour(choice: Colour) {
    use std::io::IsTerminal as _;
    let on = match choice {
        Colour::Always => true,
        Colour::Never => false,
        Colour::Auto => {
            std::io::stderr().is_terminal()
                && std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty())
        }
    };
    let _ = COLOURED.set(on);
}

/// Diagnostics rendered for standard error: in colour when [`set_colour`] said so.
pub fn rendered(diagnostics: &[wmm_lang::Diagnostic], name: &str, src: &str) -> String {
    if COLOURED.get().copied().unwrap_or(false) {
        wmm_lang::render_coloured(diagnostics, name, src)
    } else {
        wmm_lang::render(diagnostics, name, src)
    }
}

fn print(reports: &[FileReport]) {
    for r in reports {
        if !r.diagnostics.is_empty() {
            eprint!("{}", rendered(&r.diagnostics, &r.name, &r.src));
        }
    }
}

/// Reads, compiles and checks `file` with the parameter `overrides` (name, value), loads its
/// robot and scene and checks the mission against them; prints diagnostics (warnings too).
pub fn load(file: &Path, overrides: &[(String, String)]) -> Result<Loaded, Exit> {
    let mut loaded = project::load(file, read(file)?, overrides, &mut read_referenced);
    print(&loaded.reports);
    let source = loaded
        .reports
        .first_mut()
        .map(|r| std::mem::take(&mut r.src))
        .unwrap_or_default();
    match loaded.project {
        Some(p) => Ok(Loaded {
            mission: p.mission,
            model: p.model,
            scene: p.scene,
            inputs: p.inputs,
            robot_path: p.robot_path,
            scene_path: p.scene_path,
            source,
        }),
        None => Err(failed(file, &loaded)),
    }
}

/// Says how many errors `file` has; exits 1.
fn failed(file: &Path, loaded: &project::Loaded) -> Exit {
    let errors = loaded.errors();
    eprintln!(
        "error: `{}` has {errors} error{}",
        file.display(),
        if errors == 1 { "" } else { "s" }
    );
    Exit::InvalidInput
}

/// [`load`] for `wmm check`: every diagnostic printed, the mission not lowered; its outline
/// and number of warnings when it has no error.
pub fn check(
    file: &Path,
    overrides: &[(String, String)],
) -> Result<(project::Outline, usize), Exit> {
    let loaded = project::check(file, read(file)?, overrides, &mut read_referenced);
    print(&loaded.reports);
    match &loaded.outline {
        Some(outline) => Ok((outline.clone(), loaded.warnings())),
        None => Err(failed(file, &loaded)),
    }
}

/// [`check`] printing nothing: every file's report and the outline, for `wmm check --format
/// json|sarif`. Only a mission file that cannot be read is an error here (said on standard
/// error).
pub fn check_quietly(file: &Path, overrides: &[(String, String)]) -> Result<project::Loaded, Exit> {
    Ok(project::check(
        file,
        read(file)?,
        overrides,
        &mut read_referenced,
    ))
}

/// Validates a robot file's text into a model, reading the files it refers to (a URDF arm)
/// relative to its folder; prints the diagnostics of a bad one, in the file they are about.
pub fn robot(path: &Path, src: &str) -> Result<Wmm, Exit> {
    project::load_robot(path, src, &mut read_referenced).map_err(|report| {
        print(std::slice::from_ref(&report));
        eprintln!("error: the robot file `{}` is not valid", path.display());
        Exit::InvalidInput
    })
}

/// A loaded mission this version can execute; otherwise says what it cannot, and exits 1.
pub fn runnable(l: &Loaded) -> Result<(), Exit> {
    match support::unsupported_on(&l.mission, &l.model) {
        None => Ok(()),
        Some(what) => {
            eprintln!(
                "error: this version of wmm checks but does not yet execute {what}\n  help: \
                 `wmm check` validates the mission; to run it now, remove that construct"
            );
            Err(Exit::InvalidInput)
        }
    }
}
