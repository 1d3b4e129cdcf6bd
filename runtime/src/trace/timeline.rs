//! What a finished run reports ([`RunSummary`]) and its text timeline: one line per event,
//! then a result block, as `wmm run` prints it and the snapshots compare it.

use std::fmt::Write as _;

use wmm_lang::ir;

use super::{Event, EventKind, Reason, RunOutcome};

/// What a finished run reports: enough for the timeline and for tests.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    pub mission: String,
    pub weight: ir::Weight,
    pub robot: String,
    pub backend: String,
    pub period_s: f64,
    pub events: Vec<Event>,
    pub outcome: RunOutcome,
    pub final_state: String,
    /// Mission time at the end, s.
    pub t_end: f64,
    pub ticks: u64,
    /// The operational space the mission controlled.
    pub operational: ir::Operational,
    /// The tool's operational coordinates at the end (as [`super::Sample::xi`]).
    pub final_xi: Vec<f64>,
    /// Target of the last motion the mission ran, in the same coordinates.
    pub last_target: Option<Vec<f64>>,
    /// Configuration at the end.
    pub final_q: Vec<f64>,
    /// On the simulator, the tool's true coordinates at the end (`final_xi` is the estimate
    /// from the encoders and the odometry).
    pub true_xi: Option<Vec<f64>>,
}

