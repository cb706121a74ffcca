//! The residual band follows what the controller can measure (`closed_loop::band`): its rule
//! against closed forms and the Kalman filter's scaling law, and a noisy run that settles in
//! about 5 s reports about 5 s.

use closed_loop::band::{BandRule, PAPER_BAND, Settling};
use closed_loop::scenario::EstimatorSpec;
use closed_loop::{NoiseSpec, RunOptions, Scenario, SensorSpec, run_scenario, summarise};
use sg_adaptive::estimation::EstimatorKind;

#[test]
fn without_noise_the_band_is_the_papers_and_a_given_band_is_kept() {
    let s = Scenario::paper().expect("valid");
    let b = s.residual_band();
    assert_eq!(
        (b.band, b.floor, b.rule),
        (PAPER_BAND, 0.0, BandRule::Paper)
    );
    let given = s
        .with_spec(|spec| spec.residual_band = Some(0.2))
        .expect("valid");
    assert_eq!(given.residual_band().band, 0.2);
    assert_eq!(given.residual_band().rule, BandRule::Given);
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let err = s
            .with_spec(|spec| spec.residual_band = Some(bad))
            .expect_err("refused");
        assert!(err.to_string().contains("residual_band"), "{err}");
    }
}

#[test]
fn raw_white_noise_gives_three_times_the_norm_of_its_pose_sigmas() {
    // σ = (0.03, 0.04, 0, 0, 0, 0): √(0.03² + 0.04²) = 0.05, the band 0.15.
    let s = Scenario::paper()
        .expect("valid")
        .with_spec(|spec| {
            spec.noise = Some(NoiseSpec {
                eta_sigma: [0.03, 0.04, 0.0, 0.0, 0.0, 0.0],
                nu_sigma: [0.0; 6],
                seed: 1,
            })
        })
        .expect("valid");
    let b = s.residual_band();
    assert!((b.floor - 0.05).abs() < 1e-15, "{b:?}");
    assert!((b.band - 0.15).abs() < 1e-15, "{b:?}");
    assert_eq!(b.rule, BandRule::Sensors);
    // Below a third of the paper's band, the paper's band stays.
    let quiet = s
        .with_spec(|spec| {
            if let Some(n) = spec.noise.as_mut() {
                n.eta_sigma = [1e-3, 0.0, 0.0, 0.0, 0.0, 0.0];
            }
        })
        .expect("valid");
    assert_eq!(quiet.residual_band().band, PAPER_BAND);
    assert_eq!(quiet.residual_band().floor, 1e-3);
}

#[test]
fn a_bias_walk_adds_its_variance_at_the_end_of_the_run() {
    let paper = Scenario::paper().expect("valid");
    let duration = paper.reference().duration();
    let mut sensors = SensorSpec::typical(0.0, 3);
    sensors.eta_sigma = [0.02, 0.0, 0.0, 0.0, 0.0, 0.0];
    sensors.eta_bias_walk = [0.0, 0.01, 0.0, 0.0, 0.0, 0.0];
    let s = paper
        .with_spec(|spec| spec.sensors = Some(sensors))
        .expect("valid");
    let expected = (0.02f64.powi(2) + 0.01f64.powi(2) * duration).sqrt();
    assert!((s.residual_band().floor - expected).abs() < 1e-12);
}

