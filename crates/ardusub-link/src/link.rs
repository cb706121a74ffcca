//! The MAVLink side of the bridge (ArduPilot dialect, which includes the common set): datagrams
//! decoded with counts of what was ignored, the vehicle's telemetry gathered into the
//! [`crate::frames`] types, and the companion computer's own messages.
//!
//! - **Decoding**: each UDP datagram is read on its own ([`Decoder::datagram`]; a TCP or serial
//!   stream by [`StreamDecoder::chunk`], which reassembles frames split across reads), frame by frame
//!   with the `mavlink` crate's reader (CRC checked against the dialect; MAVLink 1 and 2). A
//!   datagram in which no frame is valid — noise, a truncated or corrupted frame, a message of a
//!   dialect this bridge does not know (its CRC cannot be checked) — is counted, never an error;
//!   a valid frame whose payload does not decode (an enum value out of range) is counted apart.
//! - **Telemetry** ([`Telemetry::ingest`]): from the vehicle's autopilot only (the system that
//!   sends a `HEARTBEAT` of type `MAV_TYPE_SUBMARINE`; the first one heard is kept, others are
//!   counted as foreign), ATTITUDE, LOCAL_POSITION_NED, ODOMETRY and SYS_STATUS's battery voltage,
//!   each with the local instant it arrived.
//! - **Companion messages**: [`heartbeat`] (`MAV_TYPE_ONBOARD_CONTROLLER`,
//!   `MAV_AUTOPILOT_INVALID`: a companion computer, <https://mavlink.io/en/services/heartbeat.html>)
//!   and [`rc_override`] (`RC_CHANNELS_OVERRIDE` addressed to the vehicle), sent with the ground
//!   station's system id ([`companion_header`]: ArduSub takes overrides from no one else).

use crate::frames::{Attitude, LocalPositionNed, Odometry, PositionDelta};
use mavlink::dialects::ardupilotmega::{
    COMMAND_LONG_DATA, HEARTBEAT_DATA, MavAutopilot, MavCmd, MavMessage, MavModeFlag, MavState,
    MavType, PARAM_REQUEST_READ_DATA, RC_CHANNELS_OVERRIDE_DATA,
};
use mavlink::error::MessageReadError;
use mavlink::{MavHeader, MavlinkReader};

/// What the decoder has seen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Datagrams handed to the decoder.
    pub datagrams: u64,
    /// Bytes in them.
    pub bytes: u64,
    /// Messages decoded.
    pub messages: u64,
    /// Datagrams in which no frame was valid (noise, corruption, another dialect): ignored.
    pub ignored_datagrams: u64,
    /// Valid frames whose payload did not decode (an enum value out of range): ignored.
    pub undecodable: u64,
}

/// Decodes datagrams into messages, counting what it ignores.
#[derive(Debug, Default)]
pub struct Decoder {
    counters: Counters,
}

impl Decoder {
    /// A decoder with zero counts.
    pub fn new() -> Self {
        Self::default()
    }

    /// The counts so far.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// Every message of one datagram, in order, handed to `each`; returns how many. A frame
    /// split across datagrams is not reassembled (UDP carries whole frames).
    pub fn datagram(
        &mut self,
        bytes: &[u8],
        mut each: impl FnMut(&MavHeader, &MavMessage),
    ) -> usize {
        let mut reader = MavlinkReader::new(bytes);
        let found = read_all(&mut reader, bytes.len(), &mut self.counters, &mut each);
        if found == 0 && !bytes.is_empty() {
            self.counters.ignored_datagrams += 1;
        }
        found
    }
}

