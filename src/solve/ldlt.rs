//! Sparse symmetric LDLᵀ factorization with reusable symbolic analysis, built on faer.
//!
//! The Newton minimiser refactorizes the same Hessian sparsity pattern many times with
//! different values and diagonal shifts, and needs the inertia of `A + σI` (how many
//! eigenvalues are negative / zero / positive) to decide whether the shift is large enough.
//! By Sylvester's law of inertia, the signs of the pivots of `D` in `P (A + σI) Pᵀ = L D Lᵀ`
//! are exactly those eigenvalue counts.
//!
//! Design:
//! * [`SparseLdlt::analyse`] runs AMD (or [`SparseLdlt::analyse_ordered`] takes a caller's
//!   order: the solvers use METIS's nested dissection, `solve/ordering.rs`) + the symbolic
//!   Cholesky once and allocates every
//!   buffer (shifted copy of the values, the factor values, and one [`MemBuffer`] big enough
//!   for both the numeric factorization and the solve).
//! * [`SparseLdlt::factorize`] copies the values, adds the shift on the (precomputed)
//!   diagonal positions, and runs faer's numeric LDLᵀ into the preallocated factor.
//!   No heap allocation happens in this path (faer takes all of its workspace from the
//!   stack buffer). With more than one thread a supernodal factor is computed, and solved with,
//!   by the tree-parallel kernels of `solve/supernodal.rs` instead (same layout, same
//!   pivots; planned at the first such call, and their pooled buffers may allocate).
//! * The factorization is a plain LDLᵀ **without pivoting** (faer's `factorize_numeric_ldlt`,
//!   no dynamic regularization). For indefinite matrices it can break down or be inaccurate
//!   when a pivot is tiny; an exactly zero or non-finite pivot is reported as
//!   [`LdltError::Breakdown`] (never as `Inertia { zero > 0 }`).
//!
//! Where faer stores `D` (checked against faer 0.24.4's own `solve_in_place_with_conj`):
//! * simplicial variant: `L` is a CSC matrix (`SymbolicSimplicialCholesky::col_ptr/row_idx`)
//!   whose column `j` starts with the diagonal entry (row `j`); faer stores `D[j]` there
//!   (unit diagonal of `L` implicit), i.e. `D[j] = L_values[col_ptr[j]]`.
//! * supernodal variant: supernode `s` is a dense column-major block of
//!   `(ncols_s + pattern_s.len()) × ncols_s`; its top `ncols_s × ncols_s` block holds the
//!   unit-lower `L` of the diagonal block with `D` on its diagonal, i.e.
//!   `D[start_s + k] = supernode(s).val()[(k, k)]`.
//!
//! Both are in the permuted (fill-reducing) ordering, which does not matter for the sign counts.

use core::fmt;

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::ldlt::factor::{LdltParams, LdltRegularization};
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LdltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering, factorize_symbolic_cholesky,
    supernodal::SupernodalLdltRef,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side, Spec};

use super::supernodal::{Stopped, TreePlan, supernode_flops};

/// Pivot signs of D in A + σI = L D Lᵀ (Sylvester: eigenvalue counts of A + σI).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Inertia {
    /// Negative pivots (= negative eigenvalues, by Sylvester's law of inertia).
    pub negative: usize,
    /// Zero pivots.
    pub zero: usize,
    /// Positive pivots.
    pub positive: usize,
}

impl Inertia {
    /// `true` when every pivot is strictly positive (A + σI is positive definite).
    pub fn is_positive_definite(&self) -> bool {
        self.negative == 0 && self.zero == 0
    }
}

/// Errors of [`SparseLdlt`].
#[derive(Debug, Clone, PartialEq)]
pub enum LdltError {
    /// Invalid pattern, pattern mismatch, or a failure of the symbolic analysis.
    Symbolic(String),
    /// numeric breakdown (zero or non-finite pivot)
    Breakdown(String),
}

impl fmt::Display for LdltError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LdltError::Symbolic(msg) => write!(f, "sparse LDLᵀ symbolic error: {msg}"),
            LdltError::Breakdown(msg) => write!(f, "sparse LDLᵀ numeric breakdown: {msg}"),
        }
    }
}

impl std::error::Error for LdltError {}

