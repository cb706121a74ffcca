//! The kinematic transform J(η) of the paper's eq (2), η̇ = J(η)(ν + ν_c), with zyx Euler angles
//! (Fossen 2011 §2.2.1).
//!
//! ```text
//!        ⎡ R_zyx(φ, θ, ψ)      0       ⎤
//! J(η) = ⎢                             ⎥
//!        ⎣       0         T_zyx(φ, θ) ⎦
//! ```
//!
//! R_zyx = R_z(ψ) R_y(θ) R_x(φ) rotates body vectors into NED (Fossen 2011 eq 2.18) and is always
//! orthonormal. T_zyx maps the body rates [p, q, r] to Euler-angle rates (Fossen 2011 eq 2.29); it
//! contains 1/cos θ and is singular at θ = ±90°. Every function here that needs T or its inverse
//! checks the margin [`EULER_SINGULARITY_COS_MIN`] and returns [`KinematicsError::EulerSingularity`]
//! rather than infinities or NaN.

use crate::math::{Matrix3, Matrix6};
use crate::state::Eta;
// Without std, f64's sqrt, sin, cos … come from libm through this trait (unused with std, and
// in a no_std build where a feature-unified dependency enables nalgebra's std).
#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use nalgebra::ComplexField as _;
use thiserror::Error;

/// Smallest |cos θ| accepted by [`attitude_transform_zyx`] and [`j_matrix`]:
/// 1e-6, i.e. within about 5.7e-5 degrees of θ = ±90° the Euler kinematics are refused.
///
/// T_zyx grows like 1/cos θ; at this margin its largest entry is 1e6, still finite and well
/// conditioned enough for one integration step, but a trajectory that gets here has left the
/// region where Euler angles are a sensible description (use quaternions there).
pub const EULER_SINGULARITY_COS_MIN: f64 = 1e-6;

/// Why a kinematic transform could not be formed.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[non_exhaustive]
pub enum KinematicsError {
    /// θ is at (or within the margin of) ±90°, where T_zyx(φ, θ) has no finite value.
    #[error(
        "Euler-angle singularity: pitch θ = {theta} rad ({deg:.6}°) gives |cos θ| = {cos_theta:e} < {margin:e}; \
         T_zyx(φ, θ) is singular at θ = ±90°",
        deg = theta.to_degrees(),
        cos_theta = theta.cos().abs(),
        margin = EULER_SINGULARITY_COS_MIN
    )]
    EulerSingularity {
        /// The pitch angle that was refused (rad).
        theta: f64,
    },
    /// An angle was NaN or infinite.
    #[error("non-finite Euler angles (φ, θ, ψ) = ({phi}, {theta}, {psi})")]
    NonFiniteAngle {
        /// Roll (rad).
        phi: f64,
        /// Pitch (rad).
        theta: f64,
        /// Yaw (rad).
        psi: f64,
    },
}

fn check_angles(phi: f64, theta: f64, psi: f64) -> Result<(), KinematicsError> {
    if !(phi.is_finite() && theta.is_finite() && psi.is_finite()) {
        return Err(KinematicsError::NonFiniteAngle { phi, theta, psi });
    }
    if theta.cos().abs() < EULER_SINGULARITY_COS_MIN {
        return Err(KinematicsError::EulerSingularity { theta });
    }
    Ok(())
}

/// R_zyx(φ, θ, ψ) = R_z(ψ) R_y(θ) R_x(φ): the rotation from the body frame to NED
/// (Fossen 2011 eq 2.18). Orthonormal with determinant 1 for all angles.
pub fn rotation_zyx(phi: f64, theta: f64, psi: f64) -> Matrix3 {
    let (sphi, cphi) = phi.sin_cos();
    let (sth, cth) = theta.sin_cos();
    let (spsi, cpsi) = psi.sin_cos();
    rotation_from_trig(sphi, cphi, sth, cth, spsi, cpsi)
}

fn rotation_from_trig(sphi: f64, cphi: f64, sth: f64, cth: f64, spsi: f64, cpsi: f64) -> Matrix3 {
    Matrix3::new(
        cpsi * cth,
        -spsi * cphi + cpsi * sth * sphi,
        spsi * sphi + cpsi * cphi * sth,
        spsi * cth,
        cpsi * cphi + sphi * sth * spsi,
        -cpsi * sphi + sth * spsi * cphi,
        -sth,
        cth * sphi,
        cth * cphi,
    )
}

