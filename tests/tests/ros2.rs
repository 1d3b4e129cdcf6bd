//! The ROS 2 backend on loopback (Zenoh over TCP): the simulator served as a ROS 2 robot
//! (`wmm sim serve --ros2`) gives the built-in run's timeline, and a robot that misbehaves on
//! ROS 2 ends the run in its fault state with the robot told to stop.

use std::time::Duration;

use wmm_runtime::{
    backend::{
        ros2::{self, Mapping, Pace, ServeRos2, graph, msg},
        sim::{Sim, SimConfig},
    },
    trace::{NoTrace, RunOutcome, timeline::RunSummary},
};
use wmm_tests::{load, rel, root, run_on};
use zenoh::Wait;

/// A free port on loopback.
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

/// The mission at `path` on the simulator served over ROS 2, and on the built-in one.
fn over_ros2(path: &str) -> (RunSummary, RunSummary) {
    over_ros2_mapped(path, &Mapping::default())
}

/// [`over_ros2`] with a mapping on both sides.
fn over_ros2_mapped(path: &str, mapping: &Mapping) -> (RunSummary, RunSummary) {
    let path = root().join(path);
    let l = load(&path, &[]);
    let url = format!("ros2://tcp/127.0.0.1:{}?namespace=/robot", free_port());
    let endpoint = graph::parse_url(&url).expect("a URL");
    let config = SimConfig::for_mission(&l.model, &l.mission);
    let serve = ServeRos2 {
        period_s: l.mission.period_s,
        signals: wmm_runtime::run::support::signal_names(&l.mission),
        idle_end: Duration::from_millis(500),
        wait: Duration::from_secs(20),
        pace: Pace::Commands,
    };
    let remote = std::thread::scope(|s| {
        let server = s.spawn(|| {
            let mut sim = Sim::new(&l.model, l.scene.as_ref(), config);
            ros2::serve(&mut sim, &l.model, &endpoint, mapping, &serve)
        });
        // The server listens first.
        std::thread::sleep(Duration::from_millis(300));
        let client_url = format!("{url}&clock=robot");
        let mut robot = ros2::Ros2::connect(
            &client_url,
            &l.model,
            mapping,
            &serve.signals,
            Duration::from_secs(2),
        )
        .unwrap_or_else(|e| panic!("{}: {}", rel(&path), e.0));
        let summary = run_on(&l, &mut robot, &mut NoTrace);
        drop(robot);
        let report = server.join().expect("the server ends").expect("serves");
        assert!(report.refused.is_empty(), "{:?}", report.refused);
        // A cycle per tick, and the stop at the end.
        assert!(
            (summary.ticks..=summary.ticks + 1).contains(&report.cycles),
            "{} cycles for {} ticks",
            report.cycles,
            summary.ticks
        );
        summary
    });
    let mut sim = Sim::new(&l.model, l.scene.as_ref(), config);
    let local = run_on(&l, &mut sim, &mut NoTrace);
    (remote, local)
}

/// Other topics and joint names, and a stamped twist (Jazzy's diff_drive_controller), on both
/// sides: the same run.
#[test]
fn a_mapping_file_renames_topics_and_joints() {
    let mapping = Mapping::parse(
        "Mapping(joint_states: \"arm/joint_states\", odometry: \"/base/odom\", \
         platform_command: \"base/cmd_vel\", platform_stamped: true, \
         joints: {\"shoulder\": \"shoulder_joint\", \"left\": \"left_wheel_joint\"})",
    )
    .expect("a mapping");
    let (remote, local) = over_ros2_mapped("missions/hello.wmm", &mapping);
    assert_eq!(remote.outcome, RunOutcome::Success);
    assert_eq!(remote.final_state, local.final_state);
    assert_eq!(remote.ticks, local.ticks);
}

