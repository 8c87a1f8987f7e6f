//! PITA Studio core: rounD data, lanelet maps, a traffic synthesizer on the real rounD
//! roundabouts, and the kinematic bicycle model the physics-informed autoencoder builds on.
//!
//! The library is headless; the `pita` binary and the app are thin shells over it.
//! See ARCHITECTURE.md for the data flow and a table of modules.

#[cfg(feature = "gui")]
pub mod app;
pub mod check;
pub mod dataset;
pub mod edit;
pub mod eval;
pub mod export;
pub mod files;
pub mod fsutil;
pub mod geometry;
pub mod kbm;
pub mod latent;
pub mod map;
pub mod mine;
pub mod model;
pub mod projection;
pub mod render;
pub mod scenario;
pub mod studio;
pub mod synth;
