//! The allocators against hand-worked cases and the BlueROV2 Heavy's attainable pure-axis
//! wrenches by an exact LP vertex enumeration written here, the exact allocator against an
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
    // T1 at (0.156, 0.111, 0.085) along (−1, 1, 0)/√2: moment r × d =
    // (r_y d_z − r_z d_y, r_z d_x − r_x d_z, r_x d_y − r_y d_x) = (−0.085, −0.085, 0.156 + 0.111)/√2.
    let t1 = [-s, s, 0.0, -0.085 * s, -0.085 * s, 0.267 * s];
    // T5 at (0.120, 0.218, 0) along +z: r × d = (0.218, −0.120, 0).
    let t5 = [0.0, 0.0, 1.0, 0.218, -0.120, 0.0];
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
    // ArduSub's vertical group (Z, K, M) uses T5–T8 only; the horizontal group (X, Y, N) uses all
    // eight: surge and sway thrust 0.085 m below the origin pitches and rolls the vehicle, which
    // B⁺ cancels with the vertical thrusters.
    assert_eq!(l.group_usage(), (0b1111_0000, 0b1111_1111));
    // B B⁺ = I.
    let bb = b * l.pseudo_inverse();
    assert!((bb - nalgebra::Matrix6::identity()).amax() < 1e-12);
}

/// The largest s with s·sign·e_k = B f for some f in the thrusters' boxes, by exact LP vertex
/// enumeration — independent of every allocator: the set {f in the box, (B f)_j = 0 for j ≠ k} is a
/// polytope in 8 dimensions with 5 equalities, so each vertex has (at least) 3 thrusters at a bound;
/// for every choice of 3 thrusters and bounds the other 5 solve the equalities, and the best
/// feasible (B f)_k·sign is the optimum.
fn pure_axis_limit_lp(layout: &ThrusterLayout, k: usize, sign: f64) -> f64 {
    let b = layout.matrix();
    let (lo, hi) = (layout.lower(), layout.upper());
    let n = b.ncols();
    assert_eq!(n, 8, "the enumeration is written for eight thrusters");
    let others: Vec<usize> = (0..6).filter(|&j| j != k).collect();
    let mut best = f64::NEG_INFINITY;
    for fixed in 0u32..(1 << n) {
        if fixed.count_ones() != 3 {
            continue;
        }
        let free: Vec<usize> = (0..n).filter(|i| fixed & (1 << i) == 0).collect();
        let set: Vec<usize> = (0..n).filter(|i| fixed & (1 << i) != 0).collect();
        for bounds in 0..8u32 {
            let mut f = [0.0; 8];
            for (m, &i) in set.iter().enumerate() {
                f[i] = if bounds & (1 << m) == 0 { lo[i] } else { hi[i] };
            }
            // A f_free = −(the fixed thrusters' contribution) on the five other axes.
            let a = nalgebra::Matrix5::from_fn(|r, c| b[(others[r], free[c])]);
            let rhs = nalgebra::Vector5::from_fn(|r, _| {
                -set.iter().map(|&i| b[(others[r], i)] * f[i]).sum::<f64>()
            });
            let Some(x) = a.lu().solve(&rhs) else {
                continue;
            };
            let inside = free
                .iter()
                .enumerate()
                .all(|(m, &i)| x[m] >= lo[i] - 1e-9 && x[m] <= hi[i] + 1e-9);
            if !inside {
                continue;
            }
            for (m, &i) in free.iter().enumerate() {
                f[i] = x[m];
            }
            let value = sign * (0..n).map(|i| b[(k, i)] * f[i]).sum::<f64>();
            best = best.max(value);
        }
    }
    best
}

