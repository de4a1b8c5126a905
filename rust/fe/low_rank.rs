//! A low-rank part of the damping matrix, C_lr = Σ_j d_j u_j u_jᵀ (modal damping's modes,
//! modal_damping.rs), kept out of the sparse matrices: assembled into C it is a dense block on
//! every deck (200 × 200 on the seed's 30 m deck) and the factor of K̂ = K + a0 M + a1 C grows
//! with it (measured once on the bare seed deck: 695 → 20 100 entries, stepping ×11). Kept
//! apart (stepping ×1.34 there, ×1.12 on the ballasted seed: benches/bench_modal_damping.py),
//! the sparse factor stays as it was and each solve adds the Woodbury correction
//!   K̂⁻¹ b = y − Z W (Uᵀ y),  y = K̂_s⁻¹ b,  Z = K̂_s⁻¹ U,  W = (I + D' Uᵀ Z)⁻¹ D',  D' = a1 diag(d),
//! (K̂_s the sparse part; the form without D'⁻¹, so a mode with d_j = 0 needs no care), and each
//! right-hand side C q the r products d_j u_j (u_jᵀ q): O(n r) per run and step for r modes.

use nalgebra::DMatrix;

use crate::error::{Result, TtbiError};
use crate::fe::sparse::Cholesky;

/// One rank-one term d u uᵀ, u non-zero on `dofs` only.
#[derive(Debug, Clone, PartialEq)]
pub struct Term {
    pub dofs: Vec<usize>,
    pub u: Vec<f64>,
    pub d: f64,
}

/// C_lr = Σ_j d_j u_j u_jᵀ (empty: none).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LowRank {
    pub terms: Vec<Term>,
}

impl LowRank {
    pub fn is_empty(&self) -> bool {
        self.terms.is_empty()
    }

    /// y += a · C_lr x for the run in lane m of k interleaved runs (entry i at i·k + m).
    pub fn mul_add_lane(&self, a: f64, x: &[f64], k: usize, m: usize, y: &mut [f64]) {
        for t in &self.terms {
            let s: f64 = t.dofs.iter().zip(&t.u).map(|(&i, &u)| u * x[i * k + m]).sum();
            let s = a * t.d * s;
            for (&i, &u) in t.dofs.iter().zip(&t.u) {
                y[i * k + m] += s * u;
            }
        }
    }

    /// y += C_lr x for k interleaved runs, lane by lane (each lane's arithmetic as alone).
    pub fn mul_add_lanes(&self, x: &[f64], k: usize, y: &mut [f64]) {
        for m in 0..k {
            self.mul_add_lane(1.0, x, k, m, y);
        }
    }

    /// C_lr as triplets (the dense blocks, for exporting the matrices).
    pub fn triplets(&self) -> Vec<(usize, usize, f64)> {
        let mut t = Vec::new();
        for tm in &self.terms {
            for (&i, &ui) in tm.dofs.iter().zip(&tm.u) {
                for (&j, &uj) in tm.dofs.iter().zip(&tm.u) {
                    t.push((i, j, tm.d * ui * uj));
                }
            }
        }
        t
    }

    /// Bit patterns of every term (the lockstep groups' fingerprint).
    pub fn bits(&self) -> Vec<u64> {
        let mut out = Vec::new();
        for t in &self.terms {
            out.push(t.dofs.len() as u64);
            out.extend(t.dofs.iter().map(|&i| i as u64));
            out.extend(t.u.iter().map(|v| v.to_bits()));
            out.push(t.d.to_bits());
        }
        out
    }
}

/// The effective matrix K̂ = K̂_s + a1 C_lr factored: the sparse Cholesky of K̂_s and, with a
/// low-rank part, the Woodbury correction of every solve.
pub struct EffectiveFactor {
    chol: Cholesky,
    woodbury: Option<Woodbury>,
    /// A symmetric low-rank update of the whole matrix, K̂ + Σ d u uᵀ (`set_update`: a moving
    /// window's Schur complement of the reduced tail behind it, fe/stepper/window/tail.rs),
    /// applied by a second Woodbury correction after the first.
    update: Option<Woodbury>,
}

