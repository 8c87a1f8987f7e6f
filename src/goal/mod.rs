//! The goal solver: every edit by intent (an attribute's value, a point of the path dragged
//! to a place, a pinned point) is one least-squares problem over the whitened coordinates
//! of the code along the PCA's stored components, solved with Levenberg–Marquardt.
//!
//! Cost, all terms squared residuals:
//! - **goals**: an attribute's miss in units of its recorded σ over
//!   [`Settings::attribute_tolerance`]; a position's miss (m) over
//!   [`Settings::position_tolerance`];
//! - an **exit**: from the variant's first frame in the ring on, every 5th frame's target
//!   is the point as far along the route to that arm as the variant had driven (at the
//!   variant's own lateral offset where it enters, fading to the route's centre line over
//!   20 m): the same car, the same timing, another way out;
//! - **keep the rest** (DragGAN's mask term): with position goals only, the positions of
//!   every 5th frame more than [`Settings::free_span`] frames from every dragged frame stay
//!   where the variant had them before the edit, and so do the first second's (weighted
//!   so that an RMS move of [`Settings::keep_rms`] costs as much as one tolerance of a
//!   goal; the first second [`Settings::head_weight`] times as much). A drag mostly along
//!   the path is a retiming (be there earlier or later): then only the first second keeps
//!   its positions, and the other kept frames keep the path instead (their distance from
//!   it, as below), their timing free; with attribute goals, the other attributes are held instead
//!   (InterFaceGAN's conditional edit), except those physics couples to a commanded one
//!   ([`Attribute::coupled`]); and where every commanded attribute is one of timing
//!   ([`Attribute::keeps_path`]), every 5th frame stays on the path the variant drove
//!   before (its signed distance from that polyline, continued along the lanes past its
//!   end, weighted so that an RMS of [`Settings::path_rms`] costs one unit): a faster car
//!   on the same lanes, not one that cuts across the island;
//! - **the road**: every 5th frame further off the drivable lanelets than
//!   [`Settings::road_slack`] (lanes that end at the map's edge continued straight on,
//!   [`Roundabout::off_road`]) pays for each [`Settings::road_tolerance`] metres beyond it,
//!   unless the variant before the edit was that far off there too: a faster car that can
//!   only meet its command on the grass misses it on the road, and the miss is reported;
//! - **prior**: the Mahalanobis distance of the code (its whitened coordinates) at a small
//!   weight, and a wall beyond ±[`Settings::range`] σ on any coordinate, just inside the
//!   ±3 σ where the training codes end and decodes extrapolate.
//!
//! The Jacobian comes from one batched decode of k + 1 codes (forward differences; the
//! decoder is piecewise linear); steps longer than [`MAX_STEP`] σ are damped first (a
//! trust region).
//!
//! **Two starts.** Levenberg–Marquardt from the edit's own code finds the basin it starts
//! in: an exit asked of a car whose code leaves by another arm ends in a wide arc across
//! the kerb. Where the positions a goal asks for can be written down directly, the
//! encoder gives a second start, the code of those positions (Holden et al.'s use of an
//! autoencoder's own projection onto its manifold): an exit's route template; for one
//! `speed`, `decel` or `lat-accel` command the drive on the same path at a uniformly
//! scaled pace (accelerations with its square), calibrated to the asked value (a car
//! standing or creeping in a queue, whose pace scales to nothing, drives on along the
//! lanes ahead of it at an added pace instead); for an
//! `arrival` command the approach alone at another pace, eased back to the car's own
//! before the entry, the rest of the drive as it was, later or earlier; for an `offset`
//! command the drive shifted sideways in the ring. Each start descends
//! half the iterations, the lower one the other half ([`Settings::encoder_start`]); near a
//! tie (raw costs within a factor [`TIE`]) the lower as written.
//!
//! **Reach.** A command the vehicle cannot reach is refused with why: an arrival before
//! [`earliest_arrival`] (the entry reached at its class's hard limits, [`Context::limits`],
//! from any speed at the window's start), an offset wider than half the ring lanes it
//! drives. An answer whose projection does not converge is never returned: the other
//! start's answer, or the edit as it was.
//!
//! **Measured on what is written.** The goals are about the projected series, and the
//! projection takes out the raw decode's sub-decimetre wiggles, whose 1 s-averaged
//! accelerations are what a raw solve reaches a peak-braking command with (measured:
//! raw 0.75 m/s² asked and met, 0.57 written). So with [`Settings::written`] a projection,
//! the answer is projected, the whole residual vector measured on that against targets
//! measured on the projected reference, and the raw problem shifted by the difference
//! (what the projection changes, taken as locally constant) and solved again from there,
//! up to [`Settings::corrections`] rounds; the round whose written cost is lowest wins.
//! Commands outside what an attribute can be ([`Attribute::range`]) are refused.
//!
//! What the solver returns is a code; the caller places, projects and checks it as every
//! variant, and [`achieved`] measures the goals on what is written. Residuals that cannot
//! be met are reported, never hidden.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::attributes::{self, Attribute, Roundabout, CONTINUOUS};
use crate::check::limits::LimitProfile;
use crate::dataset::windows::StartPose;
use crate::geometry::{self, Path, P2};
use crate::model::directions::Directions;
use crate::model::infer::{InferError, Model};
use crate::model::latent::LatentSpace;
use crate::trajectory::projection::{self, Output};

/// One thing a designer asks of a variant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Goal {
    /// A continuous attribute at `value` (its unit).
    Attribute { attribute: Attribute, value: f64 },
    /// Pass through `at` (scene frame, m) at recording frame `frame` (a drag).
    Through { frame: u32, at: P2 },
    /// Keep the position `at` at recording frame `frame` (a pin: later edits keep it).
    Pin { frame: u32, at: P2 },
    /// Leave the ring by exit arm `arm` (its compass name): from the first frame in the
    /// ring on, the variant retraces its own speed profile along the route to that arm.
    Exit { arm: String },
}

impl Goal {
    /// The recording frame of a position goal.
    pub fn frame(&self) -> Option<u32> {
        match self {
            Goal::Through { frame, .. } | Goal::Pin { frame, .. } => Some(*frame),
            Goal::Attribute { .. } | Goal::Exit { .. } => None,
        }
    }
}

impl std::fmt::Display for Goal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Goal::Attribute { attribute, value } => {
                write!(f, "{attribute} = {value:.3} {}", attribute.unit())
            }
            Goal::Through { frame, at } => {
                write!(f, "through ({:.2}, {:.2}) at frame {frame}", at[0], at[1])
            }
            Goal::Pin { frame, at } => {
                write!(f, "pinned at ({:.2}, {:.2}) at frame {frame}", at[0], at[1])
            }
            Goal::Exit { arm } => write!(f, "exit = {arm}"),
        }
    }
}

/// A goal as met by a trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Achieved {
    pub goal: Goal,
    /// The attribute's value (attribute goals), or the distance to the target (m).
    pub value: Option<f64>,
    /// The miss: |value − target| in the attribute's unit, or the distance (m); None where
    /// the attribute is undefined for the trajectory (e.g. no ring entry).
    pub residual: Option<f64>,
    /// Exit goals: the arm the trajectory leaves by (None: by none within the window).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exit: Option<String>,
    /// Within [`MET_POSITION`] m or [`MET_SIGMA`] σ; for an exit, on the asked arm.
    pub met: bool,
}

/// The window's first second (frames): kept by every drag, at three times the weight.
const HEAD: usize = 25;

/// The longest step of one iteration (σ, over all coordinates): undamped Gauss–Newton
/// steps of dozens of σ (a goal far from a nearly flat direction) only fail their trial
/// decodes until the damping gives up; 4 rather than 1–2, as shorter steps stopped
/// drags and speed commands short within the iterations (measured, issue 32's note).
pub const MAX_STEP: f64 = 4.0;

/// An exit's route template goes on this far (m) past the map's last lanelet, straight.
const ROUTE_BEYOND: f64 = 5.0;

/// An exit's route template fades from the variant's lateral offset where it enters the
/// ring to the route's centre line over this distance (m).
const LATERAL_FADE: f64 = 20.0;

/// An exit's line must lie this far (m) before the end of what the reference drives.
const EXIT_MARGIN: f64 = 5.0;

/// What an attribute that a trial decode no longer has (an arrival that never comes, an
/// offset with no frames in the ring) costs, as a miss of this many σ: counted as no miss,
/// a hard command was met by dropping it (an arrival asked for 13.9 s by never entering).
const UNDEFINED: f64 = 3.0;

/// A position goal counts as met within this distance (m).
pub const MET_POSITION: f64 = 0.5;
/// An attribute goal counts as met within this many of its σ.
pub const MET_SIGMA: f64 = 0.1;

/// Why a solve could not run.
#[derive(Debug, thiserror::Error)]
pub enum GoalError {
    #[error(
        "frame {frame} is outside the variant's frames {first}..={last}: a goal's frame must \
         lie in the edited window"
    )]
    FrameOutside { frame: u32, first: i64, last: i64 },
    #[error("{attribute} = {value:.3} {unit} cannot be met: {why}")]
    OutOfRange {
        attribute: Attribute,
        value: f64,
        unit: &'static str,
        why: String,
    },
    #[error("no exit arm {arm:?} at {map} (its arms: {known})")]
    UnknownArm {
        arm: String,
        map: String,
        known: String,
    },
    #[error(
        "exit {arm}: the variant is never in the ring within its window, so no route to \
         another exit starts in it"
    )]
    NotInRing { arm: String },
    #[error("exit {arm} cannot be reached from where the variant enters the ring")]
    Unreachable { arm: String },
    #[error(
        "exit {arm} lies {along:.0} m along the ring from where the variant enters it, beyond \
         the {driven:.0} m it drives from there within its window"
    )]
    BeyondWindow {
        arm: String,
        along: f64,
        driven: f64,
    },
    #[error(transparent)]
    Infer(#[from] InferError),
}