#[test]
fn pure_axis_limits_match_an_exact_lp_vertex_enumeration() {
    // The exact allocator's attainable pure-axis wrench (bisection) against the LP optimum, for the
    // three limit sets; and the hand values where the geometry gives them in closed form.
    for model in [
        ThrustModel::T200 { volts: 16.0 },
        ThrustModel::T200 { volts: 12.0 },
        ThrustModel::VonBenzon,
    ] {
        let l = heavy(model);
        for k in 0..6 {
            for sign in [1.0, -1.0] {
                let lp = pure_axis_limit_lp(&l, k, sign);
                let bisect = pure_axis_limit(&l, k, sign);
                assert!(
                    lp > 0.0 && (lp - bisect).abs() < 1e-6 * lp.max(1.0),
                    "{model:?}, axis {k}, sign {sign}: exact allocator {bisect:.6}, LP {lp:.6}"
                );
            }
        }
    }
    // Surge at 16 V: T1, T2 in reverse (39.9 N), T3, T4 forward (51.5 N), X = (2·39.9 + 2·51.5)/√2
    // = 129.26 N with a symmetric frame; their pitch moment 0.085 X is cancelled by the vertical
    // thrusters within their limits, and the 1 mm asymmetry of Table A1's arms costs a little yaw
    // balance: the optimum is just below.
    let l = heavy(ThrustModel::T200 { volts: 16.0 });
    let x = pure_axis_limit_lp(&l, 0, 1.0);
    let symmetric = 182.8 / 2f64.sqrt();
    assert!(x <= symmetric && symmetric - x < 0.2, "surge {x}");
    // Heave: all four vertical thrusters forward, +4·51.5 N, down −4·39.9 N, less the little that
    // balances the pitch of the 0.120 / 0.121 m arms (the horizontal thrusters cannot pitch
    // without surging).
    let (up, down) = (
        pure_axis_limit_lp(&l, 2, 1.0),
        pure_axis_limit_lp(&l, 2, -1.0),
    );
    assert!(up <= 206.0 && up > 205.0, "heave up {up}");
    assert!(down <= 159.6 && down > 158.8, "heave down {down}");
    // Yaw: T1, T4 forward and T2, T3 reverse, each on its arm (r_x d_y − r_y d_x).
    let arm = |i: usize| {
        let c = l.matrix().column(i).into_owned();
        c[5].abs()
    };
    let n = 51.5 * (arm(0) + arm(3)) + 39.9 * (arm(1) + arm(2));
    assert!((pure_axis_limit_lp(&l, 5, 1.0) - n).abs() < 1e-6, "yaw {n}");
    // Under the ±30.6 N preset surge falls to 4·30.6/√2 ≈ 86.5 N.
    let vb = heavy(ThrustModel::VonBenzon);
    let x = pure_axis_limit_lp(&vb, 0, 1.0);
    assert!((x - 86.5).abs() < 0.5, "von Benzon surge {x}");
}

#[test]
fn pseudo_inverse_clamp_hand_case_surge_beyond_reach() {
    // B⁺ for pure surge: the horizontal thrusters at ≈ ∓70.7 N (4a/√2 = 200), the vertical ones
    // cancelling the 0.085 m pitch arm. Clamped: T1, T2 reverse to −39.9, T3, T4 forward to 51.5;
    // the vertical thrusters keep their B⁺ values (inside the box), and the achieved wrench is
    // B f of the clamped thrusts.
    let l = heavy(ThrustModel::T200 { volts: 16.0 });
    let tau = axis(0, 200.0);
    let a = PseudoInverseClamp.allocate(&l, &tau);
    let plus = l.pseudo_inverse() * tau;
    let f = [-39.9, -39.9, 51.5, 51.5];
    for (i, fi) in f.iter().enumerate() {
        assert!(
            (plus[i].abs() - 70.7).abs() < 0.2,
            "B⁺ T{}: {}",
            i + 1,
            plus[i]
        );
        assert!(
            (a.thrust[i] - fi).abs() < 1e-9,
            "T{}: {}",
            i + 1,
            a.thrust[i]
        );
    }
    for i in 4..8 {
        assert!(
            plus[i].abs() > 1.0 && plus[i].abs() < 39.9,
            "T{}: {}",
            i + 1,
            plus[i]
        );
        assert!((a.thrust[i] - plus[i]).abs() < 1e-9, "T{}", i + 1);
    }
    let b = l.matrix();
    let wrench = b * a.thrust;
    assert!((a.achieved - wrench).amax() < 1e-9);
    assert!(
        (a.achieved[0] - 182.8 / 2f64.sqrt()).abs() < 0.2,
        "{}",
        a.achieved[0]
    );
    assert_eq!(a.at_limit, 0b1111);
}

