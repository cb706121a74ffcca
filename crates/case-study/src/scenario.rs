//! Scenarios in RON: the plant, the controller configuration and the reference path, built from
//! segments a user can write.
//!
//! The reference η_r(t) is a chain of segments from a start pose. Each `Move` blends from the pose
//! where the previous segment ended to its target with the minimum-jerk profile
//! σ(u) = 10u³ − 15u⁴ + 6u⁵, u = (t − t₀)/T: η_r, η̇_r and η̈_r are continuous (C², zero velocity and
//! acceleration at both ends) and η̇_r is analytic. `Hold` keeps the pose. `Sway` adds a smooth
//! oscillation (e.g. of roll and pitch) on top of a held pose, tapered in and out so the chain stays
//! C².

use crate::SetupError;
use serde::{Deserialize, Serialize};
use sg_adaptive::{ControllerConfig, ReferencePoint};
use std::path::{Path, PathBuf};
use vehicle_dynamics::presets::Preset;
use vehicle_dynamics::thrusters::{AllocatorKind, ThrustModel, ThrusterLayout};
use vehicle_dynamics::{Eta, Vector6, Vehicle, VehicleParams};

/// The shipped vehicles, by name: `vehicle-dynamics`'s presets (the same files as
/// `fixtures/vehicles/`).
pub const BUILTIN_VEHICLES: &[(&str, &str)] = &[
    (
        "bluerov2_heavy_vonbenzon2022",
        Preset::BlueRov2HeavyVonBenzon2022.ron_text(),
    ),
    (
        "bluerov2_heavy_wu2018",
        Preset::BlueRov2HeavyWu2018.ron_text(),
    ),
    ("rexrov_berg2012", Preset::RexRovBerg2012.ron_text()),
];

/// The paper's case study, embedded.
pub const DEFAULT_SCENARIO: &str = include_str!("../scenarios/paper.ron");

/// The most sampling periods a scenario may have: its records are kept in memory (≈ 300 bytes a
/// period), so this bounds a run at ≈ 300 MB. One hour at h = 0.01 s is 360 000 periods.
pub const MAX_PERIODS: usize = 1_000_000;

/// The most RK4 substeps per sampling period (`PlantIntegrator::Rk4`).
pub const MAX_SUBSTEPS: usize = 100_000;

/// The tightest tolerance of the adaptive plant integrators: below it the local error test asks
/// for less than the round-off of a step and the step size collapses.
pub const MIN_TOLERANCE: f64 = 1e-15;

/// Pitch beyond which a pose is refused (rad): the Euler kinematics are singular at ±90°.
pub const MAX_PITCH: f64 = 1.4;

/// A 64-bit FNV-1a hash of bytes, as 16 hex digits: the content hash recorded for input files.
pub fn content_hash(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// An input that a scenario was built from, with the hash of its content.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct InputFile {
    /// The file (or the name of an embedded text).
    pub name: String,
    /// [`content_hash`] of its bytes.
    pub hash: String,
}

/// Where a vehicle comes from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum VehicleSource {
    /// A shipped vehicle by name (see [`BUILTIN_VEHICLES`]).
    Builtin(String),
    /// A vehicle file; a relative path is taken from the scenario file's folder.
    File(PathBuf),
}

/// One piece of the reference path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Segment {
    /// Keep the current pose for `duration` seconds.
    Hold {
        /// Seconds.
        duration: f64,
    },
    /// Minimum-jerk blend to `to` = [x, y, z, φ, θ, ψ] over `duration` seconds.
    Move {
        /// Target pose (m, rad).
        to: [f64; 6],
        /// Seconds.
        duration: f64,
    },
    /// A circle (or helix) in the horizontal plane from the current pose, timed by a minimum-jerk
    /// profile of the angle (at rest at both ends): `turns` turns (> 0 clockwise seen from above,
    /// i.e. ψ increasing in NED; < 0 anticlockwise) of radius `radius`, changing depth by `rise`
    /// (m, > 0 descends). `heading`: `Along` the path (the centre abeam, on the side of the turn)
    /// or `Inward`, facing the centre (which is then ahead: an inspection orbit around a pile).
    /// Roll and pitch are held.
    Circle {
        /// Radius (m).
        radius: f64,
        /// Turns (signed).
        turns: f64,
        /// Depth change (m, + down).
        #[serde(default)]
        rise: f64,
        /// Where the vehicle points.
        #[serde(default)]
        heading: CircleHeading,
        /// Seconds.
        duration: f64,
    },
    /// Hold the pose with a smooth oscillation added: amplitude `amplitude` (per DOF), period
    /// `period` (s), tapered in and out by sin²(πu) so that the ends are at rest.
    Sway {
        /// Amplitude per DOF (m, rad).
        amplitude: [f64; 6],
        /// Oscillation period (s).
        period: f64,
        /// Seconds.
        duration: f64,
    },
}

/// Where a vehicle on a [`Segment::Circle`] points.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum CircleHeading {
    /// Along the path (surge along the circle; the shape of UUV Simulator's helix tutorials).
    #[default]
    Along,
    /// At the centre (sway along the circle: an inspection orbit around a monopile).
    Inward,
}

impl Segment {
    fn duration(&self) -> f64 {
        match self {
            Self::Hold { duration }
            | Self::Move { duration, .. }
            | Self::Sway { duration, .. }
            | Self::Circle { duration, .. } => *duration,
        }
    }
}

/// The circle of a [`Segment::Circle`] started at `from`: its centre (x, y), the bearing of the
/// vehicle seen from the centre at the start, the total angle, the rise and the heading offset.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Arc {
    centre: [f64; 2],
    radius: f64,
    bearing0: f64,
    angle: f64,
    rise: f64,
}

