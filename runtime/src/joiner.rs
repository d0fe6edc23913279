//! Actors on other hosts, the joining side: `launcher join TICKET --actors N` asks the
//! learner for slots and runs that many actors over the network until the run ends.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use envs::EnvSpec;
use protocol::RunId;
use protocol::join::{JoinRequest, SlotGrant};
use transport::network::{self, Session, ZenohLink};

use crate::config::TrainConfig;
use crate::observer::Observer;
use crate::processes::{self, Halt, Silence};
use crate::remote::{Ticket, host_name};

/// How long a remote actor goes without a heartbeat, or without credit for transitions
/// it sent, before it takes the learner for lost and joins again: the gateway's slot
/// timeout, after which its old slot may be someone else's.
const LEARNER_SILENCE: Duration = transport::network::SLOT_TIMEOUT;
/// How often a joiner started before its learner tries the endpoint again.
const LISTENER_RETRY: Duration = Duration::from_millis(500);

/// How long a QUIC probe waits for the "port unreachable" of a host where nothing
/// listens.
const UDP_PROBE_WAIT: Duration = Duration::from_millis(200);

/// Whether something listens at `socket` now. Over TCP: it accepts a connection. Over
/// QUIC (UDP) nothing can be asked without a handshake, and Zenoh's QUIC connect to a
/// port where nothing listens fails only after its 10-s handshake timeout, so a datagram
/// of one byte (which QUIC drops as no packet) goes there and the answer looked for is
/// the "port unreachable" of a host where nothing listens; silence counts as listening
/// (a firewall that drops UDP silently makes a joiner started too early take the
/// learner for there, and fail as refused).
fn listens(socket: std::net::SocketAddr, udp: bool) -> bool {
    if !udp {
        return std::net::TcpStream::connect_timeout(&socket, Duration::from_secs(2)).is_ok();
    }
    let local: std::net::SocketAddr =
        if socket.is_ipv4() { ([0, 0, 0, 0], 0).into() } else { (std::net::Ipv6Addr::UNSPECIFIED, 0).into() };
    let probe = || -> std::io::Result<()> {
        let udp = std::net::UdpSocket::bind(local)?;
        udp.connect(socket)?;
        udp.set_read_timeout(Some(UDP_PROBE_WAIT))?;
        udp.send(&[0])?;
        udp.recv(&mut [0u8; 1]).map(drop)
    };
    !matches!(probe(), Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused)
}

/// Waits until something listens at `endpoint` ([`listens`]: a learner not started yet,
/// or being resumed, refuses connections), so that a refusal afterwards is the learner's
/// own; false if a signal came first. With a `deadline`, gives up there.
///
/// # Errors
/// If the endpoint's address cannot be read or resolved, or nothing listened by the
/// deadline.
pub(crate) fn wait_for_listener(
    endpoint: &str,
    note: &mut dyn FnMut(&str),
    deadline: Option<Instant>,
) -> anyhow::Result<bool> {
    use std::net::ToSocketAddrs;
    let address = network::endpoint_address(endpoint);
    let resolve = || {
        address
            .to_socket_addrs()
            .with_context(|| format!("the ticket's endpoint {endpoint} is not HOST:PORT that resolves"))
    };
    let udp = network::is_encrypted(endpoint);
    let mut noted = false;
    loop {
        if resolve()?.any(|socket| listens(socket, udp)) {
            return Ok(true);
        }
        if !noted {
            note(&format!("waiting for the learner at {endpoint}"));
            noted = true;
        }
        if network::termination_requested() {
            return Ok(false);
        }
        gave_up(endpoint, deadline)?;
        std::thread::sleep(LISTENER_RETRY);
    }
}

/// An error once `deadline` has passed: the learner at `endpoint` is not there.
fn gave_up(endpoint: &str, deadline: Option<Instant>) -> anyhow::Result<()> {
    if deadline.is_some_and(|deadline| Instant::now() >= deadline) {
        bail!(
            "no learner at {endpoint} let this host in within --patience (its run may have finished); \
             the actors here stop"
        );
    }
    Ok(())
}

/// What `launcher join` is asked to do.
#[derive(Clone, Debug)]
pub struct JoinOrders {
    /// The ticket the learner's host wrote.
    pub ticket: PathBuf,
    /// Actors to run here.
    pub actors: u32,
    /// Env copies per actor, if not the run's.
    pub envs_per_actor: Option<usize>,
    /// How long to wait for the learner, at the start and whenever it is lost, before
    /// giving up; `None`: for as long as it takes (a learner may be resumed any time).
    pub patience: Option<Duration>,
}

/// How one remote actor ended.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RemoteActorEnd {
    /// Its slot in the run.
    pub slot: SlotGrant,
    /// Why it ended: the run finished, or a signal.
    pub reason: String,
}

