//! KBM projection: the exact kinematic-bicycle trajectory nearest to a decoded position
//! series. A decoder's positions and states may disagree (PITA's positions jitter while its
//! states stay calm); the projection replaces both by one series — an initial state and
//! per-step controls rolled out with [`kbm::rk4_step`] — so that what is shown, checked
//! and exported is one physically consistent trajectory.
//!
//! The problem, per frame k = 0..T−1, state z = (x, y, θ, v, κ, a), inputs w = (κ̇, j):
//!
//! ```text
//! (x, y, θ, v)[k+1] = RK4((x, y, θ, v)[k], (κ[k], a[k]), Δt)     κ[k+1] = κ[k] + Δt κ̇[k]
//!                                                                a[k+1] = a[k] + Δt j[k]
//! J = Σ_k ‖(x, y)[k] − p[k]‖² + w_v·max(0, v_floor − v[k])²
//!   + Σ_k w_κ̇ κ̇[k]² + w_j j[k]²  + Σ_i prior_i (z[0]_i − ref_i)²
//! ```
//!
//! Solver: Gauss–Newton over states and inputs with the Riccati (iLQR) recursion, O(T) per
//! iteration. The first iteration linearises about the central-difference inversion of the
//! positions (an infeasible guess: its one-step defects enter the recursion as affine terms,
//! as in multiple shooting) and rolls out with the feedback gains; later iterations are
//! iLQR steps with a backtracking line search on J. The speed floor's weight rises to the
//! settings' in stages (a stiff floor from the start traps a standing vehicle at it).
//! A first start not converged after `RESTART_ITERATIONS` iterations or `RESTART_ROLLOUTS`
//! trial rollouts is paused and a second solve starts from the tracking rollout: a slow
//! decode's inverted heading can lead the first start into a local minimum that drives a
//! loop. The second answer wins outright if it ends below the paused first's J (the first
//! would have cost a hundred more iterations); otherwise the first resumes exactly where it
//! stopped, runs to its end, and the better answer is kept.
//! Every iterate is a rollout; a step's
//! four RK4 stages are evaluated once per trial and their sines and cosines reused for the
//! accepted step's Jacobian, and the answer is rolled out once more with
//! [`kbm::rk4_step`] itself, so it is that function's exact rollout.
//! `tests/reference/projection.py` solves the same problem with scipy's `least_squares`.

// The 6 × 6 kernels below read as the algebra they implement with explicit indices.
#![allow(clippy::needless_range_loop)]

use serde::{Deserialize, Serialize};

use crate::geometry::P2;
use crate::kbm::{self, Control, State, DT};

/// Weights and stopping rule of the projection.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ProjectionSettings {
    /// Weight of κ̇² per step ((1/(m·s))⁻² m²): steering smoothness.
    pub w_curvature_rate: f64,
    /// Weight of jerk² per step ((m/s³)⁻² m²).
    pub w_jerk: f64,
    /// Weight of the one-sided speed penalty below `v_floor` ((m/s)⁻² m²).
    pub w_speed_floor: f64,
    /// The speed the penalty keeps the rollout above (m/s): a small margin so that v ≥ 0.
    pub v_floor: f64,
    /// Weights of the initial state's distance to the inversion's (x, y, θ, v, κ, a):
    /// only there to fix what the positions do not observe (θ of a vehicle that never
    /// moves, κ at standstill).
    pub prior: [f64; 6],
    /// Gauss–Newton iterations at most (per stage of the speed-floor continuation).
    pub max_iterations: usize,
    /// Converged when an iteration lowers J by less than this fraction; at the iteration
    /// cap, 100× this still counts (slow linear convergence on a decode far from any KBM
    /// path), anything more is an error.
    pub tolerance: f64,
    /// Best effort within this many trial rollouts (None: converge or fail). Every iterate
    /// is an exact rollout, so one that stops at the budget or the iteration cap is still a
    /// KBM trajectory, only further from the decode than the optimum; its report says it
    /// did not converge and its displacement how far it is. For mining, which bounds the
    /// displacement itself and cannot afford the hard cases' hundred line-search steps.
    #[serde(default)]
    pub rollout_budget: Option<usize>,
}

impl Default for ProjectionSettings {
    /// Smoothness weights that put the filter's cut-off near 0.5 Hz (w_j ≈ ω_c⁻⁶ for jerk;
    /// w_κ̇ ≈ w_j·v⁴ at 8 m/s for the lateral direction): the manoeuvres of road vehicles
    /// at a roundabout (braking, turning in and out) take seconds, a decoder's jitter is
    /// faster. Chosen by `cargo run --release --example projection_weights`: on the
    /// bundled sample, pita-phy's reconstructions project feasible on 52 of 53 tracks at
    /// 0.5 Hz (0.16 m mean displacement), on 23 at 0.75 Hz (0.17 m), and from 1 Hz up some
    /// do not converge.
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl ProjectionSettings {
    /// [`Default::default`] as a constant.
    pub const DEFAULT: ProjectionSettings = ProjectionSettings {
        w_curvature_rate: 4.0,
        w_jerk: 1e-3,
        w_speed_floor: 1e6,
        v_floor: 1e-3,
        prior: [0.0, 0.0, 1e-6, 1e-6, 1e-6, 1e-6],
        max_iterations: 200,
        tolerance: 1e-7,
        rollout_budget: None,
    };
}

/// What a generated variant is made of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Output {
    /// The KBM projection of the decoded positions (the default).
    Projected(ProjectionSettings),
    /// The decoder's own output, checked as written.
    Raw,
}

impl Default for Output {
    fn default() -> Self {
        Output::Projected(ProjectionSettings::default())
    }
}

impl Output {
    /// The kind, as recorded in a scenario's provenance.
    pub fn kind(&self) -> OutputKind {
        match self {
            Output::Projected(_) => OutputKind::Projected,
            Output::Raw => OutputKind::Raw,
        }
    }
}

/// `projected` or `raw`, as written in `pita-scenario/2`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OutputKind {
    Projected,
    Raw,
}

impl OutputKind {
    /// What `pita-scenario/1` files hold (the decoder's output).
    pub fn legacy() -> OutputKind {
        OutputKind::Raw
    }
}

/// How far the projection moved the positions, and what it cost.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ProjectionReport {
    /// RMS of ‖projected − decoded‖ over the frames (m).
    pub displacement_rmse: f64,
    /// Largest ‖projected − decoded‖ (m) and its frame.
    pub displacement_max: f64,
    pub displacement_max_frame: u32,
    /// J at the solution.
    pub cost: f64,
    /// Gauss–Newton iterations of the solve this answer came from (a restarted projection
    /// ran a first one too, see [`project_with`]).
    pub iterations: usize,
    /// False for a best-effort answer that stopped at its budget before J settled
    /// ([`ProjectionSettings::rollout_budget`]).
    #[serde(default = "converged_default")]
    pub converged: bool,
    /// The settings it was solved with (weights, stopping rule, budget): with the decode
    /// they reproduce the answer (None in files written before they were recorded).
    #[serde(default)]
    pub settings: Option<ProjectionSettings>,
}

fn converged_default() -> bool {
    true
}

