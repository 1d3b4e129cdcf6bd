//! The safety layer: the floor beneath the paper's potentials, between the controller and every
//! backend, whatever the mission declares (docs/safety.md). Each tick it bounds the command so
//! that no joint is driven past its position limit (it may still brake to a stop short of it at
//! its braking deceleration, a margin before the limit), no input exceeds its velocity limit,
//! and neither the platform's footprint nor the arm's links close in on an obstacle the
//! controller knows of (and, for the platform, a board) nearer than the robot file's
//! `clearance`. The bounds are half-spaces on the mobility inputs `g · u ≤ b` with `b ≥ 0`;
//! a command outside them is projected onto each in turn, in the null space of the operational
//! Jacobian J̄ where it can be (the task keeps its motion: a joint stopped at its limit hands
//! its share of the motion to the others), along the bound's own direction where it cannot,
//! and scaled towards zero if a few rounds of projections leave it outside. Under `control
//! torque` the same bounds hold the velocity one period ahead, u + u̇ dt, through the
//! commanded accelerations.

use nalgebra::DMatrix;

use crate::{
    control::{
        limits::input_limits,
        reactive::{
            Now,
            potentials::{
                Env, arm_distance, centre_gradient, cylinder_distance, footprint_centre,
                named_platform_clearances, platform_clearances, platform_self_distance,
            },
        },
    },
    dynamics::{DynWorkspace, Tree},
    linalg::{cholesky_in_place, cholesky_solve},
    model::{JointKind, Wmm, kin::Workspace},
};

/// A revolute joint stops this short of its limit, rad.
pub const JOINT_MARGIN_RAD: f64 = 0.005;
/// A prismatic joint stops this short of its limit, m.
pub const JOINT_MARGIN_M: f64 = 0.002;
/// The deceleration at which the platform and the arm brake before an obstacle's clearance,
/// m/s².
pub const OBSTACLE_DECELERATION: f64 = 1.0;
/// A joint brakes at this fraction of what its effort limit gives its inertia at the start
/// (the rest holds gravity and the coupling with the other joints).
pub const BRAKE_EFFORT_FRACTION: f64 = 0.5;
/// Obstacles farther than this beyond the clearance are not bounded this tick, m.
pub const OBSTACLE_RANGE_M: f64 = 0.3;
/// A measured joint position beyond its limit by more than this (rad or m: the sensors' own
/// resolution) is a fault.
pub const BEYOND_TOLERANCE: f64 = 1e-3;
/// A bound is kept in the null space of J̄ when g · N g exceeds this share of |g|² (below, the
/// other inputs could take over only at a very high rate, or J̄ is damped near a singularity).
const NULL_SHARE: f64 = 1e-3;
/// ε = λ² of the damped inverse (J̄_F J̄_Fᵀ + ε I)⁻¹ (λ ≈ 0.03): the inputs left free
/// approach a singularity of J̄_F as they take over, and their share stays bounded there.
const FREE_DAMPING: f64 = 1e-3;
/// A command beyond a bound by less than this (relative) is within it: the controller's own
/// scaling into the velocity limits rounds.
const SLACK: f64 = 1e-9;
/// The stop margin of the arm's links from its own platform, m: none (the collision check's
/// own geometry, contact allowed, as a task may put the tool on the platform's top; the
/// robot's own geometry is known exactly, unlike an obstacle's).
pub const SELF_CLEARANCE_M: f64 = 0.0;
/// Rounds of projections before the command is scaled into the bounds.
const ROUNDS: usize = 8;

/// What bounded the command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bound {
    /// Arm coordinate k, towards its upper or lower position limit.
    Upper(usize),
    Lower(usize),
    /// Input k at its velocity limit.
    Speed(usize),
    /// The footprint towards the obstacle or board (its name given by [`Safety::name`]).
    Platform,
    /// The arm's links towards an obstacle.
    Arm,
    /// The arm's links (but the first) towards its own platform's volume.
    SelfPlatform,
}

