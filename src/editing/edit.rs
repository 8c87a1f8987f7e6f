//! An editing session on one vehicle: its window, the code it encodes to, the sliders and
//! time shift; each edit decodes, places and checks the variant. `pita generate` runs one
//! edit; the app keeps a session per selected vehicle.

use web_time::Instant;

use crate::attributes::{Attribute, Roundabout};
use crate::check::limits::Limits;
use crate::check::{self, Actor, CheckError, CheckOptions, EgoTrajectory, Verdict};
use crate::dataset::windows::{select_window, Window, WindowError};
use crate::dataset::Recording;
use crate::goal::{self, Achieved, Goal, GoalError, Solution};
use crate::model::infer::{InferError, Model};
use crate::model::latent::{self, LatentSpace, Sliders};
use crate::scenario::{Provenance, Scenario};
use crate::trajectory::projection::Output;
use crate::trajectory::Reconstruction;
use crate::trajectory::{place_as, PlaceError};

/// Why an edit failed.
#[derive(Debug, thiserror::Error)]
pub enum EditError {
    #[error("model {0} has no latent PCA (latent.json): run `pita latent --model {0} --data DIR`")]
    NoLatentSpace(String),
    #[error(transparent)]
    Window(#[from] WindowError),
    #[error(transparent)]
    Place(#[from] PlaceError),
    #[error(transparent)]
    Infer(#[from] InferError),
    #[error(transparent)]
    Check(#[from] CheckError),
    #[error(transparent)]
    Goal(#[from] GoalError),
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
    /// The edit's goals as the written series meets them ([`Edit::measure_goals`]; empty
    /// when it has none).
    pub achieved: Vec<Achieved>,
}

/// How an edit's slider base came about. Written (provenance, session) as today's strings:
/// `encoded`, `sample`, `interpolate t=0.5`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// The window's own code.
    Encoded,
    /// A draw of the latent distribution (its seed in [`Edit::seed`]).
    Sample,
    /// A fraction of the way to another window's code.
    Interpolate(f64),
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Method::Encoded => f.write_str("encoded"),
            Method::Sample => f.write_str("sample"),
            Method::Interpolate(t) => write!(f, "interpolate t={t}"),
        }
    }
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Method, String> {
        match s {
            "encoded" => Ok(Method::Encoded),
            "sample" => Ok(Method::Sample),
            _ => s
                .strip_prefix("interpolate t=")
                .and_then(|t| t.parse().ok())
                .map(Method::Interpolate)
                .ok_or_else(|| {
                    format!("edit method {s:?}: expected encoded, sample or interpolate t=T")
                }),
        }
    }
}

impl serde::Serialize for Method {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for Method {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Method, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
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
    /// How the sliders' base came about.
    pub method: Method,
    pub seed: Option<u64>,
    /// The goal solver's move along the stored components beyond the sliders' (σ; empty
    /// when it has not moved them): the code is the base moved by the sliders, then this.
    pub extra: Vec<f64>,
    /// What the variant was last solved for (attribute commands, pins, drags).
    pub goals: Vec<Goal>,
    /// That solve was free to leave the road (its settings had no road term).
    pub may_leave_road: bool,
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
        let window = select_window(recording, track_id, start, t)?;
        let encoded = model.encode(&window)?;
        Ok(Edit {
            recording_id: recording.meta.recording_id,
            track_id,
            sliders: Sliders::new(space, encoded.clone(), k),
            encoded,
            window,
            time_shift: 0,
            method: Method::Encoded,
            seed: None,
            extra: Vec::new(),
            goals: Vec::new(),
            may_leave_road: false,
        })
    }

    /// Replaces the sliders' base by a draw from the fitted Gaussian.
    pub fn sample(&mut self, space: &LatentSpace, seed: u64) {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let z = space.sample(&mut rng);
        self.sliders = Sliders::new(space, z, self.sliders.values.len());
        self.method = Method::Sample;
        self.seed = Some(seed);
        self.clear_intent();
    }

    /// Forgets the goal solver's move and goals (the sliders' base changed).
    pub fn clear_intent(&mut self) {
        self.extra.clear();
        self.goals.clear();
        self.may_leave_road = false;
    }

    /// Replaces the sliders' base by the code a fraction `t` of the way from this track's
    /// code to `other`'s (another window's code).
    pub fn interpolate(&mut self, space: &LatentSpace, other: &[f32], t: f64) {
        let z = latent::interpolate(&self.encoded, other, t);
        self.sliders = Sliders::new(space, z, self.sliders.values.len());
        self.method = Method::Interpolate(t);
        self.clear_intent();
    }

    /// The code the edit stands for.
    pub fn latent(&self, space: &LatentSpace) -> Vec<f32> {
        if self.extra.is_empty() {
            return self.sliders.latent(space);
        }
        space.shift(&self.sliders.base, &self.delta(space))
    }

    /// The move from the base along every stored component (σ): the sliders', then the
    /// goal solver's beyond them.
    pub fn delta(&self, space: &LatentSpace) -> Vec<f64> {
        let mut d = self.sliders.delta();
        d.resize(space.k().max(d.len()), 0.0);
        let k = self.sliders.values.len();
        for (i, e) in self.extra.iter().enumerate() {
            if let Some(v) = d.get_mut(k + i) {
                *v += e;
            }
        }
        d
    }

    /// Sets the move from the base along every stored component: the sliders take the
    /// first ones, [`Edit::extra`] the rest.
    pub fn set_delta(&mut self, delta: &[f64]) {
        let k = self.sliders.values.len();
        for (i, v) in self.sliders.values.iter_mut().enumerate() {
            *v = self.sliders.start[i] + delta.get(i).copied().unwrap_or(0.0);
        }
        self.extra = delta.iter().skip(k).copied().collect();
        if self.extra.iter().all(|v| *v == 0.0) {
            self.extra.clear();
        }
    }

    /// Recording frame of the variant's first sample.
    pub fn first_frame(&self) -> i64 {
        self.window.start_frame as i64 + self.time_shift
    }

    /// The goal solver's problem for this edit on `road`; commands beyond what the
    /// window's class can do under `limits` (the check's, so a user's `--limits` file
    /// too) are refused.
    pub fn goal_context<'a>(
        &'a self,
        model: &'a Model,
        space: &'a LatentSpace,
        road: &'a Roundabout,
        limits: &Limits,
    ) -> goal::Context<'a> {
        goal::Context {
            model,
            space,
            directions: model.directions.as_ref(),
            road,
            pose: self.window.pose,
            first_frame: self.first_frame(),
            base: &self.sliders.base,
            limits: limits.profile(self.window.class).copied(),
        }
    }

