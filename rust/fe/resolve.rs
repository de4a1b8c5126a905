//! The resolved model as plain facts for the Python layer (plots, summaries, checks, guards):
//! one owner for wheel positions, static loads, support chains, deck frequencies and the run's
//! size. Serialized to JSON by the bindings.
use serde::Serialize;

use crate::fe::layout::DofKind;
use crate::fe::model::Model;
use crate::fe::vehicle::GRAVITY;
use crate::spec::{SupportSpec, TrackPreset};

#[derive(Serialize)]
pub struct Layer {
    pub name: &'static str,
    pub stiffness_N_per_m: f64,
    pub damping_Ns_per_m: f64,
    pub mass_kg: f64,
    pub mass_name: &'static str,
}

#[derive(Serialize)]
pub struct Support {
    pub x_m: f64,
    pub vertical_stiffness_N_per_m: Option<f64>,
    pub rotational_stiffness_Nm_per_rad: f64,
}

#[derive(Serialize)]
pub struct Deck {
    pub x_start_m: f64,
    pub length_m: f64,
    pub supports: Vec<Support>,
    /// First two bending frequencies of the deck as modelled (with any smeared track mass), Hz.
    pub frequencies_Hz: (f64, f64),
    /// Its third bending frequency (Hz; the first for a deck of fewer modes): the f3 of the EN
    /// acceleration cut-off max(30 Hz, 1.5 f1, f3).
    pub f3_Hz: f64,
    /// Rayleigh coefficients (α 1/s, β s) of the deck; with modal damping (0, β) of its
    /// stiffness-proportional part.
    pub rayleigh: (f64, f64),
    /// Deck modes given exactly the damping ratio by modal damping (0: Rayleigh damping).
    pub modal_damping_modes: usize,
    pub mass_per_length_kg_per_m: f64,
    pub girder_mass_per_length_kg_per_m: f64,
}

#[derive(Serialize)]
pub struct Vehicle {
    /// Front of the vehicle at t = 0 (m from the first deck's start).
    pub front_x0_m: f64,
    pub length_m: f64,
    pub interacts: bool,
    pub n_dof: usize,
}

