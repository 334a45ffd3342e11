//! The command line: raw arguments → validated options → library calls.
//!
//! One exit-code rule for every command: a mistake in the input or in a path the user gave
//! ends as one line on stderr ("error: what, where, what to do") and exit code 2, nothing
//! written; a failure during the work (a step's bounds check, a full disk, an I/O error) exits
//! 1; an interrupted run or sweep (Ctrl-C, SIGTERM) exits 3 after writing a checkpoint, and a
//! run stopped by `--max-wall` exits 4, both resumable. A [`RunError`] carries the kind
//! ([`code`]); I/O errors get theirs from [`crate::outpath::io_error`]. Messages go through
//! `warn!` ([`warn_line`]), which never panics on a full or closed stderr, and echo flag values
//! clipped ([`crate::scene::clip`]).

use crate::run::{self, RunEnd, RunOptions};
use crate::rundir::RunError;
use crate::scene::{Scene, ShapeSpec, preset_text};
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;

pub const EXIT_OK: i32 = 0;
pub const EXIT_FAILED: i32 = 1;
pub const EXIT_USAGE: i32 = 2;
pub const EXIT_INTERRUPTED: i32 = 3;
pub const EXIT_WALL_LIMIT: i32 = 4;

/// One line of output on stdout (the `say!` macro). A stdout that cannot be written (a full
/// device, a closed pipe) ends polytap with one line on stderr and exit 1 rather than
/// `println!`'s panic; everything the command computed is already in its files.
pub fn say_line(args: std::fmt::Arguments<'_>) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let r = out
        .write_fmt(args)
        .and_then(|()| out.write_all(b"\n"))
        .and_then(|()| out.flush());
    if let Err(e) = r {
        warn!("error: cannot write to standard output: {e}");
        std::process::exit(EXIT_FAILED);
    }
}

/// One line on stderr (the `warn!` macro). A full or closed stderr is ignored: the exit code
/// still tells what happened.
pub fn warn_line(args: std::fmt::Arguments<'_>) {
    use std::io::Write;
    let mut err = std::io::stderr().lock();
    let _ = err
        .write_fmt(args)
        .and_then(|()| err.write_all(b"\n"))
        .and_then(|()| err.flush());
}

#[derive(Parser, Debug)]
#[command(
    name = "polytap",
    version,
    about = "Bit-reproducible tapping of granular polygons (Carlevaro & Pugnaloni)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run one scene through its tapping protocol into a run directory.
    Run(RunArgs),
    /// Check or print scene files.
    Scene {
        #[command(subcommand)]
        command: SceneCommand,
    },
    /// Replay the golden scenes and compare every tap's state hash (or re-bless them).
    Golden(GoldenArgs),
    /// Regenerate the paper's figures from scratch: one run per shape (and the N = 14 fine
    /// runs of Fig. 4), in parallel, then figures and summary. Re-run to resume.
    Reproduce(ReproduceArgs),
    /// Draw the paper's figures and the summary from existing run directories (a reproduce
    /// output, a directory of run directories, or a committed figure set such as
    /// docs/figures/survey, whose data regenerate its CSVs and summary byte for byte).
    Figures {
        /// A reproduce output directory, or a directory of run directories.
        #[arg(long)]
        from: PathBuf,
        /// Where to write figures/ and summary.md (default: the --from directory).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also copy the data the figures are computed from into --out (sweep.json; per run
        /// scene.toml, levels.csv and taps.csv as taps.csv.gz), so --out is a figure set that
        /// regenerates itself.
        #[arg(long)]
        with_data: bool,
        /// Draw unfinished, duplicated or unplanned runs too, as a draft: "PARTIAL DRAFT" and
        /// the problems on every figure and atop the summary (without it such a set is refused).
        #[arg(long)]
        partial: bool,
    },
    /// The speed/accuracy table: scalar × time step × iterations, cost and error per cell.
    Tradeoff(TradeoffArgs),
    /// Write (and with --submit, submit) a Slurm job array for the reproduce sweep.
    Slurm(SlurmArgs),
    /// Status of every run of a sweep; when all are done, merge into figures and summary.
    Collect {
        /// The sweep directory.
        dir: PathBuf,
        /// Resubmit unfinished tasks to Slurm (used by the sweep's own collect job).
        #[arg(long)]
        resubmit: bool,
    },
    /// Where one run directory stands (from its run.json): exit 0 when it is done, 3 when it is
    /// not finished (or not started), 1 when it failed.
    Status {
        /// The run directory.
        dir: PathBuf,
    },
    /// Export a run's stored states (its states/) as extended XYZ, one frame per stored tap,
    /// for OVITO, ASE and other particle viewers.
    Export {
        /// The run directory (run with --states-every K).
        source: PathBuf,
        /// The .xyz file to write.
        #[arg(long)]
        xyz: PathBuf,
        /// Only these stored taps, e.g. 0,10,20 (default: all).
        #[arg(long, value_delimiter = ',')]
        taps: Option<Vec<u64>>,
    },
    /// Draw a pile (a run directory's last checkpoint, a checkpoint file, or with --tap a
    /// stored state), its force network (--forces), or a movie of one tap (--movie).
    Render {
        /// A run directory or a checkpoint file.
        source: PathBuf,
        /// The picture to write (.svg or .png), or the movie (an animated .png, or .mp4 with
        /// ffmpeg on PATH).
        #[arg(long)]
        out: PathBuf,
        /// The stored state after this tap (the run's states/); with --movie, the tap to
        /// replay (from the state stored before it).
        #[arg(long)]
        tap: Option<u64>,
        /// Draw the contact force network: lines between the centres in contact, width ∝
        /// normal force.
        #[arg(long)]
        forces: bool,
        /// Replay tap --tap from the stored states, bit-exactly, as an animation.
        #[arg(long)]
        movie: bool,
        /// Colour particles by "contacts" (the picture's default) or "speed" (the movie's).
        #[arg(long)]
        colour: Option<String>,
        /// Movie: about this many frames over the tap (2 to 2000; default 120).
        #[arg(long)]
        frames: Option<u32>,
        /// Movie: frames per second (1 to 100; default 20).
        #[arg(long)]
        fps: Option<u32>,
    },
}