/// The bound that acted this tick, and how far it held the command back: the allowed rate
/// over the commanded one along the bound (0: stopped, 1: not held back).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Acted {
    pub bound: Bound,
    pub scale: f64,
}

/// One half-space g · x ≤ b over the mobility inputs.
#[derive(Debug, Clone)]
struct Plane {
    g: Vec<f64>,
    b: f64,
    bound: Bound,
}

/// The layer's bounds and buffers, sized once.
#[derive(Debug, Clone)]
pub struct Safety {
    /// Per arm coordinate: the braking deceleration and the stop margin.
    decel: Vec<f64>,
    margin: Vec<f64>,
    clearance: f64,
    link_radius: f64,
    /// The time constant of the last approach to a stop point: four times the drives' lag.
    settle: f64,
    /// Per mobility input: the velocity bounds lo ≤ x ≤ hi of this tick, and the inputs' limits.
    lo: Vec<f64>,
    hi: Vec<f64>,
    c_max: Vec<f64>,
    /// The obstacle half-spaces of this tick (the first `n_planes` of the pool).
    planes: Vec<Plane>,
    n_planes: usize,
    gq: Vec<f64>,
    dir: Vec<f64>,
    unit: Vec<f64>,
    /// The inputs fixed at a bound in this projection, and the factor of J̄_F J̄_Fᵀ over the
    /// others (stale when the set changed; ok when it factored).
    fixed: Vec<bool>,
    gram: DMatrix<f64>,
    free_stale: bool,
    free_ok: bool,
}

/// The rate at which a distance `d` beyond the stop point may close: what brakes to a stop at
/// `decel` within it, and near it d / `settle` (an approach that settles in `settle`, at least
/// one period: a drive lagging by τ follows it without overshoot when `settle` ≥ 4τ); past it
/// (negative d) the rate back, d / `settle`.
fn allowed(d: f64, decel: f64, settle: f64) -> f64 {
    if d <= 0.0 {
        d / settle
    } else {
        (2.0 * decel * d).sqrt().min(d / settle)
    }
}

impl Safety {
    /// For `model` starting at `q0`, with m operational coordinates: each joint's braking deceleration from its effort limit and
    /// its inertia there (and what the drive's bandwidth lets it stop within its margin).
    pub fn new(model: &Wmm, q0: &[f64], m: usize) -> Self {
        let nm = model.n_arm();
        let nmob = nm + model.delta_mob();
        let tree = Tree::whole(model);
        let mut dynamics = DynWorkspace::new(model, &tree);
        dynamics.reduced(model, &tree, q0, &vec![0.0; model.ndof()]);
        let bw = model.actuation.bandwidth;
        let margin: Vec<f64> = (0..nm)
            .map(|k| match model.arm_joint(k).kind {
                JointKind::Revolute => JOINT_MARGIN_RAD,
                JointKind::Prismatic => JOINT_MARGIN_M,
            })
            .collect();
        let decel = (0..nm)
            .map(|k| {
                // The velocity loop lags by 1/bw: braking at a it runs a/bw² past the stop
                // point, within half the margin at this bound.
                let lag = 0.5 * bw * bw * margin[k];
                let inertia = dynamics.a_bar[(k, k)];
                let effort = BRAKE_EFFORT_FRACTION * model.arm_limits(k).effort / inertia;
                if effort.is_finite() && effort > 0.0 {
                    effort.min(lag)
                } else {
                    lag
                }
            })
            .collect();
        Safety {
            decel,
            margin,
            clearance: model.collision.clearance,
            settle: 4.0 / bw,
            link_radius: model.collision.max_radius(),
            lo: vec![0.0; nmob],
            hi: vec![0.0; nmob],
            c_max: vec![0.0; model.ndof()],
            planes: Vec::new(),
            n_planes: 0,
            gq: vec![0.0; model.n()],
            dir: vec![0.0; nmob],
            unit: vec![0.0; nmob],
            fixed: vec![false; nmob],
            gram: DMatrix::zeros(m, m),
            free_stale: true,
            free_ok: false,
        }
    }

