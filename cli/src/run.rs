//! `wmm dry-run FILE` and `wmm run FILE`: execute a mission, print its timeline, record a trace.

use std::{
    fs::File,
    io::{BufWriter, IsTerminal as _},
    path::Path,
    sync::{
        Arc, OnceLock,
        atomic::{AtomicBool, Ordering},
    },
};

use wmm_runtime::{
    RunConfig,
    backend::sim::{Sim, SimConfig},
    backend::{Backend, Kinematic},
    files::{
        description::{Description, describe},
        meshes,
    },
    run::Progress,
    trace::{
        self, NoTrace, RunOutcome, TraceSink,
        mcap::{Compression, McapTrace},
        metadata::{Metadata, RunRecord, real_time_line},
        wire::Encoding,
    },
};

use crate::{exit::Exit, load};

/// The longest `--max-time`, s (115 days: beyond it a duration is a typo, not a mission).
const MAX_TIME_S: f64 = 1e7;

/// The longest `--timeout` or `--watchdog`, ms (an hour).
const MAX_WAIT_MS: f64 = 3.6e6;

/// `--max-time`: seconds, a number in (0, 1e7].
pub(crate) fn parse_max_time(s: &str) -> Result<f64, String> {
    parse_in(s, MAX_TIME_S, "s")
}

/// `--timeout`, `--watchdog`: milliseconds, a number in (0, 3.6e6] (an hour).
pub(crate) fn parse_ms(s: &str) -> Result<f64, String> {
    parse_in(s, MAX_WAIT_MS, "ms")
}

fn parse_in(s: &str, max: f64, unit: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number of {unit}"))?;
    if v.is_finite() && v > 0.0 && v <= max {
        Ok(v)
    } else {
        Err(format!("{v:?} {unit} is not in (0, {max:e}] {unit}"))
    }
}

/// Bounds and parameters every run takes.
#[derive(Debug, Clone, clap::Args)]
pub struct Limits {
    /// Stop the run, as timed out, after this much mission time (s) [default: the sum of the
    /// mission's task timeouts, or 600 when a task has none]
    #[arg(long, value_name = "SECONDS", value_parser = parse_max_time)]
    pub(crate) max_time: Option<f64>,
    /// Override a mission parameter: `--set speed=0.2m/s` (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_set)]
    pub(crate) set: Vec<(String, String)>,
    /// With `run`: the largest trace to write, MB; the run stops there, the trace finished.
    #[arg(long, value_name = "MB", default_value_t = 1024)]
    pub(crate) max_trace_mb: u64,
    /// With `--trace`: how the trace's chunks are compressed: `zstd`, `lz4` or `none`.
    #[arg(long, value_name = "KIND", default_value = "zstd", value_parser = parse_compression())]
    pub(crate) compression: Compression,
    /// With `--trace`: how the channels are encoded: `protobuf` (Foxglove's schemas and wmm's
    /// per-tick channels in Protobuf, the ROS messages in CDR: what Foxglove and Rerun both
    /// read, and the smaller and quicker to write), or `json` (readable by any MCAP reader as
    /// text). `/wmm/events` is JSON either way.
    #[arg(long, value_name = "KIND", default_value = "protobuf", value_parser = parse_encoding())]
    pub(crate) encoding: Encoding,
    /// With `run` and `dry-run`: print the run as one JSON document instead of the timeline
    /// (the mission, robot, backend, period, the result, the final state and configuration,
    /// every event as the trace records it, the timeline's lines; with a trace, its path and
    /// the real-time factor).
    #[arg(long)]
    pub(crate) json: bool,
    /// Seed of the simulator's sensor noise (same seed, same trace).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub(crate) seed: u64,
}

/// The compressions by name (their names listed, for the help and the shells' completions).
fn parse_compression() -> impl clap::builder::TypedValueParser<Value = Compression> {
    use clap::builder::TypedValueParser as _;
    clap::builder::PossibleValuesParser::new(["zstd", "lz4", "none"])
        .try_map(|name: String| Compression::parse(&name))
}

/// The encodings by name (listed likewise).
fn parse_encoding() -> impl clap::builder::TypedValueParser<Value = Encoding> {
    use clap::builder::TypedValueParser as _;
    clap::builder::PossibleValuesParser::new(["protobuf", "json"])
        .try_map(|name: String| Encoding::parse(&name))
}

