//! Controller configuration (RON) and its validation against the paper's stability conditions
//! (38)–(39).
//!
//! ```ron
//! (
//!     order: 1,                 // s, the Adams-Bashforth order
//!     period: 0.1,              // h (s)
//!     k_p: Scalar(5.0),         // K_p of (14): Scalar, Diagonal((…6…)) or Full(((…), …))
//!     k_v: Scalar(10.0),        // K_v of (18)
//!     gamma: Grouped(           // Γ_i of (28), per group of U_i or PerMatrix([…15…])
//!         coriolis: Scalar(200.0),          // Γ₁ … Γ₆
//!         linear_damping: Scalar(200.0),    // Γ₇
//!         quadratic_damping: Scalar(200.0), // Γ₈ … Γ₁₃
//!         restoring: MassScaled(20.0),     // Γ₁₄, Γ₁₅ = γ M Mᵀ
//!     ),
//! )
//! ```
//!
//! Every other field has a default: `input_model: ZeroOrderHold` (the same as the paper's for s = 1), `tau2: MinNormTau2`,
//! `step_bound: 1.0`, `saturation: None`, `initial_estimates: None` (all U_i = 0),
//! `discriminant_tolerance: 1e-9`, `robust: (leakage: 0.0, dead_zone: 0.0, projection: None)`
//! ([`Robust`]), `coriolis: Adapted` ([`CoriolisModel`]; `FromMass` computes C(ν) from M and
//! adapts only D and g).

use ab_model::{AbCoefficients, InputModel};
use alloc::string::{String, ToString};
use alloc::vec::Vec;
use alloc::{format, vec};
use core::fmt;
use serde::{Deserialize, Serialize};
#[cfg(feature = "std")]
use std::path::Path;
use thiserror::Error;
use vehicle_kinematics::{Matrix6, Matrix6Spec, Vector6};

use crate::N_ADAPTIVE;
use crate::quadratic::Tau2Rule;

/// A gain matrix in a configuration file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[allow(
    clippy::large_enum_variant,
    reason = "a configuration value, read once"
)]
pub enum Gain {
    /// γ I.
    Scalar(f64),
    /// diag(γ₁, …, γ₆).
    Diagonal([f64; 6]),
    /// A full symmetric matrix, by rows.
    Full([[f64; 6]; 6]),
    /// γ M Mᵀ, for Γ₁₄ and Γ₁₅: U₁₄ and U₁₅ act through M⁻¹ in (19), and this scaling makes their
    /// translational and rotational rows adapt at the same rate (only for Γ).
    MassScaled(f64),
}

impl Gain {
    /// The gain times `factor`.
    pub fn scaled(&self, factor: f64) -> Self {
        match self {
            Self::Scalar(g) => Self::Scalar(g * factor),
            Self::Diagonal(d) => Self::Diagonal(d.map(|x| x * factor)),
            Self::Full(rows) => Self::Full(rows.map(|r| r.map(|x| x * factor))),
            Self::MassScaled(g) => Self::MassScaled(g * factor),
        }
    }

    /// The matrix, given M (used by [`Gain::MassScaled`]).
    pub fn to_matrix(&self, mass: &Matrix6) -> Matrix6 {
        match self {
            Self::Scalar(g) => Matrix6::identity() * *g,
            Self::Diagonal(d) => Matrix6::from_diagonal(&Vector6::from(*d)),
            Self::Full(rows) => Matrix6::from_fn(|i, j| rows[i][j]),
            Self::MassScaled(g) => mass * mass.transpose() * *g,
        }
    }
}

/// The adaptation gains Γ₁ … Γ₁₅ of (28).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[allow(
    clippy::large_enum_variant,
    reason = "a configuration value, read once"
)]
pub enum GammaSpec {
    /// One gain per group of adaptive matrices.
    Grouped {
        /// Γ₁ … Γ₆ (Coriolis, U₁…U₆).
        coriolis: Gain,
        /// Γ₇ (linear damping, U₇).
        linear_damping: Gain,
        /// Γ₈ … Γ₁₃ (quadratic damping, U₈…U₁₃).
        quadratic_damping: Gain,
        /// Γ₁₄, Γ₁₅ (restoring, U₁₄, U₁₅).
        restoring: Gain,
    },
    /// One gain per adaptive matrix, Γ₁ … Γ₁₅ in order.
    PerMatrix(Vec<Gain>),
}

impl GammaSpec {
    /// The default gains, tuned on the BlueROV2 (see `docs/derivation.md`): γ = 200 for the
    /// Coriolis and damping groups, Γ₁₄,₁₅ = 20 M Mᵀ for the restoring group (its regressors
    /// g₁, g₂ are ~10× larger than ν-products at ROV speeds, so a smaller γ balances the groups).
    pub fn default_gains() -> Self {
        Self::Grouped {
            coriolis: Gain::Scalar(200.0),
            linear_damping: Gain::Scalar(200.0),
            quadratic_damping: Gain::Scalar(200.0),
            restoring: Gain::MassScaled(20.0),
        }
    }

