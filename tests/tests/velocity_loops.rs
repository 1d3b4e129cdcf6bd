//! The simulator's velocity loops (backend/sim.rs, docs/robot-format.md "Actuation"): each
//! actuated axis' gain is the bandwidth times the inertia it sees at the current configuration
//! with the other axes held, bounded by [`LOOP_STEP_FRACTION`] of its free-axis inertia per
//! actuator period. Checked on every example robot over configurations drawn within the limits
//! and two actuator periods: the loops with their torques held over a period are stable
//! (the spectral radius of dt·K^½ (M̄ᵀĀ⁻¹M̄) K^½ below 2), no axis overshoots alone, every axis
//! keeps the bandwidth on its free inertia, and the gains follow the configuration.

use nalgebra::DMatrix;
use wmm_runtime::Wmm;
use wmm_runtime::backend::sim::{LOOP_MODE_BOUND, LOOP_STEP_FRACTION, Sim, SimConfig};
use wmm_runtime::dynamics::{Tree, mbar, reduced};
use wmm_tests::{load_robot, root};

fn example_robots() -> Vec<(String, Wmm)> {
    wmm_tests::example_robot_paths()
        .into_iter()
        .map(|p| {
            let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or("?");
            (stem.to_string(), load_robot(&p))
        })
        .collect()
}

/// A configuration drawn within the joint limits (continuous joints over a turn), with a
/// random heading and steering.
fn draw(m: &Wmm, next: &mut impl FnMut() -> f64) -> Vec<f64> {
    let mut q = m.home.clone();
    for (k, x) in q[..m.n_arm()].iter_mut().enumerate() {
        let l = m.arm_limits(k);
        let (lo, hi) = (l.lower.max(-3.1), l.upper.min(3.1));
        *x = lo + (hi - lo) * next();
    }
    q[m.heading_index()] = 6.2 * next() - 3.1;
    for b in &mut q[m.steer_index()..] {
        *b = 6.2 * next() - 3.1;
    }
    q
}

#[test]
fn the_velocity_loops_are_stable_and_keep_their_bandwidth_everywhere() {
    let mut rng = wmm_tests::Lcg(0x2545_f491_4f6c_dd1d);
    let mut next = move || rng.unit();
    let (mut checked, mut lowered) = (0, 0);
    for (name, m) in example_robots() {
        let tree = Tree::whole(&m);
        let u = vec![0.0; m.ndof()];
        for dt in [5e-3, 2e-3] {
            let config = SimConfig {
                actuator_period_s: dt,
                ..SimConfig::for_robot(&m)
            };
            let mut sim = Sim::new(&m, None, config);
            let bw = m.actuation.bandwidth;
            for _ in 0..12 {
                let q = draw(&m, &mut next);
                sim.set_state(&q, &u);
                let k = sim.velocity_loop_gains().to_vec();
                // X = M̄ᵀĀ⁻¹M̄: the inverse inertia the actuators see, independently computed.
                let a_bar = reduced(&m, &tree, &q, &u).a_bar;
                let mb = mbar(&m, &q);
                let x = mb.transpose() * a_bar.clone().cholesky().expect("SPD").solve(&mb);
                let n = k.len();
                let g = DMatrix::from_fn(n, n, |i, j| dt * (k[i] * k[j]).sqrt() * x[(i, j)]);
                let radius = g.symmetric_eigenvalues().amax();
                // Stable (below 2), with the margin the bound keeps (1.6, −0.6 per period).
                assert!(
                    radius < 1.65,
                    "{name}, {dt} s: the loops' spectral radius is {radius} at {q:?}"
                );
                // Where no coupled mode had to be lowered, each axis' own rules hold.
                let mode_bound = radius > 0.98 * LOOP_MODE_BOUND;
                if mode_bound {
                    lowered += 1;
                }
                checked += 1;
                for i in 0..n {
                    let step = dt * k[i] * x[(i, i)];
                    assert!(step <= LOOP_STEP_FRACTION + 1e-9, "{name}: axis {i} {step}");
                    if mode_bound {
                        continue;
                    }
                    // The bandwidth on the free inertia 1/X_ii, at least.
                    assert!(
                        k[i] * x[(i, i)] >= bw * (1.0 - 1e-9),
                        "{name}: axis {i} soft"
                    );
                    // An arm joint's gain, below the bound, is the bandwidth times Ā_ii here.
                    if i < m.n_arm() && step < LOOP_STEP_FRACTION - 1e-6 {
                        let want = bw * a_bar[(i, i)];
                        assert!((k[i] - want).abs() <= 1e-9 * want, "{name}: axis {i}");
                    }
                }
            }
        }
    }
    // The mode bound is the exception: strongly coupled light links, not every robot.
    assert!(
        lowered * 4 < checked,
        "{lowered} of {checked} configurations lowered"
    );
}

