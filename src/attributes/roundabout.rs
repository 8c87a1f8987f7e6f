//! What the attributes need of a map: which drivable lanelets form the ring, the lines where
//! approaches enter it and exits leave it, and the arms (named by compass direction) the
//! exits belong to; a raster that finds the ring lanelet under a point in O(1).

use std::collections::{HashMap, HashSet};

use crate::geometry::{Path, P2};
use crate::map::road::{RoadDistance, OFF_ROAD};
use crate::map::LaneletMap;

/// A line a trajectory crosses: across an approach 3 m before it joins the ring, or across
/// an exit 6 m after it leaves it.
#[derive(Debug, Clone)]
pub struct Gate {
    /// The lanelet whose end (entry) or start (exit) this is.
    pub lanelet: u64,
    /// The line's two ends (left bound, right bound).
    pub a: P2,
    pub b: P2,
    /// Driving direction across the line (unit).
    pub dir: P2,
    /// Index into [`Roundabout::arms`] (exits: the arm it leads to; entries: the arm it
    /// comes from).
    pub arm: usize,
}

/// One arm of the roundabout: the exit lanelets that leave towards one direction.
#[derive(Debug, Clone)]
pub struct Arm {
    /// Compass name from the ring's centre (`north`, `south-west`, …; a second arm in the
    /// same octant gets `-2`).
    pub name: String,
    /// Map lanelets at the far end of the arm (drivable, no drivable successor), or at the
    /// start for entry arms.
    pub lanelets: Vec<u64>,
    /// Heading of the arm from the ring's centre (rad, 0 = east, counter-clockwise).
    pub bearing: f64,
}

/// The ring of a lanelet map and its gates, built once per map.
#[derive(Debug, Clone)]
pub struct Roundabout {
    /// Map name (benchmark id).
    pub map: String,
    /// Ring lanelets: reached from two or more entries and reaching two or more exits.
    pub ring: Vec<u64>,
    /// Their centre lines, in `ring`'s order.
    centerlines: Vec<Path>,
    /// Their left and right bounds, in `ring`'s order.
    bounds: Vec<(Path, Path)>,
    /// Lines where approaches enter the ring.
    pub entries: Vec<Gate>,
    /// Lines where exits leave the ring.
    pub exits: Vec<Gate>,
    /// Arms the exits lead to (exit gates' `arm`).
    pub arms: Vec<Arm>,
    /// Arms the entries come from (entry gates' `arm`).
    pub entry_arms: Vec<Arm>,
    /// Centre of the ring (mean of its centre-line points).
    pub center: P2,
    grid: Grid,
    /// The lanelets after each exit gate, and each one's arm (index into `arms`).
    arm_grid: Grid,
    arm_of_lanelet: Vec<usize>,
    /// The map itself, for routes to an arm.
    lanelets: LaneletMap,
    /// Distance from the road, made at its first use (the solver, the check, the eval).
    road: std::sync::OnceLock<std::sync::Arc<RoadDistance>>,
}

/// A raster over some lanelets' bounding box: the lanelet (index into the list it was
/// built from) whose outline contains each cell's centre.
#[derive(Debug, Clone)]
struct Grid {
    origin: P2,
    cell: f64,
    nx: usize,
    ny: usize,
    /// `u16::MAX`: no ring lanelet.
    cells: Vec<u16>,
}

const NO_LANELET: u16 = u16::MAX;
/// Raster cell (m).
const CELL: f64 = 0.25;
/// How far beyond its ends a gate still counts as crossed (m): vehicles cut a corner of
/// the lanelet outline.
const GATE_SLACK: f64 = 0.3;
/// An exit's line lies this far (m) into the exit lanelet: at a split the exit and the
/// ring's continuation start on one line, so the exit counts once they have parted.
const EXIT_DEPTH: f64 = 6.0;
/// An entry's line lies this far (m) before the approach's end: at a merge the approach
/// and the ring lane end on one line.
const ENTRY_DEPTH: f64 = 3.0;

