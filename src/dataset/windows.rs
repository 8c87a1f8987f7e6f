//! Learning windows: fixed-length pieces of vehicle tracks, moved to start at the origin
//! with heading +x (the paper's preprocessing), with the start pose kept to undo it;
//! and the deterministic train/validation split by recording that every model shares.

use serde::{Deserialize, Serialize};

use super::{Class, Recording, Track};

/// How tracks are cut into windows.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WindowConfig {
    /// Frames per window (the paper's T = 350, 14 s at 25 Hz).
    pub length: usize,
    /// Frames between the starts of consecutive windows of one track.
    pub stride: usize,
    /// Windows whose vehicle moves less than this (m, start to end) are skipped:
    /// parked vehicles carry no motion to learn.
    pub min_displacement: f64,
}

impl Default for WindowConfig {
    fn default() -> Self {
        WindowConfig {
            length: 350,
            stride: 25,
            min_displacement: 1.0,
        }
    }
}

/// Where a window starts in the scene: the transform that normalised it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StartPose {
    pub x: f64,
    pub y: f64,
    /// Heading at the first frame (rad), from the track's heading column.
    pub theta: f64,
}

impl StartPose {
    /// Scene → window frame (origin at the start, initial heading along +x).
    pub fn normalize(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.theta.sin_cos();
        let dx = p[0] - self.x;
        let dy = p[1] - self.y;
        [c * dx + s * dy, -s * dx + c * dy]
    }

    /// Window frame → scene.
    pub fn denormalize(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.theta.sin_cos();
        [self.x + c * p[0] - s * p[1], self.y + s * p[0] + c * p[1]]
    }
}

/// One window of one track.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Window {
    pub recording_id: u32,
    pub location_id: u32,
    pub track_id: u32,
    pub class: Class,
    /// Absolute frame of the first sample.
    pub start_frame: u32,
    pub pose: StartPose,
    /// Normalised positions, one per frame.
    pub xy: Vec<[f64; 2]>,
}

impl Window {
    /// The window's positions back in the scene frame.
    pub fn scene_xy(&self) -> Vec<[f64; 2]> {
        self.xy.iter().map(|p| self.pose.denormalize(*p)).collect()
    }
}

/// Frame indices (into `track.frames`) where the track's windows start: every `stride`
/// frames, full length, moving at least `min_displacement`; none for VRUs.
fn window_starts<'a>(track: &'a Track, cfg: &'a WindowConfig) -> impl Iterator<Item = usize> + 'a {
    let f = &track.frames;
    let n = f.len();
    let ok = cfg.length > 0 && n >= cfg.length && track.meta.class.is_vehicle();
    let last = if ok { n - cfg.length + 1 } else { 0 };
    (0..last).step_by(cfg.stride.max(1)).filter(move |&i0| {
        let i1 = i0 + cfg.length - 1;
        (f.x[i1] - f.x[i0]).hypot(f.y[i1] - f.y[i0]) >= cfg.min_displacement
    })
}

/// Windows of one track (`location_id` is taken from the recording).
pub fn track_windows(track: &Track, location_id: u32, cfg: &WindowConfig) -> Vec<Window> {
    let f = &track.frames;
    window_starts(track, cfg)
        .map(|i0| {
            let pose = StartPose {
                x: f.x[i0],
                y: f.y[i0],
                theta: f.heading[i0].to_radians(),
            };
            Window {
                recording_id: track.meta.recording_id,
                location_id,
                track_id: track.meta.track_id,
                class: track.meta.class,
                start_frame: f.frame[i0],
                pose,
                xy: (i0..i0 + cfg.length)
                    .map(|i| pose.normalize([f.x[i], f.y[i]]))
                    .collect(),
            }
        })
        .collect()
}

/// Windows of every vehicle track of a recording.
pub fn recording_windows(rec: &Recording, cfg: &WindowConfig) -> Vec<Window> {
    rec.tracks
        .iter()
        .flat_map(|t| track_windows(t, rec.meta.location_id, cfg))
        .collect()
}

/// Number of windows a recording yields (same rule as [`recording_windows`]), without
/// building them.
pub fn count_windows(rec: &Recording, cfg: &WindowConfig) -> usize {
    rec.tracks
        .iter()
        .map(|t| window_starts(t, cfg).count())
        .sum()
}

/// Why no window could be cut where one was asked for.
#[derive(Debug, thiserror::Error)]
pub enum WindowError {
    #[error("track {track_id} is not in recording {recording_id}")]
    NoTrack { recording_id: u32, track_id: u32 },
    #[error("track {track_id} is a {class}: only vehicles are edited")]
    NotVehicle { track_id: u32, class: Class },
    #[error("track {track_id} has {frames} frames, the model needs windows of {needed}")]
    TooShort {
        track_id: u32,
        frames: usize,
        needed: usize,
    },
    #[error(
        "track {track_id}: a window of {length} frames cannot start at frame {start} (the \
         track spans {first}..={last})"
    )]
    BadStart {
        track_id: u32,
        start: u32,
        length: usize,
        first: u32,
        last: u32,
    },
}

/// Where a window of `length` frames of `track` starts (an index into its frames): at
/// `start` (an absolute frame) if given, else centred on the track.
pub fn window_start(
    track: &Track,
    length: usize,
    start: Option<u32>,
) -> Result<usize, WindowError> {
    let n = track.frames.len();
    if n < length {
        return Err(WindowError::TooShort {
            track_id: track.meta.track_id,
            frames: n,
            needed: length,
        });
    }
    match start {
        None => Ok((n - length) / 2),
        Some(f) => {
            track
                .index_of_frame(f)
                .filter(|i| i + length <= n)
                .ok_or(WindowError::BadStart {
                    track_id: track.meta.track_id,
                    start: f,
                    length,
                    first: track.meta.initial_frame,
                    last: track.meta.final_frame,
                })
        }
    }
}

