//! The Adams-Bashforth one-step-ahead prediction of the paper's eqs (6)–(10).
//!
//! With a_i = b_i = h β_{i−1} ([`AbCoefficients`]):
//!
//! $$ \nu_{n+1} = \nu_{t_n} + \sum_{i=1}^{s} a_i\, G_{t_{n-i+1}} \quad (6), \qquad
//!    \eta_{n+1} = \eta_{t_n} + \sum_{i=1}^{s} b_i\, H_{t_{n-i+1}} \quad (7), $$
//!
//! where G_{t_j} = ν̇ sampled at t_j with the input τ_j (8) and H_{t_j} = J(η_{t_j}) ν_{t_j} (9).
//! Splitting the input off, Ḡ = G − M⁻¹τ, gives (10):
//!
//! $$ \nu_{n+1} = \nu_{t_n} + a_1\big(\bar G_{t_n} + M^{-1}\tau_n\big)
//!    + \sum_{i=2}^{s} a_i\big(\bar G_{t_{n-i+1}} + M^{-1}\tau_{n-i+1}\big). $$
//!
//! **Typo in (10):** the printed (10) has `a₁Ḡ + M⁻¹τ_n`, without the factor a₁ on M⁻¹τ_n; (10)
//! must equal (6), which needs a₁ M⁻¹τ_n. Implemented with the factor.
//!
//! # Crediting a zero-order-held input ([`InputModel`])
//! Under a zero-order hold the true increment is ν_{t_{n+1}} − ν_{t_n} = ∫ Ḡ dt + h M⁻¹τ_n: only
//! τ_n acts over the period. (6) credits Σ a_i M⁻¹τ_{n−i+1} instead, which differs from h M⁻¹τ_n by
//! h Σ β_j (τ_n − τ_{n−j}) = O(h²) whenever τ changes — for s ≥ 2 the ν error of (6) is O(h²)
//! whatever s is. [`InputModel::ZeroOrderHold`] applies Adams-Bashforth to Ḡ only and credits the
//! input exactly, ν_{n+1} = ν_{t_n} + Σ a_i Ḡ_{t_{n−i+1}} + h M⁻¹τ_n, which keeps the order of the
//! method. For s = 1 the two coincide (a₁ = h).
//!
//! # Start-up
//! While fewer than s samples exist (the first s − 1 periods), the prediction uses the
//! Adams-Bashforth method of the order that the available samples allow (1, 2, …), the usual
//! self-starting procedure; [`AbModel::effective_order`] says which.

use crate::SampledError;
use crate::coefficients::{AbCoefficients, MAX_ORDER};
use crate::exact::check_step;
use crate::history::History;
use nalgebra::SVector;
use serde::{Deserialize, Serialize};
use vehicle_dynamics::{
    Eta, KinematicsError, Nu, Plant, State, Tau, TimeFunction, Vector6, VehicleModel, j_matrix,
};

/// How a zero-order-held input is credited in the ν prediction (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum InputModel {
    /// The paper's eq (6)/(10): Adams-Bashforth over G, past inputs included.
    #[default]
    Paper,
    /// Adams-Bashforth over Ḡ only, the held input credited as h M⁻¹τ_n.
    ZeroOrderHold,
}

/// h Σ_{j} β_j f_{n−j}: the Adams-Bashforth increment over the newest `beta.len()` samples of
/// `history` (newest first). Panics never: samples beyond the history are skipped.
pub fn ab_increment<const N: usize>(beta: &[f64], h: f64, history: &History<N>) -> SVector<f64, N> {
    let mut acc = SVector::<f64, N>::zeros();
    for (j, b) in beta.iter().enumerate() {
        if let Some(f) = history.get(j) {
            acc += *b * f;
        }
    }
    h * acc
}

/// One sample of the plant at t_n, without the input: η_{t_n}, ν_{t_n}, Ḡ_{t_n} and H_{t_n}.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateSample {
    /// η at t_n.
    pub eta: Eta,
    /// ν at t_n.
    pub nu: Nu,
    /// Ḡ_{t_n} = G_{t_n} − M⁻¹τ_n: the acceleration without the control input (eq 10).
    pub g_bar: Vector6,
    /// H_{t_n} = J(η_{t_n}) ν_{t_n} (eq 9).
    pub h: Vector6,
}