impl Roundabout {
    /// The ring, gates and arms of `map`. A map without a ring gives a roundabout with
    /// none: offsets, arrivals and exits are then undefined.
    pub fn new(map: &LaneletMap) -> Roundabout {
        let drivable = |id: u64| map.get(id).is_some_and(|l| l.is_drivable());
        let from_entries = map.entry_reach_counts();
        // How many exits each lanelet reaches (predecessors walked back from each exit).
        let mut to_exits: HashMap<u64, usize> = HashMap::new();
        let mut preds: HashMap<u64, Vec<u64>> = HashMap::new();
        for l in map.lanelets.iter().filter(|l| l.is_drivable()) {
            for &s in &l.successors {
                if drivable(s) {
                    preds.entry(s).or_default().push(l.id);
                }
            }
        }
        for x in map.exits() {
            let mut seen = HashSet::from([x]);
            let mut stack = vec![x];
            while let Some(id) = stack.pop() {
                *to_exits.entry(id).or_default() += 1;
                for &p in preds.get(&id).into_iter().flatten() {
                    if seen.insert(p) {
                        stack.push(p);
                    }
                }
            }
        }
        let mut ring: Vec<u64> = map
            .lanelets
            .iter()
            .filter(|l| l.is_drivable())
            .filter(|l| {
                from_entries.get(&l.id).copied().unwrap_or(0) >= 2
                    && to_exits.get(&l.id).copied().unwrap_or(0) >= 2
            })
            .map(|l| l.id)
            .collect();
        ring.sort_unstable();
        let in_ring: HashSet<u64> = ring.iter().copied().collect();
        let centerlines: Vec<Path> = ring
            .iter()
            .filter_map(|id| map.get(*id))
            .map(|l| Path::from_samples(l.centerline()))
            .collect();
        let bounds: Vec<(Path, Path)> = ring
            .iter()
            .filter_map(|id| map.get(*id))
            .map(|l| {
                (
                    Path::from_samples(l.left.clone()),
                    Path::from_samples(l.right.clone()),
                )
            })
            .collect();
        let pts: Vec<P2> = centerlines.iter().flat_map(|p| p.pts.clone()).collect();
        let center = if pts.is_empty() {
            [0.0, 0.0]
        } else {
            let n = pts.len() as f64;
            [
                pts.iter().map(|p| p[0]).sum::<f64>() / n,
                pts.iter().map(|p| p[1]).sum::<f64>() / n,
            ]
        };

        // Exit gates: starts of non-ring drivable lanelets with a ring predecessor; the
        // arm is the exit lanelet they lead to (the nearest by the graph).
        let exit_ends = map.exits();
        let mut exit_gates = Vec::new();
        let mut exit_of_gate = Vec::new();
        for l in map.lanelets.iter().filter(|l| l.is_drivable()) {
            if in_ring.contains(&l.id) || !l.predecessors.iter().any(|p| in_ring.contains(p)) {
                continue;
            }
            let sp = map.shortest_paths(l.id);
            let Some(end) = exit_ends
                .iter()
                .filter(|x| sp.contains_key(x))
                .min_by_key(|x| sp[x].len())
            else {
                continue;
            };
            let Some((a, b, dir)) = line_across(l, EXIT_DEPTH / l.length().max(1e-9)) else {
                continue;
            };
            exit_gates.push((l.id, a, b, dir));
            exit_of_gate.push(*end);
        }
        // Entry gates: ends of non-ring drivable lanelets with a ring successor; the arm
        // is the entry lanelet they come from.
        let entry_paths: Vec<(u64, HashMap<u64, Vec<u64>>)> = map
            .entries()
            .into_iter()
            .map(|e| (e, map.shortest_paths(e)))
            .collect();
        let mut entry_gates = Vec::new();
        let mut entry_of_gate = Vec::new();
        for l in map.lanelets.iter().filter(|l| l.is_drivable()) {
            if in_ring.contains(&l.id) || !l.successors.iter().any(|s| in_ring.contains(s)) {
                continue;
            }
            let start = entry_paths
                .iter()
                .filter_map(|(e, sp)| sp.get(&l.id).map(|p| (p.len(), *e)))
                .min()
                .map_or(l.id, |(_, e)| e);
            let f = 1.0 - ENTRY_DEPTH / l.length().max(1e-9);
            let Some((a, b, dir)) = line_across(l, f) else {
                continue;
            };
            entry_gates.push((l.id, a, b, dir));
            entry_of_gate.push(start);
        }
        let far_point = |id: u64, end: bool| {
            map.get(id).map(|l| {
                let c = l.centerline();
                if end {
                    *c.last().unwrap_or(&center)
                } else {
                    c[0]
                }
            })
        };
        let mid = |g: &(u64, P2, P2, P2)| [(g.1[0] + g.2[0]) / 2.0, (g.1[1] + g.2[1]) / 2.0];
        let exit_mids: Vec<P2> = exit_gates.iter().map(mid).collect();
        let entry_mids: Vec<P2> = entry_gates.iter().map(mid).collect();
        let (arms, exit_arm) =
            group_arms(&exit_of_gate, &exit_mids, center, |id| far_point(id, true));
        let (entry_arms, entry_arm) = group_arms(&entry_of_gate, &entry_mids, center, |id| {
            far_point(id, false)
        });
        let gate = |(lanelet, a, b, dir): (u64, P2, P2, P2), arm: usize| Gate {
            lanelet,
            a,
            b,
            dir,
            arm,
        };
        let exits: Vec<Gate> = exit_gates
            .into_iter()
            .zip(exit_arm)
            .map(|(g, a)| gate(g, a))
            .collect();
        let entries = entry_gates
            .into_iter()
            .zip(entry_arm)
            .map(|(g, a)| gate(g, a))
            .collect();
        let grid = Grid::new(map, &ring);
        // Every drivable lanelet after an exit gate (forward, outside the ring) is its arm's.
        let mut labelled: Vec<u64> = Vec::new();
        let mut arm_of_lanelet: Vec<usize> = Vec::new();
        for g in &exits {
            let mut stack = vec![g.lanelet];
            while let Some(id) = stack.pop() {
                if in_ring.contains(&id) || labelled.contains(&id) || !drivable(id) {
                    continue;
                }
                labelled.push(id);
                arm_of_lanelet.push(g.arm);
                stack.extend(map.get(id).map_or(&[][..], |l| &l.successors[..]));
            }
        }
        let arm_grid = Grid::new(map, &labelled);
        Roundabout {
            map: map.name.clone(),
            ring,
            centerlines,
            bounds,
            entries,
            exits,
            arms,
            entry_arms,
            center,
            grid,
            arm_grid,
            arm_of_lanelet,
            lanelets: map.clone(),
            road: std::sync::OnceLock::new(),
        }
    }

