//! Validation of a whole spec: every field in its range and consistent with the others; an
//! error names its field's path (`TtbiError::InvalidField`), before any computation.
use super::rules::{
    approach_rule, laid_beyond_decks_rule, newmark_stability, non_negative, positive, sleeper_offset_rule,
};
use super::{IrregularitySpec, ModelSpec, VehicleSpec, SCHEMA_VERSION};
use crate::error::{invalid_at, FieldPath, Result};

/// The path of a field named with dots (e.g. "solver.dt_s").
fn at(dotted: &str) -> FieldPath {
    FieldPath::dotted(dotted)
}

/// Most axles a train may have (the contact flexibility G is a dense n × n matrix).
pub const MAX_AXLES: usize = 2000;

impl VehicleSpec {
    pub fn validate(&self, i: usize) -> Result<()> {
        let p = |f: &str| FieldPath::dotted("vehicles").index(i).field(f);
        match self {
            VehicleSpec::Car {
                body_mass_kg,
                body_pitch_inertia_kgm2,
                bogie_mass_kg,
                bogie_pitch_inertia_kgm2,
                wheelset_mass_kg,
                bogie_distance_m,
                end_length_m,
                wheelbase_m,
                primary_stiffness_N_per_m,
                primary_damping_Ns_per_m,
                secondary_stiffness_N_per_m,
                secondary_damping_Ns_per_m,
            } => {
                positive(p("body_mass_kg"), *body_mass_kg)?;
                positive(p("body_pitch_inertia_kgm2"), *body_pitch_inertia_kgm2)?;
                positive(p("bogie_mass_kg"), *bogie_mass_kg)?;
                positive(p("bogie_pitch_inertia_kgm2"), *bogie_pitch_inertia_kgm2)?;
                positive(p("wheelset_mass_kg"), *wheelset_mass_kg)?;
                positive(p("bogie_distance_m"), *bogie_distance_m)?;
                non_negative(p("end_length_m"), *end_length_m)?;
                positive(p("wheelbase_m"), *wheelbase_m)?;
                positive(p("primary_stiffness_N_per_m"), *primary_stiffness_N_per_m)?;
                non_negative(p("primary_damping_Ns_per_m"), *primary_damping_Ns_per_m)?;
                positive(p("secondary_stiffness_N_per_m"), *secondary_stiffness_N_per_m)?;
                non_negative(p("secondary_damping_Ns_per_m"), *secondary_damping_Ns_per_m)?;
                if wheelbase_m > bogie_distance_m {
                    return invalid_at(p("wheelbase_m"), format!(" = {wheelbase_m:?} exceeds bogie_distance_m = {bogie_distance_m:?}: the bogies would overlap"));
                }
                if 0.5 * wheelbase_m > *end_length_m {
                    return invalid_at(p("end_length_m"), format!(" = {end_length_m:?}: must be at least half the wheelbase ({:?}) so the axles stay inside the car", 0.5 * wheelbase_m));
                }
            }
            VehicleSpec::SprungMass { mass_kg, stiffness_N_per_m, damping_Ns_per_m, wheel_mass_kg, length_m } => {
                positive(p("mass_kg"), *mass_kg)?;
                positive(p("stiffness_N_per_m"), *stiffness_N_per_m)?;
                non_negative(p("damping_Ns_per_m"), *damping_Ns_per_m)?;
                non_negative(p("wheel_mass_kg"), *wheel_mass_kg)?;
                non_negative(p("length_m"), *length_m)?;
            }
            VehicleSpec::MovingMass { mass_kg, length_m } => {
                positive(p("mass_kg"), *mass_kg)?;
                non_negative(p("length_m"), *length_m)?;
            }
            VehicleSpec::MovingForce { axle_loads_N, axle_offsets_m, length_m } => {
                if axle_loads_N.is_empty() || axle_loads_N.len() != axle_offsets_m.len() {
                    return invalid_at(
                        p("axle_loads_N"),
                        format!(
                            ": needs as many axle_loads_N ({}) as axle_offsets_m ({}), at least one",
                            axle_loads_N.len(),
                            axle_offsets_m.len()
                        ),
                    );
                }
                for (j, f) in axle_loads_N.iter().enumerate() {
                    if !f.is_finite() {
                        return invalid_at(p("axle_loads_N").index(j), format!(" = {f}: must be finite"));
                    }
                }
                for (j, o) in axle_offsets_m.iter().enumerate() {
                    non_negative(p("axle_offsets_m").index(j), *o)?;
                }
                if let Some(l) = length_m {
                    non_negative(p("length_m"), *l)?;
                }
            }
        }
        Ok(())
    }
}

