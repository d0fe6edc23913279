//! Links over Zenoh between hosts: actors on other machines join a learner's run.
//!
//! ```text
//! joining host                         learner's host
//! actor ─ ZenohLink ─▶ network ─▶ Gateway ─ ShmLink (Role::Gateway) ─▶ learner
//! actor ◀─ ZenohLink ◀─ network ◀─ Gateway ◀─ weights, status, control ◀─ learner, launcher
//! ```
//!
//! The learner's host runs a [`Gateway`]: a thread that joins the run's shared memory as
//! [`Role::Gateway`] and repeats on the network what it hears there (weights, status,
//! control), and on shared memory what remote actors send (transitions, statistics), so
//! the learner hears remote actors exactly as local ones, with one wait and one wake-up
//! path (the cost is one copy of each batch). Before anything from the network is
//! repeated it is decoded and checked as shared memory's messages are (header, CRC,
//! sizes), and its actor slot must be one the gateway gave to a joining host, in the
//! incarnation it gave; refusals are counted by reason.
//!
//! Zenoh carries the bytes of [`protocol::wire`] under the run's service names as key
//! expressions. Sessions connect to explicit endpoints only (no multicast or gossip
//! scouting) and authenticate with a user and password that are fresh for every run; on
//! a `quic/` endpoint the traffic is encrypted under the run's own certificate authority
//! ([`Authority`]). A [`relay`] is a Zenoh router between joiners and the learner.
//! Transitions are sent with congestion control `Block`: a slow link slows its own actor,
//! whose credit bounds what is in flight. What the learner's host sends (weights, status,
//! control) goes with `Drop`, weights and status kept newest-only by the receiver: an
//! actor behind a slow link skips versions, never queues them, and the gateway never
//! waits for it (the newest weights and status are sent again while quiet, heartbeats
//! come twice a second). Remote actors get at most one weight snapshot per
//! [`WEIGHTS_INTERVAL`].

use std::collections::{HashMap, VecDeque};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use protocol::join::{JoinReply, JoinRequest, SlotGrant};
use protocol::{Channel, Message, RunId};
/// A Zenoh session: one per process, shared by its links.
pub use zenoh::Session;
use zenoh::Wait;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::query::Queryable;

mod refusals;
mod tls;
pub use refusals::refused_authentications;
pub use tls::{Authority, ServerIdentity, endpoint_address, endpoint_host};

use crate::shm::ShmLink;
use crate::{Link, Rejected, Role, SendsBytes, TransportError};

/// How long a granted slot stays its holder's without a message from it; then the
/// gateway frees it, and the next host to join gets it as a new incarnation.
pub const SLOT_TIMEOUT: Duration = Duration::from_secs(10);
/// How long the gateway waits for the network before it looks at shared memory again:
/// the most that weights, status and control are late for remote actors.
const GATEWAY_POLL: Duration = Duration::from_millis(1);
/// How long the newest weights and status may go unsent to remote actors before the
/// gateway sends them again.
const QUIET_REPEAT: Duration = Duration::from_millis(100);
/// The least time between two weight snapshots the gateway sends remote actors; the
/// newest goes out when it is due, the ones between are skipped.
pub const WEIGHTS_INTERVAL: Duration = Duration::from_millis(10);
/// How long a gateway dropped without [`Gateway::finish`] is waited for.
const DROP_PATIENCE: Duration = Duration::from_secs(1);
/// How long a joining host waits for the learner's answer to its request for slots.
const JOIN_ANSWER_TIMEOUT: Duration = Duration::from_secs(10);

/// Whether SIGINT or SIGTERM arrived, ever, in this process. iceoryx2's handler answers
/// "since the last call", so of a joiner's actor threads only the first to ask would
/// stop; the answer is kept here for all of them.
pub fn termination_requested() -> bool {
    static REQUESTED: AtomicBool = AtomicBool::new(false);
    if !REQUESTED.load(Ordering::Relaxed) && iceoryx2_bb_posix::signal::SignalHandler::termination_requested()
    {
        REQUESTED.store(true, Ordering::Relaxed);
    }
    REQUESTED.load(Ordering::Relaxed)
}

/// The user and password that a run's listener accepts, fresh for every run.
#[derive(Clone, PartialEq, Eq)]
pub struct Credentials {
    /// User name.
    pub user: String,
    /// Password.
    pub password: String,
}

impl std::fmt::Debug for Credentials {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // A password never reaches a log.
        f.debug_struct("Credentials").field("user", &self.user).finish_non_exhaustive()
    }
}

/// A network error saying `what` failed and why: Zenoh's errors, and rcgen's for the
/// run's certificates.
fn network_error<E: std::fmt::Display>(what: &str) -> impl Fn(E) -> TransportError + '_ {
    move |e| TransportError::Network(format!("{what}: {e}"))
}

/// A JSON string literal of `text`.
fn json_string(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 2);
    out.push('"');
    for c in text.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_control() => out.push_str(&format!("\\u{:04x}", u32::from(c))),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// Which side of the network a session is on.
