//! CommonRoad 2020a lanelet maps of the three rounD roundabouts: parsing, centerlines,
//! the lanelet graph, routes from entries to exits, and the locationId → map catalog.

mod parse;
pub mod road;
pub mod routing;

use std::collections::{BTreeMap, HashMap};
use std::path::{Path as FsPath, PathBuf};

use serde::Deserialize;

use crate::geometry::{dist, P2};

pub use parse::parse_lanelet_xml;
pub use routing::{Route, RouteOptions, Turn};

/// Why a map could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    #[error("{file}: XML error at byte {position}: {message}")]
    Xml {
        file: String,
        position: u64,
        message: String,
    },
    #[error("{file}: lanelet {lanelet}: {message}")]
    Lanelet {
        file: String,
        lanelet: String,
        message: String,
    },
    #[error("{file}: no lanelets found")]
    Empty { file: String },
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}: {message}")]
    Config { file: String, message: String },
    #[error(transparent)]
    Json(#[from] crate::fsutil::JsonError),
    #[error("no map for locationId {0} (known: {1})")]
    UnknownLocation(u32, String),
}

/// A lanelet: a lane piece between a left and a right bound, driven from first to last point.
#[derive(Debug, Clone)]
pub struct Lanelet {
    pub id: u64,
    pub left: Vec<P2>,
    pub right: Vec<P2>,
    pub predecessors: Vec<u64>,
    pub successors: Vec<u64>,
    /// Adjacent lanelet on the left and whether it is driven in the same direction.
    pub adjacent_left: Option<(u64, bool)>,
    /// Adjacent lanelet on the right and whether it is driven in the same direction.
    pub adjacent_right: Option<(u64, bool)>,
    /// `laneletType` entries (urban, sidewalk, border, crosswalk, restricted, …).
    pub types: Vec<String>,
}

impl Lanelet {
    /// True for lanes motor vehicles use in the synthesizer: urban/intersection lanes that
    /// are not sidewalks, borders, crosswalks or restricted (bus/tram) lanes.
    pub fn is_drivable(&self) -> bool {
        let has = |t: &str| self.types.iter().any(|x| x == t);
        (has("urban") || has("intersection") || has("country") || has("highway"))
            && !has("sidewalk")
            && !has("border")
            && !has("crosswalk")
            && !has("restricted")
            && !has("bicycleLane")
    }

    /// Centerline: midpoints of the bounds, both resampled to the same number of points by
    /// relative arc length (CommonRoad does not require equal point counts).
    pub fn centerline(&self) -> Vec<P2> {
        let n = self.left.len().max(self.right.len()).max(2);
        let l = resample_by_fraction(&self.left, n);
        let r = resample_by_fraction(&self.right, n);
        l.iter()
            .zip(&r)
            .map(|(a, b)| [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0])
            .collect()
    }

    /// Outline polygon: left bound forward, right bound backward.
    pub fn polygon(&self) -> Vec<P2> {
        let mut p = self.left.clone();
        p.extend(self.right.iter().rev());
        p
    }

    /// Centerline length (m).
    pub fn length(&self) -> f64 {
        self.centerline().windows(2).map(|w| dist(w[0], w[1])).sum()
    }

    /// Width at the first point (m).
    pub fn start_width(&self) -> f64 {
        match (self.left.first(), self.right.first()) {
            (Some(a), Some(b)) => dist(*a, *b),
            _ => 0.0,
        }
    }
}

fn resample_by_fraction(pts: &[P2], n: usize) -> Vec<P2> {
    if pts.len() == 1 {
        return vec![pts[0]; n];
    }
    let mut cum = vec![0.0];
    for w in pts.windows(2) {
        cum.push(cum.last().unwrap() + dist(w[0], w[1]));
    }
    let total = *cum.last().unwrap();
    let mut out = Vec::with_capacity(n);
    let mut j = 0;
    for k in 0..n {
        let target = total * k as f64 / (n - 1) as f64;
        while j + 2 < pts.len() && cum[j + 1] < target {
            j += 1;
        }
        let seg = cum[j + 1] - cum[j];
        let t = if seg > 0.0 {
            ((target - cum[j]) / seg).clamp(0.0, 1.0)
        } else {
            0.0
        };
        out.push([
            pts[j][0] + t * (pts[j + 1][0] - pts[j][0]),
            pts[j][1] + t * (pts[j + 1][1] - pts[j][1]),
        ]);
    }
    out
}

/// A parsed lanelet network.
#[derive(Debug, Clone)]
pub struct LaneletMap {
    /// benchmarkID of the file, e.g. `DEU_Neuweiler-1`.
    pub name: String,
    pub lanelets: Vec<Lanelet>,
    index: HashMap<u64, usize>,
}

