//! The latent space a designer edits: a PCA of the training latents stored with each model
//! (`latent.json`), slider coordinates along its top components in units of σ, sampling from
//! the fitted Gaussian, and interpolation between two codes.
//!
//! Sliders start at the encoded trajectory's own coordinates, and moving them moves the code
//! only inside the spanned subspace: `z = z₀ + Σᵢ (sᵢ − s₀ᵢ) σᵢ cᵢ`. The part of `z₀` outside
//! the top components (its detail) is kept, so a slider at its start value decodes exactly the
//! encoded trajectory.

use std::path::{Path, PathBuf};

use nalgebra::{DMatrix, SymmetricEigen};
use rand::Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use crate::fsutil::{self, WriteError};

/// Format tag of `latent.json`.
pub const LATENT_FORMAT: &str = "pita-latent/1";
/// File name of the PCA beside a model's weights.
pub const LATENT_FILE: &str = "latent.json";
/// Components stored per model (sampling uses all of them, sliders the first k).
pub const STORED_COMPONENTS: usize = 32;
/// Sliders shown by default.
pub const DEFAULT_SLIDERS: usize = 8;

/// Why a PCA could not be fitted, read or used.
#[derive(Debug, thiserror::Error)]
pub enum LatentError {
    #[error("need at least 2 latent codes to fit a PCA, got {0}")]
    TooFew(usize),
    #[error("latent code {index} has {found} values, expected {expected}")]
    Length {
        index: usize,
        found: usize,
        expected: usize,
    },
    #[error("latent code {index} has a non-finite value at {dim}")]
    NonFinite { index: usize, dim: usize },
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
    /// `index` counts from 0; the message counts from 1, as the app and the CLI do.
    #[error("slider {} out of range: the PCA has {available} components (1..={available})", .index + 1)]
    Slider { index: usize, available: usize },
}

/// What the PCA was fitted on (for the record).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitInfo {
    /// Number of latent codes (training windows).
    pub codes: usize,
    /// Recordings the windows came from.
    pub recordings: Vec<u32>,
    /// Window stride (frames).
    pub stride: usize,
}

/// A PCA of a model's latent codes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LatentSpace {
    pub format: String,
    /// Latent dimension.
    pub dim: usize,
    pub mean: Vec<f64>,
    /// Unit principal directions, largest variance first, each of `dim` values.
    pub components: Vec<Vec<f64>>,
    /// Standard deviation of the codes along each component.
    pub sigma: Vec<f64>,
    /// Standard deviation per dimension of what the stored components leave out
    /// (isotropic), used when sampling.
    pub residual_sigma: f64,
    /// Fraction of the total variance each stored component explains.
    pub explained: Vec<f64>,
    pub fit: FitInfo,
    /// Coordinates (σ units, all stored components) of training codes spread evenly over
    /// the training windows: what [`LatentSpace::sample`] draws around. Empty in files
    /// written before them: sampling then draws the fitted Gaussian.
    #[serde(default)]
    pub anchors: Vec<Vec<f32>>,
    /// Kernel width (σ units, per component) of the draws around an anchor.
    #[serde(default = "default_bandwidth")]
    pub anchor_bandwidth: f64,
}

/// Training codes kept as sampling anchors.
pub const ANCHORS: usize = 1000;

/// The default kernel width of [`LatentSpace::sample`] (σ units).
pub const ANCHOR_BANDWIDTH: f64 = 0.2;

fn default_bandwidth() -> f64 {
    ANCHOR_BANDWIDTH
}

