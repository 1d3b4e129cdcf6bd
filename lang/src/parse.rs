//! The parser: source text to [`ast::File`], with nom.
//!
//! One function per production, the production quoted in its doc comment, `cut` after the
//! keyword that commits a branch so that an error points at the real problem. Parsing never
//! fails and never panics: the block levels (mission items, task statements) are plain loops
//! that record a diagnostic for a line they cannot parse, skip it (and any block it opens) and go
//! on, so one run reports every problem. No production recurses, so no input can overflow the
//! stack.

use nom::{
    Err, IResult, Input as _, Parser,
    branch::alt,
    combinator::{cut, opt},
    error::{ErrorKind, ParseError},
};
use nom_locate::LocatedSpan;

use crate::keywords::{is_item_word, is_keyword, is_reserved};
use crate::name::{forget_interned, intern};
use crate::{
    ast::{self, Cmp, Guard, Item, Statement},
    diag::Diagnostic,
    span::{Span, Spanned},
};

pub type Input<'a> = LocatedSpan<&'a str>;
type PResult<'a, T> = IResult<Input<'a>, T, PError>;

/// What the parser expected at a byte offset.
#[derive(Debug, Clone, PartialEq)]
pub struct PError {
    pub offset: usize,
    pub expected: Expected,
    pub help: Option<&'static str>,
}

/// What was expected, kept as written and put into words only when a diagnostic is made: a
/// failed alternative (an optional keyword that is absent, most often) costs no allocation, so
/// parsing stays linear with a small constant.
#[derive(Debug, Clone, PartialEq)]
pub enum Expected {
    /// Words: "a name", "`,` or `)`".
    Text(&'static str),
    /// A keyword or a punctuation token, shown in backquotes.
    Token(&'static str),
    /// Words built at the failure (rare: limits quoted with their value).
    Owned(String),
    /// One of nom's own expectations.
    Kind(ErrorKind),
    /// Either of two, at the same place.
    Either(Box<(Expected, Expected)>),
}

impl std::fmt::Display for Expected {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Expected::Text(t) => f.write_str(t),
            Expected::Token(t) => write!(f, "`{t}`"),
            Expected::Owned(t) => f.write_str(t),
            Expected::Kind(k) => f.write_str(&k.description().to_lowercase()),
            Expected::Either(both) => write!(f, "{} or {}", both.0, both.1),
        }
    }
}

impl From<&'static str> for Expected {
    fn from(t: &'static str) -> Self {
        Expected::Text(t)
    }
}

impl From<String> for Expected {
    fn from(t: String) -> Self {
        Expected::Owned(t)
    }
}

impl PError {
    fn at(i: Input<'_>, expected: impl Into<Expected>) -> Self {
        PError {
            offset: i.location_offset(),
            expected: expected.into(),
            help: None,
        }
    }
}

impl<'a> ParseError<Input<'a>> for PError {
    fn from_error_kind(input: Input<'a>, kind: ErrorKind) -> Self {
        PError::at(input, Expected::Kind(kind))
    }

    fn append(_: Input<'a>, _: ErrorKind, other: Self) -> Self {
        other
    }

    /// Of two alternatives, the one that got further wins; at the same place, both are listed.
    fn or(self, other: Self) -> Self {
        match self.offset.cmp(&other.offset) {
            std::cmp::Ordering::Greater => self,
            std::cmp::Ordering::Less => other,
            std::cmp::Ordering::Equal if self.expected == other.expected => self,
            std::cmp::Ordering::Equal => PError {
                expected: Expected::Either(Box::new((other.expected, self.expected))),
                help: other.help.or(self.help),
                offset: self.offset,
            },
        }
    }
}

/// Parses a whole mission file. Returns what could be built and every syntax problem.
pub fn parse(src: &str) -> (ast::File, Vec<Diagnostic>) {
    let mut diags = Vec::new();
    let mission = file(Input::new(src), src, &mut diags, None);
    forget_interned();
    (ast::File { mission }, diags)
}

/// A state as declared, in the file's order: its name, and for a task where it starts (the
/// byte offset of its `task`; a final state has none).
pub(crate) type StateDecl = (ast::Ident, Option<usize>);

/// [`parse`] without keeping the tasks: the mission's other items, and every state declared
/// (tasks and final states, in order) — the tasks parsed, reported and dropped, to be parsed
/// again one at a time by [`Tasks`]. Every syntax problem, as [`parse`] reports it.
pub(crate) fn parse_skeleton(src: &str) -> (ast::File, Vec<StateDecl>, Vec<Diagnostic>) {
    let mut diags = Vec::new();
    let mut states = Vec::new();
    let mission = file(Input::new(src), src, &mut diags, Some(&mut states));
    forget_interned();
    states.shrink_to_fit();
    (ast::File { mission }, states, diags)
}

/// The tasks of a file parsed again, one at a time, in the order [`parse_skeleton`] found
/// them: the same parser from the same place gives the same task (its syntax problems were
/// reported the first time and are dropped).
pub(crate) struct Tasks<'s> {
    src: &'s str,
    at: Input<'s>,
}

impl<'s> Tasks<'s> {
    pub(crate) fn new(src: &'s str) -> Self {
        Tasks {
            src,
            at: Input::new(src),
        }
    }

    /// The task whose `task` is at `offset` (after the previous one's), as an item.
    pub(crate) fn at(&mut self, offset: usize) -> Option<Item> {
        // Forward from the last place: the located input counts lines as it goes.
        let ahead = offset.checked_sub(self.at.location_offset())?;
        if ahead > self.at.fragment().len() {
            return None;
        }
        self.at = self.at.take_from(ahead);
        // The names of tasks gone are not kept: the interned spellings are bounded.
        if crate::name::interned() > 4096 {
            forget_interned();
        }
        let mut dropped = Vec::new();
        let (_, item) = task(self.at, self.src, &mut dropped).ok()?;
        Some(item)
    }
}

impl Drop for Tasks<'_> {
    fn drop(&mut self) {
        forget_interned();
    }
}

const ITEM_HELP: &str = "a mission holds `robot \"FILE\"`, `scene \"FILE\"`, `period DURATION`, \
                         `actuator period DURATION`, `control MODE`, `operational SPACE`, \
                         `weight W`, `blend DURATION`, `slow_down when alpha < A`, \
                         `alpha_max A`, `takeover margin M dwell DURATION`, `contact at F`, \
                         `constraint NAME = POTENTIAL { ... }`, \
                         `param NAME = VALUE`, `task NAME { ... }` and `final NAME`";
const STATEMENT_HELP: &str = "a task holds one motion (`move to ...`, `move along tangent(S) by D \
                              ...`, `hold`, `teleop \"FILE\" limits(...)`), `push F along \
                              normal(S)`, `use C [within D of S [release D2]]`, `ignore C` and \
                              `on GUARD -> STATE` lines";
const CONSTRAINT_HELP: &str = "a constraint block holds `gain K`, `activate when INDICATOR < X`, \
                               `release when INDICATOR > Y`, `blend DURATION`, `takeover \
                               margin M dwell DURATION` and `filter_gain G`";