    /// Every Γᵢ times `factor`. The regressor sums ψ scale with h (a_i = hβ), so one update moves
    /// the prediction by ∝ γh²: to keep the adaptation per period the same when h changes from h₀
    /// to h, scale the gains by (h₀/h)².
    pub fn scaled(&self, factor: f64) -> Self {
        match self {
            Self::Grouped {
                coriolis,
                linear_damping,
                quadratic_damping,
                restoring,
            } => Self::Grouped {
                coriolis: coriolis.scaled(factor),
                linear_damping: linear_damping.scaled(factor),
                quadratic_damping: quadratic_damping.scaled(factor),
                restoring: restoring.scaled(factor),
            },
            Self::PerMatrix(v) => Self::PerMatrix(v.iter().map(|g| g.scaled(factor)).collect()),
        }
    }

    /// No adaptation (every Γᵢ = 0): U stays at its initial value.
    pub fn off() -> Self {
        Self::Grouped {
            coriolis: Gain::Scalar(0.0),
            linear_damping: Gain::Scalar(0.0),
            quadratic_damping: Gain::Scalar(0.0),
            restoring: Gain::Scalar(0.0),
        }
    }

    fn per_matrix(&self) -> Result<Vec<Gain>, ConfigError> {
        match self {
            Self::PerMatrix(v) => {
                if v.len() != N_ADAPTIVE {
                    return Err(ConfigError::WrongCount {
                        field: "gamma",
                        expected: N_ADAPTIVE,
                        got: v.len(),
                    });
                }
                Ok(v.clone())
            }
            Self::Grouped {
                coriolis,
                linear_damping,
                quadratic_damping,
                restoring,
            } => {
                let mut v = vec![coriolis.clone(); 6];
                v.push(linear_damping.clone());
                v.extend(core::iter::repeat_n(quadratic_damping.clone(), 6));
                v.push(restoring.clone());
                v.push(restoring.clone());
                Ok(v)
            }
        }
    }
}

/// K_p of [`ControllerConfig::robust`] (1/s).
pub const ROBUST_K_P: f64 = 3.0;
/// K_v of [`ControllerConfig::robust`] (1/s).
pub const ROBUST_K_V: f64 = 3.0;
/// T_a of [`ControllerConfig::robust`] (s): κ ≤ h/T_a = 0.11.
pub const ROBUST_ADAPTATION_TIME: f64 = 0.9;
/// γ of the restoring group Γ₁₄, Γ₁₅ = γ M Mᵀ in [`ControllerConfig::robust`] (the paper's: 20).
/// With the normalised update the groups share one budget κ ≤ h/T_a; the restoring regressors
/// g₁, g₂ are nearly constant and would spend it as a plain integrator, so the field preset gives
/// the velocity-dependent groups (damping, Coriolis) the larger share: they then learn the drag
/// as a feed-forward along the path instead of integrating it.
pub const ROBUST_RESTORING_GAMMA: f64 = 1.0;
/// γ of the velocity-dependent groups (Coriolis Γ₁–Γ₆, linear damping Γ₇–Γ₁₀, quadratic
/// damping Γ₁₁–Γ₁₃) in [`ControllerConfig::robust`] (the paper's: 200). The normalised update
/// caps the fraction κ ≤ h/T_a whatever Γ, so a larger γ does not speed the loop up: it gives
/// these groups a larger share of the budget against the restoring group, and reaches the cap on
/// smaller regressors. Measured on the benchmark's BlueROV2 (sea-bottom manoeuvre): γ = 200 gives
/// RMSE 2.53e-3 m, 2000 gives 1.90e-3 m, at the same simulated delay margin (0.154 s against
/// 0.156 s) and a wider tolerance of M errors with the guard e_g = 0.1 (`docs/derivation.md`,
/// *The adaptation's gains in the preset*).
pub const ROBUST_VELOCITY_GAMMA: f64 = 2000.0;
/// e_g of [`ControllerConfig::robust`] (m, rad): the update is scaled by 1/(1 + (‖η̃‖/e_g)²).
pub const ROBUST_TRANSIENT_GUARD: f64 = 0.1;
/// The start-up join time of [`ControllerConfig::robust`] (s).
pub const ROBUST_STARTUP: f64 = 5.0;
/// The declared delay of [`ControllerConfig::robust`] (s). Declaring more widens the delay
/// margin and narrows the tolerated M error upwards (the Smith predictor over-predicts a
/// shorter true delay, and a vehicle lighter than its M is a larger loop gain): 0.075 s gave a
/// margin of 0.161 s but diverged with the controller's M 1.3 × the vehicle's; 0.06 s gives
/// 0.154 s and flies from 0.5 × to 1.5 × (measured on the benchmark's BlueROV2, sea-bottom
/// manoeuvre; 0.4 × to 1.4 × on all four of its paths).
pub const ROBUST_DELAY: f64 = 0.06;

