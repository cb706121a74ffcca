//! The session's policies with faults injected, frame by frame: every way out ends with neutral
//! for the stated periods, then the release, then the documented exit status; one vehicle; the
//! preflight's refusals; the confirmation of the command path; the guard; the start timeout.
//!
//! The vehicle here is a hand-written stand-in that answers as ArduSub's sources read
//! (`GCS_MAVLINK_Sub::handle_message` takes overrides only from `SYSID_MYGCS`; RC_CHANNELS
//! reports the channels' `radio_in`, the override while one is fresh; PARAM_VALUE answers
//! PARAM_REQUEST_READ by name; the guard script reports `DSAGUARD` and drives outputs 1–8).

use ardusub_link::bridge::{Bridge, Mission, Settings};
use ardusub_link::link::{self, GUARD_FOLLOWING, GUARD_NAME, GUARD_NEUTRAL};
use ardusub_link::mixer::WrenchMap;
use ardusub_link::session::{
    Next, Period, Rule, Session, SessionSettings, Source, check_parameter,
};
use ardusub_link::thrusters::ThrusterMap;
use ardusub_link::watchdog::{CommandPath, Fault, Phase};
use mavlink::MavHeader;
use mavlink::dialects::ardupilotmega::{
    ATTITUDE_DATA, HEARTBEAT_DATA, LOCAL_POSITION_NED_DATA, MavAutopilot, MavMessage, MavModeFlag,
    MavParamType, MavState, MavType, NAMED_VALUE_FLOAT_DATA, PARAM_VALUE_DATA, RC_CHANNELS_DATA,
    SERVO_OUTPUT_RAW_DATA,
};
use sg_adaptive::{Controller, ControllerConfig};
use std::collections::BTreeMap;
use std::net::SocketAddr;
use thruster_allocation::AllocatorKind;
use vehicle_dynamics::VehicleModel;

const H: f64 = 0.1;

fn addr(port: u16) -> Source {
    Source::Address(SocketAddr::from(([127, 0, 0, 1], port)))
}

/// ArduSub as its sources read, from a pose held still.
struct Sub {
    system: u8,
    boot_ms: u32,
    armed: bool,
    mode: u32,
    seq: u8,
    params: BTreeMap<String, f32>,
    /// Requests to answer at the next period.
    asked: Vec<String>,
    /// The channels' radio_in (1–18): the last override from the ground station's id.
    radio_in: [u16; 18],
    /// The motors' outputs 1–8 (the guard's pulses, or 1500).
    outputs: [u16; 8],
    /// Apply overrides (false: a vehicle that ignores the bridge).
    obeys: bool,
    /// Send RC_CHANNELS / SERVO_OUTPUT_RAW.
    echoes: bool,
    /// The guard script runs and reports.
    guard: bool,
    /// The guard follows (after three neutral commands, as the script).
    following: bool,
    neutrals: u32,
    /// Send heartbeats (every `heartbeat_every` periods: 1 is the 10 Hz the bridge asks for).
    heartbeats: bool,
    heartbeat_every: u32,
    /// Send a position every this many periods (1: 10 Hz).
    position_every: u32,
    period: u32,
    /// The depth (m), sinking by `sink` each period (so that the controller commands thrust).
    z: f32,
    sink: f32,
}