fn t_zyx(sphi: f64, cphi: f64, sth: f64, cth: f64) -> Matrix3 {
    let tth = sth / cth;
    Matrix3::new(
        1.0,
        sphi * tth,
        cphi * tth,
        0.0,
        cphi,
        -sphi,
        0.0,
        sphi / cth,
        cphi / cth,
    )
}

fn t_zyx_inverse(sphi: f64, cphi: f64, sth: f64, cth: f64) -> Matrix3 {
    Matrix3::new(
        1.0,
        0.0,
        -sth,
        0.0,
        cphi,
        cth * sphi,
        0.0,
        -sphi,
        cth * cphi,
    )
}

/// T_zyx(φ, θ): body rates [p, q, r] to Euler-angle rates [φ̇, θ̇, ψ̇] (Fossen 2011 eq 2.29),
///
/// ```text
///     ⎡ 1   sφ tθ    cφ tθ  ⎤
/// T = ⎢ 0   cφ       −sφ    ⎥ .
///     ⎣ 0   sφ/cθ    cφ/cθ  ⎦
/// ```
///
/// # Errors
/// [`KinematicsError::EulerSingularity`] when |cos θ| < [`EULER_SINGULARITY_COS_MIN`],
/// [`KinematicsError::NonFiniteAngle`] for NaN or infinite angles.
pub fn attitude_transform_zyx(phi: f64, theta: f64) -> Result<Matrix3, KinematicsError> {
    check_angles(phi, theta, 0.0)?;
    let (sphi, cphi) = phi.sin_cos();
    let (sth, cth) = theta.sin_cos();
    Ok(t_zyx(sphi, cphi, sth, cth))
}

/// T_zyx(φ, θ)⁻¹: Euler-angle rates to body rates (Fossen 2011 eq 2.30),
///
/// ```text
///       ⎡ 1    0     −sθ   ⎤
/// T⁻¹ = ⎢ 0    cφ    cθ sφ ⎥ .
///       ⎣ 0   −sφ    cθ cφ ⎦
/// ```
///
/// The formula is finite everywhere, but at θ = ±90° it is not invertible (its determinant is
/// cos θ), so the same singularity check as [`attitude_transform_zyx`] applies.
///
/// # Errors
/// As [`attitude_transform_zyx`].
pub fn attitude_transform_zyx_inverse(phi: f64, theta: f64) -> Result<Matrix3, KinematicsError> {
    check_angles(phi, theta, 0.0)?;
    let (sphi, cphi) = phi.sin_cos();
    let (sth, cth) = theta.sin_cos();
    Ok(t_zyx_inverse(sphi, cphi, sth, cth))
}

/// J(η) = blockdiag(R_zyx, T_zyx) of the paper's eq (2) (Fossen 2011 eq 2.40).
///
/// # Errors
/// As [`attitude_transform_zyx`].
pub fn j_matrix(eta: &Eta) -> Result<Matrix6, KinematicsError> {
    j_matrix_and_inverse(eta).map(|(j, _)| j)
}

/// J(η)⁻¹ = blockdiag(R_zyxᵀ, T_zyx⁻¹), used by the path errors of the paper's eq (14).
///
/// # Errors
/// As [`attitude_transform_zyx`].
pub fn j_inverse(eta: &Eta) -> Result<Matrix6, KinematicsError> {
    j_matrix_and_inverse(eta).map(|(_, ji)| ji)
}

/// R_zyx(φ, θ, ψ) and T_zyx(φ, θ) from one evaluation of the trigonometric functions: the blocks of
/// J(η), for a caller that multiplies by them block by block.
///
/// # Errors
/// As [`attitude_transform_zyx`].
pub fn rotation_and_attitude_transform(eta: &Eta) -> Result<(Matrix3, Matrix3), KinematicsError> {
    let (phi, theta, psi) = (eta.phi(), eta.theta(), eta.psi());
    check_angles(phi, theta, psi)?;
    let (sphi, cphi) = phi.sin_cos();
    let (sth, cth) = theta.sin_cos();
    let (spsi, cpsi) = psi.sin_cos();
    Ok((
        rotation_from_trig(sphi, cphi, sth, cth, spsi, cpsi),
        t_zyx(sphi, cphi, sth, cth),
    ))
}

