//! The output of a mining run: a folder per edge case (its scenario in the asked formats,
//! written through [`export::Plan`]) and the ranked manifest (`manifest.json` and
//! `manifest.csv`); merging the manifests of shards.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{Found, MineError, MineOptions, MineReport, Rejections, Shard, Target};
use crate::check::kinematics::Tier;
use crate::check::Safety;
use crate::dataset::{Class, Recording};
use crate::export::{self, Format};
use crate::fsutil;
use crate::map::MapCatalog;
use crate::scenario::{Provenance, Scenario};
use crate::trajectory::projection::Output;

/// Format tag of mining manifests.
pub const MANIFEST_FORMAT: &str = "pita-mine/2";
/// The manifest format before the output kind and displacement bound were recorded (read,
/// never written).
pub const MANIFEST_FORMAT_V1: &str = "pita-mine/1";

/// Why shard manifests do not merge.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    #[error("nothing to merge")]
    Empty,
    #[error("{part}: {this} but the first part has {first}; raw and projected cases do not merge")]
    Output {
        part: String,
        this: String,
        first: String,
    },
    #[error("{part}: a different job ({this}) than the first ({first})")]
    Job {
        part: String,
        this: String,
        first: String,
    },
    #[error("{part}: shard {index}/{count} given twice")]
    Repeated {
        part: String,
        index: usize,
        count: usize,
    },
}

/// The folder of the `n`-th case (from 1) found on a track.
pub fn case_dir_name(recording_id: u32, track_id: u32, n: usize) -> String {
    format!("r{recording_id:02}_t{track_id:04}_{n}")
}

/// Writes every case of `report` into a folder of `out` in `formats` and returns the run's
/// manifest (not yet written: [`Manifest::write`]). `model_name` and `variant` name the
/// model in the provenance; `recordings` are the searched ones; `method` is how the cases
/// came about (`mine collision`, `search collision against 22`), recorded in each
/// provenance; `progress` gets each case written.
#[allow(clippy::too_many_arguments)]
pub fn write_cases(
    report: &MineReport,
    recordings: &[Recording],
    opts: &MineOptions,
    model_name: &str,
    variant: &str,
    method: &str,
    formats: &[Format],
    out: &Path,
    catalog: &MapCatalog,
    force: bool,
    progress: &dyn Fn(),
) -> Result<Manifest, MineError> {
    let mut entries = Vec::new();
    let mut per_track: std::collections::BTreeMap<(u32, u32), usize> = Default::default();
    for f in &report.found {
        let rec = recordings
            .iter()
            .find(|r| r.meta.recording_id == f.recording_id)
            .expect("found in a searched recording");
        let n = per_track.entry((f.recording_id, f.track_id)).or_default();
        *n += 1;
        let dir_name = case_dir_name(f.recording_id, f.track_id, *n);
        let s = Scenario::build(
            rec,
            &f.ego,
            f.time_shift,
            f.verdict.clone(),
            Provenance::new(
                model_name,
                variant,
                f.latent.clone(),
                Some(f.sliders.clone()),
                Some(opts.seed),
                method.to_string(),
                &f.ego,
            ),
        );
        let written = export::Plan::in_folder(formats, &out.join(&dir_name)).write(
            &s,
            rec,
            catalog,
            rec.meta.recording_id,
            force,
        )?;
        entries.push(ManifestEntry::of(
            entries.len() + 1,
            dir_name,
            f,
            &written,
            out,
        ));
        progress();
    }
    Ok(Manifest {
        format: MANIFEST_FORMAT.into(),
        model: model_name.to_string(),
        target: opts.target,
        against: opts.against.clone(),
        budget: opts.budget,
        seed: opts.seed,
        output: Some(opts.output.kind()),
        max_displacement: match opts.output {
            Output::Projected(_) => Some(opts.max_displacement),
            Output::Raw => None,
        },
        shards: vec![opts.shard],
        tasks: report.tasks,
        candidates: report.candidates,
        infeasible: report.infeasible,
        rejected: report.rejected,
        hits: report.hits,
        seconds: report.seconds,
        search: None,
        entries,
    })
}