/// Every message `reader` can read now, handed to `each`, counted with the `len` bytes just
/// given to it (one datagram or one stream read); returns how many. It stops at the end of the
/// bytes — a datagram's end, or a stream's WouldBlock with the rest of a frame to come.
fn read_all<R: std::io::Read>(
    reader: &mut MavlinkReader<R>,
    len: usize,
    counters: &mut Counters,
    each: &mut impl FnMut(&MavHeader, &MavMessage),
) -> usize {
    counters.datagrams += 1;
    counters.bytes += len as u64;
    let mut found = 0;
    loop {
        match reader.read_any_message::<MavMessage>() {
            Ok((header, message)) => {
                found += 1;
                each(&header, &message);
            }
            Err(MessageReadError::Parse(_)) => counters.undecodable += 1,
            Err(MessageReadError::Io(_)) => break,
        }
    }
    counters.messages += found as u64;
    found
}

/// The bytes a stream decoder has been handed and not yet read (the reader's source).
#[derive(Debug, Default)]
struct Pending {
    bytes: std::collections::VecDeque<u8>,
}

impl std::io::Read for Pending {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if self.bytes.is_empty() {
            // Not the end of the stream: the next chunk has not come yet.
            return Err(std::io::ErrorKind::WouldBlock.into());
        }
        let n = buf.len().min(self.bytes.len());
        for (b, x) in buf.iter_mut().zip(self.bytes.drain(..n)) {
            *b = x;
        }
        Ok(n)
    }
}

/// Decodes a byte stream (TCP, serial) into messages: a frame split across chunks is
/// reassembled; bytes that are no frame are skipped (the reader resynchronises on the next
/// start byte).
pub struct StreamDecoder {
    reader: MavlinkReader<Pending>,
    counters: Counters,
}

impl core::fmt::Debug for StreamDecoder {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("StreamDecoder")
            .field("counters", &self.counters)
            .finish_non_exhaustive()
    }
}

impl Default for StreamDecoder {
    fn default() -> Self {
        Self::new()
    }
}

impl StreamDecoder {
    /// A decoder with zero counts.
    pub fn new() -> Self {
        Self {
            reader: MavlinkReader::new(Pending::default()),
            counters: Counters::default(),
        }
    }

    /// The counts so far (`datagrams` counts the chunks; `ignored_datagrams` stays 0: a stream
    /// has no datagrams to ignore).
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// One chunk of the stream: every message it completes, in order, handed to `each`; returns
    /// how many.
    pub fn chunk(&mut self, bytes: &[u8], mut each: impl FnMut(&MavHeader, &MavMessage)) -> usize {
        self.reader.get_mut().bytes.extend(bytes);
        read_all(&mut self.reader, bytes.len(), &mut self.counters, &mut each)
    }
}

/// The vehicle's identity, from its first `HEARTBEAT` of type `MAV_TYPE_SUBMARINE`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VehicleId {
    /// Its MAVLink system id.
    pub system: u8,
    /// Its component id (the autopilot's, normally 1).
    pub component: u8,
}

/// A reading and the local monotonic instant (s) it arrived.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Received<T> {
    /// The reading.
    pub value: T,
    /// When it arrived (s, the bridge's monotonic clock).
    pub at: f64,
}

/// What one message changed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Update {
    /// The vehicle was found (its first heartbeat).
    Found(VehicleId),
    /// A heartbeat of the vehicle (armed or not, its mode).
    Heartbeat,
    /// A new ATTITUDE.
    Attitude,
    /// A new LOCAL_POSITION_NED.
    Position,
    /// A new ODOMETRY.
    Odometry,
    /// A new battery voltage.
    Battery,
    /// A new DVL position delta (VISION_POSITION_DELTA from the vehicle's system).
    Dvl,
    /// A new reading of the depth sensor (SCALED_PRESSURE2).
    Pressure,
    /// A parameter's value (PARAM_VALUE).
    Param,
    /// The vehicle's RC inputs (RC_CHANNELS: what it does with the overrides).
    RcChannels,
    /// The vehicle's outputs (SERVO_OUTPUT_RAW: the motors' pulses).
    ServoOutputs,
    /// The vehicle-side guard's report (NAMED_VALUE_FLOAT `DSAGUARD`).
    Guard,
    /// A submarine's heartbeat from another id than the vehicle's: a second vehicle.
    SecondVehicle(VehicleId),
    /// A message the bridge does not read, from the vehicle.
    Other,
    /// A message from another system (a ground station, another vehicle): not read.
    Foreign,
}