#[derive(Clone, Copy)]
enum Side<'a> {
    /// The learner's host: listens, and checks joiners against the dictionary file
    /// (`user:password` lines); on a `quic/` endpoint it presents `tls`.
    Listener { dictionary: &'a std::path::Path, tls: Option<&'a ServerIdentity> },
    /// A joining host: connects, retrying until the learner is there; on a `quic/`
    /// endpoint it trusts the run's authority, `authority` (PEM).
    Joiner { authority: Option<&'a str> },
    /// A relay between joiners and the learner: a Zenoh router that connects to the
    /// learner at `upstream` as a joiner does and listens for joiners as the learner
    /// does.
    Relay {
        upstream: &'a str,
        authority: Option<&'a str>,
        dictionary: &'a std::path::Path,
        tls: Option<&'a ServerIdentity>,
    },
}

/// Whether `endpoint` is encrypted: QUIC, whose handshake is TLS 1.3. (Zenoh's `tls/`
/// link is not used: in 1.10 its reader and writer share one rustls connection without a
/// lock, eclipse-zenoh/zenoh#2557, and it crashed a learner here when a peer died;
/// QUIC's send and receive streams are apart.)
pub fn is_encrypted(endpoint: &str) -> bool {
    endpoint.starts_with("quic/")
}

/// Whether `endpoint` is an encrypted one, which then must have certificates, and
/// nothing else may.
fn check_tls(endpoint: &str, has_certificates: bool) -> Result<(), TransportError> {
    match (is_encrypted(endpoint), has_certificates) {
        (true, false) => Err(TransportError::Network(format!(
            "the QUIC endpoint {endpoint:?} needs the run's certificates"
        ))),
        (false, true) => Err(TransportError::Network(format!(
            "certificates were given for {endpoint:?}, which is not a QUIC endpoint"
        ))),
        _ => Ok(()),
    }
}

fn base64(pem: &str) -> String {
    use base64::Engine;
    json_string(&base64::engine::general_purpose::STANDARD.encode(pem))
}

/// The Zenoh config of one side of a run: explicit endpoints, no scouting, user/password
/// authentication, and on a `quic/` endpoint the run's certificates (Zenoh's QUIC link
/// reads its `tls` section), the listener's name checked.
fn session_config(
    side: Side,
    endpoint: &str,
    credentials: &Credentials,
) -> Result<zenoh::Config, TransportError> {
    let bad_config = network_error("the Zenoh config");
    let mut config = zenoh::Config::default();
    let mut set = |key: &str, value: String| config.insert_json5(key, &value).map_err(&bad_config);
    set("scouting/multicast/enabled", "false".into())?;
    set("scouting/gossip/enabled", "false".into())?;
    set("transport/auth/usrpwd/user", json_string(&credentials.user))?;
    set("transport/auth/usrpwd/password", json_string(&credentials.password))?;
    let (listen, connect) = match side {
        Side::Listener { dictionary, tls } => {
            set("mode", json_string("peer"))?;
            (Some((endpoint, dictionary, tls)), None)
        }
        Side::Joiner { authority } => {
            set("mode", json_string("client"))?;
            (None, Some((endpoint, authority)))
        }
        Side::Relay { upstream, authority, dictionary, tls } => {
            // A router forwards what its clients publish and query to the peers it is
            // connected to, and back.
            set("mode", json_string("router"))?;
            (Some((endpoint, dictionary, tls)), Some((upstream, authority)))
        }
    };
    if let Some((endpoint, dictionary, tls)) = listen {
        check_tls(endpoint, tls.is_some())?;
        set("listen/endpoints", format!("[{}]", json_string(endpoint)))?;
        set("transport/auth/usrpwd/dictionary_file", json_string(&dictionary.display().to_string()))?;
        if let Some(identity) = tls {
            set("transport/link/tls/listen_certificate_base64", base64(&identity.certificate))?;
            set("transport/link/tls/listen_private_key_base64", base64(&identity.key))?;
        }
    }
    if let Some((endpoint, authority)) = connect {
        check_tls(endpoint, authority.is_some())?;
        set("connect/endpoints", format!("[{}]", json_string(endpoint)))?;
        if let Some(authority) = authority {
            set("transport/link/tls/root_ca_certificate_base64", base64(authority))?;
            set("transport/link/tls/verify_name_on_connect", "true".into())?;
        }
    }
    Ok(config)
}

/// Opens the learner host's session, listening on `endpoint` and accepting `credentials`
/// only; `dictionary` is the file (`rw-------`, the caller's) it writes them to for Zenoh.
/// A `quic/` endpoint presents `tls`, which any other must not be given. Joiners refused
/// at authentication are counted from then on ([`refused_authentications`]).
///
/// # Errors
/// If the endpoint is malformed or cannot be listened on, its certificates are missing or
/// broken, the file cannot be written, or refusals cannot be counted (the process has
/// another global `tracing` subscriber).
pub fn listen(
    endpoint: &str,
    credentials: &Credentials,
    dictionary: &std::path::Path,
    tls: Option<&ServerIdentity>,
) -> Result<Session, TransportError> {
    let side = Side::Listener { dictionary, tls };
    open_listening(side, endpoint, credentials, dictionary, &format!("listening on {endpoint}"))
}

