//! Criticality of the ego against each other road user (parry, through rapier's
//! re-export): the minimum body-to-body distance over time (boxes; pedestrians are balls),
//! the time to collision under constant velocities (shape casting), and the
//! post-encroachment time where the paths cross.
//!
//! Cheap lower bounds (centre distance minus the circumscribed radii) skip the exact
//! queries that cannot improve the running minimum.

use rapier2d::parry::query::{self, ShapeCastOptions, ShapeCastStatus};
use rapier2d::parry::shape::{Ball, Cuboid, Shape};
use rapier2d::prelude::{Pose, Vector};
use serde::{Deserialize, Serialize};

use super::Actor;
use crate::dataset::Body;
use crate::kbm::DT;

/// Settings of the criticality measures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CriticalityOptions {
    /// Longest time to collision looked for (s).
    pub ttc_horizon: f64,
    /// Post-encroachment time also looks this far (s) beyond the ego's window at the
    /// other road users' positions. 0 by default: the exports hold the window only, so a
    /// PET that used positions beyond it could not be recomputed from the written files.
    pub pet_window: f64,
}

impl Default for CriticalityOptions {
    /// TTC up to 5 s; PET within the ego's window (the frames every export holds).
    fn default() -> Self {
        CriticalityOptions {
            ttc_horizon: 5.0,
            pet_window: 0.0,
        }
    }
}

/// A value and the ego frame where it occurs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AtFrame {
    /// Infinite where nothing was found (e.g. the minimum distance to a vehicle that shares
    /// no frame with the ego): JSON writes that as `null`, and it reads back as infinity.
    #[serde(deserialize_with = "null_is_infinity")]
    pub value: f64,
    pub frame: u32,
}

fn null_is_infinity<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
}

/// The criticality of the ego against one other vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PairCriticality {
    pub other_track_id: u32,
    /// Smallest box-to-box distance over the shared frames (m; 0 when they touch).
    pub min_distance: AtFrame,
    /// Smallest time to collision under constant velocities (s), if any within the horizon.
    pub min_ttc: Option<AtFrame>,
    /// Post-encroachment time (s): the shortest time between one vehicle's centre passing a
    /// spot and the other's reaching it, where their swept paths overlap; `frame` is the
    /// ego's frame there.
    pub pet: Option<AtFrame>,
}

fn pose(p: [f64; 3]) -> Pose {
    Pose::new(Vector::new(p[0], p[1]), p[2])
}

/// The actor's body as a parry shape: a cuboid, or a ball for a pedestrian.
enum Shape2 {
    Cuboid(Cuboid),
    Ball(Ball),
}

impl Shape2 {
    fn of(a: &Actor) -> Shape2 {
        match a.body {
            Body::Rect { length, width } => {
                Shape2::Cuboid(Cuboid::new(Vector::new(length / 2.0, width / 2.0)))
            }
            Body::Circle { radius } => Shape2::Ball(Ball::new(radius)),
        }
    }

    fn dyn_shape(&self) -> &dyn Shape {
        match self {
            Shape2::Cuboid(c) => c,
            Shape2::Ball(b) => b,
        }
    }
}

/// Distance (m) between two oriented boxes given as (x, y, heading) and (length, width);
/// 0 when they touch or overlap.
pub fn box_distance(pa: [f64; 3], sa: [f64; 2], pb: [f64; 3], sb: [f64; 2]) -> f64 {
    let ba = Cuboid::new(Vector::new(sa[0] / 2.0, sa[1] / 2.0));
    let bb = Cuboid::new(Vector::new(sb[0] / 2.0, sb[1] / 2.0));
    query::distance(&pose(pa), &ba, &pose(pb), &bb).map_or(f64::INFINITY, |d| d.distance)
}

