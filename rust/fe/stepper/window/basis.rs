//! A block's Craig–Bampton basis for the reduced tail (tail.rs): its boundary DOFs (coupled by
//! K, C or M to another block) physical, its interior by the static constraint modes
//! Ψ = −K_II⁻¹ K_IB and every fixed-interface mode Φ (the modes of M_II, K_II); u = T y,
//! T = [[I, 0], [Ψ, Φ]], y = [u_B; η], the reduced matrices Tᵀ M T, Tᵀ C T, Tᵀ K T (dense,
//! cached by the block's signature: a line of identical spans computes one basis); and which
//! modes a block can leave out (`leave_out`, by their reach at its deck's probes).
use nalgebra::DMatrix;

use crate::error::{Result, TtbiError};
use crate::fe::assembly::Csc;
use crate::fe::low_rank::LowRank;
use crate::fe::newmark::Newmark;

/// A tail block leaves out the fixed-interface modes of least reach at its deck's probes while
/// their reach summed, each aged as it decays (`LeftOut`, `Reduced::rate`: at joining and at
/// every later pruning, `Tail::prune`), stays within this fraction of every probe's peak.
/// Measured against the full model, worst history over its peak (dt 2 ms): 16 × 30 m 1.3e-5
/// (the tail at most 1 484 coordinates), 6 + a 3-span unit + 15 × 30 m 2.5e-5; with the budget
/// never aged and 1e-3 (before), 1.7e-5 and 5.5e-5. Aged at the modes' physical rates alone,
/// 4.6e-4 at 1e-3 (the rail's modes far above the step's resolution ring on). Keeping the
/// modes up to a frequency instead (60 or 150 Hz) → 1.6e-4 either way: what matters is above
/// 150 Hz.
pub(super) const TAIL_MODE_TOL: f64 = 1e-4;
/// ... but at a probe whose present motion (its modes' reach summed) could still reach its
/// peaks (beyond the smaller of its largest value and minus its least so far, widened by this
/// fraction of its peak), only this fraction: the tail must not move the every-step extremes
/// by more than 1e-6 (measured without it: 1.7e-6 of a deck's peak acceleration on the 3-span
/// continuous unit). The same tolerance drops a block at the far end (rear.rs).
pub(super) const DROP_TOL: f64 = 1e-6;
/// When a block joins the tail, next to the window, it leaves out only a tenth of the budget
/// (`TAIL_MODE_TOL`; 1e-5, as when the budget was 1e-3 and this a hundredth), the rest as its
/// motion decays (`Tail::prune`): what it leaves out disturbs
/// the deck ahead of it, still in the window under the train, through the rail. Measured: a
/// budget of 1e-3 at joining moved the 3-span continuous unit's peak acceleration by 1.7e-6
/// (over the 1e-6 of the extremes; 4.0e-7 at a tenth); a tenth left 1.7e-4 in a deck's
/// acceleration history on 20/25/30 m spans (7.5e-5 at a hundredth, 869 tail coordinates
/// against 843).
pub(super) const JOIN_SHARE: f64 = 0.1;

/// The modes' block of a basis's reduced mass, Φᵀ M_II Φ, is set to I exactly when no entry
/// is further from it than this (rounding: the eigenvectors' orthonormality, ~1e-13).
const MODE_MASS_SNAP: f64 = 1e-9;
/// ... and Φᵀ K_II Φ is set to its diagonal Ω² when no other entry exceeds this fraction of its
/// largest: Φ is K_II-orthogonal, the rest is rounding, relative to the block's norm (measured
/// 1.8e-15 and 2.0e-15 on the seed's 30 m deck block, 496 modes, and on a 3-span continuous
/// unit's, 1 494); the largest entry it could zero, next to a0 ≥ 4/dt² in Â, is 1e-6 of it
/// (Ω² to 1e12 at dt ≤ 2 ms).
const MODE_STIFFNESS_SNAP: f64 = 1e-12;

