//! The back-to-back benchmark: the speed-gradient controller against the controllers the field
//! ships ([`closed_loop::baselines`]) on the same vehicle, trajectories and conditions, every
//! controller tuned by one written procedure ([`tune`]), one table out ([`output`]).
//!
//! Every controller is given the same information, the vehicle's **nominal** model
//! ([`closed_loop::baselines::nominal_model`]: the other published parameter set, or the plant
//! perturbed), and uses what its design needs of it: the speed-gradient laws its M only, the
//! cascade PID the diagonal of M for its gain scaling, the PID and the sliding mode M and g(η),
//! computed torque all of it. Conditions ([`Condition`]): the nominal plant; Monte Carlo
//! parameter uncertainty (the same draws for every controller); T200 thrusters at 16 V;
//! typical sensor noise behind the same kinematic estimator; an error in the M each is given
//! (one row at a stated factor, and the tolerated range over a grid).
//!
//! `cargo run --release -p case-study --bin benchmark` runs it (`--help` lists the options).

pub mod output;
mod spec;
pub mod tune;

pub use spec::{
    BenchmarkSpec, ControllerKind, DEFAULT_FIELD_GAINS, DEFAULT_GAINS, DEFAULT_SPEC,
    FIELD_TUNING_DELAY, Gains, LawGains, Objective, SgGains, SpecError, Trajectory, TunedLaw,
    TuningCost,
};

use crate::Error;
use closed_loop::baselines::{
    AdaptiveSmc, CascadePid, ComputedTorque, NominalModel, PidLaw, nominal_model,
};
use closed_loop::robustness;
use closed_loop::scenario::{Scenario, ScenarioSpec, TimingSpec};
use closed_loop::sensors::SensorSpec;
use closed_loop::{ControlLaw, RunOptions, RunResult, SgLaw, run_law};
use monte_carlo::SweepSpec;
use rayon::prelude::*;
use serde::Serialize;
use sg_adaptive::{Controller, CoriolisModel, Gain};
use std::path::Path;
use vehicle_dynamics::thrusters::ThrusterLayout;
use vehicle_dynamics::{Matrix6, Vector6, VehicleModel};

/// The condition of a row.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub enum Condition {
    /// The nominal plant, ideal actuation and measurement.
    Nominal,
    /// Monte Carlo parameter uncertainty (the spec's `runs` draws).
    Uncertain,
    /// The spec's thrusters (T200 at 16 V), the exact allocator.
    Thrusters,
    /// The spec's sensors behind the spec's estimator.
    Noisy,
    /// The M each controller is given multiplied by the spec's `mass_error_row`.
    MassError,
    /// An input delay of [`FIELD_DELAYS`]`[0]` (the command acts that long after the
    /// measurement).
    Delay50,
    /// An input delay of [`FIELD_DELAYS`]`[1]`.
    Delay150,
    /// The realistic sensor suite with the DVL on its own clock
    /// (`SensorSpec::realistic_stamped`: USBL at 1 Hz, DVL at 5 Hz sampled half a period off the
    /// control instants, …) behind the spec's estimator, [`REALISTIC_SEEDS`] seeds.
    Realistic,
    /// The spec's sensors with the DVL (u, v, w) at [`DVL_RATE`] Hz on its own clock (phase
    /// `DVL_PHASE`, latency `DVL_LATENCY`).
    Dvl5,
    /// The trajectory's initial offset plus [`FIELD_OFFSET`] (2 m horizontally, 20° of
    /// heading).
    Offset,
    /// The field loop: the spec's thrusters (with their lag) and sensors behind the estimator,
    /// and an input delay of [`FIELD_TUNING_DELAY`].
    Field,
}

/// The input delays of the delay conditions (s).
pub const FIELD_DELAYS: [f64; 2] = [0.05, 0.15];
/// The seeds of the realistic-sensors condition.
pub const REALISTIC_SEEDS: [u64; 3] = [1, 2, 3];
/// The DVL rate of the slow-DVL condition (Hz).
pub const DVL_RATE: f64 = 5.0;
/// The extra initial offset of the offset condition: 2 m at 45° in the horizontal plane and 20° of
/// heading.
pub const FIELD_OFFSET: [f64; 6] = [
    std::f64::consts::SQRT_2,
    std::f64::consts::SQRT_2,
    0.0,
    0.0,
    0.0,
    0.349_065_850_398_865_9,
];
/// The direction of the largest-offset search, per unit: 1 m at 45° and 10° of heading.
pub const OFFSET_DIRECTION: [f64; 6] = [
    std::f64::consts::FRAC_1_SQRT_2,
    std::f64::consts::FRAC_1_SQRT_2,
    0.0,
    0.0,
    0.0,
    0.174_532_925_199_432_95,
];
/// The delay-margin search stops here (s).
pub const MARGIN_LIMIT: f64 = 0.4;
/// The offset search stops here (units of [`OFFSET_DIRECTION`]).
pub const OFFSET_LIMIT: f64 = 4.0;