fn default_input_model() -> InputModel {
    InputModel::ZeroOrderHold
}
fn default_step_bound() -> f64 {
    1.0
}
fn default_true() -> bool {
    true
}
fn default_discriminant_tolerance() -> f64 {
    1e-9
}

/// Where the Coriolis–centripetal term of Ĝ (19) comes from.
///
/// In Fossen's model C(ν) = C_RB(ν) + C_A(ν) follows from the inertia matrix alone (Theorem 3.2
/// with the full M = M_RB + M_A, `vehicle_kinematics::inertia::coriolis_from_mass_matrix`), so a
/// controller that knows M may compute it instead of adapting it: it stays honest (it still knows
/// M and nothing else), and adapts 9 matrices (D_l, D_q1…D_q6, B₁, B₂: 324 parameters) instead of
/// 15 (540).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum CoriolisModel {
    /// The paper's (19): U₁ … U₆ adapted like the other arrays (default).
    #[default]
    Adapted,
    /// −M⁻¹C_M(ν)ν computed from the given M and added to Ĝ; U₁ … U₆ held at zero, Γ₁ … Γ₆
    /// unused.
    FromMass,
}

/// The classic robust modifications of the adaptive law (beyond the paper; see
/// `docs/derivation.md`, *Robust adaptation*). Each is off by default; the paper's law is the
/// default.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Robust {
    /// σ-modification (leakage), σ in 1/s: after each update U ← U − σh (U − U(0)), a pull
    /// towards the initial estimates that bounds U under noise at the price of a bias. 0 = off.
    #[serde(default)]
    pub leakage: f64,
    /// A dead zone d on the update's error signal, the residual ṽ_{n+1} of (28) (m/s and rad/s
    /// together): the update is scaled by max(0, 1 − d/‖r‖), so errors at the noise level do not
    /// adapt. Size it from the noise: ≈ 2√(Σσᵢ²) of the ν measurement. 0 = off.
    #[serde(default)]
    pub dead_zone: f64,
    /// Projection onto the ball ‖U − U(0)‖ ≤ radius (Frobenius norm over the 15 matrices) after
    /// each update. None = off.
    #[serde(default)]
    pub projection: Option<f64>,
}

