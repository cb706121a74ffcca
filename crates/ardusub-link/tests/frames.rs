//! Each mapping of the vehicle's telemetry into η, ν against hand-worked cases and against the
//! kinematics crate's own R(Θ) (an independent construction of the same rotation).

use ardusub_link::frames::{
    Attitude, FrameError, LocalPositionNed, MAV_FRAME_BODY_FRD, MAV_FRAME_LOCAL_NED, Odometry,
    euler_ned_frd_from_enu_flu, euler_zyx, frd_from_flu, from_attitude_and_position, from_odometry,
    ned_from_enu, rotation_of_quaternion, wrap,
};
use core::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
use proptest::prelude::*;
use vehicle_kinematics::kinematics::rotation_zyx;
use vehicle_kinematics::{Matrix3, Vector3};

fn attitude(roll: f64, pitch: f64, yaw: f64, rates: [f64; 3]) -> Attitude {
    Attitude {
        time_boot_ms: 0,
        roll: roll as f32,
        pitch: pitch as f32,
        yaw: yaw as f32,
        rollspeed: rates[0] as f32,
        pitchspeed: rates[1] as f32,
        yawspeed: rates[2] as f32,
    }
}

fn position(p: [f64; 3], v: [f64; 3]) -> LocalPositionNed {
    LocalPositionNed {
        time_boot_ms: 0,
        x: p[0] as f32,
        y: p[1] as f32,
        z: p[2] as f32,
        vx: v[0] as f32,
        vy: v[1] as f32,
        vz: v[2] as f32,
    }
}

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
}

/// The quaternion (w, x, y, z) of R_z(ψ) R_y(θ) R_x(φ), as the product of the three axis
/// quaternions (written out by hand, not from a matrix).
fn quaternion_zyx(phi: f64, theta: f64, psi: f64) -> [f64; 4] {
    let (cr, sr) = ((phi / 2.0).cos(), (phi / 2.0).sin());
    let (cp, sp) = ((theta / 2.0).cos(), (theta / 2.0).sin());
    let (cy, sy) = ((psi / 2.0).cos(), (psi / 2.0).sin());
    [
        cy * cp * cr + sy * sp * sr,
        cy * cp * sr - sy * sp * cr,
        cy * sp * cr + sy * cp * sr,
        sy * cp * cr - cy * sp * sr,
    ]
}

#[test]
fn heading_east_the_vehicle_moving_east_moves_forward() {
    let (eta, nu) = from_attitude_and_position(
        &attitude(0.0, 0.0, FRAC_PI_2, [0.0, 0.0, 0.1]),
        &position([10.0, -2.0, 3.0], [0.0, 1.0, 0.0]),
    )
    .expect("finite");
    assert!(close(
        eta.as_vector().as_slice(),
        &[10.0, -2.0, 3.0, 0.0, 0.0, FRAC_PI_2],
        1e-6
    ));
    assert!(
        close(
            nu.as_vector().as_slice(),
            &[1.0, 0.0, 0.0, 0.0, 0.0, 0.1],
            1e-6
        ),
        "{nu:?}"
    );
}

