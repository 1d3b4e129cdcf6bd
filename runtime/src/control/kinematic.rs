//! The kinematic control core: the command u = J̄⋆ ż with ż = ξ̇* + kp e, e the operational
//! error of the workspace's space (position, then orientation: `control::setpoint::op_error`),
//! from the quantities of a [`Workspace`]. Reads no clock, opens no file, allocates nothing.

use nalgebra::Isometry3;

use crate::{
    control::setpoint::{ForceSetpoint, Setpoint, op_error, op_rates},
    model::kin::Workspace,
};

/// Gains of the operational controller: configuration, not state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// Position feedback, 1/s.
    pub kp: f64,
}

impl Default for Gains {
    fn default() -> Self {
        Gains { kp: 4.0 }
    }
}

/// Writes the mobility inputs [u_m ; η] into `u[..n_m + δ_mob]` and zero steering rates after
/// them. `ws` must have been evaluated at the configuration where the tool frame is `tool`.
pub fn kinematic_command(
    ws: &Workspace,
    gains: &Gains,
    setpoint: &Setpoint,
    tool: &Isometry3<f64>,
    u: &mut [f64],
) {
    let (e, rate) = (
        op_error(ws.op, setpoint, tool),
        op_rates(ws.op, &setpoint.v),
    );
    let mut zdot = [0.0; 6];
    for ((z, r), e) in zdot.iter_mut().zip(rate).zip(e) {
        *z = r + gains.kp * e;
    }
    apply_pinv(ws, &zdot, u);
}

/// u = J̄⋆ ż on the mobility inputs, zero after them.
fn apply_pinv(ws: &Workspace, zdot: &[f64; 6], u: &mut [f64]) {
    let m = ws.pinv.ncols();
    u.fill(0.0);
    for (r, out) in u.iter_mut().take(ws.pinv.nrows()).enumerate() {
        let mut acc = 0.0;
        for (i, z) in zdot.iter().enumerate().take(m) {
            acc += ws.pinv[(r, i)] * z;
        }
        *out = acc;
    }
}

/// The force loop of hybrid control: a PI on the normal-force error giving the velocity into
/// the surface, bounded by [`FORCE_APPROACH_MPS`], with conditional integration. The integral
/// grows only while the output is not saturated, and then only
/// - before contact (no force: it winds up to the approach speed's bound and no further),
/// - near the set-point (the error within [`FORCE_INTEGRATION_BAND`] of it), or
/// - where the error has stayed outside that band for [`FORCE_STALL_S`] and all but stopped
///   shrinking (its magnitude less than half the band below its mean's over the same time,
///   about half the band per [`FORCE_STALL_S`]): what the proportional term alone does not
///   remove, a receding or moving surface's lag. There the integrand is bounded by the band,
///   so that the integral grows gently (integrating a large error at once set up a limit
///   cycle on a soft contact, losing it and winding up).
///
/// Through the rise after an impact, where the error shrinks, the proportional term acts
/// alone: against the contact's stiffness that is a first-order lag, without overshoot. An
/// integral gathered there would have to be paid back by an overshoot (the plant integrates
/// the velocity: at rest the integral is back to zero, so ∫e over the rise is matched by as
/// much of the opposite sign), which is what made the force overshoot after a light impact.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ForceLoop {
    pub integral: f64,
    /// The error's running mean (time constant [`FORCE_STALL_S`]), N; None before the first
    /// step.
    pub mean_error: Option<f64>,
    /// How long the error has been outside the band, s.
    pub outside_s: f64,
}

/// The fastest the force loop moves the end-effector along the normal, m/s.
pub const FORCE_APPROACH_MPS: f64 = 0.05;

/// The force error, as a fraction of the set-point, within which the force loop integrates.
pub const FORCE_INTEGRATION_BAND: f64 = 0.1;

/// How long the force error stays outside the band before the loop integrates where it no
/// longer shrinks, s; the time constant of the error's running mean (which lags a shrinking
/// error by about its rate of shrinking times this).
pub const FORCE_STALL_S: f64 = 1.0;

