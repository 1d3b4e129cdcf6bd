//! The platform's stability and grip, where the paper's §5 points: what the ground must supply
//! for a motion, how it shares among the wheels, and how far the robot is from tipping over or
//! sliding.
//!
//! The ground reaction is the whole robot's rate of change of momentum less its weight and
//! any force the tool meets ([`ground_reaction`], from [`Tree::base_wrench`]): its vertical
//! force and its moments about horizontal axes are the normal loads' (the wheels' tangential
//! forces act in the ground plane and have no moment about a horizontal axis through it).
//!
//! Tip-over margin: the signed distance, m, from the zero-moment point (the point of the ground
//! about which the reaction has no horizontal moment) to the edges of the support polygon (the
//! convex hull of the wheels' contact points and the platform's other points of support),
//! positive inside. On flat ground the robot stays on its wheels exactly while the ZMP is in
//! the support polygon: at an edge the loads of the wheels behind it reach zero, past it they
//! would have to pull. The distance is in metres, as a mission's threshold is written, and it
//! needs no more than the reaction; the force-angle measure (Papadopoulos and Rey) also weighs
//! the height of the centre of mass against uneven ground, which this model does not have.
//!
//! Normal loads: the minimum-norm loads that give the reaction's vertical force and moments (on
//! three wheels the only ones; on more the distribution is statically indeterminate and depends
//! on the suspension, which the model does not have). The wheels' tangential forces are the
//! constraint reactions λ of eq. (25) ([`wheel_reactions`]), each wheel's rows' ground-plane
//! parts (unit directions) weighted by its λ. Slip margin 1 − |f_t| / (μ N) for a wheel whose
//! friction coefficient the robot file gives: 1 with no tangential force, 0 at the edge of the
//! friction cone, negative outside it; −∞ for a wheel the ground no longer presses (N ≤ 0).

use nalgebra::{DMatrix, DVector, Vector2, Vector3};

use super::{Composite, Tree, wheel_reactions};
use crate::model::Wmm;

/// The ground's reaction on the robot, in the world frame, its moment about the world origin
/// (on the ground).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundReaction {
    pub force: Vector3<f64>,
    pub moment: Vector3<f64>,
}

/// The ground's reaction for the motion (q, q̇, q̈) of the whole robot's `tree`
/// ([`Tree::whole`]), with `tool_force` the force the tool exerts on the environment (world,
/// N; the environment pushes back with its opposite at the tool).
pub fn ground_reaction(
    model: &Wmm,
    tree: &Tree,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    tool_force: &Vector3<f64>,
) -> GroundReaction {
    let (moment, force) = tree.base_wrench(
        &tree.gather(q),
        &tree.gather_rates(qd),
        &tree.gather_rates(qdd),
    );
    // Σ external = ḣ: ground + weight + (−f_c at the tool) = ḣ, and the base wrench is ḣ less
    // the weight.
    let tool = model.ee_pose(q).translation.vector;
    GroundReaction {
        force: force + tool_force,
        moment: moment + tool.cross(tool_force),
    }
}

/// The points the robot stands on, in the world's ground plane: each wheel's contact point
/// below its centre (file order; a castor's trails its steering axis), then the platform's
/// other points of support.
pub fn contact_points(model: &Wmm, tree: &Tree, q: &[f64]) -> Vec<Vector2<f64>> {
    let poses = tree.poses(&tree.gather(q));
    let mut out: Vec<Vector2<f64>> = (0..model.wheels.len())
        .map(|i| {
            let p = poses[tree.index_of(model.spin_index() + i)]
                .translation
                .vector;
            Vector2::new(p.x, p.y)
        })
        .collect();
    let [x, y, theta] = model.planar_pose(q);
    let (s, c) = theta.sin_cos();
    out.extend(
        model
            .ground
            .support
            .iter()
            .map(|&[px, py]| Vector2::new(x + c * px - s * py, y + s * px + c * py)),
    );
    out
}

/// The zero-moment point: where on the ground the reaction has no horizontal moment. `None`
/// when the ground does not press the robot up (its vertical force is not positive).
pub fn zmp(r: &GroundReaction) -> Option<Vector2<f64>> {
    (r.force.z > 0.0).then(|| Vector2::new(-r.moment.y / r.force.z, r.moment.x / r.force.z))
}

/// The minimum-norm normal loads N (N, one per point) with Σ N = F_z and Σ N (y, −x) = (M_x,
/// M_y): exact when the points span the plane, the least-squares fit otherwise.
pub fn normal_loads(r: &GroundReaction, points: &[Vector2<f64>]) -> DVector<f64> {
    let k = points.len();
    let mut g = DMatrix::zeros(3, k);
    for (i, p) in points.iter().enumerate() {
        g[(0, i)] = 1.0;
        g[(1, i)] = p.y;
        g[(2, i)] = -p.x;
    }
    let b = Vector3::new(r.force.z, r.moment.x, r.moment.y);
    g.svd(true, true)
        .solve(&DVector::from_column_slice(b.as_slice()), 1e-12)
        .unwrap_or_else(|_| DVector::zeros(k))
}

