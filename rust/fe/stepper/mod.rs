//! The time loop: Newmark-β on the infrastructure and the vehicles, coupled through the
//! contact forces only (docs/model.md §4). Both effective matrices are factored once.
//!
//! Per step: u* = K̂_I⁻¹ r_I (one sparse solve), z* = K̂_V⁻¹ r_V (small dense), then the
//! contact Newton on f with G = Bᵀ K̂_I⁻¹ B + Eᵀ K̂_V⁻¹ E, then u = u* − K̂_I⁻¹ B f and
//! z = z* + K̂_V⁻¹ E f. K̂_I⁻¹ B comes from a cache of factor columns at the rail DOFs near the
//! wheels: each computed once when the first wheel reaches it, dropped after the last leaves.
//!
//! Runs on the same effective infrastructure matrix K̂_I (same layout, matrices and Newmark
//! constants: one `InfraFingerprint`, groups.rs) advance in lockstep as one ensemble
//! (lockstep.rs): `Shared` owns what they share (the factors of K̂_I, K and M, the Newmark
//! right-hand-side operator, the column cache of columns.rs, the flexibility of
//! flexibility.rs), each `Member` (member.rs) owns one run (its vehicles, wheels, contact
//! Newton, recorder, end step). Their infrastructure states are interleaved (DOF i of member m at i·k + m; k rounded up to a kernel width, lanes without a
//! member hold zeros), so each step does one right-hand-side gather and one k-column solve for
//! all. A run alone is the one-member ensemble: there is one step. Every member's arithmetic is
//! independent of k, of the other members and of the CPU's vector instructions (the kernels
//! are per-column exact; the contact correction sums each entry's columns in DOF order,
//! correction.rs; simd.rs), so a member's result is bit-identical to the same run alone.
mod columns;
mod flexibility;
mod groups;
mod lockstep;
mod member;
mod peaks;
mod window;

pub use groups::{groups, run_many, InfraFingerprint};
pub use lockstep::Ensemble;
pub use peaks::{Motion, Peaks, Range, Sampled};
pub use window::{
    run_many_with_window, run_with_window, run_with_window_solved, run_with_window_streamed, WindowInfo, WindowMode,
    WindowSolve, DEFAULT_AHEAD_M, DEFAULT_BEHIND_M, MIN_MARGIN_M,
};

use crate::error::{Result, TtbiError};
use crate::fe::low_rank::EffectiveFactor;
use crate::fe::model::Model;
use crate::fe::newmark::Newmark;
use crate::fe::newmark::NewmarkRhs;
use crate::fe::recorder::Records;
use crate::fe::sparse::Cholesky;
use crate::fe::statics::Statics;
use columns::ColumnCache;
use flexibility::Flexibility;

/// (Defined here, stepped in lockstep.rs, read by member.rs.) What the members of an ensemble share: K̂_I factored once, M and C for the Newmark
/// right-hand side, and the unit-load column cache (a column is computed once for every
/// member that needs it, dropped when the last wheel of the last member has passed it).
/// K (for the static initial state) and M (for its consistent accelerations) are factored
/// when the first member needs them, once for all.
struct Shared {
    nm: Newmark,
    fact: EffectiveFactor,
    rhs_op: NewmarkRhs,
    cache: ColumnCache,
    flex: Flexibility,
    statics: Option<Statics>,
    m_fact: Option<Cholesky>,
    dof_x: Vec<f64>,
    h_max: f64,
    n: usize,
    setup_s: f64,
}

pub struct RunInfo {
    pub n_dof: usize,
    pub n_steps: usize,
    pub factor_nnz: usize,
    pub columns_computed: usize,
    pub columns_max_live: usize,
    pub newton_iterations_total: usize,
    pub newton_iterations_max: usize,
    pub setup_s: f64,
    pub stepping_s: f64,
    /// Members of the lockstep ensemble this run stepped in (1 = alone).
    pub ensemble_size: usize,
}

