//! The causes that could explain each claim that differs: only those that can move the
//! claim's observable, each either measured here (a number from this run, and where it
//! comes from) or labelled a hypothesis, with the command that would measure it. A
//! cause this run's own numbers rule out (no trapped impacts, no ejecta near the walls)
//! is left out. Threshold heights, fits of Eq. (8), timing groups and mean speeds are
//! not causes here: they are the readings inside each claim's systematic band.

use std::fmt::Write as _;

use serde::Serialize;

use super::against::digits;
use super::claims::{Claim, Observable, PaperBed, PaperSetup};
use super::evaluate::{ClaimResult, Evaluation};
use super::measure::{measure, Measured, Reading, View};
use super::related::Related;
use super::setup::{BedSetup, Setup};
use crate::analyse::impact::{ImpactAnalysis, FAR_FROM_COLLISION_M};
use crate::analyse::observables::{self, Ensemble, EnsembleStats, Fit};

/// How a cause stands.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "evidence", content = "how", rename_all = "snake_case")]
pub enum Evidence {
    /// A number measured on this run: what it is and where it comes from.
    Measured(String),
    /// Not measured; the command or run that would measure it.
    Hypothesis(String),
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Cause {
    pub text: String,
    pub evidence: Evidence,
}

/// A claim that differs and its causes.
#[derive(Clone, Debug, Serialize)]
pub struct Difference {
    pub claim: String,
    pub causes: Vec<Cause>,
}

fn scoped<'a>(c: &Claim, bed: &str, v: &View<'a>) -> Vec<&'a Ensemble> {
    let near = |xs: &[f64], x: f64| xs.is_empty() || xs.iter().any(|y| (y - x).abs() < 1e-9);
    v.ensembles
        .iter()
        .filter(|e| {
            e.bed == bed && near(&c.speeds_m_s, e.speed_m_s) && near(&c.angles_deg, e.angle_deg)
        })
        .collect()
}

fn stats<'a>(v: &View<'a>, e: &Ensemble) -> Option<&'a EnsembleStats> {
    let id = e.id();
    v.stats.iter().find(|s| s.id == id)
}

/// Trapped incident grains, left out of e_R: measured by refitting with them as e_R = 0.
fn trapped(ens: &[&Ensemble], o: Observable) -> Option<Cause> {
    let n: usize = ens
        .iter()
        .flat_map(|e| &e.impacts)
        .filter(|a| a.e_r.is_none())
        .count();
    if n == 0 {
        return None;
    }
    let zeroed: Vec<Ensemble> = ens
        .iter()
        .map(|e| {
            let mut e = (*e).clone();
            for a in &mut e.impacts {
                a.e_r.get_or_insert(0.0);
            }
            e
        })
        .collect();
    let refs: Vec<&Ensemble> = zeroed.iter().collect();
    let refit = match observables::restitution_fit(&refs, None) {
        Fit::Done(f) if o == Observable::RestitutionB => format!("B = {:.3}", f.b.value),
        Fit::Done(f) => format!("A = {:.3}", f.a.value),
        Fit::NotFitted { not_fitted } => not_fitted,
    };
    Some(Cause {
        text: "Trapped incident grains (no rebound through z_th) are left out of e_R; the paper does not say how it counts them.".into(),
        evidence: Evidence::Measured(format!(
            "{n} trapped impacts in the claim's ensembles; with them as e_R = 0 the fit gives {refit} (this report's impacts)"
        )),
    })
}

/// An impact the box's walls can reach: an ejectum crossed z_th beyond
/// [`FAR_FROM_COLLISION_M`] of the collision, or the incident grain landed again.
fn wall_touched(a: &ImpactAnalysis) -> bool {
    a.ejected_far > 0 || a.incident_lands_again_s.is_some()
}

