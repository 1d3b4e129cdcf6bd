//! The MCAP trace: `/wmm/state` (one message per tick), `/wmm/events` and `/wmm/log` (the
//! events again as `foxglove.Log`, for a viewer's log panel), plus a `wmm.mission` metadata
//! record; the messages in JSON with JSON-Schema schemas (readable by any MCAP reader) or in
//! Protobuf ([`Encoding`]: `/wmm/events` is JSON in both);
//! with the robot, Foxglove's channels ([`foxglove`]) and each tick's numbers by name on
//! `/wmm/plot` ([`super::named`]).
//! Log times are the run's start on the wall clock (the metadata's `start_unix_ns`; 0 without
//! it) plus the mission time, ns; the messages keep the mission time (`t`, the log's line). Chunks are compressed by zstd unless asked
//! otherwise ([`Compression`]).

use std::{
    collections::BTreeMap,
    io::{Seek, Write},
};

use mcap::{Writer, records::MessageHeader};

use super::{
    Event, Sample, TraceError, TraceSink, foxglove,
    metadata::{Metadata, RunRecord},
    wire::{self, Encoding, Schema},
};
use crate::{files::scene::Scene, model::Wmm};

pub const STATE_TOPIC: &str = "/wmm/state";
pub const EVENTS_TOPIC: &str = "/wmm/events";
/// The events again as `foxglove.Log` messages, for the viewers' log panels.
pub const LOG_TOPIC: &str = "/wmm/log";

const STATE_SCHEMA: &str = r#"{
  "title": "wmm.State",
  "description": "One operational control tick",
  "type": "object",
  "properties": {
    "t": {"type": "number", "description": "mission time, s"},
    "state": {"type": "string", "description": "current state of the mission"},
    "q": {"type": "array", "items": {"type": "number"}, "description": "configuration [q_m, x, y, theta, phi]"},
    "u": {"type": "array", "items": {"type": "number"}, "description": "control inputs [u_m, eta]"},
    "xi": {"type": "array", "items": {"type": "number"}, "description": "tool's operational coordinates: x, y (, z (, yaw | , roll, pitch, yaw)), m and rad"},
    "xi_ref": {"type": "array", "items": {"type": "number"}, "description": "set-point in the same coordinates"},
    "xi_dot_ref": {"type": "array", "items": {"type": "number"}, "description": "set-point rates: velocity, m/s, then angular velocity (world, rad/s) or yaw rate"},
    "error": {"type": "array", "items": {"type": "number"}, "description": "operational error: position, m, then the orientation's rotation vector (world) or the yaw's, rad"},
    "lambda": {"type": "number", "description": "pseudo-inverse damping"},
    "constraint": {"type": "string", "description": "active constraint, empty for none"},
    "blend": {"type": "number", "description": "blend factor beta of a constraint switch, 1 when none"},
    "alpha": {"type": "number", "description": "scale alpha_s of the redundancy term"},
    "scale": {"type": "number", "description": "operational command scale for the actuator limits, 1 when none"},
    "time_scale": {"type": "number", "description": "rate of the trajectory's time, 1 as planned"},
    "force": {"type": "array", "items": {"type": "number"}, "description": "end-effector contact force, world frame, N"},
    "torque": {"type": "array", "items": {"type": "number"}, "description": "actuator torques under torque control, N m (empty otherwise)"},
    "indicators": {"type": "array", "items": {"type": ["number", "null"]}, "description": "each constraint's indicator, in the mission's order, SI units"},
    "latency_s": {"type": ["number", "null"], "description": "a remote robot's link: from the command to its observation, s (null on a local backend)"},
    "cycle_s": {"type": ["number", "null"], "description": "a remote robot's cycle: between two observations' arrivals, s (null on a local backend)"},
    "true_pose": {"type": "array", "items": {"type": "number"}, "description": "simulator's ground truth: the platform's true pose x, y, theta (q holds the estimate); empty on a robot"},
    "force_peak": {"type": "array", "items": {"type": "number"}, "description": "simulator's ground truth: the largest true contact force over the period, sampled at every integration step, world frame, N; empty on a robot"},
    "tip_margin_m": {"type": ["number", "null"], "description": "the zero-moment point's signed distance to the support polygon's edges, m, positive inside (where measured: a guard reads it)"},
    "slip_margin": {"type": ["number", "null"], "description": "the platform's slip margin, min over wheels of 1 - |f_t|/(mu N) (where measured; null without a wheel's mu)"}
  },
  "required": ["t", "state", "q", "u", "xi", "xi_ref", "xi_dot_ref", "error", "lambda", "constraint", "blend", "alpha", "scale", "time_scale", "force", "torque", "indicators"]
}"#;

