//! The remote backend's cycle over loopback (docs/protocol.md): one `command` and its
//! `observation` between `Remote` and `remote::serve` with the paper's robot (`unicycle_2r`,
//! the simulator behind it advancing 10 ms at 1 ms steps), and the protocol's own cost: one
//! observation encoded and decoded; and the same cycle over ROS 2 (`Ros2` against
//! `ros2::serve` on Zenoh over loopback TCP, `clock=robot`: the twist, the arm's velocities and
//! the state's JointState and Odometry in CDR), with its messages' CDR encoding. No target in
//! the issue; the figures bound what each link adds to a 10 ms operational period.
//!
//!     cargo bench -p wmm-runtime --bench remote

use std::{net::TcpListener, thread, time::Duration};

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use wmm_runtime::{
    backend::Backend,
    backend::remote::{self, Message, Num, Observation, Remote, RobotInfo, ServeConfig},
    backend::ros2,
    backend::sim::{Sim, SimConfig},
};

fn robot() -> wmm_runtime::Wmm {
    let path = format!(
        "{}/../examples/robots/unicycle_2r.ron",
        env!("CARGO_MANIFEST_DIR")
    );
    wmm_runtime::files::robot::load(&std::fs::read_to_string(path).expect("readable"))
        .expect("valid")
}

fn bench(c: &mut Criterion) {
    let model = robot();
    // The protocol alone: an observation of this robot through JSON and back.
    let obs = Message::Observation(Observation {
        seq: 42,
        stamp_s: Num(0.42),
        q: (0..model.n())
            .map(|k| Num(0.1 * k as f64 + 0.123_456_789))
            .collect(),
        u: (0..model.ndof()).map(|k| Num(-0.05 * k as f64)).collect(),
        odometry: [Num(1.0), Num(0.5), Num(0.25)],
        wrench: Some([Num(9.87), Num(0.1), Num(0.0), Num(0.0), Num(0.0), Num(0.0)]),
        signals: Default::default(),
    });
    c.bench_function("remote/observation_encode_decode", |b| {
        b.iter(|| {
            let bytes = serde_json::to_vec(black_box(&obs)).expect("encodes");
            let back: Message = serde_json::from_slice(&bytes).expect("decodes");
            black_box(back)
        })
    });
    // A cycle over loopback against the served simulator.
    let listener = TcpListener::bind("127.0.0.1:0").expect("a port");
    let address = listener.local_addr().expect("bound").to_string();
    let server = thread::spawn(move || {
        let model = robot();
        let mut sim = Sim::new(&model, None, SimConfig::for_robot(&model));
        let (stream, _) = listener.accept().expect("client");
        remote::serve(
            stream,
            &mut sim,
            &RobotInfo::of(&model),
            &ServeConfig {
                watchdog_s: 10.0,
                ..ServeConfig::default()
            },
        )
    });
    let mut client = Remote::connect(&address, &model, Duration::from_secs(5)).expect("connects");
    let u = vec![0.0; model.ndof()];
    c.bench_function("remote/loopback_cycle_10ms", |b| {
        b.iter(|| client.apply(black_box(&u), 0.01).expect("a cycle"))
    });
    client.stop().expect("stops");
    drop(client);
    let _ = server.join();
    // The same over ROS 2.
    let js = ros2::msg::JointState {
        name: (0..model.n()).map(|k| format!("joint_{k}")).collect(),
        position: (0..model.n()).map(|k| 0.1 * k as f64).collect(),
        velocity: vec![0.0; model.n()],
        ..Default::default()
    };
    c.bench_function("ros2/joint_state_encode_decode", |b| {
        b.iter(|| {
            let bytes = ros2::msg::encode(black_box(&js));
            let back: ros2::msg::JointState = ros2::msg::decode(&bytes).expect("decodes");
            black_box(back)
        })
    });
    let port = TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a port")
        .port();
    let url = format!("ros2://tcp/127.0.0.1:{port}");
    let endpoint = ros2::graph::parse_url(&url).expect("a URL");
    let server = thread::spawn(move || {
        let model = robot();
        let mut sim = Sim::new(&model, None, SimConfig::for_robot(&model));
        ros2::serve(
            &mut sim,
            &model,
            &endpoint,
            &ros2::Mapping::default(),
            &ros2::ServeRos2 {
                period_s: 0.01,
                signals: Vec::new(),
                idle_end: Duration::from_millis(500),
                wait: Duration::from_secs(30),
                pace: ros2::Pace::Commands,
            },
        )
    });
    thread::sleep(Duration::from_millis(300));
    let mut client = ros2::Ros2::connect(
        &format!("{url}?clock=robot"),
        &model,
        &ros2::Mapping::default(),
        &[],
        Duration::from_secs(5),
    )
    .expect("connects");
    c.bench_function("ros2/loopback_cycle_10ms", |b| {
        b.iter(|| client.apply(black_box(&u), 0.01).expect("a cycle"))
    });
    client.stop().expect("stops");
    drop(client);
    let _ = server.join();
}

criterion_group!(benches, bench);
criterion_main!(benches);
