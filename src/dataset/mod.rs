//! rounD recordings: types, CSV reading and writing, learning windows.

pub mod body;
pub mod round;
pub mod stats;
pub mod summary;
pub mod types;
pub mod windows;

pub use body::Body;
pub use types::*;
