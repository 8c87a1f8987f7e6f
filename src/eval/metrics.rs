//! Per-trajectory metrics of the paper's evaluation: reconstruction RMSE, the control
//! effort a KBM needs to follow the predicted positions, and smoothness as the distance of
//! the positions to a UKF + RTS smoothed reference path.

use nalgebra::{SMatrix, SVector};

use super::ukf::{kbm_process, position_measurement, MerwePoints, Ukf, UkfError};
use crate::geometry::point_segment_distance;
use crate::kbm::invert_positions;

/// Root-mean-square distance (m) between two equally long position sequences.
pub fn rmse(pred: &[[f64; 2]], truth: &[[f64; 2]]) -> f64 {
    let n = pred.len().min(truth.len());
    let s: f64 = pred
        .iter()
        .zip(truth)
        .map(|(p, q)| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2))
        .sum();
    (s / n.max(1) as f64).sqrt()
}

/// |a| (m/s²) and |κ| (1/m) per step that a KBM needs to follow `xy`, from central finite
/// differences of the positions alone (the paper's control-effort metric).
pub fn control_effort(xy: &[[f64; 2]], dt: f64) -> (Vec<f64>, Vec<f64>) {
    let sc = invert_positions(xy, dt);
    (
        sc.controls.iter().map(|u| u.a.abs()).collect(),
        sc.controls.iter().map(|u| u.kappa.abs()).collect(),
    )
}

/// |a| (m/s²) per interior step from the three-point stencil `‖p[t+1] − 2p[t] + p[t−1]‖` / Δt²
/// of the positions. Unlike a central difference of central differences, it sees a series
/// that alternates every step at full strength (±1 cm → 25 m/s² at 25 Hz).
pub fn three_point_accel(xy: &[[f64; 2]], dt: f64) -> Vec<f64> {
    xy.windows(3)
        .map(|w| {
            let ax = w[2][0] - 2.0 * w[1][0] + w[0][0];
            let ay = w[2][1] - 2.0 * w[1][1] + w[0][1];
            ax.hypot(ay) / (dt * dt)
        })
        .collect()
}

/// Settings of the smoothness metric's filter. State [x, y, θ, v, κ, a]; κ and a are
/// random walks, so the reference path is a KBM path with slowly varying controls.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SmootherSettings {
    /// Position measurement noise (m): the size of jitter the reference path ignores.
    pub sigma_position: f64,
    /// Per-step random-walk noise of κ (1/m) and a (m/s²).
    pub sigma_kappa: f64,
    pub sigma_accel: f64,
    /// Small per-step noise on x, y, θ, v, keeping the covariance well conditioned.
    pub sigma_state: f64,
    pub points: MerwePoints,
}

impl Default for SmootherSettings {
    /// 0.1 m measurement noise (above the 0.03 m of the synthesized tracks and the
    /// few-centimetre rounD noise, below a lane's width); κ may drift 0.002 1/m per step
    /// (≈ 0.04 1/m over a 14 s window, a roundabout's curvature) and a 0.05 m/s² per step
    /// (1.25 m/s³ of jerk, comfortable driving). α = 0.5, β = 2, κ = 3 − n (Merwe's
    /// recommendations for Gaussian states).
    fn default() -> Self {
        SmootherSettings {
            sigma_position: 0.1,
            sigma_kappa: 0.002,
            sigma_accel: 0.05,
            sigma_state: 1e-3,
            points: MerwePoints {
                alpha: 0.5,
                beta: 2.0,
                kappa: -3.0,
            },
        }
    }
}

/// The UKF + RTS smoothed reference path of `xy` (positions at step `dt`).
pub fn smoothed_path(
    xy: &[[f64; 2]],
    dt: f64,
    set: &SmootherSettings,
) -> Result<Vec<[f64; 2]>, UkfError> {
    if xy.len() < 3 {
        return Ok(xy.to_vec());
    }
    let init = invert_positions(&xy[..xy.len().min(10)], dt);
    let s0 = init.states[0];
    let x0 = SVector::<f64, 6>::from([xy[0][0], xy[0][1], s0.theta, s0.v, 0.0, 0.0]);
    let sp = set.sigma_position;
    let p0 = SMatrix::<f64, 6, 6>::from_diagonal(&SVector::<f64, 6>::from([
        sp * sp,
        sp * sp,
        0.1,
        1.0,
        1e-3,
        0.5,
    ]));
    let ss = set.sigma_state * set.sigma_state;
    let q = SMatrix::<f64, 6, 6>::from_diagonal(&SVector::<f64, 6>::from([
        ss,
        ss,
        ss,
        ss,
        set.sigma_kappa * set.sigma_kappa,
        set.sigma_accel * set.sigma_accel,
    ]));
    let r = SMatrix::<f64, 2, 2>::identity() * (sp * sp);
    let mut ukf = Ukf::new(x0, p0, q, r, set.points, kbm_process, position_measurement);
    let zs: Vec<SVector<f64, 2>> = xy
        .iter()
        .map(|p| SVector::<f64, 2>::new(p[0], p[1]))
        .collect();
    let (xs, ps) = ukf.batch_filter(&zs, dt)?;
    let (sx, _) = ukf.rts_smoother(&xs, &ps, dt)?;
    Ok(sx.iter().map(|s| [s[0], s[1]]).collect())
}

/// Mean distance (m) of the positions to the polyline through `path` (the nearest of the
/// segments within ±`window` steps of the same time).
pub fn mean_distance_to_path(xy: &[[f64; 2]], path: &[[f64; 2]], window: usize) -> f64 {
    if path.len() < 2 {
        return 0.0;
    }
    let n = xy.len().min(path.len());
    let total: f64 = (0..n)
        .map(|k| {
            let lo = k.saturating_sub(window);
            let hi = (k + window).min(path.len() - 1);
            (lo..hi.max(lo + 1))
                .map(|j| point_segment_distance(xy[k], path[j], path[(j + 1).min(path.len() - 1)]))
                .fold(f64::INFINITY, f64::min)
        })
        .sum();
    total / n.max(1) as f64
}

/// The smoothness metric: mean distance of `xy` to its smoothed reference path.
pub fn smoothness(xy: &[[f64; 2]], dt: f64, set: &SmootherSettings) -> Result<f64, UkfError> {
    let path = smoothed_path(xy, dt, set)?;
    Ok(mean_distance_to_path(xy, &path, 5))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_point_stencil_sees_the_alternating_mode_central_differences_miss() {
        let dt = 0.04;
        // Constant speed along x plus ±1 cm alternating across: the central-of-central
        // |a| of the interior is zero, the three-point one 4 cm / Δt² = 25 m/s².
        let xy: Vec<[f64; 2]> = (0..40)
            .map(|k| [k as f64 * 0.4, if k % 2 == 0 { 0.01 } else { -0.01 }])
            .collect();
        let three = three_point_accel(&xy, dt);
        assert_eq!(three.len(), 38);
        assert!(three.iter().all(|a| (a - 25.0).abs() < 1e-9), "{three:?}");
        let (central, _) = control_effort(&xy, dt);
        assert!(central[5..35].iter().all(|a| a.abs() < 1e-6), "{central:?}");
        // A parabola: both read its true acceleration.
        let xy: Vec<[f64; 2]> = (0..40)
            .map(|k| [0.5 * 2.0 * (k as f64 * dt).powi(2), 0.0])
            .collect();
        assert!(three_point_accel(&xy, dt)
            .iter()
            .all(|a| (a - 2.0).abs() < 1e-6));
    }
}
