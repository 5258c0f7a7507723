//! The inner loops of a step: short loops over the (zero-padded) mode vectors, written with
//! `pulp`'s portable SIMD types so that they run as AVX-512, AVX2 + FMA or scalar code, whichever the
//! CPU has (the stepper dispatches once per call, see `dynamics.rs`); pulp's AVX-512 path
//! (feature `x86-v4`, Rust 1.89) is enabled too, and the kernels handle its register width
//! (`K == 1`: the 8 logical lanes in one register).
//!
//! Everything in a kernel must inline into the dispatched function (`#[inline(always)]`, no
//! multiply-adds inside closures): code left outside it would compute the fused
//! multiply-adds in software.
//!
//! Bit-identical on every machine: every multiply-add is fused (`mul_add_f64s`: one rounding;
//! an FMA instruction, or the exactly rounded software `fma` on a CPU without one), and a
//! dot product always keeps [`LANES`] logical partial sums (lane `l` sums the elements
//! `8c + l`), held in `LANES / S::F64_LANES` registers of whatever width, and adds them up
//! in one fixed order. So the instruction set changes the speed, never a result bit.
//!
//! Speed: the kernels run at about half the FMA peak of the development VM, limited by
//! loads (from L2 for the tables) and by the multiply-add latency of the accumulator
//! chains. So a dot-product kernel takes up to three rows per pass (x and y loaded once
//! for all of them, and at least eight independent accumulator chains: one row with two
//! vectors has only four on AVX2 and waits on the latency), `axpy5` takes two nodes per
//! pass and keeps the force chunk in a register between them, and coefficients are
//! broadcast in loops, not in `array::map` closures (which were not inlined: their
//! broadcasts ran out of line). None of this changes a result bit: each row's partial sums
//! and each mode's chain of multiply-adds are those of one row or one point at a time.

use pulp::Simd;

/// Logical lanes of the partial sums of the dot products, and the padding of every mode
/// vector in the stepper (so there is never a scalar tail).
pub(crate) const LANES: usize = 8;

/// `out[r] = [rows[r] · x, rows[r] · y]` in one pass for `R` in 1..=3 (x and y are loaded
/// once for all rows; `4R` AVX2 accumulators stay in the 16 registers); every row is at
/// least `x.len()` long, `x.len()` a multiple of [`LANES`].
#[inline(always)]
pub(crate) fn dots<S: Simd, const R: usize>(
    simd: S,
    rows: [&[f64]; R],
    x: &[f64],
    y: &[f64],
) -> [[f64; 2]; R] {
    let n = x.len();
    debug_assert!(n.is_multiple_of(LANES) && y.len() == n && (1..=3).contains(&R));
    let (xv, _) = S::as_simd_f64s(x);
    let (yv, _) = S::as_simd_f64s(&y[..n]);
    let v = |r: usize| S::as_simd_f64s(&rows[r][..n]).0;
    let mut out = [[0.0; 2]; R];
    // The logical lanes sit in `LANES / S::F64_LANES` registers (resolved at compile time
    // for each instruction set). One explicit kernel per row count: with the rows indexed
    // by a loop variable the compiler kept the accumulators in memory.
    macro_rules! by_width {
        ($kernel:ident, $rows:expr) => {
            match LANES / S::F64_LANES {
                1 => $kernel::<S, 1>(simd, $rows, xv, yv),
                2 => $kernel::<S, 2>(simd, $rows, xv, yv),
                4 => $kernel::<S, 4>(simd, $rows, xv, yv),
                _ => $kernel::<S, LANES>(simd, $rows, xv, yv),
            }
        };
    }
    match R {
        1 => {
            out[0] = by_width!(dots1_in, v(0));
        }
        2 => {
            let [a, b] = by_width!(dots2_in, [v(0), v(1)]);
            out[0] = a;
            out[1] = b;
        }
        _ => {
            let [a, b, c] = by_width!(dots3_in, [v(0), v(1), v(2)]);
            out[0] = a;
            out[1] = b;
            out[2] = c;
        }
    }
    out
}

