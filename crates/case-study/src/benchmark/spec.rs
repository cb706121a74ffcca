//! The benchmark's specification and gains files (RON).

use closed_loop::baselines::{CascadeGains, PidGains, SmcGains};
use closed_loop::scenario::{ActuatorSpec, EstimatorSpec, PathSpec, VehicleSource};
use closed_loop::sensors::SensorSpec;
use monte_carlo::Uncertainty;
use serde::{Deserialize, Serialize};
use sg_adaptive::ControllerConfig;

/// The shipped benchmark of the BlueROV2 Heavy (`crates/case-study/benchmark/bluerov2_heavy.ron`).
pub const DEFAULT_SPEC: &str = include_str!("../../benchmark/bluerov2_heavy.ron");
/// Its gains, from the tuning procedure for the ideal loop (`crates/case-study/benchmark/gains.ron`).
pub const DEFAULT_GAINS: &str = include_str!("../../benchmark/gains.ron");
/// Its gains from the tuning procedure for the field loop (the same, with a 0.05 s input delay):
/// `crates/case-study/benchmark/gains_field.ron`, the results page's tables.
pub const DEFAULT_FIELD_GAINS: &str = include_str!("../../benchmark/gains_field.ron");

/// Why the benchmark's spec or gains file was refused: where (file, line and column; or the
/// field) and the value.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SpecError {
    /// Malformed RON.
    #[error("{origin}:{line}:{column}: {message}")]
    Parse {
        /// The file.
        origin: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// A field of the benchmark spec with a value out of range.
    #[error("{origin}: field `{field}`: {problem}")]
    Field {
        /// The spec file (`benchmark spec` for one built in code).
        origin: String,
        /// The field.
        field: String,
        /// What is wrong, with the value.
        problem: String,
    },
    /// A controller's gains that its law refuses (NaN, out of range, K_p beyond (38)).
    #[error("{origin}: the gains of {controller:?}: {problem}")]
    Gains {
        /// The gains file (`gains` for gains built in code).
        origin: String,
        /// The controller.
        controller: ControllerKind,
        /// What its law said, with the values.
        problem: String,
    },
    /// A controller's entry in the gains file holds another controller's gains.
    #[error("{origin}: {controller:?} has gains of another controller: {gains}")]
    WrongGains {
        /// The gains file (`gains` for gains built in code).
        origin: String,
        /// The controller.
        controller: ControllerKind,
        /// The gains found (as RON's debug form).
        gains: String,
    },
    /// The gains file has no entry for a controller of the spec.
    #[error("{origin} has no entry for {controller:?}")]
    NoGains {
        /// The gains file (`gains` for gains built in code).
        origin: String,
        /// The controller of the spec.
        controller: ControllerKind,
    },
}

impl SpecError {
    fn parse(origin: &str, e: &ron::error::SpannedError) -> Self {
        Self::Parse {
            origin: origin.to_owned(),
            line: e.span.start.line,
            column: e.span.start.col,
            message: e.code.to_string(),
        }
    }
}

/// A controller of the benchmark.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum ControllerKind {
    /// The paper's digital speed-gradient controller (knows M; adapts all 15 arrays).
    SgPaper,
    /// The best variant this project has found: the paper's controller with σ-modification
    /// (σ = [`super::BEST_LEAKAGE`]), the law the sensor study recommends.
    SgRobust,
    /// The speed-gradient controller with C(ν) computed from M, adapting D and g only.
    SgFromMass,
    /// The continuous-time speed-gradient law the paper digitises, sampled fast (h = 0.01 s).
    SgFast,
    /// The field preset, `sg_adaptive::ControllerConfig::robust` (its K_p = K_v from the knob):
    /// the delay-aware law with a slow adaptation, desired compensation and no τ₂.
    SgField,
    /// ArduSub's cascade PID.
    CascadePid,
    /// PID with restoring-force compensation.
    PidRestoring,
    /// Computed torque (nonlinear PID) on the nominal model.
    ComputedTorque,
    /// Sliding mode with an adaptive switching gain.
    AdaptiveSmc,
}

impl ControllerKind {
    /// Every controller, in table order.
    pub const ALL: [Self; 9] = [
        Self::SgPaper,
        Self::SgRobust,
        Self::SgFromMass,
        Self::SgFast,
        Self::SgField,
        Self::CascadePid,
        Self::PidRestoring,
        Self::ComputedTorque,
        Self::AdaptiveSmc,
    ];

