//! Benchmarks (divan): one controller step (s = 1 and s = 4; with its diagnostics, `step`, and
//! without, `step_lean`), one exact plant period, the
//! Adams-Bashforth prediction, one closed-loop step and one full case-study run. The allocation
//! profiler shows that the per-step paths allocate nothing.
//!
//! `cargo xtask bench` (or `cargo bench -p case-study --bench steps`). Not part of CI.

use ab_sampled::{AbModel, ExactSampler, InputModel, Method, sample_plant};
use closed_loop::{RunOptions, Scenario, run_scenario};
use divan::{Bencher, black_box};
use sg_adaptive::{Controller, ControllerConfig, Gain, Measurement, ReferencePoint};
use vehicle_dynamics::{Eta, Nu, Plant, State, Tau, VehicleModel};

#[global_allocator]
static ALLOC: divan::AllocProfiler = divan::AllocProfiler::system();

fn main() {
    divan::main();
}

fn scenario() -> Scenario {
    Scenario::paper().expect("the embedded scenario is valid")
}

fn state() -> State {
    State::new(
        Eta::new(1.0, 2.0, 10.0, 0.05, -0.05, 0.5),
        Nu::new(0.4, 0.05, 0.2, 0.02, -0.03, 0.1),
    )
}

/// The controller and the plant state after 25 s of the real closed loop (histories full, U
/// adapted, the vehicle in a transect), and the time.
fn warm_loop(order: usize) -> (Controller, State, Scenario, f64) {
    let s = scenario();
    let mut cfg: ControllerConfig = s.spec().controller.clone();
    cfg.order = order;
    if order > 1 {
        cfg.period = 0.05;
        cfg.input_model = InputModel::ZeroOrderHold;
        cfg.k_p = Gain::Scalar(2.0);
        cfg.k_v = Gain::Scalar(5.0);
    }
    let h = cfg.period;
    let mut c = Controller::new(&cfg, s.controller_mass()).expect("valid");
    let plant = Plant::new(s.vehicle());
    let sampler = ab_sampled::ExactSampler {
        method: s.spec().plant,
    };
    let r0 = s.reference().at(0.0);
    let mut x = State::new(r0.eta, Nu::zeros());
    let steps = (25.0 / h) as usize;
    for k in 0..steps {
        let t = k as f64 * h;
        let m = Measurement {
            eta: x.eta,
            nu: x.nu,
        };
        let tau = c
            .step(&m, &s.reference().at(t), &s.reference().at(t + h))
            .expect("step")
            .tau;
        x = sampler.advance(&plant, t, &x, &tau, h).expect("plant");
    }
    (c, x, s, steps as f64 * h)
}

/// The warm controller, its measurement and the reference at t and t + h.
fn warm_step(order: usize) -> (Controller, Measurement, ReferencePoint, ReferencePoint) {
    let (c, x, s, t) = warm_loop(order);
    let h = c.period();
    let m = Measurement {
        eta: x.eta,
        nu: x.nu,
    };
    (c, m, s.reference().at(t), s.reference().at(t + h))
}

#[divan::bench(args = [1, 4])]
fn controller_step(bencher: Bencher, order: usize) {
    let (c, m, r0, r1) = warm_step(order);
    bencher
        .with_inputs(|| c.clone())
        .bench_local_refs(|c| black_box(c.step(black_box(&m), &r0, &r1)).map(|o| o.tau));
}

/// The same step without the diagnostics (`Controller::step_lean`): the same τ, bit for bit.
#[divan::bench(args = [1, 4])]
fn controller_step_lean(bencher: Bencher, order: usize) {
    let (c, m, r0, r1) = warm_step(order);
    bencher
        .with_inputs(|| c.clone())
        .bench_local_refs(|c| black_box(c.step_lean(black_box(&m), &r0, &r1)).map(|o| o.tau));
}