/// Ejecta and rebounds that reach the box's walls, measured by the claim itself without
/// the impacts they touch; left out where the claim's scope has no such impact.
fn walls(c: &Claim, beds: &[&str], setup: &Setup, v: &View, ours: &Measured) -> Option<Cause> {
    let scope: Vec<&Ensemble> = beds.iter().flat_map(|b| scoped(c, b, v)).collect();
    let all: usize = scope.iter().map(|e| e.impacts.len()).sum();
    let touched = scope
        .iter()
        .flat_map(|e| &e.impacts)
        .filter(|a| wall_touched(a))
        .count();
    if touched == 0 {
        return None;
    }
    // An ensemble the walls touch in every impact leaves the scope, which is said (the
    // claim may then not be measurable).
    let (kept, emptied): (Vec<Ensemble>, Vec<Ensemble>) = scope
        .iter()
        .map(|e| {
            let mut e = (*e).clone();
            e.impacts.retain(|a| !wall_touched(a));
            e
        })
        .partition(|e| !e.impacts.is_empty());
    let emptied = match emptied.iter().map(Ensemble::id).collect::<Vec<_>>() {
        ids if ids.is_empty() => String::new(),
        ids => format!(" ({} with none left)", ids.join(", ")),
    };
    let stats: Vec<EnsembleStats> = kept
        .iter()
        .map(|e| observables::ensemble_stats(e, &v.physics, &v.scales))
        .collect();
    let without = View {
        height_m: v.height_m,
        ensembles: &kept,
        stats: &stats,
        physics: v.physics,
        scales: v.scales,
    };
    let value = match measure(c, beds, setup, &[without], &Reading::primary(c.observable)) {
        Ok(m) => {
            // Both to the decimals of ours as the report prints it, so a shift shows.
            let d = digits(ours.value, ours.stderr.unwrap_or(0.0));
            format!("the claim gives {:.d$} (ours {:.d$})", m.value, ours.value)
        }
        Err(why) => format!("the claim cannot be measured ({why})"),
    };
    Some(Cause {
        text: "The box's walls: ejecta and rebounds that reach them are turned back into the scene and may splash again, and the impact's wave lifts grains beside them.".into(),
        evidence: Evidence::Measured(format!(
            "without the {touched} of {all} impacts in the claim's scope with an ejectum beyond {} cm of the collision or an incident grain that lands again{emptied}, {value} (tables \"Ejections far from the collision\" and \"Late ejections\")",
            FAR_FROM_COLLISION_M * 100.0
        )),
    })
}

/// Ejections late in the record, which the stop rule or the time cap could cut off.
fn late(v: &View, ens: &[&Ensemble]) -> Option<Cause> {
    let (mut late, mut total, mut capped, mut impacts) = (0, 0, 0, 0);
    for s in ens.iter().filter_map(|e| stats(v, e)) {
        late += s.late.counts[1];
        total += s.ejected_total;
        capped += s.stopped_time_cap;
        impacts += s.impacts;
    }
    (late + capped > 0).then(|| Cause {
        text: "Ejections late in the record: an impact ended by the time cap or the stop rule may miss later ones; a late slow one is a grain creeping over z_th.".into(),
        evidence: Evidence::Measured(format!(
            "{late} of {total} ejecta cross more than {} ms after the first contact; {capped} of {impacts} impacts ended at the time cap (table \"Late ejections\")",
            observables::LATE_AFTER_S[1] * 1e3
        )),
    })
}

/// The run's bed `bed` and the paper's bed of its kind, where their grain counts
/// differ: a bed of the paper's own grain count is not a cause.
fn other_count<'a, 'p>(
    setup: &'a Setup,
    bed: &str,
    paper: &'p PaperSetup,
) -> Option<(&'a BedSetup, &'p PaperBed)> {
    let b = setup.bed(bed)?;
    let pb = paper.bed.iter().find(|p| p.kind == b.kind)?;
    (!b.grains.is_some_and(|g| pb.grains.contains(&g))).then_some((b, pb))
}

