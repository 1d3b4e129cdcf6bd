//! The kinematic quantities of one control tick, evaluated into preallocated buffers: forward
//! kinematics, J, S, J̄ = J S, the weighted pseudo-inverse J̄⋆ = W⁻¹J̄ᵀ(J̄W⁻¹J̄ᵀ)⁻¹ (Cholesky;
//! damped least squares near singularities, reported) and the null-space projection I − J̄⋆J̄
//! (applied to a vector in O(m n_mob), [`Workspace::null_times`]; the matrix on demand).
//!
//! [`Workspace::evaluate`] allocates nothing: every matrix is sized once, in
//! [`Workspace::new`]. The model's convenience functions (`Wmm::s`, `Wmm::op_jbar`, ...)
//! compute the same quantities into fresh matrices, and tests compare the two.

use nalgebra::{DMatrix, Isometry3};

use crate::linalg::cholesky_in_place;
use crate::model::{Operational, Wmm};

/// The weighting W of the pseudo-inverse, over the mobility inputs [u_m ; η].
#[derive(Debug, Clone, PartialEq)]
pub enum Weighting {
    /// W = I: the minimum-norm solution.
    Identity,
    /// W = diag(w), every w_i > 0 (e.g. actuator sizes).
    Diagonal(Vec<f64>),
    /// W symmetric positive definite, supplied (e.g. an inertia matrix).
    Matrix(DMatrix<f64>),
}

/// The weighting is not usable.
#[derive(Debug, Clone, PartialEq)]
pub enum WeightError {
    /// It has the wrong size for the robot's mobility inputs.
    Size { expected: usize, got: usize },
    /// It is not positive definite (a diagonal entry ≤ 0, or Cholesky failed).
    NotPositiveDefinite,
}

impl std::fmt::Display for WeightError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            WeightError::Size { expected, got } => {
                write!(
                    f,
                    "the weighting has size {got}, the robot has {expected} mobility inputs"
                )
            }
            WeightError::NotPositiveDefinite => {
                f.write_str("the weighting is not positive definite")
            }
        }
    }
}

impl std::error::Error for WeightError {}

/// When and how much the pseudo-inverse is damped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Damping {
    /// Below this smallest singular value of J̄ W^{-1/2}, damp.
    pub sigma_min: f64,
    /// λ at σ = 0; λ² = λ_max² (1 − (σ/σ_min)²) in between (Nakamura–Maciejewski).
    pub lambda_max: f64,
}

impl Default for Damping {
    fn default() -> Self {
        Damping {
            sigma_min: 0.02,
            lambda_max: 0.05,
        }
    }
}

/// Buffers and results of one evaluation.
#[derive(Debug, Clone)]
pub struct Workspace {
    pub op: Operational,
    pub damping: Damping,
    /// World frames: platform, arm base, each joint, tool (see [`Wmm::frames`]).
    pub frames: Vec<Isometry3<f64>>,
    /// J(q), m × n.
    pub j: DMatrix<f64>,
    /// S(q), n × ndof.
    pub s: DMatrix<f64>,
    /// J̄ = J S on the mobility inputs, m × (n_m + δ_mob).
    pub jbar: DMatrix<f64>,
    /// J̄⋆, (n_m + δ_mob) × m.
    pub pinv: DMatrix<f64>,
    /// I − J̄⋆ J̄, (n_m + δ_mob) × (n_m + δ_mob): filled by [`Workspace::null_projector`] only
    /// (the control core projects vectors with [`Workspace::null_times`]).
    pub null: DMatrix<f64>,
    /// Damping used by the last evaluation (0: exact inverse).
    pub lambda: f64,
    /// Smallest singular value of J̄ W^{-1/2} when it was below the damping threshold; the
    /// threshold itself otherwise (it was not computed further).
    pub sigma_min: f64,
    /// W⁻¹ (diagonal kept as a matrix too: the product is one loop either way).
    w_inv: DMatrix<f64>,
    w_inv_diag: Option<Vec<f64>>,
    /// W = I: M = J̄J̄ᵀ, whose factor is then the manipulability's too.
    identity: bool,
    /// Cholesky factor of a weight set per tick ([`Workspace::set_weight_matrix`]).
    w_chol: DMatrix<f64>,
    /// J̄ W⁻¹ (m × nmob): the transpose of W⁻¹ J̄ᵀ.
    wj: DMatrix<f64>,