#[derive(Args, Debug)]
struct TradeoffArgs {
    /// The short design (5 cells × 8 piles × 3 taps at each Γ, and 3 cells × 4 piles × 10
    /// taps in steady state: minutes) instead of the standard one (27 cells × 12 piles × 4
    /// taps, and 5 cells × 12 piles × 30 taps at each of 4 Γ in steady state: about 1.6
    /// CPU-hours of taps).
    #[arg(long)]
    quick: bool,
    /// The particle shape: a number of sides or "disk" (default: the design's, 5).
    #[arg(long)]
    shape: Option<String>,
    /// Particles in each pile (default: the design's).
    #[arg(long)]
    particles: Option<i64>,
    /// Independent piles per cell, 2 to 1000 (default: 12; --quick 8).
    #[arg(long)]
    piles: Option<usize>,
    /// Taps at each Γ per pile (default: 4; --quick 3).
    #[arg(long)]
    taps: Option<usize>,
    /// The first taps at each Γ left out (default: 1).
    #[arg(long)]
    discard: Option<usize>,
    /// The Γ values, comma-separated, in the order tapped (default: 8,4,2).
    #[arg(long)]
    gammas: Option<String>,
    /// Steady-state part: piles per cell (default: 12; --quick 4).
    #[arg(long)]
    steady_piles: Option<usize>,
    /// Steady-state part: taps at each Γ per pile (default: 30; --quick 10).
    #[arg(long)]
    steady_taps: Option<usize>,
    /// Steady-state part: the first taps at each Γ left out (default: 10; --quick 4).
    #[arg(long)]
    steady_discard: Option<usize>,
    /// Steady-state part: the Γ values in the order tapped (default: 12,8,4,2; --quick 8,4).
    #[arg(long)]
    steady_gammas: Option<String>,
    /// No steady-state part: the first-tap protocol only.
    #[arg(long)]
    no_steady: bool,
    /// Worker threads (default: the number of cores). Results do not depend on it.
    #[arg(long)]
    jobs: Option<usize>,
    /// Where to keep the units and write units.json (every pile's values),
    /// tradeoff.{csv,md,json} and pareto.{svg,png}; an interrupted trade-off resumes from it.
    #[arg(long, default_value = "runs/tradeoff")]
    out: PathBuf,
    /// Recompute the tables and the plot from DIR/units.json or DIR/units.json.gz (or, for an
    /// older trade-off without either, redraw them from DIR/tradeoff.json) instead of
    /// measuring.
    #[arg(long)]
    replot: bool,
    /// Also write the tables into FILE, between its lines `<!-- generated tables begin -->`
    /// and `<!-- generated tables end -->` (e.g. docs/tradeoff.md).
    #[arg(long, value_name = "FILE")]
    doc: Option<PathBuf>,
    /// No progress output.
    #[arg(long)]
    quiet: bool,
}

#[derive(Args, Debug)]
struct ReproduceArgs {
    /// quick (the default: minutes), paper (the full protocol), or tiny (seconds; a test).
    #[arg(long, default_value = "quick")]
    preset: String,
    /// The output directory (default: runs/<preset>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: the number of cores). Results do not depend on it.
    #[arg(long)]
    jobs: Option<usize>,
    #[command(flatten)]
    sweep: SweepArgs,
    /// No progress output.
    #[arg(long)]
    quiet: bool,
    /// Run nothing: print what the sweep would cost in core-hours with each contact solver,
    /// from taps timed on its own runs (src/estimate.rs).
    #[arg(long)]
    estimate: bool,
    /// With --estimate: timed taps at each sampled Γ (1 to 100).
    #[arg(long, default_value_t = 2)]
    estimate_taps: usize,
    /// With --estimate: Γ values sampled along each run's schedule (1 to 100).
    #[arg(long, default_value_t = 4)]
    estimate_points: usize,
}

/// What a sweep runs: shared by `reproduce` and `slurm`.
#[derive(Args, Debug)]
struct SweepArgs {
    /// Shapes to run, e.g. 3,4,5,6,14,disk (default: the preset's).
    #[arg(long)]
    shapes: Option<String>,
    /// Independent N = 14 fine-ΔΓ realizations for Fig. 4 (0 to 99).
    #[arg(long, default_value_t = 2)]
    realizations: u32,
    /// Independent piles per shape, 1 to 99 (default: the preset's sweep plan's, 1): every
    /// coarse run, other fine shape and anneal runs K times from seeds 10 000 apart; the
    /// summary's errors then come from the spread between piles.
    #[arg(long)]
    piles: Option<i64>,
    /// Override the number of particles of every run.
    #[arg(long)]
    particles: Option<i64>,
    /// Run every run with this contact solver instead of the preset's: box2d_2x (the paper's)
    /// or soft_step (Box2D v3's, with its speculative margin 0.02). Use another --out.
    #[arg(long)]
    solver: Option<String>,
}

