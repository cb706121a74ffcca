//! The allocators against hand-worked cases and the published BlueROV2 Heavy wrench limits
//! (`../shared/vehicles.md` §4, an exact LP vertex enumeration), the exact allocator against an
//! independent projected-gradient solution, and bad layouts refused with field and value.

use proptest::prelude::*;
use thruster_allocation::{
    Allocator, BoxLeastSquares, GroupScaling, PseudoInverseClamp, ThrustModel, ThrusterLayout,
    ThrusterSpec, Thrusts, bluerov2_heavy,
};
use vehicle_kinematics::Vector6;

fn heavy(model: ThrustModel) -> ThrusterLayout {
    ThrusterLayout::new(&bluerov2_heavy(model)).expect("the BlueROV2 Heavy layout is valid")
}

fn axis(k: usize, s: f64) -> Vector6 {
    let mut t = Vector6::zeros();
    t[k] = s;
    t
}

/// The largest s ≥ 0 with s·sign·e_k attainable exactly, by bisection on the exact allocator.
fn pure_axis_limit(layout: &ThrusterLayout, k: usize, sign: f64) -> f64 {
    let a = BoxLeastSquares::default();
    let (mut lo, mut hi) = (0.0, 1000.0);
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        let t = axis(k, sign * mid);
        if (a.allocate(layout, &t).achieved - t).norm() < 1e-7 * mid.max(1.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

#[test]
fn allocation_matrix_matches_the_hand_computed_columns() {
    let l = heavy(ThrustModel::T200 { volts: 16.0 });
    let b = l.matrix();
    let s = 1.0 / 2f64.sqrt();
    // T1 at (0.140, 0.092, 0) along (−1, 1, 0)/√2: moment r × d = (0, 0, (0.140 + 0.092)/√2).
    let t1 = [-s, s, 0.0, 0.0, 0.0, 0.232 * s];
    // T5 at (0.118, 0.215, −0.064) along +z: r × d = (0.215, −0.118, 0).
    let t5 = [0.0, 0.0, 1.0, 0.215, -0.118, 0.0];
    for k in 0..6 {
        assert!(
            (b[(k, 0)] - t1[k]).abs() < 1e-12,
            "T1 row {k}: {}",
            b[(k, 0)]
        );
        assert!(
            (b[(k, 4)] - t5[k]).abs() < 1e-12,
            "T5 row {k}: {}",
            b[(k, 4)]
        );
    }
    // ArduSub's groups use disjoint thrusters: T5–T8 vertical, T1–T4 horizontal.
    assert_eq!(l.group_usage(), (0b1111_0000, 0b0000_1111));
    // B B⁺ = I.
    let bb = b * l.pseudo_inverse();
    assert!((bb - nalgebra::Matrix6::identity()).amax() < 1e-12);
}

#[test]
fn pure_axis_limits_match_the_published_lp_at_16_and_12_volts() {
    // vehicles.md §4 (rounded there to the unit, M and 12 V K/M/N to 0.5).
    type Published = [(f64, f64); 6];
    let cases: [(f64, Published, f64); 2] = [
        (
            16.0,
            [
                (129.0, 129.0),
                (127.0, 127.0),
                (206.0, 160.0),
                (34.0, 34.0),
                (19.0, 19.0),
                (31.0, 31.0),
            ],
            1.0,
        ),
        (
            12.0,
            [
                (92.0, 92.0),
                (90.0, 90.0),
                (146.0, 115.0),
                (25.0, 25.0),
                (13.5, 13.5),
                (22.0, 22.0),
            ],
            1.0,
        ),
    ];
    for (volts, expected, tol) in cases {
        let l = heavy(ThrustModel::T200 { volts });
        for (k, (plus, minus)) in expected.iter().enumerate() {
            let p = pure_axis_limit(&l, k, 1.0);
            let m = pure_axis_limit(&l, k, -1.0);
            assert!(
                (p - plus).abs() <= tol && (m - minus).abs() <= tol,
                "{volts} V, axis {k}: +{p:.2} / −{m:.2}, published +{plus} / −{minus}"
            );
        }
    }
    // Under the ±30.6 N preset surge falls to ≈ ±86.5 N.
    let vb = heavy(ThrustModel::VonBenzon);
    let x = pure_axis_limit(&vb, 0, 1.0);
    assert!((x - 86.5).abs() < 0.5, "von Benzon surge {x}");
}

#[test]
fn pseudo_inverse_clamp_hand_case_surge_beyond_reach() {
    // B⁺ for pure surge: f = (−a, −a, a, a, 0, 0, 0, 0) with 4a/√2 = 200 → a = 70.7 N. Clamped:
    // T1, T2 reverse to −39.9, T3, T4 forward to 51.5: X = (2·39.9 + 2·51.5)/√2 = 129.2 N, and by
    // the frame's symmetry Y = 0; N = 0 within the small asymmetry of the arms.
    let l = heavy(ThrustModel::T200 { volts: 16.0 });
    let a = PseudoInverseClamp.allocate(&l, &axis(0, 200.0));
    let f = [-39.9, -39.9, 51.5, 51.5, 0.0, 0.0, 0.0, 0.0];
    for (i, fi) in f.iter().enumerate() {
        assert!(
            (a.thrust[i] - fi).abs() < 1e-9,
            "T{}: {}",
            i + 1,
            a.thrust[i]
        );
    }
    assert!(
        (a.achieved[0] - 182.8 / 2f64.sqrt()).abs() < 0.05,
        "{}",
        a.achieved[0]
    );
    assert!(a.achieved[1].abs() < 1e-9 && a.achieved[2].abs() < 1e-12);
    assert_eq!(a.at_limit, 0b1111);
}

#[test]
fn group_scaling_hand_case_keeps_the_direction_of_each_group() {
    let l = heavy(ThrustModel::T200 { volts: 16.0 });
    // Surge 200 N: the horizontal group's largest ratio is 70.7/39.9 (T1, T2 in reverse), so all
    // four horizontal thrusters scale to ±39.9 N: X = 4·39.9/√2 = 112.9 N. Heave 100 N (25 N
    // each, within the box) is untouched.
    let a = GroupScaling.allocate(&l, &Vector6::new(200.0, 0.0, 100.0, 0.0, 0.0, 0.0));
    assert!(
        (a.achieved[0] - 4.0 * 39.9 / 2f64.sqrt()).abs() < 0.05,
        "{}",
        a.achieved[0]
    );
    assert!((a.achieved[2] - 100.0).abs() < 1e-9);
    for i in 4..8 {
        assert!((a.thrust[i] - 25.0).abs() < 1e-9);
    }
    // On a limit: T1 and T2 at −39.9 N (reverse); T3 and T4 at +39.9 N are below their 51.5 N.
    assert_eq!(a.at_limit, 0b0011);
    // A saturating horizontal command in X and N: the achieved (X, Y, N) is parallel to it.
    let t = Vector6::new(150.0, 0.0, 0.0, 0.0, 0.0, 25.0);
    let a = GroupScaling.allocate(&l, &t);
    let ratio = a.achieved[0] / t[0];
    assert!(ratio < 1.0 && (a.achieved[5] / t[5] - ratio).abs() < 1e-9);
    assert!(a.achieved[1].abs() < 1e-9);
}

fn objective(l: &ThrusterLayout, f: &Thrusts, t: &Vector6) -> f64 {
    (l.wrench(f) - t).norm_squared()
}

/// argmin ‖Bf − τ‖² over the box by projected gradient (step 1/L), many iterations: slow but
/// independent of the active-set code.
fn projected_gradient(l: &ThrusterLayout, t: &Vector6) -> Thrusts {
    let b = l.matrix();
    let step = 1.0 / l.gram().symmetric_eigenvalues().max();
    let mut f = Thrusts::zeros();
    for _ in 0..200_000 {
        let g = b.transpose() * (b * f - t);
        f = l.clamp(&(f - step * g)).0;
    }
    f
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn exact_allocator_reaches_the_projected_gradient_optimum_and_beats_the_others(
        x in -250.0..250.0f64, y in -250.0..250.0f64, z in -300.0..300.0f64,
        k in -60.0..60.0f64, m in -40.0..40.0f64, n in -60.0..60.0f64,
    ) {
        let l = heavy(ThrustModel::T200 { volts: 16.0 });
        let t = Vector6::new(x, y, z, k, m, n);
        let exact = BoxLeastSquares::default().allocate(&l, &t);
        for i in 0..8 {
            prop_assert!(exact.thrust[i] >= l.lower()[i] && exact.thrust[i] <= l.upper()[i]);
        }
        let e = objective(&l, &exact.thrust, &t);
        let pg = objective(&l, &projected_gradient(&l, &t), &t);
        prop_assert!(e <= pg + 1e-6 * (1.0 + pg), "active set {e}, projected gradient {pg}");
        for other in [PseudoInverseClamp.allocate(&l, &t), GroupScaling.allocate(&l, &t)] {
            prop_assert!(e <= objective(&l, &other.thrust, &t) + 1e-9);
        }
    }

    #[test]
    fn attainable_wrenches_are_given_exactly_by_every_allocator(
        x in -60.0..60.0f64, y in -60.0..60.0f64, z in -70.0..70.0f64,
        k in -8.0..8.0f64, m in -4.0..4.0f64, n in -7.0..7.0f64,
    ) {
        // Small enough for B⁺τ to be inside the box: then all three return B⁺τ.
        let l = heavy(ThrustModel::T200 { volts: 16.0 });
        let t = Vector6::new(x, y, z, k, m, n);
        let f = l.pseudo_inverse() * t;
        prop_assume!(l.clamp(&f).1 == 0);
        for a in [PseudoInverseClamp.allocate(&l, &t), GroupScaling.allocate(&l, &t),
                  BoxLeastSquares::default().allocate(&l, &t)] {
            prop_assert!((a.achieved - t).amax() < 1e-9, "{:?}", a.achieved - t);
        }
    }
}

fn spec(position: [f64; 3], direction: [f64; 3], model: ThrustModel) -> ThrusterSpec {
    ThrusterSpec::new(position, direction, model)
}

#[test]
fn a_spec_built_by_its_constructor_has_what_it_was_given() {
    let t200 = ThrustModel::T200 { volts: 16.0 };
    let s = ThrusterSpec::new([0.1, 0.2, 0.3], [0.0, 0.0, 1.0], t200)
        .with_lag(0.05)
        .with_deadband(0.3);
    assert_eq!(
        (s.position, s.direction, s.model, s.lag, s.deadband),
        ([0.1, 0.2, 0.3], [0.0, 0.0, 1.0], t200, 0.05, 0.3)
    );
    let plain = ThrusterSpec::new([0.0; 3], [1.0, 0.0, 0.0], t200);
    assert_eq!((plain.lag, plain.deadband), (0.0, 0.0));
}

#[test]
fn bad_layouts_are_refused_with_the_field_and_the_value() {
    let t200 = ThrustModel::T200 { volts: 16.0 };
    let check = |specs: Vec<ThrusterSpec>, field: &str, text: &str| {
        let e = ThrusterLayout::new(&specs).expect_err("must be refused");
        assert_eq!(e.field, field, "{e}");
        assert!(e.to_string().contains(text), "{e}");
    };
    let mut s = bluerov2_heavy(t200);
    s[3].direction = [0.0, 0.0, 0.0];
    check(s, "thrusters[3].direction", "zero length: [0.0, 0.0, 0.0]");
    let mut s = bluerov2_heavy(t200);
    s[2].position[1] = f64::NAN;
    check(s, "thrusters[2].position", "non-finite entry NaN");
    let mut s = bluerov2_heavy(t200);
    s[5].model = ThrustModel::Limits {
        forward: 0.0,
        reverse: 30.0,
    };
    check(s, "thrusters[5].model", "`forward` must be > 0 N");
    let mut s = bluerov2_heavy(t200);
    s[0].model = ThrustModel::Limits {
        forward: -5.0,
        reverse: 30.0,
    };
    check(s, "thrusters[0].model", "got -5");
    let mut s = bluerov2_heavy(t200);
    s[1].model = ThrustModel::T200 { volts: 24.0 };
    check(s, "thrusters[1].model", "`volts` = 24 is outside");
    let mut s = bluerov2_heavy(t200);
    s[6].lag = -0.1;
    check(s, "thrusters[6].lag", "got -0.1");
    // Only the four horizontal thrusters: no Z, K or M: rank 3.
    check(
        bluerov2_heavy(t200).into_iter().take(4).collect(),
        "thrusters",
        "rank < 6",
    );
    // Eight vertical thrusters in a line: no surge, sway or yaw.
    check(
        (0..8)
            .map(|i| spec([0.1 * f64::from(i), 0.0, 0.0], [0.0, 0.0, 1.0], t200))
            .collect(),
        "thrusters",
        "rank < 6",
    );
    check(Vec::new(), "thrusters", "got 0");
}
