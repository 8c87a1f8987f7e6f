//! The pair search: for one ego and one chosen other road user (vehicle, cyclist or
//! pedestrian), the variants — a code and a time shift — whose check meets a target
//! against that one: a collision (optionally on the ego's front, side or rear), a near
//! miss at a distance, a time to collision or a post-encroachment time.
//!
//! Cheap moves first, each stage in steps a caller can time-slice or cancel between:
//! 1. **shift**: the variant as it is, moved in time;
//! 2. **speed**: along the model's `speed` attribute direction, every code moved in time;
//! 3. **drag**: the goal solver drags the ego's closest approach onto the other (the spot
//!    the target needs), keeping the rest of the path;
//! 4. **full**: CMA-ES over every stored coordinate from the best so far, restarted
//!    wider when it stalls.
//!
//! Every code is decoded, placed and projected once; the time shifts are then scanned
//! with the pair's own criticality (a lower bound from the centres first), and the best
//! shifts are checked in full against every road user. Near-miss, TTC and PET targets are
//! refined by a secant search along the speed direction at a fixed shift. The guards are
//! mining's: not infeasible, on the drivable area (no more off than the unedited
//! reconstruction), projection displacement ≤ [`mine::MAX_DISPLACEMENT`]. A hit that also
//! touches a third road user is kept (unless refused), named and ranked after every clean
//! one, and the search goes on for a clean one. A hit is decoded, placed and checked again
//! exactly as an edit is (`Edit::generate`'s path: single decode, the caller's output), and
//! only kept if that check meets the target: the listed verdict is the exported one.
//!
//! Candidates are distinct when their events (first contact, or the frame of the closest
//! approach, TTC or PET) are ≥ [`SearchOptions::distinct`] apart, or their contact zones
//! differ; they are ranked clean first, then by how small the edit is
//! ([`Candidate::rank_key`]).
//! Deterministic for a seed and a number of steps.

use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use web_time::Instant;

use crate::attributes::{Attribute, Roundabout};
use crate::check::criticality::{self, PairCriticality};
use crate::check::kinematics::Tier;
use crate::check::{self, Actor, CheckOptions, EgoTrajectory, Verdict};
use crate::dataset::windows::Window;
use crate::dataset::Recording;
use crate::geometry::P2;
use crate::goal::{self, Goal};
use crate::kbm::DT;
use crate::mine::{self, cmaes::Cmaes, Found};
use crate::model::infer::{InferError, Model};
use crate::model::latent::Sliders;
use crate::render::DrivableMask;
use crate::trajectory::projection::Output;
use crate::trajectory::{place_as, Reconstruction};

/// Where on the ego's body a collision lands: the sector of the ego's box (front, side,
/// rear, split along its diagonals) that holds the other's centre at the first contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Zone {
    Front,
    Side,
    Rear,
}

impl Zone {
    /// Every zone, in the order the app lists them.
    pub const ALL: [Zone; 3] = [Zone::Front, Zone::Side, Zone::Rear];

    /// The zone of `other`'s centre seen from an ego at `ego` (x, y, heading) with box
    /// `length` × `width`.
    pub fn of(ego: [f64; 3], length: f64, width: f64, other: P2) -> Zone {
        let (s, c) = ego[2].sin_cos();
        let (dx, dy) = (other[0] - ego[0], other[1] - ego[1]);
        let along = (c * dx + s * dy) / (0.5 * length).max(1e-6);
        let across = (-s * dx + c * dy) / (0.5 * width).max(1e-6);
        if along.abs() <= across.abs() {
            Zone::Side
        } else if along > 0.0 {
            Zone::Front
        } else {
            Zone::Rear
        }
    }
}

impl std::fmt::Display for Zone {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Zone::Front => "front",
            Zone::Side => "side",
            Zone::Rear => "rear",
        })
    }
}

/// What a variant must do to the chosen other road user.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum PairTarget {
    /// A contact with it (on this zone of the ego, if given).
    Collision { zone: Option<Zone> },
    /// No contact, and a closest approach of `distance` m (within
    /// [`SearchOptions::distance_tolerance`]).
    NearMiss { distance: f64 },
    /// No contact, and a time to collision of `seconds` (within
    /// [`SearchOptions::time_tolerance`]).
    Ttc { seconds: f64 },
    /// No contact, and a post-encroachment time of `seconds` (within the time tolerance).
    Pet { seconds: f64 },
}

impl PairTarget {
    /// The asked value (m or s; none for a collision).
    pub fn value(&self) -> Option<f64> {
        match self {
            PairTarget::Collision { .. } => None,
            PairTarget::NearMiss { distance } => Some(*distance),
            PairTarget::Ttc { seconds } | PairTarget::Pet { seconds } => Some(*seconds),
        }
    }

    /// The mining target closest to this one (what a manifest records).
    pub fn mine_target(&self) -> mine::Target {
        match self {
            PairTarget::Collision { .. } => mine::Target::Collision,
            PairTarget::NearMiss { .. } => mine::Target::NearMiss,
            PairTarget::Ttc { seconds } => mine::Target::Ttc(*seconds),
            PairTarget::Pet { seconds } => mine::Target::Pet(*seconds),
        }
    }
}

impl std::str::FromStr for PairTarget {
    type Err = String;
    /// `collision`, `collision:front|side|rear`, `near-miss:METRES`, `ttc:SECONDS`,
    /// `pet:SECONDS`.
    fn from_str(s: &str) -> Result<PairTarget, String> {
        let q = s.trim().to_ascii_lowercase();
        let (kind, value) = match q.split_once(':') {
            Some((k, v)) => (k.to_string(), Some(v.trim().to_string())),
            None => (q.clone(), None),
        };
        let number = |what: &str| -> Result<f64, String> {
            let v = value
                .as_deref()
                .ok_or_else(|| format!("{s:?}: give the {what}, e.g. {kind}:1"))?;
            match v.parse::<f64>() {
                Ok(x) if x > 0.0 && x.is_finite() => Ok(x),
                _ => Err(format!("{s:?}: the {what} must be a positive number")),
            }
        };
        match kind.as_str() {
            "collision" => {
                let zone = match value.as_deref() {
                    None | Some("") | Some("any") => None,
                    Some("front") => Some(Zone::Front),
                    Some("side") => Some(Zone::Side),
                    Some("rear") => Some(Zone::Rear),
                    Some(z) => {
                        return Err(format!(
                            "{s:?}: unknown contact zone {z:?}; one of front, side, rear"
                        ))
                    }
                };
                Ok(PairTarget::Collision { zone })
            }
            "near-miss" | "nearmiss" | "near_miss" => Ok(PairTarget::NearMiss {
                distance: number("distance in metres")?,
            }),
            "ttc" => Ok(PairTarget::Ttc {
                seconds: number("time to collision in seconds")?,
            }),
            "pet" => Ok(PairTarget::Pet {
                seconds: number("post-encroachment time in seconds")?,
            }),
            _ => Err(format!(
                "unknown target {s:?}; one of collision[:front|side|rear], near-miss:METRES, \
                 ttc:SECONDS, pet:SECONDS"
            )),
        }
    }
}

impl std::fmt::Display for PairTarget {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PairTarget::Collision { zone: None } => f.write_str("collision"),
            PairTarget::Collision { zone: Some(z) } => write!(f, "collision:{z}"),
            PairTarget::NearMiss { distance } => write!(f, "near-miss:{distance}"),
            PairTarget::Ttc { seconds } => write!(f, "ttc:{seconds}"),
            PairTarget::Pet { seconds } => write!(f, "pet:{seconds}"),
        }
    }
}