impl Condition {
    /// Every condition, in table order.
    pub const ALL: [Self; 11] = [
        Self::Nominal,
        Self::Uncertain,
        Self::Thrusters,
        Self::Noisy,
        Self::MassError,
        Self::Delay50,
        Self::Delay150,
        Self::Realistic,
        Self::Dvl5,
        Self::Offset,
        Self::Field,
    ];
    /// The conditions of several runs each (aggregated like Monte Carlo rows).
    pub fn is_aggregate(&self) -> bool {
        matches!(self, Self::Uncertain | Self::Realistic)
    }
    /// The table's name.
    pub fn label(&self, spec: &BenchmarkSpec) -> String {
        match self {
            Self::Nominal => "nominal".into(),
            Self::Uncertain => format!("uncertain ({} runs)", spec.runs),
            Self::Thrusters => "thrusters".into(),
            Self::Noisy => "noisy sensors".into(),
            Self::MassError => format!("M × {}", spec.mass_error_row),
            Self::Delay50 => format!("input delay {} s", FIELD_DELAYS[0]),
            Self::Delay150 => format!("input delay {} s", FIELD_DELAYS[1]),
            Self::Realistic => format!("realistic sensors ({} seeds)", REALISTIC_SEEDS.len()),
            Self::Dvl5 => format!("{DVL_RATE} Hz DVL"),
            Self::Offset => "offset 2 m / 20°".into(),
            Self::Field => format!("field: thrusters + noise + {FIELD_TUNING_DELAY} s delay"),
        }
    }
}

/// The figures of merit of one run (over t ≥ the spec's `warmup`, energy over the whole run).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Metrics {
    /// `None` when the path was flown; otherwise when and why the run stopped.
    pub diverged: Option<(f64, String)>,
    /// RMS of the position error (m).
    pub rmse_position: f64,
    /// RMS of the attitude error (rad).
    pub rmse_attitude: f64,
    /// max ‖η̃‖ (the paper's norm, m and rad together).
    pub max_error: f64,
    /// ∫‖τ‖² dt of the commanded τ (N² s).
    pub energy: f64,
    /// RMS thrust per thruster (N): the thrusters' own with thrusters, otherwise the
    /// pseudo-inverse thrust the commanded τ would need from the same eight.
    pub rms_thrust: f64,
    /// Fraction of periods with a thruster at its limit (with thrusters) or whose pseudo-inverse
    /// thrust would exceed the T200 16 V limits (otherwise).
    pub saturated: f64,
}

impl Metrics {
    /// Whether the run flew the path.
    pub fn completed(&self) -> bool {
        self.diverged.is_none()
    }

    /// The tuning cost: RMS position error + 1 m/rad × RMS attitude error; ∞ for a run that
    /// diverged.
    pub fn cost(&self) -> f64 {
        if self.completed() {
            self.rmse_position + self.rmse_attitude
        } else {
            f64::INFINITY
        }
    }
}

/// The figures of merit of a run.
pub fn metrics(run: &RunResult, warmup: f64, layout: &ThrusterLayout) -> Metrics {
    let h = run.h;
    let window: Vec<_> = run.records.iter().filter(|r| r.t >= warmup).collect();
    let n = window.len().max(1) as f64;
    let (mut pos, mut att, mut max_error) = (0.0, 0.0, 0.0f64);
    for r in &window {
        let e = Vector6::from(r.eta) - Vector6::from(r.eta_r);
        pos += e.fixed_rows::<3>(0).norm_squared();
        att += e.fixed_rows::<3>(3).norm_squared();
        max_error = max_error.max(r.eta_err);
    }
    let (rmse_position, rmse_attitude) = if window.is_empty() {
        max_error = f64::NAN;
        (f64::NAN, f64::NAN)
    } else {
        ((pos / n).sqrt(), (att / n).sqrt())
    };
    let energy = run
        .records
        .iter()
        .map(|r| Vector6::from(r.tau).norm_squared() * h)
        .sum();
    let (rms_thrust, saturated) = if run.actuation.is_empty() {
        let (mut sq, mut over) = (0.0, 0usize);
        let k = layout.len();
        for r in &run.records {
            let f = layout.pseudo_inverse_times(&Vector6::from(r.tau));
            let mut exceeds = false;
            for i in 0..k {
                sq += f[i] * f[i];
                exceeds |= f[i] > layout.upper()[i] || f[i] < layout.lower()[i];
            }
            over += usize::from(exceeds);
        }
        let periods = run.records.len().max(1) as f64;
        ((sq / (periods * k as f64)).sqrt(), over as f64 / periods)
    } else {
        let k = run.thrusters.max(1);
        let sq: f64 = run
            .actuation
            .iter()
            .map(|a| a.thrust[..k].iter().map(|f| f * f).sum::<f64>())
            .sum();
        let periods = run.actuation.len() as f64;
        let limited = run.actuation.iter().filter(|a| a.at_limit != 0).count();
        ((sq / (periods * k as f64)).sqrt(), limited as f64 / periods)
    };
    Metrics {
        diverged: run.outcome.early(),
        rmse_position,
        rmse_attitude,
        max_error,
        energy,
        rms_thrust,
        saturated,
    }
}

