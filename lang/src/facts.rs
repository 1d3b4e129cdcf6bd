//! Checks of a mission against what it refers to: the robot (its joints, control inputs,
//! velocity limits and sensors), the scene (its surfaces) and the files it names. `lang` knows
//! nothing of the runtime: the caller describes those as plain [`Facts`].

use crate::{
    ast::{self, Arg, Direction, Guard, Item, Path, Statement},
    diag::Diagnostic,
    span::Span,
    units::si_value,
};

/// What the checks need to know of the robot a mission names.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotFacts {
    pub name: String,
    /// The arm joints, in order.
    pub joints: Vec<String>,
    /// Each arm joint's limits, in the order of `joints`.
    pub ranges: Vec<JointRange>,
    /// The arm joints without position limits (continuous).
    pub unlimited: Vec<String>,
    /// The number of control inputs: columns of J̄ (δ_mob + δ_st + n_m).
    pub inputs: usize,
    pub delta_mob: usize,
    /// For each operational space (in [`crate::ir::Operational::ALL`]'s order), the largest rank of
    /// J̄ found over the robot's configurations: how many of its coordinates the robot can
    /// move independently (its degree of manipulability in that space).
    pub ranks: [usize; 4],
    /// How far the tool's x axis is from the horizontal at the home configuration, degrees
    /// (the yaw of `position_yaw` is its heading: undefined at 90°).
    pub tool_x_elevation_deg: f64,
    /// An upper bound of the end-effector's speed over every configuration, m/s, from the
    /// velocity limits (∞ when some input has none).
    pub max_tool_speed: f64,
    /// The robot measures the end-effector force.
    pub force_sensor: bool,
    /// Some wheel has a friction coefficient (a slip margin).
    pub friction: bool,
    /// Its tip-over margin at rest at home, m (the robot file's payload included; `None`
    /// without a support polygon — contact points that span none: no tip-over margin at all —
    /// and −∞ when not pressed on the ground).
    pub home_tip_margin: Option<f64>,
    /// The named signals its backend provides.
    pub signals: Vec<String>,
    /// What holding a payload still at home takes of the arm's joints.
    pub holding: Holding,
}

impl RobotFacts {
    /// The robot's contact points span a support polygon (a tip-over margin).
    pub fn support_polygon(&self) -> bool {
        self.home_tip_margin.is_some()
    }
}

/// The arm at the robot's home configuration, for what a payload asks of its joints: each arm
/// coordinate's torque against gravity without a payload, N·m, its column of the tool's
/// Jacobian (linear velocity of the tool point, angular velocity; world), and the tool's
/// rotation in the world. Holding a mass m at c in the tool frame adds
/// −m (J_v·g + J_ω·((R c) × g)) to each, g the gravity (0, 0, −9.81) m/s².
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Holding {
    pub gravity: Vec<f64>,
    pub jacobian: Vec<[f64; 6]>,
    pub tool_rotation: [[f64; 3]; 3],
}

impl Holding {
    /// Each arm coordinate's torque against gravity holding `mass` (kg) at `com` (tool frame).
    pub fn torques(&self, mass: f64, com: [f64; 3]) -> impl Iterator<Item = f64> + '_ {
        let r = &self.tool_rotation;
        let rc: [f64; 3] = r.map(|row| row.iter().zip(&com).map(|(a, b)| a * b).sum());
        // (R c) × g with g = (0, 0, −G).
        const G: f64 = 9.81;
        let arm = [-rc[1] * G, rc[0] * G, 0.0];
        self.gravity.iter().zip(&self.jacobian).map(move |(t0, j)| {
            let lin = -G * j[2];
            let ang = j[3] * arm[0] + j[4] * arm[1] + j[5] * arm[2];
            t0 - mass * (lin + ang)
        })
    }
}

/// An arm joint's limits, SI (radians or metres; infinite where there is none).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointRange {
    pub lower: f64,
    pub upper: f64,
    pub velocity: f64,
    pub effort: f64,
    pub prismatic: bool,
}

/// What the checks need to know of the scene.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SceneFacts {
    pub surfaces: Vec<String>,
}

pub struct Facts<'a> {
    /// `None` when the robot could not be loaded (that was reported).
    pub robot: Option<RobotFacts>,
    /// `None` when the mission has no scene or it could not be loaded.
    pub scene: Option<SceneFacts>,
    /// Whether a file named in the mission (relative to the mission file) can be read.
    pub exists: &'a mut dyn FnMut(&str) -> bool,
}

impl std::fmt::Debug for Facts<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Facts")
            .field("robot", &self.robot)
            .field("scene", &self.scene)
            .finish_non_exhaustive()
    }
}

/// Every problem of the compiled mission against `facts`, in source order.
pub fn check(compiled: &crate::Compiled, facts: &mut Facts<'_>) -> Vec<Diagnostic> {
    let Some(m) = &compiled.ast.mission else {
        return Vec::new();
    };
    let mut c = FactsCheck::begin(m, facts.robot.as_ref(), facts.scene.as_ref());
    for t in m.tasks() {
        c.task(t, facts.exists);
    }
    c.end()
}

