//! Links over iceoryx2 shared memory between processes of one host.
//!
//! Each [`Channel`] is one publish-subscribe service of raw bytes (the
//! [`protocol::wire`] encoding); two event services wake the learner and the actors, so a
//! process with nothing to do sleeps in [`Link::wait`] instead of polling. Every file of
//! a run starts with the run's prefix, [`file_prefix`], so runs never meet and a run's
//! leftovers can be found and removed by name.
//!
//! Service limits are set for the number of actors, with spare slots for restarted
//! ones (iceoryx2's defaults allow two publishers per service). Weights and status keep
//! only their newest message (a buffer of one that overwrites), so the learner never
//! waits for a slow actor and a restarted actor gets the latest at once. The stream to
//! the learner never overwrites: the actors' credit keeps it from filling.

use std::collections::HashMap;
use std::os::unix::fs::{DirBuilderExt, FileTypeExt, MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use iceoryx2::node::NodeWaitFailure;
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use protocol::{Channel, Message, RunId};

use crate::{Link, Rejected, Role, SendsBytes, TransportError};

/// Actor slots beyond `--actors`, for restarted actors whose dead predecessors are not
/// yet cleaned up.
pub const SPARE_SLOTS: usize = 4;
/// Messages the learner's subscriber holds per actor before an actor's send waits.
pub const TO_LEARNER_BUFFER: usize = 256;
/// First message size the publishers reserve for; larger ones grow the segment.
const INITIAL_MESSAGE_BYTES: usize = 64 * 1024;
/// How long [`Link::wait`] of an actor or the learner polls before it blocks on the
/// wake event, giving its core to any other process there between polls. A message that
/// comes within it is seen at once instead of after a wake-up, and, above all, its
/// sender's notification finds nobody asleep: waking a sleeping process cost the sender
/// 5–15 µs per message here, and at replay ratio 1 an actor's credit comes every other
/// update (about 300 µs for MountainCar's network), so an actor that slept after 50 µs
/// of polling made every status the learner sent a wake-up (docs/perf/README.md,
/// "Waiting without wake-ups"). An idle process polls only this long per wait.
const POLL_BEFORE_BLOCKING: Duration = Duration::from_millis(1);
/// How long a batch for the learner is retried while no learner subscribes.
const DELIVERY_PATIENCE: Duration = Duration::from_secs(2);
/// How often publishers look for new subscribers, which is when a subscriber that
/// joined late gets the newest weights and status from the history.
const CONNECTION_UPDATE_INTERVAL: Duration = Duration::from_millis(20);

/// The prefix of every shared-memory file of `run`.
pub fn file_prefix(run: &RunId) -> String {
    format!("rlshape_{run}_")
}

/// Sets iceoryx2's log level from `IOX2_LOG_LEVEL`, or to errors only, which hides its
/// warning that no config file exists (the defaults are what a run wants).
pub fn quiet_logs() {
    set_log_level_from_env_or(LogLevel::Error);
}

/// The directory of this user's runs' iceoryx2 nodes, services and sockets:
/// `$XDG_RUNTIME_DIR/rlshape`, or `/tmp/rlshape-UID` where there is no runtime directory.
/// Not iceoryx2's default `/tmp/iceoryx2`, which any local user may create first, fill
/// with entries that break every later launch, or use to delete a run's sockets.
pub fn private_root() -> PathBuf {
    match std::env::var_os("XDG_RUNTIME_DIR").filter(|dir| !dir.is_empty()) {
        Some(dir) => PathBuf::from(dir).join("rlshape"),
        None => PathBuf::from(format!("/tmp/rlshape-{}", own_uid())),
    }
}

/// This process's effective user id (the owner of its `/proc/self`).
fn own_uid() -> u32 {
    std::fs::metadata("/proc/self").map_or(u32::MAX, |meta| meta.uid())
}

/// Creates [`private_root`] (`rwx------`) if it is missing, and checks that it is this
/// user's own directory, closed to others.
///
/// # Errors
/// Naming the entry and what is wrong with it: a symbolic link, not a directory, another
/// user's, or open to others.
pub fn ensure_private_root() -> Result<PathBuf, TransportError> {
    let root = private_root();
    if let Err(e) = std::fs::DirBuilder::new().mode(0o700).create(&root)
        && e.kind() != std::io::ErrorKind::AlreadyExists
    {
        return Err(TransportError::Shm(format!("cannot create {}: {e}", root.display())));
    }
    let meta = std::fs::symlink_metadata(&root)
        .map_err(|e| TransportError::Shm(format!("cannot read {}: {e}", root.display())))?;
    let problem = if meta.file_type().is_symlink() {
        Some("is a symbolic link".to_owned())
    } else if !meta.is_dir() {
        Some("is not a directory".to_owned())
    } else if meta.uid() != own_uid() {
        Some(format!("belongs to uid {}, not to this user (uid {})", meta.uid(), own_uid()))
    } else if meta.mode() & 0o077 != 0 {
        Some(format!("is open to other users (mode {:o})", meta.mode() & 0o777))
    } else {
        None
    };
    match problem {
        Some(problem) => Err(TransportError::Shm(format!(
            "{} {problem}; it holds this user's shared-memory runs and must be the user's own \
             rwx------ directory: remove it",
            root.display()
        ))),
        None => Ok(root),
    }
}

/// Where iceoryx2 keeps a run's files on this host: POSIX shared memory (which glibc's
/// `shm_open` puts in iceoryx2's `SHARED_MEMORY_DIRECTORY` whatever the config says) and
/// the private root.
fn resource_dirs() -> [PathBuf; 2] {
    let shm = String::from_utf8_lossy(iceoryx2_pal_configuration::SHARED_MEMORY_DIRECTORY).into_owned();
    [PathBuf::from(shm), private_root()]
}

/// The iceoryx2 config of `run`: iceoryx2's own (its config file, where there is one)
/// with the run's file prefix and this user's private root.
fn run_config(run: &RunId) -> Result<Config, TransportError> {
    let mut config = Config::global_config().clone();
    config.global.prefix =
        FileName::new(file_prefix(run).as_bytes()).map_err(|e| shm_error("the file prefix")(&e))?;
    let root = format!("{}/", ensure_private_root()?.display());
    let root = iceoryx2::prelude::Path::new(root.as_bytes()).map_err(|e| shm_error("the root path")(&e))?;
    config.global.set_root_path(&root);
    Ok(config)
}

/// Every entry on the host whose name starts with `prefix`.
fn files_with_prefix(prefix: &str) -> Vec<PathBuf> {
    fn walk(dir: &Path, prefix: &str, found: &mut Vec<PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else { return };
        for entry in entries.flatten() {
            let path = entry.path();
            if entry.file_name().to_string_lossy().starts_with(prefix) {
                found.push(path);
            } else if entry.file_type().is_ok_and(|t| t.is_dir()) {
                walk(&path, prefix, found);
            }
        }
    }
    let mut found = Vec::new();
    for dir in resource_dirs() {
        walk(&dir, prefix, &mut found);
    }
    found
}

/// The shared-memory entries named like `run`'s on this host.
pub fn run_files(run: &RunId) -> Vec<PathBuf> {
    files_with_prefix(&file_prefix(run))
}

/// Whether `path` is what iceoryx2 makes for this user: a file or socket of its own, not
/// a symbolic link, directory or another user's entry.
fn is_own_entry(path: &Path) -> bool {
    std::fs::symlink_metadata(path).is_ok_and(|meta| {
        let kind = meta.file_type();
        (kind.is_file() || kind.is_socket()) && meta.uid() == own_uid()
    })
}

/// The entries named like `run`'s that are not its own (symbolic links, directories,
/// other users' files): planted by someone else, never followed, changed or removed.
pub fn foreign_entries(run: &RunId) -> Vec<PathBuf> {
    run_files(run)
        .into_iter()
        .filter(|path| std::fs::symlink_metadata(path).is_ok() && !is_own_entry(path))
        .collect()
}

/// Removes every shared-memory file of `run` that is its own (never a foreign entry,
/// [`foreign_entries`]), and the node directories that held only its files; call it only
/// when no process of the run is alive. Returns how many files were removed.
///
/// # Errors
/// If a file exists but cannot be removed.
pub fn remove_run_files(run: &RunId) -> std::io::Result<usize> {
    let files: Vec<PathBuf> = run_files(run).into_iter().filter(|path| is_own_entry(path)).collect();
    for file in &files {
        match std::fs::remove_file(file) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(e),
            _ => {}
        }
    }
    for file in &files {
        let Some(dir) = file.parent() else { continue };
        let resource_dir = resource_dirs().iter().any(|root| {
            let nodes = root.join("nodes");
            root == dir || nodes == dir || root.join("services") == dir
        });
        if !resource_dir && std::fs::read_dir(dir).is_ok_and(|mut entries| entries.next().is_none()) {
            // Another process may have just put a file there; then the directory stays.
            drop(std::fs::remove_dir(dir));
        }
    }
    Ok(files.len())
}