    /// The table's name.
    pub fn label(&self) -> &'static str {
        match self {
            Self::SgPaper => "SG digital (paper)",
            Self::SgRobust => "SG digital + σ-mod (best variant)",
            Self::SgFromMass => "SG digital, C(ν) from M",
            Self::SgFast => "SG continuous (h = 0.01 s)",
            Self::SgField => "SG digital, field preset (robust)",
            Self::CascadePid => "cascade PID (ArduSub)",
            Self::PidRestoring => "PID + restoring",
            Self::ComputedTorque => "computed torque",
            Self::AdaptiveSmc => "adaptive SMC",
        }
    }

    /// What of the nominal model the controller uses.
    pub fn knows(&self) -> &'static str {
        match self {
            Self::SgPaper | Self::SgRobust | Self::SgFromMass | Self::SgFast | Self::SgField => "M",
            Self::CascadePid => "diag M",
            Self::PidRestoring | Self::AdaptiveSmc => "M, g",
            Self::ComputedTorque => "M, C, D, g",
        }
    }

    /// The gains of this controller for a bandwidth ω (rad/s), by the benchmark's fixed rule
    /// (the one knob the tuning procedure turns).
    pub fn gains_for_bandwidth(&self, omega: f64) -> LawGains {
        match self {
            Self::SgPaper | Self::SgRobust | Self::SgFromMass | Self::SgFast | Self::SgField => {
                LawGains::SpeedGradient(SgGains {
                    k_p: omega,
                    k_v: omega,
                })
            }
            Self::CascadePid => LawGains::Cascade(CascadeGains::from_bandwidth(omega)),
            Self::PidRestoring | Self::ComputedTorque => {
                LawGains::Pid(PidGains::from_bandwidth(omega))
            }
            Self::AdaptiveSmc => LawGains::SlidingMode(SmcGains::from_bandwidth(omega)),
        }
    }
}

/// K_p, K_v of the speed-gradient laws ((14), (18); scalar gains).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SgGains {
    /// K_p (1/s).
    pub k_p: f64,
    /// K_v.
    pub k_v: f64,
}

/// The gains of one controller.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum LawGains {
    /// A speed-gradient controller.
    SpeedGradient(SgGains),
    /// The cascade PID.
    Cascade(CascadeGains),
    /// The PID with restoring compensation, or computed torque.
    Pid(PidGains),
    /// The sliding mode.
    SlidingMode(SmcGains),
}

/// One controller's tuned gains.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TunedLaw {
    /// The controller.
    pub controller: ControllerKind,
    /// The bandwidth the procedure chose (rad/s).
    pub bandwidth: f64,
    /// The gains it gives.
    pub gains: LawGains,
}

/// One point of the tuning grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TuningCost {
    /// The controller.
    pub controller: ControllerKind,
    /// ω (rad/s).
    pub bandwidth: f64,
    /// The training cost (None: the run diverged).
    pub cost: Option<f64>,
}

/// What a tuning run optimises: the training path in the benchmark's loop.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Objective {
    /// The thrusters and the sensors behind the estimator, no delay (the procedure as first
    /// written): the "nominal-tuned" rows.
    #[default]
    IdealLoop,
    /// The same with [`FIELD_TUNING_DELAY`] of input delay: the field-tuned rows (the results page's).
    Field,
}

/// The input delay of the field tuning objective (s).
pub const FIELD_TUNING_DELAY: f64 = 0.05;

impl Objective {
    /// A short name.
    pub fn label(&self) -> &'static str {
        match self {
            Self::IdealLoop => "ideal-loop-tuned",
            Self::Field => "field-tuned",
        }
    }
}

/// The gains file: the procedure, its result and the costs it saw.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gains {
    /// The written procedure.
    pub procedure: String,
    /// What the gains were tuned for (default: the ideal loop, the procedure as first written).
    #[serde(default)]
    pub objective: Objective,
    /// Each controller's gains.
    pub laws: Vec<TunedLaw>,
    /// Where the gains were read from (set by [`Gains::from_ron_str`]; empty for gains built in
    /// code): errors name it.
    #[serde(skip)]
    pub origin: String,
    /// The costs of the grid.
    #[serde(default)]
    pub costs: Vec<TuningCost>,
}

impl Gains {
    /// The gains of `kind`.
    ///
    /// # Errors
    /// The file has none for it.
    pub fn of(&self, kind: ControllerKind) -> Result<LawGains, SpecError> {
        self.laws
            .iter()
            .find(|l| l.controller == kind)
            .map(|l| l.gains)
            .ok_or_else(|| SpecError::NoGains {
                origin: self.origin().to_owned(),
                controller: kind,
            })
    }

