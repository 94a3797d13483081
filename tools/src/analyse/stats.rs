//! Statistics and fits: moments, straight lines with standard errors from the covariance,
//! maximum-likelihood fits of Gaussian and log-normal samples, the power-law tail of
//! Clauset, Shalizi and Newman (2009), histograms, and a seeded bootstrap.
//!
//! Every fit returns its parameters with standard errors and says how they were obtained
//! (`method`), so the report and the splash function can quote them as they are.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// Mean of `x`; `None` when empty.
pub fn mean(x: &[f64]) -> Option<f64> {
    (!x.is_empty()).then(|| x.iter().sum::<f64>() / x.len() as f64)
}

/// The median of `x` (the mean of the two middle values for an even count); `None`
/// when empty. Sorts `x` in place.
pub fn median(x: &mut [f64]) -> Option<f64> {
    if x.is_empty() {
        return None;
    }
    x.sort_unstable_by(f64::total_cmp);
    let h = x.len() / 2;
    Some(if x.len() % 2 == 1 {
        x[h]
    } else {
        0.5 * (x[h - 1] + x[h])
    })
}

/// Sample standard deviation (divisor n - 1); `None` for fewer than two values.
pub fn std_dev(x: &[f64]) -> Option<f64> {
    if x.len() < 2 {
        return None;
    }
    let m = mean(x)?;
    let ss: f64 = x.iter().map(|v| (v - m) * (v - m)).sum();
    Some((ss / (x.len() - 1) as f64).sqrt())
}

/// Mean, sample standard deviation and standard error of the mean.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Moments {
    pub count: usize,
    pub mean: f64,
    /// Sample standard deviation (n - 1); `None` for a single value.
    pub std: Option<f64>,
    /// std / sqrt(n).
    pub sem: Option<f64>,
}

impl Moments {
    pub fn of(x: &[f64]) -> Option<Moments> {
        let mean = mean(x)?;
        let std = std_dev(x);
        Some(Moments {
            count: x.len(),
            mean,
            std,
            sem: std.map(|s| s / (x.len() as f64).sqrt()),
        })
    }
}

/// A straight line y = intercept + slope x fitted by ordinary least squares.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LineFit {
    pub intercept: f64,
    pub slope: f64,
    /// Standard errors from the covariance matrix s^2 (X^T X)^-1 with the residual
    /// variance s^2 = RSS / (n - 2); `None` when n = 2 (no degrees of freedom left).
    pub intercept_stderr: Option<f64>,
    pub slope_stderr: Option<f64>,
    /// Covariance of (intercept, slope), same source.
    pub covariance: Option<f64>,
    pub points: usize,
    /// Root-mean-square residual.
    pub rms_residual: f64,
}

/// Ordinary least squares of y on x. `None` for fewer than two points or when x has a
/// single distinct value.
pub fn fit_line(x: &[f64], y: &[f64]) -> Option<LineFit> {
    let n = x.len();
    if n < 2 || y.len() != n {
        return None;
    }
    let (mx, my) = (mean(x)?, mean(y)?);
    let sxx: f64 = x.iter().map(|v| (v - mx) * (v - mx)).sum();
    if sxx <= 1e-300 * n as f64 || sxx == 0.0 {
        return None;
    }
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let rss: f64 = x
        .iter()
        .zip(y)
        .map(|(a, b)| (b - intercept - slope * a).powi(2))
        .sum();
    let (se_i, se_s, cov) = if n > 2 {
        let s2 = rss / (n - 2) as f64;
        (
            Some((s2 * (1.0 / n as f64 + mx * mx / sxx)).sqrt()),
            Some((s2 / sxx).sqrt()),
            Some(-mx * s2 / sxx),
        )
    } else {
        (None, None, None)
    };
    Some(LineFit {
        intercept,
        slope,
        intercept_stderr: se_i,
        slope_stderr: se_s,
        covariance: cov,
        points: n,
        rms_residual: (rss / n as f64).sqrt(),
    })
}

