//! What an editor asks of a mission: where each name is defined and used (references, rename),
//! what the thing under the cursor is (hover), what may be written where the cursor is
//! (completion). Everything works on a file with errors: names from what the parser could read,
//! completion contexts from the text before the cursor.
//!
//! Offsets are bytes into the source; the language server converts them to an editor's
//! positions.

use crate::{
    ast::{self, Arg, ConstraintStmt, Direction, Guard, Item, Path, Statement},
    facts::{RobotFacts, SceneFacts},
    ir::{Operational, Sensor},
    keywords::{KEYWORDS, Kind},
    span::Span,
    units::{Dim, UNITS, si_value},
};

/// The language's reference, searched for a keyword's documentation.
const LANGUAGE_MD: &str = include_str!("../../docs/language.md");

/// What a name in a mission is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Role {
    /// A task or a final state (one namespace: a transition's target is either).
    State,
    Constraint,
    Param,
    /// A scene surface (`normal(board)`, `tangent(board)`, `within 0.2 m of board`).
    Surface,
    /// A potential's argument: an arm joint, or `platform`/`arm`.
    Argument,
    Sensor,
    /// A robot's named signal (`signal gripper_closed > 0.5`).
    Signal,
    /// A potential's kind (`obstacle_distance`, ...).
    Potential,
    /// A unit after a number.
    Unit,
    /// The choice of a header item (`control torque`, `operational pose`, ...).
    Choice,
    /// A file the mission names: its robot, its scene, a teleop input (the path as written).
    File,
}

impl Role {
    /// Whether a rename of one occurrence renames them all (names the mission defines).
    pub fn renamable(self) -> bool {
        matches!(self, Role::State | Role::Constraint | Role::Param)
    }
}

/// A name where it is written.
#[derive(Debug, Clone, PartialEq)]
pub struct Occurrence {
    pub role: Role,
    pub name: String,
    pub span: Span,
    /// Where the mission defines it (a task, a final state, a constraint, a parameter).
    pub definition: bool,
}

/// A number with its unit as written, for hover.
#[derive(Debug, Clone, PartialEq)]
struct Written {
    span: Span,
    si: Option<(f64, Dim)>,
}

/// Every name of a file and where, and its quantities.
#[derive(Debug, Clone, Default)]
pub struct Index {
    /// In source order.
    pub occurrences: Vec<Occurrence>,
    quantities: Vec<Written>,
    /// Definitions' whole spans (a constraint's block, a task), by the definition's name span.
    bodies: Vec<(Span, Span)>,
    /// The transitions' targets, with the task they leave.
    edges: Vec<(String, String)>,
    finals: Vec<(String, bool)>,
    /// Each constraint's indicator.
    indicators: Vec<(String, Sensor)>,
    /// The robot's and the scene's paths as written (relative to the mission's folder).
    pub robot: Option<String>,
    pub scene: Option<String>,
}

impl Index {
    /// Indexes `src` (whatever of it parses).
    pub fn of(src: &str) -> Index {
        let (file, _) = crate::parse::parse(src);
        let mut ix = Index::default();
        let refs = crate::References::of(&file);
        ix.robot = refs.robot.as_ref().map(|r| r.path.clone());
        ix.scene = refs.scene.as_ref().map(|r| r.path.clone());
        for f in refs.robot.iter().chain(&refs.scene).chain(&refs.inputs) {
            ix.push(Role::File, &f.path, f.span, false);
        }
        let Some(mut mission) = file.mission else {
            return ix;
        };
        for item in &mission.items {
            ix.item(item);
        }
        for item in &mut mission.items {
            for q in item.quantities_mut() {
                match &q.param {
                    Some(p) => {
                        let definition = false;
                        ix.push(Role::Param, &p.node, p.span, definition);
                    }
                    None => {
                        if let Some(u) = &q.unit {
                            ix.push(Role::Unit, &u.node, u.span, false);
                        }
                        ix.quantities.push(Written {
                            span: q.span,
                            si: si_value(q),
                        });
                    }
                }
            }
            // A parameter's default is not among its item's quantities unless it names
            // another parameter.
            if let Item::Param(p) = item
                && p.default.param.is_none()
            {
                if let Some(u) = &p.default.unit {
                    ix.push(Role::Unit, &u.node, u.span, false);
                }
                ix.quantities.push(Written {
                    span: p.default.span,
                    si: si_value(&p.default),
                });
            }
        }
        ix.occurrences
            .sort_by_key(|o| (o.span.start, std::cmp::Reverse(o.span.end)));
        ix
    }

    fn push(&mut self, role: Role, name: &str, span: Span, definition: bool) {
        self.occurrences.push(Occurrence {
            role,
            name: name.to_string(),
            span,
            definition,
        });
    }

    fn comparison(&mut self, c: &ast::Comparison, signal: bool) {
        let role = if signal { Role::Signal } else { Role::Sensor };
        self.push(role, &c.sensor.node, c.sensor.span, false);
    }