/// `v` as consecutive arrays of `K` registers (a tail, never present with the padding, is
/// dropped); the known chunk length lets the compiler drop the bounds checks.
#[inline(always)]
fn chunks<S: Simd, const K: usize>(v: &[S::f64s]) -> impl Iterator<Item = &[S::f64s; K]> {
    v.chunks_exact(K)
        .map(|c| c.try_into().expect("a chunk of K registers"))
}

/// [`dots`] of one row with the logical lanes in `K` registers.
#[inline(always)]
fn dots1_in<S: Simd, const K: usize>(
    simd: S,
    row: &[S::f64s],
    xv: &[S::f64s],
    yv: &[S::f64s],
) -> [f64; 2] {
    debug_assert_eq!(K * S::F64_LANES, LANES, "logical lanes");
    let zero = simd.splat_f64s(0.0);
    let mut ax = [zero; K];
    let mut ay = [zero; K];
    for ((r, xs), ys) in chunks::<S, K>(row)
        .zip(chunks::<S, K>(xv))
        .zip(chunks::<S, K>(yv))
    {
        for k in 0..K {
            ax[k] = simd.mul_add_f64s(r[k], xs[k], ax[k]);
            ay[k] = simd.mul_add_f64s(r[k], ys[k], ay[k]);
        }
    }
    [reduce::<S>(&ax), reduce::<S>(&ay)]
}

/// [`dots`] of two rows with the logical lanes in `K` registers.
#[inline(always)]
fn dots2_in<S: Simd, const K: usize>(
    simd: S,
    rows: [&[S::f64s]; 2],
    xv: &[S::f64s],
    yv: &[S::f64s],
) -> [[f64; 2]; 2] {
    debug_assert_eq!(K * S::F64_LANES, LANES, "logical lanes");
    let zero = simd.splat_f64s(0.0);
    let mut ax = [[zero; K]; 2];
    let mut ay = [[zero; K]; 2];
    let [c0, c1] = rows;
    let row_chunks = chunks::<S, K>(c0).zip(chunks::<S, K>(c1));
    for ((a, b), (xs, ys)) in row_chunks.zip(chunks::<S, K>(xv).zip(chunks::<S, K>(yv))) {
        for k in 0..K {
            ax[0][k] = simd.mul_add_f64s(a[k], xs[k], ax[0][k]);
            ay[0][k] = simd.mul_add_f64s(a[k], ys[k], ay[0][k]);
            ax[1][k] = simd.mul_add_f64s(b[k], xs[k], ax[1][k]);
            ay[1][k] = simd.mul_add_f64s(b[k], ys[k], ay[1][k]);
        }
    }
    [
        [reduce::<S>(&ax[0]), reduce::<S>(&ay[0])],
        [reduce::<S>(&ax[1]), reduce::<S>(&ay[1])],
    ]
}

/// [`dots`] of three rows with the logical lanes in `K` registers.
#[inline(always)]
fn dots3_in<S: Simd, const K: usize>(
    simd: S,
    rows: [&[S::f64s]; 3],
    xv: &[S::f64s],
    yv: &[S::f64s],
) -> [[f64; 2]; 3] {
    debug_assert_eq!(K * S::F64_LANES, LANES, "logical lanes");
    let zero = simd.splat_f64s(0.0);
    let mut ax = [[zero; K]; 3];
    let mut ay = [[zero; K]; 3];
    let [c0, c1, c2] = rows;
    let row_chunks = chunks::<S, K>(c0)
        .zip(chunks::<S, K>(c1))
        .zip(chunks::<S, K>(c2));
    for (((a, b), c), (xs, ys)) in row_chunks.zip(chunks::<S, K>(xv).zip(chunks::<S, K>(yv))) {
        for k in 0..K {
            ax[0][k] = simd.mul_add_f64s(a[k], xs[k], ax[0][k]);
            ay[0][k] = simd.mul_add_f64s(a[k], ys[k], ay[0][k]);
            ax[1][k] = simd.mul_add_f64s(b[k], xs[k], ax[1][k]);
            ay[1][k] = simd.mul_add_f64s(b[k], ys[k], ay[1][k]);
            ax[2][k] = simd.mul_add_f64s(c[k], xs[k], ax[2][k]);
            ay[2][k] = simd.mul_add_f64s(c[k], ys[k], ay[2][k]);
        }
    }
    [
        [reduce::<S>(&ax[0]), reduce::<S>(&ay[0])],
        [reduce::<S>(&ax[1]), reduce::<S>(&ay[1])],
        [reduce::<S>(&ax[2]), reduce::<S>(&ay[2])],
    ]
}