    /// The first arm coordinate measured beyond its position limits (by more than
    /// [`BEYOND_TOLERANCE`]), described.
    pub fn beyond(model: &Wmm, q: &[f64]) -> Option<String> {
        (0..model.n_arm()).find_map(|k| {
            let l = model.arm_limits(k);
            let unit = match model.arm_joint(k).kind {
                JointKind::Revolute => "rad",
                JointKind::Prismatic => "m",
            };
            let name = &model.arm_joint(k).name;
            if q[k] > l.upper + BEYOND_TOLERANCE {
                Some(format!(
                    "joint `{name}` is beyond its upper limit: {:.4} {unit} > {:.4} {unit}",
                    q[k], l.upper
                ))
            } else if q[k] < l.lower - BEYOND_TOLERANCE {
                Some(format!(
                    "joint `{name}` is beyond its lower limit: {:.4} {unit} < {:.4} {unit}",
                    q[k], l.lower
                ))
            } else {
                None
            }
        })
    }

    /// What a bound is, in words: the joint and its limit, the input, or the body and the
    /// obstacle (or board) nearest to it now.
    pub fn describe(bound: Bound, model: &Wmm, ws: &Workspace, env: &Env<'_>) -> String {
        let nearest = |d: &dyn Fn(&[f64; 4]) -> f64| {
            env.obstacles
                .known_named()
                .map(|(name, o)| (d(o), name.to_string()))
                .min_by(|a, b| a.0.total_cmp(&b.0))
        };
        match bound {
            Bound::Upper(k) => format!("`{}` at its upper limit", model.arm_joint(k).name),
            Bound::Lower(k) => format!("`{}` at its lower limit", model.arm_joint(k).name),
            Bound::Speed(k) => format!("{} at its limit", model.input_name(k)),
            Bound::Platform => {
                let (c, _) = footprint_centre(model, ws);
                let top = model.arm.mount.translation.z;
                let name = named_platform_clearances(c, model.footprint.radius(), top, env)
                    .min_by(|a, b| a.0.total_cmp(&b.0))
                    .map_or("", |x| x.2);
                format!("the platform's clearance from `{name}`")
            }
            Bound::SelfPlatform => "the arm's clearance from the platform".to_string(),
            Bound::Arm => {
                let nodes: Vec<_> = ws.frames[1..]
                    .iter()
                    .map(|f| f.translation.vector)
                    .collect();
                let name = nearest(&|o| {
                    nodes
                        .iter()
                        .map(|p| cylinder_distance(p, *o).0)
                        .fold(f64::INFINITY, f64::min)
                });
                format!(
                    "the arm's clearance from `{}`",
                    name.map(|n| n.1).unwrap_or_default()
                )
            }
        }
    }

