//! The assembled system: layout, infrastructure matrices, vehicles and wheels.
use nalgebra::DVector;

use crate::error::{invalid, Result};
use crate::fe::assembly::{assemble, Infrastructure};
use crate::fe::contact::{hertz_coefficient, Law};
use crate::fe::deck::{Deck, Mass};
use crate::fe::irregularity::Profile;
use crate::fe::layout::Layout;
use crate::fe::vehicle::VehicleModel;
use crate::spec::{ModelSpec, VehicleSpec};

/// One axle of the train.
#[derive(Debug, Clone)]
pub struct Wheel {
    /// Distance behind the front axle (m).
    pub offset: f64,
    /// Global vehicle DOF of this wheel when it interacts (index into z).
    pub z_dof: Option<usize>,
    /// Index among the interacting wheels.
    pub contact: Option<usize>,
    /// Prescribed downward load (N) for moving forces.
    pub load: f64,
    pub vehicle: usize,
}

/// Half the machine's memory (bytes), the cap on recorded histories; 8 GB if unknown.
fn memory_cap_bytes() -> f64 {
    let total_kb = std::fs::read_to_string("/proc/meminfo").ok().and_then(|s| {
        s.lines()
            .find(|l| l.starts_with("MemTotal:"))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|v| v.parse::<f64>().ok())
    });
    total_kb.map(|kb| 0.5 * kb * 1024.0).unwrap_or(8e9)
}

/// Models built in this process (`_core.build_counts`, for the tests that count builds).
pub static BUILDS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

pub struct Model {
    pub spec: ModelSpec,
    /// The deck the model is built on (its mesh, masses and modes: fe/deck).
    pub deck: Deck,
    pub layout: Layout,
    pub infra: Infrastructure,
    pub vehicles: Vec<VehicleModel>,
    /// First global DOF of every vehicle in z.
    pub z_start: Vec<usize>,
    pub n_z: usize,
    pub wheels: Vec<Wheel>,
    /// Wheel index of every interacting wheel, in contact order.
    pub contact_wheels: Vec<usize>,
    pub law: Law,
    pub profile: Profile,
    pub n_steps: usize,
    /// Static load (N) of every wheel on a rigid rail: the reactions of each vehicle with its
    /// wheels held (prescribed loads for moving forces).
    pub static_wheel_loads: Vec<f64>,
    /// The x range (m) every wheel covers during the run, with one step of margin each side
    /// (the quasi-static start looks half a step back): irregularity samples must cover it.
    pub wheel_travel_m: (f64, f64),
    /// Estimated bytes of the recorded histories.
    pub record_bytes: usize,
}

/// Static reaction (N, upward on the vehicle) at each wheel DOF of a vehicle resting on rigid
/// wheels: solve K_ff z_f = F_f for the free DOFs, then R_w = −(F_w − K_wf z_f).
pub(crate) fn wheel_reactions(vm: &VehicleModel) -> Vec<f64> {
    let n = vm.n_dof();
    let free: Vec<usize> = (0..n).filter(|i| !vm.wheel_dofs.contains(i)).collect();
    let kff = nalgebra::DMatrix::from_fn(free.len(), free.len(), |i, j| vm.k[(free[i], free[j])]);
    let ff = DVector::from_fn(free.len(), |i, _| vm.f_gravity[free[i]]);
    let zf = if free.is_empty() {
        DVector::zeros(0)
    } else {
        kff.lu().solve(&ff).unwrap_or_else(|| DVector::zeros(free.len()))
    };
    vm.wheel_dofs
        .iter()
        .map(|&w| {
            let kz: f64 = free.iter().enumerate().map(|(i, &f)| vm.k[(w, f)] * zf[i]).sum();
            -(vm.f_gravity[w] - kz)
        })
        .collect()
}

