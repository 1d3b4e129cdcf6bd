//! Every diagnostic of the files the runtime reads, one constructor per stable code, in a
//! catalogue per area (as oxc and ruff keep theirs): the code, its message, its labels and its
//! help are written once, here.

pub mod check;
pub mod input;
pub mod robot;
pub mod scene;
pub mod urdf;
