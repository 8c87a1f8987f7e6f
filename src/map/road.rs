//! How far a point lies off the road: the distance (m) from the drivable lanelets, with
//! every lane that ends at the map's edge continued straight on, because the road goes on
//! where the recorded area stops (a faster variant drives further than its recording did).
//! Exact near the road (within 1.5 m: 0 inside a drivable polygon, else the distance to the
//! nearest outline), where the [`OFF_ROAD`] line is drawn; further out a raster read
//! bilinearly (its cells near the road exact, a distance transform beyond). Continuous
//! throughout, as the goal solver's forward differences need; a measure for the check and
//! the evaluation.

use crate::geometry::{bounds, fill_polygon, point_in_polygon, point_segment_distance, P2};

use super::LaneletMap;

/// How far (m) off the drivable lanelets a vehicle's centre may be and still count as on
/// the road: lane polygons of the maps are drawn tight, and recorded vehicles cut corners.
pub const OFF_ROAD: f64 = 0.5;

/// Raster cell (m).
const CELL: f64 = 0.25;
/// How far the raster reaches beyond the map's bounds (m); beyond it a point reads the
/// nearest border cell.
const PAD: f64 = 40.0;
/// How far a lane that ends at the map's edge is continued (m): past the raster's pad.
const CONTINUED: f64 = 2.0 * PAD;
/// A lane's end counts as the map's edge within this distance of the bounds (m).
const EDGE: f64 = 15.0;
/// Cells this near the road (m, by the transform) hold the exact distance to the outlines;
/// between `NEAR − 1` and `NEAR` it fades into the transform's, so the field stays
/// continuous.
const NEAR: f64 = 3.0;
/// Side of the buckets the outlines' segments are filed in for the exact distances (m).
const BUCKET: f64 = 4.0;

/// The distance from the drivable area (0 on it) of every point near a map.
#[derive(Debug, Clone, PartialEq)]
pub struct RoadDistance {
    origin: P2,
    nx: usize,
    ny: usize,
    /// Distance (m) of each cell's centre from the drivable area: exact near it, the
    /// transform's (centre to nearest drivable centre, less half a cell) further out.
    d: Vec<f32>,
    /// The outlines, for the exact distance where the raster reads near the road.
    segments: Segments,
}

impl RoadDistance {
    /// The field of `map`'s drivable lanelets, ends at the map's edge continued.
    pub fn new(map: &LaneletMap) -> RoadDistance {
        let (lo, hi) = map.bounds();
        let origin = [lo[0] - PAD, lo[1] - PAD];
        let nx = ((hi[0] - lo[0] + 2.0 * PAD) / CELL).ceil() as usize + 1;
        let ny = ((hi[1] - lo[1] + 2.0 * PAD) / CELL).ceil() as usize + 1;
        let mut inside = vec![false; nx * ny];
        let mut polys: Vec<Vec<P2>> = Vec::new();
        let drivable = |id: &u64| map.get(*id).is_some_and(|l| l.is_drivable());
        // At the edge it heads out of: within EDGE of that side of the bounds, heading
        // within 60° of straight out.
        let leaves = |p: P2, u: P2| {
            (u[0] < -0.5 && p[0] - lo[0] < EDGE)
                || (u[0] > 0.5 && hi[0] - p[0] < EDGE)
                || (u[1] < -0.5 && p[1] - lo[1] < EDGE)
                || (u[1] > 0.5 && hi[1] - p[1] < EDGE)
        };
        for l in map.lanelets.iter().filter(|l| l.is_drivable()) {
            polys.push(l.polygon());
            let (n, m) = (l.left.len(), l.right.len());
            if n < 2 || m < 2 {
                continue;
            }
            // A lane's last (first) edge pushed on along its own last (first) segment.
            let mut continued = |a: P2, b: P2, da: P2, db: P2| {
                let dir = [(da[0] + db[0]) / 2.0, (da[1] + db[1]) / 2.0];
                let len = dir[0].hypot(dir[1]);
                let mid = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
                if len > 1e-9 && leaves(mid, [dir[0] / len, dir[1] / len]) {
                    let s = CONTINUED / len;
                    let far = |p: P2| [p[0] + s * dir[0], p[1] + s * dir[1]];
                    polys.push(vec![a, far(a), far(b), b]);
                }
            };
            let sub = |p: P2, q: P2| [p[0] - q[0], p[1] - q[1]];
            if !l.successors.iter().any(drivable) {
                let (a, b) = (l.left[n - 1], l.right[m - 1]);
                continued(a, b, sub(a, l.left[n - 2]), sub(b, l.right[m - 2]));
            }
            if !l.predecessors.iter().any(drivable) {
                let (a, b) = (l.left[0], l.right[0]);
                continued(a, b, sub(a, l.left[1]), sub(b, l.right[1]));
            }
        }
        for poly in &polys {
            fill_polygon(poly, origin, CELL, (nx, ny), |k| inside[k] = true);
        }
        let segments = Segments::new(&polys, origin, nx, ny);
        let d = distance_transform(&inside, nx, ny)
            .into_iter()
            .enumerate()
            .map(|(k, d2)| {
                if inside[k] {
                    return 0.0;
                }
                // From a drivable cell's centre to the area's edge is half a cell on average.
                let far = (d2.sqrt() * CELL - CELL / 2.0).max(0.0);
                if far >= NEAR {
                    return far as f32;
                }
                let c = [
                    origin[0] + ((k % nx) as f64 + 0.5) * CELL,
                    origin[1] + ((k / nx) as f64 + 0.5) * CELL,
                ];
                // Outside every polygon, the distance to their union is the distance to
                // the nearest of their edges (shared edges included: they are no nearer).
                let exact = segments.nearest(c).min(far + CELL);
                let w = (far - (NEAR - 1.0)).clamp(0.0, 1.0);
                (exact * (1.0 - w) + far * w) as f32
            })
            .collect();
        RoadDistance {
            origin,
            nx,
            ny,
            d,
            segments,
        }
    }