/// Takes group and others' access away from every file of `run`. iceoryx2 makes its
/// node counter segment writable by every user, so users of one domain share it; a
/// run's domain is its own, and its files stay its user's. The mode is changed on the
/// opened file (`fchmod`), opened without following a link, and only if it is this
/// user's: a planted link or file is never touched.
fn make_private(run: &RunId) {
    use std::os::unix::fs::OpenOptionsExt;
    for path in run_files(run) {
        let Ok(meta) = std::fs::symlink_metadata(&path) else { continue };
        if !meta.file_type().is_file() || meta.mode() & 0o077 == 0 {
            continue;
        }
        let opened = std::fs::OpenOptions::new()
            .read(true)
            .custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK)
            .open(&path);
        // The file may be gone (a process of the run just left); then nothing is open.
        let Ok(file) = opened else { continue };
        if let Ok(meta) = file.metadata()
            && meta.is_file()
            && meta.uid() == own_uid()
        {
            drop(file.set_permissions(std::fs::Permissions::from_mode(meta.mode() & 0o700)));
        }
    }
}

/// Removes what `run` left if none of its processes lives (iceoryx2 tells a live node
/// by the lock it holds on its monitor file, which pid reuse cannot fool): the dead
/// nodes' resources by iceoryx2's own cleanup, then the rest by name. A run without
/// any node yet is left alone while `owner_starting` says its launcher may be creating it.
/// Returns how many files were removed by name, or `None` if the run lives.
///
/// # Errors
/// If the nodes cannot be listed or a file cannot be removed.
pub fn remove_if_stale(run: &RunId, owner_starting: bool) -> Result<Option<usize>, TransportError> {
    let config = run_config(run)?;
    let (mut alive, mut nodes) = (false, 0);
    Node::<ipc::Service>::list(&config, |state| {
        nodes += 1;
        match state {
            NodeState::Alive(_) => alive = true,
            // Best effort: what it leaves, the sweep by name below removes.
            NodeState::Dead(view) => drop(view.try_remove_stale_resources()),
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => {}
        }
        CallbackProgression::Continue
    })
    .map_err(|e| shm_error("listing the nodes")(&e))?;
    if alive || (nodes == 0 && owner_starting) {
        return Ok(None);
    }
    remove_run_files(run)
        .map(Some)
        .map_err(|e| TransportError::Shm(format!("removing run {run}'s files: {e}")))
}

