//! Eight doubles as the lanes of one vector, for kernels whose sums must have the same bits on
//! every ISA (simd.rs): the portable lanes and AVX2's (two registers), behind one trait, so a
//! kernel is written once, generic over it, and instantiated in a `#[target_feature]` function
//! per ISA (packed.rs). Explicit intrinsics because the compiler built these kernels' dot
//! products from 2-lane vectors whatever the loop's form (docs/model.md §6); AVX2's also where
//! the CPU has AVX-512 (its intrinsics need Rust 1.89, above this crate's 1.85).
//!
//! `dot` is the eight-partial-sum dot product of the tail's kernels (tail/system.rs).
use crate::fe::simd::Isa;
#[cfg(target_arch = "x86_64")]
use crate::fe::simd::Level;

/// Eight doubles as the kernel uses them: loads, stores, lane-wise add and multiply, a
/// broadcast, and the sum of the eight in the fixed order.
///
/// The methods are unsafe for their callers: `load` and `store` need 8 doubles readable or
/// writable at the pointer, and every method may be called only where its implementation's
/// instructions run (the portable lanes anywhere, AVX2's inside a `#[target_feature(enable =
/// "avx2")]` function on a CPU with AVX2).
pub(crate) trait Vec8: Copy {
    unsafe fn zero() -> Self;
    unsafe fn splat(x: f64) -> Self;
    unsafe fn load(p: *const f64) -> Self;
    unsafe fn store(self, p: *mut f64);
    unsafe fn add(self, b: Self) -> Self;
    unsafe fn mul(self, b: Self) -> Self;
    /// ((0 + 4) + (2 + 6)) + ((1 + 5) + (3 + 7)).
    unsafe fn sum(self) -> f64;
}

/// The portable lanes.
#[derive(Clone, Copy)]
pub(crate) struct Lanes([f64; 8]);

impl Vec8 for Lanes {
    #[inline(always)]
    unsafe fn zero() -> Self {
        Lanes([0.0; 8])
    }
    #[inline(always)]
    unsafe fn splat(x: f64) -> Self {
        Lanes([x; 8])
    }
    #[inline(always)]
    unsafe fn load(p: *const f64) -> Self {
        // SAFETY: the caller's contract (8 doubles readable at p).
        Lanes(unsafe { p.cast::<[f64; 8]>().read_unaligned() })
    }
    #[inline(always)]
    unsafe fn store(self, p: *mut f64) {
        // SAFETY: the caller's contract (8 doubles writable at p).
        unsafe { p.cast::<[f64; 8]>().write_unaligned(self.0) }
    }
    #[inline(always)]
    unsafe fn add(self, b: Self) -> Self {
        Lanes(std::array::from_fn(|w| self.0[w] + b.0[w]))
    }
    #[inline(always)]
    unsafe fn mul(self, b: Self) -> Self {
        Lanes(std::array::from_fn(|w| self.0[w] * b.0[w]))
    }
    #[inline(always)]
    unsafe fn sum(self) -> f64 {
        let a = self.0;
        ((a[0] + a[4]) + (a[2] + a[6])) + ((a[1] + a[5]) + (a[3] + a[7]))
    }
}

/// a · b (b at least as long as a) with eight partial sums: the chunks of eight from the start
/// as the lanes, summed as `Vec8::sum`, then the remaining products one by one; with the lanes
/// for `isa` (the same bits on every ISA).
#[inline(always)]
pub fn dot(isa: Isa, a: &[f64], b: &[f64]) -> f64 {
    let b = &b[..a.len()];
    match isa.level() {
        // SAFETY: the ISA is one the CPU has (`Isa`; AVX-512 implies AVX2).
        #[cfg(target_arch = "x86_64")]
        Level::Avx512 | Level::Avx2 => unsafe { x86::dot_avx2(a, b) },
        _ => dot_with::<Lanes>(a, b),
    }
}

