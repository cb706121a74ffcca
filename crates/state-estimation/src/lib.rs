//! # state-estimation
//!
//! State estimation in front of a vehicle's controller (beyond the paper Jordán & Bustamante's
//! digital speed-gradient controller implements; it is the `sg_adaptive::estimation` module of
//! that controller's crate, and serves any other controller as well): the controller's (13)–(28)
//! use η and ν directly, so measurement noise enters τ at once and the one-step-delayed gradient
//! amplifies it. A [`Filter`] turns sensor [`Reading`]s — noisy, at their own rates, with
//! dropouts, each channel timestamped — into the [`Measurement`] the controller is given.
//!
//! Honest like the controller: an estimator may use the period h, the sensors' noise levels,
//! J(η), and what the controller tells it ([`Knowledge`]): its own one-step prediction (the
//! speed-gradient controller's `Controller::predicted_state` of (7)/(10), from M, its current U
//! and the applied τ) or the body acceleration M⁻¹τ of the force it applied — never the plant's
//! parameters. This crate depends on `vehicle-kinematics` alone, so it cannot reach a plant.
//! Three kinds, all built by [`Filter::new`] from one [`EstimatorConfig`]:
//! - [`EstimatorKind::Kinematic`]: a constant-velocity prediction, η⁻ = η̂ + h J(η̂) ν̂, ν⁻ = ν̂;
//! - [`EstimatorKind::Model`]: the controller's prediction of (η, ν) at t_{n+1} (falls back to the
//!   kinematic one before the controller has one).
//!
//! - [`EstimatorKind::ForceInput`] ([`ForceInputFilter`]): the unknown acceleration as a third
//!   state per DOF, the applied force's M⁻¹τ as a known input.
//!
//! The first two are a constant-velocity Kalman filter per DOF in the earth frame, on the pair
//! (ηᵢ, wᵢ) with w = J(η)ν = η̇: the position-like channel is measured directly, the rate by
//! rotating the measured ν, wᵢ = (J(η̂)ν_measured)ᵢ, so that the velocity sensors also sharpen the
//! pose. The process noise is an unmodelled acceleration of σ_a per DOF over the period,
//! Q = σ_a² [[h⁴/4, h³/2], [h³/2, h²]]; each measurement is a scalar update when its channel has a
//! new sample (a rate update needs all three channels of its group, as a DVL or a gyro delivers
//! them). The DOF are treated as independent (2 × 2 covariances), which keeps a step at a few
//! hundred flops; the rotated rate noise is taken as isotropic within its group (exact for equal
//! σ on u, v, w; an approximation for the angular rates away from level).

#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]
// Without std, f64's sqrt, sin, cos … come from libm through this trait (unused with std, and
// in a no_std build where a feature-unified dependency enables nalgebra's std).
#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use nalgebra::ComplexField as _;
use serde::{Deserialize, Serialize};
use thiserror::Error;
use vehicle_kinematics::{Eta, KinematicsError, Nu, Vector6, j_inverse, j_matrix};

/// A measurement of the vehicle's state at t_n: what a controller is given (the estimate of a
/// filter, or the sensors' values themselves).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Measurement {
    /// Measured η.
    pub eta: Eta,
    /// Measured ν.
    pub nu: Nu,
}

/// One reading of the sensors at t_n: the latest value of each of the 12 channels (η, then ν),
/// which of them are new this period (a channel slower than the control rate, or a dropout, holds
/// its last value and is not fresh) and how old each value is (its timestamp: a sample taken at
/// s and read at t_n has the age t_n − s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reading {
    /// The latest η of the sensors.
    pub eta: Eta,
    /// The latest ν of the sensors.
    pub nu: Nu,
    /// `fresh[i]`: channel i (0–5 η, 6–11 ν) has a new sample at t_n.
    pub fresh: [bool; 12],
    /// `age[i]` ≥ 0: t_n minus the instant channel i's value was taken (s). The filters
    /// ([`Estimator`], [`ForceInputFilter`]) compare a fresh value with their estimate of that
    /// instant, not of t_n.
    pub age: [f64; 12],
}

impl Reading {
    /// Every channel fresh and taken at t_n (a sensor at the control rate, no latency).
    pub fn all_fresh(eta: Eta, nu: Nu) -> Self {
        Self {
            eta,
            nu,
            fresh: [true; 12],
            age: [0.0; 12],
        }
    }

