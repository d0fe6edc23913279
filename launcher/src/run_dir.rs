//! The run directory: the effective config, the validation log, checkpoints and the
//! final model. Files other than the append-only log are written atomically (a
//! temporary file in the same directory, then a rename), so a crash never leaves a
//! half-written model behind.

use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;
use learner::QNetwork;

use crate::config::TrainConfig;

/// A run's directory on disk.
#[derive(Clone, Debug)]
pub struct RunDir {
    path: PathBuf,
}

impl RunDir {
    /// Name of the effective config inside a run directory.
    pub const CONFIG: &'static str = "config.toml";
    /// Name of the final model.
    pub const MODEL: &'static str = "model.bin";
    /// Name of the newest checkpoint.
    pub const CHECKPOINT: &'static str = "checkpoint.bin";
    /// Name of the learner's account of the run.
    pub const SUMMARY: &'static str = "summary.json";

    /// Creates the directory (which must not hold an earlier run) and writes the config
    /// into it, so an unwritable place fails before training starts.
    ///
    /// # Errors
    /// If the directory holds a run already or cannot be written.
    pub fn create(path: &Path, config: &TrainConfig) -> anyhow::Result<Self> {
        if path.join(Self::CONFIG).exists() {
            anyhow::bail!("{} already holds a run; choose another --run-dir", path.display());
        }
        fs::create_dir_all(path).with_context(|| format!("creating the run directory {}", path.display()))?;
        let run = Self { path: path.to_owned() };
        let text = toml::to_string_pretty(config).context("serialising the config")?;
        run.write(Self::CONFIG, text.as_bytes())?;
        Ok(run)
    }

    /// An existing run directory.
    pub fn open(path: &Path) -> Self {
        Self { path: path.to_owned() }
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
        toml::from_str(&text).with_context(|| format!("parsing {}", path.display()))
    }

    /// A CSV writer appending to `validation.csv`.
    ///
    /// # Errors
    /// If the file cannot be created.
    pub fn validation_log(&self) -> anyhow::Result<csv::Writer<File>> {
        let path = self.path.join("validation.csv");
        csv::Writer::from_path(&path).with_context(|| format!("creating {}", path.display()))
    }

    /// Saves `network` as a burn record under `name`.
    ///
    /// # Errors
    /// If serialising or writing fails.
    pub fn write_model(&self, name: &str, network: &QNetwork) -> anyhow::Result<()> {
        let bytes = network.to_bytes().context("serialising the network")?;
        self.write(name, &bytes)
    }

    /// Writes `bytes` as the file `name`, atomically.
    ///
    /// # Errors
    /// If the file cannot be written.
    pub fn write(&self, name: &str, bytes: &[u8]) -> anyhow::Result<()> {
        let target = self.path.join(name);
        let temporary = self.path.join(format!(".{name}.partial"));
        let mut file =
            File::create(&temporary).with_context(|| format!("writing {}", temporary.display()))?;
        file.write_all(bytes)
            .and_then(|()| file.sync_all())
            .with_context(|| format!("writing {}", temporary.display()))?;
        fs::rename(&temporary, &target).with_context(|| format!("renaming into {}", target.display()))
    }
}