    /// This tick's velocity bounds at q: the box of each mobility input and the obstacles'
    /// half-spaces.
    fn bounds(&mut self, now: &Now<'_>, dt: f64, c_max: Option<&[f64]>) {
        let Now {
            model, ws, q, env, ..
        } = *now;
        let dt = dt.max(self.settle);
        let nm = model.n_arm();
        let nmob = self.lo.len();
        match c_max {
            Some(c) => self.c_max[..nmob].copy_from_slice(&c[..nmob]),
            None => input_limits(model, ws, &mut self.c_max),
        }
        for (k, &qk) in q.iter().enumerate().take(nmob) {
            let (mut hi, mut lo) = (self.c_max[k], self.c_max[k]);
            if k < nm {
                let l = model.arm_limits(k);
                let (a, m) = (self.decel[k], self.margin[k]);
                // Beyond this distance the rate allowed exceeds the velocity limit anyway.
                let free = (hi * hi / (2.0 * a)).max(hi * dt);
                let (up, down) = (l.upper - m - qk, qk - m - l.lower);
                if up < free {
                    hi = hi.min(allowed(up, a, dt));
                }
                if down < free {
                    lo = lo.min(allowed(down, a, dt));
                }
            }
            self.hi[k] = hi;
            self.lo[k] = -lo;
        }
        self.n_planes = 0;
        // The footprint: closing on each clearance within range, d' = ∇d · S u ≥ −allowed.
        let (centre, off) = footprint_centre(model, ws);
        let top = model.arm.mount.translation.z;
        let clearances = platform_clearances(centre, model.footprint.radius(), top, env)
            .filter(|(d, _)| d - self.clearance < OBSTACLE_RANGE_M);
        let mut near = [(0.0, [0.0; 2]); 4];
        let mut n_near = 0;
        for c in clearances {
            // The nearest four (a platform rarely has more around it at once).
            if n_near < near.len() {
                near[n_near] = c;
                n_near += 1;
            } else if let Some(far) = (0..n_near).max_by(|&a, &b| near[a].0.total_cmp(&near[b].0))
                && c.0 < near[far].0
            {
                near[far] = c;
            }
        }
        for &(d, dir) in &near[..n_near] {
            centre_gradient(model, off, dir, &mut self.gq);
            let b = allowed(d - self.clearance, OBSTACLE_DECELERATION, dt);
            let p = model.platform_index();
            self.push_plane(ws, p..p + 3, b, Bound::Platform);
        }
        // The arm's links: the nearest known obstacle within range.
        let within = self.link_radius + self.clearance + OBSTACLE_RANGE_M;
        let d = arm_distance(model, ws, env, false, within, Some(&mut self.gq));
        if d.is_finite() && d - self.link_radius - self.clearance < OBSTACLE_RANGE_M {
            let b = allowed(
                d - self.link_radius - self.clearance,
                OBSTACLE_DECELERATION,
                dt,
            );
            self.push_plane(ws, 0..model.platform_index() + 3, b, Bound::Arm);
        }
        // The arm's links above its own platform: under torque control the redundancy's
        // motion can fold the tool down onto it (the collision check would stop the run).
        // (A planar arm at the platform's top cannot come lower: no bound then.)
        let d = platform_self_distance(model, ws, Some(&mut self.gq));
        if d - SELF_CLEARANCE_M < OBSTACLE_RANGE_M && self.gq[..nm].iter().any(|&g| g != 0.0) {
            let b = allowed(d - SELF_CLEARANCE_M, OBSTACLE_DECELERATION, dt);
            self.push_plane(ws, 0..nm, b, Bound::SelfPlatform);
        }
    }

    /// Adds the half-space −(∇d S) · u ≤ b for the gradient ∇d over q in `gq`, nonzero only in
    /// `rows` (the platform's pose; for the arm, its joints too).
    fn push_plane(&mut self, ws: &Workspace, rows: std::ops::Range<usize>, b: f64, bound: Bound) {
        let nmob = self.lo.len();
        if self.n_planes == self.planes.len() {
            self.planes.push(Plane {
                g: vec![0.0; nmob],
                b: 0.0,
                bound,
            });
        }
        let p = &mut self.planes[self.n_planes];
        // −(Sᵀ∇d)_c over those rows of each (contiguous) column of S.
        let (n, s) = (ws.s.nrows(), ws.s.as_slice());
        let gq = &self.gq[rows.clone()];
        for (c, g) in p.g.iter_mut().enumerate() {
            let col = &s[c * n + rows.start..c * n + rows.end];
            *g = -col.iter().zip(gq).map(|(a, b)| a * b).sum::<f64>();
        }
        p.b = b;
        p.bound = bound;
        self.n_planes += 1;
    }

