//! Attribute directions of a model's latent space (`attributes.json`, beside `latent.json`):
//! for each continuous attribute a ridge probe from the whitened PCA coordinates of the
//! training codes to the attribute of their windows, cross-validated by recording, and
//! its conditional edit direction (InterFaceGAN's: the probe's normal with the other
//! attributes' normals projected out, so that moving along it changes this attribute and,
//! to first order, no other). The recorded distribution of each attribute (mean, σ,
//! quantiles) is stored too: the app shades it behind the control, and σ is the unit
//! commands and the solver's residuals are measured in. Like [`super::latent`], this
//! knows no `Model`; [`super::latent_fit`] fits it.

use std::path::{Path, PathBuf};

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::attributes::{Attribute, CONTINUOUS};
use crate::fsutil::{self, WriteError};

/// Format tag of `attributes.json`.
pub const DIRECTIONS_FORMAT: &str = "pita-attributes/1";
/// File name beside a model's weights.
pub const DIRECTIONS_FILE: &str = "attributes.json";
/// Held-out R² from which a probe's line is trusted as an edit: below it the control is
/// reached by the goal solver alone.
pub const LINEAR_R2: f64 = 0.8;
/// Held-out R² from which a probe's normal is projected out of the other attributes'
/// edit directions.
pub const CONDITION_R2: f64 = 0.3;
/// Quantiles stored of each attribute's recorded distribution.
pub const QUANTILES: [f64; 5] = [0.05, 0.25, 0.5, 0.75, 0.95];
/// Ridge strengths tried (times the number of windows; the coordinates have unit variance).
const LAMBDAS: [f64; 6] = [1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0];
/// Folds of the cross-validation (by recording).
const FOLDS: usize = 5;

/// Why directions could not be fitted or read.
#[derive(Debug, thiserror::Error)]
pub enum DirectionsError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    Json(#[from] fsutil::JsonError),
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// One training window for the fit: its coordinates, attributes and recording.
#[derive(Debug, Clone)]
pub struct Sample {
    /// Whitened PCA coordinates (σ units) along the stored components.
    pub coords: Vec<f64>,
    /// [`crate::attributes::Values::continuous`].
    pub values: [Option<f64>; 5],
    pub recording_id: u32,
}

/// A ridge probe: attribute ≈ intercept + weights · coordinates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Probe {
    pub weights: Vec<f64>,
    pub intercept: f64,
    /// Ridge strength chosen by cross-validation (relative to the number of windows).
    pub lambda: f64,
    /// R² on held-out recordings (5 folds by recording).
    pub r2_cv: f64,
    /// R² on the windows it was fitted on.
    pub r2_fit: f64,
}

/// One attribute's distribution, probe and edit direction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AttributeFit {
    pub attribute: Attribute,
    pub unit: String,
    /// Training windows where it is defined.
    pub windows: usize,
    pub mean: f64,
    pub sigma: f64,
    /// Values at [`QUANTILES`].
    pub quantiles: Vec<f64>,
    pub probe: Probe,
    /// Unit conditional direction in the coordinates (σ units).
    pub direction: Vec<f64>,
    /// The probe's change per unit step along `direction` (attribute unit per σ).
    pub gain: f64,
    /// Whether the probe is good enough to edit along its line (held-out R² ≥ 0.8).
    pub linear: bool,
}

/// The attribute directions of one model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Directions {
    pub format: String,
    /// Coordinates the probes read (the PCA's stored components).
    pub components: usize,
    /// Windows the fit saw, and their recordings.
    pub windows: usize,
    pub recordings: Vec<u32>,
    pub attributes: Vec<AttributeFit>,
}

