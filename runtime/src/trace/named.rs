//! `/wmm/plot`: each tick's numbers by name, for a viewer's plot panel (Foxglove's message
//! path `/wmm/plot.constraints.avoid.indicator`, `/wmm/plot.torque.shoulder`): the operational
//! set-point, tool, error and rates by coordinate, each constraint's indicator and its weight
//! β in the blend, α_s, the command and time scales, the damping, the contact force and the
//! actuators' torques by actuator. `/wmm/state` keeps the arrays as the core has them.
//!
//! The schema names every field (the constraints' and actuators' names included), so that a
//! plot panel offers them; a number JSON cannot hold (∞, NaN) is `null`.

use std::io::Write;

use super::{Sample, proto};

pub const PLOT_TOPIC: &str = "/wmm/plot";

/// The names of a point's coordinates with `n` of them (x, y (, z (, yaw | , roll, pitch,
/// yaw))), of its error's (a rotation vector's rx, ry, rz under `pose`) and of its rates'.
fn coordinate_names(n: usize) -> [&'static [&'static str]; 3] {
    match n {
        2 => [&["x", "y"], &["x", "y"], &["vx", "vy"]],
        3 => [&["x", "y", "z"], &["x", "y", "z"], &["vx", "vy", "vz"]],
        4 => [
            &["x", "y", "z", "yaw"],
            &["x", "y", "z", "yaw"],
            &["vx", "vy", "vz", "yaw_rate"],
        ],
        _ => [
            &["x", "y", "z", "roll", "pitch", "yaw"],
            &["x", "y", "z", "rx", "ry", "rz"],
            &["vx", "vy", "vz", "wx", "wy", "wz"],
        ],
    }
}

/// Writes the `/wmm/plot` messages: the names fixed at the start, the blend's outgoing
/// constraint followed from tick to tick.
#[derive(Debug)]
pub struct Named {
    constraints: Vec<String>,
    actuators: Vec<String>,
    /// The constraint active before the current one, while the blend to it lasts.
    outgoing: Option<usize>,
    active: Option<usize>,
    /// The last tick's time and tool position, for the tool's velocity.
    last: Option<(f64, [f64; 3])>,
}

impl Named {
    /// For a mission with `constraints` (its order) on a robot whose actuators are
    /// `actuators` (the order of a sample's torques).
    pub fn new(constraints: Vec<String>, actuators: Vec<String>) -> Self {
        Named {
            constraints,
            actuators,
            outgoing: None,
            active: None,
            last: None,
        }
    }