/// The runs that have shared-memory files of this user on this host.
pub fn runs_on_host() -> Vec<RunId> {
    // Only this user's: another user's runs are theirs to clean up, and their files are
    // not this user's to remove.
    let mut runs: Vec<RunId> = files_with_prefix("rlshape_")
        .iter()
        .filter(|path| is_own_entry(path))
        .filter_map(|path| {
            let name = path.file_name()?.to_str()?;
            RunId::new(name.strip_prefix("rlshape_")?.split('_').next()?).ok()
        })
        .collect();
    runs.sort_by(|a, b| a.as_str().cmp(b.as_str()));
    runs.dedup();
    runs
}

type Bytes = [u8];

/// One role's connection to a run over iceoryx2.
pub struct ShmLink {
    role: Role,
    node: Node<ipc::Service>,
    publishers: HashMap<Channel, Publisher<ipc::Service, Bytes, ()>>,
    subscribers: Vec<Subscriber<ipc::Service, Bytes, ()>>,
    wake_learner: Notifier<ipc::Service>,
    wake_actors: Notifier<ipc::Service>,
    listener: Option<Listener<ipc::Service>>,
    encoded: Vec<u8>,
    rejected: Rejected,
    connections_updated: Instant,
    /// A termination request that a wait took (iceoryx2's node wait consumes it).
    terminated: bool,
}

fn shm_error(what: &str) -> impl Fn(&dyn std::fmt::Debug) -> TransportError + '_ {
    move |e| TransportError::Shm(format!("{what}: {e:?}"))
}

