//! `wmm trace summary|events|export FILE`: read back a trace `wmm run` wrote (MCAP), whole or
//! cut short by an interruption.

use std::{collections::BTreeMap, fmt::Write as _, path::Path};

use wmm_runtime::trace::{EventKind, Sample, event_line, read::Trace};

use crate::exit::Exit;

/// Reads the trace at `path`: a problem is printed, and its exit code returned.
pub fn read(path: &Path) -> Result<Trace, Exit> {
    let bytes = crate::load::read_file(path, u64::MAX).map_err(|e| {
        eprintln!("error: cannot read `{}`: {e}", path.display());
        Exit::Io
    })?;
    let trace = wmm_runtime::trace::read::read(&bytes).map_err(|why| {
        eprintln!(
            "error: `{}` is not a wmm trace: {why}\n  help: give a file `wmm run --trace` wrote",
            path.display()
        );
        Exit::InvalidInput
    })?;
    if let Some(why) = &trace.truncated {
        eprintln!(
            "warning: `{}` ends early ({why}): an interrupted run? what it holds is shown",
            path.display()
        );
    }
    Ok(trace)
}

/// `wmm trace summary FILE`
pub fn summary(path: &Path, json: bool) -> Exit {
    let trace = match read(path) {
        Ok(t) => t,
        Err(e) => return e,
    };
    if json {
        return crate::exit::write_stdout(&format!("{:#}\n", summary_json(&trace)));
    }
    let mut out = String::new();
    let m = &trace.metadata;
    let known = |s: &str| {
        if s.is_empty() {
            "?".to_string()
        } else {
            s.to_string()
        }
    };
    let _ = writeln!(
        out,
        "mission \"{}\" · robot {} · backend {} · seed {} · wmm {}",
        known(&m.mission),
        known(&m.robot),
        known(&m.backend),
        m.seed.map_or("?".to_string(), |s| s.to_string()),
        known(&m.wmm_version)
    );
    if !m.parameters.is_empty() {
        let _ = writeln!(out, "parameters: {}", m.parameters);
    }
    for (topic, n) in &trace.counts {
        let _ = writeln!(out, "{topic}: {n} messages");
    }
    if let (Some(first), Some(last)) = (trace.samples.first(), trace.samples.last()) {
        let _ = writeln!(
            out,
            "{} ticks from {:.3} s to {:.3} s; end-effector at the end {}",
            trace.samples.len(),
            first.t,
            last.t,
            wmm_runtime::trace::timeline::coordinates_text(&last.xi)
        );
    }
    if let Some(run) = &trace.run {
        let _ = writeln!(out, "{}", wmm_runtime::trace::metadata::real_time_line(run));
    }
    let kinds = event_kinds(&trace);
    if !kinds.is_empty() {
        let list: Vec<String> = kinds.iter().map(|(k, n)| format!("{n} {k}")).collect();
        let _ = writeln!(out, "events: {}", list.join(", "));
    }
    match ended(&trace) {
        Some((t, outcome, state)) => {
            let _ = writeln!(out, "result: {outcome:?} in `{state}` at {t:.3} s");
        }
        None => {
            let _ = writeln!(out, "result: none recorded (the run did not end)");
        }
    }
    crate::exit::write_stdout(&out)
}

/// The trace's events counted by kind, by the summary's names for them.
fn event_kinds(trace: &Trace) -> BTreeMap<&'static str, usize> {
    let mut kinds: BTreeMap<&str, usize> = BTreeMap::new();
    for e in &trace.events {
        let k = match &e.kind {
            EventKind::Entered { .. } => "state changes",
            EventKind::Damping { .. } => "damping changes",
            EventKind::Ended { .. } => "ends",
            EventKind::Constraint { .. } => "constraint switches",
            EventKind::Saturation { .. } => "saturation changes",
            EventKind::Safety { .. } => "safety changes",
            EventKind::SlowDown { .. } => "slow-down changes",
            EventKind::Obstacle { .. } => "obstacles detected",
            EventKind::Steering { .. } => "steering singularities",
            EventKind::Fault { .. } => "faults",
            EventKind::Collision { .. } => "collisions",
        };
        *kinds.entry(k).or_default() += 1;
    }
    kinds
}

/// The run's end as the trace records it: its time, outcome and final state.
fn ended(trace: &Trace) -> Option<(f64, wmm_runtime::trace::RunOutcome, String)> {
    trace.events.iter().rev().find_map(|e| match &e.kind {
        EventKind::Ended { outcome, state } => Some((e.t, *outcome, state.clone())),
        _ => None,
    })
}