    /// J̄ W⁻¹ J̄ᵀ (+ λ² I), then its Cholesky factor.
    mmat: DMatrix<f64>,
    /// M, kept while `mmat` is factored.
    scratch: DMatrix<f64>,
    /// M − σ_t² I, factored to test for a singularity.
    test: DMatrix<f64>,
    sigma: DMatrix<f64>,
}

impl Workspace {
    pub fn new(model: &Wmm, op: Operational, weighting: Weighting) -> Result<Self, WeightError> {
        let m = op.rows().len();
        let n = model.n();
        let nmob = model.n_arm() + model.delta_mob();
        let identity = weighting == Weighting::Identity;
        let (w_inv, w_inv_diag) = match weighting {
            Weighting::Identity => (DMatrix::identity(nmob, nmob), Some(vec![1.0; nmob])),
            Weighting::Diagonal(d) => {
                if d.len() != nmob {
                    return Err(WeightError::Size {
                        expected: nmob,
                        got: d.len(),
                    });
                }
                if d.iter().any(|&w| !(w > 0.0 && w.is_finite())) {
                    return Err(WeightError::NotPositiveDefinite);
                }
                let inv: Vec<f64> = d.iter().map(|w| 1.0 / w).collect();
                (
                    DMatrix::from_diagonal(&nalgebra::DVector::from_vec(inv.clone())),
                    Some(inv),
                )
            }
            Weighting::Matrix(w) => {
                if w.nrows() != nmob || w.ncols() != nmob {
                    return Err(WeightError::Size {
                        expected: nmob,
                        got: w.nrows(),
                    });
                }
                let sym = (&w - w.transpose()).amax() <= 1e-12 * w.amax().max(1.0);
                let inv = w
                    .cholesky()
                    .filter(|_| sym)
                    .ok_or(WeightError::NotPositiveDefinite)?
                    .inverse();
                (inv, None)
            }
        };
        Ok(Workspace {
            op,
            damping: Damping::default(),
            frames: vec![Isometry3::identity(); model.n_frames()],
            j: DMatrix::zeros(m, n),
            s: DMatrix::zeros(n, model.ndof()),
            jbar: DMatrix::zeros(m, nmob),
            pinv: DMatrix::zeros(nmob, m),
            null: DMatrix::zeros(nmob, nmob),
            lambda: 0.0,
            sigma_min: 0.0,
            w_inv,
            w_inv_diag,
            identity,
            w_chol: DMatrix::zeros(nmob, nmob),
            wj: DMatrix::zeros(m, nmob),

            mmat: DMatrix::zeros(m, m),
            scratch: DMatrix::zeros(m, m),
            test: DMatrix::zeros(m, m),
            sigma: DMatrix::zeros(3, model.delta_mob()),
        })
    }

    /// Replaces the weighting by W = the leading (n_m + δ_mob) block of `w` (e.g. the inertia
    /// Ā(q) of this tick, for the inertia-weighted inverse). Allocates nothing; W must be
    /// symmetric positive definite.
    pub fn set_weight_matrix(&mut self, w: &DMatrix<f64>) -> Result<(), WeightError> {
        let nmob = self.jbar.ncols();
        if w.nrows() < nmob || w.ncols() < nmob {
            return Err(WeightError::Size {
                expected: nmob,
                got: w.nrows(),
            });
        }
        // Factor the block in `w_chol`, then W⁻¹ column by column into `w_inv`.
        for c in 0..nmob {
            for r in 0..nmob {
                self.w_chol[(r, c)] = w[(r, c)];
            }
        }
        if !cholesky_in_place(&mut self.w_chol) {
            return Err(WeightError::NotPositiveDefinite);
        }
        let l = self.w_chol.as_slice();
        let inv = self.w_inv.as_mut_slice();
        inv.fill(0.0);
        for c in 0..nmob {
            let col = &mut inv[c * nmob..(c + 1) * nmob];
            col[c] = 1.0;
            for i in 0..nmob {
                let mut s = col[i];
                for k in 0..i {
                    s -= l[i + k * nmob] * col[k];
                }
                col[i] = s / l[i + i * nmob];
            }
            for i in (0..nmob).rev() {
                let mut s = col[i];
                for k in i + 1..nmob {
                    s -= l[k + i * nmob] * col[k];
                }
                col[i] = s / l[i + i * nmob];
            }
        }
        self.w_inv_diag = None;
        self.identity = false;
        Ok(())
    }