/// An exact KBM rollout: `states[k + 1] = RK4(states[k], controls[k])`; the last control
/// drives no step (it is the augmented state's κ, a at the last frame).
#[derive(Debug, Clone, PartialEq)]
pub struct Projection {
    pub states: Vec<State>,
    pub controls: Vec<Control>,
    pub report: ProjectionReport,
}

/// Why a series could not be projected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProjectionError {
    #[error("decoded position at frame {frame} is not finite")]
    NonFinite { frame: u32 },
    #[error("a projection needs at least 3 frames, got {0}")]
    TooShort(usize),
    #[error("KBM projection keeps the speed negative ({speed:.2e} m/s) at frame {frame}")]
    NegativeSpeed { frame: u32, speed: f64 },
    #[error(
        "KBM projection did not converge in {iterations} iterations (last relative change \
         {change:.1e}); largest displacement {displacement:.3} m at frame {frame}"
    )]
    NotConverged {
        iterations: usize,
        change: f64,
        displacement: f64,
        frame: u32,
    },
}

type V6 = [f64; 6];
type M6 = [[f64; 6]; 6];
/// One Gauss–Newton step: the initial-state change, per-step feed-forward and feedback.
type GnStep = (V6, Vec<[f64; 2]>, Vec<[[f64; 6]; 2]>);

fn state6(z: &V6) -> (State, Control) {
    (
        State {
            x: z[0],
            y: z[1],
            theta: z[2],
            v: z[3],
        },
        Control {
            kappa: z[4],
            a: z[5],
        },
    )
}

/// One step of the augmented model.
fn step(z: &V6, w: [f64; 2], dt: f64) -> V6 {
    let (s, u) = state6(z);
    let n = kbm::rk4_step(s, u, dt);
    [n.x, n.y, n.theta, n.v, z[4] + dt * w[0], z[5] + dt * w[1]]
}

/// The four RK4 stages' (sin θ, cos θ, v): all a step's Jacobian needs besides κ.
type Stages = [[f64; 3]; 4];

/// The RK4 step of the augmented model, with its stages kept for [`jac_from`] (the sines
/// and cosines of the stage headings are most of a projection's time: a line search's
/// trial steps compute them once, and the accepted one's Jacobian reuses them).
fn step_stages(z: &V6, w: [f64; 2], dt: f64) -> (V6, Stages) {
    let (kappa, a) = (z[4], z[5]);
    let mut sum = [0.0; 4];
    let mut prev_k = [0.0; 4];
    let mut stages = [[0.0; 3]; 4];
    let (sin0, cos0) = z[2].sin_cos();
    for (stage, (c, wgt)) in [(0.0, 1.0), (0.5, 2.0), (0.5, 2.0), (1.0, 1.0)]
        .into_iter()
        .enumerate()
    {
        let ch = c * dt;
        let v = z[3] + ch * prev_k[3];
        // The later stages turn the heading by a small δ: sin and cos of θ + δ by the
        // angle sum, with δ's own by their series (exact to rounding for |δ| < 0.1).
        let (sin, cos) = if stage == 0 {
            (sin0, cos0)
        } else {
            let d = ch * prev_k[2];
            if d.abs() < 0.1 {
                let (sd, cd) = small_sin_cos(d);
                (sin0 * cd + cos0 * sd, cos0 * cd - sin0 * sd)
            } else {
                (z[2] + d).sin_cos()
            }
        };
        stages[stage] = [sin, cos, v];
        prev_k = [v * cos, v * sin, v * kappa, a];
        for r in 0..4 {
            sum[r] += wgt * prev_k[r];
        }
    }
    let next = [
        z[0] + dt / 6.0 * sum[0],
        z[1] + dt / 6.0 * sum[1],
        z[2] + dt / 6.0 * sum[2],
        z[3] + dt / 6.0 * sum[3],
        z[4] + dt * w[0],
        z[5] + dt * w[1],
    ];
    (next, stages)
}

/// sin δ and cos δ by their Taylor series to δ⁹ and δ¹⁰: for |δ| < 0.1 the first term left
/// out is below 3e-19.
fn small_sin_cos(d: f64) -> (f64, f64) {
    let d2 = d * d;
    let sin = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0 * (1.0 - d2 / 72.0))));
    let cos = 1.0
        - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0 * (1.0 - d2 / 56.0 * (1.0 - d2 / 90.0))));
    (sin, cos)
}

/// ∂(x, y, θ, v)[k+1] / ∂z[k] of the step whose stages are `st`, differentiated stage by
/// stage. The x, y columns are the identity's: position does not enter the dynamics.
fn jac_from(z: &V6, st: &Stages, dt: f64) -> [[f64; 6]; 4] {
    let kappa = z[4];
    let mut acc = [[0.0; 6]; 4];
    let mut prev_j = [[0.0; 6]; 4];
    for (stage, (c, wgt)) in [(0.0, 1.0), (0.5, 2.0), (0.5, 2.0), (1.0, 1.0)]
        .into_iter()
        .enumerate()
    {
        let ch = c * dt;
        let [sin, cos, v] = st[stage];
        // Only θ and v enter the stage derivatives, and x, y enter nothing: columns 0
        // and 1 of every stage Jacobian are zero.
        let mut ds = [[0.0; 6]; 4];
        for r in 2..4 {
            for col in 2..6 {
                let e = if r == col { 1.0 } else { 0.0 };
                ds[r][col] = e + if stage == 0 { 0.0 } else { ch * prev_j[r][col] };
            }
        }
        let mut j = [[0.0; 6]; 4];
        for col in 2..6 {
            j[0][col] = -v * sin * ds[2][col] + cos * ds[3][col];
            j[1][col] = v * cos * ds[2][col] + sin * ds[3][col];
            j[2][col] = kappa * ds[3][col];
        }
        j[2][4] += v;
        j[3][5] = 1.0;
        for r in 0..4 {
            for col in 2..6 {
                acc[r][col] += wgt * j[r][col];
            }
        }
        prev_j = j;
    }
    let mut out = [[0.0; 6]; 4];
    for r in 0..4 {
        for col in 0..6 {
            out[r][col] = if r == col { 1.0 } else { 0.0 } + dt / 6.0 * acc[r][col];
        }
    }
    out
}

/// The step and its Jacobian together (tests compare them with kbm's step and with
/// finite differences).
#[cfg(test)]
fn step_jac(z: &V6, w: [f64; 2], dt: f64) -> (V6, [[f64; 6]; 4]) {
    let (next, st) = step_stages(z, w, dt);
    (next, jac_from(z, &st, dt))
}

/// Per step k < n − 1: the step from z[k] under w[k] and its stages.
type Lin = Vec<(V6, Stages)>;

fn linearise(z: &[V6], w: &[[f64; 2]], dt: f64) -> Lin {
    z.iter()
        .zip(w)
        .map(|(zk, wk)| step_stages(zk, *wk, dt))
        .collect()
}

/// The full 6 × 6 state Jacobian (the κ, a rows are the identity).
fn full_a(j: &[[f64; 6]; 4]) -> M6 {
    let mut a = [[0.0; 6]; 6];
    a[..4].copy_from_slice(j);
    a[4][4] = 1.0;
    a[5][5] = 1.0;
    a
}

struct Problem<'a> {
    target: &'a [P2],
    s: ProjectionSettings,
    reference: V6,
    dt: f64,
}

