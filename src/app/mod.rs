//! PITA Studio's desktop and web app (feature `gui`): an egui view over [`Studio`]. The UI
//! holds only view state (pan, zoom, playback speed, panel inputs); everything it shows it
//! queries from the studio, and every change goes through the studio's methods.

pub mod find;
mod panels;
mod plots;
mod scene_view;
#[cfg(target_arch = "wasm32")]
pub mod web;

use egui::{Key, KeyboardShortcut, Modifiers};

use crate::editing::studio::{Scene, Session, Studio, StudioError};
use crate::export::Format;
use crate::files::Files;

/// Where the app starts.
#[derive(Debug, Clone)]
pub struct AppArgs {
    /// The rounD folder (the browser build: the bundled sample in memory).
    pub data: Files,
    /// The folder of model folders.
    pub models: Files,
    /// The lanelet maps per location (`--map-config` overrides applied).
    pub catalog: crate::map::MapCatalog,
    /// Model selected at start when there is no saved session.
    pub default_model: String,
    /// Restore the saved session (off in tests).
    pub restore: bool,
    /// Open this recording and select this vehicle at start (instead of the session's).
    pub select: Option<(u32, Option<u32>)>,
}

/// Results of work done off the UI thread (native) or in the browser's event loop.
pub(crate) enum Job {
    /// A recording loaded by [`StudioApp::open_recording`] (boxed: it is large).
    Scene(Box<Result<Scene, StudioError>>),
    /// Files the user opened could not be used.
    #[cfg_attr(not(target_arch = "wasm32"), allow(dead_code))]
    Failed(String),
    /// rounD files the user opened in the browser.
    #[cfg(target_arch = "wasm32")]
    WebData(web::WebData),
}

/// Playback, view and panel-input state (what the UI owns; the studio owns the rest).
pub struct View {
    pub playing: bool,
    pub speed: f32,
    pub play_clock: f64,
    pub(crate) scene: scene_view::SceneView,
    pub class_filter: Option<crate::dataset::Class>,
    pub min_frames: u32,
    pub moving_only: bool,
    pub search: String,
    pub interpolate_track: u32,
    pub interpolate_t: f64,
    pub seed: u64,
    pub export_formats: Vec<(Format, bool)>,
    pub export_dir: String,
    pub export_name: String,
    pub export_force: bool,
    pub overlay_all_models: bool,
    /// The control changed last (slider index; `usize::MAX` the time shift; 1000 + i
    /// attribute i) and when.
    pub last_change: Option<(usize, f64)>,
    /// The recording frame of the path point being dragged in the scene.
    pub path_drag: Option<u32>,
    /// An attribute control is being dragged this frame.
    pub intent_dragging: bool,
    /// The attribute controls' values while they are being moved (None: show the variant's).
    pub intent_values: [Option<f64>; 5],
    /// The attribute controls' ranges while they are being moved, as at the drag's start:
    /// each tick changes the variant, and a range computed from it (the shown value, the
    /// earliest arrival) would slide under the pointer.
    pub intent_ranges: [Option<(f64, f64)>; 5],
    /// The component sliders are unfolded.
    pub show_components: bool,
    /// The Find panel: the road user aimed at, the target, the search and its candidates.
    pub find: find::FindState,
}

/// The app.
pub struct StudioApp {
    pub studio: Option<Studio>,
    pub view: View,
    /// Last error or confirmation, shown in the status bar.
    pub status: String,
    pub status_is_error: bool,
    jobs_tx: std::sync::mpsc::Sender<Job>,
    jobs_rx: std::sync::mpsc::Receiver<Job>,
    /// Recordings being loaded.
    pending: usize,
    pub(crate) loading: Option<String>,
    /// Decode + check time of the last edit (ms).
    pub last_edit_ms: Option<(f64, f64, f64)>,
    /// Every model's reconstruction of the window for the overlay, as exported.
    pub(crate) overlays: Vec<crate::editing::studio::Overlay>,
    /// What the overlays belong to (recording, track, start frame, raw output): they
    /// depend on the selected window and the output form only, not on the sliders, so
    /// edits keep them.
    pub(crate) overlay_key: Option<(u32, u32, u32, bool)>,
    /// Whether the browser build has logged that it shows a recording.
    #[cfg_attr(not(target_arch = "wasm32"), allow(dead_code))]
    pub(crate) ready_logged: bool,
    /// rounD files opened in the browser (their large files are read when opened).
    #[cfg(target_arch = "wasm32")]
    pub(crate) web_data: Option<web::WebData>,
    /// For waking the UI from the browser's callbacks.
    #[cfg(target_arch = "wasm32")]
    pub(crate) egui_ctx: egui::Context,
}

