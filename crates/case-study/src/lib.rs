//! # case-study
//!
//! The paper's §7 case study: a 6-DOF ROV sampling manoeuvre in the water column and on the sea
//! bottom, h = 0.1 s, s = 1.
//!
//! **Not implemented yet**: this crate is an empty library until the `case-study` issue lands.
#![deny(missing_docs)]
