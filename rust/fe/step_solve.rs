//! A run's step solve u* = K̂⁻¹ (M q₁ + C q₂ − B_p F_p) in one walk: the Newmark right-hand side
//! is gathered row by row inside the forward substitution, just before the row is eliminated,
//! and the inverse permutation is written by the backward substitution.
//!
//! Why: the substitution is latency-bound (each row waits on the rows it depends on: sparse.rs),
//! the gather throughput-bound and independent of the substitution; in one loop the
//! processor runs the gather of the next rows while a row waits. Measured on the seed case
//! (2 778 DOFs, 14 170 entries of M and C, 9 292 of L; `cargo bench --bench step_solve`, one
//! process, best of 30 × 200 calls, two runs): the gather 9.7–9.9 µs then faer's solve
//! 28.4–28.5 µs, 38.5–38.9 µs in all; fused 31.3–31.6 µs. Of that, this substitution with a
//! one-entry gather per row takes 25.7–25.9 µs (u32 indices, the two permutation passes folded
//! in); the floor of benches/bench_floor.py stays faer's solve (BENCHMARKS.md says both).
//!
//! Unit-load columns (stepper/columns.rs) ride along as further lanes (`solve_and_columns`):
//! one column costs 1.1–1.3 µs more than the solve alone, where a column in a batch of 8 of
//! `Cholesky::solve_many_in_place` costs about 7 µs (2 solves per batch); the passage, columns
//! as lanes against in batches, A/B in one process (process CPU, best of 15 each, 5 sittings at
//! load 3–5): 2 % faster in 4, 2 % slower in 1.
//!
//! Same bits as `NewmarkRhs::gather_predictors`, the prescribed loads subtracted in their order,
//! then `Cholesky::solve_in_place` (faer's simplicial LLᵀ substitution): each row's gather sums
//! the same entries in the same order from zero; the forward substitution row by row subtracts
//! l_ij y_j in increasing j, the order in which faer's column-by-column sweep subtracts them
//! from that row, then scales by the reciprocal of the diagonal as faer does; the backward
//! substitution is faer's (each column's entries in reverse storage order). Tested below
//! against the two passes, bit for bit, on every ISA.
//!
//! The rows are taken in the order of substitution_order.rs (two independent chains of the
//! elimination tree interleaved; each row's operations unchanged, so the same bits), and a
//! low-rank part of C (modal damping) is added to each row's gather as the two-pass path adds
//! it; its Woodbury correction follows the walk (`EffectiveFactor::correct`). Measured on the
//! seed's moving-force passage of the assessment (8 958 DOFs, 45 070 entries of M and C, 27 832
//! of L, C of rank 3; `cargo bench --bench step_solve`, one process, best of 400 × 10 calls, load
//! 4.8): gather, faer's solve and the correction 127.9 µs; this walk in factor order and the
//! correction 116.9 µs, interleaved 103.8 µs (0.81x).
use crate::fe::low_rank::Term;
use crate::fe::newmark::{NewmarkRhs, Predictors};
use crate::fe::simd::{multiversion, Isa};
use crate::fe::sparse::Cholesky;

