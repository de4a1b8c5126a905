//! Runs on one effective infrastructure matrix K̂_I advanced in lockstep: `Shared` owns what
//! they share (K̂_I factored once, K and M factored once for the members' initial states, the
//! Newmark right-hand-side operator, the column cache, the flexibility), `Ensemble` the lanes
//! of interleaved infrastructure states (DOF i of member m at i·k + m), their Newmark
//! predictors, and the batched contact correction.
use std::time::Instant;

use super::columns::{ColumnCache, LanesAhead};
use super::flexibility::Flexibility;
use super::groups::InfraFingerprint;
use super::member::{InfraContact, LaneRef, Member};
use super::{effective_triplets, newmark_of, MemberError, Progress, RunOutput, Shared};
use crate::error::{Result, TtbiError};
use crate::fe::correction::{Correction, Lane, Window};
use crate::fe::low_rank::EffectiveFactor;
use crate::fe::model::Model;
use crate::fe::newmark::{NewmarkRhs, Predictors, StateMut};
use crate::fe::recorder::StateView;
use crate::fe::sparse::Cholesky;
use crate::fe::statics::Statics;
use crate::fe::step_solve::StepSolve;

impl Shared {
    fn new(model: &Model) -> Result<Shared> {
        let t0 = Instant::now();
        let nm = newmark_of(model);
        let n = model.n_dof();
        let fact = EffectiveFactor::new(
            n,
            &effective_triplets(model, &nm),
            &model.infra.c_low_rank,
            nm.a1,
            "effective infrastructure matrix K + a0 M + a1 C",
        )?;
        let h_max = model.layout.surface.iter().map(|e| e.length).fold(0.0, f64::max);
        Ok(Shared {
            nm,
            fact,
            rhs_op: NewmarkRhs::new(&model.infra.m, &model.infra.c).with_low_rank(model.infra.c_low_rank.clone()),
            cache: ColumnCache::new(&model.layout.dof_x, model.spec.solver.response_drop_tolerance),
            flex: Flexibility::new(),
            statics: None,
            m_fact: None,
            dof_x: model.layout.dof_x.clone(),
            h_max,
            n,
            setup_s: t0.elapsed().as_secs_f64(),
        })
    }

    /// The static problem (K factored) of the group's infrastructure; `model` is any member.
    pub(super) fn statics(&mut self, model: &Model) -> Result<&mut Statics> {
        if self.statics.is_none() {
            self.statics = Some(Statics::new(model)?);
        }
        Ok(self.statics.as_mut().expect("just set"))
    }

    /// M of the group's infrastructure, factored; `model` is any member.
    pub(super) fn mass_factor(&mut self, model: &Model) -> Result<&mut Cholesky> {
        if self.m_fact.is_none() {
            let m = &model.infra.m;
            self.m_fact = Some(Cholesky::factor(m.n, &m.triplets(), "infrastructure mass matrix M")?);
        }
        Ok(self.m_fact.as_mut().expect("just set"))
    }
}

/// An interleaved n × k array re-laid out as n × k_new, lane j of the result taken from lane
/// keep[j] (lanes beyond keep.len() zero).
fn relayout(x: &mut Vec<f64>, k: usize, keep: &[usize], k_new: usize) {
    let n = x.len() / k;
    let mut y = vec![0.0; n * k_new];
    for i in 0..n {
        for (j, &l) in keep.iter().enumerate() {
            y[i * k_new + j] = x[i * k + l];
        }
    }
    *x = y;
}

/// The lanes an ensemble of `live` members is laid out in: the next kernel width (1, 2, 4, 8,
/// 16, …). A lane without a member holds zeros (zero state, zero load: it stays exactly zero),
/// so the kernels run at a fixed width while members finish; the arrays shrink to a narrower
/// width once the live members fit it.
fn lane_width(live: usize) -> usize {
    live.max(1).next_power_of_two()
}