/// `out[r] = [block[r] · x, block[r] · y]` for the five vectors of a deck-node block (each
/// `x.len()` long): rows 0–2 in one pass, rows 3–4 in a second.
#[inline(always)]
pub(crate) fn dots5<S: Simd>(simd: S, block: &[f64], x: &[f64], y: &[f64]) -> [[f64; 2]; 5] {
    let n = x.len();
    debug_assert!(n.is_multiple_of(LANES) && y.len() == n && block.len() >= 5 * n);
    let [a, b, c] = dots(
        simd,
        [&block[..n], &block[n..2 * n], &block[2 * n..3 * n]],
        x,
        y,
    );
    let [d, e] = dots(simd, [&block[3 * n..4 * n], &block[4 * n..5 * n]], x, y);
    [a, b, c, d, e]
}

/// Pairwise sum of the [`LANES`] logical lanes held in `regs`, in a fixed order.
#[inline(always)]
fn reduce<S: Simd>(regs: &[S::f64s]) -> f64 {
    let s: &[f64] = pulp::bytemuck::cast_slice(regs);
    let h = [s[0] + s[4], s[1] + s[5], s[2] + s[6], s[3] + s[7]];
    (h[0] + h[2]) + (h[1] + h[3])
}

/// The `D` vectors of each of the `N` points, each `n` long and consecutive from the
/// point's `block`, as SIMD slices of exactly `nv` registers (the force's length, so that
/// indexing them by the force's index needs no bounds check). Loops, not `array::map`:
/// a closure would not inherit the dispatched function's instruction set.
#[inline(always)]
fn point_rows<S: Simd, const D: usize, const N: usize>(
    blocks: [&[f64]; N],
    n: usize,
    nv: usize,
) -> [[&[S::f64s]; D]; N] {
    let mut out: [[&[S::f64s]; D]; N] = [[&[]; D]; N];
    for (rows, block) in out.iter_mut().zip(blocks) {
        for (d, row) in rows.iter_mut().enumerate() {
            *row = &S::as_simd_f64s(&block[d * n..(d + 1) * n]).0[..nv];
        }
    }
    out
}

/// The coefficients of each of the `N` points broadcast to registers (loops, see
/// [`point_rows`]).
#[inline(always)]
fn splats<S: Simd, const D: usize, const N: usize>(
    simd: S,
    coefficients: [[f64; D]; N],
) -> [[S::f64s; D]; N] {
    let zero = simd.splat_f64s(0.0);
    let mut out = [[zero; D]; N];
    for (o, c) in out.iter_mut().zip(coefficients) {
        for (o, c) in o.iter_mut().zip(c) {
            *o = simd.splat_f64s(c);
        }
    }
    out
}

/// `force += Σ_d loads[d] · block[d]` over the five vectors of a deck-node block, for each
/// of the `N` nodes in turn, as `(l0·b0 + (l1·b1 + l2·b2)) + (l3·b3 + (l4·b4 + force))`.
#[inline(always)]
pub(crate) fn axpy5<S: Simd, const N: usize>(
    simd: S,
    loads: [&[f64; 5]; N],
    blocks: [&[f64]; N],
    force: &mut [f64],
) {
    let n = force.len();
    let (fv, _) = S::as_mut_simd_f64s(force);
    let nv = fv.len();
    let b = point_rows::<S, 5, N>(blocks, n, nv);
    let mut l5 = [[0.0; 5]; N];
    for (o, l) in l5.iter_mut().zip(loads) {
        *o = *l;
    }
    let l = splats(simd, l5);
    for (i, f) in fv.iter_mut().enumerate() {
        let mut acc = *f;
        for p in 0..N {
            let (l, b) = (&l[p], &b[p]);
            let q = simd.mul_add_f64s(
                l[0],
                b[0][i],
                simd.mul_add_f64s(l[1], b[1][i], simd.mul_f64s(l[2], b[2][i])),
            );
            let r = simd.mul_add_f64s(l[3], b[3][i], simd.mul_add_f64s(l[4], b[4][i], acc));
            acc = simd.add_f64s(q, r);
        }
        *f = acc;
    }
}

