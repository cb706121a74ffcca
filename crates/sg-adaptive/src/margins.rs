//! Margins of a configuration from the linearised discrete closed loop (`docs/derivation.md`,
//! *Margins*).
//!
//! Per DOF, the s = 1 law of (13)–(28) is a linear system when it is read on a double integrator
//! η̇ = ν, ν̇ = μu (μ = the ratio of the M the controller was given to the true one; 1 = exact),
//! sampled exactly at h with a loop delay D = kh + δ (over each period, u_{n−k−1} acts on
//! [0, δ) and u_{n−k} on [δ, h)): with b = hĜ the adaptive estimate and κ the adaptation's
//! effective gain (the fraction of ṽ one normalised update moves the one-step prediction by; its
//! cap κ_max = `step_bound`, lowered to h/T_a by `adaptation_time`, is the worst case and is what
//! is used here),
//!
//! ```text
//! (η̂, ν̂) = the Smith prediction over the declared L of (η, ν) with ν̇ = b_{n−1}/h + u_in flight
//! ṽ_n    = ν̂ + K_p η̂                      (14) with η_r = 0
//! b_n    = b_{n−1} + κ ṽ_n                (28), delayed and normalised
//! u_n    = −K_v ṽ_n − K_p ν̂ − b_n / h     (18): h u = −hK_vṽ − ν_{r,n} + ν_{r,n+1} − hĜ
//! ```
//!
//! The loop is stable iff the spectral radius of its transition matrix is below 1. The **delay
//! margin** is the largest D such that the loop is stable for every true delay in [0, D]
//! (scanned on a 2.5 ms grid, refined by bisection); the **gain margins** are the range of μ over
//! which it is stable at the declared delay. τ₂ (27) is not linear and is not in this model (a
//! configuration with τ₂ on is rated by its τ₁ + adaptation loop; the README states the simulated
//! figure beside it). J = I, one DOF at a time: the coupling of the 6-DOF vehicle and the
//! variation of κ with the regressors are what the simulated margin adds.

use crate::ConfigError;
use alloc::vec;
use alloc::vec::Vec;
#[cfg(not(feature = "std"))]
#[allow(unused_imports)]
use nalgebra::ComplexField as _;
use nalgebra::DMatrix;

/// The law of one DOF as the linear model reads it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearLaw {
    /// h (s).
    pub h: f64,
    /// K_p of this DOF (1/s).
    pub k_p: f64,
    /// K_v of this DOF (1/s).
    pub k_v: f64,
    /// κ, the adaptation's effective gain per period (0: no adaptation).
    pub kappa: f64,
    /// The declared prediction horizon L (s) of the Smith predictor (0: none).
    pub lead: f64,
}

/// The margins of one DOF.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DofMargins {
    /// The law of this DOF.
    pub law: LinearLaw,
    /// The spectral radius at the declared delay (< 1: stable).
    pub radius_at_declared: f64,
    /// The largest D (s) with the loop stable for every true delay in [0, D]; None when stable
    /// up to [`DELAY_SCAN_LIMIT`].
    pub delay_margin: Option<f64>,
    /// The largest μ ≥ 1 (the vehicle lighter than the given M by that factor) stable for every
    /// true delay in [0, L] (L the declared delay: the Smith predictor over-predicts a shorter
    /// one, and that is where a larger μ breaks the loop first); None when stable up to
    /// [`GAIN_SCAN_LIMIT`].
    pub gain_margin_up: Option<f64>,
    /// The smallest μ ≤ 1 (the vehicle heavier) stable for every true delay in [0, L]; 0 when
    /// stable down to 1/[`GAIN_SCAN_LIMIT`].
    pub gain_margin_down: f64,
}

/// A configuration's margins: the worst DOF and each DOF.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Margins {
    /// The declared loop delay L = delay + measurement age (s).
    pub declared: f64,
    /// The smallest delay margin over the DOFs (None: every DOF stable up to the scan limit).
    pub delay_margin: Option<f64>,
    /// The smallest upward gain margin over the DOFs.
    pub gain_margin_up: Option<f64>,
    /// The largest downward gain margin over the DOFs.
    pub gain_margin_down: f64,
    /// Per DOF (surge, sway, heave, roll, pitch, yaw).
    pub per_dof: [DofMargins; 6],
}

