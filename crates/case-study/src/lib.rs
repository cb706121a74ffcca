//! # case-study
//!
//! The paper's §7 case study as an application: a 6-DOF ROV sampling manoeuvre in the water
//! column and on the sea bottom, BlueROV2 Heavy (von Benzon et al. 2022) as the plant, h = 0.1 s,
//! s = 1, the controller knowing only M and starting from U = 0 — plus the report's studies
//! (baselines, an ablation, the residual against (h, s), measurement noise, thrusters, a second
//! vehicle), the back-to-back benchmark and the paper's figures.
//!
//! The closed loop, the scenario files and the baselines are the `closed-loop` crate's, the
//! sweeps `monte-carlo`'s, the drawing `figures`'. This crate is the three executables
//! (`case-study`, `benchmark`, `montecarlo`) and what only they need: the command lines, the
//! report, the benchmark and the output folders' layout.
//!
//! `cargo run --release -p case-study` runs the embedded scenario
//! (`closed_loop::scenario::DEFAULT_SCENARIO`) and writes `out/case-study/`: `samples.csv`,
//! `summary.json`, `report.md`, `studies.json` and the figures (SVG and PNG). `--help` lists the
//! options.
#![deny(missing_docs)]

pub mod benchmark;
pub mod error;
pub mod folders;
pub mod plots;
pub mod progress;
pub mod report;

pub use error::Error;

/// The how-to guides' Rust, compiled and run as doctests (so the pages cannot rot).
#[cfg(doctest)]
#[doc = include_str!("../../../docs/how-to/add-a-vehicle.md")]
struct HowToAddAVehicle;

/// See [`HowToAddAVehicle`].
#[cfg(doctest)]
#[doc = include_str!("../../../docs/how-to/add-a-controller.md")]
struct HowToAddAController;