/// The vehicle's telemetry as last received.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Telemetry {
    /// The vehicle, once heard.
    pub vehicle: Option<VehicleId>,
    /// Armed, from the last heartbeat (`MAV_MODE_FLAG_SAFETY_ARMED`).
    pub armed: bool,
    /// ArduSub's mode number (`custom_mode`; 19 = MANUAL), from the last heartbeat.
    pub mode: Option<u32>,
    /// The last heartbeat's arrival (s).
    pub heartbeat_at: Option<f64>,
    /// The time between the last two heartbeats (s).
    pub heartbeat_interval: Option<f64>,
    /// The last ATTITUDE.
    pub attitude: Option<Received<Attitude>>,
    /// The last LOCAL_POSITION_NED.
    pub position: Option<Received<LocalPositionNed>>,
    /// The last ODOMETRY.
    pub odometry: Option<Received<Odometry>>,
    /// The last battery voltage (V) of SYS_STATUS (its "unknown" value, `u16::MAX`, is skipped).
    pub battery_volts: Option<Received<f64>>,
    /// The last absolute pressure of the depth sensor (hPa): SCALED_PRESSURE2, ArduSub's
    /// external (Bar30) barometer. Logged as a cross-check of the EKF's depth, not flown on.
    pub pressure_hpa: Option<Received<f64>>,
    /// The last VISION_POSITION_DELTA of the vehicle's system (any of its components: a DVL
    /// driver on the companion sends as the vehicle's system, component 197).
    pub dvl: Option<Received<PositionDelta>>,
    /// The parameters read so far (PARAM_VALUE), by name.
    pub params: std::collections::BTreeMap<String, f32>,
    /// The last RC_CHANNELS: channels 1–18 as ArduSub reads them (an override, when one is fresh).
    pub rc_channels: Option<Received<[u16; 18]>>,
    /// The last SERVO_OUTPUT_RAW of outputs 1–8 (port 0): the pulses the motors get.
    pub servo_outputs: Option<Received<[u16; 8]>>,
    /// The guard script's last report (NAMED_VALUE_FLOAT `DSAGUARD` of the vehicle's system):
    /// [`GUARD_FOLLOWING`] or [`GUARD_NEUTRAL`].
    pub guard: Option<Received<f32>>,
    /// A second submarine heard (its heartbeat's id), once one was.
    pub second_vehicle: Option<VehicleId>,
    /// The autopilot's firmware version (AUTOPILOT_VERSION's `flight_sw_version` and the first
    /// bytes of its git hash, `flight_custom_version`), once reported.
    pub firmware: Option<Firmware>,
    /// Messages not from the vehicle (another system, or before the vehicle's first heartbeat).
    pub foreign: u64,
}

/// The autopilot's firmware, as AUTOPILOT_VERSION reports it (MAVLink common.xml:
/// `flight_sw_version` = major << 24 | minor << 16 | patch << 8 | FIRMWARE_VERSION_TYPE).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Firmware {
    /// The packed version.
    pub version: u32,
    /// The first eight bytes of the git hash (ArduPilot: ASCII).
    pub git: [u8; 8],
}

impl core::fmt::Display for Firmware {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let [major, minor, patch, kind] = self.version.to_be_bytes();
        let kind = match kind {
            0 => "dev",
            64 => "alpha",
            128 => "beta",
            192 => "rc",
            255 => "official",
            _ => "unknown type",
        };
        let git: String = self
            .git
            .iter()
            .take_while(|b| **b != 0)
            .map(|b| {
                if b.is_ascii_graphic() {
                    *b as char
                } else {
                    '?'
                }
            })
            .collect();
        write!(f, "{major}.{minor}.{patch} ({kind}")?;
        if !git.is_empty() {
            write!(f, ", git {git}")?;
        }
        f.write_str(")")
    }
}

