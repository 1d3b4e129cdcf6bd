//! A lowered mission in motion: the state machine (`exec`) that fires transitions and gives
//! set-points, the time laws of its motions (`profile`) and the on-line trajectories of its
//! tele-operated tasks (`filter`).

pub mod exec;
pub mod filter;
pub mod profile;
