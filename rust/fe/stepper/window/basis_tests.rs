//! A tail block's basis (basis.rs) against answers typed here: without modes it is the static
//! condensation of the block onto its boundary (Guyan: T = [I; −K_II⁻¹ K_IB], K̃ = K_BB −
//! K_BI K_II⁻¹ K_IB); a mode's decay is that of the average-acceleration recurrence (its
//! eigenvalues' modulus in closed form); what is left out ages by its octaves. The chain of
//! masses is tail_tests.rs's (non-proportionally damped, consistent-mass terms).
use nalgebra::DMatrix;

use super::basis::{newmark_decay, LeftOut, Reduced};
use super::tail_tests::{chain, dense};
use crate::fe::low_rank::LowRank;
use crate::fe::newmark::Newmark;

#[test]
fn a_basis_without_modes_is_the_static_condensation_onto_the_boundary() {
    let n = 12;
    let (m, k, c) = chain(n);
    let bnd = vec![0usize, n - 1];
    let red = Reduced::new(&m, &k, &c, &LowRank::default(), &bnd, (false, &Newmark::new(1e-3, 0.25, 0.5))).unwrap();
    assert_eq!(red.size(), bnd.len(), "the boundary alone");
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
fn a_modes_decay_is_that_of_its_average_acceleration_recurrence() {
    // Average acceleration on a mode (ω, σ = ζω): the step's eigenvalues λ solve
    // (1 + σh + ω²h²/4) λ² − 2 (1 − ω²h²/4) λ + (1 − σh + ω²h²/4) = 0; a complex pair has
    // |λ|² = (1 − σh + ω²h²/4) / (1 + σh + ω²h²/4).
    let h = 1e-3;
    let nm = Newmark::new(h, 0.25, 0.5);
    for wh in [0.01, 0.1, 1.0, 10.0, 100.0, 1000.0] {
        let (w, sigma) = (wh / h, 0.02 * wh / h);
        let x = w * w * h * h / 4.0;
        let mod2 = (1.0 - sigma * h + x) / (1.0 + sigma * h + x);
        let exact = -0.5 * mod2.ln() / h;
        let got = newmark_decay(&nm, w, sigma);
        // ρ² is the 2 × 2 map's determinant, to rounding; −ln ρ / dt divides that by 1 − ρ
        // (2e-5 at ω h = 0.01, 8e-5 at 1000): 1e-9 of the rate.
        assert!((got - exact).abs() <= 1e-9 * exact, "ω h = {wh}: {got} against {exact}");
        if wh <= 0.01 {
            assert!((got - sigma).abs() <= 1e-4 * sigma, "a resolved mode decays at its own σ");
        }
        if wh >= 100.0 {
            assert!(
                got < 1e-3 * sigma,
                "a mode far above the step's resolution barely decays: {got} against σ = {sigma}"
            );
        }
    }
    // Undamped: no decay.
    assert!(newmark_decay(&nm, 100.0, 0.0) <= 1e-9);
}

#[test]
fn what_is_left_out_ages_octave_by_octave() {
    let mut left = LeftOut::new(2, 1.0);
    left.add(1.5, &[1e-4, 3e-5]); // octave 0: aged at 1 /s
    left.add(0.0, &[1e-5, 0.0]); // never aged
    left.age(1.0 + 2.0f64.ln());
    let t = left.total();
    assert!((t[0] - (5e-5 + 1e-5)).abs() <= 1e-15 && (t[1] - 1.5e-5).abs() <= 1e-15, "{t:?}");
}

#[test]
fn a_bases_modes_have_the_identity_mass_and_their_squared_frequencies_as_stiffness() {
    // The tail's step never forms the modes' share of M q₁ + C q₂ (tail/system.rs) when, among
    // the modes, M is I and K diagonal exactly: the basis sets them so from their rounding.
    let n = 30;
    let (m, k, c) = chain(n);
    let bnd = vec![0usize, 1, n - 2, n - 1];
    let red = Reduced::new(&m, &k, &c, &LowRank::default(), &bnd, (true, &Newmark::new(1e-3, 0.25, 0.5))).unwrap();
    let (nb, s) = (bnd.len(), red.size());
    assert_eq!(s, n, "every mode");
    // The interior's squared frequencies, from the eigenvalues of the non-symmetric M_II⁻¹ K_II.
    let (md, kd) = (dense(&m), dense(&k));
    let inner: Vec<usize> = (2..n - 2).collect();
    let sub = |a: &DMatrix<f64>| DMatrix::from_fn(inner.len(), inner.len(), |i, j| a[(inner[i], inner[j])]);
    let mut w2: Vec<f64> =
        (sub(&md).try_inverse().unwrap() * sub(&kd)).complex_eigenvalues().iter().map(|z| z.re).collect();
    w2.sort_by(f64::total_cmp);
    for i in nb..s {
        for j in nb..s {
            if i != j {
                assert_eq!((red.m[(i, j)], red.k[(i, j)]), (0.0, 0.0), "({i}, {j}) off the diagonal");
            }
        }
        assert_eq!(red.m[(i, i)], 1.0);
        let w = w2[i - nb];
        assert!(
            (red.k[(i, i)] - w).abs() <= 1e-9 * w2[w2.len() - 1],
            "ω² of mode {}: {} against {w}",
            i - nb,
            red.k[(i, i)]
        );
    }
}