impl LaneletMap {
    /// Builds the map and its id index. References to unknown lanelets are dropped
    /// (the rounD maps reference a few lanelets that are not in the file).
    pub fn new(name: String, mut lanelets: Vec<Lanelet>) -> LaneletMap {
        let ids: std::collections::HashSet<u64> = lanelets.iter().map(|l| l.id).collect();
        for l in &mut lanelets {
            l.predecessors.retain(|p| ids.contains(p) && *p != l.id);
            l.successors.retain(|p| ids.contains(p) && *p != l.id);
            l.predecessors.dedup();
            l.successors.dedup();
            if l.adjacent_left
                .is_some_and(|(a, _)| !ids.contains(&a) || a == l.id)
            {
                l.adjacent_left = None;
            }
            if l.adjacent_right
                .is_some_and(|(a, _)| !ids.contains(&a) || a == l.id)
            {
                l.adjacent_right = None;
            }
        }
        let index = lanelets
            .iter()
            .enumerate()
            .map(|(i, l)| (l.id, i))
            .collect();
        LaneletMap {
            name,
            lanelets,
            index,
        }
    }

    /// The lanelet with this id.
    pub fn get(&self, id: u64) -> Option<&Lanelet> {
        self.index.get(&id).map(|&i| &self.lanelets[i])
    }

    /// Axis-aligned bounds of all lanelet points: (min, max).
    pub fn bounds(&self) -> (P2, P2) {
        crate::geometry::bounds(
            self.lanelets
                .iter()
                .flat_map(|l| l.left.iter().chain(&l.right)),
        )
    }

    /// All lanelets reachable sideways from `id` through adjacency (same direction only),
    /// `id` included. Terminates on the cyclic adjacency some maps contain.
    pub fn lanes_across(&self, id: u64) -> Vec<u64> {
        let mut seen = vec![id];
        let mut stack = vec![id];
        while let Some(cur) = stack.pop() {
            let Some(l) = self.get(cur) else { continue };
            for (n, same) in [l.adjacent_left, l.adjacent_right].into_iter().flatten() {
                if same && !seen.contains(&n) {
                    seen.push(n);
                    stack.push(n);
                }
            }
        }
        seen
    }

    /// True when `p` lies on some drivable lanelet, or within `tol` metres of one.
    pub fn on_drivable(&self, p: P2, tol: f64) -> bool {
        self.lanelets.iter().filter(|l| l.is_drivable()).any(|l| {
            let poly = l.polygon();
            if crate::geometry::point_in_polygon(p, &poly) {
                return true;
            }
            tol > 0.0
                && (0..poly.len()).any(|i| {
                    crate::geometry::point_segment_distance(p, poly[i], poly[(i + 1) % poly.len()])
                        <= tol
                })
        })
    }
}

/// Site data of a rounD location: what a recordingMeta row needs besides the traffic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Site {
    pub location_id: u32,
    /// Map file stem, the CommonRoad benchmark id.
    pub map_name: &'static str,
    /// Approximate site coordinates (WGS84) and UTM origin of the local frame. These are
    /// plausible values near Aachen, not the dataset's surveyed ones.
    pub lat: f64,
    pub lon: f64,
    pub x_utm_origin: f64,
    pub y_utm_origin: f64,
    /// Orthophoto resolution (m/px) used for the background image convention.
    pub ortho_px_to_meter: f64,
    /// Posted speed limit (m/s).
    pub speed_limit: f64,
    /// Vehicles per hour (all entries) the synthesizer uses by default: busy but below
    /// the roundabout's capacity, so queues come and go instead of growing all hour.
    pub default_flow: f64,
}

/// The three rounD locations, in the CommonRoad dataset converter's numbering.
pub const SITES: [Site; 3] = [
    Site {
        location_id: 0,
        map_name: "DEU_Neuweiler-1",
        lat: 50.7657,
        lon: 6.0953,
        x_utm_origin: 295_530.0,
        y_utm_origin: 5_627_950.0,
        ortho_px_to_meter: 0.0100,
        speed_limit: 50.0 / 3.6,
        default_flow: 1500.0,
    },
    Site {
        location_id: 1,
        map_name: "DEU_Kackertstrasse-1",
        lat: 50.7780,
        lon: 6.0510,
        x_utm_origin: 292_480.0,
        y_utm_origin: 5_629_460.0,
        ortho_px_to_meter: 0.0100,
        speed_limit: 50.0 / 3.6,
        default_flow: 900.0,
    },
    Site {
        location_id: 2,
        map_name: "DEU_Thiergarten-1",
        lat: 50.7562,
        lon: 6.1460,
        x_utm_origin: 299_050.0,
        y_utm_origin: 5_626_830.0,
        ortho_px_to_meter: 0.0100,
        speed_limit: 50.0 / 3.6,
        default_flow: 900.0,
    },
];

/// The site record of a locationId.
pub fn site(location_id: u32) -> Option<&'static Site> {
    SITES.iter().find(|s| s.location_id == location_id)
}

