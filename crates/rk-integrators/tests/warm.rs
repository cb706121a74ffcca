//! Warm starts and kink cutting against exact solutions: a projectile with quadratic drag
//! (ẍ = −g − c|ẋ|ẋ, only C¹ where ẋ = 0, solved in closed form on both sides of the apex), and
//! the harmonic oscillator for the bookkeeping.

use nalgebra::SVector;
use rk_integrators::{AdaptiveSettings, WarmStart, dop853, dop853_warm, dormand_prince_warm};

const G: f64 = 9.81;
const C: f64 = 0.5;
const V0: f64 = 5.0;

/// The exact (x, v) of ẍ = −g − c|v|v from x = 0, v = V0 > 0.
fn projectile(t: f64) -> (f64, f64) {
    let a = (G * C).sqrt();
    let u = (G / C).sqrt();
    let phi = (V0 / u).atan();
    let apex = phi / a;
    if t <= apex {
        let v = u * (phi - a * t).tan();
        let x = ((phi - a * t).cos() / phi.cos()).ln() / C;
        (x, v)
    } else {
        let x_apex = (1.0 / phi.cos()).ln() / C;
        let s = a * (t - apex);
        (x_apex - s.cosh().ln() / C, -u * s.tanh())
    }
}

fn drag(_t: f64, y: &SVector<f64, 2>) -> Result<SVector<f64, 2>, ()> {
    Ok(SVector::<f64, 2>::new(y[1], -G - C * y[1].abs() * y[1]))
}

fn settings(h: f64) -> AdaptiveSettings {
    AdaptiveSettings {
        atol: 3e-13,
        rtol: 3e-13,
        first_step: h,
        max_steps: 100_000,
    }
}

/// Periods of 0.1 s over the apex: every chain (cold, warm, warm with the kink cut) holds the
/// exact solution to 1e-10 per period, and cutting at the kink costs fewer evaluations.
#[test]
fn cutting_steps_at_the_kink_keeps_the_accuracy_and_saves_evaluations() {
    let h = 0.1;
    let run = |mode: u8| {
        let mut warm = WarmStart::<2> {
            kinks: if mode == 2 { 0b10 } else { 0 },
            ..WarmStart::default()
        };
        let mut evaluations = 0;
        let mut worst = 0.0f64;
        for n in 0..20 {
            let t = n as f64 * h;
            let (x, v) = projectile(t);
            // Each period from the exact state: the error is the period's own.
            let y0 = SVector::<f64, 2>::new(x, v);
            let (y, stats) = if mode == 0 {
                dop853(drag, t, &y0, h, &settings(h)).expect("integrates")
            } else {
                warm.end = None; // a new start state: no derivative to reuse
                dop853_warm(drag, t, &y0, h, &settings(h), &mut warm).expect("integrates")
            };
            let (xe, ve) = projectile(t + h);
            worst = worst.max((y[0] - xe).abs().max((y[1] - ve).abs()));
            evaluations += stats.evaluations;
        }
        (worst, evaluations)
    };
    let (cold, cold_n) = run(0);
    let (memory, memory_n) = run(1);
    let (cut, cut_n) = run(2);
    eprintln!(
        "cold {cold:.1e} ({cold_n}), memory {memory:.1e} ({memory_n}), cut {cut:.1e} ({cut_n})"
    );
    for e in [cold, memory, cut] {
        assert!(e < 1e-10, "error per period {e:e}");
    }
    assert!(cut_n < cold_n, "cut {cut_n} vs cold {cold_n} evaluations");
}

/// A chain of warm calls on a smooth problem takes the same steps as cold calls and reuses f at
/// each end point: the results are bit-identical, with the end point's evaluation (stored, and
/// equal to f there) instead of the start's.
#[test]
fn a_warm_chain_reuses_the_end_derivative_exactly() {
    let f = |_t: f64, x: &SVector<f64, 2>| Ok::<_, ()>(SVector::<f64, 2>::new(x[1], -x[0]));
    let h = 0.1;
    let mut cold = SVector::<f64, 2>::new(1.0, 0.0);
    let mut hot = cold;
    let mut warm = WarmStart::<2>::default();
    for n in 0..50 {
        let t = n as f64 * h;
        let (a, sa) = dop853(f, t, &cold, h, &settings(h)).expect("smooth");
        let (b, sb) = dop853_warm(f, t, &hot, h, &settings(h), &mut warm).expect("smooth");
        assert_eq!(a, b, "period {n}");
        // The first call has nothing to reuse and stores its end: one evaluation more.
        assert_eq!(sb.evaluations, sa.evaluations + usize::from(n == 0));
        let (te, xe, ke) = warm.end.expect("stored");
        assert!((te - (t + h)).abs() < 1e-15 && xe == b);
        assert_eq!(ke, f(te, &xe).expect("smooth"));
        cold = a;
        hot = b;
    }
    assert!((cold[0] - 5f64.cos()).abs() < 1e-10);
    // A warm start from somewhere else is ignored: f is evaluated at the new start.
    let elsewhere = SVector::<f64, 2>::new(0.3, 0.1);
    let (a, _) = dop853(f, 5.0, &elsewhere, h, &settings(h)).expect("smooth");
    let (b, _) = dop853_warm(f, 5.0, &elsewhere, h, &settings(h), &mut warm).expect("smooth");
    assert_eq!(a, b);
    // Dormand–Prince takes the same warm start.
    let mut w5 = WarmStart::<2>::default();
    let (c, _) = dormand_prince_warm(
        f,
        0.0,
        &SVector::<f64, 2>::new(1.0, 0.0),
        1.0,
        &settings(0.1),
        &mut w5,
    )
    .expect("smooth");
    assert!((c[0] - 1f64.cos()).abs() < 1e-10 && w5.end.is_some() && w5.step.is_some());
}
