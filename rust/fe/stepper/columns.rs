//! The cache of unit-load columns K̂_I⁻¹ e_d at the rail DOFs near the wheels: each column is
//! computed once when the first wheel reaches its DOF (by any member of the ensemble) and
//! dropped after the last wheel has passed it.
use std::cmp::Reverse;
use std::collections::BinaryHeap;

use crate::fe::correction::ROW_BLOCK;
use crate::fe::layout::SurfaceElement;
use crate::fe::low_rank::EffectiveFactor;
use crate::fe::newmark::Predictors;
use crate::fe::step_solve::StepSolve;

/// Columns computed together, as the lanes of one multi-right-hand-side solve, when a wheel
/// reaches a rail DOF without one: that DOF's and the next missing ones ahead along the running
/// surface (which the wheels reach next). Each lane's arithmetic is that of a solve alone
/// (sparse.rs), so a column's bits do not depend on the batch; a batch of 8 costs about 2
/// solves where 8 single solves cost 8 (issue 33's measurement: 2 lanes 1.2 solves, 4 lanes 1.4).
pub(super) const PREFETCH: usize = 8;
/// How far ahead (in surface elements) a batch looks for missing columns.
const PREFETCH_ELEMENTS: usize = 16;
/// A column kept across a jump of the moving window (`rebase`) ends at least this many rows
/// inside the window's old and new ends: a margin beyond the truncation, whose `tol` is what
/// bounds the difference (the rows next to a cut are those the jump changes: the rail node at
/// the rear cut couples to the tail, the front cut's node to the block that entered).
const KEEP_GUARD_ROWS: usize = 2 * ROW_BLOCK;

/// Columns a step solve computes as its further lanes (step_solve.rs) ahead of the front wheel
/// (a run alone, the moving window): their DOFs, their rows in the factor's numbering, values.
#[derive(Default)]
pub(super) struct LanesAhead {
    pub(super) dofs: Vec<usize>,
    rows: Vec<usize>,
    vals: Vec<f64>,
}

impl LanesAhead {
    /// x = K̂⁻¹ (the walk's right-hand side) on the factor's rows (DOFs off..), and the columns
    /// of `dofs` as lanes of the same walk, kept in `cache`: the walk solves with K̂'s sparse
    /// part, the low-rank part's correction after it (`EffectiveFactor::correct`).
    pub(super) fn solve(
        &mut self,
        walk: &mut StepSolve,
        fact: &mut EffectiveFactor,
        cache: &mut ColumnCache,
        q: &Predictors,
        x: &mut [f64],
        off: usize,
    ) {
        if self.dofs.is_empty() {
            walk.solve(q, x);
            fact.correct(x, 1);
            return;
        }
        self.rows.clear();
        self.rows.extend(self.dofs.iter().map(|&d| d - off));
        walk.solve_and_columns(q, x, &self.rows, &mut self.vals);
        fact.correct(x, 1);
        fact.correct(&mut self.vals, self.dofs.len());
        cache.store(&self.dofs, &self.vals);
    }
}

/// A column of K̂_I⁻¹ truncated to the window where it exceeds `tol` × its peak.
pub(super) struct Column {
    pub(super) lo: usize,
    pub(super) val: Vec<f64>,
}

impl Column {
    #[inline]
    pub(super) fn at(&self, r: usize) -> f64 {
        if r >= self.lo && r < self.lo + self.val.len() {
            self.val[r - self.lo]
        } else {
            0.0
        }
    }
}

pub(super) struct ColumnCache {
    /// The column of DOF off + i at i, for the rows the factor solves for (a moving window's
    /// only: on 256 × 30 m a slot for every DOF of the line held 4 MB for the whole run).
    cols: Vec<Option<Column>>,
    /// Live columns by the x of their DOF (min-heap): the one the last wheel passes first is on top.
    order: BinaryHeap<Reverse<(u64, usize)>>,
    dof_x: Vec<f64>,
    /// Buffers of dropped columns, reused so the loop stops allocating once warm.
    pool: Vec<Vec<f64>>,
    scratch: Vec<f64>,
    /// n × PREFETCH interleaved right-hand sides of a batch, and the batch's DOFs.
    batch: Vec<f64>,
    batch_dofs: Vec<usize>,
    tol: f64,
    /// The rows the factor solves for: DOFs off..off + scratch.len() (a moving window's, or
    /// all of them); columns are computed on these rows and kept with global row numbers.
    off: usize,
    pub(super) computed: usize,
    pub(super) max_live: usize,
    /// Columns kept across the moving window's jumps (`rebase`) instead of computed again.
    pub(super) kept_at_jumps: usize,
}

