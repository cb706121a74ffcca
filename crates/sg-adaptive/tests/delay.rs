//! The delay-aware law (the Smith predictor on the controller's own model), the adaptation's time
//! constant, the transient guard, τ₂'s scale, the desired-compensation regressors and the named
//! presets. Oracles: the exact sampled plant of a pure double integrator, the neutral values of
//! every new field against the paper's law, and the structure of (18)–(19).

use ab_sampled::ExactSampler;
use proptest::prelude::*;
use sg_adaptive::kinematics::{Eta, Matrix6, Nu, Vector6};
use sg_adaptive::{
    ConfigError, Controller, ControllerConfig, Gain, Measurement, ReferencePoint, RegressorPoint,
    Tau2Rule,
};
use vehicle_dynamics::{Plant, State, Tau, VehicleModel};

fn mass() -> Matrix6 {
    Matrix6::from_diagonal(&Vector6::new(19.9, 20.6, 32.2, 0.45, 0.37, 0.59))
}

/// M ν̇ = τ: no Coriolis, damping or restoring.
struct DoubleIntegrator {
    m: Matrix6,
    m_inv: Matrix6,
}

impl VehicleModel for DoubleIntegrator {
    fn mass_matrix(&self) -> &Matrix6 {
        &self.m
    }
    fn inverse_mass_matrix(&self) -> &Matrix6 {
        &self.m_inv
    }
    fn coriolis(&self, _nu: &Nu) -> Matrix6 {
        Matrix6::zeros()
    }
    fn damping(&self, _nu: &Nu) -> Matrix6 {
        Matrix6::zeros()
    }
    fn restoring(&self, _eta: &Eta) -> Vector6 {
        Vector6::zeros()
    }
}

fn hold(x: f64) -> ReferencePoint {
    ReferencePoint {
        eta: Eta::new(x, 0.0, 5.0, 0.0, 0.0, 0.0),
        eta_dot: Vector6::zeros(),
    }
}

#[test]
fn the_predictor_is_exact_on_a_double_integrator() {
    // U = 0: the controller's model is M ν̇ = τ, the plant's too. Translation only (J = R = I at
    // zero attitude and no rotation), so the exact sampled plant is an independent oracle.
    let m = mass();
    let plant_model = DoubleIntegrator {
        m,
        m_inv: m.try_inverse().expect("invertible"),
    };
    let plant = Plant::new(&plant_model);
    let sampler = ExactSampler::default();
    let h = 0.1;
    for lead in [0.03, 0.1, 0.137, 0.25, 0.5] {
        // Slow gains, no adaptation: a loop that can fly every lead tried here.
        let config = {
            let mut config = ControllerConfig::paper();
            config.delay = lead;
            config.k_p = Gain::Scalar(0.5);
            config.k_v = Gain::Scalar(0.5);
            config.gamma = sg_adaptive::GammaSpec::off();
            config
        };
        let c = Controller::new(&config, &m).expect("valid");
        assert_eq!(c.lead(), lead);
        // Commands in flight, newest first (M⁻¹τ): translation only.
        let in_flight: Vec<Vector6> = (0..9)
            .map(|i| {
                let k = i as f64;
                Vector6::new(
                    0.3 * (k + 1.0).sin(),
                    -0.2 * k.cos(),
                    0.1 * k,
                    0.0,
                    0.0,
                    0.0,
                )
            })
            .collect();
        let start = Measurement {
            eta: Eta::new(1.0, -2.0, 5.0, 0.0, 0.0, 0.0),
            nu: Nu::new(0.3, 0.1, -0.2, 0.0, 0.0, 0.0),
        };
        let predicted = c
            .settings()
            .predict_ahead(&Vector6::zeros(), &start, &in_flight)
            .expect("regular");
        // U = 0: the controller's drift Ĝ is zero. The oracle: the plant over [0, L) under the
        // pieces of the buffer, oldest first.
        let k = (lead / h + 1e-9).floor() as usize;
        let f = lead - k as f64 * h;
        let mut pieces = Vec::new();
        if f > 1e-12 {
            pieces.push((f, in_flight[k]));
        }
        pieces.extend((0..k).rev().map(|i| (h, in_flight[i])));
        let mut x = State::new(start.eta, start.nu);
        let mut t = 0.0;
        for (dt, u) in pieces {
            x = sampler
                .advance(&plant, t, &x, &Tau::from_vector(m * u), dt)
                .expect("regular");
            t += dt;
        }
        let err_eta = (predicted.eta.as_vector() - x.eta.as_vector()).amax();
        let err_nu = (predicted.nu.as_vector() - x.nu.as_vector()).amax();
        assert!(
            err_eta < 1e-9 && err_nu < 1e-9,
            "L = {lead}: {err_eta:e}, {err_nu:e}"
        );
    }
}