impl Arc {
    fn new(from: &Vector6, radius: f64, turns: f64, rise: f64, heading: CircleHeading) -> Self {
        let psi = from[5];
        let angle = 2.0 * std::f64::consts::PI * turns;
        let (sp, cp) = psi.sin_cos();
        let (centre, bearing0) = match heading {
            CircleHeading::Along => {
                // Centre abeam on the side of the turn: starboard (−sin ψ, cos ψ) for ψ increasing.
                let side = turns.signum();
                (
                    [from[0] - side * radius * sp, from[1] + side * radius * cp],
                    psi - side * std::f64::consts::FRAC_PI_2,
                )
            }
            CircleHeading::Inward => (
                [from[0] + radius * cp, from[1] + radius * sp],
                psi + std::f64::consts::PI,
            ),
        };
        Self {
            centre,
            radius,
            bearing0,
            angle,
            rise,
        }
    }

    /// Pose and its time derivative at angle fraction s with ṡ = ds.
    fn at(&self, from: &Vector6, s: f64, ds: f64) -> (Vector6, Vector6) {
        let b = self.bearing0 + self.angle * s;
        let (sb, cb) = b.sin_cos();
        let db = self.angle * ds;
        let mut pose = *from;
        pose[0] = self.centre[0] + self.radius * cb;
        pose[1] = self.centre[1] + self.radius * sb;
        pose[2] = from[2] + self.rise * s;
        pose[5] = from[5] + self.angle * s;
        let mut rate = Vector6::zeros();
        rate[0] = -self.radius * sb * db;
        rate[1] = self.radius * cb * db;
        rate[2] = self.rise * ds;
        rate[5] = db;
        (pose, rate)
    }
}

/// The reference path of a scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathSpec {
    /// The pose at t = 0 (m, rad).
    pub start: [f64; 6],
    /// The segments, in order.
    pub segments: Vec<Segment>,
}

/// Gaussian measurement noise on η and ν (per DOF standard deviations).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseSpec {
    /// σ of the η measurement (m, rad).
    pub eta_sigma: [f64; 6],
    /// σ of the ν measurement (m/s, rad/s).
    pub nu_sigma: [f64; 6],
    /// Seed of the ChaCha8 generator.
    pub seed: u64,
}

/// What the controller is told about the wrench the thrusters produced
/// (`sg_adaptive::Controller::report_applied`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Feedback {
    /// The wrench the thrusters produced over the period (their mean thrust through B): thrust
    /// measured, e.g. from the ESCs' RPM.
    #[default]
    Measured,
    /// The allocator's achieved wrench B f (limits known, lag and deadband not measured).
    Allocated,
    /// Nothing: the controller assumes its τ was applied (what a controller that ignores its
    /// actuators does; the adaptation then learns the shortfall as if it were the vehicle).
    NotTold,
}

impl Feedback {
    /// A short name for tables.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Measured => "told (measured thrust)",
            Self::Allocated => "told (allocator's wrench)",
            Self::NotTold => "not told",
        }
    }
}

/// Thruster-limited actuation: the controller's τ goes through an allocator and the vehicle's
/// thrusters (limits, lag, deadband) before the plant. Needs a vehicle with `thrusters`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorSpec {
    /// The allocator (default: the exact box-constrained least squares).
    #[serde(default)]
    pub allocator: AllocatorKind,
    /// Replace every thruster's limits (e.g. `Some(T200(volts: 12.0))`); default: the vehicle
    /// file's.
    #[serde(default)]
    pub model: Option<ThrustModel>,
    /// Replace every thruster's lag time constant (s).
    #[serde(default)]
    pub lag: Option<f64>,
    /// Replace every thruster's deadband (N).
    #[serde(default)]
    pub deadband: Option<f64>,
    /// What the controller is told of the applied wrench.
    #[serde(default)]
    pub feedback: Feedback,
    /// Command each thruster so that its mean thrust over the period equals the allocation (a
    /// lead compensation of the lag; `ThrusterBank::lag_compensated`). Default false.
    #[serde(default)]
    pub lag_compensation: bool,
}

/// The validated actuation of a scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Actuation {
    /// The thrusters as flown (the vehicle's, with the scenario's replacements).
    pub layout: ThrusterLayout,
    /// The allocator.
    pub allocator: AllocatorKind,
    /// What the controller is told.
    pub feedback: Feedback,
    /// Lead compensation of the thrusters' lag.
    pub lag_compensation: bool,
}

impl Actuation {
    /// Builds the actuation of `spec` on the vehicle's thrusters.
    ///
    /// # Errors
    /// The vehicle has no thrusters, or a replacement is invalid (with the value).
    pub fn new(spec: &ActuatorSpec, vehicle: &Vehicle) -> Result<Self, String> {
        let base = vehicle.thrusters().ok_or_else(|| {
            format!(
                "the vehicle `{}` has no `thrusters`: add them to its file, or remove `actuators` for ideal actuation",
                vehicle.name()
            )
        })?;
        let mut layout = base.clone();
        if let Some(model) = spec.model {
            layout = layout
                .with_model(model)
                .map_err(|e| format!("model: {e}"))?;
        }
        if spec.lag.is_some() || spec.deadband.is_some() {
            layout = layout
                .with_dynamics(spec.lag, spec.deadband)
                .map_err(|e| e.to_string())?;
        }
        Ok(Self {
            layout,
            allocator: spec.allocator,
            feedback: spec.feedback,
            lag_compensation: spec.lag_compensation,
        })
    }
}

