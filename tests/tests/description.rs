//! The robot's URDF (`wmm robot --urdf`, a trace's `/robot_description`) read by an independent
//! URDF reader (urdf-rs), and its forward kinematics — through the URDF's joints at the joint
//! states, and through the trace's TF tree — against wmm's own, to 1e-9, on every example robot
//! (all four wheel types, DH and URDF arms, mimic, prismatic and locked joints) and on a run of
//! missions on several of them.

// The worst error is printed beside the pass (`--nocapture`), for the notes.
#![allow(clippy::print_stderr)]

use std::{collections::HashMap, io::Cursor, path::Path};

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use wmm_runtime::{
    Wmm,
    files::description::{Description, describe},
    trace::mcap::{McapTrace, STATE_TOPIC},
};
use wmm_tests::{Lcg, root};

const TOLERANCE: f64 = 1e-9;

fn urdf_pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
    )
}

/// Each link's pose relative to `root` by urdf-rs's reading of the URDF, with each joint at its
/// value by name in `positions` (a mimic joint following its joint, the others at zero).
fn urdf_fk(
    robot: &urdf_rs::Robot,
    root: &str,
    positions: &HashMap<String, f64>,
) -> HashMap<String, Isometry3<f64>> {
    let value = |j: &urdf_rs::Joint| match &j.mimic {
        Some(m) => {
            m.multiplier.unwrap_or(1.0) * positions.get(&m.joint).copied().unwrap_or(0.0)
                + m.offset.unwrap_or(0.0)
        }
        None => positions.get(&j.name).copied().unwrap_or(0.0),
    };
    let mut poses = HashMap::from([(root.to_string(), Isometry3::identity())]);
    // Parents before children, whatever the file's order.
    for _ in 0..robot.joints.len() {
        for j in &robot.joints {
            let Some(parent) = poses.get(&j.parent.link).copied() else {
                continue;
            };
            let axis = Unit::new_normalize(Vector3::from(*j.axis.xyz));
            let motion = match j.joint_type {
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    Isometry3::from_parts(
                        Translation3::identity(),
                        UnitQuaternion::from_axis_angle(&axis, value(j)),
                    )
                }
                urdf_rs::JointType::Prismatic => Isometry3::from_parts(
                    (axis.into_inner() * value(j)).into(),
                    UnitQuaternion::identity(),
                ),
                urdf_rs::JointType::Fixed => Isometry3::identity(),
                ref other => panic!("a {other:?} joint in the description"),
            };
            poses.insert(j.child.link.clone(), parent * urdf_pose(&j.origin) * motion);
        }
    }
    poses
}

fn distance(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    (a.translation.vector - b.translation.vector)
        .norm()
        .max(a.rotation.angle_to(&b.rotation))
}

fn random_q(m: &Wmm, rng: &mut Lcg) -> Vec<f64> {
    let mut q: Vec<f64> = (0..m.n()).map(|_| 3.0 * rng.uniform()).collect();
    for (k, x) in q.iter_mut().take(m.n_arm()).enumerate() {
        let l = m.arm_limits(k);
        let (lo, hi) = (l.lower.max(-3.0), l.upper.min(3.0));
        *x = lo + (hi - lo) * rng.unit();
    }
    q
}

/// The joint states of q by name, as `/joint_states` has them.
fn positions(m: &Wmm, q: &[f64]) -> HashMap<String, f64> {
    m.joint_coordinates()
        .into_iter()
        .map(|(k, name)| (name, q[k]))
        .collect()
}

#[track_caller]
fn check_fk(file: &Path, m: &Wmm, d: &Description, robot: &urdf_rs::Robot, q: &[f64]) -> f64 {
    let links = urdf_fk(robot, &d.root, &positions(m, q));
    let mut frames = vec![Isometry3::identity(); m.n_frames()];
    m.frames(q, &mut frames);
    let platform = m.platform_pose(q);
    let mut worst: f64 = 0.0;
    for (name, frame) in d.frames.iter().zip(&frames) {
        let link = links
            .get(name)
            .unwrap_or_else(|| panic!("{}: no link `{name}` in the URDF", file.display()));
        let e = distance(&(platform * link), frame);
        assert!(
            e < TOLERANCE,
            "{}: `{name}` at q = {q:?}: {e:e} from wmm's frame",
            file.display()
        );
        worst = worst.max(e);
    }
    worst
}

