//! Progress of a run for people: a bar on a terminal, a line every 10 s otherwise (logs,
//! Slurm), nothing with `--quiet`. Display only: nothing here reaches a result.
#![allow(clippy::float_arithmetic)]

use crate::rundir::taps::TapRow;
use std::time::{Duration, Instant};

pub struct Progress {
    bar: Option<indicatif::ProgressBar>,
    quiet: bool,
    last_line: Instant,
    label: String,
}

impl Progress {
    /// `label` prefixes every line (sweeps name their runs); `done` of `total` taps so far.
    pub fn new(label: Option<&str>, quiet: bool, total: u64, done: u64) -> Progress {
        use std::io::IsTerminal;
        let label = label.map(|l| format!("{l}: ")).unwrap_or_default();
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = indicatif::ProgressBar::new(total);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{prefix}{bar:30} {pos}/{len} taps  {msg}  ETA {eta}",
                )
                .expect("valid template"),
            );
            b.set_prefix(label.clone());
            b.set_position(done);
            b
        });
        Progress {
            bar,
            quiet,
            last_line: Instant::now(),
            label,
        }
    }

    /// After tap `row.tap` of `total`; `done_this_session` taps took `elapsed`.
    pub fn tap(&mut self, row: &TapRow, total: u64, elapsed: Duration, done_this_session: u64) {
        let (tap, branch) = (row.tap, row.branch);
        let (gamma, phi) = (row.field("gamma"), row.field("phi"));
        if let Some(b) = &self.bar {
            b.set_position(tap);
            b.set_message(format!("Γ {gamma} {branch}  φ {phi}"));
        } else if !self.quiet
            && (self.last_line.elapsed() >= Duration::from_secs(10) || tap == total)
        {
            self.last_line = Instant::now();
            let eta = if done_this_session > 0 {
                let per = elapsed.as_secs_f64() / done_this_session as f64;
                format!("{:.0}s", per * (total - tap) as f64)
            } else {
                "?".into()
            };
            warn!(
                "{}tap {tap}/{total}  Γ {gamma} {branch}  φ {phi}  ETA {eta}",
                self.label
            );
        }
    }

    pub fn message(&self, m: &str) {
        if let Some(b) = &self.bar {
            b.println(format!("{}{m}", self.label));
        } else if !self.quiet {
            warn!("{}{m}", self.label);
        }
    }

    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}
