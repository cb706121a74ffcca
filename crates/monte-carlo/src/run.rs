//! One run of a sweep: its factors, its closed loop (panics contained) and its row of `runs.csv`.

use crate::MonteCarloError;
use crate::spec::{SweepSpec, Uncertainty};
use closed_loop::Scenario;
use closed_loop::summarise;
use closed_loop::{RunOptions, run_config};
use vehicle_dynamics::params::{Matrix6Spec, QuadraticDampingSpec, VehicleParams};
use vehicle_dynamics::{Matrix6, Vehicle};

pub use closed_loop::ensemble::RunOutcome;

/// The result of one run, as a row of `runs.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct RunRow {
    /// Run index.
    pub index: u64,
    /// The sampled factors.
    pub factors: Vec<f64>,
    /// How it ended.
    pub outcome: RunOutcome,
    /// Transient length (s).
    pub transient: Option<f64>,
    /// Steady median ‖η̃‖.
    pub residual_median: Option<f64>,
    /// Steady max ‖η̃‖.
    pub residual_max: Option<f64>,
    /// max ‖τ‖.
    pub peak_tau: Option<f64>,
}

fn fmt_opt(x: Option<f64>) -> String {
    x.map_or(String::new(), |v| format!("{v:e}"))
}

impl RunRow {
    /// The fields of its `runs.csv` row.
    pub(crate) fn record(&self) -> Vec<String> {
        let mut r = vec![self.index.to_string(), self.index.to_string()];
        r.extend(self.factors.iter().map(|f| format!("{f:e}")));
        r.extend([
            self.outcome.name().to_owned(),
            fmt_opt(self.outcome.time()),
            self.outcome.cause(),
            fmt_opt(self.transient),
            fmt_opt(self.residual_median),
            fmt_opt(self.residual_max),
            fmt_opt(self.peak_tau),
        ]);
        r
    }
}

/// The header of `runs.csv`.
pub(crate) fn csv_header(spec: &SweepSpec) -> Vec<String> {
    let mut r = vec!["index".to_owned(), "stream".to_owned()];
    r.extend(spec.factor_names());
    r.extend(
        [
            "outcome",
            "time",
            "cause",
            "transient",
            "residual_median",
            "residual_max",
            "peak_tau",
        ]
        .map(str::to_owned),
    );
    r
}

/// CSV text of records (RFC 4180 quoting where a field needs it, `\n` line ends): a cause with
/// commas, quotes or line breaks survives intact.
pub(crate) fn csv_text<'a, I, R>(records: I) -> Result<Vec<u8>, MonteCarloError>
where
    I: IntoIterator<Item = R>,
    R: IntoIterator<Item = &'a String>,
{
    let mut w = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    for r in records {
        w.write_record(r).map_err(|e| MonteCarloError::Encode {
            what: "a runs.csv row",
            message: e.to_string(),
        })?;
    }
    w.into_inner().map_err(|e| MonteCarloError::Encode {
        what: "runs.csv",
        message: e.to_string(),
    })
}

/// The header and the first `rows` records of a `runs.csv` (a torn record after them is
/// ignored: it belongs to a chunk the checkpoint does not count).
///
/// # Errors
/// I/O, a malformed record among the first `rows`, or fewer complete records than `rows` (rows
/// were lost behind the checkpoint).
pub(crate) fn read_rows(
    path: &std::path::Path,
    rows: usize,
) -> Result<(Vec<String>, Vec<Vec<String>>), MonteCarloError> {
    let malformed = |message: String| MonteCarloError::Malformed {
        path: path.to_owned(),
        message,
    };
    let file = std::fs::File::open(path).map_err(MonteCarloError::io(path))?;
    let mut r = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(file);
    let header: Vec<String> = r
        .headers()
        .map_err(|e| malformed(format!("unreadable header: {e}")))?
        .iter()
        .map(str::to_owned)
        .collect();
    let mut out = Vec::with_capacity(rows.min(1 << 20));
    for rec in r.records().take(rows) {
        let rec = rec.map_err(|e| malformed(format!("row {}: {e}", out.len() + 1)))?;
        out.push(rec.iter().map(str::to_owned).collect());
    }
    if out.len() < rows {
        return Err(malformed(format!(
            "holds {} complete rows but its checkpoint counts {rows}: rows were lost (the file was truncated or edited); delete the folder to start the sweep again",
            out.len()
        )));
    }
    Ok((header, out))
}

