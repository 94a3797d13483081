//! The distribution forms the paper states, tested rather than fitted.
//!
//! - G1's V_z "power-law tail" (paper, Sect. 3.4, Fig. 9): the tail above x_min, chosen
//!   by minimising the KS distance, with the maximum-likelihood exponent
//!   ([`stats::fit_power_law_tail`]), is compared with a log-normal and an exponential
//!   law fitted by maximum likelihood to the same tail (each truncated at x_min) by
//!   Vuong's normalised log-likelihood ratio with its two-sided p-value, as Clauset,
//!   Shalizi and Newman (2009, SIAM Review 51, 661, Sect. 5.1) do. A p-value of 0.1 or
//!   more (their threshold) means the data do not tell the two laws apart.
//! - The Gaussian V_x, V_y and log-normal V_z forms (paper, Sect. 3.4, Fig. 8), which the
//!   paper judged by eye: the KS distance between each ensemble's sample and the law
//!   fitted to it, beside the smallest distance a test of that sample size resolves
//!   (Kolmogorov's 5 % critical value, 1.358 / sqrt(n); with the parameters fitted to
//!   the same sample the 5 % value is smaller still, Lilliefors' 0.886 / sqrt(n)).

use std::fmt::Write as _;

use serde::Serialize;

use crate::analyse::observables::{Ensemble, Observables, POWER_LAW_MIN_TAIL};
use crate::analyse::stats::{self, normal_cdf, PowerLawFit};

/// Clauset, Shalizi and Newman's threshold: a ratio whose two-sided p-value is below
/// this picks a law; otherwise the two are not distinguishable.
pub const P_DECIDES: f64 = 0.1;

/// Kolmogorov's asymptotic 5 % point: P(sqrt(n) D > 1.3581) = 0.05 for a law fixed in
/// advance.
pub const KOLMOGOROV_5PC: f64 = 1.3581;

/// The 5 % critical KS distance for a sample of `n` against a law fixed in advance.
pub fn ks_critical_5pc(n: usize) -> f64 {
    KOLMOGOROV_5PC / (n as f64).sqrt()
}

/// P(sqrt(n) D > x) in the large-n limit (Kolmogorov's series).
pub fn kolmogorov_survival(x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let s: f64 = (1..=100)
        .map(|k| {
            let k = k as f64;
            let sign = if k as u64 % 2 == 1 { 1.0 } else { -1.0 };
            sign * (-2.0 * k * k * x * x).exp()
        })
        .sum();
    (2.0 * s).clamp(0.0, 1.0)
}

/// Which law a likelihood-ratio test picks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Favoured {
    PowerLaw,
    Alternative,
    NotDistinguishable,
}

/// Vuong's test of two laws on the same sample: R, the summed pointwise log-likelihood
/// ratio (power law minus the alternative), R / (s sqrt(n)) with s the ratios' standard
/// deviation, and its two-sided p-value erfc(|R| / (s sqrt(2 n))).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Vuong {
    pub log_likelihood_ratio: f64,
    pub normalised: f64,
    pub p_value: f64,
    pub favoured: Favoured,
}

