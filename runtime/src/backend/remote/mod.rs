//! The remote backend and its server: wmm's robot protocol over TCP (docs/protocol.md).
//!
//! Every message is a frame: a 4-byte big-endian length N (1 ≤ N ≤ [`MAX_MESSAGE`]) and N bytes
//! of UTF-8 JSON, an object whose `type` names the message. The client (the runtime, [`Remote`])
//! opens with `hello`, the server answers `welcome` (or `error` and closes); then the client
//! drives the cycles: `command` (velocities or torques held for `dt_s`), answered by the
//! `observation` at the end of the cycle, with the same `seq`; `observe` asks for one without
//! moving; `stop` zeroes every input, answered by `stopped`. JSON has no NaN: a non-finite
//! number travels as `null` and is read back as NaN, so that a bad reading is reported as such.
//!
//! [`serve`] puts any [`Backend`] (the simulator, for `wmm sim serve`) behind the protocol,
//! with a watchdog that stops the robot when commands stop arriving and a fault injector for
//! tests. [`Remote`] checks every observation (sequence, time, finite values, ranges) and every
//! cycle's timing; a fault is a [`BackendError`] with its reason, and the run loop then stops
//! the robot and ends the mission in its fault outcome.

use std::{
    collections::BTreeMap,
    io::{ErrorKind, Read, Write},
    net::TcpStream,
    time::{Duration, Instant},
};

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::{
    backend::{Backend, BackendError, LinkTiming},
    model::Wmm,
};

/// The protocol version this build speaks.
pub const PROTOCOL_VERSION: u32 = 1;
/// The largest frame either side accepts, bytes.
pub const MAX_MESSAGE: usize = 1 << 16;

/// A number that may be non-finite: JSON `null` both ways.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl Serialize for Num {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if self.0.is_finite() {
            s.serialize_f64(self.0)
        } else {
            s.serialize_none()
        }
    }
}

impl<'de> Deserialize<'de> for Num {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(Num(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN)))
    }
}

fn nums(v: &[f64]) -> Vec<Num> {
    v.iter().map(|&x| Num(x)).collect()
}

/// What a command carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Control-input velocities u (ndof values: joints rad/s, platform mobility, steering).
    Velocity,
    /// Actuator torques (one per actuator, N·m).
    Torque,
}

/// The robot's state at the end of a cycle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Observation {
    /// The command (or `observe`) this answers.
    pub seq: u64,
    /// The robot's clock, s: increases from one observation to the next.
    pub stamp_s: Num,
    /// Joint positions then the platform's pose and wheel angles: the robot file's q (n values).
    pub q: Vec<Num>,
    /// Control-input velocities (ndof values).
    pub u: Vec<Num>,
    /// Platform pose from odometry (x m, y m, θ rad), also in q.
    pub odometry: [Num; 3],
    /// End-effector wrench in the world frame (fx, fy, fz N; tx, ty, tz N·m), if measured.
    pub wrench: Option<[Num; 6]>,
    /// Named signals (plain numbers: 0/1 for a binary one).
    #[serde(default)]
    pub signals: BTreeMap<String, Num>,
}

/// One protocol message.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Message {
    Hello {
        protocol: u32,
        client: String,
    },
    Welcome {
        protocol: u32,
        robot: String,
        n: usize,
        ndof: usize,
        force_sensor: bool,
        signals: Vec<String>,
        /// The server stops the robot when no command comes for this long, s.
        watchdog_s: f64,
    },
    Observe {
        seq: u64,
    },
    Command {
        seq: u64,
        mode: Mode,
        values: Vec<Num>,
        dt_s: f64,
    },
    Observation(Observation),
    Stop {
        seq: u64,
    },
    Stopped {
        seq: u64,
    },
    Error {
        reason: String,
    },
}

