//! A (mu/mu_w, lambda)-CMA-ES, the population-based search of `covtune tune --method cmaes`:
//! each generation samples `lambda` points from a normal distribution, the caller evaluates
//! them (in parallel: they are independent), and the `mu` best move the mean, the step size
//! and the covariance matrix.
//!
//! It follows N. Hansen, "The CMA Evolution Strategy: A Tutorial", arXiv:1604.00772 (2016;
//! 2023 revision), with its default parameters (Table 1, positive recombination weights only)
//! and its update equations (Algorithm: eqs. 41 to 47 for the mean, the evolution paths, the
//! covariance matrix and the step size, with the `h_sigma` stall of the rank-one path). The
//! eigendecomposition of the covariance matrix is refreshed lazily, as in the tutorial's
//! Matlab code (`purecmaes.m`). The normal draws come from a seeded ChaCha8 stream (Box-Muller
//! on its uniform draws) in a fixed order, on the caller's thread: the same seed, the same
//! search, whatever evaluates the points.

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The state of one CMA-ES search over `n` coordinates.
#[derive(Clone, Debug)]
pub struct Cmaes {
    /// Points per generation (`lambda`).
    lambda: usize,
    /// Recombination weights of the `mu` best points, summing to 1.
    weights: Vec<f64>,
    /// The variance-effective selection mass, `1 / sum w_i^2`.
    mueff: f64,
    /// Learning rate of the rank-one evolution path.
    cc: f64,
    /// Learning rate of the step-size path.
    cs: f64,
    /// Learning rate of the rank-one update.
    c1: f64,
    /// Learning rate of the rank-mu update.
    cmu: f64,
    /// Damping of the step-size update.
    damps: f64,
    /// `E||N(0, I)||`, approximated as in the tutorial.
    chi_n: f64,
    /// The distribution's mean.
    mean: DVector<f64>,
    /// The step size.
    sigma: f64,
    /// The covariance matrix `C = B D^2 B^T`.
    c: DMatrix<f64>,
    /// The eigenvectors of `C` (columns).
    b: DMatrix<f64>,
    /// The square roots of `C`'s eigenvalues.
    d: DVector<f64>,
    /// The rank-one evolution path.
    pc: DVector<f64>,
    /// The conjugate (step-size) evolution path.
    ps: DVector<f64>,
    /// Generations told so far.
    generation: usize,
    /// Points told so far, and at the last eigendecomposition.
    told: usize,
    eigen_told: usize,
    /// The normal draws.
    rng: ChaCha8Rng,
    /// The points of the last `ask`, as `z` (standard normal) draws: `x = m + sigma B D z`.
    asked: Vec<DVector<f64>>,
}

