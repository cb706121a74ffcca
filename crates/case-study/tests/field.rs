//! The field conditions as pass/fail criteria for the `robust` preset (and the `paper` preset's
//! brittleness, stated as numbers): input delay, realistic sensors, a slow DVL, large initial
//! errors, the linear margin against the simulated one. The benchmark's BlueROV2 Heavy: the von
//! Benzon plant, the controller given the Wu 2018 M (its nominal model).

use case_study::benchmark::{self, BenchmarkSpec, Gains, Prepared};
use closed_loop::robustness::{self, LawFactory};
use closed_loop::scenario::{Scenario, TimingSpec};
use closed_loop::sensors::SensorSpec;
use closed_loop::{ControlLaw, SgLaw};
use sg_adaptive::{Controller, ControllerConfig};
use std::sync::OnceLock;
use vehicle_dynamics::{Matrix6, VehicleModel};

const MANOEUVRE: usize = 0;
const STATION: usize = 3;

fn prepared() -> &'static Prepared {
    static P: OnceLock<Prepared> = OnceLock::new();
    P.get_or_init(|| {
        let spec = BenchmarkSpec::from_ron_str(benchmark::DEFAULT_SPEC, "spec").expect("spec");
        let gains = Gains::from_ron_str(benchmark::DEFAULT_GAINS, "gains").expect("gains");
        Prepared::new(spec, gains, None).expect("valid")
    })
}

fn factory(
    config: ControllerConfig,
    mass: Matrix6,
) -> impl Fn() -> Result<Box<dyn ControlLaw>, robustness::FactoryError> + Sync {
    move || {
        let c = Controller::new(&config, &mass)?;
        Ok(Box::new(SgLaw::lean(c)) as Box<dyn ControlLaw>)
    }
}

fn nominal_mass() -> Matrix6 {
    *prepared().nominal.vehicle.mass_matrix()
}

fn rmse(s: &Scenario, make: &LawFactory<'_>) -> (bool, f64) {
    let p = prepared();
    let run = robustness::run_fresh(s, make).expect("law");
    let m = benchmark::metrics(&run, p.spec.warmup, &p.layout);
    (robustness::flies(&run), m.rmse_position)
}

/// 2 m horizontally and 20° of heading, per unit of scale.
const OFFSET: [f64; 6] = [
    std::f64::consts::FRAC_1_SQRT_2,
    std::f64::consts::FRAC_1_SQRT_2,
    0.0,
    0.0,
    0.0,
    0.174_532_925_199_432_95,
];

#[test]
fn robust_flies_the_field_conditions_on_the_bluerov2() {
    let p = prepared();
    let make = factory(ControllerConfig::robust(), nominal_mass());
    let linear = Controller::new(&ControllerConfig::robust(), &nominal_mass())
        .expect("valid")
        .margins()
        .and_then(|m| m.delay_margin)
        .expect("rated");
    // The target on the manoeuvre: nominal RMSE ≤ 2e-3 m with the margin ≥ 0.15 s.
    for (traj, max_rmse) in [(MANOEUVRE, 2e-3), (STATION, 1e-3)] {
        let s = &p.scenarios[traj][0];
        let (ok, e) = rmse(s, &make);
        println!("traj {traj}: nominal RMSE {e:.3e}");
        assert!(ok && e <= max_rmse, "traj {traj}: RMSE {e}");
        for delay in [0.05, 0.15] {
            let d = s
                .with_spec(|sp| sp.timing = TimingSpec::delay(delay))
                .expect("valid delay");
            let (ok, e) = rmse(&d, &make);
            println!("traj {traj}: δ = {delay}: RMSE {e:.3e}");
            assert!(ok, "traj {traj}: does not fly a {delay} s delay");
        }
        let margin = robustness::simulated_delay_margin(s, &make, 0.4).expect("flies at 0");
        println!("traj {traj}: simulated delay margin {margin:.4} s, linear {linear:.4} s");
        assert!(margin >= 0.15, "traj {traj}: margin {margin}");
        // The linear figure is conservative (the vehicle's own damping is not in it), and
        // within 30 % on the manoeuvre.
        assert!(linear <= 1.3 * margin, "linear {linear} vs {margin}");
        if traj == MANOEUVRE {
            assert!(
                (linear / margin - 1.0).abs() <= 0.3,
                "linear {linear} vs {margin}"
            );
        }
        for seed in 1..=3 {
            let n = p.scenarios[traj][2]
                .with_spec(|sp| sp.sensors = Some(SensorSpec::realistic_stamped(seed)))
                .expect("valid sensors");
            let run = robustness::run_fresh(&n, &make).expect("law");
            let m = benchmark::metrics(&run, p.spec.warmup, &p.layout);
            println!(
                "traj {traj}: realistic sensors, seed {seed}: RMSE {:.3}",
                m.rmse_position
            );
            assert!(
                robustness::completed(&run) && m.rmse_position < 0.15,
                "seed {seed}: {m:?}"
            );
        }
        let mut sensors = SensorSpec::typical(1.0, 7);
        sensors.nu_rate = [5.0, 5.0, 5.0, 0.0, 0.0, 0.0];
        sensors.nu_phase = [closed_loop::sensors::DVL_PHASE; 6];
        sensors.nu_phase[3..].fill(0.0);
        sensors.nu_latency[..3].fill(closed_loop::sensors::DVL_LATENCY);
        let dvl = p.scenarios[traj][2]
            .with_spec(|sp| sp.sensors = Some(sensors))
            .expect("valid sensors");
        let run = robustness::run_fresh(&dvl, &make).expect("law");
        let m = benchmark::metrics(&run, p.spec.warmup, &p.layout);
        println!("traj {traj}: 5 Hz DVL: RMSE {:.4}", m.rmse_position);
        assert!(
            robustness::completed(&run) && m.rmse_position < 0.05,
            "{m:?}"
        );
    }
}

