//! Tree-parallel supernodal LDLᵀ on faer's symbolic analysis (docs/model.md §5, "Linear algebra").
//!
//! faer's numeric supernodal LDLᵀ and its solves walk the supernodes one after another and put
//! the threads only into each supernode's dense kernels; on the meshes here those kernels are
//! small, and on two cores `Par::rayon(2)` gains nothing in the factorisation and loses 1.5× in a
//! block solve (BENCHMARKS.md). Supernodes in disjoint subtrees of the elimination tree do not
//! touch each other, so this module runs whole subtrees on different threads:
//!
//! * factorisation, **left-looking** (as faer's own): supernode s gathers its columns of A, subtracts
//!   the updates L_d D_d L_dᵀ of every descendant d whose pattern meets s's columns, factorises its
//!   dense diagonal block LDLᵀ (faer's dense kernel, no pivoting) and solves its off-diagonal rows.
//!   s writes only its own storage and reads only finished descendants, so once the children's
//!   subtrees are done s may run — no locks, and the result does not depend on the schedule;
//! * forward solve, **pulling**: x_s −= Σ_d L_d[rows of s] x_d, then the unit-lower solve of s's block
//!   (again writes only s's rows), bottom-up;
//! * backward solve: x_s ← L_sᵀ⁻¹ (D_s⁻¹ x_s − L_s,botᵀ x[pattern of s]), top-down.
//!
//! The factor is stored in faer's layout (each supernode a dense column-major block, the unit-lower
//! L of its diagonal block with D on the diagonal), so inertia reading and faer's own solve work on
//! it unchanged. Subtrees below a work cutoff run sequentially in postorder; each supernode above
//! it (the heavy top of the tree) splits its updates among the threads by column ranges and puts
//! the threads into its dense kernels. Used only with more than one thread
//! ([`crate::solve::ldlt::SparseLdlt`] keeps faer's kernels on one).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::{LdltParams, LdltRegularization, cholesky_in_place, cholesky_in_place_scratch};
use faer::linalg::matmul::matmul;
use faer::linalg::triangular_solve::{solve_unit_lower_triangular_in_place, solve_unit_upper_triangular_in_place};
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::sparse::linalg::cholesky::supernodal::SymbolicSupernodalCholesky;
use faer::{Accum, MatMut, MatRef, Par, Spec};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

/// A raw pointer to the factor values shared by the subtree tasks. Every supernode's block is
/// written by exactly one task and read by others only after that task finished (rayon's scope
/// orders them), so the accesses never overlap.
#[derive(Clone, Copy)]
struct SharedValues(*mut f64);
unsafe impl Send for SharedValues {}
unsafe impl Sync for SharedValues {}

/// Work buffers of one task: the update products and their row positions, the dense kernel's
/// stack.
struct Scratch {
    w: Vec<f64>,
    t: Vec<f64>,
    rows: Vec<usize>,
    mem: MemBuffer,
}

/// The schedule and maps of the tree-parallel factorisation, built once per symbolic analysis.
pub(crate) struct TreePlan {
    n: usize,
    begin: Vec<usize>,
    pattern_ptr: Vec<usize>,
    pattern_len: Vec<usize>,
    rows: Vec<usize>,
    value_ptr: Vec<usize>,
    /// Descendants d updating s (d's pattern meets s's columns), ascending: `updaters[updater_ptr[s]..]`.
    updater_ptr: Vec<usize>,
    updaters: Vec<usize>,
    children_ptr: Vec<usize>,
    children: Vec<usize>,
    roots: Vec<usize>,
    /// A postorder of the supernodal tree (children before parents) and each supernode's place in
    /// it: s's subtree is `postorder[place[s] + 1 - size[s]..=place[s]]`.
    postorder: Vec<usize>,
    place: Vec<usize>,
    size: Vec<usize>,
    /// Estimated flops of s's subtree.
    subtree_work: Vec<f64>,
    /// Flops of the updates s receives from its descendants.
    update_work: Vec<f64>,
    /// Update flops above which a supernode's updates are split among the threads by columns
    /// ([`PARALLEL_UPDATE_WORK`]; the unit test lowers it to 0 to run that path on small matrices).
    pub(crate) parallel_update_work: f64,
    /// Lower-triangle entries of the permuted A per supernode: (offset in the supernode's block,
    /// index in the compact values of A), `entries[entry_ptr[s]..entry_ptr[s + 1]]`.
    entry_ptr: Vec<usize>,
    entries: Vec<(usize, usize)>,
    /// Original index of permuted unknown i (`fwd`) and its inverse.
    fwd: Vec<usize>,
    inv: Vec<usize>,
    max_w: usize,
    max_t: usize,
    max_rows: usize,
    max_ncols: usize,
    /// Buffers of finished tasks, handed to the next ones (after the first factorisation and
    /// solve with a given number of right-hand sides, tasks reuse them).
    scratch: Mutex<Vec<Scratch>>,
}

