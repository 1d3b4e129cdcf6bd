//! A chart laid out once, as a list of marks in pixels: axes, ticks, series, obstacles, text.
//! `svg` writes it as SVG, `raster` rasterises it.

/// One series of a chart: its name, colour and points (non-finite points break the line).
pub(super) struct Series {
    pub(super) name: String,
    pub(super) color: &'static str,
    pub(super) points: Vec<(f64, f64)>,
    pub(super) width: f64,
    /// Listed in the legend (a series that repeats another's colour, such as its active part
    /// or its thresholds, is not).
    pub(super) legend: bool,
}

pub(super) const COLORS: [&str; 6] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b",
];

/// How a text is placed against its anchor point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Anchor {
    Start,
    Middle,
    End,
}

/// One mark of a figure, in pixels (y down).
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Mark {
    Line {
        a: (f64, f64),
        b: (f64, f64),
        color: &'static str,
        width: f64,
    },
    /// A named data series: one polyline per finite run of points.
    Series {
        name: String,
        runs: Vec<Vec<(f64, f64)>>,
        color: &'static str,
        width: f64,
    },
    /// The plot area's frame.
    Frame { x: f64, y: f64, w: f64, h: f64 },
    /// An obstacle: a translucent disc.
    Obstacle { c: (f64, f64), r: f64 },
    Text {
        at: (f64, f64),
        size: f64,
        anchor: Anchor,
        /// Rotated by −90° about `at` (a y-axis label).
        vertical: bool,
        text: String,
    },
}

/// A laid-out chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    pub(super) width: f64,
    pub(super) height: f64,
    pub(super) marks: Vec<Mark>,
}

impl Mark {
    /// The mark moved down by `dy` pixels.
    fn shifted(mut self, dy: f64) -> Mark {
        match &mut self {
            Mark::Line { a, b, .. } => {
                a.1 += dy;
                b.1 += dy;
            }
            Mark::Series { runs, .. } => {
                for p in runs.iter_mut().flatten() {
                    p.1 += dy;
                }
            }
            Mark::Frame { y, .. } => *y += dy,
            Mark::Obstacle { c, .. } => c.1 += dy,
            Mark::Text { at, .. } => at.1 += dy,
        }
        self
    }
}

/// Charts one above the other in one figure (one panel per unit, a zoom below its chart).
pub(super) fn stack(panels: Vec<Figure>) -> Figure {
    let width = panels.iter().fold(0.0f64, |w, p| w.max(p.width));
    let mut marks = Vec::new();
    let mut height = 0.0;
    for p in panels {
        marks.extend(p.marks.into_iter().map(|m| m.shifted(height)));
        height += p.height;
    }
    Figure {
        width,
        height,
        marks,
    }
}

/// A "nice" step for about `n` ticks over `span`.
pub(super) fn tick_step(span: f64, n: f64) -> f64 {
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

/// Splits `points` at non-finite values into runs of at least one point.
pub(super) fn runs(points: impl Iterator<Item = (f64, f64)>) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for (x, y) in points {
        if x.is_finite() && y.is_finite() {
            if let Some(last) = out.last_mut() {
                last.push((x, y));
            }
        } else if out.last().is_some_and(|r| !r.is_empty()) {
            out.push(Vec::new());
        }
    }
    out.retain(|r| !r.is_empty());
    out
}

/// A line chart (or, with `equal`, an x-y plot with equal scales); `circles` (x, y, r) are
/// obstacles.
pub(super) fn chart(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    circles: &[(f64, f64, f64)],
    equal: bool,
) -> Figure {
    let (w, h, ml, mr, mt, mb) = (760.0, 420.0, 70.0, 190.0, 40.0, 50.0);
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
    let text = |at: (f64, f64), anchor: Anchor, text: &str| Mark::Text {
        at,
        size: 12.0,
        anchor,
        vertical: false,
        text: text.to_string(),
    };
    let mut marks = vec![Mark::Text {
        at: (ml + pw / 2.0, 24.0),
        size: 15.0,
        anchor: Anchor::Middle,
        vertical: false,
        text: title.to_string(),
    }];
    // Grid and ticks.
    for (lo, hi, vertical) in [(x0, x1, true), (y0, y1, false)] {
        let step = tick_step(hi - lo, 6.0);
        let mut v = (lo / step).ceil() * step;
        while v <= hi + 1e-12 {
            // A tick at zero may come out of the sum as ±1e-17: written "0", not "-0".
            let shown = if v.abs() < 1e-9 * step { 0.0 } else { v };
            let label = format!("{:.*}", ((-step.log10()).ceil().max(0.0)) as usize, shown);
            let grid = |a, b| Mark::Line {
                a,
                b,
                color: "#dddddd",
                width: 1.0,
            };
            if vertical {
                let x = sx(v);
                marks.push(grid((x, mt), (x, mt + ph)));
                marks.push(text((x, mt + ph + 16.0), Anchor::Middle, &label));
            } else {
                let y = sy(v);
                marks.push(grid((ml, y), (ml + pw, y)));
                marks.push(text((ml - 6.0, y + 4.0), Anchor::End, &label));
            }
            v += step;
        }
    }
    marks.push(Mark::Frame {
        x: ml,
        y: mt,
        w: pw,
        h: ph,
    });
    marks.push(text((ml + pw / 2.0, h - 10.0), Anchor::Middle, x_label));
    marks.push(Mark::Text {
        at: (16.0, mt + ph / 2.0),
        size: 12.0,
        anchor: Anchor::Middle,
        vertical: true,
        text: y_label.to_string(),
    });
    for &(x, y, r) in circles {
        marks.push(Mark::Obstacle {
            c: (sx(x), sy(y)),
            r: (r / (x1 - x0) * pw).max(2.0),
        });
    }
    let mut listed = 0;
    for s in series {
        marks.push(Mark::Series {
            name: s.name.clone(),
            runs: runs(s.points.iter().map(|&(x, y)| (sx(x), sy(y)))),
            color: s.color,
            width: s.width,
        });
        if !s.legend {
            continue;
        }
        let ly = mt + 14.0 + 18.0 * listed as f64;
        listed += 1;
        marks.push(Mark::Line {
            a: (ml + pw + 10.0, ly),
            b: (ml + pw + 30.0, ly),
            color: s.color,
            width: 2.0,
        });
        marks.push(text((ml + pw + 36.0, ly + 4.0), Anchor::Start, &s.name));
    }
    Figure {
        width: w,
        height: h,
        marks,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_break_at_non_finite_points() {
        let pts = [
            (0.0, 0.0),
            (1.0, f64::NAN),
            (2.0, 1.0),
            (3.0, 2.0),
            (f64::INFINITY, 0.0),
            (f64::NAN, 0.0),
        ];
        assert_eq!(
            runs(pts.into_iter()),
            vec![vec![(0.0, 0.0)], vec![(2.0, 1.0), (3.0, 2.0)]]
        );
        assert!(runs(std::iter::empty()).is_empty());
    }
}