    /// The most binding bound on `x` (the least allowed-over-commanded ratio), if any.
    fn worst(&self, x: &[f64]) -> Option<Acted> {
        let mut worst: Option<Acted> = None;
        let mut note = |bound: Bound, allowed: f64, commanded: f64| {
            let scale = (allowed / commanded).clamp(0.0, 1.0);
            if worst.is_none_or(|w| scale < w.scale) {
                worst = Some(Acted { bound, scale });
            }
        };
        let nm = self.margin.len();
        for (k, &v) in x.iter().enumerate().take(self.lo.len()) {
            let limit = |at_limit: bool| match () {
                _ if k >= nm || !at_limit => Bound::Speed(k),
                _ if v > 0.0 => Bound::Upper(k),
                _ => Bound::Lower(k),
            };
            if v > self.hi[k] + SLACK * (1.0 + self.hi[k].abs()) {
                note(limit(self.hi[k] < self.c_max[k]), self.hi[k], v);
            } else if v < self.lo[k] - SLACK * (1.0 + self.lo[k].abs()) {
                note(limit(-self.lo[k] < self.c_max[k]), self.lo[k], v);
            }
        }
        for p in &self.planes[..self.n_planes] {
            let s = dot(&p.g, x);
            if s > p.b + SLACK * (1.0 + p.b.abs()) {
                note(p.bound, p.b, s);
            }
        }
        worst
    }

    /// Bounds the kinematic command `u` (its mobility inputs) for one period `dt` at `now`;
    /// `c_max` the inputs' limits there when the caller has them (the core's of this tick,
    /// [`crate::control::limits::input_limits`]). Returns the bound that acted, if one did.
    pub fn limit_velocity(
        &mut self,
        now: &Now<'_>,
        dt: f64,
        c_max: Option<&[f64]>,
        u: &mut [f64],
    ) -> Option<Acted> {
        self.bounds(now, dt, c_max);
        let acted = self.worst(u)?;
        self.project(now.ws, u);
        Some(acted)
    }

    /// Bounds the commanded accelerations `a` (of the mobility inputs, the robot moving at `v`)
    /// so that the velocities one period `dt` ahead, v + a dt, are within this tick's bounds at
    /// `now`; returns the bound that acted, if one did.
    pub fn limit_acceleration(
        &mut self,
        now: &Now<'_>,
        v: &[f64],
        dt: f64,
        a: &mut [f64],
    ) -> Option<Acted> {
        self.bounds(now, dt, None);
        let ws = now.ws;
        let nmob = self.lo.len();
        // The velocity one period ahead against the bounds, for the report.
        for k in 0..nmob {
            self.dir[k] = v[k] + a[k] * dt;
        }
        let ahead = std::mem::take(&mut self.dir);
        let acted = self.worst(&ahead);
        self.dir = ahead;
        let acted = acted?;
        // The same bounds on a: (lo − v)/dt ≤ a ≤ (hi − v)/dt, g · a ≤ (b − g · v)/dt.
        for ((lo, hi), &vk) in self.lo.iter_mut().zip(&mut self.hi).zip(v) {
            *lo = (*lo - vk) / dt;
            *hi = (*hi - vk) / dt;
        }
        for p in &mut self.planes[..self.n_planes] {
            p.b = (p.b - dot(&p.g, v)) / dt;
        }
        self.project(ws, a);
        Some(acted)
    }

