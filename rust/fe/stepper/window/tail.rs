//! The coupled reduced tail behind the moving window (issue 33). Behind the train the line is
//! linear and time-invariant (no wheels), so a block that leaves the window at the rear need not
//! be cut off: it is reduced Craig–Bampton style and stepped with the window in the same Newmark
//! step. A block's boundary DOFs (those coupled by K, C or M to another block: the rail's end
//! nodes at its cuts) stay physical; its interior is the static constraint modes Ψ = −K_II⁻¹ K_IB
//! plus its fixed-interface normal modes Φ (the modes of M_II, K_II), those that matter
//! at its deck's probes (`TAIL_MODE_TOL`):
//! u = T y, T = [[I, 0], [Ψ, Φ]], y = [u_B; η], and the block's matrices are Tᵀ M T, Tᵀ C T
//! (its low-rank modal damping included), Tᵀ K T (dense, cached by the block's signature: a line
//! of identical spans computes one basis). Neighbouring tail blocks, and the front tail block
//! and the window, are coupled by the global matrices' entries between their boundary DOFs.
//!
//! The step is the monolithic Newmark step of window + tail, by block elimination: with the
//! tail's effective matrix Â_t (tail/system.rs: each block's modes condensed onto its boundary,
//! the boundaries factored once per jump), its right-hand side r_t, and Â_wt the
//! coupling to the window, the window solves (Â_w − Â_wt Â_t⁻¹ Â_tw) x_w = r_w − Â_wt Â_t⁻¹ r_t
//! (the Schur complement is a rank-p update of the window's own factor on its p rows coupled
//! to the tail, `EffectiveFactor::set_update`; the unit-load columns of the contact are its
//! columns), then x_t = Â_t⁻¹ r_t − Z x_w, Z = Â_t⁻¹ Â_tw. Nothing is dropped but the modes
//! of least reach at the probes of each block's deck, when it joins the tail (its state u, v, a
//! is projected: y = P u, P the left inverse of T that keeps the boundary values and takes the
//! interior's M_II-orthogonal projection onto the modes; the motion in the modes left out is
//! lost, measured at the probes: `tail_projection_error`) and later as they decay (`prune`),
//! and the blocks dropped at the far end once quiet (rear.rs). The accelerations are made
//! consistent with the equation of motion after every such change (`consistent`).
pub(super) mod system;

use std::rc::Rc;

use nalgebra::{DMatrix, DVector};

use super::basis::{leave_out, LeftOut, ProbeView, Reduced};
use crate::error::Result;
use crate::fe::assembly::Csc;
use crate::fe::low_rank::{LowRank, Term};
use crate::fe::newmark::{update_and_predict, Newmark, Predictors, StateMut};
use system::{BlockMats, BlockStep, Coupling, TailSystem};

/// One block in the tail.
pub(super) struct Joined {
    pub(super) block: usize,
    /// The block's first global DOF.
    pub(super) start: usize,
    red: Rc<Reduced>,
    /// The coordinates of its basis it keeps (its boundary, then modes), and the first in the tail.
    keep: Vec<usize>,
    off: usize,
    /// Its deck's probes (block rows, scales when it joined) and the reach left out at each.
    views: Vec<ProbeView>,
    left: LeftOut,
    /// The probe DOFs' accelerations before its last change (joining, pruning), until made
    /// consistent (`Tail::consistent`); empty when none is pending.
    a_before: Vec<f64>,
    /// The global DOFs its deck's probes read, and the rows of T on them.
    pub(super) probe_dofs: Vec<usize>,
    probe_t: DMatrix<f64>,
    /// Its condensed step (tail/system.rs): made at the first `rebuild` after it joins, and
    /// from the one it had (`BlockStep::without`) when it leaves out modes.
    step: Option<Rc<BlockStep>>,
}

