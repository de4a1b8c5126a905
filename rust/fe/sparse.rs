//! Sparse Cholesky (faer) factored once, simplicial LLᵀ with AMD ordering (on these very
//! sparse banded matrices faer's supernodal mode was 4× slower per solve; a hand-written
//! substitution over faer's factor ran half the instructions but no faster: the solve is
//! latency-bound — BENCHMARKS.md). The workspace is preallocated: solves allocate nothing.
//!
//! `solve_many_in_place` solves k right-hand sides stored interleaved (row-major n × k, entry
//! (i, m) at i·k + m) in one walk over the factor: the k values of a row are contiguous, so the
//! pattern's dependent loads are paid once for all k (the ensemble stepper's solve). Each
//! column sees exactly the operations of faer's one-column substitution in the same order, so
//! its result is bit-identical to `solve_in_place` (tested below).
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky, SymbolicCholeskyRaw,
    SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMat, Triplet};
use faer::{Conj, MatMut, Par, Side};

use crate::error::{Result, TtbiError};
use crate::fe::simd::{multiversion, Isa};

pub struct Cholesky {
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
    buffer: MemBuffer,
    n: usize,
    /// The simplicial factor L by columns (diagonal first in each column) and the fill-reducing
    /// permutation, for the multi-RHS substitution.
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    fwd: Vec<usize>,
    inv: Vec<usize>,
    /// n × k work space of the multi-RHS solve (grown on demand).
    work: Vec<f64>,
    acc: Vec<f64>,
}

impl Cholesky {
    /// Factor the symmetric positive definite matrix given by triplets (duplicates summed).
    /// `what` names the matrix in error messages.
    pub fn factor(n: usize, triplets: &[(usize, usize, f64)], what: &str) -> Result<Cholesky> {
        Self::factor_ordered(n, triplets, None, what)
    }

