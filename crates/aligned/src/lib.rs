//! [`AlignedVec`]: an `f64` buffer whose first element sits on a 64-byte boundary, for the
//! SIMD kernels of the bridge's modal step (vbww-modal) and the vehicles' Newmark step
//! (vbww-vehicle).
//!
//! The step kernels load their vectors 32 or 64 bytes (AVX2, AVX-512) at a time. A heap block is only
//! 16-byte aligned (and a large one, from `mmap`, starts 16 bytes past a page), so a table
//! could start 16 bytes off a 32-byte boundary and then every other load would straddle
//! two cache lines; on the development VM the same step ran ~10 % slower or faster
//! depending on where the allocator put the tables. Every row stride in the stepper is a
//! multiple of 64 bytes ([`crate::kernels::LANES`] `f64`s), so aligning the start aligns
//! every row (the vehicles' column strides likewise). Safe code only: the buffer is over-allocated and the aligned window found
//! from the address (`ptr as usize`); the values, and so the results, do not depend on it.

use std::ops::{Deref, DerefMut};

/// Alignment of the first element, in bytes.
pub const ALIGN: usize = 64;
const SLACK: usize = ALIGN / std::mem::size_of::<f64>();

/// A fixed-length `f64` buffer aligned to 64 bytes; derefs to a slice.
pub struct AlignedVec {
    storage: Vec<f64>,
    start: usize,
    len: usize,
}

impl AlignedVec {
    /// `len` zeros.
    pub fn zeros(len: usize) -> Self {
        let storage = vec![0.0; len + SLACK];
        let start = aligned_start(&storage);
        Self {
            storage,
            start,
            len,
        }
    }

    /// A copy of `values`.
    pub fn from_slice(values: &[f64]) -> Self {
        let mut v = Self::zeros(values.len());
        v.copy_from_slice(values);
        v
    }
}

/// The first index of `storage` at a 64-byte boundary (an `f64` is 8-byte aligned, so one
/// of the first `SLACK` is).
fn aligned_start(storage: &[f64]) -> usize {
    let address = storage.as_ptr() as usize;
    ((ALIGN - address % ALIGN) % ALIGN) / std::mem::size_of::<f64>()
}

impl Deref for AlignedVec {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        &self.storage[self.start..self.start + self.len]
    }
}

impl DerefMut for AlignedVec {
    fn deref_mut(&mut self) -> &mut [f64] {
        &mut self.storage[self.start..self.start + self.len]
    }
}

impl Clone for AlignedVec {
    /// A clone is a new allocation: aligned afresh.
    fn clone(&self) -> Self {
        Self::from_slice(self)
    }
}

impl std::fmt::Debug for AlignedVec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn aligned_and_cloned_aligned() {
        for len in [0, 1, 7, 8, 1000] {
            let mut v = AlignedVec::zeros(len);
            assert_eq!(v.len(), len);
            assert_eq!(v.as_ptr() as usize % ALIGN, 0);
            v.iter_mut().enumerate().for_each(|(i, x)| *x = i as f64);
            let c = v.clone();
            assert_eq!(c.as_ptr() as usize % ALIGN, 0);
            assert_eq!(&c[..], &v[..]);
        }
    }
}
