//! The one tuning procedure every controller goes through ([`PROCEDURE`]).

use super::{
    BenchmarkSpec, ControllerKind, FIELD_TUNING_DELAY, Gains, Objective, TunedLaw, TuningCost,
    build_law, metrics, trajectory_scenario,
};
use crate::Error;
use closed_loop::baselines::nominal_model;
use closed_loop::scenario::{Scenario, TimingSpec};
use closed_loop::{RunOptions, run_law};
use rayon::prelude::*;
use std::path::Path;
use vehicle_dynamics::VehicleModel;
use vehicle_dynamics::thrusters::ThrusterLayout;

/// The written procedure (copied into the gains file and the report).
pub const PROCEDURE: &str = "Each controller has one knob, a bandwidth ω (rad/s), and a fixed rule that gives all its gains from ω (SG: K_p = K_v = ω, the paper's Γ; cascade PID: position P = ω, velocity P = 4ω, velocity I = 2ω², integrator limits 40 N / 5 N m; PID + restoring and computed torque: K_p = ω², K_d = 2ω, K_i = 0.3ω³; adaptive SMC: λ = ω, K = 2ω, γ = 5, k̂ ≤ 1, boundary layer φ = k̂_max/K; the SG + σ-mod variant adds σ = 0.01 /s to the paper's law; the SG field preset is `ControllerConfig::robust` with K_p = K_v = ω). Every controller is given the nominal model (never the plant). For each ω of the grid, the controller flies the training path (not a benchmark trajectory) with the benchmark's thrusters and sensors behind its estimator; the cost is RMS position error (m) + RMS attitude error (rad) after the warm-up, infinite if the run diverges; the ω of least cost is kept (the smaller ω on a tie; the smallest ω of the grid when every ω diverged). The field objective flies the training path three times — as above, with a 0.05 s input delay added, and ideal (exact actuation and sensors, no delay: the true delay is not known exactly, and one shorter than a delay-aware law declares must not break it) — and keeps the worst of the three costs.";

/// Runs the procedure and returns the gains file's content.
///
/// # Errors
/// An invalid spec, training path, or thread pool.
pub fn tune(
    spec: &BenchmarkSpec,
    base: Option<&Path>,
    threads: usize,
    objective: Objective,
) -> Result<Gains, Error> {
    spec.validate()?;
    let loops = tuning_loops(spec, base, objective)?;
    let nominal = nominal_model(loops[0].vehicle())?;
    let layout = loops[0]
        .actuation()
        .as_ref()
        .map(|a| a.layout.clone())
        .ok_or(Error::NoThrusters)?;
    let jobs: Vec<(ControllerKind, f64)> = spec
        .controllers
        .iter()
        .flat_map(|k| spec.bandwidths.iter().map(move |w| (*k, *w)))
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let costs: Vec<TuningCost> = pool.install(|| {
        jobs.par_iter()
            .map(|&(controller, bandwidth)| TuningCost {
                controller,
                bandwidth,
                cost: worst_cost(
                    spec,
                    &loops,
                    &nominal.vehicle,
                    &layout,
                    controller,
                    bandwidth,
                ),
            })
            .collect()
    });
    Ok(Gains {
        procedure: PROCEDURE.to_owned(),
        objective,
        laws: best_laws(spec, &costs)?,
        costs,
        origin: String::new(),
    })
}

/// The loops each ω flies (its cost is the worst of them): the training path with the
/// benchmark's thrusters and sensors; for the field objective also with the tuning delay, and
/// ideal.
fn tuning_loops(
    spec: &BenchmarkSpec,
    base: Option<&Path>,
    objective: Objective,
) -> Result<Vec<Scenario>, Error> {
    let training = trajectory_scenario(spec, &spec.training, true, true, base)?;
    let mut loops = vec![training.clone()];
    if objective == Objective::Field {
        let delayed = training.with_spec(|s| s.timing = TimingSpec::delay(FIELD_TUNING_DELAY))?;
        loops.push(delayed);
        // Exact actuation and sensors, no delay: a delay-aware law declares a delay, and a true
        // one shorter than declared must not break it.
        loops.push(trajectory_scenario(
            spec,
            &spec.training,
            false,
            false,
            base,
        )?);
    }
    Ok(loops)
}

/// The worst cost over `loops` of `kind` at bandwidth `w` (None: diverged, or refused, or
/// panicked, on any of them).
fn worst_cost(
    spec: &BenchmarkSpec,
    loops: &[Scenario],
    nominal: &vehicle_dynamics::Vehicle,
    layout: &ThrusterLayout,
    kind: ControllerKind,
    w: f64,
) -> Option<f64> {
    let gains = kind.gains_for_bandwidth(w);
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut worst: Option<f64> = None;
        for scenario in loops {
            let mut law = build_law(
                kind,
                &gains,
                nominal,
                nominal.mass_matrix(),
                &spec.sg,
                spec.sg.period,
            )
            .ok()?;
            let run = run_law(
                scenario,
                law.as_mut(),
                RunOptions {
                    lean: true,
                    ..RunOptions::default()
                },
            )
            .ok()?;
            let c = metrics(&run, spec.warmup, layout).cost();
            if !c.is_finite() {
                return None;
            }
            worst = Some(worst.map_or(c, |w| w.max(c)));
        }
        worst
    }))
    .ok()
    .flatten()
}

/// Each controller's ω of least cost (the smaller ω on a tie). A controller that flies the
/// training path at no ω of the grid keeps the smallest ω (its costs, all None, are in the file;
/// the table then shows where it stops).
fn best_laws(spec: &BenchmarkSpec, costs: &[TuningCost]) -> Result<Vec<TunedLaw>, Error> {
    let mut laws = Vec::new();
    for kind in &spec.controllers {
        let best = costs
            .iter()
            .filter(|c| c.controller == *kind)
            .filter_map(|c| c.cost.map(|x| (c.bandwidth, x)))
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.total_cmp(&b.0)))
            .or_else(|| {
                spec.bandwidths
                    .iter()
                    .copied()
                    .min_by(f64::total_cmp)
                    .map(|w| (w, f64::INFINITY))
            })
            .ok_or_else(|| spec.field_error("bandwidths", "is empty".into()))?;
        laws.push(TunedLaw {
            controller: *kind,
            bandwidth: best.0,
            gains: kind.gains_for_bandwidth(best.0),
        });
    }
    Ok(laws)
}
