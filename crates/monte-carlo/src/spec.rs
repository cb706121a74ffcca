//! The sweep specification (RON): the base scenario, the uncertain factors and their bounded
//! distributions, and the perturbed scenario of one run.

use crate::MonteCarloError;
use closed_loop::scenario::Method;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// A bounded distribution of a multiplicative factor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Distribution {
    /// Uniform on [lo, hi].
    Uniform {
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// Normal(mean, sd) restricted to [lo, hi] (redrawn until inside).
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        sd: f64,
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// exp(Normal(mu, sigma)) restricted to [lo, hi] (redrawn until inside).
    LogNormal {
        /// Mean of the logarithm.
        mu: f64,
        /// Standard deviation of the logarithm.
        sigma: f64,
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
}

impl Distribution {
    pub(crate) fn bounds(&self) -> (f64, f64) {
        match *self {
            Self::Uniform { lo, hi }
            | Self::Normal { lo, hi, .. }
            | Self::LogNormal { lo, hi, .. } => (lo, hi),
        }
    }

    /// What is wrong with the distribution's parameters, if anything.
    fn check(&self) -> Result<(), String> {
        let (lo, hi) = self.bounds();
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(format!(
                "bounds must be finite with lo < hi, got [{lo}, {hi}]"
            ));
        }
        match *self {
            Self::Normal { mean, sd, .. } if !(mean.is_finite() && sd.is_finite() && sd > 0.0) => {
                Err(format!(
                    "Normal needs a finite mean and sd > 0, got ({mean}, {sd})"
                ))
            }
            Self::LogNormal { mu, sigma, .. }
                if !(mu.is_finite() && sigma.is_finite() && sigma > 0.0) =>
            {
                Err(format!(
                    "LogNormal needs a finite mu and sigma > 0, got ({mu}, {sigma})"
                ))
            }
            Self::LogNormal { lo, .. } if lo <= 0.0 => {
                Err(format!("LogNormal bounds must be > 0, got lo = {lo}"))
            }
            _ => {
                // The bounds must hold a useful share of the probability: draws outside are
                // redrawn (up to 1000 times, then clamped), so a share below MIN_MASS would
                // give a sweep of clamped bounds instead of the distribution asked for.
                let mass = self.mass_inside();
                if mass < MIN_MASS {
                    Err(format!(
                        "[{lo}, {hi}] holds {mass:.1e} of the distribution's probability (at \
                         least {MIN_MASS} is needed: draws outside the bounds are redrawn); \
                         widen the bounds or move the centre"
                    ))
                } else {
                    Ok(())
                }
            }
        }
    }

    /// The probability of [lo, hi] under the untruncated distribution.
    fn mass_inside(&self) -> f64 {
        let (lo, hi) = self.bounds();
        let between = |a: f64, b: f64| standard_normal_cdf(b) - standard_normal_cdf(a);
        match *self {
            Self::Uniform { .. } => 1.0,
            Self::Normal { mean, sd, .. } => between((lo - mean) / sd, (hi - mean) / sd),
            Self::LogNormal { mu, sigma, .. } => {
                between((lo.ln() - mu) / sigma, (hi.ln() - mu) / sigma)
            }
        }
    }

    fn sample(&self, rng: &mut ChaCha8Rng) -> f64 {
        let (lo, hi) = self.bounds();
        match *self {
            Self::Uniform { .. } => lo + (hi - lo) * rng.random::<f64>(),
            Self::Normal { mean, sd, .. } => bounded(rng, lo, hi, |r| {
                mean + sd * r.sample::<f64, _>(StandardNormal)
            }),
            Self::LogNormal { mu, sigma, .. } => bounded(rng, lo, hi, |r| {
                (mu + sigma * r.sample::<f64, _>(StandardNormal)).exp()
            }),
        }
    }
}

/// The least probability a truncated distribution's bounds must hold: with 1000 redraws, a
/// draw is clamped with probability below 0.99¹⁰⁰⁰ ≈ 4e-5.
const MIN_MASS: f64 = 0.01;

/// Φ(x), the standard normal CDF, from erfc by Abramowitz & Stegun 7.1.26 (absolute error
/// below 1.5e-7: enough to compare with [`MIN_MASS`]).
fn standard_normal_cdf(x: f64) -> f64 {
    let z = x / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * z.abs());
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let erfc_abs = poly * (-z * z).exp();
    if z >= 0.0 {
        1.0 - 0.5 * erfc_abs
    } else {
        0.5 * erfc_abs
    }
}