impl StateSample {
    /// Samples a plant: Ḡ from the plant's right-hand side with τ = 0 (disturbances included),
    /// H = J(η)ν (eq 9; the current ν_c is not part of the model).
    ///
    /// # Errors
    /// At the Euler singularity.
    pub fn of_plant<V, Tc, Vc>(
        plant: &Plant<V, Tc, Vc>,
        t: f64,
        x: &State,
    ) -> Result<Self, KinematicsError>
    where
        V: VehicleModel,
        Tc: TimeFunction,
        Vc: TimeFunction,
    {
        let d = plant.derivative(t, x, &Tau::zeros())?;
        Ok(Self {
            eta: x.eta,
            nu: x.nu,
            g_bar: d.fixed_rows::<6>(6).into_owned(),
            h: j_matrix(&x.eta)? * x.nu.as_vector(),
        })
    }
}

/// The one-step-ahead prediction (ν_{n+1}, η_{n+1}) of (6)–(7).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prediction {
    /// ν_{n+1} of (6)/(10).
    pub nu: Nu,
    /// η_{n+1} of (7).
    pub eta: Eta,
}

/// The Adams-Bashforth sampled-data model of order s with fixed-size histories.
///
/// Per period: [`AbModel::push_sample`] the sample at t_n, [`AbModel::predict`] with the
/// candidate M⁻¹τ_n, then [`AbModel::record_input`] the M⁻¹τ_n that was applied.
#[derive(Clone, Debug)]
pub struct AbModel {
    order: usize,
    h: f64,
    input: InputModel,
    // startup[k - 1] = β of order k, k = 1 … order.
    startup: [[f64; MAX_ORDER]; MAX_ORDER],
    g_bar: History<6>,
    h_hist: History<6>,
    inputs: History<6>,
    last: Option<(Eta, Nu)>,
}

impl AbModel {
    /// A model of order `s` with period `h`.
    ///
    /// # Errors
    /// [`SampledError::InvalidOrder`] or [`SampledError::InvalidStep`].
    pub fn new(s: usize, h: f64, input: InputModel) -> Result<Self, SampledError> {
        check_step(h)?;
        AbCoefficients::new(s)?;
        let mut startup = [[0.0; MAX_ORDER]; MAX_ORDER];
        for (k, row) in startup.iter_mut().enumerate().take(s) {
            let c = AbCoefficients::new(k + 1)?;
            row[..=k].copy_from_slice(c.beta());
        }
        Ok(Self {
            order: s,
            h,
            input,
            startup,
            g_bar: History::new(),
            h_hist: History::new(),
            inputs: History::new(),
            last: None,
        })
    }

    /// The order s.
    pub fn order(&self) -> usize {
        self.order
    }
    /// The period h.
    pub fn period(&self) -> f64 {
        self.h
    }
    /// How the input is credited.
    pub fn input_model(&self) -> InputModel {
        self.input
    }

    /// The order the next prediction uses: min(s, samples so far) (start-up, see module docs).
    pub fn effective_order(&self) -> usize {
        self.order.min(self.g_bar.len()).max(1)
    }

    /// β of the order the next prediction uses.
    pub fn current_beta(&self) -> &[f64] {
        let k = self.effective_order();
        &self.startup[k - 1][..k]
    }

    /// Adds the sample at t_n.
    pub fn push_sample(&mut self, sample: &StateSample) {
        self.g_bar.push(sample.g_bar);
        self.h_hist.push(sample.h);
        self.last = Some((sample.eta, sample.nu));
    }

    /// Records the M⁻¹τ_n applied over the period that starts at the newest sample.
    pub fn record_input(&mut self, minv_tau: &Vector6) {
        self.inputs.push(*minv_tau);
    }

