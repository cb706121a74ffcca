//! The digital speed-gradient adaptive controller: one [`Controller::step`] per sampling period.
//!
//! What it is given — structurally, by its constructor and its step — is the inertia matrix M, the
//! configuration (gains), the reference and the measured η, ν. It never sees C, D or g: the only
//! model knowledge beyond M is the set of *computable* regressors of `vehicle_dynamics::regressors`.
//!
//! The step at t_n (see `docs/derivation.md` for every equation):
//! 1. path errors (13)–(14) and Q (15);
//! 2. the delayed speed-gradient update (28) of U₁ … U₁₅ from the ṽ measured now, which is the
//!    ṽ_{n+1} of the previous step, normalised so that one update contracts the prediction error
//!    by at most the factor (1 − κ_max);
//! 3. the Adams-Bashforth prediction (7) of η_{n+1}, J_{n+1} and the reference velocity at t_{n+1};
//! 4. τ₁ (18) with Σ a_i Ĝ (19), τ₂ from (27) or (42), τ = τ₁ + τ₂ (17), optional saturation.

use crate::N_ADAPTIVE;
use crate::config::{ConfigError, ControllerConfig};
use crate::quadratic::{Branch, Quadratic, Tau2Rule, choose_tau2};
use crate::regressor::{Psi, pack};
use ab_sampled::{History, InputModel, MAX_ORDER};
use serde::{Deserialize, Serialize};
use thiserror::Error;
use vehicle_dynamics::kinematics::j_matrix_and_inverse;
use vehicle_dynamics::{Eta, KinematicsError, Matrix6, Nu, Tau, Vector6, j_inverse};

/// A sample of the reference path: η_r and η̇_r at one instant (NED).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReferencePoint {
    /// η_r.
    pub eta: Eta,
    /// η̇_r.
    pub eta_dot: Vector6,
}

/// A measurement of the vehicle's state at t_n.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Measurement {
    /// Measured η.
    pub eta: Eta,
    /// Measured ν.
    pub nu: Nu,
}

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
    /// The computed τ is not finite (the adaptation diverged).
    #[error("the control action became non-finite (‖U‖ = {u_norm:e})")]
    NonFiniteOutput {
        /// ‖U‖ at the time.
        u_norm: f64,
    },
}

#[derive(Clone, Copy, Debug)]
struct Pending {
    psi: Psi,
    /// g M⁻¹(τ_applied − τ_commanded): what the saturation added to ṽ_{n+1}.
    saturation_offset: Vector6,
    /// The ṽ_{n+1} predicted with e = 0: (I − gK_v)ṽ_n + g x.
    predicted_v: Vector6,
    q: f64,
}

/// The controller: M, the gains and the adaptive state, moved through [`Controller::step`].
#[derive(Clone, Debug)]
pub struct Controller {
    order: usize,
    h: f64,
    input_model: InputModel,
    tau2_rule: Tau2Rule,
    saturation: Option<[f64; 6]>,
    step_bound: f64,
    normalised: bool,
    discriminant_tolerance: f64,
    // startup[k - 1][..k] = β of order k.
    startup: [[f64; MAX_ORDER]; MAX_ORDER],
    mass: Matrix6,
    m_inv: Matrix6,
    k_p: Matrix6,
    k_v: Matrix6,
    gamma: [Matrix6; N_ADAPTIVE],
    // Some(γ) when Γ_k = γI (then Γ_k l = γ l, without the matrix product).
    gamma_scalar: [Option<f64>; N_ADAPTIVE],
    // ‖Γ̃_k‖₂: Γ_k for k ≤ 13, M⁻¹Γ_k M⁻ᵀ for 14, 15 (their effect on Ĝ).
    gamma_effect: [f64; N_ADAPTIVE],
    u: [Matrix6; N_ADAPTIVE],
    regressors: History<24>,
    h_hist: History<6>,
    inputs: History<6>,
    pending: Option<Pending>,
    steps: u64,
}