#[derive(Serialize)]
pub struct Resolved {
    pub schema_version: u32,
    pub gravity_mps2: f64,
    pub n_dof: usize,
    pub n_steps: usize,
    pub n_records: usize,
    pub record_bytes: usize,
    pub dt_s: f64,
    pub speed_mps: f64,
    pub duration_s: f64,
    /// Per wheel (front first): offset behind the front axle, x at t = 0, vehicle index, whether
    /// it is in contact (false for moving forces), static load on a rigid rail (N).
    pub wheel_offset_m: Vec<f64>,
    pub wheel_x0_m: Vec<f64>,
    pub wheel_vehicle: Vec<usize>,
    pub wheel_interacts: Vec<bool>,
    pub wheel_static_load_N: Vec<f64>,
    pub vehicles: Vec<Vehicle>,
    pub wheel_travel_m: (f64, f64),
    /// On a track laid beyond the decks (track.laid_beyond_decks_m): the running surface's ends
    /// (m), where the axles take up and give back their loads over `load_ramp_m`; None: the
    /// track under the whole train (every axle carries its whole load throughout).
    pub load_zone_m: Option<(f64, f64)>,
    pub load_ramp_m: f64,
    pub hertz_coefficient_N_per_m1_5: f64,
    /// Linear/bonded law stiffness, or the Hertz tangent at the static load, per contact wheel.
    pub contact_stiffness_N_per_m: Vec<f64>,
    /// Linearized frequency √(k_C / m_wheel) / 2π of each contact wheel on a rigid rail (Hz; a
    /// lower bound of the contact mode), None for a massless wheel.
    pub contact_frequency_Hz: Vec<Option<f64>>,
    pub track_preset: String,
    pub sleeper_x_m: Vec<f64>,
    /// Deck index each sleeper's chain ends on (None: the embankment, rigid ground).
    pub sleeper_deck: Vec<Option<usize>>,
    pub embankment_chain: Vec<Layer>,
    pub bridge_chain: Vec<Layer>,
    pub deck_added_mass_kg_per_m: f64,
    /// The permanent track mass on every deck per length (kg/m), by component (`TrackSpec::
    /// track_mass_components_kg_per_m`: rail, sleeper, ballast); empty without a track.
    pub track_mass_per_length_kg_per_m: Vec<(&'static str, f64)>,
    pub rail_element_length_m: (f64, f64),
    pub rail_rayleigh: (f64, f64),
    pub decks: Vec<Deck>,
    pub continuous_over_supports: Vec<usize>,
}

fn layers(chain: &[crate::spec::LayerSpec]) -> Vec<Layer> {
    chain
        .iter()
        .map(|l| Layer {
            name: l.name,
            stiffness_N_per_m: l.stiffness_N_per_m,
            damping_Ns_per_m: l.damping_Ns_per_m,
            mass_kg: l.mass_kg,
            mass_name: l.mass_name,
        })
        .collect()
}

fn support(s: &SupportSpec, x0: f64) -> Support {
    Support {
        x_m: x0 + s.x_m,
        vertical_stiffness_N_per_m: s.vertical_stiffness_N_per_m,
        rotational_stiffness_Nm_per_rad: s.rotational_stiffness_Nm_per_rad,
    }
}

pub fn resolve(m: &Model) -> Resolved {
    let spec = &m.spec;
    let lay = &m.layout;
    let t = &spec.track;
    let nw = m.wheels.len();
    let mut vehicles = Vec::new();
    let mut front = 0.0;
    // Vehicle fronts: the front axle is at front_axle_x0; axle offsets are measured from it.
    let first_axle_from_front =
        spec.vehicles.first().map(|v| v.axle_offsets().iter().cloned().fold(f64::INFINITY, f64::min)).unwrap_or(0.0);
    for (iv, v) in spec.vehicles.iter().enumerate() {
        vehicles.push(Vehicle {
            front_x0_m: lay.front_axle_x0 + first_axle_from_front - front,
            length_m: v.length(),
            interacts: v.interacts(),
            n_dof: m.vehicles[iv].n_dof(),
        });
        front += v.length();
    }
    let h = lay.surface.iter().map(|e| e.length);
    let rail_h =
        if t.has_rail() { (h.clone().fold(f64::INFINITY, f64::min), h.fold(0.0, f64::max)) } else { (0.0, 0.0) };
    let decks = lay
        .decks
        .iter()
        .enumerate()
        .map(|(d, dk)| {
            let ds = &spec.decks[d];
            let (w1, w2) = m.infra.deck_omegas[d];
            // The modes the model's damping was fitted with are cached: no new solution.
            let f = m.deck.frequencies_hz(d, crate::fe::deck::Mass::Beam(1.0), 3).unwrap_or_default();
            Deck {
                x_start_m: dk.x_start,
                length_m: ds.length_m,
                supports: ds.supports.iter().map(|s| support(s, dk.x_start)).collect(),
                frequencies_Hz: (w1 / (2.0 * std::f64::consts::PI), w2 / (2.0 * std::f64::consts::PI)),
                rayleigh: m.infra.deck_rayleigh[d],
                modal_damping_modes: m.infra.deck_modal_modes[d],
                mass_per_length_kg_per_m: dk.mu,
                girder_mass_per_length_kg_per_m: dk.mu_girder,
                f3_Hz: f.get(2).or(f.first()).copied().unwrap_or(f64::NAN),
            }
        })
        .collect();
    let n_rec = m.n_steps / spec.solver.record_every + 1;
    Resolved {
        schema_version: crate::spec::SCHEMA_VERSION,
        gravity_mps2: GRAVITY,
        n_dof: m.n_dof(),
        n_steps: m.n_steps,
        n_records: n_rec,
        record_bytes: m.record_bytes,
        dt_s: spec.solver.dt_s,
        speed_mps: spec.speed_mps,
        duration_s: m.n_steps as f64 * spec.solver.dt_s,
        wheel_offset_m: m.wheels.iter().map(|w| w.offset).collect(),
        wheel_x0_m: (0..nw).map(|w| m.wheel_x(w, 0.0)).collect(),
        wheel_vehicle: m.wheels.iter().map(|w| w.vehicle).collect(),
        wheel_interacts: m.wheels.iter().map(|w| w.contact.is_some()).collect(),
        wheel_static_load_N: m.static_wheel_loads.clone(),
        vehicles,
        wheel_travel_m: m.wheel_travel_m,
        load_zone_m: m.layout.load_zone,
        load_ramp_m: crate::spec::LOAD_RAMP_M,
        hertz_coefficient_N_per_m1_5: m.law.hertz,
        contact_stiffness_N_per_m: m.law.stiffness.clone(),
        contact_frequency_Hz: m
            .contact_wheels
            .iter()
            .enumerate()
            .map(|(ci, &w)| {
                let wh = &m.wheels[w];
                let s = m.z_start[wh.vehicle];
                let mass = m.vehicles[wh.vehicle].m[(wh.z_dof.unwrap() - s, wh.z_dof.unwrap() - s)];
                if mass > 0.0 {
                    Some((m.law.stiffness[ci] / mass).sqrt() / (2.0 * std::f64::consts::PI))
                } else {
                    None
                }
            })
            .collect(),
        track_preset: match t.preset {
            TrackPreset::Ballasted => "ballasted",
            TrackPreset::Ballastless => "ballastless",
            TrackPreset::BallastMassOnDeck => "ballast_mass_on_deck",
            TrackPreset::None => "none",
        }
        .into(),
        sleeper_x_m: lay.sleepers.iter().map(|s| s.x).collect(),
        sleeper_deck: lay.sleepers.iter().map(|s| s.deck).collect(),
        embankment_chain: if t.has_rail() { layers(&t.embankment_chain()) } else { vec![] },
        bridge_chain: if t.has_rail() { layers(&t.bridge_chain()) } else { vec![] },
        deck_added_mass_kg_per_m: t.deck_added_mass_kg_per_m(),
        track_mass_per_length_kg_per_m: t.track_mass_components_kg_per_m(),
        rail_element_length_m: rail_h,
        rail_rayleigh: m.infra.rail_rayleigh,
        decks,
        continuous_over_supports: spec
            .decks
            .iter()
            .enumerate()
            .filter(|(_, d)| d.supports.len() > 2)
            .map(|(i, _)| i)
            .collect(),
    }
}

/// Short name of a DOF kind, for labelled mode shapes.
pub fn dof_kind_name(k: DofKind) -> String {
    match k {
        DofKind::RailW => "rail_w".into(),
        DofKind::RailT => "rail_rotation".into(),
        DofKind::Layer(j) => format!("layer{j}_w"),
        DofKind::DeckW(d) => format!("deck{d}_w"),
        DofKind::DeckT(d) => format!("deck{d}_rotation"),
    }
}

/// One sparse matrix in compressed-column form: values, row indices, column pointers.
pub type CscParts = (Vec<f64>, Vec<usize>, Vec<usize>);

/// The assembled matrices over one system's DOFs, with each DOF's x (m) and kind.
pub struct SystemMatrices {
    /// M, K, C (kg, N/m, N s/m and their rotational counterparts).
    pub mkc: [CscParts; 3],
    pub dof_x: Vec<f64>,
    pub dof_kind: Vec<String>,
}

/// The assembled matrices of `m` over the coupled system (rail, support chains and decks: what
/// the time loop integrates) or, with `decks_only`, the bare decks on their supports (the
/// deck DOFs only, renumbered in order).
pub fn system_matrices(m: &Model, decks_only: bool) -> crate::Result<SystemMatrices> {
    use crate::fe::assembly::{assemble_parts, Csc, Parts};
    let parts = if decks_only { Parts::Decks } else { Parts::All };
    let inf = assemble_parts(&m.spec, &m.layout, &m.deck, parts)?;
    let keep: Vec<usize> = (0..m.n_dof())
        .filter(|&i| !decks_only || matches!(m.layout.dof_kind[i], DofKind::DeckW(_) | DofKind::DeckT(_)))
        .collect();
    let mut new_index = vec![usize::MAX; m.n_dof()];
    for (k, &i) in keep.iter().enumerate() {
        new_index[i] = k;
    }
    // C whole: its sparse part and its low-rank part (modal damping) as the dense blocks it is.
    let mut ct = inf.c.triplets();
    ct.extend(inf.c_low_rank.triplets());
    let c_whole = Csc::from_triplets(inf.c.n, &ct);
    let pick = |a: &Csc| -> CscParts {
        let (mut data, mut idx, mut ptr) = (Vec::new(), Vec::new(), vec![0]);
        for &j in &keep {
            for (i, v) in a.col(j) {
                let r = new_index[i];
                if r != usize::MAX {
                    data.push(v);
                    idx.push(r);
                }
            }
            ptr.push(data.len());
        }
        (data, idx, ptr)
    };
    Ok(SystemMatrices {
        mkc: [pick(&inf.m), pick(&inf.k), pick(&c_whole)],
        dof_x: keep.iter().map(|&i| m.layout.dof_x[i]).collect(),
        dof_kind: keep.iter().map(|&i| dof_kind_name(m.layout.dof_kind[i])).collect(),
    })
}
