//! Training: windows from rounD recordings, the fixed split by recording, mini-batch
//! AdamW, the PITA schedule, validation every epoch, checkpoints, and a stop with the
//! step and the loss term when a value turns NaN or infinite.

use std::path::{Path, PathBuf};
use web_time::Instant;

use burn::optim::GradientsParams;
use burn::prelude::*;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

pub use super::config::input_rows;
use super::io::{self, DataInfo, FinalLosses, ModelCard, TrainSettings};
use super::loss::{loss, Loss};
use super::optim::FusedAdamW;
use super::{Autoencoder, ModelConfig, PhysWeights, Preset, Variant};
use crate::dataset::windows::{recording_windows, split_by_location, WindowConfig};
use crate::dataset::Recording;

/// Seed of the train/validation split: fixed, so every variant sees the same split.
pub const SPLIT_SEED: u64 = 2024;

/// What `pita train` sets.
#[derive(Debug, Clone)]
pub struct TrainOptions {
    pub config: ModelConfig,
    pub epochs: usize,
    pub batch_size: usize,
    pub learning_rate: f64,
    /// Cosine decay of the learning rate over the planned steps down to this share of it
    /// (1 keeps it constant).
    pub final_lr_ratio: f64,
    pub weight_decay: f64,
    pub seed: u64,
    pub validation_ratio: f64,
    pub window_stride: usize,
    /// Stop after this many epochs of the planned `epochs` (the schedules still span all
    /// of them); `resume` continues. `None` trains to the end.
    pub stop_after: Option<usize>,
    /// PITA's w1..w6; `None` calibrates them on the first batch (`calibrate`).
    pub phys_weights: Option<[f64; 6]>,
    /// PITA only: also apply the physics loss, times this weight, to decodes of mixed
    /// codes ([`mixed_codes`]), so that the decoder stays physical between and a little
    /// beyond the codes it is trained on (where the sliders and random draws go). The
    /// physics loss needs no ground truth, so it can judge codes no window has. `None`: off.
    pub mix_physics: Option<f64>,
    /// How far beyond a pair the mixed codes reach: the mixing weight is drawn from
    /// [−reach, 1 + reach). `None`: [`MIX_REACH`].
    pub mix_reach: Option<f64>,
    /// With `mix_physics`: the weight (times λ1 and the schedule's α) of the distance
    /// between a mixed code's decoded positions and the same mix of the two codes' decoded
    /// positions (`pita train --mix-lerp`). The physics loss alone lets far codes collapse
    /// to calm, slow paths; this keeps the decoder's spread there. `None`: off.
    pub mix_lerp: Option<f64>,
    /// With `mix_lerp`: only mixes whose weight lies in [−r, 1 + r) get the pull (`pita
    /// train --mix-lerp-reach`; 0: only between the pair, where the mix of two smooth
    /// decodes is smooth; beyond it the mix extrapolates their wiggles). `None`: every mix.
    pub mix_lerp_reach: Option<f64>,
    /// Model folder: checkpoints and the final model are written here.
    pub out: PathBuf,
    /// Continue from the checkpoint in `out/checkpoint` (f32 weights, AdamW moments, epoch
    /// and step, batch order replayed): the result equals an uninterrupted run.
    pub resume: bool,
}

impl TrainOptions {
    /// The documented defaults (the same for every variant).
    pub fn new(config: ModelConfig, out: PathBuf) -> TrainOptions {
        TrainOptions {
            config,
            epochs: 30,
            batch_size: 256,
            learning_rate: 1e-3,
            final_lr_ratio: 0.01,
            weight_decay: 1e-4,
            seed: 0,
            validation_ratio: 0.2,
            window_stride: 25,
            phys_weights: None,
            mix_physics: None,
            mix_reach: None,
            mix_lerp: None,
            mix_lerp_reach: None,
            stop_after: None,
            out,
            resume: false,
        }
    }
}

/// Learning rate at `step` of `max_steps`: cosine from `lr` to `lr · final_ratio`.
pub fn learning_rate_at(lr: f64, final_ratio: f64, step: u64, max_steps: u64) -> f64 {
    let p = (step as f64 / max_steps.max(1) as f64).min(1.0);
    lr * (final_ratio + (1.0 - final_ratio) * 0.5 * (1.0 + (std::f64::consts::PI * p).cos()))
}