/// The tail: its blocks (the far end first), state in the reduced coordinates, its factored
/// effective matrix and the coupling to the window.
#[derive(Default)]
pub(super) struct Tail {
    pub(super) blocks: Vec<Joined>,
    y: Vec<f64>,
    yv: Vec<f64>,
    ya: Vec<f64>,
    q: Predictors,
    sys: Option<TailSystem>,
    /// Â_t⁻¹ r_t of the step.
    rhs: Vec<f64>,
    /// Window row (from the window's first DOF) ↔ tail coordinate.
    wt: Vec<Coupling>,
    /// Window rows coupled to the tail, and Z = Â_t⁻¹ Â_tw (column j for iface[j], at j·n).
    iface: Vec<usize>,
    z: Vec<f64>,
    /// The couplings between the far-end block and the next one (tail coordinates), for the
    /// force that cut would carry.
    far_cut: Vec<Coupling>,
    /// Blocks that joined since the last `rebuild` (their accelerations made consistent there).
    fresh: Vec<usize>,
    /// Accelerations changed at the probes (`take_changes`).
    changes: Vec<(usize, Vec<f64>)>,
    /// The probes' sums of `advance` (scratch).
    probe_acc: Vec<f64>,
    /// a0 and a1 of the Newmark constants (K̂ = K + a0 M + a1 C of the couplings).
    a01: (f64, f64),
}

impl Tail {
    pub(super) fn coords(&self) -> usize {
        self.y.len()
    }

    /// Block `block` (global DOFs start..start + n, state u, v, a on them) joins the tail at its
    /// front with the modes the probes of its deck (`views`) need: every mode but those of least
    /// reach whose reach summed stays within `tol` at every probe; `probe_dofs` its deck's probe
    /// DOFs (global); t (s) the time it joins (what it leaves out ages from then). Returns the
    /// modes kept and the projection's change at the probe DOFs (T P x − x of u, v, a), for the
    /// caller to set against the probes' scales.
    pub(super) fn join(
        &mut self,
        (block, start): (usize, usize),
        red: Rc<Reduced>,
        state: [&[f64]; 3],
        (probe_dofs, views): (Vec<usize>, Vec<ProbeView>),
        tol: f64,
        t: f64,
    ) -> (usize, [Vec<f64>; 3]) {
        let nb = red.bnd.len();
        let full: Vec<DVector<f64>> = state.iter().map(|x| &red.p * DVector::from_column_slice(x)).collect();
        let cand = (nb..red.size()).map(|c| (c, red.reach(c, [full[0][c], full[1][c], full[2][c]], &views))).collect();
        let mut left = LeftOut::new(views.len(), t);
        let out = leave_out(cand, &views, &left.total(), tol);
        for (c, r) in &out {
            left.add(red.rate(*c), r);
        }
        let mut out: Vec<usize> = out.into_iter().map(|(c, _)| c).collect();
        out.sort_unstable();
        let keep: Vec<usize> = (0..red.size()).filter(|c| out.binary_search(c).is_err()).collect();
        let off = self.y.len();
        let probe_t = DMatrix::from_fn(probe_dofs.len(), keep.len(), |i, j| red.t[(probe_dofs[i] - start, keep[j])]);
        let mut lost: [Vec<f64>; 3] = Default::default();
        for ((yf, dst), (l, x)) in
            full.iter().zip([&mut self.y, &mut self.yv, &mut self.ya]).zip(lost.iter_mut().zip(state))
        {
            let yb = DVector::from_iterator(keep.len(), keep.iter().map(|&c| yf[c]));
            let back = &probe_t * &yb;
            *l = probe_dofs.iter().enumerate().map(|(i, &d)| back[i] - x[d - start]).collect();
            dst.extend(yb.iter());
        }
        let modes = keep.len() - nb;
        let a_before = probe_dofs.iter().map(|&d| state[2][d - start]).collect();
        self.fresh.push(self.blocks.len());
        let j = Joined { block, start, red, keep, off, views, left, a_before, probe_dofs, probe_t, step: None };
        self.blocks.push(j);
        (modes, lost)
    }

