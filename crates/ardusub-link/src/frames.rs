//! The vehicle's telemetry in the project's conventions: η = [x, y, z, φ, θ, ψ] (position in a
//! local NED frame, zyx Euler angles of the body FRD frame) and ν = [u, v, w, p, q, r] (body-frame
//! velocities), Fossen (2021) §2.
//!
//! What ArduSub sends, and how each field is read (MAVLink common message set,
//! <https://mavlink.io/en/messages/common.html>):
//! - **ATTITUDE (#30)**: `roll`, `pitch`, `yaw` (rad) — "the attitude in the aeronautical frame
//!   (right-handed, Z-down, Y-right, X-front, ZYX, intrinsic)", i.e. φ, θ, ψ of the body FRD
//!   frame with respect to local NED; `rollspeed`, `pitchspeed`, `yawspeed` (rad/s) — ArduPilot
//!   fills them with the body-frame gyro rates (`GCS_MAVLINK::send_attitude`, `ahrs.get_gyro()`),
//!   i.e. p, q, r.
//! - **LOCAL_POSITION_NED (#32)**: `x`, `y`, `z` (m) and `vx`, `vy`, `vz` (m/s), both in the
//!   local NED frame: the body velocities are ν₁ = R(Θ)ᵀ [vx, vy, vz]ᵀ.
//! - **ODOMETRY (#331)**: the pose in `frame_id` (`MAV_FRAME_LOCAL_NED` = 1 or
//!   `MAV_FRAME_LOCAL_FRD` = 20, a local frame with an arbitrary heading reference), the attitude
//!   as the quaternion `q` = (w, x, y, z) of the body relative to that frame, the twist in
//!   `child_frame_id` (`MAV_FRAME_BODY_FRD` = 12: ν itself; or the local frame: rotated into the
//!   body by R(Θ)ᵀ).
//!
//! For users of ROS (REP 103): [`ned_from_enu`], [`frd_from_flu`] and
//! [`euler_ned_frd_from_enu_flu`] turn ENU/FLU quantities into NED/FRD ones.

use thiserror::Error;
use vehicle_kinematics::kinematics::rotation_zyx;
use vehicle_kinematics::{Eta, Matrix3, Nu, Vector3};

/// `MAV_FRAME_LOCAL_NED`.
pub const MAV_FRAME_LOCAL_NED: u8 = 1;
/// `MAV_FRAME_BODY_FRD`.
pub const MAV_FRAME_BODY_FRD: u8 = 12;
/// `MAV_FRAME_LOCAL_FRD`.
pub const MAV_FRAME_LOCAL_FRD: u8 = 20;

/// Why a message cannot be read as η, ν.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum FrameError {
    /// A field is NaN or infinite.
    #[error("{message}.{field} is not finite ({value})")]
    NonFinite {
        /// The message (`ATTITUDE`, …).
        message: &'static str,
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// The quaternion has no direction (norm {norm}).
    #[error("ODOMETRY.q has norm {norm}: not a rotation")]
    Quaternion {
        /// ‖q‖.
        norm: f64,
    },
    /// A frame this bridge does not read.
    #[error("ODOMETRY.{field} = {frame}: only MAV_FRAME_LOCAL_NED (1), MAV_FRAME_LOCAL_FRD (20){}", if *field == "child_frame_id" { " and MAV_FRAME_BODY_FRD (12)" } else { "" })]
    Frame {
        /// `frame_id` or `child_frame_id`.
        field: &'static str,
        /// The `MAV_FRAME` value.
        frame: u8,
    },
}

/// ATTITUDE (#30), the fields the bridge reads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Attitude {
    /// Vehicle boot time (ms).
    pub time_boot_ms: u32,
    /// φ (rad).
    pub roll: f32,
    /// θ (rad).
    pub pitch: f32,
    /// ψ (rad).
    pub yaw: f32,
    /// p (rad/s).
    pub rollspeed: f32,
    /// q (rad/s).
    pub pitchspeed: f32,
    /// r (rad/s).
    pub yawspeed: f32,
}

/// LOCAL_POSITION_NED (#32).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalPositionNed {
    /// Vehicle boot time (ms).
    pub time_boot_ms: u32,
    /// North (m).
    pub x: f32,
    /// East (m).
    pub y: f32,
    /// Down (m).
    pub z: f32,
    /// Velocity north (m/s).
    pub vx: f32,
    /// Velocity east (m/s).
    pub vy: f32,
    /// Velocity down (m/s).
    pub vz: f32,
}

