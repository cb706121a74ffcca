//! The MAVLink side: what a datagram holds, what is ignored and counted, whose telemetry is read.

use ardusub_link::link::{self, Decoder, StreamDecoder, Telemetry, Update, VehicleId};
use mavlink::MavHeader;
use mavlink::dialects::ardupilotmega::{
    ATTITUDE_DATA, HEARTBEAT_DATA, LOCAL_POSITION_NED_DATA, MavAutopilot, MavMessage, MavModeFlag,
    MavState, MavType, SYS_STATUS_DATA,
};
use proptest::prelude::*;

fn header(system: u32, component: u8) -> MavHeader {
    MavHeader {
        system_id: system,
        component_id: component,
        sequence: 7,
    }
}

fn sub_heartbeat(armed: bool, mode: u32) -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: mode,
        mavtype: MavType::MAV_TYPE_SUBMARINE,
        autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        base_mode: if armed {
            MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED | MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        } else {
            MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        },
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

fn attitude() -> MavMessage {
    MavMessage::ATTITUDE(ATTITUDE_DATA {
        time_boot_ms: 12_345,
        roll: 0.1,
        pitch: -0.05,
        yaw: 1.5,
        rollspeed: 0.01,
        pitchspeed: 0.02,
        yawspeed: -0.03,
    })
}

fn bytes(h: &MavHeader, m: &MavMessage) -> Vec<u8> {
    link::encode(h, m).expect("encodes")
}

#[test]
fn a_datagram_of_three_frames_is_three_messages_and_the_vehicle_is_found() {
    let h = header(1, 1);
    let mut dgram = bytes(&h, &sub_heartbeat(true, link::MODE_MANUAL));
    dgram.extend(bytes(&h, &attitude()));
    dgram.extend(bytes(
        &h,
        &MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            time_boot_ms: 12_340,
            x: 1.0,
            y: -2.0,
            z: 3.5,
            vx: 0.1,
            vy: 0.0,
            vz: -0.2,
        }),
    ));
    let mut decoder = Decoder::new();
    let mut telemetry = Telemetry::new();
    let mut updates = Vec::new();
    let n = decoder.datagram(&dgram, |hd, m| updates.push(telemetry.ingest(hd, m, 5.0)));
    assert_eq!(n, 3);
    let id = VehicleId {
        system: 1,
        component: 1,
    };
    assert_eq!(
        updates,
        [Update::Found(id), Update::Attitude, Update::Position]
    );
    assert!(telemetry.armed);
    assert_eq!(telemetry.mode, Some(19));
    let a = telemetry.attitude.expect("attitude").value;
    assert_eq!((a.time_boot_ms, a.roll, a.yaw), (12_345, 0.1, 1.5));
    let p = telemetry.position.expect("position");
    assert_eq!((p.value.z, p.at), (3.5, 5.0));
    let c = decoder.counters();
    assert_eq!((c.datagrams, c.messages, c.ignored_datagrams), (1, 3, 0));
    assert_eq!(c.bytes, dgram.len() as u64);
}

#[test]
fn a_corrupted_or_truncated_frame_is_ignored_and_counted() {
    let good = bytes(&header(1, 1), &attitude());
    let mut corrupted = good.clone();
    let last = corrupted.len() - 5;
    corrupted[last] ^= 0x40; // a payload byte: the CRC no longer matches
    let truncated = good[..good.len() / 2].to_vec();
    let noise: Vec<u8> = (0u8..=200).map(|b| b.wrapping_mul(37)).collect();
    let mut decoder = Decoder::new();
    for d in [&corrupted, &truncated, &noise] {
        assert_eq!(decoder.datagram(d, |_, _| panic!("nothing decodes")), 0);
    }
    assert_eq!(decoder.counters().ignored_datagrams, 3);
    // The decoder is not poisoned: the next good datagram decodes.
    assert_eq!(decoder.datagram(&good, |_, _| {}), 1);
    assert_eq!(decoder.counters().messages, 1);
}

#[test]
fn a_frame_of_another_dialect_is_ignored_and_counted() {
    // A MAVLink 2 frame with a message id the ArduPilot dialect does not define (its CRC_EXTRA
    // is unknown, so the frame cannot be checked): STX, len, incompat, compat, seq, sys, comp,
    // msgid (3 bytes), payload, CRC.
    let mut frame = vec![0xFD, 4, 0, 0, 0, 1, 1, 0x39, 0x30, 0x00, 1, 2, 3, 4];
    frame.extend([0xAB, 0xCD]);
    let mut decoder = Decoder::new();
    assert_eq!(decoder.datagram(&frame, |_, _| panic!("foreign")), 0);
    assert_eq!(decoder.counters().ignored_datagrams, 1);
}