impl ManifestEntry {
    /// The row of case `f`, ranked `rank`, in folder `dir` with `written` files (paths
    /// under `out`, recorded relative to it).
    fn of(
        rank: usize,
        dir: String,
        f: &Found,
        written: &[std::path::PathBuf],
        out: &Path,
    ) -> ManifestEntry {
        // The measures the case was judged by (against the aimed-at classes, if any).
        let v = f.focus.as_ref().unwrap_or(&f.verdict);
        ManifestEntry {
            rank,
            dir,
            recording_id: f.recording_id,
            track_id: f.track_id,
            first_frame: v.first_frame,
            last_frame: v.last_frame,
            time_shift: f.time_shift,
            sliders: f.sliders.values.clone(),
            safety: v.safety,
            feasibility: f.verdict.feasibility,
            criticality: f.criticality,
            loss: f.loss,
            min_distance: v.min_distance.map(|(_, a)| a.value),
            min_ttc: v.min_ttc.map(|(_, a)| a.value),
            min_pet: v.min_pet.map(|(_, a)| a.value),
            contacts: f
                .verdict
                .contacts
                .iter()
                .map(|c| c.other_track_id)
                .collect(),
            other_track_id: f
                .focus
                .as_ref()
                .and_then(|v| v.min_distance.map(|(id, _)| id)),
            displacement_rmse: v.projection.map(|p| p.displacement_rmse),
            displacement_max: v.projection.map(|p| p.displacement_max),
            files: written
                .iter()
                .map(|p| {
                    p.strip_prefix(out)
                        .unwrap_or(p)
                        .to_string_lossy()
                        .into_owned()
                })
                .collect(),
        }
    }
}

/// One row of a mining manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ManifestEntry {
    pub rank: usize,
    /// The scenario's folder, relative to the manifest.
    pub dir: String,
    pub recording_id: u32,
    pub track_id: u32,
    pub first_frame: u32,
    pub last_frame: u32,
    pub time_shift: i64,
    pub sliders: Vec<f64>,
    pub safety: Safety,
    pub feasibility: Tier,
    pub criticality: f64,
    pub loss: f64,
    pub min_distance: Option<f64>,
    pub min_ttc: Option<f64>,
    pub min_pet: Option<f64>,
    /// Track ids the ego touches.
    pub contacts: Vec<u32>,
    /// The road user the case is about: the closest one of the aimed-at classes (with
    /// `against`); the `min_*` fields are then the minima over the aimed-at road users.
    #[serde(default)]
    pub other_track_id: Option<u32>,
    /// How far the projection moved the decoded positions (m; None: raw output).
    #[serde(default)]
    pub displacement_rmse: Option<f64>,
    #[serde(default)]
    pub displacement_max: Option<f64>,
    /// Files written, relative to the manifest.
    pub files: Vec<String>,
}

/// A mining manifest: the run's settings and counts, and its edge cases ranked.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: String,
    pub model: String,
    pub target: Target,
    /// The classes the target was aimed at (empty: every road user).
    #[serde(default)]
    pub against: Vec<Class>,
    pub budget: usize,
    pub seed: u64,
    /// What the candidates were: projected onto the KBM or the raw decoder output (None in
    /// manifests written before it was recorded).
    #[serde(default)]
    pub output: Option<crate::trajectory::projection::OutputKind>,
    /// The bound on a candidate's projection displacement (RMSE, m) the run used (None:
    /// raw output, or not recorded).
    #[serde(default)]
    pub max_displacement: Option<f64>,
    /// Shards this manifest covers (all of them after `pita merge`).
    pub shards: Vec<Shard>,
    pub tasks: usize,
    pub candidates: usize,
    pub infeasible: usize,
    /// The rejected candidates by reason.
    #[serde(default)]
    pub rejected: Rejections,
    pub hits: usize,
    pub seconds: f64,
    /// For a pair search (`pita search`): the ego, the road user aimed at and the target,
    /// e.g. `recording 0 track 14 against 22: collision:front` (None for mining).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub search: Option<String>,
    pub entries: Vec<ManifestEntry>,
}

/// File name of the manifest in a mining output folder.
pub const MANIFEST_FILE: &str = "manifest.json";

