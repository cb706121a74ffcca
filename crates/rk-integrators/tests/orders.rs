//! The orders of the integrators, measured as slopes on textbook problems with known solutions
//! (the diffsol habit: every integrator against reference problems with analytic solutions).
//!
//! For each problem the global error e(n) at the final time is measured for n = n₀·2^k equal
//! steps; the least-squares slope of log e against log n over the three finest step counts whose
//! errors are still above round-off is the observed order.

use nalgebra::SVector;
use rk_integrators::{
    AdaptiveSettings, dop853, dop853_fixed, dormand_prince, dormand_prince_fixed, rk4_substeps,
};

type V2 = SVector<f64, 2>;

/// A problem ẋ = f(t, x), x(0) = x₀ on [0, T] with its exact solution at T.
struct Problem {
    name: &'static str,
    f: fn(f64, &V2) -> Result<V2, ()>,
    x0: V2,
    t_end: f64,
    exact: V2,
}

fn problems() -> [Problem; 3] {
    [
        // Harmonic oscillator: x = (cos t, −sin t).
        Problem {
            name: "harmonic oscillator",
            f: |_t, x| Ok(V2::new(x[1], -x[0])),
            x0: V2::new(1.0, 0.0),
            t_end: 10.0,
            exact: V2::new(10f64.cos(), -10f64.sin()),
        },
        // Forced oscillator (non-autonomous: exercises the nodes c_i): x'' + x = cos 2t,
        // x(0) = 1, x'(0) = 0, so x = 4/3 cos t − 1/3 cos 2t.
        Problem {
            name: "forced oscillator",
            f: |t, x| Ok(V2::new(x[1], -x[0] + (2.0 * t).cos())),
            x0: V2::new(1.0, 0.0),
            t_end: 6.0,
            exact: V2::new(
                4.0 / 3.0 * 6f64.cos() - 12f64.cos() / 3.0,
                -4.0 / 3.0 * 6f64.sin() + 2.0 / 3.0 * 12f64.sin(),
            ),
        },
        // Linear decay with two rates: x = (e^{−t}, e^{−3t}).
        Problem {
            name: "exponential decay",
            f: |_t, x| Ok(V2::new(-x[0], -3.0 * x[1])),
            x0: V2::new(1.0, 1.0),
            t_end: 2.0,
            exact: V2::new((-2f64).exp(), (-6f64).exp()),
        },
    ]
}

/// The least-squares slope of log e(n) against log n (positive: the error falls like n^−p).
fn observed_order(steps: &[usize], errors: &[f64]) -> f64 {
    let xs: Vec<f64> = steps.iter().map(|&n| (n as f64).ln()).collect();
    let ys: Vec<f64> = errors.iter().map(|e| -e.ln()).collect();
    let (mx, my) = (
        xs.iter().sum::<f64>() / xs.len() as f64,
        ys.iter().sum::<f64>() / ys.len() as f64,
    );
    let num: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let den: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    num / den
}

fn check_order(
    method: &str,
    expected: f64,
    base_steps: usize,
    solve: impl Fn(&Problem, usize) -> V2,
) {
    for p in problems() {
        // n = base · 2^k; the slope is fitted over the three finest step counts whose errors are
        // still above round-off (1e-12), i.e. in the asymptotic regime.
        let all: Vec<(usize, f64)> = (0..6)
            .map(|k| base_steps << k)
            .map(|n| (n, (solve(&p, n) - p.exact).amax()))
            .collect();
        let kept: Vec<(usize, f64)> = all.iter().copied().filter(|&(_, e)| e > 1e-12).collect();
        assert!(
            kept.len() >= 3,
            "{method} on {}: errors {all:?} reach round-off too soon; use fewer steps",
            p.name
        );
        let tail = &kept[kept.len() - 3..];
        let steps: Vec<usize> = tail.iter().map(|x| x.0).collect();
        let errors: Vec<f64> = tail.iter().map(|x| x.1).collect();
        let order = observed_order(&steps, &errors);
        eprintln!("{method} on {}: observed order {order:.2}", p.name);
        assert!(
            (order - expected).abs() < 0.35,
            "{method} on {}: observed order {order:.2}, expected {expected} (errors {all:?})",
            p.name
        );
    }
}

#[test]
fn rk4_is_fourth_order() {
    check_order("RK4", 4.0, 10, |p, n| {
        rk4_substeps(p.f, 0.0, &p.x0, p.t_end, n).expect("infallible")
    });
}

#[test]
fn dormand_prince_is_fifth_order() {
    check_order("Dormand–Prince 5(4)", 5.0, 8, |p, n| {
        dormand_prince_fixed(p.f, 0.0, &p.x0, p.t_end, n).expect("infallible")
    });
}

#[test]
fn dop853_is_eighth_order() {
    check_order("DOP853", 8.0, 3, |p, n| {
        dop853_fixed(p.f, 0.0, &p.x0, p.t_end, n).expect("infallible")
    });
}

#[test]
fn the_adaptive_pairs_meet_their_tolerance_on_every_problem() {
    for p in problems() {
        for tol in [1e-6, 1e-9, 1e-12] {
            let s = AdaptiveSettings {
                atol: tol,
                rtol: tol,
                ..AdaptiveSettings::default()
            };
            let (x, st) = dormand_prince(p.f, 0.0, &p.x0, p.t_end, &s).expect("smooth");
            let err = (x - p.exact).amax();
            assert!(
                err < 100.0 * tol,
                "DP5 {} tol {tol}: {err:e} ({st:?})",
                p.name
            );
            let (x, st) = dop853(p.f, 0.0, &p.x0, p.t_end, &s).expect("smooth");
            let err = (x - p.exact).amax();
            assert!(
                err < 100.0 * tol,
                "DOP853 {} tol {tol}: {err:e} ({st:?})",
                p.name
            );
            // Tighter tolerances cost more evaluations (the controller is not idle).
            assert!(st.evaluations > 0 && st.accepted > 0);
        }
    }
}

#[test]
fn a_failing_right_hand_side_is_reported_not_hidden() {
    let f = |t: f64, x: &V2| if t > 0.5 { Err("boom") } else { Ok(*x) };
    assert_eq!(
        rk4_substeps(f, 0.0, &V2::new(1.0, 1.0), 1.0, 10),
        Err("boom")
    );
    assert!(matches!(
        dop853(
            f,
            0.0,
            &V2::new(1.0, 1.0),
            1.0,
            &AdaptiveSettings::default()
        ),
        Err(rk_integrators::AdaptiveError::Rhs("boom"))
    ));
    assert_eq!(
        dormand_prince_fixed(f, 0.0, &V2::new(1.0, 1.0), 1.0, 4),
        Err("boom")
    );
}
