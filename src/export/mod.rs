//! Writing scenarios out: scenario JSON, an ego CSV, a rounD recording folder with the
//! ego's rows replaced, CommonRoad 2020a XML (the planner's file and, beside it, the replay
//! with the ego as an obstacle), ASAM OpenSCENARIO 1.2 and, beside every .xosc, the ASAM
//! OpenDRIVE 1.7 roads of the location it names as its `LogicFile`. Every file is written
//! atomically (temporary file, then rename); an existing output is replaced only with `force`.

pub mod commonroad;
pub mod opendrive;
pub mod openscenario;
pub mod round;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use crate::dataset::{Body, Class, Recording};
use crate::fsutil::{self, guard_overwrite};
use crate::map::MapCatalog;
use crate::scenario::Scenario;

/// Why an export was refused or failed.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error(transparent)]
    Exists(#[from] fsutil::Exists),
    #[error(transparent)]
    Write(#[from] fsutil::WriteError),
    #[error(transparent)]
    Round(#[from] crate::dataset::round::RoundError),
    #[error(transparent)]
    Map(#[from] crate::map::MapError),
    #[error("creating {}: {source}", .path.display())]
    Folder {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Invalid { path: String, message: String },
}

/// An output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Format {
    /// `scenario.json` (format `pita-scenario/2`).
    Json,
    /// The ego's trajectory: t, frame, x, y, θ, v, κ, a.
    Csv,
    /// A rounD recording folder (four files) with the ego's rows replaced.
    Round,
    /// CommonRoad 2020a XML: the planner's file (ego as planning problem only) and the
    /// replay beside it (ego as dynamic obstacle), see [`commonroad::replay_file_name`].
    CommonRoad,
    /// ASAM OpenSCENARIO 1.2 XML, with the location's OpenDRIVE beside it
    /// ([`opendrive_path`]) as its road network.
    OpenScenario,
    /// ASAM OpenDRIVE 1.7 XML of the location's lanelet map ([`opendrive`]).
    OpenDrive,
}

impl Format {
    /// Every format, in the order they are written.
    pub const ALL: [Format; 6] = [
        Format::Json,
        Format::Csv,
        Format::Round,
        Format::CommonRoad,
        Format::OpenScenario,
        Format::OpenDrive,
    ];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Format::Json => "json",
            Format::Csv => "csv",
            Format::Round => "round",
            Format::CommonRoad => "commonroad",
            Format::OpenScenario => "openscenario",
            Format::OpenDrive => "opendrive",
        }
    }

    /// The file (or, for rounD, folder) name of an export named `base`.
    pub fn file_name(self, base: &str) -> String {
        match self {
            Format::Json => format!("{base}.json"),
            Format::Csv => format!("{base}.csv"),
            Format::Round => format!("{base}_round"),
            Format::CommonRoad => format!("{base}.cr.xml"),
            Format::OpenScenario => format!("{base}.xosc"),
            Format::OpenDrive => format!("{base}.xodr"),
        }
    }

    /// The file (or, for rounD, folder) name inside a scenario folder.
    pub fn default_name(self) -> &'static str {
        match self {
            Format::Json => "scenario.json",
            Format::Csv => "ego.csv",
            Format::Round => "round",
            Format::CommonRoad => "scenario.cr.xml",
            Format::OpenScenario => "scenario.xosc",
            Format::OpenDrive => "scenario.xodr",
        }
    }
}

impl FromStr for Format {
    type Err = String;
    fn from_str(s: &str) -> Result<Format, String> {
        let q = s.trim().to_ascii_lowercase();
        Format::ALL
            .into_iter()
            .find(|f| {
                f.name() == q
                    || (q == "xosc" && *f == Format::OpenScenario)
                    || (q == "xodr" && *f == Format::OpenDrive)
            })
            .ok_or_else(|| {
                let names: Vec<_> = Format::ALL.iter().map(|f| f.name()).collect();
                format!("unknown format {s:?}; one of {}", names.join(", "))
            })
    }
}

impl std::fmt::Display for Format {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What an exporter may need beyond the scenario.
#[derive(Debug, Clone, Copy)]
pub struct Context<'a> {
    /// The whole recording the scenario comes from (rounD export).
    pub recording: &'a Recording,
    /// The location's CommonRoad lanelet XML (CommonRoad and OpenDRIVE exports).
    pub map_xml: &'a str,
    /// Replace existing outputs.
    pub force: bool,
}