/// Redraws until inside [lo, hi]; after 1000 misses the value is clamped (deterministically).
fn bounded(
    rng: &mut ChaCha8Rng,
    lo: f64,
    hi: f64,
    mut draw: impl FnMut(&mut ChaCha8Rng) -> f64,
) -> f64 {
    let mut x = draw(rng);
    for _ in 0..1000 {
        if (lo..=hi).contains(&x) {
            return x;
        }
        x = draw(rng);
    }
    x.clamp(lo, hi)
}

/// Which parameter groups are uncertain, and how. Absent groups keep their nominal values.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Uncertainty {
    /// A factor on the added-mass matrix M_A (so on M and on C_A(ν)).
    #[serde(default)]
    pub added_mass: Option<Distribution>,
    /// A factor on D_l.
    #[serde(default)]
    pub linear_damping: Option<Distribution>,
    /// An independent factor on each D_qi (six draws).
    #[serde(default)]
    pub quadratic_damping: Option<Distribution>,
    /// A factor on the net weight W − B (B is changed, W kept).
    #[serde(default)]
    pub net_weight: Option<Distribution>,
    /// A factor on the centre of buoyancy r_b (the righting arm).
    #[serde(default)]
    pub buoyancy_centre: Option<Distribution>,
    /// The error of the M the controller is given (M itself is estimated in practice): the
    /// distribution of a factor, applied as [`controller_mass_error`](Self::controller_mass_error)
    /// says.
    #[serde(default)]
    pub controller_mass: Option<Distribution>,
    /// How [`controller_mass`](Self::controller_mass) is applied: one scalar on the vehicle's
    /// *unperturbed* M ([`MassError::ScalarOfNominal`], the default, which the published figures
    /// use), or an independent factor on each of the 21 distinct entries of the *perturbed
    /// plant's* M ([`MassError::PerEntryOfPlant`]: a user's uncertainty about their own vehicle).
    #[serde(default, skip_serializing_if = "MassError::is_default")]
    pub controller_mass_error: MassError,
    /// A factor on every thruster's forward and reverse limits (battery state, wear, ventilation).
    /// Needs thruster-limited runs (`actuators`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thrust_limits: Option<Distribution>,
    /// The thrusters' lag time constant in seconds (not a factor: it replaces the lag). Needs
    /// `actuators`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thruster_lag: Option<Distribution>,
    /// The loop's input delay δ in seconds (not a factor: it replaces the timing's
    /// `input_delay`, the jitter kept); δ + jitter within
    /// [`MAX_INPUT_DELAY_PERIODS`](closed_loop::MAX_INPUT_DELAY_PERIODS) periods.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input_delay: Option<Distribution>,
}

/// How the controller's M is perturbed in a sweep ([`Uncertainty::controller_mass`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum MassError {
    /// M_c = f · M₀: one factor f on the vehicle's unperturbed mass matrix M₀ (the added mass
    /// drawn for the plant does not reach the controller).
    #[default]
    ScalarOfNominal,
    /// (M_c)ᵢⱼ = (M_c)ⱼᵢ = fᵢⱼ · Mᵢⱼ for the 21 entries i ≤ j of the perturbed plant's M, each f
    /// drawn independently (zero entries stay zero). A draw that leaves M_c not positive
    /// definite fails that run (refused by the controller), never the sweep.
    PerEntryOfPlant,
}

impl MassError {
    fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// How many factors one run draws for the controller's M.
    pub const fn draws(self) -> usize {
        match self {
            Self::ScalarOfNominal => 1,
            Self::PerEntryOfPlant => 21,
        }
    }
}

/// The (i, j), i ≤ j, of the 21 distinct entries of a symmetric 6×6 matrix, row by row: the
/// order of the per-entry factors of [`MassError::PerEntryOfPlant`].
pub fn upper_entries() -> impl Iterator<Item = (usize, usize)> {
    (0..6).flat_map(|i| (i..6).map(move |j| (i, j)))
}

/// Where the base scenario comes from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum BaseScenario {
    /// The embedded paper case study.
    Paper,
    /// A scenario file (relative to the spec file).
    File(PathBuf),
}

