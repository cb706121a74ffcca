//! `summary.json`: quantiles of the figures of merit, read from `runs.csv` in one streaming pass.

use crate::columns::Columns;
use serde::Serialize;

pub use closed_loop::ensemble::Quantiles;
use closed_loop::ensemble::quantiles;

/// `summary.json` of a sweep.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepSummary {
    /// Runs.
    pub runs: usize,
    /// Converged runs / runs.
    pub success_rate: f64,
    /// Runs per outcome.
    pub outcomes: Vec<(String, usize)>,
    /// Transient length (s), converged runs.
    pub transient: Option<Quantiles>,
    /// Steady median ‖η̃‖ of the **converged** runs.
    pub residual_median: Option<Quantiles>,
    /// Steady max ‖η̃‖ of the converged runs.
    pub residual_max: Option<Quantiles>,
    /// Steady median ‖η̃‖ of **every** run that has a steady window, whatever its outcome
    /// (a diverged or saturated run's window ends where it stopped or saturated).
    pub residual_median_all_runs: Option<Quantiles>,
    /// Steady max ‖η̃‖ of every run that has a steady window.
    pub residual_max_all_runs: Option<Quantiles>,
    /// Peak ‖τ‖, every run that ran.
    pub peak_tau: Option<Quantiles>,
}

impl SweepSummary {
    /// The summary of the columns read from `runs.csv`.
    pub(crate) fn of(cols: &Columns) -> Self {
        Self {
            runs: cols.runs,
            success_rate: if cols.runs > 0 {
                cols.outcomes[0].1 as f64 / cols.runs as f64
            } else {
                f64::NAN
            },
            outcomes: cols.outcomes.clone(),
            transient: quantiles(cols.transient.clone()),
            residual_median: quantiles(cols.residual_median_converged.clone()),
            residual_max: quantiles(cols.residual_max_converged.clone()),
            residual_median_all_runs: quantiles(cols.residual_median.clone()),
            residual_max_all_runs: quantiles(cols.residual_max.clone()),
            peak_tau: quantiles(cols.peak_tau.clone()),
        }
    }
}
