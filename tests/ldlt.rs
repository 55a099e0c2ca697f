//! Tests for the sparse symmetric LDLᵀ wrapper: inertia against dense eigenvalues,
//! solve residuals, reuse of one symbolic analysis, both faer variants, error paths.

use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::cholesky::CholeskySymbolicParams;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Mat, Par, Side};
use ridgesim::solve::ldlt::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::collections::BTreeMap;

// ---------------------------------------------------------------------------------------
// per-thread allocation counter (to check that refactorization does not allocate)

struct CountingAlloc;

thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn bump() {
    let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
}

unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAlloc = CountingAlloc;

fn allocs_on_this_thread() -> usize {
    ALLOCS.with(|c| c.get())
}

// ---------------------------------------------------------------------------------------
// helpers

/// splitmix64: small deterministic PRNG.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

/// Strictly-lower edge list (i > j) of a symmetric pattern; the diagonal is implicit.
struct Pattern {
    n: usize,
    edges: Vec<(usize, usize)>,
}

/// nx × ny grid (5-point, optionally 9-point stencil) plus `extra` random long-range edges.
fn grid_pattern(nx: usize, ny: usize, nine_point: bool, extra: usize, rng: &mut Rng) -> Pattern {
    let n = nx * ny;
    let id = |x: usize, y: usize| x + nx * y;
    let mut set = std::collections::BTreeSet::new();
    let mut add = |a: usize, b: usize| {
        if a != b {
            set.insert((a.max(b), a.min(b)));
        }
    };
    for y in 0..ny {
        for x in 0..nx {
            if x + 1 < nx {
                add(id(x, y), id(x + 1, y));
            }
            if y + 1 < ny {
                add(id(x, y), id(x, y + 1));
            }
            if nine_point && x + 1 < nx && y + 1 < ny {
                add(id(x, y), id(x + 1, y + 1));
                add(id(x + 1, y), id(x, y + 1));
            }
        }
    }
    for _ in 0..extra {
        let a = rng.below(n);
        let b = rng.below(n);
        add(a, b);
    }
    Pattern { n, edges: set.into_iter().collect() }
}

/// Full (dense) pattern of size n.
fn dense_pattern(n: usize) -> Pattern {
    let mut edges = Vec::new();
    for j in 0..n {
        for i in j + 1..n {
            edges.push((i, j));
        }
    }
    Pattern { n, edges }
}

/// CSC storage with BOTH triangles, sorted row indices, diagonal in every column.
#[derive(Clone)]
struct Csc {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    val: Vec<f64>,
}

impl Csc {
    fn build(p: &Pattern, diag: &[f64], off: &[f64]) -> Csc {
        assert_eq!(diag.len(), p.n);
        assert_eq!(off.len(), p.edges.len());
        // key (col, row) -> column-major sorted iteration
        let mut map = BTreeMap::new();
        for (j, &d) in diag.iter().enumerate() {
            map.insert((j, j), d);
        }
        for (&(i, j), &v) in p.edges.iter().zip(off) {
            map.insert((j, i), v);
            map.insert((i, j), v);
        }
        let mut col_ptr = vec![0usize; p.n + 1];
        let mut row_idx = Vec::with_capacity(map.len());
        let mut val = Vec::with_capacity(map.len());
        for (&(j, i), &v) in &map {
            col_ptr[j + 1] += 1;
            row_idx.push(i);
            val.push(v);
        }
        for j in 0..p.n {
            col_ptr[j + 1] += col_ptr[j];
        }
        Csc { n: p.n, col_ptr, row_idx, val }
    }

    fn sym(&self) -> SymbolicSparseColMatRef<'_, usize> {
        SymbolicSparseColMatRef::new_checked(self.n, self.n, &self.col_ptr, None, &self.row_idx)
    }

    fn mat(&self) -> SparseColMatRef<'_, usize, f64> {
        SparseColMatRef::new(self.sym(), &self.val)
    }

    fn dense(&self) -> Mat<f64> {
        let mut m = Mat::<f64>::zeros(self.n, self.n);
        for j in 0..self.n {
            for k in self.col_ptr[j]..self.col_ptr[j + 1] {
                m[(self.row_idx[k], j)] = self.val[k];
            }
        }
        m
    }

    /// y = (A + shift I) x using the full stored pattern.
    fn matvec(&self, x: &[f64], shift: f64) -> Vec<f64> {
        let mut y: Vec<f64> = x.iter().map(|xi| shift * xi).collect();
        for (j, &xj) in x.iter().enumerate() {
            for k in self.col_ptr[j]..self.col_ptr[j + 1] {
                y[self.row_idx[k]] += self.val[k] * xj;
            }
        }
        y
    }
}

