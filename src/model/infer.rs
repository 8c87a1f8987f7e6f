//! Inference: a loaded model's `encode` (window → latent) and `decode` (latent →
//! reconstruction), single and batched. A reconstruction always carries positions and
//! the KBM states and controls: from finite differences for `ae`, from the RK4
//! integration for `action`, directly from the outputs for PITA.

use std::path::Path;

use burn::prelude::*;

use super::config::input_rows;
use super::io::{self, ModelCard, ModelIoError};
use super::latent::LatentSpace;
use super::net::DenseMlp;
use super::{Autoencoder, ModelConfig, Variant};
use crate::dataset::windows::Window;
use crate::kbm::{invert_positions, rollout, Control, State};

/// Why an encode or decode call was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InferError {
    #[error("window of {found} frames, the model takes {expected}")]
    WindowLength { found: usize, expected: usize },
    #[error("latent code of {found} values, the model has {expected}")]
    LatentLength { found: usize, expected: usize },
    #[error("window with a non-finite position at frame {frame}")]
    NonFinite { frame: usize },
    #[error("tensor read-back failed: {0}")]
    Tensor(String),
}

pub use crate::trajectory::Reconstruction;

/// Batches up to this size decode through [`DenseMlp`].
pub const DENSE_MAX_BATCH: usize = 8;

/// A model ready for inference on the plain (non-autodiff) CPU device.
#[derive(Debug)]
pub struct Model {
    pub net: Autoencoder,
    pub card: ModelCard,
    /// The PCA of its training latents (`latent.json`), when fitted.
    pub latent: Option<LatentSpace>,
    /// The attribute directions of that PCA (`attributes.json`), when fitted.
    pub directions: Option<super::directions::Directions>,
    device: Device,
    /// The decoder as plain numbers for single codes (None: burn's path only).
    dense: Option<DenseMlp>,
}

impl Model {
    /// Loads `dir` (model.safetensors + card.json, and latent.json when present).
    pub fn load(dir: &Path) -> Result<Model, ModelIoError> {
        Model::load_from(&crate::files::Files::dir(dir))
    }

    /// [`Model::load`] from a model folder on disk or in memory (the browser's bundle).
    pub fn load_from(files: &crate::files::Files) -> Result<Model, ModelIoError> {
        let device = Device::flex();
        let (net, card) = io::load_from(files, &device)?;
        let mut m = Model::on_device(net, card, device);
        m.latent = LatentSpace::load_from(files)?;
        m.directions = super::directions::Directions::load_from(files)?;
        Ok(m)
    }

    /// A network already on the plain inference device, with its dense decoder copy.
    fn on_device(net: Autoencoder, card: ModelCard, device: Device) -> Model {
        let dense = DenseMlp::from_mlp(&net.decoder).ok();
        Model {
            net,
            card,
            latent: None,
            directions: None,
            device,
            dense,
        }
    }

    /// Loads the full-precision (f32) checkpoint of a training run in `dir`, with the
    /// card beside it when there is one: to evaluate a paused run, or to measure what the
    /// f16 model file costs.
    pub fn load_checkpoint(dir: &Path) -> Result<Model, ModelIoError> {
        let device = Device::flex();
        let (net, _, state) = io::load_checkpoint(dir, &device)?;
        let mut card = match io::read_card(dir) {
            Ok(c) => c,
            Err(_) => ModelCard::new(state.config.clone()),
        };
        card.config = state.config;
        let mut m = Model::on_device(net, card, device);
        m.latent = LatentSpace::load(dir)?;
        m.directions = super::directions::Directions::load_from(&crate::files::Files::dir(dir))?;
        Ok(m)
    }

    /// Wraps a network (e.g. one just trained) for inference.
    pub fn from_net(net: &Autoencoder, card: ModelCard) -> Model {
        Model::on_device(net.valid(), card, Device::flex())
    }

    /// The model's configuration.
    pub fn config(&self) -> &ModelConfig {
        &self.card.config
    }

    /// Latent codes of windows of the model's length T, \[n\]\[latent\].
    pub fn encode_batch(&self, windows: &[&Window]) -> Result<Vec<Vec<f32>>, InferError> {
        let cfg = self.config();
        let t = cfg.t;
        for w in windows {
            if w.xy.len() != t {
                return Err(InferError::WindowLength {
                    found: w.xy.len(),
                    expected: t,
                });
            }
            if let Some(frame) =
                w.xy.iter()
                    .position(|p| !(p[0].is_finite() && p[1].is_finite()))
            {
                return Err(InferError::NonFinite { frame });
            }
        }
        let data = input_rows(windows.iter().copied(), cfg);
        let x = Tensor::<2>::from_data(TensorData::new(data, [windows.len(), 2 * t]), &self.device);
        let z = self.net.encode(x);
        let flat = z
            .into_data()
            .try_into_vec::<f32>()
            .map_err(|e| InferError::Tensor(format!("{e:?}")))?;
        Ok(flat.chunks(cfg.latent).map(<[f32]>::to_vec).collect())
    }

