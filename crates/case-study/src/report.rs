//! The studies beyond the paper, on the same plant and path, in one report: baselines, ablation,
//! residual against (h, s), measurement noise, a second vehicle.

use crate::baselines::{PidLaw, ideal_estimates};
use crate::plots::{COLORS, Figure, Panel, Series, save};
use crate::scenario::{NoiseSpec, Scenario, VehicleSource};
use crate::simulate::{Outcome, RunOptions, RunResult, run_config, run_law};
use crate::summary::{Summary, summarise};
use ab_sampled::AbCoefficients;
use serde::Serialize;
use sg_adaptive::{ControllerConfig, Gain, GammaSpec, Tau2Rule};
use std::fmt::Write as _;
use std::path::Path;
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

/// How well a trajectory excites the 540 adaptive parameters: the singular values of the stacked
/// regressor Φ (6 rows per sample, one column per entry of U₁ … U₁₅), computed with faer.
#[derive(Clone, Debug, Serialize)]
pub struct Identifiability {
    /// Rows of Φ (6 × samples used).
    pub rows: usize,
    /// Parameters (540).
    pub parameters: usize,
    /// Columns of Φ that are zero along the whole trajectory (never excited).
    pub zero_columns: usize,
    /// Singular values of Φ with unit-norm nonzero columns, largest first.
    pub singular_values: Vec<f64>,
    /// Numerical rank: singular values above 1e-10 of the largest.
    pub rank: usize,
    /// Singular values below 1e-6 of the largest (weakly excited directions).
    pub weak_directions: usize,
}

/// The identifiability study of the run's trajectory (every `stride`-th sample).
///
/// # Errors
/// If the SVD fails.
pub fn identifiability(
    records: &[crate::simulate::Record],
    mass: &vehicle_dynamics::Matrix6,
    stride: usize,
) -> Result<Identifiability, String> {
    use sg_adaptive::regressor::phi_of;
    use vehicle_dynamics::{Eta, Nu};
    let m_inv = mass.try_inverse().ok_or("M is singular")?;
    let samples: Vec<_> = records.iter().step_by(stride.max(1)).collect();
    let rows = 6 * samples.len();
    let n = sg_adaptive::N_ADAPTIVE * 36;
    let mut phi_mat = faer::Mat::<f64>::zeros(rows, n);
    for (s, r) in samples.iter().enumerate() {
        let phi = phi_of(&Eta::from(r.eta), &Nu::from(r.nu));
        for (k, p) in phi.iter().enumerate() {
            for i in 0..6 {
                for j in 0..6 {
                    let col = k * 36 + i * 6 + j;
                    if k < 13 {
                        // ∂Ĝ_i/∂U_k[i][j] = φ_k[j].
                        phi_mat[(6 * s + i, col)] = p[j];
                    } else {
                        // Ĝ = M⁻¹U φ: ∂Ĝ_r/∂U[i][j] = M⁻¹[r][i] φ[j].
                        for rr in 0..6 {
                            phi_mat[(6 * s + rr, col)] += m_inv[(rr, i)] * p[j];
                        }
                    }
                }
            }
        }
    }
    let mut zero_columns = 0;
    let mut kept = Vec::new();
    for c in 0..n {
        let norm = (0..rows)
            .map(|r| phi_mat[(r, c)] * phi_mat[(r, c)])
            .sum::<f64>()
            .sqrt();
        if norm == 0.0 {
            zero_columns += 1;
        } else {
            kept.push((c, norm));
        }
    }
    let scaled =
        faer::Mat::<f64>::from_fn(rows, kept.len(), |r, j| phi_mat[(r, kept[j].0)] / kept[j].1);
    let sv = scaled
        .as_ref()
        .singular_values()
        .map_err(|e| format!("SVD failed: {e:?}"))?;
    let top = sv.first().copied().unwrap_or(0.0);
    Ok(Identifiability {
        rows,
        parameters: n,
        zero_columns,
        rank: sv.iter().filter(|s| **s > 1e-10 * top).count(),
        weak_directions: sv.iter().filter(|s| **s < 1e-6 * top).count(),
        singular_values: sv,
    })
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

fn fmt_opt(x: Option<f64>) -> String {
    x.map_or("—".into(), |v| format!("{v:.1}"))
}

fn share(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.2}")
    } else {
        "—".into()
    }
}

