//! Recorded operator inputs for tele-operation (`teleop "FILE"`): a CSV of the operational
//! velocity set-point over time, and the on-line filter that turns it into a set-point within
//! velocity and acceleration bounds (docs/conventions.md §5: F(s) = K_f / (1 + τ s), K_f and τ varying).
//!
//! Format: one sample per line, `t_s, vx_mps, vy_mps`, optionally `, vz_mps`, optionally then
//! `, wx_radps, wy_radps, wz_radps` (the tool's angular velocity, world frame): 3, 4 or 7
//! numbers. An operational space reads what it controls (planar missions ignore vz, `position`
//! the angular rates, `position_yaw` all but wz); `#` starts a comment; times strictly increase from ≥ 0. Between
//! samples the velocity is held (a joystick is sampled, not interpolated); after the last one
//! it is zero.

// Reads what a user or a robot wrote: no index or slice that could be out of range or off a
// character boundary.
#![cfg_attr(not(test), deny(clippy::indexing_slicing, clippy::string_slice))]

use wmm_lang::{Diagnostic, Span};

/// A recorded input: sample times and twists (linear velocity, m/s, then angular, rad/s).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Input {
    pub t: Vec<f64>,
    pub v: Vec<[f64; 6]>,
}

impl Input {
    /// The velocity the operator asks for at time `t` (held between samples; zero before the
    /// first and after the last).
    pub fn at(&self, t: f64) -> [f64; 6] {
        let Some(j) = self.t.partition_point(|&s| s <= t).checked_sub(1) else {
            return [0.0; 6];
        };
        let after_the_last = j + 1 == self.t.len();
        match (self.t.get(j), self.v.get(j)) {
            (Some(&tj), Some(&v)) if !(after_the_last && t > tj) => v,
            _ => [0.0; 6],
        }
    }

    /// The time of the last sample, s.
    pub fn end(&self) -> f64 {
        self.t.last().copied().unwrap_or(0.0)
    }
}

/// Parses an input file; every bad line is reported with its location.
pub fn load(src: &str) -> Result<Input, Vec<Diagnostic>> {
    let mut input = Input::default();
    let mut out = Vec::new();
    let mut offset = 0;
    for (n, line) in src.split_inclusive('\n').enumerate() {
        let start = offset;
        offset += line.len();
        let text = line.split('#').next().unwrap_or("").trim_end();
        if text.trim().is_empty() {
            continue;
        }
        let span = Span::new(start, start + text.len());
        let fields: Vec<&str> = text.split(',').map(str::trim).collect();
        let bad = |msg: String, help: &str| {
            crate::files::codes::input::value(msg, span, &n + 1, help.to_string())
        };
        if ![3, 4, 7].contains(&fields.len()) {
            out.push(bad(
                format!("expected 3, 4 or 7 numbers, found {}", fields.len()),
                "write `t_s, vx_mps, vy_mps` (optionally `, vz_mps`, then `, wx_radps, wy_radps, wz_radps`)",
            ));
            continue;
        }
        let nums: Option<Vec<f64>> = fields
            .iter()
            .map(|f| f.parse::<f64>().ok().filter(|x| x.is_finite()))
            .collect();
        let Some(nums) = nums else {
            out.push(bad(
                "a field is not a finite number".into(),
                "every field is a number such as `0.15`",
            ));
            continue;
        };
        let Some((&t, values)) = nums.split_first() else {
            continue;
        };
        if t < 0.0 || input.t.last().is_some_and(|&last| t <= last) {
            out.push(bad(
                format!("the time {t} s does not come after the previous sample"),
                "sample times start at 0 s or later and strictly increase",
            ));
            continue;
        }
        input.t.push(t);
        let mut v = [0.0; 6];
        for (slot, &x) in v.iter_mut().zip(values) {
            *slot = x;
        }
        input.v.push(v);
    }
    if out.is_empty() && input.t.is_empty() {
        out.push(crate::files::codes::input::empty(Span::new(
            0,
            src.len().min(1),
        )));
    }
    if out.is_empty() { Ok(input) } else { Err(out) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_samples_and_holds_between_them() {
        let i = load("# t, vx, vy\n0.0, 0.1, 0.0\n0.5, 0.2, -0.1, 0.0 # with vz\n\n1.0,0,0\n")
            .expect("valid");
        assert_eq!(i.t, [0.0, 0.5, 1.0]);
        assert_eq!(i.at(0.25), [0.1, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(i.at(0.5), [0.2, -0.1, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(i.at(3.0), [0.0; 6]);
        assert_eq!(i.end(), 1.0);
        let i = load("0, 0.1, 0, 0.05, 0, 0, -0.2\n").expect("valid with angular rates");
        assert_eq!(i.at(0.0), [0.1, 0.0, 0.05, 0.0, 0.0, -0.2]);
        assert!(load("0, 0.1, 0, 0.05, 0.3\n").is_err(), "5 numbers");
    }

    #[test]
    fn reports_every_bad_line() {
        let src = "0.0, 0.1\n0.5, 0.1, 0\n0.6, x, 0\n0.4, 0, 0\n";
        let d = load(src).expect_err("invalid");
        assert_eq!(d.len(), 3, "{d:?}");
        assert_eq!(d[2].labels[0].span.start, src.find("0.4").unwrap_or(0));
        assert!(load("# nothing\n").is_err());
    }
}
