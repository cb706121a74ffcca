//! How a loop ends, one vocabulary (`Result<Period, Stop>`): each failure of a part is named as
//! that part's (the law's NaN τ, a panic, a non-finite reference), a loop that cannot be built
//! is refused before it flies (a run too long for memory, a model whose M⁻¹ is not M's
//! inverse), one period count for the scenario and the loop, and several observers.

use closed_loop::{
    ClosedLoop, ControlLaw, LawError, LawOutput, LoopSettings, MAX_PERIODS, Observer, Record,
    ReferencePath, Scenario, Segment, Stop, StopReason, period_count, plain_output,
};
mod common;

use common::hold;
use core::ops::ControlFlow;
use proptest::prelude::*;
use sg_adaptive::{Measurement, ReferencePoint};
use vehicle_dynamics::presets::Preset;
use vehicle_dynamics::{Eta, Matrix6, Nu, Vector6, Vehicle, VehicleModel};

/// A law of period `h` that holds τ = 0 and misbehaves from period `from` on: NaN τ, or a panic.
struct Faulty {
    h: f64,
    n: usize,
    from: usize,
    panics: bool,
}

impl ControlLaw for Faulty {
    fn period(&self) -> f64 {
        self.h
    }
    fn step(
        &mut self,
        _t: f64,
        _m: &Measurement,
        _now: &ReferencePoint,
        _next: &ReferencePoint,
    ) -> Result<LawOutput, LawError> {
        self.n += 1;
        if self.n > self.from {
            assert!(!self.panics, "a bug in the law");
            return Ok(plain_output(Vector6::new(
                f64::NAN,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
            )));
        }
        Ok(plain_output(Vector6::zeros()))
    }
}

fn law(h: f64) -> Faulty {
    Faulty {
        h,
        n: 0,
        from: usize::MAX,
        panics: false,
    }
}

fn vehicle() -> Vehicle {
    Preset::BlueRov2HeavyVonBenzon2022.vehicle()
}

/// Flies to the end by `step`, returning the periods flown and how it ended.
fn fly_steps<V: VehicleModel, L: ControlLaw, R: ReferencePath>(
    l: &mut ClosedLoop<V, L, R>,
) -> (Vec<Record>, Stop) {
    let mut records = Vec::new();
    loop {
        match l.step() {
            Ok(p) => records.push(p.record),
            Err(stop) => return (records, stop),
        }
    }
}

#[test]
fn a_nan_command_is_the_laws_failure_not_the_plants() {
    let (v, path) = (vehicle(), hold(2.0));
    let mut faulty = Faulty {
        from: 5,
        ..law(0.1)
    };
    let mut l = ClosedLoop::new(&v, &mut faulty, &path, LoopSettings::new()).expect("builds");
    let (records, stop) = fly_steps(&mut l);
    assert_eq!(records.len(), 5);
    match &stop {
        Stop::Failed {
            t,
            cause: StopReason::NonFiniteCommand { tau },
        } => {
            assert!((t - 0.5).abs() < 1e-12, "{t}");
            assert!(tau[0].is_nan());
        }
        other => panic!("{other:?}"),
    }
    let Stop::Failed { cause, .. } = &stop else {
        unreachable!()
    };
    assert!(!cause.is_divergence(), "a law's fault is no divergence");
    assert!(cause.to_string().contains("control law"), "{cause}");
    // And it stays ended (compared by its fields: the NaN in τ is not equal to itself).
    assert!(
        matches!(l.step(), Err(Stop::Failed { t, cause: StopReason::NonFiniteCommand { .. } }) if (t - 0.5).abs() < 1e-12)
    );
}

#[test]
fn a_panicking_law_ends_the_run_at_its_period_and_the_process_goes_on() {
    let (v, path) = (vehicle(), hold(2.0));
    let mut faulty = Faulty {
        from: 7,
        panics: true,
        ..law(0.1)
    };
    let mut l = ClosedLoop::new(&v, &mut faulty, &path, LoopSettings::new()).expect("builds");
    let (records, stop) = fly_steps(&mut l);
    assert_eq!(records.len(), 7);
    match stop {
        Stop::Failed {
            t,
            cause: StopReason::Panicked { message },
        } => {
            assert!(
                (t - 0.7).abs() < 1e-12,
                "the time of the period it panicked in: {t}"
            );
            assert_eq!(message, "a bug in the law");
        }
        other => panic!("{other:?}"),
    }
}

/// A reference of the user's own that gives NaN from 1 s on.
struct Broken;

impl ReferencePath for Broken {
    fn at(&self, t: f64) -> ReferencePoint {
        let x = if t >= 1.0 { f64::NAN } else { 0.0 };
        ReferencePoint {
            eta: Eta::new(x, 0.0, 5.0, 0.0, 0.0, 0.0),
            eta_dot: Vector6::zeros(),
        }
    }
    fn duration(&self) -> f64 {
        3.0
    }
}

#[test]
fn a_non_finite_reference_is_named_as_such() {
    let v = vehicle();
    let mut l0 = law(0.1);
    let mut l = ClosedLoop::new(&v, &mut l0, &Broken, LoopSettings::new()).expect("builds");
    let (records, stop) = fly_steps(&mut l);
    // Period 9 (t = 0.9 s) needs the reference at t + h = 1.0 s.
    assert_eq!(records.len(), 9);
    assert!(
        matches!(stop, Stop::Failed { cause: StopReason::NonFiniteReference { t }, .. } if (t - 1.0).abs() < 1e-9),
        "{stop:?}"
    );
}

