//! The application's errors, typed by where they come from; each one's message is the one the
//! executables print (and the docs show).

use std::path::PathBuf;

/// Why the case study, one of its studies, the benchmark or a sweep of the executables could not
/// be done.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A scenario, or an edit of one, was refused (file, field and value).
    #[error(transparent)]
    Setup(#[from] closed_loop::SetupError),
    /// A controller configuration was refused (the gains and the condition they broke).
    #[error(transparent)]
    Config(#[from] sg_adaptive::ConfigError),
    /// A loop could not be built for a law (its period against the timing or the sensors, …).
    #[error(transparent)]
    Loop(#[from] closed_loop::LoopError),
    /// A speed-gradient run could not start (its configuration or its loop).
    #[error(transparent)]
    Fly(#[from] closed_loop::FlyError),
    /// A baseline's gains or nominal model were refused.
    #[error(transparent)]
    Baseline(#[from] closed_loop::baselines::BaselineError),
    /// A figure could not be drawn or written.
    #[error(transparent)]
    Figure(#[from] figures::FigureError),
    /// A sweep was refused or failed.
    #[error(transparent)]
    MonteCarlo(#[from] monte_carlo::MonteCarloError),
    /// The benchmark's spec or gains file was refused.
    #[error(transparent)]
    Spec(#[from] crate::benchmark::SpecError),
    /// A result could not be written as RON.
    #[error(transparent)]
    Ron(#[from] ron::Error),
    /// The worker pool could not start.
    #[error(transparent)]
    ThreadPool(#[from] rayon::ThreadPoolBuildError),
    /// A result could not be serialised.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// A file or folder could not be read, written, created or removed.
    #[error("cannot {action} {}: {source}", path.display())]
    Io {
        /// `read`, `create`, `remove`, …
        action: &'static str,
        /// The file or folder.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// An Adams-Bashforth order the coefficients are not known for.
    #[error(transparent)]
    Ab(#[from] ab_sampled::AbError),
    /// The identifiability study was given a singular M.
    #[error("M is singular")]
    SingularMass,
    /// A broken invariant of the benchmark's own bookkeeping (a bug: please report it).
    #[error("internal: {0}")]
    Internal(&'static str),
    /// The identifiability study's SVD did not converge.
    #[error("SVD failed: {0}")]
    Svd(String),
    /// The benchmark needs a vehicle with thrusters.
    #[error("the benchmark's vehicle has no thrusters: `thrusters` needs them")]
    NoThrusters,
    /// A command-line argument the parser could not check.
    #[error("{0}")]
    Usage(String),
}

impl Error {
    /// `action` on `path` failed with `source`: for `map_err`.
    pub fn io(
        action: &'static str,
        path: impl Into<PathBuf>,
    ) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| Self::Io {
            action,
            path,
            source,
        }
    }
}
