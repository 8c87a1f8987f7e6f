//! ASAM OpenDRIVE 1.7 road network of a lanelet map, written beside every OpenSCENARIO
//! export (its `RoadNetwork/LogicFile`) so that a player has roads to drive on.
//!
//! One road per lanelet, one lane (`-1`, right of the reference line) per road: the
//! reference line runs along the lanelet's left bound (G1 cubic Hermite `paramPoly3`
//! pieces through its points, so the left bound is kept exactly), the lane's width follows
//! the distance to the right bound perpendicular to that line. A road's first and last
//! heading is set perpendicular to the lanelet's end edge, so that the lane edges of two
//! linked roads meet where the lanelets meet. Where lanelets merge or split, the link
//! cannot be direct in OpenDRIVE: the ends there become connecting roads of a junction
//! (the first metres of each outgoing lanelet at a split, the last metres of each incoming
//! one at a merge), with one connection per lanelet successor link.
//!
//! Positions are in the recording's local frame (UTM minus the recording's
//! `xUtmOrigin`/`yUtmOrigin`), the frame of the .xosc's `WorldPosition`s and of the
//! CommonRoad export; the header's `geoReference` says so as a PROJ string whose false
//! easting and northing take the origin off.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use crate::geometry::{dist, P2};
use crate::map::{Lanelet, LaneletMap};

use super::xml_escape;

/// The georeference of the local frame: the UTM origin it is shifted by and the zone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeoReference {
    /// UTM easting of the local origin (m): rounD's `xUtmOrigin`.
    pub x_utm_origin: f64,
    /// UTM northing of the local origin (m): rounD's `yUtmOrigin`.
    pub y_utm_origin: f64,
    /// A longitude of the site (degrees), for the UTM zone.
    pub lon: f64,
    /// A latitude of the site (degrees), for the hemisphere.
    pub lat: f64,
}

impl GeoReference {
    /// The georeference of a recording's meta (rounD's UTM origin and location).
    pub fn of(meta: &crate::dataset::RecordingMeta) -> GeoReference {
        GeoReference {
            x_utm_origin: meta.x_utm_origin,
            y_utm_origin: meta.y_utm_origin,
            lon: meta.lon_location,
            lat: meta.lat_location,
        }
    }

    /// The local frame as a PROJ string: UTM of the site's zone with the origin taken off
    /// the false easting and northing, so PROJ maps WGS84 straight to the file's x, y.
    pub fn proj(&self) -> String {
        let zone = (((self.lon + 180.0) / 6.0).floor() as i64).clamp(0, 59) + 1;
        let lon_0 = zone * 6 - 183;
        let north = if self.lat < 0.0 { 10_000_000.0 } else { 0.0 };
        format!(
            "+proj=tmerc +lat_0=0 +lon_0={lon_0} +k=0.9996 +x_0={} +y_0={} +ellps=WGS84 \
             +towgs84=0,0,0,0,0,0,0 +units=m +no_defs",
            500_000.0 - self.x_utm_origin,
            north - self.y_utm_origin
        )
    }
}

/// The OpenDRIVE lane type of a lanelet (its `laneletType`s, the most specific first).
pub fn lane_type(l: &Lanelet) -> &'static str {
    let has = |t: &str| l.types.iter().any(|x| x == t);
    if has("crosswalk") || has("sidewalk") {
        "sidewalk"
    } else if has("border") {
        "border"
    } else if has("bicycleLane") {
        "biking"
    } else if has("busLane") {
        "bus"
    } else if has("restricted") {
        "restricted"
    } else if l.is_drivable() {
        "driving"
    } else {
        "none"
    }
}