/// Sparse symmetric LDLᵀ with the symbolic analysis done once and reused.
pub struct SparseLdlt {
    n: usize,
    symbolic: SymbolicCholesky<usize>,
    /// Compact copy of the analysed pattern (both triangles, as given).
    pattern: SymbolicSparseColMat<usize>,
    /// Position of the diagonal entry of column `j` in the compact value array.
    diag_pos: Vec<usize>,
    /// Values of A + shift·I in the compact pattern.
    values: Vec<f64>,
    /// Numeric factor values (L and D, faer layout).
    l_values: Vec<f64>,
    /// Scratch for the numeric factorization and the solve.
    mem: MemBuffer,
    /// Parallelism setting whose scratch requirements `mem` is known to satisfy.
    scratch_par: Par,
    /// Whether `l_values` holds a successful factorization.
    factorized: bool,
    /// The tree-parallel factorisation and solves for more than one thread (supernodal only),
    /// planned at the first call with more than one thread: None = not planned yet, Some(None) =
    /// not available (simplicial), Some(Some(plan)).
    tree: Option<Option<TreePlan>>,
    /// Permuted right-hand sides of the tree-parallel solve.
    permuted: Vec<f64>,
    /// Numeric factorisations attempted so far (for progress reports).
    factorizations: usize,
}

impl fmt::Debug for SparseLdlt {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("SparseLdlt")
            .field("n", &self.n)
            .field("nnz_a", &self.values.len())
            .field("nnz_l", &self.l_values.len())
            .field("supernodal", &self.is_supernodal())
            .field("factorized", &self.factorized)
            .finish()
    }
}

fn scratch_req(symbolic: &SymbolicCholesky<usize>, par: Par) -> StackReq {
    let params: Spec<LdltParams, f64> = Default::default();
    symbolic.factorize_numeric_ldlt_scratch::<f64>(par, params).or(symbolic.solve_in_place_scratch::<f64>(1, par))
}

impl SparseLdlt {
    /// Symbolic analysis (AMD ordering) of a square pattern. The matrix is stored with BOTH
    /// triangles (full symmetric pattern, sorted row indices, diagonal present in every
    /// column); only the lower triangle is read (Side::Lower).
    ///
    /// (AMD orders the pattern of `A + Aᵀ`, so the upper triangle may influence the
    /// ordering, but no upper-triangle value is ever read.)
    pub fn analyse(pattern: SymbolicSparseColMatRef<'_, usize>) -> Result<Self, LdltError> {
        Self::analyse_with_params(pattern, CholeskySymbolicParams::default())
    }

    /// As [`analyse`](Self::analyse), with explicit faer symbolic parameters (e.g.
    /// `supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SIMPLICIAL` /
    /// `FORCE_SUPERNODAL` to force a variant).
    pub fn analyse_with_params(pattern: SymbolicSparseColMatRef<'_, usize>, params: CholeskySymbolicParams<'_>) -> Result<Self, LdltError> {
        Self::analyse_with_ordering(pattern, params, None)
    }

    /// As [`analyse`](Self::analyse) with a caller's fill-reducing ordering (`order[k]` = the
    /// unknown eliminated k-th, e.g. a nested dissection from the mesh); `None` = AMD.
    pub fn analyse_ordered(pattern: SymbolicSparseColMatRef<'_, usize>, order: Option<&[usize]>) -> Result<Self, LdltError> {
        Self::analyse_with_ordering(pattern, CholeskySymbolicParams::default(), order)
    }

    fn analyse_with_ordering(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        params: CholeskySymbolicParams<'_>,
        order: Option<&[usize]>,
    ) -> Result<Self, LdltError> {
        let n = pattern.nrows();
        if pattern.ncols() != n {
            return Err(LdltError::Symbolic(format!("matrix must be square, got {}x{}", n, pattern.ncols())));
        }

        // Compact copy of the pattern + validation + diagonal positions.
        let nnz = pattern.compute_nnz();
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::with_capacity(nnz);
        let mut diag_pos = Vec::with_capacity(n);
        col_ptr.push(0usize);
        for j in 0..n {
            let rows = pattern.row_idx_of_col_raw(j);
            let mut diag = None;
            for (k, &i) in rows.iter().enumerate() {
                if i >= n {
                    return Err(LdltError::Symbolic(format!("row index {i} out of bounds in column {j} (n = {n})")));
                }
                if k > 0 && rows[k - 1] >= i {
                    return Err(LdltError::Symbolic(format!("row indices of column {j} are not strictly increasing")));
                }
                if i == j {
                    diag = Some(row_idx.len());
                }
                row_idx.push(i);
            }
            match diag {
                Some(p) => diag_pos.push(p),
                None => {
                    return Err(LdltError::Symbolic(format!("diagonal entry missing in column {j}")));
                }
            }
            col_ptr.push(row_idx.len());
        }
        let pattern_owned = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);

