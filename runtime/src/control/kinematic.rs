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
/// the surface, bounded by [`FORCE_APPROACH_MPS`] with conditional integration (no wind-up
/// while saturated, e.g. before contact).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ForceLoop {
    pub integral: f64,
}

/// The fastest the force loop moves the end-effector along the normal, m/s.
pub const FORCE_APPROACH_MPS: f64 = 0.05;

impl ForceLoop {
    /// The velocity into the surface for the force error `e` (N) over `dt`.
    pub fn step(&mut self, kp: f64, ki: f64, e: f64, dt: f64) -> f64 {
        let trial = self.integral + e * dt;
        let v = kp * e + ki * trial;
        if v.abs() <= FORCE_APPROACH_MPS {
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
    let into = lp.step(force.kp, force.ki, force.force_n - f_n, dt);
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
        let mut lp = ForceLoop::default();
        // Far from contact the error stays: the loop reaches its bound and stops integrating
        // there (kp e + ki ∫e = v_max: ∫e = (0.05 − 0.02) / 0.02).
        let mut v = 0.0;
        for _ in 0..10_000 {
            v = lp.step(0.002, 0.02, 10.0, 0.01);
            assert!(v <= FORCE_APPROACH_MPS);
        }
        assert!((v - FORCE_APPROACH_MPS).abs() < 1e-12);
        assert!(lp.integral <= 1.5 + 1e-9, "wound up to {}", lp.integral);
        // So contact is met without a long unwinding: the loop backs off at once.
        lp = ForceLoop::default();
        // Against a spring of 5000 N/m with an ideal velocity actuator, the force settles at
        // the set-point.
        let (k, dt) = (5000.0, 0.01);
        let mut x = 0.0f64;
        for _ in 0..2000 {
            let f = k * x.max(0.0);
            x += lp.step(0.002, 0.02, 10.0 - f, dt) * dt;
        }
        assert!((k * x - 10.0).abs() < 1e-6, "{} N", k * x);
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
