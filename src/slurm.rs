//! Cluster sweeps on Slurm: the `reproduce` plan as an ordinary Slurm job array, one task per
//! run, each running the same engine path as `polytap run` in its own run directory, plus a
//! dependent job that collects. We do not schedule anything ourselves.
//!
//! ```text
//! DIR/sweep.json               the plan (as reproduce writes it)
//! DIR/slurm/tasks.tsv          task index → run name, scene file, run directory
//! DIR/slurm/scenes/<name>.toml the resolved scene of each run
//! DIR/slurm/task.sh            one array task: skip if done, resume if started, else start;
//!                              always with --max-wall, so it stops cleanly at a checkpoint
//! DIR/slurm/sweep.sbatch       the array job (--array=0-(n-1), --time, --partition, ...)
//! DIR/slurm/collect.sbatch     the dependent job (afterok on the array): polytap collect
//!                              --resubmit, which resubmits unfinished tasks (runs longer than
//!                              the queue's limit continue over several jobs, bit-exactly) or,
//!                              once every run is done, writes figures and summary
//! DIR/slurm/logs/              Slurm's output files
//! DIR/runs/<name>/             the run directories
//! ```
//!
//! A task that reaches its wall-time limit exits 0 after writing its checkpoint (so the
//! `afterok` dependency holds) and records nothing else: whether a run is finished is read
//! from its own `run.json`. A task that fails exits 1, which keeps the collect job from
//! running; `polytap collect DIR` then shows the error.

use crate::reproduce::{self, plan};
use crate::rundir::{self, RunError, RunStatus};
use crate::sweep::Job;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// How to submit.
#[derive(Clone, Debug)]
pub struct SlurmOptions {
    pub preset: String,
    pub sweep: crate::reproduce::SweepChoice,
    pub partition: Option<String>,
    pub account: Option<String>,
    /// Slurm's --time per task.
    pub time: Duration,
    /// The wall-time limit a task stops itself at (default: --time minus 10 %, at least 60 s
    /// less, at least 10 s).
    pub max_wall: Option<Duration>,
    pub cpus_per_task: u32,
    /// The polytap binary the tasks run (default: this one).
    pub binary: PathBuf,
}

/// `HH:MM:SS`, `MM:SS`, `D-HH:MM:SS` or minutes, as Slurm takes them.
pub fn parse_slurm_time(s: &str) -> Result<Duration, String> {
    let bad = || {
        format!(
            "--time {s:?} is not a Slurm time (allowed: HH:MM:SS, MM:SS, D-HH:MM:SS or minutes)"
        )
    };
    let (days, rest) = match s.split_once('-') {
        Some((d, r)) => (d.parse::<u64>().map_err(|_| bad())?, r),
        None => (0, s),
    };
    let parts: Vec<u64> = rest
        .split(':')
        .map(|p| p.parse::<u64>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad())?;
    let secs = match parts.as_slice() {
        [m] if days == 0 => m * 60,
        [h, m, s] => h * 3600 + m * 60 + s,
        [m, s] if days == 0 => m * 60 + s,
        [h] => h * 3600,
        [h, m] => h * 3600 + m * 60,
        _ => return Err(bad()),
    };
    let total = days * 86400 + secs;
    if total == 0 {
        return Err(bad());
    }
    Ok(Duration::from_secs(total))
}

fn slurm_time(d: Duration) -> String {
    let s = d.as_secs();
    format!("{:02}:{:02}:{:02}", s / 3600, (s / 60) % 60, s % 60)
}

fn default_max_wall(time: Duration) -> Duration {
    let t = time.as_secs();
    Duration::from_secs(
        (t - (t / 10).max(60).min(t.saturating_sub(10)))
            .max(10)
            .min(t),
    )
}

fn q(p: &Path) -> String {
    // Single-quote for bash.
    format!("'{}'", p.display().to_string().replace('\'', r"'\''"))
}

/// The jobs of the sweep (with the particle override applied).
pub fn jobs(o: &SlurmOptions, out: &Path) -> Result<Vec<Job>, String> {
    let out = &std::path::absolute(out).map_err(|e| format!("{}: {e}", out.display()))?;
    plan(&o.preset, &o.sweep, out)
}