struct Woodbury {
    /// The terms' vectors (the rows of Uᵀ) on their DOFs.
    terms: Vec<Term>,
    /// Z = K̂_s⁻¹ U, column j (length n) at j·n.
    z: Vec<f64>,
    /// W = (I + D' Uᵀ Z)⁻¹ D' (r × r).
    w: DMatrix<f64>,
    n: usize,
    t: Vec<f64>,
    /// The rows of each column of Z a correction applies (all of them unless `truncate`d).
    rows: Vec<(usize, usize)>,
}

impl EffectiveFactor {
    /// Factor K̂_s (`triplets`, order n) and prepare the correction for a1 · `low_rank`.
    pub fn new(n: usize, triplets: &[(usize, usize, f64)], low_rank: &LowRank, a1: f64, what: &str) -> Result<Self> {
        Self::ordered(n, triplets, None, low_rank, a1, what)
    }

    /// `new` with K̂_s's rows factored in `order` (`Cholesky::factor_ordered`; None: AMD's).
    pub fn ordered(
        n: usize,
        triplets: &[(usize, usize, f64)],
        order: Option<&[usize]>,
        low_rank: &LowRank,
        a1: f64,
        what: &str,
    ) -> Result<Self> {
        let mut chol = Cholesky::factor_ordered(n, triplets, order, what)?;
        let woodbury = if low_rank.is_empty() {
            None
        } else {
            let label = "the modal damping's Woodbury matrix I + D' Uᵀ K̂⁻¹ U";
            Some(Woodbury::new(n, low_rank, a1, |x| chol.solve_in_place(x), what, label)?)
        };
        Ok(EffectiveFactor { chol, woodbury, update: None })
    }

    /// Solve with K̂ + Σ_j d_j u_j u_jᵀ from now on (`update`'s terms, unscaled; empty: K̂ again),
    /// replacing any update set before: Z = K̂⁻¹ U by the solve without update, then every
    /// solve adds the correction y − Z W (Uᵀ y), W = (I + D Uᵀ Z)⁻¹ D. The updated matrix must
    /// be regular (a Schur complement of a positive definite matrix is).
    pub fn set_update(&mut self, update: &LowRank, what: &str) -> Result<()> {
        self.update = None;
        if update.is_empty() {
            return Ok(());
        }
        let n = self.chol_n();
        let label = "the update's Woodbury matrix I + D Uᵀ K̂⁻¹ U";
        self.update = Some(Woodbury::new(n, update, 1.0, |x| self.solve_in_place(x), what, label)?);
        Ok(())
    }

    /// Apply the update's correction only where each of its columns K̂⁻¹ u_j exceeds `tol` ×
    /// its peak. For a moving window (its tail's coupling at the rear cut) with the unit-load
    /// columns' tolerance (`response_drop_tolerance`): a column decays away from the cut, so it
    /// touches the rows nearest the cut only (measured on 16 × 30 m: 457–461 of 3 000–4 138);
    /// what is left out is below `tol` of the correction, as the columns' own truncation.
    pub fn truncate_update(&mut self, tol: f64) {
        if let Some(wb) = &mut self.update {
            wb.truncate(tol);
        }
    }

    fn chol_n(&self) -> usize {
        self.chol.n()
    }

    /// x ← K̂⁻¹ x
    pub fn solve_in_place(&mut self, x: &mut [f64]) {
        self.chol.solve_in_place(x);
        if let Some(wb) = &mut self.woodbury {
            wb.correct_lane(x, 1, 0);
        }
        if let Some(wb) = &mut self.update {
            wb.correct_lane(x, 1, 0);
        }
    }

