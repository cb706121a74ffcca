//! The thruster mode against hand-worked cases and the published pure-axis limits of
//! the Heavy's published pure-axis limits (an exact LP vertex enumeration done apart from this
//! code: X ±129 N, Z +206 N at 16 V; X ±92 N at 12 V).

use ardusub_link::mixer::MixerError;
use ardusub_link::rc::{NEUTRAL, NO_CHANGE, RELEASE_ABOVE_8};
use ardusub_link::thrusters::{FIRST_CHANNEL_DEFAULT, ThrusterMap};
use thruster_allocation::{
    AllocatorKind, ThrustModel, ThrusterLayout, bluerov2_heavy, t200_thrust,
};
use vehicle_kinematics::Vector6;

fn map(volts: f64) -> ThrusterMap {
    ThrusterMap::bluerov2_heavy(
        volts,
        AllocatorKind::BoxLeastSquares,
        FIRST_CHANNEL_DEFAULT,
        [false; 8],
    )
    .expect("valid")
}

/// The wrench of eight pulses, computed here from the curve and the geometry (a pulse above
/// 1500 µs pushes along dᵢ, or against it on a reversed motor).
fn wrench_of(pulses: &[u16; 8], volts: f64, reversed: [bool; 8]) -> Vector6 {
    let layout = ThrusterLayout::new(&bluerov2_heavy(ThrustModel::T200 { volts })).expect("layout");
    let mut f = thruster_allocation::Thrusts::zeros();
    for i in 0..8 {
        let s = if reversed[i] { -1.0 } else { 1.0 };
        f[i] = s * t200_thrust(f64::from(pulses[i]), volts).expect("in range");
    }
    layout.wrench(&f)
}

