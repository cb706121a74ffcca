//! Runs one allocator over a fixed set of wrenches many times, for `valgrind --tool=callgrind`
//! (instructions per allocation = (total of a mode − total of `none`) / count):
//!
//! ```text
//! cargo build --release -p thruster-allocation --example allocation_cost
//! valgrind --tool=callgrind target/release/examples/allocation_cost clamp 100000
//! ```
//! Modes: `none` (the loop alone), `clamp`, `group`, `exact`; and `time`, which prints the
//! median and p99 over the wrenches of each allocator's wall-clock cost per call (a batch of 200
//! calls per wrench, the three allocators interleaved in one run, so their ratios share the
//! machine's state). A third argument, a
//! `thrusters.csv` written by the case study (`actuators` in its scenario), replaces the 64
//! synthetic wrenches by the commanded wrenches of that run.

use std::hint::black_box;
use thruster_allocation::{
    Allocator, BoxLeastSquares, GroupScaling, PseudoInverseClamp, ThrustModel, ThrusterLayout,
    bluerov2_heavy,
};
use vehicle_kinematics::Vector6;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mode = args.get(1).map_or("clamp", String::as_str);
    let count: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let layout = match ThrusterLayout::new(&bluerov2_heavy(ThrustModel::T200 { volts: 16.0 })) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let scale = [129.0, 127.0, 180.0, 34.0, 19.0, 31.0];
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut w: Vec<Vector6> = (0..64)
        .map(|k| {
            let m = 0.2 + 1.8 * f64::from(k) / 63.0;
            Vector6::from_fn(|i, _| m * scale[i] * next() / 2.0)
        })
        .collect();
    if let Some(path) = args.get(3) {
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) => {
                eprintln!("cannot read {path}: {e}");
                std::process::exit(2);
            }
        };
        // Columns 1–6 are commanded_X … commanded_N.
        w = text
            .lines()
            .skip(1)
            .filter_map(|l| {
                let v: Vec<f64> = l
                    .split(',')
                    .skip(1)
                    .take(6)
                    .filter_map(|x| x.parse().ok())
                    .collect();
                (v.len() == 6).then(|| Vector6::from_column_slice(&v))
            })
            .collect();
        if w.is_empty() {
            eprintln!("{path}: no wrenches (expected a case-study thrusters.csv)");
            std::process::exit(2);
        }
    }
    let len = w.len();
    if mode == "time" {
        let batch = 200u32;
        let mut costs: [Vec<f64>; 3] = [Vec::new(), Vec::new(), Vec::new()];
        for _ in 0..count.max(1).div_ceil(len * batch as usize).max(5) {
            for t in &w {
                for (k, c) in costs.iter_mut().enumerate() {
                    let start = std::time::Instant::now();
                    let mut acc = 0.0;
                    for _ in 0..batch {
                        let t = black_box(t);
                        acc += match k {
                            0 => PseudoInverseClamp.allocate(&layout, t).achieved[0],
                            1 => GroupScaling.allocate(&layout, t).achieved[0],
                            _ => BoxLeastSquares::default().allocate(&layout, t).achieved[0],
                        };
                    }
                    black_box(acc);
                    c.push(start.elapsed().as_secs_f64() * 1e9 / f64::from(batch));
                }
            }
        }
        for (name, c) in ["clamp", "group", "exact"].iter().zip(costs.iter_mut()) {
            c.sort_by(f64::total_cmp);
            let q = |p: f64| c[((c.len() - 1) as f64 * p).round() as usize];
            println!(
                "{name}: median {:.1} ns, p99 {:.1} ns over {} wrench batches",
                q(0.5),
                q(0.99),
                c.len()
            );
        }
        return;
    }
    let mut sum = 0.0;
    for k in 0..count {
        let t = black_box(&w[k % len]);
        sum += match mode {
            "none" => t[0],
            "clamp" => PseudoInverseClamp.allocate(&layout, t).achieved[0],
            "group" => GroupScaling.allocate(&layout, t).achieved[0],
            "exact" => BoxLeastSquares::default().allocate(&layout, t).achieved[0],
            other => {
                eprintln!("unknown mode {other}: none, clamp, group or exact");
                std::process::exit(2);
            }
        };
    }
    println!("{mode}: {count} allocations, checksum {sum:.6e}");
}
