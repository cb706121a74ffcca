//! A standing defence for every file loader: vehicle files, controller configurations, scenarios,
//! sweep specs, and a sweep folder's manifest, checkpoint and runs.csv. Proptest feeds each one
//! mutated valid files and arbitrary bytes; each must return a typed error or a valid value —
//! never panic (proptest fails the case), never take longer than a bound, never allocate beyond a
//! bound (a counting allocator measures the peak of every call).
//!
//! Bounded in time for CI: a fixed number of cases per loader (`FUZZ_CASES` overrides it).
#![allow(
    unsafe_code,
    reason = "a global allocator is an unsafe trait; this one only forwards to System"
)]

use closed_loop::Scenario;
use monte_carlo::{Distribution, SweepOptions, SweepSpec, merge, sweep};
use proptest::prelude::*;
use sg_adaptive::ControllerConfig;
use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};
use vehicle_dynamics::Vehicle;

struct Counting;
static CURRENT: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every call is forwarded unchanged to the system allocator, which upholds the contract;
// the counters are plain atomics.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let now = CURRENT.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
        PEAK.fetch_max(now, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        CURRENT.fetch_sub(layout.size(), Ordering::Relaxed);
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The bounds every loader call must respect. Tests of this binary run one at a time (see
/// `guard`), so the peak is the call's own.
const MAX_EXTRA_BYTES: usize = 64 << 20;
const MAX_TIME: Duration = Duration::from_secs(5);

static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Runs `f` under the bounds: returns whether it produced a value (`Ok`) or a typed error.
fn bounded<T, E: std::fmt::Display>(what: &str, f: impl FnOnce() -> Result<T, E>) -> bool {
    let start = Instant::now();
    let base = CURRENT.load(Ordering::Relaxed);
    PEAK.store(base, Ordering::Relaxed);
    let r = f();
    let extra = PEAK.load(Ordering::Relaxed).saturating_sub(base);
    assert!(
        start.elapsed() < MAX_TIME,
        "{what}: took {:?}",
        start.elapsed()
    );
    assert!(
        extra < MAX_EXTRA_BYTES,
        "{what}: allocated {extra} bytes beyond the start"
    );
    match r {
        Ok(_) => true,
        Err(e) => {
            // A typed error always says something.
            assert!(!e.to_string().is_empty(), "{what}: an empty error message");
            false
        }
    }
}

fn cases() -> u32 {
    std::env::var("FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(96)
}

/// One edit of a text: replace, insert or delete a byte at a relative position, or splice in a
/// token that loaders find hard (huge, tiny, negative, non-finite numbers; brackets).
#[derive(Clone, Debug)]
enum Edit {
    Replace(f64, u8),
    Insert(f64, u8),
    Delete(f64),
    Token(f64, &'static str),
}

const TOKENS: &[&str] = &[
    "1e308",
    "-1e308",
    "1e-308",
    "0.0",
    "-0.0",
    "-1.0",
    "NaN",
    "inf",
    "-inf",
    "99999999999999999999",
    "(",
    ")",
    "[",
    "]",
    ",",
    "\"",
    "Some(",
    "None",
    "1e-9",
    "0",
];

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (0.0..1.0f64, any::<u8>()).prop_map(|(p, b)| Edit::Replace(p, b)),
        (0.0..1.0f64, any::<u8>()).prop_map(|(p, b)| Edit::Insert(p, b)),
        (0.0..1.0f64).prop_map(Edit::Delete),
        (0.0..1.0f64, prop::sample::select(TOKENS)).prop_map(|(p, t)| Edit::Token(p, t)),
    ]
}

fn apply(text: &str, edits: &[Edit]) -> String {
    let mut b = text.as_bytes().to_vec();
    for e in edits {
        let at = |p: f64, len: usize| ((p * len as f64) as usize).min(len);
        match e {
            Edit::Replace(p, x) if !b.is_empty() => {
                let i = at(*p, b.len() - 1);
                b[i] = *x;
            }
            Edit::Insert(p, x) => {
                let i = at(*p, b.len());
                b.insert(i, *x);
            }
            Edit::Delete(p) if !b.is_empty() => {
                let i = at(*p, b.len() - 1);
                b.remove(i);
            }
            Edit::Token(p, t) => {
                let i = at(*p, b.len());
                b.splice(i..i, t.bytes());
            }
            _ => {}
        }
    }
    String::from_utf8_lossy(&b).into_owned()
}

/// A mutated valid text or arbitrary bytes.
fn input(valid: &'static str) -> impl Strategy<Value = String> {
    prop_oneof![
        4 => prop::collection::vec(edit(), 1..8).prop_map(move |e| apply(valid, &e)),
        1 => prop::collection::vec(any::<u8>(), 0..400)
            .prop_map(|b| String::from_utf8_lossy(&b).into_owned()),
    ]
}

const VEHICLE: &str = vehicle_dynamics::presets::Preset::RexRovBerg2012.ron_text();
const VEHICLE_WITH_THRUSTERS: &str =
    vehicle_dynamics::presets::Preset::BlueRov2HeavyWu2018.ron_text();

/// The default sweep as a file.
fn spec_text() -> &'static str {
    static TEXT: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    TEXT.get_or_init(|| SweepSpec::paper().to_ron().expect("serialises"))
}

/// The default sweep through the thrusters, with their limits and lag uncertain, as a file.
fn thruster_spec_text() -> &'static str {
    static TEXT: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    TEXT.get_or_init(|| {
        let mut spec = SweepSpec::paper();
        spec.actuators = Some(
            ron::from_str("(model: Some(T200(volts: 16.0)), lag: Some(0.05))").expect("actuators"),
        );
        spec.uncertainty.thrust_limits = Some(Distribution::Uniform { lo: 0.7, hi: 1.0 });
        spec.uncertainty.thruster_lag = Some(Distribution::Uniform { lo: 0.03, hi: 0.1 });
        spec.to_ron().expect("serialises")
    })
}

