//! The safety layer (runtime/src/control/safety.rs, docs/safety.md) and `always` constraints:
//! missions that command joints past their limits keep every joint within them on every tick,
//! on every example robot, both backends, two periods and two seeds, under kinematic and torque
//! control; an `always` constraint keeps its clearance while another constraint acts.

use std::path::{Path, PathBuf};

use wmm_runtime::{
    Wmm,
    trace::{EventKind, RunOutcome, RunSummary, Sample},
};
use wmm_tests::{Recorder, example_robot_paths, load_robot, root, run, run_sim};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("wmm-safety-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    dir
}

/// The first tick at which an arm coordinate is outside its position limits, described.
fn outside_limits(model: &Wmm, samples: &[Sample]) -> Option<String> {
    samples.iter().find_map(|s| {
        (0..model.n_arm()).find_map(|k| {
            let l = model.arm_limits(k);
            (s.q[k] > l.upper || s.q[k] < l.lower).then(|| {
                format!(
                    "`{}` at {} outside [{}, {}] at t = {} s",
                    model.arm_joint(k).name,
                    s.q[k],
                    l.lower,
                    l.upper,
                    s.t
                )
            })
        })
    })
}

/// Whether the safety layer held a joint at one of its limits during the run.
fn held_a_joint(s: &RunSummary) -> bool {
    s.events.iter().any(|e| {
        matches!(&e.kind, EventKind::Safety { bound, .. }
            if bound.ends_with("upper limit") || bound.ends_with("lower limit"))
    })
}

/// A reach to a point over the arm's own base: the arm must fold back on itself, past its
/// elbow's limits on the robots that have one in the way. Planar for arms of two coordinates,
/// the 3D position for the others.
fn fold_mission(dir: &Path, robot: &Path, period_ms: u32, control: &str) -> PathBuf {
    let model = load_robot(robot);
    let mut frames = vec![nalgebra::Isometry3::identity(); model.n_frames()];
    model.frames(&model.home, &mut frames);
    let base = frames[1].translation.vector;
    let (op, target) = if model.n_arm() <= 2 {
        ("planar", format!("({} m, {} m)", base.x + 0.02, base.y))
    } else {
        (
            "position",
            format!("({} m, {} m, {} m)", base.x + 0.02, base.y, base.z + 0.1),
        )
    };
    let stem = robot
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("robot");
    let src = format!(
        "mission \"fold\" {{
    robot \"{}\"
    period {period_ms} ms
    control {control}
    operational {op}
    task fold {{
        move to {target} trapezoid(vmax 0.3 m/s, amax 0.5 m/s2)
        on done -> finish
        on elapsed > 8 s -> stop
    }}
    final finish
    final stop failure
}}
",
        robot.display()
    );
    let path = dir.join(format!("{stem}-{period_ms}-{control}.wmm"));
    std::fs::write(&path, src).expect("written");
    path
}

#[test]
fn a_mission_commanding_past_a_joint_limit_keeps_every_joint_within_it_on_every_tick() {
    let dir = scratch("fold");
    let mut held = Vec::new();
    for robot in example_robot_paths() {
        let model = load_robot(&robot);
        for (period, seed) in [(10, 1), (4, 7)] {
            let path = fold_mission(&dir, &robot, period, "kinematic");
            let mut ideal = Recorder::default();
            let (_, si) = run(&path, &mut ideal);
            let mut sim = Recorder::default();
            let (_, ss) = run_sim(&path, &mut sim, |mut c| {
                c.seed = seed;
                c
            });
            for (backend, s, rec) in [("ideal", &si, &ideal), ("sim", &ss, &sim)] {
                let name = format!("{} {period} ms {backend}", robot.display());
                // Held at the limit (the target out of reach within it), or there: never past
                // it, never a fault (a joint beyond its limit would be one).
                assert_ne!(
                    s.outcome,
                    RunOutcome::Fault,
                    "{name}: {:?}",
                    wmm_tests::safety_lines(s)
                );
                assert_eq!(outside_limits(&model, &rec.samples), None, "{name}");
                if held_a_joint(s) {
                    held.push(name);
                }
            }
        }
    }
    // The lift's telescope and the torso's arm are driven into their limits on every backend
    // and period (the others fold with their platforms' help, within them): the layer held
    // them.
    for robot in ["telescope_lift", "torso_7dof"] {
        assert_eq!(
            held.iter().filter(|h| h.contains(robot)).count(),
            4,
            "{robot}: {held:?}"
        );
    }
}

#[test]
fn under_torque_control_the_joints_stay_within_their_position_and_velocity_limits() {
    // The fold under `control torque` on the robots it runs on (fully actuated, unsteered):
    // the accelerations are bounded so that the next period's velocities stay within the
    // bounds — positions within the limits on every tick, measured velocities within 2 % of
    // theirs (the one-period prediction on the simulator's model).
    let dir = scratch("fold-torque");
    let mut ran = 0;
    for name in ["unicycle_2r", "unicycle_castor_6r"] {
        let robot = root().join(format!("examples/robots/{name}.ron"));
        let model = load_robot(&robot);
        for (period, seed) in [(10, 1), (4, 7)] {
            let path = fold_mission(&dir, &robot, period, "torque");
            let mut rec = Recorder::default();
            let (_, s) = run_sim(&path, &mut rec, |mut c| {
                c.seed = seed;
                c
            });
            let label = format!("{name} {period} ms");
            assert_ne!(
                s.outcome,
                RunOutcome::Fault,
                "{label}: {:?}",
                wmm_tests::safety_lines(&s)
            );
            assert_eq!(outside_limits(&model, &rec.samples), None, "{label}");
            for x in &rec.samples {
                for k in 0..model.n_arm() {
                    let v = model.arm_limits(k).velocity;
                    assert!(
                        x.u[k].abs() <= 1.02 * v,
                        "{label}: {} at {} rad/s (limit {v}) at {} s",
                        model.input_name(k),
                        x.u[k],
                        x.t
                    );
                }
            }
            ran += 1;
        }
    }
    assert_eq!(ran, 4);
}