/// Joins the run of `orders.ticket` with `orders.actors` actors, which run until the run
/// ends (or SIGINT/SIGTERM).
///
/// # Errors
/// A refused join (wrong credentials, no free slot, another build), a config that does
/// not fit, or a failing actor.
pub fn join(
    orders: &JoinOrders,
    observer: &mut (dyn Observer + Send),
) -> anyhow::Result<Vec<RemoteActorEnd>> {
    let ticket = Ticket::read(&orders.ticket)?;
    let run = ticket.run_id()?;
    // The first call installs the handler.
    network::termination_requested();
    let deadline = orders.patience.map(|patience| Instant::now() + patience);
    if !wait_for_listener(&ticket.endpoint, &mut |line| observer.note(line), deadline)? {
        return Ok(Vec::new());
    }
    let session = ticket.connect().map_err(|e| {
        anyhow::anyhow!(
            "the learner at {} did not let this host in: wrong credentials or TLS authority in the ticket, or a learner of \
             another build ({e})",
            ticket.endpoint
        )
    })?;
    let request = JoinRequest { host: host_name(), actors: orders.actors };
    let (grants, config_text) = network::request_slots(&session, &run, &request)?;
    let mut config: TrainConfig =
        toml::from_str(&config_text).context("the learner's config does not fit this build")?;
    if let Some(envs) = orders.envs_per_actor {
        config.envs_per_actor = envs;
    }
    let spec = config.validate().map_err(|e| anyhow::anyhow!("the learner's config: {e}"))?;
    observer.note(&format!(
        "joined: slots {} of {} ({} on {})",
        grants.iter().map(|g| g.slot.to_string()).collect::<Vec<_>>().join(", "),
        config.slots(),
        config.env,
        ticket.endpoint
    ));
    let observer = std::sync::Mutex::new(observer);
    let ends = std::thread::scope(|scope| {
        let threads: Vec<_> = grants
            .iter()
            .map(|&grant| {
                let (ticket, spec, config, observer) = (&ticket, &spec, &config, &observer);
                let session = session.clone();
                let patience = orders.patience;
                scope.spawn(move || remote_actor(ticket, session, grant, spec, config, patience, observer))
            })
            .collect();
        threads
            .into_iter()
            .map(|thread| thread.join().unwrap_or_else(|_| bail!("an actor thread panicked")))
            .collect::<anyhow::Result<Vec<_>>>()
    })?;
    Ok(ends)
}

/// One remote actor: runs in the slot it was given until the run ends or a signal; when
/// it loses the learner ([`LEARNER_SILENCE`] without a heartbeat, or without credit for
/// what it sent), it connects again, asks for a slot, and goes on as a new incarnation.
///
/// # Errors
/// The link, or a learner that refuses it.
fn remote_actor(
    ticket: &Ticket,
    mut session: Session,
    mut grant: SlotGrant,
    spec: &EnvSpec,
    config: &TrainConfig,
    patience: Option<Duration>,
    observer: &std::sync::Mutex<&mut (dyn Observer + Send)>,
) -> anyhow::Result<RemoteActorEnd> {
    let note = |line: String| observer.lock().unwrap_or_else(std::sync::PoisonError::into_inner).note(&line);
    let run = ticket.run_id()?;
    loop {
        let mut link = ZenohLink::actor(&session, &run, grant.slot)?;
        let mut halt = |link: &ZenohLink, silence: Silence| {
            if transport::Link::termination_requested(link) {
                Some(Halt::Signal)
            } else if silence.heartbeat > LEARNER_SILENCE || silence.credit > LEARNER_SILENCE {
                Some(Halt::LearnerLost)
            } else {
                None
            }
        };
        let halt = processes::drive_actor(&mut link, spec, config, grant.slot, grant.incarnation, &mut halt)?;
        if halt != Halt::LearnerLost {
            return Ok(RemoteActorEnd { slot: grant, reason: halt.to_string() });
        }
        note(format!(
            "actor of slot {} (incarnation {}): {halt} for {} s; joining again",
            grant.slot,
            grant.incarnation,
            LEARNER_SILENCE.as_secs()
        ));
        drop(link);
        // A new session: the old one's connection may be the one that was cut.
        drop(session);
        let deadline = patience.map(|patience| Instant::now() + patience);
        let Some((new_session, new_grant)) = rejoin(ticket, &run, deadline)? else {
            return Ok(RemoteActorEnd { slot: grant, reason: Halt::Signal.to_string() });
        };
        (session, grant) = (new_session, new_grant);
        note(format!("actor joined again: slot {} (incarnation {})", grant.slot, grant.incarnation));
    }
}

/// Connects to the ticket's learner and asks for one slot until it gives one (its old
/// holders' slots are free after their timeout); `None` on a signal.
///
/// # Errors
/// No slot by the `deadline`.
fn rejoin(
    ticket: &Ticket,
    run: &RunId,
    deadline: Option<Instant>,
) -> anyhow::Result<Option<(Session, SlotGrant)>> {
    let request = JoinRequest { host: host_name(), actors: 1 };
    loop {
        if !wait_for_listener(&ticket.endpoint, &mut |_| {}, deadline)? {
            return Ok(None);
        }
        // The learner may be gone again, or not yet answering: try once more then.
        if let Ok(session) = ticket.connect()
            && let Ok((grants, _)) = network::request_slots(&session, run, &request)
            && let Some(&grant) = grants.first()
        {
            return Ok(Some((session, grant)));
        }
        if network::termination_requested() {
            return Ok(None);
        }
        gave_up(&ticket.endpoint, deadline)?;
        std::thread::sleep(LISTENER_RETRY);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_probe_tells_a_listening_port_from_a_closed_one_over_tcp_and_udp() {
        let tcp = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let udp = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        let (open_tcp, open_udp) = (tcp.local_addr().unwrap(), udp.local_addr().unwrap());
        assert!(listens(open_tcp, false));
        assert!(listens(open_udp, true));
        drop((tcp, udp));
        assert!(!listens(open_tcp, false));
        assert!(!listens(open_udp, true));
    }
}
