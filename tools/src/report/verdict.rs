//! The verdict on one claim: the paper's value against ours inside a band that adds,
//! in quadrature, our statistical error and the paper's (two standard errors each,
//! about 95 %: a value the paper read off its own ensembles is itself an estimate),
//! our systematic spread over the readings the paper leaves open, our measurement's
//! resolution (a histogram's bin) and the paper's own precision ("≈ 0.86": ±0.005).

use serde::Serialize;

use super::claims::ClaimKind;

/// The half-widths that make up the band, each in the observable's unit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Band {
    /// One standard error of our value.
    pub stderr: f64,
    /// One standard error of the paper's value, where it is an estimate from its
    /// ensembles: not stated by the paper, so estimated from ours (`paper_stderr`).
    pub paper_stderr: f64,
    /// The largest distance of another reading's value from ours.
    pub systematic: f64,
    /// Half the resolution of the measurement (a peak read off 5-degree bins: 2.5).
    pub resolution: f64,
    /// The paper's own precision.
    pub precision: f64,
}

impl Band {
    /// sqrt((2 stderr)^2 + (2 paper_stderr)^2 + systematic^2 + resolution^2 +
    /// precision^2).
    pub fn half_width(&self) -> f64 {
        let s = 2.0 * self.stderr;
        let p = 2.0 * self.paper_stderr;
        (s * s
            + p * p
            + self.systematic * self.systematic
            + self.resolution * self.resolution
            + self.precision * self.precision)
            .sqrt()
    }
}

/// What the comparison found.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "verdict", rename_all = "snake_case")]
pub enum Verdict {
    /// The paper's value (or bound, or sign) holds inside the band.
    Agrees,
    /// Off by `by` (ours - the paper's value or bound), `widths` half-widths of the band.
    Differs { by: f64, widths: f64 },
    /// A sign claim whose change is inside the band: neither borne out nor refuted.
    Undecided,
}

impl Verdict {
    pub fn text(&self) -> String {
        match self {
            Verdict::Agrees => "agrees".into(),
            Verdict::Differs { by, widths } => {
                format!("differs by {by:+.3} ({widths:.1} x the band)")
            }
            Verdict::Undecided => "undecided (inside the band)".into(),
        }
    }
    pub fn differs(&self) -> bool {
        matches!(self, Verdict::Differs { .. })
    }
}

/// The verdict on `ours` against a claim of `kind` with value (or bound) `paper`.
/// `None` for the kinds that take no comparison (statements, forms).
pub fn verdict(kind: ClaimKind, ours: f64, paper: Option<f64>, band: &Band) -> Option<Verdict> {
    let w = band.half_width();
    let differs = |by: f64| Verdict::Differs {
        by,
        widths: if w > 0.0 { by.abs() / w } else { f64::INFINITY },
    };
    Some(match kind {
        ClaimKind::Value => {
            let by = ours - paper?;
            if by.abs() <= w {
                Verdict::Agrees
            } else {
                differs(by)
            }
        }
        ClaimKind::AtLeast => {
            let by = ours - paper?;
            if by >= -w {
                Verdict::Agrees
            } else {
                differs(by)
            }
        }
        ClaimKind::AtMost => {
            let by = ours - paper?;
            if by <= w {
                Verdict::Agrees
            } else {
                differs(by)
            }
        }
        ClaimKind::Positive | ClaimKind::Negative => {
            let signed = if kind == ClaimKind::Positive {
                ours
            } else {
                -ours
            };
            if signed > w {
                Verdict::Agrees
            } else if signed < -w {
                differs(ours)
            } else {
                Verdict::Undecided
            }
        }
        ClaimKind::Statement | ClaimKind::Form => return None,
    })
}