impl Sub {
    fn new(thrusters: bool) -> Self {
        let mut params: BTreeMap<String, f32> = [
            ("FS_PILOT_INPUT", 2.0),
            ("FS_PILOT_TIMEOUT", 3.0),
            ("RC_OVERRIDE_TIME", 3.0),
            ("SYSID_MYGCS", 255.0),
            ("RC3_TRIM", 1500.0),
            ("RCMAP_PITCH", 1.0),
            ("RCMAP_ROLL", 2.0),
            ("RCMAP_THROTTLE", 3.0),
            ("RCMAP_YAW", 4.0),
            ("RCMAP_FORWARD", 5.0),
            ("RCMAP_LATERAL", 6.0),
            ("SCR_ENABLE", 1.0),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        for i in 1..=8u8 {
            params.insert(format!("SERVO{i}_FUNCTION"), 32.0 + f32::from(i));
        }
        Self {
            system: 1,
            boot_ms: 60_000,
            armed: true,
            mode: link::MODE_MANUAL,
            seq: 0,
            params,
            asked: Vec::new(),
            radio_in: [1500; 18],
            outputs: [1500; 8],
            obeys: true,
            echoes: true,
            guard: thrusters,
            following: false,
            neutrals: 0,
            heartbeats: true,
            heartbeat_every: 1,
            position_every: 1,
            period: 0,
            z: 5.0,
            sink: 0.01,
        }
    }

    fn frame(&mut self, m: &MavMessage) -> Vec<u8> {
        self.seq = self.seq.wrapping_add(1);
        let h = MavHeader {
            system_id: u32::from(self.system),
            component_id: 1,
            sequence: self.seq,
        };
        link::encode(&h, m).expect("encodes")
    }

    /// What the bridge sent, as ArduSub would take it.
    fn take(&mut self, frames: &[Vec<u8>]) {
        for f in frames {
            let (header, msg) = decode(f);
            if header.system_id != 255 {
                continue; // GCS_MAVLINK_Sub::handle_message: the ground station's id only
            }
            match msg {
                MavMessage::PARAM_REQUEST_READ(r) => {
                    self.asked
                        .push(r.param_id.to_str().expect("ascii").to_string());
                }
                MavMessage::RC_CHANNELS_OVERRIDE(o) if self.obeys => {
                    let c = channels(&o);
                    for (i, v) in c.iter().enumerate() {
                        let release = if i < 8 { 0 } else { 65534 };
                        if *v == release {
                            self.radio_in[i] = 1500;
                        } else if *v != 65535 && !(i >= 8 && *v == 0) {
                            self.radio_in[i] = *v;
                        }
                    }
                    if self.guard && !self.following {
                        let neutral = self.radio_in[8..16].iter().all(|&p| p == 1500);
                        self.neutrals = if neutral { self.neutrals + 1 } else { 0 };
                        self.following = self.neutrals >= 3;
                    }
                    if self.guard && self.armed && self.following {
                        self.outputs.copy_from_slice(&self.radio_in[8..16]);
                    }
                }
                _ => {}
            }
        }
    }

    /// One period's telemetry, one datagram each.
    fn period(&mut self) -> Vec<Vec<u8>> {
        self.boot_ms += 100;
        self.period += 1;
        self.z += self.sink;
        let mut out = Vec::new();
        if self.heartbeats && self.period.is_multiple_of(self.heartbeat_every) {
            let hb = heartbeat(self.armed, self.mode);
            out.push(self.frame(&hb));
        }
        let att = MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: self.boot_ms,
            ..ATTITUDE_DATA::default()
        });
        out.push(self.frame(&att));
        if self.period.is_multiple_of(self.position_every) {
            let pos = MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                time_boot_ms: self.boot_ms,
                z: self.z,
                vz: self.sink * 10.0,
                ..LOCAL_POSITION_NED_DATA::default()
            });
            out.push(self.frame(&pos));
        }
        for name in std::mem::take(&mut self.asked) {
            if let Some(v) = self.params.get(&name).copied() {
                let m = MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
                    param_value: v,
                    param_count: 900,
                    param_index: 0,
                    param_id: name.as_str().into(),
                    param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
                });
                out.push(self.frame(&m));
            }
        }
        if self.echoes {
            let c = self.radio_in;
            let rc = MavMessage::RC_CHANNELS(RC_CHANNELS_DATA {
                time_boot_ms: self.boot_ms,
                chan1_raw: c[0],
                chan2_raw: c[1],
                chan3_raw: c[2],
                chan4_raw: c[3],
                chan5_raw: c[4],
                chan6_raw: c[5],
                chancount: 16,
                ..RC_CHANNELS_DATA::default()
            });
            out.push(self.frame(&rc));
            let o = self.outputs;
            let servo = MavMessage::SERVO_OUTPUT_RAW(SERVO_OUTPUT_RAW_DATA {
                servo1_raw: o[0],
                servo2_raw: o[1],
                servo3_raw: o[2],
                servo4_raw: o[3],
                servo5_raw: o[4],
                servo6_raw: o[5],
                servo7_raw: o[6],
                servo8_raw: o[7],
                ..SERVO_OUTPUT_RAW_DATA::default()
            });
            out.push(self.frame(&servo));
        }
        if self.guard {
            let g = MavMessage::NAMED_VALUE_FLOAT(NAMED_VALUE_FLOAT_DATA {
                time_boot_ms: self.boot_ms,
                value: if self.following {
                    GUARD_FOLLOWING
                } else {
                    GUARD_NEUTRAL
                },
                name: GUARD_NAME.into(),
            });
            out.push(self.frame(&g));
        }
        out
    }
}

