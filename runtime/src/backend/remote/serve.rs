//! The server: any backend behind the protocol, with a watchdog that stops the robot when
//! commands stop arriving and a fault injector for tests (`wmm sim serve`).

// Reads what a user or a robot wrote: no index or slice that could be out of range or off a
// character boundary.
#![cfg_attr(not(test), deny(clippy::indexing_slicing, clippy::string_slice))]

use std::{net::TcpStream, time::Duration};

use super::protocol::{
    Message, Mode, Num, Observation, PROTOCOL_VERSION, ProtocolError, kind, nums, receive, send,
};
use crate::{backend::Backend, model::Wmm};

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
    /// The observation carries this value in one of its fields.
    pub poke_at: Option<(u64, Poke)>,
}

/// One value of an observation replaced (an injected fault): a coordinate of q, an input of
/// u, or a coordinate of the odometry's pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Poke {
    Q(usize, f64),
    U(usize, f64),
    Odometry(usize, f64),
}

/// How long a client has to say `hello` once connected: a silent connection holds the robot
/// no longer than this (it held it 5 s).
pub const HANDSHAKE: Duration = Duration::from_secs(1);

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
    match receive(stream, Some(HANDSHAKE)) {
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
            odometry: match q.get(p..p + 3) {
                Some(&[x, y, heading]) => [Num(x), Num(y), Num(heading)],
                _ => [Num(f64::NAN); 3],
            },
            wrench: f.map(|f| [f[0], f[1], f[2], 0.0, 0.0, 0.0].map(Num)),
            signals: info
                .signals
                .iter()
                .map(|s| (s.clone(), Num(signal_at(&config.signals, s, clock))))
                .collect(),
        };
        if applied {
            if faults.nan_at == Some(seq)
                && let Some(q0) = obs.q.first_mut()
            {
                *q0 = Num(f64::NAN);
                faulted = true;
            }
            if faults.out_of_range_at == Some(seq)
                && let Some(q0) = obs.q.first_mut()
            {
                *q0 = Num(q0.0 + 10.0);
                faulted = true;
            }
            if let Some((at, poke)) = faults.poke_at
                && at == seq
            {
                let slot = match poke {
                    Poke::Q(k, v) => obs.q.get_mut(k).map(|x| (x, v)),
                    Poke::U(k, v) => obs.u.get_mut(k).map(|x| (x, v)),
                    Poke::Odometry(k, v) => obs.odometry.get_mut(k).map(|x| (x, v)),
                };
                if let Some((x, v)) = slot {
                    *x = Num(v);
                }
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