/// The estimator in front of the controller (`sg_adaptive::estimation`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorSpec {
    /// Constant-velocity (`Kinematic`) or the controller's own prediction (`Model`).
    pub kind: sg_adaptive::estimation::EstimatorKind,
    /// The sensors' σ per channel, η then ν (default: the scenario's `sensors` or `noise`
    /// levels — what the filter is told to expect).
    #[serde(default)]
    pub measurement_sigma: Option<[f64; 12]>,
    /// σ of the unmodelled acceleration per DOF (default: [`default_acceleration_sigma`]).
    #[serde(default)]
    pub acceleration_sigma: Option<[f64; 6]>,
    /// `ForceInput` only: the random walk of the unknown acceleration per DOF (σ per √s;
    /// default [`DEFAULT_BIAS_WALK`]).
    #[serde(default)]
    pub bias_walk: Option<[f64; 6]>,
}

/// The default unmodelled-acceleration σ of an estimator of `kind` (m/s², rad/s² per DOF): for
/// the kinematic filter, the accelerations of the case study's manoeuvres; for the model-based
/// filter, the controller's prediction errors, smaller once adapted.
pub fn default_acceleration_sigma(kind: sg_adaptive::estimation::EstimatorKind) -> [f64; 6] {
    match kind {
        sg_adaptive::estimation::EstimatorKind::Kinematic => [0.25; 6],
        sg_adaptive::estimation::EstimatorKind::Model => [0.1; 6],
        sg_adaptive::estimation::EstimatorKind::ForceInput => [0.1; 6],
    }
}

/// When a run is declared diverged.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// ‖η̃‖ beyond this (m and rad together) ends the run.
    pub max_path_error: f64,
    /// ‖ν‖ beyond this ends the run.
    pub max_speed: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_path_error: 20.0,
            max_speed: 10.0,
        }
    }
}

/// The loop's timing: when each command reaches the vehicle. τ_n, computed at t_n, acts from
/// t_n + δ_n until the next command arrives (the plant integrated piecewise inside the period:
/// exact zero-order hold with the switch), with δ_n = `input_delay` + `jitter` × U[0, 1) drawn per
/// period. Commands keep their order (a command cannot overtake the one before it).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimingSpec {
    /// The input delay δ (s), 0 ≤ δ; δ + jitter ≤ [`MAX_INPUT_DELAY_PERIODS`] periods.
    #[serde(default)]
    pub input_delay: f64,
    /// The jitter bound (s): δ_n is drawn uniformly in [δ, δ + jitter) each period. 0 = none.
    #[serde(default)]
    pub jitter: f64,
    /// Seed of the jitter's ChaCha8 generator (its own stream: noise and sensors unchanged).
    #[serde(default)]
    pub seed: u64,
}

/// The longest input delay (δ + jitter) a scenario may state, in control periods.
pub const MAX_INPUT_DELAY_PERIODS: f64 = 10.0;

impl TimingSpec {
    /// No delay: today's loop, bit for bit.
    pub fn is_none(&self) -> bool {
        self.input_delay == 0.0 && self.jitter == 0.0
    }

    /// A constant input delay of `delay` seconds.
    pub fn delay(delay: f64) -> Self {
        Self {
            input_delay: delay,
            ..Self::default()
        }
    }

    /// What is wrong with the values at control period `h`, if anything: (field, problem).
    ///
    /// # Errors
    /// The field and the value.
    pub fn validate(&self, h: f64) -> Result<(), (String, String)> {
        for (name, v) in [("input_delay", self.input_delay), ("jitter", self.jitter)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err((
                    format!("timing.{name}"),
                    format!("must be finite and ≥ 0 (s), got {v}"),
                ));
            }
        }
        let total = self.input_delay + self.jitter;
        let bound = MAX_INPUT_DELAY_PERIODS * h;
        if total > bound {
            return Err((
                "timing.input_delay".into(),
                format!(
                    "input_delay + jitter = {total} s exceeds the bound of {MAX_INPUT_DELAY_PERIODS} periods = {bound} s"
                ),
            ));
        }
        Ok(())
    }
}

fn is_default_timing(t: &TimingSpec) -> bool {
    *t == TimingSpec::default()
}

fn default_band() -> f64 {
    1e-2
}

/// How the plant is integrated over each period (the exact sampled-data model).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum PlantIntegrator {
    /// Adaptive Dormand–Prince 5(4) with this tolerance (3e-12 holds ≤ 1e-9 per period).
    DormandPrince {
        /// atol = rtol.
        tolerance: f64,
    },
    /// Adaptive DOP853 (8th order) with this tolerance.
    Dop853 {
        /// atol = rtol.
        tolerance: f64,
    },
    /// Fixed-step RK4 with substeps of at most `max_substep` seconds (cheaper, less accurate
    /// where a velocity crosses zero).
    Rk4 {
        /// Seconds.
        max_substep: f64,
    },
}

impl Default for PlantIntegrator {
    /// DOP853 at 3e-13 (≤ 1e-9 per period along the case study), as `ab_sampled::ExactSampler`.
    fn default() -> Self {
        Self::Dop853 { tolerance: 3e-13 }
    }
}