impl SweepArgs {
    /// What the flags choose of `preset`'s sweep (`--shapes` or the preset's shapes, …).
    fn choice(&self, preset: &str) -> Result<crate::reproduce::SweepChoice, String> {
        use crate::reproduce::{SweepChoice, default_shapes, parse_shapes};
        let shapes = match self.shapes.as_deref() {
            Some(s) => parse_shapes(s)?,
            None => default_shapes(preset)?,
        };
        let solver = match self.solver.as_deref() {
            None => None,
            Some(s) => Some(crate::config::SolverKind::parse(s).ok_or_else(|| {
                format!(
                    "--solver {} is not a solver (allowed: {})",
                    crate::scene::clip(s),
                    crate::config::SOLVER_KINDS_ALLOWED
                )
            })?),
        };
        let piles = self
            .piles
            .map(|k| crate::reproduce::check_piles(k, "--piles"))
            .transpose()?;
        Ok(SweepChoice {
            shapes,
            realizations: self.realizations,
            particles: self.particles,
            solver,
            piles,
        })
    }
}

#[derive(Args, Debug)]
struct SlurmArgs {
    /// paper (the default), quick or tiny.
    #[arg(long, default_value = "paper")]
    preset: String,
    /// The sweep directory (runs, scripts, logs, figures).
    #[arg(long)]
    out: PathBuf,
    /// Slurm partition, or a comma-separated list (letters, digits, _ . + -).
    #[arg(long)]
    partition: Option<String>,
    /// Slurm account (letters, digits, _ . + -).
    #[arg(long)]
    account: Option<String>,
    /// Slurm quality of service (letters, digits, _ . + -).
    #[arg(long)]
    qos: Option<String>,
    /// Wall time per task, as Slurm takes it (HH:MM:SS, D-HH:MM:SS, minutes).
    #[arg(long, default_value = "04:00:00")]
    time: String,
    /// CPUs per task, 1 to 256 (a run is single-threaded).
    #[arg(long, default_value_t = 1)]
    cpus_per_task: u32,
    /// Where each task stops itself with a checkpoint (default: --time minus 10 %, at least
    /// a minute less).
    #[arg(long)]
    max_wall: Option<String>,
    #[command(flatten)]
    sweep: SweepArgs,
    /// The polytap binary the tasks run (default: this one).
    #[arg(long)]
    binary: Option<PathBuf>,
    /// Submit with sbatch and print the job ids (otherwise print how to submit).
    #[arg(long)]
    submit: bool,
}

#[derive(Args, Debug)]
struct GoldenArgs {
    /// Compare every tap with the committed hashes (the default).
    #[arg(long, conflicts_with = "bless")]
    check: bool,
    /// Rewrite the .hashes files and print which φ values moved.
    #[arg(long)]
    bless: bool,
    /// The golden directory.
    #[arg(long, default_value = "golden")]
    dir: PathBuf,
}

#[derive(Subcommand, Debug)]
enum SceneCommand {
    /// Parse and validate a scene file; print a one-line summary.
    Validate { file: PathBuf },
    /// Print a built-in preset as a complete, commented scene file (paper, quick, tiny).
    Show { preset: String },
}

#[derive(Args, Debug)]
struct RunArgs {
    /// A built-in preset (paper, quick, tiny).
    #[arg(long, conflicts_with_all = ["scene", "resume"])]
    preset: Option<String>,
    /// A scene file (TOML).
    #[arg(long, conflicts_with = "resume")]
    scene: Option<PathBuf>,
    /// Continue the run in this directory from its last checkpoint.
    #[arg(long)]
    resume: Option<PathBuf>,
    /// Override the particle shape: a number of sides (3..=64) or "disk".
    #[arg(long)]
    shape: Option<String>,
    /// Override the placement seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Override the number of particles.
    #[arg(long)]
    particles: Option<i64>,
    /// Override the scalar: fixed or f64.
    #[arg(long)]
    scalar: Option<String>,
    /// Override the number of taps between checkpoints.
    #[arg(long)]
    checkpoint_every: Option<i64>,
    /// Store the microstate (particles, contacts, box) of the deposit and of every K-th tap in
    /// the run's states/ directory: the scene's `[output] states = { every = K }`.
    #[arg(long, value_name = "K")]
    states_every: Option<i64>,
    /// The run directory to create.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the polytap files of an existing run directory.
    #[arg(long)]
    force: bool,
    /// No progress output.
    #[arg(long)]
    quiet: bool,
    /// Stop cleanly with a checkpoint before this much wall time (e.g. 90s, 45m, 2h, 01:30:00); exit code 4.
    #[arg(long)]
    max_wall: Option<String>,
}

