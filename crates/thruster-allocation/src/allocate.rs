//! Control allocation: from a commanded wrench τ to thruster forces f inside their boxes.
//!
//! Three allocators, as the field uses them (firmware, ArduSub, and the QP of mvp_control and
//! `quta`):
//! - [`PseudoInverseClamp`]: f = clamp(B⁺τ) — what firmware does; distorts the wrench's
//!   direction when a thruster saturates;
//! - [`GroupScaling`]: ArduSub's `SUB_FRAME_VECTORED_6DOF` mixing — the pseudo-inverse split into
//!   a vertical group (Z, K, M) and a horizontal group (X, Y, N), each divided by its own largest
//!   output ratio above 1, so that the direction is kept within each group;
//! - [`BoxLeastSquares`]: the exact best attainable wrench, argmin ‖Bf − τ‖² over the box
//!   −reverse ≤ f ≤ forward (with the least ‖f‖ among equal wrenches), by a primal active-set
//!   method on stack arrays (Nocedal & Wright 2006, Algorithm 16.3, specialised to bounds).

use crate::layout::{MAX_THRUSTERS, ThrusterLayout, Thrusts, max, min};
#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};
use vehicle_kinematics::Vector6;

/// What an allocator produced for one commanded wrench.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Allocation {
    /// The thrust commands f (N), each inside its box.
    pub thrust: Thrusts,
    /// The wrench they produce, B f.
    pub achieved: Vector6,
    /// Bit i set: thruster i is at (or within 1e-9 of) a limit.
    pub at_limit: u32,
}

impl Allocation {
    /// How many thrusters are at a limit.
    pub fn limited(&self) -> u32 {
        self.at_limit.count_ones()
    }
}

/// A control allocator.
pub trait Allocator {
    /// Thrusts for the commanded wrench `tau` on `layout`. Never fails: an unattainable τ gets the
    /// allocator's best attainable answer, inside the box.
    fn allocate(&self, layout: &ThrusterLayout, tau: &Vector6) -> Allocation;
}

const LIMIT_TOL: f64 = 1e-9;

#[inline]
fn finish(layout: &ThrusterLayout, thrust: Thrusts) -> Allocation {
    Allocation {
        achieved: layout.wrench(&thrust),
        at_limit: layout.at_limit(&thrust, LIMIT_TOL),
        thrust,
    }
}

/// f = clamp(B⁺τ): each thruster clipped to its own box, independently. When nothing is
/// clipped the achieved wrench is τ itself (B B⁺ = I), not recomputed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PseudoInverseClamp;

impl Allocator for PseudoInverseClamp {
    fn allocate(&self, layout: &ThrusterLayout, tau: &Vector6) -> Allocation {
        // "At a limit" = clamped: a command exactly on a limit is not flagged (measure zero).
        let (f, mask) = layout.clamp(&layout.pseudo_inverse_times(tau));
        Allocation {
            // Nothing clipped: B f = B B⁺ τ = τ (B has full row rank), no product needed.
            achieved: if mask == 0 { *tau } else { layout.wrench(&f) },
            at_limit: mask,
            thrust: f,
        }
    }
}

/// ArduSub's group scaling: f_v = B⁺[0, 0, Z, K, M, 0], f_h = B⁺[X, Y, 0, 0, 0, N]; each group is
/// divided by r = maxᵢ fᵢ/limitᵢ (the limit on fᵢ's side) when r > 1; then f = f_v + f_h,
/// clamped (a no-op on a frame whose groups use disjoint thrusters, such as the BlueROV2 Heavy's).
/// ArduSub normalises symmetric outputs to ±1; with the T200's unequal forward and reverse limits
/// the ratio is taken against the limit on the side of each output.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GroupScaling;

