//! Time laws for pre-planned operational trajectories.

/// A trapezoidal velocity profile over a path of `length`: accelerate at `amax` to `vmax`,
/// cruise, decelerate to rest; triangular when the path is too short to reach `vmax`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trapezoid {
    /// m
    pub length: f64,
    /// Peak velocity actually reached, m/s.
    pub v_peak: f64,
    /// m/s²
    pub amax: f64,
    /// Duration of the acceleration (and of the deceleration), s.
    pub t_acc: f64,
    /// Duration of the cruise, s.
    pub t_flat: f64,
}

impl Trapezoid {
    /// `vmax` and `amax` must be positive (the language checks it), `length` ≥ 0.
    pub fn new(length: f64, vmax: f64, amax: f64) -> Self {
        let length = length.max(0.0);
        let (t_acc, t_flat, v_peak) = if length * amax >= vmax * vmax {
            let t_acc = vmax / amax;
            (t_acc, (length - vmax * t_acc) / vmax, vmax)
        } else {
            let t_acc = (length / amax).sqrt();
            (t_acc, 0.0, amax * t_acc)
        };
        Trapezoid {
            length,
            v_peak,
            amax,
            t_acc,
            t_flat,
        }
    }

    /// Total duration, s.
    pub fn duration(&self) -> f64 {
        2.0 * self.t_acc + self.t_flat
    }

    /// The path acceleration (m/s²) at time `t` from the start (0 outside the profile).
    pub fn accel(&self, t: f64) -> f64 {
        let (ta, tf) = (self.t_acc, self.t_flat);
        if t <= 0.0 || t >= 2.0 * ta + tf {
            0.0
        } else if t < ta {
            self.amax
        } else if t < ta + tf {
            0.0
        } else {
            -self.amax
        }
    }

    /// Path abscissa (m) and its rate (m/s) at time `t` from the start; clamped outside.
    pub fn at(&self, t: f64) -> (f64, f64) {
        let (ta, tf, a, v) = (self.t_acc, self.t_flat, self.amax, self.v_peak);
        if t <= 0.0 {
            (0.0, 0.0)
        } else if t < ta {
            (0.5 * a * t * t, a * t)
        } else if t < ta + tf {
            (0.5 * a * ta * ta + v * (t - ta), v)
        } else if t < 2.0 * ta + tf {
            let r = 2.0 * ta + tf - t;
            (self.length - 0.5 * a * r * r, a * r)
        } else {
            (self.length, 0.0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_reaches_the_end_at_rest_within_bounds() {
        for (len, vmax, amax) in [
            (0.9, 0.3, 0.2),
            (0.05, 0.3, 0.2),
            (2.0, 1.0, 4.0),
            (0.0, 1.0, 1.0),
        ] {
            let p = Trapezoid::new(len, vmax, amax);
            let t_end = p.duration();
            assert!((p.at(t_end).0 - len).abs() < 1e-12);
            assert_eq!(p.at(t_end + 1.0), (len, 0.0));
            // Velocity and acceleration bounds, and s(t) the integral of v(t).
            let dt = 1e-4;
            let mut s = 0.0;
            let mut prev_v = 0.0;
            let steps = (t_end / dt).ceil() as usize;
            for k in 0..steps {
                let t = (k as f64 + 0.5) * dt;
                let (_, v) = p.at(t);
                assert!(v <= vmax + 1e-12);
                assert!((v - prev_v).abs() <= amax * dt * 1.5 + 1e-12);
                prev_v = v;
                s += v * dt;
            }
            assert!(
                (s - len).abs() < 1e-3 * len.max(1e-3),
                "{len}: integral {s}"
            );
        }
    }
}
