//! Actors on another host, on this host's loopback: a listening learner with a local
//! actor, and `launcher join` with the ticket. The network namespace tests (each "host"
//! with its own network and shared memory) build on these.

use std::path::Path;
use std::time::{Duration, Instant};

use integration_tests::{Running, small_run};
use serde_json::Value;

const LIMIT: Duration = Duration::from_secs(240);

/// A loopback endpoint of `protocol` (`tcp` or `quic`) on a port that was free a moment ago.
fn free_endpoint(protocol: &str) -> String {
    let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    format!("{protocol}/127.0.0.1:{port}")
}

/// Waits for the ticket the listening learner writes.
fn wait_for_ticket(run: &Path) -> std::path::PathBuf {
    let ticket = run.join("join.toml");
    let deadline = Instant::now() + Duration::from_secs(60);
    while !ticket.exists() {
        assert!(Instant::now() < deadline, "no ticket in {}", run.display());
        std::thread::sleep(Duration::from_millis(20));
    }
    ticket
}

/// Trains with `local` actor processes and `remote` slots that one joiner fills, over
/// `protocol`; returns the run's summary and the joiner's log.
fn train_with_a_joiner(
    dir: &Path,
    protocol: &str,
    local: &str,
    remote: &str,
    episodes: &str,
) -> (Value, String) {
    use std::os::unix::fs::PermissionsExt;
    let run = dir.join("run");
    let run_arg = run.to_str().unwrap();
    let endpoint = free_endpoint(protocol);
    let mut args = vec!["--actors", local, "--remote-actors", remote, "--listen", &endpoint, "--seed", "3"];
    args.extend(small_run(run_arg, episodes, ["50", "3"]));
    let learner = Running::start(&args);
    let ticket = wait_for_ticket(&run);
    assert_eq!(std::fs::metadata(&ticket).unwrap().permissions().mode() & 0o777, 0o600);
    let joiner = Running::start(&["join", ticket.to_str().unwrap(), "--actors", remote]);

    let (status, log) = learner.finish(LIMIT);
    assert!(status.success(), "{log}");
    let (status, joined) = joiner.finish(Duration::from_secs(30));
    assert!(status.success(), "{joined}");
    assert_eq!(joined.matches("the run finished").count(), remote.parse::<usize>().unwrap(), "{joined}");
    let summary = serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    (summary, joined)
}

/// Every slot of the run sent transitions, and each has its host.
fn assert_every_slot_fed(summary: &Value, slots: usize) {
    let actors = summary["actors"].as_array().unwrap();
    assert_eq!(actors.len(), slots, "{summary}");
    for (slot, actor) in actors.iter().enumerate() {
        assert!(actor["transitions"].as_u64().unwrap() > 0, "slot {slot} sent nothing: {summary}");
        assert_eq!(actor["sequence_gaps"].as_u64(), Some(0), "slot {slot}: {summary}");
    }
    let hosts = summary["actor_hosts"].as_array().unwrap();
    assert_eq!(hosts.len(), slots, "{summary}");
    // Everything from the network passed, every batch and statistics message of theirs.
    let network = &summary["network"];
    assert!(network["forwarded"].as_u64().unwrap() > 0, "{summary}");
    assert_eq!(network["refused_messages"], serde_json::json!({}), "{summary}");
    assert!(hosts.iter().all(|host| !host.as_str().unwrap().is_empty()), "{summary}");
}

#[test]
fn a_learner_without_local_actors_trains_on_remote_ones() {
    let dir = tempfile::tempdir().unwrap();
    let (summary, joined) = train_with_a_joiner(dir.path(), "tcp", "0", "2", "60");
    assert!(joined.contains("joined: slots 0, 1 of 2"), "{joined}");
    assert_every_slot_fed(&summary, 2);
    assert_eq!(summary["episodes"].as_u64(), Some(60));
}

#[test]
fn remote_actors_and_a_local_one_feed_one_learner() {
    let dir = tempfile::tempdir().unwrap();
    // Long enough that the joiner connects (well under a second here) before the local
    // actor alone has finished the run.
    let (summary, joined) = train_with_a_joiner(dir.path(), "tcp", "1", "2", "400");
    assert!(joined.contains("joined: slots 1, 2 of 3"), "{joined}");
    assert_every_slot_fed(&summary, 3);
}

#[test]
fn remote_actors_train_over_quic() {
    let dir = tempfile::tempdir().unwrap();
    let (summary, joined) = train_with_a_joiner(dir.path(), "quic", "0", "1", "30");
    assert!(joined.contains("joined: slots 0 of 1"), "{joined}");
    assert_every_slot_fed(&summary, 1);
    let ticket = std::fs::read_to_string(dir.path().join("run/join.toml")).unwrap();
    assert!(ticket.contains("BEGIN CERTIFICATE"), "{ticket}");
}

