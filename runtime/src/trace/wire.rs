//! How the viewers' channels are encoded (`wmm run --encoding`): JSON with JSON-Schema schemas
//! (the default: any MCAP reader decodes them, Foxglove shows them), or the binary encodings
//! the ecosystem's own tools write — Protobuf for Foxglove's schemas (`foxglove.*`, the
//! foxglove crate's own message types and descriptors) and ROS 2's CDR for the ROS messages
//! (`/robot_description`, `/joint_states`), as rosbag2 records them. Rerun decodes only those:
//! it shows a Protobuf trace's `/tf` as transforms and its URDF as the robot. wmm's own
//! per-tick channels (`/wmm/state`, `/wmm/plot`) follow the encoding, in Protobuf with schemas
//! of wmm's own ([`super::proto`]); `/wmm/events` stays JSON in both.

use std::borrow::Cow;

use foxglove::Encode;
use foxglove::messages as fm;
use nalgebra::Isometry3;

/// ROS 2 CDR's encapsulation header: CDR little-endian, no options (as the ROS 2 backend's).
const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// `builtin_interfaces/Time`.
#[derive(serde::Serialize)]
struct Time {
    sec: i32,
    nanosec: u32,
}

/// The viewers' channels' encoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Encoding {
    #[default]
    Json,
    Protobuf,
}

impl Encoding {
    pub const NAMES: [&'static str; 2] = ["json", "protobuf"];

    /// `json` or `protobuf`.
    pub fn parse(s: &str) -> Result<Self, String> {
        match s {
            "json" => Ok(Encoding::Json),
            "protobuf" => Ok(Encoding::Protobuf),
            _ => Err(format!(
                "`{s}` is not an encoding: `protobuf` (the default: Protobuf and ROS 2 CDR, \
                 which Foxglove and Rerun read) or `json`"
            )),
        }
    }
}

/// A channel's schema: its name, the schema's encoding and text, and the messages' encoding.
#[derive(Debug, Clone)]
pub struct Schema {
    pub name: String,
    pub encoding: String,
    pub data: Cow<'static, [u8]>,
    pub message_encoding: String,
}

impl Schema {
    pub(crate) fn json(name: &str, schema: &str) -> Schema {
        Schema {
            name: name.into(),
            encoding: "jsonschema".into(),
            data: Cow::Owned(schema.as_bytes().to_vec()),
            message_encoding: "json".into(),
        }
    }

    fn protobuf<T: Encode>() -> Schema {
        let s = T::get_schema().unwrap_or_else(|| foxglove::Schema::new("", "", Vec::new()));
        Schema {
            name: s.name,
            encoding: s.encoding,
            data: s.data,
            message_encoding: T::get_message_encoding(),
        }
    }

    /// A Protobuf schema of wmm's own: `name`'s `FileDescriptorSet` ([`super::proto`]).
    pub(crate) fn own(name: &str, descriptor: Vec<u8>) -> Schema {
        Schema {
            name: name.into(),
            encoding: "protobuf".into(),
            data: Cow::Owned(descriptor),
            message_encoding: "protobuf".into(),
        }
    }

    fn ros2(name: &str, definition: &'static str) -> Schema {
        Schema {
            name: name.into(),
            encoding: "ros2msg".into(),
            data: Cow::Borrowed(definition.as_bytes()),
            message_encoding: "cdr".into(),
        }
    }

    pub(crate) fn frame_transforms(e: Encoding) -> Schema {
        match e {
            Encoding::Json => Schema::json(
                "foxglove.FrameTransforms",
                super::foxglove::FRAME_TRANSFORMS_SCHEMA,
            ),
            Encoding::Protobuf => Schema::protobuf::<fm::FrameTransforms>(),
        }
    }

    pub(crate) fn scene_update(e: Encoding) -> Schema {
        match e {
            Encoding::Json => {
                Schema::json("foxglove.SceneUpdate", super::foxglove::SCENE_UPDATE_SCHEMA)
            }
            Encoding::Protobuf => Schema::protobuf::<fm::SceneUpdate>(),
        }
    }

    pub(crate) fn log(e: Encoding) -> Schema {
        match e {
            Encoding::Json => Schema::json("foxglove.Log", super::foxglove::LOG_SCHEMA),
            Encoding::Protobuf => Schema::protobuf::<fm::Log>(),
        }
    }

    pub(crate) fn string(e: Encoding) -> Schema {
        match e {
            Encoding::Json => Schema::json("std_msgs/msg/String", super::foxglove::STRING_SCHEMA),
            Encoding::Protobuf => Schema::ros2("std_msgs/msg/String", "string data\n"),
        }
    }