    /// The Ḡ history, newest first.
    pub fn g_bar_history(&self) -> &History<6> {
        &self.g_bar
    }
    /// The M⁻¹τ history, newest first (τ_{n−1} first while τ_n is not recorded yet).
    pub fn input_history(&self) -> &History<6> {
        &self.inputs
    }
    /// The H history, newest first.
    pub fn h_history(&self) -> &History<6> {
        &self.h_hist
    }

    /// The part of the ν increment that does not depend on τ_n, and the gain of M⁻¹τ_n:
    /// ν_{n+1} = ν_{t_n} + `known` + `gain` · M⁻¹τ_n. For [`InputModel::Paper`], `known` =
    /// Σ a_i Ḡ_{t_{n−i+1}} + Σ_{i≥2} a_i M⁻¹τ_{n−i+1} and `gain` = a₁; for
    /// [`InputModel::ZeroOrderHold`], `known` = Σ a_i Ḡ_{t_{n−i+1}} and `gain` = h. This is the form
    /// (10) that the controller needs.
    pub fn nu_increment_parts(&self) -> (Vector6, f64) {
        let beta = self.current_beta();
        let mut known = ab_increment(beta, self.h, &self.g_bar);
        match self.input {
            InputModel::Paper => {
                // Inputs τ_{n−1}, τ_{n−2}, … carry β₁, β₂, …
                for (j, b) in beta.iter().enumerate().skip(1) {
                    if let Some(u) = self.inputs.get(j - 1) {
                        known += self.h * *b * u;
                    }
                }
                (known, self.h * beta[0])
            }
            InputModel::ZeroOrderHold => (known, self.h),
        }
    }

    /// The prediction (6)–(7) for a candidate M⁻¹τ_n, from the samples pushed so far (the newest
    /// is t_n; [`AbModel::record_input`] must not have been called for τ_n yet).
    ///
    /// # Errors
    /// [`SampledError::EmptyHistory`] before the first sample.
    pub fn predict(&self, minv_tau_n: &Vector6) -> Result<Prediction, SampledError> {
        let (eta, nu) = self.last.ok_or(SampledError::EmptyHistory)?;
        let (known, gain) = self.nu_increment_parts();
        let beta = self.current_beta();
        Ok(Prediction {
            nu: Nu::from_vector(nu.as_vector() + known + gain * minv_tau_n),
            eta: Eta::from_vector(eta.as_vector() + ab_increment(beta, self.h, &self.h_hist)),
        })
    }

