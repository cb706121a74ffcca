//! The digital speed-gradient adaptive controller: one [`Controller::step`] per sampling period.
//!
//! What it is given — structurally, by its constructor and its step — is the inertia matrix M, the
//! configuration (gains), the reference and the measured η, ν. It never sees C, D or g: the crate
//! depends on `vehicle-kinematics` and `ab-model` only, neither of which can evaluate a plant, and
//! the only model knowledge beyond M is the set of *computable* regressors of
//! `vehicle_kinematics::regressors`.
//!
//! # Settings and state
//! Following argmin's split of a solver's settings from its state, a [`Controller`] is its
//! [`Settings`] (the validated configuration, M, M⁻¹ and what follows from them — fixed for the
//! controller's life) and its [`ControllerState`] (U₁ … U₁₅, the Adams-Bashforth model with its
//! histories, the pending speed-gradient update — what a period moves forward).
//!
//! # One period
//! [`Controller::step`] reads as the paper's sequence (see `docs/derivation.md` for every
//! equation); each step is a small function named after its equations:
//! 1. [`Settings::path_errors`] — η̃, ṽ and Q, (13)–(15);
//! 2. [`Settings::speed_gradient_update`] — the delayed update (28) of U₁ … U₁₅ from the ṽ
//!    measured now, which is the ṽ_{n+1} of the previous period, normalised so that one update
//!    contracts the prediction error by at most the factor (1 − κ_max);
//! 3. the sample at t_n staged in the [`AbModel`]: the η prediction (7) and the input terms of
//!    the ν model (10) come from `ab-model`, the one implementation of those equations;
//!    [`Settings::predicted_reference`] — η̃_{n+1} and ν_{r,n+1} from (7) and (14);
//! 4. [`Settings::estimate_g`] — Σ aᵢ Ĝ of (19) with this period's update;
//!    [`Settings::tau1`] — τ₁ of (18);
//! 5. [`Settings::quadratic`] — ā, b̄, c̄ of (24)–(26); [`choose_tau2`] — τ₂ of (27)/(42);
//! 6. [`Settings::saturate`] — the optional actuator limits;
//! 7. the commit: the update applied, the sample and the applied input stored.
//!
//! When the actuators do not produce the τ that was asked for (thruster limits, allocation, lag),
//! [`Controller::report_applied`] tells the controller what they did produce, before the next
//! step; the adaptation then credits the vehicle only with what the vehicle did.
//!
//! Nothing is written to the state before every fallible step has succeeded, so a failed step
//! leaves the controller as it was. The diagnostics that only a reader needs (‖U‖, the predicted
//! ΔQ's quadratic forms) are computed by [`Controller::step`] and skipped by
//! [`Controller::step_lean`]; both give bit-identical τ.

use crate::N_ADAPTIVE;
use crate::config::{
    ConfigError, ControllerConfig, CoriolisModel, MAX_DELAY_PERIODS, RegressorPoint, Robust,
};
use crate::margins::{self, LinearLaw, Margins};
use crate::quadratic::{Branch, Quadratic, Tau2, Tau2Rule, choose_tau2};
use crate::regressor::{Psi, pack};
use ab_model::{AbModel, InputModel, InputTerm, Sample, Staged};
use alloc::format;
use alloc::string::ToString;
// Without std, f64's sqrt, sin, cos … come from libm through this trait (unused with std, and
// in a no_std build where a feature-unified dependency enables nalgebra's std).
#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use nalgebra::ComplexField as _;
use nalgebra::SVector;
use serde::{Deserialize, Serialize};
use thiserror::Error;
use vehicle_kinematics::{
    Eta, KinematicsError, Matrix6, Nu, Tau, Vector6, inertia::coriolis_from_mass_matrix, j_inverse,
    j_matrix_and_inverse,
};
/// A sample of the reference path: η_r and η̇_r at one instant (NED).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReferencePoint {
    /// η_r.
    pub eta: Eta,
    /// η̇_r.
    pub eta_dot: Vector6,
}

/// A measurement of the vehicle's state at t_n (defined in `state-estimation`, whose filters
/// produce it).
pub use state_estimation::Measurement;

/// What one step computed, for logging and analysis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Diagnostics {
    /// η̃_{t_n} (13).
    pub eta_tilde: Vector6,
    /// ṽ_{t_n} (14).
    pub v_tilde: Vector6,
    /// Q_{t_n} (15).
    pub q: f64,
    /// The realised ΔQ_{t_{n−1}} = Q_{t_n} − Q_{t_{n−1}} (None at the first step).
    pub delta_q: Option<f64>,
    /// The predicted ΔQ_{t_n} of (20) for the chosen τ₂ with e = 0 and ε = 0:
    /// ā|x|² + b̄ᵀx + c̄ + the quadratic forms of (36).
    pub delta_q_predicted: f64,
    /// The quadratic (24)–(26).
    pub quadratic: Quadratic,
    /// D = b̄ᵀb̄ − 4āc̄.
    pub discriminant: f64,
    /// |D| is below the configured fraction of b̄ᵀb̄ + 4ā|c̄|: the branch is decided by rounding.
    pub discriminant_is_noise: bool,
    /// Which branch τ₂ came from.
    pub branch: Branch,
    /// τ₁ (18).
    pub tau1: Vector6,
    /// τ₂ (27) or (42).
    pub tau2: Vector6,
    /// |τ| as applied.
    pub tau_norm: f64,
    /// The saturation clipped τ.
    pub saturated: bool,
    /// ‖U‖: the Frobenius norm over all 15 matrices, after this step's update.
    pub u_norm: f64,
    /// κ = 2 Σ_k |ψ_k|² ‖Γ̃_k‖ of the update made at this step (0 when none).
    pub kappa: f64,
    /// The factor min(1, κ_max/κ) that scaled the update.
    pub step_scale: f64,
    /// ṽ_{t_n} measured minus the ṽ_n that the previous step predicted with e = 0: the one-step
    /// prediction error that the adaptation drives down, e_{n−1} + ε (None at the first step).
    pub prediction_error: Option<Vector6>,
    /// The Adams-Bashforth order used (lower during start-up).
    pub effective_order: usize,
}