impl ColumnCache {
    pub(super) fn new(dof_x: &[f64], tol: f64) -> Self {
        let n = dof_x.len();
        ColumnCache {
            dof_x: dof_x.to_vec(),
            cols: (0..n).map(|_| None).collect(),
            order: BinaryHeap::with_capacity(4096),
            pool: Vec::new(),
            scratch: vec![0.0; n],
            batch: Vec::new(),
            batch_dofs: Vec::with_capacity(PREFETCH),
            tol,
            off: 0,
            computed: 0,
            max_live: 0,
            kept_at_jumps: 0,
        }
    }
    /// Drop every column and solve from now on for the rows off..off + rows (a moving window's
    /// factor, fe/stepper/window): the columns of another matrix.
    pub(super) fn reset(&mut self, off: usize, rows: usize) {
        self.move_to(off, rows, |_, _| false);
    }

    /// Solve from now on for the rows off..off + rows (the moving window after a jump), keeping
    /// the columns whose rows lie inside both the old rows and these, at least
    /// `KEEP_GUARD_ROWS` from either end of each: the
    /// new matrix differs from the old one only at the window's cuts (a block entered ahead,
    /// blocks left into the tail behind, the tail's coupling at the rear cut rows), where such
    /// a column is below `tol` × its peak (it was truncated before reaching them), so the new
    /// matrix's column differs from it by `tol`-sized terms (its rows' couplings to changed
    /// rows, whatever the guard: at its ends it is within a few rows of `tol` × its peak) and
    /// by what a factor reused by value differs (`SAME_REL`, blocks.rs). The others are
    /// dropped and computed again when a wheel needs them. Measured (the seed train at 80 km/h,
    /// one record in 10): on 16 × 30 m the columns computed 20 120 → 4 602 (the full model's
    /// 4 614), 15 947 kept over 33 jumps; on 64 × 30 m their solves and truncation 9.6 → 2.7 %
    /// of the passage (perf). Window histories move by ≤ 4.4e-8 of their peaks (the tail's
    /// pruning decisions follow the last bits), against the full model not at all.
    pub(super) fn rebase(&mut self, off: usize, rows: usize) {
        // Inside both the old rows and the new ones: a column that reached the old window's
        // cut was shaped by it (the rows beyond were held at zero), wherever the new one is.
        let (lo, hi) = (off.max(self.off), (off + rows).min(self.off + self.scratch.len()));
        let (lo_ok, hi_ok) = (lo + KEEP_GUARD_ROWS, hi.saturating_sub(KEEP_GUARD_ROWS));
        let inside =
            |d: usize, c: &Column| c.lo >= lo_ok && c.lo + c.val.len() <= hi_ok && (off..off + rows).contains(&d);
        self.kept_at_jumps += self.move_to(off, rows, inside);
    }

    /// Solve from now on for the rows off..off + rows, keeping the columns `keep(DOF, column)`
    /// says (their DOFs among these rows); the others' buffers go to the pool. Returns how many
    /// were kept.
    fn move_to(&mut self, off: usize, rows: usize, keep: impl Fn(usize, &Column) -> bool) -> usize {
        let old_off = self.off;
        let mut kept: Vec<(usize, Column)> = Vec::new();
        for (i, c) in self.cols.iter_mut().enumerate() {
            let Some(c) = c.take() else { continue };
            if keep(old_off + i, &c) {
                kept.push((old_off + i, c));
            } else {
                self.pool.push(c.val);
            }
        }
        self.order.clear();
        self.off = off;
        self.cols.clear();
        self.cols.resize_with(rows, || None);
        self.cols.shrink_to_fit();
        self.scratch.clear();
        self.scratch.resize(rows, 0.0);
        self.scratch.shrink_to_fit();
        let n = kept.len();
        for (d, c) in kept {
            self.order.push(Reverse((order_key(self.dof_x[d]), d)));
            self.cols[d - off] = Some(c);
        }
        n
    }