impl PlantIntegrator {
    /// The sampler.
    pub fn sampler(&self) -> ab_sampled::ExactSampler {
        ab_sampled::ExactSampler {
            method: match *self {
                Self::DormandPrince { tolerance } => {
                    ab_sampled::Method::DormandPrince { tolerance }
                }
                Self::Dop853 { tolerance } => ab_sampled::Method::Dop853 { tolerance },
                Self::Rk4 { max_substep } => ab_sampled::Method::Rk4 { max_substep },
            },
        }
    }
    /// What is wrong with the integrator's setting for a sampling period `h`, if anything: an
    /// adaptive tolerance must lie in [[`MIN_TOLERANCE`], 1e-2]; an RK4 substep must be finite,
    /// > 0 and give at most [`MAX_SUBSTEPS`] substeps per period.
    ///
    /// # Errors
    /// The problem, with the value.
    pub fn validate(&self, h: f64) -> Result<(), String> {
        match *self {
            Self::DormandPrince { tolerance } | Self::Dop853 { tolerance } => {
                if !(MIN_TOLERANCE..=1e-2).contains(&tolerance) {
                    return Err(format!(
                        "tolerance must lie in [{MIN_TOLERANCE:e}, 1e-2], got {tolerance:e}"
                    ));
                }
            }
            Self::Rk4 { max_substep } => {
                if !(max_substep.is_finite() && max_substep > 0.0) {
                    return Err(format!(
                        "max_substep must be finite and > 0, got {max_substep}"
                    ));
                }
                let n = (h / max_substep).ceil();
                if n > MAX_SUBSTEPS as f64 {
                    return Err(format!(
                        "max_substep = {max_substep:e} s gives {n:e} substeps per period of {h} s; at most {MAX_SUBSTEPS} are allowed"
                    ));
                }
            }
        }
        Ok(())
    }
}

/// A scenario's `controller`: a `ControllerConfig` written out, or a preset's name.
fn controller_or_preset<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<ControllerConfig, D::Error> {
    struct Either;
    impl<'de> serde::de::Visitor<'de> for Either {
        type Value = ControllerConfig;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            write!(
                f,
                "a controller configuration (k_p: …, …) or a preset's name, one of {:?}",
                ControllerConfig::PRESETS
            )
        }
        fn visit_str<E: serde::de::Error>(self, name: &str) -> Result<ControllerConfig, E> {
            ControllerConfig::preset(name).ok_or_else(|| {
                E::custom(format!(
                    "unknown controller preset {name:?}; the presets are {:?}",
                    ControllerConfig::PRESETS
                ))
            })
        }
        fn visit_map<A: serde::de::MapAccess<'de>>(
            self,
            map: A,
        ) -> Result<ControllerConfig, A::Error> {
            ControllerConfig::deserialize(serde::de::value::MapAccessDeserializer::new(map))
        }
    }
    d.deserialize_any(Either)
}

/// A scenario file.
///
/// `#[non_exhaustive]` (fields are added, as `timing` was): start from a file or
/// [`Scenario::paper`]'s spec and change fields.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct ScenarioSpec {
    /// A title.
    pub name: String,
    /// The plant.
    pub vehicle: VehicleSource,
    /// What the controller is told M is (default: the plant's own M). The controller never sees
    /// anything else of the vehicle.
    #[serde(default)]
    pub controller_mass_from: Option<VehicleSource>,
    /// The controller's configuration (see `sg_adaptive::ControllerConfig`): its fields, or the
    /// name of a preset (`"robust"`, `"paper"`, `"case_study"`: `ControllerConfig::preset`).
    #[serde(deserialize_with = "controller_or_preset")]
    pub controller: ControllerConfig,
    /// The reference path.
    pub path: PathSpec,
    /// The vehicle's initial pose minus the reference's at t = 0.
    #[serde(default)]
    pub initial_offset: [f64; 6],
    /// The vehicle's initial velocity ν(0).
    #[serde(default)]
    pub initial_velocity: [f64; 6],
    /// Measurement noise (default: none): white, at the control rate. For rates, biases,
    /// dropouts and delay use `sensors` instead (not both).
    #[serde(default)]
    pub noise: Option<NoiseSpec>,
    /// Sensor models (default: none — the controller measures the true state, or `noise`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensors: Option<crate::sensors::SensorSpec>,
    /// An estimator between the sensors and the controller (default: none — raw measurements).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimator: Option<EstimatorSpec>,
    /// A constant water current ν_c in the body frame (m/s, rad/s), as in (2) (default: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub current: Option<[f64; 6]>,
    /// A constant water current fixed in the earth frame, V_c (NED, m/s): Fossen's irrotational
    /// current, the body-frame ν_c = R(η)ᵀV_c turning with the vehicle (default: none; see
    /// `vehicle_dynamics::Plant::earth_current`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub earth_current: Option<[f64; 3]>,
    /// Divergence limits.
    #[serde(default)]
    pub limits: Limits,
    /// The loop's timing: input delay and jitter (default: none).
    #[serde(default, skip_serializing_if = "is_default_timing")]
    pub timing: TimingSpec,
    /// The residual band of ‖η̃‖ whose entry ends the transient.
    #[serde(default = "default_band")]
    pub residual_band: f64,
    /// How the plant is integrated over each period.
    #[serde(default)]
    pub plant: PlantIntegrator,
    /// Thruster-limited actuation (default: none — τ is applied as commanded, ideal 6-DOF).
    #[serde(default)]
    pub actuators: Option<ActuatorSpec>,
}

/// The default random walk of the force-input filter's unknown acceleration (σ per √s, per DOF).
pub use sg_adaptive::estimation::DEFAULT_BIAS_WALK;

/// The estimator configuration of a scenario: its `estimator` with the defaults filled in from
/// its `sensors` or `noise` levels and [`default_acceleration_sigma`].
pub fn estimator_config(
    spec: &ScenarioSpec,
    e: &EstimatorSpec,
) -> sg_adaptive::estimation::EstimatorConfig {
    let measured = spec
        .sensors
        .as_ref()
        .map(crate::sensors::SensorSpec::sigmas)
        .or_else(|| {
            spec.noise.as_ref().map(|n| {
                core::array::from_fn(|i| {
                    if i < 6 {
                        n.eta_sigma[i]
                    } else {
                        n.nu_sigma[i - 6]
                    }
                })
            })
        })
        .unwrap_or([0.0; 12]);
    sg_adaptive::estimation::EstimatorConfig {
        kind: e.kind,
        measurement_sigma: e.measurement_sigma.unwrap_or(measured),
        acceleration_sigma: e
            .acceleration_sigma
            .unwrap_or_else(|| default_acceleration_sigma(e.kind)),
        // A computation delay of the sensors is compensated by the estimator.
        delayed: spec.sensors.as_ref().is_some_and(|s| s.delay),
        bias_walk: e.bias_walk,
    }
}

