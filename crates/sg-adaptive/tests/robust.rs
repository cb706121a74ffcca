//! The robust modifications of the adaptive law, each against an exact statement.

mod common;

use common::{bluerov2, reference, run};
use sg_adaptive::{ConfigError, Controller, ControllerConfig, GammaSpec, Measurement, Robust};
use vehicle_dynamics::{Matrix6, VehicleModel};

fn with(robust: Robust) -> ControllerConfig {
    let mut c = ControllerConfig::case_study();
    c.robust = robust;
    c
}

/// Two controllers fed the same measurements: the τ sequences and the U of each.
fn replay(
    a: &ControllerConfig,
    b: &ControllerConfig,
    steps: usize,
) -> Vec<(Controller, Controller)> {
    let vehicle = bluerov2();
    let samples = run(
        &vehicle,
        &ControllerConfig::case_study(),
        steps as f64 * 0.1,
    );
    let mut ca = Controller::new(a, vehicle.mass_matrix()).expect("valid");
    let mut cb = Controller::new(b, vehicle.mass_matrix()).expect("valid");
    let mut out = Vec::new();
    for s in &samples {
        let m = Measurement {
            eta: s.state.eta,
            nu: s.state.nu,
        };
        let (now, next) = (reference(s.t), reference(s.t + 0.1));
        ca.step(&m, &now, &next).expect("step");
        cb.step(&m, &now, &next).expect("step");
        out.push((ca.clone(), cb.clone()));
    }
    out
}

fn distance(u: &[Matrix6], u0: &[Matrix6]) -> f64 {
    u.iter()
        .zip(u0)
        .map(|(a, b)| (a - b).norm_squared())
        .sum::<f64>()
        .sqrt()
}

/// A dead zone wider than any residual stops the adaptation: the controller is then the one with
/// Γ = 0, bit for bit.
#[test]
fn a_dead_zone_wider_than_every_residual_is_adaptation_off() {
    let wide = with(Robust {
        dead_zone: 1e9,
        ..Robust::default()
    });
    let mut off = ControllerConfig::case_study();
    off.gamma = GammaSpec::off();
    for (a, b) in replay(&wide, &off, 100) {
        assert_eq!(a.estimates(), b.estimates());
    }
}

/// Leakage: one update from U(0) = 0 is shrunk by exactly (1 − σh) against the plain law's.
#[test]
fn leakage_shrinks_the_update_by_one_minus_sigma_h() {
    let sigma = 0.5;
    let leaky = with(Robust {
        leakage: sigma,
        ..Robust::default()
    });
    let pairs = replay(&leaky, &ControllerConfig::case_study(), 3);
    // Step 1 makes no update (nothing pending); step 2 makes the first.
    let (a, b) = &pairs[1];
    let factor = 1.0 - sigma * 0.1;
    for (ua, ub) in a.estimates().iter().zip(b.estimates()) {
        assert!(
            (ua - ub * factor).amax() <= 1e-12 * (1.0 + ub.amax()),
            "{ua} vs {ub}"
        );
    }
    assert!(
        b.estimates().iter().any(|u| u.amax() > 1e-6),
        "an update happened"
    );
}

/// Projection: ‖U − U(0)‖ never exceeds the radius; a radius no run reaches changes nothing.
#[test]
fn projection_bounds_the_estimates_and_is_inert_when_not_reached() {
    let tight = with(Robust {
        projection: Some(0.5),
        ..Robust::default()
    });
    let wide = with(Robust {
        projection: Some(1e9),
        ..Robust::default()
    });
    let zero = [Matrix6::zeros(); 15];
    let mut reached = false;
    for (a, b) in replay(&tight, &wide, 150) {
        let d = distance(a.estimates(), &zero);
        assert!(d <= 0.5 * (1.0 + 1e-12), "‖U‖ = {d}");
        reached |= d > 0.499;
        let _ = b;
    }
    assert!(reached, "the radius was reached");
    for (a, b) in replay(&wide, &ControllerConfig::case_study(), 100) {
        assert_eq!(a.estimates(), b.estimates());
    }
}

#[test]
fn invalid_robust_settings_are_refused_with_the_field_and_value() {
    let mass = *bluerov2().mass_matrix();
    for (robust, field, text) in [
        (
            Robust {
                leakage: -0.1,
                ..Robust::default()
            },
            "robust.leakage",
            "-0.1",
        ),
        (
            Robust {
                leakage: 20.0,
                ..Robust::default()
            },
            "robust.leakage",
            "σh = 2",
        ),
        (
            Robust {
                dead_zone: f64::NAN,
                ..Robust::default()
            },
            "robust.dead_zone",
            "NaN",
        ),
        (
            Robust {
                projection: Some(0.0),
                ..Robust::default()
            },
            "robust.projection",
            "got 0",
        ),
    ] {
        let e = Controller::new(&with(robust), &mass).expect_err("refused");
        assert!(
            matches!(&e, ConfigError::Robust { field: f, .. } if *f == field),
            "{e}"
        );
        assert!(e.to_string().contains(text), "{e}");
    }
}
