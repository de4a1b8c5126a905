//! Recorders: only the requested outputs are stored, every `record_every` steps. Buffers are
//! reserved up front with `try_reserve`, so a run too long for the memory is an error before
//! it starts, never an abort. A streamed run (`Stream`) holds one chunk of records at a time:
//! every `chunk` records the buffers are handed to a sink (which writes them to a file) and
//! the recorder starts an empty chunk, so its memory is one chunk whatever the run's length.
use crate::error::{Result, TtbiError};
use crate::fe::layout::Functional;

pub struct Section {
    pub x: f64,
    pub disp: Functional,
    /// Slope dw/dx (rad).
    pub rotation: Functional,
    pub moment: Functional,
    pub shear: Functional,
}

#[derive(Default)]
pub struct Records {
    /// Records held (since the last chunk was handed over, when streamed).
    pub n_rec: usize,
    /// Values per record of each kind, as reserved: per wheel, section, deck end, vehicle DOF,
    /// and infrastructure DOF of the full field (0 = not recorded).
    widths: [usize; 5],
    pub t: Vec<f64>,
    /// (n_rec × n_wheels), N, compression positive.
    pub contact_force: Vec<f64>,
    /// Running-surface displacement under each wheel (m).
    pub rail_displacement: Vec<f64>,
    /// Irregularity under each wheel (m).
    pub irregularity: Vec<f64>,
    pub wheel_x: Vec<f64>,
    /// Deck sections (n_rec × n_sections): m, m/s, m/s², N m (sagging positive), N.
    pub section_disp: Vec<f64>,
    pub section_vel: Vec<f64>,
    pub section_acc: Vec<f64>,
    pub section_moment: Vec<f64>,
    pub section_shear: Vec<f64>,
    /// Deck slope at the sections (n_rec × n_sections), rad.
    pub section_rotation: Vec<f64>,
    /// Both ends of every deck (n_rec × 2 n_decks): displacement (m) and rotation (rad).
    pub end_disp: Vec<f64>,
    pub end_rotation: Vec<f64>,
    /// Vehicle DOFs (n_rec × n_z).
    pub z: Vec<f64>,
    pub z_vel: Vec<f64>,
    pub z_acc: Vec<f64>,
    /// Optional full infrastructure field (n_rec × n_dof): displacement and velocity.
    pub full_u: Vec<f64>,
    pub full_v: Vec<f64>,
    /// The sections and deck ends whose DOFs are all exactly zero until said otherwise
    /// (`set_still`: the moving window's decks ahead of it or dropped behind it), with the values
    /// their functionals give then (disp, moment, shear, rotation; disp, rotation): recorded
    /// without reading the state, the same bits. Empty: none.
    still_sections: Vec<Option<[f64; 4]>>,
    still_ends: Vec<Option<[f64; 2]>>,
}

/// A functional's value on a state that is exactly +0 at every DOF it reads: the same products
/// and sum as `apply` there.
fn at_rest(fun: &Functional) -> f64 {
    fun.iter().map(|&(_, c)| c * 0.0).sum()
}

/// One recorded history moved out of a recorder: its name in the run's output, its values per
/// record (None for the time, a 1-D history; a width may be 0, e.g. no vehicle DOFs under moving
/// forces) and its values, record after record.
pub type History = (&'static str, Option<usize>, Vec<f64>);

#[inline]
pub fn apply(fun: &Functional, x: &[f64]) -> f64 {
    fun.iter().map(|&(d, c)| c * x[d]).sum()
}

/// One run's infrastructure state inside the interleaved states of an ensemble: DOF i of this
/// run is at i·k + m (k = 1, m = 0 for a run alone).
#[derive(Clone, Copy)]
pub struct StateView<'a> {
    pub u: &'a [f64],
    pub v: &'a [f64],
    pub a: &'a [f64],
    pub k: usize,
    pub m: usize,
}

impl StateView<'_> {
    #[inline]
    pub fn apply(&self, fun: &[(usize, f64)], x: &[f64]) -> f64 {
        fun.iter().map(|&(d, c)| c * x[d * self.k + self.m]).sum()
    }
}

/// Where the infrastructure is recorded: the output sections, and both ends of every deck
/// (displacement and rotation only).
pub struct Probes {
    pub sections: Vec<Section>,
    pub ends: Vec<Section>,
}

/// What is recorded of the wheels at one instant, one entry per wheel: contact force (N),
/// rail displacement under the wheel (m), irregularity (m) and position x (m).
pub struct WheelSample<'a> {
    pub force: &'a [f64],
    pub rail: &'a [f64],
    pub irregularity: &'a [f64],
    pub x: &'a [f64],
}

