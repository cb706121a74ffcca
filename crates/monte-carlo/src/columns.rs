//! The columns of `runs.csv` that the summary and the figures need, read in one streaming pass.

use crate::MonteCarloError;
use crate::run::RunOutcome;
use std::path::Path;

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

pub(crate) fn read_columns(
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