/// Worker threads for `--jobs`: at most the machine's parallelism (more only queue for the
/// same cores: 2 000 workers ran 13× slower than 1 on 2 cores), with a note when capped.
fn workers(jobs: Option<usize>) -> Result<usize, String> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    match jobs {
        Some(0) => Err(format!(
            "--jobs 0: at least one worker (allowed: 1 to {cores}, this machine's cores)"
        )),
        Some(j) if j > cores => {
            warn!("note: --jobs {j}: this machine runs {cores} threads at once; using {cores}");
            Ok(cores)
        }
        Some(j) => Ok(j),
        None => Ok(cores),
    }
}

/// The longest `--max-wall` accepted: a year.
const MAX_WALL_SECS: u64 = 366 * 86_400;

/// Parse a duration: `90`, `90s`, `45m`, `2h`, `1h30m`, or `HH:MM:SS`; at most a year (a larger
/// value, or one that would overflow, is refused rather than wrapped).
pub fn parse_duration(s: &str) -> Result<Duration, String> {
    let bad = || {
        format!(
            "--max-wall {} is not a duration (allowed: e.g. 90s, 45m, 2h, 1h30m, 01:30:00; at most 366d)",
            crate::scene::clip(s)
        )
    };
    let total = if s.contains(':') {
        let parts: Vec<&str> = s.split(':').collect();
        if parts.len() != 3 {
            return Err(bad());
        }
        let n: Vec<u64> = parts
            .iter()
            .map(|p| p.parse::<u64>())
            .collect::<Result<_, _>>()
            .map_err(|_| bad())?;
        n[0].checked_mul(3600)
            .and_then(|h| h.checked_add(n[1].checked_mul(60)?))
            .and_then(|t| t.checked_add(n[2]))
            .ok_or_else(bad)?
    } else {
        let mut total = 0u64;
        let mut num = String::new();
        for ch in s.chars() {
            if ch.is_ascii_digit() {
                num.push(ch);
                continue;
            }
            let v: u64 = num.parse().map_err(|_| bad())?;
            num.clear();
            let unit = match ch {
                's' => 1,
                'm' => 60,
                'h' => 3600,
                'd' => 86400,
                _ => return Err(bad()),
            };
            total = v
                .checked_mul(unit)
                .and_then(|x| total.checked_add(x))
                .ok_or_else(bad)?;
        }
        if !num.is_empty() {
            total = total
                .checked_add(num.parse::<u64>().map_err(|_| bad())?)
                .ok_or_else(bad)?;
        }
        total
    };
    if total == 0 || total > MAX_WALL_SECS {
        return Err(bad());
    }
    Ok(Duration::from_secs(total))
}

/// Entry point: returns the process exit code.
pub fn main() -> i32 {
    let cli = Cli::parse();
    // The vector-path switch (a speed choice; every path gives the same bits).
    if let Err(m) = crate::num::simd::Path::from_env() {
        return fail(EXIT_USAGE, m);
    }
    match cli.command {
        Command::Run(args) => run_command(args),
        Command::Scene { command } => scene_command(command),
        Command::Golden(args) => golden_command(args),
        Command::Reproduce(args) => reproduce_command(args),
        Command::Figures {
            from,
            out,
            with_data,
            partial,
        } => {
            let out = out.unwrap_or_else(|| from.clone());
            if with_data {
                if let Err(e) = crate::reproduce::export_data(&from, &out) {
                    return fail_run(e);
                }
            }
            match crate::reproduce::write_reports_with(&from, &out, partial) {
                Ok(files) => {
                    say!(
                        "wrote {} figure files into {} and the summary into {}",
                        files.len(),
                        out.join("figures").display(),
                        out.display()
                    );
                    EXIT_OK
                }
                Err(e) => fail_run(e),
            }
        }
        Command::Tradeoff(a) => tradeoff_command(a),
        Command::Slurm(a) => slurm_command(a),
        Command::Collect { dir, resubmit } => match crate::slurm::collect(&dir, resubmit) {
            Ok(crate::slurm::Collected::Merged { .. }) => EXIT_OK,
            Ok(crate::slurm::Collected::Unfinished { tasks }) => {
                if !resubmit {
                    warn!(
                        "{} runs are not finished; resubmit them with sbatch, or wait",
                        tasks.len()
                    );
                }
                if resubmit { EXIT_OK } else { EXIT_INTERRUPTED }
            }
            Ok(crate::slurm::Collected::Failed) => fail(
                EXIT_FAILED,
                "some runs failed (see above); their run.json holds the error",
            ),
            Err(e) => fail_run(e),
        },
        Command::Status { dir } => {
            use crate::rundir::RunStatus;
            let status = crate::rundir::info::status(&dir);
            say!("{}: {}", dir.display(), status.describe());
            match status {
                RunStatus::Done { .. } => EXIT_OK,
                RunStatus::Failed { .. } => EXIT_FAILED,
                RunStatus::NoRun { why } => fail(EXIT_USAGE, format_args!("no run here: {why}")),
                RunStatus::NotStarted | RunStatus::Partial { .. } | RunStatus::Damaged { .. } => {
                    EXIT_INTERRUPTED
                }
            }
        }
        Command::Export { source, xyz, taps } => {
            match crate::report::xyz::export(&source, taps.as_deref(), &xyz) {
                Ok(n) => {
                    say!("wrote {n} frames into {}", xyz.display());
                    EXIT_OK
                }
                Err(e) => fail_run(e),
            }
        }
        Command::Render {
            source,
            out,
            tap,
            forces,
            movie,
            colour,
            frames,
            fps,
        } => render_command(source, out, tap, forces, movie, colour, frames, fps),
    }
}