/// The control action of one step and what it cost to compute.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlOutput {
    /// τ_n to hold over [t_n, t_{n+1}).
    pub tau: Tau,
    /// Everything else.
    pub diagnostics: Diagnostics,
}

/// Why a step could not be computed. The controller state is unchanged by a failed step.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ControlError {
    /// A NaN or infinite measurement or reference.
    #[error("non-finite {what}")]
    NonFinite {
        /// Which input.
        what: &'static str,
    },
    /// J(η) or J(η)⁻¹ could not be formed (Euler singularity) for the measured or predicted pose.
    #[error("{which}: {source}")]
    Kinematics {
        /// `measured pose` or `predicted pose`.
        which: &'static str,
        /// The cause.
        source: KinematicsError,
    },
    /// [`Controller::report_applied`] was called before any step (or after
    /// [`Controller::reset_history`]): there is no period to report on.
    #[error(
        "no step has been taken since the start or the last reset: nothing to report the applied τ of"
    )]
    NoPeriod,
    /// The computed τ is not finite (the adaptation diverged).
    #[error("the control action became non-finite (‖U‖ = {u_norm:e})")]
    NonFiniteOutput {
        /// ‖U‖ at the time.
        u_norm: f64,
    },
}

/// τ of one period without the diagnostics ([`Controller::step_lean`]): what a vehicle computer or
/// a Monte Carlo sweep needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LeanOutput {
    /// τ_n to hold over [t_n, t_{n+1}) (after the optional saturation).
    pub tau: Tau,
    /// Which branch τ₂ came from.
    pub branch: Branch,
    /// The saturation clipped τ.
    pub saturated: bool,
}

/// The path errors of (13)–(15) at t_n, from the measurement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathErrors {
    /// η̃ = η − η_r (13).
    pub eta_tilde: Vector6,
    /// ν_r = J(η)⁻¹(η̇_r − K_p η̃), the reference velocity of (14).
    pub nu_ref: Vector6,
    /// ṽ = ν − ν_r (14).
    pub v_tilde: Vector6,
    /// Q = |η̃|² + |ṽ|² (15).
    pub q: f64,
}

/// η̃_{n+1} and ν_{r,n+1} at t_{n+1}, from the predicted pose (7).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PredictedReference {
    /// η̃_{n+1} = η_{n+1} − η_r(t_{n+1}).
    pub eta_tilde: Vector6,
    /// ν_{r,n+1} = J(η_{n+1})⁻¹(η̇_r(t_{n+1}) − K_p η̃_{n+1}).
    pub nu_ref: Vector6,
}

/// The speed-gradient update (28) made at t_n, in rank-one form: ΔU_k = v_k ψ_{k,n−1}ᵀ, with
/// ψ_{n−1} the one kept in [`Pending`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Update {
    /// v_k = 2σ Γ_k l_k (see [`Psi::gradient_factors`]).
    pub v: [Vector6; N_ADAPTIVE],
    /// κ = 2 Σ_k |ψ_k|² ‖Γ̃_k‖.
    pub kappa: f64,
    /// σ = min(1, κ_max/κ) (1 when not normalised), times the dead zone's factor
    /// max(0, 1 − d/‖r‖) when it is on.
    pub step_scale: f64,
}

/// What the previous period left for this one's delayed update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pending {
    /// ψ at t_{n−1}.
    pub psi: Psi,
    /// g M⁻¹(τ_applied − τ_commanded): what the saturation (or the actuators, when they were
    /// reported with [`Controller::report_applied`]) added to ṽ_{n+1}.
    pub saturation_offset: Vector6,
    /// τ₁ + τ₂ as the law asked for it, before any saturation.
    pub commanded: Vector6,
    /// The input gain g of (10) at t_{n−1}.
    pub gain: f64,
    /// η_n predicted at t_{n−1} by (7).
    pub eta_next: Eta,
    /// ν_{r,n} of (14) at the predicted pose.
    pub nu_ref_next: Vector6,
    /// The ṽ_{n+1} predicted with e = 0: (I − gK_v)ṽ_n + g x.
    pub predicted_v: Vector6,
    /// Q at t_{n−1}.
    pub q: f64,
}

/// The fixed part of a controller: the validated configuration, M, M⁻¹ and what follows from
/// them. Built once by [`Controller::new`]; never changed by a step.
#[derive(Clone, Debug)]
pub struct Settings {
    h: f64,
    order: usize,
    tau2_rule: Tau2Rule,
    saturation: Option<[f64; 6]>,
    step_bound: f64,
    normalised: bool,
    discriminant_tolerance: f64,
    mass: Matrix6,
    m_inv: Matrix6,
    k_p: Matrix6,
    k_v: Matrix6,
    gamma: [Matrix6; N_ADAPTIVE],
    // Some(γ) when Γ_k = γI (then Γ_k l = γ l, without the matrix product).
    gamma_scalar: [Option<f64>; N_ADAPTIVE],
    // ‖Γ̃_k‖₂: Γ_k for k ≤ 13, M⁻¹Γ_k M⁻ᵀ for 14, 15 (their effect on Ĝ).
    gamma_effect: [f64; N_ADAPTIVE],
    robust: Robust,
    // U(0): the centre of the leakage and of the projection.
    initial: [Matrix6; N_ADAPTIVE],
    coriolis: CoriolisModel,
    // The prediction horizon L = delay + measurement age = lead_k h + lead_f (0 ≤ lead_f < h).
    lead: f64,
    lead_k: usize,
    lead_f: f64,
    guard: Option<f64>,
    tau2_scale: f64,
    regressors: RegressorPoint,
    startup: Option<f64>,
    config: ControllerConfig,
}