/// The files one export of a scenario writes: a path per format. [`Plan::write`] refuses
/// the whole export before writing anything when one of them exists (unless forced); the
/// app, `pita generate` and every case of `pita mine` write through it.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Each format once, with where it goes (for rounD a folder).
    pub outputs: Vec<(Format, PathBuf)>,
}

impl Plan {
    /// One format: written to `out` itself; several: `out` is a folder and each format
    /// gets its [`Format::default_name`] in it (`pita generate --out`).
    pub fn at(formats: &[Format], out: &Path) -> Plan {
        let f = unique(formats);
        if f.len() == 1 {
            return Plan {
                outputs: vec![(f[0], out.to_path_buf())],
            };
        }
        Plan::in_folder(&f, out)
    }

    /// Every format under its [`Format::default_name`] in folder `dir` (a mined case).
    pub fn in_folder(formats: &[Format], dir: &Path) -> Plan {
        Plan {
            outputs: unique(formats)
                .into_iter()
                .map(|f| (f, dir.join(f.default_name())))
                .collect(),
        }
    }

    /// Every format named [`Format::file_name`]`(base)` in folder `dir` (the app's export).
    pub fn named(formats: &[Format], dir: &Path, base: &str) -> Plan {
        Plan {
            outputs: unique(formats)
                .into_iter()
                .map(|f| (f, dir.join(f.file_name(base))))
                .collect(),
        }
    }

    /// Refuses when an output file exists, unless `force` (a rounD folder is checked per
    /// file when written: other recordings may share it).
    pub fn guard(&self, force: bool) -> Result<(), fsutil::Exists> {
        for (f, p) in &self.outputs {
            if *f != Format::Round {
                guard_overwrite(p, force)?;
            }
            if *f == Format::CommonRoad {
                guard_overwrite(&replay_path(p), force)?;
            }
            if *f == Format::OpenScenario && !self.writes(&opendrive_path(p)) {
                guard_overwrite(&opendrive_path(p), force)?;
            }
        }
        Ok(())
    }

    /// True when one of the outputs is `path`.
    fn writes(&self, path: &Path) -> bool {
        self.outputs.iter().any(|(_, p)| p == path)
    }

    /// Writes `s` (cut from `recording`; its map from `catalog` when CommonRoad is asked
    /// for) in every format, the rounD folder as recording `recording_id`. Returns the
    /// paths written, CommonRoad replay files included.
    pub fn write(
        &self,
        s: &Scenario,
        recording: &Recording,
        catalog: &MapCatalog,
        recording_id: u32,
        force: bool,
    ) -> Result<Vec<PathBuf>, ExportError> {
        let map_xml = if self.outputs.iter().any(|(f, _)| {
            matches!(
                f,
                Format::CommonRoad | Format::OpenScenario | Format::OpenDrive
            )
        }) {
            catalog.xml(s.recording.location_id)?
        } else {
            "".into()
        };
        let ctx = Context {
            recording,
            map_xml: &map_xml,
            force,
        };
        self.guard(force)?;
        let mut written = Vec::new();
        for (f, p) in &self.outputs {
            if let Some(parent) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(parent).map_err(|source| ExportError::Folder {
                    path: parent.to_path_buf(),
                    source,
                })?;
            }
            let path = match f {
                Format::Round => round::write(p, recording, s, recording_id, force)?,
                // The roads of an OpenDRIVE output the plan also asks for are written once.
                Format::OpenScenario if self.writes(&opendrive_path(p)) => {
                    write_openscenario(p, s, &ctx, false)?
                }
                _ => write(*f, p, s, &ctx)?,
            };
            let companion = match f {
                Format::CommonRoad => Some(replay_path(&path)),
                Format::OpenScenario if !self.writes(&opendrive_path(&path)) => {
                    Some(opendrive_path(&path))
                }
                _ => None,
            };
            written.push(path);
            written.extend(companion);
        }
        Ok(written)
    }
}

/// `formats` without repeats, in the order they are written ([`Format::ALL`]).
fn unique(formats: &[Format]) -> Vec<Format> {
    let mut out = formats.to_vec();
    out.sort();
    out.dedup();
    out
}

