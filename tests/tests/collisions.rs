//! Collision checks (backend/collision.rs, docs/scene-format.md "Collisions"): the simulator
//! and the ideal robot check the platform's footprint and the arm's links against every
//! obstacle and board of the scene, known to the controller or not, and the arm against the
//! platform and itself, at every integration step; a penetration ends the run as a fault with a
//! `collision` event. Missions either succeed with no penetration on any tick — recomputed here
//! from the trace, independently of the backend's own check — or end in that fault.

use std::path::{Path, PathBuf};

use wmm_runtime::backend::collision::Checker;
use wmm_runtime::trace::{EventKind, RunOutcome, Sample};
use wmm_tests::{Recorder, load_robot, root, run, run_sim, scene_for, shipped_missions};

fn scratch() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("wmm-collisions-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    dir
}

/// The deepest penetration over every recorded tick of a run of `path`, m (0: none).
fn deepest(path: &Path, samples: &[Sample]) -> (f64, String) {
    let (_, c) = wmm_tests::compile(path);
    let mission = c.mission.expect("compiles");
    let model = wmm_tests::robot_for(path, &mission.robot);
    let scene = scene_for(path, &mission);
    let mut checker = Checker::new(&model, scene.as_ref());
    let mut worst = (0.0, String::new());
    for s in samples {
        if let Some(c) = checker.check(&model, &s.q)
            && c.depth > worst.0
        {
            worst = (c.depth, format!("{c} at t = {} s", s.t));
        }
    }
    worst
}

fn collision_of(events: &[wmm_runtime::trace::Event]) -> Option<(String, String, f64)> {
    events.iter().find_map(|e| match &e.kind {
        EventKind::Collision { a, b, depth, .. } => Some((a.clone(), b.clone(), *depth)),
        _ => None,
    })
}

/// The first tick of a run where an arm coordinate is outside its position limits, or its
/// velocity beyond its limit (the command's, exactly; under torque control the measured one,
/// within 2 %), described.
fn beyond_limits(path: &Path, samples: &[Sample], torque: bool) -> Option<String> {
    let (_, c) = wmm_tests::compile(path);
    let mission = c.mission.expect("compiles");
    let model = wmm_tests::robot_for(path, &mission.robot);
    let slack = if torque { 1.02 } else { 1.0 + 1e-9 };
    samples.iter().find_map(|s| {
        (0..model.n_arm()).find_map(|k| {
            let l = model.arm_limits(k);
            let name = &model.arm_joint(k).name;
            if s.q[k] > l.upper || s.q[k] < l.lower {
                Some(format!("`{name}` at {} at t = {} s", s.q[k], s.t))
            } else if s.u[k].abs() > slack * l.velocity {
                Some(format!("`{name}` moving at {} at t = {} s", s.u[k], s.t))
            } else {
                None
            }
        })
    })
}

#[test]
fn every_shipped_mission_is_collision_free_and_within_its_limits_on_every_tick() {
    for path in shipped_missions() {
        let mut rec = Recorder::default();
        let (mission, s) = run_sim(&path, &mut rec, |c| c);
        let torque = mission.control == wmm_lang::ir::Control::Torque;
        assert!(
            collision_of(&rec.events).is_none(),
            "{}: {:?}",
            path.display(),
            collision_of(&rec.events)
        );
        let (depth, what) = deepest(&path, &rec.samples);
        assert_eq!(depth, 0.0, "{}: {what}", path.display());
        assert_ne!(s.outcome, RunOutcome::Fault, "{}", path.display());
        assert_eq!(
            beyond_limits(&path, &rec.samples, torque),
            None,
            "{} on the simulator",
            path.display()
        );
        if !torque {
            let mut rec = Recorder::default();
            let (_, s) = run(&path, &mut rec);
            assert_ne!(s.outcome, RunOutcome::Fault, "{} ideal", path.display());
            assert_eq!(deepest(&path, &rec.samples).0, 0.0, "{}", path.display());
            assert_eq!(
                beyond_limits(&path, &rec.samples, false),
                None,
                "{} on the ideal robot",
                path.display()
            );
        }
    }
}