/// The scenario of run `index`: the base with its plant perturbed by `factors` (drawn by
/// [`SweepSpec::sample`]) and the M the controller is told.
///
/// # Errors
/// A perturbed vehicle that is not physical.
pub fn perturbed(
    base: &Scenario,
    spec: &SweepSpec,
    factors: &[f64],
    index: u64,
) -> Result<Scenario, MonteCarloError> {
    let u = &spec.uncertainty;
    let mut p = base.vehicle().params().clone();
    let mut it = factors.iter().copied();
    // The factors in the order `SweepSpec::factor_names` gives them.
    let mut next = || it.next().unwrap_or(1.0);
    perturb_params(&mut p, u, &mut next);
    let controller_mass = told_mass(base, &p, spec, &mut next);
    let limit_factor = u.thrust_limits.as_ref().map(|_| next());
    let lag = u.thruster_lag.as_ref().map(|_| next());
    let input_delay = u.input_delay.as_ref().map(|_| next());
    let vehicle = Vehicle::from_params(p).map_err(|e| MonteCarloError::Scenario(e.to_string()))?;
    let s = base
        .with_plant(vehicle, controller_mass)
        .and_then(|s| {
            s.with_spec(|sp| {
                // Each run its own noise (the seed mixed with the run index).
                if let Some(n) = sp.noise.as_mut() {
                    n.seed = super::spec::run_noise_seed(n.seed, index);
                }
                if let Some(sensors) = sp.sensors.as_mut() {
                    sensors.seed = super::spec::run_noise_seed(sensors.seed, index);
                }
                if let Some(d) = input_delay {
                    sp.timing.input_delay = d;
                }
                if !sp.timing.is_none() {
                    sp.timing.seed = super::spec::run_noise_seed(sp.timing.seed, index);
                }
                sp.plant = spec.plant;
            })
        })
        .map_err(|e| MonteCarloError::Scenario(e.to_string()))?;
    perturb_actuation(s, limit_factor, lag)
}

/// The plant's parameters times their factors: added mass, linear and quadratic damping, the
/// net weight, the centre of buoyancy.
fn perturb_params(p: &mut VehicleParams, u: &Uncertainty, next: &mut impl FnMut() -> f64) {
    if u.added_mass.is_some() {
        p.added_mass = Matrix6Spec::from_matrix(&(p.added_mass.to_matrix() * next()));
    }
    if u.linear_damping.is_some() {
        p.linear_damping = Matrix6Spec::from_matrix(&(p.linear_damping.to_matrix() * next()));
    }
    if u.quadratic_damping.is_some() {
        let m = p.quadratic_damping.to_matrices();
        p.quadratic_damping = QuadraticDampingSpec::PerDof(core::array::from_fn(|i| {
            Matrix6Spec::from_matrix(&(m[i] * next()))
        }));
    }
    if u.net_weight.is_some() {
        p.buoyancy = p.weight - next() * (p.weight - p.buoyancy);
    }
    if u.buoyancy_centre.is_some() {
        let f = next();
        p.r_b = p.r_b.map(|x| x * f);
    }
}

/// The M the controller is told: the base's, or its scalar or per-entry error.
fn told_mass(
    base: &Scenario,
    p: &VehicleParams,
    spec: &SweepSpec,
    next: &mut impl FnMut() -> f64,
) -> Matrix6 {
    let u = &spec.uncertainty;
    let plant_mass = u
        .controller_mass
        .is_some()
        .then(|| p.rigid_body_mass_matrix() + p.added_mass.to_matrix());
    match (plant_mass, u.controller_mass_error) {
        (None, _) => *base.controller_mass(),
        (Some(_), super::spec::MassError::ScalarOfNominal) => base.controller_mass() * next(),
        (Some(m), super::spec::MassError::PerEntryOfPlant) => {
            let m = 0.5 * (m + m.transpose());
            let mut c = m;
            for (i, j) in super::spec::upper_entries() {
                let f = next();
                c[(i, j)] = m[(i, j)] * f;
                c[(j, i)] = m[(j, i)] * f;
            }
            c
        }
    }
}

/// The thrusters' limits and lag times their factors (the scenario unchanged without either).
fn perturb_actuation(
    s: Scenario,
    limit_factor: Option<f64>,
    lag: Option<f64>,
) -> Result<Scenario, MonteCarloError> {
    let Some(a) = s.actuation() else {
        return Ok(s);
    };
    let mut layout = a.layout.clone();
    if let Some(f) = limit_factor {
        layout = layout
            .scaled_limits(f)
            .map_err(|e| MonteCarloError::Scenario(e.to_string()))?;
    }
    if lag.is_some() {
        layout = layout
            .with_dynamics(lag, None)
            .map_err(|e| MonteCarloError::Scenario(e.to_string()))?;
    }
    if limit_factor.is_none() && lag.is_none() {
        return Ok(s);
    }
    let actuation = closed_loop::Actuation {
        layout,
        ..a.clone()
    };
    s.with_actuation(actuation)
        .map_err(|e| MonteCarloError::Scenario(e.to_string()))
}

