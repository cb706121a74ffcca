//! The closed loop as a type: [`ClosedLoop`], one sampling period per [`ClosedLoop::step`], its
//! stages in the order a real vehicle runs them:
//!
//! 1. **sensors** ([`SensorSuite`], or white [`NoiseSpec`] noise, or the true state) read the
//!    plant at t_n;
//! 2. the **estimator** ([`state_estimation::Filter`], any kind) turns the reading into the
//!    measurement the law is given, told what the law knows (its prediction, its input);
//! 3. the **control law** ([`ControlLaw`]) computes τ_n from the measurement and the reference;
//! 4. the command travels with the loop's **timing** ([`TimingSpec`]: input delay, jitter) and
//!    acts from t_n + δ_n;
//! 5. the **allocator** and the **thrusters** ([`Actuation`]: limits, deadband, lag) turn it into
//!    the applied wrench (and the law is told it, [`ControlLaw::report_applied`]);
//! 6. the **sampled plant** — any [`VehicleModel`], integrated exactly over each piece of constant
//!    input ([`ExactSampler`], the exact sampled model (6)) — moves to t_{n+1}.
//!
//! Settings ([`LoopSettings`]) are apart from the loop's state; an [`Observer`] (or several, as
//! a tuple) sees every period (records, progress) and may end the run early.
//!
//! **Between periods the world may change** — the way to script payloads, currents, tether pulls
//! and faults: [`ClosedLoop::set_vehicle`] (another model: a payload, ballast),
//! [`ClosedLoop::set_current`] (body- and earth-fixed currents), [`ClosedLoop::set_disturbance`]
//! (a body-frame force τ_c of eq 1), [`ClosedLoop::set_thruster_health`] (a thruster producing a
//! fraction of its thrust, or none), and [`ClosedLoop::law_mut`] (a gain schedule, a re-arm). Each
//! is validated, acts from the next period on, keeps the plant's state and tells the law nothing. Nothing is allocated per period: the buffers
//! are sized once in [`ClosedLoop::new`].

use crate::actuation::{Actuation, Feedback};
use crate::law::{ControlLaw, SgLaw};
use crate::path::Reference;
use crate::records::{ActuationRecord, Record, RunResult, Stop, StopReason};
use crate::sensors::{NoiseSpec, SensorSpec, SensorSuite};
use crate::timing::{InFlight, MAX_LOOP_DELAY_PERIODS, TimingSpec};
use ab_sampled::{ExactSampler, SamplerWarm};
use core::ops::ControlFlow;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use sg_adaptive::{Controller, ControllerConfig, Measurement, ReferencePoint};
use state_estimation::{EstimatorConfig, EstimatorError, Filter, Knowledge, Reading};
use vehicle_dynamics::Constant;
use vehicle_dynamics::thrusters::{Allocator, MAX_THRUSTERS, ThrusterBank};
use vehicle_dynamics::{
    Eta, Matrix6, Nu, Plant, State, Tau, Vector3, Vector6, VehicleModel, j_inverse,
};

/// When a run is declared diverged.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// ‖η̃‖ beyond this (m and rad together) ends the run.
    pub max_path_error: f64,
    /// ‖ν‖ beyond this ends the run.
    pub max_speed: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_path_error: 20.0,
            max_speed: 10.0,
        }
    }
}

/// The reference a loop tracks: η_r(t) and η̇_r(t), and how long it lasts.
pub trait ReferencePath {
    /// η_r and η̇_r at t (s).
    fn at(&self, t: f64) -> ReferencePoint;
    /// The path's length in time (s): a run ends there unless told otherwise.
    fn duration(&self) -> f64;
}

/// A borrowed reference is a reference (a loop may own its path or borrow it).
impl<R: ReferencePath + ?Sized> ReferencePath for &R {
    fn at(&self, t: f64) -> ReferencePoint {
        (**self).at(t)
    }
    fn duration(&self) -> f64 {
        (**self).duration()
    }
}

impl ReferencePath for Reference {
    fn at(&self, t: f64) -> ReferencePoint {
        Reference::at(self, t)
    }
    fn duration(&self) -> f64 {
        Reference::duration(self)
    }
}

/// How a loop is set up, apart from the plant, the law and the reference: the initial state,
/// the sensors and estimator, the timing, the thrusters, the environment and the stop limits.
/// `#[non_exhaustive]`: built by [`LoopSettings::new`] and the `with_*` methods.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct LoopSettings {
    /// Stop after this time (s) instead of the reference's end.
    pub duration: Option<f64>,
    /// The initial pose minus the reference's at t = 0.
    pub initial_offset: Vector6,
    /// ν(0).
    pub initial_velocity: Vector6,
    /// How the plant is integrated over each piece of constant input.
    pub sampler: ExactSampler,
    /// When the run is declared diverged.
    pub limits: Limits,
    /// Input delay and jitter.
    pub timing: TimingSpec,
    /// White measurement noise at the control rate (ignored when `sensors` is set).
    pub noise: Option<NoiseSpec>,
    /// Sensor models (rates, noise, bias, dropouts, delays).
    pub sensors: Option<SensorSpec>,
    /// An estimator between the sensors and the law.
    pub estimator: Option<EstimatorConfig>,
    /// A constant water current ν_c in the body frame, as in (2).
    pub current: Vector6,
    /// A constant current fixed in the earth frame V_c (NED), `Plant::with_earth_current`.
    pub earth_current: Vector3,
    /// Thrusters and allocator (default: none — τ applied as commanded).
    pub actuation: Option<Actuation>,
    /// The K_p of (14) for the records' ṽ and Q when the law has none
    /// ([`ControlLaw::velocity_error_gain`]).
    pub velocity_error_gain: Matrix6,
}

