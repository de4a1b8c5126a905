//! Geometry of the infrastructure: rail nodes, sleepers and their support chains, decks and
//! supports, and the DOF numbering (sorted along x so that unit-load responses are local).
use crate::error::{invalid, Result};
use crate::fe::beam;
use crate::fe::deck::mesh::{self, sleeper_positions, MERGE_FRACTION};
use crate::fe::deck::{section_functionals, Deck};
use crate::spec::{train_axle_offsets, LayerSpec, ModelSpec, LOAD_RAMP_M};

/// A linear functional Σ c_k u[d_k] of the infrastructure displacement vector.
pub use crate::fe::deck::Functional;

/// An element of the surface the wheels run on (rail, or the deck for track "none").
#[derive(Debug, Clone)]
pub struct SurfaceElement {
    pub x0: f64,
    pub length: f64,
    /// Global DOFs `[w1, θ1, w2, θ2]`; `None` where constrained (rigid support).
    pub dofs: [Option<usize>; 4],
}

#[derive(Debug, Clone)]
pub struct DeckLayout {
    pub x_start: f64,
    pub nodes_x: Vec<f64>,
    pub w_dof: Vec<Option<usize>>,
    pub t_dof: Vec<usize>,
    /// (node index, vertical stiffness or None = rigid, rotational stiffness)
    pub supports: Vec<(usize, Option<f64>, f64)>,
    pub ei: f64,
    /// Mass per length in the model (girder + any track mass smeared on it), kg/m.
    pub mu: f64,
    /// The girder's own mass per length, kg/m.
    pub mu_girder: f64,
}

impl DeckLayout {
    pub fn element_dofs(&self, e: usize) -> [Option<usize>; 4] {
        [self.w_dof[e], Some(self.t_dof[e]), self.w_dof[e + 1], Some(self.t_dof[e + 1])]
    }
    pub fn n_elements(&self) -> usize {
        self.nodes_x.len() - 1
    }
    pub fn x_end(&self) -> f64 {
        *self.nodes_x.last().unwrap() + self.x_start
    }
}

/// A sleeper with its support chain: DOF of the rail above, of each layer mass, and the foundation.
#[derive(Debug, Clone)]
pub struct Sleeper {
    pub x: f64,
    pub rail_w: usize,
    pub layers: Vec<LayerSpec>,
    /// DOF of the mass below each layer (None if the layer carries no mass).
    pub layer_dofs: Vec<Option<usize>>,
    /// Deck vertical DOF the chain ends on; None = rigid ground (or a rigid deck support).
    pub foundation: Option<usize>,
    pub deck: Option<usize>,
}

/// What a DOF is (for mode shapes and descriptions).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DofKind {
    RailW,
    RailT,
    /// The mass below layer j of a sleeper's chain (0 = sleeper).
    Layer(usize),
    DeckW(usize),
    DeckT(usize),
}

#[derive(Debug, Clone)]
pub struct Layout {
    pub n_dof: usize,
    pub dof_x: Vec<f64>,
    pub dof_kind: Vec<DofKind>,
    /// Rail node positions (m): every sleeper and the nodes between (empty for track "none").
    pub rail_nodes_x: Vec<f64>,
    pub rail_w: Vec<usize>,
    pub rail_t: Vec<usize>,
    pub sleepers: Vec<Sleeper>,
    pub decks: Vec<DeckLayout>,
    pub surface: Vec<SurfaceElement>,
    /// Front-axle position at t = 0 and the axle offsets behind the front axle (m).
    pub front_axle_x0: f64,
    pub axle_offsets: Vec<f64>,
    /// Travel of the front axle over the run (m), without free vibration.
    pub travel_m: f64,
    /// On a track laid beyond the decks (track.laid_beyond_decks_m): its running surface's
    /// ends (m), where the axles' loads are taken up and given back (`load_fraction`).
    pub load_zone: Option<(f64, f64)>,
}

/// A sleeper while the layout is built: its x (m), the deck node its chain ends on (deck,
/// node) if any, and its chain of layers from the rail down.
type SleeperChain = (f64, Option<(usize, usize)>, Vec<LayerSpec>);

