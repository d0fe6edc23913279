//! The command line.

use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{Args, Parser, Subcommand, ValueEnum};
use serde::Serialize;
use std::path::PathBuf;

use actor::{Exploration, FixedPolicy, TimeLimit};
use envs::{BonusStep, EnvId, InsideStart, RecordScope, RecordStart, V41Terms};
use learner::{Algorithm, Fit, Network, ReplayKind, TargetRule};
use runtime::{ObservationScaling, Preset, UsageError};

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
    /// Teach a network a fixed policy by supervised learning (the first round's episodes
    /// acted by the policy or --first-acted-by's, each later round's by the network, all
    /// labelled by the policy), saved as a run directory that `eval --model` reads.
    Imitate(ImitateArgs),
    /// Run an experiment file: a grid of configurations × seeds, their curves across
    /// seeds, and greedy tests of the representative agents (resumable).
    Experiment(ExperimentArgs),
    /// Write the report (Markdown, HTML, figures) of experiment directories.
    Report(ReportArgs),
    /// Run every experiment of the dissertation (the files of `experiments/`, built in),
    /// then write their report (resumable).
    Reproduce(ReproduceArgs),
    /// Time the system stages (whole training runs, single-process and distributed),
    /// repeated, as a table and JSON.
    Bench(BenchArgs),
    /// Write a run's trained network for other tools: safetensors (PyTorch's nn.Linear
    /// names and shapes) or ONNX (the whole network, input scaling included).
    Export(ExportArgs),
    /// Join a listening learner's run from another host with actors only, by the ticket
    /// (`join.toml`) its run directory holds; they run until the run ends.
    Join(JoinArgs),
    /// Relay a listening learner's run to joining hosts: a Zenoh router near them that
    /// the learner's weights reach once, and a ticket for them to join through it.
    Relay(RelayArgs),
    /// The learner process of a distributed run (started by the launcher).
    #[command(hide = true)]
    LearnerProcess(LearnerProcessArgs),
    /// An actor process of a distributed run (started by the launcher).
    #[command(hide = true)]
    ActorProcess(ActorProcessArgs),
}

/// What a process of a distributed run is told by the launcher that starts it.
#[derive(Debug, Args)]
pub struct ProcessArgs {
    /// The run directory, holding `config.toml`.
    #[arg(long)]
    pub run_dir: PathBuf,
    /// The run's id on this host, which names its shared-memory services.
    #[arg(long)]
    pub run_id: String,
    /// The launcher that starts the process.
    #[arg(long)]
    pub launcher_pid: u32,
}

impl ProcessArgs {
    /// The runtime's orders for the process.
    pub fn orders(&self) -> runtime::ProcessArgs {
        runtime::ProcessArgs {
            run_dir: self.run_dir.clone(),
            run_id: self.run_id.clone(),
            launcher_pid: self.launcher_pid,
        }
    }
}

/// The learner process's orders.
#[derive(Debug, Args)]
pub struct LearnerProcessArgs {
    /// The run.
    #[command(flatten)]
    pub process: ProcessArgs,
    /// Go on from the run directory's checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// Also take actors of other hosts on this Zenoh endpoint.
    #[arg(long)]
    pub listen: Option<String>,
}

/// `launcher join`.
#[derive(Debug, Args)]
pub struct JoinArgs {
    /// The ticket: the learner's `RUN_DIR/join.toml`, copied to this host.
    pub ticket: PathBuf,
    /// Actors to run on this host.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub actors: u32,
    /// Env copies per actor [default: the run's].
    #[arg(long)]
    pub envs_per_actor: Option<usize>,
    /// Give up when no learner lets this host in for this long, at the start or after
    /// losing it (e.g. 10m: a run that finished while this host was cut off) [default:
    /// wait for as long as it takes].
    #[arg(long, value_parser = humantime::parse_duration)]
    pub patience: Option<std::time::Duration>,
}

/// `launcher relay`'s arguments.
#[derive(Debug, Args)]
pub struct RelayArgs {
    /// The learner's ticket: its `RUN_DIR/join.toml`, copied to this host.
    pub ticket: PathBuf,
    /// Where joiners connect to the relay: tcp/ADDRESS:PORT, or quic/ADDRESS:PORT to
    /// encrypt under a certificate authority the relay makes for this launch.
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: String,
    /// Let --listen take an address other hosts can reach (not loopback only).
    #[arg(long)]
    pub listen_beyond_loopback: bool,
    /// Where to write the relay's ticket (rw-------), which joiners use as the learner's.
    #[arg(long, value_name = "FILE")]
    pub ticket_out: PathBuf,
}

/// An actor process's orders.
#[derive(Debug, Args)]
pub struct ActorProcessArgs {
    /// The run.
    #[command(flatten)]
    pub process: ProcessArgs,
    /// Actor slot, 0 to actors − 1.
    #[arg(long)]
    pub slot: u32,
    /// How many times the slot's actor was restarted before this one.
    #[arg(long, default_value_t = 0)]
    pub incarnation: u32,
}

