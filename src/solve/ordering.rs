//! Fill-reducing elimination orders for the sparse LDLᵀ factorisations of the Hessian
//! (docs/model.md §5, "Linear algebra"): METIS's nested dissection of the Hessian's node graph. On the graded
//! ridge meshes it leaves 15–23% less fill than faer's AMD and factorises 1.2–2.3× faster at
//! 1.4 × 10⁴ … 10⁵ nodes (BENCHMARKS.md, "Nested dissection by METIS"); Newton, the normal modes
//! and the load paths all factorise in this order.

use super::ldlt::{LdltError, SparseLdlt};
use crate::energy::Model;

/// The symbolic analysis of `model`'s Hessian pattern in the [`nested_dissection`] order (faer's
/// AMD where METIS cannot order the graph): what every factorisation of the Hessian starts from.
pub fn analyse(model: &Model) -> Result<SparseLdlt, LdltError> {
    SparseLdlt::analyse_ordered(model.pattern().symbolic_ref(), nested_dissection(model).as_deref())
}

/// Serialises the calls into METIS (see [`nested_dissection`]).
static METIS_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// A nested-dissection elimination order of the reduced dofs by METIS (`METIS_NodeND`, multilevel
/// vertex separators; Karypis & Kumar, SIAM J. Sci. Comput. 20 (1998) 359) on the Hessian's node
/// graph, each node weighted by its dof count; each node's dofs stay together. None when METIS
/// cannot order it (a graph too large for its 32-bit indices, or a METIS error such as running
/// out of memory): the caller falls back to AMD.
pub fn nested_dissection(model: &Model) -> Option<Vec<usize>> {
    let sheet = &model.sheet();
    let p = &model.pattern();
    let nn = sheet.n_nodes();
    let mut node_of = vec![0usize; sheet.n_dofs];
    for i in 0..nn {
        for c in 0..sheet.dof_count[i] as usize {
            node_of[sheet.dof_offset[i] + c] = i;
        }
    }
    // The graph's vertices are the nodes that carry dofs (a node fixed by its mirror planes has no
    // column), numbered consecutively.
    let active: Vec<usize> = (0..nn).filter(|&i| sheet.dof_count[i] > 0).collect();
    if active.is_empty() {
        return Some(Vec::new());
    }
    let mut index = vec![usize::MAX; nn];
    for (k, &i) in active.iter().enumerate() {
        index[i] = k;
    }
    let mut xadj: Vec<metis_sys::idx_t> = Vec::with_capacity(active.len() + 1);
    let mut adjncy: Vec<metis_sys::idx_t> = Vec::new();
    let mut weight: Vec<metis_sys::idx_t> = Vec::with_capacity(active.len());
    xadj.push(0);
    let mut row = Vec::new();
    for &i in &active {
        let j = sheet.dof_offset[i];
        row.clear();
        row.extend(p.row_idx[p.col_ptr[j]..p.col_ptr[j + 1]].iter().map(|&r| node_of[r]).filter(|&m| m != i).map(|m| index[m]));
        row.sort_unstable();
        row.dedup();
        adjncy.extend(row.iter().map(|&k| k as metis_sys::idx_t));
        xadj.push(metis_sys::idx_t::try_from(adjncy.len()).ok()?);
        weight.push(sheet.dof_count[i] as metis_sys::idx_t);
    }
    let mut n = metis_sys::idx_t::try_from(active.len()).ok()?;
    let (mut perm, mut iperm) = (vec![0 as metis_sys::idx_t; active.len()], vec![0 as metis_sys::idx_t; active.len()]);
    // METIS draws its random numbers from one process-wide generator (GKlib's), seeded afresh at
    // each call: two calls at once would interleave it and give orders that depend on timing
    // (seen as two concurrent tests reaching minima that differ in the last bits). One call at a
    // time keeps every order a function of the graph alone.
    let _serial = METIS_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    // SAFETY: xadj/adjncy form a valid symmetric CSR graph of n vertices (the Hessian's pattern is
    // symmetric), weight has n entries, perm/iperm n entries; METIS only reads the inputs and
    // writes the two outputs. Null options = METIS's defaults (fixed seed).
    let status = unsafe {
        metis_sys::METIS_NodeND(
            &mut n,
            xadj.as_mut_ptr(),
            adjncy.as_mut_ptr(),
            weight.as_mut_ptr(),
            std::ptr::null_mut(),
            perm.as_mut_ptr(),
            iperm.as_mut_ptr(),
        )
    };
    if status != metis_sys::rstatus_et_METIS_OK {
        return None;
    }
    Some(
        perm.iter()
            .flat_map(|&k| {
                let i = active[k as usize];
                (0..sheet.dof_count[i] as usize).map(move |c| sheet.dof_offset[i] + c)
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::{analyse, nested_dissection};
    use crate::config::RidgeConfig;
    use crate::solve::ldlt::SparseLdlt;

    #[test]
    fn the_nested_dissection_is_a_node_blocked_permutation_with_less_fill_than_amd() {
        let ridge = RidgeConfig { lambda: 1e-4, resolution: 2, ..Default::default() }.build().unwrap();
        let model = &ridge.model;
        let order = nested_dissection(model).expect("METIS orders a small graph");
        let n = model.n_dofs();
        let mut seen = vec![false; n];
        for &k in &order {
            assert!(!seen[k], "dof {k} twice");
            seen[k] = true;
        }
        assert_eq!(order.len(), n);
        // Each node's dofs come together, in their own order.
        let sheet = model.sheet();
        let mut at = 0;
        while at < n {
            let node =
                (0..sheet.n_nodes()).find(|&i| sheet.dof_count[i] > 0 && sheet.dof_offset[i] == order[at]).expect("a node's first dof");
            for c in 0..sheet.dof_count[node] as usize {
                assert_eq!(order[at + c], sheet.dof_offset[node] + c);
            }
            at += sheet.dof_count[node] as usize;
        }
        // Deterministic (METIS's fixed seed), and worth having: less fill than faer's AMD.
        assert_eq!(Some(order), nested_dissection(model));
        let nd = analyse(model).unwrap().factor_nnz();
        let amd = SparseLdlt::analyse(model.pattern().symbolic_ref()).unwrap().factor_nnz();
        assert!(nd < amd, "nested dissection fill {nd} against AMD {amd}");
    }
}
