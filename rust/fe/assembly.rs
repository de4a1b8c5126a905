//! Assembly of the infrastructure matrices M, C, K from element triplets, and the decks' damping
//! (Rayleigh, or modal: modal_damping.rs).

use crate::error::Result;
use crate::fe::beam;
use crate::fe::deck::{Deck, Mass};
use crate::fe::layout::Layout;
use crate::fe::low_rank::LowRank;
use crate::fe::modal_damping::modal_damping;
use crate::spec::{DampingFit, ModelSpec};
use std::sync::Arc;

/// Compressed sparse column matrix (symmetric matrices stored in full) for matvecs. Its indices
/// are u32, and shared between matrices of one pattern
/// (`share_pattern`: K and M of the infrastructure): on 256 × 30 m spans (130 278 DOFs, about a
/// million entries in each of K, M and C) usize indices held 12 MB more for the whole run and
/// M's own copy of K's pattern 4 MB, against peak memory ≤ the records + 150 MB (issue 33).
/// Read a column with `col`.
#[derive(Debug, Clone)]
pub struct Csc {
    pub n: usize,
    pub col_ptr: Arc<[u32]>,
    pub row_idx: Arc<[u32]>,
    pub val: Vec<f64>,
}

/// An index or a count of a sparse matrix as u32 (at most 2³² − 1 DOFs and entries: a model of
/// that size would need hundreds of GB first).
fn index32(i: usize) -> u32 {
    u32::try_from(i).expect("a sparse matrix of fewer than 2^32 rows and entries")
}

impl Csc {
    pub fn from_triplets(n: usize, t: &[(usize, usize, f64)]) -> Csc {
        // In the order of a stable sort by (column, row), so that duplicates add in the input's
        // order: bucketed by column (stably), then each column stably by row.
        let mut start = vec![0usize; n + 1];
        for a in t {
            start[a.1 + 1] += 1;
        }
        for j in 0..n {
            start[j + 1] += start[j];
        }
        let mut next = start.clone();
        let mut sorted = vec![(0usize, 0usize, 0.0f64); t.len()];
        for &a in t {
            sorted[next[a.1]] = a;
            next[a.1] += 1;
        }
        for j in 0..n {
            sorted[start[j]..start[j + 1]].sort_by_key(|a| a.0);
        }
        let t = sorted;
        index32(n);
        index32(t.len());
        let mut col_ptr = vec![0u32; n + 1];
        let mut row_idx = Vec::with_capacity(t.len());
        let mut val: Vec<f64> = Vec::with_capacity(t.len());
        let mut last: Option<(usize, usize)> = None;
        for &(i, j, v) in &t {
            if last == Some((i, j)) {
                *val.last_mut().unwrap() += v;
            } else {
                row_idx.push(i as u32);
                val.push(v);
                col_ptr[j + 1] += 1;
                last = Some((i, j));
            }
        }
        for j in 0..n {
            col_ptr[j + 1] += col_ptr[j];
        }
        Csc { n, col_ptr: col_ptr.into(), row_idx: row_idx.into(), val }
    }

    /// Hold `other`'s pattern instead of an equal copy of it (nothing changes when they differ).
    pub fn share_pattern(&mut self, other: &Csc) {
        if self.n == other.n && self.col_ptr == other.col_ptr && self.row_idx == other.row_idx {
            self.col_ptr = other.col_ptr.clone();
            self.row_idx = other.row_idx.clone();
        }
    }

    /// A matrix of order n from its columns' entries (rows ascending within each): col_ptr
    /// (n + 1 offsets), row_idx, val.
    pub fn from_parts(n: usize, col_ptr: Vec<usize>, row_idx: Vec<usize>, val: Vec<f64>) -> Csc {
        index32(n);
        index32(val.len());
        let col_ptr = col_ptr.into_iter().map(|p| p as u32).collect();
        let row_idx = row_idx.into_iter().map(|i| i as u32).collect();
        Csc { n, col_ptr, row_idx, val }
    }

    /// The entries (row, value) of column j.
    #[inline]
    pub fn col(&self, j: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let r = self.col_ptr[j] as usize..self.col_ptr[j + 1] as usize;
        self.row_idx[r.clone()].iter().map(|&i| i as usize).zip(self.val[r].iter().copied())
    }