/// Vuong's test from the pointwise log-likelihoods of the power law and the
/// alternative; `None` for fewer than two points.
pub fn vuong(ln_power_law: &[f64], ln_alternative: &[f64]) -> Option<Vuong> {
    let n = ln_power_law.len();
    if n < 2 || ln_alternative.len() != n {
        return None;
    }
    let l: Vec<f64> = ln_power_law
        .iter()
        .zip(ln_alternative)
        .map(|(a, b)| a - b)
        .collect();
    let r: f64 = l.iter().sum();
    let mean = r / n as f64;
    let s = (l.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
    let (normalised, p_value) = if s > 0.0 {
        let z = r / (s * (n as f64).sqrt());
        (z, 2.0 * normal_cdf(-z.abs()))
    } else {
        (0.0, 1.0)
    };
    let favoured = if p_value >= P_DECIDES {
        Favoured::NotDistinguishable
    } else if r > 0.0 {
        Favoured::PowerLaw
    } else {
        Favoured::Alternative
    };
    Some(Vuong {
        log_likelihood_ratio: r,
        normalised,
        p_value,
        favoured,
    })
}

/// ln of the power law's density (alpha - 1) / x_min (x / x_min)^-alpha.
fn ln_power_law(x: f64, alpha: f64, x_min: f64) -> f64 {
    ((alpha - 1.0) / x_min).ln() - alpha * (x / x_min).ln()
}

/// Where [`ln_normal_survival`] turns from the direct value to Mills' ratio.
const MILLS_FROM: f64 = 30.0;

/// ln P(Z > z) for a standard normal Z, accurate in the far tail, where 1 - Phi
/// underflows.
fn ln_normal_survival(z: f64) -> f64 {
    if z < MILLS_FROM {
        normal_cdf(-z).ln()
    } else {
        ln_mills_survival(z)
    }
}

/// ln P(Z > z) from Mills' ratio, phi(z) / z (1 - 1/z^2): its error is 3/z^4, below
/// 4e-6 from z = 30 on.
fn ln_mills_survival(z: f64) -> f64 {
    -0.5 * z * z - (z * (2.0 * std::f64::consts::PI).sqrt()).ln() + (1.0 - 1.0 / (z * z)).ln()
}

/// ln of the log-normal density (mu, sigma) truncated to x >= x_min.
fn ln_lognormal_tail(x: f64, mu: f64, sigma: f64, x_min: f64) -> f64 {
    let z = (x.ln() - mu) / sigma;
    -x.ln()
        - sigma.ln()
        - 0.5 * (2.0 * std::f64::consts::PI).ln()
        - 0.5 * z * z
        - ln_normal_survival((x_min.ln() - mu) / sigma)
}

/// A law fitted to the tail x >= x_min by maximum likelihood.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "law", rename_all = "snake_case")]
pub enum TailLaw {
    /// ln x normal (mu, sigma), truncated at x_min.
    LogNormal { mu: f64, sigma: f64 },
    /// lambda exp(-lambda (x - x_min)).
    Exponential { lambda: f64 },
}

impl TailLaw {
    fn ln_pdf(&self, x: f64, x_min: f64) -> f64 {
        match *self {
            TailLaw::LogNormal { mu, sigma } => ln_lognormal_tail(x, mu, sigma, x_min),
            TailLaw::Exponential { lambda } => lambda.ln() - lambda * (x - x_min),
        }
    }
}

/// The exponential's maximum-likelihood rate on the tail: 1 / mean(x - x_min).
fn fit_exponential_tail(tail: &[f64], x_min: f64) -> Option<TailLaw> {
    let excess = tail.iter().map(|x| x - x_min).sum::<f64>() / tail.len() as f64;
    (excess > 0.0).then(|| TailLaw::Exponential {
        lambda: 1.0 / excess,
    })
}

/// The truncated log-normal's maximum likelihood, by Nelder-Mead over (mu, ln sigma)
/// from the moments of ln x on the tail. The truncation has no closed form; mu may run
/// far below ln x_min, where the law mimics a power law (Clauset et al., Sect. 5.1).
fn fit_lognormal_tail(tail: &[f64], x_min: f64) -> Option<TailLaw> {
    let logs: Vec<f64> = tail.iter().map(|x| x.ln()).collect();
    let g = stats::fit_gaussian(&logs)?;
    let nll = |p: [f64; 2]| {
        let sigma = p[1].exp();
        let s: f64 = tail
            .iter()
            .map(|&x| ln_lognormal_tail(x, p[0], sigma, x_min))
            .sum();
        if s.is_finite() {
            -s
        } else {
            f64::INFINITY
        }
    };
    let best = nelder_mead(nll, [g.mean, g.sigma.ln()], [0.5, 0.3]);
    Some(TailLaw::LogNormal {
        mu: best[0],
        sigma: best[1].exp(),
    })
}

/// Minimises `f` over two parameters from `start` with initial steps `step` (Nelder and
/// Mead 1965, the standard reflection/expansion/contraction/shrink coefficients 1, 2,
/// 1/2, 1/2), to a relative spread of 1e-12 in f or 5,000 evaluations.
fn nelder_mead(f: impl Fn([f64; 2]) -> f64, start: [f64; 2], step: [f64; 2]) -> [f64; 2] {
    let mut pts = [
        start,
        [start[0] + step[0], start[1]],
        [start[0], start[1] + step[1]],
    ];
    let mut vals = pts.map(&f);
    let lerp =
        |a: [f64; 2], b: [f64; 2], t: f64| [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
    for _ in 0..5_000 {
        let mut idx = [0, 1, 2];
        idx.sort_by(|&i, &j| vals[i].total_cmp(&vals[j]));
        let [b, m, w] = idx;
        if (vals[w] - vals[b]).abs() <= 1e-12 * (1.0 + vals[b].abs()) {
            break;
        }
        let centroid = lerp(pts[b], pts[m], 0.5);
        let refl = lerp(centroid, pts[w], -1.0);
        let fr = f(refl);
        if fr < vals[b] {
            let exp = lerp(centroid, pts[w], -2.0);
            let fe = f(exp);
            (pts[w], vals[w]) = if fe < fr { (exp, fe) } else { (refl, fr) };
        } else if fr < vals[m] {
            (pts[w], vals[w]) = (refl, fr);
        } else {
            let con = lerp(centroid, pts[w], 0.5);
            let fc = f(con);
            if fc < vals[w] {
                (pts[w], vals[w]) = (con, fc);
            } else {
                for i in [m, w] {
                    pts[i] = lerp(pts[b], pts[i], 0.5);
                    vals[i] = f(pts[i]);
                }
            }
        }
    }
    let b = (0..3)
        .min_by(|&i, &j| vals[i].total_cmp(&vals[j]))
        .unwrap_or(0);
    pts[b]
}

/// The power law against one alternative on the power law's tail.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Against {
    pub alternative: TailLaw,
    pub test: Vuong,
}

/// The tests of one sample's power-law tail.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TailTest {
    pub power_law: PowerLawFit,
    pub vs_lognormal: Option<Against>,
    pub vs_exponential: Option<Against>,
}