fn parse_list<T: std::str::FromStr>(flag: &str, s: &str, allowed: &str) -> Result<Vec<T>, String> {
    let v: Result<Vec<T>, _> = s
        .split(',')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .map(str::parse)
        .collect();
    match v {
        Ok(v) if !v.is_empty() => Ok(v),
        _ => Err(format!(
            "{flag} {} is not a list (allowed: {allowed})",
            crate::scene::clip(s)
        )),
    }
}

/// `polytap tradeoff` (long: each option applied and checked in turn).
#[allow(clippy::too_many_lines)]
fn tradeoff_command(a: TradeoffArgs) -> i32 {
    use crate::tradeoff::{Design, Progress, replot, run, table, write_doc};
    let doc = |dir: &std::path::Path| -> Result<(), RunError> {
        match &a.doc {
            Some(f) => write_doc(dir, f),
            None => Ok(()),
        }
    };
    if a.replot {
        return match replot(&a.out).and_then(|n| doc(&a.out).map(|()| n)) {
            Ok(n) => {
                say!("recomputed {n} cells in {}", a.out.display());
                EXIT_OK
            }
            Err(e) => fail_run(e),
        };
    }
    let mut d = if a.quick {
        Design::quick()
    } else {
        Design::standard()
    };
    if a.no_steady {
        d.steady = None;
    }
    if let Some(s) = &a.shape {
        match ShapeSpec::parse_cli(s) {
            Ok(s) => d.shape = s,
            Err(e) => return fail(EXIT_USAGE, e),
        }
    }
    if let Some(n) = a.particles {
        d.particles = n;
    }
    if let Some(st) = d.steady.as_deref_mut() {
        // The steady-state part taps the same piles.
        st.shape = d.shape;
        st.particles = d.particles;
        if let Some(k) = a.steady_piles {
            st.piles = k;
        }
        if let Some(m) = a.steady_taps {
            st.taps = m;
        }
        if let Some(x) = a.steady_discard {
            st.discard = x;
        }
        if let Some(g) = &a.steady_gammas {
            match parse_list::<f64>(
                "--steady-gammas",
                g,
                "comma-separated Γ values, e.g. 12,8,4,2",
            ) {
                Ok(g) => st.gammas = g,
                Err(e) => return fail(EXIT_USAGE, e),
            }
        }
    } else if a.steady_piles.is_some()
        || a.steady_taps.is_some()
        || a.steady_discard.is_some()
        || a.steady_gammas.is_some()
    {
        return fail(
            EXIT_USAGE,
            "tradeoff: --steady-* options with --no-steady (allowed: one or the other)",
        );
    }
    if let Some(k) = a.piles {
        d.piles = k;
    }
    if let Some(m) = a.taps {
        d.taps = m;
    }
    if let Some(x) = a.discard {
        d.discard = x;
    }
    if let Some(g) = &a.gammas {
        match parse_list::<f64>("--gammas", g, "comma-separated Γ values, e.g. 8,4,2") {
            Ok(g) => d.gammas = g,
            Err(e) => return fail(EXIT_USAGE, e),
        }
    }
    let jobs = match workers(a.jobs) {
        Ok(j) => j,
        Err(e) => return fail(EXIT_USAGE, e),
    };
    if let Err(e) = d.validate() {
        return fail(EXIT_USAGE, format!("tradeoff: {e}"));
    }
    let stop = install_stop_handler();
    let progress = Progress {
        quiet: a.quiet,
        label: "tradeoff",
        stop: Some(&stop),
    };
    match run(&d, &a.out, jobs, &progress) {
        Ok(None) => {
            warn!(
                "interrupted; the finished units are kept in {}: run the same command again to go on",
                a.out.display()
            );
            EXIT_INTERRUPTED
        }
        Ok(Some(t)) => {
            if let Err(e) = doc(&a.out) {
                return fail_run(e);
            }
            say!("{}", table::steady_column(&t));
            say!(
                "{} cells; tables in {}",
                t.cells.len(),
                a.out.join("tradeoff.md").display()
            );
            EXIT_OK
        }
        Err(e) => fail_run(e),
    }
}