#[test]
fn a_declared_delay_equal_to_the_true_one_keeps_the_accuracy() {
    let p = prepared();
    let s = &p.scenarios[MANOEUVRE][0];
    let none = {
        let mut config = ControllerConfig::robust();
        config.delay = 0.0;
        config
    };
    let declared = {
        let mut config = ControllerConfig::robust();
        config.delay = 0.05;
        config
    };
    let (ok0, e0) = rmse(s, &factory(none, nominal_mass()));
    let d = s
        .with_spec(|sp| sp.timing = TimingSpec::delay(0.05))
        .expect("valid delay");
    let (ok1, e1) = rmse(&d, &factory(declared, nominal_mass()));
    println!("no delay: {e0:.3e}; 0.05 s declared and true: {e1:.3e}");
    assert!(ok0 && ok1 && e1 <= 1.5 * e0, "{e1} vs {e0}");
}

#[test]
fn robust_recovers_from_two_metres_and_twenty_degrees_on_both_vehicles() {
    let p = prepared();
    let make = factory(ControllerConfig::robust(), nominal_mass());
    let s = &p.scenarios[STATION][0];
    let k = robustness::largest_initial_offset(s, &make, OFFSET, 2.0).expect("flies");
    println!("BlueROV2: recovers from ×{k} of (2 m, 20°)");
    assert!(k >= 2.0, "{k}");
    // The RexROV (1.9 t): the same preset, gains per unit mass; the controller knows its M.
    let mut spec = p.spec.clone();
    spec.vehicle = closed_loop::scenario::VehicleSource::Builtin("rexrov_berg2012".into());
    let traj = &spec.trajectories[STATION];
    let rex = benchmark::trajectory_scenario(&spec, traj, false, false, None).expect("valid");
    let rex_mass = *rex.vehicle().mass_matrix();
    let make = factory(ControllerConfig::robust(), rex_mass);
    let k = robustness::largest_initial_offset(&rex, &make, OFFSET, 2.0).expect("flies");
    println!("RexROV: recovers from ×{k} of (2 m, 20°)");
    assert!(k >= 2.0, "{k}");
}

#[test]
fn the_paper_preset_is_brittle_as_stated() {
    let p = prepared();
    let make = factory(ControllerConfig::paper(), nominal_mass());
    let s = &p.scenarios[MANOEUVRE][0];
    let margin = robustness::simulated_delay_margin(s, &make, 0.4).expect("flies at 0");
    println!("paper preset: simulated delay margin {margin:.4} s");
    assert!(margin < 0.06, "{margin}");
}

/// The shipped field scenario (robust preset by name, 50 ms + 20 ms jitter of input delay, the
/// realistic sensors with a DVL on its own clock, a 1.3 m / 11° start) flies: the start-up joins
/// the path within its 5 s, and the error then stays at the USBL's noise level.
#[test]
fn the_field_scenario_file_flies() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/field.ron");
    let s = Scenario::from_file(std::path::Path::new(path)).expect("valid");
    assert_eq!(s.spec().controller.name.as_deref(), Some("robust"));
    let run = closed_loop::run_scenario(
        &s,
        closed_loop::RunOptions {
            duration: None,
            lean: true,
        },
    )
    .expect("runs");
    assert_eq!(run.outcome, closed_loop::Stop::Completed);
    assert!(run.records[0].eta_err > 1.2, "the start is off the path");
    let after = |t0: f64| {
        run.records
            .iter()
            .filter(|r| r.t >= t0)
            .map(|r| r.eta_err)
            .fold(0.0, f64::max)
    };
    assert!(after(10.0) < 0.3, "max ‖η̃‖ after 10 s: {}", after(10.0));
    let mut late: Vec<f64> = run
        .records
        .iter()
        .filter(|r| r.t >= 20.0)
        .map(|r| r.eta_err)
        .collect();
    late.sort_by(f64::total_cmp);
    let median = late[late.len() / 2];
    assert!(median < 0.1, "median ‖η̃‖ after 20 s: {median}");
}

/// A field default must survive the M a user has: the added mass is estimated, not known. The
/// robust preset flies the manoeuvre with the controller given 0.5 × and 1.5 × the nominal
/// model's M, and keeps a delay margin (measured: 0.031 s at 0.5 ×, where its gains are halved;
/// 0.116 s at 1.5 ×).
#[test]
fn robust_tolerates_the_controllers_mass_off_by_half_either_way() {
    let p = prepared();
    let s = &p.scenarios[MANOEUVRE][0];
    for (factor, least_margin) in [(0.5, 0.05), (1.5, 0.12)] {
        let make = factory(ControllerConfig::robust(), nominal_mass() * factor);
        let (ok, e) = rmse(s, &make);
        let margin = robustness::simulated_delay_margin(s, &make, 0.4);
        println!("M × {factor}: RMSE {e:.3e}, simulated delay margin {margin:?}");
        assert!(ok && e < 1e-2, "M × {factor}: RMSE {e}");
        assert!(
            margin.is_some_and(|m| m >= least_margin),
            "M × {factor}: margin {margin:?}"
        );
    }
}
