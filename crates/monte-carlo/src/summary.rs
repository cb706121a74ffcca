//! `summary.json`: quantiles of the figures of merit, read from `runs.csv` in one streaming pass.

use crate::MonteCarloError;
use crate::columns::read_columns;
use crate::envelope::Checkpoint;
use crate::error::{to_json, write_file};
use crate::figures::draw_figures;
use crate::spec::SweepSpec;
use serde::Serialize;
use std::path::Path;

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

/// Writes `summary.json` and the figures of a complete sweep folder.
///
/// # Errors
/// I/O or drawing errors.
pub fn finalize(out: &Path, spec: &SweepSpec) -> Result<SweepSummary, MonteCarloError> {
    let ck = Checkpoint::read(&out.join("checkpoint.json"))?;
    let cols = read_columns(&out.join("runs.csv"), spec.factor_names().len(), ck.rows)?;
    let summary = SweepSummary {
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
    };
    write_file(
        &out.join("summary.json"),
        to_json("the summary", &summary, true)?.as_bytes(),
    )?;
    draw_figures(out, spec, &cols, &ck.envelope)?;
    Ok(summary)
}
