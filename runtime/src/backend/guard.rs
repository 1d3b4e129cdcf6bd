//! The one guard between the controller and every backend: what a robot reports (its
//! configuration, input velocities, odometry and wrench) is finite and within the range its
//! robot file declares, and what the controller sends is finite. The run loop asks it of every
//! backend's every observation, and the remote client of every message; a value it refuses is
//! a fault that names the first offending quantity (the run stops the robot and ends as
//! `Fault`, its trace complete).

// Reads what a user or a robot wrote: no index or slice that could be out of range or off a
// character boundary.
#![cfg_attr(not(test), deny(clippy::indexing_slicing, clippy::string_slice))]

use crate::model::Wmm;

/// Joints may read this far past their limits before an observation counts as out of range
/// (the run loop's own limit check, `control::safety::Safety::beyond`, is tighter: what this
/// bounds is a reading no joint could give).
pub const RANGE_MARGIN_RAD: f64 = 0.2;

/// An arm joint may read this many times its velocity limit (plus 1 unit/s) before it counts
/// as out of range.
pub const SPEED_FACTOR: f64 = 10.0;

/// The largest credible mobility or steering input, in its own unit per second (the platform
/// itself is bounded by its pose's change, [`SPEED_FACTOR`] times its limits).
pub const INPUT_MAX: f64 = 1e3;

/// How far from the world's origin a platform may be, m.
pub const WORLD_M: f64 = 1e4;

/// The largest credible unwrapped angle (heading, wheel spin, castor, steering), rad: a 0.1 m
/// wheel at 1 m/s turns this far in 28 h.
pub const ANGLE_MAX_RAD: f64 = 1e6;

/// The largest credible contact force, N.
pub const FORCE_MAX_N: f64 = 1e4;

/// The ranges of one robot, made once per run (or connection).
#[derive(Debug, Clone)]
pub struct Guard {
    joint_range: Vec<(f64, f64)>,
    speed_max: Vec<f64>,
    names: Vec<String>,
    inputs: Vec<String>,
    platform: usize,
    n_arm: usize,
    /// The platform's speed and yaw rate bounds, m/s and rad/s.
    platform_max: (f64, f64),
}

impl Guard {
    pub fn new(model: &Wmm) -> Self {
        let n_arm = model.n_arm();
        let joint_range = (0..n_arm)
            .map(|k| {
                let l = model.arm_limits(k);
                (l.lower - RANGE_MARGIN_RAD, l.upper + RANGE_MARGIN_RAD)
            })
            .collect();
        let speed_max = (0..model.ndof())
            .map(|k| {
                if k < n_arm {
                    SPEED_FACTOR * model.arm_limits(k).velocity + 1.0
                } else {
                    INPUT_MAX
                }
            })
            .collect();
        let platform_max = model.platform_limits.map_or((INPUT_MAX, INPUT_MAX), |l| {
            (
                SPEED_FACTOR * l.speed + 1.0,
                SPEED_FACTOR * l.yaw_rate + 1.0,
            )
        });
        Guard {
            joint_range,
            speed_max,
            names: (0..model.n()).map(|k| model.coordinate_name(k)).collect(),
            inputs: (0..model.ndof()).map(|k| model.input_name(k)).collect(),
            platform: model.platform_index(),
            n_arm,
            platform_max,
        }
    }

    /// A configuration q (n values): finite; arm joints within their limits and the margin;
    /// the platform within [`WORLD_M`] of the origin; every angle within [`ANGLE_MAX_RAD`].
    /// With `before` (the previous configuration, `dt` seconds earlier), the platform moved no
    /// faster than [`SPEED_FACTOR`] times its speed and yaw-rate limits.
    pub fn configuration(&self, q: &[f64], before: Option<(&[f64], f64)>) -> Result<(), String> {
        let name = |k: usize| self.names.get(k).map_or("?", String::as_str);
        if let Some((k, v)) = first_non_finite(q) {
            return Err(format!(
                "the robot's configuration is not finite: {} = {v}",
                name(k)
            ));
        }
        for (k, (&(lo, hi), &v)) in self.joint_range.iter().zip(q).enumerate() {
            if v < lo || v > hi {
                return Err(format!(
                    "the robot's configuration is out of range: {} = {v:.3}, outside [{lo:.3}, {hi:.3}]",
                    name(k)
                ));
            }
        }
        let p = self.platform;
        for (k, &v) in q.iter().enumerate().skip(self.n_arm) {
            let bound = if k == p || k == p + 1 {
                WORLD_M
            } else {
                ANGLE_MAX_RAD
            };
            if v.abs() > bound {
                return Err(format!(
                    "the robot's configuration is out of range: {} = {v:e}, beyond ±{bound:e}",
                    name(k)
                ));
            }
        }
        if let Some((b, dt)) = before
            && dt > 0.0
            && let (Some(&[x, y, heading]), Some(&[bx, by, b_heading])) =
                (q.get(p..p + 3), b.get(p..p + 3))
        {
            let speed = (x - bx).hypot(y - by) / dt;
            let yaw = (heading - b_heading).abs() / dt;
            let (v_max, w_max) = self.platform_max;
            if speed > v_max {
                return Err(format!(
                    "the platform moved at {speed:.3e} m/s over the period, beyond {v_max:.3} m/s"
                ));
            }
            if yaw > w_max {
                return Err(format!(
                    "the platform turned at {yaw:.3e} rad/s over the period, beyond {w_max:.3} rad/s"
                ));
            }
        }
        Ok(())
    }

