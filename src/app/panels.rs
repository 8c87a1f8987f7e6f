//! The side, top and bottom panels: recordings and tracks, model and latent sliders, the
//! check, export, timeline, status bar.

use egui::Color32;

use super::StudioApp;
use crate::check::kinematics::Tier;
use crate::check::Safety;
use crate::dataset::Class;

pub fn top_bar(app: &mut StudioApp, ui: &mut egui::Ui) {
    egui::Panel::top("top").show(ui, |ui| {
        ui.horizontal(|ui| {
            ui.heading("PITA Studio");
            ui.separator();
            let Some(st) = app.studio.as_ref() else {
                return;
            };
            ui.label(format!("data: {}", st.data.short_label()))
                .on_hover_text(format!(
                    "{}\n(drop a rounD folder or its files on the window to open another)",
                    st.data.label()
                ));
            super::open_data_buttons(app, ui);
            let Some(st) = app.studio.as_ref() else {
                return;
            };
            ui.separator();
            let current = st
                .model()
                .map(|(n, _)| n.to_string())
                .unwrap_or_else(|| "none".into());
            let names = st.model_names.clone();
            let mut pick = None;
            egui::ComboBox::from_label("model")
                .selected_text(current.clone())
                .show_ui(ui, |ui| {
                    for n in &names {
                        if ui.selectable_label(*n == current, n).clicked() {
                            pick = Some(n.clone());
                        }
                    }
                });
            if let Some(n) = pick {
                let r = app.studio.as_mut().map_or(Ok(()), |s| s.select_model(&n));
                app.result(r);
            }
            let (can_undo, can_redo) = app
                .studio
                .as_ref()
                .map_or((false, false), |s| (s.can_undo(), s.can_redo()));
            if ui
                .add_enabled(can_undo, egui::Button::new("Undo"))
                .on_hover_text("Ctrl+Z")
                .clicked()
            {
                let r = app.studio.as_mut().map_or(Ok(()), |s| s.undo());
                app.result(r);
            }
            if ui
                .add_enabled(can_redo, egui::Button::new("Redo"))
                .on_hover_text("Ctrl+Shift+Z")
                .clicked()
            {
                let r = app.studio.as_mut().map_or(Ok(()), |s| s.redo());
                app.result(r);
            }
        });
    });
}

pub fn status_bar(app: &mut StudioApp, ui: &mut egui::Ui) {
    egui::Panel::bottom("status").show(ui, |ui| {
        ui.horizontal(|ui| {
            if let Some(l) = &app.loading {
                ui.spinner();
                ui.label(l);
            }
            if let Some((d, p, c)) = app.last_edit_ms {
                ui.label(format!(
                    "last edit: decode {d:.1} ms + projection {p:.1} ms + check {c:.1} ms"
                ));
                ui.separator();
            }
            let col = if app.status_is_error {
                Color32::from_rgb(255, 110, 110)
            } else {
                Color32::LIGHT_GRAY
            };
            ui.colored_label(col, &app.status);
        });
    });
}

