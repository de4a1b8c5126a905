//! The window's rear: blocks leaving it into the coupled reduced tail (tail.rs), on the
//! geometric rule alone, and blocks dropped at the tail's far end once quiet; and the decks'
//! probes' magnitudes that the rules for leaving out modes and for dropping read.
use std::rc::Rc;

use super::basis::{ProbeView, Reduced, DROP_TOL, JOIN_SHARE, TAIL_MODE_TOL};
use super::{restricted, WindowRun, BASES_KEPT};
use crate::error::Result;
use crate::fe::assembly::Csc;

/// A block at the tail's far end is dropped (its deck's probes then read zero, counted in
/// `decks_settled`) once, over at least `DROP_MIN_S` since the last check, no probe of its deck
/// has moved by more than `HISTORY_DROP_TOL` of its largest magnitude (what its records lose
/// by reading zero: within the 1e-4 of the histories' tolerance) nor swung beyond its peaks
/// by more than `basis::DROP_TOL` of them (the smaller of the largest value and minus the least so far,
/// widened by that), and the cut between it and the next block has carried at most
/// `DROP_CUT_TOL` of the largest static wheel load. The recent motion stands for the motion to
/// come (it decays): an estimate, not a bound.
pub(super) const HISTORY_DROP_TOL: f64 = 5e-5;
pub(super) const DROP_CUT_TOL: f64 = 1e-5;
/// The least time (s) over which the recent motion is measured: a few periods of a deck's
/// first mode (2–10 Hz for 15 to 60 m spans).
pub(super) const DROP_MIN_S: f64 = 1.0;

/// The rows of the block s..e coupled by K, M or C to a DOF outside it (block numbering).
fn boundary(mats: [&Csc; 3], s: usize, e: usize) -> Vec<usize> {
    let mut b: Vec<usize> = Vec::new();
    for mat in mats {
        for j in s..e {
            if mat.col(j).any(|(r, _)| r < s || r >= e) {
                b.push(j - s);
            }
        }
    }
    b.sort_unstable();
    b.dedup();
    b
}