impl std::fmt::Debug for TreePlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TreePlan").field("n", &self.n).field("supernodes", &(self.begin.len() - 1)).finish()
    }
}

/// Update flops above which a supernode's updates are split among the threads by columns.
const PARALLEL_UPDATE_WORK: f64 = 2e7;

/// dst ← (or +=) alpha·lhs·rhs on the lower trapezoid of dst (r × m, r ≥ m: the entries (i, j)
/// with i ≥ j) only; the strict upper triangle of its top m × m block is left as it was. The
/// update a descendant sends to a supernode is needed only there (the block's diagonal part is
/// symmetric), and computing the top square in full would be a third of the update flops on the
/// ridge meshes (BENCHMARKS.md, "Updates on the lower trapezoid only").
fn lower_trapezoid_product(dst: MatMut<'_, f64>, accum: Accum, lhs: MatRef<'_, f64>, rhs: MatRef<'_, f64>, alpha: f64, par: Par) {
    use faer::linalg::matmul::triangular::{BlockStructure, matmul as triangular_matmul};
    let m = dst.ncols();
    let (top, bottom) = dst.split_at_row_mut(m);
    let (lhs_top, lhs_bottom) = lhs.split_at_row(m);
    triangular_matmul(
        top,
        BlockStructure::TriangularLower,
        accum,
        lhs_top,
        BlockStructure::Rectangular,
        rhs,
        BlockStructure::Rectangular,
        alpha,
        par,
    );
    if bottom.nrows() > 0 {
        matmul(bottom, accum, lhs_bottom, rhs, alpha, par);
    }
}

/// Floating-point operations of one supernode of c columns with p rows below its diagonal
/// block: c³/3 for the dense block, p·c² for the rows below it, p²·c for the update it sends.
pub(crate) fn supernode_flops(c: usize, p: usize) -> f64 {
    let (c, p) = (c as f64, p as f64);
    c * c * c / 3.0 + c * c * p + c * p * p
}

/// Why the numeric factorisation stopped: a zero pivot at this permuted index.
pub(crate) struct ZeroPivot(pub usize);

/// Why [`TreePlan::factorize`] stopped before the end.
pub(crate) enum Stopped {
    /// A zero or non-finite pivot at this permuted index.
    ZeroPivot(usize),
    /// A negative pivot, with `stop_at_negative` (the matrix is not positive definite; the
    /// factor is incomplete).
    Negative,
}

fn dense_params() -> Spec<LdltParams, f64> {
    Default::default()
}

