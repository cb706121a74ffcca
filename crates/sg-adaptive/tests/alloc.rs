//! The per-step paths allocate nothing: a counting global allocator around 200 controller steps
//! (`step` and `step_lean` alternating), and 200 estimator steps with the robust modifications on.
#![allow(
    unsafe_code,
    reason = "a global allocator is an unsafe trait; this one only forwards to System"
)]

use sg_adaptive::{Controller, ControllerConfig, Measurement, ReferencePoint};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use vehicle_dynamics::{Eta, Matrix6, Nu, Vector6};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every call is forwarded unchanged to the system allocator, which upholds the contract.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn controller_steps_do_not_allocate() {
    let mass = Matrix6::from_diagonal(&Vector6::new(19.86, 20.62, 32.18, 0.449, 0.365, 0.592));
    for order in [1, 4] {
        let mut cfg = ControllerConfig::case_study();
        cfg.order = order;
        cfg.period = 0.05;
        cfg.k_p = sg_adaptive::Gain::Scalar(2.0);
        cfg.k_v = sg_adaptive::Gain::Scalar(5.0);
        let mut c = Controller::new(&cfg, &mass).expect("valid");
        let reference = |t: f64| ReferencePoint {
            eta: Eta::new(0.3 * t, 0.1 * t.sin(), 5.0, 0.0, 0.0, 0.2 * t.sin()),
            eta_dot: Vector6::new(0.3, 0.1 * t.cos(), 0.0, 0.0, 0.0, 0.2 * t.cos()),
        };
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        let mut sum = 0.0;
        for n in 0..200 {
            let t = n as f64 * 0.05;
            let m = Measurement {
                eta: Eta::new(0.3 * t + 0.01, 0.0, 5.0, 0.0, 0.0, 0.0),
                nu: Nu::new(0.3, 0.0, 0.0, 0.0, 0.0, 0.0),
            };
            // Both entry points: the full step and the lean one.
            let tau = if n % 2 == 0 {
                c.step(&m, &reference(t), &reference(t + 0.05))
                    .expect("step")
                    .tau
            } else {
                c.step_lean(&m, &reference(t), &reference(t + 0.05))
                    .expect("step")
                    .tau
            };
            sum += tau.surge();
        }
        let after = ALLOCATIONS.load(Ordering::SeqCst);
        assert!(sum.is_finite());
        assert_eq!(
            after - before,
            0,
            "s = {order}: {} allocations in 200 steps",
            after - before
        );
    }
    estimator_steps_and_robust_updates_do_not_allocate();
}

/// Called from the one test of this file: the global counter would see a parallel test's
/// allocations.
fn estimator_steps_and_robust_updates_do_not_allocate() {
    use sg_adaptive::estimation::{Estimator, EstimatorConfig, EstimatorKind, Reading};
    let mass = Matrix6::from_diagonal(&Vector6::new(19.86, 20.62, 32.18, 0.449, 0.365, 0.592));
    let mut cfg = ControllerConfig::case_study();
    cfg.robust = sg_adaptive::Robust {
        leakage: 0.01,
        dead_zone: 1e-4,
        projection: Some(5.0),
    };
    let mut c = Controller::new(&cfg, &mass).expect("valid");
    let mut est = [EstimatorKind::Kinematic, EstimatorKind::Model].map(|kind| {
        Estimator::new(
            &EstimatorConfig {
                kind,
                measurement_sigma: [0.01; 12],
                acceleration_sigma: [0.5; 6],
                delayed: false,
                bias_walk: None,
            },
            0.1,
        )
        .expect("valid")
    });
    let mut force =
        sg_adaptive::estimation::ForceInputFilter::new(&[0.01; 12], &[0.01; 6], &[0.05; 6], 0.1)
            .expect("valid");
    let reference = |t: f64| ReferencePoint {
        eta: Eta::new(0.3 * t, 0.0, 5.0, 0.0, 0.0, 0.1 * t),
        eta_dot: Vector6::new(0.3, 0.0, 0.0, 0.0, 0.0, 0.1),
    };
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let mut sum = 0.0;
    for n in 0..200 {
        let t = n as f64 * 0.1;
        let mut reading = Reading::all_fresh(
            Eta::new(0.3 * t + 0.01, 0.0, 5.0, 0.0, 0.0, 0.1 * t),
            Nu::new(0.3, 0.0, 0.0, 0.0, 0.0, 0.1),
        );
        reading.fresh[0] = n % 10 == 0;
        let m = est[n % 2]
            .estimate(&reading, c.predicted_state())
            .expect("estimate");
        let input = c.state().model().input_history().get(0).copied();
        let _ = force.estimate(&reading, input).expect("estimate");
        let out = c
            .step(&m, &reference(t), &reference(t + 0.1))
            .expect("step");
        c.report_applied(&out.tau).expect("after a step");
        sum += out.tau.surge();
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(sum.is_finite());
    assert_eq!(after - before, 0, "{} allocations", after - before);
}
