//! Closed-loop tracking of a smooth 6-DOF reference by the BlueROV2, from U = 0.
mod common;

use common::*;
use sg_adaptive::{ControllerConfig, GammaSpec};

#[test]
fn adaptive_tracking_converges_and_adaptation_matters() {
    let v = bluerov2();
    let cfg = ControllerConfig::case_study();
    let run_on = run(&v, &cfg, 60.0);
    let entered = run_on
        .iter()
        .position(|s| s.eta_tilde_norm < 1e-2)
        .expect("enters 1e-2");
    let stays = run_on[entered..].iter().all(|s| s.eta_tilde_norm < 1e-2);
    let late_on: Vec<f64> = run_on
        .iter()
        .filter(|s| s.t >= 10.0)
        .map(|s| s.eta_tilde_norm)
        .collect();
    let med_on = median(late_on);
    let mut off = cfg.clone();
    off.gamma = GammaSpec::off();
    let run_off = run(&v, &off, 60.0);
    let med_off = median(
        run_off
            .iter()
            .filter(|s| s.t >= 10.0)
            .map(|s| s.eta_tilde_norm)
            .collect(),
    );
    println!(
        "enters 1e-2 at t = {:.1} s (stays: {stays}); median ‖η̃‖ after 10 s: adaptive {med_on:.3e}, U = 0 held {med_off:.3e} (×{:.1})",
        run_on[entered].t,
        med_off / med_on
    );
    assert!(
        run_on[entered].t <= 5.0,
        "entered 1e-2 only at {}",
        run_on[entered].t
    );
    assert!(stays, "left the 1e-2 band after entering it");
    assert!(med_on < 1e-3, "median {med_on:e}");
    assert!(
        med_off >= 5.0 * med_on,
        "adaptation buys only ×{}",
        med_off / med_on
    );
}