/// A validated scenario, ready to run.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// The specification it came from.
    pub spec: ScenarioSpec,
    /// The plant.
    pub vehicle: Vehicle,
    /// The M the controller is given.
    pub controller_mass: vehicle_dynamics::Matrix6,
    /// The reference.
    pub reference: Reference,
    /// The folder relative paths of the scenario are resolved against (the scenario file's).
    pub base_dir: Option<PathBuf>,
    /// The files (and embedded texts) the scenario was built from, with content hashes.
    pub inputs: Vec<InputFile>,
    /// The thrusters and allocator, when the scenario has `actuators`.
    pub actuation: Option<Actuation>,
}

fn load_vehicle(
    source: &VehicleSource,
    base: Option<&Path>,
    inputs: &mut Vec<InputFile>,
) -> Result<Vehicle, SetupError> {
    match source {
        VehicleSource::Builtin(name) => {
            let (_, text) = BUILTIN_VEHICLES
                .iter()
                .find(|(n, _)| n == name)
                .ok_or_else(|| SetupError::UnknownVehicle {
                    name: name.clone(),
                    known: BUILTIN_VEHICLES
                        .iter()
                        .map(|(n, _)| *n)
                        .collect::<Vec<_>>()
                        .join(", "),
                })?;
            inputs.push(InputFile {
                name: format!("builtin vehicle {name}"),
                hash: content_hash(text.as_bytes()),
            });
            Ok(Vehicle::from_ron_str(
                text,
                &format!("builtin vehicle {name}"),
            )?)
        }
        VehicleSource::File(p) => {
            let path = match base {
                Some(b) if p.is_relative() => b.join(p),
                _ => p.clone(),
            };
            let vehicle = Vehicle::from_file(&path)?;
            // Read again for the hash (the file was just read and validated; a failure here is
            // a file changing under us, reported as such).
            let bytes = std::fs::read(&path).map_err(|e| SetupError::Io {
                path: path.display().to_string(),
                message: e.to_string(),
            })?;
            inputs.push(InputFile {
                name: path.display().to_string(),
                hash: content_hash(&bytes),
            });
            Ok(vehicle)
        }
    }
}

impl Scenario {
    /// The embedded paper case study.
    ///
    /// # Errors
    /// Never for the shipped text (a test says so).
    pub fn paper() -> Result<Self, SetupError> {
        Self::from_ron_str(DEFAULT_SCENARIO, "<embedded paper scenario>", None)
    }

    /// Parses and validates a scenario; relative vehicle paths are taken from `base`.
    ///
    /// # Errors
    /// [`SetupError`] naming the file, line:column or field, and the value.
    pub fn from_ron_str(text: &str, origin: &str, base: Option<&Path>) -> Result<Self, SetupError> {
        let spec: ScenarioSpec = ron::from_str(text).map_err(|e| SetupError::Parse {
            origin: origin.to_owned(),
            line: e.span.start.line,
            column: e.span.start.col,
            message: e.code.to_string(),
        })?;
        let mut s = Self::from_spec(spec, origin, base)?;
        s.inputs.insert(
            0,
            InputFile {
                name: origin.to_owned(),
                hash: content_hash(text.as_bytes()),
            },
        );
        Ok(s)
    }

