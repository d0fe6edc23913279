//! The learner and actor processes of a distributed run: each joins the run's shared
//! memory, drives its component loop, and exits when training ends, when the launcher
//! says stop, on SIGINT/SIGTERM, or when the launcher's heartbeats stop.

use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use envs::EnvSpec;
use protocol::{Control, Message, RunId, WeightSnapshot};
use transport::shm::ShmLink;
use transport::{Link, Role};

use crate::actor_loop::ActorLoop;
use crate::config::TrainConfig;
use crate::learner_loop::{LearnerLoop, Start, ValidationMode};
use crate::run_dir::RunDir;

/// The subcommand of the supervisor's executable that runs a learner process, with
/// `--run-dir DIR --run-id ID [--resume]`.
pub const LEARNER_PROCESS: &str = "learner-process";
/// The subcommand that runs an actor process, with `--slot N --incarnation K --run-dir
/// DIR --run-id ID`.
pub const ACTOR_PROCESS: &str = "actor-process";

/// What a process of a distributed run is told by the supervisor that starts it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ProcessArgs {
    /// The run directory, holding `config.toml`.
    pub run_dir: std::path::PathBuf,
    /// The run's id on this host, which names its shared-memory services.
    pub run_id: String,
}

/// A process that hears no heartbeat from the launcher for this long exits.
pub const HEARTBEAT_TIMEOUT: Duration = Duration::from_secs(10);
/// How often a busy process checks for signals and heartbeats.
const CHECK_INTERVAL: Duration = Duration::from_millis(50);
/// Longest sleep when there is nothing to do.
const IDLE_WAIT: Duration = Duration::from_millis(20);

struct Joined {
    run: RunDir,
    config: TrainConfig,
    spec: EnvSpec,
    link: ShmLink,
}

fn join(args: &ProcessArgs, role: Role) -> anyhow::Result<Joined> {
    let run = RunDir::open(&args.run_dir);
    let config = run.config()?;
    let spec = config.validate().map_err(|e| anyhow::anyhow!("{}: {e}", RunDir::CONFIG))?;
    let run_id = RunId::new(&args.run_id).map_err(anyhow::Error::msg)?;
    transport::shm::quiet_logs();
    let link = ShmLink::join(&run_id, role, config.actors as usize)
        .with_context(|| format!("joining run {run_id} as {role:?}"))?;
    Ok(Joined { run, config, spec, link })
}

/// Why a process stops on its own.
enum Halt {
    /// SIGINT or SIGTERM: an orderly end.
    Signal,
    /// No heartbeats: the launcher died, an error.
    LauncherGone(Duration),
}

impl std::fmt::Display for Halt {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Halt::Signal => f.write_str("interrupted by a signal"),
            Halt::LauncherGone(silence) => {
                write!(f, "no heartbeat from the launcher for {} s; it is gone", silence.as_secs())
            }
        }
    }
}

/// Watches for the reasons a process must stop on its own.
struct Watchdog {
    last_check: Instant,
}

impl Watchdog {
    fn new() -> Self {
        Self { last_check: Instant::now() }
    }

    /// Why the process must stop now, if it must.
    fn check(&mut self, link: &ShmLink, since_heartbeat: Duration) -> Option<Halt> {
        if self.last_check.elapsed() < CHECK_INTERVAL {
            return None;
        }
        self.last_check = Instant::now();
        if since_heartbeat > HEARTBEAT_TIMEOUT {
            return Some(Halt::LauncherGone(since_heartbeat));
        }
        link.termination_requested().then_some(Halt::Signal)
    }
}

/// [`LEARNER_PROCESS`]: trains until the episode budget is spent, from the run's
/// checkpoint if `resume`.
///
/// # Errors
/// Training faults, files, the link, or an interruption (which saves a checkpoint).
pub fn learner_process(args: &ProcessArgs, resume: bool) -> anyhow::Result<()> {
    let Joined { run, config, spec, mut link } = join(args, Role::Learner)?;
    let start = if resume { Start::Resume } else { Start::Fresh };
    let mut learner = LearnerLoop::new(&spec, &config, &run, ValidationMode::Background, start)?;
    learner.announce(&mut link)?;
    let mut watchdog = Watchdog::new();
    while !learner.done() {
        let pumped = learner.pump(&mut link).map_err(|e| learner.stopped(&e))?;
        let reason = if pumped.stop {
            Some("the launcher said stop".to_owned())
        } else {
            watchdog.check(&link, learner.since_heartbeat()).map(|halt| halt.to_string())
        };
        if let Some(reason) = reason {
            let hint = learner.checkpoint()?;
            bail!("training stopped at episode {} ({reason}); {hint}", learner.episodes());
        }
        if !pumped.worked {
            link.wait(IDLE_WAIT)?;
        }
    }
    learner.finish(&mut link)?;
    Ok(())
}

/// [`ACTOR_PROCESS`]: actor `slot`, restarted `incarnation` times before, steps envs
/// until training is over.
///
/// # Errors
/// The link, or weights that do not fit the env.
pub fn actor_process(args: &ProcessArgs, slot: u32, incarnation: u32) -> anyhow::Result<()> {
    let Joined { config, spec, mut link, .. } = join(args, Role::Actor(slot))?;
    if slot >= config.actors {
        bail!("actor slot {slot} in a run of {} actors", config.actors);
    }
    let Some(weights) = first_weights(&mut link)? else { return Ok(()) };
    let mut actor = ActorLoop::new(&spec, &config, slot, incarnation, &weights)?;
    let mut watchdog = Watchdog::new();
    actor.drain(&mut link)?;
    while !actor.over() {
        match watchdog.check(&link, actor.since_heartbeat()) {
            Some(halt @ Halt::LauncherGone(_)) => bail!("{halt}"),
            Some(Halt::Signal) => break,
            None => {}
        }
        if actor.may_step() {
            actor.step();
        }
        // Weights and credit are read when a batch goes out, not at every step.
        if actor.batch_full() || !actor.may_step() {
            actor.flush(&mut link)?;
            actor.drain(&mut link)?;
            if !actor.may_step() && !actor.over() {
                actor.wait(&mut link, IDLE_WAIT)?;
                actor.drain(&mut link)?;
            }
        }
        actor.report(&mut link)?;
    }
    Ok(())
}

/// Waits for the learner's first weights; `None` if the run ends first.
fn first_weights(link: &mut ShmLink) -> anyhow::Result<Option<WeightSnapshot>> {
    let started = Instant::now();
    loop {
        while let Some(message) = link.receive()? {
            match message {
                Message::Weights(weights) => return Ok(Some(weights)),
                Message::Control(Control::Stop) => return Ok(None),
                Message::Status(status) if status.finished => return Ok(None),
                _ => {}
            }
        }
        if link.termination_requested() {
            return Ok(None);
        }
        if started.elapsed() > HEARTBEAT_TIMEOUT {
            bail!("no weights from the learner after {} s", HEARTBEAT_TIMEOUT.as_secs());
        }
        link.wait(IDLE_WAIT)?;
    }
}