impl Command {
    /// The subcommand's name on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Rollout(_) => "rollout",
            Self::Eval(_) => "eval",
            Self::Imitate(_) => "imitate",
            Self::Experiment(_) => "experiment",
            Self::Report(_) => "report",
            Self::Reproduce(_) => "reproduce",
            Self::Bench(_) => "bench",
            Self::Export(_) => "export",
            Self::Join(_) => "join",
            Self::Relay(_) => "relay",
            Self::LearnerProcess(_) => "learner-process",
            Self::ActorProcess(_) => "actor-process",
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

/// The main job: train an agent.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Run the actors and the learner in this process, over in-process channels, in a
    /// fixed order: a seed then fixes the whole run. Without it, the learner and each
    /// actor are processes talking over shared memory.
    #[arg(long)]
    pub single_process: bool,
    /// Go on with the run in this directory from its newest checkpoint, with its
    /// config.toml (so no training flag but --episodes, a new budget, may be given).
    #[arg(long, value_name = "RUN_DIR", conflicts_with_all = TRAINING_FLAGS, conflicts_with = "run_dir")]
    pub resume: Option<PathBuf>,
    /// Train the finished run in this directory on to --episodes, from its last
    /// checkpoint and with its config, in a new run directory (--run-dir, default
    /// RUN_DIR-to-EPISODES) that starts as its copy; the finished run stays as it was.
    #[arg(long, value_name = "RUN_DIR", requires = "episodes", conflicts_with_all = TRAINING_FLAGS, conflicts_with = "resume")]
    pub extend: Option<PathBuf>,
    /// Actor components on this host, each stepping --envs-per-actor env copies; 0 with
    /// --listen for a learner that takes remote actors only [preset: 1].
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=1024))]
    pub actors: Option<u32>,
    /// Actor slots for other hosts' actors, which `launcher join` fills [default: 4 with
    /// --listen, else 0].
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=1024))]
    pub remote_actors: Option<u32>,
    /// Take actors of other hosts on this Zenoh endpoint (tcp/ADDRESS:PORT, or
    /// quic/ADDRESS:PORT to encrypt with TLS 1.3 under the run's own certificate) and write
    /// the ticket they join with, RUN_DIR/join.toml; local actors keep shared memory
    /// [default: no listener].
    #[arg(long, value_name = "ENDPOINT", conflicts_with = "single_process")]
    pub listen: Option<String>,
    /// Let --listen take an address other hosts can reach (not loopback only): whoever
    /// reaches it with the ticket can feed the learner.
    #[arg(long, requires = "listen")]
    pub listen_beyond_loopback: bool,
    /// Environment and reward structure [default: tempreg-v4.1, or the --config file's].
    #[arg(long, value_parser = env_id_parser())]
    pub env: Option<EnvId>,
    /// Scenario to train on [default: standard].
    #[arg(long)]
    pub scenario: Option<String>,
    /// Hyper-parameter preset [default: the env's final preset].
    #[arg(long, value_parser = named_parser(Preset::ALL, Preset::name))]
    pub preset: Option<Preset>,
    /// TOML file whose keys override the preset (unknown keys are rejected); flags
    /// override the file.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Training episodes [preset: 1500; mountaincar-v2 1350, tempreg-v4.0 1000].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub episodes: Option<u64>,
    /// Seed of every random stream of the run [default: 0].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Directory for the run's files [default: runs/ENV-TIMESTAMP].
    #[arg(long)]
    pub run_dir: Option<PathBuf>,
    /// Learning algorithm: the dissertation's named combination of --target, --network and
    /// --replay (dqn: q-learning, plain, uniform; ddqn: double, plain, uniform; dueling:
    /// double, dueling, uniform; per: double, plain, prioritized), which those flags refine.
    #[arg(long, value_parser = PossibleValuesParser::new(Algorithm::ALL.map(Algorithm::name)))]
    pub algo: Option<String>,
    /// Target rule: the next state's value as the target network's max (q-learning) or
    /// the target network's value of the online network's argmax (double).
    #[arg(long, value_parser = PossibleValuesParser::new(TargetRule::ALL.map(TargetRule::name)))]
    pub target: Option<String>,
    /// Network shape.
    #[arg(long, value_parser = PossibleValuesParser::new(Network::ALL.map(Network::name)))]
    pub network: Option<String>,
    /// Replay memory.
    #[arg(long, value_parser = PossibleValuesParser::new(ReplayKind::ALL.map(ReplayKind::name)))]
    pub replay: Option<String>,
    /// Regression loss.
    #[arg(long, value_parser = PossibleValuesParser::new(["mse", "huber"]))]
    pub loss: Option<String>,
    /// What computes the learner's networks: its own fused passes, or burn on Flex or NdArray.
    #[arg(long, value_parser = PossibleValuesParser::new(["fused", "flex", "ndarray"]))]
    pub backend: Option<String>,
    /// Adam's learning rate (the first step's, with --lr-decay-updates).
    #[arg(long, allow_hyphen_values = true)]
    pub lr: Option<f64>,
    /// Gradient steps over which the learning rate falls linearly from --lr to --lr-final,
    /// constant afterwards [default: 0, no decay].
    #[arg(long)]
    pub lr_decay_updates: Option<u64>,
    /// The learning rate the decay ends at (with --lr-decay-updates).
    #[arg(long, allow_hyphen_values = true)]
    pub lr_final: Option<f64>,
    /// Discount factor (the first update's, with --gamma-rise-updates).
    #[arg(long, allow_hyphen_values = true)]
    pub gamma: Option<f64>,
    /// Gradient steps over which the discount rises from --gamma to --gamma-final, the
    /// horizon 1/(1 − γ) growing by the same factor each step, constant afterwards
    /// [default: 0, no rise; 1-step returns only].
    #[arg(long)]
    pub gamma_rise_updates: Option<u64>,
    /// The discount the rise ends at (with --gamma-rise-updates).
    #[arg(long, allow_hyphen_values = true)]
    pub gamma_final: Option<f64>,
    /// Minibatch size.
    #[arg(long)]
    pub batch_size: Option<usize>,
    /// Replay memory capacity.
    #[arg(long)]
    pub memory_size: Option<usize>,
    /// Gradient steps between target-network updates (hard copies unless --target-tau
    /// is below 1).
    #[arg(long)]
    pub target_update: Option<u64>,
    /// How far each target update moves the target network towards the online one, in
    /// (0, 1]: below 1 is Polyak averaging, target ← τ·online + (1 − τ)·target [default:
    /// 1, a hard copy].
    #[arg(long)]
    pub target_tau: Option<f64>,
    /// Exploration rate at the start [preset: 1].
    #[arg(long, allow_hyphen_values = true)]
    pub eps_start: Option<f64>,
    /// Final exploration rate.
    #[arg(long, allow_hyphen_values = true)]
    pub eps_min: Option<f64>,
    /// Env steps of the linear epsilon decay.
    #[arg(long)]
    pub eps_decay_steps: Option<u64>,
    /// PER sampling exponent τ.
    #[arg(long, allow_hyphen_values = true)]
    pub per_tau: Option<f64>,
    /// PER initial importance exponent β (annealed to 1).
    #[arg(long, allow_hyphen_values = true)]
    pub per_beta: Option<f64>,
    /// Hidden layer widths, comma separated (e.g. 128,128).
    #[arg(long, value_delimiter = ',')]
    pub hidden: Option<Vec<usize>>,
    /// n-step returns: rewards each transition sums before it bootstraps, built per env
    /// copy by the actors [preset: 1].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=255))]
    pub n_step: Option<u64>,
    /// Gradient steps per env step.
    #[arg(long, allow_hyphen_values = true)]
    pub replay_ratio: Option<f64>,
    /// Gradient steps between weight snapshots sent to the actors.
    #[arg(long)]
    pub sync_every: Option<u64>,
    /// Env copies per actor.
    #[arg(long)]
    pub envs_per_actor: Option<usize>,
    /// How actors explore: the linear decay, or Ape-X's constant per-actor rates
    /// [default: linear].
    #[arg(long, value_parser = named_parser(Exploration::ALL, Exploration::name))]
    pub exploration: Option<Exploration>,
    /// Training episodes between validations [default: 50].
    #[arg(long)]
    pub validation_interval: Option<u64>,
    /// Greedy episodes per validation, 0 for none [default: 100].
    #[arg(long)]
    pub validation_episodes: Option<u64>,
    /// Variant: how the network scales its inputs: SPEC's ranges onto [-1, 1], raw values,
    /// or SPEC's with the temperature countdown raw [default: spec].
    #[arg(long, value_parser = named_parser(ObservationScaling::ALL, ObservationScaling::name))]
    pub observation_scaling: Option<ObservationScaling>,
    /// Variant: what transitions that reach a time limit bootstrap from: the last
    /// observation's value, or nothing [default: bootstrap].
    #[arg(long, value_parser = named_parser(TimeLimit::ALL, TimeLimit::name))]
    pub time_limit: Option<TimeLimit>,
    /// Variant (tempreg-v4.1): V4.1's +20 paid on the step taken at countdown 1, or on the
    /// step whose observation shows 1 [default: taken-at-1].
    #[arg(long, value_parser = named_parser(BonusStep::ALL, BonusStep::name))]
    pub bonus_step: Option<BonusStep>,
    /// Ablation (tempreg-v4.1): pay all of V4.1's terms, or leave out its energy term or
    /// its +20 [default: all].
    #[arg(long, value_parser = named_parser(V41Terms::ALL, V41Terms::name))]
    pub v41_terms: Option<V41Terms>,
    /// Variant (mountaincar-v2): MCV2's records kept per episode or over the whole
    /// training [default: episode].
    #[arg(long, value_parser = named_parser(RecordScope::ALL, RecordScope::name))]
    pub mcv2_records: Option<RecordScope>,
    /// Variant (mountaincar-v2): MCV2's records start at speed 0 and the start position,
    /// or are set by the first step [default: start].
    #[arg(long, value_parser = named_parser(RecordStart::ALL, RecordStart::name))]
    pub mcv2_record_start: Option<RecordStart>,
    /// Variant (tempreg): the first inside temperature uniform in the season's target
    /// range, or at the first target [default: uniform].
    #[arg(long, value_parser = named_parser(InsideStart::ALL, InsideStart::name))]
    pub inside_start: Option<InsideStart>,
    /// Keep every validated network, as `validated-EPISODE.bin` in the run directory
    /// [default: only the last and the best].
    #[arg(long)]
    pub keep_validated: bool,
    /// At the end of training, write `averaged.bin`: one network of the mean weights of
    /// the last K validated networks (needs --keep-validated) [default: 0, none].
    #[arg(long, value_name = "K")]
    pub average_last: Option<u64>,
    /// Variant: Adam's ε [default: 1e-5, burn's; PyTorch's is 1e-8].
    #[arg(long, allow_hyphen_values = true)]
    pub adam_epsilon: Option<f64>,
    /// Variant: transitions the memory holds before updates start, if more than a batch
    /// [default: 0, a batch].
    #[arg(long)]
    pub learning_starts: Option<usize>,
    /// Advantage learning's α in [0, 1), on either target rule: the target less α times
    /// how far the taken action falls below the best in s, by the target network
    /// (Bellemare et al., 2016) [default: 0, off].
    #[arg(long)]
    pub advantage_learning: Option<f64>,
    /// Threads of each gradient step, 1 or 2 (the fused backend): 2 halve the minibatch
    /// over a second core, which they keep busy while training; a run's last bits depend
    /// on the count [default: 1].
    #[arg(long)]
    pub update_threads: Option<usize>,
    /// Threads of each validation with --single-process (the result does not depend on
    /// it) [default: all cores].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
    pub validation_threads: Option<u64>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// The flags that make a config, which `--resume` and `--extend` take from the run instead.
