//! `launcher imitate`: resolve the network's config as training does, then teach it the
//! policy (`runtime::imitate`), one line per epoch on stderr.

use std::path::PathBuf;

use runtime::{ImitationOrders, TrainConfig, UsageError, default_run_dir, imitate};

use crate::cli::ImitateArgs;
use crate::eval::default_threads;

/// Runs `launcher imitate`; gives back the run directory.
pub fn run(args: &ImitateArgs) -> anyhow::Result<PathBuf> {
    let mut overlay = toml::Table::new();
    let flags = [
        ("env", args.env.map(|id| id.name().to_owned().into())),
        ("preset", args.preset.map(|preset| preset.name().to_owned().into())),
        (
            "seed",
            args.seed
                .map(|seed| toml::Value::try_from(seed).map_err(|e| UsageError(format!("--seed: {e}"))))
                .transpose()?,
        ),
    ];
    for (key, value) in flags {
        if let Some(value) = value {
            overlay.insert(key.to_owned(), value);
        }
    }
    let (config, _) = TrainConfig::resolve(args.config.as_deref(), overlay)?;
    let dir = args.run_dir.clone().unwrap_or_else(|| {
        let trained = default_run_dir(&config);
        let name = trained.file_name().expect("a run's directory name").to_string_lossy();
        trained.with_file_name(format!("imitate-{name}"))
    });
    let orders = ImitationOrders {
        config,
        teacher: args.teacher,
        teacher_gamma: crate::eval::planning_gamma(args.teacher, args.gamma)?,
        first_actor: args.first_acted_by,
        fit: args.fit,
        episodes: args.episodes,
        rounds: args.rounds,
        epochs: args.epochs,
        window: args.window.map(|n| n as usize),
        threads: args.threads.map_or_else(default_threads, |t| t as usize),
    };
    imitate(&dir, &orders, &mut |row| {
        eprintln!(
            "round {} ({} acted, return {}), {} demonstrations, epoch {}: loss {:.4}, agreement {:.1}%",
            row.round,
            row.acted_by,
            row.acted_return.map_or("–".to_owned(), |r| format!("{r:.1}")),
            row.demonstrations,
            row.epoch,
            row.loss,
            100.0 * row.agreement
        );
    })?;
    Ok(dir)
}