/// The solver's weights and limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Levenberg–Marquardt iterations at most: each of the two starts descends half, the
    /// lower goes on for the other half, and each correction round gets half again (24:
    /// against 12, more commands met on unseen recordings and the held attributes moved
    /// less, at 1.6 times the release's time; docs/benchmarks.md).
    pub max_iterations: usize,
    /// Forward-difference step of the Jacobian (σ).
    pub step: f64,
    /// A position goal's miss that costs one unit (m).
    pub position_tolerance: f64,
    /// An attribute goal's miss that costs one unit (σ of the attribute).
    pub attribute_tolerance: f64,
    /// A held attribute's move that costs one unit (σ).
    pub hold_tolerance: f64,
    /// An exit route's miss per sampled frame that costs one unit (m).
    pub route_tolerance: f64,
    /// The RMS move of the kept positions that costs one unit (m).
    pub keep_rms: f64,
    /// The RMS distance from the path driven before that costs one unit (m), for commands
    /// of timing attributes; 0: the path is not kept.
    pub path_rms: f64,
    /// Frames either side of a dragged frame that are free to move.
    pub free_span: u32,
    /// How many times the kept frames' weight the first second's is (drags).
    pub head_weight: f64,
    /// Weight of the Mahalanobis prior (per σ).
    pub prior: f64,
    /// Coordinates beyond ±range σ hit a wall (inside the ±3 σ the training codes cover,
    /// so that an answer pressed against it is not an extrapolation).
    pub range: f64,
    /// The wall's weight (per σ beyond the range).
    pub wall: f64,
    /// Stop when an iteration lowers the cost by less than this fraction.
    pub tolerance: f64,
    /// What is written of a decode: with a projection, the goals, kept positions and held
    /// attributes are measured on the projected positions and the solve is corrected for
    /// what the projection changes (see [`solve`]).
    pub written: Output,
    /// Rounds of that correction at most.
    pub corrections: usize,
    /// Also solve from the encoder's code of what the goals ask for, where that can be
    /// written down (see [`solve`]); the lower cost wins.
    pub encoder_start: bool,
    /// How far off the road (m, beyond [`Settings::road_slack`] and beyond what the variant
    /// before the edit was off at that frame) costs one unit per sampled frame; 0: the road
    /// is not kept.
    pub road_tolerance: f64,
    /// How far off the drivable lanelets a sampled frame is free to be (m): inside the
    /// 0.5 m the drivable-area masks allow.
    pub road_slack: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            max_iterations: 24,
            step: 0.02,
            position_tolerance: 0.05,
            attribute_tolerance: 0.02,
            hold_tolerance: 0.25,
            route_tolerance: 0.5,
            keep_rms: 0.1,
            path_rms: 0.2,
            free_span: 75,
            head_weight: 3.0,
            prior: 0.01,
            range: 2.75,
            wall: 3.0,
            tolerance: 1e-4,
            written: Output::default(),
            corrections: 3,
            encoder_start: true,
            road_tolerance: 0.1,
            road_slack: 0.25,
        }
    }
}

/// What a solve works on: the model and its spaces, the road, where the decode is placed.
pub struct Context<'a> {
    pub model: &'a Model,
    pub space: &'a LatentSpace,
    pub directions: Option<&'a Directions>,
    pub road: &'a Roundabout,
    /// The window's start pose (the decode's frame in the scene).
    pub pose: StartPose,
    /// Recording frame of the decode's first sample (window start + time shift).
    pub first_frame: i64,
    /// The code the coordinates move (the edit's base).
    pub base: &'a [f32],
    /// The hard limits of the vehicle's class: an attribute command that no drive within
    /// them meets is refused, with why (an arrival earlier than its class can reach the
    /// entry). None: not refused for that reason.
    pub limits: Option<LimitProfile>,
}

/// A solve's answer.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// The move from the base along every stored component (σ).
    pub delta: Vec<f64>,
    /// Iterations run, decodes spent.
    pub iterations: usize,
    pub decodes: usize,
    /// Cost before (on the raw decode) and after (on what is written).
    pub initial_cost: f64,
    pub cost: f64,
    /// The goals on the answer as written ([`Settings::written`]; the caller measures
    /// them again on what it writes).
    pub achieved: Vec<Achieved>,
}

impl<'a> Context<'a> {
    /// Number of coordinates solved for.
    pub fn k(&self) -> usize {
        self.space.k()
    }

    /// Scene positions of the decodes of `deltas`, one batch.
    pub fn decode(&self, deltas: &[Vec<f64>]) -> Result<Vec<Vec<P2>>, InferError> {
        let codes: Vec<Vec<f32>> = deltas
            .iter()
            .map(|d| self.space.shift(self.base, d))
            .collect();
        Ok(self
            .model
            .decode_batch(&codes)?
            .into_iter()
            .map(|r| r.xy.iter().map(|p| self.pose.denormalize(*p)).collect())
            .collect())
    }

    fn sigma(&self, a: Attribute) -> f64 {
        Directions::sigma_of(self.directions, a)
    }

    /// The code the encoder gives scene positions `xy` placed at this decode's pose.
    pub fn encode(&self, xy: &[P2]) -> Result<Vec<f32>, InferError> {
        let w = crate::dataset::windows::Window {
            recording_id: 0,
            location_id: 0,
            track_id: 0,
            class: crate::dataset::Class::Car,
            start_frame: self.first_frame.max(0) as u32,
            pose: self.pose,
            xy: xy.iter().map(|p| self.pose.normalize(*p)).collect(),
        };
        self.model.encode(&w)
    }
}

/// The residual vector's recipe for one problem: goals, what is kept and held.
#[derive(Clone)]
struct Residuals<'c> {
    ctx: &'c Context<'c>,
    goals: Vec<Goal>,
    settings: Settings,
    /// Coordinates of the base (σ), for the prior.
    start: Vec<f64>,
    /// Kept frames (indices into the decode) with their reference positions and weights.
    keep: Vec<(usize, P2, f64)>,
    /// Held attributes with their values before the edit.
    hold: Vec<(Attribute, f64)>,
    /// An exit goal's route template: decode index and target position.
    route: Vec<(usize, P2)>,
    /// The path kept by commands of timing attributes.
    path: Option<KeptPath>,
    /// Sampled frames kept on the road, each with how far off it is free to be.
    road: Vec<(usize, f64)>,
    /// Subtracted from the residual vector: the correction for what the projection
    /// changes (empty: none).
    offset: Vec<f64>,
}

