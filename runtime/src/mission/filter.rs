//! The on-line trajectory of `teleop` tasks: the operator's velocity filtered into a set-point
//! that keeps the task's speed and acceleration bounds.

/// The on-line set-point filter: the operator's velocity v* becomes the filtered velocity v_f
/// of τ v̇_f + v_f = K_f v*, with K_f = r · min(1, v_max / |v*|) (r ≤ 1: the velocity
/// adaptation's time scale) so that |K_f v*| ≤ v_max, and τ = max(dt, |K_f v* − v_f| / a_max)
/// so that |v̇_f| ≤ a_max. The set-point ξ*_f integrates v_f.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Filter {
    pub vmax: f64,
    pub amax: f64,
    /// Filtered velocity, m/s.
    pub v: [f64; 2],
    /// Its rate over the last step, m/s².
    pub a: [f64; 2],
    /// Filtered position set-point, m.
    pub xi: [f64; 2],
}

impl Filter {
    pub fn new(vmax: f64, amax: f64, xi: [f64; 2]) -> Self {
        Filter {
            vmax,
            amax,
            v: [0.0, 0.0],
            a: [0.0, 0.0],
            xi,
        }
    }

    /// Advances by `dt` towards the operator's `target` velocity, at time scale `r`.
    pub fn step(&mut self, target: [f64; 2], r: f64, dt: f64) {
        let speed = target[0].hypot(target[1]);
        let kf = r.clamp(0.0, 1.0)
            * if speed > self.vmax {
                self.vmax / speed
            } else {
                1.0
            };
        let goal = [kf * target[0], kf * target[1]];
        let gap = (goal[0] - self.v[0]).hypot(goal[1] - self.v[1]);
        let tau = (gap / self.amax).max(dt);
        let k = dt / tau;
        for (((v, x), a), g) in self
            .v
            .iter_mut()
            .zip(&mut self.xi)
            .zip(&mut self.a)
            .zip(goal)
        {
            *a = k * (g - *v) / dt;
            *v += k * (g - *v);
            *x += *v * dt;
        }
    }

    pub fn speed(&self) -> f64 {
        self.v[0].hypot(self.v[1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_filter_keeps_its_bounds_and_follows_a_feasible_input() {
        let (vmax, amax, dt) = (0.2, 0.4, 0.01);
        let mut f = Filter::new(vmax, amax, [0.0, 0.0]);
        // A rough joystick: steps, reversals, values beyond the velocity bound.
        let mut seed = 9u64;
        let mut target = [0.0, 0.0];
        for k in 0..5000 {
            if k % 37 == 0 {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
                let a = (seed >> 33) as f64 / (1u64 << 31) as f64;
                let b = (seed >> 11 & 0xffff) as f64 / 65536.0;
                target = [0.8 * (a - 0.5), 0.8 * (b - 0.5)];
            }
            let before = f.v;
            f.step(target, 1.0, dt);
            let acc = (f.v[0] - before[0]).hypot(f.v[1] - before[1]) / dt;
            assert!(f.speed() <= vmax * (1.0 + 1e-12), "speed {}", f.speed());
            assert!(acc <= amax * (1.0 + 1e-9), "acceleration {acc}");
        }
        // A feasible constant input is reached exactly.
        for _ in 0..200 {
            f.step([0.1, -0.05], 1.0, dt);
        }
        assert!((f.v[0] - 0.1).abs() < 1e-12 && (f.v[1] + 0.05).abs() < 1e-12);
        // Slowed by the velocity adaptation: K_f scales with r.
        for _ in 0..200 {
            f.step([0.1, -0.05], 0.5, dt);
        }
        assert!((f.v[0] - 0.05).abs() < 1e-12);
    }
}