#[test]
fn group_scaling_hand_case_keeps_the_direction_of_each_group() {
    let l = heavy(ThrustModel::T200 { volts: 16.0 });
    // Surge 200 N: the horizontal group (B⁺ of X, Y, N: T1–T4 and the vertical thrusters'
    // pitch cancellation) has its largest ratio on T1, T2 in reverse (≈ 70.7/39.9), so the whole
    // group scales by it: X = 200 · 39.9/|f⁺₁|. Heave 100 N (≈ 25 N each, within the box) is
    // untouched, and the vertical thrusters carry both groups' parts.
    let tau = Vector6::new(200.0, 0.0, 100.0, 0.0, 0.0, 0.0);
    let a = GroupScaling.allocate(&l, &tau);
    let h = l.pseudo_inverse() * axis(0, 200.0);
    let ratio = (0..8)
        .map(|i| {
            let limit = if h[i] < 0.0 { 39.9 } else { 51.5 };
            h[i].abs() / limit
        })
        .fold(0.0, f64::max);
    assert!(
        (ratio - h[0].abs().max(h[1].abs()) / 39.9).abs() < 1e-12,
        "T1 or T2 in reverse sets the ratio: {h:?}"
    );
    assert!(
        (a.achieved[0] - 200.0 / ratio).abs() < 1e-9,
        "{}",
        a.achieved[0]
    );
    assert!((a.achieved[2] - 100.0).abs() < 1e-9);
    let v = l.pseudo_inverse() * axis(2, 100.0);
    for i in 4..8 {
        assert!((v[i] - 25.0).abs() < 0.1, "T{}: {}", i + 1, v[i]);
        assert!(
            (a.thrust[i] - (v[i] + h[i] / ratio)).abs() < 1e-9,
            "T{}",
            i + 1
        );
    }
    // On a limit: the one that set the ratio, at −39.9 N (T2: its arm is 1 mm shorter than T1's);
    // the others of the group are inside their boxes.
    let setter = if h[1].abs() > h[0].abs() { 1 } else { 0 };
    assert!((a.thrust[setter] + 39.9).abs() < 1e-9);
    assert_eq!(a.at_limit, 1 << setter);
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

/// A vectored frame whose horizontal thrusters lie in the plane of the origin (the Gazebo model's
/// BlueROV2 Heavy poses, `bluerov2_gz`): ArduSub's two groups then use disjoint thrusters and the
/// group scaling takes its one-product path — the hand case of the published frame, exactly.
#[test]
fn group_scaling_on_a_frame_with_disjoint_groups_scales_each_group_alone() {
    const S: f64 = 0.707;
    let model = ThrustModel::T200 { volts: 16.0 };
    let poses: [([f64; 3], [f64; 3]); 8] = [
        ([0.140, 0.092, 0.0], [-S, S, 0.0]),
        ([0.140, -0.092, 0.0], [-S, -S, 0.0]),
        ([-0.150, 0.092, 0.0], [S, S, 0.0]),
        ([-0.150, -0.092, 0.0], [S, -S, 0.0]),
        ([0.118, 0.215, -0.064], [0.0, 0.0, 1.0]),
        ([0.118, -0.215, -0.064], [0.0, 0.0, 1.0]),
        ([-0.118, 0.215, -0.064], [0.0, 0.0, 1.0]),
        ([-0.118, -0.215, -0.064], [0.0, 0.0, 1.0]),
    ];
    let specs: Vec<ThrusterSpec> = poses
        .iter()
        .map(|(r, d)| ThrusterSpec::new(*r, *d, model))
        .collect();
    let l = ThrusterLayout::new(&specs).expect("valid");
    assert_eq!(l.group_usage(), (0b1111_0000, 0b0000_1111));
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
    assert_eq!(a.at_limit, 0b0011);
    // The wrench it reports is the one its thrusts produce.
    let b = l.matrix();
    assert!((b * a.thrust - a.achieved).amax() < 1e-9);
}
