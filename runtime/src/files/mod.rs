//! The files a user writes and the runtime reads: robot files (RON, with URDF arms), scenes,
//! recorded tele-operation inputs, and the loader of a mission with all it refers to. Each
//! becomes plain data or a model; every problem comes back as a diagnostic in its own file.

pub mod codes;
pub mod description;
pub mod input;
pub mod meshes;
pub mod project;
pub mod robot;
pub mod ron;
pub mod scene;
pub mod urdf;

/// The largest magnitude of any number in a robot, URDF or scene file (SI units): a robot a
/// million kilometres long or a contact a thousand times stiffer than steel is a typo, and such
/// numbers multiplied together (inertias, Jacobians) overflow to infinity.
pub const MAX_MAGNITUDE: f64 = 1e9;

/// A number a robot, URDF or scene file may hold: finite and at most [`MAX_MAGNITUDE`].
pub fn sane(x: f64) -> bool {
    x.is_finite() && x.abs() <= MAX_MAGNITUDE
}
