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

/// A sample sorted for its percentiles: numpy's default definition (linear interpolation
/// between the closest ranks), the one definition the dataset statistics and the
/// evaluation use, so that anyone can recompute either with numpy. NaNs are left out.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Sorted(Vec<f64>);

impl Sorted {
    /// `v` without its NaNs, sorted.
    pub fn new(mut v: Vec<f64>) -> Sorted {
        v.retain(|x| !x.is_nan());
        v.sort_by(f64::total_cmp);
        Sorted(v)
    }

    /// The values, ascending.
    pub fn values(&self) -> &[f64] {
        &self.0
    }

    /// The `p`-quantile (0 ≤ p ≤ 1) as `numpy.percentile(v, 100 p)`; 0 for an empty sample.
    pub fn quantile(&self, p: f64) -> f64 {
        let v = &self.0;
        if v.is_empty() {
            return 0.0;
        }
        let r = p.clamp(0.0, 1.0) * (v.len() - 1) as f64;
        let (i, f) = (r.floor() as usize, r - r.floor());
        if i + 1 < v.len() {
            v[i] + (v[i + 1] - v[i]) * f
        } else {
            v[i]
        }
    }
}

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
    /// numpy's percentiles ([`Sorted`]); all zero for an empty sample.
    pub fn of(v: Vec<f64>) -> Percentiles {
        let s = Sorted::new(v);
        Percentiles {
            min: s.quantile(0.0),
            p5: s.quantile(0.05),
            median: s.quantile(0.5),
            p95: s.quantile(0.95),
            max: s.quantile(1.0),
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
        p999_abs_accel: Sorted::new(accels).quantile(0.999),
        max_abs_kappa: max_kappa,
        max_lat_accel,
        p999_lat_accel: Sorted::new(lat).quantile(0.999),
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
            let v: Vec<f64> = (0..f.len())
                .map(|i| f.x_velocity[i].hypot(f.y_velocity[i]))
                .collect();
            let median = Sorted::new(v).quantile(0.5);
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

/// The data quality of one location's recordings: motion and VRU statistics, touching
/// bodies, vehicles off the drivable lanelets (`pita info --stats`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct QualityReport {
    pub location_id: u32,
    pub minutes: f64,
    pub motion: MotionStats,
    pub vrus: VruStats,
    /// Pairs of road users whose bodies overlap in some frame ([`find_overlaps`]).
    pub overlapping_pairs: usize,
    /// Vehicle frames (every 5th) whose centre is more than 0.5 m off every drivable
    /// lanelet, of `checked_frames` (both 0 where the location has no map).
    pub off_road_frames: usize,
    pub checked_frames: usize,
}

/// The quality of `recs` per location, ordered by location; `map_of` gives a location's
/// lanelets (None: the off-road count is skipped).
pub fn quality_by_location(
    recs: &[Recording],
    map_of: &dyn Fn(u32) -> Option<crate::map::LaneletMap>,
) -> Vec<QualityReport> {
    let mut locations: Vec<u32> = recs.iter().map(|r| r.meta.location_id).collect();
    locations.sort_unstable();
    locations.dedup();
    locations
        .into_iter()
        .map(|loc| {
            let here: Vec<&Recording> = recs.iter().filter(|r| r.meta.location_id == loc).collect();
            let map = map_of(loc);
            let (mut off, mut checked) = (0, 0);
            if let Some(m) = &map {
                for r in &here {
                    let (o, c) = off_road(m, r);
                    off += o;
                    checked += c;
                }
            }
            QualityReport {
                location_id: loc,
                minutes: here.iter().map(|r| r.meta.duration / 60.0).sum(),
                motion: motion_stats(here.iter().copied()),
                vrus: vru_stats(here.iter().copied()),
                overlapping_pairs: here.iter().map(|r| find_overlaps(r, 0.0).len()).sum(),
                off_road_frames: off,
                checked_frames: checked,
            }
        })
        .collect()
}

/// Vehicle frames (every 5th) off every drivable lanelet by more than 0.5 m, and how many
/// were checked.
fn off_road(m: &crate::map::LaneletMap, rec: &Recording) -> (usize, usize) {
    let mut off = 0;
    let mut total = 0;
    for t in rec.tracks.iter().filter(|t| t.meta.class.is_vehicle()) {
        for (x, y) in t.frames.x.iter().zip(&t.frames.y).step_by(5) {
            total += 1;
            if !m.on_drivable([*x, *y], 0.5) {
                off += 1;
            }
        }
    }
    (off, total)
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
        // numpy.percentile([1, 2, 4, 8], [5, 50, 95]) = [1.15, 3.0, 7.4]
        let s = Sorted::new(vec![8.0, 1.0, f64::NAN, 4.0, 2.0]);
        assert!((s.quantile(0.05) - 1.15).abs() < 1e-12);
        assert_eq!(s.quantile(0.5), 3.0);
        assert!((s.quantile(0.95) - 7.4).abs() < 1e-12);
    }
}