/// Diagonally dominant SPD values on a pattern: negative-ish random off-diagonals.
fn spd_values(p: &Pattern, rng: &mut Rng) -> Csc {
    let off: Vec<f64> = p.edges.iter().map(|_| rng.range(-1.0, 0.3)).collect();
    let mut diag: Vec<f64> = (0..p.n).map(|_| rng.range(0.1, 1.0)).collect();
    for (&(i, j), &v) in p.edges.iter().zip(&off) {
        diag[i] += v.abs();
        diag[j] += v.abs();
    }
    Csc::build(p, &diag, &off)
}

/// Random symmetric values (generally indefinite).
fn random_values(p: &Pattern, rng: &mut Rng) -> Csc {
    let off: Vec<f64> = p.edges.iter().map(|_| rng.range(-1.0, 1.0)).collect();
    let diag: Vec<f64> = (0..p.n).map(|_| rng.range(-2.0, 2.0)).collect();
    Csc::build(p, &diag, &off)
}

fn sorted_eigenvalues(a: &Csc) -> Vec<f64> {
    let mut ev = a.dense().self_adjoint_eigenvalues(Side::Lower).unwrap();
    ev.sort_by(|x, y| x.partial_cmp(y).unwrap());
    ev
}

/// Shifts σ placed in the middle of eigenvalue gaps, with the exact inertia of A + σI.
/// Includes a shift making A + σI SPD and one making it negative definite.
fn gap_shifts(ev: &[f64]) -> Vec<(f64, Inertia)> {
    let n = ev.len();
    let mut out = vec![
        (-ev[0] + 0.5, Inertia { negative: 0, zero: 0, positive: n }),
        (-ev[n - 1] - 0.5, Inertia { negative: n, zero: 0, positive: 0 }),
    ];
    if n >= 2 {
        let mut ks: Vec<usize> = [0, n / 4, n / 2, (3 * n) / 4, n - 2].into_iter().map(|k| k.min(n - 2)).collect();
        ks.sort_unstable();
        ks.dedup();
        for k in ks {
            // A + σI has eigenvalues λ_i + σ; σ = -(λ_k + λ_{k+1})/2 puts 0 in the gap,
            // so exactly k+1 eigenvalues are negative.
            let sigma = -0.5 * (ev[k] + ev[k + 1]);
            out.push((sigma, Inertia { negative: k + 1, zero: 0, positive: n - k - 1 }));
        }
    }
    out
}

fn rel_residual(a: &Csc, shift: f64, x: &[f64], b: &[f64]) -> f64 {
    let ax = a.matvec(x, shift);
    let num: f64 = ax.iter().zip(b).map(|(p, q)| (p - q).powi(2)).sum::<f64>().sqrt();
    let den: f64 = b.iter().map(|q| q * q).sum::<f64>().sqrt();
    num / den
}

fn random_rhs(n: usize, rng: &mut Rng) -> Vec<f64> {
    (0..n).map(|_| rng.range(-1.0, 1.0)).collect()
}

fn min_abs_shifted_eig(ev: &[f64], shift: f64) -> f64 {
    ev.iter().map(|l| (l + shift).abs()).fold(f64::INFINITY, f64::min)
}

fn max_abs_shifted_eig(ev: &[f64], shift: f64) -> f64 {
    ev.iter().map(|l| (l + shift).abs()).fold(0.0, f64::max)
}

#[derive(Clone, Copy, Debug)]
enum Variant {
    Auto,
    Simplicial,
    Supernodal,
}

const VARIANTS: [Variant; 3] = [Variant::Auto, Variant::Simplicial, Variant::Supernodal];

fn analyse(a: &Csc, v: Variant) -> SparseLdlt {
    let threshold = match v {
        Variant::Auto => SupernodalThreshold::AUTO,
        Variant::Simplicial => SupernodalThreshold::FORCE_SIMPLICIAL,
        Variant::Supernodal => SupernodalThreshold::FORCE_SUPERNODAL,
    };
    let params = CholeskySymbolicParams { supernodal_flop_ratio_threshold: threshold, ..Default::default() };
    let ldlt = SparseLdlt::analyse_with_params(a.sym(), params).expect("analyse");
    match v {
        Variant::Simplicial => assert!(!ldlt.is_supernodal()),
        // faer compares flops/nnz(L) > threshold, so a 1×1 (zero-flop) problem stays simplicial.
        Variant::Supernodal => assert!(ldlt.is_supernodal() || a.n <= 1, "n = {}", a.n),
        Variant::Auto => eprintln!("auto variant for n={}: supernodal={}", a.n, ldlt.is_supernodal()),
    }
    assert_eq!(ldlt.n(), a.n);
    ldlt
}

