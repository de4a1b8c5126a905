//! The reduced tail's step system (tail.rs), dense block by block: the tail's matrices are dense
//! blocks (a block's kept Craig–Bampton coordinates) coupled only through a few entries between
//! their boundary coordinates, so the right-hand side M q₁ + C q₂ is a dense product per block
//! (column by column: contiguous, vectorised) and the effective matrix Â = K + a0 M + a1 C is
//! factored by an envelope (profile) Cholesky LLᵀ, stored by rows, with every block's interior
//! modes ordered before its boundary: a block's interior rows reach back to its own first
//! coordinate only, its boundary rows to the boundary of the block before (the fill stays in
//! that envelope), so the factor is each block's dense triangle plus a thin band, and a solve
//! is a dot product (forward) and an axpy (backward) per row over contiguous memory. M and C
//! are symmetric: their lower triangles packed, and M's block among a block's modes is I
//! (basis.rs), its diagonal alone. The same Newmark step as the sparse simplicial factor and
//! row gather over the same entries it replaced, to rounding: on 16 × 30 m (dt 2 ms) the
//! histories moved by at most 2.2e-8 of their peaks, as much as a mere change of the order of a
//! dot product's partial sums here moved them (1.9e-8: how far this step amplifies its rounding).
use nalgebra::DMatrix;

use crate::error::{Result, TtbiError};
use crate::fe::simd::multiversion;

/// A coupling between two tail coordinates of different blocks: (row, col, K, M, C entries).
pub(in crate::fe::stepper::window) type Coupling = (usize, usize, f64, f64, f64);

/// One block of the tail: its first coordinate, its order and its M and C (symmetric: the lower
/// triangle by columns, packed: column j's rows j..s); M's columns from `m_full` on hold their
/// diagonal only (the block's modes: Φᵀ M_II Φ = I, basis.rs, exactly zero off the diagonal).
struct Dense {
    off: usize,
    s: usize,
    m: Vec<f64>,
    m_full: usize,
    c: Vec<f64>,
}

/// The tail's M, C by blocks and couplings, and Â's envelope factor.
pub(in crate::fe::stepper::window) struct TailSystem {
    n: usize,
    blocks: Vec<Dense>,
    /// Couplings between blocks (both orders): (row, col, M, C).
    coup: Vec<(usize, usize, f64, f64)>,
    /// Position p of the factor's order holds coordinate `perm[p]`.
    perm: Vec<usize>,
    /// Row p of L: columns first[p]..=p at row_ptr[p].. (the diagonal last).
    first: Vec<usize>,
    row_ptr: Vec<usize>,
    l: Vec<f64>,
    work: Vec<f64>,
}

/// A block given to `TailSystem::new`: its first coordinate, its boundary's coordinates (the
/// first `nb`), and its coordinates' rows and columns `keep` of the matrices K, M, C.
pub(in crate::fe::stepper::window) struct BlockMats<'a> {
    pub off: usize,
    pub nb: usize,
    pub keep: &'a [usize],
    pub kmc: [&'a DMatrix<f64>; 3],
}

impl BlockMats<'_> {
    fn entry(&self, i: usize, j: usize) -> (f64, f64, f64) {
        let (ci, cj) = (self.keep[i], self.keep[j]);
        let [k, m, c] = self.kmc;
        (k[(ci, cj)], m[(ci, cj)], c[(ci, cj)])
    }
}

multiversion! { fn gather_isa<>(blocks: &[Dense], q1: &[f64], q2: &[f64], y: &mut [f64]) => gather_kernel }
multiversion! { fn solve_isa<>(l: &[f64], row_ptr: &[usize], first: &[usize], x: &mut [f64]) => solve_kernel }

/// y = M q₁ + C q₂ of every block.
#[inline(always)]
fn gather_kernel(blocks: &[Dense], q1: &[f64], q2: &[f64], y: &mut [f64]) {
    for b in blocks {
        let (off, s) = (b.off, b.s);
        let y = &mut y[off..off + s];
        y.iter_mut().for_each(|v| *v = 0.0);
        sym_mul_add(&b.m, b.m_full, &q1[off..off + s], y);
        sym_mul_add(&b.c, s, &q2[off..off + s], y);
    }
}