/// A block's Craig–Bampton basis and its reduced matrices.
pub(super) struct Reduced {
    /// Boundary rows of the block (in block numbering), sorted.
    pub(super) bnd: Vec<usize>,
    /// u = T y (block DOFs × (boundary + modes)).
    pub(super) t: DMatrix<f64>,
    /// y = P u: boundary values and η = Φᵀ M_II (u_I − Ψ u_B).
    pub(super) p: DMatrix<f64>,
    pub(super) m: DMatrix<f64>,
    pub(super) c: DMatrix<f64>,
    pub(super) k: DMatrix<f64>,
    /// ω (rad/s) of every fixed-interface mode, ascending (coordinate nb + j).
    omega: Vec<f64>,
    /// The rate (1/s) at which the amplitude of each mode (coordinate nb + j) is taken to decay
    /// in the time stepping: the least physical rate of all the block's modes (a block next to
    /// the window is still driven through the rail: its modes' own rates let what was left out
    /// age too fast, measured 4.6e-5 in the accelerations of 16 × 30 m against 1.3e-5), but at
    /// most half the decay of the mode's own Newmark recurrence (`newmark_decay`, with its
    /// modal damping (Φᵀ C Φ)_jj): with average acceleration a mode far above the step's
    /// resolution (ω dt ≫ 1) barely decays at all, and the rail's modes up to 150 kHz ring at
    /// 1e-5 of a deck's peak acceleration each, in the full model as in the tail.
    rates: Vec<f64>,
}

/// A probe of a block's deck for the choice of modes: (block row, coefficient) terms, whether
/// its rate and acceleration are read too, and its largest magnitudes so far (value, rate,
/// acceleration).
pub(super) struct ProbeView {
    pub(super) terms: Vec<(usize, f64)>,
    pub(super) moving: bool,
    pub(super) scale: [f64; 3],
    /// How far its value and acceleration may swing either way without making a new extreme
    /// (the smaller of the largest and minus the least so far).
    pub(super) headroom: [f64; 2],
}

/// A block matrix's interior × interior and interior × boundary parts, dense (`at`: each block
/// row's (interior?, index among its kind)).
fn split(a: &Csc, at: &[(bool, usize)], ni: usize, nb: usize) -> (DMatrix<f64>, DMatrix<f64>) {
    let (mut ii, mut ib) = (DMatrix::zeros(ni, ni), DMatrix::zeros(ni, nb));
    for j in 0..a.n {
        let (j_in, jj) = at[j];
        for (r, v) in a.col(j) {
            let (i_in, i) = at[r];
            if i_in {
                if j_in {
                    ii[(i, jj)] += v;
                } else {
                    ib[(i, jj)] += v;
                }
            }
        }
    }
    (ii, ib)
}

/// Tᵀ (A + Σ d u uᵀ) T, symmetrised: A T formed column by column from the sparse A, the
/// low-rank terms as rank-one updates of their reduced vectors Tᵀ u.
fn reduce(a: &Csc, t: &DMatrix<f64>, lr: Option<&LowRank>) -> DMatrix<f64> {
    let (n, s) = (t.nrows(), t.ncols());
    let mut at = DMatrix::zeros(n, s);
    for j in 0..s {
        let (tj, mut out) = (t.column(j), at.column_mut(j));
        a.mul_add(1.0, tj.as_slice(), out.as_mut_slice());
    }
    let mut y = t.tr_mul(&at);
    drop(at);
    for term in lr.map(|l| l.terms.as_slice()).unwrap_or_default() {
        let w: Vec<f64> = (0..s).map(|c| term.dofs.iter().zip(&term.u).map(|(&i, &ui)| ui * t[(i, c)]).sum()).collect();
        for (j, &wj) in w.iter().enumerate() {
            for (i, &wi) in w.iter().enumerate() {
                y[(i, j)] += term.d * wi * wj;
            }
        }
    }
    let yt = y.transpose();
    y += yt;
    y *= 0.5;
    y
}

