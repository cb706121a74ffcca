"""The project's BlueROV2 Heavy as ArduPilot SITL's JSON physics backend: ArduSub's own firmware,
run in SITL, flies this plant, and the bridge (or a ground station) talks to SITL's MAVLink as
to a vehicle.

    pip install numpy ./crates/python               # the project's Python package (the plant)
    python3 crates/ardusub-bridge/sitl/bluerov2_json.py --port 9002
    sim_vehicle.py -v ArduSub -f vectored_6dof --model JSON:127.0.0.1   # ArduPilot's tooling
    ardusub-bridge --connect tcpout:127.0.0.1:5760 ...                  # SITL's MAVLink

The protocol (ArduPilot `libraries/SITL/examples/JSON/readme.md`, `libraries/SITL/SIM_JSON.cpp`):
SITL sends a binary frame to UDP port 9002 — uint16 magic 18458 (16 outputs; 29569 for 32 with
SERVO_32_ENABLE), uint16 frame_rate (Hz), uint32 frame_count, uint16 pwm[16 or 32], little
endian — and the backend replies to the sender with one line of JSON: `timestamp` (s, the
physics time), `imu.gyro` (p, q, r; rad/s, body), `imu.accel_body` (the specific force an
accelerometer reads, m/s², body FRD: at rest (0, 0, −9.81)), `position` (NED, m), `velocity`
(NED, m/s) and `attitude` (φ, θ, ψ, rad). A frame count that goes back is SITL restarting: the
plant starts again. Frames of another magic are ignored.

The physics: outputs 1–8 are MOT_1…8 (ArduSub's default SERVOn_FUNCTION), each pulse to a T200's
bollard thrust by Blue Robotics' published readings at 16 V (`T200_PULSES`, `T200_KGF`; a pulse
of 0, no signal, is no thrust), along the frame's thruster directions at its positions
(von Benzon et al. 2022, Table A1), into the package's
BlueROV2 Heavy (von Benzon 2022) by one RK4 step of 1/frame_rate s per frame.

What this is not: verified against a running SITL (ArduPilot cannot be built on the project's CI
machine); its tests play SITL's side of the protocol as the readme and SIM_JSON.cpp describe it.
ArduSub's SITL reads depth from its simulated barometer, which follows `position`'s down.
"""
import argparse
import json
import math
import socket
import struct

import numpy as np

import digital_sg_adaptive as dsa

# von Benzon et al. 2022, Table A1, body FRD, m; directions of positive thrust
# (ArduSub's SUB_FRAME_VECTORED_6DOF sign pattern: T1…T8 are MOT_1…8).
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

# Blue Robotics, T200 at 16 V: pulse (µs) → bollard thrust (kgf), readings at other pulses than
# the Rust crate's knots (thruster-allocation/src/pulse.rs).
T200_PULSES = np.array([1100, 1140, 1180, 1220, 1260, 1300, 1340, 1380, 1420, 1440, 1460, 1468, 1472,
                        1528, 1532, 1540, 1560, 1580, 1620, 1660, 1700, 1740, 1780, 1820, 1860, 1900],
                       dtype=float)
T200_KGF = np.array([-4.07, -3.66, -2.99, -2.45, -1.94, -1.44, -1.02, -0.65, -0.32, -0.18, -0.07, -0.04, 0.0,
                     0.0, 0.04, 0.08, 0.22, 0.40, 0.82, 1.28, 1.82, 2.43, 3.11, 3.82, 4.65, 5.25])
KGF = 9.80665
GRAVITY = 9.80665

MAGIC_16, MAGIC_32 = 18458, 29569


def t200(pulses):
    """Thrust (N) of each ESC pulse (µs); 0 (no pulse) is no thrust."""
    p = np.asarray(pulses, dtype=float)
    return np.where(p > 0, KGF * np.interp(p, T200_PULSES, T200_KGF), 0.0)