impl ForceLoop {
    /// The velocity into the surface (m/s) for the set-point `force` and the measured normal
    /// force `f_n` (N) over `dt`.
    pub fn step(&mut self, force: &ForceSetpoint, f_n: f64, dt: f64) -> f64 {
        let e = force.force_n - f_n;
        let (kp, ki) = (force.kp, force.ki);
        let mean = self.mean_error.get_or_insert(e);
        *mean += (e - *mean) * (dt / FORCE_STALL_S).min(1.0);
        let band = FORCE_INTEGRATION_BAND * force.force_n.abs();
        let near = e.abs() <= band;
        self.outside_s = if near { 0.0 } else { self.outside_s + dt };
        let stalled = self.outside_s >= FORCE_STALL_S && e.abs() >= mean.abs() - 0.5 * band;
        let integrates = f_n <= 0.0 || near || stalled;
        let integrand = if f_n <= 0.0 || near {
            e
        } else {
            e.clamp(-band, band)
        };
        let trial = self.integral + integrand * dt;
        let v = kp * e + ki * trial;
        if v.abs() <= FORCE_APPROACH_MPS && integrates {
            self.integral = trial;
            v
        } else {
            (kp * e + ki * self.integral).clamp(-FORCE_APPROACH_MPS, FORCE_APPROACH_MPS)
        }
    }
}