/// A mission from the paper's text: the 2R unicycle to the board among the crate and the cart,
/// with impact reduction near the board — `avoid` if `with_avoid` — in `scene` (board.ron, or
/// a copy of it).
fn board_mission(dir: &Path, with_avoid: bool, scene: &Path) -> PathBuf {
    let avoid = if with_avoid {
        "constraint avoid = obstacle_distance(platform) {
            activate when distance < 0.3 m
            release when distance > 0.45 m
        }"
    } else {
        ""
    };
    let src = format!(
        "mission \"board\" {{
    robot \"{robot}\"
    scene \"{scene}\"
    period 10 ms
    {avoid}
    constraint soft = impact_reduction(normal(board)) {{
        activate when surface_distance < 0.4 m
        release when surface_distance > 0.7 m
    }}
    task approach {{
        move to (2.301 m, 1.0 m) trapezoid(vmax 0.15 m/s, amax 0.1 m/s2)
        on contact -> press
        on elapsed > 40 s -> abort
    }}
    task press {{
        push 10 N along normal(board)
        hold
        on force > 9.5 N and force < 10.5 N for 0.5 s -> finish
        on elapsed > 10 s -> abort
    }}
    final finish
    final abort failure
}}
",
        robot = root().join("examples/robots/unicycle_2r.ron").display(),
        scene = scene.display(),
    );
    let stem = scene
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("scene");
    let path = dir.join(format!("board-{with_avoid}-{stem}.wmm"));
    std::fs::write(&path, src).expect("written");
    path
}

/// A run of `path` on the simulator or the ideal robot, with what it recorded.
fn run_recorded(path: &Path, sim: bool) -> (wmm_runtime::trace::RunSummary, Recorder) {
    let mut rec = Recorder::default();
    let (_, s) = if sim {
        run_sim(path, &mut rec, |c| c)
    } else {
        run(path, &mut rec)
    };
    (s, rec)
}

/// The safety events of a run: (active, what bounded, scale).
fn safety_of(events: &[wmm_runtime::trace::Event]) -> Vec<(bool, String, f64)> {
    events
        .iter()
        .filter_map(|e| match &e.kind {
            EventKind::Safety {
                active,
                bound,
                scale,
                ..
            } => Some((*active, bound.clone(), *scale)),
            _ => None,
        })
        .collect()
}

/// An outcome that is never a success with a penetration: success or a stop short of the
/// obstacle (timed out, or a failure state) with no penetration on any tick, or a collision
/// fault, or the simulator's tip-over fault (a platform swerving round a crate can tip) with no
/// penetration before it.
fn never_success_with_a_penetration(
    path: &Path,
    s: &wmm_runtime::trace::RunSummary,
    rec: &Recorder,
) {
    let depth = deepest(path, &rec.samples);
    let tipped = rec.events.iter().any(|e| {
        matches!(&e.kind, EventKind::Fault { reason, .. } if reason.starts_with("tip-over at t = "))
    });
    match s.outcome {
        RunOutcome::Fault if !tipped => assert!(
            collision_of(&rec.events).is_some(),
            "{}: {:?}",
            s.final_state,
            s.events.iter().rev().take(3).collect::<Vec<_>>()
        ),
        _ => assert_eq!(
            depth.0, 0.0,
            "{:?} in {}: {}",
            s.outcome, s.final_state, depth.1
        ),
    }
}

