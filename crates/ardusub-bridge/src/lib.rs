//! # ardusub-bridge
//!
//! The controller on a real BlueROV2 through ArduSub (issue 26). This first part holds what the
//! link will be built on, each piece tested against hand-worked cases:
//! - [`frames`]: ATTITUDE, LOCAL_POSITION_NED and ODOMETRY read as η, ν in the project's
//!   conventions (local NED, body FRD, zyx Euler), and the ENU/FLU conversions for ROS users;
//! - [`clock`]: the vehicle's boot-time stamps against the local monotonic clock — each
//!   message's age on arrival, a reboot when the boot time goes back;
//! - [`watchdog`]: the failsafes as one state machine ticked every control period — start only
//!   from a healthy stream, neutral (latched) on stale telemetry, a controller error, a reboot or
//!   a signal, the override's keep-alive below ArduSub's timeout;
//! - [`rc`]: `RC_CHANNELS_OVERRIDE` values in ArduSub's fixed channel mapping.
//!
//! Not yet here (so the crate is not published): the MAVLink connection (UDP, TCP, serial;
//! heartbeats), the wrench and thruster command modes, the logs and their replay, and the tests
//! against an independent MAVLink implementation (pymavlink).

pub mod clock;
pub mod frames;
pub mod rc;
pub mod watchdog;