#[test]
fn the_simulator_over_ros2_gives_the_built_in_timeline() {
    // Unicycle (η = v, ω), omnidirectional with contact and a force sensor, torque control,
    // a castor platform, a steered one (its steering rates on their own topic).
    for path in [
        "missions/hello.wmm",
        "missions/push_slide.wmm",
        "missions/torque_reach.wmm",
        "missions/experimental_contact.wmm",
        "missions/two_steer.wmm",
    ] {
        let (remote, local) = over_ros2(path);
        assert_eq!(local.outcome, RunOutcome::Success, "{path}");
        assert_eq!(remote.outcome, local.outcome, "{path}");
        let states = |s: &RunSummary| {
            entered(s)
                .into_iter()
                .map(|(state, t)| (state, (t * 1e3).round() as i64))
                .collect::<Vec<_>>()
        };
        // The same transitions, each within a tick: the heading crosses as a quaternion and
        // η as the platform's twist (Σ(β)η, solved back), both exact to rounding — which can
        // move a threshold's crossing by a tick on a sensitive mission (push_slide's end).
        let (r, b) = (states(&remote), states(&local));
        assert_eq!(r.len(), b.len(), "{path}: {r:?} against {b:?}");
        let tick = (local.period_s * 1e3).round() as i64;
        for ((sr, tr), (sb, tb)) in r.iter().zip(&b) {
            assert_eq!(sr, sb, "{path}: {r:?} against {b:?}");
            assert!(
                (tr - tb).abs() <= tick,
                "{path}: `{sr}` at {tr} ms against {tb} ms"
            );
        }
        let gap = end_gap(&remote, &local, 3);
        assert!(gap < 1e-3, "{path}: the tool ends {gap} m apart");
    }
}

type Spoil = fn(&mut msg::JointState, &mut msg::Odometry) -> Option<Vec<u8>>;

/// What the fake robot does wrong at its `at`-th cycle.
#[derive(Clone, Copy)]
enum Misdeed {
    /// Publishes what this makes of a good state.
    Spoil(Spoil),
    /// Ends its Zenoh session (a robot that crashed or whose link broke).
    Leave,
}

/// A robot on ROS 2 that misbehaves at its `at`-th cycle; the run, and the last twist the
/// robot had.
fn faulty(misdeed: Misdeed, at: u64) -> (RunSummary, Option<msg::Twist>) {
    let path = root().join("missions/hello.wmm");
    let l = load(&path, &[]);
    let url = format!("ros2://tcp/127.0.0.1:{}", free_port());
    let endpoint = graph::parse_url(&url).expect("a URL");
    std::thread::scope(|s| {
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let stop_robot = stop.clone();
        let last_twist = std::sync::Arc::new(std::sync::Mutex::new(None::<msg::Twist>));
        let last_twist_robot = last_twist.clone();
        let model = &l.model;
        s.spawn(move || {
            // The robot: listens, answers each twist with its state (stamp + 10 ms), the
            // `at`-th one spoilt.
            let mut c = zenoh::Config::default();
            c.insert_json5("mode", "\"peer\"").expect("config");
            c.insert_json5("listen/endpoints", &format!("[\"{}\"]", endpoint.locator))
                .expect("config");
            c.insert_json5("scouting/multicast/enabled", "false")
                .expect("config");
            let session = zenoh::open(c).wait().expect("session");
            let key =
                |t: &str, ty: &graph::MsgType| graph::topic_key(0, &graph::qualified("", t), ty);
            let js_pub = session
                .declare_publisher(key("joint_states", &graph::JOINT_STATE))
                .wait()
                .expect("pub");
            // Its publisher on the graph, as rmw_zenoh declares it.
            let zid = session.zid().to_string();
            let _token = session
                .liveliness()
                .declare_token(graph::entity_token(
                    0,
                    &zid,
                    (0, 1),
                    graph::Role::Publisher,
                    "",
                    "fake_robot",
                    "/joint_states",
                    &graph::JOINT_STATE,
                ))
                .wait()
                .expect("token");
            let od_pub = session
                .declare_publisher(key("odom", &graph::ODOMETRY))
                .wait()
                .expect("pub");
            let twist = session
                .declare_subscriber(key("cmd_vel", &graph::TWIST))
                .with(flume_like())
                .wait()
                .expect("sub");
            let names = Mapping::default().coordinates(model);
            let publish = |cycle: u64, stamp: f64| {
                let mut js = msg::JointState {
                    header: msg::Header {
                        stamp: msg::Time::from_secs(stamp),
                        frame_id: String::new(),
                    },
                    name: names.iter().map(|(_, n)| n.clone()).collect(),
                    position: names.iter().map(|&(k, _)| model.home[k]).collect(),
                    velocity: vec![0.0; names.len()],
                    effort: vec![],
                };
                let mut od = msg::Odometry::default();
                od.header.stamp = msg::Time::from_secs(stamp);
                let p = model.platform_index();
                od.pose.pose.position.x = model.home[p];
                od.pose.pose.position.y = model.home[p + 1];
                let spoilt = match misdeed {
                    Misdeed::Spoil(bad) if cycle == at => bad(&mut js, &mut od),
                    _ => None,
                };
                match spoilt {
                    Some(bytes) => js_pub.put(bytes).wait().expect("put"),
                    None => js_pub.put(msg::encode(&js)).wait().expect("put"),
                }
                od_pub.put(msg::encode(&od)).wait().expect("put");
            };
            ready_tx.send(()).expect("ready");
            let mut cycle = 0;
            let mut stamp = 0.0;
            while !stop_robot.load(std::sync::atomic::Ordering::Acquire) {
                if matches!(misdeed, Misdeed::Leave) && cycle == at {
                    drop(twist);
                    session.close().wait().expect("closes");
                    return;
                }
                publish(cycle, stamp);
                if let Ok(Some(sample)) = twist.recv_timeout(Duration::from_millis(50)) {
                    let t: msg::Twist = msg::decode(&sample.payload().to_bytes()).expect("a Twist");
                    *last_twist_robot.lock().expect("lock") = Some(t);
                    cycle += 1;
                    stamp += 0.01;
                }
            }
        });
        // The robot's thread stops however this one ends (a panic here would otherwise
        // wait for it for ever).
        struct Stop(std::sync::Arc<std::sync::atomic::AtomicBool>);
        impl Drop for Stop {
            fn drop(&mut self) {
                self.0.store(true, std::sync::atomic::Ordering::Release);
            }
        }
        let _stop = Stop(stop);
        ready_rx.recv().expect("the robot is up");
        std::thread::sleep(Duration::from_millis(200));
        // This robot has no force sensor on ROS 2.
        let mapping = Mapping {
            wrench: None,
            ..Mapping::default()
        };
        let mut robot = ros2::Ros2::connect(
            &format!("{url}?clock=robot"),
            model,
            &mapping,
            &[],
            Duration::from_millis(300),
        )
        .unwrap_or_else(|e| panic!("connects: {}", e.0));
        let summary = run_on(&l, &mut robot, &mut NoTrace);
        std::thread::sleep(Duration::from_millis(150));
        let last = *last_twist.lock().expect("lock");
        (summary, last)
    })
}

