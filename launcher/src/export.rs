//! `launcher export`: a run's final network as a safetensors or ONNX file, with the run's
//! env, scenario, algorithm and seed in the file's metadata.

use std::path::PathBuf;

use anyhow::Context;
use runtime::{RunDir, UsageError, env_spec};

use crate::cli::{ExportArgs, ExportFormat};

/// Writes the file; returns its path.
///
/// # Errors
/// A usage error for a directory that holds no finished run; file errors.
pub fn run(args: &ExportArgs) -> anyhow::Result<PathBuf> {
    let dir = &args.run_dir;
    let usage = |e: anyhow::Error| UsageError(format!("{}: {e:#}", dir.display()));
    let config = RunDir::open(dir).config().map_err(usage)?;
    let spec = env_spec(config.env, &config.scenario)?;
    let layout = config.network_layout(&spec);
    let snapshot = runtime::load_snapshot(&dir.join(args.which.file()), &layout).map_err(usage)?;
    let metadata = [
        ("env", config.env.to_string()),
        ("scenario", config.scenario.clone()),
        ("algorithm", config.learner.algorithm_name()),
        ("seed", config.seed.to_string()),
        ("episodes", config.episodes.to_string()),
    ];
    let bytes = match args.format {
        ExportFormat::Safetensors => export::safetensors(&layout, &snapshot.parameters, &metadata)?,
        ExportFormat::Onnx => export::onnx(&layout, &snapshot.parameters, &metadata)?,
    };
    // Whole or not at all: a temporary file beside the target, then a rename.
    let name = args.out.file_name().context("--out names no file")?.to_string_lossy().into_owned();
    let temporary = args.out.with_file_name(format!(".{name}.partial"));
    let written = std::fs::write(&temporary, &bytes).and_then(|()| std::fs::rename(&temporary, &args.out));
    if let Err(e) = written {
        drop(std::fs::remove_file(&temporary));
        Err(UsageError(format!("--out {}: cannot write it: {e}", args.out.display())))?;
    }
    Ok(args.out.clone())
}
