"""The vehicle-side guard (`guard/dsa_guard.lua`) run under a real Lua 5.4 interpreter (lupa), with
ArduPilot's scripting bindings written here as `libraries/AP_Scripting/docs/docs.lua` documents
them and as the C++ behind them reads:

- `millis()` returns a uint32 userdata with `:toint()`; `param:get(name)` a number or nil;
  `arming:is_armed()` a boolean;
- `mavlink:init(num_rx_msgid, queue_length)`, `mavlink:register_rx_msgid(id)`,
  `mavlink:receive_chan()` the next registered message as the bytes of a `mavlink_message_t`
  (checksum, magic, len, incompat/compat flags, seq, sysid, compid, 24-bit msgid, then the
  payload) or nil;
- `SRV_Channels:find_channel(function)` the 0-based output of a function or nil;
  `SRV_Channels:set_output_pwm_chan_timeout(chan, pwm, timeout_ms)` overrides that output for
  the timeout, rounded up to whole main loops (`SRV_Channels::set_output_pwm_chan_timeout`:
  `loop_count = (timeout_ms*1000 + loop_period_us - 1) / loop_period_us`, decremented once per
  loop; ArduSub's main loop is 400 Hz), after which the output is its function's again;
- `gcs:send_named_float(name, value)`, `gcs:send_text(severity, text)`.

The script's `update` is called again after the milliseconds it returns, as AP_Scripting's
scheduler does; an error in it stops the script (nothing is called again).
"""
import pathlib

import lupa.lua54 as lupa

SCRIPT = pathlib.Path(__file__).resolve().parents[2] / "guard" / "dsa_guard.lua"
LOOP_US = 2500  # ArduSub's 400 Hz main loop
MOTOR1 = 33


def message_t(wire):
    """A MAVLink 2 frame as sent (magic … payload, CRC) → the bytes AP_Scripting hands the script:
    the mavlink_message_t layout (checksum first, the header, the payload as received)."""
    wire = bytes(wire)
    assert wire[0] == 0xFD, "MAVLink 2"
    length = wire[1]
    return wire[-2:] + wire[:10] + wire[10:10 + length]


class GuardHost:
    """One autopilot running the guard: its outputs, the reports it sent."""

    def __init__(self, params=None, armed=True, functions=None, loop_us=LOOP_US):
        self.params = {"SYSID_MYGCS": 255.0, "SYSID_THISMAV": 1.0}
        self.params.update(params or {})
        self.armed = armed
        # SERVOn_FUNCTION of outputs 1..8 (0-based channel i has functions[i]).
        self.functions = functions or [MOTOR1 + i for i in range(8)]
        self.loop_us = loop_us
        self.now_us = 0
        self.queue = []
        self.registered = set()
        self.counter = [0] * 16  # override loops left per output
        self.override = [None] * 16
        self.reports = []  # (ms, name, value)
        self.texts = []
        self.running = True
        self.lua = lupa.LuaRuntime(unpack_returned_tuples=True)
        self._bind()
        self.update, delay = self.lua.execute(SCRIPT.read_text())
        self.next_ms = self.now_ms + int(delay)

    def _bind(self):
        host = self
        g = self.lua.globals()
        make = self.lua.eval("""function(host)
            local function obj(methods) return setmetatable({}, {__index = methods}) end
            millis = function()
              local v = host.now_ms
              return setmetatable({}, {__index = {toint = function() return v end,
                                                  tofloat = function() return v end}})
            end
            param = obj({get = function(_, name) return host.param(name) end})
            arming = obj({is_armed = function() return host.armed end})
            mavlink = obj({
              init = function(_, n, q) return host.mav_init(n, q) end,
              register_rx_msgid = function(_, id) return host.register(id) end,
              receive_chan = function() return host.receive() end,
            })
            SRV_Channels = obj({
              find_channel = function(_, fn) return host.find_channel(fn) end,
              set_output_pwm_chan_timeout = function(_, ch, pwm, ms) host.set_timeout(ch, pwm, ms) end,
            })
            gcs = obj({
              send_named_float = function(_, name, value) host.named_float(name, value) end,
              send_text = function(_, sev, text) host.text(sev, text) end,
            })
        end""")

        class Api:
            now_ms = property(lambda _: host.now_ms)
            armed = property(lambda _: host.armed)

            @staticmethod
            def param(name):
                return host.params.get(name)

            @staticmethod
            def mav_init(n, q):
                assert n >= 1 and q >= 1

            @staticmethod
            def register(msgid):
                host.registered.add(int(msgid))
                return True

            @staticmethod
            def receive():
                if not host.queue:
                    return None
                return host.queue.pop(0)

            @staticmethod
            def find_channel(function):
                for i, f in enumerate(host.functions):
                    if f == function:
                        return i
                return None

            @staticmethod
            def set_timeout(ch, pwm, ms):
                ch, pwm, ms = int(ch), int(pwm), int(ms)
                assert 0 <= ch < 16 and 0 <= pwm <= 65535 and 0 <= ms <= 65535
                host.counter[ch] = (ms * 1000 + host.loop_us - 1) // host.loop_us
                host.override[ch] = pwm

            @staticmethod
            def named_float(name, value):
                assert len(name) <= 10
                host.reports.append((host.now_ms, name, float(value)))

            @staticmethod
            def text(sev, text):
                host.texts.append(str(text))

        make(Api())
        g.host_ok = True

    def deliver(self, wire, sysid_check=True):
        """A frame the autopilot received (its msgid registered by the script)."""
        raw = message_t(wire)
        msgid = raw[9] | (raw[10] << 8) | (raw[11] << 16)
        if msgid in self.registered:
            self.queue.append(raw)

    def advance(self, ms):
        """Runs the autopilot for `ms` milliseconds: its main loop every loop_us, the script when
        due."""
        end = self.now_us + int(ms * 1000)
        while self.now_us < end:
            self.now_us += self.loop_us
            for ch in range(16):
                if self.counter[ch] > 0:
                    self.counter[ch] -= 1
                    if self.counter[ch] == 0:
                        self.override[ch] = None
            if self.running and self.now_ms >= self.next_ms:
                try:
                    result = self.update()
                except lupa.LuaError as e:
                    self.running = False  # AP_Scripting stops a script that errors
                    self.texts.append(f"error: {e}")
                    continue
                fn, delay = result
                self.update, self.next_ms = fn, self.now_ms + int(delay)

    @property
    def now_ms(self):
        return self.now_us // 1000

    def output(self, ch, function_output=1500):
        """Output ch's pulse: the script's override while it lasts, else its function's."""
        return self.override[ch] if self.override[ch] is not None else function_output

    def state(self):
        """The last report's value (1 following, 0 neutral), or None."""
        return self.reports[-1][2] if self.reports else None
