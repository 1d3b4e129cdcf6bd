//! The diagnostics of the checks: of the mission alone (`check`), of its parameters and overrides (`params`), and against its robot, scene and files (`facts`): one constructor per code.

use crate::{
    diag::{Diagnostic, EditText},
    span::Span,
};

/// `wmm::check::actuator_slower`
pub fn actuator_slower(at: Span, at2: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::check::actuator_slower",
        "the actuator loop is slower than the operational loop",
    )
    .label(at, "actuator period")
    .label(at2, "operational period")
    .help(
        "the low-level velocity loop runs faster: e.g. `actuator period 5 ms` under `period 10 ms`",
    )
}

/// `wmm::check::bad_argument`
pub fn bad_argument(message: impl Into<String>, at: Span, help: impl Into<String>) -> Diagnostic {
    Diagnostic::error("wmm::check::bad_argument", message)
        .label(at, "here")
        .help(help)
}

/// `wmm::check::beyond_limits`
pub fn beyond_limits(
    v: impl std::fmt::Display,
    robot: impl std::fmt::Display,
    max_tool_speed: impl std::fmt::Display,
    at: Span,
) -> Diagnostic {
    Diagnostic::error(
        "wmm::check::beyond_limits",
        format!(
            "{v} m/s is beyond what the robot `{robot}` can reach ({max_tool_speed:.3} m/s at most)"
        ),
    )
    .label(at, "too fast for this robot")
    .help(format!(
        "the velocity limits of its platform and joints bound the end-effector's \
                         speed by {max_tool_speed:.3} m/s: ask for less"
    ))
}

/// `wmm::check::blend_too_long`
pub fn blend_too_long(
    b: impl std::fmt::Display,
    bound: impl std::fmt::Display,
    task: impl std::fmt::Display,
    at: Span,
    at2: Span,
) -> Diagnostic {
    longer_than_task(
        "wmm::check::blend_too_long",
        "blend",
        b,
        bound,
        task,
        at,
        at2,
    )
    .help("shorten the blend, or give the task more time: a switch would never finish blending")
}

/// `wmm::check::dwell_too_long`
pub fn dwell_too_long(
    d: impl std::fmt::Display,
    bound: impl std::fmt::Display,
    task: impl std::fmt::Display,
    at: Span,
    at2: Span,
) -> Diagnostic {
    longer_than_task(
        "wmm::check::dwell_too_long",
        "takeover dwell",
        d,
        bound,
        task,
        at,
        at2,
    )
    .help(
        "shorten the dwell, or give the task more time: a more critical constraint could \
             only take over by the margin",
    )
}

/// A time of a constraint's (`what`) longer than the task can last by its timeout: the
/// warning both `blend_too_long` and `dwell_too_long` are, without its help.
fn longer_than_task(
    code: &'static str,
    what: &str,
    value: impl std::fmt::Display,
    bound: impl std::fmt::Display,
    task: impl std::fmt::Display,
    at: Span,
    at2: Span,
) -> Diagnostic {
    let label = what.rsplit(' ').next().unwrap_or(what);
    Diagnostic::warning(
        code,
        format!("a {value} s {what} is longer than the task `{task}` can last ({bound} s)"),
    )
    .label(at, format!("{label} time"))
    .label(at2, "the task ends by this timeout")
}

/// `wmm::check::done_without_motion`
pub fn done_without_motion(task: impl std::fmt::Display, at: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::check::done_without_motion",
        format!("`done` in the task `{task}`, which has no motion to finish"),
    )
    .label(at, "never becomes true")
    .help("add a `move to ...` line, or use `on elapsed > DURATION`")
}

/// `wmm::check::always_without_threshold`
pub fn always_without_threshold(constraint: impl std::fmt::Display, at: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::check::always_without_threshold",
        format!("the constraint `{constraint}` is `always` but has no activation threshold"),
    )
    .label(at, "acts whenever its indicator is within its thresholds")
    .help("add `activate when ...` and `release when ...` to its block, e.g. `activate when distance < 0.3 m`")
}

/// `wmm::check::always_default`
pub fn always_default(constraint: impl std::fmt::Display, at: Span, at2: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::check::always_default",
        format!("the constraint `{constraint}` is both `default` and `always`"),
    )
    .label(at, "acts within its thresholds, above the others")
    .label(at2, "acts when no other constraint does")
    .help("keep `always` for a constraint that must never yield, `default` for the one that acts when none is critical")
}

/// `wmm::check::duplicate_default`
pub fn duplicate_default(at: Span, at2: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::check::duplicate_default",
        "two constraints are marked `default`",
    )
    .label(at, "second default")
    .label(at2, "first default")
    .help("one constraint is active when none is critical: keep one `default`")
}

/// `wmm::check::duplicate_motion`
pub fn duplicate_motion(at: Span, at2: Span) -> Diagnostic {
    Diagnostic::error("wmm::check::duplicate_motion", "a task has one motion")
        .label(at, "second motion")
        .label(at2, "first motion")
        .help("split the motions into tasks chained by `on done -> NEXT`")
}

/// `wmm::check::duplicate_param`
pub fn duplicate_param(param: impl std::fmt::Display, at: Span, at2: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::check::duplicate_param",
        format!("the parameter `{param}` is defined twice"),
    )
    .label(at, "defined again here")
    .label(at2, "first defined here")
    .help("keep one `param` line per name")
}

