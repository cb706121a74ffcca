//! One run of the bridge as a state machine without sockets: every policy of the program — the
//! vehicle pinned to its first source, the preflight (the parameters that decide safety), the
//! thruster mode's vehicle-side guard, the confirmation that the vehicle applies what is sent,
//! the companion's heartbeat, arming, the start timeout, the mission's end and **one safe-stop
//! sequence** for every way out — around one [`Bridge`] (the control period).
//!
//! The binary (`src/main.rs`) only moves bytes: it hands each datagram or stream chunk to
//! [`Session::receive`] with its [`Source`], calls [`Session::period`] once per control period
//! and sends what it returns, and reports what goes wrong outside the session — a signal, an I/O
//! error, a panic — with [`Session::fail`]. Every path ends the same way ([`Session::period`]
//! returns [`Next::Exit`] only after it): neutral on the output's channels for
//! [`SessionSettings::neutral_periods`] periods (sent every period), then the channels released,
//! then the exit status (0 for a signal or the planned end, 1 for a fault or a refusal).
//! [`Session::emergency`] gives the same frames at once, for a caller that cannot run more
//! periods (a panic).
//!
//! Policies (each tested in `tests/session.rs`):
//! - **One vehicle.** The first submarine heard is the vehicle; its messages must keep coming from
//!   the source its first heartbeat came from. Another submarine's heartbeat, or the vehicle's id
//!   from another address, is [`Fault::SecondVehicle`] (nothing is sent to the other source: the
//!   replies go to the pinned address only).
//! - **A fresh heartbeat.** ArduSub says armed and mode only in its 1 Hz HEARTBEAT: one older than
//!   [`SessionSettings::heartbeat_stale`] is [`Fault::StaleHeartbeat`] while flying, and keeps a
//!   start waiting. A change of mode is seen within one heartbeat (1 s) plus one period.
//! - **Preflight** (not in a dry run): the parameters of [`required_parameters`] are read with
//!   PARAM_REQUEST_READ (re-asked every [`SessionSettings::retry`]) and every value checked
//!   ([`check_parameter`]); the first unsafe one ends the run at once, with its name and value;
//!   the start waits until all have answered.
//! - **ArduSub's motors at rest** (not in a dry run): before a start, SERVO_OUTPUT_RAW must show
//!   every motor within [`AT_REST_TOLERANCE`] of 1500 µs with neutral inputs — the wrench mode's
//!   own neutral override echoed, or the thruster mode's guard neutral — which settles the MANUAL
//!   throttle mapping of the vehicle's ArduSub revision on the vehicle itself; otherwise the run
//!   ends at once naming the motors and RC3_TRIM. The firmware's version (AUTOPILOT_VERSION) is
//!   asked for and kept for the record.
//! - **The guard** (thruster mode): the vehicle-side script `dsa_guard.lua` must report
//!   (NAMED_VALUE_FLOAT `DSAGUARD`, 5 Hz) before a start and keep reporting while flying; silent
//!   for [`SessionSettings::guard_stale`] is [`Fault::GuardLost`].
//! - **Confirmation**: while flying, the vehicle's echo of the command path — RC_CHANNELS'
//!   channels 1–6 for the wrench mode, SERVO_OUTPUT_RAW's outputs 1–8 for the thruster mode
//!   (requested at 10 Hz with MAV_CMD_SET_MESSAGE_INTERVAL) — must equal one of the commands sent
//!   in the last [`SessionSettings::confirm_within`] seconds at least once every that long; a
//!   mismatch or silence is [`Fault::NotApplied`] with the likely cause.
//! - **Start**: the failsafes may start only with the vehicle pinned, the preflight passed, the
//!   guard answering and a fresh heartbeat ([`Bridge::set_permit`]); a run that has not flown
//!   within [`SessionSettings::wait`] ends with status 1 and the first reason that held it
//!   (telemetry too slow names its rate).
//! - **End**: the mission's duration is [`Fault::Ended`] (status 0).

use crate::bridge::{Bridge, Output, Record};
use crate::link::{self, MODE_MANUAL, Telemetry, VehicleId};
use crate::watchdog::{CommandPath, Fault, Phase};
use mavlink::dialects::ardupilotmega::MavCmd;
use std::collections::VecDeque;
use std::net::SocketAddr;

/// Where a datagram or chunk came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// A UDP datagram from this address.
    Address(SocketAddr),
    /// The one stream (TCP, serial).
    Stream,
}

