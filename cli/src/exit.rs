//! What a command ends with: the process exit codes of `wmm`, and standard output written so
//! that a reader that goes away is not an error. `main` turns the one into the process's code.

/// Process exit codes of `wmm`, one per kind of outcome.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Exit {
    /// 0: the command did what was asked (`check`: no error; `run`, `dry-run`: the mission
    /// ended in a success state).
    Success = 0,
    /// 1: an input file has errors (mission or robot); the diagnostics were printed.
    InvalidInput = 1,
    /// 2: the command line is wrong (unknown subcommand or option; printed by clap).
    Usage = 2,
    /// 3: the mission ran and ended in a failure state, or timed out.
    MissionFailed = 3,
    /// 4: a file could not be read or written, or the backend failed.
    Io = 4,
    /// 130: the run was interrupted (Ctrl-C); the robot was stopped and the trace finished.
    Interrupted = 130,
    /// 143: the run was terminated (SIGTERM), as by Ctrl-C: the robot stopped, the trace
    /// finished.
    Terminated = 143,
}

/// Writes `text` to standard output; a reader that went away (`| head`) is not an error, any
/// other failure is an I/O one.
pub fn write_stdout(text: &str) -> Exit {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Exit::Success,
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Exit::Success,
        Err(e) => {
            eprintln!("error: cannot write to standard output: {e}");
            Exit::Io
        }
    }
}