/// The checks against the facts, the tasks taken one at a time (as [`crate::check`]'s
/// `MissionCheck`): the robot's, the scene's surfaces, the teleop inputs' files, each kind's
/// diagnostics apart until [`FactsCheck::end`] puts them in source order.
pub(crate) struct FactsCheck<'f> {
    robot: Option<(&'f RobotFacts, std::collections::HashSet<&'f str>)>,
    scene: Option<(&'f SceneFacts, std::collections::HashSet<&'f str>)>,
    robot_searches: crate::suggest::Searches,
    scene_searches: crate::suggest::Searches,
    /// The robot's, the surfaces', the inputs' diagnostics.
    out: [Vec<Diagnostic>; 3],
}

impl<'f> FactsCheck<'f> {
    /// The checks of the mission's other items.
    pub(crate) fn begin(
        m: &ast::Mission,
        robot: Option<&'f RobotFacts>,
        scene: Option<&'f SceneFacts>,
    ) -> Self {
        let mut c = FactsCheck {
            robot: robot.map(|r| (r, r.signals.iter().map(String::as_str).collect())),
            scene: scene.map(|s| (s, s.surfaces.iter().map(String::as_str).collect())),
            robot_searches: crate::suggest::Searches::new(),
            scene_searches: crate::suggest::Searches::new(),
            out: Default::default(),
        };
        if let Some((r, _)) = c.robot {
            robot_mission(m, r, &c.robot_searches, &mut c.out[0]);
        }
        for co in m.constraints() {
            for a in &co.potential.args {
                if let Arg::Normal(Direction::Surface(s)) = a {
                    c.surface(s);
                }
            }
        }
        c
    }

    fn surface(&mut self, surface: &ast::Ident) {
        if let Some((s, known)) = &self.scene
            && !known.contains(surface.node.as_str())
        {
            self.out[1].push(crate::codes::check::unknown_surface(
                &surface.node,
                self.scene_searches.allow(&s.surfaces[..]),
                surface.span,
            ));
        }
    }

    /// The checks of the next task; `exists`: whether a file named in the mission can be read.
    pub(crate) fn task(&mut self, t: &ast::Task, exists: &mut dyn FnMut(&str) -> bool) {
        if let Some((r, signals)) = &self.robot {
            robot_task(t, r, signals, &self.robot_searches, &mut self.out[0]);
        }
        for st in &t.body {
            match st {
                Statement::Move(mv) => {
                    if let Path::Tangent { surface, .. } = &mv.path {
                        self.surface(surface);
                    }
                }
                Statement::Push(p) => self.surface(&p.surface),
                Statement::Use(u) => {
                    if let Some((_, s)) = &u.within {
                        self.surface(s);
                    }
                }
                _ => {}
            }
        }
        for st in &t.body {
            if let Statement::Teleop(tp) = st
                && !tp.source.node.trim().is_empty()
                && !exists(&tp.source.node)
            {
                self.out[2].push(crate::codes::check::input_not_found(
                    &tp.source.node,
                    tp.source.span,
                ));
            }
        }
    }

    /// Every diagnostic, in source order.
    pub(crate) fn end(self) -> Vec<Diagnostic> {
        let mut out: Vec<Diagnostic> = self.out.into_iter().flatten().collect();
        out.sort_by_key(|d| d.labels.first().map_or(0, |l| l.span.start));
        out
    }
}

/// Beyond this elevation of the tool's x axis the yaw's rate row is more than twice as
/// sensitive to tilting as to turning about z (|c_xy| = tan(elevation)).
const YAW_ELEVATION_DEG: f64 = 60.0;

/// The span of the first of the mission's items that `pick` takes, or the mission's name.
fn item_span(m: &ast::Mission, pick: impl Fn(&Item) -> Option<Span>) -> Span {
    m.items.iter().find_map(pick).unwrap_or(m.name.span)
}