#[test]
fn only_the_vehicles_telemetry_is_read() {
    let mut telemetry = Telemetry::new();
    // A ground station's heartbeat first (not a submarine): the vehicle is not it.
    let gcs = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        mavtype: MavType::MAV_TYPE_GCS,
        ..HEARTBEAT_DATA::default()
    });
    assert_eq!(
        telemetry.ingest(&header(255, 190), &gcs, 0.0),
        Update::Foreign
    );
    assert_eq!(telemetry.vehicle, None);
    // Attitude before any heartbeat of the vehicle: not read.
    assert_eq!(
        telemetry.ingest(&header(1, 1), &attitude(), 0.1),
        Update::Foreign
    );
    assert!(telemetry.attitude.is_none());
    let found = telemetry.ingest(&header(1, 1), &sub_heartbeat(false, 0), 0.2);
    assert!(matches!(found, Update::Found(_)));
    assert!(!telemetry.armed);
    // Another submarine, or another component of the vehicle's system: foreign.
    for h in [header(2, 1), header(1, 190), header(300, 1)] {
        assert_eq!(telemetry.ingest(&h, &attitude(), 0.3), Update::Foreign);
    }
    assert!(telemetry.attitude.is_none());
    assert_eq!(telemetry.foreign, 5);
    assert_eq!(
        telemetry.ingest(&header(1, 1), &attitude(), 0.4),
        Update::Attitude
    );
}

#[test]
fn the_battery_voltage_is_read_in_volts_and_unknown_is_skipped() {
    let mut telemetry = Telemetry::new();
    telemetry.ingest(&header(1, 1), &sub_heartbeat(true, 19), 0.0);
    let status = |mv| {
        MavMessage::SYS_STATUS(SYS_STATUS_DATA {
            voltage_battery: mv,
            ..SYS_STATUS_DATA::default()
        })
    };
    assert_eq!(
        telemetry.ingest(&header(1, 1), &status(15_800), 1.0),
        Update::Battery
    );
    assert_eq!(telemetry.battery_volts.map(|b| b.value), Some(15.8));
    assert_eq!(
        telemetry.ingest(&header(1, 1), &status(u16::MAX), 2.0),
        Update::Other
    );
    assert_eq!(
        telemetry.battery_volts.map(|b| (b.value, b.at)),
        Some((15.8, 1.0))
    );
}

#[test]
fn the_companions_messages_decode_as_sent() {
    let vehicle = VehicleId {
        system: 1,
        component: 1,
    };
    let ch = ardusub_link::rc::neutral_channels();
    let dgram = bytes(
        &link::companion_header(255, 3),
        &link::rc_override(vehicle, &ch),
    );
    let mut seen = Vec::new();
    Decoder::new().datagram(&dgram, |h, m| seen.push((*h, m.clone())));
    let [(h, MavMessage::RC_CHANNELS_OVERRIDE(o))] = seen.as_slice() else {
        panic!("{seen:?}")
    };
    assert_eq!((h.system_id, h.component_id, h.sequence), (255, 191, 3));
    assert_eq!((o.target_system, o.target_component), (1, 1));
    assert_eq!(
        [o.chan1_raw, o.chan6_raw, o.chan7_raw, o.chan8_raw],
        [1500, 1500, u16::MAX, u16::MAX]
    );
    let hb = bytes(&link::companion_header(1, 4), &link::heartbeat());
    let mut seen = Vec::new();
    Decoder::new().datagram(&hb, |_, m| seen.push(m.clone()));
    let [MavMessage::HEARTBEAT(hb)] = seen.as_slice() else {
        panic!("{seen:?}")
    };
    assert_eq!(hb.mavtype, MavType::MAV_TYPE_ONBOARD_CONTROLLER);
    assert_eq!(hb.autopilot, MavAutopilot::MAV_AUTOPILOT_INVALID);
}

