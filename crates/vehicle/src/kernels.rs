//! The dense products of a Newmark step, written with `pulp`'s portable SIMD types so that
//! they run as AVX-512, AVX2 + FMA or scalar code, whichever the CPU has (the core
//! dispatches once per model step, see [`crate::model`]), after the bridge crate's kernels
//! (`vbww-modal`, `kernels.rs`).
//!
//! Every kernel must inline into the dispatched function (`#[inline(always)]`, no
//! multiply-adds in closures): code left outside it would compute the fused multiply-adds
//! in software.
//!
//! Bit-identical on every machine: every multiply-add is fused (`mul_add_f64s`: one
//! rounding; an FMA instruction, or the exactly rounded software `fma` on a CPU without
//! one), and every kernel is elementwise over the rows (the matrices are column-major,
//! zero-padded to [`LANES`]-multiple rows), each row summed over the columns in one fixed
//! order. So the instruction set changes the speed, never a result bit.

use pulp::Simd;
pub(crate) use vbww_aligned::AlignedVec;

/// Rows are padded to a multiple of this (one AVX-512 register, two AVX2 ones).
pub(crate) const LANES: usize = 8;

/// Largest padded length (13 DOF -> 16).
pub(crate) const MAX_PADDED: usize = 16;

/// A DOF vector zero-padded to [`MAX_PADDED`], 64-byte aligned (a stack value).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct Padded(pub [f64; MAX_PADDED]);

impl std::ops::Deref for Padded {
    type Target = [f64; MAX_PADDED];
    fn deref(&self) -> &[f64; MAX_PADDED] {
        &self.0
    }
}

impl std::ops::DerefMut for Padded {
    fn deref_mut(&mut self) -> &mut [f64; MAX_PADDED] {
        &mut self.0
    }
}

impl Padded {
    pub(crate) const ZERO: Padded = Padded([0.0; MAX_PADDED]);

    /// `values` followed by zeros.
    pub(crate) fn from_slice(values: &[f64]) -> Self {
        let mut p = Self::ZERO;
        p.0[..values.len()].copy_from_slice(values);
        p
    }
}

/// The first `p` entries of `x` as registers.
#[inline(always)]
pub(crate) fn regs<S: Simd>(x: &Padded, p: usize) -> &[S::f64s] {
    S::as_simd_f64s(&x.0[..p]).0
}

/// The first `p` entries of `x` as mutable registers.
#[inline(always)]
pub(crate) fn regs_mut<S: Simd>(x: &mut Padded, p: usize) -> &mut [S::f64s] {
    S::as_mut_simd_f64s(&mut x.0[..p]).0
}

/// `out = init + A x` for a `d`-column matrix `cols` stored column-major with columns of
/// `p` entries (zero-padded rows, `p` a multiple of [`LANES`]). Each row in a fixed order:
/// the even columns fused into a chain starting from `init`, the odd ones into a second
/// chain, then the two chains added (two independent multiply-add chains per register).
#[inline(always)]
pub(crate) fn gemv<S: Simd>(
    simd: S,
    cols: &[f64],
    d: usize,
    p: usize,
    x: &Padded,
    init: &Padded,
    out: &mut Padded,
) {
    debug_assert!(p.is_multiple_of(LANES) && p <= MAX_PADDED && d <= p && cols.len() >= d * p);
    let zero = simd.splat_f64s(0.0);
    let mut xs = [zero; MAX_PADDED];
    for (s, &x) in xs.iter_mut().zip(&x.0[..d]) {
        *s = simd.splat_f64s(x);
    }
    let init = regs::<S>(init, p);
    let out = regs_mut::<S>(out, p);
    let nv = out.len();
    let col = |j: usize| &S::as_simd_f64s(&cols[j * p..(j + 1) * p]).0[..nv];
    for r in 0..nv {
        let mut even = init[r];
        let mut odd = zero;
        let mut j = 0;
        while j + 1 < d {
            even = simd.mul_add_f64s(col(j)[r], xs[j], even);
            odd = simd.mul_add_f64s(col(j + 1)[r], xs[j + 1], odd);
            j += 2;
        }
        if j < d {
            even = simd.mul_add_f64s(col(j)[r], xs[j], even);
        }
        out[r] = simd.add_f64s(even, odd);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Gemv<'a> {
        cols: &'a [f64],
        d: usize,
        p: usize,
        x: Padded,
        init: Padded,
    }

    impl pulp::WithSimd for Gemv<'_> {
        type Output = Padded;
        #[inline(always)]
        fn with_simd<S: Simd>(self, simd: S) -> Padded {
            let mut out = Padded::ZERO;
            gemv(
                simd, self.cols, self.d, self.p, &self.x, &self.init, &mut out,
            );
            out
        }
    }

    /// The dispatched product equals the scalar one bit for bit, and a plain product to
    /// round-off.
    #[test]
    fn gemv_same_bits_on_every_path() {
        for (d, p) in [(13, 16), (7, 8), (1, 8), (16, 16)] {
            let mut cols = AlignedVec::zeros(d * p);
            for j in 0..d {
                for i in 0..d {
                    cols[j * p + i] = ((i * 31 + j * 17) % 23) as f64 / 7.0 - 1.3 + 1e-3 * j as f64;
                }
            }
            let x = Padded::from_slice(
                &(0..d)
                    .map(|i| (i as f64 * 0.37).sin() * 1e3)
                    .collect::<Vec<_>>(),
            );
            let init = Padded::from_slice(&(0..d).map(|i| 0.1 * i as f64).collect::<Vec<_>>());
            let run = |arch: pulp::Arch| {
                arch.dispatch(Gemv {
                    cols: &cols,
                    d,
                    p,
                    x,
                    init,
                })
            };
            let fast = run(pulp::Arch::new());
            let scalar = run(pulp::Arch::Scalar);
            let bits = |v: &Padded| v.0.map(f64::to_bits);
            assert_eq!(bits(&fast), bits(&scalar), "d = {d}");
            for i in 0..d {
                let plain: f64 = init.0[i] + (0..d).map(|j| cols[j * p + i] * x.0[j]).sum::<f64>();
                assert!((fast.0[i] - plain).abs() <= 1e-9 * (1.0 + plain.abs()));
            }
            assert!(fast.0[d..].iter().all(|&v| v == 0.0));
        }
    }
}