/// Values (f64) per record: the time, 4 per wheel (force, rail displacement, irregularity, x),
/// 6 per section, 2 per deck end, 3 per vehicle DOF, and 2 per DOF of the full field. The one
/// rule for the record's size: the buffers reserved here, and the model's `record_bytes`
/// (the run-size guard, `ttbi.resolve`).
pub fn values_per_record(n_w: usize, n_s: usize, n_ends: usize, n_z: usize, n_full: usize) -> usize {
    1 + 4 * n_w + 6 * n_s + 2 * n_ends + 3 * n_z + 2 * n_full
}

impl Records {
    /// One record at time t: the infrastructure state `st` at the probes, the wheels, the
    /// vehicle state [z, ż, z̈], and the whole field when `full`.
    pub fn record(&mut self, t: f64, probes: &Probes, st: StateView, wheels: WheelSample, z: [&[f64]; 3], full: bool) {
        let (sections, ends) = (&probes.sections, &probes.ends);
        let WheelSample { force: f, rail, irregularity: irr, x: wx } = wheels;
        let [z, zv, za] = z;
        self.n_rec += 1;
        self.t.push(t);
        self.contact_force.extend_from_slice(f);
        self.rail_displacement.extend_from_slice(rail);
        self.irregularity.extend_from_slice(irr);
        self.wheel_x.extend_from_slice(wx);
        for (i, s) in sections.iter().enumerate() {
            if let Some(&Some([d, m, q, r])) = self.still_sections.get(i) {
                self.section_disp.push(d);
                self.section_vel.push(d);
                self.section_acc.push(d);
                self.section_moment.push(m);
                self.section_shear.push(q);
                self.section_rotation.push(r);
                continue;
            }
            self.section_disp.push(st.apply(&s.disp, st.u));
            self.section_vel.push(st.apply(&s.disp, st.v));
            self.section_acc.push(st.apply(&s.disp, st.a));
            self.section_moment.push(st.apply(&s.moment, st.u));
            self.section_shear.push(st.apply(&s.shear, st.u));
            self.section_rotation.push(st.apply(&s.rotation, st.u));
        }
        for (i, s) in ends.iter().enumerate() {
            if let Some(&Some([d, r])) = self.still_ends.get(i) {
                self.end_disp.push(d);
                self.end_rotation.push(r);
                continue;
            }
            self.end_disp.push(st.apply(&s.disp, st.u));
            self.end_rotation.push(st.apply(&s.rotation, st.u));
        }
        self.z.extend_from_slice(z);
        self.z_vel.extend_from_slice(zv);
        self.z_acc.extend_from_slice(za);
        if full {
            self.full_u.extend(st.u.iter().skip(st.m).step_by(st.k));
            self.full_v.extend(st.v.iter().skip(st.m).step_by(st.k));
        }
    }
    /// Which sections and deck ends of `probes` read DOFs that are all exactly +0 (u, v and a)
    /// until the next call: they are recorded as such without reading the state (on a long line
    /// in the moving window most decks are ahead of it or dropped behind it: reading their
    /// functionals was 5 % of a 256-span passage).
    pub fn set_still(&mut self, probes: &Probes, section: impl Fn(usize) -> bool, end: impl Fn(usize) -> bool) {
        self.still_sections = (probes.sections.iter().enumerate())
            .map(|(i, s)| {
                section(i).then(|| [at_rest(&s.disp), at_rest(&s.moment), at_rest(&s.shear), at_rest(&s.rotation)])
            })
            .collect();
        self.still_ends = (probes.ends.iter().enumerate())
            .map(|(i, s)| end(i).then(|| [at_rest(&s.disp), at_rest(&s.rotation)]))
            .collect();
    }