impl Problem<'_> {
    fn cost(&self, z: &[V6], w: &[[f64; 2]]) -> f64 {
        let s = &self.s;
        let mut j = 0.0;
        for (zk, p) in z.iter().zip(self.target) {
            let (dx, dy) = (zk[0] - p[0], zk[1] - p[1]);
            let low = (s.v_floor - zk[3]).max(0.0);
            j += dx * dx + dy * dy + s.w_speed_floor * low * low;
        }
        for wk in w {
            j += s.w_curvature_rate * wk[0] * wk[0] + s.w_jerk * wk[1] * wk[1];
        }
        for i in 0..6 {
            let d = z[0][i] - self.reference[i];
            j += s.prior[i] * d * d;
        }
        j
    }

    /// Gradient and Gauss–Newton Hessian (diagonal) of the stage cost at z[k].
    fn stage(&self, k: usize, zk: &V6) -> (V6, V6) {
        let p = self.target[k];
        let mut q = [0.0; 6];
        let mut h = [0.0; 6];
        q[0] = 2.0 * (zk[0] - p[0]);
        q[1] = 2.0 * (zk[1] - p[1]);
        h[0] = 2.0;
        h[1] = 2.0;
        let low = self.s.v_floor - zk[3];
        if low > 0.0 {
            q[3] = -2.0 * self.s.w_speed_floor * low;
            h[3] = 2.0 * self.s.w_speed_floor;
        }
        (q, h)
    }

    /// One Gauss–Newton step about (z, w): the initial-state change and, per step, the
    /// feed-forward and feedback of the inputs. `z` need not be a rollout of `w` (the
    /// defects are part of the linear model).
    fn backward(&self, z: &[V6], w: &[[f64; 2]], lin: &Lin, mu: f64) -> GnStep {
        let n = z.len();
        let dt = self.dt;
        let s = &self.s;
        let (q, h) = self.stage(n - 1, &z[n - 1]);
        let mut pm: M6 = [[0.0; 6]; 6];
        for i in 0..6 {
            pm[i][i] = h[i];
        }
        let mut pv: V6 = q;
        let mut kff = vec![[0.0; 2]; n - 1];
        let mut kfb = vec![[[0.0; 6]; 2]; n - 1];
        for k in (0..n - 1).rev() {
            let (next, stages) = &lin[k];
            let mut pp = pv;
            for i in 0..6 {
                let d: f64 = (0..6).map(|j| pm[i][j] * (next[j] - z[k + 1][j])).sum();
                pp[i] += d;
            }
            let a = full_a(&jac_from(&z[k], stages, dt));
            // P·A. A is upper triangular (a state only moves those before it in x, y, θ,
            // v, κ, a), so the sums run to the diagonal.
            let mut pa = [[0.0; 6]; 6];
            for i in 0..6 {
                for j in 0..6 {
                    let mut acc = 0.0;
                    for l in 0..=j {
                        acc += pm[i][l] * a[l][j];
                    }
                    pa[i][j] = acc;
                }
            }
            let (qk, hk) = self.stage(k, &z[k]);
            // Qz = q + Aᵀ pp; Qzz = H + Aᵀ P A.
            let mut qz = qk;
            let mut qzz = [[0.0; 6]; 6];
            for i in 0..6 {
                let mut acc = 0.0;
                for l in 0..=i {
                    acc += a[l][i] * pp[l];
                }
                qz[i] += acc;
                for j in i..6 {
                    let mut acc = 0.0;
                    for l in 0..=i {
                        acc += a[l][i] * pa[l][j];
                    }
                    qzz[i][j] = acc;
                    qzz[j][i] = acc;
                }
                qzz[i][i] += hk[i];
            }
            // Inputs act on κ, a only (B = Δt on those rows).
            let qw = [
                2.0 * s.w_curvature_rate * w[k][0] + dt * pp[4],
                2.0 * s.w_jerk * w[k][1] + dt * pp[5],
            ];
            let qww = [
                [
                    2.0 * s.w_curvature_rate + dt * dt * pm[4][4] + mu * s.w_curvature_rate,
                    dt * dt * pm[4][5],
                ],
                [
                    dt * dt * pm[5][4],
                    2.0 * s.w_jerk + dt * dt * pm[5][5] + mu * s.w_jerk,
                ],
            ];
            let mut qwz = [[0.0; 6]; 2];
            for j in 0..6 {
                qwz[0][j] = dt * pa[4][j];
                qwz[1][j] = dt * pa[5][j];
            }
            let det = qww[0][0] * qww[1][1] - qww[0][1] * qww[1][0];
            let inv = [
                [qww[1][1] / det, -qww[0][1] / det],
                [-qww[1][0] / det, qww[0][0] / det],
            ];
            let kf = [
                -(inv[0][0] * qw[0] + inv[0][1] * qw[1]),
                -(inv[1][0] * qw[0] + inv[1][1] * qw[1]),
            ];
            let mut kb = [[0.0; 6]; 2];
            for j in 0..6 {
                kb[0][j] = -(inv[0][0] * qwz[0][j] + inv[0][1] * qwz[1][j]);
                kb[1][j] = -(inv[1][0] * qwz[0][j] + inv[1][1] * qwz[1][j]);
            }
            // V_k: P = Qzz + Qwzᵀ K, p = Qz + Qwzᵀ k.
            for i in 0..6 {
                pv[i] = qz[i] + qwz[0][i] * kf[0] + qwz[1][i] * kf[1];
                for j in i..6 {
                    let v = qzz[i][j] + qwz[0][i] * kb[0][j] + qwz[1][i] * kb[1][j];
                    pm[i][j] = v;
                    pm[j][i] = v;
                }
            }
            kff[k] = kf;
            kfb[k] = kb;
        }
        // The initial state is free: minimise V_0 plus the prior.
        for i in 0..6 {
            pm[i][i] += 2.0 * s.prior[i] + 1e-12 + mu * pm[i][i];
            pv[i] += 2.0 * s.prior[i] * (z[0][i] - self.reference[i]);
        }
        let dz0 = solve6(pm, pv.map(|x| -x));
        (dz0, kff, kfb)
    }

    /// The rollout of the step's law with step size `alpha`.
    fn forward(
        &self,
        z: &[V6],
        w: &[[f64; 2]],
        gn: &GnStep,
        alpha: f64,
    ) -> (Vec<V6>, Vec<[f64; 2]>, Lin) {
        let n = z.len();
        let (dz0, kff, kfb) = gn;
        let mut lin = Vec::with_capacity(n - 1);
        let mut nz = Vec::with_capacity(n);
        let mut nw = Vec::with_capacity(n - 1);
        let mut cur = [0.0; 6];
        for i in 0..6 {
            cur[i] = z[0][i] + alpha * dz0[i];
        }
        nz.push(cur);
        for k in 0..n - 1 {
            let mut dz = [0.0; 6];
            for i in 0..6 {
                dz[i] = cur[i] - z[k][i];
            }
            let mut wk = w[k];
            for r in 0..2 {
                wk[r] += alpha * kff[k][r];
                for i in 0..6 {
                    wk[r] += kfb[k][r][i] * dz[i];
                }
            }
            let (next, stages) = step_stages(&cur, wk, self.dt);
            lin.push((next, stages));
            cur = next;
            nz.push(cur);
            nw.push(wk);
        }
        (nz, nw, lin)
    }
}

