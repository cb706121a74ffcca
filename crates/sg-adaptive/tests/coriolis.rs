//! The `FromMass` Coriolis model: C(ν) computed from the given M (Fossen 2011 Theorem 3.2) instead
//! of adapted — checked against the Kirchhoff form written with cross products, and in closed loop.

mod common;

use common::{bluerov2, median, run};
use nalgebra::SVector;
use sg_adaptive::{ConfigError, Controller, ControllerConfig, CoriolisModel, GammaSpec};
use vehicle_dynamics::{Matrix6, Vector3, Vector6, VehicleModel};
use vehicle_kinematics::spec::Matrix6Spec;

fn from_mass() -> ControllerConfig {
    let mut c = ControllerConfig::case_study();
    c.coriolis = CoriolisModel::FromMass;
    c
}

/// Kirchhoff's equations for a body in an ideal fluid (Fossen 2011 eq 6.45 / Lamb): with the
/// momenta p₁ = M₁₁v + M₁₂ω, p₂ = M₂₁v + M₂₂ω, the Coriolis force is ω × p₁ and the moment
/// v × p₁ + ω × p₂. Written with cross products, not with S(·) blocks.
fn kirchhoff(m: &Matrix6, nu: &Vector6) -> Vector6 {
    let v = Vector3::new(nu[0], nu[1], nu[2]);
    let w = Vector3::new(nu[3], nu[4], nu[5]);
    let p = m * nu;
    let p1 = Vector3::new(p[0], p[1], p[2]);
    let p2 = Vector3::new(p[3], p[4], p[5]);
    let f = w.cross(&p1);
    let t = v.cross(&p1) + w.cross(&p2);
    Vector6::new(f[0], f[1], f[2], t[0], t[1], t[2])
}

fn packed(nu: &Vector6) -> SVector<f64, 24> {
    let mut x = SVector::<f64, 24>::zeros();
    x.fixed_rows_mut::<6>(0).copy_from(nu);
    x
}

#[test]
fn the_known_drift_is_minus_m_inverse_times_the_kirchhoff_coriolis_vector() {
    let vehicle = bluerov2();
    let m = *vehicle.mass_matrix();
    let c = Controller::new(&from_mass(), &m).expect("valid");
    let s = c.settings();
    for nu in [
        Vector6::new(0.5, -0.2, 0.1, 0.05, -0.1, 0.3),
        Vector6::new(-1.0, 0.4, 0.3, 0.0, 0.2, -0.6),
    ] {
        let x = packed(&nu);
        let got = s.known_drift([(1.0, &x)].into_iter());
        let want = -(vehicle.inverse_mass_matrix() * kirchhoff(&m, &nu));
        assert!(
            (got - want).amax() < 1e-12 * want.amax().max(1.0),
            "{got} vs {want}"
        );
        // Coriolis forces do no work: νᵀ M (M⁻¹ C ν) = 0.
        assert!(
            (m * got).dot(&nu).abs() < 1e-12,
            "power {}",
            (m * got).dot(&nu)
        );
        // Linear in the weights (the Adams-Bashforth sum).
        let two = s.known_drift([(0.75, &x), (0.25, &x)].into_iter());
        assert!((two - got).amax() < 1e-14);
    }
    // Adapted: nothing is known.
    let adapted = Controller::new(&ControllerConfig::case_study(), &m).expect("valid");
    let x = packed(&Vector6::repeat(0.3));
    assert_eq!(
        adapted.settings().known_drift([(1.0, &x)].into_iter()),
        Vector6::zeros()
    );
}

#[test]
fn from_mass_adapts_only_damping_and_restoring_and_tracks() {
    let vehicle = bluerov2();
    let adapted = run(&vehicle, &ControllerConfig::case_study(), 80.0);
    let known = run(&vehicle, &from_mass(), 80.0);
    // Replayed on the same measurements: U₁ … U₆ never move; the other nine do.
    let mut c = Controller::new(&from_mass(), vehicle.mass_matrix()).expect("valid");
    for s in &known {
        let m = sg_adaptive::Measurement {
            eta: s.state.eta,
            nu: s.state.nu,
        };
        c.step(&m, &common::reference(s.t), &common::reference(s.t + 0.1))
            .expect("step");
    }
    let u = c.estimates();
    assert!(u.iter().take(6).all(|k| *k == Matrix6::zeros()));
    let moving = u.iter().skip(6).filter(|k| k.norm() > 0.0).count();
    assert_eq!(moving, 9, "the nine arrays of D and g adapt");
    let adapted_params: usize = 9 * 36;
    assert_eq!(adapted_params, 324);
    // Tracking after the transient: knowing C(ν) does not make it worse than adapting it.
    let steady = |v: &[common::Sample]| {
        median(
            v.iter()
                .filter(|s| s.t > 20.0)
                .map(|s| s.eta_tilde_norm)
                .collect(),
        )
    };
    let (a, k) = (steady(&adapted), steady(&known));
    eprintln!("steady median ‖η̃‖: adapted {a:.3e}, from M {k:.3e}");
    assert!(k < 1e-3, "from M: {k}");
    assert!(k <= 1.5 * a, "from M {k} vs adapted {a}");
}

#[test]
fn a_nonzero_initial_coriolis_array_is_refused_with_from_mass() {
    let vehicle = bluerov2();
    let mut c = from_mass();
    let mut init = vec![Matrix6Spec::from_matrix(&Matrix6::zeros()); 15];
    init[2] = Matrix6Spec::from_matrix(&(Matrix6::identity() * 0.5));
    c.initial_estimates = Some(init);
    let e = Controller::new(&c, vehicle.mass_matrix()).expect_err("refused");
    assert!(
        matches!(e, ConfigError::CoriolisFromMass { index: 3, .. }),
        "{e}"
    );
    let text = e.to_string();
    assert!(text.contains("U3") && text.contains("FromMass"), "{text}");
}

#[test]
fn from_mass_reads_from_ron_and_ignores_coriolis_gains() {
    let text = r"(order: 1, period: 0.1, k_p: Scalar(5.0), k_v: Scalar(5.0),
        gamma: Grouped(coriolis: Scalar(1e6), linear_damping: Scalar(200.0),
        quadratic_damping: Scalar(200.0), restoring: MassScaled(20.0)), coriolis: FromMass)";
    let c = ControllerConfig::from_ron_str(text, "inline").expect("parses");
    assert_eq!(c.coriolis, CoriolisModel::FromMass);
    let vehicle = bluerov2();
    // Huge Coriolis gains change nothing: the controller matches one with Γ_C = 0.
    let mut d = c.clone();
    if let GammaSpec::Grouped { coriolis, .. } = &mut d.gamma {
        *coriolis = sg_adaptive::Gain::Scalar(0.0);
    }
    let a = run(&vehicle, &c, 10.0);
    let b = run(&vehicle, &d, 10.0);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.out.tau, y.out.tau);
    }
}
