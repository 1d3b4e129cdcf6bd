//! Mimic joints on an arm chain (a URDF `<mimic>`: θ_j = m θ_i + o) are one coordinate with
//! their coupling in the kinematics, the dynamics and the limits. Checked against Pinocchio's
//! own mimic support (tools/gen_mimic_fixtures.py → tests/fixtures/mimic_pinocchio.json), against
//! finite differences of the forward kinematics and of J̄, and against the same chain with the
//! couplings removed (every joint a coordinate), projected by T = ∂θ/∂q.

use nalgebra::{DMatrix, Isometry3, Vector3};
use wmm_runtime::Wmm;
use wmm_runtime::dynamics::{Tree, reduced};
use wmm_runtime::model::{Operational, orientation};
use wmm_tests::{load_robot, root};

fn robot(name: &str) -> Wmm {
    load_robot(&root().join("examples/robots").join(format!("{name}.ron")))
}

/// The full q: home, with the arm's coordinates `arm` and the platform at the origin.
fn at(m: &Wmm, arm: &[f64]) -> Vec<f64> {
    let mut q = m.home.clone();
    q[..arm.len()].copy_from_slice(arm);
    let p = m.platform_index();
    q[p..p + 3].fill(0.0);
    q
}

fn matrix(v: &serde_json::Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = serde_json::from_value(v.clone()).expect("a matrix");
    DMatrix::from_fn(rows.len(), rows[0].len(), |r, c| rows[r][c])
}

#[test]
fn mimic_chains_agree_with_pinocchio() {
    let text = std::fs::read_to_string(root().join("tests/fixtures/mimic_pinocchio.json"))
        .expect("the Pinocchio fixture");
    let f: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    let cases = f["cases"].as_array().expect("cases");
    assert_eq!(cases.len(), 2);
    for case in cases {
        let m = robot(case["robot"].as_str().expect("name"));
        let coords: Vec<String> = serde_json::from_value(case["coordinates"].clone()).expect("");
        let names: Vec<String> = (0..m.n_arm())
            .map(|k| m.arm_joint(k).name.clone())
            .collect();
        assert_eq!(names, coords);
        // Fewer coordinates than chain joints: the mimics follow.
        assert!(m.n_chain() > m.n_arm());
        let arm = Tree::arm(&m);
        let mount_inv = m.arm.mount.inverse();
        for c in case["configs"].as_array().expect("configs") {
            let qa: Vec<f64> = serde_json::from_value(c["q"].clone()).expect("q");
            let q = at(&m, &qa);
            // The tip in the base link's frame (the platform at the origin).
            let tip = (mount_inv * m.ee_pose(&q)).to_homogeneous();
            let err = (tip - matrix(&c["tip"])).amax();
            assert!(err < 1e-12, "{}: tip off by {err} at {qa:?}", m.name);
            // Its Jacobian over the arm's coordinates (the mount does not turn: world axes are
            // the base link's).
            let j = m.jacobian(&q);
            let pj = matrix(&c["jacobian"]);
            let err = (j.columns(0, m.n_arm()) - &pj).amax();
            assert!(err < 1e-12, "{}: Jacobian off by {err}", m.name);
            // The joint-space inertia and gravity of the fixed-base chain, in coordinates: the
            // chain's (Pinocchio's, without armature) plus each coordinate's drive armature
            // on its own diagonal (the mimics have none).
            let a = arm.inertia_q(&qa);
            let mut pa = matrix(&c["crba"]);
            for k in 0..m.n_arm() {
                pa[(k, k)] += m.arm_joint(k).armature;
            }
            let err = (&a - &pa).amax();
            assert!(
                err < 1e-10,
                "{}: CRBA off by {err} at {qa:?}: {a} vs {pa}",
                m.name
            );
            let zero = vec![0.0; m.n_arm()];
            let g = arm.rnea_q(&qa, &zero, &zero);
            let pg: Vec<f64> = serde_json::from_value(c["gravity"].clone()).expect("g");
            let err = g
                .iter()
                .zip(&pg)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(err < 1e-10, "{}: gravity off by {err}", m.name);
            // The whole robot's reduced inertia: its arm block is that chain's.
            let u = vec![0.0; m.ndof()];
            let a_m = reduced(&m, &Tree::whole(&m), &q, &u).a_m(&m);
            assert!((a_m - a).amax() < 1e-10);
        }
    }
}

/// The rotation vector taking `a` to `b` (world frame).
fn turn(a: &Isometry3<f64>, b: &Isometry3<f64>) -> Vector3<f64> {
    orientation::log(&(b.rotation * a.rotation.inverse()))
}

