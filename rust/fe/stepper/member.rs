//! One member of a lockstep ensemble: one run's vehicles and their Newmark state, its wheels,
//! contact Newton, recorder and end step. Its infrastructure state lives in the ensemble's
//! interleaved arrays (lane m of k).
use std::time::Instant;

use nalgebra::{DMatrix, DVector};

use super::columns::ColumnCache;
use super::flexibility::Flexibility;
use super::peaks::{Peaks, Sampled};
use super::{RunInfo, RunOutput, Shared};
use crate::error::{Result, TtbiError};
use crate::fe::contact::ContactNewton;
use crate::fe::low_rank::EffectiveFactor;
use crate::fe::model::Model;
use crate::fe::newmark::Newmark;
use crate::fe::recorder::{Probes, Records, Section, Sink, StateView, Stream, WheelSample};
use crate::spec::InitialState;

/// Why a model built for streaming (`output.streamed`) does not run with its records held.
pub(super) const UNSTREAMED: &str = "output.streamed = true: this model's records are not guarded against the memory, so it runs only with its records streamed (run_streamed)";

/// The vehicles of one run and their Newmark step: predict z* = K̂_V⁻¹ (F_g + M q1 + C q2),
/// correct z = z* + K̂_V⁻¹ E f once the contact forces are known, update (z, ż, z̈).
pub(super) struct Vehicles {
    /// K̂_V⁻¹ per vehicle (dense, small).
    khv_inv: Vec<DMatrix<f64>>,
    pub(super) z: Vec<f64>,
    pub(super) zv: Vec<f64>,
    pub(super) za: Vec<f64>,
    /// The predicted, then corrected, displacement of this step.
    z_new: Vec<f64>,
    rv: Vec<f64>,
    q1z: DVector<f64>,
    q2z: DVector<f64>,
    fg: DVector<f64>,
}

impl Vehicles {
    /// K̂_V⁻¹ of every vehicle, at rest (the initial state is set by the member).
    fn new(model: &Model, nm: &Newmark) -> Result<Vehicles> {
        let mut khv_inv: Vec<DMatrix<f64>> = Vec::new();
        for (v, vm) in model.vehicles.iter().enumerate() {
            if vm.n_dof() == 0 {
                khv_inv.push(DMatrix::zeros(0, 0));
                continue;
            }
            let kh = &vm.k + &vm.m * nm.a0 + &vm.c * nm.a1;
            let inv = kh
                .try_inverse()
                .ok_or_else(|| TtbiError::Factorization(format!("effective matrix of vehicle {v} is singular")))?;
            khv_inv.push(inv);
        }
        let nz = model.n_z;
        Ok(Vehicles {
            khv_inv,
            z: vec![0.0; nz],
            zv: vec![0.0; nz],
            za: vec![0.0; nz],
            z_new: vec![0.0; nz],
            rv: vec![0.0; nz],
            q1z: DVector::zeros(nz),
            q2z: DVector::zeros(nz),
            fg: model.vehicle_gravity(),
        })
    }

    /// z* = K̂_V⁻¹ (F_g + M q1 + C q2), vehicle by vehicle, into `z_new`.
    fn predict(&mut self, model: &Model, nm: &Newmark) {
        nm.predictors(&self.z, &self.zv, &self.za, self.q1z.as_mut_slice(), self.q2z.as_mut_slice());
        for (iv, vm) in model.vehicles.iter().enumerate() {
            let s = model.z_start[iv];
            let nv = vm.n_dof();
            for i in 0..nv {
                let mut acc = self.fg[s + i];
                for j in 0..nv {
                    acc += vm.m[(i, j)] * self.q1z[s + j] + vm.c[(i, j)] * self.q2z[s + j];
                }
                self.rv[s + i] = acc;
            }
            let inv = &self.khv_inv[iv];
            for i in 0..nv {
                let mut acc = 0.0;
                for j in 0..nv {
                    acc += inv[(i, j)] * self.rv[s + j];
                }
                self.z_new[s + i] = acc;
            }
        }
    }

    /// The predicted displacement of vehicle DOF i.
    fn predicted(&self, i: usize) -> f64 {
        self.z_new[i]
    }

    /// Entry (i, j) of K̂_V⁻¹ of vehicle v (local DOFs).
    fn flexibility(&self, v: usize, i: usize, j: usize) -> f64 {
        self.khv_inv[v][(i, j)]
    }

