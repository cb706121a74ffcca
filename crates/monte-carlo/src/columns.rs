//! The columns of `runs.csv` that the summary and the figures need, read in one streaming pass.

use crate::MonteCarloError;
use crate::run::RunOutcome;
use std::path::Path;

/// The columns of `runs.csv` that the summary and the figures need, read in one streaming pass:
/// the figures of merit of every run (8 bytes each), the factors of at most `MAX_SCATTER` runs.
#[derive(Debug)]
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
    let at = At {
        outcome: col("outcome")?,
        transient: col("transient")?,
        median: col("residual_median")?,
        max: col("residual_max")?,
        tau: col("peak_tau")?,
    };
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
        c.add(&record, at, n_factors, stride);
        c.runs += 1;
    }
    Ok(c)
}

/// The positions of the columns read, in `runs.csv`'s header.
#[derive(Clone, Copy)]
struct At {
    outcome: usize,
    transient: usize,
    median: usize,
    max: usize,
    tau: usize,
}

impl Columns {
    /// One row of `runs.csv` (the run's factors kept when its index is a multiple of `stride`).
    fn add(&mut self, record: &csv::StringRecord, at: At, n_factors: usize, stride: usize) {
        let num = |k: usize| record.get(k).and_then(|x| x.parse::<f64>().ok());
        let outcome = record.get(at.outcome).unwrap_or("");
        if let Some(slot) = self.outcomes.iter_mut().find(|s| s.0 == outcome) {
            slot.1 += 1;
        }
        let converged = outcome == "converged";
        for (k, all, conv) in [
            (
                at.median,
                &mut self.residual_median,
                &mut self.residual_median_converged,
            ),
            (
                at.max,
                &mut self.residual_max,
                &mut self.residual_max_converged,
            ),
        ] {
            if let Some(x) = num(k) {
                all.push(x);
                if converged {
                    conv.push(x);
                }
            }
        }
        if converged && let Some(x) = num(at.transient) {
            self.transient.push(x);
        }
        if let Some(x) = num(at.tau) {
            self.peak_tau.push(x);
        }
        if self.runs.is_multiple_of(stride)
            && let Some(r) = num(at.median)
        {
            self.scatter.push((
                (0..n_factors)
                    .map(|i| num(2 + i).unwrap_or(f64::NAN))
                    .collect(),
                r,
            ));
        }
    }
}
