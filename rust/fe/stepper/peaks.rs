//! Peaks between the samples: the extremes of every output the summary and the checks read,
//! tracked on every time step (whatever `record_every` is) from the method's own motion.
//!
//! Displacement-like quantities q = L·u (section deflection, rotation and moment, deck-end
//! displacement and rotation; L a functional of the DOFs, so q̇ = L·v): within a step Newmark
//! moves with the constant acceleration ā = (q̇_{n+1} − q̇_n)/Δt (= (q̈_n + q̈_{n+1})/2 for
//! average acceleration, γ = ½), q(τ) = q_n + q̇_n τ + ½ ā τ², which for β = ¼, γ = ½ is the
//! cubic Hermite through both ends' values and rates. Where q̇ changes sign inside the step the
//! extreme is q_n − q̇_n² / (2ā), at τ = −q̇_n / ā.
//!
//! Accelerations and contact forces have no such interpolant (the method holds ā constant over
//! the step; the contact force follows the contact law): their extremes are every step's
//! samples, refined by the parabola through the extreme sample and its two neighbours (vertex
//! y₁ − (y₂ − y₀)² / (8 (y₂ − 2y₁ + y₀)); it moves the sample by at most an eighth of the
//! second difference). Contact forces are unilateral: no parabola through a sample at zero (a
//! kink, not a smooth extreme), and none below zero.
use crate::fe::recorder::{Probes, StateView};

/// Extremes of one quantity over a run and the times (s) they occur.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    pub min: f64,
    pub t_min: f64,
    pub max: f64,
    pub t_max: f64,
}

impl Range {
    fn at(v: f64, t: f64) -> Range {
        Range { min: v, t_min: t, max: v, t_max: t }
    }

    fn offer(&mut self, v: f64, t: f64) {
        if v > self.max {
            (self.max, self.t_max) = (v, t);
        }
        if v < self.min {
            (self.min, self.t_min) = (v, t);
        }
    }
}

/// A displacement-like quantity followed through Newmark's in-step motion.
#[derive(Clone, Copy, Debug)]
pub struct Motion {
    q: f64,
    rate: f64,
    pub range: Range,
}

impl Motion {
    pub fn start(q: f64, rate: f64, t: f64) -> Motion {
        Motion { q, rate, range: Range::at(q, t) }
    }

    /// The step ending at time t (of length dt) with value q and rate `rate`.
    pub fn step(&mut self, q: f64, rate: f64, t: f64, dt: f64) {
        let (q0, r0) = (self.q, self.rate);
        if (r0 > 0.0 && rate < 0.0) || (r0 < 0.0 && rate > 0.0) {
            let abar = (rate - r0) / dt;
            let tau = -r0 / abar;
            self.range.offer(q0 - r0 * r0 / (2.0 * abar), t - dt + tau);
        }
        self.range.offer(q, t);
        (self.q, self.rate) = (q, rate);
    }

    /// Whether a step with value and rate zero (either sign) changes nothing: value and rate
    /// are zero now (no sign change of the rate inside the step) and the range holds zero.
    fn at_rest(&self) -> bool {
        self.q == 0.0 && self.rate == 0.0 && self.range.min <= 0.0 && self.range.max >= 0.0
    }
}

/// A quantity sampled every step, its extremes refined by the parabola through the extreme
/// sample and its neighbours.
#[derive(Clone, Copy, Debug)]
pub struct Sampled {
    y0: f64,
    y1: f64,
    /// Samples in (y0, y1): 0, 1 or 2 (fewer after a gap).
    n: u8,
    unilateral: bool,
    /// Whether extremes between samples are sought (false for a prescribed load, `exact`).
    refine: bool,
    pub range: Option<Range>,
}

impl Sampled {
    pub fn new(unilateral: bool) -> Sampled {
        Sampled { y0: 0.0, y1: 0.0, n: 0, unilateral, refine: true, range: None }
    }

    /// A quantity known between its samples, its extremes the samples' (a moving force's load:
    /// constant, or taken up and given back over a laid track's ramp, whose plateau a parabola
    /// through its corner would overshoot).
    pub fn exact() -> Sampled {
        Sampled { refine: false, ..Sampled::new(false) }
    }

