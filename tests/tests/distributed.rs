//! The distributed mode end to end: the launcher with a learner and two actor
//! processes over shared memory, on a short budget.

use std::path::Path;
use std::time::Duration;

use integration_tests::{Paused, Running, alive, kill, number_after, small_run};
use protocol::RunId;
use serde_json::Value;

const LIMIT: Duration = Duration::from_secs(240);

/// A small, fast MountainCar run of `episodes` episodes with two actors.
fn args<'a>(run: &'a str, episodes: &'a str) -> Vec<&'a str> {
    let mut args = vec!["--actors", "2", "--seed", "5"];
    args.extend(small_run(run, episodes, ["10", "5"]));
    args
}

fn run_id(log: &str) -> RunId {
    let line = log.lines().find_map(|l| l.strip_prefix("run ")).expect("the launcher names its run");
    RunId::new(line.split(':').next().unwrap()).unwrap()
}

fn pids(log: &str) -> Vec<u32> {
    log.lines().filter_map(|l| number_after(l, "(pid ")).collect()
}

fn summary(run: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap()
}

/// The rows of `validation.csv` as (episode, env steps, updates, mean reward as written).
fn validations(run: &Path) -> Vec<(u64, u64, u64, String)> {
    let text = std::fs::read_to_string(run.join("validation.csv")).unwrap_or_default();
    text.lines()
        .skip(1)
        .map(|line| {
            let fields: Vec<&str> = line.split(',').collect();
            let number = |k: usize| fields[k].parse::<u64>().unwrap();
            (number(0), number(1), number(2), fields[5].to_owned())
        })
        .collect()
}

/// Every validation came once, in order, one per interval of 10 episodes, with the step
/// counters growing: no gap, no duplicate.
fn assert_one_row_per_interval(rows: &[(u64, u64, u64, String)], count: usize) {
    assert_eq!(rows.len(), count, "{rows:?}");
    for (k, (episode, ..)) in (1u64..).zip(rows) {
        assert!((10 * k..10 * (k + 1)).contains(episode), "row {k} at episode {episode}: {rows:?}");
    }
    for pair in rows.windows(2) {
        assert!(pair[0].1 < pair[1].1 && pair[0].2 < pair[1].2, "counters went back: {rows:?}");
    }
}

#[test]
fn two_actors_feed_one_learner_and_everything_is_cleaned_up() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let (status, log) = Running::start(&args(run.to_str().unwrap(), "20")).finish(LIMIT);
    assert!(status.success(), "{log}");

    let summary = summary(&run);
    for actor in summary["actors"].as_array().unwrap() {
        assert!(actor["transitions"].as_u64().unwrap() > 0, "{summary}");
        assert!(actor["newest_weights_version"].as_u64().unwrap() > 0, "{summary}");
        assert_eq!(actor["sequence_gaps"], 0, "{summary}");
    }
    assert!(summary["episodes"].as_u64().unwrap() >= 20);
    assert_eq!(summary["refused_batches"], 0);
    for file in ["config.toml", "validation.csv", "checkpoint.bin", "model.bin", "summary.json"] {
        assert!(run.join(file).metadata().unwrap().len() > 0, "{file} is empty");
    }
    let validations = std::fs::read_to_string(run.join("validation.csv")).unwrap();
    assert_eq!(
        validations.lines().count(),
        3,
        "a header and validations at episodes 10 and 20:\n{validations}"
    );

    let run_id = run_id(&log);
    assert_eq!(transport::shm::run_files(&run_id), Vec::<std::path::PathBuf>::new());
    let pids = pids(&log);
    assert_eq!(pids.len(), 3, "{log}");
    assert!(pids.iter().all(|&pid| !alive(pid)), "{log}");
}

