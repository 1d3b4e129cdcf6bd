//! Collision checks of the robot against its scene and itself, for the simulator and the ideal
//! robot at every integration step (docs/scene-format.md "Collisions"). The geometry is the
//! obstacle potentials': the platform's footprint (a circle, from the ground to the arm's
//! mount), each arm link a capsule of the robot file's `link_radius` around the segment between
//! consecutive joint origins (the last one to the tool point), every obstacle a vertical
//! cylinder and every board a rectangle. Obstacles count whether the controller knows of them
//! or not. Not checked: the tool's link against the boards (contact is what it is for; up to
//! where the other links meet it: the wrist); the
//! other links against a board the tool presses count beyond the board's give there (the
//! tool's penetration: the contact model is a compliant surface).

use nalgebra::{Isometry3, Vector3};

use crate::{
    files::scene::{Scene, Surface},
    model::Wmm,
};

/// How deep a penetration must be to count, m: below the solver's and the contact model's own
/// noise.
pub const TOLERANCE_M: f64 = 1e-4;

/// Points sampled along each link for the checks against obstacles, boards and the platform.
const SAMPLES: usize = 9;

/// A board counts within this depth behind its plane (m): it has no thickness in the scene,
/// and a link far behind it (on the other side of a wall) is not in it.
use crate::control::reactive::potentials::BOARD_DEPTH_M;

/// Two bodies that overlap: which, where (world, m) and how deep (m).
#[derive(Debug, Clone, PartialEq)]
pub struct Collision {
    pub a: String,
    pub b: String,
    pub at: [f64; 3],
    pub depth: f64,
}

impl std::fmt::Display for Collision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "collision: {} with {} at ({:.3} m, {:.3} m, {:.3} m), {:.1} mm deep",
            self.a,
            self.b,
            self.at[0],
            self.at[1],
            self.at[2],
            self.depth * 1e3
        )
    }
}

/// One of the bodies a collision is between.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Body {
    Platform,
    /// Arm link k (from node k to node k + 1 of the chain).
    Link(usize),
    Obstacle(usize),
    Board(usize),
}

/// The scene's bodies, read once, and the frames' buffer.
#[derive(Debug, Clone)]
pub struct Checker {
    /// (x, y, radius, height), name.
    obstacles: Vec<([f64; 4], String)>,
    boards: Vec<Surface>,
    frames: Vec<Isometry3<f64>>,
    /// Each link's name: `arm link to `j1`` (from the arm's base) … `the tool's link`.
    links: Vec<String>,
    /// Pairs of the robot's own bodies that overlap at home: not checked.
    at_home: Vec<(Body, Body)>,
}

impl Checker {
    pub fn new(model: &Wmm, scene: Option<&Scene>) -> Self {
        let obstacles = scene.map_or(Vec::new(), |s| {
            s.obstacles
                .iter()
                .map(|o| {
                    (
                        [o.position.0, o.position.1, o.radius, o.height],
                        o.name.clone(),
                    )
                })
                .collect()
        });
        let nc = model.n_chain();
        let links = (0..=nc)
            .map(|k| match model.arm.joints.get(k) {
                Some(j) => format!("arm link to `{}`", j.name),
                None => "the tool's link".to_string(),
            })
            .collect();
        let mut checker = Checker {
            obstacles,
            boards: scene.map_or(Vec::new(), |s| s.surfaces.clone()),
            frames: vec![Isometry3::identity(); model.n_frames()],
            links,
            at_home: Vec::new(),
        };
        // The robot's own bodies that touch at home (fat collision shapes of a real robot, a
        // link inside the platform's volume by design) are not a collision: the pairs are
        // left out, as a planner's "disabled at the default configuration" pairs are.
        let mut at_home = Vec::new();
        checker.scan(model, &model.home, &[], &mut |depth, _, a, b| {
            let own = |x: Body| matches!(x, Body::Link(_) | Body::Platform);
            if depth > TOLERANCE_M && own(a) && own(b) && !at_home.contains(&(a, b)) {
                at_home.push((a, b));
            }
        });
        checker.at_home = at_home;
        checker
    }

    /// The pairs of the robot's own bodies left out because they touch at home, named.
    pub fn touching_at_home(&self) -> Vec<(String, String)> {
        self.at_home
            .iter()
            .map(|&(a, b)| (self.name(a), self.name(b)))
            .collect()
    }

    fn name(&self, b: Body) -> String {
        match b {
            Body::Platform => "the platform".to_string(),
            Body::Board(j) => format!("board `{}`", self.boards[j].name),
            Body::Obstacle(i) => format!("obstacle `{}`", self.obstacles[i].1),
            Body::Link(k) => self.links[k].clone(),
        }
    }

