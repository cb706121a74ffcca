//! The exact sampled-data model (paper §3, after eq 7): the continuous plant (1)–(2) advanced over
//! one period h with the input held (zero-order hold), accurately enough that its own error is
//! negligible next to the Adams-Bashforth model errors ε of (11)–(12).
//!
//! # Why an adaptive 8th-order pair (DOP853) by default
//! The plant is a 12-state ODE whose right-hand side costs ~80 ns. Its damping |νᵢ|νᵢ is only C¹:
//! where a velocity component crosses zero, the second derivative of the right-hand side jumps,
//! and a fixed-step method loses its order in that step. Measured on the BlueROV2 (the tests and
//! `case-study`'s `plant_accuracy` example): fixed-step RK4 with 0.01 s substeps errs by up to
//! ~1e-6 per 0.1 s period along the case study (2e-7 on a vigorous test trajectory), far from the
//! 1e-9 target, in the periods that contain a zero crossing or the start-up from rest. An embedded
//! pair estimates its error in every step and shortens the steps only there. Dormand–Prince 5(4)
//! ([`rk_integrators::dormand_prince`]) holds 1e-9 at tolerance 3e-12 for ~4.4 µs
//! per period; DOP853 ([`rk_integrators::dop853`]) takes far longer steps between
//! the kinks and holds it at tolerance 3e-13 for ~3.5 µs, so it is the default. The fixed-step
//! RK4 ([`Method::Rk4`]) stays available: cheaper, and fine for smooth problems and plain
//! simulation. All are hand-written on nalgebra stack vectors and allocate nothing. (A general ODE
//! crate brings a heavy dependency for one 12-state system; the DOP853 port of one such crate
//! prints c₁₂ = 0 instead of 1, wrong for a time-dependent right-hand side — the likely cause of
//! the wrong one-period outputs an earlier prototype saw.)
//!
//! A closed loop calls the sampler period after period; [`ExactSampler::advance_warm`] makes use
//! of that: it starts from the step size the previous period's controller proposed, reuses f at
//! the previous end point (corrected for the new held input, f being affine in τ), and cuts a
//! rejected trial step that crosses a zero of some νᵢ at the crossing (located on a quadratic),
//! so that the steps on either side see a smooth f. Along the case study that takes 23.6
//! right-hand sides per period instead of 33.1 (p99 118 instead of 229), at ≤ 9.2e-10 per period
//! (`case-study`'s `plant_cost` example).
//!
//! [`ExactSampler::advance_with_estimate`] measures the sampler's own error: step halving for RK4
//! (Richardson: the error of the coarse solution is 16/15 of the difference), a 1000× tighter
//! tolerance for the adaptive pairs.

use crate::SampledError;
use nalgebra::SVector;
use rk_integrators::{
    AdaptiveError, AdaptiveSettings, WarmStart, dop853, dop853_warm, dormand_prince,
    dormand_prince_warm, rk4_substeps,
};
use vehicle_dynamics::{Plant, State, Tau, TimeFunction, Vector6, VehicleModel};

/// The most RK4 substeps one period may take: a finer substep is refused
/// ([`SampledError::TooManySubsteps`]) rather than run for hours.
pub const MAX_RK4_SUBSTEPS: usize = 100_000;

/// The tightest tolerance of the adaptive methods [`Method::validate`] accepts: below it the local
/// error test asks for less than the round-off of a step and the step size collapses.
pub const MIN_TOLERANCE: f64 = 1e-15;

/// The loosest tolerance of the adaptive methods [`Method::validate`] accepts.
pub const MAX_TOLERANCE: f64 = 1e-2;

/// The integration method of an [`ExactSampler`] (as scenario and sweep files write it:
/// `Dop853(tolerance: 3e-13)`, `DormandPrince(tolerance: …)`, `Rk4(max_substep: …)`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Method {
    /// Classical RK4 with ⌈h / max_substep⌉ equal substeps per period (cheaper, less accurate
    /// where a velocity crosses zero: the damping's kink is not located).
    Rk4 {
        /// The longest substep (s).
        max_substep: f64,
    },
    /// Adaptive Dormand–Prince 5(4), absolute and relative tolerance `tolerance` per step (3e-12
    /// holds ≤ 1e-9 per 0.1 s period on the case study).
    DormandPrince {
        /// atol = rtol of the local error test.
        tolerance: f64,
    },
    /// Adaptive DOP853 (8th order, Hairer's error estimate), tolerance `tolerance` per step.
    Dop853 {
        /// atol = rtol of the local error test.
        tolerance: f64,
    },
}