impl Reduced {
    /// The basis of a block with matrices (m, k, c + lr) and boundary rows `bnd`: every
    /// fixed-interface mode (dense: a block is a few hundred DOFs; once per kind of block).
    /// Memory: the dense n × n intermediates are dropped as soon as they are used and the reduced
    /// products are formed from the sparse matrices (X T column by column), so at most about
    /// five are alive at once; measured (heaptrack, 64 × 30 m, the approach track's block of
    /// 1 140 DOFs) 170 MiB alive at this function's peak when every dense copy of M, K, C and
    /// each product's transposes were held.
    ///
    /// `with_modes` false: no fixed-interface mode at all, the eigenproblem not solved (a block
    /// without a deck has no probe, so every mode has no reach and is left out when it joins:
    /// on 64 × 30 m the dense eigenproblem of the approach track's 1 140 DOFs was ≈ 10 % of the
    /// passage, for modes all left out).
    pub(super) fn new(
        m: &Csc,
        k: &Csc,
        c: &Csc,
        lr: &LowRank,
        bnd: &[usize],
        (with_modes, nm): (bool, &Newmark),
    ) -> Result<Reduced> {
        let n = m.n;
        let inner: Vec<usize> = (0..n).filter(|i| bnd.binary_search(i).is_err()).collect();
        let nb = bnd.len();
        let ni = inner.len();
        let bad = |what: &str| TtbiError::Factorization(format!("moving window's tail: a block's {what}"));
        // Block row → its index among the interior (or the boundary).
        let mut at = vec![(false, 0usize); n];
        for (a, &ia) in inner.iter().enumerate() {
            at[ia] = (true, a);
        }
        for (i, &b) in bnd.iter().enumerate() {
            at[b] = (false, i);
        }
        let (k_ii, k_ib) = split(k, &at, ni, nb);
        let psi =
            -k_ii.clone().cholesky().ok_or_else(|| bad("interior stiffness is not positive definite"))?.solve(&k_ib);
        drop(k_ib);
        // Φ (mass-normalised modes of M_II, K_II, by ascending ω) and P's rows Φᵀ M_II; none for a
        // block without modes (not even M_II's factor).
        let (omega, phi, pm) = if with_modes {
            let (m_ii, _) = split(m, &at, ni, nb);
            let l = m_ii.cholesky().ok_or_else(|| bad("interior mass is not positive definite"))?.l();
            let x = l.solve_lower_triangular(&k_ii).ok_or_else(|| bad("mass factor is singular"))?;
            drop(k_ii);
            let mut a = l.solve_lower_triangular(&x.transpose()).ok_or_else(|| bad("mass factor is singular"))?;
            drop(x);
            a = (&a + a.transpose()) * 0.5;
            let eig = nalgebra::SymmetricEigen::new(a);
            let mut kept: Vec<usize> = (0..ni).collect();
            kept.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
            let omega: Vec<f64> = kept.iter().map(|&i| eig.eigenvalues[i].max(0.0).sqrt()).collect();
            let y = DMatrix::from_fn(ni, kept.len(), |i, j| eig.eigenvectors[(i, kept[j])]);
            drop(eig);
            let phi = l.transpose().solve_upper_triangular(&y).ok_or_else(|| bad("mass factor is singular"))?;
            // P: Φᵀ M_II = (L Y)ᵀ (Φ = L⁻ᵀ Y, Y orthonormal).
            let pm = (&l * &y).transpose();
            (omega, phi, pm)
        } else {
            drop(k_ii);
            (Vec::new(), DMatrix::zeros(ni, 0), DMatrix::zeros(0, ni))
        };
        let r = omega.len();
        let mut t = DMatrix::zeros(n, nb + r);
        for (i, &b) in bnd.iter().enumerate() {
            t[(b, i)] = 1.0;
        }
        for (a, &ia) in inner.iter().enumerate() {
            for i in 0..nb {
                t[(ia, i)] = psi[(a, i)];
            }
            for j in 0..r {
                t[(ia, nb + j)] = phi[(a, j)];
            }
        }
        drop(phi);
        let pmpsi = &pm * &psi;
        let mut p = DMatrix::zeros(nb + r, n);
        for (i, &b) in bnd.iter().enumerate() {
            p[(i, b)] = 1.0;
        }
        for j in 0..r {
            for (a, &ia) in inner.iter().enumerate() {
                p[(nb + j, ia)] = pm[(j, a)];
            }
            for (i, &b) in bnd.iter().enumerate() {
                p[(nb + j, b)] = -pmpsi[(j, i)];
            }
        }
        drop(pm);
        let mut m = reduce(m, &t, None);
        let c = reduce(c, &t, Some(lr));
        let mut k = reduce(k, &t, None);
        // Φᵀ M_II Φ = I (Φ = L⁻ᵀ Y, Y orthonormal): the product rounds to within ~1e-13 of I;
        // set to I exactly (when within `MODE_MASS_SNAP`), and Φᵀ K_II Φ = Ω² to its diagonal
        // (when its other entries are within `MODE_STIFFNESS_SNAP` of its largest), so that the
        // tail's step never forms the modes' share of M q₁ + C q₂ (tail/system.rs).
        let dev = (nb..nb + r)
            .flat_map(|j| (nb..nb + r).map(move |i| (i, j)))
            .fold(0.0f64, |d, (i, j)| d.max((m[(i, j)] - if i == j { 1.0 } else { 0.0 }).abs()));
        if dev <= MODE_MASS_SNAP {
            for j in nb..nb + r {
                for i in nb..nb + r {
                    m[(i, j)] = if i == j { 1.0 } else { 0.0 };
                }
            }
        }
        let k_max = (nb..nb + r).fold(0.0f64, |d, j| d.max(k[(j, j)].abs()));
        let k_dev = (nb..nb + r)
            .flat_map(|j| (nb..nb + r).filter(move |&i| i != j).map(move |i| (i, j)))
            .fold(0.0f64, |d, (i, j)| d.max(k[(i, j)].abs()));
        if k_dev <= MODE_STIFFNESS_SNAP * k_max {
            for j in nb..nb + r {
                for i in (nb..nb + r).filter(|&i| i != j) {
                    k[(i, j)] = 0.0;
                }
            }
        }
        // The least physical rate of the modes' free vibration (the boundary held): half the least
        // eigenvalue of their damping Φᵀ C Φ (mass-normalised: their energy E falls as dE/dt =
        // −η̇ᵀ Φᵀ C Φ η̇ ≤ −λ_min |η̇|², on average −λ_min E).
        let least = if r == 0 {
            0.0
        } else {
            let c_modes = c.view((nb, nb), (r, r)).into_owned();
            let l = c_modes.symmetric_eigenvalues().iter().copied().fold(f64::INFINITY, f64::min);
            if l.is_finite() {
                (0.5 * l).max(0.0)
            } else {
                0.0
            }
        };
        let rates = (0..r)
            .map(|j| least.min(0.5 * newmark_decay(nm, omega[j], 0.5 * c[(nb + j, nb + j)] / m[(nb + j, nb + j)])))
            .collect();
        Ok(Reduced { bnd: bnd.to_vec(), t, p, m, c, k, omega, rates })
    }

