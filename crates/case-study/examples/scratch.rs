use case_study::Scenario;
use std::time::Instant;
use vehicle_dynamics::{
    Eta, Nu, Plant, State, Tau,
    integrate::{AdaptiveSettings, dormand_prince},
};
fn main() {
    let sc = Scenario::paper().unwrap();
    let plant = Plant::new(&sc.vehicle);
    let xs = [
        State::new(
            Eta::new(1.0, 2.0, 10.0, 0.05, -0.05, 0.5),
            Nu::new(0.4, 0.05, 0.2, 0.02, -0.03, 0.1),
        ),
        State::new(
            Eta::new(1.0, 2.0, 10.0, 0.05, -0.05, 0.5),
            Nu::new(0.4, 0.0005, -0.002, 0.0002, -0.0003, 0.001),
        ),
    ];
    let tau = Tau::new(30.0, 2.0, 40.0, 0.1, -0.5, 0.2);
    for x in xs {
        let reference = {
            let f = |t: f64, y: &nalgebra::SVector<f64, 12>| {
                plant.derivative(t, &State::from_vector(y), &tau)
            };
            dormand_prince(
                f,
                0.0,
                &x.to_vector(),
                0.1,
                &AdaptiveSettings {
                    atol: 1e-15,
                    rtol: 1e-15,
                    first_step: 0.001,
                    max_steps: 1000000,
                },
            )
            .unwrap()
            .0
        };
        for tol in [1e-12, 1e-11, 1e-10] {
            for fs in [0.1, 0.025, 0.0125] {
                let f = |t: f64, y: &nalgebra::SVector<f64, 12>| {
                    plant.derivative(t, &State::from_vector(y), &tau)
                };
                let s = AdaptiveSettings {
                    atol: tol,
                    rtol: tol,
                    first_step: fs,
                    max_steps: 100000,
                };
                let (y, st) = dormand_prince(f, 0.0, &x.to_vector(), 0.1, &s).unwrap();
                let n = 5000;
                let t0 = Instant::now();
                for _ in 0..n {
                    std::hint::black_box(dormand_prince(f, 0.0, &x.to_vector(), 0.1, &s).unwrap());
                }
                println!(
                    "tol {tol:e} first {fs}: err {:.1e} evals {} acc {} rej {} {:.2} µs",
                    (y - reference).amax(),
                    st.evaluations,
                    st.accepted,
                    st.rejected,
                    t0.elapsed().as_secs_f64() / n as f64 * 1e6
                );
            }
        }
    }
}