#[test]
fn the_gains_follow_the_configuration() {
    // The torso + 7-dof arm: its shoulder's locked inertia grows as the arm stretches out, and
    // the first arm joint's free inertia is small while the third is collinear with it (the
    // bound holds the gain there), large when it is not.
    let m = load_robot(&root().join("examples/robots/torso_7dof.ron"));
    let mut sim = Sim::new(&m, None, SimConfig::for_robot(&m));
    let u = vec![0.0; m.ndof()];
    let mut folded = m.home.clone();
    folded[2] = 0.0; // arm_joint2 at zero: joints 1 and 3 collinear.
    sim.set_state(&folded, &u);
    let k_folded = sim.velocity_loop_gains().to_vec();
    let mut bent = m.home.clone();
    bent[2] = 1.2;
    sim.set_state(&bent, &u);
    let k_bent = sim.velocity_loop_gains().to_vec();
    assert!(
        k_bent[1] > 2.0 * k_folded[1],
        "arm_joint1: {} bent, {} folded",
        k_bent[1],
        k_folded[1]
    );
    // The lift's gain is its (nearly constant) inertia's whatever the arm does.
    assert!((k_bent[0] / k_folded[0] - 1.0).abs() < 0.2);
}

#[test]
fn an_uncoupled_telescope_reaches_without_diverging() {
    // The telescope as a URDF without its <mimic> elements gives it: four independent
    // collinear prismatic segments, each light, under the lift (the case that ran to −45 m and
    // diverged with the gains of the home inertia). The shipped reach on it ends, within a
    // millimetre, its segments near their 0 … 0.13 m (the joint-limit potential is soft).
    let dir = std::env::temp_dir().join(format!("wmm-loops-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    let robots = root().join("examples/robots");
    let urdf = std::fs::read_to_string(robots.join("telescope_lift.urdf")).expect("URDF");
    let free = wmm_tests::without_mimics(&urdf);
    std::fs::write(dir.join("free.urdf"), free).expect("written");
    let robot = std::fs::read_to_string(robots.join("telescope_lift.ron"))
        .expect("robot")
        .replace("\"telescope_lift.urdf\"", "\"free.urdf\"")
        .replace(
            "arm: [0.6, 0.05, 1.2]",
            "arm: [0.6, 0.05, 0.05, 0.05, 0.05, 1.2]",
        );
    std::fs::write(dir.join("free.ron"), robot).expect("written");
    let mission = std::fs::read_to_string(root().join("missions/telescope_reach.wmm"))
        .expect("mission")
        .replace("\"../examples/robots/telescope_lift.ron\"", "\"free.ron\"");
    let path = dir.join("free.wmm");
    std::fs::write(&path, mission).expect("written");
    let (_, s) = wmm_tests::run_sim(&path, &mut wmm_runtime::trace::NoTrace, |c| c);
    assert_eq!(
        s.outcome,
        wmm_runtime::trace::RunOutcome::Success,
        "{}",
        s.final_state
    );
    let m = load_robot(&dir.join("free.ron"));
    assert_eq!(m.n_arm(), 6);
    for k in 1..5 {
        let v = s.final_q[k];
        assert!(
            (-0.005..=0.135).contains(&v),
            "{}: {v}",
            m.arm_joint(k).name
        );
    }
}