/// The power law of the tail x >= `x_min` with exponent `alpha` against a log-normal
/// and an exponential fitted to that same tail.
pub fn compare_tail(tail: &[f64], alpha: f64, x_min: f64) -> [Option<Against>; 2] {
    let ln_pl: Vec<f64> = tail
        .iter()
        .map(|&x| ln_power_law(x, alpha, x_min))
        .collect();
    let against = |law: Option<TailLaw>| {
        let law = law?;
        let ln_alt: Vec<f64> = tail.iter().map(|&x| law.ln_pdf(x, x_min)).collect();
        Some(Against {
            alternative: law,
            test: vuong(&ln_pl, &ln_alt)?,
        })
    };
    [
        against(fit_lognormal_tail(tail, x_min)),
        against(fit_exponential_tail(tail, x_min)),
    ]
}

/// Clauset, Shalizi and Newman's procedure on the positive values of `x`: x_min by the
/// KS distance, the exponent by maximum likelihood, then the likelihood-ratio tests;
/// `None` when fewer than `min_tail` values are positive.
pub fn tail_test(x: &[f64], min_tail: usize) -> Option<TailTest> {
    let pl = stats::fit_power_law_tail(x, min_tail)?;
    let tail: Vec<f64> = x.iter().copied().filter(|v| *v >= pl.x_min).collect();
    let [vs_lognormal, vs_exponential] = compare_tail(&tail, pl.alpha, pl.x_min);
    Some(TailTest {
        power_law: pl,
        vs_lognormal,
        vs_exponential,
    })
}

/// One ensemble's G1 V_z tail test.
#[derive(Clone, Debug, Serialize)]
pub struct EnsembleTail {
    pub ensemble: String,
    pub g1_samples: usize,
    pub test: Option<TailTest>,
}

/// One form's KS distance against the 5 % critical values of its sample size.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FormTest {
    pub samples: usize,
    pub ks_distance: f64,
    pub critical_5pc: f64,
    pub lilliefors_5pc: f64,
}

impl FormTest {
    fn of(samples: usize, ks_distance: f64) -> FormTest {
        FormTest {
            samples,
            ks_distance,
            critical_5pc: ks_critical_5pc(samples),
            lilliefors_5pc: stats::lilliefors_critical_5pc(samples),
        }
    }
    /// Whether a 5 % test of this sample size resolves the departure from the form.
    pub fn resolved(&self) -> bool {
        self.ks_distance > self.critical_5pc
    }
}

/// One ensemble's forms: V_x and V_y Gaussian, V_z log-normal (all ejecta).
#[derive(Clone, Debug, Serialize)]
pub struct EnsembleForms {
    pub ensemble: String,
    pub vx_gaussian: Option<FormTest>,
    pub vy_gaussian: Option<FormTest>,
    pub vz_lognormal: Option<FormTest>,
}