impl Default for LoopSettings {
    fn default() -> Self {
        Self::new()
    }
}

impl LoopSettings {
    /// The ideal loop: starts on the reference at rest, true state measured, no delay, no
    /// current, τ applied as commanded, [`ExactSampler::default`], [`Limits::default`].
    pub fn new() -> Self {
        Self {
            duration: None,
            initial_offset: Vector6::zeros(),
            initial_velocity: Vector6::zeros(),
            sampler: ExactSampler::default(),
            limits: Limits::default(),
            timing: TimingSpec::default(),
            noise: None,
            sensors: None,
            estimator: None,
            current: Vector6::zeros(),
            earth_current: Vector3::zeros(),
            actuation: None,
            velocity_error_gain: Matrix6::identity(),
        }
    }
    /// Stops after `duration` seconds.
    #[must_use]
    pub fn with_duration(mut self, duration: f64) -> Self {
        self.duration = Some(duration);
        self
    }
    /// Starts `offset` (m, rad) from the reference's first pose, at velocity `velocity`.
    #[must_use]
    pub fn with_initial(mut self, offset: Vector6, velocity: Vector6) -> Self {
        self.initial_offset = offset;
        self.initial_velocity = velocity;
        self
    }
    /// Integrates the plant with `sampler`.
    #[must_use]
    pub fn with_sampler(mut self, sampler: ExactSampler) -> Self {
        self.sampler = sampler;
        self
    }
    /// Declares divergence at these limits.
    #[must_use]
    pub fn with_limits(mut self, limits: Limits) -> Self {
        self.limits = limits;
        self
    }
    /// Delays the commands (and jitters them).
    #[must_use]
    pub fn with_timing(mut self, timing: TimingSpec) -> Self {
        self.timing = timing;
        self
    }
    /// Adds white measurement noise.
    #[must_use]
    pub fn with_noise(mut self, noise: NoiseSpec) -> Self {
        self.noise = Some(noise);
        self
    }
    /// Measures through sensor models.
    #[must_use]
    pub fn with_sensors(mut self, sensors: SensorSpec) -> Self {
        self.sensors = Some(sensors);
        self
    }
    /// Puts an estimator between the sensors and the law.
    #[must_use]
    pub fn with_estimator(mut self, estimator: EstimatorConfig) -> Self {
        self.estimator = Some(estimator);
        self
    }
    /// A constant current: `body` in the body frame, `earth` fixed in NED.
    #[must_use]
    pub fn with_current(mut self, body: Vector6, earth: Vector3) -> Self {
        self.current = body;
        self.earth_current = earth;
        self
    }
    /// Flies through thrusters.
    #[must_use]
    pub fn with_actuation(mut self, actuation: Actuation) -> Self {
        self.actuation = Some(actuation);
        self
    }
    /// The K_p of the records' ṽ for a law without (14).
    #[must_use]
    pub fn with_velocity_error_gain(mut self, k_p: Matrix6) -> Self {
        self.velocity_error_gain = k_p;
        self
    }
}

/// Why a loop could not be built. Nothing has run.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LoopError {
    /// A setting out of range: which, and the value.
    #[error("{field}: {problem}")]
    Invalid {
        /// The setting (`timing.input_delay`, `sensors.dvl_rate`, …).
        field: String,
        /// What is wrong, with the value.
        problem: String,
    },
    /// The estimator's configuration.
    #[error(transparent)]
    Estimator(#[from] EstimatorError),
}

fn invalid(field: impl Into<String>, problem: impl Into<String>) -> LoopError {
    LoopError::Invalid {
        field: field.into(),
        problem: problem.into(),
    }
}

/// Sees every period of a run; may end it early ([`ControlFlow::Break`] → [`Stop::Interrupted`]).
pub trait Observer {
    /// Period `n` of `steps` has been flown: its record (and its thrusters' when the loop has
    /// them).
    fn period(
        &mut self,
        n: usize,
        steps: usize,
        record: &Record,
        actuation: Option<&ActuationRecord>,
    ) -> ControlFlow<()>;
}

/// Keeps every record: the observer behind [`ClosedLoop::run_to_end`].
#[derive(Debug, Default)]
pub struct Collect {
    /// The records so far.
    pub records: Vec<Record>,
    /// The thrusters' records so far.
    pub actuation: Vec<ActuationRecord>,
}

impl Observer for Collect {
    fn period(
        &mut self,
        _n: usize,
        _steps: usize,
        record: &Record,
        actuation: Option<&ActuationRecord>,
    ) -> ControlFlow<()> {
        self.records.push(*record);
        if let Some(a) = actuation {
            self.actuation.push(*a);
        }
        ControlFlow::Continue(())
    }
}

/// One period flown by [`ClosedLoop::step`]: its record, and its thrusters' when the loop has
/// them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Period {
    /// The sample at t_n.
    pub record: Record,
    /// What the thrusters did over [t_n, t_{n+1}) (a loop with [`crate::Actuation`]).
    pub actuation: Option<ActuationRecord>,
}

impl<T: Observer + ?Sized> Observer for &mut T {
    fn period(
        &mut self,
        n: usize,
        steps: usize,
        record: &Record,
        actuation: Option<&ActuationRecord>,
    ) -> ControlFlow<()> {
        (**self).period(n, steps, record, actuation)
    }
}

