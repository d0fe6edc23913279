//! The distributed mode's supervisor: starts the learner and actor processes (this
//! binary, with hidden subcommands), tells an observer the learner's status,
//! sends heartbeats, restarts actors that die, stops everything when training ends or
//! on Ctrl-C, and removes the run's shared memory, and that of crashed earlier runs.

use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use protocol::{Control, LearnerStatus, Message, RunId};
use transport::shm::{self, ShmLink};
use transport::{Link, Role};

use crate::config::TrainConfig;
use crate::learner_loop::{RunSummary, Start};
use crate::observer::Observer;
use crate::processes::{ACTOR_PROCESS, LAUNCH_FILE, LEARNER_PROCESS, RUN_TOKEN_VARIABLE};
use crate::run_dir::RunDir;

/// Heartbeats per [`crate::processes::HEARTBEAT_TIMEOUT`]: plenty.
const HEARTBEAT_INTERVAL: Duration = Duration::from_millis(500);
/// How often the supervisor looks at its children and the status.
const POLL_INTERVAL: Duration = Duration::from_millis(50);
/// How long processes get to exit after a stop before they are killed.
const STOP_GRACE: Duration = Duration::from_secs(10);
/// Restarts of one actor slot after which the run is given up.
const MAX_RESTARTS_PER_SLOT: u32 = 20;

/// A run id that is unique on the host and names the launcher's pid, so a later
/// launcher can tell whether the run's owner is still alive.
fn new_run_id() -> RunId {
    let nanos =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.subsec_nanos());
    RunId::new(&format!("p{}-{nanos:08x}", std::process::id())).expect("the id has only allowed characters")
}

/// The launcher pid a run id names, if it was made by [`new_run_id`].
fn owner_pid(run: &RunId) -> Option<u32> {
    run.as_str().strip_prefix('p')?.split('-').next()?.parse().ok()
}

/// Removes the shared memory of runs none of whose processes lives.
fn remove_stale_runs(observer: &mut dyn Observer) {
    for run in shm::runs_on_host() {
        match shm::remove_if_stale(&run, owner_may_be_starting(&run)) {
            Ok(Some(n)) => {
                observer.note(&format!("removed {n} shared-memory files left by crashed run {run}"))
            }
            Ok(None) => {}
            Err(e) => observer.note(&format!("warning: cannot remove the files of stale run {run}: {e}")),
        }
    }
}

/// Whether the launcher a run id names lives and started before the run's first file
/// (so it is that launcher, not a later process that got its pid), and may still be
/// creating the run's first node.
fn owner_may_be_starting(run: &RunId) -> bool {
    let Some(started) = owner_pid(run).and_then(process_start) else { return false };
    let oldest = shm::run_files(run)
        .iter()
        .filter_map(|path| std::fs::symlink_metadata(path).and_then(|meta| meta.modified()).ok())
        .min();
    oldest.is_none_or(|oldest| started <= oldest)
}

/// When process `pid` started, from `/proc` (its start in clock ticks after boot, at
/// Linux's fixed USER_HZ of 100 per second, after the boot time of `/proc/stat`); whole
/// seconds, rounded down.
fn process_start(pid: u32) -> Option<std::time::SystemTime> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Field 22; the fields after the command name, which may hold spaces, start at 3.
    let ticks: u64 = stat.rsplit_once(')')?.1.split_whitespace().nth(19)?.parse().ok()?;
    let boot: u64 = std::fs::read_to_string("/proc/stat")
        .ok()?
        .lines()
        .find_map(|line| line.strip_prefix("btime "))?
        .trim()
        .parse()
        .ok()?;
    Some(std::time::UNIX_EPOCH + Duration::from_secs(boot + ticks / 100))
}

struct Processes {
    run: RunDir,
    run_id: RunId,
    start: Start,
    token: String,
    listen: Option<String>,
}