/// Sort `v` (distinct items) ascending, in O(len) when it is a sequence of ascending runs in
/// descending order (the correction's columns: wheel by wheel from the front one, each wheel's
/// DOFs ascending): the runs taken last to first; any other order falls back to
/// `sort_unstable` (the same result: the items are distinct). Measured on the seed case: the
/// sort of 64 columns per step was about 1 % of the passage (perf), now ≈ 0.
fn sort_reversed_runs(v: &mut Vec<(usize, usize)>, out: &mut Vec<(usize, usize)>) {
    out.clear();
    let mut end = v.len();
    while end > 0 {
        let mut start = end - 1;
        while start > 0 && v[start - 1] < v[start] {
            start -= 1;
        }
        out.extend_from_slice(&v[start..end]);
        end = start;
    }
    if out.windows(2).all(|w| w[0] < w[1]) {
        std::mem::swap(v, out);
    } else {
        v.sort_unstable();
    }
}

/// Runs that share one K̂_I, stepped in lockstep. A member whose run ends leaves the group.
pub struct Ensemble<'a> {
    shared: Shared,
    members: Vec<Member<'a>>,
    /// Index of every active member among the models given to `new`, and its lane in the
    /// interleaved arrays (of `width` lanes, `lane_width`).
    ids: Vec<usize>,
    lanes: Vec<usize>,
    width: usize,
    u: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    /// Newmark predictors of (u, v, a), stored by each step's update for the next step.
    q: Predictors,
    rhs: Vec<f64>,
    step: usize,
    size: usize,
    /// Contact correction scratch: the columns used this step, their coefficients (k per
    /// column, zero for members that do not use it) and how many members use each.
    slot_of_dof: Vec<usize>,
    used: Vec<(usize, usize)>,
    coef: Vec<f64>,
    users: Vec<(usize, usize)>,
    member_cols: Vec<Vec<(usize, usize)>>,
    /// The used columns' coefficients in column order, and the correction kernel's scratch.
    sorted_coef: Vec<f64>,
    kernel: Correction,
    /// Scratch of `sort_reversed_runs`.
    runs: Vec<(usize, usize)>,
    /// The step solve with the gather inside (a run alone), built when first needed.
    fused: Option<StepSolve>,
    fused_tried: bool,
    /// Columns computed ahead of the front wheel by this step's solve.
    ahead: LanesAhead,
}

