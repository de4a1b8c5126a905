//! The resolved model as the core receives it (JSON from the Python layer; all SI units).
//! Python fills every default; the core validates again so a direct Rust caller is safe too.
//! The schema carries a version, and floats are parsed exactly (serde_json `float_roundtrip`).
//! Irregularity samples arrive as arrays through the bindings, not as JSON lists.
//!
//! `types` (the spec's structs), `defaults` (its solver defaults), `rules` (a field's range and
//! the cross-field rules the Python schema asks about), `validation` (a whole spec, every error
//! with its field path), `train` (axle positions behind the front axle).
mod defaults;
mod rules;
mod train;
mod types;
mod validation;

pub use defaults::{
    DEFAULT_MAX_STEPS, DEFAULT_MIN_STEPS_PER_DECK_PERIOD, DEFAULT_NEWMARK_BETA, DEFAULT_NEWMARK_GAMMA,
    DEFAULT_RECORD_EVERY,
};
pub use rules::{approach_rule, laid_beyond_decks_rule, newmark_stability, sleeper_offset_rule};
pub use train::train_axle_offsets;
pub use types::*;
pub use validation::MAX_AXLES;