/// The convex hull of `points`, counter-clockwise, without collinear points (Andrew's monotone
/// chain): fewer than three vertices when the points are all on a line.
pub fn support_polygon(points: &[Vector2<f64>]) -> Vec<Vector2<f64>> {
    let mut p: Vec<Vector2<f64>> = points.to_vec();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    p.dedup_by(|a, b| (*a - *b).norm() < 1e-12);
    if p.len() < 3 {
        return p;
    }
    let cross = |o: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>| {
        (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
    };
    let mut hull: Vec<Vector2<f64>> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &Vector2<f64>>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for x in iter {
            while hull.len() >= start + 2
                && cross(&hull[hull.len() - 2], &hull[hull.len() - 1], x) <= 1e-12
            {
                hull.pop();
            }
            hull.push(*x);
        }
        hull.pop();
    }
    hull
}

/// Whether the robot's contact points at home span a support polygon (three not on a line):
/// whether it has a tip-over margin at all (a castor's turning moves its point, never onto the
/// others' line).
pub fn has_support_polygon(model: &Wmm, tree: &Tree) -> bool {
    support_polygon(&contact_points(model, tree, &model.home)).len() >= 3
}

/// The tip-over margin of the robot at rest at q (its centre of mass's, m), `None` without a
/// support polygon; −∞ when the ground does not press it up.
pub fn margin_at_rest(model: &Wmm, tree: &Tree, q: &[f64]) -> Option<f64> {
    let still = vec![0.0; model.ndof()];
    let at_rest = support(model, tree, q, &still, &still, &Vector3::zeros());
    (support_polygon(&at_rest.points).len() >= 3).then_some(at_rest.tip)
}

/// The signed distance from `p` to the line through the edge a → b of a counter-clockwise
/// polygon, m: positive on its left (inside), negative beyond it.
fn beyond_edge(a: &Vector2<f64>, b: &Vector2<f64>, p: &Vector2<f64>) -> f64 {
    let e = b - a;
    (e.x * (p.y - a.y) - e.y * (p.x - a.x)) / e.norm()
}

