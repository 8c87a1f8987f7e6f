//! A scenario: one generated ego trajectory placed in a recording, with the other road
//! users of its time window, its verdict and where it came from. This is what every
//! exporter writes and what `scenario.json` (format [`SCENARIO_FORMAT`], documented in
//! `docs/scenario-schema.md`) holds.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::check::{EgoTrajectory, Verdict};
use crate::dataset::{Class, Recording, Track};
use crate::fsutil::{self, WriteError};
use crate::kbm::{invert_positions, DT};
use crate::model::latent::Sliders;
use crate::trajectory::projection::{OutputKind, ProjectionReport};

/// Format tag (and schema version) of scenario JSON files this version writes.
pub const SCENARIO_FORMAT: &str = "pita-scenario/2";

/// Format tags this version reads (`/1`: before the projection; its ego is the decoder's
/// raw output).
pub const SCENARIO_FORMATS_READ: [&str; 2] = ["pita-scenario/1", SCENARIO_FORMAT];

/// Why a scenario could not be built, written or read.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error(transparent)]
    Window(#[from] crate::dataset::windows::WindowError),
    #[error(transparent)]
    Place(#[from] crate::trajectory::PlaceError),
    #[error(transparent)]
    Exists(#[from] fsutil::Exists),
    #[error(transparent)]
    Json(#[from] fsutil::JsonError),
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
    #[error(transparent)]
    Write(#[from] WriteError),
    #[error(transparent)]
    Round(#[from] crate::dataset::round::RoundError),
    #[error("{0}")]
    Map(#[from] crate::map::MapError),
}

/// Which recording a scenario is cut from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordingRef {
    pub recording_id: u32,
    pub location_id: u32,
    /// CommonRoad benchmark id of the location's map, when known.
    pub map: Option<String>,
    pub frame_rate: f64,
    /// Frames in the whole recording.
    pub num_frames: u32,
}

/// An inclusive range of absolute frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct FrameSpan {
    pub first: u32,
    pub last: u32,
}

impl FrameSpan {
    /// Number of frames.
    pub fn len(&self) -> usize {
        self.last.saturating_sub(self.first) as usize + 1
    }

    /// Never true: a span holds at least its first frame.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Seconds from the span's start to `frame`.
    pub fn time_of(&self, frame: u32) -> f64 {
        (frame as f64 - self.first as f64) * DT
    }
}

/// One step of the ego: KBM state (x, y, θ, v) and controls (κ, a), scene frame, SI units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EgoState {
    pub frame: u32,
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    pub v: f64,
    pub kappa: f64,
    pub a: f64,
}

/// The generated vehicle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ego {
    /// The recorded track it replaces.
    pub track_id: u32,
    pub class: Class,
    pub length: f64,
    pub width: f64,
    /// Frames of the source window in the recording (before the time shift).
    pub source: FrameSpan,
    /// Frames the generated trajectory is moved by (positive: later).
    pub time_shift: i64,
    pub states: Vec<EgoState>,
}

/// One step of another road user, scene frame, SI units (θ in rad).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub frame: u32,
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    pub v: f64,
}

/// Another road user as recorded, within the scenario's window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoadUser {
    pub track_id: u32,
    pub class: Class,
    pub length: f64,
    pub width: f64,
    pub states: Vec<Pose>,
}

/// Where the ego came from: enough to regenerate it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// `pita` version that wrote the file.
    pub tool: String,
    /// Model name (its folder) and variant.
    pub model: String,
    pub variant: String,
    /// The decoded latent code.
    pub latent: Vec<f32>,
    /// Slider state when the code came from sliders.
    pub sliders: Option<Sliders>,
    /// Random seed, when the code or the search was random.
    pub seed: Option<u64>,
    /// How it was made, e.g. `generate`, `mine collision`.
    pub method: String,
    /// Whether the ego is the KBM projection of the decode or the decoder's raw output.
    #[serde(default = "OutputKind::legacy")]
    pub output: OutputKind,
    /// How far the projection moved the decoded positions (projected egos).
    #[serde(default)]
    pub projection: Option<ProjectionReport>,
    /// What the edit was solved for and how the written ego meets it (absent when the
    /// edit had no goals).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub intent: Option<Intent>,
}

/// An edit by intent in a scenario's provenance: its goals as the written ego meets them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Intent {
    /// Each goal (attribute value, position at a frame, pin) with its achieved value and
    /// residual on the written positions.
    pub goals: Vec<crate::goal::Achieved>,
    /// The code's move from the encoded vehicle along every stored PCA component (σ).
    pub delta: Vec<f64>,
    /// The solve was free to leave the road to meet the goals (the designer's "may leave
    /// the road", `pita generate --may-leave-road`); absent: it kept the road.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub may_leave_road: bool,
}

