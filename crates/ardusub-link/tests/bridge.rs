//! The bridge's loop on hand-made telemetry: when it starts, what it sends, when it goes neutral.

use ardusub_link::bridge::{Bridge, Mission, Settings, inputs_of_channels};
use ardusub_link::link::{self, Decoder};
use ardusub_link::mixer::WrenchMap;
use ardusub_link::watchdog::{Action, Fault, Phase};
use mavlink::MavHeader;
use mavlink::dialects::ardupilotmega::{
    ATTITUDE_DATA, HEARTBEAT_DATA, LOCAL_POSITION_NED_DATA, MavAutopilot, MavMessage, MavModeFlag,
    MavState, MavType, SYS_STATUS_DATA,
};
use sg_adaptive::{Controller, ControllerConfig};
use vehicle_dynamics::VehicleModel;

const H: f64 = 0.1;

/// A vehicle that sends what ArduSub sends, from a pose held still.
struct Vehicle {
    boot_ms: u32,
    armed: bool,
    mode: u32,
    z: f32,
    seq: u8,
    /// SYS_STATUS's battery voltage (mV) sent each period, if any.
    volts_mv: Option<u16>,
}

impl Vehicle {
    fn new() -> Self {
        Self {
            boot_ms: 60_000,
            armed: true,
            mode: link::MODE_MANUAL,
            z: 5.0,
            seq: 0,
            volts_mv: None,
        }
    }

    fn frame(&mut self, m: &MavMessage) -> Vec<u8> {
        self.seq = self.seq.wrapping_add(1);
        let h = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: self.seq,
        };
        link::encode(&h, m).expect("encodes")
    }

    /// One period's telemetry (heartbeat, attitude, position) as one datagram each.
    fn period(&mut self) -> Vec<Vec<u8>> {
        self.boot_ms += 100;
        let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: self.mode,
            mavtype: MavType::MAV_TYPE_SUBMARINE,
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode: if self.armed {
                MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
            } else {
                MavModeFlag::empty()
            },
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        });
        let att = MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: self.boot_ms,
            ..ATTITUDE_DATA::default()
        });
        let pos = MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            time_boot_ms: self.boot_ms,
            z: self.z,
            ..LOCAL_POSITION_NED_DATA::default()
        });
        let mut out = vec![self.frame(&hb), self.frame(&att), self.frame(&pos)];
        if let Some(mv) = self.volts_mv {
            out.push(self.frame(&MavMessage::SYS_STATUS(SYS_STATUS_DATA {
                voltage_battery: mv,
                ..SYS_STATUS_DATA::default()
            })));
        }
        out
    }
}

fn bridge(settings: Settings) -> Bridge {
    let m = *vehicle_dynamics::Vehicle::bluerov2_heavy_wu2018().mass_matrix();
    let controller = Controller::new(&ControllerConfig::robust(), &m).expect("robust");
    let wrench = WrenchMap::bluerov2_heavy(16.0).expect("16 V");
    Bridge::new(settings, controller, wrench.into(), Mission::Hold).expect("valid settings")
}

/// The override channels in a tick's datagrams (pitch, roll, throttle, yaw, forward, lateral),
/// each addressed to the vehicle from the ground station's id.
fn sent(tick: &ardusub_link::bridge::Tick) -> Vec<[u16; 6]> {
    sent18(tick)
        .iter()
        .map(|c| [c[0], c[1], c[2], c[3], c[4], c[5]])
        .collect()
}

/// Runs `periods` periods from `*now`: the vehicle's telemetry arrives 20 ms into each.
fn fly(
    b: &mut Bridge,
    v: &mut Vehicle,
    now: &mut f64,
    periods: usize,
    telemetry: bool,
) -> Vec<ardusub_link::bridge::Tick> {
    let mut ticks = Vec::new();
    for _ in 0..periods {
        if telemetry {
            for d in v.period() {
                b.receive(&d, *now + 0.02);
            }
        }
        *now += H;
        ticks.push(b.tick(*now));
    }
    ticks
}