    fn item(&mut self, item: &Item) {
        match item {
            Item::Task(t) => {
                self.push(Role::State, &t.name.node, t.name.span, true);
                self.bodies.push((t.name.span, t.span));
                for st in &t.body {
                    self.statement(&t.name.node, st);
                }
            }
            Item::Final(f) => {
                self.push(Role::State, &f.name.node, f.name.span, true);
                self.bodies.push((f.name.span, f.span));
                self.finals
                    .push((f.name.node.to_string(), f.failure.is_some()));
            }
            Item::Param(p) => {
                self.push(Role::Param, &p.name.node, p.name.span, true);
                self.bodies.push((p.name.span, p.span));
            }
            Item::Constraint(c) => {
                self.push(Role::Constraint, &c.name.node, c.name.span, true);
                self.bodies.push((c.name.span, c.span));
                let kind = c.potential.kind.node.as_str();
                self.push(Role::Potential, kind, c.potential.kind.span, false);
                if let Some(s) = crate::check::indicator_of(kind) {
                    self.indicators.push((c.name.node.to_string(), s));
                }
                for a in &c.potential.args {
                    match a {
                        Arg::Name(n) => self.push(Role::Argument, &n.node, n.span, false),
                        Arg::Normal(Direction::Surface(s)) => {
                            self.push(Role::Surface, &s.node, s.span, false)
                        }
                        Arg::Normal(Direction::Vector(..)) => {}
                    }
                }
                for st in &c.body {
                    if let ConstraintStmt::Activate(t) | ConstraintStmt::Release(t) = st {
                        self.comparison(t, false);
                    }
                }
            }
            Item::SlowDown(c) => self.comparison(c, false),
            Item::Control(n) | Item::Weight(n) | Item::Operational(n) => {
                self.push(Role::Choice, &n.node, n.span, false)
            }
            _ => {}
        }
    }

    fn statement(&mut self, task: &str, st: &Statement) {
        match st {
            Statement::Move(m) => {
                if let Path::Tangent { surface, .. } = &m.path {
                    self.push(Role::Surface, &surface.node, surface.span, false);
                }
            }
            Statement::Push(p) => self.push(Role::Surface, &p.surface.node, p.surface.span, false),
            Statement::Use(u) => {
                self.push(
                    Role::Constraint,
                    &u.constraint.node,
                    u.constraint.span,
                    false,
                );
                if let Some((_, s)) = &u.within {
                    self.push(Role::Surface, &s.node, s.span, false);
                }
            }
            Statement::Ignore(c) => self.push(Role::Constraint, &c.node, c.span, false),
            Statement::Transition(tr) => {
                for atom in tr.guard.atoms() {
                    match atom {
                        Guard::Compare(c) => self.comparison(c, false),
                        Guard::Signal(c) => self.comparison(c, true),
                        _ => {}
                    }
                }
                self.push(Role::State, &tr.target.node, tr.target.span, false);
                self.edges
                    .push((task.to_string(), tr.target.node.to_string()));
            }
            Statement::Hold(_) | Statement::Teleop(_) | Statement::Carry(_) => {}
        }
    }

    /// The name at byte `at` (its span holds `at`, or ends there: a cursor just after a name).
    pub fn at(&self, at: usize) -> Option<&Occurrence> {
        self.occurrences
            .iter()
            .filter(|o| o.span.start <= at && at <= o.span.end)
            .min_by_key(|o| o.span.len())
    }

    /// Every occurrence of the same name in the same role (the definition included), in
    /// source order.
    pub fn references(&self, of: &Occurrence) -> Vec<&Occurrence> {
        self.occurrences
            .iter()
            .filter(|o| o.role == of.role && o.name == of.name)
            .collect()
    }

    /// Where the name is defined in the mission.
    pub fn definition(&self, of: &Occurrence) -> Option<&Occurrence> {
        self.occurrences
            .iter()
            .find(|o| o.definition && o.role == of.role && o.name == of.name)
    }

    fn body(&self, definition: Span) -> Option<Span> {
        self.bodies
            .iter()
            .find(|(n, _)| *n == definition)
            .map(|&(_, b)| b)
    }
}

/// Why a rename is refused.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RenameError(pub String);

/// The spans to replace by `new_name` to rename the task, final state, constraint or
/// parameter at `at`: its definition and every use.
pub fn rename(src: &str, at: usize, new_name: &str) -> Result<Vec<Span>, RenameError> {
    let ix = Index::of(src);
    let Some(o) = ix.at(at) else {
        return Err(RenameError("no name here".into()));
    };
    if !o.role.renamable() {
        return Err(RenameError(format!(
            "`{}` is not defined by the mission: only tasks, final states, constraints and \
             parameters are renamed",
            o.name
        )));
    }
    let mut chars = new_name.chars();
    let ident = chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_');
    if !ident {
        return Err(RenameError(format!(
            "`{new_name}` is not a name: a letter or `_`, then letters, digits or `_`"
        )));
    }
    if crate::keywords::is_reserved(new_name) {
        return Err(RenameError(format!(
            "`{new_name}` is reserved by the language"
        )));
    }
    if new_name != o.name
        && ix
            .occurrences
            .iter()
            .any(|x| x.definition && x.role == o.role && x.name == new_name)
    {
        return Err(RenameError(format!(
            "the mission already defines `{new_name}`"
        )));
    }
    Ok(ix.references(o).iter().map(|x| x.span).collect())
}

/// What the cursor is on, as Markdown: a keyword's documentation (docs/language.md), a
/// quantity in SI, a constraint's definition, a parameter's value, a state's transitions, a
/// joint's limits from the robot.
pub fn hover(
    src: &str,
    at: usize,
    robot: Option<&RobotFacts>,
    scene: Option<&SceneFacts>,
) -> Option<(Span, String)> {
    let ix = Index::of(src);
    if let Some(o) = ix.at(at) {
        if let Some(text) = name_hover(&ix, src, o, robot, scene) {
            return Some((o.span, text));
        }
    }
    if let Some(q) = ix
        .quantities
        .iter()
        .find(|q| q.span.start <= at && at <= q.span.end)
    {
        let written = src.get(q.span.start..q.span.end)?.trim();
        return Some((q.span, quantity_hover(written, q.si)));
    }
    let (word, span) = word_at(src, at)?;
    keyword_doc(word).map(|doc| (span, doc))
}

fn si_text(si: Option<(f64, Dim)>) -> String {
    match si {
        Some((v, dim)) if dim == Dim::NONE => format!("{v} ({dim})"),
        Some((v, dim)) => {
            let unit = dim.example_unit().unwrap_or("SI");
            format!("{v} {unit} ({dim})")
        }
        None => "no value wmm knows".into(),
    }
}

