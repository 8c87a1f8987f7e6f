//! The physics check of a trajectory: KBM limits per step (`kinematics`, `limits`),
//! contacts with the other vehicles of the recording (`collision`, rapier) and criticality
//! (`criticality`, parry), gathered into a [`Verdict`] that export and the app use.

pub mod collision;
pub mod criticality;
pub mod input;
pub mod kinematics;
pub mod limits;

use serde::{Deserialize, Serialize};

use std::sync::Arc;

use crate::dataset::{Body, Class, Recording, Track};
use crate::kbm::{gradient, DT};
use crate::map::road::{RoadDistance, OFF_ROAD};
use crate::trajectory::projection::ProjectionReport;
pub use crate::trajectory::EgoTrajectory;
use collision::ContactSpan;
use criticality::{AtFrame, CriticalityOptions, PairCriticality};
use kinematics::{DefectLimits, Tier, ViolationSummary};
use limits::Limits;

/// A road user as the checks see it: a body (a vehicle's or bicycle's box, a pedestrian's
/// circle: [`Body::of`]) with a pose and a velocity per frame, frames consecutive from
/// `first_frame`.
#[derive(Debug, Clone, PartialEq)]
pub struct Actor {
    pub track_id: u32,
    pub class: Class,
    /// Extent of the body's box (m): the recorded size, or the body table's for VRUs.
    pub length: f64,
    pub width: f64,
    pub body: Body,
    pub first_frame: u32,
    /// x, y (m), heading (rad), one per frame.
    pub poses: Vec<[f64; 3]>,
    /// Velocity (m/s): central differences of the positions, or the states' v along θ
    /// for a model's trajectory.
    pub velocities: Vec<[f64; 2]>,
    /// Bounding box of the positions: x0, y0, x1, y1.
    pub bbox: [f64; 4],
}

impl Actor {
    /// An actor from poses (frames consecutive from `first_frame`); `length` × `width` is
    /// the recorded box (zero for rounD's VRUs, whose body comes from the table).
    pub fn new(
        track_id: u32,
        class: Class,
        length: f64,
        width: f64,
        first_frame: u32,
        poses: Vec<[f64; 3]>,
    ) -> Actor {
        let xs: Vec<f64> = poses.iter().map(|p| p[0]).collect();
        let ys: Vec<f64> = poses.iter().map(|p| p[1]).collect();
        let velocities = if poses.len() >= 2 {
            let (vx, vy) = (gradient(&xs, DT), gradient(&ys, DT));
            vx.into_iter().zip(vy).map(|(a, b)| [a, b]).collect()
        } else {
            vec![[0.0, 0.0]; poses.len()]
        };
        let mut bbox = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        for p in &poses {
            bbox = [
                bbox[0].min(p[0]),
                bbox[1].min(p[1]),
                bbox[2].max(p[0]),
                bbox[3].max(p[1]),
            ];
        }
        let body = Body::of(class, length, width);
        let (length, width) = body.extent();
        Actor {
            track_id,
            class,
            length,
            width,
            body,
            first_frame,
            poses,
            velocities,
            bbox,
        }
    }

    /// A recorded track (heading from the file, degrees → radians).
    pub fn from_track(t: &Track) -> Actor {
        let f = &t.frames;
        let poses = (0..f.len())
            .map(|i| [f.x[i], f.y[i], f.heading[i].to_radians()])
            .collect();
        Actor::new(
            t.meta.track_id,
            t.meta.class,
            t.meta.length,
            t.meta.width,
            t.meta.initial_frame,
            poses,
        )
    }

    /// First and last frame.
    pub fn frame_range(&self) -> (u32, u32) {
        let n = self.poses.len().max(1) as u32;
        (self.first_frame, self.first_frame + n - 1)
    }

    /// Pose at an absolute frame, if present then.
    pub fn pose_at(&self, frame: u32) -> Option<[f64; 3]> {
        let i = frame.checked_sub(self.first_frame)? as usize;
        self.poses.get(i).copied()
    }

