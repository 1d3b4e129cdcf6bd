//! The client: [`Remote`], the backend the run loop drives over the protocol, checking every
//! observation and timing every cycle.

// Reads what a user or a robot wrote: no index or slice that could be out of range or off a
// character boundary.
#![cfg_attr(not(test), deny(clippy::indexing_slicing, clippy::string_slice))]

use std::{
    collections::BTreeMap,
    net::TcpStream,
    time::{Duration, Instant},
};

use super::protocol::{
    Message, Mode, Num, Observation, PROTOCOL_VERSION, ProtocolError, kind, nums, receive, send,
};
use crate::{
    backend::{Backend, BackendError, LinkTiming, guard::Guard},
    model::Wmm,
};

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
    /// The observation being checked, as numbers (swapped into `q`, `u` once it passes: no
    /// allocation per cycle).
    seen_q: Vec<f64>,
    seen_u: Vec<f64>,
    force: Option<[f64; 3]>,
    /// The ranges every observation is checked against.
    guard: Guard,
    timing: Option<LinkTiming>,
    cycle_start: Option<Instant>,
    /// The signals the server publishes (its `welcome`).
    published: Vec<String>,
}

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
            seen_q: vec![0.0; model.n()],
            seen_u: vec![0.0; model.ndof()],
            force: None,
            guard: Guard::new(model),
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
        std::mem::swap(&mut self.q, &mut self.seen_q);
        std::mem::swap(&mut self.u, &mut self.seen_u);
        self.force = obs.wrench.map(|w| [w[0].0, w[1].0, w[2].0]);
        self.last = obs;
        Ok(())
    }

    /// An observation is fresh, complete, finite and in range ([`check_observation`]); its q
    /// and u are left in `seen_q`, `seen_u`.
    fn check(&mut self, obs: &Observation, seq: u64) -> Result<(), BackendError> {
        check_observation(
            &self.guard,
            obs,
            (seq, self.last.stamp_s.0),
            &mut self.seen_q,
            &mut self.seen_u,
        )
        .map_err(BackendError)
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
        // Bounded as a whole: a robot that keeps sending observations does not hold it.
        let wait = self.timeout.max(Duration::from_secs(1));
        let deadline = Instant::now() + wait;
        let late = || {
            BackendError(format!(
                "stop not confirmed within {:.0} ms",
                wait.as_secs_f64() * 1e3
            ))
        };
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(late());
            }
            match receive(&mut self.stream, Some(left)) {
                Err(ProtocolError::Timeout(_)) => return Err(late()),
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

/// Whether an observation can be used: it answers command `seq` and is later than the previous
/// one (at `last_stamp` s), has the robot's numbers of positions and velocities (`q.len()`,
/// `u.len()`), and every value is finite and within `guard`'s ranges. Its q and u are left in
/// `q` and `u`. The reason otherwise.
pub fn check_observation(
    guard: &Guard,
    obs: &Observation,
    (seq, last_stamp): (u64, f64),
    q: &mut [f64],
    u: &mut [f64],
) -> Result<(), String> {
    let bad = |what: String| Err(format!("bad observation {}: {what}", obs.seq));
    if obs.seq != seq || obs.stamp_s.0 <= last_stamp {
        return Err(format!(
            "stale observation: seq {} at {:.3} s for command {seq} (the previous one was at {last_stamp:.3} s)",
            obs.seq, obs.stamp_s.0
        ));
    }
    if obs.q.len() != q.len() || obs.u.len() != u.len() {
        return bad(format!(
            "{} positions and {} velocities, the robot has n {} and ndof {}",
            obs.q.len(),
            obs.u.len(),
            q.len(),
            u.len()
        ));
    }
    if !obs.stamp_s.0.is_finite() {
        return bad("its time is not a finite number".into());
    }
    for (o, v) in q.iter_mut().zip(&obs.q) {
        *o = v.0;
    }
    for (o, v) in u.iter_mut().zip(&obs.u) {
        *o = v.0;
    }
    guard
        .configuration(q, None)
        .and_then(|()| guard.velocity(u))
        .and_then(|()| guard.odometry(&obs.odometry.map(|v| v.0)))
        .and_then(|()| obs.wrench.map_or(Ok(()), |w| guard.wrench(&w.map(|v| v.0))))
        .or_else(bad)
}
