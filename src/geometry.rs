//! Plane geometry the map, the synthesizer and the checks share: arc-length paths,
//! oriented boxes and polygons. f64 throughout.

use std::f64::consts::{PI, TAU};

/// A point or vector in the local metric frame.
pub type P2 = [f64; 2];

/// Euclidean distance of two points.
pub fn dist(a: P2, b: P2) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Wraps an angle to (-π, π].
pub fn wrap_pi(a: f64) -> f64 {
    let mut x = a.rem_euclid(TAU);
    if x > PI {
        x -= TAU;
    }
    x
}

/// Removes 2π jumps so that consecutive angles differ by at most π.
pub fn unwrap_angles(a: &mut [f64]) {
    for i in 1..a.len() {
        let d = wrap_pi(a[i] - a[i - 1]);
        a[i] = a[i - 1] + d;
    }
}

/// Radians to rounD heading degrees in [0, 360).
pub fn rad_to_heading_deg(theta: f64) -> f64 {
    let d = theta.to_degrees().rem_euclid(360.0);
    if d >= 360.0 {
        0.0
    } else {
        d
    }
}

/// A smooth reference path parametrised by arc length, sampled at a fixed spacing.
#[derive(Debug, Clone)]
pub struct Path {
    /// Sample points.
    pub pts: Vec<P2>,
    /// Arc length at each sample.
    pub s: Vec<f64>,
    /// Tangent direction (rad, unwrapped).
    pub heading: Vec<f64>,
    /// Signed curvature (1/m, positive = left turn).
    pub kappa: Vec<f64>,
}

/// What [`Path::project`] found: arc length of the foot point, signed lateral offset
/// (positive left of the path) and the squared distance.
#[derive(Debug, Clone, Copy)]
pub struct Projection {
    pub s: f64,
    pub lateral: f64,
    pub dist2: f64,
}

impl Path {
    /// Resamples a raw polyline at `spacing` metres and smooths it with a Gaussian of
    /// `sigma` metres (endpoints kept), so that heading and curvature are well defined.
    pub fn smoothed(raw: &[P2], spacing: f64, sigma: f64) -> Option<Path> {
        let pts = resample(raw, spacing)?;
        let n = pts.len();
        let pts = if sigma > 0.0 && n > 4 {
            let r = ((3.0 * sigma / spacing).ceil() as usize).max(1);
            let w: Vec<f64> = (0..=r)
                .map(|k| (-0.5 * (k as f64 * spacing / sigma).powi(2)).exp())
                .collect();
            let mut out = Vec::with_capacity(n);
            for i in 0..n {
                // Shrink the window symmetrically near the ends so the endpoints stay put.
                let rr = r.min(i).min(n - 1 - i);
                let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
                for k in 0..=rr {
                    let wk = w[k];
                    if k == 0 {
                        sx += wk * pts[i][0];
                        sy += wk * pts[i][1];
                        sw += wk;
                    } else {
                        sx += wk * (pts[i - k][0] + pts[i + k][0]);
                        sy += wk * (pts[i - k][1] + pts[i + k][1]);
                        sw += 2.0 * wk;
                    }
                }
                out.push([sx / sw, sy / sw]);
            }
            resample(&out, spacing)?
        } else {
            pts
        };
        Some(Path::from_samples(pts))
    }

    /// Builds a path from already evenly spaced samples.
    pub fn from_samples(pts: Vec<P2>) -> Path {
        let n = pts.len();
        let mut s = vec![0.0; n];
        for i in 1..n {
            s[i] = s[i - 1] + dist(pts[i - 1], pts[i]);
        }
        let mut heading: Vec<f64> = (0..n)
            .map(|i| {
                let (a, b) = if i == 0 {
                    (0, 1.min(n - 1))
                } else if i == n - 1 {
                    (n - 2, n - 1)
                } else {
                    (i - 1, i + 1)
                };
                (pts[b][1] - pts[a][1]).atan2(pts[b][0] - pts[a][0])
            })
            .collect();
        unwrap_angles(&mut heading);
        let mut kappa = vec![0.0; n];
        for i in 1..n.saturating_sub(1) {
            let ds = s[i + 1] - s[i - 1];
            if ds > 1e-9 {
                kappa[i] = (heading[i + 1] - heading[i - 1]) / ds;
            }
        }
        if n >= 3 {
            kappa[0] = kappa[1];
            kappa[n - 1] = kappa[n - 2];
        }
        Path {
            pts,
            s,
            heading,
            kappa,
        }
    }

    /// Total arc length.
    pub fn length(&self) -> f64 {
        *self.s.last().unwrap_or(&0.0)
    }

