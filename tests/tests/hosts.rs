//! Actors on another host, "on two hosts": the learner in one network namespace, the
//! joiner in another, each with its own shared memory, so the only path between them is
//! the network (`integration_tests::hosts`). The faults a network brings: a partition
//! longer than the slot timeout, a joiner killed, a learner killed and resumed while
//! its joiner waits; a joiner with a wrong password. Two of the cases run over QUIC (TLS 1.3),
//! with a certificate for the learner host's link address.

use std::path::{Path, PathBuf};
use std::time::Duration;

use integration_tests::hosts::TwoHosts;
use integration_tests::{Running, cannot_run, kill, small_run};
use serde_json::Value;

const LIMIT: Duration = Duration::from_secs(240);
/// The gateway's slot timeout and the joiner's silence limit (`transport::network`).
const SLOT_TIMEOUT: Duration = transport::network::SLOT_TIMEOUT;

/// The two hosts, or `None` (said as `cannot_run` says it) where namespaces cannot be
/// made.
fn two_hosts() -> Option<TwoHosts> {
    match TwoHosts::new() {
        Ok(hosts) => Some(hosts),
        Err(e) => {
            cannot_run(&format!("network namespaces cannot be made here (they need root): {e}"));
            None
        }
    }
}

/// The learner host's main job: `local` actor processes, `remote` slots, listening on
/// its link address.
fn learner_args<'a>(
    run: &'a str,
    endpoint: &'a str,
    local: &'a str,
    remote: &'a str,
    episodes: &'a str,
) -> Vec<&'a str> {
    let mut args = vec![
        "--actors",
        local,
        "--remote-actors",
        remote,
        "--listen",
        endpoint,
        "--listen-beyond-loopback",
        "--seed",
        "7",
    ];
    args.extend(small_run(run, episodes, ["50", "3"]));
    args
}

/// A listening learner on host 0 over `protocol` (`tcp` or `quic`) with `local` actor
/// processes and `remote` slots, training into a new directory's `run`, once it has
/// written its ticket.
struct Listening {
    /// Holds the run directory: bind it (`_dir`) for as long as the run is needed.
    _dir: tempfile::TempDir,
    run: PathBuf,
    endpoint: String,
    learner: Running,
    ticket: String,
}

impl Listening {
    fn start(hosts: &TwoHosts, protocol: &str, local: &str, remote: &str, episodes: &str) -> Self {
        let dir = tempfile::tempdir().unwrap();
        let run = dir.path().join("run");
        let endpoint = format!("{protocol}/{}:7447", hosts.address(0));
        let mut learner =
            hosts.launcher(0, &learner_args(run.to_str().unwrap(), &endpoint, local, remote, episodes));
        let ticket = run.join("join.toml");
        learner.wait_for(LIMIT, |_| ticket.exists().then_some(()));
        let ticket = ticket.to_str().unwrap().to_owned();
        Self { _dir: dir, run, endpoint, learner, ticket }
    }
}

fn summary(run: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap()
}

/// The line the learner's launcher prints once it takes transitions of `slot`'s
/// incarnation `incarnation`.
fn taken(slot: u32, incarnation: u32) -> impl Fn(&str) -> Option<()> {
    move |line: &str| {
        line.contains(&format!("actor {slot} incarnation {incarnation}: the learner takes")).then_some(())
    }
}

#[test]
fn actors_of_two_hosts_feed_one_learner_over_quic_and_nothing_is_left_behind() {
    let Some(hosts) = two_hosts() else { return };
    let Listening { run, learner, ticket, _dir, .. } = Listening::start(&hosts, "quic", "1", "2", "400");
    // A joiner with the wrong password is refused first, and counted.
    let text = std::fs::read_to_string(&ticket).unwrap();
    let password = text.lines().find(|line| line.starts_with("password")).unwrap();
    let forged = _dir.path().join("forged.toml");
    std::fs::write(&forged, text.replace(password, "password = \"guessed\"")).unwrap();
    let (status, refused) = hosts
        .launcher(1, &["join", forged.to_str().unwrap(), "--actors", "1"])
        .finish(Duration::from_secs(60));
    assert!(!status.success(), "{refused}");
    assert!(refused.contains("did not let this host in"), "{refused}");

    let joiner = hosts.launcher(1, &["join", &ticket, "--actors", "2"]);

    let (status, log) = learner.finish(LIMIT);
    assert!(status.success(), "{log}");
    let (status, joined) = joiner.finish(Duration::from_secs(60));
    assert!(status.success(), "{joined}");
    assert_eq!(joined.matches("the run finished").count(), 2, "{joined}");
    let summary = summary(&run);
    let actors = summary["actors"].as_array().unwrap();
    assert_eq!(actors.len(), 3);
    for (slot, actor) in actors.iter().enumerate() {
        assert!(actor["transitions"].as_u64().unwrap() > 0, "slot {slot} sent nothing: {summary}");
    }
    assert_eq!(
        summary["network"]["refused_authentications"],
        serde_json::json!({"wrong-password": 1}),
        "{summary}"
    );

    let trace = hosts.trace();
    drop(hosts);
    assert_eq!(trace.remaining(), Vec::<String>::new(), "no namespace, interface or directory is left");
}

