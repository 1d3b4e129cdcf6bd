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
    /// The mission's parameters as resolved (defaults and `--set` overrides), in order.
    pub params: Vec<Param>,
    /// How redundancy is resolved: the weighting W of the pseudo-inverse.
    pub weight: Weight,
}

/// The weighting W of J̄⋆ = W⁻¹J̄ᵀ(J̄W⁻¹J̄ᵀ)⁻¹.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Weight {
    /// W = I: the minimum-norm solution (default).
    #[default]
    Identity,
    /// W = Ā(q), the reduced inertia: the kinetic-energy-minimising solution.
    Inertia,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Param {
    pub name: String,
    /// SI value.
    pub value: f64,
    /// As written (the default, or the override).
    pub text: String,
    pub overridden: bool,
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
    /// The guard must hold this long without a break before the transition fires, s.
    pub hold_s: Option<f64>,
    pub target: StateId,
    /// The guard as the user wrote it (normalised spacing), for traces.
    pub text: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Guard {
    /// The task's motion has finished and the end-effector is at its target.
    Done,
    /// A sensor compared with a value in SI units.
    Compare {
        sensor: Sensor,
        cmp: Cmp,
        value: f64,
    },
    Not(Box<Guard>),
    And(Vec<Guard>),
    Or(Vec<Guard>),
}

/// What a guard can read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Sensor {
    /// Time since the task was entered, s.
    Elapsed,
    /// Distance from the end-effector to the current motion's target (or to where the task
    /// began, for a task without motion), m.
    Error,
    /// Manipulability √det(J̄J̄ᵀ) of the operational coordinates.
    Manipulability,
}

impl Sensor {
    /// The name a mission uses, and the key of the value in traces.
    pub fn name(self) -> &'static str {
        match self {
            Sensor::Elapsed => "elapsed",
            Sensor::Error => "error",
            Sensor::Manipulability => "manipulability",
        }
    }

    pub const ALL: [Sensor; 3] = [Sensor::Elapsed, Sensor::Error, Sensor::Manipulability];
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
