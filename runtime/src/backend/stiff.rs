//! The contact's stiff part, integrated exactly: the simulator's velocity equation in contact
//! is u̇ = F(q, u) with F's dependence on u through the tool's velocity v = J̄u stiff — the
//! board's friction, regularised below 1 mm/s, is a damper of μ f_n / 1 mm/s on the tool (a
//! time constant of a fraction of a millisecond on its effective mass), and the board's own
//! damping. Frozen at a step's start, that part is L = −Ā⁻¹J̄ᵀ K J̄ (K = −∂f/∂v, 3 × 3,
//! symmetric positive semi-definite), of rank at most 3. The step is Cox and Matthews'
//! exponential RK4 (ETDRK4) on u̇ = L u + N(q, u), N = F − L u: exact for the linear part
//! whatever its stiffness, classical RK4 when L = 0 (and fourth order for smooth problems, L
//! being only a rewrite of F).
//!
//! The matrix functions φ_k(hL) need no dense exponential: with L = X Y (X = −Ā⁻¹J̄ᵀ,
//! Y = K J̄), φ_k(hL) = I/k! + h X φ_{k+1}(hYX) Y, and hYX = −hKR (R = J̄Ā⁻¹J̄ᵀ, the tool's
//! inverse inertia) is similar to the symmetric −h CᵀKC (R = CCᵀ): three eigenvalues.

use nalgebra::{DMatrix, Matrix3, SymmetricEigen, Vector3};

use crate::linalg::cholesky_solve;

/// The frozen stiff part of one step and the φ functions of its eigenvalues.
#[derive(Debug, Clone)]
pub struct Stiff {
    /// X = −Ā⁻¹J̄ᵀ (ndof × 3).
    x: DMatrix<f64>,
    /// Y = K J̄ (3 × ndof).
    y: DMatrix<f64>,
    /// hYX = T⁻¹ (−hΛ) T: T = QᵀCᵀ and its inverse.
    t: Matrix3<f64>,
    t_inv: Matrix3<f64>,
    /// φ_1 … φ_4 at −(h/2)λ_i (`half`) and −hλ_i (`full`), the step h.
    half: [Vector3<f64>; 5],
    full: [Vector3<f64>; 5],
    h: f64,
    /// Work vectors (3).
    w: Vector3<f64>,
}

/// A combination Σ_k w_k φ_k of φ_0 = exp, φ_1, φ_2, φ_3.
pub type Phi = [f64; 4];

/// e^z.
pub const EXP: Phi = [1.0, 0.0, 0.0, 0.0];
/// φ_1.
pub const PHI1: Phi = [0.0, 1.0, 0.0, 0.0];
/// Cox and Matthews' final weights: φ_1 − 3φ_2 + 4φ_3, φ_2 − 2φ_3, −φ_2 + 4φ_3.
pub const F1: Phi = [0.0, 1.0, -3.0, 4.0];
pub const F2: Phi = [0.0, 0.0, 1.0, -2.0];
pub const F3: Phi = [0.0, 0.0, -1.0, 4.0];

const FACTORIAL: [f64; 5] = [1.0, 1.0, 2.0, 6.0, 24.0];

impl Stiff {
    /// The buffers for a robot of `ndof` inputs.
    pub fn new(ndof: usize) -> Self {
        Stiff {
            x: DMatrix::zeros(ndof, 3),
            y: DMatrix::zeros(3, ndof),
            t: Matrix3::identity(),
            t_inv: Matrix3::identity(),
            half: [Vector3::zeros(); 5],
            full: [Vector3::zeros(); 5],
            h: 0.0,
            w: Vector3::zeros(),
        }
    }