    /// `factor` with the rows in `order` (position → row, a permutation of 0..n) instead of AMD's
    /// (two_chains.rs: a moving window's).
    pub fn factor_ordered(
        n: usize,
        triplets: &[(usize, usize, f64)],
        order: Option<&[usize]>,
        what: &str,
    ) -> Result<Cholesky> {
        // Lower triangle only (faer reads the side it is told).
        let t: Vec<Triplet<usize, usize, f64>> =
            triplets.iter().filter(|(i, j, _)| i >= j).map(|&(i, j, v)| Triplet::new(i, j, v)).collect();
        let a = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &t)
            .map_err(|e| TtbiError::Factorization(format!("{what}: building the sparse matrix: {e:?}")))?;
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SIMPLICIAL,
            ..Default::default()
        };
        let inverse = match order {
            None => Vec::new(),
            Some(o) => {
                let mut inv = vec![usize::MAX; n];
                for (p, &r) in o.iter().enumerate() {
                    if r < n && inv[r] == usize::MAX {
                        inv[r] = p;
                    }
                }
                if o.len() != n || inv.contains(&usize::MAX) {
                    return Err(TtbiError::Factorization(format!(
                        "{what}: the order given is not a permutation of 0..{n}"
                    )));
                }
                inv
            }
        };
        let ordering = match order {
            None => SymmetricOrdering::Amd,
            Some(o) => SymmetricOrdering::Custom(faer::perm::PermRef::new_checked(o, &inverse, n)),
        };
        let symbolic = factorize_symbolic_cholesky(a.symbolic(), Side::Lower, ordering, params)
            .map_err(|e| TtbiError::Factorization(format!("{what}: symbolic analysis: {e:?}")))?;
        let mut values = vec![0.0; symbolic.len_val()];
        let par = Par::Seq;
        let mut fbuf = MemBuffer::new(symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()));
        symbolic
            .factorize_numeric_llt(&mut values, a.as_ref(), Side::Lower, LltRegularization::default(), par, MemStack::new(&mut fbuf), Default::default())
            .map_err(|_| TtbiError::Factorization(format!("{what} is not positive definite: check that every deck is supported and every stiffness is positive")))?;
        let buffer = MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(1, par));
        let (col_ptr, row_idx) = match symbolic.raw() {
            SymbolicCholeskyRaw::Simplicial(s) => (s.col_ptr().to_vec(), s.row_idx().to_vec()),
            SymbolicCholeskyRaw::Supernodal(_) => {
                return Err(TtbiError::Factorization(format!("{what}: expected a simplicial factor")))
            }
        };
        let (fwd, inv) = match symbolic.perm() {
            Some(p) => (p.arrays().0.to_vec(), p.arrays().1.to_vec()),
            None => ((0..n).collect(), (0..n).collect()),
        };
        // The substitution below relies on: the diagonal first in each column, every other row
        // index below it and < n.
        let ok = col_ptr.len() == n + 1
            && col_ptr[n] == values.len()
            && (0..n).all(|j| {
                let (a, b) = (col_ptr[j], col_ptr[j + 1]);
                a < b && row_idx[a] == j && row_idx[a + 1..b].iter().all(|&i| i > j && i < n)
            });
        if !ok {
            return Err(TtbiError::Factorization(format!("{what}: unexpected factor layout")));
        }
        Ok(Cholesky { symbolic, values, buffer, n, col_ptr, row_idx, fwd, inv, work: Vec::new(), acc: Vec::new() })
    }

    /// X ← A⁻¹ X for k right-hand sides interleaved in `x` (entry (i, m) at i·k + m).
    /// Per column: the operations of faer's simplicial LLᵀ solve, in its order.
    pub fn solve_many_in_place(&mut self, x: &mut [f64], k: usize) {
        self.solve_many_with(crate::fe::simd::isa(), x, k)
    }

    /// `solve_many_in_place` with the kernels compiled for `isa` (the same bits on every ISA).
    pub(crate) fn solve_many_with(&mut self, isa: Isa, x: &mut [f64], k: usize) {
        let n = self.n;
        assert_eq!(x.len(), n * k, "right-hand sides: n × k");
        if k == 0 {
            return;
        }
        self.work.resize(n * k, 0.0);
        self.acc.resize(k, 0.0);
        let (w, acc) = (&mut self.work[..n * k], &mut self.acc[..k]);
        permute_rows(w, x, &self.fwd, k);
        let (cp, ri, lv) = (&self.col_ptr, &self.row_idx, &self.values);
        // Fixed widths for the usual k let the compiler keep a row in registers; the same
        // operations per column either way.
        match k {
            2 => substitute_isa::<2>(isa, cp, ri, lv, w),
            4 => substitute_isa::<4>(isa, cp, ri, lv, w),
            8 => substitute_isa::<8>(isa, cp, ri, lv, w),
            16 => substitute_isa::<16>(isa, cp, ri, lv, w),
            32 => substitute_isa::<32>(isa, cp, ri, lv, w),
            _ => substitute_dyn(cp, ri, lv, w, acc, k),
        }
        permute_rows(x, w, &self.inv, k);
    }

    /// x ← A⁻¹ x
    pub fn solve_in_place(&mut self, x: &mut [f64]) {
        let llt = LltRef::new(&self.symbolic, &self.values);
        let rhs = MatMut::from_column_major_slice_mut(x, self.n, 1);
        llt.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(&mut self.buffer));
    }

    pub fn n(&self) -> usize {
        self.n
    }

    /// The simplicial factor L by columns (col_ptr, row_idx, values: the diagonal first in each
    /// column, the other rows below it) and the fill-reducing permutation (row i of the
    /// permuted system is row perm[i] of the original), for kernels that substitute with it
    /// (step_solve.rs).
    pub(crate) fn parts(&self) -> (&[usize], &[usize], &[f64], &[usize]) {
        (&self.col_ptr, &self.row_idx, &self.values, &self.fwd)
    }
    /// Non-zeros of the factor L.
    pub fn factor_nnz(&self) -> usize {
        self.values.len()
    }
}

multiversion! { fn substitute_isa<const W: usize>(cp: &[usize], ri: &[usize], lv: &[f64], w: &mut [f64]) => substitute }