fn quantity_hover(written: &str, si: Option<(f64, Dim)>) -> String {
    format!("`{written}` = {}", si_text(si))
}

fn code_block(text: &str) -> String {
    const LINES: usize = 14;
    let lines: Vec<&str> = text.lines().collect();
    let mut out = String::from("```wmm\n");
    for l in lines.iter().take(LINES) {
        out.push_str(l);
        out.push('\n');
    }
    if lines.len() > LINES {
        out.push_str("    ...\n");
    }
    out.push_str("```");
    out
}

fn name_hover(
    ix: &Index,
    src: &str,
    o: &Occurrence,
    robot: Option<&RobotFacts>,
    scene: Option<&SceneFacts>,
) -> Option<String> {
    let uses = ix.references(o).iter().filter(|x| !x.definition).count();
    let definition = || {
        ix.definition(o)
            .and_then(|d| ix.body(d.span))
            .and_then(|b| src.get(b.start..b.end))
    };
    Some(match o.role {
        Role::State => {
            let from: Vec<&str> = ix
                .edges
                .iter()
                .filter(|(_, to)| *to == o.name)
                .map(|(from, _)| from.as_str())
                .collect();
            let entered = if from.is_empty() {
                "entered from no task".to_string()
            } else {
                let mut names: Vec<&str> = from.clone();
                names.dedup();
                format!("entered from {}", quoted(&names))
            };
            match ix.finals.iter().find(|(n, _)| *n == o.name) {
                Some((_, failure)) => format!(
                    "final state `{}` ({}): {entered}",
                    o.name,
                    if *failure {
                        "failure, exit 3"
                    } else {
                        "success, exit 0"
                    }
                ),
                None => match ix.definition(o) {
                    Some(_) => {
                        let out = ix.edges.iter().filter(|(f, _)| *f == o.name).count();
                        format!(
                            "task `{}`: {out} transition{}, {entered}",
                            o.name,
                            if out == 1 { "" } else { "s" }
                        )
                    }
                    None => format!("`{}`: no task or final state has this name", o.name),
                },
            }
        }
        Role::Constraint => match definition() {
            Some(text) => {
                let indicator = ix
                    .indicators
                    .iter()
                    .find(|(n, _)| *n == o.name)
                    .map(|(_, s)| format!("; its indicator `{}`", s.name()))
                    .unwrap_or_default();
                format!(
                    "constraint `{}` (used by {uses} statement{}{indicator})\n\n{}",
                    o.name,
                    if uses == 1 { "" } else { "s" },
                    code_block(text)
                )
            }
            None => format!("`{}`: no constraint has this name", o.name),
        },
        Role::Param => {
            let value = ix
                .definition(o)
                .and_then(|d| ix.body(d.span))
                .and_then(|b| {
                    ix.quantities
                        .iter()
                        .find(|q| b.start <= q.span.start && q.span.end <= b.end)
                })
                .and_then(|q| {
                    Some(quantity_hover(
                        src.get(q.span.start..q.span.end)?.trim(),
                        q.si,
                    ))
                });
            match value {
                Some(v) => format!(
                    "parameter `{}`: {v}; used {uses} time{}; `wmm run --set {}=VALUE` overrides it",
                    o.name,
                    if uses == 1 { "" } else { "s" },
                    o.name
                ),
                None => match definition() {
                    Some(text) => format!("parameter `{}`\n\n{}", o.name, code_block(text)),
                    None => format!("`{}`: not a parameter of this mission", o.name),
                },
            }
        }
        Role::Argument => match (o.name.as_str(), robot) {
            ("platform", _) => "`platform`: the mobile platform's footprint".into(),
            ("arm", _) => "`arm`: the arm's links".into(),
            (joint, Some(r)) => match r.joints.iter().position(|j| j == joint) {
                Some(k) => joint_hover(r, k),
                None => format!("the robot `{}` has no joint `{joint}`", r.name),
            },
            (joint, None) => format!("`{joint}`: a joint of the robot (the robot did not load)"),
        },
        Role::Surface => match scene {
            Some(s) if s.surfaces.contains(&o.name) => {
                format!("surface `{}` of the scene", o.name)
            }
            Some(_) => format!("the scene has no surface `{}`", o.name),
            None => format!("`{}`: a scene surface (no scene loaded)", o.name),
        },
        Role::Signal => match robot {
            Some(r) if r.signals.contains(&o.name) => {
                format!(
                    "signal `{}`, published by the robot `{}`'s driver",
                    o.name, r.name
                )
            }
            Some(r) => format!("the robot `{}` provides no signal `{}`", r.name, o.name),
            None => format!("signal `{}` of the robot's driver", o.name),
        },
        Role::File => match (robot, ix.occurrences.iter().find(|x| x.role == Role::File)) {
            (Some(r), Some(first)) if first.span == o.span && ix.robot.is_some() => format!(
                "robot `{}`: {} arm joint{} ({}), {} control inputs",
                r.name,
                r.joints.len(),
                if r.joints.len() == 1 { "" } else { "s" },
                r.joints.join(", "),
                r.inputs
            ),
            _ => match scene {
                Some(sc) if ix.scene.as_deref() == Some(o.name.as_str()) => {
                    let names: Vec<&str> = sc.surfaces.iter().map(String::as_str).collect();
                    format!("scene `{}`: surfaces {}", o.name, quoted(&names))
                }
                _ => format!("the file `{}`, relative to the mission's folder", o.name),
            },
        },
        Role::Sensor | Role::Potential | Role::Choice => keyword_doc(&o.name)?,
        Role::Unit => return None,
    })
}

