//! # ab-sampled
//!
//! Sampled-data models of vehicle dynamics (the paper's §3, eqs 6–12): the **exact** sampled-data
//! model (the continuous plant of `vehicle-dynamics` integrated accurately over each period h with
//! the input held), the **Adams-Bashforth** one-step-ahead prediction of any order s, and the
//! **local model errors** ε between them.
//!
//! ```
//! use ab_sampled::{AbModel, ExactSampler, InputModel, sample_plant};
//! use vehicle_dynamics::{Eta, Nu, Plant, State, Tau, Vehicle, VehicleModel};
//! # let text = r#"( name: "box", source: "doc", mass: 10.0, inertia_cg: Diagonal((0.2, 0.3, 0.4)),
//! #   r_g: (0.0, 0.0, 0.0), added_mass: Diagonal((2.0, 4.0, 6.0, 0.1, 0.1, 0.1)),
//! #   linear_damping: Diagonal((5.0, 5.0, 5.0, 0.5, 0.5, 0.5)),
//! #   quadratic_damping: Diagonal((50.0, 50.0, 50.0, 1.0, 1.0, 1.0)),
//! #   weight: 98.1, buoyancy: 97.0, r_b: (0.0, 0.0, -0.02) )"#;
//! let vehicle = Vehicle::from_ron_str(text, "box.ron")?;
//! let plant = Plant::new(&vehicle);
//! let (h, sampler) = (0.1, ExactSampler::default());
//! let mut model = AbModel::<6>::new(2, h, InputModel::ZeroOrderHold)?;
//! let mut x = State::new(Eta::zeros(), Nu::new(0.3, 0.0, 0.0, 0.0, 0.0, 0.1));
//! let tau = Tau::new(5.0, 0.0, 0.0, 0.0, 0.0, 0.2);
//! let minv_tau = vehicle.inverse_mass_matrix() * tau.as_vector();
//! let mut worst = 0.0f64;
//! for n in 0..50 {
//!     let t = n as f64 * h;
//!     let sample = sample_plant(&plant, t, &x)?;         // eqs (8)-(9)
//!     let predicted = model.stage(&sample).predict(&minv_tau); // eqs (6)-(7)
//!     x = sampler.advance(&plant, t, &x, &tau, h)?;      // the exact sampled-data model
//!     model.commit(&sample, &minv_tau);
//!     let eps_nu = x.nu.as_vector() - predicted.nu.as_vector(); // eq (11)
//!     worst = worst.max(eps_nu.amax());
//! }
//! assert!(worst > 0.0 && worst < 1e-2, "max |ε_ν| = {worst}");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! | paper | here |
//! |---|---|
//! | a_i, b_i (after (7)) | [`AbCoefficients`] (exact fractions, any order ≤ [`MAX_ORDER`]) |
//! | exact sampled-data model | [`ExactSampler`] |
//! | (6), (7), (10) | [`Staged::predict`], [`Staged::eta_next`], [`Staged::input_term`], [`InputModel`] (from `ab-model`) |
//! | (8), (9) samples G, H | [`sample_plant`], [`StateSample`] |
//! | (11), (12) ε | [`study::local_errors`], [`study::convergence_study`] |
//!
//! `cargo run --release -p ab-sampled --example convergence` prints the convergence tables.
#![deny(missing_docs)]

pub mod exact;
pub mod study;

pub use ab_model::{
    AbCoefficients, AbError, AbModel, History, InputModel, InputTerm, MAX_ORDER, Prediction,
    Rational, Sample, Staged, StateSample, ab_increment,
};
/// The plant-free Adams-Bashforth layer (re-exported from `ab-model`).
pub use ab_model::{coefficients, history, model};
pub use exact::{EstimatedStep, ExactSampler, Method, SamplerWarm};

use vehicle_dynamics::{KinematicsError, Plant, State, Tau, TimeFunction, VehicleModel, j_matrix};

/// Samples a plant at t_n for the Adams-Bashforth model: Ḡ from the plant's right-hand side with
/// τ = 0 (eq 8 without the input, disturbances included), H = J(η)ν (eq 9; the current ν_c is not
/// part of the model).
///
/// # Errors
/// At the Euler singularity.
pub fn sample_plant<V, Tc, Vc>(
    plant: &Plant<V, Tc, Vc>,
    t: f64,
    x: &State,
) -> Result<StateSample, KinematicsError>
where
    V: VehicleModel,
    Tc: TimeFunction,
    Vc: TimeFunction,
{
    let d = plant.derivative(t, x, &Tau::zeros())?;
    Ok(StateSample {
        eta: x.eta,
        nu: x.nu,
        h: j_matrix(&x.eta)? * x.nu.as_vector(),
        data: d.fixed_rows::<6>(6).into_owned(),
    })
}

impl From<AbError> for SampledError {
    fn from(e: AbError) -> Self {
        match e {
            AbError::InvalidOrder { order, max } => Self::InvalidOrder { order, max },
            AbError::InvalidStep { h } => Self::InvalidStep { h },
            other => Self::Model(other),
        }
    }
}

/// Why a sampled-data computation could not be done.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SampledError {
    /// The Adams-Bashforth order is outside 1 ≤ s ≤ [`MAX_ORDER`].
    #[error("Adams-Bashforth order s = {order} is not supported (1 ≤ s ≤ {max})")]
    InvalidOrder {
        /// The order asked for.
        order: usize,
        /// [`MAX_ORDER`].
        max: usize,
    },
    /// A period or substep that is not a finite positive number.
    #[error("the sampling period (or substep) must be finite and > 0, got {h}")]
    InvalidStep {
        /// The value given.
        h: f64,
    },
    /// Another refusal of the Adams-Bashforth model (`ab-model`).
    #[error(transparent)]
    Model(AbError),
    /// The kinematics failed (Euler singularity) at time `t`.
    #[error("at t = {t} s: {source}")]
    Kinematics {
        /// When (s).
        t: f64,
        /// What.
        source: KinematicsError,
    },
    /// The adaptive integrator's step collapsed (or it took too many steps) at time `t`: the
    /// trajectory is diverging or the tolerance is below round-off.
    #[error("the exact sampler could not meet its tolerance at t = {t} s (step size collapsed)")]
    StepLimit {
        /// When (s).
        t: f64,
    },
    /// RK4 would need more than [`exact::MAX_RK4_SUBSTEPS`] substeps for one period.
    #[error(
        "max_substep = {max_substep:e} s gives {:e} substeps per period of {h} s; at most {} are allowed",
        (h / max_substep).ceil(),
        exact::MAX_RK4_SUBSTEPS
    )]
    TooManySubsteps {
        /// The period (s).
        h: f64,
        /// The substep asked for (s).
        max_substep: f64,
    },
    /// An RK4 substep that is not a finite positive number.
    #[error("max_substep must be finite and > 0, got {max_substep}")]
    InvalidSubstep {
        /// The value given.
        max_substep: f64,
    },
    /// An adaptive method's tolerance outside [`exact::MIN_TOLERANCE`], [`exact::MAX_TOLERANCE`].
    #[error(
        "tolerance must lie in [{:e}, {:e}], got {tolerance:e}",
        exact::MIN_TOLERANCE,
        exact::MAX_TOLERANCE
    )]
    InvalidTolerance {
        /// The value given.
        tolerance: f64,
    },
    /// The state became NaN or infinite.
    #[error("the state became non-finite at t = {t} s")]
    NonFinite {
        /// When (s).
        t: f64,
    },
}

/// The README's examples, compiled and run as doctests (so the published README cannot rot).
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