/// The guard's report: it applies the bridge's pulses.
pub const GUARD_FOLLOWING: f32 = 1.0;
/// The guard's report: it holds the motors at ArduSub's own output (neutral), waiting for the
/// bridge's neutral to re-arm it.
pub const GUARD_NEUTRAL: f32 = 0.0;
/// The name the guard reports under (NAMED_VALUE_FLOAT, at most 10 characters).
pub const GUARD_NAME: &str = "DSAGUARD";

/// ArduSub's MANUAL mode number (`custom_mode`), the mode the wrench mode needs.
pub const MODE_MANUAL: u32 = 19;

impl Telemetry {
    /// Nothing heard yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Take in one message that arrived at `at` (s, the bridge's monotonic clock).
    pub fn ingest(&mut self, header: &MavHeader, message: &MavMessage, at: f64) -> Update {
        // System ids over 255 (MAVLink 2 extended) are not ArduSub's.
        let Ok(system) = u8::try_from(header.system_id) else {
            self.foreign += 1;
            return Update::Foreign;
        };
        let sender = VehicleId {
            system,
            component: header.component_id,
        };
        if let MavMessage::HEARTBEAT(hb) = message
            && hb.mavtype == MavType::MAV_TYPE_SUBMARINE
        {
            match self.vehicle {
                None => {
                    self.vehicle = Some(sender);
                    self.heartbeat(hb, at);
                    return Update::Found(sender);
                }
                Some(v) if v != sender => {
                    self.foreign += 1;
                    self.second_vehicle.get_or_insert(sender);
                    return Update::SecondVehicle(sender);
                }
                Some(_) => {}
            }
        }
        if let (MavMessage::NAMED_VALUE_FLOAT(n), Some(v)) = (message, self.vehicle)
            && v.system == sender.system
            && n.name.to_str() == Ok(GUARD_NAME)
        {
            self.guard = Some(Received { value: n.value, at });
            return Update::Guard;
        }
        if let (MavMessage::VISION_POSITION_DELTA(d), Some(v)) = (message, self.vehicle)
            && v.system == sender.system
        {
            self.dvl = Some(Received {
                value: PositionDelta {
                    time_usec: d.time_usec,
                    time_delta_usec: d.time_delta_usec,
                    position_delta: d.position_delta,
                    confidence: d.confidence,
                },
                at,
            });
            return Update::Dvl;
        }
        if self.vehicle != Some(sender) {
            self.foreign += 1;
            return Update::Foreign;
        }
        self.read(message, at)
    }