/// Largest model (DOFs) a run may build: far beyond any bridge (the seed case has 2 778, a
/// 10-span viaduct 8 838); a larger count is a typo in a length or spacing.
pub const MAX_DOFS: f64 = 5.0e6;

impl Layout {
    /// The layout of `spec`'s track and vehicles' travel on the mesh of its `deck` (built from
    /// the same spec).
    pub fn build(spec: &ModelSpec, deck: &Deck) -> Result<Layout> {
        let t = &spec.track;
        let ls = t.sleeper_spacing_m;
        let axle_offsets = train_axle_offsets(&spec.vehicles);
        let extent = axle_offsets.iter().cloned().fold(0.0, f64::max);
        let l_total = spec.total_deck_length();
        let front_axle_x0 = -spec.solver.approach_m;
        let front_end = l_total + spec.solver.departure_m + extent;
        let travel_m = front_end - front_axle_x0;
        let extra = travel_m_for_free(spec);
        // The track covers the longest train it is laid for (track.max_train_length_m, by
        // default this one) from its start to its end position: with a declared maximum, the
        // mesh does not depend on which train runs.
        let laid_for = spec.track_train_length_m();
        let (x_min, x_max) = match t.laid_beyond_decks_m {
            // Moving forces on a track laid beyond the decks only: the axles off it carry no load.
            Some(d) => (-d, l_total + d),
            None => (
                front_axle_x0 - laid_for - t.extension_m,
                l_total + spec.solver.departure_m + laid_for + extra + t.extension_m,
            ),
        };

        // Size guard before any allocation: a typo in a length or a spacing must not exhaust memory.
        let ne_rail = t.rail_elements_per_sleeper.max(1) as f64;
        let chain_masses = t
            .embankment_chain()
            .iter()
            .filter(|l| l.mass_kg > 0.0)
            .count()
            .max(t.bridge_chain().iter().filter(|l| l.mass_kg > 0.0).count()) as f64;
        let rail_dofs = if t.has_rail() { (x_max - x_min) / ls * (2.0 * ne_rail + chain_masses) } else { 0.0 };
        let deck_dofs: f64 =
            spec.decks.iter().map(|d| 2.0 * d.length_m / (ls / d.elements_per_sleeper.max(1) as f64)).sum();
        let est = rail_dofs + deck_dofs;
        if !(est.is_finite() && est <= MAX_DOFS) {
            let extent = if t.laid_beyond_decks_m.is_some() {
                "track.laid_beyond_decks_m"
            } else {
                "solver.approach_m, solver.departure_m, solver.free_vibration_s x speed, track.extension_m, the train's length or track.max_train_length_m"
            };
            return invalid(format!(
                "the model is too large: about {est:.3e} DOFs (limit {MAX_DOFS:.0e}): track over x = {x_min:.1} .. {x_max:.1} m ({extent}), track.sleeper_spacing_m = {ls} m with track.rail_elements_per_sleeper = {}, decks {l_total} m long (bridge.spans_m)",
                t.rail_elements_per_sleeper));
        }
        let deck_spans = mesh::deck_spans(spec);
        let rail_target = ls / t.rail_elements_per_sleeper.max(1) as f64;
        let sleepers_x = if t.has_rail() {
            sleeper_positions(x_min, x_max, ls, t.sleeper_offset(), &deck_spans, MERGE_FRACTION * rail_target)
        } else {
            Vec::new()
        };

        // Decks: the deck's own mesh (fe/deck/mesh.rs: its supports, ends, the sleepers on it
        // and the recorded sections), the same nodes the modal screening and the statics read.
        let deck_nodes: Vec<(f64, Vec<f64>)> = deck.beams.iter().map(|b| (b.x_start, b.nodes_x.clone())).collect();
        let nearest = |nodes: &[f64], r: f64, tol: f64| -> Option<usize> {
            let k = nodes.partition_point(|&xn| xn < r);
            [k.saturating_sub(1), k.min(nodes.len() - 1)]
                .into_iter()
                .filter(|&i| (nodes[i] - r).abs() <= tol)
                .min_by(|&a, &b| (nodes[a] - r).abs().total_cmp(&(nodes[b] - r).abs()))
        };

        // Rail nodes: every sleeper, and rail_elements_per_sleeper equal elements between two.
        let mut rail_nodes_x = Vec::new();
        let mut sleeper_rail_node = Vec::new();
        if t.has_rail() {
            let ne = t.rail_elements_per_sleeper;
            for (i, &xs) in sleepers_x.iter().enumerate() {
                sleeper_rail_node.push(rail_nodes_x.len());
                rail_nodes_x.push(xs);
                if let Some(&xn) = sleepers_x.get(i + 1) {
                    for k in 1..ne {
                        rail_nodes_x.push(xs + (xn - xs) * k as f64 / ne as f64);
                    }
                }
            }
        }

        // DOF keys (x, level, id) sorted along x.
        #[derive(Clone, Copy)]
        enum Key {
            RailW(usize),
            RailT(usize),
            Layer(usize, usize),
            DeckW(usize, usize),
            DeckT(usize, usize),
        }
        let mut keys: Vec<(f64, u8, Key)> = Vec::new();
        for (i, &x) in rail_nodes_x.iter().enumerate() {
            keys.push((x, 0, Key::RailW(i)));
            keys.push((x, 1, Key::RailT(i)));
        }
        let rail_nodes = rail_nodes_x.len();
        // Which deck node (if any) each sleeper's chain ends on, and its chain.
        let mut sleeper_specs: Vec<SleeperChain> = Vec::new();
        for &xs in &sleepers_x {
            let mut on = None;
            for (d, (xd, nodes)) in deck_nodes.iter().enumerate() {
                let r = xs - xd;
                let tol = MERGE_FRACTION * ls / spec.decks[d].elements_per_sleeper as f64;
                if r >= -tol && r <= nodes.last().unwrap() + tol {
                    if let Some(k) = nearest(nodes, r, tol) {
                        on = Some((d, k));
                        break;
                    }
                }
            }
            let chain = if on.is_some() { t.bridge_chain() } else { t.embankment_chain() };
            sleeper_specs.push((xs, on, chain));
        }
        for (s, (xs, _, chain)) in sleeper_specs.iter().enumerate() {
            for (j, l) in chain.iter().enumerate() {
                if l.mass_kg > 0.0 {
                    keys.push((*xs, 2 + j as u8, Key::Layer(s, j)));
                }
            }
        }
        for (d, (xd, nodes)) in deck_nodes.iter().enumerate() {
            let ds = &spec.decks[d];
            for (k, &xn) in nodes.iter().enumerate() {
                let rigid = ds.supports.iter().any(|s| {
                    (s.x_m.clamp(0.0, ds.length_m) - xn).abs() < 1e-9 && s.vertical_stiffness_N_per_m.is_none()
                });
                if !rigid {
                    keys.push((xd + xn, 20, Key::DeckW(d, k)));
                }
                keys.push((xd + xn, 21, Key::DeckT(d, k)));
            }
        }
        keys.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));

        let n_dof = keys.len();
        let mut dof_x = vec![0.0; n_dof];
        let mut dof_kind = vec![DofKind::RailW; n_dof];
        let mut rail_w = vec![usize::MAX; rail_nodes];
        let mut rail_t = vec![usize::MAX; rail_nodes];
        let mut layer_dof: Vec<Vec<Option<usize>>> =
            sleeper_specs.iter().map(|(_, _, c)| vec![None; c.len()]).collect();
        let mut deck_w: Vec<Vec<Option<usize>>> = deck_nodes.iter().map(|(_, n)| vec![None; n.len()]).collect();
        let mut deck_t: Vec<Vec<usize>> = deck_nodes.iter().map(|(_, n)| vec![usize::MAX; n.len()]).collect();
        for (i, (x, _, k)) in keys.iter().enumerate() {
            dof_x[i] = *x;
            dof_kind[i] = match *k {
                Key::RailW(n) => {
                    rail_w[n] = i;
                    DofKind::RailW
                }
                Key::RailT(n) => {
                    rail_t[n] = i;
                    DofKind::RailT
                }
                Key::Layer(s, j) => {
                    layer_dof[s][j] = Some(i);
                    DofKind::Layer(j)
                }
                Key::DeckW(d, n) => {
                    deck_w[d][n] = Some(i);
                    DofKind::DeckW(d)
                }
                Key::DeckT(d, n) => {
                    deck_t[d][n] = i;
                    DofKind::DeckT(d)
                }
            };
        }

        let added = t.deck_added_mass_kg_per_m();
        let mut decks = Vec::new();
        for (d, (xd, nodes)) in deck_nodes.into_iter().enumerate() {
            let ds = &spec.decks[d];
            let supports = ds
                .supports
                .iter()
                .map(|s| {
                    let k = nodes.iter().position(|&xn| (xn - s.x_m.clamp(0.0, ds.length_m)).abs() < 1e-9).unwrap();
                    (k, s.vertical_stiffness_N_per_m, s.rotational_stiffness_Nm_per_rad)
                })
                .collect();
            decks.push(DeckLayout {
                x_start: xd,
                nodes_x: nodes,
                w_dof: deck_w[d].clone(),
                t_dof: deck_t[d].clone(),
                supports,
                ei: ds.E_Pa * ds.I_m4,
                mu: ds.mass_per_length_kg_per_m + added,
                mu_girder: ds.mass_per_length_kg_per_m,
            });
        }

        let sleepers: Vec<Sleeper> = sleeper_specs
            .into_iter()
            .enumerate()
            .map(|(s, (xs, on, chain))| {
                let foundation = on.and_then(|(d, k)| decks[d].w_dof[k]);
                Sleeper {
                    x: xs,
                    rail_w: rail_w[sleeper_rail_node[s]],
                    layers: chain,
                    layer_dofs: layer_dof[s].clone(),
                    foundation,
                    deck: on.map(|(d, _)| d),
                }
            })
            .collect();

        let surface = if t.has_rail() {
            (0..rail_nodes - 1)
                .map(|e| SurfaceElement {
                    x0: rail_nodes_x[e],
                    length: rail_nodes_x[e + 1] - rail_nodes_x[e],
                    dofs: [Some(rail_w[e]), Some(rail_t[e]), Some(rail_w[e + 1]), Some(rail_t[e + 1])],
                })
                .collect()
        } else {
            let mut s = Vec::new();
            for dk in &decks {
                for e in 0..dk.n_elements() {
                    s.push(SurfaceElement {
                        x0: dk.x_start + dk.nodes_x[e],
                        length: dk.nodes_x[e + 1] - dk.nodes_x[e],
                        dofs: dk.element_dofs(e),
                    });
                }
            }
            s
        };

        Ok(Layout {
            n_dof,
            dof_x,
            dof_kind,
            rail_nodes_x,
            rail_w,
            rail_t,
            sleepers,
            decks,
            load_zone: t.laid_beyond_decks_m.and_then(|_| {
                let (first, last) = (surface.first()?, surface.last()?);
                Some((first.x0, last.x0 + last.length))
            }),
            surface,
            front_axle_x0,
            axle_offsets,
            travel_m,
        })
    }

    /// The fraction of its load an axle at x (m) carries: on a track laid beyond the decks,
    /// 0 off the track and sin²(π s / 2) over its outer LOAD_RAMP_M at either end (s from 0 at
    /// the end to 1 a ramp inside it); 1 everywhere on a track under the whole train.
    #[inline]
    pub fn load_fraction(&self, x: f64) -> f64 {
        match self.load_zone {
            None => 1.0,
            Some((first, last)) => {
                let s = ((x - first).min(last - x) / LOAD_RAMP_M).clamp(0.0, 1.0);
                (0.5 * std::f64::consts::PI * s).sin().powi(2)
            }
        }
    }

    /// The running-surface displacement at x as a functional: Σ N_i u[dof_i].
    /// Empty outside the surface (rigid ground).
    pub fn surface_functional(&self, x: f64, out: &mut [(usize, f64); 4]) -> usize {
        let mut from = usize::MAX;
        self.surface_functional_near(x, &mut from, out)
    }

    /// `surface_functional`, the element searched from `near` (the element found last time for
    /// this wheel, updated): a wheel moves at most one element per step, so this is a step or
    /// two instead of a binary search. The same element as the search, hence the same result.
    pub fn surface_functional_near(&self, x: f64, near: &mut usize, out: &mut [(usize, f64); 4]) -> usize {
        let s = &self.surface;
        if s.is_empty() {
            return 0;
        }
        let first = s[0].x0;
        let last = s[s.len() - 1].x0 + s[s.len() - 1].length;
        if x < first - 1e-12 || x > last + 1e-12 {
            return 0;
        }
        // The last element whose start is <= x (the first when x lies before it).
        let starts_after = |e: usize| e + 1 >= s.len() || s[e + 1].x0 > x;
        let mut e = *near;
        if e < s.len() && s[e].x0 <= x {
            while !starts_after(e) && e - *near < 4 {
                e += 1;
            }
        }
        if !(e < s.len() && s[e].x0 <= x && starts_after(e)) {
            e = s.partition_point(|el| el.x0 <= x).saturating_sub(1);
        }
        *near = e;
        let el = &s[e];
        let n = beam::shape((x - el.x0).clamp(0.0, el.length), el.length);
        let mut k = 0;
        for (dof, &ni) in el.dofs.iter().zip(&n) {
            if let Some(d) = *dof {
                out[k] = (d, ni);
                k += 1;
            }
        }
        k
    }

    /// Both ends of every deck, in order: (x, displacement functional, rotation functional);
    /// the displacement is empty at a rigid support (it is zero there).
    pub fn deck_ends(&self) -> Vec<(f64, Functional, Functional)> {
        let mut out = Vec::new();
        for dk in &self.decks {
            for k in [0, dk.nodes_x.len() - 1] {
                let w: Functional = dk.w_dof[k].map(|d| vec![(d, 1.0)]).unwrap_or_default();
                out.push((dk.x_start + dk.nodes_x[k], w, vec![(dk.t_dof[k], 1.0)]));
            }
        }
        out
    }

    /// Deck section at x (from the first deck's start): displacement, slope dw/dx (rad),
    /// bending-moment and shear functionals. At an interior node the curvature is the mean of
    /// the two elements (the slope is continuous there).
    pub fn deck_section(&self, x: f64) -> Option<(Functional, Functional, Functional, Functional)> {
        for dk in &self.decks {
            let r = x - dk.x_start;
            let l = *dk.nodes_x.last().unwrap();
            if r < -1e-9 || r > l + 1e-9 {
                continue;
            }
            return Some(section_functionals(&dk.nodes_x, dk.ei, r, |e| dk.element_dofs(e)));
        }
        None
    }
}