    /// Latent code of one window.
    pub fn encode(&self, w: &Window) -> Result<Vec<f32>, InferError> {
        Ok(self.encode_batch(&[w])?.remove(0))
    }

    /// Reconstructions of latent codes, one per code. A few codes go through the
    /// single-vector path ([`DenseMlp`]), larger batches through burn's matrix kernels.
    pub fn decode_batch(&self, latents: &[Vec<f32>]) -> Result<Vec<Reconstruction>, InferError> {
        let cfg = self.config();
        let l = cfg.latent;
        if let Some(bad) = latents.iter().find(|z| z.len() != l) {
            return Err(InferError::LatentLength {
                found: bad.len(),
                expected: l,
            });
        }
        let raw = self.decode_raw(latents)?;
        let width = cfg.variant.output_dim(cfg.t);
        Ok(raw
            .chunks(width)
            .map(|r| reconstruction_from_outputs(cfg, r))
            .collect())
    }

    /// The decoder's raw (normalised) outputs, [n × output_dim] row-major.
    pub fn decode_raw(&self, latents: &[Vec<f32>]) -> Result<Vec<f32>, InferError> {
        let n = latents.len();
        if let Some(dense) = self.dense.as_ref().filter(|_| n <= DENSE_MAX_BATCH) {
            return Ok(latents
                .iter()
                .flat_map(|z| {
                    let out = dense.forward(z);
                    match &self.net.head {
                        Some(h) => h.expand(&out),
                        None => out,
                    }
                })
                .collect());
        }
        let z = Tensor::<2>::from_data(
            TensorData::new(latents.concat(), [n, self.config().latent]),
            &self.device,
        );
        self.net
            .decode(z)
            .into_data()
            .try_into_vec::<f32>()
            .map_err(|e| InferError::Tensor(format!("{e:?}")))
    }

    /// Reconstruction of one latent code.
    pub fn decode(&self, z: &[f32]) -> Result<Reconstruction, InferError> {
        Ok(self.decode_batch(&[z.to_vec()])?.remove(0))
    }

    /// Encodes and decodes windows in batches of `batch`: the model's reconstruction of each.
    pub fn reconstruct(
        &self,
        windows: &[&Window],
        batch: usize,
    ) -> Result<Vec<Reconstruction>, InferError> {
        let mut out = Vec::with_capacity(windows.len());
        for chunk in windows.chunks(batch.max(1)) {
            let z = self.encode_batch(chunk)?;
            out.extend(self.decode_batch(&z)?);
        }
        Ok(out)
    }
}

/// Root-mean-square position error (m) over all frames of `windows` against their
/// reconstructions (the paper's reconstruction RMSE).
pub fn position_rmse(windows: &[&Window], recs: &[Reconstruction]) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for (w, r) in windows.iter().zip(recs) {
        for (p, q) in w.xy.iter().zip(&r.xy) {
            sum += (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
            n += 1;
        }
    }
    (sum / n.max(1) as f64).sqrt()
}

/// A reconstruction from one sample's raw decoder outputs (layouts of
/// [`super::loss::decode_outputs`]), in f64: `ae` positions with states and controls from
/// finite differences, `action` the KBM integrated by RK4 from its initial state and
/// controls, PITA its states and controls as output.
pub fn reconstruction_from_outputs(cfg: &ModelConfig, raw: &[f32]) -> Reconstruction {
    let t = cfg.t;
    let n = &cfg.norm;
    let at = |i: usize, scale: f64| raw[i] as f64 * scale;
    match cfg.variant {
        Variant::Ae => {
            let xy: Vec<[f64; 2]> = (0..t)
                .map(|k| [at(k, n.position), at(t + k, n.position)])
                .collect();
            let sc = invert_positions(&xy, cfg.dt);
            Reconstruction {
                xy,
                states: sc.states,
                controls: sc.controls,
            }
        }
        Variant::Action => {
            let s0 = State {
                x: at(0, n.position),
                y: at(1, n.position),
                theta: at(2, n.heading),
                v: at(3, n.speed),
            };
            let controls: Vec<Control> = (0..t)
                .map(|k| Control {
                    kappa: at(4 + k, n.curvature),
                    a: at(4 + t + k, n.acceleration),
                })
                .collect();
            let states = rollout(s0, &controls[..t.saturating_sub(1)], cfg.dt);
            Reconstruction {
                xy: states.iter().map(|s| [s.x, s.y]).collect(),
                states,
                controls,
            }
        }
        Variant::PitaRec | Variant::PitaPhy => {
            let states: Vec<State> = (0..t)
                .map(|k| State {
                    x: at(k, n.position),
                    y: at(t + k, n.position),
                    theta: at(2 * t + k, n.heading),
                    v: at(3 * t + k, n.speed),
                })
                .collect();
            Reconstruction {
                xy: states.iter().map(|s| [s.x, s.y]).collect(),
                states,
                controls: (0..t)
                    .map(|k| Control {
                        kappa: at(4 * t + k, n.curvature),
                        a: at(5 * t + k, n.acceleration),
                    })
                    .collect(),
            }
        }
    }
}
