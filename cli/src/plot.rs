//! `wmm plot FILE [--out DIR]`: the figures of a trace, as SVG, like the paper's: the
//! operational velocity (planned, adapted, real), the constraints' indicators (bold while
//! active), the contact force, and the planar paths of the end-effector and the platform among
//! the obstacles.

use std::{fmt::Write as _, path::Path};

use crate::{Exit, trace};

/// One series of a chart: its name, colour and points.
struct Series {
    name: String,
    color: &'static str,
    points: Vec<(f64, f64)>,
    width: f64,
}

const COLORS: [&str; 6] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b",
];

/// A "nice" step for about `n` ticks over `span`.
fn tick_step(span: f64, n: f64) -> f64 {
    let raw = (span / n).max(1e-12);
    let mag = 10f64.powf(raw.log10().floor());
    let f = raw / mag;
    mag * if f < 1.5 {
        1.0
    } else if f < 3.5 {
        2.0
    } else if f < 7.5 {
        5.0
    } else {
        10.0
    }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// A line chart (or, with `equal`, an x-y plot with equal scales) as an SVG document;
/// `circles` (x, y, r) are drawn too (obstacles).
fn chart(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    circles: &[(f64, f64, f64)],
    equal: bool,
) -> String {
    let (w, h, ml, mr, mt, mb) = (720.0, 420.0, 70.0, 150.0, 40.0, 50.0);
    let pts = series.iter().flat_map(|s| s.points.iter().copied());
    let circ = circles
        .iter()
        .flat_map(|&(x, y, r)| [(x - r, y - r), (x + r, y + r)]);
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (x, y) in pts
        .chain(circ)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
    {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    if x1 - x0 < 1e-9 {
        x1 = x0 + 1.0;
    }
    if y1 - y0 < 1e-9 {
        y0 -= 0.5;
        y1 += 0.5;
    }
    let pad = 0.05 * (y1 - y0);
    (y0, y1) = (y0 - pad, y1 + pad);
    let (pw, ph) = (w - ml - mr, h - mt - mb);
    if equal {
        // Same metres per pixel on both axes.
        let s = ((x1 - x0) / pw).max((y1 - y0) / ph);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        (x0, x1) = (cx - 0.5 * s * pw, cx + 0.5 * s * pw);
        (y0, y1) = (cy - 0.5 * s * ph, cy + 0.5 * s * ph);
    }
    let sx = |x: f64| ml + (x - x0) / (x1 - x0) * pw;
    let sy = |y: f64| mt + ph - (y - y0) / (y1 - y0) * ph;
    let mut out = String::new();
    let _ = write!(
        out,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>\n<text x=\"{}\" y=\"24\" font-size=\"15\" text-anchor=\"middle\">{}</text>\n",
        ml + pw / 2.0,
        escape(title)
    );
    // Grid and ticks.
    for (lo, hi, vertical) in [(x0, x1, true), (y0, y1, false)] {
        let step = tick_step(hi - lo, 6.0);
        let mut v = (lo / step).ceil() * step;
        while v <= hi + 1e-12 {
            let label = format!("{:.*}", ((-step.log10()).ceil().max(0.0)) as usize, v);
            if vertical {
                let x = sx(v);
                let _ = writeln!(
                    out,
                    "<line x1=\"{x:.1}\" y1=\"{mt}\" x2=\"{x:.1}\" y2=\"{:.1}\" stroke=\"#ddd\"/><text x=\"{x:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{label}</text>",
                    mt + ph,
                    mt + ph + 16.0
                );
            } else {
                let y = sy(v);
                let _ = writeln!(
                    out,
                    "<line x1=\"{ml}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{y:.1}\" stroke=\"#ddd\"/><text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">{label}</text>",
                    ml + pw,
                    ml - 6.0,
                    y + 4.0
                );
            }
            v += step;
        }
    }
    let _ = writeln!(
        out,
        "<rect x=\"{ml}\" y=\"{mt}\" width=\"{pw}\" height=\"{ph}\" fill=\"none\" stroke=\"black\"/>\n<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>\n<text x=\"16\" y=\"{:.1}\" text-anchor=\"middle\" transform=\"rotate(-90 16 {:.1})\">{}</text>",
        ml + pw / 2.0,
        h - 10.0,
        escape(x_label),
        mt + ph / 2.0,
        mt + ph / 2.0,
        escape(y_label)
    );
    for &(x, y, r) in circles {
        let _ = writeln!(
            out,
            "<circle class=\"obstacle\" cx=\"{:.2}\" cy=\"{:.2}\" r=\"{:.2}\" fill=\"#d62728\" fill-opacity=\"0.3\" stroke=\"#d62728\"/>",
            sx(x),
            sy(y),
            (r / (x1 - x0) * pw).max(2.0)
        );
    }
    for (k, s) in series.iter().enumerate() {
        let pts: Vec<String> = s
            .points
            .iter()
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .map(|&(x, y)| format!("{:.2},{:.2}", sx(x), sy(y)))
            .collect();
        let _ = writeln!(
            out,
            "<polyline class=\"series\" data-name=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"{}\" points=\"{}\"/>",
            escape(&s.name),
            s.color,
            s.width,
            pts.join(" ")
        );
        let ly = mt + 14.0 + 18.0 * k as f64;
        let _ = writeln!(
            out,
            "<line x1=\"{:.1}\" y1=\"{ly:.1}\" x2=\"{:.1}\" y2=\"{ly:.1}\" stroke=\"{}\" stroke-width=\"2\"/><text class=\"legend\" x=\"{:.1}\" y=\"{:.1}\">{}</text>",
            ml + pw + 10.0,
            ml + pw + 30.0,
            s.color,
            ml + pw + 36.0,
            ly + 4.0,
            escape(&s.name)
        );
    }
    out.push_str("</svg>\n");
    out
}

/// The four figures of a trace, by file name.
pub fn figures(t: &trace::Trace) -> Vec<(&'static str, String)> {
    let s = &t.samples;
    let speed = |v: [f64; 2]| v[0].hypot(v[1]);
    let adapted: Vec<(f64, f64)> = s.iter().map(|x| (x.t, speed(x.xi_dot_ref))).collect();
    let planned: Vec<(f64, f64)> = s
        .iter()
        .map(|x| {
            (
                x.t,
                if x.time_scale > 0.0 {
                    speed(x.xi_dot_ref) / x.time_scale
                } else {
                    0.0
                },
            )
        })
        .collect();
    let real: Vec<(f64, f64)> = s
        .windows(2)
        .map(|w| {
            let dt = (w[1].t - w[0].t).max(1e-12);
            (
                w[1].t,
                (w[1].xi[0] - w[0].xi[0]).hypot(w[1].xi[1] - w[0].xi[1]) / dt,
            )
        })
        .collect();
    let series = |name: &str, k: usize, points: Vec<(f64, f64)>| Series {
        name: name.to_string(),
        color: COLORS[k % COLORS.len()],
        points,
        width: 1.5,
    };
    let velocity = chart(
        "Operational velocity",
        "t (s)",
        "m/s",
        &[
            series("planned", 0, planned),
            series("adapted", 1, adapted),
            series("real", 2, real),
        ],
        &[],
        false,
    );
    let names: Vec<String> = t
        .metadata
        .get("constraints")
        .filter(|c| !c.is_empty())
        .map(|c| c.split(',').map(String::from).collect())
        .unwrap_or_default();
    let n_ind = s.first().map_or(0, |x| x.indicators.len());
    let mut ind_series = Vec::new();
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
        });
        ind_series.push(Series {
            name: format!("{name} (active)"),
            color: COLORS[k % COLORS.len()],
            points: active,
            width: 3.0,
        });
    }
    let indicators = chart(
        "Constraint indicators (bold: active)",
        "t (s)",
        "indicator (SI)",
        &ind_series,
        &[],
        false,
    );
    let force = chart(
        "Contact force",
        "t (s)",
        "N",
        &[series(
            "|f|",
            1,
            s.iter()
                .map(|x| (x.t, x.force[0].hypot(x.force[1]).hypot(x.force[2])))
                .collect(),
        )],
        &[],
        false,
    );
    let p: usize = t
        .metadata
        .get("platform_index")
        .and_then(|p| p.parse().ok())
        .unwrap_or(0);
    let platform: Vec<(f64, f64)> = s
        .iter()
        .filter(|x| x.q.len() > p + 1)
        .map(|x| (x.q[p], x.q[p + 1]))
        .collect();
    let path = chart(
        "Planar paths",
        "x (m)",
        "y (m)",
        &[
            series(
                "end-effector",
                0,
                s.iter().map(|x| (x.xi[0], x.xi[1])).collect(),
            ),
            series("platform", 3, platform),
        ],
        &t.obstacles,
        true,
    );
    vec![
        ("velocity.svg", velocity),
        ("indicators.svg", indicators),
        ("force.svg", force),
        ("path.svg", path),
    ]
}

/// `wmm plot FILE [--out DIR]`
pub fn plot(file: &Path, out: Option<&Path>) -> Exit {
    let t = match trace::read(file) {
        Ok(t) => t,
        Err(e) => return e,
    };
    let dir = out.map_or_else(
        || file.with_extension("plots"),
        std::path::Path::to_path_buf,
    );
    if let Err(e) = std::fs::create_dir_all(&dir) {
        eprintln!("error: cannot create `{}`: {e}", dir.display());
        return Exit::Io;
    }
    for (name, svg) in figures(&t) {
        let p = dir.join(name);
        if let Err(e) = std::fs::write(&p, svg) {
            eprintln!("error: cannot write `{}`: {e}", p.display());
            return Exit::Io;
        }
        eprintln!("plot: {}", p.display());
    }
    Exit::Success
}
