"""An ArduSub emulator for the bridge's tests, written with pymavlink (a MAVLink implementation
this project did not write) and the project's Python package (the plant).

What it emulates (ArduSub 4.x, MANUAL mode, the BlueROV2 Heavy's vectored 6-DOF frame):
- HEARTBEAT as a submarine (MAV_TYPE_SUBMARINE, MAV_AUTOPILOT_ARDUPILOTMEGA) at 1 Hz, with the
  armed flag and the mode (custom_mode 19 = MANUAL); arming and the mode by COMMAND_LONG
  (MAV_CMD_COMPONENT_ARM_DISARM, MAV_CMD_DO_SET_MODE);
- ATTITUDE at 50 Hz, LOCAL_POSITION_NED and SCALED_PRESSURE2 (the depth sensor, sea water) at
  10 Hz, SYS_STATUS (battery voltage) at 1 Hz, stamped
  with the time since its boot;
- RC_CHANNELS_OVERRIDE: channels 1-6 (pitch, roll, throttle, yaw, forward, lateral), 0 releases
  a channel, 65535 leaves it; an override older than RC_OVERRIDE_TIME (3 s) lapses to neutral;
- the mixer of ArduPilot's AP_Motors6DOF (SUB_FRAME_VECTORED_6DOF factors, each group scaled by
  its largest output above 1), each motor's output to thrust through the T200's asymmetric
  limits at 16 V (51.5 N forward, 39.9 N reverse, linear in the output), the thrust to the body
  wrench with the thruster poses of von Benzon et al. (2022) Table A1, written out here again (not taken from the Rust crate);
- RC-input passthrough (`passthrough=True`: SERVO1..8_FUNCTION = RCIN9..16, ArduPilot
  SRV_Channel_aux.cpp `output_ch`): override channels 9-16 straight to motors 1-8, whether armed
  or not (passthrough is not gated by arming), 65534 releases a channel (then no pulse: the ESC
  stops), 0 and 65535 leave it; each pulse to thrust through the T200's bollard thrust at 16 V,
  Blue Robotics' published readings (T200 Public Performance Data, 2019) at pulses other than
  those the Rust crate keeps, joined by straight lines;
- a DVL (`dvl=True`): VISION_POSITION_DELTA at 5 Hz from component 197 of the vehicle's system
  (as Water Linked's BlueOS extension sends it), the body distance travelled over the last
  0.2 s with 1 cm/s of noise; `ekf_velocity=False` zeroes LOCAL_POSITION_NED's velocities (so a
  test sees which velocity the bridge used);
- the plant: the package's BlueROV2 Heavy (von Benzon 2022) model, RK4 at 10 ms in real time.

- the parameters the bridge's preflight reads (PARAM_REQUEST_READ → PARAM_VALUE; `params`
  overrides ArduSub's defaults), RC_CHANNELS (each channel's radio_in) and SERVO_OUTPUT_RAW (the
  motors' pulses) at 10 Hz;
- what ArduSub does when the companion stops, as its sources read: an override lapses after
  RC_OVERRIDE_TIME but radio_in keeps its last value (`RC_Channel::update` returns without
  reading when there is no RC receiver), so the last override is held on channels 1-6 until the
  pilot-input failsafe (`Sub::failsafe_pilot_input_check`: FS_PILOT_TIMEOUT after the last
  override, `set_neutral_controls()` then, with FS_PILOT_INPUT = 2, the disarm); passthrough
  outputs (RCIN9..16) hold their last pulse forever; a disarmed vehicle's motors get 1500 µs
  (`AP_Motors6DOF::output_to_motors`, SHUT_DOWN);
- the vehicle-side guard (`guard=True`): the shipped `guard/dsa_guard.lua` run under Lua by
  `guard_host.GuardHost`, fed every RC_CHANNELS_OVERRIDE the vehicle receives, its output
  overrides on MOT_1..8 (SERVOn_FUNCTION = Motor n) and its DSAGUARD reports sent as the
  autopilot's NAMED_VALUE_FLOAT.

Faults for the tests: telemetry that stops, packet loss and jitter, a reboot, garbage datagrams.
"""
import math
import os
import pathlib
import sys
import random
import socket
import threading
import time
import tty

import numpy as np
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mav

import digital_sg_adaptive as dsa
from guard_host import GuardHost

