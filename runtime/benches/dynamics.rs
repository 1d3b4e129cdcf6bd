//! Ā + C̄u + ḡ for the 6R example (`unicycle_castor_6r`: the whole robot, n = 13, ndof = 8),
//! and the fixed-base arm's CRBA + RNEA alone, to compare with Pinocchio's CRBA + RNEA for the
//! same arm (tools/pinocchio_bench/run.sh).
//!
//!     cargo bench -p wmm-runtime --bench dynamics

mod common;

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use wmm_runtime::dynamics::{DynWorkspace, Tree};

fn bench(c: &mut Criterion) {
    let (model, q) = common::robot_6r();
    let u: Vec<f64> = (0..model.ndof()).map(|k| 0.1 * k as f64 - 0.2).collect();
    let tree = Tree::whole(&model);
    let mut ws = DynWorkspace::new(&model, &tree);
    c.bench_function("dynamics/6r_reduced_a_c_g", |b| {
        b.iter(|| {
            ws.reduced(&model, &tree, black_box(&q), black_box(&u));
            black_box(ws.a_bar[(0, 0)] + ws.c_bar_u[0] + ws.g_bar[0])
        })
    });
    let arm = Tree::arm(&model);
    let mut arm_ws = DynWorkspace::new_arm(&arm);
    let qa = vec![0.3; 6];
    let va = vec![0.2; 6];
    c.bench_function("dynamics/6r_arm_crba_rnea", |b| {
        b.iter(|| {
            arm_ws.crba_rnea(&arm, black_box(&qa), black_box(&va));
            black_box(arm_ws.tree_a[(0, 0)] + arm_ws.tree_tau[0])
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
