//! The closed loop: the exact sampled plant under a digital control law, with optional measurement
//! noise, divergence detection and per-sample records.

use crate::scenario::{EstimatorSpec, Feedback, Scenario, ScenarioSpec, estimator_config};
use crate::sensors::SensorSuite;
use ab_sampled::{ExactSampler, SamplerWarm};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use serde::Serialize;
use sg_adaptive::{Branch, Controller, ControllerConfig, Measurement, ReferencePoint};
use state_estimation::{EstimatorError, Filter, Knowledge, Reading};
use vehicle_dynamics::thrusters::{Allocator, MAX_THRUSTERS, ThrusterBank};
use vehicle_dynamics::{Constant, Zero};
use vehicle_dynamics::{Eta, Matrix6, Nu, Plant, State, Tau, Vector6, VehicleModel, j_inverse};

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
    /// ṽ and Q are computed with it. `None` (a law without (14), e.g. a PID): the scenario's K_p.
    fn velocity_error_gain(&self) -> Option<Matrix6> {
        None
    }
    /// Computes τ_n from the measurement and the reference at t_n and t_{n+1}.
    ///
    /// # Errors
    /// A human-readable cause.
    fn step(
        &mut self,
        t: f64,
        m: &Measurement,
        now: &ReferencePoint,
        next: &ReferencePoint,
    ) -> Result<LawOutput, String>;
    /// Told, after [`ControlLaw::step`], the wrench the actuators really produced over the
    /// period (scenarios with `actuators` and feedback). The default ignores it (a law without an
    /// internal model, e.g. a PID).
    ///
    /// # Errors
    /// A human-readable cause.
    fn report_applied(&mut self, applied: &Tau) -> Result<(), String> {
        let _ = applied;
        Ok(())
    }
    /// The law's own prediction of (η, ν) at the next sampling instant, for a model-based
    /// estimator (`sg_adaptive::estimation::EstimatorKind::Model`). Default: none.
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

/// The most commands in flight at once (the input delay is bounded by
/// [`crate::scenario::MAX_INPUT_DELAY_PERIODS`]).
const MAX_IN_FLIGHT: usize = 16;

/// The commands in flight: (arrival offset from the start of the current period, τ), oldest
/// first, in a buffer allocated once.
struct InFlight {
    queue: Vec<(f64, Vector6)>,
    active: Vector6,
}

impl InFlight {
    fn new() -> Self {
        Self {
            queue: Vec::with_capacity(MAX_IN_FLIGHT),
            active: Vector6::zeros(),
        }
    }

