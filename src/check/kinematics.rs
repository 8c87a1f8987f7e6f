//! The KBM check of one trajectory: per step, the motion quantities a [`LimitProfile`]
//! bounds, which limits each step violates and by how much, and the one-step defect of a
//! series' states against its positions.
//!
//! Every step gets every value (nothing is downsampled). From positions, velocity comes from
//! central differences and acceleration (longitudinal and lateral) from the three-point
//! second difference, the tightest stencils, so that one-step spikes and frame-to-frame
//! zigzag stay visible at 25 Hz.
//!
//! Curvature is the path's, measured over [`CURVATURE_CHORD`] of travel on each side of the
//! step (the circle through three points of the path): κ = θ̇ / v from time derivatives turns
//! centimetres of tracking noise into a curvature noise that grows as 1/v², and a rate of
//! that as 1/v³, so at the few m/s of a roundabout's entry queue it measured the tracker,
//! not the steering. Over a fixed length of path the noise does not grow as the vehicle
//! slows. Curvature rate is the difference of that curvature over ±[`RATE_HALF_WINDOW`]
//! steps; jerk is the change of a_lon over [`JERK_SPAN`] steps (1 s), the averaging ISO
//! 15622 prescribes for its jerk limit. Both concern sustained rates (a steering wheel
//! turning, a brake pedal pressed); the spikes a rate of a spike would show are judged by
//! the accelerations themselves.

use serde::{Deserialize, Serialize};

use super::limits::{Bounds, LimitProfile};
use crate::geometry::P2;
use crate::kbm::{gradient, Control, State};

/// The motion quantities of one step (SI units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StepMotion {
    pub speed: f64,
    /// Longitudinal acceleration (signed: negative brakes).
    pub a_lon: f64,
    /// Lateral acceleration by the three-point stencil (signed: positive turns left); not
    /// v² × `curvature`, which is the path's over several metres.
    pub a_lat: f64,
    /// Path curvature over ±[`CURVATURE_CHORD`] of travel (signed; 1/m).
    pub curvature: f64,
    pub curvature_rate: f64,
    pub jerk: f64,
}

/// The motion of a whole trajectory, one entry per step.
pub fn motion_from_positions(xy: &[P2], dt: f64) -> Vec<StepMotion> {
    let n = xy.len();
    if n < 3 {
        return vec![zero_motion(); n];
    }
    let xs: Vec<f64> = xy.iter().map(|p| p[0]).collect();
    let ys: Vec<f64> = xy.iter().map(|p| p[1]).collect();
    let (vx, vy) = (gradient(&xs, dt), gradient(&ys, dt));
    let second = |v: &[f64]| -> Vec<f64> {
        let mut a = vec![0.0; n];
        for k in 1..n - 1 {
            a[k] = (v[k + 1] - 2.0 * v[k] + v[k - 1]) / (dt * dt);
        }
        a[0] = a[1];
        a[n - 1] = a[n - 2];
        a
    };
    let (ax, ay) = (second(&xs), second(&ys));
    let mut speed = vec![0.0; n];
    let mut a_lon = vec![0.0; n];
    let mut a_lat = vec![0.0; n];
    for k in 0..n {
        let v = vx[k].hypot(vy[k]);
        speed[k] = v;
        if v > 1e-6 {
            a_lon[k] = (ax[k] * vx[k] + ay[k] * vy[k]) / v;
            a_lat[k] = (vx[k] * ay[k] - vy[k] * ax[k]) / v;
        } else {
            a_lon[k] = ax[k].hypot(ay[k]);
        }
    }
    let kappa = path_curvature(xy, CURVATURE_CHORD);
    let jerk = rate(&a_lon, JERK_SPAN / 2, JERK_SPAN - JERK_SPAN / 2, dt);
    let kdot = rate(&kappa, RATE_HALF_WINDOW, RATE_HALF_WINDOW, dt);
    (0..n)
        .map(|k| StepMotion {
            speed: speed[k],
            a_lon: a_lon[k],
            a_lat: a_lat[k],
            curvature: kappa[k],
            curvature_rate: kdot[k],
            jerk: jerk[k],
        })
        .collect()
}

fn zero_motion() -> StepMotion {
    StepMotion {
        speed: 0.0,
        a_lon: 0.0,
        a_lat: 0.0,
        curvature: 0.0,
        curvature_rate: 0.0,
        jerk: 0.0,
    }
}