        let inverse = match order {
            Some(fwd) => {
                if fwd.len() != n {
                    return Err(LdltError::Symbolic(format!("ordering has {} entries, expected {n}", fwd.len())));
                }
                let mut inv = vec![usize::MAX; n];
                for (k, &i) in fwd.iter().enumerate() {
                    if i >= n || inv[i] != usize::MAX {
                        return Err(LdltError::Symbolic("the ordering is not a permutation".into()));
                    }
                    inv[i] = k;
                }
                Some(inv)
            }
            None => None,
        };
        let ordering = match (order, inverse.as_deref()) {
            (Some(fwd), Some(inv)) => SymmetricOrdering::Custom(faer::perm::PermRef::new_checked(fwd, inv, n)),
            _ => SymmetricOrdering::Amd,
        };
        let symbolic = factorize_symbolic_cholesky(pattern_owned.as_ref(), Side::Lower, ordering, params)
            .map_err(|e| LdltError::Symbolic(format!("{e:?}")))?;

        let scratch_par = Par::Seq;
        let mem = MemBuffer::try_new(scratch_req(&symbolic, scratch_par))
            .map_err(|_| LdltError::Symbolic("out of memory allocating scratch".into()))?;
        let l_values = vec![0.0; symbolic.len_val()];

        Ok(Self {
            n,
            symbolic,
            pattern: pattern_owned,
            diag_pos,
            values: vec![0.0; nnz],
            l_values,
            mem,
            scratch_par,
            factorized: false,
            tree: None,
            permuted: Vec::new(),
            factorizations: 0,
        })
    }

    /// Numeric LDLᵀ of A + shift·I (A with the analysed pattern). Must not allocate per call
    /// beyond what is unavoidable (reuse buffers; a copy of values to add the shift is fine).
    /// Returns the inertia read from D.
    ///
    /// An exactly zero or non-finite pivot (including non-finite values in the lower
    /// triangle, or a non-finite shift) gives `Err(LdltError::Breakdown)`; on success
    /// `Inertia::zero` is therefore always 0.
    /// After an error the previous factorization is invalidated (`solve_in_place` panics
    /// until a factorization succeeds). A pattern different from the analysed one gives
    /// `Err(LdltError::Symbolic)`.
    pub fn factorize(&mut self, a: SparseColMatRef<'_, usize, f64>, shift: f64, par: Par) -> Result<Inertia, LdltError> {
        Ok(self.factorize_inner(a, shift, par, false)?.expect("a factorisation without the early stop runs to the end"))
    }

    /// [`SparseLdlt::factorize`] for a shift search, which needs only to know whether A + shift·I
    /// is positive definite: `Ok(None)` when it has a negative pivot. With more than one thread
    /// the factorisation then stops at the first supernode found with a negative pivot (on the
    /// meshes here a failed shift try costs a few per cent of a whole one, BENCHMARKS.md); on one
    /// thread it runs to the end. After `Ok(None)` there is no factorisation to solve with
    /// (as after an error); `Ok(Some(inertia))` is the whole positive definite factorisation,
    /// exactly as [`SparseLdlt::factorize`] gives it.
    pub fn factorize_if_positive(
        &mut self,
        a: SparseColMatRef<'_, usize, f64>,
        shift: f64,
        par: Par,
    ) -> Result<Option<Inertia>, LdltError> {
        let inertia = self.factorize_inner(a, shift, par, true)?;
        match inertia {
            Some(i) if i.negative == 0 => Ok(Some(i)),
            _ => {
                self.factorized = false;
                Ok(None)
            }
        }
    }

    /// The numeric factorisation; `Ok(None)` only with `stop_at_negative`, where the tree
    /// factorisation stopped at a negative pivot.
    fn factorize_inner(
        &mut self,
        a: SparseColMatRef<'_, usize, f64>,
        shift: f64,
        par: Par,
        stop_at_negative: bool,
    ) -> Result<Option<Inertia>, LdltError> {
        self.factorized = false;
        self.factorizations += 1;
        let n = self.n;
        if a.nrows() != n || a.ncols() != n {
            return Err(LdltError::Symbolic(format!("matrix is {}x{}, analysed pattern is {n}x{n}", a.nrows(), a.ncols())));
        }
        if !shift.is_finite() {
            return Err(LdltError::Breakdown(format!("non-finite shift {shift}")));
        }

        // Pattern check: O(nnz) comparison, negligible next to the factorization.
        {
            let a_sym = a.symbolic();
            let ptr = self.pattern.col_ptr();
            let rows = self.pattern.row_idx();
            for j in 0..n {
                if a_sym.row_idx_of_col_raw(j) != &rows[ptr[j]..ptr[j + 1]] {
                    return Err(LdltError::Symbolic(format!("pattern of column {j} differs from the analysed pattern")));
                }
            }
        }

        // Copy values, add the shift on the diagonal.
        {
            let ptr = self.pattern.col_ptr();
            for j in 0..n {
                self.values[ptr[j]..ptr[j + 1]].copy_from_slice(a.val_of_col(j));
            }
            if shift != 0.0 {
                for &p in &self.diag_pos {
                    self.values[p] += shift;
                }
            }
        }
        if n == 0 {
            self.factorized = true;
            return Ok(Some(Inertia { negative: 0, zero: 0, positive: 0 }));
        }

        if self.tree_plan(par).is_some() {
            let tree = self.tree.as_ref().and_then(Option::as_ref).expect("tree plan present");
            match tree.factorize(&self.values, &mut self.l_values, par, stop_at_negative) {
                Ok(()) => {}
                Err(Stopped::Negative) => return Ok(None),
                Err(Stopped::ZeroPivot(index)) => {
                    return Err(LdltError::Breakdown(format!("zero or non-finite pivot at (permuted) index {index}")));
                }
            }
            let inertia = self.read_inertia()?;
            self.factorized = true;
            return Ok(Some(inertia));
        }
        self.ensure_scratch(par);
        let a_shifted = SparseColMatRef::new(self.pattern.as_ref(), &self.values);
        let stack = MemStack::new(&mut self.mem);
        let params: Spec<LdltParams, f64> = Default::default();
        self.symbolic
            .factorize_numeric_ldlt::<f64>(&mut self.l_values, a_shifted, Side::Lower, LdltRegularization::default(), par, stack, params)
            .map_err(|e| {
                LdltError::Breakdown(match e {
                    faer::linalg::cholesky::ldlt::factor::LdltError::ZeroPivot { index } => {
                        format!("zero or non-finite pivot at (permuted) index {index}")
                    }
                })
            })?;

        let inertia = self.read_inertia()?;
        self.factorized = true;
        Ok(Some(inertia))
    }

    /// Solve (A + shift I) x = rhs in place with the last factorization.
    ///
    /// # Panics
    /// If `rhs.len() != self.n()` or if there is no successful factorization.
    pub fn solve_in_place(&mut self, rhs: &mut [f64], par: Par) {
        assert_eq!(rhs.len(), self.n, "rhs length does not match the matrix size");
        assert!(self.factorized, "SparseLdlt::solve_in_place called without a successful factorize");
        if self.n == 0 {
            return;
        }
        let n = self.n;
        let rhs = MatMut::from_column_major_slice_mut(rhs, n, 1);
        if self.tree_plan(par).is_some() {
            return self.tree_solve(rhs, par);
        }
        self.ensure_scratch(par);
        let stack = MemStack::new(&mut self.mem);
        LdltRef::new(&self.symbolic, &self.l_values).solve_in_place_with_conj(Conj::No, rhs, par, stack);
    }

    /// Solve A X = B for a block of right-hand sides in place (`rhs` is n × k): the factor is
    /// read once for all k columns, so a block costs far less than k single solves.
    ///
    /// # Panics
    /// If `rhs.nrows() != self.n()` or if there is no successful factorization.
    pub fn solve_block_in_place(&mut self, rhs: MatMut<'_, f64>, par: Par) {
        assert_eq!(rhs.nrows(), self.n, "rhs rows do not match the matrix size");
        assert!(self.factorized, "SparseLdlt::solve_block_in_place called without a successful factorize");
        if self.n == 0 || rhs.ncols() == 0 {
            return;
        }
        if self.tree_plan(par).is_some() {
            return self.tree_solve(rhs, par);
        }
        self.ensure_scratch(par);
        let req = self.symbolic.solve_in_place_scratch::<f64>(rhs.ncols(), par);
        if !MemStack::new(&mut self.mem).can_hold(req) {
            let cur = scratch_req(&self.symbolic, self.scratch_par);
            self.mem = MemBuffer::new(req.or(cur));
        }
        let stack = MemStack::new(&mut self.mem);
        LdltRef::new(&self.symbolic, &self.l_values).solve_in_place_with_conj(Conj::No, rhs, par, stack);
    }

    /// The tree-parallel plan where `par` has more than one thread and the factor is
    /// supernodal (planned at the first such call); None: faer's own sequential kernels.
    fn tree_plan(&mut self, par: Par) -> Option<&TreePlan> {
        if par.degree() <= 1 {
            return None;
        }
        if self.tree.is_none() {
            self.tree = Some(match self.symbolic.raw() {
                SymbolicCholeskyRaw::Supernodal(sym) => {
                    TreePlan::new(sym, self.symbolic.perm().map(|p| p.arrays()), self.pattern.col_ptr(), self.pattern.row_idx())
                }
                SymbolicCholeskyRaw::Simplicial(_) => None,
            });
        }
        self.tree.as_ref().and_then(Option::as_ref)
    }

    /// The tree-parallel solve ([`TreePlan::solve`]).
    fn tree_solve(&mut self, rhs: MatMut<'_, f64>, par: Par) {
        let len = self.n * rhs.ncols();
        if self.permuted.len() < len {
            self.permuted.resize(len, 0.0);
        }
        let tree = self.tree.as_ref().and_then(Option::as_ref).expect("tree plan present");
        tree.solve(&self.l_values, rhs, &mut self.permuted, par);
    }

    /// Stored entries of the factor L (its fill, diagonal blocks included).
    pub fn factor_nnz(&self) -> usize {
        self.l_values.len()
    }

    /// Floating-point operations of one numeric factorisation (supernodal: Σ over supernodes of
    /// `supernodal::supernode_flops`, c³/3 + p·c² + p²·c for c columns and p rows below the
    /// diagonal block; simplicial: Σ over columns of the squared column count). For rates in the
    /// benchmarks.
    pub fn factor_flops(&self) -> f64 {
        match self.symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(sym) => {
                let begin = sym.supernode_begin();
                let below = sym.nnz_per_super();
                (0..sym.n_supernodes())
                    .map(|s| supernode_flops(if s + 1 < begin.len() { begin[s + 1] } else { self.n } - begin[s], below[s]))
                    .sum()
            }
            SymbolicCholeskyRaw::Simplicial(sym) => {
                let ptr = sym.col_ptr();
                (0..self.n).map(|j| ((ptr[j + 1] - ptr[j]) as f64).powi(2)).sum()
            }
        }
    }

    /// Matrix dimension.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Whether calls with more than one thread run on the tree-parallel path
    /// (`crate::solve::supernodal`); known after the first such call.
    pub fn is_tree_parallel(&self) -> bool {
        matches!(self.tree, Some(Some(_)))
    }

    /// Numeric factorisations attempted with this analysis (failed ones included).
    pub fn factorizations(&self) -> usize {
        self.factorizations
    }

    /// Whether faer chose (or was forced to) the supernodal variant.
    pub fn is_supernodal(&self) -> bool {
        matches!(self.symbolic.raw(), SymbolicCholeskyRaw::Supernodal(_))
    }

    /// Grow the scratch buffer if `par` needs more than the current one (only reallocates
    /// the first time a new `par` needs more; faer 0.24's requirements do not depend on it).
    fn ensure_scratch(&mut self, par: Par) {
        if par == self.scratch_par {
            return;
        }
        let req = scratch_req(&self.symbolic, par);
        if !MemStack::new(&mut self.mem).can_hold(req) {
            let cur = scratch_req(&self.symbolic, self.scratch_par);
            self.mem = MemBuffer::new(req.or(cur));
        }
        self.scratch_par = par;
    }

    /// Count pivot signs of D in the current factor values.
    fn read_inertia(&self) -> Result<Inertia, LdltError> {
        let mut inertia = Inertia { negative: 0, zero: 0, positive: 0 };
        let mut count = |d: f64, idx: usize| -> Result<(), LdltError> {
            if !d.is_finite() {
                return Err(LdltError::Breakdown(format!("non-finite pivot {d} at (permuted) index {idx}")));
            }
            if d > 0.0 {
                inertia.positive += 1;
            } else if d < 0.0 {
                inertia.negative += 1;
            } else {
                inertia.zero += 1;
            }
            Ok(())
        };
        match self.symbolic.raw() {
            SymbolicCholeskyRaw::Simplicial(sym) => {
                // Column j of L starts with its diagonal entry, which holds D[j].
                let col_ptr = sym.col_ptr();
                debug_assert!((0..self.n).all(|j| sym.row_idx()[col_ptr[j]] == j));
                for (j, &start) in col_ptr[..self.n].iter().enumerate() {
                    count(self.l_values[start], j)?;
                }
            }
            SymbolicCholeskyRaw::Supernodal(sym) => {
                // Diagonal of the top (square) block of each supernode holds D.
                let l = SupernodalLdltRef::new(sym, &self.l_values);
                for s in 0..sym.n_supernodes() {
                    let node = l.supernode(s);
                    let val = node.val();
                    for k in 0..val.ncols() {
                        count(val[(k, k)], node.start() + k)?;
                    }
                }
            }
        }
        debug_assert_eq!(inertia.negative + inertia.zero + inertia.positive, self.n, "pivot count mismatch");
        if inertia.zero > 0 {
            // faer rejects exact zero pivots itself; keep the documented contract anyway.
            return Err(LdltError::Breakdown(format!("{} zero pivot(s) in D", inertia.zero)));
        }
        Ok(inertia)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::sparse::SparseColMat;

    /// A 2-D grid with a 9-point stencil (both triangles, diagonally dominant): many supernodes
    /// and a wide top separator.
    fn grid(nx: usize, ny: usize) -> SparseColMat<usize, f64> {
        let n = nx * ny;
        let mut triplets = Vec::new();
        for x in 0..nx {
            for y in 0..ny {
                let i = x * ny + y;
                for dx in -1i64..=1 {
                    for dy in -1i64..=1 {
                        let (xx, yy) = (x as i64 + dx, y as i64 + dy);
                        if xx < 0 || yy < 0 || xx >= nx as i64 || yy >= ny as i64 {
                            continue;
                        }
                        let j = xx as usize * ny + yy as usize;
                        let v = if i == j { 9.0 } else { -1.0 + 0.01 * ((i * 7 + j * 3) % 5) as f64 };
                        let v = if i == j { v } else { 0.5 * (v + (-1.0 + 0.01 * ((j * 7 + i * 3) % 5) as f64)) };
                        triplets.push(faer::sparse::Triplet::new(i, j, v));
                    }
                }
            }
        }
        SparseColMat::try_new_from_triplets(n, n, &triplets).unwrap()
    }

    /// The tree-parallel factor (subtrees on two threads, and — with the threshold lowered to 0 —
    /// every supernode's updates split by columns) holds faer's sequential factor values to
    /// rounding, at a positive definite and at an indefinite shift.
    #[test]
    fn tree_factor_values_match_faer() {
        let a = grid(40, 30);
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        for split in [false, true] {
            let params = CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: faer::sparse::linalg::SupernodalThreshold::FORCE_SUPERNODAL,
                ..Default::default()
            };
            let mut seq = SparseLdlt::analyse_with_params(a.symbolic(), params).unwrap();
            let mut tree = SparseLdlt::analyse_with_params(a.symbolic(), params).unwrap();
            assert!(seq.is_supernodal());
            for shift in [0.0, -4.5] {
                let i_seq = seq.factorize(a.as_ref(), shift, Par::Seq).unwrap();
                let i_tree = pool.install(|| {
                    let i = tree.factorize(a.as_ref(), shift, Par::rayon(2));
                    if split {
                        tree.tree.as_mut().and_then(Option::as_mut).expect("tree plan").parallel_update_work = 0.0;
                        tree.factorize(a.as_ref(), shift, Par::rayon(2))
                    } else {
                        i
                    }
                });
                assert!(tree.is_tree_parallel());
                assert_eq!(i_seq, i_tree.unwrap(), "shift {shift}");
                let scale = seq.l_values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let diff = seq.l_values.iter().zip(&tree.l_values).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
                assert!(diff <= 1e-11 * scale, "split {split}, shift {shift}: factor values differ by {diff:e} (scale {scale:e})");
            }
        }
    }
}
