//! `splash-tools export RUN_DIR --out DIR`: the logs as two zstd-compressed CSV tables,
//! for analysis in pandas or R without the MCAP files.
//!
//! - [`EJECTIONS_FILE`]: one row per ejected grain ([`EJECTION_COLUMNS`]);
//! - [`IMPACTS_FILE`]: one row per impact ([`IMPACT_COLUMNS`]).
//!
//! Every value comes from the logged records and trajectories through
//! [`analyze_logged`], the function `replay` and `report` use (timing groups, e_R,
//! energies, the incident grain's second landing). Column names carry their units;
//! floats are written in Rust's shortest round-trip form, so a parser reads back the
//! logged f64 bit for bit; a missing value (the rebound of a trapped grain) is an empty
//! field. Rows follow the shards in plan order and the impacts in shard order, so the
//! same logs give the same CSV text, and the same compressed bytes for a given zstd
//! library. The last two columns, the impact's wall and CPU seconds on the machine
//! that ran it, are not in the logs (they differ from machine to machine): they come
//! from the shard's checkpoint beside its log, where it records them, and are empty
//! otherwise.

use std::fmt::Display;
use std::io::Write;
use std::path::{Path, PathBuf};

use splash_format::checkpoint::{Checkpoint, ImpactDone};
use splash_format::log::LoggedImpact;
use splash_format::record::ImpactRecord;

use crate::analyse::impact::{analyze_logged, ImpactAnalysis};
use crate::read::job::{bed_kind, job_meta, Physics};
use crate::read::logs::{for_each_impact, ShardInfo, ShardState, Source};
use crate::{BadInput, ToolError};

/// The per-grain table, in the output folder.
pub const EJECTIONS_FILE: &str = "ejections.csv.zst";
/// The per-impact table, in the output folder.
pub const IMPACTS_FILE: &str = "impacts.csv.zst";
/// zstd level of both tables: they are written once and read many times.
const ZSTD_LEVEL: i32 = 19;

/// The identity columns that start a row of both tables.
const IDENTITY: [&str; 7] = [
    "ensemble",
    "bed",
    "bed_kind",
    "v_i_m_s",
    "theta_i_deg",
    "impact_index",
    "seed",
];

/// Columns of [`EJECTIONS_FILE`]: the impact's identity, then the grain's crossing of
/// z_th (time since launch, centre position, velocity), its ejection angle theta_E
/// (paper Eq. 6) and timing group (G1, G2, G3: thirds of the period from the first
/// contact to the last ejection, [`splash_format::record::timing_groups`]).
pub const EJECTION_COLUMNS: [&str; 17] = [
    IDENTITY[0],
    IDENTITY[1],
    IDENTITY[2],
    IDENTITY[3],
    IDENTITY[4],
    IDENTITY[5],
    IDENTITY[6],
    "grain",
    "time_s",
    "x_m",
    "y_m",
    "z_m",
    "vx_m_s",
    "vy_m_s",
    "vz_m_s",
    "theta_e_deg",
    "group",
];

/// Columns of [`IMPACTS_FILE`]: the identity; the set-up (collision point, bed top
/// z_b, mean surface, ejection threshold z_th, capture height, contact time t_c, the
/// incident grain's start state and id); the first contact; the outcome (`rebound` or
/// `trapped`) with the rebound crossing, e_R = |V_R| / V_I and when the incident grain
/// landed again, from the trajectories ([`crate::analyse::landing`]); the ejected count in all
/// and per group, the mean theta_E and the ejection period; the energies (E_I = m V_I^2
/// / 2; E_b = E_I (1 - e_R^2), empty when trapped; E_E as the exact sum of m |V_E|^2 /
/// 2 and as the paper's m n mean(|V_E|)^2 / 2, in all and per group); the stop rule,
/// simulated end time, steps, mean integrated grains and grains that left the box;
/// the cost, from the shard's checkpoint (`wall_s`, `cpu_s`; see the module doc).
pub const IMPACT_COLUMNS: [&str; 56] = [
    IDENTITY[0],
    IDENTITY[1],
    IDENTITY[2],
    IDENTITY[3],
    IDENTITY[4],
    IDENTITY[5],
    IDENTITY[6],
    "collision_x_m",
    "collision_y_m",
    "z_b_m",
    "surface_m",
    "z_th_m",
    "capture_height_m",
    "t_c_s",
    "start_x_m",
    "start_y_m",
    "start_z_m",
    "start_vx_m_s",
    "start_vy_m_s",
    "start_vz_m_s",
    "incident_grain",
    "first_contact_s",
    "outcome",
    "rebound_time_s",
    "rebound_x_m",
    "rebound_y_m",
    "rebound_z_m",
    "rebound_vx_m_s",
    "rebound_vy_m_s",
    "rebound_vz_m_s",
    "e_r",
    "incident_lands_again_s",
    "n_ejected",
    "n_g1",
    "n_g2",
    "n_g3",
    "theta_e_mean_deg",
    "ejection_start_s",
    "ejection_end_s",
    "e_i_j",
    "e_b_j",
    "e_e_exact_j",
    "e_e_paper_j",
    "e_e_g1_exact_j",
    "e_e_g2_exact_j",
    "e_e_g3_exact_j",
    "e_e_g1_paper_j",
    "e_e_g2_paper_j",
    "e_e_g3_paper_j",
    "stop_rule",
    "end_time_s",
    "steps",
    "mean_active_grains",
    "grains_left",
    "wall_s",
    "cpu_s",
];

