//! The reduced tail's step system (tail.rs), block by block. The tail's matrices are dense blocks
//! (a block's kept Craig–Bampton coordinates: its boundary, then its fixed-interface modes)
//! coupled only through a few entries between their boundary coordinates. Each block's modes are
//! condensed onto its boundary (static condensation of the step's effective matrix
//! Â = K + a0 M + a1 C): per block H = Â_II⁻¹ (explicit, symmetric, packed), W = H Â_IB and
//! S = Â_BB − Â_BI W. The boundary coordinates of all blocks form a small envelope (profile)
//! system of the S's and the couplings, factored LLᵀ. A solve is then, per block, one product by H (a single pass over
//! it, the block's data together in cache), the boundary system, and x_I = H r_I − W x_B.
//!
//! The step's right-hand side M q₁ + C q₂ need not be formed among a block's modes: there M = I
//! and K = Ω² (diagonal, basis.rs), so C = (Â − K − a0 M)/a1 and
//! Â_II⁻¹ (M_II q₁ + C_II q₂) = q₂/a1 + H (M_II q₁ − (K_II + a0 M_II) q₂ / a1):
//! the dense C_II is never read in the step (a block whose modes' M or K is not diagonal forms
//! it, packed). Measured (perf, 64 × 30 m, the seed train at 80 km/h): with an envelope factor
//! of the whole tail, its two substitutions and the product by C were 31 % of the passage; they
//! read the factor twice and C once, both the size of H.
use std::rc::Rc;

use nalgebra::DMatrix;

use crate::error::{Result, TtbiError};
use crate::fe::lanes::dot;
use crate::fe::packed::{packed, sym_mul_add, unpacked};
use crate::fe::simd::{multiversion, Isa};

/// A coupling between two tail coordinates of different blocks: (row, col, K, M, C entries).
pub(in crate::fe::stepper::window) type Coupling = (usize, usize, f64, f64, f64);

/// A block given to `BlockStep::new`: its boundary's coordinates (the first `nb`), and its
/// coordinates' rows and columns `keep` of the matrices K, M, C.
pub(in crate::fe::stepper::window) struct BlockMats<'a> {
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

/// How a block's modes' own share of M q₁ + C q₂ enters its interior solve.
enum Inner {
    /// M_II and K_II diagonal: H (m ∘ q₁ − dk ∘ q₂) + q₂ / a1, dk = (K_ii + a0 M_ii)/a1.
    Diagonal { m: Vec<f64>, dk: Vec<f64> },
    /// Otherwise: H (M_II q₁ + C_II q₂), M_II and C_II packed (lower triangle by columns).
    Dense { m: Vec<f64>, c: Vec<f64> },
}

/// One block's condensed step: everything a step reads of it, for a Newmark step (a0, a1).
pub(in crate::fe::stepper::window) struct BlockStep {
    nb: usize,
    ni: usize,
    a01: (f64, f64),
    /// H = Â_II⁻¹, packed (column j's rows j..ni).
    h: Vec<f64>,
    /// W = H Â_IB, by columns (ni each).
    w: Vec<f64>,
    /// The boundary rows of M and C over all the block's coordinates (nb rows of nb + ni, by
    /// rows), and of Â over its modes (nb rows of ni).
    mb: Vec<f64>,
    cb: Vec<f64>,
    ab: Vec<f64>,
    /// S = Â_BB − Â_BI W and Â_BB (nb × nb by columns).
    schur: Vec<f64>,
    a_bb: Vec<f64>,
    inner: Inner,
}

