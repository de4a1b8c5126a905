//! Symmetric matrices stored packed (the lower triangle by columns: entry (i, j), i ≥ j, at
//! j·n − j(j−1)/2 + i − j) and their product y += A q, the tail's hottest kernel (the product
//! by each block's H = Â_II⁻¹ every step: system.rs).
//!
//! The product takes the columns two at a time. Column j's entries below the diagonal add
//! a_ij q_j to the rows below (an axpy) and their sum a_ij q_i to row j (the upper triangle's row
//! j, a dot product); two columns share the loads and stores of q and y, and their two dot
//! products are independent chains. Each dot product: the rows above the first multiple of 8
//! past the pair's diagonal one by one, then chunks of 8 rows as the lanes of one vector (eight
//! partial sums, added as the halves of a vector of eight are: (0 + 4, 2 + 6), then (1 + 5,
//! 3 + 7)), then the rows left one by one. The lanes are fixed by the row: q and y are read in
//! chunks that start at multiples of 8 rows.
//!
//! The same bits on every ISA: the AVX2 kernel (explicit intrinsics, also where the CPU has
//! AVX-512: its intrinsics need a newer Rust than this crate's 1.85; the compiler built the dot
//! product from 2-lane vectors whatever the loop's form: docs/model.md §6) and the portable one
//! do the same separate multiplies and adds in the same order (tested below).
//! Measured (perf, 64 × 30 m): see docs/model.md §6.
use nalgebra::DMatrix;

use crate::fe::lanes::{Lanes, Vec8};
use crate::fe::simd::Isa;
#[cfg(target_arch = "x86_64")]
use crate::fe::simd::Level;

/// The lower triangle of the symmetric `a`, packed by columns.
pub fn packed(a: &DMatrix<f64>) -> Vec<f64> {
    let n = a.nrows();
    (0..n).flat_map(|j| (j..n).map(move |i| (i, j))).map(|(i, j)| a[(i, j)]).collect()
}

/// The symmetric matrix of order n whose lower triangle `packed` holds.
pub fn unpacked(a: &[f64], n: usize) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(n, n);
    let mut p = 0;
    for j in 0..n {
        for i in j..n {
            (m[(i, j)], m[(j, i)]) = (a[p], a[p]);
            p += 1;
        }
    }
    m
}

/// y += A q, A symmetric of order q.len(), packed (`packed`), with the kernel for `isa`.
pub fn sym_mul_add(isa: Isa, a: &[f64], q: &[f64], y: &mut [f64]) {
    match isa.level() {
        // SAFETY: the ISA is one the CPU has (`Isa`; AVX-512 implies AVX2); the kernel asserts
        // its lengths. (AVX-512 intrinsics need Rust 1.89, above this crate's 1.85.)
        #[cfg(target_arch = "x86_64")]
        Level::Avx512 | Level::Avx2 => unsafe { x86::avx2(a, q, y) },
        _ => kernel::<Lanes>(a, q, y),
    }
}