#[test]
fn the_estimators_floor_scales_with_its_noise_and_is_below_the_raw_sensors() {
    // A Kalman filter's covariance is homogeneous: R and Q both × k² give P × k², whatever the
    // sensor schedule. The realistic suite behind the kinematic filter, then everything × 2.
    let paper = Scenario::paper().expect("valid");
    let with = |k: f64| {
        let mut sensors = SensorSpec::realistic(5);
        sensors.eta_sigma = sensors.eta_sigma.map(|x| x * k);
        sensors.nu_sigma = sensors.nu_sigma.map(|x| x * k);
        paper
            .with_spec(|spec| {
                spec.sensors = Some(sensors);
                spec.estimator = Some(EstimatorSpec {
                    kind: EstimatorKind::Kinematic,
                    measurement_sigma: None,
                    acceleration_sigma: Some([k; 6]),
                    bias_walk: None,
                });
            })
            .expect("valid")
            .residual_band()
    };
    let (one, two) = (with(1.0), with(2.0));
    assert!(
        (two.floor / one.floor - 2.0).abs() < 1e-9,
        "{one:?} {two:?}"
    );
    // The filter fuses the 1 Hz, 0.3 m USBL with the DVL: its floor is well below the raw
    // pose noise √(0.3² + 0.3² + …) ≈ 0.42.
    let raw = SensorSpec::realistic(5)
        .eta_sigma
        .iter()
        .map(|s| s * s)
        .sum::<f64>()
        .sqrt();
    assert!(
        one.floor > 0.0 && one.floor < 0.5 * raw,
        "{one:?} raw {raw}"
    );
    assert_eq!(one.rule, BandRule::Sensors);
}

/// The case-study crate's field scenario, built here (a published crate's tests carry no other
/// crate's files): the paper's path flown by the robust preset with 50 ms of input delay and 20 ms
/// of jitter, a 1.3 m / 11° initial error, the realistic sensors (USBL x, y 0.3 m at 1 Hz, a 5 Hz
/// DVL on its own clock with 4 ms latency, 1 % dropouts) behind the kinematic filter.
fn field() -> Scenario {
    let mut sensors = SensorSpec::realistic(11);
    sensors.nu_latency = [0.004, 0.004, 0.004, 0.0, 0.0, 0.0];
    sensors.nu_phase = [0.05, 0.05, 0.05, 0.0, 0.0, 0.0];
    Scenario::paper()
        .expect("valid")
        .with_spec(|spec| {
            spec.controller = sg_adaptive::ControllerConfig::robust();
            spec.initial_offset = [1.0, -0.8, 0.3, 0.0, 0.0, 0.2];
            spec.timing = closed_loop::TimingSpec {
                input_delay: 0.05,
                jitter: 0.02,
                seed: 3,
            };
            spec.sensors = Some(sensors);
            spec.estimator = Some(EstimatorSpec {
                kind: EstimatorKind::Kinematic,
                measurement_sigma: None,
                acceleration_sigma: Some([1.0; 6]),
                bias_walk: None,
            });
        })
        .expect("valid")
}

#[test]
fn a_noisy_run_that_settles_in_about_5_s_reports_about_5_s() {
    // Its plot falls from 1.3 m to the ~0.1 m floor within ~5 s and stays there. A fixed 1e-2
    // band, below the USBL's noise, called it "not settled".
    let s = field();
    let band = s.residual_band();
    assert_eq!(band.rule, BandRule::Sensors, "{band:?}");
    let run = run_scenario(&s, RunOptions::default()).expect("runs");
    let sum = summarise(&run, band.band);
    let t = sum.transient.expect("settles");
    assert!((2.0..=7.0).contains(&t), "transient {t} s");
    assert!(matches!(sum.settling, Settling::Settled { .. }));
    // An oracle independent of the median filter: by then the raw error has fallen by more
    // than an order of magnitude from its start, and its steady median is within a factor 2 of
    // the floor the band was derived from.
    let start = run.records[0].eta_err;
    let at = run.records.iter().find(|r| r.t >= t).expect("sample");
    assert!(at.eta_err < 0.25 * start, "{} of {start}", at.eta_err);
    let median = sum.steady.expect("steady").eta_err.median;
    assert!(
        (0.5 * band.floor..2.0 * band.floor).contains(&median),
        "median {median} floor {}",
        band.floor
    );
    // The same run against the old fixed band never settles.
    assert!(summarise(&run, PAPER_BAND).transient.is_none());
}