    /// z = z* + K̂_V⁻¹ E f for the contact forces f of the interacting wheels.
    fn correct(&mut self, model: &Model, f: &[f64]) {
        for (ci, &w) in model.contact_wheels.iter().enumerate() {
            let fc = f[ci];
            if fc == 0.0 {
                continue;
            }
            let wh = &model.wheels[w];
            let v_ = wh.vehicle;
            let s0 = model.z_start[v_];
            let zi = wh.z_dof.unwrap() - s0;
            let inv = &self.khv_inv[v_];
            for i in 0..model.vehicles[v_].n_dof() {
                self.z_new[s0 + i] += inv[(i, zi)] * fc;
            }
        }
    }

    /// The Newmark update to the corrected displacement; the first non-finite DOF, if any.
    fn update(&mut self, nm: &Newmark) -> Option<usize> {
        nm.update(&self.z_new, &mut self.z, &mut self.zv, &mut self.za);
        (0..self.z.len()).find(|&i| !(self.z[i].is_finite() && self.zv[i].is_finite() && self.za[i].is_finite()))
    }
}

/// The infrastructure's share of a member's contact step, borrowed from the ensemble.
pub(super) struct InfraContact<'a> {
    pub(super) cache: &'a mut ColumnCache,
    pub(super) fact: &'a mut EffectiveFactor,
    pub(super) flex: &'a mut Flexibility,
}

/// One lane of the k interleaved right-hand sides (after the solve: u*), read-only.
pub(super) struct LaneRef<'a> {
    pub(super) x: &'a [f64],
    pub(super) k: usize,
    pub(super) m: usize,
}

/// One run of an ensemble.
pub(super) struct Member<'a> {
    model: &'a Model,
    nm: Newmark,
    full_field: bool,
    probes: Probes,
    pub(super) vehicles: Vehicles,
    /// Contact forces of the interacting wheels, and of every wheel (recorded).
    pub(super) f: Vec<f64>,
    f_all: Vec<f64>,
    newton: ContactNewton,
    newton_tol: f64,
    g: DMatrix<f64>,
    d_star: Vec<f64>,
    funcs: Vec<[(usize, f64); 4]>,
    nfun: Vec<usize>,
    hints: Vec<usize>,
    /// Running-surface element of each wheel at the last step (where the search starts).
    elem: Vec<usize>,
    rail: Vec<f64>,
    irr: Vec<f64>,
    wx: Vec<f64>,
    rec: Records,
    /// Where full chunks of records go when the run is streamed (recorder.rs).
    stream: Option<Stream<'a>>,
    /// Extremes of every step's motion (peaks.rs), whatever `record_every` is.
    peaks: Peaks,
    /// Every wheel's x (m) at the end of the current step (for `peaks`).
    step_x: Vec<f64>,
    it_total: usize,
    it_max: usize,
    loss_steps: Vec<usize>,
    loss_any_steps: usize,
    static_f: Vec<f64>,
    setup_s: f64,
    pub(super) n_steps: usize,
}

/// The infrastructure state of a run at t = 0: (u, v, a).
pub(super) type InfraState = (Vec<f64>, Vec<f64>, Vec<f64>);