/// The bed itself: its size and packing against the paper's, from the metadata;
/// measured where a related run on a bed of the paper's grain count gives the claim
/// (`at_paper_count`), a hypothesis otherwise.
fn bed(
    setup: &Setup,
    bed: &str,
    claims_paper: &PaperSetup,
    at_paper_count: &[Result<String, String>],
) -> Option<Cause> {
    let (b, pb) = other_count(setup, bed, claims_paper)?;
    let mut text =
        format!(
        "The bed: `{}` holds {} grains{} (packing fraction {}); the paper's {} bed: \"{}\" ({}).",
        b.name,
        b.grains.map_or("?".into(), |g| g.to_string()),
        b.layers.map_or(String::new(), |l| format!(" in {l} layers")),
        b.volume_fraction.map_or("not recorded".into(), |v| format!("{v:.3}")),
        b.kind.to_uppercase(),
        pb.says,
        pb.where_
    );
    if let (Some(g), Some(l), Some(&paper_g)) = (b.grains, b.layers, pb.grains.first()) {
        let per_layer = g as f64 / l as f64;
        let _ = write!(
            text,
            " This bed's layers hold {per_layer:.0} grains each, so the paper's {paper_g} grains are {:.1} such layers: a deeper bed, not denser layers.",
            paper_g as f64 / per_layer
        );
    }
    let run = if b.kind == "fcc" {
        "jobs/fcc-paper-grains.toml's".to_string()
    } else {
        format!("a {} bed's", b.kind.to_uppercase())
    };
    let measured: Vec<&str> = at_paper_count
        .iter()
        .filter_map(|m| m.as_deref().ok())
        .collect();
    let unmeasured: Vec<&str> = at_paper_count
        .iter()
        .filter_map(|m| m.as_ref().err().map(String::as_str))
        .collect();
    let evidence = if !measured.is_empty() {
        Evidence::Measured(format!(
            "the paper's grain count, the report's own reading: {}",
            measured.join("; ")
        ))
    } else if !unmeasured.is_empty() {
        Evidence::Hypothesis(format!(
            "measurable on {run} run of the paper's grain count at the claim's speeds and angles; the related run cannot: {}",
            unmeasured.join("; ")
        ))
    } else {
        Evidence::Hypothesis(format!(
            "measurable on {run} run of the paper's grain count, `splash-tools report RUN_DIR --related OTHER_RUN_DIR`"
        ))
    };
    Some(Cause { text, evidence })
}

/// Exact kinetic-energy sums against the paper's formula for E_E.
fn exact_sums(v: &View, ens: &[&Ensemble]) -> Option<Cause> {
    let f = observables::law_and_energy_fits(ens, &v.physics, 2).1;
    let f = f.done()?;
    Some(Cause {
        text: "The paper's E_E = m n mean(|V_E|)^2 / 2 is below the sum of the ejecta's kinetic energies by the spread of |V_E|; had the paper summed them, r would be the exact-sum value.".into(),
        evidence: Evidence::Measured(format!(
            "r with the exact sums: {:.3} (paper's formula {:.3}), over the claim's {} ensembles",
            f.r_exact.value, f.r.value, f.ensembles
        )),
    })
}

/// The last ejection ends the period and so is always G3; few ejecta leave G1 empty.
fn few_ejecta(v: &View, ens: &[&Ensemble]) -> Option<Cause> {
    let s = ens
        .iter()
        .filter_map(|e| stats(v, e))
        .filter(|s| s.g1_energy_share.is_some())
        .min_by(|a, b| {
            a.g1_energy_share
                .unwrap_or(0.0)
                .total_cmp(&b.g1_energy_share.unwrap_or(0.0))
        })?;
    Some(Cause {
        text: "The last ejection ends the period whose thirds are the groups, so it is always in G3; a splash of few ejecta has a small G1 by the definition.".into(),
        evidence: Evidence::Measured(format!(
            "{}, the lowest share {:.2}: mean n {:.1}; without the ejecta beyond {} cm G1's share is {} (tables \"Ensembles\" and \"Ejections far from the collision\")",
            s.id,
            s.g1_energy_share.unwrap_or(0.0),
            s.n_mean,
            FAR_FROM_COLLISION_M * 100.0,
            s.g1_energy_share_near.map_or("-".into(), |x| format!("{x:.2}"))
        )),
    })
}

