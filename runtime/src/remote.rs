//! Actors on other hosts, the learner's side: it listens and writes a ticket, another
//! host joins with it ([`crate::joiner`]; `transport::network` moves the messages).
//!
//! ```text
//! learner's host: launcher --listen tcp/ADDR:PORT ──▶ RUN_DIR/join.toml (rw-------)
//!                   learner process: Gateway (shared memory ⇄ Zenoh), slot grants
//! other host:     launcher join join.toml --actors N ──▶ asks for N slots, gets the
//!                   run's config, runs N actor threads over Zenoh until the run ends
//! ```
//!
//! The ticket holds the endpoint, the run's network id and a user and password, all made
//! when the run is created and kept by a resume, so joiners waiting on a learner that was
//! killed connect again when it is resumed. Anyone with the ticket can send the learner
//! transitions: it is copied to other hosts as a secret (as `kubeadm join`'s token is).
//! On a `quic/` endpoint (QUIC: TLS 1.3) the run is also its own TLS certificate authority
//! (`transport::network::Authority`): the ticket carries the authority's certificate, the
//! run directory its key, and the listener presents a certificate it signs for the
//! endpoint's host; joiners trust that authority for that name.

use std::path::Path;

use anyhow::Context;
use protocol::RunId;
use serde::{Deserialize, Serialize};
use transport::network::{self, Credentials, Gateway, Session};

use crate::UsageError;
use crate::config::TrainConfig;
use crate::run_dir::RunDir;

/// The run directory's ticket for joining hosts.
pub const TICKET: &str = "join.toml";
/// The run directory's file of the users the listener accepts, for Zenoh.
const USERS: &str = ".join-users";
/// The run directory's file of the run's TLS authority's private key (`rw-------`).
const AUTHORITY_KEY: &str = ".join-tls-authority.pem";
/// How long the session stays open after the gateway's last message, for Zenoh to send
/// it (the final status tells remote actors that the run is over).
const LAST_WORDS: std::time::Duration = std::time::Duration::from_millis(200);
/// The user name of joining hosts (the password is what is secret).
const JOIN_USER: &str = "actors";

/// What a host needs to join a run: `join.toml`.
#[derive(Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ticket {
    /// Where the learner listens, as Zenoh writes endpoints (`tcp/10.0.0.2:7447`).
    pub endpoint: String,
    /// The run's id on the network, which names its key expressions.
    pub run: String,
    /// The user joiners authenticate as.
    pub user: String,
    /// Their password.
    pub password: String,
    /// On a `quic/` endpoint: the certificate (PEM) of the run's TLS authority, the one
    /// joiners trust.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub authority: Option<String>,
}

impl std::fmt::Debug for Ticket {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // The password never reaches a log.
        f.debug_struct("Ticket")
            .field("endpoint", &self.endpoint)
            .field("run", &self.run)
            .finish_non_exhaustive()
    }
}

impl Ticket {
    pub(crate) fn credentials(&self) -> Credentials {
        Credentials { user: self.user.clone(), password: self.password.clone() }
    }

    /// Opens a session to the learner, trusting the run's TLS authority on a `quic/`
    /// endpoint.
    ///
    /// # Errors
    /// If the session cannot be opened.
    pub(crate) fn connect(&self) -> Result<Session, transport::TransportError> {
        network::connect(&self.endpoint, &self.credentials(), self.authority.as_deref())
    }

    pub(crate) fn run_id(&self) -> anyhow::Result<RunId> {
        RunId::new(&self.run).map_err(|e| UsageError(format!("the ticket's run: {e}")).into())
    }

    /// Reads a ticket.
    ///
    /// # Errors
    /// A usage error naming the file and what is wrong with it.
    pub fn read(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| UsageError(format!("cannot read the ticket {}: {e}", path.display())))?;
        let ticket: Ticket = toml::from_str(&text)
            .map_err(|e| UsageError(format!("{} is not a join ticket: {e}", path.display())))?;
        ticket.run_id()?;
        Ok(ticket)
    }
}

