//! The potentials of the secondary constraints, each with its analytic gradient over q and its
//! criticality indicator: the platform's and the arm's distance to the known obstacles (and the
//! vertical boards), the joints' margin to their limits, −ln of the manipulability, the tool's
//! distance to a surface; and the obstacles the robot has detected so far.

use nalgebra::{DMatrix, Vector3};
use wmm_lang::ir;

use crate::{
    files::scene::{Detect, Scene, Surface},
    linalg::cholesky_solve,
    model::{JointKind, Wmm, kin::Workspace},
};

/// Distances below this (m) count as this, so that potentials 1/d stay finite on contact.
pub const MIN_DISTANCE_M: f64 = 1e-3;

/// The obstacles the controller knows of, and when it learnt of each.
#[derive(Debug, Clone, Default)]
pub struct Obstacles {
    /// (x, y, radius, height) of each scene obstacle, in scene order.
    all: Vec<[f64; 4]>,
    detect: Vec<Detect>,
    names: Vec<String>,
    /// Known so far (detection is never undone).
    pub known: Vec<bool>,
}

impl Obstacles {
    pub fn new(scene: Option<&Scene>) -> Self {
        let obs = scene.map_or(&[][..], |s| &s.obstacles[..]);
        Obstacles {
            all: obs
                .iter()
                .map(|o| [o.position.0, o.position.1, o.radius, o.height])
                .collect(),
            detect: obs.iter().map(|o| o.detect).collect(),
            names: obs.iter().map(|o| o.name.clone()).collect(),
            known: vec![false; obs.len()],
        }
    }

    /// Updates detection at time `t` with the platform at `platform` (x, y) and its footprint
    /// radius; calls `found` with the name and distance of each obstacle detected now.
    pub fn update(
        &mut self,
        t: f64,
        platform: [f64; 2],
        footprint: f64,
        mut found: impl FnMut(&str, f64),
    ) {
        for k in 0..self.all.len() {
            if self.known[k] {
                continue;
            }
            let [x, y, r, _] = self.all[k];
            let d = (platform[0] - x).hypot(platform[1] - y) - footprint - r;
            let now = match self.detect[k] {
                Detect::Always => true,
                Detect::InRange(range) => d <= range,
                Detect::After(t0) => t >= t0,
            };
            if now {
                self.known[k] = true;
                found(&self.names[k], d);
            }
        }
    }

    /// The known obstacles' names with their (x, y, radius, height).
    pub(crate) fn known_named(&self) -> impl Iterator<Item = (&str, &[f64; 4])> {
        self.all
            .iter()
            .zip(&self.names)
            .zip(&self.known)
            .filter_map(|((o, n), &k)| k.then_some((n.as_str(), o)))
    }

    fn iter_known(&self) -> impl Iterator<Item = &[f64; 4]> {
        self.all
            .iter()
            .zip(&self.known)
            .filter_map(|(o, &k)| k.then_some(o))
    }
}

/// What a potential needs besides the model and the workspace.
#[derive(Debug, Clone, Copy)]
pub struct Env<'a> {
    pub obstacles: &'a Obstacles,
    pub scene: Option<&'a Scene>,
}

/// The footprint's clearance (m) to each thing the platform must not drive into, with the
/// unit direction (x, y) from it to the footprint's centre: every known obstacle (a vertical
/// cylinder) and every board that comes lower than the platform's `top` (what of it is below,
/// seen from above: a wall's segment on the ground, a slanted board's strip).
pub(crate) fn platform_clearances<'a>(
    centre: [f64; 2],
    radius: f64,
    top: f64,
    env: &'a Env<'_>,
) -> impl Iterator<Item = (f64, [f64; 2])> + 'a {
    named_platform_clearances(centre, radius, top, env).map(|(d, dir, _)| (d, dir))
}

