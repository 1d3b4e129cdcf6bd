//! A figure as an SVG document.

use std::fmt::Write as _;

use super::figure::{Anchor, Figure, Mark};

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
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
}