    /// Projects `x` onto the bounds in turn, as saturation in the null space does: an input
    /// brought to its bound is fixed there and the others take over its share of the task
    /// (the correction in the null space of J̄ restricted to the inputs not fixed); a plane is
    /// met in the same null space where its direction has a part there, along itself where it
    /// has none. A command still outside after a few rounds is scaled towards zero (or
    /// clipped where zero is outside a bound).
    fn project(&mut self, ws: &Workspace, x: &mut [f64]) {
        let nmob = self.lo.len();
        self.fixed.fill(false);
        self.free_stale = true;
        for _ in 0..ROUNDS {
            let mut outside = false;
            for k in 0..nmob {
                let target = if x[k] > self.hi[k] {
                    self.hi[k]
                } else if x[k] < self.lo[k] {
                    self.lo[k]
                } else {
                    continue;
                };
                outside = true;
                let excess = x[k] - target;
                self.unit.fill(0.0);
                self.unit[k] = 1.0;
                self.null_of_free(ws);
                correct(x, &self.unit, &self.dir, excess);
                x[k] = target;
                self.fixed[k] = true;
                self.free_stale = true;
            }
            for i in 0..self.n_planes {
                let excess = dot(&self.planes[i].g, x) - self.planes[i].b;
                if excess <= 0.0 {
                    continue;
                }
                outside = true;
                self.unit.copy_from_slice(&self.planes[i].g);
                self.null_of_free(ws);
                correct(x, &self.planes[i].g, &self.dir, excess);
            }
            if !outside {
                return;
            }
        }
        // Still outside (the inputs left free cannot take over within their own bounds):
        // the whole command scaled towards zero keeps its direction — the task slower, not
        // distorted — when zero is within every bound; clipped when it is not (a bound that
        // pushes back out of a margin).
        let zero_within = self.lo.iter().all(|&l| l <= 0.0)
            && self.hi.iter().all(|&h| h >= 0.0)
            && self.planes[..self.n_planes].iter().all(|p| p.b >= 0.0);
        if !zero_within {
            for ((x, &lo), &hi) in x.iter_mut().zip(&self.lo).zip(&self.hi) {
                *x = x.clamp(lo.min(hi), hi);
            }
            return;
        }
        let mut s: f64 = 1.0;
        for ((&x, &lo), &hi) in x.iter().zip(&self.lo).zip(&self.hi) {
            if x > hi {
                s = s.min(hi / x);
            } else if x < lo {
                s = s.min(lo / x);
            }
        }
        for p in &self.planes[..self.n_planes] {
            let d = dot(&p.g, x);
            if d > p.b {
                s = s.min(p.b / d);
            }
        }
        x[..nmob].iter_mut().for_each(|v| *v *= s.max(0.0));
    }

