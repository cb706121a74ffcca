//! The failsafes, as one state machine ticked once per control period: what the bridge may send.
//!
//! - A mission starts only from a healthy, fresh state stream: `fresh_periods_to_start`
//!   consecutive periods with a state younger than `stale_after`.
//! - Neutral (1500 µs on every channel it drives) on stale telemetry, a controller error, a
//!   vehicle reboot, the vehicle disarmed or out of its mode, or a signal (SIGINT/SIGTERM) — decided at the tick that sees it, so the
//!   neutral command goes out within the period (two at most, with the tick's own latency).
//! - Neutral is latched: a fault never resumes the mission by itself (a rebooted vehicle, or a
//!   stream that comes back, may be in another state); [`Watchdog::rearm`] starts again from the
//!   waiting state.
//! - The RC override is sent again at least every `keep_alive` seconds, faster than ArduSub's
//!   override timeout (ArduPilot's `RC_OVERRIDE_TIME`, 3 s by default), so that it never lapses
//!   while the bridge runs, and lapses (ArduSub's own failsafe) when the bridge dies.

use thiserror::Error;

/// Why the bridge went neutral.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fault {
    /// The newest state is older than the bound (s).
    Stale {
        /// Its age (s); infinite when no state ever came.
        age: f64,
        /// The bound (s).
        bound: f64,
    },
    /// The controller (or the estimator) refused the step.
    Controller,
    /// The vehicle was disarmed or left the mode the bridge flies in (the pilot, or ArduSub's
    /// own failsafe, took over).
    VehicleNotReady,
    /// The vehicle rebooted (its boot time went back).
    Reboot,
    /// SIGINT or SIGTERM.
    Signal,
    /// The mission's duration ran out: the planned end (exit status 0).
    Ended,
    /// A second vehicle on the link: a submarine's heartbeat with another id, or the pinned
    /// vehicle's id arriving from another source (address or stream).
    SecondVehicle,
    /// The vehicle's HEARTBEAT is older than the bound (its armed state and mode are unknown).
    StaleHeartbeat {
        /// Its age (s).
        age: f64,
        /// The bound (s).
        bound: f64,
    },
    /// The vehicle does not apply what the bridge sends (its echo differs, or is silent).
    NotApplied(CommandPath),
    /// The thruster mode's vehicle-side guard (the Lua script) stopped answering.
    GuardLost {
        /// The age of its last report (s; infinite when it never answered).
        age: f64,
    },
    /// The link failed (receiving or sending).
    Io {
        /// The error's kind.
        kind: std::io::ErrorKind,
        /// On receiving (else on sending).
        receiving: bool,
    },
    /// A panic in the bridge's own code (the law, the output, the encoder).
    Panic,
}

/// The echo that confirms a command path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CommandPath {
    /// RC_CHANNELS does not echo the override's channels 1–6 (the wrench mode).
    Overrides,
    /// SERVO_OUTPUT_RAW does not show the motor pulses (the thruster mode, through the guard).
    MotorOutputs,
}

impl Fault {
    /// The exit status of a run that this fault ended: 0 for a signal or the planned end, 1 for
    /// anything else.
    pub fn exit_status(&self) -> u8 {
        match self {
            Self::Signal | Self::Ended => 0,
            _ => 1,
        }
    }

    /// A short name (the log's `phase` column: `neutral:NAME`).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Stale { .. } => "stale",
            Self::Controller => "controller",
            Self::VehicleNotReady => "vehicle",
            Self::Reboot => "reboot",
            Self::Signal => "signal",
            Self::Ended => "ended",
            Self::SecondVehicle => "second-vehicle",
            Self::StaleHeartbeat { .. } => "heartbeat",
            Self::NotApplied(_) => "not-applied",
            Self::GuardLost { .. } => "guard",
            Self::Io { .. } => "io",
            Self::Panic => "panic",
        }
    }
}