    /// Forgets every sample.
    pub fn reset(&mut self) {
        self.g_bar.clear();
        self.h_hist.clear();
        self.inputs.clear();
        self.last = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prediction_is_exact_for_a_polynomial_right_hand_side_of_degree_s_minus_1() {
        // ẏ = p(t) with deg p = s − 1: AB-s integrates the interpolant, which is p itself.
        let h = 0.1;
        for s in 1..=MAX_ORDER {
            let c = AbCoefficients::new(s).expect("supported");
            // p(t) = Σ_k (k + 1)(−0.7)^k t^k, degree s − 1; P its antiderivative.
            let p = |t: f64| {
                (0..s)
                    .map(|k| (k as f64 + 1.0) * (-0.7f64).powi(k as i32) * t.powi(k as i32))
                    .sum::<f64>()
            };
            let big_p = |t: f64| {
                (0..s)
                    .map(|k| (-0.7f64).powi(k as i32) * t.powi(k as i32 + 1))
                    .sum::<f64>()
            };
            let t_n = 0.3 + (s as f64 - 1.0) * h;
            let mut hist = History::<1>::new();
            for j in (0..s).rev() {
                hist.push(SVector::<f64, 1>::new(p(t_n - j as f64 * h)));
            }
            let inc = ab_increment(c.beta(), h, &hist)[0];
            let exact = big_p(t_n + h) - big_p(t_n);
            let scale = exact.abs().max(1.0);
            assert!(
                (inc - exact).abs() < 1e-13 * scale * (s as f64),
                "s = {s}: {inc} vs {exact}"
            );
            // One degree more is not exact (the test can fail).
            if s < 6 {
                let q = |t: f64| t.powi(s as i32);
                let mut hq = History::<1>::new();
                for j in (0..s).rev() {
                    hq.push(SVector::<f64, 1>::new(q(t_n - j as f64 * h)));
                }
                let inc = ab_increment(c.beta(), h, &hq)[0];
                let exact =
                    ((t_n + h).powi(s as i32 + 1) - t_n.powi(s as i32 + 1)) / (s as f64 + 1.0);
                assert!(
                    (inc - exact).abs() > 1e-10,
                    "s = {s}: degree s must not be exact"
                );
            }
        }
    }

    #[test]
    fn start_up_uses_the_orders_the_samples_allow() {
        let mut m = AbModel::new(4, 0.1, InputModel::Paper).expect("valid");
        assert!(matches!(
            m.predict(&Vector6::zeros()),
            Err(SampledError::EmptyHistory)
        ));
        let sample = StateSample {
            eta: Eta::zeros(),
            nu: Nu::zeros(),
            g_bar: Vector6::repeat(1.0),
            h: Vector6::zeros(),
        };
        let mut orders = vec![];
        for _ in 0..6 {
            m.push_sample(&sample);
            orders.push(m.effective_order());
            assert_eq!(m.current_beta().len(), m.effective_order());
            // A constant Ḡ is integrated exactly at every order: Σβ = 1.
            let p = m.predict(&Vector6::zeros()).expect("has a sample");
            assert!((p.nu.as_vector() - Vector6::repeat(0.1)).amax() < 1e-15);
            m.record_input(&Vector6::zeros());
        }
        assert_eq!(orders, vec![1, 2, 3, 4, 4, 4]);
        m.reset();
        assert!(m.predict(&Vector6::zeros()).is_err());
    }

    #[test]
    fn split_form_10_equals_form_6_and_zoh_credits_only_the_held_input() {
        let h = 0.05;
        let mut paper = AbModel::new(3, h, InputModel::Paper).expect("valid");
        let mut zoh = AbModel::new(3, h, InputModel::ZeroOrderHold).expect("valid");
        let gbar = [
            Vector6::repeat(0.3),
            Vector6::repeat(-0.1),
            Vector6::repeat(0.7),
        ];
        let u = [
            Vector6::repeat(2.0),
            Vector6::repeat(5.0),
            Vector6::repeat(-1.0),
        ];
        for k in 0..3 {
            let s = StateSample {
                eta: Eta::zeros(),
                nu: Nu::zeros(),
                g_bar: gbar[k],
                h: Vector6::zeros(),
            };
            paper.push_sample(&s);
            zoh.push_sample(&s);
            if k < 2 {
                paper.record_input(&u[k]);
                zoh.record_input(&u[k]);
            }
        }
        let beta = AbCoefficients::new(3).expect("supported");
        let b = beta.beta();
        // (6): Σ a_i G_{n−i+1} with G = Ḡ + M⁻¹τ, newest (k = 2) first.
        let g = |k: usize| gbar[k] + u[k];
        let expected6 = h * (b[0] * g(2) + b[1] * g(1) + b[2] * g(0));
        let p = paper.predict(&u[2]).expect("ready");
        assert!((p.nu.as_vector() - expected6).amax() < 1e-15);
        let expected_zoh = h * (b[0] * gbar[2] + b[1] * gbar[1] + b[2] * gbar[0]) + h * u[2];
        let z = zoh.predict(&u[2]).expect("ready");
        assert!((z.nu.as_vector() - expected_zoh).amax() < 1e-15);
    }

    #[test]
    fn bad_parameters_are_refused() {
        for h in [0.0, -0.1, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                AbModel::new(1, h, InputModel::Paper),
                Err(SampledError::InvalidStep { .. })
            ));
        }
        assert!(matches!(
            AbModel::new(0, 0.1, InputModel::Paper),
            Err(SampledError::InvalidOrder { .. })
        ));
        assert!(matches!(
            AbModel::new(13, 0.1, InputModel::Paper),
            Err(SampledError::InvalidOrder { .. })
        ));
    }
}
