//! Other runs whose beds measure a cause of a disagreement (the paper's grain count, a
//! turned lattice), given to `report --related`: a run directory, read and measured
//! now, or the `report.json` a report of such a run wrote (a published `results/`
//! folder), read as it was written, so that a run whose logs are gone still counts.

use std::path::Path;

use serde::Deserialize;

use super::claims::Claim;
use super::load::Loaded;
use super::measure::{measure, Measured, Reading};
use super::setup::Setup;
use crate::analyse::observables::Observables;
use crate::read::logs::Source;
use crate::report::{observables_of, LoadOptions};
use crate::BadInput;

/// One related run: where it comes from, its beds, and how its claims are measured.
pub struct Related {
    /// The run directory, or the report file and the run it reports.
    source: String,
    beds: Vec<RelatedBed>,
    measures: Measures,
}

/// What a cause names of a related run's bed.
#[derive(Deserialize)]
struct RelatedBed {
    name: String,
    kind: String,
    grains: Option<u64>,
    layers: Option<u64>,
    volume_fraction: Option<f64>,
}

enum Measures {
    /// The run's logs, analysed now, measured in the report's own reading.
    Logs {
        setup: Box<Setup>,
        loaded: Box<Loaded>,
        observables: Box<Observables>,
    },
    /// The claims as a report of the run evaluated them (its `ours`).
    Published(Vec<PublishedClaim>),
}

/// The part of a `report.json` a related run needs: its source, beds and claims.
#[derive(Deserialize)]
struct PublishedReport {
    source: String,
    setup: PublishedSetup,
    claims: Vec<PublishedClaim>,
}

#[derive(Deserialize)]
struct PublishedSetup {
    beds: Vec<RelatedBed>,
}

#[derive(Deserialize)]
struct PublishedClaim {
    claim: PublishedId,
    outcome: PublishedOutcome,
}

#[derive(Deserialize)]
struct PublishedId {
    id: String,
}

/// `evaluate::Outcome` as serialised: the report's own reading, or why there is none.
#[derive(Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
enum PublishedOutcome {
    NotComparable {
        reason: String,
    },
    NotCompared {
        reason: String,
        ours: Option<Measured>,
    },
    NotMeasured {
        reason: String,
    },
    Evaluated {
        ours: Measured,
    },
}

impl Related {
    /// The related run at `path`: a run directory, or a report's `report.json`.
    pub fn read(path: &Path, salvage: bool) -> Result<Related, BadInput> {
        if path.is_dir() {
            return Related::of_logs(path, salvage);
        }
        let text = std::fs::read_to_string(path).map_err(|e| {
            BadInput(format!(
                "{}: cannot read the related report: {e}",
                path.display()
            ))
        })?;
        let r: PublishedReport = serde_json::from_str(&text).map_err(|e| {
            BadInput(format!(
                "{}: not a report.json of `splash-tools report` ({e})",
                path.display()
            ))
        })?;
        Ok(Related {
            source: format!("{} (the report of {})", path.display(), r.source),
            beds: r.setup.beds,
            measures: Measures::Published(r.claims),
        })
    }

    /// A run directory's logs, read at their logged threshold.
    fn of_logs(dir: &Path, salvage: bool) -> Result<Related, BadInput> {
        let load = LoadOptions {
            salvage,
            ..LoadOptions::default()
        };
        let (loaded, observables) = observables_of(&Source::RunDir(dir.to_path_buf()), &load)?;
        let setup = Setup::of(&loaded);
        let beds = setup
            .beds
            .iter()
            .map(|b| RelatedBed {
                name: b.name.clone(),
                kind: b.kind.clone(),
                grains: b.grains,
                layers: b.layers,
                volume_fraction: b.volume_fraction,
            })
            .collect();
        Ok(Related {
            source: loaded.source.clone(),
            beds,
            measures: Measures::Logs {
                setup: Box::new(setup),
                loaded: Box::new(loaded),
                observables: Box::new(observables),
            },
        })
    }

    /// Whether this run has a bed of `kind` holding one of `grains` grains.
    pub fn has_bed_of(&self, kind: &str, grains: &[u64]) -> bool {
        self.beds
            .iter()
            .any(|b| b.kind == kind && b.grains.is_some_and(|g| grains.contains(&g)))
    }

    /// The claim measured on this run's bed of the claim's kind, in the report's own
    /// reading: `Ok` with the value where the bed has the claim's speeds and angles,
    /// `Err` saying why not otherwise (each naming the run and its bed); `None` for a
    /// claim on two kinds of bed or on a kind this run lacks.
    pub fn measures(&self, c: &Claim) -> Option<Result<String, String>> {
        let [kind] = c.beds.as_slice() else {
            return None;
        };
        let bed = self.beds.iter().find(|b| &b.kind == kind)?;
        let value = self.value_of(c, &bed.name).map(|m| {
            format!(
                "{}{}",
                super::against::number(m.value, m.stderr),
                if m.resolution > 0.0 {
                    format!(" ± {} (bins)", m.resolution)
                } else {
                    String::new()
                }
            )
        });
        let text = |what: &str| {
            format!(
                "{}, bed `{}` ({} grains{}, packing fraction {}): {what}",
                self.source,
                bed.name,
                bed.grains.map_or("?".into(), |g| g.to_string()),
                bed.layers
                    .map_or(String::new(), |l| format!(" in {l} layers")),
                bed.volume_fraction
                    .map_or("?".into(), |v| format!("{v:.3}")),
            )
        };
        Some(match value {
            Ok(v) => Ok(text(&v)),
            Err(why) => Err(text(&format!("not measured there ({why})"))),
        })
    }

    /// The claim's value on bed `bed`, or why it has none.
    fn value_of(&self, c: &Claim, bed: &str) -> Result<Measured, String> {
        match &self.measures {
            Measures::Logs {
                setup,
                loaded,
                observables,
            } => {
                let views = super::views(loaded, observables, &[]);
                let r = Reading::primary(c.observable);
                super::evaluate::missing_settings(c, bed, &views)
                    .and_then(|()| measure(c, &[bed], setup, &views, &r))
            }
            Measures::Published(claims) => {
                let Some(p) = claims.iter().find(|p| p.claim.id == c.id) else {
                    return Err("that report has no such claim".into());
                };
                match &p.outcome {
                    PublishedOutcome::Evaluated { ours }
                    | PublishedOutcome::NotCompared {
                        ours: Some(ours), ..
                    } => Ok(ours.clone()),
                    PublishedOutcome::NotCompared { reason, .. }
                    | PublishedOutcome::NotComparable { reason }
                    | PublishedOutcome::NotMeasured { reason } => Err(reason.clone()),
                }
            }
        }
    }
}