/// y = r x through the origin by least squares: r = sum(x y) / sum(x^2), standard error
/// sqrt(RSS / (n - 1) / sum(x^2)) (`None` for one point).
pub fn fit_proportional(x: &[f64], y: &[f64]) -> Option<(f64, Option<f64>)> {
    let n = x.len();
    if n == 0 || y.len() != n {
        return None;
    }
    let sxx: f64 = x.iter().map(|v| v * v).sum();
    if sxx == 0.0 {
        return None;
    }
    let r = x.iter().zip(y).map(|(a, b)| a * b).sum::<f64>() / sxx;
    let rss: f64 = x.iter().zip(y).map(|(a, b)| (b - r * a).powi(2)).sum();
    let se = (n > 1).then(|| (rss / (n - 1) as f64 / sxx).sqrt());
    Some((r, se))
}

/// y = c1 x1 + c2 x2 by weighted least squares (weights w, often 1 / se^2): the normal
/// equations solved for (c1, c2). `None` when x1 and x2 do not determine them.
pub fn fit_two_regressors(x1: &[f64], x2: &[f64], y: &[f64], w: &[f64]) -> Option<[f64; 2]> {
    let n = y.len();
    if n < 2 || x1.len() != n || x2.len() != n || w.len() != n {
        return None;
    }
    let sum = |f: &dyn Fn(usize) -> f64| (0..n).map(f).sum::<f64>();
    let a11 = sum(&|i| w[i] * x1[i] * x1[i]);
    let a12 = sum(&|i| w[i] * x1[i] * x2[i]);
    let a22 = sum(&|i| w[i] * x2[i] * x2[i]);
    let b1 = sum(&|i| w[i] * x1[i] * y[i]);
    let b2 = sum(&|i| w[i] * x2[i] * y[i]);
    let det = a11 * a22 - a12 * a12;
    // Relative to the diagonal: x1 and x2 proportional leave det at rounding.
    if det.is_nan() || det.abs() <= 1e-12 * a11 * a22 {
        return None;
    }
    Some([(a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det])
}

/// chi^2 per degree of freedom of `residuals` with their standard errors, for a fit of
/// `params` parameters; `None` without a degree of freedom or with an error of zero.
pub fn chi2_per_dof(residuals: &[f64], stderrs: &[f64], params: usize) -> Option<f64> {
    let dof = residuals.len().checked_sub(params).filter(|d| *d > 0)?;
    if stderrs.iter().any(|s| s.is_nan() || *s <= 0.0) {
        return None;
    }
    let chi2: f64 = residuals
        .iter()
        .zip(stderrs)
        .map(|(r, s)| (r / s) * (r / s))
        .sum();
    Some(chi2 / dof as f64)
}

/// A normal distribution fitted by maximum likelihood.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct GaussianFit {
    pub mean: f64,
    /// Maximum-likelihood sigma (divisor n).
    pub sigma: f64,
    /// sigma / sqrt(n) (inverse Fisher information).
    pub mean_stderr: f64,
    /// sigma / sqrt(2 n) (inverse Fisher information).
    pub sigma_stderr: f64,
    pub samples: usize,
    /// Kolmogorov-Smirnov distance between the sample and the fitted law.
    pub ks_distance: f64,
}

impl GaussianFit {
    pub fn pdf(&self, x: f64) -> f64 {
        normal_pdf((x - self.mean) / self.sigma) / self.sigma
    }
}