/// maxᵢ of fᵢ/forwardᵢ (fᵢ ≥ 0) or −fᵢ/reverseᵢ (fᵢ < 0), and the bit mask of the thrusters
/// that reach it (those a scaling by 1/max puts on their limit).
#[inline]
fn group_ratio(layout: &ThrusterLayout, f: &Thrusts) -> (f64, u32) {
    let (inv_up, inv_rev) = layout.inverse_limits();
    let (f, up, rev) = (&f.data.0[0], &inv_up.data.0[0], &inv_rev.data.0[0]);
    let mut q = [0.0; MAX_THRUSTERS];
    for i in 0..MAX_THRUSTERS {
        q[i] = max(f[i] * up[i], -f[i] * rev[i]);
    }
    // A pairwise reduction (independent comparisons, no loop-carried chain).
    let m4: [f64; 4] = core::array::from_fn(|i| max(q[i], q[i + 4]));
    let r = max(max(m4[0], m4[2]), max(m4[1], m4[3]));
    if r <= 1.0 {
        return (r, 0);
    }
    let mut mask = 0;
    for (i, qi) in q.iter().enumerate() {
        mask |= u32::from(*qi >= r * (1.0 - LIMIT_TOL)) << i;
    }
    (r, mask)
}

impl GroupScaling {
    /// A frame whose two groups use disjoint thrusters (e.g. horizontal thrusters in the plane of the
    /// origin; not the BlueROV2 Heavy with its published poses, whose horizontal thrusters pitch it):
    /// f = B⁺τ in one product, each thruster scaled by its own group's ratio.
    #[inline]
    fn disjoint(layout: &ThrusterLayout, tau: &Vector6) -> Allocation {
        let f0 = layout.pseudo_inverse_times(tau);
        let (inv_up, inv_rev) = layout.inverse_limits();
        let (f, up, rev) = (&f0.data.0[0], &inv_up.data.0[0], &inv_rev.data.0[0]);
        let (lane_v, lane_h) = layout.group_lanes();
        let (mut qv, mut qh) = ([0.0; MAX_THRUSTERS], [0.0; MAX_THRUSTERS]);
        for i in 0..MAX_THRUSTERS {
            let q = max(f[i] * up[i], -f[i] * rev[i]);
            qv[i] = q * lane_v[i];
            qh[i] = q * lane_h[i];
        }
        let (rv, rh) = (reduce_max(&qv), reduce_max(&qh));
        if rv <= 1.0 && rh <= 1.0 {
            // Inside the box: B⁺τ as it is, the wrench exact.
            return Allocation {
                thrust: f0,
                achieved: *tau,
                at_limit: 0,
            };
        }
        let (sv, sh) = (1.0 / max(rv, 1.0), 1.0 / max(rh, 1.0));
        let (lo, hi) = (&layout.lower().data.0[0], &layout.upper().data.0[0]);
        let (tv, th) = (rv * (1.0 - LIMIT_TOL), rh * (1.0 - LIMIT_TOL));
        let mut out = [0.0; MAX_THRUSTERS];
        let mut mask = 0u32;
        for i in 0..MAX_THRUSTERS {
            // Scaled, and clamped against the rounding of the scaling (a no-op otherwise).
            out[i] = min(max(f[i] * (lane_v[i] * sv + lane_h[i] * sh), lo[i]), hi[i]);
            let on = (rv > 1.0 && qv[i] >= tv) || (rh > 1.0 && qh[i] >= th);
            mask |= u32::from(on) << i;
        }
        Allocation {
            thrust: Thrusts::from(out),
            achieved: Vector6::new(
                tau[0] * sh,
                tau[1] * sh,
                tau[2] * sv,
                tau[3] * sv,
                tau[4] * sv,
                tau[5] * sh,
            ),
            at_limit: mask,
        }
    }
}

/// The largest of eight values, by a pairwise tree (independent comparisons).
#[inline(always)]
fn reduce_max(q: &[f64; MAX_THRUSTERS]) -> f64 {
    let m4: [f64; 4] = core::array::from_fn(|i| max(q[i], q[i + 4]));
    max(max(m4[0], m4[2]), max(m4[1], m4[3]))
}

