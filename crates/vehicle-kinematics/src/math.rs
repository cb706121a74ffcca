//! Fixed-size linear-algebra aliases (nalgebra stack types: no heap allocation) and the
//! cross-product operator S(·).

use nalgebra::{SMatrix, SVector};

/// A 3×3 matrix of `f64` on the stack.
pub type Matrix3 = SMatrix<f64, 3, 3>;
/// A 6×6 matrix of `f64` on the stack.
pub type Matrix6 = SMatrix<f64, 6, 6>;
/// A 3-vector of `f64`.
pub type Vector3 = SVector<f64, 3>;
/// A 6-vector of `f64`.
pub type Vector6 = SVector<f64, 6>;

/// The skew-symmetric cross-product matrix S(a), with S(a) b = a × b (Fossen 2011 eq 2.10).
pub fn skew(a: &Vector3) -> Matrix3 {
    Matrix3::new(0.0, -a[2], a[1], a[2], 0.0, -a[0], -a[1], a[0], 0.0)
}

/// The 3×3 block (`row`, `col`) ∈ {0, 1}² of a 6×6 matrix.
pub fn block(m: &Matrix6, row: usize, col: usize) -> Matrix3 {
    m.fixed_view::<3, 3>(3 * row, 3 * col).into_owned()
}

/// The symmetric part ½(A + Aᵀ).
pub fn symmetric_part(m: &Matrix6) -> Matrix6 {
    0.5 * (m + m.transpose())
}

/// The smallest eigenvalue of a symmetric matrix (the symmetric part of `m` is used).
pub fn min_symmetric_eigenvalue(m: &Matrix6) -> f64 {
    symmetric_part(m)
        .symmetric_eigenvalues()
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn skew_is_the_cross_product() {
        let a = Vector3::new(1.0, -2.0, 0.5);
        let b = Vector3::new(0.3, 0.7, -1.1);
        assert!((skew(&a) * b - a.cross(&b)).norm() < 1e-15);
        assert!((skew(&a) + skew(&a).transpose()).norm() == 0.0);
    }
}
