//! The scene: the map (the recording's background image, or the lanelets rendered), every
//! road user at the playback frame coloured by class with its id and trail (vehicles and
//! bicycles as oriented boxes, a bicycle with a dot for its rider, pedestrians as discs
//! with dotted trails), the selected vehicle's recorded and generated paths, collision and near-miss
//! marks, the edit's pins and drag targets. Drag to pan, scroll to zoom, click a vehicle
//! to select it; drag the generated path (or the variant's box) to move that point, shift-
//! click it to pin the point.

use egui::{Color32, Pos2, Rect, Sense, Stroke, Vec2};

use super::StudioApp;
use crate::dataset::{Body, Class};
use crate::geometry::Obb;

/// Pan and zoom, and the map texture of the open recording.
#[derive(Default)]
pub struct SceneView {
    /// World point at the view's centre, and pixels per metre.
    pub center: [f64; 2],
    pub scale: f64,
    pub fit_next: bool,
    texture: Option<(u32, egui::TextureHandle, [f64; 4])>,
    pub trail: u32,
}

fn class_color(c: Class) -> Color32 {
    let (r, g, b) = crate::render::class_color(c);
    Color32::from_rgb(r, g, b)
}

impl SceneView {
    fn to_screen(&self, rect: Rect, p: [f64; 2]) -> Pos2 {
        let c = rect.center();
        Pos2::new(
            c.x + ((p[0] - self.center[0]) * self.scale) as f32,
            c.y - ((p[1] - self.center[1]) * self.scale) as f32,
        )
    }

    fn to_world(&self, rect: Rect, p: Pos2) -> [f64; 2] {
        let c = rect.center();
        [
            self.center[0] + (p.x - c.x) as f64 / self.scale,
            self.center[1] - (p.y - c.y) as f64 / self.scale,
        ]
    }

    fn fit(&mut self, rect: Rect, lo: [f64; 2], hi: [f64; 2]) {
        self.center = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
        let sx = rect.width() as f64 / (hi[0] - lo[0]).max(1.0);
        let sy = rect.height() as f64 / (hi[1] - lo[1]).max(1.0);
        self.scale = sx.min(sy) * 0.95;
    }
}

/// The map as a texture: the recording's background in rounD's pixel convention, or the
/// lanelets rendered at 4 px/m. Returns the texture and its world rectangle (x0, y0, x1, y1).
fn map_texture(ui: &egui::Ui, app: &StudioApp) -> Option<(egui::TextureHandle, [f64; 4])> {
    let scene = app.studio.as_ref()?.scene.as_ref()?;
    let rec = &scene.recording;
    let (pixmap, world) = match rec
        .background_png
        .as_ref()
        .and_then(|b| tiny_skia::Pixmap::decode_png(b).ok())
    {
        Some(pm) => {
            let s = rec.meta.ortho_px_to_meter * crate::dataset::ROUND_BACKGROUND_SCALE_DOWN;
            let (w, h) = (pm.width() as f64 * s, pm.height() as f64 * s);
            (pm, [0.0, -h, w, 0.0])
        }
        None => {
            let (lo, hi) = scene.map.bounds();
            let ppm = 4.0;
            let (w, h) = (
                ((hi[0] - lo[0]) * ppm) as u32 + 1,
                ((hi[1] - lo[1]) * ppm) as u32 + 1,
            );
            let mut pm = tiny_skia::Pixmap::new(w.max(1), h.max(1))?;
            pm.fill(tiny_skia::Color::from_rgba8(60, 82, 50, 255));
            let px = |p: [f64; 2]| (((p[0] - lo[0]) * ppm) as f32, ((hi[1] - p[1]) * ppm) as f32);
            crate::render::draw_map(&mut pm, &scene.map, &px);
            (
                pm,
                [lo[0], lo[1], lo[0] + w as f64 / ppm, lo[1] + h as f64 / ppm],
            )
        }
    };
    let img = egui::ColorImage::from_rgba_premultiplied(
        [pixmap.width() as usize, pixmap.height() as usize],
        pixmap.data(),
    );
    let tex = ui
        .ctx()
        .load_texture("map", img, egui::TextureOptions::LINEAR);
    Some((tex, world))
}

