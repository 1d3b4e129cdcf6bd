//! How a mission's run on the simulator depends on the integration step: each mission run with
//! the step in contact (`step_s`) and away from the boards (`free_step_s`) set to each pair
//! given, against a reference integrated at 0.25 ms everywhere; prints a Markdown table of the
//! differences — the tool's true final position (x, y and z where the mission has it), the largest difference of the tool's path
//! tick by tick, of the true contact force (the period's peak) and of the events' times — and
//! the wall time of each run.
//!
//! ```text
//! cargo run --release -p wmm-tests --example step_convergence -- 1/5,2.5/5,5/5 missions/push_slide.wmm …
//! ```
//!
//! Each pair is `CONTACT/FREE` in ms.
#![allow(clippy::print_stdout, clippy::disallowed_macros)]

use std::{path::Path, time::Instant};

use wmm_runtime::backend::sim::SimConfig;
use wmm_tests::{Recorder, rel, root, run_sim};

/// The reference's step, s.
const REFERENCE_S: f64 = 2.5e-4;

struct Run {
    rec: Recorder,
    true_end: Vec<f64>,
    wall_s: f64,
}

fn run(path: &Path, contact_s: f64, free_s: f64) -> Run {
    let mut rec = Recorder::default();
    let start = Instant::now();
    let (_, summary) = run_sim(path, &mut rec, |c| SimConfig {
        step_s: contact_s,
        free_step_s: free_s,
        ..c
    });
    let wall_s = start.elapsed().as_secs_f64();
    let true_end = summary.true_xi.unwrap_or(summary.final_xi);
    Run {
        rec,
        true_end,
        wall_s,
    }
}

fn largest(a: impl Iterator<Item = f64>) -> f64 {
    a.fold(0.0, f64::max)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let pairs: Vec<(f64, f64)> = args
        .first()
        .map_or("1/5,2.5/5,5/5", String::as_str)
        .split(',')
        .map(|p| {
            let (c, f) = p.split_once('/').expect("a pair is CONTACT/FREE, ms");
            let ms = |s: &str| s.parse::<f64>().expect("a step in ms") * 1e-3;
            (ms(c), ms(f))
        })
        .collect();
    println!(
        "| mission | steps (contact/free) | tool's end | tool's path | force | events | wall |"
    );
    println!("|---|---|---|---|---|---|---|");
    for m in args.iter().skip(1) {
        let path = root().join(m);
        let reference = run(&path, REFERENCE_S, REFERENCE_S);
        for &(c, f) in &pairs {
            let r = run(&path, c, f);
            let end = largest(
                r.true_end
                    .iter()
                    .zip(&reference.true_end)
                    .take(3)
                    .map(|(a, b)| (a - b).abs()),
            );
            let ticks = r.rec.samples.iter().zip(&reference.rec.samples);
            let path_diff =
                largest(ticks.clone().map(|(a, b)| {
                    largest(a.xi.iter().zip(&b.xi).take(3).map(|(x, y)| (x - y).abs()))
                }));
            let force = largest(ticks.map(|(a, b)| {
                largest(
                    a.force_peak
                        .iter()
                        .zip(&b.force_peak)
                        .map(|(x, y)| (x - y).abs()),
                )
            }));
            if std::env::var_os("EVENTS").is_some() {
                for (a, b) in r.rec.events.iter().zip(&reference.rec.events) {
                    println!("{:.3} {:?}\n{:.3} {:?}", a.t, a.kind, b.t, b.kind);
                }
            }
            let events = if r.rec.events.len() == reference.rec.events.len() {
                format!(
                    "{:.3} s",
                    largest(
                        r.rec
                            .events
                            .iter()
                            .zip(&reference.rec.events)
                            .map(|(a, b)| (a.t - b.t).abs())
                    )
                )
            } else {
                format!(
                    "{} events, reference {}",
                    r.rec.events.len(),
                    reference.rec.events.len()
                )
            };
            println!(
                "| {} | {}/{} ms | {:.2e} m | {:.2e} m | {:.3} N | {} | {:.0} ms (reference {:.0} ms) |",
                rel(&path),
                c * 1e3,
                f * 1e3,
                end,
                path_diff,
                force,
                events,
                r.wall_s * 1e3,
                reference.wall_s * 1e3
            );
        }
    }
}