/// How a bed of kind `kind` was made, or (a lattice) how its packing fraction is
/// counted: measured where ours, `fraction`, is above close packing, which no packing
/// of equal spheres can be, so the excess is the count's.
fn preparation(kind: Option<&str>, fraction: Option<f64>) -> Cause {
    if kind == Some("fcc") {
        let close = std::f64::consts::PI / (3.0 * 2f64.sqrt());
        let evidence = match fraction.filter(|&f| f > close) {
            Some(f) => Evidence::Measured(format!(
                "ours, {f:.4}, is above close packing's {close:.4}, which no packing of equal spheres can be: at least {:.4} of it is the count's",
                f - close
            )),
            None => Evidence::Hypothesis(
                "measurable by the same count in slabs of other heights".into(),
            ),
        };
        return Cause {
            text: format!(
                "The count: close packing fills pi / (3 sqrt 2) = {close:.4} of space, the paper's 0.74; the report counts grain centres in a slab 2 d inside the walls, the floor and the surface, whose faces cut a layered bed between layers, so it counts whole layers over a height that is not a whole number of layer spacings."
            ),
            evidence,
        };
    }
    Cause {
        text: "The preparation: the paper pours its RP bed by \"free falling\" and relaxes it for \"a sufficient relaxation time\" (Sect. 2.3) with no further protocol; the pour's damping and stages set the packing fraction and the surface.".into(),
        evidence: Evidence::Hypothesis("measurable by beds poured with other protocols (`splash bed`)".into()),
    }
}

fn lattice(b: &str, setup: &Setup) -> Option<Cause> {
    (setup.bed(b)?.kind == "fcc").then(|| Cause {
        text: "The FCC lattice's orientation: the (111) ABC stacking breaks the y -> -y mirror, so the ejecta's horizontal velocities follow the lattice's directions.".into(),
        evidence: Evidence::Hypothesis("measurable by the same impacts on the bed turned 90 degrees about z".into()),
    })
}

/// The causes of a claim that differs, in the order: measured, then hypotheses.
fn causes_of(
    r: &ClaimResult,
    e: &Evaluation,
    setup: &Setup,
    v: &View,
    paper: &PaperSetup,
    related: &[Related],
) -> Vec<Cause> {
    use Observable as O;
    let c = &r.claim;
    let beds: Vec<&str> = e.beds.iter().map(String::as_str).collect();
    let b = beds.last().copied().unwrap_or("");
    let ens = scoped(c, beds.first().copied().unwrap_or(""), v);
    let walls = || walls(c, &beds, setup, v, &e.ours);
    let mut out: Vec<Option<Cause>> = match c.observable {
        O::RestitutionA
        | O::RestitutionB
        | O::RestitutionChangeWithSpeed
        | O::RestitutionFccMinusRp => vec![trapped(&ens, c.observable), walls()],
        O::EjectionN0 | O::EjectionZeta | O::EjectionNumberRpOverFcc => {
            vec![late(v, &ens), walls()]
        }
        O::EnergyRatio => vec![exact_sums(v, &ens), walls()],
        O::G1ShareMin => vec![few_ejecta(v, &ens), late(v, &ens), walls()],
        O::SigmaVxFccOverRp | O::SigmaVyFccOverRp => vec![lattice(b, setup)],
        O::VolumeFraction | O::SurfaceHeightD => {
            let fraction = (c.observable == O::VolumeFraction).then_some(e.ours.value);
            vec![Some(preparation(
                setup.bed(b).map(|x| x.kind.as_str()),
                fraction,
            ))]
        }
        _ => vec![walls()],
    };
    // A related run on a bed of the paper's grain count measures the bed cause itself,
    // where this run's bed has another count.
    let paper_bed = other_count(setup, b, paper).map(|(_, p)| p);
    let (of_paper_count, others): (Vec<&Related>, Vec<&Related>) = related
        .iter()
        .partition(|x| paper_bed.is_some_and(|p| x.has_bed_of(&p.kind, &p.grains)));
    // A run that cannot measure the claim says nothing about another bed.
    let elsewhere: Vec<String> = others.iter().filter_map(|x| x.measures(c)?.ok()).collect();
    if !elsewhere.is_empty() {
        out.push(Some(Cause {
            text: "The bed: the same claim on the beds of other runs (`--related`), the report's own reading.".into(),
            evidence: Evidence::Measured(elsewhere.join("; ")),
        }));
    }
    let at_paper_count: Vec<Result<String, String>> = of_paper_count
        .iter()
        .filter_map(|x| x.measures(c))
        .collect();
    out.push(bed(setup, b, paper, &at_paper_count));
    out.into_iter().flatten().collect()
}

