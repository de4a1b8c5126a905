//! The blocks a moving window is made of: the track before the first deck, every deck (a
//! simply supported span or a continuous unit) with the track on it, and the track after the
//! last deck. A block is a contiguous range of DOFs (the layout numbers them along x), so a
//! window of whole blocks is the DOF range lo..hi and the system it solves is the principal
//! submatrix of the global one on that range: every DOF outside it held at zero (Dirichlet).
//! Restricted matrices are compared by value (`Signature`): on a line of identical spans the
//! window's matrices repeat after each jump, and one factor (one tail basis) serves them all.
use crate::fe::assembly::Csc;
use crate::fe::layout::{DofKind, Layout};
use crate::fe::low_rank::{LowRank, Term};

/// The blocks of a layout, in order along the line.
pub(super) struct Blocks {
    /// First DOF of every block, then the number of DOFs (blocks + 1 entries).
    pub(super) start: Vec<usize>,
    /// Where each block begins and ends along x (m): the decks' ends, the midpoint of a joint
    /// between two decks; −∞ and +∞ for the track before the first deck and after the last.
    pub(super) x0: Vec<f64>,
    pub(super) x1: Vec<f64>,
    /// The deck of each block (None: the track before the first deck or after the last).
    pub(super) deck: Vec<Option<usize>>,
}

impl Blocks {
    /// The blocks, or why the layout has none a window can use: every deck's DOFs and the
    /// track over it must be one contiguous range of the DOF numbering (true when no deck end
    /// at a joint has a vertical DOF of its own next to the neighbour's, e.g. rigid bearings).
    pub(super) fn of(layout: &Layout) -> std::result::Result<Blocks, String> {
        let decks = &layout.decks;
        let nd = decks.len();
        if nd == 0 {
            return Err("no deck".into());
        }
        if layout.rail_w.is_empty() {
            return Err("no track (track \"none\"): the wheels run on the decks".into());
        }
        for d in 1..nd {
            if decks[d].x_start < decks[d - 1].x_end() - 1e-9 {
                return Err(format!("decks {} and {d} overlap along x", d - 1));
            }
        }
        let mut cut = Vec::with_capacity(nd + 1);
        cut.push(decks[0].x_start);
        for d in 1..nd {
            cut.push(0.5 * (decks[d - 1].x_end() + decks[d].x_start));
        }
        cut.push(decks[nd - 1].x_end());
        // A track DOF at a cut belongs to the block behind it (the deck before the joint).
        let block_of = |i: usize| match layout.dof_kind[i] {
            DofKind::DeckW(d) | DofKind::DeckT(d) => d + 1,
            _ => cut.partition_point(|&c| c < layout.dof_x[i]),
        };
        let n = layout.n_dof;
        let mut start = vec![0usize; nd + 3];
        let mut last = 0;
        for i in 0..n {
            let b = block_of(i);
            if b < last {
                return Err(format!(
                    "DOF {i} (x = {:.3} m) of block {b} follows one of block {last}: a deck's DOFs are not one range",
                    layout.dof_x[i]
                ));
            }
            for s in start.iter_mut().take(b + 1).skip(last + 1) {
                *s = i;
            }
            last = b;
        }
        for s in start.iter_mut().skip(last + 1) {
            *s = n;
        }
        let nb = nd + 2;
        for b in 1..nb - 1 {
            if start[b + 1] == start[b] {
                return Err(format!("deck {} has no DOF", b - 1));
            }
        }
        let x0 = (0..nb).map(|b| if b == 0 { f64::NEG_INFINITY } else { cut[b - 1] }).collect();
        let x1 = (0..nb).map(|b| if b == nb - 1 { f64::INFINITY } else { cut[b] }).collect();
        let deck = (0..nb).map(|b| if b == 0 || b == nb - 1 { None } else { Some(b - 1) }).collect();
        Ok(Blocks { start, x0, x1, deck })
    }

    pub(super) fn len(&self) -> usize {
        self.x0.len()
    }

