//! The moving window (issue 33): one run over a long line at a cost per step that does not
//! grow with its length. The model (layout, matrices) is built once for the whole line; the
//! time loop solves only the window, whole blocks (blocks.rs: a deck with the track on it, or
//! the track before the first deck or after the last) from `behind_m` behind the rear axle to
//! `ahead_m` ahead of the front one, rounded out to block ends. Ahead of the window the line is
//! at rest (held at zero; a block enters the window from rest). Behind it, a block leaves on a
//! purely geometric rule (once `behind_m` behind the rear axle) into the coupled reduced tail
//! (tail.rs: Craig–Bampton, stepped with the window in the same Newmark step), recorded and
//! with its peaks counted, and is dropped at the tail's far end once quiet (rear.rs). The
//! window jumps by whole blocks; its matrices are compared by value after each jump and a
//! factor is reused when they are the same (identical spans): one factorization of the window
//! for a line of identical spans (the tail's coupling is a rank-p update of it).
//!
//! What is left out, and stated in the result: the line's motion ahead of the window (it
//! starts from the static deflection at t = 0 there and is zero after), the modes of a block's
//! interior of least reach (`basis::TAIL_MODE_TOL`) when it joins the tail and later, and the blocks dropped
//! at the tail's far end.
mod basis;
#[cfg(test)]
mod basis_tests;
mod blocks;
mod many;
mod rear;
mod solve;
mod still;
mod streamed;
mod tail;
#[cfg(test)]
mod tail_tests;

pub use many::run_many_with_window;
pub use streamed::run_with_window_streamed;

use std::time::Instant;

use std::rc::Rc;

use basis::Reduced;
use blocks::{restrict, restrict_low_rank, Blocks, Cache, Signature};
pub use solve::WindowSolve;
use solve::{build_system, FusedSolve};
use tail::Tail;

use super::columns::ColumnCache;
use super::flexibility::Flexibility;
use super::member::{InfraContact, LaneRef, Member};
use super::{newmark_of, Progress, RunOutput, Shared};
use crate::error::{Result, TtbiError};
use crate::fe::assembly::Csc;
use crate::fe::correction::{Correction, Window};
use crate::fe::low_rank::{EffectiveFactor, LowRank};
use crate::fe::model::Model;
use crate::fe::newmark::{Newmark, NewmarkRhs, Predictors, StateMut};
use crate::fe::recorder::StateView;
use crate::fe::step_solve::StepSolve;

/// Default margin ahead (m): the window's front block starts at least this far beyond the far
/// end of the deck the front axle is on (beyond the front axle on the track before the first
/// deck), so the front cut lies a whole block further: 60 to 90 m ahead of the front axle on
/// 30 m spans. Measured on 8 × 30 m (issue 33): a deck 30 m ahead of the front axle carries
/// 2.5e-6 of its peak deflection, 60 m ahead 3.5e-9; from the deck's end, so that a continuous
/// unit near the train is inside whole (a 3-span unit cut at its far end while the train came
/// onto it put 9e-6 into its acceleration peaks; cut a block further, 2e-7).
pub const DEFAULT_AHEAD_M: f64 = 30.0;
/// Default margin behind the rear axle (m) to the window's rear cut: a block leaves the window
/// into the coupled reduced tail (tail.rs) once it ends this far behind the rear axle.
pub const DEFAULT_BEHIND_M: f64 = 30.0;
/// Window systems (factor, right-hand side and the values they are compared by) kept for
/// reuse, the least recently used dropped beyond.
const SYSTEMS_KEPT: usize = 2;
/// Block bases of the tail (tail.rs) kept for reuse.
const BASES_KEPT: usize = 4;
/// The smallest margins a window takes (m): the wheels' unit-load columns reach a few metres.
pub const MIN_MARGIN_M: f64 = 10.0;
/// "auto" uses the window when the decks are longer than the window's widest extent (train,
/// margins, a deck each side) by at least this many decks.
pub const AUTO_SPARE_DECKS: f64 = 3.0;

