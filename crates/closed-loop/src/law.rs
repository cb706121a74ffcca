//! The control law's seat in the loop, from the plant-free `control-law` crate (shared with the
//! vehicle bridges): [`ControlLaw`] (one output per sampling period), what it returns
//! ([`LawOutput`]) and why it can fail ([`LawError`]); the speed-gradient controller as one
//! ([`SgLaw`]). The baselines ([`crate::baselines`]) implement the same trait.

pub use control_law::{ControlLaw, LawError, LawOutput, SgLaw, plain_output};
