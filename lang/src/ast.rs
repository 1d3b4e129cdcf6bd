//! The syntax tree of a mission file. Every node carries the span it was parsed from; a node
//! the parser could not build is absent and a diagnostic says why.

pub use crate::ir::Cmp;
use crate::{
    name::Name,
    span::{Span, Spanned},
};

pub type Ident = Spanned<Name>;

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
    /// `scene := "scene" string`
    Scene(Spanned<String>),
    /// `period := "period" quantity` (the operational loop)
    Period(Quantity),
    /// `actuator_period := "actuator" "period" quantity` (the low-level velocity loop)
    ActuatorPeriod(Quantity),
    Task(Task),
    Final(Final),
    /// `param := "param" ident "=" quantity`
    Param(Param),
    /// `control := "control" ident` (`kinematic` or `torque`)
    Control(Ident),
    /// `weight := "weight" ident` (`identity` or `inertia`)
    Weight(Ident),
    /// `operational := "operational" ident` (`planar`, `position`, `position_yaw`, `pose`)
    Operational(Ident),
    /// `blend := "blend" quantity`: the default blend time of a constraint switch.
    Blend(Quantity),
    /// `slow_down := "slow_down" "when" comparison`: the velocity-adaptation rule.
    SlowDown(Comparison),
    /// `alpha_max := "alpha_max" (quantity | "armijo")`
    AlphaMax(AlphaMax),
    /// `takeover := "takeover" ("margin" quantity | "dwell" quantity)+`: the arbitration's
    /// hysteresis between candidates, mission-wide.
    Takeover(Takeover),
    /// `contact := "contact" "at" quantity`: the force above which the tool is in contact.
    ContactAt(Quantity),
    Constraint(Constraint),
}

/// `takeover margin 0.5 dwell 0.3 s`: a candidate takes over from the active constraint only
/// when its criticality exceeds the active one's by the margin, or has exceeded it for the
/// dwell time.
#[derive(Debug, Clone, PartialEq)]
pub struct Takeover {
    pub margin: Option<Quantity>,
    pub dwell: Option<Quantity>,
    pub span: Span,
}

/// `alpha_max 1.0` or `alpha_max armijo`.
#[derive(Debug, Clone, PartialEq)]
pub enum AlphaMax {
    Value(Quantity),
    Armijo(Span),
}

/// `sensor cmp quantity`: a threshold on a named value.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    pub sensor: Ident,
    pub cmp: Spanned<Cmp>,
    pub value: Quantity,
    pub span: Span,
}

/// `constraint := "constraint" ident "=" potential ["default" | "always"] ["{" constraint_stmt* "}"]`
#[derive(Debug, Clone, PartialEq)]
pub struct Constraint {
    pub name: Ident,
    pub potential: Potential,
    /// `default`: active when no other constraint is critical.
    pub default: Option<Span>,
    /// `always`: never preempted; acts whenever its indicator is within its thresholds, the
    /// other constraints in its null space.
    pub always: Option<Span>,
    pub body: Vec<ConstraintStmt>,
    pub span: Span,
}