/// A protocol failure: the link, the framing or a message.
#[derive(Debug, Clone, PartialEq)]
pub enum ProtocolError {
    /// The peer closed the connection or the link failed.
    Closed(String),
    /// Nothing arrived within the time allowed.
    Timeout(Duration),
    Oversized(usize),
    Malformed(String),
}

impl std::fmt::Display for ProtocolError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ProtocolError::Closed(why) => write!(f, "connection lost: {why}"),
            ProtocolError::Timeout(d) => {
                write!(f, "nothing received within {:.0} ms", d.as_secs_f64() * 1e3)
            }
            ProtocolError::Oversized(n) if *n == 0 => f.write_str("empty message (length 0)"),
            ProtocolError::Oversized(n) => {
                write!(f, "oversized message: {n} bytes (at most {MAX_MESSAGE})")
            }
            ProtocolError::Malformed(why) => write!(f, "malformed message: {why}"),
        }
    }
}

fn io_error(e: &std::io::Error, timeout: Option<Duration>) -> ProtocolError {
    match e.kind() {
        ErrorKind::WouldBlock | ErrorKind::TimedOut => {
            ProtocolError::Timeout(timeout.unwrap_or_default())
        }
        ErrorKind::UnexpectedEof => ProtocolError::Closed("the peer closed the connection".into()),
        _ => ProtocolError::Closed(e.to_string()),
    }
}

/// Writes one frame.
pub fn send(stream: &mut TcpStream, msg: &Message) -> Result<(), ProtocolError> {
    let body = serde_json::to_vec(msg).map_err(|e| ProtocolError::Malformed(e.to_string()))?;
    if body.len() > MAX_MESSAGE {
        return Err(ProtocolError::Oversized(body.len()));
    }
    let mut frame = Vec::with_capacity(4 + body.len());
    frame.extend_from_slice(&(body.len() as u32).to_be_bytes());
    frame.extend_from_slice(&body);
    stream
        .write_all(&frame)
        .and_then(|()| stream.flush())
        .map_err(|e| io_error(&e, None))
}

/// Reads one frame, waiting at most `timeout` (`None`: forever).
pub fn receive(
    stream: &mut TcpStream,
    timeout: Option<Duration>,
) -> Result<Message, ProtocolError> {
    stream
        .set_read_timeout(timeout)
        .map_err(|e| ProtocolError::Closed(e.to_string()))?;
    let mut len = [0u8; 4];
    stream
        .read_exact(&mut len)
        .map_err(|e| io_error(&e, timeout))?;
    let n = u32::from_be_bytes(len) as usize;
    if n == 0 || n > MAX_MESSAGE {
        return Err(ProtocolError::Oversized(n));
    }
    let mut body = vec![0u8; n];
    stream
        .read_exact(&mut body)
        .map_err(|e| io_error(&e, timeout))?;
    serde_json::from_slice(&body).map_err(|e| ProtocolError::Malformed(e.to_string()))
}

/// Faults the server injects (tests, `wmm sim serve --fault`), each at a command's `seq`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Faults {
    /// The observation carries a NaN joint position.
    pub nan_at: Option<u64>,
    /// The observation answers the previous command again (its seq and time).
    pub stale_at: Option<u64>,
    /// The observation has a joint 10 rad beyond its limit.
    pub out_of_range_at: Option<u64>,
    /// The observation comes this late.
    pub late_at: Option<(u64, Duration)>,
    /// The server closes the connection instead of answering.
    pub drop_at: Option<u64>,
}

/// A signal's value from a time on (the simulator has no signals of its own: `wmm sim serve
/// --signal NAME=VALUE@T` scripts them; a declared signal reads 0 until its first step).
#[derive(Debug, Clone, PartialEq)]
pub struct SignalStep {
    pub name: String,
    pub value: f64,
    pub from_s: f64,
}

/// How the server runs.
#[derive(Debug, Clone, PartialEq)]
pub struct ServeConfig {
    /// No command for this long stops the robot (and ends the session), s.
    pub watchdog_s: f64,
    pub faults: Faults,
    pub signals: Vec<SignalStep>,
}

