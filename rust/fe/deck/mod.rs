//! The deck, built once from the spec's bridge and the track standing on it: its geometry (decks
//! and the spans between their supports), its mesh (`mesh`), the one formula of the mass it
//! carries by component, its lowest modes (`eigen`, cached per mass), the EN acceleration cut-off
//! and pass band per span, and static influence lines (`influence`). Nothing here depends on the
//! train, the time step or the rail's discretization beyond the sleepers standing on the deck;
//! the FE layout (fe/layout.rs) lays rail and chains on this mesh and the modal screening
//! (modal/modes.rs) reads it directly.
pub mod band;
pub mod eigen;
pub mod influence;
pub mod mesh;

use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use crate::error::{invalid, Result};
use crate::spec::{ModelSpec, TrackSpec};
pub use eigen::{Beam, Modes};

/// Decks built in this process (`_core.build_counts`, for the tests that count builds).
pub static BUILDS: AtomicUsize = AtomicUsize::new(0);

/// EN 1990 A2.4.4.2.1(4)P: the floor of the accelerations' cut-off frequency (Hz).
pub const EN_CUTOFF_FLOOR_HZ: f64 = 30.0;

/// EN 1990 A2.4.4.2.1(4)P: deck accelerations include the frequencies up to
/// max(`minimum_hz`, 1.5 f1, f3) (Hz; `minimum_hz` is 30 Hz in the code, `EN_CUTOFF_FLOOR_HZ`).
/// The one owner of the rule.
pub fn acceleration_cutoff_hz(f1_hz: f64, f3_hz: f64, minimum_hz: f64) -> f64 {
    minimum_hz.max(1.5 * f1_hz).max(f3_hz)
}

/// The frequency up to which the deck-acceleration filter keeps the content for `cutoff_hz`:
/// the modes up to the cut-off whole, i.e. halfway between the highest mode at or below it and
/// the next (never below the cut-off; the cut-off itself without a mode on either side).
pub fn pass_band_hz(cutoff_hz: f64, freqs_hz: &[f64]) -> f64 {
    let below = freqs_hz.iter().cloned().filter(|&f| f <= cutoff_hz).fold(f64::NAN, f64::max);
    let above = freqs_hz.iter().cloned().filter(|&f| f > cutoff_hz).fold(f64::NAN, f64::min);
    if below.is_nan() || above.is_nan() {
        cutoff_hz
    } else {
        cutoff_hz.max(0.5 * (below + above))
    }
}

/// Which mass per length a deck's modes are computed with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mass {
    /// The girder alone.
    Girder,
    /// The deck beam as the FE model carries it: the girder and any ballast smeared on it
    /// (ballast_mass_on_deck), the ballast × the factor.
    Beam(f64),
    /// The loaded deck of EN 1991-2 §6.4.4: girder, rail, sleepers and ballast, the ballast ×
    /// the factor (a mass bound of §6.4.6.3.2).
    Loaded(f64),
}

/// One deck: a beam on its supports.
#[derive(Debug, Clone)]
pub struct DeckBeam {
    /// Start (m from the first deck's start) and length (m).
    pub x_start: f64,
    pub length: f64,
    /// Node positions from the deck's start (m).
    pub nodes_x: Vec<f64>,
    /// (node, vertical stiffness or None = rigid, rotational stiffness).
    pub supports: Vec<(usize, Option<f64>, f64)>,
    pub ei: f64,
    /// The girder's own mass per length (kg/m).
    pub mu_girder: f64,
    /// Span bounds from the deck's start: 0, the interior supports, the length (a deck end
    /// beyond the first or last support belongs to the span next to it).
    pub span_bounds: Vec<f64>,
}

/// A linear functional Σ c_r u[r] of a deck's free DOFs.
pub type Functional = Vec<(usize, f64)>;

