//! The clock, the watchdog and the override channels against hand-worked sequences.

use ardusub_link::clock::{ClockError, Stamp, VehicleClock};
use ardusub_link::rc::{
    MAX, MIN, NEUTRAL, NO_CHANGE, PilotInput, RELEASE, neutral_channels, norm_input,
    override_channels, pulse, released_channels,
};
use ardusub_link::watchdog::{Action, Fault, Inputs, Phase, Watchdog, WatchdogError};
use proptest::prelude::*;

fn age(s: Stamp) -> f64 {
    match s {
        Stamp::Aged { age } => age,
        Stamp::Reboot { .. } => panic!("unexpected reboot"),
    }
}

#[test]
fn ages_are_the_latency_beyond_the_fastest_message() {
    let mut c = VehicleClock::new(1.0, 0.0).expect("valid");
    // Boot time 100 s arrives at local 5000.010 s: the reference (age 0).
    assert_eq!(age(c.stamp(100.0, 5000.010).expect("finite")), 0.0);
    // 100.1 s arriving 20 ms later than that latency: 0.02 s old.
    assert!((age(c.stamp(100.1, 5000.130).expect("finite")) - 0.02).abs() < 1e-9);
    // A faster one lowers the reference: it is 0 old, the same late one again 0.025.
    assert_eq!(age(c.stamp(100.2, 5000.205).expect("finite")), 0.0);
    assert!((age(c.stamp(100.3, 5000.330).expect("finite")) - 0.025).abs() < 1e-9);
    // Reordered by 0.5 s (UDP): not a reboot.
    assert!(matches!(
        c.stamp(99.8, 5000.4).expect("finite"),
        Stamp::Aged { .. }
    ));
    // Back by 90 s: a reboot; the clock starts again from it.
    assert_eq!(
        c.stamp(10.0, 5001.0).expect("finite"),
        Stamp::Reboot {
            before: 100.3,
            now: 10.0
        }
    );
    assert!((age(c.stamp(10.1, 5001.15).expect("finite")) - 0.05).abs() < 1e-9);
}

#[test]
fn the_offset_creeps_by_the_drift_so_a_slow_vehicle_clock_does_not_age_everything() {
    // The vehicle's clock runs 100 ppm slow: after 100 s its stamps are 10 ms behind.
    let mut drifting = VehicleClock::new(1.0, 1e-4).expect("valid");
    let mut fixed = VehicleClock::new(1.0, 0.0).expect("valid");
    for k in 0..=100 {
        let local = f64::from(k);
        let boot = local * (1.0 - 1e-4);
        let (a, b) = (drifting.stamp(boot, local), fixed.stamp(boot, local));
        if k == 100 {
            assert!(age(a.expect("finite")) < 1e-9);
            assert!((age(b.expect("finite")) - 0.01).abs() < 1e-9);
        }
    }
}

#[test]
fn bad_clock_settings_and_stamps_are_refused() {
    assert_eq!(
        VehicleClock::new(-1.0, 0.0).expect_err("negative"),
        ClockError::Setting {
            field: "reorder_tolerance",
            value: -1.0,
            max: 10.0
        }
    );
    // Huge: a reboot would never be seen, a delay would fade away.
    assert!(matches!(
        VehicleClock::new(1e9, 0.0),
        Err(ClockError::Setting {
            field: "reorder_tolerance",
            ..
        })
    ));
    let e = VehicleClock::new(1.0, 0.5).expect_err("50 % drift");
    assert_eq!(
        e.to_string(),
        "clock: `drift` must lie in [0, 0.01], got 0.5"
    );
    // Zero is allowed for both: no reordering, no drift.
    assert!(VehicleClock::new(0.0, 0.0).is_ok());
    assert!(matches!(
        VehicleClock::new(1.0, f64::NAN),
        Err(ClockError::Setting { field: "drift", .. })
    ));
    let mut c = VehicleClock::default();
    assert!(matches!(
        c.stamp(f64::NAN, 1.0),
        Err(ClockError::NonFinite { .. })
    ));
}

fn fresh(ok: bool) -> Inputs {
    Inputs {
        state_age: Some(0.01),
        controller_ok: ok,
        vehicle_ready: true,
        reboot: false,
        signal: false,
    }
}

