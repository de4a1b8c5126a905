//! The core's rules and formulas that the Python schema asks about when a case is made, so each
//! has one owner (rust/spec/rules.rs, rust/spec/validation.rs, rust/fe/contact.rs,
//! rust/modal/modes.rs). Each is None when the input is allowed, else the message.
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use super::errors::path_tuple;
use super::harness::call;
use crate::error::{FieldPath, TtbiError};

/// The message of a rule's error, None if the rule holds.
fn message(r: crate::Result<()>) -> Option<String> {
    r.err().map(|e| e.message())
}

/// None if Newmark's (beta, gamma) are unconditionally stable, else the message.
#[pyfunction]
pub(super) fn newmark_stability_error(py: Python<'_>, beta: f64, gamma: f64) -> PyResult<Option<String>> {
    call(py, move || Ok(message(crate::spec::newmark_stability(beta, gamma))))
}

/// None if the first sleeper's distance from each deck's left support fits the sleeper
/// spacing, else the message.
#[pyfunction]
pub(super) fn sleeper_offset_error(py: Python<'_>, offset_m: f64, spacing_m: f64) -> PyResult<Option<String>> {
    call(py, move || Ok(message(crate::spec::sleeper_offset_rule(offset_m, spacing_m))))
}

/// None if the front axle's start distance before the bridge is allowed for decks of the given
/// total length, else the message.
#[pyfunction]
pub(super) fn approach_error(py: Python<'_>, approach_m: f64, total_deck_length_m: f64) -> PyResult<Option<String>> {
    call(py, move || Ok(message(crate::spec::approach_rule(approach_m, total_deck_length_m))))
}

/// None if a track laid `laid_m` beyond the decks is allowed (on the rail of `track_preset`, as
/// the spec names it, without track.max_train_length_m, `not_moving` the first vehicle that is
/// not a moving force), else the message.
#[pyfunction]
#[pyo3(signature = (laid_m, track_preset, max_train_length_set, not_moving))]
pub(super) fn laid_beyond_decks_error(
    py: Python<'_>,
    laid_m: f64,
    track_preset: String,
    max_train_length_set: bool,
    not_moving: Option<usize>,
) -> PyResult<Option<String>> {
    call(py, move || {
        let preset: crate::spec::TrackPreset = serde_json::from_value(serde_json::Value::String(track_preset))
            .map_err(|e| TtbiError::InvalidInput(format!("track.preset: {e}")))?;
        let has_rail = preset != crate::spec::TrackPreset::None;
        Ok(message(crate::spec::laid_beyond_decks_rule(laid_m, has_rail, max_train_length_set, not_moving)))
    })
}

/// None if a vehicle table (JSON, as in the spec's `vehicles`) is consistent, else
/// (path within the vehicle, detail): e.g. (("wheelbase_m",), " = 13.0 exceeds ..."); the
/// caller puts its own path for the vehicle in front.
#[pyfunction]
pub(super) fn vehicle_error<'py>(
    py: Python<'py>,
    vehicle_json: String,
) -> PyResult<Option<(Bound<'py, PyTuple>, String)>> {
    let err: Option<(FieldPath, String)> = call(py, move || {
        Ok(match serde_json::from_str::<crate::spec::VehicleSpec>(&vehicle_json) {
            Err(e) => Some((FieldPath::default(), format!(": {e}"))),
            Ok(v) => match v.validate(0) {
                Ok(()) => None,
                // The path is vehicles[0]...: the vehicle's own part of it follows.
                Err(TtbiError::InvalidField { path, detail }) => {
                    Some((FieldPath(path.0.into_iter().skip(2).collect()), detail))
                }
                Err(other) => Some((FieldPath::default(), format!(": {}", other.message()))),
            },
        })
    })?;
    err.map(|(path, detail)| Ok((path_tuple(py, &path)?, detail))).transpose()
}

/// Hertz coefficient C_H (N/m^1.5) of a wheelset of wheel radius R (m).
#[pyfunction]
pub(super) fn hertz_coefficient(py: Python<'_>, wheel_radius_m: f64) -> PyResult<f64> {
    call(py, move || Ok(crate::fe::contact::hertz_coefficient(wheel_radius_m)))
}

/// EN 1990 A2.4.4.2.1(4)P: the cut-off frequency (Hz) of deck accelerations,
/// max(minimum_hz, 1.5 f1, f3), from the first and third deck frequencies (Hz); `minimum_hz`
/// None is the code's 30 Hz (`EN_ACCELERATION_CUTOFF_FLOOR_HZ`).
#[pyfunction]
#[pyo3(signature = (f1_hz, f3_hz, minimum_hz=None))]
pub(super) fn acceleration_cutoff_hz(py: Python<'_>, f1_hz: f64, f3_hz: f64, minimum_hz: Option<f64>) -> PyResult<f64> {
    let floor = minimum_hz.unwrap_or(crate::modal::modes::EN_CUTOFF_FLOOR_HZ);
    call(py, move || Ok(crate::modal::modes::acceleration_cutoff_hz(f1_hz, f3_hz, floor)))
}

/// The deck-acceleration filter's pass band (Hz) for the cut-off `cutoff_hz` and the deck's mode
/// frequencies (Hz): halfway between the highest mode at or below the cut-off and the next,
/// never below the cut-off; the cut-off itself without a mode on either side (fe/deck).
#[pyfunction]
pub(super) fn acceleration_pass_band_hz(
    py: Python<'_>,
    cutoff_hz: f64,
    mode_frequencies_hz: Vec<f64>,
) -> PyResult<f64> {
    call(py, move || Ok(crate::fe::deck::pass_band_hz(cutoff_hz, &mode_frequencies_hz)))
}