pub fn left_panel(app: &mut StudioApp, ui: &mut egui::Ui) {
    egui::Panel::left("recordings")
        .default_size(300.0)
        .show(ui, |ui| {
            ui.heading("Recordings");
            let Some(st) = app.studio.as_ref() else {
                return;
            };
            let open = st.scene.as_ref().map(|s| s.recording.meta.recording_id);
            let infos = st.recordings.clone();
            let mut pick = None;
            egui::ScrollArea::vertical()
                .id_salt("recs")
                .max_height(180.0)
                .show(ui, |ui| {
                    for r in &infos {
                        let classes: Vec<String> = r
                            .per_class
                            .iter()
                            .map(|(c, n)| format!("{c} {n}"))
                            .collect();
                        let text = format!(
                            "{:02} · {} · {:.0} s · {} tracks\n     {}",
                            r.recording_id,
                            r.map.trim_start_matches("DEU_"),
                            r.duration_s,
                            r.tracks,
                            classes.join(", ")
                        );
                        if ui
                            .selectable_label(open == Some(r.recording_id), text)
                            .clicked()
                        {
                            pick = Some(r.recording_id);
                        }
                    }
                });
            if let Some(id) = pick {
                app.open_recording(id);
            }
            ui.separator();
            ui.heading("Tracks");
            let v = &mut app.view;
            ui.horizontal(|ui| {
                egui::ComboBox::from_label("class")
                    .selected_text(v.class_filter.map_or("all".to_string(), |c| c.to_string()))
                    .show_ui(ui, |ui| {
                        ui.selectable_value(&mut v.class_filter, None, "all");
                        for c in Class::ALL {
                            ui.selectable_value(&mut v.class_filter, Some(c), c.as_str());
                        }
                    });
            });
            ui.add(egui::Slider::new(&mut v.min_frames, 0..=1000).text("min frames"));
            ui.checkbox(&mut v.moving_only, "moving (> 5 m)");
            ui.horizontal(|ui| {
                let l = ui.label("id");
                ui.text_edit_singleline(&mut v.search).labelled_by(l.id);
            });
            let Some(st) = app.studio.as_ref() else {
                return;
            };
            let Some(scene) = st.scene.as_ref() else {
                return;
            };
            let selected = st.track;
            let needed = st.model().map_or(350, |(_, m)| m.config().t);
            let rate = st.frame_rate();
            let mut pick = None;
            egui::ScrollArea::vertical()
                .id_salt("tracks")
                .show(ui, |ui| {
                    for t in &scene.recording.tracks {
                        let f = &t.frames;
                        let moved = f.len() > 1
                            && (f.x[f.len() - 1] - f.x[0]).hypot(f.y[f.len() - 1] - f.y[0]) > 5.0;
                        let v = &app.view;
                        if v.class_filter.is_some_and(|c| c != t.meta.class)
                            || (t.meta.num_frames < v.min_frames)
                            || (v.moving_only && !moved)
                            || (!v.search.trim().is_empty()
                                && !t.meta.track_id.to_string().contains(v.search.trim()))
                        {
                            continue;
                        }
                        let editable = t.meta.class.is_vehicle() && f.len() >= needed;
                        let text = format!(
                            "track {} · {} · {:.1} s{}",
                            t.meta.track_id,
                            t.meta.class,
                            t.meta.num_frames as f64 / rate,
                            if editable { "" } else { " (too short to edit)" }
                        );
                        if ui
                            .selectable_label(selected == Some(t.meta.track_id), text)
                            .clicked()
                        {
                            pick = Some(t.meta.track_id);
                        }
                    }
                });
            if let Some(id) = pick {
                let r = app.studio.as_mut().map_or(Ok(()), |s| s.select_track(id));
                app.result(r);
            }
        });
}

/// A traffic-light dot.
fn light(ui: &mut egui::Ui, c: Color32) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(18.0, 18.0), egui::Sense::hover());
    ui.painter().circle_filled(rect.center(), 8.0, c);
}

fn tier_color(t: Tier) -> Color32 {
    match t {
        Tier::Feasible => Color32::from_rgb(80, 200, 90),
        Tier::Aggressive => Color32::from_rgb(240, 190, 40),
        Tier::Infeasible => Color32::from_rgb(240, 70, 60),
    }
}

fn safety_color(s: Safety) -> Color32 {
    match s {
        Safety::Safe => Color32::from_rgb(80, 200, 90),
        Safety::NearMiss => Color32::from_rgb(240, 190, 40),
        Safety::Collides => Color32::from_rgb(240, 70, 60),
    }
}

pub fn right_panel(app: &mut StudioApp, ui: &mut egui::Ui) {
    egui::Panel::right("edit")
        .default_size(360.0)
        .show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                intent_section(app, ui);
                ui.separator();
                super::find::find_section(app, ui);
                ui.separator();
                latent_section(app, ui);
                ui.separator();
                check_section(app, ui);
                ui.separator();
                export_section(app, ui);
            });
        });
}

/// Beyond this many σ along a component the training codes end (the sliders' mark).
const EXTRAPOLATED_SIGMA: f64 = 3.0;