impl Default for ServeConfig {
    fn default() -> Self {
        ServeConfig {
            watchdog_s: 0.5,
            faults: Faults::default(),
            signals: Vec::new(),
        }
    }
}

/// The value of signal `name` at time `t` under `steps`.
fn signal_at(steps: &[SignalStep], name: &str, t: f64) -> f64 {
    steps
        .iter()
        .filter(|s| s.name == name && s.from_s <= t + 1e-9)
        .max_by(|a, b| a.from_s.total_cmp(&b.from_s))
        .map_or(0.0, |s| s.value)
}

/// What the robot the server drives is, for `welcome`.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotInfo {
    pub name: String,
    pub n: usize,
    pub ndof: usize,
    pub platform_index: usize,
    pub force_sensor: bool,
    pub signals: Vec<String>,
}

impl RobotInfo {
    pub fn of(model: &Wmm) -> Self {
        RobotInfo {
            name: model.name.clone(),
            n: model.n(),
            ndof: model.ndof(),
            platform_index: model.platform_index(),
            force_sensor: model.sensors.force,
            signals: model.sensors.signals.clone(),
        }
    }
}

/// How a session with one client ended.
#[derive(Debug, Clone, PartialEq)]
pub struct ServeReport {
    /// Commands applied.
    pub cycles: u64,
    /// Whether the robot was stopped at the end (by the client's `stop`, the watchdog, a
    /// rejected message or a lost link: always, unless the robot itself failed).
    pub stopped: bool,
    /// Commands applied after the last observation the server sent with an injected fault.
    pub cycles_after_fault: u64,
    /// Why the session ended.
    pub end: String,
}

/// Serves one client on `stream` with `robot` (any backend: the simulator for `wmm sim
/// serve`) until it stops, leaves, or breaks the protocol; the robot is stopped at the end.
pub fn serve(
    mut stream: TcpStream,
    robot: &mut dyn Backend,
    info: &RobotInfo,
    config: &ServeConfig,
) -> ServeReport {
    let mut report = ServeReport {
        cycles: 0,
        stopped: false,
        cycles_after_fault: 0,
        end: String::new(),
    };
    let ending = session(&mut stream, robot, info, config, &mut report);
    // Whatever ended the session, the robot stops.
    report.stopped = robot.stop().is_ok();
    report.end = match ending {
        Ending::Refused(reason) => {
            let _ = send(
                &mut stream,
                &Message::Error {
                    reason: reason.clone(),
                },
            );
            reason
        }
        Ending::Closed(why) => why,
    };
    report
}

/// How a session ended: refused with a reason the client is told (an `error`), or closed.
enum Ending {
    Refused(String),
    Closed(String),
}

