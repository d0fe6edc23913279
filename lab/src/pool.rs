//! The one job pool of the lab: child processes of this executable (training runs,
//! tests, bench stages), a bounded number at a time, each with its stderr in a log file
//! and, if asked, its stdout kept in a file only when it succeeds. SIGINT or SIGTERM to
//! the pool reaches every child (each training run saves a checkpoint), so the same
//! command later goes on from where it stopped.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::Context;
use indicatif::ProgressBar;
use runtime::private_file;

/// How often the pool looks at its children.
const POLL_INTERVAL: Duration = Duration::from_millis(100);

/// A child process to run: this executable with `args`.
pub struct Job {
    /// What it is, in words, for progress lines and failures.
    pub what: String,
    /// Its estimated cost, in the units of a [`Tally`]; 0 for a job no tally counts
    /// (a test, a bench stage).
    pub work: f64,
    /// Its command line after the executable.
    pub args: Vec<OsString>,
    /// Where its stderr goes (appended).
    pub log: PathBuf,
    /// Where stdout goes when the job succeeds (written to a temporary file first).
    pub stdout_to: Option<PathBuf>,
}

/// A job that did not succeed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Failure {
    /// The job's [`Job::what`].
    pub what: String,
    /// Its log.
    pub log: PathBuf,
    /// How it ended, in words.
    pub status: String,
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ({}; see {})", self.what, self.status, self.log.display())
    }
}

/// The error of a pool stopped by SIGINT or SIGTERM: whoever runs several pools in turn
/// (`reproduce`) stops at it rather than starting the next, since the signal is heard
/// once.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Interrupted;

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("interrupted; the same command goes on from where this one stopped")
    }
}

impl std::error::Error for Interrupted {}

/// The training runs one invocation has to do, across experiments: how many are done
/// and left, and the time left estimated from the pace so far: the seconds per unit of
/// work that the finished runs took (each run weighed by its estimated cost), times the
/// work left, over the runs that go at a time. Timing each run on its own keeps the
/// estimate steady while runs overlap (a clock over the whole invocation counts none of
/// the work of the runs still going).
#[derive(Clone, Debug, Default)]
pub struct Tally {
    runs: usize,
    done: usize,
    work: f64,
    work_done: f64,
    seconds_done: f64,
}

impl Tally {
    /// Counts a run still to do, of cost `work`.
    pub fn plan(&mut self, work: f64) {
        self.runs += 1;
        self.work += work;
    }

    /// Takes back a run counted by [`Tally::plan`] that needs no training after all (it
    /// was copied from another experiment).
    pub fn unplan(&mut self, work: f64) {
        self.runs = self.runs.saturating_sub(1);
        self.work = (self.work - work).max(0.0);
    }

    /// Counts a run of cost `work` as done after `seconds`, with `parallel` runs going
    /// at a time; returns the progress line.
    fn finished(&mut self, work: f64, seconds: f64, parallel: usize) -> String {
        self.done += 1;
        self.work_done += work;
        self.seconds_done += seconds;
        let left = self.runs.saturating_sub(self.done);
        let mut line = format!("runs: {} done, {left} left", self.done);
        if left > 0 && self.work_done > 0.0 {
            let per_work = self.seconds_done / self.work_done;
            let seconds = per_work * (self.work - self.work_done).max(0.0) / parallel.max(1) as f64;
            line.push_str(&format!(", about {} left at this pace", duration(seconds)));
        }
        line
    }
}

/// `seconds` as hours and minutes, or minutes, or seconds.
fn duration(seconds: f64) -> String {
    let minutes = (seconds / 60.0).round() as u64;
    match minutes {
        _ if seconds < 60.0 => format!("{seconds:.0} s"),
        0..60 => format!("{minutes} min"),
        _ => format!("{} h {} min", minutes / 60, minutes % 60),
    }
}

struct Running {
    job: Job,
    child: Child,
    started: Instant,
}