impl<'c> Residuals<'c> {
    fn new(
        ctx: &'c Context<'c>,
        goals: &[Goal],
        reference: &[P2],
        settings: Settings,
    ) -> Result<Residuals<'c>, GoalError> {
        let n = reference.len();
        let first = ctx.first_frame;
        let last = first + n as i64 - 1;
        for g in goals {
            if let Some(frame) = g.frame() {
                if (frame as i64) < first || frame as i64 > last {
                    return Err(GoalError::FrameOutside { frame, first, last });
                }
            }
        }
        let duration = n.saturating_sub(1) as f64 * crate::kbm::DT;
        for g in goals {
            if let Goal::Attribute { attribute, value } = g {
                let (min, max) = attribute.range(duration);
                if !(min..=max).contains(value) {
                    return Err(GoalError::OutOfRange {
                        attribute: *attribute,
                        value: *value,
                        unit: attribute.unit(),
                        why: match attribute {
                            Attribute::Arrival => {
                                format!("an arrival lies within the window, {min:.2}..={max:.2} s")
                            }
                            _ => format!("{attribute} is a magnitude, not negative"),
                        },
                    });
                }
            }
        }
        for g in goals {
            if let Goal::Attribute { attribute, value } = g {
                let limits = ctx.limits.as_ref();
                if let Some(why) = beyond_reach(ctx.road, limits, reference, *attribute, *value) {
                    return Err(GoalError::OutOfRange {
                        attribute: *attribute,
                        value: *value,
                        unit: attribute.unit(),
                        why,
                    });
                }
            }
        }
        let commanded: Vec<Attribute> = goals
            .iter()
            .filter_map(|g| match g {
                Goal::Attribute { attribute, .. } => Some(*attribute),
                _ => None,
            })
            .collect();
        let dragged: Vec<i64> = goals
            .iter()
            .filter_map(|g| match g {
                Goal::Through { frame, .. } => Some(*frame as i64 - first),
                _ => None,
            })
            .collect();
        let retiming = retiming(reference, first, goals);
        let mut path = None;
        let mut keep = Vec::new();
        let mut hold = Vec::new();
        let mut route = Vec::new();
        // An exit: free from the first frame in the ring on, following the route template.
        let mut free_from = n;
        for g in goals {
            if let Goal::Exit { arm } = g {
                let (j0, template) = exit_template(ctx.road, arm, reference)?;
                free_from = free_from.min(j0);
                route = template;
            }
        }
        if commanded.is_empty() {
            let span = settings.free_span as i64;
            let frames: Vec<usize> = (0..n)
                .step_by(5)
                .filter(|&j| j < HEAD || dragged.iter().all(|d| (j as i64 - d).abs() > span))
                .filter(|&j| j < free_from)
                .collect();
            let w = 1.0 / (settings.keep_rms * (frames.len().max(1) as f64).sqrt());
            if retiming {
                // The first second where it was; the rest on the path (its timing free), at
                // the same weight.
                let skip: Vec<std::ops::Range<usize>> = std::iter::once(0..HEAD)
                    .chain(
                        dragged
                            .iter()
                            .map(|&d| (d - span).max(0) as usize..(d + span + 1).max(0) as usize),
                    )
                    .collect();
                path = KeptPath::new(ctx.road, reference, settings.keep_rms, skip, ctx.pose.theta);
            }
            keep = frames
                .into_iter()
                .filter(|&j| !retiming || j < HEAD)
                .map(|j| {
                    (
                        j,
                        reference[j],
                        if j < HEAD {
                            settings.head_weight * w
                        } else {
                            w
                        },
                    )
                })
                .collect();
        } else {
            let before = attributes::measure(ctx.road, reference);
            for a in CONTINUOUS {
                if commanded.contains(&a) || commanded.iter().any(|c| c.coupled(a)) {
                    continue;
                }
                if let Some(v) = before.get(a) {
                    hold.push((a, v));
                }
            }
        }
        Ok(Residuals {
            ctx,
            goals: goals.to_vec(),
            settings,
            start: ctx.space.coords(ctx.base, ctx.k()),
            keep,
            hold,
            route,
            path: path.or_else(|| {
                (settings.path_rms > 0.0
                    && !commanded.is_empty()
                    && commanded.iter().all(|a| a.keeps_path())
                    && goals.iter().all(|g| matches!(g, Goal::Attribute { .. })))
                .then(|| {
                    KeptPath::new(
                        ctx.road,
                        reference,
                        settings.path_rms,
                        Vec::new(),
                        ctx.pose.theta,
                    )
                })
                .flatten()
            }),
            road: on_road(
                ctx.road,
                reference,
                &targets_off_road(ctx.road, ctx.first_frame, goals),
                &settings,
            ),
            offset: Vec::new(),
        })
    }

    /// The same problem with targets measured on `written`, the written form of the
    /// reference: kept positions where it has them, held attributes at its values.
    fn on_written(&self, written: &[P2]) -> Residuals<'c> {
        let values = attributes::measure(self.ctx.road, written);
        Residuals {
            ctx: self.ctx,
            goals: self.goals.clone(),
            settings: self.settings,
            start: self.start.clone(),
            keep: self
                .keep
                .iter()
                .map(|&(j, p, w)| (j, written.get(j).copied().unwrap_or(p), w))
                .collect(),
            hold: self
                .hold
                .iter()
                .map(|&(a, v)| (a, values.get(a).unwrap_or(v)))
                .collect(),
            route: self.route.clone(),
            path: self.path.as_ref().and_then(|p| {
                KeptPath::new(
                    self.ctx.road,
                    written,
                    p.rms,
                    p.skip.clone(),
                    self.ctx.pose.theta,
                )
            }),
            road: on_road(
                self.ctx.road,
                written,
                &targets_off_road(self.ctx.road, self.ctx.first_frame, &self.goals),
                &self.settings,
            ),
            offset: Vec::new(),
        }
    }

    /// Positions (one per frame of `reference`) that meet the goals as written down
    /// directly, for the encoder's start: for one attribute command, the drive retimed
    /// ([`retimed`]) or shifted in the ring ([`shifted_in_ring`]); for an exit, its route
    /// template filled in between its samples and continued straight past its end at its
    /// last speed. None where there is no such guess (drags, several goals).
    fn wanted(&self, reference: &[P2]) -> Option<Vec<P2>> {
        if let [Goal::Attribute { attribute, value }] = self.goals.as_slice() {
            if *attribute == Attribute::Offset {
                return shifted_in_ring(self.ctx.road, reference, *value);
            }
            // The kept path of a timing command; for lat-accel the same, built here.
            let own;
            let path = match &self.path {
                Some(kept) => &kept.path,
                None => {
                    own = KeptPath::new(
                        self.ctx.road,
                        reference,
                        1.0,
                        Vec::new(),
                        self.ctx.pose.theta,
                    )?;
                    &own.path
                }
            };
            return retimed(self.ctx.road, reference, path, *attribute, *value);
        }
        if self.route.len() < 2 {
            return None;
        }
        let n = reference.len();
        let (j0, _) = self.route[0];
        let mut xy: Vec<P2> = reference[..j0].to_vec();
        for w in self.route.windows(2) {
            let ((ja, a), (jb, b)) = (w[0], w[1]);
            for j in ja..jb {
                let t = (j - ja) as f64 / (jb - ja) as f64;
                xy.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            }
        }
        let ((ja, a), (jb, b)) = (
            self.route[self.route.len() - 2],
            self.route[self.route.len() - 1],
        );
        let v = [
            (b[0] - a[0]) / (jb - ja) as f64,
            (b[1] - a[1]) / (jb - ja) as f64,
        ];
        for j in jb..n {
            let t = (j - jb) as f64;
            xy.push([b[0] + t * v[0], b[1] + t * v[1]]);
        }
        (xy.len() == n).then_some(xy)
    }

    /// First residual row of each goal in [`Residuals::eval`]'s vector.
    fn goal_rows(&self) -> Vec<usize> {
        let mut row = 0;
        self.goals
            .iter()
            .map(|g| {
                let r = row;
                row += match g {
                    Goal::Attribute { .. } => 1,
                    Goal::Through { .. } | Goal::Pin { .. } => 2,
                    Goal::Exit { .. } => 2 * self.route.len(),
                };
                r
            })
            .collect()
    }

    /// The residuals of a decode `xy` at coordinates `delta`.
    fn eval(&self, delta: &[f64], xy: &[P2]) -> Vec<f64> {
        let s = &self.settings;
        let mut r = Vec::new();
        let needs_attributes = !self.hold.is_empty()
            || self
                .goals
                .iter()
                .any(|g| matches!(g, Goal::Attribute { .. }));
        let values = needs_attributes.then(|| attributes::measure(self.ctx.road, xy));
        for g in &self.goals {
            match g {
                Goal::Attribute { attribute, value } => {
                    let v = values.as_ref().and_then(|v| v.get(*attribute));
                    let sigma = self.ctx.sigma(*attribute);
                    // Undefined (no ring entry any more, no frames in the ring): as bad
                    // as a miss of UNDEFINED σ, not free.
                    r.push(v.map_or(UNDEFINED / s.attribute_tolerance, |v| {
                        (v - value) / sigma / s.attribute_tolerance
                    }));
                }
                Goal::Through { frame, at } | Goal::Pin { frame, at } => {
                    let j = (*frame as i64 - self.ctx.first_frame) as usize;
                    let p = xy[j.min(xy.len() - 1)];
                    r.push((p[0] - at[0]) / s.position_tolerance);
                    r.push((p[1] - at[1]) / s.position_tolerance);
                }
                Goal::Exit { .. } => {
                    for (j, q) in &self.route {
                        let p = xy[*j];
                        r.push((p[0] - q[0]) / s.route_tolerance);
                        r.push((p[1] - q[1]) / s.route_tolerance);
                    }
                }
            }
        }
        for (j, p0, w) in &self.keep {
            let p = xy[*j];
            r.push(w * (p[0] - p0[0]));
            r.push(w * (p[1] - p0[1]));
        }
        if let Some(path) = &self.path {
            path.residuals(xy, &mut r);
        }
        for &(j, free) in &self.road {
            let off = self.ctx.road.off_road(xy[j]);
            r.push((off - free).max(0.0) / s.road_tolerance);
        }
        for (a, v0) in &self.hold {
            let v = values.as_ref().and_then(|v| v.get(*a));
            let sigma = self.ctx.sigma(*a);
            r.push(v.map_or(UNDEFINED / s.hold_tolerance, |v| {
                (v - v0) / sigma / s.hold_tolerance
            }));
        }
        for (d, c) in delta.iter().zip(&self.start) {
            let z = c + d;
            r.push(s.prior * z);
            r.push(s.wall * (z.abs() - s.range).max(0.0));
        }
        if self.offset.len() == r.len() {
            r.iter_mut().zip(&self.offset).for_each(|(r, c)| *r -= c);
        }
        r
    }
}

/// Why `attribute` = `value` lies beyond what the variant `reference` can reach, if it
/// does: an arrival earlier than [`earliest_arrival`] within the class's hard limits, an
/// offset wider than the ring lanelets it drives (its centre would leave them, and the
/// attribute is measured on them). None where it may be reached.
fn beyond_reach(
    road: &Roundabout,
    limits: Option<&LimitProfile>,
    reference: &[P2],
    attribute: Attribute,
    value: f64,
) -> Option<String> {
    match attribute {
        Attribute::Arrival => {
            let limits = limits?;
            let (earliest, along) = earliest_arrival(road, reference, limits)?;
            (value < earliest).then(|| {
                format!(
                    "the entry lies {along:.0} m along its path; within its class's hard \
                     limits ({:.1} m/s at most, {:.1} m/s² accelerating, {:.1} m/s² across in \
                     the approach's curves, at any speed at the window's start) it arrives at \
                     {earliest:.2} s at the earliest",
                    limits.speed.infeasible,
                    limits.acceleration.infeasible,
                    limits.lateral_acceleration.infeasible
                )
            })
        }
        Attribute::Offset => {
            let widths: Vec<f64> = reference
                .iter()
                .filter_map(|p| Some(road.half_width(road.ring_lanelet_at(*p)?, *p)))
                .collect();
            if widths.len() < attributes::MIN_RING_FRAMES {
                return None;
            }
            let half = widths.iter().sum::<f64>() / widths.len() as f64;
            (value.abs() >= half).then(|| {
                format!(
                    "the ring lanes it drives are {:.2} m wide: a mean offset beyond ±{half:.2} m \
                     puts its centre off them",
                    2.0 * half
                )
            })
        }
        _ => None,
    }
}

/// The earliest time (s from the window's start) at which a vehicle on `reference`'s path
/// can cross the ring's entry within the hard limits `limits`, at any speed at the window's
/// start: as fast as the speed limit and the lateral limit in the path's curves allow,
/// accelerating and braking at their limits in between; and the distance to the entry
/// along the path (m). None for a reference that does not enter.
pub fn earliest_arrival(
    road: &Roundabout,
    reference: &[P2],
    limits: &LimitProfile,
) -> Option<(f64, f64)> {
    let own = attributes::arrival(road, reference)?;
    let n = reference.len();
    if n < 2 {
        return None;
    }
    let x = own / crate::kbm::DT;
    let k = (x.floor() as usize).min(n - 2);
    let t = (x - k as f64).clamp(0.0, 1.0);
    let (a, b) = (reference[k], reference[k + 1]);
    let mut pts = reference[..=k].to_vec();
    pts.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
    let Some(pts) = geometry::resample(&pts, 0.5) else {
        // It stands at the entry.
        return Some((0.0, 0.0));
    };
    let m = pts.len();
    let step = geometry::dist(pts[0], pts[1]).max(1e-6);
    // Curvature of the circle through points 5 m either side: a decode's jitter is no
    // curve to slow for.
    let w = ((5.0 / step).round() as usize).max(1);
    let top = limits.speed.infeasible;
    let mut v: Vec<f64> = (0..m)
        .map(|i| {
            let (p, q, r) = (pts[i.saturating_sub(w)], pts[i], pts[(i + w).min(m - 1)]);
            let cross = (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]);
            let sides = geometry::dist(p, q) * geometry::dist(q, r) * geometry::dist(p, r);
            let kappa = if sides > 1e-9 {
                2.0 * cross.abs() / sides
            } else {
                0.0
            };
            if kappa > 1e-6 {
                top.min((limits.lateral_acceleration.infeasible / kappa).sqrt())
            } else {
                top
            }
        })
        .collect();
    for i in (0..m - 1).rev() {
        v[i] = v[i].min((v[i + 1].powi(2) + 2.0 * limits.braking.infeasible * step).sqrt());
    }
    for i in 1..m {
        v[i] = v[i].min((v[i - 1].powi(2) + 2.0 * limits.acceleration.infeasible * step).sqrt());
    }
    let time = v.windows(2).map(|p| 2.0 * step / (p[0] + p[1])).sum();
    Some((time, step * (m - 1) as f64))
}

/// Every 5th frame of `reference`, each with how far off the road it is free to be: the
/// slack, or as far as `reference` is off there (a variant is not asked to be more on the
/// road than the one it edits); free within [`Settings::free_span`] frames of a position
/// goal whose target is off the road (a point dragged onto the verge is asked for there,
/// and so is the way onto it).
/// `asked`: each position goal's decode index and how far its target is off the road.
/// Empty with the road not kept.
fn on_road(
    road: &Roundabout,
    reference: &[P2],
    asked: &[(i64, f64)],
    settings: &Settings,
) -> Vec<(usize, f64)> {
    if settings.road_tolerance <= 0.0 {
        return Vec::new();
    }
    let span = settings.free_span as i64;
    (0..reference.len())
        .step_by(5)
        .map(|j| {
            let near = asked
                .iter()
                .any(|(d, off)| (j as i64 - d).abs() <= span && *off > settings.road_slack);
            let own = road.off_road(reference[j]).max(settings.road_slack);
            (j, if near { f64::INFINITY } else { own })
        })
        .collect()
}