/// Whether `host`, an endpoint's, is this host's loopback.
fn is_loopback(host: &str) -> bool {
    host == "localhost" || host.parse::<std::net::IpAddr>().is_ok_and(|ip| ip.is_loopback())
}

/// Checks a `--listen` endpoint: TCP or QUIC (encrypted), and anything but loopback only
/// when `beyond_loopback` says so explicitly.
///
/// # Errors
/// A usage error naming the endpoint and the fix.
pub fn check_endpoint(endpoint: &str, beyond_loopback: bool) -> Result<(), UsageError> {
    let Some((protocol, address)) = endpoint.split_once('/') else {
        return Err(UsageError(format!(
            "--listen {endpoint:?} must be PROTOCOL/ADDRESS:PORT, e.g. tcp/127.0.0.1:7447"
        )));
    };
    if protocol == "tls" {
        return Err(UsageError(format!(
            "--listen {endpoint:?}: Zenoh's tls/ link is not offered (in Zenoh 1.10 it can corrupt memory when a \
             peer goes away, eclipse-zenoh/zenoh#2557); quic/ is encrypted with TLS 1.3: --listen quic/{address}"
        )));
    }
    if protocol != "tcp" && protocol != "quic" {
        return Err(UsageError(format!(
            "--listen {endpoint:?}: the protocol must be tcp or quic, not {protocol:?}"
        )));
    }
    if address.rsplit_once(':').is_none_or(|(_, port)| port.parse::<u16>().is_err()) {
        return Err(UsageError(format!(
            "--listen {endpoint:?} needs a port, e.g. {protocol}/127.0.0.1:7447"
        )));
    }
    let host = network::endpoint_host(endpoint).map_err(|e| UsageError(e.to_string()))?;
    if protocol == "quic" && host.parse::<std::net::IpAddr>().is_ok_and(|ip| ip.is_unspecified()) {
        return Err(UsageError(format!(
            "--listen {endpoint:?}: a QUIC listener's certificate names the address or name joiners connect \
             to; give that (e.g. quic/10.0.0.2:7447), not {host}"
        )));
    }
    if !is_loopback(host) && !beyond_loopback {
        return Err(UsageError(format!(
            "--listen {endpoint:?} is reachable from other hosts: anyone who can reach it and holds the \
             ticket can feed the learner; add --listen-beyond-loopback to mean it"
        )));
    }
    Ok(())
}

/// Checks that a run's remote actor slots and its listener go together: slots only a
/// listening learner fills, and a listener only with slots to give.
///
/// # Errors
/// A usage error saying which is missing.
pub fn check_listening(config: &TrainConfig, listen: Option<&str>) -> Result<(), UsageError> {
    match (listen, config.remote_actors) {
        (Some(_), 0) => {
            Err(UsageError("--listen needs remote actor slots: remote_actors must be at least 1".into()))
        }
        (None, remote @ 1..) => Err(UsageError(format!(
            "the run has {remote} remote actor slots, which only a listening learner fills: give --listen ENDPOINT \
             (not with --single-process)"
        ))),
        _ => Ok(()),
    }
}

