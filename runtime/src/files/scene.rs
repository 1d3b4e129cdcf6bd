//! The scene file (RON): the surfaces the end-effector can touch and the obstacles on the
//! ground, some unknown until the robot's sensors see them. Plain data as a user writes it, and
//! its validation; bad files get located diagnostics. See `docs/scene-format.md`.

// Reads what a user or a robot wrote: no index or slice that could be out of range or off a
// character boundary.
#![cfg_attr(not(test), deny(clippy::indexing_slicing, clippy::string_slice))]

use nalgebra::Vector3;
use serde::Deserialize;
use wmm_lang::{Diagnostic, Span};

use super::ron::{locate, ron_options};

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename = "Scene")]
pub struct Scene {
    #[serde(default)]
    pub surfaces: Vec<Surface>,
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
    /// Signals the built-in backends publish on a script: `("NAME", VALUE, AT_S)`, the signal
    /// takes VALUE from AT_S s of mission time on (0 before its first step). A robot over the
    /// protocol publishes its own; the script is the simulators'.
    #[serde(default)]
    pub signals: Vec<ScriptedSignal>,
}

/// One step of a scripted signal: `("deadman", 0.0, 2.5)` sets `deadman` to 0 from 2.5 s on.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct ScriptedSignal(pub String, pub f64, pub f64);

impl Scene {
    /// The scripted value of signal `name` at mission time `t` ([`scripted_value`]).
    pub fn signal_at(&self, name: &str, t: f64) -> Option<f64> {
        scripted_value(&self.signals, name, t)
    }
}

/// The value of signal `name` at time `t` under the script `steps`: `None` if they do not
/// script it, 0 before its first step.
pub fn scripted_value(steps: &[ScriptedSignal], name: &str, t: f64) -> Option<f64> {
    let mut named = steps.iter().filter(|s| s.0 == name).peekable();
    named.peek()?;
    Some(
        named
            .filter(|s| s.2 <= t + 1e-9)
            .max_by(|a, b| a.2.total_cmp(&b.2))
            .map_or(0.0, |s| s.1),
    )
}

/// A planar board: a rectangle through `point` with outward `normal`, `width` along the
/// horizontal tangent n × z (or x when the board is horizontal), `height` along the other
/// tangent, centred on `point`. World frame, SI units.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename = "Surface")]
pub struct Surface {
    pub name: String,
    pub point: (f64, f64, f64),
    pub normal: (f64, f64, f64),
    pub width: f64,
    pub height: f64,
    /// Contact stiffness, N/m, > 0.
    pub stiffness: f64,
    /// Contact damping, N·s/m, ≥ 0.
    #[serde(default)]
    pub damping: f64,
    /// Coefficient of restitution e in [0, 1].
    pub restitution: f64,
    /// Coulomb friction coefficient, ≥ 0.
    #[serde(default)]
    pub friction: f64,
}

/// An obstacle on the ground: a circle (radius 0 for a point).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename = "Obstacle")]
pub struct Obstacle {
    pub name: String,
    /// (x, y), m.
    pub position: (f64, f64),
    #[serde(default)]
    pub radius: f64,
    /// Height above the ground, m (optional, default 0): the arm's links keep clear of the
    /// cylinder of this radius and height.
    #[serde(default)]
    pub height: f64,
    /// When the robot knows of it.
    #[serde(default)]
    pub detect: Detect,
}

/// When an obstacle becomes known to the controller (unknown at planning time otherwise).
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
pub enum Detect {
    /// From the start.
    #[default]
    Always,
    /// Once it is within this distance of the platform's footprint, m.
    InRange(f64),
    /// From this time on, s.
    After(f64),
}

impl Scene {
    pub fn surface(&self, name: &str) -> Option<&Surface> {
        self.surfaces.iter().find(|s| s.name == name)
    }
}

impl Surface {
    /// The outward normal, unit.
    pub fn unit_normal(&self) -> Vector3<f64> {
        Vector3::new(self.normal.0, self.normal.1, self.normal.2).normalize()
    }

