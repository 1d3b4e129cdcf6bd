//! The kinematic model of a wheeled mobile manipulator (DESIGN.md §2–3): configuration layout,
//! forward kinematics, the Jacobian of the operational coordinates, the wheel constraints
//! D(q) q̇ = 0 and the mobility matrix S(q) with q̇ = S(q) u.
//!
//! Models are data, algorithms are functions of (model, q). Configuration
//! q = [q_m ; x, y, ϑ ; φ] (arm joints, platform pose in the world, wheel spin angles); control
//! inputs u = [u_m ; η] (arm joint rates, platform mobility inputs).
//!
//! This first model covers fixed wheels (Σ is then constant); steerable, castor and Swedish
//! wheels, with Σ(β_c), come with the generic model.

use std::fmt;

use nalgebra::{DMatrix, Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};

pub use crate::robot::Footprint;

/// Rigid-body inertial parameters, SI units, about the centre of mass. Plain data.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    pub mass: f64,
    pub com: Vector3<f64>,
    pub inertia: Matrix3<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    Revolute,
    Prismatic,
}

/// Position (rad or m), velocity and effort limits of an axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    pub lower: f64,
    pub upper: f64,
    pub velocity: f64,
    pub effort: f64,
}

/// An arm joint as a placement (from the previous frame at zero joint value) and an axis in the
/// joint's own frame; modified DH parameters and URDF joints both map to this.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    pub placement: Isometry3<f64>,
    pub axis: Unit<Vector3<f64>>,
    pub limits: Limits,
    /// The link this joint moves, in the joint's frame.
    pub link: Body,
}

impl Joint {
    /// The joint's motion at value `q`: a rotation about, or a translation along, its axis.
    pub fn motion(&self, q: f64) -> Isometry3<f64> {
        match self.kind {
            JointKind::Revolute => Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&self.axis, q),
            ),
            JointKind::Prismatic => Isometry3::from_parts(
                (self.axis.into_inner() * q).into(),
                UnitQuaternion::identity(),
            ),
        }
    }
}

/// A serial arm on the platform.
#[derive(Debug, Clone, PartialEq)]
pub struct Arm {
    /// Arm base frame in the platform frame.
    pub mount: Isometry3<f64>,
    pub joints: Vec<Joint>,
    /// Tool frame in the last joint's frame.
    pub tool: Isometry3<f64>,
}

/// A fixed wheel in Campion's notation: centre at polar (l, α) in the platform frame, plane at
/// β from OpA, radius r.
#[derive(Debug, Clone, PartialEq)]
pub struct Wheel {
    pub name: String,
    pub l: f64,
    pub alpha: f64,
    pub beta: f64,
    pub r: f64,
    pub spin_inertia: f64,
    pub actuated: bool,
}

impl Wheel {
    /// The rolling row: `rolling · R(ϑ)ᵀ ξ̇_p + r φ̇ = 0`.
    pub fn rolling(&self) -> [f64; 3] {
        let ab = self.alpha + self.beta;
        [-ab.sin(), ab.cos(), self.l * self.beta.cos()]
    }

    /// The no-skid row: `no_skid · R(ϑ)ᵀ ξ̇_p = 0`.
    pub fn no_skid(&self) -> [f64; 3] {
        let ab = self.alpha + self.beta;
        [ab.cos(), ab.sin(), self.l * self.beta.sin()]
    }
}

/// What a model is assembled from (see [`crate::robot::load`]).
#[derive(Debug, Clone)]
pub struct Parts {
    pub name: String,
    pub platform: Body,
    pub footprint: Footprint,
    pub wheels: Vec<Wheel>,
    pub arm: Arm,
    pub home_platform: [f64; 3],
    pub home_arm: Vec<f64>,
}

/// A wheel set the model cannot use.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelError {
    /// rank C1f = 3: the no-skid constraints forbid every platform motion.
    Immobile { rank: usize },
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelError::Immobile { rank } => write!(
                f,
                "the wheels' no-skid constraints have rank {rank}: the platform cannot move"
            ),
        }
    }
}

impl std::error::Error for ModelError {}

/// The wheeled mobile manipulator: its parts plus what is derived from them once.
#[derive(Debug, Clone)]
pub struct Wmm {
    pub name: String,
    pub platform: Body,
    pub footprint: Footprint,
    pub wheels: Vec<Wheel>,
    pub arm: Arm,
    /// The configuration the robot starts in, full q.
    pub home: Vec<f64>,
    /// 3 × δ_mob basis of ker C1f, in the platform frame.
    sigma: DMatrix<f64>,
}

