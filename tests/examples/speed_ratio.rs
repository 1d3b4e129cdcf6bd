//! The end-effector's real speed against the speed the controller asks for, on every shipped
//! mission (seed 1), as docs/results.md reports it: the worst ratio where the set-point moves at
//! 5 cm/s or more (what tests/tests/missions.rs bounds by 1.2) and at 2 cm/s or more.
//!
//! ```text
//! cargo run --release -p wmm-tests --example speed_ratio
//! ```
#![allow(clippy::print_stdout, clippy::disallowed_macros)]

use wmm_tests::{Recorder, rel, run_sim, shipped_missions, speed_over_asked};

fn main() {
    println!("| mission | worst, set-point ≥ 5 cm/s | worst, set-point ≥ 2 cm/s |");
    println!("|---|---|---|");
    for path in shipped_missions() {
        let mut rec = Recorder::default();
        let (mission, _) = run_sim(&path, &mut rec, |c| c);
        let worst = |min_speed: f64| {
            speed_over_asked(&mission, &rec.samples, min_speed)
                .into_iter()
                .max_by(|a, b| a.0.total_cmp(&b.0))
                .map_or("—".to_string(), |(r, t, state)| {
                    format!("{r:.2} ({state}, {t:.2} s)")
                })
        };
        println!("| {} | {} | {} |", rel(&path), worst(0.05), worst(0.02));
    }
}
