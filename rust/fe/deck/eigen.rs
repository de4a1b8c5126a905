//! The vibration modes of one deck on its supports, K φ = ω² M φ on its free DOFs (the same
//! Hermite elements, supports and springs as the time loop's deck), mass-normalized
//! (φᵀ M φ = 1), ascending. A deck of up to `DENSE_MAX_DOFS` free DOFs is solved densely (all
//! its modes, nalgebra's symmetric QR: the values every result of such a deck was computed
//! with, kept bit for bit); a larger one by shift-invert Lanczos on the banded LDLᵀ factor of K
//! (band.rs), its lowest modes only, with full reorthogonalization, so no dense matrix of the
//! deck is ever formed and the deck's size has no limit but memory for the modes asked.
use nalgebra::DMatrix;

use super::band::{Band, HALF_BAND};
use crate::error::{Result, TtbiError};
use crate::fe::beam;

/// Largest deck (free DOFs) solved densely: a 300 m deck at the seed's mesh has about 2 000,
/// the seed deck about 400 (8 ms). Beyond it the dense solution costs O(n³).
pub const DENSE_MAX_DOFS: usize = 1000;

/// Relative residual ‖K⁻¹M φ − θ φ‖_M / θ at which a Lanczos Ritz pair counts as converged.
const LANCZOS_TOL: f64 = 1e-10;

/// The beam of one deck: node x (m from the deck's start), supports (node, vertical stiffness
/// or None = rigid, rotational stiffness), EI (N m²).
#[derive(Debug, Clone, Copy)]
pub struct Beam<'a> {
    pub nodes_x: &'a [f64],
    pub supports: &'a [(usize, Option<f64>, f64)],
    pub ei: f64,
}

impl Beam<'_> {
    /// The free DOFs in the deck's local numbering (node k: w = 2k, θ = 2k + 1; the deflection
    /// at a rigid support removed), ascending.
    pub fn free_dofs(&self) -> Vec<usize> {
        let n = 2 * self.nodes_x.len();
        let mut keep = vec![true; n];
        for &(node, kv, _) in self.supports {
            if kv.is_none() {
                keep[2 * node] = false;
            }
        }
        (0..n).filter(|&i| keep[i]).collect()
    }

    /// K and M (mass per length `mu`, kg/m) on the free DOFs, banded.
    pub fn band_matrices(&self, mu: f64) -> (Band, Band, Vec<usize>) {
        let idx = self.free_dofs();
        let mut pos = vec![usize::MAX; 2 * self.nodes_x.len()];
        for (r, &i) in idx.iter().enumerate() {
            pos[i] = r;
        }
        let (mut k, mut m) = (Band::zeros(idx.len()), Band::zeros(idx.len()));
        for e in 0..self.nodes_x.len() - 1 {
            let l = self.nodes_x[e + 1] - self.nodes_x[e];
            let (ke, me) = (beam::stiffness(self.ei, l), beam::consistent_mass(mu, l));
            for a in 0..4 {
                for b in 0..=a {
                    let (pa, pb) = (pos[2 * e + a], pos[2 * e + b]);
                    if pa != usize::MAX && pb != usize::MAX {
                        k.add(pa, pb, ke[a][b]);
                        m.add(pa, pb, me[a][b]);
                    }
                }
            }
        }
        for &(node, kv, kr) in self.supports {
            if let Some(kv) = kv {
                k.add(pos[2 * node], pos[2 * node], kv);
            }
            k.add(pos[2 * node + 1], pos[2 * node + 1], kr);
        }
        debug_assert!(idx.windows(2).all(|w| w[1] - w[0] <= HALF_BAND));
        (k, m, idx)
    }

    /// K and M on the free DOFs, dense, assembled as the time loop's deck always was.
    pub fn dense_matrices(&self, mu: f64) -> (DMatrix<f64>, DMatrix<f64>, Vec<usize>) {
        let nn = self.nodes_x.len();
        let n = 2 * nn;
        let mut k = DMatrix::<f64>::zeros(n, n);
        let mut m = DMatrix::<f64>::zeros(n, n);
        for e in 0..nn - 1 {
            let l = self.nodes_x[e + 1] - self.nodes_x[e];
            let ke = beam::stiffness(self.ei, l);
            let me = beam::consistent_mass(mu, l);
            for a in 0..4 {
                for b in 0..4 {
                    k[(2 * e + a, 2 * e + b)] += ke[a][b];
                    m[(2 * e + a, 2 * e + b)] += me[a][b];
                }
            }
        }
        for &(node, kv, kr) in self.supports {
            if let Some(kv) = kv {
                k[(2 * node, 2 * node)] += kv;
            }
            k[(2 * node + 1, 2 * node + 1)] += kr;
        }
        let idx = self.free_dofs();
        let kr = DMatrix::from_fn(idx.len(), idx.len(), |i, j| k[(idx[i], idx[j])]);
        let mr = DMatrix::from_fn(idx.len(), idx.len(), |i, j| m[(idx[i], idx[j])]);
        (kr, mr, idx)
    }
}