/// Three SIGKILLs of actors at different points of a run (slot 1 twice): each is
/// restarted, the learner takes the new incarnation's transitions and refuses nothing,
/// and the run completes with every validation.
#[test]
fn killed_actors_are_restarted_and_the_run_completes() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let mut launcher = Running::start(&args(run.to_str().unwrap(), "150"));
    let mut victims =
        [launcher.started_pid(LIMIT, "actor 0 started"), launcher.started_pid(LIMIT, "actor 1 started")];
    // Both first incarnations count only once the learner took their transitions: under
    // load one actor can start after the other has sent a validation interval's worth.
    for slot in 0..2 {
        let heard = format!("actor {slot} incarnation 0: the learner takes its transitions");
        launcher.wait_for(LIMIT, |line| (line == heard).then_some(()));
    }
    // (slot, validations logged before the kill, the incarnation it is restarted as)
    for (slot, validations_first, incarnation) in [(1, 1, 1), (0, 2, 1), (1, 3, 2)] {
        launcher.wait_for(LIMIT, |_| (validations(&run).len() >= validations_first).then_some(()));
        // With the other actor stopped the run cannot end before the learner hears the
        // restarted one, however slowly it starts.
        let other = Paused::pause(victims[1 - slot]);
        kill(victims[slot]);
        let restarted =
            format!("actor {slot} ended with signal 9; restarted it as incarnation {incarnation}");
        victims[slot] = launcher.wait_for(LIMIT, |line| {
            line.starts_with(&restarted).then(|| number_after(line, "(pid ")).flatten()
        });
        let heard = format!("actor {slot} incarnation {incarnation}: the learner takes its transitions");
        launcher.wait_for(LIMIT, |line| (line == heard).then_some(()));
        drop(other);
    }
    let (status, log) = launcher.finish(LIMIT);
    assert!(status.success(), "{log}");
    let summary = summary(&run);
    let incarnations = [&summary["actors"][0]["incarnations"], &summary["actors"][1]["incarnations"]];
    assert_eq!(incarnations, [2, 3], "{summary}");
    assert_eq!(summary["refused_batches"], 0, "{summary}");
    assert!(summary["episodes"].as_u64().unwrap() >= 150);
    assert_one_row_per_interval(&validations(&run), 15);
    assert_eq!(transport::shm::run_files(&run_id(&log)), Vec::<std::path::PathBuf>::new());
}

/// 3-step transitions from actor processes, across an actor's restart: the restarted
/// actor starts new episodes (no transition spans the kill), and the learner refuses no
/// batch (a transition of more steps than the run's n would be).
#[test]
fn n_step_transitions_cross_processes_and_an_actor_restart() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let mut with_n_step = args(run.to_str().unwrap(), "40");
    with_n_step.extend(["--n-step", "3"]);
    let mut launcher = Running::start(&with_n_step);
    let first = launcher.started_pid(LIMIT, "actor 0 started");
    let victim = launcher.started_pid(LIMIT, "actor 1 started");
    launcher.wait_for(LIMIT, |_| (!validations(&run).is_empty()).then_some(()));
    let other = Paused::pause(first);
    kill(victim);
    let heard = "actor 1 incarnation 1: the learner takes its transitions";
    launcher.wait_for(LIMIT, |line| (line == heard).then_some(()));
    drop(other);
    let (status, log) = launcher.finish(LIMIT);
    assert!(status.success(), "{log}");
    let summary = summary(&run);
    assert_eq!(summary["actors"][1]["incarnations"], 2, "{summary}");
    assert_eq!(summary["refused_batches"], 0, "{summary}");
    assert!(std::fs::read_to_string(run.join("config.toml")).unwrap().contains("n_step = 3"));
    assert_one_row_per_interval(&validations(&run), 4);
}

/// SIGKILL of the learner mid-run: the launcher stops the actors and says how to resume;
/// `--resume` goes on from the checkpoint, and the log has every validation once.
#[test]
fn a_killed_learner_ends_the_run_and_resume_completes_it() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let mut launcher = Running::start(&args(run.to_str().unwrap(), "60"));
    let learner = launcher.started_pid(LIMIT, "learner started");
    let actors =
        [launcher.started_pid(LIMIT, "actor 0 started"), launcher.started_pid(LIMIT, "actor 1 started")];
    launcher.wait_for(LIMIT, |_| (validations(&run).len() >= 2).then_some(()));
    kill(learner);
    let (status, log) = launcher.finish(LIMIT);
    assert_eq!(status.code(), Some(1), "{log}");
    assert!(log.contains("the learner ended with signal 9"), "{log}");
    assert!(log.contains(&format!("launcher --resume {}", run.display())), "{log}");
    assert!(actors.iter().all(|&pid| !alive(pid)), "{log}");
    let before = validations(&run);

    let (status, log) = Running::start(&["--resume", run.to_str().unwrap(), "--quiet"]).finish(LIMIT);
    assert!(status.success(), "{log}");
    assert!(log.contains("resuming mountaincar-v1"), "{log}");
    let after = validations(&run);
    assert_one_row_per_interval(&after, 6);
    // The validation the checkpoint was taken for comes again, with the same result.
    assert_eq!(after[..before.len()], before[..], "{log}");
    let summary = summary(&run);
    assert!(summary["episodes"].as_u64().unwrap() >= 60, "{summary}");
    assert!(run.join("model.bin").exists());
}

