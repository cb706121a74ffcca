//! The exact sampler's own error per period along the case-study trajectory, for several
//! integrators: each period of the closed loop is integrated again with Dormand–Prince at 1e-15
//! from the same state and input, and the difference is taken.
//!
//! `cargo run --release -p case-study --example plant_accuracy`

use ab_sampled::{ExactSampler, Method};
use closed_loop::{RunOptions, Scenario, run_scenario};
use vehicle_dynamics::{Eta, Nu, Plant, State, Tau};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let s = Scenario::paper()?;
    let run = run_scenario(&s, RunOptions::default())?;
    let plant = Plant::new(s.vehicle());
    let h = s.spec().controller.period;
    let reference = ExactSampler {
        method: Method::DormandPrince { tolerance: 1e-15 },
    };
    println!(
        "{:<22} {:>14} {:>14} {:>12}",
        "integrator", "max error", "median error", "µs/period"
    );
    for (name, m) in [
        ("DOP853 1e-13", Method::Dop853 { tolerance: 1e-13 }),
        ("DOP853 3e-13", Method::Dop853 { tolerance: 3e-13 }),
        ("DOP853 5e-13", Method::Dop853 { tolerance: 5e-13 }),
        ("DOP853 1e-12", Method::Dop853 { tolerance: 1e-12 }),
        ("DOP853 1e-11", Method::Dop853 { tolerance: 1e-11 }),
        ("DOP853 1e-10", Method::Dop853 { tolerance: 1e-10 }),
        ("DOP853 1e-9", Method::Dop853 { tolerance: 1e-9 }),
        (
            "Dormand–Prince 1e-12",
            Method::DormandPrince { tolerance: 1e-12 },
        ),
        (
            "Dormand–Prince 3e-12",
            Method::DormandPrince { tolerance: 3e-12 },
        ),
        (
            "Dormand–Prince 5e-12",
            Method::DormandPrince { tolerance: 5e-12 },
        ),
        (
            "Dormand–Prince 1e-11",
            Method::DormandPrince { tolerance: 1e-11 },
        ),
        (
            "Dormand–Prince 1e-10",
            Method::DormandPrince { tolerance: 1e-10 },
        ),
        ("RK4, 0.01 s substeps", Method::Rk4 { max_substep: 0.01 }),
        ("RK4, 0.02 s substeps", Method::Rk4 { max_substep: 0.02 }),
    ] {
        let sampler = ExactSampler { method: m };
        let mut errs = Vec::with_capacity(run.records.len());
        let started = std::time::Instant::now();
        let mut cost = std::time::Duration::ZERO;
        for r in &run.records {
            let x = State::new(Eta::from(r.eta), Nu::from(r.nu));
            let tau = Tau::from(r.tau);
            let t0 = std::time::Instant::now();
            let a = sampler.advance(&plant, r.t, &x, &tau, h)?;
            cost += t0.elapsed();
            let b = reference.advance(&plant, r.t, &x, &tau, h)?;
            errs.push((a.to_vector() - b.to_vector()).amax());
        }
        let _ = started;
        errs.sort_by(f64::total_cmp);
        println!(
            "{name:<22} {:>14.2e} {:>14.2e} {:>12.2}",
            errs[errs.len() - 1],
            errs[errs.len() / 2],
            cost.as_secs_f64() / errs.len() as f64 * 1e6
        );
    }
    Ok(())
}