/// Draws the scene and handles its input.
pub fn show(app: &mut StudioApp, ui: &mut egui::Ui) {
    let Some(rid) = app
        .studio
        .as_ref()
        .and_then(|s| s.scene.as_ref())
        .map(|s| s.recording.meta.recording_id)
    else {
        ui.centered_and_justified(|ui| {
            ui.label(
                app.loading
                    .clone()
                    .unwrap_or_else(|| "Open a recording on the left.".into()),
            )
        });
        return;
    };
    if app.view.scene.texture.as_ref().map(|t| t.0) != Some(rid) {
        app.view.scene.texture = map_texture(ui, app).map(|(t, w)| (rid, t, w));
        app.view.scene.fit_next = true;
    }
    if app.view.scene.trail == 0 {
        app.view.scene.trail = 50;
    }
    let (response, painter) = ui.allocate_painter(ui.available_size(), Sense::click_and_drag());
    let rect = response.rect;
    let view = &mut app.view.scene;
    if view.fit_next || view.scale <= 0.0 {
        if let Some((_, _, w)) = &view.texture {
            view.fit(rect, [w[0], w[1]], [w[2], w[3]]);
        }
        view.fit_next = false;
    }
    // Grab the generated path (or the variant's box at the playback frame) to drag it;
    // anywhere else a drag pans.
    if response.drag_started() && app.view.path_drag.is_none() {
        let origin = ui.input(|i| i.pointer.press_origin());
        app.view.path_drag = origin.and_then(|p| grab_frame(app, rect, p));
    }
    let view = &mut app.view.scene;
    if let Some(f) = app.view.path_drag {
        if response.dragged() {
            if let Some(p) = response.interact_pointer_pos() {
                let w = view.to_world(rect, p);
                let r = app.studio.as_mut().map_or(Ok(()), |s| s.drag_point(f, w));
                app.result(r);
            }
        }
        if response.drag_stopped() || !ui.input(|i| i.pointer.any_down()) {
            app.view.path_drag = None;
            let r = app
                .studio
                .as_mut()
                .map_or(Ok(()), |s| s.release_drag().map(|_| ()));
            app.result(r);
        }
    } else if response.dragged() {
        let d = response.drag_delta();
        view.center[0] -= d.x as f64 / view.scale;
        view.center[1] += d.y as f64 / view.scale;
    }
    let view = &mut app.view.scene;
    if let Some(hover) = response.hover_pos() {
        let (scroll, zoom) = ui.input(|i| (i.smooth_scroll_delta.y, i.zoom_delta()));
        let factor = zoom as f64 * (1.0 + scroll as f64 * 0.0015);
        if (factor - 1.0).abs() > 1e-6 {
            let before = view.to_world(rect, hover);
            view.scale = (view.scale * factor).clamp(0.5, 200.0);
            let after = view.to_world(rect, hover);
            view.center[0] += before[0] - after[0];
            view.center[1] += before[1] - after[1];
        }
    }
    painter.rect_filled(rect, 0.0, Color32::from_rgb(60, 82, 50));
    if let Some((_, tex, w)) = &view.texture {
        let r = Rect::from_two_pos(
            view.to_screen(rect, [w[0], w[3]]),
            view.to_screen(rect, [w[2], w[1]]),
        );
        painter.image(
            tex.id(),
            r,
            Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)),
            Color32::WHITE,
        );
    }
    let view = &app.view.scene;
    let st = app.studio.as_ref().expect("scene implies studio");
    let scene = st.scene.as_ref().expect("checked above");
    let frame = st.frame;
    let rate = st.frame_rate();
    let selected = st.track;
    let generated = st.generated.as_ref();
    let replaced = generated.map(|g| g.ego.track_id);
    let font = egui::FontId::proportional(11.0);
    let mut clicked: Option<u32> = None;
    let shift = ui.input(|i| i.modifiers.shift);
    let click_pos = response
        .clicked()
        .then(|| response.interact_pointer_pos())
        .flatten();
    // Shift-click on the generated path pins that point.
    let pin_at = click_pos
        .filter(|_| shift)
        .and_then(|p| grab_frame(app, rect, p));
    let click_pos = click_pos.filter(|_| pin_at.is_none());

    // Road users at this frame.
    for t in &scene.recording.tracks {
        let Some(i) = t.index_of_frame(frame) else {
            continue;
        };
        let f = &t.frames;
        let col = class_color(t.meta.class);
        let is_sel = Some(t.meta.track_id) == selected;
        let dim = is_sel && replaced.is_some();
        let i0 = i.saturating_sub(view.trail as usize);
        let trail: Vec<Pos2> = (i0..=i)
            .map(|k| view.to_screen(rect, [f.x[k], f.y[k]]))
            .collect();
        let body = Body::of(t.meta.class, t.meta.length, t.meta.width);
        if trail.len() > 1 {
            // Pedestrians leave dotted trails, everyone else solid ones.
            if t.meta.class == Class::Pedestrian {
                painter.extend(egui::Shape::dotted_line(
                    &trail,
                    col.gamma_multiply(0.7),
                    4.0,
                    1.0,
                ));
            } else {
                painter.add(egui::Shape::line(
                    trail,
                    Stroke::new(1.5, col.gamma_multiply(0.6)),
                ));
            }
        }
        let (length, width) = body.extent();
        let obb = Obb {
            center: [f.x[i], f.y[i]],
            heading: f.heading[i].to_radians(),
            length: length.max(0.6),
            width: width.max(0.6),
        };
        let pts: Vec<Pos2> = obb
            .corners()
            .iter()
            .map(|c| view.to_screen(rect, *c))
            .collect();
        let fill = if dim { col.gamma_multiply(0.25) } else { col };
        let stroke = if is_sel {
            Stroke::new(2.5, Color32::WHITE)
        } else {
            Stroke::new(1.0, Color32::from_gray(20))
        };
        let centre = view.to_screen(rect, obb.center);
        match body {
            Body::Circle { radius } => {
                // Pedestrians: a disc, at least a few pixels across at any zoom.
                let r = (view
                    .to_screen(rect, [obb.center[0] + radius, obb.center[1]])
                    .x
                    - centre.x)
                    .abs()
                    .max(3.0);
                painter.circle(centre, r, fill, stroke);
            }
            Body::Rect { .. } => {
                painter.add(egui::Shape::convex_polygon(pts.clone(), fill, stroke));
                if t.meta.class == Class::Bicycle {
                    // The rider: a dark dot on the bicycle's box.
                    painter.circle_filled(centre, 2.5, Color32::from_gray(30));
                }
            }
        }
        painter.text(
            view.to_screen(rect, obb.center) + Vec2::new(0.0, -12.0),
            egui::Align2::CENTER_BOTTOM,
            t.meta.track_id.to_string(),
            font.clone(),
            Color32::WHITE,
        );
        if let Some(p) = click_pos {
            if point_in(&pts, p) {
                clicked = Some(t.meta.track_id);
            }
        }
    }

    // The selected vehicle: recorded path (white dashes) and generated variant (cyan; the
    // raw decode faint beside it when projected).
    if let Some(t) = selected.and_then(|id| scene.recording.track(id)) {
        let f = &t.frames;
        let pts: Vec<Pos2> = (0..f.len())
            .map(|k| view.to_screen(rect, [f.x[k], f.y[k]]))
            .collect();
        painter.add(egui::Shape::dashed_line(
            &pts,
            Stroke::new(1.5, Color32::from_gray(230)),
            6.0,
            4.0,
        ));
    }
    let show_overlays = app.view.overlay_all_models
        && app.overlay_key.is_some()
        && app.overlay_key == super::panels::overlay_key(app);
    for o in app.overlays.iter().filter(|_| show_overlays) {
        let pts: Vec<Pos2> = o.xy.iter().map(|p| view.to_screen(rect, *p)).collect();
        let stroke = Stroke::new(1.5, overlay_color(&o.model));
        // Solid: as exported (projected); dashed: a raw decode.
        if matches!(o.form, crate::editing::studio::OverlayForm::Projected(_)) {
            painter.add(egui::Shape::line(pts, stroke));
        } else {
            painter.add(egui::Shape::dashed_line(&pts, stroke, 5.0, 3.0));
        }
    }
    // The Find panel's road user (yellow dashes) and the hovered candidate (orange).
    if let Some(t) = app.view.find.other.and_then(|id| scene.recording.track(id)) {
        let f = &t.frames;
        let pts: Vec<Pos2> = (0..f.len())
            .map(|k| view.to_screen(rect, [f.x[k], f.y[k]]))
            .collect();
        painter.add(egui::Shape::dashed_line(
            &pts,
            Stroke::new(1.5, Color32::from_rgb(255, 220, 60)),
            5.0,
            3.0,
        ));
    }
    if let Some(c) = app.view.find.previewed() {
        let pts: Vec<Pos2> = c.ego.xy.iter().map(|p| view.to_screen(rect, *p)).collect();
        painter.add(egui::Shape::line(
            pts,
            Stroke::new(2.5, Color32::from_rgb(255, 140, 0)),
        ));
        if let Some(obb) = ego_box(&c.ego, c.event_frame) {
            outline(&painter, view, rect, &obb, Color32::from_rgb(255, 140, 0));
        }
    }
    if let Some(g) = generated {
        let ego = &g.ego;
        // The raw decode the projection was fitted to: thin and faint, for comparison.
        if let Some(raw) = &ego.raw_xy {
            let pts: Vec<Pos2> = raw.iter().map(|p| view.to_screen(rect, *p)).collect();
            painter.add(egui::Shape::line(
                pts,
                Stroke::new(1.0, Color32::from_rgba_unmultiplied(0, 230, 255, 70)),
            ));
        }
        // The variant that is checked and exported.
        let pts: Vec<Pos2> = ego.xy.iter().map(|p| view.to_screen(rect, *p)).collect();
        painter.add(egui::Shape::line(
            pts,
            Stroke::new(2.5, Color32::from_rgb(0, 230, 255)),
        ));
        // Contacts: red marks on the path, the other vehicle's box outlined at first contact.
        for c in &g.verdict.contacts {
            for fr in c.first_frame..=c.last_frame {
                if let Some(p) = ego.xy.get((fr - ego.first_frame) as usize) {
                    painter.circle_filled(view.to_screen(rect, *p), 3.0, Color32::RED);
                }
            }
            if let Some(o) = scene.recording.track(c.other_track_id) {
                if let Some(i) = o.index_of_frame(c.first_frame) {
                    let (length, width) =
                        Body::of(o.meta.class, o.meta.length, o.meta.width).extent();
                    let ob = Obb {
                        center: [o.frames.x[i], o.frames.y[i]],
                        heading: o.frames.heading[i].to_radians(),
                        length,
                        width,
                    };
                    outline(&painter, view, rect, &ob, Color32::RED);
                }
            }
        }
        // Near misses by distance: a ring at the closest approach to each road user nearer
        // than its class's threshold (1 m for pedestrians and cyclists, 0.5 m for vehicles).
        if g.verdict.contacts.is_empty() {
            for p in &g.verdict.pairs {
                let class = scene
                    .recording
                    .track(p.other_track_id)
                    .map_or(Class::Car, |t| t.meta.class);
                let a = p.min_distance;
                if a.value >= g.verdict.thresholds.near_miss_for(class).0 {
                    continue;
                }
                let k = a.frame.checked_sub(ego.first_frame);
                if let Some(q) = k.and_then(|k| ego.xy.get(k as usize)) {
                    painter.circle_stroke(
                        view.to_screen(rect, *q),
                        7.0,
                        Stroke::new(2.0, Color32::YELLOW),
                    );
                }
            }
        }
        // The variant's box at this frame.
        if let Some(ob) = ego_box(ego, frame) {
            let pts: Vec<Pos2> = ob
                .corners()
                .iter()
                .map(|q| view.to_screen(rect, *q))
                .collect();
            painter.add(egui::Shape::convex_polygon(
                pts,
                Color32::from_rgb(0, 200, 230),
                Stroke::new(2.0, Color32::WHITE),
            ));
        }
    }
    // Pins (orange diamonds) and drag targets (white rings) of the edit's goals.
    for g in st.goals() {
        match g {
            crate::goal::Goal::Pin { at, .. } => {
                let c = view.to_screen(rect, *at);
                let d = 6.0;
                painter.add(egui::Shape::convex_polygon(
                    vec![
                        c + Vec2::new(0.0, -d),
                        c + Vec2::new(d, 0.0),
                        c + Vec2::new(0.0, d),
                        c + Vec2::new(-d, 0.0),
                    ],
                    Color32::from_rgb(255, 160, 40),
                    Stroke::new(1.5, Color32::BLACK),
                ));
            }
            crate::goal::Goal::Through { at, .. } => {
                painter.circle_stroke(
                    view.to_screen(rect, *at),
                    6.0,
                    Stroke::new(2.0, Color32::WHITE),
                );
            }
            _ => {}
        }
    }
    painter.text(
        rect.left_top() + Vec2::new(8.0, 8.0),
        egui::Align2::LEFT_TOP,
        format!("frame {frame}  ·  {:.2} s", frame as f64 / rate),
        egui::FontId::monospace(13.0),
        Color32::WHITE,
    );
    if let Some(f) = pin_at {
        let r = app.studio.as_mut().map_or(Ok(()), |s| s.pin(f));
        app.result(r);
    } else if let Some(id) = clicked {
        if app.view.find.picking {
            // The Find panel's pick: the road user to aim at, not a new ego.
            app.view.find.picking = false;
            if Some(id) != app.studio.as_ref().and_then(|s| s.track) {
                app.view.find.other = Some(id);
            }
        } else {
            let r = app.studio.as_mut().map_or(Ok(()), |s| s.select_track(id));
            app.result(r);
        }
    }
}