/// The fused step solve for one right-hand side (a run alone). Built from the factor of K̂'s
/// sparse part and the Newmark right-hand-side operator. With a low-rank part of C (modal
/// damping, low_rank.rs) its term C_lr q₂ is added to each row inside the walk as
/// `NewmarkRhs::gather_predictors` adds it, and the result is the sparse solve: the caller
/// applies `EffectiveFactor::correct` after it, as `EffectiveFactor::solve_in_place` does.
pub struct StepSolve {
    n: usize,
    /// The factor rows in the order the forward substitution takes them, the backward one in
    /// reverse (substitution_order.rs: two independent chains interleaved, the same bits).
    order: Vec<u32>,
    /// C's low-rank terms, and per factor row the (term, u_i) of the terms non-zero there, in
    /// term order (the order `LowRank::mul_add_lane` adds them in).
    lr_terms: Vec<Term>,
    lr_ptr: Vec<u32>,
    lr_term: Vec<u32>,
    lr_u: Vec<f64>,
    /// d_j (u_jᵀ q₂) of the step, per term.
    lr_s: Vec<f64>,
    /// Rows of L strictly below the diagonal (factor order), columns increasing.
    fwd_ptr: Vec<u32>,
    fwd_col: Vec<u32>,
    fwd_val: Vec<f64>,
    /// Columns of L strictly below the diagonal, each in reverse storage order.
    bwd_ptr: Vec<u32>,
    bwd_row: Vec<u32>,
    bwd_val: Vec<f64>,
    /// 1 / l_jj.
    diag_inv: Vec<f64>,
    /// Rows of M and C in factor order (row i of these is row perm[i] of M and C), their
    /// columns in the original numbering (where q₁, q₂ are).
    rhs_ptr: Vec<u32>,
    rhs_col: Vec<u32>,
    rhs_m: Vec<f64>,
    rhs_c: Vec<f64>,
    /// The original DOF of factor row i, and the factor row of each original DOF.
    perm: Vec<u32>,
    inv: Vec<u32>,
    /// Per original DOF: the first of its prescribed loads in `loads`, or NONE.
    load_at: Vec<u32>,
    /// The prescribed loads of the step (DOF, c·F), stably sorted by DOF.
    loads: Vec<(usize, f64)>,
    work: Vec<f64>,
}

const NONE: u32 = u32::MAX;

/// The most unit-load columns one step solve carries as extra lanes.
pub const MAX_COLUMNS: usize = 2;