#[test]
fn a_contact_mission_without_avoidance_is_held_off_the_crate_by_the_safety_layer() {
    let dir = scratch();
    // Without `avoid` the straight way to the board goes through the crate: the safety layer,
    // which knows the crate once detected, holds the platform at its clearance — on the
    // simulator and on the ideal robot no tick penetrates, and the timeline names the crate.
    let board = root().join("examples/scenes/board.ron");
    let path = board_mission(&dir, false, &board);
    for sim in [true, false] {
        let (s, rec) = run_recorded(&path, sim);
        never_success_with_a_penetration(&path, &s, &rec);
        assert_ne!(s.outcome, RunOutcome::Fault, "sim {sim}: held off, not hit");
        let safety = safety_of(&rec.events);
        assert!(
            safety
                .iter()
                .any(|(on, what, _)| *on && what == "the platform's clearance from `crate`"),
            "sim {sim}: {safety:?}"
        );
    }
    // With `avoid` (the obstacles preempted by impact reduction near the board): success, and
    // no penetration on any tick.
    let path = board_mission(&dir, true, &board);
    let mut rec = Recorder::default();
    let (_, s) = run_sim(&path, &mut rec, |c| c);
    assert_eq!(s.outcome, RunOutcome::Success, "{}", s.final_state);
    assert_eq!(deepest(&path, &rec.samples).0, 0.0);
}

#[test]
fn a_crate_the_controller_never_detects_is_a_collision_fault() {
    let dir = scratch();
    // The crate detected only after the run: neither the potentials nor the safety layer know
    // of it, and driving into it is a collision fault with the bodies, on the simulator and on
    // the ideal robot alike, the robot stopped at once.
    let scene = std::fs::read_to_string(root().join("examples/scenes/board.ron"))
        .expect("scene")
        .replace("detect: InRange(1.0)", "detect: After(1000.0)");
    let hidden = dir.join("hidden_crate.ron");
    std::fs::write(&hidden, scene).expect("written");
    let path = board_mission(&dir, false, &hidden);
    let mut rec = Recorder::default();
    let (_, s) = run_sim(&path, &mut rec, |c| c);
    assert_eq!(s.outcome, RunOutcome::Fault, "{}", s.final_state);
    let (a, b, depth) = collision_of(&rec.events).expect("a collision event");
    assert_eq!(
        (a.as_str(), b.as_str()),
        ("the platform", "obstacle `crate`")
    );
    assert!(depth > 0.0 && depth < 0.01, "stopped at once: {depth} m");
    let (fault, stopped) = wmm_tests::fault_of(&rec.events).expect("a fault");
    assert!(fault.starts_with("collision: the platform with obstacle `crate`"));
    assert!(stopped);
    let mut rec = Recorder::default();
    let (_, s) = run(&path, &mut rec);
    assert_eq!(
        s.outcome,
        RunOutcome::Fault,
        "ideal robot: {}",
        s.final_state
    );
    assert!(collision_of(&rec.events).is_some());
}

#[test]
fn a_tricycle_among_crates_does_not_end_in_success_with_a_penetration() {
    // A tricycle's footprint through a crate on its straight way, with and without avoidance,
    // on both backends: never success with a penetration; without avoidance the safety layer
    // holds it at the crate.
    let dir = scratch();
    for avoid in [false, true] {
        let constraint = if avoid {
            "constraint avoid = obstacle_distance(platform) {
                activate when distance < 0.25 m
                release when distance > 0.4 m
            }"
        } else {
            ""
        };
        let src = format!(
            "mission \"crates\" {{ robot \"{}\" scene \"{}\" period 10 ms {constraint}
               task go {{ move to (2.3 m, -0.2 m) trapezoid(vmax 0.2 m/s, amax 0.2 m/s2)
                 on done -> finish on elapsed > 40 s -> abort }}
               final finish final abort failure }}",
            root().join("examples/robots/tricycle_2_1_2r.ron").display(),
            root().join("examples/scenes/crates.ron").display(),
        );
        let path = dir.join(format!("crates-{avoid}.wmm"));
        std::fs::write(&path, src).expect("written");
        for sim in [true, false] {
            let (s, rec) = run_recorded(&path, sim);
            never_success_with_a_penetration(&path, &s, &rec);
            if !avoid {
                assert_ne!(s.outcome, RunOutcome::Success, "the crate is on the way");
                assert!(
                    safety_of(&rec.events)
                        .iter()
                        .any(|(_, what, _)| what.ends_with("clearance from `crate`")),
                    "sim {sim}"
                );
            }
        }
    }
}