    /// Reads, parses and validates a scenario file.
    ///
    /// # Errors
    /// As [`Scenario::from_ron_str`], or the file cannot be read.
    pub fn from_file(path: &Path) -> Result<Self, SetupError> {
        let text = std::fs::read_to_string(path).map_err(|e| SetupError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_ron_str(&text, &path.display().to_string(), path.parent())
    }

    /// Validates a specification built in code (`origin` names it in errors).
    ///
    /// # Errors
    /// As [`Scenario::from_ron_str`].
    pub fn from_spec(
        spec: ScenarioSpec,
        origin: &str,
        base: Option<&Path>,
    ) -> Result<Self, SetupError> {
        let mut inputs = Vec::new();
        let vehicle = load_vehicle(&spec.vehicle, base, &mut inputs)?;
        let controller_mass = match &spec.controller_mass_from {
            None => *vehicle_dynamics::VehicleModel::mass_matrix(&vehicle),
            Some(src) => {
                *vehicle_dynamics::VehicleModel::mass_matrix(&load_vehicle(src, base, &mut inputs)?)
            }
        };
        let invalid = |field: &str, problem: String| SetupError::Invalid {
            origin: origin.to_owned(),
            field: field.to_owned(),
            problem,
        };
        // The controller configuration is validated by building a controller once.
        sg_adaptive::Controller::new(&spec.controller, &controller_mass)
            .map_err(|e| invalid("controller", e.to_string()))?;
        let h = spec.controller.period;
        spec.timing
            .validate(h)
            .map_err(|(field, problem)| invalid(&field, problem))?;
        if spec.path.segments.is_empty() {
            return Err(invalid(
                "path.segments",
                "at least one segment is needed".into(),
            ));
        }
        if spec.path.start.iter().any(|x| !x.is_finite()) {
            return Err(invalid(
                "path.start",
                format!("non-finite entry in {:?}", spec.path.start),
            ));
        }
        for (i, seg) in spec.path.segments.iter().enumerate() {
            let d = seg.duration();
            if !(d.is_finite() && d > 0.0) {
                return Err(invalid(
                    &format!("path.segments[{i}].duration"),
                    format!("must be finite and > 0, got {d}"),
                ));
            }
            match seg {
                Segment::Move { to, .. } if to.iter().any(|x| !x.is_finite()) => {
                    return Err(invalid(
                        &format!("path.segments[{i}].to"),
                        format!("non-finite entry in {to:?}"),
                    ));
                }
                Segment::Move { to, .. } if to[4].abs() >= MAX_PITCH => {
                    return Err(invalid(
                        &format!("path.segments[{i}].to"),
                        format!(
                            "pitch θ = {} rad is too close to ±90° (Euler singularity); keep |θ| < {MAX_PITCH}",
                            to[4]
                        ),
                    ));
                }
                Segment::Sway {
                    period, amplitude, ..
                } => {
                    if !(period.is_finite() && *period >= 4.0 * h) {
                        return Err(invalid(
                            &format!("path.segments[{i}].period"),
                            format!(
                                "must be ≥ 4h = {} s to be tracked by a controller sampled at h = {h}, got {period}",
                                4.0 * h
                            ),
                        ));
                    }
                    if amplitude.iter().any(|x| !x.is_finite()) {
                        return Err(invalid(
                            &format!("path.segments[{i}].amplitude"),
                            "non-finite entry".into(),
                        ));
                    }
                }
                Segment::Circle {
                    radius,
                    turns,
                    rise,
                    ..
                } => {
                    for (name, v, ok) in [
                        ("radius", *radius, radius.is_finite() && *radius > 0.0),
                        ("turns", *turns, turns.is_finite() && *turns != 0.0),
                        ("rise", *rise, rise.is_finite()),
                    ] {
                        if !ok {
                            return Err(invalid(
                                &format!("path.segments[{i}].{name}"),
                                format!(
                                    "must be finite{}, got {v}",
                                    match name {
                                        "radius" => " and > 0",
                                        "turns" => " and non-zero",
                                        _ => "",
                                    }
                                ),
                            ));
                        }
                    }
                }
                _ => {}
            }
        }
        for (field, v) in [
            ("initial_offset", &spec.initial_offset),
            ("initial_velocity", &spec.initial_velocity),
        ] {
            if v.iter().any(|x| !x.is_finite()) {
                return Err(invalid(field, format!("non-finite entry in {v:?}")));
            }
        }
        if let Some(n) = &spec.noise
            && n.eta_sigma
                .iter()
                .chain(&n.nu_sigma)
                .any(|s| !(s.is_finite() && *s >= 0.0))
        {
            return Err(invalid(
                "noise",
                "standard deviations must be finite and ≥ 0".into(),
            ));
        }
        if spec.noise.is_some() && spec.sensors.is_some() {
            return Err(invalid(
                "sensors",
                "give either `noise` (white, at the control rate) or `sensors`, not both".into(),
            ));
        }
        if let Some(sensors) = &spec.sensors {
            sensors
                .validate(h)
                .map_err(|(field, problem)| invalid(&field, problem))?;
        }
        if let Some(c) = &spec.current
            && c.iter().any(|x| !x.is_finite())
        {
            return Err(invalid("current", format!("non-finite entry in {c:?}")));
        }
        if let Some(c) = &spec.earth_current
            && c.iter().any(|x| !x.is_finite())
        {
            return Err(invalid(
                "earth_current",
                format!("non-finite entry in {c:?}"),
            ));
        }
        if let Some(e) = &spec.estimator {
            crate::simulate::FrontEnd::new(&spec, e, h)
                .map_err(|err| invalid("estimator", err.to_string()))?;
        }
        if !(spec.residual_band.is_finite() && spec.residual_band > 0.0) {
            return Err(invalid(
                "residual_band",
                format!("must be > 0, got {}", spec.residual_band),
            ));
        }
        spec.plant
            .validate(h)
            .map_err(|problem| invalid("plant", problem))?;
        for (field, v) in [
            ("limits.max_path_error", spec.limits.max_path_error),
            ("limits.max_speed", spec.limits.max_speed),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(field, format!("must be finite and > 0, got {v}")));
            }
        }
        // Every pose the reference or the vehicle starts at must stay clear of θ = ±90°: the
        // start, the start plus the initial offset, and each Sway's held pitch plus its amplitude
        // (Move targets are checked above).
        let pitch_check = |field: &str, theta: f64| {
            if theta.abs() >= MAX_PITCH {
                Err(invalid(
                    field,
                    format!(
                        "reaches pitch θ = {theta} rad, too close to ±90° (Euler singularity); keep |θ| < {MAX_PITCH}"
                    ),
                ))
            } else {
                Ok(())
            }
        };
        pitch_check("path.start", spec.path.start[4])?;
        pitch_check(
            "initial_offset",
            spec.path.start[4] + spec.initial_offset[4],
        )?;
        let mut held_pitch = spec.path.start[4];
        for (i, seg) in spec.path.segments.iter().enumerate() {
            match seg {
                Segment::Move { to, .. } => held_pitch = to[4],
                Segment::Sway { amplitude, .. } => pitch_check(
                    &format!("path.segments[{i}].amplitude"),
                    held_pitch.abs() + amplitude[4].abs(),
                )?,
                Segment::Hold { .. } | Segment::Circle { .. } => {}
            }
        }
        // Bound what the run will allocate before anything runs.
        let total: f64 = spec.path.segments.iter().map(Segment::duration).sum();
        let periods = total / h;
        if !(periods.is_finite() && periods <= MAX_PERIODS as f64) {
            return Err(invalid(
                "path.segments",
                format!(
                    "the path lasts {total:e} s, which is {periods:e} periods of h = {h} s; at most {MAX_PERIODS} periods are allowed"
                ),
            ));
        }
        if periods < 2.0 {
            return Err(invalid(
                "path.segments",
                format!(
                    "the path lasts {total} s, less than two periods of h = {h} s: nothing to track"
                ),
            ));
        }
        let actuation = spec
            .actuators
            .as_ref()
            .map(|a| Actuation::new(a, &vehicle))
            .transpose()
            .map_err(|problem| invalid("actuators", problem))?;
        let reference = Reference::new(&spec.path);
        Ok(Self {
            actuation,
            spec,
            vehicle,
            controller_mass,
            reference,
            base_dir: base.map(Path::to_path_buf),
            inputs,
        })
    }

    /// The number of sampling periods of a run.
    pub fn steps(&self) -> usize {
        (self.reference.duration() / self.spec.controller.period).floor() as usize
    }

    /// The vehicle's parameters (for studies that perturb them).
    pub fn vehicle_params(&self) -> &VehicleParams {
        self.vehicle.params()
    }
}

