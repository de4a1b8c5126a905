//! The coupled reduced tail (tail.rs) against the same Newmark recurrence written out densely
//! over the whole system (typed here): a chain of 30 DOFs (masses coupled by springs, dampers
//! and consistent-mass terms, damping not proportional) cut into two tail blocks and a window.
//! With every mode of the blocks kept, window + tail is one linear recurrence in another basis,
//! stepped by block elimination (the tail condensed onto the window's rows coupled to it, the
//! window's factor updated by that Schur complement): equal to rounding.
use nalgebra::{DMatrix, DVector};

use super::basis::{ProbeView, Reduced};
use super::blocks::restrict;
use super::tail::Tail;
use crate::fe::assembly::Csc;
use crate::fe::low_rank::{EffectiveFactor, LowRank};
use crate::fe::newmark::{Newmark, NewmarkRhs, Predictors, StateMut};
use std::rc::Rc;

/// A chain of n masses (M, K, C), non-proportionally damped (also read by basis_tests.rs).
pub(super) fn chain(n: usize) -> (Csc, Csc, Csc) {
    let (mut tm, mut tk, mut tc) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..n {
        tm.push((i, i, 2.0 + 0.1 * (i % 4) as f64));
        tk.push((i, i, 1.0e3 * (1.0 + (i % 3) as f64)));
        tc.push((i, i, 0.3 + 0.2 * (i % 2) as f64));
        if i + 1 < n {
            // A consistent-mass term (positive off-diagonal), a spring and a damper between i and i + 1.
            for (t, v, off) in [(&mut tm, 0.3, 0.3), (&mut tk, 6.0e3, -6.0e3), (&mut tc, 0.5, -0.5)] {
                t.extend([(i, i, v), (i + 1, i + 1, v), (i, i + 1, off), (i + 1, i, off)]);
            }
        }
    }
    (Csc::from_triplets(n, &tm), Csc::from_triplets(n, &tk), Csc::from_triplets(n, &tc))
}

pub(super) fn dense(c: &Csc) -> DMatrix<f64> {
    let mut a = DMatrix::zeros(c.n, c.n);
    for (i, j, v) in c.triplets() {
        a[(i, j)] += v;
    }
    a
}