    /// The horizontal tangent n × z, unit (x when the board is horizontal): the direction of
    /// its width.
    pub fn tangent(&self) -> Vector3<f64> {
        let h = self.unit_normal().cross(&Vector3::z());
        if h.norm() > 1e-9 {
            h.normalize()
        } else {
            Vector3::x()
        }
    }

    /// The part of the board between the ground and `top` (m), seen from above: the signed
    /// horizontal distance from `centre` (x, y) to it (negative inside), the unit direction
    /// from it to `centre`. `None` when no part of the board is that low. The rectangle is
    /// clipped to 0 ≤ z ≤ top and projected on the ground: a convex polygon (a segment for a
    /// vertical board). Allocates nothing.
    // The polygon's vertices live in arrays of 8: a quadrilateral clipped by two planes has at
    // most 6, and every index is below the count so far.
    #[allow(clippy::indexing_slicing)]
    pub fn ground_clearance(&self, centre: [f64; 2], top: f64) -> Option<(f64, [f64; 2])> {
        let n = self.unit_normal();
        let t = self.tangent();
        let v = n.cross(&t);
        let c = Vector3::new(self.point.0, self.point.1, self.point.2);
        let (hw, hh) = (self.width / 2.0, self.height / 2.0);
        let corners = [
            c + t * hw + v * hh,
            c - t * hw + v * hh,
            c - t * hw - v * hh,
            c + t * hw - v * hh,
        ];
        // Sutherland–Hodgman against z ≤ top, then z ≥ 0.
        let mut a = [Vector3::zeros(); 8];
        let mut b = [Vector3::zeros(); 8];
        a[..4].copy_from_slice(&corners);
        let mut na = 4;
        for (keep, level) in [(-1.0, top), (1.0, 0.0)] {
            let inside = |p: &Vector3<f64>| keep * (p.z - level) >= 0.0;
            let mut nb = 0;
            for i in 0..na {
                let (p, q) = (a[i], a[(i + 1) % na]);
                if inside(&p) {
                    b[nb] = p;
                    nb += 1;
                }
                if inside(&p) != inside(&q) {
                    let f = (level - p.z) / (q.z - p.z);
                    b[nb] = p + (q - p) * f;
                    nb += 1;
                }
            }
            a[..nb].copy_from_slice(&b[..nb]);
            na = nb;
            if na == 0 {
                return None;
            }
        }
        // The distance to the polygon's edges on the ground; inside if on the inner side of
        // every edge (a degenerate polygon has no inside).
        let (px, py) = (centre[0], centre[1]);
        let mut best = (f64::INFINITY, [1.0, 0.0]);
        let mut area = 0.0;
        for i in 0..na {
            let (p, q) = (a[i], a[(i + 1) % na]);
            area += p.x * q.y - q.x * p.y;
        }
        let mut inside = area.abs() > 1e-12;
        for i in 0..na {
            let (p, q) = (a[i], a[(i + 1) % na]);
            let (ex, ey) = (q.x - p.x, q.y - p.y);
            let len2 = ex * ex + ey * ey;
            let f = if len2 > 0.0 {
                (((px - p.x) * ex + (py - p.y) * ey) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (dx, dy) = (px - (p.x + ex * f), py - (p.y + ey * f));
            let d = dx.hypot(dy);
            if d < best.0 {
                best = (
                    d,
                    if d > 0.0 {
                        [dx / d, dy / d]
                    } else {
                        [1.0, 0.0]
                    },
                );
            }
            if (ex * (py - p.y) - ey * (px - p.x)) * area.signum() < 0.0 {
                inside = false;
            }
        }
        if inside {
            best = (-best.0, [-best.1[0], -best.1[1]]);
        }
        Some(best)
    }

    /// Whether a point's projection on the board's plane falls within its rectangle.
    pub fn contains_projection(&self, p: &Vector3<f64>) -> bool {
        let n = self.unit_normal();
        let t = self.tangent();
        let v = n.cross(&t);
        let d = p - Vector3::new(self.point.0, self.point.1, self.point.2);
        d.dot(&t).abs() <= self.width / 2.0 && d.dot(&v).abs() <= self.height / 2.0
    }

    /// The signed distance of `p` from the board's plane (positive on the normal's side).
    pub fn signed_distance(&self, p: &Vector3<f64>) -> f64 {
        (p - Vector3::new(self.point.0, self.point.1, self.point.2)).dot(&self.unit_normal())
    }

    /// How deep `p` is into the board (m), when it is behind the plane and within the
    /// board's width and height.
    pub fn penetration(&self, p: &Vector3<f64>) -> Option<f64> {
        let depth = -self.signed_distance(p);
        (depth > 0.0 && self.contains_projection(p)).then_some(depth)
    }
}

/// Reads and validates a scene file's text; every problem is returned.
pub fn load(src: &str) -> Result<Scene, Vec<Diagnostic>> {
    let scene: Scene = ron_options()
        .from_str(&crate::files::ron::without_bom(src))
        .map_err(|e| vec![crate::files::codes::scene::syntax(src, &e)])?;
    let mut out = Vec::new();
    let mut bad = |what: String, at: Span, help: &str| {
        out.push(crate::files::codes::scene::value(
            what,
            at,
            help.to_string(),
        ));
    };
    // Every number finite and within ±1e9 (`files::sane`): "finite" below means both.
    let finite = |xs: &[f64]| xs.iter().all(|&x| super::sane(x));
    let one = |x: f64| super::sane(x);
    let mut names: std::collections::HashSet<&str> = std::collections::HashSet::new();
    // Entries are located in order: the n-th entry named X at the n-th `"X"` of the file.
    let mut cursor = 0;
    let mut entry = |name: &str| {
        let needle = format!("\"{name}\"");
        match src.get(cursor..).unwrap_or_default().find(&needle) {
            Some(k) => {
                let at = cursor + k;
                cursor = at + needle.len();
                Span::new(at, at + needle.len())
            }
            None => locate(src, &needle),
        }
    };
    for s in &scene.surfaces {
        let at = entry(&s.name);
        if !names.insert(&s.name) {
            bad(
                format!("the name `{}` is used twice", s.name),
                at,
                "surfaces and obstacles have unique names",
            );
        }
        let (p, n) = (s.point, s.normal);
        if !finite(&[p.0, p.1, p.2, n.0, n.1, n.2, s.width, s.height]) {
            bad(
                format!(
                    "the surface `{}` has a value that is not finite (within ±1e9)",
                    s.name
                ),
                at,
                "every number must be finite, within ±1e9 (SI units)",
            );
        }
        if (n.0 * n.0 + n.1 * n.1 + n.2 * n.2).sqrt() < 1e-9 {
            bad(
                format!("the normal of `{}` is zero", s.name),
                at,
                "give the outward normal, e.g. `normal: (-1.0, 0.0, 0.0)`; it is normalised",
            );
        }
        if !(s.width > 0.0 && s.height > 0.0) {
            bad(
                format!(
                    "the surface `{}` must have a positive width and height",
                    s.name
                ),
                at,
                "give its extent in m",
            );
        }
        if !(s.stiffness > 0.0 && one(s.stiffness)) {
            bad(
                format!(
                    "the stiffness of `{}` must be positive, at most 1e9 N/m",
                    s.name
                ),
                at,
                "give it in N/m, e.g. `stiffness: 5000.0`",
            );
        }
        if !(s.damping >= 0.0 && one(s.damping) && s.friction >= 0.0 && one(s.friction)) {
            bad(
                format!(
                    "the damping and friction of `{}` must be zero or more (at most 1e9)",
                    s.name
                ),
                at,
                "damping in N·s/m, friction a coefficient",
            );
        }
        if !(0.0..=1.0).contains(&s.restitution) {
            bad(
                format!(
                    "the restitution of `{}` must be in [0, 1], not {}",
                    s.name, s.restitution
                ),
                at,
                "0: no rebound, 1: a perfectly elastic impact",
            );
        }
    }
    for o in &scene.obstacles {
        let at = entry(&o.name);
        if !names.insert(&o.name) {
            bad(
                format!("the name `{}` is used twice", o.name),
                at,
                "surfaces and obstacles have unique names",
            );
        }
        if !(finite(&[o.position.0, o.position.1])
            && o.radius >= 0.0
            && one(o.radius)
            && o.height >= 0.0
            && one(o.height))
        {
            bad(
                format!(
                    "the obstacle `{}` needs a finite position, and a radius and height ≥ 0 (within ±1e9 m)",
                    o.name
                ),
                at,
                "position (x, y), radius and height in m",
            );
        }
        match o.detect {
            Detect::InRange(r) if !(r > 0.0 && one(r)) => bad(
                format!("the detection range of `{}` must be positive", o.name),
                at,
                "give the sensor range in m, e.g. `detect: InRange(1.0)`",
            ),
            Detect::After(t) if !(t >= 0.0 && one(t)) => bad(
                format!("the detection time of `{}` must be zero or more", o.name),
                at,
                "give the time in s, e.g. `detect: After(4.0)`",
            ),
            _ => {}
        }
    }
    for s in &scene.signals {
        if s.0.is_empty() || !(one(s.1) && s.2 >= 0.0 && one(s.2)) {
            bad(
                format!(
                    "the scripted signal `{}` needs a name, a finite value and a time ≥ 0 (within ±1e9)",
                    s.0
                ),
                locate(src, "signals:"),
                "write `(\"NAME\", VALUE, AT_S)`, e.g. `(\"deadman\", 0.0, 2.5)`: 0 from 2.5 s on",
            );
        }
    }
    if out.is_empty() { Ok(scene) } else { Err(out) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loads_a_board_and_obstacles() {
        let src = r#"Scene(
            surfaces: [Surface(name: "board", point: (2.0, 0.0, 0.3), normal: (-1.0, 0.0, 0.0),
                               width: 2.0, height: 1.0, stiffness: 5000.0, restitution: 0.3)],
            obstacles: [Obstacle(name: "crate", position: (1.0, 0.5), radius: 0.2,
                                 detect: InRange(1.0))],
        )"#;
        let s = load(src).expect("valid");
        assert_eq!(s.surface("board").map(|b| b.restitution), Some(0.3));
        assert_eq!(s.obstacles[0].detect, Detect::InRange(1.0));
    }

    #[test]
    fn scripted_signals_step_at_their_times() {
        let src =
            r#"Scene(signals: [("deadman", 1.0, 0.0), ("deadman", 0.0, 2.5), ("door", 3.0, 1.0)])"#;
        let s = load(src).expect("valid");
        assert_eq!(s.signal_at("deadman", 0.0), Some(1.0));
        assert_eq!(s.signal_at("deadman", 2.49), Some(1.0));
        assert_eq!(s.signal_at("deadman", 2.5), Some(0.0));
        assert_eq!(s.signal_at("door", 0.5), Some(0.0));
        assert_eq!(s.signal_at("door", 1.0), Some(3.0));
        assert_eq!(s.signal_at("other", 1.0), None);
        let bad = load(r#"Scene(signals: [("x", 1.0, -1.0)])"#).expect_err("negative time");
        assert!(bad[0].message.contains("`x`"), "{:?}", bad[0]);
    }

    #[test]
    fn reports_bad_values_with_their_entry() {
        let src = r#"Scene(surfaces: [Surface(name: "b", point: (0.0, 0.0, 0.0),
            normal: (0.0, 0.0, 0.0), width: 1.0, height: 1.0, stiffness: 1.0, restitution: 1.5)])"#;
        let d = load(src).expect_err("invalid");
        assert_eq!(d.len(), 2, "{d:?}");
        assert!(
            d.iter()
                .all(|d| d.labels[0].span.start == src.find("\"b\"").unwrap_or(0))
        );
    }
}