#[derive(Clone, Debug, PartialEq)]
struct Piece {
    t0: f64,
    duration: f64,
    from: Vector6,
    kind: PieceKind,
}

#[derive(Clone, Debug, PartialEq)]
enum PieceKind {
    Hold,
    Move(Vector6),
    Sway { amplitude: Vector6, period: f64 },
    Circle(Arc),
}

/// The reference η_r(t), η̇_r(t) of a [`PathSpec`]; after the last segment the final pose is held.
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    pieces: Vec<Piece>,
    end: Vector6,
    duration: f64,
}

impl Reference {
    /// Builds the reference (the spec is assumed valid).
    pub fn new(path: &PathSpec) -> Self {
        let mut t = 0.0;
        let mut pose = Vector6::from(path.start);
        let mut pieces = Vec::with_capacity(path.segments.len());
        for seg in &path.segments {
            let (kind, next) = match seg {
                Segment::Hold { .. } => (PieceKind::Hold, pose),
                Segment::Move { to, .. } => {
                    (PieceKind::Move(Vector6::from(*to)), Vector6::from(*to))
                }
                Segment::Sway {
                    amplitude, period, ..
                } => (
                    PieceKind::Sway {
                        amplitude: Vector6::from(*amplitude),
                        period: *period,
                    },
                    pose,
                ),
                Segment::Circle {
                    radius,
                    turns,
                    rise,
                    heading,
                    ..
                } => {
                    let arc = Arc::new(&pose, *radius, *turns, *rise, *heading);
                    (PieceKind::Circle(arc), arc.at(&pose, 1.0, 0.0).0)
                }
            };
            pieces.push(Piece {
                t0: t,
                duration: seg.duration(),
                from: pose,
                kind,
            });
            t += seg.duration();
            pose = next;
        }
        Self {
            pieces,
            end: pose,
            duration: t,
        }
    }

    /// The length of the path (s).
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// η_r(t) and η̇_r(t).
    pub fn at(&self, t: f64) -> ReferencePoint {
        let piece = self.pieces.iter().rev().find(|p| t >= p.t0);
        let Some(p) = piece.filter(|p| t < p.t0 + p.duration) else {
            let pose = if t < 0.0 {
                self.pieces.first().map_or(self.end, |p| p.from)
            } else {
                self.end
            };
            return ReferencePoint {
                eta: Eta::from_vector(pose),
                eta_dot: Vector6::zeros(),
            };
        };
        let u = (t - p.t0) / p.duration;
        match &p.kind {
            PieceKind::Hold => ReferencePoint {
                eta: Eta::from_vector(p.from),
                eta_dot: Vector6::zeros(),
            },
            PieceKind::Move(to) => {
                let s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
                let ds = 30.0 * u * u * (1.0 - u) * (1.0 - u) / p.duration;
                ReferencePoint {
                    eta: Eta::from_vector(p.from + (to - p.from) * s),
                    eta_dot: (to - p.from) * ds,
                }
            }
            PieceKind::Circle(arc) => {
                let s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
                let ds = 30.0 * u * u * (1.0 - u) * (1.0 - u) / p.duration;
                let (pose, rate) = arc.at(&p.from, s, ds);
                ReferencePoint {
                    eta: Eta::from_vector(pose),
                    eta_dot: rate,
                }
            }
            PieceKind::Sway { amplitude, period } => {
                let tau = t - p.t0;
                let w = 2.0 * std::f64::consts::PI / period;
                let taper = (std::f64::consts::PI * u).sin().powi(2);
                let dtaper =
                    std::f64::consts::PI / p.duration * (2.0 * std::f64::consts::PI * u).sin();
                let (sw, cw) = (w * tau).sin_cos();
                ReferencePoint {
                    eta: Eta::from_vector(p.from + amplitude * (taper * sw)),
                    eta_dot: amplitude * (dtaper * sw + taper * w * cw),
                }
            }
        }
    }

