//! Newmark-β integration constants (displacement form), and the infrastructure's Newmark
//! right-hand side M q₁ + C q₂ for k runs at once.
use crate::fe::assembly::Csc;
use crate::fe::low_rank::LowRank;
use crate::fe::simd::multiversion;

#[derive(Debug, Clone, Copy)]
pub struct Newmark {
    pub dt: f64,
    pub beta: f64,
    pub gamma: f64,
    pub a0: f64,
    pub a1: f64,
    pub a2: f64,
    pub a3: f64,
    pub a4: f64,
    pub a5: f64,
}

impl Newmark {
    pub fn new(dt: f64, beta: f64, gamma: f64) -> Self {
        Newmark {
            dt,
            beta,
            gamma,
            a0: 1.0 / (beta * dt * dt),
            a1: gamma / (beta * dt),
            a2: 1.0 / (beta * dt),
            a3: 1.0 / (2.0 * beta) - 1.0,
            a4: gamma / beta - 1.0,
            a5: 0.5 * dt * (gamma / beta - 2.0),
        }
    }
    /// Effective-load vectors: q1 = a0 u + a2 v + a3 a (multiplies M), q2 = a1 u + a4 v + a5 a (C).
    #[inline(always)]
    pub fn predictors(&self, u: &[f64], v: &[f64], a: &[f64], q1: &mut [f64], q2: &mut [f64]) {
        let n = u.len();
        let (v, a, q1, q2) = (&v[..n], &a[..n], &mut q1[..n], &mut q2[..n]);
        for i in 0..n {
            q1[i] = self.a0 * u[i] + self.a2 * v[i] + self.a3 * a[i];
            q2[i] = self.a1 * u[i] + self.a4 * v[i] + self.a5 * a[i];
        }
    }
    /// New acceleration and velocity from the new displacement.
    #[inline]
    pub fn update(&self, u_new: &[f64], u: &mut [f64], v: &mut [f64], a: &mut [f64]) {
        for i in 0..u.len() {
            let a_new = self.a0 * (u_new[i] - u[i]) - self.a2 * v[i] - self.a3 * a[i];
            v[i] += self.dt * ((1.0 - self.gamma) * a[i] + self.gamma * a_new);
            a[i] = a_new;
            u[i] = u_new[i];
        }
    }
    /// `update`, and whether every new u, v, a is finite (checked in the same pass, so a
    /// non-finite state is caught on the step it appears at almost no cost). The stepper uses
    /// `NewmarkRhs::update_and_predict`, this fused with the next predictors; this is its reference.
    pub fn update_checked(&self, u_new: &[f64], u: &mut [f64], v: &mut [f64], a: &mut [f64]) -> bool {
        let n = u.len();
        assert!(u_new.len() == n && v.len() == n && a.len() == n);
        let mut ok = true;
        for i in 0..n {
            let a_new = self.a0 * (u_new[i] - u[i]) - self.a2 * v[i] - self.a3 * a[i];
            let v_new = v[i] + self.dt * ((1.0 - self.gamma) * a[i] + self.gamma * a_new);
            v[i] = v_new;
            a[i] = a_new;
            u[i] = u_new[i];
            // `&`, not `&&`: branch-free, so the loop stays vectorised.
            ok &= a_new.is_finite() & v_new.is_finite() & u_new[i].is_finite();
        }
        ok
    }
}

/// A Newmark state to update in place: displacement, velocity, acceleration (same length).
pub struct StateMut<'a> {
    pub u: &'a mut [f64],
    pub v: &'a mut [f64],
    pub a: &'a mut [f64],
}