    /// Whether DOF d is one of the rows the factor solves for and has no column yet.
    fn missing(&self, d: usize) -> bool {
        self.solves(d) && self.cols[d - self.off].is_none()
    }

    /// Whether DOF d is one of the rows the factor solves for.
    fn solves(&self, d: usize) -> bool {
        d >= self.off && d - self.off < self.scratch.len()
    }

    pub(super) fn ensure(&mut self, d: usize, fact: &mut EffectiveFactor) {
        if !self.missing(d) {
            return;
        }
        self.scratch.iter_mut().for_each(|x| *x = 0.0);
        self.scratch[d - self.off] = 1.0;
        fact.solve_in_place(&mut self.scratch);
        let x = std::mem::take(&mut self.scratch);
        self.store_all(&[d], &x);
        self.scratch = x;
    }

    /// The columns of every DOF of surface element `elem` (a wheel is on it): those missing are
    /// computed in one batch with the next missing ones ahead (`PREFETCH`).
    pub(super) fn ensure_ahead(&mut self, surface: &[SurfaceElement], elem: usize, fact: &mut EffectiveFactor) {
        let missing = |c: &Self, e: usize| surface[e].dofs.iter().flatten().any(|&d| c.missing(d));
        if elem >= surface.len() || !missing(self, elem) {
            return;
        }
        self.batch_dofs.clear();
        'elements: for el in surface.iter().skip(elem).take(PREFETCH_ELEMENTS) {
            for &d in el.dofs.iter().flatten() {
                if self.missing(d) && !self.batch_dofs.contains(&d) {
                    if self.batch_dofs.len() == PREFETCH {
                        break 'elements;
                    }
                    self.batch_dofs.push(d);
                }
            }
        }
        let (n, k) = (self.scratch.len(), self.batch_dofs.len());
        if k == 1 {
            return self.ensure(self.batch_dofs[0], fact);
        }
        let mut b = std::mem::take(&mut self.batch);
        b.clear();
        b.resize(n * k, 0.0);
        for (m, &d) in self.batch_dofs.iter().enumerate() {
            b[(d - self.off) * k + m] = 1.0;
        }
        fact.solve_many_in_place(&mut b, k);
        let dofs = std::mem::take(&mut self.batch_dofs);
        self.store_all(&dofs, &b);
        self.batch_dofs = dofs;
        self.batch = b;
    }

    /// Up to `max` DOFs ahead of a front wheel on surface element `elem` (that element and the
    /// next `PREFETCH_ELEMENTS`, nearest first) without a column, into `out` (cleared): the
    /// columns a step solve computes as its extra lanes (step_solve.rs) before a wheel needs them.
    pub(super) fn missing_ahead(&self, surface: &[SurfaceElement], elem: usize, max: usize, out: &mut Vec<usize>) {
        out.clear();
        for el in surface.iter().skip(elem).take(PREFETCH_ELEMENTS + 1) {
            for &d in el.dofs.iter().flatten() {
                if out.len() == max {
                    return;
                }
                if self.missing(d) && !out.contains(&d) {
                    out.push(d);
                }
            }
        }
    }

    /// Keep the columns of `dofs`, solved elsewhere: x holds them interleaved (n × dofs.len(),
    /// as `store_all`).
    pub(super) fn store(&mut self, dofs: &[usize], x: &[f64]) {
        assert!(dofs.len() <= PREFETCH && x.len() == self.scratch.len() * dofs.len(), "column cache: sizes");
        self.store_all(dofs, x);
    }

    /// Keep the column of DOF dofs[m] for every lane m of the k interleaved solutions in x, each
    /// truncated to its window: where it exceeds `tol` × its peak, widened to whole row blocks.
    /// (Walked row by row over all lanes at once: contiguous reads, the same peak, window and
    /// values as a lane alone.)
    fn store_all(&mut self, dofs: &[usize], x: &[f64]) {
        let k = dofs.len();
        let n = x.len() / k;
        let mut peak = [0.0f64; PREFETCH];
        if k == 1 {
            // One column (a step solve's extra lane): eight independent chains of max, not one
            // (the same peak: max is exact and ignores order). With one chain the truncation of a column
            // took about 11 µs, twice its share in a batch of 8 (perf, seed case).
            let mut p8 = [0.0f64; 8];
            for c in x.chunks_exact(8) {
                for (p, v) in p8.iter_mut().zip(c) {
                    *p = p.max(v.abs());
                }
            }
            for v in x.chunks_exact(8).remainder() {
                p8[0] = p8[0].max(v.abs());
            }
            peak[0] = p8.iter().fold(0.0f64, |a, &b| a.max(b));
        } else {
            for row in x.chunks_exact(k) {
                for (p, v) in peak.iter_mut().zip(row) {
                    *p = p.max(v.abs());
                }
            }
        }
        let cut: Vec<f64> = peak[..k].iter().map(|p| self.tol * p).collect();
        let above = |i: usize, m: usize| x[i * k + m].abs() > cut[m];
        for (m, &d) in dofs.iter().enumerate() {
            let dl = d - self.off;
            let lo = (0..n).position(|i| above(i, m)).unwrap_or(dl);
            let hi = (0..n).rposition(|i| above(i, m)).unwrap_or(dl) + 1;
            // Windows widened to whole blocks of rows (with the column's own values): the
            // correction kernel then walks long segments of whole blocks (correction.rs).
            let (lo, hi) = (lo / ROW_BLOCK * ROW_BLOCK, hi.div_ceil(ROW_BLOCK).saturating_mul(ROW_BLOCK).min(n));
            let mut val = self.pool.pop().unwrap_or_default();
            val.clear();
            val.extend((lo..hi).map(|i| x[i * k + m]));
            self.cols[dl] = Some(Column { lo: lo + self.off, val });
            self.order.push(Reverse((order_key(self.dof_x[d]), d)));
            self.computed += 1;
            self.max_live = self.max_live.max(self.order.len());
        }
    }
    /// Drop columns of DOFs that lie behind x_behind (every wheel has passed them).
    pub(super) fn evict(&mut self, x_behind: f64) {
        while let Some(&Reverse((key, d))) = self.order.peek() {
            if key >= order_key(x_behind) {
                break;
            }
            if let Some(c) = self.cols[d - self.off].take() {
                self.pool.push(c.val);
            }
            self.order.pop();
        }
    }
    #[inline]
    pub(super) fn get(&self, d: usize) -> &Column {
        self.cols[d - self.off].as_ref().unwrap()
    }
}

