//! `Controller::report_applied`: telling the controller the τ the actuators really produced.

mod common;

use ab_sampled::ExactSampler;
use common::{bluerov2, reference};
use sg_adaptive::{ControlError, Controller, ControllerConfig, Measurement};
use vehicle_dynamics::{Eta, Nu, Plant, State, Tau, Vector6, VehicleModel};

fn start() -> State {
    let r0 = reference(0.0);
    State::new(
        Eta::from_vector(r0.eta.as_vector() + Vector6::new(0.1, -0.1, 0.05, 0.0, 0.0, 0.05)),
        Nu::zeros(),
    )
}

#[test]
fn reporting_the_returned_tau_changes_nothing() {
    let vehicle = bluerov2();
    let cfg = ControllerConfig::case_study();
    let (plant, sampler, h) = (Plant::new(&vehicle), ExactSampler::default(), cfg.period);
    let mut told = Controller::new(&cfg, vehicle.mass_matrix()).expect("valid");
    let mut silent = told.clone();
    let mut x = start();
    for n in 0..150 {
        let t = f64::from(n) * h;
        let m = Measurement {
            eta: x.eta,
            nu: x.nu,
        };
        let (now, next) = (reference(t), reference(t + h));
        let a = told.step(&m, &now, &next).expect("step");
        let b = silent.step(&m, &now, &next).expect("step");
        assert_eq!(a.tau, b.tau, "t = {t}");
        told.report_applied(&a.tau).expect("after a step");
        x = sampler.advance(&plant, t, &x, &a.tau, h).expect("plant");
    }
    assert_eq!(told.estimates(), silent.estimates());
    assert!(told.state().u_norm() > 1e-3);
}

/// The controller's own `saturation` and an external clip reported with `report_applied` are two
/// routes to the same arithmetic: the τ sequences agree bit for bit, and the clip was active.
#[test]
fn an_external_clip_reported_equals_the_internal_saturation() {
    let vehicle = bluerov2();
    let limits = [25.0, 25.0, 25.0, 2.0, 2.0, 2.0];
    let mut cfg = ControllerConfig::case_study();
    let free = Controller::new(&cfg, vehicle.mass_matrix()).expect("valid");
    cfg.saturation = Some(limits);
    let mut internal = Controller::new(&cfg, vehicle.mass_matrix()).expect("valid");
    let mut external = free;
    let (plant, sampler, h) = (Plant::new(&vehicle), ExactSampler::default(), cfg.period);
    let mut x = start();
    let mut clipped = 0;
    for n in 0..300 {
        let t = f64::from(n) * h;
        let m = Measurement {
            eta: x.eta,
            nu: x.nu,
        };
        let (now, next) = (reference(t), reference(t + h));
        let a = internal.step(&m, &now, &next).expect("step");
        let b = external.step_lean(&m, &now, &next).expect("step");
        let clip = Tau::from_vector(Vector6::from_fn(|i, _| {
            b.tau.as_vector()[i].clamp(-limits[i], limits[i])
        }));
        clipped += usize::from(clip != b.tau);
        external.report_applied(&clip).expect("after a step");
        assert_eq!(a.tau, clip, "t = {t}");
        x = sampler.advance(&plant, t, &x, &a.tau, h).expect("plant");
    }
    assert!(clipped > 10, "the limits clipped only {clipped} periods");
    assert_eq!(internal.estimates(), external.estimates());
}

#[test]
fn a_report_before_any_step_or_non_finite_is_refused_and_changes_nothing() {
    let vehicle = bluerov2();
    let cfg = ControllerConfig::case_study();
    let mut c = Controller::new(&cfg, vehicle.mass_matrix()).expect("valid");
    assert_eq!(c.report_applied(&Tau::zeros()), Err(ControlError::NoPeriod));
    let x = start();
    let m = Measurement {
        eta: x.eta,
        nu: x.nu,
    };
    let out = c
        .step(&m, &reference(0.0), &reference(cfg.period))
        .expect("step");
    let before = c.clone();
    let mut bad = *out.tau.as_vector();
    bad[4] = f64::NAN;
    assert_eq!(
        c.report_applied(&Tau::from_vector(bad)),
        Err(ControlError::NonFinite { what: "applied τ" })
    );
    assert_eq!(c.state().pending(), before.state().pending());
    assert_eq!(
        c.state().model().input_history(),
        before.state().model().input_history()
    );
    c.reset_history();
    assert_eq!(
        c.report_applied(&out.tau).map_err(|e| e.to_string()),
        Err("no step has been taken since the start or the last reset: nothing to report the applied τ of".into())
    );
}