/// Check inertia (exact) and residual (when well conditioned) for all gap shifts.
fn check_against_dense(ldlt: &mut SparseLdlt, a: &Csc, rng: &mut Rng, par: Par, what: &str) -> (f64, f64, f64) {
    let ev = sorted_eigenvalues(a);
    let mut worst_res = (0.0f64, 0.0f64, 0.0f64);
    for (shift, expected) in gap_shifts(&ev) {
        let inertia = ldlt.factorize(a.mat(), shift, par).unwrap_or_else(|e| panic!("{what}: factorize(shift={shift}) failed: {e}"));
        assert_eq!(inertia, expected, "{what}: inertia for shift {shift}");
        let cond = max_abs_shifted_eig(&ev, shift) / min_abs_shifted_eig(&ev, shift);
        let b = random_rhs(a.n, rng);
        let mut x = b.clone();
        ldlt.solve_in_place(&mut x, par);
        let res = rel_residual(a, shift, &x, &b);
        // For SPD / moderately conditioned systems require 1e-10; the LDLᵀ without pivoting of
        // an ill-conditioned indefinite matrix is only checked loosely.
        let tol = if expected.negative == 0 || cond < 1e4 { 1e-10 } else { 1e-6 };
        assert!(res < tol, "{what}: residual {res:e} (cond {cond:e}, shift {shift}, {expected:?})");
        if expected.negative == 0 || cond < 1e4 {
            worst_res.0 = worst_res.0.max(res);
        }
        worst_res.1 = worst_res.1.max(res);
        worst_res.2 = worst_res.2.max(cond);
    }
    worst_res
}

// ---------------------------------------------------------------------------------------
// inertia vs dense eigenvalues, sizes 5, 50, 400

fn dense_comparison(nx: usize, ny: usize, nine: bool, extra: usize, seed: u64) {
    let mut rng = Rng(seed);
    let p = grid_pattern(nx, ny, nine, extra, &mut rng);
    for v in VARIANTS {
        let mut rng = Rng(seed ^ 0xABCD);
        let spd = spd_values(&p, &mut rng);
        let indef = random_values(&p, &mut rng);
        let mut ldlt = analyse(&spd, v);
        let what = format!("n={} {v:?}", p.n);

        // SPD, no shift: all positive.
        let inertia = ldlt.factorize(spd.mat(), 0.0, Par::Seq).unwrap();
        assert_eq!(inertia, Inertia { negative: 0, zero: 0, positive: p.n }, "{what}");
        assert!(inertia.is_positive_definite());

        // Same analysis reused across value sets and shifts; one thread (faer's kernels) and
        // two (the tree-parallel factorisation and solves where supernodal).
        for par in [Par::Seq, Par::rayon(2)] {
            let r1 = check_against_dense(&mut ldlt, &spd, &mut rng, par, &format!("{what} {par:?} spd"));
            let r2 = check_against_dense(&mut ldlt, &indef, &mut rng, par, &format!("{what} {par:?} indef"));
            eprintln!(
                "{what} {par:?}: worst residual (cond<1e4 / all / max cond) spd {:.1e} {:.1e} {:.1e}, \
                 indef {:.1e} {:.1e} {:.1e}",
                r1.0, r1.1, r1.2, r2.0, r2.1, r2.2
            );
        }
    }
}

#[test]
fn inertia_matches_dense_n5() {
    dense_comparison(5, 1, false, 2, 1);
    dense_comparison(1, 5, true, 3, 2);
}

#[test]
fn inertia_matches_dense_n50() {
    dense_comparison(5, 10, false, 5, 3);
    dense_comparison(10, 5, true, 10, 4);
}

#[test]
fn inertia_matches_dense_n400() {
    dense_comparison(20, 20, false, 20, 5);
    dense_comparison(20, 20, true, 0, 6);
}

#[test]
fn dense_pattern_multi_column_supernodes() {
    // A full pattern is one supernode: exercises reading D from the diagonal of a
    // multi-column dense block (k > 0) in the supernodal variant.
    for n in [1usize, 2, 5, 40] {
        let p = dense_pattern(n);
        for v in VARIANTS {
            let mut rng = Rng(100 + n as u64);
            let a = random_values(&p, &mut rng);
            let mut ldlt = analyse(&a, v);
            check_against_dense(&mut ldlt, &a, &mut rng, Par::Seq, &format!("dense n={n} {v:?}"));
        }
    }
}

// ---------------------------------------------------------------------------------------
// reuse: one analysis, many value sets and shifts (the Newton-loop pattern)