    /// y += a · A x
    pub fn mul_add(&self, a: f64, x: &[f64], y: &mut [f64]) {
        for (j, &x_j) in x[..self.n].iter().enumerate() {
            let xj = a * x_j;
            if xj == 0.0 {
                continue;
            }
            for (i, v) in self.col(j) {
                y[i] += v * xj;
            }
        }
    }
    pub fn quad(&self, x: &[f64]) -> f64 {
        let mut y = vec![0.0; self.n];
        self.mul_add(1.0, x, &mut y);
        x.iter().zip(&y).map(|(a, b)| a * b).sum()
    }
    pub fn triplets(&self) -> Vec<(usize, usize, f64)> {
        let mut t = Vec::with_capacity(self.val.len());
        for j in 0..self.n {
            t.extend(self.col(j).map(|(i, v)| (i, j, v)));
        }
        t
    }
}

/// Rayleigh coefficients (α, β) giving damping ratio ζ at circular frequencies ω1, ω2.
pub fn rayleigh(zeta: f64, w1: f64, w2: f64) -> (f64, f64) {
    if zeta == 0.0 {
        return (0.0, 0.0);
    }
    if (w2 - w1).abs() < 1e-12 * w1 {
        return (zeta * w1, zeta / w1);
    }
    (2.0 * zeta * w1 * w2 / (w1 + w2), 2.0 * zeta / (w1 + w2))
}

pub struct Infrastructure {
    pub m: Csc,
    pub c: Csc,
    pub k: Csc,
    /// First two circular frequencies of every bare deck (rad/s).
    pub deck_omegas: Vec<(f64, f64)>,
    /// Rayleigh (α, β) of every deck and of the rail; a deck with modal damping has (0, β) of
    /// its stiffness-proportional part.
    pub deck_rayleigh: Vec<(f64, f64)>,
    /// Modes of every deck given exactly its ratio by modal damping (0 = Rayleigh damping).
    pub deck_modal_modes: Vec<usize>,
    /// The decks' modal damping, C's low-rank part (low_rank.rs): C = `c` + `c_low_rank`.
    pub c_low_rank: LowRank,
    pub rail_rayleigh: (f64, f64),
}

/// Which parts of the infrastructure to assemble.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Parts {
    /// Decks and their supports only (the bare bridge).
    Decks,
    /// Decks, rail and every support chain (what the time loop runs on).
    All,
}

pub fn assemble(spec: &ModelSpec, lay: &Layout, deck: &Deck) -> Result<Infrastructure> {
    assemble_parts(spec, lay, deck, Parts::All)
}

/// The two lowest circular frequencies (rad/s) of deck `d` with mass per length `mu` (kg/m).
fn first_two(deck: &Deck, d: usize, mu: f64) -> Result<(f64, f64)> {
    let w = deck.omegas_with(d, mu, 2)?;
    if w.len() < 2 {
        return Err(crate::error::TtbiError::Factorization("deck has fewer than two vibration modes".into()));
    }
    Ok((w[0], w[1]))
}

