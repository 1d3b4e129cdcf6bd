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
