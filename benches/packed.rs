//! The tail's product by each block's H (issue 33, rust/fe/packed.rs): y += A q for A symmetric
//! and packed, the kernel of this build against the previous one (a column at a time, each
//! column's dot product then its axpy, as the compiler vectorised them: the baseline below, the
//! code of the previous release), both timed in this process (best of 30 blocks of 200 calls).
//! Sizes: single blocks of 90, 150 and 215 modes, and eight blocks of 215 down to 90 modes
//! (about the seven or eight blocks next to the window on 64 × 30 m, 0.8 MB: more than fits in
//! L2 beside the window's factor). Each result is checked against the other to 1e-13 of
//! max|A| · Σ|q| (a bound on the sum of a row's terms' magnitudes; the two sum the dot products
//! in different orders). Both kernels run on the ISA `ttbi` picks (`TTBI_SIMD` too).
//!
//!     cargo bench --profile fast --bench packed     # (cargo test --bench packed: a smoke run)
#[path = "common/timing.rs"]
mod timing;

use _core::fe::packed::sym_mul_add;
use _core::fe::simd::isa;

/// The previous release's kernel: column j's dot product (eight partial sums, as
/// `tail/system.rs` had it), then its axpy.
#[inline(always)]
fn baseline(a: &[f64], q: &[f64], y: &mut [f64]) {
    let s = q.len();
    let mut p = 0;
    for j in 0..s {
        let len = s - j;
        let col = &a[p..p + len];
        p += len;
        let (below, qb) = (&col[1..], &q[j + 1..]);
        let n = below.len();
        let mut acc = [0.0f64; 8];
        let (ca, cb) = (below.chunks_exact(8), qb[..n].chunks_exact(8));
        let (ra, rb) = (ca.remainder(), cb.remainder());
        for (x, z) in ca.zip(cb) {
            for w in 0..8 {
                acc[w] += x[w] * z[w];
            }
        }
        let mut up = ((acc[0] + acc[4]) + (acc[2] + acc[6])) + ((acc[1] + acc[5]) + (acc[3] + acc[7]));
        for (x, z) in ra.iter().zip(rb) {
            up += x * z;
        }
        let qj = q[j];
        for (yi, ai) in y[j + 1..].iter_mut().zip(below) {
            *yi += ai * qj;
        }
        y[j] += col[0] * qj + up;
    }
}

/// The baseline as it ran: inside a kernel compiled for the ISA the crate picks (`isa()`: it
/// has checked that the CPU runs it).
fn baseline_widest(a: &[f64], q: &[f64], y: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx512f")]
        unsafe fn avx512(a: &[f64], q: &[f64], y: &mut [f64]) {
            baseline(a, q, y)
        }
        #[target_feature(enable = "avx2")]
        unsafe fn avx2(a: &[f64], q: &[f64], y: &mut [f64]) {
            baseline(a, q, y)
        }
        match isa().name() {
            // SAFETY: `isa()` names only an ISA the CPU runs.
            "avx512" => return unsafe { avx512(a, q, y) },
            "avx2" => return unsafe { avx2(a, q, y) },
            _ => {}
        }
    }
    baseline(a, q, y)
}

/// The least time per call (µs) over 30 blocks of 200 calls.
fn best_us(f: impl FnMut()) -> f64 {
    timing::best_in_blocks(30, 200, f)
}

/// A packed symmetric matrix of order n (entries of mixed sign) and a vector q.
fn block(n: usize, seed: usize) -> (Vec<f64>, Vec<f64>) {
    let f = |i: usize, j: usize| (((i * 31 + j * 17 + i * j + seed) % 29) as f64 - 14.0) / 9.0;
    let a = (0..n).flat_map(|j| (j..n).map(move |i| f(i, j))).collect();
    let q = (0..n).map(|i| ((i * 7 + seed) % 13) as f64 - 6.0).collect();
    (a, q)
}

/// A kernel y += A q (A packed, q, y).
type Kernel<'a> = &'a dyn Fn(&[f64], &[f64], &mut [f64]);

fn main() {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into());
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "machine: {cpu}, ISA {}, load average {}",
        isa().name(),
        load.split_whitespace().take(3).collect::<Vec<_>>().join(" ")
    );
    println!("y += A q, A packed symmetric: this build's kernel against the previous one, one process");
    println!("{:>26} {:>10} {:>13} {:>12} {:>8}", "blocks (modes)", "MB", "previous µs", "this µs", "ratio");
    let sets: [&[usize]; 4] = [&[90], &[150], &[215], &[215, 200, 180, 160, 140, 120, 100, 90]];
    for sizes in sets {
        let blocks: Vec<(Vec<f64>, Vec<f64>)> = sizes.iter().enumerate().map(|(k, &n)| block(n, k)).collect();
        let mut ys: Vec<Vec<f64>> = sizes.iter().map(|&n| vec![0.0; n]).collect();
        let run = |kernel: Kernel, ys: &mut Vec<Vec<f64>>| {
            for ((a, q), y) in blocks.iter().zip(ys.iter_mut()) {
                y.iter_mut().for_each(|v| *v = 0.0);
                kernel(a, q, y);
            }
        };
        let mut check = ys.clone();
        run(&baseline_widest, &mut check);
        let this = |a: &[f64], q: &[f64], y: &mut [f64]| sym_mul_add(isa(), a, q, y);
        run(&this, &mut ys);
        for (((a, q), y), c) in blocks.iter().zip(&ys).zip(&check) {
            let n = q.len();
            let scale = a.iter().map(|v| v.abs()).fold(0.0, f64::max) * q.iter().map(|v| v.abs()).sum::<f64>();
            for i in 0..n {
                assert!((y[i] - c[i]).abs() <= 1e-13 * scale, "order {n}, row {i}: {} against {}", y[i], c[i]);
            }
        }
        let prev = best_us(|| run(&baseline_widest, &mut check));
        let now = best_us(|| run(&this, &mut ys));
        let mb = sizes.iter().map(|&n| n * (n + 1) / 2 * 8).sum::<usize>() as f64 / 1e6;
        let label = sizes.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(",");
        println!("{label:>26} {mb:>10.3} {prev:>13.2} {now:>12.2} {:>7.2}x", now / prev);
    }
}
