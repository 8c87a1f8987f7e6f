//! Raster pictures of a map and its traffic: the rounD-convention background PNG the
//! synthesizer ships with each recording, and scene snapshots for documentation.

use tiny_skia::{Color, FillRule, Paint, PathBuilder, Pixmap, Stroke, Transform};

use crate::dataset::{local_to_pixel, Class, Recording};
use crate::geometry::{Obb, P2};
use crate::map::LaneletMap;

/// Why a picture could not be made.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("image of {0}×{1} px is empty or too large")]
    Size(u32, u32),
    #[error("PNG encoding failed: {0}")]
    Png(String),
}

/// Pixel size of the background image that covers the map in the rounD convention
/// (u = x / orthoPxToMeter / 10, v = −y / orthoPxToMeter / 10), with a margin.
pub fn background_size(map: &LaneletMap, ortho_px_to_meter: f64) -> (u32, u32) {
    let (_, hi) = map.bounds();
    let (lo_y, _) = (map.bounds().0[1], 0.0);
    let (u, _) = local_to_pixel(hi[0], 0.0, ortho_px_to_meter);
    let (_, v) = local_to_pixel(0.0, lo_y, ortho_px_to_meter);
    (
        (u + 40.0).ceil().max(1.0) as u32,
        (v + 40.0).ceil().max(1.0) as u32,
    )
}

fn paint(r: u8, g: u8, b: u8, a: u8) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color_rgba8(r, g, b, a);
    p.anti_alias = true;
    p
}

fn polyline(pts: &[P2], close: bool, px: impl Fn(P2) -> (f32, f32)) -> Option<tiny_skia::Path> {
    let mut pb = PathBuilder::new();
    let mut it = pts.iter();
    let (x, y) = px(*it.next()?);
    pb.move_to(x, y);
    for p in it {
        let (x, y) = px(*p);
        pb.line_to(x, y);
    }
    if close {
        pb.close();
    }
    pb.finish()
}

/// Draws the lanelet network: asphalt for drivable lanes, paving for sidewalks and
/// crossings, white lane bounds.
pub fn draw_map(pm: &mut Pixmap, map: &LaneletMap, px: &dyn Fn(P2) -> (f32, f32)) {
    let asphalt = paint(92, 94, 98, 255);
    let paving = paint(170, 160, 150, 255);
    let other = paint(120, 118, 112, 255);
    for l in &map.lanelets {
        let Some(path) = polyline(&l.polygon(), true, px) else {
            continue;
        };
        let is = |t: &str| l.types.iter().any(|x| x == t);
        let p = if l.is_drivable() {
            &asphalt
        } else if is("sidewalk") || is("crosswalk") {
            &paving
        } else {
            &other
        };
        pm.fill_path(&path, p, FillRule::Winding, Transform::identity(), None);
    }
    let line = paint(235, 235, 235, 200);
    let stroke = Stroke {
        width: 1.2,
        ..Default::default()
    };
    for l in map.lanelets.iter().filter(|l| l.is_drivable()) {
        for b in [&l.left, &l.right] {
            if let Some(path) = polyline(b, false, px) {
                pm.stroke_path(&path, &line, &stroke, Transform::identity(), None);
            }
        }
    }
}

/// The background image of a location as a PNG in rounD's pixel convention.
pub fn background_png(map: &LaneletMap, ortho_px_to_meter: f64) -> Result<Vec<u8>, RenderError> {
    let (w, h) = background_size(map, ortho_px_to_meter);
    let mut pm = Pixmap::new(w, h).ok_or(RenderError::Size(w, h))?;
    pm.fill(Color::from_rgba8(88, 120, 70, 255));
    let px = |p: P2| {
        let (u, v) = local_to_pixel(p[0], p[1], ortho_px_to_meter);
        (u as f32, v as f32)
    };
    draw_map(&mut pm, map, &px);
    pm.encode_png().map_err(|e| RenderError::Png(e.to_string()))
}