/// Solves the symmetric positive definite system M x = b (Cholesky).
fn solve6(m: M6, b: V6) -> V6 {
    let mut l = [[0.0; 6]; 6];
    for i in 0..6 {
        for j in 0..=i {
            let mut s = m[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                l[i][i] = s.max(1e-300).sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    let mut y = [0.0; 6];
    for i in 0..6 {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i][k] * y[k];
        }
        y[i] = s / l[i][i];
    }
    let mut x = [0.0; 6];
    for i in (0..6).rev() {
        let mut s = y[i];
        for k in i + 1..6 {
            s -= l[k][i] * x[k];
        }
        x[i] = s / l[i][i];
    }
    x
}

/// The inputs (κ̇, jerk) per step that move the augmented states `z` from one frame to the
/// next.
fn inputs_of(z: &[V6], dt: f64) -> Vec<[f64; 2]> {
    z.windows(2)
        .map(|p| [(p[1][4] - p[0][4]) / dt, (p[1][5] - p[0][5]) / dt])
        .collect()
}

/// A rollout's states and controls as the solver's augmented states and inputs.
fn augmented(states: &[State], controls: &[Control], dt: f64) -> (Vec<V6>, Vec<[f64; 2]>) {
    let z: Vec<V6> = states
        .iter()
        .zip(controls)
        .map(|(s, u)| [s.x, s.y, s.theta, s.v, u.kappa, u.a])
        .collect();
    let w = inputs_of(&z, dt);
    (z, w)
}

/// Half width (frames) of the moving average the initial guess is inverted from.
const WARM_SMOOTHING: usize = 4;

/// The initial guess: central-difference inversion of the positions after a ±4-frame
/// moving average (a jittery decode's raw differences would start the solver far from
/// any smooth path), κ and a clipped to what a vehicle can do.
fn warm_start(xy: &[P2], dt: f64) -> (Vec<V6>, Vec<[f64; 2]>) {
    let n = xy.len();
    let smooth: Vec<P2> = (0..n)
        .map(|k| {
            let h = WARM_SMOOTHING.min(k).min(n - 1 - k);
            let (mut sx, mut sy) = (0.0, 0.0);
            for p in &xy[k - h..=k + h] {
                sx += p[0];
                sy += p[1];
            }
            let m = (2 * h + 1) as f64;
            [sx / m, sy / m]
        })
        .collect();
    let mut sc = kbm::invert_positions(&smooth, dt);
    // A forward-only model cannot reverse. Where the direction of motion turns by more
    // than 90° in one step the positions change between driving forwards and backwards;
    // the majority of the steps is taken as forwards, and on the others the guess is a
    // standstill facing against the motion rather than a half turn on the spot.
    let mut sign = vec![true; n];
    for k in 1..n {
        let d = crate::geometry::wrap_pi(sc.states[k].theta - sc.states[k - 1].theta);
        sign[k] = if d.abs() > std::f64::consts::FRAC_PI_2 {
            !sign[k - 1]
        } else {
            sign[k - 1]
        };
    }
    let forward = 2 * sign.iter().filter(|s| **s).count() >= n;
    let reversing: Vec<bool> = sign.iter().map(|s| *s != forward).collect();
    let mut theta: Vec<f64> = sc
        .states
        .iter()
        .zip(&reversing)
        .map(|(s, &r)| s.theta + if r { std::f64::consts::PI } else { 0.0 })
        .collect();
    crate::geometry::unwrap_angles(&mut theta);
    for ((s, th), &r) in sc.states.iter_mut().zip(theta).zip(&reversing) {
        s.theta = th;
        if r {
            s.v = 0.0;
        }
    }
    let z: Vec<V6> = sc
        .states
        .iter()
        .zip(&sc.controls)
        .zip(&reversing)
        .map(|((s, u), &rev)| {
            let (kappa, a) = if rev { (0.0, 0.0) } else { (u.kappa, u.a) };
            [
                s.x,
                s.y,
                s.theta,
                s.v,
                kappa.clamp(-0.5, 0.5),
                a.clamp(-10.0, 10.0),
            ]
        })
        .collect();
    let w = inputs_of(&z, dt);
    (z, w)
}

/// An exact rollout that follows the smoothed path of `guide` (its positions and speeds):
/// speed held to the guide's, curvature by pure pursuit of the point 0.4 s ahead. Stable
/// however far the guide is from a KBM path, so it is a safe starting point.
fn tracking_rollout(guide: &[V6], dt: f64) -> (Vec<V6>, Vec<[f64; 2]>, Lin) {
    const AHEAD: usize = 10;
    let n = guide.len();
    let mut z = Vec::with_capacity(n);
    let mut w = Vec::with_capacity(n.saturating_sub(1));
    let mut lin = Vec::with_capacity(n.saturating_sub(1));
    let mut cur = guide[0];
    cur[4] = 0.0;
    cur[5] = 0.0;
    cur[3] = cur[3].max(0.0);
    z.push(cur);
    for k in 0..n - 1 {
        let g = guide[(k + AHEAD).min(n - 1)];
        let (dx, dy) = (g[0] - cur[0], g[1] - cur[1]);
        let (sin, cos) = cur[2].sin_cos();
        let (along, lateral) = (dx * cos + dy * sin, -dx * sin + dy * cos);
        let d2 = dx * dx + dy * dy;
        let kappa = if d2 > 0.25 && along > 0.0 {
            (2.0 * lateral / d2).clamp(-0.5, 0.5)
        } else {
            0.0
        };
        // Speed: the guide's, corrected towards the look-ahead point's distance.
        let ahead = (AHEAD.min(n - 1 - k)) as f64 * dt;
        let target = if ahead > 0.0 {
            (0.5 * guide[k + 1][3] + 0.5 * along.max(0.0) / ahead).max(0.0)
        } else {
            guide[k + 1][3]
        };
        let a = ((target - cur[3]) / (4.0 * dt)).clamp(-10.0, 10.0);
        let wk = [(kappa - cur[4]) / dt, (a - cur[5]) / dt];
        let (next, stages) = step_stages(&cur, wk, dt);
        lin.push((next, stages));
        cur = next;
        z.push(cur);
        w.push(wk);
    }
    (z, w, lin)
}

/// The speed floor's penalty weight the solve starts from: a stiff one-sided penalty traps
/// the iterates of a vehicle at standstill at the floor (the Gauss–Newton model flips
/// between its two sides every step), so the weight is raised in stages of
/// [`FLOOR_STEP`] to the settings' from a solution with a soft floor.
const FLOOR_START: f64 = 1e2;
/// Factor between the stages of the speed floor's weight.
const FLOOR_STEP: f64 = 100.0;
/// Relative change of J that ends a stage below the settings' weight (a warm start only).
const STAGE_TOLERANCE: f64 = 1e-4;

/// Projects `xy` (frames consecutive from `first_frame`, which only names frames in errors
/// and the report) onto the KBM.
pub fn project(
    xy: &[P2],
    first_frame: u32,
    settings: &ProjectionSettings,
) -> Result<Projection, ProjectionError> {
    project_with(xy, first_frame, settings, None)
}

/// The reference initial state (x, y, θ, v, κ, a) of the prior: the initial guess's.
pub fn reference_state(xy: &[P2]) -> [f64; 6] {
    warm_start(xy, DT).0[0]
}

/// [`project`] with the prior's reference initial state given (None: [`reference_state`]),
/// e.g. to solve exactly the problem another solver was given.
pub fn project_with(
    xy: &[P2],
    first_frame: u32,
    settings: &ProjectionSettings,
    reference: Option<[f64; 6]>,
) -> Result<Projection, ProjectionError> {
    // A best-effort answer keeps its budget: one start, as before.
    if settings.rollout_budget.is_some() {
        return solve(xy, first_frame, settings, reference, None);
    }
    let first = match solve_until(xy, first_frame, settings, reference, None, RESTART) {
        Ok(Solved::Done(p)) => return Ok(p),
        Err(e @ (ProjectionError::NonFinite { .. } | ProjectionError::TooShort(_))) => {
            return Err(e)
        }
        other => other,
    };
    // A cold start that struggles may settle in a poor local minimum: a slow decode whose
    // inverted heading is off gets closed by a loop the decode never drove. The tracking
    // rollout is a second, independent start.
    let (guide, _) = warm_start(xy, DT);
    let (z, _, _) = tracking_rollout(&guide, DT);
    let (states, controls): (Vec<State>, Vec<Control>) = z.iter().map(state6).unzip();
    let second = solve(
        xy,
        first_frame,
        settings,
        reference,
        Some((&states, &controls)),
    );
    // The first start, still above the second's J after its first iterations, is given
    // up: a decode of that kind is the one that would cost a hundred more (the tail of a
    // slider edit's time). Otherwise it resumes where it paused, runs to its end, and the
    // better answer is kept.
    let first = match (first, &second) {
        (Ok(Solved::Paused { cost, .. }), Ok(b)) if b.report.cost < cost => return second,
        (Ok(Solved::Paused { mut run, .. }), _) => {
            run.iterate(Pause::NEVER);
            run.finish()
        }
        (Ok(Solved::Done(p)), _) => Ok(p),
        (Err(e), _) => Err(e),
    };
    match (first, second) {
        (Ok(a), Ok(b)) => Ok(if b.report.cost < a.report.cost { b } else { a }),
        (Err(_), Ok(b)) => Ok(b),
        (first, _) => first,
    }
}

/// Iterations after which an unconverged cold start is paused and the tracking rollout tried.
const RESTART_ITERATIONS: usize = 20;

/// Where an unconverged cold start is paused and the tracking rollout tried: after
/// [`RESTART_ITERATIONS`] iterations, or sooner after [`RESTART_ROLLOUTS`] trial rollouts
/// (line searches that keep halving their step are the struggling start's cost).
const RESTART: Pause = Pause {
    iterations: RESTART_ITERATIONS,
    rollouts: RESTART_ROLLOUTS,
};

/// Trial rollouts after which an unconverged cold start is paused.
const RESTART_ROLLOUTS: usize = 60;

/// [`project`] started from `guess`, the states and controls of an exact rollout near the
/// answer (e.g. the projection of the previous frame of a slider drag) instead of from the
/// positions' inversion: the same problem (its prior still refers to this series' own
/// inversion). A guess of another length, or whose cost is not finite, is ignored; a
/// converged solve that struggles is redone as [`project`]. Not used by the product: its
/// answer would depend on the guess (a non-convex problem), and the app's must depend on
/// the decode alone so that `pita generate` with the same sliders writes the same
/// trajectory. `examples/projection_warm_start.rs` measures what it would save.
pub fn project_from(
    xy: &[P2],
    first_frame: u32,
    settings: &ProjectionSettings,
    guess: (&[State], &[Control]),
) -> Result<Projection, ProjectionError> {
    let p = solve(xy, first_frame, settings, None, Some(guess));
    let struggled = settings.rollout_budget.is_none()
        && !p
            .as_ref()
            .is_ok_and(|p| p.report.iterations <= RESTART_ITERATIONS);
    if struggled {
        return project(xy, first_frame, settings);
    }
    p
}

/// One solve: from the positions' inversion, or from `guess` (an exact rollout near the
/// answer: its states and controls; ignored when its length differs or its cost is not
/// finite). The prior refers to this series' own inversion either way, so both solve the
/// same problem.
fn solve(
    xy: &[P2],
    first_frame: u32,
    settings: &ProjectionSettings,
    reference: Option<[f64; 6]>,
    guess: Option<(&[State], &[Control])>,
) -> Result<Projection, ProjectionError> {
    let mut run = Run::start(xy, first_frame, settings, reference, guess)?;
    run.iterate(Pause::NEVER);
    run.finish()
}

/// When a solve is paused (to try another start): after this many iterations or trial
/// rollouts, whichever comes first.
#[derive(Debug, Clone, Copy)]
struct Pause {
    iterations: usize,
    rollouts: usize,
}

impl Pause {
    /// Run to the end.
    const NEVER: Pause = Pause {
        iterations: usize::MAX,
        rollouts: usize::MAX,
    };
}

/// How a solve with a pause ended.
enum Solved<'a> {
    Done(Projection),
    /// Still short of convergence at the pause; J (with the settings' speed-floor weight)
    /// of the iterate it stopped at, and the run itself, to resume exactly where it stopped.
    Paused {
        cost: f64,
        run: Box<Run<'a>>,
    },
}