/// `wmm::check::duplicate_push`
pub fn duplicate_push(at: Span, at2: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::check::duplicate_push",
        "a task has one force set-point",
    )
    .label(at, "second `push`")
    .label(at2, "first `push`")
    .help("keep one `push` line")
}

/// `wmm::check::empty_path`: `input` for a `teleop` task's recorded input, else the robot or
/// scene file of the header.
pub fn empty_path(input: bool, at: Span) -> Diagnostic {
    let (message, help) = if input {
        (
            "the input's path is empty",
            "name the recorded input, relative to the mission file",
        )
    } else {
        (
            "the file's path is empty",
            "write the path of the file, relative to the mission file",
        )
    };
    Diagnostic::error("wmm::check::empty_path", message)
        .label(at, "no file named")
        .help(help)
}

/// `wmm::check::force_wait_without_timeout`
pub fn force_wait_without_timeout(task: impl std::fmt::Display, at: Span) -> Diagnostic {
    Diagnostic::warning(
        "wmm::check::force_wait_without_timeout",
        format!("the task `{task}` waits for a force with no timeout"),
    )
    .label(at, "if the contact never comes, the mission waits forever")
    .help("add `on elapsed > DURATION -> STATE` to leave the task if the contact does not come")
}

/// `wmm::check::input_not_found`
pub fn input_not_found(input: impl std::fmt::Display, at: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::check::input_not_found",
        format!("cannot read the input file `{input}`"),
    )
    .label(at, "this file")
    .help("the path is relative to the mission file's folder")
}

/// `wmm::check::missing_activate`
pub fn missing_activate(constraint: impl std::fmt::Display, at: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::check::missing_activate",
        format!("the constraint `{constraint}` releases but never activates"),
    )
    .label(at, "release threshold")
    .help("add `activate when ...` on the critical side of the release threshold")
}

/// `wmm::check::missing_period`
pub fn missing_period(at: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::check::missing_period",
        "the mission has no operational period",
    )
    .label(at, "how often does the controller run?")
    .help("add `period 10 ms` (the paper's operational loop runs every 10 to 20 ms)")
}

/// `wmm::check::missing_release`
pub fn missing_release(
    constraint: impl std::fmt::Display,
    at: Span,
    a_sensor: impl std::fmt::Display,
    opposite: impl std::fmt::Display,
) -> Diagnostic {
    Diagnostic::error("wmm::check::missing_release", format!("the constraint `{constraint}` activates but never releases"))
        .label(at, "activation threshold")
        .help(format!("add a release threshold on the other side, e.g. `release when {a_sensor} {opposite} ...`: the \
                 gap between the two (hysteresis) keeps the arbitration from chattering"))
}

/// `wmm::check::missing_robot`
pub fn missing_robot(at: Span) -> Diagnostic {
    Diagnostic::error("wmm::check::missing_robot", "the mission names no robot")
        .label(at, "which robot runs this mission?")
        .help("add `robot \"../examples/robots/unicycle_2r.ron\"` (a path relative to the mission file)")
}

/// `wmm::check::missing_unit`
pub fn missing_unit(
    what: impl std::fmt::Display,
    at: Span,
    dim: impl std::fmt::Display,
    example: impl std::fmt::Display,
    value: impl std::fmt::Display,
) -> Diagnostic {
    Diagnostic::error("wmm::check::missing_unit", format!("{what} needs a unit"))
        .label(at, format!("{dim} without a unit"))
        .help(format!("write it with a unit, e.g. `{value} {example}`"))
}

/// `wmm::check::negative`
pub fn negative(what: impl std::fmt::Display, at: Span) -> Diagnostic {
    Diagnostic::error("wmm::check::negative", format!("{what} is negative"))
        .label(at, "below zero")
        .help(format!("give {what} a value of zero or more"))
}

/// `wmm::check::no_final_state`
pub fn no_final_state(at: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::check::no_final_state",
        "the mission has no final state",
    )
    .label(at, "this mission never ends")
    .help("add `final finish` (success) or `final abort failure`, and transitions to it")
}

/// `wmm::check::no_force_sensor`
pub fn no_force_sensor(robot: impl std::fmt::Display, at: Span) -> Diagnostic {
    Diagnostic::error("wmm::check::no_force_sensor", format!("the robot `{robot}` has no force sensor"))
        .label(at, "needs the end-effector force")
        .help("declare it in the robot file (`sensors: Sensors(force: true)`), or guard on something the robot measures")
}

/// `wmm::check::no_redundancy`
pub fn no_redundancy(
    robot: impl std::fmt::Display,
    inputs: impl std::fmt::Display,
    op_dim: impl std::fmt::Display,
    at: Span,
    at2: Span,
) -> Diagnostic {
    Diagnostic::warning("wmm::check::no_redundancy", format!("the robot `{robot}` has exactly {inputs} control inputs for {op_dim} coordinates: no redundancy is left for constraints"))
        .label(at, "this constraint can never act")
        .label(at2, "operational space")
        .help("a constraint acts in the null space of the operational task: use fewer operational coordinates")
}

/// `wmm::check::no_task`
pub fn no_task(at: Span) -> Diagnostic {
    Diagnostic::error("wmm::check::no_task", "the mission has no task")
        .label(at, "this mission")
        .help("add `task NAME { ... }`; the first task is where the mission starts")
}

/// `wmm::check::no_way_out`
pub fn no_way_out(task: impl std::fmt::Display, at: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::check::no_way_out",
        format!("the task `{task}` has no transition: the mission would stay in it forever"),
    )
    .label(at, "no way out of this task")
    .help("add `on done -> NEXT` or `on elapsed > DURATION -> NEXT`")
}