/// The session's settings (seconds unless said).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SessionSettings {
    /// A run that has not flown by then ends with status 1 (from the first period).
    pub wait: f64,
    /// The mission ends this long after its start ([`Fault::Ended`]); None: until stopped.
    pub duration: Option<f64>,
    /// Arm the vehicle and switch it to MANUAL (else the pilot must).
    pub arm: bool,
    /// Read and check the vehicle's parameters before a start (off in a dry run).
    pub preflight: bool,
    /// Periods of neutral before the release (each sends neutral).
    pub neutral_periods: usize,
    /// A vehicle heartbeat older than this is stale.
    pub heartbeat_stale: f64,
    /// The command path must be confirmed at least this often while flying.
    pub confirm_within: f64,
    /// The guard's report older than this is lost (thruster mode).
    pub guard_stale: f64,
    /// Requests (parameters, message intervals) are re-sent this often until answered.
    pub retry: f64,
    /// The largest `FS_PILOT_TIMEOUT` accepted (s): how long ArduSub holds the last override of
    /// a dead companion before its pilot-input failsafe neutralises channels 1–6.
    pub max_pilot_timeout: f64,
}

impl Default for SessionSettings {
    /// Wait 30 s, no duration, no arming, preflight on, 2 neutral periods, heartbeat stale after
    /// 2.5 s (ArduSub sends it at 1 Hz), confirmation within 1 s, guard lost after 1 s (it
    /// reports at 5 Hz), requests every 0.5 s, `FS_PILOT_TIMEOUT` ≤ 3 s (ArduSub's default).
    fn default() -> Self {
        Self {
            wait: 30.0,
            duration: None,
            arm: false,
            preflight: true,
            neutral_periods: 2,
            heartbeat_stale: 2.5,
            confirm_within: 1.0,
            guard_stale: 1.0,
            retry: 0.5,
            max_pilot_timeout: 3.0,
        }
    }
}

/// Why a session's settings were refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SessionError {
    /// A duration that is not finite and positive (or too large to be a duration).
    #[error("session: `{field}` must be finite, > 0 and ≤ {max} s, got {value}")]
    Setting {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The largest accepted.
        max: f64,
    },
    /// No neutral period before the release.
    #[error("session: `neutral_periods` must be ≥ 1")]
    NoNeutral,
}

/// A heartbeat interval at most this (s) means the vehicle streams it at the requested 10 Hz.
pub const FAST_HEARTBEAT: f64 = 0.5;
/// The heartbeat's stale bound once it is fast (s): a pilot's switch out of MANUAL is then seen
/// within 0.1 s and a period, and a silent vehicle within 1 s.
pub const FAST_STALE: f64 = 1.0;

/// The longest duration a session accepts (s): a day.
pub const MAX_SECONDS: f64 = 86_400.0;

impl SessionSettings {
    /// Checks every field.
    ///
    /// # Errors
    /// The first field out of its range.
    pub fn validate(&self) -> Result<(), SessionError> {
        let mut fields = vec![
            ("wait", self.wait),
            ("heartbeat_stale", self.heartbeat_stale),
            ("confirm_within", self.confirm_within),
            ("guard_stale", self.guard_stale),
            ("retry", self.retry),
            ("max_pilot_timeout", self.max_pilot_timeout),
        ];
        if let Some(d) = self.duration {
            fields.push(("duration", d));
        }
        for (field, value) in fields {
            if !(value.is_finite() && value > 0.0 && value <= MAX_SECONDS) {
                return Err(SessionError::Setting {
                    field,
                    value,
                    max: MAX_SECONDS,
                });
            }
        }
        if self.neutral_periods == 0 {
            return Err(SessionError::NoNeutral);
        }
        Ok(())
    }
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub struct Exit {
    /// The exit status: 0 a signal or the planned end, 1 a fault or a refusal.
    pub status: u8,
    /// What ended it, in words (for stderr).
    pub message: String,
    /// The fault whose neutral ended it (None: the run never reached the vehicle).
    pub fault: Option<Fault>,
}

/// Whether to go on.
#[derive(Clone, Debug, PartialEq)]
pub enum Next {
    /// Another period.
    Continue,
    /// The run is over: the stop sequence has been sent (its last frame is in this period's).
    Exit(Exit),
}

/// One period's result.
#[derive(Clone, Debug, PartialEq)]
pub struct Period {
    /// Frames to send to the vehicle (in order).
    pub send: Vec<Vec<u8>>,
    /// The control period's record (for the log).
    pub record: Record,
    /// Whether to go on.
    pub next: Next,
}

/// A parameter the preflight reads and what it must be.
#[derive(Clone, Debug, PartialEq)]
pub struct Required {
    /// The names it may have (the first that answers counts): e.g. `SYSID_MYGCS` (ArduSub ≤ 4.6)
    /// or `MAV_GCS_SYSID` (4.7).
    pub names: Vec<String>,
    /// The rule.
    pub rule: Rule,
}

/// A parameter's rule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rule {
    /// Exactly this value.
    Equals(f32),
    /// `FS_PILOT_INPUT`: 1 (warn) or 2 (disarm) — both neutralise channels 1–6 when the pilot's
    /// input stops (`Sub::failsafe_pilot_input_check` calls `set_neutral_controls()` before the
    /// disarm); 0 disables it.
    PilotFailsafeOn,
    /// Within (0, max] (s).
    PositiveAtMost(f32),
    /// Greater than this (s) and not −1 (no timeout).
    TimeoutAbove(f32),
    /// Any value: read for the record (RC3_TRIM, named when the motors are not at rest).
    Any,
}