    /// How far `p` lies off the drivable lanelets (m; lanes that end at the map's edge
    /// continued straight on, see [`RoadDistance`]); 0 on them.
    pub fn off_road(&self, p: P2) -> f64 {
        self.road_distance().at(p)
    }

    /// The map's distance from the road, made at the first call (the check's
    /// [`crate::check::CheckOptions::road`] shares it).
    pub fn road_distance(&self) -> &std::sync::Arc<RoadDistance> {
        self.road
            .get_or_init(|| std::sync::Arc::new(RoadDistance::new(&self.lanelets)))
    }

    /// How many of `xy` lie off the road: further than [`OFF_ROAD`] (the drivable-area
    /// masks' tolerance) by [`Roundabout::off_road`].
    pub fn frames_off_road(&self, xy: &[P2]) -> usize {
        xy.iter().filter(|p| self.off_road(**p) > OFF_ROAD).count()
    }

    /// The smoothed centre-line path from ring lanelet `i` (index into
    /// [`Roundabout::ring`]) to the nearest exit lanelet of exit arm `arm`; None when
    /// that arm cannot be reached from there.
    pub fn route_to_arm(&self, i: usize, arm: usize) -> Option<Path> {
        let from = *self.ring.get(i)?;
        let targets = &self.arms.get(arm)?.lanelets;
        let sp = self.lanelets.shortest_paths(from);
        let seq = targets
            .iter()
            .filter_map(|t| sp.get(t))
            .min_by_key(|s| s.len())?;
        self.lanelets
            .route_path(seq, &crate::map::routing::RouteOptions::default())
    }