impl StepSolve {
    /// `factor` is the factor of K̂'s sparse part (`EffectiveFactor::sparse`). None when the
    /// sizes do not fit u32 indices.
    pub fn new(factor: &Cholesky, rhs: &NewmarkRhs) -> Option<StepSolve> {
        let (col_ptr, row_idx, values, perm) = factor.parts();
        let ((row_ptr, col_idx, m, c), low_rank) = rhs.rows();
        let n = factor.n();
        let lr_len: usize = low_rank.terms.iter().map(|t| t.dofs.len()).sum();
        if rhs.n != n
            || values.len() >= NONE as usize
            || col_idx.len() >= NONE as usize
            || n >= NONE as usize
            || lr_len >= NONE as usize
            || low_rank.terms.iter().any(|t| t.dofs.iter().any(|&d| d >= n) || t.dofs.len() != t.u.len())
        {
            return None;
        }
        let u32_of = |x: usize| x as u32; // every index fits (checked above)
        let mut count = vec![0u32; n + 1];
        for j in 0..n {
            for &i in &row_idx[col_ptr[j] + 1..col_ptr[j + 1]] {
                count[i + 1] += 1;
            }
        }
        for i in 0..n {
            count[i + 1] += count[i];
        }
        let fwd_ptr = count.clone();
        let (mut fwd_col, mut fwd_val) = (vec![0u32; values.len() - n], vec![0.0; values.len() - n]);
        // Columns in increasing order: each row's entries come out in increasing column order.
        for j in 0..n {
            for p in col_ptr[j] + 1..col_ptr[j + 1] {
                let q = &mut count[row_idx[p]];
                fwd_col[*q as usize] = u32_of(j);
                fwd_val[*q as usize] = values[p];
                *q += 1;
            }
        }
        let (mut bwd_ptr, mut bwd_row, mut bwd_val) = (vec![0u32], Vec::new(), Vec::new());
        for j in 0..n {
            for p in (col_ptr[j] + 1..col_ptr[j + 1]).rev() {
                bwd_row.push(u32_of(row_idx[p]));
                bwd_val.push(values[p]);
            }
            bwd_ptr.push(u32_of(bwd_row.len()));
        }
        let diag_inv = (0..n).map(|j| values[col_ptr[j]].recip()).collect();
        let (mut rhs_ptr, mut rhs_col, mut rhs_m, mut rhs_c) = (vec![0u32], Vec::new(), Vec::new(), Vec::new());
        for &r in perm {
            for p in row_ptr[r]..row_ptr[r + 1] {
                rhs_col.push(u32_of(col_idx[p]));
                rhs_m.push(m[p]);
                rhs_c.push(c[p]);
            }
            rhs_ptr.push(u32_of(rhs_col.len()));
        }
        let inv = {
            let mut inv = vec![0u32; n];
            for (i, &p) in perm.iter().enumerate() {
                inv[p] = u32_of(i);
            }
            inv
        };
        // The low-rank terms by factor row: (row, term, u) stably sorted by row keeps, for each
        // row, the terms in their order.
        let mut lr: Vec<(u32, u32, f64)> = Vec::with_capacity(lr_len);
        for (j, t) in low_rank.terms.iter().enumerate() {
            lr.extend(t.dofs.iter().zip(&t.u).map(|(&d, &u)| (inv[d], u32_of(j), u)));
        }
        lr.sort_by_key(|e| e.0);
        let mut lr_ptr = vec![0u32; n + 1];
        for e in &lr {
            lr_ptr[e.0 as usize + 1] += 1;
        }
        for i in 0..n {
            lr_ptr[i + 1] += lr_ptr[i];
        }
        Some(StepSolve {
            n,
            order: crate::fe::substitution_order::interleaved(col_ptr, row_idx),
            lr_terms: low_rank.terms.clone(),
            lr_ptr,
            lr_term: lr.iter().map(|e| e.1).collect(),
            lr_u: lr.iter().map(|e| e.2).collect(),
            lr_s: vec![0.0; low_rank.terms.len()],
            fwd_ptr,
            fwd_col,
            fwd_val,
            bwd_ptr,
            bwd_row,
            bwd_val,
            diag_inv,
            rhs_ptr,
            rhs_col,
            rhs_m,
            rhs_c,
            perm: perm.iter().map(|&p| u32_of(p)).collect(),
            inv,
            load_at: vec![NONE; n],
            loads: Vec::new(),
            work: vec![0.0; n],
        })
    }

    /// The same walk with the rows in factor order (for benches/step_solve.rs: what the
    /// interleaving gains; the same bits).
    #[doc(hidden)]
    pub fn in_factor_order(mut self) -> StepSolve {
        self.order = (0..self.n as u32).collect();
        self
    }

    /// The step's prescribed loads, cleared (before `load`).
    pub fn clear_loads(&mut self) {
        for &(d, _) in &self.loads {
            self.load_at[d] = NONE;
        }
        self.loads.clear();
    }

    /// A prescribed load: DOF d of the right-hand side gets −s (s = coefficient × axle load, as
    /// the two-pass path subtracts it). Loads on one DOF are subtracted in the order given.
    pub fn load(&mut self, d: usize, s: f64) {
        self.loads.push((d, s));
    }

    /// x = K̂⁻¹ (M q₁ + C q₂ − the loads) for the run's predictors q (one lane).
    pub fn solve(&mut self, q: &Predictors, x: &mut [f64]) {
        self.solve_with(crate::fe::simd::isa(), q, x)
    }

    /// `solve` with the kernel compiled for `isa` (the same bits on every ISA).
    pub(crate) fn solve_with(&mut self, isa: Isa, q: &Predictors, x: &mut [f64]) {
        self.prepare_loads(q, x);
        solve_one_isa(isa, self, q, x);
    }

