//! Unscented Kalman filter and Rauch–Tung–Striebel smoother with Merwe's scaled sigma
//! points, step for step as filterpy's `UnscentedKalmanFilter` (`batch_filter`,
//! `rts_smoother`) so that results can be checked against it (tests/ukf.rs, 1e-8). The
//! smoothness metric runs it with the KBM as process model ([`kbm_process`]).

use nalgebra::{SMatrix, SVector};

use crate::kbm::{rk4_step, Control, State};

/// Why filtering stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UkfError {
    #[error("step {step}: {what} is not positive definite")]
    NotPositiveDefinite { step: usize, what: &'static str },
    #[error("step {step}: {what} is singular")]
    Singular { step: usize, what: &'static str },
}

/// Merwe's scaled sigma points (filterpy `MerweScaledSigmaPoints(n, alpha, beta, kappa)`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MerwePoints {
    pub alpha: f64,
    pub beta: f64,
    pub kappa: f64,
}

impl MerwePoints {
    fn lambda(&self, n: usize) -> f64 {
        self.alpha * self.alpha * (n as f64 + self.kappa) - n as f64
    }

    /// Mean and covariance weights (Wm, Wc) for dimension `n`.
    pub fn weights(&self, n: usize) -> (Vec<f64>, Vec<f64>) {
        let l = self.lambda(n);
        let c = 0.5 / (n as f64 + l);
        let mut wm = vec![c; 2 * n + 1];
        let mut wc = wm.clone();
        wm[0] = l / (n as f64 + l);
        wc[0] = l / (n as f64 + l) + (1.0 - self.alpha * self.alpha + self.beta);
        (wm, wc)
    }

    /// The 2n + 1 points: x, then x ± the columns of the lower Cholesky factor of
    /// (λ + n)·P (filterpy's rows of the upper factor).
    pub fn points<const N: usize>(
        &self,
        x: &SVector<f64, N>,
        p: &SMatrix<f64, N, N>,
    ) -> Option<Vec<SVector<f64, N>>> {
        let scaled = p * (self.lambda(N) + N as f64);
        let l = scaled.cholesky()?.l();
        let mut out = Vec::with_capacity(2 * N + 1);
        out.push(*x);
        for k in 0..N {
            out.push(x + l.column(k));
        }
        for k in 0..N {
            out.push(x - l.column(k));
        }
        Some(out)
    }
}

/// Weighted mean and covariance of points, plus `noise` (filterpy `unscented_transform`).
fn unscented_transform<const D: usize>(
    pts: &[SVector<f64, D>],
    wm: &[f64],
    wc: &[f64],
    noise: &SMatrix<f64, D, D>,
) -> (SVector<f64, D>, SMatrix<f64, D, D>) {
    let mean = pts
        .iter()
        .zip(wm)
        .fold(SVector::<f64, D>::zeros(), |acc, (p, w)| acc + p * *w);
    let mut cov = *noise;
    for (p, w) in pts.iter().zip(wc) {
        let d = p - mean;
        cov += d * d.transpose() * *w;
    }
    (mean, cov)
}

/// An unscented Kalman filter with state size N, measurement size M, process model `fx`
/// (state, dt → state) and measurement model `hx`.
pub struct Ukf<const N: usize, const M: usize, F, H>
where
    F: Fn(&SVector<f64, N>, f64) -> SVector<f64, N>,
    H: Fn(&SVector<f64, N>) -> SVector<f64, M>,
{
    pub x: SVector<f64, N>,
    pub p: SMatrix<f64, N, N>,
    pub q: SMatrix<f64, N, N>,
    pub r: SMatrix<f64, M, M>,
    pub points: MerwePoints,
    wm: Vec<f64>,
    wc: Vec<f64>,
    fx: F,
    hx: H,
    /// Sigma points of the current prior (regenerated after each predict, as filterpy).
    sigmas: Vec<SVector<f64, N>>,
}