impl Directions {
    /// Fits every continuous attribute's probe and direction on `samples`.
    pub fn fit(samples: &[Sample]) -> Directions {
        let k = samples.first().map_or(0, |s| s.coords.len());
        let mut recordings: Vec<u32> = samples.iter().map(|s| s.recording_id).collect();
        recordings.sort_unstable();
        recordings.dedup();
        let mut fits: Vec<AttributeFit> = CONTINUOUS
            .iter()
            .filter_map(|&a| fit_one(a, samples, &recordings, k))
            .collect();
        // Conditional directions: each probe's normal with the other meaningful probes'
        // normals projected out (a probe of noise has an arbitrary normal, and projecting
        // it out would only lose the edit's reach).
        let normals: Vec<Vec<f64>> = fits.iter().map(|f| f.probe.weights.clone()).collect();
        let meaningful: Vec<bool> = fits.iter().map(|f| f.probe.r2_cv >= CONDITION_R2).collect();
        for (i, f) in fits.iter_mut().enumerate() {
            let others: Vec<&Vec<f64>> = normals
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i && meaningful[*j])
                .map(|(_, n)| n)
                .collect();
            let d = conditional(&normals[i], &others);
            let gain: f64 = d.iter().zip(&f.probe.weights).map(|(a, b)| a * b).sum();
            f.direction = d;
            f.gain = gain;
            f.linear = f.probe.r2_cv >= LINEAR_R2 && gain.abs() > 1e-9;
        }
        Directions {
            format: DIRECTIONS_FORMAT.to_string(),
            components: k,
            windows: samples.len(),
            recordings,
            attributes: fits,
        }
    }

    /// The fit of attribute `a`, if it was fitted.
    pub fn get(&self, a: Attribute) -> Option<&AttributeFit> {
        self.attributes.iter().find(|f| f.attribute == a)
    }

    /// The recorded σ of attribute `a` among `directions` (1 where it was not fitted):
    /// the unit goals are met in and weighted by.
    pub fn sigma_of(directions: Option<&Directions>, a: Attribute) -> f64 {
        directions
            .and_then(|d| d.get(a))
            .map_or(1.0, |f| f.sigma.max(1e-6))
    }

    /// Path beside a model in `model_dir`.
    pub fn path(model_dir: &Path) -> PathBuf {
        model_dir.join(DIRECTIONS_FILE)
    }

    /// Writes `attributes.json` into `model_dir` (atomically).
    pub fn save(&self, model_dir: &Path) -> Result<(), DirectionsError> {
        let json = serde_json::to_vec_pretty(self).expect("directions serialise");
        fsutil::write_bytes_atomic(&Self::path(model_dir), &json)?;
        Ok(())
    }

    /// Reads `attributes.json` from a model folder on disk or in memory; `Ok(None)` when
    /// the model has none.
    pub fn load_from(files: &crate::files::Files) -> Result<Option<Directions>, DirectionsError> {
        let path = files.path_of(DIRECTIONS_FILE);
        let Some(text) =
            files
                .read_if_present(DIRECTIONS_FILE)
                .map_err(|source| DirectionsError::Io {
                    path: path.clone(),
                    source,
                })?
        else {
            return Ok(None);
        };
        let d: Directions = fsutil::parse_json(&text, &path)?;
        d.validate(&path)?;
        Ok(Some(d))
    }

    fn validate(&self, path: &Path) -> Result<(), DirectionsError> {
        let bad = |message: String| DirectionsError::Invalid {
            path: path.to_path_buf(),
            message,
        };
        if self.format != DIRECTIONS_FORMAT {
            return Err(bad(format!(
                "format {:?}, expected {DIRECTIONS_FORMAT:?}",
                self.format
            )));
        }
        for f in &self.attributes {
            let name = f.attribute.name();
            if f.probe.weights.len() != self.components || f.direction.len() != self.components {
                return Err(bad(format!(
                    "attribute {name}: {} weights and {} direction values for {} components",
                    f.probe.weights.len(),
                    f.direction.len(),
                    self.components
                )));
            }
            let finite = f
                .probe
                .weights
                .iter()
                .chain(&f.direction)
                .chain(&f.quantiles)
                .chain([&f.mean, &f.sigma, &f.gain, &f.probe.intercept])
                .all(|v| v.is_finite());
            if !finite {
                return Err(bad(format!("attribute {name}: non-finite value")));
            }
            if f.sigma < 0.0 {
                return Err(bad(format!("attribute {name}: sigma {} < 0", f.sigma)));
            }
        }
        Ok(())
    }
}

