//! Inference: a loaded model's `encode` (window → latent) and `decode` (latent →
//! reconstruction), single and batched. A reconstruction always carries positions and
//! the KBM states and controls: from finite differences for `ae`, from the RK4
//! integration for `action`, directly from the outputs for PITA.

use std::path::Path;

use burn::prelude::*;

use super::io::{self, ModelCard, ModelIoError};
use super::loss::decode_outputs;
use super::train::input_rows;
use super::{Autoencoder, ModelConfig, Variant};
use crate::dataset::windows::Window;
use crate::kbm::{invert_positions, Control, State};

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

/// A decoded trajectory in the window frame (origin at the start, heading +x), SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct Reconstruction {
    pub xy: Vec<[f64; 2]>,
    pub states: Vec<State>,
    pub controls: Vec<Control>,
}

/// A model ready for inference on the plain (non-autodiff) CPU device.
#[derive(Debug)]
pub struct Model {
    pub net: Autoencoder,
    pub card: ModelCard,
    device: Device,
}

impl Model {
    /// Loads `dir` (model.safetensors + card.json).
    pub fn load(dir: &Path) -> Result<Model, ModelIoError> {
        let device = Device::flex();
        let (net, card) = io::load(dir, &device)?;
        Ok(Model { net, card, device })
    }

    /// Wraps a network (e.g. one just trained) for inference.
    pub fn from_net(net: &Autoencoder, card: ModelCard) -> Model {
        Model {
            net: net.valid(),
            card,
            device: Device::flex(),
        }
    }

    /// The model's configuration.
    pub fn config(&self) -> &ModelConfig {
        &self.card.config
    }

    /// Latent codes of windows of the model's length T, [n][latent].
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

    /// Reconstructions of latent codes, one per code.
    pub fn decode_batch(&self, latents: &[Vec<f32>]) -> Result<Vec<Reconstruction>, InferError> {
        let cfg = self.config();
        let (t, l) = (cfg.t, cfg.latent);
        if let Some(bad) = latents.iter().find(|z| z.len() != l) {
            return Err(InferError::LatentLength {
                found: bad.len(),
                expected: l,
            });
        }
        let n = latents.len();
        let z = Tensor::<2>::from_data(TensorData::new(latents.concat(), [n, l]), &self.device);
        let out = self.net.decode(z);
        let (x, y, tr) = decode_outputs(cfg, &out);
        let v = |t: Tensor<2>| {
            t.into_data()
                .try_into_vec::<f32>()
                .map_err(|e| InferError::Tensor(format!("{e:?}")))
        };
        let (xs, ys) = (v(x)?, v(y)?);
        let tr = match tr {
            Some(tr) => Some([v(tr.theta)?, v(tr.v)?, v(tr.kappa)?, v(tr.a)?]),
            None => None,
        };
        Ok((0..n)
            .map(|b| {
                let xy: Vec<[f64; 2]> = (0..t)
                    .map(|k| [xs[b * t + k] as f64, ys[b * t + k] as f64])
                    .collect();
                match (&tr, cfg.variant) {
                    (
                        Some([th, sp, ka, ac]),
                        Variant::Action | Variant::PitaRec | Variant::PitaPhy,
                    ) => {
                        let i = |k: usize| b * t + k;
                        Reconstruction {
                            states: (0..t)
                                .map(|k| State {
                                    x: xy[k][0],
                                    y: xy[k][1],
                                    theta: th[i(k)] as f64,
                                    v: sp[i(k)] as f64,
                                })
                                .collect(),
                            controls: (0..t)
                                .map(|k| Control {
                                    kappa: ka[i(k)] as f64,
                                    a: ac[i(k)] as f64,
                                })
                                .collect(),
                            xy,
                        }
                    }
                    _ => {
                        let sc = invert_positions(&xy, cfg.dt);
                        Reconstruction {
                            xy,
                            states: sc.states,
                            controls: sc.controls,
                        }
                    }
                }
            })
            .collect())
    }

    /// Reconstruction of one latent code.
    pub fn decode(&self, z: &[f32]) -> Result<Reconstruction, InferError> {
        Ok(self.decode_batch(&[z.to_vec()])?.remove(0))
    }
}
