//! `summary.json`: quantiles of the figures of merit, read from `runs.csv` in one streaming pass.

use super::MonteCarloError;
use super::error::{to_json, write_file};
use super::figures::draw_figures;
use super::run::RunOutcome;
use super::spec::SweepSpec;
use super::sweep::Checkpoint;
use serde::Serialize;
use std::path::Path;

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

fn quantiles(mut v: Vec<f64>) -> Option<Quantiles> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((p * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
    Some(Quantiles {
        n: v.len(),
        p5: q(0.05),
        p50: q(0.5),
        p95: q(0.95),
        max: v[v.len() - 1],
    })
}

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

/// The columns of `runs.csv` that the summary and the figures need, read in one streaming pass:
/// the figures of merit of every run (8 bytes each), the factors of at most `MAX_SCATTER` runs.
pub(crate) struct Columns {
    pub(crate) outcomes: Vec<(String, usize)>,
    pub(crate) runs: usize,
    pub(crate) transient: Vec<f64>,
    /// Every run with a steady window (the figures show them all).
    pub(crate) residual_median: Vec<f64>,
    pub(crate) residual_max: Vec<f64>,
    /// The converged runs only.
    pub(crate) residual_median_converged: Vec<f64>,
    pub(crate) residual_max_converged: Vec<f64>,
    pub(crate) peak_tau: Vec<f64>,
    /// (factors, residual_median) of every `stride`-th run.
    pub(crate) scatter: Vec<(Vec<f64>, f64)>,
}

pub(crate) const MAX_SCATTER: usize = 4000;

fn read_columns(
    path: &Path,
    n_factors: usize,
    expected_rows: usize,
) -> Result<Columns, MonteCarloError> {
    let malformed = |message: String| MonteCarloError::Malformed {
        path: path.to_owned(),
        message,
    };
    let f = std::fs::File::open(path).map_err(MonteCarloError::io(path))?;
    let mut reader = csv::ReaderBuilder::new().has_headers(true).from_reader(f);
    let names: Vec<String> = reader
        .headers()
        .map_err(|e| malformed(format!("unreadable header: {e}")))?
        .iter()
        .map(str::to_owned)
        .collect();
    let col = |n: &str| {
        names
            .iter()
            .position(|h| h == n)
            .ok_or_else(|| malformed(format!("no column `{n}` in the header")))
    };
    let (c_out, c_tr, c_med, c_max, c_tau) = (
        col("outcome")?,
        col("transient")?,
        col("residual_median")?,
        col("residual_max")?,
        col("peak_tau")?,
    );
    let stride = expected_rows.div_ceil(MAX_SCATTER).max(1);
    let mut c = Columns {
        outcomes: RunOutcome::NAMES
            .iter()
            .map(|s| ((*s).to_owned(), 0))
            .collect(),
        runs: 0,
        transient: Vec::new(),
        residual_median: Vec::new(),
        residual_max: Vec::new(),
        residual_median_converged: Vec::new(),
        residual_max_converged: Vec::new(),
        peak_tau: Vec::new(),
        scatter: Vec::new(),
    };
    for record in reader.records() {
        let record = record.map_err(|e| malformed(format!("row {}: {e}", c.runs + 1)))?;
        let num = |k: usize| record.get(k).and_then(|x| x.parse::<f64>().ok());
        let outcome = record.get(c_out).unwrap_or("");
        if let Some(slot) = c.outcomes.iter_mut().find(|s| s.0 == outcome) {
            slot.1 += 1;
        }
        let converged = outcome == "converged";
        for (k, all, conv) in [
            (
                c_med,
                &mut c.residual_median,
                &mut c.residual_median_converged,
            ),
            (c_max, &mut c.residual_max, &mut c.residual_max_converged),
        ] {
            if let Some(x) = num(k) {
                all.push(x);
                if converged {
                    conv.push(x);
                }
            }
        }
        if converged && let Some(x) = num(c_tr) {
            c.transient.push(x);
        }
        if let Some(x) = num(c_tau) {
            c.peak_tau.push(x);
        }
        if c.runs.is_multiple_of(stride)
            && let Some(r) = num(c_med)
        {
            c.scatter.push((
                (0..n_factors)
                    .map(|i| num(2 + i).unwrap_or(f64::NAN))
                    .collect(),
                r,
            ));
        }
        c.runs += 1;
    }
    Ok(c)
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