impl<const N: usize, const M: usize, F, H> Ukf<N, M, F, H>
where
    F: Fn(&SVector<f64, N>, f64) -> SVector<f64, N>,
    H: Fn(&SVector<f64, N>) -> SVector<f64, M>,
{
    /// A filter at state `x` with covariance `p`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        x: SVector<f64, N>,
        p: SMatrix<f64, N, N>,
        q: SMatrix<f64, N, N>,
        r: SMatrix<f64, M, M>,
        points: MerwePoints,
        fx: F,
        hx: H,
    ) -> Self {
        let (wm, wc) = points.weights(N);
        Ukf {
            x,
            p,
            q,
            r,
            points,
            wm,
            wc,
            fx,
            hx,
            sigmas: Vec::new(),
        }
    }

    /// Prior for the next step.
    pub fn predict(&mut self, dt: f64, step: usize) -> Result<(), UkfError> {
        let pts = self
            .points
            .points(&self.x, &self.p)
            .ok_or(UkfError::NotPositiveDefinite { step, what: "P" })?;
        let f: Vec<_> = pts.iter().map(|s| (self.fx)(s, dt)).collect();
        (self.x, self.p) = unscented_transform(&f, &self.wm, &self.wc, &self.q);
        self.sigmas =
            self.points
                .points(&self.x, &self.p)
                .ok_or(UkfError::NotPositiveDefinite {
                    step,
                    what: "predicted P",
                })?;
        Ok(())
    }

    /// Posterior after measuring `z`.
    pub fn update(&mut self, z: &SVector<f64, M>, step: usize) -> Result<(), UkfError> {
        let h: Vec<_> = self.sigmas.iter().map(|s| (self.hx)(s)).collect();
        let (zp, s) = unscented_transform(&h, &self.wm, &self.wc, &self.r);
        let si = s
            .try_inverse()
            .ok_or(UkfError::Singular { step, what: "S" })?;
        let mut pxz = SMatrix::<f64, N, M>::zeros();
        for ((sf, sh), w) in self.sigmas.iter().zip(&h).zip(&self.wc) {
            pxz += (sf - self.x) * (sh - zp).transpose() * *w;
        }
        let k = pxz * si;
        self.x += k * (z - zp);
        self.p -= k * s * k.transpose();
        Ok(())
    }

    /// predict + update for every measurement (filterpy `batch_filter`): the posterior
    /// means and covariances.
    #[allow(clippy::type_complexity)]
    pub fn batch_filter(
        &mut self,
        zs: &[SVector<f64, M>],
        dt: f64,
    ) -> Result<(Vec<SVector<f64, N>>, Vec<SMatrix<f64, N, N>>), UkfError> {
        let mut xs = Vec::with_capacity(zs.len());
        let mut ps = Vec::with_capacity(zs.len());
        for (i, z) in zs.iter().enumerate() {
            self.predict(dt, i)?;
            self.update(z, i)?;
            xs.push(self.x);
            ps.push(self.p);
        }
        Ok((xs, ps))
    }

    /// Rauch–Tung–Striebel smoothing of filtered `xs`, `ps` (filterpy `rts_smoother`).
    #[allow(clippy::type_complexity)]
    pub fn rts_smoother(
        &self,
        xs: &[SVector<f64, N>],
        ps: &[SMatrix<f64, N, N>],
        dt: f64,
    ) -> Result<(Vec<SVector<f64, N>>, Vec<SMatrix<f64, N, N>>), UkfError> {
        let mut sx = xs.to_vec();
        let mut sp = ps.to_vec();
        for k in (0..xs.len().saturating_sub(1)).rev() {
            let pts = self
                .points
                .points(&xs[k], &ps[k])
                .ok_or(UkfError::NotPositiveDefinite { step: k, what: "P" })?;
            let f: Vec<_> = pts.iter().map(|s| (self.fx)(s, dt)).collect();
            let (xb, pb) = unscented_transform(&f, &self.wm, &self.wc, &self.q);
            let mut pxb = SMatrix::<f64, N, N>::zeros();
            for ((sf, s), w) in f.iter().zip(&pts).zip(&self.wc) {
                pxb += (s - xs[k]) * (sf - xb).transpose() * *w;
            }
            let pbi = pb.try_inverse().ok_or(UkfError::Singular {
                step: k,
                what: "predicted P",
            })?;
            let gain = pxb * pbi;
            sx[k] = sx[k] + gain * (sx[k + 1] - xb);
            sp[k] = sp[k] + gain * (sp[k + 1] - pb) * gain.transpose();
        }
        Ok((sx, sp))
    }
}

/// The KBM as a UKF process model on s = [x, y, θ, v, κ, a]: one RK4 step with κ and a
/// held (they change only through the process noise).
pub fn kbm_process(s: &SVector<f64, 6>, dt: f64) -> SVector<f64, 6> {
    let n = rk4_step(
        State {
            x: s[0],
            y: s[1],
            theta: s[2],
            v: s[3],
        },
        Control {
            kappa: s[4],
            a: s[5],
        },
        dt,
    );
    SVector::<f64, 6>::from([n.x, n.y, n.theta, n.v, s[4], s[5]])
}

/// Position measurement of the KBM state.
pub fn position_measurement(s: &SVector<f64, 6>) -> SVector<f64, 2> {
    SVector::<f64, 2>::new(s[0], s[1])
}

/// The KBM filter of the smoothness metric: [x, y, θ, v, κ, a] measured by position.
pub type KbmUkf = Ukf<
    6,
    2,
    fn(&SVector<f64, 6>, f64) -> SVector<f64, 6>,
    fn(&SVector<f64, 6>) -> SVector<f64, 2>,
>;