/// [`solve`], paused at `pause` short of convergence.
fn solve_until<'a>(
    xy: &'a [P2],
    first_frame: u32,
    settings: &ProjectionSettings,
    reference: Option<[f64; 6]>,
    guess: Option<(&[State], &[Control])>,
    pause: Pause,
) -> Result<Solved<'a>, ProjectionError> {
    let mut run = Run::start(xy, first_frame, settings, reference, guess)?;
    match run.iterate(pause) {
        Some(cost) => Ok(Solved::Paused {
            cost,
            run: Box::new(run),
        }),
        None => run.finish().map(Solved::Done),
    }
}

/// A Gauss–Newton solve in progress: the iterate and the state of its continuation and
/// damping. Resuming a paused run gives exactly the answer of one never paused.
struct Run<'a> {
    xy: &'a [P2],
    first_frame: u32,
    settings: ProjectionSettings,
    problem: Problem<'a>,
    final_floor: f64,
    z: Vec<V6>,
    w: Vec<[f64; 2]>,
    lin: Lin,
    cost: f64,
    iterations: usize,
    rollouts: usize,
    budget: usize,
    change: f64,
    converged: bool,
    /// The iteration has ended (a later `iterate` is a no-op).
    ended: bool,
    limit: usize,
    /// Levenberg–Marquardt damping of the input and initial-state Hessians (relative),
    /// raised when no step along the Gauss–Newton direction lowers J.
    mu: f64,
}

