//! pyo3 bindings: convert and call, nothing else (the module `ttbi._core`; its typed stub is
//! python/ttbi/_core.pyi). One file per bound object: `deck` (the deck built once: masses, modes,
//! cut-off, influence lines), `model` (a model built once, its facts
//! and matrices), `run` (runs and their records), `screen` (the modal screening), `rules` (the
//! core's rules the Python schema asks about); `errors` (the exception classes, owned here) and
//! `harness` (the one way into the core: GIL released, Ctrl-C and progress honoured, panics
//! caught, so a Rust panic never crosses into Python).
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

mod deck;
mod errors;
mod harness;
mod model;
mod rules;
mod run;
mod screen;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    if let Some(e) = crate::fe::simd::env_error() {
        return Err(PyValueError::new_err(e));
    }
    errors::add_to(m)?;
    m.add_class::<model::PyModel>()?;
    m.add_class::<deck::PyDeck>()?;
    m.add_function(wrap_pyfunction!(deck::build_counts, m)?)?;
    m.add_function(wrap_pyfunction!(deck::train_facts, m)?)?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(run::run_streamed, m)?)?;
    m.add_function(wrap_pyfunction!(run::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(run::simulate_many, m)?)?;
    m.add_function(wrap_pyfunction!(model::timing_references, m)?)?;
    m.add_function(wrap_pyfunction!(model::resolve, m)?)?;
    m.add_function(wrap_pyfunction!(model::matrices, m)?)?;
    m.add_function(wrap_pyfunction!(rules::newmark_stability_error, m)?)?;
    m.add_function(wrap_pyfunction!(rules::hertz_coefficient, m)?)?;
    m.add_function(wrap_pyfunction!(rules::vehicle_error, m)?)?;
    m.add_function(wrap_pyfunction!(rules::sleeper_offset_error, m)?)?;
    m.add_function(wrap_pyfunction!(rules::approach_error, m)?)?;
    m.add_function(wrap_pyfunction!(rules::laid_beyond_decks_error, m)?)?;
    m.add_function(wrap_pyfunction!(rules::acceleration_cutoff_hz, m)?)?;
    m.add_function(wrap_pyfunction!(rules::acceleration_pass_band_hz, m)?)?;
    m.add_function(wrap_pyfunction!(screen::screen, m)?)?;
    m.add("SPEC_SCHEMA_VERSION", crate::spec::SCHEMA_VERSION)?;
    m.add("GRAVITY_MPS2", crate::fe::vehicle::GRAVITY)?;
    m.add("DEFAULT_MIN_STEPS_PER_DECK_PERIOD", crate::spec::DEFAULT_MIN_STEPS_PER_DECK_PERIOD)?;
    m.add("DEFAULT_MAX_STEPS", crate::spec::DEFAULT_MAX_STEPS)?;
    m.add("DEFAULT_NEWMARK_BETA", crate::spec::DEFAULT_NEWMARK_BETA)?;
    m.add("DEFAULT_NEWMARK_GAMMA", crate::spec::DEFAULT_NEWMARK_GAMMA)?;
    m.add("DEFAULT_RECORD_EVERY", crate::spec::DEFAULT_RECORD_EVERY)?;
    m.add("EN_ACCELERATION_CUTOFF_FLOOR_HZ", crate::modal::modes::EN_CUTOFF_FLOOR_HZ)?;
    m.add("MAX_ENSEMBLE", crate::fe::stepper::MAX_ENSEMBLE)?;
    m.add("WINDOW_MIN_MARGIN_M", crate::fe::stepper::MIN_MARGIN_M)?;
    m.add("SIMD", crate::fe::simd::isa().name())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
