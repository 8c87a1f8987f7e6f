//! Model configuration: the paper's variants and presets, the architecture, the
//! normalisation of inputs and outputs, and the loss weights. Serialised into the model
//! card, so a saved model says exactly how it was built and trained.

use serde::{Deserialize, Serialize};

/// The four trained models: the paper's three architectures, PITA in two presets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Variant {
    /// Plain autoencoder: outputs 2T positions.
    Ae,
    /// Action-space autoencoder: outputs the initial state and T controls, integrated by RK4.
    Action,
    /// PITA, reconstruction-leaning preset (λ1 = 1.976e-4, λ2 = 1.028e-2, γ = 0.595).
    PitaRec,
    /// PITA, physics-leaning preset (λ1 = 1.030e-4, λ2 = 3.012e-2, γ = 0.032).
    PitaPhy,
}

impl Variant {
    /// All variants, in the paper's order.
    pub const ALL: [Variant; 4] = [
        Variant::Ae,
        Variant::Action,
        Variant::PitaRec,
        Variant::PitaPhy,
    ];

    /// Command-line name (`ae`, `action`, `pita-rec`, `pita-phy`).
    pub fn as_str(self) -> &'static str {
        match self {
            Variant::Ae => "ae",
            Variant::Action => "action",
            Variant::PitaRec => "pita-rec",
            Variant::PitaPhy => "pita-phy",
        }
    }

    /// Parses a command-line name.
    pub fn parse(s: &str) -> Option<Variant> {
        Variant::ALL.into_iter().find(|v| v.as_str() == s)
    }

    /// True for the two PITA presets (states and controls at every step).
    pub fn is_pita(self) -> bool {
        matches!(self, Variant::PitaRec | Variant::PitaPhy)
    }

    /// The output layout: scalars first (the action model's initial state), then time
    /// series of T steps each.
    pub fn output_layout(self) -> (usize, usize) {
        match self {
            Variant::Ae => (0, 2),
            Variant::Action => (4, 2),
            Variant::PitaRec | Variant::PitaPhy => (0, 6),
        }
    }

    /// Decoder output size for windows of `t` steps (after the output head).
    pub fn output_dim(self, t: usize) -> usize {
        match self {
            Variant::Ae => t.saturating_mul(2),
            Variant::Action => t.saturating_mul(2).saturating_add(4),
            Variant::PitaRec | Variant::PitaPhy => t.saturating_mul(6),
        }
    }
}

impl std::fmt::Display for Variant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Scales between physical units and the network's numbers: a network output of 1.0
/// means one scale unit (inputs are positions divided by `position`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Normalization {
    /// m per unit, for positions (a 14 s window spans up to ~200 m).
    pub position: f64,
    /// rad per unit, for headings.
    pub heading: f64,
    /// m/s per unit, for speeds.
    pub speed: f64,
    /// 1/m per unit, for curvatures.
    pub curvature: f64,
    /// m/s² per unit, for accelerations.
    pub acceleration: f64,
}

impl Default for Normalization {
    fn default() -> Self {
        Normalization {
            position: 50.0,
            heading: 1.0,
            speed: 10.0,
            curvature: 0.1,
            acceleration: 2.0,
        }
    }
}

/// Weights of the physical loss terms (the paper leaves them to the implementer).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhysWeights {
    /// ẋ − v cos θ, ẏ − v sin θ, θ̇ − vκ, v̇ − a, ‖κ‖², ‖a‖².
    pub w: [f64; 6],
    /// How they were chosen (written into the model card).
    pub how: String,
}

impl Default for PhysWeights {
    fn default() -> Self {
        PhysWeights {
            w: [1.0; 6],
            how: "uncalibrated (all 1)".into(),
        }
    }
}

/// Loss hyper-parameters of a PITA preset.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Preset {
    pub lambda1: f64,
    pub lambda2: f64,
    pub gamma: f64,
    /// Shape of the exponential schedule (the paper fixes m = 5).
    pub m: f64,
}

impl Preset {
    /// The paper's presets (Table "hyperparameters"); `None` for the non-PITA variants.
    pub fn of(v: Variant) -> Option<Preset> {
        match v {
            Variant::PitaRec => Some(Preset {
                lambda1: 1.976e-4,
                lambda2: 1.028e-2,
                gamma: 0.595,
                m: 5.0,
            }),
            Variant::PitaPhy => Some(Preset {
                lambda1: 1.030e-4,
                lambda2: 3.012e-2,
                gamma: 0.032,
                m: 5.0,
            }),
            _ => None,
        }
    }

    /// The physical-loss schedule α(τ) = min(1, exp(m (τ / (γ τ_max) − 1))).
    pub fn alpha(&self, step: u64, max_steps: u64) -> f64 {
        schedule_alpha(step, max_steps, self.gamma, self.m)
    }
}

/// α(τ) = min(1, exp(m (τ / (γ τ_max) − 1))): starts at e^−m, reaches 1 at τ = γ τ_max.
pub fn schedule_alpha(step: u64, max_steps: u64, gamma: f64, m: f64) -> f64 {
    let denom = (gamma * max_steps as f64).max(1e-12);
    (m * (step as f64 / denom - 1.0)).exp().min(1.0)
}