fn joint_hover(r: &RobotFacts, k: usize) -> String {
    let name = r.joints.get(k).map_or("", String::as_str);
    let Some(l) = r.ranges.get(k) else {
        return format!("joint `{name}` of the robot `{}`", r.name);
    };
    let (unit, rate) = if l.prismatic {
        ("m", "m/s")
    } else {
        ("rad", "rad/s")
    };
    let mut out = format!("joint `{name}` of the robot `{}`: ", r.name);
    if (l.upper - l.lower).is_finite() {
        out.push_str(&format!("position in [{}, {}] {unit}", l.lower, l.upper));
        if !l.prismatic {
            out.push_str(&format!(
                " ([{:.1}°, {:.1}°])",
                l.lower.to_degrees(),
                l.upper.to_degrees()
            ));
        }
    } else {
        out.push_str("continuous (no position limits)");
    }
    if l.velocity.is_finite() {
        out.push_str(&format!(", velocity ≤ {} {rate}", l.velocity));
    }
    if l.effort.is_finite() {
        let force = if l.prismatic { "N" } else { "N·m" };
        out.push_str(&format!(", effort ≤ {} {force}", l.effort));
    }
    out
}

fn quoted(names: &[&str]) -> String {
    names
        .iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The identifier (letters, digits, `_`) around byte `at`, and its span.
pub fn word_at(text: &str, at: usize) -> Option<(&str, Span)> {
    let is_word = |c: char| c.is_alphanumeric() || c == '_';
    let mut at = at.min(text.len());
    while !text.is_char_boundary(at) {
        at -= 1;
    }
    let before = text.get(..at)?;
    let after = text.get(at..)?;
    let start = before
        .char_indices()
        .rev()
        .take_while(|&(_, c)| is_word(c))
        .last()
        .map_or(at, |(k, _)| k);
    let end = after
        .char_indices()
        .find(|&(_, c)| !is_word(c))
        .map_or(text.len(), |(k, _)| at + k);
    let word = text.get(start..end)?;
    (start < end).then_some((word, Span::new(start, end)))
}

/// The prose of docs/language.md a hover can quote: each bullet (its continuation lines
/// joined) and each table row, with its section.
fn doc_entries() -> &'static [(String, &'static str)] {
    static ENTRIES: std::sync::OnceLock<Vec<(String, &'static str)>> = std::sync::OnceLock::new();
    ENTRIES.get_or_init(|| {
        let lines: Vec<&'static str> = LANGUAGE_MD.lines().collect();
        let mut out = Vec::new();
        let mut section = "";
        let mut in_code = false;
        for (k, line) in lines.iter().enumerate() {
            if line.starts_with("```") {
                in_code = !in_code;
            } else if in_code {
            } else if let Some(h) = line.strip_prefix("## ") {
                section = h;
            } else if let Some(rest) = line.strip_prefix("- ") {
                let mut text = rest.to_string();
                for more in lines.iter().skip(k + 1) {
                    match more.strip_prefix("  ") {
                        Some(m) if !m.trim().is_empty() && !m.starts_with("- ") => {
                            text.push(' ');
                            text.push_str(m.trim());
                        }
                        _ => break,
                    }
                }
                out.push((text, section));
            } else if let Some(rest) = line.strip_prefix("| ")
                && !rest.starts_with("---")
            {
                let cells: Vec<&str> = rest
                    .trim_end_matches('|')
                    .split(" | ")
                    .map(str::trim)
                    .collect();
                out.push((cells.join(" — "), section));
            }
        }
        out
    })
}

/// The grammar's rules (the EBNF block of docs/language.md), line by line.
fn grammar_lines() -> impl Iterator<Item = &'static str> {
    let mut in_code = false;
    LANGUAGE_MD.lines().filter(move |line| {
        if line.starts_with("```") {
            in_code = line.starts_with("```ebnf");
            return false;
        }
        in_code
    })
}

/// Whether `text` holds `` `word `` not followed by more of a name.
fn ticked_at(text: &str, word: &str) -> Option<usize> {
    let ticked = format!("`{word}");
    text.match_indices(&ticked).map(|(k, _)| k).find(|&k| {
        text.get(k + ticked.len()..)
            .and_then(|after| after.chars().next())
            .is_none_or(|c| !(c.is_alphanumeric() || c == '_'))
    })
}

/// A keyword's, a sensor's, a potential's or a choice's documentation: its rule of the grammar
/// and the bullet or table row of docs/language.md that explains it (one that starts with it,
/// else the first that names it), with its section.
pub fn keyword_doc(word: &str) -> Option<String> {
    let quoted_kw = format!("\"{word}\"");
    let is_word = |w: &str| w == word;
    let rule = grammar_lines()
        .find(|l| l.contains(&quoted_kw))
        .or_else(|| {
            // A choice of a header item: the rule whose comment lists it.
            grammar_lines().find(|l| {
                l.split_once("(*").is_some_and(|(_, c)| {
                    c.split(|c: char| !(c.is_alphanumeric() || c == '_'))
                        .any(is_word)
                })
            })
        });
    let entries = doc_entries();
    // A definition's form: `` `ignore C`: ... `` (the closing backtick before a colon).
    let defines = |t: &str| {
        let mut from = 0;
        while let Some(k) = t.get(from..).and_then(|rest| ticked_at(rest, word)) {
            let at = from + k + 1;
            let close = t.get(at..).and_then(|r| r.find('`')).map(|c| at + c);
            if close
                .and_then(|c| t.get(c + 1..))
                .is_some_and(|r| r.starts_with(':'))
            {
                return true;
            }
            from = at;
        }
        false
    };
    let prose = entries
        .iter()
        .find(|(t, _)| ticked_at(t, word) == Some(0))
        .or_else(|| entries.iter().find(|(t, _)| defines(t)))
        .or_else(|| entries.iter().find(|(t, _)| ticked_at(t, word).is_some()));
    if rule.is_none() && prose.is_none() {
        return None;
    }
    let mut out = String::new();
    if let Some(r) = rule {
        out.push_str("```ebnf\n");
        out.push_str(r.trim());
        out.push_str("\n```\n");
    }
    if let Some((text, section)) = prose {
        out.push('\n');
        out.push_str(text);
        out.push_str(&format!("\n\n*docs/language.md, {section}*"));
    }
    Some(out)
}

