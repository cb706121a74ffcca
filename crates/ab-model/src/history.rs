//! A fixed-size history of the last samples (no heap allocation), newest first.

use crate::coefficients::MAX_ORDER;
use nalgebra::SVector;

/// The last (up to) [`MAX_ORDER`] values of an `N`-vector, newest first: `get(0)` is the sample
/// at t_n, `get(1)` the one at t_{n−1}, and so on. A ring buffer on the stack.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct History<const N: usize> {
    buf: [SVector<f64, N>; MAX_ORDER],
    head: usize,
    len: usize,
}

impl<const N: usize> Default for History<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> History<N> {
    /// An empty history.
    pub fn new() -> Self {
        Self {
            buf: [SVector::zeros(); MAX_ORDER],
            head: 0,
            len: 0,
        }
    }

    /// Adds the newest sample (the oldest beyond [`MAX_ORDER`] is dropped).
    pub fn push(&mut self, x: SVector<f64, N>) {
        self.head = (self.head + MAX_ORDER - 1) % MAX_ORDER;
        self.buf[self.head] = x;
        self.len = (self.len + 1).min(MAX_ORDER);
    }

    /// Replaces the newest sample (no-op on an empty history); returns whether there was one.
    pub fn replace_newest(&mut self, x: SVector<f64, N>) -> bool {
        if self.len == 0 {
            return false;
        }
        self.buf[self.head] = x;
        true
    }

    /// The sample `age` steps old (0 = newest), if stored.
    pub fn get(&self, age: usize) -> Option<&SVector<f64, N>> {
        (age < self.len).then(|| &self.buf[(self.head + age) % MAX_ORDER])
    }

    /// How many samples are stored (at most [`MAX_ORDER`]).
    pub fn len(&self) -> usize {
        self.len
    }

    /// `true` before the first push.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Forgets every sample.
    pub fn clear(&mut self) {
        self.len = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn newest_first_and_bounded() {
        let mut h = History::<1>::new();
        assert!(h.is_empty() && h.get(0).is_none());
        for k in 0..(MAX_ORDER + 3) {
            h.push(SVector::<f64, 1>::new(k as f64));
        }
        assert_eq!(h.len(), MAX_ORDER);
        assert_eq!(h.get(0).map(|v| v[0]), Some((MAX_ORDER + 2) as f64));
        assert_eq!(h.get(MAX_ORDER - 1).map(|v| v[0]), Some(3.0));
        assert!(h.get(MAX_ORDER).is_none());
        h.clear();
        assert!(h.is_empty());
    }

    #[test]
    fn replace_newest_touches_only_the_newest() {
        let mut h = History::<1>::new();
        assert!(!h.replace_newest(SVector::<f64, 1>::new(9.0)) && h.is_empty());
        h.push(SVector::<f64, 1>::new(1.0));
        h.push(SVector::<f64, 1>::new(2.0));
        assert!(h.replace_newest(SVector::<f64, 1>::new(5.0)));
        assert_eq!(h.get(0).map(|v| v[0]), Some(5.0));
        assert_eq!(h.get(1).map(|v| v[0]), Some(1.0));
        assert_eq!(h.len(), 2);
    }
}
