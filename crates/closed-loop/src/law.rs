//! The control law's seat in the loop: [`ControlLaw`] (one output per sampling period), what it
//! returns ([`LawOutput`]) and why it can fail ([`LawError`]); the speed-gradient controller as one
//! ([`SgLaw`]). The baselines ([`crate::baselines`]) implement the same trait.

use sg_adaptive::{Branch, ControlError, Controller, Measurement, ReferencePoint};
use vehicle_dynamics::{Eta, KinematicsError, Matrix6, Nu, Tau, Vector6};

/// Why a control law could not compute its τ (the run stops, [`crate::StopReason::Law`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LawError {
    /// The speed-gradient controller refused the step.
    #[error(transparent)]
    Controller(#[from] ControlError),
    /// J(η) or its inverse has no value at the measured pose (θ at ±90°).
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    /// A law of the user's own, with its reason.
    #[error("{0}")]
    Other(String),
}

impl LawError {
    /// A user law's failure with its reason.
    pub fn other(reason: impl core::fmt::Display) -> Self {
        Self::Other(reason.to_string())
    }
}

/// What a control law produced at one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LawOutput {
    /// τ_n.
    pub tau: Tau,
    /// Which τ₂ branch (speed-gradient laws only).
    pub branch: Option<Branch>,
    /// The discriminant was rounding noise.
    pub discriminant_is_noise: bool,
    /// The actuator limits clipped τ.
    pub saturated: bool,
    /// ‖U‖ (adaptive laws only; NaN when the law skips its diagnostics).
    pub u_norm: f64,
}

/// A digital control law: one output per sampling period.
pub trait ControlLaw {
    /// The sampling period h (s).
    fn period(&self) -> f64;
    /// The K_p of the reference velocity (14) that this law tracks, when it has one: the records'
    /// ṽ and Q are computed with it. `None` (a law without (14), e.g. a PID): the loop's ([`crate::LoopSettings::with_velocity_error_gain`]).
    fn velocity_error_gain(&self) -> Option<Matrix6> {
        None
    }
    /// Computes τ_n from the measurement and the reference at t_n and t_{n+1}.
    ///
    /// # Errors
    /// Why τ_n could not be computed.
    fn step(
        &mut self,
        t: f64,
        m: &Measurement,
        now: &ReferencePoint,
        next: &ReferencePoint,
    ) -> Result<LawOutput, LawError>;
    /// Told, after [`ControlLaw::step`], the wrench the actuators really produced over the
    /// period (scenarios with `actuators` and feedback). The default ignores it (a law without an
    /// internal model, e.g. a PID).
    ///
    /// # Errors
    /// Why τ_n could not be computed.
    fn report_applied(&mut self, applied: &Tau) -> Result<(), LawError> {
        let _ = applied;
        Ok(())
    }
    /// The law's own prediction of (η, ν) at the next sampling instant, for a model-based
    /// estimator (`state_estimation::EstimatorKind::Model`). Default: none.
    fn predicted_state(&self) -> Option<(Eta, Nu)> {
        None
    }
    /// The body acceleration M⁻¹τ of the force applied over the last period, for an estimator
    /// with the force as a known input. Default: none.
    fn last_input_acceleration(&self) -> Option<Vector6> {
        None
    }
    /// How far ahead of t_n the law wants its reference (s): a delay-aware law that acts on the
    /// state predicted for t_n + L is given η_r(t_n + L) and η_r(t_n + L + h). Default: 0.
    fn reference_lead(&self) -> f64 {
        0.0
    }
}

/// The speed-gradient controller as a [`ControlLaw`].
#[derive(Debug)]
pub struct SgLaw {
    /// The controller.
    pub controller: Controller,
    /// Compute the full diagnostics ([`Controller::step`]); `false` takes
    /// [`Controller::step_lean`] (same τ; ‖U‖ is then NaN and the discriminant flag false), for
    /// sweeps that keep only figures of merit.
    pub diagnostics: bool,
}

impl SgLaw {
    /// The controller with its full diagnostics.
    pub fn new(controller: Controller) -> Self {
        Self {
            controller,
            diagnostics: true,
        }
    }
    /// The controller without its diagnostics.
    pub fn lean(controller: Controller) -> Self {
        Self {
            controller,
            diagnostics: false,
        }
    }
}

impl ControlLaw for SgLaw {
    fn period(&self) -> f64 {
        self.controller.period()
    }
    fn velocity_error_gain(&self) -> Option<Matrix6> {
        Some(*self.controller.settings().k_p())
    }
    fn step(
        &mut self,
        _t: f64,
        m: &Measurement,
        now: &ReferencePoint,
        next: &ReferencePoint,
    ) -> Result<LawOutput, LawError> {
        if !self.diagnostics {
            let o = self
                .controller
                .step_lean(m, now, next)
                .map_err(LawError::from)?;
            return Ok(LawOutput {
                tau: o.tau,
                branch: Some(o.branch),
                discriminant_is_noise: false,
                saturated: o.saturated,
                u_norm: f64::NAN,
            });
        }
        let o = self.controller.step(m, now, next).map_err(LawError::from)?;
        Ok(LawOutput {
            tau: o.tau,
            branch: Some(o.diagnostics.branch),
            discriminant_is_noise: o.diagnostics.discriminant_is_noise,
            saturated: o.diagnostics.saturated,
            u_norm: o.diagnostics.u_norm,
        })
    }
    fn report_applied(&mut self, applied: &Tau) -> Result<(), LawError> {
        self.controller
            .report_applied(applied)
            .map_err(LawError::from)
    }
    fn predicted_state(&self) -> Option<(Eta, Nu)> {
        self.controller.predicted_state()
    }
    fn last_input_acceleration(&self) -> Option<Vector6> {
        self.controller
            .state()
            .model()
            .input_history()
            .get(0)
            .copied()
    }
    fn reference_lead(&self) -> f64 {
        self.controller.lead()
    }
}

/// The output of a law without the speed-gradient diagnostics.
pub fn plain_output(tau: Vector6) -> LawOutput {
    LawOutput {
        tau: Tau::from_vector(tau),
        branch: None,
        discriminant_is_noise: false,
        saturated: false,
        u_norm: f64::NAN,
    }
}