    /// Parses a gains file; `origin` names it in errors (with line and column).
    ///
    /// # Errors
    /// Malformed RON.
    pub fn from_ron_str(text: &str, origin: &str) -> Result<Self, SpecError> {
        let mut g: Self = ron::from_str(text).map_err(|e| SpecError::parse(origin, &e))?;
        origin.clone_into(&mut g.origin);
        Ok(g)
    }

    /// The file the gains came from, for errors.
    pub fn origin(&self) -> &str {
        if self.origin.is_empty() {
            "gains"
        } else {
            &self.origin
        }
    }

    pub(crate) fn validate(&self) -> Result<(), SpecError> {
        for l in &self.laws {
            let ok = matches!(
                (l.controller, &l.gains),
                (
                    ControllerKind::SgPaper
                        | ControllerKind::SgRobust
                        | ControllerKind::SgFromMass
                        | ControllerKind::SgFast
                        | ControllerKind::SgField,
                    LawGains::SpeedGradient(_)
                ) | (ControllerKind::CascadePid, LawGains::Cascade(_))
                    | (
                        ControllerKind::PidRestoring | ControllerKind::ComputedTorque,
                        LawGains::Pid(_)
                    )
                    | (ControllerKind::AdaptiveSmc, LawGains::SlidingMode(_))
            );
            if !ok {
                return Err(SpecError::WrongGains {
                    origin: self.origin().to_owned(),
                    controller: l.controller,
                    gains: format!("{:?}", l.gains),
                });
            }
        }
        Ok(())
    }
}

/// A trajectory of the benchmark.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Trajectory {
    /// Its name in the table.
    pub name: String,
    /// The reference.
    pub path: PathSpec,
    /// An earth-fixed current (NED, m/s).
    #[serde(default)]
    pub current: Option<[f64; 3]>,
    /// The vehicle's initial pose minus the reference's.
    #[serde(default)]
    pub initial_offset: [f64; 6],
}

/// A benchmark specification.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BenchmarkSpec {
    /// A title.
    pub name: String,
    /// The plant.
    pub vehicle: VehicleSource,
    /// The controllers, in table order.
    pub controllers: Vec<ControllerKind>,
    /// The speed-gradient base configuration (order, h, Γ); K_p, K_v come from the gains. Its h
    /// is every controller's period (the continuous analogue's excepted).
    pub sg: ControllerConfig,
    /// The benchmark trajectories.
    pub trajectories: Vec<Trajectory>,
    /// The tuning procedure's training path (not a benchmark trajectory).
    pub training: Trajectory,
    /// The tuning grid of bandwidths ω (rad/s).
    pub bandwidths: Vec<f64>,
    /// The thruster condition (and the tuning's).
    pub thrusters: ActuatorSpec,
    /// The noisy condition's sensors (and the tuning's).
    pub sensors: SensorSpec,
    /// The estimator in front of every controller in the noisy condition.
    pub estimator: EstimatorSpec,
    /// The Monte Carlo condition's uncertainty (the plant only; the M error is its own
    /// condition).
    pub uncertainty: Uncertainty,
    /// Monte Carlo runs per cell (≥ 1; the shipped benchmark: 200).
    pub runs: usize,
    /// The Monte Carlo seed.
    #[serde(default)]
    pub seed: u64,
    /// The grid of factors on the M each controller is given (must contain 1).
    pub mass_errors: Vec<f64>,
    /// The factor of the table's M-error row (one of `mass_errors`).
    pub mass_error_row: f64,
    /// A factor is tolerated when the run flies the path with a position RMSE ≤ this (m).
    pub tolerance: f64,
    /// The metrics' window starts here (s): the start-up transient is left out.
    pub warmup: f64,
    /// The plant integrator of every run (default: the scenarios' own, DOP853 at 3e-13).
    #[serde(default)]
    pub plant: Option<closed_loop::scenario::Method>,
    /// The plant integrator of the continuous analogue's runs (h = 0.01 s), default: the
    /// scenarios' own (DOP853 at 3e-13). Over a 0.01 s period one RK4 step
    /// (`Rk4(max_substep: 0.01)`) is within 1e-10 of it and several times cheaper.
    #[serde(default)]
    pub fast_plant: Option<closed_loop::scenario::Method>,
    /// Where the spec was read from (set by [`BenchmarkSpec::from_ron_str`]; empty for a spec
    /// built in code): errors name it.
    #[serde(skip)]
    pub origin: String,
}