/// Everything a benchmark run needs, validated: the scenarios of each trajectory and condition,
/// the nominal model, the thrusters the metrics refer to.
#[derive(Debug)]
pub struct Prepared {
    /// The spec.
    pub spec: BenchmarkSpec,
    /// The gains.
    pub gains: Gains,
    /// The nominal model every controller is given.
    pub nominal: NominalModel,
    /// Per trajectory: the nominal, thruster-limited, noisy and thrusters + noisy scenarios.
    pub scenarios: Vec<[Scenario; 4]>,
    /// The T200 layout the metrics of ideal runs refer to.
    pub layout: ThrusterLayout,
    /// The Monte Carlo draws' spec.
    pub sweep: SweepSpec,
}

/// The scenario of one trajectory under a condition (`thrusters`, `noisy`).
///
/// # Errors
/// An invalid combination, with the field.
pub fn trajectory_scenario(
    spec: &BenchmarkSpec,
    trajectory: &Trajectory,
    thrusters: bool,
    noisy: bool,
    base: Option<&Path>,
) -> Result<Scenario, Error> {
    let mut s: ScenarioSpec = Scenario::paper()?.spec().clone();
    s.name = format!("{}: {}", spec.name, trajectory.name);
    s.vehicle = spec.vehicle.clone();
    s.controller = spec.sg.clone();
    s.path = trajectory.path.clone();
    s.initial_offset = trajectory.initial_offset;
    s.earth_current = trajectory.current;
    if let Some(plant) = spec.plant {
        s.plant = plant;
    }
    if thrusters {
        s.actuators = Some(spec.thrusters.clone());
    }
    if noisy {
        s.sensors = Some(spec.sensors.clone());
        s.estimator = Some(spec.estimator.clone());
    }
    Scenario::from_spec(
        s,
        &format!("benchmark trajectory `{}`", trajectory.name),
        base,
    )
    .map_err(Error::from)
}

impl Prepared {
    /// Validates the spec and the gains and builds every scenario. Nothing has run.
    ///
    /// # Errors
    /// What is wrong, naming the field.
    pub fn new(spec: BenchmarkSpec, gains: Gains, base: Option<&Path>) -> Result<Self, Error> {
        spec.validate()?;
        gains.validate()?;
        for kind in &spec.controllers {
            gains.of(*kind)?;
        }
        let mut scenarios = Vec::with_capacity(spec.trajectories.len());
        for t in &spec.trajectories {
            scenarios.push([
                trajectory_scenario(&spec, t, false, false, base)?,
                trajectory_scenario(&spec, t, true, false, base)?,
                trajectory_scenario(&spec, t, false, true, base)?,
                trajectory_scenario(&spec, t, true, true, base)?,
            ]);
        }
        let plant = scenarios[0][0].vehicle();
        let nominal = nominal_model(plant)?;
        let layout = scenarios[0][1]
            .actuation()
            .as_ref()
            .map(|a| a.layout.clone())
            .ok_or(Error::NoThrusters)?;
        let sweep = SweepSpec {
            uncertainty: spec.uncertainty.clone(),
            runs: spec.runs,
            seed: spec.seed,
            plant: spec.plant.unwrap_or_default(),
            origin: monte_carlo::spec::Origin(spec.origin().to_owned()),
            ..SweepSpec::paper()
        };
        // The distributions by montecarlo's own rules (a reversed range, a negative factor…),
        // named in the benchmark spec's file.
        sweep.validate(spec.origin())?;
        // Every controller's gains by its own law's rules (NaN, out of range, (38)–(39)),
        // before anything runs: a refused law would otherwise be a table of failed cells.
        for kind in &spec.controllers {
            let h = spec.sg.period;
            build_law(
                *kind,
                &gains.of(*kind)?,
                &nominal.vehicle,
                nominal.vehicle.mass_matrix(),
                &spec.sg,
                h,
            )
            .map_err(|e| SpecError::Gains {
                origin: gains.origin().to_owned(),
                controller: *kind,
                problem: e.to_string(),
            })?;
        }
        Ok(Self {
            spec,
            gains,
            nominal,
            scenarios,
            layout,
            sweep,
        })
    }

    /// The law of `kind` with its gains, the nominal model and the M it is given (the nominal
    /// M × `mass_factor`).
    ///
    /// # Errors
    /// Invalid gains.
    pub fn law(
        &self,
        kind: ControllerKind,
        mass_factor: f64,
    ) -> Result<Box<dyn ControlLaw>, Error> {
        let gains = self.gains.of(kind)?;
        let nominal = &self.nominal.vehicle;
        let mass: Matrix6 = nominal.mass_matrix() * mass_factor;
        let h = self.spec.sg.period;
        build_law(kind, &gains, nominal, &mass, &self.spec.sg, h)
    }
}