    /// A reading from timestamps: channel i's value was taken at `taken[i]`, the reading is made
    /// at `now` (the same clock).
    ///
    /// # Errors
    /// [`EstimatorError::Timestamp`] for a non-finite timestamp or one after `now`.
    pub fn stamped(
        eta: Eta,
        nu: Nu,
        fresh: [bool; 12],
        taken: &[f64; 12],
        now: f64,
    ) -> Result<Self, EstimatorError> {
        let mut age = [0.0; 12];
        for (a, s) in age.iter_mut().zip(taken) {
            *a = now - s;
        }
        let r = Self {
            eta,
            nu,
            fresh,
            age,
        };
        r.check_ages()?;
        Ok(r)
    }

    /// Every age finite and ≥ 0.
    fn check_ages(&self) -> Result<(), EstimatorError> {
        match self
            .age
            .iter()
            .enumerate()
            .find(|(_, a)| !(a.is_finite() && **a >= 0.0))
        {
            Some((channel, &age)) => Err(EstimatorError::Timestamp { channel, age }),
            None => Ok(()),
        }
    }

    /// The age of the rate group that starts at channel `first` (6: u, v, w; 9: p, q, r): the
    /// oldest of its three values.
    fn group_age(&self, first: usize) -> f64 {
        self.age[first..first + 3]
            .iter()
            .copied()
            .fold(0.0, f64::max)
    }
}

/// Which prediction the filter uses between samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum EstimatorKind {
    /// Constant velocity: η⁻ = η̂ + h J(η̂) ν̂, ν⁻ = ν̂.
    #[default]
    Kinematic,
    /// The controller's own one-step prediction (7)/(10) with M, U and the applied τ.
    Model,
    /// A third state per DOF, the unknown acceleration, beside the known one of the applied
    /// force, M⁻¹τ: [`ForceInputFilter`] ([`Estimator::new`] refuses this kind; [`Filter::new`]
    /// builds it).
    ForceInput,
}

/// An estimator's configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorConfig {
    /// The prediction.
    pub kind: EstimatorKind,
    /// The sensors' white-noise σ per channel: η (m, rad) then ν (m/s, rad/s).
    pub measurement_sigma: [f64; 12],
    /// σ_a of the unmodelled acceleration per DOF (m/s², rad/s²): the process noise, the
    /// filter's tuning (smaller trusts the prediction more).
    pub acceleration_sigma: [f64; 6],
    /// The readings are one period old (a computation delay): the filter estimates the state at
    /// the reading's time and hands the controller its one-period prediction to t_n — the
    /// constant-velocity one, or for [`EstimatorKind::Model`] the controller's own prediction
    /// corrected by how far the filter moved the previous output.
    #[serde(default)]
    pub delayed: bool,
    /// [`EstimatorKind::ForceInput`] only: the random walk of the unknown acceleration per DOF
    /// (σ per √s; None: [`DEFAULT_BIAS_WALK`]).
    #[serde(default)]
    pub bias_walk: Option<[f64; 6]>,
}

/// The default random walk of the force-input filter's unknown acceleration (σ per √s, per DOF).
pub const DEFAULT_BIAS_WALK: [f64; 6] = [0.05; 6];

/// Why an estimator could not be built or stepped.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum EstimatorError {
    /// A σ that is negative or not finite.
    #[error("estimator: {field}[{index}] must be finite and ≥ 0, got {value}")]
    Sigma {
        /// `measurement_sigma` or `acceleration_sigma`.
        field: &'static str,
        /// The channel.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A DOF with neither measurement nor process noise has no defined gain.
    #[error(
        "estimator: DOF {index} has measurement σ = acceleration σ = 0; give it an acceleration σ > 0"
    )]
    Degenerate {
        /// The channel.
        index: usize,
    },
    /// The period is not finite and > 0.
    #[error("estimator: the period must be finite and > 0, got {0}")]
    Period(f64),
    /// [`EstimatorKind::ForceInput`] given to [`Estimator::new`].
    #[error("estimator: the ForceInput kind is the ForceInputFilter, not an Estimator")]
    Kind,
    /// A non-finite reading.
    #[error("estimator: non-finite reading")]
    NonFinite,
    /// A channel's age that is negative or not finite (a timestamp after the reading's instant).
    #[error(
        "estimator: channel {channel}'s age must be finite and ≥ 0, got {age} s (a timestamp after the reading, or not finite)"
    )]
    Timestamp {
        /// The channel (0–5 η, 6–11 ν).
        channel: usize,
        /// The age (s).
        age: f64,
    },
    /// J(η̂) could not be formed.
    #[error("estimator: {0}")]
    Kinematics(#[from] KinematicsError),
}