#[test]
fn reuse_many_refactorizations() {
    let mut rng = Rng(77);
    let p = grid_pattern(10, 10, true, 15, &mut rng);
    for v in VARIANTS {
        let first = spd_values(&p, &mut rng);
        let mut ldlt = analyse(&first, v);
        for it in 0..12 {
            let a = if it % 2 == 0 { spd_values(&p, &mut rng) } else { random_values(&p, &mut rng) };
            let ev = sorted_eigenvalues(&a);
            // A handful of shifts per value set, including the Newton-like "increase shift
            // until positive definite" sequence.
            let mut shift = -ev[0] - 1.0;
            for _ in 0..4 {
                let expected_neg = ev.iter().filter(|&&l| l + shift < 0.0).count();
                let margin = min_abs_shifted_eig(&ev, shift);
                let inertia = ldlt.factorize(a.mat(), shift, Par::Seq).unwrap();
                if margin > 1e-8 {
                    assert_eq!(inertia.negative, expected_neg, "{v:?} it={it} shift={shift}");
                    assert_eq!(inertia.positive, p.n - expected_neg);
                }
                let cond = max_abs_shifted_eig(&ev, shift) / margin;
                let b = random_rhs(p.n, &mut rng);
                let mut x = b.clone();
                ldlt.solve_in_place(&mut x, Par::Seq);
                let res = rel_residual(&a, shift, &x, &b);
                if cond < 1e4 {
                    assert!(res < 1e-10, "{v:?} it={it} shift={shift} res={res:e}");
                }
                shift += 0.75;
            }
        }
    }
}

#[test]
fn solve_uses_last_factorization() {
    // Factorize twice with different shifts; the solve must correspond to the second.
    let mut rng = Rng(9);
    let p = grid_pattern(8, 8, false, 4, &mut rng);
    let a = spd_values(&p, &mut rng);
    for v in VARIANTS {
        let mut ldlt = analyse(&a, v);
        ldlt.factorize(a.mat(), 10.0, Par::Seq).unwrap();
        ldlt.factorize(a.mat(), 0.5, Par::Seq).unwrap();
        let b = random_rhs(p.n, &mut rng);
        let mut x = b.clone();
        ldlt.solve_in_place(&mut x, Par::Seq);
        assert!(rel_residual(&a, 0.5, &x, &b) < 1e-12);
        assert!(rel_residual(&a, 10.0, &x, &b) > 1e-3);
    }
}

// ---------------------------------------------------------------------------------------
// size 3000: no dense eigenvalues; known spectrum of the constant-coefficient Laplacian,
// residuals, and agreement of the variants.

/// Eigenvalues of the 5-point Dirichlet Laplacian on an nx × ny grid (unit spacing).
fn laplacian_eigenvalues(nx: usize, ny: usize) -> Vec<f64> {
    let pi = std::f64::consts::PI;
    let mut ev = Vec::with_capacity(nx * ny);
    for i in 1..=nx {
        for j in 1..=ny {
            ev.push(4.0 - 2.0 * (pi * i as f64 / (nx + 1) as f64).cos() - 2.0 * (pi * j as f64 / (ny + 1) as f64).cos());
        }
    }
    ev.sort_by(|a, b| a.partial_cmp(b).unwrap());
    ev
}

#[test]
fn large_laplacian_known_inertia_n3000() {
    let (nx, ny) = (50, 60);
    let mut rng = Rng(3000);
    let p = grid_pattern(nx, ny, false, 0, &mut rng);
    let n = p.n;
    assert_eq!(n, 3000);
    let lap = Csc::build(&p, &vec![4.0; n], &vec![-1.0; p.edges.len()]);
    let ev = laplacian_eigenvalues(nx, ny);
    for v in VARIANTS {
        let mut ldlt = analyse(&lap, v);
        for par in [Par::Seq, Par::rayon(2)] {
            // SPD.
            let inertia = ldlt.factorize(lap.mat(), 0.0, par).unwrap();
            assert_eq!(inertia.positive, n);
            let b = random_rhs(n, &mut rng);
            let mut x = b.clone();
            ldlt.solve_in_place(&mut x, par);
            let res = rel_residual(&lap, 0.0, &x, &b);
            assert!(res < 1e-10, "{v:?} spd res {res:e}");
            // Indefinite shifts in clear gaps of the known spectrum.
            for k in [10usize, 300, 1500, 2900] {
                let (lo, hi) = (ev[k], ev[k + 1]);
                if hi - lo < 1e-9 {
                    continue;
                }
                let shift = -0.5 * (lo + hi);
                let inertia = ldlt.factorize(lap.mat(), shift, par).unwrap();
                assert_eq!(inertia, Inertia { negative: k + 1, zero: 0, positive: n - k - 1 }, "{v:?} {par:?} k={k}");
                let b = random_rhs(n, &mut rng);
                let mut x = b.clone();
                ldlt.solve_in_place(&mut x, par);
                let res = rel_residual(&lap, shift, &x, &b);
                let cond = max_abs_shifted_eig(&ev, shift) / min_abs_shifted_eig(&ev, shift);
                eprintln!("n=3000 {v:?} {par:?} k={k} cond {cond:.1e} res {res:.1e}");
                let tol = if cond < 1e4 { 1e-10 } else { 1e-8 };
                assert!(res < tol, "{v:?} k={k} res {res:e} cond {cond:e}");
            }
        }
    }
}