impl IrregularitySpec {
    /// The samples' own rules (lengths, strictly increasing x, finite values); that they cover
    /// the wheels' travel is checked against the model (`Model::build`, `Model::set_profile`).
    pub fn validate(&self) -> Result<()> {
        let ir = self;
        if ir.x_m.len() != ir.r_m.len() {
            return invalid_at(
                at("irregularity"),
                format!(": x_m has {} samples but r_m has {}", ir.x_m.len(), ir.r_m.len()),
            );
        }
        if ir.x_m.len() == 1 {
            return invalid_at(at("irregularity"), ": needs at least 2 samples (or none for a smooth track)");
        }
        for (k, w) in ir.x_m.windows(2).enumerate() {
            if w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater) {
                return invalid_at(
                    at("irregularity.x_m"),
                    format!(" must be strictly increasing: x_m[{}] = {} follows x_m[{k}] = {}", k + 1, w[1], w[0]),
                );
            }
        }
        if let Some((k, r)) = ir.r_m.iter().enumerate().find(|(_, r)| !r.is_finite()) {
            return invalid_at(at("irregularity.r_m").index(k), format!(" = {r}: must be finite"));
        }
        if !ir.slope.is_empty() && ir.slope.len() != ir.x_m.len() {
            return invalid_at(
                at("irregularity.slope"),
                format!(
                    ": {} slopes for {} samples (cubic interpolation needs one per sample)",
                    ir.slope.len(),
                    ir.x_m.len()
                ),
            );
        }
        if let Some((k, r)) = ir.slope.iter().enumerate().find(|(_, r)| !r.is_finite()) {
            return invalid_at(at("irregularity.slope").index(k), format!(" = {r}: must be finite"));
        }
        Ok(())
    }
}

impl ModelSpec {
    /// Parse and validate a spec; `irregularity` may instead be set afterwards from arrays
    /// (then call `validate` again).
    pub fn from_json(s: &str) -> Result<Self> {
        let spec: ModelSpec =
            serde_json::from_str(s).map_err(|e| crate::error::TtbiError::InvalidInput(format!("model spec: {e}")))?;
        if spec.schema_version != SCHEMA_VERSION {
            return invalid_at(at("schema_version"), format!(" = {} but this core reads version {SCHEMA_VERSION} (the Python layer and the compiled core are from different ttbi versions)", spec.schema_version));
        }
        spec.validate()?;
        Ok(spec)
    }