impl<'a> Member<'a> {
    /// Set up a run: vehicle matrices, sections, recorder, and the initial state (static
    /// equilibrium at the start position, optionally moving with the train), recorded at t = 0.
    /// K and M are factored once for the group, in `shared`.
    pub(super) fn new(model: &'a Model, full_field: bool, shared: &mut Shared) -> Result<(Member<'a>, InfraState)> {
        let t_setup = Instant::now();
        let spec = &model.spec;
        let n = model.n_dof();
        let nm = shared.nm;
        let mut vehicles = Vehicles::new(model, &nm)?;
        let mut sections = Vec::new();
        // The probe sections after the mesh's own: read through the shape functions, never a node.
        let named = spec.output.sections_m.iter().map(|&x| ("sections_m", x));
        for (field, x) in named.chain(spec.output.probe_sections_m.iter().map(|&x| ("probe_sections_m", x))) {
            let (disp, rotation, moment, shear) = model.layout.deck_section(x).ok_or_else(|| {
                TtbiError::InvalidInput(format!(
                    "output.{field}: x = {x} m is not on a deck (0..{} m)",
                    spec.total_deck_length()
                ))
            })?;
            sections.push(Section { x, disp, rotation, moment, shear });
        }
        let ends: Vec<Section> = model
            .layout
            .deck_ends()
            .into_iter()
            .map(|(x, disp, rotation)| Section { x, disp, rotation, moment: vec![], shear: vec![] })
            .collect();

        // Initial state: static equilibrium at the start position (docs/model.md §5), optionally with the
        // velocities of that equilibrium as it moves with the train.
        let statics = shared.statics(model)?;
        let st = statics.solve_at(model, 0.0)?;
        let u = st.u.clone();
        let mut v = vec![0.0; n];
        let mut a = vec![0.0; n];
        let nz = model.n_z;
        let z = st.z.clone();
        let mut zv = vec![0.0; nz];
        let mut za = vec![0.0; nz];
        if spec.solver.initial_state == InitialState::QuasiStatic {
            let h = 0.5 * nm.dt;
            let sp = statics.solve_at(model, h)?;
            let sm = statics.solve_at(model, -h)?;
            for (vi, (p, m)) in v.iter_mut().zip(sp.u.iter().zip(&sm.u)) {
                *vi = (p - m) / (2.0 * h);
            }
            for (vi, (p, m)) in zv.iter_mut().zip(sp.z.iter().zip(&sm.z)) {
                *vi = (p - m) / (2.0 * h);
            }
            // Accelerations consistent with the equations of motion at t = 0 (K u0 = F0 holds):
            // M a0 = −C v0. An inconsistent a0 would persist as a period-2 oscillation under
            // average-acceleration Newmark.
            model.infra.c.mul_add(-1.0, &v, &mut a);
            model.infra.c_low_rank.mul_add_lane(-1.0, &v, 1, 0, &mut a);
            shared.mass_factor(model)?.solve_in_place(&mut a);
            for (iv, vm) in model.vehicles.iter().enumerate() {
                let s0 = model.z_start[iv];
                for i in 0..vm.n_dof() {
                    let mii = vm.m[(i, i)];
                    if mii > 0.0 {
                        let cv: f64 = (0..vm.n_dof()).map(|j| vm.c[(i, j)] * zv[s0 + j]).sum();
                        za[s0 + i] = -cv / mii; // vehicle mass matrices are diagonal
                    }
                }
            }
        }
        (vehicles.z, vehicles.zv, vehicles.za) = (z, zv, za);
        let nw = model.wheels.len();
        let cw = &model.contact_wheels;
        let nc = cw.len();
        let force_scale =
            vehicles.fg.iter().map(|x| x.abs()).sum::<f64>().max(st.f.iter().map(|x| x.abs()).sum::<f64>()).max(1.0);
        let n_steps = model.n_steps;
        let mut rec = Records::default();
        rec.reserve(
            if spec.output.streamed { 1 } else { n_steps / spec.solver.record_every + 1 },
            nw,
            sections.len(),
            ends.len(),
            nz,
            if full_field { n } else { 0 },
        )?;
        let probes = Probes { sections, ends };
        let decks = model
            .layout
            .decks
            .iter()
            .map(|d| (d.x_start, d.x_start + d.nodes_x.last().copied().unwrap_or(0.0)))
            .collect();
        let mut peaks = Peaks::start(&probes, StateView { u: &u, v: &v, a: &a, k: 1, m: 0 }, decks, nw, nz);
        for w in (0..nw).filter(|&w| model.wheels[w].contact.is_none()) {
            // A moving force's load is known between steps: its extremes are the samples'.
            (peaks.contact[w], peaks.contact_on_deck[w]) = (Sampled::exact(), Sampled::exact());
        }
        let mut s = Member {
            model,
            nm,
            full_field,
            probes,
            vehicles,
            f: cw.iter().map(|&w| st.f[w]).collect(),
            f_all: st.f.clone(),
            newton: ContactNewton::new(nc),
            newton_tol: spec.solver.newton_tolerance * force_scale,
            g: DMatrix::zeros(nc, nc),
            d_star: vec![0.0; nc],
            funcs: vec![[(0usize, 0.0f64); 4]; nw],
            nfun: vec![0; nw],
            hints: vec![0; nw],
            elem: vec![0; nw],
            rail: vec![0.0; nw],
            irr: vec![0.0; nw],
            wx: vec![0.0; nw],
            rec,
            stream: None,
            peaks,
            step_x: vec![0.0; nw],
            it_total: 0,
            it_max: 0,
            loss_steps: vec![0; nw],
            loss_any_steps: 0,
            static_f: st.f,
            setup_s: 0.0,
            n_steps,
        };
        s.locate(0.0);
        s.record(0.0, StateView { u: &u, v: &v, a: &a, k: 1, m: 0 })?;
        s.peaks.step(
            0.0,
            0.0,
            &s.probes,
            StateView { u: &u, v: &v, a: &a, k: 1, m: 0 },
            &s.f_all,
            &s.wx,
            &s.vehicles.za,
        );
        s.setup_s = t_setup.elapsed().as_secs_f64();
        Ok((s, (u, v, a)))
    }

