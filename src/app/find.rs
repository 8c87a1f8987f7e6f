//! The Find panel: pick another road user (click it in the scene, or from the list of the
//! variant's nearest), a target and its value, and search for variants that meet it. The
//! search ([`crate::search::PairSearch`]) runs on a worker thread natively and in
//! time-sliced steps per frame in the browser; the panel only starts, polls, cancels and
//! shows it. Hovering a candidate previews its path; clicking loads it as one undo step.

use egui::{Color32, RichText};
use web_time::Instant;

use super::StudioApp;
#[cfg(target_arch = "wasm32")]
use crate::search::PairSearch;
use crate::search::{rank_into, Candidate, PairTarget, Problem, Progress, SearchOptions, Zone};

/// Messages from the worker.
#[cfg(not(target_arch = "wasm32"))]
enum Msg {
    Found(Box<Candidate>),
    Progress(Progress),
    Failed(String),
    Done(Progress),
}

/// A search in flight.
pub(crate) struct Running {
    started: Instant,
    #[cfg(not(target_arch = "wasm32"))]
    cancel: std::sync::Arc<std::sync::atomic::AtomicBool>,
    #[cfg(not(target_arch = "wasm32"))]
    rx: std::sync::mpsc::Receiver<Msg>,
    #[cfg(target_arch = "wasm32")]
    search: PairSearch,
    /// When Cancel was pressed (the worker stops after its current step).
    cancelled: Option<Instant>,
}

/// The panel's state (what the UI owns; the search owns the rest).
pub struct FindState {
    /// The road user aimed at.
    pub other: Option<u32>,
    /// The next click in the scene picks the other road user.
    pub picking: bool,
    /// 0 collision, 1 near miss, 2 TTC, 3 PET.
    pub kind: usize,
    pub zone: Option<Zone>,
    /// The asked distance (m) or time (s) of the chosen kind.
    pub values: [f64; 4],
    /// Time budget (s).
    pub seconds: f64,
    pub(crate) running: Option<Running>,
    /// What the listed candidates were searched for (loading checks they still belong to
    /// the edit).
    pub problem: Option<Problem>,
    pub candidates: Vec<Candidate>,
    /// Hovered candidate (its path is previewed in the scene).
    pub hover: Option<usize>,
    pub progress: Option<Progress>,
    /// Wall time of the last search, and how long its cancel took to stop the worker (s).
    pub elapsed: f64,
    pub cancel_latency: Option<f64>,
    pub error: Option<String>,
}

impl Default for FindState {
    fn default() -> Self {
        FindState {
            other: None,
            picking: false,
            kind: 0,
            zone: None,
            values: [0.0, 0.5, 1.0, 1.0],
            seconds: 10.0,
            running: None,
            problem: None,
            candidates: Vec::new(),
            hover: None,
            progress: None,
            elapsed: 0.0,
            cancel_latency: None,
            error: None,
        }
    }
}

impl FindState {
    /// The target the controls describe.
    pub fn target(&self) -> PairTarget {
        match self.kind {
            1 => PairTarget::NearMiss {
                distance: self.values[1],
            },
            2 => PairTarget::Ttc {
                seconds: self.values[2],
            },
            3 => PairTarget::Pet {
                seconds: self.values[3],
            },
            _ => PairTarget::Collision { zone: self.zone },
        }
    }

    /// A search is in flight.
    pub fn is_running(&self) -> bool {
        self.running.is_some()
    }

    /// The candidate being previewed.
    pub fn previewed(&self) -> Option<&Candidate> {
        self.hover.and_then(|i| self.candidates.get(i))
    }
}

/// Starts a search of the selected vehicle's variant against the chosen road user.
pub fn start(app: &mut StudioApp, ctx: &egui::Context) {
    let Some(st) = app.studio.as_ref() else {
        return;
    };
    let Some(other) = app.view.find.other else {
        return;
    };
    let opts = SearchOptions {
        target: app.view.find.target(),
        seconds: app.view.find.seconds,
        ..SearchOptions::default()
    };
    let search = match st.pair_search(other, opts) {
        Ok(s) => s,
        Err(e) => {
            app.view.find.error = Some(e.to_string());
            return;
        }
    };
    let f = &mut app.view.find;
    f.error = None;
    f.candidates.clear();
    f.hover = None;
    f.cancel_latency = None;
    f.problem = Some(search.problem().clone());
    f.progress = Some(search.progress());
    #[cfg(not(target_arch = "wasm32"))]
    {
        let (tx, rx) = std::sync::mpsc::channel();
        let cancel = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let stop = cancel.clone();
        let ctx = ctx.clone();
        let mut search = search;
        std::thread::spawn(move || {
            use std::sync::atomic::Ordering;
            while !search.is_done() && !stop.load(Ordering::Relaxed) {
                match search.step() {
                    Ok(added) => {
                        for c in added {
                            let _ = tx.send(Msg::Found(Box::new(c)));
                        }
                        let _ = tx.send(Msg::Progress(search.progress()));
                    }
                    Err(e) => {
                        let _ = tx.send(Msg::Failed(e.to_string()));
                        break;
                    }
                }
                ctx.request_repaint();
            }
            let _ = tx.send(Msg::Done(search.progress()));
            ctx.request_repaint();
        });
        f.running = Some(Running {
            started: Instant::now(),
            cancel,
            rx,
            cancelled: None,
        });
    }
    #[cfg(target_arch = "wasm32")]
    {
        let _ = ctx;
        f.running = Some(Running {
            started: Instant::now(),
            search,
            cancelled: None,
        });
    }
}