/// Several observers of one run, as a tuple: `loop.run(&mut (&mut records, &mut progress))`.
/// Each sees every period, in order; any that breaks ends the run as [`Stop::Interrupted`]
/// (the others still see that period).
macro_rules! observer_tuple {
    ($($name:ident)+) => {
        impl<$($name: Observer),+> Observer for ($($name,)+) {
            #[allow(non_snake_case)]
            fn period(
                &mut self,
                n: usize,
                steps: usize,
                record: &Record,
                actuation: Option<&ActuationRecord>,
            ) -> ControlFlow<()> {
                let ($($name,)+) = self;
                let mut flow = ControlFlow::Continue(());
                $(
                    if $name.period(n, steps, record, actuation).is_break() {
                        flow = ControlFlow::Break(());
                    }
                )+
                flow
            }
        }
    };
}
observer_tuple!(A B);
observer_tuple!(A B C);
observer_tuple!(A B C D);

/// The most periods one loop flies: a run's duration over h beyond this is refused when the
/// loop is built (10⁸ periods of 0.1 s are 116 days; h = 1e-9 s over 200 s would be 2·10¹¹).
pub const MAX_PERIODS: usize = 100_000_000;

/// The records [`ClosedLoop::run_to_end`] reserves up front at most (more grow as needed).
const RESERVE_RECORDS: usize = 1 << 16;

/// How many periods a run of `duration` seconds at period `h` flies: ⌊d/h⌋, with d/h within
/// 1e-9 of an integer counted as that integer (2.3 s at 0.1 s is 23 periods, although
/// 2.3 / 0.1 = 22.999999999999996 in floating point). The one count of the crate:
/// [`ClosedLoop::steps`] and [`crate::Scenario::steps`] both are this.
pub fn period_count(duration: f64, h: f64) -> usize {
    let q = duration / h;
    if q.is_finite() && q >= 0.0 {
        (q + 1e-9).floor() as usize
    } else {
        0
    }
}

/// A caught panic's message (`&str` or `String` payloads), or "no message".
pub fn panic_text(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "no message".to_owned())
}

/// What the law knows, for the estimator: its prediction and the acceleration of its input.
fn knowledge<L: ControlLaw + ?Sized>(law: &L) -> Knowledge {
    Knowledge {
        prediction: law.predicted_state(),
        input_acceleration: law.last_input_acceleration(),
    }
}

/// A closed loop ready to fly: plant `V`, law `L`, reference `R` — each owned or borrowed
/// (`&vehicle`, `&mut law`, `&path` are a model, a law and a path too). Built once by
/// [`ClosedLoop::new`]; [`ClosedLoop::step`] flies one period, [`ClosedLoop::run`] to the end.
pub struct ClosedLoop<V: VehicleModel, L: ControlLaw, R: ReferencePath> {
    plant: Plant<V, Constant, Constant>,
    health: vehicle_dynamics::thrusters::Thrusts,
    law: L,
    reference: R,
    settings: LoopSettings,
    h: f64,
    steps: usize,
    n: usize,
    x: State,
    lead: f64,
    k_p: Matrix6,
    earth_current: Vector6,
    sensors: Option<SensorSuite>,
    filter: Option<Filter>,
    noise_rng: Option<ChaCha8Rng>,
    bank: Option<ThrusterBank>,
    lagged: bool,
    warm: SamplerWarm,
    in_flight: InFlight,
    pieces: Vec<(f64, f64, Vector6)>,
    jitter_rng: ChaCha8Rng,
    pending: Option<(f64, StopReason)>,
    end: Option<Stop>,
}

impl<V: VehicleModel, L: ControlLaw, R: ReferencePath> core::fmt::Debug for ClosedLoop<V, L, R> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("ClosedLoop")
            .field("h", &self.h)
            .field("n", &self.n)
            .field("steps", &self.steps)
            .field("state", &self.x)
            .finish_non_exhaustive()
    }
}

impl<V: VehicleModel, L: ControlLaw, R: ReferencePath> ClosedLoop<V, L, R> {
    /// The loop of `law` flying `vehicle` along `reference`, set up by `settings`, at the law's
    /// period h.
    ///
    /// # Errors
    /// A setting out of range (named, with its value): h, the duration, the initial state,
    /// the limits, the timing, the sensors or the estimator.
    pub fn new(
        vehicle: V,
        law: L,
        reference: R,
        settings: LoopSettings,
    ) -> Result<Self, LoopError> {
        let h = law.period();
        if !(h.is_finite() && h > 0.0) {
            return Err(invalid(
                "period",
                format!("must be finite and > 0, got {h}"),
            ));
        }
        let duration = settings.duration.unwrap_or(reference.duration());
        check_settings(&settings, h, duration)?;
        let steps = check_run(&vehicle, duration, h)?;
        let in_flight = settings.timing.in_flight_capacity(h);
        let filter = settings
            .estimator
            .as_ref()
            .map(|e| Filter::new(e, h))
            .transpose()?;
        let plant = Plant::with_disturbances(
            vehicle,
            Constant(Vector6::zeros()),
            Constant(settings.current),
        )
        .with_earth_current(settings.earth_current);
        let e = settings.earth_current;
        let earth_current = Vector6::new(e[0], e[1], e[2], 0.0, 0.0, 0.0);
        let r0 = reference.at(0.0);
        let x = State::new(
            Eta::from_vector(r0.eta.as_vector() + settings.initial_offset),
            Nu::from_vector(settings.initial_velocity),
        );
        let k_p = law
            .velocity_error_gain()
            .unwrap_or(settings.velocity_error_gain);
        let lead = law.reference_lead();
        let bank = settings
            .actuation
            .as_ref()
            .map(|a| ThrusterBank::new(a.layout.clone()));
        let lagged = settings
            .actuation
            .as_ref()
            .is_some_and(|a| a.layout.lag().iter().any(|l| *l > 0.0));
        Ok(Self {
            plant,
            health: vehicle_dynamics::thrusters::Thrusts::repeat(1.0),
            reference,
            h,
            steps,
            n: 0,
            x,
            lead,
            k_p,
            earth_current,
            sensors: settings.sensors.as_ref().map(|s| SensorSuite::new(s, h)),
            filter,
            noise_rng: settings
                .noise
                .as_ref()
                .map(|n| ChaCha8Rng::seed_from_u64(n.seed)),
            bank,
            lagged,
            // Period after period: the last step size and f at the end point carried over,
            // steps cut at the zero crossings of ν (`ExactSampler::advance_warm`).
            warm: SamplerWarm::with_damping_kinks(),
            in_flight: InFlight::new(in_flight),
            pieces: Vec::with_capacity(in_flight + 1),
            jitter_rng: ChaCha8Rng::seed_from_u64(settings.timing.seed),
            pending: None,
            end: None,
            law,
            settings,
        })
    }

