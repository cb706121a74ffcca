//! The bridge's **thruster mode**: τ → the project's allocator → each T200's thrust → its ESC
//! pulse at the battery voltage → `RC_CHANNELS_OVERRIDE` channels 9–16 (MOT_1 … MOT_8), which the
//! vehicle-side guard (`guard/dsa_guard.lua` of the `ardusub-bridge` crate, run by ArduSub's
//! AP_Scripting) writes to the motor outputs while they keep coming.
//!
//! **What ArduSub must be set to**: `SERVO1_FUNCTION` … `SERVO8_FUNCTION` at their defaults
//! 33 … 40 (Motor1 … Motor8), `SCR_ENABLE` = 1 with the guard installed (the session's preflight
//! reads them). The guard sets each output with `SRV_Channels:set_output_pwm_chan_timeout`, which
//! writes the pulse raw: neither `SERVOn_REVERSED` nor `MOT_n_DIRECTION` applies to it, so the
//! bridge must know which motors are reversed — those whose `MOT_n_DIRECTION` is −1 (a pulse above
//! 1500 µs pushes them against the frame's direction dᵢ): for them it sends the pulse of the
//! opposite thrust, and their strong (forward) side is against dᵢ. The first channel (9) and the
//! reversed motors are settings ([`ThrusterMap::bluerov2_heavy`]).
//!
//! **RC passthrough is refused**: with `SERVOn_FUNCTION` = RCIN9 … RCIN16 an output copies RC
//! input k's `radio_in` (`SRV_Channel::output_ch`, `libraries/SRV_Channel/SRV_Channel_aux.cpp`),
//! which keeps the last override for ever once it lapses on a vehicle without an RC receiver
//! (`RC_Channel::update`), whether armed or not: a dead companion would leave the thrusters
//! running.
//!
//! **Channels 9–18 of the override** (MAVLink `RC_CHANNELS_OVERRIDE`; ArduPilot
//! `GCS_MAVLINK::handle_rc_channels_override`): 0 and 65535 leave a channel as it is, 65534
//! releases it (the guard steps aside at once). Channels 1–8 are left as they are.
//!
//! **Per period**: f = allocate(τ) inside the T200's limits at the voltage, the pulse of each
//! fᵢ by [`thruster_allocation::t200_pulse`] rounded to the µs, and the wrench those rounded
//! pulses give ([`thruster_allocation::t200_thrust`], B f) — the achieved wrench, which the bridge
//! reports to the controller ([`sg_adaptive::Controller::report_applied`]).

use crate::mixer::MixerError;
use crate::rc;
use thruster_allocation::{
    Allocator, AllocatorKind, ThrustModel, ThrusterLayout, Thrusts, bluerov2_heavy, t200_pulse,
    t200_thrust,
};
use vehicle_kinematics::Vector6;

/// The first override channel of the eight motor channels (MOT_1 on 9 … MOT_8 on 16: what the
/// guard reads).
pub const FIRST_CHANNEL_DEFAULT: usize = 9;

/// The voltage changes by less than this (V) keep the map as it is (the battery's reading
/// jitters under load).
pub const VOLTS_STEP: f64 = 0.05;

/// The thruster mode on the BlueROV2 Heavy (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct ThrusterMap {
    allocator: AllocatorKind,
    first_channel: usize,
    reversed: [bool; 8],
    volts: f64,
    layout: ThrusterLayout,
}

/// What the thruster mode sends for one τ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThrusterCommand {
    /// Motor i's pulse (µs), MOT_1 … MOT_8.
    pub pulses: [u16; 8],
    /// The thrust those pulses give (N, the T200 curve at the map's voltage).
    pub thrust: Thrusts,
    /// B f of that thrust.
    pub achieved: Vector6,
    /// How many thrusters the allocator put at a limit.
    pub limited: u32,
}

impl ThrusterMap {
    /// The BlueROV2 Heavy's eight T200s at `volts` (the project's thruster poses, MOT_1 … MOT_8),
    /// allocated by `allocator`, motor i on override channel `first_channel` + i − 1, the motors
    /// with `reversed[i − 1]` mounted against dᵢ (`MOT_i_DIRECTION` = −1).
    ///
    /// # Errors
    /// A voltage outside the T200 table (10–20 V), or a first channel other than 9, 10 or 11
    /// (the eight channels must lie within the override's 9–18, which ArduSub's passthrough reads).
    pub fn bluerov2_heavy(
        volts: f64,
        allocator: AllocatorKind,
        first_channel: usize,
        reversed: [bool; 8],
    ) -> Result<Self, MixerError> {
        if !(9..=11).contains(&first_channel) {
            return Err(MixerError::PassthroughChannel {
                first: first_channel,
            });
        }
        let layout = layout_at(volts, &reversed)?;
        Ok(Self {
            allocator,
            first_channel,
            reversed,
            volts,
            layout,
        })
    }