/// Commands kept for the delay predictor: τ_{n−1} … τ_{n−1−MAX_DELAY_PERIODS}.
const IN_FLIGHT: usize = MAX_DELAY_PERIODS + 1;

/// The evolving part of a controller: what one period moves forward.
#[derive(Clone, Debug)]
pub struct ControllerState {
    u: [Matrix6; N_ADAPTIVE],
    /// The Adams-Bashforth model (7)/(10); its per-sample data are the packed regressors of (19).
    model: AbModel<24>,
    pending: Option<Pending>,
    steps: u64,
    /// M⁻¹τ of the last commands, newest first: those still in flight at t_n when a delay is
    /// declared (zero before the first step: the thrusters were idle).
    in_flight: [Vector6; IN_FLIGHT],
    /// The pose offset at the first step, blended out over the start-up join time.
    start_offset: Option<Vector6>,
    /// Ĝ per second as the last step estimated it (Σ aᵢĜ / h): the drift of the delay predictor.
    drift: Vector6,
}

impl ControllerState {
    /// U₁ … U₁₅.
    pub fn estimates(&self) -> &[Matrix6; N_ADAPTIVE] {
        &self.u
    }
    /// The Adams-Bashforth model with its histories.
    pub fn model(&self) -> &AbModel<24> {
        &self.model
    }
    /// What the last period left for the next update (None before the first step).
    pub fn pending(&self) -> Option<&Pending> {
        self.pending.as_ref()
    }
    /// How many steps have been taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }
    /// ‖U‖: the Frobenius norm over all 15 matrices.
    pub fn u_norm(&self) -> f64 {
        self.u.iter().map(|m| m.norm_squared()).sum::<f64>().sqrt()
    }
}

/// The controller: its [`Settings`] and its [`ControllerState`], moved through
/// [`Controller::step`].
#[derive(Clone, Debug)]
pub struct Controller {
    settings: Settings,
    state: ControllerState,
}

fn spectral_norm_sym(m: &Matrix6) -> f64 {
    (0.5 * (m + m.transpose()))
        .symmetric_eigenvalues()
        .iter()
        .fold(0.0f64, |a, e| a.max(e.abs()))
}

impl Settings {
    /// Each DOF's law as the linearised loop of [`crate::margins`] reads it (κ at its cap, the
    /// worst case); None for s ≠ 1.
    pub(crate) fn linear_laws(&self) -> Option<[LinearLaw; 6]> {
        if self.order() != 1 {
            return None;
        }
        let kappa = if self.adapts() {
            self.step_bound()
        } else {
            0.0
        };
        Some(core::array::from_fn(|i| LinearLaw {
            h: self.period(),
            k_p: self.k_p()[(i, i)],
            k_v: self.k_v()[(i, i)],
            kappa,
            lead: self.lead(),
        }))
    }

    /// The sampling period h.
    pub fn period(&self) -> f64 {
        self.h
    }
    /// The inertia matrix M the controller was given.
    pub fn mass_matrix(&self) -> &Matrix6 {
        &self.mass
    }
    /// The Adams-Bashforth order s.
    pub fn order(&self) -> usize {
        self.order
    }
    /// Some Γᵢ is not zero: the law adapts.
    pub fn adapts(&self) -> bool {
        self.gamma_effect.iter().any(|g| *g > 0.0)
    }
    /// K_p of (14), as used.
    pub fn k_p(&self) -> &Matrix6 {
        &self.k_p
    }
    /// K_v of (18), as used.
    pub fn k_v(&self) -> &Matrix6 {
        &self.k_v
    }
    /// The prediction horizon L = delay + measurement age (s): the measurement is predicted this
    /// far ahead before the law of (13)–(28) is applied to it.
    pub fn lead(&self) -> f64 {
        self.lead
    }
    /// κ_max as used (`step_bound`, lowered to h/T_a by `adaptation_time`).
    pub fn step_bound(&self) -> f64 {
        self.step_bound
    }

    /// The Smith predictor of the delay-aware law (`docs/derivation.md`, *Delay*): the measured
    /// (η, ν), taken L = delay + measurement age before the instant τ_n starts acting, carried
    /// forward over L with the controller's own model ν̇ = Ĝ + M⁻¹τ and the commands in flight,
    /// `in_flight` (M⁻¹τ, newest first). `drift` is Ĝ of (19) (per second) as the last step
    /// estimated it — Σ aᵢĜ / h, with C(ν) from M under [`CoriolisModel::FromMass`] — held over
    /// the horizon. Each piece of constant input of length δ is one step of the s = 1 model
    /// (7)/(10) with the second-order pose term: η ← η + δ J(η)(ν + δ/2 ν̇), ν ← ν + δ ν̇ (exact
    /// for a double integrator).
    ///
    /// # Errors
    /// [`KinematicsError`] when J(η) is singular at a predicted pose.
    pub fn predict_ahead(
        &self,
        drift: &Vector6,
        measurement: &Measurement,
        in_flight: &[Vector6],
    ) -> Result<Measurement, KinematicsError> {
        let (mut eta, mut nu) = (*measurement.eta.as_vector(), *measurement.nu.as_vector());
        let k = self.lead_k;
        let first = (self.lead_f > 0.0).then_some((self.lead_f, k));
        let pieces = first.into_iter().chain((0..k).rev().map(|i| (self.h, i)));
        for (dt, i) in pieces {
            let e = Eta::from_vector(eta);
            let acc = drift + in_flight.get(i).copied().unwrap_or_else(Vector6::zeros);
            let j = vehicle_kinematics::j_matrix(&e)?;
            eta += dt * (j * (nu + (0.5 * dt) * acc));
            nu += dt * acc;
        }
        Ok(Measurement {
            eta: Eta::from_vector(eta),
            nu: Nu::from_vector(nu),
        })
    }