impl BlockStep {
    /// The condensed step of block `b` with Â = K + a0 M + a1 C.
    pub(in crate::fe::stepper::window) fn new(b: &BlockMats<'_>, a0: f64, a1: f64) -> Result<BlockStep> {
        let (s, nb) = (b.keep.len(), b.nb);
        let ni = s - nb;
        let ah = |i: usize, j: usize| {
            let (k, m, c) = b.entry(i, j);
            k + a0 * m + a1 * c
        };
        let a_ii = DMatrix::from_fn(ni, ni, |i, j| ah(nb + i, nb + j));
        let a_ib = DMatrix::from_fn(ni, nb, |i, j| ah(nb + i, j));
        let chol = a_ii.cholesky().ok_or_else(|| {
            TtbiError::Factorization(
                "the moving window's reduced tail K + a0 M + a1 C is not positive definite among a block's modes"
                    .to_string(),
            )
        })?;
        let h = chol.inverse();
        let a_bb = DMatrix::from_fn(nb, nb, &ah);
        let rows = |pick: fn((f64, f64, f64)) -> f64| -> Vec<f64> {
            (0..nb).flat_map(|i| (0..s).map(move |j| (i, j))).map(|(i, j)| pick(b.entry(i, j))).collect()
        };
        let (mb, cb) = (rows(|e| e.1), rows(|e| e.2));
        let ab = (0..nb).flat_map(|i| (0..ni).map(move |j| (i, j))).map(|(i, j)| ah(i, nb + j)).collect();
        let off_diagonal_zero = (0..ni).all(|j| {
            (0..ni).all(|i| {
                let (k, m, _) = b.entry(nb + i, nb + j);
                i == j || (k == 0.0 && m == 0.0)
            })
        });
        let inner = if off_diagonal_zero {
            let m: Vec<f64> = (0..ni).map(|i| b.entry(nb + i, nb + i).1).collect();
            let dk = (0..ni).map(|i| (b.entry(nb + i, nb + i).0 + a0 * m[i]) / a1).collect();
            Inner::Diagonal { m, dk }
        } else {
            let pick =
                |w: usize| DMatrix::from_fn(ni, ni, |i, j| [b.entry(nb + i, nb + j).1, b.entry(nb + i, nb + j).2][w]);
            Inner::Dense { m: packed(&pick(0)), c: packed(&pick(1)) }
        };
        Ok(BlockStep::of(h, &a_ib, a_bb, (a0, a1), [mb, cb, ab], inner))
    }

    /// The step of H (Â_II⁻¹, symmetrised here), Â_IB and Â_BB: W = H Â_IB, S = Â_BB − Â_BI W;
    /// the boundary rows `rows` (M, C over the block, Â over its modes) and the modes' `inner`.
    fn of(
        h: DMatrix<f64>,
        a_ib: &DMatrix<f64>,
        a_bb: DMatrix<f64>,
        a01: (f64, f64),
        rows: [Vec<f64>; 3],
        inner: Inner,
    ) -> BlockStep {
        let h = (&h + h.transpose()) * 0.5;
        let w = &h * a_ib;
        let sm = &a_bb - a_ib.transpose() * &w;
        let sm = (&sm + sm.transpose()) * 0.5;
        let [mb, cb, ab] = rows;
        BlockStep {
            nb: a_ib.ncols(),
            ni: a_ib.nrows(),
            a01,
            h: packed(&h),
            w: w.as_slice().to_vec(),
            mb,
            cb,
            ab,
            schur: sm.as_slice().to_vec(),
            a_bb: a_bb.as_slice().to_vec(),
            inner,
        }
    }

