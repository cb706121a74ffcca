//! Scenarios in RON: the plant, the controller configuration and the reference path, built from
//! segments a user can write.
//!
//! The reference η_r(t) is a chain of segments from a start pose. Each `Move` blends from the pose
//! where the previous segment ended to its target with the minimum-jerk profile
//! σ(u) = 10u³ − 15u⁴ + 6u⁵, u = (t − t₀)/T: η_r, η̇_r and η̈_r are continuous (C², zero velocity and
//! acceleration at both ends) and η̇_r is analytic. `Hold` keeps the pose. `Sway` adds a smooth
//! oscillation (e.g. of roll and pitch) on top of a held pose, tapered in and out so the chain stays
//! C².

use crate::band::{ResidualBand, measurement_floor};
use crate::law::{ControlLaw, SgLaw};
use crate::records::RunResult;
use crate::simulation::{ClosedLoop, FlyError, LoopError, LoopSettings};
use ab_sampled::ExactSampler;
use serde::{Deserialize, Serialize};
use sg_adaptive::{Controller, ControllerConfig};
use std::path::{Path, PathBuf};
use vehicle_dynamics::{Matrix6, Vector3, Vector6, Vehicle, VehicleModel, VehicleParams};

/// Why a scenario could not be set up. Nothing has run when one of these is returned.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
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

pub use crate::BUILTIN_VEHICLES;
/// The types a scenario file is made of, defined with the loop's stages.
pub use crate::{
    Actuation, ActuatorSpec, CircleHeading, Feedback, Limits, MAX_INPUT_DELAY_PERIODS, NoiseSpec,
    PathSpec, Reference, Segment, SensorSpec, TimingSpec,
};

/// The paper's case study, embedded.
pub const DEFAULT_SCENARIO: &str = include_str!("../scenarios/paper.ron");

/// The most sampling periods a scenario may have: its records are kept in memory (≈ 300 bytes a
/// period), so this bounds a run at ≈ 300 MB. One hour at h = 0.01 s is 360 000 periods.
pub const MAX_PERIODS: usize = 1_000_000;

/// How the plant is integrated over each period (the exact sampled-data model): the sampler's own
/// method, with its bounds (at most 10⁵ RK4 substeps a period, tolerances in [1e-15, 1e-2]).
pub use ab_sampled::Method;
pub use ab_sampled::exact::{MAX_RK4_SUBSTEPS, MIN_TOLERANCE};

pub use crate::path::MAX_PITCH;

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
    /// σ of the unmodelled acceleration per DOF (default: 0.25 per DOF for `Kinematic`, 0.1 for
    /// `Model` and `ForceInput`: [`default_acceleration_sigma`]).
    #[serde(default)]
    pub acceleration_sigma: Option<[f64; 6]>,
    /// `ForceInput` only: the random walk of the unknown acceleration per DOF (σ per √s;
    /// default 0.05 per DOF: [`DEFAULT_BIAS_WALK`]).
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

fn is_default_timing(t: &TimingSpec) -> bool {
    *t == TimingSpec::default()
}

/// `residual_band` is written as a bare number (or left out).
fn band_number<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    f64::deserialize(d).map(Some)
}

