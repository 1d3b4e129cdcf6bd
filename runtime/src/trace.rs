//! What a run records: events (with their causes) and per-tick samples, the [`TraceSink`] they
//! go to, the MCAP writer, and the text timeline that snapshot tests compare.

pub mod foxglove;
pub mod mcap;

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

pub use wmm_lang::ir::Outcome;

/// Something that happened, at mission time `t` (s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Event {
    pub t: f64,
    #[serde(flatten)]
    pub kind: EventKind,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum EventKind {
    /// The executor entered a state (a task or a final state).
    Entered {
        state: String,
        from: Option<String>,
        reason: Reason,
    },
    /// The pseudo-inverse started (λ > 0) or stopped damping near a singularity.
    Damping {
        active: bool,
        lambda: f64,
        task: String,
    },
    /// The run ended: in a final state, or at the time limit.
    Ended { outcome: RunOutcome, state: String },
    /// The arbitration switched the active constraint (`None`: no constraint), with the new
    /// constraint's indicator and the blend time over which the potentials are blended.
    Constraint {
        from: Option<String>,
        to: Option<String>,
        #[serde(deserialize_with = "nullable_f64")]
        indicator: f64,
        blend_s: f64,
        task: String,
    },
    /// The operational command started (or stopped) being scaled to fit the actuator limits.
    Saturation {
        active: bool,
        scale: f64,
        task: String,
    },
    /// The trajectory started (or stopped) being slowed in time because α_s is below the
    /// `slow_down` threshold.
    SlowDown {
        active: bool,
        alpha: f64,
        task: String,
    },
    /// An obstacle became known to the controller, at this distance from the footprint (m).
    Obstacle { name: String, distance: f64 },
    /// The robot's backend failed (a lost link, a stale, non-finite or out-of-range
    /// observation, a late cycle): the robot was stopped.
    Fault {
        reason: String,
        task: String,
        /// Whether the robot confirmed the stop (a lost link cannot; the robot's watchdog
        /// stops it then).
        stopped: bool,
    },
}

/// Why a state was entered, with the values that made it so.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "cause", rename_all = "snake_case")]
pub enum Reason {
    Start,
    /// A transition's guard held: as written, with the values it read.
    Guard {
        guard: String,
        values: Vec<(String, f64)>,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunOutcome {
    Success,
    Failure,
    /// No final state was reached within the run's time limit.
    TimedOut,
    /// The run was interrupted (Ctrl-C): the robot was stopped, the trace finished.
    Interrupted,
    /// The robot's link or its readings failed (see the `fault` event): the robot was
    /// stopped, the trace finished.
    Fault,
}

impl From<Outcome> for RunOutcome {
    fn from(o: Outcome) -> Self {
        match o {
            Outcome::Success => RunOutcome::Success,
            Outcome::Failure => RunOutcome::Failure,
        }
    }
}

/// The state of one control tick. The run loop reuses one value: no allocation per tick.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Mission time, s.
    pub t: f64,
    /// The current state's name.
    pub state: String,
    /// Full configuration [q_m, x, y, ϑ, φ].
    pub q: Vec<f64>,
    /// Control inputs [u_m, η] commanded this tick.
    pub u: Vec<f64>,
    /// Operational position (planar end-effector), m.
    pub xi: [f64; 2],
    /// Operational set-point, m.
    pub xi_ref: [f64; 2],
    /// Set-point velocity, m/s.
    pub xi_dot_ref: [f64; 2],
    /// Damping of the pseudo-inverse (0: exact).
    pub lambda: f64,
    /// The active constraint ("" for none).
    pub constraint: String,
    /// β of the constraint blend in progress (1: none).
    pub blend: f64,
    /// The scale α_s of the redundancy term.
    pub alpha: f64,
    /// The factor the operational command was scaled by to fit the actuator limits (1: none).
    pub scale: f64,
    /// The rate of the trajectory's time (1: as planned; < 1: slowed down).
    pub time_scale: f64,
    /// The force the environment applies to the end-effector, world frame, N (0 without a
    /// sensor).
    pub force: [f64; 3],
    /// Under `control torque`: the actuator torques commanded (N·m), `u` being the measured
    /// input velocities; empty otherwise.
    pub torque: Vec<f64>,
    /// Each constraint's indicator this tick, in the mission's order (SI units; ∞ or NaN,
    /// written as JSON `null`, where there is nothing to measure).
    #[serde(deserialize_with = "nullable_vec")]
    pub indicators: Vec<f64>,
    /// A remote robot's link: from the command to its observation, s (NaN, written `null`,
    /// on a local backend).
    #[serde(default = "nan", deserialize_with = "nullable_f64")]
    pub latency_s: f64,
    /// A remote robot's cycle: between two observations' arrivals, s (NaN on a local backend).
    #[serde(default = "nan", deserialize_with = "nullable_f64")]
    pub cycle_s: f64,
}

fn nan() -> f64 {
    f64::NAN
}

/// JSON has no ∞ or NaN: serde_json writes them as `null`; read `null` back as NaN.
fn nullable_f64<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

fn nullable_vec<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    Ok(Vec::<Option<f64>>::deserialize(d)?
        .into_iter()
        .map(|x| x.unwrap_or(f64::NAN))
        .collect())
}

/// Where a run's trace goes. Implementations write a file, keep a summary, or both.
pub trait TraceSink {
    fn event(&mut self, event: &Event) -> Result<(), TraceError>;
    fn sample(&mut self, sample: &Sample) -> Result<(), TraceError>;
}

/// A sink that records nothing.
#[derive(Debug, Default)]
pub struct NoTrace;

