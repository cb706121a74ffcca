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
    HEARTBEAT_DATA, MavAutopilot, MavMessage, MavModeFlag, MavState, MavType,
    RC_CHANNELS_OVERRIDE_DATA,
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
    /// Messages not from the vehicle (another system, or before the vehicle's first heartbeat).
    pub foreign: u64,
}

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
            && self.vehicle.is_none()
            && hb.mavtype == MavType::MAV_TYPE_SUBMARINE
        {
            let id = sender;
            self.vehicle = Some(id);
            self.heartbeat(hb, at);
            return Update::Found(id);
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
        self.heartbeat_at = Some(at);
    }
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