#[test]
fn large_random_n3000_variants_agree() {
    let mut rng = Rng(31337);
    let p = grid_pattern(50, 60, true, 100, &mut rng);
    let spd = spd_values(&p, &mut rng);
    let indef = random_values(&p, &mut rng);
    let mut solvers: Vec<SparseLdlt> = VARIANTS.iter().map(|&v| analyse(&spd, v)).collect();
    for (a, shifts) in [(&spd, vec![0.0, 1.0]), (&indef, vec![0.0, 1.5, -1.5, 4.0])] {
        for shift in shifts {
            let mut inertias = Vec::new();
            for (ldlt, v) in solvers.iter_mut().zip(VARIANTS) {
                match ldlt.factorize(a.mat(), shift, Par::rayon(0)) {
                    Ok(inertia) => {
                        assert_eq!(inertia.negative + inertia.zero + inertia.positive, p.n);
                        inertias.push(inertia);
                        let b = random_rhs(p.n, &mut rng);
                        let mut x = b.clone();
                        ldlt.solve_in_place(&mut x, Par::Seq);
                        let res = rel_residual(a, shift, &x, &b);
                        eprintln!("n=3000 random {v:?} shift {shift}: {inertia:?} res {res:.1e}");
                        if inertia.negative == 0 {
                            assert!(res < 1e-10, "{v:?} shift {shift} res {res:e}");
                        } else {
                            // conditioning unknown here (no dense eigenvalues at n = 3000)
                            assert!(res < 1e-8, "{v:?} shift {shift} res {res:e}");
                        }
                    }
                    Err(e) => panic!("{v:?} shift {shift}: {e}"),
                }
            }
            assert!(inertias.windows(2).all(|w| w[0] == w[1]), "{inertias:?}");
        }
    }
    // The SPD-dominant matrix must come out positive definite.
    let inertia = solvers[0].factorize(spd.mat(), 0.0, Par::Seq).unwrap();
    assert!(inertia.is_positive_definite());
}

// ---------------------------------------------------------------------------------------
// details of the contract

#[test]
fn refactorize_and_solve_do_not_allocate() {
    let mut rng = Rng(4242);
    let p = grid_pattern(30, 30, true, 20, &mut rng);
    let a = spd_values(&p, &mut rng);
    let b = random_values(&p, &mut rng);
    let rhs = random_rhs(p.n, &mut rng);
    for v in VARIANTS {
        let mut ldlt = analyse(&a, v);
        let mut x = rhs.clone();
        // warm-up (lets any lazily initialised thread-local state inside faer settle)
        ldlt.factorize(a.mat(), 0.0, Par::Seq).unwrap();
        ldlt.solve_in_place(&mut x, Par::Seq);
        let before = allocs_on_this_thread();
        for (m, shift) in [(&a, 0.0), (&b, 7.0), (&b, -0.25), (&a, 1e-3)] {
            let _ = ldlt.factorize(m.mat(), shift, Par::Seq);
            x.copy_from_slice(&rhs);
            if ldlt.factorize(m.mat(), shift, Par::Seq).is_ok() {
                ldlt.solve_in_place(&mut x, Par::Seq);
            }
        }
        let after = allocs_on_this_thread();
        // sanity: the counter does see allocations on this thread
        let probe = std::hint::black_box(vec![1u8; 16]);
        assert!(allocs_on_this_thread() > after);
        drop(probe);
        assert_eq!(after - before, 0, "{v:?}: heap allocations during refactorize/solve");
    }
}

#[test]
fn upper_triangle_values_are_ignored() {
    let mut rng = Rng(5);
    let p = grid_pattern(6, 6, true, 3, &mut rng);
    let a = random_values(&p, &mut rng);
    let mut garbage = a.clone();
    for j in 0..a.n {
        for k in a.col_ptr[j]..a.col_ptr[j + 1] {
            if a.row_idx[k] < j {
                garbage.val[k] = 1e6 * rng.range(-1.0, 1.0);
            }
        }
    }
    for v in VARIANTS {
        let mut l1 = analyse(&a, v);
        let mut l2 = analyse(&a, v);
        for shift in [0.3, 5.0, -5.0] {
            let i1 = l1.factorize(a.mat(), shift, Par::Seq);
            let i2 = l2.factorize(garbage.mat(), shift, Par::Seq);
            assert_eq!(i1, i2);
            if i1.is_ok() {
                let b = random_rhs(a.n, &mut rng);
                let (mut x1, mut x2) = (b.clone(), b.clone());
                l1.solve_in_place(&mut x1, Par::Seq);
                l2.solve_in_place(&mut x2, Par::Seq);
                assert_eq!(x1, x2);
            }
        }
    }
}

