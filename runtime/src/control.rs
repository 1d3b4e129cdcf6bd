//! The kinematic control core: the command u = J̄⋆ ż with ż = ξ̇* + kp (ξ* − ξ), from the
//! quantities of a [`Workspace`]. Reads no clock, opens no file, allocates nothing.

use crate::{exec::Setpoint, kin::Workspace};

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
/// them. `ws` must have been evaluated at the configuration where the end-effector is `xi`.
pub fn kinematic_command(
    ws: &Workspace,
    gains: &Gains,
    setpoint: &Setpoint,
    xi: [f64; 2],
    u: &mut [f64],
) {
    let zdot = [
        setpoint.xi_dot[0] + gains.kp * (setpoint.xi[0] - xi[0]),
        setpoint.xi_dot[1] + gains.kp * (setpoint.xi[1] - xi[1]),
    ];
    u.fill(0.0);
    for (r, out) in u.iter_mut().take(ws.pinv.nrows()).enumerate() {
        *out = ws.pinv[(r, 0)] * zdot[0] + ws.pinv[(r, 1)] * zdot[1];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{kin::Weighting, model::Operational};

    #[test]
    fn the_command_realises_the_operational_velocity() {
        let src = include_str!("../../examples/robots/unicycle_2r.ron");
        let m = crate::robot::load(src).expect("valid");
        let mut ws = Workspace::new(&m, Operational::Planar, Weighting::Identity).expect("weights");
        ws.evaluate(&m, &m.home);
        let xi = m.ee_planar(&m.home);
        let sp = Setpoint {
            xi: [xi[0] + 0.01, xi[1]],
            xi_dot: [0.2, -0.1],
        };
        let mut u = vec![0.0; m.ndof()];
        kinematic_command(&ws, &Gains { kp: 3.0 }, &sp, xi, &mut u);
        let v = &ws.jbar * nalgebra::DVector::from_column_slice(&u);
        assert!((v[0] - (0.2 + 0.03)).abs() < 1e-12 && (v[1] + 0.1).abs() < 1e-12);
    }
}