impl<'a> Run<'a> {
    /// Checks the series and makes iteration 0.
    fn start(
        xy: &'a [P2],
        first_frame: u32,
        settings: &ProjectionSettings,
        reference: Option<[f64; 6]>,
        guess: Option<(&[State], &[Control])>,
    ) -> Result<Self, ProjectionError> {
        let n = xy.len();
        if let Some(i) = xy
            .iter()
            .position(|p| !p[0].is_finite() || !p[1].is_finite())
        {
            return Err(ProjectionError::NonFinite {
                frame: first_frame + i as u32,
            });
        }
        if n < 3 {
            return Err(ProjectionError::TooShort(n));
        }
        let dt = DT;
        let (z_warm, w_warm) = warm_start(xy, dt);
        let final_floor = settings.w_speed_floor;
        let mut problem = Problem {
            target: xy,
            s: ProjectionSettings {
                w_speed_floor: final_floor.min(FLOOR_START),
                ..*settings
            },
            reference: reference.unwrap_or(z_warm[0]),
            dt,
        };
        // Iteration 0: from the (infeasible) inversion to an exact rollout, by one Gauss–Newton
        // step with the defects; where the inversion is too far from any KBM path for its
        // linearisation to hold (a jittery decode), a path-tracking rollout is the better start.
        // The guess is an exact rollout: its linearisation has no defects to close.
        let start = guess
            .filter(|(s, c)| s.len() == n && c.len() == n)
            .map(|(states, controls)| {
                let (z, w) = augmented(states, controls, dt);
                let lin = linearise(&z, &w, dt);
                let cost = problem.cost(&z, &w);
                (z, w, lin, cost)
            })
            .filter(|g| g.3.is_finite());
        let (z, w, lin, cost, iterations, rollouts) = match start {
            Some((z, w, lin, cost)) => (z, w, lin, cost, 0, 1),
            None => {
                let gn = problem.backward(&z_warm, &w_warm, &linearise(&z_warm, &w_warm, dt), 0.0);
                let (z, w, lin) = problem.forward(&z_warm, &w_warm, &gn, 1.0);
                let (zt, wt, lint) = tracking_rollout(&z_warm, dt);
                let (c_gn, c_track) = (problem.cost(&z, &w), problem.cost(&zt, &wt));
                // Iteration 0 rolled out twice (the Gauss–Newton step and the tracking rollout).
                if c_gn.is_finite() && c_gn <= c_track {
                    (z, w, lin, c_gn, 1, 2)
                } else {
                    (zt, wt, lint, c_track, 1, 2)
                }
            }
        };
        let budget = settings.rollout_budget.unwrap_or(usize::MAX);
        let change = f64::INFINITY;
        let converged = false;
        let limit = settings.max_iterations;
        if z.iter().all(|zk| zk[3] >= problem.s.v_floor) {
            problem.s.w_speed_floor = final_floor;
        }
        // Levenberg–Marquardt damping of the input and initial-state Hessians (relative), raised
        // when no step along the Gauss–Newton direction lowers J.
        let mu = 0.0;
        Ok(Run {
            xy,
            first_frame,
            settings: *settings,
            problem,
            final_floor,
            z,
            w,
            lin,
            cost,
            iterations,
            rollouts,
            budget,
            change,
            converged,
            ended: false,
            limit,
            mu,
        })
    }

    /// Iterates to convergence (None), or to the pause: then J with the settings' floor
    /// weight at the iterate it stopped at.
    fn iterate(&mut self, pause: Pause) -> Option<f64> {
        if self.ended {
            return None;
        }
        loop {
            while self.iterations < self.limit && self.rollouts < self.budget {
                if self.iterations >= pause.iterations || self.rollouts >= pause.rollouts {
                    // J with the settings' floor weight, for the comparison with another start;
                    // the run itself goes on in its stage when resumed.
                    let mut problem = Problem { ..self.problem };
                    problem.s.w_speed_floor = problem.s.w_speed_floor.max(self.final_floor);
                    return Some(problem.cost(&self.z, &self.w));
                }
                self.iterations += 1;
                let gn = self.problem.backward(&self.z, &self.w, &self.lin, self.mu);
                let mut alpha = 1.0;
                let mut accepted = None;
                while alpha > 1e-4 && self.rollouts < self.budget {
                    self.rollouts += 1;
                    let (nz, nw, nl) = self.problem.forward(&self.z, &self.w, &gn, alpha);
                    let c = self.problem.cost(&nz, &nw);
                    if c.is_finite() && c < self.cost {
                        accepted = Some((nz, nw, nl, c));
                        break;
                    }
                    alpha *= 0.5;
                }
                match accepted {
                    Some((nz, nw, nl, c)) => {
                        // Damped steps are short by design: only an undamped one can tell
                        // that J has stopped falling.
                        let undamped = self.mu == 0.0;
                        self.mu = if self.mu > 1e-3 { self.mu / 10.0 } else { 0.0 };
                        self.change = (self.cost - c) / self.cost.max(1e-300);
                        // Where no frame is below the floor its weight does not enter J: the
                        // self.settings' weight holds from here on.
                        if self.problem.s.w_speed_floor < self.final_floor
                            && nz.iter().all(|zk| zk[3] >= self.problem.s.v_floor)
                        {
                            self.problem.s.w_speed_floor = self.final_floor;
                        }
                        self.z = nz;
                        self.w = nw;
                        self.lin = nl;
                        self.cost = c;
                        let tolerance = if self.problem.s.w_speed_floor < self.final_floor {
                            STAGE_TOLERANCE.max(self.settings.tolerance)
                        } else {
                            self.settings.tolerance
                        };
                        if undamped && self.change < tolerance {
                            self.converged = true;
                            break;
                        }
                    }
                    None if self.rollouts >= self.budget => break,
                    None if self.mu >= 1e4 => {
                        // Not even a tiny damped step lowers J: a minimum up to rounding.
                        self.converged = true;
                        self.change = 0.0;
                        break;
                    }
                    None => self.mu = (self.mu * 10.0).max(1e-2),
                }
            }
            if self.converged && self.problem.s.w_speed_floor < self.final_floor {
                self.problem.s.w_speed_floor =
                    (self.problem.s.w_speed_floor * FLOOR_STEP).min(self.final_floor);
                self.mu = 0.0;
                self.cost = self.problem.cost(&self.z, &self.w);
                self.converged = false;
                self.change = f64::INFINITY;
                self.limit += self.settings.max_iterations;
                continue;
            }
            // A decode that pulls hard backwards can hold the speed a little below the floor:
            // stiffen the penalty (continuation) until v ≥ 0.
            let negative = self.z.iter().any(|zk| zk[3] < 0.0);
            if self.converged && negative && self.problem.s.w_speed_floor < 1e10 {
                self.problem.s.w_speed_floor *= 10.0;
                self.mu = 0.0;
                self.cost = self.problem.cost(&self.z, &self.w);
                self.converged = false;
                self.limit += self.settings.max_iterations;
                continue;
            }
            if !self.converged && self.change < 100.0 * self.settings.tolerance {
                self.converged = true;
                continue;
            }
            break;
        }
        self.ended = true;
        None
    }