/// `polytap slurm` (long, but its flags checked and applied one by one).
fn slurm_command(a: SlurmArgs) -> i32 {
    use crate::slurm::{SlurmOptions, parse_slurm_time, submit, write_sweep};
    if let Err(e) = crate::scene::preset_text(&a.preset) {
        return fail(EXIT_USAGE, e);
    }
    let sweep = match a.sweep.choice(&a.preset) {
        Ok(s) => s,
        Err(e) => return fail(EXIT_USAGE, e),
    };
    let time = match parse_slurm_time(&a.time) {
        Ok(t) => t,
        Err(e) => return fail(EXIT_USAGE, e),
    };
    let max_wall = match a.max_wall.as_deref().map(parse_duration).transpose() {
        Ok(d) => d,
        Err(e) => return fail(EXIT_USAGE, e),
    };
    if max_wall.is_some_and(|m| m > time) {
        return fail(
            EXIT_USAGE,
            "--max-wall is longer than --time: a task would be killed before it checkpoints",
        );
    }
    let binary = match a
        .binary
        .clone()
        .map(Ok)
        .unwrap_or_else(std::env::current_exe)
    {
        Ok(b) => b,
        Err(e) => {
            return fail(
                EXIT_FAILED,
                format!("cannot find the polytap binary: {e}; pass --binary"),
            );
        }
    };
    let o = SlurmOptions {
        preset: a.preset.clone(),
        sweep,
        partition: a.partition.clone(),
        account: a.account.clone(),
        qos: a.qos.clone(),
        time,
        max_wall,
        cpus_per_task: a.cpus_per_task,
        binary,
    };
    let n = match write_sweep(&o, &a.out) {
        Ok(n) => n,
        Err(RunError::Input(m)) => return fail(EXIT_USAGE, m),
        Err(RunError::Failed(m)) => return fail(EXIT_FAILED, m),
    };
    let sl = a.out.join("slurm");
    say!("wrote a {n}-task array in {}", sl.display());
    if a.submit {
        match submit(&a.out, None) {
            Ok((array, collect)) => {
                say!(
                    "submitted array job {array} ({n} tasks) and collect job {collect} (afterok:{array})"
                );
                EXIT_OK
            }
            Err(e) => fail(EXIT_FAILED, e),
        }
    } else {
        say!("submit with:");
        say!(
            "  jid=$(sbatch --parsable {})",
            sl.join("sweep.sbatch").display()
        );
        say!(
            "  sbatch --dependency=afterok:$jid {}",
            sl.join("collect.sbatch").display()
        );
        say!(
            "or rerun with --submit; check progress with: polytap collect {}",
            a.out.display()
        );
        EXIT_OK
    }
}

fn reproduce_command(a: ReproduceArgs) -> i32 {
    use crate::reproduce::{ReproduceEnd, reproduce};
    if let Err(e) = crate::scene::preset_text(&a.preset) {
        return fail(EXIT_USAGE, e);
    }
    let sweep = match a.sweep.choice(&a.preset) {
        Ok(s) => s,
        Err(e) => return fail(EXIT_USAGE, e),
    };
    let workers = match workers(a.jobs) {
        Ok(j) => j,
        Err(e) => return fail(EXIT_USAGE, e),
    };
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(&a.preset));
    if a.estimate {
        return estimate_command(&a, &sweep, &out, workers);
    }
    // Plan before the stop handler goes in: planning is bounded and writes nothing, and until
    // the handler is installed SIGTERM and SIGINT still end the process at once.
    if let Err(e) = crate::reproduce::plan(&a.preset, &sweep, &out) {
        return fail(EXIT_USAGE, e);
    }
    let opts = RunOptions {
        quiet: a.quiet,
        stop: install_stop_handler(),
        ..Default::default()
    };
    let started = std::time::Instant::now();
    match reproduce(&a.preset, &sweep, &out, workers, &opts) {
        Ok(ReproduceEnd::Done { figures }) => {
            say!(
                "done in {:.0} s: {} figure files in {}, summary in {}",
                started.elapsed().as_secs_f64(),
                figures.len(),
                out.join("figures").display(),
                out.join("summary.md").display()
            );
            EXIT_OK
        }
        Ok(ReproduceEnd::Interrupted) => {
            warn!(
                "interrupted; what each run finished is kept (a run stopped before its first tap starts again) — run the same command again to continue"
            );
            EXIT_INTERRUPTED
        }
        Ok(ReproduceEnd::Failed(errors)) => {
            for e in &errors {
                warn!("error: {e}");
            }
            EXIT_FAILED
        }
        Err(e) => fail_run(e),
    }
}

/// `reproduce --estimate`: time taps of every planned run with each solver; write nothing.
fn estimate_command(
    a: &ReproduceArgs,
    sweep: &crate::reproduce::SweepChoice,
    out: &std::path::Path,
    workers: usize,
) -> i32 {
    use crate::estimate::{SolverChoice, estimate, table};
    for (flag, v) in [
        ("--estimate-taps", a.estimate_taps),
        ("--estimate-points", a.estimate_points),
    ] {
        if !(1..=100).contains(&v) {
            return fail(EXIT_USAGE, format!("{flag} {v}: allowed: 1 to 100"));
        }
    }
    let jobs = match crate::reproduce::plan(&a.preset, sweep, out) {
        Ok(j) => j,
        Err(e) => return fail(EXIT_USAGE, e),
    };
    let solvers = SolverChoice::both();
    match estimate(
        &jobs,
        &solvers,
        a.estimate_points,
        a.estimate_taps,
        workers,
        !a.quiet,
    ) {
        Ok(costs) => {
            say!(
                "{}",
                table(&costs, &solvers, a.estimate_points, a.estimate_taps).trim_end_matches('\n')
            );
            EXIT_OK
        }
        Err(e) => fail_run(e),
    }
}

