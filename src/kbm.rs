//! Kinematic bicycle model with curvature input (the paper's physical model):
//! state (x, y, θ, v), controls (κ, a), ẋ = f(x, u) = (v cos θ, v sin θ, v κ, a).
//!
//! Also the inversion used by the paper's metrics: the states and controls a KBM needs to
//! follow a position sequence, from central finite differences.

use serde::{Deserialize, Serialize};

/// rounD's sampling interval (25 Hz).
pub const DT: f64 = 0.04;

/// Below this speed (m/s) heading and curvature cannot be read off positions; the
/// inversion holds the heading and reports κ = 0 there.
pub const MIN_SPEED_FOR_HEADING: f64 = 0.1;

/// KBM state: position (m), heading (rad), speed (m/s).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct State {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    pub v: f64,
}

/// KBM controls: curvature (1/m, positive left) and longitudinal acceleration (m/s²).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Control {
    pub kappa: f64,
    pub a: f64,
}

/// The state derivative f(x, u).
pub fn f(s: State, u: Control) -> State {
    let (sin, cos) = s.theta.sin_cos();
    State {
        x: s.v * cos,
        y: s.v * sin,
        theta: s.v * u.kappa,
        v: u.a,
    }
}

fn axpy(s: State, h: f64, d: State) -> State {
    State {
        x: s.x + h * d.x,
        y: s.y + h * d.y,
        theta: s.theta + h * d.theta,
        v: s.v + h * d.v,
    }
}

/// One classical fourth-order Runge–Kutta step with the control held over the step.
pub fn rk4_step(s: State, u: Control, dt: f64) -> State {
    let k1 = f(s, u);
    let k2 = f(axpy(s, dt / 2.0, k1), u);
    let k3 = f(axpy(s, dt / 2.0, k2), u);
    let k4 = f(axpy(s, dt, k3), u);
    State {
        x: s.x + dt / 6.0 * (k1.x + 2.0 * k2.x + 2.0 * k3.x + k4.x),
        y: s.y + dt / 6.0 * (k1.y + 2.0 * k2.y + 2.0 * k3.y + k4.y),
        theta: s.theta + dt / 6.0 * (k1.theta + 2.0 * k2.theta + 2.0 * k3.theta + k4.theta),
        v: s.v + dt / 6.0 * (k1.v + 2.0 * k2.v + 2.0 * k3.v + k4.v),
    }
}

/// Integrates from `s0` under `controls`; returns `controls.len() + 1` states, the first
/// being `s0` (state t+1 = RK4(state t, control t)).
pub fn rollout(s0: State, controls: &[Control], dt: f64) -> Vec<State> {
    let mut out = Vec::with_capacity(controls.len() + 1);
    let mut s = s0;
    out.push(s);
    for &u in controls {
        s = rk4_step(s, u, dt);
        out.push(s);
    }
    out
}

/// Derivative of evenly sampled values, as `numpy.gradient`: central differences
/// inside, one-sided first-order differences at both ends.
pub fn gradient(values: &[f64], dt: f64) -> Vec<f64> {
    let n = values.len();
    let mut d = vec![0.0; n];
    if n < 2 {
        return d;
    }
    d[0] = (values[1] - values[0]) / dt;
    d[n - 1] = (values[n - 1] - values[n - 2]) / dt;
    for i in 1..n - 1 {
        d[i] = (values[i + 1] - values[i - 1]) / (2.0 * dt);
    }
    d
}

/// States and controls recovered from positions.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StatesControls {
    pub states: Vec<State>,
    pub controls: Vec<Control>,
}

/// The KBM states and controls needed to follow `xy` (one point per step `dt`):
/// v and θ from the central-difference velocity, a = dv/dt, κ = (dθ/dt) / v, all by
/// central differences (`numpy.gradient` convention). θ is unwrapped; where the speed
/// is below [`MIN_SPEED_FOR_HEADING`] the heading is held from the nearest moving step
/// and κ is 0.
pub fn invert_positions(xy: &[[f64; 2]], dt: f64) -> StatesControls {
    let n = xy.len();
    let xs: Vec<f64> = xy.iter().map(|p| p[0]).collect();
    let ys: Vec<f64> = xy.iter().map(|p| p[1]).collect();
    let vx = gradient(&xs, dt);
    let vy = gradient(&ys, dt);
    let v: Vec<f64> = vx.iter().zip(&vy).map(|(a, b)| a.hypot(*b)).collect();
    let mut theta = vec![f64::NAN; n];
    for i in 0..n {
        if v[i] >= MIN_SPEED_FOR_HEADING {
            theta[i] = vy[i].atan2(vx[i]);
        }
    }
    // Hold the heading through standstill: forward fill, then back fill the start.
    let mut last = f64::NAN;
    for t in theta.iter_mut() {
        if t.is_nan() {
            *t = last;
        } else {
            last = *t;
        }
    }
    let first = theta.iter().copied().find(|t| !t.is_nan()).unwrap_or(0.0);
    for t in theta.iter_mut() {
        if t.is_nan() {
            *t = first;
        }
    }
    crate::geometry::unwrap_angles(&mut theta);
    let a = gradient(&v, dt);
    let dtheta = gradient(&theta, dt);
    let states = (0..n)
        .map(|i| State {
            x: xs[i],
            y: ys[i],
            theta: theta[i],
            v: v[i],
        })
        .collect();
    let controls = (0..n)
        .map(|i| Control {
            kappa: if v[i] >= MIN_SPEED_FOR_HEADING {
                dtheta[i] / v[i]
            } else {
                0.0
            },
            a: a[i],
        })
        .collect();
    StatesControls { states, controls }
}

