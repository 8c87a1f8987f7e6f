//! Where pedestrians walk, from the map's own geometry: crosswalk lanelets (with a few
//! metres of kerb on either side), chains of sidewalk lanelets end to end, and kerb
//! crossings where two sidewalks end facing each other across an arm. Each walk is a path
//! in both directions, shifted to the walker's right so that people walking opposite ways
//! pass each other. Where a walk crosses a vehicle route, a [`PedZone`] says which stretch
//! of each is shared: vehicles give way there to a pedestrian who has started crossing,
//! and a pedestrian starts only when every approaching vehicle is far enough, or, on a
//! zebra crossing (a crosswalk lanelet), can stop comfortably.

use crate::geometry::{dist, Path, P2};
use crate::map::LaneletMap;

use super::RouteInfo;

/// What a walk follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WalkKind {
    /// A crosswalk lanelet (zebra crossing) from kerb to kerb.
    Crosswalk,
    /// A chain of sidewalk lanelets (it may cross a road where the map draws it so).
    Sidewalk,
    /// From the end of one sidewalk across the road to the end of another.
    KerbCrossing,
}

/// One walk in one direction.
#[derive(Debug, Clone)]
pub struct Walk {
    pub path: Path,
    pub kind: WalkKind,
}

/// Where walk `walk` and vehicle route `route` share space: [a0, a1] on the route (the
/// vehicle's front must stop before a0), [b0, b1] on the walk.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PedZone {
    pub walk: usize,
    pub route: usize,
    pub a0: f64,
    pub a1: f64,
    pub b0: f64,
    pub b1: f64,
}

/// Every walk of a map and its zones with the vehicle routes.
#[derive(Debug, Clone, Default)]
pub struct Walks {
    pub walks: Vec<Walk>,
    /// Per walk, its zones ordered along the walk.
    pub by_walk: Vec<Vec<PedZone>>,
    /// Per vehicle route, the zones on it.
    pub by_route: Vec<Vec<PedZone>>,
}

/// Half the width of the space a vehicle and a pedestrian need side by side (m): a wide
/// vehicle's half width (1.3) plus the pedestrian's radius and a margin.
const ZONE_HALF_WIDTH: f64 = 2.0;
/// How far walkers keep to their right of a walk's centre line (m).
const KEEP_RIGHT: f64 = 0.45;
/// Kerb added before and after a crosswalk lanelet (m).
const CROSSWALK_KERB: f64 = 3.0;
/// How far back from a sidewalk's end a kerb crossing starts (m).
const KERB_SETBACK: f64 = 6.0;
/// How much sidewalk a kerb crossing walks before and after the road (m).
const KERB_APPROACH: f64 = 20.0;

impl Walks {
    /// The walks of `map` and their zones with `routes`.
    pub fn new(map: &LaneletMap, routes: &[RouteInfo]) -> Walks {
        let mut center: Vec<(Vec<P2>, WalkKind)> = Vec::new();
        for l in &map.lanelets {
            if l.types.iter().any(|t| t == "crosswalk") {
                let mut c = l.centerline();
                extend_ends(&mut c, CROSSWALK_KERB);
                center.push((c, WalkKind::Crosswalk));
            }
        }
        let chains = sidewalk_chains(map);
        for c in &chains {
            center.push((c.clone(), WalkKind::Sidewalk));
        }
        for c in kerb_crossings(map, routes, &chains) {
            center.push((c, WalkKind::KerbCrossing));
        }
        let mut walks = Vec::new();
        for (c, kind) in center {
            for rev in [false, true] {
                let mut pts = c.clone();
                if rev {
                    pts.reverse();
                }
                let Some(p) = Path::smoothed(&pts, 0.5, 0.75) else {
                    continue;
                };
                if p.length() < 8.0 {
                    continue;
                }
                let shifted: Vec<P2> = p
                    .pts
                    .iter()
                    .zip(&p.heading)
                    .map(|(q, h)| [q[0] + KEEP_RIGHT * h.sin(), q[1] - KEEP_RIGHT * h.cos()])
                    .collect();
                walks.push(Walk {
                    path: Path::from_samples(shifted),
                    kind,
                });
            }
        }
        let mut by_walk = vec![Vec::new(); walks.len()];
        let mut by_route = vec![Vec::new(); routes.len()];
        for (w, walk) in walks.iter().enumerate() {
            for (r, route) in routes.iter().enumerate() {
                for z in zones(&walk.path, &route.path) {
                    let z = PedZone {
                        walk: w,
                        route: r,
                        ..z
                    };
                    by_walk[w].push(z);
                    by_route[r].push(z);
                }
            }
            by_walk[w].sort_by(|a: &PedZone, b: &PedZone| a.b0.total_cmp(&b.b0));
        }
        Walks {
            walks,
            by_walk,
            by_route,
        }
    }