    /// Input velocities u (ndof values): finite and credible.
    pub fn velocity(&self, u: &[f64]) -> Result<(), String> {
        let name = |k: usize| self.inputs.get(k).map_or("?", String::as_str);
        if let Some((k, v)) = first_non_finite(u) {
            return Err(format!(
                "the robot's velocity is not finite: {} = {v}",
                name(k)
            ));
        }
        for (k, (&max, &v)) in self.speed_max.iter().zip(u).enumerate() {
            if v.abs() > max {
                return Err(format!(
                    "the robot's velocity is out of range: {} = {v:.3e}, |u| ≤ {max:.3}",
                    name(k)
                ));
            }
        }
        Ok(())
    }

    /// The odometry's platform pose (x m, y m, θ rad): finite and within the world's bounds.
    pub fn odometry(&self, pose: &[f64; 3]) -> Result<(), String> {
        let [x, y, heading] = *pose;
        for (what, v, bound) in [
            ("x", x, WORLD_M),
            ("y", y, WORLD_M),
            ("heading", heading, ANGLE_MAX_RAD),
        ] {
            if !v.is_finite() || v.abs() > bound {
                return Err(format!(
                    "the robot's odometry is out of range: {what} = {v:e}, beyond ±{bound:e}"
                ));
            }
        }
        Ok(())
    }

    /// A measured wrench (the force's three values first): finite, the force within
    /// [`FORCE_MAX_N`].
    pub fn wrench(&self, w: &[f64]) -> Result<(), String> {
        if let Some((k, v)) = first_non_finite(w) {
            return Err(format!(
                "the measured wrench is not finite: component {k} = {v}"
            ));
        }
        let f = w.iter().take(3).map(|v| v * v).sum::<f64>().sqrt();
        if f > FORCE_MAX_N {
            return Err(format!(
                "the measured force is out of range: {f:.3e} N, beyond {FORCE_MAX_N:e} N"
            ));
        }
        Ok(())
    }

    /// A command (velocities or torques): every value finite.
    pub fn command(&self, values: &[f64], torque: bool) -> Result<(), String> {
        match first_non_finite(values) {
            None => Ok(()),
            Some((k, v)) if torque => Err(format!(
                "the torque command is not finite: actuator {k} = {v}"
            )),
            Some((k, v)) => Err(format!(
                "the command is not finite: {} = {v}",
                self.inputs.get(k).map_or("?", String::as_str)
            )),
        }
    }
}

/// The first value of `xs` that is not finite, and where.
fn first_non_finite(xs: &[f64]) -> Option<(usize, f64)> {
    xs.iter().copied().enumerate().find(|(_, v)| !v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> Wmm {
        let path = format!(
            "{}/../examples/robots/unicycle_2r.ron",
            env!("CARGO_MANIFEST_DIR")
        );
        crate::files::robot::load(&std::fs::read_to_string(path).expect("file")).expect("valid")
    }

    #[test]
    fn each_quantity_out_of_its_range_is_named() {
        let m = model();
        let g = Guard::new(&m);
        let q = m.home.clone();
        assert_eq!(g.configuration(&q, None), Ok(()));
        let p = m.platform_index();
        for (k, v, says) in [
            (p, 1e308, "x = 1e308"),
            (p + 1, f64::NAN, "y = NaN"),
            (p + 2, f64::INFINITY, "heading = inf"),
            (0, 9.0, "out of range: shoulder"),
            (m.n() - 1, -2e6, "beyond ±1e6"),
        ] {
            let mut bad = q.clone();
            bad[k] = v;
            let why = g.configuration(&bad, None).expect_err("refused");
            assert!(why.contains(says), "{why}");
        }
        // A jump of the platform within one period.
        let mut moved = q.clone();
        moved[p] += 1.0;
        let why = g
            .configuration(&moved, Some((&q, 0.01)))
            .expect_err("too fast");
        assert!(why.contains("m/s over the period"), "{why}");
        assert_eq!(g.configuration(&moved, Some((&q, 10.0))), Ok(()));
        let mut u = vec![0.0; m.ndof()];
        assert_eq!(g.velocity(&u), Ok(()));
        u[m.n_arm()] = 1e308;
        assert!(g.velocity(&u).expect_err("huge").contains("eta1"));
        u[m.n_arm()] = f64::NAN;
        assert!(g.velocity(&u).expect_err("NaN").contains("not finite"));
        assert!(g.odometry(&[0.0, f64::NAN, 0.0]).is_err());
        assert!(g.odometry(&[2e4, 0.0, 0.0]).is_err());
        assert_eq!(g.odometry(&[1.0, 2.0, 3.0]), Ok(()));
        assert!(g.wrench(&[0.0, 0.0, 2e4]).is_err());
        assert!(g.wrench(&[0.0, f64::NAN, 0.0]).is_err());
        assert_eq!(g.wrench(&[0.0, 3.0, 4.0, 1e6, 0.0, 0.0]), Ok(()));
        assert!(g.command(&[0.0, f64::NAN], true).is_err());
        assert_eq!(g.command(&[0.0, 1.0], false), Ok(()));
    }
}