impl LatentSpace {
    /// Fits the PCA of `codes` (all of one length), keeping up to `keep` components.
    pub fn fit(codes: &[Vec<f32>], keep: usize, fit: FitInfo) -> Result<LatentSpace, LatentError> {
        let n = codes.len();
        if n < 2 {
            return Err(LatentError::TooFew(n));
        }
        let dim = codes[0].len();
        for (index, z) in codes.iter().enumerate() {
            if z.len() != dim {
                return Err(LatentError::Length {
                    index,
                    found: z.len(),
                    expected: dim,
                });
            }
            if let Some(d) = z.iter().position(|v| !v.is_finite()) {
                return Err(LatentError::NonFinite { index, dim: d });
            }
        }
        let mut mean = vec![0.0f64; dim];
        for z in codes {
            for (m, v) in mean.iter_mut().zip(z) {
                *m += *v as f64;
            }
        }
        mean.iter_mut().for_each(|m| *m /= n as f64);
        // Covariance as Xᵀ X of the centred codes (n × dim), by nalgebra's matrix product.
        let x = DMatrix::<f64>::from_fn(n, dim, |i, j| codes[i][j] as f64 - mean[j]);
        let cov = (x.transpose() * &x) / (n as f64 - 1.0);
        let total: f64 = cov.trace();
        let eig = SymmetricEigen::new(cov);
        let mut order: Vec<usize> = (0..dim).collect();
        order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        let keep = keep.min(dim);
        let mut components = Vec::with_capacity(keep);
        let mut sigma = Vec::with_capacity(keep);
        let mut explained = Vec::with_capacity(keep);
        let mut kept_var = 0.0;
        for &k in order.iter().take(keep) {
            let var = eig.eigenvalues[k].max(0.0);
            let mut c: Vec<f64> = eig.eigenvectors.column(k).iter().copied().collect();
            // Sign convention: the largest entry positive, so refits agree.
            let big = c
                .iter()
                .copied()
                .max_by(|a, b| a.abs().total_cmp(&b.abs()))
                .unwrap_or(1.0);
            if big < 0.0 {
                c.iter_mut().for_each(|v| *v = -*v);
            }
            components.push(c);
            sigma.push(var.sqrt());
            explained.push(if total > 0.0 { var / total } else { 0.0 });
            kept_var += var;
        }
        let rest = dim.saturating_sub(keep).max(1) as f64;
        let residual_sigma = ((total - kept_var).max(0.0) / rest).sqrt();

        let mut space = LatentSpace {
            format: LATENT_FORMAT.to_string(),
            dim,
            mean,
            components,
            sigma,
            residual_sigma,
            explained,
            fit,
            anchors: Vec::new(),
            anchor_bandwidth: ANCHOR_BANDWIDTH,
        };
        let m = n.min(ANCHORS);
        let k = space.k();
        space.anchors = (0..m)
            .map(|i| {
                let c = space.coords(&codes[i * n / m], k);
                c.into_iter().map(|v| v as f32).collect()
            })
            .collect();
        Ok(space)
    }

    /// Number of stored components.
    pub fn k(&self) -> usize {
        self.components.len()
    }

    /// Coordinates of `z` along the first `k` components, in units of σ (0 = the mean).
    pub fn coords(&self, z: &[f32], k: usize) -> Vec<f64> {
        self.components
            .iter()
            .zip(&self.sigma)
            .take(k)
            .map(|(c, s)| {
                let dot: f64 = c
                    .iter()
                    .zip(z.iter().zip(&self.mean))
                    .map(|(ci, (zi, mi))| ci * (*zi as f64 - mi))
                    .sum();
                if *s > 0.0 {
                    dot / s
                } else {
                    0.0
                }
            })
            .collect()
    }

    /// `base` moved by `delta` (σ units) along the first `delta.len()` components.
    pub fn shift(&self, base: &[f32], delta: &[f64]) -> Vec<f32> {
        let mut z: Vec<f64> = base.iter().map(|v| *v as f64).collect();
        for ((c, s), d) in self.components.iter().zip(&self.sigma).zip(delta) {
            if *d == 0.0 {
                continue;
            }
            for (zi, ci) in z.iter_mut().zip(c) {
                *zi += d * s * ci;
            }
        }
        z.into_iter().map(|v| v as f32).collect()
    }

    /// A code drawn from the codes' distribution. With anchors (files from this version
    /// on): a kernel density estimate over the training codes — a random anchor, moved by
    /// N(0, bandwidth²) σ along every stored component — so draws stay where the decoder
    /// has seen codes (the fitted Gaussian puts many where it has not, and those decode
    /// 3× rougher: models/README.md). Without: the fitted Gaussian, the stored components
    /// at their σ and the rest isotropic at the residual σ.
    pub fn sample(&self, rng: &mut impl Rng) -> Vec<f32> {
        if !self.anchors.is_empty() {
            let a = &self.anchors[rng.gen_range(0..self.anchors.len())];
            let mut z = self.mean.clone();
            for ((c, s), ak) in self.components.iter().zip(&self.sigma).zip(a) {
                let e: f64 = rng.sample(StandardNormal);
                let t = (*ak as f64 + self.anchor_bandwidth * e) * s;
                z.iter_mut().zip(c).for_each(|(zi, ci)| *zi += t * ci);
            }
            return z.into_iter().map(|v| v as f32).collect();
        }
        self.sample_gaussian(rng)
    }