/// Both tests for every ensemble, in the report's JSON.
#[derive(Clone, Debug, Serialize)]
pub struct Tests {
    pub p_decides: f64,
    pub g1_vz_tail: Vec<EnsembleTail>,
    pub forms: Vec<EnsembleForms>,
}

/// Component `k` of the ejecta's velocities over `vs`, of group `g` or all.
fn component(e: &Ensemble, k: usize, vs: f64, g: Option<u8>) -> Vec<f64> {
    e.velocities()
        .filter(|(_, gg)| g.is_none_or(|w| w == *gg))
        .map(|(v, _)| v[k] / vs)
        .collect()
}

/// The tests of every ensemble.
pub fn tests(ens: &[Ensemble], o: &Observables) -> Tests {
    let vs = o.scales.velocity_m_s;
    let g1_vz_tail = ens
        .iter()
        .map(|e| {
            let x = component(e, 2, vs, Some(1));
            EnsembleTail {
                ensemble: e.id(),
                g1_samples: x.len(),
                test: tail_test(&x, POWER_LAW_MIN_TAIL),
            }
        })
        .collect();
    let forms = ens
        .iter()
        .map(|e| {
            let gauss = |k| {
                stats::fit_gaussian(&component(e, k, vs, None))
                    .map(|g| FormTest::of(g.samples, g.ks_distance))
            };
            EnsembleForms {
                ensemble: e.id(),
                vx_gaussian: gauss(0),
                vy_gaussian: gauss(1),
                vz_lognormal: stats::fit_lognormal(&component(e, 2, vs, None))
                    .map(|l| FormTest::of(l.samples, l.ks_distance)),
            }
        })
        .collect();
    Tests {
        p_decides: P_DECIDES,
        g1_vz_tail,
        forms,
    }
}

/// A p-value with three decimals, or two significant digits below 0.001.
fn p_text(p: f64) -> String {
    if p < 1e-3 {
        format!("{p:.1e}")
    } else {
        format!("{p:.3}")
    }
}

fn verdict(a: &Option<Against>, name: &str) -> String {
    match a {
        None => "-".into(),
        Some(a) => {
            let t = a.test;
            let word = match t.favoured {
                Favoured::PowerLaw => "power law".to_string(),
                Favoured::Alternative => name.to_string(),
                Favoured::NotDistinguishable => "not distinguishable".to_string(),
            };
            format!("{:+.2}, p = {}: {word}", t.normalised, p_text(t.p_value))
        }
    }
}

fn count(rows: &[EnsembleTail], pick: impl Fn(&TailTest) -> Option<Favoured>) -> [usize; 3] {
    let mut c = [0; 3];
    for f in rows.iter().filter_map(|r| r.test.as_ref().and_then(&pick)) {
        c[match f {
            Favoured::PowerLaw => 0,
            Favoured::Alternative => 1,
            Favoured::NotDistinguishable => 2,
        }] += 1;
    }
    c
}

fn tail_section(s: &mut String, rows: &[EnsembleTail]) {
    let _ = writeln!(
        s,
        "\n## G1's V_z tail: power law, log-normal or exponential\n\n\
         The paper calls G1's V_z distribution a power-law tail (Sect. 3.4, Fig. 9). Each \
         ensemble's G1 V_z / sqrt(2 g H) tail is fitted as Clauset, Shalizi and Newman (2009, \
         SIAM Review 51, 661) do: x_min minimises the KS distance (at least {POWER_LAW_MIN_TAIL} \
         samples in the tail), alpha is the maximum-likelihood exponent; a log-normal and an \
         exponential law, truncated at x_min, are fitted to the same tail by maximum \
         likelihood, and Vuong's normalised log-likelihood ratio R / (s sqrt(n)) (positive: \
         the power law is the likelier) gives a two-sided p-value. Below p = {P_DECIDES} the \
         sign picks a law; at or above it the data do not tell the two apart.\n"
    );
    let _ = writeln!(
        s,
        "| ensemble | G1 | tail | x_min | alpha | vs log-normal: R/(s sqrt n), p | vs exponential: R/(s sqrt n), p |"
    );
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---|---|");
    for r in rows {
        match &r.test {
            None => {
                let _ = writeln!(
                    s,
                    "| {} | {} | - | - | - | too few samples | - |",
                    r.ensemble, r.g1_samples
                );
            }
            Some(t) => {
                let pl = t.power_law;
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {:.3} | {:.2} ± {:.2} | {} | {} |",
                    r.ensemble,
                    r.g1_samples,
                    pl.tail_samples,
                    pl.x_min,
                    pl.alpha,
                    pl.alpha_stderr,
                    verdict(&t.vs_lognormal, "log-normal"),
                    verdict(&t.vs_exponential, "exponential"),
                );
            }
        }
    }
    let ln = count(rows, |t| t.vs_lognormal.map(|a| a.test.favoured));
    let ex = count(rows, |t| t.vs_exponential.map(|a| a.test.favoured));
    let tested = rows.iter().filter(|r| r.test.is_some()).count();
    let both = rows
        .iter()
        .filter_map(|r| r.test.as_ref())
        .filter(|t| {
            [t.vs_lognormal, t.vs_exponential]
                .iter()
                .all(|a| a.is_some_and(|a| a.test.favoured == Favoured::PowerLaw))
        })
        .count();
    let _ = writeln!(
        s,
        "\nOf {tested} ensembles tested: against the log-normal, the power law is favoured in {}, \
         the log-normal in {}, neither in {}; against the exponential, the power law in {}, \
         the exponential in {}, neither in {}. The power law is the likelier law against \
         both alternatives in {both} of them.",
        ln[0], ln[1], ln[2], ex[0], ex[1], ex[2]
    );
}