    /// The sampling period h (the law's).
    pub fn period(&self) -> f64 {
        self.h
    }
    /// How many periods a complete run flies.
    pub fn steps(&self) -> usize {
        self.steps
    }
    /// Periods flown so far.
    pub fn periods_flown(&self) -> usize {
        self.n
    }
    /// The plant's true state now (at t_n).
    pub fn state(&self) -> &State {
        &self.x
    }
    /// The law (e.g. to read its adaptive state between periods).
    pub fn law(&self) -> &L {
        &self.law
    }
    /// The settings the loop was built with.
    pub fn settings(&self) -> &LoopSettings {
        &self.settings
    }
    /// How the run ended, once [`ClosedLoop::step`] has said so (`None` while it flies).
    pub fn stopped(&self) -> Option<&Stop> {
        self.end.as_ref()
    }

    /// The law, to change between periods (a gain schedule, a re-arm): the next
    /// [`ClosedLoop::step`] calls it as it is then.
    pub fn law_mut(&mut self) -> &mut L {
        &mut self.law
    }

    /// Between periods: the water current from the next period on — ν_c in the body frame, as
    /// in (2), and V_c fixed in the earth frame (NED) — the plant's state kept (a current
    /// switched on, a step, a ramp sampled period by period). The law is told nothing.
    ///
    /// # Errors
    /// A non-finite component, named.
    pub fn set_current(&mut self, body: Vector6, earth: Vector3) -> Result<(), LoopError> {
        check_finite("current", body.as_slice())?;
        check_finite("earth_current", earth.as_slice())?;
        self.plant.nu_c = Constant(body);
        self.plant.earth_current = earth;
        self.earth_current = Vector6::new(earth[0], earth[1], earth[2], 0.0, 0.0, 0.0);
        self.settings.current = body;
        self.settings.earth_current = earth;
        self.world_changed();
        Ok(())
    }

    /// Between periods: a disturbance force τ_c in the body frame (N, N m), added to the
    /// applied τ from the next period on (eq 1's τ_c: a tether's pull, a payload's weight off
    /// the centre). Zero until set. The law is told nothing.
    ///
    /// # Errors
    /// A non-finite component, named.
    pub fn set_disturbance(&mut self, force: Vector6) -> Result<(), LoopError> {
        check_finite("disturbance", force.as_slice())?;
        self.plant.tau_c = Constant(force);
        self.world_changed();
        Ok(())
    }

    /// Between periods: another vehicle model from the next period on (a payload picked up or
    /// dropped, ballast changed: mass, weight, buoyancy, centre of gravity), the state kept.
    /// The law is told nothing: it keeps the M it was built with.
    ///
    /// # Errors
    /// A model whose M·M⁻¹ is not the identity.
    pub fn set_vehicle(&mut self, vehicle: V) -> Result<(), LoopError> {
        check_mass_inverse(&vehicle)?;
        self.plant.vehicle = vehicle;
        self.world_changed();
        Ok(())
    }

    /// Between periods: each thruster's health from the next period on, the fraction of its
    /// thrust it still produces (1 healthy, 0 failed, between: a fouled propeller). The
    /// allocator is told nothing: it still counts on every thruster.
    ///
    /// # Errors
    /// A loop without thrusters, a count other than the layout's, a value outside [0, 1].
    pub fn set_thruster_health(&mut self, health: &[f64]) -> Result<(), LoopError> {
        let Some(act) = self.settings.actuation.as_ref() else {
            return Err(invalid(
                "thruster_health",
                "the loop has no thrusters (LoopSettings::with_actuation)",
            ));
        };
        if health.len() != act.layout.len() {
            return Err(invalid(
                "thruster_health",
                format!("{} values for {} thrusters", health.len(), act.layout.len()),
            ));
        }
        if let Some((i, v)) = health
            .iter()
            .enumerate()
            .find(|(_, v)| !(0.0..=1.0).contains(*v))
        {
            return Err(invalid(
                format!("thruster_health[{i}]"),
                format!("must lie in [0, 1], got {v}"),
            ));
        }
        for (k, v) in health.iter().enumerate() {
            self.health[k] = *v;
        }
        self.world_changed();
        Ok(())
    }

