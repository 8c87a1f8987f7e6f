//! Latency of edits by intent as the app runs them (`Studio`, the default model, sample
//! recording 00, track 14): an attribute control's tick while it is dragged (a step of the
//! solver linearised at the drag's start, the projection on the drag budget, the check), a
//! path drag's update (the same for a dragged point), a drag's first move (which builds the
//! linearisation: one batched decode of k + 1 codes), and the converged solve on release.
//! Goals (issue "edit by intent"): tick ≤ 16 ms p99, drag update ≤ 100 ms p99, converged
//! ≤ 1 s, natively on the 2-core machine.
//! The script is `editing::latency`'s, which the browser runs too (`tests/web/bench.sh`).
//!   cargo bench --bench intent

use std::path::Path;

use pita::editing::latency::intent_latency;
use pita::files::Files;
use pita::studio::Studio;

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut s = Studio::new(
        Files::dir(root.join("assets/sample")),
        Files::dir(root.join("models")),
    )
    .expect("studio");
    s.select_model(pita::model::DEFAULT_MODEL).expect("model");
    s.open_recording(0).expect("recording 0");
    s.select_track(14).expect("track 14");
    let latency = intent_latency(&mut s, 20).expect("intent edits");
    for line in latency.summary() {
        println!("{line}");
    }
}