/// Opens a session that listens on `endpoint` (as `side` says) for `credentials`, written
/// to `dictionary`, counting the sessions it refuses.
fn open_listening(
    side: Side,
    endpoint: &str,
    credentials: &Credentials,
    dictionary: &std::path::Path,
    what: &str,
) -> Result<Session, TransportError> {
    let config = session_config(side, endpoint, credentials)?;
    refusals::start_counting().map_err(TransportError::Network)?;
    write_private(dictionary, &format!("{}:{}\n", credentials.user, credentials.password))
        .map_err(|e| TransportError::Network(format!("writing {}: {e}", dictionary.display())))?;
    zenoh::open(config).wait().map_err(network_error(what))
}

/// Opens a joining host's session to the learner's `endpoint`, trusting the run's TLS
/// `authority` (its certificate, PEM) on a `quic/` endpoint.
///
/// # Errors
/// If the endpoint is malformed, its authority missing or broken, or the session cannot
/// be opened.
pub fn connect(
    endpoint: &str,
    credentials: &Credentials,
    authority: Option<&str>,
) -> Result<Session, TransportError> {
    let config = session_config(Side::Joiner { authority }, endpoint, credentials)?;
    zenoh::open(config).wait().map_err(network_error(&format!("connecting to {endpoint}")))
}

/// Opens a relay's session: a Zenoh router connected to the learner at `upstream`
/// (trusting `authority` on a `quic/` endpoint) and listening on `endpoint` for joiners
/// (presenting `tls` on a `quic/` one), accepting `credentials` only, as the learner
/// does; `dictionary` is the file it writes them to. Joiners connect to it as to the
/// learner: each weight snapshot then crosses the learner's link once per relay, not once
/// per joining host.
///
/// # Errors
/// As [`listen`] and [`connect`] fail.
pub fn relay(
    upstream: &str,
    authority: Option<&str>,
    endpoint: &str,
    credentials: &Credentials,
    dictionary: &std::path::Path,
    tls: Option<&ServerIdentity>,
) -> Result<Session, TransportError> {
    let side = Side::Relay { upstream, authority, dictionary, tls };
    open_listening(side, endpoint, credentials, dictionary, &format!("relaying {upstream} on {endpoint}"))
}

/// Writes `text` to a new file only its user may read (`rw-------`).
fn write_private(path: &std::path::Path, text: &str) -> std::io::Result<()> {
    use std::io::Write;
    use std::os::unix::fs::OpenOptionsExt;
    let mut file =
        std::fs::OpenOptions::new().write(true).create(true).truncate(true).mode(0o600).open(path)?;
    file.write_all(text.as_bytes())
}

/// Asks the learner of `run` for `request.actors` slots and waits for its answer.
///
/// # Errors
/// If no learner answers in time, or it refuses (the reason is in the error), or the
/// answer is not a handshake of this build.
pub fn request_slots(
    session: &Session,
    run: &RunId,
    request: &JoinRequest,
) -> Result<(Vec<SlotGrant>, String), TransportError> {
    let replies = session
        .get(run.join_service())
        .payload(protocol::join::encode(request))
        .timeout(JOIN_ANSWER_TIMEOUT)
        .wait()
        .map_err(network_error("asking the learner for slots"))?;
    let reply = replies.recv().map_err(|_| {
        TransportError::Network(format!("no learner of run {run} answered the request for slots"))
    })?;
    let sample = reply.into_result().map_err(|e| {
        TransportError::Network(format!(
            "the learner's answer was an error: {}",
            String::from_utf8_lossy(&e.payload().to_bytes())
        ))
    })?;
    match protocol::join::decode::<JoinReply>(&sample.payload().to_bytes()) {
        Ok(JoinReply::Granted { slots, config }) => Ok((slots, config)),
        Ok(JoinReply::Refused(why)) => Err(TransportError::Network(format!("the learner refused: {why}"))),
        Err(e) => Err(TransportError::Network(format!("the learner's answer is not a handshake: {e}"))),
    }
}

/// What arrived on a link and is not yet received: a queue per channel, newest-only for
/// weights and status.
#[derive(Default)]
struct Inbox {
    queues: Mutex<HashMap<Channel, VecDeque<Vec<u8>>>>,
    arrived: Condvar,
}

impl Inbox {
    fn put(&self, channel: Channel, bytes: Vec<u8>) {
        let mut queues = lock(&self.queues);
        let queue = queues.entry(channel).or_default();
        if matches!(channel, Channel::Weights | Channel::Status) {
            queue.clear();
        }
        queue.push_back(bytes);
        self.arrived.notify_all();
    }

    fn take(&self, order: &[Channel]) -> Option<Vec<u8>> {
        let mut queues = lock(&self.queues);
        order.iter().find_map(|channel| queues.get_mut(channel)?.pop_front())
    }

    fn wait(&self, timeout: Duration) {
        let queues = lock(&self.queues);
        if queues.values().all(VecDeque::is_empty) {
            drop(self.arrived.wait_timeout(queues, timeout));
        }
    }
}