/// Asks the search to stop (natively it stops after its current step; the panel is free
/// at once).
pub fn cancel(app: &mut StudioApp) {
    if let Some(r) = app.view.find.running.as_mut() {
        #[cfg(not(target_arch = "wasm32"))]
        r.cancel.store(true, std::sync::atomic::Ordering::Relaxed);
        r.cancelled = Some(Instant::now());
    }
}

/// Takes in what the search did since the last frame (natively: the worker's messages; in
/// the browser: steps for about 8 ms of this frame).
pub fn poll(app: &mut StudioApp, ctx: &egui::Context) {
    let f = &mut app.view.find;
    let Some(r) = f.running.as_mut() else {
        return;
    };
    let (distinct, cap) = (
        SearchOptions::default().distinct,
        SearchOptions::default().candidates,
    );
    f.elapsed = r.started.elapsed().as_secs_f64();
    #[cfg(not(target_arch = "wasm32"))]
    let finished = {
        let mut finished = false;
        while let Ok(m) = r.rx.try_recv() {
            match m {
                Msg::Found(c) => rank_into(&mut f.candidates, *c, distinct, cap),
                Msg::Progress(p) => f.progress = Some(p),
                Msg::Failed(e) => f.error = Some(e),
                Msg::Done(p) => {
                    f.progress = Some(p);
                    finished = true;
                }
            }
        }
        finished
    };
    #[cfg(target_arch = "wasm32")]
    let finished = {
        let t0 = Instant::now();
        while r.cancelled.is_none() && !r.search.is_done() && t0.elapsed().as_secs_f64() < 0.008 {
            match r.search.step() {
                Ok(added) => added
                    .into_iter()
                    .for_each(|c| rank_into(&mut f.candidates, c, distinct, cap)),
                Err(e) => {
                    f.error = Some(e.to_string());
                    break;
                }
            }
        }
        f.progress = Some(r.search.progress());
        r.cancelled.is_some() || r.search.is_done() || f.error.is_some()
    };
    if finished {
        f.cancel_latency = r.cancelled.map(|t| t.elapsed().as_secs_f64());
        f.running = None;
    } else {
        ctx.request_repaint_after(std::time::Duration::from_millis(30));
    }
}

const KINDS: [&str; 4] = ["collision", "near miss", "TTC", "PET"];