impl ShmLink {
    /// Joins `run` as `role`, in a run of `actors` actor slots (every process of the
    /// run must pass the same number: it sizes the services).
    ///
    /// # Errors
    /// If a service cannot be created or opened, for example because a process of
    /// another build made it with other limits.
    pub fn join(run: &RunId, role: Role, actors: usize) -> Result<Self, TransportError> {
        let config = run_config(run)?;
        // The supervisor makes the run, under a new id: anything named like it already
        // was made by someone else. Later joiners never follow nor change such entries.
        let foreign = if role == Role::Supervisor { foreign_entries(run) } else { Vec::new() };
        if !foreign.is_empty() {
            let names: Vec<String> = foreign.iter().map(|p| p.display().to_string()).collect();
            return Err(TransportError::Shm(format!(
                "entries named like run {run}'s are not its own (symbolic links, directories or \
                 another user's files): {}; something else made them, so the run will not use them",
                names.join(", ")
            )));
        }
        let node = NodeBuilder::new()
            .config(&config)
            .create::<ipc::Service>()
            .map_err(|e| shm_error("creating the node")(&e))?;
        make_private(run);
        let slots = actors + SPARE_SLOTS;
        let max_nodes = slots + 8;

        let data_service = |channel: Channel| {
            let name =
                ServiceName::new(&run.service(channel)).map_err(|e| shm_error("a service name")(&e))?;
            let builder = node.service_builder(&name).publish_subscribe::<Bytes>().max_nodes(max_nodes);
            let builder = match channel {
                // One more publisher and subscriber than the run's own processes: a
                // gateway to actors on other hosts.
                Channel::ToLearner => builder
                    .max_publishers(slots + 1)
                    .max_subscribers(2)
                    .subscriber_max_buffer_size(TO_LEARNER_BUFFER)
                    .enable_safe_overflow(false),
                Channel::Weights | Channel::Status => builder
                    .max_publishers(2)
                    .max_subscribers(slots + 3)
                    .subscriber_max_buffer_size(1)
                    .history_size(1)
                    .enable_safe_overflow(true),
                _ => builder
                    .max_publishers(2)
                    .max_subscribers(slots + 3)
                    .subscriber_max_buffer_size(16)
                    .enable_safe_overflow(true),
            };
            builder.open_or_create().map_err(|e| shm_error(channel.name())(&e))
        };
        let event_service = |channel: Channel| {
            let name =
                ServiceName::new(&run.service(channel)).map_err(|e| shm_error("a service name")(&e))?;
            node.service_builder(&name)
                .event()
                .max_nodes(max_nodes)
                .max_notifiers(max_nodes)
                .max_listeners(max_nodes)
                .open_or_create()
                .map_err(|e| shm_error(channel.name())(&e))
        };

        let mut publishers = HashMap::new();
        for &channel in role.sends() {
            let publisher = data_service(channel)?
                .publisher_builder()
                .initial_max_slice_len(INITIAL_MESSAGE_BYTES)
                .allocation_strategy(AllocationStrategy::PowerOfTwo)
                .backpressure_strategy(BackpressureStrategy::RetryUntilDelivered)
                .create()
                .map_err(|e| shm_error("a publisher")(&e))?;
            publishers.insert(channel, publisher);
        }
        let subscribers = role
            .hears()
            .iter()
            .map(|&channel| {
                data_service(channel)?
                    .subscriber_builder()
                    .create()
                    .map_err(|e| shm_error("a subscriber")(&e))
            })
            .collect::<Result<_, _>>()?;
        let notifier = |channel| {
            event_service(channel)?.notifier_builder().create().map_err(|e| shm_error("a notifier")(&e))
        };
        let wake_learner = notifier(Channel::WakeLearner)?;
        let wake_actors = notifier(Channel::WakeActors)?;
        let listener = match role {
            Role::Actor(_) => Some(Channel::WakeActors),
            Role::Learner => Some(Channel::WakeLearner),
            // The gateway polls both sides; the launcher waits on the node.
            Role::Supervisor | Role::Gateway => None,
        }
        .map(|channel| {
            event_service(channel)?.listener_builder().create().map_err(|e| shm_error("a listener")(&e))
        })
        .transpose()?;
        Ok(Self {
            role,
            node,
            publishers,
            subscribers,
            wake_learner,
            wake_actors,
            listener,
            encoded: Vec::new(),
            rejected: Rejected::default(),
            connections_updated: Instant::now(),
            terminated: false,
        })
    }

    /// Removes what processes of this run that died left registered, so their slots
    /// can be reused and nobody waits on them.
    pub fn clean_up_dead_processes(&self) {
        self.node.try_cleanup_dead_nodes();
    }