impl WindowRun<'_> {
    /// The largest magnitudes so far (and since the last drop check) of the probes of the decks
    /// in the window and in the tail.
    pub(super) fn track_scales(&mut self) {
        let tail = self.tail.blocks.iter().map(|j| j.block);
        for b in tail.chain(self.b_lo..self.b_hi) {
            let Some(dk) = self.blocks.deck[b] else { continue };
            let p = &mut self.probes[dk];
            let all = p.funcs.iter().zip(p.scale.iter_mut()).zip(p.ext.iter_mut()).zip(p.recent.iter_mut());
            for ((((f, moving), s), e), r) in all {
                let (u, v, a) = if *moving {
                    // The three sums in one pass over the functional, each in its order from
                    // −0.0 as `Iterator::sum` adds (the same bits as three passes).
                    let (mut u, mut v, mut a) = (-0.0f64, -0.0f64, -0.0f64);
                    for &(d, c) in f {
                        u += c * self.u[d];
                        v += c * self.v[d];
                        a += c * self.a[d];
                    }
                    (u, v.abs(), a)
                } else {
                    (f.iter().map(|&(d, c)| c * self.u[d]).sum::<f64>(), 0.0, 0.0)
                };
                s[0] = s[0].max(u.abs());
                r[0] = r[0].max(u.abs());
                (e[0], e[1]) = (e[0].min(u), e[1].max(u));
                if *moving {
                    s[1] = s[1].max(v);
                    s[2] = s[2].max(a.abs());
                    r[1] = r[1].max(v);
                    r[2] = r[2].max(a.abs());
                    (e[2], e[3]) = (e[2].min(a), e[3].max(a));
                }
            }
        }
    }

    /// Block b leaves the window into the tail: reduced onto its basis (found by its signature
    /// or built), its state projected; the change that made at its deck's probes is measured.
    pub(super) fn depart(&mut self, b: usize, x_rear: f64, t: f64) -> Result<()> {
        let (s, e) = (self.blocks.start[b], self.blocks.start[b + 1]);
        self.behind_seen = self.behind_seen.min(x_rear - self.blocks.x1[b]);
        let inf = &self.model.infra;
        let bnd = boundary([&inf.k, &inf.m, &inf.c], s, e);
        let (k, m, c, lr, sig) = restricted(self.model, s, e)?;
        let deck = self.blocks.deck[b];
        let sig = sig.with(&bnd).with(&[usize::from(deck.is_some())]);
        let idx = self
            .bases
            .index_or(sig, || Reduced::new(&m, &k, &c, &lr, &bnd, (deck.is_some(), &self.nm)).map(Rc::new))?;
        let red = Rc::clone(self.bases.get(idx));
        self.bases.keep_recent(BASES_KEPT, usize::MAX);
        let mut dofs: Vec<usize> = deck
            .map(|dk| self.probes[dk].funcs.iter().flat_map(|(f, _)| f.iter().map(|&(d, _)| d)).collect())
            .unwrap_or_default();
        dofs.retain(|&d| d >= s && d < e);
        dofs.sort_unstable();
        dofs.dedup();
        let state = [&self.u[s..e], &self.v[s..e], &self.a[s..e]];
        let views: Vec<ProbeView> = deck
            .map(|dk| {
                let p = &self.probes[dk];
                let f = p.funcs.iter().zip(&p.scale).zip(&p.ext);
                f.map(|(((f, moving), sc), x)| ProbeView {
                    terms: f.iter().filter(|&&(d, _)| d >= s && d < e).map(|&(d, c)| (d - s, c)).collect(),
                    moving: *moving,
                    scale: *sc,
                    headroom: [x[1].min(-x[0]).max(0.0), x[3].min(-x[2]).max(0.0)],
                })
                .collect()
            })
            .unwrap_or_default();
        let (modes, lost) = self.tail.join((b, s), red, state, (dofs.clone(), views), JOIN_SHARE * TAIL_MODE_TOL, t);
        self.info.max_modes_kept = self.info.max_modes_kept.max(modes);
        if deck.is_some() {
            // The displacement and rate lost at the probes; the acceleration once made consistent
            // (`tail_changes`, at the rebuild that follows).
            self.info.tail_projection_error =
                self.info.tail_projection_error.max(self.probe_change(b, &dofs, &lost[0], 0));
            self.info.tail_projection_error =
                self.info.tail_projection_error.max(self.probe_change(b, &dofs, &lost[1], 1));
            self.info.decks_continued += 1;
        }
        for i in s..e {
            (self.u[i], self.v[i], self.a[i]) = (0.0, 0.0, 0.0);
        }
        self.info.max_continued = self.info.max_continued.max(self.tail.blocks.len());
        Ok(())
    }

    /// The largest change `x` (at the probe DOFs `dofs` of block b's deck) makes at a probe of
    /// that deck: its value (`which` = 0), rate (1) or acceleration (2), over the probe's scale.
    pub(super) fn probe_change(&self, b: usize, dofs: &[usize], x: &[f64], which: usize) -> f64 {
        let Some(dk) = self.blocks.deck[b] else { return 0.0 };
        let p = &self.probes[dk];
        let mut worst = 0.0f64;
        for ((f, moving), sc) in p.funcs.iter().zip(&p.scale) {
            if which > 0 && !*moving {
                continue;
            }
            let v: f64 = f.iter().filter_map(|&(d, c)| dofs.binary_search(&d).ok().map(|i| c * x[i])).sum();
            worst = worst.max(v.abs() / sc[which].max(f64::MIN_POSITIVE));
        }
        worst
    }

    /// The acceleration changes at the probes of tail blocks made consistent since the last call,
    /// into `tail_projection_error`.
    pub(super) fn tail_changes(&mut self) {
        for (b, change) in self.tail.take_changes() {
            let dofs = self.tail.probe_dofs_of(b).map(|d| d.to_vec()).unwrap_or_default();
            let e = self.probe_change(b, &dofs, &change, 2);
            self.info.tail_projection_error = self.info.tail_projection_error.max(e);
        }
    }

    /// At a jump: the block at the tail's far end is dropped if quiet over the time since the
    /// last check (at least `DROP_MIN_S`); the recent measures start again.
    pub(super) fn drop_quiet(&mut self, t: f64) {
        if t - self.checked_t < DROP_MIN_S {
            return;
        }
        if let Some(far) = self.tail.blocks.first() {
            let probes_quiet = self.blocks.deck[far.block].is_none_or(|dk| {
                let p = &self.probes[dk];
                p.funcs.iter().zip(&p.scale).zip(&p.ext).zip(&p.recent).all(|((((_, moving), s), e), r)| {
                    let head = [e[1].min(-e[0]).max(0.0), e[3].min(-e[2]).max(0.0)];
                    let ok0 = r[0] <= HISTORY_DROP_TOL * s[0] && r[0] <= head[0] + DROP_TOL * s[0];
                    let ok_rate = r[1] <= HISTORY_DROP_TOL * s[1];
                    let ok_acc = r[2] <= HISTORY_DROP_TOL * s[2] && r[2] <= head[1] + DROP_TOL * s[2];
                    ok0 && (!*moving || (ok_rate && ok_acc))
                })
            });
            let cut = self.far_cut_recent / self.max_wheel_load;
            if probes_quiet && cut <= DROP_CUT_TOL {
                let j = self.tail.drop_far();
                for &d in &j.probe_dofs {
                    (self.u[d], self.v[d], self.a[d]) = (0.0, 0.0, 0.0);
                }
                if self.blocks.deck[j.block].is_some() {
                    self.info.decks_settled += 1;
                }
                self.info.rear_cut_force_ratio = self.info.rear_cut_force_ratio.max(cut);
            }
        }
        self.info.modes_pruned += self.tail.prune(TAIL_MODE_TOL, t);
        self.checked_t = t;
        self.far_cut_recent = 0.0;
        for p in self.probes.iter_mut() {
            p.recent.iter_mut().for_each(|r| *r = [0.0; 3]);
        }
    }
}