/// Settings of a pair search.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchOptions {
    pub target: PairTarget,
    /// Stop after this many distinct candidates.
    pub candidates: usize,
    /// Stop after this much time spent in steps (s).
    pub seconds: f64,
    /// Stop after this many codes decoded (None: no bound): a budget that does not depend
    /// on the machine, for runs that must repeat exactly.
    pub max_codes: Option<usize>,
    pub seed: u64,
    /// The time shift stays within ±this (s) and inside the recording.
    pub max_shift: f64,
    /// Coordinates stay within ±this (σ) of the base code.
    pub range: f64,
    /// Codes per CMA-ES generation (and per step).
    pub population: usize,
    /// Near-miss targets are met within this (m) of the asked distance.
    pub distance_tolerance: f64,
    /// TTC and PET targets are met within this (s).
    pub time_tolerance: f64,
    /// Two candidates whose events are closer than this (s) on the same zone are one.
    pub distinct: f64,
    /// Contacts with road users other than the chosen one are allowed: such candidates
    /// count as any other.
    pub allow_others: bool,
    /// Candidates that also touch another road user are refused. Otherwise (and unless
    /// `allow_others`) they are kept, ranked after every clean candidate, named by whom
    /// they also touch ([`Candidate::also_touches`]), and do not count towards
    /// `candidates`: the search goes on looking for a clean one. (A pedestrian walking in a
    /// group cannot be hit alone.)
    pub refuse_others: bool,
    /// Reject variants whose centre leaves the drivable area more often than the unedited
    /// reconstruction's.
    pub stay_on_road: bool,
    /// Reject variants whose projection moves the decode by more than this RMSE (m).
    pub max_displacement: f64,
    /// How variants are written: projected onto the KBM (the editor's default) or raw.
    pub output: Output,
    pub check: CheckOptions,
}

impl Default for SearchOptions {
    fn default() -> Self {
        SearchOptions {
            target: PairTarget::Collision { zone: None },
            candidates: 5,
            seconds: 10.0,
            max_codes: None,
            seed: 1,
            max_shift: 3.0,
            range: 2.75,
            population: 14,
            distance_tolerance: 0.2,
            time_tolerance: 0.1,
            distinct: 0.5,
            allow_others: false,
            refuse_others: false,
            stay_on_road: true,
            max_displacement: mine::MAX_DISPLACEMENT,
            output: Output::default(),
            check: CheckOptions::default(),
        }
    }
}

/// Why a pair search cannot start or go on.
#[derive(Debug, thiserror::Error)]
pub enum SearchError {
    #[error("model {0} has no latent PCA (latent.json): run `pita latent` on it first")]
    NoLatentSpace(String),
    #[error("recording {recording_id} has no road user {track_id} to aim at")]
    NoOther { recording_id: u32, track_id: u32 },
    #[error("track {0} is the ego itself; aim at another road user")]
    SelfTarget(u32),
    #[error("recording {recording_id} has no track {track_id}")]
    NoEgo { recording_id: u32, track_id: u32 },
    #[error(
        "road user {other} and the ego's window (frames {first}..={last}, shifted by at most \
         ±{max_shift} s) never share a frame"
    )]
    NoOverlap {
        other: u32,
        first: u32,
        last: u32,
        max_shift: f64,
    },
    #[error(transparent)]
    Infer(#[from] InferError),
    #[error(transparent)]
    Goal(#[from] goal::GoalError),
}

/// What a search works on: the ego's window and code, the scene, the model, and whom to
/// aim at. Owned (shared pointers), so that a search can run on a worker thread while the
/// editor goes on.
#[derive(Clone)]
pub struct Problem {
    pub model: Arc<Model>,
    pub model_name: String,
    pub recording: Arc<Recording>,
    /// The recording's road users as the check sees them (the ego's own track is left out
    /// by the check, which knows whom the variant replaces).
    pub actors: Arc<Vec<Actor>>,
    pub drivable: Arc<DrivableMask>,
    pub road: Arc<Roundabout>,
    pub window: Window,
    /// The code the edit's coordinates are measured from (its sliders' base), the
    /// sliders' reset positions (σ, one per slider), and where the edit is now (σ along
    /// every stored component from the base).
    pub base: Vec<f32>,
    pub slider_start: Vec<f64>,
    pub start: Vec<f64>,
    /// The chosen other road user.
    pub other: u32,
}

/// Which stage found a candidate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    Shift,
    Speed,
    Drag,
    Full,
    Refine,
}

impl std::fmt::Display for Stage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Stage::Shift => "time shift",
            Stage::Speed => "speed",
            Stage::Drag => "drag",
            Stage::Full => "full code",
            Stage::Refine => "refine",
        })
    }
}

/// The pair's figures in a candidate's verdict.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PairFigures {
    /// Deepest overlap and relative speed at first contact with the other (m, m/s), when
    /// they touch.
    pub contact: Option<(f64, f64)>,
    pub zone: Option<Zone>,
    pub distance: f64,
    pub ttc: Option<f64>,
    pub pet: Option<f64>,
}

/// A variant that meets the target, checked as it is written.
#[derive(Debug, Clone)]
pub struct Candidate {
    /// Move from the base along every stored component (σ), and the time shift (frames).
    pub delta: Vec<f64>,
    pub time_shift: i64,
    /// The same move as an edit holds it: the sliders' values and the solver's move
    /// beyond them (empty when zero), so that loading it decodes the very same code.
    pub slider_values: Vec<f64>,
    pub extra: Vec<f64>,
    pub reconstruction: Reconstruction,
    /// The series shown, checked and exported.
    pub ego: EgoTrajectory,
    pub verdict: Verdict,
    pub figures: PairFigures,
    /// The recording frame of the event (first contact, or where the measure is taken).
    pub event_frame: u32,
    /// Road users other than the chosen one it touches (track ids; empty for a clean
    /// candidate): ranked after every clean candidate.
    pub also_touches: Vec<u32>,
    pub stage: Stage,
    /// Seconds spent in steps when it was found.
    pub found_after: f64,
}

impl Candidate {
    /// σ distance of the code from the base (the recorded code, or the editor's draw).
    pub fn sigma_distance(&self) -> f64 {
        norm(&self.delta)
    }

    /// One line of what it does to the other road user and how big the edit is (the app's
    /// list and `pita search` print it).
    pub fn summary(&self) -> String {
        let f = &self.figures;
        let opt = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.2} s"));
        let what = match f.contact {
            Some((depth, speed)) => format!(
                "collides{}: {depth:.2} m deep, {speed:.1} m/s",
                f.zone.map_or(String::new(), |z| format!(" ({z})"))
            ),
            None => format!("closest {:.2} m", f.distance),
        };
        let also = if self.also_touches.is_empty() {
            String::new()
        } else {
            let ids: Vec<String> = self.also_touches.iter().map(|i| format!("#{i}")).collect();
            format!(" · also touches {}", ids.join(", "))
        };
        format!(
            "{what}{also} · TTC {} · PET {} · edit {:.2} σ, {:+.2} s",
            opt(f.ttc),
            opt(f.pet),
            self.sigma_distance(),
            self.time_shift as f64 * DT
        )
    }

    /// How big the edit is: σ distance plus the time shift in seconds (1 s counts as 1 σ).
    pub fn edit_size(&self) -> f64 {
        self.sigma_distance() + (self.time_shift as f64 * DT).abs()
    }

    /// What the list is ranked by: how many road users besides the chosen one it touches
    /// (clean first), then the edit size.
    pub fn rank_key(&self) -> (usize, f64) {
        (self.also_touches.len(), self.edit_size())
    }
}

/// Where a search stands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    pub stage: Stage,
    /// Of the budget: the larger of time, codes and candidates used (0..=1).
    pub fraction: f64,
    /// Seconds spent in steps.
    pub seconds: f64,
    pub codes: usize,
    pub checks: usize,
    pub candidates: usize,
    pub done: bool,
}