#[test]
fn a_stream_reassembles_frames_split_across_reads_and_skips_noise() {
    let h = header(1, 1);
    let mut stream = bytes(&h, &sub_heartbeat(true, 19));
    stream.extend([0x00, 0x13, 0x37, 0x42]); // noise between frames
    stream.extend(bytes(&h, &attitude()));
    let mut d = StreamDecoder::new();
    let mut seen = Vec::new();
    // Three bytes at a time: every frame is split across reads.
    for chunk in stream.chunks(3) {
        d.chunk(chunk, |_, m| seen.push(m.clone()));
    }
    assert_eq!(seen.len(), 2, "{seen:?}");
    assert!(matches!(seen[0], MavMessage::HEARTBEAT(_)));
    assert!(matches!(&seen[1], MavMessage::ATTITUDE(a) if a.time_boot_ms == 12_345));
    let c = d.counters();
    assert_eq!((c.messages, c.bytes), (2, stream.len() as u64));
    // Half a frame: nothing yet; the rest: the message.
    let frame = bytes(&h, &attitude());
    let (a, b) = frame.split_at(frame.len() / 2);
    assert_eq!(d.chunk(a, |_, _| {}), 0);
    assert_eq!(d.chunk(b, |_, _| {}), 1);
}

proptest! {
    /// A stream of random bytes, in random chunks, then a real frame: no panic, and after 300
    /// bytes of zeros (more than any frame's length: whatever false start the noise left is
    /// over) the frame is found.
    #[test]
    fn a_stream_of_random_bytes_never_panics(
        noise in proptest::collection::vec(proptest::collection::vec(any::<u8>(), 0..200), 0..10),
    ) {
        let mut d = StreamDecoder::new();
        for c in &noise {
            d.chunk(c, |_, _| {});
        }
        let mut tail = vec![0u8; 300];
        tail.extend(bytes(&header(1, 1), &attitude()));
        let mut found = 0;
        d.chunk(&tail, |_, m| {
            if matches!(m, MavMessage::ATTITUDE(a) if a.time_boot_ms == 12_345) {
                found += 1;
            }
        });
        prop_assert_eq!(found, 1);
    }

    /// Random bytes on the port: never a panic, every datagram counted, and a real frame after
    /// the noise still decodes.
    #[test]
    fn random_bytes_never_panic_and_are_counted(
        noise in proptest::collection::vec(proptest::collection::vec(any::<u8>(), 0..600), 1..20),
    ) {
        let mut decoder = Decoder::new();
        let mut telemetry = Telemetry::new();
        for d in &noise {
            decoder.datagram(d, |h, m| { telemetry.ingest(h, m, 0.0); });
        }
        let c = decoder.counters();
        prop_assert_eq!(c.datagrams, noise.len() as u64);
        prop_assert_eq!(c.bytes, noise.iter().map(|d| d.len() as u64).sum::<u64>());
        let empty = noise.iter().filter(|d| d.is_empty()).count() as u64;
        prop_assert!(c.ignored_datagrams + empty <= c.datagrams);
        let good = bytes(&header(1, 1), &attitude());
        prop_assert_eq!(decoder.datagram(&good, |_, _| {}), 1);
    }

    /// Noise around a real frame in the same datagram: the frame is found.
    #[test]
    fn a_frame_inside_noise_is_found(
        before in proptest::collection::vec(any::<u8>(), 0..100),
        after in proptest::collection::vec(any::<u8>(), 0..100),
    ) {
        let mut d = before.clone();
        d.extend(bytes(&header(1, 1), &attitude()));
        d.extend(after);
        let mut found = 0;
        Decoder::new().datagram(&d, |_, m| {
            if matches!(m, MavMessage::ATTITUDE(a) if a.time_boot_ms == 12_345) {
                found += 1;
            }
        });
        // Noise before the frame can swallow it only by posing as a frame header whose length
        // covers it; a valid CRC by chance is 1 in 65 536. So: found, unless such a header.
        let posing = before.iter().any(|b| *b == 0xFD || *b == 0xFE);
        prop_assert!(found == 1 || posing, "{:?}", before);
    }
}