    /// Surface functionals of every wheel at time t.
    fn locate(&mut self, t: f64) {
        let model = self.model;
        for w in 0..model.wheels.len() {
            self.nfun[w] =
                model.layout.surface_functional_near(model.wheel_x(w, t), &mut self.elem[w], &mut self.funcs[w]);
        }
    }

    /// Start of a step: wheel positions, and the prescribed axle loads into this member's
    /// right-hand side (column m of k).
    pub(super) fn load(&mut self, t: f64, rhs: &mut [f64], k: usize, m: usize) {
        self.prescribed(t, |d, s| rhs[d * k + m] -= s);
    }

    /// Start of a step: wheel positions, and every (DOF, coefficient × axle load) of the
    /// prescribed axle loads, which the right-hand side subtracts in this order.
    pub(super) fn prescribed(&mut self, t: f64, mut out: impl FnMut(usize, f64)) {
        self.locate(t);
        let model = self.model;
        let ramped = model.layout.load_zone.is_some();
        for (w, wh) in model.wheels.iter().enumerate() {
            if wh.contact.is_none() {
                let load = model.prescribed_load(w, t);
                if ramped {
                    self.f_all[w] = load; // (taken up or given back: its force recorded as applied)
                }
                for &(d, c) in &self.funcs[w][..self.nfun[w]] {
                    out(d, c * load);
                }
            }
        }
    }

    /// The DOFs ahead of this run's front wheel without a column (up to `max`, into `out`):
    /// those its front wheel reaches next (`ColumnCache::missing_ahead`). Call after `prescribed`.
    pub(super) fn columns_ahead(&self, cache: &ColumnCache, max: usize, out: &mut Vec<usize>) {
        let m = self.model;
        let front = m.contact_wheels.iter().filter(|&&w| self.nfun[w] > 0).map(|&w| self.elem[w]).max();
        match front {
            Some(e) => cache.missing_ahead(&m.layout.surface, e, max, out),
            None => out.clear(),
        }
    }

