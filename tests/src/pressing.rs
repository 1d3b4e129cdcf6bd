//! The pressing scenario of the simulator's accuracy against its step (tests/tests/sim.rs) and of
//! the comparison with MuJoCo (`tests/examples/sim_accuracy.rs`, `tools/mujoco_compare.py`): a
//! robot whose tool starts 5 mm from a board of a scene, at rest, under a control law updated
//! every 5 ms and held in between — gravity compensation at the start, a 10 N push along the
//! board's normal, a 2 Hz PD on each arm joint, the platform's mobility damped — for 2 s: the
//! approach, the impact, the rebounds and the contact, pressing and sliding.

use nalgebra::{DVector, Vector3};
use wmm_runtime::{
    backend::Backend,
    backend::sim::{Sim, SimConfig},
    dynamics::{Tree, computed_torque, contact_term, mbar, reduced},
};

/// Simulated time, s.
pub const HORIZON_S: f64 = 2.0;
/// The push along the board's normal, N.
pub const PUSH_N: f64 = 10.0;
/// Where the tool starts: this far from the board, m.
pub const GAP_M: f64 = 0.005;

/// The initial configuration (the robot's home or the arm's `arm`, the platform moved so that the tool is
/// [`GAP_M`] from the first board, 0.2 m from its nearest edge) and the constant torques.
pub fn scenario(
    model: &wmm_runtime::Wmm,
    scene: &wmm_runtime::files::scene::Scene,
    arm: Option<&[f64]>,
) -> (Vec<f64>, Vec<f64>) {
    let board = scene.surfaces.first().expect("the scene has a board");
    let (point, n) = frame(board);
    let mut q = model.home.clone();
    if let Some(arm) = arm {
        q[..arm.len()].copy_from_slice(arm);
    }
    let tool = model.ee_pose(&q).translation.vector;
    // The tool's distance to the board's plane along its normal (positive in front of it).
    let ahead = (tool - point).dot(&n);
    let p = model.platform_index();
    let shift = n * (GAP_M - ahead);
    // Along the board, the tool's height kept, its side position 0.2 m from the board's
    // lateral edge nearest to it.
    let along = Vector3::z().cross(&n).normalize();
    let side = (tool - point).dot(&along);
    let edge = 0.5 * board.width - 0.2;
    let lateral = along * (side.clamp(-edge, edge) - side);
    q[p] += shift.x + lateral.x;
    q[p + 1] += shift.y + lateral.y;
    let gap = (model.ee_pose(&q).translation.vector - point).dot(&n);
    assert!(
        (gap - GAP_M).abs() < 1e-9,
        "the tool {gap} m from the board"
    );
    let rest = vec![0.0; model.ndof()];
    let dynamics = reduced(model, &Tree::whole(model), &q, &rest);
    let push = contact_term(model, &q, &(-n * PUSH_N));
    (q, (dynamics.g_bar + push).as_slice().to_vec())
}

/// The control law's gains from the inertia Ā at the start (its diagonal I_k): on each arm
/// joint a PD of 2 Hz damped at 0.7 (k_p = I ω², k_d = 2ζ I ω), and on each mobility input
/// damping of half the inertia per control period (c = I / 2T): stable under the 5 ms hold,
/// k_d T / I ≈ 0.09, c T / I = 0.5.
#[derive(Debug, Clone)]
pub struct Gains {
    pub kp: Vec<f64>,
    pub kd: Vec<f64>,
}

pub const SLICE_S: f64 = 0.005;

pub fn gains(model: &wmm_runtime::Wmm, q0: &[f64]) -> Gains {
    let a_bar = reduced(model, &Tree::whole(model), q0, &vec![0.0; model.ndof()]).a_bar;
    let (omega, zeta) = (4.0 * std::f64::consts::PI, 0.7);
    let nm = model.n_arm();
    let inertia = |k: usize| a_bar[(k, k)];
    Gains {
        kp: (0..model.ndof())
            .map(|k| {
                if k < nm {
                    inertia(k) * omega * omega
                } else {
                    0.0
                }
            })
            .collect(),
        kd: (0..model.ndof())
            .map(|k| {
                if k < nm {
                    2.0 * zeta * inertia(k) * omega
                } else {
                    inertia(k) / (2.0 * SLICE_S)
                }
            })
            .collect(),
    }
}