    /// The lanes a vehicle at `p` heading `heading` (rad) drives on: the drivable lanelet
    /// under it whose direction agrees with the heading, then its successors (in the ring,
    /// the ring's own; elsewhere the straightest) until `length` m lie ahead of `p` or the
    /// map ends; the joined centre line. None where no such lanelet is under `p`.
    pub fn lanes_ahead(&self, p: P2, heading: f64, length: f64) -> Option<Path> {
        let map = &self.lanelets;
        let along = |l: &crate::map::Lanelet| -> Option<f64> {
            // How far along `l`'s centre line `p` lies, where its direction agrees.
            let c = Path::from_samples(l.centerline());
            let f = c.project(p, 0.0, f64::INFINITY);
            let (_, h, _) = c.sample(f.s);
            let d = (h - heading).sin().atan2((h - heading).cos()).abs();
            (d < std::f64::consts::FRAC_PI_3).then_some(c.length() - f.s)
        };
        let first = map
            .lanelets
            .iter()
            .filter(|l| l.is_drivable())
            .filter(|l| crate::geometry::point_in_polygon(p, &l.polygon()))
            .find_map(|l| along(l).map(|ahead| (l.id, ahead)))?;
        let (mut seq, mut ahead) = (vec![first.0], first.1);
        let ring: HashSet<u64> = self.ring.iter().copied().collect();
        while ahead < length && seq.len() < 64 {
            let cur = map.get(*seq.last()?)?;
            let end_heading = |l: &crate::map::Lanelet| {
                let c = l.centerline();
                let n = c.len();
                (c[n - 1][1] - c[n - 2][1]).atan2(c[n - 1][0] - c[n - 2][0])
            };
            let h0 = end_heading(cur);
            let next = cur
                .successors
                .iter()
                .filter_map(|id| map.get(*id))
                .filter(|l| l.is_drivable() && !seq.contains(&l.id))
                .min_by(|a, b| {
                    let turn = |l: &crate::map::Lanelet| {
                        let c = l.centerline();
                        let h = (c[1][1] - c[0][1]).atan2(c[1][0] - c[0][0]);
                        (h - h0).sin().atan2((h - h0).cos()).abs()
                    };
                    let key = |l: &crate::map::Lanelet| {
                        (ring.contains(&cur.id) && !ring.contains(&l.id), turn(l))
                    };
                    let (ka, kb) = (key(a), key(b));
                    ka.0.cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
                });
            let Some(next) = next else { break };
            ahead += next.length();
            seq.push(next.id);
        }
        map.route_path(&seq, &crate::map::routing::RouteOptions::default())
    }

    /// The ring lanelet (index into [`Roundabout::ring`]) under `p`, if any.
    pub fn ring_lanelet_at(&self, p: P2) -> Option<usize> {
        self.grid.at(p)
    }

    /// The length of ring lanelet `i`'s centre line (m).
    pub fn ring_lanelet_length(&self, i: usize) -> f64 {
        self.centerlines.get(i).map_or(0.0, Path::length)
    }

    /// Half the width of ring lanelet `i` across `p` (m): how far its centre line lies from
    /// either bound there, the largest `offset` a position in it can have.
    pub fn half_width(&self, i: usize, p: P2) -> f64 {
        self.bounds.get(i).map_or(0.0, |(l, r)| {
            0.5 * (l.project(p, 0.0, f64::INFINITY).lateral.abs()
                + r.project(p, 0.0, f64::INFINITY).lateral.abs())
        })
    }

    /// The exit arm (index into [`Roundabout::arms`]) whose lanelets lie under `p`, if any.
    pub fn arm_at(&self, p: P2) -> Option<usize> {
        self.arm_grid.at(p).map(|i| self.arm_of_lanelet[i])
    }

    /// Signed lateral offset of `p` from the centre line of ring lanelet `i` (m, positive
    /// to the left of the driving direction).
    pub fn lateral(&self, i: usize, p: P2) -> f64 {
        self.centerlines[i].project(p, 0.0, f64::INFINITY).lateral
    }

    /// The exit arm called `name` (case-insensitive), or its index given as a number.
    pub fn arm_by_name(&self, name: &str) -> Option<usize> {
        let n = name.trim().to_ascii_lowercase();
        self.arms
            .iter()
            .position(|a| a.name == n)
            .or_else(|| n.parse::<usize>().ok().filter(|i| *i < self.arms.len()))
    }
}