# The plant's thrusters (geometry, the T200's published curve), shared with the SITL backend.
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "sitl"))
from bluerov2_json import B, KGF, T200_KGF, T200_PULSES, rotation, t200  # noqa: E402

# AP_Motors6DOF.cpp, SUB_FRAME_VECTORED_6DOF: roll, pitch, yaw, throttle, forward, lateral.
FACTORS = np.array([
    [0, 0, 1, 0, -1, 1],
    [0, 0, -1, 0, -1, -1],
    [0, 0, -1, 0, 1, 1],
    [0, 0, 1, 0, 1, -1],
    [1, -1, 0, -1, 0, 0],
    [-1, -1, 0, -1, 0, 0],
    [1, 1, 0, -1, 0, 0],
    [-1, 1, 0, -1, 0, 0],
], dtype=float)
T200_FORWARD, T200_REVERSE = 51.5, 39.9  # N at 16 V
MANUAL, STABILIZE = 19, 0
OVERRIDE_TIMEOUT = 3.0
GCS_SYSID = 255


def norm_input(pwm):
    """RC_Channel::norm_input with ArduSub's defaults (min 1100, trim 1500, max 1900)."""
    return max(-1.0, min(1.0, (pwm - 1500.0) / 400.0))


def mixer(roll, pitch, yaw, throttle, forward, lateral):
    """output_armed_stabilizing_vectored_6dof: the two groups, each scaled by its largest |out| > 1."""
    p = np.array([roll, pitch, yaw, throttle, forward, lateral])
    raw = FACTORS @ p
    out = raw.copy()
    for group in (slice(0, 4), slice(4, 8)):
        m = max(1.0, np.max(np.abs(raw[group])))
        out[group] = raw[group] / m
    return np.clip(out, -1.0, 1.0)


def thrust(out):
    return np.where(out >= 0.0, T200_FORWARD * out, T200_REVERSE * out)


def t200_pulse(f):
    """The pulse (µs) for a thrust (N), on the same readings (the in-process loop's inverse)."""
    if f > 0:
        return float(np.interp(f / KGF, T200_KGF[13:], T200_PULSES[13:]))
    if f < 0:
        return float(np.interp(f / KGF, T200_KGF[:13], T200_PULSES[:13]))
    return 1500.0


class PtyLink:
    """The vehicle's end of a serial line: a pseudo-terminal's master, the bridge opening its
    slave device as a serial port (`serial:PATH:BAUD`). pymavlink's own parser and packer on the
    master's file descriptor."""

    def __init__(self):
        self.master, slave = os.openpty()
        tty.setraw(slave)
        tty.setraw(self.master)
        self.path = os.ttyname(slave)
        self._slave = slave  # kept open so the line exists before the bridge opens it
        os.set_blocking(self.master, False)
        self.mav = mav.MAVLink(self, srcSystem=1, srcComponent=1)
        self.queue = []

    def write(self, data):
        try:
            os.write(self.master, bytes(data))
        except (BlockingIOError, OSError):
            pass  # the line's buffer is full (no reader): lost, as on a real serial line

    def recv_match(self, blocking=False):
        try:
            while True:
                chunk = os.read(self.master, 4096)
                if not chunk:
                    break
                self.queue.extend(self.mav.parse_buffer(chunk) or [])
        except (BlockingIOError, OSError):
            pass
        return self.queue.pop(0) if self.queue else None