#[test]
fn it_starts_only_after_a_fresh_stream_and_then_commands() {
    let mut b = bridge(Settings::default());
    let (mut v, mut now) = (Vehicle::new(), 0.0);
    // Nothing heard: nothing sent, waiting.
    let t = b.tick(now);
    assert_eq!((t.record.action, t.send.len()), (Action::Hold, 0));
    let ticks = fly(&mut b, &mut v, &mut now, 12, true);
    // 10 fresh periods to start: the first nine hold, the tenth flies.
    for t in &ticks[..9] {
        assert_eq!(t.record.action, Action::Hold, "{:?}", t.record);
        assert!(t.send.is_empty());
    }
    assert_eq!(ticks[9].record.action, Action::Command);
    let ch = sent(&ticks[9]);
    assert_eq!(ch.len(), 1);
    // Station keeping at the start pose with no error: the command is the controller's hover
    // τ (it learns the buoyancy); whatever it is, the channels are its wrench-mode inputs.
    let tau = ticks[9].record.tau.expect("a command");
    let map = WrenchMap::bluerov2_heavy(16.0).expect("16 V");
    let expect = map.command(&tau);
    let got = inputs_of_channels(&ch[0]);
    for (g, e) in [
        (got.forward, expect.input.forward),
        (got.lateral, expect.input.lateral),
        (got.throttle, expect.input.throttle),
        (got.roll, expect.input.roll),
        (got.pitch, expect.input.pitch),
        (got.yaw, expect.input.yaw),
    ] {
        assert!(
            (g - e).abs() <= 0.5 / 400.0 + 1e-12,
            "{got:?} vs {:?}",
            expect.input
        );
    }
}

#[test]
fn stale_telemetry_is_neutral_within_two_periods_and_latched() {
    let mut b = bridge(Settings::default());
    let (mut v, mut now) = (Vehicle::new(), 0.0);
    fly(&mut b, &mut v, &mut now, 15, true);
    assert_eq!(b.phase(), Phase::Flying);
    // The telemetry stops. Its last message is 0.08 s old at the last tick; stale after 0.3 s:
    // neutral at the third silent tick (0.38 s), i.e. within two periods of the bound.
    let silent = fly(&mut b, &mut v, &mut now, 6, false);
    let first = silent
        .iter()
        .position(|t| t.record.action == Action::Neutral)
        .expect("neutral");
    assert_eq!(
        first,
        2,
        "{:?}",
        silent.iter().map(|t| t.record.action).collect::<Vec<_>>()
    );
    assert_eq!(sent(&silent[first]), [[1500; 6]]);
    assert!(matches!(b.phase(), Phase::Neutral(Fault::Stale { .. })));
    // The stream comes back: still neutral (latched), re-sent only as the keep-alive.
    let back = fly(&mut b, &mut v, &mut now, 12, true);
    assert!(back.iter().all(|t| t.record.action == Action::Neutral));
    let resent = back.iter().filter(|t| !t.send.is_empty()).count();
    // 1.2 s of neutral at a 0.5 s keep-alive: two or three re-sends, not twelve.
    assert!((2..=3).contains(&resent), "{resent}");
}

#[test]
fn a_reboot_is_neutral_at_once() {
    let mut b = bridge(Settings::default());
    let (mut v, mut now) = (Vehicle::new(), 0.0);
    fly(&mut b, &mut v, &mut now, 15, true);
    v.boot_ms = 1_000; // the autopilot restarted
    let t = fly(&mut b, &mut v, &mut now, 1, true);
    assert_eq!(t[0].record.action, Action::Neutral);
    assert_eq!(b.phase(), Phase::Neutral(Fault::Reboot));
}

#[test]
fn only_the_vehicles_datagrams_count_as_the_vehicles() {
    let mut b = bridge(Settings::default());
    let mut v = Vehicle::new();
    let noise = [0xFDu8, 3, 0, 0, 0, 1, 1, 0, 0, 0, 1, 2, 3, 9, 9];
    assert_eq!(b.receive(&noise, 0.0), 0);
    let dgrams = v.period();
    assert_eq!(b.receive(&dgrams[0], 0.01), 1, "the vehicle's heartbeat");
    // A ground station's heartbeat after the vehicle is known: not the vehicle's.
    let gcs = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        mavtype: MavType::MAV_TYPE_GCS,
        ..HEARTBEAT_DATA::default()
    });
    let h = MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 0,
    };
    assert_eq!(
        b.receive(&link::encode(&h, &gcs).expect("encodes"), 0.02),
        0
    );
    assert!(!b.mission_started());
}