/// One code decoded, placed at no shift and projected (or why not).
struct Placed {
    delta: Vec<f64>,
    ego: Option<EgoTrajectory>,
}

/// One full check of a code at a shift, judged against the target.
#[derive(Debug, Clone)]
struct Judged {
    delta: Vec<f64>,
    shift: i64,
    /// Lower is closer to the target (negative: met).
    score: f64,
    hit: bool,
    /// The measure secant refinement drives to the asked value (m or s).
    measure: Option<f64>,
    event_frame: u32,
    zone: Option<Zone>,
    /// It touches a road user other than the chosen one.
    third: bool,
    /// The target is met, but a road user other than the chosen one is touched too (kept
    /// unless `refuse_others`).
    hit_with_others: bool,
    /// How many road users other than the chosen one it touches.
    touches: usize,
}

/// A secant search along one direction at a fixed shift.
#[derive(Debug, Clone)]
struct Refinement {
    delta: Vec<f64>,
    shift: i64,
    /// Points (step along the direction, measure − asked value) seen so far.
    seen: Vec<(f64, f64)>,
    next: f64,
}

/// A goal-solver drag of the closest approach onto its target spot.
#[derive(Debug, Clone)]
struct Drag {
    delta: Vec<f64>,
    shift: i64,
    goal: Goal,
    reference: Vec<P2>,
    iterations: usize,
}

/// A pair search in progress: call [`PairSearch::step`] until [`Progress::done`].
pub struct PairSearch {
    problem: Problem,
    opts: SearchOptions,
    ego_track: u32,
    other_actor: Actor,
    /// Shift range (frames) inside the recording and the bound.
    shifts: (i64, i64),
    off_road: (usize, usize),
    speed_dir: Vec<f64>,
    stage: Stage,
    drags: Vec<Drag>,
    refinements: Vec<Refinement>,
    cma: Option<Cmaes>,
    cma_best: f64,
    cma_stall: usize,
    restarts: u64,
    /// The best judged evaluations not met (for drags, refinement and CMA's start).
    near: Vec<Judged>,
    /// A contact with the chosen one has come with a third road user's (no clean hit yet):
    /// the scan then checks more touching shifts.
    crowded: bool,
    candidates: Vec<Candidate>,
    seconds: f64,
    codes: usize,
    checks: usize,
    done: bool,
}

impl PairSearch {
    /// A search of `problem` for `opts.target`.
    pub fn new(problem: Problem, opts: SearchOptions) -> Result<PairSearch, SearchError> {
        let t0 = Instant::now();
        let model = problem.model.clone();
        let space = model
            .latent
            .as_ref()
            .ok_or_else(|| SearchError::NoLatentSpace(problem.model_name.clone()))?;
        let rec = &problem.recording;
        let ego_track = problem.window.track_id;
        if problem.other == ego_track {
            return Err(SearchError::SelfTarget(ego_track));
        }
        let other = rec.track(problem.other).ok_or(SearchError::NoOther {
            recording_id: rec.meta.recording_id,
            track_id: problem.other,
        })?;
        let other_actor = Actor::from_track(other);
        let t = problem.window.xy.len() as i64;
        let start = problem.window.start_frame as i64;
        let n = rec.num_frames() as i64;
        let bound = (opts.max_shift / DT).round() as i64;
        let shifts = ((-start).max(-bound), (n - start - t).min(bound));
        let (o0, o1) = other_actor.frame_range();
        let pet_only = matches!(opts.target, PairTarget::Pet { .. });
        if shifts.0 > shifts.1
            || (!pet_only && (start + shifts.1 + t - 1 < o0 as i64 || start + shifts.0 > o1 as i64))
        {
            return Err(SearchError::NoOverlap {
                other: problem.other,
                first: problem.window.start_frame,
                last: problem.window.start_frame + t as u32 - 1,
                max_shift: opts.max_shift,
            });
        }
        let k = space.k();
        let mut start_delta = problem.start.clone();
        start_delta.resize(k, 0.0);
        let problem = Problem {
            start: start_delta,
            ..problem
        };
        // The unedited reconstruction's frames off the road: as decoded and as output.
        let unedited = model.decode(&problem.base)?;
        let raw: Vec<P2> = unedited
            .xy
            .iter()
            .map(|p| problem.window.pose.denormalize(*p))
            .collect();
        let off_raw = problem.drivable.count_off(&raw);
        let off_out = match &opts.output {
            Output::Raw => off_raw,
            Output::Projected(s) => crate::trajectory::projection::project(&raw, 0, s)
                .map(|p| {
                    let xy: Vec<P2> = p.states.iter().map(|s| [s.x, s.y]).collect();
                    problem.drivable.count_off(&xy)
                })
                .unwrap_or(off_raw),
        };
        let speed_dir = model
            .directions
            .as_ref()
            .and_then(|d| d.get(Attribute::Speed))
            .map(|f| f.direction.clone())
            .filter(|d| d.len() == k)
            .unwrap_or_else(|| {
                let mut e = vec![0.0; k];
                e[0] = 1.0;
                e
            });
        Ok(PairSearch {
            ego_track,
            other_actor,
            shifts,
            off_road: (off_raw, off_out),
            speed_dir,
            stage: Stage::Shift,
            drags: Vec::new(),
            refinements: Vec::new(),
            cma: None,
            cma_best: f64::INFINITY,
            cma_stall: 0,
            restarts: 0,
            near: Vec::new(),
            crowded: false,
            candidates: Vec::new(),
            seconds: t0.elapsed().as_secs_f64(),
            codes: 1,
            checks: 0,
            done: false,
            problem,
            opts,
        })
    }

    /// The candidates found so far, smallest edit first.
    pub fn candidates(&self) -> &[Candidate] {
        &self.candidates
    }

    /// The search's problem and settings.
    pub fn problem(&self) -> &Problem {
        &self.problem
    }
    pub fn options(&self) -> &SearchOptions {
        &self.opts
    }

    /// Where the search stands.
    pub fn progress(&self) -> Progress {
        let f_time = self.seconds / self.opts.seconds.max(1e-9);
        let f_codes = self
            .opts
            .max_codes
            .map_or(0.0, |m| self.codes as f64 / m.max(1) as f64);
        let f_found = self.counted() as f64 / self.opts.candidates.max(1) as f64;
        Progress {
            stage: self.stage,
            fraction: if self.done {
                1.0
            } else {
                f_time.max(f_codes).max(f_found).min(1.0)
            },
            seconds: self.seconds,
            codes: self.codes,
            checks: self.checks,
            candidates: self.candidates.len(),
            done: self.done,
        }
    }

    /// Whether the budget is spent or enough candidates are found.
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// Runs one bounded piece of the search (one batch of codes, one solver iteration or
    /// one round of refinement; tens of milliseconds in a release build) and returns the
    /// candidates it added (indices into [`PairSearch::candidates`] after re-ranking are
    /// not stable: compare by value).
    pub fn step(&mut self) -> Result<Vec<Candidate>, SearchError> {
        if self.done {
            return Ok(Vec::new());
        }
        let t0 = Instant::now();
        let mut added = Vec::new();
        if !self.refinements.is_empty() {
            self.refine_round(&mut added)?;
        } else {
            match self.stage {
                Stage::Shift => {
                    let codes = vec![self.problem.start.clone()];
                    self.evaluate(codes, Stage::Shift, &mut added)?;
                    self.stage = Stage::Speed;
                }
                Stage::Speed => {
                    let codes: Vec<Vec<f64>> = [-2.0, -1.5, -1.0, -0.5, 0.5, 1.0, 1.5, 2.0]
                        .iter()
                        .map(|h| self.along(&self.problem.start, &self.speed_dir.clone(), *h))
                        .collect();
                    self.evaluate(codes, Stage::Speed, &mut added)?;
                    self.start_drags();
                    self.stage = Stage::Drag;
                }
                Stage::Drag => {
                    if self.drags.is_empty() {
                        self.stage = Stage::Full;
                    } else {
                        self.drag_round(&mut added)?;
                    }
                }
                Stage::Full | Stage::Refine => self.cma_round(&mut added)?,
            }
        }
        self.seconds += t0.elapsed().as_secs_f64();
        if self.counted() >= self.opts.candidates
            || self.seconds >= self.opts.seconds
            || self.opts.max_codes.is_some_and(|m| self.codes >= m)
        {
            self.done = true;
        }
        Ok(added)
    }

