//! The loop's timing: a fractional input delay (piecewise zero-order hold with the switch inside
//! the period), jitter, and their validation. Oracles: a fine RK4 integration with the switch
//! placed by hand at t_n + δ, and a law that itself holds back its command by one period.

use closed_loop::scenario::TimingSpec;
use closed_loop::{ControlLaw, LawOutput, RunOptions, run_law};
use closed_loop::{Scenario, Stop};
use sg_adaptive::{Measurement, ReferencePoint};
use vehicle_dynamics::{Constant, Plant, State, Tau, Vector6, Zero};

/// A law that ignores the measurement and commands a fixed, varying sequence τ_n.
struct Sequence {
    h: f64,
    n: usize,
    /// Output τ_{n−1} instead of τ_n (a one-period delay inside the law).
    held_back: bool,
}

fn tau_of(n: usize) -> Vector6 {
    let k = n as f64;
    Vector6::new(
        8.0 * (0.3 * k).sin(),
        -5.0 * (0.21 * k).cos(),
        3.0 + 2.0 * (0.17 * k).sin(),
        0.1 * (0.4 * k).sin(),
        -0.08 * (0.33 * k).cos(),
        0.2 * (0.27 * k).sin(),
    )
}

impl ControlLaw for Sequence {
    fn period(&self) -> f64 {
        self.h
    }
    fn step(
        &mut self,
        _t: f64,
        _m: &Measurement,
        _now: &ReferencePoint,
        _next: &ReferencePoint,
    ) -> Result<LawOutput, closed_loop::LawError> {
        let tau = if self.held_back {
            if self.n == 0 {
                Vector6::zeros()
            } else {
                tau_of(self.n - 1)
            }
        } else {
            tau_of(self.n)
        };
        self.n += 1;
        Ok(LawOutput {
            tau: Tau::from_vector(tau),
            branch: None,
            discriminant_is_noise: false,
            saturated: false,
            u_norm: f64::NAN,
        })
    }
}

fn scenario(timing: TimingSpec) -> Scenario {
    Scenario::paper()
        .and_then(|s| s.with_spec(|sp| sp.timing = timing))
        .expect("valid")
}

fn run(s: &Scenario, held_back: bool, duration: f64) -> closed_loop::RunResult {
    let mut law = Sequence {
        h: 0.1,
        n: 0,
        held_back,
    };
    let r = run_law(
        s,
        &mut law,
        RunOptions {
            duration: Some(duration),
            lean: true,
        },
    )
    .expect("the loop builds");
    assert_eq!(r.outcome, Stop::Completed);
    r
}

#[test]
fn the_piecewise_hold_matches_a_fine_rk4_with_the_switch_at_t_plus_delta() {
    let h = 0.1;
    for delta in [0.0, 0.03, 0.1, 0.137, 0.25] {
        let s = scenario(TimingSpec::delay(delta));
        let periods = 30;
        let r = run(&s, false, periods as f64 * h);
        // The oracle: RK4 with 2000 steps per piece, the input switching at t_k + δ exactly.
        let plant = Plant::with_disturbances(s.vehicle(), Zero, Constant(Vector6::zeros()));
        let mut x = State::new(
            vehicle_dynamics::Eta::from_vector(Vector6::from(r.records[0].eta)),
            vehicle_dynamics::Nu::from_vector(Vector6::from(r.records[0].nu)),
        )
        .to_vector();
        // Breakpoints: every sampling instant (to compare) and every switch t_k + δ.
        let end = periods as f64 * h;
        let mut points: Vec<f64> = (0..=periods).map(|k| k as f64 * h).collect();
        points.extend(
            (0..periods)
                .map(|k| k as f64 * h + delta)
                .filter(|t| *t < end),
        );
        points.sort_by(f64::total_cmp);
        points.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        // The command active at t: the last τ_k with t_k + δ ≤ t (zero before the first).
        let active = |t: f64| {
            (0..periods)
                .rev()
                .find(|&k| k as f64 * h + delta <= t + 1e-12)
                .map_or_else(Vector6::zeros, tau_of)
        };
        let mut compared = 0;
        for w in points.windows(2) {
            let (a, b) = (w[0], w[1]);
            let tau = Tau::from_vector(active(a));
            x = rk_integrators::rk4_substeps(plant.right_hand_side(&tau), a, &x, b - a, 2000)
                .expect("regular");
            let n = (b / h).round() as usize;
            if (b - n as f64 * h).abs() < 1e-12 && n < r.records.len() {
                let got = State::new(
                    vehicle_dynamics::Eta::from_vector(Vector6::from(r.records[n].eta)),
                    vehicle_dynamics::Nu::from_vector(Vector6::from(r.records[n].nu)),
                )
                .to_vector();
                let err = (got - x).amax();
                assert!(err < 1e-8, "δ = {delta}, t = {b}: error {err:e}");
                compared += 1;
            }
        }
        assert_eq!(compared, periods - 1, "δ = {delta}");
    }
}

