//! Each claim of the paper against this run: not comparable (the run's set-up is not the
//! claim's, with the reason), not compared (the paper gives no value), or evaluated in
//! its scope under every reading, with a verdict.

use serde::Serialize;

use super::claims::{Claim, ClaimKind, Claims, PaperSetup};
use super::measure::{measure, other_readings, Measured, Reading, View};
use super::setup::{paper_bed, BedSetup, Setup};
use super::verdict::{self, verdict, Band, Verdict};
use crate::analyse::observables::Ensemble;

/// One reading's value, or why it has none.
#[derive(Clone, Debug, Serialize)]
pub struct ReadingValue {
    pub reading: String,
    pub value: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub not_measured: Option<String>,
}

/// A claim measured in its scope.
#[derive(Clone, Debug, Serialize)]
pub struct Evaluation {
    /// The run's beds the claim was measured on.
    pub beds: Vec<String>,
    pub ours: Measured,
    pub readings: Vec<ReadingValue>,
    pub band: Band,
    pub verdict: Verdict,
    /// The reading whose value is nearest the paper's (value and bound claims).
    pub closest: Option<(String, f64)>,
}

/// What became of a claim.
#[derive(Clone, Debug, Serialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum Outcome {
    NotComparable {
        reason: String,
    },
    NotCompared {
        reason: String,
        #[serde(skip_serializing_if = "Option::is_none")]
        ours: Option<Measured>,
    },
    NotMeasured {
        reason: String,
    },
    Evaluated(Box<Evaluation>),
}

/// A claim and what became of it.
#[derive(Clone, Debug, Serialize)]
pub struct ClaimResult {
    pub claim: Claim,
    pub scope: String,
    pub paper: String,
    pub outcome: Outcome,
}

impl ClaimResult {
    pub fn evaluation(&self) -> Option<&Evaluation> {
        match &self.outcome {
            Outcome::Evaluated(e) => Some(e),
            _ => None,
        }
    }
    pub fn comparable(&self) -> bool {
        !matches!(self.outcome, Outcome::NotComparable { .. })
    }
}

fn list(xs: &[f64]) -> String {
    xs.iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// "RP; V_I 25 m/s; theta_I 10, 40, 60, 90 deg".
pub fn scope_text(c: &Claim) -> String {
    let mut s = c
        .beds
        .iter()
        .map(|b| b.to_uppercase())
        .collect::<Vec<_>>()
        .join(" and ");
    if !c.speeds_m_s.is_empty() {
        s += &format!("; V_I {} m/s", list(&c.speeds_m_s));
    }
    if !c.angles_deg.is_empty() {
        s += &format!("; theta_I {} deg", list(&c.angles_deg));
    }
    s
}

/// The run's bed for each of the claim's bed kinds, or why the claim is not comparable.
fn beds_for<'s>(
    c: &Claim,
    claims: &Claims,
    setup: &'s Setup,
    views: &[View],
) -> Result<Vec<&'s str>, String> {
    let mut out = Vec::new();
    for kind in &c.beds {
        let of_kind: Vec<_> = setup.beds.iter().filter(|b| &b.kind == kind).collect();
        if of_kind.is_empty() {
            return Err(format!("this run has no {} bed", kind.to_uppercase()));
        }
        let bed: &'s BedSetup = match of_kind.iter().find(|b| paper_bed(b, &claims.paper).is_ok()) {
            Some(b) => b,
            None => return Err(paper_bed(of_kind[0], &claims.paper).unwrap_err()),
        };
        missing_settings(c, &bed.name, views)?;
        out.push(bed.name.as_str());
    }
    Ok(out)
}

