//! Every example robot against the identities and references of the kinematic model:
//! D S = 0, Campion's type, J̄ against finite differences of forward kinematics along admissible
//! motions q̇ = S u, and Σ(β_c) continuous in the steering angles.

use nalgebra::{DMatrix, DVector, Rotation3};
use wmm_runtime::{
    Wmm,
    model::{Campion, Operational},
};
use wmm_tests::{Lcg, root};

/// (file, expected Campion type, n, ndof).
const EXAMPLES: &[(&str, Campion, usize, usize)] = &[
    ("unicycle_2r.ron", Campion::Unicycle, 7, 4),
    ("unicycle_castor_6r.ron", Campion::Unicycle, 13, 8),
    ("unicycle_castor_urdf6r.ron", Campion::Unicycle, 13, 8),
    ("omni_mecanum_2r.ron", Campion::Omnidirectional, 9, 5),
    ("tricycle_2_1_2r.ron", Campion::TwoOne, 11, 5),
    ("car_like_2r.ron", Campion::CarLike, 9, 4),
    ("two_steer_1_2_2r.ron", Campion::OneTwo, 13, 5),
];

fn load(file: &str) -> Wmm {
    wmm_tests::load_robot(&root().join("examples/robots").join(file))
}

fn random_q(m: &Wmm, rng: &mut Lcg) -> Vec<f64> {
    let mut q: Vec<f64> = (0..m.n()).map(|_| 3.0 * rng.uniform()).collect();
    for (j, joint) in m.arm.joints.iter().enumerate() {
        let (lo, hi) = (joint.limits.lower, joint.limits.upper);
        q[j] = lo + (hi - lo) * (0.5 + 0.5 * rng.uniform());
    }
    q
}

#[test]
fn every_example_is_its_campion_type() {
    for &(file, campion, n, ndof) in EXAMPLES {
        let m = load(file);
        assert_eq!(m.campion, campion, "{file}");
        assert_eq!((m.n(), m.ndof()), (n, ndof), "{file}");
        assert_eq!((m.delta_mob(), m.delta_st()), campion.degrees(), "{file}");
        assert_eq!(m.delta_man(), m.delta_mob() + m.delta_st());
        assert_eq!(m.home.len(), m.n());
    }
}

#[test]
fn d_s_is_zero_at_random_configurations() {
    let mut rng = Lcg(42);
    for &(file, ..) in EXAMPLES {
        let m = load(file);
        for _ in 0..200 {
            let q = random_q(&m, &mut rng);
            let ds = m.d(&q) * m.s(&q);
            assert!(ds.amax() < 1e-12, "{file}: |D S| = {}", ds.amax());
        }
    }
}

/// The tool pose at q + t q̇.
fn pose_along(
    m: &Wmm,
    q: &[f64],
    qd: &DVector<f64>,
    t: f64,
) -> (nalgebra::Vector3<f64>, Rotation3<f64>) {
    let qq: Vec<f64> = q.iter().zip(qd.iter()).map(|(a, b)| a + t * b).collect();
    let p = m.ee_pose(&qq);
    (p.translation.vector, p.rotation.to_rotation_matrix())
}

