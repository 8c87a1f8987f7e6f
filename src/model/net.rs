//! The networks: a plain MLP encoder and decoder (the paper's "traditional layout"),
//! ReLU between layers, linear output layers (GELU measured 1.4× slower to train on CPU).

use burn::nn::{Initializer, Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation;

/// A stack of linear layers with ReLU between them (none after the last).
#[derive(Module, Debug)]
pub struct Mlp {
    layers: Vec<Linear>,
}

impl Mlp {
    /// Layers `dims[0] → dims[1] → … → dims[n]` on `device`. Weights are He-initialised
    /// (normal, gain √2, keeping the activations' variance through the 12 ReLU layers;
    /// burn's default, PyTorch's, shrinks it sixfold per layer and left the paper-size
    /// models on a plateau that predicts the mean trajectory); the linear output layer
    /// uses gain 1.
    pub fn new(dims: &[usize], device: &Device) -> Mlp {
        let n = dims.len().saturating_sub(1);
        let layers = dims
            .windows(2)
            .enumerate()
            .map(|(i, w)| {
                let gain = if i + 1 < n {
                    std::f64::consts::SQRT_2
                } else {
                    1.0
                };
                LinearConfig::new(w[0], w[1])
                    .with_initializer(Initializer::KaimingNormal {
                        gain,
                        fan_out_only: false,
                    })
                    .init(device)
            })
            .collect();
        Mlp { layers }
    }

    /// [batch, dims[0]] → [batch, dims[n]].
    pub fn forward(&self, mut x: Tensor<2>) -> Tensor<2> {
        let n = self.layers.len();
        for (i, l) in self.layers.iter().enumerate() {
            x = l.forward(x);
            if i + 1 < n {
                x = activation::relu(x);
            }
        }
        x
    }

    /// Number of linear layers.
    pub fn depth(&self) -> usize {
        self.layers.len()
    }

    /// Each layer's weights ([in × out], row-major), dimensions [in, out] and biases, as f32.
    pub fn layer_weights(&self) -> Result<Vec<DenseLayer>, String> {
        self.layers
            .iter()
            .map(|l| {
                let w = l.weight.val();
                let dims = w.dims();
                let weights = w
                    .into_data()
                    .convert::<f32>()
                    .try_into_vec::<f32>()
                    .map_err(|e| format!("{e:?}"))?;
                let bias = match &l.bias {
                    Some(b) => b
                        .val()
                        .into_data()
                        .convert::<f32>()
                        .try_into_vec::<f32>()
                        .map_err(|e| format!("{e:?}"))?,
                    None => vec![0.0; dims[1]],
                };
                Ok(DenseLayer {
                    n_in: dims[0],
                    n_out: dims[1],
                    weights,
                    bias,
                })
            })
            .collect()
    }
}

/// One linear layer as plain numbers (see [`DenseMlp`]).
#[derive(Debug, Clone)]
pub struct DenseLayer {
    pub n_in: usize,
    pub n_out: usize,
    /// Row-major [n_in × n_out]: y = x · W + b.
    pub weights: Vec<f32>,
    pub bias: Vec<f32>,
}

/// An MLP's forward pass for one input on plain slices. Decoding a single latent code (the
/// editor's sliders) is a chain of vector–matrix products, where a general matrix kernel
/// spends most of its time packing the 4 M decoder weights; this walks them once, in
/// memory order, and skips the rows of inputs ReLU has zeroed.
#[derive(Debug, Clone)]
pub struct DenseMlp {
    layers: Vec<DenseLayer>,
}

impl DenseMlp {
    /// Copies the weights of `mlp`.
    pub fn from_mlp(mlp: &Mlp) -> Result<DenseMlp, String> {
        let layers = mlp.layer_weights()?;
        for (i, l) in layers.iter().enumerate() {
            if l.weights.len() != l.n_in * l.n_out || l.bias.len() != l.n_out {
                return Err(format!("layer {i}: inconsistent weight shapes"));
            }
        }
        Ok(DenseMlp { layers })
    }

    /// Input width.
    pub fn input_dim(&self) -> usize {
        self.layers.first().map_or(0, |l| l.n_in)
    }

    /// ReLU between layers, none after the last, as [`Mlp::forward`].
    pub fn forward(&self, x: &[f32]) -> Vec<f32> {
        let n = self.layers.len();
        let mut cur = x.to_vec();
        for (i, l) in self.layers.iter().enumerate() {
            let mut y = l.bias.clone();
            for (k, &xk) in cur.iter().enumerate().take(l.n_in) {
                if xk == 0.0 {
                    continue;
                }
                let row = &l.weights[k * l.n_out..(k + 1) * l.n_out];
                for (yj, wj) in y.iter_mut().zip(row) {
                    *yj += xk * wj;
                }
            }
            if i + 1 < n {
                for v in &mut y {
                    *v = v.max(0.0);
                }
            }
            cur = y;
        }
        cur
    }
}

/// Encoder and decoder of one variant.
#[derive(Module, Debug)]
pub struct Autoencoder {
    pub encoder: Mlp,
    pub decoder: Mlp,
}

impl Autoencoder {
    /// The network a configuration describes (weights drawn lazily, from the device's RNG).
    pub fn new(cfg: &super::ModelConfig, device: &Device) -> Autoencoder {
        Autoencoder {
            encoder: Mlp::new(&cfg.encoder_dims(), device),
            decoder: Mlp::new(&cfg.decoder_dims(), device),
        }
    }

    /// Normalised positions [batch, 2T] → latent [batch, latent].
    pub fn encode(&self, x: Tensor<2>) -> Tensor<2> {
        self.encoder.forward(x)
    }

    /// Latent [batch, latent] → raw (normalised) outputs [batch, output_dim].
    pub fn decode(&self, z: Tensor<2>) -> Tensor<2> {
        self.decoder.forward(z)
    }
}
