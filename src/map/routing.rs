//! Routes through the lanelet graph: every drivable entry to every reachable exit,
//! as a lanelet sequence and a smoothed reference path.

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};

use crate::geometry::{wrap_pi, Path, P2};

use super::LaneletMap;

/// The manoeuvre a route makes, by its net heading change.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Turn {
    Right,
    Straight,
    Left,
    UTurn,
}

impl Turn {
    /// Classifies a net heading change (rad, positive = left).
    pub fn from_heading_change(d: f64) -> Turn {
        let deg = wrap_pi(d).to_degrees();
        if deg.abs() >= 140.0 {
            Turn::UTurn
        } else if deg > 40.0 {
            Turn::Left
        } else if deg < -40.0 {
            Turn::Right
        } else {
            Turn::Straight
        }
    }
}

/// One way through the map, entry lanelet to exit lanelet.
#[derive(Debug, Clone)]
pub struct Route {
    pub lanelets: Vec<u64>,
    /// Approximate arc length on `path` where each lanelet begins.
    pub lanelet_start: Vec<f64>,
    pub path: Path,
    pub turn: Turn,
}

impl Route {
    /// First lanelet.
    pub fn entry(&self) -> u64 {
        self.lanelets[0]
    }

    /// Last lanelet.
    pub fn exit(&self) -> u64 {
        *self.lanelets.last().unwrap_or(&0)
    }

    /// The lanelet the path is on at arc length `s`.
    pub fn lanelet_at(&self, s: f64) -> u64 {
        let k = self.lanelet_start.partition_point(|&x| x <= s);
        self.lanelets[k.saturating_sub(1).min(self.lanelets.len() - 1)]
    }
}

/// Which routes [`LaneletMap::routes`] returns.
#[derive(Debug, Clone, Copy)]
pub struct RouteOptions {
    /// Entries narrower than this (m) are stubs of the map, not lanes.
    pub min_entry_width: f64,
    /// Routes shorter than this (m) are dropped.
    pub min_length: f64,
    /// Path sample spacing (m).
    pub spacing: f64,
    /// Gaussian smoothing of the joined centerlines (m).
    pub smoothing: f64,
}

impl Default for RouteOptions {
    fn default() -> Self {
        RouteOptions {
            min_entry_width: 2.2,
            min_length: 40.0,
            spacing: 0.5,
            smoothing: 2.5,
        }
    }
}

#[derive(PartialEq)]
struct Item(f64, u64);
impl Eq for Item {}
impl PartialOrd for Item {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Item {
    fn cmp(&self, o: &Self) -> Ordering {
        o.0.partial_cmp(&self.0)
            .unwrap_or(Ordering::Equal)
            .then(o.1.cmp(&self.1))
    }
}

impl LaneletMap {
    /// Drivable lanelets without a drivable predecessor.
    pub fn entries(&self) -> Vec<u64> {
        self.lanelets
            .iter()
            .filter(|l| l.is_drivable())
            .filter(|l| {
                !l.predecessors
                    .iter()
                    .any(|p| self.get(*p).is_some_and(|q| q.is_drivable()))
            })
            .map(|l| l.id)
            .collect()
    }

    /// Drivable lanelets without a drivable successor.
    pub fn exits(&self) -> Vec<u64> {
        self.lanelets
            .iter()
            .filter(|l| l.is_drivable())
            .filter(|l| {
                !l.successors
                    .iter()
                    .any(|p| self.get(*p).is_some_and(|q| q.is_drivable()))
            })
            .map(|l| l.id)
            .collect()
    }

    /// Shortest drivable lanelet sequence from `from` to every reachable lanelet
    /// (Dijkstra over successors weighted by length; terminates on cyclic graphs).
    pub fn shortest_paths(&self, from: u64) -> HashMap<u64, Vec<u64>> {
        let len: HashMap<u64, f64> = self.lanelets.iter().map(|l| (l.id, l.length())).collect();
        let mut best: HashMap<u64, f64> = HashMap::new();
        let mut prev: HashMap<u64, u64> = HashMap::new();
        let mut heap = BinaryHeap::new();
        best.insert(from, 0.0);
        heap.push(Item(0.0, from));
        while let Some(Item(d, id)) = heap.pop() {
            if d > *best.get(&id).unwrap_or(&f64::INFINITY) {
                continue;
            }
            let Some(l) = self.get(id) else { continue };
            for &n in &l.successors {
                if !self.get(n).is_some_and(|q| q.is_drivable()) {
                    continue;
                }
                let nd = d + len.get(&n).copied().unwrap_or(0.0);
                if nd < *best.get(&n).unwrap_or(&f64::INFINITY) {
                    best.insert(n, nd);
                    prev.insert(n, id);
                    heap.push(Item(nd, n));
                }
            }
        }
        let mut out = HashMap::new();
        for &id in best.keys() {
            let mut seq = vec![id];
            let mut cur = id;
            while let Some(&p) = prev.get(&cur) {
                seq.push(p);
                cur = p;
                if seq.len() > self.lanelets.len() {
                    break;
                }
            }
            seq.reverse();
            out.insert(id, seq);
        }
        out
    }

