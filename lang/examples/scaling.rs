//! Prints the time to compile generated missions of growing size (a quick look at the growth;
//! the benchmark `cargo bench -p wmm-lang --bench check` is the measurement).
#![allow(clippy::print_stdout)]

#[path = "../benches/common/mod.rs"]
mod common;

use common::mission;

fn main() {
    for lines in [25_000, 50_000, 100_000, 200_000, 400_000] {
        let src = mission(lines);
        let mut best = f64::INFINITY;
        for _ in 0..5 {
            let t = std::time::Instant::now();
            let c = wmm_lang::compile(&src);
            best = best.min(t.elapsed().as_secs_f64());
            assert!(!c.has_errors());
        }
        println!(
            "{lines:>7} lines: {:.1} ms ({:.2} us/line)",
            best * 1e3,
            best * 1e6 / lines as f64
        );
    }
}