impl Allocator for GroupScaling {
    fn allocate(&self, layout: &ThrusterLayout, tau: &Vector6) -> Allocation {
        if layout.groups_disjoint() {
            return Self::disjoint(layout, tau);
        }
        // The two groups' B⁺ products on plain arrays (columns of B⁺: X, Y, Z, K, M, N).
        let c = &layout.pseudo_inverse().data.0;
        let (mut vertical, mut horizontal) = ([0.0; MAX_THRUSTERS], [0.0; MAX_THRUSTERS]);
        for i in 0..MAX_THRUSTERS {
            vertical[i] = c[2][i] * tau[2] + c[3][i] * tau[3] + c[4][i] * tau[4];
            horizontal[i] = c[0][i] * tau[0] + c[1][i] * tau[1] + c[5][i] * tau[5];
        }
        let (vertical, horizontal) = (Thrusts::from(vertical), Thrusts::from(horizontal));
        let (rv, mv) = group_ratio(layout, &vertical);
        let (rh, mh) = group_ratio(layout, &horizontal);
        // Scale only a group that exceeds its limits (the division is on the critical path).
        let mut scaled = vertical;
        if rv > 1.0 {
            scaled *= 1.0 / rv;
        }
        if rh > 1.0 {
            scaled += horizontal * (1.0 / rh);
        } else {
            scaled += horizontal;
        }
        let (f, clamped) = layout.clamp(&scaled);
        // At a limit: the thrusters the scaling put on one and that the other group does not
        // use (with disjoint groups that is every one it put there), or that the clamp cut.
        let (used_v, used_h) = layout.group_usage();
        let on_limit = (mv & !used_h) | (mh & !used_v);
        // Nothing clipped: B f = τ_v/r_v + τ_h/r_h (B B⁺ = I), no product needed.
        let achieved = if clamped == 0 {
            let (sv, sh) = (1.0 / max(rv, 1.0), 1.0 / max(rh, 1.0));
            Vector6::new(
                tau[0] * sh,
                tau[1] * sh,
                tau[2] * sv,
                tau[3] * sv,
                tau[4] * sv,
                tau[5] * sh,
            )
        } else {
            layout.wrench(&f)
        };
        Allocation {
            achieved,
            at_limit: on_limit | clamped,
            thrust: f,
        }
    }
}

/// The exact best attainable wrench: argmin ½‖Bf − τ‖² + ½λ‖f‖² subject to −reverse ≤ f ≤ forward,
/// λ = [`BoxLeastSquares::regularisation`] × max diag(BᵀB) (tiny: it only picks the least ‖f‖
/// among the f that give the same wrench, the null space of B). When B⁺τ is inside the box it is
/// the answer (the exact wrench with the least ‖f‖) and no iteration is needed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxLeastSquares {
    /// λ relative to the largest diagonal entry of BᵀB.
    pub regularisation: f64,
    /// Active-set iterations before the current (feasible, improved) point is returned.
    pub max_iterations: usize,
}

impl Default for BoxLeastSquares {
    fn default() -> Self {
        Self {
            regularisation: 1e-9,
            max_iterations: 4 * MAX_THRUSTERS + 8,
        }
    }
}

