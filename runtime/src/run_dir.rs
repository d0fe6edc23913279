//! The run directory: the effective config, the validation log, checkpoints and the
//! final model. Files other than the append-only log are written atomically (a
//! temporary file in the same directory, then a rename), so a crash never leaves a
//! half-written model behind; the files the program reads back (checkpoint, model) are
//! sealed with a checksum, so a damaged one is refused rather than half-read. A run's
//! files are its user's alone: the directory it creates is `rwx------`, every file
//! `rw-------`.

use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::os::unix::fs::{DirBuilderExt, OpenOptionsExt};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use actor::QFunction;
use anyhow::{Context, bail};
use learner::{Backend, QNetwork};
use protocol::{NetworkLayout, WeightSnapshot};
use serde::Serialize;

use crate::UsageError;
use crate::config::{TrainConfig, merge};

/// A run's directory on disk. One made by [`RunDir::create`] or [`RunDir::resume`] holds
/// the run's lock (an exclusive `flock` on its `.lock` file) until its last clone is
/// dropped, so no second launcher trains in it meanwhile.
#[derive(Clone, Debug)]
pub struct RunDir {
    path: PathBuf,
    _lock: Option<Arc<File>>,
}

impl RunDir {
    /// Name of the effective config inside a run directory.
    pub const CONFIG: &'static str = "config.toml";
    /// Name of the final model.
    pub const MODEL: &'static str = "model.bin";
    /// Name of the model that validated best so far (the network that was validated).
    pub const BEST: &'static str = "best.bin";
    /// Name of the network whose every parameter is the mean of the last validated
    /// networks', written at the end of a run where `average_last` says so.
    pub const AVERAGED: &'static str = "averaged.bin";
    /// Name of the network validated at `episode`, kept where `keep_validated` says so.
    pub fn validated(episode: u64) -> String {
        format!("validated-{episode}.bin")
    }
    /// Name of the newest checkpoint.
    pub const CHECKPOINT: &'static str = "checkpoint.bin";
    /// Name of the learner's account of the run.
    pub const SUMMARY: &'static str = "summary.json";
    /// Name of the validation log.
    pub const VALIDATION: &'static str = "validation.csv";
    /// Name of the file whose `flock` says a launcher is using the run.
    pub const LOCK: &'static str = ".lock";

    /// Creates the directory and writes the config into it, so an unwritable place fails
    /// before training starts; holds the run's lock from before the first write.
    ///
    /// # Errors
    /// A usage error if the path is a symbolic link or not a directory, if the directory
    /// holds a run already or anything else (it may exist if empty), if another launcher
    /// holds it, or if it cannot be written.
    pub fn create(path: &Path, config: &TrainConfig) -> anyhow::Result<Self> {
        let refuse = |problem: String| UsageError(format!("--run-dir {}: {problem}", path.display()));
        match fs::symlink_metadata(path) {
            Ok(meta) if meta.file_type().is_symlink() => {
                let target = fs::read_link(path).map_or_else(|_| "?".into(), |t| t.display().to_string());
                Err(refuse(format!("it is a symbolic link (to {target}); name a directory of its own")))?;
            }
            Ok(meta) if !meta.is_dir() => Err(refuse("it is not a directory".to_owned()))?,
            Ok(_) => check_holds_nothing(path).map_err(refuse)?,
            // Created private, so there is no moment when others may look in.
            Err(_) => fs::DirBuilder::new()
                .recursive(true)
                .mode(0o700)
                .create(path)
                .map_err(|e| refuse(format!("cannot create it: {e}")))?,
        }
        let lock = lock(path).map_err(refuse)?;
        // Checked again under the lock: a launcher that raced this one may have begun.
        check_holds_nothing(path).map_err(refuse)?;
        let run = Self { path: path.to_owned(), _lock: Some(Arc::new(lock)) };
        run.write_config(config).map_err(|e| refuse(format!("cannot write into it: {e:#}")))?;
        Ok(run)
    }

