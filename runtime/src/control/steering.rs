//! The steering of steerable wheels inside the control framework (the paper's §5 future work):
//! the steering rates ζ, the rows β̇_c = ζ of the extended task ż = [ξ̇; β̇_c] (eq. 16-20),
//! from the same objective as the rest of the command.
//!
//! - The motion the platform is wanted to make: the operational set-point's velocity (the
//!   platform following the end-effector) plus the redundancy's share of the platform,
//!   −α_max ∂P/∂(x, y, ϑ) of the secondary potential P the arbitration applies, its
//!   translation across the set-point's velocity (along it the drive acts), bounded by the
//!   platform's velocity limits. Each steering wheel turns towards the angle at which it rolls
//!   along that motion at its centre: the descent of Φ = Σ_k sin²(β_k − β_k*), ζ_k = k (β_k* −
//!   β_k) wrapped modulo π (a wheel rolls both ways, so a cusp never turns it more than a
//!   quarter turn) — the platform's degree of mobility then realises the operational and
//!   redundancy terms over the next ticks.
//! - The potentials through ζ: −α_max ∂P/∂β_c (the steering angles move J̄ through Σ(β_c), so
//!   the manipulability, for one, depends on them).
//! - The rates are bounded by [`STEER_RATE_MAX`] (robot files state no steering-rate limit).
//! - Singularities: where the wanted motion's instantaneous centre of rotation (ICR) comes
//!   within [`ICR_SINGULAR_M`] of a wheel's steering axis, that wheel's target angle is not
//!   defined (any angle rolls along a rotation about its own axis): the wheel holds its angle
//!   and the episode is reported, before the ICR reaches the axis; so is an episode where the
//!   commanded motion's ICR (the platform's part of S u) comes there. With one degree of mobility
//!   and two steering rows (a (1,2) platform), Σ(β_c) = c_a × c_b vanishes where the two axle
//!   lines coincide (the ICR anywhere on them, a steering axis among them): below
//!   [`SIGMA_SINGULAR`] of the rows' sine the steering never moves further towards that
//!   configuration, and the episode is reported.
//!
//! Allocates nothing per tick: the buffers are sized for the model once.

use crate::{control::edge::Edge, model::Wmm};

/// Gain of the alignment, 1/s: the wheels turn towards their target angle at this rate.
pub const STEER_GAIN: f64 = 2.0;
/// The steering rates' bound, rad/s.
pub const STEER_RATE_MAX: f64 = 1.0;
/// Below this wanted speed of a wheel's centre (m/s) the wheel keeps its angle.
pub const STEER_MIN_SPEED: f64 = 0.01;
/// The wanted motion's ICR nearer than this to a steering axis (m): that wheel holds, the
/// episode reported. Left beyond [`ICR_RELEASE_M`].
pub const ICR_SINGULAR_M: f64 = 0.1;
pub const ICR_RELEASE_M: f64 = 0.15;
/// A (1,2) platform's rows' sine |c_a × c_b| / (|c_a| |c_b|) below this: Σ(β_c) near its
/// singular configuration. Left above [`SIGMA_RELEASE`].
pub const SIGMA_SINGULAR: f64 = 0.15;
pub const SIGMA_RELEASE: f64 = 0.2;

/// The motion the platform is wanted to make, world frame: the reference point's velocity
/// (m/s) and the yaw rate (rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist {
    pub v: [f64; 2],
    pub omega: f64,
}

/// The platform motions the steering reads: the one wanted ([`wanted_motion`]) and the one
/// commanded this tick (the platform's part of S u), world frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Motions {
    pub wanted: Twist,
    pub commanded: Twist,
}

/// A singular episode's start or end, as the run reports it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Singular {
    /// The wanted ICR's distance from steerable wheel `wheel`'s axis (m; the model's wheel
    /// index).
    Icr { wheel: usize, distance_m: f64 },
    /// Σ(β_c)'s rows' sine.
    Sigma { sine: f64 },
}

/// The steering rates and the memory of the singular episodes.
#[derive(Debug, Clone)]
pub struct Steering {
    /// Per steering wheel: within the ICR's singular zone.
    near_icr: Vec<Edge>,
    near_sigma: Edge,
    /// The last ICR distances and sine measured (for the end of an episode the run ends in).
    last_icr: Vec<f64>,
    last_sine: f64,
    /// This tick's episode changes: (what, started).
    pub changes: Vec<(Singular, bool)>,
    /// ∂sine/∂β_c and a scratch configuration for it.
    dsine: Vec<f64>,
    q: Vec<f64>,
}