    /// Every tail block leaves out the modes whose reach has decayed so far that, summed with
    /// what it left out before, it stays within `tol` at every probe of its deck (its
    /// accelerations are made consistent again at the next `rebuild`), at time t (s); what it
    /// left out before aged to t first (`LeftOut`). The modes left out.
    pub(super) fn prune(&mut self, tol: f64, t: f64) -> usize {
        let mut removed = 0;
        let (mut y, mut yv, mut ya) = (Vec::new(), Vec::new(), Vec::new());
        for (bi, b) in self.blocks.iter_mut().enumerate() {
            b.left.age(t);
            let nb = b.red.bnd.len();
            let old_off = b.off;
            let at = |i: usize| [self.y[b.off + i], self.yv[b.off + i], self.ya[b.off + i]];
            let cand = (nb..b.keep.len()).map(|i| (i, b.red.reach(b.keep[i], at(i), &b.views))).collect();
            let out = leave_out(cand, &b.views, &b.left.total(), tol);
            for (i, r) in &out {
                b.left.add(b.red.rate(b.keep[*i]), r);
            }
            let mut out: Vec<usize> = out.into_iter().map(|(i, _)| i).collect();
            out.sort_unstable();
            let kept: Vec<usize> = (0..b.keep.len()).filter(|i| out.binary_search(i).is_err()).collect();
            for &i in &kept {
                let [u, v, a] = at(i);
                y.push(u);
                yv.push(v);
                ya.push(a);
            }
            b.off = y.len() - kept.len();
            if !out.is_empty() {
                removed += out.len();
                if b.a_before.is_empty() {
                    let ya_b = DVector::from_iterator(b.keep.len(), (0..b.keep.len()).map(|i| self.ya[old_off + i]));
                    b.a_before = (&b.probe_t * ya_b).iter().copied().collect();
                }
                b.keep = kept.iter().map(|&i| b.keep[i]).collect();
                // Its condensed step without the modes left out (out: among the modes, from nb);
                // made anew at the next `rebuild` if that fails (H_OO not positive definite).
                let out_modes: Vec<usize> = out.iter().map(|&i| i - nb).collect();
                b.step = b.step.as_ref().and_then(|s| s.without(&out_modes).ok()).map(Rc::new);
                b.probe_t = DMatrix::from_fn(b.probe_dofs.len(), kept.len(), |r, j| b.probe_t[(r, kept[j])]);
                if !self.fresh.contains(&bi) {
                    self.fresh.push(bi);
                }
            }
        }
        (self.y, self.yv, self.ya) = (y, yv, ya);
        removed
    }

    /// The far-end block leaves the tail (its coordinates dropped).
    pub(super) fn drop_far(&mut self) -> Joined {
        let j = self.blocks.remove(0);
        self.fresh.retain(|&i| i > 0);
        self.fresh.iter_mut().for_each(|i| *i -= 1);
        let n = j.keep.len();
        for x in [&mut self.y, &mut self.yv, &mut self.ya] {
            x.drain(..n);
        }
        for b in self.blocks.iter_mut() {
            b.off -= n;
        }
        j
    }

