//! The end-effector's real speed against the speed the controller asks for, on every shipped
//! mission (seed 1), as docs/results.md reports it: the worst ratio of a tick where the
//! set-point moves at 5 cm/s or more (what tests/tests/missions.rs bounds by 1.2); over 0.1 s
//! windows where the asked speed is 2 cm/s or more (bounded by 1.2 too); and over those
//! windows at every speed, the most the tool outruns 1.2 times the asked speed beyond the
//! drives' lag (bounded by 1 mm/s).
//!
//! ```text
//! cargo run --release -p wmm-tests --example speed_ratio
//! ```
#![allow(clippy::print_stdout, clippy::disallowed_macros)]

use wmm_tests::{Recorder, rel, run_sim, shipped_missions, speed_over_asked, windowed_speeds};

fn main() {
    println!(
        "| mission | worst tick, set-point ≥ 5 cm/s | worst 0.1 s, asked ≥ 2 cm/s | most beyond 1.2 × asked + lag, any speed |"
    );
    println!("|---|---|---|---|");
    for path in shipped_missions() {
        let mut rec = Recorder::default();
        let (mission, _) = run_sim(&path, &mut rec, |c| c);
        let ticks = speed_over_asked(&mission, &rec.samples, 0.05)
            .into_iter()
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .map_or("—".to_string(), |(r, t, state)| {
                format!("{r:.2} ({state}, {t:.2} s)")
            });
        let windows = windowed_speeds(&mission, &rec.samples, 0.1);
        let ratio = windows
            .iter()
            .filter(|w| w.asked >= 0.02)
            .max_by(|a, b| (a.real / a.asked).total_cmp(&(b.real / b.asked)))
            .map_or("—".to_string(), |w| {
                format!("{:.2} ({}, {:.2} s)", w.real / w.asked, w.state, w.t)
            });
        let beyond = windows
            .iter()
            .map(|w| (w.real - 1.2 * w.asked - w.lag, w))
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .map_or("—".to_string(), |(x, w)| {
                format!("{:.1} mm/s ({}, {:.2} s)", x.max(0.0) * 1e3, w.state, w.t)
            });
        println!("| {} | {ticks} | {ratio} | {beyond} |", rel(&path));
    }
}
