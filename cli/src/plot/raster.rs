//! A figure rasterised (tiny-skia, anti-aliased) with labels in a built-in 8 × 8 bitmap font,
//! so that no system font is needed, and encoded as PNG.

use tiny_skia::{FillRule, Paint, PathBuilder, Pixmap, Rect, Stroke, Transform};

use super::figure::{Anchor, Figure, Mark};

/// `#rrggbb` as bytes (black if malformed: every colour here is a constant).
pub(super) fn rgb(color: &str) -> (u8, u8, u8) {
    let hex = |i: usize| {
        color
            .get(i..i + 2)
            .and_then(|h| u8::from_str_radix(h, 16).ok())
            .unwrap_or(0)
    };
    (hex(1), hex(3), hex(5))
}

/// An anti-aliased paint of `#rrggbb` at `alpha`.
pub(super) fn paint(color: &str, alpha: u8) -> Paint<'static> {
    let (r, g, b) = rgb(color);
    let mut p = Paint::default();
    p.set_color_rgba8(r, g, b, alpha);
    p.anti_alias = true;
    p
}

/// The 8 × 8 glyph of `c` (rows top down, bit 0 leftmost); `?` for what the font lacks.
pub(super) fn glyph(c: char) -> [u8; 8] {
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
pub(super) fn text_width(text: &str, size: f64) -> f64 {
    text.chars().count() as f64 * cell(size)
}

pub(super) fn cell(size: f64) -> f64 {
    size * 0.6
}

impl Figure {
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
pub(super) fn draw_text(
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