#[test]
fn a_dead_launcher_takes_its_processes_with_it_and_the_next_launch_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let mut launcher = Running::start(&args(run.to_str().unwrap(), "100000"));
    let run_id = launcher.run_id(LIMIT);
    let pids =
        ["actor 0 started", "actor 1 started", "learner started"].map(|m| launcher.started_pid(LIMIT, m));
    // Killed while it trains: a launcher killed before its learner joined leaves a learner
    // that refuses to start (its parent is no longer the launcher), with nothing to save.
    launcher.wait_for(LIMIT, |_| run.join("checkpoint.bin").exists().then_some(()));
    launcher.kill();
    let deadline = std::time::Instant::now() + Duration::from_secs(30);
    while pids.iter().any(|&pid| alive(pid)) {
        assert!(std::time::Instant::now() < deadline, "processes outlived the launcher: {pids:?}");
        std::thread::sleep(Duration::from_millis(100));
    }
    let stopped_at = launcher
        .lines()
        .iter()
        .find_map(|line| number_after(line, "training stopped at episode "))
        .expect("the learner says where it stopped");
    assert!(run.join("checkpoint.bin").exists(), "the learner saves its state when the launcher is gone");
    let run_id = RunId::new(&run_id).unwrap();

    // The next launch resumes the run, to a budget 20 episodes further.
    let budget = (stopped_at + 20).to_string();
    let resume = ["--resume", run.to_str().unwrap(), "--episodes", &budget, "--quiet"];
    let (status, log) = Running::start(&resume).finish(LIMIT);
    assert!(status.success(), "{log}");
    assert!(summary(&run)["episodes"].as_u64().unwrap() >= u64::from(stopped_at) + 20);
    let rows = validations(&run);
    assert!(rows.windows(2).all(|pair| pair[0].0 < pair[1].0 && pair[0].2 < pair[1].2), "{rows:?}");
    assert_eq!(transport::shm::run_files(&run_id), Vec::<std::path::PathBuf>::new(), "{log}");
}

/// Ctrl-Z of the whole run (every process stopped), or a stopped learner, for longer
/// than the heartbeat timeout: the processes wait for their launcher, which lives, and
/// the run goes on to its end.
#[test]
fn a_run_stopped_longer_than_the_heartbeat_timeout_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let mut launcher = Running::start(&args(run.to_str().unwrap(), "60"));
    let pids =
        ["learner started", "actor 0 started", "actor 1 started"].map(|m| launcher.started_pid(LIMIT, m));
    launcher.wait_for(LIMIT, |_| run.join("checkpoint.bin").exists().then_some(()));
    let pause = runtime::HEARTBEAT_TIMEOUT + Duration::from_secs(2);
    {
        let _stopped = Paused::pause(pids[0]);
        std::thread::sleep(pause);
    }
    {
        let _stopped: Vec<Paused> = std::iter::once(launcher.pid()).chain(pids).map(Paused::pause).collect();
        std::thread::sleep(pause);
    }
    let (status, log) = launcher.finish(LIMIT);
    assert!(status.success(), "{log}");
    assert!(!log.contains("is gone"), "{log}");
    assert_one_row_per_interval(&validations(&run), 6);
}

/// Every process of a run SIGKILLed at once leaves its shared memory behind; the next
/// launch (here, the resume) removes it.
#[test]
fn the_shared_memory_of_a_run_killed_whole_is_removed_by_the_next_launch() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let mut launcher = Running::start(&args(run.to_str().unwrap(), "100000"));
    let run_id = launcher.run_id(LIMIT);
    let run_id = RunId::new(&run_id).unwrap();
    let pids =
        ["learner started", "actor 0 started", "actor 1 started"].map(|m| launcher.started_pid(LIMIT, m));
    launcher.wait_for(LIMIT, |_| (!validations(&run).is_empty()).then_some(()));
    launcher.kill();
    pids.iter().for_each(|&pid| kill(pid));
    let left = transport::shm::run_files(&run_id);
    assert!(!left.is_empty(), "SIGKILLed processes leave their shared memory");

    let budget = (validations(&run).last().unwrap().0 + 20).to_string();
    let resume = ["--resume", run.to_str().unwrap(), "--episodes", &budget, "--quiet"];
    let (status, log) = Running::start(&resume).finish(LIMIT);
    assert!(status.success(), "{log}");
    assert!(log.contains(&format!("shared-memory files left by crashed run {run_id}")), "{log}");
    assert_eq!(transport::shm::run_files(&run_id), Vec::<std::path::PathBuf>::new(), "{log}");
    assert!(left.iter().all(|file| !file.exists()));
}
