//! Ensembles of runs (Monte Carlo, in memory) over anything you can fly: a closure builds and flies run `i` (a vehicle model of your
//! own, your own law, your own uncertainty) from its own random generator, and the sweep runs
//! them in parallel, contains their failures and panics, and summarises them — in memory, no
//! files (the `monte-carlo` crate's sweeps of scenario files, sharded and resumable, classify
//! and summarise their runs with the same [`RunOutcome`] and [`Quantiles`]). Reproducible as the file sweeps are: run `i` draws from a ChaCha8 generator seeded with
//! the master seed and set to stream `i`, and the results are collected in index order, so they
//! are bit-identical for any thread count.
//!
//! ```
//! use closed_loop::{LoopSettings, PathSpec, Reference, Segment, SgLaw, fly};
//! use closed_loop::ensemble::{ModelSweep, sweep_model};
//! use rand::RngExt;
//! use sg_adaptive::{Controller, ControllerConfig};
//! use vehicle_dynamics::Vector6;
//! use vehicle_dynamics::VehicleModel;
//! use vehicle_dynamics::presets::Preset;
//!
//! let vehicle = Preset::BlueRov2HeavyVonBenzon2022.vehicle();
//! let path = Reference::new(&PathSpec {
//!     start: [0.0; 6],
//!     segments: vec![Segment::Hold { duration: 8.0 }],
//! })
//! .expect("a valid path");
//! let sweep = ModelSweep { runs: 4, seed: 7, threads: 2, residual_band: 0.05 };
//! let result = sweep_model(&sweep, |_, rng| -> Result<_, Box<dyn std::error::Error>> {
//!     // Each run starts up to 0.3 m off in x and y.
//!     let offset = Vector6::new(rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3), 0.0, 0.0, 0.0, 0.0);
//!     let controller = Controller::new(&ControllerConfig::robust(), vehicle.mass_matrix())?;
//!     let settings = LoopSettings::new().with_initial(offset, Vector6::zeros());
//!     Ok(fly(&vehicle, &mut SgLaw::new(controller), &path, settings)?)
//! })?;
//! assert_eq!(result.runs.len(), 4);
//! # Ok::<(), closed_loop::ensemble::EnsembleError>(())
//! ```

use crate::records::{RunResult, Stop};
use crate::summary::{Summary, summarise};
use rand::SeedableRng;
use rand::rngs::ChaCha8Rng;
use serde::Serialize;

/// The most worker threads a sweep starts.
pub const MAX_THREADS: usize = 1024;

/// Why a sweep could not start.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EnsembleError {
    /// A setting out of range: which, and the value.
    #[error("{field}: {problem}")]
    Invalid {
        /// The setting.
        field: &'static str,
        /// What is wrong, with the value.
        problem: String,
    },
    /// The worker pool could not start.
    #[error("thread pool: {0}")]
    Pool(String),
}

/// How one run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum RunOutcome {
    /// Completed, and ‖η̃‖ settled into the scenario's residual band.
    Converged,
    /// Completed without settling into the band.
    NotSettled {
        /// Why: never entered, or outside at the end (with the values).
        cause: String,
    },
    /// Completed with the actuator limits active.
    Saturated {
        /// The first saturated sample (s).
        first: f64,
        /// Periods with a limit active.
        periods: usize,
        /// Periods in the run.
        of: usize,
    },
    /// Stopped by the divergence detection or a failure of the plant or the controller.
    Diverged {
        /// When (s).
        t: f64,
        /// Why.
        cause: String,
    },
    /// An observer ended the run at `t` (not a failure of the loop).
    Interrupted {
        /// When (s).
        t: f64,
    },
    /// Could not run (at t = 0: the perturbed vehicle is not physical, the loop could not be
    /// built), or a part failed at `t`: the law refused a step, the estimator a reading, or the
    /// law, plant or allocator panicked (caught by the loop at that period).
    Failed {
        /// When (s).
        t: f64,
        /// Why.
        cause: String,
    },
}

