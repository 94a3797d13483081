//! "Where we differ from the paper": every row of the comparison whose verdict is a
//! disagreement, with the causes that could explain it, each marked as argued (a reason
//! from the model, MODEL.md's readings or the set-up) or as measurable (the command that
//! measures it). A disagreement is reported with its candidate causes, never tuned away.

use serde::Serialize;
use std::fmt::Write;

use super::compare::Comparison;
use super::markdown::ours_text;

/// How a cause is supported.
#[derive(Clone, Copy, Debug, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Evidence {
    /// A reason from the model or the set-up, not measured in this report.
    Argued,
    /// Measurable: the command that measures it.
    Measurable(&'static str),
    /// Measured elsewhere, with the figure and where it was measured.
    Measured(&'static str),
    /// Measured by this report on the run it reads: the table or rows that show it.
    InThisReport(&'static str),
}

/// One candidate cause of a disagreement.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Cause {
    pub text: &'static str,
    pub evidence: Evidence,
}

/// A row of the comparison that disagrees with the paper, with its candidate causes.
#[derive(Clone, Debug, Serialize)]
pub struct Difference {
    pub row: Comparison,
    pub causes: Vec<Cause>,
}

const THRESHOLD: Cause = Cause {
    text: "The threshold: MODEL.md reads z_th as the mean column top in the incident circle plus 2r; the paper defines the surface no further. The count, the crossing speeds and angles all move with it.",
    evidence: Evidence::Measurable("splash-tools report RUN_DIR --z-th-above-surface H (the trajectories re-read at another height)"),
};

const STOP_RULE: Cause = Cause {
    text: "The stop rule misses ejections that come after it ends an impact.",
    evidence: Evidence::Measured("0 of 3,360 ejections missed on the 9.4k ensemble, 30 + 30 impacts at 10 and 90 deg (README, \"Speed against error\"): too few to move a mean"),
};

const FCC_COUNT: Cause = Cause {
    text: "Our FCC bed holds 32,568 grains in 24 close-packed layers against the paper's 36,639 (MODEL.md: the paper gives no lattice orientation); its layers hold fewer grains than the paper's, so its surface and its contact network differ.",
    evidence: Evidence::Argued,
};

const TRAPPED: Cause = Cause {
    text: "Trapped incident grains (no rebound through z_th) are left out of e_R here; the paper does not say how it treats them. Counting them as e_R = 0 would lower A.",
    evidence: Evidence::Argued,
};

const BOX_AT_10_DEG: Cause = Cause {
    text: "At theta_I = 10 deg the incident grain and its forward ejecta travel far along x in the 35 cm box; rebounds and ejecta that reach a wall are turned back into the scene.",
    evidence: Evidence::InThisReport("the 10-deg rows of the tables \"Ejections far from the collision\" (how many ejecta cross z_th more than 12.5 cm from the collision, near the walls) and \"Late ejections\" (the impacts whose incident grain comes down again, and the ejecta after it)"),
};

const FCC_EDGE: Cause = Cause {
    text: "On the FCC bed the impact's wave runs through the lattice to the box's walls and lifts grains at its edges over z_th, far from the collision and late: ejections of the box, not of the splash, counted in n and in the groups.",
    evidence: Evidence::InThisReport("the table \"Ejections far from the collision\": per ensemble, the ejecta that cross z_th more than 12.5 cm from the collision, when they cross, and G1's energy share without them"),
};

const PAPER_ENERGY: Cause = Cause {
    text: "Two quantities: the paper's formula E_E = m mean(n) mean(|V_E|)^2 / 2 (the row \"paper's E_E\") is below the exact sum of kinetic energies (\"exact sums\") by the spread of |V_E| about its mean (MODEL.md); only the first is the paper's r.",
    evidence: Evidence::Argued,
};

const GROUP_PERIOD: Cause = Cause {
    text: "The timing groups are thirds of the period from the impact to the last ejection, which the paper does not bound in time; a late ejection moves both boundaries, and with them the energy shares. A late ejection that rises slowly is a grain of the rough surface creeping over z_th more than a splashed one; at a grazing impact the walls keep the rebounding incident grain in the box, and its second landing splashes grains that count in the first impact.",
    evidence: Evidence::InThisReport("the table \"Late ejections\": per ensemble the ejecta that cross z_th more than 60 and 80 ms after the first contact, the latest, how fast those after 60 ms rise, and those after the incident grain came down again"),
};

const FEW_EJECTA: Cause = Cause {
    text: "The last ejection always falls in G3 (it ends the period), so an impact with one ejection has no G1; ensembles of few ejecta (low V_I, FCC) have G1 shares near 0 by the definition.",
    evidence: Evidence::InThisReport("the ensembles table: mean n and the G1 / G2 / G3 shares per ensemble"),
};

const CROSSING: Cause = Cause {
    text: "V_E is read where a grain's centre crosses z_th, 2r above the surface (the paper records it there or earlier; it does not say). Gravity has taken 2 g z_th off v_z^2 by then, so the angle at the crossing is below the angle a grain left the surface with, most for the slow ones.",
    evidence: Evidence::InThisReport("the Fig. 4 rows \"... raised ballistically to the surface\" of the comparison above, which give the mean at the crossing and at the surface"),
};

const THRESHOLD_COUNT: Cause = Cause {
    text: THRESHOLD.text,
    evidence: Evidence::InThisReport("the table \"The ejection law at other thresholds\" (of the report at the logged threshold): n0 and zeta with z_th 1.5 and 2 cm above the surface beside 1 cm"),
};

const THRESHOLD_ENERGY: Cause = Cause {
    text: "The threshold's height sets which ejecta E_E counts and the speeds they are read at, so r moves with it as n does.",
    evidence: Evidence::InThisReport("the table \"The ejection law at other thresholds\" (of the report at the logged threshold): r with z_th 1.5 and 2 cm above the surface beside 1 cm"),
};

const ONE_R_FOR_BOTH_BEDS: Cause = Cause {
    text: "The paper gives one r = 0.12 (Sect. 3.5) without naming a bed, and its own laws make FCC's lower. With E_E = m n |V_E|^2 / 2, E_b = E_I (1 - e_R^2) and n = n0 (1 - e_R^2)(V_I / (zeta sqrt(g d)) - 1), the (1 - e_R^2) cancels: r = m n0 (V_I / (zeta sqrt(g d)) - 1) |V_E|^2 / (2 E_I). The paper's n0 and zeta then give r_FCC / r_RP = (18 / 43) x 0.89 (at 25 m/s) x (|V_E,FCC| / |V_E,RP|)^2, 0.37 at equal ejection speeds: FCC's r would be 0.045 beside RP's 0.12. Our ratio is that of the two beds' r rows above.",
    evidence: Evidence::Argued,
};

const MIXED_GROUPS: Cause = Cause {
    text: "An ensemble's ejecta mix the three timing groups, whose V_z laws differ (Fig. 9: G1's tail is a power law), so the pooled V_z cannot be one log-normal.",
    evidence: Evidence::InThisReport("the Fig. 9 rows: the groups' own fits"),
};

const LARGE_SAMPLES: Cause = Cause {
    text: "A KS test on hundreds to thousands of ejecta resolves departures of a few per cent in the cumulative distribution, which the paper's histograms do not; the paper names the forms by eye.",
    evidence: Evidence::InThisReport("the largest KS distance in the row, against 0.886 / sqrt(n)"),
};

const LATTICE: Cause = Cause {
    text: "On the FCC bed the ejecta leave along the lattice's directions, so their horizontal velocities cluster instead of spreading as one Gaussian.",
    evidence: Evidence::Argued,
};

/// The candidate causes of a disagreement in the row `c`, most likely first.
fn causes_of(c: &Comparison) -> Vec<Cause> {
    let fcc = c.bed.contains("fcc");
    let form = c.observable.contains("Lilliefors") || c.observable.contains("closer");
    let mut v: Vec<Cause> = match c.figure {
        "Fig. 2" => vec![TRAPPED, BOX_AT_10_DEG],
        "Fig. 3" => vec![THRESHOLD_COUNT, STOP_RULE],
        "Fig. 4" | "Fig. 5" | "Fig. 6" => vec![CROSSING, THRESHOLD, BOX_AT_10_DEG],
        "Fig. 8" if form && c.observable.contains("V_z") => vec![MIXED_GROUPS, LARGE_SAMPLES],
        "Fig. 8" if form && fcc => vec![LATTICE, LARGE_SAMPLES],
        "Fig. 8" | "Fig. 9" if form => vec![LARGE_SAMPLES, THRESHOLD],
        "Fig. 7" => vec![BOX_AT_10_DEG, THRESHOLD],
        "Fig. 8" | "Fig. 9" => vec![THRESHOLD],
        "Fig. 10a" => vec![PAPER_ENERGY, THRESHOLD_ENERGY],
        "Fig. 10b,c" => vec![FEW_EJECTA, GROUP_PERIOD, THRESHOLD],
        _ => vec![THRESHOLD],
    };
    if fcc && matches!(c.figure, "Fig. 3" | "Fig. 10b,c") {
        v.insert(1, FCC_EDGE);
    }
    if fcc {
        v.insert(0, FCC_COUNT);
        if c.figure == "Fig. 10a" {
            v.insert(0, ONE_R_FOR_BOTH_BEDS);
        }
    }
    v
}

/// Whether the row's verdict is a disagreement: beyond two standard errors, or a
/// statement of the paper that this run does not bear out.
fn disagrees(c: &Comparison) -> bool {
    c.verdict.starts_with("differs") || c.verdict == "no" || c.verdict.starts_with("no (")
}

/// The rows of `cmp` that disagree with the paper, with their candidate causes.
pub fn differences(cmp: &[Comparison]) -> Vec<Difference> {
    cmp.iter()
        .filter(|c| disagrees(c))
        .map(|c| Difference {
            row: c.clone(),
            causes: causes_of(c),
        })
        .collect()
}

/// The section of `report.md`.
pub fn markdown(s: &mut String, diffs: &[Difference]) {
    let _ = writeln!(s, "\n## Where we differ from the paper\n");
    if diffs.is_empty() {
        let _ = writeln!(
            s,
            "No row of the comparison above disagrees with the paper beyond two standard errors."
        );
        return;
    }
    let _ = writeln!(
        s,
        "Every row of the comparison above that disagrees with the paper, grouped by figure and bed, with the causes that could explain it. \
         \"Argued\" is a reason not measured in this report; \"measurable\" names the command that measures it; \"measured\" says where it was; \"measured in this report\" names the rows of this report that measure it."
    );
    for group in diffs.chunk_by(|a, b| {
        a.row.figure == b.row.figure && a.row.bed == b.row.bed && same_causes(a, b)
    }) {
        let first = &group[0].row;
        let _ = writeln!(s, "\n**{} ({})**", first.figure, first.bed);
        for d in group {
            let r = &d.row;
            let _ = writeln!(
                s,
                "- {}: this run {}, the paper {}; {}.",
                r.observable,
                ours_text(r),
                r.paper,
                r.verdict
            );
        }
        let _ = writeln!(s, "\nCauses, most likely first:");
        for c in &group[0].causes {
            let how = match c.evidence {
                Evidence::Argued => "argued".to_string(),
                Evidence::Measurable(cmd) => format!("measurable: `{cmd}`"),
                Evidence::Measured(what) => format!("measured: {what}"),
                Evidence::InThisReport(what) => format!("measured in this report: {what}"),
            };
            let _ = writeln!(s, "- {} ({how})", c.text);
        }
    }
}

fn same_causes(a: &Difference, b: &Difference) -> bool {
    a.causes.len() == b.causes.len()
        && a.causes
            .iter()
            .zip(&b.causes)
            .all(|(x, y)| x.text == y.text)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(figure: &'static str, bed: &str, verdict: &str) -> Comparison {
        Comparison {
            figure,
            observable: "x".into(),
            bed: bed.into(),
            ours: Some(1.0),
            ours_stderr: Some(0.1),
            paper: "1.5".into(),
            paper_value: Some(1.5),
            verdict: verdict.into(),
        }
    }

    /// Only disagreements are listed, and an FCC row leads with the bed's grain count.
    #[test]
    fn disagreements_only_with_the_fcc_count_first_on_fcc() {
        let cmp = [
            row("Fig. 3", "rp", "agrees (+0.7 standard errors)"),
            row("Fig. 3", "rp", "differs by +2.8 standard errors"),
            row("Fig. 3", "fcc", "differs by -3.1 standard errors"),
            row("Fig. 10b,c", "rp", "no (lowest ensemble 0.55)"),
            row("Fig. 6", "rp", "yes"),
        ];
        let d = differences(&cmp);
        assert_eq!(d.len(), 3);
        assert_eq!(d[0].causes[0].text, THRESHOLD.text);
        assert_eq!(d[1].causes[0].text, FCC_COUNT.text);
        assert_eq!(d[2].causes[0].text, FEW_EJECTA.text);
        let mut s = String::new();
        markdown(&mut s, &d);
        assert!(s.contains("## Where we differ from the paper"));
        assert!(s.contains("measurable: `splash-tools report RUN_DIR --z-th-above-surface H"));
    }

    /// Rows of one figure and bed with the same causes share one heading and one list of
    /// causes; another bed starts a new group.
    #[test]
    fn rows_of_one_figure_and_bed_share_their_causes() {
        let cmp = [
            row("Fig. 4", "rp", "differs by -5.4 standard errors"),
            row("Fig. 4", "rp", "differs by -12.8 standard errors"),
            row("Fig. 4", "fcc", "differs by +3.0 standard errors"),
        ];
        let mut s = String::new();
        markdown(&mut s, &differences(&cmp));
        assert_eq!(s.matches("**Fig. 4 (rp)**").count(), 1);
        assert_eq!(s.matches("**Fig. 4 (fcc)**").count(), 1);
        assert_eq!(s.matches("Causes, most likely first:").count(), 2);
        assert_eq!(s.matches(CROSSING.text).count(), 2);
    }
}