/// `wmm trace summary --json`: the summary's facts as one document.
fn summary_json(trace: &Trace) -> serde_json::Value {
    let (first, last) = (trace.samples.first(), trace.samples.last());
    serde_json::json!({
        "metadata": trace.metadata.to_map(),
        "messages": trace.counts,
        "ticks": trace.samples.len(),
        "t_first": first.map(|s| s.t),
        "t_last": last.map(|s| s.t),
        "final_xi": last.map(|s| s.xi.clone()),
        "run": trace.run.map(|r| serde_json::json!({
            "mission_s": r.mission_s,
            "wall_s": r.wall_s,
            "real_time_factor": r.real_time_factor(),
        })),
        "events": event_kinds(trace),
        "result": ended(trace).map(|(t, outcome, state)| serde_json::json!({
            "outcome": outcome,
            "state": state,
            "t": t,
        })),
    })
}

/// `wmm trace events FILE`: one line per event, as the timeline prints them.
pub fn events(path: &Path) -> Exit {
    let trace = match read(path) {
        Ok(t) => t,
        Err(e) => return e,
    };
    let mut out = String::new();
    for e in &trace.events {
        out.push_str(&event_line(e));
        out.push('\n');
    }
    crate::exit::write_stdout(&out)
}

/// `wmm trace export FILE [--csv] [--out OUT.csv]`: one row per tick of `/wmm/state`.
pub fn export_csv(path: &Path, out_path: Option<&Path>) -> Exit {
    let trace = match read(path) {
        Ok(t) => t,
        Err(e) => return e,
    };
    let csv = to_csv(&trace.samples);
    match out_path {
        None => crate::exit::write_stdout(&csv),
        Some(p) => match std::fs::write(p, csv) {
            Ok(()) => Exit::Success,
            Err(e) => {
                eprintln!("error: cannot write `{}`: {e}", p.display());
                Exit::Io
            }
        },
    }
}

/// The samples as CSV: a header, then one row per tick (vectors spread over numbered
/// columns).
fn to_csv(samples: &[Sample]) -> String {
    let mut out = String::new();
    let Some(first) = samples.first() else {
        out.push_str("t,state\n");
        return out;
    };
    let (nq, nu, nt, ni) = (
        first.q.len(),
        first.u.len(),
        first.torque.len(),
        first.indicators.len(),
    );
    let mut header = vec!["t".to_string(), "state".to_string()];
    header.extend((0..nq).map(|k| format!("q{k}")));
    header.extend((0..nu).map(|k| format!("u{k}")));
    // The operational coordinates' names, and their rates' (ω under `pose`).
    let (coords, rates): (&[&str], &[&str]) = match first.xi.len() {
        2 => (&["x", "y"], &["x", "y"]),
        3 => (&["x", "y", "z"], &["x", "y", "z"]),
        4 => (&["x", "y", "z", "yaw"], &["x", "y", "z", "yaw"]),
        _ => (
            &["x", "y", "z", "roll", "pitch", "yaw"],
            &["x", "y", "z", "wx", "wy", "wz"],
        ),
    };
    for (v, names) in [
        ("xi", coords),
        ("xi_ref", coords),
        ("xi_dot_ref", rates),
        ("error", rates),
    ] {
        header.extend(names.iter().map(|c| format!("{v}_{c}")));
    }
    let m = coords.len();
    for v in [
        "lambda",
        "constraint",
        "blend",
        "alpha",
        "scale",
        "time_scale",
    ] {
        header.push(v.to_string());
    }
    header.extend(["force_x", "force_y", "force_z"].map(String::from));
    header.extend((0..nt).map(|k| format!("torque{k}")));
    header.extend((0..ni).map(|k| format!("indicator{k}")));
    header.extend(["latency_s", "cycle_s"].map(String::from));
    out.push_str(&header.join(","));
    out.push('\n');
    for s in samples {
        let mut row = vec![format!("{}", s.t), s.state.clone()];
        fn pad(v: &[f64], n: usize) -> impl Iterator<Item = String> + '_ {
            (0..n).map(move |k| v.get(k).map_or(String::new(), f64::to_string))
        }
        row.extend(pad(&s.q, nq));
        row.extend(pad(&s.u, nu));
        for v in [&s.xi, &s.xi_ref, &s.xi_dot_ref, &s.error] {
            row.extend(pad(v, m));
        }
        row.push(s.lambda.to_string());
        row.push(s.constraint.clone());
        for v in [s.blend, s.alpha, s.scale, s.time_scale] {
            row.push(v.to_string());
        }
        row.extend(s.force.iter().map(f64::to_string));
        row.extend(pad(&s.torque, nt));
        row.extend(pad(&s.indicators, ni));
        row.push(s.latency_s.to_string());
        row.push(s.cycle_s.to_string());
        out.push_str(&row.join(","));
        out.push('\n');
    }
    out
}
