//! Thruster-limited actuation: the controller's τ through an allocator and the thrusters (limits,
//! lag, deadband) before the plant, and what the controller is told of the wrench they produced.

use serde::{Deserialize, Serialize};
use vehicle_dynamics::Vehicle;
use vehicle_dynamics::thrusters::{AllocatorKind, ThrustModel, ThrusterError, ThrusterLayout};

/// What the controller is told about the wrench the thrusters produced
/// (`sg_adaptive::Controller::report_applied`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Feedback {
    /// The wrench the thrusters produced over the period (their mean thrust through B): thrust
    /// measured, e.g. from the ESCs' RPM.
    #[default]
    Measured,
    /// The allocator's achieved wrench B f (limits known, lag and deadband not measured).
    Allocated,
    /// Nothing: the controller assumes its τ was applied (what a controller that ignores its
    /// actuators does; the adaptation then learns the shortfall as if it were the vehicle).
    NotTold,
}

impl Feedback {
    /// A short name for tables.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Measured => "told (measured thrust)",
            Self::Allocated => "told (allocator's wrench)",
            Self::NotTold => "not told",
        }
    }
}

/// Thruster-limited actuation: the controller's τ goes through an allocator and the vehicle's
/// thrusters (limits, lag, deadband) before the plant. Needs a vehicle with `thrusters`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorSpec {
    /// The allocator (default: the exact box-constrained least squares).
    #[serde(default)]
    pub allocator: AllocatorKind,
    /// Replace every thruster's limits (e.g. `Some(T200(volts: 12.0))`); default: the vehicle
    /// file's.
    #[serde(default)]
    pub model: Option<ThrustModel>,
    /// Replace every thruster's lag time constant (s).
    #[serde(default)]
    pub lag: Option<f64>,
    /// Replace every thruster's deadband (N).
    #[serde(default)]
    pub deadband: Option<f64>,
    /// What the controller is told of the applied wrench.
    #[serde(default)]
    pub feedback: Feedback,
    /// Command each thruster so that its mean thrust over the period equals the allocation (a
    /// lead compensation of the lag; `ThrusterBank::lag_compensated`). Default false.
    #[serde(default)]
    pub lag_compensation: bool,
}

/// The validated actuation of a scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Actuation {
    /// The thrusters as flown (the vehicle's, with the scenario's replacements).
    pub layout: ThrusterLayout,
    /// The allocator.
    pub allocator: AllocatorKind,
    /// What the controller is told.
    pub feedback: Feedback,
    /// Lead compensation of the thrusters' lag.
    pub lag_compensation: bool,
}

/// Why a scenario's `actuators` cannot be flown.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ActuationError {
    /// The vehicle has no thrusters.
    #[error(
        "the vehicle `{0}` has no `thrusters`: add them to its file, or remove `actuators` for ideal actuation"
    )]
    NoThrusters(String),
    /// The replacement thrust model is invalid.
    #[error("model: {0}")]
    Model(ThrusterError),
    /// The replacement lag or deadband is invalid.
    #[error(transparent)]
    Dynamics(ThrusterError),
}

impl Actuation {
    /// Flies through `layout` with `allocator`, telling the law what `feedback` says (no lag
    /// compensation): for a vehicle model of the user's own, whose thrusters are not in a file.
    pub fn from_layout(
        layout: ThrusterLayout,
        allocator: AllocatorKind,
        feedback: Feedback,
    ) -> Self {
        Self {
            layout,
            allocator,
            feedback,
            lag_compensation: false,
        }
    }

    /// Builds the actuation of `spec` on the vehicle's thrusters.
    ///
    /// # Errors
    /// The vehicle has no thrusters, or a replacement is invalid (with the value).
    pub fn new(spec: &ActuatorSpec, vehicle: &Vehicle) -> Result<Self, ActuationError> {
        let base = vehicle
            .thrusters()
            .ok_or_else(|| ActuationError::NoThrusters(vehicle.name().to_owned()))?;
        let mut layout = base.clone();
        if let Some(model) = spec.model {
            layout = layout.with_model(model).map_err(ActuationError::Model)?;
        }
        if spec.lag.is_some() || spec.deadband.is_some() {
            layout = layout
                .with_dynamics(spec.lag, spec.deadband)
                .map_err(ActuationError::Dynamics)?;
        }
        Ok(Self {
            layout,
            allocator: spec.allocator,
            feedback: spec.feedback,
            lag_compensation: spec.lag_compensation,
        })
    }
}