    /// Check the sizes, sort the loads by DOF and mark each DOF's first load.
    fn prepare_loads(&mut self, q: &Predictors, x: &[f64]) {
        let n = self.n;
        assert!(q.q1.len() == n && q.q2.len() == n && x.len() == n, "step solve: n");
        assert!(self.loads.iter().all(|&(d, _)| d < n), "step solve: a load's DOF");
        // C_lr q₂'s scalars d_j (u_jᵀ q₂), as `LowRank::mul_add_lane` computes them (a = 1).
        for (s, t) in self.lr_s.iter_mut().zip(&self.lr_terms) {
            let dot: f64 = t.dofs.iter().zip(&t.u).map(|(&i, &u)| u * q.q2[i]).sum();
            *s = 1.0 * t.d * dot;
        }
        // Stable: loads on one DOF keep their order.
        self.loads.sort_by_key(|&(d, _)| d);
        for (p, &(d, _)) in self.loads.iter().enumerate() {
            if p == 0 || self.loads[p - 1].0 != d {
                self.load_at[d] = p as u32;
            }
        }
    }

    /// `solve`, and with it the columns K̂⁻¹ e_d of the DOFs `dofs` (at most `MAX_COLUMNS`) as
    /// further lanes of the same walk, into `cols` (n × dofs.len(), interleaved: entry (i, m)
    /// at i·dofs.len() + m). Each lane's operations are those of a solve alone.
    pub fn solve_and_columns(&mut self, q: &Predictors, x: &mut [f64], dofs: &[usize], cols: &mut Vec<f64>) {
        self.solve_and_columns_with(crate::fe::simd::isa(), q, x, dofs, cols)
    }

    pub(crate) fn solve_and_columns_with(
        &mut self,
        isa: Isa,
        q: &Predictors,
        x: &mut [f64],
        dofs: &[usize],
        cols: &mut Vec<f64>,
    ) {
        let n = self.n;
        assert!(dofs.len() <= MAX_COLUMNS && dofs.iter().all(|&d| d < n), "step solve: column DOFs");
        if dofs.is_empty() {
            return self.solve_with(isa, q, x);
        }
        let mut units = [0usize; MAX_COLUMNS];
        for (u, &d) in units.iter_mut().zip(dofs) {
            *u = self.inv[d] as usize;
        }
        cols.clear();
        cols.resize(n * dofs.len(), 0.0);
        self.work.resize(n * (dofs.len() + 1), 0.0);
        self.prepare_loads(q, x);
        let units = &units[..dofs.len()];
        match dofs.len() {
            1 => solve_isa::<2>(isa, self, q, x, units, cols),
            _ => solve_isa::<3>(isa, self, q, x, units, cols),
        }
    }
}

multiversion! { fn solve_one_isa<>(s: &mut StepSolve, q: &Predictors, x: &mut [f64]) => solve_one }

