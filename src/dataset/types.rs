//! In-memory rounD recording: the shapes every other module reads.
//!
//! Units are the dataset's: metres, m/s, m/s², heading in degrees in [0, 360)
//! counter-clockwise from +x. Positions are in the recording's local frame
//! (UTM minus `x_utm_origin`/`y_utm_origin`).

use serde::{Deserialize, Serialize};

/// rounD's road-user class (`class` column of tracksMeta).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Class {
    Car,
    Van,
    Truck,
    Bus,
    Trailer,
    Motorcycle,
    Bicycle,
    Pedestrian,
}

impl Class {
    /// Every class, in rounD's documentation order.
    pub const ALL: [Class; 8] = [
        Class::Car,
        Class::Van,
        Class::Truck,
        Class::Bus,
        Class::Trailer,
        Class::Motorcycle,
        Class::Bicycle,
        Class::Pedestrian,
    ];

    /// The spelling used in tracksMeta.csv.
    pub fn as_str(self) -> &'static str {
        match self {
            Class::Car => "car",
            Class::Van => "van",
            Class::Truck => "truck",
            Class::Bus => "bus",
            Class::Trailer => "trailer",
            Class::Motorcycle => "motorcycle",
            Class::Bicycle => "bicycle",
            Class::Pedestrian => "pedestrian",
        }
    }

    /// Parses the tracksMeta spelling (case-insensitive; rounD also writes `truck_bus`).
    pub fn parse(s: &str) -> Option<Class> {
        Some(match s.trim().to_ascii_lowercase().as_str() {
            "car" => Class::Car,
            "van" => Class::Van,
            "truck" | "truck_bus" => Class::Truck,
            "bus" => Class::Bus,
            "trailer" => Class::Trailer,
            "motorcycle" => Class::Motorcycle,
            "bicycle" => Class::Bicycle,
            "pedestrian" => Class::Pedestrian,
            _ => return None,
        })
    }

    /// Vulnerable road users: rounD gives them width = length = 0.
    pub fn is_vru(self) -> bool {
        matches!(self, Class::Bicycle | Class::Pedestrian)
    }

    /// Motorised vehicles: what the trajectory models learn from.
    pub fn is_vehicle(self) -> bool {
        !self.is_vru()
    }
}

impl std::fmt::Display for Class {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One row of `NN_recordingMeta.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordingMeta {
    pub recording_id: u32,
    pub location_id: u32,
    pub frame_rate: f64,
    /// Speed limit in m/s.
    pub speed_limit: f64,
    pub weekday: String,
    pub start_time: String,
    /// Duration in seconds.
    pub duration: f64,
    pub num_tracks: u32,
    pub num_vehicles: u32,
    #[serde(rename = "numVRUs")]
    pub num_vrus: u32,
    pub lat_location: f64,
    pub lon_location: f64,
    pub x_utm_origin: f64,
    pub y_utm_origin: f64,
    pub ortho_px_to_meter: f64,
}

/// One row of `NN_tracksMeta.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrackMeta {
    pub recording_id: u32,
    pub track_id: u32,
    pub initial_frame: u32,
    pub final_frame: u32,
    pub num_frames: u32,
    pub width: f64,
    pub length: f64,
    pub class: Class,
}

/// The per-frame columns of one track (structure of arrays, one entry per frame,
/// frames contiguous from `meta.initial_frame` to `meta.final_frame`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TrackFrames {
    pub frame: Vec<u32>,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    /// Degrees, [0, 360), counter-clockwise from +x.
    pub heading: Vec<f64>,
    pub width: Vec<f64>,
    pub length: Vec<f64>,
    pub x_velocity: Vec<f64>,
    pub y_velocity: Vec<f64>,
    pub x_acceleration: Vec<f64>,
    pub y_acceleration: Vec<f64>,
    pub lon_velocity: Vec<f64>,
    pub lat_velocity: Vec<f64>,
    pub lon_acceleration: Vec<f64>,
    pub lat_acceleration: Vec<f64>,
}

impl TrackFrames {
    /// Number of frames.
    pub fn len(&self) -> usize {
        self.frame.len()
    }

    /// True when the track has no frames.
    pub fn is_empty(&self) -> bool {
        self.frame.is_empty()
    }