    /// Solves for `goals` from where the edit is now (keeping what its decode has outside
    /// the edited span), moves the edit there and remembers the goals. The caller
    /// generates, projects and checks the variant as for any edit (with the same
    /// `limits`).
    pub fn solve(
        &mut self,
        model: &Model,
        space: &LatentSpace,
        road: &Roundabout,
        limits: &Limits,
        goals: &[Goal],
        settings: goal::Settings,
    ) -> Result<Solution, EditError> {
        let delta = self.delta(space);
        let ctx = self.goal_context(model, space, road, limits);
        let reference = ctx.decode(std::slice::from_ref(&delta))?.remove(0);
        let sol = goal::solve(&ctx, goals, &delta, &reference, settings)?;
        self.set_delta(&sol.delta);
        self.goals = goals.to_vec();
        self.may_leave_road = settings.road_tolerance <= 0.0;
        Ok(sol)
    }

    /// Measures the edit's goals on the series `g` writes (its projected positions) into
    /// `g.achieved`.
    pub fn measure_goals(&self, model: &Model, road: &Roundabout, g: &mut Generated) {
        let sigma = |a: Attribute| {
            crate::model::directions::Directions::sigma_of(model.directions.as_ref(), a)
        };
        g.achieved = goal::achieved(
            &self.goals,
            &g.ego.xy,
            g.ego.first_frame as i64,
            road,
            &sigma,
        );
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
        let track = recording.track(self.track_id).ok_or(WindowError::NoTrack {
            recording_id: self.recording_id,
            track_id: self.track_id,
        })?;
        let ego = place_as(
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
            achieved: Vec::new(),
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
            Provenance::new(
                model_name,
                model.config().variant.as_str(),
                self.latent(space),
                Some(self.sliders.clone()),
                self.seed,
                self.method.to_string(),
                &g.ego,
            )
            .with_intent(&g.achieved, self.delta(space), self.may_leave_road),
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

/// The window an edit starts from (moved to [`crate::dataset::windows`]).
pub use crate::dataset::windows::select_window as window;

#[cfg(test)]
mod tests {
    use super::Method;

    #[test]
    fn methods_write_and_read_as_before() {
        for (m, s) in [
            (Method::Encoded, "encoded"),
            (Method::Sample, "sample"),
            (Method::Interpolate(0.25), "interpolate t=0.25"),
        ] {
            assert_eq!(m.to_string(), s);
            assert_eq!(s.parse::<Method>(), Ok(m));
            assert_eq!(serde_json::to_string(&m).unwrap(), format!("\"{s}\""));
        }
        assert!("guess".parse::<Method>().is_err());
    }
}