/// "auto" uses the window only on lines whose every span is at least this long (m): where it was
/// compared with the full model to the tolerances (spans of 20 to 60 m; 18 x 20 m: 6.4e-5
/// of the peak in the histories). Shorter spans miss the 1e-4 of the histories (measured: 40 x 10 m
/// 2.1e-4, 24 x 15 m 2.0e-4, as the track before the first deck leaves the window), so "auto"
/// runs them on the full model.
pub const AUTO_MIN_SPAN_M: f64 = 20.0;

/// What a run is asked for: the full model, a window where it pays, or given margins.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WindowMode {
    Off,
    Auto,
    Margins { ahead_m: f64, behind_m: f64 },
}

/// What the window did in a run.
#[derive(Clone, Debug, Default)]
pub struct WindowInfo {
    pub used: bool,
    pub ahead_m: f64,
    pub behind_m: f64,
    /// Why (not) used, in words.
    pub note: String,
    pub jumps: usize,
    pub factors_built: usize,
    pub factors_reused: usize,
    /// The tail's block bases (tail.rs) built and reused.
    pub mode_sets_built: usize,
    pub mode_sets_reused: usize,
    /// Decks that joined the tail, decks dropped at its far end, the most blocks in it at once.
    pub decks_continued: usize,
    pub decks_settled: usize,
    pub max_continued: usize,
    pub max_window_dofs: usize,
    /// The most fixed-interface modes of a tail block, and the most coordinates of the tail.
    pub max_modes_kept: usize,
    pub max_tail_coords: usize,
    /// Modes the tail's blocks left out after joining, their motion decayed (tail.rs, `prune`).
    pub modes_pruned: usize,
    /// Unit-load columns kept across the window's jumps instead of computed again
    /// (`ColumnCache::rebase`).
    pub columns_kept_at_jumps: usize,
    /// The largest change the projection onto a tail block's basis made at a probe of its deck
    /// when it joined (value, rate or acceleration, over that probe's largest magnitude so far).
    pub tail_projection_error: f64,
    /// The static deflection at t = 0 outside the first window (beyond its front cut, and behind
    /// its rear cut when the train starts on the line), over its peak.
    pub ahead_static_ratio: f64,
    /// The largest force the cut at the tail's far end carried when a block was dropped there
    /// (N), over the largest static wheel load.
    pub rear_cut_force_ratio: f64,
    /// max(ahead_static_ratio, tail_projection_error, rear_cut_force_ratio): the estimate of the
    /// truncation error relative to the peaks (docs/model.md compares it with the measured error).
    pub estimated_error: f64,
}

/// Run one model, with a moving window when `mode` asks for one and the model allows it
/// (else the full model, the same run as `stepper::run`, and the info says why).
pub fn run_with_window(model: &Model, full_field: bool, mode: WindowMode, progress: Progress) -> Result<RunOutput> {
    run_with_window_solved(model, full_field, mode, WindowSolve::default(), progress)
}

/// `run_with_window` with the window's step solved as `how` says (benches/stepper.rs times
/// the default against the previous release's in one process).
#[doc(hidden)]
pub fn run_with_window_solved(
    model: &Model,
    full_field: bool,
    mode: WindowMode,
    how: WindowSolve,
    progress: Progress,
) -> Result<RunOutput> {
    match plan(model, full_field, mode)? {
        Plan::Window(b, ahead_m, behind_m) => WindowRun::new(model, b, ahead_m, behind_m, how)?.run(progress),
        Plan::Full(note) => full(model, full_field, progress, note),
    }
}

/// What `run_with_window` steps for a model: the window over its blocks with its margins (m),
/// or the full model and why, in words.
enum Plan {
    Window(Blocks, f64, f64),
    Full(String),
}

