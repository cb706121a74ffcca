//! Disturbances of the paper's Fig. 1: a generalised force τ_c (e.g. a cable tug) in eq (1) and a
//! velocity disturbance ν_c (e.g. a current) in eq (2), each constant or a function of time.

use crate::math::Vector6;

/// A 6-vector that depends on time: implement it for a disturbance model, or use [`Constant`],
/// [`Zero`] or any closure `Fn(f64) -> Vector6`.
pub trait TimeFunction {
    /// The value at time `t` (s).
    fn value(&self, t: f64) -> Vector6;
}

/// No disturbance.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Zero;

impl TimeFunction for Zero {
    fn value(&self, _t: f64) -> Vector6 {
        Vector6::zeros()
    }
}

/// A constant disturbance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Constant(pub Vector6);

impl TimeFunction for Constant {
    fn value(&self, _t: f64) -> Vector6 {
        self.0
    }
}

impl<F: Fn(f64) -> Vector6> TimeFunction for F {
    fn value(&self, t: f64) -> Vector6 {
        self(t)
    }
}