    /// A code drawn from the fitted Gaussian: the stored components at their σ, the rest
    /// isotropic at the residual σ (projected off the stored components).
    pub fn sample_gaussian(&self, rng: &mut impl Rng) -> Vec<f32> {
        let mut noise: Vec<f64> = (0..self.dim)
            .map(|_| rng.sample::<f64, _>(StandardNormal) * self.residual_sigma)
            .collect();
        for c in &self.components {
            let dot: f64 = noise.iter().zip(c).map(|(a, b)| a * b).sum();
            noise.iter_mut().zip(c).for_each(|(a, b)| *a -= dot * b);
        }
        let mut z: Vec<f64> = self.mean.iter().zip(&noise).map(|(m, e)| m + e).collect();
        for (c, s) in self.components.iter().zip(&self.sigma) {
            let e: f64 = rng.sample(StandardNormal);
            z.iter_mut().zip(c).for_each(|(zi, ci)| *zi += e * s * ci);
        }
        z.into_iter().map(|v| v as f32).collect()
    }

    /// Path of the PCA beside a model in `model_dir`.
    pub fn path(model_dir: &Path) -> PathBuf {
        model_dir.join(LATENT_FILE)
    }

    /// Writes `latent.json` into `model_dir` (atomically).
    pub fn save(&self, model_dir: &Path) -> Result<(), LatentError> {
        let json = serde_json::to_vec(self).expect("latent space serialises");
        fsutil::write_bytes_atomic(&Self::path(model_dir), &json)?;
        Ok(())
    }

    /// Reads `latent.json` from `model_dir`; `Ok(None)` when the model has none.
    pub fn load(model_dir: &Path) -> Result<Option<LatentSpace>, LatentError> {
        LatentSpace::load_from(&crate::files::Files::dir(model_dir))
    }

    /// [`LatentSpace::load`] from a model folder on disk or in memory.
    pub fn load_from(files: &crate::files::Files) -> Result<Option<LatentSpace>, LatentError> {
        let path = files.path_of(LATENT_FILE);
        let Some(text) = files
            .read_if_present(LATENT_FILE)
            .map_err(|source| LatentError::Io {
                path: path.clone(),
                source,
            })?
        else {
            return Ok(None);
        };
        let space: LatentSpace = fsutil::parse_json(&text, &path)?;
        space.validate(&path)?;
        Ok(Some(space))
    }

    fn validate(&self, path: &Path) -> Result<(), LatentError> {
        let bad = |message: String| LatentError::Invalid {
            path: path.to_path_buf(),
            message,
        };
        if self.format != LATENT_FORMAT {
            return Err(bad(format!(
                "format {:?}, expected {LATENT_FORMAT:?}",
                self.format
            )));
        }
        if self.mean.len() != self.dim {
            return Err(bad(format!(
                "mean has {} values, dim is {}",
                self.mean.len(),
                self.dim
            )));
        }
        if self.sigma.len() != self.components.len() {
            return Err(bad(format!(
                "{} sigmas for {} components",
                self.sigma.len(),
                self.components.len()
            )));
        }
        if let Some(i) = self.components.iter().position(|c| c.len() != self.dim) {
            return Err(bad(format!("component {i} is not of length {}", self.dim)));
        }
        if let Some(i) = self
            .anchors
            .iter()
            .position(|a| a.len() != self.components.len())
        {
            return Err(bad(format!(
                "anchor {i} has {} coordinates for {} components",
                self.anchors[i].len(),
                self.components.len()
            )));
        }
        if !(self.anchor_bandwidth.is_finite() && self.anchor_bandwidth >= 0.0) {
            return Err(bad(format!(
                "anchor_bandwidth {} (a width ≥ 0 in σ units)",
                self.anchor_bandwidth
            )));
        }
        let finite = self.mean.iter().chain(&self.sigma).all(|v| v.is_finite())
            && self.anchors.iter().flatten().all(|v| v.is_finite())
            && self.components.iter().flatten().all(|v| v.is_finite())
            && self.residual_sigma.is_finite();
        if !finite {
            return Err(bad("non-finite value".into()));
        }
        Ok(())
    }
}