/// The law of `kind` with `gains`, a nominal vehicle (for the baselines' D and g), the M it is
/// given and the speed-gradient base configuration (Γ, order, h).
///
/// # Errors
/// Invalid gains, or gains of another controller.
pub fn build_law(
    kind: ControllerKind,
    gains: &LawGains,
    nominal: &vehicle_dynamics::Vehicle,
    mass: &Matrix6,
    sg: &sg_adaptive::ControllerConfig,
    h: f64,
) -> Result<Box<dyn ControlLaw>, Error> {
    let wrong = || SpecError::WrongGains {
        origin: "gains".to_owned(),
        controller: kind,
        gains: format!("{gains:?}"),
    };
    Ok(match (kind, gains) {
        (
            ControllerKind::SgPaper
            | ControllerKind::SgRobust
            | ControllerKind::SgFromMass
            | ControllerKind::SgFast
            | ControllerKind::SgField,
            LawGains::SpeedGradient(g),
        ) => {
            let mut c = if kind == ControllerKind::SgField {
                {
                    let mut config = sg_adaptive::ControllerConfig::robust();
                    config.period = sg.period;
                    config
                }
            } else {
                sg.clone()
            };
            c.k_p = Gain::Scalar(g.k_p);
            c.k_v = Gain::Scalar(g.k_v);
            if kind == ControllerKind::SgRobust {
                c.robust.leakage = BEST_LEAKAGE;
            }
            if kind == ControllerKind::SgFromMass {
                c.coriolis = CoriolisModel::FromMass;
            }
            if kind == ControllerKind::SgFast {
                c.period = FAST_PERIOD;
                c.gamma = sg.gamma.scaled((sg.period / FAST_PERIOD).powi(2));
            }
            let controller = Controller::new(&c, mass)?;
            Box::new(SgLaw::lean(controller))
        }
        (ControllerKind::CascadePid, LawGains::Cascade(g)) => {
            Box::new(CascadePid::new(mass, h, g)?)
        }
        (ControllerKind::PidRestoring, LawGains::Pid(g)) => {
            Box::new(PidLaw::new(nominal, *mass, h, g)?)
        }
        (ControllerKind::ComputedTorque, LawGains::Pid(g)) => {
            Box::new(ComputedTorque::new(nominal, *mass, h, g)?)
        }
        (ControllerKind::AdaptiveSmc, LawGains::SlidingMode(g)) => {
            Box::new(AdaptiveSmc::new(nominal, *mass, h, g)?)
        }
        _ => return Err(wrong().into()),
    })
}

/// The σ-modification of [`ControllerKind::SgRobust`] (1/s): the sensor study's recommendation.
pub const BEST_LEAKAGE: f64 = 0.01;

/// The period of the continuous-time analogue (s).
pub const FAST_PERIOD: f64 = 0.01;

/// The conditions of one run each (the Monte Carlo and realistic ones have several), in job
/// order.
const SINGLE: [Condition; 9] = [
    Condition::Nominal,
    Condition::Thrusters,
    Condition::Noisy,
    Condition::MassError,
    Condition::Delay50,
    Condition::Delay150,
    Condition::Dvl5,
    Condition::Offset,
    Condition::Field,
];

/// One job of the benchmark.
#[derive(Clone, Copy, Debug)]
enum Job {
    Single(Condition),
    Mass { factor: usize },
    Draw { index: u64 },
    Seed { seed: u64 },
}

/// The scenario of a single-run condition (or of a realistic-sensors seed).
///
/// # Errors
/// The condition's scenario is refused (a sensor setting of the benchmark spec out of range).
fn condition_scenario(
    p: &Prepared,
    traj: usize,
    condition: Condition,
    seed: u64,
) -> Result<Scenario, Error> {
    let [nominal, thrusters, noisy, field] = &p.scenarios[traj];
    let edited = match condition {
        Condition::Thrusters => return Ok(thrusters.clone()),
        Condition::Noisy => return Ok(noisy.clone()),
        Condition::Nominal | Condition::Uncertain | Condition::MassError => {
            return Ok(nominal.clone());
        }
        Condition::Delay50 | Condition::Delay150 => {
            let d = FIELD_DELAYS[usize::from(condition == Condition::Delay150)];
            nominal.with_spec(|s| s.timing = TimingSpec::delay(d))
        }
        Condition::Realistic => {
            noisy.with_spec(|s| s.sensors = Some(SensorSpec::realistic_stamped(seed)))
        }
        Condition::Dvl5 => {
            let mut sensors = p.spec.sensors.clone();
            sensors.nu_rate[..3].fill(DVL_RATE);
            // On its own clock, as in `SensorSpec::realistic_stamped`.
            sensors.nu_phase[..3].fill(closed_loop::sensors::DVL_PHASE);
            sensors.nu_latency[..3].fill(closed_loop::sensors::DVL_LATENCY);
            noisy.with_spec(|s| s.sensors = Some(sensors))
        }
        Condition::Offset => nominal.with_spec(|s| {
            for (o, d) in s.initial_offset.iter_mut().zip(FIELD_OFFSET) {
                *o += d;
            }
        }),
        Condition::Field => field.with_spec(|s| s.timing = TimingSpec::delay(FIELD_TUNING_DELAY)),
    };
    edited.map_err(Error::from)
}

/// A controller's robustness on one trajectory, measured in simulation
/// ([`closed_loop::robustness`]).
#[derive(Clone, Debug, Serialize)]
pub struct RobustnessRow {
    /// The controller.
    pub controller: ControllerKind,
    /// The trajectory's name.
    pub trajectory: String,
    /// The simulated delay margin (s; None: does not fly without delay; [`MARGIN_LIMIT`]: at
    /// least that).
    pub delay_margin: Option<f64>,
    /// The largest extra initial offset along [`OFFSET_DIRECTION`] it recovers from (units: m
    /// with 10° of heading per m; None: not even its own; [`OFFSET_LIMIT`]: at least that).
    pub offset: Option<f64>,
    /// The linear margin of [`sg_adaptive::margins`] (speed-gradient laws with s = 1 only).
    pub linear_margin: Option<f64>,
}