/// Criticality against every other vehicle sharing frames with the ego or crossing its
/// path within the PET window, sorted by minimum distance.
pub fn criticality(
    ego: &Actor,
    others: &[&Actor],
    opts: &CriticalityOptions,
) -> Vec<PairCriticality> {
    let cell = others
        .iter()
        .map(|o| 0.5 * (ego.width + o.width))
        .fold(1.0, f64::max);
    let grid = PathGrid::new(ego, cell);
    let mut out: Vec<PairCriticality> = others
        .iter()
        .filter_map(|o| pair_with(ego, &grid, o, opts))
        .collect();
    out.sort_by(|a, b| a.min_distance.value.total_cmp(&b.min_distance.value));
    out
}

/// The criticality of `ego` against `other`; None when they share no frame and their paths
/// do not come together in the PET window.
pub fn pair(ego: &Actor, other: &Actor, opts: &CriticalityOptions) -> Option<PairCriticality> {
    let grid = PathGrid::new(ego, 0.5 * (ego.width + other.width).max(1.0));
    pair_with(ego, &grid, other, opts)
}

fn pair_with(
    ego: &Actor,
    grid: &PathGrid,
    other: &Actor,
    opts: &CriticalityOptions,
) -> Option<PairCriticality> {
    let (e0, e1) = ego.frame_range();
    let (o0, o1) = other.frame_range();
    let pet = pet(ego, grid, other, opts);
    let (f0, f1) = (e0.max(o0), e1.min(o1));
    if f0 > f1 {
        return pet.map(|p| PairCriticality {
            other_track_id: other.track_id,
            min_distance: AtFrame {
                value: f64::INFINITY,
                frame: p.frame,
            },
            min_ttc: None,
            pet: Some(p),
        });
    }
    let (se, so) = (Shape2::of(ego), Shape2::of(other));
    let (be, bo) = (se.dyn_shape(), so.dyn_shape());
    let reach = ego.radius() + other.radius();
    let poses = || (f0..=f1).filter_map(|f| Some((f, ego.pose_at(f)?, other.pose_at(f)?)));
    let centre2 = |pe: &[f64; 3], po: &[f64; 3]| {
        let (dx, dy) = (po[0] - pe[0], po[1] - pe[1]);
        dx * dx + dy * dy
    };
    let exact = |pe: &[f64; 3], po: &[f64; 3]| {
        query::distance(&pose(*pe), be, &pose(*po), bo).map_or(f64::INFINITY, |d| d.distance)
    };
    // Start from the exact distance where the centres are closest; the circumscribed
    // circles then rule out most other frames.
    let mut best = poses()
        .map(|p| (centre2(&p.1, &p.2), p))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, p)| p)
        .map_or(
            AtFrame {
                value: f64::INFINITY,
                frame: f0,
            },
            |(f, pe, po)| AtFrame {
                value: exact(&pe, &po),
                frame: f,
            },
        );
    let mut ttc: Option<AtFrame> = None;
    for (frame, pe, po) in poses() {
        let d = [po[0] - pe[0], po[1] - pe[1]];
        let c2 = d[0] * d[0] + d[1] * d[1];
        let bound = best.value + reach;
        let mut touching = false;
        if c2 < bound * bound {
            let x = exact(&pe, &po);
            touching = x == 0.0;
            if x < best.value {
                best = AtFrame { value: x, frame };
            }
        }
        if touching {
            ttc = Some(AtFrame { value: 0.0, frame });
            continue;
        }
        // Time to collision, where the circumscribed circles could meet within the limit.
        let (ve, vo) = (ego.velocity_at(frame), other.velocity_at(frame));
        let r = [vo[0] - ve[0], vo[1] - ve[1]];
        let limit = ttc.map_or(opts.ttc_horizon, |t| t.value.min(opts.ttc_horizon));
        let (a, b, cc) = (
            r[0] * r[0] + r[1] * r[1],
            2.0 * (d[0] * r[0] + d[1] * r[1]),
            c2 - reach * reach,
        );
        if cc > 0.0 {
            let disc = b * b - 4.0 * a * cc;
            if a < 1e-12 || b >= 0.0 || disc < 0.0 {
                continue; // not closing, or the circles pass each other
            }
            if (-b - disc.sqrt()) / (2.0 * a) >= limit {
                continue;
            }
        }
        // Circles that overlap already: the boxes may meet even while the centres part (a
        // car beside the ego, ahead of its middle, pulling in across its front corner), so
        // only the cast can tell.
        let hit = query::cast_shapes(
            &pose(pe),
            Vector::new(ve[0], ve[1]),
            be,
            &pose(po),
            Vector::new(vo[0], vo[1]),
            bo,
            ShapeCastOptions {
                max_time_of_impact: limit,
                target_distance: 0.0,
                stop_at_penetration: true,
                compute_impact_geometry_on_penetration: false,
            },
        );
        if let Ok(Some(h)) = hit {
            if h.status != ShapeCastStatus::Failed && h.time_of_impact < limit {
                ttc = Some(AtFrame {
                    value: h.time_of_impact,
                    frame,
                });
            }
        }
    }
    Some(PairCriticality {
        other_track_id: other.track_id,
        min_distance: best,
        min_ttc: ttc,
        pet,
    })
}