    /// The manipulability √det(J̄J̄ᵀ) at the last evaluation, with the Cholesky factor of J̄J̄ᵀ
    /// left in `gram`'s lower triangle ([`crate::linalg::manipulability`]). Under the identity
    /// weighting an undamped evaluation has factored J̄J̄ᵀ already: it is copied, not
    /// recomputed (the same sums in the same order: the same bits).
    pub fn manipulability(&self, gram: &mut DMatrix<f64>) -> f64 {
        if !(self.identity && self.lambda == 0.0) {
            return crate::linalg::manipulability(&self.jbar, gram);
        }
        let m = self.mmat.nrows();
        let (l, g) = (self.mmat.as_slice(), gram.as_mut_slice());
        g.fill(0.0);
        let mut w = 1.0;
        for c in 0..m {
            g[c * m + c..(c + 1) * m].copy_from_slice(&l[c * m + c..(c + 1) * m]);
            w *= l[c * m + c];
        }
        w
    }

    /// Whether the last evaluation's J̄⋆ is J̄ᵀ(J̄J̄ᵀ)⁻¹ (the identity weighting, undamped):
    /// then (J̄J̄ᵀ)⁻¹J̄ = J̄⋆ᵀ, the manipulability gradient's factor, needs no solve of its own.
    pub fn pinv_is_gram_inverse(&self) -> bool {
        self.identity && self.lambda == 0.0
    }

    /// The tool frame from the last evaluation (what [`Wmm::ee_pose`] computes).
    pub fn tool(&self) -> Isometry3<f64> {
        self.frames[self.frames.len() - 1]
    }

    /// Evaluates everything at q. Allocates nothing.
    pub fn evaluate(&mut self, model: &Wmm, q: &[f64]) {
        model.frames(q, &mut self.frames);
        // The wheel columns of J were zeroed when the workspace was made and are never written.
        model.jacobian_into(&self.frames, self.op.rows(), &mut self.j);
        model.sigma_into(q, &mut self.sigma);
        model.s_into(q, &self.sigma, &mut self.s);
        self.jbar_from_structure(model);
        self.pseudo_inverse();
    }

    /// J̄ = J S using S's structure: the arm block of S is I, the platform block R(ϑ)Σ, and J is
    /// zero on the wheel coordinates.
    fn jbar_from_structure(&mut self, model: &Wmm) {
        let (nm, dm) = (model.n_arm(), model.delta_mob());
        let m = self.j.nrows();
        let p = model.platform_index();
        let n = model.n();
        // The platform block R(ϑ)Σ of S, already computed.
        let sm = self.s.as_slice();
        let j = self.j.as_slice();
        let jbar = self.jbar.as_mut_slice();
        jbar[..nm * m].copy_from_slice(&j[..nm * m]);
        let (jx, jy, jt) = (
            &j[p * m..(p + 1) * m],
            &j[(p + 1) * m..(p + 2) * m],
            &j[(p + 2) * m..(p + 3) * m],
        );
        for k in 0..dm {
            let col = (nm + k) * n + p;
            let (rx, ry, e) = (sm[col], sm[col + 1], sm[col + 2]);
            let out = &mut jbar[(nm + k) * m..(nm + k + 1) * m];
            for i in 0..m {
                out[i] = jx[i] * rx + jy[i] * ry + jt[i] * e;
            }
        }
    }