/// `wmm::check::operational_too_large`
pub fn operational_too_large(
    robot: impl std::fmt::Display,
    inputs: impl std::fmt::Display,
    op_dim: impl std::fmt::Display,
    at: Span,
    op_name: impl std::fmt::Display,
    delta_mob: impl std::fmt::Display,
    joints: impl std::fmt::Display,
) -> Diagnostic {
    Diagnostic::error("wmm::check::operational_too_large", format!("the robot `{robot}` has {inputs} control inputs and cannot control {op_dim} operational coordinates"))
        .label(at, format!("`{op_name}`: {op_dim} coordinates"))
        .help(format!("its platform has a degree of mobility of {delta_mob} and its arm {joints} joints: choose an \
                 operational space of at most {inputs} coordinates"))
}

/// `wmm::check::operational_rank`
pub fn operational_rank(
    robot: impl std::fmt::Display,
    rank: usize,
    dim: usize,
    space: &str,
    fits: &[&str],
    at: Span,
) -> Diagnostic {
    let choose = if fits.is_empty() {
        String::new()
    } else {
        format!(
            ": choose {}",
            fits.iter()
                .map(|f| format!("`operational {f}`"))
                .collect::<Vec<_>>()
                .join(" or ")
        )
    };
    Diagnostic::error(
        "wmm::check::operational_rank",
        format!("the robot `{robot}` can move its tool in only {rank} of the {dim} coordinates of `operational {space}`"),
    )
    .label(at, format!("`{space}`: {dim} coordinates, the rank of J̄ is {rank} at most"))
    .help(format!("its degree of manipulability in this space (the rank of J̄ = J S over its configurations) is {rank} < {dim}: its arm cannot raise or turn the tool that way{choose}"))
}

/// What needs an orientation the space does not control (`wmm::check::no_orientation`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Orientation {
    /// A guard on `orientation_error`.
    Guard,
    /// A profile's `wmax`, `wamax`.
    Bound,
}

/// `wmm::check::unlimited_joint`
pub fn unlimited_joint(
    robot: impl std::fmt::Display,
    joint: impl std::fmt::Display,
    at: Span,
) -> Diagnostic {
    Diagnostic::warning(
        "wmm::check::unlimited_joint",
        format!("the joint `{joint}` of the robot `{robot}` is continuous: it has no limits to keep away from"),
    )
    .label(at, "no position limit")
    .help("the joint-limit potential leaves it out; remove it from the list")
}

/// `wmm::check::yaw_ill_defined`
pub fn yaw_ill_defined(robot: impl std::fmt::Display, elevation_deg: f64, at: Span) -> Diagnostic {
    Diagnostic::warning(
        "wmm::check::yaw_ill_defined",
        format!("the yaw of `position_yaw` is ill-defined for the robot `{robot}` at home: its tool's x axis is {elevation_deg:.0}° from the horizontal"),
    )
    .label(at, "the yaw is the heading of the tool's x axis")
    .help("near the vertical a small tilt turns the heading a lot and the control of the yaw degrades: use `operational pose`, or a tool frame whose x axis is horizontal (the robot file's `tool: Pose(rpy: ...)`)")
}

/// `wmm::check::no_orientation`
pub fn no_orientation(what: Orientation, space: impl std::fmt::Display, at: Span) -> Diagnostic {
    match what {
        Orientation::Guard => Diagnostic::error(
            "wmm::check::no_orientation",
            format!("`orientation_error` reads an orientation that `operational {space}` does not control"),
        )
        .label(at, "no orientation set-point to compare with")
        .help("control the orientation with `operational pose` (or its yaw with `position_yaw`), or guard on `error`"),
        Orientation::Bound => Diagnostic::error(
            "wmm::check::no_orientation",
            format!("`wmax` and `wamax` bound a rotation that `operational {space}` does not control"),
        )
        .label(at, "no orientation to move")
        .help("remove them, or control the orientation with `operational pose` (or its yaw with `position_yaw`)"),
    }
}

/// `wmm::check::period_ratio`
pub fn period_ratio(at: Span, ratio: impl std::fmt::Display, at2: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::check::period_ratio",
        "the operational period is not a whole number of actuator periods",
    )
    .label(at, format!("{ratio:.3} actuator periods"))
    .label(at2, "actuator period")
    .help("choose periods whose ratio is a whole number, e.g. 10 ms and 5 ms")
}

/// `wmm::check::push_with_free_motion`
pub fn push_with_free_motion(at: Span, at2: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::check::push_with_free_motion",
        "a `push` combines with a motion along the surface only",
    )
    .label(at, "this motion would fight the force along the normal")
    .label(at2, "the force set-point")
    .help("write `move along tangent(SURFACE) by DISTANCE trapezoid(...)`, or `hold`")
}

/// `wmm::check::release_wrong_side`
pub fn release_wrong_side(
    at: Span,
    side: impl std::fmt::Display,
    at2: Span,
    a_sensor: impl std::fmt::Display,
    a_cmp: impl std::fmt::Display,
    opposite: impl std::fmt::Display,
    a_below: impl std::fmt::Display,
) -> Diagnostic {
    Diagnostic::error("wmm::check::release_wrong_side", "the release threshold is on the wrong side of the activation threshold")
        .label(at, format!("must release {side} the activation value"))
        .label(at2, "activation")
        .help(format!("activating when `{a_sensor} {a_cmp} X` needs `release when {a_sensor} {opposite} Y` with Y {a_below} X \
                         (hysteresis)"))
}

