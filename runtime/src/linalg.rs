//! Small dense factorisations in place, for the per-tick code that must not allocate.

use nalgebra::DMatrix;

/// Cholesky A = L Lᵀ in place (L in the lower triangle, the upper one left as it was);
/// false if A is not positive definite (or holds NaN or ∞). Over contiguous column slices.
pub fn cholesky_in_place(a: &mut DMatrix<f64>) -> bool {
    let n = a.nrows();
    let a = a.as_mut_slice();
    for j in 0..n {
        let mut d = a[j + j * n];
        for k in 0..j {
            d -= a[j + k * n] * a[j + k * n];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        a[j + j * n] = d;
        let inv = 1.0 / d;
        for i in j + 1..n {
            let mut s = a[i + j * n];
            for k in 0..j {
                s -= a[i + k * n] * a[j + k * n];
            }
            a[i + j * n] = s * inv;
        }
    }
    true
}

/// Solves L Lᵀ x = b in place (b → x), L from [`cholesky_in_place`].
pub fn cholesky_solve(l: &DMatrix<f64>, b: &mut [f64]) {
    let n = l.nrows();
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[(i, k)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[(k, i)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
}

/// The manipulability w = √det(J̄J̄ᵀ) of the rows of `jbar`: the product of the diagonal of
/// the Cholesky factor of the Gram matrix J̄J̄ᵀ, which is left in `gram` (m × m, lower
/// triangle) for a caller that needs it; 0 where J̄ loses rank. The one definition that the
/// guards' reading, the manipulability potential and `Wmm::manipulability` share.
pub fn manipulability(jbar: &DMatrix<f64>, gram: &mut DMatrix<f64>) -> f64 {
    let (m, nmob) = (jbar.nrows(), jbar.ncols());
    // The lower triangle (all the factorisation reads), by whole columns of J̄: column c adds
    // J̄_ic J̄_kc to entry (i, k), i ≥ k.
    let j = jbar.as_slice();
    let g = gram.as_mut_slice();
    g.fill(0.0);
    for col in j.chunks_exact(m).take(nmob) {
        for (k, &jk) in col.iter().enumerate() {
            for (o, &ji) in g[k * m + k..(k + 1) * m].iter_mut().zip(&col[k..]) {
                *o += ji * jk;
            }
        }
    }
    if !cholesky_in_place(gram) {
        return 0.0;
    }
    (0..m).map(|j| gram[(j, j)]).product()
}