/// A constant-velocity Kalman filter per DOF (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct Estimator {
    kind: EstimatorKind,
    h: f64,
    // Measurement variances: ηᵢ, and wᵢ (the mean of the group's ν variances).
    r_pos: [f64; 6],
    r_rate: [f64; 6],
    // Q entries per DOF.
    q: [(f64, f64, f64); 6],
    // The estimate (η̂ᵢ, ŵᵢ) and its covariance (a, b, c) = [[a, b], [b, c]].
    pos: [f64; 6],
    rate: [f64; 6],
    cov: [(f64, f64, f64); 6],
    started: bool,
    delayed: bool,
    // The last output (η, w) handed to the controller, for the delay correction.
    last_output: ([f64; 6], [f64; 6]),
}

/// Wraps an angle difference to (−π, π].
fn wrap(a: f64) -> f64 {
    let two_pi = 2.0 * core::f64::consts::PI;
    let mut d = a % two_pi;
    if d > core::f64::consts::PI {
        d -= two_pi;
    } else if d <= -core::f64::consts::PI {
        d += two_pi;
    }
    d
}

/// One scalar Kalman update of (x, y) with covariance (a, b, c), measuring the first (`first`)
/// or the second component with variance r and innovation e.
fn scalar_update(x: &mut f64, y: &mut f64, cov: &mut (f64, f64, f64), first: bool, r: f64, e: f64) {
    let (a, b, c) = *cov;
    let s = if first { a } else { c } + r;
    if s <= 1e-300 {
        // Nothing uncertain left in this component (an exact sensor): take the measurement.
        if first {
            *x += e;
        } else {
            *y += e;
        }
        return;
    }
    let (k1, k2) = if first {
        (a / s, b / s)
    } else {
        (b / s, c / s)
    };
    *x += k1 * e;
    *y += k2 * e;
    // P ← (I − K H) P.
    *cov = if first {
        (a - k1 * a, b - k1 * b, c - k2 * b)
    } else {
        (a - k1 * b, b - k1 * c, c - k2 * c)
    };
}

/// One scalar Kalman update of (x, y) with covariance (a, b, c) by a measurement
/// H = [1, k] with variance r and innovation e (a pose value of age a: k = −a).
fn aged_update(x: &mut f64, y: &mut f64, cov: &mut (f64, f64, f64), k: f64, r: f64, e: f64) {
    let (a, b, c) = *cov;
    // P Hᵀ and H P Hᵀ + r.
    let (ph1, ph2) = (a + k * b, b + k * c);
    let s = ph1 + k * ph2 + r;
    if s <= 1e-300 {
        *x += e;
        return;
    }
    let (k1, k2) = (ph1 / s, ph2 / s);
    *x += k1 * e;
    *y += k2 * e;
    // P ← P − K (H P) with H P = (P Hᵀ)ᵀ.
    *cov = (a - k1 * ph1, b - k1 * ph2, c - k2 * ph2);
}

/// A filter's state after the prediction step: the pose, its rate and, per DOF, the covariance
/// (P_pp, P_pw, P_ww).
type Predicted = ([f64; 6], [f64; 6], [(f64, f64, f64); 6]);

