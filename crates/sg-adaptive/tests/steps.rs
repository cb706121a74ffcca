//! The two step entry points and the no-change-on-error promise, on the real closed loop.

mod common;

use common::{bluerov2, reference, run};
use sg_adaptive::{ControlError, Controller, ControllerConfig, Gain, Measurement};
use vehicle_dynamics::{Eta, Nu, VehicleModel};

fn configs() -> Vec<ControllerConfig> {
    let mut high = ControllerConfig::case_study();
    high.order = 3;
    high.period = 0.05;
    high.input_model = sg_adaptive::ab_model::InputModel::Paper;
    high.k_p = Gain::Scalar(2.0);
    high.k_v = Gain::Scalar(5.0);
    vec![ControllerConfig::case_study(), high]
}

#[test]
fn the_lean_step_gives_the_same_tau_bit_for_bit() {
    let vehicle = bluerov2();
    for cfg in configs() {
        // The measurements of a real closed loop, replayed into a lean controller.
        let samples = run(&vehicle, &cfg, 20.0);
        let mut lean = Controller::new(&cfg, vehicle.mass_matrix()).expect("valid");
        let h = cfg.period;
        for s in &samples {
            let m = Measurement {
                eta: s.state.eta,
                nu: s.state.nu,
            };
            let out = lean
                .step_lean(&m, &reference(s.t), &reference(s.t + h))
                .expect("step");
            assert_eq!(
                out.tau.as_vector(),
                s.out.tau.as_vector(),
                "s = {}, t = {}",
                cfg.order,
                s.t
            );
            assert_eq!(out.branch, s.out.diagnostics.branch);
            assert_eq!(out.saturated, s.out.diagnostics.saturated);
        }
        // The adaptation moved (the comparison is not between two idle controllers).
        assert!(
            lean.state().u_norm() > 1e-3,
            "‖U‖ = {}",
            lean.state().u_norm()
        );
        assert_eq!(lean.steps(), samples.len() as u64);
    }
}

#[test]
fn a_failed_step_leaves_the_controller_as_it_was() {
    let vehicle = bluerov2();
    let cfg = configs().remove(1);
    let h = cfg.period;
    let samples = run(&vehicle, &cfg, 2.0);
    let mut c = Controller::new(&cfg, vehicle.mass_matrix()).expect("valid");
    for s in &samples[..30] {
        let m = Measurement {
            eta: s.state.eta,
            nu: s.state.nu,
        };
        c.step(&m, &reference(s.t), &reference(s.t + h))
            .expect("step");
    }
    let before = c.clone();
    let t = samples[30].t;
    // A predicted pose at the Euler singularity (the measured one is regular: θ below 90°, with
    // the pitch rate q that makes the AB-3 prediction (7) of θ land on 90°), a NaN measurement,
    // an infinite reference.
    let beta = sg_adaptive::ab_model::AbCoefficients::new(3).expect("supported");
    let b = beta.beta();
    let hist = c.state().model().h_history();
    let older = b[1] * hist.get(0).expect("full")[4] + b[2] * hist.get(1).expect("full")[4];
    let theta = std::f64::consts::FRAC_PI_2 - 0.02;
    let q = ((std::f64::consts::FRAC_PI_2 - theta) / h - older) / b[0];
    let near = Measurement {
        eta: Eta::new(0.0, 0.0, 5.0, 0.0, theta, 0.0),
        nu: Nu::new(0.0, 0.0, 0.0, 0.0, q, 0.0),
    };
    let nan = Measurement {
        eta: Eta::new(f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0),
        nu: Nu::zeros(),
    };
    let mut bad_ref = reference(t + h);
    bad_ref.eta_dot[0] = f64::INFINITY;
    let errors = [
        c.step(&near, &reference(t), &reference(t + h)).err(),
        c.step_lean(&nan, &reference(t), &reference(t + h)).err(),
        c.step(
            &Measurement {
                eta: samples[30].state.eta,
                nu: samples[30].state.nu,
            },
            &reference(t),
            &bad_ref,
        )
        .err(),
    ];
    assert!(
        matches!(
            errors[0],
            Some(ControlError::Kinematics {
                which: "predicted pose",
                ..
            })
        ),
        "{errors:?}"
    );
    assert!(matches!(
        errors[1],
        Some(ControlError::NonFinite {
            what: "measurement"
        })
    ));
    assert!(matches!(
        errors[2],
        Some(ControlError::NonFinite { what: "reference" })
    ));
    assert_eq!(c.steps(), before.steps());
    assert_eq!(c.estimates(), before.estimates());
    assert_eq!(c.state().pending(), before.state().pending());
    assert_eq!(
        c.state().model().h_history(),
        before.state().model().h_history()
    );
    assert_eq!(
        c.state().model().data_history(),
        before.state().model().data_history()
    );
    // And the next good step is the one the untouched controller takes.
    let m = Measurement {
        eta: samples[30].state.eta,
        nu: samples[30].state.nu,
    };
    let mut twin = before;
    let a = c.step(&m, &reference(t), &reference(t + h)).expect("step");
    let b = twin
        .step(&m, &reference(t), &reference(t + h))
        .expect("step");
    assert_eq!(a.tau, b.tau);
}