/// y += A q (the module comment), called where V's instructions run (`Vec8`). Every pointer
/// the vectors read or write is of a chunk whose 8 rows the loop bounds keep inside its slice,
/// given the lengths asserted here.
#[inline(always)]
fn kernel<V: Vec8>(a: &[f64], q: &[f64], y: &mut [f64]) {
    let s = q.len();
    assert!(y.len() == s && a.len() == s * (s + 1) / 2, "packed product: A of order {s}, y of {s}");
    let mut j = 0;
    let mut p = 0;
    while j + 1 < s {
        // Columns j and j + 1: cj[i − j] = a_ij (i ≥ j), ck[i − j − 1] = a_i,j+1 (i > j).
        let (cj, rest) = a[p..].split_at(s - j);
        let ck = &rest[..s - j - 1];
        p += 2 * (s - j) - 1;
        let (qj, qk) = (q[j], q[j + 1]);
        // Row j + 1 is below column j's diagonal only.
        let mut uj = cj[1] * q[j + 1];
        y[j + 1] += cj[1] * qj;
        let mut uk = 0.0;
        let h = ((j + 2).div_ceil(8) * 8).min(s);
        for i in j + 2..h {
            uj += cj[i - j] * q[i];
            uk += ck[i - j - 1] * q[i];
            y[i] += cj[i - j] * qj;
            y[i] += ck[i - j - 1] * qk;
        }
        let n8 = h + (s - h) / 8 * 8;
        // SAFETY: each chunk i..i + 8 has i + 8 ≤ n8 ≤ s = q.len() = y.len(), and its column
        // entries i − j..i − j + 8 ≤ s − j = cj.len() and i − j − 1..i − j + 7 ≤ ck.len().
        unsafe {
            let (sj, sk) = (V::splat(qj), V::splat(qk));
            let (mut vj, mut vk) = (V::zero(), V::zero());
            let mut i = h;
            while i < n8 {
                let qv = V::load(q.as_ptr().add(i));
                let aj = V::load(cj.as_ptr().add(i - j));
                let ak = V::load(ck.as_ptr().add(i - j - 1));
                vj = vj.add(aj.mul(qv));
                vk = vk.add(ak.mul(qv));
                let yp = y.as_mut_ptr().add(i);
                V::load(yp).add(aj.mul(sj)).add(ak.mul(sk)).store(yp);
                i += 8;
            }
            uj += vj.sum();
            uk += vk.sum();
        }
        for i in n8..s {
            uj += cj[i - j] * q[i];
            uk += ck[i - j - 1] * q[i];
            y[i] += cj[i - j] * qj;
            y[i] += ck[i - j - 1] * qk;
        }
        y[j] += cj[0] * qj + uj;
        y[j + 1] += ck[0] * qk + uk;
        j += 2;
    }
    if j + 1 == s {
        y[j] += a[p] * q[j];
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::kernel;
    use crate::fe::lanes::x86::Y;

    /// # Safety
    /// The CPU runs AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn avx2(a: &[f64], q: &[f64], y: &mut [f64]) {
        kernel::<Y>(a, q, y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A symmetric test matrix of order n with entries of mixed sign and scale.
    fn matrix(n: usize) -> DMatrix<f64> {
        let f = |i: usize, j: usize| ((i * 31 + j * 17 + i * j) % 23) as f64 / 7.0 - 1.5 + 1e-3 * (i + j) as f64;
        DMatrix::from_fn(n, n, |i, j| if i >= j { f(i, j) } else { f(j, i) })
    }

    #[test]
    fn the_packed_product_is_the_dense_product_on_every_isa_with_the_same_bits() {
        // Orders about the chunk boundaries (a pair's aligned start, an odd last column) and a
        // tail block's size.
        for n in [0usize, 1, 2, 3, 7, 8, 9, 10, 15, 16, 17, 18, 25, 64, 101, 215] {
            let a = matrix(n);
            let ap = packed(&a);
            assert_eq!(unpacked(&ap, n), a, "n = {n}: packing round trip");
            let q: Vec<f64> = (0..n).map(|i| ((i * 7) % 11) as f64 - 4.75).collect();
            let y0: Vec<f64> = (0..n).map(|i| 0.25 * i as f64 - 3.0).collect();
            let want = &a * nalgebra::DVector::from_column_slice(&q) + nalgebra::DVector::from_column_slice(&y0);
            let mut first: Option<Vec<f64>> = None;
            for isa in Isa::available() {
                let mut y = y0.clone();
                sym_mul_add(isa, &ap, &q, &mut y);
                // The dense product by nalgebra (another summation order): to rounding,
                // 1e-13 of the sum of the terms' magnitudes.
                for i in 0..n {
                    let scale: f64 = (0..n).map(|k| (a[(i, k)] * q[k]).abs()).sum::<f64>() + y0[i].abs();
                    assert!((y[i] - want[i]).abs() <= 1e-13 * scale.max(1.0), "n = {n}, {}: row {i}", isa.name());
                }
                match &first {
                    None => first = Some(y),
                    Some(f) => assert!(
                        f.iter().zip(&y).all(|(a, b)| a.to_bits() == b.to_bits()),
                        "n = {n}: {} differs in its bits from the baseline",
                        isa.name()
                    ),
                }
            }
        }
    }
}