/// Length of path (m) on each side of a step over which its curvature is measured. With
/// rounD-like tracking noise (a few cm, correlated over ~0.4 s) 3 m keeps the curvature
/// noise near 0.01 1/m at any speed, while a 3 m radius still reads as 3 m (the circle
/// through three points of a circle is that circle) and, at 10 m/s, a change of curvature
/// is seen within ±0.3 s.
pub const CURVATURE_CHORD: f64 = 3.0;

/// Half width (steps) of the difference behind the curvature rate: ±0.2 s.
pub const RATE_HALF_WINDOW: usize = 5;

/// Steps over which jerk is averaged: 1 s at 25 Hz, as ISO 15622 averages its jerk limit
/// ("over any 1 s period").
pub const JERK_SPAN: usize = 25;

/// Rate of change by a difference from `back` steps before to `ahead` steps after (fewer
/// near the ends).
fn rate(v: &[f64], back: usize, ahead: usize, dt: f64) -> Vec<f64> {
    let n = v.len();
    (0..n)
        .map(|k| {
            let (lo, hi) = (k.saturating_sub(back), (k + ahead).min(n - 1));
            if hi == lo {
                0.0
            } else {
                (v[hi] - v[lo]) / ((hi - lo) as f64 * dt)
            }
        })
        .collect()
}

/// Signed curvature of the circle through the points `chord` of path before and after each
/// step (at least one step away). Steps nearer a track's end than `chord` take the
/// curvature of the nearest step that has both (so the ends add no spurious rate); a track
/// that never travels 2 × `chord` has zero curvature throughout (nothing to resolve it).
pub fn path_curvature(xy: &[P2], chord: f64) -> Vec<f64> {
    let n = xy.len();
    let mut s = vec![0.0; n];
    for k in 1..n {
        s[k] = s[k - 1] + (xy[k][0] - xy[k - 1][0]).hypot(xy[k][1] - xy[k - 1][1]);
    }
    let mut kappa = vec![0.0; n];
    let mut ok = vec![false; n];
    // Two pointers: `lo` is the last index at least `chord` behind k, `hi` the first at
    // least `chord` ahead.
    let (mut lo, mut hi) = (0usize, 0usize);
    for k in 0..n {
        while lo + 1 < k && s[k] - s[lo + 1] >= chord {
            lo += 1;
        }
        if hi < k + 1 {
            hi = k + 1;
        }
        while hi < n && s[hi] - s[k] < chord {
            hi += 1;
        }
        if k == 0 || hi >= n || s[k] - s[lo] < chord {
            continue;
        }
        let (a, b) = (xy[lo], xy[k]);
        let c = xy[hi];
        let (ux, uy) = (b[0] - a[0], b[1] - a[1]);
        let (wx, wy) = (c[0] - b[0], c[1] - b[1]);
        let den = ux.hypot(uy) * wx.hypot(wy) * (c[0] - a[0]).hypot(c[1] - a[1]);
        if den > 0.0 {
            kappa[k] = 2.0 * (ux * wy - uy * wx) / den;
            ok[k] = true;
        }
    }
    // Fill the unresolved steps from the nearest resolved one.
    let resolved: Vec<usize> = (0..n).filter(|&k| ok[k]).collect();
    if !resolved.is_empty() {
        let mut j = 0;
        for k in 0..n {
            while j + 1 < resolved.len() && resolved[j + 1].abs_diff(k) <= resolved[j].abs_diff(k) {
                j += 1;
            }
            if !ok[k] {
                kappa[k] = kappa[resolved[j]];
            }
        }
    }
    kappa
}

/// A bounded quantity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    Speed,
    Acceleration,
    Braking,
    Curvature,
    CurvatureRate,
    LateralAcceleration,
    CombinedAcceleration,
    Jerk,
    /// One-step defect of the written states against the written positions (m).
    PositionDefect,
    /// One-step defect of the heading (rad).
    HeadingDefect,
    /// One-step defect of the speed (m/s).
    SpeedDefect,
    /// Backwards speed of the states (m/s): the KBM's v < 0, which positions alone cannot
    /// tell from forward driving.
    Reversing,
}

impl Quantity {
    pub const ALL: [Quantity; 8] = [
        Quantity::Speed,
        Quantity::Acceleration,
        Quantity::Braking,
        Quantity::Curvature,
        Quantity::CurvatureRate,
        Quantity::LateralAcceleration,
        Quantity::CombinedAcceleration,
        Quantity::Jerk,
    ];

