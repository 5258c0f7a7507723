//! Sparse generalised eigen-solver for the lowest modes of `K φ = λ M φ`.
//!
//! Shift-invert Lanczos with full reorthogonalisation in the M inner product (Ericsson &
//! Ruhe 1980, "The spectral transformation Lanczos method", Math. Comp. 35:1251–1268;
//! Grimes, Lewis & Simon 1994, SIAM J. Matrix Anal. Appl. 15:228–272): the operator
//! `Op = (K − σM)⁻¹ M` is self-adjoint in `⟨x, y⟩_M = xᵀ M y`; its largest eigenvalues
//! `θ = 1/(λ − σ)` are the eigenvalues λ nearest above the shift σ. `K − σM` is factorised
//! once by faer's sparse Cholesky (σ below the lowest eigenvalue keeps it positive
//! definite). The Krylov basis is reorthogonalised twice per step (Gram–Schmidt, "twice is
//! enough"), so no spurious copies appear. The converged Ritz vectors are finally refined
//! by a Rayleigh–Ritz projection of K and M onto their span, so that `ΦᵀMΦ = I` and
//! `ΦᵀKΦ = diag(λ)` hold to rounding.

use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use faer::Side;
use nalgebra::{DMatrix, SymmetricEigen};

use crate::assembly::spmv;
use crate::model::ModelError;

/// Which eigenpairs to compute.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Wanted {
    /// The lowest `n`.
    Count(usize),
    /// All with λ ≤ `lambda_max`, but at most `max_count`.
    Below { lambda_max: f64, max_count: usize },
}

/// Lowest eigenpairs, ascending; vectors M-orthonormal, in the reduced DOFs.
#[derive(Debug, Clone)]
pub struct Eigenpairs {
    pub values: Vec<f64>,
    pub vectors: Vec<Vec<f64>>,
    /// Lanczos steps taken.
    pub steps: usize,
}