/// y += A q, A symmetric stored as `Dense::m`: column by column of the lower triangle, column
/// j below the diagonal adds its entries times q(j) to the rows below (axpy) and its entries
/// times q of those rows to row j (the upper triangle's row j: a dot product, eight partial
/// sums in a fixed order); columns from `full` on hold their diagonal only.
#[inline(always)]
fn sym_mul_add(a: &[f64], full: usize, q: &[f64], y: &mut [f64]) {
    let s = q.len();
    let mut p = 0;
    for j in 0..full {
        let len = s - j;
        let col = &a[p..p + len];
        p += len;
        let (below, qb) = (&col[1..], &q[j + 1..]);
        let up = dot(below, qb);
        let qj = q[j];
        for (yi, ai) in y[j + 1..].iter_mut().zip(below) {
            *yi += ai * qj;
        }
        y[j] += col[0] * qj + up;
    }
    for ((yj, aj), qj) in y[full..].iter_mut().zip(&a[p..]).zip(&q[full..]) {
        *yj += aj * qj;
    }
}

/// a · b with eight partial sums (a fixed order: the same bits on every ISA).
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len();
    let b = &b[..n];
    let mut acc = [0.0f64; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for w in 0..8 {
            acc[w] += x[w] * y[w];
        }
    }
    let mut s = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// x ← (L Lᵀ)⁻¹ x: forward by rows (dot products), backward by rows of L (axpys).
#[inline(always)]
fn solve_kernel(l: &[f64], row_ptr: &[usize], first: &[usize], x: &mut [f64]) {
    let n = first.len();
    for p in 0..n {
        let (f, r) = (first[p], &l[row_ptr[p]..row_ptr[p + 1]]);
        let len = p - f;
        x[p] = (x[p] - dot(&r[..len], &x[f..p])) / r[len];
    }
    for p in (0..n).rev() {
        let (f, r) = (first[p], &l[row_ptr[p]..row_ptr[p + 1]]);
        let len = p - f;
        let xp = x[p] / r[len];
        x[p] = xp;
        for (xi, li) in x[f..p].iter_mut().zip(&r[..len]) {
            *xi -= li * xp;
        }
    }
}

