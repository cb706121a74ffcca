//! ArduSub's mixer for the BlueROV2 Heavy, and the bridge's **wrench mode**: τ mapped onto the
//! six pilot inputs so that ArduSub's own mixer produces it.
//!
//! **What ArduSub does with the six inputs** (MANUAL mode; ArduPilot
//! `libraries/AP_Motors/AP_Motors6DOF.cpp`, `setup_motors` case `SUB_FRAME_VECTORED_6DOF` and
//! `output_armed_stabilizing_vectored_6dof`; `ArduSub/mode_manual.cpp`, `ModeManual::run`):
//! each motor i mixes its two groups,
//!
//! ```text
//! rpt_i = roll·R_i + pitch·P_i + throttle·T_i        (the vertical thrusters 5–8)
//! yfl_i = yaw·Y_i + forward·F_i + lateral·L_i        (the horizontal thrusters 1–4)
//! out_i = clamp(dir_i · (rpt_i / rpt_max + yfl_i / yfl_max), −1, 1)
//! ```
//!
//! with rpt_max, yfl_max the largest |rpt_i|, |yfl_i| of the group or 1 (a saturated group is
//! scaled down as a whole, its direction kept), dir_i the parameter `MOT_i_DIRECTION` (±1) and
//! the PWM `1500 + 400·out_i` (`calc_thrust_to_pwm`). `MOT_i_DIRECTION` is set so that a motor
//! pushes the way the factors mean (ArduSub's motor test): this model takes the vehicle as so
//! configured, dir_i·(the motor's own sense) = 1, and leaves dir_i out. The factors R, P, Y, T, F, L are
//! [`VECTORED_6DOF`]. The yaw input reaches the mixer multiplied by `ACRO_YAW_P / 4.5` (1 at
//! ArduSub's default); the throttle channel as the bidirectional throttle (`(norm_input + 1)/2`,
//! then `2(t − 0.5)`): the pulse 1500 + 400x is the input x on every axis. Revisions of ArduSub
//! that pass `norm_input()` straight need RC3_TRIM at the bottom for that to hold; the session
//! checks it on the vehicle before a start (ArduSub's motors at rest with the bridge's neutral:
//! [`crate::session`]).
//!
//! **Signs** (ArduSub's own sense of its axes): forward = surge ahead, lateral = to starboard,
//! throttle = **up**, roll = starboard down, pitch = nose up, yaw = clockwise seen from above. In
//! the project's body frame (FRD) these are +X, +Y, −Z, +K, +M, +N; nothing of that is written
//! into [`WrenchMap`] — it follows from the thruster geometry (the project's
//! [`thruster_allocation::bluerov2_heavy`], whose T1…T8 are ArduSub's MOT_1…8) and the factor
//! table, and a test checks that every input drives its own axis with that sign.
//!
//! **The wrench mode's model**: thruster i gives f_i = k_i·out_i (k_i = the mean of the T200's
//! forward and reverse maximum thrust at the battery voltage), so τ = B·K·F·p =: A p for the
//! pilot inputs p, and the bridge sends p = A⁻¹τ, each saturated group scaled as ArduSub scales
//! it. The T200's thrust is not linear in its PWM and is ~30 % weaker in reverse: the wrench
//! mode gives the direction of τ and its size to those limits — the thruster mode (the project's
//! allocator and the T200's curve) is the accurate one.

use crate::rc::PilotInput;
use thiserror::Error;
use thruster_allocation::{ThrustModel, ThrusterLayout};
use vehicle_kinematics::{Matrix6, Vector6};

/// ArduSub's factors for `SUB_FRAME_VECTORED_6DOF` (the BlueROV2 Heavy), motor by motor
/// (MOT_1…MOT_8): roll, pitch, yaw, throttle, forward, lateral. Transcribed from
/// `AP_Motors6DOF::setup_motors` (ArduPilot `libraries/AP_Motors/AP_Motors6DOF.cpp`).
pub const VECTORED_6DOF: [[f64; 6]; 8] = [
    [0.0, 0.0, 1.0, 0.0, -1.0, 1.0],
    [0.0, 0.0, -1.0, 0.0, -1.0, -1.0],
    [0.0, 0.0, -1.0, 0.0, 1.0, 1.0],
    [0.0, 0.0, 1.0, 0.0, 1.0, -1.0],
    [1.0, -1.0, 0.0, -1.0, 0.0, 0.0],
    [-1.0, -1.0, 0.0, -1.0, 0.0, 0.0],
    [1.0, 1.0, 0.0, -1.0, 0.0, 0.0],
    [-1.0, 1.0, 0.0, -1.0, 0.0, 0.0],
];

/// ArduSub's `ACRO_YAW_P` default (the yaw input is scaled by `ACRO_YAW_P` / this in MANUAL).
pub const ACRO_YAW_P_DEFAULT: f64 = 4.5;

