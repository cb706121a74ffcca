//! Field robustness of speed-gradient configurations on the benchmark's BlueROV2 Heavy (the
//! nominal model's M, the von Benzon plant): nominal RMSE, simulated delay margin, realistic
//! sensors, 5 Hz DVL, 2 m / 20° offset, against the linear margin.
//!
//! cargo run --release -p case-study --example field -- [K_p K_v T_a tau2_scale guard delay
//! from_mass reference_regressors attitude_factor restoring_factor]...
//!
//! Without arguments: the robust preset (K_p = K_v = FIELD_K when set; the velocity groups' γ =
//! FIELD_GAMMA with the restoring γ = FIELD_RESTORING, the guard e_g = FIELD_GUARD when set).
//! With arguments the velocity groups' γ is the paper's 200.
//!
//! Environment: FIELD_MASS_FACTOR (the controller's M × this), FIELD_D (the delay of the second
//! run, default 0.05 s), FIELD_PROFILE (print the RMSE per 10 s).
use case_study::benchmark::{self, BenchmarkSpec, Gains, Prepared};
use closed_loop::robustness::{self, LawFactory};
use closed_loop::scenario::{Scenario, TimingSpec};
use closed_loop::sensors::SensorSpec;
use closed_loop::{ControlLaw, SgLaw};
use sg_adaptive::{Controller, ControllerConfig, Gain};

/// The number in the environment variable `name`, if it is set and parses.
fn env_number(name: &str) -> Option<f64> {
    std::env::var(name).ok().and_then(|v| v.parse::<f64>().ok())
}

