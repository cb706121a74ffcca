//! The bridge's loop without its sockets: datagrams in ([`Bridge::receive`]), one control
//! period at a time ([`Bridge::tick`]), the override to send and the period's log record out.
//! The binary (`src/main.rs`) only adds a UDP socket, the monotonic clock and the signals, so
//! everything here is tested with hand-made messages and times.
//!
//! One period at `now` (s, monotonic):
//! 1. the state: the newest ATTITUDE with the newest LOCAL_POSITION_NED (or the newest
//!    ODOMETRY, when it is newer), read as η, ν ([`crate::frames`]); each part's age = its
//!    message's age on arrival ([`crate::clock`]) plus the time since it arrived, and each part
//!    brought to the tick along its velocity ([`brought_forward`]); the state's age (for the
//!    failsafes) is the older part's; with [`Settings::dvl_velocity`], when a DVL's
//!    VISION_POSITION_DELTA has arrived within the stale bound (with a confidence above 0), ν's
//!    linear part (u, v, w) is the DVL's ([`crate::frames::dvl_velocity`]) instead of the EKF's
//!    velocity rotated into the body;
//!    with an estimator ([`Bridge::with_estimator`]: any [`state_estimation::Filter`]) the
//!    readings as measured — each channel with its age, fresh when its message is new since the
//!    last period — go through the filter instead, which compares each with its estimate of the
//!    instant it was taken (and may use the controller's prediction or its input's
//!    acceleration: M and U only), and its estimate is the state;
//! 2. the law (any [`ControlLaw`]: the speed-gradient controller [`sg_adaptive::Controller`], given
//!    M and the gains only, or a baseline) on that state and
//!    the mission's reference at t + L and t + L + h (L = its declared lead), t = the time since
//!    the mission started;
//! 3. the failsafes ([`crate::watchdog`]): the controller's command goes out only in the
//!    `Flying` phase, which needs the vehicle armed in MANUAL and a fresh stream; anything else
//!    is neutral (latched) or nothing;
//! 4. the output ([`Output`]): the wrench mode ([`crate::mixer`]: τ → the six pilot inputs) or
//!    the thruster mode ([`crate::thrusters`]: τ → the allocator → eight motor pulses for the
//!    vehicle-side guard), at
//!    the battery voltage the vehicle reports (SYS_STATUS, when fresh and within the T200 table)
//!    or the stated one; its `RC_CHANNELS_OVERRIDE` sent when the command changes and at least
//!    every keep-alive; a dry run computes and logs the same and sends nothing;
//! 5. the wrench the output achieves (the mixer's linear model, or the allocated thrust at the
//!    rounded pulses) reported to the law ([`ControlLaw::report_applied`]): the next
//!    prediction is made from it and the adaptation does not learn the actuators' shortfall.

use crate::clock::{ClockError, Stamp, VehicleClock};
use crate::frames::{self, FrameError};
use crate::link::{self, Counters, Decoder, MODE_MANUAL, StreamDecoder, Telemetry, Update};
use crate::mixer::{MixerError, WrenchMap};
use crate::rc::{self, PilotInput};
use crate::thrusters::{ThrusterMap, VOLTS_STEP};
use crate::watchdog::{Action, Fault, Inputs, Phase, Watchdog, WatchdogError};
use control_law::ControlLaw;
use mavlink::dialects::ardupilotmega::MavMessage;
use sg_adaptive::{Measurement, ReferencePoint};
use state_estimation::{EstimatorConfig, EstimatorError, Filter, Knowledge, Reading};
use thiserror::Error;
use vehicle_kinematics::{Eta, Nu, Tau, Vector6};

/// The bridge's settings (seconds unless said).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// A state older than this is stale (the failsafe goes neutral).
    pub stale_after: f64,
    /// Fresh periods in a row before a mission starts.
    pub fresh_periods_to_start: usize,
    /// The override is re-sent at least this often.
    pub keep_alive: f64,
    /// ArduSub's `RC_OVERRIDE_TIME` (3 s by default).
    pub override_timeout: f64,
    /// Boot times going back by less than this are reordered packets, not a reboot.
    pub reorder_tolerance: f64,
    /// The two clocks' drift allowance (s/s).
    pub drift: f64,
    /// Compute and log, send nothing.
    pub dry_run: bool,
    /// Start (and keep flying) only while the vehicle is armed in MANUAL (the wrench mode's
    /// inputs are thrust only in MANUAL: `ArduSub/mode_manual.cpp`).
    pub require_manual: bool,
    /// The system id the bridge sends with: the vehicle's `SYSID_MYGCS` (ArduSub takes overrides
    /// only from it; 255 by default).
    pub gcs_system_id: u8,
    /// Use the battery voltage the vehicle reports (SYS_STATUS) for the thrusters' limits and
    /// curve when it is fresh and within the T200 table (10–20 V); else the output's own.
    pub battery_volts: bool,
    /// Take ν's linear part from a fresh DVL message (VISION_POSITION_DELTA) rather than the
    /// EKF's velocity. Off by default: the EKF's velocity already fuses the DVL, and the raw one
    /// carries its noise into the controller (measured through the emulator: 1 cm/s of DVL noise
    /// takes station keeping from 1.1 mm to 2.3 cm RMS; the same DVL without noise, 1.1 mm).
    pub dvl_velocity: bool,
}

