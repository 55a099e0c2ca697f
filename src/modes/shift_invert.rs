//! Shift-invert Krylov–Schur (docs/model.md §8): faer's `partial_self_adjoint_eigen` (a
//! thick-restart Lanczos) on (A − σI)⁻¹ applied by one sparse LDLᵀ solve, σ lowered until
//! A − σI is positive definite, a Rayleigh–Ritz step on A itself, and an inertia certificate.

use super::linalg::{
    col_slice, dense_eigen, diagonal, gershgorin, inertia_at_zero, mul, orthonormal_columns, orthonormalize, rayleigh_ritz, residuals,
    sub_mul, tmul,
};
use super::{EigenMethod, ModeError, ModeSettings, Modes};
use crate::rng::SplitMix64;
use crate::solve::ldlt::{Inertia, LdltError, SparseLdlt};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::matrix_free::LinOp;
use faer::matrix_free::eigen::{PartialEigenParams, partial_self_adjoint_eigen, partial_self_adjoint_eigen_scratch};
use faer::sparse::SparseColMatRef;
use faer::{Col, Mat, MatMut, MatRef, Par};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// (A − σI)⁻¹ scaled by `scale`, one LDLᵀ solve per column.
struct ShiftInvertOp<'a> {
    n: usize,
    ldlt: Mutex<&'a mut SparseLdlt>,
    scale: f64,
    par: Par,
    applications: AtomicUsize,
}

impl std::fmt::Debug for ShiftInvertOp<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ShiftInvertOp").field("n", &self.n).field("scale", &self.scale).finish()
    }
}

impl ShiftInvertOp<'_> {
    fn solve(&self, x: &mut [f64]) {
        let mut ldlt = self.ldlt.lock().unwrap_or_else(|e| e.into_inner());
        ldlt.solve_in_place(x, self.par);
        if self.scale != 1.0 {
            x.iter_mut().for_each(|v| *v *= self.scale);
        }
        self.applications.fetch_add(1, Ordering::Relaxed);
    }
}

impl LinOp<f64> for ShiftInvertOp<'_> {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: Par) -> StackReq {
        StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        self.n
    }
    fn ncols(&self) -> usize {
        self.n
    }
    fn apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, _par: Par, _stack: &mut MemStack) {
        let mut out = out;
        let mut buf = vec![0.0; self.n];
        for j in 0..rhs.ncols() {
            for (i, b) in buf.iter_mut().enumerate() {
                *b = rhs[(i, j)];
            }
            self.solve(&mut buf);
            for (i, b) in buf.iter().enumerate() {
                out[(i, j)] = *b;
            }
        }
    }
    fn conj_apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, par: Par, stack: &mut MemStack) {
        self.apply(out, rhs, par, stack);
    }
}

/// Krylov subspace size for `want` pairs (faer's own rule: at least 64 and 2·want).
pub(super) fn krylov_max_dim(want: usize) -> usize {
    (2 * want).max(64)
}

/// Factorise A − σI positive definite, lowering σ from `first` (the factorisation has no
/// pivoting, so a breakdown is treated like a negative pivot). Returns σ.
fn positive_shift(
    ldlt: &mut SparseLdlt,
    a: SparseColMatRef<'_, usize, f64>,
    first: f64,
    step0: f64,
    par: Par,
    count: &mut usize,
) -> Result<f64, ModeError> {
    let mut sigma = first;
    let mut step = step0.max(first.abs() * 1e-3);
    for _ in 0..200 {
        *count += 1;
        match ldlt.factorize(a, -sigma, par) {
            Ok(i) if i.is_positive_definite() => return Ok(sigma),
            Ok(_) | Err(LdltError::Breakdown(_)) => {
                sigma -= step;
                step *= 4.0;
            }
            Err(e) => return Err(e.into()),
        }
    }
    Err(ModeError::NoPositiveShift)
}