const EVENT_SCHEMA: &str = r#"{
  "title": "wmm.Event",
  "description": "A state change of the mission executor, with its cause",
  "type": "object",
  "properties": {
    "t": {"type": "number", "description": "mission time, s"},
    "event": {"type": "string", "enum": ["entered", "damping", "ended", "constraint", "saturation", "slow_down", "obstacle"]}
  },
  "required": ["t", "event"]
}"#;

/// How a trace's chunks are compressed (`wmm run --compression`): zstd by default (a fifth of
/// the size, every MCAP reader decodes it), lz4 (faster, larger), or none.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Compression {
    None,
    Lz4,
    #[default]
    Zstd,
}

impl Compression {
    pub const NAMES: [&'static str; 3] = ["none", "lz4", "zstd"];

    /// `none`, `lz4` or `zstd`.
    pub fn parse(s: &str) -> Result<Self, String> {
        match s {
            "none" => Ok(Compression::None),
            "lz4" => Ok(Compression::Lz4),
            "zstd" => Ok(Compression::Zstd),
            _ => Err(format!(
                "`{s}` is not a compression: `zstd` (the default), `lz4` or `none`"
            )),
        }
    }

    fn mcap(self) -> Option<mcap::Compression> {
        match self {
            Compression::None => None,
            Compression::Lz4 => Some(mcap::Compression::Lz4),
            Compression::Zstd => Some(mcap::Compression::Zstd),
        }
    }
}

/// Writes a trace to any `Write + Seek` (a file, or a `Cursor` in tests), on the calling thread
/// or, [`McapTrace::in_background`], on a thread of its own.
pub struct McapTrace<W: Write + Seek> {
    out: Out<W>,
    /// The viewers' channels' encoding.
    encoding: Encoding,
    /// Starts the writing thread at the first tick, when asked for ([`McapTrace::in_background`]).
    spawn: Option<Spawn<W>>,
    state: u16,
    events: u16,
    log: u16,
    /// The mission file, the log messages' `file`.
    mission_file: String,
    /// The run's start on the wall clock, ns since the Unix epoch (0 without one): a message
    /// at mission time t is logged at this plus t.
    epoch_ns: u64,
    sequence: u32,
    /// The messages' bytes so far, and the cap ([`McapTrace::with_cap`]).
    written: u64,
    cap: Option<u64>,
    /// Foxglove's channels, when the robot was given ([`McapTrace::with_robot`]).
    foxglove: Option<Foxglove>,
    /// The mission's constraints (the metadata's), for `/wmm/plot`'s names.
    constraints: Vec<String>,
    /// `/wmm/plot`, when the robot was given: its channel and writer.
    plot: Option<(u16, super::named::Named)>,
    /// The state message's encoding, reused from tick to tick.
    buffer: Vec<u8>,
}

/// What the Foxglove channels need: the robot and its description (the TF tree at each
/// sample's q) and the channel ids.
struct Foxglove {
    model: Wmm,
    description: crate::files::description::Description,
    /// `/tf`'s (parent, child) pairs: `odom → ` the platform's link, the moving joints', the
    /// set-point's; and their poses, reused from tick to tick.
    pairs: Vec<(String, String)>,
    poses: Vec<nalgebra::Isometry3<f64>>,
    /// `/tf` in Protobuf, kept from tick to tick (None: JSON).
    protobuf: Option<wire::Transforms>,
    /// The moving joints, indices into the description's.
    moving: Vec<usize>,
    frames: Vec<nalgebra::Isometry3<f64>>,
    tf: u16,
    /// The `/tf` message's encoding, reused from tick to tick.
    buffer: Vec<u8>,
    joints: foxglove::JointStates,
    joint_states: u16,
}

/// Moves the writer to its thread ([`spawn`], where `W: Send + 'static` is known).
type Spawn<W> = fn(Writer<W>) -> Result<Background, TraceError>;

/// Where the messages go: to the MCAP writer on this thread, or in batches to the thread that
/// owns it (chunking and compressing them while the control loop goes on).
enum Out<W: Write + Seek> {
    Here(Box<Writer<W>>),
    Background(Background),
    /// Finished.
    Gone,
}

/// The messages since the last hand-over: their bytes end to end, each one's header and end.
#[derive(Default)]
struct Batch {
    data: Vec<u8>,
    headers: Vec<(MessageHeader, usize)>,
}

/// A batch is handed over once it holds this many bytes: a few hundred ticks' messages.
const BATCH_BYTES: usize = 256 << 10;

enum Op {
    Batch(Batch),
    Metadata(mcap::records::Metadata),
}

/// The writing thread: batches go to it, emptied ones come back to be filled again (a tick
/// allocates nothing), and its end tells whether the file was written.
struct Background {
    to: std::sync::mpsc::SyncSender<Op>,
    back: std::sync::mpsc::Receiver<Batch>,
    batch: Batch,
    thread: Option<std::thread::JoinHandle<Result<(), TraceError>>>,
}

impl Background {
    /// Hands `op` over; Err with the thread's own error if it stopped.
    fn send(&mut self, op: Op) -> Result<(), TraceError> {
        if self.to.send(op).is_ok() {
            return Ok(());
        }
        Err(self
            .join()
            .err()
            .unwrap_or_else(|| TraceError("the trace's writing thread ended early".into())))
    }

