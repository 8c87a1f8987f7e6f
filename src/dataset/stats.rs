//! Quality statistics of recordings: track lengths, speeds, and the accelerations and
//! curvatures a differentiating reader recovers from the positions (the paper's
//! metrics use exactly this inversion). Used by `pita info --stats` and the tests.

use serde::Serialize;

use crate::dataset::body::{Body, Footprint};
use crate::dataset::Recording;
use crate::kbm::{invert_positions, DT};

/// Speeds below this (m/s) are ignored for curvature and lateral acceleration, where
/// κ = θ̇ / v is dominated by position noise.
pub const MIN_SPEED_FOR_CURVATURE: f64 = 2.0;

/// Percentiles of a sample.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Percentiles {
    pub min: f64,
    pub p5: f64,
    pub median: f64,
    pub p95: f64,
    pub max: f64,
}

impl Percentiles {
    /// Nearest-rank percentiles; all zero for an empty sample.
    pub fn of(mut v: Vec<f64>) -> Percentiles {
        if v.is_empty() {
            return Percentiles::default();
        }
        v.sort_by(f64::total_cmp);
        let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
        Percentiles {
            min: v[0],
            p5: q(0.05),
            median: q(0.5),
            p95: q(0.95),
            max: v[v.len() - 1],
        }
    }
}

/// Motion statistics over the vehicle tracks (VRUs excluded) of some recordings.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct MotionStats {
    pub tracks: usize,
    /// Track lengths in frames.
    pub track_frames: Percentiles,
    /// Share of tracks with at least 350 frames (14 s).
    pub share_at_least_350: f64,
    /// Speed over all vehicle frames (m/s).
    pub speed: Percentiles,
    /// Largest |a| from central differences of the positions (m/s²).
    pub max_abs_accel: f64,
    /// 99.9th percentile of that |a|.
    pub p999_abs_accel: f64,
    /// Largest |κ| from central differences, where v ≥ [`MIN_SPEED_FOR_CURVATURE`] (1/m).
    pub max_abs_kappa: f64,
    /// Largest lateral acceleration v²|κ| where v ≥ [`MIN_SPEED_FOR_CURVATURE`] (m/s²).
    pub max_lat_accel: f64,
    /// 99.9th percentile of the lateral acceleration.
    pub p999_lat_accel: f64,
}

fn quantile(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

/// Motion statistics of the vehicles in `recs`.
pub fn motion_stats<'a>(recs: impl IntoIterator<Item = &'a Recording>) -> MotionStats {
    let mut lengths = Vec::new();
    let mut speeds = Vec::new();
    let mut accels = Vec::new();
    let mut lat = Vec::new();
    let mut max_kappa: f64 = 0.0;
    for rec in recs {
        for t in rec.tracks.iter().filter(|t| t.meta.class.is_vehicle()) {
            let f = &t.frames;
            lengths.push(f.len() as f64);
            let xy: Vec<[f64; 2]> = f.x.iter().zip(&f.y).map(|(x, y)| [*x, *y]).collect();
            let sc = invert_positions(&xy, DT);
            for (s, c) in sc.states.iter().zip(&sc.controls) {
                speeds.push(s.v);
                accels.push(c.a.abs());
                if s.v >= MIN_SPEED_FOR_CURVATURE {
                    max_kappa = max_kappa.max(c.kappa.abs());
                    lat.push(s.v * s.v * c.kappa.abs());
                }
            }
        }
    }
    let n = lengths.len();
    let long = lengths.iter().filter(|l| **l >= 350.0).count();
    let max_abs_accel = accels.iter().copied().fold(0.0, f64::max);
    let max_lat_accel = lat.iter().copied().fold(0.0, f64::max);
    MotionStats {
        tracks: n,
        track_frames: Percentiles::of(lengths),
        share_at_least_350: if n == 0 { 0.0 } else { long as f64 / n as f64 },
        speed: Percentiles::of(speeds),
        max_abs_accel,
        p999_abs_accel: quantile(&mut accels, 0.999),
        max_abs_kappa: max_kappa,
        max_lat_accel,
        p999_lat_accel: quantile(&mut lat, 0.999),
    }
}