fn watchdog() -> Watchdog {
    // Stale after 0.2 s, 3 fresh periods to start, keep-alive 1 s under ArduSub's 3 s.
    Watchdog::new(0.2, 3, 1.0, 3.0).expect("valid")
}

#[test]
fn the_mission_starts_only_from_a_healthy_stream_and_a_fault_latches_neutral() {
    let mut w = watchdog();
    // No state yet: hold (nothing is sent).
    let none = Inputs {
        state_age: None,
        ..fresh(true)
    };
    assert_eq!(w.tick(&none), Action::Hold);
    assert_eq!(w.tick(&fresh(true)), Action::Hold);
    // A stale period while waiting starts the count again.
    assert_eq!(
        w.tick(&Inputs {
            state_age: Some(0.5),
            ..fresh(true)
        }),
        Action::Hold
    );
    assert_eq!(w.phase(), Phase::Waiting { fresh: 0 });
    assert_eq!(w.tick(&fresh(true)), Action::Hold);
    assert_eq!(w.tick(&fresh(true)), Action::Hold);
    assert_eq!(w.tick(&fresh(true)), Action::Command);
    assert_eq!(w.phase(), Phase::Flying);
    // Stale: neutral at once, with the age and the bound.
    assert_eq!(
        w.tick(&Inputs {
            state_age: Some(0.25),
            ..fresh(true)
        }),
        Action::Neutral
    );
    assert_eq!(
        w.phase(),
        Phase::Neutral(Fault::Stale {
            age: 0.25,
            bound: 0.2
        })
    );
    // The stream comes back: still neutral (latched), until an operator re-arms.
    for _ in 0..5 {
        assert_eq!(w.tick(&fresh(true)), Action::Neutral);
    }
    w.rearm();
    assert_eq!(w.phase(), Phase::Waiting { fresh: 0 });
}

#[test]
fn a_controller_error_a_reboot_a_signal_and_a_vehicle_not_ready_each_go_neutral() {
    for (inputs, fault) in [
        (fresh(false), Fault::Controller),
        (
            Inputs {
                vehicle_ready: false,
                // The controller is not stepped for a vehicle that is not ready: the fault
                // named is the vehicle's.
                controller_ok: false,
                ..fresh(true)
            },
            Fault::VehicleNotReady,
        ),
        (
            Inputs {
                reboot: true,
                ..fresh(true)
            },
            Fault::Reboot,
        ),
        (
            Inputs {
                signal: true,
                ..fresh(true)
            },
            Fault::Signal,
        ),
    ] {
        let mut w = watchdog();
        for _ in 0..3 {
            w.tick(&fresh(true));
        }
        assert_eq!(w.phase(), Phase::Flying);
        assert_eq!(w.tick(&inputs), Action::Neutral);
        assert_eq!(w.phase(), Phase::Neutral(fault));
    }
    // A vehicle that is not ready never starts the mission, however fresh its stream.
    let mut w = watchdog();
    for _ in 0..10 {
        let not_ready = Inputs {
            vehicle_ready: false,
            ..fresh(true)
        };
        assert_eq!(w.tick(&not_ready), Action::Hold);
    }
    assert_eq!(w.phase(), Phase::Waiting { fresh: 0 });
    // A signal while waiting: neutral too (the bridge is stopping).
    let mut w = watchdog();
    assert_eq!(
        w.tick(&Inputs {
            signal: true,
            ..fresh(true)
        }),
        Action::Neutral
    );
}

#[test]
fn telemetry_that_stops_is_neutral_within_two_control_periods_of_going_stale() {
    let h = 0.05;
    let mut w = watchdog();
    let stop = 1.0;
    let mut neutral_at = None;
    for k in 0..100 {
        let t = f64::from(k) * h;
        // A state every period until `stop`, then none.
        let newest = if t <= stop { t } else { stop };
        let inputs = Inputs {
            state_age: Some(t - newest),
            ..fresh(true)
        };
        if w.tick(&inputs) == Action::Neutral {
            neutral_at = Some(t);
            break;
        }
    }
    let t = neutral_at.expect("went neutral");
    // Stale once older than 0.2 s, i.e. after t = 1.2 s; neutral by 1.2 s + 2h.
    assert!(
        t > stop + 0.2 && t <= stop + 0.2 + 2.0 * h,
        "neutral at {t}"
    );
}