fn heartbeat(armed: bool, mode: u32) -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: mode,
        mavtype: MavType::MAV_TYPE_SUBMARINE,
        autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        base_mode: if armed {
            MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
        } else {
            MavModeFlag::empty()
        },
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

fn decode(frame: &[u8]) -> (MavHeader, MavMessage) {
    let mut r = mavlink::MavlinkReader::new(frame);
    r.read_any_message::<MavMessage>().expect("one frame")
}

fn channels(o: &mavlink::dialects::ardupilotmega::RC_CHANNELS_OVERRIDE_DATA) -> [u16; 18] {
    link::override_channels_of(o)
}

/// The overrides among a period's frames.
fn overrides(p: &Period) -> Vec<[u16; 18]> {
    p.send
        .iter()
        .filter_map(|f| match decode(f).1 {
            MavMessage::RC_CHANNELS_OVERRIDE(o) => Some(channels(&o)),
            _ => None,
        })
        .collect()
}

fn controller() -> Controller {
    let m = *vehicle_dynamics::Vehicle::bluerov2_heavy_wu2018().mass_matrix();
    Controller::new(&ControllerConfig::robust(), &m).expect("robust")
}

fn session(thrusters: bool, s: SessionSettings) -> Session {
    let output = if thrusters {
        ThrusterMap::bluerov2_heavy(16.0, AllocatorKind::BoxLeastSquares, 9, [false; 8])
            .expect("16 V")
            .into()
    } else {
        WrenchMap::bluerov2_heavy(16.0).expect("16 V").into()
    };
    let bridge =
        Bridge::new(Settings::default(), controller(), output, Mission::Hold).expect("valid");
    Session::new(bridge, s).expect("valid")
}

/// A run: `periods` periods, the vehicle's telemetry 20 ms into each from `source`, the session's
/// frames taken by the vehicle; `inject` may change either before each period (its argument is
/// the period's index). Stops at the exit.
struct Run {
    periods: Vec<Period>,
    now: f64,
}

fn run(
    s: &mut Session,
    v: &mut Sub,
    periods: usize,
    mut inject: impl FnMut(usize, &mut Session, &mut Sub),
) -> Run {
    let mut out = Run {
        periods: Vec::new(),
        now: 0.0,
    };
    for k in 0..periods {
        inject(k, s, v);
        for d in v.period() {
            s.receive(&d, addr(14550), out.now + 0.02);
        }
        out.now += H;
        let p = s.period(out.now);
        v.take(&p.send);
        let exit = matches!(p.next, Next::Exit(_));
        out.periods.push(p);
        if exit {
            break;
        }
    }
    out
}

fn exit_of(r: &Run) -> &ardusub_link::session::Exit {
    match &r.periods.last().expect("a period").next {
        Next::Exit(e) => e,
        Next::Continue => panic!("the run did not end"),
    }
}

fn first_flying(r: &Run) -> usize {
    r.periods
        .iter()
        .position(|p| p.record.phase == Phase::Flying)
        .expect("it flew")
}

