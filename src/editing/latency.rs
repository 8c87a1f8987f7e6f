//! The latency of edits by intent as the app runs them, one script for every host:
//! `benches/intent.rs` runs it natively, the browser app under `?bench-intent=R`
//! (`tests/web/bench.sh`), so the two report the same figures of the same edits.

use web_time::Instant;

use crate::attributes::Attribute;
use crate::editing::studio::{Studio, StudioError};

/// Milliseconds of each kind of intent edit, in the order they ran.
#[derive(Debug, Clone, Default)]
pub struct IntentLatency {
    /// An attribute control's tick while it is dragged (a step of the solver linearised at
    /// the drag's start, the projection on the drag budget, the check).
    pub tick: Vec<f64>,
    /// An attribute drag's first tick: builds the linearisation (k + 1 codes decoded).
    pub first_tick: Vec<f64>,
    /// A path drag's update per mouse move (the same as a tick, for a dragged point).
    pub drag: Vec<f64>,
    /// A path drag's first move (builds the linearisation).
    pub first_drag: Vec<f64>,
    /// The converged solve on release (attribute and path drags alike).
    pub release: Vec<f64>,
}

impl IntentLatency {
    /// One line per kind: median, p99 and max in ms, and the number of samples.
    pub fn summary(&self) -> Vec<String> {
        [
            ("attribute tick (dragging)", &self.tick),
            ("attribute drag's first tick", &self.first_tick),
            ("path drag update", &self.drag),
            ("path drag's first move", &self.first_drag),
            ("converged on release", &self.release),
        ]
        .into_iter()
        .map(|(label, v)| {
            let mut v = v.clone();
            v.sort_by(f64::total_cmp);
            let q = |p: f64| {
                v.get(((v.len().max(1) - 1) as f64 * p).round() as usize)
                    .copied()
                    .unwrap_or(f64::NAN)
            };
            format!(
                "{label}: median {:.2} ms, p99 {:.2} ms, max {:.2} ms ({} samples)",
                q(0.5),
                q(0.99),
                q(1.0),
                v.len()
            )
        })
        .collect()
    }
}

/// Runs `rounds` rounds on the studio's selected vehicle, each undone after it: the speed
/// control dragged over ±1.5 m/s in 30 ticks and released, then the path point 8 s into the
/// window dragged 3 m sideways in 30 moves and released.
pub fn intent_latency(s: &mut Studio, rounds: usize) -> Result<IntentLatency, StudioError> {
    let speed = s.attributes().ok_or(StudioError::NoSelection)?.speed;
    let ego = &s.generated.as_ref().ok_or(StudioError::NoSelection)?.ego;
    let (xy, first) = (ego.xy.clone(), ego.first_frame);
    let j = 200.min(xy.len().saturating_sub(1));
    let mut out = IntentLatency::default();
    let timed = |f: &mut dyn FnMut() -> Result<(), StudioError>| {
        let t = Instant::now();
        f().map(|()| t.elapsed().as_secs_f64() * 1e3)
    };
    for round in 0..rounds {
        s.dragging = true;
        for k in 0..30 {
            let v = speed
                + 1.5 * ((k as f64 + round as f64 * 0.1) / 30.0 * std::f64::consts::TAU).sin();
            let ms = timed(&mut || s.set_attribute(Attribute::Speed, v, k > 0).map(|_| ()))?;
            if k == 0 {
                &mut out.first_tick
            } else {
                &mut out.tick
            }
            .push(ms);
        }
        s.dragging = false;
        out.release.push(timed(&mut || s.settle().map(|_| ()))?);
        s.undo()?;
        let p = xy[j];
        for k in 0..30 {
            let d = 3.0 * (k + 1) as f64 / 30.0;
            let at = [p[0] + d * 0.6, p[1] + d * 0.8];
            let ms = timed(&mut || s.drag_point(first + j as u32, at))?;
            if k == 0 {
                &mut out.first_drag
            } else {
                &mut out.drag
            }
            .push(ms);
        }
        out.release
            .push(timed(&mut || s.release_drag().map(|_| ()))?);
        s.undo()?;
    }
    Ok(out)
}