impl Model {
    pub fn build(spec: ModelSpec) -> Result<Model> {
        spec.validate()?;
        let deck = Deck::build(&spec)?;
        let layout = Layout::build(&spec, &deck)?;
        let infra = assemble(&spec, &layout, &deck)?;
        BUILDS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let mut vehicles = Vec::new();
        let mut z_start = Vec::new();
        let mut n_z = 0;
        let mut wheels = Vec::new();
        let mut contact_wheels = Vec::new();
        let mut ax = 0;
        for (iv, vs) in spec.vehicles.iter().enumerate() {
            let vm = VehicleModel::new(vs);
            z_start.push(n_z);
            let loads: Vec<f64> = match vs {
                VehicleSpec::MovingForce { axle_loads_N, .. } => axle_loads_N.clone(),
                _ => vec![],
            };
            let n_axles = vs.axle_offsets().len();
            for (k, &offset) in layout.axle_offsets[ax..ax + n_axles].iter().enumerate() {
                if vs.interacts() {
                    contact_wheels.push(wheels.len());
                    wheels.push(Wheel {
                        offset,
                        z_dof: Some(n_z + vm.wheel_dofs[k]),
                        contact: Some(contact_wheels.len() - 1),
                        load: 0.0,
                        vehicle: iv,
                    });
                } else {
                    wheels.push(Wheel { offset, z_dof: None, contact: None, load: loads[k], vehicle: iv });
                }
            }
            ax += n_axles;
            n_z += vm.n_dof();
            vehicles.push(vm);
        }
        // Static wheel loads, in wheel order.
        let mut static_wheel_loads = Vec::with_capacity(wheels.len());
        for (iv, vm) in vehicles.iter().enumerate() {
            if let VehicleSpec::MovingForce { axle_loads_N, .. } = &spec.vehicles[iv] {
                static_wheel_loads.extend_from_slice(axle_loads_N);
            } else {
                static_wheel_loads.extend(wheel_reactions(vm));
            }
        }
        // The Hertz coefficient is computed here only (contact::hertz_coefficient). Linear and
        // bonded laws use the given stiffness, or the Hertz tangent 1.5 C_H^(2/3) Q^(1/3) at
        // each wheel's static load Q; for Hertz that tangent only starts the static Newton.
        let c_h = hertz_coefficient(spec.solver.wheel_radius_m);
        let stiffness: Vec<f64> = contact_wheels
            .iter()
            .map(|&w| match spec.solver.contact_stiffness_N_per_m {
                Some(k) => k,
                None => 1.5 * c_h.powf(2.0 / 3.0) * static_wheel_loads[w].max(1.0).powf(1.0 / 3.0),
            })
            .collect();
        let law = Law { kind: spec.solver.contact, hertz: c_h, stiffness };
        let profile = Profile::new(&spec.irregularity.x_m, &spec.irregularity.r_m, &spec.irregularity.slope);
        let s = &spec.solver;
        let v = spec.speed_mps;
        let duration = layout.travel_m / v + s.free_vibration_s;

        // Guards before any work: resolution of the deck's first mode and of the rail mesh,
        // then the size of the run.
        let (w1, _) =
            infra.deck_omegas.iter().cloned().fold((f64::INFINITY, 0.0), |a, b| if b.0 < a.0 { b } else { a });
        let period = 2.0 * std::f64::consts::PI / w1;
        // Travel per step within the running surface's (longest) element: beyond it the wheel
        // jumps whole elements everywhere (a short element at a section or support is no reason).
        let h_min = layout.surface.iter().map(|e| e.length).fold(0.0, f64::max);
        let n_min = s.min_steps_per_deck_period;
        if (n_min > 0.0 && s.dt_s > period / n_min) || v * s.dt_s > h_min {
            return invalid(format!(
                "solver.dt_s = {:?} s is too large for this model and speed: it must resolve the first deck mode ({:.3} Hz) with >= {n_min} steps per period (dt_s <= {:.3e} s; solver.min_steps_per_deck_period) and keep the travel per step at train.speed_kmh = {:?} ({:.3} m/s) within one running-surface element ({:.4} m: dt_s <= {:.3e} s). Check solver.dt_s and train.speed_kmh",
                s.dt_s, 1.0 / period, if n_min > 0.0 { period / n_min } else { f64::INFINITY }, v * 3.6, v, h_min, h_min / v));
        }
        let steps_f = (duration / s.dt_s - 1e-9).ceil();
        let n_rec_f = steps_f / s.record_every as f64 + 1.0;
        let per_record = 8.0
            * crate::fe::recorder::values_per_record(
                wheels.len(),
                spec.output.sections_m.len() + spec.output.probe_sections_m.len(),
                2 * layout.decks.len(),
                n_z,
                if spec.output.full_field { layout.n_dof } else { 0 },
            ) as f64;
        let bytes_f = n_rec_f * per_record;
        let mem_cap = memory_cap_bytes();
        // (A streamed run holds one chunk of records, whatever their total: not held, not capped.)
        if steps_f > s.max_steps as f64 || (bytes_f > mem_cap && !spec.output.streamed) {
            return invalid(format!(
                "the run is too large: {steps_f:.3e} steps of dt_s = {} s over {duration:.2} s, {} DOFs, about {:.2} GB of recorded histories (estimate ~{:.0} s); limits: solver.max_steps = {} and half the machine's memory ({:.1} GB). Check solver.dt_s and train.speed_kmh; raise solver.max_steps, or record fewer samples (solver.record_every, output.full_field = false), to run it anyway",
                s.dt_s, layout.n_dof, bytes_f / 1e9, steps_f * layout.n_dof as f64 * 25e-9, s.max_steps, mem_cap / 1e9));
        }
        let n_steps = steps_f as usize;
        let x_last = layout.front_axle_x0 + v * n_steps as f64 * s.dt_s;
        let rear = layout.axle_offsets.iter().cloned().fold(0.0, f64::max);
        // The quasi-static start looks half a step behind the start position.
        let wheel_travel_m = (layout.front_axle_x0 - rear - v * s.dt_s, x_last + v * s.dt_s);
        profile.check_covers(wheel_travel_m.0, wheel_travel_m.1)?;
        Ok(Model {
            spec,
            deck,
            layout,
            infra,
            vehicles,
            z_start,
            n_z,
            wheels,
            contact_wheels,
            law,
            profile,
            n_steps,
            static_wheel_loads,
            wheel_travel_m,
            record_bytes: bytes_f as usize,
        })
    }

