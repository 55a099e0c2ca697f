//! Brief fuzzing of the readers of outside input (runs in CI): thousands of seeded random
//! mutations — bit flips, byte overwrites, truncations, duplicated or deleted spans — of valid
//! .vtu files (ASCII and compressed binary, as ridgesim writes them) and of a valid TOML study
//! plan. Every input must give `Ok` or a typed error: never a panic, never a hang.

mod common;

use common::Rng;
use ridgesim::config::RidgeConfig;
use ridgesim::io::state::state_vtu;
use ridgesim::io::vtu::{VtuFormat, parse_bytes, to_string_as};

fn mutate(rng: &mut Rng, input: &[u8]) -> Vec<u8> {
    let mut b = input.to_vec();
    let pick = |rng: &mut Rng, n: usize| (rng.next_u64() % n.max(1) as u64) as usize;
    for _ in 0..1 + pick(rng, 4) {
        if b.is_empty() {
            break;
        }
        let i = pick(rng, b.len());
        match rng.next_u64() % 5 {
            0 => b[i] ^= 1 << (rng.next_u64() % 8),
            1 => b[i] = rng.next_u64() as u8,
            2 => b.truncate(i),
            3 => {
                let j = (i + pick(rng, 64)).min(b.len());
                let span = b[i..j].to_vec();
                b.splice(i..i, span);
            }
            _ => {
                let j = (i + pick(rng, 64)).min(b.len());
                b.drain(i..j);
            }
        }
    }
    b
}

fn no_panic<T, E>(what: &str, k: usize, f: impl FnOnce() -> Result<T, E> + std::panic::UnwindSafe) {
    assert!(std::panic::catch_unwind(f).is_ok(), "{what}: mutation {k} panicked");
}

#[test]
fn the_vtu_reader_survives_random_mutations() {
    let ridge = RidgeConfig { lambda: 1e-2, resolution: 1, ..Default::default() }.build().unwrap();
    let q = ridge.rest_guess();
    let summary = serde_json::json!({ "config": ridge.config });
    let vtu = state_vtu(&ridge, &q, &summary);
    let mut rng = Rng(7);
    for format in [VtuFormat::Ascii, VtuFormat::Binary] {
        let valid = to_string_as(&vtu, format).into_bytes();
        assert!(parse_bytes(&valid, "valid.vtu").is_ok());
        for k in 0..1500 {
            let input = mutate(&mut rng, &valid);
            no_panic("vtu", k, || parse_bytes(&input, "fuzz.vtu"));
        }
    }
}

#[test]
fn the_plan_reader_survives_random_mutations() {
    let valid = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/plans/smoke.toml")).unwrap();
    let text = String::from_utf8(valid.clone()).unwrap();
    assert!(ridgesim::study::plan::Plan::from_toml(&text).is_ok());
    let mut rng = Rng(11);
    for k in 0..3000 {
        let input = String::from_utf8_lossy(&mutate(&mut rng, &valid)).into_owned();
        no_panic("plan", k, || ridgesim::study::plan::Plan::from_toml(&input).and_then(|p| p.cases()));
    }
}