/// The safe-stop sequence, read from the frames: from the period whose tick went neutral, each
/// period sends neutral on the mode's channels, and the last period sends the release; returns
/// how many periods the sequence took.
fn assert_safe_stop(r: &Run, thrusters: bool) -> usize {
    let start = r
        .periods
        .iter()
        .position(|p| matches!(p.record.phase, Phase::Neutral(_)))
        .expect("went neutral");
    let tail = &r.periods[start..];
    let (first, len) = if thrusters { (8, 8) } else { (0, 6) };
    for p in &tail[..tail.len() - 1] {
        let o = overrides(p);
        assert!(!o.is_empty(), "a neutral period sent no override");
        for c in o {
            assert!(c[first..first + len].iter().all(|&x| x == 1500), "{c:?}");
        }
    }
    let last = overrides(tail.last().expect("last"));
    let release = if thrusters { 65534 } else { 0 };
    assert!(
        last.iter()
            .any(|c| c[first..first + len].iter().all(|&x| x == release)),
        "the last period released nothing: {last:?}"
    );
    tail.len()
}

#[test]
fn a_normal_run_flies_after_its_preflight_and_ends_at_its_duration_through_the_stop_sequence() {
    let mut s = session(
        false,
        SessionSettings {
            duration: Some(3.0),
            ..SessionSettings::default()
        },
    );
    let mut v = Sub::new(false);
    let r = run(&mut s, &mut v, 100, |_, _, _| {});
    let e = exit_of(&r);
    assert_eq!((e.status, e.fault), (0, Some(Fault::Ended)), "{e:?}");
    // The preflight asked for every required parameter, and a start waited for the answers.
    for name in [
        "FS_PILOT_INPUT",
        "FS_PILOT_TIMEOUT",
        "RC_OVERRIDE_TIME",
        "SYSID_MYGCS",
    ] {
        assert!(v.params.contains_key(name));
    }
    let fly = first_flying(&r);
    assert!((10..=13).contains(&fly), "started at period {fly}");
    assert_eq!(assert_safe_stop(&r, false), 3); // neutral, neutral, release
}

#[test]
fn a_signal_a_receive_error_and_a_send_error_each_end_through_the_same_sequence() {
    for (fault, status) in [
        (Fault::Signal, 0),
        (
            Fault::Io {
                kind: std::io::ErrorKind::ConnectionRefused,
                receiving: true,
            },
            1,
        ),
        (
            Fault::Io {
                kind: std::io::ErrorKind::BrokenPipe,
                receiving: false,
            },
            1,
        ),
    ] {
        let mut s = session(false, SessionSettings::default());
        let mut v = Sub::new(false);
        let r = run(&mut s, &mut v, 60, |k, s, _| {
            if k == 30 {
                s.fail(fault);
            }
        });
        let e = exit_of(&r);
        assert_eq!((e.status, e.fault), (status, Some(fault)), "{e:?}");
        assert_eq!(assert_safe_stop(&r, false), 3);
        // Neutral in the very period after the fault.
        assert_eq!(r.periods.len(), 31 + 2);
    }
}

#[test]
fn the_same_holds_in_the_thruster_mode_on_the_motor_channels() {
    let mut s = session(true, SessionSettings::default());
    let mut v = Sub::new(true);
    let r = run(&mut s, &mut v, 60, |k, s, _| {
        if k == 30 {
            s.fail(Fault::Signal);
        }
    });
    first_flying(&r);
    assert_eq!(exit_of(&r).status, 0);
    assert_eq!(assert_safe_stop(&r, true), 3);
    // While waiting armed in MANUAL it held the guard at neutral (the guard re-arms on it).
    let waiting = &r.periods[..first_flying(&r)];
    assert!(waiting.iter().any(|p| !overrides(p).is_empty()));
    for p in waiting {
        for c in overrides(p) {
            assert!(c[8..16].iter().all(|&x| x == 1500), "{c:?}");
        }
    }
}