/// What a completion offers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CompletionKind {
    Keyword,
    State,
    Constraint,
    Param,
    Unit,
    Sensor,
    Potential,
    Joint,
    Surface,
    Signal,
    Choice,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Completion {
    pub label: String,
    pub kind: CompletionKind,
    pub detail: String,
}

/// The block the cursor is in, by the innermost `{` still open before it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Block {
    Outside,
    Mission,
    Task,
    Constraint,
}

/// The text before `at` with comments and strings blanked (same length), so that braces and
/// words are read as the parser reads them.
fn code_before(src: &str, at: usize) -> String {
    let mut at = at.min(src.len());
    while !src.is_char_boundary(at) {
        at -= 1;
    }
    let text = src.get(..at).unwrap_or_default();
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars().peekable();
    let (mut comment, mut string) = (false, false);
    while let Some(c) = chars.next() {
        if c == '\n' {
            comment = false;
            string = false;
            out.push(c);
        } else if comment {
            out.push(' ');
        } else if string {
            string = c != '"';
            out.push(if string { ' ' } else { '"' });
        } else if c == '/' && chars.peek() == Some(&'/') {
            comment = true;
            out.push(' ');
        } else {
            string = c == '"';
            out.push(c);
        }
    }
    out
}

fn block(code: &str) -> Block {
    let mut stack: Vec<Block> = Vec::new();
    let mut line_start = 0;
    for (k, c) in code.char_indices() {
        match c {
            '\n' => line_start = k + 1,
            '{' => {
                let line = code.get(line_start..k).unwrap_or_default().trim_start();
                let first = line.split_whitespace().next().unwrap_or_default();
                stack.push(match first {
                    "mission" => Block::Mission,
                    "task" => Block::Task,
                    "constraint" => Block::Constraint,
                    _ => Block::Outside,
                });
            }
            '}' => {
                stack.pop();
            }
            _ => {}
        }
    }
    stack.last().copied().unwrap_or(Block::Outside)
}

const ITEMS: &[(&str, &str)] = &[
    ("robot", "robot \"FILE\""),
    ("scene", "scene \"FILE\""),
    ("period", "period 10 ms"),
    ("actuator", "actuator period 5 ms"),
    ("control", "control kinematic | torque"),
    (
        "operational",
        "operational planar | position | position_yaw | pose",
    ),
    ("weight", "weight identity | inertia"),
    ("blend", "blend 0.5 s"),
    ("slow_down", "slow_down when alpha < 0.2"),
    ("alpha_max", "alpha_max 1 | armijo"),
    ("takeover", "takeover margin 0.5 dwell 0.3 s"),
    ("contact", "contact at 1 N"),
    ("constraint", "constraint NAME = POTENTIAL { ... }"),
    ("param", "param NAME = VALUE"),
    ("task", "task NAME { ... }"),
    ("final", "final NAME [success | failure]"),
];

const STATEMENTS: &[(&str, &str)] = &[
    ("move", "move to (X, Y) trapezoid(vmax V, amax A)"),
    ("hold", "hold: keep the end-effector where the task began"),
    ("push", "push F along normal(S)"),
    ("teleop", "teleop \"FILE\" limits(vmax V, amax A)"),
    ("use", "use CONSTRAINT [within D of S]"),
    ("ignore", "ignore CONSTRAINT"),
    ("carry", "carry MASS [at (X, Y, Z)] | carry none"),
    ("on", "on GUARD [for T] -> STATE"),
];

const CONSTRAINT_STATEMENTS: &[(&str, &str)] = &[
    ("gain", "gain K"),
    ("activate", "activate when SENSOR < X"),
    ("release", "release when SENSOR > Y"),
    ("blend", "blend T"),
    ("takeover", "takeover margin M dwell D"),
    ("filter_gain", "filter_gain G"),
];

/// Words after which a quantity is written: a parameter's name may stand there.
const BEFORE_QUANTITY: &[&str] = &[
    "vmax",
    "amax",
    "wmax",
    "wamax",
    "period",
    "blend",
    "gain",
    "for",
    "within",
    "by",
    "push",
    "release",
    "margin",
    "dwell",
    "kp",
    "ki",
    "filter_gain",
    "alpha_max",
    "at",
    "<",
    "<=",
    ">",
    ">=",
    "(",
    ",",
];

