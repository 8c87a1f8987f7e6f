//! Edge-case mining: for each vehicle track of the recordings, a CMA-ES search over the
//! latent sliders (σ units along the PCA components) and a time shift that keeps only
//! trajectories within the hard (infeasible-tier) limits and drives them towards the
//! target — a collision, a near miss, or a time to collision below a bound.
//!
//! The work is split into tasks (one per track, centred window) in a fixed order; each
//! task's budget and random stream depend only on the whole job and the task, so shards
//! (`--shard I/N`, task i belongs to shard i mod N) merged give exactly the unsharded run.
//! Searches run in lockstep groups so that their candidates share one batched decode.

pub mod cmaes;
pub mod manifest;

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::str::FromStr;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::check::kinematics::Tier;
use crate::check::{self, Actor, CheckOptions, EgoTrajectory, Safety, Verdict};
use crate::dataset::windows::Window;
use crate::dataset::{Class, Recording};
use crate::fsutil;
use crate::model::infer::{InferError, Model};
use crate::model::latent::{LatentSpace, Sliders};
use crate::render::DrivableMask;
use crate::scenario::ScenarioError;
use crate::trajectory::projection::{Output, ProjectionSettings};
use cmaes::Cmaes;

pub use crate::render::DRIVABLE_TOLERANCE;
pub use manifest::{
    merge, write_cases, Manifest, ManifestEntry, MergeError, MANIFEST_FILE, MANIFEST_FORMAT,
    MANIFEST_FORMAT_V1,
};

/// What the search looks for.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Target {
    /// The ego's box overlaps another vehicle's.
    Collision,
    /// No contact, but closer than the near-miss distance, or TTC / PET below theirs.
    NearMiss,
    /// No contact, and a time to collision below this (s).
    Ttc(f64),
    /// No contact, and a post-encroachment time below this (s).
    Pet(f64),
}

impl FromStr for Target {
    type Err = String;
    fn from_str(s: &str) -> Result<Target, String> {
        let q = s.trim().to_ascii_lowercase();
        match q.as_str() {
            "collision" => Ok(Target::Collision),
            "near-miss" | "nearmiss" | "near_miss" => Ok(Target::NearMiss),
            _ => {
                let (make, v, what): (fn(f64) -> Target, _, _) =
                    match (q.strip_prefix("ttc:"), q.strip_prefix("pet:")) {
                        (Some(v), _) => (Target::Ttc, v, "ttc"),
                        (_, Some(v)) => (Target::Pet, v, "pet"),
                        _ => {
                            return Err(format!(
                                "unknown target {s:?}; one of collision, near-miss, \
                                 ttc:SECONDS, pet:SECONDS"
                            ))
                        }
                    };
                match v.parse::<f64>() {
                    Ok(t) if t > 0.0 && t.is_finite() => Ok(make(t)),
                    _ => Err(format!(
                        "{what}:{v}: the {} bound must be a positive number of seconds",
                        what.to_ascii_uppercase()
                    )),
                }
            }
        }
    }
}

impl std::fmt::Display for Target {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Target::Collision => f.write_str("collision"),
            Target::NearMiss => f.write_str("near-miss"),
            Target::Ttc(t) => write!(f, "ttc:{t}"),
            Target::Pet(t) => write!(f, "pet:{t}"),
        }
    }
}

/// This process's share of a job split over `count` machines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 0-based.
    pub index: usize,
    pub count: usize,
}

impl Default for Shard {
    fn default() -> Self {
        Shard { index: 0, count: 1 }
    }
}

impl Shard {
    /// Whether task `index` (of all the job's tasks) is this shard's.
    pub fn owns(&self, index: usize) -> bool {
        index % self.count == self.index
    }
}

/// How much of a job one shard runs: its tasks and candidates, of all of them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Share {
    pub tasks: usize,
    pub candidates: usize,
    pub all_tasks: usize,
}

impl Share {
    /// The share of `opts.shard` in the job over `all` tasks ([`tasks`]).
    pub fn of(all: &[Task], opts: &MineOptions) -> Share {
        let own = all.iter().filter(|t| opts.shard.owns(t.index));
        Share {
            tasks: own.clone().count(),
            candidates: own
                .map(|t| task_budget(opts.budget, all.len().max(1), t.index))
                .sum(),
            all_tasks: all.len(),
        }
    }
}

impl FromStr for Shard {
    type Err = String;
    /// `I/N` with 0 ≤ I < N.
    fn from_str(s: &str) -> Result<Shard, String> {
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| format!("shard {s:?}: expected I/N, e.g. 0/4"))?;
        let index: usize = i
            .trim()
            .parse()
            .map_err(|_| format!("shard {s:?}: I is not a number"))?;
        let count: usize = n
            .trim()
            .parse()
            .map_err(|_| format!("shard {s:?}: N is not a number"))?;
        if count == 0 || index >= count {
            return Err(format!("shard {s:?}: need 0 <= I < N"));
        }
        Ok(Shard { index, count })
    }
}