/// The plan of a run of `model` in `mode` (the margins checked first).
fn plan(model: &Model, full_field: bool, mode: WindowMode) -> Result<Plan> {
    let (ahead_m, behind_m) = match mode {
        WindowMode::Off => return Ok(Plan::Full("solver.window = 'off': the full model".into())),
        WindowMode::Auto => (DEFAULT_AHEAD_M, DEFAULT_BEHIND_M),
        WindowMode::Margins { ahead_m, behind_m } => {
            if !(ahead_m.is_finite() && behind_m.is_finite() && ahead_m >= MIN_MARGIN_M && behind_m >= MIN_MARGIN_M) {
                return Err(TtbiError::InvalidInput(format!(
                    "solver.window: ahead_m = {ahead_m}, behind_m = {behind_m}: both margins must be finite and at least {MIN_MARGIN_M} m"
                )));
            }
            (ahead_m, behind_m)
        }
    };
    if full_field {
        return Ok(Plan::Full("output.full_field records every DOF: the full model".to_string()));
    }
    let b = match Blocks::of(&model.layout) {
        Err(e) => return Ok(Plan::Full(format!("no window for this layout ({e}): the full model"))),
        Ok(b) => b,
    };
    let pays = pays(model, &b, ahead_m, behind_m);
    let shortest = shortest_span_m(model);
    Ok(if mode == WindowMode::Auto && shortest < AUTO_MIN_SPAN_M {
        Plan::Full(format!(
            "solver.window = 'auto': a span of {shortest} m, shorter than the {AUTO_MIN_SPAN_M} m down to which the window is verified against the full model (on shorter spans its histories miss 1e-4 of their peaks): the full model"
        ))
    } else if mode == WindowMode::Auto && !pays {
        Plan::Full(format!(
            "solver.window = 'auto': the line is too short for a window to pay (decks shorter than the train, {DEFAULT_AHEAD_M} m ahead, {DEFAULT_BEHIND_M} m behind, a deck each side and {AUTO_SPARE_DECKS} decks more): the full model"
        ))
    } else {
        Plan::Window(b, ahead_m, behind_m)
    })
}

/// The shortest span of the line (m): the distance between two neighbouring supports of a deck.
fn shortest_span_m(model: &Model) -> f64 {
    let mut shortest = f64::INFINITY;
    for d in &model.spec.decks {
        let mut x: Vec<f64> = d.supports.iter().map(|s| s.x_m).collect();
        x.sort_by(f64::total_cmp);
        for pair in x.windows(2) {
            shortest = shortest.min(pair[1] - pair[0]);
        }
    }
    shortest
}

fn full(model: &Model, full_field: bool, progress: Progress, note: String) -> Result<RunOutput> {
    let mut out = super::run(model, full_field, progress)?;
    out.window = Some(WindowInfo { note, ..WindowInfo::default() });
    Ok(out)
}

/// Train extent (m), first to last axle.
fn train_extent(model: &Model) -> f64 {
    model.layout.axle_offsets.iter().cloned().fold(0.0, f64::max)
}

/// Whether the decks are longer than the window's widest extent by `AUTO_SPARE_DECKS` decks.
fn pays(model: &Model, b: &Blocks, ahead_m: f64, behind_m: f64) -> bool {
    let decks = &model.layout.decks;
    let longest = decks.iter().map(|d| d.x_end() - d.x_start).fold(0.0, f64::max);
    let line = decks.last().map_or(0.0, |d| d.x_end()) - decks.first().map_or(0.0, |d| d.x_start);
    b.len() > 2 && line >= train_extent(model) + ahead_m + behind_m + (2.0 + AUTO_SPARE_DECKS) * longest
}

/// The window's system on DOFs lo..hi: K̂ factored, the Newmark right-hand side, and the two
/// in one walk (solve.rs; None when its indices do not fit).
struct System {
    fact: Option<EffectiveFactor>,
    rhs: Option<NewmarkRhs>,
    walk: Option<StepSolve>,
}

/// A deck's probes: its functionals (global DOFs) and their largest magnitudes so far.
struct DeckProbes {
    funcs: Vec<(Vec<(usize, f64)>, bool)>,
    scale: Vec<[f64; 3]>,
    /// Least and largest value and acceleration so far: [min u, max u, min a, max a].
    ext: Vec<[f64; 4]>,
    /// Largest magnitudes (value, rate, acceleration) since the tail's last drop check (rear.rs).
    recent: Vec<[f64; 3]>,
}

