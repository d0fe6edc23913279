//! The progress of a training run, the runtime's observer in both modes: a bar (episode,
//! env steps/s, updates/s, epsilon, the newest validation) on a terminal, and where
//! stderr is no terminal (nohup, CI, a pipe) one plain line per validation interval.

use std::io::IsTerminal;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use protocol::LearnerStatus;
use runtime::{Observer, TrainConfig};

/// Rates are measured over windows at least this long.
const RATE_WINDOW_SECONDS: f64 = 0.5;

/// How the run's progress is shown.
enum Shown {
    Bar(ProgressBar),
    Lines { next_episode: u64 },
    Nothing,
}

/// The run's progress display.
pub struct Progress {
    shown: Shown,
    config: TrainConfig,
    started: Instant,
    first_episode: Option<u64>,
    since: Instant,
    steps_then: u64,
    updates_then: u64,
}

impl Progress {
    /// A bar over the run's episode budget on a terminal, plain lines elsewhere, nothing
    /// with `show` false (`--quiet`).
    pub fn new(config: &TrainConfig, show: bool) -> Self {
        let shown = match (show, std::io::stderr().is_terminal()) {
            (false, _) => Shown::Nothing,
            (true, true) => {
                let bar = ProgressBar::new(config.episodes);
                bar.set_style(
                    ProgressStyle::with_template("{elapsed_precise} [{bar:30}] episode {pos}/{len} {msg}")
                        .expect("the template is valid")
                        .progress_chars("=> "),
                );
                Shown::Bar(bar)
            }
            (true, false) => Shown::Lines { next_episode: config.validation_interval },
        };
        let now = Instant::now();
        Self {
            shown,
            config: config.clone(),
            started: now,
            first_episode: None,
            since: now,
            steps_then: 0,
            updates_then: 0,
        }
    }

    /// Env steps/s, updates/s and ε since the last measurement, and the newest
    /// validation, in words.
    fn rates(&mut self, status: &LearnerStatus, seconds: f64) -> String {
        let last = status.last_validation.map_or_else(|| "–".to_owned(), |v| format!("{v:.1}"));
        let line = format!(
            "{:.0} steps/s, {:.0} updates/s, ε {:.3}, last validation {last}",
            status.env_steps.saturating_sub(self.steps_then) as f64 / seconds,
            status.updates.saturating_sub(self.updates_then) as f64 / seconds,
            self.config.epsilon_at(status.env_steps),
        );
        (self.since, self.steps_then, self.updates_then) = (Instant::now(), status.env_steps, status.updates);
        line
    }

    /// The time the rest of the budget takes at the pace since this display began.
    fn eta(&mut self, episodes: u64) -> String {
        let first = *self.first_episode.get_or_insert(episodes);
        let done = episodes.saturating_sub(first);
        if done == 0 {
            return "–".to_owned();
        }
        let left = self.config.episodes.saturating_sub(episodes) as f64;
        let seconds = self.started.elapsed().as_secs_f64() / done as f64 * left;
        humantime::format_duration(std::time::Duration::from_secs(seconds as u64)).to_string()
    }
}

impl Observer for Progress {
    /// Shows what `status` says.
    fn status(&mut self, status: &LearnerStatus) {
        let episode = status.episodes.min(self.config.episodes);
        self.first_episode.get_or_insert(episode);
        let seconds = self.since.elapsed().as_secs_f64();
        match &mut self.shown {
            Shown::Bar(bar) => {
                bar.set_position(episode);
                if seconds >= RATE_WINDOW_SECONDS {
                    let message = self.rates(status, seconds);
                    if let Shown::Bar(bar) = &self.shown {
                        bar.set_message(message);
                    }
                }
            }
            Shown::Lines { next_episode } if episode >= *next_episode => {
                *next_episode =
                    (episode / self.config.validation_interval + 1) * self.config.validation_interval;
                let rates = self.rates(status, seconds.max(1e-9));
                let eta = self.eta(episode);
                eprintln!("episode {episode}/{}: {rates}, ETA {eta}", self.config.episodes);
            }
            Shown::Lines { .. } | Shown::Nothing => {}
        }
    }

    /// Prints a line above the bar (or on stderr without one).
    fn note(&mut self, line: &str) {
        match &self.shown {
            Shown::Bar(bar) => bar.println(line),
            Shown::Lines { .. } | Shown::Nothing => eprintln!("{line}"),
        }
    }

    /// Leaves the bar as it is.
    fn finish(&mut self) {
        if let Shown::Bar(bar) = &self.shown {
            bar.finish();
        }
    }
}