pub fn assemble_parts(spec: &ModelSpec, lay: &Layout, deck: &Deck, parts: Parts) -> Result<Infrastructure> {
    let n = lay.n_dof;
    let mut tk: Vec<(usize, usize, f64)> = Vec::new();
    let mut tm: Vec<(usize, usize, f64)> = Vec::new();
    let mut tc: Vec<(usize, usize, f64)> = Vec::new();

    let mut deck_omegas = Vec::new();
    let mut fit_omegas = Vec::new();
    let mut deck_rayleigh = Vec::new();
    let mut deck_modal_modes = Vec::new();
    let mut c_low_rank = LowRank::default();
    for (d, dk) in lay.decks.iter().enumerate() {
        // The Rayleigh fit uses the deck's first two frequencies, with or without the track
        // mass smeared on it (DampingFit); the frequencies reported are the model's.
        let om_model = first_two(deck, d, dk.mu)?;
        let ds = &spec.decks[d];
        let om = match ds.rayleigh_frequencies_hz {
            Some([fa, fb]) => (2.0 * std::f64::consts::PI * fa, 2.0 * std::f64::consts::PI * fb),
            None if ds.damping_fit == DampingFit::Deck => om_model,
            None => first_two(deck, d, fit_mass(spec, d, deck))?,
        };
        let (a, b) = match ds.modal_damping_cutoff_hz {
            None => {
                deck_modal_modes.push(0);
                rayleigh(ds.damping_ratio, om.0, om.1)
            }
            Some(fc) => {
                let mu = fit_mass(spec, d, deck);
                let (modes, _) = deck.modes_up_to(d, mu, 2.0 * std::f64::consts::PI * fc, 0)?;
                let (_, mass, _) = deck.beams[d].beam().band_matrices(mu);
                let md = modal_damping(dk, &modes, &mass, ds.damping_ratio, fc)?;
                c_low_rank.terms.extend(md.terms);
                deck_modal_modes.push(md.modes);
                (0.0, md.beta)
            }
        };
        deck_omegas.push(om_model);
        fit_omegas.push(om);
        deck_rayleigh.push((a, b));
        for e in 0..dk.n_elements() {
            let l = dk.nodes_x[e + 1] - dk.nodes_x[e];
            let ke = beam::stiffness(dk.ei, l);
            let me = beam::consistent_mass(dk.mu, l);
            let dofs = dk.element_dofs(e);
            scatter(&dofs, (&ke, &me), (a, b), [&mut tk, &mut tm, &mut tc]);
        }
        for &(node, kv, kr) in &dk.supports {
            if let (Some(kv), Some(w)) = (kv, dk.w_dof[node]) {
                tk.push((w, w, kv));
            }
            if kr > 0.0 {
                let t = dk.t_dof[node];
                tk.push((t, t, kr));
            }
        }
    }
    let t = &spec.track;
    // The rail's Rayleigh damping uses the first deck's two reference frequencies (TTB-2D).
    let (w1, w2) = fit_omegas[0];
    let rail_rayleigh = rayleigh(t.rail_damping_ratio, w1, w2);
    if t.has_rail() && parts == Parts::All {
        let ei = t.rail_E_Pa * t.rail_I_m4;
        for e in 0..lay.rail_nodes_x.len() - 1 {
            let h = lay.rail_nodes_x[e + 1] - lay.rail_nodes_x[e];
            let ke = beam::stiffness(ei, h);
            let me = beam::consistent_mass(t.rail_mass_per_length_kg_per_m, h);
            let dofs = [Some(lay.rail_w[e]), Some(lay.rail_t[e]), Some(lay.rail_w[e + 1]), Some(lay.rail_t[e + 1])];
            scatter(&dofs, (&ke, &me), rail_rayleigh, [&mut tk, &mut tm, &mut tc]);
        }
        for s in &lay.sleepers {
            // Chain: rail → spring/damper 0 → mass 0 → spring 1 → … → last spring → foundation.
            // Validation guarantees that only the last layer is massless.
            let mut top = Some(s.rail_w);
            for (j, layer) in s.layers.iter().enumerate() {
                let bottom = s.layer_dofs[j].or(s.foundation);
                spring(top, bottom, layer.stiffness_N_per_m, &mut tk);
                spring(top, bottom, layer.damping_Ns_per_m, &mut tc);
                if let Some(dm) = s.layer_dofs[j] {
                    tm.push((dm, dm, layer.mass_kg));
                }
                top = s.layer_dofs[j];
            }
        }
    }
    let k = Csc::from_triplets(n, &tk);
    let (mut m, mut c) = (Csc::from_triplets(n, &tm), Csc::from_triplets(n, &tc));
    m.share_pattern(&k);
    c.share_pattern(&k);
    Ok(Infrastructure { m, c, k, deck_omegas, deck_rayleigh, deck_modal_modes, c_low_rank, rail_rayleigh })
}

/// The mass per length (kg/m) deck `d`'s damping is fitted with (`DampingFit`): the Rayleigh
/// fit's two frequencies and the modal damping's modes both take it.
fn fit_mass(spec: &ModelSpec, d: usize, deck: &Deck) -> f64 {
    deck.mass_per_length(
        d,
        match spec.decks[d].damping_fit {
            DampingFit::Deck => Mass::Beam(1.0),
            DampingFit::BareGirder => Mass::Girder,
            DampingFit::WithTrackMass => Mass::Loaded(1.0),
        },
    )
}