/// Why the bed's ensembles lack a speed or angle of the claim's scope.
pub(super) fn missing_settings(c: &Claim, bed: &str, views: &[View]) -> Result<(), String> {
    let ens: Vec<_> = views[0].ensembles.iter().filter(|e| e.bed == bed).collect();
    let has = |f: fn(&Ensemble) -> f64, x: f64| ens.iter().any(|e| (f(e) - x).abs() < 1e-9);
    let speed = |e: &Ensemble| e.speed_m_s;
    let angle = |e: &Ensemble| e.angle_deg;
    let speeds: Vec<f64> = c
        .speeds_m_s
        .iter()
        .copied()
        .filter(|&v| !has(speed, v))
        .collect();
    let angles: Vec<f64> = c
        .angles_deg
        .iter()
        .copied()
        .filter(|&a| !has(angle, a))
        .collect();
    let mut run_speeds: Vec<f64> = ens.iter().map(|e| e.speed_m_s).collect();
    run_speeds.sort_by(f64::total_cmp);
    run_speeds.dedup();
    let mut run_angles: Vec<f64> = ens.iter().map(|e| e.angle_deg).collect();
    run_angles.sort_by(f64::total_cmp);
    run_angles.dedup();
    if !speeds.is_empty() {
        return Err(format!(
            "the claim is made at V_I {} m/s; bed `{bed}` was run at {} m/s",
            list(&c.speeds_m_s),
            list(&run_speeds)
        ));
    }
    if !angles.is_empty() {
        return Err(format!(
            "the claim is made at theta_I {} deg; bed `{bed}` was run at {} deg",
            list(&c.angles_deg),
            list(&run_angles)
        ));
    }
    Ok(())
}

/// Every claim of `claims` against the run. `views[0]` is the report's own reading of
/// the threshold; the others are re-reads at other heights.
pub fn evaluate(claims: &Claims, setup: &Setup, views: &[View]) -> Vec<ClaimResult> {
    let model = setup.model_differs(&claims.paper);
    claims
        .claim
        .iter()
        .map(|c| ClaimResult {
            claim: c.clone(),
            scope: scope_text(c),
            paper: c.paper_text(),
            outcome: match &model {
                Some(why) => Outcome::NotComparable {
                    reason: why.clone(),
                },
                None => match beds_for(c, claims, setup, views) {
                    Err(reason) => Outcome::NotComparable { reason },
                    Ok(beds) => outcome(c, &claims.paper, &beds, setup, views),
                },
            },
        })
        .collect()
}

fn outcome(c: &Claim, paper: &PaperSetup, beds: &[&str], setup: &Setup, views: &[View]) -> Outcome {
    let primary = Reading::primary(c.observable);
    let ours = measure(c, beds, setup, views, &primary);
    match c.kind {
        ClaimKind::Statement => {
            return Outcome::NotCompared {
                reason: "the paper gives no value".into(),
                ours: ours.ok(),
            }
        }
        ClaimKind::Form => {
            return Outcome::NotCompared {
                reason: "a distribution's form, which the paper judges by eye; see the report's distribution tests".into(),
                ours: None,
            }
        }
        _ => {}
    }
    let ours = match ours {
        Ok(m) => m,
        Err(reason) => return Outcome::NotMeasured { reason },
    };
    let heights: Vec<f64> = views.iter().map(|v| v.height_m).collect();
    let readings: Vec<ReadingValue> = other_readings(c, &heights)
        .into_iter()
        .map(|(name, r)| match measure(c, beds, setup, views, &r) {
            Ok(m) => ReadingValue {
                reading: name,
                value: Some(m.value),
                not_measured: None,
            },
            Err(why) => ReadingValue {
                reading: name,
                value: None,
                not_measured: Some(why),
            },
        })
        .collect();
    let systematic = readings
        .iter()
        .filter_map(|r| r.value)
        .map(|x| (x - ours.value).abs())
        .fold(0.0, f64::max);
    let stderr = ours.stderr.unwrap_or(0.0);
    // A value is the paper's estimate from its ensembles; a bound or a sign is its
    // statement, with no error of its own.
    let paper_stderr = match (c.kind, paper.impacts_per_ensemble) {
        (ClaimKind::Value, Some(n)) => verdict::paper_stderr(stderr, setup.impacts_per_ensemble, n),
        _ => 0.0,
    };
    let band = Band {
        stderr,
        paper_stderr,
        systematic,
        resolution: ours.resolution,
        precision: c.precision.unwrap_or(0.0),
    };
    let verdict =
        verdict(c.kind, ours.value, c.value, &band).expect("value, bound and sign claims");
    let closest = c.value.filter(|_| c.kind.has_value()).and_then(|p| {
        std::iter::once(("the report's reading".to_string(), ours.value))
            .chain(
                readings
                    .iter()
                    .filter_map(|r| Some((r.reading.clone(), r.value?))),
            )
            .min_by(|a, b| (a.1 - p).abs().total_cmp(&(b.1 - p).abs()))
    });
    Outcome::Evaluated(Box::new(Evaluation {
        beds: beds.iter().map(|b| b.to_string()).collect(),
        ours,
        readings,
        band,
        verdict,
        closest,
    }))
}