    /// Velocity at an absolute frame (zero when absent).
    pub fn velocity_at(&self, frame: u32) -> [f64; 2] {
        frame
            .checked_sub(self.first_frame)
            .and_then(|i| self.velocities.get(i as usize).copied())
            .unwrap_or([0.0, 0.0])
    }

    /// Radius of the body's circumscribed circle.
    pub fn radius(&self) -> f64 {
        self.body.radius()
    }
}

/// The ego as the check sees it (here, so that the trajectory type knows nothing of
/// the check).
impl EgoTrajectory {
    /// The ego as an [`Actor`], moving with the states' velocity (v along θ) when
    /// `states_velocity` (the states agree with the positions), else with the positions'.
    pub fn actor_with(&self, states_velocity: bool) -> Actor {
        let heading = self.headings();
        let poses = self
            .xy
            .iter()
            .zip(heading)
            .map(|(p, h)| [p[0], p[1], h])
            .collect();
        let mut a = Actor::new(
            self.track_id,
            self.class,
            self.length,
            self.width,
            self.first_frame,
            poses,
        );
        if let (true, Some((states, _))) = (states_velocity, &self.states_controls) {
            a.velocities = states
                .iter()
                .zip(&a.poses)
                .map(|(s, p)| [s.v * p[2].cos(), s.v * p[2].sin()])
                .collect();
        }
        a
    }

    /// The ego as an [`Actor`], with the states' velocity when it carries states.
    pub fn actor(&self) -> Actor {
        self.actor_with(true)
    }
}

/// The largest one-step defects of a series' states against its positions, with where.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Consistency {
    /// `‖(x, y)[k+1] − RK4(s[k], u[k])‖` (m), at the frame k + 1.
    pub position: AtFrame,
    /// |θ[k+1] − RK4(…)θ| (rad).
    pub heading: AtFrame,
    /// |v[k+1] − RK4(…)v| (m/s).
    pub speed: AtFrame,
    /// The worst tier of the three.
    pub tier: Tier,
}

/// Thresholds of the safety verdict. The ego is always a vehicle; against pedestrians and
/// cyclists a near miss starts farther out and lasts longer in PET.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SafetyThresholds {
    /// Overlaps shallower than this are not contacts (m): box annotation noise.
    pub min_contact_depth: f64,
    /// A near miss with a vehicle: closer than this (m) …
    pub near_miss_distance: f64,
    /// … or a time to collision below this (s) …
    pub near_miss_ttc: f64,
    /// … or a post-encroachment time below this (s).
    pub near_miss_pet: f64,
    /// A near miss with a pedestrian or cyclist: closer than this (m), …
    #[serde(default = "default_vru_distance")]
    pub vru_near_miss_distance: f64,
    /// … TTC below `near_miss_ttc`, or a PET below this (s).
    #[serde(default = "default_vru_pet")]
    pub vru_near_miss_pet: f64,
}

fn default_vru_distance() -> f64 {
    SafetyThresholds::default().vru_near_miss_distance
}

fn default_vru_pet() -> f64 {
    SafetyThresholds::default().vru_near_miss_pet
}

impl Default for SafetyThresholds {
    /// 1 cm contact depth; near miss below 0.5 m, TTC 1.5 s (a common critical TTC) or
    /// PET 1 s. Against VRUs: below 1 m (German law asks 1.5 m when passing pedestrians
    /// and cyclists in town, StVO § 5 (4): a pass at a third less is a near miss) or PET
    /// 1.5 s (the bound of serious vehicle–pedestrian conflicts in the PET literature,
    /// e.g. Zheng, Ismail & Meng 2014, Traffic conflict techniques for road safety analysis).
    fn default() -> Self {
        SafetyThresholds {
            min_contact_depth: 0.01,
            near_miss_distance: 0.5,
            near_miss_ttc: 1.5,
            near_miss_pet: 1.0,
            vru_near_miss_distance: 1.0,
            vru_near_miss_pet: 1.5,
        }
    }
}