/// Each position goal's decode index (the decode's first sample is recording frame
/// `first_frame`) and how far off the road its target lies.
fn targets_off_road(road: &Roundabout, first_frame: i64, goals: &[Goal]) -> Vec<(i64, f64)> {
    goals
        .iter()
        .filter_map(|g| match g {
            Goal::Through { frame, at } | Goal::Pin { frame, at } => {
                Some((*frame as i64 - first_frame, road.off_road(*at)))
            }
            _ => None,
        })
        .collect()
}

/// The path a timing command keeps: the reference's polyline, continued past its end
/// along the lanes it is on (a faster car drives on further; at the reference's own
/// lateral offset) for [`KeptPath::AHEAD`] m, then straight, where the weight fades to 0
/// over [`KeptPath::FADE`] m.
#[derive(Clone)]
struct KeptPath {
    path: Path,
    /// Where the fade starts (m along `path`).
    fade_from: f64,
    /// Weight per sampled frame.
    w: f64,
    /// Sampled frames.
    frames: usize,
    /// The RMS distance that costs one unit (m).
    rms: f64,
    /// Decode frames not kept on the path (a drag's free span, the first second).
    skip: Vec<std::ops::Range<usize>>,
}

impl KeptPath {
    /// How far the kept path goes on along the lanes past the reference's end (m): a
    /// +2 σ speed command drives about 70 m further in a 14 s window.
    const AHEAD: f64 = 90.0;
    const FADE: f64 = 15.0;
    const SPACING: f64 = 0.5;

    /// For a reference that hardly moves (a car standing in a queue) the path is the lanes
    /// ahead of where it stands, facing `heading` (rad, the window's start pose): where a
    /// faster car would drive on. None where no drivable lane is under it.
    fn new(
        road: &Roundabout,
        reference: &[P2],
        rms: f64,
        skip: Vec<std::ops::Range<usize>>,
        heading: f64,
    ) -> Option<KeptPath> {
        let moved = geometry::resample(reference, Self::SPACING).filter(|pts| {
            pts.windows(2)
                .map(|w| geometry::dist(w[0], w[1]))
                .sum::<f64>()
                >= 2.0
        });
        let (mut pts, length, heading) = match moved {
            Some(pts) => {
                let length: f64 = pts.windows(2).map(|w| geometry::dist(w[0], w[1])).sum();
                let (a, b) = (pts[pts.len() - 2], pts[pts.len() - 1]);
                (pts, length, (b[1] - a[1]).atan2(b[0] - a[0]))
            }
            None => (vec![*reference.first()?], 0.0, heading),
        };
        let b = pts[pts.len() - 1];
        let mut ahead = 0.0;
        if let Some(lanes) = road.lanes_ahead(b, heading, Self::AHEAD) {
            let foot = lanes.project(b, 0.0, f64::INFINITY);
            let end = (foot.s + Self::AHEAD).min(lanes.length());
            let mut s = foot.s + Self::SPACING;
            while s <= end {
                let (q, h, _) = lanes.sample(s);
                pts.push([q[0] - foot.lateral * h.sin(), q[1] + foot.lateral * h.cos()]);
                s += Self::SPACING;
            }
            ahead = end - foot.s;
        }
        if pts.len() < 2 {
            return None;
        }
        let (a, b) = (pts[pts.len() - 2], pts[pts.len() - 1]);
        let d = geometry::dist(a, b);
        if d > 1e-9 {
            let u = [(b[0] - a[0]) / d, (b[1] - a[1]) / d];
            for i in 1..=(Self::FADE / Self::SPACING) as usize {
                let t = i as f64 * Self::SPACING;
                pts.push([b[0] + t * u[0], b[1] + t * u[1]]);
            }
        }
        let frames = reference.len().div_ceil(5);
        let kept = (0..reference.len())
            .step_by(5)
            .filter(|j| !skip.iter().any(|r| r.contains(j)))
            .count();
        Some(KeptPath {
            path: Path::from_samples(pts),
            fade_from: length + ahead,
            w: 1.0 / (rms * (kept.max(1) as f64).sqrt()),
            frames,
            rms,
            skip,
        })
    }

    /// Pushes the signed distance of every 5th frame of `xy` from the path, weighted.
    fn residuals(&self, xy: &[P2], r: &mut Vec<f64>) {
        // The foot moves on along the path with the frames: search near the last one.
        let mut s = 0.0f64;
        for j in (0..xy.len()).step_by(5).take(self.frames) {
            let foot = self.path.project(xy[j], (s - 3.0).max(0.0), s + 25.0);
            s = foot.s;
            let fade = (1.0 - (s - self.fade_from).max(0.0) / Self::FADE).max(0.0);
            let kept = !self.skip.iter().any(|r| r.contains(&j));
            r.push(if kept {
                self.w * fade * foot.lateral
            } else {
                0.0
            });
        }
        for _ in xy.len().div_ceil(5)..self.frames {
            r.push(0.0);
        }
    }
}

/// `reference` driven along `path` (its own, continued along the lanes, then straight on)
/// at a uniformly scaled pace that meets a `speed`, `arrival`, `decel` or `lat-accel`
/// command: the positions such a command asks for, for the encoder's guess. None for other
/// attributes.
fn retimed(
    road: &Roundabout,
    reference: &[P2],
    path: &Path,
    attribute: Attribute,
    value: f64,
) -> Option<Vec<P2>> {
    let measured = attributes::measure(road, reference);
    let v0 = measured.get(attribute)?;
    if attribute == Attribute::Arrival {
        return rearrived(road, reference, path, v0, value);
    }
    // The pace factor a first guess; then calibrated on what it gives.
    let f = match attribute {
        Attribute::Speed if v0 > 0.1 => Some(value / v0),
        // On the same path at a scaled pace, accelerations scale with its square.
        Attribute::Decel | Attribute::LatAccel if v0 > 0.05 && value > 0.0 => {
            Some((value / v0).sqrt())
        }
        _ => None,
    };
    let mut s = 0.0f64;
    let feet: Vec<f64> = reference
        .iter()
        .map(|p| {
            s = path.project(*p, (s - 3.0).max(0.0), s + 25.0).s;
            s
        })
        .collect();
    let s0 = feet[0];
    let drive = |f: f64| -> Vec<P2> {
        feet.iter()
            .zip(reference)
            .map(|(&sk, r)| {
                // The lateral offset from the path is kept as it was.
                let (p, h, _) = path.sample(sk);
                let (dx, dy) = (r[0] - p[0], r[1] - p[1]);
                let lateral = dy * h.cos() - dx * h.sin();
                beside_path(path, s0 + f * (sk - s0), lateral)
            })
            .collect()
    };
    let scaled = f.and_then(|f| {
        calibrated(road, attribute, value, f, drive, |f| {
            (0.1..=5.0).contains(&f)
        })
    });
    let miss = |xy: &[P2]| {
        attributes::measure(road, xy)
            .get(attribute)
            .map_or(f64::INFINITY, |v| (v - value).abs())
    };
    let close = 0.05 * value.abs().max(0.1);
    // A car creeping below 1.5 m/s has no curves to scale: the lateral acceleration a
    // faster creep meets is its decode's wiggles, which the projection takes out.
    let slow = measured.speed < 1.5;
    let creeps = attribute == Attribute::LatAccel && slow;
    if !creeps && scaled.as_ref().is_some_and(|xy| miss(xy) <= close)
        || !matches!(attribute, Attribute::Speed | Attribute::LatAccel)
    {
        return scaled;
    }
    // A car that hardly moves (standing in a queue) scales to one that hardly moves: it
    // drives on instead, its own progress plus `c` m/s along the path (for `speed` a mean
    // `c` higher; for `lat-accel` the pace through the lanes' curves).
    let c0 = match attribute {
        Attribute::Speed => value - v0,
        // v² κ on a ring of about 20 m radius, less the pace it has.
        _ => (20.0 * value).sqrt() - measured.speed,
    };
    let lateral = |sk: f64, r: &P2| {
        let (p, h, _) = path.sample(sk);
        let (dx, dy) = (r[0] - p[0], r[1] - p[1]);
        dy * h.cos() - dx * h.sin()
    };
    // A creeping car's own sideways wiggles are not driven on: it keeps where it stood
    // across the lane.
    let first = lateral(feet[0], &reference[0]);
    let on = |c: f64| -> Vec<P2> {
        feet.iter()
            .zip(reference)
            .enumerate()
            .map(|(k, (&sk, r))| {
                let d = if slow { first } else { lateral(sk, r) };
                beside_path(path, sk + c * k as f64 * crate::kbm::DT, d)
            })
            .collect()
    };
    // Where the drive on reaches a tight curve the value jumps with `c`: the closest of a
    // coarse scan (every 0.25 m/s up to 12) is where the secant steps start.
    let start = (1..=48)
        .map(|i| 0.25 * i as f64)
        .map(|c| (c, miss(&on(c))))
        .chain(std::iter::once((c0.max(0.1), miss(&on(c0.max(0.1))))))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(c0.max(0.1), |(c, _)| c);
    let driven = calibrated(road, attribute, value, start, on, |c| {
        (0.0..=20.0).contains(&c)
    });
    match (scaled.filter(|_| !creeps), driven) {
        (Some(a), Some(b)) => Some(if miss(&b) < miss(&a) { b } else { a }),
        (a, b) => a.or(b),
    }
}

/// The point `lateral` m left of `path` at arc length `s`, the path continued straight on
/// past its end.
fn beside_path(path: &Path, s: f64, lateral: f64) -> P2 {
    let end = path.length();
    let (q, h) = if s <= end {
        let (q, h, _) = path.sample(s);
        (q, h)
    } else {
        let (pe, he, _) = path.sample(end);
        (
            [pe[0] + (s - end) * he.cos(), pe[1] + (s - end) * he.sin()],
            he,
        )
    };
    [q[0] - lateral * h.sin(), q[1] + lateral * h.cos()]
}