    /// η̃, ν_r, ṽ and Q at t_n (13)–(15), given J(η_{t_n})⁻¹ of the measured pose.
    pub fn path_errors(
        &self,
        measurement: &Measurement,
        reference: &ReferencePoint,
        j_inv: &Matrix6,
    ) -> PathErrors {
        let eta_tilde = measurement.eta.as_vector() - reference.eta.as_vector();
        let nu_ref = j_inv * (reference.eta_dot - self.k_p * eta_tilde);
        let v_tilde = measurement.nu.as_vector() - nu_ref;
        PathErrors {
            eta_tilde,
            nu_ref,
            v_tilde,
            q: eta_tilde.norm_squared() + v_tilde.norm_squared(),
        }
    }

    /// The delayed speed-gradient update (28), from the ṽ measured now (the previous period's
    /// ṽ_{n+1}): −σΓ_k ∂ΔQ/∂U_k = 2σ Γ_k l_k ψ_kᵀ, rank one per matrix, with the normalisation
    /// σ = min(1, κ_max/κ) (see `docs/derivation.md`). None at the first step.
    pub fn speed_gradient_update(
        &self,
        pending: Option<&Pending>,
        errors: &PathErrors,
    ) -> Option<Update> {
        let p = pending?;
        let residual = errors.v_tilde - p.saturation_offset;
        let norms = p.psi.norms_squared();
        let kappa = 2.0
            * (0..N_ADAPTIVE)
                .map(|k| norms[k] * self.gamma_effect[k])
                .sum::<f64>();
        let mut step_scale = if self.normalised && kappa > self.step_bound {
            self.step_bound / kappa
        } else {
            1.0
        };
        // The transient guard: a large pose error is τ₁'s to correct, not a model error to learn.
        if let Some(e_g) = self.guard {
            let r = errors.eta_tilde.norm() / e_g;
            step_scale /= 1.0 + r * r;
        }
        // The dead zone: errors at the noise level do not adapt.
        let d = self.robust.dead_zone;
        if d > 0.0 {
            let r = residual.norm();
            step_scale *= if r > d { 1.0 - d / r } else { 0.0 };
        }
        let l = p.psi.gradient_factors(&residual, &self.m_inv);
        let v = core::array::from_fn(|k| match self.gamma_scalar[k] {
            Some(g) => (2.0 * step_scale * g) * l[k],
            None => (2.0 * step_scale) * (self.gamma[k] * l[k]),
        });
        Some(Update {
            v,
            kappa,
            step_scale,
        })
    }

    /// η̃_{n+1} and ν_{r,n+1} from the pose η_{n+1} of (7) and the reference at t_{n+1}.
    ///
    /// # Errors
    /// [`KinematicsError`] when J(η_{n+1}) is singular.
    pub fn predicted_reference(
        &self,
        eta_next: &Eta,
        reference_next: &ReferencePoint,
    ) -> Result<PredictedReference, KinematicsError> {
        let eta_tilde = eta_next.as_vector() - reference_next.eta.as_vector();
        let j_next_inv = j_inverse(eta_next)?;
        Ok(PredictedReference {
            eta_tilde,
            nu_ref: j_next_inv * (reference_next.eta_dot - self.k_p * eta_tilde),
        })
    }

    /// Σ aᵢ Ĝ_{t_{n−i+1}} of (19) = Σ_{k≤13} U_k ψ_k + M⁻¹(U₁₄ψ₁₄ + U₁₅ψ₁₅), with U after this
    /// period's update (which is not applied to the state yet: its effect Σ_k v_k (ψ_{k,n−1}·ψ_k)
    /// is added here, with ψ_{n−1} = `previous`).
    pub fn estimate_g(
        &self,
        u: &[Matrix6; N_ADAPTIVE],
        psi: &Psi,
        update: Option<(&Update, &Psi)>,
    ) -> Vector6 {
        let mut g_hat = psi.weighted_estimate(u, &self.m_inv);
        if let Some((up, previous)) = update {
            let mut inner = Vector6::zeros();
            let mut outer = Vector6::zeros();
            for (k, (vk, (pk, qk))) in up.v.iter().zip(previous.0.iter().zip(&psi.0)).enumerate() {
                let c = pk.dot(qk);
                if k < 13 {
                    inner += c * vk;
                } else {
                    outer += c * vk;
                }
            }
            g_hat += inner + self.m_inv * outer;
        }
        g_hat
    }

    /// The known part of Σ aᵢ Ĝ_{t_{n−i+1}} with [`CoriolisModel::FromMass`]:
    /// −Σ aᵢ M⁻¹C_M(νᵢ)νᵢ, C_M of Theorem 3.2 from the given M (zero with
    /// [`CoriolisModel::Adapted`]). `weights` as [`Psi`]'s: (aᵢ, packed sampleᵢ), newest first.
    pub fn known_drift<'a>(
        &self,
        weights: impl Iterator<Item = (f64, &'a SVector<f64, 24>)>,
    ) -> Vector6 {
        if self.coriolis == CoriolisModel::Adapted {
            return Vector6::zeros();
        }
        let mut c_nu = Vector6::zeros();
        for (a, sample) in weights {
            let nu = Nu::from_vector(sample.fixed_rows::<6>(0).into_owned());
            c_nu += a * (coriolis_from_mass_matrix(&self.mass, &nu) * nu.as_vector());
        }
        -(self.m_inv * c_nu)
    }

    /// How the Coriolis term of Ĝ is obtained.
    pub fn coriolis(&self) -> CoriolisModel {
        self.coriolis
    }