    /// For every drivable lanelet, from how many entries it can be reached. Circulating
    /// lanes are reached from many entries, approach lanes from one: this tells who has
    /// the right of way where two lanes merge, also on maps whose ring is not a cycle.
    pub fn entry_reach_counts(&self) -> HashMap<u64, usize> {
        let mut count: HashMap<u64, usize> = HashMap::new();
        for e in self.entries() {
            let mut seen = std::collections::HashSet::from([e]);
            let mut stack = vec![e];
            while let Some(id) = stack.pop() {
                *count.entry(id).or_default() += 1;
                let Some(l) = self.get(id) else { continue };
                for &n in &l.successors {
                    if self.get(n).is_some_and(|q| q.is_drivable()) && seen.insert(n) {
                        stack.push(n);
                    }
                }
            }
        }
        count
    }

    /// The joined, smoothed centerline of a lanelet sequence.
    pub fn route_path(&self, lanelets: &[u64], opts: &RouteOptions) -> Option<Path> {
        let mut raw: Vec<P2> = Vec::new();
        for id in lanelets {
            let c = self.get(*id)?.centerline();
            let skip = usize::from(!raw.is_empty());
            raw.extend(c.into_iter().skip(skip));
        }
        Path::smoothed(&raw, opts.spacing, opts.smoothing)
    }

    /// Every route from a drivable entry to a reachable exit, sorted by (entry, exit).
    pub fn routes(&self, opts: &RouteOptions) -> Vec<Route> {
        let exits = self.exits();
        let mut entries = self.entries();
        entries.sort_unstable();
        let mut routes = Vec::new();
        for e in entries.iter().copied() {
            if self
                .get(e)
                .is_none_or(|l| l.start_width() < opts.min_entry_width)
            {
                continue;
            }
            let sp = self.shortest_paths(e);
            let mut targets: Vec<u64> = exits
                .iter()
                .copied()
                .filter(|x| sp.contains_key(x))
                .collect();
            targets.sort_unstable();
            for x in targets {
                let seq = sp[&x].clone();
                let Some(path) = self.route_path(&seq, opts) else {
                    continue;
                };
                if path.length() < opts.min_length {
                    continue;
                }
                let raw_len: Vec<f64> = seq
                    .iter()
                    .map(|id| self.get(*id).map_or(0.0, |l| l.length()))
                    .collect();
                let total: f64 = raw_len.iter().sum::<f64>().max(1e-9);
                let scale = path.length() / total;
                let mut lanelet_start = Vec::with_capacity(seq.len());
                let mut acc = 0.0;
                for l in &raw_len {
                    lanelet_start.push(acc * scale);
                    acc += l;
                }
                let n = path.heading.len();
                let k = (6.0 / opts.spacing) as usize;
                let h0 = path.heading[k.min(n - 1)];
                let h1 = path.heading[n.saturating_sub(k + 1)];
                let turn = Turn::from_heading_change(h1 - h0);
                routes.push(Route {
                    lanelets: seq,
                    lanelet_start,
                    path,
                    turn,
                });
            }
        }
        self.drop_stacked(routes)
    }

    /// Drops isolated routes (reached from one entry only, joining no other lane) that
    /// lie on top of another, unconnected route for 10 m or more: a map quirk, e.g.
    /// Thiergarten's lanelets 48→49 drawn over the approach 51→52. Driving both would
    /// put vehicles into each other.
    fn drop_stacked(&self, routes: Vec<Route>) -> Vec<Route> {
        let reach = self.entry_reach_counts();
        let isolated = |r: &Route| {
            r.lanelets
                .iter()
                .all(|id| reach.get(id).is_none_or(|c| *c < 2))
        };
        let stacked = |r: &Route, q: &Route| {
            if r.lanelets.iter().any(|id| q.lanelets.contains(id)) {
                return false;
            }
            let mut hits = 0;
            let mut s = 0.0;
            while s < r.path.length() {
                let (p, h, _) = r.path.sample(s);
                let pr = q.path.project(p, 0.0, f64::INFINITY);
                let (_, hq, _) = q.path.sample(pr.s);
                if pr.dist2 < 1.8 * 1.8 && crate::geometry::wrap_pi(h - hq).abs() < 0.3 {
                    hits += 1;
                }
                s += 1.0;
            }
            hits >= 10
        };
        let drop: Vec<bool> = routes
            .iter()
            .map(|r| isolated(r) && routes.iter().any(|q| !std::ptr::eq(q, r) && stacked(r, q)))
            .collect();
        routes
            .into_iter()
            .zip(drop)
            .filter_map(|(r, d)| (!d).then_some(r))
            .collect()
    }
}
