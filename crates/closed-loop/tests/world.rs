//! The world changed between periods (`ClosedLoop::set_*`, `law_mut`), each against a closed
//! form: a payload that changes the mass mid-run, a current switched on, a disturbance force,
//! a law whose command is rescheduled; a thruster that fails produces nothing while the
//! allocator still counts on it; every bad value refused with its name.

#[path = "../examples/own_vehicle.rs"]
#[allow(dead_code)]
mod own_vehicle;

mod common;

use closed_loop::{ClosedLoop, ControlLaw, LoopSettings, ReferencePath};
use common::{Linear, Push, hold, surge};
use own_vehicle::BoxRov;
use sg_adaptive::{Controller, ControllerConfig};
use vehicle_dynamics::{Matrix6, Vector3, Vector6, VehicleModel};

/// Flies `n` periods; returns the plant's (x, u) after them.
fn fly_for<V: VehicleModel, L: ControlLaw, R: ReferencePath>(
    l: &mut ClosedLoop<V, L, R>,
    n: usize,
) -> (f64, f64) {
    for _ in 0..n {
        l.step().expect("flies");
    }
    let x = l.state();
    (x.eta.as_vector()[0], x.nu.as_vector()[0])
}

fn close(got: (f64, f64), want: (f64, f64), what: &str) {
    assert!(
        (got.0 - want.0).abs() < 1e-9 * (1.0 + want.0.abs())
            && (got.1 - want.1).abs() < 1e-9 * (1.0 + want.1.abs()),
        "{what}: {got:?} against the closed form {want:?}"
    );
}

#[test]
fn a_payload_that_changes_the_mass_mid_run_follows_the_closed_form_of_the_new_mass() {
    let (light, heavy, d, f) = (20.0, 26.0, 8.0, 10.0);
    let (a, b) = (Linear::new(light, d), Linear::new(heavy, d));
    let path = hold(10.0);
    let mut law = Push(f);
    let mut l = ClosedLoop::new(&a, &mut law, &path, LoopSettings::new()).expect("builds");
    let at_3 = fly_for(&mut l, 30);
    close(at_3, surge(light, d, f, (0.0, 0.0), 3.0), "3 s, light");
    // A 6 kg payload picked up at 3 s: the plant's M changes, the law is told nothing.
    l.set_vehicle(&b).expect("a valid model");
    let at_6 = fly_for(&mut l, 30);
    close(at_6, surge(heavy, d, f, at_3, 3.0), "6 s, heavy");
    // And the law's command rescheduled at 6 s (law_mut): -5 N from then on.
    l.law_mut().0 = -5.0;
    let at_10 = fly_for(&mut l, 40);
    close(
        at_10,
        surge(heavy, d, -5.0, at_6, 4.0),
        "10 s, heavy, pushed back",
    );
}

#[test]
fn a_current_and_a_disturbance_switched_on_mid_run_act_from_that_period() {
    let (m, d) = (20.0, 8.0);
    let v = Linear::new(m, d);
    let path = hold(8.0);
    let mut law = Push(0.0);
    let mut l = ClosedLoop::new(&v, &mut law, &path, LoopSettings::new()).expect("builds");
    assert_eq!(fly_for(&mut l, 20), (0.0, 0.0), "at rest, no force");
    // An earth-fixed current of 0.3 m/s north from 2 s: at zero relative velocity no force acts,
    // the vehicle drifts with the water (Fossen 2011 §10.3): x = 0.3 (t − 2).
    l.set_current(Vector6::zeros(), Vector3::new(0.3, 0.0, 0.0))
        .expect("finite");
    let (x, u) = fly_for(&mut l, 20);
    assert!(
        (x - 0.6).abs() < 1e-12 && u.abs() < 1e-15,
        "drift {x}, u {u}"
    );
    // The current off and a 12 N tether pull forward from 4 s: the surge closed form from
    // (0.6, 0).
    l.set_current(Vector6::zeros(), Vector3::zeros())
        .expect("finite");
    l.set_disturbance(Vector6::new(12.0, 0.0, 0.0, 0.0, 0.0, 0.0))
        .expect("finite");
    let at_8 = fly_for(&mut l, 40);
    close(at_8, surge(m, d, 12.0, (0.6, 0.0), 4.0), "8 s, pulled");
    // Bad values are refused by name, and the world is left as it was.
    let e = l
        .set_current(
            Vector6::new(0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0),
            Vector3::zeros(),
        )
        .expect_err("refused");
    assert!(e.to_string().contains("current[1]"), "{e}");
    let e = l
        .set_disturbance(Vector6::new(0.0, 0.0, 0.0, f64::INFINITY, 0.0, 0.0))
        .expect_err("refused");
    assert!(e.to_string().contains("disturbance[3]"), "{e}");
    let e = l
        .set_current(Vector6::zeros(), Vector3::new(0.0, 0.0, f64::NAN))
        .expect_err("refused");
    assert!(e.to_string().contains("earth_current[2]"), "{e}");
}