pub(crate) fn run_one(
    base: &Scenario,
    spec: &SweepSpec,
    seed: u64,
    index: u64,
    envelope_steps: usize,
    started: &(dyn Fn(u64) + Sync),
) -> (RunRow, Vec<f64>) {
    let factors = spec.sample(seed, index);
    let mut row = RunRow {
        index,
        factors: factors.clone(),
        outcome: RunOutcome::Failed {
            t: 0.0,
            cause: String::new(),
        },
        transient: None,
        residual_median: None,
        residual_max: None,
        peak_tau: None,
    };
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        started(index);
        let s = perturbed(base, spec, &factors, index)?;
        run_config(
            &s,
            &s.spec().controller,
            s.controller_mass(),
            RunOptions {
                lean: true,
                ..RunOptions::default()
            },
        )
        .map_err(|e| MonteCarloError::Scenario(e.to_string()))
    }));
    let run = match result {
        Err(panic) => {
            let cause = closed_loop::ensemble::panic_message(&*panic);
            // A panic outside the loop (which catches its own, at the period it happened in):
            // building the perturbed run, before its first period.
            row.outcome = RunOutcome::Failed { t: 0.0, cause };
            return (row, Vec::new());
        }
        Ok(Err(e)) => {
            row.outcome = RunOutcome::Failed {
                t: 0.0,
                cause: e.to_string(),
            };
            return (row, Vec::new());
        }
        Ok(Ok(run)) => run,
    };
    let sum = summarise(&run, base.residual_band().band);
    row.transient = sum.transient;
    row.residual_median = sum.steady.map(|s| s.eta_err.median);
    row.residual_max = sum.steady.map(|s| s.eta_err.max);
    row.peak_tau = Some(sum.peak_tau);
    row.outcome = RunOutcome::of(&run, &sum);
    let errs = run
        .records
        .iter()
        .take(envelope_steps)
        .map(|r| r.eta_err)
        .collect();
    (row, errs)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The controller's M of a run, both ways: one factor on the unperturbed M, or each of the 21
    /// entries of the perturbed plant's M (M_RB + the drawn M_A) times its own factor, symmetric.
    #[test]
    fn the_controllers_mass_error_is_applied_as_the_spec_says() {
        use crate::spec::{MassError, SweepSpec, upper_entries};
        let base = closed_loop::Scenario::paper().expect("valid");
        let mut spec = SweepSpec::paper();
        let factors = spec.sample(spec.seed, 3);
        let names = spec.factor_names();
        assert_eq!(names.len(), factors.len());
        let s = perturbed(&base, &spec, &factors, 3).expect("physical");
        let k = names
            .iter()
            .position(|n| n == "controller_mass")
            .expect("a column");
        assert_eq!(*s.controller_mass(), base.controller_mass() * factors[k]);

        spec.uncertainty.controller_mass_error = MassError::PerEntryOfPlant;
        let factors = spec.sample(spec.seed, 3);
        let names = spec.factor_names();
        assert_eq!(names.len(), factors.len());
        assert_eq!(
            names
                .iter()
                .filter(|n| n.starts_with("controller_mass_"))
                .count(),
            21
        );
        let first = names
            .iter()
            .position(|n| n == "controller_mass_11")
            .expect("a column");
        assert_eq!(names[first + 1], "controller_mass_12");
        assert_eq!(names[first + 20], "controller_mass_66");
        let s = perturbed(&base, &spec, &factors, 3).expect("physical");
        let plant = *vehicle_dynamics::VehicleModel::mass_matrix(s.vehicle());
        // The plant's M here is the perturbed one: its added mass differs from the base's.
        assert!((plant - base.controller_mass()).amax() > 1e-3);
        for (n, (i, j)) in upper_entries().enumerate() {
            let f = factors[first + n];
            assert!(
                (0.9..=1.1).contains(&f),
                "factor {f} outside the truncation"
            );
            for (a, b) in [(i, j), (j, i)] {
                let want = plant[(a, b)] * f;
                assert!(
                    (s.controller_mass()[(a, b)] - want).abs() <= 1e-12 * (1.0 + want.abs()),
                    "M_c[{a}][{b}] = {} vs {want}",
                    s.controller_mass()[(a, b)]
                );
            }
        }
        // Not one common factor: the diagonal entries' ratios differ.
        let r = |i: usize| s.controller_mass()[(i, i)] / plant[(i, i)];
        assert!((r(0) - r(1)).abs() > 1e-6);
    }

    #[test]
    fn a_cause_with_commas_quotes_and_line_breaks_survives_runs_csv() {
        let cause = "vehicle: field `r_b`, value \"(0, 0, 1e9)\"\nsecond line".to_owned();
        let header: Vec<String> = ["index", "cause"].map(str::to_owned).to_vec();
        let row = vec!["7".to_owned(), cause.clone()];
        let text = csv_text([&header, &row]).expect("encodes");
        let path = std::env::temp_dir().join(format!("cs-csv-{}.csv", std::process::id()));
        std::fs::write(&path, &text).expect("write");
        let (h, rows) = read_rows(&path, 1).expect("reads back");
        assert_eq!(h, header);
        assert_eq!(rows, vec![row]);
        // Fields without special characters are written as before (no quotes): unchanged files.
        let plain = csv_text([&vec!["1".to_owned(), "converged".to_owned()]]).expect("encodes");
        assert_eq!(plain, b"1,converged\n");
        // Asking for more rows than are there is an error naming the loss.
        let e = read_rows(&path, 2).expect_err("only one row");
        assert!(e.to_string().contains("rows were lost"), "{e}");
        std::fs::remove_file(&path).ok();
    }
}