    /// The answer: the exact rollout of the solution's initial state and controls.
    fn finish(self) -> Result<Projection, ProjectionError> {
        let Run {
            xy,
            first_frame,
            settings,
            mut problem,
            final_floor,
            mut z,
            iterations,
            change,
            converged,
            ..
        } = self;
        let settings = &settings;
        let n = z.len();
        let dt = DT;
        let best_effort = settings.rollout_budget.is_some();
        if let Some(k) = z
            .iter()
            .position(|zk| zk[3] < 0.0)
            .filter(|_| converged && !best_effort)
        {
            return Err(ProjectionError::NegativeSpeed {
                frame: first_frame + k as u32,
                speed: z[k][3],
            });
        }
        // The solver's steps and kbm::rk4_step differ by rounding only; the output is the
        // latter's rollout of the solution's initial state and controls (κ, a per step),
        // exactly. A best-effort answer stopped before the speed floor's continuation may dip
        // a few mm/s below zero: there it brakes to a standstill in the step instead
        // (v[k+1] = v[k] + Δt a[k] under RK4), moving the positions by millimetres.
        if best_effort {
            z[0][3] = z[0][3].max(0.0);
        }
        for k in 0..n - 1 {
            let planned = [z[k + 1][4], z[k + 1][5]];
            let mut next = step(&z[k], [0.0; 2], dt);
            if best_effort && next[3] < 0.0 {
                z[k][5] = -z[k][3] / dt * (1.0 - 1e-12);
                next = step(&z[k], [0.0; 2], dt);
            }
            next[4] = planned[0];
            next[5] = planned[1];
            z[k + 1] = next;
        }
        let w = inputs_of(&z, dt);
        // J with the settings' floor weight (a best-effort answer may stop in a softer stage).
        problem.s.w_speed_floor = problem.s.w_speed_floor.max(final_floor);
        let cost = problem.cost(&z, &w);
        let (rmse, max, max_i) = displacement(&z, xy);
        if (!converged && !best_effort) || !cost.is_finite() {
            return Err(ProjectionError::NotConverged {
                iterations,
                change,
                displacement: max,
                frame: first_frame + max_i as u32,
            });
        }
        let states: Vec<State> = z.iter().map(|zk| state6(zk).0).collect();
        let controls: Vec<Control> = z.iter().map(|zk| state6(zk).1).collect();
        Ok(Projection {
            states,
            controls,
            report: ProjectionReport {
                displacement_rmse: rmse,
                displacement_max: max,
                displacement_max_frame: first_frame + max_i as u32,
                cost,
                iterations,
                converged,
                settings: Some(*settings),
            },
        })
    }
}

fn displacement(z: &[V6], xy: &[P2]) -> (f64, f64, usize) {
    let mut sum = 0.0;
    let (mut max, mut at) = (0.0, 0);
    for (i, (zk, p)) in z.iter().zip(xy).enumerate() {
        let d = (zk[0] - p[0]).hypot(zk[1] - p[1]);
        sum += d * d;
        if d > max {
            max = d;
            at = i;
        }
    }
    ((sum / z.len().max(1) as f64).sqrt(), max, at)
}