#[test]
fn every_mode_kept_the_tail_and_window_step_as_the_whole_system() {
    let n = 30;
    let (m, k, c) = chain(n);
    let nm = Newmark::new(2e-3, 0.25, 0.5);
    let (lo, hi) = (20, 30);
    let u0: Vec<f64> = (0..n).map(|i| 1e-3 * ((i as f64) * 0.7).sin()).collect();
    let v0: Vec<f64> = (0..n).map(|i| 1e-2 * ((i as f64) * 1.3).cos()).collect();
    // Reference: the whole system, dense.
    let (md, kd, cd) = (dense(&m), dense(&k), dense(&c));
    let kh_inv = (&kd + &md * nm.a0 + &cd * nm.a1).try_inverse().unwrap();
    let (mut u, mut v) = (DVector::from_vec(u0.clone()), DVector::from_vec(v0.clone()));
    let mut a = md.clone().lu().solve(&(-(&cd * &v) - &kd * &u)).unwrap();

    // Window + tail: blocks 0..10 and 10..20 in the tail (every DOF a probe, tiny scales: every
    // mode kept), 20..30 the window.
    let (mut ug, mut vg, mut ag) = (u0.clone(), v0.clone(), a.iter().copied().collect::<Vec<f64>>());
    let mut tail = Tail::default();
    for (s, e, bnd) in [(0usize, 10usize, vec![9usize]), (10, 20, vec![0, 9])] {
        let (kb, mb, cb) = (restrict(&k, s, e), restrict(&m, s, e), restrict(&c, s, e));
        let red = Rc::new(Reduced::new(&mb, &kb, &cb, &LowRank::default(), &bnd, (true, &nm)).unwrap());
        let views: Vec<ProbeView> = (0..e - s)
            .map(|i| ProbeView { terms: vec![(i, 1.0)], moving: true, scale: [1e-300; 3], headroom: [0.0; 2] })
            .collect();
        let state = [&ug[s..e], &vg[s..e], &ag[s..e]];
        let (modes, _) = tail.join((s, s), red, state, ((s..e).collect(), views), 0.0, 0.0);
        assert_eq!(modes, e - s - bnd.len(), "every fixed-interface mode kept");
    }
    let update = tail.rebuild([&k, &m, &c], &nm, lo, hi, [&ug, &vg, &ag]).unwrap();
    assert!(!update.is_empty());
    let (kw, mw, cw) = (restrict(&k, lo, hi), restrict(&m, lo, hi), restrict(&c, lo, hi));
    let mut t = kw.triplets();
    t.extend(mw.triplets().into_iter().map(|(i, j, x)| (i, j, nm.a0 * x)));
    t.extend(cw.triplets().into_iter().map(|(i, j, x)| (i, j, nm.a1 * x)));
    let mut fact = EffectiveFactor::new(hi - lo, &t, &LowRank::default(), nm.a1, "test").unwrap();
    fact.set_update(&update, "test").unwrap();
    let op = NewmarkRhs::new(&mw, &cw);
    let mut q = Predictors::default();
    q.set(&nm, &ug[lo..hi], &vg[lo..hi], &ag[lo..hi]);
    let mut rhs = vec![0.0; hi - lo];
    let (mut worst_u, mut worst_a, mut peak_u, mut peak_a) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for _ in 0..2000 {
        let q1 = &u * nm.a0 + &v * nm.a2 + &a * nm.a3;
        let q2 = &u * nm.a1 + &v * nm.a4 + &a * nm.a5;
        let un = &kh_inv * (&md * q1 + &cd * q2);
        let an = (&un - &u) * nm.a0 - &v * nm.a2 - &a * nm.a3;
        v += (&a * (1.0 - nm.gamma) + &an * nm.gamma) * nm.dt;
        (u, a) = (un, an);

        op.gather_predictors(&q, 1, &mut rhs);
        tail.condense(&q, |i, v| rhs[i] += v);
        fact.solve_in_place(&mut rhs);
        assert!(tail.advance(&nm, &rhs, &mut ug, &mut vg, &mut ag));
        let st = StateMut { u: &mut ug[lo..hi], v: &mut vg[lo..hi], a: &mut ag[lo..hi] };
        assert!(op.update_and_predict(&nm, &rhs, st, &mut q));
        for i in 0..n {
            worst_u = worst_u.max((ug[i] - u[i]).abs());
            worst_a = worst_a.max((ag[i] - a[i]).abs());
            peak_u = peak_u.max(u[i].abs());
            peak_a = peak_a.max(a[i].abs());
        }
    }
    // One linear recurrence in two bases: equal to rounding over 2 000 steps.
    assert!(
        worst_u <= 1e-9 * peak_u && worst_a <= 1e-9 * peak_a,
        "{worst_u:e} of {peak_u:e}, {worst_a:e} of {peak_a:e}"
    );
}

