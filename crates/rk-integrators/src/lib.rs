//! # rk-integrators
//!
//! Explicit Runge–Kutta integrators for ẋ = f(t, x) on nalgebra stack vectors: nothing is
//! allocated, the right-hand side may fail (its first error is returned), and there is nothing
//! marine in them. In this workspace they are the engine of `ab-sampled`'s exact sampled-data
//! model (a vehicle's plant over one sampling period); any other ODE works the same way.
//!
//! | method | order | function | fixed-step form |
//! |---|---|---|---|
//! | classical RK4 (Butcher 2003 §23) | 4 | [`rk4_substeps`] | [`rk4_step`] |
//! | Dormand–Prince 5(4) (Hairer, Nørsett & Wanner I §II.5) | 5 | [`dormand_prince`] | [`dormand_prince_fixed`] |
//! | DOP853 (Hairer, Nørsett & Wanner I §II.10) | 8 | [`dop853`] | [`dop853_fixed`] |
//!
//! The orders are measured, not assumed: `tests/orders.rs` fits the log–log slope of the global
//! error on textbook problems with known solutions (harmonic oscillator, a forced oscillator,
//! exponential decay) and asserts slopes 4, 5 and 8 (measured: 3.99–4.03, 4.96–5.17, 7.99–8.20).
//!
//! ```
//! use nalgebra::SVector;
//! use rk_integrators::{AdaptiveSettings, dop853};
//!
//! // ẋ = [x₂, −x₁]: the harmonic oscillator, x(t) = (cos t, −sin t).
//! let f = |_t: f64, x: &SVector<f64, 2>| Ok::<_, ()>(SVector::<f64, 2>::new(x[1], -x[0]));
//! let x0 = SVector::<f64, 2>::new(1.0, 0.0);
//! let (x, stats) = dop853(f, 0.0, &x0, 10.0, &AdaptiveSettings::default())
//!     .expect("smooth");
//! assert!((x[0] - 10f64.cos()).abs() < 1e-10 && stats.rejected < stats.accepted);
//! ```
#![deny(missing_docs)]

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

/// What one call of an adaptive integrator hands to the next call that continues from its end
/// point (the next sampling period of a plant): the step size its controller proposed last, and
/// f at the end point. Start with [`WarmStart::default`] (nothing known: the call begins with
/// `first_step` and evaluates f); [`dop853_warm`] and [`dormand_prince_warm`] read and update it.
///
/// The derivative is used only when the next call starts at the very (t, x) it was evaluated at;
/// a caller whose f changed in between (a new held input) must correct or clear it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WarmStart<const N: usize> {
    /// The step size to try first (s).
    pub step: Option<f64>,
    /// (t, x, f(t, x)) at the end of the previous call.
    pub end: Option<(f64, SVector<f64, N>, SVector<f64, N>)>,
    /// Bit i: f is only C¹ where xᵢ changes sign (a |xᵢ|xᵢ damping term). A trial step across such
    /// a crossing that fails the error test is cut at the crossing — located on the quadratic through xᵢ, ẋᵢ at the start and xᵢ at
    /// the trial's end — so that each step sees a smooth f, instead of the error controller
    /// rejecting its way down to the kink. Default 0 (none).
    pub kinks: u64,
}