    /// Frames `start..start + len` (all columns).
    pub fn slice(&self, start: usize, len: usize) -> TrackFrames {
        let r = start..start + len;
        let c = |v: &Vec<f64>| v[r.clone()].to_vec();
        TrackFrames {
            frame: self.frame[r.clone()].to_vec(),
            x: c(&self.x),
            y: c(&self.y),
            heading: c(&self.heading),
            width: c(&self.width),
            length: c(&self.length),
            x_velocity: c(&self.x_velocity),
            y_velocity: c(&self.y_velocity),
            x_acceleration: c(&self.x_acceleration),
            y_acceleration: c(&self.y_acceleration),
            lon_velocity: c(&self.lon_velocity),
            lat_velocity: c(&self.lat_velocity),
            lon_acceleration: c(&self.lon_acceleration),
            lat_acceleration: c(&self.lat_acceleration),
        }
    }

    /// Every column from consecutive frames' positions and headings (rad): velocities and
    /// accelerations are central differences of the positions (what a differentiating
    /// reader computes), their lon/lat parts rotated by the heading.
    pub fn from_poses(
        first_frame: u32,
        x: Vec<f64>,
        y: Vec<f64>,
        theta: &[f64],
        width: f64,
        length: f64,
    ) -> TrackFrames {
        use crate::kbm::{gradient, DT};
        let n = x.len();
        let vx = gradient(&x, DT);
        let vy = gradient(&y, DT);
        let ax = gradient(&vx, DT);
        let ay = gradient(&vy, DT);
        let mut f = TrackFrames {
            frame: (first_frame..first_frame + n as u32).collect(),
            heading: theta
                .iter()
                .map(|t| crate::geometry::rad_to_heading_deg(*t))
                .collect(),
            width: vec![width; n],
            length: vec![length; n],
            ..Default::default()
        };
        for i in 0..n {
            let (s, c) = theta[i].sin_cos();
            f.lon_velocity.push(vx[i] * c + vy[i] * s);
            f.lat_velocity.push(-vx[i] * s + vy[i] * c);
            f.lon_acceleration.push(ax[i] * c + ay[i] * s);
            f.lat_acceleration.push(-ax[i] * s + ay[i] * c);
        }
        f.x = x;
        f.y = y;
        f.x_velocity = vx;
        f.y_velocity = vy;
        f.x_acceleration = ax;
        f.y_acceleration = ay;
        f
    }
}

/// One road user: its meta row and its frames.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    pub meta: TrackMeta,
    pub frames: TrackFrames,
}

impl Track {
    /// Index into `frames` of an absolute frame number, if the track is present then.
    pub fn index_of_frame(&self, frame: u32) -> Option<usize> {
        if frame < self.meta.initial_frame || frame > self.meta.final_frame {
            return None;
        }
        let i = (frame - self.meta.initial_frame) as usize;
        (i < self.frames.len()).then_some(i)
    }
}

/// A whole recording: meta, tracks sorted by track id, and the background image if present.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    pub meta: RecordingMeta,
    pub tracks: Vec<Track>,
    /// PNG bytes of `NN_background.png` (kept encoded; decoded by whoever draws it).
    pub background_png: Option<Vec<u8>>,
}

impl Recording {
    /// The track with this id.
    pub fn track(&self, track_id: u32) -> Option<&Track> {
        self.tracks
            .binary_search_by_key(&track_id, |t| t.meta.track_id)
            .ok()
            .map(|i| &self.tracks[i])
    }

    /// Total number of frame rows over all tracks.
    pub fn num_rows(&self) -> usize {
        self.tracks.iter().map(|t| t.frames.len()).sum()
    }

    /// Last frame index any track reaches, plus one.
    pub fn num_frames(&self) -> u32 {
        self.tracks
            .iter()
            .map(|t| t.meta.final_frame + 1)
            .max()
            .unwrap_or(0)
    }
}

/// Background-image pixel of a local position, as rounD's own viewer maps it
/// (the shipped PNG is scaled down by 10 from the orthophoto).
pub fn local_to_pixel(x: f64, y: f64, ortho_px_to_meter: f64) -> (f64, f64) {
    let s = ortho_px_to_meter * ROUND_BACKGROUND_SCALE_DOWN;
    (x / s, -y / s)
}

/// Inverse of [`local_to_pixel`].
pub fn pixel_to_local(u: f64, v: f64, ortho_px_to_meter: f64) -> (f64, f64) {
    let s = ortho_px_to_meter * ROUND_BACKGROUND_SCALE_DOWN;
    (u * s, -v * s)
}

/// rounD ships `NN_background.png` scaled down by this factor from the orthophoto.
pub const ROUND_BACKGROUND_SCALE_DOWN: f64 = 10.0;