impl TreePlan {
    /// The plan for faer's supernodal structure `sym` with the fill-reducing permutation
    /// (`(fwd, inv)`: `fwd[i]` = original index of permuted unknown i, `inv` its inverse; None =
    /// identity), for the compact pattern (`col_ptr`, `row_idx`, both triangles) of A. None when
    /// the structure is not as expected (a supernode's parent not after it, an entry of A outside
    /// the symbolic pattern); then faer's own kernels are used.
    pub(crate) fn new(
        sym: &SymbolicSupernodalCholesky<usize>,
        perm: Option<(&[usize], &[usize])>,
        col_ptr: &[usize],
        row_idx: &[usize],
    ) -> Option<TreePlan> {
        let n = sym.nrows();
        let ns = sym.n_supernodes();
        let begin: Vec<usize> = sym.supernode_begin().iter().copied().chain(std::iter::once(n)).take(ns + 1).collect();
        if begin.len() != ns + 1 || begin[ns] != n {
            return None;
        }
        let pattern_ptr = sym.col_ptr_for_row_idx().to_vec();
        let pattern_len = sym.nnz_per_super().to_vec();
        let rows = sym.row_idx().to_vec();
        let value_ptr = sym.col_ptr_for_val().to_vec();
        let mut super_of = vec![0usize; n];
        for s in 0..ns {
            super_of[begin[s]..begin[s + 1]].fill(s);
        }
        let pattern = |s: usize| &rows[pattern_ptr[s]..pattern_ptr[s] + pattern_len[s]];
        // Elimination tree of the supernodes: the parent holds the first row below the block.
        let mut parent = vec![usize::MAX; ns];
        for s in 0..ns {
            if let Some(&r) = pattern(s).first() {
                parent[s] = super_of[r];
                if parent[s] <= s {
                    return None;
                }
            }
        }
        let mut size = vec![1usize; ns];
        for s in 0..ns {
            if parent[s] != usize::MAX {
                size[parent[s]] += size[s];
            }
        }
        let mut children_ptr = vec![0usize; ns + 1];
        for s in 0..ns {
            if parent[s] != usize::MAX {
                children_ptr[parent[s] + 1] += 1;
            }
        }
        for s in 0..ns {
            children_ptr[s + 1] += children_ptr[s];
        }
        let mut children = vec![0usize; children_ptr[ns]];
        let mut fill = children_ptr.clone();
        let mut roots = Vec::new();
        for s in 0..ns {
            match parent[s] {
                usize::MAX => roots.push(s),
                p => {
                    children[fill[p]] = s;
                    fill[p] += 1;
                }
            }
        }
        // faer's supernodes are in a topological order (parent after child) but not always a
        // postorder: number them by a depth-first walk so that every subtree is contiguous.
        let mut postorder = Vec::with_capacity(ns);
        let mut stack: Vec<(usize, usize)> = roots.iter().rev().map(|&r| (r, 0)).collect();
        while let Some((s, next)) = stack.pop() {
            let kids = &children[children_ptr[s]..children_ptr[s + 1]];
            if next < kids.len() {
                stack.push((s, next + 1));
                stack.push((kids[next], 0));
            } else {
                postorder.push(s);
            }
        }
        let mut place = vec![0usize; ns];
        for (k, &s) in postorder.iter().enumerate() {
            place[s] = k;
        }
        // Updates: d updates every supernode its pattern meets.
        let mut updater_count = vec![0usize; ns + 1];
        let mut update_work = vec![0.0f64; ns];
        let mut targets: Vec<(usize, usize)> = Vec::new();
        let (mut max_w, mut max_t) = (0, 0);
        for d in 0..ns {
            let pat = pattern(d);
            let d_ncols = begin[d + 1] - begin[d];
            let mut p = 0;
            while p < pat.len() {
                let s = super_of[pat[p]];
                let mid = pat[p..].partition_point(|&r| r < begin[s + 1]);
                let r = pat.len() - p;
                max_w = max_w.max(d_ncols * mid);
                max_t = max_t.max(r * mid);
                targets.push((s, d));
                updater_count[s + 1] += 1;
                update_work[s] += 2.0 * (r * mid * d_ncols) as f64;
                p += mid;
            }
        }
        for s in 0..ns {
            updater_count[s + 1] += updater_count[s];
        }
        let updater_ptr = updater_count;
        let mut updaters = vec![0usize; targets.len()];
        let mut fill = updater_ptr.clone();
        for &(s, d) in &targets {
            updaters[fill[s]] = d;
            fill[s] += 1;
        }
        // Work estimates: the dense factorisation of the block, its off-diagonal solve and the
        // updates it sends to its ancestors.
        let mut subtree_work = vec![0.0f64; ns];
        for s in 0..ns {
            subtree_work[s] += supernode_flops(begin[s + 1] - begin[s], pattern_len[s]);
            if parent[s] != usize::MAX {
                let w = subtree_work[s];
                subtree_work[parent[s]] += w;
            }
        }
        // A's lower triangle, permuted, placed in the blocks.
        let (fwd, inv): (Vec<usize>, Vec<usize>) = match perm {
            Some((f, i)) => (f.to_vec(), i.to_vec()),
            None => ((0..n).collect(), (0..n).collect()),
        };
        // Two passes (count, then place) so that the entries are built in place, without a
        // second copy at the peak (16 bytes per lower entry of A: 0.4 GB at 3×10⁵ nodes).
        let lower = |j: usize| (col_ptr[j]..col_ptr[j + 1]).filter(move |&k| row_idx[k] >= j);
        let mut entry_ptr = vec![0usize; ns + 1];
        for j in 0..n {
            for k in lower(j) {
                entry_ptr[super_of[inv[row_idx[k]].min(inv[j])] + 1] += 1;
            }
        }
        for s in 0..ns {
            entry_ptr[s + 1] += entry_ptr[s];
        }
        let mut entries = vec![(0usize, 0usize); entry_ptr[ns]];
        let mut fill = entry_ptr.clone();
        for j in 0..n {
            for k in lower(j) {
                let i = row_idx[k];
                let (pi, pj) = (inv[i].max(inv[j]), inv[i].min(inv[j]));
                let s = super_of[pj];
                let nrows = begin[s + 1] - begin[s] + pattern_len[s];
                let local_row = if pi < begin[s + 1] {
                    pi - begin[s]
                } else {
                    let pos = pattern(s).binary_search(&pi).ok()?;
                    begin[s + 1] - begin[s] + pos
                };
                entries[fill[s]] = ((pj - begin[s]) * nrows + local_row, k);
                fill[s] += 1;
            }
        }
        let max_rows = (0..ns).map(|s| pattern_len[s]).max().unwrap_or(0);
        let max_ncols = (0..ns).map(|s| begin[s + 1] - begin[s]).max().unwrap_or(0);
        let plan = TreePlan {
            n,
            begin,
            pattern_ptr,
            pattern_len,
            rows,
            value_ptr,
            updater_ptr,
            updaters,
            children_ptr,
            children,
            roots,
            postorder,
            place,
            size,
            subtree_work,
            update_work,
            parallel_update_work: PARALLEL_UPDATE_WORK,
            entry_ptr,
            entries,
            fwd,
            inv,
            max_w,
            max_t,
            max_rows,
            max_ncols,
            scratch: Mutex::new(Vec::new()),
        };
        Some(plan)
    }