    fn flush(&mut self) -> Result<(), TraceError> {
        if self.batch.headers.is_empty() {
            return Ok(());
        }
        let next = self.back.try_recv().unwrap_or_default();
        let full = std::mem::replace(&mut self.batch, next);
        self.send(Op::Batch(full))
    }

    /// Waits for the thread: the file is complete when it returns Ok.
    fn join(&mut self) -> Result<(), TraceError> {
        match self.thread.take().map(std::thread::JoinHandle::join) {
            Some(Ok(done)) => done,
            Some(Err(_)) => Err(TraceError("the trace's writing thread panicked".into())),
            None => Err(TraceError("the trace's writing thread ended early".into())),
        }
    }
}

/// Moves `writer` to a thread of its own, which writes the batches it is given, then the
/// summary and footer when the sender is dropped.
fn spawn<W: Write + Seek + Send + 'static>(
    mut writer: Writer<W>,
) -> Result<Background, TraceError> {
    // Two batches in flight: the control loop waits only when the thread is two behind.
    let (to, from) = std::sync::mpsc::sync_channel::<Op>(2);
    let (give_back, back) = std::sync::mpsc::sync_channel::<Batch>(3);
    let thread = std::thread::Builder::new()
        .name("wmm-trace".into())
        .spawn(move || {
            for op in from {
                match op {
                    Op::Batch(mut batch) => {
                        let mut start = 0;
                        for (header, end) in &batch.headers {
                            let data = batch.data.get(start..*end).unwrap_or_default();
                            writer.write_to_known_channel(header, data).map_err(err)?;
                            start = *end;
                        }
                        batch.data.clear();
                        batch.headers.clear();
                        let _ = give_back.try_send(batch);
                    }
                    Op::Metadata(m) => writer.write_metadata(&m).map_err(err)?,
                }
            }
            writer.finish().map_err(err)?;
            Ok(())
        })
        .map_err(|e| TraceError(format!("could not start the trace's writing thread: {e}")))?;
    Ok(Background {
        to,
        back,
        batch: Batch::default(),
        thread: Some(thread),
    })
}