    /// τ₁ of (18) through the ν model (10): g M⁻¹τ₁ = −g K_v ṽ − ν_{r,n} + ν_{r,n+1} − Σ aᵢ Ĝ − P,
    /// with g and P the input gain and the past-input term of (10).
    pub fn tau1(
        &self,
        errors: &PathErrors,
        next: &PredictedReference,
        g_hat: &Vector6,
        input: &InputTerm,
    ) -> Vector6 {
        let g = input.gain;
        self.mass
            * ((-g * (self.k_v * errors.v_tilde) - errors.nu_ref + next.nu_ref
                - g_hat
                - input.past)
                / g)
    }

    /// (I − g K_v) ṽ: where ṽ_{n+1} goes with τ₂ = 0 and a perfect model (e = 0, ε = 0).
    pub fn velocity_contraction(&self, errors: &PathErrors, gain: f64) -> Vector6 {
        errors.v_tilde - gain * (self.k_v * errors.v_tilde)
    }

    /// The quadratic ā|x|² + b̄ᵀx + c̄ in x = M⁻¹τ₂ of (24)–(26), with a₁ of the pose model (7),
    /// g the input gain of (10) (g = a₁ for the paper's model) and (I − gK_v)ṽ.
    pub fn quadratic(
        &self,
        errors: &PathErrors,
        next: &PredictedReference,
        contraction_v: &Vector6,
        gain: f64,
        a1: f64,
    ) -> Quadratic {
        let contraction_eta = errors.eta_tilde - a1 * (self.k_p * errors.eta_tilde);
        Quadratic {
            a: gain * gain,
            b: 2.0 * gain * contraction_v,
            c: next.eta_tilde.norm_squared() - contraction_eta.norm_squared(),
        }
    }

    /// The optional actuator limits |τᵢ| ≤ limitᵢ: the applied τ and whether it was clipped.
    pub fn saturate(&self, commanded: Vector6) -> (Vector6, bool) {
        let mut applied = commanded;
        let mut saturated = false;
        if let Some(limits) = &self.saturation {
            for i in 0..6 {
                let c = applied[i].clamp(-limits[i], limits[i]);
                saturated |= c != applied[i];
                applied[i] = c;
            }
        }
        (applied, saturated)
    }

    /// The predicted ΔQ of (20)/(36) for the chosen τ₂ with e = 0 and ε = 0: the quadratic at x
    /// plus the quadratic forms of (36) (a diagnostic).
    pub fn delta_q_predicted(
        &self,
        errors: &PathErrors,
        quad: &Quadratic,
        x: &Vector6,
        gain: f64,
        a1: f64,
    ) -> f64 {
        let (e, v) = (&errors.eta_tilde, &errors.v_tilde);
        let quad_forms = e.dot(&(a1 * self.k_p * (a1 * self.k_p - 2.0 * Matrix6::identity()) * e))
            + v.dot(&(gain * self.k_v * (gain * self.k_v - 2.0 * Matrix6::identity()) * v));
        quad.value(x) + quad_forms
    }
}

/// The minimum-jerk blend of the start-up join: (w, ẇ) at `t` since the first step, w falling
/// from 1 to 0 over `join`.
fn startup_weight(t: f64, join: f64) -> (f64, f64) {
    if t >= join {
        return (0.0, 0.0);
    }
    let s = (t / join).max(0.0);
    let sigma = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
    let dsigma = 30.0 * s * s * (1.0 - s) * (1.0 - s) / join;
    (1.0 - sigma, -dsigma)
}

/// The pose difference η − η_r, as the path error (13) takes it (angles not wrapped: the join
/// starts exactly where the law's η̃ is zero).
fn pose_offset(eta: &Eta, reference: &ReferencePoint) -> Vector6 {
    eta.as_vector() - reference.eta.as_vector()
}

/// Everything a period computed before its commit.
struct Period {
    start_offset: Option<Vector6>,
    g_hat: Vector6,
    eta_next: Eta,
    nu_ref_next: Vector6,
    errors: PathErrors,
    update: Option<Update>,
    sample: Sample<24>,
    psi: Psi,
    input: InputTerm,
    a1: f64,
    effective_order: usize,
    contraction_v: Vector6,
    quad: Quadratic,
    tau1: Vector6,
    tau2: Tau2,
    commanded: Vector6,
    applied: Vector6,
    saturated: bool,
}

fn check_inputs(
    measurement: &Measurement,
    reference_now: &ReferencePoint,
    reference_next: &ReferencePoint,
) -> Result<(), ControlError> {
    if !(measurement.eta.is_finite() && measurement.nu.is_finite()) {
        return Err(ControlError::NonFinite {
            what: "measurement",
        });
    }
    let finite = |r: &ReferencePoint| r.eta.is_finite() && r.eta_dot.iter().all(|x| x.is_finite());
    if !(finite(reference_now) && finite(reference_next)) {
        return Err(ControlError::NonFinite { what: "reference" });
    }
    Ok(())
}