#[test]
fn the_keep_alive_is_due_before_the_override_times_out() {
    let mut w = watchdog();
    assert!(w.keep_alive_due(0.0));
    w.sent(0.0);
    assert!(!w.keep_alive_due(0.5));
    assert!(w.keep_alive_due(1.0));
    assert_eq!(
        Watchdog::new(0.2, 3, 3.0, 3.0).expect_err("keep-alive = timeout"),
        WatchdogError::KeepAlive {
            keep_alive: 3.0,
            timeout: 3.0
        }
    );
    assert!(matches!(
        Watchdog::new(f64::NAN, 3, 1.0, 3.0),
        Err(WatchdogError::Setting {
            field: "stale_after",
            ..
        })
    ));
    assert_eq!(
        Watchdog::new(0.2, 0, 1.0, 3.0).expect_err("no start check"),
        WatchdogError::NoStartCheck
    );
    // Zero and huge bounds.
    assert!(matches!(
        Watchdog::new(0.0, 3, 1.0, 3.0),
        Err(WatchdogError::Setting {
            field: "stale_after",
            ..
        })
    ));
    assert_eq!(
        Watchdog::new(1e9, 3, 1.0, 3.0).expect_err("never stale"),
        WatchdogError::StaleBound {
            stale_after: 1e9,
            timeout: 3.0
        }
    );
    assert!(matches!(
        Watchdog::new(0.2, 3, 1.0, f64::INFINITY),
        Err(WatchdogError::Setting {
            field: "override_timeout",
            ..
        })
    ));
}

proptest! {
    /// Once neutral, never a command again without a re-arm, whatever the inputs.
    #[test]
    fn neutral_is_latched(seq in proptest::collection::vec((0u8..6, proptest::bool::ANY), 1..60)) {
        let mut w = watchdog();
        let mut neutral = false;
        for (kind, ok) in seq {
            let inputs = match kind {
                0 => Inputs { state_age: Some(1.0), ..fresh(ok) },
                1 => Inputs { reboot: true, ..fresh(ok) },
                2 => Inputs { signal: true, ..fresh(ok) },
                _ => fresh(ok),
            };
            let action = w.tick(&inputs);
            if neutral {
                prop_assert_eq!(action, Action::Neutral);
            }
            neutral |= action == Action::Neutral;
        }
    }
}

#[test]
fn pulses_are_ardusubs_normalised_inputs() {
    assert_eq!((pulse(0.0), pulse(1.0), pulse(-1.0)), (NEUTRAL, MAX, MIN));
    assert_eq!(
        (pulse(0.5), pulse(-0.25), pulse(3.0), pulse(f64::NAN)),
        (1700, 1400, 1900, 1500)
    );
    for k in -100..=100 {
        let x = f64::from(k) / 100.0;
        assert!(
            (norm_input(pulse(x)) - x).abs() <= 0.5 / 400.0 + 1e-12,
            "{x}"
        );
    }
}

#[test]
fn the_channels_are_ardusubs_fixed_override_mapping() {
    let ch = override_channels(&PilotInput {
        forward: 1.0,
        lateral: -1.0,
        throttle: 0.5,
        roll: 0.25,
        pitch: -0.5,
        yaw: 0.1,
    });
    // 1 pitch, 2 roll, 3 throttle, 4 yaw, 5 forward, 6 lateral.
    assert_eq!(&ch[..6], &[1300, 1600, 1700, 1540, 1900, 1100]);
    assert!(ch[6..].iter().all(|c| *c == NO_CHANGE));
    let n = neutral_channels();
    assert!(n[..6].iter().all(|c| *c == NEUTRAL) && n[6..].iter().all(|c| *c == NO_CHANGE));
    let r = released_channels();
    assert!(r[..6].iter().all(|c| *c == RELEASE) && r[6..].iter().all(|c| *c == NO_CHANGE));
}