/// The line across lanelet `l` at fraction `f` (0–1, clamped) of its bounds' lengths:
/// its left and right ends and the driving direction there.
fn line_across(l: &crate::map::Lanelet, f: f64) -> Option<(P2, P2, P2)> {
    let f = f.clamp(0.0, 1.0);
    let a = at_fraction(&l.left, f)?;
    let b = at_fraction(&l.right, f)?;
    let c = l.centerline();
    let p = at_fraction(&c, (f - 0.05).max(0.0))?;
    let q = at_fraction(&c, (f + 0.05).min(1.0))?;
    let d = [q[0] - p[0], q[1] - p[1]];
    let n = d[0].hypot(d[1]);
    (n > 1e-9).then(|| (a, b, [d[0] / n, d[1] / n]))
}

/// The point a fraction `f` of the way along a polyline (by length).
fn at_fraction(pts: &[P2], f: f64) -> Option<P2> {
    let (first, last) = (*pts.first()?, *pts.last()?);
    let total: f64 = pts
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum();
    if total <= 0.0 {
        return Some(first);
    }
    let mut left = f * total;
    for w in pts.windows(2) {
        let seg = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        if left <= seg && seg > 0.0 {
            let t = left / seg;
            return Some([
                w[0][0] + t * (w[1][0] - w[0][0]),
                w[0][1] + t * (w[1][1] - w[0][1]),
            ]);
        }
        left -= seg;
    }
    Some(last)
}

/// Groups gates into arms: gates that lead to (or come from) the same far lanelet, whose
/// far points lie within 20 m of each other, or whose lines lie within 12 m of each other
/// are one arm, named by the bearing of its gates from `center`. Returns the arms and each
/// gate's arm.
fn group_arms(
    far: &[u64],
    gates: &[P2],
    center: P2,
    point: impl Fn(u64) -> Option<P2>,
) -> (Vec<Arm>, Vec<usize>) {
    let near = |p: P2, q: P2, d: f64| (p[0] - q[0]).hypot(p[1] - q[1]) < d;
    // Union–find over the gates.
    let n = far.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(p: &mut [usize], i: usize) -> usize {
        let mut r = i;
        while p[r] != r {
            r = p[r];
        }
        p[i] = r;
        r
    }
    let fp: Vec<P2> = far.iter().map(|id| point(*id).unwrap_or(center)).collect();
    for i in 0..n {
        for j in 0..i {
            if far[i] == far[j] || near(fp[i], fp[j], 20.0) || near(gates[i], gates[j], 12.0) {
                let (a, b) = (root(&mut parent, i), root(&mut parent, j));
                parent[a] = b;
            }
        }
    }
    let mut arms: Vec<(usize, Vec<u64>, Vec<P2>)> = Vec::new();
    let mut of_gate = Vec::with_capacity(n);
    for i in 0..n {
        let r = root(&mut parent, i);
        let k = match arms.iter().position(|a| a.0 == r) {
            Some(k) => k,
            None => {
                arms.push((r, Vec::new(), Vec::new()));
                arms.len() - 1
            }
        };
        if !arms[k].1.contains(&far[i]) {
            arms[k].1.push(far[i]);
        }
        arms[k].2.push(gates[i]);
        of_gate.push(k);
    }
    let mut named: Vec<Arm> = arms
        .into_iter()
        .map(|(_, lanelets, pts)| {
            let m = pts.len().max(1) as f64;
            let c = [
                pts.iter().map(|p| p[0]).sum::<f64>() / m,
                pts.iter().map(|p| p[1]).sum::<f64>() / m,
            ];
            let bearing = (c[1] - center[1]).atan2(c[0] - center[0]);
            Arm {
                name: compass(bearing).to_string(),
                lanelets,
                bearing,
            }
        })
        .collect();
    // Two arms in one octant: both take the 16-wind name; a third, a number.
    let names: Vec<String> = named.iter().map(|a| a.name.clone()).collect();
    for a in &mut named {
        if names.iter().filter(|n| **n == a.name).count() > 1 {
            a.name = compass16(a.bearing).to_string();
        }
    }
    let mut count: HashMap<String, usize> = HashMap::new();
    for a in &mut named {
        let c = count.entry(a.name.clone()).or_default();
        *c += 1;
        if *c > 1 {
            a.name = format!("{}-{}", a.name, c);
        }
    }
    (named, of_gate)
}

