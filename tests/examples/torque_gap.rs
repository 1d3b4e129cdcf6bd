//! How far a mission run under `control torque` ends from the same mission under velocity
//! control (the tool's position, m), at the periods given, with the time each constraint is
//! active in both runs: the figure docs/results.md quotes for the tele-operation.
//!
//! ```text
//! cargo run --release -p wmm-tests --example torque_gap -- missions/teleop.wmm 5 10 20
//! ```
#![allow(clippy::print_stdout, clippy::disallowed_macros)]

use std::collections::BTreeMap;

use wmm_tests::{Recorder, root, run_sim_with};

/// The seconds each constraint is the active one over a run.
fn active_time(samples: &[wmm_runtime::trace::Sample]) -> BTreeMap<String, f64> {
    let mut time = BTreeMap::new();
    for w in samples.windows(2) {
        if !w[0].constraint.is_empty() {
            *time.entry(w[0].constraint.clone()).or_insert(0.0) += w[1].t - w[0].t;
        }
    }
    time
}

fn main() {
    let mut args = std::env::args().skip(1);
    let mission = args
        .next()
        .unwrap_or_else(|| "missions/teleop.wmm".to_string());
    let periods: Vec<String> = args.collect();
    let file = root().join(&mission);
    let src = std::fs::read_to_string(&file).expect("the mission");
    let dir = std::env::temp_dir().join(format!("wmm-torque-gap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch");
    let periods = if periods.is_empty() {
        vec![String::new()]
    } else {
        periods
    };
    println!("| period | apart (mm) | kinematic: active s | torque: active s |");
    println!("|---|---|---|---|");
    for period in periods {
        let mut text = src.clone();
        if !period.is_empty() {
            let at = text.find("    period ").expect("a period line");
            let end = at + text[at..].find('\n').expect("a line");
            text.replace_range(at..end, &format!("    period {period} ms"));
        }
        let at = text.find("    robot ").expect("a robot line");
        let resolved = text.replace("\"../", &format!("\"{}/", root().display()));
        let kin_path = dir.join("kinematic.wmm");
        std::fs::write(&kin_path, &resolved).expect("written");
        let torque = format!("{}    control torque\n{}", &text[..at], &text[at..])
            .replace("\"../", &format!("\"{}/", root().display()));
        let tq_path = dir.join("torque.wmm");
        std::fs::write(&tq_path, torque).expect("written");
        let (mut rk, mut rt) = (Recorder::default(), Recorder::default());
        let (_, kin) = run_sim_with(&kin_path, &[], &mut rk, |c| c);
        let (_, tq) = run_sim_with(&tq_path, &[], &mut rt, |c| c);
        let linear = kin.final_xi.len().min(3);
        let apart = (0..linear)
            .map(|k| (kin.final_xi[k] - tq.final_xi[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        let fmt = |m: BTreeMap<String, f64>| {
            m.iter()
                .map(|(k, v)| format!("{k} {v:.2}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        println!(
            "| {} | {:.2} | {} | {} |",
            if period.is_empty() {
                "as written"
            } else {
                &period
            },
            apart * 1e3,
            fmt(active_time(&rk.samples)),
            fmt(active_time(&rt.samples))
        );
    }
}