#[test]
fn the_checker_finds_each_kind_of_contact() {
    let scene_src = "Scene(
        surfaces: [Surface(name: \"wall\", point: (1.0, 0.0, 0.5), normal: (-1.0, 0.0, 0.0),
                           width: 2.0, height: 1.0, stiffness: 5000.0, restitution: 0.3)],
        obstacles: [Obstacle(name: \"post\", position: (-1.0, 0.0), radius: 0.1, height: 1.5)],
    )";
    let scene = wmm_runtime::files::scene::load(scene_src).expect("scene");
    let m = load_robot(&root().join("examples/robots/unicycle_castor_6r.ron"));
    let mut checker = Checker::new(&m, Some(&scene));
    let p = m.platform_index();
    let r = m.footprint.radius();
    let mut q = m.home.clone();
    // Clear at home.
    assert!(checker.check(&m, &q).is_none());
    // The footprint 2 cm into the post.
    q[p] = -1.0 + 0.1 + r - 0.02;
    let c = checker.check(&m, &q).expect("into the post");
    assert_eq!(
        (c.a.as_str(), c.b.as_str()),
        ("the platform", "obstacle `post`")
    );
    assert!((c.depth - 0.02).abs() < 1e-9, "{}", c.depth);
    // The footprint 3 cm into the wall, the arm turned away from it.
    q[p] = 1.0 - r + 0.03;
    q[m.heading_index()] = std::f64::consts::PI;
    let c = checker.check(&m, &q).expect("into the wall");
    assert!(
        c.b == "board `wall`" && (c.depth - 0.03).abs() < 1e-9,
        "{c}"
    );
    // The arm stretched through a board above the platform (its lowest edge over the
    // platform's top, so the footprint passes under it): a link, not the tool's, at it.
    let high = wmm_runtime::files::scene::load(
        &scene_src.replace("point: (1.0, 0.0, 0.5)", "point: (1.0, 0.0, 1.0)"),
    )
    .expect("scene");
    let mut over = Checker::new(&m, Some(&high));
    let mut q = m.home.clone();
    q[p] = 0.7;
    let c = over.check(&m, &q).expect("through the board");
    assert!(c.a.starts_with("arm link") && c.b == "board `wall`", "{c}");
    // The arm folded down into the platform.
    let mut q = m.home.clone();
    q[1] = 1.4;
    q[2] = 1.2;
    let c = checker.check(&m, &q).expect("into the platform");
    assert_eq!(c.b, "the platform", "{c}");
}

#[test]
fn self_collision_needs_links_with_a_radius_and_finds_folded_ones() {
    let src = std::fs::read_to_string(root().join("examples/robots/unicycle_castor_6r.ron"))
        .expect("robot")
        .replace(
            "sensors: Sensors(",
            "collision: Collision(link_radius: 0.02),\n    sensors: Sensors(",
        );
    let m = wmm_runtime::files::robot::load(&src).expect("loads");
    assert_eq!(m.collision.link_radius, 0.02);
    let mut checker = Checker::new(&m, None);
    let home = checker.check(&m, &m.home);
    assert!(home.is_none(), "home is clear: {home:?}");
    // Folding the elbow and the wrist over a grid: some configurations bring two links that
    // are not neighbours within their radii; each one reported is two arm links, and the
    // same configurations with point-thin links (radius 0) are clear.
    let thin =
        wmm_runtime::files::robot::load(&src.replace("link_radius: 0.02", "link_radius: 0.0"))
            .expect("loads");
    let mut thin_checker = Checker::new(&thin, None);
    let mut found = 0;
    for i in 0..=20 {
        for k in 0..=20 {
            let mut q = m.home.clone();
            q[2] = -2.6 + 5.2 * f64::from(i) / 20.0;
            q[4] = -2.0 + 4.0 * f64::from(k) / 20.0;
            if let Some(c) = checker.check(&m, &q)
                && c.a.starts_with("arm link")
                && (c.b.starts_with("arm link") || c.b == "the tool's link")
            {
                found += 1;
                assert!(c.depth <= 0.04 + 1e-12, "{c}");
                assert!(
                    thin_checker
                        .check(&thin, &q)
                        .is_none_or(|t| !t.b.starts_with("arm link") && t.b != "the tool's link")
                );
            }
        }
    }
    assert!(found > 0, "no self-collision over the grid");
    // A bad radius is a located diagnostic.
    let bad = src.replace("link_radius: 0.02", "link_radius: -1.0");
    let d = wmm_runtime::files::robot::load(&bad).expect_err("negative");
    assert!(format!("{d:?}").contains("collision radius"));
}

#[test]
fn a_boards_part_below_the_platforms_top_is_what_the_footprint_meets() {
    let board = |point: (f64, f64, f64), normal: (f64, f64, f64), w: f64, h: f64| {
        let src = format!(
            "Scene(surfaces: [Surface(name: \"b\", point: {point:?}, normal: {normal:?},
               width: {w}, height: {h}, stiffness: 5000.0, restitution: 0.3)])"
        );
        wmm_runtime::files::scene::load(&src)
            .expect("scene")
            .surfaces[0]
            .clone()
    };
    // A wall facing −x at x = 2: its segment on the ground, 1 m from (1, 0).
    let wall = board((2.0, 0.0, 0.5), (-1.0, 0.0, 0.0), 2.0, 1.0);
    let (d, dir) = wall.ground_clearance([1.0, 0.0], 0.45).expect("low enough");
    assert!(
        (d - 1.0).abs() < 1e-12 && (dir[0] + 1.0).abs() < 1e-12,
        "{d} {dir:?}"
    );
    // Past its end (y = 1): the distance to the end point.
    let (d, _) = wall.ground_clearance([1.0, 2.0], 0.45).expect("low enough");
    assert!((d - 2f64.sqrt()).abs() < 1e-12);
    // Hung higher than the platform's top: nothing to meet.
    let high = board((2.0, 0.0, 1.5), (-1.0, 0.0, 0.0), 2.0, 1.0);
    assert!(high.ground_clearance([1.0, 0.0], 0.45).is_none());
    // Slanted 45° back, its lower edge at x = 2 − 0.5 cos 45°, z = 1 − 0.5 sin 45° = 0.646:
    // above a 0.45 m top nothing, below a 0.8 m top the strip from the edge to z = 0.8.
    let c45 = std::f64::consts::FRAC_1_SQRT_2;
    let slanted = board((2.0, 0.0, 1.0), (-c45, 0.0, c45), 2.0, 1.0);
    assert!(slanted.ground_clearance([1.0, 0.0], 0.45).is_none());
    let (d, _) = slanted
        .ground_clearance([1.0, 0.0], 0.8)
        .expect("below 0.8 m");
    assert!((d - (1.0 - 0.5 * c45)).abs() < 1e-12, "{d}");
    // A low table (0.3 m) over the centre: inside its rectangle, a negative clearance (the
    // distance to its nearest edge, 0.3 m across its 0.6 m depth).
    let table = board((1.0, 0.0, 0.3), (0.0, 0.0, 1.0), 1.0, 0.6);
    let (d, _) = table.ground_clearance([1.1, 0.0], 0.45).expect("low");
    assert!((d + 0.3).abs() < 1e-12, "{d}");
}