/// `potential := ident ["(" arg ("," arg)* ")"]`: `obstacle_distance(platform)`,
/// `joint_limits(shoulder, elbow)`, `manipulability`, `impact_reduction(normal(board))`.
#[derive(Debug, Clone, PartialEq)]
pub struct Potential {
    pub kind: Ident,
    pub args: Vec<Arg>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Arg {
    /// A name: a body (`platform`, `arm`) or a joint.
    Name(Ident),
    /// `normal(SURFACE)` or `normal(X, Y[, Z])`.
    Normal(Direction),
}

/// A direction: a surface's normal from the scene, or written out (plain numbers, normalised).
#[derive(Debug, Clone, PartialEq)]
pub enum Direction {
    Surface(Ident),
    Vector(Vec<Quantity>, Span),
}

impl Direction {
    pub fn span(&self) -> Span {
        match self {
            Direction::Surface(s) => s.span,
            Direction::Vector(_, span) => *span,
        }
    }
}

/// `constraint_stmt := "gain" quantity | "activate" "when" comparison
///                   | "release" "when" comparison | "blend" quantity | takeover
///                   | "filter_gain" quantity`
#[derive(Debug, Clone, PartialEq)]
pub enum ConstraintStmt {
    Gain(Quantity),
    Activate(Comparison),
    Release(Comparison),
    Blend(Quantity),
    /// This constraint's takeover rule, when it is the newcomer.
    Takeover(Takeover),
    /// The on-line set-point filter's static gain K_f while this constraint is active.
    FilterGain(Quantity),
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
            Item::Robot(s) | Item::Scene(s) => s.span,
            Item::Period(q) | Item::ActuatorPeriod(q) | Item::Blend(q) => q.span,
            Item::ContactAt(q) => q.span,
            Item::Task(t) => t.span,
            Item::Final(f) => f.span,
            Item::Param(p) => p.span,
            Item::Control(i) | Item::Weight(i) | Item::Operational(i) => i.span,
            Item::SlowDown(c) => c.span,
            Item::AlphaMax(AlphaMax::Value(q)) => q.span,
            Item::AlphaMax(AlphaMax::Armijo(s)) => *s,
            Item::Takeover(t) => t.span,
            Item::Constraint(c) => c.span,
        }
    }

    /// Every quantity of the item, in source order (for parameter substitution).
    pub fn quantities_mut(&mut self) -> Vec<&mut Quantity> {
        let mut out = Vec::new();
        match self {
            Item::Period(q) | Item::ActuatorPeriod(q) | Item::Blend(q) => out.push(q),
            Item::ContactAt(q) => out.push(q),
            Item::AlphaMax(AlphaMax::Value(q)) => out.push(q),
            Item::SlowDown(c) => out.push(&mut c.value),
            Item::Takeover(t) => out.extend(t.margin.iter_mut().chain(t.dwell.iter_mut())),
            Item::Param(p) if p.default.param.is_some() => out.push(&mut p.default),
            Item::Constraint(c) => {
                for a in &mut c.potential.args {
                    if let Arg::Normal(Direction::Vector(v, _)) = a {
                        out.extend(v.iter_mut());
                    }
                }
                for st in &mut c.body {
                    match st {
                        ConstraintStmt::Gain(q)
                        | ConstraintStmt::Blend(q)
                        | ConstraintStmt::FilterGain(q) => out.push(q),
                        ConstraintStmt::Takeover(t) => {
                            out.extend(t.margin.iter_mut().chain(t.dwell.iter_mut()))
                        }
                        ConstraintStmt::Activate(c) | ConstraintStmt::Release(c) => {
                            out.push(&mut c.value)
                        }
                    }
                }
            }
            Item::Task(t) => {
                for st in &mut t.body {
                    st.quantities_mut(&mut out);
                }
            }
            _ => {}
        }
        out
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
    // The statements are boxed so that a task's list of them is one pointer and a tag per line
    // (a transition is 350 bytes, a motion more): memory in proportion to what is written.
    Move(Box<Move>),
    /// `hold`: keep the end-effector where the task began.
    Hold(Span),
    Push(Box<Push>),
    Teleop(Box<Teleop>),
    Use(Box<Use>),
    /// `ignore := "ignore" ident`: the constraint is never active in this task.
    Ignore(Ident),
    Carry(Box<Carry>),
    Transition(Box<Transition>),
}

/// `carry := "carry" (quantity ["at" point] | "none")`: from this task on, the tool carries a
/// payload of this mass, its centre of mass at the point (tool frame; the tool point if not
/// given), or nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct Carry {
    /// `None`: `carry none`.
    pub mass: Option<Quantity>,
    pub at: Option<Point>,
    pub span: Span,
}

impl Statement {
    pub fn span(&self) -> Span {
        match self {
            Statement::Move(m) => m.span,
            Statement::Hold(s) => *s,
            Statement::Push(p) => p.span,
            Statement::Teleop(t) => t.span,
            Statement::Use(u) => u.span,
            Statement::Ignore(i) => i.span,
            Statement::Carry(c) => c.span,
            Statement::Transition(t) => t.span,
        }
    }

