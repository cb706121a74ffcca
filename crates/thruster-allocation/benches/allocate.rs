//! Benchmarks (divan): one allocation on the BlueROV2 Heavy (T200, 16 V) for each allocator, over
//! a fixed set of 64 wrenches of which about half are beyond the thrusters' reach (the regime the
//! exact allocator iterates in), and the worst case found in that set.
//!
//! `cargo bench -p thruster-allocation --bench allocate`. Not part of CI.

use divan::{Bencher, black_box};
use thruster_allocation::{
    Allocator, BoxLeastSquares, GroupScaling, PseudoInverseClamp, ThrustModel, ThrusterLayout,
    bluerov2_heavy,
};
use vehicle_kinematics::Vector6;

fn main() {
    divan::main();
}

fn layout() -> ThrusterLayout {
    ThrusterLayout::new(&bluerov2_heavy(ThrustModel::T200 { volts: 16.0 })).expect("valid")
}

/// 64 wrenches on a deterministic pseudo-random sequence, scaled to the vehicle's pure-axis
/// limits × 0.2 … 2.
fn wrenches() -> Vec<Vector6> {
    let scale = [129.0, 127.0, 180.0, 34.0, 19.0, 31.0];
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    (0..64)
        .map(|k| {
            let m = 0.2 + 1.8 * f64::from(k) / 63.0;
            Vector6::from_fn(|i, _| m * scale[i] * next() / 2.0)
        })
        .collect()
}

fn run(bencher: Bencher, a: &dyn Allocator) {
    let l = layout();
    let w = wrenches();
    let mut k = 0;
    bencher.bench_local(|| {
        k = (k + 1) % w.len();
        black_box(a.allocate(black_box(&l), black_box(&w[k])))
    });
}

#[divan::bench]
fn pseudo_inverse_clamp(bencher: Bencher) {
    run(bencher, &PseudoInverseClamp);
}

#[divan::bench]
fn group_scaling(bencher: Bencher) {
    run(bencher, &GroupScaling);
}

#[divan::bench]
fn box_least_squares(bencher: Bencher) {
    run(bencher, &BoxLeastSquares::default());
}

/// The wrench of the set that takes the most active-set iterations.
#[divan::bench]
fn box_least_squares_worst(bencher: Bencher) {
    let l = layout();
    let a = BoxLeastSquares::default();
    let worst = wrenches()
        .into_iter()
        .max_by_key(|w| a.allocate_counted(&l, w).1)
        .unwrap_or_else(Vector6::zeros);
    bencher.bench_local(|| black_box(a.allocate(black_box(&l), black_box(&worst))));
}

/// B⁺τ alone (the common first step).
#[divan::bench]
fn pseudo_inverse_product(bencher: Bencher) {
    let l = layout();
    let w = wrenches();
    let mut k = 0;
    bencher.bench_local(|| {
        k = (k + 1) % w.len();
        black_box(l.pseudo_inverse_times(black_box(&w[k])))
    });
}

/// The bench loop's own cost (index and black_box of a wrench).
#[divan::bench]
fn overhead(bencher: Bencher) {
    let w = wrenches();
    let mut k = 0;
    bencher.bench_local(|| {
        k = (k + 1) % w.len();
        black_box(black_box(&w[k]))
    });
}
