//! The BlueROV2 Heavy released in still water with an initial tilt and spin: it rights itself,
//! the spin decays, and — being slightly heavy — it sinks slowly.
//!
//! ```text
//! cargo run --release -p vehicle-dynamics --example free_motion [-- VEHICLE.ron]
//! ```
//!
//! Prints, once a second, the kinetic energy ½νᵀMν, the attitude (degrees), the depth and the
//! sink rate. The kinetic energy alone is not conserved: damping removes it, and the restoring
//! forces (gravity and buoyancy, whose potential energy is not counted) trade with it — a vehicle
//! released tilted or heavier than neutral gains kinetic energy as it rights itself or sinks.

use rk_integrators::rk4_step;
use std::path::PathBuf;
use std::process::ExitCode;
use vehicle_dynamics::{Eta, Nu, Plant, State, Tau, Vehicle, VehicleModel};

fn main() -> ExitCode {
    // A vehicle file given on the command line, otherwise the shipped BlueROV2 Heavy preset.
    let vehicle = match std::env::args_os().nth(1).map(PathBuf::from) {
        None => Vehicle::bluerov2_heavy(),
        Some(path) => match Vehicle::from_file(&path) {
            Ok(v) => v,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::FAILURE;
            }
        },
    };
    println!("{}", vehicle.name());
    println!(
        "released at rest in depth, rolled 30°, pitched −20°, spinning at 1 rad/s in yaw and 0.5 rad/s in roll\n"
    );
    let plant = Plant::new(&vehicle);
    let mut x = State::new(
        Eta::new(0.0, 0.0, 10.0, 30f64.to_radians(), -20f64.to_radians(), 0.0),
        Nu::new(0.0, 0.0, 0.0, 0.5, 0.0, 1.0),
    );
    let h = 0.01;
    let tau = Tau::zeros();
    println!(
        "{:>6} {:>12} {:>9} {:>9} {:>9} {:>9} {:>10}",
        "t (s)", "kinetic (J)", "φ (°)", "θ (°)", "ψ (°)", "z (m)", "w (m/s)"
    );
    for k in 0..=3000 {
        let t = k as f64 * h;
        if k % 100 == 0 {
            println!(
                "{t:6.1} {:12.6e} {:9.3} {:9.3} {:9.2} {:9.4} {:10.5}",
                vehicle.kinetic_energy(&x.nu),
                x.eta.phi().to_degrees(),
                x.eta.theta().to_degrees(),
                x.eta.psi().to_degrees(),
                x.eta.z(),
                x.nu.w()
            );
        }
        x = match rk4_step(plant.right_hand_side(&tau), t, &x.to_vector(), h) {
            Ok(y) => State::from_vector(&y),
            Err(e) => {
                eprintln!("stopped at t = {t:.2} s: {e}");
                return ExitCode::FAILURE;
            }
        };
    }
    // Level and steady: Z_w w + Z_w|w| w² = W − B.
    let (dl, dq) = (
        vehicle.linear_damping()[(2, 2)],
        vehicle.quadratic_damping()[2][(2, 2)],
    );
    let net = vehicle.weight() - vehicle.buoyancy();
    let terminal = (-dl + (dl * dl + 4.0 * dq * net.abs()).sqrt()) / (2.0 * dq) * net.signum();
    println!(
        "\nsteady sink rate of the level vehicle, from Z_w w + Z_w|w| w² = W − B: {terminal:.5} m/s"
    );
    ExitCode::SUCCESS
}
