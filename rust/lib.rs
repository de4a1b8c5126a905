#![allow(non_snake_case)] // field names carry their SI units (N, Pa, …), as the case files do
//! ttbi core: 2D train–track–bridge dynamic interaction.
//!
//! Modules, one concept each: `beam` (Hermite element), `spec` (input contract), `layout`
//! (geometry and DOF numbering), `assembly` (matrices, Rayleigh damping), `vehicle`,
//! `contact` (laws and Newton), `newmark`, `sparse` (faer Cholesky), `statics` (initial
//! equilibrium), `stepper` (time loop), `recorder`; `python` holds the pyo3 bindings only.
pub mod assembly;
pub mod baseline;
pub mod beam;
pub mod contact;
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