/// A battery reading older than this (s) is not used.
pub const BATTERY_FRESH: f64 = 5.0;

impl Default for Settings {
    /// Stale after 0.3 s (three periods of 0.1 s), 10 fresh periods (1 s) to start, keep-alive
    /// 0.5 s against ArduSub's 3 s timeout, reorder tolerance 1 s, drift 100 ppm, sending, MANUAL
    /// required, ArduSub's default ground-station id 255, the reported battery voltage used.
    fn default() -> Self {
        Self {
            stale_after: 0.3,
            fresh_periods_to_start: 10,
            keep_alive: 0.5,
            override_timeout: 3.0,
            reorder_tolerance: 1.0,
            drift: 1e-4,
            dry_run: false,
            require_manual: true,
            gcs_system_id: 255,
            battery_volts: true,
            dvl_velocity: false,
        }
    }
}

/// Why a bridge was refused.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum BridgeError {
    /// The failsafes' settings.
    #[error(transparent)]
    Watchdog(#[from] WatchdogError),
    /// The clock's settings.
    #[error(transparent)]
    Clock(#[from] ClockError),
    /// The estimator's configuration.
    #[error("the estimator: {0}")]
    Estimator(#[from] EstimatorError),
}

/// How τ reaches the vehicle.
#[derive(Clone, Debug, PartialEq)]
#[expect(
    clippy::large_enum_variant,
    reason = "both variants are large (1.4 kB); one lives in each bridge and never moves per step"
)]
pub enum Output {
    /// The wrench mode ([`crate::mixer`]); `volts` the voltage its map was built for (None: a
    /// map built by hand, never rebuilt for another voltage).
    Wrench {
        /// The map.
        map: WrenchMap,
        /// The voltage of a [`WrenchMap::bluerov2_heavy`] map.
        volts: Option<f64>,
    },
    /// The thruster mode ([`crate::thrusters`]).
    Thrusters(ThrusterMap),
}

impl Output {
    /// The wrench mode on the BlueROV2 Heavy at `volts` (rebuilt when the battery's voltage moves).
    ///
    /// # Errors
    /// A voltage outside the T200 table.
    pub fn wrench_bluerov2_heavy(volts: f64) -> Result<Self, MixerError> {
        Ok(Self::Wrench {
            map: WrenchMap::bluerov2_heavy(volts)?,
            volts: Some(volts),
        })
    }

    /// The voltage the output uses, when it knows one.
    pub fn volts(&self) -> Option<f64> {
        match self {
            Self::Wrench { volts, .. } => *volts,
            Self::Thrusters(t) => Some(t.volts()),
        }
    }

    /// Uses `volts` when it differs from the output's by [`VOLTS_STEP`] or more and lies within
    /// the T200 table; anything else keeps the output as it is.
    fn follow_volts(&mut self, v: f64) {
        match self {
            Self::Wrench {
                map,
                volts: Some(old),
            } => {
                if (v - *old).abs() >= VOLTS_STEP
                    && let Ok(m) = WrenchMap::bluerov2_heavy(v)
                {
                    (*map, *old) = (m, v);
                }
            }
            Self::Wrench { volts: None, .. } => {}
            Self::Thrusters(t) => {
                let _ = t.set_volts(v);
            }
        }
    }

    fn neutral(&self) -> [u16; 18] {
        match self {
            Self::Wrench { .. } => rc::neutral_channels(),
            Self::Thrusters(t) => t.neutral_channels(),
        }
    }

    fn released(&self) -> [u16; 18] {
        match self {
            Self::Wrench { .. } => rc::released_channels(),
            Self::Thrusters(t) => t.released_channels(),
        }
    }
}

impl From<WrenchMap> for Output {
    fn from(map: WrenchMap) -> Self {
        Self::Wrench { map, volts: None }
    }
}

impl From<ThrusterMap> for Output {
    fn from(map: ThrusterMap) -> Self {
        Self::Thrusters(map)
    }
}