/// One point of a controller's front: its nominal RMSE against its delay margin at one ω.
#[derive(Clone, Debug, Serialize)]
pub struct ParetoPoint {
    /// The controller.
    pub controller: ControllerKind,
    /// ω (rad/s).
    pub bandwidth: f64,
    /// The position RMSE on the first trajectory, nominal (m; NaN: diverged).
    pub rmse_position: f64,
    /// The simulated delay margin on the first trajectory (s; None: does not fly).
    pub delay_margin: Option<f64>,
    /// The first trajectory with the realistic sensors completes on every seed with a position
    /// RMSE below [`FIELD_REALISTIC_RMSE`].
    pub realistic: bool,
    /// … with the 5 Hz DVL, a position RMSE below [`FIELD_DVL_RMSE`].
    pub dvl: bool,
    /// … from the 2 m / 20° offset, it flies ([`robustness::flies`]).
    pub offset: bool,
}

/// The field targets on delay: a simulated delay margin of at least this (s).
pub const FIELD_MARGIN_TARGET: f64 = 0.15;
/// A controller flies the realistic suite when its position RMSE stays below this (m): the USBL's
/// 0.3 m noise filtered, not a divergence or a metre-scale oscillation.
pub const FIELD_REALISTIC_RMSE: f64 = 0.15;
/// A controller flies the 5 Hz DVL when its position RMSE stays below this (m).
pub const FIELD_DVL_RMSE: f64 = 0.05;

impl ParetoPoint {
    /// All the field targets at once: margin ≥ [`FIELD_MARGIN_TARGET`], the realistic suite, the
    /// slow DVL and the large offset.
    pub fn meets_field_targets(&self) -> bool {
        self.delay_margin.is_some_and(|m| m >= FIELD_MARGIN_TARGET)
            && self.realistic
            && self.dvl
            && self.offset
            && self.rmse_position.is_finite()
    }
}

/// The most accurate point (nominal RMSE on the first trajectory) of each controller that meets
/// every field target; controllers with none are left out.
pub fn field_front(points: &[ParetoPoint]) -> Vec<&ParetoPoint> {
    let mut best: Vec<&ParetoPoint> = Vec::new();
    for x in points.iter().filter(|x| x.meets_field_targets()) {
        match best.iter_mut().find(|b| b.controller == x.controller) {
            Some(b) if x.rmse_position < b.rmse_position => *b = x,
            Some(_) => {}
            None => best.push(x),
        }
    }
    best.sort_by(|a, b| a.rmse_position.total_cmp(&b.rmse_position));
    best
}

/// The scenario a controller flies for `traj` (its own plant integrator for the fast analogue).
///
/// # Errors
/// The fast plant integrator is refused for the scenario.
fn for_kind(p: &Prepared, kind: ControllerKind, s: Scenario) -> Result<Scenario, Error> {
    match p.spec.fast_plant {
        Some(plant) if kind == ControllerKind::SgFast => {
            s.with_spec(|sp| sp.plant = plant).map_err(Error::from)
        }
        _ => Ok(s),
    }
}

fn robustness_row(p: &Prepared, kind: ControllerKind, traj: usize) -> RobustnessRow {
    // A scenario that cannot be built does not fly: no margin, no offset.
    let s = for_kind(p, kind, p.scenarios[traj][0].clone()).ok();
    let make = || p.law(kind, 1.0).map_err(Into::into);
    let linear = if kind == ControllerKind::SgFast {
        None
    } else {
        sg_law_margin(p, kind)
    };
    RobustnessRow {
        controller: kind,
        trajectory: p.spec.trajectories[traj].name.clone(),
        delay_margin: s
            .as_ref()
            .and_then(|s| robustness::simulated_delay_margin(s, &make, MARGIN_LIMIT)),
        offset: s.as_ref().and_then(|s| {
            robustness::largest_initial_offset(s, &make, OFFSET_DIRECTION, OFFSET_LIMIT)
        }),
        linear_margin: linear,
    }
}

/// The linear delay margin of a speed-gradient law of the benchmark with its tuned gains.
fn sg_law_margin(p: &Prepared, kind: ControllerKind) -> Option<f64> {
    let LawGains::SpeedGradient(g) = p.gains.of(kind).ok()? else {
        return None;
    };
    let mut c = if kind == ControllerKind::SgField {
        sg_adaptive::ControllerConfig::robust()
    } else {
        p.spec.sg.clone()
    };
    c.k_p = Gain::Scalar(g.k_p);
    c.k_v = Gain::Scalar(g.k_v);
    if kind == ControllerKind::SgFromMass {
        c.coriolis = CoriolisModel::FromMass;
    }
    if kind == ControllerKind::SgRobust {
        c.robust.leakage = BEST_LEAKAGE;
    }
    Controller::new(&c, p.nominal.vehicle.mass_matrix())
        .ok()?
        .margins()?
        .delay_margin
}