#[test]
fn zero_and_nonfinite_pivots_are_breakdown() {
    // [[0, 1], [1, 0]]: first pivot is exactly 0 whatever the ordering.
    let p = dense_pattern(2);
    let a = Csc::build(&p, &[0.0, 0.0], &[1.0]);
    for (v, par) in VARIANTS.into_iter().flat_map(|v| [(v, Par::Seq), (v, Par::rayon(2))]) {
        let mut ldlt = analyse(&a, v);
        match ldlt.factorize(a.mat(), 0.0, par) {
            Err(LdltError::Breakdown(msg)) => assert!(!msg.is_empty()),
            other => panic!("{v:?} {par:?}: expected Breakdown, got {other:?}"),
        }
        // A shift fixes it: eigenvalues of A are ±1.
        assert_eq!(ldlt.factorize(a.mat(), 2.0, par).unwrap(), Inertia { negative: 0, zero: 0, positive: 2 });
        assert_eq!(ldlt.factorize(a.mat(), 0.5, par).unwrap(), Inertia { negative: 1, zero: 0, positive: 1 });
        // Singular SPD-semidefinite: diag(1, 0) with the shift -1 on [[2,0],[0,1]].
        let b = Csc::build(&p, &[2.0, 1.0], &[0.0]);
        assert!(matches!(ldlt.factorize(b.mat(), -1.0, par), Err(LdltError::Breakdown(_))));
        // Non-finite values or shift.
        let mut nan = a.clone();
        nan.val[0] = f64::NAN;
        assert!(matches!(ldlt.factorize(nan.mat(), 2.0, par), Err(LdltError::Breakdown(_))));
        assert!(matches!(ldlt.factorize(a.mat(), f64::INFINITY, par), Err(LdltError::Breakdown(_))));
        // Still usable afterwards.
        assert!(ldlt.factorize(a.mat(), 2.0, par).is_ok());
    }
}

/// The tree-parallel factorisation and solves (two threads, `ridgesim::solve::supernodal`) give
/// faer's sequential results to rounding on a mesh-like pattern with many supernodes: the same
/// inertia at shifts across the spectrum, solutions agreeing to 1e-9, a block of right-hand
/// sides equal to its columns solved one by one, and a zero pivot deep in the tree reported as a
/// breakdown as on one thread.
#[test]
fn tree_parallel_factorisation_matches_sequential() {
    let mut rng = Rng(2027);
    let p = grid_pattern(60, 50, true, 40, &mut rng);
    let n = p.n;
    let spd = spd_values(&p, &mut rng);
    let indef = random_values(&p, &mut rng);
    let mut seq = analyse(&spd, Variant::Supernodal);
    let mut tree = analyse(&spd, Variant::Supernodal);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    pool.install(|| {
        for (a, shift) in [(&spd, 0.0), (&spd, -3.0), (&indef, 0.0), (&indef, 2.5)] {
            let i_seq = seq.factorize(a.mat(), shift, Par::Seq);
            let i_tree = tree.factorize(a.mat(), shift, Par::rayon(2));
            assert!(tree.is_tree_parallel(), "the tree-parallel path was not planned");
            let (i_seq, i_tree) = match (i_seq, i_tree) {
                (Ok(x), Ok(y)) => (x, y),
                (x, y) => panic!("shift {shift}: {x:?} vs {y:?}"),
            };
            assert_eq!(i_seq, i_tree, "shift {shift}");
            let k = 5;
            let b: Vec<f64> = random_rhs(n * k, &mut rng);
            let mut block = faer::Mat::<f64>::from_fn(n, k, |i, j| b[j * n + i]);
            tree.solve_block_in_place(block.as_mut(), Par::rayon(2));
            for j in 0..k {
                let col = &b[j * n..(j + 1) * n];
                let (mut xs, mut xt) = (col.to_vec(), col.to_vec());
                seq.solve_in_place(&mut xs, Par::Seq);
                tree.solve_in_place(&mut xt, Par::rayon(2));
                let scale = xs.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let diff = xs.iter().zip(&xt).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                let diff_block = (0..n).fold(0.0f64, |m, i| m.max((block[(i, j)] - xt[i]).abs()));
                // Rounding in another order, amplified by the conditioning of the indefinite shifts
                // (measured: ≤ 2.2e-12 of their size, residuals ≤ 7e-12): 1e-9 leaves room.
                assert!(diff <= 1e-9 * scale, "shift {shift}: single solves differ by {diff:e} (scale {scale:e})");
                assert!(diff_block <= 1e-9 * scale, "shift {shift}: block column {j} differs by {diff_block:e}");
                let res = rel_residual(a, shift, &xt, col);
                eprintln!(
                    "shift {shift}: seq vs tree {:.1e}, block vs single {:.1e}, residual {res:.1e}",
                    diff / scale,
                    diff_block / scale
                );
                assert!(res < 1e-8, "shift {shift}: residual {res:e}");
            }
        }
        // An exactly singular leading block somewhere in the tree: a breakdown on both paths.
        let mut singular = spd.clone();
        for k in singular.col_ptr[0]..singular.col_ptr[1] {
            singular.val[k] = 0.0;
        }
        for j in 0..n {
            for k in singular.col_ptr[j]..singular.col_ptr[j + 1] {
                if singular.row_idx[k] == 0 {
                    singular.val[k] = 0.0;
                }
            }
        }
        assert!(matches!(seq.factorize(singular.mat(), 0.0, Par::Seq), Err(LdltError::Breakdown(_))));
        assert!(matches!(tree.factorize(singular.mat(), 0.0, Par::rayon(2)), Err(LdltError::Breakdown(_))));
        assert!(tree.factorize(spd.mat(), 0.0, Par::rayon(2)).is_ok(), "usable after a breakdown");
    });
}

