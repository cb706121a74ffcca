//! The studies of the report, run on the scenario's plant and path: baselines, ablation, the
//! (h, s) grid, noise, a second vehicle, branch statistics, identifiability.

use super::identifiability::{Identifiability, identifiability};
use super::row::{Row, row};
use crate::Error;
use ab_sampled::AbCoefficients;
use closed_loop::baselines::{NominalSource, PidGains, PidLaw, ideal_estimates, nominal_model};
use closed_loop::scenario::{NoiseSpec, Scenario, ScenarioSpec, VehicleSource};
use closed_loop::summary::{Summary, summarise};
use closed_loop::{RunOptions, RunResult, run_config, run_law};
use serde::Serialize;
use sg_adaptive::{ControllerConfig, Gain, GammaSpec, Tau2Rule};
use vehicle_dynamics::VehicleModel;
use vehicle_dynamics::params::Matrix6Spec;

/// One cell of the (h, s) grid.
#[derive(Clone, Debug, Serialize)]
pub struct GridCell {
    /// h (s).
    pub h: f64,
    /// s.
    pub order: usize,
    /// K_p and K_v used (scaled to stay inside (38)–(39)).
    pub k_p: f64,
    /// K_v.
    pub k_v: f64,
    /// The summary.
    pub summary: Summary,
}

/// Everything the report contains, also written as `studies.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Studies {
    /// Baselines.
    pub baselines: Vec<Row>,
    /// Ablation.
    pub ablation: Vec<Row>,
    /// Residual vs (h, s).
    pub grid: Vec<GridCell>,
    /// Measurement noise.
    pub noise: Vec<Row>,
    /// A second vehicle.
    pub second_vehicle: Vec<Row>,
    /// The τ₂ branch statistics against K_v.
    pub branches_vs_k_v: Vec<Row>,
    /// How well the case study excites the adaptive parameters.
    pub identifiability: Identifiability,
    /// The paper's manoeuvre through the vehicle's thrusters (empty when it has none).
    pub thrusters: Vec<super::thrusters::ThrusterRow>,
    /// Noisy measurements, estimators, robust adaptation, an hour of station keeping.
    pub sensors: super::sensors::SensorStudy,
    /// The thruster study's figure run (T200 16 V, exact allocator, told) and its thrusters.
    #[serde(skip)]
    pub thruster_figure_run: Option<(RunResult, vehicle_dynamics::thrusters::ThrusterLayout)>,
    /// Study cells that were not run, each with the reason (a configuration that is invalid for
    /// this scenario, e.g. a gain outside (38)–(39) at its h and s).
    pub skipped: Vec<String>,
}

/// The rows of one study, and the cells skipped because their configuration is invalid for this
/// scenario (a study never runs a controller outside (38)–(39); it says so instead).
struct Collect<'a> {
    scenario: &'a Scenario,
    band: f64,
    skipped: Vec<String>,
}

impl Collect<'_> {
    fn push(&mut self, rows: &mut Vec<Row>, name: &str, run: Result<RunResult, Error>) {
        match run {
            Ok(run) => rows.push(row(name, &run, self.band)),
            Err(e) => self.skipped.push(format!("{name}: skipped, {e}")),
        }
    }

    /// The scenario flown by the controller `c` given the M `m`.
    fn go(&self, c: &ControllerConfig, m: &vehicle_dynamics::Matrix6) -> Result<RunResult, Error> {
        Ok(run_config(self.scenario, c, m, RunOptions::default())?)
    }

    /// A variant of the scenario (its relative paths resolved against the scenario's own folder).
    fn variant(&self, spec: ScenarioSpec, what: &str) -> Result<Scenario, Error> {
        Ok(Scenario::from_spec(spec, what, self.scenario.base_dir())?)
    }
}

/// Runs every study on `scenario` (its plant and path).
///
/// # Errors
/// A configuration error of a study (not a diverging run: those are recorded).
pub fn run_studies(scenario: &Scenario) -> Result<Studies, Error> {
    run_studies_with(scenario, &crate::progress::Progress::quiet())
}