    /// The run in `path` to go on with, locked, and its config: one with a checkpoint
    /// that has not finished, made with the config its `config.toml` says.
    ///
    /// # Errors
    /// If another launcher holds it, it holds no run, a finished one, none with a
    /// checkpoint, or a checkpoint of another config (naming each difference).
    pub fn resume(path: &Path) -> anyhow::Result<(Self, TrainConfig)> {
        // Checked before the lock file is made: nothing is written into a directory that
        // holds no run.
        check_holds_a_run(path)?;
        let lock = lock(path).map_err(anyhow::Error::msg)?;
        let run = Self { path: path.to_owned(), _lock: Some(Arc::new(lock)) };
        let config = run.resumable()?;
        Ok((run, config))
    }

    /// The config of the finished run in `from`, to extend ([`RunDir::extend`]): one with
    /// its final model, its summary and a checkpoint made with that config.
    ///
    /// # Errors
    /// If it holds no run, one that has not finished (which `--resume` goes on with), or
    /// none with a sound checkpoint of its config.
    pub fn finished(from: &Path) -> anyhow::Result<TrainConfig> {
        check_holds_a_run(from)?;
        let run = Self::open(from);
        if !run.has_finished() {
            bail!(
                "the run has not finished (no {} and {}); go on with it by `--resume {}`",
                Self::MODEL,
                Self::SUMMARY,
                from.display()
            );
        }
        run.checkpointed_config()
    }

    /// A new run in `into`, locked, that goes on from the finished run in `from` with
    /// `config` (its config with another episode budget): `from`'s checkpoint, validation
    /// log, best model, kept validated networks and scalar logs copied, so `--resume`'s code trains it on; `from`
    /// is only read.
    ///
    /// # Errors
    /// [`RunDir::create`]'s, and if a file cannot be copied.
    pub fn extend(from: &Path, into: &Path, config: &TrainConfig) -> anyhow::Result<Self> {
        let run = Self::create(into, config)?;
        let validated = fs::read_dir(from)
            .with_context(|| format!("reading {}", from.display()))?
            .filter_map(|entry| entry.ok().map(|entry| PathBuf::from(entry.file_name())))
            .filter(|name| name.to_str().is_some_and(|n| n.starts_with("validated-") && n.ends_with(".bin")));
        let copied = [Self::CHECKPOINT, Self::VALIDATION, Self::BEST, scalars::CSV]
            .into_iter()
            .map(PathBuf::from)
            .chain(validated)
            .chain(
                scalars::event_file(from).and_then(|file| file.strip_prefix(from).ok().map(Path::to_owned)),
            )
            .filter(|name| from.join(name).is_file())
            .try_for_each(|name| run.copy_in(&from.join(&name), &name));
        copied.with_context(|| {
            format!(
                "copying the run in {} into {} (which is no whole run now: remove it before trying again)",
                from.display(),
                into.display()
            )
        })?;
        Ok(run)
    }

    /// Copies the file `source` to `name` in the run (a file or one in a directory of
    /// the run's, made private if missing), atomically.
    fn copy_in(&self, source: &Path, name: &Path) -> anyhow::Result<()> {
        let bytes = fs::read(source).with_context(|| format!("reading {}", source.display()))?;
        let file_name = name.file_name().and_then(|n| n.to_str());
        let file_name = file_name.with_context(|| format!("{} is no UTF-8 file name", name.display()))?;
        let dir = self.path.join(name.parent().unwrap_or(Path::new("")));
        fs::DirBuilder::new()
            .recursive(true)
            .mode(0o700)
            .create(&dir)
            .with_context(|| format!("creating {}", dir.display()))?;
        Self::open(&dir).write(file_name, &bytes)
    }

    /// Writes `config` as the run's effective config.
    ///
    /// # Errors
    /// If it cannot be written.
    pub fn write_config(&self, config: &TrainConfig) -> anyhow::Result<()> {
        let text = toml::to_string_pretty(config).context("serialising the config")?;
        self.write(Self::CONFIG, text.as_bytes())
    }