/// The step's right-hand side alone: `solve_kernel` with L = 1 written out (the generic form
/// measured slower on the seed case: the substitution alone 26.0 µs written out, 28.6–31.1
/// generic; a timing loop as benches/step_solve.rs, best of 50 × 200).
#[inline(always)]
fn solve_one(s: &mut StepSolve, q: &Predictors, x: &mut [f64]) {
    let n = s.n;
    let (q1, q2, w) = (&q.q1[..n], &q.q2[..n], &mut s.work[..n]);
    let x = &mut x[..n];
    // SAFETY: built in `new` from a factor and an operator of order n: every pointer array has
    // n + 1 non-decreasing entries ending at its arrays' length, every column, row and perm
    // index is < n (the factor's layout is checked in `Cholesky::factor`, the operator's in
    // `NewmarkRhs::new`), `order` is a permutation of 0..n (`interleaved`), every low-rank
    // term index is < lr_s.len() (checked in `new`); every load's DOF is < n (asserted in
    // `solve`), and load_at marks only DOFs of `loads`. q1, q2, w and x have length n.
    unsafe {
        let at = |v: &[u32], i: usize| *v.get_unchecked(i) as usize;
        // L y = P b, row by row: b's row gathered first, then the loads, then the elimination.
        for ii in 0..n {
            let i = at(&s.order, ii);
            let r = at(&s.perm, i);
            let mut b = 0.0;
            for p in at(&s.rhs_ptr, i)..at(&s.rhs_ptr, i + 1) {
                let j = at(&s.rhs_col, p);
                b += s.rhs_m.get_unchecked(p) * q1.get_unchecked(j) + s.rhs_c.get_unchecked(p) * q2.get_unchecked(j);
            }
            for p in at(&s.lr_ptr, i)..at(&s.lr_ptr, i + 1) {
                b += s.lr_s.get_unchecked(at(&s.lr_term, p)) * s.lr_u.get_unchecked(p);
            }
            let mut l = *s.load_at.get_unchecked(r) as usize;
            if l != NONE as usize {
                while l < s.loads.len() && s.loads.get_unchecked(l).0 == r {
                    b -= s.loads.get_unchecked(l).1;
                    l += 1;
                }
            }
            for p in at(&s.fwd_ptr, i)..at(&s.fwd_ptr, i + 1) {
                b -= s.fwd_val.get_unchecked(p) * w.get_unchecked(at(&s.fwd_col, p));
            }
            *w.get_unchecked_mut(i) = b * s.diag_inv.get_unchecked(i);
        }
        // Lᵀ z = y, column by column from the last; z scattered back to the original order.
        for jj in (0..n).rev() {
            let j = at(&s.order, jj);
            let mut acc = 0.0;
            for p in at(&s.bwd_ptr, j)..at(&s.bwd_ptr, j + 1) {
                acc += s.bwd_val.get_unchecked(p) * w.get_unchecked(at(&s.bwd_row, p));
            }
            let z = (w.get_unchecked(j) - acc) * s.diag_inv.get_unchecked(j);
            *w.get_unchecked_mut(j) = z;
            *x.get_unchecked_mut(at(&s.perm, j)) = z;
        }
    }
}

multiversion! { fn solve_isa<const L: usize>(s: &mut StepSolve, q: &Predictors, x: &mut [f64], units: &[usize], cols: &mut [f64]) => solve_kernel }

