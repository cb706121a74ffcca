//! A fixed-step classical Runge–Kutta integrator on stack vectors (no heap allocation), used by
//! [`crate::Plant::step`] and by the exact sampled-data model of `ab-sampled`.

use nalgebra::SVector;

/// One classical RK4 step (Butcher 2003 §23) of ẋ = f(t, x) from (t, x) over h. The right-hand
/// side may fail (e.g. at an Euler singularity); the first error is returned.
///
/// # Errors
/// Whatever `f` returns.
pub fn rk4_step<const N: usize, E>(
    mut f: impl FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, E>,
    t: f64,
    x: &SVector<f64, N>,
    h: f64,
) -> Result<SVector<f64, N>, E> {
    let k1 = f(t, x)?;
    let k2 = f(t + 0.5 * h, &(x + 0.5 * h * k1))?;
    let k3 = f(t + 0.5 * h, &(x + 0.5 * h * k2))?;
    let k4 = f(t + h, &(x + h * k3))?;
    Ok(x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4))
}

/// `substeps` RK4 steps covering [t, t + h].
///
/// # Errors
/// Whatever `f` returns.
pub fn rk4_substeps<const N: usize, E>(
    mut f: impl FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, E>,
    t: f64,
    x: &SVector<f64, N>,
    h: f64,
    substeps: usize,
) -> Result<SVector<f64, N>, E> {
    let n = substeps.max(1);
    let dt = h / n as f64;
    let mut y = *x;
    for k in 0..n {
        y = rk4_step(&mut f, t + k as f64 * dt, &y, dt)?;
    }
    Ok(y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rk4_is_fourth_order_on_exponential_growth() {
        // ẋ = x, x(0) = 1: global error at t = 1 shrinks 16× per halving of the step.
        let f = |_t: f64, x: &SVector<f64, 1>| Ok::<_, ()>(*x);
        let err = |n: usize| {
            let x = rk4_substeps(f, 0.0, &SVector::<f64, 1>::new(1.0), 1.0, n).expect("infallible");
            (x[0] - 1f64.exp()).abs()
        };
        let ratio = err(10) / err(20);
        assert!(
            (ratio.log2() - 4.0).abs() < 0.1,
            "observed order {}",
            ratio.log2()
        );
    }
}