#[test]
fn a_delay_of_one_period_is_a_law_that_holds_back_its_command() {
    let one_period = run(&scenario(TimingSpec::delay(0.1)), false, 5.0);
    let held = run(&scenario(TimingSpec::default()), true, 5.0);
    for (a, b) in one_period.records.iter().zip(&held.records) {
        assert_eq!(a.eta, b.eta, "t = {}", a.t);
        assert_eq!(a.nu, b.nu, "t = {}", a.t);
    }
}

#[test]
fn jitter_is_deterministic_bounded_and_seeded() {
    let jit = |seed| TimingSpec {
        input_delay: 0.02,
        jitter: 0.05,
        seed,
    };
    let a = run(&scenario(jit(1)), false, 5.0);
    let b = run(&scenario(jit(1)), false, 5.0);
    let c = run(&scenario(jit(2)), false, 5.0);
    assert_eq!(
        a.records.last().map(|r| r.eta),
        b.records.last().map(|r| r.eta)
    );
    assert_ne!(
        a.records.last().map(|r| r.eta),
        c.records.last().map(|r| r.eta)
    );
    // Bounded: the trajectory lies between those of the extreme constant delays, checked on
    // the heave velocity's deviation from the no-delay run (a smooth, monotone-in-δ effect is
    // not guaranteed, so only the size is bounded: no more than the 0.07 s run's deviation × 2).
    let lo = run(&scenario(TimingSpec::delay(0.0)), false, 5.0);
    let hi = run(&scenario(TimingSpec::delay(0.07)), false, 5.0);
    let dev = |r: &closed_loop::RunResult| {
        r.records
            .iter()
            .zip(&lo.records)
            .map(|(x, y)| (Vector6::from(x.nu) - Vector6::from(y.nu)).amax())
            .fold(0.0, f64::max)
    };
    assert!(
        dev(&a) > 0.0 && dev(&a) <= 2.0 * dev(&hi),
        "{} vs {}",
        dev(&a),
        dev(&hi)
    );
}

