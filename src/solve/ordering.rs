//! Fill-reducing elimination orders for the sparse LDLᵀ factorisations of the Hessian
//! (docs/model.md §5, §8): a geometric nested dissection of the mesh, a third faster than AMD at
//! 10⁵ nodes with the same fill. Used by the normal modes; Newton may use it too.

use crate::energy::Model;

/// A nested-dissection elimination order of the reduced dofs from the mesh geometry: split the
/// nodes at the median of their material coordinate along the longer extent, the nodes of the
/// second half coupled to the first (in the Hessian's node graph) are the separator, eliminated
/// last; recurse on both halves down to 96 nodes. Each node's dofs stay together.
pub fn nested_dissection(model: &Model) -> Vec<usize> {
    let sheet = &model.sheet();
    let p = &model.pattern();
    let nn = sheet.n_nodes();
    let mut node_of = vec![0usize; sheet.n_dofs];
    for i in 0..nn {
        for c in 0..sheet.dof_count[i] as usize {
            node_of[sheet.dof_offset[i] + c] = i;
        }
    }
    let mut adjacency: Vec<Vec<usize>> = vec![Vec::new(); nn];
    for (i, a) in adjacency.iter_mut().enumerate() {
        if sheet.dof_count[i] == 0 {
            continue;
        }
        let j = sheet.dof_offset[i];
        a.extend(p.row_idx[p.col_ptr[j]..p.col_ptr[j + 1]].iter().map(|&r| node_of[r]).filter(|&m| m != i));
        a.sort_unstable();
        a.dedup();
    }
    fn dissect(nodes: &mut [usize], xy: &[[f64; 2]], adjacency: &[Vec<usize>], mark: &mut [u32], tag: &mut u32, out: &mut Vec<usize>) {
        if nodes.len() <= 96 {
            out.extend_from_slice(nodes);
            return;
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for &i in nodes.iter() {
            for d in 0..2 {
                lo[d] = lo[d].min(xy[i][d]);
                hi[d] = hi[d].max(xy[i][d]);
            }
        }
        let axis = if hi[0] - lo[0] >= hi[1] - lo[1] { 0 } else { 1 };
        nodes.sort_unstable_by(|&a, &b| xy[a][axis].total_cmp(&xy[b][axis]).then(a.cmp(&b)));
        let half = nodes.len() / 2;
        *tag += 1;
        let left_tag = *tag;
        for &i in &nodes[..half] {
            mark[i] = left_tag;
        }
        let (mut right, mut separator) = (Vec::new(), Vec::new());
        for &i in &nodes[half..] {
            if adjacency[i].iter().any(|&j| mark[j] == left_tag) { separator.push(i) } else { right.push(i) }
        }
        let mut left = nodes[..half].to_vec();
        dissect(&mut left, xy, adjacency, mark, tag, out);
        dissect(&mut right, xy, adjacency, mark, tag, out);
        out.extend_from_slice(&separator);
    }
    let mut nodes: Vec<usize> = (0..nn).collect();
    let mut order_nodes = Vec::with_capacity(nn);
    let (mut mark, mut tag) = (vec![0u32; nn], 0u32);
    dissect(&mut nodes, &sheet.mesh.material, &adjacency, &mut mark, &mut tag, &mut order_nodes);
    order_nodes.iter().flat_map(|&i| (0..sheet.dof_count[i] as usize).map(move |c| sheet.dof_offset[i] + c)).collect()
}
