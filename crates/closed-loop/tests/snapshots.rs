//! Snapshot tests (insta, `.snap` files under `tests/snapshots/`) of the loop flying the paper's
//! case study: the trajectory decimated to one sample per second and its summary figures, and
//! the loop's invariants beside them (a zero delay, zero jitter and no sensors are the plain loop
//! bit for bit). The trajectory is rounded to a fixed
//! absolute precision — η and ν to 1e-5 (m, rad, m/s, rad/s), τ to 1e-2 (N, N m), ‖η̃‖ to 2
//! significant digits above 1e-7 — and the summary figures to 2–3 significant digits. Relative
//! rounding would not do: while the vehicle hovers, the errors fall to ~1e-13, where they are
//! round-off and change with the order of a sum. At these precisions harmless floating-point noise
//! does not change the text and a change of the numerics does. Regenerate deliberately with
//! `cargo xtask regen-snapshots`.

use closed_loop::{RunOptions, Scenario, run_scenario, summarise};
use std::fmt::Write as _;

/// `x` with `decimals` decimals, with a rounded zero printed as 0.
fn fixed(x: f64, decimals: usize) -> String {
    let s = format!("{x:.decimals$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        "0".into()
    } else {
        s
    }
}

fn sig(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    format!("{:.*e}", digits - 1, x)
}

#[test]
fn snapshot_case_study_trajectory_and_summary() {
    let s = Scenario::paper().expect("valid");
    let run = run_scenario(&s, RunOptions::default()).expect("valid");
    let mut out = String::from("t | η (x y z φ θ ψ) | ν (u v w p q r) | τ (X Y Z K M N) | ‖η̃‖\n");
    for r in run
        .records
        .iter()
        .filter(|r| (r.t * 10.0).round() as i64 % 10 == 0)
    {
        let v =
            |a: &[f64; 6], d: usize| a.iter().map(|x| fixed(*x, d)).collect::<Vec<_>>().join(" ");
        let err = if r.eta_err < 1e-7 {
            "<1e-7".to_owned()
        } else {
            sig(r.eta_err, 2)
        };
        let _ = writeln!(
            out,
            "{:.0} | {} | {} | {} | {err}",
            r.t,
            v(&r.eta, 5),
            v(&r.nu, 5),
            v(&r.tau, 2)
        );
    }
    insta::assert_snapshot!("case_study_trajectory", out);

    let m = summarise(&run, s.residual_band().band);
    let st = m.steady.expect("steady window");
    let summary = format!(
        "outcome: {:?}\nsamples: {}\ntransient (s): {:?}\nfirst below 1e-2/1e-3/1e-4 (s): {:?}\nsteady median ‖η̃‖: {}\nsteady max ‖η̃‖: {}\nsteady median ‖ṽ‖: {}\noptimal share transient/steady: {}/{}\npeak ‖τ‖: {}\ncontrol energy: {}\n",
        m.outcome,
        m.samples,
        m.transient,
        m.first_below,
        sig(st.eta_err.median, 2),
        sig(st.eta_err.max, 2),
        sig(st.v_err.median, 2),
        sig(m.branches_transient.optimal_fraction, 2),
        sig(m.branches_steady.optimal_fraction, 2),
        sig(m.peak_tau, 3),
        sig(m.control_energy, 3),
    );
    insta::assert_snapshot!("case_study_summary", summary);
}

/// The scenario's loop, every optional stage absent (no delay, no jitter, no sensors, no
/// estimator, ideal actuation, as the paper's case study), is the plain loop bit for bit: the
/// loop built by hand from the same vehicle, controller, path, initial state and integrator
/// (`closed_loop::fly` with nothing else set). The stages' machinery reduces exactly when a
/// stage is absent; it does not approximate.
#[test]
fn the_scenario_without_its_optional_stages_is_the_plain_loop_bit_for_bit() {
    use vehicle_dynamics::Vector6;
    let s = Scenario::paper().expect("valid");
    let spec = s.spec();
    assert!(spec.sensors.is_none() && spec.noise.is_none() && spec.estimator.is_none());
    assert!(spec.actuators.is_none() && spec.timing == closed_loop::TimingSpec::default());
    let scenario_run = run_scenario(&s, RunOptions::default()).expect("valid");
    let controller =
        sg_adaptive::Controller::new(&spec.controller, s.controller_mass()).expect("valid");
    let settings = closed_loop::LoopSettings::new()
        .with_initial(
            Vector6::from(spec.initial_offset),
            Vector6::from(spec.initial_velocity),
        )
        .with_sampler(ab_sampled::ExactSampler { method: spec.plant })
        .with_limits(spec.limits.clone());
    let plain = closed_loop::fly(
        s.vehicle(),
        &mut closed_loop::SgLaw::new(controller),
        s.reference(),
        settings,
    )
    .expect("flies");
    assert_eq!(plain.outcome, scenario_run.outcome);
    assert_eq!(plain.records.len(), scenario_run.records.len());
    assert_eq!(plain.records, scenario_run.records, "bit for bit");
}