/// What may be written at byte `at` of `src`: keywords in place, the mission's states,
/// constraints and parameters, units, sensors, potentials, the robot's joints and signals and
/// the scene's surfaces.
pub fn complete(
    src: &str,
    at: usize,
    robot: Option<&RobotFacts>,
    scene: Option<&SceneFacts>,
) -> Vec<Completion> {
    let code = code_before(src, at);
    let line = code.rsplit('\n').next().unwrap_or_default();
    // The word being typed, and the text before it on its line.
    let typed_len = line
        .chars()
        .rev()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .map(char::len_utf8)
        .sum::<usize>();
    let before = line.get(..line.len() - typed_len).unwrap_or_default();
    let typed = line.get(line.len() - typed_len..).unwrap_or_default();
    let tokens = tokens(before);
    let last = tokens.last().copied().unwrap_or_default();
    let ix = Index::of(src);
    let defined = |role: Role| -> Vec<String> {
        let mut v: Vec<String> = ix
            .occurrences
            .iter()
            .filter(|o| o.definition && o.role == role)
            .map(|o| o.name.clone())
            .collect();
        v.dedup();
        v
    };
    let mut out = Vec::new();
    let mut add = |label: &str, kind: CompletionKind, detail: String| {
        if label.starts_with(typed) && !out.iter().any(|c: &Completion| c.label == label) {
            out.push(Completion {
                label: label.to_string(),
                kind,
                detail,
            });
        }
    };
    let sensors = |add: &mut dyn FnMut(&str, CompletionKind, String)| {
        for s in Sensor::ALL {
            add(
                s.name(),
                CompletionKind::Sensor,
                format!("sensor, {}", crate::units::sensor_dim(s)),
            );
        }
    };
    let params = |add: &mut dyn FnMut(&str, CompletionKind, String)| {
        for p in defined(Role::Param) {
            add(&p, CompletionKind::Param, "parameter".into());
        }
    };
    let surfaces = |add: &mut dyn FnMut(&str, CompletionKind, String)| {
        for s in scene.map(|s| s.surfaces.as_slice()).unwrap_or_default() {
            add(s, CompletionKind::Surface, "scene surface".into());
        }
    };
    // After a number: its unit.
    let after_number =
        before.ends_with(' ') && last.trim_start_matches(['(', ',']).parse::<f64>().is_ok();
    let open_paren = before
        .rfind('(')
        .filter(|&p| !before.get(p..).unwrap_or_default().contains(')'));
    let call = open_paren.map(|p| {
        let head = before.get(..p).unwrap_or_default().trim_end();
        let start = head
            .rfind(|c: char| !(c.is_alphanumeric() || c == '_'))
            .map_or(0, |k| k + 1);
        head.get(start..).unwrap_or_default()
    });
    if after_number {
        for u in UNITS {
            add(u.name, CompletionKind::Unit, format!("{}", u.dim));
        }
        return out;
    }
    match (last, call) {
        ("->", _) => {
            for s in defined(Role::State) {
                let kind = if ix.finals.iter().any(|(n, _)| *n == s) {
                    "final state"
                } else {
                    "task"
                };
                add(&s, CompletionKind::State, kind.into());
            }
        }
        ("use" | "ignore", _) if tokens.len() == 1 => {
            for c in defined(Role::Constraint) {
                add(&c, CompletionKind::Constraint, "constraint".into());
            }
        }
        ("signal", _) => {
            for s in robot.map(|r| r.signals.as_slice()).unwrap_or_default() {
                add(s, CompletionKind::Signal, "the robot's signal".into());
            }
        }
        ("=", _) if tokens.first() == Some(&"constraint") => {
            for p in crate::check::POTENTIALS {
                add(p, CompletionKind::Potential, "potential".into());
            }
        }
        ("control", _) if tokens.len() == 1 => {
            for c in ["kinematic", "torque"] {
                add(c, CompletionKind::Choice, "control".into());
            }
        }
        ("weight", _) if tokens.len() == 1 => {
            for c in ["identity", "inertia"] {
                add(c, CompletionKind::Choice, "weight".into());
            }
        }
        ("operational", _) if tokens.len() == 1 => {
            for o in Operational::ALL {
                add(o.name(), CompletionKind::Choice, "operational space".into());
            }
        }
        ("of", _) => surfaces(&mut add),
        ("when" | "on" | "and" | "or" | "not" | "(", _) if in_guard(&tokens) => {
            sensors(&mut add);
            if tokens.first() == Some(&"on") {
                for k in ["done", "contact", "signal", "not"] {
                    add(k, CompletionKind::Keyword, "guard".into());
                }
            }
        }
        (_, Some("joint_limits")) => {
            for j in robot.map(|r| r.joints.as_slice()).unwrap_or_default() {
                add(j, CompletionKind::Joint, "arm joint".into());
            }
        }
        (_, Some("obstacle_distance")) => {
            add(
                "platform",
                CompletionKind::Keyword,
                "the platform's footprint".into(),
            );
            add("arm", CompletionKind::Keyword, "the arm's links".into());
        }
        (_, Some("normal" | "tangent")) => surfaces(&mut add),
        (_, Some("impact_reduction")) => {
            add("normal", CompletionKind::Keyword, "normal(SURFACE)".into())
        }
        (_, Some("trapezoid" | "limits" | "gains"))
            if matches!(last, "(" | ",") || before.ends_with('(') =>
        {
            for k in ["vmax", "amax", "wmax", "wamax", "kp", "ki"] {
                add(k, CompletionKind::Keyword, "bound".into());
            }
        }
        _ if BEFORE_QUANTITY.contains(&last) || before.ends_with('(') || before.ends_with(", ") => {
            params(&mut add);
        }
        _ if tokens.is_empty() => {
            let (words, what): (&[(&str, &str)], &str) = match block(&code) {
                Block::Outside => (&[("mission", "mission \"NAME\" { ... }")], "mission"),
                Block::Mission => (ITEMS, "item"),
                Block::Task => (STATEMENTS, "statement"),
                Block::Constraint => (CONSTRAINT_STATEMENTS, "constraint statement"),
            };
            for (w, d) in words {
                add(w, CompletionKind::Keyword, format!("{what}: {d}"));
            }
        }
        _ => {
            // After a name or a value in a statement: the words that may follow.
            for (w, k) in KEYWORDS {
                if matches!(k, Kind::Reserved | Kind::InPlace)
                    && [
                        "to",
                        "via",
                        "trapezoid",
                        "along",
                        "within",
                        "release",
                        "for",
                        "and",
                        "or",
                        "default",
                        "always",
                        "success",
                        "failure",
                        "gains",
                        "limits",
                    ]
                    .contains(w)
                {
                    add(w, CompletionKind::Keyword, "keyword".into());
                }
            }
        }
    }
    out
}

/// A line's words, with `(`, `)` and `,` tokens of their own.
fn tokens(line: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut start = None;
    for (k, c) in line.char_indices() {
        let punct = matches!(c, '(' | ')' | ',');
        if c.is_whitespace() || punct {
            if let Some(s) = start.take() {
                out.extend(line.get(s..k));
            }
            if punct {
                out.extend(line.get(k..k + 1));
            }
        } else if start.is_none() {
            start = Some(k);
        }
    }
    if let Some(s) = start {
        out.extend(line.get(s..));
    }
    out
}