    /// The plant's right-hand side changed: the sampler's warm start (f at the last end point)
    /// no longer holds.
    fn world_changed(&mut self) {
        self.warm = SamplerWarm::with_damping_kinks();
    }

    fn finish(&mut self, stop: Stop) -> Stop {
        self.end = Some(stop.clone());
        stop
    }

    /// Flies one sampling period [t_n, t_{n+1}): sensors → estimator → law → timing → allocator
    /// and thrusters → plant. `Err` is how the run ended — [`Stop::Completed`] after the last
    /// period, [`Stop::Failed`] with its typed cause — and every later call returns the same.
    /// Never panics: a panic of the law, the plant or the allocator during the period is caught
    /// and ends the run as [`StopReason::Panicked`] at the period's t_n.
    ///
    /// # Errors
    /// The end of the run, as above.
    pub fn step(&mut self) -> Result<Period, Stop> {
        if let Some(stop) = &self.end {
            return Err(stop.clone());
        }
        if let Some((t, cause)) = self.pending.take() {
            return Err(self.finish(Stop::Failed { t, cause }));
        }
        if self.n >= self.steps {
            return Err(self.finish(Stop::Completed));
        }
        let t = self.n as f64 * self.h;
        // The loop's state is not used again after a panic (the run ends here), so no broken
        // invariant can be observed.
        let flown = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.period_at(t)));
        match flown {
            Ok(Ok((record, actuation, pending))) => {
                self.n += 1;
                self.pending = pending.map(|r| (t, r));
                Ok(Period { record, actuation })
            }
            Ok(Err(cause)) => Err(self.finish(Stop::Failed { t, cause })),
            Err(panic) => Err(self.finish(Stop::Failed {
                t,
                cause: StopReason::Panicked {
                    message: panic_text(&*panic),
                },
            })),
        }
    }

    /// Checks, measures and commands at t; then advances the plant. A failure after the record
    /// exists is returned beside it (the run then stops at the next [`ClosedLoop::step`]).
    #[allow(clippy::type_complexity)]
    fn period_at(
        &mut self,
        t: f64,
    ) -> Result<(Record, Option<ActuationRecord>, Option<StopReason>), StopReason> {
        let h = self.h;
        let x = self.x;
        let now = self.reference.at(t);
        let next = self.reference.at(t + h);
        for (at, p) in [(t, &now), (t + h, &next)] {
            if !(p.eta.as_vector().iter().all(|v| v.is_finite())
                && p.eta_dot.iter().all(|v| v.is_finite()))
            {
                return Err(StopReason::NonFiniteReference { t: at });
            }
        }
        let eta_tilde = self.check_limits(&x, &now)?;
        let j_inv = j_inverse(&x.eta)?;
        let measurement = self.measure(t, &x, &j_inv)?;
        let (law_now, law_next) = if self.lead == 0.0 {
            (now, next)
        } else {
            (
                self.reference.at(t + self.lead),
                self.reference.at(t + self.lead + h),
            )
        };
        let out = self.law.step(t, &measurement, &law_now, &law_next)?;
        if !out.tau.as_vector().iter().all(|v| v.is_finite()) {
            return Err(StopReason::NonFiniteCommand {
                tau: (*out.tau.as_vector()).into(),
            });
        }
        let record = record_of(t, &x, &now, &j_inv, &eta_tilde, &self.k_p, &out);
        // The pieces of constant command over the period: one, [0, h) with τ_n, without delay.
        let arrival = self.arrival();
        self.in_flight
            .pieces(*out.tau.as_vector(), arrival, h, &mut self.pieces);
        let (advanced, actuation) = if self.settings.actuation.is_some() {
            match self.advance_through_thrusters(t, &x, out.tau.as_vector()) {
                Ok(a) => a,
                Err(reason) => return Ok((record, None, Some(reason))),
            }
        } else {
            match self.advance_ideal(t, &x) {
                Ok(a) => (a, None),
                Err(reason) => return Ok((record, None, Some(reason))),
            }
        };
        match advanced {
            Ok(x) => {
                self.x = x;
                Ok((record, actuation, None))
            }
            Err(e) => Ok((record, actuation, Some(StopReason::Plant(e)))),
        }
    }

    /// The state is finite and within the divergence limits; returns η̃ = η − η_r.
    fn check_limits(&self, x: &State, now: &ReferencePoint) -> Result<Vector6, StopReason> {
        if !x.is_finite() {
            return Err(StopReason::NonFinite);
        }
        let eta_tilde = x.eta.as_vector() - now.eta.as_vector();
        let limits = &self.settings.limits;
        if eta_tilde.norm() > limits.max_path_error {
            return Err(StopReason::PathError {
                value: eta_tilde.norm(),
                limit: limits.max_path_error,
            });
        }
        let speed = x.nu.as_vector().norm();
        if speed > limits.max_speed {
            return Err(StopReason::Speed {
                value: speed,
                limit: limits.max_speed,
            });
        }
        Ok(eta_tilde)
    }

    /// When τ_n starts acting, after t_n: the input delay plus this period's jitter (drawn).
    fn arrival(&mut self) -> f64 {
        let timing = &self.settings.timing;
        if timing.is_none() {
            0.0
        } else {
            let u: f64 = self.jitter_rng.random();
            timing.input_delay + timing.jitter * u
        }
    }

    /// Stages 1–2: what the law is given at t.
    fn measure(&mut self, t: f64, x: &State, j_inv: &Matrix6) -> Result<Measurement, StopReason> {
        // What the sensors see: with an earth-fixed current the velocity sensors (a DVL in
        // bottom lock) measure the velocity over ground, ν + R(η)ᵀV_c = ν + [J⁻¹(η)[V_c; 0]]₁…₃.
        let seen = seen_by_sensors(x, j_inv, &self.earth_current);
        let mut measurement = Measurement {
            eta: seen.eta,
            nu: seen.nu,
        };
        if let (Some(noise), Some(rng)) = (&self.settings.noise, self.noise_rng.as_mut()) {
            let mut e = *seen.eta.as_vector();
            let mut v = *seen.nu.as_vector();
            for i in 0..6 {
                let a: f64 = rng.sample(StandardNormal);
                let b: f64 = rng.sample(StandardNormal);
                e[i] += noise.eta_sigma[i] * a;
                v[i] += noise.nu_sigma[i] * b;
            }
            measurement = Measurement {
                eta: Eta::from_vector(e),
                nu: Nu::from_vector(v),
            };
        }
        let mut reading = None;
        if let Some(s) = self.sensors.as_mut() {
            let r = s.read(t, &seen);
            measurement = Measurement {
                eta: r.eta,
                nu: r.nu,
            };
            reading = Some(r);
        }
        if let Some(f) = self.filter.as_mut() {
            let r = reading.unwrap_or(Reading::all_fresh(measurement.eta, measurement.nu));
            measurement = f.estimate(&r, &knowledge(&self.law))?;
        }
        Ok(measurement)
    }

    /// Stage 6 with ideal actuation: each piece of constant command integrated in turn (the
    /// sensors sampled at their own instants inside it).
    fn advance_ideal(
        &mut self,
        t: f64,
        x: &State,
    ) -> Result<Result<State, ab_sampled::SampledError>, StopReason> {
        let sampler = &self.settings.sampler;
        let plant = &self.plant;
        let mut y = Ok(*x);
        for &(a, b, tau) in &self.pieces {
            let Ok(xs) = y else { break };
            if let Some(suite) = self.sensors.as_mut() {
                let probe =
                    |dt: f64| sampler.advance(plant, t + a, &xs, &Tau::from_vector(tau), dt);
                capture_inside(suite, (t, a, b, self.h), &xs, probe, &self.earth_current)?;
            }
            y = sampler.advance_warm(
                plant,
                t + a,
                &xs,
                &Tau::from_vector(tau),
                b - a,
                &mut self.warm,
            );
        }
        Ok(y)
    }

    /// Stages 5–6: controller → (delay) → allocator → thrusters (deadband, limits, lag) → plant;
    /// the law told what was applied.
    #[allow(clippy::type_complexity)]
    fn advance_through_thrusters(
        &mut self,
        t: f64,
        x: &State,
        commanded: &Vector6,
    ) -> Result<
        (
            Result<State, ab_sampled::SampledError>,
            Option<ActuationRecord>,
        ),
        StopReason,
    > {
        let (Some(act), Some(bank)) = (self.settings.actuation.as_ref(), self.bank.as_mut()) else {
            // Only called with thrusters (`period_at`): both exist together.
            return Ok((Ok(*x), None));
        };
        let h = self.h;
        let sampler = &self.settings.sampler;
        let plant = &self.plant;
        let lagged = self.lagged;
        let mut y = Ok(*x);
        let mut means = PeriodMeans::default();
        for &(a, b, tau) in &self.pieces {
            let Ok(xs) = y else { break };
            let dt = b - a;
            let alloc = act.allocator.allocate(&act.layout, &tau);
            let command = if act.lag_compensation {
                bank.lag_compensated(&alloc.thrust, dt)
            } else {
                alloc.thrust
            };
            let period = bank.period(&command, dt);
            // What the thrusters produce: their thrust times their health (1 unless set).
            let produced = period.mean.component_mul(&self.health);
            let applied = act.layout.wrench(&produced);
            means.add(dt / h, &applied, &produced, &alloc);
            let piece = Piece {
                t: t + a,
                layout: &act.layout,
                period: &period,
                health: &self.health,
                applied: &applied,
                lagged,
            };
            if let Some(suite) = self.sensors.as_mut() {
                let probe = |dt: f64| piece.advance(sampler, plant, &xs, dt, None);
                capture_inside(suite, (t, a, b, h), &xs, probe, &self.earth_current)?;
            }
            y = piece.advance(sampler, plant, &xs, dt, Some(&mut self.warm));
        }
        let told = match act.feedback {
            Feedback::Measured => Some(means.applied),
            Feedback::Allocated => Some(means.achieved),
            Feedback::NotTold => None,
        };
        if let Some(w) = told {
            self.law.report_applied(&Tau::from_vector(w))?;
        }
        let record = ActuationRecord {
            t,
            commanded: (*commanded).into(),
            allocated: means.achieved.into(),
            applied: means.applied.into(),
            thrust: means.thrust,
            at_limit: means.at_limit,
        };
        Ok((y, Some(record)))
    }

    /// Flies to the end (or until an observer breaks), telling `observer` every period (several:
    /// `&mut (&mut a, &mut b)`). Returns how the run ended.
    pub fn run(&mut self, observer: &mut dyn Observer) -> Stop {
        loop {
            match self.step() {
                Ok(Period { record, actuation }) => {
                    if observer
                        .period(self.n - 1, self.steps, &record, actuation.as_ref())
                        .is_break()
                    {
                        return self.finish(Stop::Interrupted {
                            t: record.t + self.h,
                        });
                    }
                }
                Err(stop) => return stop,
            }
        }
    }

    /// Flies to the end and keeps every record.
    pub fn run_to_end(mut self) -> RunResult {
        // Reserved up to a bound: a long run grows its vectors instead of asking for all of its
        // memory at once.
        let reserve = self.steps.min(RESERVE_RECORDS);
        let mut collect = Collect {
            records: Vec::with_capacity(reserve),
            actuation: Vec::with_capacity(if self.settings.actuation.is_some() {
                reserve
            } else {
                0
            }),
        };
        let outcome = self.run(&mut collect);
        RunResult {
            records: collect.records,
            outcome,
            h: self.h,
            actuation: collect.actuation,
            thrusters: self
                .settings
                .actuation
                .as_ref()
                .map_or(0, |a| a.layout.len()),
        }
    }
}

