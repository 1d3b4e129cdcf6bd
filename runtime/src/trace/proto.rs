//! wmm's own per-tick channels in Protobuf (`--encoding protobuf`, the default): `/wmm/state`
//! as `wmm.State` (a fixed schema, [`STATE_FIELDS`]) and `/wmm/plot` as `wmm.Plot` (its schema
//! written per mission: the constraints' and the actuators' names are its fields,
//! [`super::named`]). A double takes 9 bytes where JSON spends 20 on its digits, and no number
//! is formatted: the trace to compress is 40 % smaller, and written in less time.
//!
//! The schemas are `FileDescriptorSet`s (proto2: every singular field has presence, so a
//! coordinate a mission does not have is absent, not 0), built here with prost-types; the
//! messages are written field by field into a reused buffer with prost's encoding functions (a
//! tick allocates nothing), and `/wmm/state` is read back by [`read_state`]. A NaN is a NaN in
//! Protobuf (JSON writes `null`).

use prost::{
    Message,
    encoding::{self, WireType},
};
use prost_types::{
    DescriptorProto, FieldDescriptorProto, FieldOptions, FileDescriptorProto, FileDescriptorSet,
    field_descriptor_proto::{Label, Type},
};

use super::Sample;

/// A field's type in the schemas here.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Double,
    /// `repeated double`, packed.
    Doubles,
    String,
    Int32,
    /// A message of the file, by its name (`Coordinates`, ...).
    Message(&'static str),
}

/// The package of wmm's messages: `wmm.State`, `wmm.Plot`.
const PACKAGE: &str = "wmm";

/// `wmm.State`'s fields: the [`Sample`]'s, by the same names, numbered in this order.
pub const STATE_FIELDS: [(&str, Kind); 23] = [
    ("t", Kind::Double),
    ("state", Kind::String),
    ("q", Kind::Doubles),
    ("u", Kind::Doubles),
    ("xi", Kind::Doubles),
    ("xi_ref", Kind::Doubles),
    ("xi_dot_ref", Kind::Doubles),
    ("error", Kind::Doubles),
    ("lambda", Kind::Double),
    ("constraint", Kind::String),
    ("blend", Kind::Double),
    ("alpha", Kind::Double),
    ("scale", Kind::Double),
    ("time_scale", Kind::Double),
    ("force", Kind::Doubles),
    ("torque", Kind::Doubles),
    ("indicators", Kind::Doubles),
    ("latency_s", Kind::Double),
    ("cycle_s", Kind::Double),
    ("true_pose", Kind::Doubles),
    ("force_peak", Kind::Doubles),
    ("tip_margin_m", Kind::Double),
    ("slip_margin", Kind::Double),
];

/// A message's descriptor: its fields numbered from 1 in the order given.
pub fn message<'a>(
    name: &str,
    fields: impl IntoIterator<Item = (&'a str, Kind)>,
) -> DescriptorProto {
    DescriptorProto {
        name: Some(name.into()),
        field: fields
            .into_iter()
            .zip(1..)
            .map(|((field, kind), number)| {
                let (t, repeated) = match kind {
                    Kind::Double => (Type::Double, false),
                    Kind::Doubles => (Type::Double, true),
                    Kind::String => (Type::String, false),
                    Kind::Int32 => (Type::Int32, false),
                    Kind::Message(_) => (Type::Message, false),
                };
                FieldDescriptorProto {
                    name: Some(field.into()),
                    number: Some(number),
                    label: Some(if repeated {
                        Label::Repeated
                    } else {
                        Label::Optional
                    } as i32),
                    r#type: Some(t as i32),
                    type_name: match kind {
                        Kind::Message(m) => Some(format!(".{PACKAGE}.{m}")),
                        _ => None,
                    },
                    options: repeated.then(|| FieldOptions {
                        packed: Some(true),
                        ..Default::default()
                    }),
                    ..Default::default()
                }
            })
            .collect(),
        ..Default::default()
    }
}

/// A `FileDescriptorSet` of one proto2 file, `wmm/NAME.proto`, holding `messages`: a Protobuf
/// schema's bytes as MCAP carries them.
pub fn file_descriptor_set(name: &str, messages: Vec<DescriptorProto>) -> Vec<u8> {
    FileDescriptorSet {
        file: vec![FileDescriptorProto {
            name: Some(format!("wmm/{name}.proto")),
            package: Some(PACKAGE.into()),
            message_type: messages,
            syntax: Some("proto2".into()),
            ..Default::default()
        }],
    }
    .encode_to_vec()
}

/// `wmm.State`'s schema.
pub fn state_schema() -> Vec<u8> {
    file_descriptor_set("state", vec![message("State", STATE_FIELDS)])
}

