//! The wrench mode against hand-worked cases of ArduSub's mixer on the BlueROV2 Heavy, and its
//! inverse against the mixer run forward.

use ardusub_link::mixer::{Mixer, MixerError, VECTORED_6DOF, WrenchMap};
use ardusub_link::rc::PilotInput;
use proptest::prelude::*;
use thruster_allocation::{ThrustModel, ThrusterLayout};
use vehicle_kinematics::Vector6;

/// At 16 V a T200 gives 51.5 N forward, 39.9 N reverse: the linear model's 45.7 N per unit.
const K16: f64 = 0.5 * (51.5 + 39.9);

fn heavy() -> WrenchMap {
    WrenchMap::bluerov2_heavy(16.0).expect("16 V is in the table")
}

#[test]
fn full_forward_is_the_four_horizontal_thrusters_at_45_degrees() {
    // forward = 1: motors 1, 2 at −1 (pointing aft-wards, so pushing ahead), 3, 4 at +1.
    let out = Mixer::vectored_6dof().outputs(&PilotInput {
        forward: 1.0,
        ..PilotInput::default()
    });
    assert_eq!(out, [-1.0, -1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
    let tau = heavy().wrench(&PilotInput {
        forward: 1.0,
        ..PilotInput::default()
    });
    // X = 4 × 45.7 N / √2 = 129.3 N (the layout normalises the directions (±0.707, ±0.707)).
    let x = 4.0 * std::f64::consts::FRAC_1_SQRT_2 * K16;
    assert!((tau[0] - x).abs() < 1e-9, "{tau}");
    assert!(tau[1].abs() < 1e-9 && tau[2].abs() < 1e-9 && tau[3].abs() < 1e-9);
    // The horizontal thrusters sit 0.085 m below the origin: M = z X = 0.085 × 129.3 N·m.
    assert!((tau[4] - 0.085 * x).abs() < 1e-9, "{tau}");
    // N: the four arms differ by a millimetre (0.110 against 0.111 m, 0.156 against 0.157 m).
    assert!(tau[5].abs() < 0.05, "{tau}");
}

#[test]
fn full_throttle_lifts_with_the_four_vertical_thrusters() {
    let tau = heavy().wrench(&PilotInput {
        throttle: 1.0,
        ..PilotInput::default()
    });
    // Throttle is up, the thrusters point down (+z): −4 × 45.7 N.
    assert!((tau[2] + 4.0 * K16).abs() < 1e-9, "{tau}");
    assert!(tau[0].abs() < 1e-9 && tau[1].abs() < 1e-9 && tau[5].abs() < 1e-9);
    // The vertical thrusters' arms are 0.120 / 0.121 m and 0.218 m each side: K = 0, M small.
    assert!(tau[3].abs() < 1e-9 && tau[4].abs() < 0.05, "{tau}");
}

#[test]
fn every_input_drives_its_own_axis_in_ardusubs_sense() {
    // ArduSub's senses in FRD: forward +X, lateral +Y, throttle −Z, roll +K, pitch +M, yaw +N.
    // Nothing of this is written into the map: it follows from the factor table and the
    // project's thruster geometry (an independent source), so a sign slip in either fails here.
    let map = heavy();
    let cases: [(PilotInput, usize, f64); 6] = [
        (
            PilotInput {
                forward: 0.5,
                ..PilotInput::default()
            },
            0,
            1.0,
        ),
        (
            PilotInput {
                lateral: 0.5,
                ..PilotInput::default()
            },
            1,
            1.0,
        ),
        (
            PilotInput {
                throttle: 0.5,
                ..PilotInput::default()
            },
            2,
            -1.0,
        ),
        (
            PilotInput {
                roll: 0.5,
                ..PilotInput::default()
            },
            3,
            1.0,
        ),
        (
            PilotInput {
                pitch: 0.5,
                ..PilotInput::default()
            },
            4,
            1.0,
        ),
        (
            PilotInput {
                yaw: 0.5,
                ..PilotInput::default()
            },
            5,
            1.0,
        ),
    ];
    for (input, axis, sign) in cases {
        let tau = map.wrench(&input);
        assert!(sign * tau[axis] > 0.0, "{input:?}: {tau}");
        // The axis is driven: its normalised share dominates (forces and moments on their own
        // scales: 0.5 × the pure-axis limits).
        let scale = [129.0, 129.0, 183.0, 40.0, 22.0, 31.0];
        let share = |i: usize| (tau[i] / scale[i]).abs();
        for other in (0..6).filter(|&i| i != axis) {
            assert!(share(axis) > 2.0 * share(other), "{input:?}: {tau}");
        }
    }
}

#[test]
fn a_saturated_group_is_scaled_as_a_whole_and_stays_within_the_motors() {
    let map = heavy();
    let tau = Vector6::new(400.0, 0.0, -50.0, 0.0, 0.0, 60.0);
    let cmd = map.command(&tau);
    assert!(cmd.saturated);
    let inputs = [
        cmd.input.forward,
        cmd.input.lateral,
        cmd.input.throttle,
        cmd.input.roll,
        cmd.input.pitch,
        cmd.input.yaw,
    ];
    assert!(inputs.iter().all(|x| x.abs() <= 1.0 + 1e-12), "{inputs:?}");
    let out = map.mixer().outputs(&cmd.input);
    // The horizontal group meets its limit; the vertical one is untouched by it.
    let h = out[..4].iter().fold(0.0f64, |m, o| m.max(o.abs()));
    assert!((h - 1.0).abs() < 1e-12, "{out:?}");
    // Within the horizontal group the direction (surge : yaw) is kept.
    let ratio = cmd.achieved[5] / cmd.achieved[0];
    let unsaturated = map.command(&(tau * 0.1)).achieved;
    assert!((ratio - unsaturated[5] / unsaturated[0]).abs() < 1e-9);
    // What the bridge believes it achieved is what the mixer run forward makes of its inputs.
    let forward = map.wrench(&cmd.input);
    assert!(
        (forward - cmd.achieved).norm() < 1e-9,
        "{forward} vs {}",
        cmd.achieved
    );
}

#[test]
fn a_non_finite_wrench_is_neutral() {
    let map = heavy();
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let cmd = map.command(&Vector6::new(1.0, bad, 0.0, 0.0, 0.0, 0.0));
        assert_eq!(cmd.input, PilotInput::default());
        assert!(cmd.saturated);
    }
    // NaN inputs reach the mixer as neutral, as their pulses do.
    let out = Mixer::vectored_6dof().outputs(&PilotInput {
        forward: f64::NAN,
        ..PilotInput::default()
    });
    assert_eq!(out, [0.0; 8]);
}

#[test]
fn acro_yaw_p_scales_the_yaw_channel() {
    let specs = thruster_allocation::bluerov2_heavy(ThrustModel::T200 { volts: 16.0 });
    let layout = ThrusterLayout::new(&specs).expect("valid");
    let default = WrenchMap::new(&layout, Mixer::vectored_6dof(), 4.5).expect("valid");
    let doubled = WrenchMap::new(&layout, Mixer::vectored_6dof(), 9.0).expect("valid");
    let tau = Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 5.0);
    let (a, b) = (default.command(&tau), doubled.command(&tau));
    assert!((a.input.yaw - 2.0 * b.input.yaw).abs() < 1e-12);
    assert!((a.achieved - b.achieved).norm() < 1e-9);
}