impl<W: Write + Seek> Drop for McapTrace<W> {
    /// A trace dropped unfinished (a run that stopped on an error) is finished all the same:
    /// its thread is waited for, so that the file keeps what was recorded.
    fn drop(&mut self) {
        if let Out::Background(b) = &mut self.out {
            let _ = b.flush();
        }
        let out = std::mem::replace(&mut self.out, Out::Gone);
        if let Out::Background(mut b) = out {
            drop(b.to);
            let _ = b.thread.take().map(std::thread::JoinHandle::join);
        }
    }
}

impl<W: Write + Seek> std::fmt::Debug for McapTrace<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapTrace")
            .field("sequence", &self.sequence)
            .finish()
    }
}

/// The error with its causes: the mcap crate's "I/O error from writing" says which I/O error.
fn err(e: impl std::error::Error) -> TraceError {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        text.push_str(": ");
        text.push_str(&c.to_string());
        cause = c.source();
    }
    TraceError(text)
}

/// A channel on `topic` with `schema`; its id.
fn channel<W: Write + Seek>(
    writer: &mut Writer<W>,
    schema: &Schema,
    topic: &str,
) -> Result<u16, TraceError> {
    let id = writer
        .add_schema(&schema.name, &schema.encoding, &schema.data)
        .map_err(err)?;
    writer
        .add_channel(id, topic, &schema.message_encoding, &BTreeMap::new())
        .map_err(err)
}

impl<W: Write + Seek> McapTrace<W> {
    /// Starts a trace, its chunks compressed by zstd; `metadata` (mission, robot, backend,
    /// seed, tool version, ...) goes into the `wmm.mission` metadata record.
    pub fn new(out: W, metadata: &Metadata) -> Result<Self, TraceError> {
        Self::compressed(out, metadata, Compression::default())
    }

    /// [`McapTrace::new`] with its chunks compressed by `compression` (on the writing thread,
    /// one chunk at a time: zstd's workers would not split a 1 MB chunk, and a run's trace is
    /// the same bytes on every machine).
    pub fn compressed(
        out: W,
        metadata: &Metadata,
        compression: Compression,
    ) -> Result<Self, TraceError> {
        Self::encoded(out, metadata, compression, Encoding::Json)
    }

    /// [`McapTrace::compressed`] with the viewers' channels (Foxglove's, the ROS messages) in
    /// `encoding` ([`wire`]).
    pub fn encoded(
        out: W,
        metadata: &Metadata,
        compression: Compression,
        encoding: Encoding,
    ) -> Result<Self, TraceError> {
        let mut writer = mcap::WriteOptions::new()
            .compression(compression.mcap())
            .compression_threads(0)
            // zstd's level 1: push_slide's trace to 18 % of its size (its default level 3:
            // 21 %, and 1.3× the time).
            .compression_level(1)
            .create(out)
            .map_err(err)?;
        let state_schema = match encoding {
            Encoding::Json => Schema::json("wmm.State", STATE_SCHEMA),
            Encoding::Protobuf => Schema::own("wmm.State", super::proto::state_schema()),
        };
        let state = channel(&mut writer, &state_schema, STATE_TOPIC)?;
        let events = channel(
            &mut writer,
            &Schema::json("wmm.Event", EVENT_SCHEMA),
            EVENTS_TOPIC,
        )?;
        let log = channel(&mut writer, &Schema::log(encoding), LOG_TOPIC)?;
        writer
            .write_metadata(&mcap::records::Metadata {
                name: super::metadata::RECORD.into(),
                metadata: metadata.to_map(),
            })
            .map_err(err)?;
        Ok(McapTrace {
            out: Out::Here(Box::new(writer)),
            encoding,
            spawn: None,
            state,
            events,
            log,
            mission_file: metadata.mission_file.clone(),
            epoch_ns: metadata.start_unix_ns.unwrap_or(0),
            sequence: 0,
            written: 0,
            cap: None,
            foxglove: None,
            constraints: metadata.constraints.clone(),
            plot: None,
            buffer: Vec::new(),
        })
    }

