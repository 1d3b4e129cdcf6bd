//! `wmm plot FILE [--out DIR] [--compare OTHER]`: the figures of a trace, as SVG and PNG, like
//! the paper's: the operational velocity (planned, adapted, real), the constraints' indicators
//! (a panel per unit, bold while active, their thresholds), the contact force (its set-point,
//! the contacts, the first impact zoomed), and the planar paths of the end-effector and the
//! platform among the obstacles and boards, with the footprint at six times; for a 3D
//! operational space also the tool's height and its orientation error against time. A second
//! trace (`--compare`) is drawn over the first.
//!
//! A chart is laid out once as a list of marks in pixels ([`Figure`]); [`Figure::svg`] writes
//! them as SVG, [`Figure::png`] rasterises them (tiny-skia, anti-aliased, at twice the size)
//! with labels in a built-in 8 × 8 bitmap font, so no system font is needed.

mod figure;
mod raster;
mod svg;

use std::path::Path;

use figure::{COLORS, Figure, Series, chart, stack};

use crate::{exit::Exit, trace};

/// The tool's real speed over each tick (its position's finite difference), m/s.
fn real_speed(s: &[wmm_runtime::trace::Sample], lengths: usize) -> Vec<(f64, f64)> {
    s.windows(2)
        .map(|w| {
            let dt = (w[1].t - w[0].t).max(1e-12);
            let d: f64 = (0..lengths)
                .map(|k| {
                    w[1].xi.get(k).copied().unwrap_or(0.0) - w[0].xi.get(k).copied().unwrap_or(0.0)
                })
                .fold(0.0f64, f64::hypot);
            (w[1].t, d / dt)
        })
        .collect()
}

/// The contact force's magnitude, N.
fn force_magnitude(s: &[wmm_runtime::trace::Sample]) -> Vec<(f64, f64)> {
    s.iter()
        .map(|x| (x.t, x.force[0].hypot(x.force[1]).hypot(x.force[2])))
        .collect()
}