#[test]
fn bad_settings_are_refused_with_the_value() {
    let specs = thruster_allocation::bluerov2_heavy(ThrustModel::T200 { volts: 16.0 });
    let layout = ThrusterLayout::new(&specs).expect("valid");
    for bad in [0.0, -4.5, f64::NAN, f64::INFINITY] {
        let e = WrenchMap::new(&layout, Mixer::vectored_6dof(), bad).expect_err("refused");
        assert!(
            matches!(e, MixerError::YawGain { value } if value.to_bits() == bad.to_bits()),
            "{e}"
        );
        assert!(e.to_string().contains("ACRO_YAW_P"), "{e}");
    }
    for volts in [9.0, 21.0, f64::NAN, -16.0] {
        let e = WrenchMap::bluerov2_heavy(volts).expect_err("outside the table");
        assert!(matches!(e, MixerError::Model { .. }), "{e}");
        assert!(e.to_string().contains("T200 table"), "{e}");
    }
    let six = ThrusterLayout::new(&specs[..6]).expect("a valid layout of its own");
    let e = WrenchMap::new(&six, Mixer::vectored_6dof(), 4.5).expect_err("6 thrusters");
    assert_eq!(e, MixerError::ThrusterCount { thrusters: 6 });
}

#[test]
fn the_factor_table_is_ardusubs() {
    // Each horizontal motor has |yaw| = |forward| = |lateral| = 1 and no vertical factor; each
    // vertical one |roll| = |pitch| = 1, throttle −1 (the thrusters point down, throttle is up).
    for (i, f) in VECTORED_6DOF.iter().enumerate() {
        if i < 4 {
            assert_eq!([f[0], f[1], f[3]], [0.0; 3]);
            assert!(f[2].abs() == 1.0 && f[4].abs() == 1.0 && f[5].abs() == 1.0);
        } else {
            assert_eq!([f[2], f[4], f[5]], [0.0; 3]);
            assert!(f[0].abs() == 1.0 && f[1].abs() == 1.0 && f[3] == -1.0);
        }
    }
}

proptest! {
    /// Inside the motors' limits the inverse is exact: the mixer run forward on the sent inputs
    /// gives τ back, and the inputs fit their channels.
    #[test]
    fn inside_the_limits_the_mixer_produces_the_commanded_wrench(
        x in -40.0..40.0f64, y in -40.0..40.0f64, z in -50.0..50.0f64,
        k in -8.0..8.0f64, m in -5.0..5.0f64, n in -8.0..8.0f64,
    ) {
        let map = heavy();
        let tau = Vector6::new(x, y, z, k, m, n);
        let cmd = map.command(&tau);
        let back = map.wrench(&cmd.input);
        if !cmd.saturated {
            prop_assert!((back - tau).norm() < 1e-9 * (1.0 + tau.norm()), "{} vs {}", back, tau);
        }
        prop_assert!((back - cmd.achieved).norm() < 1e-9 * (1.0 + tau.norm()));
    }

    /// Any wrench, however large: inputs within [−1, 1], motor outputs within [−1, 1].
    #[test]
    fn any_wrench_gives_inputs_and_outputs_within_their_ranges(
        tau in proptest::array::uniform6(-1e6..1e6f64),
    ) {
        let map = heavy();
        let cmd = map.command(&Vector6::from(tau));
        let p = cmd.input;
        for v in [p.forward, p.lateral, p.throttle, p.roll, p.pitch, p.yaw] {
            prop_assert!(v.is_finite() && v.abs() <= 1.0 + 1e-12, "{p:?}");
        }
        for o in map.mixer().outputs(&p) {
            prop_assert!(o.abs() <= 1.0);
        }
    }
}
