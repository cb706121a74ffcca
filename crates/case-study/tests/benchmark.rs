//! The back-to-back benchmark: each baseline controller against an exact statement, the nominal
//! models, every cell of a (small) benchmark filled, determinism across thread counts, the
//! shipped gains reproduced by the written tuning procedure, and bad specs refused.

use case_study::Error;
use case_study::benchmark::{
    self, BenchmarkSpec, Condition, ControllerKind, DEFAULT_GAINS, DEFAULT_SPEC, Gains, LawGains,
    Objective, Prepared, SpecError,
};
use closed_loop::baselines::{
    AdaptiveSmc, CascadeGains, CascadePid, ComputedTorque, NominalSource, PidGains, PidLaw,
    SmcGains, nominal_model,
};
use closed_loop::scenario::{PathSpec, Scenario, Segment, VehicleSource};
use closed_loop::{ControlLaw, RunOptions, Stop, run_law};
use vehicle_dynamics::VehicleModel;

fn paper() -> Scenario {
    Scenario::paper().expect("the embedded scenario is valid")
}

fn hold_scenario(vehicle: &str, h: f64, duration: f64) -> Scenario {
    let mut spec = paper().spec().clone();
    spec.vehicle = VehicleSource::Builtin(vehicle.into());
    spec.controller.period = h;
    spec.path = PathSpec {
        start: [0.0, 0.0, 5.0, 0.0, 0.0, 0.0],
        segments: vec![Segment::Hold { duration }],
    };
    spec.initial_offset = [0.2, 0.0, 0.0, 0.0, 0.0, 0.0];
    Scenario::from_spec(spec, "test", None).unwrap_or_else(|e| panic!("{e}"))
}

fn steady_rmse(run: &closed_loop::RunResult, after: f64) -> f64 {
    let v: Vec<f64> = run
        .records
        .iter()
        .filter(|r| r.t >= after)
        .map(|r| (0..3).map(|i| (r.eta[i] - r.eta_r[i]).powi(2)).sum::<f64>())
        .collect();
    (v.iter().sum::<f64>() / v.len() as f64).sqrt()
}

/// Each baseline, given the Wu 2018 nominal model, flies the paper's manoeuvre on the von Benzon
/// plant to within a few centimetres (their tuned gains).
#[test]
fn every_baseline_flies_the_paper_manoeuvre_on_the_nominal_model_of_another_published_set() {
    let s = paper();
    let nominal = nominal_model(s.vehicle()).expect("nominal");
    assert_eq!(
        nominal.source,
        NominalSource::Published("bluerov2_heavy_wu2018".into())
    );
    let (v, m) = (&nominal.vehicle, *nominal.vehicle.mass_matrix());
    let laws: Vec<(&str, Box<dyn ControlLaw>, f64)> = vec![
        (
            "cascade",
            Box::new(CascadePid::new(&m, 0.1, &CascadeGains::from_bandwidth(3.0)).expect("valid")),
            0.02,
        ),
        (
            "pid",
            Box::new(PidLaw::new(v, m, 0.1, &PidGains::from_bandwidth(8.0)).expect("valid")),
            5e-3,
        ),
        (
            "computed torque",
            Box::new(
                ComputedTorque::new(v, m, 0.1, &PidGains::from_bandwidth(8.0)).expect("valid"),
            ),
            5e-3,
        ),
        (
            "smc",
            Box::new(AdaptiveSmc::new(v, m, 0.1, &SmcGains::from_bandwidth(5.0)).expect("valid")),
            0.03,
        ),
    ];
    for (name, mut law, bound) in laws {
        let run = run_law(&s, law.as_mut(), RunOptions::default()).expect("the loop builds");
        assert_eq!(run.outcome, Stop::Completed, "{name}");
        let e = steady_rmse(&run, 10.0);
        eprintln!("{name}: RMSE {e:.2e}");
        assert!(e < bound, "{name}: RMSE {e} ≥ {bound}");
    }
}