/// The handshake, then the cycles, until the session ends.
fn session(
    stream: &mut TcpStream,
    robot: &mut dyn Backend,
    info: &RobotInfo,
    config: &ServeConfig,
    report: &mut ServeReport,
) -> Ending {
    let watchdog = Duration::from_secs_f64(config.watchdog_s.max(1e-3));
    match receive(stream, Some(watchdog.max(Duration::from_secs(5)))) {
        Ok(Message::Hello { protocol, .. }) if protocol == PROTOCOL_VERSION => {}
        Ok(Message::Hello { protocol, .. }) => {
            return Ending::Refused(format!(
                "unsupported protocol version {protocol} (this server speaks {PROTOCOL_VERSION})"
            ));
        }
        Ok(other) => {
            return Ending::Refused(format!("expected `hello` first, got `{}`", kind(&other)));
        }
        Err(e) => return Ending::Refused(e.to_string()),
    }
    let welcome = Message::Welcome {
        protocol: PROTOCOL_VERSION,
        robot: info.name.clone(),
        n: info.n,
        ndof: info.ndof,
        force_sensor: info.force_sensor,
        signals: info.signals.clone(),
        watchdog_s: config.watchdog_s,
    };
    if let Err(e) = send(stream, &welcome) {
        return Ending::Closed(e.to_string());
    }
    let mut q = vec![0.0; info.n];
    let mut u = vec![0.0; info.ndof];
    let mut clock = 0.0;
    let mut faulted = false;
    let mut previous: Option<Observation> = None;
    let faults = config.faults;
    // A client that stopped the robot and then closed ended the session normally.
    let mut stopped_by_client = false;
    loop {
        let msg = match receive(stream, Some(watchdog)) {
            Ok(m) => m,
            Err(ProtocolError::Timeout(_)) => {
                return Ending::Refused(format!(
                    "watchdog: no command for {:.0} ms; the robot is stopped",
                    config.watchdog_s * 1e3
                ));
            }
            Err(ProtocolError::Closed(_)) if stopped_by_client => {
                return Ending::Closed(
                    "the client stopped the robot and closed the session".into(),
                );
            }
            Err(e @ ProtocolError::Closed(_)) => return Ending::Closed(e.to_string()),
            Err(e) => return Ending::Refused(e.to_string()),
        };
        let (seq, applied) = match msg {
            Message::Observe { seq } => (seq, false),
            Message::Command {
                seq,
                mode,
                values,
                dt_s,
            } => {
                let values: Vec<f64> = values.iter().map(|v| v.0).collect();
                if !(dt_s > 0.0 && dt_s <= 1.0) {
                    return Ending::Refused(format!("`dt_s` {dt_s} is not in (0, 1] s"));
                }
                if values.iter().any(|v| !v.is_finite()) {
                    return Ending::Refused("a command value is not a finite number".into());
                }
                let done = match mode {
                    Mode::Velocity => robot.apply(&values, dt_s),
                    Mode::Torque => robot.apply_torque(&values, dt_s),
                };
                if let Err(e) = done {
                    return Ending::Refused(e.0);
                }
                report.cycles += 1;
                stopped_by_client = false;
                if faulted {
                    report.cycles_after_fault += 1;
                }
                clock += dt_s;
                (seq, true)
            }
            Message::Stop { seq } => {
                report.stopped = robot.stop().is_ok();
                stopped_by_client = true;
                if send(stream, &Message::Stopped { seq }).is_err() {
                    return Ending::Closed("connection lost after `stop`".into());
                }
                continue;
            }
            other => {
                return Ending::Refused(format!("unexpected `{}` from a client", kind(&other)));
            }
        };
        if applied && faults.drop_at == Some(seq) {
            return Ending::Closed(format!("dropped the connection at cycle {seq} (injected)"));
        }
        if let Err(e) = robot
            .observe(&mut q)
            .and_then(|()| robot.observe_velocity(&mut u))
        {
            return Ending::Refused(e.0);
        }
        let p = info.platform_index;
        let f = robot.force();
        let mut obs = Observation {
            seq,
            stamp_s: Num(clock),
            q: nums(&q),
            u: nums(&u),
            odometry: [Num(q[p]), Num(q[p + 1]), Num(q[p + 2])],
            wrench: f.map(|f| [f[0], f[1], f[2], 0.0, 0.0, 0.0].map(Num)),
            signals: info
                .signals
                .iter()
                .map(|s| (s.clone(), Num(signal_at(&config.signals, s, clock))))
                .collect(),
        };
        if applied {
            if faults.nan_at == Some(seq) {
                obs.q[0] = Num(f64::NAN);
                faulted = true;
            }
            if faults.out_of_range_at == Some(seq) {
                obs.q[0] = Num(obs.q[0].0 + 10.0);
                faulted = true;
            }
            if faults.stale_at == Some(seq)
                && let Some(prev) = &previous
            {
                obs = prev.clone();
                faulted = true;
            }
            if let Some((at, delay)) = faults.late_at
                && at == seq
            {
                std::thread::sleep(delay);
                faulted = true;
            }
        }
        previous = Some(obs.clone());
        if let Err(e) = send(stream, &Message::Observation(obs)) {
            return Ending::Closed(e.to_string());
        }
    }
}

