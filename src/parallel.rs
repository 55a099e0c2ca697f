//! Thread control and deterministic parallel reductions.
//!
//! Results must not depend on how rayon happens to schedule work: a plain `par_iter().sum()`
//! or `reduce` adds its partial sums along a split tree that depends on work stealing, so the
//! last digits change from run to run. [`sum_chunks`] instead cuts the index range into chunks
//! of the fixed length [`CHUNK`], sums each chunk sequentially (in parallel across chunks) and
//! adds the chunk sums sequentially in index order: the result is bit-identical from run to run
//! and for any number of threads.

use rayon::prelude::*;

/// Length of the chunks of [`sum_chunks`]; a constant, so the summation order never depends on
/// the thread count.
pub const CHUNK: usize = 256;

/// Run `f` on a rayon thread pool of `n` threads (`n` ≥ 1) and return its result.
///
/// Everything rayon-parallel inside `f` (assembly, and faer's `Par::rayon` linear algebra) runs
/// on that pool; `rayon::current_num_threads()` reports `n` there, so
/// `SolveSettings::default()` built inside `f` uses `n` threads too. The pool is built for this
/// call and dropped afterwards.
///
/// # Errors
/// `n == 0`, or the operating system refuses to create the threads.
pub fn with_threads<R: Send>(n: usize, f: impl FnOnce() -> R + Send) -> Result<R, ThreadPoolError> {
    if n == 0 {
        return Err(ThreadPoolError::Zero);
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build()?;
    Ok(pool.install(f))
}

/// Why [`with_threads`] could not run its closure.
#[derive(Debug, thiserror::Error)]
pub enum ThreadPoolError {
    /// A pool needs at least one thread.
    #[error("the thread count must be at least 1")]
    Zero,
    /// Rayon could not build the pool.
    #[error("cannot start the thread pool: {0}")]
    Build(#[from] rayon::ThreadPoolBuildError),
}

/// Σ_{i < len} f(i) with a summation order fixed by `len` alone: sequential within chunks of
/// [`CHUNK`] indices, chunks evaluated in parallel, chunk sums added in index order. `zero` is
/// the neutral element and `add` the addition (component-wise for tuples).
pub fn sum_chunks<T, F, A>(len: usize, zero: T, f: F, add: A) -> T
where
    T: Copy + Send + Sync,
    F: Fn(usize) -> T + Sync,
    A: Fn(T, T) -> T + Sync,
{
    if len <= CHUNK {
        return (0..len).fold(zero, |acc, i| add(acc, f(i)));
    }
    let partial: Vec<T> = (0..len.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| (c * CHUNK..((c + 1) * CHUNK).min(len)).fold(zero, |acc, i| add(acc, f(i))))
        .collect();
    partial.into_iter().fold(zero, &add)
}

/// [`sum_chunks`] for plain `f64` sums.
pub fn sum_f64(len: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    sum_chunks(len, 0.0, f, |a, b| a + b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunked_sums_do_not_depend_on_the_thread_count() {
        let f = |i: usize| ((i as f64 + 0.5) * 0.754877666).sin() * 1e3f64.powf((i % 7) as f64 - 3.0);
        let n = 10 * CHUNK + 17;
        let one = with_threads(1, || sum_f64(n, f)).unwrap();
        for threads in [2, 3, 4] {
            for _ in 0..5 {
                assert_eq!(with_threads(threads, || sum_f64(n, f)).unwrap().to_bits(), one.to_bits());
            }
        }
        let seq: f64 =
            (0..n.div_ceil(CHUNK)).map(|c| (c * CHUNK..((c + 1) * CHUNK).min(n)).map(f).fold(0.0, |a, b| a + b)).fold(0.0, |a, b| a + b);
        assert_eq!(one.to_bits(), seq.to_bits());
    }

    #[test]
    fn with_threads_sets_the_pool_size() {
        assert_eq!(with_threads(3, rayon::current_num_threads).unwrap(), 3);
        assert!(matches!(with_threads(0, || ()), Err(ThreadPoolError::Zero)));
    }
}