impl RunOutcome {
    /// How a run ended, classified as a sweep counts it: diverged, saturated (completed with an
    /// actuator limit active), converged (entered the residual band) or not settled.
    pub fn of(run: &RunResult, summary: &Summary) -> Self {
        match &run.outcome {
            Stop::Failed { t, cause } if cause.is_divergence() => Self::Diverged {
                t: *t,
                cause: cause.to_string(),
            },
            Stop::Failed { t, cause } => Self::Failed {
                t: *t,
                cause: cause.to_string(),
            },
            Stop::Interrupted { t } => Self::Interrupted { t: *t },
            Stop::Completed => {
                if let Some(first) = run.records.iter().find(|r| r.saturated) {
                    Self::Saturated {
                        first: first.t,
                        periods: run.records.iter().filter(|r| r.saturated).count(),
                        of: run.records.len(),
                    }
                } else if summary.transient.is_some() {
                    Self::Converged
                } else {
                    Self::NotSettled {
                        cause: summary
                            .settling
                            .cause(summary.residual_band)
                            .unwrap_or_default(),
                    }
                }
            }
        }
    }

    /// The names written in the `outcome` column of `runs.csv`, in this order.
    pub const NAMES: [&'static str; 6] = [
        "converged",
        "not_settled",
        "saturated",
        "diverged",
        "interrupted",
        "failed",
    ];

    /// The name in `runs.csv`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Converged => "converged",
            Self::NotSettled { .. } => "not_settled",
            Self::Saturated { .. } => "saturated",
            Self::Diverged { .. } => "diverged",
            Self::Interrupted { .. } => "interrupted",
            Self::Failed { .. } => "failed",
        }
    }

    /// The `time` column: when a diverged or failed run stopped, or the first saturated sample.
    pub fn time(&self) -> Option<f64> {
        match self {
            Self::Saturated { first, .. } => Some(*first),
            Self::Diverged { t, .. } | Self::Failed { t, .. } | Self::Interrupted { t } => Some(*t),
            Self::Converged | Self::NotSettled { .. } => None,
        }
    }

    /// The `cause` column.
    pub fn cause(&self) -> String {
        match self {
            Self::Converged => String::new(),
            Self::NotSettled { cause } => cause.clone(),
            Self::Saturated { periods, of, .. } => {
                format!("actuator limits active in {periods} of {of} periods")
            }
            Self::Diverged { cause, .. } | Self::Failed { cause, .. } => cause.clone(),
            Self::Interrupted { .. } => "ended by an observer".to_owned(),
        }
    }
}

/// The cause recorded for a run that panicked: `panic: ` and its message.
pub fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    format!("panic: {}", crate::simulation::panic_text(panic))
}

/// p5, p50, p95 and max of a figure over the runs that have it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Quantiles {
    /// Runs with a value.
    pub n: usize,
    /// 5th percentile.
    pub p5: f64,
    /// Median.
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Maximum.
    pub max: f64,
}

/// The p-quantile of `v` by nearest rank, the value at rank round(p (n − 1)) of the sorted
/// values (`None` for no values; p clamped to [0, 1]): the one quantile rule of the toolkit's
/// tables.
pub fn quantile(mut v: Vec<f64>, p: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(nearest_rank(&v, p))
}

/// [`quantile`] of values already sorted (non-empty).
fn nearest_rank(sorted: &[f64], p: f64) -> f64 {
    let last = sorted.len() - 1;
    sorted[((p.clamp(0.0, 1.0) * last as f64).round() as usize).min(last)]
}

/// The p5, p50, p95 and max of `v` (nearest rank, [`quantile`]; `None` for no values).
pub fn quantiles(mut v: Vec<f64>) -> Option<Quantiles> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let q = |p: f64| nearest_rank(&v, p);
    Some(Quantiles {
        n: v.len(),
        p5: q(0.05),
        p50: q(0.5),
        p95: q(0.95),
        max: v[v.len() - 1],
    })
}

/// How a model sweep runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelSweep {
    /// Runs (≥ 1).
    pub runs: usize,
    /// The master seed.
    pub seed: u64,
    /// Worker threads (0: rayon's default; at most 1024).
    pub threads: usize,
    /// The residual band of ‖η̃‖ whose entry ends a run's transient.
    pub residual_band: f64,
}

/// One run of a model sweep.
#[derive(Clone, Debug)]
pub struct ModelRun {
    /// Its index (its generator's stream).
    pub index: u64,
    /// How it ended, classified as the file sweeps classify it.
    pub outcome: RunOutcome,
    /// Its figures of merit (`None` when it could not run: the closure failed or panicked).
    pub summary: Option<Summary>,
}