pub(crate) const SESSION_KEY: &str = "pita-studio-session";
const REDO: KeyboardShortcut =
    KeyboardShortcut::new(Modifiers::COMMAND.plus(Modifiers::SHIFT), Key::Z);
const UNDO: KeyboardShortcut = KeyboardShortcut::new(Modifiers::COMMAND, Key::Z);

impl StudioApp {
    /// Opens the app on `args` (restoring the saved session when asked and present).
    pub fn new(cc: &eframe::CreationContext<'_>, args: AppArgs) -> StudioApp {
        let session: Option<Session> = if args.restore && args.select.is_none() {
            cc.storage.and_then(|s| eframe::get_value(s, SESSION_KEY))
        } else {
            None
        };
        #[allow(unused_mut)]
        let mut app = StudioApp::headless(args, session);
        app.apply_theme(&cc.egui_ctx);
        #[cfg(target_arch = "wasm32")]
        {
            app.egui_ctx = cc.egui_ctx.clone();
        }
        app
    }

    /// The app without a window (kittest builds it through [`StudioApp::new`]).
    pub fn headless(args: AppArgs, session: Option<Session>) -> StudioApp {
        let (jobs_tx, jobs_rx) = std::sync::mpsc::channel();
        let mut app = StudioApp {
            studio: None,
            view: View {
                playing: false,
                speed: 1.0,
                play_clock: 0.0,
                scene: scene_view::SceneView::default(),
                class_filter: None,
                min_frames: 0,
                moving_only: false,
                search: String::new(),
                interpolate_track: 0,
                interpolate_t: 0.5,
                seed: 1,
                export_formats: Format::ALL
                    .iter()
                    .map(|f| {
                        (
                            *f,
                            matches!(f, Format::Json | Format::CommonRoad | Format::OpenScenario),
                        )
                    })
                    .collect(),
                export_dir: "scenarios".into(),
                export_name: "scenario".into(),
                export_force: false,
                overlay_all_models: false,
                last_change: None,
                path_drag: None,
                intent_dragging: false,
                intent_values: [None; 5],
                intent_ranges: [None; 5],
                show_components: false,
                find: find::FindState::default(),
            },
            status: String::new(),
            status_is_error: false,
            jobs_tx,
            jobs_rx,
            pending: 0,
            loading: None,
            last_edit_ms: None,
            overlays: Vec::new(),
            overlay_key: None,
            ready_logged: false,
            #[cfg(target_arch = "wasm32")]
            web_data: None,
            #[cfg(target_arch = "wasm32")]
            egui_ctx: egui::Context::default(),
        };
        let data = session
            .as_ref()
            .and_then(|s| s.data_dir.clone())
            .filter(|d| args.restore && d.is_dir())
            .map_or(args.data.clone(), Files::dir);
        match Studio::new(data.clone(), args.models.clone()) {
            Ok(mut st) => {
                st.catalog = args.catalog.clone();
                let restored = session.as_ref().map(|s| st.restore(s));
                match restored {
                    Some(Ok(())) => app.status = "session restored".into(),
                    Some(Err(e)) => app.set_error(format!("restoring the session: {e}")),
                    None => {
                        if st.model_names.contains(&args.default_model) {
                            if let Err(e) = st.select_model(&args.default_model) {
                                app.set_error(format!("loading model {}: {e}", args.default_model));
                            }
                        }
                        let (rec, track) = args
                            .select
                            .unwrap_or((st.recordings.first().map_or(0, |r| r.recording_id), None));
                        if let Err(e) = st.open_recording(rec) {
                            app.set_error(format!("opening recording {rec:02}: {e}"));
                        } else if let Some(t) = track {
                            if let Err(e) = st.select_track(t) {
                                app.set_error(format!("selecting track {t}: {e}"));
                            }
                        }
                    }
                }
                app.studio = Some(st);
            }
            Err(e) => app.set_error(format!("{}: {e}", data.label())),
        }
        app.note_edit();
        app
    }

