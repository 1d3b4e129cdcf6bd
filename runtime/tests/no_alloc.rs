//! `kin::Workspace::evaluate` allocates nothing: counted by a global allocator wrapper.

// A counting global allocator needs `unsafe impl GlobalAlloc`; it only forwards to `System`.
#![allow(unsafe_code)]

use std::{
    alloc::{GlobalAlloc, Layout, System},
    cell::Cell,
};

use wmm_runtime::{
    model::Operational,
    model::kin::{Weighting, Workspace},
};

struct Counting;

thread_local! {
    /// Allocations made by this thread: the test harness's other threads do not count.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    ALLOCATIONS.with(|c| c.set(c.get() + 1));
}

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

// SAFETY: every call is forwarded unchanged to the system allocator.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[path = "../benches/common/mod.rs"]
mod common;

#[test]
fn a_full_control_tick_allocates_nothing() {
    // In every operational space, with the obstacle the active constraint and without.
    for (op, forget_obstacle) in Operational::ALL
        .into_iter()
        .flat_map(|op| [(op, false), (op, true)])
    {
        let mut fixture = common::ControlTick::in_space(op);
        if forget_obstacle {
            fixture.obstacles.known.fill(false);
        }
        // The first tick switches (and starts a blend); the next ones blend, then run steady.
        fixture.tick(0.0);
        let before = allocations();
        for k in 1..100 {
            fixture.q[0] = 0.001 * k as f64;
            fixture.tick(0.01 * k as f64);
        }
        assert_eq!(allocations() - before, 0, "{op:?}");
        assert!(fixture.core.active().is_some());
        assert_eq!(
            torque_tick_allocations(&mut fixture),
            0,
            "torque tick, {op:?}"
        );
    }
    // A steered, over-actuated platform's torque tick (steering rows, the weighted inverse).
    let mut car = common::ControlTick::car_like();
    assert_eq!(torque_tick_allocations(&mut car), 0, "car-like torque tick");
    // The tip-over potential active, the arm and the castor moving (its hull recomputed).
    let mut tip = common::ControlTick::tip_over();
    tip.tick(0.0);
    let castor = tip.model.castor_index();
    let before = allocations();
    for k in 1..100 {
        tip.q[0] = 0.001 * k as f64;
        tip.q[castor] = 0.05 * k as f64;
        tip.tick(0.01 * k as f64);
    }
    assert_eq!(allocations() - before, 0, "tip-over tick");
    assert_eq!(tip.core.active().map(|k| tip.core.name(k)), Some("stable"));
}

/// The allocations of 99 torque ticks after a first one, the first joint moving.
fn torque_tick_allocations(fixture: &mut common::ControlTick) -> usize {
    fixture.torque_tick(1.0);
    let before = allocations();
    for k in 1..100 {
        fixture.q[0] = 0.001 * k as f64;
        fixture.torque_tick(1.0 + 0.01 * k as f64);
    }
    allocations() - before
}

#[test]
fn the_safety_layer_allocates_nothing() {
    // Among five obstacles, in every operational space, for the velocity and the torque forms;
    // `j5` past its stop point (1 mrad from its limit of 2 rad) makes it act: its projections
    // run too.
    for op in Operational::ALL {
        let mut fixture = common::ControlTick::in_scene(op, common::FIVE_OBSTACLES);
        fixture.q[4] = 1.999;
        fixture.safe_tick(0.0);
        fixture.safe_torque_tick(0.0);
        let before = allocations();
        for k in 1..100 {
            fixture.q[0] = 0.001 * k as f64;
            fixture.safe_tick(0.01 * k as f64);
            fixture.safe_torque_tick(0.01 * k as f64);
        }
        assert_eq!(allocations() - before, 0, "{op:?}");
        assert!(
            fixture.acted >= 198,
            "{op:?}: acted {} times",
            fixture.acted
        );
    }
}

#[test]
fn evaluate_allocates_nothing() {
    for file in [
        "unicycle_castor_6r.ron",
        "car_like_2r.ron",
        "omni_mecanum_2r.ron",
    ] {
        let path = format!("{}/../examples/robots/{file}", env!("CARGO_MANIFEST_DIR"));
        let model =
            wmm_runtime::files::robot::load(&std::fs::read_to_string(path).expect("readable"))
                .expect("valid");
        let nmob = model.n_arm() + model.delta_mob();
        for (op, weighting) in [
            (Operational::Pose, Weighting::Identity),
            (Operational::Planar, Weighting::Diagonal(vec![2.0; nmob])),
            (
                Operational::Position,
                Weighting::Matrix(nalgebra::DMatrix::identity(nmob, nmob) * 3.0),
            ),
        ] {
            let mut ws = Workspace::new(&model, op, weighting).expect("weights");
            let mut q = model.home.clone();
            // Both the exact and the damped paths: the stretched arm is singular for Pose.
            let before = allocations();
            for k in 0..200 {
                q[0] = 0.01 * k as f64;
                if model.n_arm() > 2 {
                    q[2] = if k % 2 == 0 { 0.0 } else { 1.0 };
                }
                ws.evaluate(&model, &q);
            }
            let after = allocations();
            assert_eq!(
                after - before,
                0,
                "{file} {op:?}: {} allocations",
                after - before
            );
        }
    }
}

#[test]
fn reduced_dynamics_allocate_nothing() {
    use wmm_runtime::dynamics::{DynWorkspace, Tree};
    for file in [
        "unicycle_castor_6r.ron",
        "car_like_2r.ron",
        "two_steer_1_2_2r.ron",
    ] {
        let path = format!("{}/../examples/robots/{file}", env!("CARGO_MANIFEST_DIR"));
        let model =
            wmm_runtime::files::robot::load(&std::fs::read_to_string(path).expect("readable"))
                .expect("valid");
        let tree = Tree::whole(&model);
        let mut ws = DynWorkspace::new(&model, &tree);
        let arm = Tree::arm(&model);
        let mut arm_ws = DynWorkspace::new_arm(&arm);
        let mut q = model.home.clone();
        let u: Vec<f64> = (0..model.ndof()).map(|k| 0.1 * k as f64).collect();
        let qa = vec![0.2; model.n_arm()];
        let before = allocations();
        for k in 0..100 {
            q[0] = 0.01 * k as f64;
            ws.reduced(&model, &tree, &q, &u);
            arm_ws.crba_rnea(&arm, &qa, &qa);
        }
        assert_eq!(allocations() - before, 0, "{file}");
    }
}
