//! Latency of edits by intent as the app runs them (`Studio`, the default model, sample
//! recording 00, track 14): an attribute control's tick while it is dragged (a step of the
//! solver linearised at the drag's start, the projection on the drag budget, the check), a
//! path drag's update (the same for a dragged point), a drag's first move (which builds the
//! linearisation: one batched decode of k + 1 codes), and the converged solve on release.
//! Goals (issue "edit by intent"): tick ≤ 16 ms p99, drag update ≤ 100 ms p99, converged
//! ≤ 1 s, natively on the 2-core machine.
//!   cargo bench --bench intent

use std::path::Path;
use std::time::Instant;

use pita::attributes::Attribute;
use pita::files::Files;
use pita::studio::Studio;

fn quantiles(v: &mut [f64]) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    (q(0.5), q(0.99), v[v.len() - 1])
}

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
    let speed = s.attributes().expect("attributes").speed;
    let xy = s.generated.as_ref().unwrap().ego.xy.clone();
    let first = s.generated.as_ref().unwrap().ego.first_frame;
    let rounds = 20;
    let (mut first_ms, mut tick_ms, mut drag_first, mut drag_ms, mut release_ms) =
        (vec![], vec![], vec![], vec![], vec![]);
    for round in 0..rounds {
        // An attribute control dragged over ±1.5 m/s in 30 ticks, then released.
        s.dragging = true;
        for k in 0..30 {
            let v = speed
                + 1.5 * ((k as f64 + round as f64 * 0.1) / 30.0 * std::f64::consts::TAU).sin();
            let t = Instant::now();
            s.set_attribute(Attribute::Speed, v, k > 0).expect("tick");
            let ms = t.elapsed().as_secs_f64() * 1e3;
            if k == 0 { &mut first_ms } else { &mut tick_ms }.push(ms);
        }
        s.dragging = false;
        let t = Instant::now();
        s.settle().expect("release");
        release_ms.push(t.elapsed().as_secs_f64() * 1e3);
        s.undo().expect("undo");
        // A path point 8 s into the window dragged 3 m sideways in 30 moves, released.
        let j = 200usize;
        let p = xy[j];
        for k in 0..30 {
            let d = 3.0 * (k + 1) as f64 / 30.0;
            let t = Instant::now();
            s.drag_point(first + j as u32, [p[0] + d * 0.6, p[1] + d * 0.8])
                .expect("drag");
            let ms = t.elapsed().as_secs_f64() * 1e3;
            if k == 0 {
                &mut drag_first
            } else {
                &mut drag_ms
            }
            .push(ms);
        }
        let t = Instant::now();
        s.release_drag().expect("release");
        release_ms.push(t.elapsed().as_secs_f64() * 1e3);
        s.undo().expect("undo");
    }
    for (label, v) in [
        ("attribute tick (dragging)", &mut tick_ms),
        ("attribute drag's first tick", &mut first_ms),
        ("path drag update", &mut drag_ms),
        ("path drag's first move", &mut drag_first),
        ("converged on release", &mut release_ms),
    ] {
        let n = v.len();
        let (m, p99, max) = quantiles(v);
        println!("{label}: median {m:.2} ms, p99 {p99:.2} ms, max {max:.2} ms ({n} samples)");
    }
}
