//! The impact peaks of a contact mission over operational periods and noise seeds, with and
//! without impact reduction, as the Markdown table docs/results.md shows:
//!
//! ```text
//! cargo run --release -p wmm-tests --example impact_sweep -- contact_transition.wmm 1,2,5,10,20 1,2,3,4,5
//! ```
//!
//! Further arguments, `NAME=VALUE`, override more of the mission's parameters in every run.
//! The mission (under missions/) takes `op_period` and `impact_gain` parameters. Each peak is
//! the largest contact force over the `press` task (the impact and the force loop's settling
//! after it): the true one (sampled at the simulation step) and what the force sensor gave the
//! controller, as overshoots over 10 N, and the impact's own peak (`first_peak`: the largest
//! true force until the first rebound, within 0.3 s).
#![allow(clippy::print_stdout, clippy::disallowed_macros)]

use wmm_tests::{Recorder, first_peak, impact_peaks, root, run_sim_with, state_span};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |k: usize, default: &'static str| args.get(k).map_or(default, |s| s.as_str());
    let mission = arg(0, "contact_transition.wmm");
    let periods: Vec<&str> = arg(1, "1,2,5,10,20").split(',').collect();
    let seeds: Vec<u64> = arg(2, "1,2,3,4,5")
        .split(',')
        .map(|s| s.parse().expect("a seed is a whole number"))
        .collect();
    let extra: Vec<(&str, &str)> = args
        .iter()
        .skip(3)
        .map(|a| a.split_once('=').expect("an override is NAME=VALUE"))
        .collect();
    let path = root().join("missions").join(mission);
    println!(
        "| period | seed | with: true | with: read | with: impact | without: true | without: read | without: impact |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for p in &periods {
        let period = format!("{p}ms");
        for &seed in &seeds {
            let mut cells = Vec::new();
            for gain in ["1", "0"] {
                let mut rec = Recorder::default();
                let mut overrides = vec![("op_period", period.as_str()), ("impact_gain", gain)];
                overrides.extend(&extra);
                let (_, sum) = run_sim_with(&path, &overrides, &mut rec, |c| {
                    wmm_runtime::backend::sim::SimConfig { seed, ..c }
                });
                let window = state_span(&rec.samples, "press");
                let (read, truth) = impact_peaks(&rec.samples, "press", window);
                let end = if sum.final_state == "finish" {
                    String::new()
                } else {
                    format!(" (ended in `{}`)", sum.final_state)
                };
                cells.push(format!("{:+.1} %{end}", (truth - 10.0) * 10.0));
                cells.push(format!("{:+.1} %", (read - 10.0) * 10.0));
                let first = first_peak(&rec.samples, "press", 0.3);
                cells.push(format!("{first:.1} N"));
            }
            println!("| {p} ms | {seed} | {} |", cells.join(" | "));
        }
    }
}