/// What the preflight reads for `output`: the pilot-input failsafe, its timeout, the override's
/// timeout, the ground-station id; the channel map (wrench mode) or the motors' output functions
/// and scripting (thruster mode).
pub fn required_parameters(
    output: &Output,
    gcs_system_id: u8,
    max_pilot_timeout: f64,
    keep_alive: f64,
) -> Vec<Required> {
    let one = |name: &str, rule| Required {
        names: vec![name.to_string()],
        rule,
    };
    let mut r = vec![
        one("FS_PILOT_INPUT", Rule::PilotFailsafeOn),
        one(
            "FS_PILOT_TIMEOUT",
            Rule::PositiveAtMost(max_pilot_timeout as f32),
        ),
        one("RC_OVERRIDE_TIME", Rule::TimeoutAbove(keep_alive as f32)),
        Required {
            names: vec!["SYSID_MYGCS".into(), "MAV_GCS_SYSID".into()],
            rule: Rule::Equals(f32::from(gcs_system_id)),
        },
    ];
    match output {
        Output::Wrench { .. } => {
            r.push(one("RC3_TRIM", Rule::Any));
            for (name, ch) in [
                ("RCMAP_PITCH", 1.0),
                ("RCMAP_ROLL", 2.0),
                ("RCMAP_THROTTLE", 3.0),
                ("RCMAP_YAW", 4.0),
                ("RCMAP_FORWARD", 5.0),
                ("RCMAP_LATERAL", 6.0),
            ] {
                r.push(one(name, Rule::Equals(ch)));
            }
        }
        Output::Thrusters(_) => {
            r.push(one("SCR_ENABLE", Rule::Equals(1.0)));
            for i in 1..=8u8 {
                // Motor i (SRV_Channel::k_motor1 = 33): the guard overrides these outputs; when
                // it stops, they fall back to ArduSub's own motor output (1500 µs disarmed).
                r.push(one(
                    &format!("SERVO{i}_FUNCTION"),
                    Rule::Equals(32.0 + f32::from(i)),
                ));
            }
        }
    }
    r
}

/// Whether `value` of parameter `name` obeys `rule`; the reason in words when not.
///
/// # Errors
/// The refusal, naming the parameter, its value and why it is unsafe.
pub fn check_parameter(name: &str, value: f32, rule: Rule) -> Result<(), String> {
    let ok = match rule {
        Rule::Equals(v) => value == v,
        Rule::PilotFailsafeOn => value == 1.0 || value == 2.0,
        Rule::PositiveAtMost(max) => value > 0.0 && value <= max,
        Rule::TimeoutAbove(min) => value > min,
        Rule::Any => true,
    };
    if ok {
        return Ok(());
    }
    let why = match (name, rule) {
        ("FS_PILOT_INPUT", _) => {
            "must be 1 or 2: with 0 ArduSub never neutralises a dead companion's last override (it holds it: RC_Channel::update keeps radio_in when the override lapses and no RC receiver is fitted)".to_string()
        }
        ("FS_PILOT_TIMEOUT", Rule::PositiveAtMost(max)) => format!(
            "must be in (0, {max}] s: it is how long ArduSub holds a dead companion's last override on channels 1–6"
        ),
        ("RC_OVERRIDE_TIME", Rule::TimeoutAbove(min)) => format!(
            "must be above the bridge's keep-alive {min} s (0 disables overrides; −1 never lets one lapse)"
        ),
        ("SYSID_MYGCS" | "MAV_GCS_SYSID", Rule::Equals(v)) => format!(
            "must be --gcs-system-id ({v}): ArduSub takes RC overrides only from its ground station's id"
        ),
        ("SCR_ENABLE", _) => {
            "must be 1: the thruster mode needs the guard script (dsa_guard.lua) running".into()
        }
        (n, Rule::Equals(v)) if n.starts_with("SERVO") => {
            let passthrough = (59.0..=68.0).contains(&value);
            format!(
                "must be {v} (Motor {}): the guard drives ArduSub's motor outputs{}",
                v - 32.0,
                if passthrough {
                    "; RC passthrough (RCINn) holds the last pulse forever when the companion dies"
                } else {
                    ""
                }
            )
        }
        (_, Rule::Equals(v)) => format!("must be {v} (ArduSub's default channel map)"),
        _ => "is outside its safe range".into(),
    };
    Err(format!("{name} = {value}: {why}"))
}