#[test]
fn nan_offdiagonal_in_larger_matrix_is_breakdown() {
    let mut rng = Rng(11);
    let p = grid_pattern(7, 7, false, 0, &mut rng);
    let mut a = spd_values(&p, &mut rng);
    // Put a NaN in some lower-triangle off-diagonal entry.
    let j = 20;
    let k = (a.col_ptr[j]..a.col_ptr[j + 1]).find(|&k| a.row_idx[k] > j).unwrap();
    a.val[k] = f64::NAN;
    for v in VARIANTS {
        let mut ldlt = analyse(&a, v);
        assert!(matches!(ldlt.factorize(a.mat(), 0.0, Par::Seq), Err(LdltError::Breakdown(_))));
    }
}

#[test]
#[should_panic(expected = "without a successful factorize")]
fn solve_after_failed_factorize_panics() {
    let p = dense_pattern(2);
    let a = Csc::build(&p, &[0.0, 0.0], &[1.0]);
    let mut ldlt = SparseLdlt::analyse(a.sym()).unwrap();
    ldlt.factorize(a.mat(), 2.0, Par::Seq).unwrap();
    let _ = ldlt.factorize(a.mat(), 0.0, Par::Seq);
    let mut x = vec![1.0, 1.0];
    ldlt.solve_in_place(&mut x, Par::Seq);
}

#[test]
fn invalid_patterns_are_symbolic_errors() {
    // Missing diagonal in column 1.
    let col_ptr = vec![0usize, 2, 3];
    let row_idx = vec![0usize, 1, 0];
    let sym = SymbolicSparseColMatRef::new_checked(2, 2, &col_ptr, None, &row_idx);
    assert!(matches!(SparseLdlt::analyse(sym), Err(LdltError::Symbolic(_))));
    // Non-square.
    let col_ptr = vec![0usize, 1, 2];
    let row_idx = vec![0usize, 1];
    let sym = SymbolicSparseColMatRef::new_checked(3, 2, &col_ptr, None, &row_idx);
    assert!(matches!(SparseLdlt::analyse(sym), Err(LdltError::Symbolic(_))));
    // Factorizing a different pattern than analysed.
    let mut rng = Rng(1);
    let p1 = grid_pattern(4, 4, false, 0, &mut rng);
    let p2 = grid_pattern(4, 4, true, 0, &mut rng);
    let a1 = spd_values(&p1, &mut rng);
    let a2 = spd_values(&p2, &mut rng);
    let mut ldlt = SparseLdlt::analyse(a1.sym()).unwrap();
    assert!(matches!(ldlt.factorize(a2.mat(), 0.0, Par::Seq), Err(LdltError::Symbolic(_))));
    let small = spd_values(&grid_pattern(3, 3, false, 0, &mut rng), &mut rng);
    assert!(matches!(ldlt.factorize(small.mat(), 0.0, Par::Seq), Err(LdltError::Symbolic(_))));
    // Same pattern in a separate allocation is fine.
    let a1b = spd_values(&p1, &mut rng);
    assert!(ldlt.factorize(a1b.mat(), 0.0, Par::Seq).is_ok());
    // Display.
    let e = LdltError::Breakdown("x".into());
    assert!(e.to_string().contains("breakdown"));
    let _: &dyn std::error::Error = &e;
}

