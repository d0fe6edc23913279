//! The learner and actor processes of a distributed run: each joins the run's shared
//! memory, drives its component loop, and exits when training ends, when the launcher
//! says stop, on SIGINT/SIGTERM, or when the launcher is gone.

use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use envs::EnvSpec;
use protocol::{Control, LearnerStatus, Message, RunId, WeightSnapshot};
use transport::shm::ShmLink;
use transport::{Link, Role};

use crate::actor_loop::ActorLoop;
use crate::config::TrainConfig;
use crate::learner_loop::{LearnerLoop, Start, ValidationMode};
use crate::remote::Listener;
use crate::run_dir::RunDir;

/// The subcommand of the supervisor's executable that runs a learner process, with
/// `--run-dir DIR --run-id ID [--resume] [--listen ENDPOINT]`.
pub const LEARNER_PROCESS: &str = "learner-process";
/// The subcommand that runs an actor process, with `--slot N --incarnation K --run-dir
/// DIR --run-id ID`.
pub const ACTOR_PROCESS: &str = "actor-process";

/// What a process of a distributed run is told by the supervisor that starts it; the
/// run's token comes in the environment ([`RUN_TOKEN_VARIABLE`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ProcessArgs {
    /// The run directory, holding `config.toml`.
    pub run_dir: std::path::PathBuf,
    /// The run's id on this host, which names its shared-memory services.
    pub run_id: String,
    /// The launcher that started the process: its parent while it lives.
    pub launcher_pid: u32,
}

/// The environment variable that hands a process its launch's token.
pub const RUN_TOKEN_VARIABLE: &str = "RLSHAPE_RUN_TOKEN";
/// The run directory's file (`rw-------`) of the current launch: its run id and token,
/// which a process must match before it joins; removed when the launch ends.
pub(crate) const LAUNCH_FILE: &str = ".launch";

/// A process that hears no heartbeat from the launcher for this long says so, and goes on
/// waiting while its launcher lives.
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
    check_launched(&run, args)?;
    let config = run.config()?;
    let spec = config.validate().map_err(|e| anyhow::anyhow!("{}: {e}", RunDir::CONFIG))?;
    let run_id = RunId::new(&args.run_id).map_err(anyhow::Error::msg)?;
    transport::shm::quiet_logs();
    let link = ShmLink::join(&run_id, role, config.actors as usize)
        .with_context(|| format!("joining run {run_id} as {role:?}"))?;
    Ok(Joined { run, config, spec, link })
}

/// Refuses a process its launcher did not start for this launch of the run: a second
/// learner started by hand would overwrite the live run's log, an actor of a made-up run
/// id would leave shared memory no launch removes.
///
/// # Errors
/// A usage error naming what does not match.
fn check_launched(run: &RunDir, args: &ProcessArgs) -> anyhow::Result<()> {
    let refuse = |why: &str| {
        crate::UsageError(format!(
            "{why}: the learner and actor processes are started by the launcher, one of each role per launch"
        ))
    };
    let token =
        std::env::var(RUN_TOKEN_VARIABLE).map_err(|_| refuse(&format!("no {RUN_TOKEN_VARIABLE} given")))?;
    let launch = std::fs::read_to_string(run.path().join(LAUNCH_FILE))
        .map_err(|_| refuse(&format!("{} is not being launched", run.path().display())))?;
    match launch.split_whitespace().collect::<Vec<_>>()[..] {
        [run_id, ours] if run_id == args.run_id && ours == token => {}
        [run_id, _] if run_id != args.run_id => {
            Err(refuse(&format!("run {} is not the one launched", args.run_id)))?
        }
        _ => Err(refuse(&format!("{RUN_TOKEN_VARIABLE} is not this launch's")))?,
    }
    if std::os::unix::process::parent_id() != args.launcher_pid {
        Err(refuse(&format!("the launcher (pid {}) is not this process's parent", args.launcher_pid)))?;
    }
    Ok(())
}

/// Why an actor or a process stops.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Halt {
    /// Training is over, or the launcher said stop.
    RunOver,
    /// SIGINT or SIGTERM: an orderly end.
    Signal,
    /// The launcher that started the process died (it has another parent now): an error.
    LauncherGone(u32),
    /// A remote actor heard nothing of the learner for too long (killed, cut off, or it
    /// gave the actor's slot away): it asks for a slot again.
    LearnerLost,
}

impl std::fmt::Display for Halt {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Halt::RunOver => f.write_str("the run finished"),
            Halt::Signal => f.write_str("interrupted by a signal"),
            Halt::LauncherGone(pid) => write!(f, "the launcher (pid {pid}) is gone"),
            Halt::LearnerLost => f.write_str("lost the learner"),
        }
    }
}

/// Watches for the reasons a process must stop on its own. A launcher that dies leaves
/// its processes to another parent, which tells a dead launcher from a silent one: one
/// stopped (SIGSTOP, Ctrl-Z) or starved for longer than [`HEARTBEAT_TIMEOUT`] is waited
/// for, with a note, and the run goes on when it does. Parent ids cannot be fooled by pid
/// reuse: the process's parent changes the moment the launcher dies.
struct Watchdog {
    last_check: Instant,
    launcher: u32,
    noted_silence: bool,
}

impl Watchdog {
    fn new(launcher: u32) -> Self {
        Self { last_check: Instant::now(), launcher, noted_silence: false }
    }