/// The tail's block system (tail/system.rs) against the whole matrices typed densely: three
/// blocks (their boundary first) coupled by entries between boundary coordinates, block 1 with
/// M = I and K diagonal among its modes (as a basis's are: basis.rs; its modes' share of the
/// right-hand side never formed), the others dense; the step's solve Â⁻¹ (M q₁ + C q₂ + f) and
/// the plain solve Â⁻¹ f against nalgebra's LU of Â = K + a0 M + a1 C.
#[test]
fn the_tail_system_is_the_whole_matrices_block_by_block() {
    use std::rc::Rc;

    use super::tail::system::{BlockMats, BlockStep, Coupling, TailSystem};
    let sizes = [(7usize, 2usize), (9, 3), (6, 2)];
    let n: usize = sizes.iter().map(|s| s.0).sum();
    let x = |i: usize, j: usize, w: usize| (((i * 31 + j * 17 + w * 7) % 23) as f64 / 23.0 - 0.5) * 0.2;
    // Symmetric, diagonally dominant blocks: entry (i, j) of matrix w (0 K, 1 M, 2 C).
    let blk = |o: usize, i: usize, j: usize, w: usize| {
        let (a, b) = (o + i.min(j), o + i.max(j));
        if w < 2 && o == 7 && i >= 3 && j >= 3 {
            if i == j {
                [50.0 + i as f64, 1.0][w]
            } else {
                0.0
            }
        } else if i == j {
            [50.0, 3.0, 1.5][w] + x(a, b, w)
        } else {
            x(a, b, w)
        }
    };
    let mut offs = Vec::new();
    let mut o = 0;
    for &(s, _) in &sizes {
        offs.push(o);
        o += s;
    }
    // Couplings: block 0's boundary coordinate 1 with block 1's 0 and 2; block 1's 1 with block 2's 0.
    let mut coup: Vec<Coupling> = Vec::new();
    for (r, c, v) in [(1usize, 7usize, -0.3), (1, 9, 0.2), (8, 16, -0.25)] {
        coup.push((r, c, v, 0.1 * v, 0.05 * v));
        coup.push((c, r, v, 0.1 * v, 0.05 * v));
    }
    let (a0, a1) = (10.0, 2.0);
    let mut full = [DMatrix::<f64>::zeros(n, n), DMatrix::zeros(n, n), DMatrix::zeros(n, n)];
    for (b, &(s, _)) in sizes.iter().enumerate() {
        for i in 0..s {
            for j in 0..s {
                for (w, f) in full.iter_mut().enumerate() {
                    f[(offs[b] + i, offs[b] + j)] = blk(offs[b], i, j, w);
                }
            }
        }
    }
    for &(r, c, k, m, cc) in &coup {
        full[0][(r, c)] += k;
        full[1][(r, c)] += m;
        full[2][(r, c)] += cc;
    }
    let dense: Vec<[DMatrix<f64>; 3]> = sizes
        .iter()
        .zip(&offs)
        .map(|(&(s, _), &o)| [0, 1, 2].map(|w| DMatrix::from_fn(s, s, |i, j| blk(o, i, j, w))))
        .collect();
    let keeps: Vec<Vec<usize>> = sizes.iter().map(|&(s, _)| (0..s).collect()).collect();
    let steps: Vec<(usize, Rc<BlockStep>)> = sizes
        .iter()
        .zip(&offs)
        .zip(dense.iter().zip(&keeps))
        .map(|((&(_, nb), &off), (d, keep))| {
            let mats = BlockMats { nb, keep, kmc: [&d[0], &d[1], &d[2]] };
            (off, Rc::new(BlockStep::new(&mats, a0, a1).unwrap()))
        })
        .collect();
    let mut sys = TailSystem::new(n, steps, &coup, a0, a1).unwrap();
    let q1: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
    let q2: Vec<f64> = (0..n).map(|i| (i as f64 * 0.71).cos()).collect();
    let f: Vec<f64> = (0..n).map(|i| (i as f64 * 1.3).sin() * 0.5).collect();
    let kh = &full[0] + &full[1] * a0 + &full[2] * a1;
    let lu = kh.lu();
    let rhs = &full[1] * DVector::from_column_slice(&q1)
        + &full[2] * DVector::from_column_slice(&q2)
        + DVector::from_column_slice(&f);
    let sol = lu.solve(&rhs).unwrap();
    let mut y = f.clone();
    sys.gather_solve(&q1, &q2, &mut y);
    // Static condensation and an explicit inverse per block against one LU: rounding (Â's
    // condition ~10 here).
    for i in 0..n {
        assert!((y[i] - sol[i]).abs() <= 1e-13 * sol.amax(), "step's solve at {i}: {} vs {}", y[i], sol[i]);
    }
    let sol = lu.solve(&DVector::from_column_slice(&f)).unwrap();
    let mut y = f.clone();
    sys.solve(&mut y);
    for i in 0..n {
        assert!((y[i] - sol[i]).abs() <= 1e-13 * sol.amax(), "solve at {i}: {} vs {}", y[i], sol[i]);
    }
}