    /// The deepest collision at q, if any deeper than [`TOLERANCE_M`]. Allocates only to name
    /// what it found.
    pub fn check(&mut self, model: &Wmm, q: &[f64]) -> Option<Collision> {
        let mut worst: Option<(f64, [f64; 3], Body, Body)> = None;
        let skip = std::mem::take(&mut self.at_home);
        self.scan(
            model,
            q,
            &skip,
            &mut |depth: f64, at: Vector3<f64>, a: Body, b: Body| {
                if depth > TOLERANCE_M && worst.is_none_or(|w| depth > w.0) {
                    worst = Some((depth, [at.x, at.y, at.z], a, b));
                }
            },
        );
        self.at_home = skip;
        let (depth, at, a, b) = worst?;
        Some(Collision {
            a: self.name(a),
            b: self.name(b),
            at,
            depth,
        })
    }

    /// Every overlap at q as (depth, where, a, b) to `note`, but the pairs in `skip`.
    fn scan(
        &mut self,
        model: &Wmm,
        q: &[f64],
        skip: &[(Body, Body)],
        note: &mut dyn FnMut(f64, Vector3<f64>, Body, Body),
    ) {
        model.frames(q, &mut self.frames);
        let mut note = |depth: f64, at: Vector3<f64>, a: Body, b: Body| {
            if !skip.contains(&(a, b)) {
                note(depth, at, a, b);
            }
        };
        let [x, y, theta] = model.planar_pose(q);
        let (centre, _) = model.footprint.centre_in_world(x, y, theta);
        let radius = model.footprint.radius();
        let top = self.frames[1].translation.vector.z;
        // The footprint against the obstacles and the vertical boards reaching below the top.
        for (i, (o, _)) in self.obstacles.iter().enumerate() {
            let (dx, dy) = (centre[0] - o[0], centre[1] - o[1]);
            let rho = dx.hypot(dy);
            let depth = radius + o[2] - rho;
            let dir = if rho > 0.0 {
                [dx / rho, dy / rho]
            } else {
                [1.0, 0.0]
            };
            let at = Vector3::new(
                centre[0] - dir[0] * radius,
                centre[1] - dir[1] * radius,
                0.0,
            );
            note(depth, at, Body::Platform, Body::Obstacle(i));
        }
        for (j, s) in self.boards.iter().enumerate() {
            if let Some((d, dir)) = s.ground_clearance(centre, top) {
                let at = Vector3::new(
                    centre[0] - dir[0] * radius,
                    centre[1] - dir[1] * radius,
                    0.0,
                );
                note(radius - d, at, Body::Platform, Body::Board(j));
            }
        }
        // The arm's links: from the arm's base through every joint origin to the tool.
        let nc = model.n_chain();
        let radii = &model.collision;
        let point = |frames: &[Isometry3<f64>], m: usize| frames[1 + m].translation.vector;
        let fp = Vector3::new(centre[0], centre[1], 0.0);
        for k in 0..=nc {
            let r = radii.radius(k);
            let (p0, p1) = (point(&self.frames, k), point(&self.frames, k + 1));
            let at = |s: usize| p0 + (p1 - p0) * (s as f64 / (SAMPLES - 1) as f64);
            // The link's bounding sphere: what is farther than its reach is skipped.
            let (mid, reach) = ((p0 + p1) / 2.0, (p1 - p0).norm() / 2.0 + r);
            for (i, (o, _)) in self.obstacles.iter().enumerate() {
                let (d, _) = crate::control::reactive::potentials::cylinder_distance(&mid, *o);
                if d > reach {
                    continue;
                }
                for s in 0..SAMPLES {
                    let p = at(s);
                    let (d, _) = crate::control::reactive::potentials::cylinder_distance(&p, *o);
                    note(r - d, p, Body::Link(k), Body::Obstacle(i));
                }
            }
            // Below the platform's top inside its footprint (not the first link, which stands
            // on it).
            if k > 0 && mid.z - reach < top {
                for s in 0..SAMPLES {
                    let p = at(s);
                    let horizontal = (p - fp).xy().norm();
                    let depth = (radius + r - horizontal).min(top - r - p.z);
                    note(depth, p, Body::Link(k), Body::Platform);
                }
            }
            // The boards, but for the tool's link (contact is what it is for).
            if k == nc {
                continue;
            }
            let (wrist, tool) = (point(&self.frames, nc), point(&self.frames, nc + 1));
            for (j, b) in self.boards.iter().enumerate() {
                // Wholly in front of it beyond the radius, or wholly deeper than a board: no
                // contact and no crossing.
                let sd_mid = b.signed_distance(&mid);
                if sd_mid - reach > 0.0 || sd_mid + reach < -BOARD_DEPTH_M {
                    continue;
                }
                // The board is compliant: where the tool presses it, it gives by the tool's
                // penetration, and a link within that is on the pushed-in surface.
                let give = if b.contains_projection(&tool) {
                    (-b.signed_distance(&tool)).max(0.0)
                } else {
                    0.0
                };
                let mut note = |depth: f64, at: Vector3<f64>| {
                    note(depth - give, at, Body::Link(k), Body::Board(j))
                };
                let mut prev: Option<(f64, Vector3<f64>)> = None;
                for s in 0..SAMPLES {
                    let p = at(s);
                    // Where a link meets the tool's link (the wrist), it is the tool's.
                    if (p - wrist).norm() < 1e-9 {
                        prev = None;
                        continue;
                    }
                    let sd = b.signed_distance(&p);
                    if b.contains_projection(&p) && sd > -BOARD_DEPTH_M {
                        note(r - sd, p);
                    }
                    // A link passing through the board between two samples.
                    if let Some((sd0, q0)) = prev
                        && sd0 * sd < 0.0
                    {
                        let c = q0 + (p - q0) * (sd0 / (sd0 - sd));
                        if b.contains_projection(&c) {
                            note(r + sd0.abs().min(sd.abs()), c);
                        }
                    }
                    prev = Some((sd, p));
                }
            }
        }
        // Self-collision: non-adjacent links (more than their radii of chain between them).
        if radii.max_radius() > 0.0 {
            let seg = |m: usize| (point(&self.frames, m), point(&self.frames, m + 1));
            for i in 0..=nc {
                let mut between = 0.0;
                for j in i + 1..=nc {
                    if j > i + 1 {
                        let (a, b) = seg(j - 1);
                        between += (b - a).norm();
                    }
                    let r = radii.radius(i) + radii.radius(j);
                    if r <= 0.0 || j < i + 2 || between <= r {
                        continue;
                    }
                    let ((a0, a1), (b0, b1)) = (seg(i), seg(j));
                    let (d, at) = segment_distance(&a0, &a1, &b0, &b1);
                    note(r - d, at, Body::Link(i), Body::Link(j));
                }
            }
        }
    }
}