/// The message ids the confirmation needs streamed, the heartbeat's, and AUTOPILOT_VERSION's.
const HEARTBEAT_ID: u32 = 0;
const AUTOPILOT_VERSION_ID: u32 = 148;
const RC_CHANNELS_ID: u32 = 65;
const SERVO_OUTPUT_RAW_ID: u32 = 36;

/// The stop sequence in progress.
#[derive(Clone, Debug, PartialEq)]
struct Stopping {
    /// Neutral periods still to send.
    left: usize,
    /// How the run ends.
    exit: Exit,
}

/// A run of the bridge (see the module docs).
pub struct Session {
    bridge: Bridge,
    settings: SessionSettings,
    required: Vec<Required>,
    started: Option<f64>,
    pinned: Option<Source>,
    intruder: bool,
    next_heartbeat: f64,
    next_arm: f64,
    next_request: f64,
    requested_interval: bool,
    stopping: Option<Stopping>,
    /// Commands sent while flying: (when, the echo they should produce).
    sent: VecDeque<(f64, [u16; 8])>,
    commanding_since: Option<f64>,
    confirmed_at: Option<f64>,
    echo_seen: f64,
    /// Position (or odometry) arrivals seen, for the start timeout's rate.
    state_arrivals: (u64, Option<f64>, f64),
    /// The mission's time at the last period.
    last_t: Option<f64>,
    /// An override has gone out on the vehicle's channels (a command, or a neutral).
    overridden: bool,
    /// ArduSub's own motor output seen at rest (see [`Session::at_rest_check`]), or why not.
    at_rest: AtRest,
    /// When the waiting neutral first went out.
    neutral_since: Option<f64>,
}

/// The check of ArduSub's own motor output at rest, before a start.
#[derive(Clone, Debug, PartialEq)]
enum AtRest {
    /// Not seen yet.
    Unknown,
    /// Every motor at neutral.
    Neutral,
    /// A motor that is not: why, in words.
    Refused(String),
}

/// How far (µs) ArduSub's motor output at rest may be from 1500 (the T200's dead band is ±25 µs).
pub const AT_REST_TOLERANCE: u16 = 25;

impl core::fmt::Debug for Session {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Session")
            .field("bridge", &self.bridge)
            .field("settings", &self.settings)
            .field("pinned", &self.pinned)
            .field("stopping", &self.stopping)
            .finish_non_exhaustive()
    }
}

impl Session {
    /// A session around `bridge`.
    ///
    /// # Errors
    /// A setting out of its range.
    pub fn new(bridge: Bridge, settings: SessionSettings) -> Result<Self, SessionError> {
        settings.validate()?;
        let b = bridge.settings();
        let required = if settings.preflight && !b.dry_run {
            required_parameters(
                bridge.output(),
                b.gcs_system_id,
                settings.max_pilot_timeout,
                b.keep_alive,
            )
        } else {
            Vec::new()
        };
        Ok(Self {
            bridge,
            settings,
            required,
            started: None,
            pinned: None,
            intruder: false,
            next_heartbeat: 0.0,
            next_arm: 0.0,
            next_request: 0.0,
            requested_interval: false,
            stopping: None,
            sent: VecDeque::with_capacity(64),
            commanding_since: None,
            confirmed_at: None,
            echo_seen: f64::NEG_INFINITY,
            state_arrivals: (0, None, f64::NEG_INFINITY),
            last_t: None,
            overridden: false,
            at_rest: AtRest::Unknown,
            neutral_since: None,
        })
    }

    /// The bridge (its telemetry, phase, controller).
    pub fn bridge(&self) -> &Bridge {
        &self.bridge
    }

    /// The parameters the preflight reads.
    pub fn required(&self) -> &[Required] {
        &self.required
    }

    /// Where replies go: the pinned vehicle's address (UDP), None before it is heard or on a
    /// stream.
    pub fn reply_to(&self) -> Option<SocketAddr> {
        match self.pinned {
            Some(Source::Address(a)) => Some(a),
            _ => None,
        }
    }

    /// Bytes that arrived at `now` (s) from `source`: a datagram, or a chunk of the stream.
    pub fn receive(&mut self, bytes: &[u8], source: Source, now: f64) {
        let from_vehicle = match source {
            Source::Address(_) => self.bridge.receive(bytes, now),
            Source::Stream => self.bridge.receive_stream(bytes, now),
        };
        if from_vehicle == 0 {
            return;
        }
        match self.pinned {
            None => self.pinned = Some(source),
            Some(p) if p != source => self.intruder = true,
            Some(_) => {}
        }
    }

    /// Something outside the session went wrong (a signal, an I/O error, a panic the caller
    /// caught): the stop sequence starts at the next period.
    pub fn fail(&mut self, fault: Fault) {
        self.bridge.trip(fault);
    }