/// What [`sweep_model`] found.
#[derive(Clone, Debug)]
pub struct ModelSweepResult {
    /// Every run, in index order.
    pub runs: Vec<ModelRun>,
    /// The share of runs that converged.
    pub success_rate: f64,
    /// Quantiles of the transient (s) over the runs that converged.
    pub transient: Option<Quantiles>,
    /// Quantiles of the steady median ‖η̃‖ over the runs that converged.
    pub residual_median: Option<Quantiles>,
}

/// Flies `run(i, rng)` for every i in 0..runs, in parallel, and summarises. A run whose closure
/// fails or panics is recorded as failed; the sweep goes on.
///
/// # Errors
/// No runs, a residual band that is not > 0, too many threads, or a pool that cannot start.
pub fn sweep_model<F, E>(spec: &ModelSweep, run: F) -> Result<ModelSweepResult, EnsembleError>
where
    F: Fn(u64, &mut ChaCha8Rng) -> Result<RunResult, E> + Sync,
    E: core::fmt::Display,
{
    let invalid = |field, problem| Err(EnsembleError::Invalid { field, problem });
    if spec.runs == 0 {
        return invalid("runs", "must be ≥ 1, got 0".into());
    }
    if !(spec.residual_band.is_finite() && spec.residual_band > 0.0) {
        return invalid(
            "residual_band",
            format!("must be finite and > 0, got {}", spec.residual_band),
        );
    }
    if spec.threads > MAX_THREADS {
        return invalid(
            "threads",
            format!("{} is more than {MAX_THREADS}", spec.threads),
        );
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(spec.threads)
        .build()
        .map_err(|e| EnsembleError::Pool(e.to_string()))?;
    let one = |index: u64| -> ModelRun {
        let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
        rng.set_stream(index);
        let flown = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run(index, &mut rng)));
        let failed = |t: f64, cause: String| ModelRun {
            index,
            outcome: RunOutcome::Failed { t, cause },
            summary: None,
        };
        match flown {
            // A panic outside the loop (the loop catches its own): before the first period.
            Err(panic) => failed(0.0, panic_message(&*panic)),
            Ok(Err(e)) => failed(0.0, e.to_string()),
            Ok(Ok(result)) => {
                let summary = summarise(&result, spec.residual_band);
                ModelRun {
                    index,
                    outcome: RunOutcome::of(&result, &summary),
                    summary: Some(summary),
                }
            }
        }
    };
    let runs: Vec<ModelRun> = pool.install(|| {
        use rayon::prelude::*;
        (0..spec.runs as u64).into_par_iter().map(one).collect()
    });
    let converged: Vec<&Summary> = runs
        .iter()
        .filter(|r| r.outcome == RunOutcome::Converged)
        .filter_map(|r| r.summary.as_ref())
        .collect();
    Ok(ModelSweepResult {
        success_rate: converged.len() as f64 / runs.len() as f64,
        transient: quantiles(converged.iter().filter_map(|s| s.transient).collect()),
        residual_median: quantiles(
            converged
                .iter()
                .filter_map(|s| s.steady.map(|st| st.eta_err.median))
                .collect(),
        ),
        runs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Nearest rank on 1, 2, …, 101 (sorted or not): the p-quantile is 1 + 100 p exactly;
    /// the quantiles agree with the single quantile; no values, no quantile.
    #[test]
    fn the_nearest_rank_quantile_of_a_known_sample() {
        let v: Vec<f64> = (0..=100).rev().map(|k| f64::from(k) + 1.0).collect();
        for (p, want) in [
            (0.0, 1.0),
            (0.05, 6.0),
            (0.5, 51.0),
            (0.95, 96.0),
            (1.0, 101.0),
        ] {
            assert_eq!(quantile(v.clone(), p), Some(want), "p = {p}");
        }
        let q = quantiles(v.clone()).expect("values");
        assert_eq!(
            (q.n, q.p5, q.p50, q.p95, q.max),
            (101, 6.0, 51.0, 96.0, 101.0)
        );
        assert_eq!(quantile(vec![3.0, 1.0, 2.0], 0.5), Some(2.0));
        assert_eq!(quantile(Vec::new(), 0.5), None);
        assert!(quantiles(Vec::new()).is_none());
        // Out-of-range p is clamped, not an index out of bounds.
        assert_eq!(quantile(v, 1.5), Some(101.0));
    }
}