/// Why a mixer or a wrench map cannot be built: the value that broke it.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum MixerError {
    /// The wrench map needs one thruster per motor of the frame.
    #[error("the layout has {thrusters} thrusters; ArduSub's vectored 6-DOF frame has 8 motors")]
    ThrusterCount {
        /// The layout's thruster count.
        thrusters: usize,
    },
    /// A thrust model's limits could not be read.
    #[error("thruster {thruster}: {source}")]
    Model {
        /// 1-based thruster number.
        thruster: usize,
        /// The model's error.
        source: thruster_allocation::ModelError,
    },
    /// ArduSub's `ACRO_YAW_P` must be a positive number.
    #[error("ACRO_YAW_P must be > 0 and finite, got {value}")]
    YawGain {
        /// The value given.
        value: f64,
    },
    /// The thruster mode's eight passthrough channels must lie within the override's 9–18.
    #[error(
        "the first passthrough channel must be 9, 10 or 11 (eight channels within 9–18), got {first}"
    )]
    PassthroughChannel {
        /// The first channel given.
        first: usize,
    },
    /// The six inputs do not reach the six axes (A is singular).
    #[error("the mixer's inputs do not span the six axes (smallest singular value {smallest:.3e})")]
    Singular {
        /// The smallest singular value of A.
        smallest: f64,
    },
}

/// ArduSub's vectored 6-DOF mixer (on a vehicle whose `MOT_i_DIRECTION` pass ArduSub's motor
/// test, see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mixer {
    factors: [[f64; 6]; 8],
}

/// The six inputs in the factor table's order: roll, pitch, yaw, throttle, forward, lateral.
fn as_array(p: &PilotInput) -> [f64; 6] {
    [p.roll, p.pitch, p.yaw, p.throttle, p.forward, p.lateral]
}

fn from_array(a: &[f64; 6]) -> PilotInput {
    PilotInput {
        roll: a[0],
        pitch: a[1],
        yaw: a[2],
        throttle: a[3],
        forward: a[4],
        lateral: a[5],
    }
}

/// ArduSub's scale of each group, vertical then horizontal: its largest |raw output|, or 1.
fn group_scales(raw: &[f64; 8]) -> (f64, f64) {
    let max = |g: &[usize; 4]| g.iter().fold(1.0f64, |m, &i| m.max(raw[i].abs()));
    (max(&VERTICAL), max(&HORIZONTAL))
}

/// The motors of the vertical group (roll, pitch, throttle) and the horizontal one.
const VERTICAL: [usize; 4] = [4, 5, 6, 7];
const HORIZONTAL: [usize; 4] = [0, 1, 2, 3];

impl Mixer {
    /// The BlueROV2 Heavy's frame.
    pub fn vectored_6dof() -> Self {
        Self {
            factors: VECTORED_6DOF,
        }
    }

    /// The motor outputs in [−1, 1] ArduSub computes from `input` (the inputs as they reach the
    /// mixer: yaw already scaled by `ACRO_YAW_P`; NaN inputs are neutral, as the channels'
    /// pulses make them).
    pub fn outputs(&self, input: &PilotInput) -> [f64; 8] {
        let p = as_array(input).map(|x| if x.is_nan() { 0.0 } else { x });
        let mut raw = [0.0; 8];
        for (r, f) in raw.iter_mut().zip(&self.factors) {
            *r = f.iter().zip(&p).map(|(a, b)| a * b).sum();
        }
        let (v, h) = group_scales(&raw);
        let mut out = [0.0; 8];
        for i in 0..8 {
            let scale = if VERTICAL.contains(&i) { v } else { h };
            out[i] = (raw[i] / scale).clamp(-1.0, 1.0);
        }
        out
    }
}

/// The wrench mode: τ (body FRD: X, Y, Z, K, M, N in N and N·m) onto the six pilot inputs.
#[derive(Clone, Debug, PartialEq)]
pub struct WrenchMap {
    mixer: Mixer,
    /// B, the layout's allocation matrix (thruster i = MOT_i).
    b: thruster_allocation::AllocationMatrix,
    /// Thrust per unit output of each thruster (N).
    k: [f64; 8],
    /// τ = A p for the inputs p as they reach the mixer (roll, pitch, yaw, throttle, forward,
    /// lateral), in the linear model.
    a: Matrix6,
    a_inv: Matrix6,
    yaw_gain: f64,
}

/// What the wrench mode sends for one τ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WrenchCommand {
    /// The six channels' inputs (yaw before ArduSub's `ACRO_YAW_P` scaling).
    pub input: PilotInput,
    /// The wrench the linear model says ArduSub's mixer produces from it (= τ unless a group
    /// saturated).
    pub achieved: Vector6,
    /// A group (vertical: roll, pitch, heave; horizontal: yaw, surge, sway) was scaled down to
    /// fit its motors.
    pub saturated: bool,
}