fn form_cell(f: &Option<FormTest>) -> String {
    f.map_or("-".into(), |f| {
        format!(
            "{:.3} ({:.1}x){}",
            f.ks_distance,
            f.ks_distance / f.critical_5pc,
            if f.resolved() {
                " resolved"
            } else {
                " not resolved"
            }
        )
    })
}

fn forms_section(s: &mut String, rows: &[EnsembleForms]) {
    let _ = writeln!(
        s,
        "\n## The Gaussian and log-normal forms, against what a test resolves\n\n\
         The paper fits V_x and V_y with Gaussians and V_z with a log-normal (Sect. 3.4, \
         Fig. 8) and judges the fits by eye. Below: each ensemble's KS distance D between \
         its ejecta and the law fitted to them, with D over the 5 % critical value of that \
         sample size, 1.358 / sqrt(n) (in brackets). A ratio above 1 is a departure from the \
         form that a KS test of n samples resolves; a law whose parameters are fitted to the \
         same sample has the smaller 5 % value 0.886 / sqrt(n) (Lilliefors), so a ratio above \
         1 is resolved under both.\n"
    );
    let _ = writeln!(s, "| ensemble | n | 1.358 / sqrt(n) | D, V_x Gaussian | D, V_y Gaussian | D, V_z log-normal |");
    let _ = writeln!(s, "|---|---:|---:|---|---|---|");
    for r in rows {
        let n = r.vx_gaussian.map_or(0, |f| f.samples);
        let _ = writeln!(
            s,
            "| {} | {n} | {} | {} | {} | {} |",
            r.ensemble,
            if n > 0 {
                format!("{:.3}", ks_critical_5pc(n))
            } else {
                "-".into()
            },
            form_cell(&r.vx_gaussian),
            form_cell(&r.vy_gaussian),
            form_cell(&r.vz_lognormal),
        );
    }
    let all: Vec<&FormTest> = rows
        .iter()
        .flat_map(|r| [&r.vx_gaussian, &r.vy_gaussian, &r.vz_lognormal])
        .filter_map(Option::as_ref)
        .collect();
    let resolved = all.iter().filter(|f| f.resolved()).count();
    let _ = writeln!(
        s,
        "\n{resolved} of {} fitted forms depart from their samples by more than a 5 % KS test \
         of that size resolves. The paper judged the same forms by eye, on plots of the \
         densities (Fig. 8); D is the largest gap between the cumulative distributions, \
         which such a plot does not show.",
        all.len()
    );
}

/// The report's sections of both tests.
pub fn markdown(t: &Tests) -> String {
    let mut s = String::new();
    tail_section(&mut s, &t.g1_vz_tail);
    forms_section(&mut s, &t.forms);
    s
}

/// The report's sections on the ejecta's distributions: both tests, then the
/// horizontal directions ([`crate::analyse::azimuth`]).
pub fn report_sections(ens: &[Ensemble], o: &Observables) -> String {
    let mut s = markdown(&tests(ens, o));
    s.push_str(&crate::analyse::azimuth::markdown(
        &crate::analyse::azimuth::directions(ens, o),
    ));
    s
}