fn golden_command(a: GoldenArgs) -> i32 {
    use crate::golden::{self, GoldenOutcome};
    let scenes = match golden::scenes_in(&a.dir) {
        Ok(s) => s,
        Err(e) => return fail(EXIT_USAGE, e),
    };
    // A fresh scratch directory of our own (never one that exists: it is removed at the end).
    let scratch = {
        let mut n = 0u32;
        loop {
            let p = std::env::temp_dir().join(format!("polytap-golden-{}-{n}", std::process::id()));
            match std::fs::create_dir(&p) {
                Ok(()) => break p,
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && n < 1000 => n += 1,
                Err(e) => {
                    return fail_run(crate::outpath::io_error(
                        "cannot create a scratch directory",
                        &p,
                        e,
                    ));
                }
            }
        }
    };
    let mut failed = 0;
    for (name, path) in &scenes {
        let work = scratch.join(name);
        match golden::check_one(name, path, &work, a.bless) {
            Ok(GoldenOutcome::Checked(c)) => {
                say!("{c}");
                if !c.matches() {
                    failed += 1;
                }
            }
            Ok(GoldenOutcome::Blessed { name, moved, new }) => {
                if new {
                    say!("golden {name}: created");
                } else {
                    say!("{}", golden::moved_table(&name, &moved));
                }
            }
            Err(e) => {
                warn!("error: golden {name}: {e}");
                failed += 1;
            }
        }
    }
    let _ = std::fs::remove_dir_all(&scratch);
    let _ = a.check;
    if failed > 0 {
        warn!("error: {failed} of {} golden scenes differ", scenes.len());
        return EXIT_FAILED;
    }
    EXIT_OK
}

/// The exit code of a [`RunError`]: 2 for a mistake in the input or a path, 1 for a failure
/// during work (the one rule for every command; see the module docs).
pub fn code(e: &RunError) -> i32 {
    match e {
        RunError::Input(_) => EXIT_USAGE,
        RunError::Failed(_) => EXIT_FAILED,
    }
}

/// Print `e` and return its exit code.
fn fail_run(e: RunError) -> i32 {
    let c = code(&e);
    fail(c, e)
}

fn fail(code: i32, msg: impl std::fmt::Display) -> i32 {
    warn!("error: {msg}");
    code
}

fn scene_command(cmd: SceneCommand) -> i32 {
    match cmd {
        SceneCommand::Show { preset } => match preset_text(&preset) {
            Ok(text) => {
                say!("{}", text.trim_end_matches('\n'));
                EXIT_OK
            }
            Err(e) => fail(EXIT_USAGE, e),
        },
        SceneCommand::Validate { file } => match load_scene_file(&file)
            .and_then(|s| s.check().map_err(|e| format!("{}: {e}", file.display())))
        {
            Ok(s) => {
                let schedule = s.schedule();
                say!(
                    "{}: ok — {} × {} in a {} × {} box, {} levels × {} taps = {} taps, scalar {}",
                    file.display(),
                    s.particles.count,
                    s.shape_kind(),
                    s.container.width,
                    s.container.height,
                    schedule.levels.len(),
                    schedule.taps_per_level,
                    schedule.total_taps(),
                    s.scalar.name()
                );
                EXIT_OK
            }
            Err(e) => fail(EXIT_USAGE, e),
        },
    }
}