    /// Whether the statement is a motion (at most one per task).
    pub fn is_motion(&self) -> bool {
        matches!(
            self,
            Statement::Move(_) | Statement::Hold(_) | Statement::Teleop(_)
        )
    }

    fn quantities_mut<'a>(&'a mut self, out: &mut Vec<&'a mut Quantity>) {
        match self {
            Statement::Move(mv) => {
                match &mut mv.path {
                    Path::To { via, target } => {
                        for p in via.iter_mut().chain(std::iter::once(target)) {
                            out.extend(p.coords.iter_mut());
                        }
                    }
                    Path::Tangent { distance, .. } => out.push(distance),
                }
                out.push(&mut mv.profile.vmax);
                out.push(&mut mv.profile.amax);
                if let Some(wa) = &mut mv.profile.angular {
                    let (w, a) = &mut **wa;
                    out.push(w);
                    out.push(a);
                }
            }
            Statement::Push(p) => {
                out.push(&mut p.force);
                if let Some(g) = &mut p.gains {
                    out.push(&mut g.kp);
                    out.push(&mut g.ki);
                }
            }
            Statement::Teleop(t) => {
                out.push(&mut t.limits.vmax);
                out.push(&mut t.limits.amax);
                if let Some(wa) = &mut t.limits.angular {
                    let (w, a) = &mut **wa;
                    out.push(w);
                    out.push(a);
                }
            }
            Statement::Use(u) => {
                if let Some((q, _)) = &mut u.within {
                    out.push(q);
                }
                if let Some(q) = &mut u.release {
                    out.push(q);
                }
            }
            Statement::Transition(tr) => {
                let mut stack = vec![&mut tr.guard];
                while let Some(g) = stack.pop() {
                    match g {
                        Guard::Compare(c) | Guard::Signal(c) => out.push(&mut c.value),
                        Guard::Not(inner, _) => stack.push(inner),
                        Guard::And(v) | Guard::Or(v) => stack.extend(v.iter_mut()),
                        Guard::Done(_) | Guard::Contact(_) => {}
                    }
                }
                if let Some(h) = &mut tr.hold {
                    out.push(h);
                }
            }
            Statement::Carry(c) => {
                out.extend(c.mass.iter_mut());
                if let Some(p) = &mut c.at {
                    out.extend(p.coords.iter_mut());
                }
            }
            Statement::Hold(_) | Statement::Ignore(_) => {}
        }
    }
}

/// `move := "move" ("to" point ["via" point ("," point)*] | "along" "tangent" "(" ident ")"
///          "by" quantity) profile`
#[derive(Debug, Clone, PartialEq)]
pub struct Move {
    pub path: Path,
    pub profile: Trapezoid,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Path {
    /// Straight segments through the via-points, in order, to the target.
    To { via: Vec<Point>, target: Point },
    /// Along the tangent of a scene surface, by a signed distance.
    Tangent { surface: Ident, distance: Quantity },
}

/// `point := "(" quantity ("," quantity)* ")"`: as many coordinates as the operational space
/// has (lengths, then angles).
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    pub coords: Vec<Quantity>,
    pub span: Span,
}

/// `profile := "trapezoid" "(" "vmax" quantity "," "amax" quantity ["," "wmax" quantity "," "wamax" quantity] ")"`
#[derive(Debug, Clone, PartialEq)]
pub struct Trapezoid {
    pub vmax: Quantity,
    pub amax: Quantity,
    /// `, wmax W, wamax B`: the tool's angular speed and acceleration bounds.
    pub angular: Option<Box<(Quantity, Quantity)>>,
    pub span: Span,
}

/// `push := "push" quantity "along" "normal" "(" ident ")" ["gains" "(" "kp" q "," "ki" q ")"]`
#[derive(Debug, Clone, PartialEq)]
pub struct Push {
    pub force: Quantity,
    pub surface: Ident,
    pub gains: Option<PiGains>,
    pub span: Span,
}

