//! Runs only the sensor study of the report and prints its Markdown (a quicker loop than the whole
//! report when tuning an estimator): `cargo run --release -p case-study --example sensor_study`.

fn main() {
    let scenario = match closed_loop::Scenario::paper() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let t = std::time::Instant::now();
    if std::env::args().nth(1).as_deref() == Some("--check") {
        let raw = case_study::report::sensors::typical_cell(
            &scenario,
            1.0,
            None,
            1.0,
            sg_adaptive::Robust::default(),
            &[7],
        );
        let pass = case_study::report::sensors::typical_cell(
            &scenario,
            1.0,
            Some(sg_adaptive::estimation::EstimatorKind::Kinematic),
            1e4,
            sg_adaptive::Robust::default(),
            &[7],
        );
        println!(
            "{:?}\n{:?}",
            raw.map(|r| r.median_eta),
            pass.map(|r| r.median_eta)
        );
        return;
    }
    if std::env::args().nth(1).as_deref() == Some("--tune") {
        use sg_adaptive::estimation::EstimatorKind;
        let kinds: Vec<EstimatorKind> = if std::env::args().nth(2).as_deref() == Some("force") {
            vec![EstimatorKind::ForceInput]
        } else {
            vec![EstimatorKind::Kinematic, EstimatorKind::Model]
        };
        let accels: Vec<f64> = std::env::args()
            .nth(3)
            .map(|s| s.split(',').filter_map(|x| x.parse().ok()).collect())
            .unwrap_or_else(|| vec![0.5, 1.0, 2.0, 4.0, 8.0]);
        for kind in kinds {
            for &a in &accels {
                for (rname, robust) in [
                    ("none", sg_adaptive::Robust::default()),
                    (
                        "projection 10",
                        case_study::report::sensors::recommended_robust(),
                    ),
                ] {
                    match case_study::report::sensors::typical_cell(
                        &scenario,
                        1.0,
                        Some(kind),
                        a,
                        robust,
                        &[7, 8, 9, 10, 11],
                    ) {
                        Ok(r) => println!(
                            "{kind:?} σ_a = {a}, {rname}: {:.2e} ({:.2e} – {:.2e}), peak τ {:.0}, chatter {:.1}",
                            r.median_eta,
                            r.median_eta_range.0,
                            r.median_eta_range.1,
                            r.peak_tau_after_1s,
                            r.chatter
                        ),
                        Err(e) => println!("{e}"),
                    }
                }
            }
        }
        return;
    }
    let st = case_study::report::sensors::sensor_study(&scenario);
    println!("{}", case_study::report::sensors::sensor_markdown(&st));
    for s in &st.skipped {
        println!("- {s}");
    }
    eprintln!("{:.1} s", t.elapsed().as_secs_f64());
}