/// With the plant's own model and a short period, computed torque makes the error obey the
/// linear law ë + K_d ė + K_p e + K_i∫e = 0: the closed loop's surge error against that ODE
/// integrated independently (RK4 on the 3-state error system).
#[test]
fn computed_torque_with_the_exact_model_gives_the_linear_error_dynamics() {
    let s = hold_scenario("bluerov2_heavy_vonbenzon2022", 0.002, 6.0);
    let g = PidGains::from_bandwidth(2.0);
    let mut law =
        ComputedTorque::new(s.vehicle(), *s.vehicle().mass_matrix(), 0.002, &g).expect("valid");
    let run = run_law(&s, &mut law, RunOptions::default()).expect("the loop builds");
    assert_eq!(run.outcome, Stop::Completed);
    let (kp, kd, ki) = g.kp_kd_ki();
    // x = [∫e, e, ė], e(0) = 0.2, ė(0) = 0.
    let f = |x: [f64; 3]| [x[1], x[2], -ki * x[0] - kp * x[1] - kd * x[2]];
    let mut x = [0.0, 0.2, 0.0];
    let dt = 1e-4;
    let mut t = 0.0;
    let mut worst = 0.0f64;
    for r in &run.records {
        while t < r.t - 1e-12 {
            let k1 = f(x);
            let a = |k: [f64; 3], c: f64| core::array::from_fn(|i| x[i] + c * dt * k[i]);
            let k2 = f(a(k1, 0.5));
            let k3 = f(a(k2, 0.5));
            let k4 = f(a(k3, 1.0));
            for i in 0..3 {
                x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            t += dt;
        }
        worst = worst.max((r.eta[0] - r.eta_r[0] - x[1]).abs());
    }
    eprintln!("computed torque vs the linear law: {worst:.2e} m");
    // Zero-order hold at h = 2 ms: within 1 % of the 0.2 m initial error.
    assert!(
        worst < 1e-3,
        "largest deviation from the linear law: {worst} m"
    );
}

/// The sliding mode's switching gain stays in [0, k_max], grows while |s| is outside the
/// boundary layer and the state ends inside it.
#[test]
fn the_adaptive_smc_gain_is_bounded_and_the_state_reaches_the_boundary_layer() {
    let s = hold_scenario("bluerov2_heavy_vonbenzon2022", 0.1, 30.0);
    let nominal = nominal_model(s.vehicle()).expect("nominal");
    let g = SmcGains::from_bandwidth(3.0);
    let mut law =
        AdaptiveSmc::new(&nominal.vehicle, *nominal.vehicle.mass_matrix(), 0.1, &g).expect("valid");
    let run = run_law(&s, &mut law, RunOptions::default()).expect("the loop builds");
    assert_eq!(run.outcome, Stop::Completed);
    let k = law.switching_gain();
    assert!(k.iter().all(|x| (0.0..=g.k_max).contains(x)), "{k}");
    let last = run.records.last().expect("records");
    for i in 0..3 {
        let e = last.eta[i] - last.eta_r[i];
        let s_i = last.nu[i] + g.lambda * e; // heading 0, level: J = I
        assert!(s_i.abs() < g.boundary[i], "DOF {i}: |s| = {}", s_i.abs());
    }
}

/// The baselines use the scenario's vehicle: on the RexROV (no second published set) the
/// nominal model is the RexROV perturbed by the stated amount, and the PID with it holds station
/// (with a BlueROV2 nominal, as before, it never settled).
#[test]
fn on_another_vehicle_the_baselines_get_that_vehicles_nominal_model_and_settle() {
    let s = hold_scenario("rexrov_berg2012", 0.1, 60.0);
    let nominal = nominal_model(s.vehicle()).expect("nominal");
    assert_eq!(nominal.source, NominalSource::Perturbed);
    assert!(nominal.vehicle.name().contains("RexROV"));
    assert_ne!(nominal.vehicle.params(), s.vehicle().params());
    let mut pid = PidLaw::new(
        &nominal.vehicle,
        *nominal.vehicle.mass_matrix(),
        0.1,
        &PidGains::from_bandwidth(1.0),
    )
    .expect("valid");
    let run = run_law(&s, &mut pid, RunOptions::default()).expect("the loop builds");
    assert_eq!(run.outcome, Stop::Completed);
    let e = steady_rmse(&run, 40.0);
    eprintln!("RexROV PID: {e:.2e}");
    assert!(
        e < 0.01,
        "RexROV station keeping with its own nominal model: {e} m"
    );
}

fn small_spec() -> BenchmarkSpec {
    let mut spec = BenchmarkSpec::from_ron_str(DEFAULT_SPEC, "builtin").expect("parses");
    spec.controllers = vec![ControllerKind::SgPaper, ControllerKind::CascadePid];
    spec.trajectories.truncate(1);
    spec.trajectories[0].path = PathSpec {
        start: [0.0, 0.0, 2.0, 0.0, 0.0, 0.0],
        segments: vec![
            Segment::Hold { duration: 2.0 },
            Segment::Move {
                to: [2.0, 1.0, 4.0, 0.0, 0.0, 0.5],
                duration: 15.0,
            },
        ],
    };
    spec.warmup = 5.0;
    spec.runs = 6;
    spec.mass_errors = vec![0.5, 1.0, 3.0, 8.0];
    spec
}

fn gains() -> Gains {
    Gains::from_ron_str(DEFAULT_GAINS, "builtin gains").expect("parses")
}

/// Every cell of the table is a measurement: a row per controller × trajectory × condition, each
/// either flown with finite figures or stopped with a time and a cause; the same for 1 and 2
/// threads, bit for bit.
#[test]
fn every_cell_is_filled_and_the_table_does_not_depend_on_the_thread_count() {
    let p = Prepared::new(small_spec(), gains(), None).expect("valid");
    let one = benchmark::run(&p, 1, true).expect("runs");
    let two = benchmark::run(&p, 2, true).expect("runs");
    assert_eq!(one.rows.len(), 2 * Condition::ALL.len());
    for (a, b) in one.rows.iter().zip(&two.rows) {
        assert_eq!(format!("{:?}", a.metrics), format!("{:?}", b.metrics));
        assert_eq!(a.completed, b.completed);
    }
    // The robustness searches and the fronts too.
    assert_eq!(
        format!("{:?}", one.robustness),
        format!("{:?}", two.robustness)
    );
    assert_eq!(format!("{:?}", one.pareto), format!("{:?}", two.pareto));
    assert_eq!(one.robustness.len(), 2 * p.spec.trajectories.len());
    assert_eq!(one.pareto.len(), 2 * p.spec.bandwidths.len());
    for x in &one.robustness {
        if let Some(m) = x.delay_margin {
            assert!((0.0..=benchmark::MARGIN_LIMIT).contains(&m), "{x:?}");
        }
    }
    for row in &one.rows {
        let m = &row.metrics;
        match &m.diverged {
            None => {
                for x in [
                    m.rmse_position,
                    m.rmse_attitude,
                    m.max_error,
                    m.energy,
                    m.rms_thrust,
                    m.saturated,
                ] {
                    assert!(x.is_finite(), "{row:?}");
                }
            }
            Some((t, cause)) => assert!(t.is_finite() && !cause.is_empty(), "{row:?}"),
        }
        if row.condition == Condition::Uncertain {
            assert_eq!(row.runs, 6);
        }
        if row.condition == Condition::Realistic {
            assert_eq!(row.runs, benchmark::REALISTIC_SEEDS.len());
        }
    }
    // An M eight times too large is not tolerated; the range stops below it.
    for r in &one.mass_ranges {
        let (_, hi) = r.range.expect("the nominal M is tolerated");
        assert!(hi < 8.0, "{r:?}");
    }
    let md = benchmark::output::markdown(&p, &one);
    assert!(md.contains("| SG digital (paper) (M) |") && md.contains("cascade PID"));
    let csv = benchmark::output::csv(&p, &one);
    assert_eq!(csv.lines().count(), 1 + one.rows.len());
}

/// The shipped gains are what the written procedure gives: re-running it reproduces gains.ron
/// and gains_field.ron.
#[test]
fn the_shipped_gains_are_the_tuning_procedures_result() {
    let spec = BenchmarkSpec::from_ron_str(DEFAULT_SPEC, "builtin").expect("parses");
    let field = benchmark::tune::tune(&spec, None, 2, Objective::Field).expect("tunes");
    let shipped_field =
        Gains::from_ron_str(benchmark::DEFAULT_FIELD_GAINS, "builtin").expect("parses");
    assert_eq!(
        (field.laws, field.objective),
        (shipped_field.laws, Objective::Field),
        "re-run `benchmark --tune` and commit gains_field.ron"
    );
    let tuned = benchmark::tune::tune(&spec, None, 2, Objective::IdealLoop).expect("tunes");
    let shipped = gains();
    assert_eq!(
        tuned.laws, shipped.laws,
        "re-run `benchmark --tune` and commit gains.ron"
    );
    assert_eq!(tuned.objective, shipped.objective);
    assert_eq!(tuned.procedure, shipped.procedure);
    // The kept ω is the least cost of its grid.
    for l in &tuned.laws {
        let best = tuned
            .costs
            .iter()
            .filter(|c| c.controller == l.controller)
            .filter_map(|c| c.cost)
            .fold(f64::INFINITY, f64::min);
        let kept = tuned
            .costs
            .iter()
            .find(|c| c.controller == l.controller && c.bandwidth == l.bandwidth)
            .and_then(|c| c.cost)
            .expect("kept cost");
        assert_eq!(kept, best);
    }
}

/// The field a refused benchmark spec names (the test fails on any other error).
fn refused_field(e: &Error) -> &str {
    match e {
        Error::Spec(SpecError::Field { field, .. }) => field,
        other => panic!("not a field of the spec: {other:?}"),
    }
}

/// What the benchmark once ran and exited 0 on, with a table of failed cells: each refused
/// before anything runs, the error naming the file the value was written in, the field and the
/// value (the executable exits 2 on these).
#[test]
fn specs_and_gains_that_cannot_fly_are_refused_naming_their_file() {
    let spec = || {
        let mut s = small_spec();
        s.origin = "my_bench.ron".into();
        s
    };
    // A warm-up as long as the trajectory (17 s): no sample to measure.
    let mut s = spec();
    s.warmup = 17.0;
    let e = Prepared::new(s, gains(), None)
        .expect_err("refused")
        .to_string();
    assert!(
        e.starts_with("my_bench.ron: field `warmup`") && e.contains("17 s long"),
        "{e}"
    );
    // A reversed range, which montecarlo refuses: refused here by the same rule.
    let mut s = spec();
    s.uncertainty.added_mass = Some(monte_carlo::spec::Distribution::Uniform { lo: 1.3, hi: 0.7 });
    let e = Prepared::new(s, gains(), None)
        .expect_err("refused")
        .to_string();
    assert!(
        e.contains("my_bench.ron") && e.contains("uncertainty.added_mass"),
        "{e}"
    );
    // An RK4 plant with a zero substep.
    let mut s = spec();
    s.fast_plant = Some(closed_loop::scenario::Method::Rk4 { max_substep: 0.0 });
    let e = Prepared::new(s, gains(), None)
        .expect_err("refused")
        .to_string();
    assert!(e.starts_with("my_bench.ron: field `fast_plant`"), "{e}");
    // A NaN K_p, and a K_p beyond (38), in a gains file: the file and the controller named.
    for (k_p, needle) in [("NaN", "non-finite"), ("1e9", "(38)")] {
        let mut g = gains();
        g.origin = "my_gains.ron".into();
        for l in &mut g.laws {
            if let LawGains::SpeedGradient(sg) = &mut l.gains {
                sg.k_p = k_p.parse().expect("a number");
            }
        }
        let e = Prepared::new(small_spec(), g, None)
            .expect_err("refused")
            .to_string();
        assert!(e.starts_with("my_gains.ron: the gains of Sg"), "{e}");
        assert!(e.contains(needle), "{k_p}: {e}");
    }
}

#[test]
fn bad_benchmark_specs_and_gains_are_refused_with_the_field() {
    let base = small_spec();
    let mut s = base.clone();
    s.mass_errors = vec![0.5, 2.0];
    let e = Prepared::new(s, gains(), None).expect_err("refused");
    assert_eq!(refused_field(&e), "mass_errors");
    let e = e.to_string();
    assert!(
        e.contains("mass_errors") && e.contains("must contain 1"),
        "{e}"
    );
    let mut s = base.clone();
    s.runs = 0;
    let e = Prepared::new(s, gains(), None).expect_err("refused");
    assert_eq!(refused_field(&e), "runs");
    assert!(
        e.to_string().contains("`runs`") && e.to_string().contains("got 0"),
        "{e}"
    );
    let mut s = base.clone();
    s.uncertainty.controller_mass = base.uncertainty.added_mass.clone();
    let e = Prepared::new(s, gains(), None).expect_err("refused");
    assert_eq!(refused_field(&e), "uncertainty.controller_mass");
    let mut s = base;
    s.mass_error_row = 0.7;
    let e = Prepared::new(s, gains(), None).expect_err("refused");
    assert_eq!(refused_field(&e), "mass_error_row");
    assert!(e.to_string().contains("0.7"), "{e}");
    let e = Gains::from_ron_str(
        "(procedure: \"x\",\n laws: [ (controller: Nope) ])",
        "g.ron",
    )
    .expect_err("refused");
    assert!(
        matches!(&e, SpecError::Parse { origin, line: 2, .. } if origin == "g.ron"),
        "{e:?}"
    );
    assert!(e.to_string().starts_with("g.ron:2:"), "{e}");
    let wrong = Gains::from_ron_str(
        "(procedure: \"x\", laws: [(controller: SgPaper, bandwidth: 1.0, gains: Pid((omega: 1.0, zeta: 1.0, integral: 0.3)))])",
        "g.ron",
    )
    .expect("parses");
    let e = Prepared::new(small_spec(), wrong, None).expect_err("refused");
    assert!(
        matches!(
            &e,
            Error::Spec(SpecError::WrongGains {
                controller: ControllerKind::SgPaper,
                ..
            })
        ),
        "{e:?}"
    );
    assert!(
        e.to_string()
            .starts_with("g.ron: SgPaper has gains of another controller"),
        "the gains file named: {e}"
    );
    // A controller of the spec the gains file has no entry for: the file named.
    let mut none = gains();
    none.origin = "g.ron".into();
    none.laws
        .retain(|l| l.controller != ControllerKind::CascadePid);
    let e = Prepared::new(small_spec(), none, None).expect_err("refused");
    assert!(e.to_string() == "g.ron has no entry for CascadePid", "{e}");
    let e = BenchmarkSpec::from_ron_str("(name: 3)", "b.ron").expect_err("refused");
    assert!(matches!(&e, SpecError::Parse { line: 1, .. }), "{e:?}");
    assert!(e.to_string().starts_with("b.ron:1:"), "{e}");
    type Edit = fn(&mut BenchmarkSpec);
    let edits: [(&str, Edit); 6] = [
        ("bandwidths", |s| s.bandwidths = vec![1.0, f64::NAN]),
        ("warmup", |s| s.warmup = -1.0),
        ("tolerance", |s| s.tolerance = f64::INFINITY),
        ("runs", |s| s.runs = 1_000_000),
        ("mass_errors", |s| s.mass_errors = vec![1.0, 0.0]),
        ("controllers", |s| s.controllers.clear()),
    ];
    for (field, edit) in edits {
        let mut s = small_spec();
        edit(&mut s);
        let e = Prepared::new(s, gains(), None).expect_err("refused");
        assert_eq!(refused_field(&e), field, "{e}");
        assert!(
            e.to_string().contains(&format!("`{field}`")),
            "{field}: {e}"
        );
    }
}

/// The M given to every law is the nominal M times the factor: a law built with factor f holds
/// f·M (checked on the cascade PID, whose first output is linear in diag M).
#[test]
fn the_mass_factor_scales_the_m_a_law_is_given() {
    let p = Prepared::new(small_spec(), gains(), None).expect("valid");
    let s = &p.scenarios[0][0];
    let r = s.reference().at(0.0);
    let m = sg_adaptive::Measurement {
        eta: vehicle_dynamics::Eta::from_vector(
            r.eta.as_vector() + vehicle_dynamics::Vector6::repeat(0.05),
        ),
        nu: vehicle_dynamics::Nu::zeros(),
    };
    let tau = |f: f64| {
        let mut law = p.law(ControllerKind::CascadePid, f).expect("law");
        *law.step(0.0, &m, &r, &r).expect("step").tau.as_vector()
    };
    let (a, b) = (tau(1.0), tau(2.5));
    assert!((b - a * 2.5).amax() < 1e-9 * a.amax(), "{a} {b}");
}

/// The continuous analogue is the paper's law at h = 0.01 s (with Γ × (h₀/h)² = 100), and it
/// tracks about as much closer as the residual's ∝ h predicts.
#[test]
fn the_continuous_analogue_is_the_paper_law_at_a_tenth_of_the_period() {
    let spec = BenchmarkSpec::from_ron_str(DEFAULT_SPEC, "builtin").expect("parses");
    let nominal = nominal_model(paper().vehicle()).expect("nominal");
    let m = *nominal.vehicle.mass_matrix();
    let gains = ControllerKind::SgPaper.gains_for_bandwidth(3.0);
    let build = |kind| {
        benchmark::build_law(kind, &gains, &nominal.vehicle, &m, &spec.sg, spec.sg.period)
            .expect("valid")
    };
    assert_eq!(build(ControllerKind::SgPaper).period(), 0.1);
    assert_eq!(
        build(ControllerKind::SgFast).period(),
        benchmark::FAST_PERIOD
    );
    // The same law at h = 0.01 s flies the paper's manoeuvre ~10× closer (the residual ∝ h).
    let s = paper();
    let rmse = |kind| {
        let mut law = build(kind);
        let run = run_law(&s, law.as_mut(), RunOptions::default()).expect("the loop builds");
        assert_eq!(run.outcome, Stop::Completed, "{kind:?}");
        steady_rmse(&run, 10.0)
    };
    let (slow, fast) = (rmse(ControllerKind::SgPaper), rmse(ControllerKind::SgFast));
    assert!(fast < slow / 5.0, "h = 0.01 s: {fast}, h = 0.1 s: {slow}");
    // Gains of another controller are refused by name.
    let e = benchmark::build_law(
        ControllerKind::CascadePid,
        &gains,
        &nominal.vehicle,
        &m,
        &spec.sg,
        0.1,
    )
    .err()
    .expect("refused");
    assert!(
        matches!(
            &e,
            Error::Spec(SpecError::WrongGains {
                controller: ControllerKind::CascadePid,
                ..
            })
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("another controller"), "{e}");
}