/// The controller's configuration. Start from a preset ([`ControllerConfig::robust`],
/// [`ControllerConfig::paper`], [`ControllerConfig::case_study`]) and change what differs — with
/// the `with_…` methods or by assigning the public fields — or read it from RON
/// ([`ControllerConfig::from_ron_str`], [`ControllerConfig::from_file`]). `#[non_exhaustive]`: the
/// configuration grows (the delay and the field options were added), so it is not built by a struct
/// literal outside this crate.
///
/// ```
/// use sg_adaptive::{ControllerConfig, Gain};
/// let mut config = ControllerConfig::robust().with_period(0.05).with_delay(0.08);
/// config.k_p = Gain::Scalar(2.5);
/// assert_eq!((config.period, config.delay), (0.05, 0.08));
/// assert_eq!(config.name, None); // changed: no longer the preset itself
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct ControllerConfig {
    /// s, the Adams-Bashforth order (1 ≤ s ≤ 12).
    pub order: usize,
    /// h, the sampling period (s).
    pub period: f64,
    /// How the held input is credited in the ν model (see `ab_model::InputModel`). For s = 1
    /// the two are the same. Default: the ZOH-consistent model, since a digital controller holds
    /// its output (for s ≥ 2 the paper's (10) credits past inputs that no longer act).
    #[serde(default = "default_input_model")]
    pub input_model: InputModel,
    /// K_p of (14), symmetric with eigenvalues in [0, 2/a₁) (38).
    pub k_p: Gain,
    /// K_v of (18), symmetric with eigenvalues in [0, 2/a₁) (39).
    pub k_v: Gain,
    /// Γ₁ … Γ₁₅ of (28), each symmetric positive semi-definite.
    pub gamma: GammaSpec,
    /// The bound κ_max on the normalised adaptation step (see `docs/derivation.md`): one update
    /// may shrink the next one-step prediction error by at most the factor (1 − κ_max), 0 < κ_max < 2.
    #[serde(default = "default_step_bound")]
    pub step_bound: f64,
    /// Normalise the adaptation step by κ (default true). `false` gives the paper's plain law
    /// (28), U ← U − Γ ∂ΔQ/∂U, which diverges when κ ≥ 2 (an ablation; not for use).
    #[serde(default = "default_true")]
    pub normalised: bool,
    /// How τ₂ is chosen.
    #[serde(default)]
    pub tau2: Tau2Rule,
    /// Optional actuator limits |τᵢ| ≤ limitᵢ (N, N m).
    #[serde(default)]
    pub saturation: Option<[f64; 6]>,
    /// Optional initial U₁ … U₁₅ (default: all zero — nothing known but M).
    #[serde(default)]
    pub initial_estimates: Option<Vec<Matrix6Spec>>,
    /// |D| below this fraction of b̄ᵀb̄ + 4ā|c̄| is reported as rounding noise in the diagnostics
    /// (the branch is still taken by the sign of D).
    #[serde(default = "default_discriminant_tolerance")]
    pub discriminant_tolerance: f64,
    /// Robust modifications of the adaptive law (default: none, the paper's law).
    #[serde(default, skip_serializing_if = "is_default_robust")]
    pub robust: Robust,
    /// Where the Coriolis term of Ĝ comes from (default: adapted, the paper's (19)).
    #[serde(default, skip_serializing_if = "is_default_coriolis")]
    pub coriolis: CoriolisModel,
    /// The name of the configuration (a preset's name: `paper`, `robust`, …; None for one written
    /// by hand). [`crate::Controller::config`] reports it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// The declared input delay D (s): the time from the measurement at t_n to the instant τ_n
    /// starts acting on the vehicle (computation, MAVLink/ROS transport, ESC). The controller
    /// predicts the state at t_n + D with its own model and the commands still in flight (a
    /// Smith predictor built on (7)/(10), `docs/derivation.md`, *Delay*), and expects the
    /// reference at t_n + D. 0 (default) is the paper's law, bit for bit; at most
    /// [`MAX_DELAY_PERIODS`] periods.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub delay: f64,
    /// The age of the measurement when it reaches the controller (s): the sensors' latency. The
    /// prediction spans it too (the commands in flight over it are kept). 0 (default) = fresh.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub measurement_age: f64,
    /// The adaptation time constant T_a (s): one update removes at most the fraction
    /// κ ≤ h/T_a of the one-step prediction error (it lowers `step_bound` to h/T_a). The
    /// adaptation then acts as an integrator of time constant ≈ T_a instead of a near-dead-beat
    /// one; the delay margin grows with T_a (`docs/derivation.md`, *Margins*). None (default):
    /// `step_bound` alone, the paper's reproduction.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub adaptation_time: Option<f64>,
    /// The transient guard e_g (m and rad together): the adaptation step is scaled by
    /// 1 / (1 + (‖η̃‖/e_g)²), so that a large pose error (start-up, a push) is corrected by τ₁'s
    /// PD and not learnt as a model error. None (default): off.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transient_guard: Option<f64>,
    /// τ₂ is multiplied by this factor in [0, 1] (1, default: the paper's τ₂ of (27)/(42); 0 is
    /// [`Tau2Rule::Off`] with the branch still reported). τ₂ is a second near-dead-beat velocity
    /// correction: scaling it trades tracking for delay margin.
    #[serde(default = "default_one", skip_serializing_if = "is_one")]
    pub tau2_scale: f64,
    /// Where the regressors of Ĝ (19) are evaluated (default: at the measured state, the
    /// paper's law).
    #[serde(default, skip_serializing_if = "is_default_regressor")]
    pub regressors: RegressorPoint,
    /// Start-up join time T_j (s): at its first step the controller takes the offset between the
    /// pose it acts on and the reference, and tracks η_r(t) + w(t)·offset with w falling from 1
    /// to 0 over T_j by a minimum-jerk blend, so that a large initial error is closed along a
    /// smooth path instead of by a step (`docs/derivation.md`, *Start-up*). None (default): off.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub startup: Option<f64>,
}

/// Where the regressors φ_k of Ĝ (19) are evaluated.
///
/// At the measured state (the paper's law), Ĝ(η, ν) is a feedback: once U has learnt the damping
/// −Dν, the law cancels it with the measured — noisy, delayed — ν, and the vehicle's own damping
/// no longer steadies the loop. At the reference (Sadegh and Horowitz's *desired compensation*),
/// Ĝ(η_r, ν_r) is a feed-forward along the path, known in advance and free of noise; the
/// adaptation still learns from the measured ṽ. See `docs/derivation.md`, *Field configuration*.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum RegressorPoint {
    /// φ_k(η, ν) of the measurement (the paper's (19)).
    #[default]
    Measured,
    /// φ_k(η_r, ν_r) with ν_r = J(η_r)⁻¹η̇_r: the desired compensation.
    Reference,
}

fn is_default_regressor(r: &RegressorPoint) -> bool {
    *r == RegressorPoint::Measured
}

/// The longest declared delay, in periods (the in-flight buffer is fixed-size: no allocation
/// per step).
pub const MAX_DELAY_PERIODS: usize = 8;

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}
fn is_one(x: &f64) -> bool {
    *x == 1.0
}
fn default_one() -> f64 {
    1.0
}

fn is_default_coriolis(c: &CoriolisModel) -> bool {
    *c == CoriolisModel::Adapted
}

fn is_default_robust(r: &Robust) -> bool {
    *r == Robust::default()
}