fn refused(text: &str) -> String {
    match Scenario::from_ron_str(text, "timing.ron", None) {
        Ok(_) => panic!("accepted: {text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_timing_values_are_refused_with_file_field_and_value() {
    let base = closed_loop::scenario::DEFAULT_SCENARIO;
    let with = |t: &str| {
        base.replacen(
            "initial_offset:",
            &format!("timing: ({t}),\n    initial_offset:"),
            1,
        )
    };
    for (t, field, value) in [
        ("input_delay: -0.01", "timing.input_delay", "-0.01"),
        ("input_delay: NaN", "timing.input_delay", "NaN"),
        ("input_delay: inf", "timing.input_delay", "inf"),
        ("input_delay: 2.0", "timing.input_delay", "2"),
        ("jitter: -1.0", "timing.jitter", "-1"),
        ("input_delay: 0.6, jitter: 0.5", "timing.input_delay", "1.1"),
    ] {
        let msg = refused(&with(t));
        assert!(
            msg.contains("timing.ron") && msg.contains(field) && msg.contains(value),
            "{t}: {msg}"
        );
    }
    // Unknown fields name line and column.
    let msg = refused(&with("input_dealy: 0.1"));
    assert!(
        msg.starts_with("timing.ron:") && msg.contains("input_dealy"),
        "{msg}"
    );
    // Absent: no delay; zero: the same.
    let ok = Scenario::from_ron_str(&with("input_delay: 0.0"), "timing.ron", None).expect("zero");
    assert!(ok.spec().timing.is_none());
    let ok = Scenario::from_ron_str(&with("input_delay: 0.15, jitter: 0.02, seed: 3"), "t", None)
        .expect("valid");
    assert_eq!(ok.spec().timing.input_delay, 0.15);
}

/// A law that commands the fixed sequence and keeps every measurement it is given.
struct Recorder {
    inner: Sequence,
    seen: Vec<(Vector6, Vector6)>,
}

impl ControlLaw for Recorder {
    fn period(&self) -> f64 {
        self.inner.h
    }
    fn step(
        &mut self,
        t: f64,
        m: &Measurement,
        now: &ReferencePoint,
        next: &ReferencePoint,
    ) -> Result<LawOutput, closed_loop::LawError> {
        self.seen.push((*m.eta.as_vector(), *m.nu.as_vector()));
        self.inner.step(t, m, now, next)
    }
}

#[test]
fn sensors_sample_at_their_own_instants_and_deliver_after_their_latency() {
    // x at 4 Hz with 0.1 s latency; z every period with 0.06 s; u at 5 Hz on its own clock
    // (phase 0.03 s) with 0.02 s; commands 0.037 s late (the samples fall inside pieces).
    let h = 0.1;
    let delta = 0.037;
    let s = scenario(TimingSpec::delay(delta));
    let mut sensors = closed_loop::sensors::SensorSpec::typical(0.0, 1);
    sensors.eta_rate[0] = 4.0;
    sensors.eta_latency[0] = 0.1;
    sensors.eta_latency[2] = 0.06;
    sensors.nu_rate[0] = 5.0;
    sensors.nu_phase[0] = 0.03;
    sensors.nu_latency[0] = 0.02;
    sensors.validate(h).expect("valid sensors");
    let s = s
        .with_spec(|sp| {
            sp.noise = None;
            sp.sensors = Some(sensors);
        })
        .expect("valid");
    let periods = 25;
    let mut law = Recorder {
        inner: Sequence {
            h,
            n: 0,
            held_back: false,
        },
        seen: Vec::new(),
    };
    let r = run_law(
        &s,
        &mut law,
        RunOptions {
            duration: Some(periods as f64 * h),
            lean: true,
        },
    )
    .expect("the loop builds");
    assert_eq!(r.outcome, Stop::Completed);
    // The oracle: a fine RK4 through every switch and every sample instant.
    let end = periods as f64 * h;
    let x_samples: Vec<f64> = (1..)
        .map(|k| 0.25 * k as f64)
        .take_while(|t| *t < end)
        .collect();
    let u_samples: Vec<f64> = (0..)
        .map(|k| 0.03 + 0.2 * k as f64)
        .take_while(|t| *t < end)
        .collect();
    let mut points: Vec<f64> = (0..=periods).map(|k| k as f64 * h).collect();
    points.extend((0..periods).map(|k| k as f64 * h + delta));
    points.extend(&x_samples);
    points.extend(&u_samples);
    points.retain(|t| *t <= end + 1e-12);
    points.sort_by(f64::total_cmp);
    points.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    let active = |t: f64| {
        (0..periods)
            .rev()
            .find(|&k| k as f64 * h + delta <= t + 1e-12)
            .map_or_else(Vector6::zeros, tau_of)
    };
    let plant = Plant::with_disturbances(s.vehicle(), Zero, Constant(Vector6::zeros()));
    let mut x = State::new(
        vehicle_dynamics::Eta::from_vector(Vector6::from(r.records[0].eta)),
        vehicle_dynamics::Nu::from_vector(Vector6::from(r.records[0].nu)),
    )
    .to_vector();
    let mut states = vec![(0.0, x)];
    for w in points.windows(2) {
        let tau = Tau::from_vector(active(w[0]));
        x = rk_integrators::rk4_substeps(plant.right_hand_side(&tau), w[0], &x, w[1] - w[0], 2000)
            .expect("regular");
        states.push((w[1], x));
    }
    let at = |t: f64| {
        states
            .iter()
            .find(|(s, _)| (s - t).abs() < 1e-9)
            .map(|(_, x)| *x)
            .expect("a breakpoint")
    };
    // The latest sample delivered by t (the start's reading before any).
    let latest = |samples: &[f64], latency: f64, t: f64| {
        samples
            .iter()
            .rev()
            .find(|s| *s + latency <= t + 1e-9)
            .copied()
            .unwrap_or(0.0)
    };
    for (n, (eta, nu)) in law.seen.iter().enumerate() {
        let t = n as f64 * h;
        let sx = latest(&x_samples, 0.1, t);
        let su = latest(&u_samples, 0.02, t);
        let z_grid: Vec<f64> = (1..=n).map(|k| k as f64 * h).collect();
        let sz = latest(&z_grid, 0.06, t);
        let (ex, eu, ez) = (at(sx)[0], at(su)[6], at(sz)[2]);
        assert!(
            (eta[0] - ex).abs() < 1e-8,
            "t = {t}: x {} vs x({sx}) = {ex}",
            eta[0]
        );
        assert!(
            (nu[0] - eu).abs() < 1e-8,
            "t = {t}: u {} vs u({su}) = {eu}",
            nu[0]
        );
        assert!(
            (eta[2] - ez).abs() < 1e-8,
            "t = {t}: z {} vs z({sz}) = {ez}",
            eta[2]
        );
        // A channel without latency at the control rate is the state at t.
        assert!((eta[1] - at(t)[1]).abs() < 1e-8, "t = {t}: y");
    }
    assert_eq!(law.seen.len(), periods);
}