    /// J̄⋆ = W⁻¹J̄ᵀ(J̄W⁻¹J̄ᵀ + λ²I)⁻¹ and N = I − J̄⋆J̄. The loops run over contiguous
    /// columns (nalgebra matrices are column-major).
    ///
    /// Whether to damp is decided exactly: damp iff σ_min(J̄W^{-1/2}) < σ_t, i.e. iff
    /// M − σ_t² I is not positive definite. The common case is settled without that second
    /// factorisation: 1/tr(M⁻¹) ≤ λ_min(M), and tr(M⁻¹) = Σ_r w_r ‖row r of J̄⋆‖² for a
    /// diagonal W, so once J̄⋆ is known, 1/tr(M⁻¹) ≥ σ_t² proves there is nothing to damp.
    fn pseudo_inverse(&mut self) {
        let (m, nmob) = (self.jbar.nrows(), self.jbar.ncols());
        self.weighted_transpose();
        self.gram();
        self.scratch.copy_from(&self.mmat);
        let t2 = self.damping.sigma_min * self.damping.sigma_min;
        let exact = self.factor_and_solve()
            && match &self.w_inv_diag {
                Some(d) => {
                    let pinv = self.pinv.as_slice();
                    let mut trace = 0.0;
                    for c in 0..m {
                        for (r, &p) in pinv[c * nmob..(c + 1) * nmob].iter().enumerate() {
                            trace += p * p / d[r];
                        }
                    }
                    trace * t2 <= 1.0 || self.not_singular(t2)
                }
                None => self.not_singular(t2),
            };
        if exact {
            self.lambda = 0.0;
            self.sigma_min = self.damping.sigma_min;
        } else {
            // scratch = M: its smallest eigenvalue gives σ_min and the damping.
            self.mmat.copy_from(&self.scratch);
            let lmin = min_eigenvalue_in_place(&mut self.scratch).max(0.0);
            self.sigma_min = lmin.sqrt();
            let ratio = (self.sigma_min / self.damping.sigma_min).min(1.0);
            self.lambda = self.damping.lambda_max * (1.0 - ratio * ratio).sqrt();
            // λ > 0 whenever σ_min < σ_t; keep the diagonal strictly positive even at λ → 0.
            let l2 = (self.lambda * self.lambda).max(f64::MIN_POSITIVE);
            for i in 0..m {
                self.mmat[(i, i)] += l2;
            }
            if !self.factor_and_solve() {
                // J̄ exactly zero in some direction with λ rounded away: full damping.
                self.lambda = self.damping.lambda_max;
                self.gram();
                for i in 0..m {
                    self.mmat[(i, i)] += self.lambda * self.lambda;
                }
                self.factor_and_solve();
            }
        }
    }

    /// N x = x − J̄⋆(J̄ x) for the last evaluation, into `out` (n_mob values). Allocates
    /// nothing.
    pub fn null_times(&self, x: &[f64], out: &mut [f64]) {
        let (m, nmob) = (self.jbar.nrows(), self.jbar.ncols());
        let (jbar, pinv) = (self.jbar.as_slice(), self.pinv.as_slice());
        let mut y = [0.0; 6];
        for (c, &xc) in x.iter().enumerate().take(nmob) {
            for (yi, &j) in y.iter_mut().zip(&jbar[c * m..(c + 1) * m]) {
                *yi += j * xc;
            }
        }
        out[..nmob].copy_from_slice(&x[..nmob]);
        for (i, &yi) in y.iter().enumerate().take(m) {
            for (o, &p) in out.iter_mut().zip(&pinv[i * nmob..(i + 1) * nmob]) {
                *o -= p * yi;
            }
        }
    }

    /// Nᵀ x = x − J̄ᵀ(J̄⋆ᵀ x) for the last evaluation, into `out` (n_mob values). Allocates
    /// nothing.
    pub fn null_transpose_times(&self, x: &[f64], out: &mut [f64]) {
        let (m, nmob) = (self.jbar.nrows(), self.jbar.ncols());
        let (jbar, pinv) = (self.jbar.as_slice(), self.pinv.as_slice());
        let mut y = [0.0; 6];
        for (i, yi) in y.iter_mut().enumerate().take(m) {
            *yi = pinv[i * nmob..(i + 1) * nmob]
                .iter()
                .zip(x)
                .map(|(p, x)| p * x)
                .sum();
        }
        for (c, o) in out.iter_mut().enumerate().take(nmob) {
            let col = &jbar[c * m..(c + 1) * m];
            *o = x[c] - col.iter().zip(&y).map(|(j, y)| j * y).sum::<f64>();
        }
    }