/// Writes `s` in `format` to `path` (a file, or a folder for rounD; for CommonRoad also the
/// replay file beside it, [`commonroad::replay_file_name`]; for OpenSCENARIO also its
/// roads, [`opendrive_path`]). Returns `path`.
pub fn write(
    format: Format,
    path: &Path,
    s: &Scenario,
    ctx: &Context,
) -> Result<PathBuf, ExportError> {
    match format {
        Format::Round => round::write(
            path,
            ctx.recording,
            s,
            ctx.recording.meta.recording_id,
            ctx.force,
        ),
        Format::CommonRoad => {
            let replay = replay_path(path);
            guard_overwrite(path, ctx.force)?;
            guard_overwrite(&replay, ctx.force)?;
            let date = today();
            let planner = commonroad::to_xml(s, ctx.map_xml, &date)?;
            let replayed = commonroad::to_replay_xml(s, ctx.map_xml, &date)?;
            fsutil::write_bytes_atomic(path, planner.as_bytes())?;
            fsutil::write_bytes_atomic(&replay, replayed.as_bytes())?;
            Ok(path.to_path_buf())
        }
        Format::OpenScenario => write_openscenario(path, s, ctx, true),
        _ => {
            guard_overwrite(path, ctx.force)?;
            fsutil::write_bytes_atomic(path, &file_bytes(format, s, ctx)?)?;
            Ok(path.to_path_buf())
        }
    }
}

/// The .xosc at `path`, its roads beside it first when `with_roads` (else the caller
/// writes them).
fn write_openscenario(
    path: &Path,
    s: &Scenario,
    ctx: &Context,
    with_roads: bool,
) -> Result<PathBuf, ExportError> {
    let roads = opendrive_path(path);
    guard_overwrite(path, ctx.force)?;
    if with_roads {
        guard_overwrite(&roads, ctx.force)?;
        fsutil::write_bytes_atomic(&roads, &opendrive_bytes(s, ctx)?)?;
    }
    let logic = file_name_of(&roads);
    fsutil::write_bytes_atomic(
        path,
        openscenario::to_xml(s, &today(), Some(&logic)).as_bytes(),
    )?;
    Ok(path.to_path_buf())
}

/// Where the OpenDRIVE roads of the .xosc at `path` go: beside it, `NAME.xodr`.
pub fn opendrive_path(path: &Path) -> PathBuf {
    path.with_extension("xodr")
}

fn file_name_of(path: &Path) -> String {
    path.file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
}

/// The OpenDRIVE document of the scenario's location: its map, georeferenced by the
/// recording's UTM origin.
fn opendrive_bytes(s: &Scenario, ctx: &Context) -> Result<Vec<u8>, ExportError> {
    let name = s.recording.map.as_deref().unwrap_or("map");
    let map = crate::map::parse_lanelet_xml(ctx.map_xml, &format!("{name}.xml"))?;
    let geo = opendrive::GeoReference::of(&ctx.recording.meta);
    Ok(opendrive::to_xodr(&map, Some(&geo), &today()).into_bytes())
}

/// `s` in `format` as named files in memory (the browser's downloads): `<base>.<ext>`, for
/// CommonRoad `<base>.cr.xml` and `<base>.replay.cr.xml`, for OpenSCENARIO `<base>.xosc`
/// and its roads `<base>.xodr`, for rounD the recording's files under `<base>_round/`.
pub fn to_files(
    format: Format,
    s: &Scenario,
    ctx: &Context,
    base: &str,
) -> Result<Vec<(String, Vec<u8>)>, ExportError> {
    let name = format.file_name(base);
    match format {
        Format::Round => {
            let rec = round::replaced(ctx.recording, s, ctx.recording.meta.recording_id);
            Ok(crate::dataset::round::recording_files(&rec)?
                .into_iter()
                .map(|(n, b)| (format!("{name}/{n}"), b))
                .collect())
        }
        Format::CommonRoad => {
            let date = today();
            let planner = commonroad::to_xml(s, ctx.map_xml, &date)?.into_bytes();
            let replayed = commonroad::to_replay_xml(s, ctx.map_xml, &date)?.into_bytes();
            let replay = commonroad::replay_file_name(&name);
            Ok(vec![(name, planner), (replay, replayed)])
        }
        Format::OpenScenario => {
            let roads = Format::OpenDrive.file_name(base);
            let xosc = openscenario::to_xml(s, &today(), Some(&roads)).into_bytes();
            Ok(vec![(name, xosc), (roads, opendrive_bytes(s, ctx)?)])
        }
        _ => Ok(vec![(name, file_bytes(format, s, ctx)?)]),
    }
}

