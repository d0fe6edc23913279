//! A run belongs to the user who started it: another local user can neither read its
//! files (the weights, the replay memory in the checkpoint) nor read or write its shared
//! memory (to read weights or inject transitions). Needs root (to make that user); it
//! fails in CI if it cannot run (`integration_tests::cannot_run`).

use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use integration_tests::{Running, cannot_run, small_run};
use protocol::RunId;

const LIMIT: Duration = Duration::from_secs(240);

/// A local user made for the test and removed after it.
struct OtherUser {
    name: String,
}

impl OtherUser {
    /// Creates the user, or says why the test cannot ([`cannot_run`]) and returns `None`.
    fn create() -> Option<Self> {
        let uid = Command::new("id").arg("-u").output().ok()?;
        if String::from_utf8_lossy(&uid.stdout).trim() != "0" {
            cannot_run("creating a second user needs root, and this test does not run as root");
            return None;
        }
        // One per test: the tests of this file run side by side.
        static MADE: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
        let made = MADE.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let name = format!("rlprobe{}u{made}", std::process::id());
        match Command::new("useradd")
            .args(["--no-create-home", "--shell", "/usr/sbin/nologin", &name])
            .output()
        {
            Ok(out) if out.status.success() => Some(Self { name }),
            Ok(out) => {
                cannot_run(&format!("useradd failed: {}", String::from_utf8_lossy(&out.stderr).trim()));
                None
            }
            Err(e) => {
                cannot_run(&format!("useradd cannot run: {e}"));
                None
            }
        }
    }

    /// Whether the user's `command` with `path` as its last argument succeeds.
    fn run(&self, command: &[&str], path: &Path) -> bool {
        Command::new("runuser")
            .args(["-u", &self.name, "--"])
            .args(command)
            .arg(path)
            .status()
            .expect("runuser runs")
            .success()
    }

    /// Whether `test -r` / `test -w` (access(2), directories on the way included)
    /// allows the user `what` on `path`.
    fn may(&self, what: &str, path: &Path) -> bool {
        self.run(&["test", what], path)
    }
}

impl Drop for OtherUser {
    fn drop(&mut self) {
        drop(Command::new("userdel").arg(&self.name).status());
    }
}

/// A temporary directory the other user may enter (the run directories inside are the
/// launcher's).
fn open_tempdir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::set_permissions(dir.path(), std::fs::Permissions::from_mode(0o755)).unwrap();
    dir
}

#[test]
fn another_user_can_neither_read_nor_write_a_run() {
    let Some(other) = OtherUser::create() else { return };
    let dir = open_tempdir();
    let run = dir.path().join("run");
    let mut args = vec!["--actors", "2"];
    args.extend(small_run(run.to_str().unwrap(), "100000", ["5", "2"]));
    let mut launcher = Running::start(&args);
    let run_id = RunId::new(&launcher.run_id(LIMIT)).unwrap();
    launcher.wait_for(LIMIT, |_| run.join("checkpoint.bin").exists().then_some(()));

    let shared: Vec<PathBuf> = transport::shm::run_files(&run_id);
    assert!(shared.len() > 10, "{shared:?}");
    let files: Vec<PathBuf> = std::fs::read_dir(&run).unwrap().map(|e| e.unwrap().path()).collect();
    assert!(files.len() >= 3, "{files:?}");
    assert_eq!(std::fs::metadata(&run).unwrap().permissions().mode() & 0o777, 0o700);
    assert!(!other.may("-r", &run) && !other.may("-x", &run), "the run directory is open to others");
    for path in files.iter().chain(&shared) {
        let Ok(meta) = std::fs::metadata(path) else { continue }; // removed meanwhile
        assert_eq!(meta.permissions().mode() & 0o077, 0, "{} is open to group or others", path.display());
        assert!(!other.may("-r", path), "another user may read {}", path.display());
        assert!(!other.may("-w", path), "another user may write {}", path.display());
    }
    // The probe does see what it may: a file of its own making.
    let own = dir.path().join("open");
    std::fs::write(&own, "").unwrap();
    std::fs::set_permissions(&own, std::fs::Permissions::from_mode(0o666)).unwrap();
    assert!(other.may("-r", &own) && other.may("-w", &own), "the probe user cannot read an open file");

    launcher.interrupt();
    let (status, log) = launcher.finish(LIMIT);
    assert_eq!(status.code(), Some(1), "{log}");
}