/// What the bridge flies, relative to the pose where the mission starts: η_r(t) = η₀ + p(t) −
/// p(0), η̇_r = ṗ(t) (positions and angles added as they are; the path is not rotated into the
/// start heading).
pub enum Mission {
    /// Station keeping at the start pose.
    Hold,
    /// A path p(t) (η_r, η̇_r in the local NED frame).
    Path(Box<dyn Fn(f64) -> ReferencePoint + Send>),
}

impl core::fmt::Debug for Mission {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Hold => f.write_str("Hold"),
            Self::Path(_) => f.write_str("Path(..)"),
        }
    }
}

/// Each state message's age on arrival (s), by kind: the newest attitude, position and odometry.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Arrivals {
    attitude: Option<f64>,
    position: Option<f64>,
    odometry: Option<f64>,
}

/// The arrival times (s) of the messages the estimator was last given, by channel: a channel is
/// fresh when its message is newer.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Seen {
    position: f64,
    attitude: f64,
    dvl: f64,
}

impl Default for Seen {
    fn default() -> Self {
        Self {
            position: f64::NEG_INFINITY,
            attitude: f64::NEG_INFINITY,
            dvl: f64::NEG_INFINITY,
        }
    }
}

/// η, ν as read from the telemetry, or why they could not be.
type StateReading = Result<(Eta, Nu), FrameError>;

/// The state's parts as read, before they are brought to the tick.
struct Raw {
    /// η, ν as read.
    state: StateReading,
    /// The position's (and its velocity's) age at the tick.
    position_age: f64,
    /// The attitude's (and its rates') age at the tick.
    attitude_age: f64,
    /// The arrival times of the position's and the attitude's messages (the same for odometry).
    arrived: (f64, f64),
}

/// One period's record: what the bridge saw, computed and sent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Record {
    /// The bridge's monotonic time (s).
    pub now: f64,
    /// The mission's time (s) once it started.
    pub t: Option<f64>,
    /// The failsafes' phase after this period.
    pub phase: Phase,
    /// What was decided.
    pub action: Action,
    /// The state's age (s) when it was used.
    pub state_age: Option<f64>,
    /// The state (η, ν).
    pub state: Option<(Eta, Nu)>,
    /// The reference the controller was given (at t + L).
    pub reference: Option<ReferencePoint>,
    /// The reference one period later (at t + L + h).
    pub reference_next: Option<ReferencePoint>,
    /// The controller's τ (N, N·m, body FRD).
    pub tau: Option<Vector6>,
    /// The wrench the output achieves from what it sent (the wrench mode's linear mixer model;
    /// the thruster mode's allocated thrust at the rounded pulses), reported to the controller.
    pub achieved: Option<Vector6>,
    /// The wrench mode saturated a group, or the thruster mode put a thruster at a limit.
    pub saturated: bool,
    /// The wrench mode's six channels (pitch, roll, throttle, yaw, forward, lateral) when an
    /// override went out (or would have, in a dry run).
    pub channels: Option<[u16; 6]>,
    /// The thruster mode's eight pulses (MOT_1 … MOT_8, µs) when an override went out.
    pub motors: Option<[u16; 8]>,
    /// The thruster mode: how many thrusters the allocator put at a limit.
    pub limited: Option<u32>,
    /// The voltage the output used (V).
    pub output_volts: Option<f64>,
    /// The battery voltage last heard (V).
    pub battery_volts: Option<f64>,
    /// The depth sensor's absolute pressure last heard (hPa; SCALED_PRESSURE2).
    pub pressure_hpa: Option<f64>,
    /// ν's linear part came from the DVL, whose message arrived this long ago (s).
    pub dvl_age: Option<f64>,
    /// The decoder's counts.
    pub counters: Counters,
}

/// The bridge (see the module docs).
pub struct Bridge {
    settings: Settings,
    controller: Box<dyn ControlLaw + Send>,
    output: Output,
    mission: Mission,
    decoder: Decoder,
    stream: StreamDecoder,
    telemetry: Telemetry,
    clock: VehicleClock,
    watchdog: Watchdog,
    /// Age on arrival of the newest attitude, position and odometry.
    arrival_age: Arrivals,
    reboot: bool,
    signal: bool,
    start: Option<(f64, Eta)>,
    last_channels: Option<[u16; 18]>,
    last_action: Option<Action>,
    sequence: u8,
    /// The estimator, and the arrival times of the position, attitude and DVL messages it was
    /// last given (a channel is fresh when its message is newer).
    filter: Option<(Filter, Seen)>,
    /// Whoever runs the bridge lets it start (the session's preflight, guard, heartbeat).
    permit: bool,
    /// Whoever runs the bridge lets the mission start (its checks of the vehicle at rest).
    start_permit: bool,
    /// Send the output's neutral while waiting, armed in MANUAL.
    hold_neutral: bool,
    /// The failsafes have let the controller's command out at least once.
    flew: bool,
    /// The last error of the controller, the estimator or the applied-wrench report (why a
    /// `neutral:controller` happened), as text.
    last_error: Option<String>,
}