    /// A sample y at time t, dt after the previous one (when there is one).
    pub fn step(&mut self, y: f64, t: f64, dt: f64) {
        match &mut self.range {
            None => self.range = Some(Range::at(y, t)),
            Some(r) => r.offer(y, t),
        }
        if self.refine && self.n == 2 {
            let (y0, y1) = (self.y0, self.y1);
            let c = y - 2.0 * y1 + y0;
            let kink = self.unilateral && (y0 <= 0.0 || y1 <= 0.0 || y <= 0.0);
            let local_max = y1 >= y0 && y1 >= y && c < 0.0;
            let local_min = y1 <= y0 && y1 <= y && c > 0.0;
            if !kink && (local_max || local_min) {
                let s = -(y - y0) / (2.0 * c); // in [-1/2, 1/2] steps from the middle sample
                let mut vertex = y1 - (y - y0) * (y - y0) / (8.0 * c);
                if self.unilateral {
                    vertex = vertex.max(0.0); // below zero the wheel has left the rail: the force is 0
                }
                if let Some(r) = &mut self.range {
                    r.offer(vertex, t - dt + s * dt);
                }
            }
        }
        (self.y0, self.y1) = (self.y1, y);
        self.n = (self.n + 1).min(2);
    }

    /// Whether a sample zero (either sign) changes nothing: the last two samples are zero (the
    /// parabola through them and it has no vertex) and the range holds zero.
    fn at_rest(&self) -> bool {
        self.n == 2 && self.y0 == 0.0 && self.y1 == 0.0 && self.range.is_some_and(|r| r.min <= 0.0 && r.max >= 0.0)
    }

    /// No sample for a while (e.g. the wheel is off the decks): no parabola across the gap.
    pub fn gap(&mut self) {
        self.n = 0;
    }
}

/// Per deck section: deflection, rotation, moment (in-step motion) and acceleration (sampled).
#[derive(Clone, Copy, Debug)]
pub struct SectionPeaks {
    pub disp: Motion,
    pub rotation: Motion,
    pub moment: Motion,
    pub acc: Sampled,
}

impl SectionPeaks {
    fn at_rest(&self) -> bool {
        self.disp.at_rest() && self.rotation.at_rest() && self.moment.at_rest() && self.acc.at_rest()
    }
}

/// Whether a section's or deck end's DOFs are known to stay exactly zero (the moving window:
/// decks ahead of it, and dropped behind it): `Moving`, or `Still` (its trackers stepped with
/// zeros until they are at rest), or `Resting` (at rest: a step with its values, all zero,
/// would change nothing, so it is not taken).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Rest {
    Moving,
    Still,
    Resting,
}

/// Every tracked extreme of one run.
pub struct Peaks {
    pub sections: Vec<SectionPeaks>,
    /// Both ends of every deck: displacement and rotation.
    pub end_disp: Vec<Motion>,
    pub end_rotation: Vec<Motion>,
    /// Contact force of every wheel (N): everywhere, and while the wheel is over a deck.
    pub contact: Vec<Sampled>,
    pub contact_on_deck: Vec<Sampled>,
    /// Vehicle DOF accelerations.
    pub vehicle_acc: Vec<Sampled>,
    /// x (m) of each wheel when its on-deck contact force was least and largest (`finish`).
    pub contact_on_deck_x: Vec<[f64; 2]>,
    /// Every deck's (x start, largest x end of the decks starting at or before it), by start.
    decks: Vec<(f64, f64)>,
    /// Per section and per deck end: whether its DOFs stay zero (`set_still`).
    rest_sections: Vec<Rest>,
    rest_ends: Vec<Rest>,
}

impl Peaks {
    /// The trackers, started from the state at t = 0; `decks`: each deck's (x start, x end) (m).
    pub fn start(probes: &Probes, st: StateView, decks: Vec<(f64, f64)>, n_wheels: usize, n_z: usize) -> Peaks {
        let motion = |f: &[(usize, f64)]| Motion::start(st.apply(f, st.u), st.apply(f, st.v), 0.0);
        let sections = probes
            .sections
            .iter()
            .map(|s| SectionPeaks {
                disp: motion(&s.disp),
                rotation: motion(&s.rotation),
                moment: motion(&s.moment),
                acc: Sampled::new(false),
            })
            .collect();
        let mut decks = decks;
        decks.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut reach = f64::NEG_INFINITY;
        for d in decks.iter_mut() {
            reach = reach.max(d.1);
            d.1 = reach;
        }
        Peaks {
            sections,
            rest_sections: vec![Rest::Moving; probes.sections.len()],
            rest_ends: vec![Rest::Moving; probes.ends.len()],
            end_disp: probes.ends.iter().map(|s| motion(&s.disp)).collect(),
            end_rotation: probes.ends.iter().map(|s| motion(&s.rotation)).collect(),
            contact: vec![Sampled::new(true); n_wheels],
            contact_on_deck: vec![Sampled::new(true); n_wheels],
            vehicle_acc: vec![Sampled::new(false); n_z],
            contact_on_deck_x: Vec::new(),
            decks,
        }
    }