    /// The stop sequence at once — neutral (twice) and the release — for a caller that cannot run
    /// more periods (after a panic); empty before the vehicle is heard or in a dry run.
    pub fn emergency(&mut self) -> Vec<Vec<u8>> {
        let mut out: Vec<Vec<u8>> = Vec::new();
        for _ in 0..self.settings.neutral_periods.max(1) {
            out.extend(self.bridge.neutral());
        }
        out.extend(self.bridge.release());
        out
    }

    /// One control period at `now` (s, monotonic).
    pub fn period(&mut self, now: f64) -> Period {
        let started = *self.started.get_or_insert(now);
        self.watch(now);
        let tick = self.bridge.tick(now);
        let mut send = tick.send;
        let record = tick.record;
        self.last_t = record.t;
        self.overridden |= record.channels.is_some() || record.motors.is_some();
        if matches!(record.phase, Phase::Waiting { .. })
            && (record.channels.is_some() || record.motors.is_some())
        {
            self.neutral_since.get_or_insert(now);
        }
        if let Some(stop) = self.stopping.as_mut() {
            // The stop sequence: neutral every period, then the release and the exit.
            if stop.left == 0 {
                send.extend(self.bridge.release());
                let exit = stop.exit.clone();
                return Period {
                    send,
                    record,
                    next: Next::Exit(exit),
                };
            }
            stop.left -= 1;
            if send.is_empty() {
                send.extend(self.bridge.neutral());
            }
            return Period {
                send,
                record,
                next: Next::Continue,
            };
        }
        self.remember_command(&record, now);
        self.requests(now, &mut send);
        if let Phase::Neutral(fault) = record.phase {
            self.begin_stop(fault, &mut send);
        } else if let Some(refusal) = self.refusal(now, started) {
            let exit = Exit {
                status: 1,
                message: refusal,
                fault: None,
            };
            if !self.overridden {
                // Nothing was ever sent on the vehicle's channels: leave them as they are (a
                // pilot may be flying it).
                return Period {
                    send,
                    record,
                    next: Next::Exit(exit),
                };
            }
            // The waiting neutral went out: end through the same sequence.
            self.bridge.trip(Fault::VehicleNotReady);
            self.stopping = Some(Stopping {
                left: self.settings.neutral_periods.saturating_sub(1),
                exit,
            });
            send.extend(self.bridge.neutral());
            // ArduSub's own output is not at rest and the bridge armed the vehicle (--arm):
            // disarm it (its motors then get 1500 µs, `AP_Motors6DOF::output_to_motors`).
            if matches!(self.at_rest, AtRest::Refused(_))
                && self.settings.arm
                && let Some(v) = self.bridge.telemetry().vehicle
            {
                let m = link::command(v, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, [0.0, 0.0, 0.0]);
                send.extend(self.bridge.message(&m));
            }
        }
        Period {
            send,
            record,
            next: Next::Continue,
        }
    }

    fn begin_stop(&mut self, fault: Fault, send: &mut Vec<Vec<u8>>) {
        let detail = match (fault, self.bridge.last_error()) {
            (Fault::Controller, Some(e)) => format!("{fault} ({e})"),
            _ => fault.to_string(),
        };
        self.stopping = Some(Stopping {
            left: self.settings.neutral_periods.saturating_sub(1),
            exit: Exit {
                status: fault.exit_status(),
                message: format!("neutral: {detail}"),
                fault: Some(fault),
            },
        });
        if send.is_empty() {
            send.extend(self.bridge.neutral());
        }
    }

    /// The checks before the tick: faults to trip, and whether the bridge may start.
    fn watch(&mut self, now: f64) {
        let flying = self.bridge.phase() == Phase::Flying;
        let t = self.bridge.telemetry();
        let mut fault = None;
        if self.intruder || t.second_vehicle.is_some() {
            fault = Some(Fault::SecondVehicle);
        }
        let heartbeat_age = t.heartbeat_at.map_or(f64::INFINITY, |h| now - h);
        let bound = self.heartbeat_bound();
        let heartbeat_ok = heartbeat_age <= bound;
        if flying && !heartbeat_ok {
            fault = fault.or(Some(Fault::StaleHeartbeat {
                age: heartbeat_age,
                bound,
            }));
        }
        let guard_age = self.guard_age(now);
        let guard_ok = guard_age.is_none_or(|a| a <= self.settings.guard_stale);
        if flying && !guard_ok {
            fault = fault.or(Some(Fault::GuardLost {
                age: guard_age.unwrap_or(f64::INFINITY),
            }));
        }
        if flying && let Some(path) = self.unconfirmed(now) {
            fault = fault.or(Some(Fault::NotApplied(path)));
        }
        if let (Some(d), Some(t)) = (self.settings.duration, self.last_t)
            && flying
            && t + 0.5 * self.bridge.controller().period() >= d
        {
            fault = fault.or(Some(Fault::Ended));
        }
        self.count_state_arrivals();
        let permit = self.pinned.is_some()
            && fault.is_none()
            && heartbeat_ok
            && guard_ok
            && self.preflight_missing().is_empty();
        self.bridge.set_permit(permit);
        self.at_rest_check();
        let at_rest = self.at_rest == AtRest::Neutral;
        self.bridge.set_start_permit(at_rest);
        // The wrench mode sends neutral to see what ArduSub's mixer makes of it; the thruster
        // mode only once ArduSub's own output was seen at rest (the guard then re-arms on it).
        let thrusters = matches!(self.bridge.output(), Output::Thrusters(_));
        self.bridge.set_hold_neutral(!thrusters || at_rest);
        if let Some(f) = fault {
            self.bridge.trip(f);
        }
    }

