"""The vehicle-side guard (guard/dsa_guard.lua) under a Lua 5.4 interpreter (lupa), against the
scripting bindings as ArduPilot documents them (guard_host.py): outputs follow fresh commands;
commands that stop bring every output back to ArduSub's own within the stated bound; a restart
stays neutral until the bridge re-arms it with neutral; a disarmed vehicle, another system id and
a release are not followed; a payload whose trailing zeros MAVLink 2 cut is read right.

    pip install lupa pymavlink pytest
    pytest crates/ardusub-bridge/tests/python/test_guard.py
"""
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from guard_host import GuardHost

BOUND_MS = 520  # FRESH_MS + PERIOD_MS + HOLD_MS: the bound the README states
GCS = mav.MAVLink(None, srcSystem=255, srcComponent=191)


def override(motors, sender=GCS, target=1, low=None):
    """The bridge's RC_CHANNELS_OVERRIDE: MOT_1..8 on channels 9..16, channels 1..8 as given
    (65535: leave them), as MAVLink 2 bytes."""
    low = low or [65535] * 8
    m = mav.MAVLink_rc_channels_override_message(target, 1, *low, *motors, 65535, 65535)
    return m.pack(sender)


def feed(host, motors, periods, every_ms=100, **kw):
    for _ in range(periods):
        host.deliver(override(motors, **kw))
        host.advance(every_ms)


def outputs(host):
    return [host.output(i) for i in range(8)]


PULSES = [1600, 1400, 1550, 1450, 1700, 1300, 1650, 1350]


def test_it_follows_only_after_the_bridges_neutral_then_applies_every_motor():
    g = GuardHost()
    feed(g, PULSES, 5)
    assert outputs(g) == [1500] * 8 and g.state() == 0.0  # never re-armed: not followed
    feed(g, [1500] * 8, 3)
    assert g.state() == 1.0
    feed(g, PULSES, 1)
    assert outputs(g) == PULSES


@pytest.mark.parametrize("stop_after_ms", [0, 7, 19, 40, 95])
def test_commands_that_stop_leave_the_motors_to_ardusub_within_the_bound(stop_after_ms):
    g = GuardHost()
    feed(g, [1500] * 8, 3)
    feed(g, PULSES, 3)
    g.advance(stop_after_ms)
    assert outputs(g) == PULSES
    # The bridge dies: nothing more arrives. Measure when every output is ArduSub's again.
    last = g.now_ms - stop_after_ms - 100  # the last command's arrival
    t = g.now_ms
    while outputs(g) != [1500] * 8:
        g.advance(1)
        assert g.now_ms - last <= BOUND_MS + 5, f"still {outputs(g)} at {g.now_ms - last} ms"
    assert g.now_ms - last <= BOUND_MS
    assert g.now_ms > t  # it did hold a moment (not a test that cannot fail)
    g.advance(600)
    assert g.state() == 0.0 and outputs(g) == [1500] * 8


def test_a_command_that_resumes_after_a_lapse_is_not_followed_until_neutral_again():
    g = GuardHost()
    feed(g, [1500] * 8, 3)
    feed(g, PULSES, 2)
    g.advance(800)  # a lapse
    feed(g, PULSES, 10)
    assert outputs(g) == [1500] * 8 and g.state() == 0.0
    feed(g, [1500] * 8, 3)
    feed(g, PULSES, 1)
    assert outputs(g) == PULSES


def test_a_restarted_guard_stays_neutral_while_an_old_command_streams():
    first = GuardHost()
    feed(first, [1500] * 8, 3)
    feed(first, PULSES, 3)
    assert outputs(first) == PULSES
    # The autopilot (or the script) restarts while the bridge goes on with its command.
    restarted = GuardHost()
    feed(restarted, PULSES, 20)
    assert outputs(restarted) == [1500] * 8 and restarted.state() == 0.0


def test_disarmed_another_sender_another_target_and_a_release_are_not_followed():
    g = GuardHost()
    feed(g, [1500] * 8, 3)
    feed(g, PULSES, 1)
    assert outputs(g) == PULSES
    g.armed = False
    feed(g, PULSES, 6)
    assert outputs(g) == [1500] * 8
    g.armed = True
    other = mav.MAVLink(None, srcSystem=254, srcComponent=190)
    feed(g, [1500] * 8, 3, sender=other)
    feed(g, PULSES, 3, sender=other)
    assert outputs(g) == [1500] * 8 and g.state() == 0.0
    feed(g, [1500] * 8, 3, target=2)
    feed(g, PULSES, 3, target=2)
    assert outputs(g) == [1500] * 8
    # Re-armed, then the bridge's release (65534 on 9..16): stepped aside at once.
    feed(g, [1500] * 8, 3)
    feed(g, PULSES, 1)
    assert outputs(g) == PULSES
    feed(g, [65534] * 8, 1)
    g.advance(250)
    assert outputs(g) == [1500] * 8 and g.state() == 0.0


def test_the_ground_station_id_is_read_from_either_name_and_a_truncated_payload_decodes():
    g = GuardHost(params={"SYSID_MYGCS": None, "MAV_GCS_SYSID": 200.0})
    station = mav.MAVLink(None, srcSystem=200, srcComponent=191)
    feed(g, [1500] * 8, 3, sender=station)
    # Channels 15-18 zero: MAVLink 2 cuts those trailing zero bytes off the payload; a zero on
    # 9..16 means "leave it", so the guard steps aside, reading the cut payload as zeros.
    cut = [1600, 1400, 1550, 1450, 1700, 1300, 0, 0]
    frame = mav.MAVLink_rc_channels_override_message(1, 1, *[65535] * 8, *cut, 0, 0).pack(station)
    assert frame[1] < 38  # the payload was cut
    g.deliver(frame)
    g.advance(100)
    assert g.state() == 0.0 and outputs(g) == [1500] * 8


def test_a_script_error_stops_it_and_the_outputs_return_within_the_hold():
    g = GuardHost()
    feed(g, [1500] * 8, 3)
    feed(g, PULSES, 2)
    assert outputs(g) == PULSES
    g.lua.globals().SRV_Channels = None  # the next call errors: AP_Scripting stops the script
    t = g.now_ms
    while outputs(g) != [1500] * 8:
        g.advance(1)
    assert not g.running and g.now_ms - t <= 200 + 20