impl DeckBeam {
    pub fn beam(&self) -> Beam<'_> {
        Beam { nodes_x: &self.nodes_x, supports: &self.supports, ei: self.ei }
    }

    /// The free-DOF index of every local DOF (node k: w = 2k, θ = 2k + 1), None where a rigid
    /// support holds it.
    pub fn free_index(&self) -> Vec<Option<usize>> {
        let mut pos = vec![None; 2 * self.nodes_x.len()];
        for (r, i) in self.beam().free_dofs().into_iter().enumerate() {
            pos[i] = Some(r);
        }
        pos
    }

    /// The section at `x` (m from the deck's start) as functionals of the free DOFs:
    /// displacement, slope dw/dx (rad), bending moment and shear (EI w'', EI w''') — see
    /// `section_functionals`. None off the deck.
    pub fn section(&self, x: f64) -> Option<(Functional, Functional, Functional, Functional)> {
        let l = *self.nodes_x.last().unwrap();
        if x < -1e-9 || x > l + 1e-9 {
            return None;
        }
        let pos = self.free_index();
        Some(section_functionals(&self.nodes_x, self.ei, x, |e| {
            [pos[2 * e], pos[2 * e + 1], pos[2 * e + 2], pos[2 * e + 3]]
        }))
    }
}

/// A beam section at `x` (m from its first node, on the beam) as functionals of the DOFs that
/// `dofs(e)` numbers for element `e` (w, θ at its two nodes; None where fixed): displacement,
/// slope dw/dx (rad), bending moment EI w'' and shear EI w'''. At an interior node the curvature
/// is the mean of the two elements (the slope is continuous there). One rule for the deck's own
/// numbering and the FE model's (`Layout::deck_section`).
pub fn section_functionals(
    nodes_x: &[f64],
    ei: f64,
    x: f64,
    dofs: impl Fn(usize) -> [Option<usize>; 4],
) -> (Functional, Functional, Functional, Functional) {
    let nx = nodes_x;
    let ne = nx.len() - 1;
    let e = nx.partition_point(|&xn| xn <= x).saturating_sub(1).min(ne - 1);
    let mut elems = vec![e];
    if (nx[e] - x).abs() < 1e-9 && e > 0 {
        elems.push(e - 1);
    }
    let (mut disp, mut rotation, mut moment, mut shear) = (vec![], vec![], vec![], vec![]);
    let el_len = |e: usize| nx[e + 1] - nx[e];
    let s = (x - nx[e]).clamp(0.0, el_len(e));
    let n = crate::fe::beam::shape(s, el_len(e));
    let nd = crate::fe::beam::shape_d(s, el_len(e));
    for (i, d) in dofs(e).iter().enumerate() {
        if let Some(d) = d {
            disp.push((*d, n[i]));
            rotation.push((*d, nd[i]));
        }
    }
    let w = 1.0 / elems.len() as f64;
    for &ee in &elems {
        let le = el_len(ee);
        let se = (x - nx[ee]).clamp(0.0, le);
        let dd = crate::fe::beam::shape_dd(se, le);
        let ddd = crate::fe::beam::shape_ddd(le);
        for (i, d) in dofs(ee).iter().enumerate() {
            if let Some(d) = d {
                moment.push((*d, w * ei * dd[i]));
                shear.push((*d, w * ei * ddd[i]));
            }
        }
    }
    (disp, rotation, moment, shear)
}

/// The deck of a spec: every deck beam, the track mass on it, the modes computed so far.
#[derive(Debug)]
pub struct Deck {
    pub beams: Vec<DeckBeam>,
    track: TrackSpec,
    cache: PerMass<Modes>,
    /// Frequencies computed without the shapes (`omegas_with`), per (deck, mass).
    omegas: PerMass<Vec<f64>>,
}

/// What a deck keeps per (deck, bits of the mass per length).
type PerMass<T> = Mutex<HashMap<(usize, u64), Arc<T>>>;

