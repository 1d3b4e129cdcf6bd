//! Arm forward kinematics and Jacobian against Pinocchio (fixtures from
//! `tools/gen_arm_fixtures.py`, which rebuilds each arm from the robot file's DH numbers), at
//! random joint values, to 1e-12. The platform is at the world origin.

use serde_json::Value;
use wmm_runtime::model::Operational;
use wmm_tests::root;

#[test]
fn arm_fk_and_jacobian_match_pinocchio() {
    let text = std::fs::read_to_string(root().join("tests/fixtures/arm_kinematics_pinocchio.json"))
        .expect("fixtures exist");
    let fixtures: Value = serde_json::from_str(&text).expect("JSON");
    let robots = fixtures["robots"].as_object().expect("robots");
    assert_eq!(robots.len(), 2);
    let num = |v: &Value| v.as_f64().expect("number");
    for (name, robot) in robots {
        let src = std::fs::read_to_string(root().join(format!("examples/robots/{name}.ron")))
            .expect("robot file");
        let m = wmm_runtime::robot::load(&src).expect("valid");
        let cases = robot["cases"].as_array().expect("cases");
        assert!(cases.len() >= 20);
        let mut worst = 0.0f64;
        for case in cases {
            let qm: Vec<f64> = case["q"].as_array().expect("q").iter().map(num).collect();
            let mut q = m.home.clone();
            q[..qm.len()].copy_from_slice(&qm);
            q[m.platform_index()..m.platform_index() + 3].fill(0.0);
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