/// The delay scan stops here (s).
pub const DELAY_SCAN_LIMIT: f64 = 1.0;
/// The gain scan stops at this factor (and its inverse).
pub const GAIN_SCAN_LIMIT: f64 = 20.0;
const DELAY_GRID: f64 = 2.5e-3;

/// Effect at the end of a period of h of a unit input held over [s0, s1) of it, on (η, ν).
fn held(h: f64, s0: f64, s1: f64) -> [f64; 2] {
    [((h - s0).powi(2) - (h - s1).powi(2)) / 2.0, s1 - s0]
}

/// The closed-loop transition matrix of `law` on the double integrator with input gain `mu`
/// and true loop delay `delay` (s). State: [η, ν, b_{n−1}, u_{n−1}, …, u_{n−m}].
pub fn closed_loop(law: &LinearLaw, delay: f64, mu: f64) -> DMatrix<f64> {
    let h = law.h;
    let split = |d: f64| {
        let k = (d / h + 1e-9).floor() as usize;
        let f = d - k as f64 * h;
        (k, if f < 1e-12 * h { 0.0 } else { f })
    };
    let (k, delta) = split(delay.max(0.0));
    let (kd, fd) = split(law.lead.max(0.0));
    let m = (k + 1).max(kd + 1);
    let n = 3 + m;
    let past = |j: usize| 3 + j - 1; // column of u_{n−j}, j ≥ 1
    // The Smith prediction as rows over the state.
    let mut eta = vec![0.0; n];
    let mut nu = vec![0.0; n];
    eta[0] = 1.0;
    nu[1] = 1.0;
    let mut pieces: Vec<(f64, usize)> = Vec::new();
    if fd > 0.0 {
        pieces.push((fd, kd + 1));
    }
    pieces.extend((1..=kd).rev().map(|j| (h, j)));
    for (dt, j) in pieces {
        let mut acc = vec![0.0; n];
        acc[2] = 1.0 / h;
        acc[past(j)] += 1.0;
        for c in 0..n {
            eta[c] += dt * nu[c] + 0.5 * dt * dt * acc[c];
            nu[c] += dt * acc[c];
        }
    }
    let v: Vec<f64> = (0..n).map(|c| nu[c] + law.k_p * eta[c]).collect();
    // Without adaptation b is a constant (the initial estimate) that acts on nothing it could
    // destabilise: its mode is dropped (eigenvalue 0 instead of the marginal 1).
    let keep = if law.kappa > 0.0 { 1.0 } else { 0.0 };
    let b_new: Vec<f64> = (0..n)
        .map(|c| keep * f64::from(u8::from(c == 2)) + law.kappa * v[c])
        .collect();
    let u: Vec<f64> = (0..n)
        .map(|c| -law.k_v * v[c] - law.k_p * nu[c] - b_new[c] / h)
        .collect();
    let row_of = |j: usize| -> Vec<f64> {
        if j == 0 {
            u.clone()
        } else {
            let mut r = vec![0.0; n];
            r[past(j)] = 1.0;
            r
        }
    };
    let ga = held(h, 0.0, delta);
    let gb = held(h, delta, h);
    let (ua, ub) = (row_of(k + 1), row_of(k));
    let mut a = DMatrix::zeros(n, n);
    for c in 0..n {
        a[(0, c)] = mu * (ga[0] * ua[c] + gb[0] * ub[c]);
        a[(1, c)] = mu * (ga[1] * ua[c] + gb[1] * ub[c]);
        a[(2, c)] = b_new[c];
        a[(3, c)] = u[c];
    }
    a[(0, 0)] += 1.0;
    a[(0, 1)] += h;
    a[(1, 1)] += 1.0;
    for j in 1..m {
        a[(3 + j, 3 + j - 1)] = 1.0;
    }
    a
}

/// The spectral radius of [`closed_loop`].
pub fn spectral_radius(law: &LinearLaw, delay: f64, mu: f64) -> f64 {
    closed_loop(law, delay, mu)
        .complex_eigenvalues()
        .iter()
        .fold(0.0f64, |r, e| r.max(nalgebra::ComplexField::modulus(*e)))
}

fn stable(law: &LinearLaw, delay: f64, mu: f64) -> bool {
    spectral_radius(law, delay, mu) < 1.0
}