    fn seg_at(&self, s: f64) -> (usize, f64) {
        let n = self.s.len();
        if n < 2 {
            return (0, 0.0);
        }
        let s = s.clamp(0.0, self.length());
        let i = match self
            .s
            .binary_search_by(|v| v.partial_cmp(&s).unwrap_or(std::cmp::Ordering::Less))
        {
            Ok(i) => i.min(n - 2),
            Err(i) => i.saturating_sub(1).min(n - 2),
        };
        let ds = self.s[i + 1] - self.s[i];
        let t = if ds > 0.0 { (s - self.s[i]) / ds } else { 0.0 };
        (i, t)
    }

    /// Position, heading and curvature at arc length `s` (clamped to the path).
    pub fn sample(&self, s: f64) -> (P2, f64, f64) {
        if self.pts.len() == 1 {
            return (self.pts[0], self.heading[0], 0.0);
        }
        let (i, t) = self.seg_at(s);
        let p = [
            self.pts[i][0] + t * (self.pts[i + 1][0] - self.pts[i][0]),
            self.pts[i][1] + t * (self.pts[i + 1][1] - self.pts[i][1]),
        ];
        let h = self.heading[i] + t * (self.heading[i + 1] - self.heading[i]);
        let k = self.kappa[i] + t * (self.kappa[i + 1] - self.kappa[i]);
        (p, h, k)
    }

    /// Linear interpolation of a per-sample value at arc length `s`.
    pub fn interp(&self, values: &[f64], s: f64) -> f64 {
        let (i, t) = self.seg_at(s);
        if values.len() < 2 {
            return values.first().copied().unwrap_or(0.0);
        }
        values[i] + t * (values[i + 1] - values[i])
    }

    /// Foot point of `p` on the path, searching segments with arc length in
    /// `[s_lo, s_hi]` only (pass 0 and `f64::INFINITY` for a full search).
    pub fn project(&self, p: P2, s_lo: f64, s_hi: f64) -> Projection {
        let n = self.pts.len();
        let mut best = Projection {
            s: 0.0,
            lateral: 0.0,
            dist2: f64::INFINITY,
        };
        if n == 1 {
            let d2 = (p[0] - self.pts[0][0]).powi(2) + (p[1] - self.pts[0][1]).powi(2);
            best.dist2 = d2;
            return best;
        }
        let (i0, _) = self.seg_at(s_lo);
        let (i1, _) = self.seg_at(s_hi.min(self.length()));
        for i in i0..=i1.min(n - 2) {
            let a = self.pts[i];
            let b = self.pts[i + 1];
            let d = [b[0] - a[0], b[1] - a[1]];
            let l2 = d[0] * d[0] + d[1] * d[1];
            let t = if l2 > 0.0 {
                (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let f = [a[0] + t * d[0], a[1] + t * d[1]];
            let e = [p[0] - f[0], p[1] - f[1]];
            let d2 = e[0] * e[0] + e[1] * e[1];
            if d2 < best.dist2 {
                let cross = d[0] * e[1] - d[1] * e[0];
                best = Projection {
                    s: self.s[i] + t * (self.s[i + 1] - self.s[i]),
                    lateral: d2.sqrt() * if cross >= 0.0 { 1.0 } else { -1.0 },
                    dist2: d2,
                };
            }
        }
        best
    }
}

/// Resamples a polyline at an even spacing (the last sample is the end point).
pub fn resample(raw: &[P2], spacing: f64) -> Option<Vec<P2>> {
    let mut pts: Vec<P2> = Vec::with_capacity(raw.len());
    for &p in raw {
        if pts.last().is_none_or(|&q| dist(p, q) > 1e-6) {
            pts.push(p);
        }
    }
    if pts.len() < 2 || spacing.is_nan() || spacing <= 0.0 {
        return None;
    }
    let total: f64 = pts.windows(2).map(|w| dist(w[0], w[1])).sum();
    let n = ((total / spacing).round() as usize).max(1);
    let step = total / n as f64;
    let mut out = Vec::with_capacity(n + 1);
    out.push(pts[0]);
    let mut seg = 0;
    let mut seg_start = 0.0;
    let mut seg_len = dist(pts[0], pts[1]);
    for k in 1..n {
        let target = k as f64 * step;
        while seg + 2 < pts.len() && seg_start + seg_len < target {
            seg_start += seg_len;
            seg += 1;
            seg_len = dist(pts[seg], pts[seg + 1]);
        }
        let t = if seg_len > 0.0 {
            ((target - seg_start) / seg_len).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let a = pts[seg];
        let b = pts[seg + 1];
        out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
    }
    out.push(*pts.last()?);
    Some(out)
}

/// An oriented rectangle: centre, heading (rad), length along the heading, width across.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obb {
    pub center: P2,
    pub heading: f64,
    pub length: f64,
    pub width: f64,
}

impl Obb {
    /// The four corners, counter-clockwise starting front-left.
    pub fn corners(&self) -> [P2; 4] {
        let (s, c) = self.heading.sin_cos();
        let hl = self.length / 2.0;
        let hw = self.width / 2.0;
        let f = [c * hl, s * hl];
        let l = [-s * hw, c * hw];
        let [x, y] = self.center;
        [
            [x + f[0] + l[0], y + f[1] + l[1]],
            [x - f[0] + l[0], y - f[1] + l[1]],
            [x - f[0] - l[0], y - f[1] - l[1]],
            [x + f[0] - l[0], y + f[1] - l[1]],
        ]
    }

    /// Radius of the circumscribed circle (for cheap rejection).
    pub fn radius(&self) -> f64 {
        0.5 * self.length.hypot(self.width)
    }

    /// Separating-axis test: true when the two boxes overlap by more than `tol` metres
    /// along every axis (use a small positive `tol` to ignore grazing contact).
    pub fn overlaps(&self, other: &Obb, tol: f64) -> bool {
        if dist(self.center, other.center) > self.radius() + other.radius() {
            return false;
        }
        let a = self.corners();
        let b = other.corners();
        for h in [self.heading, other.heading] {
            for axis in [[h.cos(), h.sin()], [-h.sin(), h.cos()]] {
                let (amin, amax) = project_onto(&a, axis);
                let (bmin, bmax) = project_onto(&b, axis);
                if amax - tol <= bmin || bmax - tol <= amin {
                    return false;
                }
            }
        }
        true
    }
}

fn project_onto(c: &[P2; 4], axis: P2) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for p in c {
        let d = p[0] * axis[0] + p[1] * axis[1];
        lo = lo.min(d);
        hi = hi.max(d);
    }
    (lo, hi)
}

/// Axis-aligned bounds of `points`: (min, max); infinite (min > max) for none.
pub fn bounds<'a>(points: impl IntoIterator<Item = &'a P2>) -> (P2, P2) {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in points {
        lo = [lo[0].min(p[0]), lo[1].min(p[1])];
        hi = [hi[0].max(p[0]), hi[1].max(p[1])];
    }
    (lo, hi)
}