/// `reference` (arriving at `own` s) arriving at `value` s instead: its approach driven at
/// the pace that gets it to the entry then, easing back to its own pace over the 3.2 s
/// before the entry, and from there on the drive it had, later or earlier. A later
/// arrival is a slower approach, not a slower ring (a uniform pace would also scale the
/// ring's lateral acceleration with its square, which the command holds). Beyond the
/// window's end it drives on along `path` at its last pace.
fn rearrived(
    road: &Roundabout,
    reference: &[P2],
    path: &Path,
    own: f64,
    value: f64,
) -> Option<Vec<P2>> {
    /// Half the frames over which the pace eases from the approach's to its own (1.6 s;
    /// measured with 0.5, 1, 1.6 and 2.4 s: arrival lines 80.0, 80.4, 87.0, 82.2 %, edits
    /// on the road 80.7, 84.3, 85.8, 89.3 %; docs/benchmarks.md).
    const EASE: f64 = 40.0;
    let n = reference.len();
    if n < 3 || own <= 0.0 || value <= 0.0 {
        return None;
    }
    let mut s = 0.0f64;
    let (feet, lateral): (Vec<f64>, Vec<f64>) = reference
        .iter()
        .map(|p| {
            let f = path.project(*p, (s - 3.0).max(0.0), s + 25.0);
            s = f.s;
            (f.s, f.lateral)
        })
        .unzip();
    let last = (feet[n - 1] - feet[n - 2]).max(0.0);
    // The reference's foot and offset at a fractional frame, driven on beyond its end.
    let at = |tau: f64| -> (f64, f64) {
        if tau >= (n - 1) as f64 {
            return (feet[n - 1] + (tau - (n - 1) as f64) * last, lateral[n - 1]);
        }
        let (k, t) = (tau.floor() as usize, tau.fract());
        (
            feet[k] + t * (feet[k + 1] - feet[k]),
            lateral[k] + t * (lateral[k + 1] - lateral[k]),
        )
    };
    let own_frame = own / crate::kbm::DT;
    // x: the frame the approach's pace aims the entry at (calibrated to the asked time).
    let drive = |x: f64| -> Vec<P2> {
        let pace = own_frame / x;
        let mut tau = 0.0f64;
        (0..n)
            .map(|k| {
                let (sk, lat) = at(tau);
                let e = ((k as f64 - (x - 2.0 * EASE)) / (2.0 * EASE)).clamp(0.0, 1.0);
                let ease = e * e * (3.0 - 2.0 * e);
                tau += pace + (1.0 - pace) * ease;
                beside_path(path, sk, lat)
            })
            .collect()
    };
    calibrated(
        road,
        Attribute::Arrival,
        value,
        value / crate::kbm::DT,
        drive,
        |x| x >= 1.0 && own_frame / x <= 5.0 && own_frame / x >= 0.2,
    )
}

/// The positions `make(x)` whose `attribute` is nearest `value`, from a first guess `x`
/// refined by secant steps (four measurements at most); None where `x` leaves `ok` at once
/// or the attribute is undefined.
fn calibrated(
    road: &Roundabout,
    attribute: Attribute,
    value: f64,
    mut x: f64,
    make: impl Fn(f64) -> Vec<P2>,
    ok: impl Fn(f64) -> bool,
) -> Option<Vec<P2>> {
    let mut last: Option<(f64, f64)> = None;
    let mut best: Option<(f64, Vec<P2>)> = None;
    for _ in 0..4 {
        if !ok(x) {
            break;
        }
        let xy = make(x);
        let got = attributes::measure(road, &xy).get(attribute)?;
        let miss = got - value;
        if best.as_ref().is_none_or(|(m, _)| miss.abs() < m.abs()) {
            best = Some((miss, xy));
        }
        let next = match last {
            Some((x1, m1)) if (miss - m1).abs() > 1e-9 => x - miss * (x - x1) / (miss - m1),
            Some(_) => break,
            // A second probe for the first secant.
            None => x + 0.1 * x.abs().max(0.1),
        };
        last = Some((x, miss));
        if miss.abs() < 1e-3 * value.abs().max(1.0) {
            break;
        }
        x = next;
    }
    best.map(|(_, xy)| xy)
}

/// `reference` moved sideways over its frames in the ring (fading in and out over
/// [`RING_FADE`] frames) so that its `offset` is `value`: the positions an offset command
/// asks for, for the encoder's guess.
fn shifted_in_ring(road: &Roundabout, reference: &[P2], value: f64) -> Option<Vec<P2>> {
    let d = value - attributes::measure(road, reference).offset?;
    let n = reference.len();
    let ring: Vec<bool> = reference
        .iter()
        .map(|p| road.ring_lanelet_at(*p).is_some())
        .collect();
    // Distance (frames) to the nearest frame in the ring.
    let mut near = vec![usize::MAX; n];
    let mut last = None;
    for k in 0..n {
        if ring[k] {
            last = Some(k);
        }
        if let Some(l) = last {
            near[k] = k - l;
        }
    }
    last = None;
    for k in (0..n).rev() {
        if ring[k] {
            last = Some(k);
        }
        if let Some(l) = last {
            near[k] = near[k].min(l - k);
        }
    }
    let shift = |d: f64| -> Vec<P2> {
        (0..n)
            .map(|k| {
                let w = if near[k] >= RING_FADE {
                    0.0
                } else {
                    0.5 + 0.5 * (std::f64::consts::PI * near[k] as f64 / RING_FADE as f64).cos()
                };
                let (a, b) = (
                    reference[k.saturating_sub(2)],
                    reference[(k + 2).min(n - 1)],
                );
                let p = reference[k];
                if w == 0.0 || geometry::dist(a, b) < 1e-3 {
                    return p;
                }
                let h = (b[1] - a[1]).atan2(b[0] - a[0]);
                [p[0] - w * d * h.sin(), p[1] + w * d * h.cos()]
            })
            .collect()
    };
    calibrated(road, Attribute::Offset, value, d, shift, |d| d.abs() <= 5.0)
}

/// An offset command's guess fades in and out over this many frames around the ring.
const RING_FADE: usize = 38;

/// Whether `goals` retime the variant `reference` (its first frame `first`, a recording
/// frame): a drag mostly along the path asks the car to be there earlier or later, so the
/// rest keeps its path, not its timing (a drag counts as along where its move along the
/// path is larger than across it); an exit asked reshapes instead.
pub fn retiming(reference: &[P2], first: i64, goals: &[Goal]) -> bool {
    !goals.iter().any(|g| matches!(g, Goal::Exit { .. }))
        && goals.iter().any(|g| match g {
            Goal::Through { frame, at } => {
                retimes(reference, (*frame as i64 - first).max(0) as usize, *at)
            }
            _ => false,
        })
}

/// Whether a drag of decode frame `j` of `reference` to `at` is mostly along the path
/// (a retiming: be there earlier or later) rather than across it (a reshaping).
fn retimes(reference: &[P2], j: usize, at: P2) -> bool {
    let n = reference.len();
    if n < 2 {
        return false;
    }
    let j = j.min(n - 1);
    let (a, b) = (
        reference[j.saturating_sub(2)],
        reference[(j + 2).min(n - 1)],
    );
    let d = geometry::dist(a, b);
    if d < 1e-6 {
        return false; // standing: no direction along
    }
    let u = [(b[0] - a[0]) / d, (b[1] - a[1]) / d];
    let p = reference[j];
    let m = [at[0] - p[0], at[1] - p[1]];
    let along = m[0] * u[0] + m[1] * u[1];
    let across = m[1] * u[0] - m[0] * u[1];
    along.abs() > across.abs()
}

fn cost(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum()
}

/// A linearisation of one problem at one point, owning what it needs: what a drag reuses
/// for every mouse move (only position targets move, so the Jacobian and every other
/// residual stay).
#[derive(Debug, Clone)]
pub struct Linearization {
    goals: Vec<Goal>,
    /// First residual row of each goal.
    rows: Vec<usize>,
    delta: Vec<f64>,
    /// The decode at `delta`.
    xy: Vec<P2>,
    first_frame: i64,
    position_tolerance: f64,
    attribute_tolerance: f64,
    /// The attributes at the point and each attribute's σ (attribute goals' rows).
    values: attributes::Values,
    sigmas: [f64; 5],
    residuals: Vec<f64>,
    jacobian: DMatrix<f64>,
    /// Where the coordinates are from the latent mean (σ) at the edit's base, and the
    /// wall's edge ([`Settings::range`]): a step stops there.
    start: Vec<f64>,
    range: f64,
    /// Decodes spent building it.
    pub decodes: usize,
}

impl Linearization {
    /// Linearises the problem `goals` at `delta` (the edit's coordinates now, whose decode
    /// `reference` is what the keep-the-rest term keeps).
    pub fn new(
        ctx: &Context,
        goals: &[Goal],
        delta: &[f64],
        reference: &[P2],
        settings: Settings,
    ) -> Result<Linearization, GoalError> {
        let res = Residuals::new(ctx, goals, reference, settings)?;
        let (jacobian, residuals, xy, decodes) = jacobian(&res, delta)?;
        Ok(Linearization {
            values: attributes::measure(ctx.road, &xy),
            sigmas: CONTINUOUS.map(|a| ctx.sigma(a)),
            attribute_tolerance: settings.attribute_tolerance,
            rows: res.goal_rows(),
            goals: goals.to_vec(),
            delta: delta.to_vec(),
            xy,
            first_frame: ctx.first_frame,
            position_tolerance: settings.position_tolerance,
            residuals,
            jacobian,
            start: res.start.clone(),
            range: settings.range,
            decodes,
        })
    }

    /// The goals it was built for.
    pub fn goals(&self) -> &[Goal] {
        &self.goals
    }

    /// The coordinates it was built at.
    pub fn delta(&self) -> &[f64] {
        &self.delta
    }

    /// One damped Gauss–Newton step from the linearisation point towards `goals` (those it
    /// was built for, with position targets and attribute values moved): the new
    /// coordinates, without decoding. No coordinate goes beyond the wall
    /// ([`Settings::range`]), or, one already beyond it, further out: the linear model
    /// holds only near its point, and a command it cannot meet (an arrival seconds
    /// earlier) would otherwise step dozens of σ into codes the decoder has never seen.
    pub fn step(&self, goals: &[Goal]) -> Vec<f64> {
        let mut r = self.residuals.clone();
        for (g, &row) in goals.iter().zip(&self.rows) {
            match g {
                Goal::Through { frame, at } | Goal::Pin { frame, at } => {
                    let j = (*frame as i64 - self.first_frame).clamp(0, self.xy.len() as i64 - 1);
                    let p = self.xy[j as usize];
                    r[row] = (p[0] - at[0]) / self.position_tolerance;
                    r[row + 1] = (p[1] - at[1]) / self.position_tolerance;
                }
                Goal::Attribute { attribute, value } => {
                    if let Some(v) = self.values.get(*attribute) {
                        r[row] =
                            (v - value) / self.sigmas[attribute.index()] / self.attribute_tolerance;
                    }
                }
                Goal::Exit { .. } => {}
            }
        }
        let mut d = self.delta.clone();
        if let Some(step) = lm_step(&self.jacobian, &r, 1e-2) {
            for ((a, b), c) in d.iter_mut().zip(step.iter()).zip(&self.start) {
                let edge = self.range.max((c + *a).abs());
                *a = (c + *a + b).clamp(-edge, edge) - c;
            }
        }
        d
    }
}