/// Modes of a deck: circular frequencies (rad/s, ascending), mass-normalized shapes over the
/// free DOFs (`phi[j][r]`, r indexing `free`), the free DOFs (local numbering) and whether these
/// are all the deck's modes.
#[derive(Debug, Clone)]
pub struct Modes {
    pub omega: Vec<f64>,
    pub phi: Vec<Vec<f64>>,
    pub free: Vec<usize>,
    pub complete: bool,
}

/// At least the `n` lowest modes (all for a dense deck) with mass per length `mu` (kg/m).
pub fn modes(b: Beam<'_>, mu: f64, n: usize) -> Result<Modes> {
    let n_free = b.free_dofs().len();
    if n_free <= DENSE_MAX_DOFS {
        dense_modes(b, mu)
    } else {
        let (k, m, free) = b.band_matrices(mu);
        let (omega, phi) = lanczos(&k, &m, n.clamp(1, n_free))?;
        let complete = omega.len() == n_free;
        Ok(Modes { omega, phi, free, complete })
    }
}

/// How many modes have ω <= `omega` (rad/s): the negative pivots of K − ω² M (Sturm count).
pub fn count_at_most(b: Beam<'_>, mu: f64, omega: f64) -> Result<usize> {
    let (k, m, _) = b.band_matrices(mu);
    Ok(k.minus(omega * omega * (1.0 + 1e-12), &m).ldlt()?.negative_pivots())
}

/// Every mode, dense: the standard form A = L⁻¹ K L⁻ᵀ (M = L Lᵀ, symmetrized), φ = L⁻ᵀ y.
// Dense linear algebra is nalgebra's (faer is the sparse Cholesky, sparse.rs), measured: faer's
// self-adjoint eigenvalues of this A for the 30 m test deck (n = 200) differ from nalgebra's in
// 198 of 200 values (the first by 2e-8 relative), which would move the decks' Rayleigh damping
// and so every result; one crate per kind of problem, no result moved.
pub fn dense_modes(b: Beam<'_>, mu: f64) -> Result<Modes> {
    let (a, linv, idx) = standard_form(b, mu)?;
    let eig = nalgebra::SymmetricEigen::new(a);
    let mut order: Vec<usize> = (0..eig.eigenvalues.len()).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    if eig.eigenvalues[order[0]] <= 1e-9 {
        return Err(mechanism());
    }
    let omega: Vec<f64> = order.iter().map(|&i| eig.eigenvalues[i].sqrt()).collect();
    let y = DMatrix::from_fn(idx.len(), idx.len(), |r, c| eig.eigenvectors[(r, order[c])]);
    let shapes = linv.transpose() * y;
    let phi = (0..idx.len()).map(|j| shapes.column(j).iter().copied().collect()).collect();
    Ok(Modes { omega, phi, free: idx, complete: true })
}

/// The circular frequencies (rad/s, ascending) of at least the `n` lowest modes, without the
/// shapes: for a dense deck every frequency from the eigenvalues alone of `dense_modes`'s
/// standard form (the same bits as its frequencies: nalgebra's eigenvalues without the
/// eigenvectors are the full decomposition's, tested), for a larger one `modes`'s.
pub fn omegas(b: Beam<'_>, mu: f64, n: usize) -> Result<Vec<f64>> {
    if b.free_dofs().len() > DENSE_MAX_DOFS {
        return Ok(modes(b, mu, n)?.omega);
    }
    let (a, _, _) = standard_form(b, mu)?;
    let mut lambda: Vec<f64> = a.symmetric_eigenvalues().iter().copied().collect();
    lambda.sort_by(|x, y| x.total_cmp(y));
    if lambda[0] <= 1e-9 {
        return Err(mechanism());
    }
    Ok(lambda.iter().map(|l| l.sqrt()).collect())
}

fn mechanism() -> TtbiError {
    TtbiError::Factorization("deck stiffness not positive definite (a mechanism)".into())
}

