//! # case-study
//!
//! The paper's §7 case study made real: a 6-DOF ROV sampling manoeuvre in the water column and on
//! the sea bottom, BlueROV2 Heavy (von Benzon et al. 2022) as the plant, h = 0.1 s, s = 1, the
//! controller knowing only M and starting from U = 0 — plus baselines, an ablation, the residual
//! against (h, s), measurement noise and a second vehicle.
//!
//! `cargo run --release -p case-study` runs the embedded scenario ([`scenario::DEFAULT_SCENARIO`])
//! and writes `out/case-study/`: `samples.csv`, `summary.json`, `report.md`, `studies.json` and
//! the figures (SVG and PNG). `--help` lists the options.
#![deny(missing_docs)]

pub mod baselines;
pub mod benchmark;
pub mod montecarlo;
pub mod output;
pub mod plots;
pub mod report;
pub mod robustness;
pub mod scenario;
pub mod sensors;
pub mod simulate;
pub mod summary;

pub use scenario::{Scenario, ScenarioSpec};
pub use simulate::{Outcome, Record, RunOptions, RunResult, run_scenario};
pub use summary::{Summary, summarise};

/// Why a scenario could not be set up. Nothing has run when one of these is returned.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The scenario file could not be read.
    #[error("cannot read scenario {path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// The reason.
        message: String,
    },
    /// Malformed RON, an unknown or a missing field.
    #[error("{origin}:{line}:{column}: {message}")]
    Parse {
        /// The file.
        origin: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the parser said.
        message: String,
    },
    /// A value that parses but cannot be used.
    #[error("{origin}: field `{field}`: {problem}")]
    Invalid {
        /// The file.
        origin: String,
        /// The field.
        field: String,
        /// What is wrong, with the value.
        problem: String,
    },
    /// The vehicle file is invalid.
    #[error(transparent)]
    Vehicle(#[from] vehicle_dynamics::VehicleError),
    /// An unknown builtin vehicle.
    #[error("unknown builtin vehicle `{name}` (known: {known})")]
    UnknownVehicle {
        /// The name given.
        name: String,
        /// The shipped names.
        known: String,
    },
}

/// The how-to guides' Rust, compiled and run as doctests (so the pages cannot rot).
#[cfg(doctest)]
#[doc = include_str!("../../../docs/how-to/add-a-vehicle.md")]
struct HowToAddAVehicle;

/// See [`HowToAddAVehicle`].
#[cfg(doctest)]
#[doc = include_str!("../../../docs/how-to/add-a-controller.md")]
struct HowToAddAController;