/// Slider state of one edit: the encoded code, its own coordinates, and where the sliders
/// are now (all in σ units along the first k components).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sliders {
    /// The encoded trajectory's code.
    pub base: Vec<f32>,
    /// Its coordinates: the sliders' reset positions.
    pub start: Vec<f64>,
    /// The sliders now.
    pub values: Vec<f64>,
}

impl Sliders {
    /// Sliders over the first `k` components, starting at `base`'s coordinates.
    pub fn new(space: &LatentSpace, base: Vec<f32>, k: usize) -> Sliders {
        let start = space.coords(&base, k.min(space.k()));
        Sliders {
            values: start.clone(),
            start,
            base,
        }
    }

    /// Sets slider `index` (0-based) to `value` σ.
    pub fn set(&mut self, index: usize, value: f64) -> Result<(), LatentError> {
        let available = self.values.len();
        let slot = self
            .values
            .get_mut(index)
            .ok_or(LatentError::Slider { index, available })?;
        *slot = value;
        Ok(())
    }

    /// Back to the encoded trajectory.
    pub fn reset(&mut self) {
        self.values.clone_from(&self.start);
    }

    /// How far the sliders are from their start (σ units, per slider).
    pub fn delta(&self) -> Vec<f64> {
        self.values
            .iter()
            .zip(&self.start)
            .map(|(v, s)| v - s)
            .collect()
    }

    /// The code the sliders stand for.
    pub fn latent(&self, space: &LatentSpace) -> Vec<f32> {
        space.shift(&self.base, &self.delta())
    }
}

