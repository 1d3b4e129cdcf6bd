//! The protocol's messages and framing: a 4-byte big-endian length and a JSON object; numbers
//! that JSON cannot hold travel as `null` (NaN).

// Reads what a user or a robot wrote: no index or slice that could be out of range or off a
// character boundary.
#![cfg_attr(not(test), deny(clippy::indexing_slicing, clippy::string_slice))]

use std::{
    collections::BTreeMap,
    io::{ErrorKind, Read, Write},
    net::TcpStream,
    time::{Duration, Instant},
};

use serde::{Deserialize, Deserializer, Serialize, Serializer};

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

pub(super) fn nums(v: &[f64]) -> Vec<Num> {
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

pub(super) fn io_error(e: &std::io::Error, timeout: Option<Duration>) -> ProtocolError {
    match e.kind() {
        ErrorKind::WouldBlock | ErrorKind::TimedOut => {
            ProtocolError::Timeout(timeout.unwrap_or_default())
        }
        ErrorKind::UnexpectedEof => ProtocolError::Closed("the peer closed the connection".into()),
        _ => ProtocolError::Closed(e.to_string()),
    }
}

/// One message as a frame: its length, 4 bytes big-endian, then its JSON.
pub fn encode(msg: &Message) -> Result<Vec<u8>, ProtocolError> {
    let body = serde_json::to_vec(msg).map_err(|e| ProtocolError::Malformed(e.to_string()))?;
    if body.len() > MAX_MESSAGE {
        return Err(ProtocolError::Oversized(body.len()));
    }
    let mut frame = Vec::with_capacity(4 + body.len());
    frame.extend_from_slice(&(body.len() as u32).to_be_bytes());
    frame.extend_from_slice(&body);
    Ok(frame)
}

/// The message of one whole frame (what [`receive`] reads, as bytes): a length that is not the
/// body's, or beyond [`MAX_MESSAGE`], or a body that is not a message, is an error.
pub fn decode(frame: &[u8]) -> Result<Message, ProtocolError> {
    let Some((len, body)) = frame.split_first_chunk::<4>() else {
        return Err(ProtocolError::Malformed(format!(
            "a frame of {} bytes has no 4-byte length",
            frame.len()
        )));
    };
    let n = frame_length(*len)?;
    if n != body.len() {
        return Err(ProtocolError::Malformed(format!(
            "the length says {n} bytes, the body has {}",
            body.len()
        )));
    }
    decode_body(body)
}

/// The body length a frame's 4 bytes announce, if acceptable.
fn frame_length(len: [u8; 4]) -> Result<usize, ProtocolError> {
    let n = u32::from_be_bytes(len) as usize;
    if n == 0 || n > MAX_MESSAGE {
        return Err(ProtocolError::Oversized(n));
    }
    Ok(n)
}

fn decode_body(body: &[u8]) -> Result<Message, ProtocolError> {
    serde_json::from_slice(body).map_err(|e| ProtocolError::Malformed(e.to_string()))
}

/// Writes one frame.
pub fn send(stream: &mut TcpStream, msg: &Message) -> Result<(), ProtocolError> {
    let frame = encode(msg)?;
    stream
        .write_all(&frame)
        .and_then(|()| stream.flush())
        .map_err(|e| io_error(&e, None))
}

/// Reads one frame, waiting at most `timeout` (`None`: forever) for the whole of it: a peer
/// that trickles its bytes is late when the frame is, not at its first silent gap.
pub fn receive(
    stream: &mut TcpStream,
    timeout: Option<Duration>,
) -> Result<Message, ProtocolError> {
    let deadline = timeout.map(|t| (Instant::now() + t, t));
    let mut len = [0u8; 4];
    read_by(stream, &mut len, deadline)?;
    let n = frame_length(len)?;
    let mut body = vec![0u8; n];
    read_by(stream, &mut body, deadline)?;
    decode_body(&body)
}

/// Fills `buf` from `stream` before `deadline` (the instant, and the budget it was set from;
/// None: no limit).
fn read_by(
    stream: &mut TcpStream,
    buf: &mut [u8],
    deadline: Option<(Instant, Duration)>,
) -> Result<(), ProtocolError> {
    let mut filled = 0;
    while filled < buf.len() {
        let wait = match deadline {
            None => None,
            Some((at, budget)) => {
                let left = at.saturating_duration_since(Instant::now());
                if left.is_zero() {
                    return Err(ProtocolError::Timeout(budget));
                }
                Some(left)
            }
        };
        stream
            .set_read_timeout(wait)
            .map_err(|e| ProtocolError::Closed(e.to_string()))?;
        let Some(rest) = buf.get_mut(filled..) else {
            return Ok(());
        };
        match stream.read(rest) {
            Ok(0) => {
                return Err(ProtocolError::Closed(
                    "the peer closed the connection".into(),
                ));
            }
            Ok(k) => filled += k,
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => return Err(io_error(&e, deadline.map(|(_, b)| b))),
        }
    }
    Ok(())
}

/// The name of a message's `type`.
pub fn kind(m: &Message) -> &'static str {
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