def rotation(phi, theta, psi):
    """R(Θ), body FRD → NED, zyx Euler angles (Fossen 2021, eq. 2.18)."""
    cphi, sphi, cth, sth, cpsi, spsi = (math.cos(phi), math.sin(phi), math.cos(theta),
                                        math.sin(theta), math.cos(psi), math.sin(psi))
    return np.array([
        [cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * cphi * sth],
        [spsi * cth, cpsi * cphi + sphi * sth * spsi, -cpsi * sphi + sth * spsi * cphi],
        [-sth, cth * sphi, cth * cphi],
    ])


def decode(packet):
    """(frame_rate, frame_count, pwm) of one SITL frame, or None when it is not one."""
    if len(packet) < 8:
        return None
    magic, rate, count = struct.unpack_from("<HHI", packet)
    n = {MAGIC_16: 16, MAGIC_32: 32}.get(magic)
    if n is None or len(packet) < 8 + 2 * n or rate == 0:
        return None
    return rate, count, struct.unpack_from(f"<{n}H", packet, 8)


class Backend:
    """The plant behind SITL: `handle(packet)` is one frame in, one JSON line out."""

    def __init__(self, start=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)):
        self.vehicle = dsa.Vehicle.preset("bluerov2_heavy_vonbenzon2022")
        self.start = np.array(start, dtype=float)
        self.reset()

    def reset(self):
        self.eta, self.nu, self.t = self.start.copy(), np.zeros(6), 0.0
        self.last_count = None

    def derivative(self, eta, nu, tau):
        return dsa.j_matrix(eta) @ nu, self.vehicle.acceleration(eta, nu, tau)

    def step(self, tau, dt):
        e, n = self.eta, self.nu
        k1 = self.derivative(e, n, tau)
        k2 = self.derivative(e + dt / 2 * k1[0], n + dt / 2 * k1[1], tau)
        k3 = self.derivative(e + dt / 2 * k2[0], n + dt / 2 * k2[1], tau)
        k4 = self.derivative(e + dt * k3[0], n + dt * k3[1], tau)
        self.eta = e + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        self.nu = n + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        self.t += dt

    def state(self, tau):
        """The JSON fields of the present state (with `tau` acting now, for the accelerometer)."""
        phi, theta, psi = self.eta[3:]
        r = rotation(phi, theta, psi)
        nu_dot = self.vehicle.acceleration(self.eta, self.nu, tau)
        v, w = self.nu[:3], self.nu[3:]
        # What an accelerometer at the origin reads: the body's acceleration less gravity.
        specific = nu_dot[:3] + np.cross(w, v) - r.T @ np.array([0.0, 0.0, GRAVITY])
        return {
            "timestamp": self.t,
            "imu": {"gyro": list(w), "accel_body": list(specific)},
            "position": list(self.eta[:3]),
            "attitude": [phi, theta, psi],
            "velocity": list(r @ v),
        }

    def handle(self, packet):
        """One SITL frame → the JSON line to send back (bytes), or None for a frame to ignore."""
        frame = decode(packet)
        if frame is None:
            return None
        rate, count, pwm = frame
        if self.last_count is not None and count < self.last_count:
            self.reset()  # SITL restarted
        tau = B @ t200(pwm[:8])
        if count != self.last_count:  # a re-sent frame (SITL waiting): the state again, no step
            self.step(tau, min(1.0 / rate, 0.01))
        self.last_count = count
        return ("\n" + json.dumps(self.state(tau)) + "\n").encode()


def serve(port, backend):
    """Answer SITL's frames on UDP `port` until interrupted."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("0.0.0.0", port))
    while True:
        packet, sitl = sock.recvfrom(1024)
        reply = backend.handle(packet)
        if reply is not None:
            sock.sendto(reply, sitl)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--port", type=int, default=9002, help="the UDP port SITL sends to (9002)")
    parser.add_argument("--depth", type=float, default=1.0, help="the starting depth (m)")
    args = parser.parse_args()
    try:
        serve(args.port, Backend(start=(0.0, 0.0, args.depth, 0.0, 0.0, 0.0)))
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