    /// `wj` = J̄ W⁻¹ (m × nmob), the transpose of W⁻¹ J̄ᵀ: column k is Σ_l W⁻¹_kl J̄_col_l.
    fn weighted_transpose(&mut self) {
        let (m, nmob) = (self.jbar.nrows(), self.jbar.ncols());
        let jbar = self.jbar.as_slice();
        let wj = self.wj.as_mut_slice();
        match &self.w_inv_diag {
            Some(d) => {
                for (k, &w) in d.iter().enumerate() {
                    for (o, &j) in wj[k * m..(k + 1) * m]
                        .iter_mut()
                        .zip(&jbar[k * m..(k + 1) * m])
                    {
                        *o = w * j;
                    }
                }
            }
            None => {
                let w_inv = self.w_inv.as_slice();
                for k in 0..nmob {
                    let out = &mut wj[k * m..(k + 1) * m];
                    out.fill(0.0);
                    for l in 0..nmob {
                        let w = w_inv[k + l * nmob];
                        for (o, &j) in out.iter_mut().zip(&jbar[l * m..(l + 1) * m]) {
                            *o += w * j;
                        }
                    }
                }
            }
        }
    }

    /// `mmat` = M = J̄ W⁻¹ J̄ᵀ = Σ_k (J̄ W⁻¹)_col_k J̄_col_kᵀ. The whole square is
    /// accumulated: full-length column updates vectorise better than the triangle's short ones.
    fn gram(&mut self) {
        let (m, nmob) = (self.jbar.nrows(), self.jbar.ncols());
        let (jbar, wj) = (self.jbar.as_slice(), self.wj.as_slice());
        let mm = self.mmat.as_mut_slice();
        mm.fill(0.0);
        for k in 0..nmob {
            let a = &wj[k * m..(k + 1) * m];
            let b = &jbar[k * m..(k + 1) * m];
            for (col, &bc) in mm.chunks_exact_mut(m).zip(b) {
                for (o, &ar) in col.iter_mut().zip(a) {
                    *o += ar * bc;
                }
            }
        }
    }

    /// Is M − t² I positive definite (M in `scratch`, left unchanged)?
    fn not_singular(&mut self, t2: f64) -> bool {
        self.test.copy_from(&self.scratch);
        for i in 0..self.test.nrows() {
            self.test[(i, i)] -= t2;
        }
        cholesky_in_place(&mut self.test)
    }

    /// Factors `mmat` = L Lᵀ in place and sets J̄⋆ = W⁻¹J̄ᵀ M⁻¹ by whole-column operations
    /// (independent across rows, so they pipeline): Y Lᵀ = W⁻¹J̄ᵀ forward, then J̄⋆ L = Y
    /// backward. False if `mmat` is not positive definite.
    fn factor_and_solve(&mut self) -> bool {
        if !cholesky_in_place(&mut self.mmat) {
            return false;
        }
        let (m, nmob) = (self.jbar.nrows(), self.jbar.ncols());
        let (l, wj) = (self.mmat.as_slice(), self.wj.as_slice());
        let pinv = self.pinv.as_mut_slice();
        for r in 0..nmob {
            for j in 0..m {
                pinv[r + j * nmob] = wj[j + r * m];
            }
        }
        for j in 0..m {
            let (done, rest) = pinv.split_at_mut(j * nmob);
            let col = &mut rest[..nmob];
            for k in 0..j {
                let f = l[j + k * m];
                for (o, &y) in col.iter_mut().zip(&done[k * nmob..(k + 1) * nmob]) {
                    *o -= f * y;
                }
            }
            let inv = 1.0 / l[j + j * m];
            col.iter_mut().for_each(|o| *o *= inv);
        }
        for j in (0..m).rev() {
            let (head, tail) = pinv.split_at_mut((j + 1) * nmob);
            let col = &mut head[j * nmob..];
            for k in j + 1..m {
                let f = l[k + j * m];
                for (o, &p) in col
                    .iter_mut()
                    .zip(&tail[(k - j - 1) * nmob..(k - j) * nmob])
                {
                    *o -= f * p;
                }
            }
            let inv = 1.0 / l[j + j * m];
            col.iter_mut().for_each(|o| *o *= inv);
        }
        true
    }

