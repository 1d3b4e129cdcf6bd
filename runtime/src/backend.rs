//! Robot backends: what the runtime commands and observes. One trait for the ideal kinematic
//! backend (here), the dynamic simulator and remote robots.

use std::fmt;

use nalgebra::DVector;

use crate::model::Wmm;

/// A robot the runtime can drive: it reports its configuration and takes control inputs u
/// (`ndof` values) held for a period. Time is the caller's: a backend never reads a clock.
pub trait Backend {
    /// A short name for traces: `kinematic`, `sim`, `tcp://...`.
    fn name(&self) -> String;
    /// Writes the current full configuration q (n values) into `q`.
    fn observe(&mut self, q: &mut [f64]) -> Result<(), BackendError>;
    /// Applies the control inputs `u` for `dt` seconds.
    fn apply(&mut self, u: &[f64], dt: f64) -> Result<(), BackendError>;
    /// Stops the robot: every control input to zero.
    fn stop(&mut self) -> Result<(), BackendError>;
}

/// The backend failed; the run stops.
#[derive(Debug, Clone, PartialEq)]
pub struct BackendError(pub String);

impl fmt::Display for BackendError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "backend: {}", self.0)
    }
}

impl std::error::Error for BackendError {}

/// The ideal kinematic robot: q̇ = S(q) u integrated exactly enough (RK4 substeps), u held over
/// each period. Wheels never slip, actuators track perfectly. Deterministic.
#[derive(Debug, Clone)]
pub struct Kinematic<'m> {
    model: &'m Wmm,
    q: DVector<f64>,
    /// RK4 steps per applied period.
    pub substeps: usize,
}

impl<'m> Kinematic<'m> {
    /// Starts at the robot's home configuration.
    pub fn new(model: &'m Wmm) -> Self {
        Kinematic {
            model,
            q: DVector::from_column_slice(&model.home),
            substeps: 4,
        }
    }

    fn qdot(&self, q: &DVector<f64>, u: &DVector<f64>) -> DVector<f64> {
        self.model.s(q.as_slice()) * u
    }
}

impl Backend for Kinematic<'_> {
    fn name(&self) -> String {
        "kinematic".into()
    }

    fn observe(&mut self, q: &mut [f64]) -> Result<(), BackendError> {
        q.copy_from_slice(self.q.as_slice());
        Ok(())
    }

    fn apply(&mut self, u: &[f64], dt: f64) -> Result<(), BackendError> {
        if u.len() != self.model.ndof() {
            return Err(BackendError(format!(
                "{} control inputs given, the robot has {}",
                u.len(),
                self.model.ndof()
            )));
        }
        let u = DVector::from_column_slice(u);
        let h = dt / self.substeps as f64;
        for _ in 0..self.substeps {
            let q = &self.q;
            let k1 = self.qdot(q, &u);
            let k2 = self.qdot(&(q + &k1 * (h / 2.0)), &u);
            let k3 = self.qdot(&(q + &k2 * (h / 2.0)), &u);
            let k4 = self.qdot(&(q + &k3 * h), &u);
            self.q += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        Ok(())
    }

    fn stop(&mut self) -> Result<(), BackendError> {
        Ok(())
    }
}