/// One end of a run over Zenoh: an actor on a joining host ([`ZenohLink::actor`]), or
/// the gateway's network side on the learner's host ([`ZenohLink::host`]).
pub struct ZenohLink {
    role: Role,
    hears: &'static [Channel],
    publishers: HashMap<Channel, Publisher<'static>>,
    _subscribers: Vec<Subscriber<()>>,
    inbox: Arc<Inbox>,
    encoded: Vec<u8>,
    rejected: Rejected,
}

impl ZenohLink {
    /// Actor `slot`'s link to `run` over `session`.
    ///
    /// # Errors
    /// If Zenoh refuses a publisher or subscriber.
    pub fn actor(session: &Session, run: &RunId, slot: u32) -> Result<Self, TransportError> {
        let role = Role::Actor(slot);
        Self::declare(session, run, role, role.sends(), role.hears())
    }

    /// A link of `run` over `session` that only hears the learner's status: what a relay
    /// watches to know when the run is over.
    ///
    /// # Errors
    /// If Zenoh refuses the subscriber.
    pub fn watcher(session: &Session, run: &RunId) -> Result<Self, TransportError> {
        Self::declare(session, run, Role::Supervisor, &[], Role::Supervisor.hears())
    }

    /// The learner host's side of `run` over `session`: it sends what the gateway hears on
    /// shared memory and hears what the gateway sends there.
    ///
    /// # Errors
    /// If Zenoh refuses a publisher or subscriber.
    pub fn host(session: &Session, run: &RunId) -> Result<Self, TransportError> {
        Self::declare(session, run, Role::Gateway, Role::Gateway.hears(), Role::Gateway.sends())
    }

    fn declare(
        session: &Session,
        run: &RunId,
        role: Role,
        sends: &'static [Channel],
        hears: &'static [Channel],
    ) -> Result<Self, TransportError> {
        let mut publishers = HashMap::new();
        for &channel in sends {
            let congestion = match channel {
                // The learner's host never waits for a slow link.
                Channel::Weights | Channel::Status | Channel::Control => CongestionControl::Drop,
                Channel::ToLearner | Channel::WakeLearner | Channel::WakeActors => CongestionControl::Block,
            };
            let publisher = session
                .declare_publisher(run.service(channel))
                .congestion_control(congestion)
                .wait()
                .map_err(network_error("declaring a publisher"))?;
            publishers.insert(channel, publisher);
        }
        let inbox = Arc::new(Inbox::default());
        let subscribers = hears
            .iter()
            .map(|&channel| {
                let inbox = Arc::clone(&inbox);
                session
                    .declare_subscriber(run.service(channel))
                    .callback(move |sample| inbox.put(channel, sample.payload().to_bytes().into_owned()))
                    .wait()
                    .map_err(network_error("declaring a subscriber"))
            })
            .collect::<Result<_, _>>()?;
        Ok(Self {
            role,
            hears,
            publishers,
            _subscribers: subscribers,
            inbox,
            encoded: Vec::new(),
            rejected: Rejected::default(),
        })
    }

    /// Sends bytes as they are, valid or not: the path of [`Link::send`], of the gateway
    /// (which repeats checked messages without encoding them again), and of tests.
    ///
    /// # Errors
    /// If this end does not send on `channel`, or Zenoh failed.
    pub fn send_raw(&mut self, channel: Channel, bytes: &[u8]) -> Result<(), TransportError> {
        let publisher =
            self.publishers.get(&channel).ok_or(TransportError::NotSender { role: self.role, channel })?;
        publisher.put(bytes.to_vec()).wait().map_err(network_error("sending"))
    }

    /// The next bytes that arrived, most urgent channel first, undecoded.
    fn receive_raw(&mut self) -> Option<Vec<u8>> {
        self.inbox.take(self.hears)
    }
}

impl SendsBytes for ZenohLink {
    fn buffer(&mut self) -> &mut Vec<u8> {
        &mut self.encoded
    }

    fn send_bytes(&mut self, channel: Channel, bytes: &[u8]) -> Result<(), TransportError> {
        self.send_raw(channel, bytes)
    }
}

impl Link for ZenohLink {
    fn send(&mut self, message: &Message) -> Result<(), TransportError> {
        crate::send_encoded(self, message)
    }

    fn receive(&mut self) -> Result<Option<Message>, TransportError> {
        while let Some(bytes) = self.receive_raw() {
            match Message::decode(&bytes) {
                Ok(message) => return Ok(Some(message)),
                Err(error) => self.rejected.count(error),
            }
        }
        Ok(None)
    }

    fn wait(&mut self, timeout: Duration) -> Result<(), TransportError> {
        self.inbox.wait(timeout);
        Ok(())
    }

    fn termination_requested(&self) -> bool {
        termination_requested()
    }

    fn rejected(&self) -> &Rejected {
        &self.rejected
    }
}

/// A remote slot's holder.
#[derive(Clone, Debug)]
struct Holder {
    incarnation: u32,
    last_heard: Instant,
}

/// The remote slots of a run and who holds each.
struct Slots {
    /// Slot numbers given to remote actors.
    range: std::ops::Range<u32>,
    holders: HashMap<u32, Holder>,
    /// Per slot: incarnations given out so far.
    given: HashMap<u32, u32>,
    /// Per slot: the host it was given to last.
    last_host: HashMap<u32, String>,
}