impl Manifest {
    /// Writes `manifest.json` and `manifest.csv` into `dir` (atomically).
    pub fn write(&self, dir: &Path) -> Result<(), MineError> {
        let json = serde_json::to_vec_pretty(self).expect("manifest serialises");
        fsutil::write_bytes_atomic(&dir.join(MANIFEST_FILE), &json)?;
        let opt = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x:.4}"));
        let mut csv = String::from(
            "rank,dir,recording_id,track_id,first_frame,last_frame,time_shift,safety,feasibility,\
             criticality,min_distance,min_ttc,min_pet,displacement_rmse,displacement_max,contacts,\
             other_track_id\n",
        );
        for e in &self.entries {
            csv.push_str(&format!(
                "{},{},{},{},{},{},{},{:?},{:?},{:.4},{},{},{},{},{},{},{}\n",
                e.rank,
                e.dir,
                e.recording_id,
                e.track_id,
                e.first_frame,
                e.last_frame,
                e.time_shift,
                e.safety,
                e.feasibility,
                e.criticality,
                opt(e.min_distance),
                opt(e.min_ttc),
                opt(e.min_pet),
                opt(e.displacement_rmse),
                opt(e.displacement_max),
                e.contacts
                    .iter()
                    .map(|c| c.to_string())
                    .collect::<Vec<_>>()
                    .join(" "),
                e.other_track_id.map_or(String::new(), |id| id.to_string())
            ));
        }
        fsutil::write_bytes_atomic(&dir.join("manifest.csv"), csv.as_bytes())?;
        Ok(())
    }

    /// Reads `manifest.json` from a mining output folder (or the file itself).
    pub fn read(path: &Path) -> Result<Manifest, MineError> {
        let file = if path.is_dir() {
            path.join(MANIFEST_FILE)
        } else {
            path.to_path_buf()
        };
        let m: Manifest = fsutil::read_json(&file)?;
        if m.format != MANIFEST_FORMAT && m.format != MANIFEST_FORMAT_V1 {
            return Err(MineError::Manifest {
                path: file,
                line: 1,
                column: 1,
                message: format!("format {:?}, expected {MANIFEST_FORMAT:?}", m.format),
            });
        }
        Ok(m)
    }
}

/// Joins shard manifests (each with the folder it lives in, relative to where the merged
/// manifest goes) into one: same model, target (and classes aimed at), budget and seed
/// required; entries
/// re-ranked by loss; counts summed. Duplicate shards are refused.
pub fn merge(parts: &[(String, Manifest)]) -> Result<Manifest, MergeError> {
    let (_, first) = parts.first().ok_or(MergeError::Empty)?;
    let mut out = Manifest {
        format: MANIFEST_FORMAT.into(),
        entries: Vec::new(),
        shards: Vec::new(),
        tasks: 0,
        candidates: 0,
        infeasible: 0,
        rejected: Rejections::default(),
        hits: 0,
        seconds: 0.0,
        ..first.clone()
    };
    for (prefix, m) in parts {
        if m.output != first.output || m.max_displacement != first.max_displacement {
            let show = |m: &Manifest| match (m.output, m.max_displacement) {
                (Some(o), Some(d)) => format!("{o:?} output, displacement ≤ {d} m"),
                (Some(o), None) => format!("{o:?} output"),
                (None, _) => "output not recorded".to_string(),
            };
            return Err(MergeError::Output {
                part: prefix.clone(),
                this: show(m),
                first: show(first),
            });
        }
        if m.model != first.model
            || m.target != first.target
            || m.budget != first.budget
            || m.seed != first.seed
            || m.against != first.against
        {
            let job = |m: &Manifest| {
                format!(
                    "model {}, target {}, budget {}, seed {}",
                    m.model, m.target, m.budget, m.seed
                )
            };
            return Err(MergeError::Job {
                part: prefix.clone(),
                this: job(m),
                first: job(first),
            });
        }
        for s in &m.shards {
            if out.shards.contains(s) {
                return Err(MergeError::Repeated {
                    part: prefix.clone(),
                    index: s.index,
                    count: s.count,
                });
            }
            out.shards.push(*s);
        }
        out.tasks += m.tasks;
        out.candidates += m.candidates;
        out.infeasible += m.infeasible;
        out.rejected.add(&m.rejected);
        out.hits += m.hits;
        out.seconds += m.seconds;
        for e in &m.entries {
            let join = |p: &str| {
                if prefix.is_empty() {
                    p.to_string()
                } else {
                    format!("{}/{p}", prefix.trim_end_matches('/'))
                }
            };
            out.entries.push(ManifestEntry {
                dir: join(&e.dir),
                files: e.files.iter().map(|f| join(f)).collect(),
                ..e.clone()
            });
        }
    }
    out.shards.sort_by_key(|s| s.index);
    out.entries.sort_by(|a, b| {
        a.loss
            .total_cmp(&b.loss)
            .then(a.recording_id.cmp(&b.recording_id))
            .then(a.track_id.cmp(&b.track_id))
    });
    for (i, e) in out.entries.iter_mut().enumerate() {
        e.rank = i + 1;
    }
    Ok(out)
}