fn outcome(s: &Summary) -> String {
    match &s.outcome {
        Outcome::Completed => "completed".into(),
        Outcome::Diverged { t, cause } => format!("**diverged** at {t:.1} s: {cause}"),
    }
}

fn table(rows: &[Row]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| run | outcome | transient (s) | median ‖η̃‖ | max ‖η̃‖ | median ‖ṽ‖ | peak ‖τ‖ | ∫τᵀτ dt | optimal share (transient / steady) |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let m = &r.summary;
        let (med, max, vmed) = m.steady.map_or(("—".into(), "—".into(), "—".into()), |st| {
            (
                format!("{:.2e}", st.eta_err.median),
                format!("{:.2e}", st.eta_err.max),
                format!("{:.2e}", st.v_err.median),
            )
        });
        let _ = writeln!(
            s,
            "| {} | {} | {} | {med} | {max} | {vmed} | {:.1} | {:.3e} | {} / {} |",
            r.name,
            outcome(m),
            fmt_opt(m.transient),
            m.peak_tau,
            m.control_energy,
            share(m.branches_transient.optimal_fraction),
            share(m.branches_steady.optimal_fraction)
        );
    }
    s
}

/// The report as Markdown.
pub fn markdown(scenario: &Scenario, main: &Summary, st: &Studies) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# {}\n", scenario.spec.name);
    let _ = writeln!(
        s,
        "Plant: {}. Controller: s = {}, h = {} s, knows M only, U = 0 at start. Residual band for the \
         transient: ‖η̃‖ < {:e}. Steady state: from the end of the transient. Figures: see the SVG/PNG \
         files beside this report.\n",
        scenario.vehicle.name(),
        scenario.spec.controller.order,
        scenario.spec.controller.period,
        scenario.spec.residual_band
    );
    let _ = writeln!(s, "## The run\n");
    let _ = writeln!(
        s,
        "{}",
        table(&[Row {
            name: "paper case study".into(),
            summary: main.clone()
        }])
    );
    if let Some(stdy) = &main.steady {
        let _ = writeln!(
            s,
            "First below 1e-2 / 1e-3 / 1e-4 at {} / {} / {} s. Steady median ‖η̃‖ while moving {}, while holding {}. \
             Branch switches per second: transient {:.2}, steady {:.2}.\n",
            fmt_opt(main.first_below[0]),
            fmt_opt(main.first_below[1]),
            fmt_opt(main.first_below[2]),
            stdy.eta_err_moving
                .map_or("—".into(), |x| format!("{:.2e}", x.median)),
            stdy.eta_err_holding
                .map_or("—".into(), |x| format!("{:.2e}", x.median)),
            main.branches_transient.switches_per_second,
            main.branches_steady.switches_per_second
        );
    }
    let _ = writeln!(s, "## Baselines\n\n{}", table(&st.baselines));
    let _ = writeln!(s, "## Ablation\n\n{}", table(&st.ablation));
    let _ = writeln!(s, "## Residual against (h, s)\n");
    let _ = writeln!(
        s,
        "ZOH-consistent model; the scenario's K_p and K_v, each clipped to at most 1/a₁ to stay well inside (38)–(39); Γ scaled by (h₀/h)² (h₀ = the scenario's h) so that one update moves the prediction by the same fraction per period. Median steady ‖η̃‖ (— : the run diverged or never settled):\n"
    );
    let _ = writeln!(
        s,
        "| s \\ h | 0.2 | 0.1 | 0.05 | 0.025 |\n|---|---|---|---|---|"
    );
    for order in 1..=4 {
        let cells: Vec<String> = st
            .grid
            .iter()
            .filter(|c| c.order == order)
            .map(|c| match (&c.summary.outcome, c.summary.steady) {
                (Outcome::Completed, Some(x)) if c.summary.transient.is_some() => {
                    format!("{:.2e}", x.eta_err.median)
                }
                (Outcome::Diverged { t, .. }, _) => format!("diverged at {t:.1} s"),
                _ => "never settled".into(),
            })
            .collect();
        let _ = writeln!(s, "| {order} | {} |", cells.join(" | "));
    }
    let _ = writeln!(s, "\n## Measurement noise\n\n{}", table(&st.noise));
    let _ = writeln!(s, "## A second vehicle\n\n{}", table(&st.second_vehicle));
    let id = &st.identifiability;
    let top = id.singular_values.first().copied().unwrap_or(0.0);
    let smallest = id
        .singular_values
        .iter()
        .rev()
        .find(|x| **x > 1e-10 * top)
        .copied()
        .unwrap_or(0.0);
    let _ = writeln!(s, "## Identifiability of the 540 adaptive parameters\n");
    let _ = writeln!(
        s,
        "The stacked regressor Φ of the run ({} rows: 6 per sample, every 2nd sample; {} columns: the entries of U₁ … U₁₅), \
         singular values by faer after scaling each nonzero column to unit norm: {} columns are never excited (zero along the whole path), \
         the numerical rank of the other {} is {}, σ_max/σ_min over the rank is {:.1e}, and {} directions have σ < 1e-6 σ_max. \
         Part of the null space is structural — the Coriolis regressors νₖν make U_k's column j and U_j's column k act on the same product νₖν_j, \
         which alone accounts for 6 × 15 = 90 directions — so no trajectory determines all of U: the adaptation fits the one-step prediction, \
         and U need not converge to U*.\n",
        id.rows,
        id.parameters,
        id.zero_columns,
        id.parameters - id.zero_columns,
        id.rank,
        top / smallest.max(1e-300),
        id.weak_directions
    );
    let _ = writeln!(s, "## Optimal and suboptimal τ₂ against K_v\n");
    let _ = writeln!(
        s,
        "The paper's adaptation phase is taken as the first 10 s, the stationary phase as the rest.\n"
    );
    let _ = writeln!(
        s,
        "| K_v | optimal share, first 10 s | optimal share, after 10 s | switches/s, first 10 s | switches/s, after 10 s | median ‖η̃‖ |\n|---|---|---|---|---|---|"
    );
    for r in &st.branches_vs_k_v {
        let m = &r.summary;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.2} | {:.2} | {} |",
            r.name,
            share(m.branches_first_10s.optimal_fraction),
            share(m.branches_after_10s.optimal_fraction),
            m.branches_first_10s.switches_per_second,
            m.branches_after_10s.switches_per_second,
            m.steady
                .map_or("—".into(), |x| format!("{:.2e}", x.eta_err.median))
        );
    }
    s
}

/// Writes the grid figure (median residual against h for each s).
///
/// # Errors
/// A drawing or I/O error.
pub fn grid_figure(dir: &Path, st: &Studies) -> Result<(), String> {
    let series = (1..=4)
        .map(|order| Series {
            name: format!("s = {order}"),
            points: st
                .grid
                .iter()
                .filter(|c| {
                    c.order == order
                        && matches!(c.summary.outcome, Outcome::Completed)
                        && c.summary.transient.is_some()
                })
                .filter_map(|c| c.summary.steady.map(|x| (c.h.log10(), x.eta_err.median)))
                .collect(),
            color: COLORS[order - 1],
            markers: false,
        })
        .collect();
    save(
        dir,
        "residual_vs_h",
        &Figure {
            title: "Steady-state residual against the sampling period".into(),
            grid: (1, 1),
            panels: vec![Panel {
                title: "median ‖η̃‖ after the transient".into(),
                x_label: "log₁₀ h (s)".into(),
                y_label: "median ‖η̃‖".into(),
                series,
                log_y: true,
                equal_axes: false,
            }],
            size: (900, 600),
        },
    )
}
