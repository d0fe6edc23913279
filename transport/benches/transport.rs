//! Throughput and latency of the shared-memory and the network transports, between
//! threads that each hold their own link (the same paths processes take; the network's
//! over TCP on loopback, between a listening and a connecting Zenoh session).
//!
//! `cargo bench -p transport --bench transport`: per transport, for batches of 64 and
//! 1024 MountainCar transitions and 1 and 2 publishing actors, transitions/s and MB/s from
//! encode to decoded message; then the one-way latency of a one-transition batch, half of
//! a ping-pong round trip with both sides blocking in their waits.

use std::sync::Barrier;
use std::time::{Duration, Instant};

use protocol::{LearnerStatus, Message, RunId, TransitionBatch};
use transport::network::{self, Credentials, Session, ZenohLink};
use transport::shm::{self, ShmLink};
use transport::{Link, Role};

/// The transport a measurement runs over.
enum Transport {
    SharedMemory,
    /// A listening and a connecting session on loopback, over TCP or QUIC.
    Zenoh {
        learner: Session,
        actors: Session,
        tls: bool,
    },
}

impl Transport {
    fn name(&self) -> &'static str {
        match self {
            Transport::SharedMemory => "shared memory",
            Transport::Zenoh { tls: false, .. } => "Zenoh, TCP loopback",
            Transport::Zenoh { tls: true, .. } => "Zenoh, QUIC (TLS 1.3) loopback",
        }
    }

    /// The learner's end: on the network the gateway's side, which hears transitions and
    /// sends status as the learner does.
    fn learner(&self, run: &RunId, actors: u32) -> Box<dyn Link> {
        match self {
            Transport::SharedMemory => Box::new(ShmLink::join(run, Role::Learner, actors as usize).unwrap()),
            Transport::Zenoh { learner, .. } => Box::new(ZenohLink::host(learner, run).unwrap()),
        }
    }

    fn actor(&self, run: &RunId, slot: u32, actors: u32) -> Box<dyn Link> {
        match self {
            Transport::SharedMemory => {
                Box::new(ShmLink::join(run, Role::Actor(slot), actors as usize).unwrap())
            }
            Transport::Zenoh { actors, .. } => Box::new(ZenohLink::actor(actors, run, slot).unwrap()),
        }
    }

    fn clean_up(&self, run: &RunId) {
        if let Transport::SharedMemory = self {
            shm::remove_run_files(run).unwrap();
        }
    }

    /// Lets subscriptions reach the other session before the clock starts (Zenoh keeps no
    /// history: what is sent before they arrive is nobody's).
    fn settle(&self) {
        if let Transport::Zenoh { .. } = self {
            std::thread::sleep(Duration::from_millis(200));
        }
    }
}

/// Two sessions on a loopback port, the second connected to the first; with `tls`, over
/// QUIC as a run's listener and joiner do on a `quic/` endpoint.
fn zenoh_pair(users: &std::path::Path, tls: bool) -> Transport {
    let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let endpoint = format!("{}/127.0.0.1:{port}", if tls { "quic" } else { "tcp" });
    let credentials = Credentials { user: "bench".into(), password: "bench".into() };
    let authority = network::Authority::generate().unwrap();
    let identity = tls.then(|| authority.server_identity("127.0.0.1").unwrap());
    let trusted = tls.then(|| authority.certificate_pem().unwrap());
    let learner = network::listen(&endpoint, &credentials, users, identity.as_ref()).unwrap();
    let actors = network::connect(&endpoint, &credentials, trusted.as_deref()).unwrap();
    Transport::Zenoh { learner, actors, tls }
}

const REPEATS: usize = 5;

fn batch(actor: u32, transitions: usize) -> TransitionBatch {
    let mut batch = TransitionBatch::new(actor, 2);
    for k in 0..transitions {
        let x = k as f32 * 1e-3;
        batch.push(&[x, -x], (k % 3) as u8, -1.0, &[x + 1e-4, -x], k % 200 == 199, 1);
    }
    batch
}

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