impl Steering {
    pub fn new(model: &Wmm) -> Self {
        let ds = model.delta_st();
        Steering {
            near_icr: vec![Edge::default(); ds],
            near_sigma: Edge::default(),
            last_icr: vec![f64::INFINITY; ds],
            last_sine: 1.0,
            changes: Vec::with_capacity(ds + 1),
            dsine: vec![0.0; ds],
            q: model.home.clone(),
        }
    }

    /// Whether an episode is on (the wanted ICR near a steering axis, or Σ(β_c) near its
    /// singular configuration).
    pub fn singular(&self) -> bool {
        self.near_sigma.is_on() || self.near_icr.iter().any(Edge::is_on)
    }

    /// The episodes still on end (with the run): their ends after this tick's `changes`.
    pub fn end(&mut self, model: &Wmm) {
        for (k, &wheel) in model.steerable().iter().enumerate() {
            if self.near_icr[k].update(false).is_some() {
                let distance_m = self.last_icr[k];
                self.changes
                    .push((Singular::Icr { wheel, distance_m }, false));
            }
        }
        if self.near_sigma.update(false).is_some() {
            let sine = self.last_sine;
            self.changes.push((Singular::Sigma { sine }, false));
        }
    }

    /// The steering rates at q into `zeta` (δ_st values) for the wanted motion and
    /// the potential's gradient over the steering angles `grad_beta` (∂P/∂β_c, with its gains;
    /// empty: none) scaled by `alpha`; this tick's episode changes into `changes`, for the
    /// wanted motion and for the commanded one whose ICR nears a steering axis.
    pub fn rates(
        &mut self,
        model: &Wmm,
        q: &[f64],
        motions: Motions,
        grad_beta: &[f64],
        alpha: f64,
        zeta: &mut [f64],
    ) {
        self.changes.clear();
        zeta.fill(0.0);
        if zeta.is_empty() {
            return;
        }
        let Motions { wanted, commanded } = motions;
        // The wanted motion in the platform frame: R(ϑ)ᵀ v, ω.
        let theta = model.planar_pose(q)[2];
        let (s, c) = theta.sin_cos();
        let (vx, vy) = (
            c * wanted.v[0] + s * wanted.v[1],
            -s * wanted.v[0] + c * wanted.v[1],
        );
        let w = wanted.omega;
        let (cx, cy) = (
            c * commanded.v[0] + s * commanded.v[1],
            -s * commanded.v[0] + c * commanded.v[1],
        );
        let betas = model.steering_angles(q);
        for (k, (z, &wheel)) in zeta.iter_mut().zip(model.steerable()).enumerate() {
            let wh = &model.wheels[wheel];
            // The wheel's centre and its wanted velocity v + ω × p.
            let (px, py) = (wh.l * wh.alpha.cos(), wh.l * wh.alpha.sin());
            let (wx, wy) = (vx - w * py, vy + w * px);
            let speed = wx.hypot(wy);
            // The ICR's distance from the steering axis: |v_k| / |ω| (∞ in translation); of
            // the wanted motion, and of the commanded one (a (2,1) platform's second input
            // turns it about a point of the steered wheel's axle, which may be the wheel's own
            // axis).
            let icr_of = |v: f64, omega: f64| {
                if omega.abs() > 1e-9 && v + omega.abs() * wh.l >= STEER_MIN_SPEED {
                    v / omega.abs()
                } else {
                    f64::INFINITY
                }
            };
            let wanted_icr = icr_of(speed, w);
            let om = commanded.omega;
            let icr = wanted_icr.min(icr_of((cx - om * py).hypot(cy + om * px), om));
            self.last_icr[k] = icr;
            let edge = &mut self.near_icr[k];
            if let Some(on) = edge.update_between(icr < ICR_SINGULAR_M, icr >= ICR_RELEASE_M) {
                let what = Singular::Icr {
                    wheel,
                    distance_m: icr,
                };
                self.changes.push((what, on));
            }
            let near = edge.is_on();
            // Where the wanted motion turns about the wheel's axis, its angle is not defined
            // by it: the wheel holds.
            let hold = near && wanted_icr < ICR_RELEASE_M;
            if !hold && speed >= STEER_MIN_SPEED {
                // The axle (cos(α + β), sin(α + β)) across the wheel's velocity.
                let target = wy.atan2(wx) + std::f64::consts::FRAC_PI_2 - wh.alpha;
                let d = (target - betas[k]).rem_euclid(std::f64::consts::PI);
                let d = if d > std::f64::consts::FRAC_PI_2 {
                    d - std::f64::consts::PI
                } else {
                    d
                };
                *z = STEER_GAIN * d;
            }
            if let Some(g) = grad_beta.get(k) {
                *z -= alpha * g;
            }
        }
        self.avoid_sigma(model, q, zeta);
        for z in zeta.iter_mut() {
            *z = z.clamp(-STEER_RATE_MAX, STEER_RATE_MAX);
        }
    }