/// The torso robot with `<collision>` shapes added to its URDF (as published robots carry):
/// `shape(link)` gives the `<geometry>` child for a link, or nothing.
fn torso_with_shapes(dir: &Path, name: &str, shape: impl Fn(&str) -> Option<String>) -> PathBuf {
    let robots = root().join("examples/robots");
    let mut urdf = std::fs::read_to_string(robots.join("torso_7dof.urdf")).expect("URDF");
    for link in [
        "torso",
        "arm_link1",
        "arm_link2",
        "arm_link3",
        "arm_link4",
        "arm_link5",
        "arm_link6",
        "arm_link7",
    ] {
        if let Some(g) = shape(link) {
            let open = format!("<link name=\"{link}\">");
            urdf = urdf.replacen(
                &open,
                &format!("{open}\n    <collision><geometry>{g}</geometry></collision>"),
                1,
            );
        }
    }
    std::fs::write(dir.join(format!("{name}.urdf")), urdf).expect("written");
    let robot = std::fs::read_to_string(robots.join("torso_7dof.ron"))
        .expect("robot")
        .replace("\"torso_7dof.urdf\"", &format!("\"{name}.urdf\""));
    let path = dir.join(format!("{name}.ron"));
    std::fs::write(&path, robot).expect("written");
    path
}

