//! Orientations of the tool (docs/conventions.md §3): rotations written as roll, pitch, yaw, the
//! orientation error as the rotation vector of R* Rᵀ (the log map: no gimbal lock, the short
//! way round), the yaw of `position_yaw` with the row that converts the tool's angular velocity
//! into its rate, and the geodesic between two orientations.
//!
//! Angular velocities are the tool's, in the world frame (the rows 3–5 of the geometric
//! Jacobian). Plain functions of rotations: no state.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// R = R_z(yaw) R_y(pitch) R_x(roll): the pose's angles as the language writes them (rad).
pub fn from_rpy(roll: f64, pitch: f64, yaw: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(roll, pitch, yaw)
}

/// The rotation vector e of R* Rᵀ (world frame): R* = exp([e]×) R, |e| ≤ π. Rotating the tool
/// at ω = e / 1 s for one second takes it from R to R*; at a half turn either direction is the
/// short way and the one of the quaternion's sign is taken.
pub fn rotation_error(target: &UnitQuaternion<f64>, current: &UnitQuaternion<f64>) -> Vector3<f64> {
    log(&(target * current.inverse()))
}

/// The rotation vector of `q` (axis times angle, angle in [0, π]).
pub fn log(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    let q = q.quaternion();
    // q and −q are the same rotation: the one with w ≥ 0 has the angle ≤ π.
    let (w, v) = if q.w < 0.0 {
        (-q.w, -q.imag())
    } else {
        (q.w, q.imag())
    };
    let s = v.norm();
    if s < 1e-12 {
        // angle = 2 atan2(s, w) ≈ 2 s / w: e ≈ 2 v / w.
        return v * (2.0 / w.max(1e-300));
    }
    v * (2.0 * s.atan2(w) / s)
}

/// exp([e]×) as a unit quaternion.
pub fn exp(e: &Vector3<f64>) -> UnitQuaternion<f64> {
    let angle = e.norm();
    if angle < 1e-12 {
        return UnitQuaternion::new_normalize(Quaternion::new(
            1.0,
            e.x / 2.0,
            e.y / 2.0,
            e.z / 2.0,
        ));
    }
    let (s, c) = (angle / 2.0).sin_cos();
    let v = e * (s / angle);
    UnitQuaternion::new_unchecked(Quaternion::new(c, v.x, v.y, v.z))
}

/// The angle of the rotation between two orientations, rad (in [0, π]).
pub fn angle_between(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    rotation_error(a, b).norm()
}

/// The yaw of `position_yaw`: the heading of the tool's x axis, atan2(R₁₀, R₀₀) (the yaw of
/// R = R_z(yaw) R_y(pitch) R_x(roll)).
pub fn yaw(r: &UnitQuaternion<f64>) -> f64 {
    let m = r.to_rotation_matrix();
    let m = m.matrix();
    m[(1, 0)].atan2(m[(0, 0)])
}

/// c with ψ̇ = c · ω for the yaw ψ = atan2(R₁₀, R₀₀) and the tool's angular velocity ω (world):
/// with x = R e_x and h² = x₀² + x₁², c = (−x₂x₀/h², −x₂x₁/h², 1). When the tool's x axis is
/// horizontal c = e_z; undefined when it is vertical (h = 0), where it is capped.
pub fn yaw_rate_row(r: &Matrix3<f64>) -> Vector3<f64> {
    let x = r.column(0);
    let h2 = (x[0] * x[0] + x[1] * x[1]).max(1e-12);
    Vector3::new(-x[2] * x[0] / h2, -x[2] * x[1] / h2, 1.0)
}

/// The derivative of [`yaw_rate_row`] when the tool's x axis changes by `dx` (for a rotation
/// at ω, dx = ω × x).
pub fn yaw_rate_row_derivative(r: &Matrix3<f64>, dx: &Vector3<f64>) -> Vector3<f64> {
    let x = r.column(0);
    let h2 = (x[0] * x[0] + x[1] * x[1]).max(1e-12);
    let dh2 = 2.0 * (x[0] * dx[0] + x[1] * dx[1]);
    let f = |a: f64, da: f64| -((dx[2] * a + x[2] * da) / h2 - x[2] * a * dh2 / (h2 * h2));
    Vector3::new(f(x[0], dx[0]), f(x[1], dx[1]), 0.0)
}

