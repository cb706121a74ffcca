//! What a run produces: one [`Record`] per period (and an [`ActuationRecord`] with thrusters), how
//! it ended ([`Stop`], with a typed [`StopReason`]) and the whole run ([`RunResult`]).

use crate::law::LawError;
use ab_sampled::SampledError;
use serde::Serialize;
use sg_adaptive::Branch;
use state_estimation::EstimatorError;
use vehicle_dynamics::KinematicsError;
use vehicle_dynamics::thrusters::MAX_THRUSTERS;

/// Why a run stopped before the end of its path. Its `Display` is the cause written to
/// `summary.json`, `runs.csv` and the reports.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StopReason {
    /// A state component became NaN or infinite.
    #[error("the state became non-finite")]
    NonFinite,
    /// ‖η̃‖ passed [`crate::Limits::max_path_error`].
    #[error("‖η̃‖ = {value:.3e} exceeds the limit {limit}")]
    PathError {
        /// ‖η̃‖ (m and rad together).
        value: f64,
        /// The limit.
        limit: f64,
    },
    /// ‖ν‖ passed [`crate::Limits::max_speed`].
    #[error("‖ν‖ = {value:.3e} exceeds the limit {limit}")]
    Speed {
        /// ‖ν‖.
        value: f64,
        /// The limit.
        limit: f64,
    },
    /// The true pose reached the Euler singularity (θ = ±90°).
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    /// The estimator refused a reading.
    #[error(transparent)]
    Estimator(#[from] EstimatorError),
    /// The control law could not compute τ.
    #[error("controller: {0}")]
    Law(#[from] LawError),
    /// The sampled plant could not be integrated over the period.
    #[error("plant: {0}")]
    Plant(SampledError),
    /// The control law returned a τ with a NaN or infinite component (the law's fault, not the
    /// plant's).
    #[error("the control law returned a non-finite τ = {tau:?}")]
    NonFiniteCommand {
        /// The τ it returned.
        tau: [f64; 6],
    },
    /// The reference path gave a NaN or infinite η_r or η̇_r (a [`crate::ReferencePath`] of the
    /// user's own: a [`crate::Reference`] is validated when it is built).
    #[error("the reference is non-finite at t = {t} s")]
    NonFiniteReference {
        /// The instant asked for (s).
        t: f64,
    },
    /// The law, the plant or the allocator panicked during the period (caught by the loop; the
    /// run ends there and nothing of it is used again).
    #[error("panicked: {message}")]
    Panicked {
        /// The panic's message.
        message: String,
    },
    /// The plant at a sensor's own instant inside the period reached the Euler singularity.
    #[error("plant: {0}")]
    SensorInstant(KinematicsError),
}

impl Serialize for StopReason {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// One sample of a run (t = t_n; τ is held over [t_n, t_{n+1})).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Record {
    /// t_n (s).
    pub t: f64,
    /// True η.
    pub eta: [f64; 6],
    /// η_r.
    pub eta_r: [f64; 6],
    /// True ν.
    pub nu: [f64; 6],
    /// The reference velocity in the body frame, J(η)⁻¹η̇_r.
    pub nu_r: [f64; 6],
    /// τ_n.
    pub tau: [f64; 6],
    /// ‖η̃‖ of (13), true state.
    pub eta_err: f64,
    /// ‖ṽ‖ of (14), true state, with the K_p the law used
    /// ([`crate::ControlLaw::velocity_error_gain`]).
    pub v_err: f64,
    /// Q of (15), true state.
    pub q: f64,
    /// The τ₂ branch (speed-gradient laws).
    pub branch: Option<Branch>,
    /// The discriminant was rounding noise.
    pub discriminant_is_noise: bool,
    /// The actuator limits clipped τ.
    pub saturated: bool,
    /// ‖U‖.
    pub u_norm: f64,
    /// |η̇_r| of the linear part (m/s): 0 while holding.
    pub ref_speed: f64,
}

/// What the thrusters did in one period (a loop with [`crate::Actuation`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ActuationRecord {
    /// t_n (s).
    pub t: f64,
    /// The wrench the controller commanded, τ_n.
    pub commanded: [f64; 6],
    /// The allocator's achieved wrench B f (limits respected; lag and deadband not yet).
    pub allocated: [f64; 6],
    /// The wrench the thrusters produced, averaged over [t_n, t_{n+1}) (after deadband and lag).
    pub applied: [f64; 6],
    /// Each thruster's mean thrust over the period (N); entries past the thruster count are 0.
    pub thrust: [f64; MAX_THRUSTERS],
    /// Bit i: thruster i was at a limit in the allocation.
    pub at_limit: u32,
}

impl StopReason {
    /// The plant left the region the run may fly in (non-finite, beyond a limit, at the Euler
    /// singularity, not integrable): a divergence of the closed loop. The others are failures
    /// of a part (the law, the estimator, the reference, a panic).
    pub fn is_divergence(&self) -> bool {
        matches!(
            self,
            Self::NonFinite
                | Self::PathError { .. }
                | Self::Speed { .. }
                | Self::Kinematics(_)
                | Self::Plant(_)
                | Self::SensorInstant(_)
        )
    }
}

/// How a run ended — the one vocabulary of [`crate::ClosedLoop::step`],
/// [`crate::ClosedLoop::run`] and [`RunResult`]. A loop that cannot be built is an `Err` of its
/// constructor, never a `Stop`.
///
/// Serialised (`summary.json`) as `"Completed"`, `{"Interrupted": {"t": …}}`, and a failure as
/// `{"Diverged": {"t": …, "cause": "…"}}` when the plant diverged, else `{"Failed": …}`.
#[derive(Clone, Debug, PartialEq)]
pub enum Stop {
    /// The whole path was flown.
    Completed,
    /// An observer ended the run at `t` ([`crate::Observer`]; not a failure of the loop).
    Interrupted {
        /// When (s).
        t: f64,
    },
    /// The run failed at `t`: the plant diverged ([`StopReason::is_divergence`]) or a part
    /// failed.
    Failed {
        /// When (s): the sampling instant of the period that failed.
        t: f64,
        /// Why.
        cause: StopReason,
    },
}

/// A finished run.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// Every sample up to the end (or the divergence).
    pub records: Vec<Record>,
    /// How it ended.
    pub outcome: Stop,
    /// The sampling period.
    pub h: f64,
    /// One entry per record with thrusters; empty for ideal actuation.
    pub actuation: Vec<ActuationRecord>,
    /// How many thrusters (0 for ideal actuation).
    pub thrusters: usize,
}

impl Serialize for Stop {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStructVariant as _;
        match self {
            Self::Completed => s.serialize_unit_variant("Stop", 0, "Completed"),
            Self::Interrupted { t } => {
                let mut v = s.serialize_struct_variant("Stop", 1, "Interrupted", 1)?;
                v.serialize_field("t", t)?;
                v.end()
            }
            Self::Failed { t, cause } => {
                let (index, name) = if cause.is_divergence() {
                    (2, "Diverged")
                } else {
                    (3, "Failed")
                };
                let mut v = s.serialize_struct_variant("Stop", index, name, 2)?;
                v.serialize_field("t", t)?;
                v.serialize_field("cause", cause)?;
                v.end()
            }
        }
    }
}

impl Stop {
    /// The time and cause of an end before the path's end; `None` for a completed run.
    pub fn early(&self) -> Option<(f64, String)> {
        match self {
            Self::Completed => None,
            Self::Failed { t, cause } => Some((*t, cause.to_string())),
            Self::Interrupted { t } => Some((*t, "interrupted by an observer".to_owned())),
        }
    }
}