    fn apply_theme(&self, ctx: &egui::Context) {
        // A preference, not just visuals: eframe's web runner would otherwise follow the
        // browser's light/dark setting.
        ctx.set_theme(egui::Theme::Dark);
    }

    pub(crate) fn set_error(&mut self, msg: String) {
        self.status = msg;
        self.status_is_error = true;
    }

    pub(crate) fn set_status(&mut self, msg: String) {
        self.status = msg;
        self.status_is_error = false;
    }

    /// Records the result of a studio action: errors go to the status bar.
    pub(crate) fn result(&mut self, r: Result<(), StudioError>) {
        match r {
            Ok(()) => {
                if self.status_is_error {
                    self.status.clear();
                    self.status_is_error = false;
                }
            }
            Err(e) => self.set_error(e.to_string()),
        }
        self.note_edit();
    }

    fn note_edit(&mut self) {
        self.last_edit_ms = self
            .studio
            .as_ref()
            .and_then(|s| s.generated.as_ref())
            .map(|g| (g.decode_ms, g.project_ms, g.check_ms));
    }

    /// Opens recording `id` (off the UI thread where there are threads; in the browser,
    /// after reading its files when the user opened them).
    pub(crate) fn open_recording(&mut self, id: u32) {
        let Some(st) = self.studio.as_mut() else {
            return;
        };
        self.view.playing = false;
        #[cfg(not(target_arch = "wasm32"))]
        {
            let tx = self.jobs_tx.clone();
            let (files, cat) = (st.data.clone(), st.catalog.clone());
            std::thread::spawn(move || {
                let _ = tx.send(Job::Scene(Box::new(Scene::load(&files, id, &cat))));
            });
        }
        #[cfg(target_arch = "wasm32")]
        {
            let _ = st;
            let (tx, ctx) = (self.jobs_tx.clone(), self.egui_ctx.clone());
            if !web::load_recording(self, id, tx, ctx) {
                let r = self
                    .studio
                    .as_mut()
                    .map_or(Ok(()), |s| s.open_recording(id));
                self.view.scene.fit_next = true;
                self.result(r);
                return;
            }
        }
        self.pending += 1;
        self.loading = Some(format!("loading recording {id:02}…"));
    }

    /// Switches to another rounD folder (the model stays) and opens its first recording.
    pub(crate) fn set_data(&mut self, data: Files) {
        let Some(st) = self.studio.as_mut() else {
            return;
        };
        match st.set_data(data) {
            Ok(()) => {
                let first = st.recordings.first().map(|r| r.recording_id);
                let msg = format!("{}: {} recordings", st.data.label(), st.recordings.len());
                self.set_status(msg);
                if let Some(id) = first {
                    self.open_recording(id);
                }
            }
            Err(e) => self.set_error(e.to_string()),
        }
    }

    fn poll_jobs(&mut self) {
        while let Ok(job) = self.jobs_rx.try_recv() {
            match job {
                Job::Scene(r) => {
                    self.pending = self.pending.saturating_sub(1);
                    if self.pending == 0 {
                        self.loading = None;
                    }
                    match *r {
                        Ok(scene) => {
                            if let Some(st) = self.studio.as_mut() {
                                st.set_scene(scene);
                                self.view.scene.fit_next = true;
                            }
                            self.note_edit();
                        }
                        Err(e) => self.set_error(e.to_string()),
                    }
                }
                Job::Failed(e) => self.set_error(e),
                #[cfg(target_arch = "wasm32")]
                Job::WebData(d) => {
                    let files = d.files();
                    self.web_data = Some(d);
                    self.set_data(files);
                }
            }
        }
    }

    /// Waits for background work (tests, and the first frame of a headless run).
    pub fn finish_jobs(&mut self) {
        while self.pending > 0 {
            std::thread::sleep(std::time::Duration::from_millis(5));
            self.poll_jobs();
        }
    }

    /// Files or a folder dropped on the window: a rounD folder to open.
    fn dropped_files(&mut self, ui: &egui::Ui) {
        let dropped = ui.input(|i| i.raw.dropped_files.clone());
        if dropped.is_empty() {
            return;
        }
        #[cfg(not(target_arch = "wasm32"))]
        {
            let p = dropped[0].path();
            let dir = if p.is_dir() { Some(p) } else { p.parent() };
            if let Some(d) = dir {
                self.set_data(Files::dir(d));
            }
        }
        #[cfg(target_arch = "wasm32")]
        web::receive_dropped(dropped, self.jobs_tx.clone(), self.egui_ctx.clone());
    }