    /// |η̇_r(t)| of the linear part: whether the reference is moving.
    pub fn speed(&self, t: f64) -> f64 {
        self.at(t).eta_dot.fixed_rows::<3>(0).norm()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_scenario_is_valid() {
        let s = Scenario::paper().unwrap_or_else(|e| panic!("{e}"));
        assert!(
            (150.0..=260.0).contains(&s.reference.duration()),
            "{}",
            s.reference.duration()
        );
    }

    #[test]
    fn the_reference_velocity_is_the_derivative_of_the_position_and_is_continuous() {
        let s = Scenario::paper().unwrap_or_else(|e| panic!("{e}"));
        let r = &s.reference;
        let dt = 1e-5;
        let mut t = 0.013;
        let mut prev = r.at(0.0).eta_dot;
        while t < r.duration() {
            let fd = (r.at(t + dt).eta.as_vector() - r.at(t - dt).eta.as_vector()) / (2.0 * dt);
            let an = r.at(t).eta_dot;
            assert!((fd - an).amax() < 1e-6, "t = {t}: {fd} vs {an}");
            // C¹ (and C², by construction): no jump in velocity between 0.05 s samples.
            assert!((an - prev).amax() < 0.05, "velocity jump at {t}");
            prev = an;
            t += 0.05;
        }
    }

    fn circle_path(turns: f64, heading: CircleHeading) -> Reference {
        Reference::new(&PathSpec {
            start: [1.0, -2.0, 3.0, 0.0, 0.0, 0.7],
            segments: vec![
                Segment::Hold { duration: 2.0 },
                Segment::Circle {
                    radius: 2.0,
                    turns,
                    rise: 4.0,
                    heading,
                    duration: 60.0,
                },
                Segment::Hold { duration: 2.0 },
            ],
        })
    }

    #[test]
    fn a_helix_keeps_its_radius_points_along_the_path_and_ends_where_it_began() {
        for turns in [2.0, -1.5] {
            let r = circle_path(turns, CircleHeading::Along);
            let start = r.at(0.0).eta;
            // The centre, from the first pose: abeam on the side of the turn.
            let psi0 = start.as_vector()[5];
            let side = f64::signum(turns);
            let c = [
                start.as_vector()[0] - side * 2.0 * psi0.sin(),
                start.as_vector()[1] + side * 2.0 * psi0.cos(),
            ];
            let mut t = 2.05;
            while t < 62.0 {
                let p = r.at(t);
                let e = p.eta.as_vector();
                let radius = ((e[0] - c[0]).powi(2) + (e[1] - c[1]).powi(2)).sqrt();
                assert!((radius - 2.0).abs() < 1e-12, "t = {t}: r = {radius}");
                // Velocity along the heading (surge only).
                let v = p.eta_dot;
                let speed = v[0].hypot(v[1]);
                if speed > 1e-6 {
                    let along = (v[0] * e[5].cos() + v[1] * e[5].sin()) / speed;
                    assert!((along - 1.0).abs() < 1e-9, "t = {t}: {along}");
                }
                // Derivative by central differences.
                let dt = 1e-5;
                let fd = (r.at(t + dt).eta.as_vector() - r.at(t - dt).eta.as_vector()) / (2.0 * dt);
                assert!((fd - v).amax() < 1e-6, "t = {t}: {fd} vs {v}");
                t += 0.37;
            }
            let end = r.at(70.0).eta;
            let d = end.as_vector() - start.as_vector();
            let full = turns.fract() == 0.0;
            if full {
                assert!(d[0].abs() < 1e-9 && d[1].abs() < 1e-9, "{d}");
            }
            assert!((d[2] - 4.0).abs() < 1e-12);
            assert!((d[5] - 2.0 * std::f64::consts::PI * turns).abs() < 1e-12);
            assert_eq!(r.at(70.0).eta_dot, Vector6::zeros());
        }
    }

    #[test]
    fn an_inward_orbit_faces_its_centre() {
        let r = circle_path(1.0, CircleHeading::Inward);
        let start = *r.at(0.0).eta.as_vector();
        let c = [
            start[0] + 2.0 * start[5].cos(),
            start[1] + 2.0 * start[5].sin(),
        ];
        for k in 0..50 {
            let t = 2.0 + 1.2 * f64::from(k);
            let e = *r.at(t).eta.as_vector();
            let to_centre = [(c[0] - e[0]) / 2.0, (c[1] - e[1]) / 2.0];
            assert!((to_centre[0] - e[5].cos()).abs() < 1e-12, "t = {t}");
            assert!((to_centre[1] - e[5].sin()).abs() < 1e-12, "t = {t}");
        }
    }

    #[test]
    fn a_bad_circle_is_refused_with_its_field() {
        let mut spec = Scenario::paper().unwrap_or_else(|e| panic!("{e}")).spec;
        spec.path.segments.push(Segment::Circle {
            radius: -1.0,
            turns: 1.0,
            rise: 0.0,
            heading: CircleHeading::Along,
            duration: 10.0,
        });
        let e = Scenario::from_spec(spec.clone(), "test", None).expect_err("refused");
        let text = e.to_string();
        assert!(
            text.contains("segments[10].radius") && text.contains("-1"),
            "{text}"
        );
        for (turns, rise, field) in [
            (0.0, 0.0, "turns"),
            (f64::NAN, 0.0, "turns"),
            (1.0, f64::INFINITY, "rise"),
        ] {
            let mut s = spec.clone();
            s.path.segments[10] = Segment::Circle {
                radius: 2.0,
                turns,
                rise,
                heading: CircleHeading::Inward,
                duration: 10.0,
            };
            let text = Scenario::from_spec(s, "test", None)
                .expect_err("refused")
                .to_string();
            assert!(text.contains(&format!("segments[10].{field}")), "{text}");
        }
        // A huge radius is a valid (if slow-looking) circle; NaN in the earth current is not.
        let mut s = spec.clone();
        s.path.segments[10] = Segment::Circle {
            radius: 1e6,
            turns: 1.0,
            rise: 0.0,
            heading: CircleHeading::Along,
            duration: 10.0,
        };
        assert!(Scenario::from_spec(s, "test", None).is_ok());
        let mut s = spec;
        s.path.segments.pop();
        s.earth_current = Some([0.1, f64::NAN, 0.0]);
        let text = Scenario::from_spec(s, "test", None)
            .expect_err("refused")
            .to_string();
        assert!(
            text.contains("earth_current") && text.contains("NaN"),
            "{text}"
        );
    }
}
