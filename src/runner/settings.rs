//! `RUN_DIR/settings.json`: what each `[[setting]]` of the job meant when its impacts
//! ran. The job file names only the overrides (an absent one is "this splash's
//! value"), so a splash whose default or reference changed would otherwise add impacts
//! of another model to a setting's ensemble on resume; the file is to the settings
//! what `mode.json` is to the job's mode.

use std::collections::BTreeMap;

use crate::impact::Shortcuts;
use crate::job::SweepPlan;
use crate::rundir::RunDir;
use crate::store::write_atomic;

use super::RunError;

/// The file's name in the run directory.
pub const SETTINGS_FILE: &str = "settings.json";

/// Writes `settings.json` for a plan with settings (adding any setting it lacks), or
/// refuses a run whose setting of a recorded name means something else, naming the
/// setting and each changed field; a plan without settings leaves the directory alone.
pub(super) fn pin(dir: &RunDir, plan: &SweepPlan) -> Result<(), RunError> {
    if plan.settings.is_empty() {
        return Ok(());
    }
    let path = dir.root.join(SETTINGS_FILE);
    let mut recorded: BTreeMap<String, Shortcuts> = match std::fs::read_to_string(&path) {
        Ok(text) => serde_json::from_str(&text).map_err(|e| {
            RunError::OtherSettings(format!(
                "{}: damaged settings record: {e}; nothing was changed",
                path.display()
            ))
        })?,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => BTreeMap::new(),
        Err(e) => return Err(RunError::io(format!("cannot read {}", path.display()))(e)),
    };
    let before = recorded.clone();
    for s in &plan.settings {
        match recorded.get(&s.name) {
            Some(was) if was != &s.shortcuts => {
                return Err(RunError::OtherSettings(format!(
                    "{}: setting `{}` ran with other model settings ({}); use another run \
                     directory (nothing was changed)",
                    path.display(),
                    s.name,
                    changes(was, &s.shortcuts).join(", ")
                )))
            }
            Some(_) => {}
            None => {
                recorded.insert(s.name.clone(), s.shortcuts.clone());
            }
        }
    }
    if recorded != before || !path.exists() {
        let mut text = serde_json::to_string_pretty(&recorded).expect("settings serialise");
        text.push('\n');
        write_atomic(&path, text.as_bytes())
            .map_err(RunError::io(format!("cannot write {}", path.display())))?;
    }
    Ok(())
}

/// `field: old in the run, new in this splash` for each field that differs.
fn changes(was: &Shortcuts, now: &Shortcuts) -> Vec<String> {
    let (old, new) = (
        serde_json::to_value(was).expect("settings serialise"),
        serde_json::to_value(now).expect("settings serialise"),
    );
    let (Some(old), Some(new)) = (old.as_object(), new.as_object()) else {
        return Vec::new();
    };
    let keys: std::collections::BTreeSet<&String> = old.keys().chain(new.keys()).collect();
    keys.into_iter()
        .filter(|k| old.get(*k) != new.get(*k))
        .map(|k| {
            let show = |v: Option<&serde_json::Value>| v.map_or("absent".into(), |v| v.to_string());
            format!(
                "{k}: {} in the run, {} in this splash",
                show(old.get(k)),
                show(new.get(k))
            )
        })
        .collect()
}