    /// DOFs of blocks b0..b1.
    pub(super) fn dofs(&self, b0: usize, b1: usize) -> (usize, usize) {
        (self.start[b0], self.start[b1])
    }
}

/// The principal submatrix of `c` on DOFs lo..hi, numbered from lo.
pub(super) fn restrict(c: &Csc, lo: usize, hi: usize) -> Csc {
    let mut col_ptr = Vec::with_capacity(hi - lo + 1);
    let (mut row_idx, mut val) = (Vec::new(), Vec::new());
    col_ptr.push(0);
    for j in lo..hi {
        for (r, v) in c.col(j) {
            if r >= lo && r < hi {
                row_idx.push(r - lo);
                val.push(v);
            }
        }
        col_ptr.push(row_idx.len());
    }
    Csc::from_parts(hi - lo, col_ptr, row_idx, val)
}

/// The terms of `lr` on DOFs lo..hi, numbered from lo; an error when a term lies partly
/// inside (a deck's modal damping lies on that deck's DOFs: inside a block or outside it).
pub(super) fn restrict_low_rank(lr: &LowRank, lo: usize, hi: usize) -> std::result::Result<LowRank, String> {
    let mut terms = Vec::new();
    for t in &lr.terms {
        let inside = t.dofs.iter().filter(|&&d| d >= lo && d < hi).count();
        if inside == t.dofs.len() && inside > 0 {
            terms.push(Term { dofs: t.dofs.iter().map(|&d| d - lo).collect(), u: t.u.clone(), d: t.d });
        } else if inside > 0 {
            return Err("a modal-damping term spans two blocks".into());
        }
    }
    Ok(LowRank { terms })
}

/// Relative difference (of each matrix's largest entry) below which two restricted systems
/// are taken as the same: a factor or a basis of one serves the other. Identical spans differ
/// by more than rounding: the track's and each deck's Rayleigh coefficients come from the
/// deck's own computed modes, so C of two windows of identical 30 m decks differs by up to
/// 6e-9 of its largest entry (K by 1e-13; measured on 14 × 30 m), and an entry that cancels to
/// zero in one is a rounding residue in the other. 1e-8 takes them as equal: a reused factor
/// then solves K̂ = K + a0 M + a1 C off by ~1e-9 of its largest entry (a1 C is a fifth of K̂
/// there), far inside the window's 1e-6 and 1e-4 tolerances.
pub(super) const SAME_REL: f64 = 1e-8;

/// A matrix as compared: order, column pointers, rows, values, the largest magnitude.
type Compared = (usize, Vec<u32>, Vec<u32>, Vec<f64>, f64);

/// The values of a restricted system (its matrices and low-rank terms), to compare by value.
pub(super) struct Signature {
    mats: Vec<Compared>,
    /// The low-rank terms' DOFs and facts of the system's place (`with`), compared exactly.
    pattern: Vec<usize>,
    /// The low-rank terms' values and their largest magnitude.
    lr: (Vec<f64>, f64),
}

