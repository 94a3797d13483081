//! The paper's claims as data: `tools/claims.toml`, carried by the binary, parsed and
//! checked once. Each claim names where the paper makes it, the set-up it holds for and
//! the value with the precision the paper gives it.

use serde::{Deserialize, Serialize};

/// The claims file the binary carries.
pub const CLAIMS_TOML: &str = include_str!("../../claims.toml");

/// A claims file that does not parse or does not make sense: names the claim and field.
#[derive(Debug, thiserror::Error)]
pub enum ClaimsError {
    #[error("claims file: {0}")]
    Syntax(String),
    #[error("claims file: claim `{id}`: field `{field}`: {why}")]
    Field {
        id: String,
        field: &'static str,
        why: String,
    },
}

/// The paper's set-up (Sect. 2, Table 1).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PaperSetup {
    pub mass_kg: f64,
    pub radius_m: f64,
    pub gravity_m_s2: f64,
    pub k_n: f64,
    pub restitution: f64,
    pub box_cm: f64,
    /// Impacts per (V_I, theta_I) the paper's values come from (Sect. 2.4: 100), for
    /// their standard errors; absent, the paper's values are taken as exact.
    #[serde(default)]
    pub impacts_per_ensemble: Option<u64>,
    pub bed: Vec<PaperBed>,
}

/// One of the paper's beds; a bed of the run matches it by kind, box and either of the
/// grain counts or layer counts the paper gives.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PaperBed {
    pub kind: String,
    #[serde(rename = "where")]
    pub where_: String,
    pub says: String,
    #[serde(default)]
    pub grains: Vec<u64>,
    #[serde(default)]
    pub layers: Vec<u64>,
}

/// What the paper says about its claim.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ClaimKind {
    Value,
    AtLeast,
    AtMost,
    Positive,
    Negative,
    Statement,
    Form,
}

impl ClaimKind {
    /// Whether the kind takes `value` and `precision`.
    pub fn has_value(self) -> bool {
        matches!(
            self,
            ClaimKind::Value | ClaimKind::AtLeast | ClaimKind::AtMost
        )
    }
}

/// What the run measures for a claim (see `measure`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Observable {
    VolumeFraction,
    SurfaceHeightD,
    RestitutionA,
    RestitutionB,
    RestitutionChangeWithSpeed,
    RestitutionFccMinusRp,
    EjectionN0,
    EjectionZeta,
    EjectionNumberRpOverFcc,
    ThetaEChangeWithAngle,
    ThetaEChangeWithSpeed,
    ThetaEPeak,
    ThetaEPeakSpan,
    ThetaEFccMinusRp,
    ThetaEPeakG12MinusG3,
    ThetaEPeakG1,
    ThetaEPeakG2,
    VzShareMin,
    SpeedChangeWithAngle,
    SpeedChangeWithSpeed,
    SigmaVxFccOverRp,
    SigmaVyFccOverRp,
    VelocityForms,
    G1TailForm,
    EnergyRatio,
    G1ShareMin,
}

/// One claim of the paper.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Claim {
    pub id: String,
    #[serde(rename = "where")]
    pub where_: String,
    pub says: String,
    pub observable: Observable,
    pub beds: Vec<String>,
    #[serde(default)]
    pub speeds_m_s: Vec<f64>,
    #[serde(default)]
    pub angles_deg: Vec<f64>,
    /// The angles the paper's figure of the claim shows, where they are fewer than the
    /// claim's: a reading of its own (Fig. 3 draws 10 and 60 deg).
    #[serde(default)]
    pub figure_angles_deg: Vec<f64>,
    pub kind: ClaimKind,
    #[serde(default)]
    pub value: Option<f64>,
    #[serde(default)]
    pub precision: Option<f64>,
    #[serde(default)]
    pub precision_why: Option<String>,
}