/// L lanes: lane 0 the step's right-hand side (gathered), lanes 1.. the unit loads at factor
/// rows units[0..L − 1] (their solutions into `cols`, L − 1 interleaved, original order).
#[inline(always)]
fn solve_kernel<const L: usize>(s: &mut StepSolve, q: &Predictors, x: &mut [f64], units: &[usize], cols: &mut [f64]) {
    let n = s.n;
    assert!(L >= 1 && units.len() == L - 1 && cols.len() == n * (L - 1) && s.work.len() >= n * L, "step solve: lanes");
    let (q1, q2, w) = (&q.q1[..n], &q.q2[..n], &mut s.work[..n * L]);
    let x = &mut x[..n];
    // SAFETY: built in `new` from a factor and an operator of order n: every pointer array has
    // n + 1 non-decreasing entries ending at its arrays' length, every column, row and perm
    // index is < n (the factor's layout is checked in `Cholesky::factor`, the operator's in
    // `NewmarkRhs::new`), `order` is a permutation of 0..n (`interleaved`), every low-rank
    // term index is < lr_s.len() (checked in `new`); every load's DOF is < n (asserted in
    // `solve`), and load_at marks only DOFs of `loads`. q1, q2 and x have length n, w n·L and cols n·(L − 1) (asserted above).
    unsafe {
        let at = |v: &[u32], i: usize| *v.get_unchecked(i) as usize;
        // L y = P b, row by row: b's row gathered first, then the loads, then the elimination.
        for ii in 0..n {
            let i = at(&s.order, ii);
            let r = at(&s.perm, i);
            let mut b = [0.0f64; L];
            for p in at(&s.rhs_ptr, i)..at(&s.rhs_ptr, i + 1) {
                let j = at(&s.rhs_col, p);
                b[0] += s.rhs_m.get_unchecked(p) * q1.get_unchecked(j) + s.rhs_c.get_unchecked(p) * q2.get_unchecked(j);
            }
            for p in at(&s.lr_ptr, i)..at(&s.lr_ptr, i + 1) {
                b[0] += s.lr_s.get_unchecked(at(&s.lr_term, p)) * s.lr_u.get_unchecked(p);
            }
            let mut l = *s.load_at.get_unchecked(r) as usize;
            if l != NONE as usize {
                while l < s.loads.len() && s.loads.get_unchecked(l).0 == r {
                    b[0] -= s.loads.get_unchecked(l).1;
                    l += 1;
                }
            }
            for (be, &u) in b[1..].iter_mut().zip(units) {
                if u == i {
                    *be = 1.0;
                }
            }
            for p in at(&s.fwd_ptr, i)..at(&s.fwd_ptr, i + 1) {
                let (v, c) = (*s.fwd_val.get_unchecked(p), at(&s.fwd_col, p));
                for (e, be) in b.iter_mut().enumerate() {
                    *be -= v * w.get_unchecked(c * L + e);
                }
            }
            let d = *s.diag_inv.get_unchecked(i);
            for (e, be) in b.iter().enumerate() {
                *w.get_unchecked_mut(i * L + e) = be * d;
            }
        }
        // Lᵀ z = y, column by column from the last; z scattered back to the original order.
        for jj in (0..n).rev() {
            let j = at(&s.order, jj);
            let mut acc = [0.0f64; L];
            for p in at(&s.bwd_ptr, j)..at(&s.bwd_ptr, j + 1) {
                let (v, r) = (*s.bwd_val.get_unchecked(p), at(&s.bwd_row, p));
                for (e, a) in acc.iter_mut().enumerate() {
                    *a += v * w.get_unchecked(r * L + e);
                }
            }
            let (d, r) = (*s.diag_inv.get_unchecked(j), at(&s.perm, j));
            for (e, a) in acc.iter().enumerate() {
                let z = (w.get_unchecked(j * L + e) - a) * d;
                *w.get_unchecked_mut(j * L + e) = z;
                if e == 0 {
                    *x.get_unchecked_mut(r) = z;
                } else {
                    *cols.get_unchecked_mut(r * (L - 1) + e - 1) = z;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::assembly::Csc;
    use crate::fe::low_rank::{EffectiveFactor, LowRank, Term};
    use crate::fe::newmark::Newmark;

    #[test]
    fn fused_step_solve_is_the_gather_then_the_solve_bit_for_bit() {
        // A scrambled grid (AMD permutes it, the factor fills in) as K̂; M and C on patterns of
        // their own (C wider than M), so the gather's rows and the factor's differ.
        let (g, n) = (9usize, 81usize);
        let id = |r: usize, c: usize| (r * g + c) * 29 % n; // 29 is coprime to 81
        let (mut tk, mut tm, mut tc) = (Vec::new(), Vec::new(), Vec::new());
        for r in 0..g {
            for c in 0..g {
                let i = id(r, c);
                tk.push((i, i, 4.3 + 0.01 * i as f64));
                tm.push((i, i, 1.0 + 0.1 * (i % 7) as f64));
                tc.push((i, i, 0.2));
                for (dr, dc) in [(1, 0), (0, 1)] {
                    if r + dr < g && c + dc < g {
                        let j = id(r + dr, c + dc);
                        for (a, b) in [(i, j), (j, i)] {
                            tk.push((a, b, -1.0));
                            tm.push((a, b, 0.05));
                            tc.push((a, b, -0.03));
                        }
                    }
                }
                if r + 2 < g {
                    let j = id(r + 2, c);
                    tc.push((i, j, 0.01));
                    tc.push((j, i, 0.01));
                }
            }
        }
        let op = NewmarkRhs::new(&Csc::from_triplets(n, &tm), &Csc::from_triplets(n, &tc));
        let nm = Newmark::new(1e-3, 0.25, 0.5);
        // Without a low-rank part, and with one of three terms overlapping on some DOFs (each
        // DOF's terms added in term order) and a zero term.
        let lr = LowRank {
            terms: vec![
                Term { dofs: vec![1, 2, 40, 41], u: vec![1.0, 0.5, -0.3, 0.25], d: 2.0 },
                Term { dofs: vec![2, 3, 41, 80], u: vec![-0.7, 0.2, 1.1, 0.9], d: 0.6 },
                Term { dofs: vec![5, 6], u: vec![0.4, 0.4], d: 0.0 },
            ],
        };
        for low_rank in [LowRank::default(), lr] {
            let op = op.clone().with_low_rank(low_rank.clone());
            let mut fact = EffectiveFactor::new(n, &tk, &low_rank, nm.a1, "test").unwrap();
            check(&op, &mut fact, &nm, n, !low_rank.is_empty());
        }
    }

    /// The fused solve (then `EffectiveFactor::correct`) against `gather_predictors`, the loads
    /// and `EffectiveFactor::solve_in_place`, bit for bit, on every ISA; the columns as lanes
    /// against solves of e_d alone.
    fn check(op: &NewmarkRhs, fact: &mut EffectiveFactor, nm: &Newmark, n: usize, low_rank: bool) {
        let u: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin() * 1e-3).collect();
        let v: Vec<f64> = (0..n).map(|i| (i as f64 * 0.11).cos() * 1e-2).collect();
        let a: Vec<f64> = (0..n).map(|i| (i as f64 * 0.07).sin()).collect();
        let mut q = Predictors::default();
        q.set(nm, &u, &v, &a);
        // Loads: none, one, two on one DOF (order matters), several DOFs.
        let cases: [&[(usize, f64)]; 4] =
            [&[], &[(5, 1.5e3)], &[(7, 1e5), (7, -3.3e-3), (2, 0.7)], &[(80, 1.0), (0, 2.0), (40, -9e4), (80, 1e-9)]];
        let mut fused = StepSolve::new(fact.sparse(), op).unwrap();
        assert_eq!(fused.order.len(), n);
        for isa in Isa::available() {
            for loads in cases {
                let mut want = vec![0.0; n];
                op.gather_predictors(&q, 1, &mut want);
                for &(d, s) in loads {
                    want[d] -= s;
                }
                fact.solve_in_place(&mut want);
                fused.clear_loads();
                for &(d, s) in loads {
                    fused.load(d, s);
                }
                let mut got = vec![f64::NAN; n];
                fused.solve_with(isa, &q, &mut got);
                fact.correct(&mut got, 1);
                for i in 0..n {
                    assert_eq!(
                        got[i].to_bits(),
                        want[i].to_bits(),
                        "{isa:?}, low rank {low_rank}, loads {loads:?}, row {i}"
                    );
                }
                // With one and two unit-load columns as further lanes: the step's lane unchanged,
                // each column that of a solve of e_d alone.
                for dofs in [&[17usize][..], &[80, 0], &[3, 3]] {
                    let (mut got2, mut cols) = (vec![f64::NAN; n], Vec::new());
                    fused.solve_and_columns_with(isa, &q, &mut got2, dofs, &mut cols);
                    fact.correct(&mut got2, 1);
                    fact.correct(&mut cols, dofs.len());
                    assert!(got2.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits()), "{isa:?} {dofs:?}");
                    for (m, &d) in dofs.iter().enumerate() {
                        let mut e = vec![0.0; n];
                        e[d] = 1.0;
                        fact.solve_in_place(&mut e);
                        for i in 0..n {
                            assert_eq!(
                                cols[i * dofs.len() + m].to_bits(),
                                e[i].to_bits(),
                                "{isa:?} column {d} row {i}"
                            );
                        }
                    }
                }
            }
        }
    }
}