    /// The condensed step of this block without its modes `out` (indices among its modes,
    /// sorted): the inverse of Â_II's remaining rows and columns from H's by the Schur complement
    /// H_KK − H_KO H_OO⁻¹ H_OK (|K|² |O| operations instead of |K|³ for a new inverse: a block
    /// next to the window leaves out a few of its ~200 modes at each pruning).
    pub(in crate::fe::stepper::window) fn without(&self, out: &[usize]) -> Result<BlockStep> {
        let (nb, ni) = (self.nb, self.ni);
        let keep: Vec<usize> = (0..ni).filter(|i| out.binary_search(i).is_err()).collect();
        let (nk, no) = (keep.len(), out.len());
        let h = unpacked(&self.h, ni);
        let h_oo = DMatrix::from_fn(no, no, |i, j| h[(out[i], out[j])]);
        let h_ok = DMatrix::from_fn(no, nk, |i, j| h[(out[i], keep[j])]);
        let chol = h_oo.cholesky().ok_or_else(|| {
            TtbiError::Factorization("the moving window's reduced tail: a block's modes left out".to_string())
        })?;
        let x = chol.solve(&h_ok);
        let hk = DMatrix::from_fn(nk, nk, |i, j| h[(keep[i], keep[j])]) - h_ok.transpose() * x;
        let a_kb = DMatrix::from_fn(nk, nb, |i, j| self.ab[j * ni + keep[i]]);
        let a_bb = DMatrix::from_column_slice(nb, nb, &self.a_bb);
        let (s_old, s_new) = (nb + ni, nb + nk);
        let cols = |j: usize| (0..nb).chain(keep.iter().map(|&i| nb + i)).map(move |c| j * s_old + c);
        let mb = (0..nb).flat_map(cols).map(|p| self.mb[p]).collect::<Vec<f64>>();
        let cb = (0..nb).flat_map(cols).map(|p| self.cb[p]).collect::<Vec<f64>>();
        debug_assert_eq!(mb.len(), nb * s_new);
        let ab: Vec<f64> = (0..nb).flat_map(|j| keep.iter().map(move |&i| self.ab[j * ni + i])).collect();
        let inner = match &self.inner {
            Inner::Diagonal { m, dk } => {
                Inner::Diagonal { m: keep.iter().map(|&i| m[i]).collect(), dk: keep.iter().map(|&i| dk[i]).collect() }
            }
            Inner::Dense { m, c } => {
                let sub = |a: &[f64]| {
                    let a = unpacked(a, ni);
                    packed(&DMatrix::from_fn(nk, nk, |i, j| a[(keep[i], keep[j])]))
                };
                Inner::Dense { m: sub(m), c: sub(c) }
            }
        };
        Ok(BlockStep::of(hk, &a_kb, a_bb, self.a01, [mb, cb, ab], inner))
    }

    /// Whether it was made for the step (a0, a1).
    pub(in crate::fe::stepper::window) fn is_for(&self, a0: f64, a1: f64) -> bool {
        self.a01 == (a0, a1)
    }

    /// Its order (boundary and modes).
    pub(in crate::fe::stepper::window) fn size(&self) -> usize {
        self.nb + self.ni
    }
}

/// The tail's blocks and couplings, and the boundary system's envelope factor.
pub(in crate::fe::stepper::window) struct TailSystem {
    n: usize,
    /// (first coordinate, condensed step) of every block.
    blocks: Vec<(usize, Rc<BlockStep>)>,
    a1: f64,
    /// Couplings between blocks (both orders): (row's position in the boundary system, col, M, C).
    coup: Vec<(usize, usize, f64, f64)>,
    /// Position p of the boundary system holds tail coordinate `bnd[p]`.
    bnd: Vec<usize>,
    /// Row p of L: columns first[p]..=p at row_ptr[p].. (the diagonal last).
    first: Vec<usize>,
    row_ptr: Vec<usize>,
    l: Vec<f64>,
    /// Scratch: the boundary system's right-hand side, and one block's interior.
    work: Vec<f64>,
    t: Vec<f64>,
}

multiversion! { fn interior_isa<>(kernels: Isa, b: &BlockStep, a1: f64, q: Option<(&[f64], &[f64])>, t: &mut [f64], x: &mut [f64]) => interior_kernel }
multiversion! { fn solve_isa<>(kernels: Isa, l: &[f64], row_ptr: &[usize], first: &[usize], x: &mut [f64]) => solve_kernel }
multiversion! { fn back_isa<>(b: &BlockStep, xb: &[f64], xi: &mut [f64]) => back_kernel }