/// `wmm::check::use_release_inside`
pub fn use_release_inside(at: Span, at2: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::check::use_release_inside",
        "the use is released nearer the surface than it begins",
    )
    .label(at, "released beyond this distance")
    .label(at2, "used within this one")
    .help("give a `release` distance at least the `within` one (hysteresis: e.g. `within 0.2 m of board release 0.3 m`), or leave it out (1.25 times the `within` distance)")
}

/// `wmm::check::shadowed_guard`
pub fn shadowed_guard(at: Span, at2: Span) -> Diagnostic {
    Diagnostic::warning(
        "wmm::check::shadowed_guard",
        "this transition can never fire",
    )
    .label(at, "whenever this holds, the earlier guard holds")
    .label(at2, "this one is tried first")
    .help("transitions are tried in the order written; put the narrower one first, or remove one")
}

/// `wmm::check::surface_mismatch`
pub fn surface_mismatch(at: Span, at2: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::check::surface_mismatch",
        "the force and the tangential motion are on different surfaces",
    )
    .label(at, "moves along this surface")
    .label(at2, "pushes on this one")
    .help("hybrid force/velocity control pushes on the surface it slides along")
}

/// `wmm::check::unit_mismatch`
pub fn unit_mismatch(
    what: impl std::fmt::Display,
    dim: impl std::fmt::Display,
    unit_dim: impl std::fmt::Display,
    at: Span,
    unit_name: impl std::fmt::Display,
    example: impl std::fmt::Display,
) -> Diagnostic {
    Diagnostic::error(
        "wmm::check::unit_mismatch",
        format!("{what} must be {dim}, not {unit_dim}"),
    )
    .label(at, format!("`{unit_name}` is {unit_dim}"))
    .help(format!("use a unit of {dim}, e.g. `{example}`"))
}

/// `wmm::check::no_final`
pub fn no_final(name: impl std::fmt::Display, at: Span, others: &[String]) -> Diagnostic {
    let trapped = if others.is_empty() {
        String::new()
    } else {
        format!(": it only leads to {}", others.join(", "))
    };
    Diagnostic::error(
        "wmm::check::no_final",
        format!("no final state can be reached from `{name}`{trapped}"),
    )
    .label(at, "the mission can enter this state and never end")
    .help("add a transition to a final state, e.g. `on elapsed > 30 s -> abort` with `final abort failure`")
}

/// `wmm::check::no_timeout`
pub fn no_timeout(name: impl std::fmt::Display, at: Span) -> Diagnostic {
    Diagnostic::warning(
        "wmm::check::no_timeout",
        format!("the task `{name}` has no timeout"),
    )
    .label(at, "nothing bounds how long it lasts")
    .help("add `on elapsed > T -> STATE`: the run's default time limit is the sum of its tasks' timeouts")
}

/// `wmm::check::unreachable`
pub fn unreachable(
    name: impl std::fmt::Display,
    at: Span,
    name2: impl std::fmt::Display,
) -> Diagnostic {
    Diagnostic::warning(
        "wmm::check::unreachable",
        format!("the state `{name}` is never reached"),
    )
    .label(at, "no transition leads here")
    .help(format!(
        "the mission starts at `{name2}`; add a transition `-> {name}` or remove this state"
    ))
}

/// `wmm::check::unused_constraint`
pub fn unused_constraint(constraint: impl std::fmt::Display, at: Span) -> Diagnostic {
    Diagnostic::warning(
        "wmm::check::unused_constraint",
        format!("the constraint `{constraint}` can never be active"),
    )
    .label(
        at,
        "no activation threshold, not the default, used by no task",
    )
    .help("add `activate when ...`/`release when ...`, mark it `default`, or `use` it in a task")
}

/// `wmm::check::use_and_ignore`
pub fn use_and_ignore(name: impl std::fmt::Display, at: Span, at2: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::check::use_and_ignore",
        format!("the constraint `{name}` is both used and ignored"),
    )
    .label(at, "ignored here")
    .label(at2, "used here")
    .help("keep one of the two lines")
}

/// `wmm::check::wrong_direction`
pub fn wrong_direction(at: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::check::wrong_direction",
        "the trajectory slows down when its indicator is small, not large",
    )
    .label(at, "compare with `<`")
    .help("write `slow_down when alpha < 0.2`")
}

/// `wmm::check::zero_normal`
pub fn zero_normal(at: Span) -> Diagnostic {
    Diagnostic::error("wmm::check::zero_normal", "the normal is zero")
        .label(at, "no direction")
        .help("give a non-zero direction; it is normalised")
}

/// What was given twice (`wmm::check::duplicate_item`).
#[derive(Debug, Clone, Copy)]
pub enum Twice<'a> {
    /// A header item (`robot`, `period`, ...).
    Item { what: &'a str },
    /// A statement of a constraint block (`gain`, `blend`, ...).
    InConstraint { what: &'a str, constraint: &'a str },
    /// A constraint named twice by a task's `use` or `ignore` lines (a warning).
    InTask { what: &'a str, constraint: &'a str },
}