    /// A message of the vehicle's.
    // Long by design: one flat arm per message the bridge reads, each a field copy.
    fn read(&mut self, message: &MavMessage, at: f64) -> Update {
        match message {
            MavMessage::HEARTBEAT(hb) => {
                self.heartbeat(hb, at);
                Update::Heartbeat
            }
            MavMessage::ATTITUDE(a) => {
                self.attitude = Some(Received {
                    value: Attitude {
                        time_boot_ms: a.time_boot_ms,
                        roll: a.roll,
                        pitch: a.pitch,
                        yaw: a.yaw,
                        rollspeed: a.rollspeed,
                        pitchspeed: a.pitchspeed,
                        yawspeed: a.yawspeed,
                    },
                    at,
                });
                Update::Attitude
            }
            MavMessage::LOCAL_POSITION_NED(p) => {
                self.position = Some(Received {
                    value: LocalPositionNed {
                        time_boot_ms: p.time_boot_ms,
                        x: p.x,
                        y: p.y,
                        z: p.z,
                        vx: p.vx,
                        vy: p.vy,
                        vz: p.vz,
                    },
                    at,
                });
                Update::Position
            }
            MavMessage::ODOMETRY(o) => {
                self.odometry = Some(Received {
                    value: Odometry {
                        time_usec: o.time_usec,
                        frame_id: o.frame_id as u8,
                        child_frame_id: o.child_frame_id as u8,
                        position: [o.x, o.y, o.z],
                        q: o.q,
                        velocity: [o.vx, o.vy, o.vz],
                        angular_velocity: [o.rollspeed, o.pitchspeed, o.yawspeed],
                    },
                    at,
                });
                Update::Odometry
            }
            MavMessage::SCALED_PRESSURE2(p) if p.press_abs.is_finite() => {
                self.pressure_hpa = Some(Received {
                    value: f64::from(p.press_abs),
                    at,
                });
                Update::Pressure
            }
            MavMessage::PARAM_VALUE(p) => {
                let _ = p
                    .param_id
                    .to_str()
                    .map(|n| self.params.insert(n.into(), p.param_value));
                Update::Param
            }
            MavMessage::AUTOPILOT_VERSION(v) => {
                self.firmware = Some(Firmware {
                    version: v.flight_sw_version,
                    git: v.flight_custom_version,
                });
                Update::Other
            }
            MavMessage::RC_CHANNELS(c) => {
                self.rc_channels = Some(Received {
                    value: rc_channels_of(c),
                    at,
                });
                Update::RcChannels
            }
            MavMessage::SERVO_OUTPUT_RAW(o) if o.port == 0 => {
                let value = [o.servo1_raw, o.servo2_raw, o.servo3_raw, o.servo4_raw]
                    .into_iter()
                    .chain([o.servo5_raw, o.servo6_raw, o.servo7_raw, o.servo8_raw]);
                let mut v = [0u16; 8];
                v.iter_mut().zip(value).for_each(|(a, b)| *a = b);
                self.servo_outputs = Some(Received { value: v, at });
                Update::ServoOutputs
            }
            MavMessage::SYS_STATUS(s) if s.voltage_battery != u16::MAX => {
                self.battery_volts = Some(Received {
                    value: f64::from(s.voltage_battery) / 1000.0,
                    at,
                });
                Update::Battery
            }
            _ => Update::Other,
        }
    }

    fn heartbeat(&mut self, hb: &HEARTBEAT_DATA, at: f64) {
        self.armed = hb
            .base_mode
            .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED);
        self.mode = Some(hb.custom_mode);
        if let Some(last) = self.heartbeat_at {
            self.heartbeat_interval = Some(at - last);
        }
        self.heartbeat_at = Some(at);
    }
}

/// An RC_CHANNELS_OVERRIDE's eighteen channels, in order (what [`rc_override`] wrote).
pub fn override_channels_of(o: &RC_CHANNELS_OVERRIDE_DATA) -> [u16; 18] {
    [
        o.chan1_raw,
        o.chan2_raw,
        o.chan3_raw,
        o.chan4_raw,
        o.chan5_raw,
        o.chan6_raw,
        o.chan7_raw,
        o.chan8_raw,
        o.chan9_raw,
        o.chan10_raw,
        o.chan11_raw,
        o.chan12_raw,
        o.chan13_raw,
        o.chan14_raw,
        o.chan15_raw,
        o.chan16_raw,
        o.chan17_raw,
        o.chan18_raw,
    ]
}

/// RC_CHANNELS' eighteen channels, in order.
fn rc_channels_of(c: &mavlink::dialects::ardupilotmega::RC_CHANNELS_DATA) -> [u16; 18] {
    [
        c.chan1_raw,
        c.chan2_raw,
        c.chan3_raw,
        c.chan4_raw,
        c.chan5_raw,
        c.chan6_raw,
        c.chan7_raw,
        c.chan8_raw,
        c.chan9_raw,
        c.chan10_raw,
        c.chan11_raw,
        c.chan12_raw,
        c.chan13_raw,
        c.chan14_raw,
        c.chan15_raw,
        c.chan16_raw,
        c.chan17_raw,
        c.chan18_raw,
    ]
}

