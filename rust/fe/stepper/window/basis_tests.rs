//! A tail block's basis (basis.rs) against answers typed here: without modes it is the static
//! condensation of the block onto its boundary (Guyan: T = [I; −K_II⁻¹ K_IB], K̃ = K_BB −
//! K_BI K_II⁻¹ K_IB), and its `decay` bounds the free vibration of its modes (the boundary
//! held): their energy falls at least as exp(−2 decay t), up to the ripple of a period, from
//! the matrix exponential of the reduced first-order system. The chain is non-proportionally
//! damped (dampers of two sizes alternating, consistent-mass terms).
use nalgebra::DMatrix;

use super::basis::{LeftOut, Reduced};
use crate::fe::assembly::Csc;
use crate::fe::low_rank::LowRank;

fn chain(n: usize) -> (Csc, Csc, Csc) {
    let (mut tm, mut tk, mut tc) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..n {
        tm.push((i, i, 2.0 + 0.1 * (i % 4) as f64));
        tk.push((i, i, 1.0e3 * (1.0 + (i % 3) as f64)));
        tc.push((i, i, 0.3 + 2.0 * (i % 2) as f64));
        if i + 1 < n {
            for (t, v, off) in [(&mut tm, 0.3, 0.3), (&mut tk, 6.0e3, -6.0e3), (&mut tc, 0.5, -0.5)] {
                t.extend([(i, i, v), (i + 1, i + 1, v), (i, i + 1, off), (i + 1, i, off)]);
            }
        }
    }
    (Csc::from_triplets(n, &tm), Csc::from_triplets(n, &tk), Csc::from_triplets(n, &tc))
}

fn dense(c: &Csc) -> DMatrix<f64> {
    let mut a = DMatrix::zeros(c.n, c.n);
    for (i, j, v) in c.triplets() {
        a[(i, j)] += v;
    }
    a
}

#[test]
fn a_basis_without_modes_is_the_static_condensation_onto_the_boundary() {
    let n = 12;
    let (m, k, c) = chain(n);
    let bnd = vec![0usize, n - 1];
    let red = Reduced::new(&m, &k, &c, &LowRank::default(), &bnd, false).unwrap();
    assert_eq!(red.size(), bnd.len(), "the boundary alone");
    assert_eq!(red.decay, 0.0, "no mode: nothing decays");
    let kd = dense(&k);
    let inner: Vec<usize> = (1..n - 1).collect();
    let k_ii = DMatrix::from_fn(inner.len(), inner.len(), |i, j| kd[(inner[i], inner[j])]);
    let k_ib = DMatrix::from_fn(inner.len(), 2, |i, j| kd[(inner[i], bnd[j])]);
    let psi = -k_ii.try_inverse().unwrap() * &k_ib;
    for (a, &ia) in inner.iter().enumerate() {
        for j in 0..2 {
            assert!((red.t[(ia, j)] - psi[(a, j)]).abs() <= 1e-12 * psi.amax(), "T = [I; Psi]");
        }
    }
    let k_bb = DMatrix::from_fn(2, 2, |i, j| kd[(bnd[i], bnd[j])]);
    let guyan = &k_bb + k_ib.transpose() * &psi;
    assert!((&red.k - &guyan).amax() <= 1e-10 * k_bb.amax(), "{} against {}", red.k, guyan);
}

#[test]
fn the_decay_rate_bounds_the_free_vibration_of_the_modes() {
    let n = 16;
    let (m, k, c) = chain(n);
    let bnd = vec![0usize, n - 1];
    let red = Reduced::new(&m, &k, &c, &LowRank::default(), &bnd, true).unwrap();
    let (nb, r) = (bnd.len(), red.size() - bnd.len());
    assert!(red.decay > 0.0);
    // The modes' first-order system (M̃ = I among them): ẋ = A x, x = [η; η̇].
    let kk = red.k.view((nb, nb), (r, r)).into_owned();
    let cc = red.c.view((nb, nb), (r, r)).into_owned();
    let mut a = DMatrix::zeros(2 * r, 2 * r);
    a.view_mut((0, r), (r, r)).fill_with_identity();
    a.view_mut((r, 0), (r, r)).copy_from(&(-&kk));
    a.view_mut((r, r), (r, r)).copy_from(&(-&cc));
    let energy = |x: &nalgebra::DVector<f64>| {
        let (q, qd) = (x.rows(0, r).into_owned(), x.rows(r, r).into_owned());
        0.5 * (qd.dot(&qd) + q.dot(&(&kk * &q)))
    };
    // The mode that decays slowest, and all modes at once, each from rest displaced.
    let least = (0..r).min_by(|&i, &j| cc[(i, i)].total_cmp(&cc[(j, j)])).unwrap();
    for start in [Some(least), None] {
        let mut x0 = nalgebra::DVector::zeros(2 * r);
        for i in 0..r {
            if start.is_none_or(|s| s == i) {
                x0[i] = 1.0 / kk[(i, i)].sqrt();
            }
        }
        let e0 = energy(&x0);
        let mut worst = 0.0f64;
        for step in 1..=40 {
            let t = step as f64 * 0.25 / red.decay;
            let x = (&a * t).exp() * &x0;
            let ratio = energy(&x) / (e0 * (-2.0 * red.decay * t).exp());
            worst = worst.max(ratio);
        }
        // Energy falls as exp(−2 λ_min/2 · 2 t) on average; within a period it ripples (the
        // kinetic share goes from 0 to 1): a factor 2 at most over a pure mode.
        assert!(worst <= 2.0, "{start:?}: E(t) over E(0) exp(-2 decay t) reached {worst}");
        assert!(worst > 0.0);
    }
    // What is left out ages at that rate.
    let mut left = LeftOut::new(2, red.decay, 1.0);
    left.add(&[1e-4, 3e-5]);
    left.age(1.0 + 2.0f64.ln() / red.decay);
    assert!((left.total()[0] - 5e-5).abs() <= 1e-15 && (left.total()[1] - 1.5e-5).abs() <= 1e-15);
}