impl Deck {
    /// The deck of `spec` (its bridge, track, recorded sections; the vehicles and the solver are
    /// not read). `spec` is validated by its reader (`ModelSpec::from_json`).
    pub fn build(spec: &ModelSpec) -> Result<Deck> {
        let sleepers = mesh::deck_sleepers(spec);
        let nodes = mesh::deck_nodes(spec, &sleepers)?;
        let spans = mesh::deck_spans(spec);
        let mut beams = Vec::new();
        for ((ds, nodes), (x_start, len)) in spec.decks.iter().zip(nodes).zip(spans) {
            let supports: Vec<(usize, Option<f64>, f64)> = ds
                .supports
                .iter()
                .map(|s| {
                    let k = nodes.iter().position(|&xn| (xn - s.x_m.clamp(0.0, len)).abs() < 1e-9).unwrap();
                    (k, s.vertical_stiffness_N_per_m, s.rotational_stiffness_Nm_per_rad)
                })
                .collect();
            let mut sup: Vec<f64> = supports.iter().map(|&(n, _, _)| nodes[n]).collect();
            sup.sort_by(|a, b| a.total_cmp(b));
            sup.dedup();
            let mut span_bounds = vec![0.0];
            if sup.len() > 2 {
                span_bounds.extend_from_slice(&sup[1..sup.len() - 1]);
            }
            span_bounds.push(len);
            beams.push(DeckBeam {
                x_start,
                length: len,
                nodes_x: nodes,
                supports,
                ei: ds.E_Pa * ds.I_m4,
                mu_girder: ds.mass_per_length_kg_per_m,
                span_bounds,
            });
        }
        BUILDS.fetch_add(1, Ordering::Relaxed);
        Ok(Deck {
            beams,
            track: spec.track.clone(),
            cache: Mutex::new(HashMap::new()),
            omegas: Mutex::new(HashMap::new()),
        })
    }