/// Whether any claim could be set against this run.
pub fn any_comparable(results: &[ClaimResult]) -> bool {
    results.iter().any(ClaimResult::comparable)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::analyse::observables::test_support::{fake, P};
    use crate::analyse::observables::{ensembles, observables, Scales};
    use crate::report::setup::{BedSetup, FrictionSetup, ModelSetup, NormalSetup};

    /// A run's set-up with the paper's model and one RP bed of `grains` in `box_cm`.
    pub(crate) fn paper_setup(grains: u64, box_cm: f64) -> Setup {
        Setup {
            job: Some("t".into()),
            fingerprint: None,
            splash_version: None,
            splash_commit: None,
            builds: Vec::new(),
            model: ModelSetup {
                mass_kg: Some(1e-4),
                radius_m: Some(0.005),
                gravity_m_s2: Some(10.0),
                k_n: Some(1e9),
                restitution: Some(0.9),
                dt_s: None,
                wall_height_m: None,
                skin_m: None,
                normal: NormalSetup::paper(),
                friction: None,
            },
            beds: vec![BedSetup {
                name: "rp".into(),
                kind: "rp".into(),
                grains: Some(grains),
                layers: None,
                quarter_turns: None,
                box_cm: Some(box_cm),
                seed: Some(1),
                path: None,
                volume_fraction: Some(0.631),
                surface_height_d: Some(22.0),
                heights: None,
            }],
            speeds_m_s: vec![],
            angles_deg: vec![],
            impacts_per_ensemble: None,
            mode: None,
            mode_pins: serde_json::Value::Null,
            max_time_s: None,
            sample_interval_s: None,
            capture_height_above_surface_m: None,
        }
    }

    /// The paper's RP laws made exactly: e_R = 0.86 - 0.60 sin theta_I (two impacts
    /// 0.02 either side) and n = 43 (1 - e_R^2)(V_I / (26 sqrt(g d)) - 1) rounded to
    /// whole grains (eight impacts a count apart), at `speeds` and the four angles.
    pub(crate) fn paper_like(speeds: &[f64]) -> Vec<crate::analyse::observables::Ensemble> {
        let sqrt_gd = (10.0f64 * 0.01).sqrt();
        let mut a = Vec::new();
        for &v in speeds {
            for th in [10.0f64, 40.0, 60.0, 90.0] {
                let e = 0.86 - 0.60 * th.to_radians().sin();
                let n = (43.0 * (1.0 - e * e) * (v / (26.0 * sqrt_gd) - 1.0)).round() as usize;
                for k in 0..8u32 {
                    let de = if k % 2 == 0 { 0.02 } else { -0.02 };
                    let dn = if k % 4 < 2 { 1 } else { 0 };
                    a.push(fake(v, th, k, e + de, (n + dn).saturating_sub(1 - dn)));
                }
            }
        }
        ensembles(a, |_| "rp".into())
    }

    fn results_of(setup: &Setup, speeds: &[f64]) -> Vec<ClaimResult> {
        let ens = paper_like(speeds);
        let sc = Scales::new(&P, 0.01);
        let o = observables(&ens, &P, &sc);
        let views = [View {
            height_m: 0.01,
            ensembles: &ens,
            stats: &o.ensembles,
            physics: P,
            scales: sc,
        }];
        evaluate(&Claims::carried(), setup, &views)
    }

    fn outcome_of<'a>(r: &'a [ClaimResult], id: &str) -> &'a Outcome {
        &r.iter().find(|c| c.claim.id == id).unwrap().outcome
    }

    /// A run made of the paper's own laws agrees with them; its vertical ejecta (all at
    /// 90 deg) differ from the paper's peak near 60; claims on FCC have no bed here; a
    /// statement is not compared.
    #[test]
    fn the_paper_laws_agree_and_the_rest_is_sorted_by_scope() {
        let r = results_of(&paper_setup(32768, 35.0), &[10.0, 25.0, 40.0]);
        for id in [
            "rp-restitution-a",
            "rp-restitution-b",
            "rp-ejection-n0",
            "rp-ejection-zeta",
            "rp-volume-fraction",
        ] {
            match outcome_of(&r, id) {
                Outcome::Evaluated(e) => assert_eq!(e.verdict, Verdict::Agrees, "{id}: {e:?}"),
                o => panic!("{id}: {o:?}"),
            }
        }
        match outcome_of(&r, "rp-theta-e-peak") {
            Outcome::Evaluated(e) => {
                assert_eq!(e.ours.value, 87.5);
                assert!(
                    matches!(e.verdict, Verdict::Differs { by, .. } if by == 27.5),
                    "{e:?}"
                );
            }
            o => panic!("{o:?}"),
        }
        assert!(
            matches!(outcome_of(&r, "fcc-ejection-n0"), Outcome::NotComparable { reason } if reason == "this run has no FCC bed")
        );
        assert!(
            matches!(outcome_of(&r, "rp-theta-e-weak-in-speed"), Outcome::NotCompared { reason, .. } if reason == "the paper gives no value")
        );
    }

    /// A value's band carries the paper's standard error, ours scaled to the paper's 100
    /// impacts per ensemble; a bed's figure, which has no error of ours, carries none.
    #[test]
    fn a_values_band_carries_the_papers_error_scaled_to_its_ensembles() {
        let mut setup = paper_setup(32768, 35.0);
        setup.impacts_per_ensemble = Some(25);
        let r = results_of(&setup, &[10.0, 25.0, 40.0]);
        let Outcome::Evaluated(a) = outcome_of(&r, "rp-restitution-a") else {
            panic!("rp-restitution-a is evaluated")
        };
        assert!(a.band.stderr > 0.0, "{a:?}");
        // sqrt(25 / 100) = 0.5 exactly.
        assert_eq!(a.band.paper_stderr, 0.5 * a.band.stderr);
        let Outcome::Evaluated(v) = outcome_of(&r, "rp-volume-fraction") else {
            panic!("rp-volume-fraction is evaluated")
        };
        assert_eq!(v.band.paper_stderr, 0.0);
    }

    /// A claim is compared only where the run matches its set-up, else it says why.
    #[test]
    fn claims_outside_the_runs_set_up_are_not_comparable_with_the_reason() {
        let missing = results_of(&paper_setup(32768, 35.0), &[10.0, 25.0]);
        assert!(
            matches!(outcome_of(&missing, "rp-ejection-n0"), Outcome::NotComparable { reason }
            if reason == "the claim is made at V_I 10, 25, 40 m/s; bed `rp` was run at 10, 25 m/s")
        );
        // The claim at 25 m/s alone is in scope.
        assert!(matches!(
            outcome_of(&missing, "rp-restitution-a"),
            Outcome::Evaluated(_)
        ));
        let small = results_of(&paper_setup(2000, 12.0), &[10.0, 25.0, 40.0]);
        assert!(small.iter().all(|c| !c.comparable()));
        assert!(
            matches!(outcome_of(&small, "rp-restitution-a"), Outcome::NotComparable { reason }
            if reason == "bed `rp` sits in a 12 cm box; the paper's is 35 cm (Table 1)")
        );
        let mut frictional = paper_setup(32768, 35.0);
        frictional.model.friction = Some(FrictionSetup {
            friction: 0.3,
            tangential_stiffness_ratio: None,
            tangential_damping_ratio: None,
            rolling: None,
        });
        let f = results_of(&frictional, &[10.0, 25.0, 40.0]);
        for c in &f {
            assert!(
                matches!(&c.outcome, Outcome::NotComparable { reason }
                if reason == "this run is frictional, mu = 0.3; the paper's model is frictionless"),
                "{c:?}"
            );
        }
        // The linear law is another model even with the paper's coefficients.
        let mut hooke = paper_setup(32768, 35.0);
        hooke.model.normal = NormalSetup {
            law: "hooke".into(),
            stiffness_n_m: Some(2e5),
        };
        for c in &results_of(&hooke, &[10.0, 25.0, 40.0]) {
            assert!(
                matches!(&c.outcome, Outcome::NotComparable { reason }
                if reason == "this run's normal law is Hooke's linear spring-dashpot (k = 2e5 N/m); the paper's is Hertz with Tsuji damping (Eqs. 2, 4)"),
                "{c:?}"
            );
        }
    }
}
