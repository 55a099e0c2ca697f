use ridgesim::config::RidgeConfig;
use ridgesim::solve::{SolveSettings, cg, lbfgs, newton};

#[test]
#[ignore]
fn explore() {
    let lambda: f64 = std::env::var("LAM").ok().map(|s| s.parse().unwrap()).unwrap_or(1e-2);
    let res: u32 = std::env::var("RES").ok().map(|s| s.parse().unwrap()).unwrap_or(1);
    let which = std::env::var("WHICH").unwrap_or("nlc".into());
    let limit: f64 = std::env::var("LIMIT").ok().map(|s| s.parse().unwrap()).unwrap_or(60.0);
    let r = RidgeConfig { lambda, resolution: res, ..Default::default() }.build().unwrap();
    let m = &r.model;
    let q0 = vec![0.0; m.n_dofs()];
    println!("nodes {} dofs {} E0 {:?}", m.sheet.n_nodes(), m.n_dofs(), m.energies(&q0));
    let mut eref = f64::NAN;
    if which.contains('n') {
        let t = std::time::Instant::now();
        let n = newton::minimize(m, &q0, &SolveSettings { tolerance: 1e-8, ..Default::default() }, &Default::default()).unwrap();
        eref = n.energies.total;
        println!("newton: E {:.15e} |g| {:.2e} iters {} {:.3}s stable {}", n.energies.total, n.gradient_norm, n.iterations, t.elapsed().as_secs_f64(), n.stable);
    }
    let s = SolveSettings { tolerance: 1e-5, max_iterations: 2_000_000, time_limit: limit, progress: std::env::var("PROG").is_ok(), ..Default::default() };
    let show = |name: &str, r: Result<ridgesim::solve::Minimized, ridgesim::solve::MinimizeError>| match r {
        Ok(o) => println!("{name}: OK E {:.15e} rel {:.2e} |g| {:.2e} iters {} {:.3}s", o.energies.total, (o.energies.total - eref) / eref.abs(), o.gradient_norm, o.iterations, o.seconds),
        Err(e) => {
            let st = e.last_state().map(|o| format!("E {:.15e} rel {:.2e} |g| {:.2e} iters {} {:.3}s", o.energies.total, (o.energies.total - eref) / eref.abs(), o.gradient_norm, o.iterations, o.seconds));
            println!("{name}: ERR {e} {st:?}")
        }
    };
    if which.contains('l') {
        show("lbfgs", lbfgs::minimize(m, &q0, &s, 10));
    }
    if which.contains('c') {
        show("cg", cg::minimize(m, &q0, &s));
    }
}