    /// Assemble and factor the tail's effective matrix, its couplings (between its blocks and
    /// with the window on DOFs lo..hi, `window` its global state u, v, a); the accelerations of
    /// the blocks that joined since the last call made consistent with the equation of motion
    /// (the projection leaves out the modes' share of the acceleration, and an inconsistent
    /// acceleration never leaves average-acceleration Newmark: a (−1)ⁿ ringing, measured 2e-4
    /// of the neighbouring deck's peak acceleration on 12 × 30 m); the window's Schur-complement
    /// update (window rows from lo).
    pub(super) fn rebuild(
        &mut self,
        mats: [&Csc; 3],
        nm: &Newmark,
        lo: usize,
        hi: usize,
        window: [&[f64]; 3],
    ) -> Result<LowRank> {
        self.a01 = (nm.a0, nm.a1);
        self.wt.clear();
        self.far_cut.clear();
        self.iface.clear();
        self.z.clear();
        let n = self.y.len();
        if self.blocks.is_empty() {
            self.sys = None;
            self.fresh.clear();
            return Ok(LowRank::default());
        }
        // The coordinate of every boundary DOF (global DOF → tail coordinate), sorted by DOF.
        let mut bmap: Vec<(usize, usize, usize)> = Vec::new(); // (global DOF, coordinate, tail block)
        for (bi, b) in self.blocks.iter().enumerate() {
            for (i, &r) in b.red.bnd.iter().enumerate() {
                bmap.push((b.start + r, b.off + i, bi)); // the boundary: the first coordinates kept
            }
        }
        bmap.sort_unstable();
        let find = |d: usize| bmap.binary_search_by_key(&d, |e| e.0).ok().map(|i| (bmap[i].1, bmap[i].2));
        let mut tt: Vec<Coupling> = Vec::new();
        // Couplings: entries (r, d) of the global matrices, d a boundary DOF of a tail block and
        // r in another tail block or in the window.
        let mut entries: std::collections::BTreeMap<(usize, usize), [f64; 3]> = Default::default();
        for &(d, _, _) in &bmap {
            for (w, mat) in mats.iter().enumerate() {
                for (r, v) in mat.col(d) {
                    entries.entry((r, d)).or_insert([0.0; 3])[w] += v;
                }
            }
        }
        let mut iface = Vec::new();
        for (&(r, d), &[k, m, c]) in &entries {
            let (jd, bd) = find(d).expect("a boundary DOF");
            if r >= lo && r < hi {
                self.wt.push((r - lo, jd, k, m, c));
                iface.push(r - lo);
                if bd == 0 && self.blocks.len() == 1 {
                    self.far_cut.push((r, jd, k, m, c));
                }
            } else if let Some((jr, br)) = find(r) {
                if br != bd {
                    tt.push((jr, jd, k, m, c));
                    if bd == 0 && br == 1 {
                        self.far_cut.push((jr, jd, k, m, c));
                    }
                }
            }
        }
        iface.sort_unstable();
        iface.dedup();
        self.consistent(&tt, lo, window);
        let mut steps = Vec::with_capacity(self.blocks.len());
        for b in self.blocks.iter_mut() {
            let step = match &b.step {
                Some(s) if s.is_for(nm.a0, nm.a1) => s.clone(),
                _ => {
                    let mats = BlockMats { nb: b.red.bnd.len(), keep: &b.keep, kmc: [&b.red.k, &b.red.m, &b.red.c] };
                    Rc::new(BlockStep::new(&mats, nm.a0, nm.a1)?)
                }
            };
            b.step = Some(step.clone());
            steps.push((b.off, step));
        }
        let mut fact = TailSystem::new(n, steps, &tt, nm.a0, nm.a1)?;
        // Z = Â_t⁻¹ Â_tw and the Schur complement S = Â_wt Z on the window's rows coupled to the tail.
        let p = iface.len();
        let mut z = vec![0.0; n * p];
        for &(rw, jt, k, m, c) in &self.wt {
            let col = iface.binary_search(&rw).expect("an interface row");
            z[col * n + jt] += k + nm.a0 * m + nm.a1 * c;
        }
        for col in 0..p {
            fact.solve(&mut z[col * n..(col + 1) * n]);
        }
        let mut s = DMatrix::<f64>::zeros(p, p);
        for &(rw, jt, k, m, c) in &self.wt {
            let row = iface.binary_search(&rw).expect("an interface row");
            for col in 0..p {
                s[(row, col)] += (k + nm.a0 * m + nm.a1 * c) * z[col * n + jt];
            }
        }
        let s = (&s + s.transpose()) * 0.5;
        // −S as rank-one terms −λ v vᵀ (the update the window's factor solves with).
        let eig = nalgebra::SymmetricEigen::new(s);
        let terms = (0..p)
            .filter(|&i| eig.eigenvalues[i] != 0.0)
            .map(|i| Term {
                dofs: iface.clone(),
                u: eig.eigenvectors.column(i).iter().copied().collect(),
                d: -eig.eigenvalues[i],
            })
            .collect();
        self.sys = Some(fact);
        self.iface = iface;
        self.z = z;
        self.rhs.resize(n, 0.0);
        self.q.set(nm, &self.y, &self.yv, &self.ya);
        Ok(LowRank { terms })
    }