/// [`platform_clearances`] with the name of the obstacle or board each is from.
pub(crate) fn named_platform_clearances<'a>(
    centre: [f64; 2],
    radius: f64,
    top: f64,
    env: &'a Env<'_>,
) -> impl Iterator<Item = (f64, [f64; 2], &'a str)> + 'a {
    let cylinders = env
        .obstacles
        .known_named()
        .map(move |(name, &[x, y, r, _])| {
            let (dx, dy) = (centre[0] - x, centre[1] - y);
            let rho = (dx * dx + dy * dy).sqrt();
            let dir = if rho > 0.0 {
                [dx / rho, dy / rho]
            } else {
                [1.0, 0.0]
            };
            (rho - radius - r, dir, name)
        });
    let boards = env
        .scene
        .map_or(&[][..], |s| &s.surfaces[..])
        .iter()
        .filter_map(move |s| {
            s.ground_clearance(centre, top)
                .map(|(d, dir)| (d - radius, dir, s.name.as_str()))
        });
    cylinders.chain(boards)
}

/// The footprint's centre in the world and its offset R(ϑ)c from the platform's origin.
pub(crate) fn footprint_centre(model: &Wmm, ws: &Workspace) -> ([f64; 2], [f64; 2]) {
    // The platform's frame turns about z only: R(ϑ)c without ϑ (no trigonometry).
    let [cx, cy] = model.footprint.centre();
    let off = ws.frames[0].rotation * Vector3::new(cx, cy, 0.0);
    let p0 = ws.frames[0].translation.vector;
    ([p0.x + off.x, p0.y + off.y], [off.x, off.y])
}

/// Writes into `grad` (over q) the gradient of a function of the footprint's centre whose
/// gradient over the centre is `g`: the centre moves with x, y, and about the origin with ϑ
/// (∂c/∂ϑ = e_z × R(ϑ)c).
pub(crate) fn centre_gradient(model: &Wmm, off: [f64; 2], g: [f64; 2], grad: &mut [f64]) {
    let k = model.platform_index();
    grad.fill(0.0);
    grad[k] = g[0];
    grad[k + 1] = g[1];
    grad[k + 2] = -g[0] * off[1] + g[1] * off[0];
}

/// Indicator of the obstacle distance of the platform's footprint, m, and its gradient over q:
/// the smallest of its `platform_clearances`.
pub fn obstacle_platform(
    model: &Wmm,
    ws: &Workspace,
    env: &Env<'_>,
    grad: Option<&mut [f64]>,
) -> f64 {
    let (p, off) = footprint_centre(model, ws);
    let best = platform_clearances(
        p,
        model.footprint.radius(),
        model.arm.mount.translation.z,
        env,
    )
    .fold(
        (f64::INFINITY, [0.0, 0.0]),
        |b, c| if c.0 < b.0 { c } else { b },
    );
    if let Some(g) = grad {
        let dir = if best.0.is_finite() {
            best.1
        } else {
            [0.0, 0.0]
        };
        centre_gradient(model, off, dir, g);
    }
    best.0
}

/// The platform's obstacle potential P = Σ_k 1/d_k over its `platform_clearances` (each at
/// least [`MIN_DISTANCE_M`]) and its gradient over q into `grad`, with the smallest d_k (the
/// indicator, as [`obstacle_platform`] gives it) from the same pass: `(P, min d)`. A sum
/// rather than 1/min d: where two obstacles are about equally near, the nearest one changes
/// from tick to tick and the gradient of 1/min d jumps between them (the redundancy term
/// chatters); the sum is smooth, and near one obstacle it is its 1/d.
pub fn obstacle_platform_potential(
    model: &Wmm,
    ws: &Workspace,
    env: &Env<'_>,
    grad: Option<&mut [f64]>,
) -> (f64, f64) {
    let (p, off) = footprint_centre(model, ws);
    let (mut value, mut nearest, mut g) = (0.0, f64::INFINITY, [0.0; 2]);
    for (d, [ux, uy]) in platform_clearances(
        p,
        model.footprint.radius(),
        model.arm.mount.translation.z,
        env,
    ) {
        value += 1.0 / d.max(MIN_DISTANCE_M);
        nearest = nearest.min(d);
        if d > MIN_DISTANCE_M {
            // ∂(1/d) = −∂d / d², ∂d along the unit direction from the obstacle.
            let s = -1.0 / (d * d);
            g[0] += s * ux;
            g[1] += s * uy;
        }
    }
    if let Some(out) = grad {
        centre_gradient(model, off, g, out);
    }
    (value, nearest)
}

/// The distance from a point to a vertical cylinder (radius r, height h, on the ground) and the
/// unit direction from the cylinder to the point (negative inside).
pub(crate) fn cylinder_distance(p: &Vector3<f64>, [x, y, r, h]: [f64; 4]) -> (f64, Vector3<f64>) {
    let (dx, dy) = (p.x - x, p.y - y);
    // Not `hypot`: its care for overflow costs a third of this function, and these are metres.
    let rho = (dx * dx + dy * dy).sqrt();
    let radial = if rho > 0.0 {
        Vector3::new(dx / rho, dy / rho, 0.0)
    } else {
        Vector3::x()
    };
    let (dr, dz) = (rho - r, p.z - h);
    if dr > 0.0 && dz > 0.0 {
        let d = (dr * dr + dz * dz).sqrt();
        (d, (radial * dr + Vector3::z() * dz) / d)
    } else if dr > 0.0 {
        (dr, radial)
    } else if dz > 0.0 {
        (dz, Vector3::z())
    } else if dr > dz {
        (dr, radial)
    } else {
        (dz, Vector3::z())
    }
}

/// How far behind a board's plane a point still counts as at the board (it has no thickness
/// in the scene), m.
pub(crate) const BOARD_DEPTH_M: f64 = 0.05;

/// Points sampled along each link of the arm (fractions of the segment between consecutive
/// joint origins, from the arm's base to the tool).
pub(crate) const LINK_SAMPLES: [f64; 4] = [0.0, 0.25, 0.5, 0.75];

/// Indicator of the obstacle distance of the arm, m, and its gradient over q: the smallest
/// distance from the obstacles' cylinders to points along its links (the chain of joint
/// origins from its base to the tool, sampled at [`LINK_SAMPLES`], and the tool point), and
/// from the scene's boards to the points of every link but the tool's (in front of a board,
/// within its rectangle).
pub(crate) fn obstacle_arm(
    model: &Wmm,
    ws: &Workspace,
    env: &Env<'_>,
    grad: Option<&mut [f64]>,
) -> f64 {
    arm_distance(model, ws, env, true, f64::INFINITY, grad)
}

/// [`obstacle_arm`] with the boards or without them, and only among the obstacles that may be
/// nearer than `within` (m): an obstacle farther than that from the sphere that holds the box
/// around the chain's nodes is skipped, and a link farther than that from it
/// (∞ when none is nearer); the gradient is written only for a distance within `within`
/// (zeros beyond).
pub(crate) fn arm_distance(
    model: &Wmm,
    ws: &Workspace,
    env: &Env<'_>,
    boards: bool,
    within: f64,
    grad: Option<&mut [f64]>,
) -> f64 {
    let nm = model.n_chain();
    // Chain node m: the arm's base (m = 0), chain joint m − 1's origin (1 ≤ m ≤ n_chain), the
    // tool (m = n_chain + 1).
    let node = |m: usize| ws.frames[1 + m].translation.vector;
    let at = |m: usize, s: f64| node(m) * (1.0 - s) + node(m + 1) * s;
    // The box around the chain's nodes holds every point of the links (each is between two
    // nodes): its centre and its half-diagonal bound their distances.
    let (base, reach) = if within.is_finite() {
        let (mut lo, mut hi) = (node(0), node(0));
        for m in 1..=nm + 1 {
            let p = node(m);
            lo = lo.inf(&p);
            hi = hi.sup(&p);
        }
        ((lo + hi) * 0.5, 0.5 * (hi - lo).norm())
    } else {
        (node(0), 0.0)
    };
    let mut best = (f64::INFINITY, 0usize, 0.0, Vector3::zeros());
    for &o in env.obstacles.iter_known() {
        // The distances are 1-Lipschitz: no point within `reach` of the box's centre is nearer
        // than the centre's distance less `reach`.
        if within.is_finite() && cylinder_distance(&base, o).0 - reach > within {
            continue;
        }
        for m in 0..=nm {
            // Likewise a link's samples are within half its length of its middle.
            let (a, b) = (node(m), node(m + 1));
            let half = 0.5 * (b - a).norm();
            if cylinder_distance(&((a + b) * 0.5), o).0 - half >= best.0.min(within) {
                continue;
            }
            for &s in &LINK_SAMPLES {
                let (d, dir) = cylinder_distance(&at(m, s), o);
                if d < best.0 {
                    best = (d, m, s, dir);
                }
            }
        }
        let (d, dir) = cylinder_distance(&node(nm + 1), o);
        if d < best.0 {
            best = (d, nm, 1.0, dir);
        }
    }
    // The boards, from the links but the tool's (its contact with them is the task's): the
    // distance in front of a board, where a point projects within it.
    let surfaces = match env.scene {
        Some(s) if boards => &s.surfaces[..],
        _ => &[][..],
    };
    for b in surfaces {
        let n = b.unit_normal();
        for m in 0..nm {
            for &s in &LINK_SAMPLES {
                let p = at(m, s);
                let d = b.signed_distance(&p);
                if d < best.0 && d > -BOARD_DEPTH_M && b.contains_projection(&p) {
                    best = (d, m, s, n);
                }
            }
        }
    }
    if let Some(g) = grad {
        g.fill(0.0);
        let (d, m, s, dir) = best;
        // Beyond `within` the distance is not wanted: nor its gradient.
        if d.is_finite() && !(within.is_finite() && d > within) {
            link_point_gradient(model, ws, m, s, dir, g);
            let p = at(m, s);
            let k = model.platform_index();
            let r = p - ws.frames[0].translation.vector;
            g[k] = dir.x;
            g[k + 1] = dir.y;
            g[k + 2] = dir.dot(&Vector3::new(-r.y, r.x, 0.0));
        }
    }
    best.0
}

/// Adds to `g` (over q) the arm coordinates' part of the gradient of a distance along the unit
/// `dir` at the point a fraction `s` along link m (chain node m to m + 1, as
/// [`arm_distance`] numbers them).
fn link_point_gradient(
    model: &Wmm,
    ws: &Workspace,
    m: usize,
    s: f64,
    dir: Vector3<f64>,
    g: &mut [f64],
) {
    let node = |m: usize| ws.frames[1 + m].translation.vector;
    // ∂(node)/∂q_i: joint i moves node n when i < n − 1 (or i = n − 1 for a prismatic joint);
    // the point's column blends its two nodes'.
    let column = |n: usize, i: usize, joint: &crate::model::Joint| {
        let f = &ws.frames[2 + i];
        let z = f.rotation * joint.axis.into_inner();
        let moved = i + 1 < n || (i + 1 == n && joint.kind == JointKind::Prismatic);
        match joint.kind {
            _ if !moved => Vector3::zeros(),
            JointKind::Revolute => z.cross(&(node(n) - f.translation.vector)),
            JointKind::Prismatic => z,
        }
    };
    // A mimic joint's column adds, times its multiplier, to its coordinate's.
    for (i, joint) in model.arm.joints.iter().enumerate() {
        let col = column(m, i, joint) * (1.0 - s) + column(m + 1, i, joint) * s;
        let c = model.coupling(i);
        g[c.coord] += c.scale * dir.dot(&col);
    }
}

/// The arm's clearance from its own platform, m, as the collision check sees it: a link's
/// point (radius r) collides when it is lower than r beneath the platform's top and within r
/// of the footprint. Over the links but the first (the one standing on the platform), sampled
/// at [`LINK_SAMPLES`] and at the tool point, the least of: above that height and over the
/// footprint, the height above it; beneath it, the horizontal distance beyond the footprint
/// (points above it and beside the footprint have nothing under them). With `grad`, the
/// nearest point's gradient over q: the arm coordinates' alone (the platform carries its volume
/// with it). ∞ where no point is over or beneath the footprint.
pub(crate) fn platform_self_distance(model: &Wmm, ws: &Workspace, grad: Option<&mut [f64]>) -> f64 {
    let nc = model.n_chain();
    let node = |m: usize| ws.frames[1 + m].translation.vector;
    let at = |m: usize, s: f64| node(m) * (1.0 - s) + node(m + 1) * s;
    let (c, _) = footprint_centre(model, ws);
    let (radius, top) = (model.footprint.radius(), model.arm.mount.translation.z);
    let mut best = (f64::INFINITY, 0usize, 0.0, Vector3::zeros());
    for m in 1..=nc {
        let r = model.collision.radius(m);
        // The tool point closes the last link.
        let last = (m == nc).then_some(1.0);
        for s in LINK_SAMPLES.iter().copied().chain(last) {
            let p = at(m, s);
            let (dx, dy) = (p.x - c[0], p.y - c[1]);
            let horizontal = (dx * dx + dy * dy).sqrt();
            let (d, dir) = if p.z >= top - r {
                if horizontal >= radius + r {
                    continue;
                }
                (p.z - (top - r), Vector3::z())
            } else if horizontal > 0.0 {
                let u = Vector3::new(dx / horizontal, dy / horizontal, 0.0);
                (horizontal - (radius + r), u)
            } else {
                (-(radius + r), Vector3::x())
            };
            if d < best.0 {
                best = (d, m, s, dir);
            }
        }
    }
    if let Some(g) = grad {
        g.fill(0.0);
        let (d, m, s, dir) = best;
        if d.is_finite() {
            link_point_gradient(model, ws, m, s, dir, g);
        }
    }
    best.0
}

/// The joint-limit potential Σ ((2q − q⁺ − q⁻)/(q⁺ − q⁻))² (0 mid-range, 1 at a limit) with its
/// gradient; returns (P, margin) where the margin is the smallest distance of a listed revolute
/// joint to a limit, rad. Continuous joints (no finite limits) do not count.
pub(crate) fn joint_limits(
    model: &Wmm,
    joints: &[usize],
    q: &[f64],
    grad: Option<&mut [f64]>,
) -> (f64, f64) {
    let mut p = 0.0;
    let mut margin = f64::INFINITY;
    let mut g = grad;
    if let Some(g) = g.as_deref_mut() {
        g.fill(0.0);
    }
    for &j in joints {
        let l = model.arm_limits(j);
        let range = l.upper - l.lower;
        // A continuous joint has no position limit: nothing to keep it from.
        if !range.is_finite() {
            continue;
        }
        let x = (2.0 * q[j] - l.upper - l.lower) / range;
        p += x * x;
        if let Some(g) = g.as_deref_mut() {
            g[j] = 4.0 * x / range;
        }
        if model.arm_joint(j).kind == JointKind::Revolute {
            margin = margin.min((q[j] - l.lower).min(l.upper - q[j]));
        }
    }
    (p, margin)
}

/// Scratch space of the manipulability gradient, sized once.
#[derive(Debug, Clone)]
pub(crate) struct ManipBuffers {
    /// ∂J̄/∂q_k, 6 × n_mob (the twist's rows), 7 under `position_yaw` (then the yaw rate's).
    pub(crate) dj: DMatrix<f64>,
    /// M = J̄J̄ᵀ, then its Cholesky factor (lower).
    pub(crate) l: DMatrix<f64>,
    /// G = M⁻¹J̄, m × n_mob.
    pub(crate) g: DMatrix<f64>,
    /// G's rows scattered on J̄'s: each column's weights on its linear, angular and yaw-rate
    /// rows (zero off the operational rows), for [`Wmm::jbar_derivative_contract`].
    w_lin: Vec<Vector3<f64>>,
    w_ang: Vec<Vector3<f64>>,
    w_yaw: Vec<f64>,
    /// Its scratch (one vector per chain joint) and output (one value per column).
    chain: Vec<Vector3<f64>>,
    arm: Vec<f64>,
}

impl ManipBuffers {
    /// For the operational rows of `ws`.
    pub(crate) fn new(ws: &Workspace) -> Self {
        let (m, nmob) = (ws.jbar.nrows(), ws.jbar.ncols());
        let rows = if ws.op.rows().contains(&crate::model::YAW_RATE_ROW) {
            crate::model::YAW_RATE_ROW + 1
        } else {
            6
        };
        ManipBuffers {
            dj: DMatrix::zeros(rows, nmob),
            l: DMatrix::zeros(m, m),
            g: DMatrix::zeros(m, nmob),
            w_lin: vec![Vector3::zeros(); nmob],
            w_ang: vec![Vector3::zeros(); nmob],
            w_yaw: vec![0.0; nmob],
            // The frames are the chain's joints, three more (platform, arm base, tool).
            chain: vec![Vector3::zeros(); ws.frames.len().saturating_sub(3)],
            arm: vec![0.0; nmob],
        }
    }
}

/// The manipulability w = √det(J̄J̄ᵀ) and, with `grad`, the gradient of P = −ln w:
/// ∂P/∂q_k = −Σ_ic (M⁻¹J̄)_ic ∂J̄_ic/∂q_k: over the arm coordinates and the heading all at
/// once ([`Wmm::jbar_derivative_contract`], O(n_chain)), the steering angles from each
/// ∂J̄/∂q_k whole ([`Wmm::jbar_derivative_into`]).
pub(crate) fn manipulability(
    model: &Wmm,
    ws: &Workspace,
    q: &[f64],
    b: &mut ManipBuffers,
    grad: Option<&mut [f64]>,
) -> f64 {
    let (m, nmob) = (ws.jbar.nrows(), ws.jbar.ncols());
    // w = √det M = Π L_ii of the Cholesky factor L of M = J̄J̄ᵀ, left in `b.l`.
    let w = ws.manipulability(&mut b.l);
    if w == 0.0 {
        if let Some(g) = grad {
            g.fill(0.0);
        }
        return 0.0;
    }
    let Some(grad) = grad else {
        return w;
    };
    // G = M⁻¹ J̄: the transpose of J̄⋆ when that is J̄ᵀM⁻¹ (one factorisation, the
    // pseudo-inverse's), else column by column (columns are contiguous).
    if ws.pinv_is_gram_inverse() {
        b.g.tr_copy_from(&ws.pinv);
    } else {
        b.g.copy_from(&ws.jbar);
        for c in 0..nmob {
            cholesky_solve(&b.l, &mut b.g.as_mut_slice()[c * m..(c + 1) * m]);
        }
    }
    grad.fill(0.0);
    let rows = ws.op.rows();
    let nm = model.n_arm();
    let yaw = rows.contains(&crate::model::YAW_RATE_ROW);
    b.w_lin.fill(Vector3::zeros());
    b.w_ang.fill(Vector3::zeros());
    b.w_yaw.fill(0.0);
    for (i, &r) in rows.iter().enumerate() {
        for c in 0..nmob {
            let g = b.g[(i, c)];
            match r {
                0..3 => b.w_lin[c][r] = g,
                3..6 => b.w_ang[c][r - 3] = g,
                _ => b.w_yaw[c] = g,
            }
        }
    }
    let heading = model.heading_index();
    grad[heading] = -model.jbar_derivative_contract(
        &ws.frames,
        &ws.s,
        &b.w_lin,
        &b.w_ang,
        yaw.then_some(&b.w_yaw[..]),
        &mut b.chain,
        &mut b.arm,
    );
    for (g, a) in grad[..nm].iter_mut().zip(&b.arm) {
        *g = -a;
    }
    let steer = model.steer_index();
    for (k, g) in grad.iter_mut().enumerate().skip(steer) {
        model.jbar_derivative_into(&ws.frames, &ws.s, q, k, &mut b.dj);
        let mut dot = 0.0;
        for (i, &r) in rows.iter().enumerate() {
            for c in 0..nmob {
                dot += b.g[(i, c)] * b.dj[(r, c)];
            }
        }
        *g = -dot;
    }
    w
}

/// Signed distance from the tool to a scene surface's plane, m (positive on the normal's side);
/// the nearest surface when `name` is `None`. ∞ without a scene or surface.
pub fn surface_distance(ws: &Workspace, scene: Option<&Scene>, name: Option<&str>) -> f64 {
    let Some(scene) = scene else {
        return f64::INFINITY;
    };
    let p = ws.frames[ws.frames.len() - 1].translation.vector;
    let mut best = f64::INFINITY;
    for s in &scene.surfaces {
        if name.is_some_and(|n| n != s.name) {
            continue;
        }
        let d = s.signed_distance(&p);
        if d.abs() < best.abs() {
            best = d;
        }
    }
    best
}

/// The unit normal an impact-reduction constraint reduces the impact along: a scene
/// surface's, or the one written (already unit).
pub(crate) fn impact_normal(direction: &ir::Direction, env: &Env<'_>) -> Vector3<f64> {
    match direction {
        ir::Direction::Surface(name) => env
            .scene
            .and_then(|s| s.surface(name))
            .map_or(Vector3::x(), Surface::unit_normal),
        ir::Direction::Vector(v) => Vector3::new(v[0], v[1], v[2]),
    }
}

/// The smoothing length ℓ of the tip-over potential, m: P = ℓ ln Σ_e exp(−d_e / ℓ) over the
/// support polygon's edges, within ℓ ln(edges) of minus the margin, and smooth where the
/// nearest edge changes (an edge 3ℓ farther than the nearest weighs 5 % of it).
pub const TIP_SMOOTHING_M: f64 = 0.02;

/// Scratch of the tip-over potential, sized once: the contact points in the platform frame,
/// the support polygon over them, the payload the tool carries.
#[derive(Debug, Clone)]
pub(crate) struct TipBuffers {
    /// The payload at the tool, in the tool frame (mass 0: none).
    pub(crate) payload: crate::model::Body,
    /// Contact points in the platform frame (the wheels' then the support points), each one's
    /// derivative along its castor's or steerable wheel's angle, and that angle's coordinate.
    points: Vec<nalgebra::Vector2<f64>>,
    d_points: Vec<nalgebra::Vector2<f64>>,
    coord: Vec<Option<usize>>,
    /// The support polygon: its vertices (counter-clockwise) and which point each is.
    order: Vec<usize>,
    hull: Vec<usize>,
    pub(crate) polygon: Vec<nalgebra::Vector2<f64>>,
    /// The gradient's edge normals (world) and weights, one per polygon edge.
    normals: Vec<nalgebra::Vector2<f64>>,
    weights: Vec<f64>,
}

impl TipBuffers {
    pub(crate) fn new(model: &Wmm) -> Self {
        let k = model.wheels.len() + model.ground.support.len();
        TipBuffers {
            payload: model
                .payload
                .clone()
                .unwrap_or_else(crate::model::Body::none),
            points: vec![nalgebra::Vector2::zeros(); k],
            d_points: vec![nalgebra::Vector2::zeros(); k],
            coord: vec![None; k],
            order: (0..k).collect(),
            hull: Vec::with_capacity(2 * k + 2),
            polygon: Vec::with_capacity(2 * k + 2),
            normals: Vec::with_capacity(2 * k + 2),
            weights: Vec::with_capacity(2 * k + 2),
        }
    }

    /// The contact points at q in the platform frame (as [`crate::dynamics::Tree::whole`] puts
    /// the wheels: a castor's contact trails its steering axis by d, turned by its angle) and
    /// the support polygon over them, without allocating.
    fn support(&mut self, model: &Wmm, q: &[f64]) {
        use crate::model::WheelKind;
        let (mut k_oc, mut k_c) = (0, 0);
        for (i, w) in model.wheels.iter().enumerate() {
            let (sa, ca) = w.alpha.sin_cos();
            let centre = nalgebra::Vector2::new(w.l * ca, w.l * sa);
            let (trail, coord) = match w.kind {
                WheelKind::Castor { d } => {
                    k_oc += 1;
                    (
                        nalgebra::Vector2::new(sa, -ca) * d,
                        Some(model.castor_index() + k_oc - 1),
                    )
                }
                WheelKind::Steerable => {
                    k_c += 1;
                    (
                        nalgebra::Vector2::zeros(),
                        Some(model.steer_index() + k_c - 1),
                    )
                }
                WheelKind::Fixed | WheelKind::Swedish { .. } => (nalgebra::Vector2::zeros(), None),
            };
            let t = match coord {
                Some(c) => {
                    let (sb, cb) = q[c].sin_cos();
                    nalgebra::Vector2::new(cb * trail.x - sb * trail.y, sb * trail.x + cb * trail.y)
                }
                None => trail,
            };
            self.points[i] = centre + t;
            // ∂(R(β) t₀)/∂β = e_z × R(β) t₀.
            self.d_points[i] = nalgebra::Vector2::new(-t.y, t.x);
            self.coord[i] = coord;
        }
        let nw = model.wheels.len();
        for (j, &[x, y]) in model.ground.support.iter().enumerate() {
            self.points[nw + j] = nalgebra::Vector2::new(x, y);
        }
        // Andrew's monotone chain over indices (sorting in place allocates nothing).
        let p = &self.points;
        self.order
            .sort_unstable_by(|&a, &b| p[a].x.total_cmp(&p[b].x).then(p[a].y.total_cmp(&p[b].y)));
        let cross = |o: usize, a: usize, b: usize| {
            (p[a].x - p[o].x) * (p[b].y - p[o].y) - (p[a].y - p[o].y) * (p[b].x - p[o].x)
        };
        self.hull.clear();
        for pass in 0..2 {
            let start = self.hull.len();
            for n in 0..self.order.len() {
                let x = if pass == 0 {
                    self.order[n]
                } else {
                    self.order[self.order.len() - 1 - n]
                };
                while self.hull.len() >= start + 2
                    && cross(
                        self.hull[self.hull.len() - 2],
                        self.hull[self.hull.len() - 1],
                        x,
                    ) <= 1e-12
                {
                    self.hull.pop();
                }
                self.hull.push(x);
            }
            self.hull.pop();
        }
        if self.hull.len() < 3 {
            self.hull.clear();
        }
        self.polygon.clear();
        self.polygon.extend(self.hull.iter().map(|&k| p[k]));
    }
}

/// The weighted edge normals (world, horizontal) a gradient of the centre of mass is taken
/// along, and the gradient over q it is written into.
type Along<'a> = (&'a [nalgebra::Vector2<f64>], &'a [f64], &'a mut [f64]);

