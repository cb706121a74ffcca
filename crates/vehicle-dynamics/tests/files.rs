//! Vehicle files: every fixture loads; every kind of bad file is refused with a clear message.
mod common;

use vehicle_dynamics::{PhysicalError, Vehicle, VehicleError, VehicleParams};

const GOOD: &str = r#"(
    name: "test box",
    source: "test",
    conversions: [],
    mass: 10.0,
    inertia_cg: Diagonal((0.2, 0.3, 0.4)),
    r_g: (0.0, 0.0, 0.0),
    added_mass: Diagonal((2.0, 4.0, 6.0, 0.1, 0.1, 0.1)),
    linear_damping: Diagonal((5.0, 5.0, 5.0, 0.5, 0.5, 0.5)),
    quadratic_damping: Diagonal((50.0, 50.0, 50.0, 1.0, 1.0, 1.0)),
    weight: 98.1,
    buoyancy: 98.0,
    r_b: (0.0, 0.0, -0.02),
)"#;

fn refuse(text: &str) -> String {
    match Vehicle::from_ron_str(text, "bad.ron") {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn every_fixture_loads_with_a_citation_and_conversions() {
    let all = common::shipped();
    assert_eq!(all.len(), 3, "three vehicles are shipped");
    for (file, v) in all {
        assert!(v.params().source.len() > 40, "{file}: cite the source");
        assert!(
            !v.params().conversions.is_empty(),
            "{file}: state the conversions"
        );
    }
}

#[test]
fn every_file_in_vehicles_is_a_preset_with_the_same_parameters() {
    use vehicle_dynamics::presets::Preset;
    let files = common::shipped();
    assert_eq!(
        files.len(),
        Preset::ALL.len(),
        "one preset per shipped file"
    );
    for (file, from_disk) in files {
        let preset = Preset::from_name(&file).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(preset.file_name(), file);
        // The compiled-in text is the file's text, and parses to the same parameters.
        let disk = std::fs::read_to_string(common::fixtures_dir().join(&file)).expect("readable");
        assert_eq!(preset.ron_text(), disk, "{file}");
        assert_eq!(preset.vehicle().params(), from_disk.params(), "{file}");
    }
    assert_eq!(
        Vehicle::bluerov2_heavy().name(),
        "BlueROV2 Heavy (von Benzon et al. 2022)"
    );
    assert_eq!(
        Vehicle::bluerov2_heavy_wu2018().name(),
        "BlueROV2 Heavy (Wu 2018)"
    );
    assert!(Vehicle::rexrov().name().starts_with("RexROV"));
    // With or without the extension; an unknown name lists what there is.
    assert_eq!(
        Preset::from_name("rexrov_berg2012").ok(),
        Some(Preset::RexRovBerg2012)
    );
    let msg = Preset::from_name("bluerov3")
        .expect_err("unknown")
        .to_string();
    assert!(
        msg.contains("`bluerov3`") && msg.contains("bluerov2_heavy_wu2018.ron"),
        "{msg}"
    );
    // The short names the constructors use are names too, and the message lists them.
    assert!(
        msg.contains("bluerov2_heavy,") || msg.contains("or bluerov2_heavy"),
        "{msg}"
    );
    let short = Preset::from_name("bluerov2_heavy")
        .expect("alias")
        .vehicle();
    assert_eq!(short.params(), Vehicle::bluerov2_heavy().params());
    let rex = Preset::from_name("rexrov.ron").expect("alias").vehicle();
    assert_eq!(rex.params(), Vehicle::rexrov().params());
}

#[test]
fn the_good_text_loads_and_round_trips() {
    let v = Vehicle::from_ron_str(GOOD, "good.ron").expect("valid");
    let text = v.params().to_ron_string().expect("serialises");
    let back = VehicleParams::from_ron_str(&text, "round-trip").expect("parses");
    assert_eq!(&back, v.params());
}

#[test]
fn syntax_error_names_file_line_and_column() {
    let text = GOOD.replace("mass: 10.0,", "mass: 10.0.0,");
    let msg = refuse(&text);
    assert!(msg.starts_with("bad.ron:5:"), "{msg}");
}

#[test]
fn unknown_field_is_an_error_with_its_position() {
    let text = GOOD.replace("mass: 10.0,", "mas: 10.0,");
    let e = Vehicle::from_ron_str(&text, "bad.ron").expect_err("misspelt");
    match &e {
        VehicleError::Parse {
            location, message, ..
        } => {
            assert_eq!(location.line, 5, "{e}");
            assert!(message.contains("mas"), "{e}");
        }
        other => panic!("wrong error {other}"),
    }
}

#[test]
fn missing_field_is_an_error() {
    let text = GOOD.replace("    buoyancy: 98.0,\n", "");
    let msg = refuse(&text);
    assert!(msg.contains("buoyancy"), "{msg}");
}

#[test]
fn file_errors_name_the_path() {
    let dir = std::env::temp_dir().join(format!("vd-files-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("broken.ron");
    std::fs::write(&path, GOOD.replace("weight: 98.1,", "weight: ,")).expect("write");
    let msg = Vehicle::from_file(&path).expect_err("broken").to_string();
    assert!(msg.contains("broken.ron:11:"), "{msg}");
    let msg = Vehicle::from_file(dir.join("absent.ron"))
        .expect_err("absent")
        .to_string();
    assert!(msg.contains("absent.ron"), "{msg}");
    std::fs::remove_dir_all(&dir).ok();
}

fn physical(text: &str) -> PhysicalError {
    match Vehicle::from_ron_str(text, "bad.ron") {
        Err(VehicleError::Invalid { problem, origin }) => {
            assert_eq!(origin, "bad.ron");
            problem
        }
        Err(other) => panic!("expected a physical error, got {other}"),
        Ok(_) => panic!("accepted"),
    }
}

#[test]
fn non_positive_mass_is_refused() {
    let p = physical(&GOOD.replace("mass: 10.0,", "mass: -1.0,"));
    assert_eq!(
        p,
        PhysicalError::NotPositive {
            field: "mass".into(),
            value: -1.0
        }
    );
}

#[test]
fn non_finite_numbers_are_refused() {
    let p = physical(&GOOD.replace(
        "(2.0, 4.0, 6.0, 0.1, 0.1, 0.1)",
        "(2.0, 4.0, NaN, 0.1, 0.1, 0.1)",
    ));
    assert!(
        matches!(&p, PhysicalError::NonFinite { field, .. } if field == "added_mass (entry 2)"),
        "{p}"
    );
    let p = physical(&GOOD.replace("weight: 98.1", "weight: inf"));
    assert!(
        matches!(&p, PhysicalError::NonFinite { field, .. } if field == "weight"),
        "{p}"
    );
}

#[test]
fn negative_damping_is_refused_with_the_eigenvalue() {
    let p = physical(&GOOD.replace(
        "(5.0, 5.0, 5.0, 0.5, 0.5, 0.5)",
        "(5.0, -5.0, 5.0, 0.5, 0.5, 0.5)",
    ));
    match &p {
        PhysicalError::NotPositiveSemiDefinite {
            what,
            min_eigenvalue,
            ..
        } => {
            assert!(what.contains("linear_damping"), "{p}");
            assert!((min_eigenvalue + 5.0).abs() < 1e-9, "{p}");
        }
        other => panic!("{other}"),
    }
    assert!(p.to_string().contains("-5e0"), "{p}");
    let p = physical(&GOOD.replace(
        "(50.0, 50.0, 50.0, 1.0, 1.0, 1.0)",
        "(50.0, 50.0, 50.0, 1.0, -1.0, 1.0)",
    ));
    assert!(p.to_string().contains("D_q5"), "{p}");
}

#[test]
fn subtracted_added_mass_is_refused() {
    // A common transcription bug: SNAME derivatives (X_u̇ = −2) pasted as magnitudes.
    let p = physical(&GOOD.replace(
        "(2.0, 4.0, 6.0, 0.1, 0.1, 0.1)",
        "(-2.0, -4.0, -6.0, -0.1, -0.1, -0.1)",
    ));
    assert!(
        matches!(&p, PhysicalError::NotPositiveSemiDefinite { what, .. } if what.contains("added_mass")),
        "{p}"
    );
}

#[test]
fn non_positive_definite_inertia_is_refused() {
    let p = physical(&GOOD.replace("Diagonal((0.2, 0.3, 0.4))", "Diagonal((0.2, 0.0, 0.4))"));
    assert!(
        matches!(&p, PhysicalError::NotPositiveDefinite { what, min_eigenvalue } if what.contains("inertia_cg") && *min_eigenvalue == 0.0),
        "{p}"
    );
}

#[test]
fn asymmetric_added_mass_is_refused_with_the_entries() {
    let full = "Full(((2.0, 0.5, 0.0, 0.0, 0.0, 0.0), (0.4, 4.0, 0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 6.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.1, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0, 0.1, 0.0), (0.0, 0.0, 0.0, 0.0, 0.0, 0.1)))";
    let p = physical(&GOOD.replace("Diagonal((2.0, 4.0, 6.0, 0.1, 0.1, 0.1))", full));
    assert_eq!(
        p,
        PhysicalError::NotSymmetric {
            field: "added_mass".into(),
            row: 0,
            col: 1,
            upper: 0.5,
            lower: 0.4
        }
    );
}

#[test]
fn negative_buoyancy_is_refused() {
    let p = physical(&GOOD.replace("buoyancy: 98.0", "buoyancy: -98.0"));
    assert_eq!(
        p,
        PhysicalError::Negative {
            field: "buoyancy".into(),
            value: -98.0
        }
    );
}

#[test]
fn indefinite_inertia_with_positive_diagonal_is_refused_with_its_eigenvalue() {
    // Positive diagonal, but the products of inertia make it indefinite: eigenvalues 0.25 ± 0.3.
    // (M = M_RB + M_A is then checked too, but M_RB ≻ 0 and M_A ⪰ 0 already imply M ≻ 0.)
    let mut p = VehicleParams::from_ron_str(GOOD, "good").expect("parses");
    p.inertia_cg = vehicle_dynamics::params::Matrix3Spec::Full([
        [0.25, 0.3, 0.0],
        [0.3, 0.25, 0.0],
        [0.0, 0.0, 0.4],
    ]);
    let e = Vehicle::from_params(p).expect_err("indefinite");
    let msg = e.to_string();
    assert!(
        msg.starts_with("<parameters>: field `inertia_cg` must be positive definite"),
        "{msg}"
    );
    match e {
        VehicleError::Invalid {
            problem: PhysicalError::NotPositiveDefinite { min_eigenvalue, .. },
            ..
        } => {
            assert!((min_eigenvalue + 0.05).abs() < 1e-12, "{min_eigenvalue}");
        }
        other => panic!("{other}"),
    }
}

#[test]
fn bluerov2_heavy_fixtures_carry_the_eight_thruster_frame_and_others_are_ideal() {
    use vehicle_dynamics::thrusters::{ThrustModel, ThrusterLayout, bluerov2_heavy};
    for (file, v) in common::shipped() {
        match v.thrusters() {
            Some(layout) => {
                assert!(file.starts_with("bluerov2_heavy"), "{file}");
                // The same poses as the crate's BlueROV2 Heavy preset, whatever the limits.
                let preset = ThrusterLayout::new(&bluerov2_heavy(ThrustModel::VonBenzon))
                    .expect("valid preset");
                assert_eq!(layout.len(), 8, "{file}");
                assert!((layout.matrix() - preset.matrix()).amax() < 1e-12, "{file}");
            }
            None => assert!(!file.starts_with("bluerov2_heavy"), "{file}"),
        }
    }
    // Without a `thrusters` field: ideal actuation.
    assert!(
        Vehicle::from_ron_str(GOOD, "good.ron")
            .expect("valid")
            .thrusters()
            .is_none()
    );
}

fn with_thrusters(list: &str) -> String {
    GOOD.replace(
        "r_b: (0.0, 0.0, -0.02),",
        &format!("r_b: (0.0, 0.0, -0.02),\n    thrusters: [{list}],"),
    )
}

/// Six thrusters, one per DOF (B = I); `k` of them replaced by `bad`.
fn six(bad: Option<(usize, &str)>) -> String {
    let good = [
        "(position: (0.0, 0.0, 0.0), direction: (1.0, 0.0, 0.0), model: Limits(forward: 20.0, reverse: 15.0))",
        "(position: (0.0, 0.0, 0.0), direction: (0.0, 1.0, 0.0), model: Limits(forward: 20.0, reverse: 15.0))",
        "(position: (0.0, 0.0, 0.0), direction: (0.0, 0.0, 1.0), model: Limits(forward: 20.0, reverse: 15.0))",
        "(position: (0.0, 1.0, 0.0), direction: (0.0, 0.0, 1.0), model: T200(volts: 12.0))",
        "(position: (0.0, 0.0, 1.0), direction: (1.0, 0.0, 0.0), model: T200(volts: 12.0))",
        "(position: (1.0, 0.0, 0.0), direction: (0.0, 1.0, 0.0), model: VonBenzon, lag: 0.05, deadband: 0.5)",
    ];
    let mut v: Vec<String> = good.iter().map(|s| (*s).to_owned()).collect();
    if let Some((k, text)) = bad {
        v[k] = text.to_owned();
    }
    with_thrusters(&v.join(",\n        "))
}

#[test]
fn a_valid_thruster_list_loads_and_round_trips() {
    let v = Vehicle::from_ron_str(&six(None), "six.ron").expect("valid");
    let l = v.thrusters().expect("has thrusters");
    assert_eq!(l.len(), 6);
    assert_eq!((l.upper()[3], l.lower()[3]), (36.4, -28.6));
    assert_eq!(l.lag()[5], 0.05);
    let text = v.params().to_ron_string().expect("serialises");
    let back = VehicleParams::from_ron_str(&text, "round-trip").expect("parses");
    assert_eq!(&back, v.params());
}

#[test]
fn bad_thruster_files_name_the_file_the_field_and_the_value() {
    let cases = [
        (
            six(Some((
                3,
                "(position: (0.0, 1.0, 0.0), direction: (0.0, 0.0, 0.0), model: T200(volts: 12.0))",
            ))),
            "thrusters[3].direction",
            "zero length: [0.0, 0.0, 0.0]",
        ),
        (
            six(Some((
                0,
                "(position: (0.0, 0.0, 0.0), direction: (1.0, 0.0, 0.0), model: Limits(forward: 0.0, reverse: 15.0))",
            ))),
            "thrusters[0].model",
            "`forward` must be > 0 N",
        ),
        (
            six(Some((
                1,
                "(position: (0.0, 0.0, 0.0), direction: (0.0, 1.0, 0.0), model: Limits(forward: -3.0, reverse: 15.0))",
            ))),
            "thrusters[1].model",
            "got -3",
        ),
        (
            six(Some((
                2,
                "(position: (0.0, 0.0, NaN), direction: (0.0, 0.0, 1.0), model: VonBenzon)",
            ))),
            "thrusters[2].position",
            "non-finite entry NaN",
        ),
        (
            // Thruster 5 duplicates thruster 0: no yaw authority, rank 5.
            six(Some((
                5,
                "(position: (0.0, 0.0, 0.0), direction: (1.0, 0.0, 0.0), model: VonBenzon)",
            ))),
            "thrusters",
            "rank < 6",
        ),
    ];
    for (text, field, value) in cases {
        let msg = refuse(&text);
        assert!(
            msg.starts_with("bad.ron: ")
                && msg.contains(&format!("field `{field}`"))
                && msg.contains(value),
            "{msg}"
        );
    }
    // And through a file on disk, the path is named.
    let dir = std::env::temp_dir().join(format!("vd-thrusters-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("bad_thrusters.ron");
    std::fs::write(&path, cases_zero_direction()).expect("write");
    let e = Vehicle::from_file(&path).expect_err("refused").to_string();
    assert!(
        e.contains("bad_thrusters.ron") && e.contains("thrusters[3].direction"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn cases_zero_direction() -> String {
    six(Some((
        3,
        "(position: (0.0, 1.0, 0.0), direction: (0.0, 0.0, 0.0), model: T200(volts: 12.0))",
    )))
}

/// `VehicleParams` is `#[non_exhaustive]`: outside the crate it is built by its constructor. The
/// shipped BlueROV2 Heavy rebuilt from its parts is the file's vehicle, field for field.
#[test]
fn a_vehicle_built_from_its_parts_is_the_file_vehicle() {
    let file = vehicle_dynamics::Vehicle::bluerov2_heavy();
    let p = file.params().clone();
    let mut rebuilt = vehicle_dynamics::VehicleParams::new(
        p.name.clone(),
        p.mass,
        p.inertia_cg.clone(),
        p.added_mass.clone(),
        p.linear_damping.clone(),
        p.quadratic_damping.clone(),
        p.weight,
        p.buoyancy,
    )
    .with_centres(p.r_g, p.r_b)
    .with_source(p.source.clone())
    .with_thrusters(p.thrusters.clone());
    rebuilt.conversions = p.conversions.clone();
    assert_eq!(rebuilt, p);
    let v = vehicle_dynamics::Vehicle::from_params(rebuilt).expect("valid");
    use vehicle_dynamics::VehicleModel;
    assert_eq!(v.mass_matrix(), file.mass_matrix());
    // The defaults of the constructor: centres at the origin, no thrusters.
    let bare = vehicle_dynamics::VehicleParams::new(
        "bare",
        p.mass,
        p.inertia_cg.clone(),
        p.added_mass.clone(),
        p.linear_damping.clone(),
        p.quadratic_damping.clone(),
        p.weight,
        p.buoyancy,
    );
    assert_eq!((bare.r_g, bare.r_b), ([0.0; 3], [0.0; 3]));
    assert!(bare.thrusters.is_empty() && bare.source.is_empty());
    vehicle_dynamics::Vehicle::from_params(bare).expect("a vehicle without thrusters is valid");
}