#[test]
fn pitched_up_30_degrees_climbing_along_the_nose_is_pure_surge() {
    let th = 30f64.to_radians();
    let (_, nu) = from_attitude_and_position(
        &attitude(0.0, th, 0.0, [0.0; 3]),
        // Nose up: the nose points north and up (−z in NED).
        &position([0.0; 3], [th.cos(), 0.0, -th.sin()]),
    )
    .expect("finite");
    assert!(
        close(
            nu.as_vector().as_slice(),
            &[1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            1e-6
        ),
        "{nu:?}"
    );
}

#[test]
fn rolled_90_degrees_to_starboard_sinking_is_sway() {
    // φ = 90°: the body's y axis (starboard) points down.
    let (_, nu) = from_attitude_and_position(
        &attitude(FRAC_PI_2, 0.0, 0.0, [0.2, -0.1, 0.05]),
        &position([0.0; 3], [0.0, 0.0, 1.0]),
    )
    .expect("finite");
    assert!(
        close(
            nu.as_vector().as_slice(),
            &[0.0, 1.0, 0.0, 0.2, -0.1, 0.05],
            1e-6
        ),
        "{nu:?}"
    );
}

#[test]
fn yaw_is_wrapped_and_non_finite_fields_are_named() {
    let (eta, _) = from_attitude_and_position(
        &attitude(0.0, 0.0, 3.0 * PI / 2.0, [0.0; 3]),
        &position([0.0; 3], [0.0; 3]),
    )
    .expect("finite");
    assert!((eta.as_vector()[5] + FRAC_PI_2).abs() < 1e-6);
    assert!((wrap(PI) - PI).abs() < 1e-15 && (wrap(-PI) - PI).abs() < 1e-15);
    let e = from_attitude_and_position(
        &attitude(0.0, f64::NAN, 0.0, [0.0; 3]),
        &position([0.0; 3], [0.0; 3]),
    )
    .expect_err("NaN pitch");
    assert!(matches!(
        e,
        FrameError::NonFinite {
            message: "ATTITUDE",
            field: "pitch",
            ..
        }
    ));
    assert_eq!(e.to_string(), "ATTITUDE.pitch is not finite (NaN)");
    let e = from_attitude_and_position(
        &attitude(0.0, 0.0, 0.0, [0.0; 3]),
        &position([0.0; 3], [0.0, f64::INFINITY, 0.0]),
    )
    .expect_err("infinite vy");
    assert!(matches!(
        e,
        FrameError::NonFinite {
            message: "LOCAL_POSITION_NED",
            field: "vy",
            ..
        }
    ));
}

#[test]
fn a_quarter_turn_about_down_is_a_heading_of_90_degrees() {
    let r = rotation_of_quaternion([FRAC_PI_4.cos(), 0.0, 0.0, FRAC_PI_4.sin()]).expect("unit");
    // The body's x axis (the nose) points east.
    assert!(close(
        (r * Vector3::x()).as_slice(),
        &[0.0, 1.0, 0.0],
        1e-12
    ));
    let (phi, theta, psi) = euler_zyx(&r);
    assert!(close(&[phi, theta, psi], &[0.0, 0.0, FRAC_PI_2], 1e-12));
    // Not normalised: the same rotation.
    let r2 = rotation_of_quaternion([2.0 * FRAC_PI_4.cos(), 0.0, 0.0, 2.0 * FRAC_PI_4.sin()])
        .expect("scaled");
    assert!((r - r2).amax() < 1e-12);
    assert!(matches!(
        rotation_of_quaternion([0.0; 4]),
        Err(FrameError::Quaternion { .. })
    ));
}

fn odometry(child: u8, q: [f64; 4], v: [f64; 3], w: [f64; 3]) -> Odometry {
    Odometry {
        time_usec: 0,
        frame_id: MAV_FRAME_LOCAL_NED,
        child_frame_id: child,
        position: [1.0, 2.0, 3.0],
        q: q.map(|c| c as f32),
        velocity: v.map(|c| c as f32),
        angular_velocity: w.map(|c| c as f32),
    }
}

#[test]
fn odometry_reads_a_body_twist_as_nu_and_rotates_a_local_one() {
    let q = quaternion_zyx(0.0, 0.0, FRAC_PI_2);
    let (eta, nu) = from_odometry(&odometry(
        MAV_FRAME_BODY_FRD,
        q,
        [1.0, 0.0, 0.0],
        [0.0, 0.0, 0.3],
    ))
    .expect("valid");
    assert!(close(
        eta.as_vector().as_slice(),
        &[1.0, 2.0, 3.0, 0.0, 0.0, FRAC_PI_2],
        1e-6
    ));
    assert!(close(
        nu.as_vector().as_slice(),
        &[1.0, 0.0, 0.0, 0.0, 0.0, 0.3],
        1e-6
    ));
    // The same motion given in the local NED frame: moving east, turning about down.
    let (_, nu) = from_odometry(&odometry(
        MAV_FRAME_LOCAL_NED,
        q,
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 0.3],
    ))
    .expect("valid");
    assert!(
        close(
            nu.as_vector().as_slice(),
            &[1.0, 0.0, 0.0, 0.0, 0.0, 0.3],
            1e-6
        ),
        "{nu:?}"
    );
    let mut odo = odometry(7, q, [0.0; 3], [0.0; 3]);
    let e = from_odometry(&odo).expect_err("MAV_FRAME 7");
    assert_eq!(
        e,
        FrameError::Frame {
            field: "child_frame_id",
            frame: 7
        }
    );
    odo.child_frame_id = MAV_FRAME_BODY_FRD;
    odo.frame_id = 0;
    assert_eq!(
        from_odometry(&odo).expect_err("global frame"),
        FrameError::Frame {
            field: "frame_id",
            frame: 0
        }
    );
}