    /// Adds Foxglove's channels for `model` among `scene`: its URDF (`/robot_description`),
    /// its TF tree (`/tf`, `/tf_static`), the scene (`/scene`) and the joint states
    /// (`/joint_states`): the trace then opens and animates in Foxglove's 3D panel.
    pub fn with_robot(self, model: &Wmm, scene: Option<&Scene>) -> Result<Self, TraceError> {
        let description = crate::files::description::describe(model).map_err(TraceError)?;
        self.with_description(model, scene, description, &[])
    }

    /// [`McapTrace::with_robot`] with `description` (the model's, its meshes perhaps
    /// packaged beside the trace: [`crate::files::meshes::package`]), each of `assets` also
    /// attached to the file (named by its copy's URL, so that the trace alone carries them).
    pub fn with_description(
        mut self,
        model: &Wmm,
        scene: Option<&Scene>,
        description: crate::files::description::Description,
        assets: &[crate::files::meshes::Asset],
    ) -> Result<Self, TraceError> {
        let (e, epoch) = (self.encoding, self.epoch_ns);
        for a in assets {
            let data = std::fs::read(&a.copy).map_err(|e| {
                TraceError(format!("cannot read the mesh `{}`: {e}", a.copy.display()))
            })?;
            self.here()?
                .attach(&mcap::Attachment {
                    log_time: epoch,
                    create_time: epoch,
                    name: a.url.clone(),
                    media_type: crate::files::meshes::media_type(&a.copy).to_string(),
                    data: data.into(),
                })
                .map_err(err)?;
        }
        let urdf = channel(
            self.here()?,
            &Schema::string(e),
            foxglove::ROBOT_DESCRIPTION_TOPIC,
        )?;
        let mut data = Vec::new();
        match e {
            Encoding::Json => {
                serde_json::to_writer(&mut data, &serde_json::json!({"data": description.urdf}))
                    .map_err(err)?;
            }
            Encoding::Protobuf => wire::string(&mut data, &description.urdf).map_err(err)?,
        }
        self.write(urdf, 0.0, &data)?;
        let tf_static = channel(
            self.here()?,
            &Schema::frame_transforms(e),
            foxglove::TF_STATIC_TOPIC,
        )?;
        let (fixed, moving): (Vec<usize>, Vec<usize>) =
            (0..description.joints.len()).partition(|&k| description.joints[k].is_static());
        let pair = |k: usize| {
            let j = &description.joints[k];
            (j.parent.clone(), j.child.clone())
        };
        let home = &model.home;
        let statics: Vec<(String, String)> = fixed.iter().map(|&k| pair(k)).collect();
        let poses: Vec<_> = fixed
            .iter()
            .map(|&k| description.joints[k].at(model, home))
            .collect();
        let start = self.log_time(0.0);
        match e {
            Encoding::Json => {
                foxglove::write_frame_transforms(&mut data, &statics, &poses, start)
                    .map_err(err)?;
            }
            Encoding::Protobuf => wire::Transforms::new(&statics)
                .write(&mut data, &poses, start)
                .map_err(err)?,
        }
        self.write(tf_static, 0.0, &data)?;
        let tf = channel(
            self.here()?,
            &Schema::frame_transforms(e),
            foxglove::TF_TOPIC,
        )?;
        let world = foxglove::WORLD_FRAME.to_string();
        let mut pairs = vec![(world.clone(), description.root.clone())];
        pairs.extend(moving.iter().map(|&k| pair(k)));
        pairs.push((world, foxglove::SET_POINT_FRAME.to_string()));
        let scene_channel = channel(
            self.here()?,
            &Schema::scene_update(e),
            foxglove::SCENE_TOPIC,
        )?;
        // One scene message: the boards and obstacles, then the robot's entities.
        let mut update = foxglove::static_scene(scene, start);
        if let (Some(all), serde_json::Value::Array(robot)) = (
            update["entities"].as_array_mut(),
            foxglove::robot_scene(model, &description.frames, start)["entities"].take(),
        ) {
            all.extend(robot);
        }
        match e {
            Encoding::Json => {
                data.clear();
                serde_json::to_writer(&mut data, &update).map_err(err)?;
            }
            Encoding::Protobuf => wire::scene_update(&mut data, update).map_err(err)?,
        }
        self.write(scene_channel, 0.0, &data)?;
        let joint_states = channel(
            self.here()?,
            &Schema::joint_state(e),
            foxglove::JOINT_STATES_TOPIC,
        )?;
        let named = super::named::Named::new(
            self.constraints.clone(),
            crate::dynamics::actuators(model)
                .into_iter()
                .map(|a| a.name)
                .collect(),
        );
        let plot_schema = match e {
            Encoding::Json => Schema::json("wmm.Plot", &named.schema()),
            Encoding::Protobuf => Schema::own("wmm.Plot", named.protobuf_schema()),
        };
        let plot = channel(self.here()?, &plot_schema, super::named::PLOT_TOPIC)?;
        self.plot = Some((plot, named));
        self.foxglove = Some(Foxglove {
            protobuf: (e == Encoding::Protobuf).then(|| wire::Transforms::new(&pairs)),
            poses: vec![nalgebra::Isometry3::identity(); pairs.len()],
            pairs,
            moving,
            description,
            frames: vec![nalgebra::Isometry3::identity(); model.n_frames()],
            model: model.clone(),
            tf,
            buffer: Vec::new(),
            joints: foxglove::JointStates::new(model),
            joint_states,
        });
        Ok(self)
    }