/// The Jacobian's value: the matrix, the residuals and the decode at the point, and the
/// decodes spent.
type Jacobian = (DMatrix<f64>, Vec<f64>, Vec<P2>, usize);

/// Forward-difference Jacobian of the residuals at `delta`.
fn jacobian(res: &Residuals, delta: &[f64]) -> Result<Jacobian, GoalError> {
    let k = delta.len();
    let h = res.settings.step;
    let mut batch = Vec::with_capacity(k + 1);
    batch.push(delta.to_vec());
    for i in 0..k {
        let mut d = delta.to_vec();
        d[i] += h;
        batch.push(d);
    }
    let mut xy = res.ctx.decode(&batch)?;
    let r0 = res.eval(delta, &xy[0]);
    let mut j = DMatrix::<f64>::zeros(r0.len(), k);
    for i in 0..k {
        let ri = res.eval(&batch[i + 1], &xy[i + 1]);
        for (row, (a, b)) in ri.iter().zip(&r0).enumerate() {
            j[(row, i)] = (a - b) / h;
        }
    }
    Ok((j, r0, xy.swap_remove(0), k + 1))
}

/// The damped Gauss–Newton step (Levenberg–Marquardt, Marquardt's scaling).
fn lm_step(j: &DMatrix<f64>, r: &[f64], mu: f64) -> Option<DVector<f64>> {
    let rv = DVector::from_column_slice(r);
    let mut a = j.transpose() * j;
    let g = j.transpose() * rv;
    for i in 0..a.nrows() {
        a[(i, i)] += mu * (a[(i, i)] + 1e-6);
    }
    a.cholesky().map(|c| -c.solve(&g))
}

/// Solves for `goals` from the coordinates `delta0` (the edit now), keeping what its
/// decode `reference` has outside the edited span.
pub fn solve(
    ctx: &Context,
    goals: &[Goal],
    delta0: &[f64],
    reference: &[P2],
    settings: Settings,
) -> Result<Solution, GoalError> {
    let res = Residuals::new(ctx, goals, reference, settings)?;
    let mut delta = delta0.to_vec();
    // A first guess along the conditional directions for attributes with a line.
    let mut decodes = 0;
    let mut xy = ctx.decode(std::slice::from_ref(&delta))?.remove(0);
    decodes += 1;
    let mut r = res.eval(&delta, &xy);
    let initial_cost = cost(&r);
    if let Some(dirs) = ctx.directions {
        let before = attributes::measure(ctx.road, &xy);
        let mut guess = delta.clone();
        for g in goals {
            if let Goal::Attribute { attribute, value } = g {
                if let (Some(f), Some(v)) = (dirs.get(*attribute), before.get(*attribute)) {
                    if f.linear {
                        let t = (value - v) / f.gain;
                        guess
                            .iter_mut()
                            .zip(&f.direction)
                            .for_each(|(d, n)| *d += t * n);
                    }
                }
            }
        }
        if guess != delta {
            let gx = ctx.decode(std::slice::from_ref(&guess))?.remove(0);
            decodes += 1;
            let gr = res.eval(&guess, &gx);
            if cost(&gr) < cost(&r) {
                (delta, xy, r) = (guess, gx, gr);
            }
        }
    }
    let mut iterations = 0;
    // What is written of a decode, and the problem measured on it (with a projection
    // and its corrections; see below).
    let projected = match settings.written {
        Output::Projected(ps) if settings.corrections > 0 => Some(ps),
        _ => None,
    };
    let frame0 = ctx.first_frame.max(0) as u32;
    let project = |xy: &[P2]| -> Option<Vec<P2>> {
        projection::project(xy, frame0, projected.as_ref()?)
            .ok()
            .map(|p| p.states.iter().map(|s| [s.x, s.y]).collect())
    };
    let res_w = project(reference).map(|w| res.on_written(&w));
    // A second start from the encoder: the code of positions that meet the goals as
    // written down directly (an exit's route, a retimed or shifted drive). Both starts
    // descend half the iterations, the lower (near a tie: the lower as written) goes on
    // for the other half (measured: as good as two whole solves, at 1.5 times the
    // iterations of one).
    let wanted = res.wanted(reference).filter(|_| settings.encoder_start);
    // The start not taken on (a fallback for an answer that cannot be written).
    let mut unchosen: Option<Point> = None;
    let half = settings.max_iterations.div_ceil(2);
    let first = if wanted.is_some() {
        half
    } else {
        settings.max_iterations
    };
    (delta, xy, r) = descend(
        ctx,
        &res,
        (delta, xy, r),
        first,
        &mut iterations,
        &mut decodes,
    )?;
    if let Some(wanted) = wanted {
        let code = ctx.encode(&wanted)?;
        let base = ctx.space.coords(ctx.base, ctx.k());
        let guess: Vec<f64> = ctx
            .space
            .coords(&code, ctx.k())
            .iter()
            .zip(&base)
            .map(|(c, b)| c - b)
            .collect();
        let gx = ctx.decode(std::slice::from_ref(&guess))?.remove(0);
        decodes += 1;
        let gr = res.eval(&guess, &gx);
        let other = descend(
            ctx,
            &res,
            (guess, gx, gr),
            half,
            &mut iterations,
            &mut decodes,
        )?;
        // Near a tie the two starts' answers are compared as written (where it is
        // projected): raw costs within a factor [`TIE`] can write very differently (a raw
        // decode's wiggles meet a lateral acceleration that the projection takes out).
        // Further apart the raw cost decides: the rounds below correct the raw answer
        // for the projection (measured: deciding every time on what is written moved the
        // held attributes more, docs/benchmarks.md).
        let written_cost = |p: &Point| -> Option<f64> {
            let w = project(&p.1)?;
            Some(cost(&res_w.as_ref()?.eval(&p.0, &w)))
        };
        let here = (delta, xy, r);
        let (raw_other, raw_here) = (cost(&other.2), cost(&here.2));
        let near = raw_other.max(raw_here) <= TIE * raw_other.min(raw_here);
        let better = match (written_cost(&other), written_cost(&here)) {
            (Some(a), Some(b)) if near => a < b,
            // Only one of them can be written (the other's projection does not converge).
            (Some(_), None) => true,
            (None, Some(_)) => false,
            _ => raw_other < raw_here,
        };
        let (chosen, other) = if better { (other, here) } else { (here, other) };
        (delta, xy, r) = chosen;
        unchosen = Some(other);
        (delta, xy, r) = descend(
            ctx,
            &res,
            (delta, xy, r),
            settings.max_iterations - half,
            &mut iterations,
            &mut decodes,
        )?;
    }
    let sigma = |a: Attribute| ctx.sigma(a);
    let mut on_written = None;
    // What is written of the answer (projected once here, used by the first round below).
    let mut written = res_w.as_ref().and_then(|_| project(&xy));
    if res_w.is_some() && written.is_none() {
        // The answer cannot be written (its projection does not converge): the other
        // start's answer where it can be, else the edit as it was, its goals reported as
        // missed. Never an answer that only fails later, when it is generated.
        (delta, xy, r) = match unchosen.filter(|p| project(&p.1).is_some()) {
            Some(p) => p,
            None => {
                let d = delta0.to_vec();
                let x = ctx.decode(std::slice::from_ref(&d))?.remove(0);
                decodes += 1;
                let e = res.eval(&d, &x);
                (d, x, e)
            }
        };
        written = project(&xy);
    }
    let corrections = settings.corrections;
    if let Some(res_w) = &res_w {
        // The same problem measured on what is written; the raw problem is shifted
        // by the difference at each answer (what the projection changes there,
        // taken as locally constant) and solved again, a few rounds, best kept.
        let mut shifted = res.clone();
        // The best answer so far: its cost on what is written, its coordinates, its
        // raw decode and what is written of it.
        let mut best: Option<Best> = None;
        for round in 0..=corrections {
            let w = if round == 0 {
                written.take()
            } else {
                project(&xy)
            };
            let Some(w) = w else { break };
            let rw = res_w.eval(&delta, &w);
            let cw = cost(&rw);
            if best.as_ref().is_none_or(|b| cw < b.cost) {
                best = Some(Best {
                    cost: cw,
                    delta: delta.clone(),
                    xy: xy.clone(),
                    written: w.clone(),
                });
            }
            let met = achieved(goals, &w, ctx.first_frame, ctx.road, &sigma)
                .iter()
                .all(|a| a.met);
            if met || round == corrections {
                break;
            }
            let raw = res.eval(&delta, &xy);
            shifted.offset = raw.iter().zip(&rw).map(|(a, b)| a - b).collect();
            (delta, xy, r) = descend(
                ctx,
                &shifted,
                (delta, xy, rw),
                settings.max_iterations.div_ceil(2),
                &mut iterations,
                &mut decodes,
            )?;
        }
        if let Some(b) = best {
            (delta, xy) = (b.delta, b.xy);
            on_written = Some((b.cost, b.written));
        }
    }
    let (final_cost, measured) = match &on_written {
        Some((c, w)) => (*c, w.as_slice()),
        None => (cost(&r), xy.as_slice()),
    };
    Ok(Solution {
        achieved: achieved(goals, measured, ctx.first_frame, ctx.road, &sigma),
        delta,
        iterations,
        decodes,
        initial_cost,
        cost: final_cost,
    })
}

/// Raw costs within this factor of each other are a near tie between the two starts,
/// decided on what is written (measured against always and never: docs/benchmarks.md).
pub const TIE: f64 = 2.0;

/// A correction round's answer (see [`solve`]).
struct Best {
    cost: f64,
    delta: Vec<f64>,
    xy: Vec<P2>,
    written: Vec<P2>,
}

/// A point of a solve: coordinates, their decode and its residuals.
type Point = (Vec<f64>, Vec<P2>, Vec<f64>);