fn normal_pdf(z: f64) -> f64 {
    (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

/// Standard normal CDF, through the complementary error function below.
pub fn normal_cdf(z: f64) -> f64 {
    0.5 * erfc(-z / std::f64::consts::SQRT_2)
}

/// Complementary error function: the Chebyshev expansion of Numerical Recipes (3rd ed.,
/// Sect. 6.2.2), accurate far beyond what a KS distance needs.
fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 2.0 / (2.0 + z);
    let ty = 4.0 * t - 2.0;
    #[allow(clippy::excessive_precision)] // the published coefficients, as printed
    const COF: [f64; 28] = [
        -1.3026537197817094,
        6.419_697_923_564_902e-1,
        1.9476473204185836e-2,
        -9.561514786808631e-3,
        -9.46595344482036e-4,
        3.66839497852761e-4,
        4.2523324806907e-5,
        -2.0278578112534e-5,
        -1.624290004647e-6,
        1.303655835580e-6,
        1.5626441722e-8,
        -8.5238095915e-8,
        6.529054439e-9,
        5.059343495e-9,
        -9.91364156e-10,
        -2.27365122e-10,
        9.6467911e-11,
        2.394038e-12,
        -6.886027e-12,
        8.94487e-13,
        3.13092e-13,
        -1.12708e-13,
        3.81e-16,
        7.106e-15,
        -1.523e-15,
        -9.4e-17,
        1.21e-16,
        -2.8e-17,
    ];
    let (mut d, mut dd) = (0.0f64, 0.0f64);
    for &c in COF.iter().skip(1).rev() {
        let tmp = d;
        d = ty * d - dd + c;
        dd = tmp;
    }
    let v = t * (-z * z + 0.5 * (COF[0] + ty * d) - dd).exp();
    if x >= 0.0 {
        v
    } else {
        2.0 - v
    }
}

/// The 5 % critical value of the KS distance between a sample of `n` and the normal law
/// fitted to it, 0.886 / sqrt(n) (Lilliefors 1967, J. Am. Stat. Assoc. 62, 399, Table 1,
/// n > 30). A law fitted to the sample sits closer to it than one fixed in advance, so
/// the plain KS value 1.36 / sqrt(n) would pass too much. It holds for a log-normal fit
/// too: the KS distance is the same on the logarithms.
pub fn lilliefors_critical_5pc(n: usize) -> f64 {
    0.886 / (n as f64).sqrt()
}

/// Fewest samples for [`lilliefors_critical_5pc`].
pub const LILLIEFORS_MIN_SAMPLES: usize = 30;

/// KS distance between sorted samples and a CDF.
fn ks_distance(sorted: &[f64], cdf: impl Fn(f64) -> f64) -> f64 {
    let n = sorted.len() as f64;
    sorted
        .iter()
        .enumerate()
        .map(|(i, &x)| {
            let f = cdf(x);
            (f - i as f64 / n).abs().max(((i + 1) as f64 / n - f).abs())
        })
        .fold(0.0, f64::max)
}

fn sorted(x: &[f64]) -> Vec<f64> {
    let mut s: Vec<f64> = x.iter().copied().filter(|v| v.is_finite()).collect();
    s.sort_by(f64::total_cmp);
    s
}

/// Gaussian maximum-likelihood fit; `None` for fewer than two samples or zero spread.
pub fn fit_gaussian(x: &[f64]) -> Option<GaussianFit> {
    let n = x.len();
    if n < 2 {
        return None;
    }
    let m = mean(x)?;
    let sigma = (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n as f64).sqrt();
    if sigma <= 0.0 || !sigma.is_finite() {
        return None;
    }
    let s = sorted(x);
    Some(GaussianFit {
        mean: m,
        sigma,
        mean_stderr: sigma / (n as f64).sqrt(),
        sigma_stderr: sigma / (2.0 * n as f64).sqrt(),
        samples: n,
        ks_distance: ks_distance(&s, |v| normal_cdf((v - m) / sigma)),
    })
}

/// A log-normal distribution (ln x normal with mean `mu` and deviation `sigma`) fitted by
/// maximum likelihood.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LogNormalFit {
    pub mu: f64,
    pub sigma: f64,
    pub mu_stderr: f64,
    pub sigma_stderr: f64,
    pub samples: usize,
    /// Samples left out because they were not positive.
    pub non_positive: usize,
    pub ks_distance: f64,
}