    /// Freezes L = −Ā⁻¹J̄ᵀ K J̄ for a step of `h`: `l` the Cholesky factor of Ā
    /// ([`crate::linalg::cholesky_in_place`]), `jbar` J̄ (3 × ndof), `k` = −∂f/∂v. False (and
    /// nothing to integrate exactly) where K vanishes or the factors are not finite.
    pub fn set(&mut self, l: &DMatrix<f64>, jbar: &DMatrix<f64>, k: &Matrix3<f64>, h: f64) -> bool {
        if k.iter().all(|&v| v == 0.0) || !k.iter().all(|v| v.is_finite()) {
            return false;
        }
        let ndof = jbar.ncols();
        // X = −Ā⁻¹J̄ᵀ, column by column.
        for r in 0..3 {
            let mut col = self.x.column_mut(r);
            for c in 0..ndof {
                col[c] = jbar[(r, c)];
            }
            cholesky_solve(l, col.as_mut_slice());
            col.neg_mut();
        }
        // R = J̄Ā⁻¹J̄ᵀ = −J̄X (symmetric: its lower triangle mirrored), C its Cholesky factor; a
        // singular R (J̄ losing rank) gets a relative floor, the stiffness along a direction the
        // tool cannot move in being of no account.
        let mut r = Matrix3::zeros();
        for i in 0..3 {
            for j in 0..=i {
                let v = -(0..ndof)
                    .map(|c| jbar[(i, c)] * self.x[(c, j)])
                    .sum::<f64>();
                r[(i, j)] = v;
                r[(j, i)] = v;
            }
        }
        let floor = 1e-12 * r.trace().abs().max(f64::MIN_POSITIVE);
        let Some(chol) = (r + Matrix3::identity() * floor).cholesky() else {
            return false;
        };
        let c = chol.l();
        let eig = SymmetricEigen::new(c.transpose() * k * c);
        let Some(c_t_inv) = c.transpose().try_inverse() else {
            return false;
        };
        self.t = eig.eigenvectors.transpose() * c.transpose();
        self.t_inv = c_t_inv * eig.eigenvectors;
        // Y = K J̄.
        self.y.gemm(1.0, k, jbar, 0.0);
        self.h = h;
        for i in 0..3 {
            let lambda = eig.eigenvalues[i].max(0.0);
            let (half, full) = (phis(-0.5 * h * lambda), phis(-h * lambda));
            for j in 0..5 {
                self.half[j][i] = half[j];
                self.full[j][i] = full[j];
            }
        }
        self.x.iter().all(|v| v.is_finite()) && self.t_inv.iter().all(|v| v.is_finite())
    }

    /// w = Y v.
    fn project(&mut self, v: &[f64]) {
        for r in 0..3 {
            self.w[r] = v.iter().enumerate().map(|(c, x)| self.y[(r, c)] * x).sum();
        }
    }

    /// out = L v.
    pub fn apply_l(&mut self, v: &[f64], out: &mut [f64]) {
        self.project(v);
        for (c, o) in out.iter_mut().enumerate() {
            *o = (0..3).map(|r| self.x[(c, r)] * self.w[r]).sum();
        }
    }

    /// out += s · f(h'L) v, f = Σ w_k φ_k, h' the step (`half`: its half).
    pub fn add(&mut self, f: Phi, half: bool, s: f64, v: &[f64], out: &mut [f64]) {
        let f0: f64 = (0..4).map(|k| f[k] / FACTORIAL[k]).sum();
        let (table, h) = if half {
            (&self.half, 0.5 * self.h)
        } else {
            (&self.full, self.h)
        };
        // g = Σ w_k φ_{k+1} at the eigenvalues: f(M) − f(0) = M g(M).
        let mut g = Vector3::zeros();
        for k in 0..4 {
            if f[k] != 0.0 {
                g += table[k] * f[k];
            }
        }
        self.project(v);
        let z = self.t_inv * (self.t * self.w).component_mul(&g);
        for (c, o) in out.iter_mut().enumerate() {
            let xz: f64 = (0..3).map(|r| self.x[(c, r)] * z[r]).sum();
            *o += s * (f0 * v[c] + h * xz);
        }
    }
}

/// φ_1(z) … φ_4(z) (index 0 … 3; index 4 unused, 0), z ≤ 0: by their series near 0, by the
/// recurrence φ_{k+1} = (φ_k − 1/k!)/z elsewhere (which loses digits only for small z).
fn phis(z: f64) -> [f64; 5] {
    if z.abs() < 1.0 {
        phi_series(z)
    } else {
        phi_recurrence(z)
    }
}

/// φ_k(z) = Σ_j z^j/(j+k)!: 20 terms leave less than 1/20! ≈ 4e-19 for |z| ≤ 1.
fn phi_series(z: f64) -> [f64; 5] {
    let mut out = [0.0; 5];
    for (k, o) in out.iter_mut().take(4).enumerate() {
        let k = k + 1;
        let mut term = 1.0 / FACTORIAL[k];
        let mut sum = term;
        for j in 1..20 {
            term *= z / (j + k) as f64;
            sum += term;
        }
        *o = sum;
    }
    out
}