impl SafetyThresholds {
    /// Near-miss distance (m), TTC (s) and PET (s) of the ego (a vehicle) against `other`.
    pub fn near_miss_for(&self, other: Class) -> (f64, f64, f64) {
        if other.is_vru() {
            (
                self.vru_near_miss_distance,
                self.near_miss_ttc,
                self.vru_near_miss_pet,
            )
        } else {
            (
                self.near_miss_distance,
                self.near_miss_ttc,
                self.near_miss_pet,
            )
        }
    }

    /// True when `pair` (against a road user of class `other`) is a near miss.
    pub fn is_near_miss(&self, other: Class, pair: &PairCriticality) -> bool {
        let (d, ttc, pet) = self.near_miss_for(other);
        pair.min_distance.value < d
            || pair.min_ttc.is_some_and(|a| a.value < ttc)
            || pair.pet.is_some_and(|a| a.value < pet)
    }
}

/// Whether the ego collides.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Safety {
    Safe,
    NearMiss,
    Collides,
}

impl std::fmt::Display for Safety {
    /// `safe`, `near miss`, `collides`: the label the CLI and the app show.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Safety::Safe => "safe",
            Safety::NearMiss => "near miss",
            Safety::Collides => "collides",
        })
    }
}

/// Settings of a check.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CheckOptions {
    pub limits: Limits,
    /// Tiers of the states-against-positions defect.
    pub defects: DefectLimits,
    pub thresholds: SafetyThresholds,
    pub criticality: CriticalityOptions,
    /// The recording's road ([`crate::attributes::Roundabout::road_distance`]): with it the
    /// verdict also says where the trajectory leaves the road (None: it does not say).
    pub road: Option<Arc<RoadDistance>>,
}

/// Where a trajectory leaves the road: its centre further off the drivable lanelets than
/// [`OFF_ROAD`] (lanes that end at the map's edge continued straight on). Neither
/// feasibility nor safety says it: a car on the verge can be kinematically fine and touch
/// no one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RoadReport {
    /// Frames off the road.
    pub frames_off: usize,
    /// The farthest off (m, 0 when on the road throughout) and its recording frame.
    pub worst: AtFrame,
    /// How far off (m) still counts as on the road.
    pub tolerance: f64,
}

impl RoadReport {
    /// The report of positions `xy`, the first at recording frame `first_frame`.
    pub fn of(road: &RoadDistance, xy: &[crate::geometry::P2], first_frame: u32) -> RoadReport {
        let (mut frames_off, mut worst) = (
            0,
            AtFrame {
                value: 0.0,
                frame: first_frame,
            },
        );
        for (j, p) in xy.iter().enumerate() {
            let d = road.at(*p);
            frames_off += usize::from(d > OFF_ROAD);
            if d > worst.value {
                worst = AtFrame {
                    value: d,
                    frame: first_frame + j as u32,
                };
            }
        }
        RoadReport {
            frames_off,
            worst,
            tolerance: OFF_ROAD,
        }
    }
}

/// The outcome of checking one trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    pub track_id: u32,
    pub class: Class,
    pub first_frame: u32,
    pub last_frame: u32,
    /// Worst tier over all steps and limits.
    pub feasibility: Tier,
    /// Why: each limit exceeded, per tier (frames relative to `first_frame` are steps).
    pub violations: Vec<ViolationSummary>,
    /// States against positions, for a series that carries states (None: positions only).
    #[serde(default)]
    pub consistency: Option<Consistency>,
    /// How far the KBM projection moved the decoded positions (None: not projected).
    #[serde(default)]
    pub projection: Option<ProjectionReport>,
    pub safety: Safety,
    pub thresholds: SafetyThresholds,
    pub contacts: Vec<ContactSpan>,
    /// Closest approach, shortest TTC and PET over all other vehicles, with whom.
    pub min_distance: Option<(u32, AtFrame)>,
    pub min_ttc: Option<(u32, AtFrame)>,
    pub min_pet: Option<(u32, AtFrame)>,
    /// Per other vehicle, closest first.
    pub pairs: Vec<PairCriticality>,
    /// Where it leaves the road (None: checked without the road, or an older file).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub road: Option<RoadReport>,
}

