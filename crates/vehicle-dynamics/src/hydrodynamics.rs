//! Hydrodynamic damping D(|ν|) = D_l + Σᵢ D_qi |νᵢ| of the paper's eq (4) (Fossen 2011 §6.4).

use crate::math::Matrix6;
use crate::state::Nu;

/// D(|ν|) = D_l + Σ_{i=1}^{6} D_qi |ν_i| (paper eq 4), in Fossen's left-hand-side convention: the
/// damping force on the vehicle is −D(|ν|) ν, and D(|ν|) is positive semi-definite for a
/// dissipative vehicle.
pub fn damping_matrix(linear: &Matrix6, quadratic: &[Matrix6; 6], nu: &Nu) -> Matrix6 {
    let mut d = *linear;
    for (i, dq) in quadratic.iter().enumerate() {
        d += dq * nu[i].abs();
    }
    d
}

/// The quadratic-damping arrays of the usual diagonal model, D_q(|ν|) = diag(d₁|ν₁|, …, d₆|ν₆|):
/// D_qi has the single entry dᵢ at (i, i).
pub fn diagonal_quadratic_damping(d: &[f64; 6]) -> [Matrix6; 6] {
    core::array::from_fn(|i| {
        let mut m = Matrix6::zeros();
        m[(i, i)] = d[i];
        m
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diagonal_model_gives_per_axis_drag() {
        let dl = Matrix6::from_diagonal(&crate::math::Vector6::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0));
        let dq = diagonal_quadratic_damping(&[10.0, 20.0, 30.0, 40.0, 50.0, 60.0]);
        let nu = Nu::new(-0.5, 0.2, 0.0, 0.1, -1.0, 0.3);
        let f = damping_matrix(&dl, &dq, &nu) * nu.as_vector();
        let expected = [
            1.0 * -0.5 + 10.0 * 0.5 * -0.5,
            2.0 * 0.2 + 20.0 * 0.2 * 0.2,
            0.0,
            4.0 * 0.1 + 40.0 * 0.1 * 0.1,
            -5.0 - 50.0,
            6.0 * 0.3 + 60.0 * 0.3 * 0.3,
        ];
        for i in 0..6 {
            assert!(
                (f[i] - expected[i]).abs() < 1e-14,
                "{i}: {} vs {}",
                f[i],
                expected[i]
            );
        }
    }
}