#[test]
fn a_signal_is_neutral_at_the_next_period_then_released_on_exit() {
    let mut b = bridge(Settings::default());
    let (mut v, mut now) = (Vehicle::new(), 0.0);
    fly(&mut b, &mut v, &mut now, 15, true);
    b.stop();
    let t = fly(&mut b, &mut v, &mut now, 1, true);
    assert_eq!(t[0].record.action, Action::Neutral);
    assert_eq!(sent(&t[0]), [[1500; 6]]);
    let release = b.release().expect("the vehicle is known");
    let mut seen = Vec::new();
    Decoder::new().datagram(&release, |_, m| seen.push(m.clone()));
    let [MavMessage::RC_CHANNELS_OVERRIDE(o)] = seen.as_slice() else {
        panic!("{seen:?}")
    };
    assert_eq!([o.chan1_raw, o.chan6_raw, o.chan7_raw], [0, 0, u16::MAX]);
}

#[test]
fn disarmed_or_not_in_manual_it_never_starts_and_a_mode_change_is_neutral() {
    for (armed, mode) in [(false, link::MODE_MANUAL), (true, 2)] {
        let mut b = bridge(Settings::default());
        let (mut v, mut now) = (Vehicle::new(), 0.0);
        v.armed = armed;
        v.mode = mode;
        let ticks = fly(&mut b, &mut v, &mut now, 20, true);
        assert!(
            ticks
                .iter()
                .all(|t| t.record.action == Action::Hold && t.send.is_empty())
        );
    }
    let mut b = bridge(Settings::default());
    let (mut v, mut now) = (Vehicle::new(), 0.0);
    fly(&mut b, &mut v, &mut now, 15, true);
    v.mode = 2; // the pilot switched to another mode
    let t = fly(&mut b, &mut v, &mut now, 1, true);
    assert_eq!(t[0].record.action, Action::Neutral);
    assert_eq!(b.phase(), Phase::Neutral(Fault::VehicleNotReady));
    // Disarmed in flight: the same.
    let mut b = bridge(Settings::default());
    let (mut v, mut now) = (Vehicle::new(), 0.0);
    fly(&mut b, &mut v, &mut now, 15, true);
    v.armed = false;
    fly(&mut b, &mut v, &mut now, 1, true);
    assert_eq!(b.phase(), Phase::Neutral(Fault::VehicleNotReady));
}

#[test]
fn a_dry_run_computes_and_logs_and_sends_nothing() {
    let mut b = bridge(Settings {
        dry_run: true,
        ..Settings::default()
    });
    let (mut v, mut now) = (Vehicle::new(), 0.0);
    let ticks = fly(&mut b, &mut v, &mut now, 15, true);
    assert!(ticks.iter().all(|t| t.send.is_empty()));
    assert!(
        ticks[9..]
            .iter()
            .all(|t| t.record.action == Action::Command)
    );
    assert!(ticks[9].record.channels.is_some() && ticks[9].record.tau.is_some());
    assert!(b.release().is_none());
}

#[test]
fn settings_that_would_disable_a_failsafe_are_refused() {
    let m = *vehicle_dynamics::Vehicle::bluerov2_heavy_wu2018().mass_matrix();
    for s in [
        Settings {
            keep_alive: 3.0,
            ..Settings::default()
        },
        Settings {
            stale_after: f64::NAN,
            ..Settings::default()
        },
        Settings {
            fresh_periods_to_start: 0,
            ..Settings::default()
        },
        Settings {
            reorder_tolerance: 60.0,
            ..Settings::default()
        },
        Settings {
            drift: -1e-4,
            ..Settings::default()
        },
    ] {
        let controller = Controller::new(&ControllerConfig::robust(), &m).expect("robust");
        let wrench = WrenchMap::bluerov2_heavy(16.0).expect("16 V");
        let e = Bridge::new(s, controller, wrench.into(), Mission::Hold).expect_err("refused");
        assert!(!e.to_string().is_empty());
    }
}