    /// Sends bytes as they are, valid or not: the path of [`Link::send`], and of tests
    /// that feed the receiving side garbage.
    ///
    /// # Errors
    /// If this role does not send on `channel`, or the transport failed.
    pub fn send_raw(&mut self, channel: Channel, bytes: &[u8]) -> Result<(), TransportError> {
        let publisher =
            self.publishers.get(&channel).ok_or(TransportError::NotSender { role: self.role, channel })?;
        let publish = || -> Result<usize, TransportError> {
            let sample =
                publisher.loan_slice_uninit(bytes.len()).map_err(|e| shm_error("loaning a sample")(&e))?;
            sample.write_from_slice(bytes).send().map_err(|e| shm_error("sending")(&e))
        };
        // A publisher can miss a subscriber that registered at the same moment, and then
        // delivers to nobody; transitions must not vanish that way, so they are sent
        // again once the publisher has looked for subscribers, until the learner has them.
        let deadline = Instant::now() + DELIVERY_PATIENCE;
        while publish()? == 0 && channel == Channel::ToLearner {
            if Instant::now() > deadline {
                return Err(TransportError::NoReceiver(channel));
            }
            std::thread::sleep(Duration::from_millis(1));
            publisher.update_connections().map_err(|e| shm_error("connecting to new subscribers")(&e))?;
        }
        let wake =
            |notifier: &Notifier<ipc::Service>| notifier.notify().map_err(|e| shm_error("notifying")(&e));
        match channel {
            Channel::ToLearner => wake(&self.wake_learner)?,
            Channel::Control => {
                wake(&self.wake_learner)?;
                wake(&self.wake_actors)?
            }
            _ => wake(&self.wake_actors)?,
        };
        Ok(())
    }
}

impl SendsBytes for ShmLink {
    fn buffer(&mut self) -> &mut Vec<u8> {
        &mut self.encoded
    }

    fn send_bytes(&mut self, channel: Channel, bytes: &[u8]) -> Result<(), TransportError> {
        self.send_raw(channel, bytes)
    }
}

impl Link for ShmLink {
    fn send(&mut self, message: &Message) -> Result<(), TransportError> {
        crate::send_encoded(self, message)
    }

    fn receive(&mut self) -> Result<Option<Message>, TransportError> {
        if self.connections_updated.elapsed() >= CONNECTION_UPDATE_INTERVAL {
            for publisher in self.publishers.values() {
                publisher.update_connections().map_err(|e| shm_error("connecting to new subscribers")(&e))?;
            }
            self.connections_updated = Instant::now();
        }
        for subscriber in &self.subscribers {
            while let Some(sample) = subscriber.receive().map_err(|e| shm_error("receiving")(&e))? {
                match Message::decode(sample.payload()) {
                    Ok(message) => return Ok(Some(message)),
                    Err(error) => self.rejected.count(error),
                }
            }
        }
        Ok(None)
    }

    fn wait(&mut self, timeout: Duration) -> Result<(), TransportError> {
        // The launcher watches and answers nothing in a hurry: it does not poll.
        let poll = if self.role == Role::Supervisor { Duration::ZERO } else { POLL_BEFORE_BLOCKING };
        let poll_until = Instant::now() + poll.min(timeout);
        while Instant::now() < poll_until {
            for subscriber in &self.subscribers {
                if subscriber.has_samples().map_err(|e| shm_error("polling")(&e))? {
                    return Ok(());
                }
            }
            // Not a spin: the other actors that share this core run meanwhile.
            std::thread::yield_now();
        }
        match &self.listener {
            Some(listener) => {
                match listener.timed_wait(|_| {}, timeout) {
                    // A signal ends the wait early; `termination_requested` reports it.
                    Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
                    Err(e) => return Err(shm_error("waiting for an event")(&e)),
                }
            }
            // The node's wait takes a termination request it finds, before or after its
            // sleep, so it is kept here for `termination_requested`; a signal that cuts
            // the sleep short stays pending and is seen there too.
            None => {
                if let Err(NodeWaitFailure::TerminationRequest) = self.node.wait(timeout) {
                    self.terminated = true;
                }
            }
        }
        Ok(())
    }

    fn termination_requested(&self) -> bool {
        self.terminated || self.node.wait(Duration::ZERO).is_err()
    }