impl Controller {
    /// A controller that knows the vehicle's inertia matrix `mass` (M = M_RB + M_A) and nothing
    /// else about it.
    ///
    /// # Errors
    /// [`ConfigError`] for a configuration that violates (38)–(39), a Γᵢ that is not positive
    /// semi-definite, an invalid order or period, or an M that is not symmetric positive definite.
    pub fn new(config: &ControllerConfig, mass: &Matrix6) -> Result<Self, ConfigError> {
        if !mass.iter().all(|x| x.is_finite()) {
            return Err(ConfigError::Mass("non-finite entry".into()));
        }
        let asym = (mass - mass.transpose()).amax();
        if asym > 1e-9 * mass.amax() {
            return Err(ConfigError::Mass(format!("max |M − Mᵀ| = {asym:e}")));
        }
        let m_inv = mass
            .cholesky()
            .map(|c| c.inverse())
            .ok_or_else(|| ConfigError::Mass("the Cholesky factorisation failed".into()))?;
        let r = config.resolve(mass)?;
        let lead = config.delay + config.measurement_age;
        let lead_k = (lead / config.period + 1e-9).floor() as usize;
        let lead_f = {
            let f = lead - lead_k as f64 * config.period;
            if f < 1e-12 * config.period { 0.0 } else { f }
        };
        let model = AbModel::new(config.order, config.period, config.input_model)
            .map_err(|e| ConfigError::Sampled(e.to_string()))?;
        let gamma_effect = core::array::from_fn(|k| {
            if k < 13 {
                spectral_norm_sym(&r.gamma[k])
            } else {
                spectral_norm_sym(&(m_inv * r.gamma[k] * m_inv.transpose()))
            }
        });
        let gamma_scalar = core::array::from_fn(|k| {
            let g = r.gamma[k][(0, 0)];
            (r.gamma[k] == Matrix6::identity() * g).then_some(g)
        });
        let controller = Self {
            settings: Settings {
                h: config.period,
                order: config.order,
                tau2_rule: config.tau2,
                saturation: config.saturation,
                step_bound: config.effective_step_bound(),
                normalised: config.normalised,
                discriminant_tolerance: config.discriminant_tolerance,
                mass: *mass,
                m_inv,
                k_p: r.k_p,
                k_v: r.k_v,
                gamma: r.gamma,
                gamma_scalar,
                gamma_effect,
                robust: config.robust,
                initial: r.initial,
                coriolis: config.coriolis,
                lead,
                lead_k,
                lead_f,
                guard: config.transient_guard,
                tau2_scale: config.tau2_scale,
                regressors: config.regressors,
                startup: config.startup,
                config: config.clone(),
            },
            state: ControllerState {
                u: r.initial,
                model,
                pending: None,
                steps: 0,
                in_flight: [Vector6::zeros(); IN_FLIGHT],
                start_offset: None,
                drift: Vector6::zeros(),
            },
        };
        if let Some(laws) = controller.settings.linear_laws()
            && let Some(e) = margins::check_declared(&laws, controller.settings.lead())
        {
            return Err(e);
        }
        Ok(controller)
    }

    /// The configuration this controller was built from ([`ControllerConfig::name`] says which
    /// preset, if any).
    pub fn config(&self) -> &ControllerConfig {
        &self.settings.config
    }

    /// The configuration's margins from the linearised discrete closed loop
    /// ([`crate::margins`]): the delay margin (the largest loop delay up to which it stays
    /// stable, with its declared delay compensated), the gain margins on the given M, per DOF.
    /// None for s ≠ 1 (the linear model is the s = 1 law's). Computed on demand (≈ a few hundred
    /// small eigenvalue problems).
    ///
    /// A model figure, not a measurement: it leaves out the vehicle's damping, τ₂ and the
    /// coupling between DOF. Measured against simulation on the benchmark's BlueROV2, it is
    /// within 4 % (below) of the simulated delay margin for the robust preset on the manoeuvres,
    /// and far below it for the paper's law (`docs/derivation.md`, *Margins*).
    pub fn margins(&self) -> Option<Margins> {
        let laws = self.settings.linear_laws()?;
        Some(margins::of_laws(&laws, self.settings.lead()))
    }

    /// The fixed settings.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The evolving state.
    pub fn state(&self) -> &ControllerState {
        &self.state
    }

    /// The current U₁ … U₁₅.
    pub fn estimates(&self) -> &[Matrix6; N_ADAPTIVE] {
        &self.state.u
    }

    /// The sampling period h.
    pub fn period(&self) -> f64 {
        self.settings.h
    }

    /// The Adams-Bashforth order s.
    pub fn order(&self) -> usize {
        self.state.model.order()
    }

    /// The input model of (10).
    pub fn input_model(&self) -> InputModel {
        self.state.model.input_model()
    }

    /// The inertia matrix the controller was given.
    pub fn mass_matrix(&self) -> &Matrix6 {
        &self.settings.mass
    }

    /// How many steps have been taken.
    pub fn steps(&self) -> u64 {
        self.state.steps
    }

    /// Forgets the sample histories (not U): for a restart after a gap in the measurements.
    pub fn reset_history(&mut self) {
        self.state.model.reset();
        self.state.pending = None;
    }

    /// The declared prediction horizon L = delay + measurement age (s). The references given to
    /// [`Controller::step`] are those of t_n + L and t_n + L + h.
    pub fn lead(&self) -> f64 {
        self.settings.lead
    }

    /// The controller's own prediction of (η, ν) at the next sampling instant, made by its last
    /// step: η from (7), ν = ν_r + the predicted ṽ of (10) with the current U and the applied τ
    /// (after [`Controller::report_applied`], the reported one). What a model-based estimator
    /// ([`crate::estimation::EstimatorKind::Model`]) predicts with. None before the first step.
    pub fn predicted_state(&self) -> Option<(Eta, Nu)> {
        if self.settings.lead > 0.0 {
            // Its prediction is of t_{n+1} + L, not of the next measurement's instant.
            return None;
        }
        self.state.pending.as_ref().map(|p| {
            (
                p.eta_next,
                Nu::from_vector(p.nu_ref_next + p.predicted_v + p.saturation_offset),
            )
        })
    }