/// The paper's ODE residual per step, from central differences of the states:
/// (ẋ − v cos θ, ẏ − v sin θ, θ̇ − v κ, v̇ − a).
pub fn ode_residual(states: &[State], controls: &[Control], dt: f64) -> Vec<[f64; 4]> {
    let n = states.len().min(controls.len());
    let col = |g: fn(&State) -> f64| gradient(&states[..n].iter().map(g).collect::<Vec<_>>(), dt);
    let dx = col(|s| s.x);
    let dy = col(|s| s.y);
    let dth = col(|s| s.theta);
    let dv = col(|s| s.v);
    (0..n)
        .map(|i| {
            let s = states[i];
            let u = controls[i];
            [
                dx[i] - s.v * s.theta.cos(),
                dy[i] - s.v * s.theta.sin(),
                dth[i] - s.v * u.kappa,
                dv[i] - u.a,
            ]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_gives_constant_curvature_and_zero_accel() {
        let (r, v) = (25.0, 8.0);
        let w = v / r;
        let xy: Vec<[f64; 2]> = (0..350)
            .map(|i| {
                let t = i as f64 * DT;
                [r * (w * t).sin(), r - r * (w * t).cos()]
            })
            .collect();
        let sc = invert_positions(&xy, DT);
        for i in 2..348 {
            assert!((sc.controls[i].kappa - 1.0 / r).abs() < 1e-4, "{i}");
            assert!(sc.controls[i].a.abs() < 1e-3);
            assert!((sc.states[i].v - v).abs() < 1e-3);
        }
    }

    #[test]
    fn straight_line_constant_acceleration() {
        let (v0, a) = (3.0, 1.5);
        let xy: Vec<[f64; 2]> = (0..100)
            .map(|i| {
                let t = i as f64 * DT;
                let s = v0 * t + 0.5 * a * t * t;
                [s * 0.6, s * 0.8]
            })
            .collect();
        let sc = invert_positions(&xy, DT);
        for i in 2..98 {
            assert!((sc.controls[i].a - a).abs() < 1e-9);
            assert!(sc.controls[i].kappa.abs() < 1e-9);
            assert!((sc.states[i].theta - 0.8f64.atan2(0.6)).abs() < 1e-12);
        }
    }

    #[test]
    fn rk4_matches_analytic_circle() {
        let (r, v) = (10.0, 5.0);
        let u = vec![
            Control {
                kappa: 1.0 / r,
                a: 0.0
            };
            250
        ];
        let s = rollout(
            State {
                v,
                ..Default::default()
            },
            &u,
            DT,
        );
        let t = 250.0 * DT;
        let end = s.last().unwrap();
        let th = v / r * t;
        assert!((end.x - r * th.sin()).abs() < 1e-6);
        assert!((end.y - (r - r * th.cos())).abs() < 1e-6);
        assert!((end.theta - th).abs() < 1e-12);
    }

    #[test]
    fn residual_is_small_for_rollout() {
        let u: Vec<Control> = (0..200)
            .map(|i| Control {
                kappa: 0.05 * (i as f64 * 0.05).sin(),
                a: 0.5 * (i as f64 * 0.03).cos(),
            })
            .collect();
        let st = rollout(
            State {
                v: 6.0,
                ..Default::default()
            },
            &u,
            DT,
        );
        let r = ode_residual(&st[..200], &u, DT);
        for row in &r[1..199] {
            for v in row {
                assert!(v.abs() < 0.05, "{row:?}");
            }
        }
    }

    #[test]
    fn standstill_holds_heading() {
        let mut xy = vec![[0.0, 0.0]; 10];
        for (i, p) in xy.iter_mut().enumerate().skip(5) {
            *p = [0.0, (i - 5) as f64 * 0.2];
        }
        let sc = invert_positions(&xy, DT);
        assert!(sc.states.iter().all(|s| s.theta.is_finite()));
        assert!((sc.states[0].theta - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }
}