fn amax(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

/// Whether two CSC matrices of one order agree entry by entry within `tol` (an entry absent
/// from one counts as zero there).
fn close(a: (&[u32], &[u32], &[f64]), b: (&[u32], &[u32], &[f64]), tol: f64) -> bool {
    let n = a.0.len() - 1;
    (0..n).all(|j| {
        let (mut p, pe, mut q, qe) = (a.0[j] as usize, a.0[j + 1] as usize, b.0[j] as usize, b.0[j + 1] as usize);
        while p < pe || q < qe {
            let (ra, rb) = (a.1.get(p).filter(|_| p < pe), b.1.get(q).filter(|_| q < qe));
            let (x, y) = match (ra, rb) {
                (Some(&i), Some(&k)) if i == k => {
                    (p, q) = (p + 1, q + 1);
                    (a.2[p - 1], b.2[q - 1])
                }
                (Some(&i), Some(&k)) if i < k => {
                    p += 1;
                    (a.2[p - 1], 0.0)
                }
                (Some(_), None) => {
                    p += 1;
                    (a.2[p - 1], 0.0)
                }
                _ => {
                    q += 1;
                    (0.0, b.2[q - 1])
                }
            };
            if (x - y).abs() > tol {
                return false;
            }
        }
        true
    })
}

impl Signature {
    pub(super) fn of(mats: &[&Csc], lr: &LowRank) -> Signature {
        let m =
            mats.iter().map(|c| (c.n, c.col_ptr.to_vec(), c.row_idx.to_vec(), c.val.clone(), amax(&c.val))).collect();
        let mut pattern = vec![lr.terms.len()];
        let mut vals = Vec::new();
        for t in &lr.terms {
            pattern.push(t.dofs.len());
            pattern.extend_from_slice(&t.dofs);
            vals.extend_from_slice(&t.u);
            vals.push(t.d);
        }
        let mx = amax(&vals);
        Signature { mats: m, pattern, lr: (vals, mx) }
    }

    /// The signature with `extra` facts of the system's place (e.g. its boundary rows) that
    /// must be equal too.
    pub(super) fn with(mut self, extra: &[usize]) -> Signature {
        self.pattern.push(extra.len());
        self.pattern.extend_from_slice(extra);
        self
    }

    pub(super) fn same(&self, o: &Signature) -> bool {
        let lr_tol = SAME_REL * self.lr.1.max(o.lr.1);
        self.pattern == o.pattern
            && self.mats.len() == o.mats.len()
            && self.lr.0.len() == o.lr.0.len()
            && self.lr.0.iter().zip(&o.lr.0).all(|(x, y)| (x - y).abs() <= lr_tol)
            && self
                .mats
                .iter()
                .zip(&o.mats)
                .all(|(a, b)| a.0 == b.0 && close((&a.1, &a.2, &a.3), (&b.1, &b.2, &b.3), SAME_REL * a.4.max(b.4)))
    }
}

/// Objects built for a restricted system, found again by its signature; the least recently
/// used dropped beyond a capacity (`keep_recent`).
pub(super) struct Cache<T> {
    entries: Vec<(Signature, T, u64)>,
    clock: u64,
    pub(super) built: usize,
    pub(super) reused: usize,
}

impl<T> Cache<T> {
    pub(super) fn new() -> Cache<T> {
        Cache { entries: Vec::new(), clock: 0, built: 0, reused: 0 }
    }

    /// The index of the entry for `sig`, built by `make` if there is none.
    pub(super) fn index_or(
        &mut self,
        sig: Signature,
        make: impl FnOnce() -> crate::error::Result<T>,
    ) -> crate::error::Result<usize> {
        self.clock += 1;
        if let Some(i) = self.entries.iter().position(|(s, ..)| s.same(&sig)) {
            self.reused += 1;
            self.entries[i].2 = self.clock;
            return Ok(i);
        }
        self.built += 1;
        self.entries.push((sig, make()?, self.clock));
        Ok(self.entries.len() - 1)
    }

    pub(super) fn get(&self, i: usize) -> &T {
        &self.entries[i].1
    }

    pub(super) fn get_mut(&mut self, i: usize) -> &mut T {
        &mut self.entries[i].1
    }

    /// Drop the least recently used entries beyond `cap`, never entry `pinned` (usize::MAX:
    /// none); the new index of `pinned`.
    pub(super) fn keep_recent(&mut self, cap: usize, pinned: usize) -> usize {
        let stamp = self.entries.get(pinned).map(|e| e.2);
        while self.entries.len() > cap.max(1) {
            let oldest = (0..self.entries.len())
                .filter(|&i| Some(self.entries[i].2) != stamp)
                .min_by_key(|&i| self.entries[i].2);
            let Some(i) = oldest else { break };
            self.entries.remove(i);
        }
        stamp.and_then(|s| self.entries.iter().position(|e| e.2 == s)).unwrap_or(usize::MAX)
    }
}