impl Cmaes {
    /// A search from `x0` with step size `sigma0` (> 0) and Hansen's default population
    /// `4 + floor(3 ln n)`, its draws from `seed`.
    pub fn new(x0: &[f64], sigma0: f64, seed: u64) -> Cmaes {
        let n = x0.len().max(1);
        let nf = n as f64;
        let lambda = 4 + (3.0 * nf.ln()).floor() as usize;
        let mu = lambda / 2;
        // w'_i = ln((lambda + 1) / 2) - ln i, normalised to sum 1 (tutorial eq. 49, positive part).
        let raw: Vec<f64> = (1..=mu)
            .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - (i as f64).ln())
            .collect();
        let total: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / total).collect();
        let mueff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let cc = (4.0 + mueff / nf) / (nf + 4.0 + 2.0 * mueff / nf);
        let cs = (mueff + 2.0) / (nf + mueff + 5.0);
        let c1 = 2.0 / ((nf + 1.3).powi(2) + mueff);
        let cmu = (1.0 - c1).min(2.0 * (mueff - 2.0 + 1.0 / mueff) / ((nf + 2.0).powi(2) + mueff));
        let damps = 1.0 + 2.0 * (((mueff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + cs;
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        Cmaes {
            lambda,
            weights,
            mueff,
            cc,
            cs,
            c1,
            cmu,
            damps,
            chi_n,
            mean: DVector::from_column_slice(x0),
            sigma: sigma0,
            c: DMatrix::identity(n, n),
            b: DMatrix::identity(n, n),
            d: DVector::from_element(n, 1.0),
            pc: DVector::zeros(n),
            ps: DVector::zeros(n),
            generation: 0,
            told: 0,
            eigen_told: 0,
            rng: ChaCha8Rng::seed_from_u64(seed),
            asked: Vec::new(),
        }
    }

    /// Points per generation.
    pub fn lambda(&self) -> usize {
        self.lambda
    }

    /// The distribution's mean: the search's current estimate.
    pub fn mean(&self) -> &[f64] {
        self.mean.as_slice()
    }

    /// The largest standard deviation of the distribution along a coordinate,
    /// `sigma * sqrt(max_i C_ii)`: the search has converged when it is small.
    pub fn spread(&self) -> f64 {
        let max_var = (0..self.c.nrows())
            .map(|i| self.c[(i, i)])
            .fold(0.0, f64::max);
        self.sigma * max_var.sqrt()
    }

    /// One standard normal draw (Box-Muller on two uniform draws).
    fn normal(&mut self) -> f64 {
        // 1 - [0, 1) is (0, 1]: the logarithm is finite.
        let u1 = 1.0 - self.rng.random::<f64>();
        let u2: f64 = self.rng.random();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// The next generation's `lambda` points, `m + sigma B D z` with `z ~ N(0, I)`.
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        let n = self.mean.len();
        self.asked = (0..self.lambda)
            .map(|_| DVector::from_iterator(n, (0..n).map(|_| self.normal())))
            .collect();
        self.asked
            .iter()
            .map(|z| {
                let y = &self.b * self.d.component_mul(z);
                (&self.mean + self.sigma * y).as_slice().to_vec()
            })
            .collect()
    }

    /// Updates the distribution with the costs of the last `ask`'s points (smaller is
    /// better), in the order they were asked. Ties keep that order.
    pub fn tell(&mut self, points: &[Vec<f64>], costs: &[f64]) {
        let n = self.mean.len();
        let nf = n as f64;
        let mut order: Vec<usize> = (0..points.len().min(costs.len())).collect();
        order.sort_by(|&a, &b| costs[a].total_cmp(&costs[b]));
        let old = self.mean.clone();
        // y_i = (x_i:lambda - m_old) / sigma for the mu best.
        let ys: Vec<DVector<f64>> = order
            .iter()
            .take(self.weights.len())
            .map(|&k| (DVector::from_column_slice(&points[k]) - &old) / self.sigma)
            .collect();
        let y_w = ys
            .iter()
            .zip(&self.weights)
            .fold(DVector::zeros(n), |acc, (y, w)| acc + y * *w);
        // Eq. 41: the mean moves by the weighted step.
        self.mean = &old + self.sigma * &y_w;
        // Eq. 43: the conjugate path, with C^(-1/2) = B D^-1 B^T.
        let c_inv_sqrt_y = &self.b * (self.b.transpose() * &y_w).component_div(&self.d);
        self.ps = (1.0 - self.cs) * &self.ps
            + (self.cs * (2.0 - self.cs) * self.mueff).sqrt() * c_inv_sqrt_y;
        self.generation += 1;
        self.told += points.len();
        let ps_norm = self.ps.norm();
        // The rank-one path stalls while the step-size path is long (eq. 45's h_sigma).
        let h_sigma =
            ps_norm / (1.0 - (1.0 - self.cs).powi(2 * self.generation as i32)).sqrt() / self.chi_n
                < 1.4 + 2.0 / (nf + 1.0);
        let h = if h_sigma { 1.0 } else { 0.0 };
        // Eq. 45.
        self.pc =
            (1.0 - self.cc) * &self.pc + h * (self.cc * (2.0 - self.cc) * self.mueff).sqrt() * &y_w;
        // Eq. 47, the weights summing to 1; `c1a` makes up for a stalled path (eq. 46's note).
        let c1a = self.c1 * (1.0 - (1.0 - h * h) * self.cc * (2.0 - self.cc));
        let rank_mu = ys
            .iter()
            .zip(&self.weights)
            .fold(DMatrix::zeros(n, n), |acc, (y, w)| {
                acc + *w * y * y.transpose()
            });
        self.c = (1.0 - c1a - self.cmu) * &self.c
            + self.c1 * &self.pc * self.pc.transpose()
            + self.cmu * rank_mu;
        // Eq. 44: the step size grows when the conjugate path is longer than expected.
        self.sigma *= ((self.cs / self.damps) * (ps_norm / self.chi_n - 1.0)).exp();
        // The eigendecomposition, lazily (every lambda / (c1 + cmu) / n / 10 points).
        if (self.told - self.eigen_told) as f64
            > self.lambda as f64 / (self.c1 + self.cmu) / nf / 10.0
        {
            self.eigen_told = self.told;
            self.c = (&self.c + self.c.transpose()) * 0.5;
            let eigen = SymmetricEigen::new(self.c.clone());
            self.b = eigen.eigenvectors;
            // A covariance matrix is positive definite; rounding may leave an eigenvalue at or
            // just below 0, which would stop the search along it.
            self.d = eigen.eigenvalues.map(|v| v.max(1e-300).sqrt());
        }
    }
}

/// Minimises `f` from `x0` with step size `sigma0` within `max_evals` evaluations, serially;
/// the best point and its value.
pub fn minimise(
    f: impl Fn(&[f64]) -> f64,
    x0: &[f64],
    sigma0: f64,
    seed: u64,
    max_evals: usize,
) -> (Vec<f64>, f64) {
    let mut es = Cmaes::new(x0, sigma0, seed);
    let mut best = (x0.to_vec(), f(x0));
    let mut evals = 1;
    while evals + es.lambda() <= max_evals {
        let points = es.ask();
        let costs: Vec<f64> = points.iter().map(|x| f(x)).collect();
        evals += points.len();
        for (x, &c) in points.iter().zip(&costs) {
            if c < best.1 {
                best = (x.clone(), c);
            }
        }
        es.tell(&points, &costs);
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere(x: &[f64]) -> f64 {
        x.iter().map(|v| v * v).sum()
    }

    /// An ellipsoid of condition 10^6 with its minimum (0) at (1, 2, ..., n).
    fn shifted_ellipsoid(x: &[f64]) -> f64 {
        let n = x.len() as f64;
        x.iter()
            .enumerate()
            .map(|(i, v)| 1e6f64.powf(i as f64 / (n - 1.0)) * (v - (i + 1) as f64).powi(2))
            .sum()
    }

    /// Rosenbrock's valley in 2-D: minimum 0 at (1, 1).
    fn rosenbrock(x: &[f64]) -> f64 {
        100.0 * (x[1] - x[0] * x[0]).powi(2) + (1.0 - x[0]).powi(2)
    }

    #[test]
    fn the_default_parameters_are_the_tutorials_for_two_dimensions() {
        let es = Cmaes::new(&[0.0, 0.0], 1.0, 0);
        // lambda = 4 + floor(3 ln 2) = 6, mu = 3, w' = ln 3.5 - ln i.
        assert_eq!(es.lambda, 6);
        assert_eq!(es.weights.len(), 3);
        let raw = [
            3.5f64.ln(),
            3.5f64.ln() - 2f64.ln(),
            3.5f64.ln() - 3f64.ln(),
        ];
        let total: f64 = raw.iter().sum();
        for (w, r) in es.weights.iter().zip(raw) {
            assert!((w - r / total).abs() < 1e-15);
        }
        assert!((es.weights.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        let mueff = 1.0 / es.weights.iter().map(|w| w * w).sum::<f64>();
        assert!((es.cs - (mueff + 2.0) / (2.0 + mueff + 5.0)).abs() < 1e-15);
        assert!((es.c1 - 2.0 / (3.3f64.powi(2) + mueff)).abs() < 1e-15);
        // E||N(0, I_2)|| = sqrt(pi / 2) = 1.2533; the tutorial's approximation is within 0.2 %.
        assert!((es.chi_n - (std::f64::consts::PI / 2.0).sqrt()).abs() < 2.5e-3);
    }

    #[test]
    fn it_finds_the_minimum_of_the_sphere() {
        let (x, fx) = minimise(sphere, &[3.0, -2.0, 1.0, 4.0], 1.0, 1, 3000);
        assert!(fx < 1e-12, "{fx} at {x:?}");
        assert!(x.iter().all(|v| v.abs() < 1e-6), "{x:?}");
    }

    #[test]
    fn it_finds_the_shifted_minimum_of_an_ill_conditioned_ellipsoid() {
        // Only an adapted covariance matrix gets this far on a condition of a million.
        let (x, fx) = minimise(shifted_ellipsoid, &[0.0; 4], 1.0, 2, 8000);
        assert!(fx < 1e-8, "{fx} at {x:?}");
        for (i, v) in x.iter().enumerate() {
            assert!((v - (i + 1) as f64).abs() < 1e-3, "{x:?}");
        }
    }

    #[test]
    fn it_follows_rosenbrocks_valley_to_one_one() {
        let (x, fx) = minimise(rosenbrock, &[-1.2, 1.0], 0.5, 3, 4000);
        assert!(fx < 1e-10, "{fx} at {x:?}");
        assert!(
            (x[0] - 1.0).abs() < 1e-4 && (x[1] - 1.0).abs() < 1e-4,
            "{x:?}"
        );
    }

    #[test]
    fn the_same_seed_gives_the_same_points_and_another_seed_others() {
        let run = |seed| {
            let mut es = Cmaes::new(&[0.5, 0.5], 0.2, seed);
            let mut all = Vec::new();
            for _ in 0..3 {
                let points = es.ask();
                let costs: Vec<f64> = points.iter().map(|x| rosenbrock(x)).collect();
                es.tell(&points, &costs);
                all.extend(points.into_iter().flatten().map(f64::to_bits));
            }
            all
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
    }

    #[test]
    fn normal_draws_have_mean_zero_and_variance_one() {
        let mut es = Cmaes::new(&[0.0], 1.0, 11);
        let draws: Vec<f64> = (0..20000).map(|_| es.normal()).collect();
        let mean = draws.iter().sum::<f64>() / draws.len() as f64;
        let var = draws.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / draws.len() as f64;
        // Standard errors: 1/sqrt(20000) = 0.007 for the mean, 0.01 for the variance.
        assert!(mean.abs() < 0.03, "{mean}");
        assert!((var - 1.0).abs() < 0.04, "{var}");
    }
}