/// The controls a designer thinks in: each attribute in its unit, starting at the
/// variant's value, the recorded distribution shaded behind it; an exit picker; the pins;
/// how the goals are met on what is written.
fn intent_section(app: &mut StudioApp, ui: &mut egui::Ui) {
    use crate::attributes::CONTINUOUS;
    use crate::goal::Goal;
    ui.heading("Intent");
    app.view.intent_dragging = false;
    let Some(st) = app.studio.as_ref() else {
        return;
    };
    if st.edit.is_none() {
        ui.label("Select a vehicle to edit it by speed, offset, arrival, braking, exit or by dragging its path.");
        return;
    }
    let Some(dirs) = st.model().and_then(|(_, m)| m.directions.clone()) else {
        ui.colored_label(
            Color32::YELLOW,
            "This model has no attributes.json: run `pita latent`.",
        );
        return;
    };
    let now = st.attributes();
    let recorded = st.recorded_attributes();
    let earliest = st.earliest_arrival();
    let goals = st.goals().to_vec();
    let window_s = st.edit.as_ref().map_or(0.0, |e| {
        e.window.xy.len().saturating_sub(1) as f64 * crate::kbm::DT
    });
    let arms: Vec<String> = st
        .scene
        .as_ref()
        .map(|s| s.road.arms.iter().map(|a| a.name.clone()).collect())
        .unwrap_or_default();
    let time = ui.input(|i| i.time);
    let mut command: Option<(crate::attributes::Attribute, f64, bool)> = None;
    let mut dragging = false;
    let mut released_value = false;
    for (i, a) in CONTINUOUS.into_iter().enumerate() {
        let Some(f) = dirs.get(a) else { continue };
        let shown = now.as_ref().and_then(|v| v.get(a));
        let commanded = goals.iter().find_map(|g| match g {
            Goal::Attribute { attribute, value } if *attribute == a => Some(*value),
            _ => None,
        });
        let Some(shown) = shown else {
            ui.label(format!("{}: — ({})", a.name(), undefined_why(a)))
                .on_hover_text(a.description());
            continue;
        };
        let mut v = app.view.intent_values[i].unwrap_or(shown);
        let q = &f.quantiles;
        let (mut min, max) = a.range(window_s);
        if a == crate::attributes::Attribute::Arrival {
            // Earlier than its class's hard limits reach the entry is refused: not offered.
            min = min.max(earliest.unwrap_or(min));
        }
        let lo = (q.first().copied().unwrap_or(shown).min(shown) - f.sigma)
            .max(min)
            .min(shown);
        let hi = (q.last().copied().unwrap_or(shown).max(shown) + f.sigma).min(max);
        // While it is moved, the range it had when the drag began.
        let (lo, hi) = match app.view.intent_ranges[i] {
            Some(range) if app.view.intent_values[i].is_some() => range,
            _ => (lo, hi),
        };
        let r = ui
            .add(
                egui::Slider::new(&mut v, lo..=hi)
                    .text(format!("{} ({})", a.name(), a.unit()))
                    .max_decimals(2)
                    .clamping(egui::SliderClamping::Never),
            )
            .on_hover_text(format!(
                "{}; recorded for this vehicle {}, training windows {:.2} ± {:.2} {}; {}{}",
                a.description(),
                recorded
                    .as_ref()
                    .and_then(|r| r.get(a))
                    .map_or("—".into(), |v| format!("{v:.2}")),
                f.mean,
                f.sigma,
                a.unit(),
                if f.linear {
                    format!(
                        "a line in the latent space (held-out R² {:.2})",
                        f.probe.r2_cv
                    )
                } else {
                    format!("reached by the goal solver (probe R² {:.2})", f.probe.r2_cv)
                },
                commanded.map_or(String::new(), |c| format!("; asked {c:.2}"))
            ));
        shade_distribution(ui, r.rect, lo, hi, q);
        if r.dragged() {
            if app.view.intent_values[i].is_none() {
                app.view.intent_ranges[i] = Some((lo, hi));
            }
            app.view.intent_values[i] = Some(v);
            dragging = true;
        } else if r.drag_stopped() {
            app.view.intent_values[i] = None;
            released_value = true;
        } else if !r.dragged() && app.view.intent_values[i].is_some() && !r.has_focus() {
            app.view.intent_values[i] = None;
        }
        if app.view.intent_values[i].is_none() {
            app.view.intent_ranges[i] = None;
        }
        if r.changed() {
            let key = 1000 + i;
            let coalesce = app
                .view
                .last_change
                .is_some_and(|(k, t)| k == key && time - t < 0.6);
            app.view.last_change = Some((key, time));
            command = Some((a, v, coalesce));
        }
    }
    // The exit: as the variant leaves now, or another arm.
    let asked_exit = goals.iter().find_map(|g| match g {
        Goal::Exit { arm } => Some(arm.clone()),
        _ => None,
    });
    let current = now.as_ref().and_then(|v| v.exit.clone());
    let mut exit_choice: Option<Option<String>> = None;
    ui.horizontal(|ui| {
        let name = ui.label("exit");
        let label = asked_exit
            .clone()
            .or(current.clone())
            .unwrap_or_else(|| "none in the window".into());
        egui::ComboBox::from_id_salt("exit")
            .selected_text(label)
            .show_ui(ui, |ui| {
                if ui
                    .selectable_label(asked_exit.is_none(), "as it drives")
                    .clicked()
                {
                    exit_choice = Some(None);
                }
                for arm in &arms {
                    if ui
                        .selectable_label(asked_exit.as_deref() == Some(arm), arm)
                        .clicked()
                    {
                        exit_choice = Some(Some(arm.clone()));
                    }
                }
            })
            .response
            .labelled_by(name.id);
    });
    let mut leave = st.may_leave_road;
    let toggled = ui
        .checkbox(&mut leave, "may leave the road")
        .on_hover_text(
            "Off (the default), the solver keeps the variant on the road: a command that only \
             a drive over the verge meets is missed, and the miss is shown. On, it is met \
             there, and the Check panel's road row says how far off it goes. Toggling solves \
             the goals again.",
        )
        .changed();
    // Pins, drags and how every goal is met on the written variant.
    let achieved = st
        .generated
        .as_ref()
        .map(|g| g.achieved.clone())
        .unwrap_or_default();
    let mut unpin: Option<u32> = None;
    if achieved.is_empty() {
        ui.weak("Drag the cyan path (or the vehicle's box) in the scene; shift-click it to pin a point.");
    }
    for a in &achieved {
        ui.horizontal(|ui| {
            let (c, word) = if a.met {
                (Color32::from_rgb(90, 200, 90), "met")
            } else {
                (Color32::from_rgb(255, 120, 80), "not met")
            };
            let what = match &a.goal {
                Goal::Attribute { attribute, value } => format!(
                    "{attribute} asked {value:.2}, got {} {}",
                    a.value.map_or("undefined".into(), |v| format!("{v:.2}")),
                    attribute.unit()
                ),
                Goal::Exit { arm } => {
                    format!(
                        "exit asked {arm}, got {}",
                        a.exit.as_deref().unwrap_or("none")
                    )
                }
                Goal::Through { frame, .. } => format!(
                    "drag at frame {frame}: {} m off",
                    a.residual.map_or("—".into(), |d| format!("{d:.2}"))
                ),
                Goal::Pin { frame, .. } => format!(
                    "pin at frame {frame}: {} m off",
                    a.residual.map_or("—".into(), |d| format!("{d:.2}"))
                ),
            };
            ui.colored_label(c, format!("{what} · {word}"));
            if let Goal::Pin { frame, .. } = &a.goal {
                if ui
                    .small_button("remove")
                    .on_hover_text("remove this pin")
                    .clicked()
                {
                    unpin = Some(*frame);
                }
            }
        });
    }
    app.view.intent_dragging = dragging;
    let Some(st) = app.studio.as_mut() else {
        return;
    };
    let r = if let Some((a, v, c)) = command {
        st.dragging = dragging;
        st.set_attribute(a, v, c).map(|_| ())
    } else if let Some(arm) = exit_choice {
        st.set_exit(arm).map(|_| ())
    } else if let Some(f) = unpin {
        st.unpin(f)
    } else if toggled {
        st.may_leave_road = leave;
        if st.goals().is_empty() {
            return;
        }
        st.solve_goals(st.goals().to_vec(), false).map(|_| ())
    } else if released_value && !dragging {
        st.dragging = false;
        st.settle().map(|_| ())
    } else {
        return;
    };
    app.result(r);
}