impl BenchmarkSpec {
    /// Parses a spec; `origin` names it in errors (with line and column).
    ///
    /// # Errors
    /// Malformed RON (values are checked by [`BenchmarkSpec::validate`]).
    pub fn from_ron_str(text: &str, origin: &str) -> Result<Self, SpecError> {
        let mut s: Self = ron::from_str(text).map_err(|e| SpecError::parse(origin, &e))?;
        origin.clone_into(&mut s.origin);
        Ok(s)
    }

    /// The file the spec came from, for errors.
    pub fn origin(&self) -> &str {
        if self.origin.is_empty() {
            "benchmark spec"
        } else {
            &self.origin
        }
    }

    /// The error of `field` of this spec.
    pub(crate) fn field_error(&self, field: &str, problem: String) -> SpecError {
        SpecError::Field {
            origin: self.origin().to_owned(),
            field: field.to_owned(),
            problem,
        }
    }

    /// Checks the values (the trajectories, the controller and the distributions are checked
    /// again, by their own rules, when [`super::Prepared::new`] builds them).
    ///
    /// # Errors
    /// The first problem, naming the file, the field and the value.
    pub fn validate(&self) -> Result<(), SpecError> {
        let field = |f: &str, p: String| Err(self.field_error(f, p));
        if self.controllers.is_empty() {
            return field("controllers", "is empty".into());
        }
        if self.trajectories.is_empty() {
            return field("trajectories", "is empty".into());
        }
        if !(1..=100_000).contains(&self.runs) {
            return field(
                "runs",
                format!("must lie in 1 ..= 100000, got {}", self.runs),
            );
        }
        if self.uncertainty.controller_mass.is_some() {
            return field(
                "uncertainty.controller_mass",
                "the M error is the benchmark's own condition (`mass_errors`); leave it out".into(),
            );
        }
        if self.uncertainty.thrust_limits.is_some() || self.uncertainty.thruster_lag.is_some() {
            return field(
                "uncertainty",
                "thrust_limits and thruster_lag need thrusters; the uncertain condition has ideal actuation".into(),
            );
        }
        if let Some(f) = self
            .mass_errors
            .iter()
            .find(|f| !(f.is_finite() && **f > 0.0))
        {
            return field(
                "mass_errors",
                format!("factors must be finite and > 0, got {f}"),
            );
        }
        if !self.mass_errors.iter().any(|f| (*f - 1.0).abs() < 1e-12) {
            return field(
                "mass_errors",
                format!("must contain 1, got {:?}", self.mass_errors),
            );
        }
        if !self
            .mass_errors
            .iter()
            .any(|f| (*f - self.mass_error_row).abs() < 1e-12)
        {
            return field(
                "mass_error_row",
                format!(
                    "{} is not one of mass_errors {:?}",
                    self.mass_error_row, self.mass_errors
                ),
            );
        }
        if let Some(w) = self
            .bandwidths
            .iter()
            .find(|w| !(w.is_finite() && **w > 0.0))
        {
            return field("bandwidths", format!("must be finite and > 0, got {w}"));
        }
        if self.bandwidths.is_empty() {
            return field("bandwidths", "is empty".into());
        }
        for (name, v) in [("tolerance", self.tolerance), ("warmup", self.warmup)] {
            if !(v.is_finite() && v >= 0.0) {
                return field(name, format!("must be finite and ≥ 0, got {v}"));
            }
        }
        self.validate_runs()
    }

    /// The rules between fields: a metrics window with samples on every trajectory, plant
    /// integrators valid at their periods.
    fn validate_runs(&self) -> Result<(), SpecError> {
        let field = |f: &str, p: String| Err(self.field_error(f, p));
        for t in &self.trajectories {
            let d: f64 = t
                .path
                .segments
                .iter()
                .map(closed_loop::Segment::duration)
                .sum();
            if self.warmup >= d {
                return field(
                    "warmup",
                    format!(
                        "{} s leaves no sample of trajectory `{}` ({d} s long) to measure",
                        self.warmup, t.name
                    ),
                );
            }
        }
        for (name, plant, h) in [
            ("plant", self.plant, self.sg.period),
            ("fast_plant", self.fast_plant, super::FAST_PERIOD),
        ] {
            if let Some(m) = plant {
                m.validate(h)
                    .map_err(|e| self.field_error(name, e.to_string()))?;
            }
        }
        Ok(())
    }
}