/// A secret: 128 random bits, in hex.
///
/// # Errors
/// If `/dev/urandom` cannot be read.
pub(crate) fn random_token() -> anyhow::Result<String> {
    let mut bytes = [0u8; 16];
    std::io::Read::read_exact(&mut std::fs::File::open("/dev/urandom")?, &mut bytes)
        .context("reading /dev/urandom for a secret")?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

/// The run's ticket for `endpoint`: the one in the run directory (a resumed run keeps its
/// network id, credentials and TLS authority, for joiners that wait), or a new one,
/// written `rw-------`; on a `quic/` endpoint also the run's TLS authority, whose key is
/// kept in the run directory.
///
/// # Errors
/// If the ticket or the authority's key cannot be read or written, or randomness cannot
/// be had.
fn ticket_for(run: &RunDir, endpoint: &str) -> anyhow::Result<(Ticket, Option<network::Authority>)> {
    let path = run.path().join(TICKET);
    let ticket = match Ticket::read(&path) {
        Ok(old) => Ticket { endpoint: endpoint.to_owned(), ..old },
        Err(_) if !path.exists() => Ticket {
            endpoint: endpoint.to_owned(),
            run: format!("n{}", &random_token()?[..16]),
            user: JOIN_USER.to_owned(),
            password: random_token()?,
            authority: None,
        },
        Err(e) => return Err(e),
    };
    let authority = network::is_encrypted(endpoint).then(|| authority_of(run)).transpose()?;
    let certificate = authority.as_ref().map(network::Authority::certificate_pem).transpose()?;
    let ticket = Ticket { authority: certificate, ..ticket };
    let text = toml::to_string(&ticket).context("writing the ticket")?;
    run.write(TICKET, text.as_bytes())?;
    Ok((ticket, authority))
}

/// The run's TLS authority: the one whose key the run directory holds, or a new one,
/// its key written there `rw-------`.
///
/// # Errors
/// If the key cannot be read, written or made.
fn authority_of(run: &RunDir) -> anyhow::Result<network::Authority> {
    let path = run.path().join(AUTHORITY_KEY);
    if path.exists() {
        let pem = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
        return network::Authority::from_key_pem(&pem).with_context(|| format!("in {}", path.display()));
    }
    let authority = network::Authority::generate()?;
    run.write(AUTHORITY_KEY, authority.key_pem().as_bytes())?;
    Ok(authority)
}

/// What the gateway to remote actors did: `summary.json`'s `network` of a run that
/// listened.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct NetworkSummary {
    /// Messages of remote actors passed to the learner.
    pub forwarded: u64,
    /// Messages from the network refused, by reason: a decoding's reason, or
    /// `slot-not-granted`, `stale-incarnation`, `not-for-the-learner`.
    pub refused_messages: std::collections::BTreeMap<String, u64>,
    /// Requests for slots refused (every slot taken, a request of another build).
    pub refused_joins: u64,
    /// Sessions refused at authentication, by reason (`wrong-password`, `unknown-user`,
    /// `no-credentials`, `malformed-credentials`).
    #[serde(default)]
    pub refused_authentications: std::collections::BTreeMap<String, u64>,
}

/// The learner host's network side: its session and gateway.
pub(crate) struct Listener {
    gateway: Gateway,
    _session: Session,
}

impl Listener {
    /// Listens on `endpoint` for `run`, whose local processes share memory as `local_run`,
    /// and writes the ticket.
    ///
    /// # Errors
    /// If the endpoint cannot be listened on, or the ticket not written.
    pub(crate) fn open(
        run: &RunDir,
        config: &TrainConfig,
        endpoint: &str,
        local_run: &RunId,
    ) -> anyhow::Result<Self> {
        let (ticket, authority) = ticket_for(run, endpoint)?;
        let identity = match &authority {
            Some(authority) => Some(authority.server_identity(network::endpoint_host(endpoint)?)?),
            None => None,
        };
        let session =
            network::listen(endpoint, &ticket.credentials(), &run.path().join(USERS), identity.as_ref())?;
        let config_text = toml::to_string(config).context("encoding the config for joiners")?;
        let gateway = Gateway::start(
            &session,
            &ticket.run_id()?,
            local_run,
            config.actors as usize,
            config.actors..config.slots(),
            config_text,
        )?;
        Ok(Self { gateway, _session: session })
    }

    /// The hosts that held remote slots, by slot.
    pub(crate) fn hosts(&self) -> Vec<(u32, String)> {
        self.gateway.hosts()
    }

    /// What the gateway did so far, for `summary.json`.
    pub(crate) fn summary(&self) -> NetworkSummary {
        let report = self.gateway.report();
        NetworkSummary {
            forwarded: report.forwarded,
            refused_messages: report
                .refused
                .by_reason
                .iter()
                .map(|(reason, n)| ((*reason).to_owned(), *n))
                .collect(),
            refused_joins: report.refused_joins,
            refused_authentications: network::refused_authentications()
                .into_iter()
                .map(|(reason, n)| (reason.to_owned(), n))
                .collect(),
        }
    }