/// Why training stopped.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error(
        "no training windows of {t} frames in the data (need recordings with long vehicle tracks)"
    )]
    NoData { t: usize },
    #[error("the split left no validation recording (use more recordings or a larger ratio)")]
    NoValidation,
    #[error(
        "step {step} (epoch {epoch}): {term} became {value}; stopping (lower the learning rate?)"
    )]
    Diverged {
        step: u64,
        epoch: usize,
        term: String,
        value: f64,
    },
    #[error(transparent)]
    Io(#[from] io::ModelIoError),
}

/// One progress report (per batch and per epoch).
#[derive(Debug, Clone, Default)]
pub struct Progress {
    pub epoch: usize,
    pub epochs: usize,
    pub step: u64,
    pub max_steps: u64,
    pub total: f64,
    pub rec: f64,
    /// PITA: the six unweighted physical terms.
    pub phy: Option<[f64; 6]>,
    /// `--mix-lerp`: the unweighted distance of the mixed decodes to the mixed decodes'
    /// target (m² per window).
    pub lerp: Option<f64>,
    pub alpha: f64,
    pub samples_per_s: f64,
    /// Set at the end of an epoch.
    pub validation: Option<(f64, f64)>,
}

fn batch(rows: &[f32], idx: &[usize], width: usize, device: &Device) -> Tensor<2> {
    let mut data = Vec::with_capacity(idx.len() * width);
    for &i in idx {
        data.extend_from_slice(&rows[i * width..(i + 1) * width]);
    }
    Tensor::from_data(TensorData::new(data, [idx.len(), width]), device)
}

fn value(t: &Tensor<1>) -> f64 {
    t.clone().into_scalar::<f32>() as f64
}

/// Codes mixed from a batch's codes (detached: the term trains the decoder only): each
/// z_i + λ_i (z_π(i) − z_i) for a random partner π(i) in the batch and λ_i uniform in
/// [−reach, 1 + reach) ([`MIX_REACH`] = 0.25: between two codes and a quarter beyond
/// either). Deterministic in (seed, step).
pub fn mixed_codes(z: &Tensor<2>, seed: u64, step: u64, reach: f64) -> Tensor<2> {
    Mix::draw(z.dims()[0], seed, step, reach, &z.device()).apply(&z.clone().detach())
}

/// One batch's mixing: a partner π(i) and a weight λ_i per row, applied alike to the
/// codes ([`mixed_codes`]) and, for `--mix-lerp`, to the decodes of the codes themselves.
#[derive(Debug, Clone)]
pub struct Mix {
    partner: Tensor<1, Int>,
    lambda: Tensor<2>,
}

impl Mix {
    /// Partners and weights for `n` rows, deterministic in (seed, step).
    pub fn draw(n: usize, seed: u64, step: u64, reach: f64, device: &Device) -> Mix {
        use rand::Rng;
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ step.wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let partner: Vec<i64> = (0..n).map(|_| rng.gen_range(0..n) as i64).collect();
        let r = reach.max(0.0) as f32;
        let lambda: Vec<f32> = (0..n).map(|_| rng.gen_range(-r..1.0 + r)).collect();
        Mix {
            partner: Tensor::<1, Int>::from_data(TensorData::new(partner, [n]), device),
            lambda: Tensor::<2>::from_data(TensorData::new(lambda, [n, 1]), device),
        }
    }

    /// 1 for the rows whose weight lies in [−reach, 1 + reach), else 0, as a column.
    pub fn within(&self, reach: f64) -> Tensor<2> {
        let l = self.lambda.clone();
        let low = l.clone().greater_equal_elem(-reach as f32);
        let high = l.lower_elem(1.0 + reach as f32);
        low.bool_and(high).float()
    }

    /// Row i of the result: r_i + λ_i (r_π(i) − r_i).
    pub fn apply(&self, rows: &Tensor<2>) -> Tensor<2> {
        let other = rows.clone().select(0, self.partner.clone());
        rows.clone() + (other - rows.clone()) * self.lambda.clone()
    }
}

/// The mixed codes' default reach beyond a pair (`pita-smooth`'s recipe).
pub const MIX_REACH: f64 = 0.25;

/// Weights of the control regularisers ‖κ‖² and ‖a‖² (see `calibrate`).
pub const REGULARIZER_WEIGHTS: [f64; 2] = [1.0, 1e-3];