fn phi_recurrence(z: f64) -> [f64; 5] {
    let mut out = [0.0; 5];
    let mut phi = z.exp();
    for (k, o) in out.iter_mut().take(4).enumerate() {
        phi = (phi - 1.0 / FACTORIAL[k]) / z;
        *o = phi;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::cholesky_in_place;

    /// φ_k(A) for a dense A: the top-right block of the exponential of [[A, I, 0…], [0, 0, I…],
    /// …] (Higham, Functions of Matrices, thm. 10.11 form).
    fn dense_phi(a: &DMatrix<f64>, k: usize) -> DMatrix<f64> {
        let n = a.nrows();
        let m = n * (k + 1);
        let mut big = DMatrix::zeros(m, m);
        big.view_mut((0, 0), (n, n)).copy_from(a);
        for b in 0..k {
            big.view_mut((b * n, (b + 1) * n), (n, n))
                .copy_from(&DMatrix::identity(n, n));
        }
        let e = big.exp();
        e.view((0, k * n), (n, n)).into_owned()
    }

    fn case(ndof: usize, seed: u64) -> (DMatrix<f64>, DMatrix<f64>, Matrix3<f64>) {
        let mut s = seed;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let b = DMatrix::from_fn(ndof, ndof, |_, _| rnd());
        let a = &b * b.transpose() + DMatrix::identity(ndof, ndof) * 0.2;
        let jbar = DMatrix::from_fn(3, ndof, |_, _| rnd());
        // A friction-like K: c (I − nnᵀ) plus the normal damping.
        let n = Vector3::new(rnd(), rnd(), rnd()).normalize();
        let k = (Matrix3::identity() - n * n.transpose()) * 800.0 + n * n.transpose() * 30.0;
        (a, jbar, k)
    }

    #[test]
    fn the_low_rank_phi_functions_are_the_dense_ones() {
        for (ndof, seed, h) in [(6, 1, 1e-3), (9, 2, 5e-3), (13, 3, 2.5e-3), (4, 4, 0.05)] {
            let (a, jbar, k) = case(ndof, seed);
            let mut l = a.clone();
            assert!(cholesky_in_place(&mut l));
            let mut st = Stiff::new(ndof);
            assert!(st.set(&l, &jbar, &k, h));
            let big_l = -a
                .clone()
                .cholesky()
                .expect("positive definite")
                .solve(&jbar.transpose())
                * k
                * &jbar;
            let v: Vec<f64> = (0..ndof).map(|i| (i as f64 * 0.7).sin()).collect();
            let dv = nalgebra::DVector::from_column_slice(&v);
            // L v.
            let mut out = vec![0.0; ndof];
            st.apply_l(&v, &mut out);
            let want = &big_l * &dv;
            for i in 0..ndof {
                assert!((out[i] - want[i]).abs() < 1e-9 * want.amax().max(1.0));
            }
            for (f, half) in [
                (EXP, true),
                (EXP, false),
                (PHI1, true),
                (F1, false),
                (F2, false),
                (F3, false),
            ] {
                let hh = if half { 0.5 * h } else { h };
                let m = &big_l * hh;
                let mut dense = DMatrix::zeros(ndof, ndof);
                for (kk, &w) in f.iter().enumerate() {
                    if w != 0.0 {
                        dense += dense_phi(&m, kk) * w;
                    }
                }
                let want = &dense * &dv;
                let mut out = vec![0.0; ndof];
                st.add(f, half, 1.0, &v, &mut out);
                let err = (0..ndof)
                    .map(|i| (out[i] - want[i]).abs())
                    .fold(0.0, f64::max);
                assert!(
                    err < 1e-10 * want.amax().max(1.0),
                    "ndof {ndof}, h {h}, {f:?} half {half}: {err:e}"
                );
            }
        }
    }

    #[test]
    fn the_phi_functions_agree_where_the_series_meets_the_recurrence() {
        for z in [-1.0, -1.5, -0.99] {
            let (a, b) = (phi_series(z), phi_recurrence(z));
            for k in 0..4 {
                assert!(
                    (a[k] - b[k]).abs() < 1e-14,
                    "φ_{} at {z}: {} against {}",
                    k + 1,
                    a[k],
                    b[k]
                );
            }
        }
        // φ_1(0) = 1, φ_4(0) = 1/24; φ_1(−50) = (1 − e⁻⁵⁰)/50.
        assert_eq!(phis(0.0)[0], 1.0);
        assert!((phis(0.0)[3] - 1.0 / 24.0).abs() < 1e-16);
        assert!((phis(-50.0)[0] - (1.0 - (-50.0f64).exp()) / 50.0).abs() < 1e-16);
    }
}
