//! The remote backend over loopback (docs/protocol.md): a mission run through `remote::serve`
//! gives the built-in simulator's timeline; every fault ends the run in its fault outcome with
//! the robot stopped and the trace complete; the server's watchdog stops the robot when
//! commands stop; malformed, oversized and wrong-version messages are rejected by name.

use std::{
    io::{Cursor, Read, Write},
    net::{TcpListener, TcpStream},
    path::{Path, PathBuf},
    thread,
    time::Duration,
};

use wmm_runtime::{
    RunConfig, World,
    backend::Backend,
    backend::remote::{
        self, Faults, Message, PROTOCOL_VERSION, Poke, Remote, RobotInfo, ServeConfig, ServeReport,
    },
    backend::sim::{Sim, SimConfig},
    trace::{EventKind, RunOutcome, mcap::McapTrace, timeline},
};
use wmm_tests::{Recorder, compile, inputs_for, robot_for, root, run_sim, scene_for};

/// A simulator of `mission`'s robot served on a free loopback port, in a thread, for one
/// client; its address and the session's report.
fn serve(mission: &Path, config: ServeConfig) -> (String, thread::JoinHandle<ServeReport>) {
    let listener = TcpListener::bind("127.0.0.1:0").expect("a free port");
    let address = listener.local_addr().expect("bound").to_string();
    let mission = mission.to_path_buf();
    let handle = thread::spawn(move || {
        let (_, c) = compile(&mission);
        let m = c.mission.expect("lowered");
        let model = robot_for(&mission, &m.robot);
        let scene = scene_for(&mission, &m);
        let mut sim = Sim::new(&model, scene.as_ref(), SimConfig::for_mission(&model, &m));
        let (stream, _) = listener.accept().expect("a client");
        remote::serve(stream, &mut sim, &RobotInfo::of(&model), &config)
    });
    (address, handle)
}

/// Runs `mission` against the robot at `address`, recording the trace in memory too.
fn run_remote(
    mission: &Path,
    address: &str,
    timeout: Duration,
) -> (wmm_runtime::RunSummary, Recorder, Vec<u8>) {
    let (_, c) = compile(mission);
    let m = c.mission.expect("lowered");
    let model = robot_for(mission, &m.robot);
    let scene = scene_for(mission, &m);
    let inputs = inputs_for(mission, &m);
    let mut backend = Remote::connect(address, &model, timeout).expect("connects");
    let mut rec = Recorder::default();
    let mut buf = Cursor::new(Vec::new());
    let mut mcap = McapTrace::new(&mut buf, &Default::default()).expect("trace starts");
    let mut both = Both(&mut rec, &mut mcap);
    let summary = wmm_runtime::run_in(
        &m,
        &model,
        &World {
            scene: scene.as_ref(),
            inputs: &inputs,
        },
        &mut backend as &mut dyn Backend,
        &mut both,
        &RunConfig::default(),
    )
    .expect("the run ends");
    mcap.finish().expect("trace finishes");
    (summary, rec, buf.into_inner())
}

/// Sends every record to two sinks.
struct Both<'a, 'b, W: Write + std::io::Seek>(&'a mut Recorder, &'b mut McapTrace<W>);

impl<W: Write + std::io::Seek> wmm_runtime::trace::TraceSink for Both<'_, '_, W> {
    fn event(
        &mut self,
        e: &wmm_runtime::trace::Event,
    ) -> Result<(), wmm_runtime::trace::TraceError> {
        self.0.event(e)?;
        self.1.event(e)
    }
    fn sample(
        &mut self,
        s: &wmm_runtime::trace::Sample,
    ) -> Result<(), wmm_runtime::trace::TraceError> {
        self.0.sample(s)?;
        self.1.sample(s)
    }
}

fn mission(name: &str) -> PathBuf {
    root().join("missions").join(name)
}

/// The timeline without its header line (which names the backend).
fn body(timeline: &str) -> String {
    timeline.lines().skip(1).collect::<Vec<_>>().join("\n")
}

