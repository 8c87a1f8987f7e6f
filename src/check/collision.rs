//! Contacts of the ego's box with the other road users, frame by frame: every one is its
//! body (a box, a pedestrian's ball) on a kinematic rapier body, moved each frame; rapier's broad phase (a BVH)
//! and narrow phase find the touching pairs and their penetration depth.
//!
//! Collision groups keep the narrow phase to ego–other pairs: the others never test each
//! other. The depth of a contact comes from parry's contact query on the two boxes (the
//! minimum translation apart): rapier's manifold points keep the reference face of the
//! first touch, which overstates deep overlaps.

use rapier2d::parry::query;
use rapier2d::prelude::*;
use serde::{Deserialize, Serialize};

use super::Actor;
use crate::dataset::Body;

/// One stretch of frames in which the ego's box overlaps another vehicle's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactSpan {
    pub other_track_id: u32,
    pub first_frame: u32,
    pub last_frame: u32,
    /// Deepest penetration over the span (m).
    pub max_depth: f64,
    pub max_depth_frame: u32,
    /// Speed of the ego relative to the other at the first contact frame (m/s): how hard
    /// they hit.
    pub impact_speed: f64,
}

fn pose(p: [f64; 3]) -> Pose {
    Pose::new(Vector::new(p[0], p[1]), p[2])
}

/// Contact spans of `ego` with `others` over the ego's frames; overlaps shallower than
/// `min_depth` (m) are ignored (annotation noise of recorded boxes).
pub fn contacts(ego: &Actor, others: &[&Actor], min_depth: f64) -> Vec<ContactSpan> {
    let (first, last) = ego.frame_range();
    // Only vehicles whose circumscribed circle reaches the ego's at some shared frame can
    // touch it; frames where none does skip the pipeline.
    let mut near_frames = vec![false; (last - first + 1) as usize];
    let others: Vec<&Actor> = others
        .iter()
        .copied()
        .filter(|o| {
            let reach = ego.radius() + o.radius();
            let (a, b) = o.frame_range();
            let mut near = false;
            for f in a.max(first)..=b.min(last) {
                if let (Some(p), Some(q)) = (ego.pose_at(f), o.pose_at(f)) {
                    let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
                    if dx * dx + dy * dy <= reach * reach {
                        near_frames[(f - first) as usize] = true;
                        near = true;
                    }
                }
            }
            near
        })
        .collect();
    if others.is_empty() {
        return Vec::new();
    }
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    let ego_group =
        InteractionGroups::new(Group::GROUP_1, Group::GROUP_2, InteractionTestMode::And);
    let other_group =
        InteractionGroups::new(Group::GROUP_2, Group::GROUP_1, InteractionTestMode::And);
    let mut add = |a: &Actor, groups: InteractionGroups, tag: u128| {
        let rb = bodies.insert(RigidBodyBuilder::kinematic_position_based().enabled(false));
        let co = match a.body {
            Body::Rect { length, width } => ColliderBuilder::cuboid(length / 2.0, width / 2.0),
            Body::Circle { radius } => ColliderBuilder::ball(radius),
        }
        .active_collision_types(ActiveCollisionTypes::KINEMATIC_KINEMATIC)
        .collision_groups(groups)
        .user_data(tag);
        let ch = colliders.insert_with_parent(co, rb, &mut bodies);
        (rb, ch)
    };
    let (ego_rb, ego_co) = add(ego, ego_group, u128::MAX);
    let handles: Vec<(RigidBodyHandle, ColliderHandle)> = others
        .iter()
        .enumerate()
        .map(|(i, o)| add(o, other_group, i as u128))
        .collect();
    let mut islands = IslandManager::new();
    let mut broad = BroadPhaseBvh::new();
    let mut narrow = NarrowPhase::new();
    let mut pipeline = CollisionPipeline::new();

    // Open span per other vehicle: (first frame, depth, depth frame, last frame).
    let mut open: Vec<Option<(u32, f64, u32, u32)>> = vec![None; others.len()];
    let mut spans = Vec::new();
    let mut present = vec![false; others.len() + 1];
    for frame in first..=last {
        let mut place = |rb: RigidBodyHandle, p: Option<[f64; 3]>, was: &mut bool| {
            let body = &mut bodies[rb];
            match p {
                Some(p) => {
                    if !*was {
                        body.set_enabled(true);
                        *was = true;
                    }
                    body.set_position(pose(p), true);
                }
                None if *was => {
                    body.set_enabled(false);
                    *was = false;
                }
                None => {}
            }
        };
        if !near_frames[(frame - first) as usize] {
            for (i, slot) in open.iter_mut().enumerate() {
                if let Some((f0, d, fd, f1)) = slot.take() {
                    spans.push(span(ego, others[i], f0, d, fd, f1));
                }
            }
            continue;
        }
        place(ego_rb, ego.pose_at(frame), &mut present[others.len()]);
        for (i, (o, &(rb, _))) in others.iter().zip(&handles).enumerate() {
            place(rb, o.pose_at(frame), &mut present[i]);
        }
        pipeline.step(
            0.0,
            &mut islands,
            &mut broad,
            &mut narrow,
            &mut bodies,
            &mut colliders,
            &(),
            &(),
        );
        let mut touching = vec![None; others.len()];
        for pair in narrow.contact_pairs_with(ego_co) {
            let other = if pair.collider1 == ego_co {
                pair.collider2
            } else {
                pair.collider1
            };
            let touches = pair
                .manifolds()
                .iter()
                .flat_map(|m| m.points.iter())
                .any(|c| c.dist < 0.0);
            if !touches {
                continue;
            }
            let (ce, co) = (&colliders[ego_co], &colliders[other]);
            let depth = query::contact(ce.position(), ce.shape(), co.position(), co.shape(), 0.0)
                .ok()
                .flatten()
                .map_or(0.0, |c| -c.dist);
            if depth > min_depth {
                touching[co.user_data as usize] = Some(depth);
            }
        }
        for (i, t) in touching.into_iter().enumerate() {
            match (t, &mut open[i]) {
                (Some(d), Some(s)) => {
                    if d > s.1 {
                        s.1 = d;
                        s.2 = frame;
                    }
                    s.3 = frame;
                }
                (Some(d), slot @ None) => *slot = Some((frame, d, frame, frame)),
                (None, slot @ Some(_)) => {
                    let (f0, d, fd, f1) = slot.take().expect("open span");
                    spans.push(span(ego, others[i], f0, d, fd, f1));
                }
                (None, None) => {}
            }
        }
    }
    for (i, s) in open.into_iter().enumerate() {
        if let Some((f0, d, fd, f1)) = s {
            spans.push(span(ego, others[i], f0, d, fd, f1));
        }
    }
    spans.sort_by_key(|s| (s.first_frame, s.other_track_id));
    spans
}

fn span(
    ego: &Actor,
    o: &Actor,
    first: u32,
    depth: f64,
    depth_frame: u32,
    last: u32,
) -> ContactSpan {
    let (ve, vo) = (ego.velocity_at(first), o.velocity_at(first));
    ContactSpan {
        other_track_id: o.track_id,
        first_frame: first,
        last_frame: last,
        max_depth: depth,
        max_depth_frame: depth_frame,
        impact_speed: (ve[0] - vo[0]).hypot(ve[1] - vo[1]),
    }
}
