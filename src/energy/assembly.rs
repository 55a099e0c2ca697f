//! Sparse Hessian pattern, built once per sheet, and parallel conflict-free assembly.
//!
//! The pattern is node-blocked: column (node m, dof c) holds, for each neighbour n of m in
//! sorted order, the rows of n's dofs. Both triangles are stored. Every element knows, for each
//! pair of its local nodes, the slot of one in the other's neighbour list, so scattering a value
//! costs one table lookup.
//!
//! Parallel assembly is owner-computes: the nodes are cut into contiguous ranges
//! (`Partition`), one worker per range; it evaluates every element touching its nodes, in
//! element order, and writes only its own nodes' gradient entries and Hessian columns. Elements
//! straddling two ranges are evaluated twice (a few per cent of them: nodes and elements are
//! numbered row by row), but each worker walks the mesh in order, so the columns it writes stay
//! in cache — colouring the elements instead (no two of a colour sharing a node) swept the whole
//! value array once per colour and left the scatter bound by cache misses. Every entry receives
//! its contributions in increasing element order whatever the cut, so the sums, hence the
//! results, do not depend on the number of ranges or threads.

use std::ops::Range;

use crate::sheet::Sheet;
use crate::vec3::{IDENTITY, Mat3, Vec3, dot, mat_vec};

/// A slice that parallel workers may write at disjoint indices.
pub(crate) struct SyncSlice {
    ptr: *mut f64,
    len: usize,
}
unsafe impl Sync for SyncSlice {}
unsafe impl Send for SyncSlice {}
impl SyncSlice {
    /// Wrap a slice; the caller keeps it alive and unaliased while the wrapper is used.
    pub(crate) fn new(s: &mut [f64]) -> SyncSlice {
        SyncSlice { ptr: s.as_mut_ptr(), len: s.len() }
    }
    /// # Safety
    /// No other thread may access index i concurrently.
    #[inline]
    pub(crate) unsafe fn add(&self, i: usize, v: f64) {
        debug_assert!(i < self.len);
        unsafe { *self.ptr.add(i) += v };
    }
}

/// A contiguous range of nodes whose gradient entries and Hessian columns one worker owns, and
/// every element that touches one of them, in increasing order.
#[derive(Clone, Debug)]
pub struct Partition {
    /// The owned nodes.
    pub nodes: Range<usize>,
    /// Elements with at least one node in `nodes`, increasing.
    pub elements: Vec<u32>,
}

impl Partition {
    /// Whether this partition writes element t's energy: the one owning its first node (each
    /// element has exactly one such partition, and it visits the element).
    #[inline]
    pub fn owns_element(&self, sheet: &Sheet, t: usize) -> bool {
        self.nodes.contains(&sheet.elements[t].nodes[0])
    }
}

/// The node-blocked sparsity pattern of the Hessian in reduced coordinates (both triangles,
/// sorted rows), the per-element scatter slots and the node partitions of parallel assembly.
pub struct HessianPattern {
    /// Matrix dimension (number of reduced dofs).
    pub n: usize,
    /// CSC column pointers.
    pub col_ptr: Vec<usize>,
    /// CSC row indices, sorted within each column.
    pub row_idx: Vec<usize>,
    nbr_start: Vec<usize>,
    /// Row offset within a column of node m of the block of its neighbour in slot s.
    row_offset: Vec<usize>,
    self_slot: Vec<usize>,
    /// Per element: slot of local node a in the neighbour list of local node b, at [a·6 + b].
    element_slots: Vec<[u32; 36]>,
    /// Node ranges and their elements, one per assembly worker.
    pub partitions: Vec<Partition>,
}

impl HessianPattern {
    /// The pattern of `sheet`'s elements, its nodes cut into one range per thread of the
    /// current rayon pool.
    pub fn new(sheet: &Sheet) -> HessianPattern {
        HessianPattern::with_partitions(sheet, rayon::current_num_threads())
    }