impl Estimator {
    /// An estimator for a controller of period `h`.
    ///
    /// # Errors
    /// [`EstimatorError`] for a negative or non-finite σ, a DOF with both σ zero, or a bad h.
    pub fn new(config: &EstimatorConfig, h: f64) -> Result<Self, EstimatorError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(EstimatorError::Period(h));
        }
        if config.kind == EstimatorKind::ForceInput {
            return Err(EstimatorError::Kind);
        }
        let bad = |v: &[f64]| {
            v.iter()
                .enumerate()
                .find(|(_, x)| !(x.is_finite() && **x >= 0.0))
                .map(|(i, x)| (i, *x))
        };
        if let Some((index, value)) = bad(&config.measurement_sigma) {
            return Err(EstimatorError::Sigma {
                field: "measurement_sigma",
                index,
                value,
            });
        }
        if let Some((index, value)) = bad(&config.acceleration_sigma) {
            return Err(EstimatorError::Sigma {
                field: "acceleration_sigma",
                index,
                value,
            });
        }
        let m = &config.measurement_sigma;
        if let Some(index) = (0..6).find(|&i| m[i] == 0.0 && config.acceleration_sigma[i] == 0.0) {
            return Err(EstimatorError::Degenerate { index });
        }
        let group = |k: usize| (m[6 + k].powi(2) + m[7 + k].powi(2) + m[8 + k].powi(2)) / 3.0;
        let (lin, ang) = (group(0), group(3));
        Ok(Self {
            kind: config.kind,
            h,
            r_pos: core::array::from_fn(|i| m[i] * m[i]),
            r_rate: core::array::from_fn(|i| if i < 3 { lin } else { ang }),
            q: config.acceleration_sigma.map(|sa| {
                let v = sa * sa;
                (v * h.powi(4) / 4.0, v * h.powi(3) / 2.0, v * h * h)
            }),
            pos: [0.0; 6],
            rate: [0.0; 6],
            cov: [(0.0, 0.0, 0.0); 6],
            started: false,
            delayed: config.delayed,
            last_output: ([0.0; 6], [0.0; 6]),
        })
    }

    /// The kind of prediction.
    pub fn kind(&self) -> EstimatorKind {
        self.kind
    }

    /// The variance of each DOF's pose estimate η̂ᵢ after the last step.
    pub fn pose_variances(&self) -> [f64; 6] {
        self.cov.map(|(a, _, _)| a)
    }

    /// Forgets the estimate (the next reading starts it again).
    pub fn reset(&mut self) {
        self.started = false;
    }

    /// One period: predict from the last estimate (or take `prediction`, the controller's
    /// (η, ν) at this t_n made one period ago, for [`EstimatorKind::Model`]), then correct with
    /// the reading's fresh channels.
    ///
    /// # Errors
    /// [`EstimatorError::NonFinite`] for a non-finite reading, [`EstimatorError::Kinematics`] at
    /// the Euler singularity; the estimate is then unchanged.
    pub fn estimate(
        &mut self,
        reading: &Reading,
        prediction: Option<(Eta, Nu)>,
    ) -> Result<Measurement, EstimatorError> {
        if !(reading.eta.is_finite() && reading.nu.is_finite()) {
            return Err(EstimatorError::NonFinite);
        }
        reading.check_ages()?;
        if !self.started {
            return self.start(reading);
        }
        let (mut pos, mut rate, mut cov) = self.predict(prediction)?;
        self.correct(reading, &mut pos, &mut rate, &mut cov)?;
        if !(pos.iter().chain(&rate).all(|v| v.is_finite())) {
            return Err(EstimatorError::NonFinite);
        }
        let before = (self.pos, self.rate, self.cov, self.last_output);
        (self.pos, self.rate, self.cov) = (pos, rate, cov);
        if self.delayed {
            let (op, or) = self.at_next_sample(&pos, &rate, prediction)?;
            self.last_output = (op, or);
            return Self::to_measurement(&op, &or).inspect_err(|_| {
                (self.pos, self.rate, self.cov, self.last_output) = before;
            });
        }
        self.measurement().inspect_err(|_| {
            (self.pos, self.rate, self.cov, self.last_output) = before;
        })
    }

    /// The first reading starts the estimate: the pose and its rate J(η)ν as read, each with
    /// its measurement variance.
    fn start(&mut self, reading: &Reading) -> Result<Measurement, EstimatorError> {
        let w = j_matrix(&reading.eta)? * reading.nu.as_vector();
        for i in 0..6 {
            self.pos[i] = reading.eta.as_vector()[i];
            self.rate[i] = w[i];
            self.cov[i] = (self.r_pos[i], 0.0, self.r_rate[i]);
        }
        self.started = true;
        self.last_output = (self.pos, self.rate);
        self.measurement()
    }

    /// The prediction step: the pose, its rate and their covariances one period on.
    fn predict(&self, prediction: Option<(Eta, Nu)>) -> Result<Predicted, EstimatorError> {
        // Predict (to the reading's time; with a delay the controller's prediction is for t_n,
        // one period later, so the filter itself predicts with constant velocity).
        let (mut pos, mut rate) = (self.pos, self.rate);
        match (self.kind, prediction) {
            (EstimatorKind::Model, Some((eta, nu))) if !self.delayed => {
                let w = j_matrix(&eta)? * nu.as_vector();
                for i in 0..6 {
                    pos[i] = eta.as_vector()[i];
                    rate[i] = w[i];
                }
            }
            _ => {
                for i in 0..6 {
                    pos[i] += self.h * rate[i];
                }
            }
        }
        let h = self.h;
        let mut cov = self.cov;
        for (i, (a, b, c)) in cov.iter_mut().enumerate() {
            let (qa, qb, qc) = self.q[i];
            // F P Fᵀ + Q with F = [[1, h], [0, 1]].
            let (a0, b0, c0) = (*a, *b, *c);
            *a = a0 + 2.0 * h * b0 + h * h * c0 + qa;
            *b = b0 + h * c0 + qb;
            *c = c0 + qc;
        }
        Ok((pos, rate, cov))
    }

    /// The correction step with the reading's fresh channels: the pose channels (each at its
    /// age), then the rates rotated at the corrected pose.
    fn correct(
        &self,
        reading: &Reading,
        pos: &mut [f64; 6],
        rate: &mut [f64; 6],
        cov: &mut [(f64, f64, f64); 6],
    ) -> Result<(), EstimatorError> {
        // Correct with the pose channels, then the rates rotated at the corrected pose.
        let z = reading.eta.as_vector();
        for i in 0..6 {
            if reading.fresh[i] {
                // A value of age a measures η(t_n − a) = η − a w under the constant-velocity
                // model: H = [1, −a].
                let age = reading.age[i];
                let predicted = pos[i] - age * rate[i];
                let e = if i >= 3 {
                    wrap(z[i] - predicted)
                } else {
                    z[i] - predicted
                };
                if age == 0.0 {
                    scalar_update(
                        &mut pos[i],
                        &mut rate[i],
                        &mut cov[i],
                        true,
                        self.r_pos[i],
                        e,
                    );
                } else {
                    aged_update(
                        &mut pos[i],
                        &mut rate[i],
                        &mut cov[i],
                        -age,
                        self.r_pos[i],
                        e,
                    );
                }
            }
        }
        let lin_fresh = reading.fresh[6..9].iter().all(|f| *f);
        let ang_fresh = reading.fresh[9..12].iter().all(|f| *f);
        if lin_fresh || ang_fresh {
            let eta = Eta::from_vector(Vector6::from_column_slice(&pos[..]));
            let w = j_matrix(&eta)? * reading.nu.as_vector();
            for i in 0..6 {
                if (i < 3 && lin_fresh) || (i >= 3 && ang_fresh) {
                    let e = w[i] - rate[i];
                    scalar_update(
                        &mut pos[i],
                        &mut rate[i],
                        &mut cov[i],
                        false,
                        self.r_rate[i],
                        e,
                    );
                }
            }
        }
        Ok(())
    }

    /// Hand the controller the state at t_n: one period beyond the reading's time.
    fn at_next_sample(
        &self,
        pos: &[f64; 6],
        rate: &[f64; 6],
        prediction: Option<(Eta, Nu)>,
    ) -> Result<([f64; 6], [f64; 6]), EstimatorError> {
        let (mut op, mut or) = (*pos, *rate);
        match (self.kind, prediction) {
            (EstimatorKind::Model, Some((eta, nu))) => {
                let w = j_matrix(&eta)? * nu.as_vector();
                let (lp, lr) = self.last_output;
                for i in 0..6 {
                    // The controller predicted from its last input; shift by the correction.
                    let (dp, dr) = (pos[i] - lp[i], rate[i] - lr[i]);
                    op[i] = eta.as_vector()[i] + dp + self.h * dr;
                    or[i] = w[i] + dr;
                }
            }
            _ => {
                for i in 0..6 {
                    op[i] += self.h * rate[i];
                }
            }
        }
        Ok((op, or))
    }

    /// η̂ and ν̂ = J(η̂)⁻¹ ŵ.
    fn measurement(&self) -> Result<Measurement, EstimatorError> {
        Self::to_measurement(&self.pos, &self.rate)
    }

    fn to_measurement(pos: &[f64; 6], rate: &[f64; 6]) -> Result<Measurement, EstimatorError> {
        let eta = Eta::from_vector(Vector6::from_column_slice(pos));
        let nu = j_inverse(&eta)? * Vector6::from_column_slice(rate);
        Ok(Measurement {
            eta,
            nu: Nu::from_vector(nu),
        })
    }
}

