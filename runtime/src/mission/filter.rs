//! The on-line trajectory of `teleop` tasks: the operator's velocity filtered into a set-point
//! that keeps the task's speed and acceleration bounds.

use nalgebra::{Isometry3, Vector3};

use crate::{
    control::setpoint::Setpoint,
    model::{Operational, orientation},
};

/// The on-line set-point filter, on the norm of the velocity as the paper has it: the
/// operator's velocity v* = |v*| u* becomes v_f = s_f u*, its direction kept exactly, its speed
/// filtered by τ ṡ_f + s_f = K_f |v*| with K_f = r · min(1, v_max / |v*|) (r ≤ 1: the velocity
/// adaptation's time scale) so that s_f ≤ v_max, and τ = max(dt, |K_f |v*| − s_f| / a_max) so
/// that |ṡ_f| ≤ a_max. A change of the operator's direction turns the set-point's velocity at
/// once (the acceleration bound is the speed's); when the operator lets go (v* = 0) the speed
/// falls along the last direction. The linear and the angular velocity are filtered so, each
/// within its own bounds, and only in the coordinates the operational space controls (the
/// plane's x, y under `planar`; ω_z under `position_yaw`). The set-point integrates them:
/// ξ*_f += v_f dt, R*_f ← exp([ω_f]× dt) R*_f.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Filter {
    op: Operational,
    pub vmax: f64,
    pub amax: f64,
    /// Bounds of the angular velocity and acceleration, rad/s and rad/s².
    pub wmax: f64,
    pub wamax: f64,
    /// Filtered velocity, m/s.
    pub v: [f64; 3],
    /// Its rate over the last step, m/s².
    pub a: [f64; 3],
    /// Filtered position set-point, m.
    pub xi: [f64; 3],
    /// Filtered angular velocity (world), rad/s, and its rate.
    pub w: [f64; 3],
    pub wa: [f64; 3],
    /// Filtered orientation set-point.
    pub r: nalgebra::UnitQuaternion<f64>,
    /// The filtered speeds (linear, angular) and their directions.
    linear: Speed,
    angular: Speed,
}

/// A filtered speed along a direction (a unit vector, or zero before any input).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Speed {
    s: f64,
    dir: [f64; 3],
}

/// One bounded first-order step of the speed towards the bounded |`target`|, along `target`'s
/// direction (or the last one when it is zero): updates `v` and its rate `a`.
#[allow(clippy::too_many_arguments)] // the state, the input and the bounds, each named
fn bounded_step(
    speed: &mut Speed,
    v: &mut [f64; 3],
    a: &mut [f64; 3],
    target: [f64; 3],
    vmax: f64,
    amax: f64,
    r: f64,
    dt: f64,
) {
    let norm = (target[0] * target[0] + target[1] * target[1] + target[2] * target[2]).sqrt();
    if norm > 0.0 {
        speed.dir = [target[0] / norm, target[1] / norm, target[2] / norm];
    }
    let goal = r.clamp(0.0, 1.0) * norm.min(vmax);
    let gap = goal - speed.s;
    let tau = (gap.abs() / amax).max(dt);
    speed.s += dt / tau * gap;
    for ((v, a), d) in v.iter_mut().zip(a.iter_mut()).zip(speed.dir) {
        let next = speed.s * d;
        *a = (next - *v) / dt;
        *v = next;
    }
}

impl Filter {
    /// At rest at `frame`, with bounds [v_max, a_max, ω_max, ω̇_max].
    pub fn new(op: Operational, bounds: [f64; 4], frame: &Isometry3<f64>) -> Self {
        let p = frame.translation.vector;
        Filter {
            op,
            vmax: bounds[0],
            amax: bounds[1],
            wmax: bounds[2],
            wamax: bounds[3],
            v: [0.0; 3],
            a: [0.0; 3],
            xi: [p.x, p.y, p.z],
            w: [0.0; 3],
            wa: [0.0; 3],
            r: frame.rotation,
            linear: Speed::default(),
            angular: Speed::default(),
        }
    }