    /// Scratch length a solve with `rhs` right-hand sides needs.
    fn solve_width(&self, rhs: usize) -> usize {
        self.max_ncols.max(self.max_rows) * rhs.max(1)
    }

    /// A finished task's buffers, large enough for `rhs` right-hand sides, or new ones.
    fn take_scratch(&self, rhs: usize) -> Scratch {
        let spare = self.scratch.lock().unwrap_or_else(|e| e.into_inner()).pop();
        match spare {
            Some(s) if s.t.len() >= self.solve_width(rhs) => s,
            _ => self.new_scratch(rhs),
        }
    }

    fn give_back(&self, scratch: Scratch) {
        self.scratch.lock().unwrap_or_else(|e| e.into_inner()).push(scratch);
    }

    fn new_scratch(&self, rhs: usize) -> Scratch {
        let req = cholesky_in_place_scratch::<f64>(self.max_ncols, Par::Seq, dense_params());
        let width = self.solve_width(rhs);
        Scratch {
            w: vec![0.0; self.max_w],
            t: vec![0.0; self.max_t.max(width)],
            rows: vec![0; self.max_rows + self.max_ncols],
            mem: MemBuffer::new(req),
        }
    }

    fn pattern(&self, s: usize) -> &[usize] {
        &self.rows[self.pattern_ptr[s]..self.pattern_ptr[s] + self.pattern_len[s]]
    }

    /// Run `task(s, par)` on every supernode, each after all of its descendants (`upward`) or
    /// after its ancestors (not `upward`), on the current rayon pool. Subtrees lighter than the
    /// cutoff run sequentially on one thread with `Par::Seq`; the heavier supernodes above them
    /// get `par`.
    fn schedule<F>(&self, par: Par, upward: bool, rhs: usize, task: &F)
    where
        F: Fn(usize, Par, &mut Scratch) + Sync,
    {
        let total: f64 = self.roots.iter().map(|&r| self.subtree_work[r]).sum();
        let cutoff = total / (8 * par.degree().max(1)) as f64;
        rayon::scope(|scope| {
            for &r in &self.roots {
                scope.spawn(move |_| self.subtree(r, cutoff, par, upward, rhs, task));
            }
        });
    }