    /// Stops the gateway, which repeats what the learner sent last, and gives Zenoh
    /// [`LAST_WORDS`] to send it; what remote actors still send meanwhile is taken from
    /// the learner's `link` and dropped, so the gateway is never left waiting to hand it
    /// over.
    ///
    /// # Errors
    /// What stopped the gateway early, if something did.
    pub(crate) fn close(self, link: &mut dyn transport::Link) -> anyhow::Result<()> {
        self.gateway.finish(|| while let Ok(Some(_)) = link.receive() {})?;
        std::thread::sleep(LAST_WORDS);
        Ok(())
    }
}

/// This host's name, for the run's summary.
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map_or_else(|_| "unknown".to_owned(), |name| name.trim().to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn listening_beyond_loopback_is_a_choice() {
        check_endpoint("tcp/127.0.0.1:7447", false).unwrap();
        check_endpoint("tcp/[::1]:7447", false).unwrap();
        check_endpoint("tcp/localhost:7447", false).unwrap();
        let open = check_endpoint("tcp/0.0.0.0:7447", false).unwrap_err();
        assert!(open.0.contains("--listen-beyond-loopback"), "{open}");
        check_endpoint("tcp/0.0.0.0:7447", true).unwrap();
        check_endpoint("quic/127.0.0.1:7447", false).unwrap();
        check_endpoint("quic/learner.lan:7447", true).unwrap();
        for (bad, says) in [
            ("127.0.0.1:7447", "PROTOCOL/ADDRESS"),
            ("udp/127.0.0.1:1", "must be tcp or quic"),
            ("tls/127.0.0.1:1", "zenoh/zenoh#2557"),
            ("quic/0.0.0.0:1", "names the address"),
            ("quic/[::]:1", "names the address"),
            ("tcp/127.0.0.1", "port"),
        ] {
            let error = check_endpoint(bad, true).unwrap_err();
            assert!(error.0.contains(says), "{bad}: {error}");
        }
    }

    #[test]
    fn a_ticket_is_kept_across_launches_and_private() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let run = RunDir::open(dir.path());
        let (first, none) = ticket_for(&run, "tcp/127.0.0.1:1").unwrap();
        assert!(none.is_none() && first.authority.is_none());
        let (again, _) = ticket_for(&run, "tcp/127.0.0.1:2").unwrap();
        assert_eq!(
            (again.run.as_str(), again.password.as_str()),
            (first.run.as_str(), first.password.as_str())
        );
        assert_eq!(again.endpoint, "tcp/127.0.0.1:2");
        let path = dir.path().join(TICKET);
        assert_eq!(Ticket::read(&path).unwrap(), again);
        assert_eq!(std::fs::metadata(&path).unwrap().permissions().mode() & 0o777, 0o600);
        assert!(!format!("{again:?}").contains(&again.password));

        // On QUIC the ticket gains the run's authority, which a resume keeps.
        let (tls, authority) = ticket_for(&run, "quic/127.0.0.1:3").unwrap();
        assert_eq!(tls.password, first.password);
        let key = dir.path().join(AUTHORITY_KEY);
        assert_eq!(std::fs::metadata(&key).unwrap().permissions().mode() & 0o777, 0o600);
        let (resumed, same) = ticket_for(&run, "quic/127.0.0.1:4").unwrap();
        assert_eq!(same.unwrap().key_pem(), authority.unwrap().key_pem());
        assert!(resumed.authority.as_deref().is_some_and(|pem| pem.contains("BEGIN CERTIFICATE")));
        assert_eq!(Ticket::read(&path).unwrap(), resumed);
        std::fs::write(&key, "garbage").unwrap();
        let broken = format!("{:#}", ticket_for(&run, "quic/127.0.0.1:4").unwrap_err());
        assert!(broken.contains(AUTHORITY_KEY), "{broken}");

        std::fs::write(&path, "endpoint = 1").unwrap();
        let broken = Ticket::read(&path).unwrap_err().to_string();
        assert!(broken.contains("is not a join ticket"), "{broken}");
    }
}