impl Slots {
    /// Frees the slots whose holders were silent past [`SLOT_TIMEOUT`], then gives up to
    /// `request.actors` free ones to the requesting host.
    fn grant(&mut self, request: &JoinRequest) -> Vec<SlotGrant> {
        self.holders.retain(|_, holder| holder.last_heard.elapsed() < SLOT_TIMEOUT);
        let free: Vec<u32> = self.range.clone().filter(|slot| !self.holders.contains_key(slot)).collect();
        free.into_iter()
            .take(request.actors as usize)
            .map(|slot| {
                let given = self.given.entry(slot).or_default();
                let grant = SlotGrant { slot, incarnation: *given };
                *given += 1;
                let holder = Holder { incarnation: grant.incarnation, last_heard: Instant::now() };
                self.holders.insert(slot, holder);
                self.last_host.insert(slot, request.host.clone());
                grant
            })
            .collect()
    }

    /// Whether a message of `slot` in `incarnation` may pass, noting that it was heard.
    fn admit(&mut self, slot: u32, incarnation: Option<u32>) -> Result<(), &'static str> {
        let holder = self.holders.get_mut(&slot).ok_or("slot-not-granted")?;
        if incarnation.is_some_and(|incarnation| incarnation != holder.incarnation) {
            return Err("stale-incarnation");
        }
        holder.last_heard = Instant::now();
        Ok(())
    }
}

/// What a gateway did, for the run's summary.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct GatewayReport {
    /// Messages from remote actors repeated to the learner.
    pub forwarded: u64,
    /// Messages from the network refused, by reason (decoding's reasons, and
    /// `slot-not-granted`, `stale-incarnation`, `not-for-the-learner`).
    pub refused: Rejected,
    /// Requests for slots refused.
    pub refused_joins: u64,
}

/// The learner host's bridge between the run's shared memory and remote actors.
pub struct Gateway {
    slots: Arc<Mutex<Slots>>,
    report: Arc<Mutex<GatewayReport>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<Result<(), TransportError>>>,
    _queryable: Queryable<()>,
}

/// Locks `mutex`, whose data stays consistent even if a holder panicked (every update
/// under these locks is a single assignment or count).
fn lock<T>(mutex: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    mutex.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl Gateway {
    /// Starts the gateway of the run named `network_run` on the network and `local_run`
    /// in this host's shared memory, on `session`, giving remote actors the slots of
    /// `remote_slots` and each joiner `config` (the run's `config.toml`); `local_actors`
    /// sizes the shared-memory services as every process of the run does.
    ///
    /// # Errors
    /// If the shared memory or the network refuses a port.
    pub fn start(
        session: &Session,
        network_run: &RunId,
        local_run: &RunId,
        local_actors: usize,
        remote_slots: std::ops::Range<u32>,
        config: String,
    ) -> Result<Self, TransportError> {
        let slots = Arc::new(Mutex::new(Slots {
            range: remote_slots,
            holders: HashMap::new(),
            given: HashMap::new(),
            last_host: HashMap::new(),
        }));
        let report = Arc::new(Mutex::new(GatewayReport::default()));
        let queryable = {
            let (slots, report) = (Arc::clone(&slots), Arc::clone(&report));
            session
                .declare_queryable(network_run.join_service())
                .callback(move |query| {
                    let request =
                        query.payload().map(|payload| payload.to_bytes().into_owned()).unwrap_or_default();
                    let reply = match protocol::join::decode::<JoinRequest>(&request) {
                        Err(e) => {
                            JoinReply::Refused(format!("the request is not a handshake of this build: {e}"))
                        }
                        Ok(request) if request.actors == 0 => {
                            JoinReply::Refused("a request for no slots".into())
                        }
                        Ok(request) => {
                            let grants = lock(&slots).grant(&request);
                            if grants.is_empty() {
                                JoinReply::Refused("every remote actor slot of the run is taken".into())
                            } else {
                                JoinReply::Granted { slots: grants, config: config.clone() }
                            }
                        }
                    };
                    if matches!(reply, JoinReply::Refused(_)) {
                        lock(&report).refused_joins += 1;
                    }
                    // A joiner that gave up waiting gets no answer; nothing to do then.
                    drop(query.reply(query.key_expr().clone(), protocol::join::encode(&reply)).wait());
                })
                .wait()
                .map_err(network_error("declaring the join service"))?
        };
        let network = ZenohLink::host(session, network_run)?;
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let (local_run, stop, slots, report) =
                (local_run.clone(), Arc::clone(&stop), Arc::clone(&slots), Arc::clone(&report));
            std::thread::Builder::new()
                .name("gateway".into())
                .spawn(move || {
                    // iceoryx2's ports stay in the thread that made them.
                    let shared = ShmLink::join(&local_run, Role::Gateway, local_actors)?;
                    bridge(shared, network, &slots, &report, &stop)
                })
                .map_err(|e| TransportError::Network(format!("starting the gateway thread: {e}")))?
        };
        Ok(Self { slots, report, stop, thread: Some(thread), _queryable: queryable })
    }

    /// What the gateway did so far.
    pub fn report(&self) -> GatewayReport {
        lock(&self.report).clone()
    }

    /// Per remote slot given out: the host it was given to last, by slot.
    pub fn hosts(&self) -> Vec<(u32, String)> {
        let slots = lock(&self.slots);
        let mut hosts: Vec<_> = slots.last_host.iter().map(|(slot, host)| (*slot, host.clone())).collect();
        hosts.sort();
        hosts
    }

    /// Stops the gateway and returns what it did. Until it has stopped, `drain` is called
    /// again and again: it must take what the learner's link holds, for the gateway may
    /// be waiting to hand the learner a batch (shared memory's stream to the learner
    /// never drops one), which once the learner stopped taking them ends in an error or,
    /// as a learner with 32 remote actors at replay ratio 0 did, never.
    ///
    /// # Errors
    /// What stopped the gateway early, if something did.
    pub fn finish(mut self, mut drain: impl FnMut()) -> Result<GatewayReport, TransportError> {
        self.stop.store(true, Ordering::Relaxed);
        let thread = self.thread.take().expect("finish is called once");
        while !thread.is_finished() {
            drain();
            std::thread::sleep(GATEWAY_POLL);
        }
        thread
            .join()
            .unwrap_or_else(|_| Err(TransportError::Network("the gateway thread panicked".into())))?;
        Ok(self.report())
    }
}