    /// Fills [`Workspace::null`] with N = I − J̄⋆ J̄ of the last evaluation: column s = e_s −
    /// Σ_j J̄⋆_col_j J̄_js. With a diagonal W⁻¹ = D, J̄⋆J̄ = D K with K = J̄ᵀM⁻¹J̄ symmetric, so
    /// (J̄⋆J̄)_sr = (d_s / d_r) (J̄⋆J̄)_rs: only the lower triangle is computed.
    pub fn null_projector(&mut self) -> &DMatrix<f64> {
        let (m, nmob) = (self.jbar.nrows(), self.jbar.ncols());
        let (jbar, pinv) = (self.jbar.as_slice(), self.pinv.as_slice());
        let null = self.null.as_mut_slice();
        let lower_only = self.w_inv_diag.is_some();
        for s in 0..nmob {
            let from = if lower_only { s } else { 0 };
            let out = &mut null[s * nmob + from..(s + 1) * nmob];
            out.fill(0.0);
            for j in 0..m {
                let f = jbar[j + s * m];
                for (o, &p) in out.iter_mut().zip(&pinv[j * nmob + from..(j + 1) * nmob]) {
                    *o -= p * f;
                }
            }
        }
        if let Some(d) = &self.w_inv_diag {
            for s in 0..nmob {
                for r in s + 1..nmob {
                    null[s + r * nmob] = null[r + s * nmob] * (d[s] / d[r]);
                }
            }
        }
        for s in 0..nmob {
            null[s + s * nmob] += 1.0;
        }
        &self.null
    }
}