    /// The pattern with the nodes cut into `parts` ranges (at least one; fewer where the mesh
    /// is small) of about equal work, counted as element–node incidences. The assembled values
    /// do not depend on `parts`.
    pub fn with_partitions(sheet: &Sheet, parts: usize) -> HessianPattern {
        let nn = sheet.n_nodes();
        let mut nbrs: Vec<Vec<usize>> = (0..nn).map(|i| vec![i]).collect();
        for e in &sheet.elements {
            for &a in &e.nodes {
                for &b in &e.nodes {
                    nbrs[a].push(b);
                }
            }
        }
        for l in nbrs.iter_mut() {
            l.sort_unstable();
            l.dedup();
        }
        let mut nbr_start = Vec::with_capacity(nn + 1);
        let mut row_offset = Vec::new();
        let mut self_slot = Vec::with_capacity(nn);
        let mut col_ptr = vec![0usize];
        let mut row_idx = Vec::new();
        for m in 0..nn {
            nbr_start.push(row_offset.len());
            let mut off = 0;
            let mut rows = Vec::new();
            for &n in &nbrs[m] {
                row_offset.push(off);
                off += sheet.dof_count[n] as usize;
                for r in 0..sheet.dof_count[n] as usize {
                    rows.push(sheet.dof_offset[n] + r);
                }
            }
            self_slot.push(nbrs[m].binary_search(&m).unwrap());
            for _ in 0..sheet.dof_count[m] {
                row_idx.extend_from_slice(&rows);
                col_ptr.push(row_idx.len());
            }
        }
        nbr_start.push(row_offset.len());
        let element_slots = sheet
            .elements
            .iter()
            .map(|e| {
                let mut s = [u32::MAX; 36];
                for (a, &na) in e.nodes.iter().enumerate() {
                    for (b, &nb) in e.nodes.iter().enumerate() {
                        s[a * 6 + b] = nbrs[nb].binary_search(&na).unwrap() as u32;
                    }
                }
                s
            })
            .collect();
        let partitions = node_partitions(sheet, parts);
        HessianPattern { n: sheet.n_dofs, col_ptr, row_idx, nbr_start, row_offset, self_slot, element_slots, partitions }
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// The pattern as an owned faer symbolic matrix.
    pub fn symbolic(&self) -> faer::sparse::SymbolicSparseColMat<usize> {
        faer::sparse::SymbolicSparseColMat::new_checked(self.n, self.n, self.col_ptr.clone(), None, self.row_idx.clone())
    }

    /// The pattern as a borrowed faer symbolic matrix.
    pub fn symbolic_ref(&self) -> faer::sparse::SymbolicSparseColMatRef<'_, usize> {
        faer::sparse::SymbolicSparseColMatRef::new_checked(self.n, self.n, &self.col_ptr, None, &self.row_idx)
    }

    /// A faer matrix with these values (in pattern order).
    pub fn matrix(&self, values: Vec<f64>) -> faer::sparse::SparseColMat<usize, f64> {
        faer::sparse::SparseColMat::new(self.symbolic(), values)
    }

    /// A borrowed faer matrix with these values (in pattern order).
    pub fn matrix_ref<'a>(&'a self, values: &'a [f64]) -> faer::sparse::SparseColMatRef<'a, usize, f64> {
        faer::sparse::SparseColMatRef::new(self.symbolic_ref(), values)
    }

    /// y = A x for the stored symmetric matrix A (both triangles stored).
    pub fn mul_vec(&self, values: &[f64], x: &[f64], y: &mut [f64]) {
        crate::solve::sparse::mul_vec(self.matrix_ref(values), x, y)
    }

    /// Position of the first row of node `row_node`'s block in column (col_node, c).
    #[inline]
    fn position(&self, sheet: &Sheet, col_node: usize, c: usize, slot: usize) -> usize {
        self.col_ptr[sheet.dof_offset[col_node] + c] + self.row_offset[self.nbr_start[col_node] + slot]
    }