/// `n` with the span of `others` projected out, normalised (zero if nothing is left).
fn conditional(n: &[f64], others: &[&Vec<f64>]) -> Vec<f64> {
    // Orthonormal basis of the others (Gram–Schmidt).
    let mut basis: Vec<Vec<f64>> = Vec::new();
    for o in others {
        let mut v = (*o).clone();
        for b in &basis {
            let d: f64 = v.iter().zip(b).map(|(x, y)| x * y).sum();
            v.iter_mut().zip(b).for_each(|(x, y)| *x -= d * y);
        }
        let l = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if l > 1e-12 {
            basis.push(v.into_iter().map(|x| x / l).collect());
        }
    }
    let mut v = n.to_vec();
    for b in &basis {
        let d: f64 = v.iter().zip(b).map(|(x, y)| x * y).sum();
        v.iter_mut().zip(b).for_each(|(x, y)| *x -= d * y);
    }
    let l = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    if l > 1e-12 {
        v.iter_mut().for_each(|x| *x /= l);
        v
    } else {
        vec![0.0; n.len()]
    }
}

/// The fit of one attribute over the samples where it is defined (None with fewer than
/// 10 such windows).
fn fit_one(a: Attribute, samples: &[Sample], recordings: &[u32], k: usize) -> Option<AttributeFit> {
    let used: Vec<&Sample> = samples
        .iter()
        .filter(|s| s.values[a.index()].is_some_and(f64::is_finite))
        .collect();
    if used.len() < 10 || k == 0 {
        return None;
    }
    let y: Vec<f64> = used
        .iter()
        .map(|s| s.values[a.index()].unwrap_or(0.0))
        .collect();
    let n = y.len();
    let mean = y.iter().sum::<f64>() / n as f64;
    let var = y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n as f64 - 1.0).max(1.0);
    let sorted = crate::dataset::stats::Sorted::new(y.clone());
    let quantiles = QUANTILES.iter().map(|q| sorted.quantile(*q)).collect();
    let fold = |s: &Sample| {
        recordings
            .iter()
            .position(|r| *r == s.recording_id)
            .unwrap_or(0)
            % FOLDS
    };
    let folds = recordings.len().clamp(1, FOLDS);
    // Cross-validated R² per λ: held-out predictions of every fold.
    let mut best = (f64::NEG_INFINITY, LAMBDAS[0]);
    for &lambda in &LAMBDAS {
        let mut sse = 0.0;
        let mut sst = 0.0;
        for f in 0..folds {
            let train: Vec<usize> = (0..n).filter(|&i| fold(used[i]) != f).collect();
            let test: Vec<usize> = (0..n).filter(|&i| fold(used[i]) == f).collect();
            if train.len() < 10 || test.is_empty() {
                continue;
            }
            let (w, b) = ridge(&used, &y, &train, k, lambda);
            let m = train.iter().map(|&i| y[i]).sum::<f64>() / train.len() as f64;
            for &i in &test {
                let p = b + dot(&w, &used[i].coords);
                sse += (y[i] - p).powi(2);
                sst += (y[i] - m).powi(2);
            }
        }
        let r2 = if sst > 0.0 { 1.0 - sse / sst } else { 0.0 };
        if r2 > best.0 {
            best = (r2, lambda);
        }
    }
    let all: Vec<usize> = (0..n).collect();
    let (weights, intercept) = ridge(&used, &y, &all, k, best.1);
    let sse: f64 = (0..n)
        .map(|i| (y[i] - intercept - dot(&weights, &used[i].coords)).powi(2))
        .sum();
    let sst: f64 = y.iter().map(|v| (v - mean).powi(2)).sum();
    Some(AttributeFit {
        attribute: a,
        unit: a.unit().to_string(),
        windows: n,
        mean,
        sigma: var.sqrt(),
        quantiles,
        probe: Probe {
            weights,
            intercept,
            lambda: best.1,
            r2_cv: if best.0.is_finite() { best.0 } else { 0.0 },
            r2_fit: if sst > 0.0 { 1.0 - sse / sst } else { 0.0 },
        },
        direction: vec![0.0; k],
        gain: 0.0,
        linear: false,
    })
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Ridge regression on the rows `rows`: weights and intercept (the intercept unpenalised).
fn ridge(s: &[&Sample], y: &[f64], rows: &[usize], k: usize, lambda: f64) -> (Vec<f64>, f64) {
    let n = rows.len() as f64;
    let mut xm = vec![0.0; k];
    let mut ym = 0.0;
    for &i in rows {
        xm.iter_mut().zip(&s[i].coords).for_each(|(m, v)| *m += v);
        ym += y[i];
    }
    xm.iter_mut().for_each(|m| *m /= n);
    ym /= n;
    let mut a = DMatrix::<f64>::zeros(k, k);
    let mut r = DVector::<f64>::zeros(k);
    for &i in rows {
        let x: Vec<f64> = s[i].coords.iter().zip(&xm).map(|(v, m)| v - m).collect();
        for p in 0..k {
            r[p] += x[p] * (y[i] - ym);
            for q in p..k {
                a[(p, q)] += x[p] * x[q];
            }
        }
    }
    for p in 0..k {
        for q in 0..p {
            a[(p, q)] = a[(q, p)];
        }
        a[(p, p)] += lambda * n;
    }
    let w = a
        .cholesky()
        .map(|c| c.solve(&r))
        .unwrap_or_else(|| DVector::zeros(k));
    let w: Vec<f64> = w.iter().copied().collect();
    let b = ym - dot(&w, &xm);
    (w, b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_distr::StandardNormal;

    /// Speed linear in coordinate 0 and 1, decel in 1 and 2 (they share coordinate 1),
    /// offset pure noise: the probes find the lines, the conditional direction of speed
    /// leaves decel unmoved, and the noise attribute is not linear.
    #[test]
    fn probes_find_lines_and_directions_are_conditional() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let samples: Vec<Sample> = (0..3000)
            .map(|i| {
                let c: Vec<f64> = (0..6).map(|_| rng.sample(StandardNormal)).collect();
                let e: f64 = rng.sample(StandardNormal);
                let noise: f64 = rng.sample(StandardNormal);
                Sample {
                    values: [
                        Some(6.0 + 1.5 * c[0] + 1.0 * c[1] + 0.05 * e),
                        Some(noise),
                        if i % 3 == 0 {
                            None
                        } else {
                            Some(4.0 - 2.0 * c[3])
                        },
                        Some(1.0 + 0.5 * c[1] + 0.5 * c[2]),
                        Some(0.5 * c[4] + 0.1 * c[0]),
                    ],
                    coords: c,
                    recording_id: (i % 7) as u32,
                }
            })
            .collect();
        let d = Directions::fit(&samples);
        assert_eq!(d.attributes.len(), 5);
        let speed = d.get(Attribute::Speed).unwrap();
        assert!(
            speed.probe.r2_cv > 0.99 && speed.linear,
            "{:?}",
            speed.probe
        );
        assert!((speed.probe.weights[0] - 1.5).abs() < 0.02);
        assert!((speed.sigma - (1.5f64.powi(2) + 1.0).sqrt()).abs() < 0.1);
        let offset = d.get(Attribute::Offset).unwrap();
        assert!(
            offset.probe.r2_cv < 0.05 && !offset.linear,
            "{:?}",
            offset.probe
        );
        assert_eq!(d.get(Attribute::Arrival).unwrap().windows, 2000);
        // Moving along speed's direction moves decel (and the others) by ~0.
        let decel = d.get(Attribute::Decel).unwrap();
        let cross: f64 = dot(&speed.direction, &decel.probe.weights);
        assert!(cross.abs() < 1e-9, "{cross}");
        assert!(speed.gain > 1.0, "{}", speed.gain);
        // Saved, read back; a wrong length is named.
        let dir = tempfile::tempdir().unwrap();
        d.save(dir.path()).unwrap();
        let files = crate::files::Files::dir(dir.path());
        let back = Directions::load_from(&files).unwrap().unwrap();
        // JSON floats round-trip to one ulp (ARCHITECTURE.md, "JSON floats").
        for (a, b) in back.attributes.iter().zip(&d.attributes) {
            assert_eq!(
                (a.attribute, a.windows, a.linear),
                (b.attribute, b.windows, b.linear)
            );
            for (x, y) in a.direction.iter().zip(&b.direction) {
                assert!((x - y).abs() < 1e-15, "{x} {y}");
            }
        }
        let mut bad = d.clone();
        bad.attributes[3].direction.pop();
        bad.save(dir.path()).unwrap();
        let e = Directions::load_from(&files).unwrap_err().to_string();
        assert!(
            e.contains("attributes.json") && e.contains("attribute decel"),
            "{e}"
        );
    }
}