    /// Writes on a thread of its own from the first tick on: the chunks' compression then
    /// costs the control loop nothing but a hand-over every few hundred ticks (the bytes are
    /// the same as on the calling thread).
    pub fn in_background(mut self) -> Self
    where
        W: Send + 'static,
    {
        self.spawn = Some(spawn::<W>);
        self
    }

    /// The writer, before the first tick (the channels are all added by then).
    fn here(&mut self) -> Result<&mut Writer<W>, TraceError> {
        match &mut self.out {
            Out::Here(w) => Ok(w),
            _ => Err(TraceError("a channel added after the first tick".into())),
        }
    }

    /// Starts the writing thread if asked for and not yet started.
    fn start(&mut self) -> Result<(), TraceError> {
        if let Some(spawn) = self.spawn.take()
            && let Out::Here(_) = self.out
            && let Out::Here(w) = std::mem::replace(&mut self.out, Out::Gone)
        {
            self.out = Out::Background(spawn(*w)?);
        }
        Ok(())
    }

    /// Caps the messages at `bytes`: past it, writing fails with a message that says so (the
    /// run then stops the robot, and the file, finished, keeps what was recorded).
    pub fn with_cap(mut self, bytes: u64) -> Self {
        self.cap = Some(bytes);
        self
    }

    /// The log time of mission time `t`, ns: the run's start on the wall clock plus `t`.
    fn log_time(&self, t: f64) -> u64 {
        self.epoch_ns
            .saturating_add((t.max(0.0) * 1e9).round() as u64)
    }