    /// Why the process must stop now, if it must.
    fn check(&mut self, link: &impl Link, since_heartbeat: Duration) -> Option<Halt> {
        if self.last_check.elapsed() < CHECK_INTERVAL {
            return None;
        }
        self.last_check = Instant::now();
        if std::os::unix::process::parent_id() != self.launcher {
            return Some(Halt::LauncherGone(self.launcher));
        }
        let silent = since_heartbeat > HEARTBEAT_TIMEOUT;
        if silent && !self.noted_silence {
            eprintln!(
                "no heartbeat from the launcher (pid {}) for {} s, but it is alive (stopped?); waiting for it",
                self.launcher,
                since_heartbeat.as_secs()
            );
        }
        self.noted_silence = silent;
        link.termination_requested().then_some(Halt::Signal)
    }
}

/// [`LEARNER_PROCESS`]: trains until the episode budget is spent, from the run's
/// checkpoint if `resume`; with `listen`, actors on other hosts join there too.
///
/// # Errors
/// Training faults, files, the link, the endpoint, or an interruption (which saves a
/// checkpoint).
pub fn learner_process(args: &ProcessArgs, resume: bool, listen: Option<&str>) -> anyhow::Result<()> {
    let Joined { run, config, spec, mut link } = join(args, Role::Learner)?;
    let start = if resume { Start::Resume } else { Start::Fresh };
    let mut learner = LearnerLoop::new(&spec, &config, &run, ValidationMode::Background, start)?;
    let run_id = RunId::new(&args.run_id).map_err(anyhow::Error::msg)?;
    let listener = listen
        .map(|endpoint| {
            Listener::open(&run, &config, endpoint, &run_id)
                .with_context(|| format!("listening on {endpoint}"))
        })
        .transpose()?;
    learner.announce(&mut link)?;
    let mut watchdog = Watchdog::new(args.launcher_pid);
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
    if let Some(listener) = &listener {
        learner.note_network(&listener.hosts(), listener.summary());
    }
    learner.finish(&mut link)?;
    // The gateway repeats the final status to remote actors before it stops.
    if let Some(listener) = listener {
        listener.close(&mut link)?;
    }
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
    let mut watchdog = Watchdog::new(args.launcher_pid);
    let mut halt = |link: &ShmLink, silence: Silence| watchdog.check(link, silence.heartbeat);
    drive_actor(&mut link, &spec, &config, slot, incarnation, &mut halt)?;
    Ok(())
}

/// How long an actor has heard nothing of what it waits for.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Silence {
    /// Since the launcher's last heartbeat.
    pub(crate) heartbeat: Duration,
    /// Since the learner last took transitions the actor has in flight.
    pub(crate) credit: Duration,
}

/// Asked now and then by an actor: whether it must stop, given its link and its silence.
pub(crate) type HaltCheck<'a, L> = dyn FnMut(&L, Silence) -> Option<Halt> + 'a;

/// Actor `slot` (restarted `incarnation` times before) over `link`, on any transport:
/// waits for the first weights, then steps envs until training is over or `halt` says
/// stop. Returns why it ended ([`Halt::RunOver`], [`Halt::Signal`] or
/// [`Halt::LearnerLost`]).
///
/// # Errors
/// The link, weights that do not fit the env, or a halt that is an error.
pub(crate) fn drive_actor<L: Link>(
    link: &mut L,
    spec: &EnvSpec,
    config: &TrainConfig,
    slot: u32,
    incarnation: u32,
    halt: &mut HaltCheck<'_, L>,
) -> anyhow::Result<Halt> {
    let weights = match first_weights(link, halt)? {
        Ok(weights) => weights,
        Err(halt) => return Ok(halt),
    };
    let mut actor = ActorLoop::new(spec, config, slot, incarnation, &weights)?;
    actor.drain(link)?;
    while !actor.over() {
        match halt(link, Silence { heartbeat: actor.since_heartbeat(), credit: actor.since_credit() }) {
            Some(halt @ Halt::LauncherGone(_)) => bail!("{halt}"),
            Some(halt) => return Ok(halt),
            None => {}
        }
        if actor.may_step() {
            actor.step();
        }
        // Weights and credit are read when a batch goes out, not at every step.
        if actor.batch_full() || !actor.may_step() {
            actor.flush(link)?;
            actor.drain(link)?;
            if !actor.may_step() && !actor.over() {
                actor.wait(link, IDLE_WAIT)?;
                actor.drain(link)?;
            }
        }
        actor.report(link)?;
    }
    Ok(Halt::RunOver)
}

/// Waits for the learner's first weights (a resumed learner may take a while to read its
/// checkpoint), or for why the actor stops before they come.
///
/// # Errors
/// The link, or a launcher that is gone.
fn first_weights<L: Link>(
    link: &mut L,
    halt: &mut HaltCheck<'_, L>,
) -> anyhow::Result<Result<WeightSnapshot, Halt>> {
    let mut last_heartbeat = Instant::now();
    loop {
        while let Some(message) = link.receive()? {
            match message {
                Message::Control(Control::Heartbeat) => last_heartbeat = Instant::now(),
                Message::Weights(weights) => return Ok(Ok(weights)),
                Message::Control(Control::Stop) | Message::Status(LearnerStatus { finished: true, .. }) => {
                    return Ok(Err(Halt::RunOver));
                }
                _ => {}
            }
        }
        match halt(link, Silence { heartbeat: last_heartbeat.elapsed(), credit: Duration::ZERO }) {
            Some(halt @ Halt::LauncherGone(_)) => bail!("{halt}"),
            Some(halt) => return Ok(Err(halt)),
            None => {}
        }
        link.wait(IDLE_WAIT)?;
    }
}
