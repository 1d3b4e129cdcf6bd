//! The syntax tree of a mission file. Every node carries the span it was parsed from; a node
//! the parser could not build is absent and a diagnostic says why.

pub use crate::ir::Cmp;
use crate::span::{Span, Spanned};

pub type Ident = Spanned<String>;

/// A whole file: at most one mission (absent when the header could not be parsed).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct File {
    pub mission: Option<Mission>,
}

/// `mission := "mission" string "{" item* "}"`
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    pub name: Spanned<String>,
    pub items: Vec<Item>,
    /// Some lines could not be parsed and were skipped (the diagnostics say which).
    pub recovered: bool,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    /// `robot := "robot" string`
    Robot(Spanned<String>),
    /// `period := "period" quantity`
    Period(Quantity),
    Task(Task),
    Final(Final),
}

impl Item {
    pub fn span(&self) -> Span {
        match self {
            Item::Robot(s) => s.span,
            Item::Period(q) => q.span,
            Item::Task(t) => t.span,
            Item::Final(f) => f.span,
        }
    }
}

/// `task := "task" ident "{" statement* "}"`
#[derive(Debug, Clone, PartialEq)]
pub struct Task {
    pub name: Ident,
    pub body: Vec<Statement>,
    /// Lines of the body that could not be parsed and were skipped.
    pub errors: usize,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Statement {
    Move(Move),
    Transition(Transition),
}

/// `move := "move" "to" point profile`
#[derive(Debug, Clone, PartialEq)]
pub struct Move {
    pub target: Point,
    pub profile: Trapezoid,
    pub span: Span,
}

/// `point := "(" quantity "," quantity ")"`
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    pub x: Quantity,
    pub y: Quantity,
    pub span: Span,
}

/// `profile := "trapezoid" "(" "vmax" quantity "," "amax" quantity ")"`
#[derive(Debug, Clone, PartialEq)]
pub struct Trapezoid {
    pub vmax: Quantity,
    pub amax: Quantity,
    pub span: Span,
}

/// `transition := "on" guard "->" ident`
#[derive(Debug, Clone, PartialEq)]
pub struct Transition {
    pub guard: Guard,
    pub target: Ident,
    pub span: Span,
}

/// `guard := "done" | "elapsed" comparison quantity`
#[derive(Debug, Clone, PartialEq)]
pub enum Guard {
    Done(Span),
    Elapsed {
        cmp: Spanned<Cmp>,
        value: Quantity,
        span: Span,
    },
}

impl Guard {
    pub fn span(&self) -> Span {
        match self {
            Guard::Done(span) | Guard::Elapsed { span, .. } => *span,
        }
    }
}

/// `final := "final" ident ("success" | "failure")?`
#[derive(Debug, Clone, PartialEq)]
pub struct Final {
    pub name: Ident,
    /// `None` when the outcome keyword is absent: success.
    pub failure: Option<Span>,
    pub span: Span,
}

/// `quantity := number unit?` — the number as written and the unit's spelling, resolved by the
/// checks.
#[derive(Debug, Clone, PartialEq)]
pub struct Quantity {
    pub value: f64,
    pub unit: Option<Spanned<String>>,
    pub span: Span,
}

impl Mission {
    pub fn tasks(&self) -> impl Iterator<Item = &Task> {
        self.items.iter().filter_map(|i| match i {
            Item::Task(t) => Some(t),
            _ => None,
        })
    }

    pub fn finals(&self) -> impl Iterator<Item = &Final> {
        self.items.iter().filter_map(|i| match i {
            Item::Final(f) => Some(f),
            _ => None,
        })
    }
}