impl core::fmt::Display for Fault {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Stale { age, bound } => {
                write!(f, "the state is {age:.3} s old (the bound is {bound} s)")
            }
            Self::Controller => f.write_str("the controller (or the estimator) refused the step"),
            Self::VehicleNotReady => {
                f.write_str("the vehicle was disarmed or left MANUAL (the pilot took over)")
            }
            Self::Reboot => f.write_str("the vehicle rebooted (its boot time went back)"),
            Self::Signal => f.write_str("SIGINT or SIGTERM"),
            Self::Ended => f.write_str("the mission's duration ended"),
            Self::SecondVehicle => f.write_str(
                "a second vehicle on the link (another submarine's heartbeat, or the vehicle's id from another source)",
            ),
            Self::StaleHeartbeat { age, bound } => write!(
                f,
                "the vehicle's HEARTBEAT is {age:.2} s old (the bound is {bound} s): its armed state and mode are unknown"
            ),
            Self::NotApplied(CommandPath::Overrides) => f.write_str(
                "the vehicle does not apply the overrides (RC_CHANNELS does not echo them): check SYSID_MYGCS (MAV_GCS_SYSID) = --gcs-system-id, RCMAP_*, RC_OVERRIDE_TIME > 0, and that RC_CHANNELS is streamed (SRn_RC_CHAN)",
            ),
            Self::NotApplied(CommandPath::MotorOutputs) => f.write_str(
                "the motors do not show the bridge's pulses (SERVO_OUTPUT_RAW): check that the guard script runs (SCR_ENABLE = 1, dsa_guard.lua in APM/scripts), SERVO1..8_FUNCTION = 33..40, SYSID_MYGCS (MAV_GCS_SYSID) = --gcs-system-id, and that SERVO_OUTPUT_RAW is streamed (SRn_RC_CHAN)",
            ),
            Self::GuardLost { age } => write!(
                f,
                "the vehicle-side guard (dsa_guard.lua) has not answered for {age:.2} s"
            ),
            Self::Io { kind, receiving } => write!(
                f,
                "the link failed on {}: {kind}",
                if *receiving { "receiving" } else { "sending" }
            ),
            Self::Panic => f.write_str("a panic in the bridge (a bug: please report it with the log)"),
        }
    }
}

/// The state machine's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Phase {
    /// Waiting for `fresh` consecutive fresh periods (how many so far).
    Waiting {
        /// Fresh periods in a row so far.
        fresh: usize,
    },
    /// The controller's commands go out.
    Flying,
    /// Neutral, latched, with the first fault.
    Neutral(Fault),
}

/// What one tick saw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inputs {
    /// The age of the newest state (s); None when no state has come yet.
    pub state_age: Option<f64>,
    /// The controller computed this period's command.
    pub controller_ok: bool,
    /// The vehicle is in the state the bridge flies in (armed, in MANUAL).
    pub vehicle_ready: bool,
    /// The clock saw a reboot since the last tick.
    pub reboot: bool,
    /// A signal asked the bridge to stop.
    pub signal: bool,
}

/// What to send this period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Action {
    /// Nothing yet (waiting for a healthy stream; the vehicle is not overridden).
    Hold,
    /// The controller's command.
    Command,
    /// 1500 µs on every driven channel.
    Neutral,
}

/// Why a watchdog was refused.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum WatchdogError {
    /// A bound that is not finite and positive.
    #[error("watchdog: `{field}` must be finite and > 0, got {value}")]
    Setting {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// The keep-alive is not shorter than ArduSub's override timeout.
    #[error(
        "watchdog: keep_alive = {keep_alive} s must be shorter than the override timeout {timeout} s (RC_OVERRIDE_TIME)"
    )]
    KeepAlive {
        /// The keep-alive (s).
        keep_alive: f64,
        /// ArduSub's timeout (s).
        timeout: f64,
    },
    /// A stale bound not below the override timeout: the bridge would command from states older
    /// than ArduSub itself waits for a silent companion.
    #[error(
        "watchdog: stale_after = {stale_after} s must be shorter than the override timeout {timeout} s (RC_OVERRIDE_TIME)"
    )]
    StaleBound {
        /// The stale bound (s).
        stale_after: f64,
        /// ArduSub's timeout (s).
        timeout: f64,
    },
    /// No fresh period is needed to start: the first state would start the mission.
    #[error("watchdog: `fresh_periods_to_start` must be ≥ 1")]
    NoStartCheck,
}

/// The failsafes (see the module docs).
#[derive(Clone, Debug)]
pub struct Watchdog {
    stale_after: f64,
    fresh_periods_to_start: usize,
    keep_alive: f64,
    phase: Phase,
    last_sent: Option<f64>,
}