fn write_band<S: serde::Serializer>(band: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
    match band {
        Some(b) => s.serialize_f64(*b),
        None => s.serialize_none(),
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
    pub sensors: Option<SensorSpec>,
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
    /// The residual band of ‖η̃‖ (m and rad together, a number > 0): the transient ends when
    /// ‖η̃‖, smoothed by a 1 s running median, enters it for good, and a completed run that does
    /// is `converged`. Default: 1e-2 without measurement noise; with noise, max(1e-2, 3 σ_η̂),
    /// σ_η̂ = √(Σᵢ σᵢ²) the measurement floor of ‖η̃‖ over the six pose DOF — the sensors' σ, or
    /// with an estimator its steady-state pose variance — plus any bias walk's variance at the
    /// run's end (`closed_loop::band`). The report prints the band and its rule.
    #[serde(
        default,
        deserialize_with = "band_number",
        serialize_with = "write_band",
        skip_serializing_if = "Option::is_none"
    )]
    pub residual_band: Option<f64>,
    /// How the plant is integrated over each period (`ab_sampled::Method`).
    #[serde(default)]
    pub plant: Method,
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
        .map(SensorSpec::sigmas)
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
    spec: ScenarioSpec,
    vehicle: Vehicle,
    controller_mass: Matrix6,
    reference: Reference,
    origin: String,
    base_dir: Option<PathBuf>,
    inputs: Vec<InputFile>,
    actuation: Option<Actuation>,
    band: ResidualBand,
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
        Self::build(spec, vehicle, controller_mass, origin, base, inputs, None)
    }

    /// Validates `spec` with this plant and controller M (already loaded) and builds what the run
    /// uses from it: the reference and the actuation.
    fn build(
        spec: ScenarioSpec,
        vehicle: Vehicle,
        controller_mass: Matrix6,
        origin: &str,
        base: Option<&Path>,
        inputs: Vec<InputFile>,
        band: Option<ResidualBand>,
    ) -> Result<Self, SetupError> {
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
        for check in [check_path, check_measurement, check_poses, check_length] {
            check(&spec, h).map_err(|(field, problem)| invalid(&field, problem))?;
        }
        let actuation = spec
            .actuators
            .as_ref()
            .map(|a| Actuation::new(a, &vehicle))
            .transpose()
            .map_err(|problem| invalid("actuators", problem.to_string()))?;
        // Validated above (with the controller's period), so this cannot fail; the error is
        // still reported, never unwrapped.
        let reference = Reference::new(&spec.path)
            .map_err(|e| invalid(&format!("path.{}", e.field), e.problem))?;
        // The band depends on the spec alone: a copy with another plant keeps it.
        let band = match (band, spec.residual_band) {
            (Some(known), _) => known,
            (None, Some(b)) => ResidualBand::given(b),
            (None, None) => ResidualBand::from_floor(measurement_floor(
                h,
                reference.duration(),
                spec.sensors.as_ref(),
                spec.noise.as_ref(),
                spec.estimator
                    .as_ref()
                    .map(|e| estimator_config(&spec, e))
                    .as_ref(),
            )),
        };
        Ok(Self {
            band,
            actuation,
            spec,
            vehicle,
            controller_mass,
            reference,
            origin: origin.to_owned(),
            base_dir: base.map(Path::to_path_buf),
            inputs,
        })
    }

    /// The specification it was validated from.
    pub fn spec(&self) -> &ScenarioSpec {
        &self.spec
    }
    /// The plant.
    pub fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }
    /// The M the controller is given.
    pub fn controller_mass(&self) -> &Matrix6 {
        &self.controller_mass
    }
    /// The reference built from the spec's path.
    pub fn reference(&self) -> &Reference {
        &self.reference
    }
    /// The folder relative paths of the scenario are resolved against (the scenario file's).
    pub fn base_dir(&self) -> Option<&Path> {
        self.base_dir.as_deref()
    }
    /// The files (and embedded texts) the scenario was built from, with content hashes.
    pub fn inputs(&self) -> &[InputFile] {
        &self.inputs
    }
    /// The residual band its runs are judged against: `residual_band`, or the rule of
    /// [`crate::band`] from its sensors and estimator.
    pub fn residual_band(&self) -> ResidualBand {
        self.band
    }
    /// The thrusters and allocator, when the scenario has `actuators`.
    pub fn actuation(&self) -> Option<&Actuation> {
        self.actuation.as_ref()
    }

    /// The scenario with `edit` applied to its spec, validated again as a whole (a field out of
    /// range is refused as in a file). The plant and the controller's M are kept unless the edit
    /// changes where they come from (`vehicle`, `controller_mass_from`): then they are loaded again.
    ///
    /// # Errors
    /// As [`Scenario::from_spec`].
    pub fn with_spec(&self, edit: impl FnOnce(&mut ScenarioSpec)) -> Result<Self, SetupError> {
        let mut spec = self.spec.clone();
        edit(&mut spec);
        if spec.vehicle != self.spec.vehicle
            || spec.controller_mass_from != self.spec.controller_mass_from
        {
            return Self::from_spec(spec, &self.origin, self.base_dir());
        }
        Self::build(
            spec,
            self.vehicle.clone(),
            self.controller_mass,
            &self.origin,
            self.base_dir(),
            self.inputs.clone(),
            None,
        )
    }

    /// The scenario flown by another plant (e.g. a perturbed one) with the controller told
    /// `controller_mass`, validated again (the controller's gains against the new M, the
    /// thrusters of the new vehicle).
    ///
    /// # Errors
    /// As [`Scenario::from_spec`].
    pub fn with_plant(
        &self,
        vehicle: Vehicle,
        controller_mass: Matrix6,
    ) -> Result<Self, SetupError> {
        Self::build(
            self.spec.clone(),
            vehicle,
            controller_mass,
            &self.origin,
            self.base_dir(),
            self.inputs.clone(),
            Some(self.band),
        )
    }

    /// The scenario flown through `actuation` in place of the one its spec builds (thrusters of
    /// their own, e.g. with scaled limits or another lag: an `Actuation` is valid by
    /// construction). Needs `actuators` in the spec.
    ///
    /// # Errors
    /// [`SetupError::Invalid`] (field `actuators`) when the scenario flies without thrusters.
    pub fn with_actuation(mut self, actuation: Actuation) -> Result<Self, SetupError> {
        if self.actuation.is_none() {
            return Err(SetupError::Invalid {
                origin: self.origin,
                field: "actuators".into(),
                problem: "the scenario has no `actuators` whose thrusters could be replaced".into(),
            });
        }
        self.actuation = Some(actuation);
        Ok(self)
    }

    /// The number of sampling periods of a run: [`crate::period_count`], the count the loop
    /// flies.
    pub fn steps(&self) -> usize {
        crate::simulation::period_count(self.reference.duration(), self.spec.controller.period)
    }

    /// The vehicle's parameters (for studies that perturb them).
    pub fn vehicle_params(&self) -> &VehicleParams {
        self.vehicle.params()
    }

    /// The loop's settings for this scenario: its initial state, integrator, limits, timing,
    /// noise or sensors, estimator, currents and thrusters, and its K_p for the records of a
    /// law without (14). What was validated is what runs.
    pub fn loop_settings(&self, options: RunOptions) -> LoopSettings {
        let spec = &self.spec;
        let mut s = LoopSettings::new()
            .with_initial(
                Vector6::from(spec.initial_offset),
                Vector6::from(spec.initial_velocity),
            )
            .with_sampler(ExactSampler { method: spec.plant })
            .with_limits(spec.limits.clone())
            .with_timing(spec.timing.clone())
            .with_current(
                spec.current.map_or_else(Vector6::zeros, Vector6::from),
                spec.earth_current
                    .map_or_else(Vector3::zeros, Vector3::from),
            )
            .with_velocity_error_gain(spec.controller.k_p.to_matrix(&Matrix6::identity()));
        s.duration = options.duration;
        s.noise.clone_from(&spec.noise);
        s.sensors.clone_from(&spec.sensors);
        s.estimator = spec.estimator.as_ref().map(|e| estimator_config(spec, e));
        s.actuation.clone_from(&self.actuation);
        s
    }
}