/// The shipped contact transition with `avoid` marked `always` (or not).
fn contact_mission(dir: &Path, always: bool) -> PathBuf {
    let src = std::fs::read_to_string(root().join("missions/contact_transition.wmm"))
        .expect("mission")
        .replace(
            "\"../examples/robots/unicycle_2r.ron\"",
            &format!(
                "\"{}\"",
                root().join("examples/robots/unicycle_2r.ron").display()
            ),
        )
        .replace(
            "\"../examples/scenes/board.ron\"",
            &format!("\"{}\"", root().join("examples/scenes/board.ron").display()),
        );
    let src = if always {
        src.replace(
            "constraint avoid = obstacle_distance(platform) {",
            "constraint avoid = obstacle_distance(platform) always {",
        )
    } else {
        src
    };
    let path = dir.join(format!("contact-{always}.wmm"));
    std::fs::write(&path, src).expect("written");
    path
}

#[test]
fn an_always_constraint_keeps_its_clearance_while_impact_reduction_acts() {
    // The paper's contact transition: near the board impact reduction preempts obstacle
    // avoidance (the cart is then within avoid's activation), and the platform closes on the
    // cart. Marked `always`, avoidance acts all the while, impact reduction in its null space:
    // the platform's least distance to the obstacles while impact reduction is active is larger,
    // and the mission still ends in contact.
    let dir = scratch("always");
    for seed in [1, 4] {
        let mut least = Vec::new();
        for always in [false, true] {
            let path = contact_mission(&dir, always);
            let mut rec = Recorder::default();
            let (mission, s) = run_sim(&path, &mut rec, |mut c| {
                c.seed = seed;
                c
            });
            assert_eq!(
                s.outcome,
                RunOutcome::Success,
                "seed {seed}, always {always}: {}",
                s.final_state
            );
            let avoid = mission
                .constraints
                .iter()
                .position(|c| c.name == "avoid")
                .expect("avoid");
            // Over the approach's ticks where `soft` is the arbitration's constraint.
            let d = rec
                .samples
                .iter()
                .filter(|x| x.state == "approach" && x.constraint == "soft")
                .map(|x| x.indicators[avoid])
                .fold(f64::INFINITY, f64::min);
            assert!(
                d.is_finite(),
                "seed {seed}, always {always}: soft never acted"
            );
            least.push(d);
            if always {
                // Reported apart from the arbitration's switches.
                assert!(
                    s.events.iter().any(|e| matches!(&e.kind,
                        EventKind::Constraint { always: true, to: Some(c), .. } if c == "avoid")),
                    "no `always avoid on` event"
                );
            }
        }
        // Measured: 0.149 m without, 0.199 m with (seed 1).
        assert!(
            least[1] > least[0] + 0.03,
            "seed {seed}: least distance while impact reduction acts: {} m without `always`, {} m with",
            least[0],
            least[1]
        );
    }
}

#[test]
fn a_robot_that_starts_beyond_a_joint_limit_is_a_fault_before_any_command() {
    // The simulator put 0.1 rad past the elbow's upper limit (as a remote robot may report
    // itself): the run ends at once as a fault naming the joint, no command sent.
    let robot = root().join("examples/robots/unicycle_2r.ron");
    let model = load_robot(&robot);
    let c = wmm_lang::compile(&format!(
        "mission \"m\" {{ robot \"{}\" period 10 ms
           task a {{ move to (1 m, 0.5 m) trapezoid(vmax 0.2 m/s, amax 0.2 m/s2)
                    on done -> z on elapsed > 5 s -> z }}
           final z }}",
        robot.display()
    ));
    let mission = c.mission.expect("compiles");
    let mut sim = wmm_runtime::backend::sim::Sim::new(
        &model,
        None,
        wmm_runtime::backend::sim::SimConfig::for_mission(&model, &mission),
    );
    let mut q = model.home.clone();
    q[1] = model.arm_limits(1).upper + 0.1;
    sim.set_state(&q, &vec![0.0; model.ndof()]);
    let mut rec = Recorder::default();
    let s = wmm_runtime::run_in(
        &mission,
        &model,
        &wmm_runtime::World::default(),
        &mut sim,
        &mut rec,
        &wmm_runtime::RunConfig::default(),
    )
    .expect("runs");
    assert_eq!(s.outcome, RunOutcome::Fault);
    assert_eq!(s.ticks, 0);
    let (fault, stopped) = wmm_tests::fault_of(&rec.events).expect("a fault");
    assert!(
        fault.starts_with("joint `elbow` is beyond its upper limit"),
        "{fault}"
    );
    assert!(stopped);
    assert!(rec.samples.iter().all(|x| x.u.iter().all(|&u| u == 0.0)));
}