/// Why an attribute has no value for the variant.
fn undefined_why(a: crate::attributes::Attribute) -> &'static str {
    use crate::attributes::Attribute;
    match a {
        Attribute::Offset => "not in the ring within the window",
        Attribute::Arrival => "does not enter the ring within the window",
        _ => "undefined",
    }
}

/// The recorded distribution behind an attribute's slider rail: 5–95 % light, 25–75 %
/// darker, the median a tick.
fn shade_distribution(ui: &egui::Ui, rect: egui::Rect, lo: f64, hi: f64, q: &[f64]) {
    if q.len() < 5 || hi <= lo {
        return;
    }
    let w = ui.spacing().slider_width;
    let x = |v: f64| rect.left() + ((v - lo) / (hi - lo)).clamp(0.0, 1.0) as f32 * w;
    let y0 = rect.center().y - 3.0;
    let y1 = rect.center().y + 3.0;
    let band = |a: f64, b: f64, alpha: u8| {
        ui.painter().rect_filled(
            egui::Rect::from_x_y_ranges(x(a)..=x(b), y0..=y1),
            1.0,
            Color32::from_rgba_unmultiplied(120, 180, 255, alpha),
        );
    };
    band(q[0], q[4], 40);
    band(q[1], q[3], 80);
    let m = x(q[2]);
    ui.painter().line_segment(
        [egui::pos2(m, y0 - 2.0), egui::pos2(m, y1 + 2.0)],
        egui::Stroke::new(1.0, Color32::from_rgba_unmultiplied(200, 230, 255, 160)),
    );
}