impl Watchdog {
    /// A watchdog: a state older than `stale_after` seconds is stale, `fresh_periods_to_start`
    /// fresh periods in a row start the mission, the override is re-sent at least every
    /// `keep_alive` seconds, which must be shorter than ArduSub's `override_timeout`.
    ///
    /// # Errors
    /// A bound that is not finite and positive, a keep-alive or a stale bound not below the
    /// timeout, no start check.
    pub fn new(
        stale_after: f64,
        fresh_periods_to_start: usize,
        keep_alive: f64,
        override_timeout: f64,
    ) -> Result<Self, WatchdogError> {
        for (field, value) in [
            ("stale_after", stale_after),
            ("keep_alive", keep_alive),
            ("override_timeout", override_timeout),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(WatchdogError::Setting { field, value });
            }
        }
        if keep_alive >= override_timeout {
            return Err(WatchdogError::KeepAlive {
                keep_alive,
                timeout: override_timeout,
            });
        }
        if stale_after >= override_timeout {
            return Err(WatchdogError::StaleBound {
                stale_after,
                timeout: override_timeout,
            });
        }
        if fresh_periods_to_start == 0 {
            return Err(WatchdogError::NoStartCheck);
        }
        Ok(Self {
            stale_after,
            fresh_periods_to_start,
            keep_alive,
            phase: Phase::Waiting { fresh: 0 },
            last_sent: None,
        })
    }

    /// The state machine's state.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// One control period: what to send.
    pub fn tick(&mut self, inputs: &Inputs) -> Action {
        let fault = if inputs.signal {
            Some(Fault::Signal)
        } else if inputs.reboot {
            Some(Fault::Reboot)
        } else {
            match inputs.state_age {
                Some(age) if age.is_finite() && age <= self.stale_after => None,
                age => Some(Fault::Stale {
                    age: age.unwrap_or(f64::INFINITY),
                    bound: self.stale_after,
                }),
            }
        };
        self.phase = match (self.phase, fault) {
            (Phase::Neutral(first), _) => Phase::Neutral(first),
            // A signal or a reboot while waiting: nothing was sent; stay neutral from here.
            (_, Some(f @ (Fault::Signal | Fault::Reboot))) => Phase::Neutral(f),
            (Phase::Waiting { .. }, Some(_)) => Phase::Waiting { fresh: 0 },
            (Phase::Waiting { .. }, None) if !inputs.vehicle_ready => Phase::Waiting { fresh: 0 },
            (Phase::Waiting { fresh }, None) if fresh + 1 >= self.fresh_periods_to_start => {
                if inputs.controller_ok {
                    Phase::Flying
                } else {
                    Phase::Waiting { fresh: 0 }
                }
            }
            (Phase::Waiting { fresh }, None) => Phase::Waiting { fresh: fresh + 1 },
            (Phase::Flying, Some(f)) => Phase::Neutral(f),
            (Phase::Flying, None) if !inputs.vehicle_ready => {
                Phase::Neutral(Fault::VehicleNotReady)
            }
            (Phase::Flying, None) if !inputs.controller_ok => Phase::Neutral(Fault::Controller),
            (Phase::Flying, None) => Phase::Flying,
        };
        match self.phase {
            Phase::Waiting { .. } => Action::Hold,
            Phase::Flying => Action::Command,
            Phase::Neutral(_) => Action::Neutral,
        }
    }

    /// Whether the override must be sent at `now` (s) even without a new command: the last one
    /// is `keep_alive` old. Call [`Watchdog::sent`] when it goes out.
    pub fn keep_alive_due(&self, now: f64) -> bool {
        self.last_sent.is_none_or(|t| now - t >= self.keep_alive)
    }

    /// An override went out at `now` (s).
    pub fn sent(&mut self, now: f64) {
        self.last_sent = Some(now);
    }

    /// Neutral from now on, latched, with `fault` as its cause (unless a fault latched before:
    /// the first one is kept). For faults the caller detects itself (a second vehicle, a stale
    /// heartbeat, an unconfirmed command, the link, a panic, the mission's end).
    pub fn trip(&mut self, fault: Fault) {
        if !matches!(self.phase, Phase::Neutral(_)) {
            self.phase = Phase::Neutral(fault);
        }
    }

    /// Starts again from the waiting state (an operator's decision after a fault).
    pub fn rearm(&mut self) {
        self.phase = Phase::Waiting { fresh: 0 };
    }
}