/// What an export wrote.
#[derive(Debug)]
pub struct ExportOutput {
    /// The two tables, ejections first.
    pub files: Vec<PathBuf>,
    pub impacts: usize,
    pub ejections: usize,
    /// The shards read; partial or missing ones make the export a partial sweep's.
    pub shards: Vec<ShardInfo>,
}

impl ExportOutput {
    /// Shards of the plan not (yet) finished: partial or missing logs.
    pub fn unfinished_shards(&self) -> usize {
        self.shards
            .iter()
            .filter(|s| matches!(s.state, ShardState::Partial | ShardState::Missing))
            .count()
    }
}

/// One CSV line under construction: fields joined by commas, no quoting (no value
/// holds a comma, a quote or a line break: bed names are letters, digits, `_`, `-`).
struct Line {
    text: String,
    fields: usize,
}

impl Line {
    fn new() -> Line {
        Line {
            text: String::new(),
            fields: 0,
        }
    }

    fn put(&mut self, v: impl Display) -> &mut Line {
        if self.fields > 0 {
            self.text.push(',');
        }
        self.fields += 1;
        use std::fmt::Write as _;
        let _ = write!(self.text, "{v}");
        self
    }

    /// An empty field for `None`.
    fn opt(&mut self, v: Option<impl Display>) -> &mut Line {
        match v {
            Some(v) => self.put(v),
            None => self.put(""),
        }
    }

    fn all(&mut self, vs: impl IntoIterator<Item = f64>) -> &mut Line {
        for v in vs {
            self.put(v);
        }
        self
    }
}

/// A table being compressed: the header, then one line per row.
struct Table {
    columns: usize,
    rows: usize,
    encoder: zstd::stream::write::Encoder<'static, Vec<u8>>,
}

impl Table {
    fn new(header: &[&str]) -> std::io::Result<Table> {
        let mut encoder = zstd::stream::write::Encoder::new(Vec::new(), ZSTD_LEVEL)?;
        encoder.include_checksum(true)?;
        let mut t = Table {
            columns: header.len(),
            rows: 0,
            encoder,
        };
        let mut line = Line::new();
        for h in header {
            line.put(h);
        }
        t.write(line)?;
        t.rows = 0;
        Ok(t)
    }

    fn write(&mut self, mut line: Line) -> std::io::Result<()> {
        assert_eq!(line.fields, self.columns, "a row of the wrong width");
        line.text.push('\n');
        self.rows += 1;
        self.encoder.write_all(line.text.as_bytes())
    }

    fn finish(self) -> std::io::Result<Vec<u8>> {
        self.encoder.finish()
    }
}

/// The identity fields of `a` (its ensemble id is [`splash_format::rundir::ensemble_id`]).
fn identity(line: &mut Line, a: &ImpactAnalysis, kind: &str) {
    line.put(splash_format::rundir::ensemble_id(
        &a.bed,
        a.speed_m_s,
        a.angle_deg,
    ))
    .put(&a.bed)
    .put(kind)
    .put(a.speed_m_s)
    .put(a.angle_deg)
    .put(a.impact_index)
    .put(a.seed);
}

