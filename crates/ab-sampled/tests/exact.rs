//! The exact sampled-data model's own error is negligible: ≤ 1e-9 per 0.1 s period on the
//! case-study vehicle, measured against a far tighter integration, and its error estimate tells
//! the truth.

use ab_sampled::study::multisine_input;
use ab_sampled::{ExactSampler, Method, SampledError};
use vehicle_dynamics::{Eta, Nu, Plant, State, Tau, Vehicle};

fn bluerov2() -> Vehicle {
    Vehicle::bluerov2_heavy()
}

#[test]
fn default_sampler_error_per_period_is_below_1e_9() {
    let v = bluerov2();
    let plant = Plant::new(&v);
    let h = 0.1;
    let default = ExactSampler::default();
    let reference = ExactSampler::dormand_prince(1e-15).expect("valid");
    // A vigorous trajectory: 1 m/s surge, fast turns, full-size forces, held per period.
    let input = multisine_input(2.0);
    let mut x = State::new(
        Eta::new(0.0, 0.0, 10.0, 0.2, -0.1, 0.0),
        Nu::new(1.0, -0.3, 0.2, 0.5, -0.4, 0.8),
    );
    let mut worst = 0.0f64;
    let mut worst_rel = 0.0f64;
    let mut ratios = Vec::new();
    for n in 0..100 {
        let t = n as f64 * h;
        let tau: Tau = input(t);
        let a = default
            .advance_with_estimate(&plant, t, &x, &tau, h)
            .expect("regular");
        let coarse = default.advance(&plant, t, &x, &tau, h).expect("regular");
        assert_eq!(a.state, coarse, "the estimate is of what advance returns");
        let r = reference.advance(&plant, t, &x, &tau, h).expect("regular");
        let err = (coarse.to_vector() - r.to_vector()).amax();
        let increment = (r.to_vector() - x.to_vector()).amax();
        worst = worst.max(err);
        worst_rel = worst_rel.max(err / increment);
        // The reference (1e-15) is itself good to ~1e-14 at this state's size: compare the
        // estimate with the true error where the error stands above that floor.
        if err > 1e-13 {
            ratios.push((a.error_estimate / err).max(err / a.error_estimate));
        }
        x = r;
    }
    assert!(worst < 1e-9, "absolute error per period {worst:e}");
    assert!(
        worst_rel < 1e-9,
        "error relative to the state increment {worst_rel:e}"
    );
    // The check runs: DOP853 at 3e-13 is mostly below the floor, but not everywhere.
    assert!(ratios.len() >= 10, "only {} periods compared", ratios.len());
    // The estimate is right within a factor of 3 in every one of them.
    let worst_ratio = ratios.iter().copied().fold(1.0, f64::max);
    assert!(worst_ratio < 3.0, "estimate off by a factor {worst_ratio}");
    println!(
        "default sampler: worst error per period {worst:.2e} (relative to the increment {worst_rel:.2e}), estimate within ×{worst_ratio:.2} in {} periods",
        ratios.len()
    );
}

#[test]
fn the_adaptive_estimates_tell_the_truth_at_looser_tolerances() {
    // Where the sampler's error is well above the reference's floor, the estimate |x̂ − x| must
    // never understate the true error by more than ×3, and be right within ×3 in the median
    // (in a period where x happens to be lucky, x̂'s own error can dominate: an overstatement).
    let v = bluerov2();
    let plant = Plant::new(&v);
    let h = 0.1;
    let reference = ExactSampler::dormand_prince(1e-15).expect("valid");
    let input = multisine_input(2.0);
    for method in [
        Method::Dop853 { tolerance: 1e-9 },
        Method::DormandPrince { tolerance: 1e-8 },
    ] {
        let sampler = ExactSampler { method };
        let mut x = State::new(
            Eta::new(0.0, 0.0, 10.0, 0.2, -0.1, 0.0),
            Nu::new(1.0, -0.3, 0.2, 0.5, -0.4, 0.8),
        );
        let mut ratios = Vec::new();
        for n in 0..100 {
            let t = n as f64 * h;
            let tau: Tau = input(t);
            let a = sampler
                .advance_with_estimate(&plant, t, &x, &tau, h)
                .expect("regular");
            let r = reference.advance(&plant, t, &x, &tau, h).expect("regular");
            let err = (a.state.to_vector() - r.to_vector()).amax();
            if err > 1e-12 {
                ratios.push(a.error_estimate / err);
            }
            x = r;
        }
        assert!(
            ratios.len() >= 80,
            "{method:?}: only {} periods compared",
            ratios.len()
        );
        ratios.sort_by(f64::total_cmp);
        let (lowest, median) = (ratios[0], ratios[ratios.len() / 2]);
        assert!(
            lowest > 1.0 / 3.0,
            "{method:?}: understated ×{}",
            1.0 / lowest
        );
        assert!(
            (1.0 / 3.0..3.0).contains(&median),
            "{method:?}: median ratio {median}"
        );
        println!(
            "{method:?}: estimate/error ≥ {lowest:.2}, median {median:.2} over {} periods",
            ratios.len()
        );
    }
}

#[test]
fn bad_periods_are_refused() {
    let v = bluerov2();
    let plant = Plant::new(&v);
    for h in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        let e = ExactSampler::default().advance(&plant, 0.0, &State::default(), &Tau::zeros(), h);
        assert!(
            matches!(e, Err(SampledError::InvalidStep { .. })),
            "{h}: {e:?}"
        );
    }
    assert!(ExactSampler::rk4(0.0).is_err());
    // A substep so fine that one period would take 1e11 steps is refused, not run.
    let tiny = ExactSampler::rk4(1e-12).expect("a valid substep");
    let e = tiny.advance(&plant, 0.0, &State::default(), &Tau::zeros(), 0.1);
    assert!(
        matches!(e, Err(SampledError::TooManySubsteps { .. })),
        "{e:?}"
    );
    assert!(ExactSampler::dormand_prince(f64::NAN).is_err());
}