#[test]
fn a_panic_sends_neutral_and_the_release_at_once() {
    let mut s = session(false, SessionSettings::default());
    let mut v = Sub::new(false);
    let _ = run(&mut s, &mut v, 20, |_, _, _| {});
    let frames = s.emergency();
    let o: Vec<[u16; 18]> = frames
        .iter()
        .filter_map(|f| match decode(f).1 {
            MavMessage::RC_CHANNELS_OVERRIDE(o) => Some(channels(&o)),
            _ => None,
        })
        .collect();
    assert_eq!(o.len(), 3);
    assert!(o[0][..6].iter().all(|&x| x == 1500) && o[1][..6].iter().all(|&x| x == 1500));
    assert!(o[2][..6].iter().all(|&x| x == 0));
}

#[test]
fn a_second_submarine_or_the_vehicles_id_from_another_address_is_a_fault() {
    // Another system's submarine heartbeat.
    let mut s = session(false, SessionSettings::default());
    let mut v = Sub::new(false);
    let mut other = Sub::new(false);
    other.system = 2;
    let r = run(&mut s, &mut v, 60, |k, s, _| {
        if k == 30 {
            for d in other.period() {
                s.receive(&d, addr(14551), 3.0);
            }
        }
    });
    assert_eq!(exit_of(&r).fault, Some(Fault::SecondVehicle));
    assert_eq!(exit_of(&r).status, 1);
    assert_safe_stop(&r, false);
    // The same id (ArduSub's default 1/1) from another address: replies never go there.
    let mut s = session(false, SessionSettings::default());
    let mut v = Sub::new(false);
    let mut twin = Sub::new(false);
    let r = run(&mut s, &mut v, 60, |k, s, _| {
        if k == 30 {
            for d in twin.period() {
                s.receive(&d, addr(14999), 3.0);
            }
        }
        assert_eq!(
            s.reply_to(),
            (k > 0).then(|| SocketAddr::from(([127, 0, 0, 1], 14550)))
        );
    });
    assert_eq!(exit_of(&r).fault, Some(Fault::SecondVehicle));
    assert_safe_stop(&r, false);
}

#[test]
fn a_vehicle_that_ignores_the_overrides_is_detected_within_about_a_second() {
    let mut s = session(false, SessionSettings::default());
    let mut v = Sub::new(false);
    v.obeys = false; // SYSID_MYGCS is another id on the vehicle: nothing is applied
    let r = run(&mut s, &mut v, 60, |_, _, _| {});
    let e = exit_of(&r);
    assert_eq!(e.fault, Some(Fault::NotApplied(CommandPath::Overrides)));
    assert!(e.message.contains("SYSID_MYGCS"), "{}", e.message);
    let fly = first_flying(&r);
    let neutral = r
        .periods
        .iter()
        .position(|p| matches!(p.record.phase, Phase::Neutral(_)))
        .expect("neutral");
    let delay = (neutral - fly) as f64 * H;
    assert!((1.0..=1.25).contains(&delay), "{delay} s");
    assert_safe_stop(&r, false);
    // Silence (RC_CHANNELS not streamed) once flying is the same.
    let mut s = session(false, SessionSettings::default());
    let mut v = Sub::new(false);
    let r = run(&mut s, &mut v, 60, |k, _, v| {
        if k == 20 {
            v.echoes = false;
        }
    });
    assert_eq!(
        exit_of(&r).fault,
        Some(Fault::NotApplied(CommandPath::Overrides))
    );
    // Silent from the start, it never starts: the motors at rest are not seen.
    let mut s = session(
        false,
        SessionSettings {
            wait: 3.0,
            ..SessionSettings::default()
        },
    );
    let mut v = Sub::new(false);
    v.echoes = false;
    let r = run(&mut s, &mut v, 60, |_, _, _| {});
    let e = exit_of(&r);
    assert_eq!((e.status, e.fault), (1, None));
    assert!(e.message.contains("at rest was not seen"), "{}", e.message);
    assert!(r.periods.iter().all(|p| p.record.phase != Phase::Flying));
}