impl ControllerConfig {
    /// The paper's case-study settings: s = 1, h = 0.1 s, with K_p = 5I, K_v = 10I (inside
    /// (38)–(39): 2/a₁ = 20; a₁K_v = 1 makes the ṽ loop dead-beat) and the default gains.
    pub fn case_study() -> Self {
        Self {
            order: 1,
            period: 0.1,
            input_model: default_input_model(),
            k_p: Gain::Scalar(5.0),
            k_v: Gain::Scalar(10.0),
            gamma: GammaSpec::default_gains(),
            step_bound: default_step_bound(),
            normalised: true,
            tau2: Tau2Rule::default(),
            saturation: None,
            initial_estimates: None,
            discriminant_tolerance: default_discriminant_tolerance(),
            robust: Robust::default(),
            coriolis: CoriolisModel::Adapted,
            name: Some("case_study".into()),
            delay: 0.0,
            measurement_age: 0.0,
            adaptation_time: None,
            transient_guard: None,
            tau2_scale: 1.0,
            regressors: RegressorPoint::Measured,
            startup: None,
        }
    }

    /// `paper`: the §7 reproduction exactly as the README's reproduction table reports it — s = 1,
    /// h = 0.1 s, K_p = K_v = 5I, the default Γ ([`GammaSpec::default_gains`]), τ₂ of (27)/(42),
    /// no delay, no guard. Tracks to 1e-4 m in ideal conditions; its delay margin is ≈ 30 ms and
    /// it diverges from a 1 m initial error (see [`crate::Controller::margins`] and the README):
    /// a reference, not a setting to fly.
    pub fn paper() -> Self {
        Self {
            k_v: Gain::Scalar(5.0),
            name: Some("paper".into()),
            ..Self::case_study()
        }
    }

    /// The benchmark's one-knob rule for the speed-gradient law at bandwidth ω (rad/s):
    /// K_p = K_v = ω, the paper's Γ, named `bandwidth(ω)`.
    pub fn bandwidth(omega: f64) -> Self {
        Self {
            k_p: Gain::Scalar(omega),
            k_v: Gain::Scalar(omega),
            name: Some(format!("bandwidth({omega})")),
            ..Self::paper()
        }
    }

    /// `robust`, the default to fly: the paper's law with its adaptation slowed to a time
    /// constant T_a, τ₂ off, the transient guard on, desired-compensation regressors, a 5 s
    /// start-up join and the declared delay of a typical small-ROV loop (`docs/derivation.md`,
    /// *The field configuration*; its measured margins are in the README). Gains are per unit mass (τ = M × …), so the same preset serves any M.
    pub fn robust() -> Self {
        Self {
            k_p: Gain::Scalar(ROBUST_K_P),
            k_v: Gain::Scalar(ROBUST_K_V),
            adaptation_time: Some(ROBUST_ADAPTATION_TIME),
            transient_guard: Some(ROBUST_TRANSIENT_GUARD),
            tau2: Tau2Rule::Off,
            delay: ROBUST_DELAY,
            regressors: RegressorPoint::Reference,
            startup: Some(ROBUST_STARTUP),
            gamma: GammaSpec::Grouped {
                coriolis: Gain::Scalar(ROBUST_VELOCITY_GAMMA),
                linear_damping: Gain::Scalar(ROBUST_VELOCITY_GAMMA),
                quadratic_damping: Gain::Scalar(ROBUST_VELOCITY_GAMMA),
                restoring: Gain::MassScaled(ROBUST_RESTORING_GAMMA),
            },
            name: Some("robust".into()),
            ..Self::paper()
        }
    }

    /// The same with the sampling period h (s). Clears [`ControllerConfig::name`]: the result is
    /// no longer the preset it started from.
    #[must_use]
    pub fn with_period(self, period: f64) -> Self {
        Self {
            period,
            name: None,
            ..self
        }
    }

    /// The same with the scalar gains K_p = k_p·I and K_v = k_v·I (per unit mass: τ = M × …).
    /// Clears [`ControllerConfig::name`].
    #[must_use]
    pub fn with_gains(self, k_p: f64, k_v: f64) -> Self {
        Self {
            k_p: Gain::Scalar(k_p),
            k_v: Gain::Scalar(k_v),
            name: None,
            ..self
        }
    }

    /// The same with the declared input delay D (s; see [`ControllerConfig::delay`]). Clears
    /// [`ControllerConfig::name`].
    #[must_use]
    pub fn with_delay(self, delay: f64) -> Self {
        Self {
            delay,
            name: None,
            ..self
        }
    }

    /// The named presets, by name: `paper`, `robust`, `case_study`.
    pub fn preset(name: &str) -> Option<Self> {
        match name {
            "paper" => Some(Self::paper()),
            "robust" => Some(Self::robust()),
            "case_study" => Some(Self::case_study()),
            _ => None,
        }
    }

    /// The presets' names.
    pub const PRESETS: [&'static str; 3] = ["paper", "robust", "case_study"];

    /// κ_max as used: `step_bound`, lowered to h/T_a by `adaptation_time`.
    pub fn effective_step_bound(&self) -> f64 {
        match self.adaptation_time {
            Some(t) => self.step_bound.min(self.period / t),
            None => self.step_bound,
        }
    }

    /// Parses RON; `origin` names the text in errors.
    ///
    /// # Errors
    /// [`ConfigError::Parse`] with line and column. Values are checked by
    /// [`crate::Controller::new`].
    #[cfg(feature = "std")]
    pub fn from_ron_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        ron::from_str(text).map_err(|e| ConfigError::Parse {
            origin: origin.to_owned(),
            line: e.span.start.line,
            column: e.span.start.col,
            message: e.code.to_string(),
        })
    }

