//! What the executor asks of the controllers each tick: the operational set-point (the tool's
//! position and orientation, its velocity and acceleration) and, in hybrid control, the force
//! to hold along a surface's normal; and the operational error and rates of each operational
//! space, from the set-point and where the tool is.
//!
//! A set-point is always a whole tool frame with a twist; an operational space reads the part
//! it controls ([`Operational::rows`]): `planar` x, y; `position` x, y, z; `position_yaw` adds
//! the yaw ψ = atan2(R₁₀, R₀₀) (the error wrapped to the short way, the rate ψ̇); `pose` adds the
//! orientation, its error the rotation vector of R* Rᵀ and its rate the angular velocity ω
//! (world frame).

use nalgebra::{Isometry3, UnitQuaternion};

use crate::{
    files::scene::Surface,
    model::{Operational, YAW_RATE_ROW, orientation},
};

/// Where the tool should be and how fast it should be going (world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoint {
    /// Tool position, m.
    pub p: [f64; 3],
    /// Tool orientation (read under `pose`, its yaw under `position_yaw`).
    pub r: UnitQuaternion<f64>,
    /// Tool velocity: linear (m/s), then angular (rad/s).
    pub v: [f64; 6],
    /// Its rate, m/s² and rad/s² (the feed-forward of torque control).
    pub a: [f64; 6],
}

impl Setpoint {
    /// At rest at `tool`.
    pub fn at_rest(tool: &Isometry3<f64>) -> Self {
        let p = tool.translation.vector;
        Setpoint {
            p: [p.x, p.y, p.z],
            r: tool.rotation,
            v: [0.0; 6],
            a: [0.0; 6],
        }
    }
}

/// Hybrid force/velocity control of the current task: the force to hold along the surface's
/// normal (unit, pointing out of the surface; in the plane under `planar`), with the PI gains;
/// the position set-point then only acts in the tangent plane (and the orientation as set).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceSetpoint {
    pub normal: [f64; 3],
    pub force_n: f64,
    pub kp: f64,
    pub ki: f64,
}

/// A surface's outward normal and horizontal tangent n × z in the plane (unit vectors).
fn planar_frame(s: &Surface) -> ([f64; 2], [f64; 2]) {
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

/// A surface's outward normal and the tangent `move along tangent` follows, in the space `op`
/// works in: in the plane under `planar`, in 3D otherwise (unit vectors).
pub fn surface_frame(s: &Surface, op: Operational) -> ([f64; 3], [f64; 3]) {
    if op == Operational::Planar {
        let (n, t) = planar_frame(s);
        return ([n[0], n[1], 0.0], [t[0], t[1], 0.0]);
    }
    let (n, t) = (s.unit_normal(), s.tangent());
    ([n.x, n.y, n.z], [t.x, t.y, t.z])
}

/// The operational error of `op` (its m first values): the set-point's position less the
/// tool's, then the orientation error (the rotation vector of R* Rᵀ, or the yaw's, wrapped).
pub fn op_error(op: Operational, sp: &Setpoint, tool: &Isometry3<f64>) -> [f64; 6] {
    let p = tool.translation.vector;
    let mut e = [0.0; 6];
    for (i, &r) in op.rows().iter().enumerate() {
        e[i] = match r {
            0..3 => sp.p[r] - p[r],
            YAW_RATE_ROW => {
                orientation::wrap(orientation::yaw(&sp.r) - orientation::yaw(&tool.rotation))
            }
            _ => 0.0,
        };
    }
    if op == Operational::Pose {
        let w = orientation::rotation_error(&sp.r, &tool.rotation);
        e[3..6].copy_from_slice(w.as_slice());
    }
    e
}

/// The operational rates of `op` from a twist (linear, then angular velocity, world): its
/// m first values. The yaw rate of a set-point is ω_z (its rotations are about z).
pub fn op_rates(op: Operational, twist: &[f64; 6]) -> [f64; 6] {
    let mut out = [0.0; 6];
    for (o, &r) in out.iter_mut().zip(op.rows()) {
        *o = if r == YAW_RATE_ROW {
            twist[5]
        } else {
            twist[r]
        };
    }
    out
}

/// The norm of a position error of `op`'s lengths (the plane's under `planar`), m.
pub fn position_norm(op: Operational, e: &[f64]) -> f64 {
    if op == Operational::Planar {
        e[0].hypot(e[1])
    } else {
        e[0].hypot(e[1]).hypot(e[2])
    }
}

/// The size of an orientation error of `op`, rad (0 without orientation).
pub fn orientation_norm(op: Operational, e: &[f64]) -> f64 {
    match op {
        Operational::Planar | Operational::Position => 0.0,
        Operational::PositionYaw => e[3].abs(),
        Operational::Pose => e[3].hypot(e[4]).hypot(e[5]),
    }
}
