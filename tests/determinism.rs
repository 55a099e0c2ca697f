//! Determinism (issue 9 item 6): the same computation gives the same bits, run after run, and
//! agrees to rounding across thread counts.
//!
//! Sources removed: hash-map iteration order (the order of a node's mirror planes, hence its
//! constraint basis, came from a `HashMap` in `Sheet::new`) and rayon reductions whose split tree
//! depends on work stealing (energy sums in `Model::energies` / assembly). Energy sums now use
//! fixed chunks added in index order (`ridgesim::parallel::sum_chunks`), so they do not depend
//! on the thread count either.

use ridgesim::config::{Ridge, RidgeConfig};
use ridgesim::energy::HessianKind;
use ridgesim::parallel::with_threads;
use ridgesim::solve::SolveSettings;
use ridgesim::solve::ldlt::SparseLdlt;
use ridgesim::solve::newton::minimize;

fn ridge(resolution: u32) -> Ridge {
    RidgeConfig { lambda: 1e-3, resolution, ..Default::default() }.build().unwrap()
}

/// A relaxed state and everything that should be reproducible about it.
struct Run {
    q: Vec<f64>,
    energies: [f64; 4],
    gradient_norm: f64,
    history: Vec<[f64; 4]>,
    iterations: usize,
}

/// Build the ridge and relax it from `rest_guess` with `threads` threads (assembly and faer).
fn relax(threads: usize, resolution: u32) -> Run {
    with_threads(threads, || {
        let ridge = ridge(resolution);
        let settings = SolveSettings { threads, ..Default::default() };
        let m = minimize(&ridge.model, &ridge.rest_guess(), &settings, &Default::default()).unwrap();
        assert!(m.stable, "not a certified minimum");
        let e = m.energies;
        Run {
            q: m.q,
            energies: [e.bending, e.stretching, e.potential, e.total],
            gradient_norm: m.gradient_norm,
            history: m.history.iter().map(|r| [r.energy, r.gradient_norm, r.step, r.shift]).collect(),
            iterations: m.iterations,
        }
    })
    .unwrap()
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn relax_is_bit_identical_run_after_run_on_one_thread() {
    let a = relax(1, 2);
    let b = relax(1, 2);
    assert_eq!(a.iterations, b.iterations);
    assert_eq!(bits(&a.energies), bits(&b.energies), "energies {:?} vs {:?}", a.energies, b.energies);
    assert_eq!(a.gradient_norm.to_bits(), b.gradient_norm.to_bits(), "{} vs {}", a.gradient_norm, b.gradient_norm);
    assert_eq!(a.history.len(), b.history.len());
    for (k, (x, y)) in a.history.iter().zip(&b.history).enumerate() {
        assert_eq!(bits(x), bits(y), "iteration {k}: {x:?} vs {y:?}");
    }
    assert_eq!(bits(&a.q), bits(&b.q), "coordinates differ");
}

#[test]
fn relax_agrees_across_thread_counts() {
    let a = relax(1, 2);
    let b = relax(2, 2);
    let c = relax(2, 2);
    // Two threads: also reproducible bit for bit.
    assert_eq!(bits(&b.energies), bits(&c.energies));
    assert_eq!(bits(&b.q), bits(&c.q));
    // One vs two threads: the same to rounding.
    for k in 0..4 {
        let (x, y) = (a.energies[k], b.energies[k]);
        assert!((x - y).abs() <= 1e-12 * a.energies[3].abs(), "energy term {k}: {x:e} vs {y:e}");
    }
    let scale = a.q.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let diff = a.q.iter().zip(&b.q).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(diff <= 1e-12 * scale, "coordinates differ by {diff:e} (scale {scale:e})");
}

#[test]
fn assembly_is_bit_identical_across_calls_and_thread_counts() {
    let ridge = ridge(2);
    let model = &ridge.model;
    // A generic state: the rest guess plus a deterministic wiggle.
    let q: Vec<f64> = ridge.rest_guess().iter().enumerate().map(|(i, v)| v + 1e-3 * ((i as f64 + 1.0) * 0.618034).sin()).collect();
    let assemble = |threads: usize| {
        with_threads(threads, || {
            let e = model.energies(&q);
            let mut g1 = vec![0.0; model.n_dofs()];
            let eg = model.energy_gradient(&q, &mut g1);
            let mut g2 = vec![0.0; model.n_dofs()];
            let mut h = vec![0.0; model.pattern().nnz()];
            let egh = model.energy_gradient_hessian(&q, &mut g2, &mut h, HessianKind::Exact);
            let mut hp = vec![0.0; model.pattern().nnz()];
            model.energy_gradient_hessian(&q, &mut g2, &mut hp, HessianKind::Projected);
            let es = [e, eg, egh].map(|e| [e.bending, e.stretching, e.potential, e.total]);
            (es, g1, g2, h, hp)
        })
        .unwrap()
    };
    let reference = assemble(1);
    // The energy-only and the assembling paths add the element energies in the same order.
    assert_eq!(bits(&reference.0[0]), bits(&reference.0[1]));
    assert_eq!(bits(&reference.0[0]), bits(&reference.0[2]));
    for threads in [1, 2, 1, 2, 3] {
        let other = assemble(threads);
        for k in 0..3 {
            assert_eq!(bits(&reference.0[k]), bits(&other.0[k]), "{threads} threads: energies");
        }
        assert_eq!(bits(&reference.1), bits(&other.1), "{threads} threads: gradient");
        assert_eq!(bits(&reference.2), bits(&other.2), "{threads} threads: gradient (Hessian pass)");
        assert_eq!(bits(&reference.3), bits(&other.3), "{threads} threads: exact Hessian");
        assert_eq!(bits(&reference.4), bits(&other.4), "{threads} threads: projected Hessian");
    }
}

/// Assembly is owner-computes over node ranges (one per thread of the pool that builds the
/// model; energy/assembly.rs): every entry must receive its contributions in element order
/// whatever the cut, so models cut into 1, 2, 3 and 5 ranges assemble the same bits, each at
/// its own thread count and all on one thread.
#[test]
fn assembly_does_not_depend_on_the_node_partition() {
    let assemble = |model: &ridgesim::energy::Model, q: &[f64]| {
        let mut g = vec![0.0; model.n_dofs()];
        let eg = model.energy_gradient(q, &mut g);
        let mut g2 = vec![0.0; model.n_dofs()];
        let mut h = vec![0.0; model.pattern().nnz()];
        let egh = model.energy_gradient_hessian(q, &mut g2, &mut h, HessianKind::Exact);
        let mut hp = vec![0.0; model.pattern().nnz()];
        model.energy_gradient_hessian(q, &mut g2, &mut hp, HessianKind::Projected);
        ([eg.total, eg.bending, egh.total, egh.stretching], g, g2, h, hp)
    };
    let mut reference = None;
    for parts in [1, 2, 3, 5] {
        let ridge = with_threads(parts, || ridge(2)).unwrap();
        let model = &ridge.model;
        assert_eq!(model.pattern().partitions.len(), parts, "node ranges");
        // Every element is visited by each range holding one of its nodes, and only there.
        for (t, e) in model.sheet().elements.iter().enumerate() {
            for part in &model.pattern().partitions {
                let touches = e.nodes.iter().any(|n| part.nodes.contains(n));
                assert_eq!(part.elements.binary_search(&(t as u32)).is_ok(), touches, "element {t}, range {:?}", part.nodes);
            }
        }
        let q: Vec<f64> = ridge.rest_guess().iter().enumerate().map(|(i, v)| v + 1e-3 * ((i as f64 + 1.0) * 0.618034).sin()).collect();
        let own = with_threads(parts, || assemble(model, &q)).unwrap();
        let single = with_threads(1, || assemble(model, &q)).unwrap();
        let reference = reference.get_or_insert_with(|| own.clone());
        for other in [&own, &single] {
            assert_eq!(bits(&reference.0), bits(&other.0), "{parts} ranges: energies");
            assert_eq!(bits(&reference.1), bits(&other.1), "{parts} ranges: gradient");
            assert_eq!(bits(&reference.2), bits(&other.2), "{parts} ranges: gradient (Hessian pass)");
            assert_eq!(bits(&reference.3), bits(&other.3), "{parts} ranges: exact Hessian");
            assert_eq!(bits(&reference.4), bits(&other.4), "{parts} ranges: projected Hessian");
        }
    }
}

#[test]
fn sheet_construction_is_bit_identical() {
    // Mirror-plane order once came from a HashMap: the constraint bases of corner nodes
    // differed in the last bits between two builds in one process.
    let a = ridge(1);
    let b = ridge(1);
    assert_eq!(a.model.sheet().node_planes, b.model.sheet().node_planes);
    let flat = |r: &Ridge| -> Vec<u64> { r.model.sheet().basis.iter().flatten().flatten().map(|v| v.to_bits()).collect() };
    assert_eq!(flat(&a), flat(&b));
    let x0 = |r: &Ridge| -> Vec<u64> { r.model.sheet().x0.iter().flatten().map(|v| v.to_bits()).collect() };
    assert_eq!(x0(&a), x0(&b));
}

/// faer's sparse LDLᵀ with `Par::rayon(2)`: reproducible at a fixed thread count, and how it
/// compares with `Par::Seq` (printed; the relax test above bounds the effect).
#[test]
fn ldlt_is_reproducible_at_a_fixed_thread_count() {
    let ridge = ridge(4);
    let model = &ridge.model;
    let q = ridge.rest_guess();
    let mut g = vec![0.0; model.n_dofs()];
    let mut h = vec![0.0; model.pattern().nnz()];
    model.energy_gradient_hessian(&q, &mut g, &mut h, HessianKind::Projected);
    let solve = |par: faer::Par| {
        let mut ldlt = SparseLdlt::analyse(model.pattern().symbolic_ref()).unwrap();
        ldlt.factorize(model.pattern().matrix_ref(&h), 1e-8, par).unwrap();
        let mut x = g.clone();
        ldlt.solve_in_place(&mut x, par);
        x
    };
    let seq = with_threads(2, || solve(faer::Par::Seq)).unwrap();
    let par = with_threads(2, || solve(faer::Par::rayon(2))).unwrap();
    for _ in 0..3 {
        assert_eq!(bits(&seq), bits(&with_threads(2, || solve(faer::Par::Seq)).unwrap()));
        assert_eq!(bits(&par), bits(&with_threads(2, || solve(faer::Par::rayon(2))).unwrap()));
    }
    let scale = seq.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let diff = seq.iter().zip(&par).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    eprintln!("LDLᵀ solve, Par::Seq vs Par::rayon(2): max difference {diff:e} (scale {scale:e}), bit-identical: {}", diff == 0.0);
    assert!(diff <= 1e-8 * scale, "Seq vs rayon(2): {diff:e}");
}
