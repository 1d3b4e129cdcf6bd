//! FK + J + S + J̄ + weighted pseudo-inverse + null-space projector for the 6R example
//! (`unicycle_castor_6r`, full pose: m = 6, n = 13, ndof = 8), one `Workspace::evaluate`.
//!
//!     cargo bench -p wmm-runtime --bench kinematics

mod common;

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use wmm_runtime::{
    model::Operational,
    model::kin::{Weighting, Workspace},
};

fn bench(c: &mut Criterion) {
    let (model, q) = common::robot_6r();
    for (name, op) in [
        ("6r_pose", Operational::Pose),
        ("6r_position", Operational::Position),
    ] {
        let mut ws = Workspace::new(&model, op, Weighting::Identity).expect("weights");
        c.bench_function(&format!("kinematics/{name}"), |b| {
            b.iter(|| {
                ws.evaluate(&model, black_box(&q));
                black_box(ws.pinv[(0, 0)])
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