fn ejection_lines(a: &ImpactAnalysis, kind: &str) -> Vec<Line> {
    a.ejecta
        .iter()
        .map(|e| {
            let mut line = Line::new();
            identity(&mut line, a, kind);
            line.put(e.grain)
                .put(e.time_s)
                .all(e.position_m)
                .all(e.velocity_m_s)
                .put(e.theta_e_deg)
                .put(format_args!("G{}", e.group));
            line
        })
        .collect()
}

/// Set-up and first contact.
fn setup_fields(line: &mut Line, r: &ImpactRecord) {
    let s = &r.setup;
    line.all(s.collision_point)
        .all([s.z_b, s.surface, s.z_th, s.capture_height, s.t_c])
        .all(s.start_position)
        .all(s.start_velocity)
        .put(s.incident_grain)
        .opt(r.impact_time);
}

/// Rebound or trapped, the rebound crossing and e_R.
fn outcome_fields(line: &mut Line, r: &ImpactRecord, a: &ImpactAnalysis) {
    match &r.rebound {
        Some(c) => {
            line.put("rebound")
                .put(c.time)
                .all(c.position)
                .all(c.velocity);
        }
        None => {
            line.put("trapped");
            for _ in 0..7 {
                line.put("");
            }
        }
    }
    line.opt(a.e_r).opt(a.incident_lands_again_s);
}

/// Counts, angle, period and energies.
fn ejecta_fields(line: &mut Line, a: &ImpactAnalysis, mass: f64) {
    let g = &a.groups;
    line.put(a.ejecta.len())
        .put(g[0].count)
        .put(g[1].count)
        .put(g[2].count)
        .opt(a.theta_e_mean_deg)
        .opt(a.ejection_period_s.map(|p| p[0]))
        .opt(a.ejection_period_s.map(|p| p[1]));
    let e_i = 0.5 * mass * a.speed_m_s * a.speed_m_s;
    line.put(e_i)
        .opt(a.e_r.map(|e| e_i * (1.0 - e * e)))
        .put(a.energy_exact_j)
        .put(a.energy_paper_j)
        .all(g.iter().map(|g| g.energy_exact_j))
        .all(g.iter().map(|g| g.energy_paper_j));
}

fn impact_line(
    li: &LoggedImpact,
    a: &ImpactAnalysis,
    kind: &str,
    mass: f64,
    cost: Option<&ImpactDone>,
) -> Line {
    let r = &li.record;
    let mut line = Line::new();
    identity(&mut line, a, kind);
    setup_fields(&mut line, r);
    outcome_fields(&mut line, r, a);
    ejecta_fields(&mut line, a, mass);
    let stop = serde_json::to_value(r.stop_rule).expect("a stop rule serialises");
    line.put(stop.as_str().unwrap_or("?"))
        .put(r.end_time)
        .put(r.steps)
        .put(r.mean_active_grains)
        .put(r.grains_left)
        .opt(cost.and_then(|c| c.wall_seconds))
        .opt(cost.and_then(|c| c.cpu_seconds));
    line
}

/// The costs of a shard's impacts, read from the checkpoint beside its log (`.ckpt`
/// for `.mcap` and `.mcap.partial`), one shard at a time. A log without a readable
/// checkpoint has no costs: they are not part of the data, and a copied or damaged
/// checkpoint must not stop the export of the logs.
#[derive(Default)]
struct Costs {
    log: PathBuf,
    checkpoint: Option<Checkpoint>,
}

impl Costs {
    /// The checkpoint entry of `li`, read from the checkpoint of the log at `path`.
    fn of(&mut self, path: &Path, li: &LoggedImpact) -> Option<&ImpactDone> {
        if self.log != path {
            self.log = path.to_path_buf();
            let ckpt = splash_format::rundir::checkpoint_beside(path);
            self.checkpoint = Checkpoint::read(&ckpt).ok().flatten();
        }
        let s = &li.record.setup;
        self.checkpoint
            .as_ref()?
            .done
            .iter()
            .find(|d| d.index == s.impact_index && d.seed == s.seed)
    }
}

/// Both tables as they fill, impact by impact.
struct Tables {
    ejections: Table,
    impacts: Table,
    costs: Costs,
    /// The compressor's failure, which stops the reading (an output error, not the
    /// input's).
    failed: Option<std::io::Error>,
}

impl Tables {
    fn new() -> std::io::Result<Tables> {
        Ok(Tables {
            ejections: Table::new(&EJECTION_COLUMNS)?,
            impacts: Table::new(&IMPACT_COLUMNS)?,
            costs: Costs::default(),
            failed: None,
        })
    }