/// How the decoder's last layer describes each output series over the T steps.
///
/// `Raw` is the paper's: one output per step and channel. `Spline` is our extension: the
/// last layer emits cubic B-spline coefficients per channel (uniform knots every
/// `knot_spacing` steps) and a fixed basis matrix maps them to the T steps. Every decoded
/// series is then twice continuously differentiable, so the frame-to-frame jitter that a
/// raw head can produce (and that central-difference physics losses cannot see) is
/// impossible by construction, and the last layer is ~9× smaller.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum OutputBasis {
    /// One value per step (the paper).
    #[default]
    Raw,
    /// Cubic B-spline coefficients, knots every `knot_spacing` steps.
    Spline { knot_spacing: usize },
}

impl OutputBasis {
    /// Values the decoder emits for one series of `t` steps: `t`, or the number of
    /// B-spline coefficients covering steps 0..t−1 (⌈(t−1)/h⌉ + 3).
    pub fn coefficients(self, t: usize) -> usize {
        match self {
            OutputBasis::Raw => t,
            OutputBasis::Spline { knot_spacing } => {
                t.saturating_sub(1).div_ceil(knot_spacing.max(1)) + 3
            }
        }
    }

    /// Command-line form: `raw` or `spline:H`.
    pub fn label(self) -> String {
        match self {
            OutputBasis::Raw => "raw".into(),
            OutputBasis::Spline { knot_spacing } => format!("spline:{knot_spacing}"),
        }
    }
}

/// Which finite differences the physics loss compares with the KBM's right-hand side.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PhysDiff {
    /// The paper's: central differences (one-sided at the ends) against f at the step.
    /// Blind to a series that alternates ±ε every step.
    #[default]
    Central,
    /// Forward difference (q\[t+1\] − q\[t\]) / Δt against the mean of f at t and t+1 (the
    /// trapezoidal rule): sees the alternating mode at full strength.
    Staggered,
}

impl PhysDiff {
    /// Command-line name.
    pub fn as_str(self) -> &'static str {
        match self {
            PhysDiff::Central => "central",
            PhysDiff::Staggered => "staggered",
        }
    }

    /// Parses a command-line name.
    pub fn parse(s: &str) -> Option<PhysDiff> {
        [PhysDiff::Central, PhysDiff::Staggered]
            .into_iter()
            .find(|d| d.as_str() == s)
    }
}

/// Everything that defines a model: variant, architecture, window, normalisation, loss.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelConfig {
    pub variant: Variant,
    /// Window length (steps).
    pub t: usize,
    /// Step (s).
    pub dt: f64,
    /// Hidden widths of the encoder from input to latent (12 linear layers: 11 hidden
    /// widths plus the latent); the decoder mirrors them.
    pub encoder_widths: Vec<usize>,
    pub latent: usize,
    pub norm: Normalization,
    pub phys: PhysWeights,
    /// PITA presets only.
    pub preset: Option<Preset>,
    /// The decoder's output head (absent in cards before it existed: raw).
    #[serde(default)]
    pub basis: OutputBasis,
    /// The physics loss's differences (absent in older cards: central).
    #[serde(default)]
    pub phys_diff: PhysDiff,
}

impl ModelConfig {
    /// The paper's size: 12 + 12 layers, latent 320, about 8 M parameters.
    pub fn paper(variant: Variant) -> ModelConfig {
        ModelConfig {
            variant,
            t: 350,
            dt: crate::kbm::DT,
            encoder_widths: vec![768, 768, 640, 640, 576, 576, 512, 512, 448, 448, 384],
            latent: 320,
            norm: Normalization::default(),
            phys: PhysWeights::default(),
            preset: Preset::of(variant),
            basis: OutputBasis::Raw,
            phys_diff: PhysDiff::Central,
        }
    }

    /// A small model of the same shape (for tests and quick experiments).
    pub fn tiny(variant: Variant, t: usize) -> ModelConfig {
        ModelConfig {
            t,
            encoder_widths: vec![64, 48],
            latent: 16,
            ..ModelConfig::paper(variant)
        }
    }

    /// Layer sizes of the encoder, input first: [2T, widths…, latent].
    pub fn encoder_dims(&self) -> Vec<usize> {
        let mut d = vec![self.t.saturating_mul(2)];
        d.extend(&self.encoder_widths);
        d.push(self.latent);
        d
    }

    /// Layer sizes of the decoder, latent first: [latent, reversed widths…, output].
    pub fn decoder_dims(&self) -> Vec<usize> {
        let mut d = vec![self.latent];
        d.extend(self.encoder_widths.iter().rev());
        d.push(self.head_dim());
        d
    }

    /// Width of the decoder's last layer: the variant's scalars plus, per time series,
    /// one value per step (raw) or its spline coefficients.
    pub fn head_dim(&self) -> usize {
        let (scalars, series) = self.variant.output_layout();
        scalars.saturating_add(series.saturating_mul(self.basis.coefficients(self.t)))
    }

