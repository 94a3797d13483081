//! `splash slurm JOB.toml`: an sbatch script that runs the sweep as a job array.
//!
//! Tested on a real SLURM (22.05, `tests/slurm_cluster.rs` with `scripts/slurm-local.sh`),
//! which showed what the script must do itself:
//!
//! - SLURM does not run a task again after it exits non-zero: `--requeue` only covers
//!   node failure and SLURM's own pre-emption. So when SIGUSR1 (the time-limit warning,
//!   or `scancel --batch --signal=USR1`) stopped splash (exit 3, checkpointed), the
//!   script requeues its own task with `scontrol requeue`, and the task resumes where
//!   it stopped once SLURM starts it again.
//! - `--signal=B:USR1` and `scancel --batch` signal only the batch shell, so splash runs
//!   as the shell's child (not `exec`'d) and the shell passes SIGUSR1 on. SIGTERM
//!   (`scancel`, the time limit itself, `scontrol requeue`, pre-emption) reaches every
//!   process of the task directly; the shell only keeps waiting for splash, so splash
//!   sees one SIGTERM, checkpoints and exits 3, and the task is not requeued by the
//!   script (a cancelled task stays cancelled).
//! - Without steps, plain `scancel --signal=USR1 JOB_TASK` is refused ("Job can not be
//!   altered now") and reaches nothing; `--batch` is needed.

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
# {n} tasks (task I runs shards I, I+{n}, I+2*{n}, ... of the plan, breadth-first
# across ensembles). Printed by
# `splash slurm`; submit with `sbatch THIS_FILE`.
#
# Every task writes only its own shards' files in the shared run directory (renamed
# into place within their directory) and holds a flock on locks/task-I-of-N.lock
# there, so a second copy of a task still running is refused (exit 2). On SIGUSR1 (sent by SLURM
# 120 s before the time limit, or by `scancel --batch --signal=USR1 JOBID_TASK`) splash
# stops after the impacts in flight (at most 4 s later), checkpoints and exits 3, and
# this script requeues its task: SLURM runs it again and it resumes where it stopped.
# On SIGTERM (`scancel`) splash checkpoints and exits 3 and the task stays cancelled;
# `scontrol requeue JOBID_TASK` (also of a failed or cancelled task) or submitting this
# script again resumes it, skipping finished shards. `--requeue` lets SLURM requeue
# tasks hit by node failure or pre-emption. Watch progress with: splash status {dir}
#SBATCH --job-name=splash-{name}
#SBATCH --array=0-{last}
#SBATCH --cpus-per-task={cpus}
#SBATCH --time={time}
#SBATCH --requeue
#SBATCH --signal=B:USR1@120
#SBATCH --open-mode=append
#SBATCH --output=splash-{name}-%A_%a.out
set -uo pipefail
task="${{SLURM_ARRAY_JOB_ID:-?}}_${{SLURM_ARRAY_TASK_ID:-?}}"
echo "splash-slurm: task $task (job ${{SLURM_JOB_ID:-?}}, restart ${{SLURM_RESTART_COUNT:-0}}) on $(hostname) at $(date -u +%FT%TZ)"
# Not exec'd: SIGUSR1 reaches only this shell, which passes it on.
{splash} run {job_path} --dir {dir} --threads "${{SLURM_CPUS_PER_TASK:-{cpus}}}" \
    --shard-index "$SLURM_ARRAY_TASK_ID" --shard-count {n} &
pid=$!
usr1=0
trap 'usr1=1; kill -USR1 "$pid" 2>/dev/null' USR1
trap ':' TERM INT # splash gets these itself; keep waiting for it
while :; do
    wait "$pid"
    rc=$?
    # A trapped signal ends `wait` early (status > 128): wait again while splash runs.
    if ((rc > 128)); then
        if kill -0 "$pid" 2>/dev/null; then continue; fi
        wait "$pid"
        r=$?
        ((r != 127)) && rc=$r
    fi
    break
done
if ((rc == 3 && usr1)); then
    echo "splash-slurm: stopped by SIGUSR1 and checkpointed; requeueing task $task (job $SLURM_JOB_ID)"
    if scontrol requeue "$SLURM_JOB_ID"; then
        exit 0
    fi
    echo "splash-slurm: scontrol requeue failed; resume with: scontrol requeue $task, or sbatch this script again" >&2
fi
exit "$rc"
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