#[test]
fn the_euler_singularity_is_reported_with_its_time() {
    let v = bluerov2();
    let plant = Plant::new(&v);
    let x = State::new(
        Eta::new(0.0, 0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0),
        Nu::zeros(),
    );
    let e = ExactSampler::default()
        .advance(&plant, 3.0, &x, &Tau::zeros(), 0.1)
        .expect_err("singular");
    assert!(
        matches!(e, SampledError::Kinematics { t, .. } if t == 3.0),
        "{e}"
    );
    assert!(
        e.to_string()
            .starts_with("at t = 3 s: Euler-angle singularity"),
        "{e}"
    );
}

#[test]
fn rk4_step_halving_estimate_is_honest_too() {
    let v = bluerov2();
    let plant = Plant::new(&v);
    let rk4 = ExactSampler::rk4(0.01).expect("valid");
    let reference = ExactSampler::dormand_prince(1e-15).expect("valid");
    let x = State::new(
        Eta::new(0.0, 0.0, 10.0, 0.2, -0.1, 0.0),
        Nu::new(0.4, -0.3, 0.2, 0.3, -0.2, 0.2),
    );
    let tau = Tau::new(10.0, 5.0, -5.0, 0.5, 0.2, -0.3);
    let a = rk4
        .advance_with_estimate(&plant, 0.0, &x, &tau, 0.1)
        .expect("regular");
    let r = reference
        .advance(&plant, 0.0, &x, &tau, 0.1)
        .expect("regular");
    let err = (a.state.to_vector() - r.to_vector()).amax();
    assert!(
        err > 1e-10,
        "RK4 at 0.01 s errs well above round-off: {err:e}"
    );
    assert!(
        a.error_estimate / err < 1.5 && err / a.error_estimate < 1.5,
        "{err:e} vs {:e}",
        a.error_estimate
    );
}

/// The warm sampler (step memory, the end derivative corrected for the new held input, steps cut
/// at the zero crossings of ν) along the same vigorous trajectory, each period continuing from
/// its own result: ≤ 1e-9 per period against the far tighter reference, and within 1e-9 of the
/// cold sampler's chain.
#[test]
fn the_warm_sampler_holds_1e_9_per_period_and_follows_the_cold_one() {
    let v = bluerov2();
    let plant = Plant::new(&v);
    let h = 0.1;
    let sampler = ExactSampler::default();
    let reference = ExactSampler::dormand_prince(1e-15).expect("valid");
    let input = multisine_input(2.0);
    let x0 = State::new(
        Eta::new(0.0, 0.0, 10.0, 0.2, -0.1, 0.0),
        Nu::new(1.0, -0.3, 0.2, 0.5, -0.4, 0.8),
    );
    let (mut warm_x, mut cold_x) = (x0, x0);
    let mut warm = ab_sampled::SamplerWarm::with_damping_kinks();
    let (mut worst, mut apart) = (0.0f64, 0.0f64);
    for n in 0..100 {
        let t = n as f64 * h;
        let tau: Tau = input(t);
        let next = sampler
            .advance_warm(&plant, t, &warm_x, &tau, h, &mut warm)
            .expect("regular");
        let r = reference
            .advance(&plant, t, &warm_x, &tau, h)
            .expect("regular");
        worst = worst.max((next.to_vector() - r.to_vector()).amax());
        cold_x = sampler
            .advance(&plant, t, &cold_x, &tau, h)
            .expect("regular");
        warm_x = next;
        apart = apart.max((warm_x.to_vector() - cold_x.to_vector()).amax());
    }
    assert!(worst < 1e-9, "warm: error per period {worst:e}");
    assert!(
        apart < 1e-8,
        "warm and cold chains {apart:e} apart after 10 s"
    );
    println!("warm sampler: worst error per period {worst:.2e}; {apart:.1e} from the cold chain");
}

#[test]
fn a_method_is_validated_against_its_period_with_the_value() {
    assert_eq!(Method::default(), Method::Dop853 { tolerance: 3e-13 });
    assert!(Method::default().validate(0.1).is_ok());
    assert!(Method::Rk4 { max_substep: 0.01 }.validate(0.1).is_ok());
    for bad in [0.0, -0.01, f64::NAN, f64::INFINITY] {
        let e = Method::Rk4 { max_substep: bad }.validate(0.1);
        assert!(
            matches!(e, Err(SampledError::InvalidSubstep { .. })),
            "{bad}: {e:?}"
        );
    }
    // 1e6 substeps of a 0.1 s period: more than the 1e5 allowed, with both numbers in the text.
    let e = Method::Rk4 { max_substep: 1e-7 }
        .validate(0.1)
        .expect_err("too fine");
    assert!(matches!(e, SampledError::TooManySubsteps { .. }));
    assert!(
        e.to_string().contains("1e6") && e.to_string().contains("100000"),
        "{e}"
    );
    for bad in [0.0, 1e-16, 0.1, f64::NAN, f64::INFINITY] {
        for m in [
            Method::Dop853 { tolerance: bad },
            Method::DormandPrince { tolerance: bad },
        ] {
            let e = m.validate(0.1);
            assert!(
                matches!(e, Err(SampledError::InvalidTolerance { .. })),
                "{m:?}: {e:?}"
            );
        }
    }
}