    /// An existing run directory, not locked: for reading a run, or for a process of a
    /// run whose launcher holds the lock.
    pub fn open(path: &Path) -> Self {
        Self { path: path.to_owned(), _lock: None }
    }

    fn resumable(&self) -> anyhow::Result<TrainConfig> {
        if self.has_finished() {
            bail!(
                "the run finished (it has {} and {}); nothing to resume: train it on in a new directory \
                 with `launcher --extend {} --episodes N`",
                Self::MODEL,
                Self::SUMMARY,
                self.path.display()
            );
        }
        self.checkpointed_config()
    }

    /// Whether the run finished: it has its final model and its summary.
    fn has_finished(&self) -> bool {
        self.path.join(Self::MODEL).exists() && self.path.join(Self::SUMMARY).exists()
    }

    /// The run's config, checked against its newest checkpoint, which must be there.
    fn checkpointed_config(&self) -> anyhow::Result<TrainConfig> {
        let config = self.config()?;
        let checkpoint = self.path.join(Self::CHECKPOINT);
        if !checkpoint.exists() {
            bail!("the run has no {} yet (one is written at each validation)", Self::CHECKPOINT);
        }
        let payload = read_sealed(&checkpoint, Sealed::Checkpoint)?;
        check_made_with(&checkpoint, &payload, &config)?;
        Ok(config)
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Reads the run's effective config.
    ///
    /// # Errors
    /// If it is missing or malformed.
    pub fn config(&self) -> anyhow::Result<TrainConfig> {
        let path = self.path.join(Self::CONFIG);
        let text = fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
        parse_config(&text).with_context(|| format!("parsing {}", path.display()))
    }

    /// A CSV writer of a new log `name`, with a header line (an earlier file is emptied).
    ///
    /// # Errors
    /// If the file cannot be created.
    pub(crate) fn new_log(&self, name: &str) -> anyhow::Result<csv::Writer<File>> {
        let path = self.path.join(name);
        let file = private_file().truncate(true).open(&path);
        let file = file.with_context(|| format!("creating {}", path.display()))?;
        Ok(csv::Writer::from_writer(file))
    }

    /// A CSV writer appending to `validation.csv`, which holds exactly the `earlier`
    /// rows: none for a new run, those of the checkpoint for a resumed one (rows logged
    /// after the checkpoint are dropped, and come again).
    ///
    /// # Errors
    /// If the file cannot be written.
    pub fn validation_log<Row: Serialize>(&self, earlier: &[Row]) -> anyhow::Result<csv::Writer<File>> {
        if earlier.is_empty() {
            return self.new_log(Self::VALIDATION);
        }
        let path = self.path.join(Self::VALIDATION);
        let mut text = csv::Writer::from_writer(Vec::new());
        earlier.iter().try_for_each(|row| text.serialize(row)).context("serialising the validation log")?;
        self.write(Self::VALIDATION, &text.into_inner().context("serialising the validation log")?)?;
        let file =
            private_file().append(true).open(&path).with_context(|| format!("opening {}", path.display()))?;
        Ok(csv::WriterBuilder::new().has_headers(false).from_writer(file))
    }

    /// Saves `network` as a sealed burn record under `name`.
    ///
    /// # Errors
    /// If serialising or writing fails.
    pub fn write_model(&self, name: &str, network: &QNetwork) -> anyhow::Result<()> {
        let bytes = network.to_bytes().context("serialising the network")?;
        self.write_sealed(name, Sealed::Model, &bytes)
    }

    /// Writes `payload` as the file `name`, sealed and atomically.
    ///
    /// # Errors
    /// If the file cannot be written.
    pub fn write_sealed(&self, name: &str, kind: Sealed, payload: &[u8]) -> anyhow::Result<()> {
        let mut bytes = Vec::with_capacity(SEAL_HEADER + payload.len());
        bytes.extend_from_slice(SEAL_MAGIC);
        bytes.extend_from_slice(&kind.version().to_le_bytes());
        bytes.extend_from_slice(&crc32fast::hash(payload).to_le_bytes());
        bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        bytes.extend_from_slice(payload);
        self.write(name, &bytes)
    }

    /// Where the newest checkpoint is and how to go on from it, for error messages: a
    /// run stopped before its first validation has none.
    pub fn resume_hint(&self) -> String {
        let checkpoint = self.path.join(Self::CHECKPOINT);
        if checkpoint.exists() {
            format!(
                "the newest checkpoint is {}; go on from it with `launcher --resume {}`",
                checkpoint.display(),
                self.path.display()
            )
        } else {
            "no checkpoint was written yet (one is written at each validation)".to_owned()
        }
    }

    /// Writes `bytes` as the file `name`, atomically.
    ///
    /// # Errors
    /// If the file cannot be written.
    pub fn write(&self, name: &str, bytes: &[u8]) -> anyhow::Result<()> {
        let target = self.path.join(name);
        let temporary = self.path.join(format!(".{name}.partial"));
        let written = private_file()
            .truncate(true)
            .open(&temporary)
            .and_then(|mut file| file.write_all(bytes).and_then(|()| file.sync_all()))
            .with_context(|| format!("writing {}", temporary.display()))
            .and_then(|()| {
                fs::rename(&temporary, &target).with_context(|| format!("renaming into {}", target.display()))
            })
            // The rename is durable once the directory is: until then a power cut may
            // leave the old file (never a mix of both).
            .and_then(|()| sync_directory(&self.path));
        if written.is_err() {
            // The old file stays whole; the partial one would only take space.
            drop(fs::remove_file(&temporary));
        }
        written
    }
}

/// A config as `config.toml` and checkpoints hold it. Merged into nothing, so a config
/// written before the learner's axes, naming its `learner.algorithm` instead, reads as
/// the axes it meant; every key must be there.
pub(crate) fn parse_config(text: &str) -> anyhow::Result<TrainConfig> {
    let saved = toml::from_str(text)?;
    let mut table = toml::Table::new();
    merge(&mut table, saved).map_err(anyhow::Error::msg)?;
    Ok(table.try_into()?)
}

/// Checks that the checkpoint `payload` (of the file at `path`) was made with `config`,
/// all but the episode budget, which `--resume --episodes` may change.
///
/// # Errors
/// Naming each key whose value differs, with both values.
pub(crate) fn check_made_with(path: &Path, payload: &[u8], config: &TrainConfig) -> anyhow::Result<()> {
    // A checkpoint's first field is the TOML of its config (learner_loop.rs's
    // `Checkpoint`), so it is read without decoding the rest.
    let (text, _): (String, _) = postcard::take_from_bytes(payload)
        .with_context(|| format!("{} does not begin with a config", path.display()))?;
    let made_with =
        parse_config(&text).with_context(|| format!("reading the config in {}", path.display()))?;
    let differences = config_differences(&TrainConfig { episodes: config.episodes, ..made_with }, config);
    if !differences.is_empty() {
        bail!(
            "{} was made with another config than {}: {}; only --episodes may change on --resume",
            path.display(),
            RunDir::CONFIG,
            differences.join(", ")
        );
    }
    Ok(())
}

/// Each key whose value differs between `before` and `now`, as `key: before → now`.
fn config_differences(before: &TrainConfig, now: &TrainConfig) -> Vec<String> {
    fn flat(prefix: &str, table: &toml::Table, out: &mut Vec<(String, String)>) {
        for (key, value) in table {
            match value {
                toml::Value::Table(inner) => flat(&format!("{prefix}{key}."), inner, out),
                value => out.push((format!("{prefix}{key}"), value.to_string())),
            }
        }
    }
    let keys = |config: &TrainConfig| {
        let mut out = Vec::new();
        flat("", &toml::Table::try_from(config).expect("a config serialises to TOML"), &mut out);
        out.into_iter().collect::<std::collections::BTreeMap<_, _>>()
    };
    let (before, now) = (keys(before), keys(now));
    now.iter()
        .filter_map(|(key, value)| {
            let old = before.get(key).map_or("(none)", String::as_str);
            (old != value).then(|| format!("{key}: {old} there, {value} now"))
        })
        .collect()
}

/// Fails unless `path` holds a run's config.
fn check_holds_a_run(path: &Path) -> anyhow::Result<()> {
    if !path.join(RunDir::CONFIG).is_file() {
        bail!("it holds no run (no {})", RunDir::CONFIG);
    }
    Ok(())
}

/// Fails unless `path` holds nothing but a run's lock file.
fn check_holds_nothing(path: &Path) -> Result<(), String> {
    let entries = fs::read_dir(path).map_err(|e| format!("cannot read it: {e}"))?;
    let mut names: Vec<String> = entries
        .filter_map(Result::ok)
        .map(|entry| entry.file_name().to_string_lossy().into_owned())
        .filter(|name| name != RunDir::LOCK)
        .collect();
    names.sort();
    if names.iter().any(|name| name == RunDir::CONFIG) {
        return Err("it holds a run already; choose another --run-dir, or --resume it".to_owned());
    }
    match names.first() {
        None => Ok(()),
        Some(first) => Err(format!(
            "it is not empty ({} entries, such as {first}) and holds no run; choose a new or empty directory",
            names.len()
        )),
    }
}

/// Takes the exclusive lock of the run in `path`, which must be a directory.
fn lock(path: &Path) -> Result<File, String> {
    let file = private_file()
        .custom_flags(libc::O_NOFOLLOW)
        .open(path.join(RunDir::LOCK))
        .map_err(|e| format!("cannot create its lock file {}: {e}", RunDir::LOCK))?;
    file.try_lock().map_err(|e| match e {
        fs::TryLockError::WouldBlock => {
            "another launcher is using this run (it holds the run's lock); wait for it or stop it".to_owned()
        }
        fs::TryLockError::Error(e) => format!("cannot lock it: {e}"),
    })?;
    Ok(file)
}

/// Makes the entries of the directory `path` (a rename into it) durable.
fn sync_directory(path: &Path) -> anyhow::Result<()> {
    File::open(path).and_then(|dir| dir.sync_all()).with_context(|| format!("syncing {}", path.display()))
}

/// Options that create a file readable and writable by its owner only.
pub fn private_file() -> OpenOptions {
    let mut options = OpenOptions::new();
    options.write(true).create(true).mode(0o600);
    options
}

const SEAL_MAGIC: &[u8; 8] = b"RLSHAPE\0";

/// What a sealed file holds, each with the version of its format: a file of another
/// version is refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sealed {
    /// A network (`model.bin`): burn's record, version 1.
    Model,
    /// A learner loop's state (`checkpoint.bin`): version 2 since the replay memory keeps
    /// each transition's step count (n-step returns), 3 since it begins with the config it
    /// was made with.
    Checkpoint,
}