/// Write the sweep's files into `out` (see the module docs); the array size.
///
/// Long: it writes the sweep's files one after another (plan, tasks, scripts, README); each
/// block is one file.
pub fn write_sweep(o: &SlurmOptions, out: &Path) -> Result<usize, String> {
    let jobs = jobs(o, out)?;
    reproduce::check_existing(&o.preset, &jobs, out)?;
    let sl = out.join("slurm");
    for d in [sl.join("scenes"), sl.join("logs"), out.join("runs")] {
        std::fs::create_dir_all(&d).map_err(|e| format!("cannot create {}: {e}", d.display()))?;
    }
    crate::sweep::Manifest::of(&o.preset, &jobs).write(out)?;
    let out_abs = std::fs::canonicalize(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut tasks = String::new();
    for (i, j) in jobs.iter().enumerate() {
        let scene_path = sl.join("scenes").join(format!("{}.toml", j.name));
        std::fs::write(&scene_path, j.scene.to_toml())
            .map_err(|e| format!("cannot write {}: {e}", scene_path.display()))?;
        let _ = writeln!(
            tasks,
            "{i}\t{}\t{}\t{}",
            j.name,
            out_abs
                .join("slurm/scenes")
                .join(format!("{}.toml", j.name))
                .display(),
            out_abs.join("runs").join(&j.name).display()
        );
    }
    std::fs::write(sl.join("tasks.tsv"), tasks)
        .map_err(|e| format!("cannot write tasks.tsv: {e}"))?;
    let max_wall = o.max_wall.unwrap_or_else(|| default_max_wall(o.time));
    let bin = std::fs::canonicalize(&o.binary).unwrap_or(o.binary.clone());
    let task = format!(
        r#"#!/usr/bin/env bash
# One array task of a polytap sweep: run (or resume) the run of line $SLURM_ARRAY_TASK_ID of
# tasks.tsv, stopping cleanly with a checkpoint before {max} s of wall time. Exit 0 when the
# run is finished or stopped at the limit (polytap collect resubmits it), 1 when it failed.
set -u
POLYTAP={bin}
TASKS={tasks}
id=${{SLURM_ARRAY_TASK_ID:?not inside a Slurm array task}}
line=$(awk -F'\t' -v id="$id" '$1 == id' "$TASKS")
[ -n "$line" ] || {{ echo "task $id: not in $TASKS" >&2; exit 1; }}
name=$(printf '%s' "$line" | cut -f2)
scene=$(printf '%s' "$line" | cut -f3)
dir=$(printf '%s' "$line" | cut -f4)
if "$POLYTAP" status "$dir" >/dev/null 2>&1; then
    echo "task $id ($name): already done"; exit 0
fi
if [ -f "$dir/scene.toml" ]; then
    "$POLYTAP" run --resume "$dir" --max-wall {max}s --quiet
else
    "$POLYTAP" run --scene "$scene" --out "$dir" --max-wall {max}s --quiet
fi
rc=$?
case $rc in
    0) echo "task $id ($name): finished" ;;
    4) echo "task $id ($name): stopped at the wall-time limit with a checkpoint; collect resubmits it"; rc=0 ;;
    *) echo "task $id ($name): failed (exit $rc)" >&2 ;;
esac
exit $rc
"#,
        max = max_wall.as_secs(),
        bin = q(&bin),
        tasks = q(&out_abs.join("slurm/tasks.tsv")),
    );
    write_script(&sl.join("task.sh"), &task)?;
    let mut header = format!(
        "#!/usr/bin/env bash\n#SBATCH --job-name=polytap\n#SBATCH --time={}\n#SBATCH --cpus-per-task={}\n",
        slurm_time(o.time),
        o.cpus_per_task
    );
    if let Some(p) = &o.partition {
        let _ = writeln!(header, "#SBATCH --partition={p}");
    }
    if let Some(a) = &o.account {
        let _ = writeln!(header, "#SBATCH --account={a}");
    }
    let sweep = format!(
        "{header}#SBATCH --array=0-{last}\n#SBATCH --output={logs}/task_%A_%a.out\n# A polytap sweep: {n} runs of preset {preset}. Submit with sbatch, or `polytap slurm --submit`.\nexec bash {task}\n",
        last = jobs.len() - 1,
        logs = out_abs.join("slurm/logs").display(),
        n = jobs.len(),
        preset = o.preset,
        task = q(&out_abs.join("slurm/task.sh")),
    );
    write_script(&sl.join("sweep.sbatch"), &sweep)?;
    let collect = format!(
        "{header}#SBATCH --output={logs}/collect_%j.out\n# After the array: resubmit unfinished runs, or write figures and summary when all are done.\nexec {bin} collect {dir} --resubmit\n",
        logs = out_abs.join("slurm/logs").display(),
        bin = q(&bin),
        dir = q(&out_abs),
    );
    write_script(&sl.join("collect.sbatch"), &collect)?;
    Ok(jobs.len())
}

fn write_script(p: &Path, text: &str) -> Result<(), String> {
    std::fs::write(p, text).map_err(|e| format!("cannot write {}: {e}", p.display()))?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let _ = std::fs::set_permissions(p, std::fs::Permissions::from_mode(0o755));
    }
    Ok(())
}