/// The reference path, by its own rules ([`PathSpec::validate`] at the controller's period).
fn check_path(spec: &ScenarioSpec, h: f64) -> Result<(), (String, String)> {
    spec.path
        .validate(Some(h))
        .map_err(|e| (format!("path.{}", e.field), e.problem))
}

/// The initial state, the noise or sensors, the currents, the estimator, the band, the
/// integrator and the limits.
fn check_measurement(spec: &ScenarioSpec, h: f64) -> Result<(), (String, String)> {
    let invalid = |field: &str, problem: String| (field.to_owned(), problem);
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
        state_estimation::Filter::new(&estimator_config(spec, e), h)
            .map_err(|err| invalid("estimator", err.to_string()))?;
    }
    if let Some(b) = spec.residual_band
        && !(b.is_finite() && b > 0.0)
    {
        return Err(invalid(
            "residual_band",
            format!("must be finite and > 0, got {b}"),
        ));
    }
    spec.plant
        .validate(h)
        .map_err(|problem| invalid("plant", problem.to_string()))?;
    for (field, v) in [
        ("limits.max_path_error", spec.limits.max_path_error),
        ("limits.max_speed", spec.limits.max_speed),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(invalid(field, format!("must be finite and > 0, got {v}")));
        }
    }
    Ok(())
}

/// Every pose the reference or the vehicle starts at, clear of θ = ±90°.
fn check_poses(spec: &ScenarioSpec, _h: f64) -> Result<(), (String, String)> {
    let invalid = |field: &str, problem: String| (field.to_owned(), problem);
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
    Ok(())
}

/// The number of periods: at least two, at most [`MAX_PERIODS`].
fn check_length(spec: &ScenarioSpec, h: f64) -> Result<(), (String, String)> {
    let invalid = |field: &str, problem: String| (field.to_owned(), problem);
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
    Ok(())
}