#[test]
fn a_run_too_long_for_memory_is_refused_not_aborted() {
    // h = 1e-9 s over 205 s: 2·10¹¹ periods (the process once aborted reserving 1.5 TB).
    let (v, path) = (vehicle(), hold(205.0));
    let mut tiny = law(1e-9);
    let e = ClosedLoop::new(&v, &mut tiny, &path, LoopSettings::new()).expect_err("refused");
    let text = e.to_string();
    assert!(
        text.contains("duration") && text.contains("2.050e11"),
        "{text}"
    );
    // The largest allowed run is built (nothing is reserved by the constructor for it).
    let mut ok = law(205.0 / MAX_PERIODS as f64);
    let l = ClosedLoop::new(&v, &mut ok, &path, LoopSettings::new()).expect("builds");
    assert_eq!(l.steps(), MAX_PERIODS);
}

/// A model whose M⁻¹ is not M's inverse.
struct ZeroInverse(Matrix6, Matrix6);

impl VehicleModel for ZeroInverse {
    fn mass_matrix(&self) -> &Matrix6 {
        &self.0
    }
    fn inverse_mass_matrix(&self) -> &Matrix6 {
        &self.1
    }
    fn coriolis(&self, _nu: &Nu) -> Matrix6 {
        Matrix6::zeros()
    }
    fn damping(&self, _nu: &Nu) -> Matrix6 {
        Matrix6::identity()
    }
    fn restoring(&self, _eta: &Eta) -> Vector6 {
        Vector6::zeros()
    }
}

#[test]
fn a_model_whose_inverse_mass_is_wrong_is_refused() {
    let v = ZeroInverse(Matrix6::identity() * 20.0, Matrix6::zeros());
    let path = hold(2.0);
    let mut l0 = law(0.1);
    let e = ClosedLoop::new(&v, &mut l0, &path, LoopSettings::new()).expect_err("refused");
    assert!(
        e.to_string().contains("M·M⁻¹") && e.to_string().contains("1.000e0"),
        "{e}"
    );
}

/// Breaks after `after` periods.
struct StopAfter(usize, usize);

impl Observer for StopAfter {
    fn period(
        &mut self,
        _n: usize,
        _s: usize,
        _r: &Record,
        _a: Option<&closed_loop::ActuationRecord>,
    ) -> ControlFlow<()> {
        self.1 += 1;
        if self.1 >= self.0 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }
}

/// Flies the scenario's own law in its loop, telling `observer`; returns how it ended and the
/// loop's next answer (an ended loop stays ended).
fn observed<O: Observer>(
    scenario: &Scenario,
    observer: &mut O,
) -> (Stop, Result<closed_loop::Period, Stop>) {
    let options = closed_loop::RunOptions::default();
    let mut law = scenario.law(options).expect("law");
    let mut l = scenario.closed_loop(&mut law, options).expect("loop");
    let stop = l.run(observer);
    (stop, l.step())
}

#[test]
fn several_observers_see_the_same_run_and_any_of_them_can_end_it() {
    let scenario = Scenario::paper().expect("valid");
    let mut one = closed_loop::Collect::default();
    assert_eq!(observed(&scenario, &mut one).0, Stop::Completed);
    let (mut a, mut b) = (closed_loop::Collect::default(), StopAfter(usize::MAX, 0));
    assert_eq!(
        observed(&scenario, &mut (&mut a, &mut b)).0,
        Stop::Completed
    );
    assert_eq!(
        a.records, one.records,
        "observed beside another, bit for bit"
    );
    assert_eq!(b.1, one.records.len());
    // The second observer ends it after 30 periods: interrupted (not failed) at 3.0 s, and the
    // first observer saw those 30.
    let (mut a, mut b) = (closed_loop::Collect::default(), StopAfter(30, 0));
    let (stop, next) = observed(&scenario, &mut (&mut a, &mut b));
    assert!(
        matches!(stop, Stop::Interrupted { t } if (t - 3.0).abs() < 1e-9),
        "{stop:?}"
    );
    assert_eq!(a.records.len(), 30);
    assert_eq!(a.records[..], one.records[..30]);
    assert_eq!(next, Err(stop), "an interrupted loop stays ended");
}

#[test]
fn the_scenario_and_its_loop_count_the_same_periods() {
    // 2.3 s at 0.1 s: 23 periods (2.3 / 0.1 = 22.999999999999996 in floating point).
    assert_eq!(period_count(2.3, 0.1), 23);
    let s = Scenario::paper()
        .expect("valid")
        .with_spec(|spec| {
            spec.path.segments = vec![Segment::Hold { duration: 2.3 }];
        })
        .expect("valid");
    assert_eq!(s.steps(), 23);
    let run = closed_loop::run_scenario(&s, closed_loop::RunOptions::default()).expect("runs");
    assert_eq!(run.records.len(), 23);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// For any duration and period: the loop flies `period_count` periods, which is d/h rounded
    /// down (d/h within 1e-9 of an integer counted as it), and the periods cover the duration to
    /// within one period.
    #[test]
    fn the_loop_flies_period_count_periods(d in 0.05f64..6.0, h in 0.01f64..0.5) {
        let (v, path) = (vehicle(), hold(d));
        let mut l0 = law(h);
        let mut l = ClosedLoop::new(&v, &mut l0, &path, LoopSettings::new()).expect("builds");
        let n = period_count(d, h);
        prop_assert_eq!(l.steps(), n);
        let (records, stop) = fly_steps(&mut l);
        prop_assert_eq!(stop, Stop::Completed);
        prop_assert_eq!(records.len(), n);
        let covered = n as f64 * h;
        prop_assert!(covered <= d + 1e-9 * h.max(d) && d - covered < h, "{n} × {h} against {d}");
    }
}