    /// Name with unit, for messages.
    pub fn label(self) -> &'static str {
        match self {
            Quantity::Speed => "speed (m/s)",
            Quantity::Acceleration => "acceleration (m/s²)",
            Quantity::Braking => "braking (m/s²)",
            Quantity::Curvature => "|curvature| (1/m)",
            Quantity::CurvatureRate => "|curvature rate| (1/(m·s))",
            Quantity::LateralAcceleration => "|lateral acceleration| (m/s²)",
            Quantity::CombinedAcceleration => "combined acceleration (m/s²)",
            Quantity::Jerk => "|jerk| (m/s³)",
            Quantity::PositionDefect => "states do not match positions: position defect (m)",
            Quantity::HeadingDefect => "states do not match positions: heading defect (rad)",
            Quantity::SpeedDefect => "states do not match positions: speed defect (m/s)",
            Quantity::Reversing => "reversing: negative speed state (m/s)",
        }
    }

    fn bounds(self, p: &LimitProfile) -> Bounds {
        match self {
            Quantity::PositionDefect
            | Quantity::HeadingDefect
            | Quantity::SpeedDefect
            | Quantity::Reversing => unreachable!("defects are bounded by DefectLimits"),
            Quantity::Speed => p.speed,
            Quantity::Acceleration => p.acceleration,
            Quantity::Braking => p.braking,
            Quantity::Curvature => p.curvature,
            Quantity::CurvatureRate => p.curvature_rate,
            Quantity::LateralAcceleration => p.lateral_acceleration,
            Quantity::CombinedAcceleration => p.combined_acceleration,
            Quantity::Jerk => p.jerk,
        }
    }

    /// The magnitude this quantity bounds at one step; None where the limit does not
    /// apply (curvature terms below the profile's minimum speed).
    fn value(self, m: &StepMotion, p: &LimitProfile) -> Option<f64> {
        let curving = m.speed >= p.min_speed_for_curvature;
        Some(match self {
            Quantity::Speed => m.speed,
            Quantity::Acceleration => m.a_lon.max(0.0),
            Quantity::Braking => (-m.a_lon).max(0.0),
            Quantity::Curvature if curving => m.curvature.abs(),
            Quantity::CurvatureRate if curving => m.curvature_rate.abs(),
            Quantity::LateralAcceleration if curving => m.a_lat.abs(),
            Quantity::CombinedAcceleration => {
                let lat = if curving { m.a_lat } else { 0.0 };
                m.a_lon.hypot(lat)
            }
            Quantity::Jerk => m.jerk.abs(),
            // Curvature terms below the minimum speed; defects are not motion.
            _ => return None,
        })
    }
}

/// How far beyond normal a step or a trajectory goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Tier {
    Feasible,
    Aggressive,
    Infeasible,
}

impl std::fmt::Display for Tier {
    /// `feasible`, `aggressive`, `infeasible`: the label the CLI and the app show.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Tier::Feasible => "feasible",
            Tier::Aggressive => "aggressive",
            Tier::Infeasible => "infeasible",
        })
    }
}

/// One limit one step exceeds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StepViolation {
    pub step: usize,
    pub quantity: Quantity,
    pub tier: Tier,
    pub value: f64,
    /// The threshold of `tier` that `value` exceeds.
    pub limit: f64,
}

/// Every limit exceeded at every step, in step order.
pub fn violations(motion: &[StepMotion], profile: &LimitProfile) -> Vec<StepViolation> {
    let mut out = Vec::new();
    for (step, m) in motion.iter().enumerate() {
        for q in Quantity::ALL {
            let Some(v) = q.value(m, profile) else {
                continue;
            };
            let Some((tier, limit)) = classify(v, q.bounds(profile)) else {
                continue;
            };
            out.push(StepViolation {
                step,
                quantity: q,
                tier,
                value: v,
                limit,
            });
        }
    }
    out
}

/// The tier of a value against its bounds and the threshold it exceeds (None: feasible).
pub fn classify(v: f64, bd: Bounds) -> Option<(Tier, f64)> {
    if v > bd.infeasible || v.is_nan() {
        Some((Tier::Infeasible, bd.infeasible))
    } else if v > bd.aggressive {
        Some((Tier::Aggressive, bd.aggressive))
    } else {
        None
    }
}