impl Claim {
    /// "0.60 ± 0.005", "more than 0.8", "positive", "no value": the value to the
    /// decimals its precision gives it.
    pub fn paper_text(&self) -> String {
        let p = self.precision.unwrap_or(0.0);
        let d = if p > 0.0 {
            (-(2.0 * p).log10()).ceil().max(0.0) as usize
        } else {
            0
        };
        let v = match self.value {
            Some(v) if p > 0.0 => format!("{v:.d$}"),
            Some(v) => v.to_string(),
            None => "?".into(),
        };
        let pm = if p > 0.0 {
            format!(" ± {p}")
        } else {
            String::new()
        };
        match self.kind {
            ClaimKind::Value => format!("{v}{pm}"),
            ClaimKind::AtLeast => format!("more than {v}{pm}"),
            ClaimKind::AtMost => format!("less than {v}{pm}"),
            ClaimKind::Positive => "positive".into(),
            ClaimKind::Negative => "negative".into(),
            ClaimKind::Statement => "no value".into(),
            ClaimKind::Form => "a form, by eye".into(),
        }
    }

    /// Whether the claim compares the two beds.
    pub fn compares_beds(&self) -> bool {
        self.beds.len() == 2
    }
}

/// The whole claims file.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Claims {
    pub paper: PaperSetup,
    pub claim: Vec<Claim>,
}

impl Claims {
    /// The file the binary carries; it is checked by a unit test, so this cannot fail
    /// in a released binary.
    pub fn carried() -> Claims {
        Claims::parse(CLAIMS_TOML).expect("tools/claims.toml parses (unit-tested)")
    }

    /// Parses and checks a claims file.
    pub fn parse(text: &str) -> Result<Claims, ClaimsError> {
        let c: Claims = toml::from_str(text).map_err(|e| ClaimsError::Syntax(e.to_string()))?;
        let mut ids = std::collections::HashSet::new();
        for claim in &c.claim {
            if !ids.insert(claim.id.as_str()) {
                return Err(field(claim, "id", "appears twice".into()));
            }
            check(claim, &c.paper)?;
        }
        Ok(c)
    }

    /// The claim of this id.
    pub fn get(&self, id: &str) -> Option<&Claim> {
        self.claim.iter().find(|c| c.id == id)
    }
}

fn field(c: &Claim, field: &'static str, why: String) -> ClaimsError {
    ClaimsError::Field {
        id: c.id.clone(),
        field,
        why,
    }
}