/// PITA's w1..w6 from the untrained model on the first training batch. The four ODE
/// residuals get w_i = (λ1/λ2 of `pita-rec`) · L_rec / (4 · term_i): with `pita-rec`'s λ at
/// α = 1 the four weighted residuals together start at the magnitude of the weighted
/// reconstruction loss; `pita-phy` (λ2/λ1 5.6 times larger) starts physics-heavy, as the
/// paper's λ intend. The same rule serves both presets, so their λ and γ remain the only
/// difference. Calibrating to the residuals alone (w_i = term_1 / term_i) let the
/// untrained model's huge finite-difference residuals (10⁷ m²/s² against 10⁵ m²) fill
/// AdamW's second moments, and reconstruction stalled at the mean trajectory for tens of
/// epochs (`pita-phy` never left it). The regularisers cannot follow the same rule: the
/// untrained κ and a already have data-like sizes, and equal weighting would make them
/// outweigh reconstruction by 10³ once the residuals have shrunk; they are tie-breakers,
/// [`REGULARIZER_WEIGHTS`] in SI units (κ ≈ 0.05 1/m, |a| ≈ 0.5 m/s² over 350 steps give
/// about 1 and 0.1: times λ2/λ1 of `pita-rec`, a tenth of a 500 m² reconstruction loss).
fn calibrate(cfg: &ModelConfig, net: &Autoencoder, input: &Tensor<2>) -> PhysWeights {
    let out = net.decode(net.encode(input.clone()));
    let l = loss(cfg, &out, input, 1.0);
    let Some(terms) = l.phy else {
        return cfg.phys.clone();
    };
    let rec = value(&l.rec);
    let t: Vec<f64> = terms.iter().map(value).collect();
    let reference = Preset::of(Variant::PitaRec).expect("pita-rec has a preset");
    let ratio = reference.lambda1 / reference.lambda2;
    let mut w = [1.0; 6];
    for i in 0..4 {
        w[i] = if t[i] > 1e-12 {
            ratio * rec / (4.0 * t[i])
        } else {
            1.0
        };
    }
    w[4] = REGULARIZER_WEIGHTS[0];
    w[5] = REGULARIZER_WEIGHTS[1];
    PhysWeights {
        w,
        how: format!(
            "w1..w4 = (λ1/λ2 of pita-rec) L_rec / (4 term_i) of the untrained model on the first training batch \
             (L_rec {rec:.6e}, unweighted terms {t:?}); w5, w6 fixed regulariser weights \
             (pita::model::train::REGULARIZER_WEIGHTS)"
        ),
    }
}

fn check(l: &Loss, step: u64, epoch: usize) -> Result<(), TrainError> {
    let mut named = vec![
        ("total".to_string(), value(&l.total)),
        ("L_rec".to_string(), value(&l.rec)),
    ];
    if let Some(p) = &l.phy {
        let names = ["ẋ−v·cosθ", "ẏ−v·sinθ", "θ̇−v·κ", "v̇−a", "‖κ‖²", "‖a‖²"];
        for (n, t) in names.iter().zip(p) {
            named.push((format!("L_phy term {n}"), value(t)));
        }
    }
    for (term, v) in named {
        if !v.is_finite() {
            return Err(TrainError::Diverged {
                step,
                epoch,
                term,
                value: v,
            });
        }
    }
    Ok(())
}

