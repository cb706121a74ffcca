"""The SITL JSON backend (`crates/ardusub-bridge/sitl/bluerov2_json.py`) with SITL's side of the
protocol played here as ArduPilot's `libraries/SITL/examples/JSON/readme.md` describes it: binary
servo frames in, one JSON line out. Oracles: Newton's law at rest (the first step's acceleration
is M⁻¹(τ − g) with τ from Blue Robotics' T200 readings), an accelerometer at rest reading −g, the
kinematics' NED velocity."""
import json
import pathlib
import socket
import struct
import sys
import threading

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "sitl"))
import bluerov2_json as sitl  # noqa: E402

import digital_sg_adaptive as dsa  # noqa: E402


def frame(count, pwm, rate=400, magic=sitl.MAGIC_16):
    n = 16 if magic == sitl.MAGIC_16 else 32
    pwm = list(pwm) + [0] * (n - len(pwm))
    return struct.pack(f"<HHI{n}H", magic, rate, count, *pwm)


def reply(backend, packet):
    out = backend.handle(packet)
    assert out is not None and out.startswith(b"\n") and out.endswith(b"\n")
    return json.loads(out.decode().strip())


def test_at_rest_with_neutral_pulses_the_accelerometer_reads_gravity_and_the_plant_sinks():
    b = sitl.Backend(start=(0.0, 0.0, 2.0, 0.0, 0.0, 0.0))
    r = reply(b, frame(1, [1500] * 8))
    assert set(r) >= {"timestamp", "imu", "position", "attitude", "velocity"}
    assert abs(r["timestamp"] - 1 / 400) < 1e-12
    # At rest, level: the specific force is −g along body z (up), plus the sinking acceleration.
    ax, ay, az = r["imu"]["accel_body"]
    assert abs(ax) < 1e-6 and abs(ay) < 1e-6 and abs(az + 9.80665) < 0.1, r["imu"]
    for k in range(2, 401):
        r = reply(b, frame(k, [1500] * 8))
    # One second later: sinking (the BlueROV2 Heavy of von Benzon 2022 is slightly heavy).
    assert abs(r["timestamp"] - 1.0) < 1e-9
    assert r["velocity"][2] > 0.0 and r["position"][2] > 2.0, r


def test_the_first_steps_acceleration_is_newtons_law_with_the_t200_readings():
    b = sitl.Backend()
    m = dsa.Vehicle.preset("bluerov2_heavy_vonbenzon2022").mass_matrix()
    g = dsa.Vehicle.preset("bluerov2_heavy_vonbenzon2022").restoring(np.zeros(6))
    # The four verticals at 1900 µs: 5.25 kgf each (Blue Robotics, 16 V), downward (+z).
    pwm = [1500] * 4 + [1900] * 4
    tau = np.zeros(6)
    tau[2] = 4 * 5.25 * 9.80665
    expected = np.linalg.solve(m, tau - g)
    # A short step (4 kHz), so that the damping's 33 N·s/m barely acts within it.
    dt = 1 / 4000
    r = reply(b, frame(1, pwm, rate=4000))
    got = np.array(r["velocity"]) / dt
    assert np.allclose(got, expected[:3], rtol=1e-3, atol=1e-6), (got, expected)
    # The accelerometer: that acceleration less gravity (level, at the first instant's state).
    assert abs(r["imu"]["accel_body"][2] - (expected[2] - 9.80665)) < 0.05 * abs(expected[2])


def test_a_yawing_vehicle_reports_its_turn_and_its_velocity_in_ned():
    b = sitl.Backend()
    # Yaw: the front-left and rear-right pair one way, the other pair the other (ArduSub's yaw
    # factors: +1 on MOT_1 and MOT_4, −1 on MOT_2 and MOT_3).
    pwm = [1700, 1300, 1300, 1700, 1500, 1500, 1500, 1500]
    for k in range(1, 801):
        r = reply(b, frame(k, pwm))
    assert r["imu"]["gyro"][2] > 0.05 and r["attitude"][2] > 0.05, r
    # velocity = R(Θ)·ν[:3] (the kinematics), against the backend's own state.
    want = sitl.rotation(*b.eta[3:]) @ b.nu[:3]
    assert np.allclose(r["velocity"], want, atol=1e-12)


def test_a_restart_resets_the_plant_and_other_frames_are_ignored():
    b = sitl.Backend()
    for k in range(1, 200):
        reply(b, frame(k, [1500] * 4 + [1700] * 4))
    assert b.eta[2] > 0.01
    # A re-sent frame (SITL waiting for input): the same state, no step.
    t = b.t
    reply(b, frame(199, [1500] * 8))
    assert b.t == t
    # The count going back: SITL restarted.
    r = reply(b, frame(1, [1500] * 8))
    assert abs(r["timestamp"] - 1 / 400) < 1e-12 and abs(r["position"][2]) < 1e-3
    # 32 outputs (SERVO_32_ENABLE) are read too; another magic, a short frame or rate 0 are not.
    assert b.handle(frame(2, [1500] * 8, magic=sitl.MAGIC_32)) is not None
    assert b.handle(b"\x00" * 40) is None
    assert b.handle(frame(3, [1500] * 8)[:20]) is None
    assert b.handle(frame(3, [1500] * 8, rate=0)) is None
    # No pulse (0 µs) is no thrust: the same as neutral.
    assert np.all(sitl.t200([0, 1500]) == 0.0)


def test_it_answers_over_udp_to_the_sender():
    b = sitl.Backend()
    server = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    server.bind(("127.0.0.1", 0))
    port = server.getsockname()[1]
    server.close()
    t = threading.Thread(target=lambda: _serve_once(port, b, 3), daemon=True)
    t.start()
    client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    client.settimeout(5)
    import time
    time.sleep(0.2)
    for k in range(1, 4):
        client.sendto(frame(k, [1500] * 8), ("127.0.0.1", port))
        data, _ = client.recvfrom(4096)
        r = json.loads(data.decode().strip())
        assert abs(r["timestamp"] - k / 400) < 1e-12
    t.join(timeout=5)


def _serve_once(port, backend, n):
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", port))
    for _ in range(n):
        packet, sender = sock.recvfrom(1024)
        sock.sendto(backend.handle(packet), sender)
    sock.close()
