//! The kinematic control core: the pseudo-inverse of J̄ and the command u = J̄⋆ ż with position
//! feedback. Reads no clock, opens no file.

use nalgebra::{DMatrix, DVector};

/// Gains of the operational controller: configuration, not state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// Position feedback, 1/s: ż = ξ̇* + kp (ξ* − ξ).
    pub kp: f64,
    /// Below this smallest singular value of J̄ the inverse is damped.
    pub sigma_min: f64,
    /// Damping at a singularity (λ at σ = 0).
    pub lambda_max: f64,
}

impl Default for Gains {
    fn default() -> Self {
        Gains {
            kp: 4.0,
            sigma_min: 0.02,
            lambda_max: 0.05,
        }
    }
}

/// Solves u = J̄ᵀ (J̄ J̄ᵀ + λ² I)⁻¹ ż, the minimum-norm (identity-weighted) solution, with λ = 0
/// away from singularities and damped least squares near them. Returns u and λ (0 when not
/// damped). Uses a Cholesky factorisation, never an explicit inverse.
pub fn pinv_solve(jbar: &DMatrix<f64>, zdot: &DVector<f64>, gains: &Gains) -> (DVector<f64>, f64) {
    let jjt = jbar * jbar.transpose();
    let sigma_min = jjt.clone().symmetric_eigenvalues().min().max(0.0).sqrt();
    let lambda = if sigma_min >= gains.sigma_min {
        0.0
    } else {
        let r = sigma_min / gains.sigma_min;
        gains.lambda_max * (1.0 - r * r).sqrt()
    };
    let m = jjt + DMatrix::identity(jbar.nrows(), jbar.nrows()) * (lambda * lambda);
    let y = match m.clone().cholesky() {
        Some(ch) => ch.solve(zdot),
        // Only reachable with λ = 0 and a rank-deficient J̄ that the eigenvalue test missed by
        // rounding: take the damped solution.
        None => (m + DMatrix::identity(jbar.nrows(), jbar.nrows()) * gains.lambda_max.powi(2))
            .cholesky()
            .map_or_else(|| DVector::zeros(jbar.nrows()), |ch| ch.solve(zdot)),
    };
    (jbar.transpose() * y, lambda)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pinv_is_an_exact_minimum_norm_inverse_away_from_singularities() {
        let j = DMatrix::from_row_slice(2, 4, &[1.0, 0.5, -0.2, 0.3, 0.1, 1.2, 0.4, -0.7]);
        let zdot = DVector::from_vec(vec![0.3, -0.4]);
        let (u, lambda) = pinv_solve(&j, &zdot, &Gains::default());
        assert_eq!(lambda, 0.0);
        assert!((&j * &u - &zdot).amax() < 1e-12);
        // The minimum-norm solution, against nalgebra's SVD-based pseudo-inverse.
        let reference = j.clone().pseudo_inverse(1e-12).expect("pseudo-inverse") * &zdot;
        assert!((&u - reference).amax() < 1e-12);
    }

    #[test]
    fn damped_near_singularities() {
        let j = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 1e-4]);
        let zdot = DVector::from_vec(vec![0.0, 1.0]);
        let (u, lambda) = pinv_solve(&j, &zdot, &Gains::default());
        assert!(lambda > 0.0);
        // Undamped, u[1] would be 1e4.
        assert!(u[1].abs() < 1.0, "{u}");
    }
}