#[test]
fn a_mission_over_loopback_gives_the_simulators_timeline() {
    // Planar, and the full pose with contact and hybrid control in 3D, and under torque.
    for name in [
        "hello.wmm",
        "push_slide.wmm",
        "shelf_reach.wmm",
        "experimental_contact_3d.wmm",
        "torque_pose.wmm",
    ] {
        let path = mission(name);
        let (address, server) = serve(&path, ServeConfig::default());
        let (remote, rec, _) = run_remote(&path, &address, Duration::from_secs(5));
        let report = server.join().expect("server thread");
        let (_, local) = run_sim(&path, &mut Recorder::default(), |c| c);
        assert_eq!(remote.outcome, RunOutcome::Success, "{name}");
        // A remote robot has no ground truth to report: the simulator's timeline, without
        // the true final error that only it knows.
        assert!(
            remote.true_xi.is_none() && local.true_xi.is_some(),
            "{name}"
        );
        let local_body = body(&timeline(&wmm_runtime::trace::timeline::RunSummary {
            true_xi: None,
            ..local.clone()
        }));
        assert_eq!(body(&timeline(&remote)), local_body, "{name}");
        assert_eq!(remote.final_xi, local.final_xi, "{name}: bit for bit");
        assert!(remote.backend.starts_with("tcp://127.0.0.1:"));
        // Every cycle was applied once and the robot stopped at the end.
        assert_eq!(report.cycles, remote.ticks, "{name}");
        assert!(report.stopped, "{name}");
        // The link's timing is in the trace.
        let timed = &rec.samples[1..rec.samples.len() - 1];
        assert!(timed.iter().all(|s| s.latency_s > 0.0 && s.latency_s < 5.0));
        assert!(timed[1..].iter().all(|s| s.cycle_s > 0.0));
    }
}

/// Runs hello against a server injecting `faults`; checks the fault outcome and reason, the
/// stop, and the trace; returns the fault event's `stopped`.
fn faulted(faults: Faults, timeout: Duration, reason: &str) -> (bool, ServeReport) {
    let path = mission("hello.wmm");
    let (address, server) = serve(
        &path,
        ServeConfig {
            watchdog_s: 2.0,
            faults,
            ..ServeConfig::default()
        },
    );
    let (summary, rec, bytes) = run_remote(&path, &address, timeout);
    let report = server.join().expect("server thread");
    assert_eq!(summary.outcome, RunOutcome::Fault, "{reason}");
    assert_eq!(summary.final_state, "reach");
    let (why, stopped) = wmm_tests::fault_of(&rec.events).expect("a fault event");
    assert!(why.contains(reason), "`{why}` should say `{reason}`");
    assert!(matches!(
        rec.events.last().expect("events").kind,
        EventKind::Ended {
            outcome: RunOutcome::Fault,
            ..
        }
    ));
    // The fault came at command 50: 50 ticks recorded, then the stop's.
    assert_eq!(summary.ticks, 50, "{reason}");
    assert_eq!(rec.samples.len(), 51);
    assert!(
        rec.samples
            .last()
            .expect("samples")
            .u
            .iter()
            .all(|&u| u == 0.0)
    );
    // The trace reads back whole: every sample and event, ending in the fault.
    let back = wmm_runtime::trace::read::read(&bytes).expect("a trace");
    // As JSON: a NaN (no measure) reads back as NaN, which is equal to nothing.
    let json = |s: &[wmm_runtime::trace::Sample]| serde_json::to_string(s).expect("JSON");
    assert_eq!(json(&back.samples), json(&rec.samples));
    assert_eq!(back.events, rec.events);
    assert!(back.truncated.is_none());
    // No command was applied after the bad observation: the robot stopped within the cycle.
    assert_eq!(report.cycles_after_fault, 0, "{reason}");
    assert!(report.stopped, "{reason}: the server stopped the robot");
    (stopped, report)
}