    /// Before the window's solve: the tail's right-hand side (its own and the coupling to the
    /// window's predictors `qw`), y_t = Â_t⁻¹ r_t, and the window's right-hand side `rw` (window
    /// rows) condensed: + M_wt q₁ + C_wt q₂ of the tail − Â_wt y_t, as terms `add(row, v)`
    /// (rw[row] += v, in this order: the window's step solve takes them as its loads).
    pub(super) fn condense(&mut self, qw: &Predictors, mut add: impl FnMut(usize, f64)) {
        let Some(sys) = &mut self.sys else { return };
        self.rhs.iter_mut().for_each(|x| *x = 0.0);
        for &(rw_i, jt, _, m, c) in &self.wt {
            self.rhs[jt] += m * qw.q1[rw_i] + c * qw.q2[rw_i];
            add(rw_i, m * self.q.q1[jt] + c * self.q.q2[jt]);
        }
        sys.gather_solve(&self.q.q1, &self.q.q2, &mut self.rhs);
        let (a0, a1) = self.a01;
        for &(rw_i, jt, k, m, c) in &self.wt {
            // (x + (−w) is x − w exactly.)
            add(rw_i, -((k + a0 * m + a1 * c) * self.rhs[jt]));
        }
    }

    /// After the window's solve (its new displacement `xw`, window rows): x_t = y_t − Z x_w, the
    /// Newmark update of the tail, and its probes' DOFs of the global state (u, v, a) from T y.
    /// False when the state is not finite.
    pub(super) fn advance(&mut self, nm: &Newmark, xw: &[f64], u: &mut [f64], v: &mut [f64], a: &mut [f64]) -> bool {
        if self.sys.is_none() {
            return true;
        }
        let n = self.y.len();
        for (col, &rw) in self.iface.iter().enumerate() {
            let x = xw[rw];
            for (r, z) in self.rhs.iter_mut().zip(&self.z[col * n..(col + 1) * n]) {
                *r -= z * x;
            }
        }
        let st = StateMut { u: &mut self.y, v: &mut self.yv, a: &mut self.ya };
        let ok = update_and_predict(nm, &self.rhs, st, &mut self.q);
        // Each probe DOF's sums over the block's coordinates in their order (T by columns).
        let mut acc = std::mem::take(&mut self.probe_acc);
        let isa = crate::fe::simd::isa();
        for b in &self.blocks {
            let (np, k) = (b.probe_dofs.len(), b.keep.len());
            acc.resize(3 * np, 0.0);
            let c = b.off..b.off + k;
            let x = (&self.y[c.clone()], &self.yv[c.clone()], &self.ya[c]);
            system::probe_sums(isa, b.probe_t.as_slice(), np, x.0, x.1, x.2, &mut acc[..3 * np]);
            let (su, rest) = acc[..3 * np].split_at(np);
            let (sv, sa) = rest.split_at(np);
            for (i, &d) in b.probe_dofs.iter().enumerate() {
                (u[d], v[d], a[d]) = (su[i], sv[i], sa[i]);
            }
        }
        self.probe_acc = acc;
        ok
    }

    /// The accelerations of the fresh blocks from the equation of motion on their rows, M ÿ =
    /// −(K y + C ẏ) − (M ÿ of the others) − the window's coupling (the blocks' matrices and
    /// the couplings `tt` between them).
    fn consistent(&mut self, tt: &[Coupling], lo: usize, window: [&[f64]; 3]) {
        if self.fresh.is_empty() {
            return;
        }
        let n = self.y.len();
        let mut res = vec![0.0; n];
        // −K y, then −C ẏ, then −M ÿ, each column by column and down each column (the order of
        // a product by the matrices stored by columns: the residual cancels, its rounding shows).
        let mut by_col: Vec<&Coupling> = tt.iter().collect();
        by_col.sort_by_key(|e| (e.1, e.0));
        for (w, x) in [&self.y, &self.yv, &self.ya].into_iter().enumerate() {
            let pick = |e: &Coupling| [e.2, e.4, e.3][w];
            let mut cp = by_col.iter().peekable();
            for b in &self.blocks {
                let mat = [&b.red.k, &b.red.c, &b.red.m][w];
                for (j, &cj) in b.keep.iter().enumerate() {
                    let xj = -x[b.off + j];
                    let col = b.off + j;
                    let mut after = Vec::new();
                    while let Some(e) = cp.next_if(|e| e.1 == col) {
                        if e.0 < b.off {
                            if xj != 0.0 {
                                res[e.0] += pick(e) * xj;
                            }
                        } else {
                            after.push(*e);
                        }
                    }
                    if xj == 0.0 {
                        continue;
                    }
                    for (i, &ci) in b.keep.iter().enumerate() {
                        res[b.off + i] += mat[(ci, cj)] * xj;
                    }
                    for e in after {
                        res[e.0] += pick(e) * xj;
                    }
                }
            }
        }
        let [u, v, a] = window;
        for &(rw, jt, kk, mm, cc) in &self.wt {
            res[jt] -= kk * u[lo + rw] + cc * v[lo + rw] + mm * a[lo + rw];
        }
        for &bi in &self.fresh {
            let b = &mut self.blocks[bi];
            let idx = &b.keep;
            let r = DVector::from_iterator(idx.len(), (0..idx.len()).map(|i| res[b.off + i]));
            if let Some(d) = mass_solve(&b.red.m, idx, b.red.bnd.len(), r) {
                for (i, di) in d.iter().enumerate() {
                    self.ya[b.off + i] += di;
                }
            }
            if !b.a_before.is_empty() {
                let ya_b = DVector::from_iterator(idx.len(), (0..idx.len()).map(|i| self.ya[b.off + i]));
                let after = &b.probe_t * ya_b;
                let change = b.a_before.iter().zip(after.iter()).map(|(x, y)| y - x).collect();
                self.changes.push((b.block, change));
                b.a_before.clear();
            }
        }
        self.fresh.clear();
    }

