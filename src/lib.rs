//! PITA Studio core: rounD data, lanelet maps, a traffic synthesizer on the real rounD
//! roundabouts, and the kinematic bicycle model the physics-informed autoencoder builds on.
//!
//! The library is headless; the `pita` binary and the app are thin shells over it.
//! See ARCHITECTURE.md for the data flow and a table of modules.

// Modules in pipeline order (ARCHITECTURE.md, "Allowed dependencies": each uses only
// those above it).

// Foundations.
pub mod files;
pub mod fsutil;
pub mod geometry;
pub mod kbm;

// Maps and recordings.
pub mod map;

pub mod dataset;

pub mod render;

pub mod synth;

// What a designer edits a vehicle by: attributes in real units (needs the map, not the model).
pub mod attributes;

// The one trajectory, the models that decode it, the check that judges it.
pub mod trajectory;

pub mod model;

pub mod check;

pub mod eval;

// Edits by intent: the goal solver over the latent coordinates.
pub mod goal;

// What a designer gets out: scenarios, their files, the search, the editor.
pub mod scenario;

pub mod export;

pub mod mine;

pub mod search;

pub mod editing;

#[cfg(feature = "gui")]
pub mod app;

/// The latent PCA moved to [`model::latent`] (and its fitting to [`model::latent_fit`]);
/// the old path keeps working.
pub mod latent {
    pub use crate::model::latent::*;
    pub use crate::model::latent_fit::{fit_model, FitError};
}

/// The KBM projection moved to [`trajectory::projection`]; the old path keeps working.
pub use trajectory::projection;

/// The editing stage moved to [`editing`]; the old paths keep working.
pub use editing::{edit, studio};