impl LogNormalFit {
    pub fn pdf(&self, x: f64) -> f64 {
        if x <= 0.0 {
            return 0.0;
        }
        normal_pdf((x.ln() - self.mu) / self.sigma) / (self.sigma * x)
    }
    /// Mean of the fitted law, exp(mu + sigma^2 / 2).
    pub fn mean(&self) -> f64 {
        (self.mu + 0.5 * self.sigma * self.sigma).exp()
    }
    /// Mode of the fitted law, exp(mu - sigma^2).
    pub fn mode(&self) -> f64 {
        (self.mu - self.sigma * self.sigma).exp()
    }
}

/// Log-normal maximum-likelihood fit of the positive samples of `x`.
pub fn fit_lognormal(x: &[f64]) -> Option<LogNormalFit> {
    let logs: Vec<f64> = x.iter().filter(|v| **v > 0.0).map(|v| v.ln()).collect();
    let g = fit_gaussian(&logs)?;
    let s = sorted(&logs);
    Some(LogNormalFit {
        mu: g.mean,
        sigma: g.sigma,
        mu_stderr: g.mean_stderr,
        sigma_stderr: g.sigma_stderr,
        samples: g.samples,
        non_positive: x.len() - logs.len(),
        ks_distance: ks_distance(&s, |v| normal_cdf((v - g.mean) / g.sigma)),
    })
}

/// A power-law tail p(x) ~ x^-alpha for x >= x_min (Clauset, Shalizi and Newman 2009).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PowerLawFit {
    /// Exponent: maximum-likelihood alpha = 1 + n / sum ln(x / x_min).
    pub alpha: f64,
    /// (alpha - 1) / sqrt(n_tail) (asymptotic maximum-likelihood error at the chosen
    /// x_min; it does not include the uncertainty of x_min).
    pub alpha_stderr: f64,
    /// The x_min that minimises the KS distance between the tail and the fitted law.
    pub x_min: f64,
    pub tail_samples: usize,
    pub samples: usize,
    pub ks_distance: f64,
}

impl PowerLawFit {
    /// Density of the whole sample implied by the tail fit, for x >= x_min:
    /// (n_tail / n) (alpha - 1) / x_min (x / x_min)^-alpha.
    pub fn pdf(&self, x: f64) -> f64 {
        if x < self.x_min {
            return 0.0;
        }
        let frac = self.tail_samples as f64 / self.samples as f64;
        frac * (self.alpha - 1.0) / self.x_min * (x / self.x_min).powf(-self.alpha)
    }
}

/// Fits the power-law tail of the positive samples of `x`, trying every sample value as
/// x_min that leaves at least `min_tail` samples in the tail; `None` when fewer than
/// `min_tail` positive samples exist.
pub fn fit_power_law_tail(x: &[f64], min_tail: usize) -> Option<PowerLawFit> {
    let s: Vec<f64> = sorted(x).into_iter().filter(|v| *v > 0.0).collect();
    let n = s.len();
    let min_tail = min_tail.max(2);
    if n < min_tail {
        return None;
    }
    // Suffix sums of ln x for O(n) alphas; the KS distance costs O(n_tail) each.
    let logs: Vec<f64> = s.iter().map(|v| v.ln()).collect();
    let mut suffix = vec![0.0; n + 1];
    for i in (0..n).rev() {
        suffix[i] = suffix[i + 1] + logs[i];
    }
    let mut best: Option<PowerLawFit> = None;
    let mut i = 0;
    while i + min_tail <= n {
        // Skip ties so x_min is a distinct value.
        if i > 0 && s[i] == s[i - 1] {
            i += 1;
            continue;
        }
        let xmin = s[i];
        let nt = n - i;
        let sum_ln = suffix[i] - nt as f64 * xmin.ln();
        if sum_ln <= 0.0 {
            break;
        }
        let alpha = 1.0 + nt as f64 / sum_ln;
        let tail = &s[i..];
        let d = ks_distance(tail, |v| 1.0 - (v / xmin).powf(1.0 - alpha));
        if best.is_none_or(|b| d < b.ks_distance) {
            best = Some(PowerLawFit {
                alpha,
                alpha_stderr: (alpha - 1.0) / (nt as f64).sqrt(),
                x_min: xmin,
                tail_samples: nt,
                samples: n,
                ks_distance: d,
            });
        }
        i += 1;
    }
    best
}

