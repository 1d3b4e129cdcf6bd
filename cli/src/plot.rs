//! `wmm plot FILE [--out DIR]`: the figures of a trace, as SVG and PNG, like the paper's: the
//! operational velocity (planned, adapted, real), the constraints' indicators (bold while
//! active), the contact force, and the planar paths of the end-effector and the platform among
//! the obstacles.
//!
//! A chart is laid out once as a list of marks in pixels ([`Figure`]); [`Figure::svg`] writes
//! them as SVG, [`Figure::png`] rasterises them (tiny-skia, anti-aliased, at twice the size)
//! with labels in a built-in 8 × 8 bitmap font, so no system font is needed.

use std::{fmt::Write as _, path::Path};

use tiny_skia::{FillRule, Paint, PathBuilder, Pixmap, Rect, Stroke, Transform};

use crate::{exit::Exit, trace};

/// One series of a chart: its name, colour and points (non-finite points break the line).
struct Series {
    name: String,
    color: &'static str,
    points: Vec<(f64, f64)>,
    width: f64,
}

const COLORS: [&str; 6] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b",
];

/// How a text is placed against its anchor point.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Anchor {
    Start,
    Middle,
    End,
}

/// One mark of a figure, in pixels (y down).
#[derive(Debug, Clone, PartialEq)]
enum Mark {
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
    width: f64,
    height: f64,
    marks: Vec<Mark>,
}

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
        .replace('"', "&quot;")
}