const TRAINING_FLAGS: [&str; 49] = [
    "actors",
    "remote_actors",
    "env",
    "scenario",
    "preset",
    "config",
    "seed",
    "algo",
    "target",
    "network",
    "replay",
    "loss",
    "backend",
    "lr",
    "lr_decay_updates",
    "lr_final",
    "gamma",
    "gamma_rise_updates",
    "gamma_final",
    "batch_size",
    "memory_size",
    "target_update",
    "target_tau",
    "eps_start",
    "eps_min",
    "eps_decay_steps",
    "per_tau",
    "per_beta",
    "hidden",
    "n_step",
    "replay_ratio",
    "sync_every",
    "envs_per_actor",
    "exploration",
    "validation_interval",
    "validation_episodes",
    "observation_scaling",
    "time_limit",
    "bonus_step",
    "v41_terms",
    "mcv2_records",
    "mcv2_record_start",
    "inside_start",
    "keep_validated",
    "average_last",
    "adam_epsilon",
    "learning_starts",
    "advantage_learning",
    "update_threads",
];

/// The value a flag gives a config key: none when the flag is absent, an error when no
/// config can hold it.
type FlagValue = Option<Result<toml::Value, toml::ser::Error>>;

impl RunArgs {
    /// Each config key a flag sets, as (flag id, key, value); every key of
    /// [`runtime::TrainConfig`] has one (a test checks it).
    fn config_keys(&self) -> [(&'static str, &'static str, FlagValue); 49] {
        fn value<T: Serialize>(flag: &Option<T>) -> FlagValue {
            flag.as_ref().map(toml::Value::try_from)
        }
        [
            ("env", "env", value(&self.env)),
            ("preset", "preset", value(&self.preset)),
            ("scenario", "scenario", value(&self.scenario)),
            ("seed", "seed", value(&self.seed)),
            ("episodes", "episodes", value(&self.episodes)),
            ("actors", "actors", value(&self.actors)),
            ("remote_actors", "remote_actors", value(&self.remote_actors)),
            ("envs_per_actor", "envs_per_actor", value(&self.envs_per_actor)),
            ("exploration", "exploration", value(&self.exploration)),
            ("eps_start", "eps_start", value(&self.eps_start)),
            ("eps_min", "eps_min", value(&self.eps_min)),
            ("eps_decay_steps", "eps_decay_steps", value(&self.eps_decay_steps)),
            ("n_step", "n_step", value(&self.n_step)),
            ("replay_ratio", "replay_ratio", value(&self.replay_ratio)),
            ("sync_every", "sync_every", value(&self.sync_every)),
            ("validation_interval", "validation_interval", value(&self.validation_interval)),
            ("validation_episodes", "validation_episodes", value(&self.validation_episodes)),
            ("observation_scaling", "observation_scaling", value(&self.observation_scaling)),
            ("time_limit", "time_limit", value(&self.time_limit)),
            ("bonus_step", "bonus_step", value(&self.bonus_step)),
            ("v41_terms", "v41_terms", value(&self.v41_terms)),
            ("mcv2_records", "mcv2_records", value(&self.mcv2_records)),
            ("mcv2_record_start", "mcv2_record_start", value(&self.mcv2_record_start)),
            ("inside_start", "inside_start", value(&self.inside_start)),
            ("keep_validated", "keep_validated", value(&self.keep_validated.then_some(true))),
            ("average_last", "average_last", value(&self.average_last)),
            ("algo", "learner.algorithm", value(&self.algo)),
            ("target", "learner.target", value(&self.target)),
            ("network", "learner.network", value(&self.network)),
            ("replay", "learner.replay", value(&self.replay)),
            ("loss", "learner.loss", value(&self.loss)),
            ("lr", "learner.learning_rate", value(&self.lr)),
            ("lr_decay_updates", "learner.learning_rate_decay_updates", value(&self.lr_decay_updates)),
            ("lr_final", "learner.learning_rate_final", value(&self.lr_final)),
            ("gamma", "learner.gamma", value(&self.gamma)),
            ("gamma_rise_updates", "learner.gamma_rise_updates", value(&self.gamma_rise_updates)),
            ("gamma_final", "learner.gamma_final", value(&self.gamma_final)),
            ("batch_size", "learner.batch_size", value(&self.batch_size)),
            ("memory_size", "learner.memory_size", value(&self.memory_size)),
            ("target_update", "learner.target_update", value(&self.target_update)),
            ("target_tau", "learner.target_tau", value(&self.target_tau)),
            ("per_tau", "learner.per_tau", value(&self.per_tau)),
            ("per_beta", "learner.per_beta", value(&self.per_beta)),
            ("hidden", "learner.hidden", value(&self.hidden)),
            ("backend", "learner.backend", value(&self.backend)),
            ("adam_epsilon", "learner.adam_epsilon", value(&self.adam_epsilon)),
            ("learning_starts", "learner.learning_starts", value(&self.learning_starts)),
            ("advantage_learning", "learner.advantage_learning", value(&self.advantage_learning)),
            ("update_threads", "learner.update_threads", value(&self.update_threads)),
        ]
    }