/// `wmm::check::duplicate_item`
pub fn duplicate_item(twice: Twice<'_>, again: Span, first: Span) -> Diagnostic {
    match twice {
        Twice::Item { what } => Diagnostic::error(
            "wmm::check::duplicate_item",
            format!("`{what}` is given twice"),
        )
        .label(again, "given again here")
        .label(first, "first given here")
        .help(format!("keep one `{what}` line")),
        Twice::InConstraint { what, constraint } => Diagnostic::error(
            "wmm::check::duplicate_item",
            format!("`{what}` is given twice in the constraint `{constraint}`"),
        )
        .label(again, "given again here")
        .label(first, "first given here")
        .help(format!("keep one `{what}` line")),
        Twice::InTask { what, constraint } => Diagnostic::warning(
            "wmm::check::duplicate_item",
            format!("the constraint `{constraint}` is {what} twice"),
        )
        .label(again, "again here")
        .label(first, "first here")
        .help("keep one line"),
    }
}

/// What a name was defined as twice (`wmm::check::duplicate_name`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Defined {
    Constraint,
    State,
}

/// `wmm::check::duplicate_name`
pub fn duplicate_name(kind: Defined, name: &str, again: Span, first: Span) -> Diagnostic {
    let (what, help) = match kind {
        Defined::Constraint => ("constraint", "rename one of them"),
        Defined::State => (
            "state",
            "rename one of them; transitions name states, so names must be unique",
        ),
    };
    Diagnostic::error(
        "wmm::check::duplicate_name",
        format!("the {what} `{name}` is defined twice"),
    )
    .label(again, "defined again here")
    .label(first, "first defined here")
    .help(help)
}

/// Why an override is not a value of its parameter (`wmm::check::bad_override`).
#[derive(Debug, Clone, Copy)]
pub enum BadOverride<'a> {
    NotAQuantity,
    /// The override's dimension, and the parameter's.
    Dimension {
        given: &'a str,
        declared: &'a str,
    },
}

/// `wmm::check::bad_override`
pub fn bad_override(why: BadOverride<'_>, name: &str, text: &str, decl: Span) -> Diagnostic {
    match why {
        BadOverride::NotAQuantity => Diagnostic::error(
            "wmm::check::bad_override",
            format!("`--set {name}={text}`: `{text}` is not a quantity"),
        )
        .label(decl, "the parameter")
        .help("give a number and its unit, e.g. `--set speed=0.2m/s`"),
        BadOverride::Dimension { given, declared } => Diagnostic::error(
            "wmm::check::bad_override",
            format!("`--set {name}={text}` is {given}, the parameter is {declared}"),
        )
        .label(decl, "declared here")
        .help("give the override in a unit of the parameter's dimension"),
    }
}

/// `wmm::check::negative_time`: `what` is `None` for an `elapsed` guard's value.
pub fn negative_time(what: Option<&str>, at: Span) -> Diagnostic {
    match what {
        None => Diagnostic::error(
            "wmm::check::negative_time",
            "elapsed time is never negative",
        )
        .label(at, "a negative duration")
        .help("compare against a duration of zero or more"),
        Some(what) => Diagnostic::error("wmm::check::negative_time", format!("{what} is negative"))
            .label(at, "a negative duration")
            .help("give a duration of zero or more"),
    }
}

/// What needs the scene the mission does not name (`wmm::check::no_scene`).
#[derive(Debug, Clone, Copy)]
pub enum NeedsScene<'a> {
    /// Obstacle avoidance: never critical without obstacles (a warning).
    Avoidance,
    /// A surface named by a constraint or a motion.
    Surface(&'a str),
    /// A guard on a distance measured in the scene.
    Sensor(&'a str),
}

/// `wmm::check::no_scene`
pub fn no_scene(needs: NeedsScene<'_>, at: Span) -> Diagnostic {
    match needs {
        NeedsScene::Avoidance => Diagnostic::warning(
            "wmm::check::no_scene",
            "obstacle avoidance without a scene: there are no obstacles to avoid",
        )
        .label(at, "never critical")
        .help("add `scene \"FILE\"` naming the obstacles"),
        NeedsScene::Surface(name) => Diagnostic::error(
            "wmm::check::no_scene",
            format!("the surface `{name}` needs a scene"),
        )
        .label(at, "surfaces are defined in the scene file")
        .help("add `scene \"../examples/scenes/board.ron\"` to the mission's header"),
        NeedsScene::Sensor(sensor) => Diagnostic::error(
            "wmm::check::no_scene",
            format!("`{sensor}` is measured in a scene, and the mission has none"),
        )
        .label(at, "nothing to measure")
        .help("add `scene \"FILE\"` to the mission's header"),
    }
}

/// `wmm::check::not_positive`: `what` is `None` for the distance of a tangent motion.
pub fn not_positive(what: Option<&str>, at: Span) -> Diagnostic {
    match what {
        None => Diagnostic::error("wmm::check::not_positive", "the distance is zero")
            .label(at, "no motion")
            .help("give a distance (negative to go the other way), or write `hold`"),
        Some(what) => Diagnostic::error(
            "wmm::check::not_positive",
            format!("{what} must be positive"),
        )
        .label(at, "zero or negative")
        .help(format!("give {what} a value greater than zero")),
    }
}

/// What is out of its range (`wmm::check::out_of_range`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    /// `alpha_max` above 1 (a warning).
    AlphaMax,
    /// A `slow_down` threshold on α_s outside (0, 1].
    AlphaThreshold,
    /// A constraint's `filter_gain` outside (0, 1].
    FilterGain,
    /// An orientation angle of a point outside its range (roll and yaw within ±180°, pitch
    /// within ±90°).
    Angle { name: &'static str, limit_deg: f64 },
}

/// `wmm::check::out_of_range`
pub fn out_of_range(what: Range, at: Span) -> Diagnostic {
    match what {
        Range::AlphaMax => Diagnostic::warning(
            "wmm::check::out_of_range",
            "`alpha_max` above 1 amplifies the redundancy term",
        )
        .label(at, "greater than 1")
        .help("α_s scales the redundancy term; 1 applies it in full"),
        Range::AlphaThreshold => Diagnostic::error(
            "wmm::check::out_of_range",
            "the `slow_down` threshold must be in (0, 1]",
        )
        .label(at, "out of range")
        .help("α_s lies in [0, α_s,max]; a threshold such as 0.2 is usual"),
        Range::FilterGain => Diagnostic::error(
            "wmm::check::out_of_range",
            "a `filter_gain` must be in (0, 1]",
        )
        .label(at, "out of range")
        .help(
            "K_f scales the operator's speed while the constraint is active: 0.5 halves it, 1 \
             keeps it",
        ),
        Range::Angle { name, limit_deg } => Diagnostic::error(
            "wmm::check::out_of_range",
            format!("the {name} of a point must be within ±{limit_deg}°"),
        )
        .label(at, format!("beyond ±{limit_deg} deg"))
        .help(if name == "pitch" {
            "write the orientation as roll, pitch, yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) with pitch in [-90, 90] deg: a pitch p beyond 90 deg is the rotation of pitch 180 deg - p with roll and yaw each turned by 180 deg".to_string()
        } else {
            format!("write the orientation as roll, pitch, yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) with the {name} in [-180, 180] deg: adding or removing 360 deg gives the same rotation")
        }),
    }
}

/// What has the wrong number of coordinates (`wmm::check::wrong_arity`).
#[derive(Debug, Clone, Copy)]
pub enum Arity<'a> {
    /// A written normal and its number of components.
    Normal { given: usize },
    /// A point in an operational space.
    Point {
        space: &'a str,
        dim: usize,
        given: usize,
        /// A point of that space, as written.
        example: &'a str,
    },
}