/// What the controller tells its filter each period (the only model knowledge a filter gets).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Knowledge {
    /// The controller's prediction of (η, ν) at this t_n, made one period ago
    /// ([`EstimatorKind::Model`]; the speed-gradient controller's `predicted_state`).
    pub prediction: Option<(Eta, Nu)>,
    /// The body acceleration M⁻¹τ of the force applied over the last period
    /// ([`EstimatorKind::ForceInput`]; the speed-gradient controller's `last_input_acceleration`).
    pub input_acceleration: Option<Vector6>,
}

/// Any estimator of this crate, built from one [`EstimatorConfig`]: a constant-velocity filter
/// ([`EstimatorKind::Kinematic`], [`EstimatorKind::Model`]: [`Estimator`]) or the force-input
/// filter ([`EstimatorKind::ForceInput`]: [`ForceInputFilter`]).
///
/// ```
/// use state_estimation::{EstimatorConfig, EstimatorKind, Filter, Knowledge, Reading};
/// use vehicle_kinematics::{Eta, Nu};
///
/// // A vehicle holding still at 5 m depth, sensed with 1 cm / 1 cm/s noise at 10 Hz.
/// let config = EstimatorConfig {
///     kind: EstimatorKind::ForceInput,
///     measurement_sigma: [0.01; 12],
///     acceleration_sigma: [0.1; 6],
///     delayed: false,
///     bias_walk: None,
/// };
/// let mut filter = Filter::new(&config, 0.1)?;
/// let truth = Eta::new(0.0, 0.0, 5.0, 0.0, 0.0, 0.0);
/// let mut estimate = None;
/// for n in 0..100 {
///     // The readings wobble ±1 cm around the truth; the estimate settles closer than that.
///     let wobble = if n % 2 == 0 { 0.01 } else { -0.01 };
///     let eta = Eta::new(wobble, -wobble, 5.0 + wobble, 0.0, 0.0, 0.0);
///     let reading = Reading::all_fresh(eta, Nu::zeros());
///     let known = Knowledge { input_acceleration: Some(Default::default()), ..Default::default() };
///     estimate = Some(filter.estimate(&reading, &known)?);
/// }
/// let e = estimate.expect("estimated");
/// assert!((e.eta.as_vector() - truth.as_vector()).norm() < 0.01);
/// # Ok::<(), state_estimation::EstimatorError>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub enum Filter {
    /// A constant-velocity Kalman filter (kinematic or model prediction).
    ConstantVelocity(Estimator),
    /// The force-input filter.
    ForceInput(ForceInputFilter),
}