#[test]
fn a_dvls_position_delta_is_read_from_any_component_of_the_vehicles_system() {
    use ardusub_link::frames::{PositionDelta, dvl_velocity};
    use mavlink::dialects::ardupilotmega::VISION_POSITION_DELTA_DATA;
    let delta = |dx: f32, dt: u64, confidence: f32| {
        MavMessage::VISION_POSITION_DELTA(VISION_POSITION_DELTA_DATA {
            time_usec: 1_000_000,
            time_delta_usec: dt,
            angle_delta: [0.0; 3],
            position_delta: [dx, -0.5 * dx, 0.25 * dx],
            confidence,
        })
    };
    let mut telemetry = Telemetry::new();
    // Before the vehicle is heard: foreign.
    assert_eq!(
        telemetry.ingest(&header(1, 197), &delta(0.02, 200_000, 90.0), 0.5),
        Update::Foreign
    );
    telemetry.ingest(&header(1, 1), &sub_heartbeat(true, 19), 1.0);
    // The DVL driver sends as the vehicle's system, component 197 (MAV_COMP_ID_VISUAL_INERTIAL_ODOMETRY).
    assert_eq!(
        telemetry.ingest(&header(1, 197), &delta(0.02, 200_000, 90.0), 1.5),
        Update::Dvl
    );
    let d = telemetry.dvl.expect("read");
    assert_eq!(d.at, 1.5);
    // 2 cm ahead in 0.2 s: 0.1 m/s forward, 0.05 m/s to port, 0.025 m/s down.
    let v = dvl_velocity(&d.value).expect("a velocity");
    assert!((v[0] - 0.1).abs() < 1e-7 && (v[1] + 0.05).abs() < 1e-7 && (v[2] - 0.025).abs() < 1e-7);
    // Another system's DVL is not this vehicle's.
    assert_eq!(
        telemetry.ingest(&header(2, 197), &delta(0.5, 200_000, 90.0), 2.0),
        Update::Foreign
    );
    assert_eq!(telemetry.dvl.map(|d| d.at), Some(1.5));
    // No bottom lock (confidence 0), an empty interval, a NaN delta: no velocity.
    let pd = |dx: f32, dt: u64, confidence: f32| PositionDelta {
        time_usec: 0,
        time_delta_usec: dt,
        position_delta: [dx, 0.0, 0.0],
        confidence,
    };
    assert_eq!(dvl_velocity(&pd(0.02, 200_000, 0.0)), None);
    assert_eq!(dvl_velocity(&pd(0.02, 0, 90.0)), None);
    assert_eq!(dvl_velocity(&pd(f32::NAN, 200_000, 90.0)), None);
    assert_eq!(dvl_velocity(&pd(0.02, 200_000, f32::NAN)), None);
}

#[test]
fn the_depth_sensors_pressure_is_read_and_a_nan_one_is_not() {
    use mavlink::dialects::ardupilotmega::SCALED_PRESSURE2_DATA;
    let mut telemetry = Telemetry::new();
    telemetry.ingest(&header(1, 1), &sub_heartbeat(true, 19), 0.0);
    let p = |hpa: f32| {
        MavMessage::SCALED_PRESSURE2(SCALED_PRESSURE2_DATA {
            time_boot_ms: 1,
            press_abs: hpa,
            ..SCALED_PRESSURE2_DATA::default()
        })
    };
    // 1013.25 hPa at the surface + 5 m of sea water (1025 kg/m³): 1515.8 hPa.
    assert_eq!(
        telemetry.ingest(&header(1, 1), &p(1515.8), 1.0),
        Update::Pressure
    );
    assert_eq!(
        telemetry.pressure_hpa.map(|r| (r.value as f32, r.at)),
        Some((1515.8, 1.0))
    );
    assert_eq!(
        telemetry.ingest(&header(1, 1), &p(f32::NAN), 2.0),
        Update::Other
    );
    assert_eq!(telemetry.pressure_hpa.map(|r| r.at), Some(1.0));
    // Another system's barometer is not the vehicle's.
    assert_eq!(
        telemetry.ingest(&header(3, 1), &p(900.0), 3.0),
        Update::Foreign
    );
}

#[test]
fn the_firmware_version_reads_as_major_minor_patch_and_type() {
    // MAVLink common.xml, AUTOPILOT_VERSION.flight_sw_version: major, minor, patch, type bytes.
    let f = ardusub_link::link::Firmware {
        version: (4 << 24) | (5 << 16) | (3 << 8) | 255,
        git: *b"0123abcd",
    };
    assert_eq!(f.to_string(), "4.5.3 (official, git 0123abcd)");
    let dev = ardusub_link::link::Firmware {
        version: (4 << 24) | (7 << 16),
        git: [0; 8],
    };
    assert_eq!(dev.to_string(), "4.7.0 (dev)");
}
