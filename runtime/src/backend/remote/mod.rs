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
//! [`serve`] puts any [`Backend`](crate::backend::Backend) (the simulator, for `wmm sim serve`) behind the protocol,
//! with a watchdog that stops the robot when commands stop arriving and a fault injector for
//! tests. [`Remote`] checks every observation (sequence, time, finite values, ranges) and every
//! cycle's timing; a fault is a [`BackendError`](crate::backend::BackendError) with its reason, and the run loop then stops
//! the robot and ends the mission in its fault outcome.

mod client;
mod protocol;
mod serve;

pub use client::{Remote, check_observation};
pub use protocol::{
    MAX_MESSAGE, Message, Mode, Num, Observation, PROTOCOL_VERSION, ProtocolError, decode, encode,
    kind, receive, send,
};
pub use serve::{Faults, HANDSHAKE, Poke, RobotInfo, ServeConfig, ServeReport, SignalStep, serve};