/// [`run_studies`], each study a stage on `progress`.
///
/// # Errors
/// As [`run_studies`].
pub fn run_studies_with(
    scenario: &Scenario,
    progress: &crate::progress::Progress,
) -> Result<Studies, Error> {
    let cfg = &scenario.spec().controller;
    let mass = scenario.controller_mass();
    let mut collect = Collect {
        scenario,
        band: scenario.residual_band().band,
        skipped: Vec::new(),
    };
    let stage = |name: &str| progress.stage(name, 0, "");
    let s = stage("baselines");
    let baselines = baselines(&mut collect)?;
    drop(s);
    let s = stage("ablation");
    let ablation = ablation(&mut collect);
    drop(s);
    let s = stage("the (h, s) grid");
    let grid = grid(&mut collect)?;
    drop(s);
    let s = stage("measurement noise");
    let noise = noise(&mut collect);
    drop(s);
    let s = stage("a second vehicle");
    let second_vehicle = second_vehicle(&mut collect);
    drop(s);
    let s = stage("τ₂ branches against K_v, identifiability");
    let branches_vs_k_v = branches_vs_k_v(&mut collect)?;
    let main = collect.go(cfg, mass)?;
    let identifiability = identifiability(&main.records, mass, 2)?;
    drop(s);
    let mut skipped = collect.skipped;
    let s = stage("thrusters");
    let thruster = super::thrusters::thruster_study(scenario);
    drop(s);
    skipped.extend(thruster.skipped);
    let thruster_figure_run = thruster
        .figure_run
        .and_then(|(s, run)| s.actuation().map(|a| (run, a.layout.clone())));
    let s = stage("sensors and estimation (an hour of station keeping)");
    let sensors = super::sensors::sensor_study(scenario);
    drop(s);
    skipped.extend(sensors.skipped.iter().cloned());
    Ok(Studies {
        sensors,
        thrusters: thruster.rows,
        thruster_figure_run,
        baselines,
        ablation,
        grid,
        noise,
        second_vehicle,
        branches_vs_k_v,
        identifiability,
        skipped,
    })
}

/// The paper's controller against (a) the same structure with fixed nominal parameters, (b) a
/// PID with restoring compensation, (c) itself at h = 0.01 s (the continuous-time limit).
fn baselines(collect: &mut Collect<'_>) -> Result<Vec<Row>, Error> {
    let scenario = collect.scenario;
    let cfg = &scenario.spec().controller;
    let mass = scenario.controller_mass();
    // The scenario's vehicle's nominal model: the other published set, or the plant perturbed.
    let nominal_model = nominal_model(scenario.vehicle())?;
    let nominal = nominal_model.vehicle.clone();
    let nominal_name = match &nominal_model.source {
        NominalSource::Published(_) => nominal.name().to_owned(),
        NominalSource::Perturbed => "the plant perturbed".to_owned(),
    };
    let mut fixed = cfg.clone();
    fixed.gamma = GammaSpec::off();
    fixed.initial_estimates = Some(
        ideal_estimates(&nominal)
            .iter()
            .map(Matrix6Spec::from_matrix)
            .collect(),
    );
    let mut pid = PidLaw::new(
        &nominal,
        *nominal.mass_matrix(),
        cfg.period,
        &PidGains {
            omega: 3.0,
            zeta: 1.0,
            integral: 0.3,
        },
    )?;
    let mut small_h = cfg.clone();
    small_h.period = 0.01;
    small_h.gamma = cfg.gamma.scaled((cfg.period / 0.01).powi(2));
    let mut baselines = Vec::new();
    let run = collect.go(cfg, mass);
    collect.push(
        &mut baselines,
        "adaptive speed gradient (the paper's controller; knows M only)",
        run,
    );
    let run = collect.go(&fixed, nominal.mass_matrix());
    collect.push(
        &mut baselines,
        &format!("(a) same structure, fixed nominal parameters ({nominal_name}: M and U*)"),
        run,
    );
    collect.push(
        &mut baselines,
        &format!(
            "(b) PID + restoring compensation (nominal M, g: {nominal_name}; ω = 3 rad/s, ζ = 1)"
        ),
        run_law(scenario, &mut pid, RunOptions::default()).map_err(Error::from),
    );
    let run = collect.go(&small_h, mass);
    collect.push(
        &mut baselines,
        "(c) adaptive speed gradient at h = 0.01 s, Γ × (h₀/h)² (continuous-time limit)",
        run,
    );
    Ok(baselines)
}

/// The τ₂ rules, adaptation off, the plain gradient law and a gentler step bound.
fn ablation(collect: &mut Collect<'_>) -> Vec<Row> {
    let cfg = &collect.scenario.spec().controller;
    let mass = collect.scenario.controller_mass();
    let mut variants = Vec::new();
    for (name, rule) in [
        ("τ₂ from (27), min ‖τ₂‖ (default)", Tau2Rule::MinNormTau2),
        ("τ₂ from (27), min ‖τ₁ + τ₂‖", Tau2Rule::MinNormTotal),
        (
            "τ₂: nearest point of the root sphere",
            Tau2Rule::NearestOnSphere,
        ),
        ("τ₂ always from (42)", Tau2Rule::AlwaysSuboptimal),
        ("τ₂ = 0", Tau2Rule::Off),
    ] {
        let mut c = cfg.clone();
        c.tau2 = rule;
        variants.push((name, c));
    }
    let mut off = cfg.clone();
    off.gamma = GammaSpec::off();
    variants.push(("adaptation off (U = 0 held)", off));
    let mut unnormalised = cfg.clone();
    unnormalised.normalised = false;
    variants.push(("plain gradient law (28), no normalisation", unnormalised));
    let mut gentle = cfg.clone();
    gentle.step_bound = 0.25;
    variants.push(("normalised, κ_max = 0.25 (slower adaptation)", gentle));
    let mut ablation = Vec::new();
    for (name, c) in variants {
        let run = collect.go(&c, mass);
        collect.push(&mut ablation, name, run);
    }
    ablation
}

