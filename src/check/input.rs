//! Reading a trajectory to check from CSV: a header naming `frame`, `x`, `y` (m, the
//! recording's local frame) and optionally `heading` (degrees, as in rounD's tracks.csv);
//! other columns are ignored. Frames must be consecutive.

use std::path::Path;

use super::EgoTrajectory;
use crate::dataset::Track;

/// A trajectory file that could not be used, with where.
#[derive(Debug, thiserror::Error)]
pub enum TrajectoryError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: header lacks column `{column}` (needs frame, x, y; heading optional)")]
    MissingColumn { path: String, column: &'static str },
    #[error("{path}: line {line}, field `{field}`: {message}")]
    Field {
        path: String,
        line: u64,
        field: &'static str,
        message: String,
    },
    #[error("{path}: no rows")]
    Empty { path: String },
}

/// Reads `path` as a trajectory standing in for the recorded track `base` (whose id,
/// class and box size it takes).
pub fn read_trajectory(path: &Path, base: &Track) -> Result<EgoTrajectory, TrajectoryError> {
    let p = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| TrajectoryError::Io {
        path: p.clone(),
        source,
    })?;
    parse_trajectory(&text, &p, base)
}

/// [`read_trajectory`] on text; `path` names it in errors.
pub fn parse_trajectory(
    text: &str,
    path: &str,
    base: &Track,
) -> Result<EgoTrajectory, TrajectoryError> {
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header = rdr
        .headers()
        .map_err(|e| TrajectoryError::Field {
            path: path.to_string(),
            line: 1,
            field: "header",
            message: e.to_string(),
        })?
        .clone();
    let col = |name: &'static str| header.iter().position(|h| h == name);
    let need = |name: &'static str| {
        col(name).ok_or(TrajectoryError::MissingColumn {
            path: path.to_string(),
            column: name,
        })
    };
    let (cf, cx, cy) = (need("frame")?, need("x")?, need("y")?);
    let ch = col("heading");
    let mut frames = Vec::new();
    let mut xy = Vec::new();
    let mut heading = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| TrajectoryError::Field {
            path: path.to_string(),
            line: e.position().map_or(0, |p| p.line()),
            field: "row",
            message: e.to_string(),
        })?;
        let line = rec.position().map_or(0, |p| p.line());
        let field = |i: usize, name: &'static str| -> Result<f64, TrajectoryError> {
            let err = |message: String| TrajectoryError::Field {
                path: path.to_string(),
                line,
                field: name,
                message,
            };
            let s = rec.get(i).ok_or_else(|| err("missing".into()))?;
            let v: f64 = s
                .parse()
                .map_err(|_| err(format!("`{s}` is not a number")))?;
            if !v.is_finite() {
                return Err(err(format!("`{s}` is not finite")));
            }
            Ok(v)
        };
        let f = field(cf, "frame")?;
        if f < 0.0 || f.fract() != 0.0 || f > u32::MAX as f64 {
            return Err(TrajectoryError::Field {
                path: path.to_string(),
                line,
                field: "frame",
                message: format!("`{f}` is not a frame number"),
            });
        }
        let f = f as u32;
        if let Some(&last) = frames.last() {
            if f != last + 1 {
                return Err(TrajectoryError::Field {
                    path: path.to_string(),
                    line,
                    field: "frame",
                    message: format!("frame {f} follows {last}; frames must be consecutive"),
                });
            }
        }
        frames.push(f);
        xy.push([field(cx, "x")?, field(cy, "y")?]);
        if let Some(ch) = ch {
            heading.push(field(ch, "heading")?.to_radians());
        }
    }
    if frames.is_empty() {
        return Err(TrajectoryError::Empty {
            path: path.to_string(),
        });
    }
    Ok(EgoTrajectory {
        track_id: base.meta.track_id,
        class: base.meta.class,
        length: base.meta.length,
        width: base.meta.width,
        first_frame: frames[0],
        xy,
        heading: ch.map(|_| heading),
        states_controls: None,
        replaces: Some(base.meta.track_id),
        raw_xy: None,
        projection: None,
    })
}