/// Fill colour of a class (shared with the app's palette).
pub fn class_color(c: Class) -> (u8, u8, u8) {
    match c {
        Class::Car => (66, 135, 245),
        Class::Van => (52, 199, 170),
        Class::Truck => (245, 166, 35),
        Class::Bus => (230, 80, 60),
        Class::Trailer => (200, 140, 60),
        Class::Motorcycle => (180, 90, 220),
        Class::Bicycle => (240, 220, 60),
        Class::Pedestrian => (250, 250, 250),
    }
}

/// A snapshot of a recording at `frame` over its map: vehicles as oriented boxes coloured
/// by class, with their last `trail` frames as lines. `scale` is pixels per metre.
pub fn scene_png(
    map: &LaneletMap,
    rec: &Recording,
    frame: u32,
    trail: u32,
    scale: f64,
) -> Result<Vec<u8>, RenderError> {
    let (lo, hi) = map.bounds();
    let w = ((hi[0] - lo[0]) * scale + 20.0).ceil() as u32;
    let h = ((hi[1] - lo[1]) * scale + 20.0).ceil() as u32;
    if w == 0 || h == 0 || w > 8000 || h > 8000 {
        return Err(RenderError::Size(w, h));
    }
    let mut pm = Pixmap::new(w, h).ok_or(RenderError::Size(w, h))?;
    pm.fill(Color::from_rgba8(60, 82, 50, 255));
    let px = move |p: P2| {
        (
            ((p[0] - lo[0]) * scale + 10.0) as f32,
            ((hi[1] - p[1]) * scale + 10.0) as f32,
        )
    };
    draw_map(&mut pm, map, &px);
    let stroke = Stroke {
        width: 1.5,
        ..Default::default()
    };
    let outline = paint(20, 20, 20, 255);
    for t in &rec.tracks {
        let Some(i) = t.index_of_frame(frame) else {
            continue;
        };
        let (r, g, b) = class_color(t.meta.class);
        let i0 = i.saturating_sub(trail as usize);
        let f = &t.frames;
        let pts: Vec<P2> = (i0..=i).map(|k| [f.x[k], f.y[k]]).collect();
        if pts.len() > 1 {
            if let Some(path) = polyline(&pts, false, px) {
                pm.stroke_path(
                    &path,
                    &paint(r, g, b, 170),
                    &stroke,
                    Transform::identity(),
                    None,
                );
            }
        }
        // The shared body table: VRUs have no recorded size; pedestrians are discs.
        let body = crate::dataset::Body::of(t.meta.class, t.meta.length, t.meta.width);
        let (length, width) = body.extent();
        let obb = Obb {
            center: [f.x[i], f.y[i]],
            heading: f.heading[i].to_radians(),
            length: length.max(0.6),
            width: width.max(0.6),
        };
        let shape = match body {
            crate::dataset::Body::Circle { radius } => {
                let (cx, cy) = px(obb.center);
                tiny_skia::PathBuilder::from_circle(cx, cy, ((radius * scale) as f32).max(2.0))
            }
            crate::dataset::Body::Rect { .. } => polyline(&obb.corners(), true, px),
        };
        if let Some(path) = shape {
            pm.fill_path(
                &path,
                &paint(r, g, b, 255),
                FillRule::Winding,
                Transform::identity(),
                None,
            );
            pm.stroke_path(
                &path,
                &outline,
                &Stroke::default(),
                Transform::identity(),
                None,
            );
        }
    }
    pm.encode_png().map_err(|e| RenderError::Png(e.to_string()))
}

/// How far (m) outside the drivable lanelets a vehicle's centre may be
/// ([`crate::map::road::OFF_ROAD`]): the tolerance of the drivable-area masks of mining
/// and the app.
pub const DRIVABLE_TOLERANCE: f64 = crate::map::road::OFF_ROAD;