    pub fn validate(&self) -> Result<()> {
        if self.vehicles.is_empty() {
            return invalid_at(at("vehicles"), ": at least one vehicle is required");
        }
        for (i, v) in self.vehicles.iter().enumerate() {
            v.validate(i)?;
        }
        let n_axles: usize = self.vehicles.iter().map(|v| v.axle_offsets().len()).sum();
        if n_axles > MAX_AXLES {
            return invalid_at(at("vehicles"), format!(": {n_axles} axles in the train (train.cars, train.vehicles); at most {MAX_AXLES} (the contact coupling is dense in the wheels in contact)"));
        }
        positive("speed_mps", self.speed_mps)?;
        let t = &self.track;
        positive("track.sleeper_spacing_m", t.sleeper_spacing_m)?;
        non_negative("track.extension_m", t.extension_m)?;
        if let Some(l) = t.max_train_length_m {
            let span = self.axle_span_m();
            if !(l.is_finite() && l >= span) {
                return invalid_at(FieldPath::dotted("track.max_train_length_m"), format!(" = {l}: must be a length >= this train's first-to-last-axle distance, {span} m (or unset: the train's own)"));
            }
        }
        if let Some(o) = t.sleeper_offset_m {
            sleeper_offset_rule(o, t.sleeper_spacing_m)?;
        }
        if let Some(d) = t.laid_beyond_decks_m {
            let not_moving = self.vehicles.iter().position(|v| !matches!(v, VehicleSpec::MovingForce { .. }));
            laid_beyond_decks_rule(d, t.has_rail(), t.max_train_length_m.is_some(), not_moving)?;
        }
        if t.has_rail() {
            positive("track.rail_E_Pa", t.rail_E_Pa)?;
            positive("track.rail_I_m4", t.rail_I_m4)?;
            positive("track.rail_mass_per_length_kg_per_m", t.rail_mass_per_length_kg_per_m)?;
            non_negative("track.rail_damping_ratio", t.rail_damping_ratio)?;
            if t.rail_elements_per_sleeper == 0 {
                return invalid_at(at("track.rail_elements_per_sleeper"), " = 0: must be >= 1");
            }
            positive("track.pad_stiffness_N_per_m", t.pad_stiffness_N_per_m)?;
            non_negative("track.pad_damping_Ns_per_m", t.pad_damping_Ns_per_m)?;
            positive("track.sleeper_mass_kg", t.sleeper_mass_kg)?;
            positive("track.ballast_mass_kg", t.ballast_mass_kg)?;
            positive("track.ballast_stiffness_N_per_m", t.ballast_stiffness_N_per_m)?;
            non_negative("track.ballast_damping_Ns_per_m", t.ballast_damping_Ns_per_m)?;
            positive("track.subballast_stiffness_N_per_m", t.subballast_stiffness_N_per_m)?;
            non_negative("track.subballast_damping_Ns_per_m", t.subballast_damping_Ns_per_m)?;
            positive("track.under_sleeper_pad_stiffness_N_per_m", t.under_sleeper_pad_stiffness_N_per_m)?;
            non_negative("track.under_sleeper_pad_damping_Ns_per_m", t.under_sleeper_pad_damping_Ns_per_m)?;
        }
        if self.decks.is_empty() {
            return invalid_at(at("decks"), ": at least one deck is required");
        }
        for (i, d) in self.decks.iter().enumerate() {
            let p = |f: &str| FieldPath::dotted("decks").index(i).field(f);
            positive(p("length_m"), d.length_m)?;
            positive(p("E_Pa"), d.E_Pa)?;
            positive(p("I_m4"), d.I_m4)?;
            positive(p("mass_per_length_kg_per_m"), d.mass_per_length_kg_per_m)?;
            non_negative(p("damping_ratio"), d.damping_ratio)?;
            if let Some([fa, fb]) = d.rayleigh_frequencies_hz {
                if !(fa.is_finite() && fb.is_finite() && fa > 0.0 && fb > fa) {
                    return invalid_at(
                        p("rayleigh_frequencies_hz"),
                        format!(" = [{fa}, {fb}]: must be two finite frequencies 0 < f_a < f_b (Hz)"),
                    );
                }
            }
            if let Some(fc) = d.modal_damping_cutoff_hz {
                if !(fc.is_finite() && fc > 0.0) {
                    return invalid_at(
                        p("modal_damping_cutoff_hz"),
                        format!(" = {fc}: must be a finite frequency > 0 (Hz)"),
                    );
                }
                if d.rayleigh_frequencies_hz.is_some() {
                    return invalid_at(
                        p("modal_damping_cutoff_hz"),
                        format!(" = {fc}: modal damping excludes rayleigh_frequencies_hz (give one of the two)"),
                    );
                }
            }
            if d.elements_per_sleeper == 0 {
                return invalid_at(p("elements_per_sleeper"), " = 0: must be >= 1");
            }
            if d.supports.is_empty() {
                return invalid_at(p("supports"), ": a deck needs supports");
            }
            for (j, s) in d.supports.iter().enumerate() {
                let sp = p("supports").index(j);
                if !(s.x_m.is_finite() && s.x_m >= -1e-9 && s.x_m <= d.length_m + 1e-9) {
                    return invalid_at(
                        sp.field("x_m"),
                        format!(" = {}: must lie on the deck, 0..{} m", s.x_m, d.length_m),
                    );
                }
                if let Some(k) = s.vertical_stiffness_N_per_m {
                    positive(sp.field("vertical_stiffness_N_per_m"), k)?;
                }
                non_negative(sp.field("rotational_stiffness_Nm_per_rad"), s.rotational_stiffness_Nm_per_rad)?;
            }
        }
        self.irregularity.validate()?;
        let s = &self.solver;
        positive("solver.dt_s", s.dt_s)?;
        newmark_stability(s.newmark_beta, s.newmark_gamma)?;
        approach_rule(s.approach_m, self.total_deck_length())?;
        non_negative("solver.departure_m", s.departure_m)?;
        non_negative("solver.free_vibration_s", s.free_vibration_s)?;
        non_negative("solver.response_drop_tolerance", s.response_drop_tolerance)?;
        positive("solver.newton_tolerance", s.newton_tolerance)?;
        positive("solver.wheel_radius_m", s.wheel_radius_m)?;
        if s.record_every == 0 {
            return invalid_at(at("solver.record_every"), " = 0: must be >= 1");
        }
        if s.max_steps == 0 {
            return invalid_at(at("solver.max_steps"), " = 0: must be >= 1");
        }
        non_negative("solver.min_steps_per_deck_period", s.min_steps_per_deck_period)?;
        if let Some(k) = s.contact_stiffness_N_per_m {
            positive("solver.contact_stiffness_N_per_m", k)?;
        }
        Ok(())
    }
}