#[test]
fn the_log_replays_bit_for_bit_and_a_changed_cell_is_found() {
    use ardusub_link::log;
    let mut b = bridge(Settings::default());
    let (mut v, mut now) = (Vehicle::new(), 0.0);
    let mut text = log::header();
    for t in fly(&mut b, &mut v, &mut now, 40, true) {
        text.push('\n');
        text.push_str(&log::row(&t.record));
    }
    let fresh = || {
        let m = *vehicle_dynamics::Vehicle::bluerov2_heavy_wu2018().mass_matrix();
        Controller::new(&ControllerConfig::robust(), &m).expect("robust")
    };
    let r = log::replay(&text, fresh()).expect("a log");
    assert_eq!((r.steps, r.identical, r.first_difference), (40, 40, None));
    // Every row has the header's cells.
    assert!(text.lines().all(|l| l.split(',').count() == log::COLUMNS));
    // One τ cell changed in the last bit: found, with its line.
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut cells: Vec<String> = lines[20].split(',').map(str::to_string).collect();
    let x: f64 = cells[41].parse().expect("τ_X");
    cells[41] = format!("{:?}", f64::from_bits(x.to_bits() ^ 1));
    lines[20] = cells.join(",");
    let r = log::replay(&lines.join("\n"), fresh()).expect("a log");
    assert_eq!(r.identical, 39);
    assert_eq!(r.first_difference.map(|d| d.0), Some(21));
    // A cell that is not a number: its line and column.
    cells[6] = "north".into();
    lines[20] = cells.join(",");
    let e = log::replay(&lines.join("\n"), fresh()).expect_err("malformed");
    assert_eq!(
        e,
        log::LogError::Number {
            line: 21,
            column: "eta_y".into(),
            value: "north".into()
        }
    );
    assert_eq!(log::replay("now,t\n", fresh()), Err(log::LogError::Header));
}

#[test]
fn a_state_is_brought_to_the_tick_along_its_velocity() {
    use ardusub_link::bridge::brought_forward;
    use vehicle_kinematics::{Eta, Nu};
    // Heading 90° (east), 1 m/s ahead, turning at 0.1 rad/s: the position (0.1 s old) moves
    // 0.1 m east, the heading (0.02 s old) 0.002 rad; ν is kept.
    let eta = Eta::from([0.0, 0.0, 5.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2]);
    let nu = Nu::from([1.0, 0.0, 0.0, 0.0, 0.0, 0.1]);
    let (e, n) = brought_forward((eta, nu), 0.1, 0.02);
    let v = e.as_vector();
    assert!(
        v[0].abs() < 1e-12 && (v[1] - 0.1).abs() < 1e-12 && (v[2] - 5.0).abs() < 1e-12,
        "{v}"
    );
    assert!(
        (v[5] - (std::f64::consts::FRAC_PI_2 + 0.002)).abs() < 1e-12,
        "{v}"
    );
    assert_eq!(n, nu);
    // No age, no change.
    assert_eq!(brought_forward((eta, nu), 0.0, 0.0), (eta, nu));
}

fn thruster_bridge(settings: Settings, volts: f64) -> Bridge {
    use ardusub_link::thrusters::ThrusterMap;
    let m = *vehicle_dynamics::Vehicle::bluerov2_heavy_wu2018().mass_matrix();
    let controller = Controller::new(&ControllerConfig::robust(), &m).expect("robust");
    let map = ThrusterMap::bluerov2_heavy(
        volts,
        thruster_allocation::AllocatorKind::BoxLeastSquares,
        9,
        [false; 8],
    )
    .expect("valid");
    Bridge::new(settings, controller, map.into(), Mission::Hold).expect("valid settings")
}

/// The eighteen override values in a tick's datagrams.
fn sent18(tick: &ardusub_link::bridge::Tick) -> Vec<[u16; 18]> {
    let mut out = Vec::new();
    let mut d = Decoder::new();
    for dgram in &tick.send {
        d.datagram(dgram, |h, m| {
            assert_eq!((h.system_id, h.component_id), (255, 191));
            if let MavMessage::RC_CHANNELS_OVERRIDE(o) = m {
                assert_eq!((o.target_system, o.target_component), (1, 1));
                out.push(link::override_channels_of(o));
            }
        });
    }
    out
}

#[test]
fn the_thruster_mode_commands_the_passthrough_channels_and_goes_neutral_and_releases_them() {
    let mut b = thruster_bridge(Settings::default(), 16.0);
    let (mut v, mut now) = (Vehicle::new(), 0.0);
    let ticks = fly(&mut b, &mut v, &mut now, 12, true);
    let first = ticks
        .iter()
        .position(|t| t.record.action == Action::Command)
        .expect("commands after the start check");
    let ch = sent18(&ticks[first]);
    assert_eq!(ch.len(), 1);
    // Channels 1–8 left alone (65535); 9–16 the motors' pulses; 17–18 left alone.
    assert!(ch[0][..8].iter().all(|&c| c == 65535), "{:?}", ch[0]);
    assert!(
        ch[0][8..16].iter().all(|&c| (1100..=1900).contains(&c)),
        "{:?}",
        ch[0]
    );
    assert_eq!(
        ticks[first].record.motors.map(|m| m.to_vec()),
        Some(ch[0][8..16].to_vec())
    );
    assert_eq!(ticks[first].record.channels, None);
    // The vehicle weighs more than it floats (the controller pushes up: −Z, the verticals).
    let rec = &ticks[first].record;
    assert!(rec.achieved.is_some() && rec.limited == Some(0));
    // Telemetry stops: neutral on 9–16 at the third silent tick.
    let silent = fly(&mut b, &mut v, &mut now, 4, false);
    let neutral = silent
        .iter()
        .find(|t| t.record.action == Action::Neutral)
        .expect("neutral");
    let ch = sent18(neutral);
    assert!(ch[0][8..16].iter().all(|&c| c == 1500), "{:?}", ch[0]);
    assert!(ch[0][..8].iter().all(|&c| c == 65535));
    // Released with 65534 on 9–16.
    let rel = b.release().expect("the vehicle was heard");
    let t = ardusub_link::bridge::Tick {
        record: neutral.record,
        send: vec![rel],
    };
    let ch = sent18(&t);
    assert!(ch[0][8..16].iter().all(|&c| c == 65534), "{:?}", ch[0]);
}

