//! The run loop: executor, controller and backend, ticked at the mission's period with
//! mission time computed from the tick count (no clock, no drift).

mod config;
mod error;
mod stages;
pub mod support;

pub use config::{Progress, RunConfig, SLOW_DOWN_REPORT, World};
pub use error::{ConfigError, RunError};

use wmm_lang::ir;

use crate::{
    backend::Backend,
    model::Wmm,
    trace::{RunSummary, TraceSink},
};
use stages::Run;

/// Runs `mission` on `backend` until a final state or the time limit, sending every event and
/// every tick's sample to `sink`; a mission without a scene or inputs.
pub fn run(
    mission: &ir::Mission,
    model: &Wmm,
    backend: &mut dyn Backend,
    sink: &mut dyn TraceSink,
    config: &RunConfig,
) -> Result<RunSummary, RunError> {
    run_in(mission, model, &World::default(), backend, sink, config)
}

/// [`run`] in a world (the scene's obstacles and surfaces, the recorded inputs).
pub fn run_in(
    mission: &ir::Mission,
    model: &Wmm,
    world: &World<'_>,
    backend: &mut dyn Backend,
    sink: &mut dyn TraceSink,
    config: &RunConfig,
) -> Result<RunSummary, RunError> {
    Run::new(mission, model, world, backend, sink, config)?.execute()
}
