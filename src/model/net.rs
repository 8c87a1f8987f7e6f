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

    /// `[batch, dims[0]]` → `[batch, dims[n]]`.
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
    /// The weights as f16 bits, where every weight is exactly an f16 (a shipped model) and
    /// the CPU converts f16 in hardware (x86-64 F16C): a decode reads its 4 M weights from
    /// memory, and half the bytes is half the time. The layers' f32 weights are then empty.
    /// None otherwise.
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    half: Option<Vec<Vec<u16>>>,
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
        Ok(DenseMlp::with_layers(layers))
    }

    /// Keeps the weights once: as f16 where `half_weights` allows, else as f32.
    fn with_layers(mut layers: Vec<DenseLayer>) -> DenseMlp {
        let half = half_weights(&layers);
        if half.is_some() {
            for l in &mut layers {
                l.weights = Vec::new();
            }
        }
        DenseMlp { layers, half }
    }

    /// Input width.
    pub fn input_dim(&self) -> usize {
        self.layers.first().map_or(0, |l| l.n_in)
    }

    /// ReLU between layers, none after the last, as [`Mlp::forward`].
    pub fn forward(&self, x: &[f32]) -> Vec<f32> {
        #[cfg(target_arch = "x86_64")]
        if let Some(half) = &self.half {
            // SAFETY: `half` is only built where the CPU has AVX and F16C
            // (`half_weights`).
            return unsafe { self.forward_f16c(half, x) };
        }
        self.forward_f32(x)
    }

    /// [`DenseMlp::forward`] reading f16 weights: 8 at a time converted to f32 in
    /// registers, then the same multiply and add per element as the f32 path (no FMA), so
    /// the same bits.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx,f16c")]
    unsafe fn forward_f16c(&self, half: &[Vec<u16>], x: &[f32]) -> Vec<f32> {
        use std::arch::x86_64::{
            __m128i, _mm256_add_ps, _mm256_cvtph_ps, _mm256_loadu_ps, _mm256_mul_ps,
            _mm256_set1_ps, _mm256_storeu_ps, _mm_loadu_si128,
        };
        let n = self.layers.len();
        let mut cur = x.to_vec();
        for (i, (l, w)) in self.layers.iter().zip(half).enumerate() {
            let mut y = l.bias.clone();
            let lanes = l.n_out / 8 * 8;
            for (k, &xk) in cur.iter().enumerate().take(l.n_in) {
                if xk == 0.0 {
                    continue;
                }
                let row = &w[k * l.n_out..(k + 1) * l.n_out];
                let xv = _mm256_set1_ps(xk);
                for j in (0..lanes).step_by(8) {
                    // SAFETY: j + 8 ≤ lanes ≤ n_out = row.len() = y.len().
                    unsafe {
                        let h = _mm_loadu_si128(row.as_ptr().add(j) as *const __m128i);
                        let p = y.as_mut_ptr().add(j);
                        let sum = _mm256_add_ps(
                            _mm256_loadu_ps(p),
                            _mm256_mul_ps(xv, _mm256_cvtph_ps(h)),
                        );
                        _mm256_storeu_ps(p, sum);
                    }
                }
                for j in lanes..l.n_out {
                    y[j] += xk * half::f16::from_bits(row[j]).to_f32();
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

    fn forward_f32(&self, x: &[f32]) -> Vec<f32> {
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

/// The layers' weights as f16 bits, if every one is exactly an f16 and the CPU has F16C.
fn half_weights(layers: &[DenseLayer]) -> Option<Vec<Vec<u16>>> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") && std::arch::is_x86_feature_detected!("f16c") {
        return layers
            .iter()
            .map(|l| {
                l.weights
                    .iter()
                    .map(|&w| {
                        let h = half::f16::from_f32(w);
                        (h.to_f32().to_bits() == w.to_bits()).then_some(h.to_bits())
                    })
                    .collect::<Option<Vec<u16>>>()
            })
            .collect();
    }
    let _ = layers;
    None
}

/// The fixed map from the decoder's last layer to the variant's output layout (see
/// [`super::OutputBasis`]): scalars pass through, each series' spline coefficients are
/// multiplied by the cubic B-spline basis. Not trained and not stored: it follows from
/// the model card.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputHead {
    scalars: usize,
    series: usize,
    coefficients: usize,
    t: usize,
    /// Row-major [coefficients × t].
    basis: Vec<f32>,
    /// Per basis function, the steps where it is not zero.
    support: Vec<std::ops::Range<usize>>,
}

impl OutputHead {
    /// The head a configuration needs; `None` for the raw basis (identity).
    pub fn of(cfg: &super::ModelConfig) -> Option<OutputHead> {
        let super::OutputBasis::Spline { knot_spacing } = cfg.basis else {
            return None;
        };
        let (scalars, series) = cfg.variant.output_layout();
        let t = cfg.t;
        let basis = cubic_bspline_basis(t, knot_spacing);
        let coefficients = basis.len() / t.max(1);
        let support = (0..coefficients)
            .map(|j| {
                let row = &basis[j * t..(j + 1) * t];
                let lo = row.iter().position(|&b| b != 0.0).unwrap_or(0);
                let hi = row.iter().rposition(|&b| b != 0.0).map_or(lo, |i| i + 1);
                lo..hi
            })
            .collect();
        Some(OutputHead {
            scalars,
            series,
            coefficients,
            t,
            basis,
            support,
        })
    }

    /// One sample's decoder output (scalars, then coefficients per series) in the
    /// variant's layout (scalars, then T values per series).
    pub fn expand(&self, raw: &[f32]) -> Vec<f32> {
        let (k, t) = (self.coefficients, self.t);
        let mut out = Vec::with_capacity(self.scalars + self.series * t);
        out.extend_from_slice(&raw[..self.scalars]);
        for c in 0..self.series {
            let coef = &raw[self.scalars + c * k..self.scalars + (c + 1) * k];
            let mut y = vec![0.0f32; t];
            for (j, &cj) in coef.iter().enumerate() {
                // Each basis function covers four knot intervals: skip its zeros.
                let r = self.support[j].clone();
                let row = &self.basis[j * t + r.start..j * t + r.end];
                for (yi, bi) in y[r].iter_mut().zip(row) {
                    *yi += cj * bi;
                }
            }
            out.extend(y);
        }
        out
    }

    /// [`OutputHead::expand`] on a batch [n, head_dim] → [n, output_dim], inside autodiff.
    pub fn expand_tensor(&self, raw: Tensor<2>) -> Tensor<2> {
        let [n, _] = raw.dims();
        let (k, t) = (self.coefficients, self.t);
        let device = raw.device();
        let basis = Tensor::<2>::from_data(TensorData::new(self.basis.clone(), [k, t]), &device);
        let coef = raw
            .clone()
            .slice(s![.., self.scalars..self.scalars + self.series * k])
            .reshape([n * self.series, k]);
        let series = coef.matmul(basis).reshape([n, self.series * t]);
        if self.scalars == 0 {
            series
        } else {
            Tensor::cat(vec![raw.slice(s![.., 0..self.scalars]), series], 1)
        }
    }
}

/// The uniform cubic B-spline basis on steps 0..t−1 with knots every `h` steps, row-major
/// [K × t] with K = ⌈(t−1)/h⌉ + 3 functions centred at −h, 0, h, …: the rows sum to 1 at
/// every step (a constant series is one coefficient value), and each is zero outside ±2h.
pub fn cubic_bspline_basis(t: usize, h: usize) -> Vec<f32> {
    let h = h.max(1);
    let k = t.saturating_sub(1).div_ceil(h) + 3;
    let mut b = vec![0.0f32; k * t];
    for j in 0..k {
        let centre = (j as f64 - 1.0) * h as f64;
        for i in 0..t {
            let u = ((i as f64 - centre) / h as f64).abs();
            let v = if u < 1.0 {
                2.0 / 3.0 - u * u + u * u * u / 2.0
            } else if u < 2.0 {
                (2.0 - u).powi(3) / 6.0
            } else {
                0.0
            };
            b[j * t + i] = v as f32;
        }
    }
    b
}

/// Encoder and decoder of one variant.
#[derive(Module, Debug)]
pub struct Autoencoder {
    pub encoder: Mlp,
    pub decoder: Mlp,
    /// The fixed output head of a spline-basis model (none: raw outputs).
    #[module(skip)]
    pub head: Option<OutputHead>,
}

impl Autoencoder {
    /// The network a configuration describes (weights drawn lazily, from the device's RNG).
    pub fn new(cfg: &super::ModelConfig, device: &Device) -> Autoencoder {
        Autoencoder {
            encoder: Mlp::new(&cfg.encoder_dims(), device),
            decoder: Mlp::new(&cfg.decoder_dims(), device),
            head: OutputHead::of(cfg),
        }
    }

    /// Normalised positions [batch, 2T] → latent [batch, latent].
    pub fn encode(&self, x: Tensor<2>) -> Tensor<2> {
        self.encoder.forward(x)
    }

    /// Latent [batch, latent] → raw (normalised) outputs [batch, output_dim], in the
    /// variant's layout whatever the output basis.
    pub fn decode(&self, z: Tensor<2>) -> Tensor<2> {
        let out = self.decoder.forward(z);
        match &self.head {
            Some(h) => h.expand_tensor(out),
            None => out,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A layer stack with f16-exact weights (as a shipped model's), ReLU zeros included.
    fn dense(dims: &[usize]) -> Vec<DenseLayer> {
        let mut seed = 1u64;
        let mut next = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            half::f16::from_f32(((seed >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 0.3).to_f32()
        };
        dims.windows(2)
            .map(|w| DenseLayer {
                n_in: w[0],
                n_out: w[1],
                weights: (0..w[0] * w[1]).map(|_| next()).collect(),
                bias: (0..w[1]).map(|_| next()).collect(),
            })
            .collect()
    }

    #[test]
    fn f16_weights_give_the_f32_paths_bits() {
        // Widths that are not multiples of 8 exercise the scalar tail.
        let layers = dense(&[13, 40, 21, 7]);
        let m = DenseMlp::with_layers(layers.clone());
        let x: Vec<f32> = (0..13).map(|i| (i as f32 - 6.0) * 0.37).collect();
        let fast = m.forward(&x);
        let plain = DenseMlp { layers, half: None }.forward_f32(&x);
        assert_eq!(fast.len(), 7);
        assert!(fast
            .iter()
            .zip(&plain)
            .all(|(a, b)| a.to_bits() == b.to_bits()));
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("f16c") {
            assert!(m.half.is_some(), "f16-exact weights use the f16 path");
        }
    }

    #[test]
    fn weights_that_are_not_f16_stay_f32() {
        let mut layers = dense(&[4, 8]);
        layers[0].weights[3] = 0.1 + f32::EPSILON;
        assert!(half_weights(&layers).is_none());
    }
}