    /// The config keys the flags give, as an overlay over the preset and the
    /// `--config` file ([`runtime::TrainConfig::resolve`]).
    ///
    /// # Errors
    /// A usage error for a value no config can hold (an integer above 2^63 − 1).
    pub fn overlay(&self) -> Result<toml::Table, UsageError> {
        let mut overlay = toml::Table::new();
        for (flag, key, value) in self.config_keys() {
            let Some(value) = value else { continue };
            let value = value.map_err(|e| UsageError(format!("--{}: {e}", flag.replace('_', "-"))))?;
            match key.split_once('.') {
                Some((table, key)) => {
                    let inner = overlay.entry(table).or_insert_with(|| toml::Table::new().into());
                    inner.as_table_mut().expect("only tables are nested").insert(key.to_owned(), value);
                }
                None => drop(overlay.insert(key.to_owned(), value)),
            }
        }
        Ok(overlay)
    }
}

/// `launcher experiment`.
#[derive(Debug, Args)]
pub struct ExperimentArgs {
    /// The experiment file (TOML; those of the dissertation are in `experiments/`).
    pub file: PathBuf,
    /// How to run it.
    #[command(flatten)]
    pub options: ExperimentOptions,
}

/// `launcher reproduce`.
#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// How to run the experiments.
    #[command(flatten)]
    pub options: ExperimentOptions,
}