fn pareto_point(p: &Prepared, kind: ControllerKind, omega: f64) -> ParetoPoint {
    let gains = kind.gains_for_bandwidth(omega);
    let nominal = &p.nominal.vehicle;
    let make = || {
        build_law(
            kind,
            &gains,
            nominal,
            nominal.mass_matrix(),
            &p.spec.sg,
            p.spec.sg.period,
        )
        .map_err(Into::into)
    };
    let s = &p.scenarios[0][0];
    let rmse_position = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        robustness::run_fresh(s, &make)
            .ok()
            .filter(robustness::completed)
            .map_or(f64::NAN, |run| {
                metrics(&run, p.spec.warmup, &p.layout).rmse_position
            })
    }))
    .unwrap_or(f64::NAN);
    let delay_margin = robustness::simulated_delay_margin(s, &make, MARGIN_LIMIT);
    // The other field targets, only where the margin is met (they cost a run each).
    let checked = delay_margin.is_some_and(|m| m >= FIELD_MARGIN_TARGET);
    let rmse_below = |c: Condition, seed: u64, limit: f64| {
        let Ok(sc) = condition_scenario(p, 0, c, seed).and_then(|s| for_kind(p, kind, s)) else {
            return false;
        };
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            robustness::run_fresh(&sc, &make)
                .ok()
                .filter(robustness::completed)
                .is_some_and(|run| metrics(&run, p.spec.warmup, &p.layout).rmse_position < limit)
        }))
        .unwrap_or(false)
    };
    let realistic = checked
        && REALISTIC_SEEDS
            .iter()
            .all(|seed| rmse_below(Condition::Realistic, *seed, FIELD_REALISTIC_RMSE));
    let dvl = checked && rmse_below(Condition::Dvl5, 0, FIELD_DVL_RMSE);
    let offset = checked
        && condition_scenario(p, 0, Condition::Offset, 0)
            .and_then(|s| for_kind(p, kind, s))
            .is_ok_and(|sc| {
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    robustness::run_fresh(&sc, &make)
                        .ok()
                        .is_some_and(|run| robustness::flies(&run))
                }))
                .unwrap_or(false)
            });
    ParetoPoint {
        controller: kind,
        bandwidth: omega,
        rmse_position,
        delay_margin,
        realistic,
        dvl,
        offset,
    }
}

/// A row of the table: one controller, trajectory and condition.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// The controller.
    pub controller: ControllerKind,
    /// The trajectory's name.
    pub trajectory: String,
    /// The condition.
    pub condition: Condition,
    /// Runs behind the row (1, or the Monte Carlo runs).
    pub runs: usize,
    /// Runs that flew the path.
    pub completed: usize,
    /// The metrics: of the run, or over the completed Monte Carlo runs (medians; max ‖η̃‖: the
    /// 95th percentile). NaN when no run completed.
    pub metrics: Metrics,
}

/// The tolerated range of the M factor of one controller on one trajectory.
#[derive(Clone, Debug, Serialize)]
pub struct MassRange {
    /// The controller.
    pub controller: ControllerKind,
    /// The trajectory's name.
    pub trajectory: String,
    /// The smallest and largest factor of the contiguous run of tolerated factors around 1
    /// (None: the nominal M itself is not tolerated).
    pub range: Option<(f64, f64)>,
    /// Every factor tried, with its position RMSE (∞ when diverged).
    pub tried: Vec<(f64, f64)>,
}

/// (t, ‖η̃(t)‖) of one run, for a figure.
pub type Trace = Vec<(f64, f64)>;

/// What a benchmark run produced.
#[derive(Debug)]
pub struct BenchmarkResult {
    /// The table's rows, controller × trajectory × condition.
    pub rows: Vec<Row>,
    /// The M ranges.
    pub mass_ranges: Vec<MassRange>,
    /// ‖η̃(t)‖ of each controller on each trajectory, nominal and with thrusters (for the
    /// figures): `[trajectory][controller] = (nominal, thrusters)`, sampled at 0.1 s.
    pub traces: Vec<Vec<(Trace, Trace)>>,
    /// Per controller and trajectory: the simulated delay margin and largest offset.
    pub robustness: Vec<RobustnessRow>,
    /// Per controller (the continuous analogue excepted) and ω of the grid: nominal RMSE and
    /// delay margin on the first trajectory. Empty unless asked for.
    pub pareto: Vec<ParetoPoint>,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// Runs made.
    pub total_runs: usize,
}

fn trace(run: &RunResult) -> Trace {
    let every = ((0.1 / run.h).round() as usize).max(1);
    run.records
        .iter()
        .step_by(every)
        .map(|r| (r.t, r.eta_err))
        .collect()
}

/// The nearest-rank quantile of the toolkit ([`closed_loop::ensemble::quantile`]), NaN for no
/// values (a table cell).
fn quantile(v: Vec<f64>, q: f64) -> f64 {
    closed_loop::ensemble::quantile(v, q).unwrap_or(f64::NAN)
}

/// The Monte Carlo row from its runs' metrics.
fn aggregate(all: &[Metrics]) -> (usize, Metrics) {
    let ok: Vec<_> = all.iter().filter(|m| m.completed()).collect();
    let median = |f: fn(&Metrics) -> f64| quantile(ok.iter().map(|m| f(m)).collect(), 0.5);
    let first_failure = all
        .iter()
        .filter_map(|m| m.diverged.clone())
        .min_by(|a, b| a.0.total_cmp(&b.0));
    (
        ok.len(),
        Metrics {
            diverged: if ok.is_empty() { first_failure } else { None },
            rmse_position: median(|m| m.rmse_position),
            rmse_attitude: median(|m| m.rmse_attitude),
            max_error: quantile(ok.iter().map(|m| m.max_error).collect(), 0.95),
            energy: median(|m| m.energy),
            rms_thrust: median(|m| m.rms_thrust),
            saturated: median(|m| m.saturated),
        },
    )
}