fn latent_section(app: &mut StudioApp, ui: &mut egui::Ui) {
    ui.heading("Latent");
    let Some(st) = app.studio.as_ref() else {
        return;
    };
    let Some(e) = st.edit.as_ref() else {
        ui.label(if st.model().is_none() {
            "Pick a model above."
        } else {
            "Select a vehicle (a track of 14 s or more) in the list or the scene."
        });
        return;
    };
    let space = st.model().and_then(|(_, m)| m.latent.clone());
    let Some(space) = space else {
        ui.colored_label(
            Color32::YELLOW,
            "This model has no latent.json: run `pita latent`.",
        );
        return;
    };
    ui.label(format!(
        "track {} · window {}–{} · {}",
        e.track_id,
        e.window.start_frame,
        e.window.start_frame + e.window.xy.len() as u32 - 1,
        e.method
    ));
    let mut values = e.sliders.values.clone();
    let start = e.sliders.start.clone();
    let mut shift = e.time_shift;
    let mut change: Option<(usize, f64, bool)> = None;
    let mut dragging = false;
    // Where the code is along every stored component (the solver moves all 32): beyond
    // ±3 σ the training codes end and the decoder extrapolates.
    let coords = space.coords(&e.latent(&space), space.k());
    let outside: Vec<(usize, f64)> = coords
        .iter()
        .enumerate()
        .filter(|(_, c)| c.abs() > EXTRAPOLATED_SIGMA)
        .map(|(i, c)| (i, *c))
        .collect();
    if !outside.is_empty() {
        ui.colored_label(
            Color32::from_rgb(255, 170, 60),
            format!(
                "extrapolated: {} beyond the ±{EXTRAPOLATED_SIGMA} σ the training codes cover; \
                 the decoder has seen no such code and may drive loops or crawl",
                outside
                    .iter()
                    .map(|(i, c)| format!("PC {} at {c:+.1} σ", i + 1))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        );
    }
    let header = egui::CollapsingHeader::new(format!("components ({})", values.len()))
        .id_salt("components")
        .open(Some(app.view.show_components))
        .show(ui, |ui| {
            for (i, v) in values.iter_mut().enumerate() {
                let explained = space.explained.get(i).copied().unwrap_or(0.0) * 100.0;
                let r = ui
                    .add(
                        egui::Slider::new(v, -4.0..=4.0)
                            .text(format!("PC {}", i + 1))
                            .max_decimals(3)
                            // Never: the encoded value may lie outside the rail and must not be
                            // rounded or clamped just by being shown.
                            .clamping(egui::SliderClamping::Never),
                    )
                    .on_hover_text(format!(
                "component {} ({explained:.1} % of the variance), σ units; starts at {:+.2}",
                i + 1,
                start[i]
            ));
                if v.abs() > EXTRAPOLATED_SIGMA {
                    ui.painter().text(
                        r.rect.right_center(),
                        egui::Align2::RIGHT_CENTER,
                        "extrapolated",
                        egui::FontId::proportional(10.0),
                        Color32::from_rgb(255, 170, 60),
                    );
                }
                if r.changed() {
                    change = Some((i, *v, false));
                }
                dragging |= r.dragged();
            }
        });
    if header.header_response.clicked() {
        app.view.show_components = !app.view.show_components;
    }
    let r = ui.add(egui::Slider::new(&mut shift, -100..=100).text("time shift (frames)"));
    let shift_changed = r.changed().then_some(false);
    dragging |= r.dragged();
    // Changes to one control in quick succession (a drag, or a typed value settling) are
    // one undo step.
    let now = ui.input(|i| i.time);
    let control = change.map(|c| c.0).or(shift_changed.map(|_| usize::MAX));
    let coalesce = control.is_some_and(|c| {
        app.view
            .last_change
            .is_some_and(|(k, t)| k == c && now - t < 0.6)
    });
    if let Some(c) = control {
        app.view.last_change = Some((c, now));
    }
    let change = change.map(|(i, v, _)| (i, v, coalesce));
    let shift_changed = shift_changed.map(|_| coalesce);
    let mut reset = false;
    let mut randomize = false;
    let mut interp = false;
    ui.horizontal(|ui| {
        reset = ui.button("Reset").clicked();
        randomize = ui.button("Randomize").clicked();
        let l = ui.label("seed");
        ui.add(egui::DragValue::new(&mut app.view.seed))
            .labelled_by(l.id);
    });
    ui.horizontal(|ui| {
        let b = ui.button("Interpolate to track");
        interp = b.clicked();
        ui.add(egui::DragValue::new(&mut app.view.interpolate_track))
            .labelled_by(b.id);
        ui.add(egui::Slider::new(&mut app.view.interpolate_t, 0.0..=1.0).text("t"));
    });
    ui.checkbox(
        &mut app.view.overlay_all_models,
        "overlay every model's reconstruction",
    );
    let Some(st) = app.studio.as_mut() else {
        return;
    };
    let dragging = dragging || app.view.path_drag.is_some() || app.view.intent_dragging;
    st.dragging = dragging;
    let mut raw = matches!(st.output, crate::trajectory::projection::Output::Raw);
    let raw_toggled = ui
        .checkbox(&mut raw, "raw decoder output (no KBM projection)")
        .on_hover_text(
            "By default the variant is the exact kinematic-bicycle trajectory nearest to the \
             decoded positions; raw keeps the decoder's output, checked as written.",
        )
        .changed();
    let r = if raw_toggled {
        st.set_raw(raw)
    } else if let Some((i, v, c)) = change {
        st.set_slider(i, v, c)
    } else if let Some(c) = shift_changed {
        st.set_time_shift(shift, c)
    } else if reset {
        st.reset()
    } else if randomize {
        let seed = app.view.seed;
        app.view.seed += 1;
        st.randomize(seed)
    } else if interp {
        st.interpolate_to(app.view.interpolate_track, app.view.interpolate_t)
    } else {
        Ok(())
    };
    let changed = change.is_some() || shift_changed.is_some() || reset || randomize || interp;
    if changed {
        app.result(r);
    } else if !dragging {
        // The drag is over: finish a projection it left on its budget.
        let settled = app.studio.as_mut().map(|st| st.settle());
        match settled {
            Some(Ok(true)) => app.result(Ok(())),
            Some(Err(e)) => app.result(Err(e)),
            _ => {}
        }
    }
    if app.view.overlay_all_models && app.overlay_key != overlay_key(app) {
        overlays(app);
    }
    if app.view.overlay_all_models && app.overlay_key.is_some() {
        overlay_legend(app, ui);
    }
}

/// What the overlays depend on: the selected window (recording, track, start frame) and
/// whether the studio shows raw output.
pub(crate) fn overlay_key(app: &StudioApp) -> Option<(u32, u32, u32, bool)> {
    let st = app.studio.as_ref()?;
    let e = st.edit.as_ref()?;
    let raw = matches!(st.output, crate::trajectory::projection::Output::Raw);
    Some((e.window.recording_id, e.track_id, e.window.start_frame, raw))
}

/// Each overlay's colour, model and form (projected, with its displacement, or raw).
fn overlay_legend(app: &StudioApp, ui: &mut egui::Ui) {
    use crate::editing::studio::OverlayForm;
    for o in &app.overlays {
        ui.horizontal(|ui| {
            ui.colored_label(super::scene_view::overlay_color(&o.model), "━━");
            let what = match &o.form {
                OverlayForm::Projected(r) => format!(
                    "{}: projected, moved {:.2} m RMS",
                    o.model, r.displacement_rmse
                ),
                OverlayForm::Raw => format!("{}: raw decode (dashed)", o.model),
                OverlayForm::NotProjected(e) => {
                    format!("{}: raw decode (dashed), not projected: {e}", o.model)
                }
            };
            ui.label(what);
        });
    }
}

/// Reconstructions of the selected window by every model (the paper's Fig. 1), in the
/// studio's output form, computed once per window and form.
fn overlays(app: &mut StudioApp) {
    let Some(st) = app.studio.as_ref() else {
        return;
    };
    app.overlays = st.overlays();
    app.overlay_key = overlay_key(app);
}

fn check_section(app: &mut StudioApp, ui: &mut egui::Ui) {
    ui.heading("Check");
    let Some(st) = app.studio.as_ref() else {
        return;
    };
    let Some(g) = st.generated.as_ref() else {
        ui.label("No variant yet.");
        return;
    };
    let v = &g.verdict;
    let unsettled = st.is_unsettled();
    ui.horizontal(|ui| {
        light(ui, tier_color(v.feasibility));
        ui.label(v.feasibility.to_string());
        light(ui, safety_color(v.safety));
        ui.label(v.safety.to_string());
    });
    if let Some(o) = &st.original {
        ui.small(format!("recorded: {}, {}", o.feasibility, o.safety));
    }
    let mut jump = None;
    // One row per limit exceeded: label · worst value · limit · frame link, laid out left
    // to right (wrapping onto a second line in a narrow panel, never over each other).
    for s in &v.violations {
        let frame = v.first_frame + s.worst_step as u32;
        ui.horizontal_wrapped(|ui| {
            // A left-aligned cell at least `width` wide (a longer text widens it).
            let cell = |ui: &mut egui::Ui, text: egui::RichText, width: f32| {
                ui.allocate_ui_with_layout(
                    egui::vec2(width, ui.spacing().interact_size.y),
                    egui::Layout::left_to_right(egui::Align::Center),
                    |ui| ui.add(egui::Label::new(text).wrap_mode(egui::TextWrapMode::Extend)),
                )
                .inner
            };
            cell(
                ui,
                egui::RichText::new(s.quantity.label()).color(tier_color(s.tier)),
                150.0,
            )
            .on_hover_text(format!("{} over {} steps", s.tier, s.steps));
            cell(ui, egui::RichText::new(format!("{:.3}", s.worst)), 52.0);
            cell(
                ui,
                egui::RichText::new(format!("limit {}", s.limit)).weak(),
                70.0,
            );
            if ui.link(format!("frame {frame}")).clicked() {
                jump = Some(frame);
            }
        });
    }
    if v.violations.is_empty() {
        ui.label("every limit held");
    }
    let show = |ui: &mut egui::Ui,
                name: &str,
                unit: &str,
                x: Option<(u32, crate::check::criticality::AtFrame)>,
                jump: &mut Option<u32>| {
        ui.horizontal(|ui| match x {
            Some((id, a)) => {
                ui.label(format!("{name}: {:.2} {unit} to track {id}", a.value));
                if ui.link(format!("frame {}", a.frame)).clicked() {
                    *jump = Some(a.frame);
                }
            }
            None => {
                ui.label(format!("{name}: none"));
            }
        });
    };
    show(ui, "min distance", "m", v.min_distance, &mut jump);
    show(ui, "TTC", "s", v.min_ttc, &mut jump);
    show(ui, "PET", "s", v.min_pet, &mut jump);
    for c in &v.contacts {
        ui.horizontal(|ui| {
            ui.colored_label(
                Color32::from_rgb(240, 70, 60),
                format!(
                    "contact with {} at {:.1} m/s",
                    c.other_track_id, c.impact_speed
                ),
            );
            if ui
                .link(format!("frames {}–{}", c.first_frame, c.last_frame))
                .clicked()
            {
                jump = Some(c.first_frame);
            }
        });
    }
    if let Some(o) = st.off_road() {
        let how = "the vehicle's centre more than 0.5 m off the drivable lanes (lanes that \
                   end at the map's edge go on straight), on what is written";
        ui.horizontal_wrapped(|ui| {
            if o.frames == 0 {
                ui.label("on the road").on_hover_text(how);
            } else {
                ui.colored_label(
                    Color32::from_rgb(255, 170, 60),
                    format!("off the road: {} frames, up to {:.1} m", o.frames, o.worst),
                )
                .on_hover_text(how);
                if ui.link(format!("frame {}", o.worst_frame)).clicked() {
                    jump = Some(o.worst_frame);
                }
            }
            if o.recorded > 0 {
                ui.small(format!("(recorded: {} frames off)", o.recorded));
            }
        });
    }
    match v.projection {
        Some(p) => {
            ui.horizontal(|ui| {
                ui.small(format!(
                    "projected onto the KBM{}: moved {:.2} m RMS, {:.2} m at most",
                    if p.converged {
                        ""
                    } else if unsettled {
                        " (best so far, while dragging)"
                    } else {
                        " (did not converge: the best rollout it reached)"
                    },
                    p.displacement_rmse,
                    p.displacement_max
                ));
                if ui
                    .small_button(format!("frame {}", p.displacement_max_frame))
                    .clicked()
                {
                    jump = Some(p.displacement_max_frame);
                }
            });
        }
        None => {
            ui.small("raw decoder output (not projected)");
        }
    }
    if let Some(c) = v.consistency {
        ui.small(format!(
            "states vs positions: {:.3} m, {:.3} rad, {:.3} m/s at most",
            c.position.value, c.heading.value, c.speed.value
        ));
    }
    if let Some(f) = jump {
        if let Some(st) = app.studio.as_mut() {
            st.frame = f;
        }
    }
}

fn selected_formats(app: &StudioApp) -> Vec<crate::export::Format> {
    app.view
        .export_formats
        .iter()
        .filter(|(_, on)| *on)
        .map(|(f, _)| *f)
        .collect()
}

fn export_section(app: &mut StudioApp, ui: &mut egui::Ui) {
    ui.heading("Export");
    for (f, on) in app.view.export_formats.iter_mut() {
        ui.checkbox(on, f.name());
    }
    // The browser has no folders: exports are downloads.
    #[cfg(not(target_arch = "wasm32"))]
    ui.horizontal(|ui| {
        let l = ui.label("folder");
        ui.text_edit_singleline(&mut app.view.export_dir)
            .labelled_by(l.id);
    });
    ui.horizontal(|ui| {
        let l = ui.label("name");
        ui.text_edit_singleline(&mut app.view.export_name)
            .labelled_by(l.id);
    });
    #[cfg(not(target_arch = "wasm32"))]
    ui.checkbox(&mut app.view.export_force, "overwrite");
    #[cfg(target_arch = "wasm32")]
    if ui.button("Download").clicked() {
        let formats = selected_formats(app);
        let name = app.view.export_name.trim().to_string();
        let r = app.studio.as_ref().map(|s| s.export_files(&formats, &name));
        match r {
            Some(Ok(files)) => match super::web::download_all(&files) {
                Ok(names) => app.set_status(format!("downloaded {}", names.join(", "))),
                Err(e) => app.set_error(format!("download failed: {e}")),
            },
            Some(Err(e)) => app.set_error(format!("export failed: {e}")),
            None => {}
        }
    }
    #[cfg(not(target_arch = "wasm32"))]
    if ui.button("Export").clicked() {
        let formats = selected_formats(app);
        let dir = std::path::PathBuf::from(app.view.export_dir.trim());
        let name = app.view.export_name.trim().to_string();
        let r = app
            .studio
            .as_ref()
            .map(|s| s.export(&formats, &dir, &name, app.view.export_force));
        match r {
            Some(Ok(paths)) => {
                let list: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
                app.set_status(format!("wrote {}", list.join(", ")));
            }
            Some(Err(e)) => app.set_error(format!("export failed: {e}")),
            None => {}
        }
    }
}

pub fn bottom_panel(app: &mut StudioApp, ui: &mut egui::Ui) {
    egui::Panel::bottom("timeline")
        .default_size(260.0)
        .resizable(true)
        .show(ui, |ui| {
            let Some(st) = app.studio.as_mut() else {
                return;
            };
            let (f0, f1) = st.frame_range();
            let first_collision = st.first_collision();
            ui.horizontal(|ui| {
                if ui
                    .button(if app.view.playing { "Pause" } else { "Play" })
                    .on_hover_text("Space")
                    .clicked()
                {
                    app.view.playing = !app.view.playing;
                }
                if ui.button("<").on_hover_text("Left arrow").clicked() {
                    st.frame = st.frame.saturating_sub(1).max(f0);
                }
                if ui.button(">").on_hover_text("Right arrow").clicked() {
                    st.frame = (st.frame + 1).min(f1);
                }
                ui.add(
                    egui::Slider::new(&mut app.view.speed, 0.1..=8.0)
                        .logarithmic(true)
                        .text("speed"),
                );
                if ui
                    .add_enabled(
                        first_collision.is_some(),
                        egui::Button::new("First collision"),
                    )
                    .clicked()
                {
                    if let Some(f) = first_collision {
                        st.frame = f;
                    }
                }
            });
            ui.spacing_mut().slider_width = (ui.available_width() - 120.0).max(100.0);
            ui.add(egui::Slider::new(&mut st.frame, f0..=f1.max(f0 + 1)).text("frame"));
            super::plots::show(app, ui);
        });
}