/// Why `--shard auto` found no part to run.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShardEnvError {
    #[error(
        "--shard auto: neither SLURM_ARRAY_TASK_ID (a Slurm job array) nor \
         JOB_COMPLETION_INDEX (a Kubernetes Indexed Job) is set; give --shard I/N instead"
    )]
    NoScheduler,
    #[error("--shard auto: {name}={value:?} is not a whole number")]
    NotANumber { name: &'static str, value: String },
    #[error(
        "--shard auto: a Kubernetes Indexed Job gives only the index (JOB_COMPLETION_INDEX); \
         give the job's completions as --shards N"
    )]
    NoCount,
    #[error(
        "--shard auto: SLURM_ARRAY_TASK_ID={id} is outside the array \
         (SLURM_ARRAY_TASK_MIN={min}, step {step}, {count} tasks)"
    )]
    OutsideArray {
        id: usize,
        min: usize,
        step: usize,
        count: usize,
    },
    #[error("--shard auto: shard {index} of {count}: need 0 <= index < count")]
    OutOfRange { index: usize, count: usize },
    #[error("--shard auto: the Slurm array has {array} tasks but --shards says {given}")]
    CountMismatch { array: usize, given: usize },
}

impl Shard {
    /// This process's shard from its scheduler's environment (`var` reads a variable):
    /// a Slurm job array (`SLURM_ARRAY_TASK_ID` less `SLURM_ARRAY_TASK_MIN`, over its
    /// `SLURM_ARRAY_TASK_STEP`, of `SLURM_ARRAY_TASK_COUNT` tasks, or those from
    /// `_MIN` to `_MAX`) or a Kubernetes Indexed Job (`JOB_COMPLETION_INDEX` of `shards`,
    /// the job's `completions`). `shards`, when given with Slurm, must agree with it.
    pub fn from_env(
        var: &dyn Fn(&str) -> Option<String>,
        shards: Option<usize>,
    ) -> Result<Shard, ShardEnvError> {
        let num = |name: &'static str| -> Result<Option<usize>, ShardEnvError> {
            match var(name) {
                None => Ok(None),
                Some(v) if v.trim().is_empty() => Ok(None),
                Some(v) => v
                    .trim()
                    .parse()
                    .map(Some)
                    .map_err(|_| ShardEnvError::NotANumber { name, value: v }),
            }
        };
        let check = |index: usize, count: usize| {
            if count == 0 || index >= count {
                Err(ShardEnvError::OutOfRange { index, count })
            } else {
                Ok(Shard { index, count })
            }
        };
        if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let step = num("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
            let count = match (num("SLURM_ARRAY_TASK_COUNT")?, num("SLURM_ARRAY_TASK_MAX")?) {
                (Some(c), _) => c,
                (None, Some(max)) if max >= min => (max - min) / step + 1,
                _ => shards.ok_or(ShardEnvError::NoCount)?,
            };
            if let Some(given) = shards {
                if given != count {
                    return Err(ShardEnvError::CountMismatch {
                        array: count,
                        given,
                    });
                }
            }
            if id < min || (id - min) % step != 0 {
                return Err(ShardEnvError::OutsideArray {
                    id,
                    min,
                    step,
                    count,
                });
            }
            return check((id - min) / step, count);
        }
        if let Some(index) = num("JOB_COMPLETION_INDEX")? {
            let count = shards.ok_or(ShardEnvError::NoCount)?;
            return check(index, count);
        }
        Err(ShardEnvError::NoScheduler)
    }
}

/// `--shard`: a part given as `I/N`, or `auto` (from the scheduler's environment:
/// [`Shard::from_env`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShardSpec {
    Given(Shard),
    Auto,
}

impl FromStr for ShardSpec {
    type Err = String;
    fn from_str(s: &str) -> Result<ShardSpec, String> {
        if s.trim().eq_ignore_ascii_case("auto") {
            Ok(ShardSpec::Auto)
        } else {
            s.parse::<Shard>()
                .map(ShardSpec::Given)
                .map_err(|e| format!("{e}, or auto (a Slurm array or Kubernetes Indexed Job)"))
        }
    }
}