    /// The vehicle's heartbeat comes at least every [`FAST_HEARTBEAT`] s (it honoured the request).
    fn fast_heartbeat(&self) -> bool {
        self.bridge
            .telemetry()
            .heartbeat_interval
            .is_some_and(|i| i <= FAST_HEARTBEAT)
    }

    /// The heartbeat's stale bound: the setting, or [`FAST_STALE`] once the heartbeat is fast.
    fn heartbeat_bound(&self) -> f64 {
        if self.fast_heartbeat() {
            self.settings.heartbeat_stale.min(FAST_STALE)
        } else {
            self.settings.heartbeat_stale
        }
    }

    /// ArduSub's own motor output at rest, before a start (a dry run skips it): SERVO_OUTPUT_RAW's
    /// outputs 1–8 must all be within [`AT_REST_TOLERANCE`] of 1500 µs while the vehicle is armed
    /// in MANUAL with neutral pilot inputs — in the wrench mode after the bridge's neutral override
    /// is echoed on channels 1–6 (RC_CHANNELS), in the thruster mode while the guard is neutral
    /// (the output the guard falls back to). This is what settles the MANUAL throttle mapping on
    /// the vehicle itself, whatever the revision: most revisions of `ModeManual::run`
    /// (`ArduSub/mode_manual.cpp`) pass `(norm_input() + 1) / 2` to `set_throttle` (neutral at
    /// RC3_TRIM = 1500), `Sub::manual_run` (`control_manual.cpp`) and one `mode_manual.cpp`
    /// revision `norm_input()` (neutral only with RC3_TRIM at the bottom); a mapping that
    /// disagrees with 1500 µs = no thrust shows here as the vertical motors at 1100 or 1900 µs.
    fn at_rest_check(&mut self) {
        if !self.settings.preflight || self.bridge.settings().dry_run {
            self.at_rest = AtRest::Neutral;
        }
        if self.at_rest != AtRest::Unknown {
            return;
        }
        let t = self.bridge.telemetry();
        if !(t.armed && t.mode == Some(MODE_MANUAL) && self.preflight_missing().is_empty()) {
            return;
        }
        let Some(outputs) = t.servo_outputs else {
            return;
        };
        let since = match self.bridge.output() {
            Output::Wrench { .. } => {
                // The bridge's neutral, echoed: an RC_CHANNELS after it went out, 1500 on 1–6.
                let (Some(sent), Some(echo)) = (self.neutral_since, t.rc_channels) else {
                    return;
                };
                if echo.at <= sent || echo.value[..6].iter().any(|&c| c != 1500) {
                    return;
                }
                echo.at
            }
            Output::Thrusters(_) => {
                if t.guard.is_none_or(|g| g.value != link::GUARD_NEUTRAL) {
                    return;
                }
                t.guard.map_or(f64::INFINITY, |g| g.at) - 1.0
            }
        };
        // The same burst as the echo (ArduSub sends both in its RC_CHANNELS stream), or later.
        if outputs.at < since {
            return;
        }
        let off: Vec<String> = outputs
            .value
            .iter()
            .enumerate()
            .filter(|(_, p)| p.abs_diff(1500) > AT_REST_TOLERANCE)
            .map(|(i, p)| format!("MOT_{} at {p} µs", i + 1))
            .collect();
        self.at_rest = if off.is_empty() {
            AtRest::Neutral
        } else {
            let trim = t
                .params
                .get("RC3_TRIM")
                .map_or("not read".into(), |v| format!("{v}"));
            AtRest::Refused(format!(
                "ArduSub's own motor output is not neutral at rest ({}; armed in MANUAL, {}): a pilot input on channels 1–6, or this release's MANUAL throttle mapping and RC3_TRIM = {trim} disagree with the wrench mode's model (1500 µs = no thrust). Disarm the vehicle",
                off.join(", "),
                if matches!(self.bridge.output(), Output::Wrench { .. }) {
                    "the bridge's neutral applied"
                } else {
                    "the guard neutral"
                }
            ))
        };
    }

