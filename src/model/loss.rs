//! The three variants' losses on batches, in physical units (m, rad, m/s, 1/m, m/s²):
//! decoding the raw outputs, RK4 integration of the KBM inside autodiff (action-space
//! model), central finite differences and the physical loss (PITA).
//!
//! Layouts. Inputs: [batch, 2T] = T x-positions then T y-positions, divided by
//! `norm.position`. Outputs: `ae` [x(T), y(T)]; `action` [x0, y0, θ0, v0, κ(T), a(T)];
//! `pita` [x(T), y(T), θ(T), v(T), κ(T), a(T)], each block divided by its scale.
//! Losses are sums over the T steps (the paper's ‖·‖²), averaged over the batch.

use burn::prelude::*;

use super::{ModelConfig, PhysDiff, Variant};

/// Columns `a..b` of a [batch, n] tensor.
fn cols(t: &Tensor<2>, a: usize, b: usize) -> Tensor<2> {
    t.clone().slice(s![.., a..b])
}

/// Sum over steps, mean over the batch: [batch, T] → [1].
fn sum_mean(t: Tensor<2>) -> Tensor<1> {
    t.sum_dim(1).mean()
}

/// Time derivative along dim 1 by central differences, one-sided at the ends
/// (`numpy.gradient` convention, as [`crate::kbm::gradient`]).
pub fn time_gradient(x: &Tensor<2>, dt: f64) -> Tensor<2> {
    let [_, t] = x.dims();
    let first = (cols(x, 1, 2) - cols(x, 0, 1)).div_scalar(dt);
    let last = (cols(x, t - 1, t) - cols(x, t - 2, t - 1)).div_scalar(dt);
    if t == 2 {
        return Tensor::cat(vec![first, last], 1);
    }
    let mid = (cols(x, 2, t) - cols(x, 0, t - 2)).div_scalar(2.0 * dt);
    Tensor::cat(vec![first, mid, last], 1)
}

/// States and controls over T steps, each [batch, T], physical units.
#[derive(Debug, Clone)]
pub struct Trajectory {
    pub x: Tensor<2>,
    pub y: Tensor<2>,
    pub theta: Tensor<2>,
    pub v: Tensor<2>,
    pub kappa: Tensor<2>,
    pub a: Tensor<2>,
}

/// RK4 of the KBM from initial states (each [batch, 1]) under controls held over each
/// step (κ, a: [batch, T]; step t → t+1 uses control t, the last control is unused):
/// returns x, y, θ, v at the T steps, [batch, T] each. The same scheme as
/// [`crate::kbm::rk4_step`], but not a loop of T steps: with controls constant over a
/// step the KBM is a chain (v needs only a; θ needs v, κ; x, y need θ, v), so RK4's
/// v-update is h·a, its θ-update h·κ·(v + h·a/2), and each step's x, y increments follow
/// from (θ_k, v_k, κ_k, a_k) alone. Every state is then a prefix sum of increments, and
/// autodiff records some forty tensor ops instead of forty per step.
pub fn rk4_rollout(
    s0: [Tensor<2>; 4],
    kappa: &Tensor<2>,
    a: &Tensor<2>,
    dt: f64,
) -> [Tensor<2>; 4] {
    let [_, t] = kappa.dims();
    let [x0, y0, th0, v0] = s0;
    if t < 2 {
        return [x0, y0, th0, v0];
    }
    let h = dt;
    let prefix = |start: Tensor<2>, inc: Tensor<2>| Tensor::cat(vec![start, inc], 1).cumsum(1);
    let kk = cols(kappa, 0, t - 1);
    let ak = cols(a, 0, t - 1);
    let v = prefix(v0, ak.clone().mul_scalar(h));
    let vk = cols(&v, 0, t - 1);
    let v2 = vk.clone() + ak.clone().mul_scalar(h / 2.0);
    let v4 = vk.clone() + ak.mul_scalar(h);
    let th = prefix(th0, (v2.clone() * kk.clone()).mul_scalar(h));
    let thk = cols(&th, 0, t - 1);
    let th2 = thk.clone() + (vk.clone() * kk.clone()).mul_scalar(h / 2.0);
    let th3 = thk.clone() + (v2.clone() * kk.clone()).mul_scalar(h / 2.0);
    let th4 = thk.clone() + (v2.clone() * kk).mul_scalar(h);
    let dx = vk.clone() * thk.clone().cos()
        + (v2.clone() * th2.clone().cos()).mul_scalar(2.0)
        + (v2.clone() * th3.clone().cos()).mul_scalar(2.0)
        + v4.clone() * th4.clone().cos();
    let dy = vk * thk.sin()
        + (v2.clone() * th2.sin()).mul_scalar(2.0)
        + (v2 * th3.sin()).mul_scalar(2.0)
        + v4 * th4.sin();
    let x = prefix(x0, dx.mul_scalar(h / 6.0));
    let y = prefix(y0, dy.mul_scalar(h / 6.0));
    [x, y, th, v]
}