#[test]
fn motor_outputs_that_do_not_follow_are_detected_in_the_thruster_mode() {
    let mut s = session(true, SessionSettings::default());
    let mut v = Sub::new(true);
    let r = run(&mut s, &mut v, 60, |k, _, v| {
        if k == 25 {
            v.obeys = false; // the outputs freeze at their last pulses
        }
    });
    // Station keeping changes the command every period: frozen outputs stop matching.
    let e = exit_of(&r);
    assert_eq!(e.fault, Some(Fault::NotApplied(CommandPath::MotorOutputs)));
    assert!(e.message.contains("guard"), "{}", e.message);
    assert_safe_stop(&r, true);
}

#[test]
fn a_stale_heartbeat_is_a_fault_while_flying_sooner_once_the_vehicle_streams_it_fast() {
    // (heartbeat every n periods, the stale bound the session uses, when the last one came)
    for (every, bound) in [(1, 1.0), (10, 2.5)] {
        let mut s = session(false, SessionSettings::default());
        let mut v = Sub::new(false);
        v.heartbeat_every = every;
        let r = run(&mut s, &mut v, 100, |k, _, v| {
            if k == 40 {
                v.heartbeats = false;
            }
        });
        let e = exit_of(&r);
        assert!(
            matches!(e.fault, Some(Fault::StaleHeartbeat { age, bound: b }) if age > b && b == bound),
            "{e:?}"
        );
        // The vehicle's n-th period (from 1) sends one when n is a multiple of `every`: the last
        // before the stop is the run's period 39 (n = 40) for both, 20 ms into it; neutral at the
        // first period whose tick sees it older than the bound.
        let last = 39.0 * H + 0.02;
        let neutral = r
            .periods
            .iter()
            .position(|p| matches!(p.record.phase, Phase::Neutral(_)))
            .expect("neutral");
        let after = (neutral as f64 + 1.0) * H - last;
        assert!(
            (bound..=bound + 0.15).contains(&after),
            "every {every}: {after}"
        );
        assert_safe_stop(&r, false);
    }
}

#[test]
fn the_guard_is_needed_to_start_the_thruster_mode_and_losing_it_is_a_fault() {
    let mut s = session(
        true,
        SessionSettings {
            wait: 3.0,
            ..SessionSettings::default()
        },
    );
    let mut v = Sub::new(true);
    v.guard = false;
    let r = run(&mut s, &mut v, 60, |_, _, _| {});
    let e = exit_of(&r);
    assert_eq!((e.status, e.fault), (1, None));
    assert!(e.message.contains("guard"), "{}", e.message);
    assert!(r.periods.iter().all(|p| p.record.phase != Phase::Flying));
    // Lost while flying.
    let mut s = session(true, SessionSettings::default());
    let mut v = Sub::new(true);
    let r = run(&mut s, &mut v, 60, |k, _, v| {
        if k == 25 {
            v.guard = false;
            v.echoes = false;
        }
    });
    assert!(
        matches!(
            exit_of(&r).fault,
            Some(Fault::GuardLost { .. } | Fault::NotApplied(_))
        ),
        "{:?}",
        exit_of(&r)
    );
    assert_safe_stop(&r, true);
}

#[test]
fn unsafe_parameters_are_refused_at_once_naming_the_parameter_and_its_value() {
    for (thrusters, name, value, needle) in [
        (false, "FS_PILOT_INPUT", 0.0, "FS_PILOT_INPUT = 0"),
        (false, "FS_PILOT_TIMEOUT", 10.0, "FS_PILOT_TIMEOUT = 10"),
        (false, "RC_OVERRIDE_TIME", -1.0, "RC_OVERRIDE_TIME = -1"),
        (false, "SYSID_MYGCS", 254.0, "SYSID_MYGCS = 254"),
        (false, "RCMAP_THROTTLE", 4.0, "RCMAP_THROTTLE = 4"),
        (true, "SERVO3_FUNCTION", 61.0, "passthrough"),
        (true, "SCR_ENABLE", 0.0, "SCR_ENABLE = 0"),
    ] {
        let mut s = session(thrusters, SessionSettings::default());
        let mut v = Sub::new(thrusters);
        v.params.insert(name.to_string(), value);
        let r = run(&mut s, &mut v, 60, |_, _, _| {});
        let e = exit_of(&r);
        assert_eq!(e.status, 1);
        assert!(e.message.contains(needle), "{name}: {}", e.message);
        assert!(
            r.periods.len() < 10,
            "{name}: took {} periods",
            r.periods.len()
        );
        assert!(r.periods.iter().all(|p| p.record.phase != Phase::Flying));
    }
    // ArduSub 4.7 names the ground station's id MAV_GCS_SYSID: either name is read.
    let mut s = session(false, SessionSettings::default());
    let mut v = Sub::new(false);
    v.params.remove("SYSID_MYGCS");
    v.params.insert("MAV_GCS_SYSID".into(), 255.0);
    let r = run(&mut s, &mut v, 40, |_, _, _| {});
    first_flying(&r);
    assert!(check_parameter("FS_PILOT_INPUT", 1.0, Rule::PilotFailsafeOn).is_ok());
}