/// A scene file, parsed (its values are checked once, after any overrides).
fn load_scene_file(path: &std::path::Path) -> Result<Scene, String> {
    let text = crate::bounded::read_string(path, crate::bounded::Kind::Scene)
        .map_err(|e| format!("cannot read scene file: {e}"))?
        .ok_or_else(|| format!("cannot read scene file {}: not found", path.display()))?;
    Scene::parse(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// A stop flag set by Ctrl-C / SIGTERM (a second signal exits at once).
pub fn install_stop_handler() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let count = Arc::new(AtomicUsize::new(0));
    let _ = ctrlc::set_handler(move || {
        if count.fetch_add(1, Ordering::SeqCst) > 0 {
            std::process::exit(130);
        }
        s.store(true, Ordering::SeqCst);
    });
    stop
}

/// `polytap render`: a picture, or with `--movie` an animation of one tap.
#[allow(clippy::too_many_arguments)]
fn render_command(
    source: PathBuf,
    out: PathBuf,
    tap: Option<u64>,
    forces: bool,
    movie: bool,
    colour: Option<String>,
    frames: Option<u32>,
    fps: Option<u32>,
) -> i32 {
    use crate::report::pile::{self, Colouring};
    let default = if movie {
        Colouring::Speed
    } else {
        Colouring::Contacts
    };
    let colouring = match colour.as_deref().map(Colouring::parse).transpose() {
        Ok(c) => c.unwrap_or(default),
        Err(e) => return fail(EXIT_USAGE, e),
    };
    if !movie && (frames.is_some() || fps.is_some()) {
        return fail(
            EXIT_USAGE,
            "--frames and --fps are for a movie (allowed with --movie only)",
        );
    }
    let (frames, fps) = (frames.unwrap_or(120), fps.unwrap_or(20));
    let result = if movie {
        let Some(tap) = tap else {
            return fail(
                EXIT_USAGE,
                "--movie replays one tap: give --tap N (a tap the run has done, after a stored state)",
            );
        };
        let req = crate::report::movie::MovieRequest {
            run: source,
            tap,
            out: out.clone(),
            colouring,
            forces,
            frames,
            fps,
        };
        crate::report::movie::movie(&req).map(|m| {
            format!(
                "wrote {}: tap {tap} replayed from the state after tap {} ({} steps, bit-exact: its hash matches taps.csv), {} frames of {}×{} px, {} kB",
                out.display(),
                m.from_tap,
                m.steps,
                m.frames,
                m.size.0,
                m.size.1,
                m.bytes.div_ceil(1000)
            )
        })
    } else {
        pile::render(&source, tap, forces, colouring, &out)
            .map(|()| format!("wrote {}", out.display()))
    };
    match result {
        Ok(m) => {
            say!("{m}");
            EXIT_OK
        }
        Err(e) => fail_run(e),
    }
}

/// `polytap run` (long, but its flags applied to the scene one by one).
fn run_command(a: RunArgs) -> i32 {
    let max_wall = match a.max_wall.as_deref().map(parse_duration).transpose() {
        Ok(d) => d,
        Err(e) => return fail(EXIT_USAGE, e),
    };
    let mut opts = RunOptions {
        force: a.force,
        quiet: a.quiet,
        stop: Arc::new(AtomicBool::new(false)),
        max_wall,
        ..Default::default()
    };
    // Flags that change the scene (checked once, after them).
    let overridden = [
        a.shape.is_some(),
        a.seed.is_some(),
        a.particles.is_some(),
        a.scalar.is_some(),
        a.checkpoint_every.is_some(),
        a.states_every.is_some(),
    ]
    .contains(&true);
    let result = if let Some(dir) = &a.resume {
        if overridden || a.out.is_some() || a.force {
            return fail(
                EXIT_USAGE,
                "--resume continues a run exactly as it was started; it takes no overrides, --out or --force",
            );
        }
        opts.stop = install_stop_handler();
        run::resume(dir, &opts)
    } else {
        let mut scene = match (&a.preset, &a.scene) {
            (Some(p), None) => match Scene::preset(p) {
                Ok(s) => s.into_scene(),
                Err(e) => return fail(EXIT_USAGE, e),
            },
            (None, Some(f)) => match load_scene_file(f) {
                Ok(s) => s,
                Err(e) => return fail(EXIT_USAGE, e),
            },
            _ => {
                return fail(
                    EXIT_USAGE,
                    "give a scene: --preset NAME (paper, quick, tiny), --scene FILE, or --resume DIR",
                );
            }
        };
        if let Some(s) = &a.shape {
            match ShapeSpec::parse_cli(s) {
                Ok(spec) => scene.particles.shape = spec,
                Err(e) => return fail(EXIT_USAGE, e),
            }
        }
        if let Some(seed) = a.seed {
            scene.preparation.seed = seed;
        }
        if let Some(n) = a.particles {
            scene.particles.count = n;
        }
        if let Some(s) = &a.scalar {
            match crate::num::ScalarKind::parse(s) {
                Some(k) => scene.scalar = k,
                None => {
                    return fail(
                        EXIT_USAGE,
                        format!(
                            "--scalar {} is not a scalar (allowed: {})",
                            crate::scene::clip(s),
                            crate::num::SCALAR_NAMES
                        ),
                    );
                }
            }
        }
        if let Some(k) = a.checkpoint_every {
            scene.protocol.checkpoint_every = k;
        }
        if let Some(every) = a.states_every {
            scene.output.states = Some(crate::scene::StatesOutput { every });
        }
        let source = match (&a.preset, &a.scene) {
            (Some(p), _) => format!("preset {p}"),
            (_, f) => f
                .as_ref()
                .map_or(String::new(), |f| f.display().to_string()),
        };
        let scene = match scene.check() {
            Ok(s) => s,
            Err(e) if overridden => {
                return fail(
                    EXIT_USAGE,
                    format!("{source}, after the command-line overrides: {e}"),
                );
            }
            Err(e) => return fail(EXIT_USAGE, format!("{source}: {e}")),
        };
        let Some(out) = &a.out else {
            return fail(
                EXIT_USAGE,
                "--out DIR is required: the run directory to create",
            );
        };
        let out = match crate::outpath::run_target(out) {
            Ok(t) => t,
            Err(e) => return fail_run(e),
        };
        opts.stop = install_stop_handler();
        run::start(&scene, &out.abs, &opts)
    };
    match result {
        Ok(RunEnd::Finished) => EXIT_OK,
        Ok(RunEnd::Interrupted) => EXIT_INTERRUPTED,
        Ok(RunEnd::WallLimit) => EXIT_WALL_LIMIT,
        Err(e) => fail_run(e),
    }
}

#[cfg(test)]
mod tests {
    use super::{parse_duration, workers};

    #[test]
    fn jobs_are_capped_at_the_machines_parallelism() {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        assert_eq!(workers(None), Ok(cores));
        assert_eq!(workers(Some(1)), Ok(1));
        assert_eq!(workers(Some(100_000)), Ok(cores));
        assert!(
            workers(Some(0))
                .unwrap_err()
                .contains("at least one worker")
        );
    }

    #[test]
    fn durations_parse_and_absurd_ones_are_refused_not_wrapped() {
        assert_eq!(parse_duration("1h30m").unwrap().as_secs(), 5400);
        assert_eq!(parse_duration("01:30:00").unwrap().as_secs(), 5400);
        assert_eq!(parse_duration("90").unwrap().as_secs(), 90);
        for bad in [
            "0",
            "367d",
            "99999999999999999999h",
            "18446744073709551615s",
            "5124095576030431h",
            "5124095576030431:00:00",
            "1x",
            "",
        ] {
            let e = parse_duration(bad).unwrap_err();
            assert!(e.contains("at most 366d"), "{bad}: {e}");
        }
    }
}