/// Deterministic xorshift64* numbers in (−0.5, 0.5) for the start vector.
struct Xorshift(u64);
impl Xorshift {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let v = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (v >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `K − σM` as a new sparse matrix.
fn shifted(
    k: &SparseColMat<usize, f64>,
    m: &SparseColMat<usize, f64>,
    sigma: f64,
) -> Result<SparseColMat<usize, f64>, ModelError> {
    let mut t = Vec::with_capacity(k.compute_nnz() + m.compute_nnz());
    for (a, s) in [(k, 1.0), (m, -sigma)] {
        if s == 0.0 {
            continue;
        }
        let sym = a.symbolic();
        let (cp, ri, val) = (sym.col_ptr(), sym.row_idx(), a.val());
        for j in 0..a.ncols() {
            for p in cp[j]..cp[j + 1] {
                t.push(Triplet::new(ri[p], j, s * val[p]));
            }
        }
    }
    SparseColMat::try_new_from_triplets(k.nrows(), k.ncols(), &t)
        .map_err(|e| ModelError::Eigen(format!("{e:?}")))
}

/// Lowest eigenpairs of `K φ = λ M φ` with λ above `shift` (use a shift below the lowest
/// eigenvalue, e.g. 0 for a supported structure).
pub fn lowest_eigenpairs(
    k: &SparseColMat<usize, f64>,
    m: &SparseColMat<usize, f64>,
    wanted: Wanted,
    shift: f64,
) -> Result<Eigenpairs, ModelError> {
    let n = k.nrows();
    let a = shifted(k, m, shift)?;
    let llt = a.sp_cholesky(Side::Lower).map_err(|e| {
        ModelError::Singular(format!("K − σM (σ = {shift:e}) is not positive definite ({e:?}): a mechanism, or σ above the lowest eigenvalue"))
    })?;
    let mut rhs = faer::Mat::<f64>::zeros(n, 1);
    let mut mx = vec![0.0; n];
    // Op x = (K − σM)⁻¹ M x
    let mut apply_op = |x: &[f64], out: &mut Vec<f64>| {
        spmv(m, x, &mut mx);
        for i in 0..n {
            rhs[(i, 0)] = mx[i];
        }
        llt.solve_in_place(rhs.as_mut());
        out.clear();
        out.extend((0..n).map(|i| rhs[(i, 0)]));
    };

    let max_steps = n;
    let mut q: Vec<Vec<f64>> = Vec::new(); // Lanczos vectors
    let mut mq: Vec<Vec<f64>> = Vec::new(); // M times them
    let mut alpha: Vec<f64> = Vec::new();
    let mut beta: Vec<f64> = Vec::new(); // beta[j] couples q_j and q_{j+1}
    let mut rng = Xorshift(0x9E37_79B9_7F4A_7C15);
    let mut w = Vec::with_capacity(n);
    let mut mw = vec![0.0; n];

    // Start vector: Op applied to a random vector (purges components in the null space
    // of M, Ericsson & Ruhe 1980 §3).
    let new_start = |rng: &mut Xorshift,
                     q: &[Vec<f64>],
                     mq: &[Vec<f64>],
                     apply: &mut dyn FnMut(&[f64], &mut Vec<f64>)|
     -> Option<(Vec<f64>, Vec<f64>)> {
        for _attempt in 0..5 {
            let r: Vec<f64> = (0..n).map(|_| rng.next()).collect();
            let mut v = Vec::with_capacity(n);
            apply(&r, &mut v);
            for _pass in 0..2 {
                for (qi, mqi) in q.iter().zip(mq) {
                    let c = dot(&v, mqi);
                    v.iter_mut().zip(qi).for_each(|(x, y)| *x -= c * y);
                }
            }
            let mut mv = vec![0.0; n];
            spmv(m, &v, &mut mv);
            let nrm = dot(&v, &mv);
            if nrm > 0.0 {
                let s = 1.0 / nrm.sqrt();
                return Some((
                    v.iter().map(|x| x * s).collect(),
                    mv.iter().map(|x| x * s).collect(),
                ));
            }
        }
        None
    };

    let (q0, mq0) = new_start(&mut rng, &q, &mq, &mut apply_op)
        .ok_or_else(|| ModelError::Eigen("mass matrix is zero".into()))?;
    q.push(q0);
    mq.push(mq0);
    let check_every = 10;
    let tol = 1e-10;
    let mut result: Option<(Vec<f64>, DMatrix<f64>, Vec<usize>)> = None;
    let mut j = 0;
    loop {
        // w = Op q_j − α q_j − β q_{j−1}, fully reorthogonalised.
        apply_op(&q[j], &mut w);
        let a_j = dot(&w, &mq[j]);
        alpha.push(a_j);
        for _pass in 0..2 {
            for (qi, mqi) in q.iter().zip(&mq) {
                let c = dot(&w, mqi);
                w.iter_mut().zip(qi).for_each(|(x, y)| *x -= c * y);
            }
        }
        spmv(m, &w, &mut mw);
        let b_j = dot(&w, &mw).max(0.0).sqrt();
        let steps = j + 1;
        let done_space = steps >= max_steps;
        if steps.is_multiple_of(check_every)
            || done_space
            || steps == wanted_min(wanted).min(max_steps)
        {
            let t = DMatrix::from_fn(steps, steps, |r, c| {
                if r == c {
                    alpha[r]
                } else if r + 1 == c {
                    beta[r]
                } else if c + 1 == r {
                    beta[c]
                } else {
                    0.0
                }
            });
            let eig = SymmetricEigen::new(t);
            let mut order: Vec<usize> = (0..steps).collect();
            // Largest θ first = lowest λ first.
            order.sort_by(|&x, &y| eig.eigenvalues[y].total_cmp(&eig.eigenvalues[x]));
            let theta_max = order
                .first()
                .map(|&i| eig.eigenvalues[i].abs())
                .unwrap_or(1.0);
            let mut prefix = 0;
            for &i in &order {
                let th = eig.eigenvalues[i];
                let resid = (b_j * eig.eigenvectors[(steps - 1, i)]).abs();
                if th > 0.0 && (resid <= tol * th.abs().max(1e-3 * theta_max) || done_space) {
                    prefix += 1;
                } else {
                    break;
                }
            }
            let lambda_of = |i: usize| shift + 1.0 / eig.eigenvalues[order[i]];
            let take = match wanted {
                Wanted::Count(nev) => (prefix >= nev.min(max_steps)).then_some(nev.min(prefix)),
                Wanted::Below {
                    lambda_max,
                    max_count,
                } => {
                    if prefix >= max_count.min(max_steps) {
                        Some(max_count.min(prefix))
                    } else if prefix >= 1 && lambda_of(prefix - 1) > lambda_max {
                        Some(
                            (0..prefix)
                                .take_while(|&i| lambda_of(i) <= lambda_max)
                                .count(),
                        )
                    } else if done_space {
                        Some(
                            (0..prefix)
                                .take_while(|&i| lambda_of(i) <= lambda_max)
                                .count(),
                        )
                    } else {
                        None
                    }
                }
            };
            if let Some(count) = take {
                let vals: Vec<f64> = (0..count).map(lambda_of).collect();
                result = Some((vals, eig.eigenvectors.clone(), order[..count].to_vec()));
            } else if done_space {
                return Err(ModelError::Eigen(format!(
                    "Lanczos did not converge in {steps} steps"
                )));
            }
        }
        if result.is_some() {
            break;
        }
        // Next Lanczos vector (or a fresh start on breakdown: invariant subspace found).
        if b_j > 1e-12 * alpha.iter().fold(0.0f64, |s, a| s.max(a.abs())) {
            beta.push(b_j);
            let s = 1.0 / b_j;
            q.push(w.iter().map(|x| x * s).collect());
            mq.push(mw.iter().map(|x| x * s).collect());
        } else {
            beta.push(0.0);
            let (qn, mqn) = new_start(&mut rng, &q, &mq, &mut apply_op).ok_or_else(|| {
                ModelError::Eigen("Lanczos breakdown without a new direction".into())
            })?;
            q.push(qn);
            mq.push(mqn);
        }
        j += 1;
    }
    let (_vals, s, cols) = result.expect("loop ends with a result");
    let steps = alpha.len();
    // Ritz vectors y = Q s.
    let ritz: Vec<Vec<f64>> = cols
        .iter()
        .map(|&c| {
            let mut y = vec![0.0; n];
            for (r, qr) in q.iter().enumerate().take(steps) {
                let coef = s[(r, c)];
                y.iter_mut().zip(qr).for_each(|(a, b)| *a += coef * b);
            }
            y
        })
        .collect();
    let (values, vectors) = rayleigh_ritz(k, m, &ritz)?;
    Ok(Eigenpairs {
        values,
        vectors,
        steps,
    })
}

fn wanted_min(w: Wanted) -> usize {
    match w {
        Wanted::Count(n) => n,
        Wanted::Below { .. } => usize::MAX,
    }
}

/// Rayleigh–Ritz refinement: solves the projected problem `(VᵀKV) y = λ (VᵀMV) y`
/// (Cholesky of VᵀMV, symmetric eigen) and returns λ ascending with `V y`, which are
/// exactly M-orthonormal and K-orthogonal to rounding.
pub fn rayleigh_ritz(
    k: &SparseColMat<usize, f64>,
    m: &SparseColMat<usize, f64>,
    basis: &[Vec<f64>],
) -> Result<(Vec<f64>, Vec<Vec<f64>>), ModelError> {
    let p = basis.len();
    if p == 0 {
        return Ok((Vec::new(), Vec::new()));
    }
    let n = k.nrows();
    let mut kv = vec![vec![0.0; n]; p];
    let mut mv = vec![vec![0.0; n]; p];
    for i in 0..p {
        spmv(k, &basis[i], &mut kv[i]);
        spmv(m, &basis[i], &mut mv[i]);
    }
    let kp = DMatrix::from_fn(p, p, |r, c| {
        0.5 * (dot(&basis[r], &kv[c]) + dot(&basis[c], &kv[r]))
    });
    let mp = DMatrix::from_fn(p, p, |r, c| {
        0.5 * (dot(&basis[r], &mv[c]) + dot(&basis[c], &mv[r]))
    });
    let (values, y) = dense_generalised_eigen(&kp, &mp).ok_or_else(|| {
        ModelError::Eigen("projected mass matrix is not positive definite".into())
    })?;
    let vectors = (0..p)
        .map(|c| {
            let mut v = vec![0.0; n];
            for r in 0..p {
                let coef = y[(r, c)];
                v.iter_mut()
                    .zip(&basis[r])
                    .for_each(|(a, b)| *a += coef * b);
            }
            v
        })
        .collect();
    Ok((values, vectors))
}

/// Dense generalised symmetric eigenproblem `K y = λ M y` by the Cholesky reduction
/// `M = L Lᵀ`, `C = L⁻¹ K L⁻ᵀ` (Golub & Van Loan, *Matrix Computations*, §8.7.2).
/// Returns λ ascending and M-orthonormal eigenvectors as columns.
pub fn dense_generalised_eigen(
    k: &DMatrix<f64>,
    m: &DMatrix<f64>,
) -> Option<(Vec<f64>, DMatrix<f64>)> {
    let p = k.nrows();
    let chol = m.clone().cholesky()?;
    let l = chol.l();
    let linv = l.clone().try_inverse()?;
    let c = &linv * k * linv.transpose();
    let c = (&c + c.transpose()) * 0.5;
    let eig = SymmetricEigen::new(c);
    let mut order: Vec<usize> = (0..p).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let values = order.iter().map(|&i| eig.eigenvalues[i]).collect();
    let z = DMatrix::from_fn(p, p, |r, c| eig.eigenvectors[(r, order[c])]);
    let y = linv.transpose() * z;
    Some((values, y))
}