#[test]
fn the_battery_voltage_the_vehicle_reports_sets_the_thrusters_and_bad_readings_are_ignored() {
    let mut b = thruster_bridge(Settings::default(), 16.0);
    let (mut v, mut now) = (Vehicle::new(), 0.0);
    v.volts_mv = Some(12_600);
    let t = fly(&mut b, &mut v, &mut now, 3, true);
    assert_eq!(t[2].record.output_volts, Some(12.6));
    assert_eq!(t[2].record.battery_volts, Some(12.6));
    // A reading outside the T200 table (no battery monitor: 0 V) keeps the last good voltage.
    v.volts_mv = Some(0);
    let t = fly(&mut b, &mut v, &mut now, 2, true);
    assert_eq!(t[1].record.output_volts, Some(12.6));
    // With the setting off, the stated voltage stays.
    let mut b = thruster_bridge(
        Settings {
            battery_volts: false,
            ..Settings::default()
        },
        16.0,
    );
    v.volts_mv = Some(12_600);
    let t = fly(&mut b, &mut v, &mut now, 3, true);
    assert_eq!(t[2].record.output_volts, Some(16.0));
    // The wrench mode follows the battery as well.
    let mut b = Bridge::new(
        Settings::default(),
        Controller::new(
            &ControllerConfig::robust(),
            vehicle_dynamics::Vehicle::bluerov2_heavy_wu2018().mass_matrix(),
        )
        .expect("robust"),
        ardusub_link::bridge::Output::wrench_bluerov2_heavy(14.8).expect("14.8 V"),
        Mission::Hold,
    )
    .expect("valid");
    let t = fly(&mut b, &mut v, &mut now, 3, true);
    assert_eq!(t[2].record.output_volts, Some(12.6));
}

#[test]
fn a_thruster_mode_log_replays_bit_for_bit_with_the_achieved_wrench_reported() {
    use ardusub_link::log;
    let mut b = thruster_bridge(Settings::default(), 16.0);
    let (mut v, mut now) = (Vehicle::new(), 0.0);
    let mut text = log::header();
    let (mut commands, mut limited) = (0, 0);
    // Held still, then 10 m off (the thrusters saturate: the achieved wrench is not τ).
    let mut ticks = fly(&mut b, &mut v, &mut now, 20, true);
    v.z = 15.0;
    ticks.extend(fly(&mut b, &mut v, &mut now, 20, true));
    for t in ticks {
        commands += usize::from(t.record.action == Action::Command);
        limited += usize::from(t.record.limited.is_some_and(|l| l > 0));
        text.push('\n');
        text.push_str(&log::row(&t.record));
    }
    assert!(commands > 20 && limited > 5, "{commands} {limited}");
    let fresh = || {
        let m = *vehicle_dynamics::Vehicle::bluerov2_heavy_wu2018().mass_matrix();
        Controller::new(&ControllerConfig::robust(), &m).expect("robust")
    };
    let r = log::replay(&text, fresh()).expect("a log");
    assert_eq!((r.steps, r.identical, r.first_difference), (40, 40, None));
    // The achieved wrench matters: with it blanked the replay parts from the log.
    let names = log::columns();
    let ax = names
        .iter()
        .position(|c| c == "achieved_X")
        .expect("column");
    let blanked: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                return l.to_string();
            }
            let mut c: Vec<&str> = l.split(',').collect();
            for k in 0..6 {
                c[ax + k] = "";
            }
            c.join(",")
        })
        .collect();
    let r = log::replay(&blanked.join("\n"), fresh()).expect("a log");
    assert!(r.identical < 40, "{r:?}");
}

