//! `wmm`: lint, dry-run and run missions of wheeled mobile manipulators.
//!
//! Only this crate knows clap, the terminal, the file system and exit codes; `main` is the one
//! place that turns an outcome into an exit code.

// The CLI is the one crate that talks to the terminal.
#![allow(clippy::print_stdout, clippy::print_stderr)]

mod check;
mod exit;
mod fmt;
mod graph;
mod lines;
mod load;
mod lsp;
mod plot;
mod robot;
mod run;
mod sim;
mod trace;

use std::{path::PathBuf, process::ExitCode};

use clap::{CommandFactory as _, Parser, Subcommand};
use exit::Exit;

#[derive(Debug, Parser)]
#[command(
    name = "wmm",
    version,
    about = "Script, lint and run reactive missions of wheeled mobile manipulators"
)]
struct Cli {
    /// Colour in the diagnostics: `auto` (on a terminal, unless `NO_COLOR` is set), `always`
    /// or `never`.
    #[arg(long, global = true, value_enum, default_value = "auto")]
    color: load::Colour,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Check a mission (and the robot it names) without running it; prints every problem.
    Check {
        /// The mission file (`*.wmm`; `-`: standard input).
        file: PathBuf,
        /// Override a mission parameter: `--set speed=0.2m/s` (repeatable).
        #[arg(long = "set", value_name = "NAME=VALUE", value_parser = run::parse_set)]
        set: Vec<(String, String)>,
        /// How to report: `human` (rendered on standard error), `json` (one document on
        /// standard output: every diagnostic with its code, severity, file, line/column
        /// range, message, labels and help) or `sarif` (SARIF 2.1.0).
        #[arg(long, value_enum, default_value = "human")]
        format: check::Format,
    },
    /// Rewrite mission files in the canonical layout (comments kept); `--check` changes
    /// nothing and exits 1 if a file is not formatted.
    Fmt {
        /// Mission files (`*.wmm`; `-`: standard input, the formatted text on standard output).
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Only report files that are not formatted.
        #[arg(long)]
        check: bool,
    },
    /// Print a shell's completion script: `source <(wmm completions bash)`, or save it where
    /// the shell looks (bash's `~/.local/share/bash-completion/completions/wmm`, zsh's
    /// `_wmm` on `$fpath`, fish's `~/.config/fish/completions/wmm.fish`).
    Completions {
        /// The shell.
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
    /// Serve the Language Server Protocol on standard input and output, for an editor:
    /// diagnostics as you type, formatting, the outline, go to definition.
    Lsp,
    /// Print wmm's manual page (roff): `wmm man > wmm.1 && man ./wmm.1`; `--out DIR` writes
    /// it with a page per subcommand (`wmm-check.1`, `wmm-sim-serve.1`, ...).
    Man {
        /// Write every page into this folder instead.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// Print the mission's state machine as Graphviz DOT, or Mermaid with `--mermaid`.
    Graph {
        /// The mission file (`*.wmm`; `-`: standard input).
        file: PathBuf,
        /// Mermaid `stateDiagram-v2` instead of DOT.
        #[arg(long)]
        mermaid: bool,
    },
    /// Run a mission on the ideal kinematic backend and print its timeline; with `--trace`, also
    /// record its MCAP trace (to plot or compare beside a `wmm run`'s)
    DryRun {
        /// The mission file (`*.wmm`; `-`: standard input).
        file: PathBuf,
        /// Write the trace here (none without it)
        #[arg(long, value_name = "OUT.mcap")]
        trace: Option<PathBuf>,
        #[command(flatten)]
        limits: run::Limits,
    },
    /// Describe a robot file as the model sees it: wheels, degrees of mobility and
    /// steerability, Campion's type, control inputs.
    Robot {
        /// The robot file (`*.ron`).
        file: PathBuf,
        /// Print JSON (stable keys) with the whole resolved model.
        #[arg(long)]
        json: bool,
        /// Also give FK, J, S, B_bar and manipulability at the state in this JSON file:
        /// `{"q": [...]}` in the order [q_m, x, y, theta, phi, beta_oc, beta_c].
        #[arg(long, value_name = "STATE.json")]
        at: Option<PathBuf>,
        /// Operational coordinates for `--at`.
        #[arg(long, value_enum, default_value = "pose")]
        op: robot::Op,
        /// With `--at`, also the dynamics there: A, A_bar, C_bar_u (at the state's `u`),
        /// g_bar and the operational inverse inertia R.
        #[arg(long)]
        dynamics: bool,
        /// Print the robot as a URDF instead: the platform's link and wheels generated from
        /// the robot file, the arm as its URDF has it (meshes and all) or generated from its
        /// DH parameters — the trace's `/robot_description`.
        #[arg(long, conflicts_with_all = ["json", "at", "dynamics"])]
        urdf: bool,
    },
    /// Draw a trace's figures as SVG and PNG: operational velocity (planned, adapted, real), the
    /// constraints' indicators, the contact force, the planar paths among the obstacles.
    Plot {
        /// The trace (`*.mcap`).
        file: PathBuf,
        /// The folder to write them to [default: the trace's name with `.plots`].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// A second trace drawn over the first (its real speed, contact force and paths): with
        /// and without impact reduction, 10 against 20 ms, the simulator against `dry-run`.
        #[arg(long, value_name = "OTHER.mcap")]
        compare: Option<PathBuf>,
    },
    /// Read back a trace `wmm run` wrote: its summary, its events, or its states as CSV.
    Trace {
        #[command(subcommand)]
        what: TraceCommand,
    },
    /// Run a mission on the built-in simulator (or a remote robot with `--backend`), print its
    /// timeline and record an MCAP trace.
    Run {
        /// The mission file (`*.wmm`; `-`: standard input).
        file: PathBuf,
        /// Where to write the trace [default: the mission's name with `.mcap`, in the current
        /// directory].
        #[arg(long, value_name = "OUT.mcap")]
        trace: Option<PathBuf>,
        /// Drive a robot instead of the built-in simulator: `tcp://HOST:PORT` over wmm's
        /// protocol (docs/protocol.md; `wmm sim serve` is such a robot), or a ROS 2 robot over
        /// Zenoh, `ros2://tcp/HOST:PORT?domain=D&namespace=NS&map=FILE&clock=wall|robot`
        /// (docs/ros2.md; `wmm sim serve --ros2` is one).
        #[arg(long, value_name = "URL")]
        backend: Option<String>,
        /// With `--backend`: how long an observation may come after its cycle, ms.
        #[arg(long, value_name = "MS", default_value_t = 250.0, value_parser = run::parse_ms)]
        timeout: f64,
        #[command(flatten)]
        limits: run::Limits,
    },
    /// The built-in simulator as a robot on the network.
    Sim {
        #[command(subcommand)]
        what: SimCommand,
    },
}

#[derive(Debug, Subcommand)]
enum TraceCommand {
    /// The mission, robot, backend and seed, the messages, the events by kind, the result.
    Summary {
        /// The trace (`*.mcap`).
        file: PathBuf,
        /// Print one JSON document: the metadata, the messages by topic, the ticks, the
        /// real-time factor, the events by kind, the result.
        #[arg(long)]
        json: bool,
    },
    /// Every event, one per line, as the timeline prints them.
    Events {
        /// The trace (`*.mcap`).
        file: PathBuf,
    },
    /// The per-tick states, as CSV: one row per tick.
    Export {
        /// The trace (`*.mcap`).
        file: PathBuf,
        /// As CSV: the format, and the default (accepted for scripts that say it).
        #[arg(long)]
        csv: bool,
        /// Write to this file instead of standard output.
        #[arg(long, value_name = "OUT.csv")]
        out: Option<PathBuf>,
    },
}

#[derive(Debug, Subcommand)]
enum SimCommand {
    /// Serve the simulator of a mission's robot in its scene over wmm's protocol
    /// (docs/protocol.md), on 127.0.0.1, for `wmm run MISSION --backend tcp://127.0.0.1:PORT`.
    Serve {
        /// The mission file (`*.wmm`): its robot, scene and actuator period.
        file: PathBuf,
        /// The port (0: any free one; the address is printed).
        #[arg(long, default_value_t = 7447)]
        port: u16,
        /// Serve one client, then exit.
        #[arg(long)]
        once: bool,
        /// Stop the robot when no command comes for this long, ms.
        #[arg(long, value_name = "MS", default_value_t = 500.0, value_parser = run::parse_ms)]
        watchdog: f64,
        /// Inject a fault at a command: `nan@N`, `stale@N`, `range@N`, `late@N` (500 ms) or
        /// `drop@N` (repeatable), to try a client's fault handling.
        #[arg(long, value_name = "KIND@N", value_parser = sim::parse_fault)]
        fault: Vec<sim::Fault>,
        /// Script a signal the robot file declares: `NAME=VALUE@T` sets it to VALUE from T s
        /// on (repeatable; a declared signal reads 0 until then).
        #[arg(long, value_name = "NAME=VALUE@T", value_parser = sim::parse_signal)]
        signal: Vec<wmm_runtime::backend::remote::SignalStep>,
        /// Serve the robot over ROS 2 instead (rmw_zenoh's wire format, docs/ros2.md),
        /// listening at `ros2://tcp/HOST:PORT?domain=D&namespace=NS&map=FILE`: it steps one
        /// period per command (`clock=robot` on the client's side).
        #[arg(long, value_name = "URL")]
        ros2: Option<String>,
        /// With `--ros2`: run as a real robot does, one period of wall time after another on
        /// the newest command (`clock=wall` on the client's side), a command older than
        /// `--watchdog` replaced by zeros.
        #[arg(long, requires = "ros2")]
        real_time: bool,
        #[command(flatten)]
        limits: run::Limits,
    },
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let usage = e.use_stderr();
            let _ = e.print();
            return ExitCode::from(if usage {
                Exit::Usage as u8
            } else {
                Exit::Success as u8
            });
        }
    };
    load::set_colour(cli.color);
    let exit = match cli.command {
        Command::Check { file, set, format } => check::check(&file, &set, format),
        Command::Robot {
            file, urdf: true, ..
        } => robot::urdf(&file),
        Command::Robot {
            file,
            json,
            at,
            op,
            dynamics,
            urdf: false,
        } => robot::robot(&file, json, at.as_deref(), op, dynamics),
        Command::Fmt { files, check } => fmt::fmt(&files, check),
        Command::Graph { file, mermaid } => graph::graph(&file, mermaid),
        Command::Completions { shell } => {
            let mut script = Vec::new();
            clap_complete::generate(shell, &mut Cli::command(), "wmm", &mut script);
            exit::write_stdout(&String::from_utf8_lossy(&script))
        }
        Command::Lsp => lsp::serve(),
        Command::Man { out: Some(dir) } => {
            match std::fs::create_dir_all(&dir)
                .and_then(|()| clap_mangen::generate_to(Cli::command(), &dir))
            {
                Ok(()) => {
                    eprintln!("manual pages written into {}", dir.display());
                    Exit::Success
                }
                Err(e) => {
                    eprintln!(
                        "error: cannot write the manual pages into `{}`: {e}",
                        dir.display()
                    );
                    Exit::Io
                }
            }
        }
        Command::Man { out: None } => {
            let mut page = Vec::new();
            match clap_mangen::Man::new(Cli::command()).render(&mut page) {
                Ok(()) => exit::write_stdout(&String::from_utf8_lossy(&page)),
                Err(e) => {
                    eprintln!("error: cannot write the manual page: {e}");
                    Exit::Io
                }
            }
        }
        Command::DryRun {
            file,
            trace,
            limits,
        } => run::dry_run(&file, trace.as_deref(), &limits),
        Command::Run {
            file,
            trace,
            backend,
            timeout,
            limits,
        } => run::run(
            &file,
            trace.as_deref(),
            backend.as_deref(),
            timeout,
            &limits,
        ),
        Command::Sim { what } => match what {
            SimCommand::Serve {
                file,
                port,
                once,
                watchdog,
                fault,
                signal,
                ros2,
                real_time,
                limits,
            } => match ros2 {
                Some(url) => {
                    let pace = if real_time {
                        wmm_runtime::backend::ros2::Pace::RealTime {
                            watchdog: std::time::Duration::from_secs_f64(watchdog / 1e3),
                        }
                    } else {
                        wmm_runtime::backend::ros2::Pace::Commands
                    };
                    sim::serve_ros2(&file, &url, pace, &signal, &limits)
                }
                None => sim::serve(&file, port, once, watchdog, &fault, &signal, &limits),
            },
        },
        Command::Plot { file, out, compare } => {
            plot::plot(&file, out.as_deref(), compare.as_deref())
        }
        Command::Trace { what } => match what {
            TraceCommand::Summary { file, json } => trace::summary(&file, json),
            TraceCommand::Events { file } => trace::events(&file),
            TraceCommand::Export { file, csv: _, out } => trace::export_csv(&file, out.as_deref()),
        },
    };
    ExitCode::from(exit as u8)
}