#[test]
fn mimic_jacobians_and_their_derivatives_match_finite_differences() {
    let h = 1e-6;
    let mut rng = wmm_tests::Lcg(5);
    let mut next = move || rng.unit();
    for name in ["telescope_lift", "mecanum_gripper_7dof"] {
        let m = robot(name);
        for _ in 0..4 {
            let mut q = m.home.clone();
            for (k, x) in q[..m.n_arm()].iter_mut().enumerate() {
                let l = m.arm_limits(k);
                *x = l.lower + (l.upper - l.lower) * (0.1 + 0.8 * next());
            }
            q[m.heading_index()] = 6.0 * next() - 3.0;
            // J: each arm column against central differences of the tool frame.
            let j = m.jacobian(&q);
            for k in 0..m.n_arm() {
                let (mut a, mut b) = (q.clone(), q.clone());
                a[k] -= h;
                b[k] += h;
                let (pa, pb) = (m.ee_pose(&a), m.ee_pose(&b));
                let v = (pb.translation.vector - pa.translation.vector) / (2.0 * h);
                let w = turn(&pa, &pb) / (2.0 * h);
                for r in 0..3 {
                    assert!((j[(r, k)] - v[r]).abs() < 1e-7, "{name} v col {k}");
                    assert!((j[(3 + r, k)] - w[r]).abs() < 1e-7, "{name} w col {k}");
                }
            }
            // ∂J̄/∂q_k (pose rows, and the yaw row) against differences of J̄.
            for k in (0..m.n_arm()).chain([m.heading_index()]) {
                let d = m.jbar_derivative(&q, k);
                let (mut a, mut b) = (q.clone(), q.clone());
                a[k] -= h;
                b[k] += h;
                let fd = (m.op_jbar(&b, Operational::Pose) - m.op_jbar(&a, Operational::Pose))
                    / (2.0 * h);
                let err = (&d - &fd).amax();
                assert!(err < 1e-6, "{name}: dJ/dq{k} off by {err}");
                let fd_yaw = (m.op_jbar(&b, Operational::PositionYaw)
                    - m.op_jbar(&a, Operational::PositionYaw))
                    / (2.0 * h);
                let mut frames = vec![Isometry3::identity(); m.n_frames()];
                m.frames(&q, &mut frames);
                let mut d7 = DMatrix::zeros(7, d.ncols());
                m.jbar_derivative_into(&frames, &m.s(&q), &q, k, &mut d7);
                for c in 0..d.ncols() {
                    let e = (d7[(6, c)] - fd_yaw[(3, c)]).abs();
                    assert!(e < 1e-6, "{name}: d(yaw row)/dq{k} col {c} off by {e}");
                }
            }
            // The manipulability gradient over the coupled coordinates.
            let g = m.manipulability_gradient(&q, Operational::Position);
            for k in 0..m.n_arm() {
                let (mut a, mut b) = (q.clone(), q.clone());
                a[k] -= h;
                b[k] += h;
                let fd = (m.manipulability(&b, Operational::Position)
                    - m.manipulability(&a, Operational::Position))
                    / (2.0 * h);
                assert!(
                    (g[k] - fd).abs() < 1e-6,
                    "{name}: dw/dq{k} {} vs {fd}",
                    g[k]
                );
            }
        }
    }
}

#[test]
fn the_coupling_is_the_uncoupled_chain_projected() {
    // The telescope with its <mimic> elements removed: four independent segments. Its
    // inertia projected by T (θ = T q) is the coupled robot's, at any configuration.
    let dir = root().join("examples/robots");
    let urdf = std::fs::read_to_string(dir.join("telescope_lift.urdf")).expect("URDF");
    let free = wmm_tests::without_mimics(&urdf);
    let coupled = robot("telescope_lift");
    let robot_src = std::fs::read_to_string(dir.join("telescope_lift.ron")).expect("robot");
    let robot_src = robot_src.replace(
        "arm: [0.6, 0.05, 1.2]",
        "arm: [0.6, 0.05, 0.05, 0.05, 0.05, 1.2]",
    );
    let mut read = |_: &str| Ok(free.clone());
    let uncoupled = wmm_runtime::files::robot::load_with(&robot_src, &mut read).expect("loads");
    assert_eq!((coupled.n_arm(), uncoupled.n_arm()), (3, 6));
    // T: lift, segments (all four follow the first), wrist.
    let t = DMatrix::from_fn(6, 3, |r, c| match (r, c) {
        (0, 0) | (5, 2) => 1.0,
        (1..=4, 1) => 1.0,
        _ => 0.0,
    });
    for qa in [[0.3, 0.02, -1.0], [1.0, 0.11, 2.5]] {
        let theta = &t * nalgebra::DVector::from_column_slice(&qa);
        let a_free = Tree::arm(&uncoupled).inertia_q(theta.as_slice());
        let a = Tree::arm(&coupled).inertia_q(&qa);
        assert!((t.transpose() * a_free * &t - a).amax() < 1e-12);
        // The tool goes where the uncoupled chain's does.
        let (q, qf) = (at(&coupled, &qa), at(&uncoupled, theta.as_slice()));
        let d = coupled.ee_pose(&q).translation.vector - uncoupled.ee_pose(&qf).translation.vector;
        assert!(d.norm() < 1e-14);
    }
}

