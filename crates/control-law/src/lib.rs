//! # control-law
//!
//! A digital control law's seat in a loop: [`ControlLaw`] (one output per sampling period from
//! the measured η, ν and the reference at t_n and t_{n+1}), what it returns ([`LawOutput`]) and
//! why it can fail ([`LawError`]); the speed-gradient controller as one ([`SgLaw`], and
//! [`sg_adaptive::Controller`] itself). The simulated loop (`closed-loop`: its baselines implement
//! the trait too) and the vehicle bridges (`ardusub-link`) fly any law through it.
//!
//! **Plant-free**: this crate's dependency closure has no crate that can evaluate a vehicle's
//! dynamics (`tests/honesty.rs`), so a law behind this trait sees what a real vehicle gives it.
//!
//! ```
//! use control_law::{ControlLaw, LawError, LawOutput, plain_output};
//! use sg_adaptive::{Measurement, ReferencePoint};
//! use vehicle_kinematics::{Eta, Nu, Vector6};
//!
//! /// A proportional law on the surge error, at 10 Hz.
//! struct Surge(f64);
//! impl ControlLaw for Surge {
//!     fn period(&self) -> f64 { 0.1 }
//!     fn step(&mut self, _t: f64, m: &Measurement, now: &ReferencePoint, _next: &ReferencePoint)
//!         -> Result<LawOutput, LawError> {
//!         let e = now.eta.as_vector()[0] - m.eta.as_vector()[0];
//!         Ok(plain_output(Vector6::new(self.0 * e, 0.0, 0.0, 0.0, 0.0, 0.0)))
//!     }
//! }
//! let mut law = Surge(50.0);
//! let here = Measurement { eta: Eta::from_vector(Vector6::zeros()), nu: Nu::from_vector(Vector6::zeros()) };
//! let target = ReferencePoint {
//!     eta: Eta::from_vector(Vector6::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0)),
//!     eta_dot: Vector6::zeros(),
//! };
//! let out = law.step(0.0, &here, &target, &target)?;
//! assert_eq!(out.tau.as_vector()[0], 50.0);
//! # Ok::<(), LawError>(())
//! ```

use sg_adaptive::{Branch, ControlError, Controller, Measurement, ReferencePoint};
use vehicle_kinematics::{Eta, KinematicsError, Matrix6, Nu, Tau, Vector6};

/// Why a control law could not compute its τ (a loop stops: `closed_loop::StopReason::Law`; a bridge goes neutral).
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
    /// ṽ and Q are computed with it. `None` (a law without (14), e.g. a PID): the loop's (`closed_loop::LoopSettings::with_velocity_error_gain`).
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

/// A law borrowed mutably is a law (a loop may own its law or borrow it): every method,
/// the defaulted ones included, forwards to the law itself.
impl<L: ControlLaw + ?Sized> ControlLaw for &mut L {
    fn period(&self) -> f64 {
        (**self).period()
    }
    fn velocity_error_gain(&self) -> Option<Matrix6> {
        (**self).velocity_error_gain()
    }
    fn step(
        &mut self,
        t: f64,
        m: &Measurement,
        now: &ReferencePoint,
        next: &ReferencePoint,
    ) -> Result<LawOutput, LawError> {
        (**self).step(t, m, now, next)
    }
    fn report_applied(&mut self, applied: &Tau) -> Result<(), LawError> {
        (**self).report_applied(applied)
    }
    fn predicted_state(&self) -> Option<(Eta, Nu)> {
        (**self).predicted_state()
    }
    fn last_input_acceleration(&self) -> Option<Vector6> {
        (**self).last_input_acceleration()
    }
    fn reference_lead(&self) -> f64 {
        (**self).reference_lead()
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
        ControlLaw::velocity_error_gain(&self.controller)
    }
    fn step(
        &mut self,
        t: f64,
        m: &Measurement,
        now: &ReferencePoint,
        next: &ReferencePoint,
    ) -> Result<LawOutput, LawError> {
        if self.diagnostics {
            return ControlLaw::step(&mut self.controller, t, m, now, next);
        }
        let o = self
            .controller
            .step_lean(m, now, next)
            .map_err(LawError::from)?;
        Ok(LawOutput {
            tau: o.tau,
            branch: Some(o.branch),
            discriminant_is_noise: false,
            saturated: o.saturated,
            u_norm: f64::NAN,
        })
    }
    fn report_applied(&mut self, applied: &Tau) -> Result<(), LawError> {
        ControlLaw::report_applied(&mut self.controller, applied)
    }
    fn predicted_state(&self) -> Option<(Eta, Nu)> {
        ControlLaw::predicted_state(&self.controller)
    }
    fn last_input_acceleration(&self) -> Option<Vector6> {
        ControlLaw::last_input_acceleration(&self.controller)
    }
    fn reference_lead(&self) -> f64 {
        ControlLaw::reference_lead(&self.controller)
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

/// The speed-gradient controller itself is a law (with its full diagnostics, as [`SgLaw::new`]).
impl ControlLaw for Controller {
    fn period(&self) -> f64 {
        Controller::period(self)
    }
    fn velocity_error_gain(&self) -> Option<Matrix6> {
        Some(*self.settings().k_p())
    }
    fn step(
        &mut self,
        _t: f64,
        m: &Measurement,
        now: &ReferencePoint,
        next: &ReferencePoint,
    ) -> Result<LawOutput, LawError> {
        let o = Controller::step(self, m, now, next).map_err(LawError::from)?;
        Ok(LawOutput {
            tau: o.tau,
            branch: Some(o.diagnostics.branch),
            discriminant_is_noise: o.diagnostics.discriminant_is_noise,
            saturated: o.diagnostics.saturated,
            u_norm: o.diagnostics.u_norm,
        })
    }
    fn report_applied(&mut self, applied: &Tau) -> Result<(), LawError> {
        Controller::report_applied(self, applied).map_err(LawError::from)
    }
    fn predicted_state(&self) -> Option<(Eta, Nu)> {
        Controller::predicted_state(self)
    }
    fn last_input_acceleration(&self) -> Option<Vector6> {
        self.state().model().input_history().get(0).copied()
    }
    fn reference_lead(&self) -> f64 {
        self.lead()
    }
}

/// The README's examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