/// The causes of every claim that differs.
pub fn differences(
    results: &[ClaimResult],
    setup: &Setup,
    v: &View,
    paper: &PaperSetup,
    related: &[Related],
) -> Vec<Difference> {
    results
        .iter()
        .filter_map(|r| {
            let e = r.evaluation().filter(|e| e.verdict.differs())?;
            Some(Difference {
                claim: r.claim.id.clone(),
                causes: causes_of(r, e, setup, v, paper, related),
            })
        })
        .collect()
}

/// "## Where we differ from the paper".
pub fn markdown(s: &mut String, results: &[ClaimResult], diffs: &[Difference]) {
    if !super::evaluate::any_comparable(results) {
        return;
    }
    let _ = writeln!(s, "\n## Where we differ from the paper\n");
    if diffs.is_empty() {
        let _ = writeln!(
            s,
            "No claim evaluated above differs from the paper beyond its band."
        );
        return;
    }
    let _ = writeln!(s, "Each claim that differs, with the causes that can move its observable: measured (a number from this run, and where) or a hypothesis (unmeasured, with what would measure it). The readings of the paper's open choices are not repeated here: they are in each claim's band.");
    for d in diffs {
        let Some(r) = results.iter().find(|r| r.claim.id == d.claim) else {
            continue;
        };
        let e = r.evaluation().expect("a difference is evaluated");
        let _ = writeln!(
            s,
            "\n**{}** ({}): ours {}, the paper {}; {}.",
            r.claim.id,
            r.claim.where_,
            super::against::ours_text(e),
            r.paper,
            super::against::verdict_text(e)
        );
        if d.causes.is_empty() {
            let _ = writeln!(
                s,
                "- None of the report's causes can move this observable; no cause is measured."
            );
        }
        for c in &d.causes {
            let how = match &c.evidence {
                Evidence::Measured(m) => format!("measured: {m}"),
                Evidence::Hypothesis(h) => format!("hypothesis (unmeasured): {h}"),
            };
            let _ = writeln!(s, "- {} ({how})", c.text);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analyse::observables::test_support::P;
    use crate::analyse::observables::Scales;
    use crate::report::claims::Claims;
    use crate::report::evaluate::tests::{paper_like, paper_setup};

    /// The walls' cause is the claim measured without the impacts they touch: marking
    /// every impact of e_R = law + 0.02 as touched leaves those of law - 0.02, so
    /// Eq. (7)'s A falls from 0.86 to 0.84 exactly; with none touched there is no cause.
    #[test]
    fn the_walls_cause_remeasures_the_claim_without_the_impacts_they_touch() {
        let mut ens = paper_like(&[25.0]);
        let setup = paper_setup(32768, 35.0);
        let claims = Claims::carried();
        let claim = claims.get("rp-restitution-a").unwrap();
        let sc = Scales::new(&P, 0.01);
        let view = |ens: &[Ensemble], stats: &[EnsembleStats]| {
            let v = View {
                height_m: 0.01,
                ensembles: ens,
                stats,
                physics: P,
                scales: sc,
            };
            let ours = Measured {
                value: 0.86,
                stderr: Some(0.005),
                resolution: 0.0,
                chi2_dof: None,
                detail: String::new(),
            };
            walls(claim, &["rp"], &setup, &v, &ours)
        };
        let stats = |ens: &[Ensemble]| observables::observables(ens, &P, &sc).ensembles;
        assert_eq!(view(&ens, &stats(&ens)), None);
        for a in ens.iter_mut().flat_map(|e| &mut e.impacts) {
            if a.impact_index % 2 == 0 {
                a.ejected_far = 1;
            }
        }
        let cause = view(&ens, &stats(&ens)).expect("touched impacts");
        let Evidence::Measured(how) = &cause.evidence else {
            panic!("{cause:?}")
        };
        assert!(
            how.contains("without the 16 of 32 impacts")
                && how.contains("the claim gives 0.8400 (ours 0.8600)"),
            "{how}"
        );
        // An ensemble touched in every impact leaves the scope rather than failing it.
        for a in &mut ens[0].impacts {
            a.ejected_far = 1;
        }
        let cause = view(&ens, &stats(&ens)).expect("touched impacts");
        let Evidence::Measured(how) = &cause.evidence else {
            panic!("{cause:?}")
        };
        assert!(
            how.contains("without the 20 of 32 impacts")
                && how.contains("(rp_v25_a10 with none left)"),
            "{how}"
        );
    }

    /// The bed's cause is measured by a related run on a bed of the paper's grain
    /// count, and a hypothesis without one or where that run cannot measure the claim.
    #[test]
    fn the_bed_cause_is_measured_by_a_run_of_the_papers_grain_count() {
        let mut setup = paper_setup(32568, 35.0);
        setup.beds[0].kind = "fcc".into();
        setup.beds[0].layers = Some(24);
        let paper = Claims::carried().paper;
        let cause = bed(&setup, "rp", &paper, &[]).expect("not the paper's count");
        assert!(
            matches!(cause.evidence, Evidence::Hypothesis(_)),
            "{cause:?}"
        );
        assert!(
            cause.text.contains("are 27.0 such layers"),
            "{}",
            cause.text
        );
        let there = "run B, bed `fcc` (36639 grains in 27 layers): 0.745".to_string();
        let not_there = "run C, bed `fcc`: not measured there (run at 25 m/s)".to_string();
        let cause = bed(
            &setup,
            "rp",
            &paper,
            &[Err(not_there.clone()), Ok(there.clone())],
        );
        assert_eq!(
            cause.unwrap().evidence,
            Evidence::Measured(format!(
                "the paper's grain count, the report's own reading: {there}"
            ))
        );
        // A run of the paper's count that cannot measure the claim leaves it a hypothesis.
        let cause = bed(&setup, "rp", &paper, &[Err(not_there.clone())]).unwrap();
        let Evidence::Hypothesis(how) = &cause.evidence else {
            panic!("{cause:?}")
        };
        assert!(
            how.ends_with(&format!("the related run cannot: {not_there}")),
            "{how}"
        );
    }

    /// A lattice's packing fraction is explained by how it is counted (against the
    /// ideal close packing), measured above it; a pour's by its protocol.
    #[test]
    fn the_preparation_cause_follows_the_beds_kind() {
        let fcc = preparation(Some("fcc"), Some(0.7400));
        assert!(
            fcc.text.contains("= 0.7405 of space") && !fcc.text.contains("RP"),
            "{}",
            fcc.text
        );
        assert!(matches!(fcc.evidence, Evidence::Hypothesis(_)));
        // Above close packing the count is measured: 0.7497 - 0.7405 = 0.0092.
        let Evidence::Measured(how) = preparation(Some("fcc"), Some(0.7497)).evidence else {
            panic!("a fraction above close packing measures the count")
        };
        assert!(
            how.contains("at least 0.0092 of it is the count's"),
            "{how}"
        );
        let rp = preparation(Some("rp"), Some(0.6532)).text;
        assert!(rp.contains("pours its RP bed by \"free falling\""), "{rp}");
    }
}
