//! The wmm runtime: the robot model, the control core, the state-machine executor that runs a
//! lowered mission, the backends it runs against, and the traces it records.
//!
//! The runtime consumes only `wmm_lang`'s IR (and its diagnostic type, for robot files), never
//! its AST. Nothing here reads a clock or opens a file: time is injected by the caller and every
//! writer is generic over `Write + Seek`, so the same mission gives the same trace.

pub mod backend;
pub mod control;
pub mod dynamics;
pub mod exec;
pub mod input;
pub mod kin;
pub mod linalg;
pub mod model;
pub mod profile;
pub mod project;
pub mod reactive;
pub mod remote;
pub mod robot;
pub mod run;
pub mod scene;
pub mod sim;
pub mod support;
pub mod torque;
pub mod trace;
pub mod urdf;

pub use model::Wmm;
pub use run::{RunConfig, RunSummary, World, run, run_in};