impl Processes {
    fn spawn(&self, role: &[String]) -> anyhow::Result<Child> {
        let exe = crate::own_executable()?;
        Command::new(&exe)
            .args(role)
            .arg("--run-dir")
            .arg(self.run.path())
            .arg("--run-id")
            .arg(self.run_id.as_str())
            .arg("--launcher-pid")
            .arg(std::process::id().to_string())
            // In the environment, which only this user can read (/proc/PID/environ),
            // not on the command line, which every user sees.
            .env(RUN_TOKEN_VARIABLE, &self.token)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::inherit())
            .spawn()
            .with_context(|| format!("starting {}", exe.display()))
    }

    fn learner(&self) -> anyhow::Result<Child> {
        let mut role = vec![LEARNER_PROCESS.to_owned()];
        if self.start == Start::Resume {
            role.push("--resume".to_owned());
        }
        if let Some(endpoint) = &self.listen {
            role.extend(["--listen".to_owned(), endpoint.clone()]);
        }
        self.spawn(&role)
    }

    fn actor(&self, slot: u32, incarnation: u32) -> anyhow::Result<Child> {
        self.spawn(&[
            ACTOR_PROCESS.to_owned(),
            "--slot".to_owned(),
            slot.to_string(),
            "--incarnation".to_owned(),
            incarnation.to_string(),
        ])
    }
}

struct ActorProcess {
    child: Child,
    incarnation: u32,
}

fn describe(status: ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (status.code(), status.signal()) {
        (Some(code), _) => format!("exit code {code}"),
        (None, Some(signal)) => format!("signal {signal}"),
        (None, None) => "an unknown status".to_owned(),
    }
}

/// Waits up to `grace` for every child, then kills the rest.
fn reap(children: &mut [&mut Child], grace: Duration) {
    let deadline = Instant::now() + grace;
    for child in children {
        while Instant::now() < deadline && matches!(child.try_wait(), Ok(None)) {
            std::thread::sleep(POLL_INTERVAL);
        }
        if matches!(child.try_wait(), Ok(None)) {
            // Already gone is fine: either way it is not running afterwards.
            drop(child.kill());
        }
        drop(child.wait());
    }
}

/// Runs training as one learner and `config.actors` actor processes, each this process's
/// own executable started with [`LEARNER_PROCESS`] or [`ACTOR_PROCESS`] (the executable
/// must hand those to [`crate::learner_process`] and [`crate::actor_process`]). With
/// `listen`, the learner also takes actors of other hosts there (`config.remote_actors`
/// slots; the ticket for them is the run directory's [`crate::TICKET`]).
///
/// # Errors
/// If a process cannot start, the learner fails, an actor keeps dying, or the run is
/// interrupted; the run directory keeps the newest checkpoint.
pub fn supervise(
    config: &TrainConfig,
    run: &RunDir,
    start: Start,
    listen: Option<&str>,
    observer: &mut dyn Observer,
) -> anyhow::Result<RunSummary> {
    crate::remote::check_listening(config, listen)?;
    shm::quiet_logs();
    remove_stale_runs(observer);
    let run_id = new_run_id();
    // The secret the processes of one launch prove they belong to it with.
    let token = crate::remote::random_token()?;
    run.write(LAUNCH_FILE, format!("{run_id} {token}\n").as_bytes())?;
    let processes = Processes {
        run: run.clone(),
        run_id: run_id.clone(),
        start,
        token,
        listen: listen.map(str::to_owned),
    };
    let outcome = {
        let mut link = ShmLink::join(&run_id, Role::Supervisor, config.actors as usize)?;
        observer.note(&format!("run {run_id}: shared-memory services rlshape/{run_id}/*"));
        watch(config, &processes, &mut link, observer)
    };
    let removed = shm::remove_run_files(&run_id);
    for entry in shm::foreign_entries(&run_id) {
        observer.note(&format!(
            "warning: {} is named like this run's shared memory but is not its own; left as it is",
            entry.display()
        ));
    }
    // Its processes are gone: nothing may join the run with its token any more.
    drop(std::fs::remove_file(run.path().join(LAUNCH_FILE)));
    observer.finish();
    let summary = outcome?;
    removed.with_context(|| format!("removing the shared memory of run {run_id}"))?;
    Ok(summary)
}

