//! `splash slurm JOB.toml`: an sbatch script that runs the sweep as a job array.

use std::path::Path;

use crate::job::Job;

/// What the script asks of SLURM.
#[derive(Clone, Debug)]
pub struct SlurmOptions {
    /// Array tasks (default: one per shard, at most 1000).
    pub tasks: u32,
    /// CPUs per task, passed on as `--threads`.
    pub cpus_per_task: u32,
    /// `--time` of each task, `HH:MM:SS`.
    pub time: String,
}

fn quote(p: &Path) -> String {
    let s = p.display().to_string();
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// The sbatch script for `job`, run in `dir` by the binary `splash`.
pub fn script(job: &Job, job_path: &Path, dir: &Path, splash: &Path, o: &SlurmOptions) -> String {
    let plan = job.plan();
    let n = o.tasks.max(1);
    format!(
        r#"#!/bin/bash
# sbatch script for job `{name}`: {impacts} impacts in {shards} shards, as an array of
# {n} tasks (task I runs shards I, I+{n}, I+2*{n}, ... of the plan). Printed by
# `splash slurm`; submit with `sbatch THIS_FILE`.
#
# Every task writes only its own shards' files in the shared run directory. On SIGUSR1
# (sent 120 s before the time limit) splash stops after the impacts in flight (at most
# 4 s later), checkpoints and exits 3. Finished impacts are kept: submitting this script
# again (or `scontrol requeue` of the array) resumes every task where it stopped and
# skips finished shards. `--requeue` lets SLURM requeue tasks hit by node failure or
# preemption. Watch progress with: splash status {dir}
#SBATCH --job-name=splash-{name}
#SBATCH --array=0-{last}
#SBATCH --cpus-per-task={cpus}
#SBATCH --time={time}
#SBATCH --requeue
#SBATCH --signal=B:USR1@120
#SBATCH --output=splash-{name}-%A_%a.out
set -euo pipefail
exec {splash} run {job_path} --dir {dir} --threads "${{SLURM_CPUS_PER_TASK:-{cpus}}}" \
    --shard-index "$SLURM_ARRAY_TASK_ID" --shard-count {n}
"#,
        name = job.name,
        impacts = plan.impact_count(),
        shards = plan.shard_count(),
        last = n - 1,
        cpus = o.cpus_per_task,
        time = o.time,
        splash = quote(splash),
        job_path = quote(job_path),
        dir = quote(dir),
    )
}