    /// Steps until done or until `cancel` says stop (checked between steps); calls `found`
    /// with each new candidate and the progress then.
    pub fn run(
        &mut self,
        cancel: &std::sync::atomic::AtomicBool,
        found: &mut dyn FnMut(&Candidate, &Progress),
    ) -> Result<(), SearchError> {
        while !self.done && !cancel.load(std::sync::atomic::Ordering::Relaxed) {
            for c in self.step()? {
                found(&c, &self.progress());
            }
        }
        Ok(())
    }

    /// `delta` moved `h` along the unit direction `dir`, inside the coordinate range.
    fn along(&self, delta: &[f64], dir: &[f64], h: f64) -> Vec<f64> {
        delta
            .iter()
            .zip(dir)
            .map(|(d, u)| (d + h * u).clamp(-self.opts.range, self.opts.range))
            .collect()
    }

    /// Decodes `codes` (one batch), places them at no shift and projects them, rejecting
    /// those the guards refuse before any shift.
    fn place(&mut self, codes: Vec<Vec<f64>>) -> Result<Vec<Placed>, SearchError> {
        let model = self.problem.model.clone();
        let space = model.latent.as_ref().expect("checked in new");
        let latents: Vec<Vec<f32>> = codes
            .iter()
            .map(|d| space.shift(&self.problem.base, d))
            .collect();
        let recs = model.decode_batch(&latents)?;
        self.codes += codes.len();
        let p = &self.problem;
        let track = p
            .recording
            .track(self.ego_track)
            .expect("the window's track is in its recording");
        let n = p.recording.num_frames();
        let (off_raw, off_out) = self.off_road;
        let opts = &self.opts;
        Ok(codes
            .into_par_iter()
            .zip(recs.par_iter())
            .map(|(delta, r)| {
                let ego = place_as(&p.window, r, track, 0, n, &Output::Raw)
                    .ok()
                    .filter(|raw| !opts.stay_on_road || p.drivable.count_off(&raw.xy) <= off_raw)
                    .and_then(|raw| match &opts.output {
                        Output::Raw => Some(raw),
                        Output::Projected(s) => raw.projected(s).ok(),
                    })
                    .filter(|e| {
                        e.projection
                            .is_none_or(|q| q.displacement_rmse <= opts.max_displacement)
                            && (!opts.stay_on_road || p.drivable.count_off(&e.xy) <= off_out)
                    });
                Placed { delta, ego }
            })
            .collect())
    }

    /// The pair's criticality with the ego moved by `shift` frames.
    fn pair_at(&self, ego: &Actor, shift: i64) -> Option<PairCriticality> {
        let mut a = ego.clone();
        a.first_frame = (a.first_frame as i64 + shift) as u32;
        criticality::pair(&a, &self.other_actor, &self.opts.check.criticality)
    }

    /// How far the pair's criticality is from the target (0: there, before the full check).
    fn pair_score(&self, pc: Option<&PairCriticality>) -> f64 {
        let d = pc.map_or(50.0, |p| p.min_distance.value.min(50.0));
        match self.opts.target {
            PairTarget::Collision { .. } => d,
            PairTarget::NearMiss { distance } if d <= 0.0 => 1.0 + distance,
            PairTarget::NearMiss { distance } => (d - distance).abs(),
            PairTarget::Ttc { seconds } => match pc.and_then(|p| p.min_ttc) {
                _ if d <= 0.0 => 5.0,
                Some(t) => (t.value - seconds).abs(),
                None => 2.0 + 0.2 * d.min(10.0),
            },
            PairTarget::Pet { seconds } => match pc.and_then(|p| p.pet) {
                _ if d <= 0.0 => 5.0,
                Some(t) => (t.value - seconds).abs(),
                None => 2.0 + 0.2 * d.min(10.0),
            },
        }
    }

    /// The shifts worth a full check for one placed ego: the pair's criticality over the
    /// shift range (pruned by a lower bound from the centres), the best few with distinct
    /// events.
    fn scan(&self, ego: &EgoTrajectory) -> Vec<i64> {
        let actor = ego.actor();
        let o = &self.other_actor;
        let reach = actor.radius() + o.radius();
        let (lo, hi) = self.shifts;
        let pet_only = matches!(self.opts.target, PairTarget::Pet { .. });
        let reach_needed = match self.opts.target {
            PairTarget::Collision { .. } => 0.0,
            PairTarget::NearMiss { distance } => distance + 0.5,
            PairTarget::Ttc { .. } => 15.0,
            PairTarget::Pet { .. } => f64::INFINITY,
        };
        // A lower bound of the boxes' distance per shift, from the centres.
        let bound = |s: i64| -> f64 {
            let mut best = f64::INFINITY;
            for (i, p) in actor.poses.iter().enumerate() {
                let f = actor.first_frame as i64 + s + i as i64;
                if f < 0 {
                    continue;
                }
                if let Some(q) = o.pose_at(f as u32) {
                    let d2 = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
                    best = best.min(d2);
                }
            }
            best.sqrt() - reach
        };
        let mut pool: Vec<(i64, f64)> = (lo..=hi)
            .map(|s| (s, bound(s)))
            .filter(|(_, b)| pet_only || *b <= reach_needed)
            .collect();
        if pool.is_empty() {
            // Nothing within reach: the closest shift still tells the search the way.
            if let Some(best) = (lo..=hi)
                .map(|s| (s, bound(s)))
                .filter(|(_, b)| b.is_finite())
                .min_by(|a, b| a.1.total_cmp(&b.1))
            {
                pool.push(best);
            }
        }
        // Coarse first: at most 24 shifts evenly over the pool, then the neighbours of the
        // best ones.
        let stride = pool.len().div_ceil(24).max(1);
        let mut scored: Vec<(i64, f64, u32)> = Vec::new();
        let mut seen = std::collections::BTreeSet::new();
        let mut eval = |s: i64, scored: &mut Vec<(i64, f64, u32)>| {
            if s < lo || s > hi || !seen.insert(s) {
                return;
            }
            let pc = self.pair_at(&actor, s);
            let frame = pc.as_ref().map_or(0, |p| event_frame(self.opts.target, p));
            scored.push((s, self.pair_score(pc.as_ref()), frame));
        };
        for (s, _) in pool.iter().step_by(stride) {
            eval(*s, &mut scored);
        }
        let mut by_score = scored.clone();
        by_score.sort_by(|a, b| a.1.total_cmp(&b.1));
        for (s, _, _) in by_score.iter().take(3) {
            for d in [-2, -1, 1, 2].map(|d| d * stride.min(3) as i64) {
                eval(s + d, &mut scored);
            }
        }
        // Collisions: the edges of each run of touching shifts too (found by bisection
        // between a touching and a clear shift). A grazing contact there is the one least
        // likely to reach a third road user (a queue behind the other, a neighbour).
        let mut edges: Vec<(i64, f64, u32)> = Vec::new();
        if matches!(self.opts.target, PairTarget::Collision { .. }) {
            let mut by_shift = scored.clone();
            by_shift.sort_by_key(|x| x.0);
            for w in by_shift.windows(2) {
                let (a, b) = (w[0], w[1]);
                if (a.1 <= 0.0) == (b.1 <= 0.0) || edges.len() >= 4 {
                    continue;
                }
                // Invariant: `touch` touches, `clear` does not.
                let (mut touch, mut clear) = if a.1 <= 0.0 { (a, b) } else { (b, a) };
                while (touch.0 - clear.0).abs() > 1 {
                    let m = (touch.0 + clear.0) / 2;
                    let pc = self.pair_at(&actor, m);
                    let frame = pc.as_ref().map_or(0, |p| event_frame(self.opts.target, p));
                    let x = (m, self.pair_score(pc.as_ref()), frame);
                    if x.1 <= 0.0 {
                        touch = x;
                    } else {
                        clear = x;
                    }
                }
                // One frame deeper than the first touch: past the contact-depth threshold.
                let deeper = touch.0 + (touch.0 - clear.0);
                for s in [touch.0, deeper] {
                    if s >= lo && s <= hi {
                        let pc = self.pair_at(&actor, s);
                        let frame = pc.as_ref().map_or(0, |p| event_frame(self.opts.target, p));
                        edges.push((s, self.pair_score(pc.as_ref()), frame));
                    }
                }
            }
        }
        scored.sort_by(|a, b| {
            a.1.total_cmp(&b.1)
                .then(a.0.abs().cmp(&b.0.abs()))
                .then(a.0.cmp(&b.0))
        });
        let mut touching: Vec<(i64, u32)> = scored
            .iter()
            .filter(|x| x.1 <= 0.0 && matches!(self.opts.target, PairTarget::Collision { .. }))
            .map(|x| (x.0, x.2))
            .collect();
        touching.sort_by_key(|x| x.0);
        // The best shift per event (events ≥ `distinct` apart), at most three, and the
        // contact edges.
        let apart = (self.opts.distinct / DT).round() as i64;
        let mut picked: Vec<(i64, u32)> = Vec::new();
        for (s, score, frame) in scored {
            if picked.len() >= 3 {
                break;
            }
            if !picked.is_empty() && score > 2.0 {
                break;
            }
            if picked
                .iter()
                .all(|(_, f)| (*f as i64 - frame as i64).abs() >= apart)
            {
                picked.push((s, frame));
            }
        }
        for (s, score, frame) in edges {
            if score <= 0.0 && picked.iter().all(|(p, _)| *p != s) {
                picked.push((s, frame));
            }
        }
        // In a crowd (a hit so far always touched a third road user too), every touching
        // shift of the coarse scan is checked, up to 10 spread over them: a gap in the
        // crowd is found only by looking.
        if self.crowded {
            let step = touching.len().div_ceil(10).max(1);
            for (s, frame) in touching.into_iter().step_by(step) {
                if picked.iter().all(|(p, _)| *p != s) {
                    picked.push((s, frame));
                }
            }
        }
        picked.into_iter().map(|(s, _)| s).collect()
    }

