//! The estimators against the Kalman filter's own theory (the steady-state Riccati solution,
//! computed here independently), on known signals with known noise.

use state_estimation::{Estimator, EstimatorConfig, EstimatorError, EstimatorKind, Reading};
use vehicle_kinematics::{Eta, Nu};

/// A deterministic standard normal (Box–Muller on a xorshift), independent of the code under
/// test.
struct Gauss(u64);
impl Gauss {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn next(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

/// The steady-state posterior variance of the position of a constant-velocity filter measuring
/// position and velocity (variances r_p, r_v) every period h, with white acceleration σ_a: the
/// 2 × 2 Riccati recursion iterated to convergence in information form.
fn riccati_position_variance(h: f64, sa: f64, r_p: f64, r_v: f64) -> f64 {
    let q = [
        sa * sa * h.powi(4) / 4.0,
        sa * sa * h.powi(3) / 2.0,
        sa * sa * h * h,
    ];
    let (mut a, mut b, mut c) = (1.0, 0.0, 1.0);
    for _ in 0..20_000 {
        let (pa, pb, pc) = (
            a + 2.0 * h * b + h * h * c + q[0],
            b + h * c + q[1],
            c + q[2],
        );
        let det = pa * pc - pb * pb;
        let (ia, ib, ic) = (pc / det + 1.0 / r_p, -pb / det, pa / det + 1.0 / r_v);
        let d2 = ia * ic - ib * ib;
        (a, b, c) = (ic / d2, -ib / d2, ia / d2);
    }
    a
}

fn config(kind: EstimatorKind, sigma: f64, sa: f64) -> EstimatorConfig {
    EstimatorConfig {
        kind,
        measurement_sigma: [sigma; 12],
        acceleration_sigma: [sa; 6],
        delayed: false,
        bias_walk: None,
    }
}

/// Straight constant-velocity motion at heading 0 (J = I): the estimate's error variance matches
/// the Riccati solution, and it is several times below the raw measurement's.
#[test]
fn the_kinematic_filter_reaches_the_riccati_variance_on_constant_velocity_motion() {
    let (h, sigma, sa) = (0.1, 0.01, 0.5);
    let mut est = Estimator::new(&config(EstimatorKind::Kinematic, sigma, sa), h).expect("valid");
    let mut g = Gauss(0x1234_5678_9abc_def1);
    let (v, n) = (0.3, 40_000);
    let (mut sq, mut count) = (0.0, 0);
    for k in 0..n {
        let t = f64::from(k) * h;
        let truth = 0.3 + v * t;
        let reading = Reading::all_fresh(
            Eta::new(truth + sigma * g.next(), 0.0, 5.0, 0.0, 0.0, 0.0),
            Nu::new(v + sigma * g.next(), 0.0, 0.0, 0.0, 0.0, 0.0),
        );
        let m = est.estimate(&reading, None).expect("estimate");
        if k > 200 {
            sq += (m.eta.x() - truth).powi(2);
            count += 1;
        }
    }
    let empirical = sq / f64::from(count);
    let theory = riccati_position_variance(h, sa, sigma * sigma, sigma * sigma);
    assert!(
        (empirical / theory - 1.0).abs() < 0.1,
        "empirical {empirical:e}, Riccati {theory:e}"
    );
    // The filter's own covariance is the same number.
    assert!((est.pose_variances()[0] / theory - 1.0).abs() < 1e-6);
    assert!(empirical.sqrt() < 0.35 * sigma, "σ {:e}", empirical.sqrt());
}

/// The model-based filter given the exact next state as its prediction and a small σ_a filters
/// far more than the kinematic one (the model carries the information).
#[test]
fn a_good_model_prediction_filters_more_than_constant_velocity() {
    let (h, sigma) = (0.1, 0.01);
    let mut kin = Estimator::new(&config(EstimatorKind::Kinematic, sigma, 0.5), h).expect("valid");
    let mut model = Estimator::new(&config(EstimatorKind::Model, sigma, 0.01), h).expect("valid");
    let mut g = Gauss(99);
    let (mut e_kin, mut e_model) = (0.0, 0.0);
    // An accelerating surge: x = 0.05 t², u = 0.1 t (a constant-velocity filter lags it).
    for k in 0..4000 {
        let t = f64::from(k) * h;
        let (x, u) = (0.05 * t * t, 0.1 * t);
        let reading = Reading::all_fresh(
            Eta::new(x + sigma * g.next(), 0.0, 5.0, 0.0, 0.0, 0.0),
            Nu::new(u + sigma * g.next(), 0.0, 0.0, 0.0, 0.0, 0.0),
        );
        let prediction = Some((
            Eta::new(x, 0.0, 5.0, 0.0, 0.0, 0.0),
            Nu::new(u, 0.0, 0.0, 0.0, 0.0, 0.0),
        ));
        let a = kin.estimate(&reading, None).expect("estimate");
        let b = model.estimate(&reading, prediction).expect("estimate");
        if k > 100 {
            e_kin += (a.eta.x() - x).powi(2);
            e_model += (b.eta.x() - x).powi(2);
        }
    }
    assert!(
        e_model < 0.2 * e_kin,
        "model {e_model:e} vs kinematic {e_kin:e}"
    );
}

/// A position channel at 1 Hz (fresh every 10th period): between samples the filter dead-reckons
/// on the velocity and its error stays far below a held value's.
#[test]
fn a_slow_channel_is_bridged_by_the_velocity() {
    let (h, sigma) = (0.1, 0.01);
    let mut est = Estimator::new(&config(EstimatorKind::Kinematic, sigma, 0.5), h).expect("valid");
    let mut g = Gauss(7);
    let mut held = 0.0;
    let (mut e_est, mut e_held) = (0.0f64, 0.0f64);
    for k in 0..3000 {
        let t = f64::from(k) * h;
        let x = 0.5 * t;
        let fresh = k % 10 == 0;
        if fresh {
            held = x + sigma * g.next();
        }
        let mut reading = Reading::all_fresh(
            Eta::new(held, 0.0, 5.0, 0.0, 0.0, 0.0),
            Nu::new(0.5 + sigma * g.next(), 0.0, 0.0, 0.0, 0.0, 0.0),
        );
        reading.fresh[0] = fresh;
        let m = est.estimate(&reading, None).expect("estimate");
        if k > 100 {
            e_est = e_est.max((m.eta.x() - x).abs());
            e_held = e_held.max((held - x).abs());
        }
    }
    assert!(
        e_held > 0.4 && e_est < 0.05,
        "estimate {e_est}, held {e_held}"
    );
}

#[test]
fn heading_noise_across_plus_minus_pi_does_not_jump_by_two_pi() {
    let mut est = Estimator::new(&config(EstimatorKind::Kinematic, 0.02, 0.5), 0.1).expect("valid");
    let mut g = Gauss(3);
    let pi = std::f64::consts::PI;
    for _ in 0..500 {
        let mut psi = pi + 0.02 * g.next();
        if psi > pi {
            psi -= 2.0 * pi; // the sensor reports (−π, π]
        }
        let m = est
            .estimate(
                &Reading::all_fresh(Eta::new(0.0, 0.0, 5.0, 0.0, 0.0, psi), Nu::zeros()),
                None,
            )
            .expect("estimate");
        let d = (m.eta.as_vector()[5] - pi).rem_euclid(2.0 * pi);
        assert!(d.min(2.0 * pi - d) < 0.1, "ψ̂ = {}", m.eta.as_vector()[5]);
    }
}

#[test]
fn bad_configurations_and_readings_are_refused() {
    let mut c = config(EstimatorKind::Kinematic, 0.01, 0.5);
    c.measurement_sigma[4] = -1.0;
    assert_eq!(
        Estimator::new(&c, 0.1),
        Err(EstimatorError::Sigma {
            field: "measurement_sigma",
            index: 4,
            value: -1.0
        })
    );
    let mut c = config(EstimatorKind::Model, 0.0, 0.5);
    c.acceleration_sigma[2] = 0.0;
    assert_eq!(
        Estimator::new(&c, 0.1),
        Err(EstimatorError::Degenerate { index: 2 })
    );
    assert!(matches!(
        Estimator::new(&config(EstimatorKind::Model, 0.01, 0.5), 0.0),
        Err(EstimatorError::Period(_))
    ));
    let mut e = Estimator::new(&config(EstimatorKind::Kinematic, 0.01, 0.5), 0.1).expect("valid");
    let good = Reading::all_fresh(Eta::new(1.0, 0.0, 5.0, 0.0, 0.0, 0.0), Nu::zeros());
    e.estimate(&good, None).expect("first");
    let before = e.clone();
    let bad = Reading::all_fresh(Eta::new(f64::NAN, 0.0, 5.0, 0.0, 0.0, 0.0), Nu::zeros());
    assert_eq!(e.estimate(&bad, None), Err(EstimatorError::NonFinite));
    assert_eq!(e, before, "unchanged by a failed step");
}

/// Readings one period old: the delayed estimator hands the controller the state at t_n (exact
/// forward prediction for constant velocity), where the raw delayed reading lags by v·h.
#[test]
fn a_delayed_reading_is_predicted_forward_to_the_present() {
    let (h, sigma, v) = (0.1, 0.01, 0.5);
    let mut c = config(EstimatorKind::Kinematic, sigma, 0.5);
    c.delayed = true;
    let mut est = Estimator::new(&c, h).expect("valid");
    let mut g = Gauss(11);
    let (mut e_est, mut e_raw) = (0.0, 0.0);
    for k in 1..5000 {
        let t = f64::from(k) * h;
        let old = v * (t - h); // the reading is of t − h
        let reading = Reading::all_fresh(
            Eta::new(old + sigma * g.next(), 0.0, 5.0, 0.0, 0.0, 0.0),
            Nu::new(v + sigma * g.next(), 0.0, 0.0, 0.0, 0.0, 0.0),
        );
        let m = est.estimate(&reading, None).expect("estimate");
        if k > 100 {
            e_est += (m.eta.x() - v * t).powi(2);
            e_raw += (reading.eta.x() - v * t).powi(2);
        }
    }
    let n = 4899.0;
    let (rms_est, rms_raw) = ((e_est / n).sqrt(), (e_raw / n).sqrt());
    // Raw: √(σ² + (vh)²) ≈ 0.051; the forward prediction removes the lag.
    assert!(
        rms_raw > 0.045 && rms_est < 0.006,
        "estimate {rms_est}, raw {rms_raw}"
    );
}

/// The force-input filter: an acceleration known through the input is followed without lag, and
/// a constant unknown acceleration is learnt by its third state.
#[test]
fn the_force_input_filter_uses_the_known_acceleration_and_learns_the_unknown_one() {
    use state_estimation::ForceInputFilter;
    use vehicle_kinematics::Vector6;
    let (h, sigma) = (0.1, 0.01);
    let mut force = ForceInputFilter::new(&[sigma; 12], &[0.01; 6], &[0.05; 6], h).expect("valid");
    let mut kin = Estimator::new(&config(EstimatorKind::Kinematic, sigma, 1.0), h).expect("valid");
    let mut g = Gauss(5);
    let (mut e_force, mut e_kin) = (0.0, 0.0);
    let (mut heave_bias, mut heave_sq, mut heave_n) = (0.0, 0.0, 0.0);
    // Surge with a known, switching acceleration a(t) = ±0.3 m/s² (from the "force") and an
    // unknown constant −0.1 m/s² in heave.
    let mut x = [0.0f64; 2];
    let mut w = [0.0f64; 2];
    for k in 0..3000u32 {
        let a = if (k / 50).is_multiple_of(2) {
            0.3
        } else {
            -0.3
        };
        let reading = Reading::all_fresh(
            Eta::new(
                x[0] + sigma * g.next(),
                0.0,
                5.0 + x[1] + sigma * g.next(),
                0.0,
                0.0,
                0.0,
            ),
            Nu::new(
                w[0] + sigma * g.next(),
                0.0,
                w[1] + sigma * g.next(),
                0.0,
                0.0,
                0.0,
            ),
        );
        // The input over the period that just ended.
        let input = (k > 0).then(|| Vector6::new(a_prev(k), 0.0, 0.0, 0.0, 0.0, 0.0));
        let m = force.estimate(&reading, input).expect("estimate");
        let n = kin.estimate(&reading, None).expect("estimate");
        if k > 300 {
            e_force += (m.nu.u() - w[0]).powi(2);
            e_kin += (n.nu.u() - w[0]).powi(2);
        }
        if k > 1000 {
            // The unknown heave acceleration is in the third state: the rate has no lag bias.
            heave_bias += m.nu.w() - w[1];
            heave_sq += (m.nu.w() - w[1]).powi(2);
            heave_n += 1.0;
        }
        // Exact motion over the period: known surge a, unknown constant heave −0.1.
        let d = -0.1;
        x[0] += h * w[0] + 0.5 * h * h * a;
        w[0] += h * a;
        x[1] += h * w[1] + 0.5 * h * h * d;
        w[1] += h * d;
    }
    assert!(
        e_force < 0.5 * e_kin,
        "force input {e_force:e} vs kinematic {e_kin:e}"
    );
    let (bias, rms) = (heave_bias / heave_n, (heave_sq / heave_n).sqrt());
    assert!(
        bias.abs() < 1e-3 && rms < 0.7 * sigma,
        "heave rate bias {bias:e}, RMS {rms:e}"
    );
}

/// The surge acceleration applied over the period that ended at step k.
fn a_prev(k: u32) -> f64 {
    if ((k - 1) / 50).is_multiple_of(2) {
        0.3
    } else {
        -0.3
    }
}

#[test]
fn one_api_builds_every_kind_and_gives_the_specific_filters_estimates() {
    use state_estimation::{DEFAULT_BIAS_WALK, Filter, ForceInputFilter, Knowledge};
    use vehicle_kinematics::Vector6;
    let h = 0.1;
    let known = Knowledge {
        prediction: Some((Eta::new(0.01, 0.0, 5.0, 0.0, 0.0, 0.0), Nu::zeros())),
        input_acceleration: Some(Vector6::new(0.1, 0.0, -0.05, 0.0, 0.0, 0.02)),
    };
    let readings: Vec<Reading> = (0..30)
        .map(|n| {
            let t = n as f64 * h;
            Reading::all_fresh(
                Eta::new(
                    0.2 * t + 0.003 * (n % 3) as f64,
                    0.0,
                    5.0,
                    0.0,
                    0.0,
                    0.01 * t,
                ),
                Nu::new(0.2, 0.0, 0.0, 0.0, 0.0, 0.01),
            )
        })
        .collect();
    for kind in [
        EstimatorKind::Kinematic,
        EstimatorKind::Model,
        EstimatorKind::ForceInput,
    ] {
        let c = config(kind, 0.01, 0.2);
        let mut any = Filter::new(&c, h).expect("every kind");
        assert_eq!(any.kind(), kind);
        for r in &readings {
            let a = any.estimate(r, &known).expect("estimate");
            // The same reading through the kind's own type: the same estimate, bit for bit.
            let b = match kind {
                EstimatorKind::ForceInput => {
                    let mut f = ForceInputFilter::new(
                        &c.measurement_sigma,
                        &c.acceleration_sigma,
                        &DEFAULT_BIAS_WALK,
                        h,
                    )
                    .expect("valid");
                    let mut last = None;
                    for r2 in &readings {
                        last = Some(f.estimate(r2, known.input_acceleration).expect("estimate"));
                        if std::ptr::eq(r2, r) {
                            break;
                        }
                    }
                    last.expect("one")
                }
                _ => {
                    let mut f = Estimator::new(&c, h).expect("valid");
                    let mut last = None;
                    for r2 in &readings {
                        last = Some(f.estimate(r2, known.prediction).expect("estimate"));
                        if std::ptr::eq(r2, r) {
                            break;
                        }
                    }
                    last.expect("one")
                }
            };
            assert_eq!(a, b, "{kind:?}");
        }
    }
    // The specific constant-velocity type still refuses the force-input kind, with the reason.
    assert_eq!(
        Estimator::new(&config(EstimatorKind::ForceInput, 0.01, 0.2), h).err(),
        Some(EstimatorError::Kind)
    );
    // A bad σ is refused by the one API as by the specific types.
    let mut bad = config(EstimatorKind::ForceInput, 0.01, 0.2);
    bad.bias_walk = Some([0.05, 0.05, -1.0, 0.05, 0.05, 0.05]);
    assert!(matches!(
        Filter::new(&bad, h),
        Err(EstimatorError::Sigma {
            field: "bias_walk",
            index: 2,
            ..
        })
    ));
}