impl Filter {
    /// The filter of `config.kind` at period `h`.
    ///
    /// # Errors
    /// [`EstimatorError`] for a negative or non-finite σ or a bad period.
    pub fn new(config: &EstimatorConfig, h: f64) -> Result<Self, EstimatorError> {
        match config.kind {
            EstimatorKind::ForceInput => ForceInputFilter::new(
                &config.measurement_sigma,
                &config.acceleration_sigma,
                &config.bias_walk.unwrap_or(DEFAULT_BIAS_WALK),
                h,
            )
            .map(Self::ForceInput),
            EstimatorKind::Kinematic | EstimatorKind::Model => {
                Estimator::new(config, h).map(Self::ConstantVelocity)
            }
        }
    }

    /// Its kind.
    pub fn kind(&self) -> EstimatorKind {
        match self {
            Self::ConstantVelocity(f) => f.kind(),
            Self::ForceInput(_) => EstimatorKind::ForceInput,
        }
    }

    /// The variance of each DOF's pose estimate η̂ᵢ after the last step (the filter's own
    /// covariance: what its model says the estimation error is).
    pub fn pose_variances(&self) -> [f64; 6] {
        match self {
            Self::ConstantVelocity(f) => f.pose_variances(),
            Self::ForceInput(f) => f.pose_variances(),
        }
    }

    /// One period: the reading into the estimate, with what the controller knows (each kind
    /// uses its own part of `known`, and falls back to its kinematic prediction without it).
    ///
    /// # Errors
    /// As [`Estimator::estimate`] and [`ForceInputFilter::estimate`]; the estimate is then
    /// unchanged.
    pub fn estimate(
        &mut self,
        reading: &Reading,
        known: &Knowledge,
    ) -> Result<Measurement, EstimatorError> {
        match self {
            Self::ConstantVelocity(f) => f.estimate(reading, known.prediction),
            Self::ForceInput(f) => f.estimate(reading, known.input_acceleration),
        }
    }
}

/// The README's examples, compiled and run as doctests (so the published README cannot rot).
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angle_innovations_wrap() {
        assert!((wrap(2.0 * core::f64::consts::PI + 0.1) - 0.1).abs() < 1e-12);
        assert!((wrap(-3.2) - (-3.2 + 2.0 * core::f64::consts::PI)).abs() < 1e-12);
    }
}

/// A Kalman filter per DOF on (ηᵢ, wᵢ, dᵢ) with the control force as a known input: the earth-frame
/// acceleration is (J(η) M⁻¹τ)ᵢ + dᵢ, where M⁻¹τ of the last period is known to the controller
/// (its input history) and dᵢ — the unknown Coriolis, damping and restoring accelerations — is a
/// random walk. Honest: it uses M (through the controller's M⁻¹τ) and never the plant.
#[derive(Clone, Debug, PartialEq)]
pub struct ForceInputFilter {
    h: f64,
    r_pos: [f64; 6],
    r_rate: [f64; 6],
    accel_var: [f64; 6],
    bias_var: [f64; 6],
    x: [[f64; 3]; 6],
    p: [[[f64; 3]; 3]; 6],
    started: bool,
}