/// Every component of `field` finite, or the first that is not, named.
fn check_finite(field: &str, v: &[f64]) -> Result<(), LoopError> {
    match v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        Some((i, x)) => Err(invalid(format!("{field}[{i}]"), format!("not finite: {x}"))),
        None => Ok(()),
    }
}

/// The run's period count, refused beyond [`MAX_PERIODS`]; and the model's M and M⁻¹ inverses
/// of each other (a model whose M⁻¹ is wrong — zero, say — would fly a vehicle that never
/// moves to a "completed" run).
fn check_run<V: VehicleModel>(vehicle: &V, duration: f64, h: f64) -> Result<usize, LoopError> {
    let steps = period_count(duration, h);
    if steps > MAX_PERIODS {
        return Err(invalid(
            "duration",
            format!(
                "{duration} s at h = {h} s is {:.3e} periods, more than {MAX_PERIODS:.0e} (a longer period, or a shorter run)",
                duration / h
            ),
        ));
    }
    check_mass_inverse(vehicle)?;
    Ok(steps)
}

/// The model's M and M⁻¹ inverses of each other.
fn check_mass_inverse<V: VehicleModel>(vehicle: &V) -> Result<(), LoopError> {
    let off = (vehicle.mass_matrix() * vehicle.inverse_mass_matrix() - Matrix6::identity()).amax();
    if off.is_nan() || off >= 1e-6 {
        return Err(invalid(
            "vehicle",
            format!("the model's M·M⁻¹ is not the identity: max |M·M⁻¹ − I| = {off:.3e}"),
        ));
    }
    Ok(())
}