/// The recording frame of the generated path's point under screen point `p` (within
/// 10 px), or the playback frame when `p` is on the variant's box there.
fn grab_frame(app: &StudioApp, rect: Rect, p: Pos2) -> Option<u32> {
    let st = app.studio.as_ref()?;
    let ego = &st.generated.as_ref()?.ego;
    let view = &app.view.scene;
    if let Some(ob) = ego_box(ego, st.frame) {
        let pts: Vec<Pos2> = ob
            .corners()
            .iter()
            .map(|q| view.to_screen(rect, *q))
            .collect();
        if point_in(&pts, p) {
            return Some(st.frame);
        }
    }
    let (k, d) = ego
        .xy
        .iter()
        .enumerate()
        .map(|(k, q)| (k, view.to_screen(rect, *q).distance(p)))
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    (d <= 10.0).then_some(ego.first_frame + k as u32)
}

/// The overlay colour of a model (the legend in the panel uses it too).
pub(crate) fn overlay_color(name: &str) -> Color32 {
    match name {
        "ae" => Color32::from_rgb(255, 120, 120),
        "action" => Color32::from_rgb(120, 255, 120),
        "pita-rec" => Color32::from_rgb(255, 200, 80),
        _ => Color32::from_rgb(200, 120, 255),
    }
}

fn point_in(poly: &[Pos2], p: Pos2) -> bool {
    let mut inside = false;
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
            inside = !inside;
        }
    }
    inside
}

/// The variant's box at recording frame `frame`, if the variant is there then.
/// A box's outline (2 px) in the scene.
fn outline(painter: &egui::Painter, view: &SceneView, rect: Rect, obb: &Obb, color: Color32) {
    let pts: Vec<Pos2> = obb
        .corners()
        .iter()
        .map(|p| view.to_screen(rect, *p))
        .collect();
    painter.add(egui::Shape::closed_line(pts, Stroke::new(2.0, color)));
}

fn ego_box(ego: &crate::trajectory::EgoTrajectory, frame: u32) -> Option<Obb> {
    let k = frame.checked_sub(ego.first_frame)? as usize;
    Some(Obb {
        center: *ego.xy.get(k)?,
        heading: ego.heading.as_ref().map_or(0.0, |h| h[k]),
        length: ego.length,
        width: ego.width,
    })
}