impl core::fmt::Debug for Bridge {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Bridge")
            .field("settings", &self.settings)
            .field("mission", &self.mission)
            .field("phase", &self.watchdog.phase())
            .field("vehicle", &self.telemetry.vehicle)
            .field("counters", &self.counters())
            .finish_non_exhaustive()
    }
}

/// What a period sends (already encoded: one MAVLink 2 frame per datagram).
#[derive(Clone, Debug, PartialEq)]
pub struct Tick {
    /// The period's record.
    pub record: Record,
    /// Datagrams to send to the vehicle (none in a dry run).
    pub send: Vec<Vec<u8>>,
}

impl Bridge {
    /// A bridge flying `controller` (any [`ControlLaw`]: an [`sg_adaptive::Controller`], a
    /// baseline) through `output` (a [`WrenchMap`] or a [`ThrusterMap`],
    /// `.into()`) on `mission`.
    ///
    /// # Errors
    /// The failsafes' or the clock's settings out of their ranges.
    pub fn new(
        settings: Settings,
        controller: impl ControlLaw + Send + 'static,
        output: Output,
        mission: Mission,
    ) -> Result<Self, BridgeError> {
        let watchdog = Watchdog::new(
            settings.stale_after,
            settings.fresh_periods_to_start,
            settings.keep_alive,
            settings.override_timeout,
        )?;
        let clock = VehicleClock::new(settings.reorder_tolerance, settings.drift)?;
        Ok(Self {
            settings,
            controller: Box::new(controller),
            output,
            mission,
            decoder: Decoder::new(),
            stream: StreamDecoder::new(),
            telemetry: Telemetry::new(),
            clock,
            watchdog,
            arrival_age: Arrivals::default(),
            reboot: false,
            signal: false,
            start: None,
            last_channels: None,
            last_action: None,
            sequence: 0,
            filter: None,
            permit: true,
            start_permit: true,
            hold_neutral: false,
            flew: false,
            last_error: None,
        })
    }

    /// The same bridge with an estimator between the readings and the controller (see the
    /// module docs), at the controller's period.
    ///
    /// # Errors
    /// [`BridgeError::Estimator`] for a σ that is negative or not finite.
    pub fn with_estimator(mut self, config: &EstimatorConfig) -> Result<Self, BridgeError> {
        let filter = Filter::new(config, self.controller.period())?;
        self.filter = Some((filter, Seen::default()));
        Ok(self)
    }

    /// The telemetry as last received.
    pub fn telemetry(&self) -> &Telemetry {
        &self.telemetry
    }

    /// The decoders' counts (datagrams and stream chunks together).
    pub fn counters(&self) -> Counters {
        let (a, b) = (self.decoder.counters(), self.stream.counters());
        Counters {
            datagrams: a.datagrams + b.datagrams,
            bytes: a.bytes + b.bytes,
            messages: a.messages + b.messages,
            ignored_datagrams: a.ignored_datagrams + b.ignored_datagrams,
            undecodable: a.undecodable + b.undecodable,
        }
    }

    /// The failsafes' phase.
    pub fn phase(&self) -> Phase {
        self.watchdog.phase()
    }

    /// The output (its mode, its voltage).
    pub fn output(&self) -> &Output {
        &self.output
    }

    /// The law (its period, its lead).
    pub fn controller(&self) -> &dyn ControlLaw {
        self.controller.as_ref()
    }

    /// One datagram that arrived at `now` (s); returns how many of its messages came from the
    /// vehicle (a sender whose datagrams hold none of them is not the vehicle: the binary replies
    /// only to the vehicle's address).
    pub fn receive(&mut self, bytes: &[u8], now: f64) -> usize {
        self.take_in(bytes, now, false)
    }

    /// One chunk of a byte stream (TCP, serial) that arrived at `now` (s); returns how many
    /// messages it completed that came from the vehicle.
    pub fn receive_stream(&mut self, bytes: &[u8], now: f64) -> usize {
        self.take_in(bytes, now, true)
    }

    /// The messages of `bytes` (a datagram, or a stream's chunk) into the telemetry.
    fn take_in(&mut self, bytes: &[u8], now: f64, stream: bool) -> usize {
        let mut from_vehicle = 0;
        let (telemetry, clock) = (&mut self.telemetry, &mut self.clock);
        let (arrival, reboot) = (&mut self.arrival_age, &mut self.reboot);
        let each = |header: &mavlink::MavHeader, message: &MavMessage| {
            from_vehicle += usize::from(absorb(
                telemetry, clock, arrival, reboot, header, message, now,
            ));
        };
        if stream {
            self.stream.chunk(bytes, each);
        } else {
            self.decoder.datagram(bytes, each);
        }
        from_vehicle
    }

