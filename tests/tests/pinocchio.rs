//! Arm forward kinematics and Jacobian against Pinocchio (fixtures from
//! `tools/gen_arm_fixtures.py`, which rebuilds each arm from the robot file's DH numbers), at
//! random joint values, to 1e-12. The platform is at the world origin.

use serde_json::Value;
use wmm_runtime::model::Operational;
use wmm_tests::root;

/// A fixture of tests/fixtures, parsed.
fn fixture(name: &str) -> Value {
    let text =
        std::fs::read_to_string(root().join("tests/fixtures").join(name)).expect("fixtures exist");
    serde_json::from_str(&text).expect("JSON")
}

fn num(v: &Value) -> f64 {
    v.as_f64().expect("number")
}

fn vec(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(num).collect()
}

#[test]
fn arm_fk_and_jacobian_match_pinocchio() {
    let fixtures = fixture("arm_pinocchio.json");
    let robots = fixtures["robots"].as_object().expect("robots");
    assert_eq!(robots.len(), 2);
    for (name, robot) in robots {
        let src = std::fs::read_to_string(root().join(format!("examples/robots/{name}.ron")))
            .expect("robot file");
        let m = wmm_runtime::files::robot::load(&src).expect("valid");
        let cases = robot["cases"].as_array().expect("cases");
        assert!(cases.len() >= 20);
        let mut worst = 0.0f64;
        for case in cases {
            let qm: Vec<f64> = case["q"].as_array().expect("q").iter().map(num).collect();
            let mut q = m.home.clone();
            q[..qm.len()].copy_from_slice(&qm);
            m.set_planar_pose(&mut q, [0.0; 3]);
            let fk = m.ee_pose(&q).to_homogeneous();
            let j = m.op_jacobian(&q, Operational::Pose);
            for r in 0..4 {
                for c in 0..4 {
                    worst = worst.max((fk[(r, c)] - num(&case["fk"][r][c])).abs());
                }
            }
            for r in 0..6 {
                for c in 0..m.n_arm() {
                    worst = worst.max((j[(r, c)] - num(&case["J"][r][c])).abs());
                }
            }
        }
        assert!(worst < 1e-12, "{name}: largest difference {worst:e}");
    }
}

#[test]
fn an_arm_imported_from_urdf_matches_pinocchio_and_its_dh_twin() {
    let fixtures = fixture("urdf_6r_pinocchio.json");
    let urdf = wmm_tests::load_robot(&root().join("examples/robots/unicycle_castor_urdf6r.ron"));
    let dh = wmm_tests::load_robot(&root().join("examples/robots/unicycle_castor_6r.ron"));
    assert_eq!(urdf.n(), dh.n());
    let mount = urdf.arm.mount.translation.vector;
    let cases = fixtures["cases"].as_array().expect("cases");
    assert!(cases.len() >= 20);
    let mut worst = 0.0f64;
    for case in cases {
        let qm: Vec<f64> = case["q"].as_array().expect("q").iter().map(num).collect();
        let mut q = urdf.home.clone();
        q[..qm.len()].copy_from_slice(&qm);
        urdf.set_planar_pose(&mut q, [0.0; 3]);
        // Pinocchio's world is the URDF base; ours puts the base at the mount (a translation).
        let fk = urdf.ee_pose(&q).to_homogeneous();
        for r in 0..3 {
            for c in 0..4 {
                let shift = if c == 3 { mount[r] } else { 0.0 };
                worst = worst.max((fk[(r, c)] - shift - num(&case["fk"][r][c])).abs());
            }
        }
        let j = urdf.op_jacobian(&q, Operational::Pose);
        for r in 0..6 {
            for c in 0..urdf.n_arm() {
                worst = worst.max((j[(r, c)] - num(&case["J"][r][c])).abs());
            }
        }
        // The same arm written as DH parameters gives the same kinematics.
        let twin = (dh.ee_pose(&q).to_homogeneous() - fk).amax();
        assert!(twin < 1e-12, "DH twin differs by {twin:e}");
        assert!((dh.jacobian(&q) - urdf.jacobian(&q)).amax() < 1e-12);
    }
    assert!(worst < 1e-12, "largest difference from Pinocchio {worst:e}");
    // And the same inertial parameters.
    for (a, b) in urdf.arm.joints.iter().zip(&dh.arm.joints) {
        assert!((a.link.mass - b.link.mass).abs() < 1e-15);
        assert!((a.link.com - b.link.com).norm() < 1e-12);
        assert!((a.link.inertia - b.link.inertia).amax() < 1e-12);
    }
}

#[test]
fn fixed_base_arm_dynamics_match_pinocchio() {
    use wmm_runtime::dynamics::Tree;
    let fixtures = fixture("arm_pinocchio.json");
    for (name, robot) in fixtures["robots"].as_object().expect("robots") {
        let src = std::fs::read_to_string(root().join(format!("examples/robots/{name}.ron")))
            .expect("robot file");
        let m = wmm_runtime::files::robot::load(&src).expect("valid");
        let tree = Tree::arm(&m);
        let mut worst = 0.0f64;
        for case in robot["cases"].as_array().expect("cases") {
            let (q, v) = (vec(&case["q"]), vec(&case["v"]));
            let a = tree.crba(&q);
            for r in 0..q.len() {
                for c in 0..q.len() {
                    worst = worst.max((a[(r, c)] - num(&case["M"][r][c])).abs());
                }
            }
            for (x, y) in tree.bias(&q, &v).iter().zip(vec(&case["nle"])) {
                worst = worst.max((x - y).abs());
            }
            for (x, y) in tree.gravity_torques(&q).iter().zip(vec(&case["g"])) {
                worst = worst.max((x - y).abs());
            }
        }
        assert!(worst < 1e-10, "{name}: largest difference {worst:e}");
    }
}