impl TraceSink for NoTrace {
    fn event(&mut self, _: &Event) -> Result<(), TraceError> {
        Ok(())
    }
    fn sample(&mut self, _: &Sample) -> Result<(), TraceError> {
        Ok(())
    }
}

/// Writing a trace failed.
#[derive(Debug)]
pub struct TraceError(pub String);

impl std::fmt::Display for TraceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "cannot write the trace: {}", self.0)
    }
}

impl std::error::Error for TraceError {}

/// The text timeline of a run: one line per event, then a result block. Deterministic and
/// rounded (times to the millisecond, lengths to a tenth of a millimetre) so that snapshots
/// compare what matters.
pub fn timeline(summary: &crate::RunSummary) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "mission \"{}\" · robot {} · period {} ms · backend {}",
        summary.mission,
        summary.robot,
        (summary.period_s * 1e6).round() / 1e3,
        summary.backend
    );
    if summary.weight == wmm_lang::ir::Weight::Inertia {
        out.pop();
        out.push_str(" · weight inertia\n");
    }
    for e in &summary.events {
        out.push_str(&event_line(e));
        out.push('\n');
    }
    let _ = writeln!(
        out,
        "result: {} in `{}` at {:.3} s after {} ticks",
        outcome_word(summary.outcome),
        summary.final_state,
        summary.t_end,
        summary.ticks
    );
    let [x, y] = summary.final_xi;
    let _ = write!(out, "  end-effector ({x:.4} m, {y:.4} m)");
    if let Some([tx, ty]) = summary.last_target {
        let err = ((x - tx).powi(2) + (y - ty).powi(2)).sqrt();
        let _ = write!(
            out,
            ", {} mm from the last target ({tx:.4} m, {ty:.4} m)",
            fmt_num(err * 1e3, 1)
        );
    }
    out.push('\n');
    out
}

/// One event as a timeline line (without its newline): the time, then what happened and why.
pub fn event_line(e: &Event) -> String {
    let mut out = String::new();
    let _ = write!(out, "{:>9.3} s  ", e.t);
    match &e.kind {
        EventKind::Entered { state, reason, .. } => {
            let _ = write!(out, "enter {state:<12}");
            match reason {
                Reason::Start => out.push_str(" (start)"),
                Reason::Guard { guard, values } => {
                    let _ = write!(out, " (on {guard}");
                    for (name, v) in values {
                        let _ = write!(out, "; {}", fmt_value(name, *v));
                    }
                    out.push(')');
                }
            }
        }
        EventKind::Damping {
            active,
            lambda,
            task,
        } => {
            let _ = write!(
                out,
                "{} damping in {task} (lambda {})",
                if *active { "start" } else { "stop" },
                fmt_num(*lambda, 4)
            );
        }
        EventKind::Ended { outcome, state } => {
            let _ = write!(out, "end   {state:<12} ({})", outcome_word(*outcome));
        }
        EventKind::Constraint {
            from,
            to,
            indicator,
            blend_s,
            task,
        } => {
            let name = |c: &Option<String>| c.clone().unwrap_or_else(|| "none".into());
            let _ = write!(
                out,
                "constraint {} -> {} in {task} (indicator {}, blend {} s)",
                name(from),
                name(to),
                fmt_num(*indicator, 4),
                fmt_num(*blend_s, 3)
            );
        }
        EventKind::Saturation {
            active,
            scale,
            task,
        } => {
            let _ = write!(
                out,
                "{} saturation in {task} (scale {})",
                if *active { "start" } else { "stop" },
                fmt_num(*scale, 3)
            );
        }
        EventKind::SlowDown {
            active,
            alpha,
            task,
        } => {
            let _ = write!(
                out,
                "{} slow-down in {task} (alpha {})",
                if *active { "start" } else { "stop" },
                fmt_num(*alpha, 3)
            );
        }
        EventKind::Obstacle { name, distance } => {
            let _ = write!(
                out,
                "obstacle {name} detected at {} m",
                fmt_num(*distance, 3)
            );
        }
        EventKind::Fault {
            reason,
            task,
            stopped,
        } => {
            let _ = write!(
                out,
                "fault in {task}: {reason}; {}",
                if *stopped {
                    "robot stopped"
                } else {
                    "stop not confirmed (the robot's watchdog stops it)"
                }
            );
        }
    }
    out
}

fn outcome_word(o: RunOutcome) -> &'static str {
    match o {
        RunOutcome::Success => "success",
        RunOutcome::Failure => "failure",
        RunOutcome::TimedOut => "timed out",
        RunOutcome::Interrupted => "interrupted",
        RunOutcome::Fault => "fault",
    }
}

/// A guard value with its unit, by the value's name.
fn fmt_value(name: &str, v: f64) -> String {
    match name {
        "error_m" => format!("error {} mm", fmt_num(v * 1e3, 1)),
        "elapsed_s" => format!("elapsed {} s", fmt_num(v, 3)),
        "held_s" => format!("held {} s", fmt_num(v, 3)),
        "manipulability" => format!("manipulability {}", fmt_num(v, 4)),
        "margin_rad" => format!("margin {} deg", fmt_num(v.to_degrees(), 2)),
        "distance_m" => format!("distance {} mm", fmt_num(v * 1e3, 1)),
        "surface_distance_m" => format!("surface distance {} mm", fmt_num(v * 1e3, 1)),
        "alpha" => format!("alpha {}", fmt_num(v, 3)),
        "force_n" => format!("force {} N", fmt_num(v, 2)),
        _ => fmt_num(v, 4),
    }
}

/// `v` with `digits` decimals, never "-0".
fn fmt_num(v: f64, digits: usize) -> String {
    let s = format!("{v:.digits$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}