fn spectral_norm_sym(m: &Matrix6) -> f64 {
    (0.5 * (m + m.transpose()))
        .symmetric_eigenvalues()
        .iter()
        .fold(0.0f64, |a, e| a.max(e.abs()))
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
        let mut startup = [[0.0; MAX_ORDER]; MAX_ORDER];
        for (k, row) in startup.iter_mut().enumerate().take(config.order) {
            let c = ab_sampled::AbCoefficients::new(k + 1)
                .map_err(|e| ConfigError::Sampled(e.to_string()))?;
            row[..=k].copy_from_slice(c.beta());
        }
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
        Ok(Self {
            gamma_scalar,
            order: config.order,
            h: config.period,
            input_model: config.input_model,
            tau2_rule: config.tau2,
            saturation: config.saturation,
            step_bound: config.step_bound,
            normalised: config.normalised,
            discriminant_tolerance: config.discriminant_tolerance,
            startup,
            mass: *mass,
            m_inv,
            k_p: r.k_p,
            k_v: r.k_v,
            gamma: r.gamma,
            gamma_effect,
            u: r.initial,
            regressors: History::new(),
            h_hist: History::new(),
            inputs: History::new(),
            pending: None,
            steps: 0,
        })
    }

    /// The current U₁ … U₁₅.
    pub fn estimates(&self) -> &[Matrix6; N_ADAPTIVE] {
        &self.u
    }

    /// The sampling period h.
    pub fn period(&self) -> f64 {
        self.h
    }

    /// The Adams-Bashforth order s.
    pub fn order(&self) -> usize {
        self.order
    }

    /// The inertia matrix the controller was given.
    pub fn mass_matrix(&self) -> &Matrix6 {
        &self.mass
    }

    /// How many steps have been taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Forgets the sample histories (not U): for a restart after a gap in the measurements.
    pub fn reset_history(&mut self) {
        self.regressors.clear();
        self.h_hist.clear();
        self.inputs.clear();
        self.pending = None;
    }

    /// One sampling period: from the measurement at t_n and the reference at t_n and t_{n+1}, the
    /// control action τ_n to hold until t_{n+1}.
    ///
    /// # Errors
    /// [`ControlError`]; the controller's state is then unchanged.
    pub fn step(
        &mut self,
        measurement: &Measurement,
        reference_now: &ReferencePoint,
        reference_next: &ReferencePoint,
    ) -> Result<ControlOutput, ControlError> {
        if !(measurement.eta.is_finite() && measurement.nu.is_finite()) {
            return Err(ControlError::NonFinite {
                what: "measurement",
            });
        }
        let finite =
            |r: &ReferencePoint| r.eta.is_finite() && r.eta_dot.iter().all(|x| x.is_finite());
        if !(finite(reference_now) && finite(reference_next)) {
            return Err(ControlError::NonFinite { what: "reference" });
        }
        let eta = measurement.eta.as_vector();
        let nu = measurement.nu.as_vector();
        let kin = |which| move |source| ControlError::Kinematics { which, source };
        let (j_n, j_n_inv) =
            j_matrix_and_inverse(&measurement.eta).map_err(kin("measured pose"))?;

        // (13)–(15).
        let eta_tilde = eta - reference_now.eta.as_vector();
        let nu_ref = j_n_inv * (reference_now.eta_dot - self.k_p * eta_tilde);
        let v_tilde = nu - nu_ref;
        let q = eta_tilde.norm_squared() + v_tilde.norm_squared();

        // (28): the delayed speed-gradient update, from the ṽ_{n+1} of the previous step.
        // The update is rank one per matrix: ΔU_k = −σΓ_k ∂ΔQ/∂U_k = v_k ψ_kᵀ with
        // v_k = 2σ Γ_k r (2σ Γ_k M⁻ᵀ r for U₁₄, U₁₅). It is applied at the commit below; until
        // then its effect on Σ a_i Ĝ is added as Σ_k v_k (ψ_k,prev · ψ_k).
        let mut update: Option<([Vector6; N_ADAPTIVE], Psi)> = None;
        let (mut kappa, mut step_scale, mut delta_q, mut prediction_error) = (0.0, 1.0, None, None);
        if let Some(p) = &self.pending {
            delta_q = Some(q - p.q);
            prediction_error = Some(v_tilde - p.saturation_offset - p.predicted_v);
            let residual = v_tilde - p.saturation_offset;
            let norms = p.psi.norms_squared();
            kappa = 2.0
                * (0..N_ADAPTIVE)
                    .map(|k| norms[k] * self.gamma_effect[k])
                    .sum::<f64>();
            step_scale = if self.normalised && kappa > self.step_bound {
                self.step_bound / kappa
            } else {
                1.0
            };
            // −σΓ_k ∂ΔQ/∂U_k = 2σ Γ_k l_k ψ_kᵀ.
            let l = p.psi.gradient_factors(&residual, &self.m_inv);
            let v: [Vector6; N_ADAPTIVE] = core::array::from_fn(|k| match self.gamma_scalar[k] {
                Some(g) => (2.0 * step_scale * g) * l[k],
                None => (2.0 * step_scale) * (self.gamma[k] * l[k]),
            });
            update = Some((v, p.psi));
        }

        // The histories with the sample at t_n (committed only if the step succeeds).
        // The histories are pushed only when the step succeeds; until then the new sample is passed
        // as the newest explicitly.
        let new_regressors = pack(&measurement.eta, &measurement.nu);
        let new_h = j_n * nu;
        let k_eff = self.order.min(self.regressors.len() + 1).max(1);
        let beta = &self.startup[k_eff - 1][..k_eff];
        let h = self.h;
        let a1 = h * beta[0];
        let psi = Psi::from_history(beta, h, &new_regressors, &self.regressors);

        // (7): the predicted pose at t_{n+1}, its error and reference velocity.
        let mut h_sum = beta[0] * new_h;
        for (j, b) in beta.iter().enumerate().skip(1) {
            if let Some(x) = self.h_hist.get(j - 1) {
                h_sum += *b * x;
            }
        }
        let eta_next = eta + h * h_sum;
        let eta_next = Eta::from_vector(eta_next);
        let eta_tilde_next = eta_next.as_vector() - reference_next.eta.as_vector();
        let j_next_inv = j_inverse(&eta_next).map_err(kin("predicted pose"))?;
        let nu_ref_next = j_next_inv * (reference_next.eta_dot - self.k_p * eta_tilde_next);

        // The input gain g and the past-input term P of the ν model (10).
        let (gain, past) = match self.input_model {
            InputModel::Paper => {
                let mut past = Vector6::zeros();
                for (j, b) in beta.iter().enumerate().skip(1) {
                    if let Some(x) = self.inputs.get(j - 1) {
                        past += (h * b) * x;
                    }
                }
                (a1, past)
            }
            InputModel::ZeroOrderHold => (h, Vector6::zeros()),
        };

        // (18)–(19): g M⁻¹τ₁ = −g K_v ṽ − ν_r,n + ν_r,n+1 − Σ a_i Ĝ − P.
        let mut g_hat = psi.weighted_estimate(&self.u, &self.m_inv);
        if let Some((v, prev)) = &update {
            let mut inner = Vector6::zeros();
            let mut outer = Vector6::zeros();
            for (k, (vk, (pk, qk))) in v.iter().zip(prev.0.iter().zip(&psi.0)).enumerate() {
                let c = pk.dot(qk);
                if k < 13 {
                    inner += c * vk;
                } else {
                    outer += c * vk;
                }
            }
            g_hat += inner + self.m_inv * outer;
        }
        let tau1 = self.mass
            * ((-gain * (self.k_v * v_tilde) - nu_ref + nu_ref_next - g_hat - past) / gain);

        // (24)–(26) and τ₂ from (27)/(42).
        let contraction_v = v_tilde - gain * (self.k_v * v_tilde);
        let contraction_eta = eta_tilde - a1 * (self.k_p * eta_tilde);
        let quad = Quadratic {
            a: gain * gain,
            b: 2.0 * gain * contraction_v,
            c: eta_tilde_next.norm_squared() - contraction_eta.norm_squared(),
        };
        let discriminant = quad.discriminant();
        let noise = discriminant.abs()
            <= self.discriminant_tolerance * (quad.b.norm_squared() + 4.0 * quad.a * quad.c.abs());
        let t2 = choose_tau2(&quad, self.tau2_rule, &self.mass, &tau1);
        let commanded = tau1 + t2.tau2;
        let mut applied = commanded;
        let mut saturated = false;
        if let Some(limits) = &self.saturation {
            for i in 0..6 {
                let c = applied[i].clamp(-limits[i], limits[i]);
                saturated |= c != applied[i];
                applied[i] = c;
            }
        }
        if !applied.iter().all(|x| x.is_finite()) {
            return Err(ControlError::NonFiniteOutput {
                u_norm: u_norm(&self.u),
            });
        }
        let quad_forms = eta_tilde
            .dot(&(a1 * self.k_p * (a1 * self.k_p - 2.0 * Matrix6::identity()) * eta_tilde))
            + v_tilde
                .dot(&(gain * self.k_v * (gain * self.k_v - 2.0 * Matrix6::identity()) * v_tilde));
        let delta_q_predicted = quad.value(&t2.x) + quad_forms;

        // Commit.
        let minv_applied = self.m_inv * applied;
        self.inputs.push(minv_applied);
        self.regressors.push(new_regressors);
        self.h_hist.push(new_h);
        if let Some((v, prev)) = &update {
            for (uk, (vk, pk)) in self.u.iter_mut().zip(v.iter().zip(&prev.0)) {
                uk.ger(1.0, vk, pk, 1.0);
            }
        }
        self.pending = Some(Pending {
            psi,
            saturation_offset: gain * (self.m_inv * (applied - commanded)),
            predicted_v: contraction_v + gain * t2.x,
            q,
        });
        self.steps += 1;
        Ok(ControlOutput {
            tau: Tau::from_vector(applied),
            diagnostics: Diagnostics {
                eta_tilde,
                v_tilde,
                q,
                delta_q,
                delta_q_predicted,
                quadratic: quad,
                discriminant,
                discriminant_is_noise: noise,
                branch: t2.branch,
                tau1,
                tau2: t2.tau2,
                tau_norm: applied.norm(),
                saturated,
                u_norm: u_norm(&self.u),
                kappa,
                step_scale,
                prediction_error,
                effective_order: k_eff,
            },
        })
    }
}

fn u_norm(u: &[Matrix6; N_ADAPTIVE]) -> f64 {
    u.iter().map(|m| m.norm_squared()).sum::<f64>().sqrt()
}