impl ForceInputFilter {
    /// A filter for period `h`: the sensors' σ (η then ν), the white acceleration σ_a beyond the
    /// known input, and the random walk of the unknown acceleration (σ per √s).
    ///
    /// # Errors
    /// [`EstimatorError`] for a negative or non-finite σ or a bad h.
    pub fn new(
        measurement_sigma: &[f64; 12],
        acceleration_sigma: &[f64; 6],
        bias_walk: &[f64; 6],
        h: f64,
    ) -> Result<Self, EstimatorError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(EstimatorError::Period(h));
        }
        for (field, v) in [
            ("measurement_sigma", &measurement_sigma[..]),
            ("acceleration_sigma", &acceleration_sigma[..]),
            ("bias_walk", &bias_walk[..]),
        ] {
            if let Some((index, &value)) = v
                .iter()
                .enumerate()
                .find(|(_, x)| !(x.is_finite() && **x >= 0.0))
            {
                return Err(EstimatorError::Sigma {
                    field,
                    index,
                    value,
                });
            }
        }
        let m = measurement_sigma;
        let group = |k: usize| (m[6 + k].powi(2) + m[7 + k].powi(2) + m[8 + k].powi(2)) / 3.0;
        let (lin, ang) = (group(0), group(3));
        Ok(Self {
            h,
            r_pos: core::array::from_fn(|i| m[i] * m[i]),
            r_rate: core::array::from_fn(|i| if i < 3 { lin } else { ang }),
            accel_var: acceleration_sigma.map(|s| s * s),
            bias_var: bias_walk.map(|s| s * s * h),
            x: [[0.0; 3]; 6],
            p: [[[0.0; 3]; 3]; 6],
            started: false,
        })
    }

    /// The variance of each DOF's pose estimate η̂ᵢ after the last step.
    pub fn pose_variances(&self) -> [f64; 6] {
        core::array::from_fn(|i| self.p[i][0][0])
    }

    /// The first reading starts the estimate: the pose and its rate as read, no disturbance,
    /// each with its measurement variance (the disturbance's: 1).
    fn start(&mut self, reading: &Reading) -> Result<Measurement, EstimatorError> {
        let w = j_matrix(&reading.eta)? * reading.nu.as_vector();
        for i in 0..6 {
            self.x[i] = [reading.eta.as_vector()[i], w[i], 0.0];
            self.p[i] = [
                [self.r_pos[i], 0.0, 0.0],
                [0.0, self.r_rate[i], 0.0],
                [0.0, 0.0, 1.0],
            ];
        }
        self.started = true;
        self.output()
    }

    /// The prediction step with the known body acceleration `u` (rotated to the earth frame):
    /// the state and its covariance one period on.
    fn predict(&self, u: &Vector6) -> ([[f64; 3]; 6], [[[f64; 3]; 3]; 6]) {
        let h = self.h;
        let (mut x, mut p) = (self.x, self.p);
        let g = [h * h / 2.0, h, 0.0];
        for i in 0..6 {
            let [pp, w, d] = x[i];
            let a = u[i] + d;
            x[i] = [pp + h * w + 0.5 * h * h * a, w + h * a, d];
            // F P Fᵀ + Q, F = [[1, h, h²/2], [0, 1, h], [0, 0, 1]].
            let f = [[1.0, h, 0.5 * h * h], [0.0, 1.0, h], [0.0, 0.0, 1.0]];
            let mut fp = [[0.0; 3]; 3];
            for r in 0..3 {
                for c in 0..3 {
                    fp[r][c] = (0..3).map(|k| f[r][k] * p[i][k][c]).sum();
                }
            }
            for r in 0..3 {
                for c in 0..3 {
                    p[i][r][c] = (0..3).map(|k| fp[r][k] * f[c][k]).sum::<f64>()
                        + self.accel_var[i] * g[r] * g[c];
                }
            }
            p[i][2][2] += self.bias_var[i];
        }
        (x, p)
    }

    /// One period: predict with the known body acceleration `input` = M⁻¹τ of the last period
    /// (None: zero), correct with the fresh channels.
    ///
    /// # Errors
    /// As [`Estimator::estimate`].
    pub fn estimate(
        &mut self,
        reading: &Reading,
        input: Option<Vector6>,
    ) -> Result<Measurement, EstimatorError> {
        if !(reading.eta.is_finite() && reading.nu.is_finite()) {
            return Err(EstimatorError::NonFinite);
        }
        reading.check_ages()?;
        if !self.started {
            return self.start(reading);
        }
        let eta = Eta::from_vector(Vector6::from(core::array::from_fn::<f64, 6, _>(|i| {
            self.x[i][0]
        })));
        let u = input.map_or(Ok(Vector6::zeros()), |a| j_matrix(&eta).map(|j| j * a))?;
        let (mut x, mut p) = self.predict(&u);
        let z = reading.eta.as_vector();
        for i in 0..6 {
            if reading.fresh[i] {
                let age = reading.age[i];
                let [pp, w, d] = x[i];
                let predicted = if age == 0.0 {
                    pp
                } else {
                    pp - age * w + 0.5 * age * age * (u[i] + d)
                };
                let e = if i >= 3 {
                    wrap(z[i] - predicted)
                } else {
                    z[i] - predicted
                };
                if age == 0.0 {
                    update3(&mut x[i], &mut p[i], 0, self.r_pos[i], e);
                } else {
                    aged_update3(
                        &mut x[i],
                        &mut p[i],
                        [1.0, -age, 0.5 * age * age],
                        self.r_pos[i],
                        e,
                    );
                }
            }
        }
        let lin_fresh = reading.fresh[6..9].iter().all(|f| *f);
        let ang_fresh = reading.fresh[9..12].iter().all(|f| *f);
        if lin_fresh || ang_fresh {
            let eta = Eta::from_vector(Vector6::from(core::array::from_fn::<f64, 6, _>(|i| {
                x[i][0]
            })));
            let w = j_matrix(&eta)? * reading.nu.as_vector();
            let (lin_age, ang_age) = (reading.group_age(6), reading.group_age(9));
            for i in 0..6 {
                if (i < 3 && lin_fresh) || (i >= 3 && ang_fresh) {
                    let age = if i < 3 { lin_age } else { ang_age };
                    if age == 0.0 {
                        let e = w[i] - x[i][1];
                        update3(&mut x[i], &mut p[i], 1, self.r_rate[i], e);
                    } else {
                        let e = w[i] - (x[i][1] - age * (u[i] + x[i][2]));
                        aged_update3(&mut x[i], &mut p[i], [0.0, 1.0, -age], self.r_rate[i], e);
                    }
                }
            }
        }
        if !x.iter().flatten().all(|v| v.is_finite()) {
            return Err(EstimatorError::NonFinite);
        }
        let before = (self.x, self.p);
        (self.x, self.p) = (x, p);
        self.output().inspect_err(|_| (self.x, self.p) = before)
    }

    fn output(&self) -> Result<Measurement, EstimatorError> {
        let pos: [f64; 6] = core::array::from_fn(|i| self.x[i][0]);
        let rate: [f64; 6] = core::array::from_fn(|i| self.x[i][1]);
        Estimator::to_measurement(&pos, &rate)
    }
}