/// Why a check could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CheckError {
    #[error("trajectory of track {track_id} has no frames")]
    Empty { track_id: u32 },
    #[error("trajectory of track {track_id}: non-finite position at frame {frame}")]
    NonFinite { track_id: u32, frame: u32 },
    #[error("no limit profile for class {class:?} (vehicles only)")]
    NoProfile { class: Class },
}

impl Verdict {
    /// The safety part of this verdict seen against only the road users `keep` accepts
    /// (`class_of` gives each other's class): their contacts, pairs, closest approach, TTC
    /// and PET, and the safety tier those give. Kinematics stay as they are. Used to aim a
    /// search at one kind of road user (e.g. pedestrians).
    pub fn restricted_to(
        &self,
        keep: &dyn Fn(u32) -> bool,
        class_of: &dyn Fn(u32) -> Option<Class>,
    ) -> Verdict {
        let pairs: Vec<PairCriticality> = self
            .pairs
            .iter()
            .filter(|p| keep(p.other_track_id))
            .copied()
            .collect();
        let contacts: Vec<ContactSpan> = self
            .contacts
            .iter()
            .filter(|c| keep(c.other_track_id))
            .copied()
            .collect();
        let (safety, min_distance, min_ttc, min_pet) =
            safety_of(&pairs, &contacts, &self.thresholds, class_of);
        Verdict {
            safety,
            min_distance,
            min_ttc,
            min_pet,
            contacts,
            pairs,
            ..self.clone()
        }
    }
}

/// Closest approach, shortest TTC and PET over `pairs` (with whom), and the safety tier
/// they and `contacts` give, each pair judged by its class's thresholds.
#[allow(clippy::type_complexity)]
fn safety_of(
    pairs: &[PairCriticality],
    contacts: &[ContactSpan],
    t: &SafetyThresholds,
    class_of: &dyn Fn(u32) -> Option<Class>,
) -> (
    Safety,
    Option<(u32, AtFrame)>,
    Option<(u32, AtFrame)>,
    Option<(u32, AtFrame)>,
) {
    let min_by = |f: &dyn Fn(&PairCriticality) -> Option<AtFrame>| {
        pairs
            .iter()
            .filter_map(|p| f(p).map(|a| (p.other_track_id, a)))
            .filter(|(_, a)| a.value.is_finite())
            .min_by(|a, b| a.1.value.total_cmp(&b.1.value))
    };
    let safety = if !contacts.is_empty() {
        Safety::Collides
    } else if pairs
        .iter()
        .any(|p| class_of(p.other_track_id).is_some_and(|c| t.is_near_miss(c, p)))
    {
        Safety::NearMiss
    } else {
        Safety::Safe
    };
    (
        safety,
        min_by(&|p| Some(p.min_distance)),
        min_by(&|p| p.min_ttc),
        min_by(&|p| p.pet),
    )
}

/// Checks many candidate trajectories (e.g. latent-space variants of one vehicle) against
/// the same other vehicles, in parallel.
pub fn check_batch(
    candidates: &[EgoTrajectory],
    others: &[Actor],
    opts: &CheckOptions,
) -> Vec<Result<Verdict, CheckError>> {
    use rayon::prelude::*;
    candidates
        .par_iter()
        .map(|c| check(c, others, opts))
        .collect()
}

/// The other road users of `rec` as actors, pedestrians and cyclists included (the
/// replaced track left out).
pub fn others(rec: &Recording, exclude: Option<u32>) -> Vec<Actor> {
    rec.tracks
        .iter()
        .filter(|t| Some(t.meta.track_id) != exclude)
        .map(Actor::from_track)
        .collect()
}

