//! An editing session on one vehicle: its window, the code it encodes to, the sliders and
//! time shift; each edit decodes, places and checks the variant. `pita generate` runs one
//! edit; the app keeps a session per selected vehicle.

use web_time::Instant;

use crate::check::{self, Actor, CheckError, CheckOptions, EgoTrajectory, Verdict};
use crate::dataset::windows::{track_windows, Window, WindowConfig};
use crate::dataset::Recording;
use crate::latent::{self, LatentSpace, Sliders};
use crate::model::infer::{InferError, Model, Reconstruction};
use crate::projection::{Output, OutputKind};
use crate::scenario::{self, Provenance, Scenario, ScenarioError};

/// Why an edit failed.
#[derive(Debug, thiserror::Error)]
pub enum EditError {
    #[error("model {0} has no latent PCA (latent.json): run `pita latent --model {0} --data DIR`")]
    NoLatentSpace(String),
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error(transparent)]
    Infer(#[from] InferError),
    #[error(transparent)]
    Check(#[from] CheckError),
}

/// One decoded, placed (projected unless raw) and checked variant.
#[derive(Debug, Clone)]
pub struct Generated {
    pub reconstruction: Reconstruction,
    /// The one series that is shown, checked and exported.
    pub ego: EgoTrajectory,
    pub verdict: Verdict,
    /// Time to decode, to project (0 for raw output) and to check (ms).
    pub decode_ms: f64,
    pub project_ms: f64,
    pub check_ms: f64,
}

/// The state of editing one track.
#[derive(Debug, Clone, PartialEq)]
pub struct Edit {
    pub recording_id: u32,
    pub track_id: u32,
    /// The track's window the model encodes (normalised, with its start pose).
    pub window: Window,
    /// The window's own code.
    pub encoded: Vec<f32>,
    pub sliders: Sliders,
    /// Frames the variant is moved by.
    pub time_shift: i64,
    /// How the sliders' base came about (`encoded`, `sample`, `interpolate`).
    pub method: String,
    pub seed: Option<u64>,
}

impl Edit {
    /// Starts editing `track_id` of `recording`: its window at `start` (absolute frame) or
    /// centred, encoded by `model`, with `k` sliders.
    pub fn new(
        model: &Model,
        model_name: &str,
        recording: &Recording,
        track_id: u32,
        start: Option<u32>,
        k: usize,
    ) -> Result<Edit, EditError> {
        let space = space(model, model_name)?;
        let t = model.config().t;
        let window = window(recording, track_id, start, t)?;
        let encoded = model.encode(&window)?;
        Ok(Edit {
            recording_id: recording.meta.recording_id,
            track_id,
            sliders: Sliders::new(space, encoded.clone(), k),
            encoded,
            window,
            time_shift: 0,
            method: "encoded".into(),
            seed: None,
        })
    }

    /// Replaces the sliders' base by a draw from the fitted Gaussian.
    pub fn sample(&mut self, space: &LatentSpace, seed: u64) {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let z = space.sample(&mut rng);
        self.sliders = Sliders::new(space, z, self.sliders.values.len());
        self.method = "sample".into();
        self.seed = Some(seed);
    }

    /// Replaces the sliders' base by the code a fraction `t` of the way from this track's
    /// code to `other`'s (another window's code).
    pub fn interpolate(&mut self, space: &LatentSpace, other: &[f32], t: f64) {
        let z = latent::interpolate(&self.encoded, other, t);
        self.sliders = Sliders::new(space, z, self.sliders.values.len());
        self.method = format!("interpolate t={t}");
    }

    /// The code the edit stands for.
    pub fn latent(&self, space: &LatentSpace) -> Vec<f32> {
        self.sliders.latent(space)
    }

    /// Decodes, places, projects (unless `output` is raw) and checks the variant against
    /// `others` (the recording's actors).
    pub fn generate(
        &self,
        model: &Model,
        space: &LatentSpace,
        recording: &Recording,
        others: &[Actor],
        opts: &CheckOptions,
        output: &Output,
    ) -> Result<Generated, EditError> {
        let t0 = Instant::now();
        let reconstruction = model.decode(&self.latent(space))?;
        let decode_ms = t0.elapsed().as_secs_f64() * 1e3;
        let t1 = Instant::now();
        let track = recording
            .track(self.track_id)
            .ok_or(ScenarioError::NoTrack {
                recording_id: self.recording_id,
                track_id: self.track_id,
            })?;
        let ego = scenario::place_as(
            &self.window,
            &reconstruction,
            track,
            self.time_shift,
            recording.num_frames(),
            output,
        )?;
        let project_ms = t1.elapsed().as_secs_f64() * 1e3;
        let t2 = Instant::now();
        let verdict = check::check(&ego, others, opts)?;
        Ok(Generated {
            reconstruction,
            ego,
            verdict,
            decode_ms,
            project_ms,
            check_ms: t2.elapsed().as_secs_f64() * 1e3,
        })
    }

    /// The scenario of a generated variant.
    pub fn scenario(
        &self,
        model: &Model,
        model_name: &str,
        space: &LatentSpace,
        recording: &Recording,
        g: &Generated,
    ) -> Scenario {
        Scenario::build(
            recording,
            &g.ego,
            self.time_shift,
            g.verdict.clone(),
            Provenance {
                tool: format!("pita {}", env!("CARGO_PKG_VERSION")),
                model: model_name.to_string(),
                variant: model.config().variant.as_str().to_string(),
                latent: self.latent(space),
                sliders: Some(self.sliders.clone()),
                seed: self.seed,
                method: self.method.clone(),
                output: if g.ego.projection.is_some() {
                    OutputKind::Projected
                } else {
                    OutputKind::Raw
                },
                projection: g.ego.projection,
            },
        )
    }
}

/// The model's PCA, or why there is none.
pub fn space<'m>(model: &'m Model, model_name: &str) -> Result<&'m LatentSpace, EditError> {
    model
        .latent
        .as_ref()
        .ok_or_else(|| EditError::NoLatentSpace(model_name.to_string()))
}

/// The `t`-frame window of `track_id` starting at absolute frame `start` (centred when
/// None), normalised as the models see it.
pub fn window(
    recording: &Recording,
    track_id: u32,
    start: Option<u32>,
    t: usize,
) -> Result<Window, ScenarioError> {
    let track = recording.track(track_id).ok_or(ScenarioError::NoTrack {
        recording_id: recording.meta.recording_id,
        track_id,
    })?;
    if !track.meta.class.is_vehicle() {
        return Err(ScenarioError::NotVehicle {
            track_id,
            class: track.meta.class,
        });
    }
    let i0 = scenario::window_start(track, t, start)?;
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