/// The signed distance from `point` to the boundary of the convex `polygon` (counter-clockwise,
/// [`support_polygon`]), m: positive inside, negative outside. A polygon of fewer than three
/// vertices has no inside: minus the distance to it.
pub fn tip_margin(point: &Vector2<f64>, polygon: &[Vector2<f64>]) -> f64 {
    let segment = |a: &Vector2<f64>, b: &Vector2<f64>| {
        let ab = b - a;
        let t = if ab.norm_squared() > 0.0 {
            ((point - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (a + ab * t - point).norm()
    };
    match polygon.len() {
        0 => f64::NEG_INFINITY,
        1 => -(polygon[0] - point).norm(),
        2 => -segment(&polygon[0], &polygon[1]),
        n => {
            let edges = (0..n).map(|k| (&polygon[k], &polygon[(k + 1) % n]));
            // Inside: the distance to the nearest edge's line (each is nearer than its segment's
            // ends); outside: to the nearest point of the boundary.
            let inside = edges.clone().map(|(a, b)| beyond_edge(a, b, point));
            let nearest = inside.fold(f64::INFINITY, f64::min);
            if nearest >= 0.0 {
                nearest
            } else {
                -edges
                    .map(|(a, b)| segment(a, b))
                    .fold(f64::INFINITY, f64::min)
            }
        }
    }
}

/// What the tip-over margin needs at one instant: the ground reaction, the contact points, the
/// ZMP and the margin ([`support`]; part of [`Margins`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Support {
    pub reaction: GroundReaction,
    /// The contact points (world), the wheels' first ([`contact_points`]).
    pub points: Vec<Vector2<f64>>,
    pub zmp: Option<Vector2<f64>>,
    /// The ZMP's signed distance to the support polygon's edges, m (−∞ without a ZMP).
    pub tip: f64,
}

/// The ground reaction, contact points, ZMP and tip-over margin for the motion (q, u, u̇), the
/// tool exerting `tool_force` (world) on the environment: [`margins`] without the normal loads
/// and the wheels' forces.
pub fn support(
    model: &Wmm,
    tree: &Tree,
    q: &[f64],
    u: &[f64],
    udot: &[f64],
    tool_force: &Vector3<f64>,
) -> Support {
    let s = model.s(q);
    let qd = &s * DVector::from_column_slice(u);
    let qdd = &s * DVector::from_column_slice(udot) + model.s_dot_u(q, u);
    let reaction = ground_reaction(model, tree, q, qd.as_slice(), qdd.as_slice(), tool_force);
    let points = contact_points(model, tree, q);
    let zmp = zmp(&reaction);
    let tip = zmp.map_or(f64::NEG_INFINITY, |z| {
        tip_margin(&z, &support_polygon(&points))
    });
    Support {
        reaction,
        points,
        zmp,
        tip,
    }
}

/// Everything [`margins`] finds at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct Margins {
    pub reaction: GroundReaction,
    /// The contact points (world), the wheels' first ([`contact_points`]).
    pub points: Vec<Vector2<f64>>,
    /// The normal load on each point, N.
    pub normal: DVector<f64>,
    /// Each wheel's tangential force in the ground plane (world), N.
    pub tangential: Vec<Vector2<f64>>,
    /// Each wheel's slip margin (`None` without μ).
    pub slip: Vec<Option<f64>>,
    pub zmp: Option<Vector2<f64>>,
    /// The ZMP's signed distance to the support polygon's edges, m (−∞ without a ZMP).
    pub tip: f64,
}

impl Margins {
    /// The platform's slip margin: its wheels' smallest (`None` when no wheel has a μ).
    pub fn slip_margin(&self) -> Option<f64> {
        self.slip.iter().flatten().copied().reduce(f64::min)
    }
}

/// The ground reaction, normal loads, tangential forces, slip and tip-over margins for the
/// motion (q, u, u̇) under the actuators' torques Γ, the tool exerting `tool_force` (world) on
/// the environment.
pub fn margins(
    model: &Wmm,
    tree: &Tree,
    q: &[f64],
    u: &[f64],
    udot: &[f64],
    gamma: &[f64],
    tool_force: &Vector3<f64>,
) -> Margins {
    let Support {
        reaction,
        points,
        zmp,
        tip,
    } = support(model, tree, q, u, udot, tool_force);
    let normal = normal_loads(&reaction, &points);
    // Bᵀf_c over q (n values): the tool point's Jacobian's transpose times the force.
    let contact = model
        .op_jacobian(q, crate::model::Operational::Position)
        .transpose()
        * tool_force;
    let lambda = wheel_reactions(model, tree, q, u, udot, gamma, &contact);
    // λ's rows: a rolling row per wheel, then a no-skid row per wheel that has one (Swedish
    // wheels have none); the rows' ground-plane parts are unit directions.
    let d = model.d(q);
    let k = model.platform_index();
    let nw = model.wheels.len();
    let mut tangential = vec![Vector2::zeros(); nw];
    let mut skid_rows = nw..d.nrows();
    for (i, w) in model.wheels.iter().enumerate() {
        let mut rows = vec![i];
        if !matches!(w.kind, crate::model::WheelKind::Swedish { .. })
            && let Some(r) = skid_rows.next()
        {
            rows.push(r);
        }
        for r in rows {
            tangential[i] += Vector2::new(d[(r, k)], d[(r, k + 1)]) * lambda[r];
        }
    }
    let slip = (0..nw)
        .map(|i| {
            let mu = model.ground.mu.get(i).copied().flatten()?;
            let n = normal[i];
            Some(if n > 0.0 {
                1.0 - tangential[i].norm() / (mu * n)
            } else {
                f64::NEG_INFINITY
            })
        })
        .collect();
    Margins {
        reaction,
        points,
        normal,
        tangential,
        slip,
        zmp,
        tip,
    }
}

/// The whole robot's spatial inertia about the world origin, in world axes, at q (its tree's
/// bodies, payload included, at their poses).
pub fn whole_inertia(tree: &Tree, q: &[f64]) -> Composite {
    let poses = tree.poses(&tree.gather(q));
    let mut out = Composite {
        mass: 0.0,
        h: Vector3::zeros(),
        inertia: nalgebra::Matrix3::zeros(),
    };
    for (nd, pose) in tree.nodes.iter().zip(&poses) {
        let r = pose.rotation.to_rotation_matrix();
        out += Composite::of(&nd.body).in_parent(r.matrix(), &pose.translation.vector);
    }
    out
}

/// The moment of inertia of `body` (about the world origin, [`whole_inertia`]) about the line
/// through `p` along the unit `e`: its inertia about its centre of mass c is I_o less m
/// |c × e|² about e, and the parallel axis through `p` adds m |(c − p) × e|².
pub fn about_line(body: &Composite, p: &Vector3<f64>, e: &Vector3<f64>) -> f64 {
    let c = body.h / body.mass;
    (e.transpose() * body.inertia * e)[0] - body.mass * c.cross(e).norm_squared()
        + body.mass * (c - p).cross(e).norm_squared()
}

/// The step of [`Rocking`]'s integration, s.
const ROCKING_STEP_S: f64 = 1e-3;

/// The robot rocking about an edge of its support polygon, once the zero-moment point has
/// passed it: Housner's rocking block (1963), linearised about the ground. While the ZMP the
/// motion needs lies a distance δ beyond the edge, the ground can press only at the edge and
/// lacks the moment F_z δ that would hold the far wheels down: the robot turns about the edge,
/// I_e θ̈ = F_z δ + m g h θ (I_e the whole robot's inertia about the edge line, h its centre of
/// mass's height; the second term is its weight's moment growing as the centre of mass moves
/// over the edge). Back inside (δ < 0) the same equation brings it down; it lands without
/// rebound (θ = θ̇ = 0). The far wheels lift θ times their distance from the edge.
///
/// An impact or a velocity step moves the ZMP out for milliseconds and lifts nothing
/// measurable; a robot leaning out, or accelerating for long, lifts its wheels more and more.
/// The state is advanced once per check over the time since the last one, the ZMP held.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Rocking {
    /// The edge rocked about (its ends' indices in [`Support::points`]), while rocking.
    edge: Option<[usize; 2]>,
    theta: f64,
    omega: f64,
    /// How long the robot has been off its full support, s.
    pub duration: f64,
    /// The far wheels' lift now, m.
    pub lift: f64,
    /// The farthest the ZMP has been beyond the edge since the robot last stood on all its
    /// wheels, m.
    pub peak_excursion: f64,
}