/// How far apart two runs' tools end: the largest difference of their first `k` operational
/// coordinates.
fn end_gap(a: &RunSummary, b: &RunSummary, k: usize) -> f64 {
    a.final_xi
        .iter()
        .zip(&b.final_xi)
        .take(k)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

/// The states a run entered, with when (mission time, s).
fn entered(s: &RunSummary) -> Vec<(String, f64)> {
    s.events
        .iter()
        .filter_map(|e| match &e.kind {
            wmm_runtime::trace::EventKind::Entered { state, .. } => Some((state.clone(), e.t)),
            _ => None,
        })
        .collect()
}

/// The reason of a run's fault event.
fn fault_reason(s: &RunSummary) -> String {
    s.events
        .iter()
        .find_map(|e| match &e.kind {
            wmm_runtime::trace::EventKind::Fault { reason, .. } => Some(reason.clone()),
            _ => None,
        })
        .unwrap_or_else(|| format!("no fault event; ended in `{}`", s.final_state))
}

/// A bounded FIFO of samples for the fake robot's subscription.
fn flume_like() -> zenoh::handlers::FifoChannel {
    zenoh::handlers::FifoChannel::new(64)
}

#[test]
fn every_fault_over_ros2_ends_the_run_in_its_fault_state() {
    let cases: [(&str, Spoil, &str); 5] = [
        (
            "non-finite",
            |js, _| {
                js.position[0] = f64::NAN;
                None
            },
            "is not finite",
        ),
        (
            "out of range",
            |js, _| {
                js.position[0] += 10.0;
                None
            },
            "out of range: shoulder",
        ),
        (
            "missing joint",
            |js, _| {
                js.name[0] = "elbow".into();
                None
            },
            "no joint `shoulder` in the JointState (it names `elbow`",
        ),
        (
            "not a JointState",
            |_, _| Some(vec![0, 1, 0, 0, 7]),
            "a JointState that does not decode",
        ),
        // The robot's clock stops: the next state never comes (late).
        (
            "stale",
            |js, _| {
                js.header.stamp = msg::Time::from_secs(0.0);
                None
            },
            "late cycle: no new state",
        ),
    ];
    for (what, spoil, why) in cases {
        let (summary, last) = faulty(Misdeed::Spoil(spoil), 5);
        assert_eq!(
            summary.outcome,
            RunOutcome::Fault,
            "{what}: {}",
            summary.final_state
        );
        let reason = fault_reason(&summary);
        assert!(reason.contains(why), "{what}: {reason}");
        assert!(
            summary.ticks <= 6,
            "{what}: stopped at tick {}",
            summary.ticks
        );
        // The last command the robot got: a zero twist (the stop).
        assert_eq!(
            last,
            Some(msg::Twist::default()),
            "{what}: not told to stop"
        );
    }
}

#[test]
fn a_robot_that_leaves_the_graph_ends_the_run_at_once() {
    // Its publisher's liveliness token goes with its session: a fault at that cycle, not
    // after the late-cycle timeout (300 ms here, 30 ticks).
    let (summary, _) = faulty(Misdeed::Leave, 5);
    assert_eq!(
        summary.outcome,
        RunOutcome::Fault,
        "{}",
        summary.final_state
    );
    let reason = fault_reason(&summary);
    assert!(
        reason.contains("publisher left the ROS 2 graph"),
        "{reason}"
    );
    assert!(summary.ticks <= 6, "stopped at tick {}", summary.ticks);
}

#[test]
fn a_real_time_robot_runs_the_mission_on_the_walls_clock() {
    // The simulator as a real robot: a period of wall time after another on the newest
    // command, whatever the client does; the client paces its cycles by the wall's clock
    // (`clock=wall`, the default). The same mission to the same end, the tool within the
    // mission's tolerance of the built-in run's end; the link's jitter moves the events.
    let path = root().join("missions/hello.wmm");
    let l = load(&path, &[]);
    let url = format!("ros2://tcp/127.0.0.1:{}", free_port());
    let endpoint = graph::parse_url(&url).expect("a URL");
    let config = SimConfig::for_mission(&l.model, &l.mission);
    let serve = ServeRos2 {
        period_s: l.mission.period_s,
        signals: Vec::new(),
        idle_end: Duration::from_millis(300),
        wait: Duration::from_secs(20),
        pace: Pace::RealTime {
            watchdog: Duration::from_millis(100),
        },
    };
    let (remote, report) = std::thread::scope(|s| {
        let server = s.spawn(|| {
            let mut sim = Sim::new(&l.model, l.scene.as_ref(), config);
            ros2::serve(&mut sim, &l.model, &endpoint, &Mapping::default(), &serve)
        });
        std::thread::sleep(Duration::from_millis(300));
        let mut robot = ros2::Ros2::connect(
            &url,
            &l.model,
            &Mapping::default(),
            &[],
            Duration::from_millis(100),
        )
        .unwrap_or_else(|e| panic!("connects: {}", e.0));
        let summary = run_on(&l, &mut robot, &mut NoTrace);
        drop(robot);
        (
            summary,
            server.join().expect("the server ends").expect("serves"),
        )
    });
    let mut sim = Sim::new(&l.model, l.scene.as_ref(), config);
    let local = run_on(&l, &mut sim, &mut NoTrace);
    assert_eq!(
        remote.outcome,
        RunOutcome::Success,
        "{}",
        fault_reason(&remote)
    );
    let states = |s: &RunSummary| entered(s).into_iter().map(|(s, _)| s).collect::<Vec<_>>();
    assert_eq!(states(&remote), states(&local));
    let gap = end_gap(&remote, &local, 2);
    assert!(
        gap < 5e-3,
        "the tool ends {gap} m from the built-in run's end"
    );
    // The robot ran on for the idle time after the last command, its watchdog zeroing it.
    assert!(report.watchdog_periods > 0, "{report:?}");
    assert!(report.refused.is_empty(), "{:?}", report.refused);
}

#[test]
fn no_robot_at_the_address_is_an_error_not_a_wait() {
    let l = load(&root().join("missions/hello.wmm"), &[]);
    let url = format!("ros2://tcp/127.0.0.1:{}", free_port());
    let start = std::time::Instant::now();
    let e = ros2::Ros2::connect(
        &url,
        &l.model,
        &Mapping::default(),
        &[],
        Duration::from_millis(200),
    )
    .expect_err("nobody there");
    assert!(e.0.contains(&url), "{}", e.0);
    assert!(start.elapsed() < Duration::from_secs(10));
}
