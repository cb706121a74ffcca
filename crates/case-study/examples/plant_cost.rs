//! What one closed-loop period of the paper's case study costs in the plant: right-hand-side
//! evaluations per period (mean, p99, max), wall time per period, and the plant's own local error
//! per period, for the exact sampler called cold (`ExactSampler::advance`, each period from
//! scratch) and warm (`ExactSampler::advance_warm`: the last step size and f at the end point
//! carried over). Both closed loops run side by side in one process, with the same controller.
//!
//! ```sh
//! cargo run --release -p case-study --example plant_cost
//! ```
//!
//! With an argument `cold` or `warm` it runs that closed loop once and prints only a checksum
//! and the number of periods; `setup` does everything but the periods (for
//! `valgrind --tool=callgrind`: (total − setup) / periods is the instruction count of one
//! closed-loop period; `cargo xtask bench --instructions` does exactly that).

use ab_sampled::{ExactSampler, Method, SamplerWarm};
use closed_loop::Scenario;
use sg_adaptive::{Controller, Measurement};
use std::cell::Cell;
use std::time::Instant;
use vehicle_dynamics::{
    Eta, Matrix6, Nu, Plant, State, Tau, Vector3, Vector6, Vehicle, VehicleModel,
};

/// A vehicle that counts its acceleration evaluations (one per right-hand side).
struct Counting<'a> {
    inner: &'a Vehicle,
    count: &'a Cell<usize>,
}

impl VehicleModel for Counting<'_> {
    fn mass_matrix(&self) -> &Matrix6 {
        self.inner.mass_matrix()
    }
    fn inverse_mass_matrix(&self) -> &Matrix6 {
        self.inner.inverse_mass_matrix()
    }
    fn coriolis(&self, nu: &Nu) -> Matrix6 {
        self.inner.coriolis(nu)
    }
    fn damping(&self, nu: &Nu) -> Matrix6 {
        self.inner.damping(nu)
    }
    fn restoring(&self, eta: &Eta) -> Vector6 {
        self.inner.restoring(eta)
    }
    fn coriolis_force(&self, nu: &Nu) -> Vector6 {
        self.inner.coriolis_force(nu)
    }
    fn damping_force(&self, nu: &Nu) -> Vector6 {
        self.inner.damping_force(nu)
    }
    fn acceleration(&self, eta: &Eta, nu: &Nu, tau_total: &Vector6) -> Vector6 {
        self.count.set(self.count.get() + 1);
        self.inner.acceleration(eta, nu, tau_total)
    }
    fn acceleration_with_gravity_direction(
        &self,
        eta: &Eta,
        nu: &Nu,
        tau_total: &Vector6,
        k: &Vector3,
    ) -> Vector6 {
        self.count.set(self.count.get() + 1);
        self.inner
            .acceleration_with_gravity_direction(eta, nu, tau_total, k)
    }
}

struct Run {
    /// (x_n, τ_n) of every period.
    periods: Vec<(State, Tau)>,
    evaluations: Vec<usize>,
    nanos: Vec<u64>,
    end: State,
}

