//! Operational coordinates as missions and traces write them (x, y (, z (, yaw | , roll,
//! pitch, yaw)), m and rad) and the tool frames they stand for: one reading for the executor,
//! the run loop, the trace writer and the timeline.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use crate::model::{Operational, orientation};

/// The tool's operational coordinates as a mission writes them, into `out`: x, y (, z (, yaw |
/// , roll, pitch, yaw)), m and rad.
pub fn coordinates(op: Operational, tool: &Isometry3<f64>, out: &mut Vec<f64>) {
    let p = tool.translation.vector;
    out.clear();
    out.extend_from_slice(&p.as_slice()[..op.lengths()]);
    match op {
        Operational::Planar | Operational::Position => {}
        Operational::PositionYaw => out.push(orientation::yaw(&tool.rotation)),
        Operational::Pose => {
            let (r, pi, y) = tool.rotation.euler_angles();
            out.extend_from_slice(&[r, pi, y]);
        }
    }
}

/// The tool frame a point of the operational space stands for, the coordinates the space does
/// not control taken from `from` (planar: its height and orientation; position: its
/// orientation; position + yaw: a rotation about z only).
pub fn frame_of(op: Operational, point: &[f64], from: &Isometry3<f64>) -> Isometry3<f64> {
    let mut p = from.translation.vector;
    for (k, &c) in point.iter().take(op.lengths()).enumerate() {
        p[k] = c;
    }
    let r = match op {
        Operational::Planar | Operational::Position => from.rotation,
        Operational::PositionYaw => UnitQuaternion::from_axis_angle(
            &Vector3::z_axis(),
            point.get(3).copied().unwrap_or(0.0),
        ),
        Operational::Pose => orientation::from_rpy(point[3], point[4], point[5]),
    };
    Isometry3::from_parts(p.into(), r)
}

/// The operational space whose points have `n` coordinates.
pub fn space_of(n: usize) -> Option<Operational> {
    Operational::ALL.into_iter().find(|o| o.dim() == n)
}
