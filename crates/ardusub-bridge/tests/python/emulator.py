"""An ArduSub emulator for the bridge's tests, written with pymavlink (a MAVLink implementation
this project did not write) and the project's Python package (the plant).

What it emulates (ArduSub 4.x, MANUAL mode, the BlueROV2 Heavy's vectored 6-DOF frame):
- HEARTBEAT as a submarine (MAV_TYPE_SUBMARINE, MAV_AUTOPILOT_ARDUPILOTMEGA) at 1 Hz, with the
  armed flag and the mode (custom_mode 19 = MANUAL); arming and the mode by COMMAND_LONG
  (MAV_CMD_COMPONENT_ARM_DISARM, MAV_CMD_DO_SET_MODE);
- ATTITUDE at 50 Hz, LOCAL_POSITION_NED at 10 Hz, SYS_STATUS (battery voltage) at 1 Hz, stamped
  with the time since its boot;
- RC_CHANNELS_OVERRIDE: channels 1-6 (pitch, roll, throttle, yaw, forward, lateral), 0 releases
  a channel, 65535 leaves it; an override older than RC_OVERRIDE_TIME (3 s) lapses to neutral;
- the mixer of ArduPilot's AP_Motors6DOF (SUB_FRAME_VECTORED_6DOF factors, each group scaled by
  its largest output above 1), each motor's output to thrust through the T200's asymmetric
  limits at 16 V (51.5 N forward, 39.9 N reverse, linear in the output), the thrust to the body
  wrench with the thruster poses of von Benzon et al. (2022) Table A1 as shared/vehicles.md §4
  gives them, written out here again (not taken from the Rust crate);
- the plant: the package's BlueROV2 Heavy (von Benzon 2022) model, RK4 at 10 ms in real time.

Faults for the tests: telemetry that stops, packet loss and jitter, a reboot, garbage datagrams.
"""
import math
import random
import socket
import threading
import time

import numpy as np
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mav

import digital_sg_adaptive as dsa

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
# vehicles.md §4 (von Benzon et al. 2022, Table A1), body FRD, m; directions of positive thrust.
S = 1.0 / math.sqrt(2.0)
POSITIONS = np.array([
    [0.156, 0.111, 0.085], [0.156, -0.110, 0.085], [-0.157, 0.110, 0.085], [-0.156, -0.111, 0.085],
    [0.120, 0.218, 0.0], [0.120, -0.218, 0.0], [-0.121, 0.218, 0.0], [-0.120, -0.218, 0.0],
])
DIRECTIONS = np.array([
    [-S, S, 0], [-S, -S, 0], [S, S, 0], [S, -S, 0],
    [0, 0, 1], [0, 0, 1], [0, 0, 1], [0, 0, 1],
], dtype=float)
B = np.vstack([DIRECTIONS.T, np.cross(POSITIONS, DIRECTIONS).T])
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