    /// Reduce one element's stencil-point gradient and Hessian to its nodes' dofs and add those
    /// of the nodes in `owned` (gradient entries and Hessian columns).
    ///
    /// # Safety
    /// No other thread may touch the dofs or Hessian columns of the nodes in `owned`.
    pub(crate) unsafe fn scatter(
        &self,
        sheet: &Sheet,
        t: usize,
        owned: &Range<usize>,
        grad: &[Vec3; 6],
        hess: Option<&[[Mat3; 6]; 6]>,
        g_out: &SyncSlice,
        h_out: Option<&SyncSlice>,
    ) {
        let e = &sheet.elements[t];
        for (p, pt) in e.points.iter().enumerate() {
            if let Some(pt) = pt {
                let node = e.nodes[pt.local as usize];
                if !owned.contains(&node) {
                    continue;
                }
                for c in 0..sheet.dof_count[node] as usize {
                    unsafe { g_out.add(sheet.dof_offset[node] + c, dot(pt.jac[c], grad[p])) };
                }
            }
        }
        let (Some(hess), Some(h_out)) = (hess, h_out) else { return };
        let slots = &self.element_slots[t];
        // A free node's basis is the identity (`Sheet::new`): between two such points the block
        // is added as it is (the same values the products give: they only add zeros).
        let free = e.points.map(|pt| pt.is_some_and(|pt| pt.jac == IDENTITY));
        for (p, pp) in e.points.iter().enumerate() {
            let Some(pp) = pp else { continue };
            let na = e.nodes[pp.local as usize];
            let ka = sheet.dof_count[na] as usize;
            for (q, qq) in e.points.iter().enumerate() {
                let Some(qq) = qq else { continue };
                let nb = e.nodes[qq.local as usize];
                if !owned.contains(&nb) {
                    continue;
                }
                let kb = sheet.dof_count[nb] as usize;
                let slot = slots[pp.local as usize * 6 + qq.local as usize] as usize;
                if free[p] && free[q] {
                    let h = &hess[p][q];
                    for d in 0..3 {
                        let pos = self.position(sheet, nb, d, slot);
                        for c in 0..3 {
                            unsafe { h_out.add(pos + c, h[c][d]) };
                        }
                    }
                    continue;
                }
                for d in 0..kb {
                    // H_pq J_q[:, d], then J_p[:, c]ᵀ of it.
                    let hj = mat_vec(&hess[p][q], qq.jac[d]);
                    let pos = self.position(sheet, nb, d, slot);
                    for c in 0..ka {
                        unsafe { h_out.add(pos + c, dot(pp.jac[c], hj)) };
                    }
                }
            }
        }
    }

    /// Add a per-node gradient and diagonal Hessian block (tip potential).
    ///
    /// # Safety
    /// No other thread may touch this node's dofs or columns.
    pub(crate) unsafe fn scatter_node(
        &self,
        sheet: &Sheet,
        node: usize,
        grad: Vec3,
        hess: Option<&Mat3>,
        g_out: &SyncSlice,
        h_out: Option<&SyncSlice>,
    ) {
        let k = sheet.dof_count[node] as usize;
        let b = &sheet.basis[node];
        for c in 0..k {
            unsafe { g_out.add(sheet.dof_offset[node] + c, dot(b[c], grad)) };
        }
        if let (Some(h), Some(h_out)) = (hess, h_out) {
            for d in 0..k {
                let hj = mat_vec(h, b[d]);
                let pos = self.position(sheet, node, d, self.self_slot[node]);
                for c in 0..k {
                    unsafe { h_out.add(pos + c, dot(b[c], hj)) };
                }
            }
        }
    }
}

/// Cut the nodes into at most `parts` contiguous ranges of about equal element–node incidence
/// count, each with the elements touching it (see the module documentation).
fn node_partitions(sheet: &Sheet, parts: usize) -> Vec<Partition> {
    let nn = sheet.n_nodes();
    let mut incidence = vec![0usize; nn];
    for e in &sheet.elements {
        for &n in &e.nodes {
            incidence[n] += 1;
        }
    }
    let total: usize = incidence.iter().sum();
    // Ranges below a few hundred nodes would evaluate most of their elements twice.
    let parts = parts.clamp(1, (nn / 256).max(1));
    let mut cuts = vec![0usize];
    let mut acc = 0usize;
    for (n, &c) in incidence.iter().enumerate() {
        acc += c;
        if cuts.len() < parts && acc * parts >= total * cuts.len() {
            cuts.push(n + 1);
        }
    }
    cuts.push(nn);
    cuts.dedup();
    let mut partitions: Vec<Partition> = cuts.windows(2).map(|w| Partition { nodes: w[0]..w[1], elements: Vec::new() }).collect();
    let owner = |n: usize| cuts.partition_point(|&c| c <= n) - 1;
    let mut touched = Vec::with_capacity(6);
    for (t, e) in sheet.elements.iter().enumerate() {
        touched.clear();
        touched.extend(e.nodes.iter().map(|&n| owner(n)));
        touched.sort_unstable();
        touched.dedup();
        for &k in &touched {
            partitions[k].elements.push(t as u32);
        }
    }
    partitions
}