/// `sbatch --parsable ARGS`: the job id, or an error saying what went wrong and that nothing
/// computed is lost.
pub fn sbatch(args: &[String]) -> Result<String, String> {
    let out = Command::new("sbatch").arg("--parsable").args(args).output().map_err(|e| {
        format!("cannot run sbatch ({e}); is Slurm installed and on PATH? Nothing was submitted; the sweep files are in place — submit them later with sbatch")
    })?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr).trim().to_string();
        return Err(format!(
            "sbatch refused the job: {err}. Nothing was submitted and nothing computed is lost; fix the options and submit again"
        ));
    }
    let id = String::from_utf8_lossy(&out.stdout)
        .trim()
        .split(';')
        .next()
        .unwrap_or("")
        .to_string();
    if id.is_empty() {
        return Err("sbatch printed no job id".into());
    }
    Ok(id)
}

/// Submit the array (all tasks, or only `tasks`) and the dependent collect job.
pub fn submit(out: &Path, tasks: Option<&[usize]>) -> Result<(String, String), String> {
    let sl = out.join("slurm");
    let mut args = Vec::new();
    if let Some(t) = tasks {
        let list: Vec<String> = t.iter().map(|i| i.to_string()).collect();
        args.push(format!("--array={}", list.join(",")));
    }
    args.push(sl.join("sweep.sbatch").display().to_string());
    let array = sbatch(&args)?;
    let collect = sbatch(&[
        format!("--dependency=afterok:{array}"),
        sl.join("collect.sbatch").display().to_string(),
    ])?;
    Ok((array, collect))
}

/// One run's status line for `polytap collect`.
#[derive(Clone, Debug)]
pub struct RunLine {
    pub task: usize,
    pub name: String,
    pub status: RunStatus,
}

/// The runs of a sweep directory (from its tasks.tsv, or its sweep.json and runs/).
pub fn runs_of(out: &Path) -> Result<Vec<RunLine>, String> {
    let tasks = out.join("slurm/tasks.tsv");
    let mut lines = Vec::new();
    if let Some(t) = crate::bounded::read_string(&tasks, crate::bounded::Kind::Tasks)
        .map_err(|e| e.to_string())?
    {
        for l in t.lines() {
            let f: Vec<&str> = l.split('\t').collect();
            if f.len() == 4 {
                let task = f[0]
                    .parse()
                    .map_err(|_| format!("{}: bad line {l:?}", tasks.display()))?;
                lines.push(RunLine {
                    task,
                    name: f[1].into(),
                    status: rundir::info::planned_status(Path::new(f[3])),
                });
            }
        }
        return Ok(lines);
    }
    let plan = crate::sweep::Manifest::read(out)?.ok_or_else(|| {
        format!(
            "{} is not a sweep directory (no slurm/tasks.tsv or sweep.json)",
            out.display()
        )
    })?;
    for (i, r) in plan.runs.iter().enumerate() {
        let name = r.name.clone();
        lines.push(RunLine {
            task: i,
            status: rundir::info::planned_status(&out.join("runs").join(&name)),
            name,
        });
    }
    Ok(lines)
}

/// What `collect` found.
#[derive(Debug)]
pub enum Collected {
    /// Every run is done; figures and summary were written.
    Merged { figures: usize },
    /// Some runs are not finished (and none failed).
    Unfinished { tasks: Vec<usize> },
    /// Some runs failed.
    Failed,
}

/// Print the status of every run; when all are done write figures and summary; with
/// `resubmit`, submit the unfinished tasks again (and a new collect job after them).
pub fn collect(out: &Path, resubmit: bool) -> Result<Collected, RunError> {
    let lines = runs_of(out).map_err(RunError::Input)?;
    let mut unfinished = Vec::new();
    let mut failed = false;
    for l in &lines {
        match &l.status {
            RunStatus::Done { .. } => {}
            RunStatus::NoRun { .. }
            | RunStatus::NotStarted
            | RunStatus::Partial { .. }
            | RunStatus::Damaged { .. } => unfinished.push(l.task),
            RunStatus::Failed { .. } => failed = true,
        }
        let text = l.status.describe();
        say!("{:>4}  {:<14} {text}", l.task, l.name);
    }
    if failed {
        return Ok(Collected::Failed);
    }
    if !unfinished.is_empty() {
        if resubmit {
            let (a, c) = submit(out, Some(&unfinished)).map_err(RunError::Failed)?;
            say!(
                "resubmitted {} unfinished tasks as job {a}; collect follows as job {c}",
                unfinished.len()
            );
        }
        return Ok(Collected::Unfinished { tasks: unfinished });
    }
    let files = reproduce::write_reports(out, out)?;
    say!(
        "all {} runs done: figures in {}, summary in {}",
        lines.len(),
        out.join("figures").display(),
        out.join("summary.md").display()
    );
    Ok(Collected::Merged {
        figures: files.len(),
    })
}