/// ODOMETRY (#331), the fields the bridge reads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Odometry {
    /// Timestamp (µs since boot, or since the UNIX epoch).
    pub time_usec: u64,
    /// The pose's frame (`MAV_FRAME`).
    pub frame_id: u8,
    /// The twist's frame (`MAV_FRAME`).
    pub child_frame_id: u8,
    /// Position (m).
    pub position: [f32; 3],
    /// Attitude quaternion (w, x, y, z).
    pub q: [f32; 4],
    /// Linear velocity (m/s), in `child_frame_id`.
    pub velocity: [f32; 3],
    /// Angular velocity (rad/s), in `child_frame_id`.
    pub angular_velocity: [f32; 3],
}

/// VISION_POSITION_DELTA (#11011) as a DVL sends it to ArduSub (Water Linked's BlueOS extension:
/// the distance travelled since the last message, in the body frame FRD — x forward, y right,
/// z down — over `time_delta_usec`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionDelta {
    /// The sender's timestamp (µs; its own clock, not the autopilot's).
    pub time_usec: u64,
    /// The interval the delta covers (µs).
    pub time_delta_usec: u64,
    /// The distance travelled over it (m, body FRD).
    pub position_delta: [f32; 3],
    /// The sender's confidence (%, 0–100).
    pub confidence: f32,
}

/// The body linear velocity (u, v, w; m/s) of a DVL's position delta: the delta over its
/// interval, the mean velocity over that interval. None for an empty interval, a confidence of
/// 0 (or not finite: the DVL has no bottom lock), or a non-finite delta.
pub fn dvl_velocity(d: &PositionDelta) -> Option<[f64; 3]> {
    if d.time_delta_usec == 0 || !(d.confidence.is_finite() && d.confidence > 0.0) {
        return None;
    }
    let dt = d.time_delta_usec as f64 / 1e6;
    let v = d.position_delta.map(|x| f64::from(x) / dt);
    v.iter().all(|x| x.is_finite()).then_some(v)
}

fn finite(message: &'static str, fields: &[(&'static str, f32)]) -> Result<(), FrameError> {
    match fields.iter().find(|(_, v)| !v.is_finite()) {
        Some(&(field, value)) => Err(FrameError::NonFinite {
            message,
            field,
            value: f64::from(value),
        }),
        None => Ok(()),
    }
}

/// An angle in (−π, π].
pub fn wrap(angle: f64) -> f64 {
    let tau = core::f64::consts::TAU;
    let a = angle - tau * (angle / tau).round();
    if a <= -core::f64::consts::PI {
        a + tau
    } else {
        a
    }
}

/// η, ν from ATTITUDE and LOCAL_POSITION_NED (see the module docs).
///
/// # Errors
/// [`FrameError::NonFinite`] naming the field.
pub fn from_attitude_and_position(
    att: &Attitude,
    pos: &LocalPositionNed,
) -> Result<(Eta, Nu), FrameError> {
    finite(
        "ATTITUDE",
        &[
            ("roll", att.roll),
            ("pitch", att.pitch),
            ("yaw", att.yaw),
            ("rollspeed", att.rollspeed),
            ("pitchspeed", att.pitchspeed),
            ("yawspeed", att.yawspeed),
        ],
    )?;
    finite(
        "LOCAL_POSITION_NED",
        &[
            ("x", pos.x),
            ("y", pos.y),
            ("z", pos.z),
            ("vx", pos.vx),
            ("vy", pos.vy),
            ("vz", pos.vz),
        ],
    )?;
    let (phi, theta, psi) = (
        f64::from(att.roll),
        f64::from(att.pitch),
        wrap(f64::from(att.yaw)),
    );
    let r = rotation_zyx(phi, theta, psi);
    let v_ned = Vector3::new(f64::from(pos.vx), f64::from(pos.vy), f64::from(pos.vz));
    let v = r.transpose() * v_ned;
    Ok((
        Eta::new(
            f64::from(pos.x),
            f64::from(pos.y),
            f64::from(pos.z),
            phi,
            theta,
            psi,
        ),
        Nu::new(
            v[0],
            v[1],
            v[2],
            f64::from(att.rollspeed),
            f64::from(att.pitchspeed),
            f64::from(att.yawspeed),
        ),
    ))
}

