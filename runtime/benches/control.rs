//! One full kinematic control tick of the 6R example (`unicycle_castor_6r`, n = 13,
//! ndof = 8, planar operational coordinates, and the full pose and position + yaw): model, three constraints' indicators and their
//! arbitration, the active potential's analytic gradient, the redundancy term and the
//! actuator-limit scaling. Target ≤ 2 µs median, no allocation (see tests/no_alloc.rs). The
//! torque tick adds the reduced dynamics and computed torque: target ≤ 5 µs (the car-like
//! robot's, with its steering row and three driven wheels shared: ≤ 6 µs). Among five
//! obstacles, the tick with the safety layer (docs/safety.md) beside the same tick without it:
//! target ≤ 1.5 µs. `6r_kinematics_planar` (the kinematics alone) is the anchor of the ticks'
//! ratios: the obstacle tick ≤ 1.2× it, the manipulability tick ≤ 1.5×. With the tip-over
//! potential active (5 kg at the tool): ≤ 3 µs.
//!
//!     cargo bench -p wmm-runtime --bench control

mod common;

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    // The anchor of the ticks' ratios: the kinematics alone (FK, J, S, J̄, pseudo-inverse,
    // null-space projector) of the same robot in the same planar coordinates.
    let (model, q) = common::robot_6r();
    let mut ws = wmm_runtime::model::kin::Workspace::new(
        &model,
        wmm_runtime::model::Operational::Planar,
        wmm_runtime::model::kin::Weighting::Identity,
    )
    .expect("weights");
    c.bench_function("control/6r_kinematics_planar", |b| {
        b.iter(|| {
            ws.evaluate(&model, black_box(&q));
            black_box(ws.pinv[(0, 0)])
        })
    });
    let mut fixture = common::ControlTick::new();
    // Each potential as the active one: the obstacle (critical at the fixture's
    // configuration), then the manipulability (the default, the costliest gradient).
    fixture.tick(0.0);
    let active = fixture
        .core
        .active()
        .map(|k| fixture.core.name(k).to_string());
    assert_eq!(active.as_deref(), Some("avoid"));
    c.bench_function("control/6r_kinematic_tick_obstacle", |b| {
        b.iter(|| black_box(fixture.tick(black_box(10.0))))
    });
    let mut manip = common::ControlTick::new();
    manip.obstacles.known.fill(false);
    manip.tick(0.0);
    let active = manip.core.active().map(|k| manip.core.name(k).to_string());
    assert_eq!(active.as_deref(), Some("dexterity"));
    c.bench_function("control/6r_kinematic_tick_manipulability", |b| {
        b.iter(|| black_box(manip.tick(black_box(10.0))))
    });
    // The tip-over potential active (issue 27's target: ≤ 3 µs), the tool carrying 5 kg.
    let mut tip = common::ControlTick::tip_over();
    tip.tick(0.0);
    let active = tip.core.active().map(|k| tip.core.name(k).to_string());
    assert_eq!(active.as_deref(), Some("stable"));
    c.bench_function("control/6r_kinematic_tick_tip_over", |b| {
        b.iter(|| black_box(tip.tick(black_box(10.0))))
    });
    // The same tick with the full pose (6 operational coordinates) and with position + yaw.
    for op in [
        wmm_runtime::model::Operational::Pose,
        wmm_runtime::model::Operational::PositionYaw,
    ] {
        let mut f = common::ControlTick::in_space(op);
        f.tick(0.0);
        assert!(f.u.iter().all(|u| u.is_finite()));
        c.bench_function(
            &format!("control/6r_kinematic_tick_obstacle_{}", op.name()),
            |b| b.iter(|| black_box(f.tick(black_box(10.0)))),
        );
    }
    // The safety layer's cost: the same tick among five known obstacles, without and with it
    // (issue 18's target: ≤ 1.5 µs with it).
    let mut five = common::ControlTick::in_scene(
        wmm_runtime::model::Operational::Planar,
        common::FIVE_OBSTACLES,
    );
    five.tick(0.0);
    c.bench_function("control/6r_kinematic_tick_5_obstacles", |b| {
        b.iter(|| black_box(five.tick(black_box(10.0))))
    });
    let mut safe = common::ControlTick::in_scene(
        wmm_runtime::model::Operational::Planar,
        common::FIVE_OBSTACLES,
    );
    safe.safe_tick(0.0);
    assert!(safe.u.iter().all(|u| u.is_finite()));
    c.bench_function("control/6r_kinematic_tick_safety_5_obstacles", |b| {
        b.iter(|| black_box(safe.safe_tick(black_box(10.0))))
    });
    let mut torque = common::ControlTick::new();
    torque.torque_tick(0.0);
    assert!(torque.gamma.iter().all(|g| g.is_finite()));
    c.bench_function("control/6r_torque_tick_obstacle", |b| {
        b.iter(|| black_box(torque.torque_tick(black_box(10.0))))
    });
    let mut torque_pose = common::ControlTick::in_space(wmm_runtime::model::Operational::Pose);
    torque_pose.torque_tick(0.0);
    assert!(torque_pose.gamma.iter().all(|g| g.is_finite()));
    c.bench_function("control/6r_torque_tick_obstacle_pose", |b| {
        b.iter(|| black_box(torque_pose.torque_tick(black_box(10.0))))
    });
    // A steered, over-actuated platform: the steering rate a row of the task (from
    // control::steering, as the run loop's), three driven wheels' torques shared by the
    // weighted inverse.
    let mut car = common::ControlTick::car_like();
    car.torque_tick(0.0);
    assert!(car.gamma.iter().all(|g| g.is_finite()));
    c.bench_function("control/car_like_torque_tick_obstacle", |b| {
        b.iter(|| black_box(car.torque_tick(black_box(10.0))))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