pub(super) fn shift_invert(
    a: SparseColMatRef<'_, usize, f64>,
    order: Option<&[usize]>,
    settings: &ModeSettings,
) -> Result<Modes, ModeError> {
    let n = a.nrows();
    let k = settings.count;
    let par = settings.par();
    let anorm = gershgorin(a);
    let diag_scale = diagonal(a).iter().map(|d| d.abs()).sum::<f64>() / n.max(1) as f64;
    let t_factor = Instant::now();
    let mut ldlt = SparseLdlt::analyse_ordered(a.symbolic(), order)?;
    // Inertia of A itself (σ = 0): the number of negative eigenvalues (Sylvester; M^{-1/2}
    // H M^{-1/2} is congruent to H, so the count is the Hessian's in both metrics).
    let mut factorizations = 1;
    let negative = inertia_at_zero(&mut ldlt, a, par)?;
    let first = settings.shift.unwrap_or(0.0);
    let sigma = if first == 0.0 && negative == Some(0) {
        0.0 // the factorisation at σ = 0 is positive definite and in place
    } else {
        let step = 1e-8 * diag_scale.max(f64::MIN_POSITIVE);
        let from = if first == 0.0 { -step } else { first };
        positive_shift(&mut ldlt, a, from, step, par, &mut factorizations)?
    };
    let mut factor_seconds = t_factor.elapsed().as_secs_f64();
    let mut applications = 0;
    let mut want = k;
    let mut attempts = 0;
    loop {
        attempts += 1;
        let (vecs, apps) = if settings.method == EigenMethod::Block {
            block_lanczos(&mut ldlt, n, want, settings, par)?
        } else {
            krylov_schur(&mut ldlt, n, want, settings, par)?
        };
        applications += apps;
        // Rayleigh–Ritz on A itself: λ to round-off, residuals in A's own terms.
        let (vals, vecs) = rayleigh_ritz(a, vecs.as_ref(), par)?;
        if vals.len() < k {
            return Err(ModeError::NotConverged { converged: vals.len(), wanted: k });
        }
        let vectors: Vec<Vec<f64>> = (0..vals.len()).map(|j| col_slice(&vecs, j).to_vec()).collect();
        let mut certificate = None;
        if settings.certify {
            let t = Instant::now();
            let lk = vals[k - 1];
            let mut delta = 1e-6 * (lk - sigma).abs() + 1e-14 * anorm;
            let mut below = None;
            for _ in 0..8 {
                factorizations += 1;
                match ldlt.factorize(a, -(lk + delta), par) {
                    Ok(Inertia { negative, .. }) => {
                        below = Some((lk + delta, negative));
                        break;
                    }
                    Err(LdltError::Breakdown(_)) => delta *= 10.0,
                    Err(e) => return Err(e.into()),
                }
            }
            factor_seconds += t.elapsed().as_secs_f64();
            let Some((tau, count)) = below else {
                return Err(ModeError::CertificateBreakdown);
            };
            let found = vals.iter().filter(|&&l| l < tau).count();
            if count != found && attempts < 3 && want + 1 < n {
                // Missed eigenvalues below τ: ask for more and try again.
                want = (count + 2).max(want + 2).min(n - 1);
                factorizations += 1;
                ldlt.factorize(a, -sigma, par)?;
                continue;
            }
            if count != found {
                return Err(ModeError::Missed { tau, below: count, found });
            }
            certificate = Some((tau, count));
        }
        let residuals = residuals(a, &vals[..k], &vectors[..k], par);
        return Ok(Modes {
            metric: settings.metric,
            method: if settings.method == EigenMethod::Block { EigenMethod::Block } else { EigenMethod::ShiftInvert },
            eigenvalues: vals[..k].to_vec(),
            vectors: vectors[..k].to_vec(),
            residuals,
            operator_norm: anorm,
            negative_eigenvalues: negative,
            shift: sigma,
            certificate,
            converged: k,
            applications,
            factorizations,
            iterations: attempts,
            seconds: 0.0,
            factor_seconds,
            history: Vec::new(),
        });
    }
}