/// Tiers of the one-step defect `‖s[k+1] − RK4(s[k], u[k])‖` of a series that carries
/// states: an exact rollout has zero defect (to rounding), so these only need to sit above
/// the file formats' rounding and far below what a reader would notice. The infeasible
/// position tier, 2 cm in one 40 ms step, is a 0.5 m/s disagreement between the speed the
/// states claim and the speed the positions move at.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DefectLimits {
    /// Position part (m).
    pub position: Bounds,
    /// Heading (rad): 0.02 rad per step is 0.5 rad/s of yaw the controls do not explain.
    pub heading: Bounds,
    /// Speed (m/s): 0.1 m/s per step is 2.5 m/s² the acceleration does not explain.
    pub speed: Bounds,
    /// Backwards speed (m/s): creeping back is aggressive, reversing at walking pace or
    /// faster is beyond the forward-driving model (and no road user backs up in a
    /// roundabout).
    pub reversing: Bounds,
}

impl Default for DefectLimits {
    fn default() -> Self {
        DefectLimits {
            position: Bounds {
                aggressive: 0.005,
                infeasible: 0.02,
            },
            heading: Bounds {
                aggressive: 0.005,
                infeasible: 0.02,
            },
            speed: Bounds {
                aggressive: 0.025,
                infeasible: 0.1,
            },
            reversing: Bounds {
                aggressive: 0.05,
                infeasible: 0.5,
            },
        }
    }
}

/// The one-step defect per step k (of k + 1 against the RK4 step from k) of a written
/// series: positions `xy`, headings `heading`, speeds and controls from `states` and
/// `controls` (their x, y are not used: the written positions are what is judged).
/// Returns (position, |heading|, |speed|) per step, one fewer than frames.
pub fn defects(
    xy: &[P2],
    heading: &[f64],
    states: &[State],
    controls: &[Control],
    dt: f64,
) -> Vec<[f64; 3]> {
    let n = xy
        .len()
        .min(heading.len())
        .min(states.len())
        .min(controls.len());
    (0..n.saturating_sub(1))
        .map(|k| {
            let s = State {
                x: xy[k][0],
                y: xy[k][1],
                theta: heading[k],
                v: states[k].v,
            };
            let p = crate::kbm::rk4_step(s, controls[k], dt);
            let dth = crate::geometry::wrap_pi(heading[k + 1] - p.theta);
            [
                (xy[k + 1][0] - p.x).hypot(xy[k + 1][1] - p.y),
                dth.abs(),
                (states[k + 1].v - p.v).abs(),
            ]
        })
        .collect()
}

/// Every defect beyond its aggressive tier, as step violations (at step k + 1 for the step
/// from k to k + 1, where [`crate::check::Consistency`] reports it too), and every step
/// whose speed state is backwards beyond the reversing tier.
pub fn defect_violations(
    defects: &[[f64; 3]],
    states: &[State],
    limits: &DefectLimits,
) -> Vec<StepViolation> {
    let mut out = Vec::new();
    for (step, s) in states.iter().enumerate() {
        if let Some((tier, limit)) = classify(-s.v, limits.reversing) {
            out.push(StepViolation {
                step,
                quantity: Quantity::Reversing,
                tier,
                value: -s.v,
                limit,
            });
        }
    }
    for (step, d) in defects.iter().enumerate() {
        for (q, v, bd) in [
            (Quantity::PositionDefect, d[0], limits.position),
            (Quantity::HeadingDefect, d[1], limits.heading),
            (Quantity::SpeedDefect, d[2], limits.speed),
        ] {
            if let Some((tier, limit)) = classify(v, bd) {
                out.push(StepViolation {
                    step: step + 1,
                    quantity: q,
                    tier,
                    value: v,
                    limit,
                });
            }
        }
    }
    out
}

/// The violations of one quantity and tier over a trajectory, for a verdict.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ViolationSummary {
    pub quantity: Quantity,
    pub tier: Tier,
    pub steps: usize,
    pub first_step: usize,
    pub last_step: usize,
    /// The largest value and where.
    pub worst: f64,
    pub worst_step: usize,
    pub limit: f64,
}

/// Groups step violations by quantity and tier (most severe first).
pub fn summarize(v: &[StepViolation]) -> Vec<ViolationSummary> {
    let mut map: std::collections::BTreeMap<(std::cmp::Reverse<Tier>, Quantity), ViolationSummary> =
        Default::default();
    for s in v {
        let e = map
            .entry((std::cmp::Reverse(s.tier), s.quantity))
            .or_insert(ViolationSummary {
                quantity: s.quantity,
                tier: s.tier,
                steps: 0,
                first_step: s.step,
                last_step: s.step,
                worst: s.value,
                worst_step: s.step,
                limit: s.limit,
            });
        e.steps += 1;
        e.last_step = s.step;
        if s.value > e.worst {
            e.worst = s.value;
            e.worst_step = s.step;
        }
    }
    map.into_values().collect()
}
