//! # thruster-allocation
//!
//! The actuator layer of a marine vehicle: where its thrusters sit and point, how much each can
//! push (the Blue Robotics T200 at a supply voltage, the von Benzon et al. 2022 curve, or stated
//! limits — forward and reverse differ), their lag and deadband, and **control allocation**: the
//! thrust of each thruster for a commanded wrench τ = [X, Y, Z, K, M, N]ᵀ.
//!
//! A thrust fᵢ > 0 acts along the unit direction dᵢ at the position rᵢ (body frame
//! forward-starboard-down), so τ = B f with B = [dᵢ; rᵢ × dᵢ] (Fossen 2021 §11.2). The crate knows
//! nothing of the vehicle's dynamics; it depends on `vehicle-kinematics` for the types only.
//!
//! ```
//! use thruster_allocation::{Allocator, BoxLeastSquares, PseudoInverseClamp, ThrustModel,
//!     ThrusterLayout, bluerov2_heavy};
//! use vehicle_kinematics::Vector6;
//!
//! let layout = ThrusterLayout::new(&bluerov2_heavy(ThrustModel::T200 { volts: 16.0 }))?;
//! // 200 N of surge is more than the four horizontal T200s can give (≈ 129 N at 16 V); the
//! // closest attainable wrench leaves 0.03 N·m of yaw (Table A1's arms differ by 1 mm).
//! let tau = Vector6::new(200.0, 0.0, 0.0, 0.0, 0.0, 0.0);
//! let exact = BoxLeastSquares::default().allocate(&layout, &tau);
//! assert!((exact.achieved[0] - 129.3).abs() < 0.1 && exact.achieved.rows(1, 5).amax() < 0.05);
//! assert_eq!(exact.limited(), 4);
//! // A pure 20 N heave is attainable: every allocator gives it exactly.
//! let heave = PseudoInverseClamp.allocate(&layout, &Vector6::new(0.0, 0.0, 20.0, 0.0, 0.0, 0.0));
//! assert!((heave.achieved[2] - 20.0).abs() < 1e-12);
//! # Ok::<(), thruster_allocation::ThrusterError>(())
//! ```
//!
//! | item | what |
//! |---|---|
//! | [`ThrusterSpec`], [`ThrustModel`] | one thruster as written in a vehicle file (RON) |
//! | [`ThrusterLayout`] | validated: B of rank 6, boxes, B⁺, BᵀB; errors name the field and value |
//! | [`PseudoInverseClamp`], [`GroupScaling`], [`BoxLeastSquares`] | the allocators ([`Allocator`]) |
//! | [`t200_thrust`], [`t200_pulse`] | the T200's thrust against its ESC pulse at a voltage, and the inverse |
//! | [`ThrusterBank`] | deadband, limits and first-order lag over a held period, in closed form |
//! | [`bluerov2_heavy`] | the BlueROV2 Heavy's eight T200s, vectored 6-DOF frame (ArduSub's MOT_1…8) |
#![deny(missing_docs)]

pub mod actuator;
pub mod allocate;
pub mod layout;
pub mod model;
pub mod pulse;

pub use actuator::{PeriodThrust, ThrusterBank};
pub use allocate::{
    Allocation, Allocator, AllocatorKind, BoxLeastSquares, GroupScaling, PseudoInverseClamp,
};
pub use layout::{
    AllocationMatrix, MAX_THRUSTERS, RANK_TOLERANCE, ThrusterError, ThrusterLayout, ThrusterSpec,
    Thrusts,
};
pub use model::{
    ModelError, T200_TABLE, ThrustModel, t200_limits, von_benzon_peak, von_benzon_thrust,
};
pub use pulse::{t200_pulse, t200_thrust};

/// The BlueROV2 Heavy's eight thrusters (vectored 6-DOF frame), all with the limits `model`, no
/// lag and no deadband. Positions from the vehicle's own publication: von Benzon et al. (2022),
/// *An Open-Source Benchmark Simulator: Control of a BlueROV2 Underwater Robot*, J. Mar. Sci. Eng.
/// 10(12):1898, Table A1 (heavy configuration; the same arms as Wu 2018's thrust matrix): the
/// horizontal thrusters at R_z(α)·(0.156, 0.111, 0.085) m — 0.085 m below the origin, so their
/// thrust has roll and pitch arms — and the vertical ones at R_z(α)·(0.12, 0.218, 0) m, body frame
/// forward-starboard-down. Directions: ArduSub's `SUB_FRAME_VECTORED_6DOF` sign pattern, so T1…T8
/// are ArduSub's MOT_1…8 (Table A1's directions carry the opposite "positive thrust" convention,
/// not another geometry).
pub fn bluerov2_heavy(model: ThrustModel) -> Vec<ThrusterSpec> {
    const S: f64 = 0.707;
    let poses: [([f64; 3], [f64; 3]); 8] = [
        ([0.156, 0.111, 0.085], [-S, S, 0.0]),
        ([0.156, -0.110, 0.085], [-S, -S, 0.0]),
        ([-0.157, 0.110, 0.085], [S, S, 0.0]),
        ([-0.156, -0.111, 0.085], [S, -S, 0.0]),
        ([0.120, 0.218, 0.0], [0.0, 0.0, 1.0]),
        ([0.120, -0.218, 0.0], [0.0, 0.0, 1.0]),
        ([-0.121, 0.218, 0.0], [0.0, 0.0, 1.0]),
        ([-0.120, -0.218, 0.0], [0.0, 0.0, 1.0]),
    ];
    poses
        .iter()
        .map(|(r, d)| ThrusterSpec {
            position: *r,
            direction: *d,
            model,
            lag: 0.0,
            deadband: 0.0,
        })
        .collect()
}

/// The README's examples, compiled and run as doctests (so the published README cannot rot).
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