    /// The pieces of constant input over [0, h) of the period that starts now, after `tau`
    /// was sent with arrival offset `arrival` (≥ the previous arrival); `out` gets
    /// (start, end, τ) with exact 0 and h at the ends.
    fn pieces(&mut self, tau: Vector6, arrival: f64, h: f64, out: &mut Vec<(f64, f64, Vector6)>) {
        out.clear();
        let last = self.queue.last().map_or(0.0, |(a, _)| *a);
        if self.queue.len() < MAX_IN_FLIGHT {
            self.queue.push((arrival.max(last), tau));
        }
        let mut start = 0.0;
        while let Some(&(a, t)) = self.queue.first() {
            if a >= h {
                break;
            }
            if a > start {
                out.push((start, a, self.active));
                start = a;
            }
            self.active = t;
            self.queue.remove(0);
        }
        out.push((start, h, self.active));
        for (a, _) in &mut self.queue {
            *a -= h;
        }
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
    ) -> Result<LawOutput, String> {
        if !self.diagnostics {
            let o = self
                .controller
                .step_lean(m, now, next)
                .map_err(|e| e.to_string())?;
            return Ok(LawOutput {
                tau: o.tau,
                branch: Some(o.branch),
                discriminant_is_noise: false,
                saturated: o.saturated,
                u_norm: f64::NAN,
            });
        }
        let o = self
            .controller
            .step(m, now, next)
            .map_err(|e| e.to_string())?;
        Ok(LawOutput {
            tau: o.tau,
            branch: Some(o.diagnostics.branch),
            discriminant_is_noise: o.diagnostics.discriminant_is_noise,
            saturated: o.diagnostics.saturated,
            u_norm: o.diagnostics.u_norm,
        })
    }
    fn report_applied(&mut self, applied: &Tau) -> Result<(), String> {
        self.controller
            .report_applied(applied)
            .map_err(|e| e.to_string())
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
    /// ‖ṽ‖ of (14), true state, with the K_p the law used ([`ControlLaw::velocity_error_gain`]).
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

/// What the thrusters did in one period (scenarios with `actuators`).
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

/// The estimator of a scenario's `estimator` (`state_estimation::Filter`, any kind), fed with
/// what the law knows.
#[derive(Clone, Debug)]
pub struct FrontEnd(Filter);

impl FrontEnd {
    /// The front-end of `e` in the scenario `spec` (its sensors' σ and the defaults filled in by
    /// [`estimator_config`]) at period `h`.
    ///
    /// # Errors
    /// An invalid σ or period.
    pub fn new(spec: &ScenarioSpec, e: &EstimatorSpec, h: f64) -> Result<Self, EstimatorError> {
        Filter::new(&estimator_config(spec, e), h).map(Self)
    }

    /// One period: the reading into the estimate the law is given, with what the law knows (its
    /// prediction, or the acceleration of the force it applied).
    ///
    /// # Errors
    /// As the estimator's.
    pub fn estimate(
        &mut self,
        reading: &Reading,
        law: &dyn ControlLaw,
    ) -> Result<Measurement, EstimatorError> {
        let known = Knowledge {
            prediction: law.predicted_state(),
            input_acceleration: law.last_input_acceleration(),
        };
        self.0.estimate(reading, &known)
    }
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Outcome {
    /// The whole path was flown.
    Completed,
    /// The run was stopped at `t` for `cause`.
    Diverged {
        /// When (s).
        t: f64,
        /// Why.
        cause: String,
    },
}

/// A finished run.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// Every sample up to the end (or the divergence).
    pub records: Vec<Record>,
    /// How it ended.
    pub outcome: Outcome,
    /// The sampling period.
    pub h: f64,
    /// One entry per record when the scenario has `actuators`; empty for ideal actuation.
    pub actuation: Vec<ActuationRecord>,
    /// How many thrusters (0 for ideal actuation).
    pub thrusters: usize,
}

/// Options of a run that are not part of the scenario.
#[derive(Clone, Copy, Debug, Default)]
pub struct RunOptions {
    /// Stop after this time instead of the path's end.
    pub duration: Option<f64>,
    /// Run the speed-gradient controller without its diagnostics ([`SgLaw::lean`]): the same
    /// trajectory, ‖U‖ not recorded. For sweeps.
    pub lean: bool,
}

thread_local! {
    static LAST_TIME: std::cell::Cell<f64> = const { std::cell::Cell::new(0.0) };
}

/// The last sampling instant [`run_law`] reached on this thread: the time of a run that panicked
/// (the Monte Carlo sweep records it).
pub fn last_time() -> f64 {
    LAST_TIME.with(std::cell::Cell::get)
}

/// Resets [`last_time`].
pub fn set_last_time(t: f64) {
    LAST_TIME.with(|c| c.set(t));
}

/// Runs `law` on the scenario's plant. Never panics on a diverging run: the result says when and
/// why it stopped.
pub fn run_law(scenario: &Scenario, law: &mut dyn ControlLaw, options: RunOptions) -> RunResult {
    let spec = &scenario.spec;
    let h = law.period();
    let current = Constant(spec.current.map_or_else(Vector6::zeros, Vector6::from));
    let v_c = spec.earth_current.map_or_else(
        vehicle_dynamics::Vector3::zeros,
        vehicle_dynamics::Vector3::from,
    );
    let plant = Plant::with_disturbances(&scenario.vehicle, Zero, current).with_earth_current(v_c);
    let earth_current = Vector6::new(v_c[0], v_c[1], v_c[2], 0.0, 0.0, 0.0);
    let mut sensors = spec.sensors.as_ref().map(|s| SensorSuite::new(s, h));
    let mut front_end = match spec
        .estimator
        .as_ref()
        .map(|e| FrontEnd::new(spec, e, h))
        .transpose()
    {
        Ok(f) => f,
        Err(e) => {
            return RunResult {
                records: Vec::new(),
                outcome: Outcome::Diverged {
                    t: 0.0,
                    cause: e.to_string(),
                },
                h,
                actuation: Vec::new(),
                thrusters: 0,
            };
        }
    };
    let sampler: ExactSampler = spec.plant.sampler();
    // Period after period: the last step size and f at the end point carried over, steps cut at
    // the zero crossings of ν (`ExactSampler::advance_warm`).
    let mut warm = SamplerWarm::with_damping_kinks();
    let reference = &scenario.reference;
    let duration = options.duration.unwrap_or(reference.duration());
    let steps = (duration / h + 1e-9).floor() as usize;
    let k_p = law
        .velocity_error_gain()
        .unwrap_or_else(|| spec.controller.k_p.to_matrix(&Matrix6::identity()));
    let r0 = reference.at(0.0);
    let mut x = State::new(
        Eta::from_vector(r0.eta.as_vector() + Vector6::from(spec.initial_offset)),
        Nu::from_vector(Vector6::from(spec.initial_velocity)),
    );
    let mut rng = spec
        .noise
        .as_ref()
        .map(|n| ChaCha8Rng::seed_from_u64(n.seed));
    let mut records = Vec::with_capacity(steps);
    let actuation = scenario.actuation.as_ref();
    let mut bank = actuation.map(|a| ThrusterBank::new(a.layout.clone()));
    let thrusters = actuation.map_or(0, |a| a.layout.len());
    let lagged = actuation.is_some_and(|a| a.layout.lag().iter().any(|l| *l > 0.0));
    let mut thrust_records = Vec::with_capacity(if actuation.is_some() { steps } else { 0 });
    // The loop's timing: commands in flight, the pieces of each period, the jitter's generator.
    let timing = &spec.timing;
    let mut in_flight = InFlight::new();
    let mut pieces: Vec<(f64, f64, Vector6)> = Vec::with_capacity(MAX_IN_FLIGHT + 1);
    let mut jitter_rng = ChaCha8Rng::seed_from_u64(timing.seed);
    let lead = law.reference_lead();
    let diverged =
        |t: f64, cause: String, records: Vec<Record>, actuation: Vec<ActuationRecord>| RunResult {
            records,
            outcome: Outcome::Diverged { t, cause },
            h,
            actuation,
            thrusters,
        };
    for n in 0..steps {
        let t = n as f64 * h;
        set_last_time(t);
        let now = reference.at(t);
        let next = reference.at(t + h);
        if !x.is_finite() {
            return diverged(
                t,
                "the state became non-finite".into(),
                records,
                thrust_records,
            );
        }
        let eta_tilde = x.eta.as_vector() - now.eta.as_vector();
        let speed = x.nu.as_vector().norm();
        if eta_tilde.norm() > spec.limits.max_path_error {
            return diverged(
                t,
                format!(
                    "‖η̃‖ = {:.3e} exceeds the limit {}",
                    eta_tilde.norm(),
                    spec.limits.max_path_error
                ),
                records,
                thrust_records,
            );
        }
        if speed > spec.limits.max_speed {
            return diverged(
                t,
                format!(
                    "‖ν‖ = {speed:.3e} exceeds the limit {}",
                    spec.limits.max_speed
                ),
                records,
                thrust_records,
            );
        }
        let j_inv = match j_inverse(&x.eta) {
            Ok(j) => j,
            Err(e) => return diverged(t, e.to_string(), records, thrust_records),
        };
        // What the sensors see: with an earth-fixed current the velocity sensors (a DVL in
        // bottom lock) measure the velocity over ground, ν + R(η)ᵀV_c = ν + [J⁻¹(η)[V_c; 0]]₁…₃.
        let seen = seen_by_sensors(&x, &j_inv, &earth_current);
        let mut measurement = Measurement {
            eta: seen.eta,
            nu: seen.nu,
        };
        if let (Some(noise), Some(rng)) = (&spec.noise, rng.as_mut()) {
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
        if let Some(s) = sensors.as_mut() {
            let r = s.read(t, &seen);
            measurement = Measurement {
                eta: r.eta,
                nu: r.nu,
            };
            reading = Some(r);
        }
        if let Some(f) = front_end.as_mut() {
            let r = reading.unwrap_or(Reading::all_fresh(measurement.eta, measurement.nu));
            measurement = match f.estimate(&r, &*law) {
                Ok(m) => m,
                Err(e) => return diverged(t, e.to_string(), records, thrust_records),
            };
        }
        let (law_now, law_next) = if lead == 0.0 {
            (now, next)
        } else {
            (reference.at(t + lead), reference.at(t + lead + h))
        };
        let out = match law.step(t, &measurement, &law_now, &law_next) {
            Ok(o) => o,
            Err(cause) => {
                return diverged(t, format!("controller: {cause}"), records, thrust_records);
            }
        };
        let v_tilde = x.nu.as_vector() - j_inv * (now.eta_dot - k_p * eta_tilde);
        records.push(Record {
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
        });
        // The pieces of constant command over the period: one, [0, h) with τ_n, without delay.
        let arrival = if timing.is_none() {
            0.0
        } else {
            let u: f64 = jitter_rng.random();
            timing.input_delay + timing.jitter * u
        };
        in_flight.pieces(*out.tau.as_vector(), arrival, h, &mut pieces);
        let advanced = match (actuation, bank.as_mut()) {
            (Some(act), Some(bank)) => {
                // Controller → (delay) → allocator → thrusters (deadband, limits, lag) → plant.
                let mut y = Ok(x);
                let (mut mean_applied, mut mean_thrust) = (Vector6::zeros(), [0.0; MAX_THRUSTERS]);
                let (mut achieved, mut at_limit) = (Vector6::zeros(), 0u32);
                for &(a, b, tau) in &pieces {
                    let Ok(xs) = y else { break };
                    let dt = b - a;
                    let alloc = act.allocator.allocate(&act.layout, &tau);
                    let command = if act.lag_compensation {
                        bank.lag_compensated(&alloc.thrust, dt)
                    } else {
                        alloc.thrust
                    };
                    let period = bank.period(&command, dt);
                    let applied = act.layout.wrench(&period.mean);
                    let w = dt / h;
                    mean_applied += w * applied;
                    for (m, f) in mean_thrust.iter_mut().zip(period.mean.iter()) {
                        *m += w * f;
                    }
                    achieved += w * alloc.achieved;
                    at_limit |= alloc.at_limit;
                    let ts = t + a;
                    if let Some(suite) = sensors.as_mut() {
                        let layout = &act.layout;
                        let probe = |dt: f64| {
                            if lagged {
                                sampler.advance_with_input(
                                    &plant,
                                    ts,
                                    &xs,
                                    |s| Tau::from_vector(layout.wrench(&period.at(s - ts))),
                                    dt,
                                )
                            } else {
                                sampler.advance(&plant, ts, &xs, &Tau::from_vector(applied), dt)
                            }
                        };
                        if let Err(e) =
                            capture_inside(suite, (t, a, b, h), &xs, probe, &earth_current)
                        {
                            return diverged(t, format!("plant: {e}"), records, thrust_records);
                        }
                    }
                    y = if lagged {
                        let layout = &act.layout;
                        sampler.advance_with_input(
                            &plant,
                            ts,
                            &xs,
                            |s| Tau::from_vector(layout.wrench(&period.at(s - ts))),
                            dt,
                        )
                    } else {
                        sampler.advance_warm(
                            &plant,
                            ts,
                            &xs,
                            &Tau::from_vector(applied),
                            dt,
                            &mut warm,
                        )
                    };
                }
                let told = match act.feedback {
                    Feedback::Measured => Some(mean_applied),
                    Feedback::Allocated => Some(achieved),
                    Feedback::NotTold => None,
                };
                if let Some(w) = told
                    && let Err(cause) = law.report_applied(&Tau::from_vector(w))
                {
                    return diverged(t, format!("controller: {cause}"), records, thrust_records);
                }
                thrust_records.push(ActuationRecord {
                    t,
                    commanded: (*out.tau.as_vector()).into(),
                    allocated: achieved.into(),
                    applied: mean_applied.into(),
                    thrust: mean_thrust,
                    at_limit,
                });
                y
            }
            _ => {
                let mut y = Ok(x);
                for &(a, b, tau) in &pieces {
                    let Ok(xs) = y else { break };
                    if let Some(suite) = sensors.as_mut() {
                        let probe = |dt: f64| {
                            sampler.advance(&plant, t + a, &xs, &Tau::from_vector(tau), dt)
                        };
                        if let Err(e) =
                            capture_inside(suite, (t, a, b, h), &xs, probe, &earth_current)
                        {
                            return diverged(t, format!("plant: {e}"), records, thrust_records);
                        }
                    }
                    y = sampler.advance_warm(
                        &plant,
                        t + a,
                        &xs,
                        &Tau::from_vector(tau),
                        b - a,
                        &mut warm,
                    );
                }
                y
            }
        };
        x = match advanced {
            Ok(x) => x,
            Err(e) => return diverged(t, format!("plant: {e}"), records, thrust_records),
        };
    }
    RunResult {
        records,
        outcome: Outcome::Completed,
        h,
        actuation: thrust_records,
        thrusters,
    }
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
fn capture_inside<E: std::fmt::Display>(
    suite: &mut SensorSuite,
    (t, a, b, h): (f64, f64, f64, f64),
    xs: &State,
    probe: impl Fn(f64) -> Result<State, E>,
    earth_current: &Vector6,
) -> Result<(), String> {
    // The grid instants t and t + h belong to the readings.
    let from = if a == 0.0 { t + 1e-9 } else { t + a };
    let to = if b >= h { t + h - 1e-9 } else { t + b };
    while let Some(s) = suite.pending_sample(from, to) {
        let dt = s - (t + a);
        let x = if dt > 0.0 {
            probe(dt).map_err(|e| e.to_string())?
        } else {
            *xs
        };
        let j_inv = j_inverse(&x.eta).map_err(|e| e.to_string())?;
        suite.capture(s, &seen_by_sensors(&x, &j_inv, earth_current));
    }
    Ok(())
}

/// Runs the scenario's own speed-gradient controller (knowing only the scenario's controller M).
///
/// # Errors
/// Only if the configuration is invalid, which [`Scenario`] validation already excludes.
pub fn run_scenario(
    scenario: &Scenario,
    options: RunOptions,
) -> Result<RunResult, sg_adaptive::ConfigError> {
    run_config(
        scenario,
        &scenario.spec.controller,
        &scenario.controller_mass,
        options,
    )
}

/// Runs the speed-gradient controller with another configuration or M on the scenario's plant.
///
/// # Errors
/// An invalid configuration.
pub fn run_config(
    scenario: &Scenario,
    config: &ControllerConfig,
    mass: &Matrix6,
    options: RunOptions,
) -> Result<RunResult, sg_adaptive::ConfigError> {
    let controller = Controller::new(config, mass)?;
    let mut law = if options.lean {
        SgLaw::lean(controller)
    } else {
        SgLaw::new(controller)
    };
    Ok(run_law(scenario, &mut law, options))
}

/// The plant's M (for the records of a study).
pub fn plant_mass(scenario: &Scenario) -> Matrix6 {
    *scenario.vehicle.mass_matrix()
}
