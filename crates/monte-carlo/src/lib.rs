//! # monte-carlo
//!
//! Monte Carlo parameter-uncertainty sweeps: reproducible, parallel, sharded, resumable.
//!
//! * **Reproducible.** Run `i` draws its factors from a ChaCha8 generator seeded with the master
//!   seed and set to stream `i`: its result depends on (seed, i) alone. Results are collected in
//!   run order and aggregated with integer histograms and sorted quantiles — no floating-point
//!   reduction whose order depends on the thread count — so the outputs are bit-identical for any
//!   number of threads, shards or interruptions.
//! * **Streaming.** Runs are processed in chunks; each chunk's rows are appended to `runs.csv`
//!   and the ‖η̃‖(t) envelope is a per-sample log-histogram of fixed size, so memory does not grow
//!   with N (the final quantiles read one column of `runs.csv`: 8 bytes per run).
//! * **Sharded and resumable.** `--shard K/N` runs the indices ≡ K (mod N); `merge` adds shard
//!   outputs into the result of the unsharded sweep. After each chunk a checkpoint is written
//!   atomically; a killed sweep restarted with the same arguments continues from it.
//! * **Robust.** A diverging run is recorded with its time and cause; a panic inside a run is
//!   caught and recorded as a failure of that run. The sweep goes on.
//!
//! # Layout
//! [`spec`] (what is uncertain and how), [`run`] (one run and its row), [`sweep`](mod@sweep) (chunks,
//! manifest, checkpoints, resumption), [`merge`](mod@merge) (shards), [`summary`] (quantiles), [`observer`] (progress, early stop,
//! the figures of a complete sweep), [`finish`] (summary, then the observer), [`figures`],
//! [`envelope`]; every fallible operation returns a [`MonteCarloError`], and every run ends with
//! a typed [`RunOutcome`].

mod columns;
pub mod envelope;
pub mod error;
pub mod figures;
pub mod finish;
pub mod merge;
pub mod observer;
/// Sweeps over a model of your own, in memory (`closed_loop::ensemble`).
pub use closed_loop::ensemble as model;
pub mod run;
pub mod spec;
pub mod summary;
pub mod sweep;

pub use envelope::Envelope;
pub use error::MonteCarloError;
pub use finish::{finalize, finalize_observed};
pub use merge::{merge, merge_observed};
pub use observer::{CompletedSweep, SweepObserver, Unobserved};
pub use run::{RunOutcome, RunRow};
pub use spec::{BaseScenario, Distribution, MassError, SweepSpec, Uncertainty};
pub use summary::{Quantiles, SweepSummary};
pub use sweep::{Manifest, SweepOptions, SweepReport, sweep, sweep_observed};

/// The README's examples, compiled and run as doctests (so the published README cannot rot).
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
