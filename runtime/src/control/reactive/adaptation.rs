//! The operational velocity adaptation: how fast a pre-planned trajectory's time runs, from α_s
//! and the mission's `slow_down` threshold.

/// The velocity-adaptation rule: the rate at which a pre-planned trajectory's time advances,
/// from the indicator (α_s, or the redundancy ratio ‖c_red‖/‖c₀‖) and the `slow_down` threshold.
/// Below the threshold the rate falls with the indicator over the threshold (down
/// to `MIN_TIME_SCALE`); it moves towards its target at most `TIME_SCALE_RATE` per second, so
/// the set-point's velocity changes smoothly.
pub fn time_scale(previous: f64, alpha: f64, threshold: f64, active: bool, dt: f64) -> f64 {
    let target = if active && alpha < threshold {
        (alpha / threshold).clamp(MIN_TIME_SCALE, 1.0)
    } else {
        1.0
    };
    let step = TIME_SCALE_RATE * dt;
    previous + (target - previous).clamp(-step, step)
}

/// The slowest a trajectory is slowed to (a fraction of its planned rate).
pub const MIN_TIME_SCALE: f64 = 0.05;

/// How fast the time scale may change, 1/s.
pub const TIME_SCALE_RATE: f64 = 2.0;