/// A double field.
pub fn double(tag: u32, x: f64, out: &mut Vec<u8>) {
    encoding::double::encode(tag, &x, out);
}

/// A string field.
pub fn string(tag: u32, s: &str, out: &mut Vec<u8>) {
    encoding::encode_key(tag, WireType::LengthDelimited, out);
    encoding::encode_varint(s.len() as u64, out);
    out.extend_from_slice(s.as_bytes());
}

/// A packed `repeated double` field (nothing when empty).
pub fn doubles(tag: u32, xs: &[f64], out: &mut Vec<u8>) {
    encoding::double::encode_packed(tag, xs, out);
}

/// A message field's key and length; its `len` bytes follow.
pub fn nested(tag: u32, len: usize, out: &mut Vec<u8>) {
    encoding::encode_key(tag, WireType::LengthDelimited, out);
    encoding::encode_varint(len as u64, out);
}

/// The bytes of a double field.
pub const fn double_len(tag: u32) -> usize {
    encoding::key_len(tag) + 8
}

/// The `wmm.State` message of `s`, into `out` (cleared first): allocates nothing once `out` has
/// grown to a message's size.
pub fn write_state(out: &mut Vec<u8>, s: &Sample) {
    out.clear();
    double(1, s.t, out);
    string(2, &s.state, out);
    doubles(3, &s.q, out);
    doubles(4, &s.u, out);
    doubles(5, &s.xi, out);
    doubles(6, &s.xi_ref, out);
    doubles(7, &s.xi_dot_ref, out);
    doubles(8, &s.error, out);
    double(9, s.lambda, out);
    string(10, &s.constraint, out);
    double(11, s.blend, out);
    double(12, s.alpha, out);
    double(13, s.scale, out);
    double(14, s.time_scale, out);
    doubles(15, &s.force, out);
    doubles(16, &s.torque, out);
    doubles(17, &s.indicators, out);
    double(18, s.latency_s, out);
    double(19, s.cycle_s, out);
    doubles(20, &s.true_pose, out);
    doubles(21, &s.force_peak, out);
    if let Some(m) = s.tip_margin_m {
        double(22, m, out);
    }
    if let Some(m) = s.slip_margin {
        double(23, m, out);
    }
}

/// `wmm.State` as it is read back (the numbers of [`STATE_FIELDS`]).
#[derive(Clone, PartialEq, Message)]
struct State {
    #[prost(double, tag = "1")]
    t: f64,
    #[prost(string, tag = "2")]
    state: String,
    #[prost(double, repeated, tag = "3")]
    q: Vec<f64>,
    #[prost(double, repeated, tag = "4")]
    u: Vec<f64>,
    #[prost(double, repeated, tag = "5")]
    xi: Vec<f64>,
    #[prost(double, repeated, tag = "6")]
    xi_ref: Vec<f64>,
    #[prost(double, repeated, tag = "7")]
    xi_dot_ref: Vec<f64>,
    #[prost(double, repeated, tag = "8")]
    error: Vec<f64>,
    #[prost(double, tag = "9")]
    lambda: f64,
    #[prost(string, tag = "10")]
    constraint: String,
    #[prost(double, tag = "11")]
    blend: f64,
    #[prost(double, tag = "12")]
    alpha: f64,
    #[prost(double, tag = "13")]
    scale: f64,
    #[prost(double, tag = "14")]
    time_scale: f64,
    #[prost(double, repeated, tag = "15")]
    force: Vec<f64>,
    #[prost(double, repeated, tag = "16")]
    torque: Vec<f64>,
    #[prost(double, repeated, tag = "17")]
    indicators: Vec<f64>,
    #[prost(double, optional, tag = "18")]
    latency_s: Option<f64>,
    #[prost(double, optional, tag = "19")]
    cycle_s: Option<f64>,
    #[prost(double, repeated, tag = "20")]
    true_pose: Vec<f64>,
    #[prost(double, repeated, tag = "21")]
    force_peak: Vec<f64>,
    #[prost(double, optional, tag = "22")]
    tip_margin_m: Option<f64>,
    #[prost(double, optional, tag = "23")]
    slip_margin: Option<f64>,
}

