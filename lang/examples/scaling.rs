//! Prints the time to compile generated missions of growing size (a quick look at the growth;
//! the benchmarks `cargo bench -p wmm-lang --bench check` and `cargo bench -p wmm-cli --bench
//! check` are the measurement). `scaling [bad] [LINES ...]`: `bad` measures the mission with an
//! error on every line; the sizes default to a ladder from 25 000 to 400 000 lines.
#![allow(clippy::print_stdout)]

#[path = "../benches/common/mod.rs"]
mod common;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let bad = args.iter().any(|a| a == "bad");
    let mut sizes: Vec<usize> = args.iter().filter_map(|a| a.parse().ok()).collect();
    if sizes.is_empty() {
        sizes = vec![25_000, 50_000, 100_000, 200_000, 400_000];
    }
    for lines in sizes {
        let src = if bad {
            common::mission_with_errors(lines)
        } else {
            common::mission(lines)
        };
        let mut best = f64::INFINITY;
        let mut diagnostics = 0;
        for _ in 0..5 {
            let t = std::time::Instant::now();
            let c = wmm_lang::compile(&src);
            best = best.min(t.elapsed().as_secs_f64());
            assert_eq!(c.has_errors(), bad);
            diagnostics = c.diagnostics.len();
        }
        println!(
            "{lines:>7} lines: {:.1} ms ({:.2} us/line), {diagnostics} diagnostics",
            best * 1e3,
            best * 1e6 / lines as f64
        );
    }
}
