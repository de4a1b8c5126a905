//! The window's step solve u* = K̂_w⁻¹ (M q₁ + C q₂ + the tail's coupling − B_p F_p) over the
//! window's rows, as a run of the full model alone steps it (stepper/lockstep.rs): the Newmark
//! right-hand side gathered inside the substitution (step_solve.rs), the tail's condensed
//! coupling (tail.rs, `condense`) and the prescribed axle loads given to it as loads, and the
//! unit-load column the front wheel reaches next as a further lane of the same walk; the
//! Woodbury corrections (modal damping, the tail's update) after it.
//!
//! The same bits as the two passes (gather, then the tail's terms and the loads added in their
//! order, then `EffectiveFactor::solve_in_place`): the walk subtracts a DOF's loads in the
//! order given after its gather, and a tail term v is given as the load −v (x − (−v) is x + v
//! exactly); a column as a lane is the column solved alone (step_solve.rs). Tested: a window
//! run both ways, every array bit for bit (`tests` below).
//!
//! The walk pays only with two chains to run side by side: faer's AMD orders a window as one
//! chain (16 × 30 m: 3 486 of 3 500 rows in one subtree), where the walk ran no faster than
//! the two passes (a scratch timing: 52.5 against 53.8 µs); so the window's factor is ordered
//! as two chains below a separator (two_chains.rs; its factor 19 600 entries against AMD's
//! 17 243). Measured in one process, the previous release's solve (AMD, two passes) and this
//! one alternately, best of three (`TTBI_BENCH_ONLY=window cargo bench --bench stepper`, fast
//! profile, load 1.3): the seed train at 80 km/h over 16 × 30 m 3.17 → 2.63 s (0.83×), over
//! 64 × 30 m 10.56 → 9.73 s (0.92×).
use super::{Shared, System, WindowRun};
use crate::error::Result;
use crate::fe::assembly::Csc;
use crate::fe::low_rank::{EffectiveFactor, LowRank};
use crate::fe::newmark::{Newmark, NewmarkRhs};
use crate::fe::step_solve::StepSolve;
use crate::fe::stepper::columns::LanesAhead;
use crate::fe::two_chains::two_chains;

/// The most rows the window's factor takes as the separator of its two chains (two_chains.rs:
/// the rail, sleeper and deck DOFs coupled across a cut, 7 on the seed's track).
const SEPARATOR_ROWS: usize = 32;

/// How a window's step is solved.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum WindowSolve {
    /// Its factor in two chains (two_chains.rs, AMD's order where it finds none) and the walk.
    #[default]
    Walk,
    /// The previous release's, a bench's baseline: AMD's order (one chain on a window), the
    /// right-hand side gathered, then faer's solve.
    TwoPasses,
}

/// The window's system on its restricted matrices k, m, c and low-rank part lr.
pub(super) fn build_system(nm: &Newmark, k: &Csc, m: &Csc, c: &Csc, lr: &LowRank, how: WindowSolve) -> Result<System> {
    let mut t = k.triplets();
    t.extend(m.triplets().into_iter().map(|(i, j, v)| (i, j, nm.a0 * v)));
    t.extend(c.triplets().into_iter().map(|(i, j, v)| (i, j, nm.a1 * v)));
    let walk = how == WindowSolve::Walk;
    let order = if walk { two_chains(k.n, t.iter().map(|&(i, j, _)| (i, j)), SEPARATOR_ROWS) } else { None };
    let what = "the moving window's effective matrix K + a0 M + a1 C";
    let fact = EffectiveFactor::ordered(k.n, &t, order.as_deref(), lr, nm.a1, what)?;
    let rhs = NewmarkRhs::new(m, c).with_low_rank(lr.clone());
    let walk = if walk { StepSolve::new(fact.sparse(), &rhs) } else { None };
    Ok(System { fact: Some(fact), rhs: Some(rhs), walk })
}

/// The window system's fused step solve and its lanes' scratch.
#[derive(Default)]
pub(super) struct FusedSolve {
    /// Built with the window's system (None when its sizes do not fit the walk's indices:
    /// the two passes then).
    pub(super) walk: Option<StepSolve>,
    /// No columns as lanes (the test's comparison: a column prefetched before a jump is the
    /// old window's, kept by `ColumnCache::rebase`, where the two passes compute it after).
    pub(super) no_lanes: bool,
    /// Columns computed ahead of the front wheel.
    ahead: LanesAhead,
}

impl FusedSolve {
    /// The walk of a window system, as `System` holds it.
    pub(super) fn new(walk: Option<StepSolve>) -> FusedSolve {
        FusedSolve { walk, ..FusedSolve::default() }
    }
}