    fn subtree<F>(&self, s: usize, cutoff: f64, par: Par, upward: bool, rhs: usize, task: &F)
    where
        F: Fn(usize, Par, &mut Scratch) + Sync,
    {
        if self.subtree_work[s] <= cutoff {
            let mut scratch = self.take_scratch(rhs);
            let subtree = &self.postorder[self.place[s] + 1 - self.size[s]..=self.place[s]];
            if upward {
                subtree.iter().for_each(|&t| task(t, Par::Seq, &mut scratch));
            } else {
                subtree.iter().rev().for_each(|&t| task(t, Par::Seq, &mut scratch));
            }
            self.give_back(scratch);
            return;
        }
        let kids = &self.children[self.children_ptr[s]..self.children_ptr[s + 1]];
        let run_kids = || {
            rayon::scope(|scope| {
                for &c in kids {
                    scope.spawn(move |_| self.subtree(c, cutoff, par, upward, rhs, task));
                }
            })
        };
        let own = || {
            let mut scratch = self.take_scratch(rhs);
            task(s, par, &mut scratch);
            self.give_back(scratch);
        };
        if upward {
            run_kids();
            own();
        } else {
            own();
            run_kids();
        }
    }

    /// Numeric LDLᵀ of the permuted A (its compact `values`, both triangles stored, only the
    /// lower read) into `l_values` (faer's supernodal layout). With `stop_at_negative` the
    /// factorisation stops at the first supernode with a negative pivot (a shift search needs to
    /// know only whether A is positive definite; on the meshes here the first negative pivots lie
    /// in subtrees holding 0.1–2.5% of the work, BENCHMARKS.md).
    pub(crate) fn factorize(&self, values: &[f64], l_values: &mut [f64], par: Par, stop_at_negative: bool) -> Result<(), Stopped> {
        let shared = SharedValues(l_values.as_mut_ptr());
        let failed: Mutex<Option<usize>> = Mutex::new(None);
        let negative = AtomicBool::new(false);
        let task = |s: usize, par: Par, scratch: &mut Scratch| {
            if negative.load(Ordering::Relaxed) || failed.lock().map(|f| f.is_some()).unwrap_or(true) {
                return;
            }
            // SAFETY: see `SharedValues`: s's block is written only here, its descendants' blocks
            // were finished before this task started and are only read.
            match unsafe { self.factor_supernode(shared, values, s, par, scratch) } {
                Err(ZeroPivot(i)) => {
                    let mut f = failed.lock().unwrap_or_else(|e| e.into_inner());
                    *f = Some(f.map_or(i, |j: usize| j.min(i)));
                }
                // SAFETY: s's block was just finished by this task.
                Ok(()) if stop_at_negative && unsafe { self.has_negative_pivot(shared, s) } => negative.store(true, Ordering::Relaxed),
                Ok(()) => {}
            }
        };
        self.schedule(par, true, 1, &task);
        match failed.into_inner().unwrap_or_else(|e| e.into_inner()) {
            Some(i) => Err(Stopped::ZeroPivot(i)),
            None if negative.into_inner() => Err(Stopped::Negative),
            None => Ok(()),
        }
    }

    /// Whether supernode s's finished block has a negative pivot (D on its diagonal).
    ///
    /// # Safety
    /// s's block is finished and no one writes it.
    unsafe fn has_negative_pivot(&self, l: SharedValues, s: usize) -> bool {
        let nc = self.begin[s + 1] - self.begin[s];
        let nr = nc + self.pattern(s).len();
        // SAFETY: the caller's contract.
        let ls = unsafe { std::slice::from_raw_parts(l.0.add(self.value_ptr[s]) as *const f64, self.value_ptr[s + 1] - self.value_ptr[s]) };
        (0..nc).any(|j| ls[j * nr + j] < 0.0)
    }