    /// The guard's report's age, in the thruster mode (None: no guard needed).
    fn guard_age(&self, now: f64) -> Option<f64> {
        if !matches!(self.bridge.output(), Output::Thrusters(_)) || self.bridge.settings().dry_run {
            return None;
        }
        Some(
            self.bridge
                .telemetry()
                .guard
                .as_ref()
                .map_or(f64::INFINITY, |g| now - g.at),
        )
    }

    fn count_state_arrivals(&mut self) {
        let t = self.bridge.telemetry();
        let at = t
            .position
            .as_ref()
            .map(|p| p.at)
            .into_iter()
            .chain(t.odometry.as_ref().map(|o| o.at))
            .fold(f64::NEG_INFINITY, f64::max);
        let (count, first, last) = &mut self.state_arrivals;
        if at > *last {
            *count += 1;
            first.get_or_insert(at);
            *last = at;
        }
    }

    /// The command path that has gone unconfirmed too long, while flying (None in a dry run).
    fn unconfirmed(&mut self, now: f64) -> Option<CommandPath> {
        let since = self.commanding_since?;
        if self.bridge.settings().dry_run {
            return None;
        }
        let (path, echo) = self.echo();
        if let Some((at, value)) = echo
            && at > self.echo_seen
        {
            self.echo_seen = at;
            let window = self.settings.confirm_within + 0.2;
            if self
                .sent
                .iter()
                .any(|(t, v)| *v == value && now - t <= window)
            {
                self.confirmed_at = Some(now);
            }
        }
        let last = self.confirmed_at.unwrap_or(since).max(since);
        (now - last > self.settings.confirm_within).then_some(path)
    }

    /// The echo of the output's command path: its arrival and the values to compare.
    fn echo(&self) -> (CommandPath, Option<(f64, [u16; 8])>) {
        let t: &Telemetry = self.bridge.telemetry();
        match self.bridge.output() {
            Output::Wrench { .. } => (
                CommandPath::Overrides,
                t.rc_channels.map(|c| {
                    let mut v = [0u16; 8];
                    v[..6].copy_from_slice(&c.value[..6]);
                    (c.at, v)
                }),
            ),
            Output::Thrusters(_) => (
                CommandPath::MotorOutputs,
                t.servo_outputs.map(|o| (o.at, o.value)),
            ),
        }
    }

    /// Keeps what a flying period sent (the echo it should produce).
    fn remember_command(&mut self, record: &Record, now: f64) {
        if record.phase != Phase::Flying {
            return;
        }
        self.commanding_since.get_or_insert(now);
        let value = match (record.channels, record.motors) {
            (Some(c), _) => {
                let mut v = [0u16; 8];
                v[..6].copy_from_slice(&c);
                v
            }
            (None, Some(m)) => m,
            (None, None) => return,
        };
        if self.sent.len() == self.sent.capacity() {
            self.sent.pop_front();
        }
        self.sent.push_back((now, value));
    }

    /// The parameters not answered yet (their first names).
    fn preflight_missing(&self) -> Vec<String> {
        let params = &self.bridge.telemetry().params;
        self.required
            .iter()
            .filter(|r| !r.names.iter().any(|n| params.contains_key(n)))
            .map(|r| r.names.join(" or "))
            .collect()
    }

    /// The first parameter answered with an unsafe value.
    fn preflight_refusal(&self) -> Option<String> {
        let params = &self.bridge.telemetry().params;
        self.required.iter().find_map(|r| {
            r.names.iter().find_map(|n| {
                params
                    .get(n)
                    .and_then(|v| check_parameter(n, *v, r.rule).err())
            })
        })
    }

    /// Why a run that has not flown must end now, if it must.
    fn refusal(&self, now: f64, started: f64) -> Option<String> {
        if let Some(r) = self.preflight_refusal() {
            return Some(format!("refused by the preflight: {r}"));
        }
        if let AtRest::Refused(r) = &self.at_rest {
            return Some(format!("refused by the preflight: {r}"));
        }
        if self.bridge.mission_started() || now - started < self.settings.wait {
            return None;
        }
        Some(format!(
            "the mission did not start within {} s: {}",
            self.settings.wait,
            self.why_not_started(now)
        ))
    }

