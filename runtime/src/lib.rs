//! The wmm runtime: the robot model, the control core, the state-machine executor that runs a
//! lowered mission, the backends it runs against, and the traces it records.
//!
//! The runtime consumes only `wmm_lang`'s IR (and its diagnostic type, for robot files), never
//! its AST. Nothing here reads a clock or opens a file: time is injected by the caller and every
//! writer is generic over `Write + Seek`, so the same mission gives the same trace.

pub mod backend;
pub mod control;
pub mod dynamics;
pub mod files;
pub mod linalg;
pub mod mission;
pub mod model;
pub mod run;
pub mod trace;

pub use model::Wmm;
pub use run::{RunConfig, World, run, run_in};
pub use trace::RunSummary;
