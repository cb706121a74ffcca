//! What a sweep tells as it runs: each run started, each chunk written.

use core::ops::ControlFlow;

/// Sees a sweep as it runs: each run as it starts (on its worker thread, in any order) and each
/// chunk of runs once written — for progress bars, logs, or stopping early (the sweep is then
/// resumable from its checkpoint).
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
}

/// Sees nothing: [`sweep`](crate::sweep())'s observer.
#[derive(Clone, Copy, Debug, Default)]
pub struct Unobserved;

impl SweepObserver for Unobserved {}