    /// `dir` = N_F `unit`: `unit` less its part that J̄ restricted to the free inputs F (those
    /// not fixed yet: the one being fixed now is among them) sees, zero on the fixed inputs:
    /// N_F g = g_F − J̄_Fᵀ (J̄_F J̄_Fᵀ + ε I)⁻¹ J̄_F g_F.
    fn null_of_free(&mut self, ws: &Workspace) {
        let (m, nmob) = (ws.jbar.nrows(), self.lo.len());
        if self.free_stale {
            // J̄_F J̄_Fᵀ over the inputs not fixed.
            for i in 0..m {
                for j in 0..=i {
                    let v: f64 = (0..nmob)
                        .filter(|&c| !self.fixed[c])
                        .map(|c| ws.jbar[(i, c)] * ws.jbar[(j, c)])
                        .sum();
                    self.gram[(i, j)] = v;
                    self.gram[(j, i)] = v;
                }
                self.gram[(i, i)] += FREE_DAMPING;
            }
            self.free_ok = cholesky_in_place(&mut self.gram);
            self.free_stale = false;
        }
        for c in 0..nmob {
            self.dir[c] = if self.fixed[c] { 0.0 } else { self.unit[c] };
        }
        if !self.free_ok {
            return;
        }
        let mut y = [0.0; 6];
        for (i, yi) in y.iter_mut().enumerate().take(m) {
            *yi = (0..nmob).map(|c| ws.jbar[(i, c)] * self.dir[c]).sum();
        }
        cholesky_solve(&self.gram, &mut y[..m]);
        for c in 0..nmob {
            if !self.fixed[c] {
                self.dir[c] -= (0..m).map(|i| ws.jbar[(i, c)] * y[i]).sum::<f64>();
            }
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

/// Removes `excess` of g · x: along `n` = N g when g · n is not negligible against |g|² (J̄ x
/// unchanged: the least change that keeps the task, the other inputs taking over; the bounds
/// they meet are the next rounds'), along g itself otherwise (the task cannot do without it).
fn correct(x: &mut [f64], g: &[f64], n: &[f64], excess: f64) {
    let (gn, gg) = (dot(g, n), dot(g, g));
    if gg == 0.0 {
        return;
    }
    if gn > NULL_SHARE * gg {
        for (x, n) in x.iter_mut().zip(n) {
            *x -= excess * n / gn;
        }
    } else {
        for (x, g) in x.iter_mut().zip(g) {
            *x -= excess * g / gg;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_example_robot_starts_clear_of_its_platform_and_the_gradient_is_the_distances() {
        // The arm's clearance from its own platform at home: beyond the collision clearance on
        // every example robot whose arm can come lower (else the bound would hold it from the
        // start; a planar arm at the platform's top cannot); its gradient over the arm's
        // coordinates matches central differences at random configurations, and is zero
        // over the platform's pose.
        use crate::model::{Operational, kin::Weighting};
        let robots = crate::files::robot::example_robots();
        assert!(robots.len() >= 12);
        let mut seed = 7u64;
        let mut rand = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut checked = 0;
        for (path, m) in robots {
            let mut ws = Workspace::new(&m, Operational::Planar, Weighting::Identity).expect("ws");
            ws.evaluate(&m, &m.home);
            let mut g = vec![0.0; m.n()];
            let d = platform_self_distance(&m, &ws, Some(&mut g));
            let movable = g[..m.n_arm()].iter().any(|&x| x != 0.0);
            assert!(d > 0.0 || !movable, "{}: {d} m at home", path.display());
            assert!(
                g[m.platform_index()..].iter().all(|&x| x == 0.0),
                "{}",
                path.display()
            );
            for _ in 0..5 {
                let mut q = m.home.clone();
                for (k, x) in q.iter_mut().enumerate().take(m.n_arm()) {
                    let l = m.arm_limits(k);
                    let span = (l.upper - l.lower).min(2.0);
                    *x = (*x + span * rand()).clamp(l.lower, l.upper);
                }
                q[m.heading_index()] = rand() * 6.0;
                ws.evaluate(&m, &q);
                let mut g = vec![0.0; m.n()];
                let d0 = platform_self_distance(&m, &ws, Some(&mut g));
                let h = 1e-6;
                for k in (0..m.n_arm()).chain(m.platform_index()..m.platform_index() + 3) {
                    let mut qp = q.clone();
                    qp[k] += h;
                    ws.evaluate(&m, &qp);
                    let up = platform_self_distance(&m, &ws, None);
                    qp[k] -= 2.0 * h;
                    ws.evaluate(&m, &qp);
                    let down = platform_self_distance(&m, &ws, None);
                    let fd = (up - down) / (2.0 * h);
                    // Where the nearest point changes within ±h the difference is not a
                    // derivative: skip those (rare).
                    if (up - d0).abs() > 1e-3 || (down - d0).abs() > 1e-3 {
                        continue;
                    }
                    assert!(
                        (fd - g[k]).abs() < 1e-5,
                        "{}: coordinate {k}: {fd} vs {}",
                        path.display(),
                        g[k]
                    );
                    checked += 1;
                }
            }
        }
        assert!(checked > 300, "{checked}");
    }

    #[test]
    fn the_allowed_rate_brakes_to_a_stop_and_settles_near_it() {
        assert_eq!(allowed(0.0, 2.0, 0.08), 0.0);
        // Past it: back at the same settling rate.
        assert!((allowed(-0.1, 2.0, 0.08) + 1.25).abs() < 1e-12);
        // Far: the braking law √(2 a d).
        assert!((allowed(1.0, 2.0, 0.08) - 2.0).abs() < 1e-12);
        // Near: an exponential approach that settles in 0.08 s.
        assert!((allowed(1e-4, 2.0, 0.08) - 1.25e-3).abs() < 1e-12);
    }

    #[test]
    fn a_correction_keeps_the_null_space_direction_or_falls_back_on_the_bound() {
        // g · n large: along n.
        let mut x = vec![1.0, 1.0];
        correct(&mut x, &[1.0, 0.0], &[0.5, 0.5], 0.5);
        assert!((x[0] - 0.5).abs() < 1e-12 && (x[1] - 0.5).abs() < 1e-12);
        // n (almost) orthogonal to g: along g.
        let mut x = vec![1.0, 1.0];
        correct(&mut x, &[1.0, 0.0], &[1e-4, 1.0], 0.5);
        assert_eq!(x, [0.5, 1.0]);
    }
}