/// The Find panel.
pub fn find_section(app: &mut StudioApp, ui: &mut egui::Ui) {
    ui.heading("Find");
    let Some(st) = app.studio.as_ref() else {
        return;
    };
    let Some(g) = st.generated.as_ref() else {
        ui.label("Select a vehicle, then pick another road user to hit, nearly miss, or reach a TTC or PET with.");
        return;
    };
    // The candidates belong to the vehicle they were searched for.
    let key = st
        .edit
        .as_ref()
        .map(|e| (e.recording_id, e.track_id, e.sliders.base.clone()));
    let stale = app.view.find.problem.as_ref().is_some_and(|p| {
        key.as_ref().is_none_or(|(r, t, b)| {
            *r != p.recording.meta.recording_id || *t != p.window.track_id || *b != p.base
        })
    });
    if stale && !app.view.find.is_running() {
        app.view.find.problem = None;
        app.view.find.candidates.clear();
        app.view.find.hover = None;
        app.view.find.other = None;
    }
    // The other road users, nearest to the variant first.
    let scene = st.scene.as_ref();
    let class_of = |id: u32| {
        scene
            .and_then(|s| s.recording.track(id))
            .map(|t| format!("{:?}", t.meta.class).to_lowercase())
            .unwrap_or_default()
    };
    let nearest: Vec<(u32, String)> = g
        .verdict
        .pairs
        .iter()
        .filter(|p| p.min_distance.value.is_finite())
        .take(12)
        .map(|p| {
            (
                p.other_track_id,
                format!(
                    "{} {} ({:.1} m)",
                    class_of(p.other_track_id),
                    p.other_track_id,
                    p.min_distance.value
                ),
            )
        })
        .collect();
    let running = app.view.find.is_running();
    let f = &mut app.view.find;
    ui.horizontal(|ui| {
        let name = ui.label("against");
        let shown = f.other.map_or("pick a road user".to_string(), |id| {
            nearest
                .iter()
                .find(|(i, _)| *i == id)
                .map_or(format!("{} {id}", class_of(id)), |(_, s)| s.clone())
        });
        egui::ComboBox::from_id_salt("find-other")
            .selected_text(shown)
            .show_ui(ui, |ui| {
                for (id, label) in &nearest {
                    ui.selectable_value(&mut f.other, Some(*id), label);
                }
            })
            .response
            .labelled_by(name.id);
        ui.toggle_value(&mut f.picking, "pick in scene")
            .on_hover_text("then click a road user in the scene");
    });
    ui.horizontal(|ui| {
        let name = ui.label("target");
        egui::ComboBox::from_id_salt("find-kind")
            .selected_text(KINDS[f.kind])
            .show_ui(ui, |ui| {
                for (i, k) in KINDS.iter().enumerate() {
                    ui.selectable_value(&mut f.kind, i, *k);
                }
            })
            .response
            .labelled_by(name.id);
        match f.kind {
            0 => {
                egui::ComboBox::from_id_salt("find-zone")
                    .selected_text(f.zone.map_or("any side".to_string(), |z| z.to_string()))
                    .show_ui(ui, |ui| {
                        ui.selectable_value(&mut f.zone, None, "any side");
                        for z in Zone::ALL {
                            ui.selectable_value(&mut f.zone, Some(z), z.to_string());
                        }
                    })
                    .response
                    .labelled_by(name.id);
            }
            k => {
                let (unit, range) = if k == 1 {
                    (" m", 0.1..=5.0)
                } else {
                    (" s", 0.1..=5.0)
                };
                ui.add(
                    egui::DragValue::new(&mut f.values[k])
                        .range(range)
                        .speed(0.02)
                        .suffix(unit)
                        .max_decimals(2),
                );
            }
        }
        ui.label("within");
        ui.add(
            egui::DragValue::new(&mut f.seconds)
                .range(1.0..=120.0)
                .suffix(" s")
                .max_decimals(0),
        );
    });
    let mut go = false;
    let mut stop = false;
    ui.horizontal(|ui| {
        if running {
            stop = ui.button("Cancel").clicked();
        } else {
            go = ui
                .add_enabled(f.other.is_some(), egui::Button::new("Find"))
                .on_disabled_hover_text("pick the road user to aim at first")
                .clicked();
        }
        if let Some(p) = &f.progress {
            ui.add(
                egui::ProgressBar::new(p.fraction as f32)
                    .desired_width(150.0)
                    .text(if p.done {
                        format!("done · {:.1} s", f.elapsed)
                    } else if !running {
                        format!("stopped · {:.1} s", f.elapsed)
                    } else {
                        format!("{} · {:.1} s", p.stage, f.elapsed)
                    }),
            );
        }
    });
    if let Some(p) = &f.progress {
        let mut line = format!(
            "{} codes, {} checks, {} found",
            p.codes, p.checks, p.candidates
        );
        if let Some(c) = f.cancel_latency {
            line.push_str(&format!(" · cancelled, stopped in {:.0} ms", c * 1e3));
        }
        ui.small(line);
    }
    if let Some(e) = &f.error {
        ui.colored_label(Color32::LIGHT_RED, e);
    }
    let mut load: Option<usize> = None;
    f.hover = None;
    for (i, c) in f.candidates.iter().enumerate() {
        let mut label = RichText::new(format!("{}. {}", i + 1, c.summary())).small();
        if !c.also_touches.is_empty() {
            // Listed after every clean candidate: it hits a third road user too.
            label = label.color(Color32::from_rgb(230, 170, 90));
        }
        let r = ui.selectable_label(false, label).on_hover_text(format!(
            "event at frame {} · found by {} after {:.2} s · {} · click to load it",
            c.event_frame, c.stage, c.found_after, c.verdict.feasibility
        ));
        if r.hovered() {
            f.hover = Some(i);
        }
        if r.clicked() {
            load = Some(i);
        }
    }
    if !running && f.candidates.is_empty() && f.progress.is_some_and(|p| p.done) {
        ui.small("nothing found within the budget: try a longer one, another target or road user");
    }
    if go {
        start(app, ui.ctx());
    } else if stop {
        cancel(app);
    }
    if let Some(i) = load {
        let (Some(p), Some(c)) = (
            app.view.find.problem.clone(),
            app.view.find.candidates.get(i).cloned(),
        ) else {
            return;
        };
        let r = app
            .studio
            .as_mut()
            .map_or(Ok(()), |s| s.load_candidate(&p, &c));
        if r.is_ok() {
            app.set_status(format!("loaded candidate {}: {}", i + 1, c.summary()));
        }
        app.result(r);
    }
}