/// The force loop's PI gains (SI: m/s per N, and m/s per N·s).
#[derive(Debug, Clone, PartialEq)]
pub struct PiGains {
    pub kp: Quantity,
    pub ki: Quantity,
    pub span: Span,
}

/// `teleop := "teleop" string "limits" "(" "vmax" q "," "amax" q ["," "wmax" q "," "wamax" q] ")"`
#[derive(Debug, Clone, PartialEq)]
pub struct Teleop {
    pub source: Spanned<String>,
    pub limits: Trapezoid,
    pub span: Span,
}

/// `use := "use" ident ["within" quantity "of" ident]`
#[derive(Debug, Clone, PartialEq)]
pub struct Use {
    pub constraint: Ident,
    pub within: Option<(Quantity, Ident)>,
    /// `release D`: beyond this distance the use ends (hysteresis; after `within`).
    pub release: Option<Quantity>,
    pub span: Span,
}

/// `transition := "on" guard ("for" quantity)? "->" ident`
#[derive(Debug, Clone, PartialEq)]
pub struct Transition {
    pub guard: Guard,
    /// `for DURATION`: the guard must hold that long without a break.
    pub hold: Option<Box<Quantity>>,
    pub target: Ident,
    pub span: Span,
}

/// `guard := conj ("or" conj)*`, `conj := neg ("and" neg)*`, `neg := "not"* atom`,
/// `atom := "(" guard ")" | "done" | "contact" | "signal" ident cmp quantity | ident cmp quantity`.
#[derive(Debug, Clone, PartialEq)]
pub enum Guard {
    Done(Span),
    /// The end-effector is in contact (the force exceeds the contact threshold).
    Contact(Span),
    /// A sensor value compared with a quantity: `elapsed > 30 s`.
    Compare(Comparison),
    /// A named signal from the backend: `signal gripper_closed > 0.5`.
    Signal(Comparison),
    Not(Box<Guard>, Span),
    /// Two or more operands (a chain `a and b and c` is one node, so that nesting, not
    /// length, decides the depth of the tree).
    And(Vec<Guard>),
    Or(Vec<Guard>),
}

impl Guard {
    pub fn span(&self) -> Span {
        match self {
            Guard::Done(span) | Guard::Contact(span) | Guard::Not(_, span) => *span,
            Guard::Compare(c) | Guard::Signal(c) => c.span,
            Guard::And(v) | Guard::Or(v) => match (v.first(), v.last()) {
                (Some(a), Some(b)) => a.span().to(b.span()),
                _ => Span::default(),
            },
        }
    }

    /// Every `done`, `contact` and comparison in the guard, left to right.
    pub fn atoms(&self) -> Vec<&Guard> {
        let mut out = Vec::new();
        let mut stack = vec![self];
        while let Some(g) = stack.pop() {
            match g {
                Guard::Done(_) | Guard::Contact(_) | Guard::Compare(_) | Guard::Signal(_) => {
                    out.push(g)
                }
                Guard::Not(inner, _) => stack.push(inner),
                Guard::And(v) | Guard::Or(v) => stack.extend(v.iter().rev()),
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
    pub unit: Option<Spanned<Name>>,
    pub span: Span,
    /// Written as a parameter's name: `value` and `unit` are the parameter's once resolved.
    pub param: Option<Ident>,
}

impl Mission {
    /// The operational space the mission declares (planar when absent or unknown: reported by
    /// `check`'s `choice`).
    pub fn operational(&self) -> crate::ir::Operational {
        self.items
            .iter()
            .find_map(|i| match i {
                Item::Operational(n) => crate::ir::Operational::ALL
                    .iter()
                    .find(|o| o.name() == n.node)
                    .copied(),
                _ => None,
            })
            .unwrap_or_default()
    }

    pub fn tasks(&self) -> impl Iterator<Item = &Task> {
        self.items.iter().filter_map(|i| match i {
            Item::Task(t) => Some(t),
            _ => None,
        })
    }

    pub fn constraints(&self) -> impl Iterator<Item = &Constraint> {
        self.items.iter().filter_map(|i| match i {
            Item::Constraint(c) => Some(c),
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