    /// Near Σ(β_c)'s singular configuration, the part of ζ that would take it nearer is taken
    /// out (ζ ← ζ − min(0, ζ·g) g/|g|², g = ∂sine/∂β_c).
    fn avoid_sigma(&mut self, model: &Wmm, q: &[f64], zeta: &mut [f64]) {
        let Some(sine) = model.sigma_sine(q) else {
            return;
        };
        self.last_sine = sine;
        let edge = &mut self.near_sigma;
        if let Some(on) = edge.update_between(sine < SIGMA_SINGULAR, sine >= SIGMA_RELEASE) {
            self.changes.push((Singular::Sigma { sine }, on));
        }
        if !edge.is_on() {
            return;
        }
        // ∂sine/∂β_c by central differences (two steering angles at most).
        self.q.copy_from_slice(q);
        let s0 = model.steer_index();
        const H: f64 = 1e-6;
        for k in 0..zeta.len() {
            let b = self.q[s0 + k];
            self.q[s0 + k] = b + H;
            let up = model.sigma_sine(&self.q).unwrap_or(sine);
            self.q[s0 + k] = b - H;
            let down = model.sigma_sine(&self.q).unwrap_or(sine);
            self.q[s0 + k] = b;
            self.dsine[k] = (up - down) / (2.0 * H);
        }
        let along: f64 = zeta.iter().zip(&self.dsine).map(|(z, g)| z * g).sum();
        let norm: f64 = self.dsine.iter().map(|g| g * g).sum();
        if along < 0.0 && norm > 0.0 {
            for (z, g) in zeta.iter_mut().zip(&self.dsine) {
                *z -= along / norm * g;
            }
        }
    }
}

/// The wanted motion for [`Steering::rates`]: the set-point's velocity `v_task` (world) plus
/// the redundancy's share −α ∂P/∂(x, y, ϑ) of the gradient `grad_q` over q — of its
/// translation, the part across `v_task` (all of it when the set-point is at rest) — each part
/// bounded by the platform's velocity limits (speed, yaw rate; 1 m/s and 1.5 rad/s without
/// limits).
pub fn wanted_motion(model: &Wmm, v_task: [f64; 2], grad_q: &[f64], alpha: f64) -> Twist {
    let p = model.platform_index();
    let (speed, yaw) = model
        .platform_limits
        .map_or((1.0, 1.5), |l| (l.speed, l.yaw_rate));
    let (mut rx, mut ry) = (-alpha * grad_q[p], -alpha * grad_q[p + 1]);
    // Along the task's velocity the redundancy acts through the drive (the core's η): here
    // only its part across, which the steering alone can give (a part against the motion
    // would otherwise turn the wheels, which roll both ways, as if it were along it).
    let [tx, ty] = v_task;
    let t2 = tx * tx + ty * ty;
    // Across a moving set-point, at most as fast as it: the wheels turn at most half a
    // right angle away from its direction (more, and the potential would steer the platform
    // round rather than aside).
    let mut bound = speed;
    if t2 >= STEER_MIN_SPEED * STEER_MIN_SPEED {
        let along = (rx * tx + ry * ty) / t2;
        rx -= along * tx;
        ry -= along * ty;
        bound = bound.min(t2.sqrt());
    }
    let n = rx.hypot(ry);
    if n > bound {
        rx *= bound / n;
        ry *= bound / n;
    }
    Twist {
        v: [v_task[0] + rx, v_task[1] + ry],
        omega: (-alpha * grad_q[model.heading_index()]).clamp(-yaw, yaw),
    }
}