    /// Judges a full check of the ego moved by `shift`.
    fn judge(&self, delta: &[f64], shift: i64, ego: &EgoTrajectory, v: &Verdict) -> Judged {
        let mut j = Judged {
            delta: delta.to_vec(),
            shift,
            score: 0.0,
            hit: false,
            measure: None,
            event_frame: v.first_frame,
            zone: None,
            third: false,
            hit_with_others: false,
            touches: 0,
        };
        let prior = 0.02 * norm(delta) + 0.02 * (shift as f64 * DT).abs();
        if v.feasibility == Tier::Infeasible {
            j.score = 1000.0;
            return j;
        }
        let other = self.problem.other;
        let third = v.contacts.iter().any(|c| c.other_track_id != other);
        let pair = v.pairs.iter().find(|p| p.other_track_id == other);
        let contact = v.contacts.iter().find(|c| c.other_track_id == other);
        let d = pair.map_or(50.0, |p| p.min_distance.value.min(50.0));
        // A time target (TTC, PET): its miss, met or not, the measure and its frame.
        let timed = |at: Option<criticality::AtFrame>, seconds: f64| match at {
            Some(t) => (
                (t.value - seconds).abs(),
                (t.value - seconds).abs() <= self.opts.time_tolerance,
                Some(t.value),
                t.frame,
            ),
            None => (2.0 + 0.2 * d.min(10.0), false, None, v.first_frame),
        };
        let (score, hit, measure, frame) = match (self.opts.target, contact) {
            (PairTarget::Collision { zone }, Some(c)) => {
                let z = self.zone_at(ego, c.first_frame);
                j.zone = z;
                let ok = zone.is_none() || zone == z;
                (if ok { -1.0 } else { 0.3 }, ok, None, c.first_frame)
            }
            (PairTarget::Collision { .. }, None) => (
                d + 0.05,
                false,
                None,
                pair.map_or(v.first_frame, |p| p.min_distance.frame),
            ),
            (t, Some(c)) => (
                2.0 + t.value().unwrap_or(0.0) + c.max_depth,
                false,
                Some(-c.max_depth),
                c.first_frame,
            ),
            (PairTarget::NearMiss { distance }, None) => {
                let e = d - distance;
                (
                    e.abs(),
                    e.abs() <= self.opts.distance_tolerance,
                    Some(d),
                    pair.map_or(v.first_frame, |p| p.min_distance.frame),
                )
            }
            (PairTarget::Ttc { seconds }, None) => timed(pair.and_then(|p| p.min_ttc), seconds),
            (PairTarget::Pet { seconds }, None) => timed(pair.and_then(|p| p.pet), seconds),
        };
        j.event_frame = frame;
        j.measure = measure;
        if third && !self.opts.allow_others {
            // Behind every clean variant, but graded by how deep the third road users are
            // touched, so that CMA-ES can move off them while it keeps the target.
            let depth: f64 = v
                .contacts
                .iter()
                .filter(|c| c.other_track_id != other)
                .map(|c| c.max_depth + 0.2)
                .sum();
            j.score = 10.0 + score.max(-1.0) + depth + prior;
            j.third = true;
            j.hit_with_others = hit && !self.opts.refuse_others;
            j.touches = also_touched(v, other).len();
            return j;
        }
        j.score = score + prior;
        j.hit = hit;
        j
    }

    /// The zone of the ego's body the other touches at `frame`.
    fn zone_at(&self, ego: &EgoTrajectory, frame: u32) -> Option<Zone> {
        let i = frame.checked_sub(ego.first_frame)? as usize;
        let p = *ego.xy.get(i)?;
        let h = *ego.headings().get(i)?;
        let q = self.other_actor.pose_at(frame)?;
        Some(Zone::of(
            [p[0], p[1], h],
            ego.length,
            ego.width,
            [q[0], q[1]],
        ))
    }

    /// Places `codes`, scans their shifts, checks the best in full and keeps what meets
    /// the target; returns each code's best score.
    fn evaluate(
        &mut self,
        codes: Vec<Vec<f64>>,
        stage: Stage,
        added: &mut Vec<Candidate>,
    ) -> Result<Vec<f64>, SearchError> {
        let placed = self.place(codes)?;
        let this = &*self;
        let judged: Vec<Vec<Judged>> = placed
            .par_iter()
            .map(|p| {
                let Some(ego) = &p.ego else {
                    return Vec::new();
                };
                this.scan(ego)
                    .into_iter()
                    .filter_map(|s| {
                        let mut e = ego.clone();
                        e.first_frame = (e.first_frame as i64 + s) as u32;
                        let v = check::check(&e, &this.problem.actors, &this.opts.check).ok()?;
                        Some(this.judge(&p.delta, s, &e, &v))
                    })
                    .collect()
            })
            .collect();
        let mut best = Vec::with_capacity(judged.len());
        for js in judged {
            self.checks += js.len();
            best.push(js.iter().map(|j| j.score).fold(2000.0, f64::min));
            for j in js {
                self.consider(j, stage, added)?;
            }
        }
        Ok(best)
    }