    /// The mission has started: the failsafes have let the controller's command out at least
    /// once (the mission's clock runs from the controller's first step of the healthy stream
    /// that started it; a stream that goes stale before the start restarts that clock).
    pub fn mission_started(&self) -> bool {
        self.flew
    }

    /// SIGINT or SIGTERM: neutral from the next period on.
    pub fn stop(&mut self) {
        self.signal = true;
    }

    /// Neutral from the next period on, latched, with `fault` as its cause (the first fault is
    /// kept): what a session detects itself (a second vehicle, a stale heartbeat, a command the
    /// vehicle does not apply, the link, a panic, the mission's end).
    pub fn trip(&mut self, fault: Fault) {
        self.watchdog.trip(fault);
    }

    /// Whether the bridge may start (the failsafes stay waiting while it may not); true unless
    /// set. A session withholds it until its preflight has passed.
    pub fn set_permit(&mut self, permit: bool) {
        self.permit = permit;
    }

    /// Whether the mission may start (false keeps the failsafes waiting even with a ready
    /// vehicle and a fresh stream); true unless set. A session withholds it until it has seen
    /// ArduSub's own motor output at rest.
    pub fn set_start_permit(&mut self, permit: bool) {
        self.start_permit = permit;
    }

    /// Whether to send the output's neutral while waiting with the vehicle ready (armed in
    /// MANUAL, the bridge permitted); false unless set. A session sets it: in the wrench mode to
    /// see ArduSub's mixer turn neutral into no thrust, in the thruster mode to re-arm the guard.
    pub fn set_hold_neutral(&mut self, hold: bool) {
        self.hold_neutral = hold;
    }

    /// The last error of the controller, the estimator or the applied-wrench report, as text.
    pub fn last_error(&self) -> Option<&str> {
        self.last_error.as_deref()
    }

    /// The output's neutral as a datagram for the vehicle (None before it is heard or in a dry
    /// run): what a stop sends every period of its neutral phase.
    pub fn neutral(&mut self) -> Option<Vec<u8>> {
        let vehicle = self.telemetry.vehicle?;
        if self.settings.dry_run {
            return None;
        }
        let neutral = self.output.neutral();
        self.encode(&link::rc_override(vehicle, &neutral))
    }

    /// The settings.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The state's parts as read at `now`, with their ages: attitude + position, or odometry
    /// when it is newer.
    fn raw(&self, now: f64) -> Option<Raw> {
        let t = &self.telemetry;
        let age = |on_arrival: Option<f64>, at: f64| on_arrival.map(|a| a + (now - at));
        let arrived = &self.arrival_age;
        let pair = match (&t.attitude, &t.position) {
            (Some(a), Some(p)) => Some(Raw {
                state: frames::from_attitude_and_position(&a.value, &p.value),
                position_age: age(arrived.position, p.at)?,
                attitude_age: age(arrived.attitude, a.at)?,
                arrived: (p.at, a.at),
            }),
            _ => None,
        };
        let odo = t.odometry.as_ref().and_then(|o| {
            let a = age(arrived.odometry, o.at)?;
            Some(Raw {
                state: frames::from_odometry(&o.value),
                position_age: a,
                attitude_age: a,
                arrived: (o.at, o.at),
            })
        });
        match (pair, odo) {
            (Some(p), Some(o)) => Some(if o.arrived.0 > p.arrived.0.min(p.arrived.1) {
                o
            } else {
                p
            }),
            (p, o) => p.or(o),
        }
    }

    /// The filter's estimate from the readings `raw` (η, ν as read, with ν's linear part the
    /// DVL's when `dvl` is given); None when the filter refuses them (no state this period).
    fn filtered(&mut self, raw: &Raw, eta: Eta, nu: Nu, dvl: Option<f64>) -> Option<(Eta, Nu)> {
        let dvl_at = self
            .telemetry
            .dvl
            .as_ref()
            .map_or(f64::NEG_INFINITY, |d| d.at);
        let (pos_at, att_at) = raw.arrived;
        let (filter, seen) = self.filter.as_mut()?;
        let (pos_fresh, att_fresh) = (pos_at > seen.position, att_at > seen.attitude);
        let (velocity_fresh, velocity_age) = match dvl {
            Some(age) => (dvl_at > seen.dvl, age),
            None => (pos_fresh, raw.position_age),
        };
        *seen = Seen {
            position: pos_at,
            attitude: att_at,
            dvl: dvl_at,
        };
        let mut fresh = [false; 12];
        let mut age = [0.0; 12];
        for i in 0..3 {
            (fresh[i], age[i]) = (pos_fresh, raw.position_age);
            (fresh[3 + i], age[3 + i]) = (att_fresh, raw.attitude_age);
            (fresh[6 + i], age[6 + i]) = (velocity_fresh, velocity_age);
            (fresh[9 + i], age[9 + i]) = (att_fresh, raw.attitude_age);
        }
        let reading = Reading {
            eta,
            nu,
            fresh,
            age: age.map(|a: f64| a.max(0.0)),
        };
        let known = Knowledge {
            prediction: self.controller.predicted_state(),
            input_acceleration: self.controller.last_input_acceleration(),
        };
        match filter.estimate(&reading, &known) {
            Ok(m) => Some((m.eta, m.nu)),
            Err(e) => {
                self.last_error = Some(format!("the estimator: {e}"));
                None
            }
        }
    }