/// The smallest eigenvalue of a symmetric matrix, by cyclic Jacobi rotations in place.
fn min_eigenvalue_in_place(a: &mut DMatrix<f64>) -> f64 {
    let n = a.nrows();
    for _sweep in 0..50 {
        let mut off = 0.0;
        for p in 0..n {
            for q in p + 1..n {
                off += a[(p, q)] * a[(p, q)];
            }
        }
        if off < 1e-30 * (1.0 + a.norm_squared()) {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = a[(p, q)];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[(q, q)] - a[(p, p)]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let (akp, akq) = (a[(k, p)], a[(k, q)]);
                    a[(k, p)] = c * akp - s * akq;
                    a[(k, q)] = s * akp + c * akq;
                }
                for k in 0..n {
                    let (apk, aqk) = (a[(p, k)], a[(q, k)]);
                    a[(p, k)] = c * apk - s * aqk;
                    a[(q, k)] = s * apk + c * aqk;
                }
            }
        }
    }
    (0..n).map(|i| a[(i, i)]).fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot(file: &str) -> Wmm {
        let path = format!("{}/../examples/robots/{file}", env!("CARGO_MANIFEST_DIR"));
        let src = std::fs::read_to_string(path).expect("example exists");
        crate::files::robot::load(&src).expect("valid")
    }

    #[test]
    fn workspace_agrees_with_the_model_functions() {
        let m = robot("unicycle_castor_6r.ron");
        let mut q = m.home.clone();
        q[m.platform_index() + 2] = 0.8;
        q[m.castor_index()] = 0.4;
        for op in Operational::ALL {
            let mut ws = Workspace::new(&m, op, Weighting::Identity).expect("weights");
            ws.evaluate(&m, &q);
            assert!((&ws.j - m.op_jacobian(&q, op)).amax() < 1e-15);
            assert!((&ws.s - m.s(&q)).amax() < 1e-15);
            assert!((&ws.jbar - m.op_jbar(&q, op)).amax() < 1e-14);
            // The manipulability from the evaluation's own factor, bit for bit the one
            // computed afresh (and with a weighting, computed afresh).
            let k = ws.jbar.nrows();
            let (mut a, mut b) = (DMatrix::zeros(k, k), DMatrix::zeros(k, k));
            let w = ws.manipulability(&mut a);
            assert_eq!(w, crate::linalg::manipulability(&ws.jbar, &mut b), "{op:?}");
            assert_eq!(a.lower_triangle(), b.lower_triangle());
            let d = vec![2.0; ws.jbar.ncols()];
            let mut weighted = Workspace::new(&m, op, Weighting::Diagonal(d)).expect("weights");
            weighted.evaluate(&m, &q);
            assert_eq!(weighted.manipulability(&mut a), w);
        }
    }

    #[test]
    fn weighted_pseudo_inverse_is_a_right_inverse_and_w_minimal() {
        let m = robot("unicycle_castor_6r.ron");
        let q = m.home.clone();
        let nmob = m.n_arm() + m.delta_mob();
        let diag: Vec<f64> = (0..nmob).map(|k| 0.5 + 0.3 * k as f64).collect();
        let mut full =
            DMatrix::from_fn(nmob, nmob, |i, j| 0.1 / (1.0 + (i as f64 - j as f64).abs()));
        full += DMatrix::from_diagonal(&nalgebra::DVector::from_vec(diag.clone()));
        for weighting in [
            Weighting::Identity,
            Weighting::Diagonal(diag.clone()),
            Weighting::Matrix(full.clone()),
        ] {
            let w = match &weighting {
                Weighting::Identity => DMatrix::identity(nmob, nmob),
                Weighting::Diagonal(d) => {
                    DMatrix::from_diagonal(&nalgebra::DVector::from_vec(d.clone()))
                }
                Weighting::Matrix(w) => w.clone(),
            };
            let mut ws = Workspace::new(&m, Operational::Position, weighting).expect("weights");
            ws.evaluate(&m, &q);
            assert_eq!(ws.lambda, 0.0);
            let jp = &ws.jbar * &ws.pinv;
            assert!((jp - DMatrix::identity(3, 3)).amax() < 1e-12);
            // Reference: the definition, with explicit inverses.
            let w_inv = w.clone().try_inverse().expect("invertible");
            let reference = &w_inv
                * ws.jbar.transpose()
                * (&ws.jbar * &w_inv * ws.jbar.transpose())
                    .try_inverse()
                    .expect("full rank");
            assert!((&ws.pinv - reference).amax() < 1e-10);
            // N projects onto ker J̄ and is idempotent.
            let n = ws.null_projector().clone();
            assert!((&ws.jbar * &n).amax() < 1e-12);
            assert!((&n * &n - &n).amax() < 1e-12);
            // The projections of a vector agree with the matrix.
            let x: Vec<f64> = (0..n.ncols()).map(|k| (k as f64 * 0.7).sin()).collect();
            let (mut a, mut b) = (vec![0.0; x.len()], vec![0.0; x.len()]);
            ws.null_times(&x, &mut a);
            ws.null_transpose_times(&x, &mut b);
            let xv = nalgebra::DVector::from_column_slice(&x);
            let (na, nb) = (&n * &xv, n.transpose() * &xv);
            for k in 0..x.len() {
                assert!((a[k] - na[k]).abs() < 1e-12 && (b[k] - nb[k]).abs() < 1e-12);
            }
        }
        assert_eq!(
            Workspace::new(&m, Operational::Planar, Weighting::Diagonal(vec![1.0; 3])).map(|_| ()),
            Err(WeightError::Size {
                expected: nmob,
                got: 3
            })
        );
        assert_eq!(
            Workspace::new(
                &m,
                Operational::Planar,
                Weighting::Diagonal(vec![-1.0; nmob])
            )
            .map(|_| ()),
            Err(WeightError::NotPositiveDefinite)
        );
    }

    #[test]
    fn damped_near_a_singularity_and_reported() {
        // The 6R arm alone, stretched, with full pose: J̄ loses rank when the platform cannot
        // supply the missing direction. Use the position of the 2R arm at full extension with
        // the platform's mobility frozen by a huge weight.
        let m = robot("unicycle_2r.ron");
        let mut q = m.home.clone();
        q[0] = 0.0;
        q[1] = 0.0;
        let big = 1e12;
        let mut ws = Workspace::new(
            &m,
            Operational::Planar,
            Weighting::Diagonal(vec![1.0, 1.0, big, big]),
        )
        .expect("weights");
        ws.evaluate(&m, &q);
        assert!(ws.lambda > 0.0, "stretched arm: σ_min {}", ws.sigma_min);
        assert!(ws.sigma_min < 1e-5);
        // Bent: exact again.
        q[1] = 1.0;
        ws.evaluate(&m, &q);
        assert_eq!(ws.lambda, 0.0);
    }

    #[test]
    fn damping_is_decided_exactly_by_the_smallest_singular_value() {
        // Sweep through the stretched-arm singularity with the platform weighted out, and
        // compare with σ_min from nalgebra's eigenvalues of J̄ W⁻¹ J̄ᵀ.
        let m = robot("unicycle_2r.ron");
        let big = 1e6;
        let w = [1.0, 1.0, big, big];
        for weighting in [
            Weighting::Diagonal(w.to_vec()),
            Weighting::Matrix(DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(
                &w,
            ))),
        ] {
            let mut ws = Workspace::new(&m, Operational::Planar, weighting).expect("weights");
            let mut damped = 0;
            for k in 0..400 {
                let mut q = m.home.clone();
                q[1] = -0.2 + 0.001 * k as f64;
                ws.evaluate(&m, &q);
                let w_inv = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
                    4,
                    w.iter().map(|x| 1.0 / x),
                ));
                let mm = &ws.jbar * w_inv * ws.jbar.transpose();
                let sigma = mm.symmetric_eigenvalues().min().max(0.0).sqrt();
                let t = ws.damping.sigma_min;
                assert_eq!(ws.lambda > 0.0, sigma < t, "q2 = {}: σ {sigma}", q[1]);
                if sigma < t {
                    damped += 1;
                    let r = sigma / t;
                    let expect = ws.damping.lambda_max * (1.0 - r * r).sqrt();
                    assert!(
                        (ws.lambda - expect).abs() < 1e-9,
                        "λ {} vs {expect}",
                        ws.lambda
                    );
                    // The damped inverse: J̄ᵀ... = W⁻¹J̄ᵀ(M + λ²I)⁻¹.
                    let reference = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
                        4,
                        w.iter().map(|x| 1.0 / x),
                    )) * ws.jbar.transpose()
                        * (&mm + DMatrix::identity(2, 2) * ws.lambda.powi(2))
                            .try_inverse()
                            .expect("invertible");
                    assert!((&ws.pinv - &reference).amax() < 1e-9 * reference.amax().max(1.0));
                }
            }
            assert!(damped > 10 && damped < 390, "{damped} damped ticks");
        }
    }

    #[test]
    fn a_weight_set_per_tick_equals_the_same_weight_given_at_construction() {
        let m = robot("unicycle_castor_6r.ron");
        let q = m.home.clone();
        let nmob = m.n_arm() + m.delta_mob();
        let mut w = DMatrix::from_fn(nmob + 1, nmob + 1, |i, j| {
            0.05 / (1.0 + (i as f64 - j as f64).abs())
        });
        for i in 0..=nmob {
            w[(i, i)] += 1.0 + 0.2 * i as f64;
        }
        let block = w.view((0, 0), (nmob, nmob)).into_owned();
        let mut fixed =
            Workspace::new(&m, Operational::Position, Weighting::Matrix(block)).expect("weights");
        let mut per_tick =
            Workspace::new(&m, Operational::Position, Weighting::Identity).expect("weights");
        per_tick.set_weight_matrix(&w).expect("spd");
        fixed.evaluate(&m, &q);
        per_tick.evaluate(&m, &q);
        assert!((&fixed.pinv - &per_tick.pinv).amax() < 1e-12);
        let fixed_null = fixed.null_projector().clone();
        assert!((&fixed_null - per_tick.null_projector()).amax() < 1e-12);
        let bad = -DMatrix::<f64>::identity(nmob, nmob);
        assert_eq!(
            per_tick.set_weight_matrix(&bad),
            Err(WeightError::NotPositiveDefinite)
        );
    }

    #[test]
    fn min_eigenvalue_by_jacobi() {
        let a = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 1.0]);
        let reference = a.clone().symmetric_eigenvalues().min();
        let mut s = a.clone();
        assert!((min_eigenvalue_in_place(&mut s) - reference).abs() < 1e-12);
    }
}