#[test]
fn telemetry_too_slow_never_flies_and_says_its_rate_and_the_mission_clock_waits() {
    let mut s = session(
        false,
        SessionSettings {
            wait: 4.0,
            duration: Some(2.0),
            ..SessionSettings::default()
        },
    );
    let mut v = Sub::new(false);
    v.position_every = 4; // 2.5 Hz: every fourth period's state is 0.38 s old
    let r = run(&mut s, &mut v, 80, |_, _, _| {});
    let e = exit_of(&r);
    assert_eq!((e.status, e.fault), (1, None));
    assert!(
        e.message.contains("telemetry too slow") && e.message.contains("2.5 Hz"),
        "{}",
        e.message
    );
    assert!(r.periods.iter().all(|p| p.record.phase != Phase::Flying));
    // The mission's clock restarts with every stale period: it never ran 2 s.
    assert!(
        r.periods
            .iter()
            .all(|p| p.record.t.is_none_or(|t| t < 0.35)),
        "{:?}",
        r.periods
            .iter()
            .filter_map(|p| p.record.t)
            .fold(0.0, f64::max)
    );
}

#[test]
fn no_vehicle_heard_ends_after_the_wait_and_sends_nothing() {
    let mut s = session(
        false,
        SessionSettings {
            wait: 1.0,
            ..SessionSettings::default()
        },
    );
    let mut now = 0.0;
    let mut last = None;
    for _ in 0..30 {
        now += H;
        let p = s.period(now);
        assert!(p.send.is_empty());
        if let Next::Exit(e) = p.next {
            last = Some(e);
            break;
        }
    }
    let e = last.expect("ended");
    assert_eq!(e.status, 1);
    assert!(
        e.message.contains("no ArduSub vehicle heard"),
        "{}",
        e.message
    );
}

#[test]
fn settings_out_of_range_are_refused_naming_the_field() {
    for (s, field) in [
        (
            SessionSettings {
                wait: f64::NAN,
                ..SessionSettings::default()
            },
            "wait",
        ),
        (
            SessionSettings {
                wait: 1e308,
                ..SessionSettings::default()
            },
            "wait",
        ),
        (
            SessionSettings {
                duration: Some(0.0),
                ..SessionSettings::default()
            },
            "duration",
        ),
        (
            SessionSettings {
                confirm_within: -1.0,
                ..SessionSettings::default()
            },
            "confirm_within",
        ),
    ] {
        let bridge = Bridge::new(
            Settings::default(),
            controller(),
            WrenchMap::bluerov2_heavy(16.0).expect("16 V").into(),
            Mission::Hold,
        )
        .expect("valid");
        let err = Session::new(bridge, s).expect_err("refused").to_string();
        assert!(err.contains(field), "{err}");
    }
}

