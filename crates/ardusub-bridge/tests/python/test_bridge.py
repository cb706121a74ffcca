"""The ardusub-bridge binary against an ArduSub emulator written with pymavlink (emulator.py),
over UDP on the loopback interface, in real time. Each test bounds its own time.

    pip install pymavlink pytest numpy   # and the project's Python package (crates/python)
    cargo build --release -p ardusub-bridge
    pytest crates/ardusub-bridge/tests/python

The binary is looked for in $DSA_BIN_DIR, then $CARGO_TARGET_DIR/release, then target/release.
"""
import csv
import math
import os
import pathlib
import socket
import subprocess
import sys
import time

import pytest

import numpy as np
import digital_sg_adaptive as dsa

from emulator import Emulator, MANUAL, STABILIZE, in_process

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parents[3]


def binary():
    for d in (os.environ.get("DSA_BIN_DIR"),
              os.environ.get("CARGO_TARGET_DIR") and os.path.join(os.environ["CARGO_TARGET_DIR"], "release"),
              ROOT / "target" / "release"):
        if d and (pathlib.Path(d) / "ardusub-bridge").exists():
            return str(pathlib.Path(d) / "ardusub-bridge")
    pytest.fail("ardusub-bridge not built: cargo build --release -p ardusub-bridge")


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_flight(tmp_path, emulator_args, bridge_args, name="bridge"):
    """Starts the bridge (udpin on a free port) and an emulator; returns (emulator, process, log)."""
    port = free_port()
    log = tmp_path / f"{name}.csv"
    wait = [] if "--wait" in bridge_args else ["--wait", "10"]
    proc = subprocess.Popen([binary(), "--connect", f"udpin:127.0.0.1:{port}", "--log", str(log),
                             *wait, *bridge_args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    emu = Emulator(port, **emulator_args)
    emu.start()
    return emu, proc, log


def fly(tmp_path, emulator_args, bridge_args, timeout=60):
    """Runs the bridge against an emulator to its end; returns (emulator, process)."""
    return finish_flight(*start_flight(tmp_path, emulator_args, bridge_args), timeout)


def finish_flight(emu, proc, log, timeout):
    """Waits for the bridge to end (at most `timeout` s), then stops the emulator."""
    try:
        out, err = proc.communicate(timeout=timeout)
        time.sleep(0.3)  # the emulator reads the bridge's last datagrams (the release)
    finally:
        if proc.poll() is None:
            proc.kill()
        emu.stopped.set()
        emu.join(timeout=5)
    proc.stdout_text, proc.stderr_text = out, err
    proc.log = log
    return emu, proc


def rows(log):
    with open(log, newline="") as f:
        return list(csv.DictReader(f))


def held_pose(emu):
    """The pose at the mission's start (the controller's first step, nine periods before its
    first command goes out: the start check) — what station keeping holds. Not the emulator's
    first pose: the vehicle sinks until the bridge has heard a heartbeat (at 1 Hz) and started."""
    t_start = first_command(emu) - 0.9
    return t_start, next(eta for t, eta, _ in emu.trace if t >= t_start)


def first_command(emu):
    """When the first command (not the waiting neutral) reached the vehicle."""
    times = [t for t, ch in emu.overrides if not neutral(ch)]
    times += [t for t, m in emu.motor_overrides if m != [1500] * 8]
    return min(times)


def path_rms(trace, reference, start, since=3.0, until=22.0):
    """RMS position error against the path flown from `start`, over since ≤ t < until."""
    r0 = reference(0.0)[0]
    e = [np.linalg.norm(eta[:3] - (start + reference(t)[0] - r0)[:3]) for t, eta in trace if since <= t < until]
    return math.sqrt(sum(x * x for x in e) / max(len(e), 1))


def hold_in_process(mode, seconds, idle):
    """Station keeping for `seconds` in process (the binary's defaults: the robust preset, the
    Wu 2018 M), the mission starting after the plant sank for `idle` s as it did before the
    bridge's start: the RMS position error over 3 s ≤ t < seconds of the mission."""
    m = dsa.Vehicle.preset("bluerov2_heavy_wu2018").mass_matrix()
    controller = dsa.Controller(m, preset="robust")
    still = lambda t: (np.zeros(6), np.zeros(6))  # noqa: E731
    trace = in_process(controller, still, seconds, mode=mode, idle=idle)
    return path_rms(trace, still, trace[0][1], until=seconds)


def neutral(ch):
    return all(c == 1500 for c in ch)


def test_station_keeping_holds_the_start_pose_against_the_vehicles_weight(tmp_path):
    # The plant sinks at 0.03 m/s² uncontrolled (2.4 m in 12 s, less its drag): the bridge
    # must learn and hold it, through ArduSub's mixer and the T200's asymmetric thrust.
    emu, proc = fly(tmp_path, dict(duration=25.0), ["--duration", "12"])
    assert proc.returncode == 0, proc.stderr_text
    t_start, held = held_pose(emu)
    # Over the mission's 3 s ≤ t < 12 s, as in process (not the sinking after the release).
    rms = emu.pose_error(held[:3], since=t_start + 3.0, until=t_start + 12.0)
    local = hold_in_process("wrench", 12.0, idle=t_start)
    print(f"station keeping: RMS position error {rms:.4f} m through MAVLink, {local:.4f} m in process")
    assert rms < 0.05 and rms <= 1.5 * local, (rms, local)
    # The firmware's version was asked for and reported (AUTOPILOT_VERSION).
    assert "the vehicle's firmware: 4.5.3 (official, git 0123abcd)" in proc.stderr_text, proc.stderr_text
    # The override went out, and the channels were released at the end.
    assert emu.overrides, "no override received"
    assert emu.channels == [0] * 6
    r = rows(proc.log)
    assert any(x["action"] == "command" for x in r)
    # The depth sensor's pressure is logged and agrees with the EKF's depth (sea water, 1 cm).
    depth = [((float(x["pressure_hpa"]) - 1013.25) * 100 / (1025 * 9.80665), float(x["eta_z"]))
             for x in r if x["pressure_hpa"] and x["eta_z"]]
    assert depth and all(abs(a - b) < 0.01 for a, b in depth), depth[:3]


def test_arm_and_manual_are_asked_for_only_with_the_flag(tmp_path):
    # Without --arm: the bridge waits for the pilot, never arms, never commands, and gives up
    # after --wait with the reason.
    emu, proc = fly(tmp_path, dict(armed=False, mode=STABILIZE, duration=8.0), ["--duration", "2", "--wait", "3"],
                    timeout=20)
    assert proc.returncode == 1, proc.stderr_text
    assert "not armed in MANUAL" in proc.stderr_text, proc.stderr_text
    assert not emu.armed and emu.mode == STABILIZE
    assert emu.overrides == []
    emu, proc = fly(tmp_path, dict(armed=False, mode=STABILIZE, duration=20.0), ["--arm", "--duration", "3"])
    assert proc.returncode == 0, proc.stderr_text
    assert emu.armed and emu.mode == MANUAL
    assert any(not neutral(ch) for _, ch in emu.overrides)


def tracking(emu, proc, scenario_file, mode, until):
    """The tracking RMS along the scenario's path through MAVLink and for the same loop in
    process (same controller, rates, output, mixer or allocation, T200s), over 3 s ≤ t < until of
    the mission; returns (bridge RMS, in-process RMS, the start pose, the log's rows, a line to
    print)."""
    scenario = dsa.Scenario.from_file(scenario_file)
    # The mission's clock in the emulator's. The two processes' clocks differ by an offset: found
    # as the shift that best lays the bridge's logged state (each period's pose, brought to the
    # tick) on the emulator's true trajectory (1 ms grid, ±0.3 s), then the mission's start on
    # the bridge's clock (the log's first step). The state is the bridge's own reading of the
    # truth, so this aligns clocks, not the tracking.
    log = rows(proc.log)
    ts = np.array([t for t, _, _ in emu.trace])
    truth = np.array([eta[:3] for _, eta, _ in emu.trace])
    states = [(float(x["now"]), np.array([float(x["eta_x"]), float(x["eta_y"]), float(x["eta_z"])]))
              for x in log if x["eta_x"]]

    st = np.array([t for t, _ in states])
    sx = np.array([p[0] for _, p in states])

    def misfit(offset):
        inside = (st + offset > 0) & (st + offset < ts[-1])
        e = np.interp(st[inside] + offset, ts, truth[:, 0]) - sx[inside]
        return float(np.sqrt(np.mean(np.square(e))))
    offset = min(np.arange(-0.3, 0.3, 0.001), key=misfit)
    first = next(x for x in log if x["t"])
    t0 = float(first["now"]) - float(first["t"]) + offset
    # The path is flown from the pose at the mission's start (the vehicle sinks until then).
    start = next(eta for t, eta, _ in emu.trace if t >= t0)
    bridge_rms = path_rms([(t - t0, eta) for t, eta, _ in emu.trace if t >= t0], scenario.reference, start,
                          until=until)
    # The same start in process: the plant sank for t0 before the mission began.
    ref_trace = in_process(scenario.controller(), scenario.reference, until, mode=mode, idle=t0)
    local_rms = path_rms(ref_trace, scenario.reference, ref_trace[0][1], until=until)
    line = (f"({mode}): tracking RMS {bridge_rms:.2e} m through MAVLink, {local_rms:.2e} m in process "
            f"(clock offset {offset * 1e3:+.0f} ms, the bridge's state against the truth {misfit(offset):.1e} m RMS)")
    return bridge_rms, local_rms, start, log, line


def short_move(tmp_path, mode):
    """The 1.5 m / 0.5 m / 30° move through the emulator in `mode` ("wrench" or "thrusters"),
    against the same loop in process: (emulator, bridge RMS, in-process RMS, final error, final
    heading, the log's rows)."""
    # The first heartbeat a second in: the mission starts with the vehicle already sinking.
    emu, proc = fly(tmp_path, dict(duration=35.0, heartbeat_from=1.0, guard=mode == "thrusters"),
                    ["--scenario", str(HERE / "short_move.ron"), "--output", mode], timeout=60)
    assert proc.returncode == 0, proc.stderr_text
    bridge_rms, local_rms, start, log, line = tracking(emu, proc, HERE / "short_move.ron", mode, 22.0)
    # Where the vehicle was when the bridge released it (the path's end, 22 s in): the path is
    # +1.5 m north and +0.5 m down from the start, then a 30° turn.
    t_end = max([t for t, _ in emu.overrides] + [t for t, _ in emu.motor_overrides])
    final = next(eta for t, eta, _ in emu.trace if t >= t_end)
    err = math.dist(final[:3], [start[0] + 1.5, start[1], start[2] + 0.5])
    print(f"short move {line}")
    print(f"short move ({mode}): start {start[:3]}, at the release ({t_end:.1f} s) {final[:3]}: "
          f"error {err:.4f} m, heading {math.degrees(final[5]):.1f}°")
    return emu, bridge_rms, local_rms, err, final[5], log


def test_the_papers_manoeuvre_in_both_modes(tmp_path):
    # 205 s each, in real time: the two modes fly at once, each against its own emulator.
    flights = {}
    for mode in ("wrench", "thrusters"):
        flights[mode] = start_flight(tmp_path, dict(duration=230.0, guard=mode == "thrusters"),
                                     ["--scenario", str(HERE / "paper_manoeuvre.ron"), "--output", mode],
                                     name=mode)
    done = {mode: finish_flight(*f, timeout=260) for mode, f in flights.items()}
    for mode, (emu, proc) in done.items():
        assert proc.returncode == 0, proc.stderr_text
        bridge_rms, local_rms, _, log, line = tracking(emu, proc, HERE / "paper_manoeuvre.ron", mode, 205.0)
        limited = sum(1 for x in log if x["limited"] not in ("", "0"))
        print(f"paper's manoeuvre {line}; {limited} periods with a thruster at a limit")
        assert bridge_rms <= 1.5 * local_rms, (mode, bridge_rms, local_rms)
        if mode == "thrusters":
            assert limited == 0


def test_a_short_move_is_flown_through_the_emulator(tmp_path):
    emu, bridge_rms, local_rms, err, heading, _ = short_move(tmp_path, "wrench")
    assert bridge_rms <= 1.5 * local_rms, (bridge_rms, local_rms)
    assert err < 0.1 and abs(heading - 0.5236) < 0.05, (err, heading)


def test_a_short_move_in_the_thruster_mode_through_the_guard(tmp_path):
    emu, bridge_rms, local_rms, err, heading, log = short_move(tmp_path, "thrusters")
    assert bridge_rms <= 1.5 * local_rms, (bridge_rms, local_rms)
    assert err < 0.1 and abs(heading - 0.5236) < 0.05, (err, heading)
    # No thruster at a limit (so the in-process loop's B⁺τ is the bridge's allocation), the
    # battery's 16 V used, the pilot channels never touched, the motors released at the end.
    assert all(x["limited"] in ("", "0") for x in log)
    assert {x["output_volts"] for x in log if x["output_volts"]} >= {"16.0"}
    assert emu.channels == [0] * 6 and emu.motors == [0] * 8
    assert any(m != [1500] * 8 for _, m in emu.motor_overrides)


def test_station_keeping_in_the_thruster_mode_and_no_pulse_before_the_pilot_arms(tmp_path):
    # The guard is gated by arming, and the bridge sends nothing while the vehicle is disarmed.
    emu, proc = fly(tmp_path, dict(armed=False, mode=STABILIZE, duration=8.0, guard=True),
                    ["--output", "thrusters", "--duration", "2", "--wait", "3"], timeout=20)
    assert proc.returncode == 1, proc.stderr_text
    assert emu.motor_overrides == [] and emu.motors == [0] * 8
    emu, proc = fly(tmp_path, dict(duration=25.0, guard=True), ["--output", "thrusters", "--duration", "12"])
    assert proc.returncode == 0, proc.stderr_text
    t_start, held = held_pose(emu)
    # Over the mission's 3 s ≤ t < 12 s, as in process (not the sinking after the release).
    rms = emu.pose_error(held[:3], since=t_start + 3.0, until=t_start + 12.0)
    local = hold_in_process("thrusters", 12.0, idle=t_start)
    print(f"station keeping (thruster mode): RMS position error {rms:.4f} m through MAVLink, {local:.4f} m in process")
    assert rms < 0.05 and rms <= 1.5 * local, (rms, local)
    assert emu.motors == [0] * 8, "released at the end"
    assert emu.channels == [0] * 6, "the pilot channels untouched"


def test_a_dvls_velocity_is_used_when_asked_for_and_the_vehicle_sends_one(tmp_path):
    # The EKF's velocities zeroed: the only velocity is the DVL's (5 Hz, 1 cm/s noise).
    emu, proc = fly(tmp_path, dict(duration=25.0, dvl=True, ekf_velocity=False),
                    ["--duration", "10", "--dvl-velocity"])
    assert proc.returncode == 0, proc.stderr_text
    t_start, held = held_pose(emu)
    rms = emu.pose_error(held[:3], since=t_start + 3.0)
    r = rows(proc.log)
    used = [x for x in r if x["action"] == "command"]
    with_dvl = [x for x in used if x["dvl_age"]]
    print(f"DVL: RMS position error {rms:.4f} m; {len(with_dvl)} of {len(used)} commands on the DVL's velocity")
    assert rms < 0.05, rms
    assert len(with_dvl) >= 0.9 * len(used)
    # ν's linear part is the DVL's: not the zero the EKF sent.
    assert any(abs(float(x["nu_u"])) > 1e-4 for x in with_dvl)


def test_an_estimator_between_a_noisy_dvl_and_the_controller_still_flies(tmp_path):
    emu, proc = fly(tmp_path, dict(duration=25.0, dvl=True, ekf_velocity=False),
                    ["--duration", "10", "--dvl-velocity", "--estimator", "force-input"])
    assert proc.returncode == 0, proc.stderr_text
    t_start, held = held_pose(emu)
    rms = emu.pose_error(held[:3], since=t_start + 3.0, until=t_start + 10.0)
    print(f"DVL through the force-input estimator: RMS position error {rms:.4f} m")
    assert rms < 0.05, rms


def test_telemetry_that_stops_is_neutral_within_two_periods(tmp_path):
    emu, proc = fly(tmp_path, dict(stop_telemetry_at=6.0, duration=12.0), ["--duration", "60"], timeout=30)
    # A failsafe ended the run: status 1, neutral, then released.
    assert proc.returncode == 1, proc.stderr_text
    assert "the state is" in proc.stderr_text and "old (the bound is 0.3 s)" in proc.stderr_text
    t_neutral = next(t for t, ch in emu.overrides if t > 6.0 and neutral(ch))
    # The last state arrived just before 6.0 s; stale after 0.3 s; neutral at the next tick:
    # 0.3 s + two periods (0.2 s) at most, and the loopback's scheduling.
    print(f"neutral {t_neutral - 6.0:.3f} s after the telemetry stopped")
    assert t_neutral - 6.0 <= 0.3 + 0.2 + 0.05
    assert emu.channels == [0] * 6


def test_a_pilots_switch_out_of_manual_is_neutral_within_a_fast_heartbeat(tmp_path):
    # The bridge asks for the HEARTBEAT at 10 Hz (ArduPilot's deferred message, its interval
    # settable): a switch to STABILIZE is seen within 0.1 s and a period, not ArduSub's 1 s.
    emu, proc = fly(tmp_path, dict(mode_at=(6.0, STABILIZE), duration=10.0), ["--duration", "60"], timeout=30)
    assert proc.returncode == 1, proc.stderr_text
    assert "left MANUAL" in proc.stderr_text, proc.stderr_text
    assert emu.heartbeat_steps == 10
    t_neutral = next(t for t, ch in emu.overrides if t > 6.0 and neutral(ch))
    print(f"neutral {t_neutral - 6.0:.3f} s after the switch out of MANUAL")
    assert t_neutral - 6.0 <= 0.1 + 0.1 + 0.1  # a heartbeat, a period, the tick and the loopback


def test_a_reboot_mid_run_is_neutral_without_a_jump(tmp_path):
    emu, proc = fly(tmp_path, dict(reboot_at=6.0, duration=10.0), ["--duration", "60"], timeout=30)
    assert proc.returncode == 1, proc.stderr_text
    assert "rebooted" in proc.stderr_text
    after = [ch for t, ch in emu.overrides if t > 6.0]
    # Neutral or released after the reboot, never another command.
    assert after and all(neutral(ch) or ch == [0] * 6 for ch in after), after


def test_packet_loss_jitter_and_garbage_still_fly(tmp_path):
    emu, proc = fly(tmp_path, dict(loss=0.1, jitter=0.05, garbage_every=20, duration=25.0),
                    ["--duration", "12"])
    assert proc.returncode == 0, proc.stderr_text
    t_start, held = held_pose(emu)
    rms = emu.pose_error(held[:3], since=t_start + 3.0)
    print(f"10 % loss, 0-50 ms jitter, garbage: RMS position error {rms:.4f} m; {proc.stderr_text.strip()}")
    assert rms < 0.08, rms
    # The garbage was counted, not fatal: "N ignored datagrams" with N > 0.
    words = proc.stderr_text.split()
    ignored = int(words[words.index("ignored") - 1])
    assert ignored > 0


def station_keeping_over(transport, connect):
    """Station keeping for 6 s over a stream link: the emulator on `transport`, the bridge given
    `connect(emulator)`; returns the RMS position error."""
    port = 0
    if transport == "tcp":
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
    emu = Emulator(port, duration=20.0, transport=transport)
    emu.start()
    time.sleep(0.2)
    try:
        proc = subprocess.run([binary(), "--connect", connect(emu, port), "--duration", "6", "--wait", "10"],
                              capture_output=True, text=True, timeout=30)
        time.sleep(0.3)
    finally:
        emu.stopped.set()
        emu.join(timeout=5)
    assert proc.returncode == 0, proc.stderr
    t_start, held = held_pose(emu)
    rms = emu.pose_error(held[:3], since=t_start + 3.0)
    print(f"{transport}: RMS position error {rms:.4f} m; {proc.stderr.strip()}")
    assert any(not neutral(ch) for _, ch in emu.overrides)
    assert emu.channels == [0] * 6
    return rms


def test_station_keeping_over_tcp():
    # The emulator serves a TCP port (as ArduPilot SITL's tcp:5760); the bridge connects.
    rms = station_keeping_over("tcp", lambda emu, port: f"tcpout:127.0.0.1:{port}")
    assert rms < 0.05, rms


def test_station_keeping_with_the_bridge_serving_tcp(tmp_path):
    # The bridge serves (tcpin, as a router's TCP client endpoint would reach it); the emulator
    # connects as a client.
    port = free_port()
    proc = subprocess.Popen([binary(), "--connect", f"tcpin:127.0.0.1:{port}", "--duration", "6", "--wait", "10"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(0.5)
    emu = Emulator(port, duration=20.0, transport="tcpclient")
    emu.start()
    emu, proc = finish_flight(emu, proc, tmp_path / "unused.csv", timeout=30)
    assert proc.returncode == 0, proc.stderr_text
    t_start, held = held_pose(emu)
    rms = emu.pose_error(held[:3], since=t_start + 3.0)
    print(f"tcpin: RMS position error {rms:.4f} m")
    assert rms < 0.05, rms
    # Nobody connects: status 2, naming the link, after --wait.
    out = subprocess.run([binary(), "--connect", f"tcpin:127.0.0.1:{free_port()}", "--wait", "1"],
                         capture_output=True, text=True, timeout=10)
    assert out.returncode == 2 and "no client connected within --wait" in out.stderr, out.stderr


def test_station_keeping_over_a_serial_line():
    # A pseudo-terminal stands for the autopilot's USB port: the bridge opens it as a serial port.
    rms = station_keeping_over("serial", lambda emu, port: f"serial:{emu.link.path}:115200")
    assert rms < 0.05, rms


def test_a_dry_run_sends_nothing_and_its_log_replays_bit_for_bit(tmp_path):
    emu, proc = fly(tmp_path, dict(duration=15.0), ["--dry-run", "--duration", "4"], timeout=30)
    assert proc.returncode == 0, proc.stderr_text
    assert emu.overrides == []
    r = rows(proc.log)
    assert any(x["ch_forward"] for x in r), "the dry run logs the channels it would send"
    replay = subprocess.run([binary(), "replay", str(proc.log)], capture_output=True, text=True, timeout=30)
    assert replay.returncode == 0, replay.stdout + replay.stderr
    steps = int(replay.stdout.split(":")[1].split()[0])
    assert steps > 20 and f"{steps} controller steps, {steps} with the logged" in replay.stdout


def test_the_thruster_mode_refuses_rc_passthrough_which_would_hold_the_last_pulse_forever(tmp_path):
    emu, proc = fly(tmp_path, dict(duration=10.0, passthrough=True, params={"SCR_ENABLE": 1.0}), ["--output", "thrusters"], timeout=20)
    assert proc.returncode == 1, proc.stderr_text
    assert "SERVO1_FUNCTION = 59" in proc.stderr_text and "passthrough" in proc.stderr_text, proc.stderr_text
    assert all(m == [1500] * 8 or m == [0] * 8 for _, m in emu.motor_overrides)


def test_a_vehicle_whose_gcs_id_differs_is_refused_before_anything_is_sent(tmp_path):
    emu, proc = fly(tmp_path, dict(duration=10.0, params={"SYSID_MYGCS": 254.0}), [], timeout=20)
    assert proc.returncode == 1, proc.stderr_text
    assert "SYSID_MYGCS = 254" in proc.stderr_text, proc.stderr_text


@pytest.mark.parametrize("mode", ["wrench", "thrusters"])
def test_a_throttle_mapping_that_is_not_neutral_at_rest_is_refused(tmp_path, mode):
    # A release whose MANUAL throttle makes the neutral stick full down: seen on SERVO_OUTPUT_RAW
    # (the vertical motors at 1900 µs: full down) before any command, and refused.
    emu, proc = fly(tmp_path, dict(duration=8.0, legacy_throttle=True, guard=mode == "thrusters"),
                    ["--output", mode], timeout=20)
    assert proc.returncode == 1, proc.stderr_text
    assert "not neutral at rest" in proc.stderr_text and "MOT_5 at 1900" in proc.stderr_text, proc.stderr_text
    assert all(neutral(ch) or ch == [0] * 6 for _, ch in emu.overrides)
    assert all(m in ([1500] * 8, [0] * 8) for _, m in emu.motor_overrides)


KILLS = int(os.environ.get("DSA_KILLS", "3"))  # per mode and phase; the README's figures: 20


def neutral_after(emu, t_kill, until):
    """The first emulator time ≥ t_kill from which the thrust stays zero (all motors at 1500 µs, or
    the mixer's inputs neutral) up to `until`; None if it never does."""
    seen = [(t, np.abs(tau).max()) for t, _, tau in emu.trace if t_kill <= t < until]
    for i, (t, _) in enumerate(seen):
        if all(f < 1e-9 for _, f in seen[i:]):
            return t
    return None


@pytest.mark.parametrize("mode", ["wrench", "thrusters"])
def test_killed_in_every_phase_the_thrusters_reach_neutral_within_the_bound(tmp_path, mode):
    # One emulated vehicle, the bridge started and killed again and again (SIGKILL, SIGINT,
    # SIGTERM in turn) while waiting, while flying and during its own stop sequence. What stops
    # the thrusters after a SIGKILL is the vehicle's side alone: the guard (thruster mode, 0.52 s)
    # or ArduSub's pilot-input failsafe (wrench mode, FS_PILOT_TIMEOUT, 1 s here).
    port = free_port()
    emu = Emulator(port, duration=3600.0, guard=mode == "thrusters", params={"FS_PILOT_TIMEOUT": 1.0})
    emu.start()
    bound = {"thrusters": 0.52, "wrench": 1.0}[mode] + 0.15  # + a period and the loopback
    worst = {}
    try:
        for phase in ("waiting", "flying", "stopping"):
            for k in range(KILLS):
                signal = ["KILL", "INT", "TERM"][k % 3]
                started = time.monotonic() - emu.start_mono
                proc = subprocess.Popen([binary(), "--connect", f"udpin:127.0.0.1:{port}", "--arm", "--wait", "10",
                                         "--output", mode], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
                if phase == "waiting":
                    time.sleep(0.3 + 0.1 * k % 0.5)
                else:
                    deadline = time.monotonic() + 8.0
                    while time.monotonic() < deadline:
                        cmds = [t for t, ch in emu.overrides if t > started and not neutral(ch)]
                        cmds += [t for t, m in emu.motor_overrides if t > started and m != [1500] * 8]
                        if cmds:
                            break
                        time.sleep(0.02)
                    assert cmds, f"{mode}/{phase}: the bridge never flew: {proc.stderr.read1().decode()}"
                    time.sleep(0.5)
                if phase == "stopping":
                    proc.send_signal(2)  # SIGINT starts the stop sequence …
                    time.sleep(0.05 + 0.02 * (k % 4))
                t_kill = time.monotonic() - emu.start_mono
                subprocess.run(["kill", f"-{signal}", str(proc.pid)], check=True)
                proc.wait(timeout=10)
                time.sleep(bound + 0.6)
                until = time.monotonic() - emu.start_mono
                t0 = neutral_after(emu, t_kill, until)
                assert t0 is not None, f"{mode}/{phase}/SIG{signal}: thrust still on {until - t_kill:.2f} s after"
                delay = max(0.0, t0 - t_kill)
                worst[phase] = max(worst.get(phase, 0.0), delay)
                assert delay <= bound, f"{mode}/{phase}/SIG{signal}: neutral {delay:.3f} s after (bound {bound} s)"
                # The emulator's FS_PILOT_INPUT (2) disarms after a silent second: --arm re-arms.
    finally:
        emu.stopped.set()
        emu.join(timeout=5)
    print(f"kills ({mode}, {KILLS} per phase): worst time to neutral " +
          ", ".join(f"{p} {w:.3f} s" for p, w in worst.items()) + f" (bound {bound:.2f} s)")


def test_the_desk_demo_runs_as_the_readme_says(tmp_path):
    # The README's desk demo: the emulator as a program, the bridge against it.
    port = free_port()
    emu = subprocess.Popen([sys.executable, str(HERE / "emulator.py"), "--port", str(port), "--duration", "12"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(0.5)
        bridge = subprocess.run([binary(), "--connect", f"udpin:127.0.0.1:{port}", "--arm", "--duration", "3",
                                 "--wait", "8"], capture_output=True, text=True, timeout=30)
        assert bridge.returncode == 0, bridge.stderr
        assert "the mission's duration ended" in bridge.stderr, bridge.stderr
        out, _ = emu.communicate(timeout=20)
    finally:
        if emu.poll() is None:
            emu.kill()
    assert emu.returncode == 0
    lines = [line for line in out.splitlines() if line.startswith("t ")]
    assert lines and "depth" in lines[-1], out
    bad = subprocess.run([sys.executable, str(HERE / "emulator.py"), "--port", "0"], capture_output=True, text=True,
                         timeout=20)
    assert bad.returncode == 2 and "--port" in bad.stderr
