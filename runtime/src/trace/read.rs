//! Reading a trace back: the metadata, the samples and events, the obstacles of the Foxglove
//! scene, from the bytes of an MCAP file `wmm run` wrote, whole or cut short. The one reader
//! of the CLI's `trace` and `plot` and of the tests.

// Reads what a user or a robot wrote: no index or slice that could be out of range or off a
// character boundary.
#![cfg_attr(not(test), deny(clippy::indexing_slicing, clippy::string_slice))]

use std::collections::BTreeMap;

use super::{
    Event, Sample, foxglove,
    mcap::{EVENTS_TOPIC, STATE_TOPIC},
    metadata::{self, Metadata, RunRecord},
};

/// What a trace file holds, read once.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trace {
    pub metadata: Metadata,
    /// Messages per topic.
    pub counts: BTreeMap<String, usize>,
    pub samples: Vec<Sample>,
    pub events: Vec<Event>,
    /// The obstacles of the Foxglove scene: (x, y, radius), m.
    pub obstacles: Vec<(f64, f64, f64)>,
    /// The boards of the scene seen from above: each the segment its width spans on the
    /// ground (its centre line's ends, world x-y), m.
    pub boards: Vec<((f64, f64), (f64, f64))>,
    /// The platform's footprint in its frame: (centre x, centre y, radius), m.
    pub footprint: Option<(f64, f64, f64)>,
    /// The reading stopped at a broken record (a file cut short): why.
    pub truncated: Option<String>,
    /// How long the run took (the `wmm.run` record; none in a trace cut short or older).
    pub run: Option<RunRecord>,
}

/// Why bytes are not a wmm trace.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NotATrace(pub String);

impl std::fmt::Display for NotATrace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl std::error::Error for NotATrace {}

/// Reads a trace from the bytes of its file. A file cut short (an interrupted run) is read up
/// to its first broken record, which [`Trace::truncated`] describes; a file with nothing
/// readable, or a message that is not what its topic holds, is [`NotATrace`].
// `serde_json::Value`'s indexing gives `Null` for a missing key or index, never a panic.
#[allow(clippy::indexing_slicing)]
pub fn read(bytes: &[u8]) -> Result<Trace, NotATrace> {
    let bad = |why: String| NotATrace(why);
    if !bytes.starts_with(mcap::MAGIC) {
        return Err(bad("it does not start with the MCAP magic bytes".into()));
    }
    let mut trace = Trace::default();
    // The metadata records: the mission's (written first, outside the chunks) and the run's
    // (written last, before the summary).
    let reader = mcap::read::LinearReader::new(bytes).map_err(|e| bad(e.to_string()))?;
    for record in reader {
        match record {
            Ok(mcap::records::Record::Metadata(m)) if m.name == metadata::RECORD => {
                trace.metadata = Metadata::from_map(&m.metadata).map_err(|e| bad(e.to_string()))?;
            }
            Ok(mcap::records::Record::Metadata(m)) if m.name == metadata::RUN_RECORD => {
                trace.run = RunRecord::from_map(&m.metadata);
            }
            Ok(mcap::records::Record::DataEnd(_)) => break,
            Ok(_) => {}
            Err(_) => break,
        }
    }
    // The messages, in file order, up to the end or to a broken record.
    let stream = mcap::MessageStream::new(bytes).map_err(|e| bad(e.to_string()))?;
    for message in stream {
        let message = match message {
            Ok(m) => m,
            Err(e) => {
                trace.truncated = Some(e.to_string());
                break;
            }
        };
        let topic = message.channel.topic.clone();
        *trace.counts.entry(topic.clone()).or_default() += 1;
        match topic.as_str() {
            STATE_TOPIC => {
                let s = state(&message.channel.message_encoding, &message.data)
                    .map_err(|e| bad(format!("a state message is not valid: {e}")))?;
                trace.samples.push(s);
            }
            EVENTS_TOPIC => {
                let e: Event = serde_json::from_slice(&message.data)
                    .map_err(|e| bad(format!("an event message is not valid: {e}")))?;
                trace.events.push(e);
            }
            foxglove::SCENE_TOPIC => {
                // JSON, or Protobuf (`--encoding protobuf`) read into its JSON form.
                let v: serde_json::Value = if message.channel.message_encoding == "protobuf" {
                    use ::foxglove::Decode;
                    ::foxglove::messages::SceneUpdate::decode(message.data.as_ref())
                        .map_err(|e| e.to_string())
                        .and_then(|u| serde_json::to_value(u).map_err(|e| e.to_string()))
                } else {
                    serde_json::from_slice(&message.data).map_err(|e| e.to_string())
                }
                .map_err(|e| bad(format!("a scene message is not valid: {e}")))?;
                for e in v["entities"].as_array().into_iter().flatten() {
                    let id = e["id"].as_str().unwrap_or_default();
                    if id.starts_with("surface/") {
                        trace.boards.extend(
                            e["cubes"]
                                .as_array()
                                .into_iter()
                                .flatten()
                                .filter_map(board_on_ground),
                        );
                    }
                    if id == "robot/platform" {
                        let c = &e["cylinders"][0];
                        let p = &c["pose"]["position"];
                        if let (Some(x), Some(y), Some(d)) =
                            (p["x"].as_f64(), p["y"].as_f64(), c["size"]["x"].as_f64())
                        {
                            trace.footprint = Some((x, y, d / 2.0));
                        }
                    }
                    if !id.starts_with("obstacle/") {
                        continue;
                    }
                    for c in e["cylinders"].as_array().into_iter().flatten() {
                        let p = &c["pose"]["position"];
                        if let (Some(x), Some(y), Some(d)) =
                            (p["x"].as_f64(), p["y"].as_f64(), c["size"]["x"].as_f64())
                        {
                            trace.obstacles.push((x, y, d / 2.0));
                        }
                    }
                }
            }
            _ => {}
        }
    }
    if trace.samples.is_empty()
        && trace.events.is_empty()
        && let Some(why) = trace.truncated.take()
    {
        return Err(bad(why));
    }
    Ok(trace)
}
/// A `/wmm/state` message in its channel's encoding (`json` or `protobuf`).
pub fn state(message_encoding: &str, data: &[u8]) -> Result<Sample, String> {
    if message_encoding == "protobuf" {
        super::proto::read_state(data)
    } else {
        serde_json::from_slice(data).map_err(|e| e.to_string())
    }
}

/// A board's cube of the Foxglove scene (x along its normal, y along its horizontal tangent)
/// seen from above: the segment its width spans, through its centre.
// As in `read`: indexing a `serde_json::Value` cannot panic.
#[allow(clippy::indexing_slicing)]
fn board_on_ground(cube: &serde_json::Value) -> Option<((f64, f64), (f64, f64))> {
    let p = &cube["pose"]["position"];
    let o = &cube["pose"]["orientation"];
    let (x, y) = (p["x"].as_f64()?, p["y"].as_f64()?);
    let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        o["w"].as_f64()?,
        o["x"].as_f64()?,
        o["y"].as_f64()?,
        o["z"].as_f64()?,
    ));
    let half = 0.5 * cube["size"]["y"].as_f64()?;
    let t = q * nalgebra::Vector3::y();
    Some((
        (x - half * t.x, y - half * t.y),
        (x + half * t.x, y + half * t.y),
    ))
}