    fn write(&mut self, channel_id: u16, t: f64, data: &[u8]) -> Result<(), TraceError> {
        self.written += data.len() as u64;
        if let Some(cap) = self.cap
            && self.written > cap
        {
            return Err(TraceError(format!(
                "it reached its size cap of {} MB at t = {t:.3} s: the run was stopped there \
                 (raise the cap with --max-trace-mb, or bound the mission's time)",
                cap / 1_000_000
            )));
        }
        let time = self.log_time(t);
        self.sequence += 1;
        let header = MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: time,
            publish_time: time,
        };
        match &mut self.out {
            Out::Here(w) => w.write_to_known_channel(&header, data).map_err(err),
            Out::Background(b) => {
                b.batch.data.extend_from_slice(data);
                b.batch.headers.push((header, b.batch.data.len()));
                if b.batch.data.len() >= BATCH_BYTES {
                    b.flush()?;
                }
                Ok(())
            }
            Out::Gone => Err(TraceError("the trace was already finished".into())),
        }
    }

    /// Writes the summary and footer; the file is complete after this.
    pub fn finish(mut self) -> Result<(), TraceError> {
        match std::mem::replace(&mut self.out, Out::Gone) {
            Out::Here(mut w) => w.finish().map(drop).map_err(err),
            Out::Background(mut b) => {
                b.flush()?;
                // The thread writes the summary and footer once the sender is gone.
                let Background { to, mut thread, .. } = b;
                drop(to);
                match thread.take().map(std::thread::JoinHandle::join) {
                    Some(Ok(done)) => done,
                    _ => Err(TraceError("the trace's writing thread panicked".into())),
                }
            }
            Out::Gone => Ok(()),
        }
    }

    /// [`McapTrace::finish`] after the `wmm.run` metadata record of how long the run took.
    pub fn finish_with(mut self, run: &RunRecord) -> Result<(), TraceError> {
        let record = mcap::records::Metadata {
            name: super::metadata::RUN_RECORD.into(),
            metadata: run.to_map(),
        };
        match &mut self.out {
            Out::Here(w) => w.write_metadata(&record).map_err(err)?,
            Out::Background(b) => {
                b.flush()?;
                b.send(Op::Metadata(record))?;
            }
            Out::Gone => {}
        }
        self.finish()
    }
}

impl<W: Write + Seek> TraceSink for McapTrace<W> {
    fn event(&mut self, event: &Event) -> Result<(), TraceError> {
        self.start()?;
        let data = serde_json::to_vec(event).map_err(err)?;
        self.write(self.events, event.t, &data)?;
        let (ns, line) = (self.log_time(event.t), super::timeline::event_line(event));
        let mut data = Vec::new();
        match self.encoding {
            Encoding::Json => {
                let log = serde_json::json!({
                    "timestamp": foxglove::stamp(ns),
                    "level": log_level(event) as u8,
                    "message": line.trim(),
                    "name": "wmm",
                    "file": self.mission_file,
                    "line": 0,
                });
                serde_json::to_writer(&mut data, &log).map_err(err)?;
            }
            Encoding::Protobuf => wire::log(
                &mut data,
                ns,
                log_level(event) as i32,
                line.trim(),
                &self.mission_file,
            )
            .map_err(err)?,
        }
        self.write(self.log, event.t, &data)
    }