#[test]
fn a_urdfs_collision_shapes_are_the_links_radii_and_pairs_touching_at_home_are_left_out() {
    let dir = scratch();
    // Cylinders on the arm's links, a box on the fourth, a mesh (no radius) on the seventh.
    let path = torso_with_shapes(&dir, "shaped", |link| match link {
        "arm_link4" => Some("<box size=\"0.3 0.08 0.12\"/>".into()),
        "arm_link7" => Some("<mesh filename=\"package://x/wrist.stl\"/>".into()),
        l if l.starts_with("arm_link") => Some("<cylinder radius=\"0.05\" length=\"0.1\"/>".into()),
        _ => None,
    });
    let m = load_robot(&path);
    let r: Vec<f64> = (0..=m.n_chain()).map(|k| m.collision.radius(k)).collect();
    // Segment 0 is the platform's; the torso's lift (no shape) and the wrist's mesh take
    // link_radius (0 here); the box gives half its middle side.
    let joint_of = |name: &str| {
        m.arm
            .joints
            .iter()
            .position(|j| j.name == name)
            .expect("a chain joint")
    };
    assert_eq!(r[0], 0.0);
    assert_eq!(r[joint_of("arm_joint1") + 1], 0.05);
    assert_eq!(r[joint_of("arm_joint3") + 1], 0.05);
    assert_eq!(r[joint_of("arm_joint4") + 1], 0.06);
    assert_eq!(r[joint_of("arm_joint7") + 1], 0.0);
    assert_eq!(m.collision.max_radius(), 0.06, "{r:?}");
    // Fat shapes touch at home: left out (and listed), so the robot starts clear, and the
    // shipped reach runs on it without a collision.
    let fat = torso_with_shapes(&dir, "fat", |link| {
        link.starts_with("arm_link")
            .then(|| "<cylinder radius=\"0.12\" length=\"0.1\"/>".into())
    });
    let m = load_robot(&fat);
    let mut checker = Checker::new(&m, None);
    assert!(!checker.touching_at_home().is_empty());
    assert!(checker.check(&m, &m.home).is_none());
    let mission = std::fs::read_to_string(root().join("missions/torso_reach.wmm"))
        .expect("mission")
        .replace(
            "\"../examples/robots/torso_7dof.ron\"",
            &format!("\"{}\"", fat.display()),
        );
    let mpath = dir.join("fat_reach.wmm");
    std::fs::write(&mpath, mission).expect("written");
    let mut rec = Recorder::default();
    let (_, s) = run_sim(&mpath, &mut rec, |c| c);
    assert!(
        collision_of(&rec.events).is_none(),
        "{:?}",
        collision_of(&rec.events)
    );
    assert_eq!(s.outcome, RunOutcome::Success, "{}", s.final_state);
    // A shape that is not a length is located in the URDF.
    let bad = torso_with_shapes(&dir, "bad", |link| {
        (link == "arm_link2").then(|| "<sphere radius=\"-0.1\"/>".into())
    });
    let src = std::fs::read_to_string(&bad).expect("robot");
    let mut read = |rel: &str| std::fs::read_to_string(dir.join(rel)).map_err(|e| e.to_string());
    let err = wmm_runtime::files::robot::load_with(&src, &mut read).expect_err("bad shape");
    let text = format!("{:?}", err.diagnostics());
    assert!(text.contains("collision shape of size -0.1"), "{text}");
}