    /// X ← K̂⁻¹ X for k right-hand sides interleaved in `x` (entry (i, m) at i·k + m); each
    /// lane's correction is the arithmetic of `solve_in_place`, so a lane's bits are its own.
    pub fn solve_many_in_place(&mut self, x: &mut [f64], k: usize) {
        self.chol.solve_many_in_place(x, k);
        self.correct(x, k);
    }

    /// x ← K̂⁻¹ K̂_s x for k interleaved lanes: what the solves apply after the sparse solve
    /// (none without a low-rank part or update), for a kernel that substitutes with `sparse`
    /// itself (step_solve.rs).
    pub fn correct(&mut self, x: &mut [f64], k: usize) {
        for wb in [&mut self.woodbury, &mut self.update].into_iter().flatten() {
            for m in 0..k {
                wb.correct_lane(x, k, m);
            }
        }
    }

    pub fn factor_nnz(&self) -> usize {
        self.chol.factor_nnz()
    }

    /// The factor of the sparse part K̂_s (the whole of K̂ without a low-rank part or update).
    pub fn sparse(&self) -> &Cholesky {
        &self.chol
    }
}

impl Woodbury {
    /// The correction for scale · `lr` (D' = scale · diag(d)) on a matrix whose solve is
    /// `solve`: Z = solve(U) column by column, W = (I + D' Uᵀ Z)⁻¹ D'; `label` names the matrix
    /// in the error when it is singular.
    fn new(
        n: usize,
        lr: &LowRank,
        scale: f64,
        mut solve: impl FnMut(&mut [f64]),
        what: &str,
        label: &str,
    ) -> Result<Woodbury> {
        let r = lr.terms.len();
        let mut z = vec![0.0; n * r];
        for (j, t) in lr.terms.iter().enumerate() {
            let col = &mut z[j * n..(j + 1) * n];
            for (&i, &u) in t.dofs.iter().zip(&t.u) {
                col[i] = u;
            }
            solve(col);
        }
        // I + D' Uᵀ Z: row i is term i's d' times u_iᵀ Z.
        let mut g = DMatrix::<f64>::identity(r, r);
        for (i, ti) in lr.terms.iter().enumerate() {
            let di = scale * ti.d;
            for j in 0..r {
                let zj = &z[j * n..(j + 1) * n];
                g[(i, j)] += di * ti.dofs.iter().zip(&ti.u).map(|(&q, &u)| u * zj[q]).sum::<f64>();
            }
        }
        let d = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(r, lr.terms.iter().map(|t| scale * t.d)));
        let w = g.lu().solve(&d).ok_or_else(|| TtbiError::Factorization(format!("{what}: {label} is singular")))?;
        Ok(Woodbury { terms: lr.terms.clone(), z, w, n, t: vec![0.0; r], rows: vec![(0, n); r] })
    }

    /// Apply each column of Z only on the rows where it exceeds `tol` × its peak (the rest of
    /// it is left out of every correction, as the unit-load columns are truncated).
    fn truncate(&mut self, tol: f64) {
        let n = self.n;
        for (j, rows) in self.rows.iter_mut().enumerate() {
            let zj = &self.z[j * n..(j + 1) * n];
            let cut = tol * zj.iter().fold(0.0f64, |p, v| p.max(v.abs()));
            let lo = zj.iter().position(|v| v.abs() > cut).unwrap_or(0);
            let hi = zj.iter().rposition(|v| v.abs() > cut).map_or(0, |i| i + 1);
            *rows = (lo, hi.max(lo));
        }
    }

    /// y ← y − Z W (Uᵀ y) for lane m of k.
    fn correct_lane(&mut self, y: &mut [f64], k: usize, m: usize) {
        let r = self.terms.len();
        for (j, t) in self.terms.iter().enumerate() {
            self.t[j] = t.dofs.iter().zip(&t.u).map(|(&i, &u)| u * y[i * k + m]).sum();
        }
        for j in 0..r {
            let s: f64 = (0..r).map(|l| self.w[(j, l)] * self.t[l]).sum();
            if s == 0.0 {
                continue;
            }
            let (lo, hi) = self.rows[j];
            let zj = &self.z[j * self.n + lo..j * self.n + hi];
            if k == 1 {
                // (The same operations, contiguous: vectorised.)
                for (yv, &zv) in y[lo..hi].iter_mut().zip(zj) {
                    *yv -= zv * s;
                }
                continue;
            }
            for (i, &zv) in (lo..hi).zip(zj) {
                y[i * k + m] -= zv * s;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The whole matrix typed densely: the sparse triplets plus each low-rank part, scaled
    /// (the tests' reference, independent of the factor and the Woodbury correction).
    fn dense(n: usize, t: &[(usize, usize, f64)], parts: &[(&LowRank, f64)]) -> DMatrix<f64> {
        let mut full = DMatrix::<f64>::zeros(n, n);
        for &(i, j, v) in t {
            full[(i, j)] += v;
        }
        for &(lr, scale) in parts {
            for tm in &lr.terms {
                for (&i, &ui) in tm.dofs.iter().zip(&tm.u) {
                    for (&j, &uj) in tm.dofs.iter().zip(&tm.u) {
                        full[(i, j)] += scale * tm.d * ui * uj;
                    }
                }
            }
        }
        full
    }

    /// A small SPD tridiagonal K̂_s plus a low-rank part: the corrected solve against the dense
    /// inverse of the whole matrix (nalgebra LU), one lane and interleaved.
    #[test]
    fn woodbury_solve_is_the_inverse_of_the_whole_matrix() {
        let n = 12;
        let mut t = Vec::new();
        for i in 0..n {
            t.push((i, i, 4.0 + i as f64 * 0.1));
            if i + 1 < n {
                t.push((i, i + 1, -1.0));
                t.push((i + 1, i, -1.0));
            }
        }
        let lr = LowRank {
            terms: vec![
                Term { dofs: vec![2, 3, 4, 5], u: vec![0.3, -0.7, 1.1, 0.2], d: 2.5 },
                Term { dofs: vec![3, 4, 5, 6, 7], u: vec![0.5, 0.5, -0.4, 0.9, 0.1], d: 0.0 },
                Term { dofs: vec![0, 11], u: vec![1.0, -2.0], d: 0.8 },
            ],
        };
        let a1 = 1.7;
        let full = dense(n, &t, &[(&lr, a1)]);
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin() + 0.1).collect();
        let exact = full.clone().lu().solve(&nalgebra::DVector::from_column_slice(&b)).unwrap();
        let mut f = EffectiveFactor::new(n, &t, &lr, a1, "test").unwrap();
        let mut x = b.clone();
        f.solve_in_place(&mut x);
        for i in 0..n {
            assert!((x[i] - exact[i]).abs() < 1e-12 * exact.amax(), "{i}: {} vs {}", x[i], exact[i]);
        }
        // Three lanes: lane 1 is b, the others other vectors; lane 1 equals the single solve bit for bit.
        let k = 3;
        let mut xs = vec![0.0; n * k];
        for i in 0..n {
            xs[i * k] = 1.0 + i as f64;
            xs[i * k + 1] = b[i];
            xs[i * k + 2] = -0.5;
        }
        f.solve_many_in_place(&mut xs, k);
        for i in 0..n {
            assert_eq!(xs[i * k + 1].to_bits(), x[i].to_bits());
        }
        // C_lr x against the dense sum.
        let mut y = vec![0.0; n];
        lr.mul_add_lanes(&b, 1, &mut y);
        for (i, yi) in y.iter().enumerate() {
            let mut e = 0.0;
            for tm in &lr.terms {
                let s: f64 = tm.dofs.iter().zip(&tm.u).map(|(&q, &u)| u * b[q]).sum();
                if let Some(p) = tm.dofs.iter().position(|&q| q == i) {
                    e += tm.d * s * tm.u[p];
                }
            }
            assert!((yi - e).abs() < 1e-14);
        }
    }

    /// `set_update` (a negative-definite rank-2 update, as a Schur complement is) against the
    /// dense inverse of the updated whole matrix; an empty update restores the plain solve.
    /// A truncated update on a 200-row chain whose update sits at its first rows: the
    /// correction touches only the rows where K̂⁻¹ u_j exceeds 1e-13 of its peak (fewer than
    /// half), and the solve is the dense inverse's of the updated matrix to 1e-12 of its peak,
    /// as the untruncated one is; right-hand sides far from the update, near it, and all over.
    #[test]
    fn a_truncated_update_solves_the_updated_matrix() {
        let n = 200;
        let mut t = Vec::new();
        for i in 0..n {
            t.push((i, i, 4.0 + (i % 5) as f64 * 0.1));
            if i + 1 < n {
                t.push((i, i + 1, -1.0));
                t.push((i + 1, i, -1.0));
            }
        }
        let up = LowRank {
            terms: vec![
                Term { dofs: vec![0, 1], u: vec![0.8, 0.6], d: -0.9 },
                Term { dofs: vec![0, 1], u: vec![-0.6, 0.8], d: -0.3 },
            ],
        };
        let full = dense(n, &t, &[(&up, 1.0)]);
        let lu = full.lu();
        let mut f = EffectiveFactor::new(n, &t, &LowRank::default(), 0.0, "test").unwrap();
        f.set_update(&up, "test").unwrap();
        f.truncate_update(1e-13);
        let rows = &f.update.as_ref().unwrap().rows;
        assert!(rows.iter().all(|&(lo, hi)| lo == 0 && hi > 10 && hi < n / 2), "{rows:?}");
        let far: Vec<f64> = (0..n).map(|i| if i > 150 { 1.0 } else { 0.0 }).collect();
        let near: Vec<f64> = (0..n).map(|i| if i < 5 { 1.0 } else { 0.0 }).collect();
        let all: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        for b in [far, near, all] {
            let exact = lu.solve(&nalgebra::DVector::from_column_slice(&b)).unwrap();
            let mut x = b.clone();
            f.solve_in_place(&mut x);
            for i in 0..n {
                assert!((x[i] - exact[i]).abs() < 1e-12 * exact.amax(), "{i}: {} vs {}", x[i], exact[i]);
            }
        }
    }

    #[test]
    fn an_update_solves_the_updated_matrix() {
        let n = 8;
        let mut t = Vec::new();
        for i in 0..n {
            t.push((i, i, 5.0 + i as f64 * 0.2));
            if i + 1 < n {
                t.push((i, i + 1, -1.0));
                t.push((i + 1, i, -1.0));
            }
        }
        let lr = LowRank { terms: vec![Term { dofs: vec![1, 2], u: vec![0.4, -0.6], d: 1.5 }] };
        let up = LowRank {
            terms: vec![
                Term { dofs: vec![6, 7], u: vec![0.8, 0.6], d: -0.9 },
                Term { dofs: vec![6, 7], u: vec![-0.6, 0.8], d: -0.3 },
            ],
        };
        let a1 = 0.7;
        let full = dense(n, &t, &[(&lr, a1), (&up, 1.0)]);
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.61).cos()).collect();
        let exact = full.lu().solve(&nalgebra::DVector::from_column_slice(&b)).unwrap();
        let mut f = EffectiveFactor::new(n, &t, &lr, a1, "test").unwrap();
        let mut plain = b.clone();
        f.solve_in_place(&mut plain);
        f.set_update(&up, "test").unwrap();
        let mut x = b.clone();
        f.solve_in_place(&mut x);
        for i in 0..n {
            assert!((x[i] - exact[i]).abs() < 1e-12 * exact.amax(), "{i}: {} vs {}", x[i], exact[i]);
        }
        f.set_update(&LowRank::default(), "test").unwrap();
        let mut y = b.clone();
        f.solve_in_place(&mut y);
        assert_eq!(y, plain);
    }
}