#[test]
fn enu_and_flu_become_ned_and_frd() {
    // 1 m east, 2 m north, 3 m up.
    assert_eq!(
        ned_from_enu(Vector3::new(1.0, 2.0, 3.0)),
        Vector3::new(2.0, 1.0, -3.0)
    );
    // 1 m/s forward, 2 m/s to the left, 3 m/s up.
    assert_eq!(
        frd_from_flu(Vector3::new(1.0, 2.0, 3.0)),
        Vector3::new(1.0, -2.0, -3.0)
    );
    // Facing north in ENU is a yaw of 90°; in NED, 0. Facing east: 0 and 90°.
    let (_, _, psi) = euler_ned_frd_from_enu_flu(0.0, 0.0, FRAC_PI_2);
    assert!(psi.abs() < 1e-15);
    let (_, _, psi) = euler_ned_frd_from_enu_flu(0.0, 0.0, 0.0);
    assert!((psi - FRAC_PI_2).abs() < 1e-15);
}

/// ENU → NED and FRD → FLU as matrices: R_ned,frd = T R_enu,flu B.
fn t_enu_to_ned() -> Matrix3 {
    Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0)
}

fn b_frd_to_flu() -> Matrix3 {
    Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))
}

proptest! {
    #[test]
    fn euler_angles_round_trip_through_the_rotation_matrix(
        phi in -3.1f64..3.1, theta in -1.5f64..1.5, psi in -3.1f64..3.1
    ) {
        let (a, b, c) = euler_zyx(&rotation_zyx(phi, theta, psi));
        prop_assert!(close(&[a, b, c], &[phi, theta, psi], 1e-9), "{a} {b} {c}");
    }

    #[test]
    fn the_quaternion_gives_the_rotation_of_its_euler_angles(
        phi in -3.1f64..3.1, theta in -1.5f64..1.5, psi in -3.1f64..3.1
    ) {
        let r = rotation_of_quaternion(quaternion_zyx(phi, theta, psi)).expect("unit");
        prop_assert!((r - rotation_zyx(phi, theta, psi)).amax() < 1e-12);
    }

    #[test]
    fn enu_flu_angles_become_the_ned_frd_rotation(
        roll in -3.1f64..3.1, pitch in -1.5f64..1.5, yaw in -3.1f64..3.1
    ) {
        let (phi, theta, psi) = euler_ned_frd_from_enu_flu(roll, pitch, yaw);
        let expected = t_enu_to_ned() * rotation_zyx(roll, pitch, yaw) * b_frd_to_flu();
        prop_assert!((rotation_zyx(phi, theta, psi) - expected).amax() < 1e-12);
    }

    #[test]
    fn the_body_velocity_maps_back_to_the_ned_velocity(
        phi in -3.1f64..3.1, theta in -1.5f64..1.5, psi in -3.1f64..3.1,
        v in proptest::array::uniform3(-3.0f64..3.0)
    ) {
        let (eta, nu) = from_attitude_and_position(
            &attitude(phi, theta, psi, [0.0; 3]),
            &position([0.0; 3], v),
        ).expect("finite");
        let e = eta.as_vector();
        let back = rotation_zyx(e[3], e[4], e[5]) * nu.as_vector().fixed_rows::<3>(0);
        // f32 fields: compare at their precision.
        prop_assert!(close(back.as_slice(), &v, 1e-5), "{back:?} {v:?}");
    }
}