/// Options of a run that are not part of the scenario.
#[derive(Clone, Copy, Debug, Default)]
pub struct RunOptions {
    /// Stop after this time instead of the path's end.
    pub duration: Option<f64>,
    /// Run the speed-gradient controller without its diagnostics ([`SgLaw::lean`]): the same
    /// trajectory, ‖U‖ not recorded. For sweeps.
    pub lean: bool,
}

impl Scenario {
    /// The closed loop of `law` on the scenario's plant along its path, with its settings
    /// ([`Scenario::loop_settings`]): what every run of the scenario flies. Step it
    /// ([`ClosedLoop::step`]), run it with observers ([`ClosedLoop::run`]) or to the end
    /// ([`ClosedLoop::run_to_end`]).
    ///
    /// # Errors
    /// A setting the loop refuses for this law (its period against the timing or the sensors,
    /// a run of more than [`crate::MAX_PERIODS`] periods).
    pub fn closed_loop<'a, L: ControlLaw + ?Sized>(
        &'a self,
        law: &'a mut L,
        options: RunOptions,
    ) -> Result<ClosedLoop<&'a Vehicle, &'a mut L, &'a Reference>, LoopError> {
        ClosedLoop::new(
            &self.vehicle,
            law,
            &self.reference,
            self.loop_settings(options),
        )
    }

    /// [`Scenario::closed_loop`] owning its parts — a copy of the scenario's plant and path and
    /// the law — for a loop that outlives the scenario (kept in a struct, handed to Python).
    /// The same loop, bit for bit.
    ///
    /// # Errors
    /// As [`Scenario::closed_loop`].
    pub fn owned_closed_loop<L: ControlLaw>(
        &self,
        law: L,
        options: RunOptions,
    ) -> Result<ClosedLoop<Vehicle, L, Reference>, LoopError> {
        ClosedLoop::new(
            self.vehicle.clone(),
            law,
            self.reference.clone(),
            self.loop_settings(options),
        )
    }

    /// The scenario's own speed-gradient controller (its configuration, knowing only the
    /// scenario's controller M), as a law: lean for sweeps ([`RunOptions::lean`]).
    ///
    /// # Errors
    /// Only if the configuration is invalid, which the scenario's validation already excludes.
    pub fn law(&self, options: RunOptions) -> Result<SgLaw, sg_adaptive::ConfigError> {
        sg_law(&self.spec.controller, &self.controller_mass, options)
    }
}

/// The speed-gradient law of `config` knowing `mass`, lean or not.
fn sg_law(
    config: &ControllerConfig,
    mass: &Matrix6,
    options: RunOptions,
) -> Result<SgLaw, sg_adaptive::ConfigError> {
    let controller = Controller::new(config, mass)?;
    Ok(if options.lean {
        SgLaw::lean(controller)
    } else {
        SgLaw::new(controller)
    })
}

/// Runs `law` on the scenario's plant to the end ([`Scenario::closed_loop`]). Never panics on a
/// diverging or failing run: the result says when and why it stopped.
///
/// # Errors
/// The loop could not be built for this law ([`Scenario::closed_loop`]).
pub fn run_law(
    scenario: &Scenario,
    law: &mut dyn ControlLaw,
    options: RunOptions,
) -> Result<RunResult, LoopError> {
    Ok(scenario.closed_loop(law, options)?.run_to_end())
}

/// Runs the scenario's own speed-gradient controller (knowing only the scenario's controller M).
///
/// # Errors
/// Only if the configuration or the loop is invalid, which [`Scenario`] validation already
/// excludes.
pub fn run_scenario(scenario: &Scenario, options: RunOptions) -> Result<RunResult, FlyError> {
    let mut law = scenario.law(options)?;
    Ok(run_law(scenario, &mut law, options)?)
}

/// Runs the speed-gradient controller with another configuration or M on the scenario's plant.
///
/// # Errors
/// An invalid configuration, or a loop it cannot be flown in.
pub fn run_config(
    scenario: &Scenario,
    config: &ControllerConfig,
    mass: &Matrix6,
    options: RunOptions,
) -> Result<RunResult, FlyError> {
    let mut law = sg_law(config, mass, options)?;
    Ok(run_law(scenario, &mut law, options)?)
}

/// The plant's M (for the records of a study).
pub fn plant_mass(scenario: &Scenario) -> Matrix6 {
    *scenario.vehicle.mass_matrix()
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