/// The text timeline of a run: one line per event, then a result block. Deterministic and
/// rounded (times to the millisecond, lengths to a tenth of a millimetre) so that snapshots
/// compare what matters.
pub fn timeline(summary: &RunSummary) -> String {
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
    for e in episodes(&summary.events) {
        out.push_str(&event_line(&e));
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
    end_block(summary, &mut out);
    out
}

/// On/off events closer than this to the previous episode of the same kind in the same task
/// continue it, in the timeline (the trace keeps every change).
pub const EPISODE_GAP_S: f64 = 0.5;

/// The events as the timeline shows them: a saturation, safety bound, slow-down or damping
/// that stops and starts again within [`EPISODE_GAP_S`] in the same task is one episode (its
/// stop the last, with the least scale of all of it and, for a safety bound, what bounded it
/// then).
pub fn episodes(events: &[Event]) -> Vec<Event> {
    // (kind, task) -> (index of its last stop in `out`, its time).
    let mut last_stop: Vec<(u8, String, usize, f64)> = Vec::new();
    let mut out: Vec<Option<Event>> = Vec::with_capacity(events.len());
    // (kind, task) -> the stop of the episode so far, while it goes on.
    let mut carry: Vec<(u8, String, EventKind)> = Vec::new();
    for e in events {
        let (kind, active, task) = match &e.kind {
            EventKind::Saturation { active, task, .. } => (0u8, *active, task),
            EventKind::SlowDown { active, task, .. } => (1, *active, task),
            EventKind::Damping { active, task, .. } => (2, *active, task),
            EventKind::Safety { active, task, .. } => (3, *active, task),
            _ => {
                out.push(Some(e.clone()));
                continue;
            }
        };
        if active {
            if let Some(p) = last_stop.iter().position(|x| x.0 == kind && x.1 == *task)
                && e.t - last_stop[p].3 <= EPISODE_GAP_S
            {
                // The episode goes on: its stop was not the end.
                let (_, _, idx, _) = last_stop.remove(p);
                if let Some(stop) = out[idx].take() {
                    carry.retain(|c| !(c.0 == kind && c.1 == *task));
                    carry.push((kind, task.clone(), stop.kind));
                }
                continue;
            }
            out.push(Some(e.clone()));
        } else {
            let mut e = e.clone();
            if let Some(c) = carry.iter().position(|c| c.0 == kind && c.1 == *task) {
                least_of(&carry.remove(c).2, &mut e.kind);
            }
            last_stop.retain(|x| !(x.0 == kind && x.1 == *task));
            last_stop.push((kind, task.clone(), out.len(), e.t));
            out.push(Some(e));
        }
    }
    out.into_iter().flatten().collect()
}

/// Merges an earlier stop of the same episode into `stop`: the least scale (and what bounded
/// it, for a safety bound).
fn least_of(earlier: &EventKind, stop: &mut EventKind) {
    match (earlier, stop) {
        (EventKind::Saturation { scale: a, .. }, EventKind::Saturation { scale, .. }) => {
            *scale = scale.min(*a);
        }
        (
            EventKind::Safety {
                scale: a,
                bound: what,
                ..
            },
            EventKind::Safety { scale, bound, .. },
        ) if *a < *scale => {
            *scale = *a;
            bound.clone_from(what);
        }
        _ => {}
    }
}

/// The result block's last line: where the tool ended, and how far from the last target (on a
/// simulator, also in truth).
fn end_block(summary: &RunSummary, out: &mut String) {
    let (xi, op) = (&summary.final_xi, summary.operational);
    // The distance over the first `n` coordinates (the position), mm, as text.
    let mm = |a: &[f64], b: &[f64], n: usize| {
        let d = (0..n).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt();
        fmt_num(d * 1e3, 1)
    };
    if let (ir::Operational::Planar, [x, y]) = (op, xi.as_slice()) {
        let _ = write!(out, "  end-effector ({x:.4} m, {y:.4} m)");
        if let Some(target @ [tx, ty]) = summary.last_target.as_deref() {
            let _ = write!(
                out,
                ", {} mm from the last target ({tx:.4} m, {ty:.4} m)",
                mm(xi, target, 2)
            );
            if let Some(truth @ [_, _]) = summary.true_xi.as_deref() {
                let _ = write!(out, "; truly {} mm", mm(truth, target, 2));
            }
        }
        out.push('\n');
        return;
    }
    let _ = write!(out, "  end-effector {}", coordinates_text(xi));
    if let Some(target) = summary.last_target.as_deref()
        && target.len() == xi.len()
        && xi.len() >= 3
    {
        let _ = write!(
            out,
            ", {} mm from the last target {}",
            mm(xi, target, 3),
            coordinates_text(target)
        );
        if let Some(truth) = summary.true_xi.as_deref().filter(|r| r.len() >= 3) {
            let _ = write!(out, " (truly {} mm)", mm(truth, target, 3));
        }
        if op.has_orientation() {
            use crate::model::{coordinates::frame_of, orientation::angle_between};
            let at = |c: &[f64]| frame_of(op, c, &nalgebra::Isometry3::identity()).rotation;
            let turn = angle_between(&at(target), &at(xi));
            let _ = write!(
                out,
                " and {} deg from its orientation",
                fmt_num(turn.to_degrees(), 2)
            );
        }
    }
    out.push('\n');
}

/// Operational coordinates as text: lengths in m, angles in degrees.
pub fn coordinates_text(c: &[f64]) -> String {
    let parts: Vec<String> = c
        .iter()
        .enumerate()
        .map(|(k, v)| {
            if k < 3 {
                format!("{v:.4} m")
            } else {
                format!("{} deg", fmt_num(v.to_degrees(), 2))
            }
        })
        .collect();
    format!("({})", parts.join(", "))
}

/// The start or stop of an episode that scales the command: `start saturation in reach (scale
/// 0.9)`, `stop safety in reach: WHAT (least scale 0.3)`.
fn scaled_episode(out: &mut String, kind: &str, active: bool, task: &str, what: &str, scale: f64) {
    let _ = write!(
        out,
        "{} {kind} in {task}{}{what} ({}scale {})",
        if active { "start" } else { "stop" },
        if what.is_empty() { "" } else { ": " },
        if active { "" } else { "least " },
        fmt_num(scale, 3)
    );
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
            measure,
            always,
        } => {
            if *always {
                let (name, on) = match (to, from) {
                    (Some(c), _) => (c.as_str(), "on"),
                    (None, Some(c)) => (c.as_str(), "off"),
                    (None, None) => ("none", "off"),
                };
                let _ = write!(
                    out,
                    "always {name} {on} in {task} ({}, blend {} s)",
                    fmt_value(measure, *indicator),
                    fmt_num(*blend_s, 3)
                );
                return out;
            }
            let name = |c: &Option<String>| c.clone().unwrap_or_else(|| "none".into());
            // The new constraint's indicator, named and in its unit; nothing for none.
            let reading = match (to, measure.as_str()) {
                (None, _) => "no constraint active".to_string(),
                (Some(c), "") => format!("{c}: indicator {}", fmt_num(*indicator, 4)),
                (Some(c), m) => format!("{c}: {}", fmt_value(m, *indicator)),
            };
            let _ = write!(
                out,
                "constraint {} -> {} in {task} ({reading}, blend {} s)",
                name(from),
                name(to),
                fmt_num(*blend_s, 3)
            );
        }
        EventKind::Saturation {
            active,
            scale,
            task,
        } => scaled_episode(&mut out, "saturation", *active, task, "", *scale),
        EventKind::Safety {
            active,
            bound,
            scale,
            task,
        } => scaled_episode(&mut out, "safety", *active, task, bound, *scale),
        EventKind::SlowDown {
            active,
            alpha,
            task,
            redundancy,
        } => {
            let (what, v) = match redundancy {
                Some(r) => ("redundancy", *r),
                None => ("alpha", *alpha),
            };
            let _ = write!(
                out,
                "{} slow-down in {task} ({what} {})",
                if *active { "start" } else { "stop" },
                fmt_num(v, 3)
            );
        }
        EventKind::Steering {
            active,
            wheel,
            value,
            task,
        } => {
            let what = if wheel.is_empty() {
                format!(
                    "the steering axles nearly in line, sine {}",
                    fmt_num(*value, 3)
                )
            } else {
                format!(
                    "the centre of rotation {} m from `{wheel}`'s steering axis",
                    fmt_num(*value, 3)
                )
            };
            let _ = write!(
                out,
                "{} steering singularity in {task} ({what})",
                if *active { "start" } else { "stop" }
            );
        }
        EventKind::Obstacle { name, distance } => {
            let _ = write!(
                out,
                "obstacle {name} detected at {} m",
                fmt_num(*distance, 3)
            );
        }
        EventKind::Collision {
            a,
            b,
            at,
            depth,
            task,
        } => {
            let _ = write!(
                out,
                "collision in {task}: {a} with {b} at ({} m, {} m, {} m), {} mm deep",
                fmt_num(at[0], 3),
                fmt_num(at[1], 3),
                fmt_num(at[2], 3),
                fmt_num(depth * 1e3, 1)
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
        "orientation_error_rad" => format!("orientation error {} deg", fmt_num(v.to_degrees(), 2)),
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

#[cfg(test)]
mod tests {
    use super::*;

    fn saturation(t: f64, active: bool, scale: f64) -> Event {
        Event {
            t,
            kind: EventKind::Saturation {
                active,
                scale,
                task: "reach".into(),
            },
        }
    }

    #[test]
    fn an_on_off_condition_that_flickers_is_one_episode_with_its_extreme() {
        // On at 1.0, off at 1.2, on again at 1.3 (0.1 s later), off at 2.0: one episode, its
        // stop the least scale of both; then one at 3.0 (1 s later): an episode of its own.
        let events = [
            saturation(1.0, true, 0.97),
            saturation(1.2, false, 0.90),
            saturation(1.3, true, 0.99),
            saturation(2.0, false, 0.95),
            saturation(3.0, true, 0.98),
            saturation(3.1, false, 0.96),
        ];
        let shown = episodes(&events);
        let lines: Vec<String> = shown.iter().map(event_line).collect();
        assert_eq!(shown.len(), 4, "{lines:#?}");
        assert!(lines[0].contains("1.000 s  start saturation in reach (scale 0.970)"));
        assert!(lines[1].contains("2.000 s  stop saturation in reach (least scale 0.900)"));
        assert!(lines[2].contains("3.000 s  start"));
        assert!(lines[3].contains("(least scale 0.960)"));
        // Another task's episode is its own.
        let mut other = events[2].clone();
        if let EventKind::Saturation { task, .. } = &mut other.kind {
            *task = "press".into();
        }
        let mixed = [events[0].clone(), events[1].clone(), other];
        assert_eq!(episodes(&mixed).len(), 3);
    }

    #[test]
    fn a_constraint_switch_names_its_indicator_in_its_unit_and_none_plainly() {
        let switch = |to: Option<&str>, indicator: f64, measure: &str| Event {
            t: 1.0,
            kind: EventKind::Constraint {
                from: None,
                to: to.map(str::to_string),
                indicator,
                blend_s: 0.3,
                task: "approach".into(),
                measure: measure.into(),
                always: false,
            },
        };
        // An `always` constraint turning on, and off.
        let mut on = switch(Some("avoid"), 0.2987, "distance_m");
        if let EventKind::Constraint { always, .. } = &mut on.kind {
            *always = true;
        }
        let line = event_line(&on);
        assert!(
            line.contains("always avoid on in approach (distance 298.7 mm, blend 0.300 s)"),
            "{line}"
        );
        if let EventKind::Constraint { from, to, .. } = &mut on.kind {
            *from = to.take();
        }
        assert!(event_line(&on).contains("always avoid off in approach"));
        let line = event_line(&switch(Some("avoid"), 0.2993, "distance_m"));
        assert!(
            line.contains("(avoid: distance 299.3 mm, blend 0.300 s)"),
            "{line}"
        );
        let line = event_line(&switch(Some("limits"), 0.2, "margin_rad"));
        assert!(line.contains("limits: margin 11.46 deg"), "{line}");
        let line = event_line(&switch(Some("dexterity"), 0.0812, "manipulability"));
        assert!(line.contains("dexterity: manipulability 0.0812"), "{line}");
        let line = event_line(&switch(None, f64::NAN, ""));
        assert!(
            line.contains("no constraint active") && !line.contains("NaN"),
            "{line}"
        );
    }
}