impl Rocking {
    /// Advances by `dt` with the support `m` of the robot's state at q (the robot's whole
    /// `tree`); returns the far wheels' lift, m. The ground not pressing the robot up at all
    /// (no ZMP) is not rocking: the caller decides.
    pub fn advance(&mut self, m: &Support, tree: &Tree, q: &[f64], dt: f64) -> f64 {
        let Some(z) = m.zmp else {
            return self.lift;
        };
        let edge = match self.edge {
            Some(e) => e,
            None => {
                if m.tip >= 0.0 {
                    return 0.0;
                }
                match outermost_edge(&m.points, &z) {
                    Some(e) => e,
                    None => return 0.0,
                }
            }
        };
        let (a, b) = (m.points[edge[0]], m.points[edge[1]]);
        let along = b - a;
        let len = along.norm();
        if len < 1e-12 {
            *self = Rocking::default();
            return 0.0;
        }
        // Positive inside (the hull is counter-clockwise).
        let delta = -beyond_edge(&a, &b, &z);
        let reach = m
            .points
            .iter()
            .map(|p| beyond_edge(&a, &b, p))
            .fold(0.0, f64::max);
        let body = whole_inertia(tree, q);
        let e = Vector3::new(along.x / len, along.y / len, 0.0);
        let c = body.h / body.mass;
        let p = Vector3::new(a.x, a.y, 0.0);
        let about = about_line(&body, &p, &e);
        let fz = m.reaction.force.z;
        let tilting = body.mass * tree.gravity.norm() * c.z;
        self.edge = Some(edge);
        let steps = (dt / ROCKING_STEP_S).ceil().max(1.0);
        let h = dt / steps;
        for _ in 0..steps as usize {
            self.omega += h * (fz * delta + tilting * self.theta) / about;
            self.theta += h * self.omega;
            if self.theta <= 0.0 {
                self.theta = 0.0;
                self.omega = 0.0;
                if delta <= 0.0 {
                    self.edge = None;
                    break;
                }
            }
        }
        self.duration = if self.edge.is_some() {
            self.duration + dt
        } else {
            0.0
        };
        self.lift = self.theta * reach;
        self.peak_excursion = if self.edge.is_some() {
            self.peak_excursion.max(delta)
        } else {
            0.0
        };
        self.lift
    }

    /// The edge rocked about (indices in [`Support::points`]), while rocking.
    pub fn edge(&self) -> Option<[usize; 2]> {
        self.edge
    }
}

/// The wheels sliding on the ground once their friction cone no longer holds them, each as the
/// point mass it carries (N/g): past the cone, the required tangential force less the kinetic
/// friction μN accelerates the contact's sliding, a = g (|f_t|/N − μ) = −μ g s (s the slip
/// margin, negative); back inside, the spare friction μN s brakes it at the same rate, to a stop.
/// A wheel that regains its grip has slid a distance that is then only an odometry error, and
/// its episode is forgotten; one that slides farther than a tolerance in one episode has left
/// the rolling model. A step's transient needs a few milliseconds past the cone and slides
/// micrometres; a platform accelerating beyond μg for long slides more and more. The state is
/// advanced once per check over the time since the last one, the margins held.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Sliding {
    /// Per wheel: its sliding speed, m/s, the distance slid and the time since it lost its
    /// grip in the current episode (zero while it grips).
    pub speed: Vec<f64>,
    pub distance: Vec<f64>,
    pub duration: Vec<f64>,
}

impl Sliding {
    /// Advances each wheel by `dt` with its slip margin (`None`: not judged, no μ), its normal
    /// load (a wheel the ground does not press, N ≤ 0, is not judged either) and its μ, under
    /// gravity `g` (m/s²); returns the wheel that has slid farthest in its current episode,
    /// with the distance, if any slides.
    pub fn advance(
        &mut self,
        slip: &[Option<f64>],
        normal: &[f64],
        mu: &[Option<f64>],
        g: f64,
        dt: f64,
    ) -> Option<(usize, f64)> {
        let n = slip.len();
        self.speed.resize(n, 0.0);
        self.distance.resize(n, 0.0);
        self.duration.resize(n, 0.0);
        for (i, ((s, mu), &load)) in slip.iter().zip(mu).zip(normal).enumerate() {
            let (Some(s), Some(mu)) = (s, mu) else {
                continue;
            };
            if load <= 0.0 {
                continue;
            }
            let a = -mu * g * s.max(-1e3);
            let v = self.speed[i];
            if v <= 0.0 && a <= 0.0 {
                continue;
            }
            // Constant acceleration over dt, the speed never below zero.
            let (v_end, d) = if a >= 0.0 || v + a * dt > 0.0 {
                (v + a * dt, v * dt + 0.5 * a * dt * dt)
            } else {
                (0.0, 0.5 * v * v / -a)
            };
            self.speed[i] = v_end;
            self.distance[i] += d;
            self.duration[i] += dt;
            if v_end <= 0.0 {
                self.speed[i] = 0.0;
                self.distance[i] = 0.0;
                self.duration[i] = 0.0;
            }
        }
        self.distance
            .iter()
            .copied()
            .enumerate()
            .filter(|&(_, d)| d > 0.0)
            .max_by(|a, b| a.1.total_cmp(&b.1))
    }
}