    fn rejected(&self) -> &Rejected {
        &self.rejected
    }
}

#[cfg(test)]
mod tests {
    use protocol::{Control, LearnerStatus, TransitionBatch};

    use super::*;

    fn unique_run(test: &str) -> RunId {
        RunId::new(&format!("test-{}-{test}", std::process::id())).unwrap()
    }

    #[test]
    fn messages_cross_and_garbage_is_counted() {
        let run = unique_run("cross");
        {
            let mut learner = ShmLink::join(&run, Role::Learner, 2).unwrap();
            let mut actors = [
                ShmLink::join(&run, Role::Actor(0), 2).unwrap(),
                ShmLink::join(&run, Role::Actor(1), 2).unwrap(),
            ];
            let mut supervisor = ShmLink::join(&run, Role::Supervisor, 2).unwrap();

            let mut batch = TransitionBatch::new(1, 2);
            batch.push(&[1.0, 2.0], 1, -1.0, &[3.0, 4.0], true, 1);
            actors[1].send_raw(Channel::ToLearner, b"not a message at all").unwrap();
            actors[1].send(&Message::Transitions(batch.clone())).unwrap();
            learner.wait(Duration::from_secs(5)).unwrap();
            assert_eq!(learner.receive().unwrap(), Some(Message::Transitions(batch)));
            assert_eq!(learner.rejected().total, 1);
            assert_eq!(learner.rejected().by_reason["bad-magic"], 1);

            for updates in [1, 2] {
                learner
                    .send(&Message::Status(LearnerStatus { updates, ..LearnerStatus::default() }))
                    .unwrap();
            }
            supervisor.send(&Message::Control(Control::Stop)).unwrap();
            for actor in &mut actors {
                actor.wait(Duration::from_secs(5)).unwrap();
                assert_eq!(actor.receive().unwrap(), Some(Message::Control(Control::Stop)));
                // Status keeps only the newest.
                assert!(matches!(actor.receive().unwrap(), Some(Message::Status(s)) if s.updates == 2));
                assert_eq!(actor.receive().unwrap(), None);
            }
            assert!(!run_files(&run).is_empty());
            assert!(runs_on_host().contains(&run));
        }
        remove_run_files(&run).unwrap();
        assert_eq!(run_files(&run), Vec::<PathBuf>::new());
    }

    /// A publisher made at the same moment as the subscriber can miss it at first; the
    /// batch must arrive anyway.
    #[test]
    fn batches_sent_while_the_learner_joins_are_not_lost() {
        for attempt in 0..40 {
            let run = unique_run(&format!("race-{attempt}"));
            let start = std::sync::Barrier::new(2);
            let received = std::thread::scope(|scope| {
                let learner = scope.spawn(|| {
                    start.wait();
                    let mut link = ShmLink::join(&run, Role::Learner, 1).unwrap();
                    let deadline = Instant::now() + Duration::from_secs(5);
                    while Instant::now() < deadline {
                        if let Some(Message::Transitions(batch)) = link.receive().unwrap() {
                            return Some(batch.sequence);
                        }
                        link.wait(Duration::from_millis(10)).unwrap();
                    }
                    None
                });
                start.wait();
                let mut actor = ShmLink::join(&run, Role::Actor(0), 1).unwrap();
                let mut batch = TransitionBatch::new(0, 1);
                batch.sequence = 7;
                actor.send(&Message::Transitions(batch)).unwrap();
                let received = learner.join().unwrap();
                drop(actor);
                received
            });
            remove_run_files(&run).unwrap();
            assert_eq!(received, Some(7), "attempt {attempt}");
        }
    }

    #[test]
    fn runs_do_not_hear_each_other() {
        let (one, two) = (unique_run("iso-a"), unique_run("iso-b"));
        {
            let mut actor = ShmLink::join(&one, Role::Actor(0), 1).unwrap();
            let mut own_learner = ShmLink::join(&one, Role::Learner, 1).unwrap();
            let mut other_learner = ShmLink::join(&two, Role::Learner, 1).unwrap();
            actor.send(&Message::Transitions(TransitionBatch::new(0, 1))).unwrap();
            other_learner.wait(Duration::from_millis(50)).unwrap();
            assert_eq!(other_learner.receive().unwrap(), None);
            assert!(matches!(own_learner.receive().unwrap(), Some(Message::Transitions(_))));
        }
        remove_run_files(&one).unwrap();
        remove_run_files(&two).unwrap();
    }
}