/// The first unstable point of a monotone scan, refined by bisection: `ok(x)` at `lo`, and the
/// grid `lo + i·step` up to `limit`.
fn first_failure(ok: impl Fn(f64) -> bool, lo: f64, step: f64, limit: f64) -> Option<f64> {
    let mut last_ok = lo;
    let mut x = lo + step;
    while x <= limit + 1e-12 {
        if !ok(x) {
            let (mut a, mut b) = (last_ok, x);
            for _ in 0..20 {
                let mid = 0.5 * (a + b);
                if ok(mid) {
                    a = mid;
                } else {
                    b = mid;
                }
            }
            return Some(a);
        }
        last_ok = x;
        x += step;
    }
    None
}

/// The delay margin of one law (see the module docs): 0 when unstable without delay.
pub fn delay_margin(law: &LinearLaw, mu: f64) -> Option<f64> {
    if !stable(law, 0.0, mu) {
        return Some(0.0);
    }
    first_failure(|d| stable(law, d, mu), 0.0, DELAY_GRID, DELAY_SCAN_LIMIT)
}

/// The grid of true delays a declared one covers: 0, [`DECLARED_GRID`], …, and L itself.
fn declared_delays(lead: f64) -> impl Iterator<Item = f64> {
    let steps = (lead / DECLARED_GRID).ceil() as usize;
    (0..=steps).map(move |i| {
        if i == steps {
            lead
        } else {
            i as f64 * DECLARED_GRID
        }
    })
}

/// The spacing of the true delays checked in [0, L] (s).
const DECLARED_GRID: f64 = 5e-3;

/// Stable at μ for every true delay in [0, L].
fn stable_over_declared(law: &LinearLaw, mu: f64) -> bool {
    declared_delays(law.lead).all(|d| stable(law, d, mu))
}

/// The margins of one DOF.
pub fn dof_margins(law: &LinearLaw) -> DofMargins {
    let at = law.lead;
    let nominal = stable_over_declared(law, 1.0);
    let up = if nominal {
        first_failure(
            |l| stable_over_declared(law, l.exp()),
            0.0,
            0.02,
            GAIN_SCAN_LIMIT.ln(),
        )
        .map(f64::exp)
    } else {
        Some(1.0)
    };
    let down = if nominal {
        first_failure(
            |l| stable_over_declared(law, (-l).exp()),
            0.0,
            0.02,
            GAIN_SCAN_LIMIT.ln(),
        )
        .map_or(0.0, |l| (-l).exp())
    } else {
        1.0
    };
    DofMargins {
        law: *law,
        radius_at_declared: spectral_radius(law, at, 1.0),
        delay_margin: delay_margin(law, 1.0),
        gain_margin_up: up,
        gain_margin_down: down,
    }
}

/// The margins of the six DOFs' linear laws with a declared lead of `declared` seconds (what
/// [`crate::Controller::margins`] returns for s = 1).
pub(crate) fn of_laws(laws: &[LinearLaw; 6], declared: f64) -> Margins {
    let mut per_dof: Vec<DofMargins> = Vec::with_capacity(6);
    for (i, law) in laws.iter().enumerate() {
        // DOFs with the same gains have the same margins.
        let m = match laws[..i].iter().position(|l| l == law) {
            Some(j) => per_dof[j],
            None => dof_margins(law),
        };
        per_dof.push(m);
    }
    let per_dof: [DofMargins; 6] = core::array::from_fn(|i| per_dof[i]);
    let min_opt = |f: fn(&DofMargins) -> Option<f64>| {
        per_dof
            .iter()
            .filter_map(f)
            .fold(None, |a: Option<f64>, x| Some(a.map_or(x, |a| a.min(x))))
    };
    Margins {
        declared,
        delay_margin: min_opt(|d| d.delay_margin),
        gain_margin_up: min_opt(|d| d.gain_margin_up),
        gain_margin_down: per_dof
            .iter()
            .map(|d| d.gain_margin_down)
            .fold(0.0, f64::max),
        per_dof,
    }
}