    /// Tells the controller the wrench that was really applied over the period of its last step
    /// (the thrusters' achieved τ — measured, or the allocator's when the thrusters are not
    /// measured), when it differs from the τ the step returned: thruster limits, allocation,
    /// lag, deadband. Call it after [`Controller::step`] (or [`Controller::step_lean`]) and
    /// before the next step; calling it again replaces the previous report.
    ///
    /// It changes the two places where the controller uses "the τ of the last period" (see
    /// `docs/derivation.md`, *Actuators*): the Adams-Bashforth input history of (10), so that the
    /// next prediction is made from the applied input, and the speed-gradient residual of (28),
    /// from which g M⁻¹(τ_applied − τ_commanded) is removed, so that the adaptation does not learn
    /// the actuators' shortfall as if it were the vehicle (the anti-windup of this law). Without a
    /// report the controller assumes its own τ (after its optional `saturation`) was applied.
    ///
    /// # Errors
    /// [`ControlError::NonFinite`] for a non-finite τ, [`ControlError::NoPeriod`] before any
    /// step; the state is then unchanged.
    pub fn report_applied(&mut self, applied: &Tau) -> Result<(), ControlError> {
        let v = applied.as_vector();
        if !v.iter().all(|x| x.is_finite()) {
            return Err(ControlError::NonFinite { what: "applied τ" });
        }
        let m_inv = self.settings.m_inv;
        let pending = self.state.pending.as_mut().ok_or(ControlError::NoPeriod)?;
        pending.saturation_offset = pending.gain * (m_inv * (v - pending.commanded));
        self.state.model.amend_last_input(&(m_inv * v));
        if self.settings.lead > 0.0 {
            self.state.in_flight[0] = m_inv * v;
        }
        Ok(())
    }

    /// One sampling period: from the measurement at t_n and the reference at t_n and t_{n+1}, the
    /// control action τ_n to hold until t_{n+1}, with every [`Diagnostics`].
    ///
    /// # Errors
    /// [`ControlError`]; the controller's state is then unchanged.
    pub fn step(
        &mut self,
        measurement: &Measurement,
        reference_now: &ReferencePoint,
        reference_next: &ReferencePoint,
    ) -> Result<ControlOutput, ControlError> {
        let p = self.compute(measurement, reference_now, reference_next)?;
        let s = &self.settings;
        let pending = self.state.pending.as_ref();
        let delta_q = pending.map(|old| p.errors.q - old.q);
        let prediction_error =
            pending.map(|old| p.errors.v_tilde - old.saturation_offset - old.predicted_v);
        let discriminant = p.quad.discriminant();
        let discriminant_is_noise = discriminant.abs()
            <= s.discriminant_tolerance
                * (p.quad.b.norm_squared() + 4.0 * p.quad.a * p.quad.c.abs());
        let delta_q_predicted =
            s.delta_q_predicted(&p.errors, &p.quad, &p.tau2.x, p.input.gain, p.a1);
        self.commit(&p);
        Ok(ControlOutput {
            tau: Tau::from_vector(p.applied),
            diagnostics: Diagnostics {
                eta_tilde: p.errors.eta_tilde,
                v_tilde: p.errors.v_tilde,
                q: p.errors.q,
                delta_q,
                delta_q_predicted,
                quadratic: p.quad,
                discriminant,
                discriminant_is_noise,
                branch: p.tau2.branch,
                tau1: p.tau1,
                tau2: p.tau2.tau2,
                tau_norm: p.applied.norm(),
                saturated: p.saturated,
                u_norm: self.state.u_norm(),
                kappa: p.update.as_ref().map_or(0.0, |u| u.kappa),
                step_scale: p.update.as_ref().map_or(1.0, |u| u.step_scale),
                prediction_error,
                effective_order: p.effective_order,
            },
        })
    }

    /// [`Controller::step`] without the diagnostics that only a reader needs (‖U‖ over the 540
    /// parameters, the predicted ΔQ's quadratic forms, the discriminant test): the same τ, bit for
    /// bit, at a lower cost (see the `controller_step` benchmark of `case-study`).
    ///
    /// # Errors
    /// As [`Controller::step`]; the state is then unchanged.
    pub fn step_lean(
        &mut self,
        measurement: &Measurement,
        reference_now: &ReferencePoint,
        reference_next: &ReferencePoint,
    ) -> Result<LeanOutput, ControlError> {
        let p = self.compute(measurement, reference_now, reference_next)?;
        self.commit(&p);
        Ok(LeanOutput {
            tau: Tau::from_vector(p.applied),
            branch: p.tau2.branch,
            saturated: p.saturated,
        })
    }

    /// The state the law acts on: with a declared delay, the state predicted for the instant
    /// τ_n starts acting (the Smith predictor on (7)/(10) with the commands in flight); without
    /// one, the measurement itself.
    fn acting_state(&self, measurement: &Measurement) -> Result<Measurement, ControlError> {
        let s = &self.settings;
        if s.lead <= 0.0 {
            return Ok(*measurement);
        }
        let predicted = s
            .predict_ahead(&self.state.drift, measurement, &self.state.in_flight)
            .map_err(|source| ControlError::Kinematics {
                which: "predicted pose",
                source,
            })?;
        if !(predicted.eta.is_finite() && predicted.nu.is_finite()) {
            return Err(ControlError::NonFiniteOutput {
                u_norm: self.state.u_norm(),
            });
        }
        Ok(predicted)
    }

    /// The start-up join's offset: the first step's pose offset from the reference, kept.
    fn start_offset(
        &self,
        measurement: &Measurement,
        reference_now: &ReferencePoint,
    ) -> Option<Vector6> {
        match (self.settings.startup, self.state.start_offset) {
            (None, _) => None,
            (Some(_), Some(o)) => Some(o),
            (Some(_), None) => Some(pose_offset(&measurement.eta, reference_now)),
        }
    }

    /// The start-up join: the reference displaced by the first step's offset, blended out over
    /// the join time (min-jerk); the reference itself without a join.
    fn joined_reference(
        &self,
        start_offset: Option<Vector6>,
        reference_now: &ReferencePoint,
        reference_next: &ReferencePoint,
    ) -> (ReferencePoint, ReferencePoint) {
        let s = &self.settings;
        match (s.startup, start_offset) {
            (Some(join), Some(offset)) => {
                let t = self.state.steps as f64 * s.h;
                let shift = |r: &ReferencePoint, t: f64| {
                    let (w, dw) = startup_weight(t, join);
                    ReferencePoint {
                        eta: Eta::from_vector(r.eta.as_vector() + w * offset),
                        eta_dot: r.eta_dot + dw * offset,
                    }
                };
                (shift(reference_now, t), shift(reference_next, t + s.h))
            }
            _ => (*reference_now, *reference_next),
        }
    }

