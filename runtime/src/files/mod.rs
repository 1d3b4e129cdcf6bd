//! The files a user writes and the runtime reads: robot files (RON, with URDF arms), scenes,
//! recorded tele-operation inputs, and the loader of a mission with all it refers to. Each
//! becomes plain data or a model; every problem comes back as a diagnostic in its own file.

pub mod codes;
pub mod input;
pub mod project;
pub mod robot;
pub mod ron;
pub mod scene;
pub mod urdf;