/// A `wmm.State` message read back; Err says what is wrong with its bytes (a force that is not
/// three numbers included).
pub fn read_state(data: &[u8]) -> Result<Sample, String> {
    let m = State::decode(data).map_err(|e| e.to_string())?;
    let force: [f64; 3] = m
        .force
        .try_into()
        .map_err(|f: Vec<f64>| format!("its force has {} components, not 3", f.len()))?;
    Ok(Sample {
        t: m.t,
        state: m.state,
        q: m.q,
        u: m.u,
        xi: m.xi,
        xi_ref: m.xi_ref,
        xi_dot_ref: m.xi_dot_ref,
        error: m.error,
        lambda: m.lambda,
        constraint: m.constraint,
        blend: m.blend,
        alpha: m.alpha,
        scale: m.scale,
        time_scale: m.time_scale,
        force,
        torque: m.torque,
        indicators: m.indicators,
        latency_s: m.latency_s.unwrap_or(f64::NAN),
        cycle_s: m.cycle_s.unwrap_or(f64::NAN),
        true_pose: m.true_pose,
        force_peak: m.force_peak,
        // As from JSON, which writes a NaN `null`: a NaN margin (the slip margin of a robot
        // without a wheel's μ) reads back absent.
        tip_margin_m: m.tip_margin_m.filter(|m| !m.is_nan()),
        slip_margin: m.slip_margin.filter(|m| !m.is_nan()),
    })
}

/// `names` made Protobuf field names (letters, digits and `_`, not starting with a digit), each
/// once: what a plot panel's message path names them by (`shoulder-lift` is `shoulder_lift`).
pub fn field_names(names: &[String]) -> Vec<String> {
    let mut out: Vec<String> = Vec::with_capacity(names.len());
    for name in names {
        let mut f: String = name
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
            .collect();
        if f.is_empty() || f.starts_with(|c: char| c.is_ascii_digit()) {
            f.insert(0, '_');
        }
        let base = f.clone();
        let mut k = 2;
        while out.contains(&f) {
            f = format!("{base}_{k}");
            k += 1;
        }
        out.push(f);
    }
    out
}

/// Decodes a message by its schema into the JSON wmm writes for it (the test of every
/// Protobuf channel of wmm's own against its JSON twin; a reader independent of the writers
/// above: it knows only the wire format and the descriptor).
#[cfg(test)]
pub(crate) fn to_json(set: &[u8], message: &str, data: &[u8]) -> Result<serde_json::Value, String> {
    let set = FileDescriptorSet::decode(set).map_err(|e| e.to_string())?;
    decode_by(set.file.first().ok_or("no file")?, message, data)
}