/// The `t`-frame window of vehicle `track_id` starting at absolute frame `start` (centred
/// when None), normalised as the models see it: the window an edit or a search starts from.
pub fn select_window(
    recording: &Recording,
    track_id: u32,
    start: Option<u32>,
    t: usize,
) -> Result<Window, WindowError> {
    let track = recording.track(track_id).ok_or(WindowError::NoTrack {
        recording_id: recording.meta.recording_id,
        track_id,
    })?;
    if !track.meta.class.is_vehicle() {
        return Err(WindowError::NotVehicle {
            track_id,
            class: track.meta.class,
        });
    }
    let i0 = window_start(track, t, start)?;
    let start_frame = track.frames.frame[i0];
    let cfg = WindowConfig {
        length: t,
        stride: 1,
        min_displacement: 0.0,
    };
    // One window per frame at stride 1; pick the one at i0 without cutting them all.
    let mut sub = track.clone();
    sub.frames = track.frames.slice(i0, t);
    let w = track_windows(&sub, recording.meta.location_id, &cfg)
        .into_iter()
        .next()
        .expect("a full-length window of a vehicle track");
    debug_assert_eq!(w.start_frame, start_frame);
    Ok(w)
}

/// Which recordings train and which validate.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Split {
    pub train: Vec<u32>,
    pub validation: Vec<u32>,
}

impl Split {
    /// True when the recording belongs to the validation set.
    pub fn is_validation(&self, recording_id: u32) -> bool {
        self.validation.contains(&recording_id)
    }
}

fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Splits recordings by id: the `round(ratio · n)` recordings with the smallest hash of
/// (id, seed) validate (at least one when there are two or more and ratio > 0), the rest
/// train. Depends only on the ids, the ratio and the seed, so every model gets the same.
pub fn split_by_recording(recording_ids: &[u32], validation_ratio: f64, seed: u64) -> Split {
    let mut ids: Vec<u32> = recording_ids.to_vec();
    ids.sort_unstable();
    ids.dedup();
    let n = ids.len();
    let mut n_val = (validation_ratio.clamp(0.0, 1.0) * n as f64).round() as usize;
    if validation_ratio > 0.0 && n >= 2 {
        n_val = n_val.clamp(1, n - 1);
    }
    let mut scored: Vec<(u64, u32)> = ids
        .iter()
        .map(|&id| (splitmix64(u64::from(id) ^ splitmix64(seed)), id))
        .collect();
    scored.sort_unstable();
    let mut validation: Vec<u32> = scored[..n_val].iter().map(|x| x.1).collect();
    let mut train: Vec<u32> = scored[n_val..].iter().map(|x| x.1).collect();
    validation.sort_unstable();
    train.sort_unstable();
    Split { train, validation }
}

/// [`split_by_recording`] within each location, merged: every location with at least two
/// recordings is represented in both sets; a location's only recording trains,
/// unless no location has two, when the split is made across all recordings. `recordings` holds (recordingId, locationId).
pub fn split_by_location(recordings: &[(u32, u32)], validation_ratio: f64, seed: u64) -> Split {
    let mut locations: Vec<u32> = recordings.iter().map(|r| r.1).collect();
    locations.sort_unstable();
    locations.dedup();
    let mut split = Split {
        train: Vec::new(),
        validation: Vec::new(),
    };
    for loc in locations {
        let ids: Vec<u32> = recordings
            .iter()
            .filter(|r| r.1 == loc)
            .map(|r| r.0)
            .collect();
        if ids.len() < 2 {
            split.train.extend(ids);
            continue;
        }
        let s = split_by_recording(&ids, validation_ratio, seed);
        split.train.extend(s.train);
        split.validation.extend(s.validation);
    }
    if split.validation.is_empty() {
        // No location has two recordings: split across locations instead.
        let ids: Vec<u32> = recordings.iter().map(|r| r.0).collect();
        return split_by_recording(&ids, validation_ratio, seed);
    }
    split.train.sort_unstable();
    split.validation.sort_unstable();
    split
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pose_roundtrip() {
        let p = StartPose {
            x: 10.0,
            y: -5.0,
            theta: 2.0,
        };
        let q = [13.0, 7.5];
        let r = p.denormalize(p.normalize(q));
        assert!((r[0] - q[0]).abs() < 1e-12 && (r[1] - q[1]).abs() < 1e-12);
        // The start heading maps to +x.
        let ahead = [p.x + 2.0 * p.theta.cos(), p.y + 2.0 * p.theta.sin()];
        let n = p.normalize(ahead);
        assert!((n[0] - 2.0).abs() < 1e-12 && n[1].abs() < 1e-12);
    }

    #[test]
    fn split_is_deterministic_and_disjoint() {
        let ids: Vec<u32> = (0..24).collect();
        let a = split_by_recording(&ids, 0.2, 7);
        let b = split_by_recording(&ids.iter().rev().copied().collect::<Vec<_>>(), 0.2, 7);
        assert_eq!(a, b);
        assert_eq!(a.validation.len(), 5);
        assert_eq!(a.train.len(), 19);
        assert!(a.validation.iter().all(|v| !a.train.contains(v)));
        let c = split_by_recording(&ids, 0.2, 8);
        assert_ne!(a, c, "the seed changes the split");
        let two = split_by_recording(&[3, 4], 0.2, 0);
        assert_eq!(two.validation.len(), 1);
    }
}
