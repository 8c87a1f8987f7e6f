//! AdamW in one pass over each parameter's memory. burn's `AdamW` spends some fourteen
//! whole-tensor operations per parameter (each reading and writing 4 bytes per weight),
//! which at the paper's 8 M weights cost a fifth of a training step; this computes the
//! same update, operation for operation in f32 and therefore bit for bit, in one loop,
//! on all cores. It keeps burn's state type, so checkpoints of either load in the other.

use burn::optim::{AdamWState, AdaptiveMomentumState, LearningRate, ModuleOptimizer, Optimizer};
use burn::prelude::*;
use burn::tensor::Device;

/// AdamW (decoupled weight decay, bias-corrected moments, no AMSGrad), as
/// `burn::optim::AdamW` computes it.
#[derive(Debug, Clone, Copy)]
pub struct FusedAdamW {
    /// β₁, the first moment's decay.
    pub beta_1: f32,
    /// β₂, the second moment's decay.
    pub beta_2: f32,
    /// ε added to √v̂.
    pub epsilon: f32,
    /// Decoupled weight decay (per unit of learning rate).
    pub weight_decay: f32,
}

impl FusedAdamW {
    /// β₁ 0.9, β₂ 0.999, ε 1e-8: the recipe of every model here and of the PyTorch twin.
    pub fn new(weight_decay: f32) -> Self {
        Self {
            beta_1: 0.9,
            beta_2: 0.999,
            epsilon: 1e-8,
            weight_decay,
        }
    }

    /// The optimiser of a whole module (burn's per-parameter bookkeeping and records).
    pub fn init(self) -> ModuleOptimizer {
        ModuleOptimizer::from(self)
    }
}

/// Elements per task of the parallel loop (~64 KiB of each buffer).
#[cfg(not(target_arch = "wasm32"))]
const CHUNK: usize = 16 * 1024;

/// The scalars of one step, as burn's `AdamW` rounds them to f32.
#[derive(Clone, Copy)]
struct StepScalars {
    beta_1: f32,
    beta_2: f32,
    factor_1: f32,
    factor_2: f32,
    correction_1: f32,
    correction_2: f32,
    epsilon: f32,
    /// 1 − lr·λ, or `None` without decay (the parameter is then not scaled at all).
    keep: Option<f32>,
    lr: f32,
}

impl StepScalars {
    /// One element: moments (from zero on the first step), then the parameter.
    #[inline(always)]
    fn update(&self, p: &mut f32, g: f32, m: &mut f32, v: &mut f32, first: bool) {
        let gg = g * g;
        if first {
            *m = g * self.factor_1;
            *v = gg * self.factor_2;
        } else {
            *m = *m * self.beta_1 + g * self.factor_1;
            *v = *v * self.beta_2 + gg * self.factor_2;
        }
        let delta = (*m / self.correction_1) / ((*v / self.correction_2).sqrt() + self.epsilon);
        let decayed = match self.keep {
            Some(k) => *p * k,
            None => *p,
        };
        *p = decayed - delta * self.lr;
    }

    fn run(&self, p: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32], first: bool) {
        for (((p, g), m), v) in p.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
            self.update(p, *g, m, v, first);
        }
    }
}

/// A tensor's values, moved out of the tensor (no copy when the tensor is its buffer's
/// only owner, as parameters, gradients and moments are here).
fn values<const D: usize>(t: Tensor<D>) -> TensorData {
    let data = t.into_data();
    assert_eq!(
        data.dtype(),
        burn::tensor::DType::F32,
        "FusedAdamW: parameters must be f32"
    );
    data
}

fn slice(d: &TensorData) -> &[f32] {
    d.as_slice::<f32>().expect("f32 data")
}

fn slice_mut(d: &mut TensorData) -> &mut [f32] {
    d.as_mut_slice::<f32>().expect("f32 data")
}

impl Optimizer for FusedAdamW {
    type State<const D: usize> = AdamWState<D>;

    fn step<const D: usize>(
        &self,
        lr: LearningRate,
        tensor_in: Tensor<D>,
        grad: Tensor<D>,
        state: Option<Self::State<D>>,
    ) -> (Tensor<D>, Option<Self::State<D>>) {
        let device = tensor_in.device();
        let shape = tensor_in.shape();
        let n = shape.num_elements();
        let mut p = values(tensor_in);
        let g = values(grad);
        let (time, mut m, mut v, first) = match state {
            Some(s) => {
                let mom = s.momentum;
                (
                    mom.time + 1,
                    values(mom.moment_1),
                    values(mom.moment_2),
                    false,
                )
            }
            None => (
                1,
                TensorData::new(vec![0f32; n], shape.clone()),
                TensorData::new(vec![0f32; n], shape.clone()),
                true,
            ),
        };
        let decay_rate = lr * f64::from(self.weight_decay);
        let time_i = time as i32;
        let s = StepScalars {
            beta_1: self.beta_1,
            beta_2: self.beta_2,
            factor_1: 1.0 - self.beta_1,
            factor_2: 1.0 - self.beta_2,
            correction_1: 1f32 - self.beta_1.powi(time_i),
            correction_2: 1f32 - self.beta_2.powi(time_i),
            epsilon: self.epsilon,
            keep: (decay_rate != 0.0).then_some((1.0 - decay_rate) as f32),
            lr: lr as f32,
        };
        run_chunks(
            &s,
            slice_mut(&mut p),
            slice(&g),
            slice_mut(&mut m),
            slice_mut(&mut v),
            first,
        );
        let momentum = AdaptiveMomentumState {
            time,
            moment_1: Tensor::from_data(m, &device),
            moment_2: Tensor::from_data(v, &device),
            max_moment_2: None,
        };
        (Tensor::from_data(p, &device), Some(AdamWState { momentum }))
    }

    fn to_device<const D: usize>(mut state: Self::State<D>, device: &Device) -> Self::State<D> {
        state.momentum = state.momentum.to_device(device);
        state
    }
}

/// The update over whole buffers: in parallel chunks where threads exist (not in the
/// browser build), in one loop for small parameters.
fn run_chunks(
    s: &StepScalars,
    p: &mut [f32],
    g: &[f32],
    m: &mut [f32],
    v: &mut [f32],
    first: bool,
) {
    #[cfg(not(target_arch = "wasm32"))]
    if p.len() > CHUNK {
        use rayon::prelude::*;
        p.par_chunks_mut(CHUNK)
            .zip(g.par_chunks(CHUNK))
            .zip(m.par_chunks_mut(CHUNK))
            .zip(v.par_chunks_mut(CHUNK))
            .for_each(|(((p, g), m), v)| s.run(p, g, m, v, first));
        return;
    }
    s.run(p, g, m, v, first);
}

/// Makes the C allocator keep freed large buffers for reuse instead of returning each to
/// the kernel. burn allocates every layer's output and gradient afresh in each step, and
/// with glibc's defaults most of those megabyte buffers come back as new zeroed pages: a
/// training step then spends a tenth of its time in page faults. Process-wide; meant for
/// the training and benchmark commands. A no-op off glibc.
pub fn reuse_freed_buffers() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        static ONCE: std::sync::Once = std::sync::Once::new();
        ONCE.call_once(|| {
            // SAFETY: mallopt takes the allocator's lock and only changes its parameters.
            unsafe {
                // Blocks up to 256 MiB come from the heap (a fixed threshold also turns
                // off glibc's own adaptive one), and up to 1 GiB of freed heap stays mapped.
                libc::mallopt(libc::M_MMAP_THRESHOLD, 256 << 20);
                libc::mallopt(libc::M_TRIM_THRESHOLD, 1 << 30);
            }
        });
    }
}