/// Where the CommonRoad replay file of the planner file `path` goes: beside it, named by
/// [`commonroad::replay_file_name`].
pub fn replay_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    path.with_file_name(commonroad::replay_file_name(&name))
}

/// A single-file format's bytes.
fn file_bytes(format: Format, s: &Scenario, ctx: &Context) -> Result<Vec<u8>, ExportError> {
    Ok(match format {
        Format::Json => s.to_json(),
        Format::Csv => ego_csv(s),
        Format::CommonRoad => commonroad::to_xml(s, ctx.map_xml, &today())?.into_bytes(),
        Format::OpenScenario => openscenario::to_xml(s, &today(), None).into_bytes(),
        Format::OpenDrive => opendrive_bytes(s, ctx)?,
        Format::Round => unreachable!("rounD is a folder"),
    })
}

/// Writes the ego's trajectory as CSV (see [`ego_csv`]).
pub fn write_ego_csv(path: &Path, s: &Scenario) -> Result<(), ExportError> {
    fsutil::write_bytes_atomic(path, &ego_csv(s))?;
    Ok(())
}

/// The ego's trajectory as CSV: `t` (s from the scenario start), `frame`, x, y (m),
/// θ (rad), v (m/s), κ (1/m), a (m/s²).
pub fn ego_csv(s: &Scenario) -> Vec<u8> {
    let mut w = Vec::with_capacity(80 * (s.ego.states.len() + 1));
    writeln!(w, "t,frame,x,y,theta,v,kappa,a").expect("writing to memory");
    for e in &s.ego.states {
        writeln!(
            w,
            "{:.2},{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6}",
            s.window.time_of(e.frame),
            e.frame,
            e.x,
            e.y,
            e.theta,
            e.v,
            e.kappa,
            e.a
        )
        .expect("writing to memory");
    }
    w
}

/// Box size for export: the shared body table ([`Body::of`]); rounD gives VRUs zero width
/// and length, the formats need a shape.
pub fn export_size(class: Class, length: f64, width: f64) -> (f64, f64) {
    Body::of(class, length, width).extent()
}

/// Today's date (UTC) as `YYYY-MM-DD`, for the formats' date fields.
pub fn today() -> String {
    let secs = web_time::SystemTime::now()
        .duration_since(web_time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    civil_date(secs / 86_400)
}

/// Days since 1970-01-01 as `YYYY-MM-DD` (proleptic Gregorian, Howard Hinnant's algorithm).
fn civil_date(days: u64) -> String {
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}")
}

/// Escapes text for an XML attribute or element.
pub(crate) fn xml_escape(s: &str) -> String {
    quick_xml::escape::escape(s).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dates_and_formats() {
        assert_eq!(civil_date(0), "1970-01-01");
        assert_eq!(civil_date(20_436), "2025-12-14");
        assert_eq!(civil_date(11_016), "2000-02-29");
        assert_eq!("XOSC".parse::<Format>(), Ok(Format::OpenScenario));
        assert!("pdf".parse::<Format>().unwrap_err().contains("commonroad"));
    }

    #[test]
    fn plans_name_files_and_refuse_before_writing() {
        let out = Path::new("/x/case");
        let one = Plan::at(&[Format::Json, Format::Json], out);
        assert_eq!(one.outputs, vec![(Format::Json, out.to_path_buf())]);
        let many = Plan::at(&[Format::OpenScenario, Format::Json], out);
        assert_eq!(
            many.outputs,
            vec![
                (Format::Json, out.join("scenario.json")),
                (Format::OpenScenario, out.join("scenario.xosc")),
            ]
        );
        let named = Plan::named(&[Format::CommonRoad], Path::new("/x"), "v1");
        assert_eq!(named.outputs[0].1, Path::new("/x/v1.cr.xml"));

        // An existing replay file refuses the whole CommonRoad export unless forced.
        let dir = tempfile::tempdir().unwrap();
        let plan = Plan::in_folder(&[Format::Csv, Format::CommonRoad], dir.path());
        plan.guard(false).unwrap();
        std::fs::write(replay_path(&dir.path().join("scenario.cr.xml")), b"old").unwrap();
        let err = plan.guard(false).unwrap_err().to_string();
        assert!(err.contains("scenario.replay.cr.xml: exists"), "{err}");
        plan.guard(true).unwrap();
    }
}