    /// Which sections and deck ends read only DOFs that stay exactly zero from now until the
    /// next call (`still_section(i)`, `still_end(i)`): their trackers take zeros until at rest,
    /// and from then on no step (it would change nothing; the same extremes bit for bit).
    pub fn set_still(&mut self, still_section: impl Fn(usize) -> bool, still_end: impl Fn(usize) -> bool) {
        let set = |r: &mut Rest, still: bool| {
            *r = match (still, *r) {
                (false, _) => Rest::Moving,
                (true, Rest::Moving) => Rest::Still,
                (true, kept) => kept,
            }
        };
        self.rest_sections.iter_mut().enumerate().for_each(|(i, r)| set(r, still_section(i)));
        self.rest_ends.iter_mut().enumerate().for_each(|(i, r)| set(r, still_end(i)));
    }

    /// Whether x (m) is on a deck (its start ≤ x ≤ its end).
    fn on_deck(&self, x: f64) -> bool {
        let i = self.decks.partition_point(|&(a, _)| a <= x);
        i > 0 && self.decks[i - 1].1 >= x
    }

    /// The end of the run: the positions of the on-deck contact extremes, from `wheel_x(w, t)`.
    pub fn finish(mut self, wheel_x: impl Fn(usize, f64) -> f64) -> Peaks {
        self.contact_on_deck_x = (self.contact_on_deck.iter().enumerate())
            .map(|(w, p)| p.range.map_or([f64::NAN; 2], |r| [wheel_x(w, r.t_min), wheel_x(w, r.t_max)]))
            .collect();
        self
    }

