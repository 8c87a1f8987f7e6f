//! `pita train` and `pita bench`: training a model, and measuring training and decoding
//! speed.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};

use super::write_atomic;
use pita::dataset::round;
use pita::model::train::{self, TrainOptions};
use pita::model::{ModelConfig, Variant};

/// Arguments of `pita train`.
#[derive(clap::Args)]
pub struct TrainArgs {
    /// ae | action | pita-rec | pita-phy.
    #[arg(long)]
    pub variant: String,
    /// rounD data folder (all recordings in it are used; split by recording).
    #[arg(long)]
    pub data: PathBuf,
    #[arg(long, default_value_t = 30)]
    pub epochs: usize,
    /// Model folder to write (model.safetensors + card.json), e.g. models/ae.
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, default_value_t = 256)]
    pub batch: usize,
    /// AdamW learning rate (peak; cosine decay to --final-lr-ratio of it).
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    /// Learning rate at the last step as a share of --lr (1 = constant).
    #[arg(long, default_value_t = 0.01)]
    pub final_lr_ratio: f64,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Share of recordings held out for validation.
    #[arg(long, default_value_t = 0.2)]
    pub validation: f64,
    /// Frames between window starts.
    #[arg(long, default_value_t = 25)]
    pub stride: usize,
    /// PITA's w1..w6 as six comma-separated numbers (ẋ, ẏ, θ̇, v̇ residuals, ‖κ‖², ‖a‖²)
    /// instead of the calibration on the first batch.
    #[arg(long, value_delimiter = ',')]
    pub phys_weights: Option<Vec<f64>>,
    /// PITA: also apply the physics loss, times W, to decodes of codes mixed from the
    /// batch's (between two codes and a quarter beyond), keeping the decoder physical
    /// where sliders and random draws go.
    #[arg(long, value_name = "W")]
    pub mix_physics: Option<f64>,
    /// With --mix-physics: how far beyond a pair of codes the mixed codes reach (mixing
    /// weight uniform in [−R, 1 + R); default 0.25). Slider moves of ±2 σ go further out.
    #[arg(long, value_name = "R", requires = "mix_physics")]
    pub mix_reach: Option<f64>,
    /// With --mix-physics: also pull each mixed code's decoded positions, times W, toward
    /// the same mix of the two codes' decoded positions, so that far codes keep the spread
    /// of the decodes instead of collapsing to calm, slow paths.
    #[arg(long, value_name = "W", requires = "mix_physics")]
    pub mix_lerp: Option<f64>,
    /// With --mix-lerp: only mixes whose weight lies within R beyond the pair get that
    /// pull (0: only between the two codes; default: every mix).
    #[arg(long, value_name = "R", requires = "mix_lerp")]
    pub mix_lerp_reach: Option<f64>,
    /// Stop after this epoch of the planned --epochs (continue later with --resume).
    #[arg(long)]
    pub stop_after: Option<usize>,
    /// Continue from the checkpoint in --out.
    #[arg(long)]
    pub resume: bool,
    /// A small network of the same shape (quick checks, not the paper's size).
    #[arg(long)]
    pub tiny: bool,
    /// Decoder output head: raw (the paper's, one value per step) or spline (cubic
    /// B-spline coefficients per series, knots every --knot-spacing steps; smooth by
    /// construction).
    #[arg(long, default_value = "raw", value_parser = ["raw", "spline"])]
    pub basis: String,
    /// Steps between spline knots (--basis spline).
    #[arg(long, default_value_t = 10)]
    pub knot_spacing: usize,
    /// PITA's physics-loss differences: central (the paper's) or staggered (forward
    /// difference against the trapezoidal mean; sees step-to-step jitter).
    #[arg(long, default_value = "central", value_parser = ["central", "staggered"])]
    pub phys_diff: String,
}