/// Runs one job (never panics: a panicking run is a diverged one).
fn run_job(
    p: &Prepared,
    kind: ControllerKind,
    traj: usize,
    job: Job,
) -> (Metrics, Option<RunResult>) {
    let spec = &p.spec;
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let (scenario, factor) = match job {
            Job::Single(condition) => {
                let s = condition_scenario(p, traj, condition, 0)?;
                let f = if condition == Condition::MassError {
                    spec.mass_error_row
                } else {
                    1.0
                };
                (s, f)
            }
            Job::Mass { factor } => (p.scenarios[traj][0].clone(), spec.mass_errors[factor]),
            Job::Seed { seed } => (
                condition_scenario(p, traj, Condition::Realistic, seed)?,
                1.0,
            ),
            Job::Draw { index } => {
                let factors = p.sweep.sample(p.sweep.seed, index);
                let s =
                    monte_carlo::run::perturbed(&p.scenarios[traj][0], &p.sweep, &factors, index)?;
                (s, 1.0)
            }
        };
        let scenario = for_kind(p, kind, scenario)?;
        let mut law = p.law(kind, factor)?;
        let run = run_law(
            &scenario,
            law.as_mut(),
            RunOptions {
                lean: true,
                ..RunOptions::default()
            },
        )?;
        Ok::<_, Error>(run)
    }));
    // A job that fails outside the loop (the loop ends its own failures, panics included, as a
    // run's `Stop` with their time) fails before its first period: at t = 0.
    let failed = |cause: String| Metrics {
        diverged: Some((0.0, cause)),
        rmse_position: f64::NAN,
        rmse_attitude: f64::NAN,
        max_error: f64::NAN,
        energy: f64::NAN,
        rms_thrust: f64::NAN,
        saturated: f64::NAN,
    };
    match result {
        Ok(Ok(run)) => (metrics(&run, spec.warmup, &p.layout), Some(run)),
        Ok(Err(cause)) => (failed(cause.to_string()), None),
        Err(panic) => (failed(closed_loop::ensemble::panic_message(&*panic)), None),
    }
}

/// Runs the benchmark on `threads` worker threads (0: all cores). Deterministic: the same spec
/// and gains give the same table for any thread count.
///
/// # Errors
/// The thread pool cannot be built.
pub fn run(p: &Prepared, threads: usize, pareto: bool) -> Result<BenchmarkResult, Error> {
    run_with(p, threads, pareto, &crate::progress::Progress::quiet())
}

/// [`run`], its three stages (the table runs, the robustness searches, the front) shown on
/// `progress`.
///
/// # Errors
/// As [`run`].
pub fn run_with(
    p: &Prepared,
    threads: usize,
    pareto: bool,
    progress: &crate::progress::Progress,
) -> Result<BenchmarkResult, Error> {
    let start = std::time::Instant::now();
    let spec = &p.spec;
    let kinds = &spec.controllers;
    let jobs = jobs(spec);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let stage = progress.stage("table runs", jobs.len(), "runs");
    let results: Vec<(Metrics, Option<Trace>)> = pool.install(|| {
        jobs.par_iter()
            .map(|(kind, traj, job)| {
                let (m, run) = run_job(p, *kind, *traj, *job);
                let keep = matches!(job, Job::Single(Condition::Nominal | Condition::Thrusters));
                stage.inc();
                (m, if keep { run.as_ref().map(trace) } else { None })
            })
            .collect()
    });
    drop(stage);
    let pairs: Vec<(ControllerKind, usize)> = kinds
        .iter()
        .flat_map(|k| (0..spec.trajectories.len()).map(move |t| (*k, t)))
        .collect();
    let stage = progress.stage(
        "delay-margin and initial-offset searches",
        pairs.len(),
        "searches",
    );
    let robustness: Vec<RobustnessRow> = pool.install(|| {
        pairs
            .par_iter()
            .map(|(kind, traj)| {
                let row = robustness_row(p, *kind, *traj);
                stage.inc();
                row
            })
            .collect()
    });
    drop(stage);
    let fronts: Vec<(ControllerKind, f64)> = if pareto {
        kinds
            .iter()
            .filter(|k| **k != ControllerKind::SgFast)
            .flat_map(|k| spec.bandwidths.iter().map(move |w| (*k, *w)))
            .collect()
    } else {
        Vec::new()
    };
    let stage = (!fronts.is_empty()).then(|| progress.stage("the front", fronts.len(), "points"));
    let pareto: Vec<ParetoPoint> = pool.install(|| {
        fronts
            .par_iter()
            .map(|(kind, w)| {
                let point = pareto_point(p, *kind, *w);
                if let Some(s) = &stage {
                    s.inc();
                }
                point
            })
            .collect()
    });
    drop(stage);
    let (rows, mass_ranges, traces) = tabulate(spec, &results)?;
    Ok(BenchmarkResult {
        rows,
        mass_ranges,
        traces,
        robustness,
        pareto,
        seconds: start.elapsed().as_secs_f64(),
        total_runs: jobs.len(),
    })
}