    fn sample(&mut self, sample: &Sample) -> Result<(), TraceError> {
        self.start()?;
        let ns = self.log_time(sample.t);
        // Encoded into the reused buffer: a tick allocates nothing here.
        let mut data = std::mem::take(&mut self.buffer);
        data.clear();
        let encoded = match self.encoding {
            Encoding::Json => serde_json::to_writer(&mut data, sample).map_err(err),
            Encoding::Protobuf => {
                super::proto::write_state(&mut data, sample);
                Ok(())
            }
        };
        let written = encoded.and_then(|()| self.write(self.state, sample.t, &data));
        self.buffer = data;
        written?;
        if let Some(fg) = &mut self.foxglove
            && sample.q.len() == fg.model.n()
        {
            // The platform, each moving joint, the set-point: its coordinates as the space has
            // them (the tool's height in the plane; its orientation where the space controls
            // none).
            let (model, q) = (&fg.model, &sample.q);
            let last = fg.poses.len() - 1;
            fg.poses[0] = model.platform_pose(q);
            for (pose, &k) in fg.poses[1..last].iter_mut().zip(&fg.moving) {
                *pose = fg.description.joints[k].at(model, q);
            }
            model.frames(q, &mut fg.frames);
            let tool = fg.frames[fg.frames.len() - 1];
            fg.poses[last] = crate::model::coordinates::space_of(sample.xi_ref.len())
                .map_or(tool, |op| {
                    crate::model::coordinates::frame_of(op, &sample.xi_ref, &tool)
                });
            let mut tf = std::mem::take(&mut fg.buffer);
            let encoded = match &mut fg.protobuf {
                None => {
                    foxglove::write_frame_transforms(&mut tf, &fg.pairs, &fg.poses, ns).map_err(err)
                }
                Some(pb) => pb.write(&mut tf, &fg.poses, ns).map_err(err),
            };
            let tf_id = fg.tf;
            let written = encoded.and_then(|()| self.write(tf_id, sample.t, &tf));
            if let Some(fg) = &mut self.foxglove {
                fg.buffer = tf;
            }
            written?;
        }
        if let Some((id, named)) = &mut self.plot {
            let id = *id;
            // The state's buffer, its message written.
            let mut data = std::mem::take(&mut self.buffer);
            let encoded = match self.encoding {
                Encoding::Json => named.write(&mut data, sample).map_err(err),
                Encoding::Protobuf => {
                    named.write_protobuf(&mut data, sample);
                    Ok(())
                }
            };
            let written = encoded.and_then(|()| self.write(id, sample.t, &data));
            self.buffer = data;
            written?;
        }
        if let Some(fg) = &mut self.foxglove {
            let mut js = std::mem::take(&mut fg.buffer);
            let encoded = if self.encoding == Encoding::Protobuf {
                fg.joints
                    .fill(&fg.model, &sample.q, &sample.u, &sample.torque);
                let [position, velocity, effort] = fg.joints.values();
                wire::joint_state(&mut js, ns, fg.joints.names(), position, velocity, effort)
                    .map_err(err)
            } else {
                fg.joints
                    .write(&mut js, &fg.model, &sample.q, &sample.u, &sample.torque, ns)
                    .map_err(err)
            };
            let id = fg.joint_states;
            let written = encoded.and_then(|()| self.write(id, sample.t, &js));
            if let Some(fg) = &mut self.foxglove {
                fg.buffer = js;
            }
            written?;
        }
        Ok(())
    }
}

/// `foxglove.Log`'s levels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogLevel {
    Info = 2,
    Warning = 3,
    Error = 4,
}

/// An event's level in a log panel: a fault or a collision is an error; a run that did not
/// succeed, and the start of a limit's episode (saturation, the safety layer, a slow-down,
/// damping near a singularity, a steering singularity), a warning; the rest — states
/// entered, constraint switches, obstacles seen, episodes' ends — information.
pub fn log_level(e: &Event) -> LogLevel {
    use super::{EventKind as K, RunOutcome as O};
    match &e.kind {
        K::Fault { .. }
        | K::Collision { .. }
        | K::Ended {
            outcome: O::Fault, ..
        } => LogLevel::Error,
        K::Ended {
            outcome: O::Failure | O::TimedOut | O::Interrupted,
            ..
        } => LogLevel::Warning,
        K::Saturation { active: true, .. }
        | K::Safety { active: true, .. }
        | K::SlowDown { active: true, .. }
        | K::Damping { active: true, .. }
        | K::Steering { active: true, .. } => LogLevel::Warning,
        _ => LogLevel::Info,
    }
}
