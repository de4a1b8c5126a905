//! The step solve's kernels on the seed case at 80 km/h (issue 33, rust/fe/step_solve.rs), all
//! timed in this process (best of 30 blocks of 200 calls each): the Newmark right-hand side
//! M q₁ + C q₂ alone, faer's solve alone (the floor of bench_floor.py), the two one after the
//! other (main's step), the fused step solve, and with one and two unit-load columns as further
//! lanes; then the fused kernel's substitution alone (M and C zero: a one-entry gather per row),
//! to show how much of the gain is the substitution's own speed. Each result is checked bit for
//! bit against the two-pass one. Then the FE cross-check passage of `ttbi assess` of the seed
//! (moving forces, the deck damped modally: C with a low-rank part; fixture assess_fe_80): the
//! two passes (gather with the low-rank term, faer's solve, the Woodbury correction) against the
//! fused walk and the correction, its rows in factor order and interleaved (substitution_order.rs).
//!
//!     cargo bench --profile fast --bench step_solve     # (cargo test --bench step_solve: a smoke run)
#[path = "common/timing.rs"]
mod timing;

use _core::fe::assembly::Csc;
use _core::fe::low_rank::EffectiveFactor;
use _core::fe::newmark::{NewmarkRhs, Predictors};
use _core::fe::sparse::Cholesky;
use _core::fe::step_solve::StepSolve;
use _core::fe::stepper::{effective_triplets, newmark_of};
use _core::{Model, ModelSpec};
use timing::best_in_blocks;

fn best_us(f: impl FnMut()) -> f64 {
    best_in_blocks(30, 200, f)
}

/// `best_us` in blocks of 10 calls (1-2 ms on the assessment's passage): on a shared machine the
/// best of 400 such blocks is one the scheduler did not interrupt.
fn best_short_us(f: impl FnMut()) -> f64 {
    best_in_blocks(400, 10, f)
}

fn load(name: &str) -> Model {
    let path = format!("{}/benches/fixtures/{name}.json", env!("CARGO_MANIFEST_DIR"));
    let json =
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}; run python benches/make_fixtures.py"));
    Model::build(ModelSpec::from_json(&json).unwrap()).unwrap()
}

fn main() {
    seed();
    modally_damped();
}

/// The assessment's moving-force passage: C has a low-rank part.
fn modally_damped() {
    let model = load("assess_fe_80");
    let n = model.n_dof();
    let nm = newmark_of(&model);
    let lr = model.infra.c_low_rank.clone();
    let op = NewmarkRhs::new(&model.infra.m, &model.infra.c).with_low_rank(lr.clone());
    let mut fact = EffectiveFactor::new(n, &effective_triplets(&model, &nm), &lr, nm.a1, "K̂").unwrap();
    let state = |f: f64| -> Vec<f64> { (0..n).map(|i| (i as f64 * f).sin() * 1e-3).collect() };
    let mut q = Predictors::default();
    q.set(&nm, &state(0.37), &state(0.17), &state(0.07));
    let (mut y, mut x) = (vec![0.0; n], vec![0.0; n]);
    let two = best_short_us(|| {
        op.gather_predictors(&q, 1, &mut y);
        fact.solve_in_place(&mut y);
    });
    let mut plain = StepSolve::new(fact.sparse(), &op).unwrap().in_factor_order();
    let in_order = best_short_us(|| {
        plain.solve(&q, &mut x);
        fact.correct(&mut x, 1);
    });
    assert!(x.iter().zip(&y).all(|(a, b)| a.to_bits() == b.to_bits()), "fused (factor order) = the two passes");
    let mut fused = StepSolve::new(fact.sparse(), &op).unwrap();
    let one = best_short_us(|| {
        fused.solve(&q, &mut x);
        fact.correct(&mut x, 1);
    });
    assert!(x.iter().zip(&y).all(|(a, b)| a.to_bits() == b.to_bits()), "fused (interleaved) = the two passes");
    println!(
        "assessment's FE passage (moving forces, modal damping of rank {}): {n} DOFs, {} entries of M and C, {} of L",
        lr.terms.len(),
        op.nnz(),
        fact.factor_nnz()
    );
    println!("gather, solve, correction   {two:7.2} us");
    println!("fused, factor order         {in_order:7.2} us  {:.2}x", in_order / two);
    println!("fused, interleaved          {one:7.2} us  {:.2}x", one / two);
}

fn seed() {
    let model = load("seed_80");
    let n = model.n_dof();
    let nm = newmark_of(&model);
    let op = NewmarkRhs::new(&model.infra.m, &model.infra.c);
    let mut chol = Cholesky::factor(n, &effective_triplets(&model, &nm), "K̂").unwrap();
    let mut fused = StepSolve::new(&chol, &op).expect("no low-rank part on the seed case");
    let state = |f: f64| -> Vec<f64> { (0..n).map(|i| (i as f64 * f).sin() * 1e-3).collect() };
    let mut q = Predictors::default();
    q.set(&nm, &state(0.37), &state(0.17), &state(0.07));
    let (mut y, mut x, mut cols) = (vec![0.0; n], vec![0.0; n], Vec::new());
    let gather = best_us(|| op.gather_predictors(&q, 1, &mut y));
    let solve = best_us(|| chol.solve_in_place(&mut y));
    let both = best_us(|| {
        op.gather_predictors(&q, 1, &mut y);
        chol.solve_in_place(&mut y);
    });
    let one = best_us(|| fused.solve(&q, &mut x));
    assert!(x.iter().zip(&y).all(|(a, b)| a.to_bits() == b.to_bits()), "fused = gather then solve");
    let mut plain = StepSolve::new(&chol, &op).unwrap().in_factor_order();
    let in_order = best_us(|| plain.solve(&q, &mut x));
    assert!(x.iter().zip(&y).all(|(a, b)| a.to_bits() == b.to_bits()), "fused in factor order = gather then solve");
    let (d1, d2) = (n / 3, n / 3 + 1);
    let plus1 = best_us(|| fused.solve_and_columns(&q, &mut x, &[d1], &mut cols));
    let plus2 = best_us(|| fused.solve_and_columns(&q, &mut x, &[d1, d2], &mut cols));
    let zero = Csc::from_triplets(n, &(0..n).map(|i| (i, i, 0.0)).collect::<Vec<_>>());
    let mut bare = StepSolve::new(&chol, &NewmarkRhs::new(&zero, &zero)).unwrap();
    let subst = best_us(|| bare.solve(&q, &mut x));
    println!("seed 80 km/h: {n} DOFs, {} entries of M and C, {} of L", op.nnz(), chol.factor_nnz());
    println!("gather M q1 + C q2          {gather:7.2} us");
    println!("faer solve (the floor)      {solve:7.2} us");
    println!("gather, then solve          {both:7.2} us  {:.2}x the floor", both / solve);
    println!("fused step solve            {one:7.2} us  {:.2}x", one / solve);
    println!("  its rows in factor order  {in_order:7.2} us  {:.2}x", in_order / solve);
    println!("  + 1 column as a lane      {plus1:7.2} us  {:.2}x", plus1 / solve);
    println!("  + 2 columns as lanes      {plus2:7.2} us  {:.2}x", plus2 / solve);
    println!("its substitution alone     {subst:7.2} us  {:.2}x", subst / solve);
}
