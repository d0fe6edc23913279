//! The command line.

use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{Args, Parser, Subcommand, ValueEnum};
use envs::EnvId;

/// Train and evaluate DQN-family agents on the dissertation's shaped-reward tasks.
#[derive(Debug, Parser)]
#[command(name = "launcher", version, args_conflicts_with_subcommands = true)]
pub struct Cli {
    /// What to do; without one, the main job runs.
    #[command(subcommand)]
    pub command: Option<Command>,
    /// The main job's options.
    #[command(flatten)]
    pub run: RunArgs,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Step one env from an explicit start and print one JSON object per step.
    Rollout(RolloutArgs),
    /// Evaluate a fixed policy and print the dissertation's metrics.
    Eval(EvalArgs),
}

impl Command {
    /// The subcommand's name on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Rollout(_) => "rollout",
            Self::Eval(_) => "eval",
        }
    }
}

/// The env and scenario every command takes.
#[derive(Debug, Args)]
pub struct EnvArgs {
    /// Environment and reward structure.
    #[arg(long, value_parser = env_id_parser())]
    pub env: EnvId,
    /// Test scenario of that env (mountaincar: standard, force-0.01, force-0.05,
    /// force-0.1, steep, mirrored, extended; tempreg: standard, switch-12, switch-144,
    /// hot, small-changes, fast-small).
    #[arg(long, default_value = "standard")]
    pub scenario: String,
}

/// The main job. Until training lands it evaluates a random policy.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Actor workers running episodes in parallel.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u64).range(1..=1024))]
    pub actors: u64,
    /// Environment and reward structure.
    #[arg(long, default_value = "tempreg-v4.1", value_parser = env_id_parser())]
    pub env: EnvId,
    /// Test scenario of that env.
    #[arg(long, default_value = "standard")]
    pub scenario: String,
    /// Episodes to run.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    pub episodes: u64,
    /// Seed of the whole run.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// `launcher rollout`.
#[derive(Debug, Args)]
pub struct RolloutArgs {
    /// Env and scenario.
    #[command(flatten)]
    pub env: EnvArgs,
    /// MountainCar start state as POSITION,VELOCITY (e.g. -0.5,0); drawn from --seed
    /// when left out. The temperature env's start always comes from --seed.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_start)]
    pub start: Option<(f64, f64)>,
    /// Seed of the episode's random draws.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Actions to take, comma separated (e.g. 2,0,1).
    #[arg(long, required = true, value_delimiter = ',', num_args = 1..)]
    pub actions: Vec<usize>,
}

/// `launcher eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Env and scenario.
    #[command(flatten)]
    pub env: EnvArgs,
    /// The policy to evaluate.
    #[arg(long, value_enum)]
    pub policy: PolicyKind,
    /// Episodes to run, each with its own seed derived from --seed.
    #[arg(long, default_value_t = 1000, value_parser = clap::value_parser!(u64).range(1..))]
    pub episodes: u64,
    /// Seed of the evaluation.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads; the result does not depend on it [default: all cores].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
    pub threads: Option<u64>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// The fixed policies `eval` knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PolicyKind {
    /// Uniformly random actions.
    Random,
    /// MountainCar only: push in the direction of the velocity.
    EnergyPump,
}

impl PolicyKind {
    /// The name as written on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Random => "random",
            Self::EnergyPump => "energy-pump",
        }
    }
}

fn env_id_parser() -> impl TypedValueParser<Value = EnvId> {
    PossibleValuesParser::new(EnvId::ALL.map(EnvId::name))
        .map(|name| name.parse::<EnvId>().expect("only listed names get here"))
}

fn parse_start(text: &str) -> Result<(f64, f64), String> {
    let malformed = || format!("'{text}' is not POSITION,VELOCITY (two numbers, e.g. -0.5,0)");
    let (position, velocity) = text.split_once(',').ok_or_else(malformed)?;
    let number = |s: &str| s.trim().parse::<f64>().ok().filter(|x| x.is_finite());
    match (number(position), number(velocity)) {
        (Some(p), Some(v)) => Ok((p, v)),
        _ => Err(malformed()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn start_parses_two_numbers() {
        assert_eq!(parse_start("-0.5,0"), Ok((-0.5, 0.0)));
        assert_eq!(parse_start("-1e-1, 0.01"), Ok((-0.1, 0.01)));
        for bad in ["-0.5", "a,b", "1,2,3", "nan,0", ",", "0.1;0"] {
            assert!(parse_start(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_cli_is_well_formed() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }
}
