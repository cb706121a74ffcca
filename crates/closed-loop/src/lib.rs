//! # closed-loop
//!
//! The closed loop a digital controller flies in, as a library: any vehicle model
//! ([`vehicle_dynamics::VehicleModel`]) under any control law ([`ControlLaw`]: the
//! speed-gradient controller as [`SgLaw`], the field's baselines in [`baselines`], or a law of
//! your own), with sensor models, an estimator, input delay and jitter, thrusters and an
//! allocator, integrated exactly over each sampling period (the exact sampled model (6) of the
//! paper, `ab_sampled::ExactSampler`).
//!
//! [`ClosedLoop`] is the loop: built once from the plant, the law, a reference
//! ([`ReferencePath`]; [`Reference`] builds one from [`PathSpec`] segments) and
//! [`LoopSettings`] (a [`Scenario`] builds it: [`Scenario::closed_loop`]); [`ClosedLoop::step`]
//! flies one period and returns its [`Period`], or how the run ended, a [`Stop`];
//! [`ClosedLoop::run`] flies to the end telling one or several [`Observer`]s every period
//! (records, progress, early stop). A run never panics: it ends with a [`Stop`] — completed,
//! interrupted by an observer, or failed with the typed [`StopReason`] saying when and why. A
//! loop that cannot be built is an error of its constructor, never a run's end.
//!
//! ```
//! use closed_loop::{LoopSettings, PathSpec, Reference, Segment, SgLaw, fly};
//! use sg_adaptive::{Controller, ControllerConfig};
//! use vehicle_dynamics::VehicleModel;
//! use vehicle_dynamics::presets::Preset;
//!
//! let vehicle = Preset::BlueRov2HeavyVonBenzon2022.vehicle();
//! let path = Reference::new(&PathSpec {
//!     start: [0.0; 6],
//!     segments: vec![Segment::Move { to: [1.0, 0.0, 0.5, 0.0, 0.0, 0.0], duration: 10.0 }],
//! })?;
//! // The controller is told M and nothing else of the vehicle.
//! let controller = Controller::new(&ControllerConfig::robust(), vehicle.mass_matrix())?;
//! let run = fly(&vehicle, &mut SgLaw::new(controller), &path, LoopSettings::new())?;
//! assert!(run.records.last().is_some_and(|r| r.eta_err < 0.05));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## Features
//! - `scenario` (default): scenario files in RON ([`scenario`]: [`Scenario`], built once and
//!   validated, what runs is what was validated) and the robustness searches over them
//!   ([`robustness`]).
#![deny(missing_docs)]

pub mod actuation;
pub mod band;
pub mod baselines;
pub mod ensemble;
pub mod law;
pub mod output;
pub mod path;
pub mod records;
#[cfg(feature = "scenario")]
pub mod robustness;
#[cfg(feature = "scenario")]
pub mod scenario;
pub mod sensors;
pub mod simulation;
pub mod summary;
pub mod timing;

/// The shipped vehicles, by name: `vehicle-dynamics`'s presets (the same files as
/// `fixtures/vehicles/`).
pub const BUILTIN_VEHICLES: &[(&str, &str)] = &[
    (
        "bluerov2_heavy_vonbenzon2022",
        vehicle_dynamics::presets::Preset::BlueRov2HeavyVonBenzon2022.ron_text(),
    ),
    (
        "bluerov2_heavy_wu2018",
        vehicle_dynamics::presets::Preset::BlueRov2HeavyWu2018.ron_text(),
    ),
    (
        "rexrov_berg2012",
        vehicle_dynamics::presets::Preset::RexRovBerg2012.ron_text(),
    ),
];

pub use actuation::{Actuation, ActuationError, ActuatorSpec, Feedback};
pub use law::{ControlLaw, LawError, LawOutput, SgLaw, plain_output};
pub use path::{CircleHeading, PathSpec, Reference, Segment};
pub use records::{ActuationRecord, Record, RunResult, Stop, StopReason};
#[cfg(feature = "scenario")]
pub use scenario::{
    RunOptions, Scenario, ScenarioSpec, SetupError, plant_mass, run_config, run_law, run_scenario,
};
pub use sensors::{NoiseSpec, SensorSpec, SensorSuite};
pub use simulation::{
    ClosedLoop, Collect, FlyError, Limits, LoopError, LoopSettings, MAX_PERIODS, Observer, Period,
    ReferencePath, fly, fly_controller, period_count,
};
pub use summary::{Summary, summarise};
pub use timing::{MAX_INPUT_DELAY_PERIODS, TimingSpec};

/// The README's examples, compiled and run as doctests (so the published README cannot rot).
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