/// What one period of [`ExactSampler::advance_warm`] hands to the next: the adaptive
/// integrator's last proposed step and f at the period's end point with the input then held.
/// Start each run with [`SamplerWarm::default`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SamplerWarm {
    inner: WarmStart<12>,
    tau: Option<Vector6>,
}

/// Advances a [`Plant`] over one sampling period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExactSampler {
    /// How.
    pub method: Method,
}

impl Default for Method {
    /// DOP853 with tolerance 3e-13: ≤ 1e-9 per 0.1 s period on the case-study vehicle (measured by
    /// the tests and by `case-study`'s `plant_accuracy` example), at ~3.5 µs per period.
    fn default() -> Self {
        Self::Dop853 { tolerance: 3e-13 }
    }
}

impl Method {
    /// What is wrong with the method for a sampling period `h`, if anything: an adaptive
    /// tolerance must lie in [[`MIN_TOLERANCE`], [`MAX_TOLERANCE`]]; an RK4 substep must be finite,
    /// > 0 and give at most [`MAX_RK4_SUBSTEPS`] substeps per period.
    ///
    /// # Errors
    /// [`SampledError::InvalidTolerance`], [`SampledError::InvalidSubstep`] or
    /// [`SampledError::TooManySubsteps`], with the value.
    pub fn validate(&self, h: f64) -> Result<(), SampledError> {
        match *self {
            Self::DormandPrince { tolerance } | Self::Dop853 { tolerance } => {
                if !(MIN_TOLERANCE..=MAX_TOLERANCE).contains(&tolerance) {
                    return Err(SampledError::InvalidTolerance { tolerance });
                }
            }
            Self::Rk4 { max_substep } => {
                if !(max_substep.is_finite() && max_substep > 0.0) {
                    return Err(SampledError::InvalidSubstep { max_substep });
                }
                if (h / max_substep).ceil() > MAX_RK4_SUBSTEPS as f64 {
                    return Err(SampledError::TooManySubsteps { h, max_substep });
                }
            }
        }
        Ok(())
    }
}

impl Default for ExactSampler {
    /// [`Method::default`]: DOP853 at 3e-13.
    fn default() -> Self {
        Self {
            method: Method::default(),
        }
    }
}

/// The outcome of [`ExactSampler::advance_with_estimate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimatedStep {
    /// The state at t + h, exactly as [`ExactSampler::advance`] returns it (bit for bit).
    pub state: State,
    /// An estimate of the error of `state` (max norm over the 12 components), from a second,
    /// more accurate integration x̂: for RK4 with half the substep, the Richardson estimate
    /// |x̂ − x| · 16/15 (the fourth-order error of x is 16× that of x̂); for the adaptive pairs
    /// with a 1000× tighter tolerance, |x̂ − x| (the error of x̂ is negligible next to it).
    pub error_estimate: f64,
}

impl SamplerWarm {
    /// A fresh warm start for a plant's 12-vector [η; ν] whose damping has kinks where the
    /// components of ν cross zero (|νᵢ|νᵢ): steps are cut at the crossings.
    pub fn with_damping_kinks() -> Self {
        Self {
            inner: WarmStart {
                kinks: 0b1111_1100_0000,
                ..WarmStart::default()
            },
            tau: None,
        }
    }
}

impl ExactSampler {
    /// Fixed-step RK4 with substeps of at most `max_substep` seconds.
    ///
    /// # Errors
    /// [`SampledError::InvalidStep`] unless `max_substep` is finite and > 0.
    pub fn rk4(max_substep: f64) -> Result<Self, SampledError> {
        check_step(max_substep)?;
        Ok(Self {
            method: Method::Rk4 { max_substep },
        })
    }