class Emulator(threading.Thread):
    """The vehicle, on a UDP port of the loopback interface, sending to the bridge's port."""

    def __init__(self, bridge_port, armed=True, mode=MANUAL, offset=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
                 loss=0.0, jitter=0.0, stop_telemetry_at=None, reboot_at=None, garbage_every=None,
                 duration=30.0, seed=1, transport="udp", heartbeat_from=0.0, passthrough=False,
                 dvl=False, ekf_velocity=True, guard=False, params=None, sysid=1, mode_at=None,
                 legacy_throttle=False):
        super().__init__(daemon=True)
        # UDP: the emulator sends to the bridge's port (the bridge replies to its address). TCP:
        # the emulator serves the port and the bridge connects (as SITL's tcp:5760).
        # Serial: a pseudo-terminal, the bridge opens `self.link.path`.
        if transport == "serial":
            self.link = PtyLink()
        else:
            device = {"udp": f"udpout:127.0.0.1:{bridge_port}", "tcp": f"tcpin:127.0.0.1:{bridge_port}",
                      "tcpclient": f"tcp:127.0.0.1:{bridge_port}"}[transport]
            self.link = mavutil.mavlink_connection(device, source_system=sysid, source_component=1,
                                                   dialect="ardupilotmega")
        self.vehicle = dsa.Vehicle.preset("bluerov2_heavy_vonbenzon2022")
        self.eta = np.array([0.0, 0.0, 5.0, 0.0, 0.0, 0.0]) + np.array(offset)
        self.nu = np.zeros(6)
        self.armed, self.mode = armed, mode
        self.loss, self.jitter = loss, jitter
        self.stop_telemetry_at, self.reboot_at, self.garbage_every = stop_telemetry_at, reboot_at, garbage_every
        self.duration = duration
        self.heartbeat_from = heartbeat_from  # no heartbeat before (the bridge cannot start)
        self.rng = random.Random(seed)
        self.replies = random.Random(seed + 1000)  # the losses of the echoes and the replies
        self.channels = [0] * 6  # released
        self.passthrough = passthrough
        self.dvl, self.ekf_velocity = dvl, ekf_velocity
        self.dvl_mav = mav.MAVLink(self.link, srcSystem=1, srcComponent=197)
        self.travelled = np.zeros(3)  # body distance since the last DVL message
        self.motors = [0] * 8  # channels 9-16: released (no pulse)
        self.motor_overrides = []  # (t, motors) received
        self.override_at = None
        self.overrides = []  # (t, channels) received
        self.foreign = 0  # messages from another system id than the ground station's
        self.trace = []  # (t, eta, tau)
        self.pending = []  # (send_at, message) delayed by the jitter
        self.boot_offset = 0.0
        self.t = 0.0
        self.stopped = threading.Event()
        self.raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.bridge_addr = ("127.0.0.1", bridge_port)
        self.sysid = sysid
        # ArduSub's defaults for what the preflight reads; the thruster setup as asked.
        self.params = {"FS_PILOT_INPUT": 2.0, "FS_PILOT_TIMEOUT": 3.0, "RC_OVERRIDE_TIME": 3.0,
                       "SYSID_MYGCS": 255.0, "RC3_TRIM": 1500.0, "RCMAP_PITCH": 1.0, "RCMAP_ROLL": 2.0, "RCMAP_THROTTLE": 3.0,
                       "RCMAP_YAW": 4.0, "RCMAP_FORWARD": 5.0, "RCMAP_LATERAL": 6.0,
                       "SCR_ENABLE": 1.0 if guard else 0.0}
        for i in range(8):
            self.params[f"SERVO{i + 1}_FUNCTION"] = float(59 + i if passthrough else 33 + i)
        self.params.update(params or {})
        self.radio_in = [1500] * 6  # channels 1-6 (no RC receiver: held when an override lapses)
        self.pilot_input_at = None  # the last override (FS_PILOT_INPUT's clock)
        self.pilot_failsafe = False
        self.outputs = [1500] * 8  # the motors' pulses (SERVO_OUTPUT_RAW)
        self.guard = GuardHost(params={"SYSID_MYGCS": self.params["SYSID_MYGCS"]}) if guard else None
        self.guard_reports = 0
        self.heartbeat_steps = 100  # 1 Hz; MAV_CMD_SET_MESSAGE_INTERVAL on HEARTBEAT changes it
        self.mode_at = mode_at  # (t, mode): the pilot switches the mode then
        # MANUAL's throttle as releases that pass norm_input() straight to set_throttle (neutral
        # only with RC3_TRIM at the bottom): with RC3_TRIM = 1500 the neutral stick is full down.
        self.legacy_throttle = legacy_throttle

    def boot_ms(self):
        return int((self.t - self.boot_offset) * 1000) & 0xFFFFFFFF

    def send(self, message, telemetry=True, sender=None, stream=None):
        """Queues a message, lost with probability `loss` and delayed by up to `jitter`, each
        drawn from `stream` (the echoes' and replies' own generator, so that the state messages
        see the same losses whatever else is sent)."""
        if telemetry and self.stop_telemetry_at is not None and self.t >= self.stop_telemetry_at:
            return
        rng = stream or self.rng
        if rng.random() < self.loss:
            return
        delay = rng.uniform(0.0, self.jitter) if self.jitter > 0 else 0.0
        self.pending.append((time.monotonic() + delay, message, sender or self.link.mav))

    def flush(self):
        now = time.monotonic()
        due = [p for p in self.pending if p[0] <= now]
        self.pending = [p for p in self.pending if p[0] > now]
        for _, msg, sender in sorted(due, key=lambda p: p[0]):
            sender.send(msg)

    def receive(self):
        while True:
            msg = self.link.recv_match(blocking=False)
            if msg is None:
                return
            kind = msg.get_type()
            # GCS_MAVLINK_Sub::handle_message: overrides (and here commands) only from the
            # ground station's system id (SYSID_MYGCS, 255).
            if kind == "RC_CHANNELS_OVERRIDE" and self.guard is not None:
                # AP_Scripting sees every message it registered, before ArduSub's own handling.
                self.guard.deliver(msg.get_msgbuf())
            # Parameters are answered to anyone (GCS_MAVLINK::handle_param_request_read); overrides
            # and commands only from the ground station's id.
            if kind == "PARAM_REQUEST_READ" and msg.target_system == self.sysid:
                name = msg.param_id
                if name in self.params:
                    self.send(mav.MAVLink_param_value_message(name.encode(), self.params[name],
                                                              mav.MAV_PARAM_TYPE_REAL32, len(self.params), 0),
                              telemetry=False, stream=self.replies)
                continue
            if msg.get_srcSystem() != int(self.params["SYSID_MYGCS"]):
                self.foreign += 1
                continue
            if kind == "RC_CHANNELS_OVERRIDE" and msg.target_system == self.sysid:
                raw = [msg.chan1_raw, msg.chan2_raw, msg.chan3_raw, msg.chan4_raw, msg.chan5_raw, msg.chan6_raw]
                for i, v in enumerate(raw):
                    if v != 65535:
                        self.channels[i] = v
                        if v != 0:
                            self.radio_in[i] = v  # a release (0) leaves radio_in as it was
                high = [getattr(msg, f"chan{9 + i}_raw", 0) for i in range(8)]
                for i, v in enumerate(high):
                    if v == 65534:
                        self.motors[i] = 0
                    elif v not in (0, 65535):
                        self.motors[i] = v
                self.override_at = self.t
                self.pilot_input_at, self.pilot_failsafe = self.t, False
                if any(v != 65535 for v in raw):
                    self.overrides.append((self.t, list(self.channels)))
                if any(v not in (0, 65535) for v in high):
                    self.motor_overrides.append((self.t, list(self.motors)))
            elif kind == "COMMAND_LONG" and msg.target_system == 1:
                if msg.command == mav.MAV_CMD_COMPONENT_ARM_DISARM:
                    self.armed = msg.param1 == 1.0
                elif msg.command == mav.MAV_CMD_DO_SET_MODE:
                    self.mode = int(msg.param2)
                elif msg.command == mav.MAV_CMD_REQUEST_MESSAGE and int(msg.param1) == 148:
                    # ArduSub 4.5.3, official (flight_sw_version packs major.minor.patch.type).
                    self.send(mav.MAVLink_autopilot_version_message(
                        0, (4 << 24) | (5 << 16) | (3 << 8) | 255, 0, 0, 0, b"0123abcd", b"\0" * 8,
                        b"\0" * 8, 0, 0, 0), telemetry=False, stream=self.replies)
                elif msg.command == mav.MAV_CMD_SET_MESSAGE_INTERVAL and int(msg.param1) == 0:
                    # HEARTBEAT is one of GCS_MAVLINK's deferred messages: its interval is set.
                    self.heartbeat_steps = max(1, int(round(msg.param2 / 10_000.0)))

    def failsafes(self):
        """ArduSub's pilot-input failsafe: FS_PILOT_TIMEOUT after the last override, channels 1-6
        neutral (and, with FS_PILOT_INPUT = 2, disarmed)."""
        fs = self.params["FS_PILOT_INPUT"]
        if fs == 0 or self.pilot_input_at is None or self.pilot_failsafe:
            return
        if self.t - self.pilot_input_at > self.params["FS_PILOT_TIMEOUT"]:
            self.pilot_failsafe = True
            self.radio_in = [1500] * 6
            if fs == 2:
                self.armed = False

    def tau(self):
        self.failsafes()
        if self.guard is not None:
            self.guard.armed = self.armed
            self.guard.advance(10)
        # ArduSub's own motor output: the mixer of channels 1-6 (radio_in: an override, held when
        # it lapses) while armed in MANUAL, else 1500 µs.
        if self.armed and self.mode == MANUAL:
            pitch, roll, throttle, yaw, forward, lateral = [norm_input(c) for c in self.radio_in]
            if self.legacy_throttle:
                throttle = max(-1.0, min(1.0, 2.0 * throttle - 1.0))  # get_throttle_bidirectional
            out = mixer(roll, pitch, yaw, throttle, forward, lateral)
        else:
            out = np.zeros(8)
        mixed = [int(round(1500 + 400 * o)) for o in out]
        linear = thrust(out)
        pulses, forces = [], []
        for i in range(8):
            if self.passthrough:
                # RCIN9..16: radio_in of channels 9-16, held forever (no receiver), not gated by arming.
                p = self.motors[i]
                pulses.append(p)
                forces.append(t200([p])[0])
            elif self.guard is not None and self.guard.override[i] is not None:
                p = self.guard.override[i]
                pulses.append(p)
                forces.append(t200([p])[0])
            else:
                pulses.append(mixed[i])
                forces.append(linear[i])
        self.outputs = pulses
        return B @ np.array(forces)

    def step_plant(self, tau, dt):
        def f(eta, nu):
            return dsa.j_matrix(eta) @ nu, self.vehicle.acceleration(eta, nu, tau)
        e, n = self.eta, self.nu
        k1 = f(e, n)
        k2 = f(e + dt / 2 * k1[0], n + dt / 2 * k1[1])
        k3 = f(e + dt / 2 * k2[0], n + dt / 2 * k2[1])
        k4 = f(e + dt * k3[0], n + dt * k3[1])
        self.eta = e + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        self.nu = n + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])

    def telemetry(self, k):
        phi, theta, psi = self.eta[3:]
        r = rotation(phi, theta, psi)
        v_ned = r @ self.nu[:3]
        if k % 2 == 0:  # 50 Hz
            self.send(mav.MAVLink_attitude_message(self.boot_ms(), phi, theta, psi, *self.nu[3:]))
        if not self.ekf_velocity:
            v_ned = np.zeros(3)
        if k % 10 == 5:  # 10 Hz: what ArduSub does with the overrides, and the motors' pulses
            ch = [int(c) for c in self.radio_in] + [int(m) if m else 0 for m in self.motors] + [0] * 4
            self.send(mav.MAVLink_rc_channels_message(self.boot_ms(), 16, *ch, 255), telemetry=False,
                      stream=self.replies)
            self.send(mav.MAVLink_servo_output_raw_message(int(self.t * 1e6) & 0xFFFFFFFF, 0,
                                                          *[int(p) for p in self.outputs]), telemetry=False,
                      stream=self.replies)
        if self.guard is not None and len(self.guard.reports) > self.guard_reports:
            for _, name, value in self.guard.reports[self.guard_reports:]:
                self.send(mav.MAVLink_named_value_float_message(self.boot_ms(), name.encode(), value),
                          telemetry=False, stream=self.replies)
            self.guard_reports = len(self.guard.reports)
        if k % 10 == 0:  # 10 Hz
            self.send(mav.MAVLink_local_position_ned_message(self.boot_ms(), *self.eta[:3], *v_ned))
            # The Bar30 (SCALED_PRESSURE2): the surface's 1013.25 hPa plus sea water's weight.
            self.send(mav.MAVLink_scaled_pressure2_message(self.boot_ms(), 1013.25 + 1025.0 * 9.80665 * self.eta[2] / 100.0,
                                                           0.0, 1500))
        self.travelled += self.nu[:3] * 0.01
        if self.dvl and k % 20 == 0 and k > 0:  # 5 Hz
            noise = np.array([self.rng.gauss(0.0, 0.01) for _ in range(3)]) * 0.2
            self.send(mav.MAVLink_vision_position_delta_message(int(self.t * 1e6), 200_000, [0.0, 0.0, 0.0],
                                                                list(self.travelled + noise), 90.0),
                      sender=self.dvl_mav)
            self.travelled = np.zeros(3)
        if k % self.heartbeat_steps == 0 and self.t >= self.heartbeat_from:  # 1 Hz unless asked
            base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mav.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
            self.send(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_SUBMARINE, mav.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                                    base, self.mode, mav.MAV_STATE_ACTIVE, 3),
                      stream=None if k % 100 == 0 else self.replies)
        if k % 100 == 0 and self.t >= self.heartbeat_from:  # 1 Hz
            self.send(mav.MAVLink_sys_status_message(0, 0, 0, 0, 16000, -1, -1, 0, 0, 0, 0, 0, 0))

    def run(self):
        dt, k = 0.01, 0
        start = self.start_mono = time.monotonic()
        while self.t < self.duration and not self.stopped.is_set():
            self.receive()
            if self.mode_at is not None and self.t >= self.mode_at[0]:
                self.mode, self.mode_at = self.mode_at[1], None
            if self.reboot_at is not None and self.t >= self.reboot_at:
                self.boot_offset, self.reboot_at = self.t, None  # the boot time starts again
                self.armed = False
            tau = self.tau()
            self.trace.append((self.t, self.eta.copy(), tau))
            self.telemetry(k)
            if self.garbage_every and k % self.garbage_every == 0:
                self.raw.sendto(bytes(self.rng.randrange(256) for _ in range(self.rng.randrange(1, 300))),
                                self.bridge_addr)
                # A frame of another dialect: MAVLink 2, message id 12345, no known CRC.
                self.raw.sendto(bytes([0xFD, 4, 0, 0, 0, 1, 1, 0x39, 0x30, 0, 1, 2, 3, 4, 0xAB, 0xCD]),
                                self.bridge_addr)
            self.flush()
            self.step_plant(tau, dt)
            k += 1
            self.t = k * dt
            sleep = start + self.t - time.monotonic()
            if sleep > 0:
                time.sleep(sleep)

    def depth_error(self, since=0.0, reference=5.0):
        """RMS of z − reference over t ≥ since."""
        z = [eta[2] - reference for t, eta, _ in self.trace if t >= since]
        return math.sqrt(sum(e * e for e in z) / max(len(z), 1))

    def pose_error(self, pose, since=0.0, until=math.inf):
        """RMS position error against `pose` (x, y, z) over since ≤ t < until."""
        e = [np.linalg.norm(eta[:3] - np.array(pose)) for t, eta, _ in self.trace if since <= t < until]
        return math.sqrt(sum(x * x for x in e) / max(len(e), 1))


