//! Checking a large generated mission: parse, parameters, every check, lowering. Target: a
//! 100 000-line mission in ≤ 200 ms, growing linearly (compare the 10 000-line case).

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};

/// A mission of about `lines` lines: a header with parameters and constraints, then tasks of
/// eight lines chained in a ring, each with a motion through a via-point, a constraint use and
/// four transitions (one debounced, one compound).
fn mission(lines: usize) -> String {
    let mut s = String::from(
        "mission \"generated\" {\n    robot \"robot.ron\"\n    period 10 ms\n    blend 0.4 s\n    \
         slow_down when alpha < 0.2\n    param speed = 0.2 m/s\n    param patience = 40 s\n    \
         constraint limits = joint_limits {\n        activate when margin < 10 deg\n        \
         release when margin > 20 deg\n    }\n    constraint dexterity = manipulability default\n",
    );
    let tasks = lines.saturating_sub(16) / 8;
    for k in 0..tasks {
        let next = if k + 1 == tasks {
            "finish".to_string()
        } else {
            format!("t{}", k + 1)
        };
        let (x, y) = ((k % 17) as f64 * 0.1, (k % 13) as f64 * 0.1);
        s.push_str(&format!(
            "    task t{k} {{ // step {k}\n        move to ({x:.1} m, {y:.1} m) via ({y:.1} m, {x:.1} m) \
             trapezoid(vmax speed, amax 0.2 m/s2)\n        use limits\n        on done -> {next}\n        \
             on error < 2 mm and not manipulability < 0.01 for 200 ms -> {next}\n        \
             on manipulability < 0.001 -> abort\n        on elapsed > patience -> abort\n    }}\n"
        ));
    }
    s.push_str("    final finish\n    final abort failure\n}\n");
    s
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("check");
    group.sample_size(10);
    for lines in [10_000, 100_000] {
        let src = mission(lines);
        let compiled = wmm_lang::compile(&src);
        assert!(!compiled.has_errors(), "{:?}", compiled.diagnostics.first());
        assert!(src.lines().count() >= lines * 99 / 100);
        group.bench_with_input(BenchmarkId::new("lines", lines), &src, |b, src| {
            b.iter(|| wmm_lang::compile(std::hint::black_box(src)))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
