//! What a sweep tells as it runs: each run started, each chunk written, the complete sweep — whose
//! figures an observer draws ([`SweepObserver::finished`]).

use crate::MonteCarloError;
use crate::columns::Columns;
use crate::envelope::Envelope;
use crate::spec::SweepSpec;
use crate::summary::SweepSummary;
use core::ops::ControlFlow;
use std::path::Path;

/// Sees a sweep as it runs: each run as it starts (on its worker thread, in any order), each
/// chunk of runs once written — for progress bars, logs, or stopping early (the sweep is then
/// resumable from its checkpoint) — and the complete, summarised sweep, for its figures.
pub trait SweepObserver: Sync {
    /// Run `index` is about to start (called on the worker thread; a panic here is contained
    /// and recorded as that run's failure, as a panic inside the run would be).
    fn run_started(&self, index: u64) {
        let _ = index;
    }
    /// A chunk is written: `done` of this shard's `total` runs are complete (resumed ones
    /// included). [`ControlFlow::Break`] stops the sweep here, resumable.
    fn chunk_done(&mut self, done: usize, total: usize) -> ControlFlow<()> {
        let _ = (done, total);
        ControlFlow::Continue(())
    }
    /// The sweep is complete (its only shard, or a merge) and `summary.json` is written. The
    /// default draws the standard figures ([`CompletedSweep::draw_figures`]); override it to draw
    /// others, or none.
    ///
    /// # Errors
    /// What the drawing returns (the sweep's outputs so far stay complete and valid).
    fn finished(&mut self, sweep: &CompletedSweep<'_>) -> Result<(), MonteCarloError> {
        sweep.draw_figures()
    }
}

/// Sees nothing; the complete sweep gets the standard figures: [`sweep`](crate::sweep())'s and
/// [`merge`](crate::merge())'s observer.
#[derive(Clone, Copy, Debug, Default)]
pub struct Unobserved;

impl SweepObserver for Unobserved {}

/// A complete sweep, as [`SweepObserver::finished`] sees it: its folder, spec, summary, the
/// columns of `runs.csv` it was summarised from and the ‖η̃‖(t) envelope.
#[derive(Clone, Copy, Debug)]
pub struct CompletedSweep<'a> {
    pub(crate) out: &'a Path,
    pub(crate) spec: &'a SweepSpec,
    pub(crate) summary: &'a SweepSummary,
    pub(crate) columns: &'a Columns,
    pub(crate) envelope: &'a Envelope,
}

impl CompletedSweep<'_> {
    /// The output folder (`runs.csv`, `summary.json`, … are in it).
    #[must_use]
    pub fn out(&self) -> &Path {
        self.out
    }
    /// The sweep's spec.
    #[must_use]
    pub fn spec(&self) -> &SweepSpec {
        self.spec
    }
    /// What `summary.json` holds.
    #[must_use]
    pub fn summary(&self) -> &SweepSummary {
        self.summary
    }
    /// The per-sample ‖η̃‖(t) envelope over every run.
    #[must_use]
    pub fn envelope(&self) -> &Envelope {
        self.envelope
    }
    /// The steady-state median ‖η̃‖ of every run that has a steady window, in run order.
    #[must_use]
    pub fn residual_medians(&self) -> &[f64] {
        &self.columns.residual_median
    }
    /// Draws the standard figures into the folder: `residuals.{svg,png}` (histogram, residual
    /// against each factor) and `envelope.{svg,png}` (p5, median, p95 of ‖η̃‖(t)).
    ///
    /// # Errors
    /// [`MonteCarloError::Figure`] when a figure cannot be drawn or written.
    pub fn draw_figures(&self) -> Result<(), MonteCarloError> {
        crate::figures::draw_figures(self.out, self.spec, self.columns, self.envelope)
    }
}
