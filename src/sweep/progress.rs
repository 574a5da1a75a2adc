//! Progress on stderr: a live bar on a terminal, or a log line every so often (for Slurm,
//! nohup and CI logs) with the rate and the ETA; and the rows to the run's observer
//! ([`Observer::work`]), for a display of its own (Python's callback or bar).

use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::options::Progress;
use crate::observe::Observer;

/// Progress on stderr: a bar, or a log line every so often with the rate and the ETA of this
/// run (rows left over the mean rate so far, which is steady after the first seconds); and
/// every row to `obs`.
pub(crate) struct Reporter<'a> {
    obs: &'a dyn Observer,
    pub(crate) bar: ProgressBar,
    log: Option<Duration>,
    /// Whether progress is shown at all.
    shown: bool,
    total: u64,
    done: u64,
    start: Instant,
    last: Instant,
}

fn hms(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

impl<'a> Reporter<'a> {
    pub(crate) fn new(total: u64, progress: Progress, obs: &'a dyn Observer) -> Self {
        let now = Instant::now();
        obs.work(total, 0);
        Reporter {
            obs,
            bar: progress_bar(total, progress == Progress::Bar),
            log: match progress {
                Progress::Log(every) => Some(every),
                _ => None,
            },
            shown: progress != Progress::Hidden,
            total,
            done: 0,
            start: now,
            last: now,
        }
    }

    /// Takes `rows` off what this run has to do (chunks another run wrote meanwhile); to the
    /// observer, whose sums only grow, they are done.
    pub(crate) fn forgo(&mut self, rows: u64) {
        if rows > 0 {
            self.obs.work(0, rows);
            self.total = self.total.saturating_sub(rows);
            self.bar.set_length(self.total);
        }
    }

    /// What prints a line for the user (a note, or what the run waits for) from any thread:
    /// above the bar, or in the log; nothing when progress is hidden.
    pub(crate) fn sayer(&self) -> impl Fn(&str) + Send + Sync {
        let (bar, shown) = (self.bar.clone(), self.shown);
        move |line: &str| {
            if shown {
                bar.suspend(|| eprintln!("{line}"));
            }
        }
    }

    pub(crate) fn inc(&mut self, rows: u64) {
        self.done += rows;
        self.bar.inc(rows);
        self.obs.work(0, rows);
        let Some(every) = self.log else { return };
        let now = Instant::now();
        if now.duration_since(self.last) < every {
            return;
        }
        self.last = now;
        let elapsed = now.duration_since(self.start).as_secs_f64();
        let rate = self.done as f64 / elapsed.max(1e-9);
        let left = (self.total - self.done.min(self.total)) as f64 / rate.max(1e-9);
        eprintln!(
            "progress: {} {:5.1}% {} of {} rows, {:.2}M rows/s, ETA {}",
            hms(elapsed),
            100.0 * self.done as f64 / self.total.max(1) as f64,
            self.done,
            self.total,
            rate / 1e6,
            hms(left)
        );
    }
}

fn progress_bar(rows: u64, show: bool) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::with_draw_target(Some(rows), ProgressDrawTarget::stderr());
    let style = ProgressStyle::with_template(
        "{elapsed_precise} [{wide_bar}] {human_pos}/{human_len} rows, {rate}, ETA {eta}",
    )
    .expect("the template is valid")
    .with_key(
        "rate",
        |state: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
            let r = state.per_sec();
            let _ = if r >= 1e6 {
                write!(w, "{:.2}M rows/s", r / 1e6)
            } else {
                write!(w, "{:.0}k rows/s", r / 1e3)
            };
        },
    )
    .progress_chars("=> ");
    pb.set_style(style);
    pb
}
