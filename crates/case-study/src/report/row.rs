//! One row of a comparison table: what was run, and its summary.

use closed_loop::{RunResult, Summary, summarise};
use serde::Serialize;

/// One row of a comparison table.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// What was run.
    pub name: String,
    /// Its summary.
    pub summary: Summary,
}

/// The row of `run` named `name`, its summary over the residual band `band`.
pub(crate) fn row(name: &str, run: &RunResult, band: f64) -> Row {
    Row {
        name: name.to_owned(),
        summary: summarise(run, band),
    }
}