fn kind(m: &Message) -> &'static str {
    match m {
        Message::Hello { .. } => "hello",
        Message::Welcome { .. } => "welcome",
        Message::Observe { .. } => "observe",
        Message::Command { .. } => "command",
        Message::Observation(_) => "observation",
        Message::Stop { .. } => "stop",
        Message::Stopped { .. } => "stopped",
        Message::Error { .. } => "error",
    }
}

/// A robot driver over TCP: the runtime's side of the protocol.
#[derive(Debug)]
pub struct Remote {
    stream: TcpStream,
    address: String,
    /// The longest a cycle's observation may take, beyond the cycle itself.
    timeout: Duration,
    seq: u64,
    last: Observation,
    q: Vec<f64>,
    u: Vec<f64>,
    force: Option<[f64; 3]>,
    /// Per arm joint: (lower, upper) allowed positions; per input: the largest credible speed.
    joint_range: Vec<(f64, f64)>,
    speed_max: Vec<f64>,
    timing: Option<LinkTiming>,
    cycle_start: Option<Instant>,
    /// The signals the server publishes (its `welcome`).
    published: Vec<String>,
}

/// Joints may read this far past their limits before an observation counts as out of range.
const RANGE_MARGIN_RAD: f64 = 0.2;
/// An input may read this many times its velocity limit before it counts as out of range.
const SPEED_FACTOR: f64 = 10.0;
/// The largest credible contact force, N.
const FORCE_MAX_N: f64 = 1e4;

impl Remote {
    /// Connects to `address` (`host:port`), checks that the server drives a robot like `model`
    /// (same name, n and ndof) and reads its first observation. `timeout` bounds the wait for
    /// every answer beyond the cycle's own length.
    pub fn connect(address: &str, model: &Wmm, timeout: Duration) -> Result<Self, BackendError> {
        let err = |what: String| BackendError(format!("tcp://{address}: {what}"));
        let addr = std::net::ToSocketAddrs::to_socket_addrs(address)
            .map_err(|e| err(format!("not an address: {e}")))?
            .next()
            .ok_or_else(|| err("not an address".into()))?;
        let mut stream = TcpStream::connect_timeout(&addr, timeout.max(Duration::from_secs(1)))
            .map_err(|e| err(format!("cannot connect: {e}")))?;
        stream.set_nodelay(true).map_err(|e| err(e.to_string()))?;
        send(
            &mut stream,
            &Message::Hello {
                protocol: PROTOCOL_VERSION,
                client: format!("wmm {}", env!("CARGO_PKG_VERSION")),
            },
        )
        .map_err(|e| err(e.to_string()))?;
        let wait = Some(timeout.max(Duration::from_secs(1)));
        let published;
        match receive(&mut stream, wait).map_err(|e| err(e.to_string()))? {
            Message::Welcome {
                protocol,
                robot,
                n,
                ndof,
                signals,
                ..
            } => {
                published = signals;
                if protocol != PROTOCOL_VERSION {
                    return Err(err(format!(
                        "the server speaks protocol version {protocol}, this client {PROTOCOL_VERSION}"
                    )));
                }
                if robot != model.name || n != model.n() || ndof != model.ndof() {
                    return Err(err(format!(
                        "the server drives `{robot}` (n {n}, ndof {ndof}), the mission `{}` (n {}, ndof {})",
                        model.name,
                        model.n(),
                        model.ndof()
                    )));
                }
            }
            Message::Error { reason } => return Err(err(format!("refused: {reason}"))),
            other => {
                return Err(err(format!("expected `welcome`, got `{}`", kind(&other))));
            }
        }
        let joint_range = model
            .arm
            .joints
            .iter()
            .map(|j| {
                (
                    j.limits.lower - RANGE_MARGIN_RAD,
                    j.limits.upper + RANGE_MARGIN_RAD,
                )
            })
            .collect();
        let mut c_max = vec![f64::INFINITY; model.ndof()];
        for (c, j) in c_max.iter_mut().zip(&model.arm.joints) {
            *c = SPEED_FACTOR * j.limits.velocity + 1.0;
        }
        let mut remote = Remote {
            stream,
            address: address.to_string(),
            timeout,
            seq: 0,
            last: Observation {
                seq: 0,
                stamp_s: Num(f64::NEG_INFINITY),
                q: Vec::new(),
                u: Vec::new(),
                odometry: [Num(0.0); 3],
                wrench: None,
                signals: BTreeMap::new(),
            },
            q: vec![0.0; model.n()],
            u: vec![0.0; model.ndof()],
            force: None,
            joint_range,
            speed_max: c_max,
            timing: None,
            cycle_start: None,
            published,
        };
        remote.exchange(Message::Observe { seq: 0 }, Duration::ZERO)?;
        Ok(remote)
    }