    fn add(&mut self, path: &Path, li: &LoggedImpact) -> Result<(), BadInput> {
        let meta = job_meta(path, li)?;
        let p = Physics::of_log(path, &meta)?;
        let a = analyze_logged(&li.record, &li.frames, &p);
        let kind = bed_kind(&meta.job, &a.bed);
        let line = impact_line(li, &a, &kind, p.mass_kg, self.costs.of(path, li));
        let written = ejection_lines(&a, &kind)
            .into_iter()
            .try_for_each(|line| self.ejections.write(line))
            .and_then(|()| self.impacts.write(line));
        written.map_err(|e| {
            let stop = BadInput(format!("compressing the tables: {e}"));
            self.failed = Some(e);
            stop
        })
    }
}

/// Reads every impact of `source` (a run directory's finished and `.partial` logs, or
/// MCAP files; `salvage` as in `report`) and writes both tables into `out`, creating
/// it. Each file is written atomically: a reader sees the old table or the new one.
pub fn export(source: &Source, salvage: bool, out: &Path) -> Result<ExportOutput, ToolError> {
    let output = |path: &Path| {
        let path = path.to_path_buf();
        move |e| ToolError::write(&path, e)
    };
    let mut tables = Tables::new().map_err(output(out))?;
    let read = for_each_impact(source, salvage, |path, li| tables.add(path, &li));
    if let Some(e) = tables.failed.take() {
        return Err(output(out)(e));
    }
    let (shards, _) = read?;
    std::fs::create_dir_all(out).map_err(output(out))?;
    let (impacts, ejections) = (tables.impacts.rows, tables.ejections.rows);
    let mut files = Vec::new();
    for (name, table) in [
        (EJECTIONS_FILE, tables.ejections),
        (IMPACTS_FILE, tables.impacts),
    ] {
        let path = out.join(name);
        let bytes = table.finish().map_err(output(&path))?;
        splash_format::store::write_atomic(&path, &bytes).map_err(output(&path))?;
        files.push(path);
    }
    Ok(ExportOutput {
        files,
        impacts,
        ejections,
        shards,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analyse::impact::analyze;
    use crate::analyse::impact::tests_support::hand_made;

    fn logged(record: ImpactRecord) -> LoggedImpact {
        LoggedImpact {
            record,
            frames: Vec::new(),
            sample_interval: 5e-4,
            job_meta: serde_json::Value::Null,
        }
    }

    fn fields(line: &Line) -> Vec<&str> {
        line.text.split(',').collect()
    }

    #[test]
    fn a_rebound_and_a_trapped_impact_fill_every_column() {
        let m = 1e-4;
        let li = logged(hand_made());
        let a = analyze(&li.record, m);
        let line = impact_line(&li, &a, "rp", m, None);
        assert_eq!(line.fields, IMPACT_COLUMNS.len());
        let at = |name: &str| IMPACT_COLUMNS.iter().position(|c| *c == name).unwrap();
        let f = fields(&line);
        assert_eq!(f[at("ensemble")], "rp_v10_a90");
        assert_eq!(f[at("outcome")], "rebound");
        assert_eq!(f[at("e_r")], "0.5");
        // E_I = m 10^2 / 2 = 0.005 J; E_b = E_I (1 - 0.25).
        assert_eq!(f[at("e_i_j")], "0.005");
        assert_eq!(f[at("e_b_j")], (0.005f64 * 0.75).to_string());
        assert_eq!(f[at("n_g1")], "2");
        assert_eq!(f[at("stop_rule")], "settled");

        let mut trapped = hand_made();
        trapped.rebound = None;
        let li = logged(trapped);
        let a = analyze(&li.record, m);
        let line = impact_line(&li, &a, "rp", m, None);
        assert_eq!(line.fields, IMPACT_COLUMNS.len());
        let f = fields(&line);
        assert_eq!(f[at("outcome")], "trapped");
        for empty in [
            "rebound_time_s",
            "rebound_vz_m_s",
            "e_r",
            "incident_lands_again_s",
            "e_b_j",
            "wall_s",
            "cpu_s",
        ] {
            assert_eq!(f[at(empty)], "", "{empty}");
        }
        let rows = ejection_lines(&a, "rp");
        assert_eq!(rows.len(), 5);
        assert!(rows.iter().all(|l| l.fields == EJECTION_COLUMNS.len()));
        assert_eq!(fields(&rows[2])[16], "G2");
    }
}