/// T = RotX(α) · TransX(a) · RotZ(θ) · TransZ(d) (modified Denavit–Hartenberg).
pub fn mdh(alpha: f64, a: f64, theta: f64, d: f64) -> Isometry3<f64> {
    let rx = Isometry3::rotation(Vector3::x() * alpha);
    let tx = Isometry3::translation(a, 0.0, 0.0);
    let rz = Isometry3::rotation(Vector3::z() * theta);
    let tz = Isometry3::translation(0.0, 0.0, d);
    rx * tx * rz * tz
}

/// R(ϑ): rotation by ϑ about z, platform to world.
fn rot_z(theta: f64) -> Matrix3<f64> {
    let (s, c) = theta.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// A basis of ker C (rows in `rows`), built by a fixed construction so that it never flips:
/// rank 0: the identity; rank 1: the unit vectors least aligned with the constraint, made
/// orthonormal; rank 2: the cross product of the two most independent rows.
fn kernel_basis(rows: &[[f64; 3]]) -> Result<DMatrix<f64>, ModelError> {
    const TOL: f64 = 1e-9;
    let c = DMatrix::from_fn(rows.len().max(1), 3, |i, j| {
        rows.get(i).map_or(0.0, |r| r[j])
    });
    let rank = c.clone().svd(false, false).rank(TOL);
    let v = |r: &[f64; 3]| Vector3::new(r[0], r[1], r[2]);
    match rank {
        0 => Ok(DMatrix::identity(3, 3)),
        1 => {
            let n = rows
                .iter()
                .map(v)
                .max_by(|a, b| a.norm().total_cmp(&b.norm()))
                .map_or(Vector3::x(), |r| r.normalize());
            let mut candidates: Vec<Vector3<f64>> = [Vector3::x(), Vector3::y(), Vector3::z()]
                .iter()
                .map(|e| e - n * n.dot(e))
                .collect();
            // Stable sort: ties keep the order x, y, ϑ.
            candidates.sort_by(|a, b| b.norm().total_cmp(&a.norm()));
            let a = candidates[0].normalize();
            let b = candidates[1] - a * a.dot(&candidates[1]);
            let b = b.normalize();
            Ok(DMatrix::from_columns(&[a, b].map(|c| {
                nalgebra::DVector::from_column_slice(c.as_slice())
            })))
        }
        2 => {
            let mut best = Vector3::zeros();
            for (i, a) in rows.iter().enumerate() {
                for b in &rows[i + 1..] {
                    let x = v(a).cross(&v(b));
                    if x.norm() > best.norm() {
                        best = x;
                    }
                }
            }
            let k = best.normalize();
            Ok(DMatrix::from_column_slice(3, 1, k.as_slice()))
        }
        rank => Err(ModelError::Immobile { rank }),
    }
}

impl Wmm {
    pub fn new(parts: Parts) -> Result<Self, ModelError> {
        let rows: Vec<[f64; 3]> = parts.wheels.iter().map(Wheel::no_skid).collect();
        let sigma = kernel_basis(&rows)?;
        let mut home = parts.home_arm.clone();
        home.extend(parts.home_platform);
        home.extend(std::iter::repeat_n(0.0, parts.wheels.len()));
        Ok(Wmm {
            name: parts.name,
            platform: parts.platform,
            footprint: parts.footprint,
            wheels: parts.wheels,
            arm: parts.arm,
            home,
            sigma,
        })
    }

    /// n_m: number of arm joints.
    pub fn n_arm(&self) -> usize {
        self.arm.joints.len()
    }

    /// Index of x in q; y and ϑ follow.
    pub fn platform_index(&self) -> usize {
        self.n_arm()
    }

    /// Index of the first wheel spin angle in q.
    pub fn spin_index(&self) -> usize {
        self.n_arm() + 3
    }

    /// n = n_m + 3 + N.
    pub fn n(&self) -> usize {
        self.n_arm() + 3 + self.wheels.len()
    }

    /// δ_mob: the platform's degree of mobility.
    pub fn delta_mob(&self) -> usize {
        self.sigma.ncols()
    }

    /// ndof = n_m + δ_mob: the number of control inputs.
    pub fn ndof(&self) -> usize {
        self.n_arm() + self.delta_mob()
    }

    /// Σ: the basis of admissible platform velocities in the platform frame (3 × δ_mob).
    pub fn sigma(&self) -> &DMatrix<f64> {
        &self.sigma
    }

    /// Platform frame in the world at q.
    pub fn platform_pose(&self, q: &[f64]) -> Isometry3<f64> {
        let p = self.platform_index();
        Isometry3::new(Vector3::new(q[p], q[p + 1], 0.0), Vector3::z() * q[p + 2])
    }

    /// World frames at q: `out[0]` the platform, `out[1]` the arm base, `out[1 + j]` joint j
    /// (moved by its value), the last one the tool. `out` has `n_arm() + 3` entries.
    pub fn frames(&self, q: &[f64], out: &mut [Isometry3<f64>]) {
        debug_assert_eq!(out.len(), self.n_arm() + 3);
        out[0] = self.platform_pose(q);
        out[1] = out[0] * self.arm.mount;
        for (j, joint) in self.arm.joints.iter().enumerate() {
            out[2 + j] = out[1 + j] * joint.placement * joint.motion(q[j]);
        }
        let last = out.len() - 1;
        out[last] = out[last - 1] * self.arm.tool;
    }

    /// End-effector (tool) frame in the world at q.
    pub fn ee_pose(&self, q: &[f64]) -> Isometry3<f64> {
        let mut frames = vec![Isometry3::identity(); self.n_arm() + 3];
        self.frames(q, &mut frames);
        frames[frames.len() - 1]
    }

    /// Planar end-effector position [x, y] in the world.
    pub fn ee_planar(&self, q: &[f64]) -> [f64; 2] {
        let p = self.ee_pose(q).translation.vector;
        [p.x, p.y]
    }

    /// The geometric Jacobian of the tool point in the world frame (6 × n: linear velocity
    /// rows, then angular), with respect to q̇. Wheel spin columns are zero.
    pub fn jacobian(&self, q: &[f64]) -> DMatrix<f64> {
        let mut frames = vec![Isometry3::identity(); self.n_arm() + 3];
        self.frames(q, &mut frames);
        let p = frames[frames.len() - 1].translation.vector;
        let mut jac = DMatrix::zeros(6, self.n());
        for (j, joint) in self.arm.joints.iter().enumerate() {
            let f = &frames[2 + j];
            let z = f.rotation * joint.axis.into_inner();
            let (lin, ang) = match joint.kind {
                JointKind::Revolute => (z.cross(&(p - f.translation.vector)), z),
                JointKind::Prismatic => (z, Vector3::zeros()),
            };
            jac.fixed_view_mut::<3, 1>(0, j).copy_from(&lin);
            jac.fixed_view_mut::<3, 1>(3, j).copy_from(&ang);
        }
        let k = self.platform_index();
        let r = p - frames[0].translation.vector;
        jac[(0, k)] = 1.0;
        jac[(1, k + 1)] = 1.0;
        jac[(0, k + 2)] = -r.y;
        jac[(1, k + 2)] = r.x;
        jac[(5, k + 2)] = 1.0;
        jac
    }

    /// J(q) of the planar end-effector position (2 × n).
    pub fn planar_jacobian(&self, q: &[f64]) -> DMatrix<f64> {
        self.jacobian(q).rows(0, 2).into_owned()
    }

    /// S(q) (n × ndof) with q̇ = S(q) u.
    pub fn s(&self, q: &[f64]) -> DMatrix<f64> {
        let (nm, dm) = (self.n_arm(), self.delta_mob());
        let mut s = DMatrix::zeros(self.n(), self.ndof());
        for j in 0..nm {
            s[(j, j)] = 1.0;
        }
        let k = self.platform_index();
        let r_sigma = rot_z(q[k + 2]) * &self.sigma;
        s.view_mut((k, nm), (3, dm)).copy_from(&r_sigma);
        for (i, w) in self.wheels.iter().enumerate() {
            let roll = w.rolling();
            for c in 0..dm {
                let dot: f64 = (0..3).map(|a| roll[a] * self.sigma[(a, c)]).sum();
                s[(self.spin_index() + i, nm + c)] = -dot / w.r;
            }
        }
        s
    }

    /// D(q) with D(q) q̇ = 0: a rolling row per wheel, then a no-skid row per wheel.
    pub fn d(&self, q: &[f64]) -> DMatrix<f64> {
        let nw = self.wheels.len();
        let k = self.platform_index();
        let r = rot_z(q[k + 2]);
        let mut d = DMatrix::zeros(2 * nw, self.n());
        for (i, w) in self.wheels.iter().enumerate() {
            for (row, c) in [(i, w.rolling()), (nw + i, w.no_skid())] {
                // c · R(ϑ)ᵀ ξ̇_p = (R(ϑ) c) · ξ̇_p
                let v = r * Vector3::new(c[0], c[1], c[2]);
                for a in 0..3 {
                    d[(row, k + a)] = v[a];
                }
            }
            d[(i, self.spin_index() + i)] = w.r;
        }
        d
    }

    /// J̄ = J S for the planar end-effector position (2 × ndof).
    pub fn jbar(&self, q: &[f64]) -> DMatrix<f64> {
        self.planar_jacobian(q) * self.s(q)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unicycle() -> Wmm {
        let src = include_str!("../../examples/robots/unicycle_2r.ron");
        crate::robot::load(src).expect("the example robot loads")
    }

    /// A deterministic pseudo-random sequence (no dependency, reproducible).
    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    fn random_q(m: &Wmm, seed: &mut u64) -> Vec<f64> {
        (0..m.n()).map(|_| 3.0 * lcg(seed)).collect()
    }

    #[test]
    fn unicycle_has_two_mobility_inputs() {
        let m = unicycle();
        assert_eq!((m.n(), m.ndof(), m.delta_mob()), (7, 4, 2));
        // Σ = [e_x, e_ϑ]: forward speed and turning rate.
        let sigma = m.sigma();
        let expect = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        assert!((sigma - expect).amax() < 1e-15, "{sigma}");
    }

    #[test]
    fn d_times_s_is_zero() {
        let m = unicycle();
        let mut seed = 7;
        for _ in 0..50 {
            let q = random_q(&m, &mut seed);
            let ds = m.d(&q) * m.s(&q);
            assert!(ds.amax() < 1e-12, "D S = {ds}");
        }
    }

    #[test]
    fn wheel_rates_match_the_worked_example() {
        // DESIGN.md §2: r φ̇_left = v − lω, r φ̇_right = v + lω.
        let m = unicycle();
        let s = m.s(&m.home);
        let (v, w) = (0.4, 0.3);
        let qd = &s * nalgebra::DVector::from_vec(vec![0.0, 0.0, v, w]);
        let (l, r) = (0.25, 0.1);
        assert!((r * qd[5] - (v - l * w)).abs() < 1e-12);
        assert!((r * qd[6] - (v + l * w)).abs() < 1e-12);
    }

    #[test]
    fn jbar_matches_finite_differences_along_admissible_motions() {
        let m = unicycle();
        let mut seed = 11;
        for _ in 0..20 {
            let q = random_q(&m, &mut seed);
            let u: Vec<f64> = (0..m.ndof()).map(|_| lcg(&mut seed)).collect();
            let qd = m.s(&q) * nalgebra::DVector::from_vec(u.clone());
            let h = 1e-6;
            let at = |sign: f64| {
                let qq: Vec<f64> = q
                    .iter()
                    .zip(qd.iter())
                    .map(|(a, b)| a + sign * h * b)
                    .collect();
                m.ee_planar(&qq)
            };
            let (p, n) = (at(1.0), at(-1.0));
            let fd = [(p[0] - n[0]) / (2.0 * h), (p[1] - n[1]) / (2.0 * h)];
            let an = m.jbar(&q) * nalgebra::DVector::from_vec(u);
            for k in 0..2 {
                let scale = an[k].abs().max(1.0);
                assert!(
                    (fd[k] - an[k]).abs() / scale < 1e-7,
                    "row {k}: fd {} vs {}",
                    fd[k],
                    an[k]
                );
            }
        }
    }

    #[test]
    fn planar_2r_forward_kinematics_by_hand() {
        let m = unicycle();
        let (q1, q2) = (0.3_f64, 1.2_f64);
        let (x, y, th) = (0.5_f64, -0.2_f64, 0.7_f64);
        let q = [q1, q2, x, y, th, 0.0, 0.0];
        // Arm base 0.1 m ahead of the platform centre, links 0.5 m and 0.4 m.
        let local = [
            0.1 + 0.5 * q1.cos() + 0.4 * (q1 + q2).cos(),
            0.5 * q1.sin() + 0.4 * (q1 + q2).sin(),
        ];
        let expect = [
            x + th.cos() * local[0] - th.sin() * local[1],
            y + th.sin() * local[0] + th.cos() * local[1],
        ];
        let got = m.ee_planar(&q);
        assert!((got[0] - expect[0]).abs() < 1e-12 && (got[1] - expect[1]).abs() < 1e-12);
        assert!((m.ee_pose(&q).translation.z - 0.3).abs() < 1e-12);
    }

    #[test]
    fn immobile_wheel_sets_are_rejected() {
        // Three fixed wheels pointing in three directions: no motion satisfies all no-skid rows.
        let rows = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert_eq!(kernel_basis(&rows), Err(ModelError::Immobile { rank: 3 }));
        let b = kernel_basis(&[[0.0, 1.0, 0.0], [0.0, 1.0, 0.5]]).expect("rank 2 moves");
        assert_eq!(b.ncols(), 1);
        assert!((b[(0, 0)].abs() - 1.0).abs() < 1e-12);
    }
}