/// Every run of the benchmark, in the order [`tabulate`] reads them: for each controller and
/// trajectory, the single-run conditions, the M errors, the Monte Carlo draws, the realistic
/// seeds.
fn jobs(spec: &BenchmarkSpec) -> Vec<(ControllerKind, usize, Job)> {
    let mut jobs = Vec::new();
    for kind in &spec.controllers {
        for traj in 0..spec.trajectories.len() {
            jobs.extend(SINGLE.iter().map(|c| (*kind, traj, Job::Single(*c))));
            jobs.extend(
                (0..spec.mass_errors.len()).map(|f| (*kind, traj, Job::Mass { factor: f })),
            );
            jobs.extend((0..spec.runs as u64).map(|i| (*kind, traj, Job::Draw { index: i })));
            jobs.extend(REALISTIC_SEEDS.map(|seed| (*kind, traj, Job::Seed { seed })));
        }
    }
    jobs
}

/// The traces of one trajectory: (nominal, thrusters) for each controller.
type TrajectoryTraces = Vec<(Trace, Trace)>;

/// The table's rows, the M-error ranges and the traces of each trajectory.
type Tabulated = (Vec<Row>, Vec<MassRange>, Vec<TrajectoryTraces>);

/// The results of [`jobs`], in their order, as the table's rows, the M-error ranges and the
/// traces of the nominal and thruster runs.
fn tabulate(
    spec: &BenchmarkSpec,
    results: &[(Metrics, Option<Trace>)],
) -> Result<Tabulated, Error> {
    let kinds = &spec.controllers;
    let mut rows = Vec::new();
    let mut mass_ranges = Vec::new();
    let mut traces = vec![vec![(Vec::new(), Vec::new()); kinds.len()]; spec.trajectories.len()];
    let mut i = 0;
    let mut take = |n: usize| {
        let part: Vec<Metrics> = results[i..i + n].iter().map(|r| r.0.clone()).collect();
        let range = i..i + n;
        i += n;
        (part, range)
    };
    for (k, kind) in kinds.iter().enumerate() {
        for (traj, t) in spec.trajectories.iter().enumerate() {
            let (single, range) = take(SINGLE.len());
            for (c, r) in SINGLE.iter().zip(&results[range]) {
                match c {
                    Condition::Nominal => traces[traj][k].0 = r.1.clone().unwrap_or_default(),
                    Condition::Thrusters => traces[traj][k].1 = r.1.clone().unwrap_or_default(),
                    _ => {}
                }
            }
            let singles: Vec<(Condition, Metrics)> = SINGLE.iter().copied().zip(single).collect();
            let (mass, _) = take(spec.mass_errors.len());
            let (draws, _) = take(spec.runs);
            let (seeds, _) = take(REALISTIC_SEEDS.len());
            for c in Condition::ALL {
                let (runs, completed, metrics) = if c == Condition::Uncertain {
                    let (ok, m) = aggregate(&draws);
                    (spec.runs, ok, m)
                } else if c == Condition::Realistic {
                    let (ok, m) = aggregate(&seeds);
                    (seeds.len(), ok, m)
                } else {
                    let m = singles
                        .iter()
                        .find(|(cc, _)| *cc == c)
                        .map(|(_, m)| m.clone())
                        .ok_or(Error::Internal("a condition without its run"))?;
                    (1, usize::from(m.completed()), m)
                };
                rows.push(Row {
                    controller: *kind,
                    trajectory: t.name.clone(),
                    condition: c,
                    runs,
                    completed,
                    metrics,
                });
            }
            mass_ranges.push(mass_range(spec, *kind, &t.name, &mass));
        }
    }
    Ok((rows, mass_ranges, traces))
}

/// The contiguous run of tolerated factors around 1 (tolerated: flew the path with a position
/// RMSE ≤ the spec's `tolerance`).
fn mass_range(spec: &BenchmarkSpec, kind: ControllerKind, name: &str, m: &[Metrics]) -> MassRange {
    let mut tried: Vec<(f64, f64)> = spec
        .mass_errors
        .iter()
        .zip(m)
        .map(|(f, m)| {
            (
                *f,
                if m.completed() {
                    m.rmse_position
                } else {
                    f64::INFINITY
                },
            )
        })
        .collect();
    tried.sort_by(|a, b| a.0.total_cmp(&b.0));
    let ok = |e: f64| e <= spec.tolerance;
    let range = tried
        .iter()
        .position(|(f, _)| (*f - 1.0).abs() < 1e-12)
        .filter(|&i| ok(tried[i].1))
        .map(|one| {
            let mut lo = one;
            while lo > 0 && ok(tried[lo - 1].1) {
                lo -= 1;
            }
            let mut hi = one;
            while hi + 1 < tried.len() && ok(tried[hi + 1].1) {
                hi += 1;
            }
            (tried[lo].0, tried[hi].0)
        });
    MassRange {
        controller: kind,
        trajectory: name.to_owned(),
        range,
        tried,
    }
}