fn default_runs() -> usize {
    1000
}

/// The most runs a sweep may have (its summary keeps 8 bytes per run per figure of merit).
pub const MAX_RUNS: usize = 100_000_000;

/// The most runs per chunk (a chunk's results are held in memory until written).
pub const MAX_CHUNK: usize = 1_000_000;

/// What is wrong with a run count, if anything.
pub(crate) fn check_runs(runs: usize) -> Result<(), String> {
    if (1..=MAX_RUNS).contains(&runs) {
        Ok(())
    } else {
        Err(format!("must lie in 1 ..= {MAX_RUNS}, got {runs}"))
    }
}
fn default_chunk() -> usize {
    256
}

/// Where a spec was read from, for its errors — not part of the spec's identity: two specs
/// with the same fields are equal whatever files they came from (a sweep resumed from another
/// path is the same sweep).
#[derive(Clone, Debug, Default)]
pub struct Origin(pub String);

impl PartialEq for Origin {
    fn eq(&self, _other: &Self) -> bool {
        true
    }
}

/// A sweep specification (RON).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// The base scenario.
    pub scenario: BaseScenario,
    /// The number of runs (the command line may override it).
    #[serde(default = "default_runs")]
    pub runs: usize,
    /// The master seed (the command line may override it).
    #[serde(default)]
    pub seed: u64,
    /// The plant integrator of every run (default: the case study's, DOP853 at 3e-13; RK4 with
    /// 0.02 s substeps is ~2× cheaper per run and its error, ≲ 2e-5 per period, is still below the
    /// residual being measured).
    #[serde(default = "default_sweep_plant")]
    pub plant: Method,
    /// The uncertain groups.
    pub uncertainty: Uncertainty,
    /// Runs per checkpoint.
    #[serde(default = "default_chunk")]
    pub chunk: usize,
    /// Thruster-limited runs: replaces the base scenario's `actuators` (default: the base
    /// scenario's own, ideal actuation for the paper's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub actuators: Option<closed_loop::ActuatorSpec>,
    /// Sensor models for every run (replaces the base scenario's `noise` and `sensors`); each
    /// run draws its own noise: the seed is mixed with the run index.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensors: Option<closed_loop::SensorSpec>,
    /// An estimator in front of the controller (replaces the base scenario's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimator: Option<closed_loop::scenario::EstimatorSpec>,
    /// Robust modifications of the adaptive law (replaces the base scenario's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robust: Option<sg_adaptive::Robust>,
    /// The loop's timing for every run (replaces the base scenario's `timing`); each run draws
    /// its own jitter: the seed is mixed with the run index.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub timing: Option<closed_loop::TimingSpec>,
    /// Where the spec was read from (set by [`SweepSpec::from_ron_str`]; empty for a spec built
    /// in code): its errors name it.
    #[serde(skip)]
    pub origin: Origin,
}