    /// # Safety
    /// s's block may be accessed by no one else, and every descendant's block must be finished.
    unsafe fn factor_supernode(&self, l: SharedValues, values: &[f64], s: usize, par: Par, sc: &mut Scratch) -> Result<(), ZeroPivot> {
        let (s0, s1) = (self.begin[s], self.begin[s + 1]);
        let nc = s1 - s0;
        let pat = self.pattern(s);
        let nr = nc + pat.len();
        let block_len = self.value_ptr[s + 1] - self.value_ptr[s];
        // SAFETY: the caller's contract.
        let ls = unsafe { std::slice::from_raw_parts_mut(l.0.add(self.value_ptr[s]), block_len) };
        ls.fill(0.0);
        for &(dest, src) in &self.entries[self.entry_ptr[s]..self.entry_ptr[s + 1]] {
            ls[dest] += values[src];
        }
        let threads = par.degree();
        if threads > 1 && self.update_work[s] > self.parallel_update_work {
            // A heavy supernode at the top of the tree: its updates are split by columns among
            // the threads (disjoint column ranges of the block, so no two write the same entry).
            let bounds = self.column_split(s, threads);
            let mut parts: Vec<(usize, usize, &mut [f64])> = Vec::with_capacity(threads);
            let mut rest = &mut ls[..];
            for w in bounds.windows(2) {
                let (part, tail) = rest.split_at_mut((w[1] - w[0]) * nr);
                parts.push((w[0], w[1], part));
                rest = tail;
            }
            use rayon::prelude::*;
            parts.into_par_iter().for_each(|(lo, hi, cols)| {
                let mut scratch = self.take_scratch(1);
                // SAFETY: the caller's contract; `cols` is this range's own columns.
                unsafe { self.apply_updates(l, s, lo, hi, cols, &mut scratch, Par::Seq) };
                self.give_back(scratch);
            });
        } else {
            // SAFETY: the caller's contract.
            unsafe { self.apply_updates(l, s, 0, nc, &mut ls[..], sc, par) };
        }
        let mut block = MatMut::from_column_major_slice_mut(ls, nr, nc);
        let (mut top, mut bot) = block.rb_mut().split_at_row_mut(nc);
        cholesky_in_place(top.rb_mut(), LdltRegularization::default(), par, MemStack::new(&mut sc.mem), dense_params())
            .map_err(|faer::linalg::cholesky::ldlt::factor::LdltError::ZeroPivot { index }| ZeroPivot(index + s0))?;
        // faer's layout has zeros above the diagonal block's diagonal, whatever the dense kernel
        // left there.
        for j in 0..nc {
            for i in 0..j {
                top[(i, j)] = 0.0;
            }
        }
        solve_unit_lower_triangular_in_place(top.rb(), bot.rb_mut().transpose_mut(), par);
        for j in 0..nc {
            let d = 1.0 / top[(j, j)];
            for i in 0..pat.len() {
                bot[(i, j)] *= d;
            }
        }
        Ok(())
    }

