//! Finished single-process runs of the other experiments under the same `--out`, found
//! by their config: a run of one of those configs is copied, not trained again, as a seed
//! fixes a single-process run (docs/choices.md, "Runs shared between experiments"). The
//! dissertation's experiments share such runs: the algorithm comparisons' DDQN is the
//! sweeps' base preset.

use std::path::{Path, PathBuf};

use anyhow::Context;
use runtime::{RunDir, TrainConfig};

use crate::definition::{Definition, Mode};

/// The file of a run directory that belongs to the process using it, not to the run.
const NOT_COPIED: &str = RunDir::LOCK;

/// The finished single-process runs found under a directory, with their configs.
#[derive(Debug, Default)]
pub struct FinishedRuns {
    runs: Vec<(TrainConfig, PathBuf)>,
}

impl FinishedRuns {
    /// The finished runs of the single-process experiments in `out` other than `except`
    /// (an experiment's own runs are its own to resume). An experiment or run that
    /// cannot be read is passed over: it is only not copied from.
    pub fn under(out: &Path, except: &Path) -> Self {
        let entries = |dir: &Path| -> Vec<PathBuf> {
            let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
                .map(|entries| entries.filter_map(|e| Some(e.ok()?.path())).collect())
                .unwrap_or_default();
            paths.sort();
            paths
        };
        let single_process = |experiment: &Path| {
            std::fs::read_to_string(experiment.join("experiment.toml"))
                .ok()
                .and_then(|text| toml::from_str::<Definition>(&text).ok())
                .is_some_and(|definition| definition.mode == Mode::SingleProcess)
        };
        let mut runs = Vec::new();
        for experiment in entries(out).into_iter().filter(|e| e != except && single_process(e)) {
            for label in entries(&experiment).into_iter().filter(|p| p.is_dir()) {
                for run in entries(&label) {
                    let is_seed =
                        run.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with("seed-"));
                    if is_seed
                        && run_state(&run) == RunState::Finished
                        && let Ok(config) = RunDir::open(&run).config()
                    {
                        runs.push((config, run));
                    }
                }
            }
        }
        Self { runs }
    }

    /// A finished run of `config` (its seed included), if there is one.
    pub fn of(&self, config: &TrainConfig) -> Option<&Path> {
        self.runs.iter().find(|(c, _)| c == config).map(|(_, run)| run.as_path())
    }
}

/// Where a run stands on disk.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum RunState {
    Finished,
    Checkpointed,
    /// Started, but stopped before its first checkpoint: it starts again.
    Unfinished,
    Absent,
}

pub(crate) fn run_state(dir: &Path) -> RunState {
    let has = |name: &str| dir.join(name).exists();
    if has(RunDir::MODEL) && has(RunDir::SUMMARY) {
        RunState::Finished
    } else if has(RunDir::CHECKPOINT) {
        RunState::Checkpointed
    } else if dir.exists() {
        RunState::Unfinished
    } else {
        RunState::Absent
    }
}

/// Copies the run directory `from` to `to` (which must not exist) through a temporary
/// sibling renamed at the end, so an interrupted copy leaves no half run behind.
///
/// # Errors
/// If a file cannot be read or written.
pub fn copy_run(from: &Path, to: &Path) -> anyhow::Result<()> {
    let name = to.file_name().and_then(|n| n.to_str()).context("a run directory has a name")?;
    let partial = to.with_file_name(format!(".{name}.copying"));
    if partial.exists() {
        std::fs::remove_dir_all(&partial).with_context(|| format!("removing {}", partial.display()))?;
    }
    copy_tree(from, &partial)?;
    std::fs::rename(&partial, to)
        .with_context(|| format!("renaming {} to {}", partial.display(), to.display()))
}

fn copy_tree(from: &Path, to: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(to).with_context(|| format!("creating {}", to.display()))?;
    for entry in std::fs::read_dir(from).with_context(|| format!("reading {}", from.display()))? {
        let entry = entry.with_context(|| format!("reading {}", from.display()))?;
        let (source, target) = (entry.path(), to.join(entry.file_name()));
        if entry.file_name() == NOT_COPIED {
            continue;
        }
        if entry.file_type()?.is_dir() {
            copy_tree(&source, &target)?;
        } else {
            std::fs::copy(&source, &target)
                .with_context(|| format!("copying {} to {}", source.display(), target.display()))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn finished_run(dir: &Path, config: &TrainConfig) {
        std::fs::create_dir_all(dir.join("tb")).unwrap();
        RunDir::open(dir).write_config(config).unwrap();
        for file in [RunDir::MODEL, RunDir::SUMMARY, "tb/events", RunDir::LOCK] {
            std::fs::write(dir.join(file), file).unwrap();
        }
    }

    fn experiment(dir: &Path, mode: &str) {
        std::fs::create_dir_all(dir).unwrap();
        let text = format!("name = \"x\"\ntitle = \"t\"\nmode = \"{mode}\"\n");
        std::fs::write(dir.join("experiment.toml"), text).unwrap();
    }

    /// Only other single-process experiments' finished runs are found, by config and
    /// seed; a copy has every file of the run but the process's lock.
    #[test]
    fn finished_runs_of_other_single_process_experiments_are_found_and_copied() {
        let out = tempfile::tempdir().unwrap();
        let config = |seed| TrainConfig {
            seed,
            ..TrainConfig::preset(runtime::Preset::MountaincarBase, envs::EnvId::MountainCarV1)
        };
        experiment(&out.path().join("a"), "single-process");
        finished_run(&out.path().join("a/ddqn/seed-1"), &config(1));
        std::fs::create_dir_all(out.path().join("a/ddqn/seed-2")).unwrap(); // unfinished
        RunDir::open(&out.path().join("a/ddqn/seed-2")).write_config(&config(2)).unwrap();
        experiment(&out.path().join("d"), "distributed");
        finished_run(&out.path().join("d/ddqn/seed-3"), &config(3));
        experiment(&out.path().join("b"), "single-process");
        finished_run(&out.path().join("b/base/seed-4"), &config(4));

        let found = FinishedRuns::under(out.path(), &out.path().join("b"));
        assert_eq!(found.of(&config(1)), Some(out.path().join("a/ddqn/seed-1").as_path()));
        for seed in [2, 3, 4, 5] {
            assert_eq!(found.of(&config(seed)), None, "seed {seed}");
        }

        let to = out.path().join("b/base/seed-1");
        copy_run(&out.path().join("a/ddqn/seed-1"), &to).unwrap();
        assert_eq!(run_state(&to), RunState::Finished);
        assert_eq!(RunDir::open(&to).config().unwrap(), config(1));
        assert_eq!(std::fs::read_to_string(to.join("tb/events")).unwrap(), "tb/events");
        assert!(!to.join(RunDir::LOCK).exists());
        assert!(!out.path().join("b/base/.seed-1.copying").exists());
    }
}