/// Settings of a mining run.
#[derive(Debug, Clone, PartialEq)]
pub struct MineOptions {
    pub target: Target,
    /// Candidates decoded and checked by the whole job (all shards).
    pub budget: usize,
    /// Sliders searched (leading PCA components).
    pub sliders: usize,
    /// Sliders stay within ±this many σ of the encoded trajectory's coordinates.
    pub slider_range: f64,
    /// The time shift stays within ±this (s).
    pub max_shift: f64,
    /// CMA-ES population per generation.
    pub population: usize,
    /// CMA-ES initial step size (σ units; the time shift in seconds).
    pub step: f64,
    /// Searches run in lockstep (their candidates decode as one batch).
    pub group: usize,
    pub seed: u64,
    pub shard: Shard,
    /// Two finds of one track closer than this (Euclidean, σ units and seconds) are the
    /// same edge case; the more critical is kept.
    pub dedup_radius: f64,
    /// Most edge cases kept per track.
    pub max_per_track: usize,
    /// Candidates are projected onto the KBM before they are checked and ranked (the
    /// default), or checked as decoded (raw).
    pub output: Output,
    /// A candidate whose projection moves the decoded positions by more than this RMSE
    /// (m) is rejected: the decoder produced something no vehicle drives, and the exact
    /// rollout nearest to it is no longer the variant the sliders stand for.
    pub max_displacement: f64,
    /// Near misses and TTC targets need at least this gap (m): boxes closer than that are
    /// touching within annotation noise, not missing.
    pub min_gap: f64,
    /// Reject candidates whose centre leaves the drivable area on more frames than the
    /// unedited reconstruction's (see [`DRIVABLE_TOLERANCE`]).
    pub stay_on_road: bool,
    /// Weight of ‖offset‖² (σ units and seconds) in the search loss: among equally critical
    /// variants, the search prefers those closer to the recorded trajectory.
    pub prior_weight: f64,
    /// Only these tracks (all vehicle tracks when empty).
    pub tracks: Vec<u32>,
    /// Aim the target at road users of these classes only (all when empty), e.g.
    /// pedestrians and bicycles; a candidate that touches anyone else is no hit.
    pub against: Vec<Class>,
    pub check: CheckOptions,
    /// Each recording's road (in the order of the recordings mined): the cases' verdicts
    /// say where they leave it. Empty: they do not say.
    pub roads: Vec<std::sync::Arc<crate::map::road::RoadDistance>>,
}

impl Default for MineOptions {
    fn default() -> Self {
        MineOptions {
            target: Target::Collision,
            budget: 10_000,
            sliders: crate::model::latent::DEFAULT_SLIDERS,
            slider_range: 3.0,
            max_shift: 2.0,
            population: 12,
            step: 0.5,
            group: 16,
            seed: 1,
            shard: Shard::default(),
            dedup_radius: 0.5,
            max_per_track: 3,
            prior_weight: 0.01,
            stay_on_road: true,
            output: Output::Projected(MINING_PROJECTION),
            max_displacement: MAX_DISPLACEMENT,
            min_gap: 0.1,
            tracks: Vec::new(),
            against: Vec::new(),
            check: CheckOptions::default(),
            roads: Vec::new(),
        }
    }
}