/// The whole robot's centre of mass (the payload's with it) in the world, and with `grad` the
/// gradient of its (x, y) along `dir` (world, horizontal) over q: the arm coordinates move
/// the links beyond them (∂(M c)/∂θ_j = z_j × (Σ_{b ≥ j} m_b (c_b − o_j)) for a revolute
/// joint, z_j Σ_{b ≥ j} m_b for a prismatic one); the wheels' masses are the platform's.
fn centre_of_mass(
    model: &Wmm,
    ws: &Workspace,
    payload: &crate::model::Body,
    dir: Option<Along<'_>>,
) -> Vector3<f64> {
    let f = &ws.frames;
    let nc = model.n_chain();
    let tool = &f[f.len() - 1];
    // From the tool back to the arm's base: the mass and first moment beyond each joint.
    let mut mass = payload.mass;
    let mut moment = (tool * nalgebra::Point3::from(payload.com)).coords * payload.mass;
    let mut out = dir;
    if let Some((_, _, g)) = out.as_mut() {
        g.fill(0.0);
    }
    for j in (0..nc).rev() {
        let joint = &model.arm.joints[j];
        let b = &joint.link;
        mass += b.mass;
        moment += (f[2 + j] * nalgebra::Point3::from(b.com)).coords * b.mass;
        if let Some((normals, weights, g)) = out.as_mut() {
            let z = f[2 + j].rotation * joint.axis.into_inner();
            let d = match joint.kind {
                JointKind::Revolute => z.cross(&(moment - f[2 + j].translation.vector * mass)),
                JointKind::Prismatic => z * mass,
            };
            let c = model.coupling(j);
            // Σ_e w_e n_eᵀ ∂(M c)_xy, divided by M below.
            let along: f64 = normals
                .iter()
                .zip(weights.iter())
                .map(|(n, w)| w * (n.x * d.x + n.y * d.y))
                .sum();
            g[c.coord] += c.scale * along;
        }
    }
    let platform = &model.platform;
    let total = mass + platform.mass;
    moment += (f[0] * nalgebra::Point3::from(platform.com)).coords * platform.mass;
    if let Some((_, _, g)) = out.as_mut() {
        for x in g.iter_mut() {
            *x /= total;
        }
    }
    moment / total
}