/// `launcher bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Tiny budgets (a few seconds in all): checks that every stage runs, measures nothing.
    #[arg(long)]
    pub quick: bool,
    /// Runs per stage [default: 3, or 1 with --quick].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=20))]
    pub repeats: Option<u64>,
    /// Also write the results as JSON to this file.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Instead of the system stages, replay ratio 0 over a grid of actor counts × envs per
    /// actor.
    #[arg(long)]
    pub scaling: bool,
    /// With --scaling, also draw env steps/s and updates/s over the grid in DIR (PNG and SVG).
    #[arg(long, value_name = "DIR", requires = "scaling")]
    pub figures: Option<PathBuf>,
}

impl BenchArgs {
    /// The lab's options.
    pub fn lab(&self) -> lab::BenchOptions {
        lab::BenchOptions {
            quick: self.quick,
            repeats: self.repeats,
            json: self.json.clone(),
            scaling: self.scaling,
            figures: self.figures.clone(),
        }
    }
}

/// `launcher export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// A finished run's directory (its config.toml and networks).
    pub run_dir: PathBuf,
    /// Which network.
    #[arg(long, value_enum, default_value = "final")]
    pub which: Which,
    /// The file format.
    #[arg(long, value_enum)]
    pub format: ExportFormat,
    /// The file to write (replaced if it exists).
    #[arg(long)]
    pub out: PathBuf,
}