    /// Distance (m) of `p` from the drivable area, 0 on it. Within 1.5 m of the road,
    /// exact (0 inside a drivable polygon, else the distance to the nearest outline);
    /// further out, the raster read bilinearly, faded into the exact over the last half
    /// metre, so it is continuous; beyond the raster, the nearest border cell's.
    pub fn at(&self, p: P2) -> f64 {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return 0.0;
        }
        let r = self.raster(p);
        let w = ((r - (NEAR - 1.5)) / 0.5).clamp(0.0, 1.0);
        if w >= 1.0 {
            return r;
        }
        let exact = self.segments.exact(p).min(r + CELL);
        exact * (1.0 - w) + r * w
    }

    /// The raster read bilinearly between cell centres (under-reads by up to half a cell
    /// across a ridge, where two outlines are equally near).
    fn raster(&self, p: P2) -> f64 {
        if self.nx < 2 || self.ny < 2 || !(p[0].is_finite() && p[1].is_finite()) {
            return 0.0;
        }
        let fx = ((p[0] - self.origin[0]) / CELL - 0.5).clamp(0.0, (self.nx - 1) as f64);
        let fy = ((p[1] - self.origin[1]) / CELL - 0.5).clamp(0.0, (self.ny - 1) as f64);
        let (i, j) = (
            (fx as usize).min(self.nx - 2),
            (fy as usize).min(self.ny - 2),
        );
        let (tx, ty) = (fx - i as f64, fy - j as f64);
        let v = |i: usize, j: usize| self.d[j * self.nx + i] as f64;
        let a = v(i, j) * (1.0 - tx) + v(i + 1, j) * tx;
        let b = v(i, j + 1) * (1.0 - tx) + v(i + 1, j + 1) * tx;
        a * (1.0 - ty) + b * ty
    }
}

/// The polygons' edges filed by the buckets they pass within [`NEAR`] (and two cells) of,
/// so a point's nearest edge within that distance is among its own bucket's; and, per
/// bucket, the polygons that may hold its points.
#[derive(Debug, Clone, PartialEq)]
struct Segments {
    origin: P2,
    bx: usize,
    by: usize,
    buckets: Vec<Vec<(P2, P2)>>,
    holders: Vec<Vec<usize>>,
    polys: Vec<Vec<P2>>,
}

impl Segments {
    fn new(polys: &[Vec<P2>], origin: P2, nx: usize, ny: usize) -> Segments {
        let bx = ((nx as f64 * CELL) / BUCKET).ceil() as usize + 1;
        let by = ((ny as f64 * CELL) / BUCKET).ceil() as usize + 1;
        let mut buckets = vec![Vec::new(); bx * by];
        let mut holders = vec![Vec::new(); bx * by];
        let reach = NEAR + 2.0 * CELL;
        let bucket = |v: f64, o: f64, n: usize| (((v - o) / BUCKET).max(0.0) as usize).min(n - 1);
        for (k, poly) in polys.iter().enumerate() {
            let (lo, hi) = bounds(poly);
            for j in bucket(lo[1], origin[1], by)..=bucket(hi[1], origin[1], by) {
                for i in bucket(lo[0], origin[0], bx)..=bucket(hi[0], origin[0], bx) {
                    holders[j * bx + i].push(k);
                }
            }
            for (i, &a) in poly.iter().enumerate() {
                let b = poly[(i + 1) % poly.len()];
                let (x0, x1) = (a[0].min(b[0]) - reach, a[0].max(b[0]) + reach);
                let (y0, y1) = (a[1].min(b[1]) - reach, a[1].max(b[1]) + reach);
                for j in bucket(y0, origin[1], by)..=bucket(y1, origin[1], by) {
                    for i in bucket(x0, origin[0], bx)..=bucket(x1, origin[0], bx) {
                        buckets[j * bx + i].push((a, b));
                    }
                }
            }
        }
        Segments {
            origin,
            bx,
            by,
            buckets,
            holders,
            polys: polys.to_vec(),
        }
    }

