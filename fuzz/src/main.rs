//! `wmm-fuzz`: wmm's fuzzing harness, on stable Rust. Each target starts from the inputs shipped
//! in the repository (missions, robot, scene and URDF files, recorded inputs, protocol frames),
//! mutates them with a seeded generator ([`mutate`]), feeds them to the parser or decoder and
//! checks what must hold ([`targets`]); an input that does something new (another set of
//! diagnostics, another error) joins the corpus. A panic, a broken property or an input slower
//! than 1 s is a failure, saved under `--artifacts` to be replayed with `--replay`; an input
//! still running after 10 s aborts the run (a hang), saved likewise.
//!
//! ```text
//! cargo run --release -p wmm-fuzz -- --seconds 20            # every target, 20 s each (CI)
//! cargo run --release -p wmm-fuzz -- mission --inputs 1000000 --seed 7   # a campaign
//! cargo run --release -p wmm-fuzz -- mission --replay target/fuzz/mission-panic-1234.bin
//! ```
#![allow(clippy::print_stdout, clippy::print_stderr)]

mod mutate;
mod runner;
mod targets;

use std::{path::PathBuf, process::ExitCode};

use clap::Parser;

#[derive(Debug, Parser)]
#[command(
    name = "wmm-fuzz",
    about = "Fuzz wmm's parsers and decoders from the shipped inputs"
)]
struct Args {
    /// The targets to run (all when none): mission, robot, scene, urdf, csv, protocol.
    targets: Vec<String>,
    /// Stop each target after this many seconds.
    #[arg(long)]
    seconds: Option<f64>,
    /// Stop each target after this many inputs.
    #[arg(long)]
    inputs: Option<u64>,
    /// The generator's seed: the same seed makes the same inputs.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Where failing inputs are written.
    #[arg(long, default_value = "target/fuzz")]
    artifacts: PathBuf,
    /// Run one saved input through the (one) target and say what it does.
    #[arg(long)]
    replay: Option<PathBuf>,
    /// List the targets, what each tests and how many seeds it starts from.
    #[arg(long)]
    list: bool,
}

fn main() -> ExitCode {
    let args = Args::parse();
    let files = match targets::Files::load() {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let all = targets::all(&files);
    let known: Vec<&str> = all.iter().map(|t| t.name).collect();
    if let Some(bad) = args.targets.iter().find(|t| !known.contains(&t.as_str())) {
        eprintln!(
            "error: no target `{bad}`\n  help: the targets are {}",
            known.join(", ")
        );
        return ExitCode::from(2);
    }
    let chosen: Vec<&targets::Target> = all
        .iter()
        .filter(|t| args.targets.is_empty() || args.targets.iter().any(|a| a == t.name))
        .collect();
    if args.list {
        for t in &chosen {
            println!("{:<9} {:>4} seeds  {}", t.name, t.seeds.len(), t.about);
        }
        return ExitCode::SUCCESS;
    }
    if let Some(path) = &args.replay {
        let [target] = chosen[..] else {
            eprintln!("error: `--replay` needs exactly one target");
            return ExitCode::from(2);
        };
        return match std::fs::read(path) {
            Ok(input) => {
                let verdict = runner::replay(target, &files, &input);
                println!("{}: {verdict}", path.display());
                if verdict.starts_with("ok") {
                    ExitCode::SUCCESS
                } else {
                    ExitCode::FAILURE
                }
            }
            Err(e) => {
                eprintln!("error: {}: {e}", path.display());
                ExitCode::from(2)
            }
        };
    }
    let limits = runner::Limits {
        seconds: args.seconds.unwrap_or(if args.inputs.is_some() {
            f64::INFINITY
        } else {
            20.0
        }),
        inputs: args.inputs.unwrap_or(u64::MAX),
    };
    if limits.seconds.is_nan() || limits.seconds <= 0.0 {
        eprintln!("error: `--seconds` must be a positive number");
        return ExitCode::from(2);
    }
    if std::fs::create_dir_all(&args.artifacts).is_err() {
        eprintln!("error: cannot create {}", args.artifacts.display());
        return ExitCode::from(2);
    }
    runner::quiet_panics();
    println!(
        "{:<9} {:>10} {:>8} {:>10} {:>6} {:>9} {:>6} {:>9} {:>7}",
        "target", "inputs", "seconds", "inputs/s", "panics", "property", "slow", "max ms", "corpus"
    );
    let mut failed = false;
    for (k, target) in chosen.iter().enumerate() {
        let seed = args.seed.wrapping_add(k as u64);
        let r = runner::fuzz(target, &files, seed, &limits, &args.artifacts);
        println!(
            "{:<9} {:>10} {:>8.1} {:>10.0} {:>6} {:>9} {:>6} {:>9.1} {:>7}",
            target.name,
            r.inputs,
            r.seconds,
            r.inputs as f64 / r.seconds.max(1e-9),
            r.panics,
            r.violations,
            r.slow,
            r.max_ms,
            r.corpus
        );
        for f in &r.failures {
            println!("  {f}");
        }
        failed |= r.panics + r.violations + r.slow > 0;
    }
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}