/// The standard error of a value the paper estimated from its ensembles, from ours:
/// the same model, so the same spread per impact, over `paper_impacts` impacts per
/// ensemble against our `ours_impacts` (the paper's 100 against ours: equal on
/// `jobs/paper.toml`). Unknown ensemble sizes are taken as equal.
pub fn paper_stderr(ours_stderr: f64, ours_impacts: Option<u64>, paper_impacts: u64) -> f64 {
    let ratio = ours_impacts.map_or(1.0, |n| n as f64 / paper_impacts as f64);
    ours_stderr * ratio.sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn band(stderr: f64, systematic: f64, precision: f64) -> Band {
        Band {
            stderr,
            paper_stderr: 0.0,
            systematic,
            resolution: 0.0,
            precision,
        }
    }

    /// The band adds two standard errors, the systematic spread and the paper's
    /// precision in quadrature: 2 x 1.5, 4 and 0 make 5.
    #[test]
    fn the_band_adds_its_parts_in_quadrature() {
        assert!((band(1.5, 4.0, 0.0).half_width() - 5.0).abs() < 1e-12);
        assert!((band(0.0, 0.0, 0.5).half_width() - 0.5).abs() < 1e-12);
    }

    /// The paper's error widens the band as ours does: two equal errors make sqrt(2)
    /// times one; it scales as one over the root of the paper's ensemble size.
    #[test]
    fn the_papers_error_is_ours_scaled_to_its_ensembles() {
        let b = Band {
            paper_stderr: 1.5,
            ..band(1.5, 0.0, 0.0)
        };
        // Exact inputs: rounding only.
        assert!((b.half_width() - 3.0 * 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(paper_stderr(0.02, Some(100), 100), 0.02);
        assert_eq!(paper_stderr(0.02, Some(25), 100), 0.01);
        assert_eq!(paper_stderr(0.02, None, 100), 0.02);
    }

    /// A value agrees up to the band's edge and differs just beyond it, both ways; the
    /// systematic spread alone can make it agree, as the n0 = 49 ± 0.8 (39-49
    /// over readings) does against 43.
    #[test]
    fn a_value_agrees_inside_the_band_and_differs_outside() {
        let b = band(1.5, 4.0, 0.0);
        assert_eq!(
            verdict(ClaimKind::Value, 15.0, Some(10.0), &b),
            Some(Verdict::Agrees)
        );
        assert_eq!(
            verdict(ClaimKind::Value, 5.0, Some(10.0), &b),
            Some(Verdict::Agrees)
        );
        let d = verdict(ClaimKind::Value, 15.1, Some(10.0), &b).unwrap();
        assert!(
            matches!(d, Verdict::Differs { by, widths } if (by - 5.1).abs() < 1e-12 && (widths - 1.02).abs() < 1e-12)
        );
        assert!(verdict(ClaimKind::Value, 4.9, Some(10.0), &b)
            .unwrap()
            .differs());
        // n0: 49.0 ± 0.8, readings 39.0-50.2: the spread 10 covers 43.
        let n0 = band(0.8, 10.0, 0.5);
        assert_eq!(
            verdict(ClaimKind::Value, 49.0, Some(43.0), &n0),
            Some(Verdict::Agrees)
        );
        // Without the systematic spread it is 6 off against a band of 1.7.
        assert!(
            verdict(ClaimKind::Value, 49.0, Some(43.0), &band(0.8, 0.0, 0.5))
                .unwrap()
                .differs()
        );
    }

    /// A bound is broken only beyond the band on the wrong side.
    #[test]
    fn bounds_hold_on_their_side_and_up_to_the_band() {
        let b = band(0.01, 0.0, 0.0);
        assert_eq!(
            verdict(ClaimKind::AtLeast, 0.79, Some(0.8), &b),
            Some(Verdict::Agrees)
        );
        assert!(verdict(ClaimKind::AtLeast, 0.77, Some(0.8), &b)
            .unwrap()
            .differs());
        assert_eq!(
            verdict(ClaimKind::AtLeast, 0.95, Some(0.8), &b),
            Some(Verdict::Agrees)
        );
        assert_eq!(
            verdict(ClaimKind::AtMost, 1.01, Some(1.0), &b),
            Some(Verdict::Agrees)
        );
        assert!(verdict(ClaimKind::AtMost, 1.03, Some(1.0), &b)
            .unwrap()
            .differs());
    }

    /// A sign claim agrees beyond the band, differs beyond it the other way, and is
    /// undecided inside it.
    #[test]
    fn signs_need_the_band_to_be_decided() {
        let b = band(0.1, 0.0, 0.0);
        assert_eq!(
            verdict(ClaimKind::Positive, 0.3, None, &b),
            Some(Verdict::Agrees)
        );
        assert_eq!(
            verdict(ClaimKind::Positive, 0.1, None, &b),
            Some(Verdict::Undecided)
        );
        assert!(verdict(ClaimKind::Positive, -0.3, None, &b)
            .unwrap()
            .differs());
        assert_eq!(
            verdict(ClaimKind::Negative, -0.3, None, &b),
            Some(Verdict::Agrees)
        );
        assert!(verdict(ClaimKind::Negative, 0.3, None, &b)
            .unwrap()
            .differs());
        assert_eq!(verdict(ClaimKind::Statement, 0.3, None, &b), None);
    }
}