/// An angle brought into (−π, π].
pub fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(std::f64::consts::TAU);
    if w > std::f64::consts::PI {
        w - std::f64::consts::TAU
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_rotation(seed: &mut u64) -> UnitQuaternion<f64> {
        let mut next = || {
            *seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (*seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        from_rpy(6.0 * next(), 3.0 * next(), 6.0 * next())
    }

    #[test]
    fn the_log_map_inverts_exp_up_to_a_half_turn() {
        let mut seed = 3;
        for _ in 0..200 {
            let a = random_rotation(&mut seed);
            let b = random_rotation(&mut seed);
            let e = rotation_error(&a, &b);
            assert!(e.norm() <= std::f64::consts::PI + 1e-12);
            // R* = exp([e]×) R.
            assert!(angle_between(&(exp(&e) * b), &a) < 1e-9, "{e}");
        }
        // Near and at a half turn: still exact, and never longer than π.
        for angle in [
            std::f64::consts::PI - 1e-6,
            std::f64::consts::PI,
            std::f64::consts::PI + 1e-6,
        ] {
            let axis = Vector3::new(0.3, -0.5, 0.8).normalize();
            let r = exp(&(axis * angle));
            let e = log(&r);
            assert!(e.norm() <= std::f64::consts::PI + 1e-12);
            assert!(angle_between(&exp(&e), &r) < 1e-9);
        }
        assert_eq!(log(&UnitQuaternion::identity()), Vector3::zeros());
    }

    #[test]
    fn the_error_shrinks_along_itself() {
        // Rotating R by ω = e for a short dt reduces |e| by dt (its derivative along the error
        // is −|e|): the error is the one the angular-velocity rows of the Jacobian act on.
        let mut seed = 11;
        for _ in 0..100 {
            let (a, b) = (random_rotation(&mut seed), random_rotation(&mut seed));
            let e = rotation_error(&a, &b);
            if e.norm() > 3.0 {
                continue;
            }
            let dt = 1e-6;
            let moved = exp(&(e * dt)) * b;
            let rate = (rotation_error(&a, &moved).norm() - e.norm()) / dt;
            assert!((rate + e.norm()).abs() < 1e-5, "{rate} vs {}", -e.norm());
        }
        // Near a half turn too: the error's axis is kept and its angle shrinks at |ω|.
        for angle in [3.0, 3.1, std::f64::consts::PI - 1e-3] {
            let b = random_rotation(&mut seed);
            let axis = Vector3::new(-0.2, 0.9, 0.4).normalize();
            let a = exp(&(axis * angle)) * b;
            let e = rotation_error(&a, &b);
            assert!((e - axis * angle).norm() < 1e-9, "{e} vs {}", axis * angle);
            let moved = exp(&(axis * 1e-6)) * b;
            let rate = (rotation_error(&a, &moved).norm() - angle) / 1e-6;
            assert!((rate + 1.0).abs() < 1e-4, "{rate}");
        }
    }

    #[test]
    fn the_yaw_row_is_the_yaw_rate_by_finite_differences() {
        let mut seed = 5;
        for _ in 0..200 {
            let r = random_rotation(&mut seed);
            let w = Vector3::new(0.3, -0.7, 0.4);
            let m = *r.to_rotation_matrix().matrix();
            if m[(0, 0)].hypot(m[(1, 0)]) < 0.1 {
                continue;
            }
            let h = 1e-6;
            let plus = exp(&(w * h)) * r;
            let minus = exp(&(-w * h)) * r;
            let fd = wrap(yaw(&plus) - yaw(&minus)) / (2.0 * h);
            let c = yaw_rate_row(&m);
            assert!((c.dot(&w) - fd).abs() < 1e-6, "{} vs {fd}", c.dot(&w));
            // The row's own derivative along the same rotation.
            let (mp, mm) = (
                *plus.to_rotation_matrix().matrix(),
                *minus.to_rotation_matrix().matrix(),
            );
            let fd_row = (yaw_rate_row(&mp) - yaw_rate_row(&mm)) / (2.0 * h);
            let dx = w.cross(&m.column(0).into_owned());
            assert!((yaw_rate_row_derivative(&m, &dx) - fd_row).norm() < 1e-5);
        }
        assert!((yaw(&from_rpy(0.2, -0.3, 2.5)) - 2.5).abs() < 1e-12);
        assert!((wrap(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap(-3.5) - (std::f64::consts::TAU - 3.5)).abs() < 1e-12);
    }
}