/// Solves the SPD system A x = r restricted to the indices `idx` (A and r read at those indices),
/// by Cholesky on the stack. Returns false if the pivot is not positive.
fn solve_free(
    a: &dyn Fn(usize, usize) -> f64,
    r: &[f64; MAX_THRUSTERS],
    idx: &[usize],
    x: &mut [f64; MAX_THRUSTERS],
) -> bool {
    let m = idx.len();
    let mut l = [[0.0f64; MAX_THRUSTERS]; MAX_THRUSTERS];
    for i in 0..m {
        for j in 0..=i {
            let mut s = a(idx[i], idx[j]);
            let (li, lj) = (&l[i], &l[j]);
            s -= li[..j]
                .iter()
                .zip(&lj[..j])
                .map(|(a, b)| a * b)
                .sum::<f64>();
            if i == j {
                if s <= 0.0 {
                    return false;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    let mut y = [0.0f64; MAX_THRUSTERS];
    for i in 0..m {
        let mut s = r[i];
        for k in 0..i {
            s -= l[i][k] * y[k];
        }
        y[i] = s / l[i][i];
    }
    for i in (0..m).rev() {
        let mut s = y[i];
        for k in (i + 1)..m {
            s -= l[k][i] * x[idx[k]];
        }
        x[idx[i]] = s / l[i][i];
    }
    true
}

impl BoxLeastSquares {
    /// The allocation and how many active-set iterations it took (0: B⁺τ was inside the box).
    /// The problem is solved separately on each of [`ThrusterLayout::separable_groups`].
    pub fn allocate_counted(&self, layout: &ThrusterLayout, tau: &Vector6) -> (Allocation, usize) {
        let unconstrained = layout.pseudo_inverse_times(tau);
        let (start, clamped) = layout.clamp(&unconstrained);
        if clamped == 0 {
            return (finish(layout, unconstrained), 0);
        }
        let gram = layout.gram();
        let n = layout.len();
        let lambda = self.regularisation * (0..n).map(|i| gram[(i, i)]).fold(0.0, f64::max);
        let c = layout.transpose_times(tau);
        let mut f = [0.0f64; MAX_THRUSTERS];
        for i in 0..n {
            f[i] = start[i];
        }
        let mut iterations = 0;
        for &group in layout.separable_groups() {
            if group & clamped == 0 {
                // B⁺τ restricted to a separable group is that group's own least-norm solution;
                // inside the box it is optimal.
                continue;
            }
            iterations += self.solve_group(layout, group, clamped, lambda, &c, &mut f);
        }
        let mut thrust = Thrusts::zeros();
        for i in 0..n {
            thrust[i] = f[i].clamp(layout.lower()[i], layout.upper()[i]);
        }
        (finish(layout, thrust), iterations)
    }

    /// The primal active-set method on the thrusters of `group` (a bit mask), from the feasible
    /// point `f` whose clamped entries (`clamped`) start in the working set.
    fn solve_group(
        &self,
        layout: &ThrusterLayout,
        group: u32,
        clamped: u32,
        lambda: f64,
        c: &Thrusts,
        f: &mut [f64; MAX_THRUSTERS],
    ) -> usize {
        let (lo, up) = (layout.lower(), layout.upper());
        let gram = layout.gram();
        let hess = |i: usize, j: usize| gram[(i, j)] + if i == j { lambda } else { 0.0 };
        let mut members = [0usize; MAX_THRUSTERS];
        let mut count = 0;
        for i in 0..layout.len() {
            if group & (1 << i) != 0 {
                members[count] = i;
                count += 1;
            }
        }
        let members = &members[..count];
        // The working set: 0 free, −1 at the lower bound, +1 at the upper bound.
        let mut state = [0i8; MAX_THRUSTERS];
        for &i in members {
            if clamped & (1 << i) != 0 {
                state[i] = if f[i] <= lo[i] { -1 } else { 1 };
            }
        }
        let mut iterations = 0;
        while iterations < self.max_iterations {
            iterations += 1;
            // The equality-constrained minimiser over the free variables.
            let mut idx = [0usize; MAX_THRUSTERS];
            let mut m = 0;
            for &i in members {
                if state[i] == 0 {
                    idx[m] = i;
                    m += 1;
                }
            }
            let mut target = *f;
            if m > 0 {
                let mut rhs = [0.0f64; MAX_THRUSTERS];
                for (k, &i) in idx[..m].iter().enumerate() {
                    let mut s = c[i];
                    for &j in members {
                        if state[j] != 0 {
                            s -= hess(i, j) * f[j];
                        }
                    }
                    rhs[k] = s;
                }
                if !solve_free(&hess, &rhs, &idx[..m], &mut target) {
                    break;
                }
            }
            // The longest step towards it that stays in the box.
            let (alpha, blocking) = longest_step(&idx[..m], f, &target, lo, up);
            for &i in &idx[..m] {
                f[i] += alpha * (target[i] - f[i]);
            }
            if let Some((i, side)) = blocking {
                f[i] = if side > 0 { up[i] } else { lo[i] };
                state[i] = side;
                continue;
            }
            // At the minimiser of the working set: release the bound whose multiplier has the
            // wrong sign (the objective decreases by moving into the box), if any.
            let worst = most_negative_multiplier(members, &state, c, f, &hess);
            match worst.1 {
                Some(i) if worst.0 < -1e-12 * (1.0 + c.amax()) => state[i] = 0,
                _ => break,
            }
        }
        iterations
    }
}

/// The longest step α ≤ 1 from `f` towards `target` over the `free` thrusters that stays in
/// the box [lo, up], and the bound that blocks it (thruster, −1 lower / +1 upper), if any.
fn longest_step(
    free: &[usize],
    f: &[f64; MAX_THRUSTERS],
    target: &[f64; MAX_THRUSTERS],
    lo: &Thrusts,
    up: &Thrusts,
) -> (f64, Option<(usize, i8)>) {
    let mut alpha = 1.0;
    let mut blocking = None;
    for &i in free {
        let d = target[i] - f[i];
        if d > 0.0 && target[i] > up[i] {
            let a = (up[i] - f[i]) / d;
            if a < alpha {
                (alpha, blocking) = (a, Some((i, 1)));
            }
        } else if d < 0.0 && target[i] < lo[i] {
            let a = (lo[i] - f[i]) / d;
            if a < alpha {
                (alpha, blocking) = (a, Some((i, -1)));
            }
        }
    }
    (alpha, blocking)
}

/// The most negative Lagrange multiplier among the `members` held at a bound (`state` ≠ 0) of
/// ½fᵀHf − cᵀf at `f`, and its thruster: moving that one into the box decreases the objective.
fn most_negative_multiplier(
    members: &[usize],
    state: &[i8; MAX_THRUSTERS],
    c: &Thrusts,
    f: &[f64; MAX_THRUSTERS],
    hess: &impl Fn(usize, usize) -> f64,
) -> (f64, Option<usize>) {
    let mut worst = (0.0, None);
    for &i in members {
        if state[i] == 0 {
            continue;
        }
        let mut g = -c[i];
        for &j in members {
            g += hess(i, j) * f[j];
        }
        // At the lower bound the multiplier is g (needs ≥ 0), at the upper −g.
        let mu = if state[i] < 0 { g } else { -g };
        if mu < worst.0 {
            worst = (mu, Some(i));
        }
    }
    worst
}

impl Allocator for BoxLeastSquares {
    fn allocate(&self, layout: &ThrusterLayout, tau: &Vector6) -> Allocation {
        self.allocate_counted(layout, tau).0
    }
}

/// The allocators by name, for scenario files.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
pub enum AllocatorKind {
    /// [`PseudoInverseClamp`].
    PseudoInverseClamp,
    /// [`GroupScaling`] (ArduSub).
    GroupScaling,
    /// [`BoxLeastSquares`] with its defaults.
    #[default]
    BoxLeastSquares,
}

impl AllocatorKind {
    /// Every allocator, in the order of the report's tables.
    pub const ALL: [Self; 3] = [
        Self::PseudoInverseClamp,
        Self::GroupScaling,
        Self::BoxLeastSquares,
    ];

    /// A short name for tables.
    pub fn name(&self) -> &'static str {
        match self {
            Self::PseudoInverseClamp => "pseudo-inverse + clamp",
            Self::GroupScaling => "ArduSub group scaling",
            Self::BoxLeastSquares => "box-constrained LS (exact)",
        }
    }
}

impl Allocator for AllocatorKind {
    fn allocate(&self, layout: &ThrusterLayout, tau: &Vector6) -> Allocation {
        match self {
            Self::PseudoInverseClamp => PseudoInverseClamp.allocate(layout, tau),
            Self::GroupScaling => GroupScaling.allocate(layout, tau),
            Self::BoxLeastSquares => BoxLeastSquares::default().allocate(layout, tau),
        }
    }
}
