-- dsa_guard.lua: the vehicle-side guard of ardusub-bridge's thruster mode (ArduSub, AP_Scripting).
--
-- Nothing on the companion computer can stop the thrusters once the companion is gone (killed,
-- crashed, frozen, its tether cut). This script runs on the autopilot and drives the motors
-- itself from the bridge's commands, only while they keep coming:
--
--  * it receives the bridge's RC_CHANNELS_OVERRIDE (mavlink:register_rx_msgid), from the ground
--    station's system id (SYSID_MYGCS, or MAV_GCS_SYSID on ArduSub 4.7) addressed to this vehicle,
--    and reads MOT_1..MOT_8's pulses from channels 9..16;
--  * every 20 ms, while the newest command is at most FRESH_MS old, the vehicle is armed and the
--    guard is FOLLOWING, it sets each motor output with
--    SRV_Channels:set_output_pwm_chan_timeout(channel, pwm, HOLD_MS);
--  * otherwise it sets nothing: each output's override expires HOLD_MS after it was last set and
--    the output returns to ArduSub's own motor output (SRV_Channels::calc_pwm once the channel's
--    override counter reaches zero) -- 1500 us while disarmed (AP_Motors6DOF::output_to_motors,
--    SHUT_DOWN), the mixer of channels 1-6 in MANUAL;
--  * it starts NEUTRAL, and after any lapse (stale commands, a release, disarmed) it is NEUTRAL
--    again, latched, until REARM_NEUTRALS consecutive all-neutral (1500 us) commands arrive: a
--    restarted script, autopilot or bridge never resumes an old command;
--  * it reports its state at 5 Hz, and at once when it changes, as NAMED_VALUE_FLOAT "DSAGUARD"
--    (1 following, 0 neutral); the bridge refuses the thruster mode while no report comes.
--
-- Bound: a companion that stops at t leaves its last pulses on the motors until at most
-- t + FRESH_MS + PERIOD_MS + HOLD_MS = t + 0.52 s; a script that stops (an error, scripting
-- disabled) until at most HOLD_MS = 0.2 s after its last run.
--
-- Set up: SCR_ENABLE = 1, this file in APM/scripts on the autopilot's SD card, SERVO1..8_FUNCTION
-- = 33..40 (Motor1..8, ArduSub's defaults; not RCIN passthrough), reboot.
--
-- Bindings used (ArduPilot libraries/AP_Scripting/docs/docs.lua): millis, param:get,
-- arming:is_armed, mavlink:init, mavlink:register_rx_msgid, mavlink:receive_chan,
-- SRV_Channels:find_channel, SRV_Channels:set_output_pwm_chan_timeout, gcs:send_named_float,
-- gcs:send_text.

local PERIOD_MS = 20
local FRESH_MS = 300
local HOLD_MS = 200
local REPORT_MS = 200
local REARM_NEUTRALS = 3
local RC_CHANNELS_OVERRIDE = 70
local K_MOTOR1 = 33
local NEUTRAL = 1500
local MIN_PWM, MAX_PWM = 1100, 1900

local function gcs_id()
  return param:get('SYSID_MYGCS') or param:get('MAV_GCS_SYSID') or 255
end

local GCS_ID = gcs_id()
local MY_ID = param:get('SYSID_THISMAV') or 1

-- Each motor's output channel (0-based), or nil when SERVOn_FUNCTION has no Motor n.
local outputs = {}
for i = 1, 8 do
  outputs[i] = SRV_Channels:find_channel(K_MOTOR1 + i - 1)
end

mavlink:init(1, 10)
mavlink:register_rx_msgid(RC_CHANNELS_OVERRIDE)

local following = false
local neutrals = 0
local last_ms = nil
local pulses = nil
local last_report = nil
local reported = nil

-- An RC_CHANNELS_OVERRIDE as receive_chan gives it: mavlink_message_t (checksum u16, magic, len,
-- incompat and compat flags, seq, sysid, compid, msgid u24: 12 bytes), then the payload, whose
-- trailing zeros MAVLink 2 may have cut (padded here). Returns the sender, the target and
-- channels 9..16, or nil.
local function decode(msg)
  if type(msg) ~= 'string' or #msg < 12 then
    return nil
  end
  local len = string.byte(msg, 4)
  local sysid = string.byte(msg, 8)
  local msgid = string.byte(msg, 10) + 256 * string.byte(msg, 11) + 65536 * string.byte(msg, 12)
  if msgid ~= RC_CHANNELS_OVERRIDE then
    return nil
  end
  local payload = string.sub(msg, 13, 12 + math.min(len, 38))
  payload = payload .. string.rep('\0', 38 - #payload)
  local f = { string.unpack('<I2I2I2I2I2I2I2I2BBI2I2I2I2I2I2I2I2I2I2', payload) }
  local motors = {}
  for i = 1, 8 do
    motors[i] = f[10 + i]
  end
  return sysid, f[9], motors
end

local function all_in_range(p)
  for i = 1, 8 do
    if p[i] < MIN_PWM or p[i] > MAX_PWM then
      return false
    end
  end
  return true
end

local function all_neutral(p)
  for i = 1, 8 do
    if p[i] ~= NEUTRAL then
      return false
    end
  end
  return true
end

local function lapse()
  following = false
  neutrals = 0
end

local function take(now, p)
  if not all_in_range(p) then
    -- A release (65534), "no change" (0, 65535) or a pulse out of range: step aside.
    lapse()
    last_ms = nil
    pulses = nil
    return
  end
  if not following then
    if all_neutral(p) then
      neutrals = neutrals + 1
      if neutrals >= REARM_NEUTRALS then
        following = true
      end
    else
      neutrals = 0
    end
  end
  last_ms = now
  pulses = p
end

local function receive(now)
  for _ = 1, 10 do
    local msg = mavlink:receive_chan()
    if msg == nil then
      return
    end
    local sysid, target, p = decode(msg)
    if sysid == GCS_ID and (target == MY_ID or target == 0) then
      take(now, p)
    end
  end
end

local function update()
  local now = millis():toint()
  receive(now)
  local fresh = last_ms ~= nil and now - last_ms <= FRESH_MS
  if not fresh or not arming:is_armed() then
    if following then
      gcs:send_text(4, 'dsa_guard: commands stopped, motors back to ArduSub')
    end
    lapse()
  elseif following and pulses ~= nil then
    for i = 1, 8 do
      if outputs[i] ~= nil then
        SRV_Channels:set_output_pwm_chan_timeout(outputs[i], pulses[i], HOLD_MS)
      end
    end
  end
  if last_report == nil or now - last_report >= REPORT_MS or reported ~= following then
    last_report = now
    reported = following
    gcs:send_named_float('DSAGUARD', following and 1 or 0)
  end
  return update, PERIOD_MS
end

gcs:send_text(6, 'dsa_guard: running, neutral until the bridge re-arms it')
return update, PERIOD_MS
