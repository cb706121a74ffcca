//! # ardusub-link
//!
//! A digital control law on an ArduSub vehicle over MAVLink, without sockets and without a plant:
//! the library under the companion-computer program `ardusub-bridge` (which adds only the
//! sockets, the serial port, the signals and the command line). Its modules, each tested on its own:
//! - [`frames`]: ATTITUDE, LOCAL_POSITION_NED and ODOMETRY read as η, ν in the project's
//!   conventions (local NED, body FRD, zyx Euler), and the ENU/FLU conversions for ROS users;
//! - [`clock`]: the vehicle's boot-time stamps against the local monotonic clock — each
//!   message's age on arrival, a reboot when the boot time goes back;
//! - [`watchdog`]: the failsafes as one state machine ticked every control period — start only
//!   from a healthy stream, neutral (latched) on stale telemetry, a controller error, a reboot or
//!   a signal, the override's keep-alive below ArduSub's timeout;
//! - [`rc`]: `RC_CHANNELS_OVERRIDE` values in ArduSub's fixed channel mapping;
//! - [`mixer`]: ArduSub's vectored 6-DOF mixer and the **wrench mode** (τ → the six pilot
//!   inputs that make that mixer produce τ);
//! - [`thrusters`]: the **thruster mode** (τ → the allocator → each T200's pulse at the battery
//!   voltage → the RC channels ArduSub passes through to the motors);
//! - [`link`]: MAVLink datagrams decoded with counts of what is ignored, the vehicle's telemetry
//!   gathered, the companion's heartbeat and overrides;
//! - [`bridge`]: one control period without sockets — state, controller, failsafes, the output
//!   (wrench or thruster mode) at the battery's voltage, the override to send, the achieved
//!   wrench reported to the controller, and the period's record;
//! - [`session`]: one run as a state machine fed bytes and periods — the vehicle pinned, the
//!   preflight, the vehicle-side guard, the confirmation of the command path, the heartbeat,
//!   arming, the start timeout and one safe-stop sequence for every way out;
//! - [`log`]: the record as a CSV row, and the replay that re-runs the controller on a log.
//!
//! The law is handed in built: any [`control_law::ControlLaw`] — the speed-gradient controller
//! ([`sg_adaptive::Controller`]: M and the gains), or a baseline. Nothing in this crate's
//! dependency closure can evaluate a vehicle's dynamics (sg-adaptive's `tests/honesty.rs` checks
//! it). Not yet here (so the crate is not published): a wet test. The `ardusub-bridge` README tells
//! a BlueROV2 owner how to run it and what is verified.

pub mod bridge;
pub mod clock;
pub mod frames;
pub mod link;
pub mod log;
pub mod mixer;
pub mod rc;
pub mod session;
pub mod thrusters;
pub mod watchdog;

/// The README's examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