/// Resolves a location given as an id (`0`) or a case-insensitive part of its map name
/// (`neuweiler`, `kackertstrasse`, `thiergarten`).
pub fn site_by_name(s: &str) -> Option<&'static Site> {
    if let Ok(id) = s.trim().parse::<u32>() {
        return site(id);
    }
    let q = s.trim().to_ascii_lowercase();
    SITES
        .iter()
        .find(|site| site.map_name.to_ascii_lowercase().contains(&q))
}

const BUILTIN: [(&str, &str); 3] = [
    (
        "DEU_Neuweiler-1",
        include_str!("../../assets/maps/DEU_Neuweiler-1.xml"),
    ),
    (
        "DEU_Kackertstrasse-1",
        include_str!("../../assets/maps/DEU_Kackertstrasse-1.xml"),
    ),
    (
        "DEU_Thiergarten-1",
        include_str!("../../assets/maps/DEU_Thiergarten-1.xml"),
    ),
];

/// Where the map of a location comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum MapSource {
    /// One of the maps compiled into the binary (from `assets/maps/`).
    Builtin(&'static str),
    /// A CommonRoad XML file on disk.
    File(PathBuf),
}

/// locationId → map. Defaults to the CommonRoad converter's numbering; a JSON file
/// `{"0": "path/to/map.xml", "3": "DEU_Neuweiler-1"}` overrides or extends it
/// (relative paths are taken from the JSON file's folder).
#[derive(Debug, Clone)]
pub struct MapCatalog {
    entries: BTreeMap<u32, MapSource>,
}

impl Default for MapCatalog {
    fn default() -> Self {
        let entries = SITES
            .iter()
            .map(|s| (s.location_id, MapSource::Builtin(s.map_name)))
            .collect();
        MapCatalog { entries }
    }
}

impl MapCatalog {
    /// The default catalog with the overrides of a JSON file applied.
    pub fn with_overrides(path: &FsPath) -> Result<MapCatalog, MapError> {
        let file = path.display().to_string();
        #[derive(Deserialize)]
        struct Raw(BTreeMap<String, String>);
        let raw: Raw = crate::fsutil::read_json(path)?;
        let base = path.parent().unwrap_or(FsPath::new("."));
        let mut cat = MapCatalog::default();
        for (k, v) in raw.0 {
            let id: u32 = k.trim().parse().map_err(|_| MapError::Config {
                file: file.clone(),
                message: format!("key '{k}' is not a locationId"),
            })?;
            let src = match BUILTIN.iter().find(|(n, _)| *n == v) {
                Some((n, _)) => MapSource::Builtin(n),
                None => MapSource::File(base.join(&v)),
            };
            cat.entries.insert(id, src);
        }
        Ok(cat)
    }

    /// Where the map of `location_id` comes from.
    pub fn source(&self, location_id: u32) -> Option<&MapSource> {
        self.entries.get(&location_id)
    }

    /// Loads and parses the map of `location_id`.
    pub fn load(&self, location_id: u32) -> Result<LaneletMap, MapError> {
        match self.entries.get(&location_id) {
            None => Err(MapError::UnknownLocation(
                location_id,
                self.entries
                    .keys()
                    .map(|k| k.to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
            )),
            Some(MapSource::Builtin(name)) => builtin(name),
            Some(MapSource::File(p)) => {
                let file = p.display().to_string();
                let text = std::fs::read_to_string(p).map_err(|source| MapError::Io {
                    path: file.clone(),
                    source,
                })?;
                parse_lanelet_xml(&text, &file)
            }
        }
    }
}

/// The CommonRoad XML text of one of the compiled-in maps.
pub fn builtin_xml(name: &str) -> Option<&'static str> {
    BUILTIN.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

impl MapCatalog {
    /// The CommonRoad XML text of `location_id`'s map (compiled in or read from its file).
    pub fn xml(&self, location_id: u32) -> Result<std::borrow::Cow<'static, str>, MapError> {
        match self.entries.get(&location_id) {
            Some(MapSource::Builtin(name)) => Ok(builtin_xml(name)
                .expect("catalog names built-in maps")
                .into()),
            Some(MapSource::File(p)) => {
                std::fs::read_to_string(p)
                    .map(Into::into)
                    .map_err(|source| MapError::Io {
                        path: p.display().to_string(),
                        source,
                    })
            }
            None => self.load(location_id).map(|_| "".into()),
        }
    }
}

/// Parses one of the compiled-in maps by benchmark id.
pub fn builtin(name: &str) -> Result<LaneletMap, MapError> {
    let (n, text) = BUILTIN
        .iter()
        .find(|(n, _)| *n == name)
        .ok_or_else(|| MapError::Config {
            file: name.to_string(),
            message: "not a built-in map".into(),
        })?;
    parse_lanelet_xml(text, &format!("{n}.xml"))
}
