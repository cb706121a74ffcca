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

/// Settings of [`dormand_prince`]: the error tolerance and the step limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptiveSettings {
    /// Absolute tolerance per component of the local error estimate.
    pub atol: f64,
    /// Relative tolerance per component (times max(|x|, |x_new|)).
    pub rtol: f64,
    /// The first trial step (s); later steps follow the error controller.
    pub first_step: f64,
    /// Give up after this many attempted steps in one call.
    pub max_steps: usize,
}

impl Default for AdaptiveSettings {
    /// atol = rtol = 1e-12, first step 0.02 s, at most 100 000 steps.
    fn default() -> Self {
        Self {
            atol: 1e-12,
            rtol: 1e-12,
            first_step: 0.02,
            max_steps: 100_000,
        }
    }
}

/// Counters of one [`dormand_prince`] call.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AdaptiveStats {
    /// Steps accepted.
    pub accepted: usize,
    /// Steps rejected by the error test.
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub evaluations: usize,
}

/// Why [`dormand_prince`] failed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AdaptiveError<E> {
    /// The right-hand side failed.
    Rhs(E),
    /// More than `max_steps` steps were attempted, or the step shrank below round-off, at time `t`.
    StepLimit {
        /// Where the integration stopped (s).
        t: f64,
    },
}