#[test]
fn a_fresh_dvl_velocity_replaces_the_ekfs_when_asked_and_a_stale_one_does_not() {
    use mavlink::dialects::ardupilotmega::VISION_POSITION_DELTA_DATA;
    let mut b = bridge(Settings {
        dvl_velocity: true,
        ..Settings::default()
    });
    let (mut v, mut now) = (Vehicle::new(), 0.0);
    fly(&mut b, &mut v, &mut now, 3, true);
    let dvl = MavMessage::VISION_POSITION_DELTA(VISION_POSITION_DELTA_DATA {
        time_usec: 5,
        time_delta_usec: 100_000,
        angle_delta: [0.0; 3],
        position_delta: [0.03, 0.01, -0.005],
        confidence: 80.0,
    });
    let frame = link::encode(
        &MavHeader {
            system_id: 1,
            component_id: 197,
            sequence: 0,
        },
        &dvl,
    )
    .expect("encodes");
    b.receive(&frame, now + 0.05);
    let t = fly(&mut b, &mut v, &mut now, 1, true);
    let (_, nu) = t[0].record.state.expect("a state");
    // 3 cm, 1 cm, −0.5 cm in 0.1 s; the EKF's velocity was zero (the vehicle held still).
    let n = nu.as_vector();
    assert!(
        (n[0] - 0.3).abs() < 1e-6 && (n[1] - 0.1).abs() < 1e-6 && (n[2] + 0.05).abs() < 1e-6,
        "{n}"
    );
    assert!(t[0].record.dvl_age.is_some_and(|a| (a - 0.05).abs() < 1e-9));
    // Three periods later (older than the 0.3 s stale bound): the EKF's velocity again.
    let t = fly(&mut b, &mut v, &mut now, 3, true);
    let (_, nu) = t[2].record.state.expect("a state");
    assert_eq!(nu.as_vector().rows(0, 3).amax(), 0.0);
    assert_eq!(t[2].record.dvl_age, None);
    // Not asked for (the default): the EKF's velocity, whatever the DVL sends.
    let mut b = bridge(Settings::default());
    fly(&mut b, &mut v, &mut now, 3, true);
    b.receive(&frame, now + 0.05);
    let t = fly(&mut b, &mut v, &mut now, 1, true);
    let (_, nu) = t[0].record.state.expect("a state");
    assert_eq!(nu.as_vector().rows(0, 3).amax(), 0.0);
    assert_eq!(t[0].record.dvl_age, None);
}

#[test]
fn an_estimator_smooths_noisy_readings_before_the_controller() {
    use state_estimation::{EstimatorConfig, EstimatorKind};
    let config = |kind, sigma: f64| EstimatorConfig {
        kind,
        measurement_sigma: [
            0.05, 0.05, 0.01, 0.01, 0.01, 0.02, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01,
        ],
        acceleration_sigma: [sigma; 6],
        delayed: false,
        bias_walk: None,
    };
    for kind in [EstimatorKind::Kinematic, EstimatorKind::ForceInput] {
        let mut b = bridge(Settings::default())
            .with_estimator(&config(kind, 0.1))
            .expect("valid");
        let (mut v, mut now) = (Vehicle::new(), 0.0);
        let mut given = Vec::new();
        // The depth reads 5 m ± 1 cm, alternating: the controller is given the filter's estimate.
        for n in 0..80 {
            v.z = if n % 2 == 0 { 5.01 } else { 4.99 };
            let t = fly(&mut b, &mut v, &mut now, 1, true);
            if n >= 40 {
                given.push(t[0].record.state.expect("a state").0.as_vector()[2]);
            }
        }
        let mean = given.iter().sum::<f64>() / given.len() as f64;
        let spread = given.iter().map(|z| (z - mean).abs()).fold(0.0, f64::max);
        // The readings spread ±1 cm about 5 m; the estimate far less, centred on 5 m.
        assert!((mean - 5.0).abs() < 2e-3, "{kind:?}: mean {mean}");
        assert!(spread < 5e-3, "{kind:?}: the estimate spreads {spread} m");
    }
    // A σ that is negative: refused, with the value.
    let e = bridge(Settings::default())
        .with_estimator(&config(EstimatorKind::Kinematic, -1.0))
        .expect_err("refused");
    assert!(e.to_string().starts_with("the estimator:"), "{e}");
}