    /// Subtract from columns `lo..hi` of s's block (`cols`, column-major, the block's row count
    /// per column) the updates L_d D_d L_dᵀ of every descendant d that updates s.
    ///
    /// # Safety
    /// `cols` is accessed by no one else; every descendant's block is finished.
    #[allow(clippy::too_many_arguments)]
    unsafe fn apply_updates(&self, l: SharedValues, s: usize, lo: usize, hi: usize, cols: &mut [f64], sc: &mut Scratch, par: Par) {
        let (s0, s1) = (self.begin[s], self.begin[s + 1]);
        let nc = s1 - s0;
        let pat = self.pattern(s);
        let nr = nc + pat.len();
        let ls = cols;
        for &d in &self.updaters[self.updater_ptr[s]..self.updater_ptr[s + 1]] {
            let (d0, d1) = (self.begin[d], self.begin[d + 1]);
            let dnc = d1 - d0;
            let dpat = self.pattern(d);
            let dnr = dnc + dpat.len();
            // SAFETY: d is a finished descendant, only read.
            let ld =
                unsafe { std::slice::from_raw_parts(l.0.add(self.value_ptr[d]) as *const f64, self.value_ptr[d + 1] - self.value_ptr[d]) };
            let ld = MatRef::from_column_major_slice(ld, dnr, dnc);
            // d's rows in s's columns lo..hi: dpat[p0..p0 + mid].
            let p0 = dpat.partition_point(|&r| r < s0 + lo);
            let mid = dpat[p0..].partition_point(|&r| r < s0 + hi);
            if mid == 0 {
                continue;
            }
            let r = dpat.len() - p0;
            let ld_below = ld.subrows(dnc + p0, r);
            let ld_mid = ld.subrows(dnc + p0, mid);
            // Wᵀ = L_mid D_d (mid × dnc, laid out as L_mid), T = L_below W (r × mid).
            let mut wt = MatMut::from_column_major_slice_mut(&mut sc.w[..dnc * mid], mid, dnc);
            for k in 0..dnc {
                let dk = ld[(k, k)];
                for (wi, li) in wt.rb_mut().col_mut(k).iter_mut().zip(ld_mid.col(k).iter()) {
                    *wi = li * dk;
                }
            }
            let kernel_par = if r * mid * dnc > 1 << 20 { par } else { Par::Seq };
            // Rows of d's pattern below s's block are in s's pattern (both sorted): merge.
            let mut q = 0;
            for ii in 0..r {
                let row = dpat[p0 + ii];
                sc.rows[ii] = if row < s1 {
                    row - s0
                } else {
                    while pat[q] < row {
                        q += 1;
                    }
                    nc + q
                };
            }
            let rows_contiguous = sc.rows[r - 1] - sc.rows[0] == r - 1;
            let cols_contiguous = dpat[p0 + mid - 1] - dpat[p0] == mid - 1;
            if rows_contiguous && cols_contiguous {
                // The update is a dense submatrix of s's block (often, at the top of the tree):
                // accumulate into it directly, on its lower trapezoid only (the top of the
                // update lies on s's diagonal block, whose lower triangle alone is read).
                let mut dest =
                    MatMut::from_column_major_slice_mut(&mut ls[..], nr, hi - lo).submatrix_mut(sc.rows[0], dpat[p0] - s0 - lo, r, mid);
                lower_trapezoid_product(dest.rb_mut(), Accum::Add, ld_below, wt.rb().transpose(), -1.0, kernel_par);
                continue;
            }
            let mut t = MatMut::from_column_major_slice_mut(&mut sc.t[..r * mid], r, mid);
            lower_trapezoid_product(t.rb_mut(), Accum::Replace, ld_below, wt.rb().transpose(), 1.0, kernel_par);
            for jj in 0..mid {
                let col = (dpat[p0 + jj] - s0 - lo) * nr;
                let tcol = &sc.t[jj * r..(jj + 1) * r];
                if rows_contiguous {
                    let start = col + sc.rows[jj];
                    for (x, v) in ls[start..start + r - jj].iter_mut().zip(&tcol[jj..]) {
                        *x -= v;
                    }
                } else {
                    for ii in jj..r {
                        ls[col + sc.rows[ii]] -= tcol[ii];
                    }
                }
            }
        }
    }

    /// Column boundaries 0 = b₀ < … < b_k = ncols splitting s's block into `parts` ranges of about
    /// equal update work (column c of the lower trapezoid has nrows − c entries).
    fn column_split(&self, s: usize, parts: usize) -> Vec<usize> {
        let nc = self.begin[s + 1] - self.begin[s];
        let nr = nc + self.pattern_len[s];
        let total: f64 = (0..nc).map(|c| (nr - c) as f64).sum();
        let mut bounds = vec![0];
        let mut acc = 0.0;
        for c in 0..nc {
            acc += (nr - c) as f64;
            if acc >= total * bounds.len() as f64 / parts as f64 && bounds.len() < parts && c + 1 < nc {
                bounds.push(c + 1);
            }
        }
        bounds.push(nc);
        bounds
    }

    /// Solve A X = B in place (`rhs` n × k, original order) with the factor in `l_values`.
    /// `permuted` is an n × k work buffer (column-major).
    pub(crate) fn solve(&self, l_values: &[f64], mut rhs: MatMut<'_, f64>, permuted: &mut [f64], par: Par) {
        let (n, k) = (self.n, rhs.ncols());
        let x = &mut permuted[..n * k];
        for j in 0..k {
            let col = &mut x[j * n..(j + 1) * n];
            for (i, c) in col.iter_mut().enumerate() {
                *c = rhs[(self.fwd[i], j)];
            }
        }
        let shared = SharedValues(x.as_mut_ptr());
        let forward = |s: usize, par: Par, sc: &mut Scratch| unsafe { self.forward_supernode(l_values, shared, k, s, par, sc) };
        self.schedule(par, true, k, &forward);
        let backward = |s: usize, par: Par, sc: &mut Scratch| unsafe { self.backward_supernode(l_values, shared, k, s, par, sc) };
        self.schedule(par, false, k, &backward);
        for j in 0..k {
            for i in 0..n {
                rhs[(i, j)] = x[j * n + self.inv[i]];
            }
        }
    }