    /// The mass per length on deck `d` by component (kg/m): "girder", "rail", "sleeper" and
    /// "ballast" (lumped under the sleepers or smeared on the deck, whichever the track preset
    /// models), the ballast × `ballast_factor`. The one formula: every mass of the deck below
    /// (`mass_per_length`) is a sum of these.
    pub fn mass_parts(&self, d: usize, ballast_factor: f64) -> [(&'static str, f64); 4] {
        let mut parts = [("girder", self.beams[d].mu_girder), ("rail", 0.0), ("sleeper", 0.0), ("ballast", 0.0)];
        // The track's components are the spec's (`TrackSpec::track_mass_components_kg_per_m`,
        // which `resolve` reports too): read here, never re-derived.
        for (name, v) in self.track.track_mass_components_kg_per_m() {
            let k = parts.iter().position(|p| p.0 == name).unwrap_or(3);
            parts[k].1 += if name == "ballast" { v * ballast_factor } else { v };
        }
        parts
    }

    /// Mass per length (kg/m) of deck `d` for `mass`: the girder; + the ballast smeared on it
    /// (Beam: what the FE deck beam carries, the rail and sleepers riding on their own masses);
    /// the sum of every component of `mass_parts` (Loaded).
    pub fn mass_per_length(&self, d: usize, mass: Mass) -> f64 {
        let girder = self.beams[d].mu_girder;
        match mass {
            Mass::Girder => girder,
            Mass::Beam(f) => girder + self.track.deck_added_mass_kg_per_m() * f,
            Mass::Loaded(f) => self.mass_parts(d, f).iter().map(|p| p.1).sum(),
        }
    }

    /// At least the `n` lowest modes of deck `d` with mass per length `mu` (kg/m), computed once
    /// per (deck, mass) and kept (more are computed when more are asked).
    pub fn modes_with(&self, d: usize, mu: f64, n: usize) -> Result<Arc<Modes>> {
        let key = (d, mu.to_bits());
        if let Some(m) = self.cache.lock().unwrap().get(&key) {
            if m.complete || m.omega.len() >= n {
                return Ok(m.clone());
            }
        }
        let m = Arc::new(eigen::modes(self.beams[d].beam(), mu, n)?);
        self.cache.lock().unwrap().insert(key, m.clone());
        Ok(m)
    }

    /// At least the `n` lowest circular frequencies (rad/s, ascending) of deck `d` with mass per
    /// length `mu` (kg/m), the same values as `modes_with`'s: its modes' when they are kept,
    /// else computed without the shapes (`eigen::omegas`) and kept.
    pub fn omegas_with(&self, d: usize, mu: f64, n: usize) -> Result<Arc<Vec<f64>>> {
        let key = (d, mu.to_bits());
        if let Some(m) = self.cache.lock().unwrap().get(&key) {
            if m.complete || m.omega.len() >= n {
                return Ok(Arc::new(m.omega.clone()));
            }
        }
        if let Some(w) = self.omegas.lock().unwrap().get(&key) {
            if w.len() >= n {
                return Ok(w.clone());
            }
        }
        let w = Arc::new(eigen::omegas(self.beams[d].beam(), mu, n)?);
        self.omegas.lock().unwrap().insert(key, w.clone());
        Ok(w)
    }

    /// The modes of deck `d` with `mass`.
    pub fn modes(&self, d: usize, mass: Mass, n: usize) -> Result<Arc<Modes>> {
        self.modes_with(d, self.mass_per_length(d, mass), n)
    }

    /// The `n` lowest frequencies (Hz, ascending) of deck `d` with `mass` (fewer if it has fewer).
    pub fn frequencies_hz(&self, d: usize, mass: Mass, n: usize) -> Result<Vec<f64>> {
        let w = self.omegas_with(d, self.mass_per_length(d, mass), n)?;
        Ok(w.iter().take(n).map(|w| w / (2.0 * std::f64::consts::PI)).collect())
    }

    /// Every mode of deck `d` with mass per length `mu` up to `omega_max` (rad/s) and `extra`
    /// modes beyond it (as many as the deck has): the count from the Sturm sequence of
    /// K − ω² M, so no mode below the frequency is missed.
    pub fn modes_up_to(&self, d: usize, mu: f64, omega_max: f64, extra: usize) -> Result<(Arc<Modes>, usize)> {
        let below = eigen::count_at_most(self.beams[d].beam(), mu, omega_max)?;
        let m = self.modes_with(d, mu, below + extra)?;
        let found = m.omega.iter().filter(|&&w| w <= omega_max * (1.0 + 1e-12)).count();
        if found != below && !m.complete {
            return invalid(format!(
                "deck {d}: the Lanczos solution found {found} modes up to {:.4} Hz where the Sturm count of K - w^2 M gives {below} (internal)",
                omega_max / (2.0 * std::f64::consts::PI)
            ));
        }
        Ok((m, found))
    }

    /// Spans of every deck in order: (deck, start, end) with x from the deck's start (m).
    pub fn spans(&self) -> Vec<(usize, f64, f64)> {
        let mut out = Vec::new();
        for (d, b) in self.beams.iter().enumerate() {
            for w in b.span_bounds.windows(2) {
                out.push((d, w[0], w[1]));
            }
        }
        out
    }

    /// The deck of span `span` (counted over every deck in order).
    pub fn deck_of_span(&self, span: usize) -> Result<usize> {
        let spans = self.spans();
        match spans.get(span) {
            Some(s) => Ok(s.0),
            None => invalid(format!("span = {span}: the bridge has {} spans (0 .. {})", spans.len(), spans.len() - 1)),
        }
    }

    /// EN 1990 A2.4.4.2.1(4)P's cut-off max(`minimum_hz`, 1.5 f1, f3) of span `span` (Hz): f1
    /// and f3 of its deck with `mass` (f1 for f3 on a deck of fewer modes).
    pub fn cutoff_hz(&self, span: usize, mass: Mass, minimum_hz: f64) -> Result<f64> {
        let f = self.frequencies_hz(self.deck_of_span(span)?, mass, 3)?;
        Ok(acceleration_cutoff_hz(f[0], *f.get(2).unwrap_or(&f[0]), minimum_hz))
    }

    /// The pass band (Hz) of span `span`'s acceleration filter for its cut-off (`pass_band_hz`).
    pub fn pass_band(&self, span: usize, mass: Mass, minimum_hz: f64) -> Result<f64> {
        let d = self.deck_of_span(span)?;
        let fc = self.cutoff_hz(span, mass, minimum_hz)?;
        let mu = self.mass_per_length(d, mass);
        let (m, found) = self.modes_up_to(d, mu, 2.0 * std::f64::consts::PI * fc, 1)?;
        let f: Vec<f64> = m.omega.iter().take(found + 1).map(|w| w / (2.0 * std::f64::consts::PI)).collect();
        Ok(pass_band_hz(fc, &f))
    }
}