    /// No walks (no pedestrians simulated) over `routes` vehicle routes.
    pub fn none(routes: usize) -> Walks {
        Walks {
            walks: Vec::new(),
            by_walk: Vec::new(),
            by_route: vec![Vec::new(); routes],
        }
    }

    /// True when no walk crosses a vehicle route (pedestrians never meet vehicles).
    pub fn crossing_free(&self) -> bool {
        self.by_walk.iter().all(|z| z.is_empty())
    }
}

/// Prolongs a polyline by `len` metres straight on at both ends.
fn extend_ends(c: &mut Vec<P2>, len: f64) {
    if c.len() < 2 {
        return;
    }
    let ext = |a: P2, b: P2| {
        let d = dist(a, b).max(1e-9);
        [
            b[0] + (b[0] - a[0]) / d * len,
            b[1] + (b[1] - a[1]) / d * len,
        ]
    };
    let n = c.len();
    let end = ext(c[n - 2], c[n - 1]);
    let start = ext(c[1], c[0]);
    c.push(end);
    c.insert(0, start);
}

/// Sidewalk lanelets joined end to start (by successor, or where one ends within 1 m of
/// where another starts) into centre lines.
fn sidewalk_chains(map: &LaneletMap) -> Vec<Vec<P2>> {
    let side: Vec<&crate::map::Lanelet> = map
        .lanelets
        .iter()
        .filter(|l| l.types.iter().any(|t| t == "sidewalk"))
        .collect();
    let cl: Vec<Vec<P2>> = side.iter().map(|l| l.centerline()).collect();
    let next = |i: usize| -> Option<usize> {
        let end = *cl[i].last()?;
        (0..side.len()).find(|&j| {
            j != i
                && (side[i].successors.contains(&side[j].id)
                    || cl[j].first().is_some_and(|p| dist(*p, end) < 1.0))
        })
    };
    let nexts: Vec<Option<usize>> = (0..side.len()).map(next).collect();
    let mut has_pred = vec![false; side.len()];
    for n in nexts.iter().flatten() {
        has_pred[*n] = true;
    }
    let mut used = vec![false; side.len()];
    let mut chains = Vec::new();
    let starts: Vec<usize> = (0..side.len())
        .filter(|&i| !has_pred[i])
        .chain(0..side.len())
        .collect();
    for s in starts {
        if used[s] {
            continue;
        }
        let mut pts: Vec<P2> = Vec::new();
        let mut cur = Some(s);
        while let Some(i) = cur {
            if used[i] {
                break;
            }
            used[i] = true;
            let skip = usize::from(!pts.is_empty());
            pts.extend(cl[i].iter().skip(skip));
            cur = nexts[i];
        }
        if pts.len() >= 2 {
            chains.push(pts);
        }
    }
    chains
}

fn length(c: &[P2]) -> f64 {
    c.windows(2).map(|w| dist(w[0], w[1])).sum()
}

/// A polyline without its last `len` metres.
fn cut(c: &[P2], len: f64) -> Vec<P2> {
    let mut acc = 0.0;
    let mut i = c.len() - 1;
    while i > 1 && acc + dist(c[i - 1], c[i]) <= len {
        acc += dist(c[i - 1], c[i]);
        i -= 1;
    }
    c[..=i].to_vec()
}

/// The last `len` metres of a polyline.
fn tail(c: &[P2], len: f64) -> Vec<P2> {
    let mut acc = 0.0;
    let mut i = c.len() - 1;
    while i > 0 && acc < len {
        acc += dist(c[i - 1], c[i]);
        i -= 1;
    }
    c[i..].to_vec()
}