/// `pita train`.
pub fn train(args: TrainArgs, catalog: &pita::map::MapCatalog) -> Result<()> {
    pita::model::optim::reuse_freed_buffers();
    let TrainArgs {
        variant,
        data,
        epochs,
        out,
        batch,
        lr,
        final_lr_ratio,
        seed,
        validation,
        stride,
        phys_weights,
        mix_physics,
        mix_reach,
        mix_lerp,
        mix_lerp_reach,
        stop_after,
        resume,
        tiny,
        basis,
        knot_spacing,
        phys_diff,
    } = args;
    let v = Variant::parse(&variant).with_context(|| {
        format!("unknown variant '{variant}' (use ae, action, pita-rec, pita-phy)")
    })?;
    let recs = round::read_dir(&data)
        .with_context(|| format!("reading recordings in {}", data.display()))?;
    let mut config = if tiny {
        ModelConfig::tiny(v, 350)
    } else {
        ModelConfig::paper(v)
    };
    if basis == "spline" {
        config.basis = pita::model::OutputBasis::Spline { knot_spacing };
    }
    config.phys_diff = pita::model::PhysDiff::parse(&phys_diff)
        .with_context(|| format!("unknown --phys-diff '{phys_diff}'"))?;
    config.validate().context("model configuration")?;
    let mut opts = TrainOptions::new(config, out.clone());
    opts.epochs = epochs;
    opts.batch_size = batch;
    opts.learning_rate = lr;
    opts.final_lr_ratio = final_lr_ratio;
    opts.seed = seed;
    opts.validation_ratio = validation;
    opts.window_stride = stride;
    opts.resume = resume;
    opts.stop_after = stop_after;
    opts.mix_physics = mix_physics;
    opts.mix_reach = non_negative("--mix-reach", mix_reach)?;
    opts.mix_lerp = non_negative("--mix-lerp", mix_lerp)?;
    opts.mix_lerp_reach = non_negative("--mix-lerp-reach", mix_lerp_reach)?;
    opts.phys_weights = match phys_weights.as_deref() {
        None => None,
        Some(&[a, b, c, d, e, f]) => Some([a, b, c, d, e, f]),
        Some(w) => bail!("--phys-weights takes six numbers, got {}", w.len()),
    };
    let pb = ProgressBar::new(1);
    pb.set_style(
        ProgressStyle::with_template(
            "{bar:30} {pos}/{len} steps {elapsed_precise} eta {eta} {msg}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    let card = train::train(&recs, &data, &opts, &mut |p| {
        pb.set_length(p.max_steps);
        pb.set_position(p.step);
        let phy = p
            .phy
            .map(|t| format!(" phy [{}]", t.map(|x| format!("{x:.3e}")).join(" ")))
            .unwrap_or_default();
        pb.set_message(format!(
            "epoch {}/{} loss {:.4e} rec {:.3} m²{phy} α {:.3} {:.0} samples/s",
            p.epoch, p.epochs, p.total, p.rec, p.alpha, p.samples_per_s
        ));
        if let Some((vt, vr)) = p.validation {
            let lerp = p
                .lerp
                .map(|d| format!(", mix-lerp {d:.3} m²"))
                .unwrap_or_default();
            let line = format!(
                "epoch {:>3}/{}: train {:.4e} (rec {:.3} m²{lerp}), validation {:.4e} (rec {:.3} m²), {:.0} samples/s",
                p.epoch, p.epochs, p.total, p.rec, vt, vr, p.samples_per_s
            );
            if pb.is_hidden() {
                eprintln!("{line}");
            } else {
                pb.println(line);
            }
        }
    })?;
    pb.finish_and_clear();
    let l = card.losses.unwrap_or_default();
    println!(
        "wrote {}: {} ({} parameters), validation loss {:.4e}, validation L_rec {:.3} m² per window",
        out.display(),
        card.config.variant,
        card.parameters,
        l.validation_total,
        l.validation_rec
    );
    // The latent PCA the sliders need and the attribute directions beside it, from the
    // model just written.
    let model = pita::model::infer::Model::load(&out)?;
    let roads = super::scenario::roundabouts(&recs, catalog)?;
    let (space, dirs) =
        pita::model::latent_fit::fit_with_attributes(&model, &recs, &roads, &|_| {})?;
    space.save(&out)?;
    println!(
        "wrote {} (PCA of {} training codes)",
        pita::model::latent::LatentSpace::path(&out).display(),
        space.fit.codes
    );
    if let Some(d) = dirs {
        d.save(&out)?;
        super::scenario::print_directions(&d, &pita::model::directions::Directions::path(&out));
    }
    Ok(())
}

/// Arguments of `pita bench`.
#[derive(clap::Args)]
pub struct BenchArgs {
    /// Variants to measure, comma-separated.
    #[arg(long, default_value = "ae,action,pita-rec")]
    pub variants: String,
    #[arg(long, default_value_t = 256)]
    pub batch: usize,
    /// Timed training steps per variant (after 2 untimed ones).
    #[arg(long, default_value_t = 10)]
    pub steps: usize,
    /// Timed decodes per variant (the median is reported).
    #[arg(long, default_value_t = 200)]
    pub decodes: usize,
    /// Write the results as JSON to this file as well.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// `pita bench`.
pub fn bench_cmd(args: BenchArgs) -> Result<()> {
    pita::model::optim::reuse_freed_buffers();
    let BenchArgs {
        variants,
        batch,
        steps,
        decodes,
        json,
    } = args;
    bench(&variants, batch, steps, decodes, json.as_deref())
}

fn bench(
    variants: &str,
    batch: usize,
    steps: usize,
    decodes: usize,
    json: Option<&Path>,
) -> Result<()> {
    use pita::model::bench;
    let mut rows = Vec::new();
    println!("variant    batch  train samples/s  decode 1 sample (median ms)");
    for name in variants.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let v = Variant::parse(name).with_context(|| {
            format!("unknown variant '{name}' (use ae, action, pita-rec, pita-phy)")
        })?;
        let t = bench::train_throughput(v, batch, 2, steps);
        let ms = bench::decode_latency_ms(v, decodes);
        println!(
            "{:<10} {:>5}  {:>15.0}  {:>10.3}",
            t.variant, t.batch, t.samples_per_s, ms
        );
        rows.push(serde_json::json!({
            "variant": t.variant, "batch": t.batch, "steps": t.steps,
            "seconds": t.seconds, "samples_per_s": t.samples_per_s, "decode_ms": ms,
        }));
    }
    if let Some(p) = json {
        let text = serde_json::to_string_pretty(&rows)? + "\n";
        write_atomic(p, text.as_bytes())?;
    }
    Ok(())
}

/// The value of an optional flag that must be a finite number ≥ 0, or an error naming it.
fn non_negative(flag: &str, value: Option<f64>) -> Result<Option<f64>> {
    match value {
        Some(v) if !(v.is_finite() && v >= 0.0) => bail!("{flag} {v}: must be a finite number ≥ 0"),
        _ => Ok(value),
    }
}