#[test]
fn empty_matrix() {
    let col_ptr = vec![0usize];
    let row_idx: Vec<usize> = vec![];
    let val: Vec<f64> = vec![];
    let sym = SymbolicSparseColMatRef::new_checked(0, 0, &col_ptr, None, &row_idx);
    let mut ldlt = SparseLdlt::analyse(sym).unwrap();
    assert_eq!(ldlt.n(), 0);
    let inertia = ldlt.factorize(SparseColMatRef::new(sym, &val), 1.0, Par::Seq).unwrap();
    assert_eq!(inertia, Inertia { negative: 0, zero: 0, positive: 0 });
    let mut x: Vec<f64> = vec![];
    ldlt.solve_in_place(&mut x, Par::Seq);
}

#[test]
fn inertia_serializes() {
    let i = Inertia { negative: 1, zero: 0, positive: 2 };
    let s = serde_json::to_string(&i).unwrap();
    assert_eq!(s, r#"{"negative":1,"zero":0,"positive":2}"#);
}

/// `factor_flops` against the known counts of dense diagonal blocks: a dense block of size m is
/// one supernode (m³/3 in the supernodal count) or m columns of m − j entries (Σ (m − j)² in the
/// simplicial one), and independent blocks add.
#[test]
fn factor_flops_count_dense_blocks() {
    let mut rng = Rng(11);
    let sizes = [40usize, 25];
    let mut edges = Vec::new();
    let mut first = 0;
    for &m in &sizes {
        edges.extend(dense_pattern(m).edges.into_iter().map(|(i, j)| (i + first, j + first)));
        first += m;
    }
    let a = spd_values(&Pattern { n: first, edges }, &mut rng);
    let supernodal: f64 = sizes.iter().map(|&m| (m as f64).powi(3) / 3.0).sum();
    let simplicial: f64 = sizes.iter().map(|&m| (1..=m).map(|k| (k * k) as f64).sum::<f64>()).sum();
    for (variant, expected) in [(Variant::Supernodal, supernodal), (Variant::Simplicial, simplicial)] {
        let mut ldlt = analyse(&a, variant);
        ldlt.factorize(a.mat(), 0.0, Par::Seq).expect("factorize");
        let flops = ldlt.factor_flops();
        assert!((flops - expected).abs() <= 1e-12 * expected, "{variant:?}: {flops} flops, expected {expected}");
    }
}

#[test]
fn a_shift_search_factorisation_says_positive_definite_or_not_on_both_paths() {
    let mut rng = Rng(2031);
    let p = grid_pattern(20, 15, true, 10, &mut rng);
    let spd = spd_values(&p, &mut rng);
    let ev = sorted_eigenvalues(&spd);
    // A local negative pivot (one diagonal entry made very negative) and a global one (the whole
    // matrix shifted just below its lowest eigenvalue: exactly one negative eigenvalue).
    let mut local = spd.clone();
    let j = p.n / 3;
    for k in local.col_ptr[j]..local.col_ptr[j + 1] {
        if local.row_idx[k] == j {
            local.val[k] = -1e3;
        }
    }
    let just_below = -ev[0] - 0.25 * (ev[1] - ev[0]);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    pool.install(|| {
        for par in [Par::Seq, Par::rayon(2)] {
            let mut full = analyse(&spd, Variant::Supernodal);
            let mut search = analyse(&spd, Variant::Supernodal);
            for (a, shift, positive) in [(&spd, 0.0, true), (&local, 0.0, false), (&spd, just_below, false), (&spd, -ev[0] + 1e-3, true)] {
                let inertia = full.factorize(a.mat(), shift, par).expect("factorize");
                assert_eq!(inertia.negative == 0, positive, "{par:?} shift {shift}: {inertia:?}");
                let found = search.factorize_if_positive(a.mat(), shift, par).expect("factorize_if_positive");
                assert_eq!(found.is_some(), positive, "{par:?} shift {shift}");
                if let Some(i) = found {
                    // The whole factorisation, as factorize gives it: the same inertia, the same solves.
                    assert_eq!(i, inertia);
                    let b = random_rhs(p.n, &mut rng);
                    let (mut x, mut y) = (b.clone(), b.clone());
                    full.solve_in_place(&mut x, par);
                    search.solve_in_place(&mut y, par);
                    assert_eq!(x, y, "{par:?} shift {shift}: the same factor");
                    assert!(rel_residual(a, shift, &y, &b) < 1e-9);
                }
            }
            if !matches!(par, Par::Seq) {
                assert!(search.is_tree_parallel(), "the early stop is on the tree-parallel path");
            }
            // After a stop the workspace factorises again as ever.
            assert!(search.factorize_if_positive(local.mat(), 0.0, par).unwrap().is_none());
            assert_eq!(search.factorize(local.mat(), 0.0, par).unwrap(), full.factorize(local.mat(), 0.0, par).unwrap());
        }
    });
}