impl Provenance {
    /// Where `ego` came from: decoded by model `model` (its folder name) of `variant` from
    /// `latent` (set by `sliders`, drawn with `seed`), made by `method`; projected or raw
    /// as `ego` is.
    pub fn new(
        model: &str,
        variant: &str,
        latent: Vec<f32>,
        sliders: Option<Sliders>,
        seed: Option<u64>,
        method: String,
        ego: &EgoTrajectory,
    ) -> Provenance {
        Provenance {
            tool: format!("pita {}", env!("CARGO_PKG_VERSION")),
            model: model.to_string(),
            variant: variant.to_string(),
            latent,
            sliders,
            seed,
            method,
            output: if ego.projection.is_some() {
                OutputKind::Projected
            } else {
                OutputKind::Raw
            },
            projection: ego.projection,
            intent: None,
        }
    }

    /// This provenance with the edit's goals as achieved (kept absent when there are none),
    /// solved free to leave the road or not.
    pub fn with_intent(
        mut self,
        achieved: &[crate::goal::Achieved],
        delta: Vec<f64>,
        may_leave_road: bool,
    ) -> Self {
        if !achieved.is_empty() {
            self.intent = Some(Intent {
                goals: achieved.to_vec(),
                delta,
                may_leave_road,
            });
        }
        self
    }
}

/// A generated scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scenario {
    pub format: String,
    pub recording: RecordingRef,
    /// The ego's frames: the scenario's time window.
    pub window: FrameSpan,
    pub ego: Ego,
    /// Every other road user present in the window (vehicles and VRUs), clipped to it.
    pub others: Vec<RoadUser>,
    pub verdict: Verdict,
    pub provenance: Provenance,
}

impl Scenario {
    /// The scenario of `ego` (placed in `recording`) with its verdict and provenance.
    pub fn build(
        recording: &Recording,
        ego: &EgoTrajectory,
        time_shift: i64,
        verdict: Verdict,
        provenance: Provenance,
    ) -> Scenario {
        let n = ego.xy.len() as u32;
        let window = FrameSpan {
            first: ego.first_frame,
            last: ego.first_frame + n.saturating_sub(1),
        };
        let (states, controls) = match &ego.states_controls {
            Some((s, c)) => (s.clone(), c.clone()),
            None => {
                let sc = invert_positions(&ego.xy, DT);
                (sc.states, sc.controls)
            }
        };
        let heading = ego.heading.as_ref();
        let states = ego
            .xy
            .iter()
            .enumerate()
            .map(|(i, p)| EgoState {
                frame: window.first + i as u32,
                x: p[0],
                y: p[1],
                theta: heading.map_or(states[i].theta, |h| h[i]),
                v: states[i].v,
                kappa: controls[i].kappa,
                a: controls[i].a,
            })
            .collect();
        let source_first = (ego.first_frame as i64 - time_shift) as u32;
        let others = recording
            .tracks
            .iter()
            .filter(|t| Some(t.meta.track_id) != ego.replaces && t.meta.track_id != ego.track_id)
            .filter_map(|t| clip(t, window))
            .collect();
        Scenario {
            format: SCENARIO_FORMAT.to_string(),
            recording: RecordingRef {
                recording_id: recording.meta.recording_id,
                location_id: recording.meta.location_id,
                map: crate::map::site(recording.meta.location_id).map(|s| s.map_name.to_string()),
                frame_rate: recording.meta.frame_rate,
                num_frames: recording.num_frames(),
            },
            window,
            ego: Ego {
                track_id: ego.track_id,
                class: ego.class,
                length: ego.length,
                width: ego.width,
                source: FrameSpan {
                    first: source_first,
                    last: source_first + n.saturating_sub(1),
                },
                time_shift,
                states,
            },
            others,
            verdict,
            provenance,
        }
    }

    /// Writes the scenario as pretty JSON (atomically).
    pub fn write_json(&self, path: &Path) -> Result<(), ScenarioError> {
        fsutil::write_bytes_atomic(path, &self.to_json())?;
        Ok(())
    }

    /// The scenario as pretty-printed JSON.
    pub fn to_json(&self) -> Vec<u8> {
        serde_json::to_vec_pretty(self).expect("scenario serialises")
    }