    /// After the solve (the lane holds this member's u*): the vehicle predictor, the
    /// flexibility G, the predicted penetrations and the contact Newton for this member's forces.
    #[inline(never)]
    pub(super) fn contact(&mut self, t: f64, step: usize, infra: InfraContact<'_>, lane: LaneRef<'_>) -> Result<()> {
        let model = self.model;
        let spec = &model.spec;
        let InfraContact { cache, fact, flex } = infra;
        let LaneRef { x: rhs, k, m } = lane;
        self.vehicles.predict(model, &self.nm);
        // Flexibility G and predicted penetrations δ*.
        let cw = &model.contact_wheels;
        let (funcs, nfun) = (&self.funcs, &self.nfun);
        for (ci, &w) in cw.iter().enumerate() {
            if nfun[w] > 0 {
                cache.ensure_ahead(&model.layout.surface, self.elem[w], fact);
            }
            let x = model.wheel_x(w, t);
            let r = model.profile.at(x, &mut self.hints[w]);
            let us: f64 = funcs[w][..nfun[w]].iter().map(|&(d, c)| c * rhs[d * k + m]).sum();
            self.d_star[ci] = us + r - self.vehicles.predicted(model.wheels[w].z_dof.unwrap());
        }
        // G = Bᵀ K̂_I⁻¹ B (shared with the previous member when its wheels sit on the same
        // functionals: same speed and train) + Eᵀ K̂_V⁻¹ E (this member's vehicles).
        if !flex.matches(cw, funcs, nfun) {
            flex.compute(cw, funcs, nfun, cache);
        }
        for (ci, &wi) in cw.iter().enumerate() {
            let zi = model.wheels[wi].z_dof.unwrap();
            for (cj, &wj) in cw.iter().enumerate() {
                let mut gij = flex.g[(ci, cj)];
                let zj = model.wheels[wj].z_dof.unwrap();
                if model.wheels[wi].vehicle == model.wheels[wj].vehicle {
                    let v = model.wheels[wi].vehicle;
                    let s = model.z_start[v];
                    gij += self.vehicles.flexibility(v, zi - s, zj - s);
                }
                self.g[(ci, cj)] = gij;
            }
        }
        let sol = self.newton.solve(
            &model.law,
            &self.g,
            &self.d_star,
            &mut self.f,
            self.newton_tol,
            spec.solver.newton_max_iterations,
        );
        let forces_finite = self.f.iter().all(|x| x.is_finite());
        if !sol.converged || !forces_finite {
            let w = cw.get(sol.worst).copied().unwrap_or(0);
            let why = if sol.residual.is_nan() || !forces_finite {
                let d = self.d_star.get(sol.worst).copied().unwrap_or(f64::NAN);
                format!("non-finite contact residual (predicted penetration δ* = {d:e} m): the coupled state diverged before this step's contact solve \
                         (likely causes: an irregularity, contact stiffness or load far outside the physical range, or a time step \
                         too coarse for the contact dynamics)")
            } else {
                format!("contact Newton did not converge in {} iterations (residual {:.3e} N > tolerance {:.3e} N); likely causes: a time step too coarse \
                         for the contact dynamics or an irregularity far outside the physical range (a smaller dt_s or a smoother irregularity may help)",
                        spec.solver.newton_max_iterations, sol.residual, self.newton_tol)
            };
            return Err(TtbiError::Divergence(format!("at t = {t:.6} s (step {step}), wheelset {w}: {why}")));
        }
        self.it_total += sol.iterations;
        self.it_max = self.it_max.max(sol.iterations);
        // Loss of contact, counted on every step (not only recorded ones).
        let mut any = false;
        for (ci, &w) in cw.iter().enumerate() {
            self.f_all[w] = self.f[ci];
            if self.f[ci] <= 0.0 {
                self.loss_steps[w] += 1;
                any = true;
            }
        }
        if any {
            self.loss_any_steps += 1;
        }
        Ok(())
    }

    /// Every (DOF, coefficient × force) of this member's contact correction u −= K̂⁻¹ B f.
    pub(super) fn for_each_correction(&self, mut out: impl FnMut(usize, f64)) {
        for (ci, &w) in self.model.contact_wheels.iter().enumerate() {
            let fc = self.f[ci];
            if fc == 0.0 {
                continue;
            }
            for &(d, c) in &self.funcs[w][..self.nfun[w]] {
                out(d, c * fc);
            }
        }
    }

    /// End of a step (the infrastructure is updated): vehicle correction z = z* + K̂_V⁻¹ E f,
    /// the vehicles' Newmark update, and the record.
    #[inline(never)]
    pub(super) fn finish(&mut self, t: f64, step: usize, st: StateView) -> Result<()> {
        let model = self.model;
        self.vehicles.correct(model, &self.f);
        if let Some(i) = self.vehicles.update(&self.nm) {
            let v = model.z_start.iter().rposition(|&s| s <= i).unwrap_or(0);
            let w = model.wheels.iter().position(|wh| wh.vehicle == v).unwrap_or(0);
            return Err(TtbiError::Divergence(format!(
                "at t = {t:.6} s (step {step}), wheelset {w}: non-finite state of vehicle {v} (DOF {}): the run diverged (likely causes: a vehicle \
                 stiffness, damping or mass far outside the physical range, or a contact force that grew without bound)",
                i - model.z_start[v])));
        }
        for (w, x) in self.step_x.iter_mut().enumerate() {
            *x = model.wheel_x(w, t);
        }
        self.peaks.step(t, self.nm.dt, &self.probes, st, &self.f_all, &self.step_x, &self.vehicles.za);
        if step % model.spec.solver.record_every == 0 {
            self.record(t, st)?;
        }
        Ok(())
    }