/// One claim's fields against each other and the paper's beds.
fn check(c: &Claim, paper: &PaperSetup) -> Result<(), ClaimsError> {
    let kinds: Vec<&str> = paper.bed.iter().map(|b| b.kind.as_str()).collect();
    match c.beds.as_slice() {
        [one] if kinds.contains(&one.as_str()) => {}
        [a, b] if a == "rp" && b == "fcc" => {}
        other => {
            return Err(field(
                c,
                "beds",
                format!("{other:?}: allowed [\"rp\"], [\"fcc\"] or [\"rp\", \"fcc\"]"),
            ))
        }
    }
    if c.kind.has_value() {
        let v = c
            .value
            .ok_or_else(|| field(c, "value", format!("required for kind {:?}", c.kind)))?;
        let p = c
            .precision
            .ok_or_else(|| field(c, "precision", format!("required for kind {:?}", c.kind)))?;
        if !v.is_finite() {
            return Err(field(c, "value", format!("{v}: must be finite")));
        }
        if !(p.is_finite() && p >= 0.0) {
            return Err(field(c, "precision", format!("{p}: allowed [0, inf)")));
        }
        if c.precision_why.is_none() {
            return Err(field(c, "precision_why", "required with precision".into()));
        }
    } else if c.value.is_some() || c.precision.is_some() {
        return Err(field(
            c,
            "value",
            format!("kind {:?} takes no value or precision", c.kind),
        ));
    }
    for (name, xs) in [("speeds_m_s", &c.speeds_m_s), ("angles_deg", &c.angles_deg)] {
        if let Some(x) = xs.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
            let name: &'static str = name;
            return Err(field(c, name, format!("{x}: allowed (0, inf)")));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The carried file parses, every id is unique, and the paper's set-up holds both beds.
    #[test]
    fn the_carried_claims_file_parses() {
        let c = Claims::parse(CLAIMS_TOML).unwrap();
        assert!(c.claim.len() >= 30, "{}", c.claim.len());
        assert_eq!(c.paper.bed.len(), 2);
        assert_eq!(c.get("rp-ejection-n0").unwrap().value, Some(43.0));
        assert_eq!(c.get("rp-restitution-a").unwrap().precision, Some(0.005));
        // The paper's digits: "≈ 0.60" keeps its zero, "≈ 43" none, "over 80" a bound.
        assert_eq!(
            c.get("rp-restitution-b").unwrap().paper_text(),
            "0.60 ± 0.005"
        );
        assert_eq!(c.get("rp-ejection-n0").unwrap().paper_text(), "43 ± 0.5");
        assert_eq!(
            c.get("fcc-theta-e-peak").unwrap().paper_text(),
            "more than 80"
        );
    }

    /// The figures' reference marks (`crate::draw::paper`) are the claims file's values.
    #[test]
    fn the_figures_constants_are_the_claims_files() {
        let c = Claims::carried();
        let v = |id: &str| c.get(id).unwrap().value.unwrap();
        assert_eq!(crate::draw::paper::RESTITUTION_A, v("rp-restitution-a"));
        assert_eq!(crate::draw::paper::RESTITUTION_B, v("rp-restitution-b"));
        assert_eq!(crate::draw::paper::EJECTION_N0_RP, v("rp-ejection-n0"));
        assert_eq!(crate::draw::paper::EJECTION_ZETA_RP, v("rp-ejection-zeta"));
        assert_eq!(crate::draw::paper::EJECTION_N0_FCC, v("fcc-ejection-n0"));
        assert_eq!(
            crate::draw::paper::EJECTION_ZETA_FCC,
            v("fcc-ejection-zeta")
        );
        assert_eq!(crate::draw::paper::THETA_E_RP_DEG, v("rp-theta-e-peak"));
        assert_eq!(
            crate::draw::paper::THETA_E_PEAK_FCC_MIN_DEG,
            v("fcc-theta-e-peak")
        );
        assert_eq!(crate::draw::paper::ENERGY_RATIO_R, v("rp-energy-ratio"));
        assert_eq!(crate::draw::paper::G1_ENERGY_SHARE_MIN, v("rp-g1-share"));
    }

    fn one_claim(body: &str) -> String {
        let paper = CLAIMS_TOML
            .split("# ---- Sect. 2.3: the beds ----")
            .next()
            .unwrap();
        format!("{paper}\n[[claim]]\n{body}")
    }

    /// A malformed claim is an error that names the claim and the field.
    #[test]
    fn a_malformed_claim_names_its_field() {
        let base = "id = \"x\"\nwhere = \"Sect. 1\"\nsays = \"s\"\nobservable = \"energy_ratio\"\nbeds = [\"rp\"]\n";
        let err = |body: &str| Claims::parse(&one_claim(body)).unwrap_err().to_string();
        let e = err(&format!(
            "{base}kind = \"value\"\nprecision = 0.1\nprecision_why = \"w\"\n"
        ));
        assert!(
            e.contains("claim `x`") && e.contains("field `value`"),
            "{e}"
        );
        let e = err(&format!(
            "{base}kind = \"value\"\nvalue = 1.0\nprecision = -1.0\nprecision_why = \"w\"\n"
        ));
        assert!(
            e.contains("field `precision`") && e.contains("allowed [0, inf)"),
            "{e}"
        );
        let e = err(&format!("{base}kind = \"positive\"\nvalue = 1.0\n"));
        assert!(
            e.contains("field `value`") && e.contains("takes no value"),
            "{e}"
        );
        let e = err(&format!(
            "{}kind = \"positive\"\n",
            base.replace("[\"rp\"]", "[\"hcp\"]")
        ));
        assert!(e.contains("field `beds`"), "{e}");
        // An unknown observable or field: toml's own message names it.
        let e = err(&format!(
            "{}kind = \"positive\"\n",
            base.replace("energy_ratio", "energy")
        ));
        assert!(e.contains("energy") && e.contains("observable"), "{e}");
        let e = err(&format!("{base}kind = \"positive\"\nspeed = 3\n"));
        assert!(e.contains("unknown field `speed`"), "{e}");
        // Two claims of one id.
        let twice = format!(
            "{}\n[[claim]]\n{base}kind = \"positive\"\n",
            one_claim(&format!("{base}kind = \"positive\"\n"))
        );
        let e = Claims::parse(&twice).unwrap_err().to_string();
        assert!(e.contains("field `id`") && e.contains("twice"), "{e}");
    }
}