    /// Reads and parses a RON file.
    ///
    /// # Errors
    /// [`ConfigError::Io`] or [`ConfigError::Parse`].
    #[cfg(feature = "std")]
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, ConfigError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_ron_str(&text, &path.display().to_string())
    }

    /// Validates everything and resolves the gains to matrices: h and s, (38)–(39), Γ, the robust
    /// modifications, the step bound and saturation, U(0), the Coriolis model, the timing.
    pub(crate) fn resolve(&self, mass: &Matrix6) -> Result<Resolved, ConfigError> {
        let coeffs =
            AbCoefficients::new(self.order).map_err(|e| ConfigError::Sampled(e.to_string()))?;
        if !(self.period.is_finite() && self.period > 0.0) {
            return Err(ConfigError::Sampled(format!(
                "the period h must be finite and > 0, got {}",
                self.period
            )));
        }
        let a1 = coeffs.a(1, self.period);
        let k_p = check_stability_gain("K_p", "(38)", &self.k_p, a1)?;
        let k_v = check_stability_gain("K_v", "(39)", &self.k_v, a1)?;
        let mut gamma = self.resolve_gamma(mass)?;
        self.check_robust()?;
        self.check_limits()?;
        let initial = self.resolve_initial()?;
        if self.coriolis == CoriolisModel::FromMass {
            if let Some(k) = (0..6).find(|&k| initial[k] != Matrix6::zeros()) {
                return Err(ConfigError::CoriolisFromMass {
                    index: k + 1,
                    norm: initial[k].norm(),
                });
            }
            // U₁ … U₆ are not adapted: C(ν) is computed from M.
            for g in gamma.iter_mut().take(6) {
                *g = Matrix6::zeros();
            }
        }
        self.check_timing()?;
        Ok(Resolved {
            k_p,
            k_v,
            gamma,
            initial,
        })
    }

    /// Γ₁ … Γ₁₅ as matrices on the given M, each finite, symmetric and positive semi-definite.
    fn resolve_gamma(&self, mass: &Matrix6) -> Result<[Matrix6; N_ADAPTIVE], ConfigError> {
        let gammas = self.gamma.per_matrix()?;
        let mut gamma = [Matrix6::zeros(); N_ADAPTIVE];
        for (i, g) in gammas.iter().enumerate() {
            let m = g.to_matrix(mass);
            let name = format!("Γ{}", i + 1);
            check_finite_symmetric(&name, &m)?;
            let eig = eigenvalues(&m);
            if let Some(&bad) = eig.iter().find(|&&e| e < -1e-12 * m.amax().max(1.0)) {
                return Err(ConfigError::NotPositiveSemiDefinite {
                    name,
                    eigenvalues: eig,
                    offending: bad,
                });
            }
            gamma[i] = m;
        }
        Ok(gamma)
    }

    /// σ-modification and dead zone finite and ≥ 0, σh < 1, a finite positive projection radius.
    fn check_robust(&self) -> Result<(), ConfigError> {
        let r = &self.robust;
        for (field, v) in [
            ("robust.leakage", r.leakage),
            ("robust.dead_zone", r.dead_zone),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ConfigError::Robust {
                    field,
                    message: format!("must be finite and ≥ 0 (0 = off), got {v}"),
                });
            }
        }
        if r.leakage * self.period >= 1.0 {
            return Err(ConfigError::Robust {
                field: "robust.leakage",
                message: format!(
                    "σh = {} ≥ 1 would reverse U each period; keep σ < 1/h = {}",
                    r.leakage * self.period,
                    1.0 / self.period
                ),
            });
        }
        if let Some(radius) = r.projection
            && !(radius.is_finite() && radius > 0.0)
        {
            return Err(ConfigError::Robust {
                field: "robust.projection",
                message: format!("the radius must be finite and > 0, got {radius}"),
            });
        }
        Ok(())
    }

    /// The step bound κ_max in (0, 2); saturation limits finite and > 0.
    fn check_limits(&self) -> Result<(), ConfigError> {
        if !(self.step_bound > 0.0 && self.step_bound < 2.0) {
            return Err(ConfigError::StepBound {
                value: self.step_bound,
            });
        }
        if let Some(limits) = &self.saturation
            && let Some((i, &l)) = limits
                .iter()
                .enumerate()
                .find(|(_, l)| !(l.is_finite() && **l > 0.0))
        {
            return Err(ConfigError::Saturation { dof: i, value: l });
        }
        Ok(())
    }

    /// U(0): fifteen finite matrices, or zero.
    fn resolve_initial(&self) -> Result<[Matrix6; N_ADAPTIVE], ConfigError> {
        let mut initial = [Matrix6::zeros(); N_ADAPTIVE];
        if let Some(list) = &self.initial_estimates {
            if list.len() != N_ADAPTIVE {
                return Err(ConfigError::WrongCount {
                    field: "initial_estimates",
                    expected: N_ADAPTIVE,
                    got: list.len(),
                });
            }
            for (i, spec) in list.iter().enumerate() {
                initial[i] = spec.to_matrix();
                if !initial[i].iter().all(|x| x.is_finite()) {
                    return Err(ConfigError::NonFinite {
                        name: format!("initial_estimates[{i}] (U{})", i + 1),
                    });
                }
            }
        }
        Ok(initial)
    }

    /// The declared delay and measurement age (finite, ≥ 0, their sum within the bound), T_a,
    /// the transient guard, the start-up join, τ₂'s scale, the discriminant's tolerance.
    fn check_timing(&self) -> Result<(), ConfigError> {
        let h = self.period;
        let max_delay = MAX_DELAY_PERIODS as f64 * h;
        for (field, v) in [
            ("delay", self.delay),
            ("measurement_age", self.measurement_age),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ConfigError::Timing {
                    field,
                    message: format!("must be finite and ≥ 0 (s), got {v}"),
                });
            }
        }
        if self.delay + self.measurement_age > max_delay {
            return Err(ConfigError::Timing {
                field: "delay",
                message: format!(
                    "delay + measurement_age = {} s exceeds the bound of {MAX_DELAY_PERIODS} periods = {max_delay} s",
                    self.delay + self.measurement_age
                ),
            });
        }
        if let Some(t) = self.adaptation_time
            && !(t.is_finite() && t > 0.0 && h / t < 2.0)
        {
            return Err(ConfigError::Timing {
                field: "adaptation_time",
                message: format!(
                    "T_a must be finite and > h/2 = {} s (κ = h/T_a < 2), got {t}",
                    h / 2.0
                ),
            });
        }
        if let Some(e) = self.transient_guard
            && !(e.is_finite() && e > 0.0)
        {
            return Err(ConfigError::Timing {
                field: "transient_guard",
                message: format!("e_g must be finite and > 0 (m, rad), got {e}"),
            });
        }
        if let Some(t) = self.startup
            && !(t.is_finite() && t > 0.0)
        {
            return Err(ConfigError::Timing {
                field: "startup",
                message: format!("the join time must be finite and > 0 (s), got {t}"),
            });
        }
        if !(self.tau2_scale.is_finite() && (0.0..=1.0).contains(&self.tau2_scale)) {
            return Err(ConfigError::Timing {
                field: "tau2_scale",
                message: format!("must lie in [0, 1], got {}", self.tau2_scale),
            });
        }
        if !(self.discriminant_tolerance.is_finite() && self.discriminant_tolerance >= 0.0) {
            return Err(ConfigError::NonFinite {
                name: "discriminant_tolerance".into(),
            });
        }
        Ok(())
    }
}