    /// The motors mounted against their direction.
    pub fn reversed(&self) -> [bool; 8] {
        self.reversed
    }

    /// The voltage the map uses (V).
    pub fn volts(&self) -> f64 {
        self.volts
    }

    /// The allocator.
    pub fn allocator(&self) -> AllocatorKind {
        self.allocator
    }

    /// The first passthrough channel.
    pub fn first_channel(&self) -> usize {
        self.first_channel
    }

    /// Uses `volts` from now on when it differs from the map's by [`VOLTS_STEP`] or more; true
    /// when the map changed.
    ///
    /// # Errors
    /// A voltage outside 10–20 V (the map keeps its voltage).
    pub fn set_volts(&mut self, volts: f64) -> Result<bool, MixerError> {
        if (volts - self.volts).abs() < VOLTS_STEP {
            return Ok(false);
        }
        self.layout = layout_at(volts, &self.reversed)?;
        self.volts = volts;
        Ok(true)
    }

    /// The pulses for τ (see the module docs). A non-finite τ is neutral on every motor.
    pub fn command(&self, tau: &Vector6) -> ThrusterCommand {
        if !tau.iter().all(|x| x.is_finite()) {
            return ThrusterCommand {
                pulses: [rc::NEUTRAL; 8],
                thrust: Thrusts::zeros(),
                achieved: Vector6::zeros(),
                limited: 0,
            };
        }
        let allocation = self.allocator.allocate(&self.layout, tau);
        let mut pulses = [rc::NEUTRAL; 8];
        let mut thrust = Thrusts::zeros();
        for (i, p) in pulses.iter_mut().enumerate() {
            // A reversed motor's own thrust is against dᵢ: it is sent the pulse of −fᵢ.
            let sense = if self.reversed[i] { -1.0 } else { 1.0 };
            // The voltage was checked when the map was built: the curve cannot refuse it.
            let pulse = t200_pulse(sense * allocation.thrust[i], self.volts).unwrap_or(1500.0);
            // In [1100, 1900]: the cast cannot truncate.
            *p = pulse.round() as u16;
            thrust[i] = sense * t200_thrust(f64::from(*p), self.volts).unwrap_or(0.0);
        }
        ThrusterCommand {
            pulses,
            thrust,
            achieved: self.layout.wrench(&thrust),
            limited: allocation.limited(),
        }
    }

    /// The eighteen override values for `pulses`: motor i on channel `first_channel` + i − 1,
    /// the others left as they are.
    pub fn channels(&self, pulses: &[u16; 8]) -> [u16; 18] {
        let mut ch = [rc::NO_CHANGE; 18];
        ch[self.first_channel - 1..self.first_channel + 7].copy_from_slice(pulses);
        ch
    }

    /// Neutral (1500 µs) on the eight channels.
    pub fn neutral_channels(&self) -> [u16; 18] {
        self.channels(&[rc::NEUTRAL; 8])
    }

    /// The eight channels released to the RC radio (65534 on channels 9–18).
    pub fn released_channels(&self) -> [u16; 18] {
        self.channels(&[rc::RELEASE_ABOVE_8; 8])
    }

    /// Motor i's pulse (MOT_1 … MOT_8) in override values as [`ThrusterMap::channels`] builds
    /// them.
    pub fn pulses_of(&self, ch: &[u16; 18]) -> [u16; 8] {
        let mut p = [0; 8];
        p.copy_from_slice(&ch[self.first_channel - 1..self.first_channel + 7]);
        p
    }
}

/// The layout at `volts`: a reversed motor's strong side is against its direction.
fn layout_at(volts: f64, reversed: &[bool; 8]) -> Result<ThrusterLayout, MixerError> {
    let model = ThrustModel::T200 { volts };
    let (forward, reverse) = model.limits().map_err(|source| MixerError::Model {
        thruster: 1,
        source,
    })?;
    let mut specs = bluerov2_heavy(model);
    for (spec, r) in specs.iter_mut().zip(reversed) {
        if *r {
            spec.model = ThrustModel::Limits {
                forward: reverse,
                reverse: forward,
            };
        }
    }
    ThrusterLayout::new(&specs).map_err(|_| MixerError::ThrusterCount {
        thrusters: specs.len(),
    })
}