/// The checks against the robot of the mission's other items.
fn robot_mission(
    m: &ast::Mission,
    r: &RobotFacts,
    searches: &crate::suggest::Searches,
    out: &mut Vec<Diagnostic>,
) {
    let op = m.operational();
    let op_span = item_span(m, |i| match i {
        Item::Operational(n) => Some(n.span),
        _ => None,
    });
    if op.dim() > r.inputs {
        out.push(crate::codes::check::operational_too_large(
            &r.name,
            r.inputs,
            op.dim(),
            op_span,
            op.name(),
            r.delta_mob,
            r.joints.len(),
        ));
    }
    if let Some(rank) = crate::ir::Operational::ALL
        .iter()
        .position(|&o| o == op)
        .and_then(|k| r.ranks.get(k).copied())
        .filter(|&rank| rank < op.dim() && op.dim() <= r.inputs)
    {
        let fits: Vec<&str> = crate::ir::Operational::ALL
            .iter()
            .zip(r.ranks)
            .filter(|(o, rank)| *rank >= o.dim())
            .map(|(o, _)| o.name())
            .collect();
        out.push(crate::codes::check::operational_rank(
            &r.name,
            rank,
            op.dim(),
            op.name(),
            &fits,
            op_span,
        ));
    }
    if op == crate::ir::Operational::PositionYaw && r.tool_x_elevation_deg > YAW_ELEVATION_DEG {
        out.push(crate::codes::check::yaw_ill_defined(
            &r.name,
            r.tool_x_elevation_deg,
            op_span,
        ));
    }
    if op.dim() == r.inputs
        && let Some(c) = m.constraints().next()
    {
        out.push(crate::codes::check::no_redundancy(
            &r.name,
            r.inputs,
            op.dim(),
            c.name.span,
            op_span,
        ));
    }
    if let Some(margin) = r.home_tip_margin.filter(|&x| x < 0.0) {
        let at = item_span(m, |i| match i {
            Item::Robot(s) => Some(s.span),
            _ => None,
        });
        out.push(crate::codes::check::unstable_at_home(&r.name, margin, at));
    }
    for c in m.constraints() {
        let kind = c.potential.kind.node.as_str();
        if (kind == "tip_over" || kind == "slip") && !r.support_polygon() {
            out.push(crate::codes::check::no_margin(
                &r.name,
                kind,
                false,
                c.potential.kind.span,
            ));
        }
        if kind == "slip" && !r.friction {
            out.push(crate::codes::check::no_margin(
                &r.name,
                kind,
                true,
                c.potential.kind.span,
            ));
        }
        if c.potential.kind.node != "joint_limits" {
            continue;
        }
        for a in &c.potential.args {
            if let Arg::Name(j) = a {
                if !r.joints.iter().any(|x| *x == *j.node) {
                    out.push(crate::codes::check::unknown_joint(
                        &r.name,
                        &j.node,
                        searches.allow(&r.joints[..]),
                        j.span,
                    ));
                } else if r.unlimited.iter().any(|x| *x == *j.node) {
                    out.push(crate::codes::check::unlimited_joint(
                        &r.name, &j.node, j.span,
                    ));
                }
            }
        }
    }
}

/// The checks against the robot of a task (`signals`: the robot's, as a set).
fn robot_task(
    t: &ast::Task,
    r: &RobotFacts,
    signals: &std::collections::HashSet<&str>,
    searches: &crate::suggest::Searches,
    out: &mut Vec<Diagnostic>,
) {
    {
        for st in &t.body {
            let vmax = match st {
                Statement::Move(mv) => Some(&mv.profile.vmax),
                Statement::Teleop(tp) => Some(&tp.limits.vmax),
                _ => None,
            };
            if let Some(q) = vmax
                && let Some((v, _)) = si_value(q)
                && v > r.max_tool_speed
            {
                out.push(crate::codes::check::beyond_limits(
                    v,
                    &r.name,
                    r.max_tool_speed,
                    q.span,
                ));
            }
            if let Statement::Push(p) = st
                && !r.force_sensor
            {
                out.push(no_force_sensor(r, p.span));
            }
            if let Statement::Carry(c) = st
                && let Some((mass, _)) = c.mass.as_ref().and_then(si_value)
                && mass > 0.0
            {
                let com = crate::units::carry_com_si(c);
                // The joint whose effort it exceeds by the most (relative).
                let worst = r
                    .holding
                    .torques(mass, com)
                    .zip(r.ranges.iter().zip(&r.joints))
                    .filter(|(t, (range, _))| t.abs() > range.effort)
                    .max_by(|a, b| {
                        (a.0.abs() / a.1.0.effort).total_cmp(&(b.0.abs() / b.1.0.effort))
                    });
                if let Some((t, (range, joint))) = worst {
                    out.push(crate::codes::check::payload_beyond_effort(
                        &r.name,
                        mass,
                        joint,
                        t.abs(),
                        range.effort,
                        c.span,
                    ));
                }
            }
            let Statement::Transition(tr) = st else {
                continue;
            };
            for atom in tr.guard.atoms() {
                match atom {
                    Guard::Contact(span) if !r.force_sensor => out.push(no_force_sensor(r, *span)),
                    Guard::Compare(c) if c.sensor.node == "force" && !r.force_sensor => {
                        out.push(no_force_sensor(r, c.sensor.span))
                    }
                    Guard::Compare(c) if c.sensor.node == "slip_margin" && !r.friction => out.push(
                        crate::codes::check::no_margin(&r.name, "slip_margin", true, c.sensor.span),
                    ),
                    Guard::Compare(c) if c.sensor.node == "tip_margin" && !r.support_polygon() => {
                        out.push(crate::codes::check::no_margin(
                            &r.name,
                            "tip_margin",
                            false,
                            c.sensor.span,
                        ))
                    }
                    Guard::Signal(c) if !signals.contains(c.sensor.node.as_str()) => {
                        out.push(crate::codes::check::unknown_signal(
                            &r.name,
                            &c.sensor.node,
                            searches.allow(&r.signals[..]),
                            c.sensor.span,
                        ));
                    }
                    _ => {}
                }
            }
        }
    }
}

fn no_force_sensor(r: &RobotFacts, span: Span) -> Diagnostic {
    crate::codes::check::no_force_sensor(&r.name, span)
}