fn main() -> Result<(), robustness::FactoryError> {
    let spec = BenchmarkSpec::from_ron_str(benchmark::DEFAULT_SPEC, "spec")?;
    let gains = Gains::from_ron_str(benchmark::DEFAULT_GAINS, "gains")?;
    let p = Prepared::new(spec, gains, None)?;
    // FIELD_MASS_FACTOR: the controller is given this factor × the nominal model's M.
    let mass = *vehicle_dynamics::VehicleModel::mass_matrix(&p.nominal.vehicle)
        * env_number("FIELD_MASS_FACTOR").unwrap_or(1.0);
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().unwrap_or(f64::NAN))
        .collect();
    let mut configs = Vec::new();
    if !args.len().is_multiple_of(10) || args.iter().any(|a| !a.is_finite()) {
        return Err("give the configurations as groups of 10 numbers (see the doc comment)".into());
    }
    for c in args.chunks(10) {
        let mut cfg = ControllerConfig::paper();
        let r = c[8];
        cfg.gamma = sg_adaptive::GammaSpec::Grouped {
            coriolis: Gain::Scalar(200.0),
            linear_damping: Gain::Scalar(200.0),
            quadratic_damping: Gain::Scalar(200.0),
            restoring: Gain::MassScaled(20.0 * c[9]),
        };
        cfg.k_p = Gain::Diagonal([c[0], c[0], c[0], r * c[0], r * c[0], r * c[0]]);
        cfg.k_v = Gain::Diagonal([c[1], c[1], c[1], r * c[1], r * c[1], r * c[1]]);
        cfg.adaptation_time = (c[2] > 0.0).then_some(c[2]);
        cfg.tau2_scale = c[3];
        cfg.transient_guard = (c[4] > 0.0).then_some(c[4]);
        cfg.delay = c[5];
        if c[7] > 0.0 {
            cfg.regressors = sg_adaptive::RegressorPoint::Reference;
        }
        if c[6] > 0.0 {
            cfg.coriolis = sg_adaptive::CoriolisModel::FromMass;
        }
        configs.push(cfg);
    }
    if configs.is_empty() {
        let mut cfg = ControllerConfig::robust();
        if let Some(k) = env_number("FIELD_K") {
            cfg.k_p = Gain::Scalar(k);
            cfg.k_v = Gain::Scalar(k);
        }
        if let Some(g) = env_number("FIELD_GAMMA") {
            cfg.gamma = sg_adaptive::GammaSpec::Grouped {
                coriolis: Gain::Scalar(g),
                linear_damping: Gain::Scalar(g),
                quadratic_damping: Gain::Scalar(g),
                restoring: Gain::MassScaled(
                    env_number("FIELD_RESTORING")
                        .unwrap_or(sg_adaptive::config::ROBUST_RESTORING_GAMMA),
                ),
            };
        }
        if let Some(e) = env_number("FIELD_GUARD") {
            cfg.transient_guard = Some(e);
        }
        configs.push(cfg);
    }
    for cfg in configs {
        let make = |c: ControllerConfig| {
            move || -> Result<Box<dyn ControlLaw>, robustness::FactoryError> {
                Ok(Box::new(SgLaw::lean(Controller::new(&c, &mass)?)))
            }
        };
        let f = make(cfg.clone());
        let factory: &LawFactory<'_> = &f;
        let lin = match Controller::new(&cfg, &mass) {
            Ok(c) => c.margins(),
            Err(e) => {
                println!("refused: {e}");
                continue;
            }
        };
        println!(
            "K_p {:?} K_v {:?} T_a {:?} τ₂×{} guard {:?} delay {} {:?} {:?}: linear margin {:?}",
            cfg.k_p,
            cfg.k_v,
            cfg.adaptation_time,
            cfg.tau2_scale,
            cfg.transient_guard,
            cfg.delay,
            cfg.coriolis,
            cfg.regressors,
            lin.map(|m| m.delay_margin)
        );
        for traj in [0, 1, 2, 3] {
            let s: &Scenario = &p.scenarios[traj][0];
            let run = robustness::run_fresh(s, factory)?;
            let m = benchmark::metrics(&run, p.spec.warmup, &p.layout);
            if std::env::var("FIELD_PROFILE").is_ok() {
                for w in run.records.chunks(100) {
                    let e = w.iter().map(|r| r.eta_err * r.eta_err).sum::<f64>() / w.len() as f64;
                    print!("{:.0}:{:.1e} ", w[0].t, e.sqrt());
                }
                println!();
            }
            let margin = robustness::simulated_delay_margin(s, factory, 0.4);
            let delay = env_number("FIELD_D").unwrap_or(0.05);
            let d = s
                .with_spec(|sp| sp.timing = TimingSpec::delay(delay))
                .map_err(|e| e.to_string())?;
            let r05 = robustness::run_fresh(&d, factory)?;
            if std::env::var("FIELD_PROFILE").is_ok() {
                for w in r05.records.chunks(50) {
                    let e = w.iter().map(|r| r.eta_err * r.eta_err).sum::<f64>() / w.len() as f64;
                    print!("{:.0}:{:.1e} ", w[0].t, e.sqrt());
                }
                println!();
                for r in r05.records.iter().rev().take(4) {
                    let e: Vec<String> = (0..6)
                        .map(|i| format!("{:+.2e}", r.eta[i] - r.eta_r[i]))
                        .collect();
                    println!(
                        "   t {:.1} e {:?} tau {:?}",
                        r.t,
                        e,
                        r.tau.map(|x| (x * 100.0).round() / 100.0)
                    );
                }
            }
            let m05 = benchmark::metrics(&r05, p.spec.warmup, &p.layout);
            let noisy = &p.scenarios[traj][2];
            let mut real = Vec::new();
            for seed in 1..=3 {
                let n = noisy
                    .with_spec(|sp| sp.sensors = Some(SensorSpec::realistic(seed)))
                    .map_err(|e| e.to_string())?;
                let r = robustness::run_fresh(&n, factory)?;
                let mm = benchmark::metrics(&r, p.spec.warmup, &p.layout);
                real.push(if robustness::completed(&r) {
                    format!("{:.3}", mm.rmse_position)
                } else {
                    "X".into()
                });
            }
            let mut sensors = SensorSpec::typical(1.0, 7);
            sensors.nu_rate = [5.0, 5.0, 5.0, 0.0, 0.0, 0.0];
            let dvl = noisy
                .with_spec(|sp| sp.sensors = Some(sensors))
                .map_err(|e| e.to_string())?;
            let rd = robustness::run_fresh(&dvl, factory)?;
            let offset = robustness::largest_initial_offset(
                s,
                factory,
                [
                    std::f64::consts::FRAC_1_SQRT_2,
                    std::f64::consts::FRAC_1_SQRT_2,
                    0.0,
                    0.0,
                    0.0,
                    10f64.to_radians(),
                ],
                4.0,
            );
            println!(
                "  traj {traj}: RMSE {:.2e} ({}), δ=0.05 RMSE {:.2e} ({}), margin {:?}, realistic {:?}, 5 Hz DVL {} ({:.3}), offset ×(1 m, 10°) {:?}",
                m.rmse_position,
                m.completed(),
                m05.rmse_position,
                m05.completed(),
                margin,
                real,
                robustness::completed(&rd),
                benchmark::metrics(&rd, p.spec.warmup, &p.layout).rmse_position,
                offset
            );
        }
    }
    Ok(())
}