/// Which of a run's networks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Which {
    /// The network at the end of training (`model.bin`).
    Final,
    /// The network of the best validation (`best.bin`).
    Best,
    /// The mean weights of the last validated networks (`averaged.bin`, `--average-last`).
    Averaged,
}

impl Which {
    /// The file of a run directory that holds it.
    pub fn file(self) -> &'static str {
        match self {
            Self::Final => runtime::RunDir::MODEL,
            Self::Best => runtime::RunDir::BEST,
            Self::Averaged => runtime::RunDir::AVERAGED,
        }
    }
}

/// The formats `export` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ExportFormat {
    /// safetensors: each layer's weight and bias, PyTorch's names and shapes; the input
    /// scaling and layout in the metadata.
    Safetensors,
    /// ONNX (opset 13): input `observation`, output `q_values`.
    Onnx,
}

/// `launcher report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// An experiment directory, or a directory of them (such as `runs/experiments`).
    pub dir: PathBuf,
    /// Where the report goes [default: DIR/report].
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// How experiments run.
#[derive(Debug, Args)]
pub struct ExperimentOptions {
    /// Directory that holds each experiment's directory.
    #[arg(long, default_value = "runs/experiments")]
    pub out: PathBuf,
    /// Runs at once [default: the number of cores].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=256))]
    pub jobs: Option<u64>,
    /// Seeds per configuration, overriding the file's [file default: 5].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=100))]
    pub seeds: Option<u64>,
    /// The same pipeline at a tiny budget (10 episodes, an eighth of the network width,
    /// at most 2 seeds and 20 test episodes), into NAME-quick.
    #[arg(long)]
    pub quick: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

impl ExperimentOptions {
    /// The lab's options.
    pub fn lab(&self) -> lab::ExperimentOptions {
        lab::ExperimentOptions {
            out: self.out.clone(),
            jobs: self.jobs.map(|j| j as usize),
            seeds: self.seeds,
            quick: self.quick,
            quiet: self.quiet,
        }
    }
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
    #[arg(long, required_unless_present_any = ["model", "policy"], conflicts_with_all = ["model", "policy"], value_delimiter = ',', num_args = 1..)]
    pub actions: Vec<usize>,
    /// Act greedily with a trained model (a run directory) until the episode ends,
    /// instead of taking --actions; each line then says its episode.
    #[arg(long, group = "player")]
    pub model: Option<PathBuf>,
    /// Act with a fixed policy (see `eval --policy`) until the episode ends, instead of
    /// taking --actions; each line then says its episode, and the planner's its value of
    /// every action.
    #[arg(long, group = "player", value_parser = named_parser(FixedPolicy::ALL, FixedPolicy::name))]
    pub policy: Option<FixedPolicy>,
    /// The discount the planner plans with (--policy planner only, as `eval --gamma`)
    /// [default: SPEC's 0.99].
    #[arg(long, requires = "policy", conflicts_with_all = ["model", "actions"])]
    pub gamma: Option<f64>,
    /// Which network of the --model run [default: final].
    #[arg(long, value_enum, requires = "model", conflicts_with = "actions")]
    pub which: Option<Which>,
    /// Episodes to play with --model or --policy, episode k seeded by --seed + k.
    #[arg(long, default_value_t = 1, requires = "player", conflicts_with = "actions", value_parser = clap::value_parser!(u64).range(1..=1000))]
    pub episodes: u64,
}

/// `launcher eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Environment and reward structure [default with --model: the run's].
    #[arg(long, value_parser = env_id_parser(), required_unless_present = "model")]
    pub env: Option<EnvId>,
    /// Test scenario of that env (mountaincar: standard, force-0.01, force-0.05,
    /// force-0.1, steep, mirrored, extended; tempreg: standard, switch-12, switch-144,
    /// hot, small-changes, fast-small).
    #[arg(long, default_value = "standard")]
    pub scenario: String,
    /// A fixed policy to evaluate: random; energy-pump (MountainCar: push in the
    /// direction of the velocity); thermostat (temperature: the reference controller
    /// holding the current target band, by exact one-step prediction, cheapest action that
    /// lands in the band's inner half); preheat-thermostat (the same, aiming at the next
    /// target once the countdown leaves just the steps reaching it takes); planner
    /// (temperature: plans the env's reward by dynamic programming to a few steps past the
    /// next switch, from what the observation shows).
    #[arg(
        long,
        value_parser = named_parser(FixedPolicy::ALL, FixedPolicy::name),
        required_unless_present = "model",
        conflicts_with = "model"
    )]
    pub policy: Option<FixedPolicy>,
    /// The discount the planner plans with (--policy planner only), to see what a
    /// shorter horizon than the agents' costs a policy that plans [default: SPEC's 0.99].
    #[arg(long, requires = "policy", conflicts_with = "model")]
    pub gamma: Option<f64>,
    /// A trained model to evaluate greedily: a run directory (its model.bin, or best.bin
    /// with --which best).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Which network of the --model run [default: final].
    #[arg(long, value_enum, requires = "model", conflicts_with = "policy")]
    pub which: Option<Which>,
    /// Ablation (tempreg-v4.1, --policy only): pay all of V4.1's terms, or leave out its
    /// energy term or its +20; a --model plays under its run's terms [default: all].
    #[arg(long, value_parser = named_parser(V41Terms::ALL, V41Terms::name), conflicts_with = "model")]
    pub v41_terms: Option<V41Terms>,
    /// Variant (tempreg, --policy only): the first inside temperature uniform in the
    /// season's target range, or at the first target; a --model plays under its run's
    /// [default: uniform].
    #[arg(long, value_parser = named_parser(InsideStart::ALL, InsideStart::name), conflicts_with = "model")]
    pub inside_start: Option<InsideStart>,
    /// Episodes to run, each with its own seed derived from --seed.
    #[arg(long, default_value_t = 1000, value_parser = clap::value_parser!(u64).range(1..=10_000_000))]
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