pub(crate) struct Resolved {
    pub k_p: Matrix6,
    pub k_v: Matrix6,
    pub gamma: [Matrix6; N_ADAPTIVE],
    pub initial: [Matrix6; N_ADAPTIVE],
}

/// Six eigenvalues, printed compactly.
#[derive(Clone, Debug, PartialEq)]
pub struct Eigenvalues(pub [f64; 6]);

impl fmt::Display for Eigenvalues {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("[")?;
        for (i, e) in self.0.iter().enumerate() {
            if i > 0 {
                f.write_str(", ")?;
            }
            write!(f, "{e:.6}")?;
        }
        f.write_str("]")
    }
}

impl Eigenvalues {
    fn iter(&self) -> core::slice::Iter<'_, f64> {
        self.0.iter()
    }
}

fn eigenvalues(m: &Matrix6) -> Eigenvalues {
    let e = (0.5 * (m + m.transpose())).symmetric_eigenvalues();
    let mut v: [f64; 6] = core::array::from_fn(|i| e[i]);
    v.sort_by(f64::total_cmp);
    Eigenvalues(v)
}

fn check_finite_symmetric(name: &str, m: &Matrix6) -> Result<(), ConfigError> {
    if !m.iter().all(|x| x.is_finite()) {
        return Err(ConfigError::NonFinite { name: name.into() });
    }
    let asym = (m - m.transpose()).amax();
    if asym > 1e-12 * m.amax().max(1.0) {
        return Err(ConfigError::NotSymmetric {
            name: name.into(),
            asymmetry: asym,
        });
    }
    Ok(())
}

fn check_stability_gain(
    name: &'static str,
    eq: &'static str,
    gain: &Gain,
    a1: f64,
) -> Result<Matrix6, ConfigError> {
    if matches!(gain, Gain::MassScaled(_)) {
        return Err(ConfigError::MassScaledNotAllowed { name });
    }
    let m = gain.to_matrix(&Matrix6::identity());
    check_finite_symmetric(name, &m)?;
    let eig = eigenvalues(&m);
    let bound = 2.0 / a1;
    if let Some(&bad) = eig.iter().find(|&&e| e < 0.0 || e >= bound) {
        return Err(ConfigError::StabilityCondition {
            name,
            equation: eq,
            eigenvalues: eig,
            offending: bad,
            bound,
            a1,
        });
    }
    Ok(m)
}

