//! Local model errors ε_ν, ε_η of the paper's eqs (11)–(12) along a trajectory, and the
//! convergence study of their order.
//!
//! ε_{ν,n+1} = ν_{t_{n+1}} − ν_{n+1} and ε_{η,n+1} = η_{t_{n+1}} − η_{n+1}: the exact sample minus
//! the one-step prediction made from exact past samples.
//!
//! # Local versus global order
//! The paper writes ε ∈ O(h^s). That is the *global* order of the s-step Adams-Bashforth method
//! (the error after integrating over a fixed time, N = T/h steps). The *local* error of one step
//! from exact past values — which is what (11)–(12) define — is one order higher, O(h^{s+1}):
//! the interpolation error of the s-point polynomial is O(h^s) and it is integrated over one
//! period of length h. Summed over T/h steps it gives the global O(h^s). [`convergence_study`]
//! measures the local slope, so on a smooth problem it finds ≈ s + 1.
//!
//! Two things lower the observable order on a real vehicle:
//! * |νᵢ|νᵢ damping is only C¹ (its second derivative jumps where νᵢ = 0), which caps the local
//!   order near 3 for steps whose interpolation spans a zero crossing;
//! * a zero-order-held input makes ν̇ jump at every sample instant; the paper's model (6) then
//!   credits past inputs that no longer act and its ν error is O(h²) for every s ≥ 2
//!   (see [`crate::model::InputModel`]).

use crate::SampledError;
use crate::exact::ExactSampler;
use crate::model::{AbModel, InputModel};
use crate::sample_plant;
use std::fmt;
use vehicle_dynamics::params::{Matrix6Spec, QuadraticDampingSpec};
use vehicle_dynamics::{Plant, State, Tau, TimeFunction, Vector6, VehicleModel, VehicleParams};

/// How the study input τ(t) reaches the plant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputKind {
    /// τ varies continuously within each period (the plant sees τ(t)); the model samples τ(t_n).
    Smooth,
    /// Zero-order hold: τ_n = τ(t_n) over [t_n, t_{n+1}), as a digital controller applies it.
    Held,
}

impl fmt::Display for InputKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Smooth => "smooth input",
            Self::Held => "zero-order-held input",
        })
    }
}

/// The local errors at one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalError {
    /// t_{n+1} (s).
    pub t: f64,
    /// The order of the prediction (lower during start-up).
    pub order: usize,
    /// ε_ν of (11).
    pub eps_nu: Vector6,
    /// ε_η of (12).
    pub eps_eta: Vector6,
}

/// One trajectory of the study: initial state, input and length.
#[derive(Clone, Copy, Debug)]
pub struct Trajectory<F> {
    /// The state at t = 0.
    pub x0: State,
    /// τ(t).
    pub input: F,
    /// How the input reaches the plant.
    pub kind: InputKind,
    /// The length of the trajectory (s).
    pub duration: f64,
    /// Samples before this time (s) are left out of the maxima of [`convergence_study`]. An
    /// initial state out of equilibrium with the input starts a fast transient; the first
    /// full-order prediction falls at t = s·h, so without a window the maximum sits at a
    /// time that moves with h and the fitted slope is biased.
    pub settle: f64,
}

/// ε_ν, ε_η of (11)–(12) at every sample of `trajectory` for the AB model of order `s`, period `h`.
///
/// # Errors
/// Invalid `s` or `h`, or a failure of the exact sampler.
pub fn local_errors<V, Tc, Vc, F>(
    plant: &Plant<V, Tc, Vc>,
    sampler: &ExactSampler,
    trajectory: &Trajectory<F>,
    s: usize,
    h: f64,
    input_model: InputModel,
) -> Result<Vec<LocalError>, SampledError>
where
    V: VehicleModel,
    Tc: TimeFunction,
    Vc: TimeFunction,
    F: Fn(f64) -> Tau,
{
    let mut model = AbModel::<6>::new(s, h, input_model)?;
    let steps = (trajectory.duration / h).round() as usize;
    let m_inv = *plant.vehicle.inverse_mass_matrix();
    let mut x = trajectory.x0;
    let mut out = Vec::with_capacity(steps);
    for n in 0..steps {
        let t = n as f64 * h;
        let tau = (trajectory.input)(t);
        let sample =
            sample_plant(plant, t, &x).map_err(|source| SampledError::Kinematics { t, source })?;
        let minv_tau = m_inv * tau.as_vector();
        let staged = model.stage(&sample);
        let order = staged.effective_order();
        let prediction = staged.predict(&minv_tau);
        let next = match trajectory.kind {
            InputKind::Held => sampler.advance(plant, t, &x, &tau, h)?,
            InputKind::Smooth => sampler.advance_with_input(plant, t, &x, &trajectory.input, h)?,
        };
        model.commit(&sample, &minv_tau);
        out.push(LocalError {
            t: t + h,
            order,
            eps_nu: next.nu.as_vector() - prediction.nu.as_vector(),
            eps_eta: next.eta.as_vector() - prediction.eta.as_vector(),
        });
        x = next;
    }
    Ok(out)
}

/// One row of a convergence table: the largest local errors (max norm over the components and
/// over the samples predicted at full order) for one (s, h).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConvergenceRow {
    /// The order s.
    pub order: usize,
    /// The period h (s).
    pub h: f64,
    /// max ‖ε_ν‖_∞.
    pub max_eps_nu: f64,
    /// max ‖ε_η‖_∞.
    pub max_eps_eta: f64,
}