/// The Kalman update of a three-state DOF with the direct measurement of state `k` (variance
/// `r`, innovation `e`).
fn update3(x: &mut [f64; 3], p: &mut [[f64; 3]; 3], k: usize, r: f64, e: f64) {
    let s = p[k][k] + r;
    if s <= 1e-300 || r == 0.0 {
        // An exact sensor: take the measurement, keep the rest of the state.
        x[k] += e;
        p[k] = [0.0; 3];
        for row in p.iter_mut() {
            row[k] = 0.0;
        }
        return;
    }
    let gain: [f64; 3] = core::array::from_fn(|j| p[j][k] / s);
    for j in 0..3 {
        x[j] += gain[j] * e;
    }
    let row = p[k];
    for a in 0..3 {
        for b in 0..3 {
            p[a][b] -= gain[a] * row[b];
        }
    }
}

/// The Kalman update of a three-state DOF with the measurement row `hv`: a value of age a
/// measures the state at t_n − a; with the acceleration u + d held, η(t_n − a) = η − a w +
/// a²/2 (u + d) and w(t_n − a) = w − a (u + d).
fn aged_update3(x: &mut [f64; 3], p: &mut [[f64; 3]; 3], hv: [f64; 3], r: f64, e: f64) {
    let ph: [f64; 3] = core::array::from_fn(|j| (0..3).map(|k| p[j][k] * hv[k]).sum());
    let s = (0..3).map(|k| hv[k] * ph[k]).sum::<f64>() + r;
    if s <= 1e-300 {
        return;
    }
    let gain: [f64; 3] = core::array::from_fn(|j| ph[j] / s);
    for j in 0..3 {
        x[j] += gain[j] * e;
    }
    for a in 0..3 {
        for b in 0..3 {
            p[a][b] -= gain[a] * ph[b];
        }
    }
}
