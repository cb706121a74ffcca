//! Configuration: RON parsing, defaults, and refusal of gains that violate (38)–(39).

use sg_adaptive::{ConfigError, Controller, ControllerConfig, Gain};
use vehicle_dynamics::{Matrix6, Vector6};

fn mass() -> Matrix6 {
    Matrix6::from_diagonal(&Vector6::new(19.86, 20.62, 32.18, 0.449, 0.365, 0.592))
}

const TEXT: &str = r#"(
    order: 1,
    period: 0.1,
    k_p: Scalar(5.0),
    k_v: Diagonal((10.0, 10.0, 10.0, 8.0, 8.0, 8.0)),
    gamma: Grouped(
        coriolis: Scalar(200.0),
        linear_damping: Scalar(200.0),
        quadratic_damping: Scalar(200.0),
        restoring: MassScaled(20.0),
    ),
)"#;

#[test]
fn a_minimal_file_parses_with_defaults_and_builds() {
    let cfg = ControllerConfig::from_ron_str(TEXT, "ctl.ron").expect("parses");
    assert_eq!(cfg.step_bound, 1.0);
    assert!(cfg.saturation.is_none() && cfg.initial_estimates.is_none());
    Controller::new(&cfg, &mass()).expect("valid");
}

#[test]
fn unknown_fields_and_syntax_errors_name_the_position() {
    let e = ControllerConfig::from_ron_str(&TEXT.replace("period:", "perod:"), "ctl.ron")
        .expect_err("typo");
    let msg = e.to_string();
    assert!(msg.starts_with("ctl.ron:3:"), "{msg}");
    assert!(msg.contains("perod"), "{msg}");
}

fn refused(cfg: &ControllerConfig) -> ConfigError {
    Controller::new(cfg, &mass()).expect_err("must be refused")
}

#[test]
fn k_v_beyond_2_over_a1_is_refused_with_eigenvalues_and_bound() {
    let mut cfg = ControllerConfig::case_study();
    cfg.k_v = Gain::Diagonal([10.0, 10.0, 25.0, 10.0, 10.0, 10.0]);
    let e = refused(&cfg);
    let msg = e.to_string();
    assert!(
        matches!(e, ConfigError::StabilityCondition { name: "K_v", equation: "(39)", offending, bound, .. } if offending == 25.0 && (bound - 20.0).abs() < 1e-12),
        "{msg}"
    );
    assert!(
        msg.contains("[10.000000, 10.000000, 10.000000, 10.000000, 10.000000, 25.000000]")
            && msg.contains("[0, 20)"),
        "{msg}"
    );
    // The bound is 2/a₁ with a₁ = h β₀: for s = 2, β₀ = 3/2, so 2/a₁ = 13.3 at h = 0.1.
    let mut cfg = ControllerConfig::case_study();
    cfg.order = 2;
    cfg.k_v = Gain::Scalar(15.0);
    assert!(
        matches!(refused(&cfg), ConfigError::StabilityCondition { bound, .. } if (bound - 40.0 / 3.0).abs() < 1e-9)
    );
}

#[test]
fn negative_or_asymmetric_k_p_is_refused() {
    let mut cfg = ControllerConfig::case_study();
    cfg.k_p = Gain::Scalar(-1.0);
    assert!(matches!(
        refused(&cfg),
        ConfigError::StabilityCondition {
            name: "K_p",
            equation: "(38)",
            ..
        }
    ));
    let mut rows = [[0.0; 6]; 6];
    for (i, row) in rows.iter_mut().enumerate() {
        row[i] = 2.0;
    }
    rows[0][1] = 0.5;
    cfg.k_p = Gain::Full(rows);
    assert!(matches!(refused(&cfg), ConfigError::NotSymmetric { .. }));
    cfg.k_p = Gain::MassScaled(1.0);
    assert!(matches!(
        refused(&cfg),
        ConfigError::MassScaledNotAllowed { .. }
    ));
}

#[test]
fn indefinite_gamma_and_bad_bounds_are_refused() {
    let mut cfg = ControllerConfig::case_study();
    cfg.gamma = sg_adaptive::GammaSpec::PerMatrix(
        (0..15)
            .map(|i| {
                if i == 6 {
                    Gain::Diagonal([1.0, 1.0, -2.0, 1.0, 1.0, 1.0])
                } else {
                    Gain::Scalar(1.0)
                }
            })
            .collect(),
    );
    let e = refused(&cfg);
    assert!(
        matches!(&e, ConfigError::NotPositiveSemiDefinite { name, offending, .. } if name == "Γ7" && *offending == -2.0),
        "{e}"
    );
    cfg.gamma = sg_adaptive::GammaSpec::PerMatrix(vec![Gain::Scalar(1.0); 3]);
    assert!(matches!(
        refused(&cfg),
        ConfigError::WrongCount {
            expected: 15,
            got: 3,
            ..
        }
    ));
    let mut cfg = ControllerConfig::case_study();
    cfg.step_bound = 2.0;
    assert!(matches!(refused(&cfg), ConfigError::StepBound { .. }));
    let mut cfg = ControllerConfig::case_study();
    cfg.period = 0.0;
    assert!(matches!(refused(&cfg), ConfigError::Sampled(_)));
    let mut cfg = ControllerConfig::case_study();
    cfg.order = 0;
    assert!(matches!(refused(&cfg), ConfigError::Sampled(_)));
    let mut cfg = ControllerConfig::case_study();
    cfg.saturation = Some([50.0, 50.0, 0.0, 5.0, 5.0, 5.0]);
    assert!(matches!(
        refused(&cfg),
        ConfigError::Saturation { dof: 2, .. }
    ));
}

#[test]
fn a_mass_matrix_that_is_not_positive_definite_is_refused() {
    let cfg = ControllerConfig::case_study();
    let mut m = mass();
    m[(3, 3)] = -0.1;
    assert!(matches!(
        Controller::new(&cfg, &m),
        Err(ConfigError::Mass(_))
    ));
    m = mass();
    m[(0, 1)] = 1.0;
    assert!(matches!(
        Controller::new(&cfg, &m),
        Err(ConfigError::Mass(_))
    ));
}