/// Distance the train front travels during the free-vibration tail (track must cover it).
fn travel_m_for_free(spec: &ModelSpec) -> f64 {
    spec.solver.free_vibration_s * spec.speed_mps
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A layout with only its load zone set (what `load_fraction` reads).
    fn zoned(zone: Option<(f64, f64)>) -> Layout {
        Layout {
            n_dof: 0,
            dof_x: vec![],
            dof_kind: vec![],
            rail_nodes_x: vec![],
            rail_w: vec![],
            rail_t: vec![],
            sleepers: vec![],
            decks: vec![],
            surface: vec![],
            front_axle_x0: 0.0,
            axle_offsets: vec![],
            travel_m: 0.0,
            load_zone: zone,
        }
    }

    #[test]
    fn an_axle_takes_up_its_load_as_sin2_over_the_ramp_at_either_end() {
        let l = zoned(Some((-60.0, 90.0)));
        let r = LOAD_RAMP_M;
        for (x, want) in [
            (-61.0, 0.0),
            (-60.0, 0.0),
            (-60.0 + r / 2.0, 0.5),
            (-60.0 + r, 1.0),
            (15.0, 1.0),
            (90.0 - r / 3.0, 0.25),
            (90.0, 0.0),
            (95.0, 0.0),
        ] {
            assert!((l.load_fraction(x) - want).abs() < 1e-15, "x = {x}: {} != {want}", l.load_fraction(x));
        }
        assert_eq!(zoned(None).load_fraction(-1e9), 1.0); // the track under the whole train
    }
}