/// Levenberg–Marquardt from `point` on `res`, at most `max_iterations` iterations (counted
/// into `iterations`, decodes into `decodes`).
fn descend(
    ctx: &Context,
    res: &Residuals,
    point: Point,
    max_iterations: usize,
    iterations: &mut usize,
    decodes: &mut usize,
) -> Result<Point, GoalError> {
    let (mut delta, mut xy, mut r) = point;
    let mut mu = 1e-3;
    for _ in 0..max_iterations {
        *iterations += 1;
        let (j, r0, x0, n) = jacobian(res, &delta)?;
        *decodes += n;
        (r, xy) = (r0, x0);
        let c0 = cost(&r);
        let mut improved = false;
        for _ in 0..8 {
            let Some(step) = lm_step(&j, &r, mu) else {
                mu *= 10.0;
                continue;
            };
            // A trust region: a longer step is damped more (which turns it towards the
            // gradient) before it is tried, a decode saved per refusal.
            let mut step = step;
            for _ in 0..20 {
                if step.norm() <= MAX_STEP {
                    break;
                }
                mu *= 4.0;
                match lm_step(&j, &r, mu) {
                    Some(s) => step = s,
                    None => break,
                }
            }
            if step.norm() > MAX_STEP {
                step *= MAX_STEP / step.norm();
            }
            let trial: Vec<f64> = delta.iter().zip(step.iter()).map(|(a, b)| a + b).collect();
            let tx = ctx.decode(std::slice::from_ref(&trial))?.remove(0);
            *decodes += 1;
            let tr = res.eval(&trial, &tx);
            if cost(&tr) < c0 {
                (delta, xy, r) = (trial, tx, tr);
                mu = (mu / 3.0).max(1e-7);
                improved = true;
                break;
            }
            mu *= 4.0;
        }
        let c1 = cost(&r);
        if !improved || c0 - c1 < res.settings.tolerance * c0 || c1 < 1e-6 {
            break;
        }
    }
    Ok((delta, xy, r))
}

/// How `goals` are met by positions `xy` whose first sample is recording frame
/// `first_frame`; `sigma` gives each attribute's σ (what "met" is measured in).
pub fn achieved(
    goals: &[Goal],
    xy: &[P2],
    first_frame: i64,
    road: &Roundabout,
    sigma: &dyn Fn(Attribute) -> f64,
) -> Vec<Achieved> {
    let values = attributes::measure(road, xy);
    goals
        .iter()
        .map(|g| match g {
            Goal::Attribute { attribute, value } => {
                let v = values.get(*attribute);
                let residual = v.map(|v| (v - value).abs());
                Achieved {
                    goal: g.clone(),
                    value: v,
                    residual,
                    exit: None,
                    met: residual.is_some_and(|e| e <= MET_SIGMA * sigma(*attribute)),
                }
            }
            Goal::Through { frame, at } | Goal::Pin { frame, at } => {
                let j = *frame as i64 - first_frame;
                let d = (j >= 0 && (j as usize) < xy.len()).then(|| {
                    let p = xy[j as usize];
                    (p[0] - at[0]).hypot(p[1] - at[1])
                });
                Achieved {
                    goal: g.clone(),
                    value: d,
                    residual: d,
                    exit: None,
                    met: d.is_some_and(|d| d <= MET_POSITION),
                }
            }
            Goal::Exit { arm } => Achieved {
                goal: g.clone(),
                value: None,
                residual: None,
                met: values.exit.as_deref() == Some(arm.as_str()),
                exit: values.exit.clone(),
            },
        })
        .collect()
}

