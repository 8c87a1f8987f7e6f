//! Speed, longitudinal acceleration, curvature and lateral acceleration over time, recorded
//! vs generated, with the class's limit tiers shaded (yellow: aggressive, red: infeasible).

use egui::Color32;
use egui_plot::{Legend, Line, Plot, PlotPoints, Polygon, VLine};

use super::StudioApp;
use crate::check::kinematics::{motion_from_positions, StepMotion};
use crate::check::limits::Bounds;
use crate::kbm::DT;

struct Series {
    name: &'static str,
    get: fn(&StepMotion) -> f64,
    /// Upper and (negated) lower bounds.
    bounds: (Option<Bounds>, Option<Bounds>),
    unit: &'static str,
}

fn band(name: &str, x0: f64, x1: f64, lo: f64, hi: f64, c: Color32) -> Polygon<'static> {
    Polygon::new(
        name.to_string(),
        vec![[x0, lo], [x1, lo], [x1, hi], [x0, hi]],
    )
    .fill_color(c)
    .stroke(egui::Stroke::NONE)
}

/// Height of each plot (px): the bottom panel's default size less the timeline rows.
const PLOT_HEIGHT: f32 = 170.0;

pub fn show(app: &mut StudioApp, ui: &mut egui::Ui) {
    let Some(st) = app.studio.as_ref() else {
        return;
    };
    let (Some(scene), Some(id)) = (st.scene.as_ref(), st.track) else {
        ui.label("Select a vehicle to see its speed, acceleration and curvature.");
        return;
    };
    let Some(track) = scene.recording.track(id) else {
        return;
    };
    let f = &track.frames;
    let xy: Vec<[f64; 2]> = (0..f.len()).map(|i| [f.x[i], f.y[i]]).collect();
    let recorded = motion_from_positions(&xy, DT);
    let t0 = track.meta.initial_frame as f64;
    // What is written and checked: the positions, for recorded and generated alike.
    let generated = st.generated.as_ref().map(|g| {
        (
            g.ego.first_frame as f64,
            motion_from_positions(&g.ego.xy, DT),
        )
    });
    let profile = st.check_options.limits.profile(track.meta.class).copied();
    let series = [
        Series {
            name: "speed",
            get: |m| m.speed,
            bounds: (profile.map(|p| p.speed), None),
            unit: "m/s",
        },
        Series {
            name: "acceleration",
            get: |m| m.a_lon,
            bounds: (profile.map(|p| p.acceleration), profile.map(|p| p.braking)),
            unit: "m/s²",
        },
        Series {
            name: "curvature",
            get: |m| m.curvature,
            bounds: (profile.map(|p| p.curvature), profile.map(|p| p.curvature)),
            unit: "1/m",
        },
        Series {
            name: "lateral acceleration",
            get: |m| m.a_lat,
            bounds: (
                profile.map(|p| p.lateral_acceleration),
                profile.map(|p| p.lateral_acceleration),
            ),
            unit: "m/s²",
        },
    ];
    let now = (st.frame as f64) * DT;
    let (x0, x1) = (t0 * DT, (t0 + f.len() as f64) * DT);
    let width = (ui.available_width() / 4.0 - 8.0).max(120.0);
    // A fixed height: the bottom panel sizes itself to its content, so a plot sized from
    // the space left grew (or shrank) the panel on every frame, squeezing the scene away.
    let height = PLOT_HEIGHT;
    ui.horizontal(|ui| {
        for s in &series {
            // The y range follows the data; the limit bands are clipped to it.
            let values = recorded
                .iter()
                .chain(generated.iter().flat_map(|(_, m)| m.iter()))
                .map(|m| (s.get)(m))
                .filter(|v| v.is_finite());
            let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
            let pad = (0.1 * (hi - lo)).max(1e-3);
            let (lo, hi) = if lo.is_finite() {
                (lo - pad, hi + pad)
            } else {
                (-1.0, 1.0)
            };
            let clipped = |name: &'static str, a: f64, b: f64, c: Color32| {
                let (a, b) = (a.max(lo), b.min(hi));
                (a < b).then(|| band(name, x0, x1, a, b, c))
            };
            ui.vertical(|ui| {
                ui.label(format!("{} ({})", s.name, s.unit));
                Plot::new(s.name)
                    .width(width)
                    .height(height)
                    .legend(Legend::default())
                    .allow_scroll(false)
                    .show(ui, |p| {
                        if let Some(b) = s.bounds.0 {
                            let bands = [
                                clipped(
                                    "aggressive",
                                    b.aggressive,
                                    b.infeasible,
                                    Color32::from_rgba_unmultiplied(240, 190, 40, 40),
                                ),
                                clipped(
                                    "infeasible",
                                    b.infeasible,
                                    f64::INFINITY,
                                    Color32::from_rgba_unmultiplied(240, 70, 60, 50),
                                ),
                            ];
                            for poly in bands.into_iter().flatten() {
                                p.polygon(poly);
                            }
                        }
                        if let Some(b) = s.bounds.1 {
                            let bands = [
                                clipped(
                                    "aggressive",
                                    -b.infeasible,
                                    -b.aggressive,
                                    Color32::from_rgba_unmultiplied(240, 190, 40, 40),
                                ),
                                clipped(
                                    "infeasible",
                                    f64::NEG_INFINITY,
                                    -b.infeasible,
                                    Color32::from_rgba_unmultiplied(240, 70, 60, 50),
                                ),
                            ];
                            for poly in bands.into_iter().flatten() {
                                p.polygon(poly);
                            }
                        }
                        let pts: PlotPoints = recorded
                            .iter()
                            .enumerate()
                            .map(|(i, m)| [(t0 + i as f64) * DT, (s.get)(m)])
                            .collect();
                        p.line(Line::new("recorded", pts).color(Color32::from_gray(220)));
                        if let Some((g0, m)) = &generated {
                            let pts: PlotPoints = m
                                .iter()
                                .enumerate()
                                .map(|(i, m)| [(g0 + i as f64) * DT, (s.get)(m)])
                                .collect();
                            p.line(
                                Line::new("generated", pts).color(Color32::from_rgb(0, 230, 255)),
                            );
                        }
                        p.vline(VLine::new("now", now).color(Color32::WHITE));
                    });
            });
        }
    });
}