/// The trajectory a variant's raw outputs describe: positions always; states and
/// controls for `action` (integrated) and `pita` (direct). `ae` gives positions only.
pub fn decode_outputs(
    cfg: &ModelConfig,
    out: &Tensor<2>,
) -> (Tensor<2>, Tensor<2>, Option<Trajectory>) {
    let t = cfg.t;
    let n = &cfg.norm;
    match cfg.variant {
        Variant::Ae => {
            let x = cols(out, 0, t).mul_scalar(n.position);
            let y = cols(out, t, 2 * t).mul_scalar(n.position);
            (x, y, None)
        }
        Variant::Action => {
            let s0 = [
                cols(out, 0, 1).mul_scalar(n.position),
                cols(out, 1, 2).mul_scalar(n.position),
                cols(out, 2, 3).mul_scalar(n.heading),
                cols(out, 3, 4).mul_scalar(n.speed),
            ];
            let kappa = cols(out, 4, 4 + t).mul_scalar(n.curvature);
            let a = cols(out, 4 + t, 4 + 2 * t).mul_scalar(n.acceleration);
            let [x, y, theta, v] = rk4_rollout(s0, &kappa, &a, cfg.dt);
            let tr = Trajectory {
                x: x.clone(),
                y: y.clone(),
                theta,
                v,
                kappa,
                a,
            };
            (x, y, Some(tr))
        }
        Variant::PitaRec | Variant::PitaPhy => {
            let tr = Trajectory {
                x: cols(out, 0, t).mul_scalar(n.position),
                y: cols(out, t, 2 * t).mul_scalar(n.position),
                theta: cols(out, 2 * t, 3 * t).mul_scalar(n.heading),
                v: cols(out, 3 * t, 4 * t).mul_scalar(n.speed),
                kappa: cols(out, 4 * t, 5 * t).mul_scalar(n.curvature),
                a: cols(out, 5 * t, 6 * t).mul_scalar(n.acceleration),
            };
            (tr.x.clone(), tr.y.clone(), Some(tr))
        }
    }
}

/// L_rec = Σ_t ‖p̂_t − p_t‖² (m²), batch mean. `input` is the normalised input batch.
pub fn reconstruction_loss(
    cfg: &ModelConfig,
    x: &Tensor<2>,
    y: &Tensor<2>,
    input: &Tensor<2>,
) -> Tensor<1> {
    let t = cfg.t;
    let xt = cols(input, 0, t).mul_scalar(cfg.norm.position);
    let yt = cols(input, t, 2 * t).mul_scalar(cfg.norm.position);
    position_distance_rows(x, y, &xt, &yt).mean()
}

/// Σ_t ‖p_t − q_t‖² (m²) per row, as a column: L_rec's distance between two batches of
/// position series (before the batch mean), also the `--mix-lerp` term's.
pub fn position_distance_rows(
    x: &Tensor<2>,
    y: &Tensor<2>,
    xq: &Tensor<2>,
    yq: &Tensor<2>,
) -> Tensor<2> {
    ((x.clone() - xq.clone()).powi_scalar(2) + (y.clone() - yq.clone()).powi_scalar(2)).sum_dim(1)
}