#[test]
fn any_control_law_flies_through_the_session_a_baseline_included() {
    // ArduSub's own kind of controller (closed-loop's cascade PID, given only the diagonal of M)
    // through the same session: it starts, its commands are confirmed, a signal ends it cleanly.
    let m = *vehicle_dynamics::Vehicle::bluerov2_heavy_wu2018().mass_matrix();
    let law = closed_loop::baselines::CascadePid::new(
        &m,
        H,
        &closed_loop::baselines::CascadeGains::from_bandwidth(2.0),
    )
    .expect("valid gains");
    let bridge = Bridge::new(
        Settings::default(),
        law,
        WrenchMap::bluerov2_heavy(16.0).expect("16 V").into(),
        Mission::Hold,
    )
    .expect("valid");
    let mut s = Session::new(bridge, SessionSettings::default()).expect("valid");
    let mut v = Sub::new(false);
    let r = run(&mut s, &mut v, 60, |k, s, _| {
        if k == 40 {
            s.fail(Fault::Signal);
        }
    });
    let fly = first_flying(&r);
    // It commanded thrust against the sinking, and the vehicle echoed it.
    assert!(
        r.periods[fly..40]
            .iter()
            .flat_map(overrides)
            .any(|c| c[2] != 1500),
        "no heave command"
    );
    let e = exit_of(&r);
    assert_eq!((e.status, e.fault), (0, Some(Fault::Signal)), "{e:?}");
    assert_safe_stop(&r, false);
}

#[test]
fn a_mixer_that_is_not_neutral_at_rest_is_refused_before_any_command() {
    // ArduSub's MANUAL throttle mapping of another release (or RC3_TRIM) turning the bridge's
    // neutral into full down thrust: the vertical motors at 1100 µs with every input at 1500.
    for thrusters in [false, true] {
        let mut s = session(thrusters, SessionSettings::default());
        let mut v = Sub::new(thrusters);
        v.params.insert("RC3_TRIM".into(), 1100.0);
        v.outputs = [1500, 1500, 1500, 1500, 1100, 1100, 1100, 1100];
        let r = run(&mut s, &mut v, 60, |_, _, _| {});
        let e = exit_of(&r);
        assert_eq!(e.status, 1, "{e:?}");
        assert!(
            e.message.contains("MOT_5 at 1100 µs") && e.message.contains("not neutral at rest"),
            "{}",
            e.message
        );
        if !thrusters {
            assert!(e.message.contains("RC3_TRIM = 1100"), "{}", e.message);
        }
        assert!(r.periods.iter().all(|p| p.record.phase != Phase::Flying));
        // Nothing but neutral ever went out.
        for p in &r.periods {
            for c in overrides(p) {
                let (first, len) = if thrusters { (8, 8) } else { (0, 6) };
                assert!(
                    c[first..first + len]
                        .iter()
                        .all(|&x| x == 1500 || x == 0 || x == 65534),
                    "{c:?}"
                );
            }
        }
    }
}

#[test]
fn a_vehicle_the_bridge_armed_is_disarmed_when_its_motors_are_not_at_rest() {
    let mut s = session(
        false,
        SessionSettings {
            arm: true,
            ..SessionSettings::default()
        },
    );
    let mut v = Sub::new(false);
    v.outputs = [1500, 1500, 1500, 1500, 1900, 1900, 1900, 1900];
    let r = run(&mut s, &mut v, 60, |_, _, _| {});
    assert_eq!(exit_of(&r).status, 1);
    let disarms = r
        .periods
        .iter()
        .flat_map(|p| p.send.iter())
        .filter(|f| {
            matches!(decode(f).1, MavMessage::COMMAND_LONG(c)
                if c.command == mavlink::dialects::ardupilotmega::MavCmd::MAV_CMD_COMPONENT_ARM_DISARM
                    && c.param1 == 0.0)
        })
        .count();
    assert_eq!(disarms, 1);
    // Without --arm the pilot armed it: the bridge leaves arming to the pilot.
    let mut s = session(false, SessionSettings::default());
    let mut v = Sub::new(false);
    v.outputs = [1500, 1500, 1500, 1500, 1900, 1900, 1900, 1900];
    let r = run(&mut s, &mut v, 60, |_, _, _| {});
    assert!(r.periods.iter().flat_map(|p| p.send.iter()).all(|f| !matches!(
        decode(f).1,
        MavMessage::COMMAND_LONG(c) if c.command == mavlink::dialects::ardupilotmega::MavCmd::MAV_CMD_COMPONENT_ARM_DISARM
    )));
}