/// Trains one model on `recs` (from `data_dir`), writing checkpoints and the final
/// model into `opts.out`. `progress` is called after every batch and epoch.
pub fn train(
    recs: &[Recording],
    data_dir: &Path,
    opts: &TrainOptions,
    progress: &mut dyn FnMut(&Progress),
) -> Result<ModelCard, TrainError> {
    let mut cfg = opts.config.clone();
    let wcfg = WindowConfig {
        length: cfg.t,
        stride: opts.window_stride,
        ..Default::default()
    };
    let ids: Vec<(u32, u32)> = recs
        .iter()
        .map(|r| (r.meta.recording_id, r.meta.location_id))
        .collect();
    let split = split_by_location(&ids, opts.validation_ratio, SPLIT_SEED);
    let mut train_w = Vec::new();
    let mut val_w = Vec::new();
    for r in recs {
        let w = recording_windows(r, &wcfg);
        if split.is_validation(r.meta.recording_id) {
            val_w.extend(w);
        } else {
            train_w.extend(w);
        }
    }
    if train_w.is_empty() {
        return Err(TrainError::NoData { t: cfg.t });
    }
    if val_w.is_empty() {
        return Err(TrainError::NoValidation);
    }
    let width = 2 * cfg.t;
    let train_rows = input_rows(&train_w, &cfg);
    let val_rows = input_rows(&val_w, &cfg);

    let device = Device::flex().autodiff();
    device.seed(opts.seed);
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let mut order: Vec<usize> = (0..train_w.len()).collect();
    let bs = opts.batch_size.max(1);
    let steps_per_epoch = train_w.len().div_ceil(bs) as u64;
    let max_steps = steps_per_epoch * opts.epochs as u64;
    let mut optim = FusedAdamW::new(opts.weight_decay as f32).init();
    let (mut net, start_epoch, mut step, mut last);
    if opts.resume {
        let (n, record, state) = io::load_checkpoint(&opts.out, &device)?;
        let found = format!(
            "variant {}, seed {}, batch {}",
            state.config.variant.as_str(),
            state.seed,
            state.batch_size
        );
        let expected = format!(
            "variant {}, seed {}, batch {}",
            cfg.variant.as_str(),
            opts.seed,
            bs
        );
        if found != expected {
            return Err(io::ModelIoError::Mismatch {
                path: io::checkpoint_dir(&opts.out).join("state.json"),
                expected,
                found,
            }
            .into());
        }
        cfg = state.config;
        net = n;
        optim = optim.load_record(record);
        start_epoch = state.epoch;
        step = state.step;
        last = state.losses;
        // Replay the batch order: the calibration draw, then one shuffle per epoch.
        let replays = start_epoch + usize::from(cfg.variant.is_pita());
        for _ in 0..replays {
            order.shuffle(&mut rng);
        }
    } else {
        net = Autoencoder::new(&cfg, &device);
        (start_epoch, step, last) = (0, 0, FinalLosses::default());
        if cfg.variant.is_pita() {
            order.shuffle(&mut rng);
            let first = batch(&train_rows, &order[..bs.min(order.len())], width, &device);
            cfg.phys = match opts.phys_weights {
                Some(w) => PhysWeights {
                    w,
                    how: "set by the user (pita train --phys-weights)".into(),
                },
                None => calibrate(&cfg, &net, &first),
            };
        }
    }
    let end_epoch = opts.stop_after.map_or(opts.epochs, |s| s.min(opts.epochs));
    for epoch in start_epoch..end_epoch {
        order.shuffle(&mut rng);
        let t0 = Instant::now();
        let (mut sum_total, mut sum_rec, mut n_seen) = (0.0, 0.0, 0usize);
        let mut sum_phy = [0.0; 6];
        let mut sum_lerp = 0.0;
        for chunk in order.chunks(bs) {
            let alpha = cfg.preset.map_or(1.0, |p| p.alpha(step, max_steps));
            let input = batch(&train_rows, chunk, width, &device);
            let z = net.encode(input.clone());
            let out = net.decode(z.clone());
            let mut l = loss(&cfg, &out, &input, alpha);
            let mut lerp = None;
            if let (Some(mw), Some(p)) = (opts.mix_physics, cfg.preset) {
                let reach = opts.mix_reach.unwrap_or(MIX_REACH);
                let mix = Mix::draw(chunk.len(), opts.seed, step, reach, &device);
                let mixed = net.decode(mix.apply(&z.clone().detach()));
                let (mx, my, tr) = super::loss::decode_outputs(&cfg, &mixed);
                if let Some(tr) = tr {
                    let terms = super::loss::physics_terms(&tr, cfg.dt, cfg.phys_diff);
                    let phy = super::loss::weighted_physics(&terms, &cfg.phys.w);
                    l.total = l.total + phy.mul_scalar(mw * alpha * p.lambda2);
                }
                if let Some(wl) = opts.mix_lerp {
                    let (x, y, _) = super::loss::decode_outputs(&cfg, &out.clone().detach());
                    let rows = super::loss::position_distance_rows(
                        &mx,
                        &my,
                        &mix.apply(&x),
                        &mix.apply(&y),
                    );
                    let d = match opts.mix_lerp_reach {
                        Some(r) => (rows * mix.within(r)).mean(),
                        None => rows.mean(),
                    };
                    l.total = l.total + d.clone().mul_scalar(wl * alpha * p.lambda1);
                    lerp = Some(d);
                }
            }
            check(&l, step, epoch + 1)?;
            let k = chunk.len() as f64;
            sum_total += value(&l.total) * k;
            sum_rec += value(&l.rec) * k;
            if let Some(d) = &lerp {
                sum_lerp += value(d) * k;
            }
            if let Some(p) = &l.phy {
                for (s, t) in sum_phy.iter_mut().zip(p) {
                    *s += value(t) * k;
                }
            }
            n_seen += chunk.len();
            let grads = GradientsParams::from_grads(l.total.backward(), &net);
            let lr = learning_rate_at(opts.learning_rate, opts.final_lr_ratio, step, max_steps);
            net = optim.step(lr, net, grads);
            step += 1;
            let n = n_seen as f64;
            progress(&Progress {
                epoch: epoch + 1,
                epochs: opts.epochs,
                step,
                max_steps,
                total: sum_total / n,
                rec: sum_rec / n,
                phy: cfg.variant.is_pita().then(|| sum_phy.map(|s| s / n)),
                lerp: opts.mix_lerp.and(opts.mix_physics).map(|_| sum_lerp / n),
                alpha,
                samples_per_s: n / t0.elapsed().as_secs_f64().max(1e-9),
                validation: None,
            });
        }
        let n = n_seen as f64;
        let alpha = cfg.preset.map_or(1.0, |p| p.alpha(step, max_steps));
        let (vt, vr) = evaluate(&cfg, &net.valid(), &val_rows, bs, alpha);
        last = FinalLosses {
            train_total: sum_total / n,
            train_rec: sum_rec / n,
            validation_total: vt,
            validation_rec: vr,
        };
        if !vt.is_finite() {
            return Err(TrainError::Diverged {
                step,
                epoch: epoch + 1,
                term: "validation loss".into(),
                value: vt,
            });
        }
        progress(&Progress {
            epoch: epoch + 1,
            epochs: opts.epochs,
            step,
            max_steps,
            total: last.train_total,
            rec: last.train_rec,
            phy: cfg.variant.is_pita().then(|| sum_phy.map(|s| s / n)),
            lerp: opts.mix_lerp.and(opts.mix_physics).map(|_| sum_lerp / n),
            alpha,
            samples_per_s: n / t0.elapsed().as_secs_f64().max(1e-9),
            validation: Some((vt, vr)),
        });
        let mut card = ModelCard::new(cfg.clone());
        card.training = Some(TrainSettings {
            batch_size: bs,
            epochs: epoch + 1,
            learning_rate: opts.learning_rate,
            final_lr_ratio: opts.final_lr_ratio,
            weight_decay: opts.weight_decay,
            adam_epsilon: 1e-8,
            seed: opts.seed,
            steps: step,
            mix_physics: opts.mix_physics,
            mix_reach: opts.mix_physics.and(opts.mix_reach),
            mix_lerp: opts.mix_physics.and(opts.mix_lerp),
            mix_lerp_reach: opts.mix_physics.and(opts.mix_lerp).and(opts.mix_lerp_reach),
        });
        card.data = Some(DataInfo {
            dir: data_dir.display().to_string(),
            train_recordings: split.train.clone(),
            validation_recordings: split.validation.clone(),
            train_windows: train_w.len(),
            validation_windows: val_w.len(),
            window_stride: opts.window_stride,
        });
        card.losses = Some(last);
        io::save(&opts.out, &net.valid(), &card)?;
        let state = io::CheckpointState {
            epoch: epoch + 1,
            step,
            config: cfg.clone(),
            seed: opts.seed,
            batch_size: bs,
            losses: last,
        };
        io::save_checkpoint(&opts.out, &net, optim.to_record(), &state)?;
    }
    let mut card = io::read_card(&opts.out)?;
    card.losses = Some(last);
    Ok(card)
}

/// Mean total and reconstruction loss over `rows` (no gradients).
pub fn evaluate(
    cfg: &ModelConfig,
    net: &Autoencoder,
    rows: &[f32],
    bs: usize,
    alpha: f64,
) -> (f64, f64) {
    let device = Device::flex();
    let width = 2 * cfg.t;
    let n = rows.len() / width;
    let idx: Vec<usize> = (0..n).collect();
    let (mut st, mut sr) = (0.0, 0.0);
    for chunk in idx.chunks(bs.max(1)) {
        let input = batch(rows, chunk, width, &device);
        let out = net.decode(net.encode(input.clone()));
        let l = loss(cfg, &out, &input, alpha);
        st += value(&l.total) * chunk.len() as f64;
        sr += value(&l.rec) * chunk.len() as f64;
    }
    (st / n.max(1) as f64, sr / n.max(1) as f64)
}
