//! Static influence lines of the deck: η(ξ), a linear response of the deck to a unit downward
//! force at ξ, for every ξ on the decks (0 off them). A response r = cᵀu of the nodal
//! displacements has η(ξ) = −N(ξ)ᵀ K⁻¹ c (Maxwell–Betti; N the Hermite shape functions, the
//! consistent load of a point force): one banded solve, the line between nodes the Hermite
//! cubic of that solution. Beam elements give exact nodal values for a point load anywhere, so
//! the line of a nodal deflection or rotation is exact; a moment or shear read from an element
//! adds, for a load inside that element, the clamped element's own response (the fixed-end
//! moment, the end reaction), so those lines are exact too for a uniform deck. Nothing here
//! depends on a time step.
use super::Deck;
#[cfg(test)]
use super::DeckBeam;
use crate::error::{invalid, Result};

/// A linear response at a node: (deck, node, rotation? (else deflection w, upward), coefficient).
pub type Term = (usize, usize, bool, f64);

/// A piecewise cubic over every deck element, in order along x: element start x (m, from the
/// first deck's start), length h (m) and η = Σ_k coef[k] t^k with t = (ξ − x0) / h.
#[derive(Debug, Clone, Default)]
pub struct Line {
    pub x0: Vec<f64>,
    pub h: Vec<f64>,
    pub coef: Vec<[f64; 4]>,
}

impl Line {
    /// η at ξ (m from the first deck's start); 0 off the decks.
    pub fn at(&self, xi: f64) -> f64 {
        let e = self.x0.partition_point(|&x| x <= xi).saturating_sub(1);
        if self.x0.is_empty() || xi < self.x0[0] - 1e-12 || xi > self.x0[e] + self.h[e] + 1e-12 {
            return 0.0;
        }
        let t = ((xi - self.x0[e]) / self.h[e]).clamp(0.0, 1.0);
        let c = &self.coef[e];
        c[0] + t * (c[1] + t * (c[2] + t * c[3]))
    }
}

/// The responses an influence line is asked for at a section.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Downward deflection (m per N).
    Deflection,
    /// Rotation dw/dx (rad per N).
    Rotation,
    /// Bending moment, sagging positive (N m per N).
    Moment,
    /// Shear force dM/dx (N per N).
    Shear,
}

impl Quantity {
    pub fn parse(name: &str) -> Result<Quantity> {
        Ok(match name {
            "deflection" => Quantity::Deflection,
            "rotation" => Quantity::Rotation,
            "moment" => Quantity::Moment,
            "shear" => Quantity::Shear,
            other => {
                return invalid(format!(
                    "quantity = {other:?}: allowed: \"deflection\", \"rotation\", \"moment\", \"shear\""
                ))
            }
        })
    }
}

impl Deck {
    /// The deck and the node nearest `x_m` (m from the first deck's start). `Err` off the decks.
    pub fn node_at(&self, x_m: f64) -> Result<(usize, usize)> {
        for (d, b) in self.beams.iter().enumerate() {
            let r = x_m - b.x_start;
            if r >= -1e-9 && r <= b.length + 1e-9 {
                let k =
                    (0..b.nodes_x.len()).min_by(|&i, &j| (b.nodes_x[i] - r).abs().total_cmp(&(b.nodes_x[j] - r).abs()));
                return Ok((d, k.unwrap()));
            }
        }
        let end = self.beams.last().map_or(0.0, |b| b.x_start + b.length);
        invalid(format!("section_m = {x_m:?}: not on the bridge (0 .. {end} m)"))
    }

    /// The influence line of Σ coef · u at `terms`, plus `correction` = (deck, element, cubic)
    /// added to that element's η.
    pub fn line_of(&self, terms: &[Term], correction: Option<(usize, usize, [f64; 4])>) -> Result<Line> {
        let mut line = Line::default();
        for (d, b) in self.beams.iter().enumerate() {
            let pos = b.free_index();
            let mut c = vec![0.0; b.beam().free_dofs().len()];
            let mut any = false;
            for &(td, node, rot, coef) in terms.iter().filter(|t| t.0 == d) {
                if node >= b.nodes_x.len() {
                    return invalid(format!("node {node} of deck {td}: the deck has {} nodes", b.nodes_x.len()));
                }
                if let Some(r) = pos[2 * node + rot as usize] {
                    c[r] += coef;
                    any = true;
                }
            }
            let g = if any {
                let (k, _, _) = b.beam().band_matrices(b.mu_girder);
                k.ldlt()?.solve(&c)
            } else {
                c
            };
            let val = |i: usize| pos[i].map_or(0.0, |r| g[r]);
            for e in 0..b.nodes_x.len() - 1 {
                let h = b.nodes_x[e + 1] - b.nodes_x[e];
                let (w1, t1, w2, t2) = (val(2 * e), val(2 * e + 1), val(2 * e + 2), val(2 * e + 3));
                let a =
                    [w1, h * t1, -3.0 * w1 - 2.0 * h * t1 + 3.0 * w2 - h * t2, 2.0 * w1 + h * t1 - 2.0 * w2 + h * t2];
                let corr = match correction {
                    Some((cd, ce, k)) if cd == d && ce == e => k,
                    _ => [0.0; 4],
                };
                line.x0.push(b.x_start + b.nodes_x[e]);
                line.h.push(h);
                line.coef.push(std::array::from_fn(|i| -a[i] + corr[i]));
            }
        }
        Ok(line)
    }

