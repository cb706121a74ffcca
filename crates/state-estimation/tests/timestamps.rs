//! Timestamped readings: a value of age a is compared with the filter's estimate of t_n − a.
//! Oracle: motions the filters' own models describe exactly (constant velocity for the kinematic
//! filter, constant known acceleration for the force-input filter), on which an estimate that
//! honours the ages converges to the true state, and one that ignores them keeps the bias
//! velocity × age.

use state_estimation::{
    Estimator, EstimatorConfig, EstimatorError, EstimatorKind, ForceInputFilter, Reading,
};
use vehicle_kinematics::{Eta, Nu, Vector6, j_inverse};

const H: f64 = 0.1;

/// Constant earth-frame velocity w from η₀ (heading turning at w_ψ).
fn eta_at(t: f64) -> Vector6 {
    let eta0 = Vector6::new(1.0, -2.0, 5.0, 0.0, 0.0, 0.3);
    let w = Vector6::new(0.5, -0.2, 0.1, 0.0, 0.0, 0.05);
    eta0 + w * t
}

fn nu_at(t: f64) -> Vector6 {
    let w = Vector6::new(0.5, -0.2, 0.1, 0.0, 0.0, 0.05);
    j_inverse(&Eta::from_vector(eta_at(t))).expect("regular") * w
}

/// The kinematic filter on constant-velocity motion whose pose values are `pose_age` old; the
/// reading claims the age `told`. The final pose error (max over the DOFs).
fn kinematic_error(pose_age: f64, told: f64) -> f64 {
    let config = EstimatorConfig {
        kind: EstimatorKind::Kinematic,
        measurement_sigma: [0.01; 12],
        acceleration_sigma: [0.05; 6],
        delayed: false,
        bias_walk: None,
    };
    let mut f = Estimator::new(&config, H).expect("valid");
    let mut last = f64::NAN;
    for n in 0..300 {
        let t = f64::from(n) * H;
        // The first reading: the state at 0 (the filter starts from it).
        let (sample, told) = if n == 0 {
            (0.0, 0.0)
        } else {
            (t - pose_age, told)
        };
        let mut age = [0.0; 12];
        age[..6].fill(told);
        let r = Reading {
            eta: Eta::from_vector(eta_at(sample)),
            nu: Nu::from_vector(nu_at(t)),
            fresh: [true; 12],
            age,
        };
        let m = f.estimate(&r, None).expect("regular");
        last = (m.eta.as_vector() - eta_at(t)).amax();
    }
    last
}

#[test]
fn the_kinematic_filter_compares_an_old_pose_with_its_estimate_of_that_instant() {
    let honoured = kinematic_error(0.2, 0.2);
    let ignored = kinematic_error(0.2, 0.0);
    let fresh = kinematic_error(0.0, 0.0);
    assert!(fresh < 1e-9, "no age, no error: {fresh:e}");
    assert!(honoured < 1e-6, "ages honoured: {honoured:e}");
    // Ignoring the age leaves a bias of a sizeable part of |w| a = 0.1 m.
    assert!(ignored > 0.01, "ages ignored: {ignored:e}");
}

/// The force-input filter on motion at constant known body acceleration (heading 0, J = I):
/// pose values `pose_age` old and rate values `rate_age` old, the reading telling `told` ×
/// their ages. The final pose and rate errors.
fn force_input_error(pose_age: f64, rate_age: f64, told: f64) -> (f64, f64) {
    let mut f = ForceInputFilter::new(&[0.01; 12], &[0.05; 6], &[1e-3; 6], H).expect("valid");
    let a = Vector6::new(0.02, -0.01, 0.015, 0.0, 0.0, 0.0);
    let v0 = Vector6::new(0.3, 0.1, 0.0, 0.0, 0.0, 0.0);
    let eta = |t: f64| v0 * t + a * (0.5 * t * t);
    let nu = |t: f64| v0 + a * t;
    let mut errors = (f64::NAN, f64::NAN);
    for n in 0..300 {
        let t = f64::from(n) * H;
        let (sp, sr, told) = if n == 0 {
            (0.0, 0.0, 0.0)
        } else {
            (t - pose_age, t - rate_age, told)
        };
        let mut age = [0.0; 12];
        age[..6].fill(told * pose_age);
        age[6..].fill(told * rate_age);
        let r = Reading {
            eta: Eta::from_vector(eta(sp)),
            nu: Nu::from_vector(nu(sr)),
            fresh: [true; 12],
            age,
        };
        let input = (n > 0).then_some(a);
        let m = f.estimate(&r, input).expect("regular");
        errors = (
            (m.eta.as_vector() - eta(t)).amax(),
            (m.nu.as_vector() - nu(t)).amax(),
        );
    }
    errors
}

#[test]
fn the_force_input_filter_honours_the_ages_of_pose_and_rate() {
    let (p, v) = force_input_error(0.15, 0.08, 1.0);
    assert!(p < 1e-5 && v < 1e-5, "ages honoured: {p:e}, {v:e}");
    let (p, v) = force_input_error(0.15, 0.08, 0.0);
    assert!(p > 1e-3 || v > 1e-3, "ages ignored: {p:e}, {v:e}");
}

#[test]
fn timestamps_after_the_reading_or_not_finite_are_refused() {
    let (eta, nu) = (Eta::zeros(), Nu::zeros());
    let mut taken = [1.0; 12];
    let r = Reading::stamped(eta, nu, [true; 12], &taken, 1.5).expect("in the past");
    assert!(r.age.iter().all(|a| (*a - 0.5).abs() < 1e-15));
    taken[7] = 2.0;
    match Reading::stamped(eta, nu, [true; 12], &taken, 1.5) {
        Err(EstimatorError::Timestamp { channel: 7, age }) => assert!((age + 0.5).abs() < 1e-15),
        other => panic!("a future timestamp: {other:?}"),
    }
    taken[7] = f64::NAN;
    assert!(matches!(
        Reading::stamped(eta, nu, [true; 12], &taken, 1.5),
        Err(EstimatorError::Timestamp { channel: 7, .. })
    ));
    let config = EstimatorConfig {
        kind: EstimatorKind::Kinematic,
        measurement_sigma: [0.01; 12],
        acceleration_sigma: [0.05; 6],
        delayed: false,
        bias_walk: None,
    };
    let mut f = Estimator::new(&config, H).expect("valid");
    let mut bad = Reading::all_fresh(eta, nu);
    bad.age[3] = -0.1;
    assert!(matches!(
        f.estimate(&bad, None),
        Err(EstimatorError::Timestamp { channel: 3, .. })
    ));
    let mut g = ForceInputFilter::new(&[0.01; 12], &[0.05; 6], &[1e-3; 6], H).expect("valid");
    bad.age[3] = f64::INFINITY;
    assert!(matches!(
        g.estimate(&bad, None),
        Err(EstimatorError::Timestamp { channel: 3, .. })
    ));
    let e = EstimatorError::Timestamp {
        channel: 3,
        age: -0.1,
    }
    .to_string();
    assert!(e.contains("channel 3") && e.contains("-0.1"), "{e}");
}