/// Crossings between sidewalk ends that face each other across a road: 4–25 m apart, both
/// ends off the road, the line between them on the road for 2–16 m and across the lanes
/// (never along them). Each end takes its nearest such partner.
fn kerb_crossings(map: &LaneletMap, routes: &[RouteInfo], chains: &[Vec<P2>]) -> Vec<Vec<P2>> {
    // Ends: (chain, at its end?, point), each set back from the sidewalk's very end (where
    // it meets the ring) so that a vehicle stopping for a pedestrian is out of the ring.
    let chains: Vec<Vec<P2>> = chains
        .iter()
        .filter(|c| length(c) >= KERB_SETBACK + 5.0)
        .map(|c| {
            let mut r = c.clone();
            r.reverse();
            let mut c = cut(&r, KERB_SETBACK);
            c.reverse();
            cut(&c, KERB_SETBACK)
        })
        .collect();
    let chains = &chains;
    let ends: Vec<(usize, bool, P2)> = chains
        .iter()
        .enumerate()
        .flat_map(|(i, c)| [(i, false, c[0]), (i, true, *c.last().unwrap_or(&c[0]))])
        .filter(|e| !map.on_drivable(e.2, 0.0))
        .collect();
    let mut best: Vec<Option<(f64, usize)>> = vec![None; ends.len()];
    for i in 0..ends.len() {
        for j in i + 1..ends.len() {
            let (a, b) = (ends[i], ends[j]);
            let d = dist(a.2, b.2);
            if a.0 == b.0 || !(4.0..=25.0).contains(&d) || !crosses_road(map, routes, a.2, b.2) {
                continue;
            }
            for (k, l) in [(i, j), (j, i)] {
                if best[k].is_none_or(|(bd, _)| d < bd) {
                    best[k] = Some((d, l));
                }
            }
        }
    }
    let mut out = Vec::new();
    for (i, b) in best.iter().enumerate() {
        let Some((_, j)) = *b else { continue };
        // Mutual partners only, each pair once.
        if j < i || best[j].map(|x| x.1) != Some(i) {
            continue;
        }
        let (a, b) = (ends[i], ends[j]);
        let approach = |e: (usize, bool, P2)| -> Vec<P2> {
            let c = &chains[e.0];
            if e.1 {
                tail(c, KERB_APPROACH)
            } else {
                let mut r = c.clone();
                r.reverse();
                tail(&r, KERB_APPROACH)
            }
        };
        let mut pts = approach(a);
        let mut leave = approach(b);
        leave.reverse();
        pts.extend(leave);
        out.push(pts);
    }
    out
}

/// True when the straight line from `a` to `b` is on the road for 2–16 m and crosses the
/// lanes there at more than about 37° everywhere.
fn crosses_road(map: &LaneletMap, routes: &[RouteInfo], a: P2, b: P2) -> bool {
    let d = dist(a, b);
    let n = (d / 0.5).ceil() as usize;
    let dir = [(b[0] - a[0]) / d, (b[1] - a[1]) / d];
    let mut on_road = 0.0;
    for k in 0..=n {
        let t = k as f64 / n as f64;
        let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
        if !map.on_drivable(p, 0.0) {
            continue;
        }
        on_road += d / n as f64;
        // The nearest route's direction here.
        let mut near: Option<(f64, f64)> = None;
        for r in routes {
            let pr = r.path.project(p, 0.0, f64::INFINITY);
            if near.is_none_or(|(d2, _)| pr.dist2 < d2) {
                near = Some((pr.dist2, r.path.sample(pr.s).1));
            }
        }
        if let Some((_, h)) = near {
            let sin = (dir[0] * h.sin() - dir[1] * h.cos()).abs();
            if sin < 0.6 {
                return false;
            }
        }
    }
    (2.0..=16.0).contains(&on_road)
}

/// Stretches where `walk` comes within [`ZONE_HALF_WIDTH`] of `route`'s centre line while
/// crossing it (not running alongside).
fn zones(walk: &Path, route: &Path) -> Vec<PedZone> {
    let bbox = |p: &Path| {
        p.pts.iter().fold(
            [
                f64::INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
            ],
            |b, q| {
                [
                    b[0].min(q[0]),
                    b[1].min(q[1]),
                    b[2].max(q[0]),
                    b[3].max(q[1]),
                ]
            },
        )
    };
    let (bw, br) = (bbox(walk), bbox(route));
    let m = ZONE_HALF_WIDTH;
    if bw[0] > br[2] + m || br[0] > bw[2] + m || bw[1] > br[3] + m || br[1] > bw[3] + m {
        return Vec::new();
    }
    let step = 0.25;
    let n = (walk.length() / step).ceil() as usize;
    // Per walk sample within reach: (s on the walk, s on the route).
    let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut open = false;
    for k in 0..=n {
        let sw = (k as f64 * step).min(walk.length());
        let (p, _, _) = walk.sample(sw);
        let pr = route.project(p, 0.0, f64::INFINITY);
        let inside = pr.dist2 < m * m && pr.s > 0.0 && pr.s < route.length();
        if inside {
            if !open {
                runs.push(Vec::new());
                open = true;
            }
            if let Some(r) = runs.last_mut() {
                r.push((sw, pr.s));
            }
        } else {
            open = false;
        }
    }
    runs.into_iter()
        .filter_map(|r| {
            let (b0, b1) = (r.first()?.0, r.last()?.0);
            let mid = r[r.len() / 2];
            let hw = walk.sample(mid.0).1;
            let hr = route.sample(mid.1).1;
            if (hw - hr).sin().abs() < 0.5 || b1 - b0 > 12.0 {
                return None; // alongside, not across
            }
            let lo = r.iter().map(|x| x.1).fold(f64::INFINITY, f64::min);
            let hi = r.iter().map(|x| x.1).fold(f64::NEG_INFINITY, f64::max);
            Some(PedZone {
                walk: 0,
                route: 0,
                a0: (lo - 1.5).max(0.0),
                a1: hi + 0.5,
                b0,
                b1,
            })
        })
        .collect()
}