struct WindowRun<'a> {
    model: &'a Model,
    blocks: Blocks,
    nm: Newmark,
    ahead_m: f64,
    behind_m: f64,
    member: Member<'a>,
    shared: Shared,
    u: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    rhs: Vec<f64>,
    q: Predictors,
    /// Window: blocks b_lo..b_hi, DOFs lo..hi.
    b_lo: usize,
    b_hi: usize,
    lo: usize,
    hi: usize,
    systems: Cache<System>,
    current: usize,
    /// The current system's step solve (taken out of `systems` with its factor).
    fused: FusedSolve,
    how: WindowSolve,
    bases: Cache<Rc<Reduced>>,
    tail: Tail,
    /// The largest force (N) the cut at the tail's far end carried since the last drop check,
    /// and the time (s) of that check.
    far_cut_recent: f64,
    checked_t: f64,
    probes: Vec<DeckProbes>,
    info: WindowInfo,
    corr: Vec<(usize, f64)>,
    coef: Vec<f64>,
    kernel: Correction,
    max_wheel_load: f64,
    /// The least margins seen (m): front cut ahead of the front axle, rear axle ahead of the rear cut.
    ahead_seen: f64,
    behind_seen: f64,
    /// The blocks every section and deck end reads (still.rs).
    still: still::Reach,
}

/// The window's restricted matrices on lo..hi and their signature.
fn restricted(model: &Model, lo: usize, hi: usize) -> Result<(Csc, Csc, Csc, LowRank, Signature)> {
    let inf = &model.infra;
    let (k, m, c) = (restrict(&inf.k, lo, hi), restrict(&inf.m, lo, hi), restrict(&inf.c, lo, hi));
    let lr = restrict_low_rank(&inf.c_low_rank, lo, hi).map_err(TtbiError::InvalidInput)?;
    let sig = Signature::of(&[&k, &m, &c], &lr);
    Ok((k, m, c, lr, sig))
}

