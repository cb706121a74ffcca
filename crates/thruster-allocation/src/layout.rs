//! Thruster specifications (as written in a vehicle file) and the validated [`ThrusterLayout`]:
//! the allocation matrix B, the per-thruster box, the lag and the deadband.

use crate::model::ThrustModel;
use nalgebra::{SMatrix, SVector};
#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};
use thiserror::Error;
use vehicle_kinematics::{Matrix6, Vector3, Vector6};

/// The most thrusters a layout may have: the arrays are on the stack and sized for it, so that an
/// allocation costs tens of nanoseconds. Eight covers the BlueROV2 Heavy, the RexROV and most
/// work-class frames (vectored 4 + 4); a layout with more is refused with this number.
pub const MAX_THRUSTERS: usize = 8;

/// The allocation matrix B (6 × [`MAX_THRUSTERS`]; the columns past the layout's count are zero).
pub type AllocationMatrix = SMatrix<f64, 6, MAX_THRUSTERS>;
/// One force per thruster (N); entries past the layout's count are zero.
pub type Thrusts = SVector<f64, MAX_THRUSTERS>;

/// One thruster as written in a vehicle file. Body frame forward-starboard-down; a thrust f > 0
/// acts along `direction` at `position`, so its wrench is f·[d; r × d] (Fossen 2021 §11.2).
///
/// ```ron
/// (position: (0.156, 0.111, 0.085), direction: (-0.707, 0.707, 0.0), model: T200(volts: 16.0))
/// ```
///
/// `#[non_exhaustive]`: fields may be added (as `lag` and `deadband` were); build one with
/// [`ThrusterSpec::new`] and the `with_…` methods, or read it from a file.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
#[non_exhaustive]
pub struct ThrusterSpec {
    /// r: where the thrust acts, body frame (m).
    pub position: [f64; 3],
    /// d: the direction of positive ("forward") thrust, body frame; normalised on loading
    /// (a zero length is refused).
    pub direction: [f64; 3],
    /// The thrust limits.
    pub model: ThrustModel,
    /// First-order lag time constant T (s) of the thrust following its command; 0 = none.
    #[cfg_attr(feature = "serde", serde(default))]
    pub lag: f64,
    /// Commands with |f| below this (N) produce no thrust (an ESC deadband); 0 = none.
    #[cfg_attr(feature = "serde", serde(default))]
    pub deadband: f64,
}

impl ThrusterSpec {
    /// A thruster at `position` pushing along `direction` (body frame) with the limits of
    /// `model`; no lag, no deadband. Checked when a layout is built ([`ThrusterLayout::new`]).
    pub fn new(position: [f64; 3], direction: [f64; 3], model: ThrustModel) -> Self {
        Self {
            position,
            direction,
            model,
            lag: 0.0,
            deadband: 0.0,
        }
    }

    /// The same with a first-order lag time constant (s).
    pub fn with_lag(self, lag: f64) -> Self {
        Self { lag, ..self }
    }

    /// The same with an ESC deadband (N).
    pub fn with_deadband(self, deadband: f64) -> Self {
        Self { deadband, ..self }
    }
}

/// Why a thruster specification was refused: the field (e.g. `thrusters[3].direction`) and the
/// value that broke it.
#[derive(Clone, Debug, PartialEq, Error)]
#[error("field `{field}`: {problem}")]
#[non_exhaustive]
pub struct ThrusterError {
    /// The field, with the thruster's index from 0.
    pub field: String,
    /// What is wrong, with the value.
    pub problem: String,
}

fn err(field: impl Into<String>, problem: impl Into<String>) -> ThrusterError {
    ThrusterError {
        field: field.into(),
        problem: problem.into(),
    }
}

