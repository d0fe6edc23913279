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
        let name = format!("rlprobe{}", std::process::id());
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

    /// Whether `test -r` / `test -w` (access(2), directories on the way included)
    /// allows the user `what` on `path`.
    fn may(&self, what: &str, path: &Path) -> bool {
        Command::new("runuser")
            .args(["-u", &self.name, "--", "test", what])
            .arg(path)
            .status()
            .expect("runuser runs")
            .success()
    }
}

impl Drop for OtherUser {
    fn drop(&mut self) {
        drop(Command::new("userdel").arg(&self.name).status());
    }
}

#[test]
fn another_user_can_neither_read_nor_write_a_run() {
    let Some(other) = OtherUser::create() else { return };
    let dir = tempfile::tempdir().unwrap();
    // The temporary directory is the test's; the run directory inside is the launcher's.
    std::fs::set_permissions(dir.path(), std::fs::Permissions::from_mode(0o755)).unwrap();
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