/// The tip-over potential P = ℓ ln Σ_e exp(−d_e/ℓ) ([`TIP_SMOOTHING_M`]) of the whole robot's
/// centre of mass (with the payload) over the support polygon's edges e (d_e its signed
/// distance to the edge's line, positive inside), at rest: the ZMP of a robot standing still
/// is below its centre of mass. Returns (P, margin): the margin is its signed distance to the
/// polygon's boundary ([`crate::dynamics::stability::tip_margin`]), the tip-over margin at
/// rest, −∞ without a polygon (then P = 0 and no gradient). With `grad`, ∇P over q:
/// −Σ_e w_e ∇d_e with w_e the softmax weights, through the centre of mass (the arm
/// coordinates) and the edges' ends (a castor's or steerable wheel's angle moves its contact
/// point); the platform's pose moves both together and has none.
pub(crate) fn tip_over(
    model: &Wmm,
    ws: &Workspace,
    q: &[f64],
    b: &mut TipBuffers,
    grad: Option<&mut [f64]>,
) -> (f64, f64) {
    b.support(model, q);
    let n = b.polygon.len();
    if n < 3 {
        if let Some(g) = grad {
            g.fill(0.0);
        }
        return (0.0, f64::NEG_INFINITY);
    }
    let c_world = centre_of_mass(model, ws, &b.payload, None);
    // The centre of mass in the platform frame (the polygon's).
    let p0 = &ws.frames[0];
    let local = p0.inverse_transform_vector(&(c_world - p0.translation.vector));
    let c = nalgebra::Vector2::new(local.x, local.y);
    let edge = |k: usize| {
        let (a, e) = (b.polygon[k], b.polygon[(k + 1) % n] - b.polygon[k]);
        (e.x * (c.y - a.y) - e.y * (c.x - a.x)) / e.norm()
    };
    let dmin = (0..n).map(edge).fold(f64::INFINITY, f64::min);
    let l = TIP_SMOOTHING_M;
    let sum: f64 = (0..n).map(|k| (-(edge(k) - dmin) / l).exp()).sum();
    let p = -dmin + l * sum.ln();
    let margin = crate::dynamics::stability::tip_margin(&c, &b.polygon);
    let Some(g) = grad else {
        return (p, margin);
    };
    // ∇P = −Σ_e w_e ∇d_e. Through the centre of mass: ∂d_e/∂c = n_e (the inward normal),
    // in the world R(ϑ) n_e; the weights ride along with the normals (at most one per edge).
    let ex = p0.rotation * Vector3::x();
    let (co, s) = (ex.x, ex.y);
    let rot =
        |v: nalgebra::Vector2<f64>| nalgebra::Vector2::new(co * v.x - s * v.y, s * v.x + co * v.y);
    // Within the capacity reserved for the hull: no allocation.
    let (mut normals, mut weights) = (
        std::mem::take(&mut b.normals),
        std::mem::take(&mut b.weights),
    );
    normals.clear();
    weights.clear();
    for k in 0..n {
        let e = b.polygon[(k + 1) % n] - b.polygon[k];
        normals.push(rot(nalgebra::Vector2::new(-e.y, e.x) / e.norm()));
        weights.push(-(-(edge(k) - dmin) / l).exp() / sum);
    }
    centre_of_mass(model, ws, &b.payload, Some((&normals, &weights, g)));
    // Through the edges' ends: d(a, b) = cross(e, c − a)/|e|, e = b − a, r = c − a:
    // ∂d/∂b = (r_y, −r_x)/|e| − d e/|e|², ∂d/∂a = −∂d/∂b − n.
    for (k, &w) in weights.iter().enumerate() {
        let (ia, ib) = (b.hull[k], b.hull[(k + 1) % n]);
        let (a, e) = (b.points[ia], b.points[ib] - b.points[ia]);
        let len = e.norm();
        let r = c - a;
        let d = (e.x * r.y - e.y * r.x) / len;
        let db = nalgebra::Vector2::new(r.y, -r.x) / len - e * (d / (len * len));
        let da = -db - nalgebra::Vector2::new(-e.y, e.x) / len;
        for (i, dd) in [(ia, da), (ib, db)] {
            if let Some(coord) = b.coord[i] {
                g[coord] += w * dd.dot(&b.d_points[i]);
            }
        }
    }
    (b.normals, b.weights) = (normals, weights);
    (p, margin)
}