    /// Steps 1–6 of the period (module docs); reads the state, writes nothing. Inlined into both
    /// entry points, so that the period's intermediate results are not moved between frames.
    #[inline(always)]
    // Long by design: one control period in the paper's order, steps 1–6 ((13)–(15); (28);
    // (7)/(10) and (19); (18); (24)–(27)/(42); saturation), read top to bottom against it.
    fn compute(
        &self,
        measurement: &Measurement,
        reference_now: &ReferencePoint,
        reference_next: &ReferencePoint,
    ) -> Result<Period, ControlError> {
        let kin = |which| move |source| ControlError::Kinematics { which, source };
        let s = &self.settings;
        check_inputs(measurement, reference_now, reference_next)?;
        let measurement = &self.acting_state(measurement)?;
        let start_offset = self.start_offset(measurement, reference_now);
        let (reference_now, reference_next) =
            &self.joined_reference(start_offset, reference_now, reference_next);
        let (j, j_inv) = j_matrix_and_inverse(&measurement.eta).map_err(kin("measured pose"))?;
        // 1. (13)–(15).
        let errors = s.path_errors(measurement, reference_now, &j_inv);
        // 2. (28), delayed and normalised.
        let update = s.speed_gradient_update(self.state.pending.as_ref(), &errors);
        // 3. The sample at t_n: its regressors (19) and H = J(η)ν (9); (7) and (10).
        let sample = Sample {
            eta: measurement.eta,
            nu: measurement.nu,
            h: j * measurement.nu.as_vector(),
            data: match s.regressors {
                RegressorPoint::Measured => pack(&measurement.eta, &measurement.nu),
                // The reference pose and the path's feed-forward velocity J(η)⁻¹η̇_r (the
                // measured attitude's J, already at hand: see docs/derivation.md).
                RegressorPoint::Reference => pack(
                    &reference_now.eta,
                    &Nu::from_vector(j_inv * reference_now.eta_dot),
                ),
            },
        };
        let staged: Staged<'_, 24> = self.state.model.stage(&sample);
        let psi = Psi::from_weights(staged.weights());
        let next = s
            .predicted_reference(&staged.eta_next(), reference_next)
            .map_err(kin("predicted pose"))?;
        let input = staged.input_term();
        let a1 = staged.a1();
        // 4. (19) and (18).
        let previous = self.state.pending.as_ref().map(|p| &p.psi);
        let g_hat = s.estimate_g(&self.state.u, &psi, update.as_ref().zip(previous))
            + s.known_drift(staged.weights());
        let tau1 = s.tau1(&errors, &next, &g_hat, &input);
        // 5. (24)–(26), then (27)/(42).
        let contraction_v = s.velocity_contraction(&errors, input.gain);
        let quad = s.quadratic(&errors, &next, &contraction_v, input.gain, a1);
        let mut tau2 = choose_tau2(&quad, s.tau2_rule, &s.mass, &tau1);
        if s.tau2_scale != 1.0 {
            tau2.x *= s.tau2_scale;
            tau2.tau2 *= s.tau2_scale;
        }
        // 6. Saturation.
        let commanded = tau1 + tau2.tau2;
        let (applied, saturated) = s.saturate(commanded);
        if !applied.iter().all(|x| x.is_finite()) {
            return Err(ControlError::NonFiniteOutput {
                u_norm: self.state.u_norm(),
            });
        }
        Ok(Period {
            start_offset,
            g_hat,
            eta_next: staged.eta_next(),
            nu_ref_next: next.nu_ref,
            errors,
            update,
            effective_order: staged.effective_order(),
            sample,
            psi,
            input,
            a1,
            contraction_v,
            quad,
            tau1,
            tau2,
            commanded,
            applied,
            saturated,
        })
    }

    /// Step 7: the update applied to U, the sample and the applied M⁻¹τ stored, the pending
    /// update for the next period.
    #[inline(always)]
    fn commit(&mut self, p: &Period) {
        let s = &self.settings;
        let st = &mut self.state;
        let input = s.m_inv * p.applied;
        st.model.commit(&p.sample, &input);
        if s.lead > 0.0 {
            st.in_flight.copy_within(0..IN_FLIGHT - 1, 1);
            st.in_flight[0] = input;
            st.drift = p.g_hat / s.h;
        }
        if let (Some(up), Some(previous)) = (&p.update, &st.pending) {
            for (uk, (vk, pk)) in st.u.iter_mut().zip(up.v.iter().zip(&previous.psi.0)) {
                uk.ger(1.0, vk, pk, 1.0);
            }
        }
        // The robust modifications act on U after the update (so on the next period's Ĝ).
        let leak = s.robust.leakage * s.h;
        if leak > 0.0 {
            for (uk, u0) in st.u.iter_mut().zip(&s.initial) {
                *uk -= leak * (*uk - u0);
            }
        }
        if let Some(radius) = s.robust.projection {
            let dist =
                st.u.iter()
                    .zip(&s.initial)
                    .map(|(uk, u0)| (uk - u0).norm_squared())
                    .sum::<f64>()
                    .sqrt();
            if dist > radius {
                let f = radius / dist;
                for (uk, u0) in st.u.iter_mut().zip(&s.initial) {
                    *uk = u0 + (*uk - u0) * f;
                }
            }
        }
        let gain = p.input.gain;
        st.pending = Some(Pending {
            psi: p.psi,
            saturation_offset: gain * (s.m_inv * (p.applied - p.commanded)),
            commanded: p.commanded,
            gain,
            eta_next: p.eta_next,
            nu_ref_next: p.nu_ref_next,
            predicted_v: p.contraction_v + gain * p.tau2.x,
            q: p.errors.q,
        });
        st.steps += 1;
        if p.start_offset.is_some() {
            st.start_offset = p.start_offset;
        }
    }
}
