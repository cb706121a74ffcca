//! The studies of the report, run on the scenario's plant and path: baselines, ablation, the
//! (h, s) grid, noise, a second vehicle, branch statistics, identifiability.

use super::identifiability::{Identifiability, identifiability};
use crate::baselines::{PidLaw, ideal_estimates};
use crate::scenario::{NoiseSpec, Scenario, VehicleSource};
use crate::simulate::{RunOptions, RunResult, run_config, run_law};
use crate::summary::{Summary, summarise};
use ab_sampled::AbCoefficients;
use serde::Serialize;
use sg_adaptive::{ControllerConfig, Gain, GammaSpec, Tau2Rule};
use vehicle_dynamics::params::Matrix6Spec;
use vehicle_dynamics::{Vehicle, VehicleModel};

/// One row of a comparison table.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// What was run.
    pub name: String,
    /// Its summary.
    pub summary: Summary,
}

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
}

fn builtin(name: &str) -> Result<Vehicle, String> {
    let (_, text) = crate::scenario::BUILTIN_VEHICLES
        .iter()
        .find(|(n, _)| *n == name)
        .ok_or_else(|| format!("no builtin vehicle {name}"))?;
    Vehicle::from_ron_str(text, name).map_err(|e| e.to_string())
}

fn row(name: &str, run: &RunResult, band: f64) -> Row {
    Row {
        name: name.to_owned(),
        summary: summarise(run, band),
    }
}

/// Runs every study on `scenario` (its plant and path).
///
/// # Errors
/// A configuration error of a study (not a diverging run: those are recorded).
pub fn run_studies(scenario: &Scenario) -> Result<Studies, String> {
    let band = scenario.spec.residual_band;
    let cfg = &scenario.spec.controller;
    let mass = &scenario.controller_mass;
    let go = |c: &ControllerConfig, m| {
        run_config(scenario, c, m, RunOptions::default()).map_err(|e| e.to_string())
    };

    // Baselines.
    let nominal = builtin("bluerov2_heavy_wu2018")?;
    let mut fixed = cfg.clone();
    fixed.gamma = GammaSpec::off();
    fixed.initial_estimates = Some(
        ideal_estimates(&nominal)
            .iter()
            .map(Matrix6Spec::from_matrix)
            .collect(),
    );
    let mut pid = PidLaw::new(nominal.clone(), cfg.period, 3.0, 1.0);
    let mut small_h = cfg.clone();
    small_h.period = 0.01;
    small_h.gamma = cfg.gamma.scaled((cfg.period / 0.01).powi(2));
    let baselines = vec![
        row(
            "adaptive speed gradient (the paper's controller; knows M only)",
            &go(cfg, mass)?,
            band,
        ),
        row(
            "(a) same structure, fixed nominal parameters (Wu 2018: M and U*)",
            &go(&fixed, nominal.mass_matrix())?,
            band,
        ),
        row(
            "(b) PID + restoring compensation (nominal M, g: Wu 2018; ω = 3 rad/s, ζ = 1)",
            &run_law(scenario, &mut pid, RunOptions::default()),
            band,
        ),
        row(
            "(c) adaptive speed gradient at h = 0.01 s, Γ × (h₀/h)² (continuous-time limit)",
            &go(&small_h, mass)?,
            band,
        ),
    ];

    // Ablation.
    let mut ablation = Vec::new();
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
        ablation.push(row(name, &go(&c, mass)?, band));
    }
    let mut off = cfg.clone();
    off.gamma = GammaSpec::off();
    ablation.push(row("adaptation off (U = 0 held)", &go(&off, mass)?, band));
    let mut unnormalised = cfg.clone();
    unnormalised.normalised = false;
    ablation.push(row(
        "plain gradient law (28), no normalisation",
        &go(&unnormalised, mass)?,
        band,
    ));
    let mut gentle = cfg.clone();
    gentle.step_bound = 0.25;
    ablation.push(row(
        "normalised, κ_max = 0.25 (slower adaptation)",
        &go(&gentle, mass)?,
        band,
    ));

    // Residual vs (h, s).
    let mut grid = Vec::new();
    for order in 1..=4 {
        for h in [0.2, 0.1, 0.05, 0.025] {
            let a1 = AbCoefficients::new(order)
                .map_err(|e| e.to_string())?
                .a(1, h);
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
            let run = go(&c, mass)?;
            grid.push(GridCell {
                h,
                order,
                k_p,
                k_v,
                summary: summarise(&run, band),
            });
        }
    }

    // Measurement noise.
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
        let mut spec = scenario.spec.clone();
        spec.noise = Some(NoiseSpec {
            eta_sigma: [pos, pos, pos, ang, ang, ang],
            nu_sigma: [lin, lin, lin, rate, rate, rate],
            seed: 7,
        });
        let noisy = Scenario::from_spec(spec, "noise study", None).map_err(|e| e.to_string())?;
        let run =
            run_config(&noisy, cfg, mass, RunOptions::default()).map_err(|e| e.to_string())?;
        noise.push(row(name, &run, band));
    }

    // A second vehicle, knowing only its M.
    let mut spec = scenario.spec.clone();
    spec.vehicle = VehicleSource::Builtin("rexrov_berg2012".into());
    spec.controller_mass_from = None;
    let rex = Scenario::from_spec(spec, "RexROV study", None).map_err(|e| e.to_string())?;
    let second_vehicle = vec![row(
        "RexROV (Berg 2012), same path, M only",
        &run_config(&rex, cfg, &rex.controller_mass, RunOptions::default())
            .map_err(|e| e.to_string())?,
        band,
    )];
    // How often each τ₂ branch is taken depends on K_v: a₁K_v = 1 makes (I − a₁K_v)ṽ = 0 and b̄ = 0.
    let mut branches_vs_k_v = Vec::new();
    for k_v in [2.0, 5.0, 7.5, 9.0, 9.9] {
        let mut c = cfg.clone();
        c.k_v = Gain::Scalar(k_v);
        branches_vs_k_v.push(row(&format!("K_v = {k_v}"), &go(&c, mass)?, band));
    }
    let main = go(cfg, mass)?;
    let identifiability = identifiability(&main.records, mass, 2)?;
    Ok(Studies {
        baselines,
        ablation,
        grid,
        noise,
        second_vehicle,
        branches_vs_k_v,
        identifiability,
    })
}