#[test]
fn jbar_matches_finite_differences_of_forward_kinematics_along_admissible_motions() {
    let mut rng = Lcg(7);
    let ops = [
        Operational::Planar,
        Operational::Position,
        Operational::PositionYaw,
        Operational::Pose,
    ];
    for &(file, ..) in EXAMPLES {
        let m = load(file);
        let nmob = m.n_arm() + m.delta_mob();
        for _ in 0..50 {
            let q = random_q(&m, &mut rng);
            let u = DVector::from_fn(m.ndof(), |_, _| rng.uniform());
            let qd = m.s(&q) * &u;
            let h = 1e-6;
            let (p1, r1) = pose_along(&m, &q, &qd, h);
            let (p0, r0) = pose_along(&m, &q, &qd, -h);
            let v = (p1 - p0) / (2.0 * h);
            // The small rotation from one side to the other, as vee((R − Rᵀ)/2), exact to
            // O(angle³); an axis-angle via acos loses half the digits at such small angles.
            let dr = (r1 * r0.transpose()).into_inner();
            let w = nalgebra::Vector3::new(
                dr[(2, 1)] - dr[(1, 2)],
                dr[(0, 2)] - dr[(2, 0)],
                dr[(1, 0)] - dr[(0, 1)],
            ) / (4.0 * h);
            // The yaw ψ = atan2(R₁₀, R₀₀) of `position_yaw`, where it is defined (the tool's x
            // axis not vertical).
            let yaw = |r: &nalgebra::Rotation3<f64>| r[(1, 0)].atan2(r[(0, 0)]);
            let yaw_rate = (yaw(&r1) - yaw(&r0) + std::f64::consts::PI)
                .rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            let level = r0[(0, 0)].hypot(r0[(1, 0)]) > 0.2;
            let twist = [v.x, v.y, v.z, w.x, w.y, w.z, yaw_rate / (2.0 * h)];
            for op in ops {
                let jbar = m.op_jbar(&q, op);
                assert_eq!(jbar.ncols(), nmob);
                let an = &jbar * u.rows(0, nmob);
                for (k, &row) in op.rows().iter().enumerate() {
                    if row == wmm_runtime::model::YAW_RATE_ROW && !level {
                        continue;
                    }
                    let scale = an[k].abs().max(1.0);
                    let err = (twist[row] - an[k]).abs() / scale;
                    assert!(
                        err < 1e-7,
                        "{file} {op:?} row {row}: fd {} vs {}",
                        twist[row],
                        an[k]
                    );
                }
            }
            // B̄ = B S: the extended coordinates [ξ ; β_c] through the mobility matrix.
            for op in ops {
                let b_s = m.b(&q, op) * m.s(&q);
                assert!(
                    (b_s - m.bbar(&q, op)).amax() < 1e-12,
                    "{file} {op:?}: B S ≠ B̄"
                );
            }
            // The steering inputs do not move the end-effector: J S is zero there.
            let js = m.jacobian(&q) * m.s(&q);
            assert!(js.columns(nmob, m.delta_st()).amax() < 1e-15);
        }
    }
}

#[test]
fn sigma_is_continuous_over_a_sweep_of_the_steering_angles() {
    for &(file, ..) in EXAMPLES {
        let m = load(file);
        for &steered in m.steerable() {
            let k = m.steer_index()
                + m.steerable()
                    .iter()
                    .position(|&s| s == steered)
                    .expect("in");
            let mut q = m.home.clone();
            let step = 1e-3;
            let mut prev: Option<DMatrix<f64>> = None;
            let mut angle = -std::f64::consts::PI;
            while angle <= std::f64::consts::PI {
                q[k] = angle;
                let sigma = m.sigma(&q);
                if let Some(p) = &prev {
                    // Σ is smooth in β_c (trigonometric in it, with unit-size coefficients): no
                    // jump, no flip of sign or basis between neighbouring angles.
                    let jump = (&sigma - p).amax();
                    assert!(
                        jump < 3.0 * step,
                        "{file}: Σ jumps by {jump} at β_c = {angle}"
                    );
                }
                // And it stays a basis of ker C1fc.
                let c = m.c1fc(&q) * &sigma;
                assert!(c.amax() < 1e-12, "{file}: C1fc Σ = {c}");
                prev = Some(sigma);
                angle += step;
            }
        }
    }
}

