//! The one trajectory: what a model decodes ([`Reconstruction`], window frame) and the
//! series a generated or recorded ego is in the scene ([`EgoTrajectory`]), which the app
//! shows, the check judges and every exporter writes; its KBM [`projection`] and its
//! placement in a recording ([`place()`]). Below `model` and `check`, so that neither knows the other.

pub mod place;
pub mod projection;

use crate::dataset::windows::Window;
use crate::dataset::{Class, Track};
use crate::geometry::P2;
use crate::kbm::{invert_positions, Control, State, DT};
use projection::{ProjectionError, ProjectionReport, ProjectionSettings};

pub use place::{place, place_as, PlaceError};

/// A decoded trajectory in the window frame (origin at the start, heading +x), SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct Reconstruction {
    pub xy: Vec<[f64; 2]>,
    pub states: Vec<State>,
    pub controls: Vec<Control>,
}

/// The trajectory under check, and the one that is shown and exported: positions per
/// frame, with KBM states and controls when it carries them (a model's output, or its
/// projection), replacing `replaces` (a recorded track) if set. The check judges exactly
/// this series: its positions for the kinematics, its states against its positions for the
/// consistency.
#[derive(Debug, Clone, PartialEq)]
pub struct EgoTrajectory {
    pub track_id: u32,
    pub class: Class,
    pub length: f64,
    pub width: f64,
    pub first_frame: u32,
    pub xy: Vec<P2>,
    /// Heading per frame (rad); from the direction of motion when None.
    pub heading: Option<Vec<f64>>,
    pub states_controls: Option<(Vec<State>, Vec<Control>)>,
    /// The recorded track this trajectory stands in for (left out of the others).
    pub replaces: Option<u32>,
    /// For a projected series: the decoder's own positions it was fitted to (drawn for
    /// comparison; never written or judged).
    pub raw_xy: Option<Vec<P2>>,
    /// For a projected series: how far the projection moved the decoded positions.
    pub projection: Option<ProjectionReport>,
}

impl EgoTrajectory {
    /// A recorded track as the ego (it replaces itself).
    pub fn from_track(t: &Track) -> EgoTrajectory {
        let f = &t.frames;
        EgoTrajectory {
            track_id: t.meta.track_id,
            class: t.meta.class,
            length: t.meta.length,
            width: t.meta.width,
            first_frame: t.meta.initial_frame,
            xy: (0..f.len()).map(|i| [f.x[i], f.y[i]]).collect(),
            heading: Some(f.heading.iter().map(|h| h.to_radians()).collect()),
            states_controls: None,
            replaces: Some(t.meta.track_id),
            raw_xy: None,
            projection: None,
        }
    }

    /// A model's reconstruction (or edit) of `window` as the ego, back in the scene frame,
    /// standing in for the window's track (`track` gives the box and class). PITA and the
    /// action model's states and controls are checked as given; `ae` gives them from
    /// finite differences, which [`crate::check::check`] recomputes the same way.
    pub fn from_reconstruction(window: &Window, rec: &Reconstruction, track: &Track) -> Self {
        EgoTrajectory {
            track_id: track.meta.track_id,
            length: track.meta.length,
            width: track.meta.width,
            replaces: Some(track.meta.track_id),
            ..EgoTrajectory::from_decode(window, rec, track.meta.class)
        }
    }

    /// A decode (window frame) placed in the scene at `window`'s start pose and frame, as
    /// a road user of `class` with that class's default body, standing in for no track
    /// (track id 0): what an evaluation checks when no recorded track is replaced.
    pub fn from_decode(window: &Window, rec: &Reconstruction, class: Class) -> Self {
        let pose = window.pose;
        let states: Vec<State> = rec
            .states
            .iter()
            .map(|s| {
                let p = pose.denormalize([s.x, s.y]);
                State {
                    x: p[0],
                    y: p[1],
                    theta: s.theta + pose.theta,
                    v: s.v,
                }
            })
            .collect();
        let (length, width) = crate::dataset::body::Body::of(class, 0.0, 0.0).extent();
        EgoTrajectory {
            track_id: 0,
            class,
            length,
            width,
            first_frame: window.start_frame,
            xy: rec.xy.iter().map(|p| pose.denormalize(*p)).collect(),
            heading: Some(states.iter().map(|s| s.theta).collect()),
            states_controls: Some((states, rec.controls.clone())),
            replaces: None,
            raw_xy: None,
            projection: None,
        }
    }

    /// This series replaced by its KBM projection (`projection::project` of its
    /// positions): an exact rollout whose positions, headings, states and controls agree.
    pub fn projected(&self, settings: &ProjectionSettings) -> Result<Self, ProjectionError> {
        let p = projection::project(&self.xy, self.first_frame, settings)?;
        Ok(EgoTrajectory {
            xy: p.states.iter().map(|s| [s.x, s.y]).collect(),
            heading: Some(p.states.iter().map(|s| s.theta).collect()),
            states_controls: Some((p.states, p.controls)),
            raw_xy: Some(self.xy.clone()),
            projection: Some(p.report),
            ..self.clone()
        })
    }

    /// Heading per frame (rad): the series' own, its states', or the direction of motion.
    pub fn headings(&self) -> Vec<f64> {
        match (&self.heading, &self.states_controls) {
            (Some(h), _) => h.clone(),
            (None, Some((s, _))) => s.iter().map(|s| s.theta).collect(),
            (None, None) => invert_positions(&self.xy, DT)
                .states
                .iter()
                .map(|s| s.theta)
                .collect(),
        }
    }
}