impl Sealed {
    fn version(self) -> u32 {
        match self {
            Self::Model => 1,
            Self::Checkpoint => 3,
        }
    }
}
/// Magic, version, CRC-32 of the payload, payload length.
const SEAL_HEADER: usize = 8 + 4 + 4 + 8;

/// The payload of a file written by [`RunDir::write_sealed`].
///
/// # Errors
/// If the file cannot be read, is not sealed by this program, is of another format
/// version, is truncated or longer than it says, or fails its checksum; each names the file.
pub fn read_sealed(path: &Path, kind: Sealed) -> anyhow::Result<Vec<u8>> {
    let mut bytes = fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let name = path.display();
    if bytes.len() < SEAL_HEADER || &bytes[..8] != SEAL_MAGIC {
        bail!("{name} is not a checkpoint or model written by this program");
    }
    let word = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().expect("4 bytes"));
    let (version, checksum) = (word(8), word(12));
    let length = u64::from_le_bytes(bytes[16..24].try_into().expect("8 bytes"));
    let ours = kind.version();
    if version != ours {
        let hint = match (kind, version) {
            (Sealed::Checkpoint, 1) => " (a checkpoint from before n-step returns: its run cannot go on)",
            (Sealed::Checkpoint, 2) => {
                " (a checkpoint from before checkpoints kept their config: its run cannot go on)"
            }
            _ => "",
        };
        bail!("{name} has format version {version}; this launcher reads version {ours}{hint}");
    }
    let found = (bytes.len() - SEAL_HEADER) as u64;
    if found != length {
        bail!(
            "{name} is truncated or damaged: it should hold {length} bytes after its header, it holds {found}"
        );
    }
    let payload = bytes.split_off(SEAL_HEADER);
    if crc32fast::hash(&payload) != checksum {
        bail!("{name} is damaged: its checksum does not match its contents");
    }
    Ok(payload)
}