fn watch(
    config: &TrainConfig,
    processes: &Processes,
    link: &mut ShmLink,
    observer: &mut dyn Observer,
) -> anyhow::Result<RunSummary> {
    let mut learner = processes.learner()?;
    observer.note(&format!("learner started (pid {})", learner.id()));
    let mut actors = Vec::new();
    for slot in 0..config.actors {
        let child = processes.actor(slot, 0)?;
        observer.note(&format!("actor {slot} started (pid {})", child.id()));
        actors.push(ActorProcess { child, incarnation: 0 });
    }
    let mut last_heartbeat: Option<Instant> = None;
    let mut finished = false;
    let mut heard = vec![None; config.slots() as usize];
    let learner_status = loop {
        if last_heartbeat.is_none_or(|t| t.elapsed() >= HEARTBEAT_INTERVAL) {
            link.send(&Message::Control(Control::Heartbeat))?;
            last_heartbeat = Some(Instant::now());
        }
        while let Some(message) = link.receive()? {
            if let Message::Status(status) = message {
                finished |= status.finished;
                announce_first_transitions(&status, &mut heard, observer);
                observer.status(&status);
            }
        }
        if let Some(status) = learner.try_wait()? {
            break status;
        }
        if link.termination_requested() {
            stop(link, &mut learner, &mut actors);
            bail!("interrupted; {}", processes.run.resume_hint());
        }
        for (slot, actor) in (0u32..).zip(actors.iter_mut()) {
            let Some(status) = actor.child.try_wait()? else { continue };
            if finished {
                continue;
            }
            if actor.incarnation >= MAX_RESTARTS_PER_SLOT {
                stop(link, &mut learner, &mut actors);
                bail!("actor {slot} died {} times; giving up", MAX_RESTARTS_PER_SLOT + 1);
            }
            link.clean_up_dead_processes();
            actor.incarnation += 1;
            actor.child = processes.actor(slot, actor.incarnation)?;
            observer.note(&format!(
                "actor {slot} ended with {}; restarted it as incarnation {} (pid {})",
                describe(status),
                actor.incarnation,
                actor.child.id()
            ));
        }
        link.wait(POLL_INTERVAL)?;
    };
    link.send(&Message::Control(Control::Stop))?;
    let mut children: Vec<&mut Child> = actors.iter_mut().map(|a| &mut a.child).collect();
    reap(&mut children, STOP_GRACE);
    if !learner_status.success() {
        bail!("the learner ended with {}; {}", describe(learner_status), processes.run.resume_hint());
    }
    let path = processes.run.path().join(RunDir::SUMMARY);
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))
}

/// Says when the learner has taken the first transitions of an actor incarnation (for a
/// restarted actor, the moment its restart is complete); `heard` holds, per slot, the
/// newest incarnation announced.
fn announce_first_transitions(
    status: &LearnerStatus,
    heard: &mut [Option<u32>],
    observer: &mut dyn Observer,
) {
    for (slot, (credit, heard)) in status.consumed.iter().zip(heard).enumerate() {
        if credit.transitions > 0 && *heard != Some(credit.incarnation) {
            *heard = Some(credit.incarnation);
            observer.note(&format!(
                "actor {slot} incarnation {}: the learner takes its transitions",
                credit.incarnation
            ));
        }
    }
}

/// Tells every process to stop and waits for them, killing those that do not.
fn stop(link: &mut ShmLink, learner: &mut Child, actors: &mut [ActorProcess]) {
    // Even if the stop cannot be sent, the processes are reaped (killed) below.
    drop(link.send(&Message::Control(Control::Stop)));
    let mut children: Vec<&mut Child> =
        std::iter::once(learner).chain(actors.iter_mut().map(|a| &mut a.child)).collect();
    reap(&mut children, STOP_GRACE);
}