/// A histogram with equal bins, normalised to a probability density.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Histogram {
    pub edges: Vec<f64>,
    pub counts: Vec<usize>,
    /// counts / (total * bin width); samples outside the edges count in `total` too.
    pub density: Vec<f64>,
    pub total: usize,
}

impl Histogram {
    pub fn new(x: &[f64], lo: f64, hi: f64, bins: usize) -> Histogram {
        let bins = bins.max(1);
        let w = (hi - lo) / bins as f64;
        let mut counts = vec![0usize; bins];
        for &v in x {
            if v >= lo && v <= hi {
                let k = (((v - lo) / w) as usize).min(bins - 1);
                counts[k] += 1;
            }
        }
        let total = x.len();
        let density = counts
            .iter()
            .map(|&c| {
                if total > 0 {
                    c as f64 / (total as f64 * w)
                } else {
                    0.0
                }
            })
            .collect();
        Histogram {
            edges: (0..=bins).map(|i| lo + w * i as f64).collect(),
            counts,
            density,
            total,
        }
    }

    /// Bins with logarithmic widths between lo > 0 and hi (for log-log plots of tails).
    pub fn log_bins(x: &[f64], lo: f64, hi: f64, bins: usize) -> Histogram {
        let bins = bins.max(1);
        let (a, b) = (lo.ln(), hi.ln());
        let edges: Vec<f64> = (0..=bins)
            .map(|i| (a + (b - a) * i as f64 / bins as f64).exp())
            .collect();
        let mut counts = vec![0usize; bins];
        for &v in x {
            if v >= lo && v <= hi {
                let k = (((v.ln() - a) / (b - a) * bins as f64) as usize).min(bins - 1);
                counts[k] += 1;
            }
        }
        let total = x.len();
        let density = counts
            .iter()
            .enumerate()
            .map(|(k, &c)| {
                let w = edges[k + 1] - edges[k];
                if total > 0 {
                    c as f64 / (total as f64 * w)
                } else {
                    0.0
                }
            })
            .collect();
        Histogram {
            edges,
            counts,
            density,
            total,
        }
    }

    pub fn centres(&self) -> Vec<f64> {
        self.edges.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect()
    }

    /// Centre of the fullest bin, the first of equals (`None` when empty).
    pub fn peak(&self) -> Option<f64> {
        let mut best: Option<(usize, usize)> = None;
        for (k, &c) in self.counts.iter().enumerate() {
            if c > 0 && best.is_none_or(|(_, b)| c > b) {
                best = Some((k, c));
            }
        }
        best.map(|(k, _)| 0.5 * (self.edges[k] + self.edges[k + 1]))
    }
}

/// A seeded bootstrap: `replicates` resamplings with replacement of each group of
/// indices, handed to `stat`; returns the standard deviation of the statistic over the
/// replicates where it was defined, and how many were.
pub fn bootstrap_stderr<F>(
    group_sizes: &[usize],
    replicates: usize,
    seed: u64,
    mut stat: F,
) -> (Option<f64>, usize)
where
    F: FnMut(&[Vec<usize>]) -> Option<f64>,
{
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut values = Vec::with_capacity(replicates);
    let mut picks: Vec<Vec<usize>> = group_sizes.iter().map(|&n| vec![0; n]).collect();
    for _ in 0..replicates {
        for (p, &n) in picks.iter_mut().zip(group_sizes) {
            for slot in p.iter_mut() {
                *slot = rng.gen_range(0..n);
            }
        }
        if let Some(v) = stat(&picks) {
            if v.is_finite() {
                values.push(v);
            }
        }
    }
    (std_dev(&values), values.len())
}