pub struct RunOutput {
    pub records: Records,
    /// Extremes of every output the summary and the checks read, from every step's motion.
    pub peaks: Peaks,
    pub info: RunInfo,
    pub section_x: Vec<f64>,
    /// x (m) of both ends of every deck, in deck order (left, right, left, right, ...).
    pub end_x: Vec<f64>,
    pub dof_names: Vec<String>,
    pub body_dofs: Vec<usize>,
    pub wheel_offsets: Vec<f64>,
    pub static_contact_force: Vec<f64>,
    /// Steps (of 1..=n_steps, every step, not only recorded ones) on which each wheel carried
    /// no contact force (F <= 0); 0 for moving-force axles.
    pub loss_of_contact_steps: Vec<usize>,
    /// Time (s) during which at least one wheel had no contact: steps with any loss × dt.
    pub loss_of_contact_time_s: f64,
    /// What the moving window did (window/mod.rs); None for a run of the full model not asked
    /// for a window (an ensemble's member).
    pub window: Option<WindowInfo>,
}

/// Progress callback: (steps done, total) → false to stop the run.
pub type Progress<'a> = &'a mut dyn FnMut(usize, usize) -> bool;

/// Newmark constants of a model's solver settings.
pub fn newmark_of(model: &Model) -> Newmark {
    let s = &model.spec.solver;
    Newmark::new(s.dt_s, s.newmark_beta, s.newmark_gamma)
}

/// Triplets of K̂_I = K + a0 M + a1 C, C's sparse part (its low-rank part: `EffectiveFactor`).
pub fn effective_triplets(model: &Model, nm: &Newmark) -> Vec<(usize, usize, f64)> {
    let inf = &model.infra;
    let mut kh: Vec<(usize, usize, f64)> = inf.k.triplets();
    kh.extend(inf.m.triplets().into_iter().map(|(i, j, v)| (i, j, nm.a0 * v)));
    kh.extend(inf.c.triplets().into_iter().map(|(i, j, v)| (i, j, nm.a1 * v)));
    kh
}

/// The largest ensemble stepped in lockstep; larger sets of runs on one infrastructure are
/// stepped as several groups. Measured (BENCHMARKS.md, Ensembles), with the kernels compiled
/// for AVX-512: one group of 16 beats two of 8 (seed ensemble 136 vs 168 ms of stepping per
/// passage, mixed speeds 278 vs 330): the solve is bound by the latency of its dependent
/// loads, and 16 lanes are two independent vector chains per row where 8 are one.
pub const MAX_ENSEMBLE: usize = 16;

/// A failure of one member: its index among the models, and the error.
pub type MemberError = (usize, TtbiError);

/// Run one model alone: the one-member ensemble.
pub fn run(model: &Model, full_field: bool, progress: Progress) -> Result<RunOutput> {
    let mut out = Ensemble::new(&[model], full_field).and_then(|e| e.run(progress)).map_err(|(_, e)| e)?;
    Ok(out.pop().expect("one output"))
}

/// Run one model alone, its records streamed to `sink` a chunk at a time (recorder.rs): the
/// output holds the records after the last chunk. An error of the sink stops the run with it.
pub fn run_streamed<'a>(
    model: &'a Model,
    full_field: bool,
    sink: crate::fe::recorder::Sink<'a>,
    progress: Progress,
) -> Result<RunOutput> {
    let mut e = Ensemble::new(&[model], full_field).map_err(|(_, e)| e)?;
    e.stream(0, sink)?;
    let mut out = e.run(progress).map_err(|(_, e)| e)?;
    Ok(out.pop().expect("one output"))
}

/// Run models that share their infrastructure as one lockstep ensemble; outputs in order.
pub fn run_ensemble(
    models: &[&Model],
    full_field: bool,
    progress: Progress,
) -> std::result::Result<Vec<RunOutput>, MemberError> {
    Ensemble::new(models, full_field)?.run(progress)
}