    /// The changes of the probe DOFs' accelerations (tail block, per probe DOF) that joining or
    /// pruning made, once the accelerations are consistent again, since the last call.
    pub(super) fn take_changes(&mut self) -> Vec<(usize, Vec<f64>)> {
        std::mem::take(&mut self.changes)
    }

    /// The probe DOFs of the tail block of `block` (global), if it is in the tail.
    pub(super) fn probe_dofs_of(&self, block: usize) -> Option<&[usize]> {
        self.blocks.iter().find(|b| b.block == block).map(|b| b.probe_dofs.as_slice())
    }

    /// The force (N) the cut between the far-end block and the next would carry now (the largest
    /// entry of K u + C v + M a across it).
    pub(super) fn far_cut_force(&self) -> f64 {
        let mut f: Vec<(usize, f64)> = Vec::new();
        for &(r, d, k, m, c) in &self.far_cut {
            let x = k * self.y[d] + c * self.yv[d] + m * self.ya[d];
            match f.iter_mut().find(|e| e.0 == r) {
                Some(e) => e.1 += x,
                None => f.push((r, x)),
            }
        }
        f.iter().fold(0.0f64, |p, e| p.max(e.1.abs()))
    }
}

/// M⁻¹ r for the rows and columns `idx` of a block's reduced mass `m` (its first `nb` the
/// boundary): where M is I among the modes (basis.rs), by the boundary's Schur complement,
/// M = [[A, B], [Bᵀ, I]]: (A − B Bᵀ) d_B = r_B − B r_η, d_η = r_η − Bᵀ d_B (nb² operations per
/// mode instead of a Cholesky of the block's order cubed, at each joining and pruning); a dense
/// Cholesky otherwise. None when M is not positive definite.
pub(super) fn mass_solve(m: &DMatrix<f64>, idx: &[usize], nb: usize, r: DVector<f64>) -> Option<DVector<f64>> {
    let s = idx.len();
    let identity = (nb..s).all(|j| (nb..s).all(|i| m[(idx[i], idx[j])] == if i == j { 1.0 } else { 0.0 }));
    if !identity {
        let mb = DMatrix::from_fn(s, s, |i, j| m[(idx[i], idx[j])]);
        return mb.cholesky().map(|ch| ch.solve(&r));
    }
    let b = DMatrix::from_fn(nb, s - nb, |i, j| m[(idx[i], idx[nb + j])]);
    let schur = DMatrix::from_fn(nb, nb, |i, j| m[(idx[i], idx[j])]) - &b * b.transpose();
    let (rb, re) = (r.rows(0, nb).into_owned(), r.rows(nb, s - nb).into_owned());
    let db = schur.cholesky()?.solve(&(rb - &b * &re));
    let de = re - b.transpose() * &db;
    Some(DVector::from_iterator(s, db.iter().chain(de.iter()).copied()))
}