/// The cost J of an exact rollout from `states[0]` under `controls` against `xy`, as
/// [`project_with`] minimises it with the prior's `reference`.
pub fn cost_of(
    xy: &[P2],
    states: &[State],
    controls: &[Control],
    settings: &ProjectionSettings,
    reference: [f64; 6],
) -> f64 {
    let (z, w) = augmented(states, controls, DT);
    Problem {
        target: xy,
        s: *settings,
        reference,
        dt: DT,
    }
    .cost(&z, &w)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle(n: usize, r: f64, v: f64) -> Vec<P2> {
        (0..n)
            .map(|i| {
                let t = i as f64 * DT;
                let w = v / r;
                [r * (w * t).sin(), r - r * (w * t).cos()]
            })
            .collect()
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let z = [1.0, 2.0, 0.3, 7.0, 0.05, -0.8];
        let j = step_jac(&z, [0.0; 2], DT).1;
        for col in 0..6 {
            let h = 1e-6;
            let (mut zp, mut zm) = (z, z);
            zp[col] += h;
            zm[col] -= h;
            let (fp, fm) = (step(&zp, [0.0; 2], DT), step(&zm, [0.0; 2], DT));
            for r in 0..4 {
                let fd = (fp[r] - fm[r]) / (2.0 * h);
                assert!(
                    (fd - j[r][col]).abs() < 1e-7,
                    "{r},{col}: {fd} vs {}",
                    j[r][col]
                );
            }
        }
    }

    #[test]
    fn the_linearised_step_is_kbms_rk4_step() {
        for z in [
            [1.0, 2.0, 0.3, 7.0, 0.05, -0.8],
            [-40.0, 3.0, -2.9, 0.0, -0.3, 2.5],
            [0.0, 0.0, 12.0, 16.0, 0.0, 0.0],
            [5.0, -3.0, 1.2, 30.0, 0.25, -4.0],
        ] {
            let w = [0.7, -3.0];
            let (a, b) = (step(&z, w, DT), step_jac(&z, w, DT).0);
            for i in 0..6 {
                assert!(
                    (a[i] - b[i]).abs() <= 1e-13 * (1.0 + a[i].abs()),
                    "{i}: {a:?} {b:?}"
                );
            }
        }
    }

    #[test]
    fn an_exact_rollout_projects_onto_itself() {
        let u: Vec<Control> = (0..349)
            .map(|i| Control {
                kappa: 0.04 * (i as f64 * 0.02).sin(),
                a: 0.6 * (i as f64 * 0.015).cos(),
            })
            .collect();
        let s = kbm::rollout(
            State {
                x: 3.0,
                y: -2.0,
                theta: 0.4,
                v: 6.0,
            },
            &u,
            DT,
        );
        let xy: Vec<P2> = s.iter().map(|s| [s.x, s.y]).collect();
        let p = project(&xy, 0, &ProjectionSettings::default()).unwrap();
        // Smoothness costs a little at the free end only.
        assert!(p.report.displacement_rmse < 0.01, "{:?}", p.report);
        assert!(p.report.displacement_max < 0.05, "{:?}", p.report);
        // Re-integrating the controls reproduces the states.
        let again = kbm::rollout(p.states[0], &p.controls[..348], DT);
        for (a, b) in again.iter().zip(&p.states) {
            assert!((a.x - b.x).abs() < 1e-9 && (a.y - b.y).abs() < 1e-9);
        }
    }

    #[test]
    fn zigzag_is_removed_and_speed_follows_the_positions() {
        let mut xy = circle(350, 25.0, 8.0);
        for (i, p) in xy.iter_mut().enumerate() {
            let s = if i % 2 == 0 { 0.05 } else { -0.05 };
            p[0] += s;
        }
        let p = project(&xy, 100, &ProjectionSettings::default()).unwrap();
        assert!(p.report.iterations < 20, "{:?}", p.report);
        let truth = circle(350, 25.0, 8.0);
        let err = p
            .states
            .iter()
            .zip(&truth)
            .skip(5)
            .take(340)
            .map(|(s, t)| (s.x - t[0]).hypot(s.y - t[1]))
            .fold(0.0, f64::max);
        assert!(err < 0.02, "max error to the clean circle {err}");
        for s in &p.states[5..345] {
            assert!((s.v - 8.0).abs() < 0.1, "{}", s.v);
        }
        assert!(
            (p.report.displacement_rmse - 0.05).abs() < 0.005,
            "{:?}",
            p.report
        );
    }

    /// Distance travelled per frame (350 frames) of a vehicle that brakes at 2 m/s² from
    /// `v0` until `wait`, stands (or rolls on) until `go`, then pulls away at `accel`.
    fn stop_and_go(v0: f64, wait: f64, go: f64, accel: f64) -> Vec<f64> {
        let (mut s, mut v) = (0.0, v0);
        (0..350)
            .map(|i| {
                let t = i as f64 * DT;
                let a = if t < wait {
                    -2.0
                } else if t < go {
                    0.0
                } else {
                    accel
                };
                v = (v + a * DT).max(0.0);
                s += v * DT;
                s
            })
            .collect()
    }

    #[test]
    fn a_vehicle_creeping_backwards_at_a_stop_stands_still() {
        // A decode of a vehicle waiting at a yield line that drifts 4 cm backwards while
        // it stands (a KBM vehicle cannot): the answer stands still instead, v ≥ 0. (The
        // bundled model's decode of such a case, which a stiff floor trapped for 65
        // iterations, is in tests/projection.rs.)
        let mut xy = Vec::new();
        for (i, s) in stop_and_go(5.0, 2.5, 7.0, 1.2).into_iter().enumerate() {
            let t = i as f64 * DT;
            let creep = if (2.5..7.0).contains(&t) {
                -0.04 * (t - 2.5) / 4.5
            } else if t >= 7.0 {
                -0.04
            } else {
                0.0
            };
            let wobble = 0.02 * (t * 3.1).sin();
            let d = s + creep;
            xy.push([d * 0.8 - wobble * 0.6, d * 0.6 + wobble * 0.8]);
        }
        let p = project(&xy, 0, &ProjectionSettings::default()).unwrap();
        assert!(p.report.converged);
        assert!(p.states.iter().all(|s| s.v >= 0.0));
        assert!(p.report.displacement_max < 0.1, "{:?}", p.report);
    }

    #[test]
    fn standstill_keeps_speed_non_negative() {
        // Brake to a stop, wait 2 s (with 1 cm of jitter), pull away again.
        let mut xy = Vec::new();
        for (i, s) in stop_and_go(6.0, 3.0, 5.0, 1.5).into_iter().enumerate() {
            let j = if i % 2 == 0 { 0.01 } else { -0.01 };
            xy.push([s + j, 0.3 * s + j]);
        }
        let p = project(&xy, 0, &ProjectionSettings::default()).unwrap();
        let vmin = p.states.iter().map(|s| s.v).fold(f64::INFINITY, f64::min);
        assert!(vmin >= 0.0, "v goes down to {vmin}");
        assert!(p.states.iter().all(|s| s.theta.is_finite()));
        assert!(p.report.displacement_max < 0.1, "{:?}", p.report);
    }

    #[test]
    fn a_best_effort_answer_is_an_exact_forward_rollout() {
        // A decode that backs up 0.5 m in the middle of a stop (a model's stop-and-go), on
        // a budget too small to converge: the answer says so, is kbm's exact rollout of
        // its controls, and never reverses.
        let xy: Vec<P2> = (0..350)
            .map(|i| {
                let t = i as f64 * DT;
                let s = if t < 4.0 {
                    5.0 * t - 0.6 * t * t
                } else if t < 6.0 {
                    10.4 - 0.25 * (1.0 - ((t - 5.0) * std::f64::consts::PI).cos())
                } else {
                    10.4 + 0.8 * (t - 6.0).powi(2)
                };
                let j = if i % 2 == 0 { 0.02 } else { -0.02 };
                [s + j, 0.5 * s - j]
            })
            .collect();
        let settings = ProjectionSettings {
            rollout_budget: Some(4),
            ..ProjectionSettings::DEFAULT
        };
        let p = project(&xy, 0, &settings).unwrap();
        assert!(!p.report.converged, "{:?}", p.report);
        assert!(p.states.iter().all(|s| s.v >= 0.0));
        let again = kbm::rollout(p.states[0], &p.controls[..349], DT);
        for (a, b) in again.iter().zip(&p.states) {
            assert!((a.x - b.x).hypot(a.y - b.y) < 1e-9 && (a.v - b.v).abs() < 1e-9);
        }
        // Without a budget the same decode converges.
        let full = project(&xy, 0, &ProjectionSettings::DEFAULT).unwrap();
        assert!(full.report.converged && full.report.cost <= p.report.cost);
    }

    #[test]
    fn a_paused_run_resumed_gives_the_answer_of_one_never_paused() {
        // The restart compares a paused first start with a second one and, where the first
        // is kept, resumes it: that must cost nothing in the answer. The series need many
        // iterations (a stop with a backwards creep and jitter; a jittery circle).
        let creep: Vec<P2> = stop_and_go(5.0, 2.5, 7.0, 1.2)
            .into_iter()
            .enumerate()
            .map(|(i, s)| {
                let j = if i % 2 == 0 { 0.03 } else { -0.03 };
                let back = if i > 150 { -0.3 } else { 0.0 };
                [s + back + j, 0.4 * s - j]
            })
            .collect();
        // Forward, then back the same way (a KBM vehicle cannot reverse).
        let back: Vec<P2> = (0..350)
            .map(|i| {
                let t = i as f64 * DT;
                let s = if t < 7.0 {
                    1.5 * t
                } else {
                    10.5 - 1.5 * (t - 7.0)
                };
                [s, 0.1 * (t * 2.0).sin()]
            })
            .collect();
        // A figure eight 6 m by 3 m: tight, far from any drivable path (≈ 40 iterations
        // and 110 trial rollouts here, so the restart's own pause applies).
        let eight: Vec<P2> = (0..350)
            .map(|i| {
                let t = i as f64 * DT;
                [3.0 * (0.8 * t).sin(), 1.5 * (1.6 * t).sin()]
            })
            .collect();
        let settings = ProjectionSettings::DEFAULT;
        let mut paused = 0;
        for xy in [&creep, &back, &eight] {
            let whole = solve(xy, 0, &settings, None, None).unwrap();
            assert!(whole.report.iterations > 6, "{:?}", whole.report);
            for pause in [
                Pause {
                    iterations: 1,
                    rollouts: usize::MAX,
                },
                Pause {
                    iterations: 3,
                    rollouts: usize::MAX,
                },
                Pause {
                    iterations: usize::MAX,
                    rollouts: 5,
                },
                Pause {
                    iterations: usize::MAX,
                    rollouts: 9,
                },
                RESTART,
            ] {
                let mut run = Run::start(xy, 0, &settings, None, None).unwrap();
                paused += usize::from(run.iterate(pause).is_some());
                run.iterate(Pause::NEVER);
                let resumed = run.finish().unwrap();
                assert_eq!(resumed.report, whole.report, "{pause:?}");
                assert_eq!(resumed.states, whole.states, "{pause:?}");
                assert_eq!(resumed.controls, whole.controls, "{pause:?}");
            }
        }
        // 3 series × 5 pauses: 12 come before the solve's end (RESTART's only on the
        // figure eight), so resuming is what is compared.
        assert!(
            paused >= 12,
            "only {paused} of 15 pauses came before convergence"
        );
    }

    #[test]
    fn bad_input_names_the_frame() {
        let mut xy = circle(20, 25.0, 8.0);
        xy[7][1] = f64::NAN;
        let e = project(&xy, 1000, &ProjectionSettings::default()).unwrap_err();
        assert_eq!(e, ProjectionError::NonFinite { frame: 1007 });
        assert!(e.to_string().contains("frame 1007"));
    }
}