/// The companion computer's heartbeat (sent at 1 Hz).
pub fn heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

/// `PARAM_REQUEST_READ` of the parameter `name` (at most 16 characters) from `vehicle`; it
/// answers with PARAM_VALUE (nothing when it has no such parameter).
pub fn param_request(vehicle: VehicleId, name: &str) -> MavMessage {
    MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
        param_index: -1,
        target_system: vehicle.system,
        target_component: vehicle.component,
        param_id: name.into(),
    })
}

/// `MAV_CMD_SET_MESSAGE_INTERVAL` (common.xml, 511): `vehicle` to send message `id` every
/// `interval_us` µs on this link.
pub fn message_interval(vehicle: VehicleId, id: u32, interval_us: f32) -> MavMessage {
    command(
        vehicle,
        MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        [id as f32, interval_us, 0.0],
    )
}

/// A `COMMAND_LONG` to `vehicle` with its first three parameters.
pub fn command(vehicle: VehicleId, command: MavCmd, p: [f32; 3]) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: p[0],
        param2: p[1],
        param3: p[2],
        command,
        target_system: vehicle.system,
        target_component: vehicle.component,
        ..COMMAND_LONG_DATA::default()
    })
}

/// `RC_CHANNELS_OVERRIDE` of the eighteen channels (`channels` as [`crate::rc`] and
/// [`crate::thrusters`] build them; channels 9–18 are MAVLink 2 extension fields) for
/// `vehicle`.
pub fn rc_override(vehicle: VehicleId, channels: &[u16; 18]) -> MavMessage {
    let c = channels;
    MavMessage::RC_CHANNELS_OVERRIDE(RC_CHANNELS_OVERRIDE_DATA {
        chan1_raw: c[0],
        chan2_raw: c[1],
        chan3_raw: c[2],
        chan4_raw: c[3],
        chan5_raw: c[4],
        chan6_raw: c[5],
        chan7_raw: c[6],
        chan8_raw: c[7],
        target_system: vehicle.system,
        target_component: vehicle.component,
        chan9_raw: c[8],
        chan10_raw: c[9],
        chan11_raw: c[10],
        chan12_raw: c[11],
        chan13_raw: c[12],
        chan14_raw: c[13],
        chan15_raw: c[14],
        chan16_raw: c[15],
        chan17_raw: c[16],
        chan18_raw: c[17],
    })
}

/// The header of the companion's own messages: system id `gcs_system` — ArduSub takes
/// `RC_CHANNELS_OVERRIDE` only from its ground station's system id (`SYSID_MYGCS`, 255 by default;
/// `GCS_MAVLINK_Sub::handle_message`, `gcs().sysid_is_gcs(msg.sysid)`), and counts each as the
/// pilot's input for its pilot-input failsafe — and component `MAV_COMP_ID_ONBOARD_COMPUTER` (191).
pub fn companion_header(gcs_system: u8, sequence: u8) -> MavHeader {
    MavHeader {
        system_id: u32::from(gcs_system),
        component_id: COMPANION_COMPONENT,
        sequence,
    }
}

/// `MAV_COMP_ID_ONBOARD_COMPUTER`.
pub const COMPANION_COMPONENT: u8 = 191;

/// One message as the bytes of a MAVLink 2 frame (what the bridge sends in one datagram).
///
/// # Errors
/// Writing into a vector does not fail; a message the dialect cannot serialise would.
pub fn encode(
    header: &MavHeader,
    message: &MavMessage,
) -> Result<Vec<u8>, mavlink::error::MessageWriteError> {
    let mut out = Vec::with_capacity(64);
    mavlink::write_v2_msg(&mut out, *header, message)?;
    Ok(out)
}