/// The dense standard form A = L⁻¹ K L⁻ᵀ (symmetrized), L⁻¹ and the free DOFs.
fn standard_form(b: Beam<'_>, mu: f64) -> Result<(DMatrix<f64>, DMatrix<f64>, Vec<usize>)> {
    let (kr, mr, idx) = b.dense_matrices(mu);
    let chol =
        mr.cholesky().ok_or_else(|| TtbiError::Factorization("deck mass matrix not positive definite".into()))?;
    let l = chol.l();
    let linv = l.clone().try_inverse().ok_or_else(|| TtbiError::Factorization("deck mass factor singular".into()))?;
    let a = &linv * &kr * linv.transpose();
    let a = (&a + a.transpose()) * 0.5;
    Ok((a, linv, idx))
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The `n_want` lowest modes of K φ = ω² M φ by Lanczos on the operator K⁻¹ M in the M inner
/// product (shift 0: K is positive definite for a supported deck; its largest eigenvalues
/// θ = 1/ω² converge first), fully reorthogonalized (twice, classical Gram–Schmidt).
pub fn lanczos(k: &Band, m: &Band, n_want: usize) -> Result<(Vec<f64>, Vec<Vec<f64>>)> {
    let n = k.n();
    let fac = k.ldlt()?;
    if !fac.positive_definite() {
        return Err(mechanism());
    }
    // A deterministic start with every mode in it (a linear congruential sequence).
    let mut seed: u64 = 0x2545_f491_4f6c_dd1d;
    let mut q: Vec<f64> = (0..n)
        .map(|_| {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        })
        .collect();
    let mut mq = m.mul(&q);
    let s = dot(&q, &mq).sqrt();
    q.iter_mut().for_each(|v| *v /= s);
    mq.iter_mut().for_each(|v| *v /= s);
    let (mut qs, mut mqs): (Vec<Vec<f64>>, Vec<Vec<f64>>) = (vec![q], vec![mq]);
    let (mut alpha, mut beta): (Vec<f64>, Vec<f64>) = (Vec::new(), Vec::new());
    let mut next_check = (n_want + 20).min(n);
    loop {
        let j = qs.len() - 1;
        let mut w = fac.solve(&mqs[j]);
        let a = dot(&w, &mqs[j]);
        for (i, v) in w.iter_mut().enumerate() {
            *v -= a * qs[j][i] + if j > 0 { beta[j - 1] * qs[j - 1][i] } else { 0.0 };
        }
        for _ in 0..2 {
            for (qi, mqi) in qs.iter().zip(&mqs) {
                let c = dot(&w, mqi);
                w.iter_mut().zip(qi).for_each(|(v, x)| *v -= c * x);
            }
        }
        alpha.push(a);
        let mw = m.mul(&w);
        let b = dot(&w, &mw).max(0.0).sqrt();
        let steps = alpha.len();
        let breakdown = b <= 1e-14 * alpha.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        if steps >= next_check || breakdown || steps == n {
            let t = DMatrix::from_fn(steps, steps, |r, c| {
                if r == c {
                    alpha[r]
                } else if r == c + 1 {
                    beta[c]
                } else if c == r + 1 {
                    beta[r]
                } else {
                    0.0
                }
            });
            let eig = nalgebra::SymmetricEigen::new(t);
            let mut order: Vec<usize> = (0..steps).collect();
            order.sort_by(|&x, &y| eig.eigenvalues[y].total_cmp(&eig.eigenvalues[x]));
            let want = n_want.min(steps);
            let done = breakdown
                || steps == n
                || order[..want].iter().all(|&c| {
                    let th = eig.eigenvalues[c];
                    th > 0.0 && (b * eig.eigenvectors[(steps - 1, c)]).abs() <= LANCZOS_TOL * th
                });
            if done && (want == n_want || breakdown || steps == n) {
                let take = if breakdown || steps == n { steps } else { want };
                let mut omega = Vec::with_capacity(take);
                let mut phi = Vec::with_capacity(take);
                for &c in &order[..take] {
                    let th = eig.eigenvalues[c];
                    if th <= 0.0 {
                        return Err(TtbiError::Factorization("deck Lanczos: a non-positive Ritz value".into()));
                    }
                    omega.push((1.0 / th).sqrt());
                    let mut v = vec![0.0; n];
                    for (i, qi) in qs.iter().enumerate() {
                        let s = eig.eigenvectors[(i, c)];
                        v.iter_mut().zip(qi).for_each(|(p, x)| *p += s * x);
                    }
                    phi.push(v);
                }
                return Ok((omega, phi));
            }
            next_check = (steps + 20 + steps / 4).min(n);
        }
        beta.push(b);
        qs.push(w.iter().map(|v| v / b).collect());
        mqs.push(mw.iter().map(|v| v / b).collect());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ss_deck(nodes: &[f64]) -> Vec<(usize, Option<f64>, f64)> {
        vec![(0, None, 0.0), (nodes.len() - 1, None, 0.0)]
    }

    #[test]
    fn simply_supported_deck_frequencies_match_closed_form() {
        // ω_n = (nπ/L)² √(EI/μ) for a simply supported Euler–Bernoulli beam; 100 Hermite
        // elements: the first two modes converge far below 1e-6 (error ∝ h⁴).
        let l = 30.0;
        let nodes: Vec<f64> = (0..=100).map(|i| i as f64 * 0.3).collect();
        let sup = ss_deck(&nodes);
        let b = Beam { nodes_x: &nodes, supports: &sup, ei: 3.45e10 * 1.22126 };
        let mu = 11634.0;
        let md = dense_modes(b, mu).unwrap();
        let c = (b.ei / mu).sqrt();
        for (j, w) in md.omega[..2].iter().enumerate() {
            let e = ((j + 1) as f64 * std::f64::consts::PI / l).powi(2) * c;
            assert!((w - e).abs() < 1e-6 * e, "{w} vs {e}");
        }
        // The eigenvalues alone of the same standard form (`omegas`) are the full
        // decomposition's bit for bit.
        let only = omegas(b, mu, 2).unwrap();
        assert_eq!(only.len(), md.omega.len());
        assert!(only.iter().zip(&md.omega).all(|(x, y)| x.to_bits() == y.to_bits()));
    }

    #[test]
    fn lanczos_gives_the_dense_modes_and_the_sturm_count_agrees() {
        // A two-span continuous deck with an elastic bearing (400 free DOFs): each Lanczos pair
        // satisfies K φ = ω² M φ (residual below 1e-12 of Σ|K||φ|, the rounding scale of K φ; the
        // matrices banded) and agrees with the dense solution: frequencies to 1e-7 relative, shapes to 1e-5
        // up to sign (the dense standard form's error in the lowest eigenvalues is about
        // ε λ_max / λ_1 ~ 1e-16 × 1e9 for this mesh: the dense values are the coarser ones). The
        // number of modes up to a frequency from the inertia of K − ω² M is the dense count.
        let nodes: Vec<f64> = (0..=200).map(|i| i as f64 * 0.3).collect();
        let sup = vec![(0, None, 0.0), (100, Some(5e9), 0.0), (200, None, 0.0)];
        let b = Beam { nodes_x: &nodes, supports: &sup, ei: 4.2e10 };
        let mu = 12000.0;
        let d = dense_modes(b, mu).unwrap();
        let (k, m, _) = b.band_matrices(mu);
        let (w, phi) = lanczos(&k, &m, 12).unwrap();
        assert_eq!(w.len(), 12);
        for j in 0..12 {
            let (kp, mp) = (k.mul(&phi[j]), m.mul(&phi[j]));
            let res = kp.iter().zip(&mp).map(|(a, b)| (a - w[j] * w[j] * b).abs()).fold(0.0, f64::max);
            // Against the rounding of K φ itself: Σ_j |K_ij| |φ_j| (7 terms of ~1e10 each here).
            let n = phi[j].len();
            let scale = (0..n)
                .map(|i| {
                    (i.saturating_sub(HALF_BAND)..(i + HALF_BAND + 1).min(n))
                        .map(|c| (k.get(i, c) * phi[j][c]).abs())
                        .sum::<f64>()
                })
                .fold(0.0f64, f64::max);
            assert!(res < 1e-12 * scale, "mode {j}: residual {res} of {scale}");
            assert!((dot(&phi[j], &mp) - 1.0).abs() < 1e-12, "mass normalization");
            assert!((w[j] / d.omega[j] - 1.0).abs() < 1e-7, "mode {j}: {} vs {}", w[j], d.omega[j]);
            let s = dot(&phi[j], &d.phi[j]).signum();
            let err = phi[j].iter().zip(&d.phi[j]).map(|(a, b)| (a - s * b).abs()).fold(0.0, f64::max);
            let big = d.phi[j].iter().fold(0.0f64, |a, b| a.max(b.abs()));
            assert!(err < 1e-5 * big, "shape {j}: {err}");
        }
        for c in [d.omega[0] * 0.99, d.omega[3] * 1.001, d.omega[7] * 1.01] {
            let expected = d.omega.iter().filter(|&&x| x <= c).count();
            assert_eq!(count_at_most(b, mu, c).unwrap(), expected);
        }
    }
}
