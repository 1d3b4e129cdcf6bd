//! A whole URDF tree imported as one arm (tests/fixtures/tree_arm.urdf, docs/robot-format.md):
//! the chain base_link → tool0 is the arm; every other link's mass is carried by the chain link
//! it hangs from at the URDF's zero configuration (the base link and what is fixed to it by the
//! platform), the moving joints off the chain are locked, and only the chain's joints are
//! validated. Checked against Pinocchio's model of the same file
//! (tools/gen_urdf_tree_fixtures.py → tests/fixtures/tree_arm_pinocchio.json).

use wmm_runtime::dynamics::{Tree, reduced};
use wmm_tests::{load_robot, root};

fn fixture() -> serde_json::Value {
    fixture_of("tree_arm_pinocchio.json")
}

fn fixture_of(name: &str) -> serde_json::Value {
    let text = std::fs::read_to_string(root().join("tests/fixtures").join(name))
        .expect("the Pinocchio fixture");
    serde_json::from_str(&text).expect("JSON")
}

/// The worst difference between the arm block of the robot's inertia at the zero
/// configuration and Pinocchio's CRBA of the chain with its branches locked.
fn crba_difference(m: &wmm_runtime::Wmm, f: &serde_json::Value) -> f64 {
    let crba: Vec<Vec<f64>> = serde_json::from_value(f["crba"].clone()).expect("CRBA");
    let q = vec![0.0; m.n()];
    let u = vec![0.0; m.ndof()];
    let a_m = reduced(m, &Tree::whole(m), &q, &u).a_m(m);
    assert_eq!(crba.len(), m.n_arm());
    let mut worst = 0.0f64;
    for (i, row) in crba.iter().enumerate() {
        for (j, c) in row.iter().enumerate() {
            worst = worst.max((a_m[(i, j)] - c).abs());
        }
    }
    worst
}

#[test]
fn the_whole_tree_loads_and_its_off_chain_mass_is_carried() {
    // It loads: the bracket's fixed joint carries a <limit>, the finger's joint has lower =
    // upper = 0 and no effort or velocity — neither is on the chain.
    let m = load_robot(&root().join("tests/fixtures/tree_arm_robot.ron"));
    let f = fixture();
    let names: Vec<&str> = m.arm.joints.iter().map(|j| j.name.as_str()).collect();
    let chain: Vec<&str> = f["chain"]
        .as_array()
        .expect("chain")
        .iter()
        .map(|v| v.as_str().expect("name"))
        .collect();
    assert_eq!(names, chain);
    let mass = |k: &str| f[k].as_f64().expect("a number");
    let arm_mass: f64 = m.arm.joints.iter().map(|j| j.link.mass).sum();
    assert!((arm_mass - mass("chain_mass")).abs() < 1e-10, "{arm_mass}");
    assert!((arm_mass - mass("moving_mass")).abs() < 1e-10, "{arm_mass}");
    // The platform (40 kg in the robot file) carries the base link and the plate fixed to it.
    assert!((m.platform.mass - (40.0 + mass("base_mass"))).abs() < 1e-10);
    // The locked joints, with the mass below each: the head and its camera, the finger.
    let locked: Vec<(&str, f64)> = m
        .arm
        .locked
        .iter()
        .map(|l| (l.name.as_str(), l.mass))
        .collect();
    assert_eq!(locked.len(), 2, "{locked:?}");
    assert!(
        locked
            .iter()
            .any(|&(n, w)| n == "head_pan" && (w - 2.9).abs() < 1e-12)
    );
    assert!(
        locked
            .iter()
            .any(|&(n, w)| n == "finger_joint" && (w - 0.1).abs() < 1e-12)
    );
}

#[test]
fn the_chains_inertia_matches_pinocchio_with_the_branches_locked() {
    // The arm block of the whole robot's inertia at the zero configuration is the fixed-base
    // chain's joint-space inertia: the fixture tree, and a torso + 7-dof robot's.
    let m = load_robot(&root().join("tests/fixtures/tree_arm_robot.ron"));
    let worst = crba_difference(&m, &fixture());
    assert!(
        worst < 1e-10,
        "A_m differs from Pinocchio's CRBA by {worst}"
    );
    let m = load_robot(&root().join("examples/robots/torso_7dof.ron"));
    let f = fixture_of("torso_7dof_pinocchio.json");
    let worst = crba_difference(&m, &f);
    assert!(
        worst < 1e-10,
        "torso_7dof: A_m differs from Pinocchio's CRBA by {worst}"
    );
    let arm_mass: f64 = m.arm.joints.iter().map(|j| j.link.mass).sum();
    assert!((arm_mass - f["chain_mass"].as_f64().expect("mass")).abs() < 1e-10);
    assert!((m.platform.mass - 40.0 - f["base_mass"].as_f64().expect("mass")).abs() < 1e-10);
    // A plate, the arm's base, a bracket and a lidar, all fixed to the base link before the
    // first moving joint: the platform (30 kg in the robot file) carries them.
    let m = load_robot(&root().join("examples/robots/omni_plate_6r.ron"));
    let f = fixture_of("omni_plate_6r_pinocchio.json");
    let worst = crba_difference(&m, &f);
    assert!(worst < 1e-10, "omni_plate_6r: A_m differs by {worst}");
    let base = f["base_mass"].as_f64().expect("mass");
    assert!((base - 10.2).abs() < 1e-12, "{base}");
    assert!((m.platform.mass - 30.0 - base).abs() < 1e-10);
    let moving: f64 = m.arm.joints.iter().map(|j| j.link.mass).sum();
    assert!((moving - f["moving_mass"].as_f64().expect("mass")).abs() < 1e-10);
}

#[test]
fn only_the_chain_is_validated() {
    // The same tree, its chain pointed at the head instead: now head_pan is on the chain and
    // the arm's joints are off it; a bad limit on an off-chain joint is not reported, one on
    // the chain is.
    let urdf =
        std::fs::read_to_string(root().join("tests/fixtures/tree_arm.urdf")).expect("readable");
    let chain = wmm_runtime::files::urdf::chain(&urdf, "base_link", "camera").expect("loads");
    let names: Vec<&str> = chain.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["torso_lift", "head_pan"]);
    let bad = urdf.replace(
        "<limit lower=\"-1.5\" upper=\"1.5\" velocity=\"1.0\" effort=\"5.0\"/>",
        "<limit lower=\"1.5\" upper=\"-1.5\" velocity=\"1.0\" effort=\"5.0\"/>",
    );
    assert!(wmm_runtime::files::urdf::chain(&bad, "base_link", "tool0").is_ok());
    let d = wmm_runtime::files::urdf::chain(&bad, "base_link", "camera").expect_err("on the chain");
    assert!(
        d[0].message.contains("`head_pan` has lower limit 1.5"),
        "{d:?}"
    );
}