/// Why mining could not run.
#[derive(Debug, thiserror::Error)]
pub enum MineError {
    #[error("model {0} has no latent PCA (latent.json): run `pita latent` on it first")]
    NoLatentSpace(String),
    #[error("no vehicle track of at least {0} frames to search")]
    NoTasks(usize),
    #[error(transparent)]
    Infer(#[from] InferError),
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error("{path}: line {line}, column {column}: {message}")]
    Manifest {
        path: PathBuf,
        line: usize,
        column: usize,
        message: String,
    },
    #[error(transparent)]
    Json(#[from] fsutil::JsonError),
    #[error(transparent)]
    Export(#[from] crate::export::ExportError),
    #[error(transparent)]
    Write(#[from] fsutil::WriteError),
}

/// The projection settings of mining: the default weights, best effort within 8 trial
/// rollouts (J falling by less than 1e-5 relative stops earlier). Every iterate is an
/// exact KBM rollout, so a candidate stopped at the budget is a valid trajectory, judged
/// as written; how far it is from its decode is what [`MAX_DISPLACEMENT`] bounds. The
/// hard decodes (far from any KBM path) took 2–10 ms each to converge, most of mining's
/// time, for about 10 % more edge cases (docs/benchmarks.md). A scenario's
/// `provenance.projection.converged` says which answer it got.
pub const MINING_PROJECTION: ProjectionSettings = ProjectionSettings {
    max_iterations: 30,
    tolerance: 1e-5,
    rollout_budget: Some(8),
    ..ProjectionSettings::DEFAULT
};

/// The default bound on a candidate's projection displacement (RMSE, m): about 3× the
/// displacement of the bundled models' unedited reconstructions (their position jitter).
pub const MAX_DISPLACEMENT: f64 = 0.5;

/// One search: a track's centred window.
#[derive(Debug, Clone)]
pub struct Task {
    /// Position in the job's task list.
    pub index: usize,
    /// Index into the recordings given to [`mine`].
    pub recording: usize,
    pub window: Window,
}

/// The job's tasks in their fixed order (recordings as given, tracks by id): every
/// vehicle track with a full window (centred), optionally only `tracks`.
pub fn tasks(recordings: &[Recording], length: usize, tracks: &[u32]) -> Vec<Task> {
    let mut out = Vec::new();
    for (ri, rec) in recordings.iter().enumerate() {
        for t in &rec.tracks {
            if !t.meta.class.is_vehicle() || t.frames.len() < length {
                continue;
            }
            if !tracks.is_empty() && !tracks.contains(&t.meta.track_id) {
                continue;
            }
            if let Ok(w) =
                crate::dataset::windows::select_window(rec, t.meta.track_id, None, length)
            {
                out.push(Task {
                    index: out.len(),
                    recording: ri,
                    window: w,
                });
            }
        }
    }
    out
}

/// Candidates a task gets out of the job's `budget` over `n_tasks` tasks.
pub fn task_budget(budget: usize, n_tasks: usize, index: usize) -> usize {
    budget / n_tasks + usize::from(index < budget % n_tasks)
}

/// An edge case found.
#[derive(Debug, Clone)]
pub struct Found {
    pub task: usize,
    pub recording_id: u32,
    pub track_id: u32,
    /// The sliders (base code, start and values in σ) and their offsets from the start.
    pub sliders: Sliders,
    pub offsets: Vec<f64>,
    pub time_shift: i64,
    pub latent: Vec<f32>,
    pub ego: EgoTrajectory,
    pub verdict: Verdict,
    /// With `against`: the verdict's safety part against the aimed-at classes only (what
    /// the case was judged by); None when the target is aimed at everyone.
    pub focus: Option<Verdict>,
    /// Lower is more critical.
    pub loss: f64,
    /// The target's measure: relative speed at first contact (m/s) for collisions,
    /// minimum distance (m) for near misses, TTC (s) for `ttc:`, PET (s) for `pet:`.
    pub criticality: f64,
}

/// What a mining run did.
#[derive(Debug, Clone, Default)]
pub struct MineReport {
    pub tasks: usize,
    pub candidates: usize,
    /// Candidates rejected (beyond the hard limits, off the drivable area, a projection
    /// that failed or moved them too far), and of those, for each reason.
    pub infeasible: usize,
    pub rejected: Rejections,
    /// Candidates that met the target (before de-duplication).
    pub hits: usize,
    pub found: Vec<Found>,
    pub seconds: f64,
    /// Of which: decoding (encode included), projecting, and placing + checking.
    pub decode_seconds: f64,
    pub project_seconds: f64,
    pub check_seconds: f64,
}

/// Rejected candidates by reason.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Rejections {
    /// Beyond the class's hard (infeasible-tier) limits.
    pub limits: usize,
    /// Off the drivable lanelets more often than the unedited reconstruction.
    pub off_road: usize,
    /// The projection did not converge (or the decode was not finite).
    pub projection: usize,
    /// The projection moved the decode by more than the bound.
    pub displacement: usize,
}

impl Rejections {
    /// Sums of two runs' counts (merged shards).
    pub fn add(&mut self, o: &Rejections) {
        self.limits += o.limits;
        self.off_road += o.off_road;
        self.projection += o.projection;
        self.displacement += o.displacement;
    }
}

/// The loss the search minimises (lower = more critical for the target; candidates beyond
/// the hard limits are ranked behind every other) and whether the target is met.
/// Near-miss and TTC targets are not met closer than `min_gap`.
pub fn loss(target: Target, v: &Verdict, min_gap: f64) -> (f64, bool) {
    if v.feasibility == Tier::Infeasible {
        let steps: usize = v
            .violations
            .iter()
            .filter(|s| s.tier == Tier::Infeasible)
            .map(|s| s.steps)
            .sum();
        // Below the projection's rejections (1500, 2000): a projected but infeasible
        // candidate is closer to the target than one the projection refused.
        return (1000.0 + steps.min(499) as f64, false);
    }
    let depth = v.contacts.iter().map(|c| c.max_depth).fold(0.0, f64::max);
    let impact = v
        .contacts
        .iter()
        .map(|c| c.impact_speed)
        .fold(0.0, f64::max);
    let dist = v.min_distance.map_or(50.0, |(_, a)| a.value);
    let ttc = v.min_ttc.map_or(5.0, |(_, a)| a.value.min(5.0));
    let pet = v.min_pet.map_or(5.0, |(_, a)| a.value.min(5.0));
    let collides = v.safety == Safety::Collides;
    match target {
        Target::Collision if collides => (-1.0 - impact, true),
        Target::Collision => (dist + 0.1 * ttc, false),
        Target::NearMiss if collides || dist < min_gap => (2.0 + depth + (min_gap - dist), false),
        Target::NearMiss => (dist + 0.1 * ttc + 0.1 * pet, v.safety == Safety::NearMiss),
        Target::Ttc(_) if collides || dist < min_gap => (6.0 + depth + (min_gap - dist), false),
        Target::Ttc(bound) => (
            ttc + 0.1 * dist.min(5.0),
            v.min_ttc.is_some_and(|(_, a)| a.value < bound),
        ),
        Target::Pet(_) if collides || dist < min_gap => (6.0 + depth + (min_gap - dist), false),
        Target::Pet(bound) => (
            pet + 0.1 * dist.min(5.0),
            v.min_pet.is_some_and(|(_, a)| a.value < bound),
        ),
    }
}

/// The target's measure for the manifest (see [`Found::criticality`]).
pub fn criticality(target: Target, v: &Verdict) -> f64 {
    match target {
        Target::Collision => v
            .contacts
            .iter()
            .map(|c| c.impact_speed)
            .fold(0.0, f64::max),
        Target::NearMiss => v.min_distance.map_or(f64::INFINITY, |(_, a)| a.value),
        Target::Ttc(_) => v.min_ttc.map_or(f64::INFINITY, |(_, a)| a.value),
        Target::Pet(_) => v.min_pet.map_or(f64::INFINITY, |(_, a)| a.value),
    }
}

struct Search {
    base: Vec<f32>,
    /// Frames the unedited reconstruction spends off the drivable area: as decoded, and as
    /// output (projected, unless raw).
    off_road_raw: usize,
    off_road: usize,
    start: Vec<f64>,
    es: Cmaes,
    left: usize,
    found: Vec<Found>,
}

/// What became of one candidate (short-lived: one per candidate of a batch).
#[allow(clippy::large_enum_variant)]
enum Outcome {
    /// Frames off the road beyond the unedited reconstruction's (and the projection's
    /// time, s, when it was projected first).
    OffRoad(usize, f64),
    /// Projection failed / moved it too far (its time, s).
    NoProjection(f64),
    Displaced(f64),
    /// Projected (or raw) and checked.
    Checked(Box<EgoTrajectory>, Result<Verdict, check::CheckError>, f64),
}

/// A 64-bit mix of the job seed and a task's identity (SplitMix64).
fn task_seed(seed: u64, recording_id: u32, track_id: u32) -> u64 {
    let mut z = seed ^ ((recording_id as u64) << 32 | track_id as u64);
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Runs this shard's searches; `drivable` holds each recording's drivable area (a
/// candidate may not leave it more often than the unedited reconstruction does).
/// [`Share`] says beforehand how much of the job this shard runs.
/// `progress` is called with the number of candidates each batch adds.
pub fn mine(
    model: &Model,
    space: &LatentSpace,
    recordings: &[Recording],
    drivable: &[DrivableMask],
    opts: &MineOptions,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<MineReport, MineError> {
    let t0 = web_time::Instant::now();
    let t = model.config().t;
    let all = tasks(recordings, t, &opts.tracks);
    if all.is_empty() {
        return Err(MineError::NoTasks(t));
    }
    let n_all = all.len();
    let mine: Vec<&Task> = all.iter().filter(|k| opts.shard.owns(k.index)).collect();
    debug_assert_eq!(mine.len(), Share::of(&all, opts).tasks);
    let k = opts.sliders.min(space.k());
    let actors: Vec<Vec<Actor>> = recordings.iter().map(|r| check::others(r, None)).collect();
    let checks: Vec<CheckOptions> = (0..recordings.len())
        .map(|i| CheckOptions {
            road: opts
                .roads
                .get(i)
                .cloned()
                .or_else(|| opts.check.road.clone()),
            ..opts.check.clone()
        })
        .collect();
    let mut report = MineReport {
        tasks: mine.len(),
        ..Default::default()
    };
    let lo: Vec<f64> = (0..k)
        .map(|_| -opts.slider_range)
        .chain([-opts.max_shift])
        .collect();
    let hi: Vec<f64> = lo.iter().map(|v| -v).collect();

    for group in mine.chunks(opts.group.max(1)) {
        let windows: Vec<&Window> = group.iter().map(|g| &g.window).collect();
        let bases = model.encode_batch(&windows)?;
        let unedited = model.decode_batch(&bases)?;
        let mut searches: Vec<Search> = group
            .iter()
            .zip(bases)
            .zip(&unedited)
            .map(|((task, base), r)| {
                let rec = &recordings[task.recording];
                let seed = task_seed(opts.seed, rec.meta.recording_id, task.window.track_id);
                let raw: Vec<_> =
                    r.xy.iter()
                        .map(|p| task.window.pose.denormalize(*p))
                        .collect();
                let off_road_raw = drivable[task.recording].count_off(&raw);
                // The unedited output's; a reconstruction that cannot be projected keeps
                // the raw count (its candidates are judged one by one anyway).
                let off_road = match &opts.output {
                    Output::Raw => off_road_raw,
                    Output::Projected(settings) => {
                        crate::trajectory::projection::project(&raw, 0, settings)
                            .map(|p| {
                                let xy: Vec<_> = p.states.iter().map(|s| [s.x, s.y]).collect();
                                drivable[task.recording].count_off(&xy)
                            })
                            .unwrap_or(off_road_raw)
                    }
                };
                Search {
                    off_road_raw,
                    off_road,
                    start: space.coords(&base, k),
                    base,
                    es: Cmaes::new(
                        vec![0.0; k + 1],
                        opts.step,
                        opts.population,
                        ChaCha8Rng::seed_from_u64(seed),
                    ),
                    left: task_budget(opts.budget, n_all, task.index),
                    found: Vec::new(),
                }
            })
            .collect();
        while searches.iter().any(|s| s.left > 0) {
            // Ask every live search for its generation (the last one may be partial).
            let mut asked: Vec<(usize, Vec<Vec<f64>>)> = Vec::new();
            for (si, s) in searches.iter_mut().enumerate() {
                if s.left == 0 {
                    continue;
                }
                let mut xs = s.es.ask();
                xs.truncate(s.left);
                s.left -= xs.len();
                asked.push((si, xs));
            }
            let mut latents = Vec::new();
            let mut meta = Vec::new();
            for (si, xs) in &asked {
                let s = &searches[*si];
                for (xi, x) in xs.iter().enumerate() {
                    let clamped: Vec<f64> = x
                        .iter()
                        .zip(lo.iter().zip(&hi))
                        .map(|(v, (a, b))| v.clamp(*a, *b))
                        .collect();
                    latents.push(space.shift(&s.base, &clamped[..k]));
                    meta.push((*si, xi, clamped));
                }
            }
            let td = web_time::Instant::now();
            let recs = model.decode_batch(&latents)?;
            report.decode_seconds += td.elapsed().as_secs_f64();
            let tc = web_time::Instant::now();
            let evaluated: Vec<_> = recs
                .par_iter()
                .zip(meta.par_iter())
                .zip(latents.par_iter())
                .map(|((r, (si, xi, clamped)), z)| {
                    let task = group[*si];
                    let rec = &recordings[task.recording];
                    let track = rec
                        .track(task.window.track_id)
                        .expect("task tracks come from the recording");
                    let w = &task.window;
                    let n = rec.num_frames() as i64;
                    let want = (clamped[k] / crate::kbm::DT).round() as i64;
                    let shift =
                        want.clamp(-(w.start_frame as i64), n - w.start_frame as i64 - t as i64);
                    let raw = crate::trajectory::place(w, r, track, shift, rec.num_frames())
                        .expect("shift clamped to the recording");
                    let search = &searches[*si];
                    let extra_off = |xy: &[crate::geometry::P2], base: usize| {
                        if opts.stay_on_road {
                            drivable[task.recording].count_off(xy).saturating_sub(base)
                        } else {
                            0
                        }
                    };
                    // Off the road as decoded: rejected before the (costlier) projection.
                    let off = extra_off(&raw.xy, search.off_road_raw);
                    let outcome = if off > 0 {
                        Outcome::OffRoad(off, 0.0)
                    } else {
                        let tp = web_time::Instant::now();
                        let ego = match &opts.output {
                            Output::Raw => Ok(raw),
                            Output::Projected(settings) => raw.projected(settings),
                        };
                        let project_s = tp.elapsed().as_secs_f64();
                        match ego {
                            Err(_) => Outcome::NoProjection(project_s),
                            Ok(ego)
                                if ego.projection.is_some_and(|p| {
                                    p.displacement_rmse > opts.max_displacement
                                }) =>
                            {
                                Outcome::Displaced(project_s)
                            }
                            Ok(ego) => match extra_off(&ego.xy, search.off_road) {
                                0 => {
                                    let v = check::check(
                                        &ego,
                                        &actors[task.recording],
                                        &checks[task.recording],
                                    );
                                    Outcome::Checked(Box::new(ego), v, project_s)
                                }
                                off => Outcome::OffRoad(off, project_s),
                            },
                        }
                    };
                    (*si, *xi, clamped.clone(), shift, outcome, z.clone())
                })
                .collect();
            report.check_seconds += tc.elapsed().as_secs_f64();
            let mut losses: BTreeMap<usize, Vec<f64>> = BTreeMap::new();
            for (si, xs) in &asked {
                losses.insert(*si, vec![f64::INFINITY; xs.len()]);
            }
            for (si, xi, clamped, shift, outcome, z) in evaluated {
                report.candidates += 1;
                let x = &asked.iter().find(|(s, _)| *s == si).expect("asked").1[xi];
                let outside: f64 = x.iter().zip(&clamped).map(|(a, b)| (a - b).powi(2)).sum();
                let prior: f64 = clamped.iter().map(|c| c * c).sum::<f64>() * opts.prior_weight;
                let slot = &mut losses.get_mut(&si).expect("asked")[xi];
                let (ego, v) = match outcome {
                    Outcome::OffRoad(n, sec) => {
                        report.project_seconds += sec;
                        report.infeasible += 1;
                        report.rejected.off_road += 1;
                        *slot = 1000.0 + n as f64 + outside;
                        continue;
                    }
                    Outcome::NoProjection(sec) => {
                        report.project_seconds += sec;
                        report.infeasible += 1;
                        report.rejected.projection += 1;
                        *slot = 2000.0 + outside;
                        continue;
                    }
                    Outcome::Displaced(sec) => {
                        report.project_seconds += sec;
                        report.infeasible += 1;
                        report.rejected.displacement += 1;
                        *slot = 1500.0 + outside;
                        continue;
                    }
                    Outcome::Checked(_, Err(_), sec) => {
                        report.project_seconds += sec;
                        continue;
                    }
                    Outcome::Checked(ego, Ok(v), sec) => {
                        report.project_seconds += sec;
                        (*ego, v)
                    }
                };
                // The target against the chosen classes (all when none are chosen);
                // touching anyone else spoils a candidate.
                let actors = &actors[group[si].recording];
                let class_of = |id: u32| actors.iter().find(|a| a.track_id == id).map(|a| a.class);
                let aimed = |id: u32| {
                    opts.against.is_empty()
                        || class_of(id).is_some_and(|c| opts.against.contains(&c))
                };
                let judged = if opts.against.is_empty() {
                    None
                } else {
                    Some(v.restricted_to(&aimed, &class_of))
                };
                let (mut l, mut hit) =
                    loss(opts.target, judged.as_ref().unwrap_or(&v), opts.min_gap);
                if l < 1000.0 && v.contacts.iter().any(|c| !aimed(c.other_track_id)) {
                    // Behind every clean candidate, whatever the impact.
                    (l, hit) = (l.max(0.0) + 3.0, false);
                }
                let measure = criticality(opts.target, judged.as_ref().unwrap_or(&v));
                *slot = l + outside + prior;
                if l >= 1000.0 {
                    report.infeasible += 1;
                    report.rejected.limits += 1;
                }
                if hit {
                    report.hits += 1;
                    let s = &mut searches[si];
                    let task = group[si];
                    let offsets = clamped[..k].to_vec();
                    keep(
                        &mut s.found,
                        Found {
                            task: task.index,
                            recording_id: recordings[task.recording].meta.recording_id,
                            track_id: task.window.track_id,
                            sliders: Sliders {
                                base: s.base.clone(),
                                start: s.start.clone(),
                                values: s.start.iter().zip(&offsets).map(|(a, b)| a + b).collect(),
                            },
                            offsets,
                            time_shift: shift,
                            latent: z,
                            criticality: measure,
                            ego,
                            verdict: v,
                            focus: judged,
                            loss: l,
                        },
                        opts.dedup_radius,
                    );
                }
            }
            progress(meta.len());
            for (si, xs) in &asked {
                if xs.len() == searches[*si].es.lambda() {
                    searches[*si].es.tell(xs, &losses[si]);
                }
            }
        }
        for mut s in searches {
            s.found.sort_by(|a, b| a.loss.total_cmp(&b.loss));
            s.found.truncate(opts.max_per_track);
            report.found.extend(s.found);
        }
    }
    report
        .found
        .sort_by(|a, b| a.loss.total_cmp(&b.loss).then(a.task.cmp(&b.task)));
    report.seconds = t0.elapsed().as_secs_f64();
    Ok(report)
}

/// Adds `f` to a track's finds unless a more critical one lies within `radius`; drops the
/// less critical ones it supersedes.
fn keep(found: &mut Vec<Found>, f: Found, radius: f64) {
    let key = |x: &Found| -> Vec<f64> {
        x.offsets
            .iter()
            .copied()
            .chain([x.time_shift as f64 * crate::kbm::DT])
            .collect()
    };
    let kf = key(&f);
    let near = |x: &Found| {
        key(x)
            .iter()
            .zip(&kf)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt()
            < radius
    };
    if found.iter().any(|x| near(x) && x.loss <= f.loss) {
        return;
    }
    found.retain(|x| !near(x));
    found.push(f);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_targets_and_shards() {
        assert_eq!("collision".parse::<Target>(), Ok(Target::Collision));
        assert_eq!("near-miss".parse::<Target>(), Ok(Target::NearMiss));
        assert_eq!("ttc:1.5".parse::<Target>(), Ok(Target::Ttc(1.5)));
        assert_eq!("pet:2".parse::<Target>(), Ok(Target::Pet(2.0)));
        assert!("pet:0".parse::<Target>().unwrap_err().contains("PET"));
        assert!("ttc:-1".parse::<Target>().is_err());
        assert!("crash".parse::<Target>().unwrap_err().contains("near-miss"));
        assert_eq!("2/4".parse::<Shard>(), Ok(Shard { index: 2, count: 4 }));
        assert!("4/4".parse::<Shard>().is_err());
        assert!("x".parse::<Shard>().is_err());
        let total: usize = (0..7).map(|i| task_budget(100, 7, i)).sum();
        assert_eq!(total, 100);
        assert_eq!("auto".parse::<ShardSpec>(), Ok(ShardSpec::Auto));
        assert_eq!(
            "1/3".parse::<ShardSpec>(),
            Ok(ShardSpec::Given(Shard { index: 1, count: 3 }))
        );
        assert!("x".parse::<ShardSpec>().unwrap_err().contains("auto"));
    }

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| {
            vars.iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v.to_string())
        }
    }

    #[test]
    fn shards_from_slurm_and_kubernetes() {
        let s = |vars: &[(&str, &str)], n| Shard::from_env(&env(vars), n);
        // Slurm: --array=0-3 (COUNT given), --array=1-4 (from MIN/MAX), --array=0-6:2.
        assert_eq!(
            s(
                &[
                    ("SLURM_ARRAY_TASK_ID", "2"),
                    ("SLURM_ARRAY_TASK_COUNT", "4")
                ],
                None
            ),
            Ok(Shard { index: 2, count: 4 })
        );
        assert_eq!(
            s(
                &[
                    ("SLURM_ARRAY_TASK_ID", "4"),
                    ("SLURM_ARRAY_TASK_MIN", "1"),
                    ("SLURM_ARRAY_TASK_MAX", "4")
                ],
                None
            ),
            Ok(Shard { index: 3, count: 4 })
        );
        assert_eq!(
            s(
                &[
                    ("SLURM_ARRAY_TASK_ID", "4"),
                    ("SLURM_ARRAY_TASK_MIN", "0"),
                    ("SLURM_ARRAY_TASK_MAX", "6"),
                    ("SLURM_ARRAY_TASK_STEP", "2")
                ],
                None
            ),
            Ok(Shard { index: 2, count: 4 })
        );
        assert_eq!(
            s(
                &[
                    ("SLURM_ARRAY_TASK_ID", "2"),
                    ("SLURM_ARRAY_TASK_COUNT", "4")
                ],
                Some(8)
            ),
            Err(ShardEnvError::CountMismatch { array: 4, given: 8 })
        );
        assert!(matches!(
            s(&[("SLURM_ARRAY_TASK_ID", "x")], None),
            Err(ShardEnvError::NotANumber {
                name: "SLURM_ARRAY_TASK_ID",
                ..
            })
        ));
        assert!(matches!(
            s(
                &[("SLURM_ARRAY_TASK_ID", "0"), ("SLURM_ARRAY_TASK_MIN", "1")],
                Some(2)
            ),
            Err(ShardEnvError::OutsideArray { .. })
        ));
        // Kubernetes: the index, and the completions from --shards.
        assert_eq!(
            s(&[("JOB_COMPLETION_INDEX", "1")], Some(3)),
            Ok(Shard { index: 1, count: 3 })
        );
        assert_eq!(
            s(&[("JOB_COMPLETION_INDEX", "1")], None),
            Err(ShardEnvError::NoCount)
        );
        assert_eq!(
            s(&[("JOB_COMPLETION_INDEX", "3")], Some(3)),
            Err(ShardEnvError::OutOfRange { index: 3, count: 3 })
        );
        let none = s(&[], Some(3)).unwrap_err();
        assert_eq!(none, ShardEnvError::NoScheduler);
        assert!(none.to_string().contains("SLURM_ARRAY_TASK_ID"));
        assert!(none.to_string().contains("JOB_COMPLETION_INDEX"));
    }
}