/// The smoothing of the slip potential: P = ℓ ln Σ_i exp(−s_i/ℓ) over the wheels' slip
/// margins s_i (plain numbers), ℓ = 0.05.
pub const SLIP_SMOOTHING: f64 = 0.05;

/// What the slip potential holds from the last measurement of the margins
/// ([`crate::dynamics::stability::margins`], made by the run loop each tick): each wheel's
/// tangential force |f_t| (N; the motion's, which the configuration does not change) and each
/// contact point's normal load beyond its static share (the accelerations' part, N).
#[derive(Debug, Clone)]
pub(crate) struct GripBuffers {
    force: Vec<f64>,
    extra: Vec<f64>,
    /// The static loads at the configuration last evaluated, and their scratch.
    pub(crate) loads: Vec<f64>,
    g: DMatrix<f64>,
    /// The gradient's weight of each point's load (zero but for the wheels with μ).
    a: Vec<f64>,
}

impl GripBuffers {
    pub(crate) fn new(model: &Wmm) -> Self {
        let k = model.wheels.len() + model.ground.support.len();
        GripBuffers {
            force: vec![0.0; model.wheels.len()],
            extra: vec![0.0; k],
            loads: vec![0.0; k],
            g: DMatrix::zeros(3, k),
            a: vec![0.0; k],
        }
    }
}