/// A block's condensed step without some of its modes (`BlockStep::without`, the Schur
/// complement of H) against the step made anew from the rows and columns kept: both the diagonal
/// form (M = I, K diagonal among the modes) and the dense one, one block alone.
#[test]
fn a_block_without_modes_left_out_is_the_block_made_anew() {
    use std::rc::Rc;

    use super::tail::system::{BlockMats, BlockStep, TailSystem};
    let (s, nb) = (12usize, 3usize);
    let x = |i: usize, j: usize, w: usize| (((i * 13 + j * 29 + w * 5) % 19) as f64 / 19.0 - 0.5) * 0.3;
    for diagonal in [true, false] {
        let e = |i: usize, j: usize, w: usize| {
            let (a, b) = (i.min(j), i.max(j));
            if diagonal && w < 2 && i >= nb && j >= nb {
                if i == j {
                    [40.0 + 7.0 * i as f64, 1.0][w]
                } else {
                    0.0
                }
            } else if i == j {
                [60.0, 3.0, 2.0][w] + x(a, b, w)
            } else {
                x(a, b, w)
            }
        };
        let d: [DMatrix<f64>; 3] = [0, 1, 2].map(|w| DMatrix::from_fn(s, s, |i, j| e(i, j, w)));
        let (a0, a1) = (8.0, 3.0);
        let all: Vec<usize> = (0..s).collect();
        let full = BlockStep::new(&BlockMats { nb, keep: &all, kmc: [&d[0], &d[1], &d[2]] }, a0, a1).unwrap();
        let out = [1usize, 4, 5, 8]; // among the modes
        let keep: Vec<usize> = (0..s).filter(|&c| c < nb || !out.contains(&(c - nb))).collect();
        let anew = BlockStep::new(&BlockMats { nb, keep: &keep, kmc: [&d[0], &d[1], &d[2]] }, a0, a1).unwrap();
        let down = full.without(&out).unwrap();
        let n = keep.len();
        let q1: Vec<f64> = (0..n).map(|i| (i as f64 * 0.61).sin()).collect();
        let q2: Vec<f64> = (0..n).map(|i| (i as f64 * 0.23).cos()).collect();
        let f: Vec<f64> = (0..n).map(|i| 0.3 * (i as f64 * 1.7).cos()).collect();
        let solve = |b: BlockStep| {
            let mut sys = TailSystem::new(n, vec![(0, Rc::new(b))], &[], a0, a1).unwrap();
            let mut y = f.clone();
            sys.gather_solve(&q1, &q2, &mut y);
            y
        };
        // A block made for another step is refused, not stepped with the wrong a1.
        let other = BlockStep::new(&BlockMats { nb, keep: &keep, kmc: [&d[0], &d[1], &d[2]] }, a0, 2.0 * a1).unwrap();
        assert!(TailSystem::new(n, vec![(0, Rc::new(other))], &[], a0, a1).is_err());
        let (ya, yd) = (solve(anew), solve(down));
        let amax = ya.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        // A Schur complement of an inverse against a new inverse (Â's condition ~50): rounding.
        for i in 0..n {
            assert!((ya[i] - yd[i]).abs() <= 1e-13 * amax, "diagonal {diagonal}, at {i}: {} vs {}", yd[i], ya[i]);
        }
    }
}

/// The tail's mass solve (`mass_solve`: the boundary's Schur complement where M is I among the
/// modes) against nalgebra's LU of the same rows and columns.
#[test]
fn the_tail_mass_solve_is_the_dense_solve() {
    let (s, nb) = (9usize, 3usize);
    let m = DMatrix::from_fn(s, s, |i, j| {
        if i >= nb && j >= nb {
            (i == j) as u8 as f64
        } else if i == j {
            4.0 + i as f64
        } else {
            0.1 * (((i * 7 + j * 7) % 5) as f64 - 2.0)
        }
    });
    let idx: Vec<usize> = vec![0, 1, 2, 3, 5, 6, 8];
    let r = DVector::from_fn(idx.len(), |i, _| (i as f64 * 0.9).sin());
    let got = super::tail::mass_solve(&m, &idx, nb, r.clone()).unwrap();
    let sub = DMatrix::from_fn(idx.len(), idx.len(), |i, j| m[(idx[i], idx[j])]);
    let exact = sub.lu().solve(&r).unwrap();
    assert!((&got - &exact).amax() <= 1e-14 * exact.amax(), "{got} against {exact}");
}