/// Krylov–Schur on (A − σI)⁻¹ with the factorisation in `ldlt`: the vectors of the `want`
/// largest θ (n × want) and the number of solves.
fn krylov_schur(ldlt: &mut SparseLdlt, n: usize, want: usize, settings: &ModeSettings, par: Par) -> Result<(Mat<f64>, usize), ModeError> {
    // Scale the operator so that its dominant eigenvalue is about 1 (faer's tolerance is
    // absolute): three power steps, whose vector, rich in the wanted modes, starts the iteration.
    let mut v = SplitMix64::vector(n, 0x05EE_D0F4_D0E5);
    let mut scale = 1.0;
    let op = ShiftInvertOp { n, ldlt: Mutex::new(ldlt), scale: 1.0, par, applications: AtomicUsize::new(0) };
    for _ in 0..3 {
        let nv = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        v.iter_mut().for_each(|x| *x /= nv);
        op.solve(&mut v);
        scale = 1.0 / v.iter().map(|x| x * x).sum::<f64>().sqrt();
    }
    let op = ShiftInvertOp { scale, ..op };
    let v0 = Col::<f64>::from_fn(n, |i| v[i]);
    let max_dim = krylov_max_dim(want);
    if max_dim >= n {
        return Err(ModeError::KrylovSpace { want, max_dim, n });
    }
    let params =
        PartialEigenParams { min_dim: (max_dim / 2).max(want), max_dim, max_restarts: settings.max_restarts, ..Default::default() };
    let mut mem = MemBuffer::new(partial_self_adjoint_eigen_scratch::<f64>(&op, want, par, params));
    let mut vecs = Mat::<f64>::zeros(n, want);
    let mut vals = vec![0.0; want];
    let info =
        partial_self_adjoint_eigen(vecs.as_mut(), &mut vals, &op, v0.as_ref(), settings.tolerance, par, MemStack::new(&mut mem), params);
    if info.n_converged_eigen < want {
        return Err(ModeError::NotConverged { converged: info.n_converged_eigen, wanted: want });
    }
    Ok((vecs, op.applications.load(Ordering::Relaxed)))
}

/// Appends the columns of `m` to the column-major array `storage` (of `m.nrows()` rows).
fn append_columns(storage: &mut Vec<f64>, m: MatRef<'_, f64>) {
    for j in 0..m.ncols() {
        storage.extend_from_slice(m.col(j).try_as_col_major().expect("contiguous column").as_slice());
    }
}

/// Largest basis of [`block_lanczos`] before a restart: 16 blocks, at most 256 vectors, never
/// less than Krylov–Schur's. A restart from the Ritz vectors throws the rest of the Krylov space
/// away; with blocks of 8 the wanted pairs converge in about 12 blocks, so 64 vectors forced a
/// restart (128 → 104 solves at 2.8e4 nodes; 848 → 208 with 16 modes, BENCHMARKS.md).
fn block_max_dim(want: usize) -> usize {
    krylov_max_dim(want).max((16 * want).min(256))
}