multiversion! { fn update_predict_isa<>(nm: &Newmark, u_new: &[f64], st: StateMut<'_>, q1: &mut [f64], q2: &mut [f64], ok: &mut bool) => update_predict_kernel }
multiversion! { fn predictors_isa<>(nm: &Newmark, u: &[f64], v: &[f64], a: &[f64], q1: &mut [f64], q2: &mut [f64]) => predictors_kernel }
multiversion! { fn gather_isa<const W: usize>(rhs: &NewmarkRhs, q: &Predictors, k: usize, m0: usize, y: &mut [f64]) => gather_kernel }

/// `Newmark::update_checked` and `Newmark::predictors` of the new state, entry by entry
/// (the same expressions, so the same bits as the two passes).
#[inline(always)]
fn update_predict_kernel(nm: &Newmark, u_new: &[f64], st: StateMut<'_>, q1: &mut [f64], q2: &mut [f64], ok: &mut bool) {
    let StateMut { u, v, a } = st;
    let n = u.len();
    let (u_new, v, a, q1, q2) = (&u_new[..n], &mut v[..n], &mut a[..n], &mut q1[..n], &mut q2[..n]);
    let mut fin = true;
    for i in 0..n {
        let a_new = nm.a0 * (u_new[i] - u[i]) - nm.a2 * v[i] - nm.a3 * a[i];
        let v_new = v[i] + nm.dt * ((1.0 - nm.gamma) * a[i] + nm.gamma * a_new);
        let u_n = u_new[i];
        v[i] = v_new;
        a[i] = a_new;
        u[i] = u_n;
        q1[i] = nm.a0 * u_n + nm.a2 * v_new + nm.a3 * a_new;
        q2[i] = nm.a1 * u_n + nm.a4 * v_new + nm.a5 * a_new;
        // `&`, not `&&`: branch-free, so the loop stays vectorised.
        fin &= a_new.is_finite() & v_new.is_finite() & u_n.is_finite();
    }
    *ok = fin;
}
#[inline(always)]
fn predictors_kernel(nm: &Newmark, u: &[f64], v: &[f64], a: &[f64], q1: &mut [f64], q2: &mut [f64]) {
    nm.predictors(u, v, a, q1, q2)
}
#[inline(always)]
fn gather_kernel<const W: usize>(rhs: &NewmarkRhs, q: &Predictors, k: usize, m0: usize, y: &mut [f64]) {
    rhs.gather::<W>(q, k, m0, y)
}

/// The Newmark predictors q₁ = a0 u + a2 v + a3 a (multiplies M) and q₂ = a1 u + a4 v + a5 a
/// (multiplies C) of k interleaved runs: the state a step's right-hand side is gathered from.
/// Owned by the caller (the lockstep ensemble) and passed to `NewmarkRhs` explicitly.
#[derive(Debug, Clone, Default)]
pub struct Predictors {
    pub q1: Vec<f64>,
    pub q2: Vec<f64>,
}

impl Predictors {
    /// q1 and q2 of the state (u, v, a) (any length, all equal).
    pub fn set(&mut self, nm: &Newmark, u: &[f64], v: &[f64], a: &[f64]) {
        let nk = u.len();
        assert!(v.len() == nk && a.len() == nk, "Newmark predictors: u, v, a of one length");
        self.q1.resize(nk, 0.0);
        self.q2.resize(nk, 0.0);
        predictors_isa(crate::fe::simd::isa(), nm, u, v, a, &mut self.q1, &mut self.q2);
    }
}

/// `Newmark::update_checked` fused with `Predictors::set` of the new state into `q` (any
/// length; `NewmarkRhs::update_and_predict` checks it against its order). Whether every new
/// u, v, a is finite.
pub fn update_and_predict(nm: &Newmark, u_new: &[f64], st: StateMut<'_>, q: &mut Predictors) -> bool {
    let nk = st.u.len();
    assert!(u_new.len() == nk && st.v.len() == nk && st.a.len() == nk, "Newmark update: u, v, a of one length");
    q.q1.resize(nk, 0.0);
    q.q2.resize(nk, 0.0);
    let mut ok = true;
    update_predict_isa(crate::fe::simd::isa(), nm, u_new, st, &mut q.q1, &mut q.q2, &mut ok);
    ok
}

/// M and C by rows: (row_ptr, col_idx, M's values, C's values).
pub(crate) type Rows<'a> = (&'a [usize], &'a [usize], &'a [f64], &'a [f64]);

/// M and C on their shared sparsity pattern, stored by rows (both are symmetric), so that
/// y = M q₁ + C q₂ is one gather pass; for k runs with interleaved states (entry (i, m) at
/// i·k + m) the pattern is walked once for all of them. Each run's sum runs over the same
/// entries in the same order whatever k is, so its result does not depend on k.
#[derive(Debug, Clone)]
pub struct NewmarkRhs {
    pub n: usize,
    row_ptr: Vec<usize>,
    col_idx: Vec<usize>,
    m: Vec<f64>,
    c: Vec<f64>,
    /// C's low-rank part (modal damping), added to every run's C q₂ after the gather.
    low_rank: LowRank,
}

impl NewmarkRhs {
    /// With C's low-rank part (fe/low_rank.rs).
    pub fn with_low_rank(mut self, low_rank: LowRank) -> NewmarkRhs {
        self.low_rank = low_rank;
        self
    }

    pub fn new(m: &Csc, c: &Csc) -> NewmarkRhs {
        // The unchecked gathers rely on every column index being < n for both matrices.
        assert_eq!(m.n, c.n, "Newmark right-hand side: M and C must have the same order");
        // (row, col) order: a symmetric matrix's CSC by columns is its CSR by rows.
        let mut t: Vec<(usize, usize, f64, f64)> = m.triplets().into_iter().map(|(i, j, v)| (i, j, v, 0.0)).collect();
        t.extend(c.triplets().into_iter().map(|(i, j, v)| (i, j, 0.0, v)));
        t.sort_by_key(|a| (a.0, a.1));
        let n = m.n;
        let mut row_ptr = vec![0usize; n + 1];
        let (mut col_idx, mut mv, mut cv) = (Vec::new(), Vec::new(), Vec::new());
        let mut last = None;
        for (i, j, a, b) in t {
            if last == Some((i, j)) {
                *mv.last_mut().unwrap() += a;
                *cv.last_mut().unwrap() += b;
            } else {
                col_idx.push(j);
                mv.push(a);
                cv.push(b);
                row_ptr[i + 1] += 1;
                last = Some((i, j));
            }
        }
        for i in 0..n {
            row_ptr[i + 1] += row_ptr[i];
        }
        NewmarkRhs { n, row_ptr, col_idx, m: mv, c: cv, low_rank: LowRank::default() }
    }

    /// y = M q1 + C q2 with q1 = a0 u + a2 v + a3 a and q2 = a1 u + a4 v + a5 a, for the k runs
    /// interleaved in u, v, a and y (length n·k): `Predictors::set`, then `gather_predictors`.
    pub fn compute(&self, nm: &Newmark, u: &[f64], v: &[f64], a: &[f64], k: usize, y: &mut [f64]) {
        assert!(u.len() == self.n * k, "Newmark right-hand side: n × k");
        let mut q = Predictors::default();
        q.set(nm, u, v, a);
        self.gather_predictors(&q, k, y);
    }

    /// The Newmark update of k interleaved runs (`Newmark::update_checked`) fused with
    /// `Predictors::set` of the new state into `q`: one pass over the state instead of two.
    /// Returns whether every new u, v, a is finite.
    pub fn update_and_predict(&self, nm: &Newmark, u_new: &[f64], st: StateMut<'_>, q: &mut Predictors) -> bool {
        let nk = st.u.len();
        assert!(
            u_new.len() == nk && st.v.len() == nk && st.a.len() == nk && nk % self.n.max(1) == 0,
            "Newmark update: n × k"
        );
        update_and_predict(nm, u_new, st, q)
    }

    /// y = M q1 + C q2 from the predictors q of k interleaved runs.
    pub fn gather_predictors(&self, q: &Predictors, k: usize, y: &mut [f64]) {
        let n = self.n;
        assert!(q.q1.len() == n * k && q.q2.len() == n * k && y.len() == n * k, "Newmark right-hand side: n × k");
        if k == 1 {
            self.gather_one(q, y);
            self.low_rank.mul_add_lanes(&q.q2, 1, y);
            return;
        }
        let isa = crate::fe::simd::isa();
        let mut m0 = 0;
        while m0 < k {
            // Blocks of 16, 8, 4, 2, 1 runs: fixed-width accumulators the compiler keeps in registers.
            match k - m0 {
                r if r >= 16 => {
                    gather_isa::<16>(isa, self, q, k, m0, y);
                    m0 += 16;
                }
                r if r >= 8 => {
                    gather_isa::<8>(isa, self, q, k, m0, y);
                    m0 += 8;
                }
                r if r >= 4 => {
                    gather_isa::<4>(isa, self, q, k, m0, y);
                    m0 += 4;
                }
                r if r >= 2 => {
                    gather_isa::<2>(isa, self, q, k, m0, y);
                    m0 += 2;
                }
                _ => {
                    gather_isa::<1>(isa, self, q, k, m0, y);
                    m0 += 1;
                }
            }
        }
        self.low_rank.mul_add_lanes(&q.q2, k, y);
    }

    /// `gather` for a run alone (k = 1, the same sums), without the interleaving arithmetic.
    fn gather_one(&self, q: &Predictors, y: &mut [f64]) {
        let (q1, q2) = (&q.q1, &q.q2);
        assert!(q1.len() == self.n && q2.len() == self.n && y.len() == self.n, "Newmark right-hand side: n");
        // SAFETY: as in `gather` with k = 1: every column index is < n = q1.len() = q2.len() = y.len().
        unsafe {
            for i in 0..self.n {
                let (s, e) = (*self.row_ptr.get_unchecked(i), *self.row_ptr.get_unchecked(i + 1));
                let mut acc = 0.0;
                for p in s..e {
                    let j = *self.col_idx.get_unchecked(p);
                    acc +=
                        self.m.get_unchecked(p) * q1.get_unchecked(j) + self.c.get_unchecked(p) * q2.get_unchecked(j);
                }
                *y.get_unchecked_mut(i) = acc;
            }
        }
    }

    #[inline(always)]
    fn gather<const W: usize>(&self, q: &Predictors, k: usize, m0: usize, y: &mut [f64]) {
        let (q1, q2) = (&q.q1, &q.q2);
        assert!(
            m0 + W <= k && q1.len() == self.n * k && q2.len() == self.n * k && y.len() == self.n * k,
            "Newmark right-hand side: n × k"
        );
        // SAFETY: built in `new` from triplets of n × n matrices: row_ptr has n + 1
        // non-decreasing entries ending at col_idx.len() == m.len() == c.len(), every column
        // index is < n; q1, q2 and y have length n·k and m0 + W <= k (asserted above).
        // Unchecked loads halve the cost of this gather, the largest part of a step after the solve.
        unsafe {
            for i in 0..self.n {
                let (s, e) = (*self.row_ptr.get_unchecked(i), *self.row_ptr.get_unchecked(i + 1));
                let mut acc = [0.0f64; W];
                for p in s..e {
                    let base = *self.col_idx.get_unchecked(p) * k + m0;
                    let (mp, cp) = (*self.m.get_unchecked(p), *self.c.get_unchecked(p));
                    for (w, acc_w) in acc.iter_mut().enumerate() {
                        *acc_w += mp * q1.get_unchecked(base + w) + cp * q2.get_unchecked(base + w);
                    }
                }
                for (w, &acc_w) in acc.iter().enumerate() {
                    *y.get_unchecked_mut(i * k + m0 + w) = acc_w;
                }
            }
        }
    }

    pub fn nnz(&self) -> usize {
        self.col_idx.len()
    }

    /// M and C by rows (row_ptr, col_idx, M's values, C's values: the gather's order), and C's
    /// low-rank part (which the rows leave out).
    pub(crate) fn rows(&self) -> (Rows<'_>, &LowRank) {
        ((&self.row_ptr, &self.col_idx, &self.m, &self.c), &self.low_rank)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn average_acceleration_single_dof_matches_closed_form_recurrence() {
        // Undamped oscillator: trapezoidal rule has no amplitude decay and the known period
        // elongation: the discrete frequency satisfies tan(ω̃ dt / 2) = ω dt / 2.
        let (m, k) = (2.0f64, 800.0);
        let w = (k / m).sqrt();
        let dt = 0.01;
        let nm = Newmark::new(dt, 0.25, 0.5);
        let kh = k + nm.a0 * m;
        let (mut u, mut v, mut a) = ([1.0], [0.0], [-k / m]);
        let mut q1 = [0.0];
        let mut q2 = [0.0];
        let n = 1000;
        for _ in 0..n {
            nm.predictors(&u, &v, &a, &mut q1, &mut q2);
            let un = [m * q1[0] / kh];
            nm.update(&un, &mut u, &mut v, &mut a);
            let e = 0.5 * m * v[0] * v[0] + 0.5 * k * u[0] * u[0];
            assert!((e - 0.5 * k).abs() < 1e-10 * k);
        }
        let wd = 2.0 / dt * (w * dt / 2.0).atan();
        let expected = (wd * n as f64 * dt).cos();
        assert!((u[0] - expected).abs() < 1e-9);
    }

    #[test]
    fn right_hand_side_of_k_runs_is_each_runs_own() {
        // Against dense M q1 + C q2 typed per run (independent of the row-wise gather), and
        // bitwise the same for a run whatever k is.
        let n = 5;
        let mut tm = Vec::new();
        let mut tc = Vec::new();
        for i in 0..n {
            tm.push((i, i, 2.0 + i as f64));
            tc.push((i, i, 0.3));
            if i + 1 < n {
                tm.push((i, i + 1, 0.5));
                tm.push((i + 1, i, 0.5));
            }
            if i + 2 < n {
                tc.push((i, i + 2, -0.1));
                tc.push((i + 2, i, -0.1));
            }
        }
        let (m, c) = (Csc::from_triplets(n, &tm), Csc::from_triplets(n, &tc));
        let nm = Newmark::new(0.01, 0.25, 0.5);
        let op = NewmarkRhs::new(&m, &c);
        let state = |run: usize, i: usize| -> (f64, f64, f64) {
            let x = (run * n + i) as f64;
            (x.sin(), x.cos(), 0.1 * x)
        };
        let mut single = Vec::new();
        for run in 0..11 {
            let (u, v, a): (Vec<f64>, Vec<f64>, Vec<f64>) =
                (0..n).map(|i| state(run, i)).fold((vec![], vec![], vec![]), |mut s, x| {
                    s.0.push(x.0);
                    s.1.push(x.1);
                    s.2.push(x.2);
                    s
                });
            let mut y = vec![0.0; n];
            op.compute(&nm, &u, &v, &a, 1, &mut y);
            for (i, &yi) in y.iter().enumerate() {
                let mut r = 0.0;
                for j in 0..n {
                    let mij = tm.iter().filter(|t| t.0 == i && t.1 == j).map(|t| t.2).sum::<f64>();
                    let cij = tc.iter().filter(|t| t.0 == i && t.1 == j).map(|t| t.2).sum::<f64>();
                    r += mij * (nm.a0 * u[j] + nm.a2 * v[j] + nm.a3 * a[j])
                        + cij * (nm.a1 * u[j] + nm.a4 * v[j] + nm.a5 * a[j]);
                }
                assert!((yi - r).abs() < 1e-12 * r.abs().max(1.0));
            }
            single.push(y);
        }
        for k in [2usize, 3, 11] {
            let (mut u, mut v, mut a) = (vec![0.0; n * k], vec![0.0; n * k], vec![0.0; n * k]);
            for run in 0..k {
                for i in 0..n {
                    let s = state(run, i);
                    u[i * k + run] = s.0;
                    v[i * k + run] = s.1;
                    a[i * k + run] = s.2;
                }
            }
            let mut y = vec![0.0; n * k];
            op.compute(&nm, &u, &v, &a, k, &mut y);
            for run in 0..k {
                for i in 0..n {
                    assert_eq!(y[i * k + run].to_bits(), single[run][i].to_bits());
                }
            }
            // The fused update + predictors equals the update followed by the predictors, bit for bit.
            let u_new: Vec<f64> = (0..n * k).map(|p| u[p] + 1e-3 * (p as f64).sin()).collect();
            let (mut u2, mut v2, mut a2) = (u.clone(), v.clone(), a.clone());
            assert!(nm.update_checked(&u_new, &mut u2, &mut v2, &mut a2));
            let (mut q1, mut q2) = (vec![0.0; n * k], vec![0.0; n * k]);
            nm.predictors(&u2, &v2, &a2, &mut q1, &mut q2);
            let (mut u3, mut v3, mut a3) = (u.clone(), v.clone(), a.clone());
            let mut p = Predictors::default();
            assert!(op.update_and_predict(&nm, &u_new, StateMut { u: &mut u3, v: &mut v3, a: &mut a3 }, &mut p));
            let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert!(bits(&u2) == bits(&u3) && bits(&v2) == bits(&v3) && bits(&a2) == bits(&a3));
            assert!(bits(&q1) == bits(&p.q1) && bits(&q2) == bits(&p.q2));
            let mut bad = u_new.clone();
            bad[n * k / 2] = f64::NAN;
            let st = StateMut { u: &mut u3, v: &mut v3, a: &mut a3 };
            assert!(!op.update_and_predict(&nm, &bad, st, &mut p), "a non-finite new state is reported");
        }
    }
}