#[test]
fn every_example_robots_urdf_reads_and_moves_as_wmms_model() {
    let mut rng = Lcg(7);
    let mut worst: f64 = 0.0;
    for file in wmm_tests::example_robot_paths() {
        let m = wmm_tests::load_robot(&file);
        let d = describe(&m).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let robot = urdf_rs::read_from_string(&d.urdf)
            .unwrap_or_else(|e| panic!("{}: urdf-rs: {e}\n{}", file.display(), d.urdf));
        // One tree: every link but the root has one parent joint, and every frame is a link.
        assert_eq!(
            robot.links.len(),
            robot.joints.len() + 1,
            "{}",
            file.display()
        );
        assert_eq!(robot.name, m.name);
        for name in &d.frames {
            assert!(robot.links.iter().any(|l| &l.name == name), "{name}");
        }
        // Every joint state names a joint of the URDF.
        for (_, name) in m.joint_coordinates() {
            assert!(
                robot.joints.iter().any(|j| j.name == name),
                "{}: the joint state `{name}` is no joint of the URDF",
                file.display()
            );
        }
        // A URDF arm keeps its file's links and meshes.
        if let Some(u) = &m.urdf {
            let source = urdf_rs::read_from_string(&u.text).expect("the arm's URDF reads");
            for l in source.links.iter().filter(|l| l.name != u.base_link) {
                if d.joints.iter().any(|j| j.child == l.name) {
                    let ours = robot.links.iter().find(|o| o.name == l.name).expect("kept");
                    assert_eq!(ours.visual.len(), l.visual.len(), "{}", l.name);
                }
            }
        }
        worst = worst.max(check_fk(&file, &m, &d, &robot, &m.home));
        for _ in 0..20 {
            let q = random_q(&m, &mut rng);
            worst = worst.max(check_fk(&file, &m, &d, &robot, &q));
        }
    }
    eprintln!("worst frame error over the example robots: {worst:e}");
}

/// The wheels' frames move as the model rolls them: each wheel's centre where Campion's
/// geometry puts it, its axle along (cos(α+β), sin(α+β), 0), turned by its spin angle.
#[test]
fn the_wheels_frames_follow_the_spin_steering_and_swivel_angles() {
    let mut rng = Lcg(11);
    for file in wmm_tests::example_robot_paths() {
        let m = wmm_tests::load_robot(&file);
        let d = describe(&m).expect("described");
        let robot = urdf_rs::read_from_string(&d.urdf).expect("reads");
        for _ in 0..5 {
            let q = random_q(&m, &mut rng);
            let links = urdf_fk(&robot, &d.root, &positions(&m, &q));
            for (i, w) in m.wheels.iter().enumerate() {
                let j = robot
                    .joints
                    .iter()
                    .find(|j| j.name == w.name)
                    .expect("spin");
                let frame = links[&j.child.link];
                let beta = m.wheel_beta(i, &q);
                let (s, c) = w.alpha.sin_cos();
                let (sb, cb) = (w.alpha + beta).sin_cos();
                let trail = match w.kind {
                    wmm_runtime::model::WheelKind::Castor { d } => Vector3::new(sb, -cb, 0.0) * d,
                    _ => Vector3::zeros(),
                };
                let centre = Vector3::new(w.l * c, w.l * s, w.r) + trail;
                assert!(
                    (frame.translation.vector - centre).norm() < TOLERANCE,
                    "{}",
                    w.name
                );
                let axle = frame.rotation * Vector3::x();
                assert!(
                    (axle - Vector3::new(cb, sb, 0.0)).norm() < TOLERANCE,
                    "{}",
                    w.name
                );
                // The spin: the frame's z turned about the axle by φ from the vertical.
                let phi = q[m.spin_index() + i];
                let up = frame.rotation * Vector3::z();
                let expect =
                    UnitQuaternion::from_axis_angle(&Unit::new_normalize(axle), phi) * Vector3::z();
                assert!((up - expect).norm() < TOLERANCE, "{}: spin", w.name);
            }
        }
    }
}

/// A transform of the trace: (parent, child, pose).
fn transforms(v: &serde_json::Value) -> Vec<(String, String, Isometry3<f64>)> {
    let n = |v: &serde_json::Value, k: &str| v[k].as_f64().expect("a number");
    v["transforms"]
        .as_array()
        .expect("transforms")
        .iter()
        .map(|t| {
            let (p, r) = (&t["translation"], &t["rotation"]);
            (
                t["parent_frame_id"].as_str().expect("parent").to_string(),
                t["child_frame_id"].as_str().expect("child").to_string(),
                Isometry3::from_parts(
                    Translation3::new(n(p, "x"), n(p, "y"), n(p, "z")),
                    UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(
                        n(r, "w"),
                        n(r, "x"),
                        n(r, "y"),
                        n(r, "z"),
                    )),
                ),
            )
        })
        .collect()
}

/// A frame's pose in `odom` by composing the tree's transforms up to it.
fn through_tree(
    tree: &HashMap<String, (String, Isometry3<f64>)>,
    frame: &str,
) -> Option<Isometry3<f64>> {
    let mut pose = Isometry3::identity();
    let mut at = frame.to_string();
    for _ in 0..=tree.len() {
        if at == "odom" {
            return Some(pose);
        }
        let (parent, t) = tree.get(&at)?;
        pose = t * pose;
        at = parent.clone();
    }
    None
}