/// `wmm::check::wrong_arity`
pub fn wrong_arity(what: Arity<'_>, at: Span) -> Diagnostic {
    match what {
        Arity::Normal { given } => Diagnostic::error(
            "wmm::check::wrong_arity",
            format!("a normal has 2 or 3 components, not {given}"),
        )
        .label(at, "here")
        .help("write `normal(1, 0)` or `normal(1, 0, 0)`"),
        Arity::Point {
            space,
            dim,
            given,
            example,
        } => Diagnostic::error(
            "wmm::check::wrong_arity",
            format!(
                "a point has {dim} coordinates in the `{space}` operational space, not {given}"
            ),
        )
        .label(at, format!("{given} coordinates"))
        .help(format!(
            "write {example}, or change `operational` in the mission's header"
        )),
    }
}

/// Where an indicator is compared that is not the one asked (`wmm::check::wrong_indicator`).
#[derive(Debug, Clone, Copy)]
pub enum Indicator<'a> {
    /// A constraint's threshold on another potential's indicator.
    Threshold {
        kind: &'a str,
        indicator: &'a str,
        sensor: &'a str,
    },
    /// `slow_down` on something else than α_s.
    SlowDown { sensor: &'a str },
}

/// `wmm::check::wrong_indicator`
pub fn wrong_indicator(what: Indicator<'_>, at: Span) -> Diagnostic {
    match what {
        Indicator::Threshold {
            kind,
            indicator,
            sensor,
        } => Diagnostic::error(
            "wmm::check::wrong_indicator",
            format!("`{kind}` is measured by `{indicator}`, not `{sensor}`"),
        )
        .label(at, "not this potential's indicator")
        .help(format!("compare `{indicator}`")),
        Indicator::SlowDown { sensor } => Diagnostic::error(
            "wmm::check::wrong_indicator",
            format!("`slow_down` is decided by `alpha` or `redundancy`, not `{sensor}`"),
        )
        .label(at, "neither the redundancy scale nor the redundancy ratio")
        .help("write `slow_down when alpha < 0.2` (α_s) or `slow_down when redundancy < 0.2` (‖c_red‖/‖c₀‖)"),
    }
}

/// The help of a name that is not one of `candidates`: "did you mean" the nearest when one is
/// near enough to be a typo, else `otherwise`.
fn near_or<'c>(
    name: &str,
    candidates: impl IntoIterator<Item = &'c str>,
    otherwise: impl FnOnce() -> String,
) -> String {
    match crate::suggest::closest(name, candidates.into_iter()) {
        Some(near) => format!("did you mean `{near}`?"),
        None => otherwise(),
    }
}

/// [`near_or`] as the help of `d`, and the near name as its fix in place of the name at `at`.
fn near_or_fix<'c>(
    d: Diagnostic,
    at: Span,
    name: &str,
    candidates: impl IntoIterator<Item = &'c str>,
    otherwise: impl FnOnce() -> String,
) -> Diagnostic {
    match crate::suggest::closest(name, candidates.into_iter()) {
        Some(near) => d.help(format!("did you mean `{near}`?")).fix(
            format!("replace with `{near}`"),
            at,
            EditText::New(near.to_string()),
        ),
        None => d.help(otherwise()),
    }
}

/// The most names a help lists; the rest are counted.
const MAX_LISTED: usize = 12;