/// `dot` with the lanes V (a and b of one length).
/// Called where V's instructions run (`Vec8`).
#[inline(always)]
fn dot_with<V: Vec8>(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len(), "dot product: two lengths");
    let n8 = a.len() / 8 * 8;
    // SAFETY: V's instructions run here (the caller's contract); each chunk i..i + 8 has
    // i + 8 ≤ n8 ≤ a.len() = b.len() (asserted).
    let mut acc = unsafe { V::zero() };
    let mut i = 0;
    while i < n8 {
        unsafe {
            acc = acc.add(V::load(a.as_ptr().add(i)).mul(V::load(b.as_ptr().add(i))));
        }
        i += 8;
    }
    // SAFETY: as above.
    let mut s = unsafe { acc.sum() };
    for (x, y) in a[n8..].iter().zip(&b[n8..]) {
        s += x * y;
    }
    s
}

#[cfg(target_arch = "x86_64")]
pub(crate) mod x86 {
    use std::arch::x86_64::*;

    use super::{dot_with, Vec8};

    /// # Safety
    /// The CPU runs AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn dot_avx2(a: &[f64], b: &[f64]) -> f64 {
        dot_with::<Y>(a, b)
    }

    /// Eight lanes in two AVX2 registers: lanes 0–3, lanes 4–7.
    #[derive(Clone, Copy)]
    pub(crate) struct Y(__m256d, __m256d);

    // SAFETY (every method): called only from `#[target_feature(enable = "avx2")]` kernels, on a
    // CPU with AVX2.
    impl Vec8 for Y {
        #[inline(always)]
        unsafe fn zero() -> Self {
            unsafe { Y(_mm256_setzero_pd(), _mm256_setzero_pd()) }
        }
        #[inline(always)]
        unsafe fn splat(x: f64) -> Self {
            unsafe { Y(_mm256_set1_pd(x), _mm256_set1_pd(x)) }
        }
        #[inline(always)]
        unsafe fn load(p: *const f64) -> Self {
            unsafe { Y(_mm256_loadu_pd(p), _mm256_loadu_pd(p.add(4))) }
        }
        #[inline(always)]
        unsafe fn store(self, p: *mut f64) {
            unsafe {
                _mm256_storeu_pd(p, self.0);
                _mm256_storeu_pd(p.add(4), self.1);
            }
        }
        #[inline(always)]
        unsafe fn add(self, b: Self) -> Self {
            unsafe { Y(_mm256_add_pd(self.0, b.0), _mm256_add_pd(self.1, b.1)) }
        }
        #[inline(always)]
        unsafe fn mul(self, b: Self) -> Self {
            unsafe { Y(_mm256_mul_pd(self.0, b.0), _mm256_mul_pd(self.1, b.1)) }
        }
        #[inline(always)]
        unsafe fn sum(self) -> f64 {
            unsafe {
                let h = _mm256_add_pd(self.0, self.1);
                let g = _mm_add_pd(_mm256_castpd256_pd128(h), _mm256_extractf128_pd::<1>(h));
                _mm_cvtsd_f64(g) + _mm_cvtsd_f64(_mm_unpackhi_pd(g, g))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The previous release's dot product (tail/system.rs), the reference for the bits.
    fn eight_sums(a: &[f64], b: &[f64]) -> f64 {
        let mut acc = [0.0f64; 8];
        let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
        let (ra, rb) = (ca.remainder(), cb.remainder());
        for (x, y) in ca.zip(cb) {
            for w in 0..8 {
                acc[w] += x[w] * y[w];
            }
        }
        let mut s = ((acc[0] + acc[4]) + (acc[2] + acc[6])) + ((acc[1] + acc[5]) + (acc[3] + acc[7]));
        for (x, y) in ra.iter().zip(rb) {
            s += x * y;
        }
        s
    }

    #[test]
    fn the_dot_product_has_the_bits_of_eight_partial_sums_on_every_isa() {
        for n in [0usize, 1, 7, 8, 9, 15, 16, 17, 63, 64, 65, 215] {
            let a: Vec<f64> = (0..n).map(|i| ((i * 13) % 17) as f64 / 3.0 - 2.5 + 1e-9 * i as f64).collect();
            let b: Vec<f64> = (0..n + 3).map(|i| ((i * 5) % 11) as f64 / 7.0 - 0.75).collect();
            let want = eight_sums(&a, &b[..n]);
            for isa in Isa::available() {
                assert_eq!(dot(isa, &a, &b).to_bits(), want.to_bits(), "n = {n}, {}", isa.name());
            }
        }
    }
}
