//! rounD recordings: types, CSV reading and writing, learning windows.

pub mod round;
pub mod stats;
pub mod types;
pub mod windows;

pub use types::*;