/// Names as `` `a`, `b` ``, at most [`MAX_LISTED`] of them and then "and N more".
fn quoted<'c>(names: impl IntoIterator<Item = &'c str>) -> String {
    let mut out = String::new();
    let mut more = 0usize;
    for (k, n) in names.into_iter().enumerate() {
        if k >= MAX_LISTED {
            more += 1;
        } else {
            if k > 0 {
                out.push_str(", ");
            }
            out.push('`');
            out.push_str(n);
            out.push('`');
        }
    }
    if more > 0 {
        out.push_str(&format!(" and {more} more"));
    }
    out
}

/// `wmm::check::unknown_surface`
///
/// `surfaces` is `None` when the file's allowance of searches ([`crate::suggest::Searches`]) is
/// spent: the help then names none. The same holds for the other `unknown_*` below that take an
/// `Option` of names.
pub fn unknown_surface(surface: &str, surfaces: Option<&[String]>, at: Span) -> Diagnostic {
    let d = Diagnostic::error(
        "wmm::check::unknown_surface",
        format!("the scene has no surface `{surface}`"),
    )
    .label(at, "not in the scene");
    let Some(surfaces) = surfaces else {
        return d.help("name one of the scene's surfaces");
    };
    let names = || surfaces.iter().map(String::as_str);
    near_or_fix(d, at, surface, names(), || {
        if surfaces.is_empty() {
            "the scene defines no surface".into()
        } else {
            format!("the scene's surfaces: {}", quoted(names()))
        }
    })
}

/// `wmm::check::unknown_joint`
pub fn unknown_joint(robot: &str, joint: &str, joints: Option<&[String]>, at: Span) -> Diagnostic {
    let d = Diagnostic::error(
        "wmm::check::unknown_joint",
        format!("the robot `{robot}` has no joint `{joint}`"),
    )
    .label(at, "no such joint");
    let Some(joints) = joints else {
        return d.help("name one of the robot's joints (`wmm robot FILE` lists them)");
    };
    let names = || joints.iter().map(String::as_str);
    near_or_fix(d, at, joint, names(), || {
        format!("its joints: {}", quoted(names()))
    })
}

/// `wmm::check::unknown_signal`
pub fn unknown_signal(
    robot: &str,
    signal: &str,
    signals: Option<&[String]>,
    at: Span,
) -> Diagnostic {
    let d = Diagnostic::error(
        "wmm::check::unknown_signal",
        format!("the robot `{robot}` provides no signal `{signal}`"),
    )
    .label(at, "not provided");
    let Some(signals) = signals else {
        return d.help("name one of the signals listed under `sensors: Sensors(signals: [...])`");
    };
    let names = || signals.iter().map(String::as_str);
    near_or_fix(d, at, signal, names(), || {
        if signals.is_empty() {
            "the robot file lists no signals: add them under `sensors: Sensors(signals: [...])`"
                .into()
        } else {
            format!("its signals: {}", quoted(names()))
        }
    })
}

/// `wmm::check::unknown_potential`
pub fn unknown_potential(kind: &str, potentials: &[&str], at: Span) -> Diagnostic {
    let d = Diagnostic::error(
        "wmm::check::unknown_potential",
        format!("unknown potential `{kind}`"),
    )
    .label(at, "not a potential wmm knows");
    near_or_fix(d, at, kind, potentials.iter().copied(), || {
        format!("the potentials are {}", quoted(potentials.iter().copied()))
    })
}

/// `wmm::check::unknown_sensor`
pub fn unknown_sensor(sensor: &str, sensors: &[&str], at: Span) -> Diagnostic {
    let d = Diagnostic::error(
        "wmm::check::unknown_sensor",
        format!("unknown sensor `{sensor}`"),
    )
    .label(at, "no such sensor");
    near_or_fix(d, at, sensor, sensors.iter().copied(), || {
        format!(
            "guards read: {}, `done`, `contact` and `signal NAME`",
            quoted(sensors.iter().copied())
        )
    })
}

/// `wmm::check::unknown_choice`: `what` is the header item (`control`, `weight`, ...).
pub fn unknown_choice(what: &str, name: &str, allowed: &[&str], at: Span) -> Diagnostic {
    let d = Diagnostic::error(
        "wmm::check::unknown_choice",
        format!("unknown {what} `{name}`"),
    )
    .label(at, format!("not a {what}"));
    near_or_fix(d, at, name, allowed.iter().copied(), || {
        format!("write one of {}", quoted(allowed.iter().copied()))
    })
}

/// `wmm::check::unknown_task`
pub fn unknown_task(target: &str, states: Option<&[&str]>, at: Span) -> Diagnostic {
    let d = Diagnostic::error(
        "wmm::check::unknown_task",
        format!("transition to an unknown state `{target}`"),
    )
    .label(at, "no task or final state has this name");
    let Some(states) = states else {
        return d.help(format!(
            "define `task {target} {{ ... }}` or `final {target}`, or name an existing state"
        ));
    };
    near_or_fix(d, at, target, states.iter().copied(), || {
        format!(
            "define `task {target} {{ ... }}` or `final {target}`, or name one of: {}",
            quoted(states.iter().copied())
        )
    })
}

/// `wmm::check::unknown_constraint`
pub fn unknown_constraint(name: &str, constraints: Option<&[&str]>, at: Span) -> Diagnostic {
    let declare = || format!("declare it in the header: `constraint {name} = manipulability`");
    let d = Diagnostic::error(
        "wmm::check::unknown_constraint",
        format!("unknown constraint `{name}`"),
    )
    .label(at, "no constraint has this name");
    match constraints {
        Some(names) => near_or_fix(d, at, name, names.iter().copied(), declare),
        None => d.help(declare()),
    }
}