    /// A judged evaluation: kept as a candidate when it meets the target (confirmed by
    /// the edit's own path), else remembered as a start for drags and refinement.
    fn consider(
        &mut self,
        j: Judged,
        stage: Stage,
        added: &mut Vec<Candidate>,
    ) -> Result<(), SearchError> {
        if j.hit || j.hit_with_others {
            let key = (j.touches, norm(&j.delta) + (j.shift as f64 * DT).abs());
            // One that touches others is confirmed only when it would enter the list.
            let fits = self.candidates.len() < self.opts.candidates.max(1)
                || self.candidates.last().is_some_and(|c| c.rank_key() > key);
            if (j.hit || fits) && self.is_new(j.event_frame, j.zone, key) {
                if let Some(c) = self.confirm(&j, stage)? {
                    self.insert(c.clone());
                    added.push(c);
                }
            }
            // A clean hit is done with; one touching others also steers the search on
            // (a start for refinement, the crowd's scan) as any miss does.
            if j.hit {
                return Ok(());
            }
        }
        if j.score >= 1000.0 {
            return Ok(());
        }
        if j.third && self.counted() == 0 {
            self.crowded = true;
        }
        // A continuous target close enough: refine along the speed direction.
        if let (Some(m), Some(v)) = (j.measure, self.opts.target.value()) {
            let close = match self.opts.target {
                PairTarget::NearMiss { .. } => (m - v).abs() < 1.5,
                _ => (m - v).abs() < 1.0,
            };
            let busy =
                self.refinements.iter().any(|r| r.shift == j.shift) || self.refinements.len() >= 4;
            if close && !busy && self.is_new(j.event_frame, None, (usize::MAX, f64::INFINITY)) {
                self.refinements.push(Refinement {
                    delta: j.delta.clone(),
                    shift: j.shift,
                    seen: vec![(0.0, m - v)],
                    next: if m > v { 0.15 } else { -0.15 },
                });
            }
        }
        self.near.push(j);
        self.near.sort_by(|a, b| a.score.total_cmp(&b.score));
        self.near.truncate(16);
        Ok(())
    }

    /// Whether an event at `frame` on `zone` is not already a candidate ranked no lower
    /// than `key` ([`Candidate::rank_key`]).
    fn is_new(&self, frame: u32, zone: Option<Zone>, key: (usize, f64)) -> bool {
        let apart = (self.opts.distinct / DT).round() as i64;
        !self.candidates.iter().any(|c| {
            (c.event_frame as i64 - frame as i64).abs() < apart
                && c.figures.zone == zone
                && c.rank_key() <= key
        })
    }

    /// Candidates that count towards [`SearchOptions::candidates`]: the clean ones, or
    /// every one when contacts with others are allowed.
    pub fn counted(&self) -> usize {
        self.candidates
            .iter()
            .filter(|c| self.opts.allow_others || c.also_touches.is_empty())
            .count()
    }

    /// Decodes, places, projects and checks `j`'s variant as an edit does, and keeps it if
    /// that still meets the target.
    fn confirm(&mut self, j: &Judged, stage: Stage) -> Result<Option<Candidate>, SearchError> {
        let (slider_values, extra, latent) = self.as_edit(&j.delta);
        let p = &self.problem;
        let reconstruction = p.model.decode(&latent)?;
        let track = p
            .recording
            .track(self.ego_track)
            .expect("the window's track is in its recording");
        let Ok(ego) = place_as(
            &p.window,
            &reconstruction,
            track,
            j.shift,
            p.recording.num_frames(),
            &self.opts.output,
        ) else {
            return Ok(None);
        };
        self.checks += 1;
        let Ok(verdict) = check::check(&ego, &p.actors, &self.opts.check) else {
            return Ok(None);
        };
        let again = self.judge(&j.delta, j.shift, &ego, &verdict);
        if !(again.hit || again.hit_with_others) {
            return Ok(None);
        }
        let other = p.other;
        let also_touches = also_touched(&verdict, other);
        let pair = verdict.pairs.iter().find(|q| q.other_track_id == other);
        let figures = PairFigures {
            contact: verdict
                .contacts
                .iter()
                .filter(|c| c.other_track_id == other)
                .map(|c| (c.max_depth, c.impact_speed))
                .next(),
            zone: again.zone,
            distance: pair.map_or(f64::INFINITY, |q| q.min_distance.value),
            ttc: pair.and_then(|q| q.min_ttc).map(|a| a.value),
            pet: pair.and_then(|q| q.pet).map(|a| a.value),
        };
        Ok(Some(Candidate {
            delta: j.delta.clone(),
            time_shift: j.shift,
            slider_values,
            extra,
            reconstruction,
            ego,
            verdict,
            figures,
            event_frame: again.event_frame,
            also_touches,
            stage,
            found_after: self.seconds,
        }))
    }

    /// Adds `c` to the ranked list ([`rank_into`]).
    fn insert(&mut self, c: Candidate) {
        rank_into(
            &mut self.candidates,
            c,
            self.opts.distinct,
            self.opts.candidates.max(1),
        );
    }

    /// One secant step of every refinement, as one batch of codes at their own shifts.
    fn refine_round(&mut self, added: &mut Vec<Candidate>) -> Result<(), SearchError> {
        let target = self.opts.target.value().unwrap_or(0.0);
        let dir = self.speed_dir.clone();
        let codes: Vec<Vec<f64>> = self
            .refinements
            .iter()
            .map(|r| self.along(&r.delta, &dir, r.next))
            .collect();
        let placed = self.place(codes)?;
        let mut jobs = std::mem::take(&mut self.refinements);
        for (r, p) in jobs.iter_mut().zip(placed) {
            let judged = p.ego.as_ref().and_then(|ego| {
                let mut e = ego.clone();
                e.first_frame = (e.first_frame as i64 + r.shift) as u32;
                let v = check::check(&e, &self.problem.actors, &self.opts.check).ok()?;
                Some(self.judge(&p.delta, r.shift, &e, &v))
            });
            self.checks += 1;
            let h = r.next;
            match judged {
                Some(j) if j.hit => {
                    self.consider(j, Stage::Refine, added)?;
                    r.seen.clear();
                }
                Some(Judged {
                    measure: Some(m), ..
                }) => {
                    r.seen.push((h, m - target));
                    r.next = secant(&r.seen);
                }
                _ => {
                    // Refused or unmeasurable: back off halfway towards the last good point.
                    let last = r.seen.last().map_or(0.0, |s| s.0);
                    r.seen.push((h, f64::NAN));
                    r.next = 0.5 * (h + last);
                }
            }
        }
        jobs.retain(|r| !r.seen.is_empty() && r.seen.len() < 9 && r.next.is_finite());
        self.refinements = jobs;
        Ok(())
    }

    /// Drags for the best few evaluations not met: their closest approach onto the spot
    /// the target needs.
    fn start_drags(&mut self) {
        let apart = (self.opts.distinct / DT).round() as i64;
        let mut chosen: Vec<Judged> = Vec::new();
        for j in &self.near {
            if chosen.len() >= 3 {
                break;
            }
            if chosen
                .iter()
                .all(|c| (c.event_frame as i64 - j.event_frame as i64).abs() >= apart)
            {
                chosen.push(j.clone());
            }
        }
        let model = self.problem.model.clone();
        let space = model.latent.as_ref().expect("checked in new");
        for j in chosen {
            let z = space.shift(&self.problem.base, &j.delta);
            let Ok(r) = model.decode(&z) else { continue };
            let xy: Vec<P2> =
                r.xy.iter()
                    .map(|p| self.problem.window.pose.denormalize(*p))
                    .collect();
            if let Some(goal) = self.drag_goal(&xy, &r, j.shift, j.event_frame) {
                self.drags.push(Drag {
                    delta: j.delta.clone(),
                    shift: j.shift,
                    goal,
                    reference: xy,
                    iterations: 0,
                });
            }
        }
    }

