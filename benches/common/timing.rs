//! The timing loop of the Rust benches (step_solve.rs, packed.rs), included by path.
use std::time::Instant;

/// The least time per call (µs) over `blocks` blocks of `calls` calls each: on a shared machine
/// the best block is one the scheduler did not interrupt. `cargo test --all-targets` runs the
/// benches as a smoke test (no --bench argument): 1 block of 2 calls.
pub fn best_in_blocks(blocks: usize, calls: usize, mut f: impl FnMut()) -> f64 {
    let (blocks, calls) = if std::env::args().any(|a| a == "--bench") { (blocks, calls) } else { (1, 2) };
    let mut best = f64::INFINITY;
    for _ in 0..blocks {
        let t0 = Instant::now();
        for _ in 0..calls {
            f();
        }
        best = best.min(t0.elapsed().as_secs_f64() / calls as f64);
    }
    best * 1e6
}
