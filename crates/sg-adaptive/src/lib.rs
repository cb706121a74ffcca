//! # sg-adaptive
//!
//! The digital speed-gradient adaptive path-tracking controller of Jordán & Bustamante (the
//! "paper": *A digital version of the adaptive speed-gradient-based control for complex vehicle
//! dynamics*, §§4–6, eqs 13–42), for any Adams-Bashforth order s.
//!
//! **What the controller knows.** [`Controller::new`] takes the configuration (gains) and the
//! inertia matrix M — nothing else of the vehicle. [`Controller::step`] takes the measured η, ν and
//! the reference. The Coriolis, damping and restoring terms are estimated by 15 adaptive matrices
//! U₁ … U₁₅ acting on regressors that are computed from the measured state alone
//! (`vehicle_dynamics::regressors`). This crate does not use `vehicle_dynamics::Vehicle`,
//! `VehicleParams` or `FactorisedParameters`; a test (`tests/tidy.rs`) keeps it so.
//!
//! ```
//! use sg_adaptive::{Controller, ControllerConfig, Measurement, ReferencePoint};
//! use vehicle_dynamics::{Eta, Matrix6, Nu, Vector6};
//!
//! let mass = Matrix6::from_diagonal(&Vector6::new(19.9, 20.6, 32.2, 0.45, 0.37, 0.59));
//! let mut controller = Controller::new(&ControllerConfig::case_study(), &mass)?;
//! let hold = ReferencePoint { eta: Eta::new(0.0, 0.0, 5.0, 0.0, 0.0, 0.0), eta_dot: Vector6::zeros() };
//! let measured = Measurement { eta: Eta::new(0.1, 0.0, 5.0, 0.0, 0.0, 0.0), nu: Nu::zeros() };
//! let out = controller.step(&measured, &hold, &hold)?;
//! assert!(out.tau.surge() < 0.0); // pushes back towards the reference
//! println!("{:?} branch, Q = {:.3e}", out.diagnostics.branch, out.diagnostics.q);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! | paper | here |
//! |---|---|
//! | (13)–(15) path errors, Q | [`Controller::step`], [`Diagnostics`] |
//! | (16), (20) ΔQ | [`Diagnostics::delta_q`], [`Diagnostics::delta_q_predicted`] |
//! | (17)–(19) τ₁, Ĝ | [`Controller::step`], [`regressor`] |
//! | (21)–(27), (42) τ₂ | [`quadratic`] |
//! | (28)–(29) adaptive laws | [`Controller::step`] (delayed gradient, normalised) |
//! | (38)–(39) gain conditions | [`ControllerConfig`] validation |
//!
//! The derivation actually implemented, and every typo of the printed text with its resolution,
//! is in `docs/derivation.md` of the repository.
#![deny(missing_docs)]

pub mod config;
pub mod controller;
pub mod quadratic;
pub mod regressor;

pub use config::{ConfigError, ControllerConfig, Gain, GammaSpec};
pub use controller::{
    ControlError, ControlOutput, Controller, Diagnostics, Measurement, ReferencePoint,
};
pub use quadratic::{Branch, Quadratic, Tau2Rule};

/// The number of adaptive matrices U₁ … U₁₅ of (19).
pub const N_ADAPTIVE: usize = 15;
