//! The editor's state, without a screen: which data folder, recording, vehicle and model;
//! the edit of the selected vehicle with undo and redo; the generated variant and its
//! verdict; playback position; export. The desktop and web app (`app`, feature `gui`)
//! draws this state and calls these methods; the tests drive it directly.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::check::{self, Actor, CheckOptions, EgoTrajectory, Verdict};
use crate::dataset::summary::RecordingSummary;
use crate::dataset::{round, Recording};
use crate::editing::edit::{self, Edit, Generated};
use crate::export::{self, Format};
use crate::files::Files;
use crate::map::{LaneletMap, MapCatalog};
use crate::model::infer::Model;
use crate::model::latent::Sliders;
use crate::render::DrivableMask;
use crate::scenario::Scenario;

/// Why a studio action failed (shown in the app's status line).
#[derive(Debug, thiserror::Error)]
pub enum StudioError {
    #[error(transparent)]
    Round(#[from] round::RoundError),
    #[error(transparent)]
    Map(#[from] crate::map::MapError),
    #[error(transparent)]
    Model(#[from] crate::model::io::ModelIoError),
    #[error(transparent)]
    Edit(#[from] edit::EditError),
    #[error(transparent)]
    Scenario(#[from] crate::scenario::ScenarioError),
    #[error(transparent)]
    Export(#[from] export::ExportError),
    #[error(transparent)]
    Window(#[from] crate::dataset::windows::WindowError),
    #[error("no recording open")]
    NoRecording,
    #[error("no track {0} in this recording")]
    NoTrack(u32),
    #[error("nothing to export: select a vehicle")]
    NothingToExport,
    #[error("select a vehicle (and a model with a latent PCA) first")]
    NoSelection,
    #[error(transparent)]
    Search(#[from] crate::search::SearchError),
}

/// One model's reconstruction of the selected window, for the all-models overlay.
#[derive(Debug, Clone, PartialEq)]
pub struct Overlay {
    /// The model's folder name.
    pub model: String,
    /// Scene positions per frame of the window.
    pub xy: Vec<crate::geometry::P2>,
    pub form: OverlayForm,
}

/// What an overlay's positions are: as the studio would export them, or why not.
#[derive(Debug, Clone, PartialEq)]
pub enum OverlayForm {
    /// The exact KBM rollout nearest to the decode (the studio's default output).
    Projected(crate::trajectory::projection::ProjectionReport),
    /// The raw decode, as the studio shows it with raw output on.
    Raw,
    /// The raw decode, because its projection failed (the error).
    NotProjected(String),
}

/// How much of a variant lies off the road: its centre off the drivable lanelets, lanes
/// that end at the map's edge continued straight on
/// ([`crate::attributes::Roundabout::frames_off_road`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OffRoad {
    /// Frames off the road.
    pub frames: usize,
    /// The farthest off (m) and its recording frame.
    pub worst: f64,
    pub worst_frame: u32,
    /// Frames off the road of the vehicle as recorded, over the window.
    pub recorded: usize,
}

/// A loaded recording with what drawing and checking it need.
#[derive(Debug)]
pub struct Scene {
    /// Shared (as what follows) with a pair search running beside the editor.
    pub recording: Arc<Recording>,
    pub map: LaneletMap,
    /// Every vehicle as a check actor (the edited one is excluded at check time).
    pub actors: Arc<Vec<Actor>>,
    pub drivable: Arc<DrivableMask>,
    /// The map's ring, gates and arms: what the attributes are measured on.
    pub road: Arc<crate::attributes::Roundabout>,
}

impl Scene {
    /// Reads recording `id` of a rounD folder and its location's map.
    pub fn load(files: &Files, id: u32, catalog: &MapCatalog) -> Result<Scene, StudioError> {
        let recording = round::read_recording_from(files, id)?;
        let map = catalog.load(recording.meta.location_id)?;
        let drivable = DrivableMask::standard(&map);
        let road = crate::attributes::Roundabout::new(&map);
        // Its distance from the road is made here, with the rest of the loading, not at
        // the first frame drawn or the first solve.
        road.road_distance();
        Ok(Scene {
            actors: Arc::new(check::others(&recording, None)),
            road: Arc::new(road),
            recording: Arc::new(recording),
            map,
            drivable: Arc::new(drivable),
        })
    }

    /// The pair search's problem for `edit` (a vehicle of this recording, as it is now)
    /// against road user `other`.
    pub fn search_problem(
        &self,
        edit: &Edit,
        model: Arc<Model>,
        model_name: &str,
        other: u32,
    ) -> crate::search::Problem {
        let start = model
            .latent
            .as_ref()
            .map_or_else(Vec::new, |space| edit.delta(space));
        crate::search::Problem {
            model,
            model_name: model_name.to_string(),
            recording: self.recording.clone(),
            actors: self.actors.clone(),
            drivable: self.drivable.clone(),
            road: self.road.clone(),
            window: edit.window.clone(),
            base: edit.sliders.base.clone(),
            slider_start: edit.sliders.start.clone(),
            start,
            other,
        }
    }
}

/// What undo and redo restore: the slider state and time shift of an edit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EditState {
    pub sliders: Sliders,
    pub time_shift: i64,
    pub method: edit::Method,
    pub seed: Option<u64>,
    /// The goal solver's move beyond the sliders (σ).
    #[serde(default)]
    pub extra: Vec<f64>,
    /// The goals the edit was solved for: attribute commands, pins, the last drag.
    #[serde(default)]
    pub goals: Vec<crate::goal::Goal>,
    /// Those goals were solved free to leave the road.
    #[serde(default)]
    pub may_leave_road: bool,
}

impl EditState {
    fn of(e: &Edit) -> EditState {
        EditState {
            sliders: e.sliders.clone(),
            time_shift: e.time_shift,
            method: e.method,
            seed: e.seed,
            extra: e.extra.clone(),
            goals: e.goals.clone(),
            may_leave_road: e.may_leave_road,
        }
    }

    fn apply(self, e: &mut Edit) {
        e.sliders = self.sliders;
        e.time_shift = self.time_shift;
        e.method = self.method;
        e.seed = self.seed;
        e.extra = self.extra;
        e.goals = self.goals;
        e.may_leave_road = self.may_leave_road;
    }
}

/// What persists across restarts (the app stores it with eframe's storage).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Session {
    /// The data folder, when it is one on disk (files opened in a browser do not persist).
    pub data_dir: Option<PathBuf>,
    pub recording: Option<u32>,
    pub track: Option<u32>,
    pub model: Option<String>,
    pub edit: Option<EditState>,
    pub frame: u32,
    pub export_dir: Option<PathBuf>,
    /// [`Studio::may_leave_road`].
    #[serde(default)]
    pub may_leave_road: bool,
}

/// The editor.
pub struct Studio {
    /// The rounD folder (on disk, or in memory in the browser).
    pub data: Files,
    /// The folder of model folders.
    pub models: Files,
    pub catalog: MapCatalog,
    pub recordings: Vec<RecordingSummary>,
    /// Model folders found in `models_dir` (with card.json), by name.
    pub model_names: Vec<String>,
    model: Option<(String, Arc<Model>)>,
    pub scene: Option<Scene>,
    pub track: Option<u32>,
    pub edit: Option<Edit>,
    pub generated: Option<Generated>,
    /// The check of the selected vehicle as recorded, for comparison.
    pub original: Option<Verdict>,
    pub check_options: CheckOptions,
    /// Projected (the default) or raw decoder output.
    pub output: crate::trajectory::projection::Output,
    /// Trial rollouts the projection may take while a control is being dragged: the
    /// variant shown is then the best iterate so far, an exact KBM rollout marked not
    /// converged, checked as it is; [`Studio::settle`] finishes the projection when the
    /// drag ends. None: every change converges.
    pub drag_budget: Option<usize>,
    /// Set by the view while the pointer drags a control (typed values and clicks are
    /// not drags: they converge at once).
    pub dragging: bool,
    /// The variant shown was projected on the drag budget.
    unsettled: bool,
    undo: Vec<EditState>,
    redo: Vec<EditState>,
    /// Playback position (absolute frame).
    pub frame: u32,
    /// The drag of a path point or an attribute control in progress: its linearisation,
    /// reused for every move.
    drag: Option<ControlDrag>,
    /// The goal solver's settings for intent edits.
    pub goal_settings: crate::goal::Settings,
    /// Intent edits may leave the road (the solver's road term off). By default they keep
    /// to it, and a command that only a drive over the verge meets is missed, the miss
    /// shown; allowed, it is met there, and the Check panel's road row says how far off it
    /// goes: the designer's choice between the two.
    pub may_leave_road: bool,
}

/// What is being dragged.
#[derive(Debug, Clone, Copy, PartialEq)]
enum DragKey {
    /// The variant's point at this recording frame.
    Point(u32),
    /// An attribute's control.
    Attribute(crate::attributes::Attribute),
}

/// A drag in progress: the solver's linearisation at the drag's start, for the goals it
/// was built for.
#[derive(Debug, Clone)]
struct ControlDrag {
    key: DragKey,
    linearization: crate::goal::Linearization,
    /// The decode at the drag's start: what the rest is kept to when it converges.
    reference: Vec<crate::geometry::P2>,
    /// Whether the linearisation's goals retime the variant ([`crate::goal::retiming`]):
    /// a drag that turns from across the path to along it (or back) is linearised again,
    /// so the moves show what the release converges to.
    retiming: bool,
    /// The undo history's depth when the drag began: a release whose solve is refused
    /// goes back to there.
    undo_depth: usize,
}

/// The goals of a drag of frame `frame` to `at`: the kept goals without earlier drags
/// within one second of it, then this drag.
fn drag_goals(
    kept: &[crate::goal::Goal],
    frame: u32,
    at: crate::geometry::P2,
) -> Vec<crate::goal::Goal> {
    use crate::goal::Goal;
    let mut goals: Vec<Goal> = kept
        .iter()
        .filter(|g| !matches!(g, Goal::Through { frame: f, .. } if f.abs_diff(frame) <= 25))
        .cloned()
        .collect();
    goals.push(Goal::Through { frame, at });
    goals
}

/// The drag budget of [`Studio::drag_budget`]: 12 trial rollouts bound a projection to
/// ~1.5 ms on the 2-core machine (`cargo bench --bench project`).
pub const DRAG_ROLLOUTS: usize = 12;

impl Studio {
    /// A studio on the rounD folder `data` with the model folders of `models` (nothing
    /// loaded yet).
    pub fn new(data: Files, models: Files) -> Result<Studio, StudioError> {
        let model_names = crate::model::catalog::names(&models);
        Ok(Studio {
            recordings: RecordingSummary::scan(&data)?,
            data,
            models,
            catalog: MapCatalog::default(),
            model_names,
            model: None,
            scene: None,
            track: None,
            edit: None,
            generated: None,
            original: None,
            check_options: CheckOptions::default(),
            output: Default::default(),
            drag_budget: Some(DRAG_ROLLOUTS),
            dragging: false,
            unsettled: false,
            undo: Vec::new(),
            redo: Vec::new(),
            frame: 0,
            drag: None,
            goal_settings: crate::goal::Settings::default(),
            may_leave_road: false,
        })
    }

    /// The loaded model's name and the model.
    pub fn model(&self) -> Option<(&str, &Model)> {
        self.model.as_ref().map(|(n, m)| (n.as_str(), &**m))
    }

    /// Loads model `name` from the models folder; the selected vehicle is re-encoded.
    pub fn select_model(&mut self, name: &str) -> Result<(), StudioError> {
        let m = Model::load_from(&self.models.sub(name))?;
        self.set_model(name, m)
    }

    /// Uses an already loaded model (e.g. loaded off the UI thread).
    pub fn set_model(&mut self, name: &str, m: Model) -> Result<(), StudioError> {
        self.model = Some((name.to_string(), Arc::new(m)));
        if let Some(t) = self.track {
            self.select_track(t)?;
        }
        Ok(())
    }

    /// Switches to another rounD folder: its recordings are listed, nothing is open; the
    /// model stays loaded.
    pub fn set_data(&mut self, data: Files) -> Result<(), StudioError> {
        self.recordings = RecordingSummary::scan(&data)?;
        self.data = data;
        self.scene = None;
        self.clear_selection();
        self.frame = 0;
        Ok(())
    }

    /// No vehicle selected, no edit, no history.
    fn clear_selection(&mut self) {
        self.track = None;
        self.edit = None;
        self.generated = None;
        self.original = None;
        self.undo.clear();
        self.redo.clear();
    }

    /// Shows a loaded recording (loaded with [`Scene::load`], possibly on another thread).
    pub fn set_scene(&mut self, scene: Scene) {
        self.frame = scene
            .recording
            .tracks
            .iter()
            .map(|t| t.meta.initial_frame)
            .min()
            .unwrap_or(0);
        // Every verdict from now on says where it leaves this map's road.
        self.check_options.road = Some(scene.road.road_distance().clone());
        self.scene = Some(scene);
        self.clear_selection();
    }

    /// Loads and shows recording `id` on this thread.
    pub fn open_recording(&mut self, id: u32) -> Result<(), StudioError> {
        let scene = Scene::load(&self.data, id, &self.catalog)?;
        self.set_scene(scene);
        Ok(())
    }

    /// Selects a vehicle: its recorded check, and (with a model) its encoded window, the
    /// sliders at its coordinates and the decoded variant. Undo history starts afresh.
    pub fn select_track(&mut self, id: u32) -> Result<(), StudioError> {
        let scene = self.scene.as_ref().ok_or(StudioError::NoRecording)?;
        let track = scene.recording.track(id).ok_or(StudioError::NoTrack(id))?;
        self.track = Some(id);
        self.original = check::check(
            &EgoTrajectory::from_track(track),
            &scene.actors,
            &self.check_options,
        )
        .ok();
        self.edit = None;
        self.generated = None;
        self.undo.clear();
        self.redo.clear();
        self.drag = None;
        if let Some((name, m)) = &self.model {
            let e = Edit::new(
                m,
                name,
                &scene.recording,
                id,
                None,
                crate::model::latent::DEFAULT_SLIDERS,
            )?;
            self.frame = e.window.start_frame;
            self.edit = Some(e);
            self.regenerate()?;
        }
        Ok(())
    }

    /// Decodes and checks the current edit (the projection converged).
    pub fn regenerate(&mut self) -> Result<(), StudioError> {
        self.generate_with(self.output, false)
    }

    /// Finishes what a drag left: converges the solve of a path or attribute drag, or a
    /// projection left on its budget (call when no control is being dragged); true when it
    /// regenerated.
    pub fn settle(&mut self) -> Result<bool, StudioError> {
        if self.drag.is_some() {
            self.release_drag()?;
            return Ok(true);
        }
        if !self.unsettled {
            return Ok(false);
        }
        self.regenerate()?;
        Ok(true)
    }

    /// Whether the variant shown still waits for [`Studio::settle`].
    pub fn is_unsettled(&self) -> bool {
        self.unsettled
    }

    /// Generates with `output`; `bounded`: its projection is on the drag budget (then
    /// [`Studio::settle`] finishes it).
    fn generate_with(
        &mut self,
        output: crate::trajectory::projection::Output,
        bounded: bool,
    ) -> Result<(), StudioError> {
        use crate::trajectory::projection::Output;
        self.unsettled = bounded;
        let (Some(e), Some((name, m)), Some(scene)) = (&self.edit, &self.model, &self.scene) else {
            return Ok(());
        };
        let space = edit::space(m, name)?;
        let run = |o: &Output| {
            e.generate(
                m,
                space,
                &scene.recording,
                &scene.actors,
                &self.check_options,
                o,
            )
        };
        let result = match (run(&output), output) {
            // A decode the projection does not converge on in its iterations: the best
            // rollout it reached (an exact KBM trajectory, checked as it is, its report
            // saying it did not converge) rather than no variant at all.
            (
                Err(edit::EditError::Place(crate::trajectory::PlaceError::Projection { .. })),
                Output::Projected(s),
            ) if s.rollout_budget.is_none() => run(&Output::Projected(
                crate::trajectory::projection::ProjectionSettings {
                    rollout_budget: Some(usize::MAX),
                    ..s
                },
            )),
            (r, _) => r,
        };
        match result {
            Ok(mut g) => {
                if !e.goals.is_empty() {
                    e.measure_goals(m, &scene.road, &mut g);
                }
                self.generated = Some(g);
                Ok(())
            }
            Err(err) => {
                self.generated = None;
                Err(err.into())
            }
        }
    }

    /// Switches between the projected and the raw decoder output, and regenerates.
    pub fn set_raw(&mut self, raw: bool) -> Result<(), StudioError> {
        self.output = if raw {
            crate::trajectory::projection::Output::Raw
        } else {
            crate::trajectory::projection::Output::default()
        };
        self.regenerate()
    }

    /// Changes the edit through `f` and regenerates. `coalesce` merges the change into the
    /// previous undo step (the frames of one slider drag are one step).
    pub fn change(&mut self, coalesce: bool, f: impl FnOnce(&mut Edit)) -> Result<(), StudioError> {
        let Some(e) = self.edit.as_mut() else {
            return Ok(());
        };
        let before = EditState::of(e);
        f(e);
        if EditState::of(e) == before {
            return Ok(());
        }
        if !coalesce || self.undo.is_empty() {
            self.undo.push(before);
        }
        self.redo.clear();
        match (self.dragging, self.output, self.drag_budget) {
            // A drag in progress: a bounded projection, finished by `settle`.
            (true, crate::trajectory::projection::Output::Projected(s), Some(n)) => self
                .generate_with(
                    crate::trajectory::projection::Output::Projected(
                        crate::trajectory::projection::ProjectionSettings {
                            rollout_budget: Some(n),
                            ..s
                        },
                    ),
                    true,
                ),
            _ => self.regenerate(),
        }
    }

    /// The attributes of the variant shown, measured on what is written (its projected
    /// positions).
    pub fn attributes(&self) -> Option<crate::attributes::Values> {
        let (g, scene) = (self.generated.as_ref()?, self.scene.as_ref()?);
        Some(crate::attributes::measure(&scene.road, &g.ego.xy))
    }

    /// Where the variant shown leaves the road, measured on what is written (its verdict's
    /// [`check::RoadReport`]), beside the recorded vehicle's frames off over the window.
    pub fn off_road(&self) -> Option<OffRoad> {
        let (g, scene, e) = (
            self.generated.as_ref()?,
            self.scene.as_ref()?,
            self.edit.as_ref()?,
        );
        let r = g.verdict.road?;
        Some(OffRoad {
            frames: r.frames_off,
            worst: r.worst.value,
            worst_frame: r.worst.frame,
            recorded: scene.road.frames_off_road(&e.window.scene_xy()),
        })
    }

    /// The attributes of the selected vehicle as recorded (the controls' start values).
    pub fn recorded_attributes(&self) -> Option<crate::attributes::Values> {
        let (e, scene) = (self.edit.as_ref()?, self.scene.as_ref()?);
        Some(crate::attributes::measure(
            &scene.road,
            &e.window.scene_xy(),
        ))
    }

    /// The earliest arrival (s) the variant can be asked for within its class's hard
    /// limits ([`crate::goal::earliest_arrival`]): the arrival control starts there. Measured
    /// on the variant's decode placed in the scene, the path the solver refuses an earlier
    /// command on, so the control offers nothing the solve then refuses.
    pub fn earliest_arrival(&self) -> Option<f64> {
        let (g, scene, e) = (
            self.generated.as_ref()?,
            self.scene.as_ref()?,
            self.edit.as_ref()?,
        );
        let profile = self.check_options.limits.profile(e.window.class)?;
        let decode: Vec<crate::geometry::P2> = g
            .reconstruction
            .xy
            .iter()
            .map(|p| e.window.pose.denormalize(*p))
            .collect();
        crate::goal::earliest_arrival(&scene.road, &decode, profile).map(|(t, _)| t)
    }

    /// The goal solver's settings, measuring on what this studio writes (projected or
    /// raw).
    fn solver_settings(&self) -> crate::goal::Settings {
        crate::goal::Settings {
            written: self.output,
            ..self.road_kept()
        }
    }

    /// [`Studio::goal_settings`], the road term off where [`Studio::may_leave_road`].
    fn road_kept(&self) -> crate::goal::Settings {
        crate::goal::Settings {
            road_tolerance: if self.may_leave_road {
                0.0
            } else {
                self.goal_settings.road_tolerance
            },
            ..self.goal_settings
        }
    }

    /// The goals kept across edits (attribute commands, pins, an exit, earlier drags).
    pub fn goals(&self) -> &[crate::goal::Goal] {
        self.edit.as_ref().map_or(&[], |e| e.goals.as_slice())
    }

    /// Solves the edit for `goals` (replacing its kept goals) and regenerates; one undo
    /// step unless `coalesce` (the ticks of one control drag are one step).
    pub fn solve_goals(
        &mut self,
        goals: Vec<crate::goal::Goal>,
        coalesce: bool,
    ) -> Result<Option<crate::goal::Solution>, StudioError> {
        let (Some((name, m)), Some(scene)) = (&self.model, &self.scene) else {
            return Ok(None);
        };
        let Some(space) = m.latent.clone() else {
            return Err(edit::EditError::NoLatentSpace(name.clone()).into());
        };
        let Some(mut e) = self.edit.clone() else {
            return Ok(None);
        };
        let sol = e.solve(
            m,
            &space,
            &scene.road,
            &self.check_options.limits,
            &goals,
            self.solver_settings(),
        )?;
        self.drag = None;
        self.change(coalesce, move |x| *x = e)?;
        Ok(Some(sol))
    }

    /// Commands attribute `a` at `value` (its unit), keeping the other commands and pins.
    /// While [`Studio::dragging`] (its control is being dragged) each call takes one step
    /// of the solver linearised at the drag's start and projects on the drag budget; the
    /// solve converges in [`Studio::settle`]. Otherwise it converges at once. One undo
    /// step unless `coalesce`.
    pub fn set_attribute(
        &mut self,
        a: crate::attributes::Attribute,
        value: f64,
        coalesce: bool,
    ) -> Result<Option<crate::goal::Solution>, StudioError> {
        use crate::goal::Goal;
        let mut goals: Vec<Goal> = self
            .goals()
            .iter()
            .filter(|g| !matches!(g, Goal::Attribute { attribute, .. } if *attribute == a))
            .filter(|g| !matches!(g, Goal::Through { .. }))
            .cloned()
            .collect();
        goals.push(Goal::Attribute {
            attribute: a,
            value,
        });
        if self.dragging {
            self.drag_step(DragKey::Attribute(a), goals)?;
            return Ok(None);
        }
        self.solve_goals(goals, coalesce)
    }

    /// Asks for exit arm `arm` (None: no exit command).
    pub fn set_exit(
        &mut self,
        arm: Option<String>,
    ) -> Result<Option<crate::goal::Solution>, StudioError> {
        use crate::goal::Goal;
        let mut goals: Vec<Goal> = self
            .goals()
            .iter()
            .filter(|g| !matches!(g, Goal::Exit { .. } | Goal::Through { .. }))
            .cloned()
            .collect();
        goals.extend(arm.map(|arm| Goal::Exit { arm }));
        self.solve_goals(goals, false)
    }

    /// Drops the command of attribute `a` (the variant stays where it is).
    pub fn clear_attribute(&mut self, a: crate::attributes::Attribute) -> Result<(), StudioError> {
        use crate::goal::Goal;
        self.change(false, |e| {
            e.goals
                .retain(|g| !matches!(g, Goal::Attribute { attribute, .. } if *attribute == a))
        })
    }

    /// Pins the variant's written position at recording frame `frame`: later drags and
    /// commands keep it.
    pub fn pin(&mut self, frame: u32) -> Result<(), StudioError> {
        let Some(g) = self.generated.as_ref() else {
            return Ok(());
        };
        let j = frame as i64 - g.ego.first_frame as i64;
        let Some(at) = usize::try_from(j)
            .ok()
            .and_then(|j| g.ego.xy.get(j))
            .copied()
        else {
            return Ok(());
        };
        self.change(false, |e| {
            e.goals
                .retain(|x| !matches!(x, crate::goal::Goal::Pin { frame: f, .. } if *f == frame));
            e.goals.push(crate::goal::Goal::Pin { frame, at });
        })
    }

    /// Removes the pin at `frame`.
    pub fn unpin(&mut self, frame: u32) -> Result<(), StudioError> {
        self.change(false, |e| {
            e.goals
                .retain(|x| !matches!(x, crate::goal::Goal::Pin { frame: f, .. } if *f == frame))
        })
    }

    /// Drags the variant's point at recording frame `frame` to `at` (scene frame): while
    /// the drag lasts, each call takes one step of the solver linearised at the drag's
    /// start and projects on the drag budget; [`Studio::release_drag`] (or
    /// [`Studio::settle`]) converges it. The whole drag is one undo step.
    pub fn drag_point(&mut self, frame: u32, at: crate::geometry::P2) -> Result<(), StudioError> {
        let goals = drag_goals(self.goals(), frame, at);
        self.drag_step(DragKey::Point(frame), goals)
    }

    /// One linearised step of a drag towards `goals`: the linearisation is built at the
    /// drag's first step (the first change pushes the undo step, later ones coalesce).
    fn drag_step(
        &mut self,
        key: DragKey,
        goals: Vec<crate::goal::Goal>,
    ) -> Result<(), StudioError> {
        use crate::goal::Linearization;
        let (Some((name, m)), Some(scene), Some(e)) = (&self.model, &self.scene, &self.edit) else {
            return Ok(());
        };
        let Some(space) = m.latent.as_ref() else {
            return Err(edit::EditError::NoLatentSpace(name.clone()).into());
        };
        let fresh = self.drag.as_ref().is_none_or(|d| d.key != key);
        let ctx = e.goal_context(m, space, &scene.road, &self.check_options.limits);
        // The drag's start (its coordinates and decode), kept across a new linearisation.
        let start = match &self.drag {
            Some(d) if !fresh => {
                let turned =
                    d.retiming != crate::goal::retiming(&d.reference, ctx.first_frame, &goals);
                turned.then(|| (d.linearization.delta().to_vec(), d.reference.clone()))
            }
            _ => {
                let delta = e.delta(space);
                let reference = ctx
                    .decode(std::slice::from_ref(&delta))
                    .map_err(edit::EditError::from)?
                    .remove(0);
                Some((delta, reference))
            }
        };
        if let Some((delta, reference)) = start {
            let linearization =
                Linearization::new(&ctx, &goals, &delta, &reference, self.road_kept())
                    .map_err(edit::EditError::from)?;
            let undo_depth = match &self.drag {
                Some(d) if !fresh => d.undo_depth,
                _ => self.undo.len(),
            };
            self.drag = Some(ControlDrag {
                key,
                linearization,
                retiming: crate::goal::retiming(&reference, ctx.first_frame, &goals),
                reference,
                undo_depth,
            });
        }
        let d = self.drag.as_ref().map(|d| d.linearization.step(&goals));
        let Some(d) = d else { return Ok(()) };
        let was = self.dragging;
        self.dragging = true;
        let may_leave_road = self.may_leave_road;
        let r = self.change(!fresh, |e| {
            e.set_delta(&d);
            e.goals = goals;
            e.may_leave_road = may_leave_road;
        });
        self.dragging = was;
        r
    }

    /// Ends a drag (of a path point or an attribute control): the solve converges from
    /// where the drag left the variant, keeping what the variant had at the drag's start.
    /// A solve that fails (a command refused as out of reach) takes the whole drag back:
    /// the variant is the one before it, not the drag's last linearised step.
    pub fn release_drag(&mut self) -> Result<Option<crate::goal::Solution>, StudioError> {
        let Some(drag) = self.drag.take() else {
            return Ok(None);
        };
        let (Some((name, m)), Some(scene), Some(e)) = (&self.model, &self.scene, &self.edit) else {
            return Ok(None);
        };
        let Some(space) = m.latent.as_ref() else {
            return Err(edit::EditError::NoLatentSpace(name.clone()).into());
        };
        let goals = e.goals.clone();
        let mut e2 = e.clone();
        let ctx = e2.goal_context(m, space, &scene.road, &self.check_options.limits);
        let now = e2.delta(space);
        let sol =
            match crate::goal::solve(&ctx, &goals, &now, &drag.reference, self.solver_settings()) {
                Ok(sol) => sol,
                Err(err) => {
                    if self.undo.len() > drag.undo_depth {
                        self.undo.truncate(drag.undo_depth + 1);
                        if let (Some(s), Some(e)) = (self.undo.pop(), self.edit.as_mut()) {
                            s.apply(e);
                        }
                        self.regenerate()?;
                    }
                    return Err(edit::EditError::from(err).into());
                }
            };
        e2.set_delta(&sol.delta);
        self.change(true, move |x| *x = e2)?;
        Ok(Some(sol))
    }

    /// Whether a drag of a path point or an attribute control waits for its release.
    pub fn is_dragging_path(&self) -> bool {
        self.drag.is_some()
    }

    /// Sets slider `i` (0-based) to `value` σ.
    pub fn set_slider(&mut self, i: usize, value: f64, coalesce: bool) -> Result<(), StudioError> {
        self.change(coalesce, |e| {
            let _ = e.sliders.set(i, value);
        })
    }

    /// Sets the time shift (frames).
    pub fn set_time_shift(&mut self, frames: i64, coalesce: bool) -> Result<(), StudioError> {
        self.change(coalesce, |e| e.time_shift = frames)
    }

    /// Sliders back to the encoded vehicle, no time shift.
    pub fn reset(&mut self) -> Result<(), StudioError> {
        let Some(space) = self.space() else {
            return Ok(());
        };
        self.change(false, |e| {
            e.sliders = Sliders::new(&space, e.encoded.clone(), e.sliders.values.len());
            e.time_shift = 0;
            e.method = edit::Method::Encoded;
            e.seed = None;
            e.clear_intent();
        })
    }

    /// Sliders from a draw of the model's fitted Gaussian.
    pub fn randomize(&mut self, seed: u64) -> Result<(), StudioError> {
        let Some(space) = self.space() else {
            return Ok(());
        };
        self.change(false, |e| e.sample(&space, seed))
    }

    /// Sliders from the code a fraction `t` of the way to track `other`'s.
    pub fn interpolate_to(&mut self, other: u32, t: f64) -> Result<(), StudioError> {
        let (Some((_, m)), Some(scene)) = (&self.model, &self.scene) else {
            return Ok(());
        };
        let w =
            crate::dataset::windows::select_window(&scene.recording, other, None, m.config().t)?;
        let z = m.encode(&w).map_err(edit::EditError::from)?;
        let Some(space) = self.space() else {
            return Ok(());
        };
        self.change(false, |e| e.interpolate(&space, &z, t))
    }

    fn space(&self) -> Option<crate::model::latent::LatentSpace> {
        self.model.as_ref().and_then(|(_, m)| m.latent.clone())
    }

    /// Whether undo / redo have something to do.
    /// A pair search from the variant shown against road user `other`, judged as the
    /// studio judges (its output and check options), so that a loaded candidate shows the
    /// verdict it was listed with.
    pub fn pair_search(
        &self,
        other: u32,
        mut opts: crate::search::SearchOptions,
    ) -> Result<crate::search::PairSearch, StudioError> {
        let (Some((name, m)), Some(scene), Some(e)) = (&self.model, &self.scene, &self.edit) else {
            return Err(StudioError::NoSelection);
        };
        opts.output = self.output;
        opts.check = self.check_options.clone();
        let problem = scene.search_problem(e, m.clone(), name, other);
        Ok(crate::search::PairSearch::new(problem, opts)?)
    }

    /// Loads a pair search's candidate into the edit, as one undo step (the sliders take
    /// its values, the solver's move the rest; goals are dropped). Refused unless the
    /// candidate belongs to the vehicle and code being edited.
    pub fn load_candidate(
        &mut self,
        problem: &crate::search::Problem,
        c: &crate::search::Candidate,
    ) -> Result<(), StudioError> {
        match &self.edit {
            Some(e)
                if e.track_id == problem.window.track_id
                    && e.recording_id == problem.recording.meta.recording_id
                    && e.sliders.base == problem.base
                    && e.sliders.start == problem.slider_start => {}
            _ => return Err(StudioError::NoSelection),
        }
        self.change(false, |e| {
            e.sliders.values.clone_from(&c.slider_values);
            e.extra.clone_from(&c.extra);
            e.time_shift = c.time_shift;
            e.goals.clear();
            e.may_leave_road = false;
        })
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }
    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    /// Restores the edit before the last change.
    pub fn undo(&mut self) -> Result<(), StudioError> {
        self.step_history(true)
    }

    /// Re-applies the last undone change.
    pub fn redo(&mut self) -> Result<(), StudioError> {
        self.step_history(false)
    }

    fn step_history(&mut self, back: bool) -> Result<(), StudioError> {
        self.drag = None;
        let Some(e) = self.edit.as_mut() else {
            return Ok(());
        };
        let (from, to) = if back {
            (&mut self.undo, &mut self.redo)
        } else {
            (&mut self.redo, &mut self.undo)
        };
        let Some(s) = from.pop() else { return Ok(()) };
        to.push(EditState::of(e));
        s.apply(e);
        self.regenerate()
    }

    /// The scenario of the current variant.
    pub fn scenario(&self) -> Option<Scenario> {
        let (e, g, (name, m), scene) = (
            self.edit.as_ref()?,
            self.generated.as_ref()?,
            self.model.as_ref()?,
            self.scene.as_ref()?,
        );
        let space = m.latent.as_ref()?;
        Some(e.scenario(m, name, space, &scene.recording, g))
    }

    /// Writes the current variant in `formats` into `dir` as `<name>.<ext>` (rounD: the
    /// folder `<name>_round`); refuses existing files unless `force`. Returns the paths.
    pub fn export(
        &self,
        formats: &[Format],
        dir: &Path,
        name: &str,
        force: bool,
    ) -> Result<Vec<PathBuf>, StudioError> {
        let (s, scene) = self.exportable()?;
        let plan = export::Plan::named(formats, dir, name);
        Ok(plan.write(
            &s,
            &scene.recording,
            &self.catalog,
            s.recording.recording_id,
            force,
        )?)
    }

    /// The current variant in `formats` as named files in memory (the browser downloads
    /// them): the same names and bytes [`Studio::export`] writes.
    pub fn export_files(
        &self,
        formats: &[Format],
        name: &str,
    ) -> Result<Vec<(String, Vec<u8>)>, StudioError> {
        let (s, scene) = self.exportable()?;
        let xml = self.catalog.xml(s.recording.location_id)?;
        let ctx = export::Context {
            recording: &scene.recording,
            map_xml: &xml,
            force: true,
        };
        let mut out: Vec<(String, Vec<u8>)> = Vec::new();
        for f in formats {
            for file in export::to_files(*f, &s, &ctx, name)? {
                // OpenSCENARIO brings its .xodr; asked for alone as well, it comes once.
                if !out.iter().any(|(n, _)| *n == file.0) {
                    out.push(file);
                }
            }
        }
        Ok(out)
    }

    fn exportable(&self) -> Result<(Scenario, &Scene), StudioError> {
        let s = self.scenario().ok_or(StudioError::NothingToExport)?;
        let scene = self.scene.as_ref().expect("a scenario has a scene");
        Ok((s, scene))
    }

    /// The selected window's reconstruction by every model in the models folder, in the
    /// scene (the paper's Fig. 1), in the form the studio exports: each projected onto the
    /// KBM (converged) like the variant, or raw when the studio shows raw output. A model
    /// whose decode cannot be projected is shown raw and says so. Models that do not load
    /// or decode are left out. Loads every model: the app calls it once per window.
    pub fn overlays(&self) -> Vec<Overlay> {
        let Some(e) = self.edit.as_ref() else {
            return Vec::new();
        };
        let settings = match &self.output {
            crate::trajectory::projection::Output::Raw => None,
            crate::trajectory::projection::Output::Projected(s) => {
                Some(crate::trajectory::projection::ProjectionSettings {
                    rollout_budget: None,
                    ..*s
                })
            }
        };
        let mut out = Vec::new();
        for name in &self.model_names {
            let Ok(m) = Model::load_from(&self.models.sub(name)) else {
                continue;
            };
            let Ok(r) = m.reconstruct(&[&e.window], 1) else {
                continue;
            };
            let raw: Vec<crate::geometry::P2> = r[0]
                .xy
                .iter()
                .map(|p| e.window.pose.denormalize(*p))
                .collect();
            let form = match settings {
                None => OverlayForm::Raw,
                Some(s) => {
                    match crate::trajectory::projection::project(&raw, e.window.start_frame, &s) {
                        Ok(p) => {
                            out.push(Overlay {
                                model: name.clone(),
                                xy: p.states.iter().map(|s| [s.x, s.y]).collect(),
                                form: OverlayForm::Projected(p.report),
                            });
                            continue;
                        }
                        Err(err) => OverlayForm::NotProjected(err.to_string()),
                    }
                }
            };
            out.push(Overlay {
                model: name.clone(),
                xy: raw,
                form,
            });
        }
        out
    }

    /// Frames per second of the open recording (rounD's 25 when none is open; the reader
    /// refuses any other rate).
    pub fn frame_rate(&self) -> f64 {
        self.scene
            .as_ref()
            .map_or(crate::dataset::round::FRAME_RATE, |s| {
                s.recording.meta.frame_rate
            })
    }

    /// Frames the open recording spans.
    pub fn frame_range(&self) -> (u32, u32) {
        self.scene
            .as_ref()
            .map_or((0, 0), |s| (0, s.recording.num_frames().saturating_sub(1)))
    }

    /// The first contact frame of the variant, if it collides.
    pub fn first_collision(&self) -> Option<u32> {
        self.generated
            .as_ref()?
            .verdict
            .contacts
            .iter()
            .map(|c| c.first_frame)
            .min()
    }

    /// What to persist.
    pub fn session(&self) -> Session {
        Session {
            data_dir: self.data.as_dir().map(Path::to_path_buf),
            recording: self.scene.as_ref().map(|s| s.recording.meta.recording_id),
            track: self.track,
            model: self.model.as_ref().map(|(n, _)| n.clone()),
            edit: self.edit.as_ref().map(EditState::of),
            frame: self.frame,
            export_dir: None,
            may_leave_road: self.may_leave_road,
        }
    }

    /// Restores a persisted session's selection and edit (recording, model, vehicle,
    /// sliders); parts that no longer exist are skipped.
    pub fn restore(&mut self, s: &Session) -> Result<(), StudioError> {
        self.may_leave_road = s.may_leave_road;
        if let Some(m) = &s.model {
            if self.model_names.contains(m) {
                self.select_model(m)?;
            }
        }
        if let Some(r) = s.recording {
            if self.recordings.iter().any(|i| i.recording_id == r) {
                self.open_recording(r)?;
                if let Some(t) = s.track {
                    if self
                        .scene
                        .as_ref()
                        .is_some_and(|sc| sc.recording.track(t).is_some())
                    {
                        self.select_track(t)?;
                        if let (Some(st), Some(e)) = (s.edit.clone(), self.edit.as_mut()) {
                            if st.sliders.base.len() == e.sliders.base.len() {
                                st.apply(e);
                                self.regenerate()?;
                            }
                        }
                    }
                }
                self.frame = s.frame;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn studio() -> Studio {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut s = Studio::new(
            Files::dir(root.join("assets/sample")),
            Files::dir(root.join("models")),
        )
        .unwrap();
        s.select_model("pita-phy").unwrap();
        s.open_recording(0).unwrap();
        s
    }

    #[test]
    fn overlays_are_what_each_model_would_export() {
        // Projected like the variant by default: the selected model's overlay of the
        // unedited window is the variant itself; raw output shows raw decodes.
        let mut s = studio();
        s.select_track(14).unwrap();
        let ov = s.overlays();
        assert!(
            ov.len() >= 4,
            "{:?}",
            ov.iter().map(|o| &o.model).collect::<Vec<_>>()
        );
        let own = ov
            .iter()
            .find(|o| o.model == "pita-phy")
            .expect("pita-phy overlay");
        assert!(
            matches!(own.form, OverlayForm::Projected(_)),
            "{:?}",
            own.form
        );
        let g = s.generated.as_ref().unwrap();
        assert_eq!(own.xy.len(), g.ego.xy.len());
        let far = own
            .xy
            .iter()
            .zip(&g.ego.xy)
            .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
            .fold(0.0, f64::max);
        assert!(far < 1e-9, "overlay is {far} m from the variant");
        let raw_variant = g
            .ego
            .raw_xy
            .clone()
            .expect("a projected variant keeps its decode");
        s.set_raw(true).unwrap();
        let ov = s.overlays();
        let own = ov.iter().find(|o| o.model == "pita-phy").unwrap();
        assert_eq!(own.form, OverlayForm::Raw);
        assert_eq!(own.xy, raw_variant);
    }

    #[test]
    fn an_edit_the_projection_does_not_converge_on_shows_its_best_rollout() {
        // A projection stopped by its iteration cap before converging (the browser bench
        // met 16 such edits of track 14 in 200, refused there until now): the studio shows
        // the best rollout it reached, marked not converged and checked as it is, instead
        // of no variant. Two iterations stand in for the hard decode.
        let mut s = studio();
        s.output = crate::trajectory::projection::Output::Projected(
            crate::trajectory::projection::ProjectionSettings {
                max_iterations: 2,
                tolerance: 1e-15,
                ..Default::default()
            },
        );
        s.select_track(14).unwrap();
        let g = s.generated.as_ref().expect("a variant despite the cap");
        let r = g.ego.projection.unwrap();
        assert!(!r.converged && r.iterations <= 2, "{r:?}");
        assert!(!s.is_unsettled(), "nothing for settle to improve");
        let again = check::check(&g.ego, &s.scene.as_ref().unwrap().actors, &s.check_options);
        assert_eq!(again.unwrap(), g.verdict);
        // It is an exact rollout of its own controls.
        let (states, controls) = g.ego.states_controls.as_ref().unwrap();
        let rolled = crate::kbm::rollout(states[0], &controls[..states.len() - 1], crate::kbm::DT);
        for (a, b) in rolled.iter().zip(states) {
            assert!((a.x - b.x).abs() < 1e-6 && (a.y - b.y).abs() < 1e-6);
        }
    }

    #[test]
    fn a_drag_projects_on_a_budget_and_settles_when_it_ends() {
        let mut s = studio();
        s.select_track(14).unwrap();
        let start = s.edit.as_ref().unwrap().sliders.values[0];
        let report = |s: &Studio| s.generated.as_ref().unwrap().ego.projection.unwrap();
        // A typed value converges; the frames of a drag are bounded.
        s.set_slider(0, start + 1.0, false).unwrap();
        assert!(report(&s).converged && !s.is_unsettled());
        let full = s.generated.clone().unwrap();
        s.dragging = true;
        s.set_slider(0, start + 2.0, false).unwrap();
        s.set_slider(0, start + 2.5, true).unwrap();
        let r = report(&s);
        assert_eq!(r.settings.unwrap().rollout_budget, Some(DRAG_ROLLOUTS));
        assert!(s.is_unsettled());
        // What is shown is checked as it is: the verdict is about exactly that series.
        let g = s.generated.as_ref().unwrap();
        let again = check::check(&g.ego, &s.scene.as_ref().unwrap().actors, &s.check_options);
        assert_eq!(again.unwrap(), g.verdict);
        // Settling finishes it: the same result as a converged edit of that value.
        s.dragging = false;
        assert!(s.settle().unwrap());
        assert!(!s.is_unsettled() && report(&s).converged);
        assert_eq!(report(&s).settings.unwrap().rollout_budget, None);
        assert!(!s.settle().unwrap(), "nothing left to settle");
        let settled = s.generated.clone().unwrap();
        s.set_slider(0, start + 1.0, false).unwrap();
        assert_eq!(s.generated.as_ref().unwrap().ego, full.ego);
        s.set_slider(0, start + 2.5, false).unwrap();
        assert_eq!(s.generated.as_ref().unwrap().ego, settled.ego);
    }

    #[test]
    fn edit_undo_redo_and_session() {
        let mut s = studio();
        assert_eq!(s.recordings.len(), 3);
        assert_eq!(
            s.model_names,
            [
                "action",
                "ae",
                "pita-phy",
                "pita-rec",
                "pita-smooth",
                "pita-smooth-mix"
            ]
        );
        s.select_track(14).unwrap();
        let v0 = s.generated.as_ref().unwrap().ego.xy.clone();
        let start = s.edit.as_ref().unwrap().sliders.values[0];
        // A drag: three frames, one undo step.
        s.set_slider(0, start + 0.5, false).unwrap();
        s.set_slider(0, start + 1.0, true).unwrap();
        s.set_slider(0, start + 1.5, true).unwrap();
        s.set_time_shift(10, false).unwrap();
        let v2 = s.generated.as_ref().unwrap().ego.clone();
        assert_ne!(v2.xy, v0);
        assert_eq!(
            v2.first_frame,
            s.edit.as_ref().unwrap().window.start_frame + 10
        );
        s.undo().unwrap();
        s.undo().unwrap();
        assert_eq!(s.generated.as_ref().unwrap().ego.xy, v0);
        assert!(!s.can_undo());
        s.redo().unwrap();
        assert_eq!(s.edit.as_ref().unwrap().sliders.values[0], start + 1.5);
        let sess = s.session();
        let mut t = studio();
        t.restore(&sess).unwrap();
        assert_eq!(t.track, Some(14));
        assert_eq!(
            t.edit.as_ref().unwrap().sliders.values,
            s.edit.as_ref().unwrap().sliders.values
        );
        assert_eq!(
            t.generated.as_ref().unwrap().ego.xy,
            s.generated.as_ref().unwrap().ego.xy
        );
    }

    /// Every file of `dir` (and one level of sub-folders) in memory, as the browser has them.
    fn in_memory(dir: &Path, label: &str) -> Files {
        let mut files = Vec::new();
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            if p.is_dir() {
                for f in std::fs::read_dir(&p).unwrap() {
                    let f = f.unwrap().path();
                    if f.is_file() {
                        let n = f.file_name().unwrap().to_string_lossy().into_owned();
                        files.push((format!("{name}/{n}"), std::fs::read(&f).unwrap().into()));
                    }
                }
            } else {
                files.push((name, std::fs::read(&p).unwrap().into()));
            }
        }
        Files::memory(label, files)
    }

    #[test]
    fn in_memory_files_give_the_same_studio_and_exports() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut disk = studio();
        let mut mem = Studio::new(
            in_memory(&root.join("assets/sample"), "bundled sample"),
            in_memory(&root.join("models"), "bundled models"),
        )
        .unwrap();
        assert_eq!(mem.recordings, disk.recordings);
        assert_eq!(mem.model_names, disk.model_names);
        mem.select_model("pita-phy").unwrap();
        mem.open_recording(0).unwrap();
        disk.select_track(14).unwrap();
        mem.select_track(14).unwrap();
        disk.set_slider(1, 1.0, false).unwrap();
        mem.set_slider(1, 1.0, false).unwrap();
        let (g, h) = (
            disk.generated.as_ref().unwrap(),
            mem.generated.as_ref().unwrap(),
        );
        assert_eq!(g.ego.xy, h.ego.xy);
        assert_eq!(g.verdict.contacts.len(), h.verdict.contacts.len());

        // The browser's downloads hold exactly what the desktop export writes.
        let formats = [Format::Json, Format::Csv, Format::Round, Format::CommonRoad];
        let dir = tempfile::tempdir().unwrap();
        disk.export(&formats, dir.path(), "v", false).unwrap();
        let files = mem.export_files(&formats, "v").unwrap();
        let names: Vec<&str> = files.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "v.json",
                "v.csv",
                "v_round/00_tracks.csv",
                "v_round/00_tracksMeta.csv",
                "v_round/00_recordingMeta.csv",
                "v_round/00_background.png",
                "v.cr.xml",
                "v.replay.cr.xml"
            ]
        );
        for (name, bytes) in &files {
            let on_disk = std::fs::read(dir.path().join(name)).unwrap();
            if name.ends_with(".cr.xml") {
                // The same up to the export date.
                assert_eq!(on_disk.len(), bytes.len(), "{name}");
            } else {
                assert_eq!(&on_disk, bytes, "{name}");
            }
        }

        // A missing file is named with the label it would have had.
        let broken = Files::memory(
            "picked files",
            [(
                "00_recordingMeta.csv".to_string(),
                std::fs::read(root.join("assets/sample/00_recordingMeta.csv"))
                    .unwrap()
                    .into(),
            )],
        );
        let Err(err) = Studio::new(broken, Files::memory("none", [])) else {
            panic!("a folder without tracksMeta opened");
        };
        assert!(
            err.to_string().contains("picked files/00_tracksMeta.csv"),
            "{err}"
        );
    }
}
