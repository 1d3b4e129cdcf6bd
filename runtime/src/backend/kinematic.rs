//! `wmm dry-run`'s robot: the ideal kinematic model, integrated exactly enough.

use nalgebra::{DVector, Vector3};

use super::{Backend, BackendError};
use crate::{
    files::scene::{Scene, ScriptedSignal, Surface, scripted_value},
    model::Wmm,
};

/// The ideal kinematic robot: q̇ = S(q) u integrated exactly enough (RK4 substeps), u held over
/// each period. Wheels never slip, actuators track perfectly. Deterministic.
///
/// In a scene, its force sensor reads the compliant contact of the tool point with the
/// surfaces: the robot is stiff and goes where it is commanded, the surface deflects by the
/// penetration p (along its normal, within its extent) and pushes back with
/// k p + c ṗ (≥ 0) along its outward normal.
#[derive(Debug, Clone)]
pub struct Kinematic<'m> {
    model: &'m Wmm,
    q: DVector<f64>,
    /// RK4 steps per applied period.
    pub substeps: usize,
    surfaces: Vec<Surface>,
    /// Penetration of each surface at the last observation, m.
    depth: Vec<f64>,
    force: [f64; 3],
    /// Whether the robot has a force sensor (robot file); without one `force` is `None`.
    sensor: bool,
    /// The inputs applied last (an ideal robot moves at them).
    u: Vec<f64>,
    checker: super::collision::Checker,
    collided: Option<super::collision::Collision>,
    /// The scene's scripted signals, and the time the robot has run for (s).
    scene_signals: Vec<ScriptedSignal>,
    time: f64,
}

impl<'m> Kinematic<'m> {
    /// Starts at the robot's home configuration.
    pub fn new(model: &'m Wmm) -> Self {
        Kinematic {
            model,
            q: DVector::from_column_slice(&model.home),
            substeps: 4,
            surfaces: Vec::new(),
            depth: Vec::new(),
            force: [0.0; 3],
            sensor: model.sensors.force,
            u: vec![0.0; model.ndof()],
            checker: super::collision::Checker::new(model, None),
            collided: None,
            scene_signals: Vec::new(),
            time: 0.0,
        }
    }

    /// Starts at home among the surfaces of `scene`.
    pub fn in_scene(model: &'m Wmm, scene: Option<&Scene>) -> Self {
        let mut k = Kinematic::new(model);
        k.surfaces = scene.map_or(Vec::new(), |s| s.surfaces.clone());
        k.depth = vec![0.0; k.surfaces.len()];
        k.checker = super::collision::Checker::new(model, scene);
        k.scene_signals = scene.map_or(Vec::new(), |s| s.signals.clone());
        k.contact(0.0);
        k
    }

    /// The contact force at the current configuration; `dt` (0 at the start) gives ṗ.
    fn contact(&mut self, dt: f64) {
        let tool = self.model.ee_pose(self.q.as_slice()).translation.vector;
        let mut f = Vector3::zeros();
        for (s, depth) in self.surfaces.iter().zip(&mut self.depth) {
            let p = s.penetration(&tool).unwrap_or(0.0);
            let rate = if dt > 0.0 { (p - *depth) / dt } else { 0.0 };
            *depth = p;
            if p > 0.0 {
                f += s.unit_normal() * (s.stiffness * p + s.damping * rate).max(0.0);
            }
        }
        self.force = [f.x, f.y, f.z];
    }

    fn qdot(&self, q: &DVector<f64>, u: &DVector<f64>) -> DVector<f64> {
        self.model.s(q.as_slice()) * u
    }
}

impl Backend for Kinematic<'_> {
    fn name(&self) -> String {
        "kinematic".into()
    }

    /// The scene's scripted signals, at the time the robot has run for.
    fn signal(&self, name: &str) -> Option<f64> {
        scripted_value(&self.scene_signals, name, self.time)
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
        if let Some(c) = &self.collided {
            return Err(BackendError(c.to_string()));
        }
        self.u.copy_from_slice(u);
        self.time += dt;
        let u = DVector::from_column_slice(u);
        let h = dt / self.substeps as f64;
        for _ in 0..self.substeps {
            let q = &self.q;
            let k1 = self.qdot(q, &u);
            let k2 = self.qdot(&(q + &k1 * (h / 2.0)), &u);
            let k3 = self.qdot(&(q + &k2 * (h / 2.0)), &u);
            let k4 = self.qdot(&(q + &k3 * h), &u);
            self.q += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
            // Every substep: a collision stops the robot where it happened.
            if let Some(c) = self.checker.check(self.model, self.q.as_slice()) {
                self.u.fill(0.0);
                let reason = c.to_string();
                self.collided = Some(c);
                return Err(BackendError(reason));
            }
        }
        if !self.surfaces.is_empty() {
            self.contact(dt);
        }
        Ok(())
    }

    fn collision(&self) -> Option<&super::collision::Collision> {
        self.collided.as_ref()
    }

    fn force(&self) -> Option<[f64; 3]> {
        self.sensor.then_some(self.force)
    }

    fn observe_velocity(&mut self, u: &mut [f64]) -> Result<(), BackendError> {
        u.copy_from_slice(&self.u);
        Ok(())
    }

    fn stop(&mut self) -> Result<(), BackendError> {
        self.u.fill(0.0);
        Ok(())
    }
}