    /// Reserve every buffer for `n_rec` records (so recording never reallocates); an
    /// allocation failure or a size overflow is an error naming the size asked for.
    pub fn reserve(
        &mut self,
        n_rec: usize,
        n_w: usize,
        n_s: usize,
        n_ends: usize,
        n_z: usize,
        n_full: usize,
    ) -> Result<()> {
        self.widths = [n_w, n_s, n_ends, n_z, n_full];
        let per_rec = values_per_record(n_w, n_s, n_ends, n_z, n_full);
        let too_big = || {
            TtbiError::InvalidInput(format!(
            "the recorded histories need {n_rec} records × {per_rec} values ({:.3e} bytes), more than can be allocated: \
             raise solver.record_every, shorten the run or turn off output.full_field", n_rec as f64 * per_rec as f64 * 8.0))
        };
        let sized = |len: usize| n_rec.checked_mul(len).ok_or_else(too_big);
        let (nw, ns, ne, nz, nf) = (sized(n_w)?, sized(n_s)?, sized(n_ends)?, sized(n_z)?, sized(n_full)?);
        self.t.try_reserve_exact(n_rec).map_err(|_| too_big())?;
        for v in [&mut self.contact_force, &mut self.rail_displacement, &mut self.irregularity, &mut self.wheel_x] {
            v.try_reserve_exact(nw).map_err(|_| too_big())?;
        }
        for v in [
            &mut self.section_disp,
            &mut self.section_vel,
            &mut self.section_acc,
            &mut self.section_moment,
            &mut self.section_shear,
            &mut self.section_rotation,
        ] {
            v.try_reserve_exact(ns).map_err(|_| too_big())?;
        }
        for v in [&mut self.end_disp, &mut self.end_rotation] {
            v.try_reserve_exact(ne).map_err(|_| too_big())?;
        }
        for v in [&mut self.z, &mut self.z_vel, &mut self.z_acc] {
            v.try_reserve_exact(nz).map_err(|_| too_big())?;
        }
        for v in [&mut self.full_u, &mut self.full_v] {
            v.try_reserve_exact(nf).map_err(|_| too_big())?;
        }
        Ok(())
    }

    /// Values per record (`values_per_record` of the reserved widths).
    pub fn values_per_record(&self) -> usize {
        let [w, s, e, z, f] = self.widths;
        values_per_record(w, s, e, z, f)
    }

    /// Every history buffer by its name in the run's output (the keys of the bindings'
    /// records dict and of `ttbi.fe.result.FILE_VARIABLES`), with its values per record (None
    /// for the time, a 1-D history).
    fn histories_mut(&mut self) -> [(&'static str, Option<usize>, &mut Vec<f64>); 18] {
        let [w, s, e, z, f] = self.widths.map(Some);
        [
            ("t", None, &mut self.t),
            ("contact_force", w, &mut self.contact_force),
            ("rail_displacement", w, &mut self.rail_displacement),
            ("irregularity", w, &mut self.irregularity),
            ("wheel_x", w, &mut self.wheel_x),
            ("section_displacement", s, &mut self.section_disp),
            ("section_velocity", s, &mut self.section_vel),
            ("section_acceleration", s, &mut self.section_acc),
            ("section_moment", s, &mut self.section_moment),
            ("section_shear", s, &mut self.section_shear),
            ("section_rotation", s, &mut self.section_rotation),
            ("deck_end_displacement", e, &mut self.end_disp),
            ("deck_end_rotation", e, &mut self.end_rotation),
            ("vehicle_displacement", z, &mut self.z),
            ("vehicle_velocity", z, &mut self.z_vel),
            ("vehicle_acceleration", z, &mut self.z_acc),
            ("full_displacement", f, &mut self.full_u),
            ("full_velocity", f, &mut self.full_v),
        ]
    }

    /// The histories held, moved out (`histories_mut`: name, values per record, values), the
    /// full field only when it is recorded, and how many records they hold. Leaves the recorder
    /// empty (no records, no buffers).
    pub fn take_histories(&mut self) -> (usize, Vec<History>) {
        let full = self.widths[4] > 0;
        let n = std::mem::take(&mut self.n_rec);
        let out = self
            .histories_mut()
            .into_iter()
            .filter(|(name, _, _)| full || !name.starts_with("full_"))
            .map(|(name, w, v)| (name, w, std::mem::take(v)))
            .collect();
        (n, out)
    }

    /// Buffers for `chunk` records, keeping those held: a new reservation at the same widths
    /// (the old buffers, and whatever capacity they had beyond, given back).
    fn rechunk(&mut self, chunk: usize) -> Result<()> {
        let [w, s, e, z, f] = self.widths;
        let mut fresh = Records::default();
        fresh.reserve(chunk, w, s, e, z, f)?;
        for ((_, _, to), (_, _, from)) in fresh.histories_mut().into_iter().zip(self.histories_mut()) {
            to.extend_from_slice(from);
        }
        fresh.n_rec = self.n_rec;
        fresh.still_sections = std::mem::take(&mut self.still_sections);
        fresh.still_ends = std::mem::take(&mut self.still_ends);
        *self = fresh;
        Ok(())
    }
}

/// Bytes of recorded values per chunk a streamed run hands over at once (a few MB: large
/// enough that the file is written in few, well-compressed pieces, small against the model).
pub const STREAM_CHUNK_BYTES: usize = 4 << 20;

/// Records per chunk of a streamed run: `STREAM_CHUNK_BYTES` of records, at least one.
pub fn chunk_records(values_per_record: usize) -> usize {
    (STREAM_CHUNK_BYTES / (8 * values_per_record.max(1))).max(1)
}

/// Where a streamed run's chunks go: each full chunk of records (moved out of the recorder,
/// `Records::take_histories`); an error stops the run with it.
pub type Sink<'a> = Box<dyn FnMut(&mut Records) -> Result<()> + 'a>;

/// A streamed recorder's hand-over: every `chunk` records to the sink, then an empty chunk.
pub struct Stream<'a> {
    pub chunk: usize,
    sink: Sink<'a>,
}

