//! The dynamic simulator: one 1 ms step of the paper's robot (`unicycle_2r`) in contact with a
//! board (RK4: four evaluations of the reduced dynamics and of the contact force, and the
//! collision checks), and a 30 s
//! mission end to end (compile excluded: loop, control, simulator at 1 ms) — in
//! board_aside.ron, whose obstacles are off the way. Targets: ≥ 200 000
//! steps/s (≤ 5 µs per step) and ≤ 0.3 s.
//!
//!     cargo bench -p wmm-runtime --bench sim

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use wmm_runtime::{
    backend::Backend,
    backend::sim::{Sim, SimConfig},
};

fn robot() -> wmm_runtime::Wmm {
    let path = format!(
        "{}/../examples/robots/unicycle_2r.ron",
        env!("CARGO_MANIFEST_DIR")
    );
    wmm_runtime::files::robot::load(&std::fs::read_to_string(path).expect("readable"))
        .expect("valid")
}

fn scene() -> wmm_runtime::files::scene::Scene {
    let path = format!(
        "{}/../examples/scenes/board_aside.ron",
        env!("CARGO_MANIFEST_DIR")
    );
    wmm_runtime::files::scene::load(&std::fs::read_to_string(path).expect("readable"))
        .expect("valid")
}

/// A 30 s mission: approach the board, push 10 N on it, hold until 30 s have passed.
const MISSION: &str = "mission \"bench\" {
    robot \"r\" scene \"s\" period 10 ms actuator period 5 ms
    task approach {
        move to (2.301 m, 1.0 m) trapezoid(vmax 0.15 m/s, amax 0.1 m/s2)
        on contact -> press
        on elapsed > 30 s -> abort
    }
    task press { push 10 N along normal(board) hold on elapsed > 30 s -> abort }
    final abort failure
}";

fn bench(c: &mut Criterion) {
    let model = robot();
    let scene = scene();
    // The tool 2 mm into the board, the robot at rest: every step evaluates the contact.
    let mut q = model.home.clone();
    let tool = model.ee_pose(&q).translation.vector;
    let p = model.platform_index();
    q[p] += 2.302 - tool.x;
    q[p + 1] += 1.0 - tool.y;
    // Steps of 1 ms in contact and away from it (settled on the board the default would take
    // free steps of 5 ms: `sim/unicycle_2r_contact_0.1s_default_steps`).
    let fine = SimConfig {
        step_s: 1e-3,
        free_step_s: 1e-3,
        ..SimConfig::default()
    };
    let mut sim = Sim::new(&model, Some(&scene), fine);
    let rest = vec![0.0; model.ndof()];
    sim.set_state(&q, &rest);
    // Torques pushing the tool into the board with 10 N: it stays in contact.
    let push =
        wmm_runtime::dynamics::contact_term(&model, &q, &nalgebra::Vector3::new(10.0, 0.0, 0.0));
    let gamma: Vec<f64> = wmm_runtime::dynamics::mbar(&model, &q)
        .lu()
        .solve(&push)
        .expect("square")
        .as_slice()
        .to_vec();
    sim.apply_torque(&gamma, 0.1).expect("steps");
    assert!(sim.contact()[0] < -1.0, "in contact: {:?}", sim.contact());
    // 100 steps of 1 ms per iteration (and one sensor update): the median / 100 is the time
    // of one step.
    c.bench_function("sim/unicycle_2r_contact_100_steps_1ms", |b| {
        b.iter(|| {
            sim.set_state(&q, &rest);
            sim.apply_torque(black_box(&gamma), 0.1).expect("steps");
            black_box(sim.contact())
        })
    });
    // The same without the collision checks: their cost per step is the difference.
    let mut unchecked = Sim::new(
        &model,
        Some(&scene),
        SimConfig {
            collisions: false,
            ..fine
        },
    );
    c.bench_function("sim/unicycle_2r_contact_100_steps_1ms_unchecked", |b| {
        b.iter(|| {
            unchecked.set_state(&q, &rest);
            unchecked
                .apply_torque(black_box(&gamma), 0.1)
                .expect("steps");
            black_box(unchecked.contact())
        })
    });
    // The same 0.1 s at the default steps: settled on the board, free steps of 5 ms.
    let mut default = Sim::new(&model, Some(&scene), SimConfig::default());
    c.bench_function("sim/unicycle_2r_contact_0.1s_default_steps", |b| {
        b.iter(|| {
            default.set_state(&q, &rest);
            default.apply_torque(black_box(&gamma), 0.1).expect("steps");
            black_box(default.contact())
        })
    });
    let mission = wmm_lang::compile(MISSION).mission.expect("compiles");
    let mut group = c.benchmark_group("sim");
    group.sample_size(10);
    group.bench_function("mission_30s", |b| {
        b.iter(|| {
            let mut sim = Sim::new(&model, Some(&scene), SimConfig::default());
            let summary = wmm_runtime::run_in(
                &mission,
                &model,
                &wmm_runtime::World {
                    scene: Some(&scene),
                    ..Default::default()
                },
                &mut sim,
                &mut wmm_runtime::trace::NoTrace,
                &wmm_runtime::RunConfig::default(),
            )
            .expect("runs");
            assert!(summary.t_end > 30.0 && summary.final_state == "abort");
            assert!(sim.time() > 30.0);
            black_box(summary.ticks)
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