#[test]
fn a_model_whose_inverse_is_wrong_is_refused_between_periods_too() {
    let good = Linear::new(20.0, 8.0);
    let bad = Linear {
        m_inv: Matrix6::zeros(),
        ..Linear::new(20.0, 8.0)
    };
    let path = hold(2.0);
    let mut law = Push(1.0);
    let mut l = ClosedLoop::new(&good, &mut law, &path, LoopSettings::new()).expect("builds");
    fly_for(&mut l, 3);
    let e = l.set_vehicle(&bad).expect_err("refused");
    assert!(e.to_string().contains("M·M⁻¹"), "{e}");
}

#[test]
fn a_failed_thruster_produces_nothing_while_the_allocator_still_counts_on_it() {
    let vehicle = BoxRov::new(1.0, 1.0);
    let path = own_vehicle::path();
    let controller =
        Controller::new(&ControllerConfig::robust(), vehicle.mass_matrix()).expect("valid");
    let mut law = closed_loop::SgLaw::new(controller);
    let settings = own_vehicle::settings(2).expect("settings");
    let mut l = ClosedLoop::new(&vehicle, &mut law, &path, settings).expect("builds");
    let layout = l
        .settings()
        .actuation
        .as_ref()
        .expect("thrusters")
        .layout
        .clone();
    let mut before = Vec::new();
    for _ in 0..50 {
        before.push(l.step().expect("flies").actuation.expect("thrusters"));
    }
    assert!(
        before.iter().any(|a| a.thrust[2].abs() > 0.5),
        "thruster 2 works before its failure"
    );
    let mut health = [1.0; 8];
    health[2] = 0.0;
    health[5] = 0.5;
    l.set_thruster_health(&health).expect("valid");
    let mut gap = 0.0f64;
    for _ in 0..50 {
        let a = l.step().expect("flies").actuation.expect("thrusters");
        assert_eq!(a.thrust[2], 0.0, "a failed thruster produces nothing");
        gap = gap.max(
            (0..6)
                .map(|k| (a.allocated[k] - a.applied[k]).powi(2))
                .sum::<f64>()
                .sqrt(),
        );
        // The wrench on the plant is the layout's B times what the thrusters produced.
        let mut f = vehicle_dynamics::thrusters::Thrusts::zeros();
        for i in 0..8 {
            f[i] = a.thrust[i];
        }
        let applied = layout.wrench(&f);
        for k in 0..6 {
            assert!(
                (a.applied[k] - applied[k]).abs() < 1e-9 * (1.0 + applied[k].abs()),
                "t = {}: applied {:?} against B·f {applied}",
                a.t,
                a.applied
            );
        }
    }
    // The allocator is told nothing: what it allocated (counting on thruster 2) and what was
    // produced part.
    assert!(gap > 0.5, "allocated and applied within {gap} N");
    let e = l.set_thruster_health(&[1.0; 7]).expect_err("refused");
    assert!(e.to_string().contains("7 values for 8 thrusters"), "{e}");
    let mut bad = [1.0; 8];
    bad[4] = 1.5;
    let e = l.set_thruster_health(&bad).expect_err("refused");
    assert!(
        e.to_string().contains("thruster_health[4]") && e.to_string().contains("1.5"),
        "{e}"
    );
    // A loop without thrusters has no health to set.
    let v = Linear::new(20.0, 8.0);
    let mut push = Push(0.0);
    let mut plain = ClosedLoop::new(&v, &mut push, &path, LoopSettings::new()).expect("builds");
    let e = plain.set_thruster_health(&[0.0]).expect_err("refused");
    assert!(e.to_string().contains("no thrusters"), "{e}");
}