/// Seconds to move `messages` batches of `transitions` from each of `actors` publishers.
fn throughput_once(
    transport: &Transport,
    run: &RunId,
    actors: u32,
    transitions: usize,
    messages: usize,
) -> (f64, usize) {
    let mut encoded = Vec::new();
    Message::Transitions(batch(0, transitions)).encode(&mut encoded);
    let bytes = encoded.len();
    // Everyone joins first; the clock runs from the common start to the last decode.
    // Publishers stay until the learner has everything: a publisher that leaves takes
    // its undelivered samples with it.
    let start = Barrier::new(actors as usize + 2);
    let done = Barrier::new(actors as usize + 1);
    let seconds = std::thread::scope(|scope| {
        let learner = scope.spawn(|| {
            let mut link = transport.learner(run, actors);
            start.wait();
            let (mut received, expected) = (0, messages * actors as usize);
            while received < expected {
                match link.receive().unwrap() {
                    Some(Message::Transitions(b)) => {
                        assert_eq!(b.len(), transitions);
                        received += 1;
                    }
                    Some(_) => {}
                    None => link.wait(Duration::from_millis(1)).unwrap(),
                }
            }
            let finished = Instant::now();
            done.wait();
            finished
        });
        for actor in 0..actors {
            let (start, done) = (&start, &done);
            scope.spawn(move || {
                let mut link = transport.actor(run, actor, actors);
                let message = Message::Transitions(batch(actor, transitions));
                transport.settle();
                start.wait();
                for _ in 0..messages {
                    link.send(&message).unwrap();
                }
                done.wait();
            });
        }
        start.wait();
        let started = Instant::now();
        (learner.join().unwrap() - started).as_secs_f64()
    });
    (seconds, bytes)
}

fn latency_once(transport: &Transport, run: &RunId, round_trips: usize) -> Vec<f64> {
    std::thread::scope(|scope| {
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        scope.spawn(move || {
            let mut link = transport.learner(run, 1);
            ready_tx.send(()).unwrap();
            let mut answered = 0;
            while answered < round_trips {
                match link.receive().unwrap() {
                    Some(Message::Transitions(b)) => {
                        let status = LearnerStatus { updates: b.sequence, ..LearnerStatus::default() };
                        link.send(&Message::Status(status)).unwrap();
                        answered += 1;
                    }
                    Some(_) => {}
                    None => link.wait(Duration::from_millis(100)).unwrap(),
                }
            }
        });
        ready_rx.recv().unwrap();
        let mut link = transport.actor(run, 0, 1);
        transport.settle();
        let mut message = batch(0, 1);
        let mut one_way = Vec::with_capacity(round_trips);
        for sequence in 0..round_trips as u64 {
            message.sequence = sequence;
            let started = Instant::now();
            link.send(&Message::Transitions(message.clone())).unwrap();
            loop {
                match link.receive().unwrap() {
                    Some(Message::Status(s)) if s.updates == sequence => break,
                    Some(_) => {}
                    None => link.wait(Duration::from_millis(100)).unwrap(),
                }
            }
            one_way.push(started.elapsed().as_secs_f64() / 2.0);
        }
        one_way
    })
}

fn main() {
    shm::quiet_logs();
    let users = std::env::temp_dir().join(format!("bench-users-{}", std::process::id()));
    for transport in [Transport::SharedMemory, zenoh_pair(&users, false), zenoh_pair(&users, true)] {
        measure(&transport);
    }
    drop(std::fs::remove_file(users));
}

fn measure(transport: &Transport) {
    let run = |name: &str| RunId::new(&format!("bench-{}-{name}", std::process::id())).unwrap();
    println!("\n{}:\n", transport.name());
    println!(
        "| publishers | transitions/batch | bytes/batch | transitions/s (median of {REPEATS}) | MB/s | spread |"
    );
    println!("|---|---|---|---|---|---|");
    for actors in [1u32, 2] {
        for (transitions, messages) in [(64usize, 100_000usize), (1024, 10_000)] {
            let mut rates = Vec::new();
            let mut bytes = 0;
            for k in 0..REPEATS {
                let id = run(&format!("t{actors}-{transitions}-{k}"));
                let (seconds, b) = throughput_once(transport, &id, actors, transitions, messages);
                transport.clean_up(&id);
                bytes = b;
                rates.push((messages * actors as usize) as f64 / seconds);
            }
            let (low, high) =
                (rates.iter().copied().fold(f64::MAX, f64::min), rates.iter().copied().fold(0.0, f64::max));
            let messages_per_second = median(rates);
            println!(
                "| {actors} | {transitions} | {bytes} | {:.2} M | {:.0} | {:.2}–{:.2} M |",
                messages_per_second * transitions as f64 / 1e6,
                messages_per_second * bytes as f64 / 1e6,
                low * transitions as f64 / 1e6,
                high * transitions as f64 / 1e6,
            );
        }
    }
    let id = run("latency");
    let mut one_way = latency_once(transport, &id, 20_000);
    transport.clean_up(&id);
    one_way.sort_by(f64::total_cmp);
    let at = |q: f64| one_way[((one_way.len() - 1) as f64 * q) as usize] * 1e6;
    println!();
    println!("one-way latency, 1-transition batch, blocking waits, 20000 round trips:");
    println!("median {:.1} µs, p90 {:.1} µs, p99 {:.1} µs", at(0.5), at(0.9), at(0.99));
}