/// Several statistics from the same bootstrap replicates (so their errors are computed on
/// the same resamplings); returns each statistic's standard deviation over the replicates
/// where it was finite, and how many those were. A statistic undefined in every
/// replicate (a law that needs two speeds, say) takes no other statistic's errors with it.
pub fn bootstrap_stderrs<F>(
    group_sizes: &[usize],
    replicates: usize,
    seed: u64,
    outputs: usize,
    mut stat: F,
) -> (Vec<Option<f64>>, Vec<usize>)
where
    F: FnMut(&[Vec<usize>]) -> Option<Vec<f64>>,
{
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); outputs];
    let mut picks: Vec<Vec<usize>> = group_sizes.iter().map(|&n| vec![0; n]).collect();
    for _ in 0..replicates {
        for (p, &n) in picks.iter_mut().zip(group_sizes) {
            for slot in p.iter_mut() {
                *slot = rng.gen_range(0..n);
            }
        }
        if let Some(v) = stat(&picks) {
            debug_assert_eq!(v.len(), outputs, "a replicate gives every output");
            for (acc, x) in values.iter_mut().zip(v) {
                if x.is_finite() {
                    acc.push(x);
                }
            }
        }
    }
    (
        values.iter().map(|v| std_dev(v)).collect(),
        values.iter().map(Vec::len).collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_distr_free::*;

    /// Small samplers so the tests need no distribution crate.
    mod rand_distr_free {
        use rand::Rng;
        /// Box-Muller standard normal.
        pub fn normal(rng: &mut impl Rng) -> f64 {
            let u1: f64 = rng.gen_range(f64::MIN_POSITIVE..1.0);
            let u2: f64 = rng.gen();
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        }
        /// Pareto with density (alpha - 1)/x_min (x/x_min)^-alpha by inversion.
        pub fn pareto(rng: &mut impl Rng, alpha: f64, xmin: f64) -> f64 {
            let u: f64 = rng.gen_range(f64::MIN_POSITIVE..1.0);
            xmin * u.powf(-1.0 / (alpha - 1.0))
        }
    }

    #[test]
    fn line_fit_recovers_known_line_within_its_errors() {
        // e_R = A - B sin(theta) with noise 0.05 on 400 impacts at four angles (the
        // paper's RP values). Four standard errors: a 6e-5 chance of a false failure.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (a, b) = (0.86, 0.60);
        let mut x = Vec::new();
        let mut y = Vec::new();
        for &th in &[10.0f64, 40.0, 60.0, 90.0] {
            for _ in 0..100 {
                let s = th.to_radians().sin();
                x.push(s);
                y.push(a - b * s + 0.05 * normal(&mut rng));
            }
        }
        let f = fit_line(&x, &y).unwrap();
        assert!((f.intercept - a).abs() < 4.0 * f.intercept_stderr.unwrap());
        assert!((-f.slope - b).abs() < 4.0 * f.slope_stderr.unwrap());
        // The error itself must be right: sigma / sqrt(sxx) ~ 0.05 / sqrt(400 * var(sin)).
        let se = f.slope_stderr.unwrap();
        assert!(se > 0.003 && se < 0.01, "slope stderr {se}");
        // Exact data: exact fit (rounding only).
        let y2: Vec<f64> = x.iter().map(|s| a - b * s).collect();
        let f2 = fit_line(&x, &y2).unwrap();
        assert!((f2.intercept - a).abs() < 1e-12 && (f2.slope + b).abs() < 1e-12);
        assert!(fit_line(&[1.0, 1.0], &[2.0, 3.0]).is_none());
    }

    /// The Lilliefors value rejects about 5 % of true Gaussian samples against their own
    /// fit, and nearly every heavy-tailed one.
    #[test]
    fn lilliefors_value_rejects_five_per_cent_of_gaussian_samples() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (trials, n) = (400, 200);
        let mut gauss_pass = 0;
        let mut pareto_pass = 0;
        for _ in 0..trials {
            let g: Vec<f64> = (0..n).map(|_| normal(&mut rng)).collect();
            let p: Vec<f64> = (0..n).map(|_| pareto(&mut rng, 3.0, 1.0)).collect();
            let crit = lilliefors_critical_5pc(n);
            gauss_pass += usize::from(fit_gaussian(&g).unwrap().ks_distance <= crit);
            pareto_pass += usize::from(fit_gaussian(&p).unwrap().ks_distance <= crit);
        }
        // 95 % of 400 passes is 380 with a binomial deviation of 4.4: 366..394 is three
        // deviations either way. The plain KS value 1.36 / sqrt(n) would pass ~400.
        assert!(
            (366..=394).contains(&gauss_pass),
            "{gauss_pass} of {trials}"
        );
        assert!(pareto_pass <= 4, "{pareto_pass} of {trials}");
    }

    #[test]
    fn proportional_fit_recovers_slope() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let x: Vec<f64> = (1..=50).map(|i| i as f64).collect();
        let y: Vec<f64> = x
            .iter()
            .map(|v| 0.12 * v + 0.1 * normal(&mut rng))
            .collect();
        let (r, se) = fit_proportional(&x, &y).unwrap();
        let se = se.unwrap();
        // Four standard errors: a 6e-5 chance of a false failure.
        assert!((r - 0.12).abs() < 4.0 * se, "r {r} se {se}");
        // The error itself: sigma / sqrt(sum x^2) = 0.1 / sqrt(42925) = 4.8e-4.
        assert!(se > 3e-4 && se < 1e-3, "se {se}");
    }

    #[test]
    fn gaussian_and_lognormal_fits_recover_parameters() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let g: Vec<f64> = (0..20000).map(|_| 0.3 + 1.2 * normal(&mut rng)).collect();
        let f = fit_gaussian(&g).unwrap();
        // Four standard errors each: a 6e-5 chance of a false failure.
        assert!((f.mean - 0.3).abs() < 4.0 * f.mean_stderr);
        assert!((f.sigma - 1.2).abs() < 4.0 * f.sigma_stderr);
        // KS distance of a correct model at n = 20000: ~ 1/sqrt(n) scale, well below 0.02.
        assert!(f.ks_distance < 0.02, "ks {}", f.ks_distance);
        let l: Vec<f64> = (0..20000)
            .map(|_| (0.5 + 0.4 * normal(&mut rng)).exp())
            .collect();
        let f = fit_lognormal(&l).unwrap();
        assert!((f.mu - 0.5).abs() < 4.0 * f.mu_stderr);
        assert!((f.sigma - 0.4).abs() < 4.0 * f.sigma_stderr);
        assert!(f.ks_distance < 0.02);
        // A Gaussian far from zero is nearly log-normal (the fitted log-normal's skewness
        // is about 3 sigma = 0.35), yet at n = 20000 the right model still fits closer.
        let shifted: Vec<f64> = g.iter().map(|v| v + 10.0).collect();
        let (right, wrong) = (
            fit_gaussian(&shifted).unwrap(),
            fit_lognormal(&shifted).unwrap(),
        );
        assert!(
            right.ks_distance < wrong.ks_distance,
            "gaussian {} against log-normal {}",
            right.ks_distance,
            wrong.ks_distance
        );
        let skewed: Vec<f64> = (0..5000).map(|_| normal(&mut rng).abs()).collect();
        assert!(fit_gaussian(&skewed).unwrap().ks_distance > 0.05);
    }

    #[test]
    fn power_law_tail_is_found_under_a_lognormal_body() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        // Body: log-normal around 0.5; tail: Pareto alpha = 3.5 from x_min = 2.
        let mut x: Vec<f64> = (0..4000)
            .map(|_| (0.5f64.ln() + 0.3 * normal(&mut rng)).exp())
            .collect();
        x.extend((0..1500).map(|_| pareto(&mut rng, 3.5, 2.0)));
        let f = fit_power_law_tail(&x, 50).unwrap();
        assert!(
            (f.alpha - 3.5).abs() < 4.0 * f.alpha_stderr,
            "alpha {} +- {} x_min {}",
            f.alpha,
            f.alpha_stderr,
            f.x_min
        );
        // x_min lands near the true 2 (the log-normal body has no mass above ~1.5).
        assert!(f.x_min > 1.3 && f.x_min < 3.0, "x_min {}", f.x_min);
        assert!(fit_power_law_tail(&x[..10], 50).is_none());
    }

    #[test]
    fn erfc_matches_known_values() {
        // erfc(0) = 1, erfc(1) = 0.157299207050285, erfc(-1) = 1.842700792949715.
        // The Chebyshev fit is good to 1.2e-7 relative.
        assert!((erfc(0.0) - 1.0).abs() < 1e-7);
        assert!((erfc(1.0) - 0.157299207050285).abs() < 1e-7 * 0.16);
        assert!((erfc(-1.0) - 1.842700792949715).abs() < 1e-6);
        assert!((normal_cdf(1.959963984540054) - 0.975).abs() < 1e-7);
    }

    #[test]
    fn histogram_density_integrates_to_one() {
        let x = [0.1, 0.2, 0.2, 0.25, 0.9, 0.95];
        let h = Histogram::new(&x, 0.0, 1.0, 10);
        let area: f64 = h.density.iter().map(|d| d * 0.1).sum();
        assert!((area - 1.0).abs() < 1e-12);
        assert_eq!(h.peak(), Some(0.25));
        let hl = Histogram::log_bins(&x, 0.05, 1.0, 5);
        let area: f64 = hl
            .density
            .iter()
            .zip(hl.edges.windows(2))
            .map(|(d, w)| d * (w[1] - w[0]))
            .sum();
        assert!((area - 1.0).abs() < 1e-12);
    }

    #[test]
    fn bootstrap_error_of_a_mean_matches_sem() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let x: Vec<f64> = (0..400).map(|_| normal(&mut rng)).collect();
        let (se, used) = bootstrap_stderr(&[x.len()], 2000, 11, |p| {
            mean(&p[0].iter().map(|&i| x[i]).collect::<Vec<_>>())
        });
        let sem = std_dev(&x).unwrap() / 20.0;
        // The bootstrap SE of a mean converges to the SEM; with 2000 replicates its own
        // relative error is ~1/sqrt(2 * 2000) = 1.6 %, so 10 % is a safe bound.
        assert_eq!(used, 2000);
        assert!((se.unwrap() / sem - 1.0).abs() < 0.1);
    }

    #[test]
    fn an_output_undefined_in_every_replicate_leaves_the_others_their_errors() {
        // Output 0 is never defined (NaN); output 1 is the mean of one group of 50.
        let data: Vec<f64> = (0..50).map(|i| (i % 7) as f64).collect();
        let (errs, used) = bootstrap_stderrs(&[50], 400, 3, 2, |picks| {
            let mean = picks[0].iter().map(|&k| data[k]).sum::<f64>() / 50.0;
            Some(vec![f64::NAN, mean])
        });
        assert_eq!(errs[0], None);
        assert_eq!(used, vec![0, 400]);
        // The bootstrap SE of a mean is near the SEM, s / sqrt(n); with 400 replicates
        // its own relative error is about 1 / sqrt(2 * 400) = 3.5 %: 20 % is 5 of those.
        let sem = std_dev(&data).unwrap() / 50f64.sqrt();
        assert!(
            (errs[1].unwrap() / sem - 1.0).abs() < 0.2,
            "{errs:?} against {sem}"
        );
    }
}