    /// The rate (1/s) at which mode c's (coordinate nb + j) amplitude is taken to decay.
    pub(super) fn rate(&self, c: usize) -> f64 {
        self.rates[c - self.bnd.len()]
    }

    pub(super) fn size(&self) -> usize {
        self.t.ncols()
    }

    /// The reach of coordinate c (a mode, nb + j) with state (η, η̇, η̈) at every probe: its
    /// amplitude A = √(η² + (η̇/ω)²) there, |G| A, and for a moving probe its rate |G| max(ω A,
    /// |η̇|) and acceleration |G| max(ω² A, |η̈|), each over the probe's scale.
    pub(super) fn reach(&self, c: usize, y: [f64; 3], probes: &[ProbeView]) -> Vec<[f64; 3]> {
        let w = self.omega[c - self.bnd.len()];
        let [q, qd, qdd] = y;
        let amp = if w > 0.0 { (q * q + (qd / w).powi(2)).sqrt() } else { q.abs() + qd.abs() };
        let tiny = f64::MIN_POSITIVE;
        probes
            .iter()
            .map(|p| {
                let g = p.terms.iter().map(|&(r, k)| k * self.t[(r, c)]).sum::<f64>().abs();
                let mut r = [g * amp / p.scale[0].max(tiny), 0.0, 0.0];
                if p.moving {
                    r[1] = g * (w * amp).max(qd.abs()) / p.scale[1].max(tiny);
                    r[2] = g * (w * w * amp).max(qdd.abs()) / p.scale[2].max(tiny);
                }
                r
            })
            .collect()
    }
}

/// Of the modes `cand` (coordinate, reach at every probe), those of least reach that can be
/// left out while the reach left out (the largest of value, rate, acceleration), summed with
/// `left` (what was left out before, at every probe), stays within every probe's budget: `tol`,
/// or `DROP_TOL` where the modes' reach summed could still reach the probe's peaks. Returned
/// with the reach each leaves out at every probe (for `LeftOut::add`).
pub(super) fn leave_out(
    mut cand: Vec<(usize, Vec<[f64; 3]>)>,
    views: &[ProbeView],
    left: &[f64],
    tol: f64,
) -> Vec<(usize, Vec<f64>)> {
    let budget: Vec<f64> = views
        .iter()
        .enumerate()
        .map(|(p, v)| {
            let (sv, sa) = cand.iter().fold((0.0, 0.0), |(a, b), (_, r)| (a + r[p][0], b + r[p][2]));
            let tiny = f64::MIN_POSITIVE;
            let calm = sv <= v.headroom[0] / v.scale[0].max(tiny) + DROP_TOL
                && (!v.moving || sa <= v.headroom[1] / v.scale[2].max(tiny) + DROP_TOL);
            if calm {
                tol
            } else {
                DROP_TOL.min(tol)
            }
        })
        .collect();
    let worst = |r: &[f64; 3]| r[0].max(r[1]).max(r[2]);
    let top = |r: &[[f64; 3]]| r.iter().map(worst).fold(0.0f64, f64::max);
    cand.sort_by(|a, b| top(&a.1).total_cmp(&top(&b.1)));
    let mut sum = left.to_vec();
    let mut out = Vec::new();
    for (c, r) in cand {
        if !sum.iter().zip(&r).zip(&budget).all(|((l, x), b)| l + worst(x) <= *b) {
            break;
        }
        sum.iter_mut().zip(&r).for_each(|(l, x)| *l += worst(x));
        out.push((c, r.iter().map(worst).collect()));
    }
    out
}