/// `launcher imitate`.
#[derive(Debug, Args)]
pub struct ImitateArgs {
    /// The fixed policy imitated (see `eval --policy`).
    #[arg(long, default_value = "planner", value_parser = named_parser(FixedPolicy::ALL, FixedPolicy::name))]
    pub teacher: FixedPolicy,
    /// The fixed policy that acts in the first round's episodes, the teacher labelling
    /// them (`random`: as Q-learning's first episodes explore) [default: the teacher].
    #[arg(long, value_name = "POLICY", value_parser = named_parser(FixedPolicy::ALL, FixedPolicy::name))]
    pub first_acted_by: Option<FixedPolicy>,
    /// What the network's outputs are fitted to: the teacher's actions (cross-entropy,
    /// the outputs as logits), its value of every action (the config's loss, as
    /// Q-learning fits values), those values less their mean in the state (advantages), or
    /// one action's value per demonstration, drawn uniformly (one-value, as Q-learning
    /// fits the action taken); all but the first need a teacher that chooses by values:
    /// the planner. With the config's
    /// `learner.advantage_learning` α they fit advantage learning's fixed point of the
    /// values: every gap to the best over 1 − α.
    #[arg(long, default_value = "actions", value_parser = named_parser(Fit::ALL, Fit::name))]
    pub fit: Fit,
    /// The discount the teacher plans with (the planner only, as `eval --gamma`); the
    /// first round's actor, where it plans, plans with it too [default: SPEC's 0.99].
    #[arg(long)]
    pub gamma: Option<f64>,
    /// Environment and reward structure [default: tempreg-v4.1, or the --config file's].
    #[arg(long, value_parser = env_id_parser())]
    pub env: Option<EnvId>,
    /// Hyper-parameter preset whose network, Adam and batch size are fitted with
    /// [default: the env's final preset].
    #[arg(long, value_parser = named_parser(Preset::ALL, Preset::name))]
    pub preset: Option<Preset>,
    /// TOML file whose keys override the preset, as for training.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Seed of the network's initial weights, the shuffles and the episodes [default: 0].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Episodes of demonstrations each round adds.
    #[arg(long, default_value_t = 500, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    pub episodes: u64,
    /// Rounds: 1 is behaviour cloning; each further one is a DAgger round, its episodes
    /// acted by the network so far and labelled by the teacher.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=100))]
    pub rounds: u32,
    /// Passes over the demonstrations held after each round's episodes.
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub epochs: u32,
    /// Demonstrations held: the latest N, as a replay memory of N holds the latest
    /// transitions [default: all rounds', DAgger's aggregate].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=1_000_000_000))]
    pub window: Option<u64>,
    /// Threads the episodes run on; the result does not depend on it [default: all cores].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
    pub threads: Option<u64>,
    /// Directory for the network and its log, new or empty [default:
    /// runs/imitate-ENV-TIMESTAMP].
    #[arg(long)]
    pub run_dir: Option<PathBuf>,
}

fn env_id_parser() -> impl TypedValueParser<Value = EnvId> {
    named_parser(EnvId::ALL, EnvId::name)
}

