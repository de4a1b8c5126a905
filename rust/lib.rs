#![allow(non_snake_case)] // field names carry their SI units (N, Pa, …), as the case files do
//! ttbi core: 2D train–track–bridge dynamic interaction.
//!
//! Modules, one concept each: `beam` (Hermite element), `spec` (input contract), `layout`
//! (geometry and DOF numbering), `assembly` (matrices, Rayleigh damping), `vehicle`,
//! `contact` (laws and Newton), `newmark`, `sparse` (faer Cholesky), `statics` (initial
//! equilibrium), `stepper` (time loop, lockstep ensembles), `ensemble` (grouping many runs), `recorder`; `python` holds the pyo3 bindings only.
pub mod assembly;
pub mod baseline;
pub mod beam;
pub mod contact;
pub mod ensemble;
pub mod error;
pub mod irregularity;
pub mod layout;
pub mod model;
pub mod newmark;
pub mod recorder;
pub mod resolve;
pub mod sparse;
pub mod spec;
pub mod statics;
pub mod stepper;
pub mod vehicle;

#[cfg(feature = "python")]
mod python;

pub use error::{Result, TtbiError};
pub use model::Model;
pub use spec::ModelSpec;

/// Build and run a model from its JSON spec; `progress(step, total)` returning false stops it.
pub fn simulate_json(spec_json: &str, full_field: bool, progress: stepper::Progress) -> Result<stepper::RunOutput> {
    let spec = ModelSpec::from_json(spec_json)?;
    let model = Model::build(spec)?;
    stepper::run(&model, full_field, progress)
}

/// Build every model from its JSON spec (all inputs are checked before any run starts), then
/// run them, grouped into lockstep ensembles where they share the infrastructure. An error
/// carries the index of the spec it belongs to.
pub fn simulate_many_json(specs: &[String], full_field: bool, progress: stepper::Progress) -> std::result::Result<Vec<stepper::RunOutput>, stepper::MemberError> {
    let models = specs.iter().enumerate()
        .map(|(i, s)| ModelSpec::from_json(s).and_then(Model::build).map_err(|e| (i, e)))
        .collect::<std::result::Result<Vec<Model>, _>>()?;
    ensemble::run_many(&models, full_field, progress)
}