    /// Why this configuration cannot be built (a card from elsewhere may say anything):
    /// sizes must be positive and within [`ModelConfig::MAX_DIM`], the parameters within
    /// [`ModelConfig::MAX_PARAMS`], dt positive.
    pub fn validate(&self) -> Result<(), InvalidConfig> {
        self.check().map_err(InvalidConfig)
    }

    fn check(&self) -> Result<(), String> {
        if self.t == 0 || self.t > Self::MAX_DIM {
            return Err(format!("t = {} (1..={} steps)", self.t, Self::MAX_DIM));
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(format!("dt = {} (a positive number of seconds)", self.dt));
        }
        if self.latent == 0 || self.latent > Self::MAX_DIM {
            return Err(format!("latent = {} (1..={})", self.latent, Self::MAX_DIM));
        }
        if let OutputBasis::Spline { knot_spacing } = self.basis {
            if knot_spacing == 0 || knot_spacing >= self.t {
                return Err(format!(
                    "spline knot spacing {knot_spacing} (1..{} steps)",
                    self.t
                ));
            }
        }
        if let Some(w) = self
            .encoder_widths
            .iter()
            .find(|w| **w == 0 || **w > Self::MAX_DIM)
        {
            return Err(format!("encoder width {w} (1..={})", Self::MAX_DIM));
        }
        let n = self.num_params();
        if n > Self::MAX_PARAMS {
            return Err(format!(
                "{n} parameters (at most {} are loaded)",
                Self::MAX_PARAMS
            ));
        }
        Ok(())
    }

    /// The largest layer width or window length a card may give.
    pub const MAX_DIM: usize = 1 << 16;
    /// The most parameters a card may give (4 GB of f32 weights).
    pub const MAX_PARAMS: usize = 1 << 30;

    /// Number of trainable parameters (weights and biases of all linear layers); saturates
    /// instead of overflowing on absurd sizes.
    pub fn num_params(&self) -> usize {
        let count = |d: &[usize]| {
            d.windows(2).fold(0usize, |acc, w| {
                acc.saturating_add(w[0].saturating_mul(w[1]).saturating_add(w[1]))
            })
        };
        count(&self.encoder_dims()).saturating_add(count(&self.decoder_dims()))
    }
}

/// A model configuration that cannot be built: what is wrong and the range it must be in,
/// e.g. `t = 0 (1..=65536 steps)`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct InvalidConfig(pub String);

/// Normalised input rows (T x then T y, divided by the position scale), f32.
pub fn input_rows<'a>(
    windows: impl IntoIterator<Item = &'a crate::dataset::windows::Window>,
    cfg: &ModelConfig,
) -> Vec<f32> {
    let s = cfg.norm.position;
    let mut out = Vec::new();
    for w in windows {
        out.extend(w.xy.iter().map(|p| (p[0] / s) as f32));
        out.extend(w.xy.iter().map(|p| (p[1] / s) as f32));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_size_is_twelve_layers_each_side_and_about_eight_million() {
        for v in Variant::ALL {
            let c = ModelConfig::paper(v);
            assert_eq!(c.encoder_dims().len() - 1, 12);
            assert_eq!(c.decoder_dims().len() - 1, 12);
            assert_eq!(c.latent, 320);
            let p = c.num_params();
            assert!((7_000_000..10_000_000).contains(&p), "{v}: {p}");
        }
        assert_eq!(
            ModelConfig::paper(Variant::Ae).decoder_dims().last(),
            Some(&700)
        );
        assert_eq!(
            ModelConfig::paper(Variant::Action).decoder_dims().last(),
            Some(&704)
        );
        assert_eq!(
            ModelConfig::paper(Variant::PitaRec).decoder_dims().last(),
            Some(&2100)
        );
    }

    #[test]
    fn schedule_matches_the_paper_formula() {
        // Starts at e^-m, reaches 1 at γ τ_max and stays there.
        assert!((schedule_alpha(0, 1000, 0.595, 5.0) - (-5.0f64).exp()).abs() < 1e-15);
        assert_eq!(schedule_alpha(595, 1000, 0.595, 5.0), 1.0);
        assert_eq!(schedule_alpha(999, 1000, 0.032, 5.0), 1.0);
        let mid = schedule_alpha(300, 1000, 0.6, 5.0);
        assert!((mid - (5.0f64 * (0.5 - 1.0)).exp()).abs() < 1e-12);
        let p = Preset::of(Variant::PitaPhy).unwrap();
        assert_eq!((p.lambda1, p.lambda2, p.gamma), (1.030e-4, 3.012e-2, 0.032));
        assert!(Preset::of(Variant::Ae).is_none());
    }

    #[test]
    fn variant_names_round_trip() {
        for v in Variant::ALL {
            assert_eq!(Variant::parse(v.as_str()), Some(v));
            let j = serde_json::to_string(&v).unwrap();
            assert_eq!(j, format!("\"{}\"", v.as_str()));
        }
        assert_eq!(Variant::parse("pita"), None);
    }
}