/// Whether the line's tokens are a guard or a threshold being written.
fn in_guard(tokens: &[&str]) -> bool {
    matches!(
        tokens.first().copied(),
        Some("on" | "activate" | "release" | "slow_down")
    ) && !tokens.contains(&"->")
}

#[cfg(test)]
mod tests {
    use super::*;

    const SRC: &str = "mission \"m\" {
    robot \"r.ron\"
    scene \"s.ron\"
    period 10 ms
    param speed = 0.2 m/s
    constraint avoid = obstacle_distance(platform) {
        activate when distance < 0.6 m
        release when distance > 80 cm
    }
    constraint limits = joint_limits(shoulder)
    task reach {
        move to (1 m, 2 m) trapezoid(vmax speed, amax 0.2 m/s2)
        use avoid
        on done -> back
        on elapsed > 30 s -> abort
    }
    task back {
        hold
        ignore avoid
        on signal closed > 0.5 -> finish
        on elapsed > 5 s -> reach
    }
    final finish
    final abort failure
}
";

    fn at(src: &str, needle: &str, nth: usize) -> usize {
        src.match_indices(needle).nth(nth).expect("in the source").0
    }

    fn facts() -> (RobotFacts, SceneFacts) {
        let robot = RobotFacts {
            name: "r".into(),
            joints: vec!["shoulder".into(), "elbow".into()],
            ranges: vec![
                crate::facts::JointRange {
                    lower: -1.0,
                    upper: 2.0,
                    velocity: 1.5,
                    effort: 30.0,
                    prismatic: false,
                },
                crate::facts::JointRange {
                    lower: f64::NEG_INFINITY,
                    upper: f64::INFINITY,
                    velocity: f64::INFINITY,
                    effort: f64::INFINITY,
                    prismatic: false,
                },
            ],
            unlimited: vec!["elbow".into()],
            inputs: 4,
            delta_mob: 2,
            ranks: [2, 2, 2, 2],
            tool_x_elevation_deg: 0.0,
            max_tool_speed: 1.0,
            force_sensor: false,
            friction: false,
            home_tip_margin: Some(0.1),
            signals: vec!["closed".into()],
            holding: Default::default(),
        };
        (
            robot,
            SceneFacts {
                surfaces: vec!["board".into(), "wall".into()],
            },
        )
    }

    #[test]
    fn the_word_under_the_cursor() {
        let t = "on done -> finish_ok }";
        let w = |at| word_at(t, at).map(|(w, _)| w);
        assert_eq!(w(12), Some("finish_ok"));
        assert_eq!(w(11), Some("finish_ok"));
        assert_eq!(w(20), Some("finish_ok"));
        assert_eq!(w(21), None);
        // Inside a character: the word it is in.
        assert_eq!(word_at("-> çà", 4).map(|(w, _)| w), Some("çà"));
    }

    #[test]
    fn references_of_each_kind_of_name() {
        let ix = Index::of(SRC);
        let names = |role, name: &str| {
            let o = ix
                .occurrences
                .iter()
                .find(|o| o.role == role && o.name == name)
                .expect("indexed");
            ix.references(o)
                .iter()
                .map(|o| (o.span.start, o.definition))
                .collect::<Vec<_>>()
        };
        assert_eq!(
            names(Role::State, "reach"),
            vec![(at(SRC, "reach", 0), true), (at(SRC, "reach", 1), false)]
        );
        assert_eq!(names(Role::Constraint, "avoid").len(), 3);
        assert_eq!(names(Role::Param, "speed").len(), 2);
        assert_eq!(names(Role::State, "abort").len(), 2);
        assert_eq!(names(Role::Argument, "shoulder").len(), 1);
        assert_eq!(names(Role::Signal, "closed").len(), 1);
        // From the use, the definition.
        let used = ix.at(at(SRC, "avoid\n        on", 0) + 2).expect("a name");
        assert_eq!(
            ix.definition(used).map(|d| d.span.start),
            Some(at(SRC, "avoid", 0))
        );
        // A cursor just after a name is on it; between names, on none.
        assert_eq!(
            ix.at(at(SRC, "back\n", 0) + 4).map(|o| o.name.as_str()),
            Some("back")
        );
        assert!(ix.at(at(SRC, "->", 0)).is_none());
    }

    #[test]
    fn rename_every_use_and_refuse_clashes() {
        let spans = rename(SRC, at(SRC, "speed", 1), "pace").expect("renamed");
        assert_eq!(spans.len(), 2);
        let mut renamed = SRC.to_string();
        for s in spans.iter().rev() {
            renamed.replace_range(s.start..s.end, "pace");
        }
        assert!(
            !crate::compile(&renamed)
                .diagnostics
                .iter()
                .any(|d| d.code.contains("unknown"))
        );
        assert_eq!(renamed.matches("pace").count(), 2);
        // A state renamed where it is a target.
        assert_eq!(
            rename(SRC, at(SRC, "-> back", 0) + 4, "retreat").map(|s| s.len()),
            Ok(2)
        );
        for (bad, why) in [
            ("finish", "already defines"),
            ("task", "reserved"),
            ("2x", "not a name"),
            ("a-b", "not a name"),
        ] {
            let e = rename(SRC, at(SRC, "back", 0), bad).expect_err(bad);
            assert!(e.0.contains(why), "{bad}: {}", e.0);
        }
        assert!(
            rename(SRC, at(SRC, "distance <", 0), "d").is_err(),
            "a sensor is not renamed"
        );
        // Renaming to itself is no clash.
        assert_eq!(
            rename(SRC, at(SRC, "back", 0), "back").map(|s| s.len()),
            Ok(2)
        );
    }

    #[test]
    fn hover_on_names_quantities_and_keywords() {
        let (robot, scene) = facts();
        let h = |needle: &str, nth: usize, off: usize| {
            hover(SRC, at(SRC, needle, nth) + off, Some(&robot), Some(&scene))
                .map(|(_, t)| t)
                .unwrap_or_default()
        };
        assert!(
            h("80 cm", 0, 1).contains("= 0.8 m (a length)"),
            "{}",
            h("80 cm", 0, 1)
        );
        assert!(h("0.2 m/s2", 0, 5).contains("m/s2 (an acceleration)"));
        let c = h("avoid", 1, 1);
        assert!(
            c.contains("constraint `avoid`") && c.contains("release when distance > 80 cm"),
            "{c}"
        );
        assert!(c.contains("indicator `distance`"), "{c}");
        assert!(
            h("speed", 1, 0).contains("`0.2 m/s` = 0.2 m/s (a velocity)"),
            "{}",
            h("speed", 1, 0)
        );
        assert!(
            h("shoulder", 0, 0).contains("position in [-1, 2] rad"),
            "{}",
            h("shoulder", 0, 0)
        );
        assert!(h("shoulder", 0, 0).contains("velocity ≤ 1.5 rad/s"));
        assert!(h("abort", 1, 0).contains("failure, exit 3"));
        assert!(
            h("reach", 0, 0).contains("entered from `back`"),
            "{}",
            h("reach", 0, 0)
        );
        assert!(h("closed", 0, 0).contains("published by the robot"));
        assert!(h("\"r.ron\"", 0, 2).contains("robot `r`: 2 arm joints"));
        let kw = h("trapezoid", 0, 2);
        assert!(
            kw.contains("```ebnf") && kw.contains("\"trapezoid\""),
            "{kw}"
        );
        let k = h("ignore", 0, 1);
        assert!(k.contains("is never active in this task"), "{k}");
        assert!(h("distance <", 0, 1).contains("nearest known obstacle"));
        assert!(h("obstacle_distance", 0, 1).contains("clear of"));
    }

    #[test]
    fn every_keyword_sensor_potential_and_choice_is_documented() {
        let words = KEYWORDS
            .iter()
            .map(|(w, _)| *w)
            .chain(Sensor::ALL.iter().map(|s| s.name()))
            .chain(crate::check::POTENTIALS)
            .chain(Operational::ALL.iter().map(|o| o.name()))
            .chain(["kinematic", "torque", "identity", "inertia", "redundancy"]);
        for w in words {
            let doc = keyword_doc(w).unwrap_or_default();
            assert!(
                doc.len() > 10,
                "`{w}` has no documentation in docs/language.md"
            );
        }
        assert!(keyword_doc("approach").is_none());
    }

    fn labels(src: &str, cursor: &str) -> Vec<String> {
        let (robot, scene) = facts();
        let at = src.find(cursor).expect("cursor");
        let src = src.replacen(cursor, "", 1);
        complete(&src, at, Some(&robot), Some(&scene))
            .into_iter()
            .map(|c| c.label)
            .collect()
    }

    #[test]
    fn completion_in_each_place() {
        let with = |line: &str| SRC.replacen("        hold\n", &format!("        {line}\n"), 1);
        let l = |line: &str| labels(&with(line), "‸");
        assert_eq!(l("on done -> ‸"), ["reach", "back", "finish", "abort"]);
        assert_eq!(l("on done -> f‸"), ["finish"]);
        assert_eq!(l("use ‸"), ["avoid", "limits"]);
        assert_eq!(l("on signal ‸"), ["closed"]);
        assert!(
            l("on ‸").contains(&"elapsed".to_string()) && l("on ‸").contains(&"done".to_string())
        );
        assert_eq!(
            l("on elapsed > 3 ‸"),
            UNITS.iter().map(|u| u.name.to_string()).collect::<Vec<_>>()
        );
        assert_eq!(
            l("on elapsed > 3 m‸"),
            ["m", "mm", "ms", "m/s", "mm/s", "m/s2", "m/s^2", "m/s²"]
        );
        assert_eq!(l("move to (1 m, 2 m) trapezoid(vmax ‸"), ["speed"]);
        assert_eq!(l("push 10 N along normal(‸"), ["board", "wall"]);
        assert_eq!(l("use avoid within 0.2 m of w‸"), ["wall"]);
        assert_eq!(
            l("‸"),
            [
                "move", "hold", "push", "teleop", "use", "ignore", "carry", "on"
            ]
        );
        assert_eq!(l("i‸"), ["ignore"]);
        let header = SRC.replacen("    period 10 ms\n", "    ‸\n", 1);
        assert!(labels(&header, "‸").starts_with(&["robot".to_string(), "scene".to_string()]));
        let joints = SRC.replacen("joint_limits(shoulder)", "joint_limits(‸)", 1);
        assert_eq!(labels(&joints, "‸"), ["shoulder", "elbow"]);
        let pot = SRC.replacen("joint_limits(shoulder)", "‸", 1);
        assert_eq!(labels(&pot, "‸"), crate::check::POTENTIALS);
        let block = SRC.replacen("        activate when distance < 0.6 m\n", "        ‸\n", 1);
        assert!(labels(&block, "‸").contains(&"activate".to_string()));
        let thr = SRC.replacen("activate when distance", "activate when ‸", 1);
        assert!(labels(&thr, "‸").contains(&"distance".to_string()));
        let op = SRC.replacen("    period 10 ms\n", "    operational p‸\n", 1);
        assert_eq!(
            labels(&op, "‸"),
            ["planar", "position", "position_yaw", "pose"]
        );
        // In a comment or a string the braces and words do not count.
        let commented = SRC.replacen("        hold\n", "        // task x {\n        ‸\n", 1);
        assert!(labels(&commented, "‸").contains(&"move".to_string()));
    }
}