/// Every setting of a loop at the law's period `h` and the run's `duration`: finite, in range,
/// the delay within [`MAX_LOOP_DELAY_PERIODS`], the sensors valid.
fn check_settings(settings: &LoopSettings, h: f64, duration: f64) -> Result<(), LoopError> {
    if !(duration.is_finite() && duration >= 0.0) {
        return Err(invalid(
            "duration",
            format!("must be finite and ≥ 0, got {duration}"),
        ));
    }
    for (field, v) in [
        ("initial_offset", settings.initial_offset.as_slice()),
        ("initial_velocity", settings.initial_velocity.as_slice()),
        ("current", settings.current.as_slice()),
        ("earth_current", settings.earth_current.as_slice()),
    ] {
        check_finite(field, v)?;
    }
    for (field, v) in [
        ("limits.max_path_error", settings.limits.max_path_error),
        ("limits.max_speed", settings.limits.max_speed),
    ] {
        if v.is_nan() || v <= 0.0 {
            return Err(invalid(field, format!("must be > 0, got {v}")));
        }
    }
    let timing = &settings.timing;
    timing
        .check_values()
        .map_err(|(field, problem)| invalid(field, problem))?;
    let periods = (timing.input_delay + timing.jitter) / h;
    if periods > MAX_LOOP_DELAY_PERIODS {
        return Err(invalid(
            "timing.input_delay",
            format!(
                "input_delay + jitter = {} s is {periods:.0} periods of the law's h = {h} s; at most {MAX_LOOP_DELAY_PERIODS} are allowed",
                timing.input_delay + timing.jitter
            ),
        ));
    }
    if let Some(s) = &settings.sensors {
        s.validate(h)
            .map_err(|(field, problem)| invalid(field, problem))?;
    }
    Ok(())
}

/// What the sensors see of the state x: with an earth-fixed current the velocity sensors (a DVL in
/// bottom lock) measure the velocity over ground, ν + R(η)ᵀV_c = ν + [J⁻¹(η)[V_c; 0]]₁…₃.
fn seen_by_sensors(x: &State, j_inv: &Matrix6, earth_current: &Vector6) -> State {
    if *earth_current == Vector6::zeros() {
        *x
    } else {
        State::new(
            x.eta,
            Nu::from_vector(x.nu.as_vector() + j_inv * earth_current),
        )
    }
}

/// The sensors' samples at their own instants inside the piece [t + a, t + b) of the period
/// [t, t + h) (the control instants are [`SensorSuite::read`]'s): the state at each, from the
/// piece's start `xs` by `probe(dt)` — the plant integrated dt further with the piece's input.
fn capture_inside(
    suite: &mut SensorSuite,
    (t, a, b, h): (f64, f64, f64, f64),
    xs: &State,
    probe: impl Fn(f64) -> Result<State, ab_sampled::SampledError>,
    earth_current: &Vector6,
) -> Result<(), StopReason> {
    // The grid instants t and t + h belong to the readings.
    let from = if a == 0.0 { t + 1e-9 } else { t + a };
    let to = if b >= h { t + h - 1e-9 } else { t + b };
    while let Some(s) = suite.pending_sample(from, to) {
        let dt = s - (t + a);
        let x = if dt > 0.0 {
            probe(dt).map_err(StopReason::Plant)?
        } else {
            *xs
        };
        let j_inv = j_inverse(&x.eta).map_err(StopReason::SensorInstant)?;
        suite.capture(s, &seen_by_sensors(&x, &j_inv, earth_current));
    }
    Ok(())
}