/// `out[r] = rows[r] · x` for four rows in one pass (eight AVX2 accumulators); every row is
/// at least `x.len()` long, `x.len()` a multiple of [`LANES`].
#[inline(always)]
pub(crate) fn dots4<S: Simd>(simd: S, rows: [&[f64]; 4], x: &[f64]) -> [f64; 4] {
    let n = x.len();
    debug_assert!(n.is_multiple_of(LANES));
    let (xv, _) = S::as_simd_f64s(x);
    let v = |r: usize| S::as_simd_f64s(&rows[r][..n]).0;
    let rows = [v(0), v(1), v(2), v(3)];
    match LANES / S::F64_LANES {
        1 => dots4_in::<S, 1>(simd, rows, xv),
        2 => dots4_in::<S, 2>(simd, rows, xv),
        4 => dots4_in::<S, 4>(simd, rows, xv),
        _ => dots4_in::<S, LANES>(simd, rows, xv),
    }
}

/// [`dots4`] with the logical lanes in `K` registers.
#[inline(always)]
fn dots4_in<S: Simd, const K: usize>(simd: S, rows: [&[S::f64s]; 4], xv: &[S::f64s]) -> [f64; 4] {
    debug_assert_eq!(K * S::F64_LANES, LANES, "logical lanes");
    let zero = simd.splat_f64s(0.0);
    let mut acc = [[zero; K]; 4];
    let [c0, c1, c2, c3] = rows;
    let row_chunks = chunks::<S, K>(c0)
        .zip(chunks::<S, K>(c1))
        .zip(chunks::<S, K>(c2))
        .zip(chunks::<S, K>(c3));
    for ((((a, b), c), d), xs) in row_chunks.zip(chunks::<S, K>(xv)) {
        for k in 0..K {
            acc[0][k] = simd.mul_add_f64s(a[k], xs[k], acc[0][k]);
            acc[1][k] = simd.mul_add_f64s(b[k], xs[k], acc[1][k]);
            acc[2][k] = simd.mul_add_f64s(c[k], xs[k], acc[2][k]);
            acc[3][k] = simd.mul_add_f64s(d[k], xs[k], acc[3][k]);
        }
    }
    [
        reduce::<S>(&acc[0]),
        reduce::<S>(&acc[1]),
        reduce::<S>(&acc[2]),
        reduce::<S>(&acc[3]),
    ]
}

/// `out1 += Σ_b rows[b] · u1[b]`, `out2 += Σ_b rows[b] · u2[b]` elementwise, the modes `b`
/// in order (`t·u + out` each): the response of mode-major table rows, accumulated over
/// a block of modes while the rows are in L1. Elementwise, so the same bits on every
/// instruction set.
#[inline(always)]
pub(crate) fn axpy_modes<S: Simd, const B: usize>(
    simd: S,
    rows: [&[f64]; B],
    u1: [f64; B],
    u2: [f64; B],
    out1: &mut [f64],
    out2: &mut [f64],
) {
    let n = out1.len();
    let (o1, _) = S::as_mut_simd_f64s(out1);
    let (o2, _) = S::as_mut_simd_f64s(&mut out2[..n]);
    let nv = o1.len();
    let o2 = &mut o2[..nv];
    let r = point_rows::<S, 1, B>(rows, n, nv);
    let mut c = [[0.0; 2]; B];
    for (c, (a, b)) in c.iter_mut().zip(u1.into_iter().zip(u2)) {
        *c = [a, b];
    }
    let u = splats(simd, c);
    for (i, (a1, a2)) in o1.iter_mut().zip(o2.iter_mut()).enumerate() {
        let (mut s1, mut s2) = (*a1, *a2);
        for b in 0..B {
            let t = r[b][0][i];
            s1 = simd.mul_add_f64s(t, u[b][0], s1);
            s2 = simd.mul_add_f64s(t, u[b][1], s2);
        }
        *a1 = s1;
        *a2 = s2;
    }
}