    pub fn n_dof(&self) -> usize {
        self.layout.n_dof
    }

    /// Replace the irregularity samples (validated as in `build`: their own rules, then that
    /// they cover the wheels' travel). Nothing else of the model depends on them.
    pub fn set_profile(&mut self, irregularity: crate::spec::IrregularitySpec) -> Result<()> {
        irregularity.validate()?;
        let profile = Profile::new(&irregularity.x_m, &irregularity.r_m, &irregularity.slope);
        profile.check_covers(self.wheel_travel_m.0, self.wheel_travel_m.1)?;
        self.spec.irregularity = irregularity;
        self.profile = profile;
        Ok(())
    }

    /// The `n` lowest natural frequencies (Hz, ascending) of every bare deck on its own
    /// supports, with the deck's model mass per length (as `resolve` reports f1, f2): the deck's
    /// modes (fe/deck). A deck with fewer modes has fewer values.
    pub fn deck_frequencies_hz(&self, n: usize) -> Result<Vec<Vec<f64>>> {
        (0..self.deck.beams.len()).map(|d| self.deck.frequencies_hz(d, Mass::Beam(1.0), n)).collect()
    }

    /// Wheel position (m) at time t.
    #[inline]
    pub fn wheel_x(&self, w: usize, t: f64) -> f64 {
        self.layout.front_axle_x0 + self.spec.speed_mps * t - self.wheels[w].offset
    }

    /// The load (N, downward) a moving force `w` applies at time t: its own, or on a track laid
    /// beyond the decks the part of it that its position carries (`Layout::load_fraction`).
    #[inline]
    pub fn prescribed_load(&self, w: usize, t: f64) -> f64 {
        let load = self.wheels[w].load;
        if self.layout.load_zone.is_some() {
            load * self.layout.load_fraction(self.wheel_x(w, t))
        } else {
            load
        }
    }

    /// Global gravity load vector of the vehicles (N).
    pub fn vehicle_gravity(&self) -> DVector<f64> {
        let mut f = DVector::zeros(self.n_z);
        for (v, vm) in self.vehicles.iter().enumerate() {
            for i in 0..vm.n_dof() {
                f[self.z_start[v] + i] = vm.f_gravity[i];
            }
        }
        f
    }
}

/// The train of `spec` alone, without any model of track or deck: every axle's offset behind
/// the front axle (m), its static load on a rigid rail (N; the prescribed load of a moving
/// force), in axle order, and every vehicle's length (m). The same numbers a built model
/// resolves (`Model::build`: its wheels and `static_wheel_loads`).
pub fn train_facts(spec: &ModelSpec) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let offsets = crate::spec::train_axle_offsets(&spec.vehicles);
    let mut loads = Vec::with_capacity(offsets.len());
    for vs in &spec.vehicles {
        match vs {
            VehicleSpec::MovingForce { axle_loads_N, .. } => loads.extend_from_slice(axle_loads_N),
            _ => loads.extend(wheel_reactions(&VehicleModel::new(vs))),
        }
    }
    (offsets, loads, spec.vehicles.iter().map(|v| v.length()).collect())
}
