//! The ROS 2 messages wmm reads and writes, as serde types in their IDL field order, and their
//! CDR encoding (by `cdr-encoding`): a 4-byte encapsulation header (CDR, little-endian), then
//! the fields aligned from the header's end, as rmw_zenoh and every DDS put them on the wire.

use byteorder::LittleEndian;
use serde::{Deserialize, Serialize, de::DeserializeOwned};

/// The encapsulation header: CDR little-endian (`CDR_LE`), no options.
pub const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// `builtin_interfaces/Time`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    /// Seconds as a ROS time (whole seconds and nanoseconds, rounded to the nanosecond).
    pub fn from_secs(t: f64) -> Self {
        let ns = (t * 1e9).round();
        let sec = (ns / 1e9).floor();
        Time {
            sec: sec as i32,
            nanosec: (ns - sec * 1e9) as u32,
        }
    }

    pub fn secs(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }
}

/// `std_msgs/Header`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

/// `sensor_msgs/JointState`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    pub header: Header,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}

/// `geometry_msgs/Vector3` (and `Point`, the same fields).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `geometry_msgs/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion::yaw(0.0)
    }
}

impl Quaternion {
    /// A rotation by `theta` about z.
    pub fn yaw(theta: f64) -> Self {
        let (s, c) = (0.5 * theta).sin_cos();
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: s,
            w: c,
        }
    }

    /// The rotation's yaw (about z, of the z-y-x Euler angles).
    pub fn to_yaw(&self) -> f64 {
        let (x, y, z, w) = (self.x, self.y, self.z, self.w);
        (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
    }
}

/// `geometry_msgs/Pose`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub position: Vector3,
    pub orientation: Quaternion,
}

/// A 6 × 6 covariance, row-major (`float64[36]`: a fixed array, no length on the wire).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Covariance(pub [f64; 36]);

impl Default for Covariance {
    fn default() -> Self {
        Covariance([0.0; 36])
    }
}

impl Serialize for Covariance {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeTuple;
        let mut t = s.serialize_tuple(36)?;
        for v in &self.0 {
            t.serialize_element(v)?;
        }
        t.end()
    }
}

impl<'de> Deserialize<'de> for Covariance {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visit;
        impl<'de> serde::de::Visitor<'de> for Visit {
            type Value = Covariance;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("36 numbers")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut a: A,
            ) -> Result<Covariance, A::Error> {
                let mut out = [0.0; 36];
                for (k, o) in out.iter_mut().enumerate() {
                    *o = a
                        .next_element()?
                        .ok_or_else(|| serde::de::Error::invalid_length(k, &self))?;
                }
                Ok(Covariance(out))
            }
        }
        d.deserialize_tuple(36, Visit)
    }
}

/// `geometry_msgs/PoseWithCovariance`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    pub pose: Pose,
    pub covariance: Covariance,
}

/// `geometry_msgs/Twist`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    pub linear: Vector3,
    pub angular: Vector3,
}

/// `geometry_msgs/TwistStamped` (what Jazzy's `diff_drive_controller` takes).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistStamped {
    pub header: Header,
    pub twist: Twist,
}

/// `geometry_msgs/TwistWithCovariance`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    pub twist: Twist,
    pub covariance: Covariance,
}

/// `nav_msgs/Odometry`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    pub header: Header,
    pub child_frame_id: String,
    pub pose: PoseWithCovariance,
    pub twist: TwistWithCovariance,
}

/// `geometry_msgs/Wrench`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Wrench {
    pub force: Vector3,
    pub torque: Vector3,
}

/// `geometry_msgs/WrenchStamped`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct WrenchStamped {
    pub header: Header,
    pub wrench: Wrench,
}

/// `std_msgs/MultiArrayDimension`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    pub label: String,
    pub size: u32,
    pub stride: u32,
}

/// `std_msgs/MultiArrayLayout`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiArrayLayout {
    pub dim: Vec<MultiArrayDimension>,
    pub data_offset: u32,
}

/// `std_msgs/Float64MultiArray`: what ros2_control's forward command controllers take.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Float64MultiArray {
    pub layout: MultiArrayLayout,
    pub data: Vec<f64>,
}

/// `std_msgs/Float64`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Float64 {
    pub data: f64,
}

/// `std_msgs/Bool`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Bool {
    pub data: bool,
}

/// The message's CDR bytes with their encapsulation header.
pub fn encode<T: Serialize>(m: &T) -> Vec<u8> {
    let mut out = CDR_LE.to_vec();
    // Writing into a vector fails only on a type serde cannot express in CDR (none here).
    if cdr_encoding::to_writer::<T, LittleEndian, _>(&mut out, m).is_err() {
        out.truncate(CDR_LE.len());
    }
    out
}

/// A message from CDR bytes with their encapsulation header (little- or big-endian CDR); the
/// reason when they are not one.
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, String> {
    let (head, body) = (bytes.get(..4), bytes.get(4..));
    let (Some(head), Some(body)) = (head, body) else {
        return Err(format!(
            "{} bytes: no CDR encapsulation header",
            bytes.len()
        ));
    };
    let decoded = match head.get(..2) {
        Some([0x00, 0x01]) => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        Some([0x00, 0x00]) => cdr_encoding::from_bytes::<T, byteorder::BigEndian>(body),
        _ => return Err(format!("encapsulation {head:02x?}: not plain CDR")),
    };
    decoded.map(|(m, _)| m).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_round_trip_through_cdr() {
        let js = JointState {
            header: Header {
                stamp: Time::from_secs(12.345_678_9),
                frame_id: "base".into(),
            },
            name: vec!["j1".into(), "j2".into()],
            position: vec![0.5, -1.25],
            velocity: vec![0.0, 2.0],
            effort: vec![],
        };
        let bytes = encode(&js);
        assert_eq!(&bytes[..4], &CDR_LE);
        assert_eq!(decode::<JointState>(&bytes), Ok(js));
        let mut odom = Odometry::default();
        odom.pose.pose.orientation = Quaternion::yaw(0.7);
        odom.pose.covariance.0[35] = 0.01;
        let back: Odometry = decode(&encode(&odom)).expect("decodes");
        assert_eq!(back, odom);
        assert!((back.pose.pose.orientation.to_yaw() - 0.7).abs() < 1e-15);
        // A Float64 is the header and 8 bytes (aligned at 0 from the header's end).
        assert_eq!(encode(&Float64 { data: 1.5 }).len(), 12);
        assert_eq!(encode(&Bool { data: true }), vec![0, 1, 0, 0, 1]);
    }

    #[test]
    fn truncated_or_foreign_bytes_are_errors() {
        let bytes = encode(&JointState::default());
        for cut in 0..bytes.len() {
            assert!(decode::<JointState>(&bytes[..cut]).is_err(), "cut at {cut}");
        }
        assert!(decode::<Float64>(&[0x00, 0x07, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8]).is_err());
    }

    #[test]
    fn times_split_into_seconds_and_nanoseconds() {
        let t = Time::from_secs(3.000_000_001);
        assert_eq!((t.sec, t.nanosec), (3, 1));
        assert!((Time::from_secs(7.25).secs() - 7.25).abs() < 1e-12);
    }
}
