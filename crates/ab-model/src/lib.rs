//! # ab-model
//!
//! The Adams-Bashforth layer of the paper's §3 that needs no plant: the coefficients of any order s
//! in exact rational arithmetic ([`AbCoefficients`]), fixed-size sample histories on the stack
//! ([`History`]), and the one-step-ahead prediction (7)/(10) ([`AbModel`]) — the one
//! implementation of those equations in the workspace, used both by the model-error study of
//! `ab-sampled` and by the controller of `sg-adaptive`.
//!
//! The crate depends on `vehicle-kinematics` only: it can be used by a controller without giving it
//! a way to evaluate the plant. The exact sampled-data model (the plant integrated over a period)
//! lives in `ab-sampled`, which re-exports this crate.
//!
//! ```
//! use ab_model::{AbModel, InputModel, StateSample};
//! use vehicle_kinematics::{Eta, Nu, Vector6};
//!
//! // ν̇ = Ḡ + M⁻¹τ with a constant Ḡ: every order integrates it exactly.
//! let mut model = AbModel::<6>::new(3, 0.1, InputModel::ZeroOrderHold)?;
//! let (g_bar, minv_tau) = (Vector6::repeat(0.5), Vector6::repeat(0.25));
//! let mut nu = Nu::zeros();
//! for _ in 0..5 {
//!     let sample = StateSample { eta: Eta::zeros(), nu, h: Vector6::zeros(), data: g_bar };
//!     let staged = model.stage(&sample);                  // the sample at t_n
//!     nu = staged.predict(&minv_tau).nu;                  // eqs (7), (10)
//!     model.commit(&sample, &minv_tau);                    // and the input applied
//! }
//! assert!((nu.u() - 5.0 * 0.1 * 0.75).abs() < 1e-15);
//! # Ok::<(), ab_model::AbError>(())
//! ```
//!
//! ## Features
//!
//! * `std` (default): the standard library. Without it the crate is `#![no_std]` (with `alloc`),
//!   its floating-point functions from `libm` through nalgebra's `ComplexField`.
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]

extern crate alloc;

pub mod coefficients;
pub mod history;
pub mod model;

pub use coefficients::{AbCoefficients, MAX_ORDER, Rational};
pub use history::History;
pub use model::{
    AbModel, InputModel, InputTerm, Prediction, Sample, Staged, StateSample, ab_increment,
};

/// Why an Adams-Bashforth model could not be built.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum AbError {
    /// The Adams-Bashforth order is outside 1 ≤ s ≤ [`MAX_ORDER`].
    #[error("Adams-Bashforth order s = {order} is not supported (1 ≤ s ≤ {max})")]
    InvalidOrder {
        /// The order asked for.
        order: usize,
        /// [`MAX_ORDER`].
        max: usize,
    },
    /// A period that is not a finite positive number.
    #[error("the sampling period must be finite and > 0, got {h}")]
    InvalidStep {
        /// The value given.
        h: f64,
    },
}

/// The README's examples, compiled and run as doctests (so the published README cannot rot).
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