#[test]
fn each_fault_stops_the_robot_and_ends_the_mission_in_its_fault_state() {
    let at = Some(50);
    let long = Duration::from_secs(5);
    let (stopped, _) = faulted(
        Faults {
            nan_at: at,
            ..Faults::default()
        },
        long,
        "the robot's configuration is not finite: shoulder = NaN",
    );
    assert!(stopped, "the client's stop was confirmed");
    let (stopped, _) = faulted(
        Faults {
            stale_at: at,
            ..Faults::default()
        },
        long,
        "stale observation: seq 49",
    );
    assert!(stopped);
    let (stopped, _) = faulted(
        Faults {
            out_of_range_at: at,
            ..Faults::default()
        },
        long,
        "the robot's configuration is out of range: shoulder = ",
    );
    assert!(stopped);
    let (stopped, report) = faulted(
        Faults {
            late_at: Some((50, Duration::from_millis(600))),
            ..Faults::default()
        },
        Duration::from_millis(200),
        "late cycle: no observation within 210 ms of command 50",
    );
    assert!(
        stopped,
        "the late observation is skipped and the stop confirmed"
    );
    assert_eq!(report.cycles, 50);
    // A huge or non-finite platform pose, input velocity or odometry: each a fault naming
    // it, the robot stopped with a zero command (checked by `faulted`).
    for (poke, says) in [
        (
            Poke::Q(2, 1e308),
            "configuration is out of range: x = 1e308",
        ),
        (
            Poke::Q(3, -1e300),
            "configuration is out of range: y = -1e300",
        ),
        (
            Poke::Q(4, f64::NAN),
            "configuration is not finite: heading = NaN",
        ),
        (
            Poke::U(2, 1e308),
            "velocity is out of range: eta1 (platform mobility)",
        ),
        (
            Poke::U(3, f64::NAN),
            "velocity is not finite: eta2 (platform mobility) = NaN",
        ),
        (
            Poke::Odometry(0, f64::NAN),
            "odometry is out of range: x = NaN",
        ),
        (
            Poke::Odometry(2, 1e308),
            "odometry is out of range: heading = 1e308",
        ),
    ] {
        let (stopped, _) = faulted(
            Faults {
                poke_at: Some((50, poke)),
                ..Faults::default()
            },
            long,
            says,
        );
        assert!(stopped, "{says}");
    }
    // A lost link: the client cannot confirm its stop; the server stopped the robot when the
    // link went.
    let (stopped, report) = faulted(
        Faults {
            drop_at: at,
            ..Faults::default()
        },
        long,
        "connection lost",
    );
    assert!(!stopped);
    assert!(report.end.contains("dropped"));
}

/// A raw client: the handshake, then whatever the test sends.
fn raw(address: &str) -> TcpStream {
    let mut s = TcpStream::connect(address).expect("connects");
    remote::send(
        &mut s,
        &Message::Hello {
            protocol: PROTOCOL_VERSION,
            client: "test".into(),
        },
    )
    .expect("hello");
    let welcome = remote::receive(&mut s, Some(Duration::from_secs(5))).expect("welcome");
    assert!(matches!(welcome, Message::Welcome { protocol: 1, .. }));
    s
}

fn error_reason(s: &mut TcpStream) -> String {
    match remote::receive(s, Some(Duration::from_secs(5))) {
        Ok(Message::Error { reason }) => reason,
        other => panic!("expected an error, got {other:?}"),
    }
}

#[test]
fn the_watchdog_stops_the_robot_when_commands_stop() {
    let path = mission("hello.wmm");
    let (address, server) = serve(
        &path,
        ServeConfig {
            watchdog_s: 0.1,
            ..ServeConfig::default()
        },
    );
    let mut s = raw(&address);
    remote::send(
        &mut s,
        &Message::Command {
            seq: 1,
            mode: remote::Mode::Velocity,
            values: vec![
                remote::Num(0.0),
                remote::Num(0.0),
                remote::Num(0.3),
                remote::Num(0.0),
            ],
            dt_s: 0.01,
        },
    )
    .expect("command");
    assert!(matches!(
        remote::receive(&mut s, Some(Duration::from_secs(5))),
        Ok(Message::Observation(_))
    ));
    // Then nothing: the watchdog trips after 100 ms.
    let reason = error_reason(&mut s);
    assert!(
        reason.contains("watchdog: no command for 100 ms"),
        "{reason}"
    );
    let report = server.join().expect("server thread");
    assert!(report.stopped);
    assert_eq!(report.cycles, 1);
}