/// The edge of `points`' support polygon that `z` is farthest beyond (its ends' indices in
/// `points`), when there is a polygon.
fn outermost_edge(points: &[Vector2<f64>], z: &Vector2<f64>) -> Option<[usize; 2]> {
    let hull = support_polygon(points);
    if hull.len() < 3 {
        return None;
    }
    let n = hull.len();
    let (k, _) = (0..n)
        .map(|k| (k, beyond_edge(&hull[k], &hull[(k + 1) % n], z)))
        .min_by(|x, y| x.1.total_cmp(&y.1))?;
    let index = |p: &Vector2<f64>| points.iter().position(|q| q == p);
    Some([index(&hull[k])?, index(&hull[(k + 1) % n])?])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::files::robot;

    fn robots() -> Vec<(String, Wmm)> {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/robots");
        let mut out = Vec::new();
        for e in std::fs::read_dir(&dir).expect("the examples").flatten() {
            let path = e.path();
            if path.extension().is_some_and(|x| x == "ron") {
                let src = std::fs::read_to_string(&path).expect("readable");
                let mut read =
                    |rel: &str| std::fs::read_to_string(dir.join(rel)).map_err(|e| e.to_string());
                let m = robot::load_with(&src, &mut read).expect("a robot");
                out.push((path.display().to_string(), m));
            }
        }
        assert!(out.len() >= 10, "{} robots", out.len());
        out
    }

    /// A configuration away from home: each coordinate moved by a pseudo-random amount.
    fn moved(m: &Wmm, seed: u64, by: f64) -> Vec<f64> {
        let mut x = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let mut next = || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((x >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        m.home.iter().map(|&v| v + by * next()).collect()
    }

    /// The whole robot's mass and centre of mass, from the tree's bodies at their poses.
    fn centre_of_mass(tree: &Tree, q: &[f64]) -> (f64, Vector3<f64>) {
        let poses = tree.poses(&tree.gather(q));
        let mut mass = 0.0;
        let mut moment = Vector3::zeros();
        for (nd, pose) in tree.nodes.iter().zip(&poses) {
            mass += nd.body.mass;
            moment += (pose * nalgebra::Point3::from(nd.body.com)).coords * nd.body.mass;
        }
        (mass, moment / mass)
    }

    #[test]
    fn at_rest_the_loads_carry_the_weight_and_the_zmp_is_below_the_centre_of_mass() {
        for (name, m) in robots() {
            let tree = Tree::whole(&m);
            for seed in 0..6 {
                let q = moved(&m, seed, 0.4);
                let zero = vec![0.0; m.n()];
                let r = ground_reaction(&m, &tree, &q, &zero, &zero, &Vector3::zeros());
                let (mass, com) = centre_of_mass(&tree, &q);
                let weight = mass * 9.81;
                assert!(
                    (r.force.z - weight).abs() < 1e-9 * weight,
                    "{name}: {r:?} vs {weight}"
                );
                assert!(r.force.xy().norm() < 1e-9 * weight, "{name}: {r:?}");
                let z = zmp(&r).expect("pressed on the ground");
                assert!((z - com.xy()).norm() < 1e-9, "{name}: zmp {z} com {com}");
                let points = contact_points(&m, &tree, &q);
                let n = normal_loads(&r, &points);
                // The loads sum to the weight and their moments balance the weight's.
                assert!((n.sum() - weight).abs() < 1e-9 * weight, "{name}: {n}");
                let mx: f64 = points.iter().zip(n.iter()).map(|(p, n)| p.y * n).sum();
                let my: f64 = points.iter().zip(n.iter()).map(|(p, n)| -p.x * n).sum();
                assert!(
                    (mx - r.moment.x).abs() < 1e-9 * weight,
                    "{name}: {mx} {}",
                    r.moment.x
                );
                assert!(
                    (my - r.moment.y).abs() < 1e-9 * weight,
                    "{name}: {my} {}",
                    r.moment.y
                );
            }
        }
    }

    /// The ground reaction against the momentum's rate of change by finite differences: along
    /// q(t) = q + q̇ t + q̈ t²/2 (any motion, the wheels' constraints aside), the reaction plus
    /// the weight is ḣ, h the linear momentum and the angular momentum about the world origin
    /// summed over the bodies, each body's velocity from its poses at t ± δ.
    #[test]
    fn the_reaction_is_the_rate_of_change_of_momentum_less_the_weight() {
        for (name, m) in robots() {
            let tree = Tree::whole(&m);
            for seed in 0..3 {
                let q = moved(&m, seed, 0.5);
                let qd: Vec<f64> = moved(&m, seed + 10, 1.0)
                    .iter()
                    .zip(&m.home)
                    .map(|(a, b)| a - b)
                    .collect();
                let qdd: Vec<f64> = moved(&m, seed + 20, 2.0)
                    .iter()
                    .zip(&m.home)
                    .map(|(a, b)| a - b)
                    .collect();
                let at = |t: f64| -> Vec<f64> {
                    (0..q.len())
                        .map(|k| q[k] + qd[k] * t + 0.5 * qdd[k] * t * t)
                        .collect()
                };
                let momentum = |t: f64| {
                    let d = 1e-5;
                    let (before, now, after) = (
                        tree.poses(&tree.gather(&at(t - d))),
                        tree.poses(&tree.gather(&at(t))),
                        tree.poses(&tree.gather(&at(t + d))),
                    );
                    let mut p = Vector3::zeros();
                    let mut l = Vector3::zeros();
                    for (k, nd) in tree.nodes.iter().enumerate() {
                        let c = |pose: &nalgebra::Isometry3<f64>| {
                            (pose * nalgebra::Point3::from(nd.body.com)).coords
                        };
                        let v = (c(&after[k]) - c(&before[k])) / (2.0 * d);
                        let rot = (after[k].rotation * before[k].rotation.inverse()).scaled_axis()
                            / (2.0 * d);
                        let r = now[k].rotation.to_rotation_matrix();
                        let inertia = r.matrix() * nd.body.inertia * r.matrix().transpose();
                        p += v * nd.body.mass;
                        l += c(&now[k]).cross(&(v * nd.body.mass)) + inertia * rot;
                    }
                    (p, l)
                };
                let dt = 1e-3;
                let (p1, l1) = momentum(-dt);
                let (p2, l2) = momentum(dt);
                let (pdot, ldot) = ((p2 - p1) / (2.0 * dt), (l2 - l1) / (2.0 * dt));
                let r = ground_reaction(&m, &tree, &q, &qd, &qdd, &Vector3::zeros());
                let (mass, com) = centre_of_mass(&tree, &q);
                let weight = Vector3::new(0.0, 0.0, -9.81 * mass);
                let scale = 1.0 + pdot.norm() + ldot.norm() + weight.norm();
                assert!(
                    (r.force + weight - pdot).norm() < 1e-5 * scale,
                    "{name}: {} vs {pdot}",
                    r.force + weight
                );
                let total = r.moment + com.cross(&weight);
                assert!(
                    (total - ldot).norm() < 1e-5 * scale,
                    "{name}: {total} vs {ldot}"
                );
            }
        }
    }

    /// The shipped robots stand on their wheels at home, still: each one's centre of mass is
    /// inside its support polygon, with a margin.
    #[test]
    fn every_shipped_robot_stands_at_home() {
        for (name, m) in robots() {
            let tree = Tree::whole(&m);
            let zero = vec![0.0; m.ndof()];
            // The torques that hold it still: M̄Γ = ḡ.
            let red = super::super::reduced(&m, &tree, &m.home, &zero);
            let gamma = super::super::mbar(&m, &m.home)
                .svd(true, true)
                .solve(&red.g_bar, 1e-12)
                .expect("a least-squares Γ");
            let mg = margins(
                &m,
                &tree,
                &m.home,
                &zero,
                &zero,
                gamma.as_slice(),
                &Vector3::zeros(),
            );
            assert!(
                mg.tip > 0.01,
                "{name}: tip-over margin {} m at home",
                mg.tip
            );
            assert!(
                mg.normal.iter().all(|&n| n >= -1e-9),
                "{name}: loads {}",
                mg.normal
            );
            for s in mg.slip.iter().flatten() {
                assert!((s - 1.0).abs() < 1e-9, "{name}: still, a slip margin {s}");
            }
        }
    }

    #[test]
    fn the_support_polygon_and_the_signed_distance_to_it() {
        let v = |x, y| Vector2::new(x, y);
        let square = support_polygon(&[
            v(0.0, 0.0),
            v(1.0, 0.0),
            v(1.0, 1.0),
            v(0.0, 1.0),
            v(0.5, 0.5),
            v(0.5, 0.0),
        ]);
        assert_eq!(
            square,
            vec![v(0.0, 0.0), v(1.0, 0.0), v(1.0, 1.0), v(0.0, 1.0)]
        );
        assert!((tip_margin(&v(0.5, 0.5), &square) - 0.5).abs() < 1e-15);
        assert!((tip_margin(&v(0.9, 0.5), &square) - 0.1).abs() < 1e-12);
        assert!((tip_margin(&v(1.3, 0.5), &square) + 0.3).abs() < 1e-12);
        // Outside past a corner: the distance to the corner.
        assert!((tip_margin(&v(1.3, 1.4), &square) + 0.5).abs() < 1e-12);
        assert_eq!(tip_margin(&v(1.0, 0.5), &square), 0.0);
        // Points on a line have no inside.
        let line = support_polygon(&[v(0.0, -1.0), v(0.0, 1.0), v(0.0, 0.0)]);
        assert_eq!(line.len(), 2);
        assert!((tip_margin(&v(0.2, 0.0), &line) + 0.2).abs() < 1e-12);
    }

    /// A unicycle accelerating straight ahead, arm still: its wheels' tangential forces add up
    /// to the robot's mass times the acceleration, each wheel's slip margin is 1 − |f_t|/(μN),
    /// and the load moves backwards (the ZMP behind the centre of mass).
    #[test]
    fn accelerating_the_tangential_forces_give_the_mass_times_the_acceleration() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/robots");
        let src = std::fs::read_to_string(dir.join("unicycle_castor_6r.ron"))
            .expect("readable")
            .replace("actuated: true)", "actuated: true, mu: 0.6)");
        let mut read =
            |rel: &str| std::fs::read_to_string(dir.join(rel)).map_err(|e| e.to_string());
        let m = robot::load_with(&src, &mut read).expect("a robot");
        assert!(m.ground.mu.iter().any(Option::is_some));
        let tree = Tree::whole(&m);
        let q = m.home.clone();
        let nu = m.ndof();
        // u: the arm's rates then the platform's mobility (forward speed first).
        let u = vec![0.0; nu];
        let mut udot = vec![0.0; nu];
        let a = 0.8;
        udot[m.n_arm()] = a;
        let s = m.s(&q);
        let qdd = &s * DVector::from_column_slice(&udot);
        let k = m.platform_index();
        let accel = Vector2::new(qdd[k], qdd[k + 1]);
        assert!((accel.norm() - a).abs() < 1e-9, "{accel}");
        // The torques that produce it, by the computed torque of the reduced dynamics.
        let red = super::super::reduced(&m, &tree, &q, &u);
        let gamma_bar = &red.a_bar * DVector::from_column_slice(&udot) + &red.c_bar_u + &red.g_bar;
        let gamma = super::super::mbar(&m, &q)
            .svd(true, true)
            .solve(&gamma_bar, 1e-12)
            .expect("actuated");
        let mg = margins(
            &m,
            &tree,
            &q,
            &u,
            &udot,
            gamma.as_slice(),
            &Vector3::zeros(),
        );
        let (mass, com) = centre_of_mass(&tree, &q);
        let total: Vector2<f64> = mg.tangential.iter().sum();
        assert!(
            (total - accel * mass).norm() < 1e-6 * mass,
            "{total} vs {}",
            accel * mass
        );
        for (i, s) in mg.slip.iter().enumerate() {
            if let (Some(s), Some(mu)) = (s, m.ground.mu[i]) {
                let want = 1.0 - mg.tangential[i].norm() / (mu * mg.normal[i]);
                assert!((s - want).abs() < 1e-12);
                assert!(*s < 1.0);
            }
        }
        let z = mg.zmp.expect("on the ground");
        assert!((z - com.xy()).dot(&accel) < 0.0, "zmp {z} com {com}");
        assert!(mg.slip_margin().is_some());
    }

    /// The whole robot's inertia about a line, summed body by body (each body's own inertia
    /// about its centre of mass turned into the world, plus its mass at its distance from the
    /// line): independent of [`Composite`]'s transport.
    fn inertia_about_line(tree: &Tree, q: &[f64], p: &Vector3<f64>, e: &Vector3<f64>) -> f64 {
        let poses = tree.poses(&tree.gather(q));
        tree.nodes
            .iter()
            .zip(&poses)
            .map(|(nd, pose)| {
                let r = pose.rotation.to_rotation_matrix();
                let own =
                    (e.transpose() * r.matrix() * nd.body.inertia * r.matrix().transpose() * e)[0];
                let c = (pose * nalgebra::Point3::from(nd.body.com)).coords;
                own + nd.body.mass * (c - p).cross(e).norm_squared()
            })
            .sum()
    }

    /// A support with the ZMP a distance `delta` beyond the support polygon's edge `edge` (or
    /// inside it, negative), the weight on the ground.
    fn leaning(m: &Wmm, tree: &Tree, q: &[f64], edge: [usize; 2], delta: f64) -> Support {
        let points = contact_points(m, tree, q);
        let (a, b) = (points[edge[0]], points[edge[1]]);
        let along = (b - a).normalize();
        let outward = Vector2::new(along.y, -along.x);
        let z = (a + b) / 2.0 + outward * delta;
        let (mass, _) = centre_of_mass(tree, q);
        let fz = mass * 9.81;
        let reaction = GroundReaction {
            force: Vector3::new(0.0, 0.0, fz),
            moment: Vector3::new(z.y * fz, -z.x * fz, 0.0),
        };
        let polygon = support_polygon(&points);
        Support {
            reaction,
            zmp: Some(z),
            tip: tip_margin(&z, &polygon),
            points,
        }
    }

    /// Held a distance δ beyond an edge, the robot rocks as I_e θ̈ = F_z δ + m g h θ from rest:
    /// θ(t) = (A / k)(cosh(√k t) − 1), A = F_z δ / I_e, k = m g h / I_e. The integration, at
    /// checks 5, 10 and 20 ms apart, follows it to 1 % of the lift, on three robots and two
    /// configurations each, about each of their edges.
    #[test]
    fn a_robot_held_beyond_an_edge_rocks_as_the_linearised_block() {
        for file in [
            "unicycle_castor_6r.ron",
            "car_like_2r.ron",
            "omni_mecanum_6r.ron",
        ] {
            let (_, m) = robots()
                .into_iter()
                .find(|(n, _)| n.ends_with(file))
                .expect("an example robot");
            let tree = Tree::whole(&m);
            for seed in 0..2 {
                let q = moved(&m, seed, 0.2);
                let points = contact_points(&m, &tree, &q);
                let hull = support_polygon(&points);
                let n = hull.len();
                assert!(n >= 3, "{file}");
                for k in 0..n {
                    let index =
                        |p: &Vector2<f64>| points.iter().position(|x| x == p).expect("a point");
                    let edge = [index(&hull[k]), index(&hull[(k + 1) % n])];
                    let delta = 0.02;
                    let mg = leaning(&m, &tree, &q, edge, delta);
                    let (a, b) = (points[edge[0]], points[edge[1]]);
                    let e = Vector3::new(b.x - a.x, b.y - a.y, 0.0).normalize();
                    let about = inertia_about_line(&tree, &q, &Vector3::new(a.x, a.y, 0.0), &e);
                    let (mass, com) = centre_of_mass(&tree, &q);
                    let accel = mg.reaction.force.z * delta / about;
                    let k_tilt = mass * 9.81 * com.z / about;
                    let reach = points
                        .iter()
                        .map(|p| {
                            let along = (b - a).normalize();
                            along.x * (p.y - a.y) - along.y * (p.x - a.x)
                        })
                        .fold(0.0, f64::max);
                    for dt in [0.005, 0.01, 0.02] {
                        let mut r = Rocking::default();
                        let mut t = 0.0;
                        while t < 0.3 - 1e-9 {
                            r.advance(&mg, &tree, &q, dt);
                            t += dt;
                        }
                        assert_eq!(
                            r.edge(),
                            Some(edge),
                            "{file}: rocks about the edge beyond the ZMP"
                        );
                        let theta = accel / k_tilt * ((k_tilt.sqrt() * t).cosh() - 1.0);
                        let want = theta * reach;
                        assert!(want > 1e-3, "{file}: {want} m lifted in 0.3 s");
                        assert!(
                            (r.lift - want).abs() < 0.01 * want,
                            "{file} seed {seed} edge {edge:?} dt {dt}: lift {} vs {want}",
                            r.lift
                        );
                        assert!((r.duration - t).abs() < 1e-9);
                    }
                }
            }
        }
    }

    /// A ZMP beyond an edge for one 10 ms check (an impact's transient), then back inside,
    /// lifts the wheels by less than a tenth of a millimetre and the robot lands: it stands on
    /// all its wheels again and its peak is forgotten. Inside the polygon nothing rocks.
    #[test]
    fn a_brief_excursion_lands_and_a_zmp_inside_rocks_nothing() {
        let (_, m) = robots()
            .into_iter()
            .find(|(n, _)| n.ends_with("unicycle_castor_6r.ron"))
            .expect("an example robot");
        let tree = Tree::whole(&m);
        let q = m.home.clone();
        let points = contact_points(&m, &tree, &q);
        let hull = support_polygon(&points);
        let index = |p: &Vector2<f64>| points.iter().position(|x| x == p).expect("a point");
        let edge = [index(&hull[0]), index(&hull[1])];
        let mut r = Rocking::default();
        for _ in 0..50 {
            assert_eq!(
                r.advance(&leaning(&m, &tree, &q, edge, -0.05), &tree, &q, 0.01),
                0.0
            );
        }
        assert_eq!(r, Rocking::default());
        let out = r.advance(&leaning(&m, &tree, &q, edge, 0.05), &tree, &q, 0.01);
        assert!(out > 0.0 && out < 1e-4, "lift {out}");
        let mut landed = None;
        for k in 0..100 {
            r.advance(&leaning(&m, &tree, &q, edge, -0.05), &tree, &q, 0.01);
            if r.edge().is_none() {
                landed = Some(k);
                break;
            }
        }
        assert!(landed.is_some(), "it lands: {r:?}");
        assert_eq!((r.lift, r.duration, r.peak_excursion), (0.0, 0.0, 0.0));
    }

    /// [`whole_inertia`] is the bodies' inertias transported: its mass and centre of mass are
    /// the tree's, and about any line its inertia is the body-by-body sum.
    #[test]
    fn the_whole_inertia_about_a_line_is_the_sum_over_the_bodies() {
        for (name, m) in robots() {
            let tree = Tree::whole(&m);
            let q = moved(&m, 3, 0.3);
            let body = whole_inertia(&tree, &q);
            let (mass, com) = centre_of_mass(&tree, &q);
            assert!((body.mass - mass).abs() < 1e-12 * mass, "{name}");
            assert!((body.h / body.mass - com).norm() < 1e-12, "{name}");
            for (p, e) in [
                (
                    Vector3::new(0.3, -0.2, 0.0),
                    Vector3::new(1.0, 2.0, 0.0).normalize(),
                ),
                (Vector3::zeros(), Vector3::z()),
            ] {
                let got = about_line(&body, &p, &e);
                let want = inertia_about_line(&tree, &q, &p, &e);
                assert!(
                    (got - want).abs() < 1e-9 * want.max(1.0),
                    "{name}: {got} vs {want}"
                );
            }
        }
    }

    /// Held past its friction cone (slip margin s < 0), a wheel slides from rest as
    /// d = ½ μ g |s| t², at checks 5, 10 and 20 ms apart; back inside it stops after v² / (2 μ
    /// g s) more and its episode is forgotten; a wheel without μ, inside its cone, or not
    /// pressed on the ground never slides.
    #[test]
    fn a_wheel_past_its_cone_slides_as_the_point_mass_it_carries() {
        let (g, mu) = (9.81, 0.6);
        for dt in [0.005, 0.01, 0.02] {
            let mut w = Sliding::default();
            let mut t = 0.0;
            let mut worst = None;
            while t < 0.2 - 1e-9 {
                worst = w.advance(
                    &[Some(-0.25), Some(0.5), None, Some(-0.25)],
                    &[1.0, 1.0, 1.0, 0.0],
                    &[Some(mu), Some(mu), None, Some(mu)],
                    g,
                    dt,
                );
                t += dt;
            }
            let want = 0.5 * mu * g * 0.25 * t * t;
            let (i, d) = worst.expect("it slides");
            assert_eq!(i, 0);
            assert!(
                (d - want).abs() < 1e-12 * want.max(1.0),
                "{dt}: {d} vs {want}"
            );
            assert_eq!(
                (w.distance[1], w.distance[2], w.distance[3]),
                (0.0, 0.0, 0.0)
            );
            assert!((w.duration[0] - t).abs() < 1e-9);
            // Back inside at s = 0.5: it brakes at μ g 0.5 and stops within v / (μ g 0.5).
            let v = w.speed[0];
            let stop = v / (mu * g * 0.5);
            let mut k = 0;
            while w
                .advance(
                    &[Some(0.5), Some(0.5), None, Some(-0.25)],
                    &[1.0, 1.0, 1.0, 0.0],
                    &[Some(mu), Some(mu), None, Some(mu)],
                    g,
                    dt,
                )
                .is_some()
            {
                k += 1;
                assert!(
                    k as f64 * dt <= stop + dt,
                    "{dt}: still sliding after {k} checks"
                );
            }
            assert_eq!(w.speed[0], 0.0);
            assert_eq!(w.distance[0], 0.0);
        }
    }
}
