//! The spec's types: what the core reads from the JSON of the Python layer (all SI units).
//! Unknown keys are errors (a misspelled key must never fall back to a default silently).
use serde::Deserialize;

/// Version of this JSON schema; the Python layer reads it from the core (`SPEC_SCHEMA_VERSION`).
pub const SCHEMA_VERSION: u32 = 2;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    pub schema_version: u32,
    /// Vehicles from the front of the train backwards.
    pub vehicles: Vec<VehicleSpec>,
    pub speed_mps: f64,
    pub track: TrackSpec,
    pub decks: Vec<DeckSpec>,
    /// Irregularity samples r(x) (m, rail surface higher = positive); empty means smooth.
    #[serde(default)]
    pub irregularity: IrregularitySpec,
    pub solver: SolverSpec,
    #[serde(default)]
    pub output: OutputSpec,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum VehicleSpec {
    /// The 10-DOF car of seed Table 1.
    Car {
        body_mass_kg: f64,
        body_pitch_inertia_kgm2: f64,
        bogie_mass_kg: f64,
        bogie_pitch_inertia_kgm2: f64,
        wheelset_mass_kg: f64,
        bogie_distance_m: f64,
        end_length_m: f64,
        wheelbase_m: f64,
        primary_stiffness_N_per_m: f64,
        primary_damping_Ns_per_m: f64,
        secondary_stiffness_N_per_m: f64,
        secondary_damping_Ns_per_m: f64,
    },
    /// Sprung mass on one wheelset (quarter car); the wheel mass may be zero.
    SprungMass { mass_kg: f64, stiffness_N_per_m: f64, damping_Ns_per_m: f64, wheel_mass_kg: f64, length_m: f64 },
    /// A rigid mass on one wheel.
    MovingMass { mass_kg: f64, length_m: f64 },
    /// Constant downward axle loads (N) at offsets (m) behind the vehicle front; no interaction.
    /// `length_m`: to the next vehicle's front; default: the last axle's offset.
    MovingForce {
        axle_loads_N: Vec<f64>,
        axle_offsets_m: Vec<f64>,
        #[serde(default)]
        length_m: Option<f64>,
    },
}

/// One layer of a support chain: spring–damper, optionally followed by a lumped mass.
#[derive(Debug, Clone)]
pub struct LayerSpec {
    /// What the layer is ("pad", "ballast", …), for descriptions and sketches.
    pub name: &'static str,
    pub stiffness_N_per_m: f64,
    pub damping_Ns_per_m: f64,
    /// Mass below the spring (kg); 0 means the spring ends on the foundation.
    pub mass_kg: f64,
    /// Name of the mass below the spring ("sleeper", "ballast mass"), empty if none.
    pub mass_name: &'static str,
}

/// Track type on the bridge. Off the bridge the chain is always the ballasted embankment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrackPreset {
    /// pad → sleeper → ballast → ballast mass → sub-ballast → deck (seed Fig. 2).
    Ballasted,
    /// pad → sleeper → under-sleeper pad → deck (seed Fig. 4).
    Ballastless,
    /// pad → sleeper → ballast → deck, the ballast mass smeared onto the deck (TTB-2D).
    BallastMassOnDeck,
    /// No track: the wheels run on the bridge beam, rigid ground before and after.
    None,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackSpec {
    pub preset: TrackPreset,
    pub rail_E_Pa: f64,
    pub rail_I_m4: f64,
    pub rail_mass_per_length_kg_per_m: f64,
    pub rail_damping_ratio: f64,
    pub rail_elements_per_sleeper: usize,
    pub sleeper_spacing_m: f64,
    /// Distance of the first sleeper from each deck's left support (m); `None` = half a
    /// spacing (no sleeper on a support). TTB-2D's layout is 0 (a sleeper on every support).
    #[serde(default)]
    pub sleeper_offset_m: Option<f64>,
    pub pad_stiffness_N_per_m: f64,
    pub pad_damping_Ns_per_m: f64,
    pub sleeper_mass_kg: f64,
    pub ballast_mass_kg: f64,
    pub ballast_stiffness_N_per_m: f64,
    pub ballast_damping_Ns_per_m: f64,
    pub subballast_stiffness_N_per_m: f64,
    pub subballast_damping_Ns_per_m: f64,
    pub under_sleeper_pad_stiffness_N_per_m: f64,
    pub under_sleeper_pad_damping_Ns_per_m: f64,
    /// Extra track beyond the train at both ends (m).
    pub extension_m: f64,
    /// The longest train (first to last axle, m) the track is laid for; `None` = this train's
    /// own. The track's extent, and so the mesh, DOF count and factorization, then depend on
    /// the bridge and this length only: every train up to it shares one infrastructure.
    #[serde(default)]
    pub max_train_length_m: Option<f64>,
    /// Moving forces only: the track laid this far (m) before the first deck and after the
    /// last, not under the whole train at its start and end positions; an axle carries its load
    /// only on the track, taken up and given back over the track's outer `LOAD_RAMP_M` at either
    /// end (`fe::layout::Layout::load_fraction`). `None`: the track under the whole train.
    #[serde(default)]
    pub laid_beyond_decks_m: Option<f64>,
}