fn samplers() -> [(&'static str, ExactSampler); 4] {
    [
        ("dop853_3e-13", ExactSampler::default()),
        (
            "dormand_prince_1e-12",
            ExactSampler {
                method: Method::DormandPrince { tolerance: 1e-12 },
            },
        ),
        (
            "dormand_prince_1e-10",
            ExactSampler {
                method: Method::DormandPrince { tolerance: 1e-10 },
            },
        ),
        (
            "rk4_0.02",
            ExactSampler {
                method: Method::Rk4 { max_substep: 0.02 },
            },
        ),
    ]
}

#[divan::bench(args = ["dop853_3e-13", "dormand_prince_1e-12", "dormand_prince_1e-10", "rk4_0.02"])]
fn plant_period(bencher: Bencher, which: &str) {
    let s = scenario();
    let plant = Plant::new(s.vehicle());
    let sampler = samplers()
        .into_iter()
        .find(|(n, _)| *n == which)
        .map(|(_, x)| x)
        .expect("known");
    let x = state();
    let tau = Tau::new(30.0, 2.0, 40.0, 0.1, -0.5, 0.2);
    bencher.bench_local(|| {
        black_box(sampler.advance(&plant, 0.0, black_box(&x), &tau, 0.1)).map(|x| x.nu.u())
    });
}

#[divan::bench(args = [1, 4])]
fn ab_prediction(bencher: Bencher, order: usize) {
    let s = scenario();
    let plant = Plant::new(s.vehicle());
    let mut model = AbModel::<6>::new(order, 0.1, InputModel::ZeroOrderHold).expect("valid");
    let x = state();
    let sample = sample_plant(&plant, 0.0, &x).expect("regular");
    let u =
        s.vehicle().inverse_mass_matrix() * Tau::new(30.0, 2.0, 40.0, 0.1, -0.5, 0.2).as_vector();
    for _ in 0..order {
        model.commit(&sample, &u);
    }
    bencher.bench_local(|| {
        black_box(model.stage(black_box(&sample)).predict(black_box(&u)))
            .nu
            .u()
    });
}

/// One closed-loop period of the case study at t = 25 s (descent): the controller step (with its
/// adaptation) and the exact plant period.
#[divan::bench(args = ["dop853_3e-13", "dormand_prince_1e-12", "dormand_prince_1e-10", "rk4_0.02"])]
fn closed_loop_step(bencher: Bencher, which: &str) {
    let (c, x, s, t) = warm_loop(1);
    let plant = Plant::new(s.vehicle());
    let sampler = samplers()
        .into_iter()
        .find(|(n, _)| *n == which)
        .map(|(_, x)| x)
        .expect("known");
    let (r0, r1) = (s.reference().at(t), s.reference().at(t + 0.1));
    bencher.with_inputs(|| c.clone()).bench_local_refs(|c| {
        let m = Measurement {
            eta: x.eta,
            nu: x.nu,
        };
        let tau = c
            .step(&m, &r0, &r1)
            .map(|o| o.tau)
            .unwrap_or_else(|_| Tau::zeros());
        black_box(sampler.advance(&plant, t, black_box(&x), &tau, 0.1)).map(|x| x.nu.u())
    });
}

/// The whole 205 s case study (2050 periods, records included), with the case study's plant
/// integrator (DOP853 at 3e-13).
#[divan::bench(sample_count = 10)]
fn full_case_study_run(bencher: Bencher) {
    let s = scenario();
    bencher.bench_local(|| {
        black_box(run_scenario(&s, RunOptions::default())).map(|r| r.records.len())
    });
}

/// One estimator step (`sg_adaptive::estimation`), kinematic and model-based, all channels fresh.
#[divan::bench(args = ["kinematic", "model"])]
fn estimator_step(bencher: Bencher, kind: &str) {
    use sg_adaptive::estimation::{Estimator, EstimatorConfig, EstimatorKind, Reading};
    let kind = if kind == "model" {
        EstimatorKind::Model
    } else {
        EstimatorKind::Kinematic
    };
    let mut est = Estimator::new(
        &EstimatorConfig {
            kind,
            measurement_sigma: [0.01; 12],
            acceleration_sigma: [1.0; 6],
            delayed: false,
            bias_walk: None,
        },
        0.1,
    )
    .expect("valid");
    let x = state();
    let reading = Reading::all_fresh(x.eta, x.nu);
    let prediction = Some((x.eta, x.nu));
    let _ = est.estimate(&reading, prediction);
    bencher.bench_local(|| black_box(est.estimate(black_box(&reading), black_box(prediction))));
}

/// One step of the force-input filter (three states per DOF, the applied M⁻¹τ as input).
#[divan::bench]
fn estimator_step_force_input(bencher: Bencher) {
    use sg_adaptive::estimation::{ForceInputFilter, Reading};
    let mut f = ForceInputFilter::new(&[0.01; 12], &[0.01; 6], &[0.05; 6], 0.1).expect("valid");
    let x = state();
    let reading = Reading::all_fresh(x.eta, x.nu);
    let input = Some(vehicle_dynamics::Vector6::new(
        0.5, -0.2, 0.1, 0.0, 0.05, -0.02,
    ));
    let _ = f.estimate(&reading, input);
    bencher.bench_local(|| black_box(f.estimate(black_box(&reading), black_box(input))));
}
