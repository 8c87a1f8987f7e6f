//! The editing stage: one vehicle's editing session ([`edit`]: window, code, sliders,
//! time shift → a decoded, placed, checked variant → scenario) and the editor's whole
//! state without a screen ([`studio`]: recordings, model, selection, undo, export), which
//! the app draws; [`latency`] times intent edits the same way natively and in the browser.

pub mod edit;
pub mod latency;
pub mod studio;
