//! CMA-ES (Hansen's (μ/μ_w, λ) with rank-one and rank-μ updates, cumulative step-size
//! adaptation), as an ask/tell optimiser so that many searches run in lockstep and share
//! one batched decode.

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// One CMA-ES search minimising a loss over ℝⁿ.
#[derive(Debug, Clone)]
pub struct Cmaes {
    n: usize,
    lambda: usize,
    weights: Vec<f64>,
    mueff: f64,
    cc: f64,
    cs: f64,
    c1: f64,
    cmu: f64,
    damps: f64,
    chi_n: f64,
    /// Distribution mean.
    pub mean: DVector<f64>,
    /// Global step size.
    pub sigma: f64,
    c: DMatrix<f64>,
    b: DMatrix<f64>,
    d: DVector<f64>,
    pc: DVector<f64>,
    ps: DVector<f64>,
    generation: usize,
    rng: ChaCha8Rng,
}

impl Cmaes {
    /// A search from `mean` with step size `sigma` and population `lambda` (≥ 2).
    pub fn new(mean: Vec<f64>, sigma: f64, lambda: usize, rng: ChaCha8Rng) -> Cmaes {
        let n = mean.len();
        let lambda = lambda.max(2);
        let mu = lambda / 2;
        let raw: Vec<f64> = (1..=mu)
            .map(|i| (mu as f64 + 0.5).ln() - (i as f64).ln())
            .collect();
        let sum: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / sum).collect();
        let mueff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let nf = n as f64;
        let cc = (4.0 + mueff / nf) / (nf + 4.0 + 2.0 * mueff / nf);
        let cs = (mueff + 2.0) / (nf + mueff + 5.0);
        let c1 = 2.0 / ((nf + 1.3).powi(2) + mueff);
        let cmu = (1.0 - c1).min(2.0 * (mueff - 2.0 + 1.0 / mueff) / ((nf + 2.0).powi(2) + mueff));
        let damps = 1.0 + 2.0 * (((mueff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + cs;
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        Cmaes {
            n,
            lambda,
            weights,
            mueff,
            cc,
            cs,
            c1,
            cmu,
            damps,
            chi_n,
            mean: DVector::from_vec(mean),
            sigma,
            c: DMatrix::identity(n, n),
            b: DMatrix::identity(n, n),
            d: DVector::from_element(n, 1.0),
            pc: DVector::zeros(n),
            ps: DVector::zeros(n),
            generation: 0,
            rng,
        }
    }

    /// Population size.
    pub fn lambda(&self) -> usize {
        self.lambda
    }

    /// λ new points to evaluate.
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        (0..self.lambda)
            .map(|_| {
                let z = DVector::from_fn(self.n, |_, _| self.rng.sample::<f64, _>(StandardNormal));
                let y = &self.b * self.d.component_mul(&z);
                (&self.mean + y * self.sigma).iter().copied().collect()
            })
            .collect()
    }

    /// Updates the distribution from the points of the last [`Cmaes::ask`] and their losses.
    pub fn tell(&mut self, xs: &[Vec<f64>], losses: &[f64]) {
        let mut order: Vec<usize> = (0..xs.len().min(losses.len())).collect();
        order.sort_by(|&a, &b| losses[a].total_cmp(&losses[b]));
        let old = self.mean.clone();
        let ys: Vec<DVector<f64>> = order
            .iter()
            .take(self.weights.len())
            .map(|&i| (DVector::from_column_slice(&xs[i]) - &old) / self.sigma)
            .collect();
        let mut yw = DVector::zeros(self.n);
        for (w, y) in self.weights.iter().zip(&ys) {
            yw += y * *w;
        }
        self.mean = &old + &yw * self.sigma;
        // C^(-1/2) y_w = B D⁻¹ Bᵀ y_w
        let inv_sqrt =
            &self.b * DMatrix::from_diagonal(&self.d.map(|v| 1.0 / v)) * self.b.transpose();
        self.ps = &self.ps * (1.0 - self.cs)
            + inv_sqrt * &yw * (self.cs * (2.0 - self.cs) * self.mueff).sqrt();
        self.generation += 1;
        let ps_norm = self.ps.norm();
        let hsig =
            ps_norm / (1.0 - (1.0 - self.cs).powi(2 * self.generation as i32)).sqrt() / self.chi_n
                < 1.4 + 2.0 / (self.n as f64 + 1.0);
        let h = if hsig { 1.0 } else { 0.0 };
        self.pc = &self.pc * (1.0 - self.cc)
            + &yw * (h * (self.cc * (2.0 - self.cc) * self.mueff).sqrt());
        let mut rank_mu = DMatrix::zeros(self.n, self.n);
        for (w, y) in self.weights.iter().zip(&ys) {
            rank_mu += y * y.transpose() * *w;
        }
        let rank_one =
            &self.pc * self.pc.transpose() + &self.c * ((1.0 - h) * self.cc * (2.0 - self.cc));
        self.c = &self.c * (1.0 - self.c1 - self.cmu) + rank_one * self.c1 + rank_mu * self.cmu;
        self.sigma *= ((self.cs / self.damps) * (ps_norm / self.chi_n - 1.0)).exp();
        // Symmetric by construction up to rounding; decompose for the next samples.
        let sym = (&self.c + self.c.transpose()) * 0.5;
        let eig = SymmetricEigen::new(sym.clone());
        self.c = sym;
        self.b = eig.eigenvectors;
        self.d = eig.eigenvalues.map(|v| v.max(1e-20).sqrt());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// Minimises an ill-conditioned, rotated quadratic (condition 1e4) in 6-D.
    #[test]
    fn finds_the_minimum_of_an_ellipsoid() {
        let loss = |x: &[f64]| -> f64 {
            let r: Vec<f64> = (0..x.len())
                .map(|i| x[i] + if i + 1 < x.len() { 0.5 * x[i + 1] } else { 0.0 } - 1.0)
                .collect();
            r.iter()
                .enumerate()
                .map(|(i, v)| 10f64.powf(4.0 * i as f64 / 5.0) * v * v)
                .sum()
        };
        let mut es = Cmaes::new(vec![0.0; 6], 1.0, 12, ChaCha8Rng::seed_from_u64(3));
        let mut best = f64::INFINITY;
        for _ in 0..400 {
            let xs = es.ask();
            let ls: Vec<f64> = xs.iter().map(|x| loss(x)).collect();
            best = ls.iter().copied().fold(best, f64::min);
            es.tell(&xs, &ls);
        }
        assert!(best < 1e-8, "best loss {best}");
        // Random search with the same budget gets nowhere near.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let random_best = (0..4800)
            .map(|_| {
                let x: Vec<f64> = (0..6).map(|_| rng.gen_range(-2.0..2.0)).collect();
                loss(&x)
            })
            .fold(f64::INFINITY, f64::min);
        assert!(random_best > 1e-3, "random {random_best}");
    }
}