/// One block's interior solve g_I = Â_II⁻¹ r_I and its boundary rows' right-hand side condensed,
/// in place in the block's slice x (on entry the extra right-hand side; on exit g_I in the
/// interior and r_B − Â_BI g_I on the boundary); with q = (q₁, q₂) of the block's coordinates
/// the right-hand side M q₁ + C q₂ added (`Inner`). t: scratch of ni; `kernels`: the ISA of the
/// packed products and the dot products (packed.rs, lanes.rs).
#[inline(always)]
fn interior_kernel(kernels: Isa, b: &BlockStep, a1: f64, q: Option<(&[f64], &[f64])>, t: &mut [f64], x: &mut [f64]) {
    let (nb, ni, s) = (b.nb, b.ni, b.nb + b.ni);
    let (xb, xi) = x.split_at_mut(nb);
    t.copy_from_slice(xi);
    if let Some((q1, q2)) = q {
        let (q1b, q1i) = q1.split_at(nb);
        let (q2b, q2i) = q2.split_at(nb);
        match &b.inner {
            Inner::Diagonal { m, dk } => {
                for i in 0..ni {
                    t[i] += m[i] * q1i[i] - dk[i] * q2i[i];
                }
            }
            Inner::Dense { m, c } => {
                sym_mul_add(kernels, m, q1i, t);
                sym_mul_add(kernels, c, q2i, t);
            }
        }
        // M_IB q₁_B + C_IB q₂_B: the boundary rows' interior entries, as columns.
        for j in 0..nb {
            let (mr, cr) = (&b.mb[j * s + nb..(j + 1) * s], &b.cb[j * s + nb..(j + 1) * s]);
            let (a, c) = (q1b[j], q2b[j]);
            for ((ti, mi), ci) in t.iter_mut().zip(mr).zip(cr) {
                *ti += mi * a + ci * c;
            }
        }
        for (j, x) in xb.iter_mut().enumerate() {
            *x += dot(kernels, &b.mb[j * s..(j + 1) * s], q1) + dot(kernels, &b.cb[j * s..(j + 1) * s], q2);
        }
        match &b.inner {
            Inner::Diagonal { .. } => xi.iter_mut().zip(q2i).for_each(|(x, q)| *x = q / a1),
            Inner::Dense { .. } => xi.iter_mut().for_each(|x| *x = 0.0),
        }
    } else {
        xi.iter_mut().for_each(|x| *x = 0.0);
    }
    sym_mul_add(kernels, &b.h, t, xi);
    for (j, x) in xb.iter_mut().enumerate() {
        *x -= dot(kernels, &b.ab[j * ni..(j + 1) * ni], xi);
    }
}

/// x_I ← g_I − W x_B.
#[inline(always)]
fn back_kernel(b: &BlockStep, xb: &[f64], xi: &mut [f64]) {
    let ni = b.ni;
    for (j, &x) in xb.iter().enumerate() {
        for (v, w) in xi.iter_mut().zip(&b.w[j * ni..(j + 1) * ni]) {
            *v -= w * x;
        }
    }
}