# The wrench mode as the bridge computes it (crates/ardusub-link/src/mixer.rs), written again
# from its documented model: thruster i gives k·out_i, k the mean of the T200's limits at the
# bridge's --volts; A = B·K·F; p = A⁻¹τ; a saturated group scaled as ArduSub scales it.
def wrench_inputs(tau, volts_limits=(51.5, 39.9)):
    k = 0.5 * sum(volts_limits)
    a = B @ (k * FACTORS)
    p = np.linalg.solve(a, tau)
    raw = FACTORS @ p
    v = max(1.0, np.max(np.abs(raw[4:])))
    h = max(1.0, np.max(np.abs(raw[:4])))
    p = p / np.array([v, v, h, v, h, h])  # roll, pitch, yaw, throttle, forward, lateral
    return p


def thruster_pulses(tau):
    """The thruster mode as the bridge computes it when no thruster is at a limit (then the
    exact box-constrained allocation is the least-norm solution, B⁺τ): each thrust's pulse on
    the T200 readings above, rounded to the µs."""
    f = np.linalg.pinv(B) @ tau
    return [round(t200_pulse(x)) for x in f]


def in_process(controller, reference, duration, start_periods=9, mode="wrench", idle=0.0):
    """The same loop without MAVLink: every 0.1 s the controller on the newest attitude (50 Hz)
    and position (10 Hz) samples, its τ through the wrench mode (the channels' µs rounding,
    ArduSub's mixer and the T200s) or the thruster mode (`thruster_pulses`, the T200 readings)
    into the same plant; nothing applied for the first `start_periods` (the bridge's start check:
    its first command goes out at the tenth fresh period). The plant sinks uncontrolled for
    `idle` s first (the bridge had not heard the vehicle yet); the controller's first step is the
    mission's start, whose pose the path is flown from. Returns [(t, eta)] at 10 ms over
    `duration` s of the mission (t from its start)."""
    vehicle = dsa.Vehicle.preset("bluerov2_heavy_vonbenzon2022")
    emu = Emulator.__new__(Emulator)  # the plant only: no socket
    emu.vehicle, emu.eta, emu.nu = vehicle, np.array([0.0, 0.0, 5.0, 0.0, 0.0, 0.0]), np.zeros(6)
    for _ in range(int(round(idle / 0.01))):
        emu.step_plant(np.zeros(6), 0.01)
    start = emu.eta.copy()
    att, pos = emu.eta.copy(), emu.eta.copy()
    nu_att, v_body = emu.nu.copy(), emu.nu.copy()
    h, lead = controller.period, controller.lead
    applied = np.zeros(6)
    trace = []
    for k in range(int(round(duration / 0.01))):
        t = k * 0.01
        if k % 2 == 0:
            att, nu_att = emu.eta.copy(), emu.nu.copy()
        if k % 10 == 0:
            pos, v_body = emu.eta.copy(), emu.nu.copy()
            eta = np.concatenate([pos[:3], att[3:]])
            nu = np.concatenate([v_body[:3], nu_att[3:]])

            def ref(tt):
                r, rd = reference(tt)
                r0, _ = reference(0.0)
                return (start + r - r0, rd)
            tau = controller.step(eta, nu, ref(t + lead), ref(t + lead + h))
            if k // 10 >= start_periods and mode == "thrusters":
                applied = B @ t200(thruster_pulses(tau))
            elif k // 10 >= start_periods:
                p = wrench_inputs(tau)
                pwm = [round(1500 + 400 * max(-1.0, min(1.0, x))) for x in p]
                roll, pitch, yaw, throttle, forward, lateral = [norm_input(x) for x in pwm]
                applied = B @ thrust(mixer(roll, pitch, yaw, throttle, forward, lateral))
        trace.append((t, emu.eta.copy()))
        emu.step_plant(applied, 0.01)
    return trace