/// The construction-time check of a configuration that declares a delay (L = delay +
/// measurement age > 0): the linearised loop must be stable for every true delay in [0, L], on a
/// 5 ms grid and at L. Only for s = 1. A configuration that declares none (the paper's) is
/// judged by (38)–(39) alone, as the paper does; its margins are reported by
/// [`crate::Controller::margins`] (the linear model takes κ at its cap, the worst case, which is
/// pessimistic for a law whose κ varies with the regressors).
pub(crate) fn check_declared(laws: &[LinearLaw; 6], lead: f64) -> Option<ConfigError> {
    if lead <= 0.0 {
        return None;
    }
    for (dof, law) in laws.iter().enumerate() {
        if laws[..dof].contains(law) {
            continue;
        }
        for d in declared_delays(lead) {
            let radius = spectral_radius(law, d, 1.0);
            if radius >= 1.0 {
                return Some(ConfigError::UnstableAtDelay {
                    declared: lead,
                    delay: d,
                    dof,
                    k_p: law.k_p,
                    k_v: law.k_v,
                    kappa: law.kappa,
                    radius,
                });
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law(k_p: f64, k_v: f64, kappa: f64, lead: f64) -> LinearLaw {
        LinearLaw {
            h: 0.1,
            k_p,
            k_v,
            kappa,
            lead,
        }
    }

    /// The figures of an independent NumPy implementation of the same linearised loop (written
    /// apart from this crate, on a 1 ms grid): margins at μ = 1.
    #[test]
    fn the_margins_match_the_independent_numpy_figures() {
        for (k_p, k_v, kappa, expected) in [
            (3.0, 3.0, 0.8, 0.023),
            (3.0, 3.0, 0.0, 0.169),
            (3.0, 3.0, 0.1, 0.118),
            (3.0, 3.0, 0.03, 0.154),
        ] {
            let m = delay_margin(&law(k_p, k_v, kappa, 0.0), 1.0).expect("finite");
            // The script reports the first unstable 1 ms grid point; here the last stable D.
            assert!(
                (m - expected).abs() <= 1.5e-3,
                "K_p = {k_p}, κ = {kappa}: {m} vs {expected}"
            );
        }
    }

    /// The double integrator under a PD without delay, closed form: u = −K_P η − K_D ν with
    /// K_P = K_pK_v, K_D = K_p + K_v (κ = 0) has the characteristic polynomial of the exact ZOH
    /// sampling; the determinant of the transition matrix is its constant term.
    #[test]
    fn the_pd_reading_has_the_closed_form_determinant() {
        let (k_p, k_v, h) = (2.0, 3.0, 0.1);
        let a = closed_loop(&law(k_p, k_v, 0.0, 0.0), 0.0, 1.0);
        let (kp, kd) = (k_p * k_v, k_p + k_v);
        // Φ − Γ K with Γ = (h²/2, h): det = 1 − h kd + h² kp / 2 … for the 2×2 block; the
        // remaining states (b, u_{n−1}) contribute zero eigenvalues.
        let block = nalgebra::Matrix2::new(
            1.0 - h * h / 2.0 * kp,
            h - h * h / 2.0 * kd,
            -h * kp,
            1.0 - h * kd,
        );
        let eig_ref = block.complex_eigenvalues();
        let mut got: Vec<f64> = a.complex_eigenvalues().iter().map(|e| e.norm()).collect();
        got.sort_by(f64::total_cmp);
        let mut want: Vec<f64> = eig_ref.iter().map(|e| e.norm()).collect();
        want.extend([0.0, 0.0]);
        want.sort_by(f64::total_cmp);
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() < 1e-9, "{got:?} vs {want:?}");
        }
    }

    #[test]
    fn a_declared_delay_that_matches_the_true_one_restores_the_undelayed_loop() {
        // Without adaptation the predictor is exact (μ = 1): the loop at D = L has the
        // undelayed loop's spectral radius. With adaptation the predictor also integrates the
        // adaptive estimate b/h, which the double integrator does not have: close, not equal.
        for (kappa, tol) in [(0.0, 1e-9), (0.05, 0.05)] {
            let base = spectral_radius(&law(2.0, 2.0, kappa, 0.0), 0.0, 1.0);
            for lead in [0.05, 0.1, 0.15, 0.25] {
                let r = spectral_radius(&law(2.0, 2.0, kappa, lead), lead, 1.0);
                assert!(r < 1.0, "κ = {kappa}, L = {lead}: unstable, {r}");
                if lead <= 0.1 {
                    assert!(
                        (r - base).abs() < tol,
                        "κ = {kappa}, L = {lead}: {r} vs {base}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_margin_grows_when_the_adaptation_slows() {
        let fast = delay_margin(&law(3.0, 3.0, 0.8, 0.0), 1.0).expect("finite");
        let slow = delay_margin(&law(3.0, 3.0, 0.05, 0.0), 1.0).expect("finite");
        assert!(slow > 4.0 * fast, "{slow} vs {fast}");
    }
}