/// Pedestrians and cyclists of some recordings: how many, how often, how fast.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct VruStats {
    pub pedestrians: usize,
    pub bicycles: usize,
    /// Per hour of recording.
    pub pedestrians_per_hour: f64,
    pub bicycles_per_hour: f64,
    /// Share of all road users that are VRUs (rounD: 237 of 13 746, 1.7 %).
    pub share_of_road_users: f64,
    /// Per-track median speed (m/s) from the velocity columns, over the tracks of a class.
    pub pedestrian_speed: Percentiles,
    pub bicycle_speed: Percentiles,
}

/// VRU statistics of `recs`.
pub fn vru_stats<'a>(recs: impl IntoIterator<Item = &'a Recording>) -> VruStats {
    let (mut peds, mut bikes, mut all, mut seconds) = (Vec::new(), Vec::new(), 0usize, 0.0);
    for r in recs {
        seconds += r.meta.duration;
        all += r.tracks.len();
        for t in &r.tracks {
            let f = &t.frames;
            let mut v: Vec<f64> = (0..f.len())
                .map(|i| f.x_velocity[i].hypot(f.y_velocity[i]))
                .collect();
            let median = quantile(&mut v, 0.5);
            match t.meta.class {
                super::Class::Pedestrian => peds.push(median),
                super::Class::Bicycle => bikes.push(median),
                _ => {}
            }
        }
    }
    let hours = (seconds / 3600.0).max(1e-9);
    VruStats {
        pedestrians: peds.len(),
        bicycles: bikes.len(),
        pedestrians_per_hour: peds.len() as f64 / hours,
        bicycles_per_hour: bikes.len() as f64 / hours,
        share_of_road_users: if all == 0 {
            0.0
        } else {
            (peds.len() + bikes.len()) as f64 / all as f64
        },
        pedestrian_speed: Percentiles::of(peds),
        bicycle_speed: Percentiles::of(bikes),
    }
}

/// Pairs of road users whose bodies ([`Body`]: boxes, pedestrians as circles) overlap by
/// more than `tol` metres in some frame:
/// (track index a, track index b, first frame), a < b.
pub fn find_overlaps(rec: &Recording, tol: f64) -> Vec<(usize, usize, u32)> {
    let nf = rec.num_frames() as usize;
    let mut by_frame: Vec<Vec<(usize, Footprint)>> = vec![Vec::new(); nf];
    for (ti, t) in rec.tracks.iter().enumerate() {
        let f = &t.frames;
        for i in 0..f.len() {
            let body = Body::of(t.meta.class, f.length[i], f.width[i]);
            by_frame[f.frame[i] as usize]
                .push((ti, body.at([f.x[i], f.y[i]], f.heading[i].to_radians())));
        }
    }
    let mut found: std::collections::BTreeMap<(usize, usize), u32> = Default::default();
    for (frame, mut boxes) in by_frame.into_iter().enumerate() {
        boxes.sort_by(|a, b| a.1.center()[0].total_cmp(&b.1.center()[0]));
        for i in 0..boxes.len() {
            for j in i + 1..boxes.len() {
                let (a, b) = (&boxes[i], &boxes[j]);
                if b.1.center()[0] - a.1.center()[0] > a.1.radius() + 7.0 {
                    break;
                }
                if a.1.overlaps(&b.1, tol) {
                    let key = (a.0.min(b.0), a.0.max(b.0));
                    found.entry(key).or_insert(frame as u32);
                }
            }
        }
    }
    found.into_iter().map(|((a, b), f)| (a, b, f)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_a_ramp() {
        let p = Percentiles::of((0..=100).map(f64::from).collect());
        assert_eq!(p.min, 0.0);
        assert_eq!(p.p5, 5.0);
        assert_eq!(p.median, 50.0);
        assert_eq!(p.p95, 95.0);
        assert_eq!(p.max, 100.0);
        assert_eq!(Percentiles::of(vec![]), Percentiles::default());
    }
}