/// The steering rates ζ into `zeta`, for the run loop: the wanted motion from the
/// set-point and the potential's gradient of this tick's command; `mobility` the mobility
/// inputs [u_m; η] commanded (kinematic) or measured (torque), whose platform motion S u the
/// singular episodes also watch.
pub fn steer(
    steering: &mut Steering,
    core: &crate::control::reactive::Core,
    now: &crate::control::reactive::Now<'_>,
    setpoint: &crate::control::setpoint::Setpoint,
    mobility: &[f64],
    zeta: &mut [f64],
) {
    if zeta.is_empty() {
        return;
    }
    let (model, s) = (now.model, &now.ws.s);
    let g = core.q_gradient();
    let a = core.alpha_max();
    let wanted = wanted_motion(model, [setpoint.v[0], setpoint.v[1]], g, a);
    let p = model.platform_index();
    let rate = |r: usize| {
        (0..mobility.len())
            .map(|c| s[(r, c)] * mobility[c])
            .sum::<f64>()
    };
    let commanded = Twist {
        v: [rate(p), rate(p + 1)],
        omega: rate(p + 2),
    };
    let s0 = model.steer_index();
    steering.rates(
        model,
        now.q,
        Motions { wanted, commanded },
        &g[s0..s0 + zeta.len()],
        a,
        zeta,
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot(file: &str) -> Wmm {
        let path = format!("{}/../examples/robots/{file}", env!("CARGO_MANIFEST_DIR"));
        crate::files::robot::load(&std::fs::read_to_string(path).expect("readable")).expect("valid")
    }

    /// The rates for a wanted motion alone (no commanded motion, no potential).
    fn toward(st: &mut Steering, m: &Wmm, q: &[f64], wanted: Twist, zeta: &mut [f64]) {
        let motions = Motions {
            wanted,
            ..Default::default()
        };
        st.rates(m, q, motions, &[], 0.0, zeta);
    }

    const STEERED: [&str; 3] = [
        "car_like_2r.ron",
        "tricycle_2_1_2r.ron",
        "two_steer_1_2_2r.ron",
    ];

    #[test]
    fn the_wheels_align_with_the_wanted_translation() {
        for file in STEERED {
            let m = robot(file);
            let ds = m.delta_st();
            assert!(ds > 0, "{file}");
            let mut st = Steering::new(&m);
            for (heading_deg, platform_deg) in [(45.0f64, 0.0f64), (-120.0, 30.0), (180.0, 0.0)] {
                let mut q = m.home.clone();
                q[m.heading_index()] = platform_deg.to_radians();
                let h = heading_deg.to_radians();
                let v = [0.2 * h.cos(), 0.2 * h.sin()];
                let wanted = Twist { v, omega: 0.0 };
                let mut zeta = vec![0.0; ds];
                let start: Vec<f64> = m.steering_angles(&q).to_vec();
                for _ in 0..500 {
                    toward(&mut st, &m, &q, wanted, &mut zeta);
                    for (k, z) in zeta.iter().enumerate() {
                        assert!(z.abs() <= STEER_RATE_MAX, "{file}: ζ = {z}");
                        q[m.steer_index() + k] += z * 0.01;
                    }
                }
                let sine = m.sigma_sine(&q);
                for (k, &wheel) in m.steerable().iter().enumerate() {
                    let beta = q[m.steer_index() + k];
                    // The axle, in the world, across the velocity: the wheel rolls along it
                    // (unless Σ(β_c)'s singular configuration stopped it on the way there).
                    let a = m.wheels[wheel].alpha + beta + platform_deg.to_radians();
                    let across = (a.cos() * v[0] + a.sin() * v[1]) / 0.2;
                    let held = sine.is_some_and(|s| s < SIGMA_RELEASE);
                    assert!(
                        across.abs() < 1e-3 || held,
                        "{file} {heading_deg}°: {across}"
                    );
                    // Modulo π: it never turns more than a quarter turn.
                    let turned = (beta - start[k]).abs();
                    assert!(
                        turned <= std::f64::consts::FRAC_PI_2 + 1e-9,
                        "{file}: {turned}"
                    );
                }
                // At rest the wheels hold.
                let slow = Twist {
                    v: [0.0, 0.001],
                    omega: 0.0,
                };
                toward(&mut st, &m, &q, slow, &mut zeta);
                assert!(zeta.iter().all(|&z| z == 0.0));
            }
        }
    }

    #[test]
    fn an_icr_coming_to_a_steering_axis_is_reported_before_it_is_reached() {
        // The wanted motion a rotation at 0.5 rad/s about a point that moves along the
        // platform's x axis through each steering wheel's axis: the episode starts while the
        // ICR is still ICR_SINGULAR_M away, the wheel holds within it, and the episode ends
        // once the ICR is past.
        for file in STEERED {
            let m = robot(file);
            let mut st = Steering::new(&m);
            let q = m.home.clone();
            let mut zeta = vec![0.0; m.delta_st()];
            for (k, &wheel) in m.steerable().iter().enumerate() {
                let wh = &m.wheels[wheel];
                let centre = [wh.l * wh.alpha.cos(), wh.l * wh.alpha.sin()];
                let (mut started, mut ended) = (None, None);
                for i in 0..=400 {
                    // The ICR from 0.5 m before the axis to 0.5 m past it, along x.
                    let s = -0.5 + i as f64 * 0.0025;
                    let icr = [centre[0] + s, centre[1]];
                    let w = 0.5;
                    // v = −ω × icr at the reference point (the platform's frame is the
                    // world's at home).
                    let wanted = Twist {
                        v: [w * icr[1], -w * icr[0]],
                        omega: w,
                    };
                    toward(&mut st, &m, &q, wanted, &mut zeta);
                    for (what, on) in &st.changes {
                        if let Singular::Icr {
                            wheel: wk,
                            distance_m,
                        } = what
                            && *wk == wheel
                        {
                            if *on {
                                started.get_or_insert((s, *distance_m));
                            } else {
                                ended.get_or_insert(s);
                            }
                        }
                    }
                    if s.abs() < ICR_SINGULAR_M - 0.01 {
                        assert_eq!(zeta[k], 0.0, "{file}: the wheel holds at {s} m");
                        assert!(st.singular());
                    }
                }
                let (s0, d0) = started.expect("reported");
                assert!(
                    s0 < 0.0 && d0 > 0.09 && d0 < ICR_SINGULAR_M,
                    "{file}: {s0} {d0}"
                );
                assert!(ended.expect("ended") > ICR_SINGULAR_M, "{file}");
            }
        }
    }

    #[test]
    fn the_two_steer_never_steers_into_its_singular_configuration() {
        // A lateral translation asks both wheels of the (1,2) platform to put their axles on
        // the line through them: Σ(β_c) = c_a × c_b would vanish. The steering stops short,
        // the episode reported; the car-like and the tricycle have no such configuration.
        let m = robot("two_steer_1_2_2r.ron");
        let mut st = Steering::new(&m);
        let mut q = m.home.clone();
        let mut zeta = vec![0.0; 2];
        let mut least = f64::INFINITY;
        let mut reported = false;
        for _ in 0..2000 {
            let wanted = Twist {
                v: [0.0, 0.2],
                omega: 0.0,
            };
            toward(&mut st, &m, &q, wanted, &mut zeta);
            reported |= st
                .changes
                .iter()
                .any(|(w, on)| *on && matches!(w, Singular::Sigma { .. }));
            for (k, z) in zeta.iter().enumerate() {
                q[m.steer_index() + k] += z * 0.01;
            }
            least = least.min(m.sigma_sine(&q).expect("(1,2)"));
        }
        assert!(reported);
        assert!(least > 0.9 * SIGMA_SINGULAR, "{least}");
        for file in ["car_like_2r.ron", "tricycle_2_1_2r.ron"] {
            let m = robot(file);
            let mut q = m.home.clone();
            for i in 0..64 {
                q[m.steer_index()] = i as f64 * 0.1;
                assert!(m.sigma_sine(&q).is_none_or(|s| s > 0.3), "{file}");
            }
        }
    }

    #[test]
    fn the_potential_acts_through_the_steering_angles() {
        // With no wanted motion, ζ = −α ∂P/∂β_c (bounded).
        let m = robot("car_like_2r.ron");
        let mut st = Steering::new(&m);
        let mut zeta = [0.0];
        st.rates(&m, &m.home, Motions::default(), &[0.3], 0.5, &mut zeta);
        assert!((zeta[0] + 0.15).abs() < 1e-12);
        st.rates(&m, &m.home, Motions::default(), &[30.0], 0.5, &mut zeta);
        assert!((zeta[0] + STEER_RATE_MAX).abs() < 1e-12);
    }
}