/// The residual against (h, s): K_p, K_v capped at 1/a₁ to stay inside (38)–(39), Γ × (h₀/h)².
fn grid(collect: &mut Collect<'_>) -> Result<Vec<GridCell>, Error> {
    let cfg = &collect.scenario.spec().controller;
    let mass = collect.scenario.controller_mass();
    let mut grid = Vec::new();
    for order in 1..=4 {
        for h in [0.2, 0.1, 0.05, 0.025] {
            let a1 = AbCoefficients::new(order)?.a(1, h);
            let base = |g: &Gain| match g {
                Gain::Scalar(x) => *x,
                _ => 5.0,
            };
            let (k_p, k_v) = (base(&cfg.k_p).min(1.0 / a1), base(&cfg.k_v).min(1.0 / a1));
            let mut c = cfg.clone();
            c.order = order;
            c.period = h;
            c.input_model = ab_sampled::InputModel::ZeroOrderHold;
            c.k_p = Gain::Scalar(k_p);
            c.k_v = Gain::Scalar(k_v);
            c.gamma = cfg.gamma.scaled((cfg.period / h).powi(2));
            match collect.go(&c, mass) {
                Ok(run) => grid.push(GridCell {
                    h,
                    order,
                    k_p,
                    k_v,
                    summary: summarise(&run, collect.band),
                }),
                Err(e) => collect.skipped.push(format!(
                    "(h, s) grid cell h = {h}, s = {order}: skipped, {e}"
                )),
            }
        }
    }
    Ok(grid)
}

/// White measurement noise of three sizes (the paper's controller, no estimator).
fn noise(collect: &mut Collect<'_>) -> Vec<Row> {
    let scenario = collect.scenario;
    let cfg = &scenario.spec().controller;
    let mass = scenario.controller_mass();
    let mut noise = Vec::new();
    for (name, pos, ang, lin, rate) in [
        ("σ = 1e-4 (m, rad, m/s, rad/s)", 1e-4, 1e-4, 1e-4, 1e-4),
        ("σ = 1e-3 (m, rad, m/s, rad/s)", 1e-3, 1e-3, 1e-3, 1e-3),
        (
            "σ_η = 1 cm, 0.5°; σ_ν = 1 cm/s, 0.5°/s (a typical ROV)",
            1e-2,
            0.5f64.to_radians(),
            1e-2,
            0.5f64.to_radians(),
        ),
    ] {
        let mut spec = scenario.spec().clone();
        spec.noise = Some(NoiseSpec {
            eta_sigma: [pos, pos, pos, ang, ang, ang],
            nu_sigma: [lin, lin, lin, rate, rate, rate],
            seed: 7,
        });
        // Each noise level judged against its own band (its measurement floor, `closed_loop::band`).
        let run = collect.variant(spec, "noise study").and_then(|noisy| {
            Ok((
                run_config(&noisy, cfg, mass, RunOptions::default())?,
                noisy.residual_band().band,
            ))
        });
        match run {
            Ok((run, band)) => noise.push(row(name, &run, band)),
            Err(e) => collect.skipped.push(format!("{name}: skipped, {e}")),
        }
    }
    noise
}

/// A second vehicle (RexROV), the same path, the controller knowing only its M.
fn second_vehicle(collect: &mut Collect<'_>) -> Vec<Row> {
    let cfg = &collect.scenario.spec().controller;
    let mut spec = collect.scenario.spec().clone();
    spec.vehicle = VehicleSource::Builtin("rexrov_berg2012".into());
    spec.controller_mass_from = None;
    let run = collect.variant(spec, "RexROV study").and_then(|rex| {
        Ok(run_config(
            &rex,
            cfg,
            rex.controller_mass(),
            RunOptions::default(),
        )?)
    });
    let mut second_vehicle = Vec::new();
    collect.push(
        &mut second_vehicle,
        "RexROV (Berg 2012), same path, M only",
        run,
    );
    second_vehicle
}

/// How often each τ₂ branch is taken depends on K_v: a₁K_v = 1 makes (I − a₁K_v)ṽ = 0 and b̄ = 0.
/// The values are set as a₁K_v, so that they stay inside (39) (a₁K_v < 2) for any h and s; for
/// the paper's h = 0.1 s, s = 1 they are K_v = 2, 5, 7.5, 9, 9.9.
fn branches_vs_k_v(collect: &mut Collect<'_>) -> Result<Vec<Row>, Error> {
    let cfg = &collect.scenario.spec().controller;
    let mass = collect.scenario.controller_mass();
    let a1 = AbCoefficients::new(cfg.order)?.a(1, cfg.period);
    let mut rows = Vec::new();
    for a1_k_v in [0.2, 0.5, 0.75, 0.9, 0.99] {
        let k_v = (a1_k_v / a1 * 1e6).round() / 1e6;
        let mut c = cfg.clone();
        c.k_v = Gain::Scalar(k_v);
        let run = collect.go(&c, mass);
        collect.push(&mut rows, &format!("K_v = {k_v} (a₁K_v = {a1_k_v})"), run);
    }
    Ok(rows)
}