impl WrenchMap {
    /// The map of `mixer` on `layout` (thruster i is ArduSub's MOT_i), each thruster's thrust per
    /// unit output the mean of its model's forward and reverse limits, with the vehicle's
    /// `ACRO_YAW_P` (`acro_yaw_p`; ArduSub's default [`ACRO_YAW_P_DEFAULT`]).
    ///
    /// # Errors
    /// Not eight thrusters, a thrust model without limits, a non-positive `acro_yaw_p`, or
    /// inputs that do not span the six axes.
    pub fn new(layout: &ThrusterLayout, mixer: Mixer, acro_yaw_p: f64) -> Result<Self, MixerError> {
        if layout.len() != 8 {
            return Err(MixerError::ThrusterCount {
                thrusters: layout.len(),
            });
        }
        if !(acro_yaw_p.is_finite() && acro_yaw_p > 0.0) {
            return Err(MixerError::YawGain { value: acro_yaw_p });
        }
        let mut k = [0.0; 8];
        for (i, spec) in layout.specs().iter().enumerate() {
            let (fwd, rev) = spec.model.limits().map_err(|source| MixerError::Model {
                thruster: i + 1,
                source,
            })?;
            k[i] = 0.5 * (fwd + rev);
        }
        let b = layout.matrix();
        let mut a = Matrix6::zeros();
        for axis in 0..6 {
            for motor in 0..8 {
                let gain = k[motor] * mixer.factors[motor][axis];
                for row in 0..6 {
                    a[(row, axis)] += b[(row, motor)] * gain;
                }
            }
        }
        let svd = a.svd(false, false);
        let smallest = svd.singular_values.min();
        if smallest <= 1e-9 * svd.singular_values.max() {
            return Err(MixerError::Singular { smallest });
        }
        let a_inv = a.try_inverse().ok_or(MixerError::Singular { smallest })?;
        Ok(Self {
            mixer,
            b: *b,
            k,
            a,
            a_inv,
            yaw_gain: acro_yaw_p / ACRO_YAW_P_DEFAULT,
        })
    }

    /// The BlueROV2 Heavy (the project's thruster poses, T200s at `volts`), ArduSub's defaults.
    ///
    /// # Errors
    /// A voltage outside the T200 table (10–20 V).
    pub fn bluerov2_heavy(volts: f64) -> Result<Self, MixerError> {
        let specs = thruster_allocation::bluerov2_heavy(ThrustModel::T200 { volts });
        if let Err(source) = (ThrustModel::T200 { volts }).limits() {
            return Err(MixerError::Model {
                thruster: 1,
                source,
            });
        }
        let layout = ThrusterLayout::new(&specs).map_err(|_| MixerError::ThrusterCount {
            thrusters: specs.len(),
        })?;
        Self::new(&layout, Mixer::vectored_6dof(), ACRO_YAW_P_DEFAULT)
    }

    /// A: τ = A p in the linear model (columns: roll, pitch, yaw, throttle, forward, lateral as
    /// they reach the mixer).
    pub fn matrix(&self) -> &Matrix6 {
        &self.a
    }

    /// The mixer it inverts.
    pub fn mixer(&self) -> &Mixer {
        &self.mixer
    }

    /// The wrench ArduSub's mixer makes of the channels' `input` (yaw before `ACRO_YAW_P`) in
    /// the linear thrust model: τ = B·K·out with out = [`Mixer::outputs`] — the mixer run
    /// forward, group scaling and all, not through A.
    pub fn wrench(&self, input: &PilotInput) -> Vector6 {
        let out = self.mixer.outputs(&self.at_mixer(input));
        let mut f = thruster_allocation::Thrusts::zeros();
        for (i, o) in out.iter().enumerate() {
            f[i] = self.k[i] * o;
        }
        self.b * f
    }

    /// The inputs for τ: p = A⁻¹τ, a saturated group scaled as ArduSub scales it (so the sent
    /// inputs are what the mixer acts on, and the commanded thrust stays within the motors).
    /// A non-finite τ gives neutral inputs, reported as saturated.
    pub fn command(&self, tau: &Vector6) -> WrenchCommand {
        if !tau.iter().all(|x| x.is_finite()) {
            return WrenchCommand {
                input: PilotInput::default(),
                achieved: Vector6::zeros(),
                saturated: true,
            };
        }
        let p = self.a_inv * tau;
        let mut p: [f64; 6] = p.into();
        let mut raw = [0.0; 8];
        for (m, r) in raw.iter_mut().enumerate() {
            *r = (0..6).map(|a| self.mixer.factors[m][a] * p[a]).sum();
        }
        let (v, h) = group_scales(&raw);
        // Roll, pitch, throttle drive the vertical group; yaw, forward, lateral the other.
        for (axis, x) in p.iter_mut().enumerate() {
            *x /= if matches!(axis, 0 | 1 | 3) { v } else { h };
        }
        let at_mixer = from_array(&p);
        let input = PilotInput {
            yaw: at_mixer.yaw / self.yaw_gain,
            ..at_mixer
        };
        WrenchCommand {
            input,
            achieved: self.a * Vector6::from(p),
            saturated: v > 1.0 || h > 1.0,
        }
    }

    /// The inputs as they reach the mixer: yaw × `ACRO_YAW_P` / 4.5.
    fn at_mixer(&self, input: &PilotInput) -> PilotInput {
        PilotInput {
            yaw: input.yaw * self.yaw_gain,
            ..*input
        }
    }
}