impl Drop for Gateway {
    /// Stops the thread without draining the learner (a gateway dropped without
    /// [`Gateway::finish`], on an error path): it is joined if it stops within
    /// [`DROP_PATIENCE`], else left to end with the process, for it may be waiting to
    /// hand the learner a batch nobody takes.
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let deadline = Instant::now() + DROP_PATIENCE;
            while !thread.is_finished() && Instant::now() < deadline {
                std::thread::sleep(GATEWAY_POLL);
            }
            if thread.is_finished() {
                drop(thread.join());
            }
        }
    }
}

/// The gateway's loop: checked messages of remote actors to shared memory, weights,
/// status and control from shared memory to the network, until `stop`.
fn bridge(
    mut shared: ShmLink,
    mut network: ZenohLink,
    slots: &Mutex<Slots>,
    report: &Mutex<GatewayReport>,
    stop: &AtomicBool,
) -> Result<(), TransportError> {
    let mut newest = HashMap::new();
    while !stop.load(Ordering::Relaxed) {
        while let Some(bytes) = network.receive_raw() {
            let checked = match Message::decode(&bytes) {
                Ok(Message::Transitions(batch)) => Ok((Some(batch.incarnation), batch.actor)),
                Ok(Message::Stats(stats)) => Ok((None, stats.actor)),
                Ok(_) => Err(Err("not-for-the-learner")),
                Err(error) => Err(Ok(error)),
            };
            let admitted =
                checked.and_then(|(incarnation, slot)| lock(slots).admit(slot, incarnation).map_err(Err));
            if admitted.is_ok() {
                shared.send_raw(Channel::ToLearner, &bytes)?;
            }
            let mut report = lock(report);
            match admitted {
                Ok(()) => report.forwarded += 1,
                Err(Ok(error)) => report.refused.count(error),
                Err(Err(reason)) => report.refused.count_reason(reason),
            }
        }
        repeat_to_network(&mut shared, &mut network, &mut newest)?;
        network.wait(GATEWAY_POLL)?;
    }
    // What the learner sent last, its final status above all, still goes out.
    repeat_to_network(&mut shared, &mut network, &mut newest)?;
    Ok(())
}

/// The newest message of a newest-only channel (weights, status) for remote actors.
struct Newest {
    bytes: Vec<u8>,
    /// Not sent yet.
    fresh: bool,
    sent: Option<Instant>,
}

/// Whether the newest message of `channel` goes out now: a `fresh` one (not sent yet)
/// when its least interval since the last send (`since`) has passed, any when quiet.
fn due(channel: Channel, fresh: bool, since: Duration) -> bool {
    let least = if channel == Channel::Weights { WEIGHTS_INTERVAL } else { Duration::ZERO };
    (fresh && since >= least) || since >= QUIET_REPEAT
}