/// The ego's centre positions binned into square cells over their bounding box, for the
/// post-encroachment time.
pub struct PathGrid {
    cell: f64,
    /// Lower-left corner of cell (0, 0), and the number of cells along x and y.
    origin: [f64; 2],
    nx: usize,
    ny: usize,
    cells: Vec<Vec<(u32, [f64; 2])>>,
    /// Per cell: whether any of the 3 × 3 cells around it holds a position (one lookup
    /// rejects most queries).
    near_any: Vec<bool>,
    /// Bounding box of the positions: x0, y0, x1, y1.
    bbox: [f64; 4],
}

impl PathGrid {
    /// Bins `ego`'s positions into cells of `cell` metres (at least the largest search
    /// radius used with it).
    pub fn new(ego: &Actor, cell: f64) -> PathGrid {
        let mut b = ego.bbox;
        if !b[0].is_finite() {
            b = [0.0; 4];
        }
        let nx = ((b[2] - b[0]) / cell).floor() as usize + 1;
        let ny = ((b[3] - b[1]) / cell).floor() as usize + 1;
        let mut g = PathGrid {
            cell,
            origin: [b[0], b[1]],
            nx,
            ny,
            cells: vec![Vec::new(); nx * ny],
            near_any: vec![false; nx * ny],
            bbox: b,
        };
        for (i, p) in ego.poses.iter().enumerate() {
            let (cx, cy) = g.index(p[0], p[1]);
            let k = cy as usize * nx + cx as usize;
            g.cells[k].push((ego.first_frame + i as u32, [p[0], p[1]]));
            for j in (cy - 1).max(0)..=(cy + 1).min(ny as i64 - 1) {
                for i in (cx - 1).max(0)..=(cx + 1).min(nx as i64 - 1) {
                    g.near_any[j as usize * nx + i as usize] = true;
                }
            }
        }
        g
    }

    /// Whether (x, y) may lie within one cell of a position (false: certainly not).
    fn maybe_near(&self, x: f64, y: f64) -> bool {
        let (cx, cy) = self.index(x, y);
        // Outside the grid by more than a cell is far; one cell outside checks the edge.
        let (i, j) = (cx.clamp(-1, self.nx as i64), cy.clamp(-1, self.ny as i64));
        if i != cx || j != cy {
            return false;
        }
        let (i, j) = (
            cx.clamp(0, self.nx as i64 - 1),
            cy.clamp(0, self.ny as i64 - 1),
        );
        self.near_any[j as usize * self.nx + i as usize]
    }

    fn index(&self, x: f64, y: f64) -> (i64, i64) {
        (
            ((x - self.origin[0]) / self.cell).floor() as i64,
            ((y - self.origin[1]) / self.cell).floor() as i64,
        )
    }

    /// Ego positions in the 3 × 3 cells around (x, y).
    fn near(&self, x: f64, y: f64) -> impl Iterator<Item = &(u32, [f64; 2])> {
        let (cx, cy) = self.index(x, y);
        (cy - 1..=cy + 1)
            .flat_map(move |j| (cx - 1..=cx + 1).map(move |i| (i, j)))
            .filter(|&(i, j)| i >= 0 && j >= 0 && (i as usize) < self.nx && (j as usize) < self.ny)
            .flat_map(move |(i, j)| self.cells[j as usize * self.nx + i as usize].iter())
    }
}