    /// The step ending at t (of length dt; dt = 0 for the initial state, which has no motion
    /// before it): the infrastructure state `st` at the probes, every wheel's contact force and
    /// position x (m), the vehicle accelerations.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        t: f64,
        dt: f64,
        probes: &Probes,
        st: StateView,
        force: &[f64],
        wheel_x: &[f64],
        za: &[f64],
    ) {
        let sections = self.sections.iter_mut().zip(&probes.sections).zip(self.rest_sections.iter_mut());
        for ((p, s), rest) in sections {
            if *rest == Rest::Resting {
                continue;
            }
            if dt > 0.0 {
                p.disp.step(st.apply(&s.disp, st.u), st.apply(&s.disp, st.v), t, dt);
                p.rotation.step(st.apply(&s.rotation, st.u), st.apply(&s.rotation, st.v), t, dt);
                p.moment.step(st.apply(&s.moment, st.u), st.apply(&s.moment, st.v), t, dt);
            }
            p.acc.step(st.apply(&s.disp, st.a), t, dt);
            if *rest == Rest::Still && p.at_rest() {
                *rest = Rest::Resting;
            }
        }
        if dt > 0.0 {
            let ends = self.end_disp.iter_mut().zip(self.end_rotation.iter_mut()).zip(&probes.ends);
            for (((pd, pr), s), rest) in ends.zip(self.rest_ends.iter_mut()) {
                if *rest == Rest::Resting {
                    continue;
                }
                pd.step(st.apply(&s.disp, st.u), st.apply(&s.disp, st.v), t, dt);
                pr.step(st.apply(&s.rotation, st.u), st.apply(&s.rotation, st.v), t, dt);
                if *rest == Rest::Still && pd.at_rest() && pr.at_rest() {
                    *rest = Rest::Resting;
                }
            }
        }
        for (w, (&f, &x)) in force.iter().zip(wheel_x).enumerate() {
            self.contact[w].step(f, t, dt);
            if self.on_deck(x) {
                self.contact_on_deck[w].step(f, t, dt);
            } else {
                self.contact_on_deck[w].gap();
            }
        }
        for (p, &a) in self.vehicle_acc.iter_mut().zip(za) {
            p.step(a, t, dt);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::recorder::Section;

    #[test]
    fn in_step_extreme_of_a_constant_acceleration_motion_is_exact() {
        // q(t) = 1 + 2 t − 5 t² (constant acceleration −10): the peak 1.2 at t = 0.2 s, between
        // the samples at 0.15 and 0.25 s; the in-step formula is exact for this motion.
        let q = |t: f64| 1.0 + 2.0 * t - 5.0 * t * t;
        let v = |t: f64| 2.0 - 10.0 * t;
        let mut m = Motion::start(q(0.05), v(0.05), 0.05);
        for t in [0.15, 0.25, 0.35] {
            m.step(q(t), v(t), t, 0.1);
        }
        assert!((m.range.max - 1.2).abs() < 1e-14 && (m.range.t_max - 0.2).abs() < 1e-14, "{:?}", m.range);
        assert_eq!(m.range.min, q(0.35));
    }

    #[test]
    fn still_sections_skip_only_steps_that_change_nothing() {
        // One section and one deck end on DOFs 0..3: moving (a decaying swing that ends at
        // exactly zero), still for a while (the state zero: skipped once at rest), then moving
        // again. The extremes and every tracker's state are those of stepping every step.
        let f = |d: &[(usize, f64)]| d.to_vec();
        let section = |x: f64| Section {
            x,
            disp: f(&[(0, 1.0)]),
            rotation: f(&[(1, -0.5), (2, 0.5)]),
            moment: f(&[(0, -2.0), (1, 1.0), (2, -3.0)]),
            shear: f(&[(2, 1.0)]),
        };
        let probes = Probes { sections: vec![section(1.0)], ends: vec![section(0.0)] };
        let n = 3;
        let st = |t: f64, on: bool| -> [Vec<f64>; 3] {
            let w = 7.0;
            let g = |k: usize, d: usize| {
                let p = (d as f64 + 1.0) * 0.3;
                let z = (w * t + p).sin() * (-0.5 * t).exp();
                [z, w * (w * t + p).cos(), -w * w * z][k] * if on { 1.0 } else { 0.0 }
            };
            [(0..n).map(|d| g(0, d)).collect(), (0..n).map(|d| g(1, d)).collect(), (0..n).map(|d| g(2, d)).collect()]
        };
        fn view(x: &[Vec<f64>; 3]) -> StateView<'_> {
            StateView { u: &x[0], v: &x[1], a: &x[2], k: 1, m: 0 }
        }
        let x0 = st(0.0, true);
        let mut every = Peaks::start(&probes, view(&x0), vec![(0.0, 1.0)], 0, 0);
        let mut skipping = Peaks::start(&probes, view(&x0), vec![(0.0, 1.0)], 0, 0);
        let dt = 0.01;
        for k in 1..400 {
            let t = k as f64 * dt;
            let on = !(100..300).contains(&k);
            if k == 100 || k == 300 {
                skipping.set_still(|_| !on, |_| !on);
            }
            let x = st(t, on);
            every.step(t, dt, &probes, view(&x), &[], &[], &[]);
            skipping.step(t, dt, &probes, view(&x), &[], &[], &[]);
            if k == 299 {
                assert_eq!(skipping.rest_sections[0], Rest::Resting, "at rest while still");
                assert_eq!(skipping.rest_ends[0], Rest::Resting);
            }
        }
        assert_eq!(format!("{:?}", every.sections), format!("{:?}", skipping.sections));
        assert_eq!(format!("{:?}", every.end_disp), format!("{:?}", skipping.end_disp));
        assert_eq!(format!("{:?}", every.end_rotation), format!("{:?}", skipping.end_rotation));
    }

    #[test]
    fn on_deck_is_any_deck_holding_x() {
        let decks = vec![(30.0, 60.0), (0.0, 30.0), (10.0, 12.0), (90.0, 120.0)];
        let probes = Probes { sections: Vec::new(), ends: Vec::new() };
        let st = StateView { u: &[], v: &[], a: &[], k: 1, m: 0 };
        let p = Peaks::start(&probes, st, decks.clone(), 0, 0);
        for x in [-1.0, 0.0, 5.0, 11.0, 30.0, 45.0, 60.0, 60.5, 89.9, 90.0, 120.0, 121.0, f64::NAN] {
            assert_eq!(p.on_deck(x), decks.iter().any(|&(a, b)| x >= a && x <= b), "x = {x}");
        }
    }

    #[test]
    fn parabola_through_the_extreme_sample_recovers_a_parabola_and_skips_contact_kinks() {
        // y = 3 − (t − 0.13)²: samples every 0.1 s; the refined max is the vertex, 3 at 0.13 s.
        let y = |t: f64| 3.0 - (t - 0.13) * (t - 0.13);
        let mut s = Sampled::new(false);
        for k in 0..4 {
            s.step(y(0.1 * k as f64), 0.1 * k as f64, 0.1);
        }
        let r = s.range.unwrap();
        assert!((r.max - 3.0).abs() < 1e-14 && (r.t_max - 0.13).abs() < 1e-12, "{r:?}");
        // A contact force dropping to zero: the minimum stays 0 (no negative parabola vertex),
        // also where the samples stay positive but the parabola through them dips below zero
        // (250, 5.7, 118 kN: vertex −0.4 kN, measured on an under-resolved impact).
        for samples in [[1000.0, 0.0, 0.0, 500.0], [252.0e3, 250.3e3, 5.7e3, 118.3e3]] {
            let mut c = Sampled::new(true);
            for (k, f) in samples.into_iter().enumerate() {
                c.step(f, k as f64 * 0.1, 0.1);
            }
            assert_eq!(c.range.unwrap().min, 0.0);
        }
    }
}