#[test]
fn a_declared_delay_reads_the_reference_ahead_and_is_stated() {
    let config = {
        let mut config = ControllerConfig::robust();
        config.delay = 0.05;
        config.measurement_age = 0.02;
        config
    };
    let c = Controller::new(&config, &mass()).expect("valid");
    assert!((c.lead() - 0.07).abs() < 1e-15);
    assert_eq!(c.config().name.as_deref(), Some("robust"));
    let m = c.margins().expect("s = 1");
    assert!((m.declared - 0.07).abs() < 1e-15);
    assert!(m.delay_margin.is_some_and(|d| d > 0.07), "{m:?}");
    // Without a delay the model estimator's prediction is of the next instant; with one it is not
    // offered (it would be of t_{n+1} + L).
    let mut c = Controller::new(&config, &mass()).expect("valid");
    let meas = Measurement {
        eta: Eta::new(0.1, 0.0, 5.0, 0.0, 0.0, 0.0),
        nu: Nu::zeros(),
    };
    c.step(&meas, &hold(0.0), &hold(0.0)).expect("step");
    assert!(c.predicted_state().is_none());
}

fn random_measurement() -> impl Strategy<Value = Measurement> {
    (
        prop::array::uniform6(-0.3..0.3f64),
        prop::array::uniform6(-0.3..0.3f64),
    )
        .prop_map(|(e, n)| Measurement {
            eta: Eta::new(e[0], e[1], 5.0 + e[2], e[3] * 0.5, e[4] * 0.5, e[5]),
            nu: Nu::from_vector(Vector6::from(n)),
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Every new field at its neutral value is the paper's law, bit for bit, over a run of
    /// random measurements (the closed-loop snapshots of case-study hold the law itself fixed).
    #[test]
    fn neutral_values_are_the_paper_law_bit_for_bit(ms in prop::collection::vec(random_measurement(), 12)) {
        let paper = ControllerConfig::paper();
        let neutral = { let mut config = paper.clone(); config.delay = 0.0; config.measurement_age = 0.0; config.adaptation_time = Some(paper.period / paper.step_bound); config.transient_guard = None; config.tau2_scale = 1.0; config.regressors = RegressorPoint::Measured; config.name = Some("neutral".into()); config };
        let mut a = Controller::new(&paper, &mass()).expect("valid");
        let mut b = Controller::new(&neutral, &mass()).expect("valid");
        for (i, m) in ms.iter().enumerate() {
            let (now, next) = (hold(0.01 * i as f64), hold(0.01 * (i + 1) as f64));
            let ta = a.step(m, &now, &next).expect("step").tau;
            let tb = b.step_lean(m, &now, &next).expect("step").tau;
            prop_assert_eq!(ta, tb);
        }
    }

    /// With the regressors at the reference, Ĝ does not depend on the measured position and
    /// velocity (only, through J(η)⁻¹η̇_r, on the attitude): the τ of two measurements at one
    /// attitude differ by what the law without any model (U = 0) makes of them.
    #[test]
    fn reference_regressors_take_g_hat_off_the_measurement(m1 in random_measurement(), m2 in random_measurement()) {
        let m2 = Measurement { eta: Eta::from_vector({
            let mut e = *m2.eta.as_vector();
            e.fixed_rows_mut::<3>(3).copy_from(&m1.eta.as_vector().fixed_rows::<3>(3));
            e
        }), nu: m2.nu };
        let u0: Vec<_> = (0..15)
            .map(|k| vehicle_kinematics::Matrix6Spec::Full(core::array::from_fn(|i| core::array::from_fn(|j| 0.01 * ((i * 6 + j + k) % 7) as f64 - 0.03))))
            .collect();
        let with_u = { let mut config = ControllerConfig::paper(); config.regressors = RegressorPoint::Reference; config.initial_estimates = Some(u0); config.tau2 = Tau2Rule::Off; config };
        let without_u = { let mut config = with_u.clone(); config.initial_estimates = None; config };
        let step = |c: &ControllerConfig, m: &Measurement| {
            Controller::new(c, &mass()).expect("valid").step(m, &hold(0.0), &hold(0.0)).expect("step").tau
        };
        let d_with = step(&with_u, &m1).as_vector() - step(&with_u, &m2).as_vector();
        let d_without = step(&without_u, &m1).as_vector() - step(&without_u, &m2).as_vector();
        prop_assert!((d_with - d_without).amax() <= 1e-9 * (1.0 + d_without.amax()), "{d_with} vs {d_without}");
        // The paper's regressors do depend on it.
        let measured = { let mut config = with_u.clone(); config.regressors = RegressorPoint::Measured; config };
        let d_measured = step(&measured, &m1).as_vector() - step(&measured, &m2).as_vector();
        prop_assert!((d_measured - d_without).amax() > 1e-9 || (m1.nu.as_vector() - m2.nu.as_vector()).amax() < 1e-3);
    }
}

#[test]
fn tau2_scale_scales_tau2_and_the_guard_holds_the_adaptation_back() {
    let meas = Measurement {
        eta: Eta::new(0.2, -0.1, 5.1, 0.0, 0.0, 0.05),
        nu: Nu::new(0.05, 0.0, 0.0, 0.0, 0.0, 0.0),
    };
    let tau2 = |scale: f64| {
        let c = {
            let mut config = ControllerConfig::paper();
            config.tau2_scale = scale;
            config
        };
        let mut c = Controller::new(&c, &mass()).expect("valid");
        c.step(&meas, &hold(0.0), &hold(0.0))
            .expect("step")
            .diagnostics
            .tau2
    };
    let (full, half) = (tau2(1.0), tau2(0.5));
    assert!(full.norm() > 0.0);
    assert!((half - 0.5 * full).amax() <= 1e-12 * full.amax());
    assert_eq!(tau2(0.0), Vector6::zeros());
    // The guard: the second step's update is scaled by 1 / (1 + (‖η̃‖/e_g)²).
    let scale = |guard: Option<f64>| {
        let c = {
            let mut config = ControllerConfig::paper();
            config.transient_guard = guard;
            config
        };
        let mut c = Controller::new(&c, &mass()).expect("valid");
        c.step(&meas, &hold(0.0), &hold(0.0)).expect("step");
        let d = c
            .step(&meas, &hold(0.0), &hold(0.0))
            .expect("step")
            .diagnostics;
        (d.step_scale, d.eta_tilde.norm())
    };
    let (free, e) = scale(None);
    let (held, _) = scale(Some(0.1));
    let expected = free / (1.0 + (e / 0.1).powi(2));
    assert!((held - expected).abs() <= 1e-12, "{held} vs {expected}");
}

#[test]
fn the_adaptation_time_caps_kappa_at_h_over_t_a() {
    let c = {
        let mut config = ControllerConfig::paper();
        config.adaptation_time = Some(2.0);
        config
    };
    assert_eq!(c.effective_step_bound(), 0.05);
    let mut ctl = Controller::new(&c, &mass()).expect("valid");
    assert_eq!(ctl.settings().step_bound(), 0.05);
    let meas = Measurement {
        eta: Eta::new(0.3, 0.0, 5.0, 0.0, 0.0, 0.0),
        nu: Nu::new(0.1, 0.0, 0.0, 0.0, 0.0, 0.0),
    };
    ctl.step(&meas, &hold(0.0), &hold(0.0)).expect("step");
    let d = ctl
        .step(&meas, &hold(0.0), &hold(0.0))
        .expect("step")
        .diagnostics;
    // κ·σ, the fraction one update removes, is at most h/T_a.
    assert!(
        d.kappa * d.step_scale <= 0.05 + 1e-15,
        "{} × {}",
        d.kappa,
        d.step_scale
    );
    assert!(d.kappa > 0.05, "the cap is active: κ = {}", d.kappa);
}

fn refused(c: ControllerConfig) -> String {
    match Controller::new(&c, &mass()) {
        Ok(_) => panic!("accepted: {c:?}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn invalid_timing_fields_are_refused_with_the_field_and_value() {
    let p = ControllerConfig::paper;
    for (c, field, value) in [
        (
            {
                let mut config = p();
                config.delay = f64::NAN;
                config
            },
            "delay",
            "NaN",
        ),
        (
            {
                let mut config = p();
                config.delay = -0.1;
                config
            },
            "delay",
            "-0.1",
        ),
        (
            {
                let mut config = p();
                config.delay = 0.9;
                config
            },
            "delay",
            "0.9",
        ),
        (
            {
                let mut config = p();
                config.measurement_age = f64::INFINITY;
                config
            },
            "measurement_age",
            "inf",
        ),
        (
            {
                let mut config = p();
                config.measurement_age = -1.0;
                config
            },
            "measurement_age",
            "-1",
        ),
        (
            {
                let mut config = p();
                config.adaptation_time = Some(0.0);
                config
            },
            "adaptation_time",
            "0",
        ),
        (
            {
                let mut config = p();
                config.adaptation_time = Some(-1.0);
                config
            },
            "adaptation_time",
            "-1",
        ),
        (
            {
                let mut config = p();
                config.adaptation_time = Some(f64::NAN);
                config
            },
            "adaptation_time",
            "NaN",
        ),
        (
            {
                let mut config = p();
                config.adaptation_time = Some(0.04);
                config
            },
            "adaptation_time",
            "0.04",
        ),
        (
            {
                let mut config = p();
                config.transient_guard = Some(0.0);
                config
            },
            "transient_guard",
            "0",
        ),
        (
            {
                let mut config = p();
                config.transient_guard = Some(f64::NAN);
                config
            },
            "transient_guard",
            "NaN",
        ),
        (
            {
                let mut config = p();
                config.tau2_scale = 1.5;
                config
            },
            "tau2_scale",
            "1.5",
        ),
        (
            {
                let mut config = p();
                config.tau2_scale = -0.1;
                config
            },
            "tau2_scale",
            "-0.1",
        ),
        (
            {
                let mut config = p();
                config.tau2_scale = f64::NAN;
                config
            },
            "tau2_scale",
            "NaN",
        ),
    ] {
        let msg = refused(c);
        assert!(msg.contains(field) && msg.contains(value), "{field}: {msg}");
    }
    // A huge delay is refused by its bound (8 periods), with the numbers.
    let msg = refused({
        let mut config = p();
        config.delay = 1e9;
        config
    });
    assert!(
        msg.contains("8 periods") && msg.contains("1000000000"),
        "{msg}"
    );
}

#[test]
fn a_declared_delay_the_loop_cannot_fly_is_refused_with_the_numbers() {
    // The paper's gains cannot fly a 0.1 s loop: the linearised loop is unstable there.
    let c = {
        let mut config = ControllerConfig::paper();
        config.delay = 0.1;
        config
    };
    match Controller::new(&c, &mass()) {
        Err(
            e @ ConfigError::UnstableAtDelay {
                radius,
                declared,
                delay,
                ..
            },
        ) => {
            assert!(radius >= 1.0);
            // The declared delay and the true one it fails at, each said as what it is (the
            // message once called the failing delay, 0 s here, "its declared delay").
            assert_eq!(declared, 0.1);
            assert!((0.0..=declared).contains(&delay), "{delay}");
            let msg = e.to_string();
            assert!(
                msg.contains("spectral radius")
                    && msg.contains("K_p = 5")
                    && msg.contains("declares a delay of 0.1 s")
                    && msg.contains(&format!("true delay of {delay} s")),
                "{msg}"
            );
        }
        other => panic!("expected UnstableAtDelay, got {other:?}"),
    }
    // The paper's configuration itself (no delay declared) is judged by (38)–(39) alone, and its
    // margins say how little delay it takes.
    let paper = Controller::new(&ControllerConfig::paper(), &mass()).expect("valid");
    let m = paper.margins().expect("s = 1");
    assert!(m.delay_margin.is_some_and(|d| d < 0.03), "{m:?}");
    // The robust preset is accepted and rated above its declared delay, per DOF.
    let robust = Controller::new(&ControllerConfig::robust(), &mass()).expect("valid");
    let m = robust.margins().expect("s = 1");
    assert!(m.per_dof.iter().all(|d| d.radius_at_declared < 1.0));
    assert!(m.delay_margin.is_some_and(|d| d > 0.12), "{m:?}");
    assert!(m.gain_margin_up.is_none_or(|g| g > 1.2), "{m:?}");
    // Higher orders are not rated (the linear model is the s = 1 law's).
    let s2 = Controller::new(
        &{
            let mut config = ControllerConfig::paper();
            config.order = 2;
            config.k_p = Gain::Scalar(2.0);
            config
        },
        &mass(),
    )
    .expect("valid");
    assert!(s2.margins().is_none());
}

#[test]
fn presets_are_named_and_found_by_name() {
    for name in ControllerConfig::PRESETS {
        let c = ControllerConfig::preset(name).expect("a preset");
        assert_eq!(c.name.as_deref(), Some(name));
        let ctl = Controller::new(&c, &mass()).expect("valid");
        assert_eq!(ctl.config(), &c);
    }
    assert!(ControllerConfig::preset("fast").is_none());
    assert_eq!(ControllerConfig::paper().k_v, Gain::Scalar(5.0));
    assert_eq!(ControllerConfig::case_study().k_v, Gain::Scalar(10.0));
    let b = ControllerConfig::bandwidth(3.0);
    assert_eq!((b.k_p, b.k_v), (Gain::Scalar(3.0), Gain::Scalar(3.0)));
    // RON: the new fields are optional, and a preset round-trips.
    let text = ron::to_string(&ControllerConfig::robust()).expect("serialises");
    let back = ControllerConfig::from_ron_str(&text, "robust.ron").expect("parses");
    assert_eq!(back, ControllerConfig::robust());
}

#[test]
fn the_startup_join_begins_at_the_measured_pose_and_reaches_the_path() {
    // 2 m and 20° off a held reference; the join starts the reference at the measured pose.
    let meas = Measurement {
        eta: Eta::new(1.4, 1.4, 5.0, 0.0, 0.0, 0.35),
        nu: Nu::zeros(),
    };
    let with = |startup| {
        let mut config = ControllerConfig::paper();
        config.startup = startup;
        config
    };
    let mut joined = Controller::new(&with(Some(5.0)), &mass()).expect("valid");
    let mut plain = Controller::new(&with(None), &mass()).expect("valid");
    let first = joined.step(&meas, &hold(0.0), &hold(0.0)).expect("step");
    assert!(
        first.diagnostics.eta_tilde.amax() < 1e-12,
        "{}",
        first.diagnostics.eta_tilde
    );
    let abrupt = plain.step(&meas, &hold(0.0), &hold(0.0)).expect("step");
    assert!(
        first.tau.as_vector().norm() < 0.05 * abrupt.tau.as_vector().norm(),
        "{} vs {}",
        first.tau.as_vector().norm(),
        abrupt.tau.as_vector().norm()
    );
    // Angles are taken as (13) takes them (not wrapped): the join starts at η̃ = 0 whatever the
    // heading offset.
    let mut wrap = Controller::new(&with(Some(5.0)), &mass()).expect("valid");
    let far = Measurement {
        eta: Eta::new(0.0, 0.0, 5.0, 0.0, 0.0, 350f64.to_radians()),
        nu: Nu::zeros(),
    };
    let d = wrap
        .step(&far, &hold(0.0), &hold(0.0))
        .expect("step")
        .diagnostics;
    assert!(d.eta_tilde[5].abs() < 1e-9, "{}", d.eta_tilde);
    // Holding the measured pose still, the reference the law tracks walks from it to the path
    // over the join time: η̃ grows from 0 to the whole offset at T_j and stays there.
    let mut c = Controller::new(&with(Some(1.0)), &mass()).expect("valid");
    let mut last = -1.0;
    for k in 0..15 {
        let e = c
            .step(&meas, &hold(0.0), &hold(0.0))
            .expect("step")
            .diagnostics
            .eta_tilde;
        let n = e.fixed_rows::<3>(0).norm();
        assert!(n >= last - 1e-12, "step {k}: {n} < {last}");
        last = n;
        if k >= 10 {
            assert!((n - 2.0f64.sqrt() * 1.4).abs() < 1e-9, "step {k}: {n}");
        }
    }
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let msg = refused(with(Some(bad)));
        assert!(msg.contains("startup"), "{msg}");
    }
}