impl WindowRun<'_> {
    /// This step's u* over the window, into rhs[lo..hi].
    pub(super) fn solve_step(&mut self, t: f64) {
        let (lo, hi) = (self.lo, self.hi);
        let FusedSolve { walk, no_lanes, ahead } = &mut self.fused;
        let Some(walk) = walk.as_mut() else {
            let rw = &mut self.rhs[lo..hi];
            self.shared.rhs_op.gather_predictors(&self.q, 1, rw);
            self.tail.condense(&self.q, |i, v| rw[i] += v);
            self.member.load(t, &mut self.rhs, 1, 0);
            self.shared.fact.solve_in_place(&mut self.rhs[lo..hi]);
            return;
        };
        walk.clear_loads();
        self.tail.condense(&self.q, |i, v| walk.load(i, -v));
        // (The train is inside the window: a load beyond it, were there one, is left out as
        // the two passes leave it out.)
        self.member.prescribed(t, |d, s| {
            if (lo..hi).contains(&d) {
                walk.load(d - lo, s)
            }
        });
        self.member.columns_ahead(&self.shared.cache, if *no_lanes { 0 } else { 1 }, &mut ahead.dofs);
        let Shared { fact, cache, .. } = &mut self.shared;
        ahead.solve(walk, fact, cache, &self.q, &mut self.rhs[lo..hi], lo);
    }
}

#[cfg(test)]
mod tests {
    use super::super::{plan, Plan, WindowMode, WindowRun};
    use super::WindowSolve;
    use crate::fe::model::Model;
    use crate::fe::recorder::History;
    use crate::spec::ModelSpec;

    /// The seed's first car at 100 m/s over 8 × 12 m decks (approach and departure 10 m),
    /// smooth, dt 2 ms, a section per deck: about 700 steps over small blocks, whose tail bases
    /// a debug build makes in seconds.
    fn line() -> Model {
        let path = format!("{}/benches/fixtures/seed_80.json", env!("CARGO_MANIFEST_DIR"));
        let mut s = ModelSpec::from_json(&std::fs::read_to_string(path).unwrap()).unwrap();
        s.vehicles.truncate(1);
        s.speed_mps = 100.0;
        s.solver.dt_s = 0.002;
        (s.solver.approach_m, s.solver.departure_m) = (10.0, 10.0);
        let mut deck = s.decks[0].clone();
        deck.length_m = 12.0;
        deck.supports[1].x_m = 12.0;
        s.decks = vec![deck; 8];
        s.output.sections_m = (0..8).map(|i| 6.0 + 12.0 * i as f64).collect();
        s.irregularity.x_m.clear();
        s.irregularity.r_m.clear();
        s.irregularity.slope.clear();
        Model::build(s).unwrap()
    }

    /// `walk`: the fused walk (else the two passes), `lanes`: with columns as its lanes.
    fn run(model: &Model, walk: bool, lanes: bool) -> crate::fe::stepper::RunOutput {
        let margins = WindowMode::Margins { ahead_m: 10.0, behind_m: 10.0 };
        let Plan::Window(b, ahead_m, behind_m) = plan(model, false, margins).unwrap() else {
            panic!("margins given: a window")
        };
        let mut w = WindowRun::new(model, b, ahead_m, behind_m, WindowSolve::Walk).unwrap();
        assert!(w.fused.walk.is_some());
        if !walk {
            w.fused.walk = None;
        }
        w.fused.no_lanes = !lanes;
        w.run(&mut |_, _| true).unwrap()
    }

    /// Each history's largest difference over its peak, and whether all are the same bits.
    fn compare(a: &mut crate::fe::stepper::RunOutput, (nb, hb): &(usize, Vec<History>)) -> (f64, bool) {
        let (na, ha) = a.records.take_histories();
        assert!(na == *nb && na > 500 && ha.len() == hb.len());
        let (mut worst, mut same) = (0.0f64, true);
        for ((name, _, x), (_, _, y)) in ha.iter().zip(hb) {
            assert_eq!(x.len(), y.len(), "{name}");
            let peak = x.iter().fold(0.0f64, |p, v| p.max(v.abs()));
            for (u, v) in x.iter().zip(y) {
                same &= u.to_bits() == v.to_bits();
                if peak > 0.0 {
                    worst = worst.max((u - v).abs() / peak);
                }
            }
        }
        (worst, same)
    }

    /// The fused walk against the two passes over a whole window run (jumps, factors reused,
    /// the tail coupled and dropped): every recorded history bit for bit. With the columns as
    /// lanes, some are prefetched before a jump (the old window's, kept across it where the
    /// two passes compute the new window's): within 1e-6 of each peak, the tolerance
    /// on summary peaks (measured 3.0e-10 here, 2.5e-8 on 10 × 30 m: the tail's pruning
    /// decisions follow the last bits, as for `ColumnCache::rebase`).
    #[test]
    fn the_window_step_in_one_walk_is_the_two_passes() {
        let model = line();
        let mut two = run(&model, false, false);
        let w = two.window.clone().unwrap();
        assert!(w.jumps > 5 && w.factors_reused > 0 && w.decks_continued > 0, "{w:?}");
        let two = two.records.take_histories();
        let (_, same) = compare(&mut run(&model, true, false), &two);
        assert!(same, "the walk without lanes is not the two passes bit for bit");
        let (worst, _) = compare(&mut run(&model, true, true), &two);
        eprintln!("with columns as lanes: {worst:e} of a peak");
        assert!(worst < 1e-6, "with columns as lanes: {worst:e} of a peak");
    }
}