def main(argv=None):
    """The emulator on the desk: an emulated ArduSub (the project's BlueROV2 Heavy behind it)
    sending to a bridge on this machine's UDP port, until --duration or Ctrl-C; once a second it
    prints the time, the depth, the armed state and what drives the motors."""
    import argparse
    parser = argparse.ArgumentParser(
        description="An ArduSub emulator for the bridge on the desk: MAVLink over UDP on the loopback, "
                    "the project's BlueROV2 Heavy as the plant. Start it, then `ardusub-bridge --connect "
                    "udpin:127.0.0.1:PORT --arm ...` in another terminal.")
    parser.add_argument("--port", type=int, default=14660, help="the bridge's udpin port (default 14660)")
    parser.add_argument("--duration", type=float, default=120.0, help="seconds to run (default 120)")
    parser.add_argument("--thrusters", action="store_true",
                        help="run the vehicle-side guard (dsa_guard.lua under Lua) for the bridge's --output thrusters")
    parser.add_argument("--disarmed", action="store_true", help="start disarmed in STABILIZE (pass --arm to the bridge)")
    a = parser.parse_args(argv)
    if not (0 < a.port < 65536) or not (a.duration > 0 and math.isfinite(a.duration)):
        parser.error("--port must be 1-65535 and --duration finite and > 0")
    emu = Emulator(a.port, duration=a.duration, guard=a.thrusters,
                   armed=not a.disarmed, mode=STABILIZE if a.disarmed else MANUAL)
    emu.start()
    print(f"emulated ArduSub sending to udp 127.0.0.1:{a.port} for {a.duration:.0f} s "
          f"({'guard' if a.thrusters else 'ArduSub mixer'}); Ctrl-C stops", flush=True)
    try:
        while emu.is_alive():
            emu.join(timeout=1.0)
            motors = "guard" if emu.guard is not None and any(o is not None for o in emu.guard.override[:8]) else "ArduSub"
            print(f"t {emu.t:6.1f} s  depth {emu.eta[2]:.3f} m  armed {emu.armed}  mode {emu.mode}  "
                  f"motors {emu.outputs} ({motors})", flush=True)
    except KeyboardInterrupt:
        emu.stopped.set()
        emu.join(timeout=5)
    return 0


if __name__ == "__main__":
    sys.exit(main())