/// Block Lanczos on (A − σI)⁻¹ with the factorisation in `ldlt`, full reorthogonalisation and
/// restarts from the wanted Ritz vectors: the vectors of the `want` largest θ (n × want) and the
/// number of columns solved. Each step solves a whole block of `want` right-hand sides at once,
/// so the factor — the memory traffic that bounds a solve — is read once per block instead of once
/// per vector. Converged when every wanted Ritz pair's residual ‖(A − σI)⁻¹y − θy‖ is below
/// `tolerance` × its own θ (floored at 1e-16 × the largest θ).
pub(crate) fn block_lanczos(
    ldlt: &mut SparseLdlt,
    n: usize,
    want: usize,
    settings: &ModeSettings,
    par: Par,
) -> Result<(Mat<f64>, usize), ModeError> {
    let max_dim = block_max_dim(want).min(n.saturating_sub(1)).max(krylov_max_dim(want));
    if max_dim >= n {
        return Err(ModeError::KrylovSpace { want, max_dim, n });
    }
    let seed = SplitMix64::vector(n * want, 0x05EE_D0F4_D0E5);
    let mut start = Mat::from_fn(n, want, |i, j| seed[j * n + i]);
    let mut applications = 0;
    for _ in 0..=settings.max_restarts.min(50) {
        // The Krylov basis, its blocks side by side in one column-major n × dim array (capacity
        // for the whole basis, filled block by block), so each Gram–Schmidt pass is two products
        // with all of it rather than two per block.
        let mut storage: Vec<f64> = Vec::with_capacity(n * (max_dim + want));
        append_columns(&mut storage, orthonormalize(start.clone()).as_ref());
        let mut offsets = vec![0usize];
        let mut t = Mat::<f64>::zeros(max_dim + want, max_dim + want);
        loop {
            let j = offsets.len() - 1;
            let dim = storage.len() / n;
            let basis = MatRef::from_column_major_slice(&storage, n, dim);
            let mut w = basis.subcols(offsets[j], dim - offsets[j]).to_owned();
            ldlt.solve_block_in_place(w.as_mut(), par);
            applications += w.ncols();
            // Two passes of block Gram–Schmidt against the whole basis: the projections are the
            // blocks T_ij = V_iᵀ (A − σI)⁻¹ V_j, i ≤ j, of the projected operator.
            for _ in 0..2 {
                let c = tmul(basis, w.as_ref(), par);
                sub_mul(w.as_mut(), basis, c.as_ref(), par);
                for r in 0..dim {
                    for q in 0..c.ncols() {
                        t[(r, offsets[j] + q)] += c[(r, q)];
                    }
                }
            }
            let tt = Mat::from_fn(dim, dim, |r, c| {
                // The upper blocks were computed; mirror them (the diagonal blocks symmetrised).
                let (a, b) = if r <= c { (r, c) } else { (c, r) };
                let bi = offsets.partition_point(|&o| o <= a) - 1;
                let bj = offsets.partition_point(|&o| o <= b) - 1;
                if bi == bj { 0.5 * (t[(r, c)] + t[(c, r)]) } else { t[(a, b)] }
            });
            let (vals, z) = dense_eigen(tt.as_ref(), par)?;
            let top = vals[dim - 1].abs();
            let k = want.min(dim);
            // Residual of the Ritz pair (θ, V z): w times z's rows of the last block.
            let last = offsets[j]..dim;
            let residual = |col: usize| {
                let zl = Mat::from_fn(last.len(), 1, |r, _| z[(last.start + r, col)]);
                mul(w.as_ref(), zl.as_ref(), par).col(0).norm_l2()
            };
            // Each pair to `tolerance` of its own θ (so ‖Ay − λy‖ ≲ tolerance·λ for every wanted
            // pair, not only the lowest), floored at round-off of the largest.
            let converged =
                k == want && (dim - want..dim).all(|col| residual(col) <= (settings.tolerance * vals[col].abs()).max(1e-16 * top));
            let full = dim + want > max_dim;
            if converged || full {
                let mut y = mul(basis, z.as_ref().subcols(dim - want, want), par);
                if converged {
                    // One more block solve: the residual in (A − σI)⁻¹ is tiny, but its part
                    // along A's stiff directions is amplified by ‖A‖ in A's own residual; one
                    // step of inverse iteration damps that part by θ_stiff/θ before the
                    // caller's Rayleigh–Ritz on A.
                    ldlt.solve_block_in_place(y.as_mut(), par);
                    applications += want;
                    return Ok((y, applications));
                }
                start = y;
                break;
            }
            // Keep every column that is not round-off: a direction dropped here would be missing
            // from the Lanczos relation of every later step (and its residual estimate).
            let q = orthonormal_columns(w, 1e-14);
            if q.ncols() == 0 {
                // An invariant subspace smaller than the wanted pairs.
                return Err(ModeError::NotConverged { converged: k, wanted: want });
            }
            offsets.push(dim);
            append_columns(&mut storage, q.as_ref());
        }
    }
    Err(ModeError::NotConverged { converged: 0, wanted: want })
}