    /// Adaptive Dormand–Prince 5(4) with the given tolerance.
    ///
    /// # Errors
    /// [`SampledError::InvalidStep`] unless `tolerance` is finite and > 0.
    pub fn dormand_prince(tolerance: f64) -> Result<Self, SampledError> {
        check_step(tolerance)?;
        Ok(Self {
            method: Method::DormandPrince { tolerance },
        })
    }

    /// x(t + h) from x(t) with τ held over [t, t + h) (zero-order hold): one period of the exact
    /// sampled-data model.
    ///
    /// # Errors
    /// [`SampledError::InvalidStep`] for h ≤ 0 or not finite; [`SampledError::Kinematics`] at the
    /// Euler singularity; [`SampledError::NonFinite`] if the state blows up;
    /// [`SampledError::StepLimit`] if the adaptive integrator cannot meet its tolerance.
    pub fn advance<V, Tc, Vc>(
        &self,
        plant: &Plant<V, Tc, Vc>,
        t: f64,
        x: &State,
        tau: &Tau,
        h: f64,
    ) -> Result<State, SampledError>
    where
        V: VehicleModel,
        Tc: TimeFunction,
        Vc: TimeFunction,
    {
        self.integrate(plant, t, x, |_| *tau, h, self.method)
    }

    /// [`ExactSampler::advance`] for a closed loop that calls it period after period: the adaptive
    /// integrators start from the step size the previous period's controller proposed (instead of
    /// a trial step of h, which periods with a zero crossing of some νᵢ reject), and reuse f at
    /// the previous end point — f is affine in the held τ, ν̇ = M⁻¹τ + …, so the new period's first
    /// derivative is the stored one plus [0; M⁻¹(τₙ − τₙ₋₁)] — instead of evaluating it again.
    /// The result is the same solution to within the integrator's tolerance (not bit for bit:
    /// the steps differ). A `warm` from another run or a state that is not the previous period's
    /// end is detected and ignored (f is then evaluated).
    ///
    /// # Errors
    /// As [`ExactSampler::advance`].
    pub fn advance_warm<V, Tc, Vc>(
        &self,
        plant: &Plant<V, Tc, Vc>,
        t: f64,
        x: &State,
        tau: &Tau,
        h: f64,
        warm: &mut SamplerWarm,
    ) -> Result<State, SampledError>
    where
        V: VehicleModel,
        Tc: TimeFunction,
        Vc: TimeFunction,
    {
        if let (Some((_, _, k)), Some(old)) = (warm.inner.end.as_mut(), warm.tau) {
            let d = plant.vehicle.inverse_mass_matrix() * (tau.as_vector() - old);
            let mut nu_dot = k.fixed_rows_mut::<6>(6);
            nu_dot += d;
        }
        warm.tau = Some(*tau.as_vector());
        let r = self.integrate_warm(plant, t, x, |_| *tau, h, self.method, Some(&mut warm.inner));
        if r.is_err() {
            warm.inner.end = None;
            warm.inner.step = None;
            warm.tau = None;
        }
        r
    }

    /// x(t + h) from x(t) with a time-varying input τ(s), s ∈ [t, t + h] (no hold): used to study
    /// the model errors with a smooth input.
    ///
    /// # Errors
    /// As [`ExactSampler::advance`].
    pub fn advance_with_input<V, Tc, Vc>(
        &self,
        plant: &Plant<V, Tc, Vc>,
        t: f64,
        x: &State,
        tau: impl Fn(f64) -> Tau,
        h: f64,
    ) -> Result<State, SampledError>
    where
        V: VehicleModel,
        Tc: TimeFunction,
        Vc: TimeFunction,
    {
        self.integrate(plant, t, x, tau, h, self.method)
    }