/// The figures of a trace, by file stem; with `other` (a second trace and its name), its real
/// speed, contact force and paths drawn over them (`wmm plot A --compare B`).
pub fn figures(
    t: &wmm_runtime::trace::read::Trace,
    other: Option<(&wmm_runtime::trace::read::Trace, &str)>,
) -> Vec<(&'static str, Figure)> {
    let s = &t.samples;
    // The linear speed: the first two rates in the plane, three in 3D.
    let lengths = if s.first().is_some_and(|x| x.xi.len() > 2) {
        3
    } else {
        2
    };
    let norm = |v: &[f64]| v.iter().take(lengths).fold(0.0f64, |acc, c| acc.hypot(*c));
    let speed = |v: &Vec<f64>| norm(v);
    let adapted: Vec<(f64, f64)> = s.iter().map(|x| (x.t, speed(&x.xi_dot_ref))).collect();
    let planned: Vec<(f64, f64)> = s
        .iter()
        .map(|x| {
            (
                x.t,
                if x.time_scale > 0.0 {
                    speed(&x.xi_dot_ref) / x.time_scale
                } else {
                    0.0
                },
            )
        })
        .collect();
    let real = real_speed(s, lengths);
    let series = |name: &str, k: usize, points: Vec<(f64, f64)>| Series {
        name: name.to_string(),
        color: COLORS[k % COLORS.len()],
        points,
        width: 1.5,
        legend: true,
    };
    let velocity = chart(
        "Operational velocity",
        "t (s)",
        "m/s",
        &{
            // The planned speed wide beneath the adapted one, which it equals unless slowed.
            let mut v = vec![
                Series {
                    width: 4.0,
                    ..series("planned", 0, planned)
                },
                series("adapted", 1, adapted),
                series("real", 2, real),
            ];
            if let Some((b, name)) = other {
                v.push(series(
                    &format!("real ({name})"),
                    4,
                    real_speed(&b.samples, lengths),
                ));
            }
            v
        },
        &[],
        false,
    );
    let names = &t.metadata.constraints;
    let n_ind = s.first().map_or(0, |x| x.indicators.len());
    // The mission as the trace holds it: the constraints' thresholds and units, the pushes.
    let mission = wmm_lang::compile(&t.metadata.mission_source).mission;
    let unit_of = |k: usize| {
        let key = mission
            .as_ref()
            .and_then(|m| m.constraints.get(k))
            .map_or("", |c| c.potential.indicator().key());
        match key.rsplit_once('_') {
            Some((_, "m")) => "m",
            Some((_, "rad")) => "rad",
            _ => "1",
        }
    };
    let mut ind_series = Vec::new();
    let mut ind_units = Vec::new();
    for k in 0..n_ind {
        let name = names
            .get(k)
            .cloned()
            .unwrap_or_else(|| format!("constraint {k}"));
        let all: Vec<(f64, f64)> = s.iter().map(|x| (x.t, x.indicators[k])).collect();
        let active: Vec<(f64, f64)> = s
            .iter()
            .map(|x| {
                (
                    x.t,
                    if x.constraint == name {
                        x.indicators[k]
                    } else {
                        f64::NAN
                    },
                )
            })
            .collect();
        ind_series.push(Series {
            name: name.clone(),
            color: COLORS[k % COLORS.len()],
            points: all,
            width: 1.0,
            legend: true,
        });
        ind_units.extend([unit_of(k), unit_of(k)]);
        ind_series.push(Series {
            name: format!("{name} (active)"),
            color: COLORS[k % COLORS.len()],
            points: active,
            width: 3.0,
            legend: false,
        });
    }
    // Each constraint's activation and release thresholds (from the mission in the trace), as
    // thin lines of its colour across the run.
    let (t0, t1) = (
        s.first().map_or(0.0, |x| x.t),
        s.last().map_or(1.0, |x| x.t),
    );
    for (k, c) in mission
        .iter()
        .flat_map(|m| m.constraints.iter())
        .enumerate()
        .take(n_ind)
    {
        for (what, th) in [("activate", c.activate), ("release", c.release)] {
            if let Some(th) = th {
                ind_units.push(unit_of(k));
                ind_series.push(Series {
                    name: format!("{} {what} {}", c.name, short(th.value)),
                    color: COLORS[k % COLORS.len()],
                    points: vec![(t0, th.value), (t1, th.value)],
                    width: 0.75,
                    legend: false,
                });
            }
        }
    }
    // One panel per unit (lengths, angles, plain numbers), in the order they first come.
    let mut groups: Vec<(&str, Vec<Series>)> = Vec::new();
    for (series, unit) in ind_series.into_iter().zip(ind_units) {
        match groups.iter_mut().find(|(u, _)| *u == unit) {
            Some((_, g)) => g.push(series),
            None => groups.push((unit, vec![series])),
        }
    }
    let indicators = if groups.is_empty() {
        chart(
            "Constraint indicators",
            "t (s)",
            "indicator",
            &[],
            &[],
            false,
        )
    } else {
        stack(
            groups
                .iter()
                .enumerate()
                .map(|(k, (unit, g))| {
                    let title = if k == 0 {
                        "Constraint indicators (bold: active; thin: thresholds)"
                    } else {
                        ""
                    };
                    let label = match *unit {
                        "m" => "distance (m)",
                        "rad" => "angle (rad)",
                        _ => "indicator",
                    };
                    chart(title, "t (s)", label, g, &[], false)
                })
                .collect(),
        )
    };
    // The force set-point while a task pushes, and the contacts (entering a state on
    // `contact`) as vertical marks from 0 to the largest force.
    let pushes = |state: &str| {
        mission.as_ref().and_then(|m| {
            m.states.iter().find_map(|st| match &st.kind {
                wmm_lang::ir::StateKind::Task(task) if st.name == state => {
                    task.push.as_ref().map(|p| p.force_n)
                }
                _ => None,
            })
        })
    };
    let magnitude = force_magnitude(s);
    let top = magnitude.iter().fold(0.0f64, |a, p| a.max(p.1)).max(1.0);
    let mut force_series = vec![series("|f|", 1, magnitude)];
    if let Some((b, name)) = other {
        force_series.push(series(
            &format!("|f| ({name})"),
            0,
            force_magnitude(&b.samples),
        ));
    }
    if mission.is_some() && s.iter().any(|x| pushes(&x.state).is_some()) {
        force_series.push(series(
            "set-point",
            2,
            s.iter()
                .map(|x| (x.t, pushes(&x.state).unwrap_or(f64::NAN)))
                .collect(),
        ));
    }
    let contacts: Vec<(f64, f64)> = t
        .events
        .iter()
        .filter(|e| {
            matches!(&e.kind, wmm_runtime::trace::EventKind::Entered {
                reason: wmm_runtime::trace::Reason::Guard { guard, .. }, ..
            } if guard == "contact")
        })
        .flat_map(|e| [(e.t, 0.0), (e.t, top), (f64::NAN, f64::NAN)])
        .collect();
    // Below the force, the first contact's impact: 0.1 s before it to 0.5 s after.
    let first_contact = contacts.first().map(|p| p.0);
    if !contacts.is_empty() {
        force_series.push(Series {
            name: "contact".into(),
            color: COLORS[4],
            points: contacts,
            width: 1.0,
            legend: true,
        });
    }
    let full = chart("Contact force", "t (s)", "N", &force_series, &[], false);
    let force = match first_contact {
        Some(tc) => {
            let window = |points: &[(f64, f64)]| -> Vec<(f64, f64)> {
                points
                    .iter()
                    .copied()
                    .filter(|p| !p.0.is_finite() || (tc - 0.1..=tc + 0.5).contains(&p.0))
                    .collect()
            };
            let zoom: Vec<Series> = force_series
                .iter()
                .map(|x| Series {
                    name: x.name.clone(),
                    color: x.color,
                    points: window(&x.points),
                    width: x.width,
                    legend: x.legend,
                })
                .collect();
            stack(vec![
                full,
                chart(
                    &format!("The impact at {tc:.2} s"),
                    "t (s)",
                    "N",
                    &zoom,
                    &[],
                    false,
                ),
            ])
        }
        None => full,
    };
    let p = t.metadata.platform_index.unwrap_or(0);
    let platform: Vec<(f64, f64)> = s
        .iter()
        .filter(|x| x.q.len() > p + 1)
        .map(|x| (x.q[p], x.q[p + 1]))
        .collect();
    let mut path_series = vec![
        series(
            "end-effector",
            0,
            s.iter().map(|x| (x.xi[0], x.xi[1])).collect(),
        ),
        series("platform", 3, platform),
    ];
    if let Some((b, name)) = other {
        path_series.push(series(
            &format!("end-effector ({name})"),
            4,
            b.samples.iter().map(|x| (x.xi[0], x.xi[1])).collect(),
        ));
        path_series.push(series(
            &format!("platform ({name})"),
            5,
            b.samples
                .iter()
                .filter(|x| x.q.len() > p + 1)
                .map(|x| (x.q[p], x.q[p + 1]))
                .collect(),
        ));
    }
    if !t.boards.is_empty() {
        // First: the paths are drawn over it (the slide along a board runs on its line).
        path_series.insert(
            0,
            Series {
                name: "boards".into(),
                color: "#8c564b",
                points: t
                    .boards
                    .iter()
                    .flat_map(|&(a, b)| [a, b, (f64::NAN, f64::NAN)])
                    .collect(),
                width: 4.0,
                legend: true,
            },
        );
    }
    // The footprint at six times of the run, start and end included (as the paper's Fig. 12).
    if let Some((cx, cy, r)) = t.footprint
        && s.first().is_some_and(|x| x.q.len() > p + 2)
    {
        let mut points = Vec::new();
        for k in 0..FOOTPRINTS {
            let x = &s[k * (s.len() - 1) / (FOOTPRINTS - 1)];
            let (px, py, th) = (x.q[p], x.q[p + 1], x.q[p + 2]);
            let (c, sn) = (
                px + th.cos() * cx - th.sin() * cy,
                py + th.sin() * cx + th.cos() * cy,
            );
            for j in 0..=24 {
                let a = std::f64::consts::TAU * j as f64 / 24.0;
                points.push((c + r * a.cos(), sn + r * a.sin()));
            }
            points.push((f64::NAN, f64::NAN));
        }
        path_series.push(Series {
            name: "footprint".into(),
            color: "#9467bd",
            points,
            width: 1.0,
            legend: true,
        });
    }
    let path = chart(
        "Planar paths",
        "x (m)",
        "y (m)",
        &path_series,
        &t.obstacles,
        true,
    );
    let mut out = vec![
        ("velocity", velocity),
        ("indicators", indicators),
        ("force", force),
        ("path", path),
    ];
    if lengths == 3 {
        let z = |v: &Vec<f64>| v.get(2).copied().unwrap_or(f64::NAN);
        out.push((
            "height",
            chart(
                "Tool height",
                "t (s)",
                "z (m)",
                &[
                    series(
                        "set-point",
                        1,
                        s.iter().map(|x| (x.t, z(&x.xi_ref))).collect(),
                    ),
                    series("tool", 0, s.iter().map(|x| (x.t, z(&x.xi))).collect()),
                ],
                &[],
                false,
            ),
        ));
    }
    // The grip and stability margins, where the run measured them.
    if s.iter()
        .any(|x| x.tip_margin_m.is_some() || x.slip_margin.is_some())
    {
        let of = |f: fn(&wmm_runtime::trace::Sample) -> Option<f64>| -> Vec<(f64, f64)> {
            s.iter().map(|x| (x.t, f(x).unwrap_or(f64::NAN))).collect()
        };
        out.push((
            "margins",
            chart(
                "Tip-over margin (m) and slip margin",
                "t (s)",
                "margin",
                &[
                    series("tip-over (m)", 0, of(|x| x.tip_margin_m)),
                    series("slip", 1, of(|x| x.slip_margin)),
                ],
                &[],
                false,
            ),
        ));
    }
    if s.first().is_some_and(|x| x.error.len() > 3) {
        let angle = |e: &Vec<f64>| {
            e.iter()
                .skip(3)
                .fold(0.0f64, |acc, c| acc.hypot(*c))
                .to_degrees()
        };
        out.push((
            "orientation",
            chart(
                "Orientation error",
                "t (s)",
                "deg",
                &[series(
                    "|rotation error|",
                    2,
                    s.iter().map(|x| (x.t, angle(&x.error))).collect(),
                )],
                &[],
                false,
            ),
        ));
    }
    out
}