/// What another local user plants to break or abuse a run: iceoryx2's root directory made
/// first, and, while a run lives, a symbolic link to a file of the run's user, a directory
/// and a file of its own, all named with the run's prefix in the shared-memory directory.
/// The launch refuses a root that is not its user's, naming it; the live run completes
/// (an actor restarted meanwhile joins without touching them), names them when it ends,
/// and leaves every file outside the run as it was.
#[test]
fn entries_another_user_plants_are_never_followed_changed_or_taken_as_the_runs() {
    let Some(other) = OtherUser::create() else { return };
    let dir = open_tempdir();
    let runtime_dir = dir.path().join("runtime");
    std::fs::create_dir(&runtime_dir).unwrap();
    std::fs::set_permissions(&runtime_dir, std::fs::Permissions::from_mode(0o777)).unwrap();
    let env = [("XDG_RUNTIME_DIR", runtime_dir.as_os_str())];
    let root = runtime_dir.join("rlshape");
    assert!(other.run(&["mkdir", "-m", "0777"], &root), "the other user makes the root first");

    let run = dir.path().join("run");
    let mut args = vec!["--actors", "2"];
    args.extend(small_run(run.to_str().unwrap(), "100000", ["5", "2"]));
    let (status, log) = Running::start_with_env(&args, &env).finish(LIMIT);
    assert_eq!(status.code(), Some(1), "{log}");
    assert!(log.contains(&format!("{} belongs to uid", root.display())), "{log}");
    std::fs::remove_dir(&root).unwrap();
    std::fs::remove_dir_all(&run).unwrap();

    let victim = dir.path().join("victim");
    std::fs::write(&victim, "the run's user's own file").unwrap();
    std::fs::set_permissions(&victim, std::fs::Permissions::from_mode(0o644)).unwrap();
    let mut launcher = Running::start_with_env(&args, &env);
    let run_id = RunId::new(&launcher.run_id(LIMIT)).unwrap();
    let actor = launcher.started_pid(LIMIT, "actor 0 started");
    launcher.wait_for(LIMIT, |_| run.join("checkpoint.bin").exists().then_some(()));
    let shm = Path::new("/dev/shm");
    let prefix = transport::shm::file_prefix(&run_id);
    let planted = ["link", "dir", "file"].map(|kind| shm.join(format!("{prefix}{kind}")));
    assert!(other.run(&["ln", "-s", victim.to_str().unwrap()], &planted[0]));
    assert!(other.run(&["mkdir"], &planted[1]));
    assert!(other.run(&["touch"], &planted[2]));
    integration_tests::kill(actor);
    launcher.wait_for(LIMIT, |line| line.contains("incarnation 1: the learner takes").then_some(()));
    launcher.interrupt();
    let (status, log) = launcher.finish(LIMIT);
    assert_eq!(status.code(), Some(1), "interrupted, as asked: {log}");
    for entry in &planted {
        assert!(log.contains(&format!("warning: {} is named like this run's", entry.display())), "{log}");
        assert!(std::fs::symlink_metadata(entry).is_ok(), "{} was removed", entry.display());
    }
    let meta = std::fs::metadata(&victim).unwrap();
    assert_eq!(meta.permissions().mode() & 0o777, 0o644, "the link's target changed mode");
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "the run's user's own file");
    let own: Vec<PathBuf> =
        transport::shm::run_files(&run_id).into_iter().filter(|path| !planted.contains(path)).collect();
    assert_eq!(own, Vec::<PathBuf>::new(), "{log}");
    std::fs::remove_file(&planted[0]).unwrap();
    std::fs::remove_dir(&planted[1]).unwrap();
    std::fs::remove_file(&planted[2]).unwrap();
}