/// The distance between segments [a0, a1] and [b0, b1] and the midpoint of their closest
/// points (Ericson, Real-Time Collision Detection, §5.1.9).
fn segment_distance(
    a0: &Vector3<f64>,
    a1: &Vector3<f64>,
    b0: &Vector3<f64>,
    b1: &Vector3<f64>,
) -> (f64, Vector3<f64>) {
    let (d1, d2, r) = (a1 - a0, b1 - b0, a0 - b0);
    let (a, e, f) = (d1.dot(&d1), d2.dot(&d2), d2.dot(&r));
    let (s, t) = if a <= 1e-18 && e <= 1e-18 {
        (0.0, 0.0)
    } else if a <= 1e-18 {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e <= 1e-18 {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            let mut s = if denom > 1e-18 {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    let (pa, pb) = (a0 + d1 * s, b0 + d2 * t);
    ((pa - pb).norm(), (pa + pb) / 2.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_distances_match_the_geometry() {
        let v = |x: f64, y: f64, z: f64| Vector3::new(x, y, z);
        // Crossing at right angles 0.3 apart.
        let (d, at) = segment_distance(
            &v(-1.0, 0.0, 0.0),
            &v(1.0, 0.0, 0.0),
            &v(0.0, -1.0, 0.3),
            &v(0.0, 1.0, 0.3),
        );
        assert!((d - 0.3).abs() < 1e-15 && (at - v(0.0, 0.0, 0.15)).norm() < 1e-15);
        // Parallel, offset along their length: end to end.
        let (d, _) = segment_distance(
            &v(0.0, 0.0, 0.0),
            &v(1.0, 0.0, 0.0),
            &v(2.0, 0.5, 0.0),
            &v(3.0, 0.5, 0.0),
        );
        assert!((d - 1.0f64.hypot(0.5)).abs() < 1e-15);
        // A point against a segment.
        let (d, _) = segment_distance(
            &v(0.5, 1.0, 0.0),
            &v(0.5, 1.0, 0.0),
            &v(0.0, 0.0, 0.0),
            &v(1.0, 0.0, 0.0),
        );
        assert!((d - 1.0).abs() < 1e-15);
    }
}