    /// The position goal that moves the ego's point at `frame` to where the target needs
    /// it relative to the other.
    fn drag_goal(&self, xy: &[P2], r: &Reconstruction, shift: i64, frame: u32) -> Option<Goal> {
        let first = self.problem.window.start_frame as i64 + shift;
        let i = (frame as i64 - first).clamp(0, xy.len() as i64 - 1) as usize;
        let frame = (first + i as i64) as u32;
        let q = self.other_actor.pose_at(frame)?;
        let e = xy[i];
        let heading = r.states.get(i).map_or(0.0, |s| s.theta) + self.problem.window.pose.theta;
        let (s, c) = heading.sin_cos();
        let (dx, dy) = (e[0] - q[0], e[1] - q[1]);
        let dist = dx.hypot(dy).max(1e-6);
        let (ux, uy) = (dx / dist, dy / dist);
        let track = self.problem.recording.track(self.ego_track)?;
        let (len, wid) = (track.meta.length.max(1.0), track.meta.width.max(0.5));
        let at = match self.opts.target {
            PairTarget::Collision {
                zone: Some(Zone::Front),
            } => [q[0] - c * 0.45 * len, q[1] - s * 0.45 * len],
            PairTarget::Collision {
                zone: Some(Zone::Rear),
            } => [q[0] + c * 0.45 * len, q[1] + s * 0.45 * len],
            PairTarget::Collision {
                zone: Some(Zone::Side),
            } => {
                // The side the other is on now.
                let left = -s * dx + c * dy < 0.0;
                let sign = if left { -1.0 } else { 1.0 };
                [q[0] + sign * -s * 0.45 * wid, q[1] + sign * c * 0.45 * wid]
            }
            PairTarget::Collision { zone: None } => [q[0] + 0.3 * dx, q[1] + 0.3 * dy],
            _ => {
                // Keep the direction, close the gap to what the target needs.
                let gap_now = self
                    .near
                    .iter()
                    .find(|j| j.event_frame == frame)
                    .and_then(|j| j.measure)
                    .unwrap_or(dist);
                let want = match self.opts.target {
                    PairTarget::NearMiss { distance } => distance,
                    _ => 1.0,
                };
                let m = (dist - (gap_now - want)).max(0.5);
                [q[0] + ux * m, q[1] + uy * m]
            }
        };
        Some(Goal::Through { frame, at })
    }

    /// Two solver iterations of the first drag; its result is evaluated when it finishes.
    fn drag_round(&mut self, added: &mut Vec<Candidate>) -> Result<(), SearchError> {
        let mut d = self.drags.remove(0);
        let model = self.problem.model.clone();
        let space = model.latent.as_ref().expect("checked in new");
        let ctx = goal::Context {
            model: &model,
            space,
            directions: model.directions.as_ref(),
            road: &self.problem.road,
            pose: self.problem.window.pose,
            first_frame: self.problem.window.start_frame as i64 + d.shift,
            base: &self.problem.base,
            limits: self
                .opts
                .check
                .limits
                .profile(self.problem.window.class)
                .copied(),
        };
        let settings = goal::Settings {
            max_iterations: 2,
            range: self.opts.range,
            // The search confirms every hit as the edit that loads it, written.
            corrections: 0,
            ..goal::Settings::default()
        };
        let sol = goal::solve(
            &ctx,
            std::slice::from_ref(&d.goal),
            &d.delta,
            &d.reference,
            settings,
        )?;
        self.codes += sol.decodes;
        d.iterations += sol.iterations;
        let finished = d.iterations >= 6 || sol.iterations < 2 || sol.cost < 1e-3;
        d.delta = sol.delta;
        if finished {
            self.evaluate(vec![d.delta], Stage::Drag, added)?;
        } else {
            self.drags.insert(0, d);
        }
        Ok(())
    }

    /// One CMA-ES generation over every stored coordinate (restarted wider from the best
    /// start when it stalls).
    fn cma_round(&mut self, added: &mut Vec<Candidate>) -> Result<(), SearchError> {
        self.stage = Stage::Full;
        if self.cma.is_none() {
            let mean = self
                .near
                .first()
                .map_or_else(|| self.problem.start.clone(), |j| j.delta.clone());
            let seed = self.opts.seed
                ^ ((self.problem.recording.meta.recording_id as u64) << 40)
                ^ ((self.ego_track as u64) << 20)
                ^ self.problem.other as u64
                ^ self.restarts.wrapping_mul(0x9E37_79B9_7F4A_7C15);
            let sigma = 0.3 * 2f64.powi(self.restarts.min(3) as i32);
            self.cma = Some(Cmaes::new(
                mean,
                sigma,
                self.opts.population,
                ChaCha8Rng::seed_from_u64(seed),
            ));
            self.cma_best = f64::INFINITY;
            self.cma_stall = 0;
        }
        let es = self.cma.as_mut().expect("made above");
        let xs = es.ask();
        let range = self.opts.range;
        let clamped: Vec<Vec<f64>> = xs
            .iter()
            .map(|x| x.iter().map(|v| v.clamp(-range, range)).collect())
            .collect();
        let scores = self.evaluate(clamped.clone(), Stage::Full, added)?;
        let losses: Vec<f64> = scores
            .iter()
            .zip(xs.iter().zip(&clamped))
            .map(|(s, (x, c))| s + x.iter().zip(c).map(|(a, b)| (a - b).powi(2)).sum::<f64>())
            .collect();
        let best = losses.iter().copied().fold(f64::INFINITY, f64::min);
        let es = self.cma.as_mut().expect("made above");
        es.tell(&xs, &losses);
        if best < self.cma_best - 1e-3 {
            self.cma_best = best;
            self.cma_stall = 0;
        } else {
            self.cma_stall += 1;
        }
        // Stalled (or collapsed, or every found event keeps winning): start again wider.
        if self.cma_stall >= 8 || es.sigma < 0.02 {
            self.cma = None;
            self.restarts += 1;
        }
        Ok(())
    }

    /// `delta` as an edit holds it (slider values, the move beyond them) and the code an
    /// edit computes from those (`Edit::latent`'s arithmetic, bit for bit).
    fn as_edit(&self, delta: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f32>) {
        let p = &self.problem;
        let space = p.model.latent.as_ref().expect("checked in new");
        let k = p.slider_start.len();
        let values: Vec<f64> = p
            .slider_start
            .iter()
            .zip(delta)
            .map(|(s, d)| s + d)
            .collect();
        let mut extra: Vec<f64> = delta.iter().skip(k).copied().collect();
        if extra.iter().all(|v| *v == 0.0) {
            extra.clear();
        }
        let mut moved: Vec<f64> = values
            .iter()
            .zip(&p.slider_start)
            .map(|(v, s)| v - s)
            .collect();
        if !extra.is_empty() {
            moved.resize(space.k().max(moved.len()), 0.0);
            for (i, e) in extra.iter().enumerate() {
                if let Some(v) = moved.get_mut(k + i) {
                    *v += e;
                }
            }
        }
        let latent = space.shift(&p.base, &moved);
        (values, extra, latent)
    }