/// A two-joint chain whose second joint follows the first by `mimic`, with `limit` on it.
fn pair(mimic: &str, limit: &str) -> String {
    format!(
        "<robot name=\"pair\"><link name=\"base\"/><link name=\"a\"/><link name=\"b\"/>
         <joint name=\"j1\" type=\"revolute\"><parent link=\"base\"/><child link=\"a\"/>
           <axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" velocity=\"2\" effort=\"5\"/></joint>
         <joint name=\"j2\" type=\"revolute\"><parent link=\"a\"/><child link=\"b\"/>
           <origin xyz=\"0.3 0 0\"/><axis xyz=\"0 0 1\"/>{limit}{mimic}</joint>
         </robot>"
    )
}

#[test]
fn a_coordinate_keeps_only_the_range_its_followers_allow() {
    let limit = "<limit lower=\"-1\" upper=\"1\" velocity=\"1\" effort=\"5\"/>";
    // θ2 = −2 θ1 + 0.5 within [−1, 1]: θ1 within [−0.25, 0.75]; |θ̇1| ≤ 1/2.
    let src = pair(
        "<mimic joint=\"j1\" multiplier=\"-2\" offset=\"0.5\"/>",
        limit,
    );
    let chain = wmm_runtime::files::urdf::chain(&src, "base", "b").expect("loads");
    let arm = wmm_runtime::model::Arm {
        mount: Isometry3::identity(),
        joints: chain.joints,
        tool: Isometry3::identity(),
        locked: Vec::new(),
    };
    let (coupling, axes) = arm.axes().expect("a range is left");
    assert_eq!(axes.len(), 1);
    assert_eq!((coupling[1].coord, coupling[1].scale), (0, -2.0));
    let l = axes[0].limits;
    assert!(
        (l.lower + 0.25).abs() < 1e-15 && (l.upper - 0.75).abs() < 1e-15,
        "{l:?}"
    );
    assert!((l.velocity - 0.5).abs() < 1e-15);
    // No range left: located at the coupling.
    let src = pair("<mimic joint=\"j1\" multiplier=\"1\" offset=\"3\"/>", limit);
    let d = wmm_runtime::files::urdf::chain(&src, "base", "b").expect_err("empty");
    assert_eq!(d[0].code, "wmm::urdf::mimic");
    assert!(d[0].message.contains("no range left"), "{d:?}");
    let at = d[0].labels[0].span;
    assert!(src[at.start..at.end].starts_with("<mimic"));
    // A cycle of two mimics, and a multiplier that is not a number.
    let cyc = pair("<mimic joint=\"j1\"/>", limit).replace(
        "effort=\"5\"/></joint>\n         <joint name=\"j2\"",
        "effort=\"5\"/><mimic joint=\"j2\"/></joint>\n         <joint name=\"j2\"",
    );
    let d = wmm_runtime::files::urdf::chain(&cyc, "base", "b").expect_err("cycle");
    assert!(
        d.iter().any(|d| d.message.contains("form a cycle")),
        "{d:?}"
    );
    // A mimic without a <limit> of its own: the joint it follows bounds it.
    let bare = pair("<mimic joint=\"j1\" multiplier=\"0.5\"/>", "");
    let chain = wmm_runtime::files::urdf::chain(&bare, "base", "b").expect("loads");
    assert_eq!(chain.joints.len(), 2);
    let nan = pair("<mimic joint=\"j1\" multiplier=\"two\"/>", limit);
    let d = wmm_runtime::files::urdf::chain(&nan, "base", "b").expect_err("not a number");
    assert!(d[0].message.contains("not a finite number"), "{d:?}");
}

#[test]
fn the_telescope_keeps_near_every_segments_limits_on_the_simulator() {
    // The shipped telescope reach with its joint-limit constraint: the coordinate's range is
    // every segment's; the run ends and every segment stayed within 0 … 0.13 m but for what
    // the potential lets through (it retracts onto its lower limit here: a hard limit that
    // always holds is issue 18's).
    let (_, s) = wmm_tests::run_sim(
        &root().join("missions/telescope_reach.wmm"),
        &mut wmm_runtime::trace::NoTrace,
        |c| c,
    );
    assert_eq!(
        s.outcome,
        wmm_runtime::trace::RunOutcome::Success,
        "{}",
        s.final_state
    );
    let m = robot("telescope_lift");
    let l = m.arm_limits(1);
    assert_eq!((l.lower, l.upper), (0.0, 0.13));
    let q = &s.final_q;
    for j in 0..m.n_chain() {
        if m.arm.joints[j].name.starts_with("joint_arm_l") {
            let v = m.chain_value(j, q);
            assert!(
                (-0.003..=0.133).contains(&v),
                "{}: {v}",
                m.arm.joints[j].name
            );
        }
    }
}
