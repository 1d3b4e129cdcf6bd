//! `/wmm/plot`: each tick's numbers by name, for a viewer's plot panel (Foxglove's message
//! path `/wmm/plot.constraints.avoid.indicator`, `/wmm/plot.torque.shoulder`): the operational
//! set-point, tool, error and rates by coordinate, each constraint's indicator and its weight
//! β in the blend, α_s, the command and time scales, the damping, the contact force and the
//! actuators' torques by actuator. `/wmm/state` keeps the arrays as the core has them.
//!
//! The schema names every field (the constraints' and actuators' names included), so that a
//! plot panel offers them; a number JSON cannot hold (∞, NaN) is `null`.

use std::io::Write;

use super::Sample;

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
        let coords = ["x", "y", "z", "roll", "pitch", "yaw"];
        let errors = ["x", "y", "z", "rx", "ry", "rz", "yaw"];
        let rates = ["vx", "vy", "vz", "wx", "wy", "wz", "yaw_rate"];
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
                &mut ["vx", "vy", "vz"].into_iter(),
                "tool's velocity over the tick, m/s"
            ),
            constraints.join(", "),
            object(
                &mut ["x", "y", "z", "norm"].into_iter(),
                "contact force on the end-effector, world frame, N"
            ),
            object(
                &mut self.actuators.iter().map(String::as_str),
                "actuator torques under torque control, N m or N"
            ),
        )
    }

    /// The message of `sample`, into `out` (cleared first); allocates nothing once `out` has
    /// grown to a message's size.
    pub fn write(&mut self, out: &mut Vec<u8>, sample: &Sample) -> std::io::Result<()> {
        out.clear();
        let s = sample;
        let [coords, errors, rates] = coordinate_names(s.xi_ref.len().max(s.xi.len()));
        write!(out, r#"{{"t":"#)?;
        number(out, s.t)?;
        out.extend_from_slice(br#","state":"#);
        serde_json::to_writer(&mut *out, &s.state)?;
        fields(out, "set_point", coords, &s.xi_ref)?;
        fields(out, "tool", coords, &s.xi)?;
        fields(out, "error", errors, &s.error)?;
        fields(out, "set_point_rate", rates, &s.xi_dot_ref)?;
        let p = [0, 1, 2].map(|k| s.xi.get(k).copied().unwrap_or(f64::NAN));
        let v = match self.last {
            Some((t, q)) if s.t > t => [0, 1, 2].map(|k| (p[k] - q[k]) / (s.t - t)),
            _ => [f64::NAN; 3],
        };
        self.last = Some((s.t, p));
        fields(
            out,
            "tool_velocity",
            &["vx", "vy", "vz"],
            &v[..s.xi.len().min(3)],
        )?;
        // The blend: β to the active constraint, 1 − β to the one it replaces.
        let active = self.constraints.iter().position(|c| *c == s.constraint);
        if active != self.active {
            self.outgoing = self.active;
            self.active = active;
        }
        if s.blend >= 1.0 {
            self.outgoing = None;
        }
        out.extend_from_slice(br#","constraints":{"#);
        for (k, name) in self.constraints.iter().enumerate() {
            if k > 0 {
                out.push(b',');
            }
            serde_json::to_writer(&mut *out, name)?;
            out.extend_from_slice(br#":{"indicator":"#);
            number(out, s.indicators.get(k).copied().unwrap_or(f64::NAN))?;
            let beta = if Some(k) == active {
                s.blend.clamp(0.0, 1.0)
            } else if Some(k) == self.outgoing {
                1.0 - s.blend.clamp(0.0, 1.0)
            } else {
                0.0
            };
            out.extend_from_slice(br#","beta":"#);
            number(out, beta)?;
            write!(out, r#","active":{}}}"#, u8::from(Some(k) == active))?;
        }
        out.push(b'}');
        for (name, x) in [
            ("blend", s.blend),
            ("alpha_s", s.alpha),
            ("command_scale", s.scale),
            ("time_scale", s.time_scale),
            ("damping", s.lambda),
        ] {
            write!(out, r#","{name}":"#)?;
            number(out, x)?;
        }
        let f = s.force;
        let norm = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        fields(
            out,
            "force",
            &["x", "y", "z", "norm"],
            &[f[0], f[1], f[2], norm],
        )?;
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