/// The route template of an exit goal on `reference`: from its first frame in the ring
/// on, every 5th frame's target is the point as far along the route to `arm` as the
/// reference has driven since (beyond the route's end, straight on along its last
/// heading). Returns that first frame and the template.
fn exit_template(
    road: &Roundabout,
    arm: &str,
    reference: &[P2],
) -> Result<(usize, Vec<(usize, P2)>), GoalError> {
    let a = road.arm_by_name(arm).ok_or_else(|| GoalError::UnknownArm {
        arm: arm.to_string(),
        map: road.map.clone(),
        known: road
            .arms
            .iter()
            .map(|a| a.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
    })?;
    let (j0, lanelet) = reference
        .iter()
        .enumerate()
        .find_map(|(j, p)| road.ring_lanelet_at(*p).map(|i| (j, i)))
        .ok_or_else(|| GoalError::NotInRing {
            arm: arm.to_string(),
        })?;
    let path = road
        .route_to_arm(lanelet, a)
        .ok_or_else(|| GoalError::Unreachable {
            arm: arm.to_string(),
        })?;
    // The route starts on the ring lanelet the reference enters by: its foot lies there,
    // not where a route almost all the way round passes the entry again.
    let foot = path.project(
        reference[j0],
        0.0,
        road.ring_lanelet_length(lanelet) + ROUTE_BEYOND,
    );
    let (s0, lateral0) = (foot.s, foot.lateral);
    // Where the route crosses the arm's exit line, and how far the reference drives after
    // entering the ring: an exit beyond that is not reached within the window.
    let gate = road
        .exits
        .iter()
        .filter(|g| g.arm == a)
        .map(|g| {
            let m = [(g.a[0] + g.b[0]) / 2.0, (g.a[1] + g.b[1]) / 2.0];
            path.project(m, 0.0, f64::INFINITY)
        })
        .min_by(|x, y| x.dist2.total_cmp(&y.dist2))
        .map_or(path.length(), |p| p.s);
    let total: f64 = reference[j0..]
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum();
    if s0 + total < gate + EXIT_MARGIN {
        return Err(GoalError::BeyondWindow {
            arm: arm.to_string(),
            along: gate - s0,
            driven: total,
        });
    }
    let mut driven = 0.0;
    let mut template = Vec::new();
    for j in j0..reference.len() {
        if j > j0 {
            let (p, q) = (reference[j - 1], reference[j]);
            driven += (q[0] - p[0]).hypot(q[1] - p[1]);
        }
        if (j - j0) % 5 != 0 {
            continue;
        }
        let s = s0 + driven;
        let end = path.length();
        if s > end + ROUTE_BEYOND {
            // The map ends here: where the arm goes on is not known.
            break;
        }
        // The route at the reference's own lateral offset from it where it entered, fading
        // to the route's centre line over the first LATERAL_FADE metres (an offset kept to
        // the exit puts it beside the arm's narrower lanes).
        let (p, h, _) = path.sample(s.min(end));
        let ahead = (s - end).max(0.0);
        let lateral = lateral0 * (1.0 - driven / LATERAL_FADE).max(0.0);
        let target = [
            p[0] + ahead * h.cos() - lateral * h.sin(),
            p[1] + ahead * h.sin() + lateral * h.cos(),
        ];
        template.push((j, target));
    }
    Ok((j0, template))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sample recording 00's track 14 (enters the ring, leaves it) over 350 frames, and
    /// its site.
    fn track14() -> (Roundabout, Vec<P2>) {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/sample");
        let rec = crate::dataset::round::read_recording(&dir, 0).unwrap();
        let map = crate::map::MapCatalog::default()
            .load(rec.meta.location_id)
            .unwrap();
        let w = crate::dataset::windows::select_window(&rec, 14, None, 350).unwrap();
        (Roundabout::new(&map), w.scene_xy())
    }

    #[test]
    fn an_arrival_earlier_than_its_class_can_reach_the_entry_is_refused() {
        let (road, xy) = track14();
        let own = attributes::measure(&road, &xy).arrival.unwrap();
        let car = LimitProfile::CAR;
        let (earliest, along) = earliest_arrival(&road, &xy, &car).unwrap();
        // Not faster than its top speed, and it can arrive as it did.
        assert!(along > 5.0, "{along}");
        assert!(
            earliest >= along / car.speed.infeasible,
            "{earliest} s over {along} m"
        );
        assert!(earliest < own, "earliest {earliest}, own {own}");
        // Not faster than the lateral limit in the approach's curves either: through the
        // tightest 10 m of it at 11.5 m/s² across, it is below its top speed.
        assert!(
            earliest > 1.5 * along / car.speed.infeasible,
            "{earliest} s over {along} m"
        );
        // A truck's limits reach it later.
        let (truck, _) = earliest_arrival(&road, &xy, &LimitProfile::TRUCK).unwrap();
        assert!(truck > earliest, "truck {truck}, car {earliest}");
        let why = beyond_reach(&road, Some(&car), &xy, Attribute::Arrival, earliest - 0.05);
        assert!(
            why.as_deref()
                .is_some_and(|w| w.contains("at the earliest")),
            "{why:?}"
        );
        for (limits, value) in [(Some(&car), earliest + 0.05), (None, 0.0)] {
            let why = beyond_reach(&road, limits, &xy, Attribute::Arrival, value);
            assert_eq!(why, None, "{value}");
        }
    }

    #[test]
    fn an_offset_wider_than_the_ring_lanes_is_refused() {
        let (road, xy) = track14();
        // The half width across a ring lanelet's centre line is half its bounds' distance.
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/sample");
        let rec = crate::dataset::round::read_recording(&dir, 0).unwrap();
        let map = crate::map::MapCatalog::default()
            .load(rec.meta.location_id)
            .unwrap();
        let l = map.get(road.ring[0]).unwrap();
        let c = l.centerline();
        let k = c.len() / 2;
        let half = road.half_width(0, c[k]);
        let bounds = geometry::dist(l.left[0], l.right[0]).min(10.0);
        assert!((1.0..=bounds).contains(&half), "{half} m of {bounds} m");
        let widths: Vec<f64> = xy
            .iter()
            .filter_map(|p| Some(road.half_width(road.ring_lanelet_at(*p)?, *p)))
            .collect();
        let mean = widths.iter().sum::<f64>() / widths.len() as f64;
        for (value, refused) in [
            (mean + 0.05, true),
            (-mean - 0.05, true),
            (mean - 0.05, false),
        ] {
            let why = beyond_reach(&road, None, &xy, Attribute::Offset, value);
            assert_eq!(why.is_some(), refused, "{value}: {why:?}");
        }
    }

    #[test]
    fn a_retimed_drive_meets_its_command_on_the_same_path() {
        let (road, xy) = track14();
        let kept = KeptPath::new(&road, &xy, 1.0, Vec::new(), 0.0).unwrap();
        let own = attributes::measure(&road, &xy);
        for (a, value) in [
            (Attribute::Speed, own.speed + 1.5),
            (Attribute::Speed, own.speed - 1.5),
            (Attribute::Arrival, own.arrival.unwrap() + 1.0),
            (Attribute::LatAccel, own.lat_accel * 1.3),
        ] {
            let wanted = retimed(&road, &xy, &kept.path, a, value).unwrap();
            let got = attributes::measure(&road, &wanted).get(a).unwrap();
            let tol = if a == Attribute::LatAccel { 0.1 } else { 0.03 } * value.abs().max(1.0);
            assert!(
                (got - value).abs() < tol,
                "{a}: asked {value:.3}, wanted positions have {got:.3}"
            );
            // On the path driven (or its continuation along the lanes), at its offset.
            let worst = wanted
                .iter()
                .map(|p| kept.path.project(*p, 0.0, f64::INFINITY))
                .filter(|f| f.s < kept.path.length() - 1.0)
                .map(|f| f.lateral.abs())
                .fold(0.0, f64::max);
            let own_worst = xy
                .iter()
                .map(|p| kept.path.project(*p, 0.0, f64::INFINITY).lateral.abs())
                .fold(0.0, f64::max);
            assert!(worst < own_worst + 0.2, "{a}: {worst:.3} m off the path");
        }
        // An offset is not a matter of pace (shifted_in_ring guesses it).
        assert!(retimed(&road, &xy, &kept.path, Attribute::Offset, 1.0).is_none());
    }

    #[test]
    fn an_exit_beyond_what_a_car_drives_in_its_window_is_refused() {
        // Every vehicle of sample recording 02 (location 2) that enters the ring, stopped
        // 2 m after its entry: no exit lies within 2 m, so every ask is refused. A route
        // almost all the way round passes the entry again; measured from there (as the
        // foot was once taken), the exit behind the entry looked already passed.
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/sample");
        let rec = crate::dataset::round::read_recording(&dir, 2).unwrap();
        let map = crate::map::MapCatalog::default()
            .load(rec.meta.location_id)
            .unwrap();
        let road = Roundabout::new(&map);
        let mut asked = 0;
        for t in rec.tracks.iter().filter(|t| t.meta.class.is_vehicle()) {
            let Ok(w) = crate::dataset::windows::select_window(&rec, t.meta.track_id, None, 350)
            else {
                continue;
            };
            let xy = w.scene_xy();
            let Some(j0) = xy.iter().position(|p| road.ring_lanelet_at(*p).is_some()) else {
                continue;
            };
            let mut driven = 0.0;
            let stop = (j0 + 1..xy.len())
                .find(|&j| {
                    driven += geometry::dist(xy[j - 1], xy[j]);
                    driven >= 2.0
                })
                .unwrap_or(xy.len() - 1);
            let stopped: Vec<P2> = (0..xy.len()).map(|j| xy[j.min(stop)]).collect();
            for arm in &road.arms {
                asked += 1;
                let r = exit_template(&road, &arm.name, &stopped);
                assert!(
                    r.is_err(),
                    "track {}: exit {} accepted 2 m into the ring",
                    t.meta.track_id,
                    arm.name
                );
            }
        }
        assert!(asked >= 20, "{asked} asks");
    }

    #[test]
    fn an_attribute_a_decode_no_longer_has_costs_as_a_miss() {
        // An arrival asked of track 14, measured on a trial decode that never reaches the
        // ring (its first frame held): the goal's residual is that of a miss of UNDEFINED
        // σ, so the solver cannot meet a hard command by dropping the attribute.
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let model = Model::load(&dir.join("models/pita-smooth")).unwrap();
        let rec = crate::dataset::round::read_recording(&dir.join("assets/sample"), 0).unwrap();
        let e = crate::editing::edit::Edit::new(&model, "pita-smooth", &rec, 14, None, 8).unwrap();
        let (road, xy) = track14();
        let space = model.latent.as_ref().unwrap();
        let ctx = e.goal_context(
            &model,
            space,
            &road,
            &crate::check::limits::Limits::default(),
        );
        let own = attributes::measure(&road, &xy).arrival.unwrap();
        let goals = [Goal::Attribute {
            attribute: Attribute::Arrival,
            value: own + 1.0,
        }];
        let settings = Settings::default();
        let res = Residuals::new(&ctx, &goals, &xy, settings).unwrap();
        let delta = vec![0.0; ctx.k()];
        let met = res.eval(&delta, &xy)[0].abs();
        let standing = vec![xy[0]; xy.len()];
        assert!(attributes::measure(&road, &standing).arrival.is_none());
        let dropped = res.eval(&delta, &standing)[0];
        assert!(
            (dropped - UNDEFINED / settings.attribute_tolerance).abs() < 1e-9 && dropped > met,
            "dropped {dropped}, missed by 1 s {met}"
        );
    }

    #[test]
    fn a_standing_car_asked_to_be_faster_drives_on_along_its_lanes() {
        // Track 14 standing where its window starts, facing the way it drives: scaling a
        // pace of zero gives zero, so a speed or lateral-acceleration command's guess is
        // the drive on along the lanes ahead of it.
        let (road, xy) = track14();
        let heading = (xy[10][1] - xy[0][1]).atan2(xy[10][0] - xy[0][0]);
        let standing: Vec<P2> = (0..xy.len())
            .map(|k| [xy[0][0] + 1e-3 * (k % 3) as f64, xy[0][1]])
            .collect();
        let kept = KeptPath::new(&road, &standing, 1.0, Vec::new(), heading).unwrap();
        assert!(kept.path.length() > 50.0, "{:.1} m", kept.path.length());
        for (a, value, tol) in [
            (Attribute::Speed, 4.0, 0.05),
            (Attribute::LatAccel, 1.5, 0.15),
        ] {
            let wanted = retimed(&road, &standing, &kept.path, a, value).unwrap();
            let got = attributes::measure(&road, &wanted).get(a).unwrap();
            assert!(
                (got - value).abs() < tol * value,
                "{a}: asked {value:.3}, wanted positions have {got:.3}"
            );
            // Along the lanes ahead, on the road.
            let off = wanted.iter().map(|p| road.off_road(*p)).fold(0.0, f64::max);
            assert!(off < 0.25, "{a}: {off:.2} m off the road");
            let ahead = geometry::dist(wanted[0], wanted[wanted.len() - 1]);
            assert!(ahead > 20.0, "{a}: {ahead:.1} m");
        }
        // Without the lanes' help (no heading that agrees with one) there is no guess.
        let away = heading + std::f64::consts::PI;
        assert!(KeptPath::new(&road, &standing, 1.0, Vec::new(), away).is_none());
    }

    #[test]
    fn a_later_arrival_is_a_slower_approach_not_a_slower_ring() {
        // Arriving 1 s later or earlier, the car keeps its pace in the ring: its peak
        // lateral acceleration (which an arrival command holds) stays within 10 %, where
        // one pace over the whole window would scale it by (own / asked)², 20–30 % here.
        let (road, xy) = track14();
        let kept = KeptPath::new(&road, &xy, 1.0, Vec::new(), 0.0).unwrap();
        let own = attributes::measure(&road, &xy);
        let a0 = own.arrival.unwrap();
        for value in [a0 + 1.0, a0 - 1.0] {
            let wanted = retimed(&road, &xy, &kept.path, Attribute::Arrival, value).unwrap();
            let got = attributes::measure(&road, &wanted);
            assert!((got.arrival.unwrap() - value).abs() < 0.05, "{got:?}");
            let uniform = (a0 / value).powi(2);
            assert!((uniform - 1.0).abs() > 0.2, "{uniform}");
            assert!(
                (got.lat_accel / own.lat_accel - 1.0).abs() < 0.1,
                "asked {value:.2} s: lat-accel {:.3} against {:.3}",
                got.lat_accel,
                own.lat_accel
            );
        }
    }

    #[test]
    fn a_shifted_drive_meets_an_offset_command_in_the_ring_only() {
        let (road, xy) = track14();
        let own = attributes::measure(&road, &xy).offset.unwrap();
        for d in [-1.0, 0.5, 1.0] {
            let wanted = shifted_in_ring(&road, &xy, own + d).unwrap();
            let got = attributes::measure(&road, &wanted).offset.unwrap();
            assert!(
                (got - own - d).abs() < 0.1,
                "asked {:.3}, got {got:.3}",
                own + d
            );
            // Frames far from the ring are left where they were.
            assert_eq!(wanted[0], xy[0]);
            let moved = wanted.iter().zip(&xy).filter(|(a, b)| a != b).count();
            assert!((40..300).contains(&moved), "{moved} frames moved");
        }
    }

    #[test]
    fn the_road_term_is_free_on_the_lanes_and_grows_off_them() {
        let (road, xy) = track14();
        let s = Settings::default();
        let rows = on_road(&road, &xy, &[], &s);
        assert_eq!(rows.len(), xy.len().div_ceil(5));
        // The recorded drive keeps to its lanes: its sampled frames are free up to the
        // slack, and where it cuts a corner further, up to what it does.
        let at_slack = rows.iter().filter(|r| r.1 == s.road_slack).count();
        assert!(
            at_slack * 10 >= rows.len() * 9,
            "{at_slack} of {}",
            rows.len()
        );
        for &(j, free) in &rows {
            assert!(road.off_road(xy[j]) <= free);
        }
        // The same drive 8 m to its right (no lane there on much of the way) is off the
        // road at many of them, by metres.
        let moved: Vec<P2> = (0..xy.len())
            .map(|j| {
                let (a, b) = (xy[j.saturating_sub(2)], xy[(j + 2).min(xy.len() - 1)]);
                let h = (b[1] - a[1]).atan2(b[0] - a[0]);
                [xy[j][0] + 8.0 * h.sin(), xy[j][1] - 8.0 * h.cos()]
            })
            .collect();
        let far = rows
            .iter()
            .filter(|&&(j, free)| road.off_road(moved[j]) > free + 1.0)
            .count();
        assert!(far * 3 > rows.len(), "{far} of {} moved off", rows.len());
        // Not kept: no rows.
        let off = Settings {
            road_tolerance: 0.0,
            ..s
        };
        assert!(on_road(&road, &xy, &[], &off).is_empty());
        // A target 3 m off the road at frame 100 frees the frames within the free span,
        // and no others; one on the road frees none.
        let asked = on_road(&road, &xy, &[(100, 3.0)], &s);
        for (&(j, free), &(_, before)) in asked.iter().zip(&rows) {
            let near = (j as i64 - 100).abs() <= s.free_span as i64;
            assert_eq!(free, if near { f64::INFINITY } else { before }, "frame {j}");
        }
        assert_eq!(on_road(&road, &xy, &[(100, 0.1)], &s), rows);
    }

    #[test]
    fn a_drag_along_the_path_is_a_retiming_and_across_it_is_not() {
        let xy: Vec<P2> = (0..100).map(|k| [k as f64, 0.0]).collect();
        assert!(retimes(&xy, 50, [54.0, 1.0]));
        assert!(retimes(&xy, 50, [47.0, -2.0]));
        assert!(!retimes(&xy, 50, [51.0, 3.0]));
        // Standing still: no direction along, so a reshaping.
        let still = vec![[3.0, 4.0]; 100];
        assert!(!retimes(&still, 50, [8.0, 4.0]));
    }
}
