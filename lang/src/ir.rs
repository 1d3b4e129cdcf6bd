//! The mission as plain data (serde), in SI units: what the runtime executes. No spans, no
//! syntax: the runtime never sees the AST.

use serde::{Deserialize, Serialize};

/// Index of a state in [`Mission::states`].
pub type StateId = usize;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mission {
    pub name: String,
    /// The robot file as written in the mission (relative to the mission file).
    pub robot: String,
    /// Operational control period, s.
    pub period_s: f64,
    /// The state the mission starts in: the first task.
    pub initial: StateId,
    pub states: Vec<State>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct State {
    pub name: String,
    pub kind: StateKind,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum StateKind {
    Task(Task),
    Final { outcome: Outcome },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Outcome {
    Success,
    Failure,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Task {
    /// `None`: hold the end-effector where the task began.
    pub motion: Option<Motion>,
    /// Tried in order each tick; the first whose guard holds fires.
    pub transitions: Vec<Transition>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Motion {
    /// Straight line from where the task begins to `target` (planar end-effector position in
    /// the world frame, m) along a trapezoidal velocity profile.
    MoveTo {
        target: [f64; 2],
        profile: Trapezoid,
    },
}

/// Trapezoidal velocity profile bounds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Trapezoid {
    pub vmax_mps: f64,
    pub amax_mps2: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Transition {
    pub guard: Guard,
    pub target: StateId,
    /// The guard as the user wrote it, for traces.
    pub text: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Guard {
    /// The task's motion has finished and the end-effector is at its target.
    Done,
    /// Time since the task was entered compared with `seconds`.
    Elapsed { cmp: Cmp, seconds: f64 },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Cmp {
    Lt,
    Le,
    Gt,
    Ge,
}

impl Cmp {
    pub fn as_str(self) -> &'static str {
        match self {
            Cmp::Lt => "<",
            Cmp::Le => "<=",
            Cmp::Gt => ">",
            Cmp::Ge => ">=",
        }
    }

    pub fn holds(self, lhs: f64, rhs: f64) -> bool {
        match self {
            Cmp::Lt => lhs < rhs,
            Cmp::Le => lhs <= rhs,
            Cmp::Gt => lhs > rhs,
            Cmp::Ge => lhs >= rhs,
        }
    }
}