impl TailSystem {
    /// The system of tail blocks `blocks` (n coordinates in all) and couplings `coup`, with Â =
    /// K + a0 M + a1 C factored.
    pub(in crate::fe::stepper::window) fn new(
        n: usize,
        blocks: &[BlockMats<'_>],
        coup: &[Coupling],
        a0: f64,
        a1: f64,
    ) -> Result<TailSystem> {
        // The factor's order: each block's modes, then its boundary.
        let mut perm = Vec::with_capacity(n);
        let mut first = Vec::with_capacity(n);
        for b in blocks {
            let (start, s) = (perm.len(), b.keep.len());
            perm.extend((b.off + b.nb..b.off + s).chain(b.off..b.off + b.nb));
            first.extend(std::iter::repeat_n(start, s));
        }
        assert_eq!(perm.len(), n, "the tail's blocks cover its coordinates");
        let mut pos = vec![0usize; n];
        for (p, &c) in perm.iter().enumerate() {
            pos[c] = p;
        }
        for &(r, c, ..) in coup {
            let (pr, pc) = (pos[r], pos[c]);
            if pc < pr {
                first[pr] = first[pr].min(pc);
            }
        }
        let mut row_ptr = vec![0usize; n + 1];
        for p in 0..n {
            row_ptr[p + 1] = row_ptr[p] + p - first[p] + 1;
        }
        let mut l = vec![0.0; row_ptr[n]];
        let mut dense = Vec::with_capacity(blocks.len());
        for b in blocks {
            let s = b.keep.len();
            // M's columns of modes with no entry off the diagonal among the modes.
            let m_full = if (b.nb..s).all(|j| (b.nb..s).all(|i| i == j || b.entry(i, j).1 == 0.0)) { b.nb } else { s };
            let (mut m, mut c) = (Vec::with_capacity(s * (s + 1) / 2), Vec::with_capacity(s * (s + 1) / 2));
            for j in 0..s {
                for i in 0..s {
                    let (kk, mm, cc) = b.entry(i, j);
                    if i >= j {
                        if j < m_full || i == j {
                            m.push(mm);
                        }
                        c.push(cc);
                    }
                    let (pi, pj) = (pos[b.off + i], pos[b.off + j]);
                    if pj <= pi {
                        l[row_ptr[pi] + pj - first[pi]] += kk + a0 * mm + a1 * cc;
                    }
                }
            }
            dense.push(Dense { off: b.off, s, m, m_full, c });
        }
        let mut mc = Vec::with_capacity(coup.len());
        for &(r, c, kk, mm, cc) in coup {
            let (pr, pc) = (pos[r], pos[c]);
            if pc < pr {
                l[row_ptr[pr] + pc - first[pr]] += kk + a0 * mm + a1 * cc;
            }
            mc.push((r, c, mm, cc));
        }
        // Row-by-row Cholesky in the envelope.
        for p in 0..n {
            let fp = first[p];
            for j in fp..p {
                let f = fp.max(first[j]);
                let (rp, rj) = (row_ptr[p], row_ptr[j]);
                let s = dot(&l[rp + f - fp..rp + j - fp], &l[rj + f - first[j]..rj + j - first[j]]);
                let djj = l[rj + j - first[j]];
                l[rp + j - fp] = (l[rp + j - fp] - s) / djj;
            }
            let rp = row_ptr[p];
            let d = l[rp + p - fp] - dot(&l[rp..rp + p - fp], &l[rp..rp + p - fp]);
            if !(d > 0.0 && d.is_finite()) {
                return Err(TtbiError::Factorization(format!(
                    "the moving window's reduced tail K + a0 M + a1 C is not positive definite (pivot {d:e} at coordinate {})",
                    perm[p]
                )));
            }
            l[rp + p - fp] = d.sqrt();
        }
        Ok(TailSystem { n, blocks: dense, coup: mc, perm, first, row_ptr, l, work: vec![0.0; n] })
    }

    /// y = M q₁ + C q₂ (tail coordinates).
    pub(in crate::fe::stepper::window) fn gather(&self, q1: &[f64], q2: &[f64], y: &mut [f64]) {
        assert!(q1.len() == self.n && q2.len() == self.n && y.len() == self.n, "the tail's right-hand side: n");
        gather_isa(crate::fe::simd::isa(), &self.blocks, q1, q2, y);
        for &(r, c, m, cc) in &self.coup {
            y[r] += m * q1[c] + cc * q2[c];
        }
    }

    /// x ← Â⁻¹ x (tail coordinates).
    pub(in crate::fe::stepper::window) fn solve(&mut self, x: &mut [f64]) {
        assert_eq!(x.len(), self.n, "the tail's solve: n");
        for (w, &c) in self.work.iter_mut().zip(&self.perm) {
            *w = x[c];
        }
        solve_isa(crate::fe::simd::isa(), &self.l, &self.row_ptr, &self.first, &mut self.work);
        for (w, &c) in self.work.iter().zip(&self.perm) {
            x[c] = *w;
        }
    }
}

multiversion! {
    /// The probe DOFs' values of one tail block (tail.rs, `Tail::advance`): `out` = [T y, T ẏ,
    /// T ÿ] (three rows of np) of its rows T (np × k, by columns) of the basis.
    pub(in crate::fe::stepper::window) fn probe_sums<>(t: &[f64], np: usize, y: &[f64], yv: &[f64], ya: &[f64], out: &mut [f64]) => probe_sums_kernel
}

/// Each sum from +0 over the block's coordinates j in order (the products added one by one),
/// W probes at a time held in registers.
#[inline(always)]
fn probe_sums_kernel(t: &[f64], np: usize, y: &[f64], yv: &[f64], ya: &[f64], out: &mut [f64]) {
    assert!(t.len() == np * y.len() && yv.len() == y.len() && ya.len() == y.len() && out.len() == 3 * np);
    let mut i = 0;
    while i + 8 <= np {
        probe_lanes::<8>(t, np, i, [y, yv, ya], out);
        i += 8;
    }
    if i + 4 <= np {
        probe_lanes::<4>(t, np, i, [y, yv, ya], out);
        i += 4;
    }
    while i < np {
        probe_lanes::<1>(t, np, i, [y, yv, ya], out);
        i += 1;
    }
}

/// Probes i..i + W of `probe_sums`.
#[inline(always)]
fn probe_lanes<const W: usize>(t: &[f64], np: usize, i: usize, x: [&[f64]; 3], out: &mut [f64]) {
    let [y, yv, ya] = x;
    let (mut su, mut sv, mut sa) = ([0.0f64; W], [0.0f64; W], [0.0f64; W]);
    for (j, ((&yj, &vj), &aj)) in y.iter().zip(yv).zip(ya).enumerate() {
        let col: &[f64; W] = t[j * np + i..j * np + i + W].try_into().expect("W lanes");
        for l in 0..W {
            su[l] += col[l] * yj;
            sv[l] += col[l] * vj;
            sa[l] += col[l] * aj;
        }
    }
    out[i..i + W].copy_from_slice(&su);
    out[np + i..np + i + W].copy_from_slice(&sv);
    out[2 * np + i..2 * np + i + W].copy_from_slice(&sa);
}
