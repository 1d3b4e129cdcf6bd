//! `wmm check` of generated missions of 100 000 and 1 000 000 lines, valid and with an error on
//! nearly every line: the whole command (reading, compiling, the robot, the checks against it,
//! the bounded rendering), as a user runs it. Growth should be linear: the 1 M medians within
//! 20 % of ten times the 100 k ones.

#[path = "../../lang/benches/common/mod.rs"]
mod common;

use std::{path::PathBuf, process::Command};

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};

/// Writes the generated missions next to a copy of a shipped robot; returns their folder.
fn missions() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("wmm-bench-check-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    let robot =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../examples/robots/unicycle_2r.ron");
    std::fs::copy(robot, dir.join("robot.ron")).expect("the robot copied");
    for lines in [100_000, 1_000_000] {
        std::fs::write(
            dir.join(format!("valid_{lines}.wmm")),
            common::mission(lines),
        )
        .expect("written");
        std::fs::write(
            dir.join(format!("errors_{lines}.wmm")),
            common::mission_with_errors(lines),
        )
        .expect("written");
    }
    dir
}

/// Runs `wmm check FILE`, its output discarded; returns its exit code.
fn check(file: &PathBuf) -> Option<i32> {
    Command::new(env!("CARGO_BIN_EXE_wmm"))
        .arg("check")
        .arg(file)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .expect("wmm runs")
        .code()
}

fn bench(c: &mut Criterion) {
    let dir = missions();
    let mut group = c.benchmark_group("wmm_check");
    group.sample_size(10);
    for (kind, expect) in [("valid", 0), ("errors", 1)] {
        for lines in [100_000, 1_000_000] {
            let file = dir.join(format!("{kind}_{lines}.wmm"));
            assert_eq!(check(&file), Some(expect), "{}", file.display());
            group.bench_with_input(BenchmarkId::new(kind, lines), &file, |b, file| {
                b.iter(|| check(std::hint::black_box(file)))
            });
        }
    }
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench);
criterion_main!(benches);
