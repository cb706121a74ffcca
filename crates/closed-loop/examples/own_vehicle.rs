//! A vehicle model of your own, flown in closed loop through the public API: a small box-shaped
//! ROV with physics of its own (diagonal mass and added mass, linear + quadratic drag, a righting
//! moment from its centre of gravity below its centre of buoyancy), eight T200 thrusters in the
//! BlueROV2 Heavy's arrangement, realistic-ish sensors and a kinematic estimator, under the
//! robust speed-gradient controller that is told only M. Then a small Monte Carlo over the
//! model's drag and mass, in memory.
//!
//! `cargo run --release -p closed-loop --example own_vehicle`

use closed_loop::ensemble::{ModelSweep, sweep_model};
use closed_loop::{
    Actuation, Feedback, LoopSettings, PathSpec, Reference, Segment, SensorSpec, SgLaw, Stop, fly,
};
use rand::RngExt;
use sg_adaptive::{Controller, ControllerConfig};
use state_estimation::{EstimatorConfig, EstimatorKind};
use vehicle_dynamics::thrusters::{AllocatorKind, ThrustModel, ThrusterLayout, bluerov2_heavy};
use vehicle_dynamics::{Eta, Matrix6, Nu, Vector6, VehicleModel};

/// A box ROV: M = M_RB + M_A diagonal, no Coriolis, D(ν) = diag(d_l + d_q |ν|), neutrally
/// buoyant with its centre of gravity `bg` metres below its centre of buoyancy.
#[derive(Debug)]
pub struct BoxRov {
    m: Matrix6,
    m_inv: Matrix6,
    linear: Vector6,
    quadratic: Vector6,
    weight: f64,
    bg: f64,
}

impl BoxRov {
    /// The nominal box with its added mass and its drag scaled.
    pub fn new(mass_factor: f64, drag_factor: f64) -> Self {
        let m = Matrix6::from_diagonal(
            &(Vector6::new(14.0, 14.0, 14.0, 0.25, 0.3, 0.3)
                + mass_factor * Vector6::new(6.0, 9.0, 12.0, 0.1, 0.12, 0.1)),
        );
        Self {
            m,
            // Diagonal with positive entries: the inverse is the reciprocal of each.
            m_inv: Matrix6::from_diagonal(&m.diagonal().map(|x| 1.0 / x)),
            linear: drag_factor * Vector6::new(4.0, 6.0, 6.0, 0.1, 0.1, 0.1),
            quadratic: drag_factor * Vector6::new(18.0, 28.0, 30.0, 0.5, 0.5, 0.5),
            weight: 14.0 * 9.81,
            bg: 0.03,
        }
    }
}

impl VehicleModel for BoxRov {
    fn mass_matrix(&self) -> &Matrix6 {
        &self.m
    }
    fn inverse_mass_matrix(&self) -> &Matrix6 {
        &self.m_inv
    }
    fn coriolis(&self, _nu: &Nu) -> Matrix6 {
        Matrix6::zeros()
    }
    fn damping(&self, nu: &Nu) -> Matrix6 {
        Matrix6::from_diagonal(&(self.linear + self.quadratic.component_mul(&nu.as_vector().abs())))
    }
    fn restoring(&self, eta: &Eta) -> Vector6 {
        // Fossen (4.6) with W = B and the centre of gravity bg below the centre of buoyancy.
        let (phi, theta) = (eta.as_vector()[3], eta.as_vector()[4]);
        let k = self.weight * self.bg;
        Vector6::new(
            0.0,
            0.0,
            0.0,
            k * theta.cos() * phi.sin(),
            k * theta.sin(),
            0.0,
        )
    }
}

/// The loop: sensors (typical levels, seeded), a kinematic estimator, eight T200s at 16 V.
pub fn settings(sensor_seed: u64) -> Result<LoopSettings, Box<dyn std::error::Error>> {
    let sensors = SensorSpec::typical(1.0, sensor_seed);
    let estimator = EstimatorConfig {
        kind: EstimatorKind::Kinematic,
        measurement_sigma: sensors.sigmas(),
        acceleration_sigma: [0.25; 6],
        delayed: false,
        bias_walk: None,
    };
    let thrusters = ThrusterLayout::new(&bluerov2_heavy(ThrustModel::T200 { volts: 16.0 }))?;
    Ok(LoopSettings::new()
        .with_initial(
            Vector6::new(0.3, -0.2, 0.1, 0.0, 0.0, 0.1),
            Vector6::zeros(),
        )
        .with_sensors(sensors)
        .with_estimator(estimator)
        .with_actuation(Actuation::from_layout(
            thrusters,
            AllocatorKind::BoxLeastSquares,
            Feedback::Measured,
        )))
}

/// The path: a 20 s move of 2.4 m and 0.5 rad, then a 10 s hold.
///
/// # Panics
/// Never: the path keeps every rule of `PathSpec::validate` (a path read from a user would be
/// checked with `?` instead).
pub fn path() -> Reference {
    Reference::new(&PathSpec {
        start: [0.0; 6],
        segments: vec![
            Segment::Move {
                to: [2.0, 1.0, 1.0, 0.0, 0.0, 0.5],
                duration: 20.0,
            },
            Segment::Hold { duration: 10.0 },
        ],
    })
    .expect("a valid path")
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = path();
    let vehicle = BoxRov::new(1.0, 1.0);
    // The controller is told M and nothing else of the vehicle.
    let controller = Controller::new(&ControllerConfig::robust(), vehicle.mass_matrix())?;
    let run = fly(&vehicle, &mut SgLaw::new(controller), &path, settings(1)?)?;
    let last = run.records.last().ok_or("no records")?;
    println!(
        "own vehicle, robust SG through 8 thrusters, sensors and an estimator: {:?}, final ‖η̃‖ = {:.3} m after {:.0} s",
        run.outcome, last.eta_err, last.t
    );
    // The model's added mass and drag uncertain by ±30 %; the controller still told the
    // nominal M.
    let nominal_m = *vehicle.mass_matrix();
    let sweep = ModelSweep {
        runs: 16,
        seed: 3,
        threads: 0,
        residual_band: 0.1,
    };
    let result = sweep_model(&sweep, |i, rng| -> Result<_, Box<dyn std::error::Error>> {
        let plant = BoxRov::new(rng.random_range(0.7..1.3), rng.random_range(0.7..1.3));
        let controller = Controller::new(&ControllerConfig::robust(), &nominal_m)?;
        Ok(fly(
            &plant,
            &mut SgLaw::lean(controller),
            &path,
            settings(100 + i)?,
        )?)
    })?;
    let completed = result
        .runs
        .iter()
        .filter(|r| {
            r.summary
                .as_ref()
                .is_some_and(|s| s.outcome == Stop::Completed)
        })
        .count();
    println!(
        "Monte Carlo, {} runs: {completed} completed, {:.0} % converged, median steady ‖η̃‖ {}",
        result.runs.len(),
        100.0 * result.success_rate,
        result.residual_median.map_or("—".into(), |q| format!(
            "{:.3} m (p95 {:.3} m)",
            q.p50, q.p95
        ))
    );
    Ok(())
}
