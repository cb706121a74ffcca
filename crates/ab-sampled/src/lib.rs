//! # ab-sampled
//!
//! Sampled-data models of vehicle dynamics (the paper's §3, eqs 6–12): the **exact** sampled-data
//! model (the continuous plant of `vehicle-dynamics` integrated accurately over each period h with
//! the input held), the **Adams-Bashforth** one-step-ahead prediction of any order s, and the
//! **local model errors** ε between them.
//!
//! ```
//! use ab_sampled::{AbModel, ExactSampler, InputModel, StateSample};
//! use vehicle_dynamics::{Eta, Nu, Plant, State, Tau, Vehicle, VehicleModel};
//! # let text = r#"( name: "box", source: "doc", mass: 10.0, inertia_cg: Diagonal((0.2, 0.3, 0.4)),
//! #   r_g: (0.0, 0.0, 0.0), added_mass: Diagonal((2.0, 4.0, 6.0, 0.1, 0.1, 0.1)),
//! #   linear_damping: Diagonal((5.0, 5.0, 5.0, 0.5, 0.5, 0.5)),
//! #   quadratic_damping: Diagonal((50.0, 50.0, 50.0, 1.0, 1.0, 1.0)),
//! #   weight: 98.1, buoyancy: 97.0, r_b: (0.0, 0.0, -0.02) )"#;
//! let vehicle = Vehicle::from_ron_str(text, "box.ron")?;
//! let plant = Plant::new(&vehicle);
//! let (h, sampler) = (0.1, ExactSampler::default());
//! let mut model = AbModel::new(2, h, InputModel::ZeroOrderHold)?;
//! let mut x = State::new(Eta::zeros(), Nu::new(0.3, 0.0, 0.0, 0.0, 0.0, 0.1));
//! let tau = Tau::new(5.0, 0.0, 0.0, 0.0, 0.0, 0.2);
//! let minv_tau = vehicle.inverse_mass_matrix() * tau.as_vector();
//! let mut worst = 0.0f64;
//! for n in 0..50 {
//!     let t = n as f64 * h;
//!     model.push_sample(&StateSample::of_plant(&plant, t, &x)?);
//!     let predicted = model.predict(&minv_tau)?;        // eqs (6)-(7)
//!     x = sampler.advance(&plant, t, &x, &tau, h)?;      // the exact sampled-data model
//!     model.record_input(&minv_tau);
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
//! | (6), (7), (10) | [`AbModel::predict`], [`AbModel::nu_increment_parts`], [`InputModel`] |
//! | (8), (9) samples G, H | [`StateSample`] |
//! | (11), (12) ε | [`study::local_errors`], [`study::convergence_study`] |
//!
//! `cargo run --release -p ab-sampled --example convergence` prints the convergence tables.
#![deny(missing_docs)]

pub mod coefficients;
pub mod exact;
pub mod history;
pub mod model;
pub mod study;

pub use coefficients::{AbCoefficients, MAX_ORDER, Rational};
pub use exact::{EstimatedStep, ExactSampler, Method};
pub use history::History;
pub use model::{AbModel, InputModel, Prediction, StateSample, ab_increment};

use vehicle_dynamics::KinematicsError;

/// Why a sampled-data computation could not be done.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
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
    /// A prediction was asked for before the first sample.
    #[error("no sample yet: push the sample at t_n before predicting t_(n+1)")]
    EmptyHistory,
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
    /// The state became NaN or infinite.
    #[error("the state became non-finite at t = {t} s")]
    NonFinite {
        /// When (s).
        t: f64,
    },
}