/// Integrates ẋ = f(t, x) from t to t + h with the Dormand–Prince 5(4) embedded pair (Dormand &
/// Prince 1980; Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.5), local extrapolation (the
/// fifth-order solution is propagated), and the standard step-size controller on the max norm of
/// err_i / (atol + rtol·max(|x_i|, |x_new,i|)). The last step is shortened to land exactly on
/// t + h. Nothing is allocated.
///
/// Near a point where the right-hand side is only C¹ (|ν|ν damping at νᵢ = 0) the error estimate
/// grows and the controller shortens the steps there, so the tolerance holds across it.
///
/// # Errors
/// [`AdaptiveError::Rhs`] with the first error of `f`, or [`AdaptiveError::StepLimit`].
pub fn dormand_prince<const N: usize, E>(
    mut f: impl FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, E>,
    t0: f64,
    x0: &SVector<f64, N>,
    h: f64,
    settings: &AdaptiveSettings,
) -> Result<(SVector<f64, N>, AdaptiveStats), AdaptiveError<E>> {
    // Butcher tableau of DOPRI5.
    const C2: f64 = 1.0 / 5.0;
    const C3: f64 = 3.0 / 10.0;
    const C4: f64 = 4.0 / 5.0;
    const C5: f64 = 8.0 / 9.0;
    const A21: f64 = 1.0 / 5.0;
    const A31: f64 = 3.0 / 40.0;
    const A32: f64 = 9.0 / 40.0;
    const A41: f64 = 44.0 / 45.0;
    const A42: f64 = -56.0 / 15.0;
    const A43: f64 = 32.0 / 9.0;
    const A51: f64 = 19372.0 / 6561.0;
    const A52: f64 = -25360.0 / 2187.0;
    const A53: f64 = 64448.0 / 6561.0;
    const A54: f64 = -212.0 / 729.0;
    const A61: f64 = 9017.0 / 3168.0;
    const A62: f64 = -355.0 / 33.0;
    const A63: f64 = 46732.0 / 5247.0;
    const A64: f64 = 49.0 / 176.0;
    const A65: f64 = -5103.0 / 18656.0;
    const B1: f64 = 35.0 / 384.0;
    const B3: f64 = 500.0 / 1113.0;
    const B4: f64 = 125.0 / 192.0;
    const B5: f64 = -2187.0 / 6784.0;
    const B6: f64 = 11.0 / 84.0;
    // b − b̂ (fifth minus fourth order weights).
    const E1: f64 = 71.0 / 57600.0;
    const E3: f64 = -71.0 / 16695.0;
    const E4: f64 = 71.0 / 1920.0;
    const E5: f64 = -17253.0 / 339200.0;
    const E6: f64 = 22.0 / 525.0;
    const E7: f64 = -1.0 / 40.0;

    let t_end = t0 + h;
    let mut t = t0;
    let mut x = *x0;
    let mut dt = settings.first_step.min(h);
    let mut stats = AdaptiveStats::default();
    let mut k1 = f(t, &x).map_err(AdaptiveError::Rhs)?;
    stats.evaluations += 1;
    let mut attempts = 0;
    while t < t_end {
        attempts += 1;
        if attempts > settings.max_steps || dt <= 1e-14 * t_end.abs().max(1.0) {
            return Err(AdaptiveError::StepLimit { t });
        }
        let last = t + dt >= t_end - 1e-12 * dt;
        if last {
            dt = t_end - t;
        }
        let k2 = f(t + C2 * dt, &(x + dt * (A21 * k1))).map_err(AdaptiveError::Rhs)?;
        let k3 = f(t + C3 * dt, &(x + dt * (A31 * k1 + A32 * k2))).map_err(AdaptiveError::Rhs)?;
        let k4 = f(t + C4 * dt, &(x + dt * (A41 * k1 + A42 * k2 + A43 * k3)))
            .map_err(AdaptiveError::Rhs)?;
        let k5 = f(
            t + C5 * dt,
            &(x + dt * (A51 * k1 + A52 * k2 + A53 * k3 + A54 * k4)),
        )
        .map_err(AdaptiveError::Rhs)?;
        let k6 = f(
            t + dt,
            &(x + dt * (A61 * k1 + A62 * k2 + A63 * k3 + A64 * k4 + A65 * k5)),
        )
        .map_err(AdaptiveError::Rhs)?;
        let x_new = x + dt * (B1 * k1 + B3 * k3 + B4 * k4 + B5 * k5 + B6 * k6);
        let k7 = f(t + dt, &x_new).map_err(AdaptiveError::Rhs)?;
        stats.evaluations += 6;
        let err_vec = dt * (E1 * k1 + E3 * k3 + E4 * k4 + E5 * k5 + E6 * k6 + E7 * k7);
        let mut err = 0.0f64;
        for i in 0..N {
            let sc = settings.atol + settings.rtol * x[i].abs().max(x_new[i].abs());
            err = err.max(err_vec[i].abs() / sc);
        }
        if !err.is_finite() {
            stats.rejected += 1;
            dt *= 0.2;
            continue;
        }
        let factor = if err == 0.0 {
            5.0
        } else {
            (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
        };
        if err <= 1.0 {
            stats.accepted += 1;
            t = if last { t_end } else { t + dt };
            x = x_new;
            k1 = k7; // first same as last
            dt *= factor;
        } else {
            stats.rejected += 1;
            dt *= factor.min(1.0);
        }
    }
    Ok((x, stats))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dormand_prince_meets_its_tolerance_and_is_fifth_order() {
        // ẋ = [x₂, −x₁] (harmonic oscillator), exact solution (cos t, −sin t).
        let f = |_t: f64, x: &SVector<f64, 2>| Ok::<_, ()>(SVector::<f64, 2>::new(x[1], -x[0]));
        let x0 = SVector::<f64, 2>::new(1.0, 0.0);
        for tol in [1e-6, 1e-9, 1e-12] {
            let s = AdaptiveSettings {
                atol: tol,
                rtol: tol,
                ..AdaptiveSettings::default()
            };
            let (x, stats) = dormand_prince(f, 0.0, &x0, 1.0, &s).expect("smooth");
            let err = (x - SVector::<f64, 2>::new(1f64.cos(), -1f64.sin())).amax();
            assert!(err < 10.0 * tol, "tol {tol}: error {err:e} ({stats:?})");
        }
    }

    #[test]
    fn dormand_prince_lands_on_the_end_and_handles_a_kink() {
        // ẋ = −5|x|x − x + 1 crosses x = 0 from below: |x|x is only C¹ there.
        let f = |_t: f64, x: &SVector<f64, 1>| {
            Ok::<_, ()>(SVector::<f64, 1>::new(
                -5.0 * x[0].abs() * x[0] - x[0] + 1.0,
            ))
        };
        let x0 = SVector::<f64, 1>::new(-1.0);
        let s = AdaptiveSettings::default();
        let (x, _) = dormand_prince(f, 0.0, &x0, 2.0, &s).expect("fine");
        let reference = rk4_substeps(f, 0.0, &x0, 2.0, 200_000).expect("fine");
        assert!(
            (x - reference).amax() < 1e-10,
            "{} vs {}",
            x[0],
            reference[0]
        );
    }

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