/// `file := mission EOF`. With `states`, the tasks are not kept: each state declared goes
/// there instead ([`parse_skeleton`]).
fn file(
    i: Input<'_>,
    src: &str,
    diags: &mut Vec<Diagnostic>,
    mut states: Option<&mut Vec<StateDecl>>,
) -> Option<ast::Mission> {
    let i = match i.fragment().strip_prefix(BOM) {
        Some(_) => i.take_from(BOM.len_utf8()),
        None => i,
    };
    let i = skip_ws(i);
    let header = (kw("mission"), cut(string), cut(sym("{"))).parse(i);
    let (i, (start, name, open)) = match header {
        Ok(ok) => ok,
        Err(Err::Error(mut e) | Err::Failure(mut e)) => {
            if e.offset == i.location_offset() {
                e.expected = "`mission \"NAME\" {`".into();
                e.help = Some("a mission file starts with `mission \"NAME\" {` and ends with `}`");
            }
            diags.push(syntax_error(&e, src));
            return None;
        }
        Err(Err::Incomplete(_)) => return None,
    };
    let mut task_errors = false;
    let (i, items, end, errors) = block(
        i,
        open,
        "mission",
        |_| false,
        src,
        diags,
        |i, src, d| {
            let at = i.location_offset();
            let (rest, it) = item(i, src, d)?;
            if let Item::Task(t) = &it {
                task_errors |= t.errors > 0;
            }
            let Some(states) = states.as_deref_mut() else {
                return Ok((rest, Some(it)));
            };
            match it {
                Item::Task(t) => {
                    states.push((t.name, Some(at)));
                    Ok((rest, None))
                }
                Item::Final(f) => {
                    states.push((f.name.clone(), None));
                    Ok((rest, Some(Item::Final(f))))
                }
                other => Ok((rest, Some(other))),
            }
        },
    );
    let recovered = errors > 0 || task_errors;
    let i = skip_ws(i);
    if !i.fragment().is_empty() {
        diags.push(crate::codes::parse::trailing(Span::new(
            i.location_offset(),
            src.len(),
        )));
    }
    Some(ast::Mission {
        name,
        items,
        recovered,
        span: start.to(end),
    })
}

/// `item := robot | scene | period | actuator_period | control | operational | weight | blend
///        | slow_down | alpha_max | takeover | contact | constraint | param | task | final`
fn item<'a>(
    i: Input<'a>,
    src: &str,
    diags: &mut Vec<Diagnostic>,
) -> Result<(Input<'a>, Item), PError> {
    let word = peek_word(i);
    let result = match word {
        "robot" => file_item(i, "robot", Item::Robot),
        "scene" => file_item(i, "scene", Item::Scene),
        "period" => period(i),
        "actuator" => actuator_period(i),
        "final" => final_state(i),
        "param" => param(i),
        "control" => named_item(i, "control", Item::Control),
        "weight" => named_item(i, "weight", Item::Weight),
        "operational" => named_item(i, "operational", Item::Operational),
        "blend" => blend(i),
        "slow_down" => slow_down(i),
        "alpha_max" => alpha_max(i),
        "takeover" => takeover(i).map(|(i, t)| (i, Item::Takeover(t))),
        "contact" => contact_at(i),
        "constraint" => return constraint(i, src, diags),
        "task" => return task(i, src, diags),
        _ => Err(Err::Error(PError {
            help: Some(ITEM_HELP),
            ..PError::at(
                i,
                "`robot`, `scene`, `period`, `control`, `operational`, `weight`, `blend`, \
                 `slow_down`, `alpha_max`, `takeover`, `contact`, `constraint`, `param`, `task` \
                 or `final`",
            )
        })),
    };
    finish(result)
}

