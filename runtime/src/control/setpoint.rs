//! What the executor asks of the controllers each tick: the operational set-point (position,
//! velocity, acceleration) and, in hybrid control, the force to hold along a surface's normal.

use crate::files::scene::Surface;

/// Where the end-effector should be and how fast it should be going (world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoint {
    pub xi: [f64; 2],
    pub xi_dot: [f64; 2],
    /// The set-point's acceleration (feed-forward of torque control), m/s².
    pub xi_ddot: [f64; 2],
}

/// Hybrid force/velocity control of the current task: the force to hold along the surface's
/// normal (planar, unit, pointing out of the surface), with the PI gains; the position
/// set-point then only acts in the tangent direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceSetpoint {
    pub normal: [f64; 2],
    pub force_n: f64,
    pub kp: f64,
    pub ki: f64,
}

/// A surface's outward normal and horizontal tangent n × z in the plane (unit vectors).
pub fn planar_frame(s: &Surface) -> ([f64; 2], [f64; 2]) {
    let (n, t) = (s.unit_normal(), s.tangent());
    let unit = |x: f64, y: f64| {
        let l = x.hypot(y);
        if l > 1e-12 {
            [x / l, y / l]
        } else {
            [1.0, 0.0]
        }
    };
    (unit(n.x, n.y), unit(t.x, t.y))
}