#[test]
fn joiners_reach_the_learner_through_a_relay() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let endpoint = free_endpoint("tcp");
    let mut args = vec!["--actors", "0", "--remote-actors", "2", "--listen", &endpoint, "--seed", "5"];
    args.extend(small_run(run.to_str().unwrap(), "60", ["50", "3"]));
    let learner = Running::start(&args);
    let ticket = wait_for_ticket(&run);
    // The relay encrypts its side although the learner's is plain TCP.
    let relay_endpoint = free_endpoint("quic");
    let relay_ticket = dir.path().join("relay.toml");
    let relay = Running::start(&[
        "relay",
        ticket.to_str().unwrap(),
        "--listen",
        &relay_endpoint,
        "--ticket-out",
        relay_ticket.to_str().unwrap(),
    ]);
    let deadline = Instant::now() + Duration::from_secs(60);
    while !relay_ticket.exists() {
        assert!(Instant::now() < deadline, "the relay wrote no ticket");
        std::thread::sleep(Duration::from_millis(20));
    }
    let joiner = Running::start(&["join", relay_ticket.to_str().unwrap(), "--actors", "2"]);

    let (status, log) = learner.finish(LIMIT);
    assert!(status.success(), "{log}");
    let (status, joined) = joiner.finish(Duration::from_secs(30));
    assert!(status.success(), "{joined}");
    assert!(joined.contains(&format!("on {relay_endpoint}")), "{joined}");
    let (status, relayed) = relay.finish(Duration::from_secs(30));
    assert!(status.success(), "{relayed}");
    assert!(relayed.contains("the run finished"), "{relayed}");
    let summary = serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert_every_slot_fed(&summary, 2);
}

#[test]
fn a_finished_remote_run_is_extended_by_a_listening_learner_and_a_new_joiner() {
    let dir = tempfile::tempdir().unwrap();
    let (summary, _) = train_with_a_joiner(dir.path(), "tcp", "0", "1", "50");
    assert_eq!(summary["episodes"].as_u64(), Some(50));
    let run = dir.path().join("run");
    let extended = dir.path().join("extended");
    let extend = |listen: Option<&str>| {
        let mut args = vec!["--extend", run.to_str().unwrap(), "--episodes", "100"];
        args.extend(["--run-dir", extended.to_str().unwrap(), "--quiet"]);
        args.extend(listen.map(|endpoint| ["--listen", endpoint]).into_iter().flatten());
        Running::start(&args)
    };

    // Its remote slot is only filled by a listening learner, which the refusal says.
    let (status, log) = extend(None).finish(Duration::from_secs(30));
    assert_eq!(status.code(), Some(2), "{log}");
    assert!(log.contains("--extend") && log.contains("give --listen ENDPOINT"), "{log}");
    assert!(!extended.exists(), "a refused extension leaves no directory");

    // Listening, on another endpoint, with a ticket of its own that a new joiner takes.
    let endpoint = free_endpoint("tcp");
    let learner = extend(Some(&endpoint));
    let ticket = wait_for_ticket(&extended);
    let old = runtime::Ticket::read(&run.join("join.toml")).unwrap();
    let new = runtime::Ticket::read(&ticket).unwrap();
    assert_eq!(new.endpoint, endpoint);
    assert!(new.run != old.run && new.password != old.password, "the extension shares the old run's secrets");
    let joiner = Running::start(&["join", ticket.to_str().unwrap(), "--actors", "1"]);
    let (status, log) = learner.finish(LIMIT);
    assert!(status.success(), "{log}");
    let (status, joined) = joiner.finish(Duration::from_secs(30));
    assert!(status.success(), "{joined}");
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(extended.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["episodes"].as_u64(), Some(100));
    assert_every_slot_fed(&summary, 1);
    // The validations go on from the finished run's, which is as it was.
    let episodes = |dir: &Path| -> Vec<String> {
        let log = std::fs::read_to_string(dir.join("validation.csv")).unwrap();
        log.lines().skip(1).map(|line| line.split(',').next().unwrap().to_owned()).collect()
    };
    assert_eq!(episodes(&run), ["50"]);
    assert_eq!(episodes(&extended), ["50", "100"]);
}

/// A learner listening over `protocol` with one local actor, and a joiner with its
/// ticket as `forge` changes it, which must be refused while the run goes on; returns the
/// learner's log and summary.
fn refused_joiner(protocol: &str, forge: impl FnOnce(&mut runtime::Ticket)) -> (String, Value) {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let run_arg = run.to_str().unwrap();
    let endpoint = free_endpoint(protocol);
    let mut args = vec!["--actors", "1", "--listen", &endpoint, "--seed", "4"];
    // Long enough (about 5 s alone) that the learner still listens when the joiner, started
    // after it on a loaded machine, knocks: a 20-episode run could end first, and the
    // joiner then waits for a learner that is gone.
    args.extend(small_run(run_arg, "1000", ["500", "3"]));
    let learner = Running::start(&args);
    let mut ticket = runtime::Ticket::read(&wait_for_ticket(&run)).unwrap();
    forge(&mut ticket);
    let forged = dir.path().join("forged.toml");
    std::fs::write(&forged, toml::to_string(&ticket).unwrap()).unwrap();

    let joiner = Running::start(&["join", forged.to_str().unwrap(), "--actors", "1"]);
    let (status, joined) = joiner.finish(Duration::from_secs(60));
    assert!(!status.success(), "{joined}");
    assert!(joined.contains("did not let this host in"), "{joined}");

    let (status, log) = learner.finish(LIMIT);
    assert!(status.success(), "{log}");
    let summary = serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    (log, summary)
}