#[test]
fn malformed_oversized_and_wrong_version_messages_are_rejected() {
    let path = mission("hello.wmm");
    // Not JSON.
    let (address, server) = serve(&path, ServeConfig::default());
    let mut s = raw(&address);
    s.write_all(&[0, 0, 0, 5])
        .and_then(|()| s.write_all(b"{oops"))
        .expect("writes");
    assert!(error_reason(&mut s).starts_with("malformed message:"));
    assert!(server.join().expect("server").stopped);
    // A JSON message of the wrong shape (an unknown field).
    let (address, server) = serve(&path, ServeConfig::default());
    let mut s = raw(&address);
    let body = br#"{"type":"observe","seq":1,"extra":true}"#;
    s.write_all(&(body.len() as u32).to_be_bytes())
        .and_then(|()| s.write_all(body))
        .expect("writes");
    let reason = error_reason(&mut s);
    assert!(reason.contains("unknown field `extra`"), "{reason}");
    server.join().expect("server");
    // Oversized: a 1 MiB frame is refused from its length alone.
    let (address, server) = serve(&path, ServeConfig::default());
    let mut s = raw(&address);
    s.write_all(&(1u32 << 20).to_be_bytes()).expect("writes");
    assert_eq!(
        error_reason(&mut s),
        "oversized message: 1048576 bytes (at most 65536)"
    );
    server.join().expect("server");
    // A client of another protocol version.
    let (address, server) = serve(&path, ServeConfig::default());
    let mut s = TcpStream::connect(&address).expect("connects");
    remote::send(
        &mut s,
        &Message::Hello {
            protocol: 7,
            client: "future".into(),
        },
    )
    .expect("hello");
    assert_eq!(
        error_reason(&mut s),
        "unsupported protocol version 7 (this server speaks 1)"
    );
    server.join().expect("server");
    // And the client's side: a server of another version, or that is not one.
    for (reply, want) in [
        (
            br#"{"type":"welcome","protocol":2,"robot":"unicycle_2r","n":7,"ndof":4,"force_sensor":false,"signals":[],"watchdog_s":0.5}"#.to_vec(),
            "the server speaks protocol version 2, this client 1",
        ),
        (b"HTTP/1.1 200 OK\r\n".to_vec(), "oversized message"),
    ] {
        let listener = TcpListener::bind("127.0.0.1:0").expect("port");
        let address = listener.local_addr().expect("bound").to_string();
        let fake = thread::spawn(move || {
            let (mut c, _) = listener.accept().expect("client");
            let mut len = [0u8; 4];
            c.read_exact(&mut len).expect("hello length");
            let mut hello = vec![0; u32::from_be_bytes(len) as usize];
            c.read_exact(&mut hello).expect("hello");
            if reply.starts_with(b"{") {
                c.write_all(&(reply.len() as u32).to_be_bytes()).expect("writes");
            }
            c.write_all(&reply).expect("writes");
        });
        let model = robot_for(&path, "../examples/robots/unicycle_2r.ron");
        let err = Remote::connect(&address, &model, Duration::from_secs(2)).expect_err("refused");
        assert!(err.0.contains(want), "`{}` should say `{want}`", err.0);
        fake.join().expect("fake server");
    }
}

#[test]
fn a_signal_the_robot_publishes_fires_its_guard() {
    // deadman held (1) until 1.2 s of the robot's clock, then released (0): the mission's
    // `on signal deadman < 0.5 -> finish` fires on the first observation after.
    let path = root().join("tests/cases/signal_guard.wmm");
    let steps = [(1.0, 0.0), (0.0, 1.2)].map(|(value, from_s)| remote::SignalStep {
        name: "deadman".into(),
        value,
        from_s,
    });
    let (address, server) = serve(
        &path,
        ServeConfig {
            signals: steps.to_vec(),
            ..ServeConfig::default()
        },
    );
    let (summary, _, _) = run_remote(&path, &address, Duration::from_secs(5));
    server.join().expect("server");
    assert_eq!(summary.outcome, RunOutcome::Success);
    let fired = summary
        .events
        .iter()
        .find_map(|e| match &e.kind {
            EventKind::Entered {
                reason: wmm_runtime::trace::Reason::Guard { guard, values },
                ..
            } => Some((e.t, guard.clone(), values.clone())),
            _ => None,
        })
        .expect("a transition");
    assert_eq!(fired.1, "signal deadman < 0.5");
    assert!((fired.0 - 1.2).abs() < 0.011, "fired at {} s", fired.0);
    assert_eq!(fired.2, vec![("signal.deadman".to_string(), 0.0)]);
}

/// One frame's bytes, as `remote::send` writes them.
fn frame(msg: &Message) -> Vec<u8> {
    remote::encode(msg).expect("a frame")
}

/// A robot written by hand for one client, on a free loopback port: hello.wmm's robot, it
/// answers `hello` with its `welcome`, reads the client's first `observe` and then hands the
/// connection to `script` (in a thread), with an observation maker (`seq`, stamp) at its home.
/// The address, the robot's model and the thread.
fn hand_written_robot(
    script: impl FnOnce(TcpStream, &dyn Fn(u64, f64) -> Message) + Send + 'static,
) -> (String, wmm_runtime::Wmm, thread::JoinHandle<()>) {
    let path = mission("hello.wmm");
    let (_, c) = compile(&path);
    let model = robot_for(&path, &c.mission.expect("lowered").robot);
    let listener = TcpListener::bind("127.0.0.1:0").expect("a free port");
    let address = listener.local_addr().expect("bound").to_string();
    let (n, ndof) = (model.n(), model.ndof());
    let robot = model.name.clone();
    let home = model.home.clone();
    let server = thread::spawn(move || {
        let (mut s, _) = listener.accept().expect("a client");
        let _hello = remote::receive(&mut s, Some(Duration::from_secs(5))).expect("hello");
        let welcome = Message::Welcome {
            protocol: PROTOCOL_VERSION,
            robot,
            n,
            ndof,
            force_sensor: false,
            signals: vec![],
            watchdog_s: 1.0,
        };
        remote::send(&mut s, &welcome).expect("welcome");
        let _observe = remote::receive(&mut s, Some(Duration::from_secs(5))).expect("observe");
        let observation = |seq: u64, stamp: f64| {
            Message::Observation(remote::Observation {
                seq,
                stamp_s: remote::Num(stamp),
                q: home.iter().map(|&x| remote::Num(x)).collect(),
                u: vec![remote::Num(0.0); ndof],
                odometry: [remote::Num(0.0); 3],
                wrench: None,
                signals: Default::default(),
            })
        };
        script(s, &observation);
    });
    (address, model, server)
}