    fn why_not_started(&self, now: f64) -> String {
        let t = self.bridge.telemetry();
        let Some(_) = t.vehicle else {
            return "no ArduSub vehicle heard".into();
        };
        let missing = self.preflight_missing();
        if !missing.is_empty() {
            return format!(
                "the vehicle did not answer the preflight's parameters: {}",
                missing.join(", ")
            );
        }
        if self
            .guard_age(now)
            .is_some_and(|a| a > self.settings.guard_stale)
        {
            return "the thruster mode's guard (dsa_guard.lua) does not answer: install it in APM/scripts, SCR_ENABLE = 1, reboot".into();
        }
        if t.heartbeat_at
            .is_none_or(|h| now - h > self.heartbeat_bound())
        {
            return "the vehicle's HEARTBEAT stopped".into();
        }
        if !t.armed || t.mode != Some(MODE_MANUAL) {
            return format!(
                "the vehicle is not armed in MANUAL (armed: {}, mode: {:?}; arm it, or pass --arm)",
                t.armed, t.mode
            );
        }
        if self.at_rest == AtRest::Unknown {
            return "ArduSub's motor output at rest was not seen (SERVO_OUTPUT_RAW, and RC_CHANNELS in the wrench mode: SRn_RC_CHAN)".into();
        }
        let (count, first, last) = self.state_arrivals;
        match first {
            Some(first) if count >= 2 && last > first => {
                let hz = (count - 1) as f64 / (last - first);
                let needed = 1.0 / self.bridge.settings().stale_after;
                format!(
                    "telemetry too slow: a state (LOCAL_POSITION_NED or ODOMETRY) at {hz:.1} Hz; it must be fresher than {} s at every period (≥ {needed:.1} Hz; SRn_POSITION)",
                    self.bridge.settings().stale_after
                )
            }
            _ => "no usable state (ATTITUDE with LOCAL_POSITION_NED, or ODOMETRY)".into(),
        }
    }

    /// The companion's heartbeat, the preflight's and the confirmation's requests, arming.
    fn requests(&mut self, now: f64, send: &mut Vec<Vec<u8>>) {
        let Some(vehicle) = self.bridge.telemetry().vehicle else {
            return;
        };
        if now >= self.next_heartbeat {
            self.next_heartbeat = now + 1.0;
            send.extend(self.bridge.heartbeat());
        }
        if now >= self.next_request {
            self.next_request = now + self.settings.retry;
            for name in self.unasked_names() {
                let m = link::param_request(vehicle, &name);
                send.extend(self.bridge.message(&m));
            }
            self.stream_requests(vehicle, send);
        }
        self.arming(vehicle, now, send);
    }

    /// The names of the required parameters not answered yet (every alternative name).
    fn unasked_names(&self) -> Vec<String> {
        let params = &self.bridge.telemetry().params;
        self.required
            .iter()
            .filter(|r| !r.names.iter().any(|n| params.contains_key(n)))
            .flat_map(|r| r.names.iter().cloned())
            .collect()
    }

    /// MAV_CMD_SET_MESSAGE_INTERVAL for the confirmation's echo (10 Hz) until it streams, and for
    /// the HEARTBEAT (10 Hz: ArduPilot keeps it among its `deferred_message`s, whose interval
    /// `GCS_MAVLINK::set_ap_message_interval` sets, so armed and mode come ten times as often) until
    /// it comes faster than [`FAST_HEARTBEAT`].
    fn stream_requests(&mut self, vehicle: VehicleId, send: &mut Vec<Vec<u8>>) {
        if self.bridge.telemetry().firmware.is_none() {
            // MAV_CMD_REQUEST_MESSAGE (common.xml, 512): the firmware's version, for the record.
            let m = link::command(
                vehicle,
                MavCmd::MAV_CMD_REQUEST_MESSAGE,
                [AUTOPILOT_VERSION_ID as f32, 0.0, 0.0],
            );
            send.extend(self.bridge.message(&m));
        }
        if !self.fast_heartbeat() {
            let m = link::message_interval(vehicle, HEARTBEAT_ID, 100_000.0);
            send.extend(self.bridge.message(&m));
        }
        let (_, echo) = self.echo();
        if echo.is_some() && self.requested_interval {
            return;
        }
        self.requested_interval = true;
        let ids: &[u32] = match self.bridge.output() {
            Output::Wrench { .. } => &[RC_CHANNELS_ID, SERVO_OUTPUT_RAW_ID],
            Output::Thrusters(_) => &[SERVO_OUTPUT_RAW_ID],
        };
        for &id in ids {
            let m = link::message_interval(vehicle, id, 100_000.0);
            send.extend(self.bridge.message(&m));
        }
    }

    fn arming(&mut self, vehicle: VehicleId, now: f64, send: &mut Vec<Vec<u8>>) {
        let t = self.bridge.telemetry();
        let ready = t.armed && t.mode == Some(MODE_MANUAL);
        if !self.settings.arm
            || ready
            || now < self.next_arm
            || !self.preflight_missing().is_empty()
            || matches!(self.bridge.phase(), Phase::Neutral(_))
        {
            return;
        }
        self.next_arm = now + 1.0;
        let m = if t.mode == Some(MODE_MANUAL) {
            link::command(
                vehicle,
                MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                [1.0, 0.0, 0.0],
            )
        } else {
            // MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, ArduSub's MANUAL.
            link::command(
                vehicle,
                MavCmd::MAV_CMD_DO_SET_MODE,
                [1.0, MODE_MANUAL as f32, 0.0],
            )
        };
        send.extend(self.bridge.message(&m));
    }
}