    fn bucket(&self, p: P2) -> usize {
        let i = (((p[0] - self.origin[0]) / BUCKET).max(0.0) as usize).min(self.bx - 1);
        let j = (((p[1] - self.origin[1]) / BUCKET).max(0.0) as usize).min(self.by - 1);
        j * self.bx + i
    }

    /// Distance (m) from `p` to the union of the polygons: 0 inside one, else to the
    /// nearest filed edge (infinite when none is near).
    fn exact(&self, p: P2) -> f64 {
        let b = self.bucket(p);
        if self.holders[b]
            .iter()
            .any(|&k| point_in_polygon(p, &self.polys[k]))
        {
            return 0.0;
        }
        self.nearest(p)
    }

    /// Distance (m) from `p` to the nearest filed edge (infinite when none is near).
    fn nearest(&self, p: P2) -> f64 {
        self.buckets[self.bucket(p)]
            .iter()
            .map(|&(a, b)| point_segment_distance(p, a, b))
            .fold(f64::INFINITY, f64::min)
    }
}

/// Squared distance (in cells) of every cell from the nearest `inside` cell: Felzenszwalb
/// and Huttenlocher's exact transform, by rows then by columns.
fn distance_transform(inside: &[bool], nx: usize, ny: usize) -> Vec<f64> {
    // Far beyond any squared distance on the raster, small enough that adding one keeps
    // its precision.
    const FAR: f64 = 1e12;
    let mut g: Vec<f64> = inside.iter().map(|&b| if b { 0.0 } else { FAR }).collect();
    let n = nx.max(ny);
    let (mut f, mut out) = (vec![0.0; n], vec![0.0; n]);
    let (mut v, mut z) = (vec![0usize; n], vec![0.0; n + 1]);
    for j in 0..ny {
        f[..nx].copy_from_slice(&g[j * nx..(j + 1) * nx]);
        lower_envelope(&f[..nx], &mut out[..nx], &mut v, &mut z);
        g[j * nx..(j + 1) * nx].copy_from_slice(&out[..nx]);
    }
    for i in 0..nx {
        for j in 0..ny {
            f[j] = g[j * nx + i];
        }
        lower_envelope(&f[..ny], &mut out[..ny], &mut v, &mut z);
        for j in 0..ny {
            g[j * nx + i] = out[j];
        }
    }
    g
}