/// The paper's scenario flown through T200 thrusters, as a file.
fn thruster_scenario_text() -> &'static str {
    static TEXT: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    TEXT.get_or_init(|| {
        let mut spec = Scenario::paper().expect("valid").spec().clone();
        spec.actuators =
            Some(ron::from_str("(model: Some(T200(volts: 16.0)))").expect("actuators"));
        ron::ser::to_string_pretty(&spec, ron::ser::PrettyConfig::default()).expect("serialises")
    })
}
const CONTROLLER: &str = r#"(
    order: 2, period: 0.05, input_model: ZeroOrderHold,
    k_p: Scalar(2.0), k_v: Diagonal((5.0, 5.0, 5.0, 4.0, 4.0, 4.0)),
    gamma: Grouped(coriolis: Scalar(200.0), linear_damping: Scalar(200.0),
                   quadratic_damping: Scalar(200.0), restoring: MassScaled(20.0)),
    step_bound: 0.5, tau2: MinNormTotal, saturation: Some((100.0, 100.0, 100.0, 10.0, 10.0, 10.0)),
)"#;

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn vehicle_files(text in input(VEHICLE)) {
        let _g = SERIAL.lock();
        bounded("vehicle", || Vehicle::from_ron_str(&text, "fuzz.ron"));
    }

    #[test]
    fn vehicle_files_with_thrusters(text in input(VEHICLE_WITH_THRUSTERS)) {
        let _g = SERIAL.lock();
        bounded("vehicle with thrusters", || Vehicle::from_ron_str(&text, "fuzz.ron"));
    }

    #[test]
    fn thruster_sweep_specs(text in input(thruster_spec_text())) {
        let _g = SERIAL.lock();
        bounded("thruster sweep spec", || SweepSpec::from_ron_str(&text, "fuzz.ron"));
    }

    #[test]
    fn controller_configurations(text in input(CONTROLLER)) {
        let _g = SERIAL.lock();
        let mass = vehicle_dynamics::Matrix6::identity() * 20.0;
        bounded("controller", || {
            ControllerConfig::from_ron_str(&text, "fuzz.ron")
                .and_then(|c| sg_adaptive::Controller::new(&c, &mass))
        });
    }

    #[test]
    fn scenarios(text in input(closed_loop::scenario::DEFAULT_SCENARIO)) {
        let _g = SERIAL.lock();
        bounded("scenario", || Scenario::from_ron_str(&text, "fuzz.ron", None));
    }

    #[test]
    fn scenarios_with_actuators(text in input(thruster_scenario_text())) {
        let _g = SERIAL.lock();
        bounded("scenario with actuators", || Scenario::from_ron_str(&text, "fuzz.ron", None));
    }

    #[test]
    fn sweep_specs(text in input(spec_text())) {
        let _g = SERIAL.lock();
        bounded("sweep spec", || SweepSpec::from_ron_str(&text, "fuzz.ron"));
    }
}

/// A complete two-shard sweep of 4 runs, made once; each case corrupts a copy of one shard.
fn shard_folders() -> &'static (PathBuf, PathBuf) {
    static DIRS: std::sync::OnceLock<(PathBuf, PathBuf)> = std::sync::OnceLock::new();
    DIRS.get_or_init(|| {
        let root = std::env::temp_dir().join(format!("cs-fuzz-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let mut spec = SweepSpec::paper();
        spec.chunk = 2;
        let mk = |k| {
            let out = root.join(format!("shard-{k}"));
            let o = SweepOptions {
                threads: 1,
                shard: (k, 2),
                out: out.clone(),
            };
            sweep(&spec, 3, 4, None, &o).expect("a valid shard");
            out
        };
        (mk(0), mk(1))
    })
}

fn copy_folder(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("dir");
    for f in ["manifest.json", "checkpoint.json", "runs.csv"] {
        std::fs::copy(from.join(f), to.join(f)).expect("copy");
    }
}

static CASE: AtomicUsize = AtomicUsize::new(0);

proptest! {
    #![proptest_config(ProptestConfig { cases: cases() / 3, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn sweep_folder_files(which in 0..3usize, edits in prop::collection::vec(edit(), 1..6), bytes in prop::option::weighted(0.2, prop::collection::vec(any::<u8>(), 0..300))) {
        let _g = SERIAL.lock();
        let (s0, s1) = shard_folders();
        let n = CASE.fetch_add(1, Ordering::Relaxed);
        let case = s0.parent().expect("root").join(format!("case-{n}"));
        let _ = std::fs::remove_dir_all(&case);
        let bad = case.join("shard-0");
        copy_folder(s0, &bad);
        let file = ["manifest.json", "checkpoint.json", "runs.csv"][which];
        let valid = std::fs::read_to_string(bad.join(file)).expect("valid file");
        let text = match &bytes {
            Some(b) => String::from_utf8_lossy(b).into_owned(),
            None => apply(&valid, &edits),
        };
        std::fs::write(bad.join(file), text).expect("write");
        bounded("merge", || merge(&[bad.clone(), s1.clone()], &case.join("merged")));
        std::fs::remove_dir_all(&case).ok();
    }
}