/// Splits `points` at non-finite values into runs of at least one point.
fn runs(points: impl Iterator<Item = (f64, f64)>) -> Vec<Vec<(f64, f64)>> {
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
fn chart(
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
    for (k, s) in series.iter().enumerate() {
        marks.push(Mark::Series {
            name: s.name.clone(),
            runs: runs(s.points.iter().map(|&(x, y)| (sx(x), sy(y)))),
            color: s.color,
            width: s.width,
        });
        let ly = mt + 14.0 + 18.0 * k as f64;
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

/// `#rrggbb` as bytes (black if malformed: every colour here is a constant).
fn rgb(color: &str) -> (u8, u8, u8) {
    let hex = |i: usize| {
        color
            .get(i..i + 2)
            .and_then(|h| u8::from_str_radix(h, 16).ok())
            .unwrap_or(0)
    };
    (hex(1), hex(3), hex(5))
}

/// An anti-aliased paint of `#rrggbb` at `alpha`.
fn paint(color: &str, alpha: u8) -> Paint<'static> {
    let (r, g, b) = rgb(color);
    let mut p = Paint::default();
    p.set_color_rgba8(r, g, b, alpha);
    p.anti_alias = true;
    p
}

/// The 8 × 8 glyph of `c` (rows top down, bit 0 leftmost); `?` for what the font lacks.
fn glyph(c: char) -> [u8; 8] {
    let code = c as usize;
    if code < 128 {
        font8x8::legacy::BASIC_LEGACY[code]
    } else if (0x390..0x390 + font8x8::legacy::GREEK_LEGACY.len()).contains(&code) {
        font8x8::legacy::GREEK_LEGACY[code - 0x390]
    } else {
        font8x8::legacy::BASIC_LEGACY['?' as usize]
    }
}

/// Width in pixels of `text` at `size` in the bitmap font (one 8-pixel cell per character,
/// scaled so that a cell is 0.6 `size` wide).
fn text_width(text: &str, size: f64) -> f64 {
    text.chars().count() as f64 * cell(size)
}

fn cell(size: f64) -> f64 {
    size * 0.6
}

impl Figure {
    /// As an SVG document: series are `<g class="series" data-name=…>` of polylines,
    /// obstacles `<circle class="obstacle">`.
    pub fn svg(&self) -> String {
        let (w, h) = (self.width, self.height);
        let mut out = String::new();
        let _ = writeln!(
            out,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>"
        );
        for mark in &self.marks {
            match mark {
                Mark::Line { a, b, color, width } => {
                    let _ = writeln!(
                        out,
                        "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"{color}\" stroke-width=\"{width}\"/>",
                        a.0, a.1, b.0, b.1
                    );
                }
                Mark::Series {
                    name,
                    runs,
                    color,
                    width,
                } => {
                    let _ = writeln!(
                        out,
                        "<g class=\"series\" data-name=\"{}\" fill=\"none\" stroke=\"{color}\" stroke-width=\"{width}\">",
                        escape(name)
                    );
                    for run in runs {
                        let pts: Vec<String> =
                            run.iter().map(|(x, y)| format!("{x:.2},{y:.2}")).collect();
                        let _ = writeln!(out, "<polyline points=\"{}\"/>", pts.join(" "));
                    }
                    out.push_str("</g>\n");
                }
                Mark::Frame { x, y, w, h } => {
                    let _ = writeln!(
                        out,
                        "<rect x=\"{x}\" y=\"{y}\" width=\"{w}\" height=\"{h}\" fill=\"none\" stroke=\"black\"/>"
                    );
                }
                Mark::Obstacle { c, r } => {
                    let _ = writeln!(
                        out,
                        "<circle class=\"obstacle\" cx=\"{:.2}\" cy=\"{:.2}\" r=\"{r:.2}\" fill=\"#d62728\" fill-opacity=\"0.3\" stroke=\"#d62728\"/>",
                        c.0, c.1
                    );
                }
                Mark::Text {
                    at,
                    size,
                    anchor,
                    vertical,
                    text,
                } => {
                    let anchor = match anchor {
                        Anchor::Start => "start",
                        Anchor::Middle => "middle",
                        Anchor::End => "end",
                    };
                    let rotate = if *vertical {
                        format!(" transform=\"rotate(-90 {:.1} {:.1})\"", at.0, at.1)
                    } else {
                        String::new()
                    };
                    let _ = writeln!(
                        out,
                        "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"{size}\" text-anchor=\"{anchor}\"{rotate}>{}</text>",
                        at.0,
                        at.1,
                        escape(text)
                    );
                }
            }
        }
        out.push_str("</svg>\n");
        out
    }

    /// Rasterised at `scale` pixels per figure pixel, as a PNG file's bytes.
    pub fn png(&self, scale: f64) -> Result<Vec<u8>, String> {
        self.raster(scale)?.encode_png().map_err(|e| e.to_string())
    }

    fn raster(&self, scale: f64) -> Result<Pixmap, String> {
        let (pw, ph) = (
            (self.width * scale).round() as u32,
            (self.height * scale).round() as u32,
        );
        let mut pix = Pixmap::new(pw, ph).ok_or_else(|| format!("no {pw} × {ph} image"))?;
        pix.fill(tiny_skia::Color::WHITE);
        let ts = Transform::from_scale(scale as f32, scale as f32);
        let stroke = |width: f64| Stroke {
            width: width as f32,
            line_join: tiny_skia::LineJoin::Round,
            line_cap: tiny_skia::LineCap::Butt,
            ..Stroke::default()
        };
        let polyline = |pts: &[(f64, f64)]| {
            let mut pb = PathBuilder::new();
            let mut it = pts.iter();
            if let Some(&(x, y)) = it.next() {
                pb.move_to(x as f32, y as f32);
                if pts.len() == 1 {
                    // A lone point: a dot as long as the line is wide.
                    pb.line_to(x as f32 + 0.5, y as f32);
                }
            }
            for &(x, y) in it {
                pb.line_to(x as f32, y as f32);
            }
            pb.finish()
        };
        for mark in &self.marks {
            match mark {
                Mark::Line { a, b, color, width } => {
                    if let Some(path) = polyline(&[*a, *b]) {
                        pix.stroke_path(&path, &paint(color, 255), &stroke(*width), ts, None);
                    }
                }
                Mark::Series {
                    runs, color, width, ..
                } => {
                    for run in runs {
                        if let Some(path) = polyline(run) {
                            pix.stroke_path(&path, &paint(color, 255), &stroke(*width), ts, None);
                        }
                    }
                }
                Mark::Frame { x, y, w, h } => {
                    if let Some(r) = Rect::from_xywh(*x as f32, *y as f32, *w as f32, *h as f32) {
                        let path = PathBuilder::from_rect(r);
                        pix.stroke_path(&path, &paint("#000000", 255), &stroke(1.0), ts, None);
                    }
                }
                Mark::Obstacle { c, r } => {
                    if let Some(path) = PathBuilder::from_circle(c.0 as f32, c.1 as f32, *r as f32)
                    {
                        let red = "#d62728";
                        pix.fill_path(&path, &paint(red, 77), FillRule::Winding, ts, None);
                        pix.stroke_path(&path, &paint(red, 255), &stroke(1.0), ts, None);
                    }
                }
                Mark::Text {
                    at,
                    size,
                    anchor,
                    vertical,
                    text,
                } => draw_text(&mut pix, ts, *at, *size, *anchor, *vertical, text),
            }
        }
        Ok(pix)
    }
}

/// Draws `text` in the bitmap font with its baseline at `at` (the SVG convention), each font
/// pixel a filled square.
fn draw_text(
    pix: &mut Pixmap,
    ts: Transform,
    at: (f64, f64),
    size: f64,
    anchor: Anchor,
    vertical: bool,
    text: &str,
) {
    let c = cell(size);
    let dot = c / 8.0;
    let width = text_width(text, size);
    let x0 = match anchor {
        Anchor::Start => 0.0,
        Anchor::Middle => -width / 2.0,
        Anchor::End => -width,
    };
    // Glyph rows 0..7 with the baseline under row 6 (row 7 holds descenders).
    let top = -7.0 * dot;
    let place = if vertical {
        Transform::from_rotate_at(-90.0, 0.0, 0.0)
    } else {
        Transform::identity()
    };
    let ts = ts.pre_translate(at.0 as f32, at.1 as f32).pre_concat(place);
    let mut pb = PathBuilder::new();
    for (i, ch) in text.chars().enumerate() {
        let g = glyph(ch);
        for (row, bits) in g.iter().enumerate() {
            for col in 0..8 {
                if bits >> col & 1 == 1 {
                    let x = x0 + i as f64 * c + col as f64 * dot;
                    let y = top + row as f64 * dot;
                    if let Some(r) = Rect::from_xywh(x as f32, y as f32, dot as f32, dot as f32) {
                        pb.push_rect(r);
                    }
                }
            }
        }
    }
    if let Some(path) = pb.finish() {
        pix.fill_path(&path, &paint("#000000", 255), FillRule::Winding, ts, None);
    }
}

/// The four figures of a trace, by file stem.
pub fn figures(t: &wmm_runtime::trace::read::Trace) -> Vec<(&'static str, Figure)> {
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
    vec![
        ("velocity", velocity),
        ("indicators", indicators),
        ("force", force),
        ("path", path),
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

#[cfg(test)]
mod tests {
    use super::*;

    fn figure(marks: Vec<Mark>) -> Figure {
        Figure {
            width: 100.0,
            height: 50.0,
            marks,
        }
    }

    /// The pixel at figure coordinates (x, y) of a raster at `scale`, as (r, g, b).
    fn at(pix: &Pixmap, scale: f64, x: f64, y: f64) -> (u8, u8, u8) {
        let p = pix
            .pixel((x * scale) as u32, (y * scale) as u32)
            .expect("inside");
        (p.red(), p.green(), p.blue())
    }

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

    #[test]
    fn a_series_is_drawn_where_it_lies_and_nowhere_else() {
        let fig = figure(vec![Mark::Series {
            name: "s".into(),
            runs: vec![
                vec![(10.0, 10.0), (90.0, 10.0)],
                vec![(10.0, 40.0), (50.0, 40.0)],
            ],
            color: "#d62728",
            width: 3.0,
        }]);
        let pix = fig.raster(2.0).expect("raster");
        assert_eq!((pix.width(), pix.height()), (200, 100));
        assert_eq!(at(&pix, 2.0, 50.0, 10.0), (0xd6, 0x27, 0x28));
        assert_eq!(at(&pix, 2.0, 30.0, 40.0), (0xd6, 0x27, 0x28));
        // The gap between the runs and the space around them stay white.
        assert_eq!(at(&pix, 2.0, 70.0, 40.0), (255, 255, 255));
        assert_eq!(at(&pix, 2.0, 50.0, 25.0), (255, 255, 255));
        // The PNG decodes to the same pixels.
        let png = fig.png(2.0).expect("png");
        let back = Pixmap::decode_png(&png).expect("decodes");
        assert_eq!(back.data(), pix.data());
    }

    #[test]
    fn text_inks_its_box_by_anchor_and_an_obstacle_is_translucent() {
        let label = |anchor| Mark::Text {
            at: (50.0, 30.0),
            size: 10.0,
            anchor,
            vertical: false,
            text: "MMMM".into(),
        };
        let ink = |pix: &Pixmap, x0: f64, x1: f64| {
            let mut n = 0;
            for x in (x0 * 2.0) as u32..(x1 * 2.0) as u32 {
                for y in 0..100 {
                    if pix.pixel(x, y).is_some_and(|p| p.red() < 128) {
                        n += 1;
                    }
                }
            }
            n
        };
        // Four cells of 6 pixels: [50, 74) from the start, [26, 50) to the end.
        let start = figure(vec![label(Anchor::Start)])
            .raster(2.0)
            .expect("raster");
        assert!(ink(&start, 50.0, 74.0) > 50);
        assert_eq!(ink(&start, 0.0, 50.0) + ink(&start, 74.0, 100.0), 0);
        let end = figure(vec![label(Anchor::End)])
            .raster(2.0)
            .expect("raster");
        assert!(ink(&end, 26.0, 50.0) > 50);
        assert_eq!(ink(&end, 0.0, 26.0) + ink(&end, 50.0, 100.0), 0);
        let mid = figure(vec![label(Anchor::Middle)])
            .raster(2.0)
            .expect("raster");
        assert!(ink(&mid, 38.0, 62.0) > 50);
        assert_eq!(ink(&mid, 0.0, 38.0) + ink(&mid, 62.0, 100.0), 0);
        // Nothing above the cap height or below the descender line.
        let rows = |pix: &Pixmap, y0: u32, y1: u32| {
            (0..200)
                .flat_map(|x| (y0..y1).map(move |y| (x, y)))
                .filter(|&(x, y)| pix.pixel(x, y).is_some_and(|p| p.red() < 128))
                .count()
        };
        assert_eq!(rows(&start, 0, 2 * 23) + rows(&start, 2 * 32, 100), 0);
        let disc = figure(vec![Mark::Obstacle {
            c: (50.0, 25.0),
            r: 10.0,
        }])
        .raster(2.0)
        .expect("raster");
        let (r, g, b) = at(&disc, 2.0, 50.0, 25.0);
        assert!(
            r > 230 && (180..215).contains(&g) && (180..215).contains(&b),
            "{r} {g} {b}"
        );
        assert_eq!(at(&disc, 2.0, 50.0, 45.0), (255, 255, 255));
    }
}