/// Checks `ego` against its class's limits and against `others`.
pub fn check(
    ego: &EgoTrajectory,
    others: &[Actor],
    opts: &CheckOptions,
) -> Result<Verdict, CheckError> {
    if ego.xy.is_empty() {
        return Err(CheckError::Empty {
            track_id: ego.track_id,
        });
    }
    if let Some(i) = ego
        .xy
        .iter()
        .position(|p| !p[0].is_finite() || !p[1].is_finite())
    {
        return Err(CheckError::NonFinite {
            track_id: ego.track_id,
            frame: ego.first_frame + i as u32,
        });
    }
    let profile = opts
        .limits
        .profile(ego.class)
        .ok_or(CheckError::NoProfile { class: ego.class })?;
    // The kinematics of what is written: its positions, whatever states it carries.
    let motion = kinematics::motion_from_positions(&ego.xy, DT);
    let mut steps = kinematics::violations(&motion, profile);
    let heading = ego.headings();
    let consistency = ego.states_controls.as_ref().map(|(s, c)| {
        let d = kinematics::defects(&ego.xy, &heading, s, c, DT);
        steps.extend(kinematics::defect_violations(&d, s, &opts.defects));
        let worst = |i: usize| {
            let (k, v) = d
                .iter()
                .enumerate()
                .map(|(k, r)| (k, r[i]))
                .fold((0, 0.0), |a, b| {
                    if b.1 > a.1 || (b.1.is_nan() && !a.1.is_nan()) {
                        b
                    } else {
                        a
                    }
                });
            AtFrame {
                value: v,
                frame: ego.first_frame + k as u32 + 1,
            }
        };
        let (position, heading, speed) = (worst(0), worst(1), worst(2));
        let tier = [
            (position.value, opts.defects.position),
            (heading.value, opts.defects.heading),
            (speed.value, opts.defects.speed),
        ]
        .into_iter()
        .map(|(v, b)| kinematics::classify(v, b).map_or(Tier::Feasible, |(t, _)| t))
        .max()
        .unwrap_or(Tier::Feasible);
        Consistency {
            position,
            heading,
            speed,
            tier,
        }
    });
    let violations = kinematics::summarize(&steps);
    let feasibility = violations
        .iter()
        .map(|v| v.tier)
        .max()
        .unwrap_or(Tier::Feasible);

    // Velocities for TTC and impact speed: the states' where they agree with the positions.
    let actor = ego.actor_with(consistency.is_some_and(|c| c.tier != Tier::Infeasible));
    // Vehicles sharing frames with the ego, or within the PET window of them.
    let (f0, f1) = actor.frame_range();
    let pad = (opts.criticality.pet_window / DT).ceil() as u32;
    let others: Vec<&Actor> = others
        .iter()
        .filter(|o| {
            let (a, b) = o.frame_range();
            Some(o.track_id) != ego.replaces
                && o.track_id != ego.track_id
                && a <= f1.saturating_add(pad)
                && b.saturating_add(pad) >= f0
        })
        .collect();
    let pairs = criticality::criticality(&actor, &others, &opts.criticality);
    // Boxes in contact have a minimum distance of 0: only those pairs go through the
    // contact pipeline (the same contacts as with every vehicle, at a fraction of the cost).
    let touching: Vec<&Actor> = others
        .iter()
        .copied()
        .filter(|o| {
            pairs
                .iter()
                .any(|p| p.other_track_id == o.track_id && p.min_distance.value == 0.0)
        })
        .collect();
    let contacts = if touching.is_empty() {
        Vec::new()
    } else {
        collision::contacts(&actor, &touching, opts.thresholds.min_contact_depth)
    };
    let t = &opts.thresholds;
    let class_of = |id: u32| others.iter().find(|o| o.track_id == id).map(|o| o.class);
    let (safety, min_distance, min_ttc, min_pet) = safety_of(&pairs, &contacts, t, &class_of);
    let (first_frame, last_frame) = actor.frame_range();
    Ok(Verdict {
        track_id: ego.track_id,
        class: ego.class,
        first_frame,
        last_frame,
        feasibility,
        violations,
        consistency,
        projection: ego.projection,
        safety,
        thresholds: *t,
        contacts,
        min_distance,
        min_ttc,
        min_pet,
        pairs,
        road: opts
            .road
            .as_ref()
            .map(|r| RoadReport::of(r, &ego.xy, ego.first_frame)),
    })
}