/// The whole robot's mass, the payload's with it, kg.
fn total_mass(model: &Wmm, payload: &crate::model::Body) -> f64 {
    model.platform.mass + payload.mass + model.arm.joints.iter().map(|j| j.link.mass).sum::<f64>()
}

/// The static normal loads at q into `grip.loads` (the minimum-norm loads on the contact
/// points that carry the weight at the centre of mass c: G N = M g (1, c_y, −c_x), G's
/// columns (1, p_y, −p_x), all in the platform frame): N = Gᵀ y, y = (G Gᵀ)⁻¹ b. `None` when
/// the points do not span the plane.
fn static_loads(
    model: &Wmm,
    ws: &Workspace,
    tip: &TipBuffers,
    grip: &mut GripBuffers,
) -> Option<StaticLoads> {
    let c_world = centre_of_mass(model, ws, &tip.payload, None);
    let p0 = &ws.frames[0];
    let local = p0.inverse_transform_vector(&(c_world - p0.translation.vector));
    let c = nalgebra::Vector2::new(local.x, local.y);
    for (k, p) in tip.points.iter().enumerate() {
        grip.g[(0, k)] = 1.0;
        grip.g[(1, k)] = p.y;
        grip.g[(2, k)] = -p.x;
    }
    let mut ggt = nalgebra::Matrix3::zeros();
    for col in grip.g.column_iter() {
        let v = Vector3::new(col[0], col[1], col[2]);
        ggt += v * v.transpose();
    }
    let chol = ggt.cholesky()?;
    let weight = total_mass(model, &tip.payload) * 9.81;
    let y = chol.solve(&(Vector3::new(1.0, c.y, -c.x) * weight));
    for (k, col) in grip.g.column_iter().enumerate() {
        grip.loads[k] = col[0] * y.x + col[1] * y.y + col[2] * y.z;
    }
    Some(StaticLoads { chol, y })
}