/// The noise seed of run `index` for a base seed: distinct per run, the same for any thread
/// count (a SplitMix64 step of seed ⊕ index).
pub fn run_noise_seed(seed: u64, index: u64) -> u64 {
    let mut z = seed ^ index.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

fn default_sweep_plant() -> Method {
    Method::Dop853 { tolerance: 3e-13 }
}

impl SweepSpec {
    /// The default sweep: the paper's case study with ±30 % added mass (uniform), damping ×/÷ 2
    /// (log-normal, σ = 0.35, truncated to [0.5, 2]), ±50 % net weight, ±30 % righting arm (both
    /// uniform), and the controller's M one scalar factor (normal, σ = 3 %, truncated to ±10 %) on
    /// the vehicle's unperturbed M ([`MassError::ScalarOfNominal`]).
    pub fn paper() -> Self {
        Self {
            scenario: BaseScenario::Paper,
            runs: default_runs(),
            seed: 1,
            plant: default_sweep_plant(),
            uncertainty: Uncertainty {
                added_mass: Some(Distribution::Uniform { lo: 0.7, hi: 1.3 }),
                linear_damping: Some(Distribution::LogNormal {
                    mu: 0.0,
                    sigma: 0.35,
                    lo: 0.5,
                    hi: 2.0,
                }),
                quadratic_damping: Some(Distribution::LogNormal {
                    mu: 0.0,
                    sigma: 0.35,
                    lo: 0.5,
                    hi: 2.0,
                }),
                net_weight: Some(Distribution::Uniform { lo: 0.5, hi: 1.5 }),
                buoyancy_centre: Some(Distribution::Uniform { lo: 0.7, hi: 1.3 }),
                controller_mass: Some(Distribution::Normal {
                    mean: 1.0,
                    sd: 0.03,
                    lo: 0.9,
                    hi: 1.1,
                }),
                controller_mass_error: MassError::ScalarOfNominal,
                thrust_limits: None,
                thruster_lag: None,
                input_delay: None,
            },
            chunk: default_chunk(),
            actuators: None,
            sensors: None,
            estimator: None,
            robust: None,
            timing: None,
            origin: Origin::default(),
        }
    }

    /// Parses a spec; `origin` names it in errors.
    ///
    /// # Errors
    /// Malformed RON (with line:column) or invalid values.
    pub fn from_ron_str(text: &str, origin: &str) -> Result<Self, MonteCarloError> {
        let mut s: Self = ron::from_str(text).map_err(|e| MonteCarloError::Parse {
            origin: origin.to_owned(),
            line: e.span.start.line,
            column: e.span.start.col,
            message: e.code.to_string(),
        })?;
        s.validate(origin)?;
        s.origin = Origin(origin.to_owned());
        Ok(s)
    }

    /// The file the spec came from, for errors (`the sweep spec` for one built in code).
    pub fn origin(&self) -> &str {
        if self.origin.0.is_empty() {
            "the sweep spec"
        } else {
            &self.origin.0
        }
    }

    /// Checks every value; `origin` names the spec in the error.
    ///
    /// # Errors
    /// [`MonteCarloError::InvalidSpec`] with the field and the value.
    pub fn validate(&self, origin: &str) -> Result<(), MonteCarloError> {
        let invalid = |field: &str, message: String| MonteCarloError::InvalidSpec {
            origin: origin.to_owned(),
            field: field.to_owned(),
            message,
        };
        let u = &self.uncertainty;
        for (name, d) in [
            ("added_mass", &u.added_mass),
            ("linear_damping", &u.linear_damping),
            ("quadratic_damping", &u.quadratic_damping),
            ("net_weight", &u.net_weight),
            ("buoyancy_centre", &u.buoyancy_centre),
            ("controller_mass", &u.controller_mass),
            ("thrust_limits", &u.thrust_limits),
            ("thruster_lag", &u.thruster_lag),
            ("input_delay", &u.input_delay),
        ] {
            if let Some(d) = d {
                let field = format!("uncertainty.{name}");
                d.check().map_err(|m| invalid(&field, m))?;
                let (lo, hi) = d.bounds();
                if name == "input_delay" {
                    // The bound in periods is checked with the base scenario's h (`sweep`).
                    if lo < 0.0 {
                        return Err(invalid(
                            &field,
                            format!("a delay must be ≥ 0 s, got lo = {lo}"),
                        ));
                    }
                } else if name == "thruster_lag" {
                    if !(0.0..=1.0).contains(&lo) || hi > 1.0 {
                        return Err(invalid(
                            &field,
                            format!("a lag time constant must lie in [0, 1] s, got [{lo}, {hi}]"),
                        ));
                    }
                } else if name != "net_weight" && lo <= 0.0 {
                    return Err(invalid(
                        &field,
                        format!("a factor on a mass, damping or arm must stay > 0, lo = {lo}"),
                    ));
                }
            }
        }
        if !(1..=MAX_CHUNK).contains(&self.chunk) {
            return Err(invalid(
                "chunk",
                format!("must lie in 1 ..= {MAX_CHUNK}, got {}", self.chunk),
            ));
        }
        check_runs(self.runs).map_err(|m| invalid("runs", m))?;
        // The substep bound of RK4 depends on h, which the base scenario gives: checked again
        // with it by `sweep`; here everything that does not depend on h.
        self.plant
            .validate(1e-3)
            .map_err(|m| invalid("plant", m.to_string()))?;
        Ok(())
    }

    /// The spec as RON (the manifest keeps it, to recognise the sweep on resume and merge).
    ///
    /// # Errors
    /// [`MonteCarloError::Encode`] (not expected for a valid spec).
    pub fn to_ron(&self) -> Result<String, MonteCarloError> {
        ron::ser::to_string(self).map_err(|e| MonteCarloError::Encode {
            what: "the sweep spec",
            message: e.to_string(),
        })
    }

    /// The names of the sampled factors, in draw order (the per-run CSV columns).
    pub fn factor_names(&self) -> Vec<String> {
        let u = &self.uncertainty;
        let mut v = Vec::new();
        if u.added_mass.is_some() {
            v.push("added_mass".to_owned());
        }
        if u.linear_damping.is_some() {
            v.push("linear_damping".to_owned());
        }
        if u.quadratic_damping.is_some() {
            v.extend((1..=6).map(|i| format!("quadratic_damping_{i}")));
        }
        for (d, n) in [
            (&u.net_weight, "net_weight"),
            (&u.buoyancy_centre, "buoyancy_centre"),
        ] {
            if d.is_some() {
                v.push(n.to_owned());
            }
        }
        if u.controller_mass.is_some() {
            match u.controller_mass_error {
                MassError::ScalarOfNominal => v.push("controller_mass".to_owned()),
                MassError::PerEntryOfPlant => v.extend(
                    upper_entries().map(|(i, j)| format!("controller_mass_{}{}", i + 1, j + 1)),
                ),
            }
        }
        for (d, n) in [
            (&u.thrust_limits, "thrust_limits"),
            (&u.thruster_lag, "thruster_lag"),
            (&u.input_delay, "input_delay"),
        ] {
            if d.is_some() {
                v.push(n.to_owned());
            }
        }
        v
    }

    /// The factors of run `index` (depends on the seed and the index only).
    pub fn sample(&self, seed: u64, index: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(index);
        let u = &self.uncertainty;
        let mut v = Vec::new();
        let mut draw = |d: &Option<Distribution>, n: usize| {
            if let Some(d) = d {
                for _ in 0..n {
                    v.push(d.sample(&mut rng));
                }
            }
        };
        draw(&u.added_mass, 1);
        draw(&u.linear_damping, 1);
        draw(&u.quadratic_damping, 6);
        draw(&u.net_weight, 1);
        draw(&u.buoyancy_centre, 1);
        draw(&u.controller_mass, u.controller_mass_error.draws());
        // Drawn last, so that adding them leaves the other factors of a run unchanged.
        draw(&u.thrust_limits, 1);
        draw(&u.thruster_lag, 1);
        draw(&u.input_delay, 1);
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_normal_cdf_matches_the_tables() {
        // Textbook values of Φ (Abramowitz & Stegun, table 26.1).
        for (x, phi) in [
            (0.0, 0.5),
            (1.0, 0.841_344_746),
            (1.96, 0.975_002_105),
            (-3.0, 0.001_349_898),
            (-1.5, 0.066_807_201),
            (2.5, 0.993_790_335),
        ] {
            let got = standard_normal_cdf(x);
            assert!((got - phi).abs() < 2e-7, "Φ({x}) = {got}, table {phi}");
        }
        assert_eq!(standard_normal_cdf(-40.0), 0.0);
        assert_eq!(standard_normal_cdf(40.0), 1.0);
    }

    #[test]
    fn the_mass_inside_the_bounds_is_that_of_the_untruncated_law() {
        let n = Distribution::Normal {
            mean: 1.0,
            sd: 0.5,
            lo: 0.5,
            hi: 1.5,
        };
        assert!((n.mass_inside() - 0.682_689_49).abs() < 1e-6);
        // exp(N(0, 1)) inside [e⁻², e²]: the ±2σ share.
        let l = Distribution::LogNormal {
            mu: 0.0,
            sigma: 1.0,
            lo: (-2.0f64).exp(),
            hi: 2.0f64.exp(),
        };
        assert!((l.mass_inside() - 0.954_499_74).abs() < 1e-6);
        // The shipped sweep's own laws pass.
        for d in [
            Distribution::Normal {
                mean: 1.0,
                sd: 0.03,
                lo: 0.9,
                hi: 1.1,
            },
            Distribution::LogNormal {
                mu: 0.0,
                sigma: 0.35,
                lo: 0.5,
                hi: 2.0,
            },
        ] {
            assert!(d.check().is_ok(), "{d:?}");
        }
    }
}
