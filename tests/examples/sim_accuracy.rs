//! The simulator's accuracy against its cost, for the comparison with MuJoCo
//! (`tools/mujoco_compare.py` runs it): a robot whose tool starts 5 mm from the board of a scene,
//! at rest, under constant torques — gravity compensation at the start plus a 10 N push along
//! the board's normal — for 2 s: the approach, the impact, the rebounds and the sliding
//! contact. Each step size integrates it by RK4 (the same step near the board and away from
//! it); prints one JSON line per step size: the final state (arm joints, platform pose, their
//! rates) and the wall time per simulated second (median of `--repeat` runs).
//!
//!     cargo run --release -p wmm-tests --example sim_accuracy -- \
//!         examples/robots/omni_mecanum_6r.ron examples/scenes/board_aside.ron 0.1 0.5 1 2
//!
//! `--scenario` prints the initial state and the torques instead (the MuJoCo side starts from
//! it).
#![allow(clippy::print_stdout, clippy::print_stderr)]

use std::path::Path;

use wmm_tests::{
    load_robot,
    pressing::{GAP_M, HORIZON_S, PUSH_N, SLICE_S, frame, gains, run, scenario},
    root,
};

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let flag = |args: &mut Vec<String>, name: &str| {
        let k = args.iter().position(|a| a == name)?;
        args.remove(k);
        Some(())
    };
    let print_scenario = flag(&mut args, "--scenario").is_some();
    let mut repeat = 3;
    if let Some(k) = args.iter().position(|a| a == "--repeat") {
        args.remove(k);
        repeat = args.remove(k).parse().expect("--repeat N");
    }
    let mut arm = None;
    if let Some(k) = args.iter().position(|a| a == "--arm") {
        args.remove(k);
        let values: Vec<f64> = args
            .remove(k)
            .split(',')
            .map(|x| x.parse().expect("--arm Q1,Q2,..."))
            .collect();
        arm = Some(values);
    }
    let usage =
        "usage: sim_accuracy ROBOT SCENE [--scenario] [--repeat N] [--arm Q1,Q2,...] STEP_MS...";
    let robot = args.first().expect(usage).clone();
    let scene_path = args.get(1).expect(usage).clone();
    let model = load_robot(&root().join(&robot));
    let scene = wmm_runtime::files::scene::load(
        &std::fs::read_to_string(root().join(Path::new(&scene_path))).expect("scene readable"),
    )
    .expect("a valid scene");
    let (q0, hold) = scenario(&model, &scene, arm.as_deref());
    if print_scenario {
        let (nm, p) = (model.n_arm(), model.platform_index());
        let board = &scene.surfaces[0];
        println!(
            "{}",
            serde_json::json!({
                "robot": robot,
                "arm_q": &q0[..nm],
                "platform": &q0[p..p + 3],
                "tool": model.ee_pose(&q0).translation.vector.as_slice(),
                // The arm's share of gravity at the start and of the push (J̄ᵀ f), N·m.
                "arm_hold": &hold[..nm],
                "kp": &gains(&model, &q0).kp[..nm],
                "kd": &gains(&model, &q0).kd[..nm],
                "slice_s": SLICE_S,
                "push_n": PUSH_N,
                "gap_m": GAP_M,
                "horizon_s": HORIZON_S,
                "board": {
                    "point": frame(board).0.as_slice(),
                    "normal": frame(board).1.as_slice(),
                    "width": board.width,
                    "height": board.height,
                    "stiffness": board.stiffness,
                    "damping": board.damping,
                    "friction": board.friction,
                },
            })
        );
        return;
    }
    for step_ms in &args[2..] {
        let step_s = step_ms.parse::<f64>().expect("a step in ms") * 1e-3;
        let mut costs = Vec::new();
        let mut end = Vec::new();
        let mut peak = 0.0;
        for _ in 0..repeat {
            let (s, cost, p) = run(&model, &scene, step_s, &q0, &hold);
            if !end.is_empty() {
                assert_eq!(s, end, "a run is deterministic");
            }
            (end, peak) = (s, p);
            costs.push(cost);
        }
        costs.sort_by(f64::total_cmp);
        println!(
            "{}",
            serde_json::json!({
                "sim": "wmm",
                "integrator": "RK4, exponential in contact",
                "step_ms": step_s * 1e3,
                "cost_s_per_s": costs[costs.len() / 2],
                "costs": costs,
                "state": end,
                "peak_force_n": peak,
            })
        );
    }
}
