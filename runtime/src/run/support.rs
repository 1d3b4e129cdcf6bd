//! What this version of the run loop executes.
//!
//! The run loop executes the language (docs/language.md): operational tasks in every
//! operational space (`planar`, `position`, `position_yaw`, `pose`: `move to` with via-points,
//! `move along tangent`, `hold`, `teleop`, hybrid `push`) under velocity-resolved control with the pseudo-inverse weighting, the secondary
//! constraints (obstacle distance, joint limits, manipulability, impact reduction) with their
//! arbitration, α_s scaling and velocity adaptation, guarded on everything (named signals on a
//! backend that publishes them: a robot over the protocol); `control torque` (computed torque,
//! `push` with eq. 28's contact term, `alpha_max armijo` on the redundancy torque's motion) on
//! every platform with at least as many actuators as inputs (steered and over-actuated ones
//! included).
//! A mission using more is refused before anything moves, with the construct named, rather than
//! run with parts of it ignored.

use wmm_lang::ir::{self, Guard, StateKind};

use crate::Wmm;

/// What this robot cannot do of the mission (torque control needs at least as many actuators
/// as inputs), described for the user.
pub fn unsupported_on(m: &ir::Mission, model: &Wmm) -> Option<String> {
    (m.control == ir::Control::Torque)
        .then(|| crate::control::torque::TorqueWorkspace::new(model, 2).err())
        .flatten()
        .map(|e| e.to_string())
}

/// The force above which the tool is in contact, N: the mission's `contact at`, else the robot
/// file's `contact_threshold`, else [`ir::DEFAULT_CONTACT_THRESHOLD_N`].
pub fn contact_threshold_n(m: &ir::Mission, model: &Wmm) -> f64 {
    m.contact_threshold_n
        .or(model.sensors.contact_threshold_n)
        .unwrap_or(ir::DEFAULT_CONTACT_THRESHOLD_N)
}

/// The names of the signals the mission's guards read, each once, in order of appearance.
pub fn signal_names(m: &ir::Mission) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for s in &m.states {
        let StateKind::Task(t) = &s.kind else {
            continue;
        };
        for tr in &t.transitions {
            let mut stack = vec![&tr.guard];
            while let Some(g) = stack.pop() {
                match g {
                    Guard::Signal { name, .. } if !out.contains(name) => out.push(name.clone()),
                    Guard::Not(inner) => stack.push(inner),
                    Guard::And(v) | Guard::Or(v) => stack.extend(v),
                    _ => {}
                }
            }
        }
    }
    out
}