#[test]
fn an_attainable_wrench_is_met_to_the_pulses_rounding() {
    let m = map(16.0);
    for tau in [
        Vector6::new(60.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        Vector6::new(0.0, -40.0, 0.0, 0.0, 0.0, 0.0),
        Vector6::new(0.0, 0.0, 30.0, 0.0, 0.0, 0.0),
        Vector6::new(10.0, 5.0, -8.0, 1.0, -0.5, 2.0),
    ] {
        let c = m.command(&tau);
        assert_eq!(c.limited, 0, "{tau}");
        let w = wrench_of(&c.pulses, 16.0, [false; 8]);
        // One µs of pulse is at most ≈ 0.2 N of one thruster near full thrust.
        assert!((w - tau).rows(0, 3).amax() < 0.5, "{tau}: {w}");
        assert!((w - tau).rows(3, 3).amax() < 0.1, "{tau}: {w}");
        assert!(
            (c.achieved - w).amax() < 1e-9,
            "the map reports what its pulses give"
        );
    }
    // Pure surge ahead: the rear pair (T3, T4: d_x > 0) forward, the front pair in reverse.
    let c = m.command(&Vector6::new(60.0, 0.0, 0.0, 0.0, 0.0, 0.0));
    assert!(c.pulses[2] > 1500 && c.pulses[3] > 1500, "{:?}", c.pulses);
    assert!(c.pulses[0] < 1500 && c.pulses[1] < 1500, "{:?}", c.pulses);
    // ≈ 60/(4·0.707) = 21.2 N each; reverse needs the longer pulse (the weaker side).
    assert!(
        (1500 - c.pulses[0]) > (c.pulses[2] - 1500),
        "{:?}",
        c.pulses
    );
}

#[test]
fn full_surge_meets_the_published_pure_axis_limits_at_16_and_12_volts() {
    // the BlueROV2 Heavy layout: X ±129 N at 16 V, ±92 N at 12 V (the four horizontal T200s at their
    // limits, forward on two and reverse on two).
    let mut m = map(16.0);
    let c = m.command(&Vector6::new(500.0, 0.0, 0.0, 0.0, 0.0, 0.0));
    assert_eq!(c.limited, 4);
    assert!((c.achieved[0] - 129.0).abs() < 0.5, "{}", c.achieved);
    assert_eq!(
        [c.pulses[0], c.pulses[1], c.pulses[2], c.pulses[3]],
        [1100, 1100, 1900, 1900]
    );
    assert!(m.set_volts(12.0).expect("in range"));
    assert_eq!(m.volts(), 12.0);
    let c = m.command(&Vector6::new(500.0, 0.0, 0.0, 0.0, 0.0, 0.0));
    assert!((c.achieved[0] - 92.0).abs() < 0.5, "{}", c.achieved);
    // Heave down (+Z) at 16 V: +206 N (the four verticals forward).
    let m = map(16.0);
    let c = m.command(&Vector6::new(0.0, 0.0, 400.0, 0.0, 0.0, 0.0));
    assert!((c.achieved[2] - 206.0).abs() < 0.5, "{}", c.achieved);
}

#[test]
fn a_reversed_motor_gets_the_pulse_of_the_opposite_thrust_and_the_same_wrench() {
    let tau = Vector6::new(40.0, 10.0, 0.0, 0.0, 0.0, 1.0);
    let mut reversed = [false; 8];
    reversed[2] = true;
    let plain = map(16.0).command(&tau);
    let r = ThrusterMap::bluerov2_heavy(16.0, AllocatorKind::BoxLeastSquares, 9, reversed)
        .expect("valid");
    let c = r.command(&tau);
    // T3 pushes along d₃ (forward) with a pulse below 1500 µs, on its weaker side: further out.
    assert!(
        plain.pulses[2] > 1500 && c.pulses[2] < 1500,
        "{:?} {:?}",
        plain.pulses,
        c.pulses
    );
    assert!(1500 - c.pulses[2] > plain.pulses[2] - 1500);
    let w = wrench_of(&c.pulses, 16.0, reversed);
    assert!((w - tau).amax() < 0.5, "{w}");
    // Its limit along d₃ is now the T200's reverse thrust: full surge is weaker.
    let full = r.command(&Vector6::new(500.0, 0.0, 0.0, 0.0, 0.0, 0.0));
    assert!(full.achieved[0] < 129.0 - 2.0, "{}", full.achieved);
}

#[test]
fn the_channels_are_the_passthrough_ones_and_neutral_and_release_are_theirs() {
    let m = map(16.0);
    let pulses = [1501, 1502, 1503, 1504, 1505, 1506, 1507, 1508];
    let ch = m.channels(&pulses);
    assert_eq!(&ch[..8], &[NO_CHANGE; 8]);
    assert_eq!(&ch[8..16], &pulses);
    assert_eq!(&ch[16..], &[NO_CHANGE; 2]);
    assert_eq!(m.pulses_of(&ch), pulses);
    assert_eq!(&m.neutral_channels()[8..16], &[NEUTRAL; 8]);
    // Channels 9–18 release with UINT16_MAX − 1 (0 would be "leave as it is").
    assert_eq!(&m.released_channels()[8..16], &[RELEASE_ABOVE_8; 8]);
    assert_eq!(RELEASE_ABOVE_8, 65534);
    let m11 = ThrusterMap::bluerov2_heavy(16.0, AllocatorKind::GroupScaling, 11, [false; 8])
        .expect("valid");
    let ch = m11.channels(&pulses);
    assert_eq!(&ch[10..18], &pulses);
    assert_eq!(&ch[..10], &[NO_CHANGE; 10]);
}

#[test]
fn bad_settings_and_inputs_are_refused_or_neutral() {
    for first in [0, 1, 8, 12, 18] {
        let e =
            ThrusterMap::bluerov2_heavy(16.0, AllocatorKind::BoxLeastSquares, first, [false; 8])
                .expect_err("refused");
        assert_eq!(e, MixerError::PassthroughChannel { first });
        assert!(e.to_string().contains(&format!("got {first}")), "{e}");
    }
    for v in [9.0, 21.0, f64::NAN, -16.0] {
        let e = ThrusterMap::bluerov2_heavy(v, AllocatorKind::BoxLeastSquares, 9, [false; 8])
            .expect_err("refused");
        assert!(e.to_string().contains("10–20 V"), "{e}");
    }
    let mut m = map(16.0);
    // A voltage step below 0.05 V keeps the map; an out-of-range one is refused and kept.
    assert_eq!(m.set_volts(16.03), Ok(false));
    assert!(m.set_volts(25.0).is_err());
    assert_eq!(m.volts(), 16.0);
    for bad in [f64::NAN, f64::INFINITY] {
        let c = m.command(&Vector6::new(bad, 0.0, 0.0, 0.0, 0.0, 0.0));
        assert_eq!(c.pulses, [NEUTRAL; 8]);
        assert_eq!(c.achieved, Vector6::zeros());
    }
    // Zero τ: every motor neutral, nothing achieved.
    let c = m.command(&Vector6::zeros());
    assert_eq!(c.pulses, [NEUTRAL; 8]);
    assert_eq!(c.achieved, Vector6::zeros());
}