/// A mission's trace, read back: its URDF, the TF tree at sampled ticks against wmm's forward
/// kinematics at the state's q, and the URDF at the joint states against the TF tree.
fn check_trace(mission: &str) -> f64 {
    let path = root().join(mission);
    let l = wmm_tests::load(&path, &[]);
    let mut buf = Cursor::new(Vec::new());
    {
        let mut sink = McapTrace::new(&mut buf, &Default::default())
            .and_then(|t| t.with_robot(&l.model, l.scene.as_ref()))
            .expect("trace starts");
        wmm_tests::run(&path, &mut sink);
        sink.finish().expect("trace finishes");
    }
    let bytes = buf.into_inner();
    let (mut urdf, mut statics, mut tf, mut states, mut joints) =
        (None, Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for m in mcap::MessageStream::new(&bytes).expect("stream") {
        let m = m.expect("message");
        let v: serde_json::Value = serde_json::from_slice(&m.data).expect("json");
        match m.channel.topic.as_str() {
            "/robot_description" => {
                assert_eq!(
                    m.channel.schema.as_ref().map(|s| s.name.as_str()),
                    Some("std_msgs/msg/String")
                );
                urdf = Some(v["data"].as_str().expect("text").to_string());
            }
            "/tf_static" => statics.extend(transforms(&v)),
            "/tf" => tf.push(transforms(&v)),
            "/joint_states" => joints.push(v),
            STATE_TOPIC => states.push(v),
            _ => {}
        }
    }
    let urdf = urdf.expect("a /robot_description");
    let robot = urdf_rs::read_from_string(&urdf).expect("urdf-rs reads it");
    let d = describe(&l.model).expect("described");
    assert_eq!(urdf, d.urdf);
    assert_eq!(tf.len(), states.len(), "{mission}: a /tf per tick");
    assert_eq!(
        joints.len(),
        states.len(),
        "{mission}: a /joint_states per tick"
    );
    let m = &l.model;
    let mut worst: f64 = 0.0;
    let ticks = states.len();
    for k in (0..ticks).step_by((ticks / 25).max(1)).chain([ticks - 1]) {
        let mut tree: HashMap<String, (String, Isometry3<f64>)> = HashMap::new();
        for (parent, child, t) in statics.iter().chain(&tf[k]) {
            assert!(
                tree.insert(child.clone(), (parent.clone(), *t)).is_none(),
                "{mission}: `{child}` has two parents"
            );
        }
        let q: Vec<f64> = states[k]["q"]
            .as_array()
            .expect("q")
            .iter()
            .map(|x| x.as_f64().expect("number"))
            .collect();
        let mut frames = vec![Isometry3::identity(); m.n_frames()];
        m.frames(&q, &mut frames);
        for (name, frame) in d.frames.iter().zip(&frames) {
            let pose = through_tree(&tree, name)
                .unwrap_or_else(|| panic!("{mission}: `{name}` is not in the TF tree"));
            let e = distance(&pose, frame);
            assert!(
                e < TOLERANCE,
                "{mission}, tick {k}: `{name}` {e:e} from wmm's frame"
            );
            worst = worst.max(e);
        }
        // Every link of the URDF, at the joint states, where the TF tree puts it.
        let js = &joints[k];
        let by_name: HashMap<String, f64> = js["name"]
            .as_array()
            .expect("names")
            .iter()
            .zip(js["position"].as_array().expect("positions"))
            .map(|(n, p)| {
                (
                    n.as_str().expect("name").into(),
                    p.as_f64().expect("number"),
                )
            })
            .collect();
        let links = urdf_fk(&robot, &d.root, &by_name);
        let platform = through_tree(&tree, &d.root).expect("odom → the platform");
        for link in &robot.links {
            let pose = through_tree(&tree, &link.name)
                .unwrap_or_else(|| panic!("{mission}: the link `{}` has no frame", link.name));
            let e = distance(&pose, &(platform * links[&link.name]));
            assert!(
                e < TOLERANCE,
                "{mission}, tick {k}: link `{}` {e:e}",
                link.name
            );
            worst = worst.max(e);
        }
    }
    worst
}

#[test]
fn the_traces_tf_tree_and_joint_states_move_the_urdf_as_wmm_moves_the_robot() {
    let mut worst: f64 = 0.0;
    // A unicycle with a planar arm; the castor robot with a DH 6R arm, in 3D; the car-like
    // robot and the two-steer one (steering); the omnidirectional URDF 6R arm; the mecanum
    // robot's URDF arm with a mimic gripper; the telescopic (prismatic) lift; the torso.
    for mission in [
        "missions/hello.wmm",
        "missions/experimental_contact_3d.wmm",
        "missions/car_like.wmm",
        "missions/two_steer.wmm",
        "missions/plate_reach.wmm",
        "missions/gripper_reach.wmm",
        "missions/telescope_reach.wmm",
        "missions/torso_reach.wmm",
    ] {
        worst = worst.max(check_trace(mission));
    }
    eprintln!("worst frame error through the traces' TF trees: {worst:e}");
}