/// A validated set of thrusters: B = [dᵢ; rᵢ × dᵢ] of full rank 6, every box [−reverse, forward]
/// non-empty, the pseudo-inverse B⁺ = Bᵀ(BBᵀ)⁻¹ and the Gram matrix BᵀB computed once.
#[derive(Clone, Debug, PartialEq)]
pub struct ThrusterLayout {
    n: usize,
    b: AllocationMatrix,
    b_pinv: SMatrix<f64, MAX_THRUSTERS, 6>,
    gram: SMatrix<f64, MAX_THRUSTERS, MAX_THRUSTERS>,
    lower: Thrusts,
    upper: Thrusts,
    lag: [f64; MAX_THRUSTERS],
    deadband: [f64; MAX_THRUSTERS],
    groups: [u32; MAX_THRUSTERS],
    n_groups: usize,
    inv_upper: Thrusts,
    inv_reverse: Thrusts,
    usage: (u32, u32),
    lanes: ([f64; MAX_THRUSTERS], [f64; MAX_THRUSTERS]),
    specs: Vec<ThrusterSpec>,
}

/// max(a, b) as one `maxsd` (f64::max's NaN rules cost several instructions in these loops).
#[inline(always)]
pub(crate) fn max(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

/// min(a, b) as one `minsd`.
#[inline(always)]
pub(crate) fn min(a: f64, b: f64) -> f64 {
    if a < b { a } else { b }
}

/// Connected components of the graph "BᵀB[i][j] ≠ 0" (relative to the diagonal).
fn separable_groups(
    gram: &SMatrix<f64, MAX_THRUSTERS, MAX_THRUSTERS>,
    n: usize,
) -> ([u32; MAX_THRUSTERS], usize) {
    let mut label = [usize::MAX; MAX_THRUSTERS];
    let mut groups = [0u32; MAX_THRUSTERS];
    let mut count = 0;
    for start in 0..n {
        if label[start] != usize::MAX {
            continue;
        }
        let mut stack = [0usize; MAX_THRUSTERS];
        let mut top = 1;
        stack[0] = start;
        label[start] = count;
        while top > 0 {
            top -= 1;
            let i = stack[top];
            groups[count] |= 1 << i;
            for j in 0..n {
                let coupled = gram[(i, j)].abs() > 1e-12 * (gram[(i, i)] * gram[(j, j)]).sqrt();
                if label[j] == usize::MAX && coupled {
                    label[j] = count;
                    stack[top] = j;
                    top += 1;
                }
            }
        }
        count += 1;
    }
    (groups, count)
}

/// The smallest singular value of B relative to its largest below which B counts as rank < 6.
pub const RANK_TOLERANCE: f64 = 1e-9;

/// Thruster `i`'s column [dᵢ; rᵢ × dᵢ] of B and its (forward, reverse) limits, its entries
/// checked.
fn check_thruster(i: usize, s: &ThrusterSpec) -> Result<(Vector6, (f64, f64)), ThrusterError> {
    let field = |f: &str| format!("thrusters[{i}].{f}");
    for (name, v) in [("position", &s.position), ("direction", &s.direction)] {
        if let Some(x) = v.iter().find(|x| !x.is_finite()) {
            return Err(err(field(name), format!("non-finite entry {x} in {v:?}")));
        }
    }
    let d = Vector3::from(s.direction);
    let len = d.norm();
    if len < 1e-9 {
        return Err(err(
            field("direction"),
            format!("zero length: {:?} (|d| = {len:e})", s.direction),
        ));
    }
    let d = d / len;
    let moment = Vector3::from(s.position).cross(&d);
    let (fwd, rev) = s
        .model
        .limits()
        .map_err(|p| err(field("model"), p.to_string()))?;
    for (name, v) in [("lag", s.lag), ("deadband", s.deadband)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(err(
                field(name),
                format!("must be finite and ≥ 0 (0 = none), got {v}"),
            ));
        }
    }
    if s.deadband >= fwd.min(rev) {
        return Err(err(
            field("deadband"),
            format!(
                "{} N is not below the thrust limits ({fwd} N forward, {rev} N reverse)",
                s.deadband
            ),
        ));
    }
    let column = Vector6::new(d[0], d[1], d[2], moment[0], moment[1], moment[2]);
    Ok((column, (fwd, rev)))
}