#[test]
fn whole_body_reduced_dynamics_match_pinocchio() {
    use wmm_runtime::dynamics::{Tree, reduced};
    let fixtures = fixture("whole_body_unicycle_2r.json");
    let m = wmm_tests::load_robot(&root().join("examples/robots/unicycle_2r.ron"));
    let tree = Tree::whole(&m);
    let cases = fixtures["cases"].as_array().expect("cases");
    assert!(cases.len() >= 20);
    let mut worst = 0.0f64;
    for case in cases {
        let (q, u) = (vec(&case["q"]), vec(&case["u"]));
        let r = reduced(&m, &tree, &q, &u);
        for i in 0..m.n() {
            for j in 0..m.n() {
                worst = worst.max((r.a[(i, j)] - num(&case["A"][i][j])).abs());
            }
        }
        for i in 0..m.ndof() {
            for j in 0..m.ndof() {
                worst = worst.max((r.a_bar[(i, j)] - num(&case["A_bar"][i][j])).abs());
            }
            worst = worst.max((r.c_bar_u[i] - num(&case["C_bar_u"][i])).abs());
            worst = worst.max((r.g_bar[i] - num(&case["g_bar"][i])).abs());
        }
    }
    assert!(worst < 1e-10, "largest difference {worst:e}");
}

/// The wheels' forces and the margins of `dynamics::stability` against an independent
/// computation (tools/gen_wheel_force_fixtures.py): Pinocchio's whole-body dynamics of the
/// unicycle_2r, the wheels' rolling and no-skid constraints written there from Campion's
/// equations, λ the minimum-norm solution of eq. (25), the ground reaction from Pinocchio's
/// centroidal momentum, the normal loads by least squares. At 12 random states (q, u, u̇)
/// under the torques that give them, both wheels given μ = 0.6: each wheel's tangential force,
/// the reaction, the ZMP, the normal loads and the slip margins, to 1e-9 relative.
#[test]
fn wheel_forces_and_slip_margins_match_pinocchio() {
    use wmm_runtime::dynamics::{Tree, actuators, stability};
    let fixtures = fixture("wheel_forces_unicycle_2r.json");
    let mu = num(&fixtures["meta"]["mu"]);
    let dir = root().join("examples/robots");
    let src = std::fs::read_to_string(dir.join("unicycle_2r.ron"))
        .expect("readable")
        .replace("actuated: true)", &format!("actuated: true, mu: {mu})"));
    let m = wmm_runtime::files::robot::load(&src).expect("valid");
    assert!(m.ground.mu.iter().all(|x| *x == Some(mu)));
    // Γ's order in the fixture: the arm joints, then the wheels' spins.
    let coords: Vec<usize> = actuators(&m).iter().map(|a| a.coord).collect();
    assert_eq!(coords, [0, 1, m.spin_index(), m.spin_index() + 1]);
    let tree = Tree::whole(&m);
    let cases = fixtures["cases"].as_array().expect("cases");
    assert!(cases.len() >= 12);
    let (mut worst, mut slips) = (0.0f64, 0);
    for case in cases {
        let (q, u, udot, gamma) = (
            vec(&case["q"]),
            vec(&case["u"]),
            vec(&case["udot"]),
            vec(&case["gamma"]),
        );
        let mg = stability::margins(&m, &tree, &q, &u, &udot, &gamma, &Default::default());
        let force = vec(&case["force"]);
        let scale = 1.0 + force.iter().map(|f| f.abs()).fold(0.0, f64::max);
        let mut diff = |a: f64, b: f64| worst = worst.max((a - b).abs() / scale);
        for k in 0..3 {
            diff(mg.reaction.force[k], force[k]);
            diff(mg.reaction.moment[k], num(&case["moment"][k]));
        }
        let zmp = mg.zmp.expect("pressed on the ground");
        diff(zmp.x * scale, num(&case["zmp"][0]) * scale);
        diff(zmp.y * scale, num(&case["zmp"][1]) * scale);
        for (i, p) in mg.points.iter().enumerate() {
            diff(p.x * scale, num(&case["points"][i][0]) * scale);
            diff(p.y * scale, num(&case["points"][i][1]) * scale);
            diff(mg.normal[i], num(&case["normal"][i]));
        }
        for i in 0..2 {
            diff(mg.tangential[i].x, num(&case["tangential"][i][0]));
            diff(mg.tangential[i].y, num(&case["tangential"][i][1]));
            match (mg.slip[i], case["slip"][i].as_f64()) {
                (Some(s), Some(want)) => {
                    diff(s * scale, want * scale);
                    slips += 1;
                }
                (Some(s), None) => assert_eq!(s, f64::NEG_INFINITY, "a wheel off the ground"),
                (None, _) => panic!("wheel {i} has μ"),
            }
        }
    }
    assert!(slips >= 12, "{slips} slip margins compared");
    assert!(worst < 1e-9, "largest relative difference {worst:e}");
}