#[test]
fn a_quic_joiner_that_trusts_another_authority_is_refused_and_the_run_goes_on() {
    // The right password, but the certificate of another run's authority: the learner's
    // certificate is then not one this joiner trusts.
    refused_joiner("quic", |ticket| {
        ticket.authority =
            Some(transport::network::Authority::generate().unwrap().certificate_pem().unwrap());
    });
}

#[test]
fn a_joiner_with_a_wrong_password_is_refused_and_the_run_goes_on() {
    let (log, summary) = refused_joiner("tcp", |ticket| ticket.password = "guessed".into());
    assert!(log.contains("refused a joining host's session (wrong-password)"), "{log}");
    assert_eq!(
        summary["network"]["refused_authentications"],
        serde_json::json!({"wrong-password": 1}),
        "{summary}"
    );
}

#[test]
fn listening_beyond_loopback_must_be_meant() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let mut args = vec!["--listen", "tcp/0.0.0.0:7447"];
    args.extend(small_run(run.to_str().unwrap(), "5", ["10", "0"]));
    let (status, log) = Running::start(&args).finish(Duration::from_secs(30));
    assert_eq!(status.code(), Some(2), "{log}");
    assert!(log.contains("--listen-beyond-loopback"), "{log}");
    assert!(!run.exists(), "a refused run leaves no directory");
}

#[test]
fn a_missing_or_broken_ticket_is_a_usage_error() {
    let dir = tempfile::tempdir().unwrap();
    let broken = dir.path().join("join.toml");
    std::fs::write(&broken, "endpoint = 7447\n").unwrap();
    let missing = dir.path().join("nothing.toml");
    for (ticket, says) in [(&missing, "cannot read the ticket"), (&broken, "is not a join ticket")] {
        let (status, log) =
            Running::start(&["join", ticket.to_str().unwrap()]).finish(Duration::from_secs(30));
        assert_eq!(status.code(), Some(2), "{log}");
        assert!(log.contains(says), "{log}");
    }
}

#[test]
fn a_relay_with_a_bad_endpoint_or_ticket_is_a_usage_error() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nothing.toml");
    let out = dir.path().join("relay.toml");
    for (listen, says) in [
        ("tcp/127.0.0.1:7447", "cannot read the ticket"),
        ("tls/127.0.0.1:7447", "quic/ is encrypted"),
        ("tcp/10.1.2.3:7447", "--listen-beyond-loopback"),
    ] {
        let args =
            ["relay", missing.to_str().unwrap(), "--listen", listen, "--ticket-out", out.to_str().unwrap()];
        let (status, log) = Running::start(&args).finish(Duration::from_secs(30));
        assert_eq!(status.code(), Some(2), "{log}");
        assert!(log.contains(says), "{listen}: {log}");
        assert!(!out.exists());
    }
}

#[test]
fn a_joiner_with_patience_gives_up_when_no_learner_comes() {
    let dir = tempfile::tempdir().unwrap();
    let ticket = runtime::Ticket {
        endpoint: free_endpoint("tcp"),
        run: "nnobodylistens".into(),
        user: "actors".into(),
        password: "pw".into(),
        authority: None,
    };
    let path = dir.path().join("join.toml");
    std::fs::write(&path, toml::to_string(&ticket).unwrap()).unwrap();
    let started = Instant::now();
    let (status, log) =
        Running::start(&["join", path.to_str().unwrap(), "--patience", "2s"]).finish(Duration::from_secs(30));
    assert_eq!(status.code(), Some(1), "{log}");
    assert!(log.contains("waiting for the learner") && log.contains("within --patience"), "{log}");
    assert!(started.elapsed() >= Duration::from_secs(2), "{log}");
}

#[test]
fn ctrl_c_stops_every_actor_of_a_joiner() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let endpoint = free_endpoint("tcp");
    let mut args = vec!["--actors", "0", "--remote-actors", "2", "--listen", &endpoint];
    args.extend(small_run(run.to_str().unwrap(), "1000000", ["50", "0"]));
    let mut learner = Running::start(&args);
    let ticket = wait_for_ticket(&run);
    let joiner = Running::start(&["join", ticket.to_str().unwrap(), "--actors", "2"]);
    for slot in 0..2 {
        let taken = format!("actor {slot} incarnation 0: the learner takes");
        learner.wait_for(LIMIT, |line| line.contains(&taken).then_some(()));
    }
    joiner.interrupt();
    let (status, joined) = joiner.finish(Duration::from_secs(30));
    assert!(status.success(), "{joined}");
    assert_eq!(joined.matches("interrupted by a signal").count(), 2, "{joined}");
    learner.interrupt();
    let (status, log) = learner.finish(LIMIT);
    assert_eq!(status.code(), Some(1), "{log}");
}
