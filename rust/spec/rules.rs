//! The spec's rules: a field's elementary range (a finite number > 0, >= 0) and the rules
//! across fields that the Python schema also asks the core about when a case is made.
use crate::error::{invalid_at, FieldPath, Result};
use crate::spec::{LOAD_RAMP_M, MIN_LAID_BEYOND_DECKS_M};

// Values are printed with `{:?}` (0.0, -1.0, 1e-9) so a message shows the number as written.
/// A spec field's path: a dotted name (`"solver.dt_s"`) or a built `FieldPath`.
pub(crate) trait IntoPath {
    fn into_path(self) -> FieldPath;
}
impl IntoPath for &str {
    fn into_path(self) -> FieldPath {
        FieldPath::dotted(self)
    }
}
impl IntoPath for FieldPath {
    fn into_path(self) -> FieldPath {
        self
    }
}

pub(super) fn positive(name: impl IntoPath, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        invalid_at(name.into_path(), format!(" = {v:?}: must be a finite number > 0"))
    }
}
pub(super) fn non_negative(name: impl IntoPath, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        invalid_at(name.into_path(), format!(" = {v:?}: must be a finite number >= 0"))
    }
}

/// The first sleeper's distance from each deck's left support against the sleeper spacing
/// (one owner: the Python schema asks the core when a case is made).
pub fn sleeper_offset_rule(offset_m: f64, spacing_m: f64) -> Result<()> {
    if offset_m.is_finite() && offset_m >= 0.0 && offset_m < spacing_m {
        return Ok(());
    }
    invalid_at(
        FieldPath::dotted("track.sleeper_offset_m"),
        format!(" = {offset_m:?}: must be >= 0 and < track.sleeper_spacing_m = {spacing_m:?} (0 puts a sleeper on every deck support)"),
    )
}

/// Where the front axle may start: at most the decks' total length on the bridge (one owner:
/// the Python schema asks the core when a case is made).
pub fn approach_rule(approach_m: f64, total_deck_length_m: f64) -> Result<()> {
    if approach_m.is_finite() && approach_m >= -total_deck_length_m {
        return Ok(());
    }
    invalid_at(
        FieldPath::dotted("solver.approach_m"),
        format!(" = {approach_m:?}: must be >= -{total_deck_length_m:?} (the bridge length; negative values start the front axle on the bridge)"),
    )
}

/// track.laid_beyond_decks_m = d (one owner: the Python schema asks the core): a length of at
/// least MIN_LAID_BEYOND_DECKS_M, on a rail, not with track.max_train_length_m (which lays the
/// track under the whole train), for a train of moving forces only (`not_moving`: the first
/// vehicle that is not one; a vehicle in contact needs the rail under it at every position).
pub fn laid_beyond_decks_rule(
    d: f64,
    has_rail: bool,
    max_train_length_set: bool,
    not_moving: Option<usize>,
) -> Result<()> {
    let field = FieldPath::dotted("track.laid_beyond_decks_m");
    if !(d.is_finite() && d >= MIN_LAID_BEYOND_DECKS_M) {
        return invalid_at(field, format!(" = {d:?}: must be a length of at least {MIN_LAID_BEYOND_DECKS_M} m (the {LOAD_RAMP_M} m over which an axle takes up its load, then 40 m before the first deck), or unset: the track under the whole train"));
    }
    if !has_rail {
        return invalid_at(
            field,
            format!(" = {d:?}: track.preset = 'none' has no track to lay (the wheels run on the deck beam); unset it"),
        );
    }
    if max_train_length_set {
        return invalid_at(field, format!(" = {d:?} with track.max_train_length_m set: the one lays the track beyond the decks only, the other under the whole train; set one of them"));
    }
    if let Some(i) = not_moving {
        return invalid_at(field, format!(" = {d:?}: vehicle {i} of the train is not a moving force (its wheels need the rail under them at every position): a track laid beyond the decks carries moving forces only (vehicles of type 'moving_force'), or unset it"));
    }
    Ok(())
}

/// The unconditional stability rule of Newmark-β (one owner: the Python schema asks the core).
pub fn newmark_stability(beta: f64, gamma: f64) -> Result<()> {
    positive("solver.newmark_beta", beta)?;
    positive("solver.newmark_gamma", gamma)?;
    if gamma < 0.5 || beta < 0.25 * (0.5 + gamma).powi(2) - 1e-12 {
        return invalid_at(FieldPath::dotted("solver.newmark_beta"), format!(" = {beta:?}, newmark_gamma = {gamma:?}: unconditional stability needs gamma >= 0.5 and beta >= (gamma + 0.5)^2 / 4"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_track_laid_beyond_the_decks_is_refused_for_what_it_cannot_carry() {
        let msg = |d, rail, max, moving| laid_beyond_decks_rule(d, rail, max, moving).err().map(|e| e.message());
        assert_eq!(msg(MIN_LAID_BEYOND_DECKS_M, true, false, None), None);
        assert!(msg(59.9, true, false, None).unwrap().contains("at least 60 m"));
        assert!(msg(f64::NAN, true, false, None).unwrap().contains("at least 60 m"));
        assert!(msg(100.0, false, false, None).unwrap().contains("no track to lay"));
        assert!(msg(100.0, true, true, None).unwrap().contains("track.max_train_length_m set"));
        assert!(msg(100.0, true, false, Some(2)).unwrap().contains("vehicle 2 of the train is not a moving force"));
    }
}