impl<'a> WindowRun<'a> {
    fn new(model: &'a Model, blocks: Blocks, ahead_m: f64, behind_m: f64, how: WindowSolve) -> Result<WindowRun<'a>> {
        let t0 = Instant::now();
        let nm = newmark_of(model);
        let n = model.n_dof();
        let mut info = WindowInfo { used: true, ahead_m, behind_m, ..WindowInfo::default() };
        let (b_lo, b_hi) = extent(model, &blocks, 0.0, ahead_m, behind_m, 0);
        let (lo, hi) = blocks.dofs(b_lo, b_hi);
        let (k, m, c, lr, sig) = restricted(model, lo, hi)?;
        let mut systems = Cache::new();
        let current = systems.index_or(sig, || build_system(&nm, &k, &m, &c, &lr, how))?;
        let sys = systems.get_mut(current);
        let (fact, rhs_op) = (sys.fact.take().expect("built"), sys.rhs.take().expect("built"));
        let fused = FusedSolve::new(sys.walk.take());
        let mut cache = ColumnCache::new(&model.layout.dof_x, model.spec.solver.response_drop_tolerance);
        cache.reset(lo, hi - lo);
        let mut shared = Shared {
            nm,
            fact,
            rhs_op,
            cache,
            flex: Flexibility::new(),
            statics: None,
            m_fact: None,
            dof_x: model.layout.dof_x.clone(),
            h_max: model.layout.surface.iter().map(|e| e.length).fold(0.0, f64::max),
            n,
            setup_s: 0.0,
        };
        let (member, (mut u, mut v, mut a)) = Member::new(model, false, &mut shared)?;
        // K and M of the whole line, factored for the initial state only: not held for the run.
        (shared.statics, shared.m_fact) = (None, None);
        // The static deflection outside the window at t = 0 (ahead of it; behind it when the
        // train starts on the line), which the window leaves out.
        let peak = u.iter().fold(0.0f64, |p, x| p.max(x.abs()));
        let ahead = u[..lo].iter().chain(&u[hi..]).fold(0.0f64, |p, x| p.max(x.abs()));
        info.ahead_static_ratio = if peak > 0.0 { ahead / peak } else { 0.0 };
        for i in (0..lo).chain(hi..n) {
            (u[i], v[i], a[i]) = (0.0, 0.0, 0.0);
        }
        let mut q = Predictors::default();
        q.set(&nm, &u[lo..hi], &v[lo..hi], &a[lo..hi]);
        // Every deck's probes (sections, deck ends) and their magnitudes at t = 0.
        let mut probes: Vec<DeckProbes> = (0..model.layout.decks.len())
            .map(|_| DeckProbes { funcs: Vec::new(), scale: Vec::new(), ext: Vec::new(), recent: Vec::new() })
            .collect();
        let deck_of =
            |f: &[(usize, f64)]| f.first().and_then(|&(d, _)| block_of_dof(&blocks, d)).and_then(|b| blocks.deck[b]);
        let pr = member.probes();
        for s in &pr.sections {
            if let Some(dk) = deck_of(&s.moment).or_else(|| deck_of(&s.disp)) {
                let p = &mut probes[dk];
                p.funcs.push((s.disp.clone(), true));
                for f in [&s.rotation, &s.moment, &s.shear] {
                    p.funcs.push((f.clone(), false));
                }
            }
        }
        for s in &pr.ends {
            if let Some(dk) = deck_of(&s.rotation) {
                let p = &mut probes[dk];
                p.funcs.push((s.disp.clone(), false));
                p.funcs.push((s.rotation.clone(), false));
            }
        }
        for p in probes.iter_mut() {
            p.scale = vec![[0.0; 3]; p.funcs.len()];
            p.ext = vec![[0.0; 4]; p.funcs.len()];
            p.recent = vec![[0.0; 3]; p.funcs.len()];
        }
        let still = still::Reach::of(&blocks, pr);
        let max_wheel_load = model.static_wheel_loads.iter().fold(0.0f64, |p, x| p.max(x.abs())).max(1.0);
        info.max_window_dofs = hi - lo;
        let mut run = WindowRun {
            model,
            blocks,
            nm,
            ahead_m,
            behind_m,
            member,
            shared,
            u,
            v,
            a,
            rhs: vec![0.0; n],
            q,
            b_lo,
            b_hi,
            lo,
            hi,
            systems,
            current,
            fused,
            how,
            bases: Cache::new(),
            tail: Tail::default(),
            far_cut_recent: 0.0,
            checked_t: 0.0,
            probes,
            info,
            corr: Vec::new(),
            coef: Vec::new(),
            kernel: Correction::default(),
            max_wheel_load,
            ahead_seen: f64::INFINITY,
            behind_seen: f64::INFINITY,
            still,
        };
        run.track_scales();
        run.set_still();
        run.shared.setup_s = t0.elapsed().as_secs_f64();
        Ok(run)
    }

    fn run(mut self, progress: Progress) -> Result<RunOutput> {
        if self.member.unstreamed() {
            return Err(TtbiError::InvalidInput(super::member::UNSTREAMED.into()));
        }
        let t_loop = Instant::now();
        let total = self.member.n_steps;
        for step in 1..=total {
            self.step(step)?;
            if step % 256 == 0 && !progress(step, total) {
                let t = step as f64 * self.nm.dt;
                return Err(TtbiError::Interrupted(format!("stopped at t = {t:.4} s (step {step} of {total})")));
            }
        }
        progress(total, total);
        let (s, f) = (&self.systems, &self.bases);
        self.info.factors_built = s.built;
        self.info.factors_reused = s.reused;
        self.info.mode_sets_built = f.built;
        self.info.mode_sets_reused = f.reused;
        self.info.columns_kept_at_jumps = self.shared.cache.kept_at_jumps;
        self.info.estimated_error =
            self.info.ahead_static_ratio.max(self.info.tail_projection_error).max(self.info.rear_cut_force_ratio);
        // The margins as run: the least seen (whole blocks: at least those asked for).
        self.info.ahead_m = if self.ahead_seen.is_finite() { self.ahead_seen } else { self.ahead_m };
        self.info.behind_m = if self.behind_seen.is_finite() { self.behind_seen } else { self.behind_m };
        self.info.note = format!(
            "a moving window of whole decks, at least {:.1} m ahead of the front axle (a deck enters once it starts within {} m beyond the far end of the deck the front axle is on); decks leave it at the rear {} m behind the rear axle into a coupled reduced tail (Craig-Bampton: the rail at the cuts physical, fixed-interface modes of least reach left out within {:e} of every probe's peak, what was left out aged as it decays), stepped with the window and dropped at its far end once quiet",
            (self.info.ahead_m * 10.0).floor() / 10.0, self.ahead_m, self.behind_m, basis::TAIL_MODE_TOL
        );
        let info = self.info.clone();
        let mut out = self.member.into_output(&self.shared, t_loop.elapsed().as_secs_f64(), 1);
        out.window = Some(info);
        Ok(out)
    }

    fn step(&mut self, step: usize) -> Result<()> {
        let nm = self.nm;
        let t = step as f64 * nm.dt;
        let (nb_lo, nb_hi) = extent(self.model, &self.blocks, t, self.ahead_m, self.behind_m, self.b_lo);
        if (nb_lo, nb_hi) != (self.b_lo, self.b_hi) {
            self.jump(nb_lo, nb_hi, t)?;
        }
        let x_front = self.model.layout.front_axle_x0 + self.model.spec.speed_mps * t;
        self.ahead_seen = self.ahead_seen.min(self.blocks.x1[self.b_hi - 1] - x_front);
        let (lo, hi) = (self.lo, self.hi);
        self.solve_step(t);
        {
            let Shared { cache, fact, flex, .. } = &mut self.shared;
            flex.invalidate();
            let infra = InfraContact { cache, fact, flex };
            self.member.contact(t, step, infra, LaneRef { x: &self.rhs, k: 1, m: 0 })?;
        }
        self.correct();
        if !self.tail.advance(&nm, &self.rhs[lo..hi], &mut self.u, &mut self.v, &mut self.a) {
            return Err(TtbiError::Divergence(format!(
                "at t = {t:.6} s (step {step}): non-finite state of the moving window's reduced tail: the run diverged"
            )));
        }
        let state = StateMut { u: &mut self.u[lo..hi], v: &mut self.v[lo..hi], a: &mut self.a[lo..hi] };
        if !self.shared.rhs_op.update_and_predict(&nm, &self.rhs[lo..hi], state, &mut self.q) {
            let bad = (lo..hi).find(|&p| !(self.u[p].is_finite() && self.v[p].is_finite())).unwrap_or(lo);
            let x = self.shared.dof_x[bad];
            let w = self.member.wheel_near(x, t);
            return Err(TtbiError::Divergence(format!(
                "at t = {t:.6} s (step {step}), wheelset {w}: non-finite infrastructure state (first at DOF {bad}, x = {x:.3} m): the run diverged \
                 (likely causes: a stiffness, mass or load far outside the physical range, or a contact force that grew without bound)")));
        }
        self.far_cut_recent = self.far_cut_recent.max(self.tail.far_cut_force());
        self.track_scales();
        self.member.finish(t, step, StateView { u: &self.u, v: &self.v, a: &self.a, k: 1, m: 0 })?;
        let x_rear = self.member.x_rear(t);
        self.shared.cache.evict(x_rear - 2.0 * self.shared.h_max);
        Ok(())
    }

    /// u −= K̂⁻¹ B f over the window, from the cached columns (as the ensemble's, one member).
    fn correct(&mut self) {
        self.corr.clear();
        let corr = &mut self.corr;
        self.member.for_each_correction(|d, sc| corr.push((d, sc)));
        if corr.is_empty() {
            return;
        }
        corr.sort_by_key(|&(d, _)| d);
        self.coef.clear();
        let mut dofs: Vec<usize> = Vec::with_capacity(corr.len());
        for &(d, sc) in corr.iter() {
            if dofs.last() == Some(&d) {
                *self.coef.last_mut().expect("one per DOF") += sc;
            } else {
                dofs.push(d);
                self.coef.push(sc);
            }
        }
        let cache = &self.shared.cache;
        let cols: Vec<Window> = dofs
            .iter()
            .map(|&d| {
                let c = cache.get(d);
                Window { lo: c.lo, val: &c.val }
            })
            .collect();
        self.kernel.apply_all(crate::fe::simd::isa(), 0, &mut self.rhs, 1, &cols, &self.coef);
    }

    /// Move the window to blocks nb_lo..nb_hi: a quiet block at the tail's far end is dropped,
    /// blocks behind the window join the tail, blocks ahead enter at rest; the window's system
    /// is found or built, and updated by the tail's coupling.
    fn jump(&mut self, nb_lo: usize, nb_hi: usize, t: f64) -> Result<()> {
        self.info.jumps += 1;
        let (nlo, nhi) = self.blocks.dofs(nb_lo, nb_hi);
        self.drop_quiet(t);
        if nlo > self.lo {
            let x_rear = self.member.x_rear(t);
            for b in self.b_lo..nb_lo {
                self.depart(b, x_rear, t)?;
            }
        }
        let (k, m, c, lr, sig) = restricted(self.model, nlo, nhi)?;
        let nm = self.nm;
        let how = self.how;
        let idx = self.systems.index_or(sig, || build_system(&nm, &k, &m, &c, &lr, how))?;
        if idx != self.current {
            let sys = self.systems.get_mut(idx);
            let (fact, rhs) =
                (sys.fact.take().expect("an entry not in use"), sys.rhs.take().expect("an entry not in use"));
            let old_fact = std::mem::replace(&mut self.shared.fact, fact);
            let old_rhs = std::mem::replace(&mut self.shared.rhs_op, rhs);
            let old_walk = std::mem::replace(&mut self.fused.walk, sys.walk.take());
            let prev = self.systems.get_mut(self.current);
            (prev.fact, prev.rhs, prev.walk) = (Some(old_fact), Some(old_rhs), old_walk);
            self.current = idx;
        }
        self.current = self.systems.keep_recent(SYSTEMS_KEPT, self.current);
        let inf = &self.model.infra;
        let update = self.tail.rebuild([&inf.k, &inf.m, &inf.c], &nm, nlo, nhi, [&self.u, &self.v, &self.a])?;
        self.shared.fact.set_update(&update, "the moving window coupled to its reduced tail")?;
        self.shared.fact.truncate_update(self.model.spec.solver.response_drop_tolerance);
        self.tail_changes();
        self.info.max_tail_coords = self.info.max_tail_coords.max(self.tail.coords());
        (self.b_lo, self.b_hi, self.lo, self.hi) = (nb_lo, nb_hi, nlo, nhi);
        self.info.max_window_dofs = self.info.max_window_dofs.max(nhi - nlo);
        self.shared.cache.rebase(nlo, nhi - nlo);
        self.q.set(&nm, &self.u[nlo..nhi], &self.v[nlo..nhi], &self.a[nlo..nhi]);
        self.set_still();
        Ok(())
    }
}

/// The block DOF d belongs to.
fn block_of_dof(b: &Blocks, d: usize) -> Option<usize> {
    let i = b.start.partition_point(|&s| s <= d);
    (i > 0 && i < b.start.len()).then(|| i - 1)
}

/// The window at time t: blocks b_lo..b_hi, from the last block ending more than `behind_m`
/// behind the rear axle (never before `b_lo_now`: a block that left does not return) to the
/// first starting at least `ahead_m` beyond the end of the block the front axle is on (a deck
/// carries a load's deflection to its own ends, a continuous unit over its whole length: the
/// cut lies a whole block beyond the margin).
fn extent(model: &Model, b: &Blocks, t: f64, ahead_m: f64, behind_m: f64, b_lo_now: usize) -> (usize, usize) {
    let x_front = model.layout.front_axle_x0 + model.spec.speed_mps * t;
    let x_rear = x_front - train_extent(model);
    let nb = b.len();
    let on = (0..nb).find(|&i| b.x1[i] >= x_front).unwrap_or(nb - 1);
    let reach = if b.deck[on].is_some() { b.x1[on] } else { x_front };
    let b_hi = (0..nb).find(|&i| b.x0[i] >= reach + ahead_m).map_or(nb, |i| i + 1);
    let b_lo = (0..nb).find(|&i| b.x1[i] > x_rear - behind_m).unwrap_or(nb - 1).max(b_lo_now);
    (b_lo.min(b_hi - 1), b_hi)
}