/// The 16-wind compass name of a bearing (rad from east, counter-clockwise).
fn compass16(bearing: f64) -> &'static str {
    const NAMES: [&str; 16] = [
        "east",
        "east-north-east",
        "north-east",
        "north-north-east",
        "north",
        "north-north-west",
        "north-west",
        "west-north-west",
        "west",
        "west-south-west",
        "south-west",
        "south-south-west",
        "south",
        "south-south-east",
        "south-east",
        "east-south-east",
    ];
    let k = (bearing / (std::f64::consts::PI / 8.0))
        .round()
        .rem_euclid(16.0) as usize;
    NAMES[k % 16]
}

/// The compass octant of a bearing (rad from east, counter-clockwise; y is north).
fn compass(bearing: f64) -> &'static str {
    const NAMES: [&str; 8] = [
        "east",
        "north-east",
        "north",
        "north-west",
        "west",
        "south-west",
        "south",
        "south-east",
    ];
    let k = (bearing / std::f64::consts::FRAC_PI_4)
        .round()
        .rem_euclid(8.0) as usize;
    NAMES[k % 8]
}

impl Grid {
    fn new(map: &LaneletMap, ring: &[u64]) -> Grid {
        let polys: Vec<Vec<P2>> = ring
            .iter()
            .filter_map(|id| map.get(*id))
            .map(|l| l.polygon())
            .collect();
        let (lo, hi) = crate::geometry::bounds(polys.iter().flatten());
        if !lo[0].is_finite() {
            return Grid {
                origin: [0.0, 0.0],
                cell: CELL,
                nx: 0,
                ny: 0,
                cells: Vec::new(),
            };
        }
        let nx = ((hi[0] - lo[0]) / CELL).ceil() as usize + 1;
        let ny = ((hi[1] - lo[1]) / CELL).ceil() as usize + 1;
        let mut cells = vec![NO_LANELET; nx * ny];
        for (k, poly) in polys.iter().enumerate() {
            crate::geometry::fill_polygon(poly, lo, CELL, (nx, ny), |c| {
                if cells[c] == NO_LANELET {
                    cells[c] = k as u16;
                }
            });
        }
        Grid {
            origin: lo,
            cell: CELL,
            nx,
            ny,
            cells,
        }
    }

    fn at(&self, p: P2) -> Option<usize> {
        let fx = (p[0] - self.origin[0]) / self.cell;
        let fy = (p[1] - self.origin[1]) / self.cell;
        if !(fx >= 0.0 && fy >= 0.0) {
            return None;
        }
        let (i, j) = (fx as usize, fy as usize);
        if i >= self.nx || j >= self.ny {
            return None;
        }
        let c = self.cells[j * self.nx + i];
        (c != NO_LANELET).then_some(c as usize)
    }
}

/// Where the motion `p → q` crosses `gate` in its driving direction: the fraction of the
/// step, or None.
pub(crate) fn crossing(gate: &Gate, p: P2, q: P2) -> Option<f64> {
    let m = [q[0] - p[0], q[1] - p[1]];
    if m[0] * gate.dir[0] + m[1] * gate.dir[1] <= 0.0 {
        return None;
    }
    // The gate line extended by the slack at both ends.
    let g = [gate.b[0] - gate.a[0], gate.b[1] - gate.a[1]];
    let gl = g[0].hypot(g[1]).max(1e-9);
    let u = [g[0] / gl, g[1] / gl];
    let a = [gate.a[0] - GATE_SLACK * u[0], gate.a[1] - GATE_SLACK * u[1]];
    let g = [
        g[0] + 2.0 * GATE_SLACK * u[0],
        g[1] + 2.0 * GATE_SLACK * u[1],
    ];
    let den = m[0] * g[1] - m[1] * g[0];
    if den.abs() < 1e-12 {
        return None;
    }
    let w = [a[0] - p[0], a[1] - p[1]];
    let t = (w[0] * g[1] - w[1] * g[0]) / den;
    let s = (w[0] * m[1] - w[1] * m[0]) / den;
    ((0.0..1.0).contains(&t) && (0.0..=1.0).contains(&s)).then_some(t)
}