    pub(crate) fn joint_state(e: Encoding) -> Schema {
        match e {
            Encoding::Json => Schema::json(
                "sensor_msgs/msg/JointState",
                super::foxglove::JOINT_STATE_SCHEMA,
            ),
            Encoding::Protobuf => Schema::ros2("sensor_msgs/msg/JointState", JOINT_STATE_MSG),
        }
    }
}

/// `sensor_msgs/msg/JointState`'s definition with its dependencies, as rosbag2 writes it.
const JOINT_STATE_MSG: &str = "std_msgs/Header header
string[] name
float64[] position
float64[] velocity
float64[] effort

================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id

================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
";

fn timestamp(ns: u64) -> fm::Timestamp {
    let sec = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
    fm::Timestamp::new(sec, (ns % 1_000_000_000) as u32)
}

fn pb_err(e: impl std::fmt::Display) -> std::io::Error {
    std::io::Error::other(e.to_string())
}

/// A `foxglove.Log` in Protobuf, into `out` (cleared first).
pub(crate) fn log(
    out: &mut Vec<u8>,
    ns: u64,
    level: i32,
    message: &str,
    file: &str,
) -> std::io::Result<()> {
    out.clear();
    fm::Log {
        timestamp: Some(timestamp(ns)),
        level,
        message: message.into(),
        name: "wmm".into(),
        file: file.into(),
        line: 0,
    }
    .encode(out)
    .map_err(pb_err)
}

/// A `foxglove.SceneUpdate` in Protobuf from its JSON form (the one [`super::foxglove`]
/// builds), into `out` (cleared first).
pub(crate) fn scene_update(
    out: &mut Vec<u8>,
    mut update: serde_json::Value,
) -> std::io::Result<()> {
    out.clear();
    // The SDK reads an enumeration from JSON by its name: a line's type, 0 in the JSON form.
    for e in update["entities"].as_array_mut().into_iter().flatten() {
        for l in e["lines"].as_array_mut().into_iter().flatten() {
            if let Some(k) = l["type"].as_i64() {
                let t = i32::try_from(k)
                    .ok()
                    .and_then(|k| fm::line_primitive::Type::try_from(k).ok())
                    .unwrap_or(fm::line_primitive::Type::LineStrip);
                l["type"] = t.as_str_name().into();
            }
        }
    }
    let update: fm::SceneUpdate = serde_json::from_value(update).map_err(pb_err)?;
    update.encode(out).map_err(pb_err)
}

/// `foxglove.FrameTransforms` in Protobuf, the message kept from tick to tick (its frames'
/// names written once): each tick sets the poses and the stamp.
#[derive(Debug, Clone)]
pub(crate) struct Transforms(fm::FrameTransforms);

impl Transforms {
    pub(crate) fn new(pairs: &[(String, String)]) -> Self {
        Transforms(fm::FrameTransforms {
            transforms: pairs
                .iter()
                .map(|(parent, child)| fm::FrameTransform {
                    timestamp: None,
                    parent_frame_id: parent.clone(),
                    child_frame_id: child.clone(),
                    translation: None,
                    rotation: None,
                })
                .collect(),
        })
    }

    pub(crate) fn write(
        &mut self,
        out: &mut Vec<u8>,
        poses: &[Isometry3<f64>],
        ns: u64,
    ) -> std::io::Result<()> {
        for (t, p) in self.0.transforms.iter_mut().zip(poses) {
            t.timestamp = Some(timestamp(ns));
            let v = p.translation.vector;
            t.translation = Some(fm::Vector3 {
                x: v.x,
                y: v.y,
                z: v.z,
            });
            let r = p.rotation;
            t.rotation = Some(fm::Quaternion {
                x: r.i,
                y: r.j,
                z: r.k,
                w: r.w,
            });
        }
        out.clear();
        self.0.encode(out).map_err(pb_err)
    }
}

#[derive(serde::Serialize)]
struct Text<'a> {
    data: &'a str,
}

#[derive(serde::Serialize)]
struct Header<'a> {
    stamp: Time,
    frame_id: &'a str,
}

#[derive(serde::Serialize)]
struct JointState<'a> {
    header: Header<'a>,
    name: &'a [String],
    position: &'a [f64],
    velocity: &'a [f64],
    effort: &'a [f64],
}

fn cdr<T: serde::Serialize>(out: &mut Vec<u8>, m: &T) -> std::io::Result<()> {
    out.clear();
    out.extend_from_slice(&CDR_LE);
    cdr_encoding::to_writer::<T, byteorder::LittleEndian, _>(&mut *out, m).map_err(pb_err)
}

/// A `std_msgs/msg/String` in CDR, into `out`.
pub(crate) fn string(out: &mut Vec<u8>, text: &str) -> std::io::Result<()> {
    cdr(out, &Text { data: text })
}

/// A `sensor_msgs/msg/JointState` in CDR, into `out`.
pub(crate) fn joint_state(
    out: &mut Vec<u8>,
    ns: u64,
    name: &[String],
    position: &[f64],
    velocity: &[f64],
    effort: &[f64],
) -> std::io::Result<()> {
    let stamp = Time {
        sec: i32::try_from(ns / 1_000_000_000).unwrap_or(i32::MAX),
        nanosec: (ns % 1_000_000_000) as u32,
    };
    cdr(
        out,
        &JointState {
            header: Header {
                stamp,
                frame_id: "",
            },
            name,
            position,
            velocity,
            effort,
        },
    )
}