#[cfg(test)]
fn decode_by(
    file: &FileDescriptorProto,
    message: &str,
    mut data: &[u8],
) -> Result<serde_json::Value, String> {
    use prost::bytes::Buf;
    let d = file
        .message_type
        .iter()
        .find(|m| m.name() == message)
        .ok_or(format!("no message {message}"))?;
    let num = |x: f64| {
        serde_json::Number::from_f64(x).map_or(serde_json::Value::Null, serde_json::Value::Number)
    };
    let varint = |data: &mut &[u8]| encoding::decode_varint(data).map_err(|e| e.to_string());
    let mut out = serde_json::Map::new();
    while data.has_remaining() {
        let (tag, wire) = encoding::decode_key(&mut data).map_err(|e| e.to_string())?;
        let f = d
            .field
            .iter()
            .find(|f| i64::from(f.number()) == i64::from(tag))
            .ok_or(format!("{message}: no field {tag}"))?;
        let value = match (f.r#type(), wire) {
            (Type::Double, WireType::SixtyFourBit) if data.len() >= 8 => num(data.get_f64_le()),
            (Type::Int32, WireType::Varint) => serde_json::Value::from(varint(&mut data)?),
            (Type::Double | Type::String | Type::Message, WireType::LengthDelimited) => {
                let len = usize::try_from(varint(&mut data)?).map_err(|e| e.to_string())?;
                if len > data.len() {
                    return Err(format!("{message}.{}: {len} bytes past the end", f.name()));
                }
                let (body, rest) = data.split_at(len);
                data = rest;
                match f.r#type() {
                    Type::Double if len % 8 == 0 => serde_json::Value::Array(
                        body.chunks_exact(8)
                            .map(|c| num(f64::from_le_bytes(c.try_into().unwrap_or_default())))
                            .collect(),
                    ),
                    Type::String => serde_json::Value::from(
                        std::str::from_utf8(body).map_err(|e| e.to_string())?,
                    ),
                    Type::Message => {
                        decode_by(file, f.type_name().trim_start_matches(".wmm."), body)?
                    }
                    _ => return Err(format!("{message}.{}: {len} bytes", f.name())),
                }
            }
            (t, w) => return Err(format!("{message}.{}: {t:?} as {w:?}", f.name())),
        };
        out.insert(f.name().to_string(), value);
    }
    Ok(serde_json::Value::Object(out))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(k: usize) -> Sample {
        let x = k as f64;
        Sample {
            t: 0.01 * x,
            state: format!("task{k}"),
            q: (0..7).map(|i| (i as f64 + x).sin()).collect(),
            u: vec![0.1 * x, -0.2, f64::INFINITY],
            xi: vec![1.0, 2.0, 3.0 + x],
            xi_ref: vec![1.0, 2.0, 3.5],
            xi_dot_ref: vec![0.0, -0.0, 1e-300],
            error: vec![f64::MIN_POSITIVE, -1e12, 0.5],
            lambda: if k % 2 == 0 { 0.0 } else { 0.01 },
            constraint: if k % 3 == 0 {
                String::new()
            } else {
                "avoid".into()
            },
            blend: 0.25,
            alpha: 1.0,
            scale: 0.9,
            time_scale: 1.0,
            force: [0.0, -1.5, 3.25],
            torque: if k % 2 == 0 { vec![] } else { vec![1.0, 2.0] },
            indicators: vec![f64::NAN, 0.3],
            latency_s: if k % 2 == 0 { f64::NAN } else { 0.004 },
            cycle_s: f64::NAN,
            true_pose: vec![0.1, 0.2, 0.3],
            force_peak: vec![],
            tip_margin_m: (k % 2 == 1).then_some(if k % 4 == 1 { 0.12 } else { f64::NAN }),
            slip_margin: (k % 3 == 1).then_some(if k % 6 == 1 { 0.5 } else { f64::NAN }),
        }
    }

    /// As JSON writes it (NaN and ∞ `null`), for comparing two samples NaN for NaN.
    fn json(s: &Sample) -> serde_json::Value {
        serde_json::to_value(s).expect("a sample serialises")
    }

    #[test]
    fn a_state_reads_back_as_written() {
        let mut buf = Vec::new();
        for k in 0..12 {
            let s = sample(k);
            write_state(&mut buf, &s);
            let back = read_state(&buf).expect("reads back");
            // As the same sample reads back from JSON (a NaN margin absent there too).
            let via_json: Sample = serde_json::from_value(json(&s)).expect("JSON reads back");
            assert_eq!(json(&back), json(&via_json), "sample {k}");
            // Bit for bit where JSON cannot tell: the infinity, -0.
            assert_eq!(back.u[2], f64::INFINITY);
            assert!(back.xi_dot_ref[1].is_sign_negative());
        }
    }

    #[test]
    fn a_state_decoded_by_its_schema_alone_is_its_json() {
        // Every field the writer writes is the schema's field of that name and type: decoded
        // by the descriptor, the message is the sample's JSON (the schema's numbers agree with
        // the writer's).
        let schema = state_schema();
        let mut buf = Vec::new();
        for k in 0..12 {
            let s = sample(k);
            write_state(&mut buf, &s);
            let decoded = to_json(&schema, "State", &buf).expect("decodes");
            let mut expected = json(&s);
            // Empty arrays are no field at all in Protobuf.
            if let Some(o) = expected.as_object_mut() {
                o.retain(|_, v| v.as_array().is_none_or(|a| !a.is_empty()));
            }
            assert_eq!(decoded, expected, "sample {k}");
        }
    }

    #[test]
    fn a_state_with_a_broken_force_or_cut_short_is_an_error() {
        let mut buf = Vec::new();
        let mut s = sample(1);
        write_state(&mut buf, &s);
        for cut in [3, buf.len() / 2, buf.len() - 1] {
            assert!(read_state(&buf[..cut]).is_err(), "cut at {cut}");
        }
        s.force = [1.0; 3];
        write_state(&mut buf, &s);
        doubles(15, &[2.0], &mut buf);
        let e = read_state(&buf).expect_err("four components");
        assert!(e.contains("4 components"), "{e}");
    }

    #[test]
    fn bytes_that_are_not_a_state_are_an_error_never_a_panic() {
        let mut buf = Vec::new();
        write_state(&mut buf, &sample(1));
        // A cheap LCG: every byte of a valid message set to random values, and random cuts.
        let mut x: u64 = 0x2545_f491_4f6c_dd1d;
        let mut next = || {
            x = x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
            (x >> 33) as usize
        };
        let mut errors = 0;
        for _ in 0..20_000 {
            let mut bad = buf.clone();
            for _ in 0..1 + next() % 4 {
                let at = next() % bad.len();
                bad[at] = next() as u8;
            }
            bad.truncate(next() % (bad.len() + 1));
            errors += usize::from(read_state(&bad).is_err());
        }
        assert!(errors > 1_000, "{errors} of 20 000 broken messages refused");
    }

    #[test]
    fn names_become_field_names_each_once() {
        let names: Vec<String> = ["shoulder-lift", "2nd", "a.b", "a_b", "", "elbow"]
            .map(String::from)
            .into();
        assert_eq!(
            field_names(&names),
            ["shoulder_lift", "_2nd", "a_b", "a_b_2", "_", "elbow"]
        );
    }
}