#[test]
fn a_partition_longer_than_the_timeout_makes_the_remote_actor_join_again() {
    let Some(hosts) = two_hosts() else { return };
    // Only remote actors: the run cannot end while they are cut off.
    let Listening { run, mut learner, ticket, _dir, .. } = Listening::start(&hosts, "tcp", "0", "1", "300");
    let mut joiner = hosts.launcher(1, &["join", &ticket, "--actors", "1"]);
    learner.wait_for(LIMIT, taken(0, 0));

    hosts.set_link(false);
    std::thread::sleep(SLOT_TIMEOUT + Duration::from_secs(3));
    hosts.set_link(true);
    joiner.wait_for(LIMIT, |line| line.contains("actor joined again: slot 0 (incarnation 1)").then_some(()));

    let (status, log) = learner.finish(LIMIT);
    assert!(status.success(), "{log}");
    let (status, joined) = joiner.finish(Duration::from_secs(60));
    assert!(status.success(), "{joined}");
    assert!(joined.contains("lost the learner"), "{joined}");
    let summary = summary(&run);
    assert_eq!(summary["actors"][0]["incarnations"].as_u64(), Some(2), "{summary}");
    assert_eq!(summary["episodes"].as_u64(), Some(300), "{summary}");
}

#[test]
fn a_killed_joiner_frees_its_slot_after_the_timeout() {
    let Some(hosts) = two_hosts() else { return };
    let Listening { run, mut learner, ticket, _dir, .. } = Listening::start(&hosts, "tcp", "0", "1", "300");
    let mut first = hosts.launcher(1, &["join", &ticket, "--actors", "1"]);
    learner.wait_for(LIMIT, taken(0, 0));
    first.kill();

    // Its slot is still held: a second joiner is told so and ends.
    let (status, refused) =
        hosts.launcher(1, &["join", &ticket, "--actors", "1"]).finish(Duration::from_secs(60));
    assert!(!status.success(), "{refused}");
    assert!(refused.contains("every remote actor slot of the run is taken"), "{refused}");

    std::thread::sleep(SLOT_TIMEOUT);
    let third = hosts.launcher(1, &["join", &ticket, "--actors", "1"]);
    let (status, log) = learner.finish(LIMIT);
    assert!(status.success(), "{log}");
    let (status, joined) = third.finish(Duration::from_secs(60));
    assert!(status.success(), "{joined}");
    assert!(joined.contains("slot 0 (incarnation 1): the run finished"), "{joined}");
    let summary = summary(&run);
    assert_eq!(summary["episodes"].as_u64(), Some(300));
    assert_eq!(summary["network"]["refused_joins"].as_u64(), Some(1), "{summary}");
}

#[test]
fn a_killed_learner_is_resumed_over_quic_and_its_waiting_joiner_goes_on() {
    let Some(hosts) = two_hosts() else { return };
    let Listening { run, endpoint, mut learner, ticket, _dir } =
        Listening::start(&hosts, "quic", "0", "1", "300");
    let run_arg = run.to_str().unwrap();
    let mut joiner = hosts.launcher(1, &["join", &ticket, "--actors", "1"]);
    let learner_pid = learner.started_pid(LIMIT, "learner started");
    learner.wait_for(LIMIT, |_| run.join("checkpoint.bin").exists().then_some(()));
    kill(learner_pid);
    let (status, log) = learner.finish(LIMIT);
    assert_eq!(status.code(), Some(1), "{log}");

    let resumed = hosts
        .launcher(0, &["--resume", run_arg, "--listen", &endpoint, "--listen-beyond-loopback", "--quiet"]);
    joiner.wait_for(LIMIT, |line| line.contains("actor joined again: slot 0").then_some(()));
    let (status, log) = resumed.finish(LIMIT);
    assert!(status.success(), "{log}");
    let (status, joined) = joiner.finish(Duration::from_secs(60));
    assert!(status.success(), "{joined}");
    assert!(joined.contains("the run finished"), "{joined}");
    assert!(summary(&run)["episodes"].as_u64().unwrap() >= 300);
}
