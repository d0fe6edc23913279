//! A full disk stops training with an error that names it, and loses no finished work:
//! the newest checkpoint stays whole and the run resumes from it once there is room. Needs
//! root (to mount a small disk); it fails in CI if it cannot run (`integration_tests::cannot_run`).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use integration_tests::{Running, cannot_run, number_after, small_run};

const LIMIT: Duration = Duration::from_secs(120);

/// A small tmpfs mounted for the test and unmounted after it.
struct SmallDisk {
    path: PathBuf,
    _dir: tempfile::TempDir,
}

impl SmallDisk {
    /// Mounts one, or says why the test cannot ([`cannot_run`]) and returns `None`.
    fn mount(size: &str) -> Option<Self> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("disk");
        std::fs::create_dir(&path).unwrap();
        let mounted = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(&path)
            .output();
        match mounted {
            Ok(out) if out.status.success() => Some(Self { path, _dir: dir }),
            Ok(out) => {
                cannot_run(&format!(
                    "cannot mount a small tmpfs: {}",
                    String::from_utf8_lossy(&out.stderr).trim()
                ));
                None
            }
            Err(e) => {
                cannot_run(&format!("mount cannot run: {e}"));
                None
            }
        }
    }

    /// Writes a file that takes all the room left.
    fn fill(&self) -> PathBuf {
        let filler = self.path.join("filler");
        let mut file = std::fs::File::create(&filler).unwrap();
        let block = vec![0u8; 4096];
        while file.write_all(&block).is_ok() {}
        drop(file.sync_all());
        filler
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        drop(Command::new("umount").args(["-l"]).arg(&self.path).status());
    }
}

fn rows(run: &Path) -> Vec<u64> {
    let text = std::fs::read_to_string(run.join("validation.csv")).unwrap_or_default();
    text.lines().skip(1).map(|line| line.split(',').next().unwrap().parse().unwrap()).collect()
}

#[test]
fn a_full_disk_stops_training_and_the_run_resumes_when_there_is_room() {
    let Some(disk) = SmallDisk::mount("2m") else { return };
    let run = disk.path.join("run");
    let run_arg = run.to_str().unwrap();
    let mut args = vec!["--single-process"];
    args.extend(small_run(run_arg, "100000", ["5", "2"]));
    let mut launcher = Running::start(&args);
    launcher.wait_for(LIMIT, |_| (rows(&run).len() >= 2).then_some(()));
    let filler = disk.fill();
    let (status, log) = launcher.finish(LIMIT);
    assert_eq!(status.code(), Some(1), "{log}");
    assert!(log.contains("No space left on device"), "{log}");
    assert!(log.contains(&format!("launcher --resume {run_arg}")), "{log}");
    let stopped_at =
        log.lines().find_map(|l| number_after(l, "training stopped at episode ")).expect("where");
    let left: Vec<String> = std::fs::read_dir(&run)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(!left.iter().any(|name| name.ends_with(".partial")), "a partial file takes the room: {left:?}");

    std::fs::remove_file(filler).unwrap();
    let budget = (stopped_at + 10).to_string();
    let (status, log) =
        Running::start(&["--resume", run_arg, "--episodes", &budget, "--quiet", "--single-process"])
            .finish(LIMIT);
    assert!(status.success(), "{log}");
    let episodes = rows(&run);
    assert!(episodes.windows(2).all(|pair| pair[0] + 5 == pair[1]), "{episodes:?}");
    assert!(episodes.last().is_some_and(|&last| last >= u64::from(stopped_at) + 5), "{episodes:?}");
    assert!(run.join("model.bin").exists());
}