/// The same as the report's JSON: `{"tests": ..., "directions": ...}`.
pub fn report_json(ens: &[Ensemble], o: &Observables) -> serde_json::Value {
    serde_json::json!({
        "tests": tests(ens, o),
        "directions": crate::analyse::azimuth::directions(ens, o),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn normal(rng: &mut impl Rng) -> f64 {
        let u1: f64 = rng.gen_range(f64::MIN_POSITIVE..1.0);
        let u2: f64 = rng.gen();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    fn pareto(rng: &mut impl Rng, alpha: f64, x_min: f64) -> f64 {
        let u: f64 = rng.gen_range(f64::MIN_POSITIVE..1.0);
        x_min * u.powf(-1.0 / (alpha - 1.0))
    }

    #[test]
    fn kolmogorov_5pc_point_is_1_358() {
        // The series' value at its tabulated 5 % point (Smirnov 1948): 0.0500 to 4 digits.
        assert!((kolmogorov_survival(KOLMOGOROV_5PC) - 0.05).abs() < 1e-4);
        // And its 1 % point 1.6276.
        assert!((kolmogorov_survival(1.6276) - 0.01).abs() < 1e-4);
        assert!((ks_critical_5pc(10_000) - 0.013581).abs() < 1e-9);
    }

    #[test]
    fn the_critical_value_holds_for_samples_of_a_fixed_law() {
        // 400 samples of 100 uniforms: the share whose KS distance to U(0, 1) passes the
        // critical value is 5 % (binomial sd 1.1 %, the finite-n bias below 0.5 %): 4 sd.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let n = 100;
        let over = (0..400)
            .filter(|_| {
                let mut x: Vec<f64> = (0..n).map(|_| rng.gen::<f64>()).collect();
                x.sort_by(f64::total_cmp);
                let d = x
                    .iter()
                    .enumerate()
                    .map(|(i, &v)| (v - i as f64 / n as f64).max((i + 1) as f64 / n as f64 - v))
                    .fold(0.0, f64::max);
                d > ks_critical_5pc(n)
            })
            .count();
        let share = over as f64 / 400.0;
        assert!((share - 0.05).abs() < 0.045, "share {share}");
    }

    #[test]
    fn vuong_of_identical_laws_decides_nothing() {
        let v = vuong(&[-1.0, -2.0, -3.0], &[-1.0, -2.0, -3.0]).unwrap();
        assert_eq!(v.p_value, 1.0);
        assert_eq!(v.favoured, Favoured::NotDistinguishable);
        // A ratio of +1 everywhere but one point: R = 2.5, mean 0.625, s = 0.6495,
        // z = 0.625 * 2 / 0.6495 = 1.9245, p = 2 (1 - Phi(1.9245)) = 0.0543.
        let v = vuong(&[1.0, 1.0, 1.0, -0.5], &[0.0; 4]).unwrap();
        assert!((v.normalised - 1.9245).abs() < 1e-3, "{v:?}");
        assert!((v.p_value - 0.0543).abs() < 1e-3, "{v:?}");
        assert_eq!(v.favoured, Favoured::PowerLaw);
    }

    #[test]
    fn a_power_law_sample_is_told_from_an_exponential_and_not_taken_for_a_log_normal() {
        // 3,000 Pareto samples, alpha 2.5 above 1, below which a uniform bulk sits.
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut x: Vec<f64> = (0..3000).map(|_| pareto(&mut rng, 2.5, 1.0)).collect();
        x.extend((0..1000).map(|_| rng.gen_range(0.1..1.0)));
        let t = tail_test(&x, 10).unwrap();
        // alpha's error is (alpha - 1)/sqrt(3000) = 0.03; 4 errors.
        assert!((t.power_law.alpha - 2.5).abs() < 0.12, "{:?}", t.power_law);
        assert_eq!(t.vs_exponential.unwrap().test.favoured, Favoured::PowerLaw);
        // A truncated log-normal can mimic a power law (mu far below ln x_min), so the
        // honest answer may be "not distinguishable", never "log-normal".
        assert_ne!(t.vs_lognormal.unwrap().test.favoured, Favoured::Alternative);
    }

    #[test]
    fn a_log_normal_tail_is_told_from_a_power_law() {
        // 4,000 log-normal samples (mu 0, sigma 0.5), compared above x_min = 1 (the
        // median: a tail of about 2,000 that bends down on log-log axes).
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let x: Vec<f64> = (0..4000).map(|_| (0.5 * normal(&mut rng)).exp()).collect();
        let tail: Vec<f64> = x.iter().copied().filter(|v| *v >= 1.0).collect();
        let alpha = 1.0 + tail.len() as f64 / tail.iter().map(|v| v.ln()).sum::<f64>();
        let [ln, ex] = compare_tail(&tail, alpha, 1.0);
        let ln = ln.unwrap();
        assert_eq!(ln.test.favoured, Favoured::Alternative, "{ln:?}");
        // The truncated fit finds the parent law back. An untruncated fit of 2,000 has
        // errors 0.011 (mu) and 0.008 (sigma); cutting at the median correlates mu and
        // sigma and inflates both some threefold, so 0.2 and 0.12 are several errors.
        let TailLaw::LogNormal { mu, sigma } = ln.alternative else {
            panic!("not a log-normal");
        };
        assert!(
            mu.abs() < 0.2 && (sigma - 0.5).abs() < 0.12,
            "mu {mu}, sigma {sigma}"
        );
        // A tail this light is also no power law against the exponential.
        assert_eq!(ex.unwrap().test.favoured, Favoured::Alternative);
    }

    #[test]
    fn an_exponential_tail_is_told_from_a_power_law() {
        // 4,000 samples of 0.2 + Exp(1), compared above x_min = 0.5 (3,000 of them).
        let mut rng = ChaCha8Rng::seed_from_u64(13);
        let x: Vec<f64> = (0..4000)
            .map(|_| 0.2 - rng.gen_range(f64::MIN_POSITIVE..1.0f64).ln())
            .collect();
        let tail: Vec<f64> = x.iter().copied().filter(|v| *v >= 0.5).collect();
        let alpha = 1.0 + tail.len() as f64 / tail.iter().map(|v| (v / 0.5).ln()).sum::<f64>();
        let [_, ex] = compare_tail(&tail, alpha, 0.5);
        let ex = ex.unwrap();
        assert_eq!(ex.test.favoured, Favoured::Alternative, "{ex:?}");
        let TailLaw::Exponential { lambda } = ex.alternative else {
            panic!("not an exponential");
        };
        // The rate 1 from the tail's mean excess: error 1/sqrt(3000) = 0.018; 4 errors.
        assert!((lambda - 1.0).abs() < 0.075, "lambda {lambda}");
    }

    #[test]
    fn a_short_tail_chosen_by_the_ks_distance_may_decide_nothing() {
        // The whole procedure on the log-normal sample: x_min by the KS distance lands
        // far out (a tail of a few hundred), where a power law of high exponent and the
        // log-normal are alike. It must not pick the power law.
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let x: Vec<f64> = (0..4000).map(|_| (0.5 * normal(&mut rng)).exp()).collect();
        let t = tail_test(&x, 10).unwrap();
        assert!(t.power_law.tail_samples < 1000, "{:?}", t.power_law);
        assert_ne!(t.vs_lognormal.unwrap().test.favoured, Favoured::PowerLaw);
    }

    #[test]
    fn the_truncated_log_normal_is_normalised() {
        // Trapezoid integral of exp(ln pdf) over [x_min, 200] for a law truncated well
        // inside its bulk and one far out in its tail (z = 4): 1 within 1e-3.
        for (mu, sigma, x_min) in [(0.0, 0.5, 0.8), (0.0, 0.5, (2.0f64).exp())] {
            let n = 200_000;
            let (a, b) = (x_min, 200.0);
            let h = (b - a) / n as f64;
            let f = |x: f64| ln_lognormal_tail(x, mu, sigma, x_min).exp();
            let integral: f64 = (0..n)
                .map(|i| 0.5 * h * (f(a + i as f64 * h) + f(a + (i + 1) as f64 * h)))
                .sum();
            assert!((integral - 1.0).abs() < 1e-3, "integral {integral}");
        }
        // Mills' ratio agrees with the direct value at the switch (its error 3/z^4 is
        // 4e-6 there; the direct value's relative error is far smaller).
        let z = MILLS_FROM;
        assert!((ln_mills_survival(z) - normal_cdf(-z).ln()).abs() < 1e-5);
    }
}