/// The drivable area of a map as a raster: which points a vehicle's centre may occupy.
/// Made once per map; a lookup is one array read.
#[derive(Debug, Clone)]
pub struct DrivableMask {
    x0: f64,
    y1: f64,
    res: f64,
    w: usize,
    h: usize,
    alpha: Vec<u8>,
}

impl DrivableMask {
    /// The mask mining, the app and the evaluation judge by: 0.25 m cells, grown by
    /// [`DRIVABLE_TOLERANCE`].
    pub fn standard(map: &LaneletMap) -> DrivableMask {
        DrivableMask::new(map, 0.25, DRIVABLE_TOLERANCE)
    }

    /// The drivable lanelets of `map` at `res` metres per cell, grown by `tol` metres.
    pub fn new(map: &LaneletMap, res: f64, tol: f64) -> DrivableMask {
        let (lo, hi) = map.bounds();
        let pad = tol + 2.0 * res;
        let (x0, y0, x1, y1) = (lo[0] - pad, lo[1] - pad, hi[0] + pad, hi[1] + pad);
        let w = ((x1 - x0) / res).ceil().max(1.0) as usize;
        let h = ((y1 - y0) / res).ceil().max(1.0) as usize;
        let mut pm = Pixmap::new(w as u32, h as u32).expect("mask size");
        let px = |p: P2| (((p[0] - x0) / res) as f32, ((y1 - p[1]) / res) as f32);
        let ink = paint(255, 255, 255, 255);
        let stroke = Stroke {
            width: (2.0 * tol / res) as f32,
            ..Default::default()
        };
        for l in map.lanelets.iter().filter(|l| l.is_drivable()) {
            if let Some(path) = polyline(&l.polygon(), true, px) {
                pm.fill_path(&path, &ink, FillRule::Winding, Transform::identity(), None);
                if tol > 0.0 {
                    pm.stroke_path(&path, &ink, &stroke, Transform::identity(), None);
                }
            }
        }
        let alpha = pm.pixels().iter().map(|p| p.alpha()).collect();
        DrivableMask {
            x0,
            y1,
            res,
            w,
            h,
            alpha,
        }
    }

    /// True when `p` is on the (grown) drivable area.
    pub fn contains(&self, p: P2) -> bool {
        let c = ((p[0] - self.x0) / self.res).floor();
        let r = ((self.y1 - p[1]) / self.res).floor();
        if c < 0.0 || r < 0.0 || c >= self.w as f64 || r >= self.h as f64 {
            return false;
        }
        self.alpha[r as usize * self.w + c as usize] >= 128
    }

    /// How many of `points` are off the drivable area.
    pub fn count_off(&self, points: &[P2]) -> usize {
        points.iter().filter(|p| !self.contains(**p)).count()
    }
}

#[cfg(test)]
mod mask_tests {
    use super::*;

    #[test]
    fn drivable_mask_agrees_with_the_polygons() {
        let map = crate::map::builtin("DEU_Neuweiler-1").unwrap();
        let mask = DrivableMask::new(&map, 0.25, 0.0);
        let (lo, hi) = map.bounds();
        let (mut agree, mut n) = (0, 0);
        for i in 0..40 {
            for j in 0..40 {
                let p = [
                    lo[0] + (hi[0] - lo[0]) * (i as f64 + 0.37) / 40.0,
                    lo[1] + (hi[1] - lo[1]) * (j as f64 + 0.61) / 40.0,
                ];
                n += 1;
                agree += usize::from(mask.contains(p) == map.on_drivable(p, 0.0));
            }
        }
        // Cells straddling an edge may disagree: at 0.25 m, a few percent at most.
        assert!(agree as f64 / n as f64 > 0.97, "{agree}/{n}");
        assert!(!mask.contains([lo[0] - 50.0, lo[1]]));
        let grown = DrivableMask::new(&map, 0.25, 1.0);
        assert!(
            grown.alpha.iter().filter(|a| **a >= 128).count()
                > mask.alpha.iter().filter(|a| **a >= 128).count()
        );
    }
}