/// Repeats control messages waiting on shared memory to remote actors at once, and the
/// newest weights and status when due: status at once, weights at most every
/// [`WEIGHTS_INTERVAL`] (a snapshot per update would be a network's worth of bytes: 75 KB
/// for the temperature network, thousands of times a second), and either again when it
/// has been quiet for [`QUIET_REPEAT`]: Zenoh keeps no history, so an actor that
/// subscribed after the learner's last snapshot (a learner waiting for its first
/// transitions publishes none) gets it that way, and a status dropped on a congested link
/// is made good.
fn repeat_to_network(
    shared: &mut ShmLink,
    network: &mut ZenohLink,
    newest: &mut HashMap<Channel, Newest>,
) -> Result<(), TransportError> {
    let mut encoded = Vec::new();
    while let Some(message) = shared.receive()? {
        let channel = message.kind().channel();
        message.encode(&mut encoded);
        if matches!(channel, Channel::Weights | Channel::Status) {
            let sent = newest.get(&channel).and_then(|n| n.sent);
            newest.insert(channel, Newest { bytes: std::mem::take(&mut encoded), fresh: true, sent });
        } else {
            network.send_raw(channel, &encoded)?;
        }
    }
    for (channel, newest) in newest.iter_mut() {
        let since = newest.sent.map_or(Duration::MAX, |sent| sent.elapsed());
        if due(*channel, newest.fresh, since) {
            network.send_raw(*channel, &newest.bytes)?;
            newest.sent = Some(Instant::now());
            newest.fresh = false;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use protocol::{LearnerStatus, TransitionBatch};

    use super::*;

    #[test]
    fn json_strings_are_escaped() {
        assert_eq!(json_string(r#"a"b\c"#), r#""a\"b\\c""#);
        assert_eq!(json_string("x\ny"), r#""x\u000ay""#);
    }

    #[test]
    fn slots_are_given_once_and_freed_when_silent() {
        let mut slots =
            Slots { range: 2..4, holders: HashMap::new(), given: HashMap::new(), last_host: HashMap::new() };
        let request = |actors| JoinRequest { host: "b".into(), actors };
        let first = slots.grant(&request(3));
        assert_eq!(first, [SlotGrant { slot: 2, incarnation: 0 }, SlotGrant { slot: 3, incarnation: 0 }]);
        assert_eq!(slots.grant(&request(1)), []);
        assert_eq!(slots.admit(2, Some(0)), Ok(()));
        assert_eq!(slots.admit(2, Some(1)), Err("stale-incarnation"));
        assert_eq!(slots.admit(5, None), Err("slot-not-granted"));
        slots.holders.get_mut(&3).unwrap().last_heard -= SLOT_TIMEOUT;
        assert_eq!(slots.grant(&request(2)), [SlotGrant { slot: 3, incarnation: 1 }]);
    }

    #[test]
    fn weights_go_out_at_most_every_interval_and_everything_again_when_quiet() {
        let ms = Duration::from_millis;
        assert!(due(Channel::Status, true, Duration::ZERO));
        assert!(!due(Channel::Weights, true, WEIGHTS_INTERVAL - ms(1)));
        assert!(due(Channel::Weights, true, WEIGHTS_INTERVAL));
        assert!(due(Channel::Weights, true, Duration::MAX));
        for channel in [Channel::Weights, Channel::Status] {
            assert!(!due(channel, false, QUIET_REPEAT - ms(1)));
            assert!(due(channel, false, QUIET_REPEAT));
        }
    }

    /// A learner that stopped taking batches while remote actors still send (the end of
    /// a run at replay ratio 0) must not leave the gateway waiting to hand over one more:
    /// `finish` drains the learner's link until the gateway stops (without the drain this
    /// test fails: the gateway gives up on the full queue with `NoReceiver`).
    #[test]
    fn a_gateway_stops_while_remote_actors_still_send() {
        let dir = tempfile::tempdir().unwrap();
        let endpoint = free_endpoint();
        let (network_run, local_run) = (unique_run("busy-net"), unique_run("busy-shm"));
        {
            let session = listen(&endpoint, &credentials("pw"), &dir.path().join("users"), None).unwrap();
            let mut learner = ShmLink::join(&local_run, Role::Learner, 0).unwrap();
            let gateway = Gateway::start(&session, &network_run, &local_run, 0, 0..1, String::new()).unwrap();
            let joiner = connect(&endpoint, &credentials("pw"), None).unwrap();
            let request = JoinRequest { host: "other".into(), actors: 1 };
            request_slots(&joiner, &network_run, &request).unwrap();
            let mut actor = ZenohLink::actor(&joiner, &network_run, 0).unwrap();
            std::thread::sleep(Duration::from_millis(200));
            let sent = crate::shm::TO_LEARNER_BUFFER as u64 + 64;
            let mut batch = TransitionBatch::new(0, 1);
            for _ in 0..sent {
                actor.send(&Message::Transitions(batch.clone())).unwrap();
                batch.sequence += 1;
            }
            // The learner takes nothing: the gateway fills its queue and waits.
            let deadline = Instant::now() + Duration::from_secs(10);
            while gateway.report().forwarded < crate::shm::TO_LEARNER_BUFFER as u64 {
                assert!(Instant::now() < deadline, "{:?}", gateway.report());
                std::thread::sleep(Duration::from_millis(10));
            }
            let report = gateway.finish(|| while let Ok(Some(_)) = learner.receive() {}).unwrap();
            assert!(report.forwarded >= crate::shm::TO_LEARNER_BUFFER as u64, "{report:?}");
        }
        crate::shm::remove_run_files(&local_run).unwrap();
    }

    /// A loopback endpoint on a port that was free a moment ago.
    fn free_endpoint() -> String {
        let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
        format!("tcp/127.0.0.1:{port}")
    }

    fn credentials(password: &str) -> Credentials {
        Credentials { user: "actors".into(), password: password.into() }
    }

    fn unique_run(test: &str) -> RunId {
        RunId::new(&format!("test-{}-{test}", std::process::id())).unwrap()
    }

    #[test]
    fn a_joiner_with_the_wrong_password_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let endpoint = free_endpoint();
        let _learner = listen(&endpoint, &credentials("right"), &dir.path().join("users"), None).unwrap();
        let users = std::fs::read_to_string(dir.path().join("users")).unwrap();
        assert_eq!(users, "actors:right\n");
        let before = refused_authentications().get("wrong-password").copied().unwrap_or(0);
        assert!(connect(&endpoint, &credentials("wrong"), None).is_err());
        assert!(connect(&endpoint, &credentials("right"), None).is_ok());
        // Other tests of this process may be refused meanwhile: at least this one counts.
        assert!(refused_authentications().get("wrong-password").copied().unwrap_or(0) > before);
    }

    #[test]
    fn a_quic_joiner_trusts_only_its_run_and_the_name_it_connects_to() {
        let dir = tempfile::tempdir().unwrap();
        let endpoint = free_endpoint().replace("tcp/", "quic/");
        let authority = Authority::generate().unwrap();
        let identity = authority.server_identity("127.0.0.1").unwrap();
        let users = dir.path().join("users");
        let _learner = listen(&endpoint, &credentials("pw"), &users, Some(&identity)).unwrap();
        let trusted = authority.certificate_pem().unwrap();
        assert!(connect(&endpoint, &credentials("pw"), Some(&trusted)).is_ok());
        assert!(connect(&endpoint, &credentials("wrong"), Some(&trusted)).is_err());
        let other_run = Authority::generate().unwrap().certificate_pem().unwrap();
        assert!(connect(&endpoint, &credentials("pw"), Some(&other_run)).is_err());

        // A certificate of the run for another name is refused too.
        let misnamed = free_endpoint().replace("tcp/", "quic/");
        let elsewhere = authority.server_identity("10.9.8.7").unwrap();
        let _other =
            listen(&misnamed, &credentials("pw"), &dir.path().join("users-2"), Some(&elsewhere)).unwrap();
        assert!(connect(&misnamed, &credentials("pw"), Some(&trusted)).is_err());

        for (endpoint, certificates) in [(endpoint.as_str(), false), ("tcp/127.0.0.1:1", true)] {
            let error = connect(endpoint, &credentials("pw"), certificates.then_some(trusted.as_str()))
                .unwrap_err()
                .to_string();
            assert!(error.contains("certificates"), "{error}");
        }
    }

    #[test]
    fn remote_actors_join_through_the_gateway() {
        let dir = tempfile::tempdir().unwrap();
        let endpoint = free_endpoint();
        let (network_run, local_run) = (unique_run("net"), unique_run("shm"));
        {
            let session = listen(&endpoint, &credentials("pw"), &dir.path().join("users"), None).unwrap();
            let mut learner = ShmLink::join(&local_run, Role::Learner, 1).unwrap();
            let gateway =
                Gateway::start(&session, &network_run, &local_run, 1, 1..3, "seed = 4".into()).unwrap();

            let joiner = connect(&endpoint, &credentials("pw"), None).unwrap();
            let request = JoinRequest { host: "other".into(), actors: 1 };
            let (grants, config) = request_slots(&joiner, &network_run, &request).unwrap();
            assert_eq!(
                (grants.as_slice(), config.as_str()),
                ([SlotGrant { slot: 1, incarnation: 0 }].as_slice(), "seed = 4")
            );
            let mut actor = ZenohLink::actor(&joiner, &network_run, 1).unwrap();

            // The learner's status reaches the remote actor through the gateway.
            let status = LearnerStatus { updates: 9, ..LearnerStatus::default() };
            let deadline = Instant::now() + Duration::from_secs(5);
            let heard = loop {
                learner.send(&Message::Status(status.clone())).unwrap();
                if let Some(message) = actor.receive().unwrap() {
                    break Some(message);
                }
                if Instant::now() > deadline {
                    break None;
                }
                actor.wait(Duration::from_millis(50)).unwrap();
            };
            assert_eq!(heard, Some(Message::Status(status)));

            // Its batches reach the learner; garbage and slots nobody was given do not.
            actor.send_raw(Channel::ToLearner, b"garbage").unwrap();
            actor.send(&Message::Transitions(TransitionBatch::new(2, 1))).unwrap();
            let mut batch = TransitionBatch::new(1, 1);
            batch.push(&[0.5], 1, -1.0, &[0.25], false, 1);
            actor.send(&Message::Transitions(batch.clone())).unwrap();
            let deadline = Instant::now() + Duration::from_secs(5);
            let received = loop {
                if let Some(message) = learner.receive().unwrap() {
                    break Some(message);
                }
                assert!(Instant::now() < deadline, "no batch reached the learner");
                learner.wait(Duration::from_millis(50)).unwrap();
            };
            assert_eq!(received, Some(Message::Transitions(batch)));
            assert_eq!(gateway.hosts(), [(1, "other".to_owned())]);
            let report = gateway.finish(|| while let Ok(Some(_)) = learner.receive() {}).unwrap();
            assert_eq!(report.forwarded, 1);
            assert_eq!(report.refused.by_reason.get("too-short"), Some(&1), "{report:?}");
            assert_eq!(report.refused.by_reason.get("slot-not-granted"), Some(&1), "{report:?}");
        }
        crate::shm::remove_run_files(&local_run).unwrap();
    }
}
