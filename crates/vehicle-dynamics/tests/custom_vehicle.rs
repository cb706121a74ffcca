//! The crate serves vehicles other than the shipped ROVs: a user-defined surface craft,
//! actuated in surge, sway and yaw only, implements `VehicleModel` and runs in the `Plant`.

use rk_integrators::{rk4_step, rk4_substeps};
use vehicle_dynamics::rigid_body::coriolis_from_mass_matrix;
use vehicle_dynamics::{
    ActuatedDofs, Constant, Eta, Matrix6, Nu, Plant, State, Tau, Vector6, VehicleModel, Zero,
};

/// A small boat: floats at z = 0 with a linear heave/roll/pitch spring, linear damping only.
struct Boat {
    m: Matrix6,
    m_inv: Matrix6,
    d: Matrix6,
    k: Vector6,
}

impl Boat {
    fn new() -> Self {
        let m = Matrix6::from_diagonal(&Vector6::new(60.0, 80.0, 70.0, 5.0, 9.0, 10.0));
        let m_inv = m.try_inverse().expect("diagonal, positive");
        let d = Matrix6::from_diagonal(&Vector6::new(20.0, 60.0, 150.0, 10.0, 20.0, 15.0));
        let k = Vector6::new(0.0, 0.0, 2000.0, 150.0, 300.0, 0.0);
        Self { m, m_inv, d, k }
    }
}

impl VehicleModel for Boat {
    fn mass_matrix(&self) -> &Matrix6 {
        &self.m
    }
    fn inverse_mass_matrix(&self) -> &Matrix6 {
        &self.m_inv
    }
    fn coriolis(&self, nu: &Nu) -> Matrix6 {
        coriolis_from_mass_matrix(&self.m, nu)
    }
    fn damping(&self, _nu: &Nu) -> Matrix6 {
        self.d
    }
    fn restoring(&self, eta: &Eta) -> Vector6 {
        // Hydrostatic springs in heave, roll and pitch (left-hand-side sign, like Fossen's g).
        self.k.component_mul(eta.as_vector())
    }
}

#[test]
fn a_user_defined_surface_craft_runs_and_reaches_its_steady_speed() {
    let plant = Plant::new(Boat::new());
    let actuation = ActuatedDofs::SURGE_SWAY_YAW;
    // The controller asks for heave and roll too; the boat cannot produce them.
    let tau = actuation.apply(&Tau::new(40.0, 0.0, 500.0, 30.0, 0.0, 0.0));
    // Released 10 cm too deep. (A roll disturbance would couple into sway and yaw through the
    // Coriolis terms, and the destabilising Munk moment of an unrestrained yaw would turn the boat.)
    let mut x = State::new(Eta::new(0.0, 0.0, 0.1, 0.0, 0.0, 0.0), Nu::zeros());
    for k in 0..6000 {
        x = State::from_vector(
            &rk4_step(
                plant.right_hand_side(&tau),
                k as f64 * 0.01,
                &x.to_vector(),
                0.01,
            )
            .expect("no singularity"),
        );
    }
    // Surge settles at X / D_u = 2 m/s; the heave and pitch springs bring z and θ back to zero.
    assert!((x.nu.u() - 2.0).abs() < 1e-3, "u = {}, {x:?}", x.nu.u());
    assert!(
        x.eta.z().abs() < 1e-6 && x.eta.theta().abs() < 1e-6,
        "{x:?}"
    );
    assert!(
        x.eta.phi() == 0.0 && x.eta.y() == 0.0,
        "nothing excites roll or sway: {x:?}"
    );
    assert!(x.eta.x() > 100.0, "travelled {}", x.eta.x());
}

#[test]
fn a_constant_cable_tug_and_a_current_act_as_the_paper_writes_them() {
    // τ_c enters (1) as a force; ν_c enters (2) as a velocity: with a 0.3 m/s current the
    // position drifts even when the vehicle itself is at rest.
    let boat = Boat::new();
    let current = Constant(Vector6::new(0.3, 0.0, 0.0, 0.0, 0.0, 0.0));
    let plant = Plant::with_disturbances(&boat, Zero, current);
    let tau = Tau::zeros();
    let x = State::from_vector(
        &rk4_substeps(
            plant.right_hand_side(&tau),
            0.0,
            &State::default().to_vector(),
            1.0,
            10,
        )
        .expect("regular"),
    );
    assert!((x.eta.x() - 0.3).abs() < 1e-12 && x.nu.u() == 0.0, "{x:?}");
    let tug = |t: f64| Vector6::new(0.0, 10.0 * t, 0.0, 0.0, 0.0, 0.0);
    let plant = Plant::with_disturbances(&boat, tug, Zero);
    let d = plant
        .derivative(2.0, &State::default(), &Tau::zeros())
        .expect("regular");
    assert!((d[7] - 20.0 / 80.0).abs() < 1e-15, "v̇ = {}", d[7]);
}