    /// Sends `msg`, reads its observation within `dt` plus the timeout, checks it.
    fn exchange(&mut self, msg: Message, dt: Duration) -> Result<(), BackendError> {
        let err = |what: String| BackendError(what);
        let seq = match &msg {
            Message::Observe { seq } | Message::Command { seq, .. } => *seq,
            _ => self.seq,
        };
        let sent = Instant::now();
        send(&mut self.stream, &msg).map_err(|e| err(e.to_string()))?;
        let wait = dt + self.timeout;
        let obs = match receive(&mut self.stream, Some(wait)) {
            Ok(Message::Observation(o)) => o,
            Ok(Message::Error { reason }) => {
                return Err(err(format!("the robot reports: {reason}")));
            }
            Ok(other) => {
                return Err(err(format!(
                    "expected an observation, got `{}`",
                    kind(&other)
                )));
            }
            Err(ProtocolError::Timeout(_)) => {
                return Err(err(format!(
                    "late cycle: no observation within {:.0} ms of command {seq}",
                    wait.as_secs_f64() * 1e3
                )));
            }
            Err(e) => return Err(err(e.to_string())),
        };
        let latency = sent.elapsed().as_secs_f64();
        self.check(&obs, seq)?;
        let now = Instant::now();
        let cycle = self
            .cycle_start
            .map_or(f64::NAN, |t| now.duration_since(t).as_secs_f64());
        self.cycle_start = Some(now);
        self.timing = Some(LinkTiming {
            latency_s: latency,
            cycle_s: cycle,
        });
        for (o, v) in self.q.iter_mut().zip(&obs.q) {
            *o = v.0;
        }
        for (o, v) in self.u.iter_mut().zip(&obs.u) {
            *o = v.0;
        }
        self.force = obs.wrench.map(|w| [w[0].0, w[1].0, w[2].0]);
        self.last = obs;
        Ok(())
    }