    /// x_s −= Σ_d L_d[rows of s] x_d, then x_s ← L_s,top⁻¹ x_s.
    ///
    /// # Safety
    /// Rows of s in `x` are accessed by no one else; the descendants' rows are finished.
    unsafe fn forward_supernode(&self, l_values: &[f64], x: SharedValues, k: usize, s: usize, par: Par, sc: &mut Scratch) {
        let n = self.n;
        let (s0, s1) = (self.begin[s], self.begin[s + 1]);
        let nc = s1 - s0;
        let nr = nc + self.pattern_len[s];
        for &d in &self.updaters[self.updater_ptr[s]..self.updater_ptr[s + 1]] {
            let (d0, d1) = (self.begin[d], self.begin[d + 1]);
            let dnc = d1 - d0;
            let dpat = self.pattern(d);
            let ld = MatRef::from_column_major_slice(&l_values[self.value_ptr[d]..self.value_ptr[d + 1]], dnc + dpat.len(), dnc);
            let p0 = dpat.partition_point(|&r| r < s0);
            let mid = dpat[p0..].partition_point(|&r| r < s1);
            let ld_mid = ld.subrows(dnc + p0, mid);
            // SAFETY: the descendant's rows are finished and only read (column stride n).
            let xd = unsafe { MatRef::from_raw_parts(x.0.add(d0) as *const f64, dnc, k, 1, n as isize) };
            let mut t = MatMut::from_column_major_slice_mut(&mut sc.t[..mid * k], mid, k);
            matmul(t.rb_mut(), Accum::Replace, ld_mid, xd, 1.0, Par::Seq);
            for j in 0..k {
                for (ii, &ti) in t.rb().col(j).iter().enumerate() {
                    // SAFETY: row dpat[p0 + ii] is in s's block, owned by this task.
                    unsafe { *x.0.add(j * n + dpat[p0 + ii]) -= ti };
                }
            }
        }
        let ls = MatRef::from_column_major_slice(&l_values[self.value_ptr[s]..self.value_ptr[s + 1]], nr, nc);
        // SAFETY: s's rows, owned by this task; the column stride is n.
        let xs = unsafe { MatMut::from_raw_parts_mut(x.0.add(s0), nc, k, 1, n as isize) };
        solve_unit_lower_triangular_in_place(ls.subrows(0, nc), xs, par);
    }

    /// x_s ← L_s,topᵀ⁻¹ (D_s⁻¹ x_s − L_s,botᵀ x[pattern of s]).
    ///
    /// # Safety
    /// Rows of s in `x` are accessed by no one else; the ancestors' rows are finished.
    unsafe fn backward_supernode(&self, l_values: &[f64], x: SharedValues, k: usize, s: usize, par: Par, sc: &mut Scratch) {
        let n = self.n;
        let (s0, s1) = (self.begin[s], self.begin[s + 1]);
        let nc = s1 - s0;
        let pat = self.pattern(s);
        let nr = nc + pat.len();
        let ls = MatRef::from_column_major_slice(&l_values[self.value_ptr[s]..self.value_ptr[s + 1]], nr, nc);
        // SAFETY: s's rows, owned by this task.
        let mut xs = unsafe { MatMut::from_raw_parts_mut(x.0.add(s0), nc, k, 1, n as isize) };
        for j in 0..k {
            for i in 0..nc {
                xs[(i, j)] /= ls[(i, i)];
            }
        }
        if !pat.is_empty() {
            let mut g = MatMut::from_column_major_slice_mut(&mut sc.t[..pat.len() * k], pat.len(), k);
            for j in 0..k {
                for (ii, &row) in pat.iter().enumerate() {
                    // SAFETY: an ancestor's row, finished and only read.
                    g[(ii, j)] = unsafe { *x.0.add(j * n + row) };
                }
            }
            matmul(xs.rb_mut(), Accum::Add, ls.subrows(nc, pat.len()).transpose(), g.rb(), -1.0, par);
        }
        solve_unit_upper_triangular_in_place(ls.subrows(0, nc).transpose(), xs, par);
    }
}