/// Post-encroachment time: over pairs of centre positions (ego at frame i, other at frame
/// j within the PET window) closer than half the two widths, the smallest |i − j| · Δt.
/// The ego's path is binned once ([`PathGrid`]); each other position looks up 3 × 3 cells.
fn pet(ego: &Actor, grid: &PathGrid, other: &Actor, opts: &CriticalityOptions) -> Option<AtFrame> {
    let r = 0.5 * (ego.width + other.width);
    if r <= 0.0 || r > grid.cell {
        return None;
    }
    let (e0, e1) = ego.frame_range();
    let pad = (opts.pet_window / DT).round() as i64;
    let lo = (e0 as i64 - pad).max(0) as u32;
    let hi = (e1 as i64 + pad).min(u32::MAX as i64) as u32;
    let (o0, o1) = other.frame_range();
    let (lo, hi) = (lo.max(o0), hi.min(o1));
    let r2 = r * r;
    let b = grid.bbox;
    let ob = other.bbox;
    if ob[0] > b[2] + r || ob[2] < b[0] - r || ob[1] > b[3] + r || ob[3] < b[1] - r {
        return None;
    }
    let mut best: Option<AtFrame> = None;
    for fo in lo..=hi {
        let Some(po) = other.pose_at(fo) else {
            continue;
        };
        if !grid.maybe_near(po[0], po[1]) {
            continue;
        }
        for &(fe, pe) in grid.near(po[0], po[1]) {
            let (dx, dy) = (po[0] - pe[0], po[1] - pe[1]);
            if dx * dx + dy * dy < r2 {
                let t = (fe as f64 - fo as f64).abs() * DT;
                if best.is_none_or(|b| t < b.value) {
                    best = Some(AtFrame {
                        value: t,
                        frame: fe,
                    });
                }
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::Class;

    /// A `length` × `width` car along +x, moving at `v` from `at` over three frames.
    fn car(id: u32, length: f64, width: f64, at: [f64; 2], v: [f64; 2]) -> Actor {
        let poses = (0..3)
            .map(|k| {
                let t = k as f64 * DT;
                [at[0] + v[0] * t, at[1] + v[1] * t, 0.0]
            })
            .collect();
        Actor::new(id, Class::Car, length, width, 0, poses)
    }

    fn ttc(ego: &Actor, other: &Actor) -> Option<f64> {
        pair(ego, other, &CriticalityOptions::default())
            .and_then(|p| p.min_ttc)
            .map(|t| t.value)
    }

    #[test]
    fn ttc_is_the_first_touch_under_constant_velocities() {
        let ego = car(1, 4.0, 2.0, [0.0, 0.0], [10.0, 0.0]);
        // Head-on at 20 m/s closing, 16 m of gap at the first frame: 14.4 m at the last
        // (the smallest over the frames).
        let t = ttc(&ego, &car(2, 4.0, 2.0, [20.0, 0.0], [-10.0, 0.0])).unwrap();
        assert!((t - 0.72).abs() < 1e-6, "{t}");
        // The same, one lane over: they pass.
        assert_eq!(
            ttc(&ego, &car(3, 4.0, 2.0, [20.0, 3.0], [-10.0, 0.0])),
            None
        );
    }

    #[test]
    fn ttc_sees_a_car_that_cuts_in_while_the_centres_part() {
        // A long ego; a small car beside it, ahead of its middle, moving forward and in:
        // the circumscribed circles overlap and the centres move apart, yet it touches the
        // ego's side 1 s after the first frame (its near edge, at y 2.5 − 0.5 − t, reaches
        // y = 1), 0.92 s after the last.
        let ego = car(1, 10.0, 2.0, [0.0, 0.0], [0.0, 0.0]);
        let other = car(2, 1.0, 1.0, [4.0, 2.5], [1.0, -1.0]);
        let t = ttc(&ego, &other).expect("a TTC");
        assert!((t - 0.92).abs() < 1e-3, "{t}");
    }
}