/// The fitted log–log slopes of one order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slope {
    /// The order s.
    pub order: usize,
    /// Slope of log max‖ε_ν‖ against log h.
    pub nu: f64,
    /// Slope of log max‖ε_η‖ against log h.
    pub eta: f64,
}

/// The result of [`convergence_study`].
#[derive(Clone, Debug, PartialEq)]
pub struct ConvergenceTable {
    /// What was studied (for the printed title).
    pub title: String,
    /// One row per (s, h).
    pub rows: Vec<ConvergenceRow>,
    /// One slope per s.
    pub slopes: Vec<Slope>,
}

/// The least-squares slope of log y against log x.
pub fn fitted_slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len()) as f64;
    let lx: Vec<f64> = x.iter().map(|v| v.ln()).collect();
    let ly: Vec<f64> = y.iter().map(|v| v.ln()).collect();
    let mx = lx.iter().sum::<f64>() / n;
    let my = ly.iter().sum::<f64>() / n;
    let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = lx.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// For each s in `orders` and h in `hs`, the largest local errors along `trajectory`, and the
/// fitted slope per s.
///
/// # Errors
/// As [`local_errors`].
pub fn convergence_study<V, Tc, Vc, F>(
    title: &str,
    plant: &Plant<V, Tc, Vc>,
    sampler: &ExactSampler,
    trajectory: &Trajectory<F>,
    orders: &[usize],
    hs: &[f64],
    input_model: InputModel,
) -> Result<ConvergenceTable, SampledError>
where
    V: VehicleModel,
    Tc: TimeFunction,
    Vc: TimeFunction,
    F: Fn(f64) -> Tau,
{
    let mut rows = Vec::new();
    let mut slopes = Vec::new();
    for &s in orders {
        let mut nu_errs = Vec::new();
        let mut eta_errs = Vec::new();
        for &h in hs {
            let errs = local_errors(plant, sampler, trajectory, s, h, input_model)?;
            let full = errs
                .iter()
                .filter(|e| e.order == s && e.t >= trajectory.settle);
            let (mut en, mut ee) = (0.0f64, 0.0f64);
            for e in full {
                en = en.max(e.eps_nu.amax());
                ee = ee.max(e.eps_eta.amax());
            }
            rows.push(ConvergenceRow {
                order: s,
                h,
                max_eps_nu: en,
                max_eps_eta: ee,
            });
            nu_errs.push(en);
            eta_errs.push(ee);
        }
        slopes.push(Slope {
            order: s,
            nu: fitted_slope(hs, &nu_errs),
            eta: fitted_slope(hs, &eta_errs),
        });
    }
    Ok(ConvergenceTable {
        title: title.to_owned(),
        rows,
        slopes,
    })
}

impl fmt::Display for ConvergenceTable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{}", self.title)?;
        writeln!(f, "| s | h (s) | max ‖ε_ν‖∞ | max ‖ε_η‖∞ |")?;
        writeln!(f, "|---|---|---|---|")?;
        for r in &self.rows {
            writeln!(
                f,
                "| {} | {} | {:.3e} | {:.3e} |",
                r.order, r.h, r.max_eps_nu, r.max_eps_eta
            )?;
        }
        writeln!(f, "\n| s | slope ε_ν | slope ε_η | s + 1 |")?;
        writeln!(f, "|---|---|---|---|")?;
        for s in &self.slopes {
            writeln!(
                f,
                "| {} | {:.2} | {:.2} | {} |",
                s.order,
                s.nu,
                s.eta,
                s.order + 1
            )?;
        }
        Ok(())
    }
}

/// A smooth variant of a vehicle for order studies: its quadratic damping D_qi |νᵢ| is replaced by
/// the linear damping it gives at |νᵢ| = `linearised_at` (added to D_l), so that every term of
/// (1)–(2) is C^∞ and the Adams-Bashforth local errors show their full order s + 1, while the
/// vehicle stays about as damped as the real one (the BlueROV2 has no linear sway, roll or yaw
/// damping at all: without this its sway and yaw would be undamped).
pub fn smooth_variant(params: &VehicleParams, linearised_at: f64) -> VehicleParams {
    let mut p = params.clone();
    p.name = format!("{} with |ν|ν damping linearised at {linearised_at}", p.name);
    let mut dl = p.linear_damping.to_matrix();
    for dq in &p.quadratic_damping.to_matrices() {
        // D_qi |νᵢ| ν evaluated at |νᵢ| = v: D_qi v. (For the diagonal model only column i is used
        // by DOF i, but a full D_qi is linearised the same way.)
        dl += dq * linearised_at;
    }
    p.linear_damping = Matrix6Spec::from_matrix(&dl);
    p.quadratic_damping = QuadraticDampingSpec::Diagonal([0.0; 6]);
    p
}

/// The study input used by the examples and tests: a smooth multi-sine in all six DOF sized for
/// a BlueROV2-class vehicle (forces up to ~20 N, moments up to ~1.5 N m), scaled by `scale`.
pub fn multisine_input(scale: f64) -> impl Fn(f64) -> Tau + Copy {
    move |t: f64| {
        Tau::from_vector(
            scale
                * Vector6::new(
                    20.0 * (0.5 * t).sin() + 5.0,
                    10.0 * (0.3 * t + 0.5).cos(),
                    15.0 * (0.4 * t + 1.0).sin(),
                    1.0 * (0.7 * t).sin(),
                    0.8 * (0.6 * t + 0.2).cos(),
                    1.5 * (0.5 * t + 0.3).sin(),
                ),
        )
    }
}