/// The earliest θ ∈ (0, 1) at which a component of `kinks` changes sign between x and x_new, on
/// the quadratic p(θ) = x + θ dt ẋ + θ²(x_new − x − dt ẋ) (exact for a quadratic solution).
fn first_crossing<const N: usize>(
    kinks: u64,
    x: &SVector<f64, N>,
    dx: &SVector<f64, N>,
    x_new: &SVector<f64, N>,
    dt: f64,
) -> Option<f64> {
    let mut first: Option<f64> = None;
    for i in 0..N.min(64) {
        if kinks & (1 << i) == 0
            || (x[i] * x_new[i]).partial_cmp(&0.0) != Some(core::cmp::Ordering::Less)
        {
            continue;
        }
        let (a, b) = (x[i], dt * dx[i]);
        let c = x_new[i] - a - b;
        // The root of a + bθ + cθ² in (0, 1) (one exists: p(0) p(1) < 0).
        let theta = if c.abs() < 1e-12 * (a.abs() + b.abs()) {
            -a / b
        } else {
            let disc = (b * b - 4.0 * a * c).max(0.0);
            let q = -0.5 * (b + b.signum() * disc.sqrt());
            let (r1, r2) = (q / c, a / q);
            if (0.0..=1.0).contains(&r1) && (!(0.0..=1.0).contains(&r2) || r1 < r2) {
                r1
            } else {
                r2
            }
        };
        if theta.is_finite() && theta > 0.0 && theta < 1.0 {
            first = Some(first.map_or(theta, |f: f64| f.min(theta)));
        }
    }
    first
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

/// One attempted step of an embedded pair: the candidate state, its error norm (≤ 1 accepts) and,
/// for a first-same-as-last pair, f at the candidate.
struct Trial<const N: usize> {
    x_new: SVector<f64, N>,
    err: f64,
    k_end: Option<SVector<f64, N>>,
}

/// The step-size loop shared by the embedded pairs: step limits, landing exactly on t + h,
/// rejection of non-finite error estimates, acceptance at err ≤ 1 and the pair's own step-size
/// rule `next_dt(dt, err, accepted)`. `trial` takes f, (t, x), f(t, x) and dt; it makes
/// `stages` evaluations of f.
#[allow(
    clippy::too_many_arguments,
    reason = "a private driver with one caller per pair"
)]
// Long by design: one step-size loop whose state (t, x, dt, f at the start, the kink cut, the
// warm start) every branch changes; split, each part would take all of it by reference.
fn embedded_pair<const N: usize, E, F>(
    mut f: F,
    t0: f64,
    x0: &SVector<f64, N>,
    h: f64,
    settings: &AdaptiveSettings,
    stages: usize,
    mut trial: impl FnMut(&mut F, f64, &SVector<f64, N>, &SVector<f64, N>, f64) -> Result<Trial<N>, E>,
    next_dt: impl Fn(f64, f64, bool) -> f64,
    mut warm: Option<&mut WarmStart<N>>,
) -> Result<(SVector<f64, N>, AdaptiveStats), AdaptiveError<E>>
where
    F: FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, E>,
{
    let t_end = t0 + h;
    let mut t = t0;
    let mut x = *x0;
    let remembered = warm
        .as_deref()
        .and_then(|w| w.step)
        .filter(|s| s.is_finite() && *s > 0.0);
    let mut dt = remembered.unwrap_or(settings.first_step).min(h);
    let mut stats = AdaptiveStats::default();
    let known = warm
        .as_deref()
        .and_then(|w| w.end)
        .filter(|(te, xe, _)| (te - t0).abs() <= 1e-12 * t0.abs().max(1.0) && xe == x0)
        .map(|(_, _, k)| k);
    let kinks = warm.as_deref().map_or(0, |w| w.kinks);
    // Whether the current step (from this t, x) was already cut at a crossing.
    let mut cut = false;
    let mut k_start = match known {
        Some(k) => k,
        None => {
            stats.evaluations += 1;
            f(t, &x).map_err(AdaptiveError::Rhs)?
        }
    };

    let mut attempts = 0;
    while t < t_end {
        attempts += 1;
        if attempts > settings.max_steps || dt <= 1e-14 * t_end.abs().max(1.0) {
            return Err(AdaptiveError::StepLimit { t });
        }
        let last = t + dt >= t_end - 1e-12 * dt;
        // The step the controller wanted, before the last one is shortened to land on t + h.
        let planned = dt;
        if last {
            dt = t_end - t;
        }
        let step = trial(&mut f, t, &x, &k_start, dt).map_err(AdaptiveError::Rhs)?;
        stats.evaluations += stages;
        if !step.err.is_finite() {
            stats.rejected += 1;
            dt *= 0.2;
            continue;
        }
        if kinks != 0
            && !cut
            && step.err > 1.0
            && let Some(theta) = first_crossing(kinks, &x, &k_start, &step.x_new, dt)
            && theta > 1e-3
            && theta < 1.0 - 1e-3
        {
            // Land on the kink: the step up to it, then a fresh one after it.
            cut = true;
            stats.rejected += 1;
            dt *= theta;
            continue;
        }
        if step.err <= 1.0 {
            stats.accepted += 1;
            cut = false;
            t = if last { t_end } else { t + dt };
            x = step.x_new;
            let proposed = next_dt(dt, step.err, true);
            if last {
                // f at the end point is needed only by a caller that continues from it.
                if let Some(w) = warm.as_deref_mut() {
                    let k = match step.k_end {
                        Some(k) => k,
                        None => {
                            stats.evaluations += 1;
                            f(t, &x).map_err(AdaptiveError::Rhs)?
                        }
                    };
                    w.end = Some((t, x, k));
                    // A shortened last step says little about the step the solution allows.
                    w.step = Some(if dt < planned { planned } else { proposed });
                }
                break;
            }
            k_start = match step.k_end {
                Some(k) => k,
                None => {
                    stats.evaluations += 1;
                    f(t, &x).map_err(AdaptiveError::Rhs)?
                }
            };
            dt = proposed;
        } else {
            stats.rejected += 1;
            dt = next_dt(dt, step.err, false);
        }
    }
    Ok((x, stats))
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
pub fn dormand_prince<const N: usize, E, F>(
    f: F,
    t0: f64,
    x0: &SVector<f64, N>,
    h: f64,
    settings: &AdaptiveSettings,
) -> Result<(SVector<f64, N>, AdaptiveStats), AdaptiveError<E>>
where
    F: FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, E>,
{
    dormand_prince_impl(f, t0, x0, h, settings, None)
}

/// [`dormand_prince`] continuing from a previous call ([`WarmStart`]): its first trial step is the one
/// the previous call's controller proposed, f at the start is reused when the call starts where
/// the previous one ended, and f at the end is stored for the next call (otherwise, it is not
/// evaluated at all).
///
/// # Errors
/// As [`dormand_prince`].
pub fn dormand_prince_warm<const N: usize, E, F>(
    f: F,
    t0: f64,
    x0: &SVector<f64, N>,
    h: f64,
    settings: &AdaptiveSettings,
    warm: &mut WarmStart<N>,
) -> Result<(SVector<f64, N>, AdaptiveStats), AdaptiveError<E>>
where
    F: FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, E>,
{
    dormand_prince_impl(f, t0, x0, h, settings, Some(warm))
}

/// The Butcher tableau of DOPRI5 (Dormand & Prince 1980; Hairer, Nørsett & Wanner, *Solving
/// ODEs I*, Table II.5.2).
mod dopri5 {
    pub(super) const C2: f64 = 1.0 / 5.0;
    pub(super) const C3: f64 = 3.0 / 10.0;
    pub(super) const C4: f64 = 4.0 / 5.0;
    pub(super) const C5: f64 = 8.0 / 9.0;
    pub(super) const A21: f64 = 1.0 / 5.0;
    pub(super) const A31: f64 = 3.0 / 40.0;
    pub(super) const A32: f64 = 9.0 / 40.0;
    pub(super) const A41: f64 = 44.0 / 45.0;
    pub(super) const A42: f64 = -56.0 / 15.0;
    pub(super) const A43: f64 = 32.0 / 9.0;
    pub(super) const A51: f64 = 19372.0 / 6561.0;
    pub(super) const A52: f64 = -25360.0 / 2187.0;
    pub(super) const A53: f64 = 64448.0 / 6561.0;
    pub(super) const A54: f64 = -212.0 / 729.0;
    pub(super) const A61: f64 = 9017.0 / 3168.0;
    pub(super) const A62: f64 = -355.0 / 33.0;
    pub(super) const A63: f64 = 46732.0 / 5247.0;
    pub(super) const A64: f64 = 49.0 / 176.0;
    pub(super) const A65: f64 = -5103.0 / 18656.0;
    pub(super) const B1: f64 = 35.0 / 384.0;
    pub(super) const B3: f64 = 500.0 / 1113.0;
    pub(super) const B4: f64 = 125.0 / 192.0;
    pub(super) const B5: f64 = -2187.0 / 6784.0;
    pub(super) const B6: f64 = 11.0 / 84.0;
    // b − b̂ (fifth minus fourth order weights).
    pub(super) const E1: f64 = 71.0 / 57600.0;
    pub(super) const E3: f64 = -71.0 / 16695.0;
    pub(super) const E4: f64 = 71.0 / 1920.0;
    pub(super) const E5: f64 = -17253.0 / 339200.0;
    pub(super) const E6: f64 = 22.0 / 525.0;
    pub(super) const E7: f64 = -1.0 / 40.0;
}

fn dormand_prince_impl<const N: usize, E, F>(
    f: F,
    t0: f64,
    x0: &SVector<f64, N>,
    h: f64,
    settings: &AdaptiveSettings,
    warm: Option<&mut WarmStart<N>>,
) -> Result<(SVector<f64, N>, AdaptiveStats), AdaptiveError<E>>
where
    F: FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, E>,
{
    use dopri5::*;

    let trial = |f: &mut F, t: f64, x: &SVector<f64, N>, k1: &SVector<f64, N>, dt: f64| {
        let k1 = *k1;
        let k2 = f(t + C2 * dt, &(x + dt * (A21 * k1)))?;
        let k3 = f(t + C3 * dt, &(x + dt * (A31 * k1 + A32 * k2)))?;
        let k4 = f(t + C4 * dt, &(x + dt * (A41 * k1 + A42 * k2 + A43 * k3)))?;
        let k5 = f(
            t + C5 * dt,
            &(x + dt * (A51 * k1 + A52 * k2 + A53 * k3 + A54 * k4)),
        )?;
        let k6 = f(
            t + dt,
            &(x + dt * (A61 * k1 + A62 * k2 + A63 * k3 + A64 * k4 + A65 * k5)),
        )?;
        let x_new = x + dt * (B1 * k1 + B3 * k3 + B4 * k4 + B5 * k5 + B6 * k6);
        let k7 = f(t + dt, &x_new)?;
        let err_vec = dt * (E1 * k1 + E3 * k3 + E4 * k4 + E5 * k5 + E6 * k6 + E7 * k7);
        let mut err = 0.0f64;
        for i in 0..N {
            let sc = settings.atol + settings.rtol * x[i].abs().max(x_new[i].abs());
            err = err.max(err_vec[i].abs() / sc);
        }
        // First same as last: k7 is f at the new point.
        Ok(Trial {
            x_new,
            err,
            k_end: Some(k7),
        })
    };
    let next_dt = |dt: f64, err: f64, accepted: bool| {
        let factor = if err == 0.0 {
            5.0
        } else {
            (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
        };
        if accepted {
            dt * factor
        } else {
            dt * factor.min(1.0)
        }
    };
    embedded_pair(f, t0, x0, h, settings, 6, trial, next_dt, warm)
}

/// The DOP853 tableau (Dormand & Prince; Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.10),
/// as published in Hairer's `dop853.f`. Note c₁₂ = 1 (some ports print 0 there, which is wrong
/// for a non-autonomous right-hand side; the test below would catch it).
#[allow(
    clippy::excessive_precision,
    clippy::unreadable_literal,
    reason = "the published tableau, digit for digit"
)]
mod dop853_tableau {
    // Dormand & Prince's DOP853 coefficients (Hairer, Nørsett & Wanner, Solving ODEs I, §II.10).
    #[rustfmt::skip]
    pub(super) const A: [[f64; 12]; 12] = [
        [0.0; 12],
        [5.26001519587677318785587544488E-2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [1.97250569845378994544595329183E-2, 5.91751709536136983633785987549E-2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [2.95875854768068491816892993775E-2, 0.0, 8.87627564304205475450678981324E-2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [2.41365134159266685502369798665E-1, 0.0, -8.84549479328286085344864962717E-1, 9.24834003261792003115737966543E-1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.7037037037037037037037037037E-2, 0.0, 0.0, 1.70828608729473871279604482173E-1, 1.25467687566822425016691814123E-1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.7109375E-2, 0.0, 0.0, 1.70252211019544039314978060272E-1, 6.02165389804559606850219397283E-2, -1.7578125E-2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.70920001185047927108779319836E-2, 0.0, 0.0, 1.70383925712239993810214054705E-1, 1.07262030446373284651809199168E-1, -1.53194377486244017527936158236E-2, 8.27378916381402288758473766002E-3, 0.0, 0.0, 0.0, 0.0, 0.0],
        [6.24110958716075717114429577812E-1, 0.0, 0.0, -3.36089262944694129406857109825E0, -8.68219346841726006818189891453E-1, 2.75920996994467083049415600797E1, 2.01540675504778934086186788979E1, -4.34898841810699588477366255144E1, 0.0, 0.0, 0.0, 0.0],
        [4.77662536438264365890433908527E-1, 0.0, 0.0, -2.48811461997166764192642586468E0, -5.90290826836842996371446475743E-1, 2.12300514481811942347288949897E1, 1.52792336328824235832596922938E1, -3.32882109689848629194453265587E1, -2.03312017085086261358222928593E-2, 0.0, 0.0, 0.0],
        [-9.3714243008598732571704021658E-1, 0.0, 0.0, 5.18637242884406370830023853209E0, 1.09143734899672957818500254654E0, -8.14978701074692612513997267357E0, -1.85200656599969598641566180701E1, 2.27394870993505042818970056734E1, 2.49360555267965238987089396762E0, -3.0467644718982195003823669022E0, 0.0, 0.0],
        [2.27331014751653820792359768449E0, 0.0, 0.0, -1.05344954667372501984066689879E1, -2.00087205822486249909675718444E0, -1.79589318631187989172765950534E1, 2.79488845294199600508499808837E1, -2.85899827713502369474065508674E0, -8.87285693353062954433549289258E0, 1.23605671757943030647266201528E1, 6.43392746015763530355970484046E-1, 0.0],
    ];
    pub(super) const C: [f64; 12] = [
        0.0,
        0.526001519587677318785587544488E-01,
        0.789002279381515978178381316732E-01,
        0.118350341907227396726757197510E+00,
        0.281649658092772603273242802490E+00,
        0.333333333333333333333333333333E+00,
        0.25E+00,
        0.307692307692307692307692307692E+00,
        0.651282051282051282051282051282E+00,
        0.6E+00,
        0.857142857142857142857142857142E+00,
        1.0,
    ];
    pub(super) const B: [f64; 12] = [
        5.42937341165687622380535766363E-2,
        0.0,
        0.0,
        0.0,
        0.0,
        4.45031289275240888144113950566E0,
        1.89151789931450038304281599044E0,
        -5.8012039600105847814672114227E0,
        3.1116436695781989440891606237E-1,
        -1.52160949662516078556178806805E-1,
        2.01365400804030348374776537501E-1,
        4.47106157277725905176885569043E-2,
    ];
    pub(super) const BHH: [f64; 3] = [
        0.244094488188976377952755905512E+00,
        0.733846688281611857341361741547E+00,
        0.220588235294117647058823529412E-01,
    ];
    pub(super) const E: [f64; 12] = [
        0.1312004499419488073250102996E-01,
        0.0,
        0.0,
        0.0,
        0.0,
        -0.1225156446376204440720569753E+01,
        -0.4957589496572501915214079952E+00,
        0.1664377182454986536961530415E+01,
        -0.3503288487499736816886487290E+00,
        0.3341791187130174790297318841E+00,
        0.8192320648511571246570742613E-01,
        -0.2235530786388629525884427845E-01,
    ];
}

/// Integrates ẋ = f(t, x) from t to t + h with the DOP853 embedded pair (8th order, error
/// estimated with its 5th- and 3rd-order embedded formulas as in Hairer's code, RMS norm of
/// err_i / (atol + rtol·max(|x_i|, |x_new,i|))), landing exactly on t + h. Twelve stages per step;
/// nothing is allocated. For smooth right-hand sides at tight tolerances it takes far fewer steps
/// than [`dormand_prince`].
///
/// # Errors
/// [`AdaptiveError::Rhs`] with the first error of `f`, or [`AdaptiveError::StepLimit`].
pub fn dop853<const N: usize, E, F>(
    f: F,
    t0: f64,
    x0: &SVector<f64, N>,
    h: f64,
    settings: &AdaptiveSettings,
) -> Result<(SVector<f64, N>, AdaptiveStats), AdaptiveError<E>>
where
    F: FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, E>,
{
    dop853_impl(f, t0, x0, h, settings, None)
}

/// [`dop853`] continuing from a previous call ([`WarmStart`]): its first trial step is the one
/// the previous call's controller proposed, f at the start is reused when the call starts where
/// the previous one ended, and f at the end is stored for the next call (otherwise, it is not
/// evaluated at all).
///
/// # Errors
/// As [`dop853`].
pub fn dop853_warm<const N: usize, E, F>(
    f: F,
    t0: f64,
    x0: &SVector<f64, N>,
    h: f64,
    settings: &AdaptiveSettings,
    warm: &mut WarmStart<N>,
) -> Result<(SVector<f64, N>, AdaptiveStats), AdaptiveError<E>>
where
    F: FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, E>,
{
    dop853_impl(f, t0, x0, h, settings, Some(warm))
}

fn dop853_impl<const N: usize, E, F>(
    f: F,
    t0: f64,
    x0: &SVector<f64, N>,
    h: f64,
    settings: &AdaptiveSettings,
    warm: Option<&mut WarmStart<N>>,
) -> Result<(SVector<f64, N>, AdaptiveStats), AdaptiveError<E>>
where
    F: FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, E>,
{
    use dop853_tableau::{A, B, BHH, C, E};
    let trial = |f: &mut F, t: f64, x: &SVector<f64, N>, k0: &SVector<f64, N>, dt: f64| {
        let mut k = [SVector::<f64, N>::zeros(); 12];
        k[0] = *k0;
        for s in 1..12 {
            let mut y = *x;
            for j in 0..s {
                if A[s][j] != 0.0 {
                    y += (dt * A[s][j]) * k[j];
                }
            }
            k[s] = f(t + C[s] * dt, &y)?;
        }
        let mut incr = SVector::<f64, N>::zeros();
        let mut err5 = SVector::<f64, N>::zeros();
        for s in 0..12 {
            if B[s] != 0.0 {
                incr += B[s] * k[s];
            }
            if E[s] != 0.0 {
                err5 += E[s] * k[s];
            }
        }
        let x_new = x + dt * incr;
        let err3 = incr - BHH[0] * k[0] - BHH[1] * k[8] - BHH[2] * k[11];
        let (mut e5, mut e3) = (0.0f64, 0.0f64);
        for i in 0..N {
            let sc = settings.atol + settings.rtol * x[i].abs().max(x_new[i].abs());
            e5 += (err5[i] / sc).powi(2);
            e3 += (err3[i] / sc).powi(2);
        }
        let mut deno = e5 + 0.01 * e3;
        if deno <= 0.0 {
            deno = 1.0;
        }
        let err = dt.abs() * e5 * (1.0 / (deno * N as f64)).sqrt();
        Ok(Trial {
            x_new,
            err,
            k_end: None,
        })
    };
    // Hairer's controller: h_new = h / clamp(err^(1/8) / 0.9, 1/6, 3).
    let next_dt = |dt: f64, err: f64, accepted: bool| {
        let fac = (err.powf(0.125) / 0.9).clamp(1.0 / 6.0, 1.0 / 0.333);
        if accepted {
            dt / fac
        } else {
            dt / fac.max(1.0)
        }
    };
    embedded_pair(f, t0, x0, h, settings, 11, trial, next_dt, warm)
}

/// `n` equal steps of the Dormand–Prince 5(4) pair over [t, t + h], with the error control off:
/// the fifth-order method as a fixed-step integrator (for order studies and for problems whose
/// step is known).
///
/// # Errors
/// Whatever `f` returns.
pub fn dormand_prince_fixed<const N: usize, E, F>(
    f: F,
    t0: f64,
    x0: &SVector<f64, N>,
    h: f64,
    n: usize,
) -> Result<SVector<f64, N>, E>
where
    F: FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, E>,
{
    fixed_steps(f, t0, x0, h, n, |f, t, x, dt, s| {
        dormand_prince(f, t, x, dt, s)
    })
}

/// `n` equal steps of DOP853 over [t, t + h], with the error control off (see
/// [`dormand_prince_fixed`]).
///
/// # Errors
/// Whatever `f` returns.
pub fn dop853_fixed<const N: usize, E, F>(
    f: F,
    t0: f64,
    x0: &SVector<f64, N>,
    h: f64,
    n: usize,
) -> Result<SVector<f64, N>, E>
where
    F: FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, E>,
{
    fixed_steps(f, t0, x0, h, n, |f, t, x, dt, s| dop853(f, t, x, dt, s))
}

/// One accepted step per sub-interval: an infinite tolerance accepts the first trial step, which
/// is the whole sub-interval.
fn fixed_steps<const N: usize, E, F>(
    mut f: F,
    t0: f64,
    x0: &SVector<f64, N>,
    h: f64,
    n: usize,
    pair: impl Fn(
        &mut F,
        f64,
        &SVector<f64, N>,
        f64,
        &AdaptiveSettings,
    ) -> Result<(SVector<f64, N>, AdaptiveStats), AdaptiveError<E>>,
) -> Result<SVector<f64, N>, E>
where
    F: FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, E>,
{
    let n = n.max(1);
    let dt = h / n as f64;
    let settings = AdaptiveSettings {
        atol: f64::INFINITY,
        rtol: 0.0,
        first_step: dt,
        max_steps: 4,
    };
    let mut x = *x0;
    for k in 0..n {
        x = match pair(&mut f, t0 + k as f64 * dt, &x, dt, &settings) {
            Ok((x, _)) => x,
            Err(AdaptiveError::Rhs(e)) => return Err(e),
            // Unreachable with an infinite tolerance unless f returns non-finite values, where
            // the pair halves the step; report the state reached as the fixed-step result would.
            Err(AdaptiveError::StepLimit { .. }) => return Ok(SVector::repeat(f64::NAN)),
        };
    }
    Ok(x)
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
    fn dop853_meets_its_tolerance_is_eighth_order_and_handles_time_dependence() {
        // Non-autonomous: ẋ = [cos t, −x₁ + sin t], exact x₁ = sin t, x₂ = ∫(sin t − sin t)… use
        // ẋ₁ = cos t, ẋ₂ = x₁ → x₁ = sin t, x₂ = 1 − cos t.
        let f = |t: f64, x: &SVector<f64, 2>| Ok::<_, ()>(SVector::<f64, 2>::new(t.cos(), x[0]));
        let x0 = SVector::<f64, 2>::zeros();
        let exact = SVector::<f64, 2>::new(2f64.sin(), 1.0 - 2f64.cos());
        for tol in [1e-6, 1e-9, 1e-12] {
            let s = AdaptiveSettings {
                atol: tol,
                rtol: tol,
                ..AdaptiveSettings::default()
            };
            let (x, stats) = dop853(f, 0.0, &x0, 2.0, &s).expect("smooth");
            assert!(
                (x - exact).amax() < 10.0 * tol,
                "tol {tol}: error {:e} ({stats:?})",
                (x - exact).amax()
            );
        }
        // Eighth order: with the error control switched off (huge tolerance) and a fixed first
        // step, one step's error on the oscillator shrinks 2⁹ = 512× when the step is halved.
        let g = |_t: f64, x: &SVector<f64, 2>| Ok::<_, ()>(SVector::<f64, 2>::new(x[1], -x[0]));
        let one_step = |h: f64| {
            let s = AdaptiveSettings {
                atol: 1e30,
                rtol: 0.0,
                first_step: h,
                max_steps: 10,
            };
            let (x, _) = dop853(g, 0.0, &SVector::<f64, 2>::new(1.0, 0.0), h, &s).expect("smooth");
            (x - SVector::<f64, 2>::new(h.cos(), -h.sin())).amax()
        };
        let ratio = one_step(0.8) / one_step(0.4);
        assert!(
            (ratio.log2() - 9.0).abs() < 0.7,
            "local order {}",
            ratio.log2()
        );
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

#[cfg(test)]
mod kink_tests {
    use super::first_crossing;
    use nalgebra::SVector;

    #[test]
    fn the_crossing_of_a_quadratic_is_found_exactly() {
        // x(s) = 0.3 − 2s + 1.5s² over dt = 1: roots 0.1775… and 1.155…; x(1) = −0.2.
        let x = SVector::<f64, 2>::new(7.0, 0.3);
        let dx = SVector::<f64, 2>::new(0.0, -2.0);
        let x_new = SVector::<f64, 2>::new(7.0, -0.2);
        let theta = first_crossing(0b10, &x, &dx, &x_new, 1.0).expect("a crossing");
        let root = (2.0 - (4.0f64 - 1.8).sqrt()) / 3.0;
        assert!((theta - root).abs() < 1e-15, "{theta} vs {root}");
        // Not monitored, or no sign change: nothing.
        assert_eq!(first_crossing(0b01, &x, &dx, &x_new, 1.0), None);
        assert_eq!(first_crossing(0b10, &x, &dx, &x, 1.0), None);
        // Linear (no curvature): −x/ẋ.
        let lin = SVector::<f64, 2>::new(7.0, 0.3 - 2.0 * 0.5);
        let t = first_crossing(0b10, &x, &dx, &lin, 0.5).expect("a crossing");
        assert!((t - 0.3).abs() < 1e-15, "{t}");
    }
}

/// The README's examples, compiled and run as doctests (so the published README cannot rot).
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