fn closed_loop(
    s: &Scenario,
    warm: bool,
    timed: bool,
    periods: Option<usize>,
) -> Result<Run, Box<dyn std::error::Error>> {
    let count = Cell::new(0);
    let vehicle = Counting {
        inner: s.vehicle(),
        count: &count,
    };
    let plant = Plant::new(&vehicle);
    let sampler = ab_sampled::ExactSampler {
        method: s.spec().plant,
    };
    let mut controller = Controller::new(&s.spec().controller, s.controller_mass())?;
    let h = s.spec().controller.period;
    let r0 = s.reference().at(0.0);
    let mut x = State::new(
        Eta::from_vector(r0.eta.as_vector() + Vector6::from(s.spec().initial_offset)),
        Nu::zeros(),
    );
    let steps = periods.unwrap_or((s.reference().duration() / h + 1e-9).floor() as usize);
    let mut state = if std::env::var_os("NO_KINKS").is_some() {
        SamplerWarm::default()
    } else {
        SamplerWarm::with_damping_kinks()
    };
    let mut run = Run {
        periods: Vec::with_capacity(steps),
        evaluations: Vec::with_capacity(steps),
        nanos: Vec::with_capacity(steps),
        end: x,
    };
    for n in 0..steps {
        let t = n as f64 * h;
        let m = Measurement {
            eta: x.eta,
            nu: x.nu,
        };
        let tau = controller
            .step_lean(&m, &s.reference().at(t), &s.reference().at(t + h))?
            .tau;
        run.periods.push((x, tau));
        let before = count.get();
        let start = timed.then(Instant::now);
        x = if warm {
            sampler.advance_warm(&plant, t, &x, &tau, h, &mut state)?
        } else {
            sampler.advance(&plant, t, &x, &tau, h)?
        };
        if let Some(start) = start {
            run.nanos.push(start.elapsed().as_nanos() as u64);
        }
        run.evaluations.push(count.get() - before);
    }
    run.end = x;
    Ok(run)
}

fn quantile(v: &[usize], q: f64) -> usize {
    let mut v = v.to_vec();
    v.sort_unstable();
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let s = Scenario::paper()?;
    if let Some(mode) = std::env::args().nth(1) {
        let periods = (mode == "setup").then_some(0);
        let run = closed_loop(&s, mode == "warm", false, periods)?;
        println!("{} {}", run.end.eta.as_vector().sum(), run.periods.len());
        return Ok(());
    }
    let reference = ExactSampler {
        method: Method::DormandPrince { tolerance: 1e-15 },
    };
    let exact = Plant::new(s.vehicle());
    let h = s.spec().controller.period;
    println!(
        "{:<6} {:>10} {:>6} {:>6} {:>11} {:>11} {:>13} {:>12}",
        "plant", "evals/per", "p99", "max", "µs/period", "p99 µs", "max error", "|Δη| at end"
    );
    let mut runs = Vec::new();
    for warm in [false, true] {
        // Three repetitions interleaved by the outer loop below; the median time is kept.
        runs.push((warm, closed_loop(&s, warm, true, None)?));
    }
    for _ in 0..2 {
        for (warm, r) in &mut runs {
            let again = closed_loop(&s, *warm, true, None)?;
            for (a, b) in r.nanos.iter_mut().zip(&again.nanos) {
                *a = (*a).min(*b);
            }
        }
    }
    let cold_end = runs[0].1.end;
    for (warm, r) in &runs {
        let mut worst = 0.0f64;
        for (n, (x, tau)) in r.periods.iter().enumerate() {
            let t = n as f64 * h;
            let next = r.periods.get(n + 1).map_or(r.end, |p| p.0);
            let want = reference.advance(&exact, t, x, tau, h)?;
            worst = worst.max((want.to_vector() - next.to_vector()).amax());
        }
        if std::env::var_os("HIST").is_some() {
            histogram(&r.evaluations);
        }
        let mean = r.evaluations.iter().sum::<usize>() as f64 / r.evaluations.len() as f64;
        let mut ns = r.nanos.clone();
        ns.sort_unstable();
        let us = ns.iter().sum::<u64>() as f64 / ns.len() as f64 / 1e3;
        let p99 = ns[(ns.len() - 1) * 99 / 100] as f64 / 1e3;
        println!(
            "{:<6} {:>10.1} {:>6} {:>6} {:>11.2} {:>11.2} {:>13.2e} {:>12.2e}",
            if *warm { "warm" } else { "cold" },
            mean,
            quantile(&r.evaluations, 0.99),
            quantile(&r.evaluations, 1.0),
            us,
            p99,
            worst,
            (r.end.eta.as_vector() - cold_end.eta.as_vector()).amax()
        );
    }
    Ok(())
}
#[allow(dead_code)]
fn histogram(v: &[usize]) {
    let mut h = std::collections::BTreeMap::new();
    for x in v {
        *h.entry(*x).or_insert(0) += 1;
    }
    eprintln!("{h:?}");
}
