//! The progress bar of a training run, the runtime's observer in both modes: episode,
//! env steps/s, updates/s, epsilon and the newest validation.

use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use protocol::LearnerStatus;
use runtime::{Observer, TrainConfig};

/// Rates are measured over windows at least this long.
const RATE_WINDOW_SECONDS: f64 = 0.5;

/// One bar for the run, or a hidden one with `--quiet`.
pub struct Progress {
    bar: ProgressBar,
    config: TrainConfig,
    since: Instant,
    steps_then: u64,
    updates_then: u64,
}

impl Progress {
    /// A bar over the run's episode budget.
    pub fn new(config: &TrainConfig, show: bool) -> Self {
        let bar = if show { ProgressBar::new(config.episodes) } else { ProgressBar::hidden() };
        bar.set_style(
            ProgressStyle::with_template("{elapsed_precise} [{bar:30}] episode {pos}/{len} {msg}")
                .expect("the template is valid")
                .progress_chars("=> "),
        );
        Self { bar, config: config.clone(), since: Instant::now(), steps_then: 0, updates_then: 0 }
    }
}

impl Observer for Progress {
    /// Shows what `status` says.
    fn status(&mut self, status: &LearnerStatus) {
        self.bar.set_position(status.episodes.min(self.config.episodes));
        let seconds = self.since.elapsed().as_secs_f64();
        if seconds < RATE_WINDOW_SECONDS {
            return;
        }
        let last = status.last_validation.map_or_else(|| "–".to_owned(), |v| format!("{v:.1}"));
        self.bar.set_message(format!(
            "{:.0} steps/s, {:.0} updates/s, ε {:.3}, last validation {last}",
            status.env_steps.saturating_sub(self.steps_then) as f64 / seconds,
            status.updates.saturating_sub(self.updates_then) as f64 / seconds,
            self.config.epsilon_at(status.env_steps),
        ));
        (self.since, self.steps_then, self.updates_then) = (Instant::now(), status.env_steps, status.updates);
    }

    /// Prints a line above the bar (or on stderr when it is hidden).
    fn note(&mut self, line: &str) {
        if self.bar.is_hidden() {
            eprintln!("{line}");
        } else {
            self.bar.println(line);
        }
    }

    /// Leaves the bar as it is.
    fn finish(&mut self) {
        self.bar.finish();
    }
}