    /// As [`ExactSampler::advance`], integrating a second time more accurately to estimate the
    /// error of the result.
    ///
    /// # Errors
    /// As [`ExactSampler::advance`].
    pub fn advance_with_estimate<V, Tc, Vc>(
        &self,
        plant: &Plant<V, Tc, Vc>,
        t: f64,
        x: &State,
        tau: &Tau,
        h: f64,
    ) -> Result<EstimatedStep, SampledError>
    where
        V: VehicleModel,
        Tc: TimeFunction,
        Vc: TimeFunction,
    {
        let finer = match self.method {
            Method::Rk4 { max_substep } => Method::Rk4 {
                max_substep: 0.5 * max_substep,
            },
            Method::DormandPrince { tolerance } => Method::DormandPrince {
                tolerance: 1e-3 * tolerance,
            },
            Method::Dop853 { tolerance } => Method::Dop853 {
                tolerance: 1e-3 * tolerance,
            },
        };
        let coarse = self.integrate(plant, t, x, |_| *tau, h, self.method)?;
        let fine = self.integrate(plant, t, x, |_| *tau, h, finer)?;
        let difference = (fine.to_vector() - coarse.to_vector()).amax();
        let error_estimate = match self.method {
            Method::Rk4 { .. } => difference * 16.0 / 15.0,
            Method::DormandPrince { .. } | Method::Dop853 { .. } => difference,
        };
        Ok(EstimatedStep {
            state: coarse,
            error_estimate,
        })
    }

    fn integrate<V, Tc, Vc>(
        &self,
        plant: &Plant<V, Tc, Vc>,
        t: f64,
        x: &State,
        tau: impl Fn(f64) -> Tau,
        h: f64,
        method: Method,
    ) -> Result<State, SampledError>
    where
        V: VehicleModel,
        Tc: TimeFunction,
        Vc: TimeFunction,
    {
        self.integrate_warm(plant, t, x, tau, h, method, None)
    }

    #[allow(
        clippy::too_many_arguments,
        reason = "private; the public entry points each fix some of them"
    )]
    fn integrate_warm<V, Tc, Vc>(
        &self,
        plant: &Plant<V, Tc, Vc>,
        t: f64,
        x: &State,
        tau: impl Fn(f64) -> Tau,
        h: f64,
        method: Method,
        warm: Option<&mut WarmStart<12>>,
    ) -> Result<State, SampledError>
    where
        V: VehicleModel,
        Tc: TimeFunction,
        Vc: TimeFunction,
    {
        check_step(h)?;
        let f = |s: f64, y: &SVector<f64, 12>| {
            plant
                .derivative(s, &State::from_vector(y), &tau(s))
                .map_err(|source| SampledError::Kinematics { t: s, source })
        };
        let y = match method {
            Method::Rk4 { max_substep } => {
                let n = (h / max_substep).ceil();
                if n.is_nan() || n > MAX_RK4_SUBSTEPS as f64 {
                    return Err(SampledError::TooManySubsteps { h, max_substep });
                }
                let n = (n as usize).max(1);
                rk4_substeps(f, t, &x.to_vector(), h, n)?
            }
            Method::DormandPrince { tolerance } => {
                let settings = adaptive_settings(tolerance, h);
                adaptive_result(match warm {
                    Some(w) => dormand_prince_warm(f, t, &x.to_vector(), h, &settings, w),
                    None => dormand_prince(f, t, &x.to_vector(), h, &settings),
                })?
            }
            Method::Dop853 { tolerance } => {
                let settings = adaptive_settings(tolerance, h);
                adaptive_result(match warm {
                    Some(w) => dop853_warm(f, t, &x.to_vector(), h, &settings, w),
                    None => dop853(f, t, &x.to_vector(), h, &settings),
                })?
            }
        };
        let out = State::from_vector(&y);
        if !out.is_finite() {
            return Err(SampledError::NonFinite { t: t + h });
        }
        Ok(out)
    }
}

fn adaptive_settings(tolerance: f64, h: f64) -> AdaptiveSettings {
    AdaptiveSettings {
        atol: tolerance,
        rtol: tolerance,
        first_step: h,
        max_steps: 100_000,
    }
}

fn adaptive_result(
    r: Result<(SVector<f64, 12>, rk_integrators::AdaptiveStats), AdaptiveError<SampledError>>,
) -> Result<SVector<f64, 12>, SampledError> {
    match r {
        Ok((y, _)) => Ok(y),
        Err(AdaptiveError::Rhs(e)) => Err(e),
        Err(AdaptiveError::StepLimit { t }) => Err(SampledError::StepLimit { t }),
    }
}

pub(crate) fn check_step(h: f64) -> Result<(), SampledError> {
    if !(h.is_finite() && h > 0.0) {
        return Err(SampledError::InvalidStep { h });
    }
    Ok(())
}