    /// The DVL's body velocity and its message's age, when asked for and fresh.
    fn dvl(&self, now: f64) -> Option<([f64; 3], f64)> {
        if !self.settings.dvl_velocity {
            return None;
        }
        let d = self.telemetry.dvl.as_ref()?;
        let age = now - d.at;
        if age > self.settings.stale_after {
            return None;
        }
        frames::dvl_velocity(&d.value).map(|v| (v, age))
    }

    fn ready(&self) -> bool {
        self.permit
            && (!self.settings.require_manual
                || (self.telemetry.armed && self.telemetry.mode == Some(MODE_MANUAL)))
    }

    /// The reference at mission time t.
    fn reference(&self, start_pose: &Eta, t: f64) -> ReferencePoint {
        match &self.mission {
            Mission::Hold => ReferencePoint {
                eta: *start_pose,
                eta_dot: Vector6::zeros(),
            },
            Mission::Path(p) => {
                let (p0, pt) = (p(0.0), p(t));
                ReferencePoint {
                    eta: Eta::from_vector(
                        start_pose.as_vector() + pt.eta.as_vector() - p0.eta.as_vector(),
                    ),
                    eta_dot: pt.eta_dot,
                }
            }
        }
    }

    /// The state the controller is given at `now`, its age (the older part's), and the DVL
    /// message's age when ν's linear part is the DVL's. Read once per period: without a filter
    /// each part is brought from the instant it was measured to `now` along its own velocity,
    /// η + J(η)ν·age (position and attitude each by its own age: the attitude comes at 50 Hz, the
    /// position at 5–10 Hz, so a tick may fall up to a period after the last one) — without it the
    /// controller reads a position 0.1 s old as the present one and leads the path by that much
    /// (measured through the emulator: 1.3e-2 against 2.5e-3 m RMS on a short move); with a
    /// filter the readings go in as read, with their ages, and its estimate is the state.
    fn measured(&mut self, now: f64) -> (Option<(Eta, Nu)>, Option<f64>, Option<f64>) {
        let Some(raw) = self.raw(now) else {
            return (None, None, None);
        };
        // A reading that cannot be η, ν (NaN, a frame not read) is no state.
        let Ok((eta, nu)) = raw.state else {
            return (None, None, None);
        };
        let age = raw.position_age.max(raw.attitude_age);
        let dvl = self.dvl(now);
        let dvl_age = dvl.map(|d| d.1);
        // ν's linear part the DVL's, when it is used (after the pose is brought forward on the
        // EKF's velocity, without a filter).
        let with_dvl = |nu: Nu| match dvl {
            Some((v, _)) => {
                let mut n = *nu.as_vector();
                n.fixed_rows_mut::<3>(0).copy_from_slice(&v);
                Nu::from_vector(n)
            }
            None => nu,
        };
        if self.filter.is_some() {
            return match self.filtered(&raw, eta, with_dvl(nu), dvl_age) {
                Some(estimate) => (Some(estimate), Some(age), dvl_age),
                None => (None, None, dvl_age),
            };
        }
        let (eta, nu) = brought_forward((eta, nu), raw.position_age, raw.attitude_age);
        (Some((eta, with_dvl(nu))), Some(age), dvl_age)
    }