/// How many footprints the path figure draws.
const FOOTPRINTS: usize = 6;

/// A threshold's value for a legend: up to 4 significant digits.
fn short(v: f64) -> String {
    let text = format!("{v:.4}");
    text.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// `wmm plot FILE [--out DIR] [--compare OTHER]`
pub fn plot(file: &Path, out: Option<&Path>, compare: Option<&Path>) -> Exit {
    let t = match trace::read(file) {
        Ok(t) => t,
        Err(e) => return e,
    };
    let other = match compare.map(trace::read) {
        Some(Ok(b)) => Some(b),
        Some(Err(e)) => return e,
        None => None,
    };
    let other_name = compare
        .and_then(Path::file_stem)
        .map_or(String::new(), |s| s.to_string_lossy().to_string());
    let dir = out.map_or_else(
        || file.with_extension("plots"),
        std::path::Path::to_path_buf,
    );
    if let Err(e) = std::fs::create_dir_all(&dir) {
        eprintln!("error: cannot create `{}`: {e}", dir.display());
        return Exit::Io;
    }
    for (name, figure) in figures(&t, other.as_ref().map(|b| (b, other_name.as_str()))) {
        let png = match figure.png(2.0) {
            Ok(png) => png,
            Err(e) => {
                eprintln!("error: cannot render `{name}.png`: {e}");
                return Exit::Io;
            }
        };
        for (ext, bytes) in [("svg", figure.svg().into_bytes()), ("png", png)] {
            let p = dir.join(format!("{name}.{ext}"));
            if let Err(e) = std::fs::write(&p, bytes) {
                eprintln!("error: cannot write `{}`: {e}", p.display());
                return Exit::Io;
            }
            eprintln!("plot: {}", p.display());
        }
    }
    Exit::Success
}