/// What [`static_loads`] solved with: the Cholesky factor of G Gᵀ and y = (G Gᵀ)⁻¹ b.
struct StaticLoads {
    chol: nalgebra::Cholesky<f64, nalgebra::U3>,
    y: Vector3<f64>,
}

/// Holds what the slip potential keeps of a measurement at q (`ws` evaluated there): each
/// wheel's |f_t| and each point's load beyond its static share at q.
pub(crate) fn hold_grip(
    model: &Wmm,
    ws: &Workspace,
    q: &[f64],
    tip: &mut TipBuffers,
    grip: &mut GripBuffers,
    tangential: &[nalgebra::Vector2<f64>],
    normal: &[f64],
) {
    tip.support(model, q);
    let ok = static_loads(model, ws, tip, grip).is_some();
    for (f, t) in grip.force.iter_mut().zip(tangential) {
        *f = t.norm();
    }
    for ((e, &n), &s) in grip.extra.iter_mut().zip(normal).zip(&grip.loads) {
        *e = if ok { n - s } else { 0.0 };
    }
}

/// The slip potential P = ℓ ln Σ_i exp(−s_i/ℓ) ([`SLIP_SMOOTHING`]) over the wheels with a
/// friction coefficient, s_i = 1 − F_i / (μ_i N_i(q)) with F_i the tangential force held
/// ([`hold_grip`]) and N_i(q) the static load at q plus the part held: at the measured
/// configuration its slip margins are the measured ones, and moving the centre of mass
/// towards a wheel that needs grip raises its load. Returns (P, margin): the least s_i (1
/// before a measurement: no tangential force). With `grad`, ∇P over q: through the centre of
/// mass (∂N/∂q_k = Gᵀ(GGᵀ)⁻¹ ∂b/∂q_k) and the castors' contact points (∂G).
pub(crate) fn slip(
    model: &Wmm,
    ws: &Workspace,
    q: &[f64],
    tip: &mut TipBuffers,
    grip: &mut GripBuffers,
    grad: Option<&mut [f64]>,
) -> (f64, f64) {
    tip.support(model, q);
    let zero = |grad: Option<&mut [f64]>| {
        if let Some(g) = grad {
            g.fill(0.0);
        }
    };
    let Some(StaticLoads { chol, y }) = static_loads(model, ws, tip, grip) else {
        zero(grad);
        return (0.0, 1.0);
    };
    let weight = total_mass(model, &tip.payload) * 9.81;
    // A load below a thousandth of the weight counts as that (the margin stays finite).
    let floor = 1e-3 * weight;
    let margin_of = |i: usize, mu: f64| {
        let n = (grip.loads[i] + grip.extra[i]).max(floor);
        1.0 - grip.force[i] / (mu * n)
    };
    let wheels = || {
        model
            .ground
            .mu
            .iter()
            .enumerate()
            .filter_map(|(i, mu)| mu.map(|m| (i, m)))
    };
    let least = wheels()
        .map(|(i, mu)| margin_of(i, mu))
        .fold(f64::INFINITY, f64::min);
    if !least.is_finite() {
        zero(grad);
        return (0.0, 1.0);
    }
    let l = SLIP_SMOOTHING;
    let sum: f64 = wheels()
        .map(|(i, mu)| (-(margin_of(i, mu) - least) / l).exp())
        .sum();
    let p = -least + l * sum.ln();
    let Some(g) = grad else {
        return (p, least);
    };
    // ∇P = Σ_i a_i ∇N_i, a_i = −w_i F_i / (μ_i N_i²) (0 where the load is at its floor).
    let mut a = std::mem::take(&mut grip.a);
    a.fill(0.0);
    for (i, mu) in wheels() {
        let n = grip.loads[i] + grip.extra[i];
        if n > floor {
            let w = (-(margin_of(i, mu) - least) / l).exp() / sum;
            a[i] = -w * grip.force[i] / (mu * n * n);
        }
    }
    // Through the centre of mass: Σ_i a_i (Gᵀ(GGᵀ)⁻¹ ∂b)_i = vᵀ ∂b with v = (GGᵀ)⁻¹ G a, and
    // ∂b = M g (0, ∂c_y, −∂c_x): the gradient of M g (v_y c_y − v_z c_x) — the centre of mass's
    // along M g (−v_z, v_y) in the platform frame, rotated into the world.
    let mut ga = Vector3::zeros();
    for (col, ak) in grip.g.column_iter().zip(&a) {
        ga += Vector3::new(col[0], col[1], col[2]) * *ak;
    }
    let v = chol.solve(&ga);
    let ex = ws.frames[0].rotation * Vector3::x();
    let (co, s) = (ex.x, ex.y);
    let along = nalgebra::Vector2::new(-v.z, v.y) * weight;
    let world = [nalgebra::Vector2::new(
        co * along.x - s * along.y,
        s * along.x + co * along.y,
    )];
    centre_of_mass(model, ws, &tip.payload, Some((&world, &[1.0], g)));
    // Through a castor's point p (column p of G moves by e = (0, ∂p_y, −∂p_x)): with
    // N = Gᵀy, y = H b, H = (GGᵀ)⁻¹, ∂N = e_p (eᵀy) − GᵀH (e N_p + g_p (eᵀy)), so
    // aᵀ∂N = a_p (eᵀy) − (G a)ᵀ H (e N_p + g_p (eᵀy)).
    let h_ga = v;
    for p in 0..tip.points.len() {
        let Some(coord) = tip.coord[p] else {
            continue;
        };
        let d = tip.d_points[p];
        let e = Vector3::new(0.0, d.y, -d.x);
        let ey = e.dot(&y);
        let col = grip.g.column(p);
        let gp = Vector3::new(col[0], col[1], col[2]);
        let ap = a.get(p).copied().unwrap_or(0.0);
        g[coord] += ap * ey - h_ga.dot(&(e * grip.loads[p] + gp * ey));
    }
    grip.a = a;
    (p, least)
}
