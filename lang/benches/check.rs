//! Checking a large generated mission: parse, parameters, every check, lowering. Target: a
//! 100 000-line mission in ≤ 200 ms, growing linearly (compare the 10 000-line case); the same
//! with an error on nearly every line (parse recovery, the checks' "did you mean" allowance).
//! `cargo bench -p wmm-cli --bench check` measures the whole `wmm check` command at 100 k and
//! 1 M lines.

mod common;

use common::{mission, mission_with_errors};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};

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
        let bad = mission_with_errors(lines);
        let compiled = wmm_lang::compile(&bad);
        assert!(compiled.diagnostics.len() >= lines * 7 / 10);
        group.bench_with_input(BenchmarkId::new("errors", lines), &bad, |b, src| {
            b.iter(|| wmm_lang::compile(std::hint::black_box(src)))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
