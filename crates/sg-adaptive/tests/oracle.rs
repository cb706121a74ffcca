//! With U = U* (the true parameters, given to the controller through its ordinary
//! `initial_estimates` with adaptation off), the realised ΔQ equals the paper's ΔQ* of (36) up to a
//! residual F of the model errors, on both branches, and F shrinks as h → 0. The same oracle shows
//! that the history sums for s > 1 are right: the one-step prediction error then is the
//! Adams-Bashforth model error, and it shrinks with the order the model has.
mod common;

use ab_sampled::InputModel;
use common::*;
use sg_adaptive::{Branch, ControllerConfig, Gain, GammaSpec};
use vehicle_dynamics::Matrix6;
use vehicle_dynamics::params::Matrix6Spec;

fn oracle_config(h: f64, order: usize, input_model: InputModel) -> ControllerConfig {
    let v = bluerov2();
    let mut cfg = ControllerConfig::case_study();
    cfg.period = h;
    cfg.order = order;
    cfg.input_model = input_model;
    cfg.k_p = Gain::Scalar(2.0);
    cfg.k_v = Gain::Scalar(5.0);
    cfg.gamma = GammaSpec::off();
    cfg.initial_estimates = Some(
        ideal_estimates(&v)
            .iter()
            .map(Matrix6Spec::from_matrix)
            .collect(),
    );
    cfg
}

/// max |F| over t ∈ [`from`, 20 s], per branch, where F = ΔQ_realised − ΔQ*(branch), with ΔQ*
/// computed here from the diagnostics' η̃, ṽ and quadratic; and max |ΔQ*| over the same window.
fn residuals(h: f64, from: f64) -> (f64, f64, usize, usize, f64) {
    let v = bluerov2();
    let cfg = oracle_config(h, 1, InputModel::Paper);
    let run = run(&v, &cfg, 20.0);
    let (kp, kv) = (2.0 * Matrix6::identity(), 5.0 * Matrix6::identity());
    let a1 = h;
    let (mut f_opt, mut f_sub, mut n_opt, mut n_sub, mut dq_scale) = (0.0f64, 0.0f64, 0, 0, 0.0f64);
    for w in run.windows(2).filter(|w| w[0].t >= from) {
        let d = &w[0].out.diagnostics;
        let realised = w[1].out.diagnostics.delta_q.expect("after the first step");
        let i = Matrix6::identity();
        let star = d
            .eta_tilde
            .dot(&(a1 * kp * (a1 * kp - 2.0 * i) * d.eta_tilde))
            + d.v_tilde.dot(&(a1 * kv * (a1 * kv - 2.0 * i) * d.v_tilde));
        dq_scale = dq_scale.max(star.abs());
        let q = &d.quadratic;
        match d.branch {
            Branch::Optimal => {
                f_opt = f_opt.max((realised - star).abs());
                n_opt += 1;
            }
            Branch::Suboptimal => {
                let extra = q.c - q.b.norm_squared() / (4.0 * q.a);
                assert!(extra >= 0.0);
                f_sub = f_sub.max((realised - (star + extra)).abs());
                n_sub += 1;
            }
            Branch::Off => unreachable!(),
        }
    }
    (f_opt, f_sub, n_opt, n_sub, dq_scale)
}

#[test]
fn delta_q_is_the_papers_delta_q_star_up_to_a_residual_that_shrinks_with_h() {
    let hs = [0.1, 0.05, 0.025];
    // The whole run, transient included: both branches occur and F is a few per cent of ΔQ*.
    let whole: Vec<_> = hs.iter().map(|&h| residuals(h, 0.0)).collect();
    // After the transient (t ≥ 5 s): the errors sit in the residual set, where ΔQ* is itself of
    // the size of F. (In the transient τ₂ makes ṽ jump within one period, so the accelerations —
    // and the model errors F is made of — scale like 1/h there, and F does not shrink with h.)
    let steady: Vec<_> = hs.iter().map(|&h| residuals(h, 5.0)).collect();
    for (h, (w, st)) in hs.iter().zip(whole.iter().zip(&steady)) {
        println!(
            "h = {h}: whole run max|F| optimal {:.3e} ({} steps), suboptimal {:.3e} ({} steps), max|ΔQ*| {:.3e}; t ≥ 5 s max|F| {:.3e}",
            w.0,
            w.2,
            w.1,
            w.3,
            w.4,
            st.0.max(st.1)
        );
    }
    assert!(
        whole.iter().all(|x| x.2 > 0 && x.3 > 0),
        "both branches must occur: {whole:?}"
    );
    for x in &whole {
        assert!(
            x.0.max(x.1) < 0.1 * x.4,
            "F is not small next to ΔQ*: {x:?}"
        );
    }
    for w in steady.windows(2) {
        let (big, small) = (w[0].0.max(w[0].1), w[1].0.max(w[1].1));
        assert!(small < 0.5 * big, "F did not shrink: {big:e} → {small:e}");
    }
}

fn prediction_error(h: f64, order: usize, model: InputModel) -> f64 {
    let v = bluerov2();
    let run = run(&v, &oracle_config(h, order, model), 20.0);
    run.iter()
        .filter(|s| s.t >= 5.0)
        .filter_map(|s| s.out.diagnostics.prediction_error.map(|e| e.amax()))
        .fold(0.0, f64::max)
}

#[test]
fn history_sums_for_s_above_1_give_the_model_order() {
    // With U = U*, the one-step prediction error of ṽ is the AB model error (plus the small error
    // of predicting J and η̃ at t_{n+1}). For s = 1 it is O(h²); for the ZOH-consistent model of
    // order s ≥ 2 it falls faster (C¹ damping caps it near h³). A wrong history sum would leave an
    // O(h) or O(h²) error.
    // h = 0.05 → 0.025: at h = 0.1 the AB-4 model is outside its stability region for the
    // vehicle's fastest modes (λh ≈ 1) and its prediction is meaningless.
    let slope = |order, model| {
        let e1 = prediction_error(0.05, order, model);
        let e2 = prediction_error(0.025, order, model);
        println!("s = {order}, {model:?}: max prediction error {e1:.3e} → {e2:.3e}");
        (e1 / e2).log2()
    };
    let s1 = slope(1, InputModel::Paper);
    assert!((s1 - 2.0).abs() < 0.4, "s = 1: observed order {s1}");
    for order in [2, 3, 4] {
        let s = slope(order, InputModel::ZeroOrderHold);
        assert!(s > 2.5, "s = {order}, ZOH model: observed order {s}");
    }
    // The paper's model credits past inputs: with a held input its error stays O(h²).
    let p = slope(2, InputModel::Paper);
    assert!(
        (p - 2.0).abs() < 0.5,
        "s = 2, paper's model: observed order {p}"
    );
}

#[test]
fn higher_orders_track_from_zero_too() {
    let v = bluerov2();
    for order in [2, 3] {
        let mut cfg = ControllerConfig::case_study();
        cfg.order = order;
        cfg.input_model = InputModel::ZeroOrderHold;
        // 2/a₁ shrinks with s (a₁ = hβ₀, β₀ = 3/2, 23/12): keep K inside (38)–(39).
        cfg.k_p = Gain::Scalar(4.0);
        cfg.k_v = Gain::Scalar(5.0);
        let run = run(&v, &cfg, 30.0);
        let med = median(
            run.iter()
                .filter(|s| s.t >= 10.0)
                .map(|s| s.eta_tilde_norm)
                .collect(),
        );
        println!("s = {order}: median ‖η̃‖ after 10 s = {med:.3e}");
        assert!(med < 2e-3, "s = {order}: {med:e}");
    }
}