    /// A candidate as a mining case (what `write_cases` writes).
    pub fn found(&self, c: &Candidate) -> Found {
        let k = self.problem.slider_start.len();
        let other = self.problem.other;
        let class_of = |id: u32| {
            self.problem
                .actors
                .iter()
                .find(|a| a.track_id == id)
                .map(|a| a.class)
        };
        let focus = c.verdict.restricted_to(&|id| id == other, &class_of);
        let (loss, criticality) = match self.opts.target {
            PairTarget::Collision { .. } => {
                let impact = c.figures.contact.map_or(0.0, |x| x.1);
                (-1.0 - impact, impact)
            }
            PairTarget::NearMiss { .. } => (c.edit_size(), c.figures.distance),
            PairTarget::Ttc { .. } => (c.edit_size(), c.figures.ttc.unwrap_or(f64::INFINITY)),
            PairTarget::Pet { .. } => (c.edit_size(), c.figures.pet.unwrap_or(f64::INFINITY)),
        };
        Found {
            task: 0,
            recording_id: self.problem.recording.meta.recording_id,
            track_id: self.ego_track,
            sliders: Sliders {
                base: self.problem.base.clone(),
                values: c.slider_values.clone(),
                start: self.problem.slider_start.clone(),
            },
            offsets: c.delta[..k.min(c.delta.len())].to_vec(),
            time_shift: c.time_shift,
            latent: self.as_edit(&c.delta).2,
            ego: c.ego.clone(),
            verdict: c.verdict.clone(),
            focus: Some(focus),
            loss,
            criticality,
        }
    }
}

/// Adds `c` to a list ranked by [`Candidate::rank_key`] (clean first, then by edit size,
/// then event frame) and at most `cap` long, dropping the candidates of the same event
/// (closer than `distinct` s, same zone) ranked lower: how the search keeps its list, and
/// how a caller receiving candidates one by one keeps the same list.
pub fn rank_into(list: &mut Vec<Candidate>, c: Candidate, distinct: f64, cap: usize) {
    let apart = (distinct / DT).round() as i64;
    let key = c.rank_key();
    list.retain(|x| {
        !((x.event_frame as i64 - c.event_frame as i64).abs() < apart
            && x.figures.zone == c.figures.zone
            && x.rank_key() > key)
    });
    list.push(c);
    list.sort_by(|a, b| {
        let (ka, kb) = (a.rank_key(), b.rank_key());
        ka.0.cmp(&kb.0)
            .then(ka.1.total_cmp(&kb.1))
            .then(a.event_frame.cmp(&b.event_frame))
    });
    // At most `cap`: the search stops at `cap` clean ones, so only those touching others
    // (ranked last) are ever dropped.
    list.truncate(cap);
}

/// The road users other than `other` that `v` has a contact with (track ids, sorted, once).
fn also_touched(v: &Verdict, other: u32) -> Vec<u32> {
    let mut ids: Vec<u32> = v
        .contacts
        .iter()
        .map(|c| c.other_track_id)
        .filter(|&id| id != other)
        .collect();
    ids.sort_unstable();
    ids.dedup();
    ids
}

/// The frame a pair's measure for `target` is taken at.
fn event_frame(target: PairTarget, p: &PairCriticality) -> u32 {
    match target {
        PairTarget::Ttc { .. } => p.min_ttc.map_or(p.min_distance.frame, |a| a.frame),
        PairTarget::Pet { .. } => p.pet.map_or(p.min_distance.frame, |a| a.frame),
        _ => p.min_distance.frame,
    }
}

/// The next step of a secant search for a root of the measured points (step, value),
/// bracketing when the last two straddle it; bounded to ±0.5 σ a step.
fn secant(seen: &[(f64, f64)]) -> f64 {
    let good: Vec<(f64, f64)> = seen.iter().copied().filter(|p| p.1.is_finite()).collect();
    let Some(&(h1, f1)) = good.last() else {
        return f64::NAN;
    };
    // The closest pair straddling zero, if any: bisect-secant (regula falsi) inside it.
    let mut lo: Option<(f64, f64)> = None;
    let mut hi: Option<(f64, f64)> = None;
    for &(h, f) in &good {
        if f < 0.0 && lo.is_none_or(|l| f > l.1) {
            lo = Some((h, f));
        }
        if f > 0.0 && hi.is_none_or(|u| f < u.1) {
            hi = Some((h, f));
        }
    }
    if let (Some((ha, fa)), Some((hb, fb))) = (lo, hi) {
        let x = ha - fa * (hb - ha) / (fb - fa);
        // Keep away from the ends (regula falsi stalls on one side).
        let (a, b) = (ha.min(hb), ha.max(hb));
        return x.clamp(a + 0.1 * (b - a), b - 0.1 * (b - a));
    }
    if good.len() < 2 {
        return h1 + if f1 > 0.0 { 0.15 } else { -0.15 };
    }
    let (h0, f0) = good[good.len() - 2];
    let slope = (f1 - f0) / (h1 - h0);
    let step = if slope.abs() < 1e-9 {
        0.3 * (h1 - h0).signum()
    } else {
        -f1 / slope
    };
    h1 + step.clamp(-0.5, 0.5)
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_targets() {
        assert_eq!(
            "collision".parse::<PairTarget>(),
            Ok(PairTarget::Collision { zone: None })
        );
        assert_eq!(
            "collision:rear".parse::<PairTarget>(),
            Ok(PairTarget::Collision {
                zone: Some(Zone::Rear)
            })
        );
        assert_eq!(
            "near-miss:0.8".parse::<PairTarget>(),
            Ok(PairTarget::NearMiss { distance: 0.8 })
        );
        assert_eq!(
            "ttc:1".parse::<PairTarget>(),
            Ok(PairTarget::Ttc { seconds: 1.0 })
        );
        assert_eq!(
            "PET:1.5".parse::<PairTarget>(),
            Ok(PairTarget::Pet { seconds: 1.5 })
        );
        assert!("near-miss"
            .parse::<PairTarget>()
            .unwrap_err()
            .contains("metres"));
        assert!("ttc:-1".parse::<PairTarget>().is_err());
        assert!("collision:top"
            .parse::<PairTarget>()
            .unwrap_err()
            .contains("front"));
        assert!("crash".parse::<PairTarget>().unwrap_err().contains("pet"));
        for t in [
            "collision",
            "collision:side",
            "near-miss:0.5",
            "ttc:1",
            "pet:2",
        ] {
            assert_eq!(t.parse::<PairTarget>().unwrap().to_string(), t);
        }
    }

    #[test]
    fn zones_split_along_the_diagonals() {
        let ego = [0.0, 0.0, 0.0];
        assert_eq!(Zone::of(ego, 4.0, 2.0, [3.0, 0.5]), Zone::Front);
        assert_eq!(Zone::of(ego, 4.0, 2.0, [-3.0, -0.5]), Zone::Rear);
        assert_eq!(Zone::of(ego, 4.0, 2.0, [0.5, 2.0]), Zone::Side);
        // Turned by 90°: ahead is +y.
        let up = [0.0, 0.0, std::f64::consts::FRAC_PI_2];
        assert_eq!(Zone::of(up, 4.0, 2.0, [0.0, 3.0]), Zone::Front);
        assert_eq!(Zone::of(up, 4.0, 2.0, [2.0, 0.0]), Zone::Side);
    }

    #[test]
    fn secant_finds_a_root_and_brackets() {
        // f(h) = 2 h - 0.3: from h = 0 and h = 0.15, the next step lands on the root.
        let f = |h: f64| 2.0 * h - 0.3;
        let next = secant(&[(0.0, f(0.0)), (0.15, f(0.15))]);
        assert!((next - 0.15).abs() < 1e-9, "{next}");
        // Straddling points keep the next step inside them.
        let next = secant(&[(0.0, -1.0), (1.0, 3.0)]);
        assert!(next > 0.0 && next < 1.0, "{next}");
        assert!(secant(&[(0.0, f64::NAN)]).is_nan());
    }
}
