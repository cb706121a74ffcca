//! Architecture invariant, checked as a test: the controller crate never touches the plant's
//! parameters. Its sources may not name the types that carry them.

#[test]
fn the_controller_does_not_know_the_vehicle_parameters() {
    let forbidden = [
        "FactorisedParameters",
        "VehicleParams",
        "Vehicle::",
        "vehicle_dynamics::Vehicle",
        "VehicleModel",
        "ExactSampler",
        "Plant",
    ];
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut checked = 0;
    for entry in std::fs::read_dir(&dir).expect("src exists") {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|e| e == "rs") {
            let text = std::fs::read_to_string(&path).expect("readable");
            for (n, line) in text.lines().enumerate() {
                let code = line.split("//").next().unwrap_or("");
                for f in forbidden {
                    assert!(
                        !code.contains(f),
                        "{}:{}: the controller must not use `{f}`: {line}",
                        path.display(),
                        n + 1
                    );
                }
            }
            checked += 1;
        }
    }
    assert!(checked >= 4, "checked {checked} files");
}