    /// One control period at `now` (s).
    pub fn tick(&mut self, now: f64) -> Tick {
        let (measured, state_age, dvl_age) = self.measured(now);
        let ready = self.ready();
        // May start (or go on): the vehicle ready and whoever runs the bridge letting it start.
        let may_start = ready && (self.start_permit || self.watchdog.phase() == Phase::Flying);
        let mut record = Record {
            now,
            t: None,
            phase: self.watchdog.phase(),
            action: Action::Hold,
            state_age,
            state: measured,
            reference: None,
            reference_next: None,
            tau: None,
            achieved: None,
            saturated: false,
            channels: None,
            motors: None,
            limited: None,
            output_volts: None,
            battery_volts: self.telemetry.battery_volts.map(|b| b.value),
            pressure_hpa: self.telemetry.pressure_hpa.map(|p| p.value),
            dvl_age,
            counters: self.counters(),
        };
        // The controller runs whenever there is a state and the vehicle may start (so that it
        // has warmed up when the failsafes let its command out); the mission's clock starts
        // with its first step.
        let mut controller_ok = false;
        if let (Some((eta, nu)), true) = (measured, may_start) {
            let (t0, pose0) = *self.start.get_or_insert((now, eta));
            let t = now - t0;
            let (lead, h) = (self.controller.reference_lead(), self.controller.period());
            let r_now = self.reference(&pose0, t + lead);
            let r_next = self.reference(&pose0, t + lead + h);
            record.t = Some(t);
            record.reference = Some(r_now);
            record.reference_next = Some(r_next);
            match self
                .controller
                .step(t, &Measurement { eta, nu }, &r_now, &r_next)
            {
                Ok(out) => {
                    controller_ok = true;
                    record.tau = Some(Vector6::from(out.tau));
                }
                Err(e) => self.last_error = Some(format!("the controller: {e}")),
            }
        }
        let inputs = Inputs {
            state_age,
            controller_ok,
            // Not ready while flying (disarmed, another mode): the pilot or ArduSub took over.
            vehicle_ready: may_start,
            reboot: core::mem::take(&mut self.reboot),
            signal: self.signal,
        };
        let action = self.watchdog.tick(&inputs);
        record.action = action;
        record.phase = self.watchdog.phase();
        self.follow_phase(record.phase);
        self.follow_battery(now);
        record.output_volts = self.output.volts();
        let channels = self.channels_for(action, ready, &mut record);
        if let Some(achieved) = record.achieved {
            // After the step, before the next (a non-finite wrench cannot come out of the maps).
            if let Err(e) = self.controller.report_applied(&Tau::from_vector(achieved)) {
                self.last_error = Some(format!("the applied wrench: {e}"));
            }
        }
        let changed_action = self.last_action != Some(action);
        self.last_action = Some(action);
        let send = self.outgoing(channels, changed_action, now, &mut record);
        Tick { record, send }
    }

    /// The mission's clock and the start flag after the failsafes' tick.
    fn follow_phase(&mut self, phase: Phase) {
        match phase {
            Phase::Flying => self.flew = true,
            // A stream that went stale (or a vehicle not ready) before the start: the mission's
            // clock starts again with the next healthy stream.
            Phase::Waiting { fresh: 0 } if !self.flew => self.start = None,
            _ => {}
        }
    }

    /// The channels an action sends (None: nothing).
    fn channels_for(&self, action: Action, ready: bool, record: &mut Record) -> Option<[u16; 18]> {
        match action {
            // Neutral while waiting, armed in MANUAL, when asked (the session's checks: ArduSub's
            // mixer at rest, the guard re-armed only by neutral).
            Action::Hold if ready && self.hold_neutral => Some(self.output.neutral()),
            Action::Hold => None,
            Action::Neutral => Some(self.output.neutral()),
            Action::Command => record.tau.map(|tau| self.command(&tau, record)),
        }
    }

    /// The battery's voltage into the output, when it is to be used, fresh and in the table.
    fn follow_battery(&mut self, now: f64) {
        if !self.settings.battery_volts {
            return;
        }
        if let Some(b) = self.telemetry.battery_volts
            && now - b.at <= BATTERY_FRESH
        {
            self.output.follow_volts(b.value);
        }
    }

    /// The override channels for τ, with what they achieve in the record.
    fn command(&self, tau: &Vector6, record: &mut Record) -> [u16; 18] {
        match &self.output {
            Output::Wrench { map, .. } => {
                let cmd = map.command(tau);
                record.achieved = Some(cmd.achieved);
                record.saturated = cmd.saturated;
                rc::override_channels(&cmd.input)
            }
            Output::Thrusters(map) => {
                let cmd = map.command(tau);
                record.achieved = Some(cmd.achieved);
                record.saturated = cmd.limited > 0;
                record.limited = Some(cmd.limited);
                map.channels(&cmd.pulses)
            }
        }
    }

    /// The override, when it changed, the action changed (neutral goes out at once) or the
    /// keep-alive is due.
    fn outgoing(
        &mut self,
        channels: Option<[u16; 18]>,
        changed_action: bool,
        now: f64,
        record: &mut Record,
    ) -> Vec<Vec<u8>> {
        let (Some(ch), Some(vehicle)) = (channels, self.telemetry.vehicle) else {
            return Vec::new();
        };
        // The thruster mode sends every period: the vehicle-side guard takes a command older
        // than 0.3 s as the companion's death.
        let due = changed_action
            || self.last_channels != Some(ch)
            || self.watchdog.keep_alive_due(now)
            || matches!(self.output, Output::Thrusters(_));
        if !due {
            return Vec::new();
        }
        match &self.output {
            Output::Wrench { .. } => {
                record.channels = Some([ch[0], ch[1], ch[2], ch[3], ch[4], ch[5]])
            }
            Output::Thrusters(t) => record.motors = Some(t.pulses_of(&ch)),
        }
        self.last_channels = Some(ch);
        self.watchdog.sent(now);
        if self.settings.dry_run {
            return Vec::new();
        }
        self.encode(&link::rc_override(vehicle, &ch))
            .into_iter()
            .collect()
    }