/// Flies `law` on `vehicle` along `reference` to the end: [`ClosedLoop::new`] then
/// [`ClosedLoop::run_to_end`].
///
/// # Errors
/// As [`ClosedLoop::new`].
pub fn fly<V: VehicleModel, L: ControlLaw + ?Sized, R: ReferencePath + ?Sized>(
    vehicle: &V,
    law: &mut L,
    reference: &R,
    settings: LoopSettings,
) -> Result<RunResult, LoopError> {
    Ok(ClosedLoop::new(vehicle, law, reference, settings)?.run_to_end())
}

/// Flies the speed-gradient controller of `config`, knowing only `mass`, on `vehicle`.
///
/// # Errors
/// The configuration (as `Controller::new`) or the settings (as [`ClosedLoop::new`]).
pub fn fly_controller<V: VehicleModel, R: ReferencePath + ?Sized>(
    vehicle: &V,
    config: &ControllerConfig,
    mass: &Matrix6,
    reference: &R,
    settings: LoopSettings,
) -> Result<RunResult, FlyError> {
    let mut law = SgLaw::new(Controller::new(config, mass)?);
    Ok(fly(vehicle, &mut law, reference, settings)?)
}

/// Why [`fly_controller`] could not start.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FlyError {
    /// The controller's configuration.
    #[error(transparent)]
    Config(#[from] sg_adaptive::ConfigError),
    /// The loop's settings.
    #[error(transparent)]
    Loop(#[from] LoopError),
}

/// The period means of what the thrusters did, over its pieces of constant command.
#[derive(Default)]
struct PeriodMeans {
    applied: Vector6,
    thrust: [f64; MAX_THRUSTERS],
    achieved: Vector6,
    at_limit: u32,
}

impl PeriodMeans {
    /// A piece of weight `w` (its share of the period).
    fn add(
        &mut self,
        w: f64,
        applied: &Vector6,
        thrust: &vehicle_dynamics::thrusters::Thrusts,
        alloc: &vehicle_dynamics::thrusters::Allocation,
    ) {
        self.applied += w * applied;
        for (m, f) in self.thrust.iter_mut().zip(thrust.iter()) {
            *m += w * f;
        }
        self.achieved += w * alloc.achieved;
        self.at_limit |= alloc.at_limit;
    }
}

/// One piece of constant command through the thrusters, from `t`: with lag, the wrench of the
/// thrusts' exponential approach; without, the piece's constant applied wrench.
struct Piece<'p> {
    t: f64,
    layout: &'p vehicle_dynamics::thrusters::ThrusterLayout,
    period: &'p vehicle_dynamics::thrusters::PeriodThrust,
    health: &'p vehicle_dynamics::thrusters::Thrusts,
    applied: &'p Vector6,
    lagged: bool,
}

impl Piece<'_> {
    /// The plant `dt` into the piece (warm-started when `warm` is given and there is no lag).
    fn advance<V: VehicleModel>(
        &self,
        sampler: &ExactSampler,
        plant: &Plant<V, Constant, Constant>,
        xs: &State,
        dt: f64,
        warm: Option<&mut SamplerWarm>,
    ) -> Result<State, ab_sampled::SampledError> {
        let ts = self.t;
        if self.lagged {
            let (layout, period, health) = (self.layout, self.period, self.health);
            sampler.advance_with_input(
                plant,
                ts,
                xs,
                |s| Tau::from_vector(layout.wrench(&period.at(s - ts).component_mul(health))),
                dt,
            )
        } else if let Some(warm) = warm {
            sampler.advance_warm(plant, ts, xs, &Tau::from_vector(*self.applied), dt, warm)
        } else {
            sampler.advance(plant, ts, xs, &Tau::from_vector(*self.applied), dt)
        }
    }
}

/// The record of period n: the state, the reference, τ and the errors of (13)–(15) with the
/// loop's K_p (ṽ = ν − J⁻¹(η̇_r − K_p η̃), Q = ‖η̃‖² + ‖ṽ‖²).
fn record_of(
    t: f64,
    x: &State,
    now: &ReferencePoint,
    j_inv: &Matrix6,
    eta_tilde: &Vector6,
    k_p: &Matrix6,
    out: &crate::law::LawOutput,
) -> Record {
    let v_tilde = x.nu.as_vector() - j_inv * (now.eta_dot - k_p * eta_tilde);
    Record {
        t,
        eta: (*x.eta.as_vector()).into(),
        eta_r: (*now.eta.as_vector()).into(),
        nu: (*x.nu.as_vector()).into(),
        nu_r: (j_inv * now.eta_dot).into(),
        tau: (*out.tau.as_vector()).into(),
        eta_err: eta_tilde.norm(),
        v_err: v_tilde.norm(),
        q: eta_tilde.norm_squared() + v_tilde.norm_squared(),
        branch: out.branch,
        discriminant_is_noise: out.discriminant_is_noise,
        saturated: out.saturated,
        u_norm: out.u_norm,
        ref_speed: now.eta_dot.fixed_rows::<3>(0).norm(),
    }
}