    fn shortcuts(&mut self, ui: &mut egui::Ui) {
        let typing = ui.ctx().egui_wants_keyboard_input();
        let (redo, undo, space, left, right) = ui.input_mut(|i| {
            let redo = i.consume_shortcut(&REDO);
            let undo = !redo && i.consume_shortcut(&UNDO);
            (
                redo,
                undo,
                !typing && i.key_pressed(Key::Space),
                !typing && i.key_pressed(Key::ArrowLeft),
                !typing && i.key_pressed(Key::ArrowRight),
            )
        });
        if redo {
            let r = self.studio.as_mut().map_or(Ok(()), Studio::redo);
            self.result(r);
        } else if undo {
            let r = self.studio.as_mut().map_or(Ok(()), Studio::undo);
            self.result(r);
        }
        if space {
            self.view.playing = !self.view.playing;
        }
        if let Some(st) = self.studio.as_mut() {
            let (f0, f1) = st.frame_range();
            if left {
                st.frame = st.frame.saturating_sub(1).max(f0);
            }
            if right {
                st.frame = (st.frame + 1).min(f1);
            }
        }
    }

    fn playback(&mut self, ui: &egui::Ui) {
        if !self.view.playing {
            return;
        }
        let Some(st) = self.studio.as_mut() else {
            return;
        };
        let dt = ui.input(|i| i.stable_dt).min(0.1) as f64;
        self.view.play_clock += dt * self.view.speed as f64 * st.frame_rate();
        let steps = self.view.play_clock.floor();
        self.view.play_clock -= steps;
        let (_, f1) = st.frame_range();
        st.frame = (st.frame + steps as u32).min(f1);
        if st.frame >= f1 {
            self.view.playing = false;
        }
        ui.ctx().request_repaint();
    }
}

impl eframe::App for StudioApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.poll_jobs();
        find::poll(self, ui.ctx());
        self.dropped_files(ui);
        if self.pending > 0 {
            ui.ctx()
                .request_repaint_after(std::time::Duration::from_millis(50));
        }
        #[cfg(target_arch = "wasm32")]
        web::log_ready(self);
        self.shortcuts(ui);
        self.playback(ui);
        panels::top_bar(self, ui);
        panels::status_bar(self, ui);
        panels::left_panel(self, ui);
        panels::right_panel(self, ui);
        panels::bottom_panel(self, ui);
        egui::CentralPanel::default().show(ui, |ui| scene_view::show(self, ui));
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        if let Some(st) = &self.studio {
            eframe::set_value(storage, SESSION_KEY, &st.session());
        }
    }
}

/// Runs the desktop app (blocks until the window closes).
#[cfg(not(target_arch = "wasm32"))]
pub fn run_native(args: AppArgs) -> eframe::Result {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("PITA Studio")
            .with_inner_size([1500.0, 920.0])
            .with_min_inner_size([1000.0, 640.0]),
        ..Default::default()
    };
    eframe::run_native(
        "pita-studio",
        options,
        Box::new(move |cc| Ok(Box::new(StudioApp::new(cc, args)))),
    )
}

/// Buttons that open another rounD folder: the browser's file and folder pickers (the
/// desktop app opens a folder dropped on its window, or `--data`).
pub(crate) fn open_data_buttons(app: &mut StudioApp, ui: &mut egui::Ui) {
    #[cfg(target_arch = "wasm32")]
    for (label, folder) in [("Open files…", false), ("Open folder…", true)] {
        if ui
            .button(label)
            .on_hover_text("rounD files: NN_recordingMeta.csv, NN_tracksMeta.csv, NN_tracks.csv (and NN_background.png); or drop them on the page")
            .clicked()
        {
            if let Err(e) = web::pick(folder, app.jobs_tx.clone(), ui.ctx().clone()) {
                app.set_error(format!("opening the file picker: {e}"));
            }
        }
    }
    #[cfg(not(target_arch = "wasm32"))]
    let _ = (app, ui);
}