pub fn parse_set(text: &str) -> Result<(String, String), String> {
    match text.split_once('=') {
        Some((name, value)) if !name.trim().is_empty() => {
            Ok((name.trim().to_string(), value.trim().to_string()))
        }
        _ => Err(format!(
            "`{text}` is not NAME=VALUE, e.g. `--set speed=0.2m/s`"
        )),
    }
}

/// The flags the signals raise, installed once: the first, by Ctrl-C (SIGINT) or SIGTERM,
/// asks the run loop to stop the robot and end the run, the trace finished; the second says
/// SIGTERM was among them (exit 143 rather than 130). A handler that cannot be installed
/// leaves that signal's default behaviour.
fn signal_flags() -> (&'static AtomicBool, &'static AtomicBool) {
    static FLAGS: OnceLock<(Arc<AtomicBool>, Arc<AtomicBool>)> = OnceLock::new();
    let (stop, term) = FLAGS.get_or_init(|| {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let (stop, term) = (
            Arc::new(AtomicBool::new(false)),
            Arc::new(AtomicBool::new(false)),
        );
        for signal in [SIGINT, SIGTERM] {
            let _ = signal_hook::flag::register(signal, Arc::clone(&stop));
        }
        let _ = signal_hook::flag::register(SIGTERM, Arc::clone(&term));
        (stop, term)
    });
    (stop, term)
}

fn config(limits: &Limits, mission: &wmm_lang::ir::Mission) -> RunConfig {
    let (stop, _) = signal_flags();
    RunConfig {
        max_time_s: limits
            .max_time
            .unwrap_or_else(|| mission.default_max_time_s()),
        interrupt: Some(stop),
        progress: std::io::stderr()
            .is_terminal()
            .then_some(progress as fn(&Progress<'_>)),
        ..RunConfig::default()
    }
}

/// The progress line on a terminal's standard error: mission time, the bar towards the time
/// limit, the current state. Rewritten in place; cleared at the end.
fn progress(p: &Progress<'_>) {
    let frac = (p.t / p.max_time_s).clamp(0.0, 1.0);
    let width = 30;
    let done = (frac * width as f64).round() as usize;
    eprint!(
        "\r{:>9.2} s [{}{}] {:<20}",
        p.t,
        "=".repeat(done),
        " ".repeat(width - done),
        p.state
    );
}

/// Clears the progress line, if one was drawn.
fn clear_progress(config: &RunConfig) {
    if config.progress.is_some() {
        eprint!("\r{:width$}\r", "", width = 64);
    }
}

/// The built-in dynamic simulator (`wmm run`): the mission's actuator period, the seed.
pub(crate) fn simulator<'l>(l: &'l load::Loaded, limits: &Limits) -> Box<dyn Backend + 'l> {
    Box::new(Sim::new(
        &l.model,
        l.scene.as_ref(),
        SimConfig {
            seed: limits.seed,
            ..SimConfig::for_mission(&l.model, &l.mission)
        },
    ))
}

/// The ideal robot of `wmm dry-run`: kinematic (with the scene's compliant surfaces); the
/// simulator under `control torque` (an ideal robot takes no torques).
fn ideal<'l>(l: &'l load::Loaded, limits: &Limits) -> Box<dyn Backend + 'l> {
    match l.mission.control {
        wmm_lang::ir::Control::Torque => simulator(l, limits),
        wmm_lang::ir::Control::Kinematic => {
            Box::new(Kinematic::in_scene(&l.model, l.scene.as_ref()))
        }
    }
}

/// A run that could not go on: a mission this version does not execute is bad input (1); a
/// backend or trace failure is an I/O failure (4).
fn run_error(e: &wmm_runtime::run::RunError) -> Exit {
    eprintln!("error: {e}");
    match e {
        // What the mission asks of its robot: a problem of the input files.
        wmm_runtime::run::RunError::Unsupported(_) | wmm_runtime::run::RunError::Config(_) => {
            Exit::InvalidInput
        }
        _ => Exit::Io,
    }
}

fn exit_for(outcome: RunOutcome) -> Exit {
    match outcome {
        RunOutcome::Success => Exit::Success,
        RunOutcome::Failure | RunOutcome::TimedOut => Exit::MissionFailed,
        RunOutcome::Interrupted if signal_flags().1.load(Ordering::Relaxed) => Exit::Terminated,
        RunOutcome::Interrupted => Exit::Interrupted,
        // The link or the robot failed: like any other backend failure.
        RunOutcome::Fault => Exit::Io,
    }
}