/// An order-preserving integer key for a finite f64 (for the heap).
fn order_key(x: f64) -> u64 {
    let b = x.to_bits();
    if b >> 63 == 1 {
        !b
    } else {
        b | (1 << 63)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::low_rank::LowRank;

    /// A beam-like chain: 2 DOFs per node, every element coupling its 4 DOFs (SPD: diagonally dominant).
    fn chain(nodes: usize) -> (Vec<SurfaceElement>, EffectiveFactor, Vec<f64>) {
        let n = 2 * nodes;
        let t = chain_triplets(nodes);
        let surface = (0..nodes - 1)
            .map(|e| SurfaceElement {
                x0: e as f64,
                length: 1.0,
                dofs: [Some(2 * e), Some(2 * e + 1), Some(2 * e + 2), Some(2 * e + 3)],
            })
            .collect();
        let dof_x = (0..n).map(|i| (i / 2) as f64).collect();
        (surface, EffectiveFactor::new(n, &t, &LowRank::default(), 0.0, "test").unwrap(), dof_x)
    }

    /// The factor of the chain's principal submatrix on rows lo..hi (a moving window's).
    fn window_of_chain(nodes: usize, lo: usize, hi: usize) -> EffectiveFactor {
        let t: Vec<_> = chain_triplets(nodes)
            .into_iter()
            .filter(|&(i, j, _)| (lo..hi).contains(&i) && (lo..hi).contains(&j))
            .map(|(i, j, v)| (i - lo, j - lo, v))
            .collect();
        EffectiveFactor::new(hi - lo, &t, &LowRank::default(), 0.0, "test window").unwrap()
    }

    fn chain_triplets(nodes: usize) -> Vec<(usize, usize, f64)> {
        let n = 2 * nodes;
        let mut t = Vec::new();
        for i in 0..n {
            t.push((i, i, 10.0 + (i % 3) as f64));
        }
        for e in 0..nodes - 1 {
            for a in 0..4 {
                for b in 0..4 {
                    if a != b {
                        t.push((2 * e + a, 2 * e + b, -0.5 - 0.1 * ((a + b) % 2) as f64));
                    }
                }
            }
        }
        t
    }

    /// A jump of the window from rows 0..300 to 100..400 of a 400-DOF chain: the columns computed
    /// in the first window whose rows lie inside both (16 rows from their ends) are kept,
    /// and each is the second window's own column, computed anew by a fresh cache, to 1e-12 of
    /// its peak (they differ by rounding and entries below the 1e-13 truncation); the others
    /// are dropped and computed again; the kept ones are evicted in order of x as before.
    #[test]
    fn a_jump_keeps_the_columns_inside_the_new_window_and_they_are_its_own() {
        let (_, _, dof_x) = chain(200);
        let (mut fa, mut fb) = (window_of_chain(200, 0, 300), window_of_chain(200, 100, 400));
        let mut cache = ColumnCache::new(&dof_x, 1e-13);
        cache.reset(0, 300);
        let inside: Vec<usize> = (190..210).collect();
        let near_rear = [100, 101, 104];
        let near_front = [290, 296, 299];
        for &d in inside.iter().chain(&near_rear).chain(&near_front) {
            cache.ensure(d, &mut fa);
        }
        // Each column's rows: those kept end 16 rows inside 100..300, the others reach a cut (the
        // new rear one, or the old front one: shaped by it, not the new window's column).
        for &d in &inside {
            let c = cache.get(d);
            assert!(c.lo >= 116 && c.lo + c.val.len() <= 284, "DOF {d}: rows {}..{}", c.lo, c.lo + c.val.len());
        }
        cache.rebase(100, 300);
        assert_eq!(cache.kept_at_jumps, inside.len());
        let mut fresh = ColumnCache::new(&dof_x, 1e-13);
        fresh.reset(100, 300);
        for &d in &inside {
            assert!(!cache.missing(d), "DOF {d} kept");
            fresh.ensure(d, &mut fb);
            let (kept, own) = (cache.get(d), fresh.get(d));
            let peak = own.val.iter().fold(0.0f64, |p, v| p.max(v.abs()));
            for r in own.lo.min(kept.lo)..(own.lo + own.val.len()).max(kept.lo + kept.val.len()) {
                assert!((kept.at(r) - own.at(r)).abs() <= 1e-12 * peak, "DOF {d}, row {r}");
            }
        }
        for &d in near_rear.iter().chain(&near_front) {
            assert!(cache.missing(d), "DOF {d} dropped");
            cache.ensure(d, &mut fb);
            fresh.ensure(d, &mut fb);
            assert_eq!(cache.get(d).val, fresh.get(d).val, "DOF {d} computed again");
        }
        // Eviction by x still sees the kept columns: behind x = 100 (DOFs < 200) they go.
        cache.evict(100.0);
        assert!(inside.iter().all(|&d| (d < 200) == cache.cols[d - 100].is_none()));
    }

    #[test]
    fn columns_computed_in_a_batch_are_those_computed_alone_bit_for_bit() {
        let (surface, mut fact, dof_x) = chain(40);
        let (mut alone, mut batched) = (ColumnCache::new(&dof_x, 1e-13), ColumnCache::new(&dof_x, 1e-13));
        for e in [0, 1, 5, 6, 30, 38] {
            batched.ensure_ahead(&surface, e, &mut fact);
            // The element's own DOFs are there, and the batch looked ahead: more than 4 new columns.
            assert!(surface[e].dofs.iter().flatten().all(|&d| batched.cols[d].is_some()));
        }
        assert!(batched.computed > 6 * 4 / 2, "{}", batched.computed);
        for (d, c) in batched.cols.iter().enumerate() {
            if let Some(c) = c {
                alone.ensure(d, &mut fact);
                let a = alone.get(d);
                assert_eq!(a.lo, c.lo, "DOF {d}");
                assert_eq!(
                    a.val.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                    c.val.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
                );
            }
        }
    }

    #[test]
    fn order_key_preserves_the_order_of_floats() {
        let xs = [-1e300, -150.3, -1.0, -1e-300, 0.0, 1e-300, 0.3, 0.6, 29.7, 1e12];
        for w in xs.windows(2) {
            assert!(order_key(w[0]) < order_key(w[1]), "{} {}", w[0], w[1]);
        }
    }
}