/// One line of the transform: `out[q] = min_p (q − p)² + f[p]`.
fn lower_envelope(f: &[f64], out: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    let mut k = 0;
    v[0] = 0;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    let cross = |q: usize, p: usize| {
        ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q as f64 - p as f64))
    };
    for q in 1..n {
        let mut s = cross(q, v[k]);
        while s <= z[k] {
            k -= 1;
            s = cross(q, v[k]);
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = f64::INFINITY;
    }
    k = 0;
    for (q, o) in out.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let d = q as f64 - v[k] as f64;
        *o = d * d + f[v[k]];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_transform_is_exact_on_a_small_grid() {
        let (nx, ny) = (9, 7);
        let mut inside = vec![false; nx * ny];
        inside[2 * nx + 3] = true;
        inside[5 * nx + 7] = true;
        let d = distance_transform(&inside, nx, ny);
        for j in 0..ny {
            for i in 0..nx {
                let brute = [(3, 2), (7, 5)]
                    .iter()
                    .map(|&(a, b)| (i as f64 - a as f64).powi(2) + (j as f64 - b as f64).powi(2))
                    .fold(f64::INFINITY, f64::min);
                assert_eq!(d[j * nx + i], brute, "cell {i},{j}");
            }
        }
    }

    #[test]
    fn near_the_road_it_reads_the_exact_distance_to_the_lanelets() {
        // The exact distance to the union of the drivable polygons: 0 inside one, else the
        // nearest edge. Points well inside the map (no lane continued near them).
        let map = crate::map::builtin("DEU_Neuweiler-1").unwrap();
        let road = RoadDistance::new(&map);
        let polys: Vec<Vec<P2>> = map
            .lanelets
            .iter()
            .filter(|l| l.is_drivable())
            .map(|l| l.polygon())
            .collect();
        let exact = |p: P2| {
            if polys.iter().any(|q| point_in_polygon(p, q)) {
                return 0.0;
            }
            polys
                .iter()
                .flat_map(|q| (0..q.len()).map(move |i| (q[i], q[(i + 1) % q.len()])))
                .map(|(a, b)| point_segment_distance(p, a, b))
                .fold(f64::INFINITY, f64::min)
        };
        let (lo, hi) = map.bounds();
        let m = EDGE + NEAR + 5.0;
        // Within 1.3 m the field is the exact distance; further out, within a cell
        // (across ridges between two outlines, and where the transform takes over).
        let (mut n, mut worst, mut n_far, mut worst_far) = (0, 0.0f64, 0, 0.0f64);
        for i in 0..160 {
            for j in 0..160 {
                let p = [
                    lo[0] + m + (hi[0] - lo[0] - 2.0 * m) * (i as f64 + 0.37) / 160.0,
                    lo[1] + m + (hi[1] - lo[1] - 2.0 * m) * (j as f64 + 0.61) / 160.0,
                ];
                let (e, err) = (exact(p), (road.at(p) - exact(p)).abs());
                if e < 1.3 {
                    n += 1;
                    worst = worst.max(err);
                } else if e < NEAR {
                    n_far += 1;
                    worst_far = worst_far.max(err);
                }
            }
        }
        assert!(n > 5000 && n_far > 500, "{n} near, {n_far} further");
        assert!(worst < 1e-9, "worst error within 1.3 m: {worst} m");
        assert!(worst_far < CELL, "worst error 1.3–3 m off: {worst_far} m");
    }

    #[test]
    fn zero_on_the_lanes_growing_off_them_and_the_lanes_go_on_past_the_map() {
        let map = crate::map::builtin("DEU_Neuweiler-1").unwrap();
        let road = RoadDistance::new(&map);
        let (lo, hi) = map.bounds();
        // Agrees with the polygons: 0 inside; off them, within a cell of the distance to
        // the nearest drivable polygon's outline.
        // (Within EDGE of the bounds a lane's continuation may pass.)
        let inner = |p: P2| {
            p[0] - lo[0] > EDGE && hi[0] - p[0] > EDGE && p[1] - lo[1] > EDGE && hi[1] - p[1] > EDGE
        };
        let (mut on, mut n) = (0, 0);
        for i in 0..30 {
            for j in 0..30 {
                let p = [
                    lo[0] + (hi[0] - lo[0]) * (i as f64 + 0.37) / 30.0,
                    lo[1] + (hi[1] - lo[1]) * (j as f64 + 0.61) / 30.0,
                ];
                if map.on_drivable(p, 0.0) {
                    n += 1;
                    on += usize::from(road.at(p) < 0.2);
                } else if !map.on_drivable(p, 2.0) && inner(p) {
                    assert!(road.at(p) > 1.6, "{p:?}: {}", road.at(p));
                }
            }
        }
        assert!(on as f64 > 0.97 * n as f64, "{on}/{n}");
        // A lane that ends at the map's edge goes on: 20 m past its end is still road,
        // 10 m beside that is not.
        let l = map
            .lanelets
            .iter()
            .filter(|l| l.is_drivable() && l.successors.is_empty())
            .find(|l| !inner(l.centerline()[l.centerline().len() - 1]))
            .expect("a lane ending at the map's edge");
        let c = l.centerline();
        let (a, b) = (c[c.len() - 2], c[c.len() - 1]);
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        let u = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
        let ahead = [b[0] + 20.0 * u[0], b[1] + 20.0 * u[1]];
        assert!(road.at(ahead) < 0.2, "{}", road.at(ahead));
        let beside = [ahead[0] - 10.0 * u[1], ahead[1] + 10.0 * u[0]];
        let other = [ahead[0] + 10.0 * u[1], ahead[1] - 10.0 * u[0]];
        assert!(road.at(beside).max(road.at(other)) > 4.0);
        // Continuous: a small step moves it little.
        let p = [ahead[0] - 5.0 * u[1], ahead[1] + 5.0 * u[0]];
        let q = [p[0] + 0.01, p[1]];
        assert!((road.at(p) - road.at(q)).abs() < 0.02);
    }
}