/// The reduced forces of the control law at (q, u): the constant part `hold` (gravity at the
/// start and the push), a PD on the arm joints towards the start, damping of the platform's
/// mobility; as actuator torques.
fn torques(
    model: &wmm_runtime::Wmm,
    g: &Gains,
    (q0, hold): (&[f64], &[f64]),
    q: &[f64],
    u: &[f64],
) -> Vec<f64> {
    let nm = model.n_arm();
    let rhs = DVector::from_fn(model.ndof(), |k, _| {
        let spring = if k < nm {
            g.kp[k] * (q0[k] - q[k])
        } else {
            0.0
        };
        hold[k] + spring - g.kd[k] * u[k]
    });
    computed_torque(&mbar(model, q), &rhs)
        .expect("a fully actuated robot")
        .as_slice()
        .to_vec()
}

/// A board's point and unit normal.
pub fn frame(b: &wmm_runtime::files::scene::Surface) -> (Vector3<f64>, Vector3<f64>) {
    let (p, n) = (b.point, b.normal);
    (
        Vector3::new(p.0, p.1, p.2),
        Vector3::new(n.0, n.1, n.2).normalize(),
    )
}

/// The end state: arm joint angles, platform pose (x, y, θ), then their rates.
fn state(model: &wmm_runtime::Wmm, sim: &mut Sim<'_>) -> Vec<f64> {
    let mut q = vec![0.0; model.n()];
    sim.true_configuration(&mut q);
    let u = DVector::from_column_slice(sim.velocities());
    let qdot = model.s(&q) * u;
    let (nm, p) = (model.n_arm(), model.platform_index());
    let mut out: Vec<f64> = q[..nm].to_vec();
    out.extend_from_slice(&q[p..p + 3]);
    out.extend(qdot.iter().take(nm).copied());
    out.extend(qdot.iter().skip(p).take(3).copied());
    out
}

/// The end state ([`state`]), the wall time of the simulator's stepping per simulated second
/// and the largest true contact force along the board's first axis, for steps of `step_s` near
/// the boards and away from them.
pub fn run(
    model: &wmm_runtime::Wmm,
    scene: &wmm_runtime::files::scene::Scene,
    step_s: f64,
    q0: &[f64],
    hold: &[f64],
) -> (Vec<f64>, f64, f64) {
    let config = SimConfig {
        step_s,
        free_step_s: step_s,
        force_noise_n: 0.0,
        force_filter_hz: None,
        // Only the tool touches the board, as in the MuJoCo model (a link grazing it would
        // end the run as a collision).
        collisions: false,
        ..SimConfig::for_robot(model)
    };
    let mut sim = Sim::new(model, Some(scene), config);
    sim.set_state(q0, &vec![0.0; model.ndof()]);
    // The control law updated every 5 ms and held in between (zero-order hold); only the
    // simulator's time counted.
    let g = gains(model, q0);
    let mut peak: f64 = 0.0;
    let mut wall = 0.0;
    let mut q = vec![0.0; model.n()];
    for _ in 0..(HORIZON_S / SLICE_S).round() as usize {
        sim.true_configuration(&mut q);
        let gamma = torques(model, &g, (q0, hold), &q, sim.velocities());
        let start = std::time::Instant::now();
        sim.apply_torque(&gamma, SLICE_S)
            .unwrap_or_else(|e| panic!("step {step_s}: {e}"));
        wall += start.elapsed().as_secs_f64();
        peak = peak.max(sim.contact_peak()[0].abs());
    }
    (state(model, &mut sim), wall / HORIZON_S, peak)
}