/// The six unweighted terms of L_phy (batch means of sums over steps): the ODE
/// residuals ẋ − v cos θ, ẏ − v sin θ, θ̇ − vκ, v̇ − a, then ‖κ‖², ‖a‖². With
/// [`PhysDiff::Central`] (the paper's) the derivative is the central difference at each
/// step, against f at that step (T residuals); with [`PhysDiff::Staggered`] it is the
/// forward difference between steps, against the mean of f at both ends (T − 1
/// residuals), which also sees a series that alternates every step.
pub fn physics_terms(tr: &Trajectory, dt: f64, diff: PhysDiff) -> [Tensor<1>; 6] {
    let fx = tr.v.clone() * tr.theta.clone().cos();
    let fy = tr.v.clone() * tr.theta.clone().sin();
    let fth = tr.v.clone() * tr.kappa.clone();
    let fv = tr.a.clone();
    let residual = |q: &Tensor<2>, f: Tensor<2>| match diff {
        PhysDiff::Central => time_gradient(q, dt) - f,
        PhysDiff::Staggered => {
            let [_, t] = q.dims();
            if t < 2 {
                return q.clone().mul_scalar(0.0);
            }
            let fd = (cols(q, 1, t) - cols(q, 0, t - 1)).div_scalar(dt);
            fd - (cols(&f, 1, t) + cols(&f, 0, t - 1)).mul_scalar(0.5)
        }
    };
    [
        sum_mean(residual(&tr.x, fx).powi_scalar(2)),
        sum_mean(residual(&tr.y, fy).powi_scalar(2)),
        sum_mean(residual(&tr.theta, fth).powi_scalar(2)),
        sum_mean(residual(&tr.v, fv).powi_scalar(2)),
        sum_mean(tr.kappa.clone().powi_scalar(2)),
        sum_mean(tr.a.clone().powi_scalar(2)),
    ]
}

/// L_phy = Σ w_i term_i.
pub fn weighted_physics(terms: &[Tensor<1>; 6], w: &[f64; 6]) -> Tensor<1> {
    let mut phy = terms[0].clone().mul_scalar(w[0]);
    for (t, wi) in terms.iter().zip(w).skip(1) {
        phy = phy + t.clone().mul_scalar(*wi);
    }
    phy
}

/// One batch's loss and its parts.
#[derive(Debug, Clone)]
pub struct Loss {
    /// What the optimiser minimises.
    pub total: Tensor<1>,
    /// L_rec (m² per window).
    pub rec: Tensor<1>,
    /// PITA only: the six unweighted L_phy terms.
    pub phy: Option<[Tensor<1>; 6]>,
}

/// The loss of a variant for raw outputs `out` of normalised inputs `input`;
/// `alpha` is the PITA schedule value at this step (ignored otherwise).
/// `ae` and `action` minimise L_rec; PITA minimises λ1 L_rec + α λ2 Σ w_i term_i.
pub fn loss(cfg: &ModelConfig, out: &Tensor<2>, input: &Tensor<2>, alpha: f64) -> Loss {
    let (x, y, tr) = decode_outputs(cfg, out);
    let rec = reconstruction_loss(cfg, &x, &y, input);
    match (cfg.variant.is_pita(), tr, cfg.preset) {
        (true, Some(tr), Some(p)) => {
            let terms = physics_terms(&tr, cfg.dt, cfg.phys_diff);
            let phy = weighted_physics(&terms, &cfg.phys.w);
            let total = rec.clone().mul_scalar(p.lambda1) + phy.mul_scalar(alpha * p.lambda2);
            Loss {
                total,
                rec,
                phy: Some(terms),
            }
        }
        _ => Loss {
            total: rec.clone(),
            rec,
            phy: None,
        },
    }
}