/// The weights of a saved model, as the learner publishes them.
///
/// # Errors
/// If the file is missing or does not hold a network of `layout`.
pub fn load_snapshot(path: &Path, layout: &NetworkLayout) -> anyhow::Result<WeightSnapshot> {
    let bytes = read_sealed(path, Sealed::Model)?;
    let network = QNetwork::from_bytes(layout, bytes, &Backend::Flex.device())
        .with_context(|| format!("{} is not a model of this run's network", path.display()))?;
    Ok(WeightSnapshot {
        version: 0,
        learner_updates: 0,
        env_steps: 0,
        layout: layout.clone(),
        parameters: network.parameters(),
    })
}

/// One network whose every parameter is the mean of the members' (snapshots of one run:
/// averaged far apart, weights need not act as their networks do together).
///
/// # Errors
/// If there are no members or their layouts differ.
pub fn mean_weights(members: &[WeightSnapshot]) -> anyhow::Result<WeightSnapshot> {
    let (first, others) = members.split_first().context("a mean of no networks")?;
    let mut mean = first.clone();
    for member in others {
        anyhow::ensure!(member.layout == mean.layout, "the networks averaged differ in layout");
        mean.parameters.iter_mut().zip(&member.parameters).for_each(|(total, p)| *total += p);
    }
    #[expect(clippy::cast_precision_loss, reason = "a handful of members")]
    let count = members.len() as f32;
    mean.parameters.iter_mut().for_each(|p| *p /= count);
    Ok(mean)
}