    fn encode(&mut self, message: &MavMessage) -> Option<Vec<u8>> {
        let header = link::companion_header(self.settings.gcs_system_id, self.sequence);
        self.sequence = self.sequence.wrapping_add(1);
        link::encode(&header, message).ok()
    }

    /// The companion's heartbeat as a datagram (send it at 1 Hz); None before the vehicle is
    /// heard (its system id is the companion's).
    pub fn heartbeat(&mut self) -> Option<Vec<u8>> {
        self.telemetry.vehicle?;
        self.encode(&link::heartbeat())
    }

    /// Any other message of the companion's (a command: arming, the mode) as a datagram; None
    /// before the vehicle is heard or in a dry run.
    pub fn message(&mut self, message: &MavMessage) -> Option<Vec<u8>> {
        self.telemetry.vehicle?;
        if self.settings.dry_run {
            return None;
        }
        self.encode(message)
    }

    /// The output's channels released to the RC radio (send it when the bridge exits, after
    /// neutral); None before the vehicle is heard or in a dry run.
    pub fn release(&mut self) -> Option<Vec<u8>> {
        let vehicle = self.telemetry.vehicle?;
        if self.settings.dry_run {
            return None;
        }
        let released = self.output.released();
        self.encode(&link::rc_override(vehicle, &released))
    }
}

/// One message into the telemetry, stamped on the vehicle's clock (its age on arrival, a
/// reboot); true when it came from the vehicle.
fn absorb(
    telemetry: &mut Telemetry,
    clock: &mut VehicleClock,
    arrival: &mut Arrivals,
    reboot: &mut bool,
    header: &mavlink::MavHeader,
    message: &MavMessage,
    now: f64,
) -> bool {
    let update = telemetry.ingest(header, message, now);
    let slot = match update {
        // Not the autopilot's own messages (the DVL's and the guard's are read, not counted).
        Update::Foreign | Update::SecondVehicle(_) | Update::Dvl | Update::Guard => return false,
        Update::Attitude => &mut arrival.attitude,
        Update::Position => &mut arrival.position,
        Update::Odometry => &mut arrival.odometry,
        _ => return true,
    };
    let boot = match message {
        MavMessage::ATTITUDE(a) => f64::from(a.time_boot_ms) / 1e3,
        MavMessage::LOCAL_POSITION_NED(p) => f64::from(p.time_boot_ms) / 1e3,
        MavMessage::ODOMETRY(o) => o.time_usec as f64 / 1e6,
        _ => return true,
    };
    match clock.stamp(boot, now) {
        Ok(Stamp::Aged { age }) => *slot = Some(age),
        Ok(Stamp::Reboot { .. }) => {
            *reboot = true;
            *slot = Some(0.0);
        }
        // A non-finite stamp cannot come from integer fields; the reading is not aged.
        Err(_) => *slot = None,
    }
    true
}

/// (η, ν) measured `position_age` and `attitude_age` seconds ago, brought to now: η + J(η)ν·age,
/// the position part by its age and the attitude part by its own (ν is kept: the body
/// velocities change slowly next to the pose over a period). At an Euler singularity, as read.
pub fn brought_forward((eta, nu): (Eta, Nu), position_age: f64, attitude_age: f64) -> (Eta, Nu) {
    let Ok(j) = vehicle_kinematics::kinematics::j_matrix(&eta) else {
        return (eta, nu);
    };
    let rate = j * nu.as_vector();
    let mut v = *eta.as_vector();
    for i in 0..6 {
        v[i] += rate[i] * if i < 3 { position_age } else { attitude_age };
    }
    (Eta::from_vector(v), nu)
}

/// The pilot inputs that channels stand for (what ArduSub's `norm_input` reads), for logs and
/// tests.
pub fn inputs_of_channels(ch: &[u16; 6]) -> PilotInput {
    PilotInput {
        pitch: rc::norm_input(ch[0]),
        roll: rc::norm_input(ch[1]),
        throttle: rc::norm_input(ch[2]),
        yaw: rc::norm_input(ch[3]),
        forward: rc::norm_input(ch[4]),
        lateral: rc::norm_input(ch[5]),
    }
}