    /// The JSON schema: every field by name.
    pub fn schema(&self) -> String {
        let number = r#"{"type": ["number", "null"]}"#;
        let object = |names: &mut dyn Iterator<Item = &str>, description: &str| {
            let fields: Vec<String> = names.map(|n| format!("{n:?}: {number}")).collect();
            format!(
                r#"{{"type": "object", "description": {description:?}, "properties": {{{}}}}}"#,
                fields.join(", ")
            )
        };
        let (coords, errors, rates) = (COORDINATES, ERRORS, RATES);
        let constraint = format!(
            r#"{{"type": "object", "properties": {{"indicator": {number}, "beta": {number}, "active": {{"type": "integer"}}}}}}"#
        );
        let constraints: Vec<String> = self
            .constraints
            .iter()
            .map(|c| format!("{c:?}: {constraint}"))
            .collect();
        format!(
            r#"{{
  "title": "wmm.Plot",
  "description": "One control tick's numbers by name, for plots",
  "type": "object",
  "properties": {{
    "t": {{"type": "number", "description": "mission time, s"}},
    "state": {{"type": "string"}},
    "set_point": {},
    "tool": {},
    "error": {},
    "set_point_rate": {},
    "tool_velocity": {},
    "constraints": {{"type": "object", "description": "each constraint's indicator (SI units), its weight beta in the blend (1 active, 0 not, between while a switch blends) and whether it is the active one", "properties": {{{}}}}},
    "blend": {{"type": "number", "description": "blend factor beta of a constraint switch, 1 when none"}},
    "alpha_s": {{"type": "number", "description": "scale of the redundancy term for the actuator limits"}},
    "command_scale": {{"type": "number", "description": "operational command scale for the actuator limits, 1 when none"}},
    "time_scale": {{"type": "number", "description": "rate of the trajectory's time, 1 as planned"}},
    "damping": {{"type": "number", "description": "damping lambda of the pseudo-inverse"}},
    "force": {},
    "torque": {}
  }}
}}"#,
            object(&mut coords.into_iter(), "operational set-point, m and rad"),
            object(
                &mut coords.into_iter(),
                "tool's operational coordinates, m and rad"
            ),
            object(
                &mut errors.into_iter(),
                "operational error: m, then the orientation's rotation vector or the yaw's, rad"
            ),
            object(
                &mut rates.into_iter(),
                "set-point rates: m/s, then angular velocity or yaw rate, rad/s"
            ),
            object(
                &mut VELOCITY.into_iter(),
                "tool's velocity over the tick, m/s"
            ),
            constraints.join(", "),
            object(
                &mut FORCE.into_iter(),
                "contact force on the end-effector, world frame, N"
            ),
            object(
                &mut self.actuators.iter().map(String::as_str),
                "actuator torques under torque control, N m or N"
            ),
        )
    }

    /// This tick's derived numbers: the tool's velocity since the last tick and the active
    /// constraint; follows the blend's outgoing constraint.
    fn advance(&mut self, s: &Sample) -> ([f64; 3], Option<usize>) {
        let p = [0, 1, 2].map(|k| s.xi.get(k).copied().unwrap_or(f64::NAN));
        let v = match self.last {
            Some((t, q)) if s.t > t => [0, 1, 2].map(|k| (p[k] - q[k]) / (s.t - t)),
            _ => [f64::NAN; 3],
        };
        self.last = Some((s.t, p));
        let active = self.constraints.iter().position(|c| *c == s.constraint);
        if active != self.active {
            self.outgoing = self.active;
            self.active = active;
        }
        if s.blend >= 1.0 {
            self.outgoing = None;
        }
        (v, active)
    }

    /// Constraint `k`'s weight in the blend: β to the active constraint, 1 − β to the one it
    /// replaces, 0 to the others.
    fn beta(&self, k: usize, active: Option<usize>, blend: f64) -> f64 {
        if Some(k) == active {
            blend.clamp(0.0, 1.0)
        } else if Some(k) == self.outgoing {
            1.0 - blend.clamp(0.0, 1.0)
        } else {
            0.0
        }
    }

    /// The message of `sample` in JSON, into `out` (cleared first); allocates nothing once
    /// `out` has grown to a message's size.
    pub fn write(&mut self, out: &mut Vec<u8>, sample: &Sample) -> std::io::Result<()> {
        out.clear();
        let s = sample;
        let [coords, errors, rates] = coordinate_names(s.xi_ref.len().max(s.xi.len()));
        let (v, active) = self.advance(s);
        write!(out, r#"{{"t":"#)?;
        number(out, s.t)?;
        out.extend_from_slice(br#","state":"#);
        serde_json::to_writer(&mut *out, &s.state)?;
        fields(out, "set_point", coords, &s.xi_ref)?;
        fields(out, "tool", coords, &s.xi)?;
        fields(out, "error", errors, &s.error)?;
        fields(out, "set_point_rate", rates, &s.xi_dot_ref)?;
        fields(out, "tool_velocity", &VELOCITY, &v[..s.xi.len().min(3)])?;
        out.extend_from_slice(br#","constraints":{"#);
        for (k, name) in self.constraints.iter().enumerate() {
            if k > 0 {
                out.push(b',');
            }
            serde_json::to_writer(&mut *out, name)?;
            out.extend_from_slice(br#":{"indicator":"#);
            number(out, s.indicators.get(k).copied().unwrap_or(f64::NAN))?;
            out.extend_from_slice(br#","beta":"#);
            number(out, self.beta(k, active, s.blend))?;
            write!(out, r#","active":{}}}"#, u8::from(Some(k) == active))?;
        }
        out.push(b'}');
        for (name, x) in scalars(s) {
            write!(out, r#","{name}":"#)?;
            number(out, x)?;
        }
        fields(out, "force", &FORCE, &force(s))?;
        out.extend_from_slice(br#","torque":{"#);
        for (k, (name, x)) in self.actuators.iter().zip(&s.torque).enumerate() {
            if k > 0 {
                out.push(b',');
            }
            serde_json::to_writer(&mut *out, name)?;
            out.push(b':');
            number(out, *x)?;
        }
        out.extend_from_slice(b"}}");
        Ok(())
    }

    /// The Protobuf schema ([`proto`]): `wmm.Plot` with the JSON's fields and names (the
    /// constraints' and actuators' made field names: [`proto::field_names`]).
    pub fn protobuf_schema(&self) -> Vec<u8> {
        use proto::Kind::{self, Double, Int32, Message};
        let doubles = |names: &'static [&'static str]| names.iter().map(|&n| (n, Double));
        let constraints = proto::field_names(&self.constraints);
        let actuators = proto::field_names(&self.actuators);
        proto::file_descriptor_set(
            "plot",
            vec![
                proto::message(
                    "Plot",
                    [
                        ("t", Double),
                        ("state", Kind::String),
                        ("set_point", Message("Coordinates")),
                        ("tool", Message("Coordinates")),
                        ("error", Message("Error")),
                        ("set_point_rate", Message("Rates")),
                        ("tool_velocity", Message("Velocity")),
                        ("constraints", Message("Constraints")),
                    ]
                    .into_iter()
                    .chain(SCALARS.map(|n| (n, Double)))
                    .chain([("force", Message("Force")), ("torque", Message("Torque"))]),
                ),
                proto::message("Coordinates", doubles(&COORDINATES)),
                proto::message("Error", doubles(&ERRORS)),
                proto::message("Rates", doubles(&RATES)),
                proto::message("Velocity", doubles(&VELOCITY)),
                proto::message("Force", doubles(&FORCE)),
                proto::message(
                    "Constraint",
                    [("indicator", Double), ("beta", Double), ("active", Int32)],
                ),
                proto::message(
                    "Constraints",
                    constraints
                        .iter()
                        .map(|c| (c.as_str(), Message("Constraint"))),
                ),
                proto::message("Torque", actuators.iter().map(|a| (a.as_str(), Double))),
            ],
        )
    }

    /// The message of `sample` in Protobuf, into `out` (cleared first); allocates nothing once
    /// `out` has grown to a message's size.
    pub fn write_protobuf(&mut self, out: &mut Vec<u8>, sample: &Sample) {
        out.clear();
        let s = sample;
        let [coords, errors, rates] = coordinate_names(s.xi_ref.len().max(s.xi.len()));
        let (v, active) = self.advance(s);
        proto::double(1, s.t, out);
        proto::string(2, &s.state, out);
        doubles_by_name(out, 3, &COORDINATES, coords, &s.xi_ref);
        doubles_by_name(out, 4, &COORDINATES, coords, &s.xi);
        doubles_by_name(out, 5, &ERRORS, errors, &s.error);
        doubles_by_name(out, 6, &RATES, rates, &s.xi_dot_ref);
        doubles_by_name(out, 7, &VELOCITY, &VELOCITY, &v[..s.xi.len().min(3)]);
        // A constraint: its indicator, β and whether it is active (1 + 1 length byte each).
        const CONSTRAINT: usize = proto::double_len(1) + proto::double_len(2) + 2;
        let n = self.constraints.len();
        let len = (1..=n as u32)
            .map(|k| prost::encoding::key_len(k) + 1 + CONSTRAINT)
            .sum();
        proto::nested(8, len, out);
        for (k, tag) in (0..n).zip(1..) {
            proto::nested(tag, CONSTRAINT, out);
            proto::double(1, s.indicators.get(k).copied().unwrap_or(f64::NAN), out);
            proto::double(2, self.beta(k, active, s.blend), out);
            prost::encoding::encode_key(3, prost::encoding::WireType::Varint, out);
            out.push(u8::from(Some(k) == active));
        }
        for ((_, x), tag) in scalars(s).into_iter().zip(9..) {
            proto::double(tag, x, out);
        }
        doubles_by_name(out, 14, &FORCE, &FORCE, &force(s));
        let torques = self.actuators.len().min(s.torque.len());
        let len = (1..=torques as u32).map(proto::double_len).sum();
        proto::nested(15, len, out);
        for (x, tag) in s.torque.iter().take(torques).zip(1..) {
            proto::double(tag, *x, out);
        }
    }
}

/// The fields of the messages by name (a Protobuf field's number is its place here, from 1):
/// the operational coordinates, errors and rates of every space, the tool's velocity, the
/// force, the tick's scalars.
const COORDINATES: [&str; 6] = ["x", "y", "z", "roll", "pitch", "yaw"];
const ERRORS: [&str; 7] = ["x", "y", "z", "rx", "ry", "rz", "yaw"];
const RATES: [&str; 7] = ["vx", "vy", "vz", "wx", "wy", "wz", "yaw_rate"];
const VELOCITY: [&str; 3] = ["vx", "vy", "vz"];
const FORCE: [&str; 4] = ["x", "y", "z", "norm"];
const SCALARS: [&str; 5] = ["blend", "alpha_s", "command_scale", "time_scale", "damping"];

fn scalars(s: &Sample) -> [(&'static str, f64); 5] {
    let x = [s.blend, s.alpha, s.scale, s.time_scale, s.lambda];
    [0, 1, 2, 3, 4].map(|k| (SCALARS[k], x[k]))
}

/// The contact force and its norm.
fn force(s: &Sample) -> [f64; 4] {
    let f = s.force;
    [
        f[0],
        f[1],
        f[2],
        (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt(),
    ]
}

/// Message field `tag` holding `values` by their `names`, each numbered by its place in `all`.
fn doubles_by_name(out: &mut Vec<u8>, tag: u32, all: &[&str], names: &[&str], values: &[f64]) {
    let number = |name: &str| {
        all.iter()
            .position(|a| *a == name)
            .map_or(0, |k| k as u32 + 1)
    };
    let len = names
        .iter()
        .zip(values)
        .map(|(n, _)| proto::double_len(number(n)))
        .sum();
    proto::nested(tag, len, out);
    for (name, x) in names.iter().zip(values) {
        proto::double(number(name), *x, out);
    }
}

/// A number, `null` where JSON has none.
fn number(out: &mut Vec<u8>, x: f64) -> std::io::Result<()> {
    if x.is_finite() {
        serde_json::to_writer(out, &x)?;
    } else {
        out.extend_from_slice(b"null");
    }
    Ok(())
}

/// `,"key":{"name":value,...}` for the names and values both have.
fn fields(out: &mut Vec<u8>, key: &str, names: &[&str], values: &[f64]) -> std::io::Result<()> {
    write!(out, r#","{key}":{{"#)?;
    for (k, (name, x)) in names.iter().zip(values).enumerate() {
        if k > 0 {
            out.push(b',');
        }
        write!(out, r#""{name}":"#)?;
        number(out, *x)?;
    }
    out.push(b'}');
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tick of a mission in a space of `n` coordinates, switching constraints as it goes.
    fn sample(k: usize, n: usize) -> Sample {
        let x = k as f64;
        Sample {
            t: 0.01 * x,
            state: "reach".into(),
            xi: (0..n).map(|i| 0.1 * x + i as f64).collect(),
            xi_ref: (0..n).map(|i| 0.1 * x + i as f64 + 0.01).collect(),
            xi_dot_ref: (0..n).map(|i| i as f64 - 1.0).collect(),
            error: (0..n).map(|i| -0.01 * i as f64).collect(),
            constraint: ["", "avoid", "avoid", "shoulder limit", ""][k % 5].into(),
            blend: [1.0, 0.3, 0.8, 0.5, 1.0][k % 5],
            alpha: 0.7,
            scale: 1.0,
            time_scale: 0.9,
            lambda: 0.0,
            force: [1.0, -2.0, 0.5 * x],
            torque: vec![0.5, -x, f64::NAN],
            indicators: vec![0.2, f64::INFINITY, x],
            ..Default::default()
        }
    }

    #[test]
    fn the_protobuf_plot_decoded_by_its_schema_is_the_json_plot() {
        let constraints: Vec<String> = ["avoid", "shoulder limit", "2nd"].map(String::from).into();
        let actuators: Vec<String> = ["shoulder-pan", "elbow", "wheel.left"]
            .map(String::from)
            .into();
        let (pc, pa) = (
            proto::field_names(&constraints),
            proto::field_names(&actuators),
        );
        for n in [2, 3, 4, 6] {
            let mut json = Named::new(constraints.clone(), actuators.clone());
            let mut pb = Named::new(constraints.clone(), actuators.clone());
            let schema = pb.protobuf_schema();
            let (mut a, mut b) = (Vec::new(), Vec::new());
            for k in 0..12 {
                let s = sample(k, n);
                json.write(&mut a, &s).expect("JSON");
                pb.write_protobuf(&mut b, &s);
                let mut expected: serde_json::Value = serde_json::from_slice(&a).expect("JSON");
                // The names made field names; an empty message is a message of no field.
                for (key, names, fields) in [
                    ("constraints", &constraints, &pc),
                    ("torque", &actuators, &pa),
                ] {
                    let o = expected[key].as_object_mut().expect("an object");
                    for (name, field) in names.iter().zip(fields) {
                        if let Some(v) = o.remove(name) {
                            o.insert(field.clone(), v);
                        }
                    }
                }
                let decoded = proto::to_json(&schema, "Plot", &b).expect("decodes");
                assert_eq!(decoded, expected, "n = {n}, tick {k}");
            }
        }
    }
}
