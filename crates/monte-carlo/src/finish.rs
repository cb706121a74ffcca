//! The end of a complete sweep: `summary.json`, then the observer's
//! [`finished`](SweepObserver::finished) (the figures).

use crate::MonteCarloError;
use crate::columns::read_columns;
use crate::envelope::Checkpoint;
use crate::error::{to_json, write_file};
use crate::observer::{CompletedSweep, SweepObserver, Unobserved};
use crate::spec::SweepSpec;
use crate::summary::SweepSummary;
use std::path::Path;

/// Writes `summary.json` and the standard figures of a complete sweep folder.
///
/// # Errors
/// I/O or drawing errors.
pub fn finalize(out: &Path, spec: &SweepSpec) -> Result<SweepSummary, MonteCarloError> {
    finalize_observed(out, spec, &mut Unobserved)
}

/// Writes `summary.json` of a complete sweep folder, then hands the sweep to
/// [`SweepObserver::finished`] (which draws the figures unless it is told otherwise).
///
/// # Errors
/// I/O errors, or what the observer returns.
pub fn finalize_observed(
    out: &Path,
    spec: &SweepSpec,
    observer: &mut dyn SweepObserver,
) -> Result<SweepSummary, MonteCarloError> {
    let ck = Checkpoint::read(&out.join("checkpoint.json"))?;
    let cols = read_columns(&out.join("runs.csv"), spec.factor_names().len(), ck.rows)?;
    let summary = SweepSummary::of(&cols);
    write_file(
        &out.join("summary.json"),
        to_json("the summary", &summary, true)?.as_bytes(),
    )?;
    observer.finished(&CompletedSweep {
        out,
        spec,
        summary: &summary,
        columns: &cols,
        envelope: &ck.envelope,
    })?;
    Ok(summary)
}