/// L Lᵀ x = b for k = W interleaved right-hand sides (see `Cholesky::solve_many_in_place`).
#[inline(always)]
fn substitute<const W: usize>(cp: &[usize], ri: &[usize], lv: &[f64], w: &mut [f64]) {
    let n = cp.len() - 1;
    let row = |w: &[f64], i: usize| -> [f64; W] { w[i * W..(i + 1) * W].try_into().expect("row of W values") };
    // L y = b: column j scales row j, then updates the rows below it.
    for j in 0..n {
        let (p0, p1) = (cp[j], cp[j + 1]);
        let d = lv[p0].recip();
        let mut xj = row(w, j);
        for v in xj.iter_mut() {
            *v *= d;
        }
        w[j * W..(j + 1) * W].copy_from_slice(&xj);
        for p in p0 + 1..p1 {
            let (i, l) = (ri[p], lv[p]);
            let mut xi = row(w, i);
            for (a, b) in xi.iter_mut().zip(xj.iter()) {
                *a -= l * *b;
            }
            w[i * W..(i + 1) * W].copy_from_slice(&xi);
        }
    }
    // Lᵀ x = y: row j gathers the rows below it (in reverse storage order), then scales.
    for j in (0..n).rev() {
        let (p0, p1) = (cp[j], cp[j + 1]);
        let mut acc = [0.0f64; W];
        for p in (p0 + 1..p1).rev() {
            let (i, l) = (ri[p], lv[p]);
            let xi = row(w, i);
            for (a, b) in acc.iter_mut().zip(xi.iter()) {
                *a += l * *b;
            }
        }
        let d = lv[p0].recip();
        let mut xj = row(w, j);
        for (v, a) in xj.iter_mut().zip(acc.iter()) {
            *v = (*v - *a) * d;
        }
        w[j * W..(j + 1) * W].copy_from_slice(&xj);
    }
}

/// `substitute` for any k.
fn substitute_dyn(cp: &[usize], ri: &[usize], lv: &[f64], w: &mut [f64], acc: &mut [f64], k: usize) {
    let n = cp.len() - 1;
    // L y = b: column j scales row j, then updates the rows below it.
    for j in 0..n {
        let (p0, p1) = (cp[j], cp[j + 1]);
        let d = lv[p0].recip();
        let (head, tail) = w.split_at_mut((j + 1) * k);
        let xj = &mut head[j * k..];
        for v in xj.iter_mut() {
            *v *= d;
        }
        for p in p0 + 1..p1 {
            let (i, l) = (ri[p] - j - 1, lv[p]);
            for (a, b) in tail[i * k..(i + 1) * k].iter_mut().zip(xj.iter()) {
                *a -= l * *b;
            }
        }
    }
    // Lᵀ x = y: row j gathers the rows below it (in reverse storage order), then scales.
    for j in (0..n).rev() {
        let (p0, p1) = (cp[j], cp[j + 1]);
        acc.iter_mut().for_each(|a| *a = 0.0);
        let (head, tail) = w.split_at_mut((j + 1) * k);
        for p in (p0 + 1..p1).rev() {
            let (i, l) = (ri[p] - j - 1, lv[p]);
            for (a, b) in acc.iter_mut().zip(&tail[i * k..(i + 1) * k]) {
                *a += l * *b;
            }
        }
        let d = lv[p0].recip();
        for (v, a) in head[j * k..].iter_mut().zip(acc.iter()) {
            *v = (*v - *a) * d;
        }
    }
}

/// dst row i ← src row p[i] (rows of k values). Fixed-width copies for the common k: a
/// slice copy of a runtime length is a memmove call per row, measurable at n calls per solve.
fn permute_rows(dst: &mut [f64], src: &[f64], p: &[usize], k: usize) {
    fn fixed<const W: usize>(dst: &mut [f64], src: &[f64], p: &[usize]) {
        for (d, &f) in dst.chunks_exact_mut(W).zip(p) {
            let s: &[f64; W] = src[f * W..(f + 1) * W].try_into().expect("row of W values");
            let d: &mut [f64; W] = d.try_into().expect("row of W values");
            *d = *s;
        }
    }
    match k {
        1 => fixed::<1>(dst, src, p),
        2 => fixed::<2>(dst, src, p),
        4 => fixed::<4>(dst, src, p),
        8 => fixed::<8>(dst, src, p),
        16 => fixed::<16>(dst, src, p),
        32 => fixed::<32>(dst, src, p),
        _ => {
            for (i, &f) in p.iter().enumerate() {
                dst[i * k..(i + 1) * k].copy_from_slice(&src[f * k..(f + 1) * k]);
            }
        }
    }
}