/// One element's (K, M) into the triplets [K, M, C], C = alpha M + beta K (Rayleigh (alpha, beta)).
fn scatter(
    dofs: &[Option<usize>; 4],
    (ke, me): (&[[f64; 4]; 4], &[[f64; 4]; 4]),
    (alpha, beta): (f64, f64),
    [tk, tm, tc]: [&mut Vec<(usize, usize, f64)>; 3],
) {
    for a in 0..4 {
        let Some(i) = dofs[a] else { continue };
        for b in 0..4 {
            let Some(j) = dofs[b] else { continue };
            tk.push((i, j, ke[a][b]));
            tm.push((i, j, me[a][b]));
            let c = alpha * me[a][b] + beta * ke[a][b];
            if c != 0.0 {
                tc.push((i, j, c));
            }
        }
    }
}

/// A two-node spring (or damper) of value `k` between DOFs a and b; None = fixed point.
fn spring(a: Option<usize>, b: Option<usize>, k: f64, t: &mut Vec<(usize, usize, f64)>) {
    if k == 0.0 {
        return;
    }
    if let Some(i) = a {
        t.push((i, i, k));
    }
    if let Some(j) = b {
        t.push((j, j, k));
    }
    if let (Some(i), Some(j)) = (a, b) {
        t.push((i, j, -k));
        t.push((j, i, -k));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rayleigh_gives_the_ratio_at_both_frequencies() {
        let (w1, w2) = (20.87, 83.48);
        let (a, b) = rayleigh(0.02, w1, w2);
        for w in [w1, w2] {
            assert!(((a / w + b * w) / 2.0 - 0.02).abs() < 1e-12);
        }
        assert_eq!(rayleigh(0.0, w1, w2), (0.0, 0.0));
    }

    #[test]
    fn matrices_of_one_pattern_share_it_and_others_keep_their_own() {
        let t = |v: f64| vec![(0usize, 0usize, 2.0 * v), (1, 0, -v), (0, 1, -v), (1, 1, v), (2, 2, 3.0)];
        let k = Csc::from_triplets(3, &t(1.0));
        let mut m = Csc::from_triplets(3, &t(0.5));
        m.share_pattern(&k);
        assert!(Arc::ptr_eq(&m.row_idx, &k.row_idx) && Arc::ptr_eq(&m.col_ptr, &k.col_ptr));
        assert_eq!(m.col(0).collect::<Vec<_>>(), vec![(0, 1.0), (1, -0.5)]);
        let mut c = Csc::from_triplets(3, &[(2, 2, 1.0)]);
        c.share_pattern(&k);
        assert!(!Arc::ptr_eq(&c.row_idx, &k.row_idx));
        assert_eq!((c.col(0).count(), c.col(2).collect::<Vec<_>>()), (0, vec![(2, 1.0)]));
    }

    #[test]
    fn triplets_add_in_the_order_of_a_stable_sort() {
        // Duplicates of very different magnitudes (sums that depend on the order of addition):
        // the values the stable sort by (column, row) gives, bit for bit, and the same pattern.
        let n = 7;
        let mut seed: u64 = 7;
        let t: Vec<(usize, usize, f64)> = (0..400)
            .map(|_| {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                let (i, j) = ((seed >> 33) as usize % n, (seed >> 40) as usize % n);
                (i, j, ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 10f64.powi((seed % 17) as i32 - 8))
            })
            .collect();
        let mut r = t.clone();
        r.sort_by_key(|a| (a.1, a.0));
        let (mut rows, mut vals, mut last) = (Vec::new(), Vec::<f64>::new(), None);
        for &(i, j, v) in &r {
            if last == Some((i, j)) {
                *vals.last_mut().unwrap() += v;
            } else {
                rows.push(i);
                vals.push(v);
                last = Some((i, j));
            }
        }
        let a = Csc::from_triplets(n, &t);
        assert_eq!(a.row_idx.iter().map(|&i| i as usize).collect::<Vec<_>>(), rows);
        assert!(a.val.iter().zip(&vals).all(|(x, y)| x.to_bits() == y.to_bits()));
        assert_eq!(a.col_ptr[n] as usize, vals.len());
    }
}