/// The Q-function of a saved model, for evaluation.
///
/// # Errors
/// If the file is missing or does not hold a network of `layout`.
pub fn load_model(path: &Path, layout: &NetworkLayout) -> anyhow::Result<QFunction> {
    QFunction::new(&load_snapshot(path, layout)?).map_err(anyhow::Error::msg)
}

/// Where a run's files go by default: `runs/ENV-TIMESTAMP`.
pub fn default_run_dir(config: &TrainConfig) -> PathBuf {
    let stamp = humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string().replace(':', "");
    PathBuf::from("runs").join(format!("{}-{stamp}", config.env))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The mean of snapshots is every parameter's mean; snapshots of other layouts, or
    /// none, have none.
    #[test]
    fn a_mean_of_weights_is_each_parameters_mean() {
        let layout = NetworkLayout::scaled(&[(0.0, 1.0)], vec![2], 2, false);
        let snapshot = |parameters: Vec<f32>, layout: &NetworkLayout| WeightSnapshot {
            version: 1,
            learner_updates: 0,
            env_steps: 0,
            layout: layout.clone(),
            parameters,
        };
        let count = layout.parameter_count();
        let ones = snapshot(vec![1.0; count], &layout);
        let ramp = snapshot((0..count).map(|i| i as f32).collect(), &layout);
        let mean = mean_weights(&[ones.clone(), ramp]).unwrap();
        assert_eq!(mean.parameters, (0..count).map(|i| (1.0 + i as f32) / 2.0).collect::<Vec<_>>());
        assert_eq!(mean_weights(std::slice::from_ref(&ones)).unwrap(), ones);
        let wider = NetworkLayout::scaled(&[(0.0, 1.0)], vec![3], 2, false);
        let other = snapshot(vec![0.0; wider.parameter_count()], &wider);
        assert!(mean_weights(&[ones, other]).unwrap_err().to_string().contains("differ in layout"));
        assert!(mean_weights(&[]).unwrap_err().to_string().contains("no networks"));
    }

    /// A config.toml written before the learner's axes named `learner.algorithm`.
    #[test]
    fn a_config_that_names_its_algorithm_reads_as_its_axes() {
        let dir = tempfile::tempdir().unwrap();
        let config = crate::config::tests::small_config(1);
        let run = RunDir::create(&dir.path().join("run"), &config).unwrap();
        let mut table = toml::Table::try_from(&config).unwrap();
        let learner = table["learner"].as_table_mut().unwrap();
        for axis in ["target", "network", "replay"] {
            learner.remove(axis).unwrap();
        }
        learner.insert("algorithm".into(), "per".into());
        run.write(RunDir::CONFIG, toml::to_string(&table).unwrap().as_bytes()).unwrap();
        let read = run.config().unwrap();
        assert_eq!(read.learner.algorithm(), Some(learner::Algorithm::Per));
        assert_eq!(read, TrainConfig { learner: read.learner.clone(), ..config });
        run.write(RunDir::CONFIG, b"[learner]\nalgorithm = \"per\"\n").unwrap();
        assert!(format!("{:#}", run.config().unwrap_err()).contains("missing field"));
    }

    #[test]
    fn sealed_files_round_trip_and_every_damage_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let run = RunDir::open(dir.path());
        let payload: Vec<u8> = (0..=255).collect();
        run.write_sealed("x.bin", Sealed::Model, &payload).unwrap();
        let path = dir.path().join("x.bin");
        assert_eq!(read_sealed(&path, Sealed::Model).unwrap(), payload);
        let good = fs::read(&path).unwrap();
        let refusal = |bytes: &[u8]| {
            fs::write(&path, bytes).unwrap();
            read_sealed(&path, Sealed::Model).unwrap_err().to_string()
        };
        assert!(refusal(&good[..100]).contains("truncated"));
        assert!(refusal(&good[..10]).contains("not a checkpoint or model"));
        let mut flipped = good.clone();
        flipped[200] ^= 1;
        assert!(refusal(&flipped).contains("checksum does not match"));
        let mut other_version = good.clone();
        other_version[8] = 2;
        assert!(refusal(&other_version).contains("format version 2; this launcher reads version 1"));
        let missing = read_sealed(&dir.path().join("missing.bin"), Sealed::Model).unwrap_err();
        assert!(missing.to_string().contains("reading"));
        // A checkpoint of the format before n-step returns is refused, naming it.
        run.write_sealed("old.bin", Sealed::Model, &payload).unwrap();
        let old = read_sealed(&dir.path().join("old.bin"), Sealed::Checkpoint).unwrap_err().to_string();
        assert!(
            old.contains("format version 1; this launcher reads version 3 (a checkpoint from before"),
            "{old}"
        );
    }

    /// A run extended from a finished one takes its kept validated networks with the
    /// rest, byte for byte, and nothing else of the directory.
    #[test]
    fn an_extended_run_takes_the_validated_networks_kept() {
        let dir = tempfile::tempdir().unwrap();
        let config = crate::config::tests::small_config(1);
        let from = RunDir::create(&dir.path().join("from"), &config).unwrap();
        for (name, bytes) in [
            (RunDir::validated(2), b"two".as_slice()),
            (RunDir::validated(4), b"four"),
            (RunDir::BEST.to_owned(), b"best"),
            ("notes.txt".to_owned(), b"mine"),
        ] {
            from.write(&name, bytes).unwrap();
        }
        let into = RunDir::extend(from.path(), &dir.path().join("into"), &config).unwrap();
        for name in [RunDir::validated(2), RunDir::validated(4), RunDir::BEST.to_owned()] {
            assert_eq!(
                fs::read(into.path().join(&name)).unwrap(),
                fs::read(from.path().join(&name)).unwrap()
            );
        }
        assert!(!into.path().join("notes.txt").exists());
    }
}