/// Hybrid force/velocity: the position loop and the set-point velocity act in the tangent
/// plane only (the orientation, where the space has one, as set); along the normal n the
/// tool moves into the surface at the force loop's velocity. `f_n` is the measured normal
/// contact force (≥ 0).
#[allow(clippy::too_many_arguments)] // the controller's inputs, each named
pub fn hybrid_command(
    ws: &Workspace,
    gains: &Gains,
    setpoint: &Setpoint,
    tool: &Isometry3<f64>,
    force: &ForceSetpoint,
    lp: &mut ForceLoop,
    f_n: f64,
    dt: f64,
    u: &mut [f64],
) {
    let n = force.normal;
    let k = ws.op.lengths();
    let (mut e, mut v) = (
        op_error(ws.op, setpoint, tool),
        op_rates(ws.op, &setpoint.v),
    );
    let tangential = |x: &mut [f64; 6]| {
        let a: f64 = (0..k).map(|i| x[i] * n[i]).sum();
        for i in 0..k {
            x[i] -= a * n[i];
        }
    };
    tangential(&mut e);
    tangential(&mut v);
    let into = lp.step(force, f_n, dt);
    let mut zdot = [0.0; 6];
    for (i, z) in zdot.iter_mut().enumerate() {
        *z = v[i] + gains.kp * e[i] - if i < k { into * n[i] } else { 0.0 };
    }
    apply_pinv(ws, &zdot, u);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Operational, kin::Weighting};

    #[test]
    fn the_force_loop_is_bounded_and_does_not_wind_up() {
        let force = |kp, ki| ForceSetpoint {
            normal: [1.0, 0.0, 0.0],
            force_n: 10.0,
            kp,
            ki,
        };
        let fs = force(0.002, 0.02);
        let mut lp = ForceLoop::default();
        // Far from contact the error stays: the loop reaches its bound and stops integrating
        // there (kp e + ki ∫e = v_max: ∫e = (0.05 − 0.02) / 0.02).
        let mut v = 0.0;
        for _ in 0..10_000 {
            v = lp.step(&fs, 0.0, 0.01);
            assert!(v <= FORCE_APPROACH_MPS);
        }
        assert!((v - FORCE_APPROACH_MPS).abs() < 1e-12);
        assert!(lp.integral <= 1.5 + 1e-9, "wound up to {}", lp.integral);
        // In contact, far from the set-point and while the error shrinks, the proportional
        // term acts alone; near it the integral acts.
        let mut lp = ForceLoop::default();
        let v = lp.step(&fs, 5.0, 0.01);
        assert_eq!((v, lp.integral), (0.002 * 5.0, 0.0));
        let v = lp.step(&fs, 9.5, 0.01);
        assert!((v - (0.002 * 0.5 + 0.02 * 0.005)).abs() < 1e-15, "{v}");
    }

    /// The force against a spring of stiffness `k` (N/m) moving away at `recede` m/s, the
    /// tool's velocity a first-order lag (20 ms) of the loop's, at 1 ms, from a contact of 1 N:
    /// (the largest force, the force after `secs`, the least force over the last 5 s), N.
    fn against_a_spring(fs: &ForceSetpoint, k: f64, recede: f64, secs: f64) -> (f64, f64, f64) {
        let (mut lp, dt) = (ForceLoop::default(), 0.001);
        let (mut x, mut wall, mut vel, mut peak) = (1.0 / k, 0.0, 0.0f64, 0.0f64);
        let (mut f, mut low) = (0.0, f64::INFINITY);
        let n = (secs / dt) as usize;
        for i in 0..n {
            f = k * (x - wall).max(0.0);
            peak = peak.max(f);
            if i + 5000 >= n {
                low = low.min(f);
            }
            let v = lp.step(fs, f, dt);
            vel += (v - vel) * dt / 0.02;
            x += vel * dt;
            wall += recede * dt;
        }
        (peak, f, low)
    }

    #[test]
    fn the_force_loop_settles_without_the_overshoot_of_a_wound_up_integral() {
        // Contacts of 400 to 5000 N/m, four gain pairs: the force settles at the set-point and
        // overshoots it by less than the integration band (measured 1.4-8.1 %); integrating
        // through the rise, as the loop did, it overshot by 12-71 % (the plant integrates the
        // velocity, so the integral gathered over the rise is paid back by an overshoot).
        for k in [400.0, 2000.0, 5000.0] {
            for (kp, ki) in [(0.004, 0.02), (0.004, 0.01), (0.002, 0.02), (0.001, 0.01)] {
                let fs = ForceSetpoint {
                    normal: [1.0, 0.0, 0.0],
                    force_n: 10.0,
                    kp,
                    ki,
                };
                let (peak, end, _) = against_a_spring(&fs, k, 0.0, 40.0);
                assert!((end - 10.0).abs() < 1e-2, "{k} N/m {kp} {ki}: {end} N");
                assert!(
                    peak < 10.0 * (1.0 + FORCE_INTEGRATION_BAND),
                    "{k} N/m {kp} {ki}: peak {peak} N"
                );
                // A surface receding or coming on at 8 mm/s: the proportional term alone
                // would leave 8 mm/s / kp of error (2 to 8 N); where the error stops
                // shrinking the integral removes it. Coming on, the force first rises by
                // up to that offset (as the proportional term lags), no more. With the
                // lightest damping of the loop, ζ = kp √(k / ki) / 2 < 0.2 (gains far too
                // high for the contact: the linear PI overshot 58-71 % there), a surface
                // coming on sets up a limit cycle of ±28 %, in contact throughout.
                let zeta = kp * (k / ki).sqrt() / 2.0;
                for recede in [0.008, -0.008] {
                    let (peak, end, low) = against_a_spring(&fs, k, recede, 120.0);
                    if zeta < 0.2 && recede < 0.0 {
                        assert!(low > 7.0 && peak < 14.0, "{k} {kp} {ki}: {low}-{peak} N");
                        continue;
                    }
                    assert!(
                        (end - 10.0).abs() < 1e-2,
                        "{k} N/m {kp} {ki} {recede}: {end} N"
                    );
                    let bound = 10.0 * (1.0 + FORCE_INTEGRATION_BAND) + (-recede / kp).max(0.0);
                    assert!(peak < bound, "{k} N/m {kp} {ki} {recede}: peak {peak} N");
                }
            }
        }
    }

    #[test]
    fn the_command_realises_the_operational_velocity() {
        let src = include_str!("../../../examples/robots/unicycle_2r.ron");
        let m = crate::files::robot::load(src).expect("valid");
        let mut ws = Workspace::new(&m, Operational::Planar, Weighting::Identity).expect("weights");
        ws.evaluate(&m, &m.home);
        let tool = m.ee_pose(&m.home);
        let mut sp = Setpoint::at_rest(&tool);
        sp.p[0] += 0.01;
        sp.v[..2].copy_from_slice(&[0.2, -0.1]);
        let mut u = vec![0.0; m.ndof()];
        kinematic_command(&ws, &Gains { kp: 3.0 }, &sp, &tool, &mut u);
        let v = &ws.jbar * nalgebra::DVector::from_column_slice(&u);
        assert!((v[0] - (0.2 + 0.03)).abs() < 1e-12 && (v[1] + 0.1).abs() < 1e-12);
    }
}
