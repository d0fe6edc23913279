//! Ctrl-C ends a distributed run cleanly, for whichever user runs it: the learner saves a
//! checkpoint, every process stops, no shared memory is left, and the exit says how to go on.

use std::path::PathBuf;
use std::time::Duration;

use integration_tests::{Running, alive, small_run};
use protocol::RunId;

const LIMIT: Duration = Duration::from_secs(240);

#[test]
fn ctrl_c_saves_a_checkpoint_stops_every_process_and_leaves_no_shared_memory() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let mut args = vec!["--actors", "2"];
    args.extend(small_run(run.to_str().unwrap(), "100000", ["5", "2"]));
    let mut launcher = Running::start(&args);
    let run_id = RunId::new(&launcher.run_id(LIMIT)).unwrap();
    let pids =
        ["learner started", "actor 0 started", "actor 1 started"].map(|m| launcher.started_pid(LIMIT, m));
    launcher.wait_for(LIMIT, |_| run.join("checkpoint.bin").exists().then_some(()));
    assert!(!transport::shm::run_files(&run_id).is_empty());

    launcher.interrupt();
    let (status, log) = launcher.finish(LIMIT);
    assert_eq!(status.code(), Some(1), "{log}");
    assert!(log.contains("interrupted;") && log.contains("launcher --resume"), "{log}");
    assert!(pids.iter().all(|&pid| !alive(pid)), "{log}");
    assert_eq!(transport::shm::run_files(&run_id), Vec::<PathBuf>::new(), "{log}");
    let resumed = Running::start(&["--resume", run.to_str().unwrap(), "--episodes", "10", "--quiet"]);
    let (status, log) = resumed.finish(LIMIT);
    assert!(status.success(), "the interrupted run goes on from its checkpoint: {log}");
}
