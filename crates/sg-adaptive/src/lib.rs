//! # sg-adaptive
//!
//! The digital speed-gradient adaptive path-tracking controller of Jordán & Bustamante
//! (paper §§4–6, eqs 13–42).
//!
//! **Not implemented yet**: this crate is an empty library until the `sg-adaptive` issue lands.
//! Nothing here pretends to work.
#![deny(missing_docs)]