#[test]
fn manipulability_gradient_matches_finite_differences() {
    let mut rng = Lcg(99);
    let ops = [
        Operational::Planar,
        Operational::Position,
        Operational::PositionYaw,
        Operational::Pose,
    ];
    let mut checked = 0;
    for &(file, ..) in EXAMPLES {
        let m = load(file);
        for op in ops {
            if op.rows().len() > m.n_arm() + m.delta_mob() {
                continue;
            }
            for _ in 0..25 {
                let q = random_q(&m, &mut rng);
                let w = m.manipulability(&q, op);
                if w < 1e-3 {
                    continue;
                }
                let grad = m.manipulability_gradient(&q, op);
                assert_eq!(grad.len(), m.n());
                let h = 1e-6;
                for k in 0..m.n() {
                    let mut qp = q.clone();
                    let mut qm = q.clone();
                    qp[k] += h;
                    qm[k] -= h;
                    let fd = (m.manipulability(&qp, op) - m.manipulability(&qm, op)) / (2.0 * h);
                    let err = (fd - grad[k]).abs() / grad[k].abs().max(w).max(1e-3);
                    assert!(
                        err < 1e-6,
                        "{file} {op:?} q[{k}]: fd {fd} vs analytic {}",
                        grad[k]
                    );
                }
                checked += 1;
            }
        }
    }
    assert!(checked > 200, "only {checked} configurations checked");
}

/// The manipulability gradient's contraction over the arm coordinates and the heading, ⟨W, ∂J̄/∂q_k⟩ in
/// O(n_chain) by suffix and prefix sums, equals the same contraction of each ∂J̄/∂q_k built
/// whole — on every example robot (mimic joints, prismatic joints, steering, castors), every
/// operational space (the yaw-rate row of position_yaw too), random configurations and
/// weights.
#[test]
fn the_arm_contraction_of_the_jbar_derivative_equals_the_whole_derivative() {
    use nalgebra::{Isometry3, Vector3};
    let mut rng = Lcg(2027);
    let mut checked = 0;
    for path in wmm_tests::example_robot_paths() {
        let m = wmm_tests::load_robot(&path);
        let (nm, ncol) = (m.n_arm(), m.n_arm() + m.delta_mob());
        for op in Operational::ALL {
            let rows = op.rows();
            let yaw = rows.contains(&wmm_runtime::model::YAW_RATE_ROW);
            for _ in 0..10 {
                let q = random_q(&m, &mut rng);
                let mut frames = vec![Isometry3::identity(); m.n_frames()];
                m.frames(&q, &mut frames);
                let s = m.s(&q);
                // Random weights on the operational rows only.
                let mut w = DMatrix::zeros(wmm_runtime::model::YAW_RATE_ROW + 1, ncol);
                for &r in rows {
                    for c in 0..ncol {
                        w[(r, c)] = rng.uniform();
                    }
                }
                let w_lin: Vec<Vector3<f64>> = (0..ncol)
                    .map(|c| Vector3::new(w[(0, c)], w[(1, c)], w[(2, c)]))
                    .collect();
                let w_ang: Vec<Vector3<f64>> = (0..ncol)
                    .map(|c| Vector3::new(w[(3, c)], w[(4, c)], w[(5, c)]))
                    .collect();
                let w_yaw: Vec<f64> = (0..ncol).map(|c| w[(6, c)]).collect();
                let mut scratch = vec![Vector3::zeros(); m.n_chain()];
                let mut fast = vec![0.0; nm];
                let heading = m.jbar_derivative_contract(
                    &frames,
                    &s,
                    &w_lin,
                    &w_ang,
                    yaw.then_some(&w_yaw[..]),
                    &mut scratch,
                    &mut fast,
                );
                let rows_d = if yaw { 7 } else { 6 };
                let mut d = DMatrix::zeros(rows_d, ncol);
                fast.push(heading);
                let coords = (0..nm).chain([m.heading_index()]);
                for (i, k) in coords.enumerate() {
                    m.jbar_derivative_into(&frames, &s, &q, k, &mut d);
                    let whole: f64 = (0..rows_d)
                        .flat_map(|r| (0..ncol).map(move |c| (r, c)))
                        .map(|(r, c)| w[(r, c)] * d[(r, c)])
                        .sum();
                    let scale = whole.abs().max(1.0);
                    assert!(
                        (fast[i] - whole).abs() < 1e-12 * scale,
                        "{} {op:?} q[{k}]: {} vs {whole}",
                        path.display(),
                        fast[i]
                    );
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 1000, "only {checked} checked");
}