/// The cells of an `nx` × `ny` raster (cell side `cell`, corner `origin`, row-major) whose
/// centres lie inside `poly`, each passed to `f` by index: the one fill behind the map's
/// rasters (the road's distance, the ring's lanelet grid).
pub fn fill_polygon(
    poly: &[P2],
    origin: P2,
    cell: f64,
    (nx, ny): (usize, usize),
    mut f: impl FnMut(usize),
) {
    let (lo, hi) = bounds(poly);
    if nx == 0 || ny == 0 || !(lo[0].is_finite() && hi[0].is_finite()) {
        return;
    }
    let span = |v: f64, o: f64, n: usize| (((v - o) / cell).max(0.0) as usize).min(n - 1);
    for j in span(lo[1], origin[1], ny)..=span(hi[1] + cell, origin[1], ny) {
        for i in span(lo[0], origin[0], nx)..=span(hi[0] + cell, origin[0], nx) {
            let c = [
                origin[0] + (i as f64 + 0.5) * cell,
                origin[1] + (j as f64 + 0.5) * cell,
            ];
            if point_in_polygon(c, poly) {
                f(j * nx + i);
            }
        }
    }
}

/// Even-odd point-in-polygon test.
pub fn point_in_polygon(p: P2, poly: &[P2]) -> bool {
    let mut inside = false;
    let n = poly.len();
    if n < 3 {
        return false;
    }
    let mut j = n - 1;
    for i in 0..n {
        let (xi, yi) = (poly[i][0], poly[i][1]);
        let (xj, yj) = (poly[j][0], poly[j][1]);
        if (yi > p[1]) != (yj > p[1]) && p[0] < (xj - xi) * (p[1] - yi) / (yj - yi) + xi {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// Distance from `p` to the segment `a`–`b`.
pub fn point_segment_distance(p: P2, a: P2, b: P2) -> f64 {
    let d = [b[0] - a[0], b[1] - a[1]];
    let l2 = d[0] * d[0] + d[1] * d[1];
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist(p, [a[0] + t * d[0], a[1] + t * d[1]])
}

/// Distance from `p` to the nearest segment of the open polyline `poly` (infinite for
/// fewer than two points).
pub fn distance_to_polyline(p: P2, poly: &[P2]) -> f64 {
    poly.windows(2)
        .map(|w| point_segment_distance(p, w[0], w[1]))
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_polygon_fills_the_cells_whose_centres_it_holds() {
        // A triangle over a 1 m raster from (-1, -1), 6 × 5 cells: the centres (x + 0.5,
        // y + 0.5) under the line y = x from (0, 0) to (3, 3), and none beyond the raster.
        let tri = [[0.0, 0.0], [3.0, 0.0], [3.0, 3.0]];
        let mut cells = Vec::new();
        fill_polygon(&tri, [-1.0, -1.0], 1.0, (6, 5), |k| cells.push(k));
        let want: Vec<usize> = [(1, 1), (2, 1), (3, 1), (2, 2), (3, 2), (3, 3)]
            .iter()
            .map(|&(i, j)| j * 6 + i)
            .collect();
        cells.sort();
        let mut want = want;
        want.sort();
        assert_eq!(cells, want);
        // A polygon past the raster's edge fills only the cells it has.
        let mut n = 0;
        fill_polygon(
            &[[4.0, 2.0], [9.0, 2.0], [9.0, 9.0], [4.0, 9.0]],
            [-1.0, -1.0],
            1.0,
            (6, 5),
            |_| n += 1,
        );
        assert_eq!(n, 2);
        assert_eq!(bounds(&tri), ([0.0, 0.0], [3.0, 3.0]));
    }

    #[test]
    fn distance_to_polyline_is_to_the_nearest_segment() {
        let poly = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]];
        assert!((distance_to_polyline([5.0, 2.0], &poly) - 2.0).abs() < 1e-12);
        assert!((distance_to_polyline([12.0, 5.0], &poly) - 2.0).abs() < 1e-12);
        assert!((distance_to_polyline([-3.0, 4.0], &poly) - 5.0).abs() < 1e-12);
        assert!(distance_to_polyline([1.0, 1.0], &poly[..1]).is_infinite());
    }

    #[test]
    fn resample_keeps_length_and_spacing() {
        let raw = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]];
        let r = resample(&raw, 1.0).unwrap();
        assert_eq!(r.len(), 21);
        for w in r.windows(2) {
            assert!((dist(w[0], w[1]) - 1.0).abs() < 0.3);
        }
        assert_eq!(*r.last().unwrap(), [10.0, 10.0]);
    }

    #[test]
    fn circle_path_curvature() {
        let r = 20.0;
        let raw: Vec<P2> = (0..=200)
            .map(|i| {
                let a = i as f64 / 200.0 * PI;
                [r * a.cos(), r * a.sin()]
            })
            .collect();
        let p = Path::smoothed(&raw, 0.5, 0.0).unwrap();
        let mid = p.length() / 2.0;
        let (_, _, k) = p.sample(mid);
        assert!((k - 1.0 / r).abs() < 1e-3, "kappa {k}");
        let pr = p.project([0.0, 25.0], 0.0, f64::INFINITY);
        assert!((pr.lateral + 5.0).abs() < 1e-2, "{pr:?}");
        assert!((pr.s - mid).abs() < 0.1);
    }

    #[test]
    fn obb_overlap_basic() {
        let a = Obb {
            center: [0.0, 0.0],
            heading: 0.0,
            length: 4.0,
            width: 2.0,
        };
        let mut b = a;
        b.center = [3.9, 0.0];
        assert!(a.overlaps(&b, 0.0));
        b.center = [4.1, 0.0];
        assert!(!a.overlaps(&b, 0.0));
        b.center = [3.0, 2.5];
        b.heading = PI / 4.0;
        // Rotated box's lowest corner reaches y = 2.5 - (2+1)/sqrt(2)*... check via corners.
        let min_y = b
            .corners()
            .iter()
            .map(|c| c[1])
            .fold(f64::INFINITY, f64::min);
        assert_eq!(a.overlaps(&b, 0.0), min_y < 1.0);
    }

    #[test]
    fn pip_square() {
        let sq = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        assert!(point_in_polygon([0.5, 0.5], &sq));
        assert!(!point_in_polygon([1.5, 0.5], &sq));
    }

    #[test]
    fn wrap_and_heading() {
        assert!((wrap_pi(3.0 * PI) - PI).abs() < 1e-12);
        assert_eq!(rad_to_heading_deg(-PI / 2.0), 270.0);
        let mut a = vec![3.0, -3.0, 3.0];
        unwrap_angles(&mut a);
        assert!((a[1] - (TAU - 3.0)).abs() < 1e-12);
    }
}
