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

use crate::outpath;
use crate::reproduce::{self, plan};
use crate::rundir::{self, RunError, RunStatus};
use crate::scene::clip_to as clip;
use crate::sweep::Job;
use std::fmt::Write as _;
use std::path::{Component, Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// How to submit, as the user gave it: [`write_sweep`] checks every field against its grammar
/// before it writes anything.
#[derive(Clone, Debug)]
pub struct SlurmOptions {
    pub preset: String,
    pub sweep: crate::reproduce::SweepChoice,
    pub partition: Option<String>,
    pub account: Option<String>,
    pub qos: Option<String>,
    /// Slurm's --time per task.
    pub time: Duration,
    /// The wall-time limit a task stops itself at (default: --time minus 10 %, at least 60 s
    /// less, at least 10 s).
    pub max_wall: Option<Duration>,
    pub cpus_per_task: u32,
    /// The polytap binary the tasks run (default: this one).
    pub binary: PathBuf,
}

/// The longest `--time` (and so the longest `--max-wall` of a task): 366 days.
pub const MAX_TIME_SECS: u64 = 366 * 86_400;
/// The most CPUs a task may ask for (a run is single-threaded; this only catches typos).
pub const MAX_CPUS_PER_TASK: u32 = 256;
/// The longest path that may reach a script, in bytes (Linux's PATH_MAX less the NUL).
const MAX_PATH_BYTES: usize = 4095;
/// The longest component of such a path, in bytes (Linux's NAME_MAX).
const MAX_COMPONENT_BYTES: usize = 255;

/// A value fit for an `#SBATCH --key=value` line: made only by this module's grammars
/// ([`slurm_name`], [`script_path`], [`cpus_per_task`], [`parse_slurm_time`]'s result, our own
/// constants), so it never holds whitespace, a quote, `$`, a backtick or a backslash, and no
/// raw option string reaches a script header.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Sbatch(String);

impl Sbatch {
    /// One of our own constant values (a job name, a Slurm file pattern).
    fn constant(s: &'static str) -> Sbatch {
        debug_assert!(s.chars().all(header_safe), "{s:?}");
        Sbatch(s.into())
    }

    /// A log file pattern under a checked directory, e.g. `<logs>/task_%A_%a.out`.
    fn under(dir: &Sbatch, pattern: &'static str) -> Sbatch {
        debug_assert!(pattern.chars().all(header_safe), "{pattern:?}");
        Sbatch(format!("{}/{pattern}", dir.0))
    }
}

/// What an `#SBATCH` value may hold at all (each grammar is narrower).
fn header_safe(c: char) -> bool {
    !(c.is_whitespace() || c.is_control() || "'\"`$\\".contains(c))
}

/// The `#!` line and one `#SBATCH --key=value` line per pair, in order.
fn header(pairs: &[(&'static str, Sbatch)]) -> String {
    let mut h = String::from("#!/usr/bin/env bash\n");
    for (key, Sbatch(v)) in pairs {
        debug_assert!(v.chars().all(header_safe), "{key}={v:?}");
        let _ = writeln!(h, "#SBATCH --{key}={v}");
    }
    h
}

/// A character as a message names it: escaped when it is invisible, with its code point.
fn show_char(c: char) -> String {
    if c == ' ' {
        "a space (U+0020)".into()
    } else if c.is_control() || c.is_whitespace() {
        format!("{} (U+{:04X})", c.escape_default(), u32::from(c))
    } else {
        format!("{c} (U+{:04X})", u32::from(c))
    }
}

/// What [`slurm_name`] allows, for its messages.
const NAME_ALLOWED: &str =
    "1 to 16 comma-separated names, each 1 to 64 of the letters A-Z a-z, digits and _ . + -";

/// `--partition`, `--account`, `--qos`: a Slurm name, or a comma-separated list of them
/// (Slurm takes partition lists), matching
/// `^[A-Za-z0-9_.+-]{1,64}(,[A-Za-z0-9_.+-]{1,64}){0,15}$`.
fn slurm_name(flag: &str, v: &str) -> Result<Sbatch, String> {
    let shown = clip(v, 40);
    if let Some((i, c)) = v
        .chars()
        .enumerate()
        .find(|&(_, c)| !(c.is_ascii_alphanumeric() || "_.+-,".contains(c)))
    {
        return Err(format!(
            "{flag} {shown}: character {} is {}, which a Slurm name cannot hold (allowed: {NAME_ALLOWED})",
            i + 1,
            show_char(c)
        ));
    }
    let names: Vec<&str> = v.split(',').collect();
    if names.len() > 16 {
        return Err(format!(
            "{flag} {shown}: {} names (allowed: {NAME_ALLOWED})",
            names.len()
        ));
    }
    if let Some(n) = names.iter().find(|n| n.is_empty() || n.len() > 64) {
        let what = if n.is_empty() {
            "an empty name".to_string()
        } else {
            format!("a name of {} characters", n.len())
        };
        return Err(format!("{flag} {shown}: {what} (allowed: {NAME_ALLOWED})"));
    }
    Ok(Sbatch(v.into()))
}

/// What [`script_path`] allows, for its messages.
const PATH_ALLOWED: &str = "letters, digits and _ . , + - = @ : ~ /";

/// A path that reaches a script or tasks.tsv (the sweep directory and what is under it): its
/// text, when it is absolute UTF-8 made only of letters (of any script), digits and
/// `_ . , + - = @ : ~ /`, at most 4095 bytes with components of at most 255. So it never
/// holds whitespace (which ends an `#SBATCH` value and splits tasks.tsv), a control character
/// (a newline starts a shell command), `%` (which Slurm expands in `--output`), a quote, `$`,
/// a backtick, a backslash or any other shell metacharacter — a strict allow-list rather than
/// a list of the characters known to be dangerous.
fn script_path(flag: &str, p: &Path) -> Result<Sbatch, String> {
    let Some(s) = p.to_str() else {
        return Err(format!(
            "{flag} {}: the path is not UTF-8, so the Slurm scripts cannot name it (allowed: {PATH_ALLOWED})",
            clip(&p.to_string_lossy(), 160)
        ));
    };
    let shown = clip(s, 160);
    if !p.is_absolute() {
        return Err(format!("{flag} {shown}: not an absolute path"));
    }
    if let Some((i, c)) = s
        .chars()
        .enumerate()
        .find(|&(_, c)| !(c.is_alphanumeric() || "_.,+-=@:~/".contains(c)))
    {
        return Err(format!(
            "{flag} {shown}: character {} is {}, which a path in the Slurm scripts cannot hold (allowed: {PATH_ALLOWED}); choose another {flag}",
            i + 1,
            show_char(c)
        ));
    }
    if s.len() > MAX_PATH_BYTES {
        return Err(format!(
            "{flag} {shown}: {} bytes long (allowed: at most {MAX_PATH_BYTES})",
            s.len()
        ));
    }
    if let Some(c) = s.split('/').find(|c| c.len() > MAX_COMPONENT_BYTES) {
        return Err(format!(
            "{flag} {shown}: a component of {} bytes (allowed: at most {MAX_COMPONENT_BYTES})",
            c.len()
        ));
    }
    Ok(Sbatch(s.into()))
}

/// `--binary`: its text for the scripts, which single-quote it ([`q`]), so any character is
/// safe there but a control character (the task logs and `collect` show it) and a path that
/// is not UTF-8 (the scripts could not name it).
fn binary_path(p: &Path) -> Result<String, String> {
    let Some(s) = p.to_str() else {
        return Err(format!(
            "--binary {}: the path is not UTF-8, so the Slurm scripts cannot name it",
            clip(&p.to_string_lossy(), 160)
        ));
    };
    if let Some((i, c)) = s.chars().enumerate().find(|&(_, c)| c.is_control()) {
        return Err(format!(
            "--binary {}: character {} is {}, a control character (allowed: any other)",
            clip(s, 160),
            i + 1,
            show_char(c)
        ));
    }
    Ok(s.into())
}

/// `--cpus-per-task`: 1 to [`MAX_CPUS_PER_TASK`].
fn cpus_per_task(n: u32) -> Result<Sbatch, String> {
    if (1..=MAX_CPUS_PER_TASK).contains(&n) {
        Ok(Sbatch(n.to_string()))
    } else {
        Err(format!(
            "--cpus-per-task {n} is not a CPU count (allowed: 1 to {MAX_CPUS_PER_TASK})"
        ))
    }
}

/// `HH:MM:SS`, `MM:SS`, `D-HH:MM:SS`, `D-HH`, `D-HH:MM` or minutes, as Slurm takes them:
/// more than 0 s and at most 366 days, computed with checked arithmetic.
pub fn parse_slurm_time(s: &str) -> Result<Duration, String> {
    let shown = clip(s, 40);
    let bad = || {
        format!(
            "--time {shown} is not a Slurm time (allowed: HH:MM:SS, MM:SS, D-HH:MM:SS or minutes; at most 366 days)"
        )
    };
    let too_long = || format!("--time {shown} is too long (allowed: at most 366 days)");
    let (days, rest) = match s.split_once('-') {
        Some((d, r)) => (d.parse::<u64>().map_err(|_| bad())?, r),
        None => (0, s),
    };
    let parts: Vec<u64> = rest
        .split(':')
        .map(|p| p.parse::<u64>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad())?;
    // (hours, minutes, seconds) of the part after the days.
    let (h, m, sec) = match parts.as_slice() {
        [m] if days == 0 => (0, *m, 0),
        [h, m, s] => (*h, *m, *s),
        [m, s] if days == 0 => (0, *m, *s),
        [h] => (*h, 0, 0),
        [h, m] => (*h, *m, 0),
        _ => return Err(bad()),
    };
    let total = days
        .checked_mul(86_400)
        .and_then(|t| t.checked_add(h.checked_mul(3600)?))
        .and_then(|t| t.checked_add(m.checked_mul(60)?))
        .and_then(|t| t.checked_add(sec))
        .ok_or_else(too_long)?;
    if total == 0 {
        return Err(bad());
    }
    if total > MAX_TIME_SECS {
        return Err(too_long());
    }
    Ok(Duration::from_secs(total))
}

/// Slurm's `HH:MM:SS` of a checked duration.
fn slurm_time(d: Duration) -> Sbatch {
    let s = d.as_secs();
    Sbatch(format!(
        "{:02}:{:02}:{:02}",
        s / 3600,
        (s / 60) % 60,
        s % 60
    ))
}

fn default_max_wall(time: Duration) -> Duration {
    let t = time.as_secs();
    Duration::from_secs(
        (t - (t / 10).max(60).min(t.saturating_sub(10)))
            .max(10)
            .min(t),
    )
}

/// Single-quote for bash (inside `'…'` every character is literal; a `'` is closed, escaped
/// and reopened).
fn q(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// An I/O error while writing the sweep: exit 2 when it is a path mistake (a missing or
/// read-only parent, a file in the way), exit 1 when it is the environment during the work (a
/// full disk, an I/O error).
fn io_error(what: &str, path: &Path, e: std::io::Error) -> RunError {
    let shown = Path::new(&clip(&path.display().to_string(), 160)).to_path_buf();
    match outpath::io_error(what, &shown, e) {
        RunError::Input(m) => RunError::Input(format!("{m}; choose another --out")),
        failed => failed,
    }
}

/// `out` made absolute, with the symlinks of the part that exists resolved and the rest
/// applied lexically (so `new/.` and `x/../new` name `new`): the directory the scripts will
/// name once it is created. Reads, writes nothing.
fn resolve(out: &Path) -> Result<PathBuf, String> {
    let abs = std::path::absolute(out)
        .map_err(|e| format!("--out {}: {e}", clip(&out.display().to_string(), 160)))?;
    let mut cur = PathBuf::new();
    for c in abs.components() {
        match c {
            Component::Prefix(_) | Component::RootDir => cur.push(c),
            Component::CurDir => {}
            // `cur` is canonical where it exists, so popping is what the kernel's `..` does.
            Component::ParentDir => {
                cur.pop();
            }
            Component::Normal(n) => {
                cur.push(n);
                if let Ok(real) = std::fs::canonicalize(&cur) {
                    cur = real;
                }
            }
        }
    }
    Ok(cur)
}

/// Everything [`write_sweep`] writes, checked: nothing else reaches a file.
struct Checked {
    jobs: Vec<Job>,
    /// The sweep directory, absolute and resolved.
    out: PathBuf,
    /// Its text (every script path starts with it).
    out_text: Sbatch,
    /// The header lines shared by both jobs.
    head: Vec<(&'static str, Sbatch)>,
    logs: Sbatch,
    /// tasks.tsv, each field checked.
    tasks: String,
    binary: String,
    max_wall: Duration,
}

/// Check every option and path that reaches a script against its grammar, plan the sweep and
/// check what `out` already holds; writes nothing.
fn check(o: &SlurmOptions, out: &Path) -> Result<Checked, RunError> {
    let input = RunError::Input;
    let mut head = vec![
        ("job-name", Sbatch::constant("polytap")),
        ("time", {
            // `time` comes parsed; check its bound again for callers other than the CLI.
            let t = o.time.as_secs();
            if t == 0 || t > MAX_TIME_SECS {
                return Err(input(format!(
                    "--time of {t} s (allowed: 1 s to at most 366 days)"
                )));
            }
            slurm_time(o.time)
        }),
        (
            "cpus-per-task",
            cpus_per_task(o.cpus_per_task).map_err(input)?,
        ),
    ];
    for (key, flag, v) in [
        ("partition", "--partition", &o.partition),
        ("account", "--account", &o.account),
        ("qos", "--qos", &o.qos),
    ] {
        if let Some(v) = v {
            head.push((key, slurm_name(flag, v).map_err(input)?));
        }
    }
    let max_wall = o.max_wall.unwrap_or_else(|| default_max_wall(o.time));
    if max_wall > o.time {
        return Err(input(
            "--max-wall is longer than --time: a task would be killed before it checkpoints".into(),
        ));
    }
    let bin = std::fs::canonicalize(&o.binary).unwrap_or(o.binary.clone());
    let binary = binary_path(&bin).map_err(input)?;
    let out_abs = resolve(out).map_err(input)?;
    let out_text = script_path("--out", &out_abs).map_err(input)?;
    let path = |p: PathBuf| script_path("--out", &p).map_err(input);
    let logs = path(out_abs.join("slurm/logs"))?;
    let jobs = plan(&o.preset, &o.sweep, &out_abs).map_err(input)?;
    if jobs.is_empty() {
        return Err(input("the sweep plans no runs".into()));
    }
    let mut tasks = String::new();
    for (i, j) in jobs.iter().enumerate() {
        let scene = path(
            out_abs
                .join("slurm/scenes")
                .join(format!("{}.toml", j.name)),
        )?;
        let dir = path(out_abs.join("runs").join(&j.name))?;
        let _ = writeln!(tasks, "{i}\t{}\t{}\t{}", j.name, scene.0, dir.0);
    }
    reproduce::check_existing(&o.preset, &jobs, &out_abs).map_err(input)?;
    Ok(Checked {
        jobs,
        out: out_abs,
        out_text,
        head,
        logs,
        tasks,
        binary,
        max_wall,
    })
}

/// Write the sweep's files into `out` (see the module docs); the array size. Every option and
/// path is checked first ([`check`]): a refused sweep writes nothing. Refusals and path
/// mistakes are [`RunError::Input`] (exit 2), failures while writing [`RunError::Failed`]
/// (exit 1).
///
/// Long: it writes the sweep's files one after another (plan, tasks, scripts); each block is
/// one file.
pub fn write_sweep(o: &SlurmOptions, out: &Path) -> Result<usize, RunError> {
    let c = check(o, out)?;
    let (jobs, out_abs) = (&c.jobs, &c.out);
    let sl = out_abs.join("slurm");
    // Every file target checked (outpath's rule: regular files only, never a run's) before
    // any directory is made or file written.
    let out_t = outpath::dir_target(out_abs, "--out")?;
    let sl_t = outpath::dir_target(&sl, "--out")?;
    let scenes_t = outpath::dir_target(&sl.join("scenes"), "--out")?;
    let mut scene_ts = Vec::new();
    for j in jobs {
        scene_ts.push(scenes_t.file_in(format!("{}.toml", j.name), "--out")?);
    }
    let tasks_t = sl_t.file_in("tasks.tsv", "--out")?;
    let script_ts = ["task.sh", "sweep.sbatch", "collect.sbatch"].map(|n| sl_t.file_in(n, "--out"));
    let [task_t, sweep_t, collect_t] = script_ts;
    let (task_t, sweep_t, collect_t) = (task_t?, sweep_t?, collect_t?);
    for d in [sl.join("scenes"), sl.join("logs"), out_abs.join("runs")] {
        std::fs::create_dir_all(&d).map_err(|e| io_error("cannot create", &d, e))?;
    }
    crate::sweep::Manifest::of(&o.preset, jobs).write_to(&out_t)?;
    for (j, t) in jobs.iter().zip(&scene_ts) {
        outpath::write_atomic(t, j.scene.to_toml().as_bytes())?;
    }
    outpath::write_atomic(&tasks_t, c.tasks.as_bytes())?;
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
        max = c.max_wall.as_secs(),
        bin = q(&c.binary),
        tasks = q(&format!("{}/slurm/tasks.tsv", c.out_text.0)),
    );
    write_script(&task_t, &task)?;
    let mut array = c.head.clone();
    array.push(("array", Sbatch(format!("0-{}", jobs.len() - 1))));
    array.push(("output", Sbatch::under(&c.logs, "task_%A_%a.out")));
    let sweep = format!(
        "{}# A polytap sweep: {n} runs of preset {preset}. Submit with sbatch, or `polytap slurm --submit`.\nexec bash {task}\n",
        header(&array),
        n = jobs.len(),
        preset = o.preset,
        task = q(&format!("{}/slurm/task.sh", c.out_text.0)),
    );
    write_script(&sweep_t, &sweep)?;
    let mut collect_head = c.head.clone();
    collect_head.push(("output", Sbatch::under(&c.logs, "collect_%j.out")));
    let collect = format!(
        "{}# After the array: resubmit unfinished runs, or write figures and summary when all are done.\nexec {bin} collect {dir} --resubmit\n",
        header(&collect_head),
        bin = q(&c.binary),
        dir = q(&c.out_text.0),
    );
    write_script(&collect_t, &collect)?;
    Ok(jobs.len())
}

fn write_script(t: &outpath::Target, text: &str) -> Result<(), RunError> {
    outpath::write_atomic(t, text.as_bytes())?;
    let p = &t.abs;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_lists_and_their_limits() {
        for ok in [
            "gpu",
            "a,b",
            "x.y+z_-1",
            &"p".repeat(64),
            &vec!["p"; 16].join(","),
        ] {
            assert_eq!(slurm_name("--partition", ok), Ok(Sbatch(ok.to_string())));
        }
        for (bad, said) in [
            ("", "an empty name"),
            ("a,,b", "an empty name"),
            ("a,", "an empty name"),
            (&*"p".repeat(65), "a name of 65 characters"),
            (&vec!["p"; 17].join(","), "17 names"),
            ("a\tb", "character 2 is \\t (U+0009)"),
            ("é", "character 1 is é (U+00E9)"),
        ] {
            let e = slurm_name("--qos", bad).unwrap_err();
            assert!(e.contains(said) && e.contains("(allowed: "), "{bad:?}: {e}");
        }
    }

    #[test]
    fn script_paths_are_absolute_and_plain() {
        assert!(script_path("--out", Path::new("/scratch/ü/run-1,x=2@h:3~4+5")).is_ok());
        let e = script_path("--out", Path::new("rel/x")).unwrap_err();
        assert!(e.contains("not an absolute path"), "{e}");
        for c in [
            '\n', '\t', ' ', '%', '"', '\'', '\\', '`', '$', ';', '&', '|', '*', '#',
        ] {
            let e = script_path("--out", Path::new(&format!("/a{c}b"))).unwrap_err();
            assert!(e.contains("character 3 is "), "{c:?}: {e}");
        }
        let e = script_path("--out", Path::new(&format!("/{}", "p".repeat(256)))).unwrap_err();
        assert!(
            e.contains("a component of 256 bytes") && e.len() < 600,
            "{e}"
        );
        let e = script_path("--out", Path::new(&"/p".repeat(3000))).unwrap_err();
        assert!(e.contains("6000 bytes long") && e.len() < 600, "{e}");
    }

    #[test]
    fn slurm_times_are_checked_and_bounded() {
        let t = |s: &str| parse_slurm_time(s).map(|d| d.as_secs());
        assert_eq!(t("90"), Ok(5400));
        assert_eq!(t("01:02:03"), Ok(3723));
        assert_eq!(t("2:03"), Ok(123));
        assert_eq!(t("1-02"), Ok(93_600));
        assert_eq!(t("1-02:03"), Ok(93_780));
        assert_eq!(t("366-00:00:00"), Ok(MAX_TIME_SECS));
        for bad in [
            "367-00:00:00",
            "9999999999999999:00:00",
            "18446744073709551615-00:00:00",
            "0-18446744073709551615",
            "527041",
        ] {
            let e = t(bad).unwrap_err();
            assert!(e.contains("at most 366 days"), "{bad}: {e}");
        }
        let e = t(&"9".repeat(100_000)).unwrap_err();
        assert!(e.contains("100000 characters") && e.len() < 300, "{e}");
    }

    #[test]
    fn io_errors_are_exit_2_for_path_mistakes_and_1_for_the_environment() {
        use std::io::{Error, ErrorKind as K};
        let p = Path::new("/x");
        for k in [
            K::NotFound,
            K::PermissionDenied,
            K::NotADirectory,
            K::AlreadyExists,
        ] {
            assert!(
                matches!(io_error("w", p, Error::from(k)), RunError::Input(_)),
                "{k:?}"
            );
        }
        for k in [K::StorageFull, K::QuotaExceeded, K::Other, K::Interrupted] {
            assert!(
                matches!(io_error("w", p, Error::from(k)), RunError::Failed(_)),
                "{k:?}"
            );
        }
    }
}