/// The code a fraction `t` of the way from `a` to `b` (linear; `t` = 0 gives `a`).
pub fn interpolate(a: &[f32], b: &[f32], t: f64) -> Vec<f32> {
    a.iter()
        .zip(b)
        .map(|(x, y)| (*x as f64 + t * (*y as f64 - *x as f64)) as f32)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn info() -> FitInfo {
        FitInfo {
            codes: 0,
            recordings: vec![],
            stride: 1,
        }
    }

    /// Codes spread 3:1 along two known orthogonal directions in 4-D.
    fn codes() -> Vec<Vec<f32>> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let u = [0.6, 0.8, 0.0, 0.0];
        let w = [0.0, 0.0, 0.8, -0.6];
        (0..4000)
            .map(|_| {
                let a: f64 = rng.sample::<f64, _>(StandardNormal) * 3.0;
                let b: f64 = rng.sample::<f64, _>(StandardNormal);
                (0..4).map(|i| (1.0 + a * u[i] + b * w[i]) as f32).collect()
            })
            .collect()
    }

    #[test]
    fn pca_finds_the_directions_and_sliders_round_trip() {
        let space = LatentSpace::fit(&codes(), 2, info()).unwrap();
        assert!((space.sigma[0] - 3.0).abs() < 0.15, "{:?}", space.sigma);
        assert!((space.sigma[1] - 1.0).abs() < 0.05, "{:?}", space.sigma);
        let c0 = &space.components[0];
        assert!(
            (c0[0] - 0.6).abs() < 0.02 && (c0[1] - 0.8).abs() < 0.02,
            "{c0:?}"
        );
        assert!(space.residual_sigma < 1e-3);
        assert!((space.explained[0] - 0.9).abs() < 0.02);

        let base = vec![1.0f32 + 0.6 * 3.0, 1.0 + 0.8 * 3.0, 1.0, 1.0];
        let mut s = Sliders::new(&space, base.clone(), 2);
        assert!((s.start[0] - 1.0).abs() < 0.06, "{:?}", s.start);
        assert_eq!(s.latent(&space), base, "sliders at start decode the base");
        s.set(0, s.start[0] + 1.0).unwrap();
        let z = s.latent(&space);
        let moved = ((z[0] - base[0]).powi(2) + (z[1] - base[1]).powi(2)).sqrt();
        assert!((moved as f64 - space.sigma[0]).abs() < 1e-4);
        assert!((space.coords(&z, 1)[0] - s.values[0]).abs() < 1e-4);
        assert!(s.set(5, 0.0).is_err());
        s.reset();
        assert_eq!(s.latent(&space), base);
    }

    #[test]
    fn samples_follow_the_fit() {
        let mut space = LatentSpace::fit(&codes(), 1, info()).unwrap();
        space.anchors.clear(); // the fitted Gaussian
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let samples: Vec<Vec<f32>> = (0..4000).map(|_| space.sample(&mut rng)).collect();
        let refit = LatentSpace::fit(&samples, 2, info()).unwrap();
        assert!((refit.sigma[0] - space.sigma[0]).abs() < 0.15);
        // The dropped second direction comes back as isotropic residual spread.
        assert!(
            refit.sigma[1] > 0.3 && refit.sigma[1] < 0.9,
            "{:?}",
            refit.sigma
        );
        assert_eq!(interpolate(&[0.0, 2.0], &[2.0, 4.0], 0.5), vec![1.0, 3.0]);
    }

    #[test]
    fn draws_stay_near_the_training_codes() {
        // Codes in two clusters along the first axis, ±3 apart: the Gaussian fitted to
        // them puts most draws in the empty middle, the anchored draws stay in the
        // clusters, as often in one as in the other.
        let codes: Vec<Vec<f32>> = (0..400)
            .map(|i| {
                let side = if i % 2 == 0 { 3.0 } else { -3.0 };
                let j = (i / 2) as f32 / 200.0 - 0.5;
                vec![side + 0.2 * j, 0.3 * j, 0.0]
            })
            .collect();
        let space = LatentSpace::fit(&codes, 2, info()).unwrap();
        assert_eq!(space.anchors.len(), 400.min(ANCHORS));
        assert_eq!(space.anchors[0].len(), 2);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        // Kernel width 0.2 σ ≈ 0.6 along the first axis (σ ≈ 3).
        let near = |z: &[f32]| (z[0].abs() - 3.0).abs() < 1.5;
        let anchored: Vec<Vec<f32>> = (0..2000).map(|_| space.sample(&mut rng)).collect();
        let share = anchored.iter().filter(|z| near(z)).count() as f64 / 2000.0;
        assert!(share > 0.97, "{share}");
        let right = anchored.iter().filter(|z| z[0] > 0.0).count() as f64 / 2000.0;
        assert!((right - 0.5).abs() < 0.05, "{right}");
        let gauss = (0..2000)
            .filter(|_| near(&space.sample_gaussian(&mut rng)))
            .count() as f64
            / 2000.0;
        assert!(gauss < 0.6, "the fitted Gaussian: {gauss}");
        // Saved and read back with its anchors; a wrong anchor length is named.
        let dir = tempfile::tempdir().unwrap();
        space.save(dir.path()).unwrap();
        let back = LatentSpace::load(dir.path()).unwrap().unwrap();
        assert_eq!(back.anchors, space.anchors);
        let mut bad = space.clone();
        bad.anchors[3].pop();
        bad.save(dir.path()).unwrap();
        let e = LatentSpace::load(dir.path()).unwrap_err().to_string();
        assert!(e.contains("anchor 3 has 1 coordinates"), "{e}");
    }

    #[test]
    fn bad_files_name_themselves() {
        let dir = tempfile::tempdir().unwrap();
        assert!(LatentSpace::load(dir.path()).unwrap().is_none());
        std::fs::write(dir.path().join(LATENT_FILE), "{\"format\": 3").unwrap();
        let e = LatentSpace::load(dir.path()).unwrap_err().to_string();
        assert!(e.contains("latent.json") && e.contains("line 1"), "{e}");
        let mut space = LatentSpace::fit(&codes(), 2, info()).unwrap();
        space.mean.pop();
        space.save(dir.path()).unwrap();
        let e = LatentSpace::load(dir.path()).unwrap_err().to_string();
        assert!(e.contains("mean has 3 values"), "{e}");
        assert!(LatentSpace::fit(&codes()[..1], 2, info()).is_err());
    }
}