/// Length (m) over which an axle takes up its load where a track laid beyond the decks starts,
/// and gives it back where it ends (track.laid_beyond_decks_m): sin² over 20 m, about 1 s at
/// 80 km/h, far longer than the track's own periods (< 0.1 s), so the axle's load comes on
/// quasi-statically (tests/test_laid_track.py measures what the deck feels).
pub const LOAD_RAMP_M: f64 = 20.0;

/// Least track.laid_beyond_decks_m (m): the ramp, then 40 m of track at the axle's full load
/// before the first deck. A deck 30 m ahead of the train's front axle carries 2.5e-6 of its
/// peak deflection, 60 m ahead 3.5e-9 (measured on 8 × 30 m: fe/stepper/window/mod.rs,
/// DEFAULT_AHEAD_M), so the load left out, 40 m and more away, is felt at about 3e-7 of the
/// peaks (log-linear between the two); measured 1.7e-7 to 3.2e-7 (docs/model.md §6).
pub const MIN_LAID_BEYOND_DECKS_M: f64 = LOAD_RAMP_M + 40.0;

impl TrackSpec {
    pub fn has_rail(&self) -> bool {
        self.preset != TrackPreset::None
    }

    /// First sleeper's distance from each deck's left support (m).
    pub fn sleeper_offset(&self) -> f64 {
        self.sleeper_offset_m.unwrap_or(0.5 * self.sleeper_spacing_m)
    }

    fn pad(&self) -> LayerSpec {
        LayerSpec {
            name: "rail pad",
            stiffness_N_per_m: self.pad_stiffness_N_per_m,
            damping_Ns_per_m: self.pad_damping_Ns_per_m,
            mass_kg: self.sleeper_mass_kg,
            mass_name: "sleeper",
        }
    }

    /// The chain under every sleeper off the bridge, rail downwards, ending on rigid ground
    /// (seed Fig. 2, TTB-2D).
    pub fn embankment_chain(&self) -> Vec<LayerSpec> {
        vec![
            self.pad(),
            LayerSpec {
                name: "ballast",
                stiffness_N_per_m: self.ballast_stiffness_N_per_m,
                damping_Ns_per_m: self.ballast_damping_Ns_per_m,
                mass_kg: self.ballast_mass_kg,
                mass_name: "ballast mass",
            },
            LayerSpec {
                name: "sub-ballast",
                stiffness_N_per_m: self.subballast_stiffness_N_per_m,
                damping_Ns_per_m: self.subballast_damping_Ns_per_m,
                mass_kg: 0.0,
                mass_name: "",
            },
        ]
    }

    /// The chain under every sleeper on a deck, ending on the deck node below.
    pub fn bridge_chain(&self) -> Vec<LayerSpec> {
        match self.preset {
            TrackPreset::Ballasted | TrackPreset::None => self.embankment_chain(),
            TrackPreset::Ballastless => vec![
                self.pad(),
                LayerSpec {
                    name: "under-sleeper pad",
                    stiffness_N_per_m: self.under_sleeper_pad_stiffness_N_per_m,
                    damping_Ns_per_m: self.under_sleeper_pad_damping_Ns_per_m,
                    mass_kg: 0.0,
                    mass_name: "",
                },
            ],
            TrackPreset::BallastMassOnDeck => vec![
                self.pad(),
                LayerSpec {
                    name: "ballast",
                    stiffness_N_per_m: self.ballast_stiffness_N_per_m,
                    damping_Ns_per_m: self.ballast_damping_Ns_per_m,
                    mass_kg: 0.0,
                    mass_name: "",
                },
            ],
        }
    }