/// Test helper: for each k, k right-hand sides value(i, m) solved interleaved give every column
/// bit for bit what the one-column solve gives.
#[cfg(test)]
pub(crate) fn assert_solve_many_is_bitwise(
    ch: &mut Cholesky,
    n: usize,
    ks: &[usize],
    value: impl Fn(usize, usize) -> f64,
) {
    for (&k, isa) in ks.iter().flat_map(|k| Isa::available().into_iter().map(move |i| (k, i))) {
        let mut xs = vec![0.0; n * k];
        for m in 0..k {
            for i in 0..n {
                xs[i * k + m] = value(i, m);
            }
        }
        ch.solve_many_with(isa, &mut xs, k);
        for m in 0..k {
            let mut c: Vec<f64> = (0..n).map(|i| value(i, m)).collect();
            ch.solve_in_place(&mut c);
            for i in 0..n {
                assert_eq!(xs[i * k + m].to_bits(), c[i].to_bits(), "{isa:?}, k = {k}, column {m}, row {i}");
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_tridiagonal_system() {
        // -x_{i-1} + 2.5 x_i - x_{i+1} = b_i; check the residual of the returned solution.
        let n = 50;
        let mut t = Vec::new();
        for i in 0..n {
            t.push((i, i, 2.5));
            if i > 0 {
                t.push((i, i - 1, -1.0));
                t.push((i - 1, i, -1.0));
            }
        }
        let mut ch = Cholesky::factor(n, &t, "test").unwrap();
        let b: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let mut x = b.clone();
        ch.solve_in_place(&mut x);
        for i in 0..n {
            let mut r = 2.5 * x[i];
            if i > 0 {
                r -= x[i - 1];
            }
            if i + 1 < n {
                r -= x[i + 1];
            }
            assert!((r - b[i]).abs() < 1e-12);
        }
        // The interleaved multi-RHS solve gives every column bit for bit what faer's one-column
        // solve gives (same operations, same order), for any k.
        assert_solve_many_is_bitwise(&mut ch, n, &[1, 2, 3, 5, 8, 17], |i, m| {
            ((i * 7 + m * 3) as f64).cos() * (m + 1) as f64
        });
        let bad = vec![(0, 0, -1.0)];
        assert!(Cholesky::factor(1, &bad, "bad").is_err());
    }

    #[test]
    fn a_factor_in_a_given_order_solves_the_system_and_keeps_the_order() {
        // A pentadiagonal SPD matrix, in the order of two_chains.rs (and a reversed one): the
        // residual of the solution, and the permutation the factor reports is the one given.
        let n = 1200;
        let mut t = Vec::new();
        for i in 0..n {
            t.push((i, i, 6.0 + (i % 5) as f64));
            for (d, v) in [(1, -1.5), (2, -0.7)] {
                if i >= d {
                    t.push((i, i - d, v));
                    t.push((i - d, i, v));
                }
            }
        }
        let two = crate::fe::two_chains::two_chains(n, t.iter().map(|&(i, j, _)| (i, j)), 8).unwrap();
        let rev: Vec<usize> = (0..n).rev().collect();
        for order in [two, rev] {
            let mut ch = Cholesky::factor_ordered(n, &t, Some(&order), "ordered").unwrap();
            assert_eq!(ch.parts().3, &order[..]);
            let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.3).sin()).collect();
            let mut x = b.clone();
            ch.solve_in_place(&mut x);
            let mut r = b.clone();
            for &(i, j, v) in &t {
                r[i] -= v * x[j];
            }
            assert!(r.iter().all(|e| e.abs() < 1e-12), "residual");
        }
        let not_a_permutation: Vec<usize> = (0..n).map(|i| i / 2).collect();
        assert!(Cholesky::factor_ordered(n, &t, Some(&not_a_permutation), "bad order").is_err());
    }
}

#[cfg(test)]
mod multi_rhs_tests {
    use super::*;

    #[test]
    fn multi_rhs_solve_is_bitwise_the_one_column_solve_on_a_filled_factor() {
        // A scrambled 12 × 12 grid Laplacian (+0.1 I): AMD permutes it and the factor fills in,
        // so permutation, several entries per column and both sweeps are exercised.
        let (g, n) = (12usize, 144usize);
        let id = |r: usize, c: usize| (r * g + c) * 37 % n; // 37 is coprime to 144: a permutation
        let mut t = Vec::new();
        for r in 0..g {
            for c in 0..g {
                let i = id(r, c);
                t.push((i, i, 4.1));
                if r + 1 < g {
                    let j = id(r + 1, c);
                    t.push((i, j, -1.0));
                    t.push((j, i, -1.0));
                }
                if c + 1 < g {
                    let j = id(r, c + 1);
                    t.push((i, j, -1.0));
                    t.push((j, i, -1.0));
                }
            }
        }
        let mut ch = Cholesky::factor(n, &t, "grid").unwrap();
        assert!(ch.factor_nnz() > 2 * n, "fill-in expected");
        assert_solve_many_is_bitwise(&mut ch, n, &[1, 4, 7, 16], |i, m| ((i * 13 + m * 5) as f64 * 0.37).sin());
    }
}
