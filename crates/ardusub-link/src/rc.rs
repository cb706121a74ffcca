//! RC override channels as ArduSub reads them (MAVLink `RC_CHANNELS_OVERRIDE`, #70).
//!
//! - **Values** (<https://mavlink.io/en/messages/common.html#RC_CHANNELS_OVERRIDE>): a pulse
//!   width in µs; on channels 1–8 `UINT16_MAX` (65535) leaves a channel as it is and 0 releases
//!   it back to the RC radio; on channels 9–18 0 and 65535 leave a channel as it is and 65534
//!   releases it (the wrench mode drives 1–6, the thruster mode eight of 9–18:
//!   [`crate::thrusters`]).
//! - **Which channel is which**: ArduSub's fixed mapping of MAVLink overrides
//!   (<https://ardupilot.org/sub/docs/sub-hardware.html>, *MAVLink Overrides*): 1 pitch, 2 roll,
//!   3 vertical (throttle), 4 yaw, 5 forward, 6 lateral.
//! - **Pulse to input**: in MANUAL mode ArduSub hands `RC_Channel::norm_input()` of each channel
//!   to its mixer (`ModeManual::run`, `ArduSub/mode_manual.cpp`): (pwm − trim)/(max − trim) above
//!   the trim, (pwm − trim)/(trim − min) below it, with ArduSub's defaults min 1100, trim 1500,
//!   max 1900 µs — so a normalised input x ∈ [−1, 1] is the pulse 1500 + 400 x (the yaw input is
//!   then scaled by ArduSub's `ACRO_YAW_P` ratio).

/// The neutral pulse (µs).
pub const NEUTRAL: u16 = 1500;
/// The pulse of a full positive input (µs).
pub const MAX: u16 = 1900;
/// The pulse of a full negative input (µs).
pub const MIN: u16 = 1100;
/// "Leave this channel as it is" (channels 1–8).
pub const NO_CHANGE: u16 = u16::MAX;
/// "Release this channel to the RC radio" (channels 1–8).
pub const RELEASE: u16 = 0;
/// "Release this channel to the RC radio" on channels 9–18 (`UINT16_MAX − 1`; 0 and 65535 leave
/// those as they are).
pub const RELEASE_ABOVE_8: u16 = u16::MAX - 1;

/// The pilot inputs of ArduSub's six axes, each normalised to [−1, 1], each in ArduSub's own
/// sense of its axis (mapping τ onto them — signs and the frame's limits, so that ArduSub's mixer
/// produces τ — is the bridge's wrench mode, the next part of issue 26).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PilotInput {
    /// Forward (surge).
    pub forward: f64,
    /// Lateral (sway).
    pub lateral: f64,
    /// Vertical (heave).
    pub throttle: f64,
    /// Roll.
    pub roll: f64,
    /// Pitch.
    pub pitch: f64,
    /// Yaw.
    pub yaw: f64,
}

/// The 1-based override channel of each axis: (pitch, roll, throttle, yaw, forward, lateral).
pub const CHANNELS: [usize; 6] = [1, 2, 3, 4, 5, 6];

/// The pulse (µs) of a normalised input: 1500 + 400 x, x clamped to [−1, 1]; NaN is neutral.
pub fn pulse(x: f64) -> u16 {
    if x.is_nan() {
        return NEUTRAL;
    }
    let x = x.clamp(-1.0, 1.0);
    // In [1100, 1900]: the cast cannot truncate.
    (f64::from(NEUTRAL) + 400.0 * x).round() as u16
}

/// What ArduSub's `norm_input()` makes of a pulse (the inverse of [`pulse`], for tests and the
/// emulator): (pwm − 1500)/400, clamped to [−1, 1].
pub fn norm_input(pwm: u16) -> f64 {
    ((f64::from(pwm) - f64::from(NEUTRAL)) / 400.0).clamp(-1.0, 1.0)
}

/// The eighteen override values for `input`: its six channels, the rest left as they are.
pub fn override_channels(input: &PilotInput) -> [u16; 18] {
    let mut ch = [NO_CHANGE; 18];
    let values = [
        input.pitch,
        input.roll,
        input.throttle,
        input.yaw,
        input.forward,
        input.lateral,
    ];
    for (c, v) in CHANNELS.iter().zip(values) {
        ch[c - 1] = pulse(v);
    }
    ch
}

/// Neutral on the six axes (the failsafe's command), the rest left as they are.
pub fn neutral_channels() -> [u16; 18] {
    override_channels(&PilotInput::default())
}

/// The six axes released to the RC radio (the bridge stepping aside).
pub fn released_channels() -> [u16; 18] {
    let mut ch = [NO_CHANGE; 18];
    for c in CHANNELS {
        ch[c - 1] = RELEASE;
    }
    ch
}
