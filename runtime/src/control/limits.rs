//! The actuators' limits in the control core: per-input bounds of the command, the scale α_s of
//! the redundancy term that keeps the command within them, and the scaling of an operational
//! command that alone exceeds them. One place for the limit rules that both the kinematic and
//! the torque controllers apply.

use wmm_lang::ir;

use crate::model::{Wmm, kin::Workspace};

/// Per-input bounds |c_i| ≤ c_max,i of the kinematic command over [u_m; η; ζ]: the joints'
/// velocity limits; for η_k, the platform's speed and yaw-rate limits divided by what a unit
/// η_k gives (its column of R(ϑ)Σ in S); ζ unbounded here (the steering law bounds it). ∞ where the robot states no
/// limit.
pub fn input_limits(model: &Wmm, ws: &Workspace, c_max: &mut [f64]) {
    c_max.fill(f64::INFINITY);
    let nm = model.n_arm();
    for (k, c) in c_max[..nm].iter_mut().enumerate() {
        *c = model.arm_limits(k).velocity;
    }
    if let Some(l) = model.platform_limits {
        let p = model.platform_index();
        for k in 0..model.delta_mob() {
            let (rx, ry, e) = (
                ws.s[(p, nm + k)],
                ws.s[(p + 1, nm + k)],
                ws.s[(p + 2, nm + k)],
            );
            let v = rx.hypot(ry);
            let mut lim = f64::INFINITY;
            if v > 1e-12 {
                lim = lim.min(l.speed / v);
            }
            if e.abs() > 1e-12 {
                lim = lim.min(l.yaw_rate / e.abs());
            }
            c_max[nm + k] = lim;
        }
    }
}

/// The scale α_s of the redundancy term so that c_op + α_s c_red stays within the bounds
/// (docs/conventions.md §5), at most `alpha_max`; components with c_red,i = 0 are excluded. `c_op` must
/// already be within its bounds.
pub fn alpha(c_op: &[f64], c_red: &[f64], c_max: &[f64], alpha_max: f64) -> f64 {
    let mut a = alpha_max;
    for ((&op, &red), &max) in c_op.iter().zip(c_red).zip(c_max) {
        if red != 0.0 && max.is_finite() {
            a = a.min((max * red.signum() - op).abs() / red.abs());
        }
    }
    a.max(0.0)
}

/// Scales `c_op` into its bounds; returns the factor (1: within them already).
pub fn scale_into_limits(c_op: &mut [f64], c_max: &[f64]) -> f64 {
    let mut s: f64 = 1.0;
    for (&c, &max) in c_op.iter().zip(c_max) {
        if c.abs() > max {
            s = s.min(max / c.abs());
        }
    }
    if s < 1.0 {
        for c in c_op.iter_mut() {
            *c *= s;
        }
    }
    s
}

/// The bound α_s,max of the redundancy scale a mission sets: its value, or 1 as the first step
/// of Armijo's rule (`alpha_max armijo`).
pub fn alpha_max(a: ir::AlphaMax) -> f64 {
    match a {
        ir::AlphaMax::Value(a) => a,
        ir::AlphaMax::Armijo => 1.0,
    }
}