    /// A model built for streaming (`output.streamed`) whose records are not streamed: it would
    /// hold them unguarded (refused, `UNSTREAMED`).
    pub(super) fn unstreamed(&self) -> bool {
        self.model.spec.output.streamed && self.stream.is_none()
    }

    /// Stream this run's records to `sink` from now on, a chunk at a time (recorder.rs).
    pub(super) fn stream_to(&mut self, sink: Sink<'a>) -> Result<()> {
        self.stream = Some(Stream::start(&mut self.rec, sink)?);
        Ok(())
    }

    fn record(&mut self, t: f64, st: StateView) -> Result<()> {
        let model = self.model;
        for w in 0..model.wheels.len() {
            let x = model.wheel_x(w, t);
            self.wx[w] = x;
            self.irr[w] = model.profile.at(x, &mut self.hints[w]);
            self.rail[w] = st.apply(&self.funcs[w][..self.nfun[w]], st.u);
        }
        let wheels = WheelSample { force: &self.f_all, rail: &self.rail, irregularity: &self.irr, x: &self.wx };
        let vh = &self.vehicles;
        self.rec.record(t, &self.probes, st, wheels, [&vh.z, &vh.zv, &vh.za], self.full_field);
        match &mut self.stream {
            Some(s) => s.after_record(&mut self.rec),
            None => Ok(()),
        }
    }

    /// Which sections and deck ends read only DOFs that stay zero until the next call (the
    /// moving window's decks ahead of it and dropped behind it): their peaks take no step once
    /// at rest (peaks.rs, `Peaks::set_still`).
    pub(super) fn set_still(&mut self, section: impl Fn(usize) -> bool, end: impl Fn(usize) -> bool) {
        self.rec.set_still(&self.probes, &section, &end);
        self.peaks.set_still(section, end);
    }

    /// The sections and deck ends this run records (the moving window continues them).
    pub(super) fn probes(&self) -> &Probes {
        &self.probes
    }

    /// x (m) of the rearmost interacting wheel at time t.
    pub(super) fn x_rear(&self, t: f64) -> f64 {
        self.model.contact_wheels.iter().map(|&w| self.model.wheel_x(w, t)).fold(f64::INFINITY, f64::min)
    }

    /// The contact wheelset nearest to x (m) at time t (for messages).
    pub(super) fn wheel_near(&self, x: f64, t: f64) -> usize {
        let m = self.model;
        (0..m.wheels.len())
            .min_by(|&a, &b| (m.wheel_x(a, t) - x).abs().total_cmp(&(m.wheel_x(b, t) - x).abs()))
            .unwrap_or(0)
    }

    pub(super) fn into_output(self, shared: &Shared, stepping_s: f64, ensemble_size: usize) -> RunOutput {
        let model = self.model;
        let mut dof_names = Vec::new();
        let mut body_dofs = Vec::new();
        for (iv, vm) in model.vehicles.iter().enumerate() {
            for nme in &vm.dof_names {
                dof_names.push(format!("vehicle{iv}.{nme}"));
            }
            if let Some(b) = vm.body_dof {
                body_dofs.push(model.z_start[iv] + b);
            }
        }
        RunOutput {
            records: self.rec,
            peaks: self.peaks.finish(|w, t| model.wheel_x(w, t)),
            info: RunInfo {
                n_dof: model.n_dof(),
                n_steps: self.n_steps,
                factor_nnz: shared.fact.factor_nnz(),
                columns_computed: shared.cache.computed,
                columns_max_live: shared.cache.max_live,
                newton_iterations_total: self.it_total,
                newton_iterations_max: self.it_max,
                setup_s: self.setup_s + shared.setup_s,
                stepping_s,
                ensemble_size,
            },
            section_x: self.probes.sections.iter().map(|s| s.x).collect(),
            end_x: self.probes.ends.iter().map(|s| s.x).collect(),
            dof_names,
            body_dofs,
            wheel_offsets: model.wheels.iter().map(|w| w.offset).collect(),
            static_contact_force: self.static_f,
            loss_of_contact_steps: self.loss_steps,
            loss_of_contact_time_s: self.loss_any_steps as f64 * self.nm.dt,
            window: None,
        }
    }
}