/// Road name of a lanelet's road: `lanelet ID`, with ` head` / ` tail` for the connecting
/// roads cut off its ends (readers map roads back to lanelets by it).
fn road_name(lanelet: u64, part: Part) -> String {
    match part {
        Part::Middle => format!("lanelet {lanelet}"),
        Part::Head => format!("lanelet {lanelet} head"),
        Part::Tail => format!("lanelet {lanelet} tail"),
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Part {
    Head,
    Middle,
    Tail,
}

/// Shortest and longest piece cut off a lanelet's end for a junction (m), as a share of
/// its length at most.
const CUT_MAX: f64 = 4.0;
const CUT_SHARE: f64 = 0.3;
/// Points of a bound closer than this to the previous one are dropped (m).
const MIN_STEP: f64 = 0.01;
/// Lanelet ends farther apart than this (m, on either bound) are not linked.
const SNAP: f64 = 0.5;
/// An end edge shorter than this (m) gives no direction: the chord gives the heading.
const MIN_EDGE: f64 = 0.05;
/// The narrowest width written (m): OpenDRIVE forbids links to zero-width lane ends.
const MIN_WIDTH: f64 = 0.01;

/// A lanelet's reference line: its left bound with a unit tangent per point and the
/// arc length of each Hermite piece, plus the right bound the width is measured to.
struct Reference {
    pts: Vec<P2>,
    tangents: Vec<P2>,
    right: Vec<P2>,
    /// The end edge's length where the tangent there is perpendicular to it (start, end):
    /// the width at that end, exactly.
    end_widths: [Option<f64>; 2],
}

impl Reference {
    /// The reference of `l`; `linked` says which ends (start, end) meet another lanelet's.
    fn new(l: &Lanelet, linked: (bool, bool)) -> Option<Reference> {
        let mut pts: Vec<P2> = Vec::with_capacity(l.left.len());
        for &p in &l.left {
            if pts.last().is_none_or(|q| dist(*q, p) >= MIN_STEP) {
                pts.push(p);
            }
        }
        // The bound's own end point ends the line.
        if let (Some(&end), true) = (l.left.last(), pts.len() > 1) {
            *pts.last_mut().expect("two points") = end;
        }
        if pts.len() < 2 || l.right.len() < 2 {
            return None;
        }
        let right = l.right.clone();
        let unit = |v: P2| {
            let n = v[0].hypot(v[1]);
            (n > 1e-12).then(|| [v[0] / n, v[1] / n])
        };
        let seg = |i: usize| unit([pts[i + 1][0] - pts[i][0], pts[i + 1][1] - pts[i][1]]);
        let n = pts.len();
        let mut tangents = Vec::with_capacity(n);
        let mut end_widths = [None, None];
        for i in 0..n {
            let t = if i == 0 || i == n - 1 {
                let chord = if i == 0 { seg(0) } else { seg(n - 2) }?;
                // Perpendicular to the end edge, when the edge is a sensible one.
                let r = if i == 0 {
                    right[0]
                } else {
                    right[right.len() - 1]
                };
                let e = [r[0] - pts[i][0], r[1] - pts[i][1]];
                let len = e[0].hypot(e[1]);
                let t = [-e[1] / len, e[0] / len];
                // Perpendicular to the end edge, so that linked lanes meet without a gap;
                // at a free end only when that is near the bound's own direction.
                let along = t[0] * chord[0] + t[1] * chord[1];
                let at_link = if i == 0 { linked.0 } else { linked.1 };
                if len >= MIN_EDGE && along > if at_link { -0.5 } else { 0.2 } {
                    end_widths[usize::from(i != 0)] = Some(len);
                    t
                } else {
                    chord
                }
            } else {
                let (a, b) = (seg(i - 1)?, seg(i)?);
                unit([a[0] + b[0], a[1] + b[1]]).unwrap_or(b)
            };
            tangents.push(t);
        }
        Some(Reference {
            pts,
            tangents,
            right,
            end_widths,
        })
    }

    /// Arc length from the start to each point.
    fn cumulative(&self) -> Vec<f64> {
        let mut s = vec![0.0];
        for i in 0..self.pts.len() - 1 {
            let len = self.piece(i).length();
            s.push(s[i] + len);
        }
        s
    }

    fn piece(&self, i: usize) -> Hermite {
        Hermite::new(
            self.pts[i],
            self.tangents[i],
            self.pts[i + 1],
            self.tangents[i + 1],
        )
    }

    /// Cuts the line at arc length `s` (inside piece `i`, at its parameter `p`): the point
    /// and tangent there become a point of the line, so both sides share them.
    fn insert_cut(&mut self, s: f64) {
        let cum = self.cumulative();
        let Some(i) =
            (0..cum.len() - 1).find(|&i| s > cum[i] + MIN_STEP && s < cum[i + 1] - MIN_STEP)
        else {
            return;
        };
        let h = self.piece(i);
        let p = h.param_at(s - cum[i]);
        let (pt, tan) = (h.point(p), h.unit_tangent(p));
        self.pts.insert(i + 1, pt);
        self.tangents.insert(i + 1, tan);
    }

    /// The lane width at a point of the line with unit tangent `t`: the distance along
    /// the right-hand normal to the right bound (the nearest point of it where the normal
    /// misses).
    fn width_at(&self, o: P2, t: P2) -> f64 {
        let d = [t[1], -t[0]];
        let mut best: Option<f64> = None;
        for w in self.right.windows(2) {
            let (a, b) = (w[0], w[1]);
            let e = [b[0] - a[0], b[1] - a[1]];
            let den = d[0] * (-e[1]) - d[1] * (-e[0]);
            if den.abs() < 1e-12 {
                continue;
            }
            let r = [a[0] - o[0], a[1] - o[1]];
            let lambda = (r[0] * (-e[1]) - r[1] * (-e[0])) / den;
            let mu = (d[0] * r[1] - d[1] * r[0]) / den;
            if lambda >= 0.0 && (-1e-9..=1.0 + 1e-9).contains(&mu) {
                best = Some(best.map_or(lambda, |b: f64| b.min(lambda)));
            }
        }
        let nearest = crate::geometry::distance_to_polyline(o, &self.right);
        match best {
            Some(b) if b <= 2.0 * nearest + 1.0 => b,
            _ => nearest,
        }
        .max(MIN_WIDTH)
    }
}

/// A cubic Hermite piece from `p0` (unit tangent `t0`) to `p1` (`t1`), the tangents scaled
/// by the chord: the curve of an OpenDRIVE `paramPoly3` with `pRange="normalized"`.
#[derive(Debug, Clone, Copy)]
struct Hermite {
    p0: P2,
    hdg: f64,
    /// Local coefficients (u, v): a = 0, b = (chord, 0), c, d.
    b: f64,
    c: P2,
    d: P2,
}

impl Hermite {
    fn new(p0: P2, t0: P2, p1: P2, t1: P2) -> Hermite {
        let hdg = t0[1].atan2(t0[0]);
        let (sn, cs) = hdg.sin_cos();
        let local = |v: P2| [cs * v[0] + sn * v[1], -sn * v[0] + cs * v[1]];
        let chord = dist(p0, p1);
        let dd = local([p1[0] - p0[0], p1[1] - p0[1]]);
        let m1 = local([t1[0] * chord, t1[1] * chord]);
        let m0 = [chord, 0.0];
        Hermite {
            p0,
            hdg,
            b: chord,
            c: [
                3.0 * dd[0] - 2.0 * m0[0] - m1[0],
                3.0 * dd[1] - 2.0 * m0[1] - m1[1],
            ],
            d: [-2.0 * dd[0] + m0[0] + m1[0], -2.0 * dd[1] + m0[1] + m1[1]],
        }
    }

    fn local_point(&self, p: f64) -> P2 {
        [
            self.b * p + self.c[0] * p * p + self.d[0] * p * p * p,
            self.c[1] * p * p + self.d[1] * p * p * p,
        ]
    }

    fn local_derivative(&self, p: f64) -> P2 {
        [
            self.b + 2.0 * self.c[0] * p + 3.0 * self.d[0] * p * p,
            2.0 * self.c[1] * p + 3.0 * self.d[1] * p * p,
        ]
    }

    fn rotate(&self, v: P2) -> P2 {
        let (sn, cs) = self.hdg.sin_cos();
        [cs * v[0] - sn * v[1], sn * v[0] + cs * v[1]]
    }

    fn point(&self, p: f64) -> P2 {
        let g = self.rotate(self.local_point(p));
        [self.p0[0] + g[0], self.p0[1] + g[1]]
    }

    fn unit_tangent(&self, p: f64) -> P2 {
        let g = self.rotate(self.local_derivative(p));
        let n = g[0].hypot(g[1]).max(1e-12);
        [g[0] / n, g[1] / n]
    }

    /// Arc length from 0 to `p` (Gauss–Legendre, 8 points on each of 8 sub-intervals).
    fn length_to(&self, p: f64) -> f64 {
        const X: [f64; 4] = [
            0.183_434_642_495_649_8,
            0.525_532_409_916_329,
            0.796_666_477_413_626_7,
            0.960_289_856_497_536_3,
        ];
        const W: [f64; 4] = [
            0.362_683_783_378_362,
            0.313_706_645_877_887_3,
            0.222_381_034_453_374_5,
            0.101_228_536_290_376_3,
        ];
        let parts = 8;
        let h = p / parts as f64;
        let mut total = 0.0;
        for k in 0..parts {
            let mid = (k as f64 + 0.5) * h;
            for (x, w) in X.iter().zip(W) {
                for sign in [-1.0, 1.0] {
                    let d = self.local_derivative(mid + sign * x * h / 2.0);
                    total += w * d[0].hypot(d[1]) * h / 2.0;
                }
            }
        }
        total
    }

    fn length(&self) -> f64 {
        self.length_to(1.0)
    }

    /// The parameter at arc length `s` (bisection; the speed is never zero).
    fn param_at(&self, s: f64) -> f64 {
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            if self.length_to(mid) < s {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }
}

/// One road of the network: a stretch of a lanelet's reference line.
struct Road {
    id: usize,
    lanelet: u64,
    part: Part,
    lane_type: &'static str,
    /// Index of the lanelet's reference and the range of its points this road spans.
    reference: usize,
    from: usize,
    to: usize,
    junction: Option<usize>,
    predecessor: Option<Link>,
    successor: Option<Link>,
}

#[derive(Debug, Clone, Copy)]
enum Link {
    /// Another road, touched at its start (`true`) or end.
    Road(usize, bool),
    Junction(usize),
}

struct Connection {
    incoming: usize,
    connecting: usize,
}

/// Where lanelet ends meet: the lanelets ending and starting there and their links.
#[derive(Default)]
struct Node {
    ins: Vec<usize>,
    outs: Vec<usize>,
    links: Vec<(usize, usize)>,
}

/// The OpenDRIVE 1.7 document of `map` (every lanelet a road, see the module docs), with
/// the georeference when known.
pub fn to_xodr(map: &LaneletMap, geo: Option<&GeoReference>, date: &str) -> String {
    let mut owned: Vec<Lanelet> = map.lanelets.clone();
    let n = owned.len();
    let index: BTreeMap<u64, usize> = owned.iter().enumerate().map(|(i, l)| (l.id, i)).collect();
    let ends_meet = |a: &Lanelet, b: &Lanelet| match (
        a.left.last(),
        a.right.last(),
        b.left.first(),
        b.right.first(),
    ) {
        (Some(&al), Some(&ar), Some(&bl), Some(&br)) => {
            dist(al, bl) <= SNAP && dist(ar, br) <= SNAP
        }
        _ => false,
    };
    // Successor links (both directions of the map's relations), where the ends meet: the
    // map's links between lanelets whose end edges lie apart cannot be continuous roads.
    let mut links: Vec<(usize, usize)> = Vec::new();
    for (i, l) in owned.iter().enumerate() {
        let succ = l
            .successors
            .iter()
            .filter_map(|s| index.get(s).map(|&j| (i, j)));
        let pred = l
            .predecessors
            .iter()
            .filter_map(|p| index.get(p).map(|&j| (j, i)));
        links.extend(succ.chain(pred));
    }
    links.sort_unstable();
    links.dedup();
    links.retain(|&(i, j)| i != j && ends_meet(&owned[i], &owned[j]));

    // Nodes: where lanelet ends meet (union-find over 2i = start of i, 2i + 1 = end of i).
    let mut parent: Vec<usize> = (0..2 * n).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for &(i, j) in &links {
        let (a, b) = (find(&mut parent, 2 * i + 1), find(&mut parent, 2 * j));
        parent[a] = b;
    }
    let mut nodes: BTreeMap<usize, Node> = BTreeMap::new();
    for &(i, j) in &links {
        let root = find(&mut parent, 2 * j);
        let e = nodes.entry(root).or_default();
        if !e.ins.contains(&i) {
            e.ins.push(i);
        }
        if !e.outs.contains(&j) {
            e.outs.push(j);
        }
        e.links.push((i, j));
    }
    // One edge per node, the first outgoing lanelet's start edge, shared by every end that
    // meets there: linked lanes then meet without a gap (the maps' own ends differ by a
    // few centimetres in places).
    for node in nodes.values() {
        let j0 = *node
            .outs
            .iter()
            .min()
            .expect("a node has an outgoing lanelet");
        let (l0, r0) = (owned[j0].left[0], owned[j0].right[0]);
        for &i in &node.ins {
            *owned[i].left.last_mut().expect("ends meet") = l0;
            *owned[i].right.last_mut().expect("ends meet") = r0;
        }
        for &j in &node.outs {
            owned[j].left[0] = l0;
            owned[j].right[0] = r0;
        }
    }
    let lanelets: Vec<&Lanelet> = owned.iter().collect();
    let mut linked = vec![(false, false); n];
    for &(i, j) in &links {
        linked[i].1 = true;
        linked[j].0 = true;
    }
    let mut refs: Vec<Option<Reference>> = lanelets
        .iter()
        .zip(&linked)
        .map(|(l, &k)| Reference::new(l, k))
        .collect();
    links.retain(|&(i, j)| refs[i].is_some() && refs[j].is_some());
    for node in nodes.values_mut() {
        node.links
            .retain(|&(i, j)| refs[i].is_some() && refs[j].is_some());
        node.ins.retain(|&i| refs[i].is_some());
        node.outs.retain(|&j| refs[j].is_some());
    }
    nodes.retain(|_, node| !node.links.is_empty());
    // Which ends become connecting roads: heads of the outgoing lanelets at a split,
    // tails of the incoming ones at a merge.
    let mut head_cut = vec![false; n];
    let mut tail_cut = vec![false; n];
    for node in nodes.values() {
        if node.outs.len() > 1 {
            node.outs.iter().for_each(|&j| head_cut[j] = true);
        } else if node.ins.len() > 1 {
            node.ins.iter().for_each(|&i| tail_cut[i] = true);
        }
    }
    // Cut points, then each lanelet's pieces as point ranges.
    let mut pieces: Vec<[Option<(usize, usize)>; 3]> = vec![[None; 3]; n];
    for i in 0..n {
        let Some(r) = refs[i].as_mut() else { continue };
        let total = *r.cumulative().last().expect("two points");
        let cut = (CUT_SHARE * total).min(CUT_MAX);
        if head_cut[i] {
            r.insert_cut(cut);
        }
        if tail_cut[i] {
            r.insert_cut(total - cut);
        }
        let cum = r.cumulative();
        let last = r.pts.len() - 1;
        let near = |s: f64| {
            (0..=last)
                .min_by(|&a, &b| (cum[a] - s).abs().total_cmp(&(cum[b] - s).abs()))
                .expect("points")
        };
        let h = if head_cut[i] { near(cut) } else { 0 };
        let t = if tail_cut[i] { near(total - cut) } else { last };
        if h > 0 && h < t {
            pieces[i][0] = Some((0, h));
        } else {
            head_cut[i] = false;
        }
        let h = if head_cut[i] { h } else { 0 };
        if t < last && t > h {
            pieces[i][2] = Some((t, last));
        } else {
            tail_cut[i] = false;
        }
        let t = if tail_cut[i] { t } else { last };
        pieces[i][1] = Some((h, t));
    }

    // Roads: the middle of every lanelet first, then connecting roads per junction.
    let mut roads: Vec<Road> = Vec::new();
    let mut middle = vec![usize::MAX; n];
    for i in 0..n {
        if let Some((from, to)) = pieces[i][1] {
            middle[i] = roads.len();
            roads.push(Road {
                id: roads.len() + 1,
                lanelet: lanelets[i].id,
                part: Part::Middle,
                lane_type: lane_type(lanelets[i]),
                reference: i,
                from,
                to,
                junction: None,
                predecessor: None,
                successor: None,
            });
        }
    }
    let mut junctions: Vec<Vec<Connection>> = Vec::new();
    for node in nodes.values() {
        let (ins, outs) = (&node.ins, &node.outs);
        if ins.len() == 1 && outs.len() == 1 {
            let (i, j) = (middle[ins[0]], middle[outs[0]]);
            roads[i].successor = Some(Link::Road(j, true));
            roads[j].predecessor = Some(Link::Road(i, false));
            continue;
        }
        let jid = junctions.len();
        let mut conns = Vec::new();
        let split = outs.len() > 1;
        {
            for &(i, j) in &node.links {
                let (owner, part, piece) = if split {
                    (j, Part::Head, pieces[j][0])
                } else {
                    (i, Part::Tail, pieces[i][2])
                };
                let Some((from, to)) = piece else { continue };
                let c = roads.len();
                roads.push(Road {
                    id: c + 1,
                    lanelet: lanelets[owner].id,
                    part,
                    lane_type: lane_type(lanelets[owner]),
                    reference: owner,
                    from,
                    to,
                    junction: Some(jid),
                    predecessor: Some(Link::Road(middle[i], false)),
                    successor: Some(Link::Road(middle[j], true)),
                });
                conns.push(Connection {
                    incoming: middle[i],
                    connecting: c,
                });
            }
        }
        if conns.is_empty() {
            continue;
        }
        for &i in ins {
            roads[middle[i]].successor = Some(Link::Junction(jid));
        }
        for &j in outs {
            roads[middle[j]].predecessor = Some(Link::Junction(jid));
        }
        junctions.push(conns);
    }

    // The document.
    let refs: Vec<Option<Reference>> = refs;
    let (lo, hi) = map.bounds();
    let mut x = String::with_capacity(4096 * roads.len());
    x.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<OpenDRIVE>\n");
    let _ = writeln!(
        x,
        "  <header revMajor=\"1\" revMinor=\"7\" name=\"{}\" version=\"1\" date=\"{date}T00:00:00\" \
         north=\"{}\" south=\"{}\" east=\"{}\" west=\"{}\" vendor=\"PITA Studio\">",
        xml_escape(&map.name),
        hi[1],
        lo[1],
        hi[0],
        lo[0]
    );
    if let Some(g) = geo {
        let _ = writeln!(
            x,
            "    <geoReference><![CDATA[{}]]></geoReference>",
            g.proj()
        );
    }
    x.push_str(
        "    <!-- Frame: the recording's local frame (UTM minus its xUtmOrigin/yUtmOrigin), the \
         frame of the OpenSCENARIO WorldPositions and of the CommonRoad lanelets. One road per \
         lanelet, named after it; its reference line is the lanelet's left bound. -->\n",
    );
    x.push_str("  </header>\n");
    for road in &roads {
        let r = refs[road.reference]
            .as_ref()
            .expect("roads have references");
        write_road(&mut x, road, r, &roads);
    }
    for (jid, conns) in junctions.iter().enumerate() {
        let _ = writeln!(
            x,
            "  <junction id=\"{}\" name=\"junction {}\" type=\"default\">",
            jid + 1,
            jid + 1
        );
        for (k, c) in conns.iter().enumerate() {
            let _ = writeln!(
                x,
                "    <connection id=\"{k}\" incomingRoad=\"{}\" connectingRoad=\"{}\" \
                 contactPoint=\"start\">\n      <laneLink from=\"-1\" to=\"-1\"/>\n    </connection>",
                roads[c.incoming].id, roads[c.connecting].id
            );
        }
        x.push_str("  </junction>\n");
    }
    x.push_str("</OpenDRIVE>\n");
    x
}

fn link_xml(x: &mut String, tag: &str, link: Link, roads: &[Road]) {
    match link {
        Link::Road(r, start) => {
            let _ = writeln!(
                x,
                "      <{tag} elementType=\"road\" elementId=\"{}\" contactPoint=\"{}\"/>",
                roads[r].id,
                if start { "start" } else { "end" }
            );
        }
        Link::Junction(j) => {
            let _ = writeln!(
                x,
                "      <{tag} elementType=\"junction\" elementId=\"{}\"/>",
                j + 1
            );
        }
    }
}

fn write_road(x: &mut String, road: &Road, r: &Reference, roads: &[Road]) {
    let pieces: Vec<(usize, Hermite)> = (road.from..road.to).map(|i| (i, r.piece(i))).collect();
    let lengths: Vec<f64> = pieces.iter().map(|(_, h)| h.length()).collect();
    let total: f64 = lengths.iter().sum();
    let _ = writeln!(
        x,
        "  <road name=\"{}\" length=\"{total}\" id=\"{}\" junction=\"{}\" rule=\"RHT\">",
        road_name(road.lanelet, road.part),
        road.id,
        road.junction.map_or(-1, |j| j as i64 + 1)
    );
    x.push_str("    <link>\n");
    if let Some(l) = road.predecessor {
        link_xml(x, "predecessor", l, roads);
    }
    if let Some(l) = road.successor {
        link_xml(x, "successor", l, roads);
    }
    x.push_str("    </link>\n    <type s=\"0\" type=\"town\"/>\n    <planView>\n");
    let mut s = 0.0;
    for ((_, h), len) in pieces.iter().zip(&lengths) {
        let _ = writeln!(
            x,
            "      <geometry s=\"{s}\" x=\"{}\" y=\"{}\" hdg=\"{}\" length=\"{len}\">\n        \
             <paramPoly3 aU=\"0\" bU=\"{}\" cU=\"{}\" dU=\"{}\" aV=\"0\" bV=\"0\" cV=\"{}\" \
             dV=\"{}\" pRange=\"normalized\"/>\n      </geometry>",
            h.p0[0], h.p0[1], h.hdg, h.b, h.c[0], h.d[0], h.c[1], h.d[1]
        );
        s += len;
    }
    x.push_str("    </planView>\n    <lanes>\n      <laneSection s=\"0\">\n");
    x.push_str(
        "        <center>\n          <lane id=\"0\" type=\"none\" level=\"false\"/>\n        \
         </center>\n        <right>\n",
    );
    let _ = writeln!(
        x,
        "          <lane id=\"-1\" type=\"{}\" level=\"false\">",
        road.lane_type
    );
    let lane_link = |l: Option<Link>| matches!(l, Some(Link::Road(..)));
    if lane_link(road.predecessor) || lane_link(road.successor) {
        x.push_str("            <link>\n");
        if lane_link(road.predecessor) {
            x.push_str("              <predecessor id=\"-1\"/>\n");
        }
        if lane_link(road.successor) {
            x.push_str("              <successor id=\"-1\"/>\n");
        }
        x.push_str("            </link>\n");
    }
    let mut s0 = 0.0;
    let mut previous: Option<[f64; 4]> = None;
    for ((i, h), len) in pieces.iter().zip(&lengths) {
        let poly = width_poly(*i, h, *len, r);
        let [a, b, c, d] = poly;
        // A constant width that goes on is not declared again.
        let constant = b == 0.0 && c == 0.0 && d == 0.0;
        if constant && previous.is_some_and(|p| p == poly) {
            s0 += len;
            continue;
        }
        previous = Some(poly);
        let _ = writeln!(
            x,
            "            <width sOffset=\"{s0}\" a=\"{a}\" b=\"{b}\" c=\"{c}\" d=\"{d}\"/>"
        );
        s0 += len;
    }
    x.push_str(
        "          </lane>\n        </right>\n      </laneSection>\n    </lanes>\n  </road>\n",
    );
}

/// The width over piece `i` as a cubic in ds: exact at both ends (so adjacent pieces and
/// linked roads meet), least squares in between.
fn width_poly(i: usize, h: &Hermite, len: f64, r: &Reference) -> [f64; 4] {
    let at = |p: f64| r.width_at(h.point(p), h.unit_tangent(p));
    let w0 = r.end_widths[0]
        .filter(|_| i == 0)
        .unwrap_or_else(|| at(0.0));
    let w1 = r.end_widths[1]
        .filter(|_| i + 2 == r.pts.len())
        .unwrap_or_else(|| at(1.0));
    if len < 1e-6 {
        return [w0, 0.0, 0.0, 0.0];
    }
    let (mut sgg, mut sgh, mut shh, mut sgr, mut shr) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for k in 1..8 {
        let p = k as f64 / 8.0;
        let ds = h.length_to(p);
        let rres = at(p) - w0 - (w1 - w0) * ds / len;
        let g = ds * ds - len * ds;
        let hh = ds * ds * ds - len * ds * ds;
        sgg += g * g;
        sgh += g * hh;
        shh += hh * hh;
        sgr += g * rres;
        shr += hh * rres;
    }
    let det = sgg * shh - sgh * sgh;
    let (alpha, beta) = if det.abs() > 1e-18 * (sgg * shh).max(1e-300) {
        ((sgr * shh - shr * sgh) / det, (sgg * shr - sgh * sgr) / det)
    } else {
        (0.0, 0.0)
    };
    [w0, (w1 - w0) / len - alpha * len, alpha - beta * len, beta]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lanelet(id: u64, left: Vec<P2>, right: Vec<P2>, succ: Vec<u64>) -> Lanelet {
        Lanelet {
            id,
            left,
            right,
            predecessors: vec![],
            successors: succ,
            adjacent_left: None,
            adjacent_right: None,
            types: vec!["urban".into()],
        }
    }

    #[test]
    fn hermite_pieces_pass_through_the_points_with_their_tangents() {
        let h = Hermite::new([1.0, 2.0], [0.0, 1.0], [4.0, 6.0], [1.0, 0.0]);
        let end = h.point(1.0);
        assert!(
            (end[0] - 4.0).abs() < 1e-12 && (end[1] - 6.0).abs() < 1e-12,
            "{end:?}"
        );
        let t = h.unit_tangent(1.0);
        assert!((t[0] - 1.0).abs() < 1e-12 && t[1].abs() < 1e-12, "{t:?}");
        assert!((h.hdg - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        // A straight piece is as long as its chord.
        let s = Hermite::new([0.0, 0.0], [1.0, 0.0], [3.0, 0.0], [1.0, 0.0]);
        assert!((s.length() - 3.0).abs() < 1e-12);
        assert!((s.param_at(1.5) - 0.5).abs() < 1e-9);
    }

    #[test]
    fn a_straight_lanelet_is_one_road_of_its_width_and_a_split_is_a_junction() {
        // 0 → {1, 2}: a split; 1 continues straight, 2 bends away.
        let l0 = lanelet(
            10,
            vec![[0.0, 3.5], [10.0, 3.5], [20.0, 3.5]],
            vec![[0.0, 0.0], [20.0, 0.0]],
            vec![11, 12],
        );
        let l1 = lanelet(
            11,
            vec![[20.0, 3.5], [40.0, 3.5]],
            vec![[20.0, 0.0], [40.0, 0.0]],
            vec![],
        );
        let l2 = lanelet(
            12,
            vec![[20.0, 3.5], [30.0, 5.0], [40.0, 9.0]],
            vec![[20.0, 0.0], [30.0, 1.5], [40.0, 5.5]],
            vec![],
        );
        let map = LaneletMap::new("test".into(), vec![l0, l1, l2]);
        let x = to_xodr(&map, None, "2026-01-01");
        // Lanelet 10's road: 20 m at width 3.5, its successor the junction.
        assert!(
            x.contains("<road name=\"lanelet 10\" length=\"20\" id=\"1\" junction=\"-1\""),
            "{x}"
        );
        assert!(x.contains("a=\"3.5\" b=\"0\" c=\"0\" d=\"0\""), "{x}");
        assert!(x.contains("<successor elementType=\"junction\" elementId=\"1\"/>"));
        // The heads of 11 and 12 are the junction's connecting roads, 4 m long.
        assert!(x.contains("name=\"lanelet 11 head\""), "{x}");
        assert!(x.contains("name=\"lanelet 12 head\""));
        assert_eq!(x.matches("<connection ").count(), 2);
        assert_eq!(x.matches("<road ").count(), 5);
        assert!(!x.contains("NaN") && !x.contains("inf"));
    }

    #[test]
    fn the_georeference_takes_the_origin_off_utm() {
        let g = GeoReference {
            x_utm_origin: 295_530.0,
            y_utm_origin: 5_627_950.0,
            lon: 6.0953,
            lat: 50.7657,
        };
        let p = g.proj();
        assert!(p.contains("+lon_0=9 "), "{p}");
        assert!(p.contains("+x_0=204470 +y_0=-5627950 "), "{p}");
    }
}