/// Why a configuration was refused.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read controller configuration {path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// The reason.
        message: String,
    },
    /// Malformed RON, an unknown or a missing field.
    #[error("{origin}:{line}:{column}: {message}")]
    Parse {
        /// The file name.
        origin: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the parser said.
        message: String,
    },
    /// A gain violates the stability condition (38) or (39).
    #[error(
        "{name} violates the stability condition {equation}: its eigenvalues {eigenvalues} must lie in \
         [0, 2/a₁) = [0, {bound}) (a₁ = {a1}); {offending} does not"
    )]
    StabilityCondition {
        /// `K_p` or `K_v`.
        name: &'static str,
        /// `(38)` or `(39)`.
        equation: &'static str,
        /// All eigenvalues, ascending.
        eigenvalues: Eigenvalues,
        /// The first eigenvalue outside the interval.
        offending: f64,
        /// 2/a₁.
        bound: f64,
        /// a₁ = h β₀.
        a1: f64,
    },
    /// A Γᵢ with a negative eigenvalue.
    #[error(
        "{name} must be positive semi-definite (28): its eigenvalues are {eigenvalues}; {offending} < 0"
    )]
    NotPositiveSemiDefinite {
        /// Γᵢ.
        name: String,
        /// All eigenvalues, ascending.
        eigenvalues: Eigenvalues,
        /// The negative one.
        offending: f64,
    },
    /// A gain that must be symmetric is not.
    #[error("{name} must be symmetric; max |A − Aᵀ| = {asymmetry:e}")]
    NotSymmetric {
        /// Which.
        name: String,
        /// max |A − Aᵀ|.
        asymmetry: f64,
    },
    /// A NaN or infinite entry.
    #[error("{name} has a non-finite entry")]
    NonFinite {
        /// Which.
        name: String,
    },
    /// `MassScaled` given for K_p or K_v.
    #[error("{name}: MassScaled(γ) is meant for the adaptation gains Γᵢ only")]
    MassScaledNotAllowed {
        /// Which.
        name: &'static str,
    },
    /// A list with the wrong number of entries.
    #[error("`{field}` needs {expected} entries (U₁ … U₁₅), got {got}")]
    WrongCount {
        /// Which field.
        field: &'static str,
        /// 15.
        expected: usize,
        /// What was given.
        got: usize,
    },
    /// A robust modification with an invalid value.
    #[error("{field}: {message}")]
    Robust {
        /// The field.
        field: &'static str,
        /// What is wrong, with the value.
        message: String,
    },
    /// `coriolis: FromMass` with a non-zero initial Coriolis array (it would count C(ν) twice).
    #[error(
        "coriolis: FromMass computes C(ν) from M, so U{index} must start at zero; initial_estimates[{}] has ‖U{index}‖ = {norm:e}", index - 1
    )]
    CoriolisFromMass {
        /// 1-based index of the array (1 … 6).
        index: usize,
        /// Its Frobenius norm.
        norm: f64,
    },
    /// The normalisation bound is outside (0, 2).
    #[error(
        "step_bound κ_max must lie in (0, 2) for the normalised adaptation to contract, got {value}"
    )]
    StepBound {
        /// The value.
        value: f64,
    },
    /// An actuator limit that is not a finite positive number.
    #[error("saturation limit of DOF {dof} must be finite and > 0, got {value}")]
    Saturation {
        /// 0-based DOF.
        dof: usize,
        /// The value.
        value: f64,
    },
    /// The order or the period is not usable.
    #[error("{0}")]
    Sampled(String),
    /// A timing or robustness field (delay, measurement age, adaptation time, guard, τ₂ scale)
    /// with an invalid value.
    #[error("{field}: {message}")]
    Timing {
        /// The field.
        field: &'static str,
        /// What is wrong, with the value.
        message: String,
    },
    /// The linearised closed loop (`crate::margins`) is unstable at the declared delay: the
    /// configuration cannot fly the loop it declares.
    #[error(
        "the configuration declares a delay of {declared} s but is unstable at a true delay of {delay} s within it: the linearised closed loop of DOF {dof} (K_p = {k_p}, K_v = {k_v}, κ = {kappa}) has spectral radius {radius:.4} ≥ 1 (see docs/derivation.md, Margins)"
    )]
    UnstableAtDelay {
        /// The declared delay L (s): delay + measurement age.
        declared: f64,
        /// The true delay in [0, L] at which the loop is unstable (s).
        delay: f64,
        /// 0-based DOF.
        dof: usize,
        /// K_p of that DOF.
        k_p: f64,
        /// K_v of that DOF.
        k_v: f64,
        /// The adaptation's effective gain κ_max.
        kappa: f64,
        /// The spectral radius.
        radius: f64,
    },
    /// The mass matrix given to the controller is not symmetric positive definite.
    #[error("the mass matrix M must be symmetric positive definite: {0}")]
    Mass(String),
}
