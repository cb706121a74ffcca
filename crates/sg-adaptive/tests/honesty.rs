//! Architecture invariant, checked on the real dependency graph: the controller crate cannot
//! evaluate the plant. `cargo metadata` gives the resolved graph; the normal (non-dev)
//! dependency closure of `sg-adaptive` must not contain a crate that defines a plant type.

use serde_json::Value;
use std::collections::{BTreeSet, HashMap};
use std::process::Command;

/// The crates that can evaluate the plant (they define `Vehicle`, `VehicleParams`, `Plant`,
/// `FactorisedParameters`, `ExactSampler`), and the case study built on them.
const PLANT_CRATES: [&str; 3] = ["vehicle-dynamics", "ab-sampled", "case-study"];

fn metadata() -> Value {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    // The crate's own manifest: cargo resolves the workspace around it (this repository's, or the
    // package's own when the published crate is tested unpacked).
    let manifest = concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.toml");
    let out = Command::new(cargo)
        .args([
            "metadata",
            "--format-version",
            "1",
            "--manifest-path",
            manifest,
        ])
        .output()
        .expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "cargo metadata failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("cargo metadata prints JSON")
}

/// Package name of every package id, and the normal dependencies of each resolved node.
fn graph(meta: &Value) -> (HashMap<String, String>, HashMap<String, Vec<String>>) {
    let names = meta["packages"]
        .as_array()
        .expect("packages")
        .iter()
        .map(|p| {
            (
                p["id"].as_str().expect("id").to_owned(),
                p["name"].as_str().expect("name").to_owned(),
            )
        })
        .collect();
    let deps = meta["resolve"]["nodes"]
        .as_array()
        .expect("resolve.nodes")
        .iter()
        .map(|n| {
            let id = n["id"].as_str().expect("id").to_owned();
            let normal = n["deps"]
                .as_array()
                .expect("deps")
                .iter()
                .filter(|d| {
                    d["dep_kinds"]
                        .as_array()
                        .expect("dep_kinds")
                        .iter()
                        .any(|k| k["kind"].is_null()) // null = a normal dependency
                })
                .map(|d| d["pkg"].as_str().expect("pkg").to_owned())
                .collect();
            (id, normal)
        })
        .collect();
    (names, deps)
}

fn closure(
    root: &str,
    names: &HashMap<String, String>,
    deps: &HashMap<String, Vec<String>>,
) -> BTreeSet<String> {
    let id = names
        .iter()
        .find(|(_, n)| n.as_str() == root)
        .map(|(id, _)| id.clone())
        .unwrap_or_else(|| panic!("{root} is a workspace package"));
    let mut seen = BTreeSet::new();
    let mut stack = vec![id];
    while let Some(id) = stack.pop() {
        if seen.insert(id.clone()) {
            stack.extend(deps.get(&id).into_iter().flatten().cloned());
        }
    }
    seen.iter().map(|id| names[id].clone()).collect()
}

#[test]
fn the_controller_cannot_reach_the_plant() {
    let meta = metadata();
    let (names, deps) = graph(&meta);
    let controller = closure("sg-adaptive", &names, &deps);
    // The check is not vacuous: the graph is the real one, with the layers it should have.
    assert!(controller.contains("vehicle-kinematics"), "{controller:?}");
    assert!(controller.contains("ab-model"), "{controller:?}");
    assert!(controller.contains("nalgebra"), "{controller:?}");
    assert!(closure("ab-sampled", &names, &deps).contains("vehicle-dynamics"));
    // In the repository the case study is in the graph too (not when the published crate is
    // tested unpacked, without the repository's workspace).
    if names.values().any(|n| n == "case-study") {
        assert!(closure("case-study", &names, &deps).contains("sg-adaptive"));
    }
    for plant in PLANT_CRATES {
        assert!(
            !controller.contains(plant),
            "sg-adaptive's dependency closure contains `{plant}`, which can evaluate the plant: {controller:?}"
        );
    }
}

#[test]
fn the_layers_below_the_controller_know_no_vehicle_either() {
    let meta = metadata();
    let (names, deps) = graph(&meta);
    for layer in [
        "vehicle-kinematics",
        "ab-model",
        "rk-integrators",
        "thruster-allocation",
    ] {
        let c = closure(layer, &names, &deps);
        for plant in PLANT_CRATES {
            assert!(!c.contains(plant), "{layer} depends on {plant}: {c:?}");
        }
    }
    // The allocators know the thrusters only: not the controller either.
    let c = closure("thruster-allocation", &names, &deps);
    assert!(
        !c.contains("sg-adaptive") && c.contains("vehicle-kinematics"),
        "{c:?}"
    );
    assert!(closure("vehicle-dynamics", &names, &deps).contains("thruster-allocation"));
    // The integrators are generic ODE code: nothing marine below them.
    let c = closure("rk-integrators", &names, &deps);
    assert!(!c.contains("vehicle-kinematics"), "{c:?}");
}

#[test]
fn the_laws_seat_and_the_vehicle_bridge_cannot_reach_the_plant_either() {
    // control-law (the ControlLaw trait the loop and the bridges share) and ardusub-link (the
    // bridge's library: a companion computer's view of the vehicle) are in the repository's graph;
    // control-law also in the unpacked published set, ardusub-link (unpublished) only here.
    let meta = metadata();
    let (names, deps) = graph(&meta);
    let mut checked = 0;
    for (layer, must_have) in [
        ("control-law", "sg-adaptive"),
        ("ardusub-link", "control-law"),
    ] {
        if !names.values().any(|n| n == layer) {
            continue;
        }
        let c = closure(layer, &names, &deps);
        assert!(c.contains(must_have), "{layer}: {c:?}");
        for plant in PLANT_CRATES.iter().chain(&["closed-loop", "monte-carlo"]) {
            assert!(!c.contains(*plant), "{layer} depends on {plant}: {c:?}");
        }
        checked += 1;
    }
    assert!(checked >= 1, "control-law is always in the graph");
    // The loop does depend on the law's seat (the check above is not vacuous).
    if names.values().any(|n| n == "closed-loop") {
        assert!(closure("closed-loop", &names, &deps).contains("control-law"));
    }
}
