//! `wmm plot FILE [--out DIR]`: the figures of a trace, as SVG and PNG, like the paper's: the
//! operational velocity (planned, adapted, real), the constraints' indicators (bold while
//! active), the contact force, and the planar paths of the end-effector and the platform among
//! the obstacles; for a 3D operational space also the tool's height and its orientation error
//! against time.
//!
//! A chart is laid out once as a list of marks in pixels ([`Figure`]); [`Figure::svg`] writes
//! them as SVG, [`Figure::png`] rasterises them (tiny-skia, anti-aliased, at twice the size)
//! with labels in a built-in 8 × 8 bitmap font, so no system font is needed.

mod figure;
mod raster;
mod svg;

use std::path::Path;

use figure::{COLORS, Figure, Series, chart};

use crate::{exit::Exit, trace};

/// The four figures of a trace, by file stem.
pub fn figures(t: &wmm_runtime::trace::read::Trace) -> Vec<(&'static str, Figure)> {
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
    let real: Vec<(f64, f64)> = s
        .windows(2)
        .map(|w| {
            let dt = (w[1].t - w[0].t).max(1e-12);
            (
                w[1].t,
                norm(&[
                    w[1].xi[0] - w[0].xi[0],
                    w[1].xi[1] - w[0].xi[1],
                    w[1].xi.get(2).copied().unwrap_or(0.0) - w[0].xi.get(2).copied().unwrap_or(0.0),
                ]) / dt,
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
    let names = &t.metadata.constraints;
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
    let p = t.metadata.platform_index.unwrap_or(0);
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
    for (name, figure) in figures(&t) {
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
