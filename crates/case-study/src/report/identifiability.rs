//! The identifiability maths: how well a trajectory excites the 540 adaptive parameters (the SVD
//! of the stacked regressor, with faer).

use crate::Error;
use serde::Serialize;

/// How well a trajectory excites the 540 adaptive parameters: the singular values of the stacked
/// regressor Φ (6 rows per sample, one column per entry of U₁ … U₁₅), computed with faer.
#[derive(Clone, Debug, Serialize)]
pub struct Identifiability {
    /// Rows of Φ (6 × samples used).
    pub rows: usize,
    /// Parameters (540).
    pub parameters: usize,
    /// Columns of Φ that are zero along the whole trajectory (never excited).
    pub zero_columns: usize,
    /// Singular values of Φ with unit-norm nonzero columns, largest first.
    pub singular_values: Vec<f64>,
    /// Numerical rank: singular values above 1e-10 of the largest.
    pub rank: usize,
    /// Singular values below 1e-6 of the largest (weakly excited directions).
    pub weak_directions: usize,
}

/// The identifiability study of the run's trajectory (every `stride`-th sample).
///
/// # Errors
/// If the SVD fails.
pub fn identifiability(
    records: &[closed_loop::Record],
    mass: &vehicle_dynamics::Matrix6,
    stride: usize,
) -> Result<Identifiability, Error> {
    use sg_adaptive::regressor::phi_of;
    use vehicle_dynamics::{Eta, Nu};
    let m_inv = mass.try_inverse().ok_or(Error::SingularMass)?;
    let samples: Vec<_> = records.iter().step_by(stride.max(1)).collect();
    let rows = 6 * samples.len();
    let n = sg_adaptive::N_ADAPTIVE * 36;
    let mut phi_mat = faer::Mat::<f64>::zeros(rows, n);
    for (s, r) in samples.iter().enumerate() {
        let phi = phi_of(&Eta::from(r.eta), &Nu::from(r.nu));
        for (k, p) in phi.iter().enumerate() {
            for i in 0..6 {
                for j in 0..6 {
                    let col = k * 36 + i * 6 + j;
                    if k < 13 {
                        // ∂Ĝ_i/∂U_k[i][j] = φ_k[j].
                        phi_mat[(6 * s + i, col)] = p[j];
                    } else {
                        // Ĝ = M⁻¹U φ: ∂Ĝ_r/∂U[i][j] = M⁻¹[r][i] φ[j].
                        for rr in 0..6 {
                            phi_mat[(6 * s + rr, col)] += m_inv[(rr, i)] * p[j];
                        }
                    }
                }
            }
        }
    }
    let mut zero_columns = 0;
    let mut kept = Vec::new();
    for c in 0..n {
        let norm = (0..rows)
            .map(|r| phi_mat[(r, c)] * phi_mat[(r, c)])
            .sum::<f64>()
            .sqrt();
        if norm == 0.0 {
            zero_columns += 1;
        } else {
            kept.push((c, norm));
        }
    }
    let scaled =
        faer::Mat::<f64>::from_fn(rows, kept.len(), |r, j| phi_mat[(r, kept[j].0)] / kept[j].1);
    let sv = scaled
        .as_ref()
        .singular_values()
        .map_err(|e| Error::Svd(format!("{e:?}")))?;
    let top = sv.first().copied().unwrap_or(0.0);
    Ok(Identifiability {
        rows,
        parameters: n,
        zero_columns,
        rank: sv.iter().filter(|s| **s > 1e-10 * top).count(),
        weak_directions: sv.iter().filter(|s| **s < 1e-6 * top).count(),
        singular_values: sv,
    })
}