    /// The permanent track mass on a deck per length (kg/m), by component: "rail", each lumped
    /// mass of the bridge chain per sleeper spacing ("sleeper", "ballast"), then the ballast
    /// smeared on the deck ("ballast", ballast_mass_on_deck). Empty without a track. The one
    /// formula of the track mass on a deck (fe/deck reads it for every loaded mass).
    pub fn track_mass_components_kg_per_m(&self) -> Vec<(&'static str, f64)> {
        if !self.has_rail() {
            return Vec::new();
        }
        let mut parts = vec![("rail", self.rail_mass_per_length_kg_per_m)];
        for l in self.bridge_chain().iter().filter(|l| l.mass_kg > 0.0) {
            parts.push((l.mass_name.trim_end_matches(" mass"), l.mass_kg / self.sleeper_spacing_m));
        }
        let smeared = self.deck_added_mass_kg_per_m();
        if smeared > 0.0 {
            parts.push(("ballast", smeared));
        }
        parts
    }

    /// Mass per length smeared onto every deck (kg/m): TTB-2D's ballast mass on the deck.
    pub fn deck_added_mass_kg_per_m(&self) -> f64 {
        if self.preset == TrackPreset::BallastMassOnDeck {
            self.ballast_mass_kg / self.sleeper_spacing_m
        } else {
            0.0
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SupportSpec {
    /// Position from the deck's start (m).
    pub x_m: f64,
    /// Vertical spring (N/m); `None` = rigid.
    pub vertical_stiffness_N_per_m: Option<f64>,
    /// Rotational spring (N m/rad); 0 = free rotation.
    pub rotational_stiffness_Nm_per_rad: f64,
}

/// Which mass the deck's Rayleigh damping is fitted with (its first two frequencies).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DampingFit {
    /// The deck beam as modelled: the girder plus any track mass smeared onto it
    /// (ballast_mass_on_deck); ttbi's default.
    #[default]
    Deck,
    /// The bare girder (TTB-2D).
    BareGirder,
    /// The deck plus every track mass riding on it, per length: rail, and the chain's masses
    /// (sleeper, ballast) per sleeper spacing — closer to the loaded deck's frequencies.
    WithTrackMass,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeckSpec {
    pub length_m: f64,
    pub E_Pa: f64,
    pub I_m4: f64,
    pub mass_per_length_kg_per_m: f64,
    pub damping_ratio: f64,
    #[serde(default)]
    pub damping_fit: DampingFit,
    /// The two frequencies (Hz, ascending) the deck's Rayleigh damping gives `damping_ratio` at,
    /// instead of `damping_fit`'s first two (e.g. f1 and an acceleration cut-off: every mode
    /// between then has at most `damping_ratio`).
    #[serde(default)]
    pub rayleigh_frequencies_hz: Option<[f64; 2]>,
    /// Modal damping of the deck instead of Rayleigh (fe/modal_damping.rs): every deck mode (with
    /// `damping_fit`'s mass) at or below this frequency (Hz) gets exactly `damping_ratio`, every
    /// mode above it `damping_ratio` × f / this frequency.
    #[serde(default)]
    pub modal_damping_cutoff_hz: Option<f64>,
    pub elements_per_sleeper: usize,
    pub supports: Vec<SupportSpec>,
}

/// Irregularity samples r(x) (m) and, for cubic interpolation, the slope dr/dx at every sample
/// (piecewise cubic Hermite: pchip and cubic splines are both of this form); without slopes the
/// samples are joined linearly.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IrregularitySpec {
    pub x_m: Vec<f64>,
    pub r_m: Vec<f64>,
    #[serde(default)]
    pub slope: Vec<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactLaw {
    Hertz,
    Linear,
    Bonded,
}

/// How the run starts. `QuasiStatic`: the static equilibrium at the start position with the
/// velocities of that equilibrium moving with the train (v₀ = d u_static/dt) and accelerations
/// from the equations of motion, so a train already running at speed starts without a jolt.
/// `Rest`: the same displacements with zero velocities and accelerations (TTB-2D).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum InitialState {
    #[default]
    QuasiStatic,
    Rest,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSpec {
    #[serde(default)]
    pub initial_state: InitialState,
    pub dt_s: f64,
    #[serde(default = "super::defaults::default_beta")]
    pub newmark_beta: f64,
    #[serde(default = "super::defaults::default_gamma")]
    pub newmark_gamma: f64,
    pub contact: ContactLaw,
    /// Wheel radius (m), for the Hertz coefficient (contact::hertz_coefficient).
    pub wheel_radius_m: f64,
    /// Linear/bonded contact stiffness (N/m) of every wheel; `None` = the Hertz tangent
    /// stiffness at each wheel's static load.
    #[serde(default)]
    pub contact_stiffness_N_per_m: Option<f64>,
    pub approach_m: f64,
    pub departure_m: f64,
    #[serde(default)]
    pub free_vibration_s: f64,
    /// Entries of a cached unit-load response below this fraction of its peak are dropped.
    #[serde(default = "super::defaults::default_drop")]
    pub response_drop_tolerance: f64,
    #[serde(default = "super::defaults::default_record_every")]
    pub record_every: usize,
    #[serde(default = "super::defaults::default_newton_tol")]
    pub newton_tolerance: f64,
    #[serde(default = "super::defaults::default_newton_iter")]
    pub newton_max_iterations: usize,
    /// Cap on the number of time steps (a guard against a dt or speed typo).
    #[serde(default = "super::defaults::default_max_steps")]
    pub max_steps: usize,
    /// Fewest time steps per period of the lowest deck mode (0 turns the check off, e.g. for a
    /// static check on a deliberately rigid deck).
    #[serde(default = "super::defaults::default_min_steps")]
    pub min_steps_per_deck_period: f64,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Deck sections (m from the first deck's start) recorded every step; each is a node of
    /// the deck mesh (the layout adds it).
    pub sections_m: Vec<f64>,
    /// Deck sections recorded every step but never added to the mesh: read through the element
    /// shape functions of the mesh as built (the design checks' extra sections).
    #[serde(default)]
    pub probe_sections_m: Vec<f64>,
    /// Record the whole infrastructure displacement and velocity field as well.
    #[serde(default)]
    pub full_field: bool,
    /// The records are streamed as the run makes them (`stepper::run_streamed`, a chunk at a
    /// time): the run-size guard does not count them against the machine's memory, the recorder
    /// reserves one chunk, and a model built so runs only streamed.
    #[serde(default)]
    pub streamed: bool,
}

impl ModelSpec {
    /// Total length of the decks (m).
    pub fn total_deck_length(&self) -> f64 {
        self.decks.iter().map(|d| d.length_m).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track(preset: &str) -> TrackSpec {
        serde_json::from_str(&format!(
            r#"{{"preset": "{preset}", "rail_E_Pa": 2.1e11, "rail_I_m4": 3.04e-5,
                "rail_mass_per_length_kg_per_m": 60.0, "rail_damping_ratio": 0, "rail_elements_per_sleeper": 2,
                "sleeper_spacing_m": 0.6, "pad_stiffness_N_per_m": 5e8, "pad_damping_Ns_per_m": 0,
                "sleeper_mass_kg": 300.0, "ballast_mass_kg": 1200.0, "ballast_stiffness_N_per_m": 1e8,
                "ballast_damping_Ns_per_m": 0, "subballast_stiffness_N_per_m": 1e8, "subballast_damping_Ns_per_m": 0,
                "under_sleeper_pad_stiffness_N_per_m": 1e8, "under_sleeper_pad_damping_Ns_per_m": 0,
                "extension_m": 5}}"#
        ))
        .unwrap()
    }

    #[test]
    fn track_mass_on_the_deck_by_component() {
        // Hand values: rail 60 kg/m; a 300 kg sleeper and 1200 kg of ballast every 0.6 m are
        // 500 and 2000 kg/m; a ballastless track has no ballast, a bare deck no track.
        let close = |a: &[(&str, f64)], b: &[(&str, f64)]| {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.0 == y.0 && (x.1 - y.1).abs() < 1e-9)
        };
        let full = [("rail", 60.0), ("sleeper", 500.0), ("ballast", 2000.0)];
        for preset in ["ballasted", "ballast_mass_on_deck"] {
            assert!(close(&track(preset).track_mass_components_kg_per_m(), &full), "{preset}");
        }
        assert!(close(&track("ballastless").track_mass_components_kg_per_m(), &full[..2]));
        assert!(track("none").track_mass_components_kg_per_m().is_empty());
    }
}