#[test]
fn a_trickled_observation_is_a_late_cycle_and_a_trickled_command_trips_the_watchdog() {
    // Before, deadlines were per read: an observation trickled at 1 byte per 20 ms arrived
    // whole seconds late against a 260 ms budget, and a command trickled at 1 byte per
    // 100 ms never tripped a 500 ms watchdog. Now a whole frame is due within the budget.
    let (address, model, server) = hand_written_robot(|mut s, observation| {
        let obs = observation(0, 0.0);
        // About 300 bytes at one per 20 ms: 6 s for the frame.
        for b in frame(&obs) {
            if s.write_all(&[b]).is_err() {
                return;
            }
            thread::sleep(Duration::from_millis(20));
        }
    });
    let start = std::time::Instant::now();
    let err = Remote::connect(&address, &model, Duration::from_millis(250))
        .expect_err("the first observation is late");
    let took = start.elapsed();
    assert!(err.0.contains("late cycle"), "{}", err.0);
    assert!(took < Duration::from_secs(3), "took {took:?}");
    drop(server);

    // The server's side: a command trickled at 1 byte per 100 ms against a 500 ms watchdog.
    let (address, server) = serve(
        &mission("hello.wmm"),
        ServeConfig {
            watchdog_s: 0.5,
            ..ServeConfig::default()
        },
    );
    let mut s = raw(&address);
    let command = frame(&Message::Command {
        seq: 1,
        mode: remote::Mode::Velocity,
        values: vec![remote::Num(0.0); 4],
        dt_s: 0.01,
    });
    // About 100 bytes: 10 s for the frame; the server closes the session after 500 ms, and
    // the writes fail soon after.
    let start = std::time::Instant::now();
    let mut refused = None;
    for b in command.iter().cycle().take(300) {
        if s.write_all(&[*b]).is_err() {
            refused = Some(start.elapsed());
            break;
        }
        thread::sleep(Duration::from_millis(100));
    }
    let refused = refused.expect("the server closed the session");
    assert!(
        refused < Duration::from_secs(3),
        "refused after {refused:?}"
    );
    let report = server.join().expect("server thread");
    assert!(report.end.contains("watchdog"), "{}", report.end);
    assert!(report.stopped);
    assert_eq!(report.cycles, 0, "the trickled command was never applied");
}

#[test]
fn stop_is_bounded_when_the_robot_keeps_sending_observations() {
    // Before, `Remote::stop()` waited as long as observations kept coming (40 s in the
    // campaign's test): each late observation restarted its wait. Now the whole stop is due
    // within max(timeout, 1 s) and ends as a fault saying so.
    let (address, model, server) = hand_written_robot(|mut s, observation| {
        remote::send(&mut s, &observation(0, 0.0)).expect("first observation");
        let _stop = remote::receive(&mut s, Some(Duration::from_secs(5))).expect("stop");
        // Never `stopped`: an observation every 20 ms for up to 20 s.
        for k in 1..1000u64 {
            if remote::send(&mut s, &observation(k, k as f64 * 0.02)).is_err() {
                return;
            }
            thread::sleep(Duration::from_millis(20));
        }
    });
    let mut remote =
        Remote::connect(&address, &model, Duration::from_millis(250)).expect("connected");
    let start = std::time::Instant::now();
    let err = remote.stop().expect_err("never confirmed");
    let took = start.elapsed();
    assert!(
        err.0.contains("stop not confirmed within 1000 ms"),
        "{}",
        err.0
    );
    assert!(
        took >= Duration::from_millis(900) && took < Duration::from_secs(3),
        "took {took:?}"
    );
    drop(remote);
    server.join().expect("server thread");
}
