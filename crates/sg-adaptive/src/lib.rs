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
//! ([`vehicle_kinematics::regressors`]).
//!
//! **Honest by construction.** The crate depends on `vehicle-kinematics` (η, ν, τ, J(η), the
//! regressors) and `ab-model` (the Adams-Bashforth model (7)/(10)) — neither can evaluate a
//! plant. No `Vehicle`, `VehicleParams`, `Plant`, `FactorisedParameters` or `ExactSampler` is in
//! this crate's dependency closure, so none can be named from here; `tests/honesty.rs` checks the
//! closure with `cargo metadata`, and this does not compile:
//!
//! ```compile_fail,E0432
//! // The controller crate offers no path to the plant: the types it re-exports are kinematic.
//! use sg_adaptive::kinematics::Plant;
//! ```
//!
//! ```compile_fail,E0308
//! // Nor can a vehicle be handed to the constructor (it takes the 6×6 M only).
//! let vehicle = vehicle_dynamics::Vehicle::bluerov2_heavy_wu2018();
//! let controller = sg_adaptive::Controller::new(&sg_adaptive::ControllerConfig::case_study(), &vehicle);
//! ```
//!
//! ```
//! use sg_adaptive::{Controller, ControllerConfig, Measurement, ReferencePoint};
//! use sg_adaptive::kinematics::{Eta, Matrix6, Nu, Vector6};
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
//! | (13)–(15) path errors, Q | [`Settings::path_errors`], [`Diagnostics`] |
//! | (16), (20) ΔQ | [`Diagnostics::delta_q`], [`Diagnostics::delta_q_predicted`] |
//! | (17)–(19) τ₁, Ĝ | [`Settings::tau1`], [`Settings::estimate_g`], [`regressor`] |
//! | (24)–(27), (42) τ₂ | [`Settings::quadratic`], [`quadratic`] |
//! | (7), (10) predictions | `ab_model::Staged` (via [`ControllerState::model`]) |
//! | (28)–(29) adaptive laws | [`Settings::speed_gradient_update`] (delayed gradient, normalised) |
//! | (38)–(39) gain conditions | [`ControllerConfig`] validation |
//! | beyond the paper: actuators that do not produce τ | [`Controller::report_applied`] |
//! | beyond the paper: noise, drift | [`estimation`] (filters in front), [`Robust`] (σ-modification, dead zone, projection) |
//!
//! The derivation actually implemented, and every typo of the printed text with its resolution,
//! is in `docs/derivation.md` of the repository.
//!
//! ## Features
//!
//! * `std` (default): the standard library and controller files in RON
//!   ([`ControllerConfig::from_file`], [`ControllerConfig::from_ron_str`]). Without it
//!   (`default-features = false`) the crate is `#![no_std]` with `alloc`, its floating-point
//!   functions from `libm`: a vehicle computer's build. The controller, its configuration in code
//!   ([`ControllerConfig::case_study`] and the public fields), every check of (38)–(39) and the
//!   [`estimation`] filters remain; no step allocates.
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]

extern crate alloc;

pub mod config;
pub mod controller;
/// The state estimators in front of the controller (the `state-estimation` crate, re-exported).
pub use state_estimation as estimation;
pub mod margins;
pub mod quadratic;
pub mod regressor;

/// The Adams-Bashforth model the controller predicts with (re-exported from `ab-model`).
pub use ab_model;
pub use config::{
    ConfigError, ControllerConfig, CoriolisModel, Gain, GammaSpec, MAX_DELAY_PERIODS,
    RegressorPoint, Robust,
};
pub use controller::{
    ControlError, ControlOutput, Controller, ControllerState, Diagnostics, LeanOutput, Measurement,
    PathErrors, Pending, PredictedReference, ReferencePoint, Settings, Update,
};
pub use margins::Margins;
pub use quadratic::{Branch, Quadratic, Tau2Rule};
/// The kinematic types the controller works in (re-exported from `vehicle-kinematics`).
pub use vehicle_kinematics as kinematics;

/// The number of adaptive matrices U₁ … U₁₅ of (19).
pub const N_ADAPTIVE: usize = 15;

/// The README's examples, compiled and run as doctests (so the published README cannot rot).
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