/// J(η) and J(η)⁻¹ together, from one evaluation of the trigonometric functions.
///
/// # Errors
/// As [`attitude_transform_zyx`].
pub fn j_matrix_and_inverse(eta: &Eta) -> Result<(Matrix6, Matrix6), KinematicsError> {
    let (phi, theta, psi) = (eta.phi(), eta.theta(), eta.psi());
    check_angles(phi, theta, psi)?;
    let (sphi, cphi) = phi.sin_cos();
    let (sth, cth) = theta.sin_cos();
    let (spsi, cpsi) = psi.sin_cos();
    let r = rotation_from_trig(sphi, cphi, sth, cth, spsi, cpsi);
    let mut j = Matrix6::zeros();
    let mut ji = Matrix6::zeros();
    j.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    j.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&t_zyx(sphi, cphi, sth, cth));
    ji.fixed_view_mut::<3, 3>(0, 0).copy_from(&r.transpose());
    ji.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&t_zyx_inverse(sphi, cphi, sth, cth));
    Ok((j, ji))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn angle() -> impl Strategy<Value = f64> {
        -std::f64::consts::PI..std::f64::consts::PI
    }
    // Pitch kept 1e-3 rad away from ±90°.
    fn pitch() -> impl Strategy<Value = f64> {
        -(std::f64::consts::FRAC_PI_2 - 1e-3)..(std::f64::consts::FRAC_PI_2 - 1e-3)
    }

    proptest! {
        #[test]
        fn rotation_is_orthonormal_with_unit_determinant(phi in angle(), theta in angle(), psi in angle()) {
            let r = rotation_zyx(phi, theta, psi);
            let err = (r.transpose() * r - Matrix3::identity()).abs().max();
            prop_assert!(err < 1e-14, "RᵀR − I = {err:e}");
            prop_assert!((r.determinant() - 1.0).abs() < 1e-14);
        }

        #[test]
        fn j_inverse_times_j_is_identity(x in -10.0..10.0f64, phi in angle(), theta in pitch(), psi in angle()) {
            let eta = Eta::new(x, -x, 0.5 * x, phi, theta, psi);
            let j = j_matrix(&eta).expect("away from the singularity");
            let ji = j_inverse(&eta).expect("away from the singularity");
            // T has entries up to 1/cos θ ≈ 1e3 here: the tolerance scales with it.
            let scale = 1.0 / theta.cos().abs();
            let err = (ji * j - Matrix6::identity()).abs().max();
            prop_assert!(err < 1e-14 * scale * scale, "J⁻¹J − I = {err:e}");
            let err = (j * ji - Matrix6::identity()).abs().max();
            prop_assert!(err < 1e-14 * scale * scale, "JJ⁻¹ − I = {err:e}");
        }
    }

    #[test]
    fn rotation_matches_the_product_of_elementary_rotations() {
        let (phi, theta, psi) = (0.3_f64, -0.7_f64, 2.1_f64);
        let rx = Matrix3::new(
            1.0,
            0.0,
            0.0,
            0.0,
            phi.cos(),
            -phi.sin(),
            0.0,
            phi.sin(),
            phi.cos(),
        );
        let ry = Matrix3::new(
            theta.cos(),
            0.0,
            theta.sin(),
            0.0,
            1.0,
            0.0,
            -theta.sin(),
            0.0,
            theta.cos(),
        );
        let rz = Matrix3::new(
            psi.cos(),
            -psi.sin(),
            0.0,
            psi.sin(),
            psi.cos(),
            0.0,
            0.0,
            0.0,
            1.0,
        );
        assert_relative_eq!(rotation_zyx(phi, theta, psi), rz * ry * rx, epsilon = 1e-15);
    }

    #[test]
    fn yaw_of_ninety_degrees_turns_surge_into_east() {
        let r = rotation_zyx(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let v = r * nalgebra::Vector3::new(1.0, 0.0, 0.0);
        assert_relative_eq!(v, nalgebra::Vector3::new(0.0, 1.0, 0.0), epsilon = 1e-15);
    }

    #[test]
    fn euler_rates_match_a_finite_difference_of_the_rotation() {
        // Ṙ = R S(ω): check T maps ω to the angle rates that reproduce Ṙ.
        let (phi, theta, psi) = (0.4_f64, 0.2_f64, -1.0_f64);
        let omega = nalgebra::Vector3::new(0.3, -0.2, 0.5);
        let rates = attitude_transform_zyx(phi, theta).expect("regular") * omega;
        let dt = 1e-6;
        let r_plus = rotation_zyx(
            phi + dt * rates[0],
            theta + dt * rates[1],
            psi + dt * rates[2],
        );
        let r_minus = rotation_zyx(
            phi - dt * rates[0],
            theta - dt * rates[1],
            psi - dt * rates[2],
        );
        let rdot = (r_plus - r_minus) / (2.0 * dt);
        let expected = rotation_zyx(phi, theta, psi) * crate::math::skew(&omega);
        assert_relative_eq!(rdot, expected, epsilon = 1e-8);
    }

    #[test]
    fn singularity_is_reported_not_returned_as_inf() {
        for theta in [
            std::f64::consts::FRAC_PI_2,
            -std::f64::consts::FRAC_PI_2,
            3.0 * std::f64::consts::FRAC_PI_2,
        ] {
            let eta = Eta::new(0.0, 0.0, 0.0, 0.1, theta, 0.2);
            assert!(matches!(
                j_matrix(&eta),
                Err(KinematicsError::EulerSingularity { .. })
            ));
            assert!(matches!(
                j_inverse(&eta),
                Err(KinematicsError::EulerSingularity { .. })
            ));
            assert!(matches!(
                attitude_transform_zyx(0.1, theta),
                Err(KinematicsError::EulerSingularity { .. })
            ));
        }
        let msg = j_matrix(&Eta::new(
            0.0,
            0.0,
            0.0,
            0.0,
            std::f64::consts::FRAC_PI_2,
            0.0,
        ))
        .expect_err("singular")
        .to_string();
        assert!(msg.contains("90.000000°"), "{msg}");
        // Just outside the margin it is still finite.
        let theta = (EULER_SINGULARITY_COS_MIN * 2.0).acos();
        let j =
            j_matrix(&Eta::new(0.0, 0.0, 0.0, 0.0, theta, 0.0)).expect("just outside the margin");
        assert!(j.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn j_is_fossens_block_diagonal_and_its_inverse_is_the_numerical_inverse() {
        // Independent oracles: the blocks of Fossen 2011 eq 2.40 written out by hand at
        // (φ, θ, ψ) = (0.3, −0.7, 2.1), and nalgebra's LU inverse of J.
        let (phi, theta, psi) = (0.3_f64, -0.7_f64, 2.1_f64);
        let eta = Eta::new(1.0, 2.0, 3.0, phi, theta, psi);
        let (j, ji) = j_matrix_and_inverse(&eta).expect("regular");
        let (s, c, t) = (f64::sin, f64::cos, f64::tan);
        let t_by_hand = Matrix3::new(
            1.0,
            s(phi) * t(theta),
            c(phi) * t(theta),
            0.0,
            c(phi),
            -s(phi),
            0.0,
            s(phi) / c(theta),
            c(phi) / c(theta),
        );
        let r_first_column =
            nalgebra::Vector3::new(c(psi) * c(theta), s(psi) * c(theta), -s(theta));
        assert_relative_eq!(
            j.fixed_view::<3, 3>(3, 3).into_owned(),
            t_by_hand,
            epsilon = 1e-15
        );
        assert_relative_eq!(
            j.fixed_view::<3, 1>(0, 0).into_owned(),
            r_first_column,
            epsilon = 1e-15
        );
        assert_eq!(j.fixed_view::<3, 3>(0, 3).into_owned(), Matrix3::zeros());
        assert_eq!(j.fixed_view::<3, 3>(3, 0).into_owned(), Matrix3::zeros());
        let lu = j.lu().try_inverse().expect("invertible away from ±90°");
        assert_relative_eq!(ji, lu, epsilon = 1e-14);
        assert!(
            j_matrix_and_inverse(&Eta::new(
                0.0,
                0.0,
                0.0,
                0.0,
                std::f64::consts::FRAC_PI_2,
                0.0
            ))
            .is_err()
        );
    }

    #[test]
    fn non_finite_angles_are_refused() {
        let eta = Eta::new(0.0, 0.0, 0.0, f64::NAN, 0.0, 0.0);
        assert!(matches!(
            j_matrix(&eta),
            Err(KinematicsError::NonFiniteAngle { .. })
        ));
    }
}