impl<'a> Stream<'a> {
    /// Streaming `rec` from now on: the records it holds are kept (they are the first chunk's),
    /// its buffers sized for one chunk (the reservation for the whole run given back).
    pub fn start(rec: &mut Records, sink: Sink<'a>) -> Result<Stream<'a>> {
        let chunk = chunk_records(rec.values_per_record()).max(rec.n_rec);
        rec.rechunk(chunk)?;
        Ok(Stream { chunk, sink })
    }

    /// After a record: a full chunk goes to the sink, and the recorder starts the next one.
    pub fn after_record(&mut self, rec: &mut Records) -> Result<()> {
        if rec.n_rec >= self.chunk {
            (self.sink)(rec)?;
            rec.rechunk(self.chunk)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_still_section_is_recorded_as_its_functionals_read_at_rest() {
        // Two sections, the second still: its record must be the bits `apply` gives on a state
        // that is +0 where it reads (negative coefficients give −0 products; their sum is what
        // the sum of the products gives), the first read from the state as always.
        let f = |c: &[(usize, f64)]| c.to_vec();
        let sec = |o: usize| Section {
            x: 0.0,
            disp: f(&[(o, -1.0)]),
            rotation: f(&[(o, 0.5), (o + 1, -0.5)]),
            moment: f(&[(o, -2.0), (o + 1, -3.0)]),
            shear: f(&[(o + 1, 4.0)]),
        };
        let end = Section { x: 0.0, disp: f(&[(2, -1.0)]), rotation: f(&[(3, -1.0)]), moment: f(&[]), shear: f(&[]) };
        let probes = Probes { sections: vec![sec(0), sec(2)], ends: vec![end] };
        let u = [1e-3, 2e-3, 0.0, 0.0];
        let st = StateView { u: &u, v: &u, a: &u, k: 1, m: 0 };
        let wheels = || WheelSample { force: &[], rail: &[], irregularity: &[], x: &[] };
        let (mut held, mut still) = (Records::default(), Records::default());
        still.set_still(&probes, |i| i == 1, |_| true);
        for r in [&mut held, &mut still] {
            r.record(0.0, &probes, st, wheels(), [&[], &[], &[]], false);
        }
        for (a, b) in held.histories_mut().into_iter().zip(still.histories_mut()) {
            let bits = |v: &Vec<f64>| v.iter().map(|x| x.to_bits()).collect::<Vec<u64>>();
            assert_eq!(bits(a.2), bits(b.2), "{}", a.0);
        }
    }

    #[test]
    fn record_buffers_too_large_are_an_error_not_an_abort() {
        // A size overflow (n_rec × values per record beyond usize) and an allocation the
        // address space cannot hold (2^40 records × 16 wheels × 8 B = 128 TiB) both come back
        // as an InvalidInput naming the fix; a normal size reserves exactly.
        let mut r = Records::default();
        assert!(
            matches!(r.reserve(usize::MAX / 2, 16, 3, 2, 40, 0), Err(TtbiError::InvalidInput(m)) if m.contains("record_every"))
        );
        let mut r = Records::default();
        assert!(matches!(r.reserve(1 << 40, 16, 3, 2, 40, 0), Err(TtbiError::InvalidInput(_))));
        let mut r = Records::default();
        r.reserve(100, 16, 3, 2, 40, 2778).unwrap();
        assert!(r.contact_force.capacity() >= 1600 && r.full_u.capacity() >= 277_800);
    }

    #[test]
    fn a_streamed_recorder_hands_over_every_chunk_and_holds_one() {
        // 1 wheel, 1 vehicle DOF, no sections: 8 values per record. The chunks handed over and
        // the tail held, concatenated, are the records of the same recorder held whole.
        let probes = Probes { sections: vec![], ends: vec![] };
        let u = [0.0; 2];
        let st = StateView { u: &u, v: &u, a: &u, k: 1, m: 0 };
        let put = |r: &mut Records, i: usize| {
            let x = i as f64;
            let w = WheelSample { force: &[x], rail: &[-x], irregularity: &[0.5 * x], x: &[2.0 * x] };
            r.record(x * 1e-3, &probes, st, w, [&[x + 1.0], &[x + 2.0], &[x + 3.0]], false);
        };
        let mut held = Records::default();
        held.reserve(1000, 1, 0, 0, 1, 0).unwrap();
        let mut rec = Records::default();
        rec.reserve(1000, 1, 0, 0, 1, 0).unwrap();
        put(&mut held, 0);
        put(&mut rec, 0);
        let mut chunks: Vec<(usize, Vec<History>)> = Vec::new();
        {
            let mut stream = Stream::start(
                &mut rec,
                Box::new(|r: &mut Records| {
                    chunks.push(r.take_histories());
                    Ok(())
                }),
            )
            .unwrap();
            assert_eq!(stream.chunk, STREAM_CHUNK_BYTES / 64);
            assert!(rec.t.capacity() == stream.chunk && rec.t.len() == 1, "one chunk reserved, the first record kept");
            for i in 1..150_000 {
                put(&mut held, i);
                put(&mut rec, i);
                stream.after_record(&mut rec).unwrap();
                assert!(rec.n_rec < stream.chunk && rec.contact_force.capacity() == stream.chunk);
            }
        }
        chunks.push(rec.take_histories());
        let (n_held, whole) = held.take_histories();
        assert_eq!(chunks.iter().map(|c| c.0).sum::<usize>(), n_held);
        assert_eq!(chunks.len(), n_held.div_ceil(STREAM_CHUNK_BYTES / 64));
        for (k, (name, width, values)) in whole.iter().enumerate() {
            let joined: Vec<f64> = chunks.iter().flat_map(|c| c.1[k].2.iter().copied()).collect();
            assert_eq!((chunks[0].1[k].0, chunks[0].1[k].1), (*name, *width));
            assert_eq!(&joined, values, "{name}");
        }
    }

    #[test]
    fn a_sink_error_stops_the_stream() {
        let mut rec = Records::default();
        rec.reserve(10, 0, 0, 0, 0, 0).unwrap();
        rec.t.push(0.0);
        rec.n_rec = 1;
        let mut stream =
            Stream::start(&mut rec, Box::new(|_: &mut Records| Err(TtbiError::Interrupted("sink".into())))).unwrap();
        let mut err = None;
        for i in 1..=stream.chunk {
            rec.t.push(i as f64);
            rec.n_rec += 1;
            if let Err(e) = stream.after_record(&mut rec) {
                err = Some((i, e));
                break;
            }
        }
        assert!(matches!(err, Some((i, TtbiError::Interrupted(_))) if i == stream.chunk - 1));
    }

    #[test]
    fn a_streamed_run_records_what_the_held_run_holds_bit_for_bit() {
        // A sprung mass over a bare deck, every step recorded with the full field (so that a
        // chunk is a few hundred records): the stepper's chunks and tail, concatenated, against
        // the same run held whole, every value's bits; the every-step peaks the same.
        use crate::fe::model::Model;
        let sprung = r#"{"type": "sprung_mass", "mass_kg": 5750, "stiffness_N_per_m": 1.595e6, "damping_Ns_per_m": 1e4, "wheel_mass_kg": 700, "length_m": 0}"#;
        let model = Model::build(crate::testing::bare_deck_spec(sprung, "hertz", 0.02, 3.0)).unwrap();
        let mut held = crate::fe::stepper::run(&model, true, &mut |_, _| true).unwrap();
        let chunk = chunk_records(held.records.values_per_record());
        let mut chunks: Vec<(usize, Vec<History>)> = Vec::new();
        let mut tail = crate::fe::stepper::run_streamed(
            &model,
            true,
            Box::new(|r: &mut Records| {
                chunks.push(r.take_histories());
                Ok(())
            }),
            &mut |_, _| true,
        )
        .unwrap();
        chunks.push(tail.records.take_histories());
        let (n, whole) = held.records.take_histories();
        assert!(
            chunks.len() >= 3 && chunks[..chunks.len() - 1].iter().all(|c| c.0 == chunk),
            "{:?} of {chunk}",
            chunks.iter().map(|c| c.0).collect::<Vec<_>>()
        );
        assert_eq!(chunks.iter().map(|c| c.0).sum::<usize>(), n);
        for (k, (name, _, values)) in whole.iter().enumerate() {
            let joined: Vec<u64> = chunks.iter().flat_map(|c| c.1[k].2.iter().map(|x| x.to_bits())).collect();
            assert_eq!(joined, values.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), "{name}");
        }
        assert_eq!(format!("{:?}", held.peaks.contact), format!("{:?}", tail.peaks.contact));
    }
}