    /// Reads a scenario JSON file, checking its format tag and shape.
    pub fn read_json(path: &Path) -> Result<Scenario, ScenarioError> {
        let text = std::fs::read(path).map_err(|source| fsutil::JsonError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Scenario::from_json(&text, path)
    }

    /// Parses scenario JSON bytes (`path` names them in errors), checking the format tag and
    /// shape as [`Scenario::read_json`] does.
    pub fn from_json(text: &[u8], path: &Path) -> Result<Scenario, ScenarioError> {
        let s: Scenario = fsutil::parse_json(text, path)?;
        let bad = |message: String| ScenarioError::Invalid {
            path: path.to_path_buf(),
            message,
        };
        if !SCENARIO_FORMATS_READ.contains(&s.format.as_str()) {
            return Err(bad(format!(
                "format {:?}, this version reads {}",
                s.format,
                SCENARIO_FORMATS_READ.map(|f| format!("{f:?}")).join(", ")
            )));
        }
        if s.window.last < s.window.first || s.ego.states.len() != s.window.len() {
            return Err(bad(format!(
                "ego has {} states for the window {}..={}",
                s.ego.states.len(),
                s.window.first,
                s.window.last
            )));
        }
        let ego_frames_ok = s.ego.states.iter().enumerate().all(|(i, st)| {
            u32::try_from(i)
                .ok()
                .and_then(|i| s.window.first.checked_add(i))
                == Some(st.frame)
        });
        if !ego_frames_ok {
            return Err(bad(
                "ego frames are not consecutive from the window's first".into(),
            ));
        }
        // Every other road user's poses lie in the window, in increasing frames (the
        // exporters count time steps from the window's first frame).
        for o in &s.others {
            let inside = o
                .states
                .iter()
                .all(|p| (s.window.first..=s.window.last).contains(&p.frame));
            let increasing = o.states.windows(2).all(|w| w[0].frame < w[1].frame);
            if !inside || !increasing {
                return Err(bad(format!(
                    "road user {} has poses outside the window {}..={} or out of order",
                    o.track_id, s.window.first, s.window.last
                )));
            }
        }
        Ok(s)
    }

    /// The ego exactly as written: positions, headings, speeds and controls per frame
    /// and the projection report, standing in for the track it replaces — what the check
    /// judged and every exporter writes.
    pub fn ego_trajectory(&self) -> EgoTrajectory {
        let e = &self.ego;
        let states: Vec<crate::kbm::State> = e
            .states
            .iter()
            .map(|s| crate::kbm::State {
                x: s.x,
                y: s.y,
                theta: s.theta,
                v: s.v,
            })
            .collect();
        let controls = e
            .states
            .iter()
            .map(|s| crate::kbm::Control {
                kappa: s.kappa,
                a: s.a,
            })
            .collect();
        EgoTrajectory {
            track_id: e.track_id,
            class: e.class,
            length: e.length,
            width: e.width,
            first_frame: self.window.first,
            xy: e.states.iter().map(|s| [s.x, s.y]).collect(),
            heading: Some(e.states.iter().map(|s| s.theta).collect()),
            states_controls: Some((states, controls)),
            replaces: Some(e.track_id),
            raw_xy: None,
            projection: self.provenance.projection,
        }
    }

    /// This scenario checked again against `recording`, the one it was cut from (`path`
    /// names the scenario in errors), and rebuilt from it: the same ego and provenance,
    /// the recording's road users in the window, and a verdict about exactly that ego
    /// under `opts`. Refuses a recording whose id, location or length differ, and an ego
    /// outside the recording's frames.
    pub fn rechecked(
        &self,
        recording: &Recording,
        opts: &crate::check::CheckOptions,
        path: &Path,
    ) -> Result<Scenario, ScenarioError> {
        let (want, m) = (&self.recording, &recording.meta);
        let found = (m.recording_id, m.location_id, recording.num_frames());
        if (want.recording_id, want.location_id, want.num_frames) != found {
            return Err(ScenarioError::Invalid {
                path: path.to_path_buf(),
                message: format!(
                    "cut from recording {:02} (location {}, {} frames); the recording given \
                     is {:02} (location {}, {} frames)",
                    want.recording_id, want.location_id, want.num_frames, found.0, found.1, found.2
                ),
            });
        }
        if self.window.last >= found.2 {
            return Err(ScenarioError::Invalid {
                path: path.to_path_buf(),
                message: format!(
                    "the ego's frames {}..={} run past the recording's {} frames",
                    self.window.first, self.window.last, found.2
                ),
            });
        }
        let ego = self.ego_trajectory();
        let others = crate::check::others(recording, ego.replaces);
        let verdict =
            crate::check::check(&ego, &others, opts).map_err(|e| ScenarioError::Invalid {
                path: path.to_path_buf(),
                message: format!("checking its ego: {e}"),
            })?;
        Ok(Scenario::build(
            recording,
            &ego,
            self.ego.time_shift,
            verdict,
            self.provenance.clone(),
        ))
    }

    /// The scenario's duration (s).
    pub fn duration(&self) -> f64 {
        self.window.len() as f64 * DT
    }
}

/// `t`'s poses within `window`, if it is present there.
fn clip(t: &Track, window: FrameSpan) -> Option<RoadUser> {
    let f = &t.frames;
    let states: Vec<Pose> = (0..f.len())
        .filter(|&i| f.frame[i] >= window.first && f.frame[i] <= window.last)
        .map(|i| Pose {
            frame: f.frame[i],
            x: f.x[i],
            y: f.y[i],
            theta: f.heading[i].to_radians(),
            v: f.x_velocity[i].hypot(f.y_velocity[i]),
        })
        .collect();
    (!states.is_empty()).then_some(RoadUser {
        track_id: t.meta.track_id,
        class: t.meta.class,
        length: t.meta.length,
        width: t.meta.width,
        states,
    })
}

/// The overwrite guard moved to [`crate::fsutil`]; the old path keeps working.
pub use crate::fsutil::guard_overwrite;