    /// Advances by `dt` towards the operator's `target` twist (linear, then angular velocity),
    /// at time scale `r`.
    pub fn step(&mut self, target: &[f64; 6], r: f64, dt: f64) {
        let (lin, ang) = match self.op {
            Operational::Planar => ([target[0], target[1], 0.0], [0.0; 3]),
            Operational::Position => ([target[0], target[1], target[2]], [0.0; 3]),
            Operational::PositionYaw => ([target[0], target[1], target[2]], [0.0, 0.0, target[5]]),
            Operational::Pose => (
                [target[0], target[1], target[2]],
                [target[3], target[4], target[5]],
            ),
        };
        bounded_step(
            &mut self.linear,
            &mut self.v,
            &mut self.a,
            lin,
            self.vmax,
            self.amax,
            r,
            dt,
        );
        for (x, v) in self.xi.iter_mut().zip(self.v) {
            *x += v * dt;
        }
        if self.op.has_orientation() {
            bounded_step(
                &mut self.angular,
                &mut self.w,
                &mut self.wa,
                ang,
                self.wmax,
                self.wamax,
                r,
                dt,
            );
            self.r = orientation::exp(&(Vector3::from(self.w) * dt)) * self.r;
        }
    }

    /// The filtered speed, m/s (and the angular one, rad/s, whichever is larger).
    pub fn speed(&self) -> f64 {
        let w = self.w[0].hypot(self.w[1]).hypot(self.w[2]);
        self.v[0].hypot(self.v[1]).hypot(self.v[2]).max(w)
    }

    /// The filtered set-point as a tool frame.
    pub fn frame(&self) -> Isometry3<f64> {
        Isometry3::from_parts(Vector3::from(self.xi).into(), self.r)
    }

    /// The filtered set-point with its velocity and acceleration.
    pub fn setpoint(&self) -> Setpoint {
        let (v, a, w, wa) = (self.v, self.a, self.w, self.wa);
        Setpoint {
            p: self.xi,
            r: self.r,
            v: [v[0], v[1], v[2], w[0], w[1], w[2]],
            a: [a[0], a[1], a[2], wa[0], wa[1], wa[2]],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_filter_keeps_its_bounds_and_the_operators_direction_exactly() {
        let (vmax, amax, dt) = (0.2, 0.4, 0.01);
        for op in [Operational::Planar, Operational::Pose] {
            let mut f = Filter::new(op, [vmax, amax, 1.0, 2.0], &Isometry3::identity());
            // A rough joystick: steps, reversals, values beyond the velocity bound, releases.
            let mut seed = 9u64;
            let mut target = [0.0; 6];
            let mut speed = 0.0;
            for k in 0..5000 {
                if k % 37 == 0 {
                    for t in target.iter_mut() {
                        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
                        let u = (seed >> 33) as f64 / (1u64 << 31) as f64;
                        *t = if k % 5 == 0 { 0.0 } else { 0.8 * (u - 0.5) };
                    }
                    if op == Operational::Planar {
                        target[2..].fill(0.0);
                    }
                }
                let before = speed;
                f.step(&target, 1.0, dt);
                speed = norm(&f.v);
                assert!(speed <= vmax * (1.0 + 1e-12), "speed {speed}");
                assert!((speed - before).abs() / dt <= amax * (1.0 + 1e-9));
                assert!(norm(&f.w) <= 1.0 + 1e-12);
                // The direction is the operator's whenever the operator moves.
                let lin = [target[0], target[1], target[2]];
                if norm(&lin) > 0.0 && speed > 0.0 {
                    for i in 0..3 {
                        assert!((f.v[i] / speed - lin[i] / norm(&lin)).abs() < 1e-12);
                    }
                }
                let ang = [target[3], target[4], target[5]];
                if op == Operational::Pose && norm(&ang) > 0.0 && norm(&f.w) > 0.0 {
                    for i in 0..3 {
                        assert!((f.w[i] / norm(&f.w) - ang[i] / norm(&ang)).abs() < 1e-12);
                    }
                }
            }
        }
        let mut f = Filter::new(
            Operational::Planar,
            [vmax, amax, 1.0, 1.0],
            &Isometry3::identity(),
        );
        // A feasible constant input is reached exactly.
        for _ in 0..200 {
            f.step(&[0.1, -0.05, 0.0, 0.0, 0.0, 0.0], 1.0, dt);
        }
        assert!((f.v[0] - 0.1).abs() < 1e-12 && (f.v[1] + 0.05).abs() < 1e-12);
        // Slowed by the velocity adaptation: K_f scales with r.
        for _ in 0..200 {
            f.step(&[0.1, -0.05, 0.0, 0.0, 0.0, 0.0], 0.5, dt);
        }
        assert!((f.v[0] - 0.05).abs() < 1e-12);
    }

    fn norm(v: &[f64; 3]) -> f64 {
        (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
    }
}