    /// The influence line of `quantity` at the deck node nearest `section_m` (m from the first
    /// deck's start): (the node's x, the line). A moment or shear is read from the element left
    /// of the node (right of it at a deck's start).
    pub fn influence_line(&self, quantity: Quantity, section_m: f64) -> Result<(f64, Line)> {
        let (d, k) = self.node_at(section_m)?;
        let b = &self.beams[d];
        let x = b.x_start + b.nodes_x[k];
        let line = match quantity {
            Quantity::Deflection => self.line_of(&[(d, k, false, -1.0)], None)?,
            Quantity::Rotation => self.line_of(&[(d, k, true, 1.0)], None)?,
            Quantity::Moment | Quantity::Shear => {
                let left = k > 0;
                let (ka, kb) = if left { (k - 1, k) } else { (0, 1) };
                let h = b.nodes_x[kb] - b.nodes_x[ka];
                let ei = b.ei;
                // EI w'' at the element's right end (t = 1) or left end (t = 0); EI w''' (constant).
                let (c, corr) = match (quantity, left) {
                    (Quantity::Moment, true) => ([6.0, 2.0 * h, -6.0, 4.0 * h], [0.0, 0.0, -h, h]),
                    (Quantity::Moment, false) => ([-6.0, -4.0 * h, 6.0, -2.0 * h], [0.0, -h, 2.0 * h, -h]),
                    (_, true) => ([12.0, 6.0 * h, -12.0, 6.0 * h], [0.0, 0.0, -3.0, 2.0]),
                    (_, false) => ([12.0, 6.0 * h, -12.0, 6.0 * h], [1.0, 0.0, -3.0, 2.0]),
                };
                let s = if quantity == Quantity::Moment { ei / (h * h) } else { ei / (h * h * h) };
                let terms = [
                    (d, ka, false, s * c[0]),
                    (d, ka, true, s * c[1]),
                    (d, kb, false, s * c[2]),
                    (d, kb, true, s * c[3]),
                ];
                self.line_of(&terms, Some((d, ka, corr)))?
            }
        };
        Ok((x, line))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ss_deck(l: f64, n: usize) -> Deck {
        let nodes: Vec<f64> = (0..=n).map(|i| l * i as f64 / n as f64).collect();
        let beam = DeckBeam {
            x_start: 0.0,
            length: l,
            supports: vec![(0, None, 0.0), (n, None, 0.0)],
            nodes_x: nodes,
            ei: 2.0e10,
            mu_girder: 1.0e4,
            span_bounds: vec![0.0, l],
        };
        let spec = crate::testing::bare_deck_spec(
            r#"{"type": "moving_force", "axle_loads_N": [1e5], "axle_offsets_m": [0.0]}"#,
            "linear",
            0.01,
            0.0,
        );
        Deck { beams: vec![beam], track: spec.track, cache: Default::default(), omegas: Default::default() }
    }

    #[test]
    fn simply_supported_lines_match_statics() {
        // A 10 m simply supported beam, 20 elements, section at x = 4 m: for a unit load at ξ,
        // M(4) = ξ (L − 4)/L for ξ <= 4, 4 (L − ξ)/L beyond; V(4⁻) = (L − ξ)/L − [ξ < 4];
        // δ(4) = P b x (L² − b² − x²)/(6 L EI) (b = L − ξ, x = 4 <= ξ); θ(0) = P b (L² − b²)/(6 L EI)
        // downward slope... (dw/dx = −that). Loads between nodes included. Tolerance 1e-9
        // relative to the largest value: the lines are exact but for rounding.
        let (l, xs) = (10.0, 4.0);
        let deck = ss_deck(l, 20);
        let ei = deck.beams[0].ei;
        let (_, m) = deck.influence_line(Quantity::Moment, xs).unwrap();
        let (_, v) = deck.influence_line(Quantity::Shear, xs).unwrap();
        let (_, d) = deck.influence_line(Quantity::Deflection, xs).unwrap();
        let (_, r) = deck.influence_line(Quantity::Rotation, 0.0).unwrap();
        for i in 0..=97 {
            let xi = 0.1 * i as f64 + 0.013;
            let m_ref = if xi <= xs { xi * (l - xs) / l } else { xs * (l - xi) / l };
            assert!((m.at(xi) - m_ref).abs() < 1e-9 * l, "M at {xi}: {} vs {m_ref}", m.at(xi));
            let v_ref = (l - xi) / l - if xi < xs { 1.0 } else { 0.0 };
            assert!((v.at(xi) - v_ref).abs() < 1e-9, "V at {xi}: {} vs {v_ref}", v.at(xi));
            let (a, x) = if xi >= xs { (xi, xs) } else { (l - xi, l - xs) };
            let b = l - a;
            let d_ref = b * x * (l * l - b * b - x * x) / (6.0 * l * ei);
            assert!((d.at(xi) - d_ref).abs() < 1e-9 * l.powi(3) / ei, "δ at {xi}");
            let bb = l - xi;
            let r_ref = -bb * (l * l - bb * bb) / (6.0 * l * ei);
            assert!((r.at(xi) - r_ref).abs() < 1e-9 * l * l / ei, "θ at {xi}: {} vs {r_ref}", r.at(xi));
        }
        assert_eq!(m.at(-1.0), 0.0);
        assert_eq!(m.at(l + 1.0), 0.0);
    }
}
