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
    /// `param := "param" ident "=" quantity`
    Param(Param),
    /// `control := "control" ident` (`kinematic`)
    Control(Ident),
    /// `weight := "weight" ident` (`identity` or `inertia`)
    Weight(Ident),
}

/// A mission parameter with its default; `wmm run --set NAME=VALUE` overrides it.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    pub name: Ident,
    pub default: Quantity,
    pub span: Span,
}

impl Item {
    pub fn span(&self) -> Span {
        match self {
            Item::Robot(s) => s.span,
            Item::Period(q) => q.span,
            Item::Task(t) => t.span,
            Item::Final(f) => f.span,
            Item::Param(p) => p.span,
            Item::Control(i) | Item::Weight(i) => i.span,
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

/// `transition := "on" guard ("for" quantity)? "->" ident`
#[derive(Debug, Clone, PartialEq)]
pub struct Transition {
    pub guard: Guard,
    /// `for DURATION`: the guard must hold that long without a break.
    pub hold: Option<Quantity>,
    pub target: Ident,
    pub span: Span,
}

/// `guard := conj ("or" conj)*`, `conj := neg ("and" neg)*`, `neg := "not"* atom`,
/// `atom := "(" guard ")" | "done" | ident cmp quantity`.
#[derive(Debug, Clone, PartialEq)]
pub enum Guard {
    Done(Span),
    /// A sensor value compared with a quantity: `elapsed > 30 s`.
    Compare {
        sensor: Ident,
        cmp: Spanned<Cmp>,
        value: Quantity,
        span: Span,
    },
    Not(Box<Guard>, Span),
    And(Box<Guard>, Box<Guard>),
    Or(Box<Guard>, Box<Guard>),
}

impl Guard {
    pub fn span(&self) -> Span {
        match self {
            Guard::Done(span) | Guard::Compare { span, .. } | Guard::Not(_, span) => *span,
            Guard::And(a, b) | Guard::Or(a, b) => a.span().to(b.span()),
        }
    }

    /// Every `done` and comparison in the guard, left to right.
    pub fn atoms(&self) -> Vec<&Guard> {
        let mut out = Vec::new();
        let mut stack = vec![self];
        while let Some(g) = stack.pop() {
            match g {
                Guard::Done(_) | Guard::Compare { .. } => out.push(g),
                Guard::Not(inner, _) => stack.push(inner),
                Guard::And(a, b) | Guard::Or(a, b) => {
                    stack.push(b);
                    stack.push(a);
                }
            }
        }
        out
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

/// `quantity := number unit? | ident` — the number as written and the unit's spelling (resolved
/// by the checks), or a parameter's name.
#[derive(Debug, Clone, PartialEq)]
pub struct Quantity {
    pub value: f64,
    pub unit: Option<Spanned<String>>,
    pub span: Span,
    /// Written as a parameter's name: `value` and `unit` are the parameter's once resolved.
    pub param: Option<Ident>,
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