/// A parser that takes the `name` of one of `all` and gives it back.
fn named_parser<T: Copy + Send + Sync + 'static, const N: usize>(
    all: [T; N],
    name: fn(T) -> &'static str,
) -> impl TypedValueParser<Value = T> {
    PossibleValuesParser::new(all.map(name)).map(move |given| {
        all.into_iter().find(|&value| name(value) == given).expect("only listed names get here")
    })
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

    /// Every flag that sets a config key, with a value.
    const EVERY_CONFIG_FLAG: &str = "launcher \
        --env mountaincar-v1 --preset mountaincar-base --scenario steep --seed 3 --episodes 4 \
        --actors 2 --remote-actors 1 --envs-per-actor 2 --exploration apex --eps-start 0.9 \
        --eps-min 0.1 --eps-decay-steps 10 --replay-ratio 0.5 --n-step 3 --sync-every 2 \
        --validation-interval 3 --validation-episodes 4 --algo per --target q-learning \
        --network dueling --replay prioritized --loss huber --lr 0.01 --lr-decay-updates 20 \
        --lr-final 0.001 --gamma 0.9 --gamma-rise-updates 0 --gamma-final 0 \
        --batch-size 8 --memory-size 80 --target-update 9 --target-tau 0.25 --per-tau 0.6 \
        --per-beta 0.4 --hidden 8,4 --backend flex --observation-scaling none --time-limit terminal \
        --bonus-step taken-at-1 --v41-terms all --mcv2-records episode --mcv2-record-start start \
        --inside-start uniform --keep-validated --average-last 1 \
        --adam-epsilon 1e-8 --learning-starts 50 --advantage-learning 0.5 --update-threads 1";

    fn keys(table: &toml::Table, prefix: &str, found: &mut Vec<String>) {
        for (key, value) in table {
            match value {
                toml::Value::Table(inner) => keys(inner, &format!("{prefix}{key}."), found),
                _ => found.push(format!("{prefix}{key}")),
            }
        }
    }

    #[test]
    fn every_config_key_has_a_flag_that_resume_refuses() {
        let cli = Cli::try_parse_from(EVERY_CONFIG_FLAG.split_whitespace()).unwrap();
        let overlay = cli.run.overlay().unwrap();
        let (config, _) = runtime::TrainConfig::resolve(None, overlay.clone()).unwrap();
        let mut from_flags = Vec::new();
        keys(&overlay, "", &mut from_flags);
        // The one key that is not a field: it stands for the three axes.
        from_flags.retain(|key| key != "learner.algorithm");
        let mut in_config = Vec::new();
        keys(&toml::Table::try_from(&config).unwrap(), "", &mut in_config);
        from_flags.sort();
        in_config.sort();
        assert_eq!(from_flags, in_config, "each config key is set by exactly one flag");
        for (flag, key, _) in cli.run.config_keys() {
            // --episodes is the one flag --resume takes: a new budget.
            let refused = TRAINING_FLAGS.contains(&flag);
            assert_eq!(refused, flag != "episodes", "--resume and --{flag} (it sets {key})");
        }
        assert_eq!((config.learner.per_tau, config.eps_start, config.learner.hidden), (0.6, 0.9, vec![8, 4]));
        assert_eq!((config.learner.target_update, config.learner.target_tau), (9, 0.25));
        assert_eq!(
            (config.learner.learning_rate_decay_updates, config.learner.learning_rate_final),
            (20, 0.001)
        );
        assert_eq!(
            (
                config.observation_scaling,
                config.time_limit,
                config.learner.adam_epsilon,
                config.learner.learning_starts,
                config.learner.advantage_learning
            ),
            (ObservationScaling::None, TimeLimit::Terminal, 1e-8, 50, 0.5)
        );
    }

    #[test]
    fn a_value_no_config_holds_is_a_usage_error_naming_its_flag() {
        let cli = Cli::try_parse_from(["launcher", "--seed", "18446744073709551615"]).unwrap();
        let err = cli.run.overlay().unwrap_err();
        assert!(err.0.starts_with("--seed: "), "{err}");
    }

    #[test]
    fn the_runtimes_process_command_lines_parse() {
        for line in [
            format!("{} --run-dir r --run-id i --launcher-pid 1 --resume", runtime::LEARNER_PROCESS),
            format!(
                "{} --slot 1 --incarnation 2 --run-dir r --run-id i --launcher-pid 1",
                runtime::ACTOR_PROCESS
            ),
        ] {
            let line: Vec<&str> = line.split_whitespace().collect();
            let cli = Cli::try_parse_from([&["launcher"], line.as_slice()].concat()).unwrap();
            assert_eq!(cli.command.map(|c| c.name()), Some(line[0]));
        }
    }

    #[test]
    fn the_cli_is_well_formed() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }
}