/// The mission's parameters as `name=value` (with `(--set)` for overrides), comma-separated.
fn parameters(m: &wmm_lang::ir::Mission) -> String {
    m.params
        .iter()
        .map(|p| {
            format!(
                "{}={}{}",
                p.name,
                p.text,
                if p.overridden { " (--set)" } else { "" }
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The run's start on the wall clock, ns since the Unix epoch, for the trace's log times:
/// `SOURCE_DATE_EPOCH` (seconds, the reproducible-builds convention) when set, so that a run
/// gives the same bytes twice; the clock otherwise.
fn start_unix_ns() -> u64 {
    if let Ok(s) = std::env::var("SOURCE_DATE_EPOCH") {
        match s.trim().parse::<u64>() {
            Ok(secs) => return secs.saturating_mul(1_000_000_000),
            Err(_) => eprintln!(
                "warning: SOURCE_DATE_EPOCH=`{s}` is not a whole number of seconds: the trace's \
                 log times start from the clock"
            ),
        }
    }
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

/// Runs the loaded mission on `backend` into `sink`, with the progress line while it runs.
fn execute(
    l: &load::Loaded,
    backend: &mut dyn Backend,
    sink: &mut dyn TraceSink,
    limits: &Limits,
) -> Result<wmm_runtime::RunSummary, wmm_runtime::run::RunError> {
    let run_config = config(limits, &l.mission);
    let result = wmm_runtime::run_in(
        &l.mission,
        &l.model,
        &wmm_runtime::World {
            scene: l.scene.as_ref(),
            inputs: &l.inputs,
        },
        backend,
        sink,
        &run_config,
    );
    clear_progress(&run_config);
    result
}

/// `wmm dry-run`: on the ideal robot; with `--trace`, the trace written as `wmm run` writes it.
pub fn dry_run(file: &Path, trace_path: Option<&Path>, limits: &Limits) -> Exit {
    let l = match load::load(file, &limits.set) {
        Ok(l) => l,
        Err(exit) => return exit,
    };
    if let Err(exit) = load::runnable(&l) {
        return exit;
    }
    let mut backend = ideal(&l, limits);
    let Some(trace_path) = trace_path else {
        return match execute(&l, backend.as_mut(), &mut NoTrace, limits) {
            Ok(summary) => match crate::exit::write_stdout(&report(&summary, limits, None)) {
                Exit::Success => exit_for(summary.outcome),
                failed => failed,
            },
            Err(e) => run_error(&e),
        };
    };
    traced(&l, file, trace_path, backend.as_mut(), limits)
}

/// The mapping a `ros2://` URL names (`map=FILE`), or the defaults.
pub(crate) fn ros2_mapping(
    endpoint: &wmm_runtime::backend::ros2::graph::Endpoint,
) -> Result<wmm_runtime::backend::ros2::Mapping, Exit> {
    let Some(path) = &endpoint.map else {
        return Ok(wmm_runtime::backend::ros2::Mapping::default());
    };
    let src = std::fs::read_to_string(path).map_err(|e| {
        eprintln!("error: cannot read the ROS 2 mapping `{path}`: {e}");
        Exit::Io
    })?;
    wmm_runtime::backend::ros2::Mapping::parse(&src).map_err(|e| {
        eprintln!(
            "error: {path}: {e}\n  help: a mapping is `Mapping(joint_states: \"joint_states\", odometry: \"odom\", ...)` (docs/ros2.md)"
        );
        Exit::Usage
    })
}

/// A ROS 2 robot at `url` (`ros2://tcp/HOST:PORT?...`, docs/ros2.md).
fn ros2(l: &load::Loaded, url: &str, timeout_ms: f64) -> Result<Box<dyn Backend>, Exit> {
    let endpoint = wmm_runtime::backend::ros2::graph::parse_url(url).map_err(|e| {
        eprintln!("error: {e}");
        Exit::Usage
    })?;
    if !(timeout_ms > 0.0 && timeout_ms.is_finite()) {
        eprintln!("error: `--timeout {timeout_ms}` must be a positive number of milliseconds");
        return Err(Exit::Usage);
    }
    let mapping = ros2_mapping(&endpoint)?;
    let signals = wmm_runtime::run::support::signal_names(&l.mission);
    let timeout = std::time::Duration::from_secs_f64(timeout_ms / 1e3);
    match wmm_runtime::backend::ros2::Ros2::connect(url, &l.model, &mapping, &signals, timeout) {
        Ok(r) => Ok(Box::new(r)),
        Err(e) => {
            eprintln!("error: {}", e.0);
            Err(Exit::Io)
        }
    }
}

/// A remote robot at `url` (`tcp://HOST:PORT`).
fn remote(l: &load::Loaded, url: &str, timeout_ms: f64) -> Result<Box<dyn Backend>, Exit> {
    let Some(address) = url.strip_prefix("tcp://") else {
        eprintln!(
            "error: `--backend {url}` is not a robot address\n  help: write `tcp://HOST:PORT`, e.g. `tcp://127.0.0.1:7447` for `wmm sim serve`"
        );
        return Err(Exit::Usage);
    };
    if std::net::ToSocketAddrs::to_socket_addrs(address).is_err() {
        eprintln!(
            "error: `{address}` in `--backend {url}` is not HOST:PORT\n  help: e.g. `tcp://127.0.0.1:7447` for `wmm sim serve`"
        );
        return Err(Exit::Usage);
    }
    if !(timeout_ms > 0.0 && timeout_ms.is_finite()) {
        eprintln!("error: `--timeout {timeout_ms}` must be a positive number of milliseconds");
        return Err(Exit::Usage);
    }
    let timeout = std::time::Duration::from_secs_f64(timeout_ms / 1e3);
    match wmm_runtime::backend::remote::Remote::connect(address, &l.model, timeout) {
        Ok(r) => Ok(Box::new(r)),
        Err(e) => {
            eprintln!("error: {}", e.0);
            Err(Exit::Io)
        }
    }
}

pub fn run(
    file: &Path,
    trace_path: Option<&Path>,
    backend_url: Option<&str>,
    timeout_ms: f64,
    limits: &Limits,
) -> Exit {
    let l = match load::load(file, &limits.set) {
        Ok(l) => l,
        Err(exit) => return exit,
    };
    if let Err(exit) = load::runnable(&l) {
        return exit;
    }
    // Connect first: a robot that cannot be reached leaves no empty trace behind.
    let mut backend = match backend_url {
        None => simulator(&l, limits),
        Some(url) if url.starts_with("ros2://") => match ros2(&l, url, timeout_ms) {
            Ok(b) => b,
            Err(exit) => return exit,
        },
        Some(url) => match remote(&l, url, timeout_ms) {
            Ok(b) => b,
            Err(exit) => return exit,
        },
    };
    let default_path;
    let trace_path = match trace_path {
        Some(p) => p,
        None => {
            let stem = if load::is_stdin(file) {
                "stdin".into()
            } else {
                file.file_stem()
                    .map_or("trace".into(), |s| s.to_string_lossy())
            };
            default_path = std::path::PathBuf::from(format!("{stem}.mcap"));
            &default_path
        }
    };
    traced(&l, file, trace_path, backend.as_mut(), limits)
}

/// What a run prints on standard output: its timeline, or with `--json` one JSON document
/// (with the trace's path and the run's times when it wrote one).
fn report(
    summary: &wmm_runtime::RunSummary,
    limits: &Limits,
    traced: Option<(&Path, Option<&RunRecord>)>,
) -> String {
    let timeline = trace::timeline(summary);
    if !limits.json {
        return timeline;
    }
    let mut doc = serde_json::json!({
        "mission": summary.mission,
        "robot": summary.robot,
        "backend": summary.backend,
        "period_s": summary.period_s,
        "operational": summary.operational.name(),
        "weight": match summary.weight {
            wmm_lang::ir::Weight::Identity => "identity",
            wmm_lang::ir::Weight::Inertia => "inertia",
        },
        "outcome": summary.outcome,
        "final_state": summary.final_state,
        "t_end": summary.t_end,
        "ticks": summary.ticks,
        "final_xi": summary.final_xi,
        "last_target": summary.last_target,
        "final_q": summary.final_q,
        "true_xi": summary.true_xi,
        "events": summary.events,
        "timeline": timeline.lines().collect::<Vec<_>>(),
    });
    if let Some((path, run)) = traced {
        doc["trace"] = serde_json::json!(path.display().to_string());
        if let Some(run) = run {
            doc["wall_s"] = serde_json::json!(run.wall_s);
            doc["real_time_factor"] = serde_json::json!(run.real_time_factor());
        }
    }
    format!("{doc:#}\n")
}

/// The robot's description for the trace at `trace_path`: a URDF arm's local meshes copied
/// into `TRACE.assets/` beside it and referred to there by their `file://` URLs (a warning for
/// each one that is not there: the trace refers to it as the URDF writes it).
fn described(
    l: &load::Loaded,
    trace_path: &Path,
) -> Result<(Description, Vec<meshes::Asset>), String> {
    let mut d = describe(&l.model)?;
    let Some(u) = &l.model.urdf else {
        return Ok((d, Vec::new()));
    };
    let urdf_path = l
        .robot_path
        .parent()
        .unwrap_or(Path::new("."))
        .join(&u.file);
    let urdf_dir = urdf_path.parent().unwrap_or(Path::new("."));
    let dir = trace_path.with_extension("assets");
    let packaged = meshes::package(&d.urdf, &u.text, urdf_dir, &dir).map_err(|e| {
        format!(
            "cannot copy the URDF's meshes into `{}`: {e}",
            dir.display()
        )
    })?;
    for m in &packaged.missing {
        eprintln!(
            "warning: the mesh `{}` of {}:{} is not there (no file {}): the trace refers to it \
             as written, and a viewer will not draw it",
            m.written,
            urdf_path.display(),
            m.line,
            m.path.display()
        );
    }
    if let Some(a) = packaged.assets.first() {
        eprintln!(
            "meshes: {} copied into {}",
            packaged.assets.len(),
            a.copy.parent().unwrap_or(&dir).display()
        );
    }
    d.urdf = packaged.urdf;
    Ok((d, packaged.assets))
}

/// Runs the loaded mission on `backend`, recording its trace into `trace_path`; prints the
/// timeline, then the trace's path on standard error.
fn traced(
    l: &load::Loaded,
    file: &Path,
    trace_path: &Path,
    backend: &mut dyn Backend,
    limits: &Limits,
) -> Exit {
    let out = match File::create(trace_path) {
        Ok(f) => BufWriter::new(f),
        Err(e) => {
            eprintln!(
                "error: cannot create the trace `{}`: {e}",
                trace_path.display()
            );
            return Exit::Io;
        }
    };
    let metadata = Metadata {
        mission: l.mission.name.clone(),
        mission_file: file.display().to_string(),
        mission_source: l.source.clone(),
        robot: l.model.name.clone(),
        robot_file: l.robot_path.display().to_string(),
        platform_index: Some(l.model.platform_index()),
        constraints: l
            .mission
            .constraints
            .iter()
            .map(|c| c.name.clone())
            .collect(),
        scene_file: l
            .scene_path
            .as_ref()
            .map_or(String::new(), |p| p.display().to_string()),
        backend: backend.name(),
        seed: Some(limits.seed),
        wmm_version: env!("CARGO_PKG_VERSION").to_string(),
        parameters: parameters(&l.mission),
        start_unix_ns: Some(start_unix_ns()),
    };
    let (description, assets) = match described(l, trace_path) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("error: {e}");
            return Exit::Io;
        }
    };
    let mut sink = match McapTrace::encoded(out, &metadata, limits.compression, limits.encoding)
        .and_then(|t| t.with_description(&l.model, l.scene.as_ref(), description, &assets))
        .map(|t| {
            t.with_cap(limits.max_trace_mb.saturating_mul(1_000_000))
                .in_background()
        }) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return Exit::Io;
        }
    };
    let started = std::time::Instant::now();
    let result = execute(l, backend, &mut sink, limits);
    let run = result.as_ref().ok().map(|s| RunRecord {
        mission_s: s.t_end,
        wall_s: started.elapsed().as_secs_f64(),
    });
    // Finish the file whatever happened, so that what was recorded stays readable.
    let finished = match &run {
        Some(run) => sink.finish_with(run),
        None => sink.finish(),
    };
    let summary = match result {
        Ok(s) => s,
        Err(e) => return run_error(&e),
    };
    if let Err(e) = finished {
        eprintln!("error: {e}");
        return Exit::Io;
    }
    let written =
        crate::exit::write_stdout(&report(&summary, limits, Some((trace_path, run.as_ref()))));
    eprintln!("trace: {}", trace_path.display());
    if let Some(run) = &run {
        eprintln!("{}", real_time_line(run));
    }
    match written {
        Exit::Success => exit_for(summary.outcome),
        failed => failed,
    }
}