/// `wmm::check::no_margin`: a guard or a potential (`sensor`, as written) needs the slip or
/// tip-over margin of a robot whose file gives no friction coefficient (`friction`), or no
/// support polygon.
pub fn no_margin(robot: &str, sensor: &str, friction: bool, at: Span) -> Diagnostic {
    let (what, help) = if friction {
        (
            "no wheel's friction coefficient",
            "give the wheels' `mu` (friction with the ground) in the robot file: see \
             docs/robot-format.md, \"Grip and stability\"",
        )
    } else {
        (
            "no support polygon (its contact points are on a line)",
            "give the platform's other points of support (`support: [(x, y), ...]`, its ball \
             castors) in the robot file: see docs/robot-format.md, \"Grip and stability\"",
        )
    };
    Diagnostic::error(
        "wmm::check::no_margin",
        format!("`{sensor}`: the robot `{robot}` has {what}"),
    )
    .label(at, "cannot be measured on this robot")
    .help(help)
}

/// `wmm::check::unstable_at_home`: the robot's centre of mass at rest at home is `margin` (m,
/// negative) inside its support polygon, i.e. outside it: it tips over standing still.
pub fn unstable_at_home(robot: &str, margin: f64, at: Span) -> Diagnostic {
    let how = if margin.is_finite() {
        format!(
            "its centre of mass is {:.1} cm outside its support polygon",
            -margin * 100.0
        )
    } else {
        "the ground does not press it up".to_string()
    };
    Diagnostic::error(
        "wmm::check::unstable_at_home",
        format!("the robot `{robot}` does not stand at home: {how}"),
    )
    .label(
        at,
        "tips over standing still (the simulator stops it with a tip-over fault)",
    )
    .help(
        "give the platform its other points of support (`support: [(x, y), ...]`, its ball \
         castors), or a home, platform centre of mass or payload that keeps the centre of mass \
         over the wheels: `wmm robot FILE` prints the margin at rest (docs/robot-format.md, \
         \"Grip and stability\")",
    )
}

/// `wmm::check::unknown_unit`: `what` must be of dimension `dim`, like `example`. The "did you
/// mean" is the nearest unit of that dimension (a near unit of another would be an error too).
pub fn unknown_unit(
    unit: &str,
    what: impl std::fmt::Display,
    dim: crate::units::Dim,
    example: impl std::fmt::Display,
    at: Span,
) -> Diagnostic {
    let d = Diagnostic::error("wmm::check::unknown_unit", format!("unknown unit `{unit}`"))
        .label(at, "not a unit wmm knows");
    let of_dim = crate::units::UNITS
        .iter()
        .filter(|u| u.dim == dim)
        .map(|u| u.name);
    near_or_fix(d, at, unit, of_dim, || {
        format!("{what} is {dim}, e.g. `{example}`")
    })
}

/// `wmm::check::unknown_override`
pub fn unknown_override(name: &str, params: &[String], at: Span) -> Diagnostic {
    let names = || params.iter().map(String::as_str);
    Diagnostic::error(
        "wmm::check::unknown_override",
        format!("`--set {name}=...`: the mission has no parameter `{name}`"),
    )
    .label(at, "this mission")
    .help(near_or(name, names(), || {
        if params.is_empty() {
            "this mission declares no `param`".into()
        } else {
            format!("its parameters are: {}", quoted(names()))
        }
    }))
}

/// `wmm::check::unknown_param`
pub fn unknown_param(name: &str, params: Option<&[String]>, at: Span) -> Diagnostic {
    let declare = || format!("write a value with its unit, or declare `param {name} = VALUE`");
    let d = Diagnostic::error(
        "wmm::check::unknown_param",
        format!("unknown parameter `{name}`"),
    )
    .label(at, "not a parameter of this mission");
    match params {
        Some(names) => near_or_fix(d, at, name, names.iter().map(String::as_str), declare),
        None => d.help(declare()),
    }
}

/// `wmm::check::payload_point`: a payload's centre of mass is a point of the tool frame.
pub fn payload_point(n: usize, at: Span) -> Diagnostic {
    Diagnostic::error(
        "wmm::check::payload_point",
        format!("the payload's centre of mass has {n} coordinates, not 3"),
    )
    .label(at, "a point of the tool frame: x, y, z")
    .help("write `carry 5 kg at (0 m, 0 m, 5 cm)`, or `carry 5 kg` for a payload at the tool point")
}

/// `wmm::check::payload_beyond_effort`: holding the payload still at the robot's home
/// configuration takes more torque than a joint's effort limit.
pub fn payload_beyond_effort(
    robot: &str,
    mass_kg: f64,
    joint: &str,
    needed: f64,
    effort: f64,
    at: Span,
) -> Diagnostic {
    Diagnostic::error(
        "wmm::check::payload_beyond_effort",
        format!(
            "the robot `{robot}` cannot hold {mass_kg} kg: at its home configuration the joint \
             `{joint}` needs {needed:.1} N·m against gravity, beyond its effort limit of \
             {effort:.1} N·m"
        ),
    )
    .label(at, "too heavy for the arm")
    .help(format!(
        "carry less, nearer the tool point, or give `{joint}` a larger `effort` in the robot file \
         if its actuator has it"
    ))
}