impl<'a> Ensemble<'a> {
    /// Set up every member; the models must share their infrastructure (`InfraFingerprint`).
    pub fn new(models: &[&'a Model], full_field: bool) -> std::result::Result<Ensemble<'a>, MemberError> {
        let first = *models.first().ok_or((0, TtbiError::InvalidInput("an ensemble needs at least one run".into())))?;
        let key = InfraFingerprint::of(first);
        if let Some(i) = models.iter().position(|m| InfraFingerprint::of(m) != key) {
            return Err((
                i,
                TtbiError::InvalidInput(format!("run {i} does not share the effective infrastructure matrix of run 0")),
            ));
        }
        let mut shared = Shared::new(first).map_err(|e| (0, e))?;
        let (size, n) = (models.len(), shared.n);
        let k = lane_width(size);
        let mut members = Vec::with_capacity(size);
        let (mut u, mut v, mut a) = (vec![0.0; n * k], vec![0.0; n * k], vec![0.0; n * k]);
        for (m, model) in models.iter().enumerate() {
            let (s, (u0, v0, a0)) = Member::new(model, full_field, &mut shared).map_err(|e| (m, e))?;
            for i in 0..n {
                u[i * k + m] = u0[i];
                v[i * k + m] = v0[i];
                a[i * k + m] = a0[i];
            }
            members.push(s);
        }
        // K and M factored for the members' initial states only: not held for the run.
        (shared.statics, shared.m_fact) = (None, None);
        let mut q = Predictors::default();
        q.set(&shared.nm, &u, &v, &a);
        Ok(Ensemble {
            shared,
            members,
            ids: (0..size).collect(),
            lanes: (0..size).collect(),
            width: k,
            u,
            v,
            a,
            q,
            rhs: vec![0.0; n * k],
            step: 0,
            size,
            slot_of_dof: vec![usize::MAX; n],
            used: Vec::new(),
            coef: Vec::new(),
            users: Vec::new(),
            member_cols: Vec::new(),
            sorted_coef: Vec::new(),
            kernel: Correction::default(),
            runs: Vec::new(),
            fused: None,
            fused_tried: false,
            ahead: LanesAhead::default(),
        })
    }

    /// Stream member `m`'s records to `sink`, a chunk at a time, instead of holding them: its
    /// output holds only the records after the last chunk (recorder.rs, `Stream`).
    pub fn stream(&mut self, m: usize, sink: crate::fe::recorder::Sink<'a>) -> Result<()> {
        self.members[m].stream_to(sink)
    }

    /// Run every member to its end. `progress(steps done, total)` summed over the members,
    /// about every 256 steps; false stops the run. Outputs in the order of the models.
    pub fn run(mut self, progress: Progress) -> std::result::Result<Vec<RunOutput>, MemberError> {
        if let Some(i) = self.members.iter().position(|s| s.unstreamed()) {
            return Err((self.ids[i], TtbiError::InvalidInput(super::member::UNSTREAMED.into())));
        }
        let total: usize = self.members.iter().map(|s| s.n_steps).sum();
        let last = self.members.iter().map(|s| s.n_steps).max().unwrap_or(0);
        let mut outputs: Vec<Option<RunOutput>> = (0..self.size).map(|_| None).collect();
        let t_loop = Instant::now();
        let mut done_before = 0; // steps of members that have finished
        self.retire(&mut outputs, &t_loop, &mut done_before);
        while !self.members.is_empty() {
            self.step()?;
            self.retire(&mut outputs, &t_loop, &mut done_before);
            let step = self.step;
            if step % 256 == 0 && !progress(done_before + step * self.members.len(), total) {
                let t = step as f64 * self.shared.nm.dt;
                return Err((
                    self.ids.first().copied().unwrap_or(0),
                    TtbiError::Interrupted(format!("stopped at t = {t:.4} s (step {step} of {last})")),
                ));
            }
        }
        progress(total, total);
        Ok(outputs.into_iter().map(|o| o.expect("every member finished")).collect())
    }

    /// Members whose run has ended leave the group: their lane is zeroed, and the arrays
    /// shrink to a narrower width once the live members fit it.
    fn retire(&mut self, outputs: &mut [Option<RunOutput>], t_loop: &Instant, done_before: &mut usize) {
        let (k, before) = (self.width, self.members.len());
        let mut m = self.members.len();
        while m > 0 {
            m -= 1;
            if self.members[m].n_steps > self.step {
                continue;
            }
            let lane = self.lanes.remove(m);
            for x in [&mut self.u, &mut self.v, &mut self.a, &mut self.rhs] {
                for r in x.chunks_exact_mut(k) {
                    r[lane] = 0.0;
                }
            }
            let s = self.members.remove(m);
            let id = self.ids.remove(m);
            *done_before += s.n_steps;
            outputs[id] = Some(s.into_output(&self.shared, t_loop.elapsed().as_secs_f64(), self.size));
        }
        let w = lane_width(self.members.len());
        if w < k && !self.members.is_empty() {
            for x in [&mut self.u, &mut self.v, &mut self.a, &mut self.rhs] {
                relayout(x, k, &self.lanes, w);
            }
            self.lanes = (0..self.members.len()).collect();
            self.width = w;
        }
        if self.members.len() < before {
            // The stored predictors follow the zeroed and re-laid-out state.
            self.q.set(&self.shared.nm, &self.u, &self.v, &self.a);
        }
    }

    /// The fused step solve of a run alone (built on the first step with one lane), or None
    /// when the sizes do not fit its indices.
    fn step_solve(&mut self) -> Option<&mut StepSolve> {
        if self.fused.is_none() && !self.fused_tried {
            self.fused_tried = true;
            self.fused = StepSolve::new(self.shared.fact.sparse(), &self.shared.rhs_op);
        }
        self.fused.as_mut()
    }

    fn step(&mut self) -> std::result::Result<(), MemberError> {
        let k = self.width;
        self.step += 1;
        let step = self.step;
        let nm = self.shared.nm;
        let t = step as f64 * nm.dt;
        // Infrastructure predictors of all members: u* = K̂⁻¹ (M q1 + C q2 − B_p F_p).
        // (q1, q2 of the current state were stored by the previous step's update.)
        if k == 1 && self.step_solve().is_some() {
            // A run alone: the gather inside the substitution (step_solve.rs), the same bits.
            let fused = self.fused.as_mut().expect("just built");
            fused.clear_loads();
            self.members[0].prescribed(t, |d, s| fused.load(d, s));
            // A column the front wheel will need, as a further lane of this solve: about 1.1 µs
            // against about 7 µs as one of a batch of 8 (2 solves) on the seed case.
            self.members[0].columns_ahead(&self.shared.cache, 1, &mut self.ahead.dofs);
            let Shared { fact, cache, .. } = &mut self.shared;
            self.ahead.solve(fused, fact, cache, &self.q, &mut self.rhs, 0);
        } else {
            self.shared.rhs_op.gather_predictors(&self.q, k, &mut self.rhs);
            for (s, &m) in self.members.iter_mut().zip(&self.lanes) {
                s.load(t, &mut self.rhs, k, m);
            }
            if k == 1 {
                self.shared.fact.solve_in_place(&mut self.rhs);
            } else {
                self.shared.fact.solve_many_in_place(&mut self.rhs, k);
            }
        }
        // Each member's vehicles and contact forces.
        {
            let Shared { cache, fact, flex, .. } = &mut self.shared;
            flex.invalidate();
            for (i, (s, &m)) in self.members.iter_mut().zip(&self.lanes).enumerate() {
                let infra = InfraContact { cache, fact, flex };
                s.contact(t, step, infra, LaneRef { x: &self.rhs, k, m }).map_err(|e| (self.ids[i], e))?;
            }
        }
        self.correct(k);
        // A non-finite infrastructure state stops the run on the step it appears.
        let state = StateMut { u: &mut self.u, v: &mut self.v, a: &mut self.a };
        let ok = self.shared.rhs_op.update_and_predict(&nm, &self.rhs, state, &mut self.q);
        if !ok {
            let bad = (0..self.u.len())
                .find(|&p| !(self.u[p].is_finite() && self.v[p].is_finite() && self.a[p].is_finite()))
                .unwrap_or(0);
            let (i, lane) = (bad / k, bad % k);
            let m = self.lanes.iter().position(|&l| l == lane).unwrap_or(0);
            let x = self.shared.dof_x[i];
            let w = self.members[m].wheel_near(x, t);
            return Err((self.ids[m], TtbiError::Divergence(format!(
                "at t = {t:.6} s (step {step}), wheelset {w}: non-finite infrastructure state (first at DOF {i}, x = {x:.3} m): the run diverged \
                 (likely causes: a stiffness, mass or load far outside the \
                 physical range, or a contact force that grew without bound)"))));
        }
        for (i, (s, &m)) in self.members.iter_mut().zip(&self.lanes).enumerate() {
            s.finish(t, step, StateView { u: &self.u, v: &self.v, a: &self.a, k, m }).map_err(|e| (self.ids[i], e))?;
        }
        // Columns behind the last wheel of the last member are no longer needed.
        let x_rear = self.members.iter().map(|s| s.x_rear(t)).fold(f64::INFINITY, f64::min);
        self.shared.cache.evict(x_rear - 2.0 * self.shared.h_max);
        Ok(())
    }

    /// u = u* − K̂⁻¹ B f for every member. Each member's correction δ = Σ_d s_d K̂⁻¹e_d is summed
    /// from zero over its columns in DOF order, then subtracted: per entry always the same
    /// operations in the same order (a column a member does not use adds an exact zero), so the
    /// result does not depend on the other members. When every member uses the same columns
    /// (same speed and train), δ is summed k-wide for all at once; otherwise each member sums
    /// into a contiguous buffer and subtracts it from its strided slot once.
    #[inline(never)]
    fn correct(&mut self, k: usize) {
        self.used.clear();
        self.users.clear();
        self.coef.clear();
        for c in self.member_cols.iter_mut() {
            c.clear();
        }
        self.member_cols.resize_with(k, Vec::new);
        let (slot_of_dof, used, coef, users, member_cols) =
            (&mut self.slot_of_dof, &mut self.used, &mut self.coef, &mut self.users, &mut self.member_cols);
        let live = self.members.len();
        for (s, &m) in self.members.iter().zip(&self.lanes) {
            s.for_each_correction(|d, sc| {
                let slot = if slot_of_dof[d] == usize::MAX {
                    let sl = used.len();
                    slot_of_dof[d] = sl;
                    used.push((d, sl));
                    coef.resize((sl + 1) * k, 0.0);
                    users.push((0, usize::MAX));
                    sl
                } else {
                    slot_of_dof[d]
                };
                // users: (count, last member counted); members come in order, so a new last
                // member is this member's first use of the column.
                if users[slot].1 != m {
                    users[slot] = (users[slot].0 + 1, m);
                    member_cols[m].push((d, slot));
                }
                coef[slot * k + m] += sc;
            });
        }
        for &(d, _) in used.iter() {
            slot_of_dof[d] = usize::MAX;
        }
        if used.is_empty() {
            return;
        }
        let cache = &self.shared.cache;
        let window = |d: usize| {
            let c = cache.get(d);
            Window { lo: c.lo, val: &c.val }
        };
        let (rhs, sorted_coef, kernel) = (&mut self.rhs, &mut self.sorted_coef, &mut self.kernel);
        let isa = crate::fe::simd::isa();
        if users.iter().all(|u| u.0 == live) {
            // Every member uses every column (same speed and train): all k at once. The columns
            // come wheel by wheel from the front wheel, each wheel's DOFs ascending: reversed,
            // in order but within each wheel (`sort_reversed_runs`).
            sort_reversed_runs(used, &mut self.runs);
            let cols: Vec<Window> = used.iter().map(|&(d, _)| window(d)).collect();
            sorted_coef.clear();
            for &(_, slot) in used.iter() {
                sorted_coef.extend_from_slice(&coef[slot * k..(slot + 1) * k]);
            }
            kernel.apply_all(isa, 0, rhs, k, &cols, sorted_coef);
        } else {
            for (m, mc) in member_cols.iter_mut().enumerate() {
                if mc.is_empty() {
                    continue;
                }
                mc.sort_unstable();
                let cols: Vec<Window> = mc.iter().map(|&(d, _)| window(d)).collect();
                sorted_coef.clear();
                sorted_coef.extend(mc.iter().map(|&(_, slot)| coef[slot * k + m]));
                kernel.apply_member(isa, 1 + m, Lane { rhs, k, m }, &cols, sorted_coef);
            }
        }
    }
}

#[cfg(test)]
mod sort_tests {
    use super::sort_reversed_runs;

    #[test]
    fn reversed_runs_sort_like_the_standard_sort() {
        let cases: [&[usize]; 6] = [
            &[],
            &[5],
            &[40, 41, 42, 43, 20, 21, 22, 23, 3, 4, 7, 8], // wheels from the front: the fast path
            &[1, 2, 3, 4],                                 // one run
            &[9, 8, 7, 1],                                 // runs of one
            &[20, 21, 40, 41, 3, 30, 31],                  // runs that interleave: the fallback
        ];
        let mut scratch = Vec::new();
        for c in cases {
            let mut v: Vec<(usize, usize)> = c.iter().enumerate().map(|(i, &d)| (d, i)).collect();
            let mut want = v.clone();
            want.sort_unstable();
            sort_reversed_runs(&mut v, &mut scratch);
            assert_eq!(v, want, "{c:?}");
        }
    }
}

#[cfg(test)]
mod fault_tests {
    //! A non-finite value injected into one member's state must stop the run on the very step
    //! it first enters the arithmetic, with time, step, wheelset and cause, and never panic.
    use super::*;
    use crate::fe::stepper::run;

    fn model(vehicle: &str, contact: &str) -> Model {
        Model::build(crate::testing::bare_deck_spec(vehicle, contact, 0.02, 0.0)).unwrap()
    }
    const SPRUNG: &str = r#"{"type": "sprung_mass", "mass_kg": 5750, "stiffness_N_per_m": 1.595e6, "damping_Ns_per_m": 1e4, "wheel_mass_kg": 700, "length_m": 0}"#;
    const FORCE: &str = r#"{"type": "moving_force", "axle_loads_N": [1e5], "axle_offsets_m": [0.0], "length_m": 0.0}"#;

    fn divergence(e: MemberError) -> String {
        match e {
            (_, TtbiError::Divergence(m)) => m,
            (_, other) => panic!("expected a divergence, got {other:?}"),
        }
    }

    #[test]
    fn non_finite_infrastructure_state_stops_on_its_step() {
        for bad in [f64::NAN, f64::INFINITY] {
            let m = model(FORCE, "hertz");
            let mut e = Ensemble::new(&[&m], false).unwrap();
            for _ in 0..200 {
                e.step().unwrap();
            }
            // (The stored predictors were computed from the finite state: the value enters
            // the arithmetic at this step's update, which must catch it.)
            e.v[40] = bad;
            let msg = divergence(e.step().unwrap_err());
            assert!(
                msg.contains("(step 201)")
                    && msg.contains("non-finite infrastructure state")
                    && msg.contains("likely causes"),
                "{msg}"
            );
        }
    }

    #[test]
    fn non_finite_vehicle_or_contact_state_stops_on_its_step_under_every_law() {
        for law in ["hertz", "linear", "bonded"] {
            for what in ["vehicle", "force"] {
                let m = model(SPRUNG, law);
                let mut e = Ensemble::new(&[&m], false).unwrap();
                for _ in 0..200 {
                    e.step().unwrap();
                }
                if what == "vehicle" {
                    e.members[0].vehicles.zv[0] = f64::NAN;
                } else {
                    e.members[0].f[0] = f64::NAN;
                }
                let msg = divergence(e.step().unwrap_err());
                assert!(
                    msg.contains("(step 201)") && msg.contains("wheelset 0") && msg.contains("likely causes"),
                    "{law} {what}: {msg}"
                );
            }
        }
    }

    #[test]
    fn one_failing_member_names_itself() {
        let (a, b) = (model(SPRUNG, "hertz"), model(SPRUNG, "hertz"));
        let mut e = Ensemble::new(&[&a, &b], false).unwrap();
        for _ in 0..10 {
            e.step().unwrap();
        }
        e.members[1].vehicles.z[0] = f64::INFINITY;
        let (who, _) = e.step().unwrap_err();
        assert_eq!(who, 1);
    }

    #[test]
    fn loss_of_contact_is_counted_every_step() {
        // Against the recorded forces of the same run (recorded every step): steps 1..n with F <= 0.
        let mut m = model(SPRUNG, "hertz");
        m.profile =
            crate::fe::irregularity::Profile::new(&[-20.0, 10.0, 10.2, 10.4, 60.0], &[0.0, 0.0, 0.004, 0.0, 0.0], &[]);
        let out = run(&m, false, &mut |_, _| true).unwrap();
        let lost = out.records.contact_force[1..].iter().filter(|&&f| f <= 0.0).count();
        assert!(lost > 0, "the 4 mm bump must lift the wheel");
        assert_eq!(out.loss_of_contact_steps, vec![lost]);
        assert!((out.loss_of_contact_time_s - lost as f64 * 0.001).abs() < 1e-12);
    }
}