/// How fast (1/s) the amplitude of a mode of natural circular frequency ω (rad/s) and modal
/// damping σ = ζω (1/s) decays under the Newmark step `nm` in free vibration: −ln ρ / dt, ρ the
/// spectral radius of the step's map of (u, v) with the acceleration in equilibrium, a = −ω² u
/// − 2σ v (as the step leaves it); at least 0.
pub(super) fn newmark_decay(nm: &Newmark, omega: f64, sigma: f64) -> f64 {
    let khat = omega * omega + nm.a0 + 2.0 * sigma * nm.a1;
    let step = |u: f64, v: f64| {
        let a = -omega * omega * u - 2.0 * sigma * v;
        let u1 = (nm.a0 * u + nm.a2 * v + nm.a3 * a + 2.0 * sigma * (nm.a1 * u + nm.a4 * v + nm.a5 * a)) / khat;
        let a1 = nm.a0 * (u1 - u) - nm.a2 * v - nm.a3 * a;
        (u1, v + nm.dt * ((1.0 - nm.gamma) * a + nm.gamma * a1))
    };
    let ((p, r), (q, s)) = (step(1.0, 0.0), step(0.0, 1.0));
    let (tr, det) = (p + s, p * s - q * r);
    let disc = 0.25 * tr * tr - det;
    let rho = if disc < 0.0 { det.sqrt() } else { 0.5 * tr.abs() + disc.sqrt() };
    if rho > 0.0 && rho.is_finite() {
        (-rho.ln() / nm.dt).max(0.0)
    } else {
        0.0
    }
}

/// What a tail block has left out at each probe of its deck (reach over the probe's peak), aged
/// as it decays: the motion of a mode left out, had it been kept, would have decayed as
/// exp(−rate · Δt) (`Reduced::rate`). Held at its value when left out instead (as before), the
/// budget filled within a few prunings and every block kept the modes it had then to the far
/// end. Kept by rate in octaves, each aged at its octave's lower rate.
pub(super) struct LeftOut {
    /// (octave k: rates 2^k ≤ rate < 2^(k+1) per s, or i32::MIN for rates below 2^-30; reach
    /// per probe).
    octaves: Vec<(i32, Vec<f64>)>,
    np: usize,
    /// The time (s) it was last aged.
    t: f64,
}

impl LeftOut {
    /// Nothing left out yet at `np` probes, at time t (s).
    pub(super) fn new(np: usize, t: f64) -> LeftOut {
        LeftOut { octaves: Vec::new(), np, t }
    }

    /// What is left out at every probe now.
    pub(super) fn total(&self) -> Vec<f64> {
        let mut s = vec![0.0; self.np];
        for (_, r) in &self.octaves {
            s.iter_mut().zip(r).for_each(|(a, b)| *a += b);
        }
        s
    }

    /// Age to time t (s): each octave k by exp(−2^k Δt).
    pub(super) fn age(&mut self, t: f64) {
        let dt = (t - self.t).max(0.0);
        for (k, r) in self.octaves.iter_mut() {
            if *k != i32::MIN {
                let f = (-(2f64.powi(*k)) * dt).exp();
                r.iter_mut().for_each(|x| *x *= f);
            }
        }
        self.t = t;
    }

    /// A mode of decay rate `rate` (1/s) left out with `reach` at every probe.
    pub(super) fn add(&mut self, rate: f64, reach: &[f64]) {
        let k = if rate >= 2f64.powi(-30) && rate.is_finite() { rate.log2().floor() as i32 } else { i32::MIN };
        match self.octaves.iter_mut().find(|o| o.0 == k) {
            Some(o) => o.1.iter_mut().zip(reach).for_each(|(a, b)| *a += b),
            None => self.octaves.push((k, reach.to_vec())),
        }
    }
}