class Emulator(threading.Thread):
    """The vehicle, on a UDP port of the loopback interface, sending to the bridge's port."""

    def __init__(self, bridge_port, armed=True, mode=MANUAL, offset=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
                 loss=0.0, jitter=0.0, stop_telemetry_at=None, reboot_at=None, garbage_every=None,
                 duration=30.0, seed=1, transport="udp", heartbeat_from=0.0):
        super().__init__(daemon=True)
        # UDP: the emulator sends to the bridge's port (the bridge replies to its address). TCP:
        # the emulator serves the port and the bridge connects (as SITL's tcp:5760).
        device = f"udpout:127.0.0.1:{bridge_port}" if transport == "udp" else f"tcpin:127.0.0.1:{bridge_port}"
        self.link = mavutil.mavlink_connection(device, source_system=1, source_component=1,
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
        self.channels = [0] * 6  # released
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

    def boot_ms(self):
        return int((self.t - self.boot_offset) * 1000) & 0xFFFFFFFF

    def send(self, message, telemetry=True):
        if telemetry and self.stop_telemetry_at is not None and self.t >= self.stop_telemetry_at:
            return
        if self.rng.random() < self.loss:
            return
        delay = self.rng.uniform(0.0, self.jitter) if self.jitter > 0 else 0.0
        self.pending.append((time.monotonic() + delay, message))

    def flush(self):
        now = time.monotonic()
        due = [p for p in self.pending if p[0] <= now]
        self.pending = [p for p in self.pending if p[0] > now]
        for _, msg in sorted(due, key=lambda p: p[0]):
            self.link.mav.send(msg)

    def receive(self):
        while True:
            msg = self.link.recv_match(blocking=False)
            if msg is None:
                return
            kind = msg.get_type()
            # GCS_MAVLINK_Sub::handle_message: overrides (and here commands) only from the
            # ground station's system id (SYSID_MYGCS, 255).
            if msg.get_srcSystem() != GCS_SYSID:
                self.foreign += 1
                continue
            if kind == "RC_CHANNELS_OVERRIDE" and msg.target_system == 1:
                raw = [msg.chan1_raw, msg.chan2_raw, msg.chan3_raw, msg.chan4_raw, msg.chan5_raw, msg.chan6_raw]
                for i, v in enumerate(raw):
                    if v != 65535:
                        self.channels[i] = v
                self.override_at = self.t
                self.overrides.append((self.t, list(self.channels)))
            elif kind == "COMMAND_LONG" and msg.target_system == 1:
                if msg.command == mav.MAV_CMD_COMPONENT_ARM_DISARM:
                    self.armed = msg.param1 == 1.0
                elif msg.command == mav.MAV_CMD_DO_SET_MODE:
                    self.mode = int(msg.param2)

    def tau(self):
        fresh = self.override_at is not None and self.t - self.override_at < OVERRIDE_TIMEOUT
        if not (self.armed and self.mode == MANUAL and fresh):
            return np.zeros(6)
        x = [norm_input(c) if c != 0 else 0.0 for c in self.channels]  # released: the radio (none)
        pitch, roll, throttle, yaw, forward, lateral = x
        return B @ thrust(mixer(roll, pitch, yaw, throttle, forward, lateral))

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
        cphi, sphi, cth, sth, cpsi, spsi = (math.cos(phi), math.sin(phi), math.cos(theta),
                                            math.sin(theta), math.cos(psi), math.sin(psi))
        r = np.array([
            [cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * cphi * sth],
            [spsi * cth, cpsi * cphi + sphi * sth * spsi, -cpsi * sphi + sth * spsi * cphi],
            [-sth, cth * sphi, cth * cphi],
        ])
        v_ned = r @ self.nu[:3]
        if k % 2 == 0:  # 50 Hz
            self.send(mav.MAVLink_attitude_message(self.boot_ms(), phi, theta, psi, *self.nu[3:]))
        if k % 10 == 0:  # 10 Hz
            self.send(mav.MAVLink_local_position_ned_message(self.boot_ms(), *self.eta[:3], *v_ned))
        if k % 100 == 0 and self.t >= self.heartbeat_from:  # 1 Hz
            base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mav.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
            self.send(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_SUBMARINE, mav.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                                    base, self.mode, mav.MAV_STATE_ACTIVE, 3))
            self.send(mav.MAVLink_sys_status_message(0, 0, 0, 0, 16000, -1, -1, 0, 0, 0, 0, 0, 0))

    def run(self):
        dt, k = 0.01, 0
        start = time.monotonic()
        while self.t < self.duration and not self.stopped.is_set():
            self.receive()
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

    def pose_error(self, pose, since=0.0):
        """RMS position error against `pose` (x, y, z) over t ≥ since."""
        e = [np.linalg.norm(eta[:3] - np.array(pose)) for t, eta, _ in self.trace if t >= since]
        return math.sqrt(sum(x * x for x in e) / max(len(e), 1))


# The wrench mode as the bridge computes it (crates/ardusub-bridge/src/mixer.rs), written again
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


def in_process(controller, reference, duration, start_periods=9):
    """The same loop without MAVLink: every 0.1 s the controller on the newest attitude (50 Hz)
    and position (10 Hz) samples, its τ through the wrench mode, the channels' µs rounding,
    ArduSub's mixer and the T200s into the same plant; nothing applied for the first
    `start_periods` (the bridge's start check: its first command goes out at the tenth fresh
    period). Returns [(t, eta)] at 10 ms."""
    vehicle = dsa.Vehicle.preset("bluerov2_heavy_vonbenzon2022")
    emu = Emulator.__new__(Emulator)  # the plant only: no socket
    emu.vehicle, emu.eta, emu.nu = vehicle, np.array([0.0, 0.0, 5.0, 0.0, 0.0, 0.0]), np.zeros(6)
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
            if k // 10 >= start_periods:
                p = wrench_inputs(tau)
                pwm = [round(1500 + 400 * max(-1.0, min(1.0, x))) for x in p]
                roll, pitch, yaw, throttle, forward, lateral = [norm_input(x) for x in pwm]
                applied = B @ thrust(mixer(roll, pitch, yaw, throttle, forward, lateral))
        trace.append((t, emu.eta.copy()))
        emu.step_plant(applied, 0.01)
    return trace