/// BBᵀ, when B has rank 6 (otherwise the error lists its singular values).
fn check_rank(b: &AllocationMatrix) -> Result<Matrix6, ThrusterError> {
    let bbt: Matrix6 = b * b.transpose();
    let sv = bbt.symmetric_eigenvalues().map(|e| e.max(0.0).sqrt());
    let (smin, smax) = (sv.min(), sv.max());
    if smin.is_nan() || smin <= RANK_TOLERANCE * smax {
        let mut sorted: Vec<f64> = sv.iter().copied().collect();
        sorted.sort_by(|a, b| b.total_cmp(a));
        return Err(err(
            "thrusters",
            format!(
                "the allocation matrix B = [d; r × d] has rank < 6 (singular values {}): some \
                     combination of X, Y, Z, K, M, N cannot be produced",
                sorted
                    .iter()
                    .map(|s| format!("{s:.3e}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ));
    }
    Ok(bbt)
}

/// The thrusters that act on the vertical lane (Z, K, M) and the horizontal one (X, Y, N), as
/// bit masks and as 0/1 weights: a thruster is in a lane when its row of B⁺ has an entry above
/// rounding there.
fn lanes(
    b_pinv: &SMatrix<f64, MAX_THRUSTERS, 6>,
    n: usize,
) -> ((u32, u32), ([f64; MAX_THRUSTERS], [f64; MAX_THRUSTERS])) {
    let mut usage = (0u32, 0u32);
    for i in 0..n {
        let row = b_pinv.row(i);
        let tiny = 1e-12 * b_pinv.amax();
        usage.0 |= u32::from([2, 3, 4].iter().any(|&k| row[k].abs() > tiny)) << i;
        usage.1 |= u32::from([0, 1, 5].iter().any(|&k| row[k].abs() > tiny)) << i;
    }
    let lanes = (
        core::array::from_fn(|i| f64::from(u8::from(usage.0 & (1 << i) != 0))),
        core::array::from_fn(|i| f64::from(u8::from(usage.1 & (1 << i) != 0))),
    );
    (usage, lanes)
}

impl ThrusterLayout {
    /// Validates the specifications (field names are `thrusters[i].…`).
    ///
    /// # Errors
    /// [`ThrusterError`] for: no thrusters or more than [`MAX_THRUSTERS`]; a non-finite entry; a
    /// direction of zero length; a limit ≤ 0 or a T200 voltage outside its table; a negative lag
    /// or deadband, or a deadband at or above a limit; and B of rank < 6 (the vehicle cannot be
    /// actuated in every DOF), with its singular values.
    pub fn new(specs: &[ThrusterSpec]) -> Result<Self, ThrusterError> {
        if specs.is_empty() || specs.len() > MAX_THRUSTERS {
            return Err(err(
                "thrusters",
                format!(
                    "between 1 and {MAX_THRUSTERS} thrusters are supported, got {}",
                    specs.len()
                ),
            ));
        }
        let mut b = AllocationMatrix::zeros();
        let (mut lower, mut upper) = (Thrusts::zeros(), Thrusts::zeros());
        let (mut lag, mut deadband) = ([0.0; MAX_THRUSTERS], [0.0; MAX_THRUSTERS]);
        for (i, s) in specs.iter().enumerate() {
            let (column, (fwd, rev)) = check_thruster(i, s)?;
            b.set_column(i, &column);
            lower[i] = -rev;
            upper[i] = fwd;
            lag[i] = s.lag;
            deadband[i] = s.deadband;
        }
        let bbt = check_rank(&b)?;
        let bbt_inv = bbt
            .cholesky()
            .map(|c| c.inverse())
            .ok_or_else(|| err("thrusters", "BBᵀ is not positive definite"))?;
        let b_pinv = b.transpose() * bbt_inv;
        let gram = b.transpose() * b;
        let (groups, n_groups) = separable_groups(&gram, specs.len());
        let (mut inv_upper, mut inv_reverse) = (Thrusts::zeros(), Thrusts::zeros());
        for i in 0..specs.len() {
            inv_upper[i] = 1.0 / upper[i];
            inv_reverse[i] = -1.0 / lower[i];
        }
        let (usage, lanes) = lanes(&b_pinv, specs.len());
        Ok(Self {
            n: specs.len(),
            usage,
            lanes,
            inv_upper,
            inv_reverse,
            groups,
            n_groups,
            gram,
            b,
            b_pinv,
            lower,
            upper,
            lag,
            deadband,
            specs: specs.to_vec(),
        })
    }

    /// The same layout with every thruster's limits replaced by `model` (a study of supply
    /// voltages or of the von Benzon curve).
    ///
    /// # Errors
    /// As [`ThrusterLayout::new`].
    pub fn with_model(&self, model: ThrustModel) -> Result<Self, ThrusterError> {
        let specs: Vec<_> = self
            .specs
            .iter()
            .map(|s| ThrusterSpec { model, ..s.clone() })
            .collect();
        Self::new(&specs)
    }

    /// The same layout with every thruster's lag (s) and/or deadband (N) replaced.
    ///
    /// # Errors
    /// As [`ThrusterLayout::new`].
    pub fn with_dynamics(
        &self,
        lag: Option<f64>,
        deadband: Option<f64>,
    ) -> Result<Self, ThrusterError> {
        let specs: Vec<_> = self
            .specs
            .iter()
            .map(|s| ThrusterSpec {
                lag: lag.unwrap_or(s.lag),
                deadband: deadband.unwrap_or(s.deadband),
                ..s.clone()
            })
            .collect();
        Self::new(&specs)
    }

    /// The same layout with every limit multiplied by `factor` (> 0): a Monte Carlo factor.
    ///
    /// # Errors
    /// A factor that is not finite and > 0.
    pub fn scaled_limits(&self, factor: f64) -> Result<Self, ThrusterError> {
        if !(factor.is_finite() && factor > 0.0) {
            return Err(err(
                "thrust limit factor",
                format!("must be finite and > 0, got {factor}"),
            ));
        }
        let specs: Vec<_> = self
            .specs
            .iter()
            .enumerate()
            .map(|(i, s)| {
                // The validated limits, not the model again.
                let (f, r) = (self.upper[i], -self.lower[i]);
                ThrusterSpec {
                    model: ThrustModel::Limits {
                        forward: f * factor,
                        reverse: r * factor,
                    },
                    deadband: s.deadband.min(0.5 * f.min(r) * factor),
                    ..s.clone()
                }
            })
            .collect();
        Self::new(&specs)
    }

    /// How many thrusters.
    pub fn len(&self) -> usize {
        self.n
    }
    /// Never true for a validated layout (kept for clippy's `len_without_is_empty`).
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }
    /// The specifications it was built from.
    pub fn specs(&self) -> &[ThrusterSpec] {
        &self.specs
    }
    /// B = [dᵢ; rᵢ × dᵢ] (rows X, Y, Z, K, M, N; columns past [`ThrusterLayout::len`] zero).
    pub fn matrix(&self) -> &AllocationMatrix {
        &self.b
    }
    /// B⁺ = Bᵀ(BBᵀ)⁻¹, the minimal-norm right inverse.
    pub fn pseudo_inverse(&self) -> &SMatrix<f64, MAX_THRUSTERS, 6> {
        &self.b_pinv
    }
    /// BᵀB.
    pub fn gram(&self) -> &SMatrix<f64, MAX_THRUSTERS, MAX_THRUSTERS> {
        &self.gram
    }
    /// −reverse limits (N).
    pub fn lower(&self) -> &Thrusts {
        &self.lower
    }
    /// Forward limits (N).
    pub fn upper(&self) -> &Thrusts {
        &self.upper
    }
    /// 1/forward and 1/reverse per thruster (0 past [`ThrusterLayout::len`]): an output's
    /// fraction of its limit is a product, not a division.
    #[inline]
    pub fn inverse_limits(&self) -> (&Thrusts, &Thrusts) {
        (&self.inv_upper, &self.inv_reverse)
    }
    /// The thrusters that the vertical (Z, K, M) and the horizontal (X, Y, N) parts of B⁺ use,
    /// as bit masks (ArduSub's two groups; disjoint on the BlueROV2 Heavy).
    #[inline]
    pub fn group_usage(&self) -> (u32, u32) {
        self.usage
    }
    /// [`ThrusterLayout::group_usage`] as 0/1 lanes (for branch-free arithmetic).
    #[inline]
    pub fn group_lanes(&self) -> (&[f64; MAX_THRUSTERS], &[f64; MAX_THRUSTERS]) {
        (&self.lanes.0, &self.lanes.1)
    }
    /// The two groups use disjoint thrusters (and every thruster is in one of them).
    #[inline]
    pub fn groups_disjoint(&self) -> bool {
        self.usage.0 & self.usage.1 == 0
    }
    /// Lag time constants (s).
    pub fn lag(&self) -> &[f64; MAX_THRUSTERS] {
        &self.lag
    }
    /// Deadbands (N).
    pub fn deadband(&self) -> &[f64; MAX_THRUSTERS] {
        &self.deadband
    }
    /// The wrench τ = B f of thrusts f (the columns past [`ThrusterLayout::len`] are skipped).
    #[inline]
    pub fn wrench(&self, f: &Thrusts) -> Vector6 {
        self.b * f
    }
    /// B⁺τ, the minimal-norm thrusts that give τ exactly (ignoring the limits).
    #[inline]
    pub fn pseudo_inverse_times(&self, tau: &Vector6) -> Thrusts {
        self.b_pinv * tau
    }
    /// Bᵀτ.
    #[inline]
    pub fn transpose_times(&self, tau: &Vector6) -> Thrusts {
        self.b.tr_mul(tau)
    }
    /// The groups of thrusters whose columns of B are orthogonal to every other group's (BᵀB is
    /// block-diagonal over them): the box least-squares problem separates into one per group. The
    /// BlueROV2 Heavy has two, the horizontal T1–T4 and the vertical T5–T8. Each group is a bit
    /// mask of thrusters.
    pub fn separable_groups(&self) -> &[u32] {
        &self.groups[..self.n_groups]
    }
    /// f clamped into every thruster's box, and the bit mask of the thrusters that were clamped.
    #[inline]
    pub fn clamp(&self, f: &Thrusts) -> (Thrusts, u32) {
        // Over all MAX_THRUSTERS lanes on plain arrays (the unused ones have the box [0, 0] and
        // f = 0): nalgebra's element iterators cost several times more here.
        let (fs, lo, up) = (&f.data.0[0], &self.lower.data.0[0], &self.upper.data.0[0]);
        let mut out = [0.0; MAX_THRUSTERS];
        let mut mask = 0;
        for i in 0..MAX_THRUSTERS {
            out[i] = min(max(fs[i], lo[i]), up[i]);
            mask |= u32::from(out[i] != fs[i]) << i;
        }
        (Thrusts::from(out), mask)
    }
    /// The bit mask of thrusters within `tol` (relative) of a limit.
    #[inline]
    pub fn at_limit(&self, f: &Thrusts, tol: f64) -> u32 {
        let mut mask = 0;
        for i in 0..self.n {
            let t = tol * (self.upper[i] - self.lower[i]);
            mask |= u32::from(f[i] >= self.upper[i] - t || f[i] <= self.lower[i] + t) << i;
        }
        mask
    }
}