/// The rotation matrix of a quaternion (w, x, y, z), normalised first.
///
/// # Errors
/// [`FrameError::Quaternion`] for a norm that is zero, tiny or not finite.
pub fn rotation_of_quaternion(q: [f64; 4]) -> Result<Matrix3, FrameError> {
    let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    if !(norm.is_finite() && norm > 1e-6) {
        return Err(FrameError::Quaternion { norm });
    }
    let [w, x, y, z] = q.map(|c| c / norm);
    Ok(Matrix3::new(
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    ))
}

/// The zyx Euler angles (φ, θ, ψ) of a rotation matrix R = R_z(ψ) R_y(θ) R_x(φ) (Fossen 2021,
/// (2.18)): φ = atan2(R₃₂, R₃₃), θ = −asin(R₃₁), ψ = atan2(R₂₁, R₁₁).
pub fn euler_zyx(r: &Matrix3) -> (f64, f64, f64) {
    (
        r[(2, 1)].atan2(r[(2, 2)]),
        -r[(2, 0)].clamp(-1.0, 1.0).asin(),
        r[(1, 0)].atan2(r[(0, 0)]),
    )
}

/// η, ν from ODOMETRY (see the module docs).
///
/// # Errors
/// A frame other than those listed, a quaternion without a direction, a non-finite field.
pub fn from_odometry(odo: &Odometry) -> Result<(Eta, Nu), FrameError> {
    if !matches!(odo.frame_id, MAV_FRAME_LOCAL_NED | MAV_FRAME_LOCAL_FRD) {
        return Err(FrameError::Frame {
            field: "frame_id",
            frame: odo.frame_id,
        });
    }
    let twist_in_body = match odo.child_frame_id {
        MAV_FRAME_BODY_FRD => true,
        MAV_FRAME_LOCAL_NED | MAV_FRAME_LOCAL_FRD => false,
        frame => {
            return Err(FrameError::Frame {
                field: "child_frame_id",
                frame,
            });
        }
    };
    let named = |names: [&'static str; 3], v: [f32; 3]| -> [(&'static str, f32); 3] {
        core::array::from_fn(|i| (names[i], v[i]))
    };
    finite("ODOMETRY", &named(["x", "y", "z"], odo.position))?;
    finite("ODOMETRY", &named(["vx", "vy", "vz"], odo.velocity))?;
    finite(
        "ODOMETRY",
        &named(
            ["rollspeed", "pitchspeed", "yawspeed"],
            odo.angular_velocity,
        ),
    )?;
    let r = rotation_of_quaternion(odo.q.map(f64::from))?;
    let (phi, theta, psi) = euler_zyx(&r);
    let v = Vector3::from(odo.velocity.map(f64::from));
    let w = Vector3::from(odo.angular_velocity.map(f64::from));
    let (v, w) = if twist_in_body {
        (v, w)
    } else {
        (r.transpose() * v, r.transpose() * w)
    };
    let p = odo.position.map(f64::from);
    Ok((
        Eta::new(p[0], p[1], p[2], phi, theta, psi),
        Nu::new(v[0], v[1], v[2], w[0], w[1], w[2]),
    ))
}

/// A position or a vector of an ENU frame (x east, y north, z up) in NED: (y, x, −z).
pub fn ned_from_enu(v: Vector3) -> Vector3 {
    Vector3::new(v[1], v[0], -v[2])
}

/// A vector of a body FLU frame (x forward, y left, z up) in FRD: (x, −y, −z).
pub fn frd_from_flu(v: Vector3) -> Vector3 {
    Vector3::new(v[0], -v[1], -v[2])
}

/// The zyx Euler angles of the body FRD frame in NED from those of the body FLU frame in ENU:
/// (φ, −θ, π/2 − ψ), ψ wrapped to (−π, π]. (R_ned,frd = T R_enu,flu B with T the ENU→NED and B
/// the FRD→FLU axis permutations.)
pub fn euler_ned_frd_from_enu_flu(roll: f64, pitch: f64, yaw: f64) -> (f64, f64, f64) {
    (roll, -pitch, wrap(core::f64::consts::FRAC_PI_2 - yaw))
}