/// `contact := "contact" "at" quantity`
fn contact_at(i: Input<'_>) -> PResult<'_, Item> {
    let (i, _) = kw("contact").parse(i)?;
    let (i, _) = cut(expect("`at`, as in `contact at 1 N`", kw("at"))).parse(i)?;
    let (i, q) = cut(quantity).parse(i)?;
    Ok((i, Item::ContactAt(q)))
}

/// `blend := "blend" quantity`
fn blend(i: Input<'_>) -> PResult<'_, Item> {
    let (i, _) = kw("blend").parse(i)?;
    let (i, q) = cut(quantity).parse(i)?;
    Ok((i, Item::Blend(q)))
}

/// `takeover := "takeover" ("margin" quantity | "dwell" quantity)+` (each at most once, in
/// either order)
fn takeover(i: Input<'_>) -> PResult<'_, ast::Takeover> {
    let (mut i, start) = kw("takeover").parse(i)?;
    let (mut margin, mut dwell, mut end) = (None, None, start);
    loop {
        let word = peek_word(i);
        let slot = match word {
            "margin" if margin.is_none() => &mut margin,
            "dwell" if dwell.is_none() => &mut dwell,
            _ if margin.is_some() || dwell.is_some() => break,
            _ => {
                return Err(Err::Failure(PError::at(
                    i,
                    "`margin M` or `dwell DURATION` (or both)",
                )));
            }
        };
        let (rest, _) = kw(if word == "margin" { "margin" } else { "dwell" }).parse(i)?;
        let (rest, q) = cut(quantity).parse(rest)?;
        end = q.span;
        *slot = Some(q);
        i = rest;
    }
    Ok((
        i,
        ast::Takeover {
            margin,
            dwell,
            span: start.to(end),
        },
    ))
}

/// `slow_down := "slow_down" "when" comparison`
fn slow_down(i: Input<'_>) -> PResult<'_, Item> {
    let (i, start) = kw("slow_down").parse(i)?;
    let (i, _) = cut(kw("when")).parse(i)?;
    let (i, mut c) = cut(expect("a threshold such as `alpha < 0.2`", comparison)).parse(i)?;
    c.span = start.to(c.span);
    Ok((i, Item::SlowDown(c)))
}

/// `alpha_max := "alpha_max" (quantity | "armijo")`
fn alpha_max(i: Input<'_>) -> PResult<'_, Item> {
    let (i, _) = kw("alpha_max").parse(i)?;
    if let Ok((i, span)) = kw("armijo").parse(i) {
        return Ok((i, Item::AlphaMax(ast::AlphaMax::Armijo(span))));
    }
    let (i, q) = cut(expect(
        "a number such as `1.0`, or `armijo`",
        number_quantity,
    ))
    .parse(i)?;
    Ok((i, Item::AlphaMax(ast::AlphaMax::Value(q))))
}

/// `comparison := ident cmp quantity`
fn comparison(i: Input<'_>) -> PResult<'_, ast::Comparison> {
    let (i, sensor) = ident.parse(i)?;
    let (i, cmp) = cut(cmp).parse(i)?;
    let (i, value) = cut(quantity).parse(i)?;
    let span = sensor.span.to(value.span);
    Ok((
        i,
        ast::Comparison {
            sensor,
            cmp,
            value,
            span,
        },
    ))
}

/// `constraint := "constraint" ident "=" potential ["default" | "always"] ["{" constraint_stmt* "}"]`
fn constraint<'a>(
    i: Input<'a>,
    src: &str,
    diags: &mut Vec<Diagnostic>,
) -> Result<(Input<'a>, Item), PError> {
    let header = (
        kw("constraint"),
        cut(expect("the constraint's name", ident)),
        cut(sym("=")),
        cut(expect(
            "a potential: `obstacle_distance(platform)`, `joint_limits`, `manipulability`, \
             `impact_reduction(normal(SURFACE))`, `tip_over` or `slip`",
            potential,
        )),
        opt(kw("default")),
        opt(kw("always")),
    )
        .parse(i);
    let (i, (start, name, _, potential, default, always)) = finish(header)?;
    let mut end = always.or(default).unwrap_or(potential.span);
    let mut body = Vec::new();
    let mut i = i;
    if let Ok((rest, open)) = sym("{").parse(i) {
        // `blend` and `takeover` are also constraint statements: they do not end the block.
        let stop = |w: &str| w != "blend" && w != "takeover" && is_item_word(w);
        let (rest, stmts, close, _) =
            block(rest, open, "constraint", stop, src, diags, |i, _, _| {
                finish(constraint_stmt(i)).map(|(i, s)| (i, Some(s)))
            });
        body = stmts;
        end = close;
        i = rest;
    }
    Ok((
        i,
        Item::Constraint(ast::Constraint {
            name,
            potential,
            default,
            always,
            body,
            span: start.to(end),
        }),
    ))
}

/// `potential := ident ["(" arg ("," arg)* ")"]`
fn potential(i: Input<'_>) -> PResult<'_, ast::Potential> {
    let (i, kind) = ident.parse(i)?;
    let mut span = kind.span;
    let mut args = Vec::new();
    let mut i = i;
    if let Ok((rest, _)) = sym("(").parse(i) {
        i = rest;
        loop {
            let (rest, a) = cut(expect("an argument: a name, or `normal(...)`", arg)).parse(i)?;
            args.push(a);
            i = rest;
            if let Ok((rest, _)) = sym(",").parse(i) {
                i = rest;
                continue;
            }
            let (rest, close) = cut(expect("`,` or `)`", sym(")"))).parse(i)?;
            span = span.to(close);
            i = rest;
            break;
        }
    }
    Ok((i, ast::Potential { kind, args, span }))
}

/// `arg := "normal" direction | ident`
fn arg(i: Input<'_>) -> PResult<'_, ast::Arg> {
    if peek_word(i) == "normal" {
        let (i, d) = direction(i)?;
        return Ok((i, ast::Arg::Normal(d)));
    }
    let (i, name) = ident.parse(i)?;
    Ok((i, ast::Arg::Name(name)))
}

/// `direction := "normal" "(" (ident | quantity ("," quantity)*) ")"`
fn direction(i: Input<'_>) -> PResult<'_, ast::Direction> {
    let (i, start) = kw("normal").parse(i)?;
    let (i, _) = cut(sym("(")).parse(i)?;
    if word_len(i.fragment()) > 0 {
        let (i, surface) = ident.parse(i)?;
        let (i, _) = cut(sym(")")).parse(i)?;
        return Ok((i, ast::Direction::Surface(surface)));
    }
    let mut coords = Vec::new();
    let mut i = i;
    loop {
        let (rest, q) = cut(expect("a surface's name or a number", number_quantity)).parse(i)?;
        coords.push(q);
        i = rest;
        if let Ok((rest, _)) = sym(",").parse(i) {
            i = rest;
            continue;
        }
        let (rest, close) = cut(expect("`,` or `)`", sym(")"))).parse(i)?;
        return Ok((rest, ast::Direction::Vector(coords, start.to(close))));
    }
}

/// `constraint_stmt := "gain" quantity | "activate" "when" comparison
///                   | "release" "when" comparison | "blend" quantity`
fn constraint_stmt(i: Input<'_>) -> PResult<'_, ast::ConstraintStmt> {
    use ast::ConstraintStmt as C;
    let threshold = |word: &'static str, make: fn(ast::Comparison) -> C| {
        move |i| {
            let (i, start) = kw(word).parse(i)?;
            let (i, _) = cut(kw("when")).parse(i)?;
            let (i, mut c) =
                cut(expect("a threshold such as `distance < 0.6 m`", comparison)).parse(i)?;
            c.span = start.to(c.span);
            Ok((i, make(c)))
        }
    };
    match peek_word(i) {
        "gain" => {
            let (i, _) = kw("gain").parse(i)?;
            cut(number_or_param).map(C::Gain).parse(i)
        }
        "blend" => {
            let (i, _) = kw("blend").parse(i)?;
            cut(quantity).map(C::Blend).parse(i)
        }
        "takeover" => takeover.map(C::Takeover).parse(i),
        "filter_gain" => {
            let (i, _) = kw("filter_gain").parse(i)?;
            cut(number_or_param).map(C::FilterGain).parse(i)
        }
        "activate" => threshold("activate", C::Activate)(i),
        "release" => threshold("release", C::Release)(i),
        _ => Err(Err::Error(PError {
            help: Some(CONSTRAINT_HELP),
            ..PError::at(
                i,
                "`gain`, `activate`, `release`, `blend`, `takeover` or `filter_gain`",
            )
        })),
    }
}

/// A plain quantity or a parameter's name (gains).
fn number_or_param(i: Input<'_>) -> PResult<'_, ast::Quantity> {
    expect("a number", quantity).parse(i)
}

/// `actuator_period := "actuator" "period" quantity`
fn actuator_period(i: Input<'_>) -> PResult<'_, Item> {
    let (i, _) = kw("actuator").parse(i)?;
    let (i, _) = cut(kw("period")).parse(i)?;
    let (i, q) = cut(quantity).parse(i)?;
    Ok((i, Item::ActuatorPeriod(q)))
}

/// `control := "control" ident`, `weight := "weight" ident`
fn named_item<'a>(
    i: Input<'a>,
    keyword: &'static str,
    make: fn(ast::Ident) -> Item,
) -> PResult<'a, Item> {
    let (i, _) = kw(keyword).parse(i)?;
    let (i, name) = cut(expect("a name", ident)).parse(i)?;
    Ok((i, make(name)))
}

/// `param := "param" ident "=" quantity`
fn param(i: Input<'_>) -> PResult<'_, Item> {
    let (i, start) = kw("param").parse(i)?;
    let (i, name) = cut(expect("the parameter's name", ident)).parse(i)?;
    let (i, _) = cut(sym("=")).parse(i)?;
    let (i, default) =
        cut(expect("the default value, e.g. `0.3 m/s`", number_quantity)).parse(i)?;
    Ok((
        i,
        Item::Param(ast::Param {
            span: start.to(default.span),
            name,
            default,
        }),
    ))
}

/// `robot := "robot" string`, `scene := "scene" string`
fn file_item<'a>(
    i: Input<'a>,
    keyword: &'static str,
    make: fn(Spanned<String>) -> Item,
) -> PResult<'a, Item> {
    let (i, _) = kw(keyword).parse(i)?;
    let (i, path) = cut(expect("the file's path in quotes", string)).parse(i)?;
    Ok((i, make(path)))
}

/// `period := "period" quantity`
fn period(i: Input<'_>) -> PResult<'_, Item> {
    let (i, _) = kw("period").parse(i)?;
    let (i, q) = cut(quantity).parse(i)?;
    Ok((i, Item::Period(q)))
}

/// `final := "final" ident ("success" | "failure")?`
fn final_state(i: Input<'_>) -> PResult<'_, Item> {
    let (i, start) = kw("final").parse(i)?;
    let (i, name) = cut(expect("the final state's name", ident)).parse(i)?;
    let success = kw("success").map(|s| (s, false));
    let failure = kw("failure").map(|s| (s, true));
    let (i, outcome) = opt(alt((success, failure))).parse(i)?;
    let end = outcome.map_or(name.span, |(s, _)| s);
    let failure = outcome.filter(|&(_, f)| f).map(|(s, _)| s);
    Ok((
        i,
        Item::Final(ast::Final {
            span: start.to(end),
            name,
            failure,
        }),
    ))
}

/// `task := "task" ident "{" statement* "}"`
fn task<'a>(
    i: Input<'a>,
    src: &str,
    diags: &mut Vec<Diagnostic>,
) -> Result<(Input<'a>, Item), PError> {
    let header = (
        kw("task"),
        cut(expect("the task's name", ident)),
        cut(sym("{")),
    )
        .parse(i);
    let (i, (start, name, open)) = finish(header)?;
    // A keyword that starts a mission item inside a task means the task's `}` is missing.
    let (i, body, end, errors) = block(i, open, "task", is_item_word, src, diags, |i, _, _| {
        finish(statement(i)).map(|(i, s)| (i, Some(s)))
    });
    Ok((
        i,
        Item::Task(ast::Task {
            name,
            body,
            errors,
            span: start.to(end),
        }),
    ))
}

/// The inside of a `{ ... }` block opened at `open`, up to and including its `}`: elements
/// parsed by `element` until the `}`, the end of the file or a word in `stop` (both reported as
/// an unclosed block). A line that does not parse is reported, skipped, and counted. Returns the
/// elements (those `element` kept: `None` is parsed and left out), the span of the end, and
/// the number of skipped lines.
#[allow(clippy::type_complexity)] // the element parser's signature is spelled out once, here
fn block<'a, T>(
    mut i: Input<'a>,
    open: Span,
    what: &str,
    stop: impl Fn(&str) -> bool,
    src: &str,
    diags: &mut Vec<Diagnostic>,
    mut element: impl FnMut(
        Input<'a>,
        &str,
        &mut Vec<Diagnostic>,
    ) -> Result<(Input<'a>, Option<T>), PError>,
) -> (Input<'a>, Vec<T>, Span, usize) {
    let mut elements = Vec::new();
    let mut errors = 0;
    let end = loop {
        i = skip_ws(i);
        if let Ok((rest, close)) = sym("}").parse(i) {
            i = rest;
            break close;
        }
        if i.fragment().is_empty() || stop(peek_word(i)) {
            diags.push(unclosed(what, open, i, src));
            break span_at(i);
        }
        match element(i, src, diags) {
            Ok((rest, e)) => {
                elements.extend(e);
                i = rest;
            }
            Err(e) => {
                diags.push(syntax_error(&e, src));
                errors += 1;
                i = skip_line(i);
            }
        }
    };
    elements.shrink_to_fit();
    (i, elements, end, errors)
}

/// `statement := move | "hold" | push | teleop | use | ignore | carry | transition`
fn statement(i: Input<'_>) -> PResult<'_, Statement> {
    match peek_word(i) {
        "move" => move_stmt.map(|x| Statement::Move(Box::new(x))).parse(i),
        "hold" => kw("hold").map(Statement::Hold).parse(i),
        "push" => push.map(|x| Statement::Push(Box::new(x))).parse(i),
        "teleop" => teleop.map(|x| Statement::Teleop(Box::new(x))).parse(i),
        "use" => use_stmt.map(|x| Statement::Use(Box::new(x))).parse(i),
        "ignore" => {
            let (i, _) = kw("ignore").parse(i)?;
            cut(expect("the constraint's name", ident))
                .map(Statement::Ignore)
                .parse(i)
        }
        "carry" => carry.map(|x| Statement::Carry(Box::new(x))).parse(i),
        "on" => transition
            .map(|t| Statement::Transition(Box::new(t)))
            .parse(i),
        _ => Err(Err::Error(PError {
            help: Some(STATEMENT_HELP),
            ..PError::at(
                i,
                "`move`, `hold`, `push`, `teleop`, `use`, `ignore`, `carry` or `on`",
            )
        })),
    }
}

/// `carry := "carry" (quantity ["at" point] | "none")`
fn carry(i: Input<'_>) -> PResult<'_, ast::Carry> {
    let (i, start) = kw("carry").parse(i)?;
    if let Ok((i, none)) = kw("none").parse(i) {
        return Ok((
            i,
            ast::Carry {
                mass: None,
                at: None,
                span: start.to(none),
            },
        ));
    }
    let (i, mass) = cut(expect(
        "the payload's mass (`carry 5 kg`) or `none`",
        quantity,
    ))
    .parse(i)?;
    let (i, at) = match kw("at").parse(i) {
        Ok((i, _)) => {
            let (i, p) = cut(point).parse(i)?;
            (i, Some(p))
        }
        Err(_) => (i, None),
    };
    let end = at.as_ref().map_or(mass.span, |p| p.span);
    Ok((
        i,
        ast::Carry {
            span: start.to(end),
            mass: Some(mass),
            at,
        },
    ))
}

/// `move := "move" ("to" point ["via" point ("," point)*]
///                 | "along" "tangent" "(" ident ")" "by" quantity) profile`
fn move_stmt(i: Input<'_>) -> PResult<'_, ast::Move> {
    let (i, start) = kw("move").parse(i)?;
    let (i, path) = if peek_word(i) == "along" {
        let (i, _) = kw("along").parse(i)?;
        let (i, _) = cut(kw("tangent")).parse(i)?;
        let (i, _) = cut(sym("(")).parse(i)?;
        let (i, surface) = cut(expect("the surface's name", ident)).parse(i)?;
        let (i, _) = cut(sym(")")).parse(i)?;
        let (i, _) = cut(kw("by")).parse(i)?;
        let (i, distance) = cut(quantity).parse(i)?;
        (i, ast::Path::Tangent { surface, distance })
    } else {
        let (i, _) = cut(expect("`to` or `along`", kw("to"))).parse(i)?;
        let (mut i, target) = cut(point).parse(i)?;
        let mut via = Vec::new();
        if let Ok((rest, _)) = kw("via").parse(i) {
            i = rest;
            loop {
                let (rest, p) = cut(point).parse(i)?;
                via.push(p);
                i = rest;
                match sym(",").parse(i) {
                    Ok((rest, _)) => i = rest,
                    Err(_) => break,
                }
            }
        }
        via.shrink_to_fit();
        (i, ast::Path::To { via, target })
    };
    let (i, profile) = cut(expect(
        "a velocity profile: `trapezoid(vmax V, amax A)`",
        trapezoid,
    ))
    .parse(i)?;
    Ok((
        i,
        ast::Move {
            span: start.to(profile.span),
            path,
            profile,
        },
    ))
}

/// Points have at most this many coordinates (a pose: x, y, z, roll, pitch, yaw).
const MAX_COORDS: usize = 6;

/// `point := "(" quantity ("," quantity)* ")"`
fn point(i: Input<'_>) -> PResult<'_, ast::Point> {
    let (i, open) = expect("a point `(X, Y)`", sym("(")).parse(i)?;
    let mut coords = Vec::new();
    let mut i = i;
    loop {
        let (rest, q) = cut(quantity).parse(i)?;
        coords.push(q);
        i = rest;
        if coords.len() > MAX_COORDS {
            return Err(Err::Failure(PError {
                help: Some(
                    "a point has 2 (planar), 3 (position), 4 (position, yaw) or 6 (pose) coordinates",
                ),
                ..PError::at(i, format!("at most {MAX_COORDS} coordinates"))
            }));
        }
        if let Ok((rest, _)) = sym(",").parse(i) {
            i = rest;
            continue;
        }
        let (rest, close) = cut(expect("`,` or `)`", sym(")"))).parse(i)?;
        // The syntax tree of a large mission is mostly such small lists: no spare capacity.
        coords.shrink_to_fit();
        return Ok((
            rest,
            ast::Point {
                coords,
                span: open.to(close),
            },
        ));
    }
}

/// `push := "push" quantity "along" "normal" "(" ident ")" ["gains" "(" "kp" quantity ","
///          "ki" quantity ")"]`
fn push(i: Input<'_>) -> PResult<'_, ast::Push> {
    let (i, start) = kw("push").parse(i)?;
    let (i, force) = cut(quantity).parse(i)?;
    let (i, _) = cut(kw("along")).parse(i)?;
    let (i, _) = cut(kw("normal")).parse(i)?;
    let (i, _) = cut(sym("(")).parse(i)?;
    let (i, surface) = cut(expect("the surface's name", ident)).parse(i)?;
    let (i, close) = cut(sym(")")).parse(i)?;
    let (i, gains) = opt(|i| {
        let (i, g) = kw("gains").parse(i)?;
        let (i, _) = cut(sym("(")).parse(i)?;
        let (i, _) = cut(kw("kp")).parse(i)?;
        let (i, kp) = cut(quantity).parse(i)?;
        let (i, _) = cut(sym(",")).parse(i)?;
        let (i, _) = cut(kw("ki")).parse(i)?;
        let (i, ki) = cut(quantity).parse(i)?;
        let (i, end) = cut(sym(")")).parse(i)?;
        Ok((
            i,
            ast::PiGains {
                kp,
                ki,
                span: g.to(end),
            },
        ))
    })
    .parse(i)?;
    let end = gains.as_ref().map_or(close, |g| g.span);
    Ok((
        i,
        ast::Push {
            force,
            surface,
            gains,
            span: start.to(end),
        },
    ))
}

/// `teleop := "teleop" string "limits" "(" "vmax" quantity "," "amax" quantity ")"`
fn teleop(i: Input<'_>) -> PResult<'_, ast::Teleop> {
    let (i, start) = kw("teleop").parse(i)?;
    let (i, source) = cut(expect("the input file's path in quotes", string)).parse(i)?;
    let (i, limits) = cut(expect(
        "the set-point's bounds: `limits(vmax V, amax A)`",
        |i| bounds(i, "limits"),
    ))
    .parse(i)?;
    Ok((
        i,
        ast::Teleop {
            source,
            span: start.to(limits.span),
            limits,
        },
    ))
}

/// `use := "use" ident ["within" quantity "of" ident ["release" quantity]]`
fn use_stmt(i: Input<'_>) -> PResult<'_, ast::Use> {
    let (i, start) = kw("use").parse(i)?;
    let (i, constraint) = cut(expect("the constraint's name", ident)).parse(i)?;
    let (i, within) = opt(|i| {
        let (i, _) = kw("within").parse(i)?;
        let (i, d) = cut(quantity).parse(i)?;
        let (i, _) = cut(kw("of")).parse(i)?;
        let (i, s) = cut(expect("the surface's name", ident)).parse(i)?;
        Ok((i, (d, s)))
    })
    .parse(i)?;
    let (i, release) = if within.is_some() {
        opt(|i| {
            let (i, _) = kw("release").parse(i)?;
            cut(quantity).parse(i)
        })
        .parse(i)?
    } else {
        (i, None)
    };
    let end = release.as_ref().map_or_else(
        || within.as_ref().map_or(constraint.span, |(_, s)| s.span),
        |q| q.span,
    );
    Ok((
        i,
        ast::Use {
            constraint,
            within,
            release,
            span: start.to(end),
        },
    ))
}

/// `profile := "trapezoid" "(" "vmax" quantity "," "amax" quantity ["," "wmax" quantity ","
/// "wamax" quantity] ")"`
fn trapezoid(i: Input<'_>) -> PResult<'_, ast::Trapezoid> {
    bounds(i, "trapezoid")
}

/// `WORD "(" "vmax" quantity "," "amax" quantity ["," "wmax" quantity "," "wamax" quantity] ")"`
fn bounds<'a>(i: Input<'a>, word: &'static str) -> PResult<'a, ast::Trapezoid> {
    let (i, start) = kw(word).parse(i)?;
    let (i, _) = cut(sym("(")).parse(i)?;
    let (i, _) = cut(kw("vmax")).parse(i)?;
    let (i, vmax) = cut(quantity).parse(i)?;
    let (i, _) = cut(sym(",")).parse(i)?;
    let (i, _) = cut(kw("amax")).parse(i)?;
    let (i, amax) = cut(quantity).parse(i)?;
    let (i, angular) = opt(|i| {
        let (i, _) = sym(",").parse(i)?;
        let (i, _) = cut(kw("wmax")).parse(i)?;
        let (i, wmax) = cut(quantity).parse(i)?;
        let (i, _) = cut(sym(",")).parse(i)?;
        let (i, _) = cut(kw("wamax")).parse(i)?;
        let (i, wamax) = cut(quantity).parse(i)?;
        Ok((i, Box::new((wmax, wamax))))
    })
    .parse(i)?;
    let (i, close) = cut(sym(")")).parse(i)?;
    Ok((
        i,
        ast::Trapezoid {
            vmax,
            amax,
            angular,
            span: start.to(close),
        },
    ))
}

/// `transition := "on" guard ("for" quantity)? "->" ident`
fn transition(i: Input<'_>) -> PResult<'_, ast::Transition> {
    let (i, start) = kw("on").parse(i)?;
    let (i, guard) = cut(guard).parse(i)?;
    let (i, hold) = opt(|i| {
        let (i, _) = kw("for").parse(i)?;
        cut(quantity).map(Box::new).parse(i)
    })
    .parse(i)?;
    let (i, _) = cut(expect("`->` and the state to go to", sym("->"))).parse(i)?;
    let (i, target) = cut(expect("the name of the state to go to", ident)).parse(i)?;
    Ok((
        i,
        ast::Transition {
            guard,
            hold,
            span: start.to(target.span),
            target,
        },
    ))
}

/// Guards nest at most this deep (parentheses and `not`).
pub const MAX_GUARD_DEPTH: usize = 32;

/// `guard := conj ("or" conj)*`, `conj := neg ("and" neg)*`, `neg := "not"* atom`,
/// `atom := "(" guard ")" | "done" | ident cmp quantity`.
///
/// Operator precedence by explicit stacks, not recursion: no input can overflow the stack.
fn guard(mut i: Input<'_>) -> PResult<'_, Guard> {
    enum Op {
        Not(Span),
        And,
        Or,
        Open,
    }
    fn reduce(ops: &mut Vec<Op>, vals: &mut Vec<Guard>, stop_at_or: bool) {
        while let Some(op) = ops.last() {
            match op {
                Op::And | Op::Or if !(stop_at_or && matches!(op, Op::Or)) => {
                    let is_and = matches!(op, Op::And);
                    ops.pop();
                    let (Some(b), Some(a)) = (vals.pop(), vals.pop()) else {
                        return;
                    };
                    // Flatten chains: `a and b and c` is one node.
                    vals.push(match (is_and, a) {
                        (true, Guard::And(mut v)) => {
                            v.push(b);
                            Guard::And(v)
                        }
                        (false, Guard::Or(mut v)) => {
                            v.push(b);
                            Guard::Or(v)
                        }
                        (true, a) => Guard::And(vec![a, b]),
                        (false, a) => Guard::Or(vec![a, b]),
                    });
                }
                _ => return,
            }
        }
    }
    fn negate(ops: &mut Vec<Op>, vals: &mut Vec<Guard>) {
        while let Some(Op::Not(span)) = ops.last() {
            let span = *span;
            ops.pop();
            if let Some(v) = vals.pop() {
                let whole = span.to(v.span());
                vals.push(Guard::Not(Box::new(v), whole));
            }
        }
    }
    let too_deep = |i: Input<'_>| {
        Err(Err::Failure(PError {
            help: Some("split the condition over several transitions, or simplify it"),
            ..PError::at(i, format!("a guard nested at most {MAX_GUARD_DEPTH} deep"))
        }))
    };
    let mut ops: Vec<Op> = Vec::new();
    let mut vals: Vec<Guard> = Vec::new();
    let mut depth = 0usize;
    loop {
        // Prefixes: `not` and `(`. Open parentheses and a run of `not` each count towards the
        // depth limit.
        let mut nots = 0;
        loop {
            if let Ok((rest, span)) = kw("not").parse(i) {
                ops.push(Op::Not(span));
                nots += 1;
                i = rest;
            } else if let Ok((rest, _)) = sym("(").parse(i) {
                ops.push(Op::Open);
                depth += 1;
                i = rest;
            } else {
                break;
            }
            if depth + nots > MAX_GUARD_DEPTH {
                return too_deep(i);
            }
        }
        let (rest, a) = if vals.is_empty() && ops.is_empty() {
            expect(
                "a guard: `done`, or a comparison such as `elapsed > 30 s`",
                atom,
            )
            .parse(i)?
        } else {
            cut(expect(
                "a guard: `done`, or a comparison such as `elapsed > 30 s`",
                atom,
            ))
            .parse(i)?
        };
        i = rest;
        vals.push(a);
        negate(&mut ops, &mut vals);
        // Closing parentheses.
        while let Ok((rest, _)) = sym(")").parse(i) {
            reduce(&mut ops, &mut vals, false);
            match ops.pop() {
                Some(Op::Open) => {
                    depth -= 1;
                    i = rest;
                    negate(&mut ops, &mut vals);
                }
                _ => {
                    return Err(Err::Failure(PError {
                        help: Some("this `)` closes no `(`: remove it, or open it earlier"),
                        ..PError::at(i, "`and`, `or`, `for` or `->`")
                    }));
                }
            }
        }
        if let Ok((rest, _)) = kw("and").parse(i) {
            reduce(&mut ops, &mut vals, true);
            ops.push(Op::And);
            i = rest;
        } else if let Ok((rest, _)) = kw("or").parse(i) {
            reduce(&mut ops, &mut vals, false);
            ops.push(Op::Or);
            i = rest;
        } else {
            reduce(&mut ops, &mut vals, false);
            if let Some(Op::Open) = ops.last() {
                return Err(Err::Failure(PError {
                    help: Some("close every `(` of the guard"),
                    ..PError::at(i, "`)`")
                }));
            }
            let g = vals
                .pop()
                .ok_or_else(|| Err::Error(PError::at(i, "a guard")))?;
            return Ok((i, g));
        }
    }
}

/// `atom := "done" | "contact" | "signal" comparison | comparison` (parentheses are handled
/// by [`guard`]).
fn atom(i: Input<'_>) -> PResult<'_, Guard> {
    if let Ok((rest, span)) = kw("done").parse(i) {
        return Ok((rest, Guard::Done(span)));
    }
    if let Ok((rest, span)) = kw("contact").parse(i) {
        return Ok((rest, Guard::Contact(span)));
    }
    if let Ok((rest, start)) = kw("signal").parse(i) {
        let (rest, mut c) = cut(expect(
            "a signal's name and a comparison: `signal NAME > 0.5`",
            comparison,
        ))
        .parse(rest)?;
        c.span = start.to(c.span);
        return Ok((rest, Guard::Signal(c)));
    }
    comparison.map(Guard::Compare).parse(i)
}

/// `cmp := "<=" | ">=" | "<" | ">"`
fn cmp(i: Input<'_>) -> PResult<'_, Spanned<Cmp>> {
    let one = |s: &'static str, c: Cmp| sym(s).map(move |span| Spanned::new(c, span));
    expect(
        "a comparison (`<`, `<=`, `>`, `>=`)",
        alt((
            one("<=", Cmp::Le),
            one(">=", Cmp::Ge),
            one("<", Cmp::Lt),
            one(">", Cmp::Gt),
        )),
    )
    .parse(i)
}

/// `quantity := number unit? | ident` where the unit follows on the same line; an identifier
/// names a parameter.
fn quantity(i: Input<'_>) -> PResult<'_, ast::Quantity> {
    let w = word(i.fragment());
    if !w.is_empty() && !is_reserved(w) {
        let (i, name) = ident.parse(i)?;
        return Ok((
            i,
            ast::Quantity {
                value: 0.0,
                unit: None,
                span: name.span,
                param: Some(name),
            },
        ));
    }
    number_quantity(i)
}

/// `number unit?`: a quantity written out.
fn number_quantity(i: Input<'_>) -> PResult<'_, ast::Quantity> {
    let start = i.location_offset();
    let (i, (value, number_span)) =
        expect("a number with its unit, e.g. `0.5 m`", number).parse(i)?;
    let blanks = i
        .fragment()
        .find(|c: char| c != ' ' && c != '\t')
        .unwrap_or(i.fragment().len());
    let after_blanks = i.take_from(blanks);
    let unit_len = unit_len(after_blanks.fragment());
    let (i, unit) = if unit_len > 0 {
        let (rest, text) = after_blanks.take_split(unit_len);
        let span = Span::new(text.location_offset(), rest.location_offset());
        (rest, Some(Spanned::new(intern(text.fragment()), span)))
    } else {
        (i, None)
    };
    let end = unit.as_ref().map_or(number_span.end, |u| u.span.end);
    Ok((
        skip_ws(i),
        ast::Quantity {
            value,
            unit,
            span: Span::new(start, end),
            param: None,
        },
    ))
}

/// The length of the unit spelling at the start of `s`: a letter, then letters, digits and
/// `/ ^ ² · *`; zero when that word is a keyword (`0.01 for 2 s`).
pub(crate) fn unit_len(s: &str) -> usize {
    let w = word(s);
    if !w.is_empty() && is_keyword(w) && !after(s, w.len()).starts_with(['/', '^', '²', '·', '*'])
    {
        return 0;
    }
    s.char_indices()
        .take_while(|&(k, c)| {
            if k == 0 {
                c.is_ascii_alphabetic()
            } else {
                c.is_ascii_alphanumeric() || matches!(c, '/' | '^' | '²' | '·' | '*')
            }
        })
        .map(|(k, c)| k + c.len_utf8())
        .last()
        .unwrap_or(0)
}

/// Parses a quantity written out (`0.3 m/s`), as `wmm run --set` gives it.
pub fn parse_quantity(text: &str) -> Option<ast::Quantity> {
    match number_quantity(Input::new(text.trim())) {
        Ok((rest, q)) if rest.fragment().is_empty() => Some(q),
        _ => None,
    }
}

/// `number := [+-]? digit+ ("." digit+)? ([eE] [+-]? digit+)?`, finite.
fn number(i: Input<'_>) -> PResult<'_, (f64, Span)> {
    let k = number_len(i.fragment());
    if k == 0 {
        return Err(Err::Error(PError::at(i, "a number")));
    }
    let (rest, text) = i.take_split(k);
    match text.fragment().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok((rest, (v, span_of(text)))),
        _ => Err(Err::Failure(PError::at(i, "a finite number"))),
    }
}

/// The length of the number at the start of `s` (0 if none):
/// `[+-]? digit+ ("." digit+)? ([eE] [+-]? digit+)?`.
pub(crate) fn number_len(s: &str) -> usize {
    let b = s.as_bytes();
    let digits = |from: usize| {
        from + b
            .get(from..)
            .unwrap_or_default()
            .iter()
            .take_while(|x| x.is_ascii_digit())
            .count()
    };
    let sign = usize::from(matches!(b.first(), Some(b'+' | b'-')));
    let mut k = digits(sign);
    if k == sign {
        return 0;
    }
    if b.get(k) == Some(&b'.') && b.get(k + 1).is_some_and(u8::is_ascii_digit) {
        k = digits(k + 1);
    }
    if matches!(b.get(k), Some(b'e' | b'E')) {
        let exp_sign = usize::from(matches!(b.get(k + 1), Some(b'+' | b'-')));
        let end = digits(k + 1 + exp_sign);
        if end > k + 1 + exp_sign {
            k = end;
        }
    }
    k
}

/// `string := '"' [^"\n]* '"'`
fn string(i: Input<'_>) -> PResult<'_, Spanned<String>> {
    if !i.fragment().starts_with('"') {
        return Err(Err::Error(PError::at(i, "a string in double quotes")));
    }
    let body = after(i.fragment(), 1);
    match body.find(['"', '\n']) {
        Some(k) if body.as_bytes().get(k) == Some(&b'"') => {
            let (rest, text) = i.take_split(k + 2);
            let value = body.get(..k).unwrap_or_default().to_string();
            Ok((skip_ws(rest), Spanned::new(value, span_of(text))))
        }
        _ => {
            let line_end = 1 + body.find('\n').unwrap_or(body.len());
            Err(Err::Failure(PError {
                help: Some("close the string with `\"` on the same line"),
                ..PError::at(i.take_from(line_end), "a closing `\"`")
            }))
        }
    }
}

/// `ident := [A-Za-z_] [A-Za-z0-9_]*`
fn ident(i: Input<'_>) -> PResult<'_, ast::Ident> {
    let n = word_len(i.fragment());
    if n == 0 {
        return Err(Err::Error(PError::at(i, "a name")));
    }
    if is_reserved(word(i.fragment())) {
        return Err(Err::Error(PError {
            help: Some("this word is reserved by the language: it cannot be a name"),
            ..PError::at(i, "a name")
        }));
    }
    let (rest, text) = i.take_split(n);
    Ok((
        skip_ws(rest),
        Spanned::new(intern(text.fragment()), span_of(text)),
    ))
}

/// A keyword: exactly `word`, not the start of a longer name.
fn kw<'a>(word: &'static str) -> impl Parser<Input<'a>, Output = Span, Error = PError> {
    move |i: Input<'a>| {
        if self::word(i.fragment()) == word {
            let (rest, text) = i.take_split(word.len());
            Ok((skip_ws(rest), span_of(text)))
        } else {
            Err(Err::Error(PError::at(i, Expected::Token(word))))
        }
    }
}

/// A punctuation token.
fn sym<'a>(token: &'static str) -> impl Parser<Input<'a>, Output = Span, Error = PError> {
    move |i: Input<'a>| {
        if i.fragment().starts_with(token) {
            let (rest, text) = i.take_split(token.len());
            Ok((skip_ws(rest), span_of(text)))
        } else {
            Err(Err::Error(PError::at(i, Expected::Token(token))))
        }
    }
}

/// Names what `p` expects when it fails without consuming anything.
fn expect<'a, O>(
    what: &'static str,
    mut p: impl Parser<Input<'a>, Output = O, Error = PError>,
) -> impl Parser<Input<'a>, Output = O, Error = PError> {
    move |i: Input<'a>| {
        p.parse(i).map_err(|e| match e {
            // A failure already says what is wrong (a number too large, a string not closed).
            Err::Error(mut err) => {
                if err.offset == i.location_offset() {
                    err.expected = what.into();
                }
                Err::Error(err)
            }
            other => other,
        })
    }
}

fn finish<'a, T>(r: PResult<'a, T>) -> Result<(Input<'a>, T), PError> {
    r.map_err(|e| match e {
        Err::Error(e) | Err::Failure(e) => e,
        Err::Incomplete(_) => PError {
            offset: usize::MAX,
            expected: Expected::Text("more input"),
            help: None,
        },
    })
}

fn word_len(s: &str) -> usize {
    let b = s.as_bytes();
    if !b
        .first()
        .is_some_and(|c| c.is_ascii_alphabetic() || *c == b'_')
    {
        return 0;
    }
    b.iter()
        .take_while(|c| c.is_ascii_alphanumeric() || **c == b'_')
        .count()
}

/// The word `s` starts with (ASCII letters, digits and `_`, not starting with a digit; empty
/// when it starts otherwise).
fn word(s: &str) -> &str {
    // A word is ASCII, so its end is a character boundary.
    s.get(..word_len(s)).unwrap_or_default()
}

/// What follows byte `k` of `s` (empty past its end or off a character boundary).
fn after(s: &str, k: usize) -> &str {
    s.get(k..).unwrap_or_default()
}

fn peek_word<'s>(i: Input<'s>) -> &'s str {
    word(i.fragment())
}

/// Skips blanks, newlines and `//` comments.
/// Whitespace between tokens, the one definition the parser and `wmm fmt` share: space, tab,
/// line feed, carriage return, form feed. Other Unicode whitespace (a non-breaking space, an
/// ideographic space, U+2028, NEL, a vertical tab) is reported where it stands.
pub(crate) fn is_blank(c: char) -> bool {
    matches!(c, ' ' | '\t' | '\n' | '\r' | '\u{000C}')
}

/// A UTF-8 byte order mark, skipped at the start of a file (editors on Windows write one).
pub(crate) const BOM: char = '\u{FEFF}';

/// The name of an invisible character that is not [`is_blank`], for a diagnostic.
fn invisible(c: char) -> Option<&'static str> {
    Some(match c {
        '\u{00A0}' => "a non-breaking space",
        '\u{3000}' => "an ideographic space",
        '\u{2028}' => "a line separator",
        '\u{2029}' => "a paragraph separator",
        '\u{0085}' => "a next-line control (NEL)",
        '\u{000B}' => "a vertical tab",
        '\u{200B}' => "a zero-width space",
        BOM => "a byte order mark not at the start of the file",
        c if c.is_whitespace() && !is_blank(c) => "a Unicode space",
        _ => return None,
    })
}

fn skip_ws(i: Input<'_>) -> Input<'_> {
    let s = i.fragment();
    let mut k = 0;
    loop {
        let rest = after(s, k);
        let trimmed = rest.trim_start_matches(is_blank);
        k += rest.len() - trimmed.len();
        if trimmed.starts_with("//") {
            k += trimmed.find('\n').unwrap_or(trimmed.len());
        } else {
            return i.take_from(k);
        }
    }
}

/// Error recovery: skips the rest of the line at `i`, and the whole of any block that the line
/// opens, stopping before a `}` that closes an enclosing block.
fn skip_line(i: Input<'_>) -> Input<'_> {
    let s = i.fragment().as_bytes();
    let mut depth = 0usize;
    let mut in_string = false;
    let mut k = 0;
    while let Some(&c) = s.get(k) {
        if in_string && c != b'\n' {
            in_string = c != b'"';
        } else {
            in_string = false;
            match c {
                b'"' => in_string = true,
                b'{' => depth += 1,
                b'}' if depth == 0 => break,
                b'}' => depth -= 1,
                b'\n' if depth == 0 => {
                    k += 1;
                    break;
                }
                b'/' if s.get(k + 1) == Some(&b'/') => {
                    while s.get(k).is_some_and(|&c| c != b'\n') {
                        k += 1;
                    }
                    continue;
                }
                _ => {}
            }
        }
        k += 1;
    }
    // Never stand still: a lone `}` at the start is skipped as well.
    if k == 0 && !s.is_empty() {
        k = 1;
    }
    i.take_from(k)
}

fn span_of(i: Input<'_>) -> Span {
    Span::new(
        i.location_offset(),
        i.location_offset() + i.fragment().len(),
    )
}

fn span_at(i: Input<'_>) -> Span {
    Span::new(i.location_offset(), i.location_offset())
}

fn unclosed(what: &str, open: Span, at: Input<'_>, src: &str) -> Diagnostic {
    // At the end of the file, point just after the last text rather than past a final newline.
    let at = at.location_offset().min(src.trim_end().len());
    crate::codes::parse::unclosed(what, Span::new(at, at), open)
}

/// The syntax diagnostic for a parse error: what was expected, what was found.
fn syntax_error(e: &PError, src: &str) -> Diagnostic {
    let at = e.offset.min(src.len());
    let rest = after(src, at);
    let (found, len) = if rest.is_empty() {
        ("end of file".to_string(), 0)
    } else if word_len(rest) > 0 {
        let w = word(rest);
        (format!("`{w}`"), w.len())
    } else {
        let c = rest.chars().next().map_or(' ', |c| c);
        if let Some(name) = invisible(c) {
            let found = format!("{name} (U+{:04X})", u32::from(c));
            return crate::codes::parse::syntax(
                &found,
                &e.expected,
                Some(
                    "between words wmm reads spaces, tabs and line breaks only: replace it with a space",
                ),
                Span::new(at, at + c.len_utf8()),
            );
        }
        let shown = if c == '\n' {
            "end of line".to_string()
        } else {
            format!("`{c}`")
        };
        (shown, c.len_utf8())
    };
    crate::codes::parse::syntax(&found, &e.expected, e.help, Span::new(at, at + len))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spans_cover_their_text() {
        let src = "mission \"m\" {\n  period 10 ms\n  final done_ok failure\n}\n";
        let (file, diags) = parse(src);
        assert!(diags.is_empty(), "{diags:?}");
        let m = file.mission.expect("mission parsed");
        assert_eq!(&src[m.name.span.start..m.name.span.end], "\"m\"");
        let Item::Period(q) = &m.items[0] else {
            panic!("period first")
        };
        assert_eq!(&src[q.span.start..q.span.end], "10 ms");
        let Item::Final(f) = &m.items[1] else {
            panic!("final second")
        };
        assert_eq!(&src[f.span.start..f.span.end], "final done_ok failure");
        assert_eq!(&src[m.span.start..m.span.end], src.trim_end());
    }

    #[test]
    fn units_stop_at_the_line_end() {
        let (file, diags) = parse("mission \"m\" {\n period 10\n final x\n}");
        assert!(diags.is_empty(), "{diags:?}");
        let m = file.mission.expect("parsed");
        let Item::Period(q) = &m.items[0] else {
            panic!("period first")
        };
        assert_eq!(q.unit, None);
        assert_eq!(m.items.len(), 2);
    }

    #[test]
    fn every_bad_line_is_reported() {
        let src = "mission \"m\" {\n robt \"x\"\n task a {\n  move too (1 m, 2 m)\n  on done -> b\n  jump\n }\n final b\n}\n";
        let (file, diags) = parse(src);
        let codes: Vec<_> = diags.iter().map(|d| d.message.as_str()).collect();
        assert_eq!(
            codes,
            [
                "expected `robot`, `scene`, `period`, `control`, `operational`, `weight`, `blend`, `slow_down`, `alpha_max`, `takeover`, `contact`, `constraint`, `param`, `task` or `final`, found `robt`",
                "expected `to` or `along`, found `too`",
                "expected `move`, `hold`, `push`, `teleop`, `use`, `ignore`, `carry` or `on`, found `jump`",
            ]
        );
        let m = file.mission.expect("parsed");
        assert_eq!(m.tasks().count(), 1);
        assert_eq!(m.finals().count(), 1);
    }

    #[test]
    fn no_input_panics() {
        for src in [
            "",
            "}",
            "{",
            "mission",
            "mission \"",
            "mission \"a\" {",
            "mission \"a\" { task",
            "\u{0}\u{fffd}é",
            "mission \"a\" { period 1e999 s }",
            "mission \"a\" {}}}",
        ] {
            let _ = parse(src);
        }
    }
}