/// x ← (L Lᵀ)⁻¹ x: forward by rows (dot products, with the lanes of `kernels`), backward by rows
/// of L (axpys).
#[inline(always)]
fn solve_kernel(kernels: Isa, l: &[f64], row_ptr: &[usize], first: &[usize], x: &mut [f64]) {
    let n = first.len();
    for p in 0..n {
        let (f, r) = (first[p], &l[row_ptr[p]..row_ptr[p + 1]]);
        let len = p - f;
        x[p] = (x[p] - dot(kernels, &r[..len], &x[f..p])) / r[len];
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
    /// The system of tail blocks `blocks` ((first coordinate, condensed step), n coordinates in
    /// all) and couplings `coup` (between boundary coordinates), its boundary system factored.
    pub(in crate::fe::stepper::window) fn new(
        n: usize,
        blocks: Vec<(usize, Rc<BlockStep>)>,
        coup: &[Coupling],
        a0: f64,
        a1: f64,
    ) -> Result<TailSystem> {
        assert_eq!(blocks.iter().map(|b| b.1.size()).sum::<usize>(), n, "the tail's blocks cover its coordinates");
        // The couplings and the interior's q₂/a1 are the step (a0, a1) the blocks were made for.
        if let Some((_, b)) = blocks.iter().find(|b| !b.1.is_for(a0, a1)) {
            return Err(TtbiError::Factorization(format!(
                "the moving window's reduced tail: a block made for the step (a0, a1) = {:?}, not ({a0:e}, {a1:e})",
                b.a01
            )));
        }
        // The boundary system's order: every block's boundary, block by block.
        let mut bnd = Vec::new();
        let mut first = Vec::new();
        let mut pos = vec![usize::MAX; n];
        for (off, b) in &blocks {
            let start = bnd.len();
            for (c, p) in pos.iter_mut().enumerate().skip(*off).take(b.nb) {
                *p = bnd.len();
                bnd.push(c);
                first.push(start);
            }
        }
        let nbs = bnd.len();
        let at = |c: usize| {
            let p = pos[c];
            assert!(p != usize::MAX, "a coupling between boundary coordinates");
            p
        };
        for &(r, c, ..) in coup {
            let (pr, pc) = (at(r), at(c));
            if pc < pr {
                first[pr] = first[pr].min(pc);
            }
        }
        let mut row_ptr = vec![0usize; nbs + 1];
        for p in 0..nbs {
            row_ptr[p + 1] = row_ptr[p] + p - first[p] + 1;
        }
        let mut l = vec![0.0; row_ptr[nbs]];
        let isa = crate::fe::simd::isa();
        for (off, b) in &blocks {
            for j in 0..b.nb {
                for i in j..b.nb {
                    let (pi, pj) = (pos[off + i], pos[off + j]);
                    l[row_ptr[pi] + pj - first[pi]] += b.schur[j * b.nb + i];
                }
            }
        }
        let mut mc = Vec::with_capacity(coup.len());
        for &(r, c, kk, mm, cc) in coup {
            let (pr, pc) = (at(r), at(c));
            if pc < pr {
                l[row_ptr[pr] + pc - first[pr]] += kk + a0 * mm + a1 * cc;
            }
            mc.push((pr, c, mm, cc));
        }
        // Row-by-row Cholesky in the envelope.
        for p in 0..nbs {
            let fp = first[p];
            for j in fp..p {
                let f = fp.max(first[j]);
                let (rp, rj) = (row_ptr[p], row_ptr[j]);
                let s = dot(isa, &l[rp + f - fp..rp + j - fp], &l[rj + f - first[j]..rj + j - first[j]]);
                let djj = l[rj + j - first[j]];
                l[rp + j - fp] = (l[rp + j - fp] - s) / djj;
            }
            let rp = row_ptr[p];
            let d = l[rp + p - fp] - dot(isa, &l[rp..rp + p - fp], &l[rp..rp + p - fp]);
            if !(d > 0.0 && d.is_finite()) {
                return Err(TtbiError::Factorization(format!(
                    "the moving window's reduced tail K + a0 M + a1 C is not positive definite (pivot {d:e} at coordinate {})",
                    bnd[p]
                )));
            }
            l[rp + p - fp] = d.sqrt();
        }
        let ni_max = blocks.iter().map(|b| b.1.ni).max().unwrap_or(0);
        Ok(TailSystem { n, blocks, a1, coup: mc, bnd, first, row_ptr, l, work: vec![0.0; nbs], t: vec![0.0; ni_max] })
    }

    /// x ← Â⁻¹ (M q₁ + C q₂ + x) (tail coordinates): the step's solve with its right-hand side.
    pub(in crate::fe::stepper::window) fn gather_solve(&mut self, q1: &[f64], q2: &[f64], x: &mut [f64]) {
        assert!(q1.len() == self.n && q2.len() == self.n, "the tail's right-hand side: n");
        self.run(Some((q1, q2)), x);
    }

    /// x ← Â⁻¹ x (tail coordinates).
    pub(in crate::fe::stepper::window) fn solve(&mut self, x: &mut [f64]) {
        self.run(None, x);
    }

    fn run(&mut self, q: Option<(&[f64], &[f64])>, x: &mut [f64]) {
        assert_eq!(x.len(), self.n, "the tail's solve: n");
        let isa = crate::fe::simd::isa();
        for (off, b) in &self.blocks {
            let r = *off..off + b.size();
            let qb = q.map(|(q1, q2)| (&q1[r.clone()], &q2[r.clone()]));
            interior_isa(isa, isa, b, self.a1, qb, &mut self.t[..b.ni], &mut x[r]);
        }
        for (w, &c) in self.work.iter_mut().zip(&self.bnd) {
            *w = x[c];
        }
        if let Some((q1, q2)) = q {
            for &(pr, c, m, cc) in &self.coup {
                self.work[pr] += m * q1[c] + cc * q2[c];
            }
        }
        solve_isa(isa, isa, &self.l, &self.row_ptr, &self.first, &mut self.work);
        for (w, &c) in self.work.iter().zip(&self.bnd) {
            x[c] = *w;
        }
        for (off, b) in &self.blocks {
            let (xb, xi) = x[*off..off + b.size()].split_at_mut(b.nb);
            back_isa(isa, b, xb, xi);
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