/// Runs `jobs`, `parallel` at a time, telling `bar` (a hidden bar prints its lines on
/// stderr) and `tally` (of each job with work); returns the jobs that failed. Call `runtime::signals::termination_requested`
/// once before, so a signal is caught rather than fatal.
///
/// # Errors
/// If a child cannot start, or on SIGINT/SIGTERM (forwarded to the children, which save
/// checkpoints): the finished work stays, and the same command goes on with the rest.
pub fn run_jobs(
    jobs: Vec<Job>,
    parallel: usize,
    bar: &ProgressBar,
    tally: &mut Tally,
) -> anyhow::Result<Vec<Failure>> {
    let mut running: Vec<Running> = Vec::new();
    let outcome = drive(jobs, parallel.max(1), bar, tally, &mut running);
    if outcome.is_err() {
        // Whatever stopped the pool stops the runs too (each saves a checkpoint), so
        // no run goes on unwatched while the next invocation starts it again.
        for r in &running {
            // A child already gone needs no signal.
            drop(runtime::signals::interrupt(&r.child));
        }
        for mut r in running {
            drop(r.child.wait());
        }
    }
    outcome
}

fn drive(
    jobs: Vec<Job>,
    parallel: usize,
    bar: &ProgressBar,
    tally: &mut Tally,
    running: &mut Vec<Running>,
) -> anyhow::Result<Vec<Failure>> {
    let mut pending = jobs.into_iter();
    let mut failures = Vec::new();
    loop {
        if runtime::signals::termination_requested() {
            return Err(Interrupted.into());
        }
        while running.len() < parallel {
            let Some(job) = pending.next() else { break };
            let log = private_file()
                .append(true)
                .open(&job.log)
                .with_context(|| format!("opening {}", job.log.display()))?;
            let stdout = match &job.stdout_to {
                Some(path) => Stdio::from(
                    private_file()
                        .truncate(true)
                        .open(partial(path))
                        .with_context(|| format!("creating {}", path.display()))?,
                ),
                None => Stdio::null(),
            };
            let exe = runtime::own_executable()?;
            let child = Command::new(&exe)
                .args(&job.args)
                .stdin(Stdio::null())
                .stdout(stdout)
                .stderr(log)
                .spawn()
                .with_context(|| format!("starting {}", exe.display()))?;
            say(bar, &format!("started {}", job.what));
            running.push(Running { job, child, started: Instant::now() });
        }
        if running.is_empty() {
            return Ok(failures);
        }
        let mut k = 0;
        while k < running.len() {
            let Some(status) = running[k].child.try_wait()? else {
                k += 1;
                continue;
            };
            let done = running.swap_remove(k);
            let seconds = done.started.elapsed().as_secs_f64();
            bar.inc(1);
            let kept = match &done.job.stdout_to {
                Some(path) if status.success() => std::fs::rename(partial(path), path)
                    .with_context(|| format!("keeping {}", path.display())),
                _ => Ok(()),
            };
            if status.success() && kept.is_ok() {
                say(bar, &format!("finished {} in {seconds:.0} s", done.job.what));
            } else {
                let failure = Failure {
                    what: done.job.what.clone(),
                    log: done.job.log.clone(),
                    status: status.to_string(),
                };
                say(bar, &format!("failed: {failure}"));
                failures.push(failure);
            }
            if done.job.work > 0.0 {
                say(bar, &tally.finished(done.job.work, seconds, parallel));
            }
        }
        std::thread::sleep(POLL_INTERVAL);
    }
}

/// Prints a line above the bar, or on stderr when the bar is hidden.
fn say(bar: &ProgressBar, line: &str) {
    if bar.is_hidden() {
        eprintln!("{line}");
    } else {
        bar.println(line);
    }
}

fn partial(path: &Path) -> PathBuf {
    let name = path.file_name().map_or_else(Default::default, |n| n.to_string_lossy().into_owned());
    path.with_file_name(format!(".{name}.partial"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tally_counts_runs_and_weighs_the_time_left_by_their_work() {
        let mut tally = Tally::default();
        for work in [1.0, 1.0, 2.0, 4.0] {
            tally.plan(work);
        }
        // The first run took 10 minutes for one unit: seven units left, two at a time.
        assert_eq!(tally.finished(1.0, 600.0, 2), "runs: 1 done, 3 left, about 35 min left at this pace");
        // The second, beside it, as long: the same pace, six units left.
        assert_eq!(tally.finished(1.0, 600.0, 2), "runs: 2 done, 2 left, about 30 min left at this pace");
        tally.finished(2.0, 1200.0, 2);
        assert_eq!(tally.finished(4.0, 2400.0, 2), "runs: 4 done, 0 left");
        assert_eq!(
            (duration(42.0), duration(120.0), duration(3720.0)),
            ("42 s".into(), "2 min".into(), "1 h 2 min".into())
        );
    }
}