    /// An observation is fresh (answers `seq`, later than the previous one), complete, finite
    /// and in range.
    fn check(&self, obs: &Observation, seq: u64) -> Result<(), BackendError> {
        let bad = |what: String| Err(BackendError(format!("bad observation {}: {what}", obs.seq)));
        if obs.seq != seq || obs.stamp_s.0 <= self.last.stamp_s.0 {
            return Err(BackendError(format!(
                "stale observation: seq {} at {:.3} s for command {seq} (the previous one was at {:.3} s)",
                obs.seq, obs.stamp_s.0, self.last.stamp_s.0
            )));
        }
        if obs.q.len() != self.q.len() || obs.u.len() != self.u.len() {
            return bad(format!(
                "{} positions and {} velocities, the robot has n {} and ndof {}",
                obs.q.len(),
                obs.u.len(),
                self.q.len(),
                self.u.len()
            ));
        }
        let wrench = obs.wrench.iter().flatten();
        let fields = [("q", &obs.q[..]), ("u", &obs.u[..])];
        for (name, values) in fields {
            if let Some(i) = values.iter().position(|v| !v.0.is_finite()) {
                return bad(format!("{name}[{i}] is not a finite number"));
            }
        }
        if !obs.stamp_s.0.is_finite() || wrench.clone().any(|v| !v.0.is_finite()) {
            return bad("its time or wrench is not a finite number".into());
        }
        for (i, (&(lo, hi), v)) in self.joint_range.iter().zip(&obs.q).enumerate() {
            if v.0 < lo || v.0 > hi {
                return bad(format!(
                    "q[{i}] = {:.3} rad is out of range [{lo:.3}, {hi:.3}]",
                    v.0
                ));
            }
        }
        for (i, (&max, v)) in self.speed_max.iter().zip(&obs.u).enumerate() {
            if v.0.abs() > max {
                return bad(format!(
                    "u[{i}] = {:.3} is out of range (|u| ≤ {max:.3})",
                    v.0
                ));
            }
        }
        if let Some(w) = &obs.wrench {
            let f = (w[0].0 * w[0].0 + w[1].0 * w[1].0 + w[2].0 * w[2].0).sqrt();
            if f > FORCE_MAX_N {
                return bad(format!("a force of {f:.0} N is out of range"));
            }
        }
        Ok(())
    }

    fn command(&mut self, mode: Mode, values: &[f64], dt: f64) -> Result<(), BackendError> {
        self.seq += 1;
        let msg = Message::Command {
            seq: self.seq,
            mode,
            values: nums(values),
            dt_s: dt,
        };
        self.exchange(msg, Duration::from_secs_f64(dt.max(0.0)))
    }
}

impl Backend for Remote {
    fn name(&self) -> String {
        format!("tcp://{}", self.address)
    }

    fn observe(&mut self, q: &mut [f64]) -> Result<(), BackendError> {
        q.copy_from_slice(&self.q);
        Ok(())
    }

    fn observe_velocity(&mut self, u: &mut [f64]) -> Result<(), BackendError> {
        u.copy_from_slice(&self.u);
        Ok(())
    }

    fn apply(&mut self, u: &[f64], dt: f64) -> Result<(), BackendError> {
        self.command(Mode::Velocity, u, dt)
    }

    fn apply_torque(&mut self, gamma: &[f64], dt: f64) -> Result<(), BackendError> {
        self.command(Mode::Torque, gamma, dt)
    }

    /// Sends `stop` and waits for `stopped` (at least a second: a late observation may come
    /// first).
    fn stop(&mut self) -> Result<(), BackendError> {
        self.seq += 1;
        let seq = self.seq;
        send(&mut self.stream, &Message::Stop { seq }).map_err(|e| BackendError(e.to_string()))?;
        let wait = self.timeout.max(Duration::from_secs(1));
        loop {
            match receive(&mut self.stream, Some(wait)) {
                Ok(Message::Stopped { seq: s }) if s == seq => return Ok(()),
                // A late observation of an earlier cycle may still be on its way.
                Ok(Message::Observation(_)) => continue,
                Ok(Message::Error { reason }) => {
                    return Err(BackendError(format!("the robot reports: {reason}")));
                }
                Ok(other) => {
                    return Err(BackendError(format!(
                        "expected `stopped`, got `{}`",
                        kind(&other)
                    )));
                }
                Err(e) => return Err(BackendError(format!("stop not confirmed: {e}"))),
            }
        }
    }

    fn force(&self) -> Option<[f64; 3]> {
        self.force
    }

    fn link_timing(&self) -> Option<LinkTiming> {
        self.timing
    }

    fn signal(&self, name: &str) -> Option<f64> {
        self.published
            .iter()
            .any(|s| s == name)
            .then(|| self.last.signals.get(name).map_or(f64::NAN, |v| v.0))
    }
}
